//! Line-search SQP with an elastic l1 QP subproblem (Clarabel) and an l1 exact penalty merit.
//!
//! Each iteration:
//! 1. Hessian: the exact Lagrangian Hessian convexified by inertia-controlled regularisation
//!    (default) or per-block damped BFGS ([`HessianMode`]).
//! 2. QP: `min g'd + d'Bd/2 + nu sum(v+w)` s.t. `cl <= c + Jd + v - w <= cu`, bounds on
//!    `x + d`, `v, w >= 0` (elastic mode: never infeasible).
//! 3. Steering: if the elastic slacks are active, a QP with a very large penalty gives the
//!    best achievable linearised infeasibility; `nu` grows (x10) until the step achieves at
//!    least a fraction ([`SqpSettings::steering_fraction`]) of that decrease
//!    (Byrd-Nocedal-Waltz). No achievable decrease while
//!    infeasible means a stationary point of the infeasibility: locally infeasible.
//! 4. Line search: Armijo backtracking on `phi = f + nu ||viol||_1` against the QP model
//!    reduction, with one second-order correction when the full step is rejected (Maratos).
//! 5. Termination on scaled KKT residuals.
//!
//! Objective and constraint rows are scaled at the starting point so that the largest
//! gradient entry is at most [`SqpSettings::scale_max_gradient`] (IPOPT's rule); all
//! reported residuals and multipliers are unscaled, except stationarity and complementarity
//! which are measured on the scaled problem (divided by IPOPT's multiplier-size factor).

mod active_set;
pub mod hessian;
pub mod log;
pub mod merit;
pub mod qp;

use std::time::Instant;

use crate::nlp::{csc_tmatvec_add, CscPattern, Nlp};
use hessian::{variable_blocks, BlockBfgs, Convexifier};
use log::{format_record, header, IterationObserver, IterationRecord};
use merit::{dist, l1_violation, max_violation, predicted_reduction};
use qp::{ElasticQp, QpSolution, QpStatus};

/// How the QP Hessian is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum HessianMode {
    /// Exact Lagrangian Hessian plus the smallest `delta I` making it positive definite.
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
    /// Hessian approximation. Default [`HessianMode::Exact`] (measured better, see crate docs).
    pub hessian: HessianMode,
    /// Initial penalty `nu` (scaled problem). Default 10 (the trajectory tasks use `1e4`, see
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
    /// Clarabel tolerance (gap and feasibility). Default `1e-10`.
    pub qp_tol: f64,
    /// Convexify the exact Hessian first by `rho (J_A'J_A + I_bounds)` over the active rows
    /// and bounds (exact on the active set), falling back to `delta I`. Default true.
    pub convexify_jtj: bool,
    /// Largest `rho` tried. Default `1e6`.
    pub convexify_rho_max: f64,
    /// Print the iteration log to stderr. Default false.
    pub verbose: bool,
    /// Rebuild the QP solver every iteration instead of in-place updates. Default false.
    pub qp_rebuild: bool,
    /// Before each interior-point QP solve, try one KKT solve on the last QP's active set,
    /// kept only when it satisfies the full QP's KKT conditions. Default true.
    pub active_set_qp: bool,
    /// Working-set changes the active-set shortcut may make (one KKT solve each) before the
    /// QP goes to Clarabel. Default 12 (3 until session 9; `task_bench`: finger_far's shortcut
    /// solves 726 -> 1076 of ~1650 QPs, 54 -> 40 s on the same 704 iterations; brick_blk 15
    /// -> 18 of 31; a KKT solve costs a few percent of a Clarabel solve).
    pub active_set_rounds: usize,
    /// In a warm-started solve (multipliers given), seed the shortcut's first active set from
    /// the starting point: the rows whose multiplier's sign holds them at (or pushes them
    /// beyond) a side and the bounds the point sits on. Default true.
    pub seed_active_set: bool,
    /// Proximal damping `sigma I` added to the QP Hessian, adapted like a trust radius: it
    /// grows tenfold (from `proximal_init`) after a step cut below `alpha = 1/8` or a failed
    /// line search and shrinks tenfold after a full step, to zero below `proximal_init`.
    /// Zero (off) disables it. Default `1e-3` (session 8; `1e-2` before: a full step after a
    /// cut one carried `sigma = 1e-2`, which damps a flat direction of curvature `k` to a
    /// fraction `k / (k + sigma)` of the Newton step; gripper_lift_warm crawled so).
    pub proximal_init: f64,
    /// How many recent merit values the Armijo test compares against: a step must lower the
    /// largest of the last `nonmonotone` values of `f + nu ||viol||_1` (recomputed at the
    /// current penalty; Grippo, Lampariello & Lucidi), so the merit may rise for a few
    /// iterations, a watchdog against the Maratos effect beside the second-order correction.
    /// Default 1: the monotone test (measured in session 11 with 4: finger_spin certified at
    /// 2.7912 in 33 iterations, the periodic slide 15 against 27, but finger_nogravity 86
    /// against 27 and gripper_lift from its interpolation still crawling).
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

/// Why the solver stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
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
    NumericalFailure,
}

/// Final KKT residuals.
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
    /// Time inside Clarabel (s).
    pub qp_time: f64,
    /// Time in function/derivative evaluation (s).
    pub eval_time: f64,
    /// Dimensions of the QP subproblem and the fill of its KKT factor (zero if the solve
    /// stopped before setting it up).
    pub qp_size: qp::QpSize,
    /// The iteration log.
    pub log: Vec<IterationRecord>,
}

/// Scaled function values at a point.
#[derive(Clone)]
struct Point {
    x: Vec<f64>,
    f: f64,
    c: Vec<f64>,
    g: Vec<f64>,
    jv: Vec<f64>,
}

