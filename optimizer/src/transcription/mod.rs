//! Contact-implicit trajectory optimization (paper section 3): a task file in, a strictly
//! feasible trajectory out, with no mode schedule given.
//!
//! * [`task`]: the TOML task format ([`Task`], [`LoadedTask`]).
//! * [`build`]: the transcription ([`Transcription`]): per knot `q, v`, and for knots
//!   1..N-1 inputs, contact forces `lambda_z, lambda_x+, lambda_x-, gamma` and joint-limit
//!   impulses; backward-Euler dynamics (eq. 7); complementarity (eqs. 8-16 in the polyhedral
//!   form 30-34, 17-19) as first-class pairs reformulated by the MPCC driver.
//! * [`residuals`]: the generic-scalar residuals.
//! * [`plan`]: solving, and the [`Plan`] with recomputed residuals and modes.

pub mod build;
pub mod gait;
pub mod plan;
pub mod residuals;
pub mod task;

pub use build::Transcription;
pub use plan::{evaluate, plan, settings_for, IntervalModes, Plan, PlanPeriodic, PlanResiduals};
pub use task::{LoadedTask, Task, TaskError};
