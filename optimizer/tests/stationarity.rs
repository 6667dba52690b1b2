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
    // The one-QP residual the piece solves use is the same number.
    let alone = optimizer::stationarity::strong_residual(&problem(), &[0.0, 0.0], 1e-9);
    assert!((alone - 1.0).abs() < 1e-6, "{alone}");
}

#[test]
fn a_non_stationary_feasible_point_is_not_certified() {
    let s = certify(&problem(), &[0.5, 0.0], 1e-9);
    assert!(s.strong > 0.4 && s.weak > 0.4, "{s:?}");
}

residual!(linear Shifted, 1, |x, out| { out[0] = x[0] - 0.5; });

#[test]
fn a_piece_turns_single_variable_sides_into_bounds() {
    use optimizer::stationarity::{piece, Branch};
    // 0 <= x _|_ y >= 0 (both sides single variables) and 0 <= x - 0.5 _|_ y >= 0 (G shifted).
    let mut b = problem();
    let v = b.blocks[0].1;
    b.add_complementarity(&[v.at(0)], Shifted, &[v.at(1)], Id);
    let p = piece(&b, &[1.0, 0.0], &[vec![Branch::H], vec![Branch::H]]);
    let (xl, xu) = p.bounds();
    // y = 0 fixed by its bounds, x >= 0 from the G side of the first pair.
    assert_eq!((xl[1], xu[1]), (0.0, 0.0));
    assert_eq!((xl[0], xu[0]), (0.0, f64::INFINITY));
    // Rows G, H, G, H: the single-variable sides are free rows, the shifted one stays a row.
    let bounds: Vec<(f64, f64)> = p.constraints.iter().map(|c| (c.lb[0], c.ub[0])).collect();
    let free = (f64::NEG_INFINITY, f64::INFINITY);
    assert_eq!(bounds, vec![free, free, (0.0, f64::INFINITY), free]);
    // Solving the piece gives the branch's optimum x = 1, y = 0.
    let prog = p.build(Reformulation::Slack);
    let r = SqpSolver::new(SqpSettings::default()).solve(&prog);
    assert_eq!(r.status, SqpStatus::Optimal, "{}", r.message);
    assert!(
        (r.x[0] - 1.0).abs() < 1e-8 && r.x[1].abs() < 1e-12,
        "{:?}",
        r.x
    );
}

residual!(Square, 1, |x, out| {
    out[0] = x[0] * x[0];
});

/// Like phi(q) at a waypoint knot: `0 <= q^2 _|_ lambda >= 0` with `q` fixed at 0.2 by its
/// bounds. At the relaxed point lambda = 0.05 > 0.04 = q^2 the smaller side is G = q^2, but
/// it cannot move, so the only feasible branch is lambda = 0.
#[test]
fn a_side_of_fixed_variables_away_from_zero_is_never_the_branch() {
    use optimizer::stationarity::{branches_at, Branch};
    let mut b = ProgramBuilder::new();
    let q = b.add_variables("q", 1);
    let l = b.add_variables("lambda", 1);
    b.add_complementarity(&[q], Square, &[l], Id);
    // Free q: the smaller side (q^2 = 0.04 < 0.05) is the branch.
    assert_eq!(branches_at(&b, &[0.2, 0.05]), vec![vec![Branch::G]]);
    b.set_bounds(q, 0.2, 0.2);
    assert_eq!(branches_at(&b, &[0.2, 0.05]), vec![vec![Branch::H]]);
    // Fixed at zero, q^2 = 0 is a feasible branch again.
    b.set_bounds(q, 0.0, 0.0);
    assert_eq!(branches_at(&b, &[0.0, 0.05]), vec![vec![Branch::G]]);
    // A minimum force: lambda >= 0.5 is never the side held at zero, even when smaller.
    b.set_bounds(q, -10.0, 10.0);
    assert_eq!(branches_at(&b, &[1.0, 0.6]), vec![vec![Branch::H]]);
    b.set_bounds(l, 0.5, f64::INFINITY);
    assert_eq!(branches_at(&b, &[1.0, 0.6]), vec![vec![Branch::G]]);
}
