//! [`SqpSolver`]: the SQP loop as a short list of named steps over a `Solve`'s state.
//!
//! This file holds the state, the loop ([`Solve::iterate`]), the KKT test, the log, the
//! penalty update and the one `finish`; `step` forms and solves the QP and steers the
//! penalty; `line_search` backtracks, corrects and accepts or rejects the step; `scaling`
//! evaluates the scaled NLP.

use std::collections::VecDeque;
use std::ops::ControlFlow;
use std::time::Instant;

use super::convexify::{on_bound, ActiveTerm, At, Bounds, JtjConvexification};
use super::hessian::{self, variable_blocks, BlockBfgs, Convexifier};
use super::log::{format_record, header, DurationPass, IterationObserver, IterationRecord, Phase};
use super::merit::{dist, l1_violation, merit, predicted_reduction};
use super::qp::{ElasticQp, ElasticQpSettings, ElasticQpSolver, QpSolution, QpSolver, QpStatus};
use super::{dot, inf_norm, HessianMode, Residuals, SqpResult, SqpSettings, SqpStatus};
use crate::nlp::{csc_matvec_add, csc_tmatvec_add, CscPattern, HessianBlock, Nlp};
use scaling::Scaled;

mod line_search;
mod scaling;
mod step;

/// A boxed iteration observer.
pub type IterationObserverBox<'a> = Box<dyn IterationObserver + 'a>;

/// The SQP solver.
pub struct SqpSolver<'a> {
    /// Settings.
    pub settings: SqpSettings,
    observers: Vec<IterationObserverBox<'a>>,
    /// Label put in the log's `eps` column (set by the MPCC driver).
    pub eps_label: f64,
    /// The phase put in every iteration record (set by the MPCC driver; [`Phase::Nlp`]
    /// otherwise).
    pub phase: Phase,
    /// The duration pass put in every iteration record (set by the transcription's
    /// duration-held solve; `None` otherwise).
    pub duration: Option<DurationPass>,
}