/// A boxed iteration observer.
pub type IterationObserverBox<'a> = Box<dyn IterationObserver + 'a>;

/// The SQP solver.
pub struct SqpSolver<'a> {
    /// Settings.
    pub settings: SqpSettings,
    observers: Vec<IterationObserverBox<'a>>,
    /// Label put in the log's `eps` column (set by the MPCC driver).
    pub eps_label: f64,
}

struct Scaled<'n> {
    nlp: &'n dyn Nlp,
    sf: f64,
    dc: Vec<f64>,
    eval_time: f64,
}

impl Scaled<'_> {
    fn values(&mut self, x: &[f64], c: &mut [f64]) -> f64 {
        let t = Instant::now();
        let f = self.nlp.objective(x) * self.sf;
        self.nlp.constraints(x, c);
        for (ci, d) in c.iter_mut().zip(&self.dc) {
            *ci *= d;
        }
        self.eval_time += t.elapsed().as_secs_f64();
        f
    }
    fn derivs(&mut self, x: &[f64], g: &mut [f64], jv: &mut [f64], jrow: &[usize]) {
        let t = Instant::now();
        self.nlp.gradient(x, g);
        g.iter_mut().for_each(|v| *v *= self.sf);
        self.nlp.jacobian_values(x, jv);
        for (v, &r) in jv.iter_mut().zip(jrow) {
            *v *= self.dc[r];
        }
        self.eval_time += t.elapsed().as_secs_f64();
    }
}

/// The elastic QP with the largest penalty reduces the linearised violation by less than
/// this fraction of it: the iterate counts towards a stationary point of the violation.
const STALL_FRACTION: f64 = 1e-3;

/// Whether `v` sits on the finite bound `b` (to `1e-7` relative): the active test of the
/// `J'J` convexification and of a warm start's guessed active set.
fn on_bound(v: f64, b: f64) -> bool {
    b.is_finite() && (v - b).abs() <= 1e-7 * (1.0 + b.abs())
}

/// The active set a warm start suggests: a row is held at the side its multiplier's sign
/// points to (IPOPT's convention: lower `< 0 <` upper) when it sits on or beyond that side, a
/// variable at a bound it sits on (the shortcut releases the wrong-signed ones).
fn warm_active_set(
    p: &Point,
    lam: &[f64],
    xl: &[f64],
    xu: &[f64],
    cl: &[f64],
    cu: &[f64],
) -> (Vec<Option<i8>>, Vec<Option<i8>>) {
    let tiny = 1e-9 * (1.0 + inf_norm(lam));
    let rows = (0..lam.len())
        .map(|i| {
            let c = p.c[i];
            if lam[i] < -tiny && (c <= cl[i] || on_bound(c, cl[i])) {
                Some(-1)
            } else if lam[i] > tiny && (c >= cu[i] || on_bound(c, cu[i])) {
                Some(1)
            } else {
                None
            }
        })
        .collect();
    let bounds = (0..p.x.len())
        .map(|j| {
            if on_bound(p.x[j], xl[j]) {
                Some(-1)
            } else if on_bound(p.x[j], xu[j]) {
                Some(1)
            } else {
                None
            }
        })
        .collect();
    (rows, bounds)
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, &b| a.max(b.abs()))
}

impl<'a> SqpSolver<'a> {
    /// A solver with the given settings.
    pub fn new(settings: SqpSettings) -> Self {
        Self {
            settings,
            observers: Vec::new(),
            eps_label: f64::NAN,
        }
    }
    /// Registers an observer of the iteration log.
    pub fn add_observer(&mut self, obs: impl IterationObserver + 'a) {
        self.observers.push(Box::new(obs));
    }

    /// Solves from the problem's initial point.
    pub fn solve(&mut self, nlp: &dyn Nlp) -> SqpResult {
        let mut x0 = vec![0.0; nlp.n()];
        nlp.initial_point(&mut x0);
        self.solve_from(nlp, &x0, None)
    }

