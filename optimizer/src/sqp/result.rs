//! What a solve returns: [`SqpResult`] with its [`SqpStatus`] and [`Residuals`].

use super::log::IterationRecord;
use super::qp;

/// Why the solver stopped. Serialized and displayed in snake case (`"optimal"`,
/// `"locally_infeasible"`, ...). The default, numerical failure, is the status of a result
/// no solve has set.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SqpStatus {
    /// Scaled KKT residuals below `tol`.
    Optimal,
    /// Residuals below the acceptable level for several iterations (or the step stalled at an
    /// acceptable point).
    Acceptable,
    /// Converged to a stationary point of the infeasibility; `x` is the least infeasible point.
    LocallyInfeasible,
    /// Iteration limit.
    IterationLimit,
    /// Time limit.
    TimeLimit,
    /// NaN/Inf in the functions, repeated QP failure or line-search failure.
    #[default]
    NumericalFailure,
}

impl SqpStatus {
    /// The snake-case name (as serialized).
    pub fn as_str(&self) -> &'static str {
        match self {
            SqpStatus::Optimal => "optimal",
            SqpStatus::Acceptable => "acceptable",
            SqpStatus::LocallyInfeasible => "locally_infeasible",
            SqpStatus::IterationLimit => "iteration_limit",
            SqpStatus::TimeLimit => "time_limit",
            SqpStatus::NumericalFailure => "numerical_failure",
        }
    }
}

impl std::fmt::Display for SqpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// KKT residuals at the returned point (NaN when the solve stopped before evaluating them).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Residuals {
    /// Scaled stationarity.
    pub stationarity: f64,
    /// Unscaled max constraint violation.
    pub infeasibility: f64,
    /// Scaled complementarity.
    pub complementarity: f64,
}

/// Solver output.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SqpResult {
    /// Which solver ran.
    pub solver: &'static str,
    /// Which QP solver solved its subproblems ([`qp::QpSolver::name`]).
    pub qp_solver: &'static str,
    /// Why it stopped.
    pub status: SqpStatus,
    /// Human-readable reason.
    pub message: String,
    /// Final point (the least infeasible one for `LocallyInfeasible`).
    pub x: Vec<f64>,
    /// Objective at `x`.
    pub objective: f64,
    /// Constraint multipliers (IPOPT sign convention, unscaled).
    pub lambda: Vec<f64>,
    /// Bound multipliers (unscaled).
    pub mu: Vec<f64>,
    /// Final residuals.
    pub residuals: Residuals,
    /// SQP iterations.
    pub iterations: usize,
    /// Total QP interior-point iterations.
    pub qp_iterations: u64,
    /// Number of QPs solved.
    pub qp_solves: usize,
    /// QPs of `qp_solves` solved by the active-set shortcut (no interior-point iterations).
    pub active_set_solves: usize,
    /// Wall time (s).
    pub time: f64,
    /// Time inside the QP solver (s).
    pub qp_time: f64,
    /// Of `qp_time`, the active-set shortcut's (s).
    pub shortcut_time: f64,
    /// QPs the reduced interior point handed to Clarabel.
    pub qp_fallbacks: usize,
    /// Time in function/derivative evaluation (s).
    pub eval_time: f64,
    /// Dimensions of the QP subproblem and the fill of its KKT factor (zero if the solve
    /// stopped before setting it up).
    pub qp_size: qp::QpSize,
    /// The iteration log.
    pub log: Vec<IterationRecord>,
}
