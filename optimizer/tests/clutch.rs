//! Clutch variables (paper eqs. 41-42) on `robots/tasks/clutch_bounce.toml`: a 1 kg cart with a
//! spring of k = pi^2 N/m to x = 0 behind a clutch passes x = 0 at 1 m/s and must be back at
//! x = -0.5 going -1 m/s 1.5 s later. The guess leaves the clutch undecided (c = 0.5); the
//! optimizer has to engage it for the half period and release it where the spring is at
//! rest. Everything asserted is recomputed from the plan: the backward-Euler dynamics with
//! the engagement of knot k+1, eq. 41, eq. 42, and the least effort with the clutch off,
//! which is a minimum-norm problem solved here in closed form.

use optimizer::transcription::{plan, settings_for, Task};
use std::path::Path;

const K: f64 = 9.869604401089358;

fn task_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/clutch_bounce.toml")
}

/// `min sum u_i^2` for the free double integrator (m = 1) under backward Euler,
/// `v_k+1 = v_k + h u_k+1`, `x_k+1 = x_k + h v_k+1`, from (x0, v0) to (xf, vf) in `steps`.
fn least_effort_disengaged(h: f64, steps: usize, x0: f64, v0: f64, xf: f64, vf: f64) -> f64 {
    // v_N = v0 + h sum u_i and x_N = x0 + N h v0 + h^2 sum (N - i + 1) u_i (i = 1..N): the
    // rows a, b of a 2 x N system A u = r; min |u|^2 = r' (A A')^-1 r.
    let n = steps as f64;
    let a: Vec<f64> = (1..=steps).map(|_| h).collect();
    let b: Vec<f64> = (1..=steps).map(|i| h * h * (n - i as f64 + 1.0)).collect();
    let r = [vf - v0, xf - x0 - n * h * v0];
    let dot = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).sum::<f64>();
    let (aa, ab, bb) = (dot(&a, &a), dot(&a, &b), dot(&b, &b));
    let det = aa * bb - ab * ab;
    (r[0] * (bb * r[0] - ab * r[1]) + r[1] * (aa * r[1] - ab * r[0])) / det
}

#[test]
fn the_clutch_engages_for_the_half_period_and_releases_at_rest() {
    let lt = Task::load(&task_path()).unwrap();
    let p = plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    let (h, n) = (p.h, p.q.len());
    assert_eq!(p.clutch.len(), n, "one engagement per knot");

    // Eq. 41: binary; engaged first, released once.
    let c: Vec<f64> = p.clutch.iter().map(|c| c[0]).collect();
    for (k, &ck) in c.iter().enumerate() {
        assert!((ck * ck - ck).abs() <= 1e-9, "c[{k}] = {ck} is not binary");
    }
    let switches: Vec<usize> = (1..n).filter(|&k| (c[k] - c[k - 1]).abs() > 0.5).collect();
    assert!(c[0] > 0.5, "the clutch is engaged at the start: {c:?}");
    assert_eq!(switches.len(), 1, "one release: {c:?}");
    // Eq. 42: the release happens with the spring at rest (x = 0 at the switch knot), and
    // about a half period (1 s) into the motion.
    let ks = switches[0];
    let x_at = |k: usize| p.q[k][0];
    assert!(x_at(ks).abs() <= 1e-9, "released at x = {}", x_at(ks));
    let t_release = p.t[ks];
    assert!(
        (t_release - 1.0).abs() <= 0.11,
        "released at t = {t_release}"
    );

    // Eq. 7 with the spring force -k x c of knot k+1, recomputed by hand.
    for k in 0..n - 1 {
        let (v0, v1, x1) = (p.v[k][0], p.v[k + 1][0], x_at(k + 1));
        let r = v1 - v0 - h * (p.u[k][0] - K * x1 * c[k + 1]);
        assert!(r.abs() <= 1e-8, "dynamics residual {r:e} in interval {k}");
        assert!((x_at(k) - x1 + h * v1).abs() <= 1e-8);
    }
    assert!(p.residuals.clutch <= 1e-9, "{:?}", p.residuals);

    // The objective is the effort of the plan, and the clutch saves most of it.
    let effort: f64 = p.u.iter().map(|u| u[0] * u[0]).sum();
    assert!((effort - p.objective).abs() <= 1e-9 * effort.max(1.0));
    let off = least_effort_disengaged(h, n - 1, 0.0, 1.0, -0.5, -1.0);
    assert!(
        effort < 0.2 * off,
        "effort {effort} with the clutch against {off} without it"
    );
}

/// `[clutch] initial` and `final` pin the engagement at the end knots; any switch in
/// between still happens with the spring at rest.
#[test]
fn pinned_engagement_is_respected() {
    let text = std::fs::read_to_string(task_path())
        .unwrap()
        .replace("guess = 0.5", "guess = 0.5\ninitial = [1.0]\nfinal = [1.0]");
    let dir = task_path().parent().unwrap().to_path_buf();
    let lt = Task::parse(&text, "pinned.toml", &dir).unwrap();
    let p = plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    assert_eq!(p.clutch[0][0], 1.0);
    assert_eq!(p.clutch[p.q.len() - 1][0], 1.0);
    for (k, c) in p.clutch.iter().enumerate() {
        assert!((c[0] * c[0] - c[0]).abs() <= 1e-9, "c[{k}] = {}", c[0]);
        if k > 0 && (c[0] - p.clutch[k - 1][0]).abs() > 0.5 {
            assert!(
                p.q[k][0].abs() <= 1e-9,
                "switch at x = {} (knot {k})",
                p.q[k][0]
            );
        }
    }
    assert!(p.residuals.clutch <= 1e-9 && p.residuals.dynamics <= 1e-8);
}

#[test]
fn clutch_keys_are_checked() {
    let dir = task_path().parent().unwrap().to_path_buf();
    let base = std::fs::read_to_string(task_path()).unwrap();
    let cases = [
        (
            base.replace("guess = 0.5", "initial = [0.5]"),
            "clutch.initial",
        ),
        (
            base.replace("guess = 0.5", "final = [1.0, 0.0]"),
            "clutch.final",
        ),
        (base.replace("guess = 0.5", "guess = 2.0"), "clutch.guess"),
        (base.replace("guess = 0.5", "engaged = true"), "engaged"),
        (
            std::fs::read_to_string(task_path().parent().unwrap().join("brick_pt.toml")).unwrap()
                + "\n[clutch]\nguess = 0.0\n",
            "clutch",
        ),
    ];
    for (text, key) in cases {
        let e = match Task::parse(&text, "bad.toml", &dir) {
            Ok(_) => panic!("a task with a bad {key} was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(key), "'{e}' does not name {key}");
    }
}