    /// Solves from `x0`, optionally warm-started with (unscaled) constraint multipliers.
    pub fn solve_from(&mut self, nlp: &dyn Nlp, x0: &[f64], lambda0: Option<&[f64]>) -> SqpResult {
        let st = self.settings.clone();
        let t0 = Instant::now();
        let (n, m) = (nlp.n(), nlp.m());
        let (mut xl, mut xu) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut xl, &mut xu);
        let (mut cl, mut cu) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut cl, &mut cu);
        let jstruct = nlp.jacobian_structure().to_vec();
        let hstruct = nlp.hessian_structure().to_vec();
        let jrow: Vec<usize> = jstruct.iter().map(|&(i, _)| i).collect();
        let jpat = CscPattern::from_triplets(m, n, &jstruct);
        let crow: Vec<bool> = (0..m).map(|i| nlp.is_complementarity_row(i)).collect();
        let x: Vec<f64> = (0..n).map(|j| x0[j].max(xl[j]).min(xu[j])).collect();

        let mut sc = Scaled {
            nlp,
            sf: 1.0,
            dc: vec![1.0; m],
            eval_time: 0.0,
        };
        let mut p = Point {
            x,
            f: 0.0,
            c: vec![0.0; m],
            g: vec![0.0; n],
            jv: vec![0.0; jstruct.len()],
        };
        p.f = sc.values(&p.x, &mut p.c);
        sc.derivs(&p.x, &mut p.g, &mut p.jv, &jrow);
        let mut log_records = Vec::new();
        let fail = |msg: &str, p: &Point, sc: &Scaled, log: Vec<IterationRecord>| SqpResult {
            solver: "ctopt-sqp",
            status: SqpStatus::NumericalFailure,
            message: msg.to_string(),
            x: p.x.clone(),
            objective: p.f / sc.sf,
            lambda: vec![0.0; m],
            mu: vec![0.0; n],
            residuals: Residuals::default(),
            iterations: 0,
            qp_iterations: 0,
            qp_solves: 0,
            active_set_solves: 0,
            time: t0.elapsed().as_secs_f64(),
            qp_time: 0.0,
            eval_time: sc.eval_time,
            qp_size: qp::QpSize::default(),
            log,
        };
        if !p.f.is_finite() || !finite(&p.c) || !finite(&p.g) || !finite(&p.jv) {
            return fail(
                "non-finite function values at the starting point",
                &p,
                &sc,
                log_records,
            );
        }
        if st.scaling {
            let gmax = inf_norm(&p.g);
            if gmax > st.scale_max_gradient {
                sc.sf = (st.scale_max_gradient / gmax).max(1e-8);
            }
            let mut rmax = vec![0.0f64; m];
            for (k, &r) in jrow.iter().enumerate() {
                rmax[r] = rmax[r].max(p.jv[k].abs());
            }
            for i in 0..m {
                if rmax[i] > st.scale_max_gradient {
                    sc.dc[i] = (st.scale_max_gradient / rmax[i]).max(1e-8);
                }
            }
            p.f = sc.values(&p.x, &mut p.c);
            sc.derivs(&p.x, &mut p.g, &mut p.jv, &jrow);
        }
        let cls: Vec<f64> = (0..m).map(|i| cl[i] * sc.dc[i]).collect();
        let cus: Vec<f64> = (0..m).map(|i| cu[i] * sc.dc[i]).collect();

        let exact = st.hessian == HessianMode::Exact;
        let blocks = if exact {
            Vec::new()
        } else {
            variable_blocks(n, &hstruct)
        };
        let hs_for_qp: &[(usize, usize)] = if exact { &hstruct } else { &[] };
        // Pattern of J'J (rows with at most 64 entries) for the convexification.
        let mut jtj: Vec<(usize, usize, usize)> = Vec::new();
        let mut jtj_pat = Vec::new();
        if exact && st.convexify_jtj {
            let mut jrows: Vec<Vec<usize>> = vec![Vec::new(); m];
            for (k, &(i, _)) in jstruct.iter().enumerate() {
                jrows[i].push(k);
            }
            for (i, row) in jrows.iter().enumerate() {
                if row.len() > 64 {
                    continue;
                }
                for &ka in row {
                    for &kb in row {
                        let (ja, jb) = (jstruct[ka].1, jstruct[kb].1);
                        if ja <= jb {
                            jtj.push((ka, kb, i));
                            jtj_pat.push((ja, jb));
                        }
                    }
                }
            }
        }
        let mut qp = ElasticQp::new(
            n, m, &jstruct, hs_for_qp, &blocks, &jtj_pat, &xl, &xu, &cls, &cus, st.qp_tol,
        );
        let mut rho_last = 0.0f64;
        qp.rebuild_each_solve = st.qp_rebuild;
        qp.use_active_set = st.active_set_qp;
        qp.active_set_rounds = st.active_set_rounds;
        let mut conv = if exact {
            Some(Convexifier::new(&qp.p_pat, n))
        } else {
            None
        };
        let mut bfgs = if exact {
            None
        } else {
            Some(BlockBfgs::new(blocks.clone()))
        };
        let mut hv = vec![0.0; hstruct.len()];
        let hblocks = if exact {
            nlp.hessian_blocks()
        } else {
            Vec::new()
        };
        let mut clipped;

        let mut lam: Vec<f64> = match lambda0 {
            Some(l) => (0..m).map(|i| l[i] * sc.sf / sc.dc[i]).collect(),
            None => vec![0.0; m],
        };
        let mut mu = vec![0.0; n];
        let mut nu = st.penalty_init;
        let mut nu_decreases = 0usize;
        // Least l1 (scaled) violation seen: the point returned when locally infeasible.
        let mut best = (f64::INFINITY, p.x.clone());
        let mut best_feas = f64::INFINITY;
        let (mut acc_count, mut ls_fail, mut inf_count, mut stall) =
            (0usize, 0usize, 0usize, 0usize);
        let mut delta_floor = st.delta_min;
        let mut sigma = 0.0f64;
        let (mut qp_iters_total, mut qp_solves) = (0u64, 0usize);
        let mut rec_prev = (0.0f64, 0.0f64, None::<QpStatus>, 0u32, 0.0f64, false, false);
        let status;
        let message;
        let mut iter = 0usize;
        let mut d_bd;
        let mut jcsc = vec![0.0; jpat.nnz()];
        let mut rho_used;
        let mut feas_hist: Vec<f64> = Vec::new();
        // (f, l1 violation) of the last accepted points, for the non-monotone merit test.
        let mut merit_hist: std::collections::VecDeque<(f64, f64)> =
            std::collections::VecDeque::new();
        let mut act_row: Vec<bool> = vec![false; m];
        let mut act_bnd: Vec<bool> = vec![false; n];
        // Every exit: status, message, the point returned and its residuals.
        macro_rules! exit {
            ($status:expr, $message:expr, $point:expr, $residuals:expr) => {
                return self.finish(
                    $status,
                    $message,
                    $point,
                    &lam,
                    &mu,
                    &sc,
                    $residuals,
                    iter,
                    qp_iters_total,
                    qp_solves,
                    t0,
                    &qp,
                    log_records,
                )
            };
        }

        loop {
            // ---- KKT test at the current point ----
            jcsc.iter_mut().for_each(|v| *v = 0.0);
            for (k, &s) in jpat.slot.iter().enumerate() {
                jcsc[s] += p.jv[k];
            }
            let (stat, compl, feas) = kkt(
                &p, &lam, &mu, &jpat, &jcsc, &sc.dc, &xl, &xu, &cls, &cus, &crow,
            );
            let viol = l1_violation(&p.c, &cls, &cus);
            if viol < best.0 {
                best = (viol, p.x.clone());
                best_feas = feas;
            }
            let rec = IterationRecord {
                iter,
                objective: p.f / sc.sf,
                infeasibility: feas,
                stationarity: stat,
                complementarity: compl,
                step: rec_prev.0,
                step_norm: rec_prev.1,
                merit: p.f + nu * viol,
                penalty: nu,
                eps: self.eps_label,
                qp_status: rec_prev.2,
                qp_iterations: rec_prev.3,
                regularization: rec_prev.4,
                soc: rec_prev.5,
                clipped: rec_prev.6,
                time: t0.elapsed().as_secs_f64(),
            };
            if st.verbose {
                if iter % 20 == 0 {
                    eprintln!("{}", header());
                }
                eprintln!("{}", format_record(&rec));
            }
            for o in self.observers.iter_mut() {
                o.on_iteration(&rec);
            }
            log_records.push(rec);
            let residuals = Residuals {
                stationarity: stat,
                infeasibility: feas,
                complementarity: compl,
            };
            if stat <= st.tol && compl <= st.tol && feas <= st.tol {
                status = SqpStatus::Optimal;
                message = "scaled KKT conditions satisfied".into();
                exit!(status, message, &p, residuals);
            }
            if stat <= st.acceptable_tol
                && compl <= st.acceptable_tol
                && feas <= st.acceptable_feas_tol
            {
                acc_count += 1;
                if acc_count >= st.acceptable_iter {
                    status = SqpStatus::Acceptable;
                    message = format!("acceptable level reached for {} iterations", acc_count);
                    exit!(status, message, &p, residuals);
                }
            } else {
                acc_count = 0;
            }
            // Stationary for the merit but still infeasible (e.g. a degenerate constraint whose
            // gradient vanishes, where the l1 penalty is not exact): raise the penalty.
            feas_hist.push(feas);
            let mut raised = false;
            if feas > st.tol
                && iter >= 3
                && feas > 0.5 * feas_hist[iter - 3]
                && stat <= st.acceptable_tol
                && nu < st.penalty_max
            {
                nu = (nu * 100.0).min(st.penalty_max);
                raised = true;
            }
            // A penalty far above the multipliers (left from an infeasible phase) makes the
            // merit see only the O(|d|^2) violation of curved constraints: steps get cut to
            // |d| ~ g / (nu kappa). Near feasibility it is lowered to ten times the largest
            // multiplier, at most `penalty_decreases` times per solve (twice until session 8:
            // the active-set shortcut's vertex multipliers of a degenerate active set can be
            // far below the interior-point ones, and a penalty at twice them left the elastic
            // QP binding; gripper_lift_warm crawled at nu = 33).
            if !raised && feas <= st.penalty_decrease_feas && nu_decreases < st.penalty_decreases {
                let lam_inf = inf_norm(&lam).max(inf_norm(&mu));
                let target = (10.0 * lam_inf).max(1.0);
                if nu > 100.0 * target {
                    nu = target;
                    nu_decreases += 1;
                }
            }
            if iter >= st.max_iter {
                exit!(
                    SqpStatus::IterationLimit,
                    "iteration limit".into(),
                    &p,
                    residuals
                );
            }
            if t0.elapsed().as_secs_f64() > st.time_limit {
                exit!(SqpStatus::TimeLimit, "time limit".into(), &p, residuals);
            }

            // ---- Hessian ----
            qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
            let mut delta = 0.0;
            rho_used = 0.0;
            clipped = false;
            if exact {
                let t = Instant::now();
                let lw: Vec<f64> = (0..m).map(|i| lam[i] * sc.dc[i]).collect();
                nlp.hessian_values(&p.x, sc.sf, &lw, &mut hv);
                sc.eval_time += t.elapsed().as_secs_f64();
                if !finite(&hv) {
                    return fail("non-finite Hessian", &p, &sc, log_records);
                }
                for (k, &s) in qp.hess_slot.iter().enumerate() {
                    qp.p_vals[s] += hv[k];
                }
                let diag = qp.diag_slot.clone();
                let cv = conv.as_mut().unwrap();
                let nv = qp.p_pat.colptr[n];
                rho_used = 0.0;
                if !cv.is_pd(&qp.p_vals[..nv]) {
                    if !jtj.is_empty() || n > 0 {
                        // Augmented-Lagrangian convexification: H + rho (J_A'J_A + I_bounds)
                        // leaves the QP step on the active set unchanged and is positive
                        // definite for large rho iff the reduced Hessian is.
                        // A bound whose multiplier has the wrong sign for its side (IPOPT's
                        // convention: lower <= 0 <= upper) is left out: rho pins what it
                        // holds, and a bound the multipliers ask to release would creep off it
                        // by ~1/rho per iteration. Measured: the synthetic problem at N = 400
                        // takes 57 SQP iterations with such bounds in, 17 without (15 with a
                        // threshold of 1e-6, which cost finger_spin 7). Rows stay, as leaving
                        // wrong-signed rows out always cost the finger tasks iterations, except
                        // at a point converged but for complementarity: there a wrong-signed
                        // row is pinned by its own rho term (the objective's pull off the row
                        // balances rho times its offset, a fixed point with d = 0; the hopper's
                        // pieces sat at such points for 100 iterations), and rows and bounds
                        // wrong by more than the KKT test's own tolerance are left out.
                        let big = lam.iter().chain(&mu).fold(0.0f64, |a, v| a.max(v.abs()));
                        let pinned = stat <= st.tol && feas <= st.tol && compl > st.tol;
                        let (wrong, row_wrong) = if pinned {
                            let w = st.tol * dual_scale(&lam, &mu);
                            (w, w)
                        } else {
                            (1e-5 * (1.0 + big), f64::INFINITY)
                        };
                        act_row = (0..m)
                            .map(|i| {
                                cls[i] == cus[i]
                                    || dist(p.c[i], cls[i], cus[i]) > 0.0
                                    || (on_bound(p.c[i], cls[i]) && lam[i] <= row_wrong)
                                    || (on_bound(p.c[i], cus[i]) && lam[i] >= -row_wrong)
                            })
                            .collect();
                        act_bnd = (0..n)
                            .map(|j| {
                                (on_bound(p.x[j], xl[j]) && mu[j] <= wrong)
                                    || (on_bound(p.x[j], xu[j]) && mu[j] >= -wrong)
                            })
                            .collect();
                        let mut rho = if rho_last > 0.0 {
                            (rho_last / 10.0).max(1e-2)
                        } else {
                            1.0
                        };
                        let mut work = qp.p_vals.clone();
                        while rho <= st.convexify_rho_max {
                            work.copy_from_slice(&qp.p_vals);
                            for (t, &(ka, kb, i)) in jtj.iter().enumerate() {
                                if act_row[i] {
                                    work[qp.extra_slot[t]] += rho * p.jv[ka] * p.jv[kb];
                                }
                            }
                            for j in 0..n {
                                if act_bnd[j] {
                                    work[diag[j]] += rho;
                                }
                            }
                            if cv.is_pd(&work[..nv]) {
                                rho_used = rho;
                                break;
                            }
                            rho *= 10.0;
                        }
                        if rho_used > 0.0 {
                            qp.p_vals.copy_from_slice(&work);
                            rho_last = rho_used;
                        } else {
                            rho_last = 0.0;
                        }
                    }
                    if rho_used == 0.0 && !hblocks.is_empty() {
                        let mut hc = hv.clone();
                        hessian::clip_blocks(&mut hc, &hblocks);
                        qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
                        for (k, &s) in qp.hess_slot.iter().enumerate() {
                            qp.p_vals[s] += hc[k];
                        }
                        clipped = true;
                    }
                    if rho_used == 0.0 {
                        delta = cv.convexify(&mut qp.p_vals, &diag, delta_floor);
                    }
                }
            } else {
                let b = bfgs.as_ref().unwrap();
                let slots = qp.block_slot.clone();
                b.write(&mut qp.p_vals, &slots);
            }

            if sigma > 0.0 {
                for &s in &qp.diag_slot {
                    qp.p_vals[s] += sigma;
                }
            }

            // ---- QP ----
            qp.set_jacobian(&p.jv);
            // With the J'J convexification the QP gets rho/2 ||J_A d - r_A||^2 (r_A the
            // linearised target of each active row): zero on the linearised active set, so the
            // step is unchanged there, and it pulls towards feasibility instead of against it.
            // The QP gradient of the J'J term for constraint values `c`: g - rho (J_A' r_A +
            // r_bounds), with r_A = target - c on the active rows (the side nearest at `p`).
            let jtj_gradient = |c: &[f64]| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
                let mut gq = p.g.clone();
                let mut r_row = vec![0.0; m];
                let mut r_bnd = vec![0.0; n];
                for i in 0..m {
                    if act_row[i] {
                        let target = if cls[i] == cus[i] {
                            cls[i]
                        } else if (p.c[i] - cls[i]).abs() <= (p.c[i] - cus[i]).abs() {
                            cls[i]
                        } else {
                            cus[i]
                        };
                        r_row[i] = target - c[i];
                    }
                }
                for j in 0..n {
                    if act_bnd[j] {
                        let b = if (p.x[j] - xl[j]).abs() <= (p.x[j] - xu[j]).abs() {
                            xl[j]
                        } else {
                            xu[j]
                        };
                        r_bnd[j] = b - p.x[j];
                        gq[j] -= rho_used * r_bnd[j];
                    }
                }
                let mut jtr = vec![0.0; n];
                crate::nlp::csc_tmatvec_add(&jpat, &jcsc, &r_row, &mut jtr);
                for j in 0..n {
                    gq[j] -= rho_used * jtr[j];
                }
                (gq, r_row, r_bnd)
            };
            let (mut r_row, r_bnd) = if rho_used > 0.0 {
                let (gq, r_row, r_bnd) = jtj_gradient(&p.c);
                qp.set_gradient(&gq, nu);
                (r_row, r_bnd)
            } else {
                qp.set_gradient(&p.g, nu);
                (vec![0.0; m], vec![0.0; n])
            };
            qp.set_rhs(&p.x, &xl, &xu, &p.c, &cls, &cus);
            // Every QP solve of this iteration, counted in the totals and the log's qpit.
            let mut qp_its = 0;
            macro_rules! solve_qp {
                () => {{
                    let s = qp.solve();
                    qp_solves += 1;
                    qp_iters_total += s.iterations as u64;
                    qp_its += s.iterations;
                    s
                }};
            }
            if iter == 0 && lambda0.is_some() && st.seed_active_set {
                // A warm start (the next eps stage, a flipped piece) usually keeps most of its
                // predecessor's active set: guess it from the multipliers' signs and the bounds
                // at the start, so the first QP can go to the shortcut, not to Clarabel.
                let (rows, bounds) = warm_active_set(&p, &lam, &xl, &xu, &cls, &cus);
                qp.seed_active_set(&rows, &bounds);
            }
            let mut sol = solve_qp!();
            if sol.status == QpStatus::Failed {
                // Heavier regularisation, then give up.
                let extra = (10.0 * delta).max(1.0);
                for &s in &qp.diag_slot {
                    qp.p_vals[s] += extra;
                }
                delta += extra;
                if let Some(b) = bfgs.as_mut() {
                    b.reset();
                }
                qp.reset();
                sol = solve_qp!();
                if sol.status == QpStatus::Failed {
                    let r = Residuals {
                        stationarity: stat,
                        infeasibility: feas,
                        complementarity: compl,
                    };
                    exit!(
                        SqpStatus::NumericalFailure,
                        "QP subproblem failed repeatedly".into(),
                        &p,
                        r
                    );
                }
            }
            let lin_viol = |d: &[f64]| -> f64 {
                let mut r = p.c.clone();
                crate::nlp::csc_matvec_add(&jpat, &jcsc, d, &mut r);
                l1_violation(&r, &cls, &cus)
            };
            let mut lv = lin_viol(&sol.d);
            // ---- Steering of the penalty ----
            let thr = 1e-9_f64.max(1e-8 * viol);
            // The best achievable decrease is at most `viol`: a step already removing the
            // required fraction of it needs no feasibility QP.
            if lv > thr && viol > 0.0 && lv > (1.0 - st.steering_fraction) * viol {
                let nu_inf = st.penalty_max.min((1e4 * nu).max(1e6));
                qp.set_penalty(nu_inf);
                let sol_inf = solve_qp!();
                let lv_inf = if sol_inf.status == QpStatus::Failed {
                    lv
                } else {
                    lin_viol(&sol_inf.d)
                };
                if viol - lv_inf <= STALL_FRACTION * viol && feas > st.tol {
                    inf_count += 1;
                    if inf_count >= 3 || nu >= st.penalty_max {
                        let mut pb = p.clone();
                        pb.x = best.1.clone();
                        pb.f = sc.values(&pb.x, &mut pb.c);
                        let r = Residuals {
                            stationarity: stat,
                            infeasibility: best_feas,
                            complementarity: compl,
                        };
                        if best_feas <= st.tol {
                            // Not infeasible: a feasible point was seen, and is returned.
                            exit!(
                                SqpStatus::NumericalFailure,
                                "the linearised constraints stopped reducing the violation; \
                                 returning the feasible point seen earlier (multipliers and \
                                 stationarity are the last iterate's)"
                                    .into(),
                                &pb,
                                r
                            );
                        }
                        exit!(
                            SqpStatus::LocallyInfeasible,
                            "stationary point of the constraint violation".into(),
                            &pb,
                            r
                        );
                    }
                    nu = (nu * 10.0).min(st.penalty_max);
                    qp.set_penalty(nu);
                    sol = solve_qp!();
                    lv = lin_viol(&sol.d);
                } else {
                    inf_count = 0;
                    while nu < st.penalty_max
                        && lv > viol - st.steering_fraction * (viol - lv_inf) + thr
                    {
                        nu = (nu * 10.0).min(st.penalty_max);
                        qp.set_penalty(nu);
                        let s2 = solve_qp!();
                        if s2.status == QpStatus::Failed {
                            break;
                        }
                        sol = s2;
                        lv = lin_viol(&sol.d);
                    }
                    if st.verbose {
                        let qv = |d: &[f64]| {
                            p.g.iter().zip(d).map(|(a, b)| a * b).sum::<f64>()
                                + 0.5 * sym_quad(&qp.p_pat, &qp.p_vals, d, n)
                        };
                        eprintln!("      steering: viol {viol:.3e} lin_viol {lv:.3e} best {lv_inf:.3e} -> nu {nu:.1e}; model {:.3e} vs {:.3e}; |d| {:.2e} vs {:.2e} status {:?}",
                            qv(&sol.d), qv(&sol_inf.d), inf_norm(&sol.d), inf_norm(&sol_inf.d), sol.status);
                    }
                }
            } else {
                inf_count = 0;
            }
            // ---- Line search on the l1 merit ----
            let gd: f64 = p.g.iter().zip(&sol.d).map(|(a, b)| a * b).sum();
            d_bd = sym_quad(&qp.p_pat, &qp.p_vals, &sol.d, n);
            // Merit penalty large enough for the step to be a descent direction of the model
            // (Nocedal & Wright 18.36, with the elastic linearised violation).
            if viol - lv > 1e-12 * (1.0 + viol) {
                let need = (gd + 0.5 * d_bd) / (0.9 * (viol - lv));
                if need > nu {
                    nu = (need.max(1.5 * nu)).min(st.penalty_max);
                }
            }
            let pred = predicted_reduction(gd, d_bd, nu, viol, lv).max(0.0);
            merit_hist.push_back((p.f, viol));
            while merit_hist.len() > st.nonmonotone.max(1) {
                merit_hist.pop_front();
            }
            // Armijo against the largest merit of the last points, at today's penalty.
            let phi0 = merit_hist
                .iter()
                .fold(f64::NEG_INFINITY, |a, &(f, v)| a.max(f + nu * v));
            qp.set_penalty(nu);
            let mut trial = Point {
                x: vec![0.0; n],
                f: 0.0,
                c: vec![0.0; m],
                g: vec![0.0; n],
                jv: vec![0.0; p.jv.len()],
            };
            let mut alpha = 1.0;
            let mut accepted = false;
            let mut used_soc = false;
            let mut step_dir = sol.d.clone();
            let mut take_sol = sol.clone();
            let noise = 1e-13 * (1.0 + phi0.abs());
            for bt in 0..=st.max_backtracks {
                for j in 0..n {
                    trial.x[j] = (p.x[j] + alpha * step_dir[j]).max(xl[j]).min(xu[j]);
                }
                trial.f = sc.values(&trial.x, &mut trial.c);
                let ok_vals = trial.f.is_finite() && finite(&trial.c);
                let phi = if ok_vals {
                    trial.f + nu * l1_violation(&trial.c, &cls, &cus)
                } else {
                    f64::INFINITY
                };
                if phi <= phi0 - st.armijo * alpha * pred + noise {
                    accepted = true;
                    break;
                }
                if bt == 0 && st.second_order_correction && ok_vals && m > 0 {
                    // Second-order corrections (up to `max_soc`, as in IPOPT): each aims the
                    // linearisation at c_soc = c(x + d_prev) - J d_prev.
                    let mut d_prev = sol.d.clone();
                    let mut c_prev = trial.c.clone();
                    let mut phi_prev = phi;
                    for _ in 0..st.max_soc {
                        let mut jd = vec![0.0; m];
                        crate::nlp::csc_matvec_add(&jpat, &jcsc, &d_prev, &mut jd);
                        let csoc: Vec<f64> = (0..m).map(|i| c_prev[i] - jd[i]).collect();
                        qp.set_rhs(&p.x, &xl, &xu, &csoc, &cls, &cus);
                        // The J'J term must aim at the corrected targets too.
                        let r_soc = (rho_used > 0.0).then(|| {
                            let (gq, r, _) = jtj_gradient(&csoc);
                            qp.set_gradient(&gq, nu);
                            r
                        });
                        let ssoc = solve_qp!();
                        if ssoc.status == QpStatus::Failed {
                            break;
                        }
                        let mut xs = vec![0.0; n];
                        for j in 0..n {
                            xs[j] = (p.x[j] + ssoc.d[j]).max(xl[j]).min(xu[j]);
                        }
                        let mut cs = vec![0.0; m];
                        let fs = sc.values(&xs, &mut cs);
                        if !(fs.is_finite() && finite(&cs)) {
                            break;
                        }
                        let phis = fs + nu * l1_violation(&cs, &cls, &cus);
                        if phis <= phi0 - st.armijo * pred + noise {
                            trial.x = xs;
                            trial.f = fs;
                            trial.c = cs;
                            step_dir = ssoc.d.clone();
                            take_sol = QpSolution {
                                lambda: ssoc.lambda,
                                mu: ssoc.mu,
                                ..take_sol
                            };
                            accepted = true;
                            used_soc = true;
                            if let Some(r) = r_soc {
                                r_row = r;
                            }
                            break;
                        }
                        // IPOPT stops correcting when the merit does not improve enough.
                        if phis > 0.99 * phi_prev {
                            break;
                        }
                        phi_prev = phis;
                        d_prev = ssoc.d;
                        c_prev = cs;
                    }
                    if accepted {
                        break;
                    }
                }
                alpha *= if ok_vals { 0.5 } else { 0.25 };
            }
            if !accepted {
                ls_fail += 1;
                delta_floor = (delta_floor * 100.0).max(1e-4);
                if st.proximal_init > 0.0 {
                    sigma = (10.0 * sigma).max(st.proximal_init).min(1e8);
                }
                if let Some(b) = bfgs.as_mut() {
                    b.reset();
                }
                qp.reset();
                if ls_fail >= 5 {
                    let r = Residuals {
                        stationarity: stat,
                        infeasibility: feas,
                        complementarity: compl,
                    };
                    let s = stalled_status(&r, &st);
                    exit!(s, "line search failed repeatedly".into(), &p, r);
                }
                rec_prev = (0.0, 0.0, Some(sol.status), qp_its, delta, false, clipped);
                iter += 1;
                continue;
            }
            ls_fail = 0;
            delta_floor = (delta_floor / 10.0).max(st.delta_min);
            if st.proximal_init > 0.0 {
                if alpha < 0.125 {
                    sigma = (10.0 * sigma).max(st.proximal_init).min(1e8);
                } else if alpha >= 1.0 {
                    sigma = if sigma / 10.0 < st.proximal_init {
                        0.0
                    } else {
                        sigma / 10.0
                    };
                }
            }
            sc.derivs(&trial.x, &mut trial.g, &mut trial.jv, &jrow);
            if !trial.f.is_finite() || !finite(&trial.g) || !finite(&trial.jv) {
                return fail("non-finite derivatives", &p, &sc, log_records);
            }
            let step_norm = (0..n)
                .map(|j| (trial.x[j] - p.x[j]).abs())
                .fold(0.0, f64::max);
            // Quasi-Newton update with the new multipliers.
            if let Some(b) = bfgs.as_mut() {
                let s: Vec<f64> = (0..n).map(|j| trial.x[j] - p.x[j]).collect();
                let mut y: Vec<f64> = (0..n).map(|j| trial.g[j] - p.g[j]).collect();
                // y += (J_new - J_old)' lambda, through the triplets.
                for (k, &(i, j)) in jstruct.iter().enumerate() {
                    y[j] += (trial.jv[k] - p.jv[k]) * take_sol.lambda[i];
                }
                b.update(&s, &y);
            }
            if step_norm <= 1e-14 * (1.0 + inf_norm(&p.x)) {
                stall += 1;
            } else {
                stall = 0;
            }
            if rho_used > 0.0 {
                // Undo the shift rho J_A d that the J'J term puts into the QP multipliers.
                let mut jd = vec![0.0; m];
                crate::nlp::csc_matvec_add(&jpat, &jcsc, &step_dir, &mut jd);
                for i in 0..m {
                    if act_row[i] {
                        take_sol.lambda[i] += rho_used * (jd[i] - r_row[i]);
                    }
                }
                for j in 0..n {
                    if act_bnd[j] {
                        take_sol.mu[j] += rho_used * (step_dir[j] - r_bnd[j]);
                    }
                }
            }
            p = trial;
            lam = take_sol.lambda;
            mu = take_sol.mu;
            rec_prev = (
                alpha,
                step_norm,
                Some(sol.status),
                qp_its,
                if rho_used > 0.0 { -rho_used } else { delta },
                used_soc,
                clipped,
            );
            iter += 1;
            if stall >= 5 {
                jcsc.iter_mut().for_each(|v| *v = 0.0);
                for (k, &s) in jpat.slot.iter().enumerate() {
                    jcsc[s] += p.jv[k];
                }
                let (stat, compl, feas) = kkt(
                    &p, &lam, &mu, &jpat, &jcsc, &sc.dc, &xl, &xu, &cls, &cus, &crow,
                );
                let r = Residuals {
                    stationarity: stat,
                    infeasibility: feas,
                    complementarity: compl,
                };
                let s = stalled_status(&r, &st);
                exit!(s, "step stalled".into(), &p, r);
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn finish(
        &self,
        status: SqpStatus,
        message: String,
        p: &Point,
        lam: &[f64],
        mu: &[f64],
        sc: &Scaled,
        residuals: Residuals,
        iterations: usize,
        qp_iterations: u64,
        qp_solves: usize,
        t0: Instant,
        qp: &ElasticQp,
        log: Vec<IterationRecord>,
    ) -> SqpResult {
        if self.settings.verbose {
            eprintln!(
                "ctopt-sqp: {:?} ({}) after {} iterations; {} QPs ({} by active set), {:.3} s in QPs",
                status, message, iterations, qp_solves, qp.active_set_solves, qp.time
            );
        }
        SqpResult {
            solver: "ctopt-sqp",
            status,
            message,
            x: p.x.clone(),
            objective: p.f / sc.sf,
            lambda: lam.iter().zip(&sc.dc).map(|(l, d)| l * d / sc.sf).collect(),
            mu: mu.iter().map(|v| v / sc.sf).collect(),
            residuals,
            iterations,
            qp_iterations,
            qp_solves,
            active_set_solves: qp.active_set_solves,
            time: t0.elapsed().as_secs_f64(),
            qp_time: qp.time,
            eval_time: sc.eval_time,
            qp_size: qp.size(),
            log,
        }
    }
}

