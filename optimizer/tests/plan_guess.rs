//! A plan file as the guess (`[guess] kind = "file"`): its forces, gamma, step and clutches
//! are used along with q, v and u, so a solution of the same task is a warm start.

use optimizer::transcription::{plan, settings_for, Task, Transcription};
use std::path::Path;

fn robots() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks")
}

#[test]
fn a_plan_file_sets_forces_and_warm_starts_the_same_task() {
    let base = std::fs::read_to_string(robots().join("brick_blk.toml")).unwrap();
    let lt = Task::parse(&base, "brick_blk.toml", &robots()).unwrap();
    let first = plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(first.status.as_str(), "optimal", "{}", first.message);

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
    assert_eq!(warm.status.as_str(), "optimal", "{}", warm.message);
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

/// A point-brick task with `time` replacing its fixed step and its guess read from `file`.
fn brick_pt_from_file(file: &Path, time: &str) -> optimizer::transcription::LoadedTask {
    let text = std::fs::read_to_string(robots().join("brick_pt.toml"))
        .unwrap()
        .replace("[time]\nh = 0.05", time)
        .replace(
            "kind = \"interpolate\"",
            &format!("kind = \"file\"\nfile = {:?}", file.display().to_string()),
        );
    Task::parse(&text, "brick_pt_file.toml", &robots()).unwrap()
}

/// A guess file sampled at `t` of the path x(t) = t^2 / 2 (v = t), u = 1 per step.
fn write_guess(dir: &Path, name: &str, t: &[f64]) -> std::path::PathBuf {
    let q: Vec<[f64; 2]> = t.iter().map(|t| [0.5 * t * t, 0.0]).collect();
    let v: Vec<[f64; 2]> = t.iter().map(|t| [*t, 0.0]).collect();
    let u: Vec<[f64; 1]> = t[1..].iter().map(|t| [1.0 + t]).collect();
    let json = serde_json::json!({ "t": t, "q": q, "v": v, "u": u });
    let file = dir.join(name);
    std::fs::write(&file, json.to_string()).unwrap();
    file
}

#[test]
fn a_trajectory_guess_is_resampled_in_time_not_by_index() {
    let dir = std::env::temp_dir().join(format!("ctopt-guess-time-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Seven samples over 1.45 s, bunched at the start: by index, knot 15 of 30 would be
    // sample 3 (t = 0.2); in time it is t = 0.75.
    let t = [0.0, 0.05, 0.1, 0.2, 0.5, 1.0, 1.45];
    let file = write_guess(&dir, "bunched.json", &t);
    let lt = brick_pt_from_file(&file, "[time]\nh = 0.05");
    let tr = Transcription::with_guess(&lt).unwrap();
    let x0 = tr.builder.initial_guess();
    // Linear interpolation of the samples at t_k = 0.05 k, recomputed here.
    let lerp = |f: &dyn Fn(f64) -> f64, at: &[f64], s: f64| -> f64 {
        let b = at.iter().position(|&x| x >= s - 1e-12).unwrap();
        if b == 0 || (at[b] - s).abs() <= 1e-12 {
            return f(at[b]);
        }
        let w = (s - at[b - 1]) / (at[b] - at[b - 1]);
        f(at[b - 1]) + w * (f(at[b]) - f(at[b - 1]))
    };
    let mut worst: f64 = 0.0;
    for k in 0..tr.knots.len() {
        let tk = 0.05 * k as f64;
        let q = x0[tr.knots[k].q.start];
        let v = x0[tr.knots[k].v.start];
        worst = worst
            .max((q - lerp(&|t| 0.5 * t * t, &t, tk)).abs())
            .max((v - lerp(&|t| t, &t, tk)).abs());
        if k >= 1 {
            let u = x0[tr.knots[k].u.unwrap().start];
            worst = worst.max((u - lerp(&|t| 1.0 + t, &t[1..], tk)).abs());
        }
    }
    assert!(
        worst <= 1e-12,
        "the guess differs from the samples by {worst:e}"
    );
    // At knot 15 (t = 0.75): halfway between samples 4 and 5 of x = t^2 / 2.
    let q15 = x0[tr.knots[15].q.start];
    assert!((q15 - 0.5 * (0.125 + 0.5)).abs() <= 1e-12, "{q15}");

    // A free duration without a duration guess starts at the file's (within the bounds)...
    let lt = brick_pt_from_file(&file, "[time]\nduration = [0.5, 3.0]");
    let tr = Transcription::with_guess(&lt).unwrap();
    let h = tr.h_at(tr.builder.initial_guess(), 0);
    assert!(
        (h * 29.0 - 1.45).abs() <= 1e-12,
        "duration guess {}",
        h * 29.0
    );
    // ...and with a duration guess of twice the file's, the path is stretched in time: the
    // last knot keeps the file's last q, and v halves so that it stays dq/dt.
    let lt = brick_pt_from_file(&file, "[time]\nduration = [0.5, 3.0]\nduration_guess = 2.9");
    let tr = Transcription::with_guess(&lt).unwrap();
    let x0 = tr.builder.initial_guess();
    let last = &tr.knots[29];
    assert!((x0[last.q.start] - 0.5 * 1.45 * 1.45).abs() <= 1e-12);
    assert!(
        (x0[last.v.start] - 0.5 * 1.45).abs() <= 1e-12,
        "{}",
        x0[last.v.start]
    );

    // Times that do not increase are an error naming the key.
    let bad = write_guess(&dir, "bad.json", &[0.0, 0.1, 0.1, 0.3]);
    let e = Transcription::with_guess(&brick_pt_from_file(&bad, "[time]\nh = 0.05"))
        .err()
        .expect("a guess with repeated times must be rejected")
        .to_string();
    assert!(e.contains("guess.file") && e.contains("t[2]"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_plan_guess_keeps_its_own_step_and_velocities_under_another_duration_guess() {
    let dir = std::env::temp_dir().join(format!("ctopt-plan-step-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let free = "[time]\nduration = [0.5, 3.0]\nduration_guess = 1.0";
    let text = std::fs::read_to_string(robots().join("brick_pt.toml"))
        .unwrap()
        .replace("[time]\nh = 0.05", free);
    let lt = Task::parse(&text, "brick_pt_free.toml", &robots()).unwrap();
    let first = plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(first.status.as_str(), "optimal", "{}", first.message);
    assert!(
        (first.h - 1.0 / 29.0).abs() > 1e-3,
        "the step moved off its guess"
    );
    let file = dir.join("plan.json");
    std::fs::write(&file, serde_json::to_string(&first).unwrap()).unwrap();
    // The task's own duration guess (1 s) differs from the plan's: the plan's step wins and
    // its path is copied as it is, velocities unscaled.
    let lt2 = brick_pt_from_file(&file, free);
    let tr = Transcription::with_guess(&lt2).unwrap();
    let x0 = tr.builder.initial_guess();
    assert!((tr.h_at(x0, 0) - first.h).abs() <= 1e-15);
    for k in 0..tr.knots.len() {
        let at = tr.knots[k].v.start;
        assert_eq!(&x0[at..at + 2], &first.v[k][..], "v at knot {k}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
