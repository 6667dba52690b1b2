//! Linear complementarity problems and Lemke's algorithm.
//!
//! Find `z >= 0` with `w = M z + q >= 0` and `z' w = 0`.
//!
//! ```
//! use nalgebra::{dmatrix, dvector};
//! use simulator::lcp::{LcpProblem, LcpStatus, LemkeSettings, LemkeSolver};
//!
//! let p = LcpProblem::new(dmatrix![2.0, 1.0; 1.0, 2.0], dvector![-5.0, -6.0]).unwrap();
//! let mut solver = LemkeSolver::new(LemkeSettings::default());
//! let s = solver.solve(&p).unwrap();
//! assert_eq!(s.status, LcpStatus::Solved);
//! assert!((s.z[0] - 4.0 / 3.0).abs() < 1e-12 && (s.z[1] - 7.0 / 3.0).abs() < 1e-12);
//! // Next time step: warm start from the previous basis (which z_i were basic).
//! let p2 = LcpProblem::new(dmatrix![2.0, 1.0; 1.0, 2.0], dvector![-5.1, -6.0]).unwrap();
//! let s2 = solver.solve_warm(&p2, &s.basis).unwrap();
//! assert!(s2.warm_started && s2.pivots == 0);
//! ```
//!
//! * [`problem`]: [`LcpProblem`] (validated `(M, q)`) and the JSON file format.
//! * [`lemke`]: [`LemkeSolver`], the algorithm.
//! * [`solution`]: [`LemkeSettings`], [`LcpSolution`], [`LcpStatus`], [`LcpResiduals`].
//! * `basis`: the LU factorisation of the basis with product-form (eta) updates.

mod basis;
mod json;
pub mod lemke;
pub mod problem;
pub mod solution;

pub use lemke::LemkeSolver;
pub use problem::LcpProblem;
pub use solution::{LcpResiduals, LcpSolution, LcpStatus, LemkeSettings};

use std::path::PathBuf;

/// Everything that can be wrong with an LCP's data, a file holding one, or solver settings.
#[derive(Debug, thiserror::Error)]
pub enum LcpError {
    /// `M` has a different number of rows and columns.
    #[error("M is {rows}x{cols}, not square")]
    NotSquare {
        /// Rows of M.
        rows: usize,
        /// Columns of M.
        cols: usize,
    },
    /// `q` does not match the size of `M`.
    #[error("q has length {len} but M is {n}x{n}")]
    QLength {
        /// Length of q.
        len: usize,
        /// Size of M.
        n: usize,
    },
    /// An entry of `M` is NaN or infinite.
    #[error("M[{row}][{col}] is {value}")]
    NonFiniteM {
        /// Row index (0-based).
        row: usize,
        /// Column index (0-based).
        col: usize,
        /// The offending value.
        value: f64,
    },
    /// An entry of `q` is NaN or infinite.
    #[error("q[{index}] is {value}")]
    NonFiniteQ {
        /// Index (0-based).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// The text is not valid JSON.
    #[error("not valid JSON: {0}")]
    Json(String),
    /// Valid JSON of the wrong form: missing field, wrong type, non-number entry, ragged rows.
    #[error("{0}")]
    Format(String),
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The settings do not fit the problem (covering vector, warm-start basis, tolerances).
    #[error("invalid settings: {0}")]
    Settings(String),
}
