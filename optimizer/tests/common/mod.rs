#![allow(dead_code)]
use optimizer::problems::TestProblem;
use optimizer::*;

/// Solves a test problem with the default settings and checks, in order: the status, the
/// objective against the published optimum (1e-6 relative), the objective and the
/// feasibility recomputed directly from the residuals.
pub fn check(p: TestProblem) {
    check_with(p, &MpccSettings::default())
}

pub fn check_with(p: TestProblem, st: &MpccSettings) {
    let r = solve_mpcc(&p.builder, st);
    eprintln!(
        "{:<12} status {:?} f {:.10} f* {:.10} iters {} time {:.4}s",
        p.name,
        r.status(),
        r.objective,
        p.fstar,
        r.iterations,
        r.time
    );
    assert_eq!(r.status(), SqpStatus::Optimal, "{}: status", p.name);
    let tol = 1e-6 * p.fstar.abs().max(1.0);
    assert!(
        (r.objective - p.fstar).abs() <= tol,
        "{}: f = {} but f* = {}",
        p.name,
        r.objective,
        p.fstar
    );
    let f_direct = p.eval_objective(&r.x);
    assert!(
        (f_direct - p.fstar).abs() <= tol,
        "{}: direct f = {}",
        p.name,
        f_direct
    );
    let viol = p.eval_violation(&r.x);
    assert!(viol <= 1e-6, "{}: violation {}", p.name, viol);
}
