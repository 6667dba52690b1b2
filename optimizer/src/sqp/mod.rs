//! Line-search SQP with an elastic l1 QP subproblem and an l1 exact penalty merit.
//!
//! Each iteration:
//! 1. Hessian: the exact Lagrangian Hessian, convexified by `rho J_A'J_A` over the active set
//!    (`convexify`), per-block eigenvalue clipping and `delta I` (`hessian`), or per-block
//!    damped BFGS ([`HessianMode`]).
//! 2. QP: `min g'd + d'Bd/2 + nu sum(v+w)` s.t. `cl <= c + Jd + v - w <= cu`, bounds on
//!    `x + d`, `v, w >= 0` (elastic mode: never infeasible), solved by a [`qp::QpSolver`]
//!    ([`qp::ElasticQpSolver`]: Clarabel or the reduced-KKT interior point behind the
//!    active-set shortcut).
//! 3. Steering: if the elastic slacks are active, a QP with a very large penalty gives the
//!    best achievable linearised infeasibility; `nu` grows (x10) until the step achieves at
//!    least a fraction ([`SqpSettings::steering_fraction`]) of that decrease
//!    (Byrd-Nocedal-Waltz). No achievable decrease while
//!    infeasible means a stationary point of the infeasibility: locally infeasible.
//! 4. Line search: Armijo backtracking on `phi = f + nu ||viol||_1` against the QP model
//!    reduction, with up to `max_soc` second-order corrections when the full step is rejected
//!    (Maratos).
//! 5. Termination on scaled KKT residuals.
//!
//! Objective and constraint rows are scaled at the starting point so that the largest
//! gradient entry is at most [`SqpSettings::scale_max_gradient`] (IPOPT's rule); all
//! reported residuals and multipliers are unscaled, except stationarity and complementarity
//! which are measured on the scaled problem (divided by IPOPT's multiplier-size factor).
//!
//! The loop ([`SqpSolver::solve_from`]) is one list of named steps over the solve's state
//! (`solver`): evaluate the KKT residuals, log, check convergence, update the penalty, check
//! the limits, form the Hessian, solve the QP, steer, line search, then accept or reject the
//! step; every exit goes through one `finish`.

mod convexify;
pub mod hessian;
pub mod log;
pub mod merit;
pub mod qp;
mod result;
mod settings;
mod solver;

pub use result::{Residuals, SqpResult, SqpStatus};
pub use settings::{HessianMode, QpMethod, SqpSettings};
pub use solver::{IterationObserverBox, SqpSolver};

/// `a . b`.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `max |v_i|` (0 for an empty vector).
pub(crate) fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, &b| a.max(b.abs()))
}
