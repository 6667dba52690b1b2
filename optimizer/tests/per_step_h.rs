//! Per-step h (paper section 3.4, eq. 35) against a known optimum: the point brick falls from
//! rest through z0 = 1 m in the least time, with N - 1 = 8 steps.
//!
//! Backward Euler (eq. 7) from rest gives `v_k = -g S_k` with `S_k = h_1 + ... + h_k`, so the
//! fall after the last step is `g sum_k h_k S_k = g (T^2 + sum_k h_k^2) / 2`, T the duration.
//! With one h for the trajectory the least T solves `g T^2 (1 + 1/8) / 2 = z0`. With eq. 35 the
//! four pairs share one sum H (T = 4H), and for a given H the fall is largest when each pair
//! is as uneven as its bounds allow, one step at its lower bound h_min: then
//! `g (16 H^2 + 4 (h_min^2 + (H - h_min)^2)) / 2 = z0`, a quadratic in H. The even split is
//! a stationary point of that fall (the least of it), so the solve starts from uneven pairs.

use optimizer::transcription::{settings_for, Task, Transcription};
use optimizer::{solve_mpcc, SqpStatus};

const G: f64 = 9.81;
const Z0: f64 = 1.0;
const STEPS: usize = 8;
/// `time.duration`: each per-step h is bounded to [lo / 2, 2 hi] / steps (task.rs).
const LO: f64 = 0.2;
const HI: f64 = 2.0;

fn task(per_step: bool) -> optimizer::transcription::LoadedTask {
    let text = format!(
        "model = \"brick_pt\"\nknots = {}\njoint_limits = \"bounds\"\neffort_limits = false\n\
         [time]\nduration = [{LO}, {HI}]\nduration_guess = 0.44\nper_step = {per_step}\n\
         hold_duration_first = false\n\
         [initial]\nq = [0.0, {Z0}]\nv = [0.0, 0.0]\n[final]\nq = [0.0, 0.0]\n\
         [cost]\ntime = 1.0\ninput = 1e-3\nfriction = 0.0\n",
        STEPS + 1
    );
    Task::parse(&text, "fall.toml", std::path::Path::new(".")).unwrap()
}

/// The fall of backward Euler from rest over the steps `h`, recomputed step by step.
fn fall(h: &[f64]) -> f64 {
    let (mut v, mut z) = (0.0, 0.0);
    for hk in h {
        v -= G * hk;
        z -= hk * v;
    }
    z
}

#[test]
fn per_step_h_falls_faster_than_one_h_and_reaches_the_known_least_time() {
    // One h: g T^2 (1 + 1/steps) / 2 = z0.
    let t_uniform = (2.0 * Z0 / (G * (1.0 + 1.0 / STEPS as f64))).sqrt();
    // Per-step: (P^2 + P) H^2 - 2 P h_min H + 2 P h_min^2 - 2 z0 / g = 0, P = 4 pairs.
    let p = (STEPS / 2) as f64;
    let h_min = 0.5 * LO / STEPS as f64;
    let (a, b, c) = (
        p * p + p,
        -2.0 * p * h_min,
        2.0 * p * h_min * h_min - 2.0 * Z0 / G,
    );
    let big_h = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
    let t_per_step = p * big_h;
    assert!(t_per_step < 0.98 * t_uniform, "{t_per_step} vs {t_uniform}");
    let h_star: Vec<f64> = (0..STEPS)
        .map(|k| if k % 2 == 0 { h_min } else { big_h - h_min })
        .collect();
    assert!((fall(&h_star) - Z0).abs() < 1e-12, "{}", fall(&h_star));

    for per_step in [false, true] {
        let lt = task(per_step);
        let mut tr = Transcription::with_guess(&lt).unwrap();
        let hv = tr.h_var.unwrap();
        if per_step {
            // Uneven pairs, the shorter step first.
            let h0: Vec<f64> = (0..STEPS)
                .map(|k| 0.11 * if k % 2 == 0 { 0.4 } else { 0.6 })
                .collect();
            tr.builder.set_initial(hv, &h0);
        }
        let r = solve_mpcc(&tr.builder, &settings_for(&lt));
        assert_eq!(
            r.status(),
            SqpStatus::Optimal,
            "per_step {per_step}: {}",
            r.sqp.message
        );
        let plan = tr.extract(&r.x);
        let h = plan.dt.clone();
        let t: f64 = h.iter().sum();
        let want = if per_step { t_per_step } else { t_uniform };
        assert!(
            (t - want).abs() <= 1e-6 * want,
            "per_step {per_step}: T = {t}, known optimum {want}; steps {h:?}"
        );
        assert!((r.objective - want).abs() <= 1e-6 * want, "{}", r.objective);
        // The returned trajectory is backward Euler's fall over its own steps, to the ground.
        let z: Vec<f64> = plan.q.iter().map(|q| q[1]).collect();
        assert!(z[STEPS].abs() <= 1e-8, "final z {}", z[STEPS]);
        assert!((Z0 - fall(&h) - z[STEPS]).abs() <= 1e-8);
        assert!(
            z[..STEPS].iter().all(|z| *z > 1e-3),
            "touches down early: {z:?}"
        );
        if per_step {
            // Eq. 35: every pair has the same sum; each pair has one step at h_min.
            for j in 0..STEPS / 2 {
                let (s, lo) = (h[2 * j] + h[2 * j + 1], h[2 * j].min(h[2 * j + 1]));
                assert!((s - big_h).abs() <= 1e-6 * big_h, "pair {j}: sum {s}");
                assert!((lo - h_min).abs() <= 1e-8, "pair {j}: shorter step {lo}");
            }
        }
    }
}
