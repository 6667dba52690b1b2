//! A plan file as the guess (`[guess] kind = "file"`): its forces, gamma, step and clutches
//! are used along with q, v and u, so a solution of the same task is a warm start.

use optimizer::transcription::{plan, settings_for, Task, Transcription};
use std::path::Path;

fn robots() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots")
}

#[test]
fn a_plan_file_sets_forces_and_warm_starts_the_same_task() {
    let base = std::fs::read_to_string(robots().join("brick_blk.toml")).unwrap();
    let lt = Task::parse(&base, "brick_blk.toml", &robots()).unwrap();
    let first = plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(first.status, "optimal", "{}", first.message);

    let dir = std::env::temp_dir().join(format!("ctopt-plan-guess-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("plan.json");
    std::fs::write(&file, serde_json::to_string(&first).unwrap()).unwrap();
    let text = base.replace(
        "[guess]\nkind = \"interpolate\"",
        &format!(
            "[guess]\nkind = \"file\"\nfile = {:?}",
            file.display().to_string()
        ),
    );
    assert_ne!(text, base, "the task's [guess] table changed its form");
    let lt2 = Task::parse(&text, "brick_blk_warm.toml", &robots()).unwrap();

    // The guess holds the plan's forces: lambda_z = fscale x, lambda_x+ - lambda_x- = the
    // tangential force, at every knot and contact.
    let tr = Transcription::with_guess(&lt2).unwrap();
    let x0 = tr.builder.initial_guess();
    let nc = lt2.model.n_contacts();
    let mut worst: f64 = 0.0;
    for k in 1..tr.knots.len() {
        let cb = tr.knots[k].contact.unwrap();
        let x = &x0[cb.range()];
        for c in 0..nc {
            let [ln, lt] = first.lambda[k - 1][c];
            worst = worst
                .max((tr.fscale * x[c] - ln.max(0.0)).abs())
                .max((tr.fscale * (x[nc + c] - x[2 * nc + c]) - lt).abs())
                .max((x[3 * nc + c] - first.gamma[k - 1][c].max(0.0)).abs());
        }
    }
    assert!(
        worst <= 1e-12,
        "guess forces differ from the plan's by {worst:e}"
    );

    let warm = plan(&lt2, &settings_for(&lt2), None).unwrap();
    assert_eq!(warm.status, "optimal", "{}", warm.message);
    assert!(
        (warm.objective - first.objective).abs() <= 1e-6 * first.objective,
        "{} vs {}",
        warm.objective,
        first.objective
    );
    assert!(
        warm.iterations < first.iterations,
        "from its own solution: {} iterations, from the interpolation: {}",
        warm.iterations,
        first.iterations
    );
    std::fs::remove_dir_all(&dir).ok();
}