impl<'a> SqpSolver<'a> {
    /// A solver with the given settings.
    pub fn new(settings: SqpSettings) -> Self {
        Self {
            settings,
            observers: Vec::new(),
            eps_label: f64::NAN,
            phase: Phase::Nlp,
            duration: None,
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
        let mut s = Solve::start(nlp, x0, lambda0, &self.settings, self.eps_label);
        s.phase = self.phase;
        s.duration = self.duration;
        if let Some(exit) = s.failed_start.take() {
            return s.finish(exit);
        }
        loop {
            let kkt = s.evaluate();
            s.record(&kkt);
            let record = s.log.last().expect("just recorded");
            for o in self.observers.iter_mut() {
                o.on_iteration(record);
            }
            if let ControlFlow::Break(exit) = s.iterate(&kkt) {
                return s.finish(exit);
            }
        }
    }
}

/// Why a solve stops: the status, a message, the point returned (`None`: the current one)
/// and the residuals that justify the status.
struct Exit {
    status: SqpStatus,
    message: String,
    point: Option<Point>,
    residuals: Residuals,
}

impl Exit {
    fn at_current(status: SqpStatus, message: impl Into<String>, residuals: Residuals) -> Self {
        Self {
            status,
            message: message.into(),
            point: None,
            residuals,
        }
    }
}

/// Scaled function values and derivatives at a point.
#[derive(Clone)]
struct Point {
    x: Vec<f64>,
    f: f64,
    c: Vec<f64>,
    g: Vec<f64>,
    jv: Vec<f64>,
}

impl Point {
    fn zeros(n: usize, m: usize, nj: usize) -> Self {
        Self {
            x: vec![0.0; n],
            f: 0.0,
            c: vec![0.0; m],
            g: vec![0.0; n],
            jv: vec![0.0; nj],
        }
    }
}

/// How the QP's Hessian is formed.
enum HessianModel {
    /// The exact Hessian with its convexification.
    Exact {
        values: Vec<f64>,
        blocks: Vec<HessianBlock>,
        factor: Convexifier,
        jtj: Option<JtjConvexification>,
    },
    /// Per-block damped BFGS.
    Bfgs(BlockBfgs),
}

/// What one iteration's Hessian is: the shift `delta` of `delta I`, the `J'J` term and
/// whether element blocks were clipped.
struct HessianInfo {
    delta: f64,
    term: ActiveTerm,
    clipped: bool,
}

/// The KKT residuals and the l1 violation at the current point.
#[derive(Clone, Copy)]
struct Kkt {
    residuals: Residuals,
    viol: f64,
}

/// The QP step of one iteration and what the QP solves of it cost.
struct Step {
    sol: QpSolution,
    /// l1 violation of the linearised constraints at the step.
    lin_viol: f64,
    /// The `J'J` term's row and bound targets.
    r_row: Vec<f64>,
    r_bnd: Vec<f64>,
    qp_iterations: u32,
}

/// A point the line search accepted.
struct Accepted {
    trial: Point,
    alpha: f64,
    soc: bool,
    /// The step taken (the second-order correction's when `soc`).
    d: Vec<f64>,
    lambda: Vec<f64>,
    mu: Vec<f64>,
}

/// The last step's columns of the iteration log.
#[derive(Clone, Copy, Default)]
struct StepSummary {
    alpha: f64,
    step_norm: f64,
    qp_status: Option<QpStatus>,
    qp_iterations: u32,
    regularization: f64,
    soc: bool,
    clipped: bool,
}

/// Counters of consecutive events that end a solve.
#[derive(Default)]
struct Streaks {
    acceptable: usize,
    line_search_failures: usize,
    infeasible_stalls: usize,
    tiny_steps: usize,
}

/// The state of one solve.
struct Solve<'n> {
    st: SqpSettings,
    t0: Instant,
    eps_label: f64,
    phase: Phase,
    duration: Option<DurationPass>,
    warm: bool,
    /// A failure found before the first iteration.
    failed_start: Option<Exit>,
    n: usize,
    m: usize,
    xl: Vec<f64>,
    xu: Vec<f64>,
    /// Scaled row bounds.
    cl: Vec<f64>,
    cu: Vec<f64>,
    jstruct: Vec<(usize, usize)>,
    jpat: CscPattern,
    /// The current Jacobian in `jpat`'s CSC order.
    jcsc: Vec<f64>,
    crow: Vec<bool>,
    sc: Scaled<'n>,
    qp: ElasticQp,
    qp_solver: Box<dyn QpSolver>,
    hessian: HessianModel,
    p: Point,
    lam: Vec<f64>,
    mu: Vec<f64>,
    /// The merit's penalty.
    nu: f64,
    nu_decreases: usize,
    /// Least l1 violation seen, its point and max violation: returned when locally
    /// infeasible.
    best: (f64, Vec<f64>, f64),
    streaks: Streaks,
    delta_floor: f64,
    /// Proximal damping of the QP Hessian.
    sigma: f64,
    iter: usize,
    qp_iterations: u64,
    qp_solves: usize,
    prev: StepSummary,
    feas_hist: Vec<f64>,
    /// (f, l1 violation) of the last accepted points, for the non-monotone merit test.
    merit_hist: VecDeque<(f64, f64)>,
    log: Vec<IterationRecord>,
}

/// The elastic QP with the largest penalty reduces the linearised violation by less than
/// this fraction of it: the iterate counts towards a stationary point of the violation.
const STALL_FRACTION: f64 = 1e-3;

