//! Iteration log: fixed columns, printed to stderr on request and passed to observers.

use super::qp::QpStatus;

/// One line of the iteration log.
#[derive(Clone, Debug, serde::Serialize)]
pub struct IterationRecord {
    /// Iteration number (0 is the starting point).
    pub iter: usize,
    /// Objective (unscaled).
    pub objective: f64,
    /// Max constraint/bound violation (unscaled).
    pub infeasibility: f64,
    /// Scaled stationarity residual.
    pub stationarity: f64,
    /// Scaled complementarity residual (multipliers times slacks).
    pub complementarity: f64,
    /// Step length alpha of the previous iteration (0 at the start).
    pub step: f64,
    /// Infinity norm of the previous step `alpha d`.
    pub step_norm: f64,
    /// l1 merit function value (scaled problem).
    pub merit: f64,
    /// Penalty parameter (elastic QP and merit).
    pub penalty: f64,
    /// Complementarity relaxation eps (NaN when not an MPCC stage).
    pub eps: f64,
    /// Status of the previous QP.
    pub qp_status: Option<QpStatus>,
    /// Interior-point iterations of the previous QP(s).
    pub qp_iterations: u32,
    /// Convexification of the previous iteration: `delta` of `H + delta I` (>= 0) or
    /// `-rho` of `H + rho J_A'J_A` (< 0).
    pub regularization: f64,
    /// Whether the previous Hessian had element blocks clipped to PSD.
    pub clipped: bool,
    /// Whether the previous step used a second-order correction.
    pub soc: bool,
    /// Elapsed seconds.
    pub time: f64,
}

/// Receives each iteration record.
pub trait IterationObserver {
    /// Called once per iteration, after the convergence test.
    fn on_iteration(&mut self, rec: &IterationRecord);
}

impl<F: FnMut(&IterationRecord)> IterationObserver for F {
    fn on_iteration(&mut self, rec: &IterationRecord) {
        self(rec)
    }
}

/// Header line matching [`format_record`].
pub fn header() -> String {
    format!(
        "{:>5} {:>14} {:>9} {:>9} {:>9} {:>8} {:>10} {:>8} {:>8} {:>6} {:>5} {:>9}",
        "iter",
        "objective",
        "infeas",
        "station",
        "compl",
        "step",
        "merit",
        "penalty",
        "eps",
        "qp",
        "qpit",
        "reg"
    )
}

/// One fixed-width line.
pub fn format_record(r: &IterationRecord) -> String {
    let eps = if r.eps.is_nan() {
        "-".to_string()
    } else {
        format!("{:8.1e}", r.eps)
    };
    format!(
        "{:>5} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>8.1e} {:>10.3e} {:>8.1e} {:>8} {:>6} {:>5} {:>9.1e}{}{}",
        r.iter,
        r.objective,
        r.infeasibility,
        r.stationarity,
        r.complementarity,
        r.step,
        r.merit,
        r.penalty,
        eps,
        r.qp_status.map(|s| s.label()).unwrap_or("-"),
        r.qp_iterations,
        r.regularization,
        if r.soc { " s" } else { "" },
        if r.clipped { " c" } else { "" }
    )
}
