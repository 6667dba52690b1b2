//! Builder, observer and result API.
use optimizer::*;

residual!(Obj, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 2.0) * (x[1] - 2.0);
});
residual!(linear Sum, 1, |x, o| { o[0] = x[0] + x[1]; });
residual!(linear Id, 1, |x, o| { o[0] = x[0]; });

#[test]
fn builder_observer_and_log() {
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 2);
    b.set_initial(x, &[5.0, -3.0]);
    b.add_cost(&[x], Obj);
    b.add_constraint(&[x], Sum, &[-f64::INFINITY], &[2.0]);
    assert_eq!(b.num_vars(), 2);
    assert_eq!(b.constraints.len(), 1);
    let prog = b.build(Reformulation::Slack);
    assert_eq!(prog.n(), 2);
    assert_eq!(prog.m(), 1);
    let mut seen = Vec::new();
    let res = {
        let mut s = SqpSolver::new(SqpSettings::default());
        s.add_observer(|r: &IterationRecord| seen.push(r.iter));
        s.solve(&prog)
    };
    assert_eq!(res.status, SqpStatus::Optimal);
    assert_eq!(res.solver, "ctopt-sqp");
    // min (x-1)^2 + (y-2)^2 s.t. x + y <= 2: x = 0.5, y = 1.5, lambda = 1.
    assert!((res.x[0] - 0.5).abs() < 1e-7 && (res.x[1] - 1.5).abs() < 1e-7);
    assert!(
        (res.lambda[0] - 1.0).abs() < 1e-6,
        "lambda {:?}",
        res.lambda
    );
    assert_eq!(seen.len(), res.log.len());
    assert_eq!(seen.last().copied(), Some(res.iterations));
    let line = optimizer::sqp::log::format_record(res.log.last().unwrap());
    assert!(line.split_whitespace().count() >= 11, "{line}");
}

#[test]
fn complementarity_stages_and_bfgs_option() {
    // min (x-1)^2 + (y-2)^2 s.t. 0 <= x _|_ y >= 0: solution (0, 2), f = 1.
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 2);
    b.add_cost(&[x], Obj);
    b.add_complementarity(&[x.at(0)], Id, &[x.at(1)], Id);
    for hess in [HessianMode::Exact, HessianMode::Bfgs] {
        for piecewise in [true, false] {
            let mut st = MpccSettings::default();
            st.sqp.hessian = hess;
            st.piecewise = piecewise;
            let r = solve_mpcc(&b, &st);
            assert_eq!(r.status(), SqpStatus::Optimal, "{hess:?} {piecewise}");
            assert!(
                (r.objective - 1.0).abs() < 1e-6,
                "{hess:?} {piecewise}: {}",
                r.objective
            );
            assert!(r.complementarity < 1e-6);
            assert_eq!(r.stages[0].parameter, st.eps_schedule[0]);
            if piecewise {
                // The first stage identifies a branch; a piece NLP (after any flips) is the last solve.
                assert_eq!(r.stages.last().unwrap().parameter, 0.0);
                assert!(r.sqp.message.contains("piece NLP"), "{}", r.sqp.message);
            } else {
                assert!(r.stages.len() >= st.eps_schedule.len());
            }
        }
    }
}

residual!(Circle, 1, |x, o| {
    o[0] = x[0] * x[0] + x[1] * x[1];
});
residual!(linear SumCost, 1, |x, o| { o[0] = x[0] + x[1]; });

/// Iterations to solve min x + y s.t. x^2 + y^2 = 2 (optimum (-1, -1), lambda = 1/2) from
/// (1.5, -0.5), starting with a penalty a million times the multiplier and no second-order correction.
fn circle_with_large_penalty(decreases: usize) -> SqpResult {
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 2);
    b.set_initial(x, &[std::f64::consts::SQRT_2, 0.0]);
    b.add_cost(&[x], SumCost);
    b.add_constraint(&[x], Circle, &[2.0], &[2.0]);
    let prog = b.build(Reformulation::Slack);
    let st = SqpSettings {
        penalty_init: 1e6,
        penalty_decreases: decreases,
        max_iter: 300,
        // Without the second-order correction, which hides the effect on a problem this small.
        second_order_correction: false,
        verbose: std::env::var_os("CIRCLE_LOG").is_some(),
        ..Default::default()
    };
    SqpSolver::new(st).solve(&prog)
}

