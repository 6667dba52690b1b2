//! The MPCC stationarity certificate on problems whose stationary points are known.

use optimizer::stationarity::certify;
use optimizer::*;

residual!(Dist, 2, |x, out| {
    out[0] = (x[0] - 1.0) * (x[0] - 1.0);
    out[1] = (x[1] - 1.0) * (x[1] - 1.0);
});
residual!(linear Id, 1, |x, out| { out[0] = x[0]; });

fn problem() -> ProgramBuilder {
    // min (x-1)^2 + (y-1)^2  s.t.  0 <= x _|_ y >= 0.
    let mut b = ProgramBuilder::new();
    let v = b.add_variables("xy", 2);
    b.add_cost(&[v], Dist);
    b.add_complementarity(&[v.at(0)], Id, &[v.at(1)], Id);
    b
}

#[test]
fn the_two_local_minima_are_strongly_stationary() {
    let b = problem();
    for x in [[1.0, 0.0], [0.0, 1.0]] {
        let s = certify(&b, &x, 1e-9);
        assert!(s.strong < 1e-8 && s.weak < 1e-8, "{x:?}: {s:?}");
        assert_eq!(s.biactive, 0);
        assert!(s.feasibility < 1e-12);
    }
}

#[test]
fn the_biactive_origin_is_weakly_but_not_strongly_stationary() {
    // grad f = (-2, -2) = xi (1, 0) + eta (0, 1) needs xi = eta = -2 < 0.
    let s = certify(&problem(), &[0.0, 0.0], 1e-9);
    assert_eq!(s.biactive, 1);
    assert!(s.weak < 1e-8, "{s:?}");
    assert!(
        (s.strong - 1.0).abs() < 1e-6,
        "the best sign-constrained multipliers leave |r| = 2 of |grad f| = 2: {s:?}"
    );
}

#[test]
fn a_non_stationary_feasible_point_is_not_certified() {
    let s = certify(&problem(), &[0.5, 0.0], 1e-9);
    assert!(s.strong > 0.4 && s.weak > 0.4, "{s:?}");
}
