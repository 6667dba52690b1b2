//! The mechanical cost of transport (paper eq. 37) against its known optimum.
//!
//! The point brick (m = 1, mu = 0.5, a horizontal push `u`) slides 1 m from rest to rest over
//! N = 30 knots of h = 0.05 s, minimising only `sum_k h |u_k v_k| / (m g d)`. Backward Euler
//! (eq. 7) with Coulomb friction `mu m g` against a forward slide gives, for any such
//! trajectory, `sum_k h u_k v_k = mu m g d + (m/2) sum_k (v_k - v_k-1)^2` (the sum telescopes;
//! the stop at the last knot costs nothing, its power is `u v = 0`). So the cost of transport
//! is at least `mu + sum (dv)^2 / (2 g d)`, and the least `sum (dv)^2` with `sum h v_k = d`
//! and `v_0 = v_N-1 = 0` is the discrete parabola `v_k = c k (N-1-k)`. Its pushes are all
//! positive (the speed falls by `c (2k - N)` per step, at most `c (N - 4) < mu g h`, what
//! friction alone takes; asserted below as the derivation's precondition), so no negative
//! power is paid and the bound is attained: the optimum, recomputed here, and the exact split of
//! `|u v|` into positive and negative power (the objective equals the cost of transport
//! recomputed from `u` and `v`).

mod common;
use common::{brick_pt, plan_text, ONE_METRE_ON};

/// Least cost of transport, nothing else (eq. 37 with d = 1 m), from finite-difference
/// velocities through the schedule.
const COT: &str =
    "[cost]\ninput = 0.0\nfriction = 0.0\ntransport = { weight = 1.0, distance = DIST }\n\n\
                   [guess]\nkind = \"interpolate\"\nvelocities = \"differences\"\n\n\
                   [solver]\neps_schedule = [1e-2, 1e-4, 1e-6, 0.0]\n";

#[test]
fn the_least_cost_of_transport_push_is_the_discrete_parabola() {
    let (n, h, g, mu, d) = (30usize, 0.05, 9.81, 0.5, 1.0);
    let cot = COT.replace("DIST", "1.0");
    let text = format!("{}{ONE_METRE_ON}{cot}", brick_pt("", n, "h = 0.05"));
    let p = plan_text(&text, "brick_cot.toml");
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    assert!(p.residuals.dynamics < 1e-6 && p.residuals.complementarity < 1e-6);

    let s: f64 = (1..n - 1).map(|k| (k * (n - 1 - k)) as f64).sum();
    let c = d / (h * s);
    let v: Vec<f64> = (0..n).map(|k| c * (k * (n - 1 - k)) as f64).collect();
    let dv2: f64 = (1..n).map(|k| (v[k] - v[k - 1]).powi(2)).sum();
    let best = mu + dv2 / (2.0 * g * d);
    assert!(
        c * (n - 4) as f64 <= mu * g * h,
        "precondition: the parabola's pushes stay positive"
    );
    assert!(
        (p.objective - best).abs() <= 1e-8 * best,
        "objective {} against the analytic {best}",
        p.objective
    );
    for (k, (vk, want)) in p.v.iter().map(|v| v[0]).zip(&v).enumerate() {
        assert!((vk - want).abs() < 1e-6, "v[{k}] = {vk}, parabola {want}");
    }
    // The cost of transport recomputed from the trajectory (`u[k - 1]` acts over the interval
    // ending at knot k): |u v| split exactly.
    assert_eq!(p.u.len(), n - 1);
    let cot: f64 = (1..n)
        .map(|k| h * (p.u[k - 1][0] * p.v[k][0]).abs())
        .sum::<f64>()
        / (g * d);
    assert!(
        (cot - p.objective).abs() <= 1e-9,
        "recomputed {cot} against the objective {}",
        p.objective
    );
    assert!(
        (1..n - 1).all(|k| p.u[k - 1][0] >= -1e-9),
        "no push is negative"
    );
}

