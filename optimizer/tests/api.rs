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
    assert_eq!(line.split_whitespace().count() >= 11, true);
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
