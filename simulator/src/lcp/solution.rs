//! Settings and results of the Lemke solver: [`LemkeSettings`], [`LcpStatus`],
//! [`LcpSolution`], [`LcpResiduals`].

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LcpStatus {
    /// `z >= 0`, `w = M z + q >= 0`, `z' w = 0` within the tolerance (see the residuals).
    Solved,
    /// The entering column had no positive entry: Lemke's method stopped on a secondary ray
    /// without a solution. For a copositive-plus `M` this proves the LCP has no solution.
    RayTermination,
    /// [`LemkeSettings::max_pivots`] pivots were made without termination.
    PivotLimit,
    /// A basis was numerically singular, or its basic solution stayed inaccurate after a
    /// fresh factorisation, or the final point failed the residual checks. (Also the status
    /// of a default-constructed [`LcpSolution`], before any solve.)
    #[default]
    NumericalFailure,
}

impl LcpStatus {
    /// The snake_case name used in JSON output: `"solved"`, `"ray_termination"`,
    /// `"pivot_limit"`, `"numerical_failure"`.
    pub fn as_str(self) -> &'static str {
        match self {
            LcpStatus::Solved => "solved",
            LcpStatus::RayTermination => "ray_termination",
            LcpStatus::PivotLimit => "pivot_limit",
            LcpStatus::NumericalFailure => "numerical_failure",
        }
    }
}

impl std::fmt::Display for LcpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Settings of [`LemkeSolver`](super::LemkeSolver). Tolerances are relative: `w` is measured
/// against the scale
/// `s_w = max(1, max|q_i|, max|M_ij| max|z_i|)` and `z` against `s_z = max(1, max|z_i|)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LemkeSettings {
    /// Maximum number of pivots, counting the first one where `z0` enters. Default 10 000
    /// (Murty's exponential examples need `2^n - 1`).
    pub max_pivots: usize,
    /// Feasibility tolerance: a point is accepted as a solution when `min z >= -tol s_z`,
    /// `min w >= -tol s_w`, `max |z_i w_i| <= tol s_w s_z` and `max |w - (M z + q)| <= tol s_w`;
    /// the same test accepts a warm-start basis. Default `1e-9`.
    pub tolerance: f64,
    /// An entry `alpha_i` of the entering column in the current basis counts as positive in
    /// the ratio test only when `alpha_i > pivot_tolerance * max(1, max|alpha|)`. Default
    /// `1e-12`.
    pub pivot_tolerance: f64,
    /// The covering vector `d` (all entries positive, length n). `None` (the default) means
    /// all ones.
    pub covering_vector: Option<Vec<f64>>,
    /// Refactor the basis from scratch after this many eta updates. Default 32.
    pub refactor_period: usize,
    /// Refactor when the basic solution's residual `max|B x_B - q|` exceeds this times
    /// `1 + max|q| + max|M| max|x_B|`; checked after every pivot. Default `1e-10`.
    pub refactor_tolerance: f64,
}

impl Default for LemkeSettings {
    fn default() -> Self {
        LemkeSettings {
            max_pivots: 10_000,
            tolerance: 1e-9,
            pivot_tolerance: 1e-12,
            covering_vector: None,
            refactor_period: 32,
            refactor_tolerance: 1e-10,
        }
    }
}

/// The numbers that justify a result, recomputed from the returned `z` and `w`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LcpResiduals {
    /// `min_i z_i` (0 for n = 0).
    pub min_z: f64,
    /// `min_i w_i` (0 for n = 0).
    pub min_w: f64,
    /// `max_i |z_i w_i|`.
    pub complementarity: f64,
    /// `max_i |w_i - (M z + q + d z0)_i|`, with `w` as returned and `z0` the artificial
    /// variable (zero unless the status is not `Solved`).
    pub linear: f64,
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LcpSolution {
    /// How the solve ended.
    pub status: LcpStatus,
    /// `z` (for a non-solved status: the last almost-complementary point).
    pub z: DVector<f64>,
    /// `w` from the final basis (`w_i = 0` exactly when `z_i` is basic); compare with
    /// `M z + q` through [`LcpResiduals::linear`].
    pub w: DVector<f64>,
    /// Number of pivots (0 for `q >= 0` and for an accepted warm start).
    pub pivots: usize,
    /// Residuals of the returned point.
    pub residuals: LcpResiduals,
    /// True when the warm-start basis was accepted and no pivoting was needed.
    pub warm_started: bool,
    /// The final complementary basis: `basis[i]` is true when `z_i` is basic (for `Solved`;
    /// otherwise the basic `z_i` of the last basis). Pass it to
    /// [`LemkeSolver::solve_warm`](super::LemkeSolver::solve_warm)
    /// for the next, similar problem.
    pub basis: Vec<bool>,
    /// Value of the artificial variable `z0` at the end (0 when solved).
    pub artificial: f64,
    /// Pivots whose minimum-ratio test had a tie resolved by the lexicographic rule.
    pub degenerate_pivots: usize,
    /// Basis factorisations made (the initial one included).
    pub refactorizations: usize,
}