/// The status of a solve that cannot make progress: acceptable when its residuals reach the
/// acceptable levels, numerical failure otherwise.
fn stalled_status(r: &Residuals, st: &SqpSettings) -> SqpStatus {
    if r.stationarity <= st.acceptable_tol
        && r.complementarity <= st.acceptable_tol
        && r.infeasibility <= st.acceptable_feas_tol
    {
        SqpStatus::Acceptable
    } else {
        SqpStatus::NumericalFailure
    }
}

/// `d' P d` for the leading `n x n` block of an upper-triangular CSC matrix.
fn sym_quad(p: &CscPattern, vals: &[f64], d: &[f64], n: usize) -> f64 {
    let mut s = 0.0;
    for j in 0..n {
        for k in p.colptr[j]..p.colptr[j + 1] {
            let i = p.rowval[k];
            let v = vals[k] * d[i] * d[j];
            s += if i == j { v } else { 2.0 * v };
        }
    }
    s
}

/// IPOPT's `s_d`: the mean multiplier magnitude over 100, at least 1, dividing the
/// stationarity and complementarity residuals.
fn dual_scale(lam: &[f64], mu: &[f64]) -> f64 {
    let smax = 100.0;
    let lsum: f64 =
        lam.iter().map(|v| v.abs()).sum::<f64>() + mu.iter().map(|v| v.abs()).sum::<f64>();
    (lsum / ((lam.len() + mu.len()).max(1) as f64)).max(smax) / smax
}

