//! `ctopt lcp solve FILE.json`: solve one LCP with Lemke's method and print the result.
//!
//! Input: `{"M": [[...], ...], "q": [...]}` (M row-major, square). Output on stdout:
//! `{"status": "solved" | "ray_termination" | "pivot_limit" | "numerical_failure",
//!   "z": [...], "w": [...], "pivots": N, "residuals": {"min_z", "min_w",
//!   "max_complementarity", "max_linear", "artificial"}}`. For a non-solved status `z`, `w`
//! are Lemke's last almost-complementary point, with `w = M z + q + artificial` (the covering
//! vector is all ones). `regularized` says the solution came from the basis of the
//! regularised LCP (`--regularization`, the time-stepper's fallback).
//! Exit code: 0 when solved, 1 for any other status, 2 for bad input (message on stderr
//! naming the file and the problem).
use serde::Serialize;
use simulator::lcp::{LcpProblem, LcpStatus, LemkeSettings, LemkeSolver};
use std::path::Path;
use std::process::ExitCode;

/// The printed result, fields in this order.
#[derive(Serialize)]
struct Output<'a> {
    status: &'static str,
    z: &'a [f64],
    w: &'a [f64],
    pivots: usize,
    regularized: bool,
    residuals: Residuals,
}

/// Residuals of the printed point (`w` is the basis value; `max_linear` compares it with
/// `M z + q + artificial`, where `artificial` is Lemke's `z0`, zero when solved).
#[derive(Serialize)]
struct Residuals {
    min_z: f64,
    min_w: f64,
    max_complementarity: f64,
    max_linear: f64,
    artificial: f64,
}

/// The default pivot limit of `ctopt lcp solve` for an LCP of size `n`:
/// `min(max(10 000, 2^(n+1)), 1 000 000)`.
///
/// Lemke's method needs `2^n - 1` pivots on Murty's and Fathi's exponential instances, its
/// known worst case; `2^(n+1)` covers them with room up to n = 18 (n = 19 needs 524 287 and
/// is covered by the cap too). The cap keeps a cycling or degenerate run of a large problem
/// bounded; LCPs from contact problems take O(n) pivots. `--max-pivots` sets any other limit.
pub fn default_max_pivots(n: usize) -> usize {
    const FLOOR: usize = 10_000;
    const CAP: usize = 1_000_000;
    let exponential = if n + 1 >= 20 { CAP } else { 1usize << (n + 1) };
    exponential.clamp(FLOOR, CAP)
}

/// Runs `ctopt lcp solve` on `path`, with at most `max_pivots` pivots (`None`:
/// [`default_max_pivots`] of the problem's size).
pub fn run_solve(path: &Path, regularization: f64, max_pivots: Option<usize>) -> ExitCode {
    if max_pivots == Some(0) {
        eprintln!("ctopt lcp solve: --max-pivots must be at least 1, got 0");
        return ExitCode::from(2);
    }
    if !(regularization.is_finite() && regularization >= 0.0) {
        eprintln!(
            "ctopt lcp solve: --regularization must be finite and >= 0, got {regularization}"
        );
        return ExitCode::from(2);
    }
    let problem = match LcpProblem::from_json_file(path) {
        Ok(p) => p,
        Err(simulator::lcp::LcpError::Io { source, .. }) => {
            eprintln!(
                "ctopt lcp solve: {}: cannot read the file: {source}",
                path.display()
            );
            return ExitCode::from(2);
        }
        Err(e) => {
            eprintln!("ctopt lcp solve: {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let mut solver = LemkeSolver::new(LemkeSettings {
        max_pivots: max_pivots.unwrap_or_else(|| default_max_pivots(problem.dim())),
        ..LemkeSettings::default()
    });
    let mut s = match solver.solve(&problem) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("ctopt lcp solve: {}: {e}", path.display());
            return ExitCode::from(2);
        }
    };
    let regularized = match solver.fallback(&problem, regularization, &mut s) {
        Ok(solved) => solved,
        Err(e) => {
            eprintln!(
                "ctopt lcp solve: {}: --regularization {regularization}: {e}",
                path.display()
            );
            return ExitCode::from(2);
        }
    };
    let r = &s.residuals;
    let out = Output {
        status: s.status.as_str(),
        z: s.z.as_slice(),
        w: s.w.as_slice(),
        pivots: s.pivots,
        regularized,
        residuals: Residuals {
            min_z: r.min_z,
            min_w: r.min_w,
            max_complementarity: r.complementarity,
            max_linear: r.linear,
            artificial: s.artificial,
        },
    };
    println!(
        "{}",
        serde_json::to_string(&out).expect("serialise the result")
    );
    if s.status == LcpStatus::Solved {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