/// A periodic slide: x free, x advanced at least 0.5 m, starting on the ground (v free).
const PERIODIC: &str = "[periodic]\nfree = [\"x\"]\nstride = { coordinate = \"x\", min = 0.5 }\n\n";

/// A periodic slide (eqs. 38 and 40: the last state equals the first but for the free x, and
/// x advances at least 0.5 m). With `v_N-1 = v_0` the telescoped kinetic term is
/// `(m/2) sum (dv)^2 >= 0` and the work is at least `mu m g d`: the optimum is a steady slide,
/// `v = d / ((N-1) h)` at every knot, with cost of transport exactly `mu`.
#[test]
fn the_least_cost_of_transport_periodic_slide_is_steady() {
    let (n, h, mu, d) = (20usize, 0.05, 0.5, 0.5);
    let head = brick_pt("", n, "h = 0.05").replace("v = [0.0, 0.0]\n", "");
    let text = format!("{head}{PERIODIC}{}", COT.replace("DIST", "0.5"));
    let p = plan_text(&text, "brick_periodic.toml");
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    assert!(
        (p.objective - mu).abs() <= 1e-8,
        "objective {} against mu",
        p.objective
    );
    let v = d / ((n - 1) as f64 * h);
    for (k, s) in p.v.iter().enumerate() {
        assert!((s[0] - v).abs() < 1e-6, "v[{k}] = {}, steady {v}", s[0]);
    }
    assert!(
        (p.q[n - 1][0] - p.q[0][0] - d).abs() < 1e-8,
        "the stride is the least"
    );
}

/// `[periodic] speed`: the mean speed bound binds where the unbounded optimum is slower. A
/// 1 m push from rest to rest (the periodicity ties the last velocity to the first, at rest;
/// the stride asks for 1 m) with a free duration and the effort per second `sum u^2 h` as
/// cost. In continuous time a slide of `tau` seconds costs at least `(mu g)^2 tau + 12 d^2 /
/// tau^3` (friction all along it, the least squared acceleration), least at `tau* = (36 d^2 /
/// (mu g)^2)^(1/4) = 1.106 s`, and sticking costs nothing: the unbounded push takes at least
/// about 1.1 s. With a mean speed of at least 1.2 m/s the bound is active: `x / T = 1.2`.
#[test]
fn the_mean_speed_bound_binds_the_duration() {
    let n = 30;
    let task = |speed: &str| {
        let head = brick_pt("", n, "duration = [0.5, 3.0]\nduration_guess = 1.5");
        format!(
            "{head}[periodic]\nfree = [\"x\"]\nstride = {{ coordinate = \"x\", min = 1.0 }}\n{speed}\n\
             [cost]\ninput = 1.0\ninput_dt = true\nfriction = 1e-6\n\n\
             [guess]\nkind = \"interpolate\"\nvelocities = \"differences\"\n\n\
             [solver]\neps_schedule = [1e-2, 1e-4, 1e-6, 0.0]\n"
        )
    };
    let free = plan_text(&task(""), "brick_free_speed.toml");
    assert_eq!(free.status.as_str(), "optimal", "{}", free.message);
    let t_free = free.t[n - 1];
    assert!(
        t_free >= 1.0,
        "unbounded: T = {t_free}, the continuous slide alone takes 1.106 s"
    );
    let bound = plan_text(
        &task("speed = { coordinate = \"x\", min = 1.2 }"),
        "brick_speed.toml",
    );
    assert_eq!(bound.status.as_str(), "optimal", "{}", bound.message);
    let t = bound.t[n - 1];
    let x = bound.q[n - 1][0] - bound.q[0][0];
    // Active: exactly 1.2 m/s on average (the push may go farther than the stride's 1 m, in
    // more time: the effort per second trades distance for acceleration).
    assert!(
        x >= 1.0 - 1e-9 && (x / t - 1.2).abs() < 1e-7,
        "T = {t}, x = {x}"
    );
    assert!(t < 1.0, "the bound shortened the push: T = {t}");
    assert!(bound.objective > free.objective, "a bound that binds costs");
}
