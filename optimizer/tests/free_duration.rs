//! A free duration, with and without holding it for a first solve (`time.hold_duration_first`),
//! and the least duration of a bounded push (the last test).
//!
//! The point brick without gravity (no normal force, so no friction) moved 1 m from rest to
//! rest, minimising `sum_k h u_k^2` over N = 30 knots with (N-1) h in [0.5, 3] s. The
//! backward-Euler transcription (eq. 7) gives `v_j = (h/m) sum_{i<=j} u_i` and
//! `q_{N-1} = (h^2/m) sum_i (N-i) u_i`, so the least effort for a given h is the minimum-norm
//! solution of two linear equations, with cost `m^2 d^2 c_N / h^3`: decreasing in h, so the
//! optimum is at the longest duration. The test recomputes that optimum independently.

mod common;
use common::{brick_pt, plan_text, ONE_METRE_ON};

/// The free-duration push: no gravity, least `sum h u^2`.
fn task(hold: bool) -> String {
    let time =
        format!("duration = [0.5, 3.0]\nduration_guess = 1.45\nhold_duration_first = {hold}");
    let head = brick_pt("gravity = 0.0", 30, &time);
    format!("{head}{ONE_METRE_ON}[cost]\ninput = 1.0\ninput_dt = true\nfriction = 0.0\n")
}

/// `min h sum u_i^2` s.t. `sum u_i = 0`, `(h^2/m) sum (N-i) u_i = d`, i = 1..N-1, by the
/// normal equations of the 2 x (N-1) constraint matrix.
fn least_effort(n: usize, h: f64, m: f64, d: f64) -> f64 {
    let a1: Vec<f64> = (1..n).map(|_| 1.0).collect();
    let a2: Vec<f64> = (1..n).map(|i| h * h / m * (n - i) as f64).collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (g11, g12, g22) = (dot(&a1, &a1), dot(&a1, &a2), dot(&a2, &a2));
    // b = (0, d): b' G^-1 b = d^2 g11 / det.
    h * d * d * g11 / (g11 * g22 - g12 * g12)
}

fn solve(hold: bool) -> optimizer::transcription::Plan {
    plan_text(&task(hold), "free_duration.toml")
}

#[test]
fn the_least_effort_push_takes_the_longest_duration_with_or_without_the_hold() {
    let h_max = 3.0 / 29.0;
    let best = least_effort(30, h_max, 1.0, 1.0);
    // The held solve runs at the guess first: its own optimum is the effort at that h.
    let held = least_effort(30, 1.45 / 29.0, 1.0, 1.0);
    assert!(held > 8.0 * best);
    let mut reached_held = Vec::new();
    for hold in [true, false] {
        let p = solve(hold);
        assert_eq!(p.status.as_str(), "optimal", "hold {hold}: {}", p.message);
        assert!((p.h - h_max).abs() < 1e-8, "hold {hold}: h = {}", p.h);
        assert!(
            (p.objective - best).abs() < 1e-6 * best,
            "hold {hold}: objective {} against {best}",
            p.objective
        );
        // The log holds every solve of both passes, each record tagged with its pass and
        // phase: one record per iteration plus each solve's starting point, in the order of
        // the stage summaries.
        assert_eq!(p.log.len(), p.iterations + p.stages.len(), "hold {hold}");
        let mut at = 0;
        for s in &p.stages {
            let recs = &p.log[at..at + s.iterations + 1];
            assert_eq!(recs[0].iter, 0);
            assert!(recs
                .iter()
                .all(|r| r.phase == s.phase && r.duration == s.duration));
            at += s.iterations + 1;
        }
        let passes: Vec<_> = p.log.iter().map(|r| r.duration).collect();
        if hold {
            use optimizer::sqp::log::DurationPass::{Free, Held};
            let first_free = passes.iter().position(|d| *d == Some(Free)).unwrap();
            assert!(first_free > 0 && passes[..first_free].iter().all(|d| *d == Some(Held)));
            assert!(passes[first_free..].iter().all(|d| *d == Some(Free)));
        } else {
            assert!(passes.iter().all(|d| d.is_none()));
        }
        reached_held.push(p.stages.iter().any(|s| {
            s.status == optimizer::SqpStatus::Optimal && (s.objective - held).abs() < 1e-6 * held
        }));
    }
    // Both solves are reported: with the hold, a stage ends optimal at the held duration's
    // own optimum before the free solve; without it, no stage stops there.
    assert_eq!(reached_held, vec![true, false]);
}

/// Minimum time with a bounded push (`[[bound]] input`, `[cost] time`): without friction,
/// rest to rest over d with |u| <= U and 2M equal steps, backward Euler reaches
/// `q = h^2 (U/m) (sum_{k<=M} k + sum_{k<M} k) = h^2 U M^2 / m` under the bang-bang push
/// (+U for M steps, then -U), which maximises the distance for a given h (the distance is
/// `sum_j h u_j S_j` with `S_j` the time left, decreasing). So the least duration is
/// `2 M h = 2 sqrt(d m / U)`, the continuous optimum exactly.
#[test]
fn the_minimum_time_push_is_bang_bang() {
    let head = brick_pt(
        "gravity = 0.0",
        21,
        "duration = [0.1, 10.0]\nduration_guess = 2.0",
    );
    let text = format!(
        "{head}{ONE_METRE_ON}[[bound]]\ninput = \"push\"\nlower = -2.0\nupper = 2.0\n\
         [cost]\ninput = 0.0\nfriction = 0.0\ntime = 1.0\n"
    );
    let p = plan_text(&text, "min_time.toml");
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    let best = 2.0 * (1.0f64 / 2.0).sqrt();
    assert!(
        (20.0 * p.h - best).abs() < 1e-9,
        "duration {} against {best}",
        20.0 * p.h
    );
    assert!((p.objective - best).abs() < 1e-9);
    for (k, u) in p.u.iter().enumerate() {
        let want = if k < 10 { 2.0 } else { -2.0 };
        assert!((u[0] - want).abs() < 1e-6, "u[{k}] = {}", u[0]);
    }
}
