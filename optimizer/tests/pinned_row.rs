//! A row held by the `J'J` convexification while the objective pulls it off its bound.
//!
//! `min -a/2 x^2 - b y + y^2/2  s.t.  x = 0,  y >= 0`, from `(0, 0)`, with `a = 5e5`,
//! `b = 1e-3`: the optimum is `(0, b)`, objective `-b^2/2`, and the row `y >= 0` is inactive.
//! The Hessian is indefinite in `x`, so the QP gets `H + rho J_A'J_A` with `rho = 1e6`, and
//! the row `y >= 0` lies in `A` while `y` is within `1e-7` of zero. Its `rho` term pulls `y`
//! back to the bound as hard as `b` pushes it off: at `y = b / rho = 1e-9` the QP step is
//! zero, the point is feasible and stationary with the row's multiplier `rho y = b` of the
//! wrong sign, and only the complementarity test fails. Without the release of such rows the
//! SQP sits there until its iteration limit (checked by mutation); the hopper's pieces reached
//! such points and ran into their iteration limits.
use optimizer::problems::TestProblem;
use optimizer::*;

const A: f64 = 5e5;
const B: f64 = 1e-3;

residual!(PinnedF, 1, |x, o| {
    o[0] = x[0] * x[0] * (-0.5 * A) - x[1] * B + x[1] * x[1] * 0.5;
});
residual!(linear PinnedX, 1, |x, o| { o[0] = x[0]; });
residual!(linear PinnedY, 1, |x, o| { o[0] = x[1]; });

#[test]
fn a_row_pinned_by_its_convexification_term_is_released() {
    let mut p = TestProblem::new("pinned_row", -0.5 * B * B);
    let inf = f64::INFINITY;
    let x = p.vars(2, -inf, inf, &[0.0, 0.0]);
    p.cost(&[x], PinnedF);
    p.con(&[x], PinnedX, 0.0, 0.0);
    p.con(&[x], PinnedY, 0.0, inf);
    let mut s = MpccSettings::default();
    s.sqp.max_iter = 50;
    let r = solve_mpcc(&p.builder, &s);
    assert_eq!(
        r.status(),
        SqpStatus::Optimal,
        "{:?}: {}",
        r.sqp.status,
        r.sqp.message
    );
    assert!(r.x[0].abs() < 1e-9, "x = {:?}", r.x);
    assert!((r.x[1] - B).abs() < 1e-9, "x = {:?}", r.x);
    assert!(
        (r.objective + 0.5 * B * B).abs() < 1e-12,
        "f = {}",
        r.objective
    );
}