impl<'n> Solve<'n> {
    /// Reads the problem's structure and bounds, evaluates and scales the starting point and
    /// sets up the QP and the Hessian model.
    fn start(
        nlp: &'n dyn Nlp,
        x0: &[f64],
        lambda0: Option<&[f64]>,
        settings: &SqpSettings,
        eps_label: f64,
    ) -> Self {
        let st = settings.clone();
        let t0 = Instant::now();
        let (n, m) = (nlp.n(), nlp.m());
        let (mut xl, mut xu) = (vec![0.0; n], vec![0.0; n]);
        nlp.variable_bounds(&mut xl, &mut xu);
        let (mut cl, mut cu) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraint_bounds(&mut cl, &mut cu);
        let jstruct = nlp.jacobian_structure().to_vec();
        let hstruct = nlp.hessian_structure().to_vec();
        let jpat = CscPattern::from_triplets(m, n, &jstruct);
        let crow: Vec<bool> = (0..m).map(|i| nlp.is_complementarity_row(i)).collect();
        let mut sc = Scaled {
            nlp,
            sf: 1.0,
            dc: vec![1.0; m],
            jrow: jstruct.iter().map(|&(i, _)| i).collect(),
            eval_time: 0.0,
        };
        let mut p = Point::zeros(n, m, jstruct.len());
        p.x = (0..n).map(|j| x0[j].max(xl[j]).min(xu[j])).collect();
        sc.evaluate(&mut p);
        let start_ok = p.f.is_finite() && finite(&p.c) && finite(&p.g) && finite(&p.jv);
        if start_ok && st.scaling {
            sc.set_scaling(&p, m, st.scale_max_gradient);
            sc.evaluate(&mut p);
        }
        let cl: Vec<f64> = (0..m).map(|i| cl[i] * sc.dc[i]).collect();
        let cu: Vec<f64> = (0..m).map(|i| cu[i] * sc.dc[i]).collect();

        let exact = st.hessian == HessianMode::Exact;
        let blocks = if exact {
            Vec::new()
        } else {
            variable_blocks(n, &hstruct)
        };
        let (jtj, jtj_pattern) = if exact && st.convexify_jtj {
            let (c, pat) = JtjConvexification::new(m, &jstruct);
            (Some(c), pat)
        } else {
            (None, Vec::new())
        };
        let hs_for_qp: &[(usize, usize)] = if exact { &hstruct } else { &[] };
        let qp = ElasticQp::new(
            n,
            m,
            &jstruct,
            hs_for_qp,
            &blocks,
            &jtj_pattern,
            &xl,
            &xu,
            &cl,
            &cu,
        );
        let qp_solver = Box::new(ElasticQpSolver::new(ElasticQpSettings {
            method: st.qp_method,
            tol: st.qp_tol,
            rebuild_each_solve: st.qp_rebuild,
            use_active_set: st.active_set_qp,
            active_set_rounds: st.active_set_rounds,
        }));
        let hessian = if exact {
            HessianModel::Exact {
                values: vec![0.0; hstruct.len()],
                blocks: nlp.hessian_blocks(),
                factor: Convexifier::new(&qp.p_pat, n),
                jtj,
            }
        } else {
            HessianModel::Bfgs(BlockBfgs::new(blocks))
        };
        let lam: Vec<f64> = match lambda0 {
            Some(l) => (0..m).map(|i| l[i] * sc.sf / sc.dc[i]).collect(),
            None => vec![0.0; m],
        };
        let failed_start = (!start_ok).then(|| {
            Exit::at_current(
                SqpStatus::NumericalFailure,
                "non-finite function values at the starting point",
                Residuals {
                    stationarity: f64::NAN,
                    infeasibility: f64::NAN,
                    complementarity: f64::NAN,
                },
            )
        });
        Self {
            t0,
            eps_label,
            phase: Phase::Nlp,
            duration: None,
            warm: lambda0.is_some(),
            failed_start,
            n,
            m,
            xl,
            xu,
            cl,
            cu,
            jcsc: vec![0.0; jpat.nnz()],
            jstruct,
            jpat,
            crow,
            sc,
            qp,
            qp_solver,
            hessian,
            best: (f64::INFINITY, p.x.clone(), f64::INFINITY),
            p,
            lam,
            mu: vec![0.0; n],
            nu: st.penalty_init,
            nu_decreases: 0,
            streaks: Streaks::default(),
            delta_floor: st.delta_min,
            sigma: 0.0,
            iter: 0,
            qp_iterations: 0,
            qp_solves: 0,
            prev: StepSummary::default(),
            feas_hist: Vec::new(),
            merit_hist: VecDeque::new(),
            log: Vec::new(),
            st,
        }
    }

    /// One iteration after the log record: the steps of the method in order.
    fn iterate(&mut self, kkt: &Kkt) -> ControlFlow<Exit> {
        self.check_convergence(kkt)?;
        self.update_penalty(kkt);
        self.check_limits(kkt)?;
        let mut h = self.form_hessian(kkt)?;
        let mut step = self.solve_qp(kkt, &mut h)?;
        self.steer(kkt, &mut step)?;
        match self.line_search(kkt, &h, &mut step) {
            Some(acc) => self.accept(&h, &step, acc),
            None => self.reject(kkt, &h, &step),
        }
    }

