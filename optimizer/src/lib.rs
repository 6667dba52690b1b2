//! # optimizer
//!
//! A sparse SQP solver for nonlinear programs and mathematical programs with
//! complementarity constraints (MPCCs), built for contact-implicit trajectory optimisation
//! (Posa, Cantu & Tedrake). QP subproblems are solved by Clarabel, sparse factorisations
//! (Hessian convexification) by faer, derivatives come from num-dual.
//!
//! - [`nlp`]: the [`Nlp`] trait and sparse helpers.
//! - [`ad`]: generic-scalar [`Residual`]s and their AD derivatives.
//! - [`builder`]: the block-structured [`ProgramBuilder`] (implements [`Nlp`] once built) and
//!   the complementarity [`Reformulation`]s it applies.
//! - [`stationarity`]: the MPCC's strong and weak stationarity certificate and piece NLPs.
//! - [`mpcc`]: the eps schedule and the piecewise strategy ([`solve_mpcc`]).
//! - [`sqp`]: the SQP method ([`SqpSolver`], [`SqpSettings`], [`SqpResult`]) and its QP seam
//!   ([`sqp::qp::QpSolver`]).
//! - [`transcription`]: task file -> NLP -> plan (the paper's method).
//! - `problems` (feature `test-problems`, on by default): Hock-Schittkowski, MacMPEC and
//!   synthetic test problems.
//! - `ipopt` (feature `ipopt`): IPOPT on the same [`Nlp`]s, for side-by-side benchmarks.
//!
//! The defaults and the measurements behind them are in docs/solver.md (`sqp_bench compare`,
//! `task_bench`).
//!
//! ```
//! use optimizer::*;
//! residual!(Obj, 1, |x, out| { out[0] = (x[0] - 1.0) * (x[0] - 1.0) + (x[1] - 2.0) * (x[1] - 2.0); });
//! residual!(linear Id, 1, |x, out| { out[0] = x[0]; });
//! let mut b = ProgramBuilder::new();
//! let x = b.add_variables("x", 2);
//! b.add_cost(&[x], Obj);
//! b.add_complementarity(&[x.at(0)], Id, &[x.at(1)], Id);
//! let r = solve_mpcc(&b, &MpccSettings::default());
//! assert_eq!(r.status(), SqpStatus::Optimal);
//! ```

pub mod ad;
pub mod builder;
#[cfg(feature = "ipopt")]
pub mod ipopt;
pub mod mpcc;
pub mod nlp;
#[cfg(feature = "test-problems")]
pub mod problems;
pub mod sqp;
pub mod stationarity;
pub mod transcription;

pub use ad::{Affine, AnyResidual, Residual, Scalar};
pub use builder::{
    ComplementarityId, ConstraintId, CostId, Program, ProgramBuilder, VarBlock, Violation,
};
pub use mpcc::{
    solve_mpcc, solve_mpcc_observed, MpccResult, MpccSettings, Reformulation, StageSummary,
};
pub use nlp::Nlp;
pub use sqp::log::{IterationObserver, IterationRecord};
pub use sqp::{HessianMode, Residuals, SqpResult, SqpSettings, SqpSolver, SqpStatus};