#[test]
fn an_oversized_penalty_is_lowered_near_feasibility() {
    // Along the curved constraint the merit with nu = 1e6 sees mostly the O(|d|^2) violation,
    // so steps are cut; lowered to 2 |lambda| the method converges in a few iterations.
    let fast = circle_with_large_penalty(10);
    assert_eq!(fast.status, SqpStatus::Optimal, "{}", fast.message);
    assert!((fast.x[0] + 1.0).abs() < 1e-6 && (fast.x[1] + 1.0).abs() < 1e-6);
    assert!(
        (fast.lambda[0].abs() - 0.5).abs() < 1e-5,
        "{:?}",
        fast.lambda
    );
    assert!(fast.iterations < 40, "{} iterations", fast.iterations);
    let slow = circle_with_large_penalty(0);
    assert!(
        5 * fast.iterations < slow.iterations,
        "with the decrease {} iterations, without {} ({:?})",
        fast.iterations,
        slow.iterations,
        slow.status
    );
}

/// The violation report names the bound, constraint or pair and its element, largest first.
#[test]
fn the_worst_violations_are_named_and_ordered() {
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 2);
    b.set_bounds(x, 0.0, 1.0);
    b.add_named_constraint("sum", &[x], Sum, &[-f64::INFINITY], &[1.5]);
    b.add_named_complementarity("pair", &[x.at(0)], Id, &[x.at(1)], Id);
    // x = (1.25, 1): x[0] above its bound by 0.25, the sum above 1.5 by 0.75, and
    // min(1.25, 1) = 1 off complementarity.
    let w = b.worst_violations(&[1.25, 1.0], 10);
    let got: Vec<(&str, f64)> = w.iter().map(|v| (v.what.as_str(), v.amount)).collect();
    assert_eq!(
        got,
        vec![("pair[0]", 1.0), ("sum[0]", 0.75), ("bound x[0]", 0.25)]
    );
    assert_eq!(w[1].to_string(), "sum[0] by 7.50e-1");
    // A feasible point has nothing to report; `count` truncates.
    assert!(b.worst_violations(&[0.0, 1.0], 10).is_empty());
    assert_eq!(b.worst_violations(&[1.25, 1.0], 1).len(), 1);
}

residual!(Obj3, 1, |x, o| {
    o[0] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 2.0) * (x[1] - 2.0) + (x[2] + 1.0) * (x[2] + 1.0);
});
residual!(linear Sum2, 1, |x, o| { o[0] = x[0] + x[1]; });

/// min (x-1)^2 + (y-2)^2 + (z+1)^2 s.t. x + y <= 2, z >= 0: optimum (1/2, 3/2, 0) with the
/// row's multiplier 1 and the bound's -2. A warm start on the active set but off the optimum,
/// (0.6, 1.4, 0) with lambda = 1 (as after an eps change), seeds the shortcut's first active
/// set: every QP of the solve is then solved by it, where without the seed the first QP is
/// Clarabel's. Both reach the optimum.
#[test]
fn a_warm_start_seeds_the_first_qp_active_set() {
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 3);
    b.set_bounds(x.at(2), 0.0, f64::INFINITY);
    b.add_cost(&[x], Obj3);
    b.add_constraint(&[x.at(0), x.at(1)], Sum2, &[-f64::INFINITY], &[2.0]);
    let prog = b.build(Reformulation::Slack);
    for seed in [true, false] {
        let st = SqpSettings {
            seed_active_set: seed,
            ..Default::default()
        };
        let r = SqpSolver::new(st).solve_from(&prog, &[0.6, 1.4, 0.0], Some(&[1.0]));
        assert_eq!(r.status, SqpStatus::Optimal, "seed {seed}: {}", r.message);
        let err = (r.x[0] - 0.5).abs() + (r.x[1] - 1.5).abs() + r.x[2].abs();
        assert!(err < 1e-8, "seed {seed}: x = {:?}", r.x);
        assert!(
            (r.lambda[0] - 1.0).abs() < 1e-6,
            "seed {seed}: {:?}",
            r.lambda
        );
        assert!(r.qp_solves >= 1);
        if seed {
            assert_eq!(r.active_set_solves, r.qp_solves, "every QP by the shortcut");
        } else {
            assert!(
                r.active_set_solves < r.qp_solves,
                "the first QP is Clarabel's"
            );
        }
    }
}

