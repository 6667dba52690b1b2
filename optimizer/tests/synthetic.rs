//! The trajectory-shaped synthetic MPCC of `sqp_bench scaling` at its largest size, N = 400
//! (2804 variables): a pendulum swing-up coupled with a point mass resting on the ground
//! (`optimizer::problems::synthetic`). The solve must end optimal, and the trajectory must
//! satisfy the backward-Euler dynamics, the contact complementarity and the boundary states,
//! all recomputed here from the returned variables. About 3 s in release mode.

use optimizer::problems::synthetic;
use optimizer::*;

const G: f64 = 9.81;

#[test]
fn the_swing_up_at_400_knots_is_solved_strictly_feasible() {
    let n = 400;
    let t = synthetic::swing_up(n);
    let mut st = MpccSettings::default();
    st.sqp.max_iter = 1000;
    let r = solve_mpcc(&t.builder, &st);
    assert_eq!(r.status(), SqpStatus::Optimal, "{}", r.sqp.message);
    // Before the J'J convexification left out bounds whose multiplier asks to release them,
    // this took 57 SQP iterations, its pieces creeping off a torque bound by ~1/rho each.
    assert!(r.iterations <= 30, "{} SQP iterations", r.iterations);

    let h = 2.0 / n as f64;
    let x = |k: usize| -> Vec<f64> { t.states[k].range().map(|i| r.x[i]).collect() };
    let u = |k: usize| -> Vec<f64> { t.inputs[k].range().map(|i| r.x[i]).collect() };
    let (x0, xf) = (x(0), x(n));
    assert!((x0[0] - 1.0).abs() < 1e-8 && x0[1..].iter().all(|v| v.abs() < 1e-8));
    let goal = [0.0, 0.0, std::f64::consts::PI, 0.0];
    assert!(
        xf.iter().zip(goal).all(|(a, b)| (a - b).abs() < 1e-8),
        "{xf:?}"
    );
    let mut effort = 0.0;
    for k in 0..n {
        let (a, b, w) = (x(k), x(k + 1), u(k));
        let res = [
            b[0] - a[0] - b[1] * h,
            b[1] - a[1] - (w[0] + w[2] - G) * h,
            b[2] - a[2] - b[3] * h,
            b[3] - a[3] - (w[1] - b[2].sin() * G) * h,
        ];
        assert!(
            res.iter().all(|v| v.abs() < 1e-6),
            "dynamics at {k}: {res:?}"
        );
        // Height and contact force: both non-negative, one of them zero.
        assert!(
            b[0] >= -1e-9 && w[2] >= -1e-9,
            "knot {k}: y {} force {}",
            b[0],
            w[2]
        );
        assert!(
            b[0].min(w[2]) < 1e-6,
            "knot {k}: y {} and force {}",
            b[0],
            w[2]
        );
        assert!(w[0].abs() <= 50.0 + 1e-9 && w[1].abs() <= 50.0 + 1e-9);
        effort += (w[0] * w[0] + w[1] * w[1]) * h + w[2] * w[2] * 1e-3 * h;
    }
    assert!(
        (effort - r.objective).abs() < 1e-6 * (1.0 + effort),
        "objective {} against {effort} recomputed",
        r.objective
    );
}
