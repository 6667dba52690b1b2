//! The non-monotone merit test (`SqpSettings::nonmonotone`) on the Maratos example (Nocedal &
//! Wright, Example 15.4): `min 2 (x1^2 + x2^2 - 1) - x1` on the unit circle, optimum (1, 0)
//! with f* = -1. Near the optimum a full SQP step raises both f and the violation at second
//! order, so without a second-order correction the monotone l1-merit test cuts steps there;
//! compared against the largest of the last merits, the full steps pass.

use optimizer::problems::TestProblem;
use optimizer::{residual, solve_mpcc, MpccSettings, SqpStatus};

residual!(MaratosF, 1, |x, o| {
    o[0] = (x[0] * x[0] + x[1] * x[1] - 1.0) * 2.0 - x[0];
});
residual!(Circle, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
});

fn maratos() -> TestProblem {
    let mut p = TestProblem::new("maratos", -1.0);
    let x = p.vars(2, f64::NEG_INFINITY, f64::INFINITY, &[-1.5, 1.2]);
    p.cost(&[x], MaratosF);
    p.con(&[x], Circle, 0.0, 0.0);
    p
}

/// (status, objective, iterations, steps shorter than 1).
fn solve(memory: usize) -> (SqpStatus, f64, usize, usize) {
    let p = maratos();
    let mut st = MpccSettings::default();
    st.sqp.second_order_correction = false;
    st.sqp.nonmonotone = memory;
    let r = solve_mpcc(&p.builder, &st);
    let cut = r
        .sqp
        .log
        .iter()
        .filter(|l| l.iter > 0 && l.step < 1.0)
        .count();
    (r.status(), r.objective, r.iterations, cut)
}

#[test]
fn the_nonmonotone_test_takes_the_full_steps_the_monotone_one_cuts() {
    let (s1, f1, it1, cut1) = solve(1);
    let (s4, f4, it4, cut4) = solve(4);
    eprintln!("monotone: {it1} iterations, {cut1} cut; nonmonotone: {it4}, {cut4} cut");
    for (s, f) in [(s1, f1), (s4, f4)] {
        assert_eq!(s, SqpStatus::Optimal);
        assert!((f + 1.0).abs() <= 1e-6, "f = {f}, status {s:?}");
    }
    assert!(
        cut4 < cut1,
        "cut steps: {cut4} (memory 4) against {cut1} (monotone)"
    );
}