    fn bounds(&self) -> Bounds<'_> {
        Bounds {
            xl: &self.xl,
            xu: &self.xu,
            cl: &self.cl,
            cu: &self.cu,
        }
    }

    fn at(&self) -> At<'_> {
        At {
            x: &self.p.x,
            c: &self.p.c,
            g: &self.p.g,
            lam: &self.lam,
            mu: &self.mu,
        }
    }

    /// KKT residuals at the current point; keeps the least infeasible point seen.
    fn evaluate(&mut self) -> Kkt {
        self.jcsc.iter_mut().for_each(|v| *v = 0.0);
        for (k, &s) in self.jpat.slot.iter().enumerate() {
            self.jcsc[s] += self.p.jv[k];
        }
        let residuals = self.kkt_residuals();
        let viol = l1_violation(&self.p.c, &self.cl, &self.cu);
        if viol < self.best.0 {
            self.best = (viol, self.p.x.clone(), residuals.infeasibility);
        }
        Kkt { residuals, viol }
    }

    /// Scaled stationarity, scaled complementarity and unscaled max violation at the current
    /// point.
    fn kkt_residuals(&self) -> Residuals {
        let (n, m, p) = (self.n, self.m, &self.p);
        let (lam, mu) = (&self.lam, &self.mu);
        let mut r = p.g.clone();
        csc_tmatvec_add(&self.jpat, &self.jcsc, lam, &mut r);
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
            if self.cl[i] != self.cu[i] {
                compl = compl.max(side(lam[i], p.c[i], self.cl[i], self.cu[i]));
            }
        }
        for j in 0..n {
            compl = compl.max(side(mu[j], p.x[j], self.xl[j], self.xu[j]));
        }
        let mut feas: f64 = 0.0;
        let dc = &self.sc.dc;
        for i in 0..m {
            let v = dist(p.c[i] / dc[i], self.cl[i] / dc[i], self.cu[i] / dc[i]);
            // A complementarity row's violation is a product: its square root is a distance.
            feas = feas.max(if self.crow[i] { v.sqrt() } else { v });
        }
        for j in 0..n {
            feas = feas.max(dist(p.x[j], self.xl[j], self.xu[j]));
        }
        Residuals {
            stationarity: stat,
            infeasibility: feas,
            complementarity: compl / sd,
        }
    }

    /// Appends the log record of the current point (with the last step's columns); printed
    /// when verbose.
    fn record(&mut self, kkt: &Kkt) {
        let r = kkt.residuals;
        let rec = IterationRecord {
            iter: self.iter,
            objective: self.p.f / self.sc.sf,
            infeasibility: r.infeasibility,
            stationarity: r.stationarity,
            complementarity: r.complementarity,
            step: self.prev.alpha,
            step_norm: self.prev.step_norm,
            merit: merit(self.p.f, kkt.viol, self.nu),
            penalty: self.nu,
            eps: self.eps_label,
            qp_status: self.prev.qp_status,
            qp_iterations: self.prev.qp_iterations,
            regularization: self.prev.regularization,
            soc: self.prev.soc,
            clipped: self.prev.clipped,
            time: self.t0.elapsed().as_secs_f64(),
            phase: self.phase,
            duration: self.duration,
        };
        if self.st.verbose {
            if self.iter % 20 == 0 {
                eprintln!("{}", header());
            }
            eprintln!("{}", format_record(&rec));
        }
        self.log.push(rec);
    }

    /// Optimal when the scaled KKT residuals are below `tol`; acceptable after
    /// `acceptable_iter` consecutive iterations below the acceptable levels.
    fn check_convergence(&mut self, kkt: &Kkt) -> ControlFlow<Exit> {
        let (r, st) = (kkt.residuals, &self.st);
        if r.stationarity <= st.tol && r.complementarity <= st.tol && r.infeasibility <= st.tol {
            return ControlFlow::Break(Exit::at_current(
                SqpStatus::Optimal,
                "scaled KKT conditions satisfied",
                r,
            ));
        }
        if r.stationarity <= st.acceptable_tol
            && r.complementarity <= st.acceptable_tol
            && r.infeasibility <= st.acceptable_feas_tol
        {
            self.streaks.acceptable += 1;
            if self.streaks.acceptable >= st.acceptable_iter {
                return ControlFlow::Break(Exit::at_current(
                    SqpStatus::Acceptable,
                    format!(
                        "acceptable level reached for {} iterations",
                        self.streaks.acceptable
                    ),
                    r,
                ));
            }
        } else {
            self.streaks.acceptable = 0;
        }
        ControlFlow::Continue(())
    }

    /// Raises the penalty a hundredfold at a point stationary for the merit but still
    /// infeasible (a degenerate constraint whose gradient vanishes, where the l1 penalty is
    /// not exact); else, near feasibility, lowers a penalty far above the multipliers.
    fn update_penalty(&mut self, kkt: &Kkt) {
        let (r, st) = (kkt.residuals, &self.st);
        let feas = r.infeasibility;
        self.feas_hist.push(feas);
        let iter = self.iter;
        if feas > st.tol
            && iter >= 3
            && feas > 0.5 * self.feas_hist[iter - 3]
            && r.stationarity <= st.acceptable_tol
            && self.nu < st.penalty_max
        {
            self.nu = (self.nu * 100.0).min(st.penalty_max);
            return;
        }
        // A penalty far above the multipliers (left from an infeasible phase) makes the merit
        // see only the O(|d|^2) violation of curved constraints: steps get cut to
        // |d| ~ g / (nu kappa). Lowered to ten times the largest multiplier, not to twice it:
        // the shortcut's vertex multipliers of a degenerate active set can be far below the
        // interior-point ones, and a penalty at twice them leaves the elastic QP binding.
        if feas <= st.penalty_decrease_feas && self.nu_decreases < st.penalty_decreases {
            let lam_inf = inf_norm(&self.lam).max(inf_norm(&self.mu));
            let target = (10.0 * lam_inf).max(1.0);
            if self.nu > 100.0 * target {
                self.nu = target;
                self.nu_decreases += 1;
            }
        }
    }

    /// The iteration and time limits.
    fn check_limits(&self, kkt: &Kkt) -> ControlFlow<Exit> {
        if self.iter >= self.st.max_iter {
            return ControlFlow::Break(Exit::at_current(
                SqpStatus::IterationLimit,
                "iteration limit",
                kkt.residuals,
            ));
        }
        if self.t0.elapsed().as_secs_f64() > self.st.time_limit {
            return ControlFlow::Break(Exit::at_current(
                SqpStatus::TimeLimit,
                "time limit",
                kkt.residuals,
            ));
        }
        ControlFlow::Continue(())
    }

    /// The result of every exit: the point (unscaled objective and multipliers), the
    /// counters, the log.
    fn finish(self, exit: Exit) -> SqpResult {
        let stats = self.qp_solver.stats();
        if self.st.verbose {
            eprintln!(
                "ctopt-sqp: {:?} ({}) after {} iterations; {} QPs ({} by active set), {:.3} s in QPs",
                exit.status,
                exit.message,
                self.iter,
                self.qp_solves,
                stats.active_set_solves,
                stats.time
            );
        }
        let sc = &self.sc;
        let p = exit.point.as_ref().unwrap_or(&self.p);
        SqpResult {
            solver: "ctopt-sqp",
            qp_solver: self.qp_solver.name(),
            status: exit.status,
            message: exit.message,
            x: p.x.clone(),
            objective: p.f / sc.sf,
            lambda: self
                .lam
                .iter()
                .zip(&sc.dc)
                .map(|(l, d)| l * d / sc.sf)
                .collect(),
            mu: self.mu.iter().map(|v| v / sc.sf).collect(),
            residuals: exit.residuals,
            iterations: self.iter,
            qp_iterations: self.qp_iterations,
            qp_solves: self.qp_solves,
            active_set_solves: stats.active_set_solves,
            time: self.t0.elapsed().as_secs_f64(),
            qp_time: stats.time,
            shortcut_time: stats.shortcut_time,
            qp_fallbacks: stats.fallbacks,
            eval_time: sc.eval_time,
            qp_size: self.qp.size(),
            log: self.log,
        }
    }
}

/// The residuals of a log record.
fn record_residuals(r: &IterationRecord) -> Residuals {
    Residuals {
        stationarity: r.stationarity,
        infeasibility: r.infeasibility,
        complementarity: r.complementarity,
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

/// Adds triplet values into `P` by their slots.
fn scatter(p_vals: &mut [f64], slots: &[usize], values: &[f64]) {
    for (k, &s) in slots.iter().enumerate() {
        p_vals[s] += values[k];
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
pub(super) fn dual_scale(lam: &[f64], mu: &[f64]) -> f64 {
    let smax = 100.0;
    let lsum: f64 =
        lam.iter().map(|v| v.abs()).sum::<f64>() + mu.iter().map(|v| v.abs()).sum::<f64>();
    (lsum / ((lam.len() + mu.len()).max(1) as f64)).max(smax) / smax
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}
