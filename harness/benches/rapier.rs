//! Timing of the rapier replay: a 2 s flamingo trajectory at h = 0.01 with 4 substeps.
//! Run with `cargo bench -p harness --bench rapier`.

use harness::engines::rapier::{replay, RapierSettings};
use std::time::Instant;

fn main() {
    let m = robots::builtin("flamingo").expect("flamingo model");
    let mut q0 = vec![0.0; m.dof()];
    let q = |name: &str| m.coordinate(name).expect("coordinate");
    // Standing on both feet: knees slightly bent, soles on the ground.
    q0[q("left_knee")] = -0.3;
    q0[q("left_hip")] = 0.15;
    q0[q("left_ankle")] = 0.15;
    q0[q("right_knee")] = -0.3;
    q0[q("right_hip")] = 0.15;
    q0[q("right_ankle")] = 0.15;
    let leg = 0.42 * (0.15f64).cos() + 0.42 * (0.15f64).cos() + 0.04;
    q0[q("base_z")] = leg;
    let v0 = vec![0.0; m.dof()];
    let h = 0.01;
    let n = 200;
    let inputs: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            let t = k as f64 * h;
            let s = (2.0 * std::f64::consts::PI * t).sin();
            vec![5.0 * s, -10.0, 2.0, -5.0 * s, -10.0, 2.0]
        })
        .collect();
    let settings = RapierSettings {
        substeps: 4,
        ..Default::default()
    };
    let mut best = f64::INFINITY;
    for run in 0..5 {
        let t0 = Instant::now();
        let tr = replay(&m, &q0, &v0, &inputs, h, &settings).expect("replay");
        let dt = t0.elapsed().as_secs_f64();
        best = best.min(dt);
        let last = tr.q.last().unwrap();
        // Deepest contact penetration along the way, from the robots geometry.
        let mut ws = robots::Workspace::<f64>::new(&m);
        let mut deepest = f64::INFINITY;
        for q in &tr.q {
            ws.update(&m, q);
            for c in 0..m.n_contacts() {
                deepest = deepest.min(m.contact_frame(&ws, c).phi);
            }
        }
        println!(
            "run {run}: {:.1} ms for {} knots x {} substeps (final base z {:.3}, deepest contact phi {:.1e} m)",
            dt * 1e3,
            n,
            settings.substeps,
            last[1],
            deepest
        );
    }
    println!(
        "rapier replay, flamingo 2 s at h = {h}, 4 substeps: best {:.1} ms",
        best * 1e3
    );
}
