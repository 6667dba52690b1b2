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

/// The head of a point-brick (`brick_pt`) task: `knots`, top-level keys `top` (e.g. gravity),
/// the `[time]` table's lines and the start at rest at the origin; tables follow.
pub fn brick_pt(top: &str, knots: usize, time: &str) -> String {
    format!(
        "model = \"brick_pt\"\nknots = {knots}\njoint_limits = \"bounds\"\n\
         effort_limits = false\n{top}\n[time]\n{time}\n\n{AT_REST}"
    )
}

/// `[initial]` at rest at the origin (brick_pt).
pub const AT_REST: &str = "[initial]\nq = [0.0, 0.0]\nv = [0.0, 0.0]\n\n";

/// `[final]` 1 m along x, at rest (brick_pt).
pub const ONE_METRE_ON: &str = "[final]\nq = [1.0, 0.0]\nv = [0.0, 0.0]\n\n";

/// Parses a task text (model files relative to the working directory) and plans it with the
/// settings of its `[solver]` table.
pub fn plan_text(text: &str, name: &str) -> optimizer::transcription::Plan {
    use optimizer::transcription::{plan, settings_for, Task};
    let lt = Task::parse(text, name, std::path::Path::new("."))
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    plan(&lt, &settings_for(&lt), None).unwrap_or_else(|e| panic!("{name}: {e}"))
}