/// Scaled stationarity, scaled complementarity and unscaled max violation.
#[allow(clippy::too_many_arguments)]
fn kkt(
    p: &Point,
    lam: &[f64],
    mu: &[f64],
    jpat: &CscPattern,
    jcsc: &[f64],
    dc: &[f64],
    xl: &[f64],
    xu: &[f64],
    cls: &[f64],
    cus: &[f64],
    crow: &[bool],
) -> (f64, f64, f64) {
    let (n, m) = (p.x.len(), p.c.len());
    let mut r = p.g.clone();
    csc_tmatvec_add(jpat, jcsc, lam, &mut r);
    for j in 0..n {
        r[j] += mu[j];
    }
    let sd = dual_scale(lam, mu);
    let stat = inf_norm(&r) / sd;
    let side = |l: f64, v: f64, lo: f64, hi: f64| -> f64 {
        if l > 0.0 {
            if hi.is_finite() {
                l * (hi - v).abs()
            } else {
                l
            }
        } else if l < 0.0 {
            if lo.is_finite() {
                -l * (v - lo).abs()
            } else {
                -l
            }
        } else {
            0.0
        }
    };
    let mut compl: f64 = 0.0;
    for i in 0..m {
        if cls[i] != cus[i] {
            compl = compl.max(side(lam[i], p.c[i], cls[i], cus[i]));
        }
    }
    for j in 0..n {
        compl = compl.max(side(mu[j], p.x[j], xl[j], xu[j]));
    }
    let mut feas: f64 = 0.0;
    for i in 0..m {
        let v = dist(p.c[i] / dc[i], cls[i] / dc[i], cus[i] / dc[i]);
        feas = feas.max(if crow[i] { v.sqrt() } else { v });
    }
    for j in 0..n {
        feas = feas.max(dist(p.x[j], xl[j], xu[j]));
    }
    let _ = max_violation;
    (stat, compl / sd, feas)
}
