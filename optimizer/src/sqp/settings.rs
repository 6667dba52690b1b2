//! [`SqpSettings`]: every option of the SQP with its default.

pub use super::qp::QpMethod;

/// How the QP Hessian is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HessianMode {
    /// Exact Lagrangian Hessian, convexified (`rho J_A'J_A`, per-block clipping, `delta I`;
    /// the `convexify` module).
    Exact,
    /// Per-block Powell-damped BFGS.
    Bfgs,
}

/// SQP settings. `Default` gives the documented defaults.
#[derive(Clone, Debug)]
pub struct SqpSettings {
    /// KKT tolerance for stationarity, feasibility (unscaled, max norm) and complementarity.
    /// Default `1e-6`.
    pub tol: f64,
    /// Acceptable level for stationarity and complementarity. Default `1e-4`.
    pub acceptable_tol: f64,
    /// Feasibility required for the acceptable status. Default `1e-6`.
    pub acceptable_feas_tol: f64,
    /// Consecutive acceptable iterations before stopping with `Acceptable`. Default 15.
    pub acceptable_iter: usize,
    /// Iteration limit. Default 500.
    pub max_iter: usize,
    /// Wall-clock limit in seconds. Default infinite. In [`crate::solve_mpcc`] it bounds the
    /// whole solve: every eps stage and piece gets what is left of it.
    pub time_limit: f64,
    /// Hessian approximation. Default [`HessianMode::Exact`].
    pub hessian: HessianMode,
    /// Initial penalty `nu` (scaled problem). Default 10 (the trajectory tasks set `1e4`,
    /// `transcription::settings_for`).
    pub penalty_init: f64,
    /// Largest penalty. Default `1e8`.
    pub penalty_max: f64,
    /// Gradient-based scaling of objective and rows. Default true.
    pub scaling: bool,
    /// Scaling target for the largest gradient entry. Default 100.
    pub scale_max_gradient: f64,
    /// Second-order correction when the full step is rejected. Default true.
    pub second_order_correction: bool,
    /// Most corrections tried in a row (each from the last corrected point). Default 4.
    pub max_soc: usize,
    /// Fraction of the best achievable decrease of the linearised infeasibility that a step
    /// must achieve before the penalty stops growing (steering rule). Default 0.1.
    pub steering_fraction: f64,
    /// Armijo constant. Default `1e-4`.
    pub armijo: f64,
    /// Maximum backtracking steps. Default 40.
    pub max_backtracks: usize,
    /// Smallest Hessian shift once a shift is needed. Default `1e-8`.
    pub delta_min: f64,
    /// The interior-point method of the QPs the active-set shortcut does not solve. Default
    /// [`QpMethod::Clarabel`]; [`QpMethod::Reduced`] (Mehrotra on the reduced KKT system,
    /// Clarabel where it fails) is faster on most shipped tasks but takes other paths on the
    /// finger tasks (docs/solver.md).
    pub qp_method: QpMethod,
    /// QP tolerance (the interior point's gap and feasibility, the shortcut's dual test).
    /// Default `1e-10`.
    pub qp_tol: f64,
    /// Convexify the exact Hessian first by `rho (J_A'J_A + I_bounds)` over the active rows
    /// and bounds (exact on the active set), falling back to `delta I`. Default true.
    pub convexify_jtj: bool,
    /// Largest `rho` tried. Default `1e6`.
    pub convexify_rho_max: f64,
    /// Print the iteration log to stderr. Default false.
    pub verbose: bool,
    /// With Clarabel: rebuild it for every solve instead of updating its data in place
    /// (disables the active-set shortcut). Default false.
    pub qp_rebuild: bool,
    /// Before each interior-point QP solve, try one KKT solve on the last QP's active set,
    /// kept only when it satisfies the full QP's KKT conditions. Default true.
    pub active_set_qp: bool,
    /// Working-set changes the active-set shortcut may make (one KKT solve each) before the
    /// QP goes to the interior point. Default 12.
    pub active_set_rounds: usize,
    /// In a warm-started solve (multipliers given), seed the shortcut's first active set from
    /// the starting point: the rows whose multiplier's sign holds them at (or pushes them
    /// beyond) a side and the bounds the point sits on. Default true.
    pub seed_active_set: bool,
    /// Proximal damping `sigma I` added to the QP Hessian, adapted like a trust radius: it
    /// grows tenfold (from `proximal_init`) after a step cut below `alpha = 1/8` or a failed
    /// line search and shrinks tenfold after a full step, to zero below `proximal_init`.
    /// Zero disables it. Default `1e-3` (a damping `sigma` scales a flat direction of
    /// curvature `k` to a fraction `k / (k + sigma)` of the Newton step).
    pub proximal_init: f64,
    /// How many recent merit values the Armijo test compares against: a step must lower the
    /// largest of the last `nonmonotone` values of `f + nu ||viol||_1` (recomputed at the
    /// current penalty; Grippo, Lampariello & Lucidi), so the merit may rise for a few
    /// iterations, a watchdog against the Maratos effect beside the second-order correction.
    /// Default 1: the monotone test.
    pub nonmonotone: usize,
    /// How often per solve the penalty may be lowered to ten times the largest multiplier when
    /// it exceeds a thousand times that. Default 10.
    pub penalty_decreases: usize,
    /// Largest (unscaled) infeasibility at which the penalty may be lowered. Default `1e-3`.
    pub penalty_decrease_feas: f64,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-6,
            acceptable_tol: 1e-4,
            acceptable_feas_tol: 1e-6,
            acceptable_iter: 15,
            max_iter: 500,
            time_limit: f64::INFINITY,
            hessian: HessianMode::Exact,
            penalty_init: 10.0,
            penalty_max: 1e8,
            scaling: true,
            scale_max_gradient: 100.0,
            second_order_correction: true,
            max_soc: 4,
            steering_fraction: 0.1,
            armijo: 1e-4,
            max_backtracks: 40,
            delta_min: 1e-8,
            qp_method: QpMethod::Clarabel,
            qp_tol: 1e-10,
            convexify_jtj: true,
            convexify_rho_max: 1e6,
            verbose: false,
            qp_rebuild: false,
            active_set_qp: true,
            active_set_rounds: 12,
            seed_active_set: true,
            proximal_init: 1e-3,
            nonmonotone: 1,
            penalty_decreases: 10,
            penalty_decrease_feas: 1e-3,
        }
    }
}