/// Finite but far bounds (`|x - bound|` of 1e9 and more) are constraints the QP must carry
/// without losing its accuracy: they used to make Clarabel fail (the point brick with
/// `base_x` in `[-1e9, 1e9]` ended in a numerical failure after 2 iterations), where 1e8 solved.
#[test]
fn far_finite_bounds_do_not_break_the_qp() {
    for far in [1e9, 1e12, 1e15] {
        let mut b = ProgramBuilder::new();
        let x = b.add_variables("x", 2);
        b.set_initial(x, &[5.0, -3.0]);
        b.set_bounds(x, -far, far);
        b.add_cost(&[x], Obj);
        b.add_constraint(&[x], Sum, &[-far], &[2.0]);
        let prog = b.build(Reformulation::Slack);
        let r = SqpSolver::new(SqpSettings::default()).solve(&prog);
        assert_eq!(
            r.status,
            SqpStatus::Optimal,
            "bounds {far:e}: {}",
            r.message
        );
        assert!(
            (r.x[0] - 0.5).abs() < 1e-7 && (r.x[1] - 1.5).abs() < 1e-7,
            "bounds {far:e}: {:?}",
            r.x
        );
    }
}

residual!(Quartic, 1, |x, o| {
    let d = x[0] - 3.0;
    o[0] = d * d * d * d + (x[1] - 1.0) * (x[1] - 1.0);
});

/// A program whose Hessian turns non-finite at its third evaluation.
struct NanHessianAt3 {
    p: Program,
    calls: std::cell::Cell<usize>,
}

impl Nlp for NanHessianAt3 {
    fn n(&self) -> usize {
        self.p.n()
    }
    fn m(&self) -> usize {
        self.p.m()
    }
    fn variable_bounds(&self, xl: &mut [f64], xu: &mut [f64]) {
        self.p.variable_bounds(xl, xu)
    }
    fn constraint_bounds(&self, cl: &mut [f64], cu: &mut [f64]) {
        self.p.constraint_bounds(cl, cu)
    }
    fn initial_point(&self, x: &mut [f64]) {
        self.p.initial_point(x)
    }
    fn objective(&self, x: &[f64]) -> f64 {
        self.p.objective(x)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        self.p.gradient(x, g)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        self.p.constraints(x, c)
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        self.p.jacobian_structure()
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) {
        self.p.jacobian_values(x, vals)
    }
    fn hessian_structure(&self) -> &[(usize, usize)] {
        self.p.hessian_structure()
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) {
        self.p.hessian_values(x, sigma, lambda, vals);
        self.calls.set(self.calls.get() + 1);
        if self.calls.get() == 3 {
            vals[0] = f64::NAN;
        }
    }
}

/// A failure in the middle of a solve is finalised like every other exit: the iterations
/// done, the log, and the multipliers of the last iterate (here of `x + y = 2`, where the
/// objective's gradient `-2 (y - 1)` at y < 1 asks for a positive multiplier), not zeros.
#[test]
fn a_mid_solve_failure_reports_the_iterations_and_multipliers() {
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 2);
    b.set_initial(x, &[0.0, 0.0]);
    b.add_cost(&[x], Quartic);
    b.add_constraint(&[x], Sum, &[2.0], &[2.0]);
    let nlp = NanHessianAt3 {
        p: b.build(Reformulation::Slack),
        calls: std::cell::Cell::new(0),
    };
    let res = SqpSolver::new(SqpSettings::default()).solve(&nlp);
    assert_eq!(res.status, SqpStatus::NumericalFailure, "{}", res.message);
    assert_eq!(res.message, "non-finite Hessian");
    assert_eq!(res.iterations, 2);
    assert_eq!(res.log.len(), 3);
    assert!(res.lambda[0].abs() > 1e-3, "lambda = {:?}", res.lambda);
    // The residuals are the third iterate's, as logged.
    let last = res.log.last().unwrap();
    assert_eq!(res.residuals.stationarity, last.stationarity);
    assert_eq!(res.residuals.infeasibility, last.infeasibility);
    assert!(res.residuals.infeasibility <= 1e-9);
}
