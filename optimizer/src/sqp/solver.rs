//! [`SqpSolver`]: the SQP loop as a short list of named steps over a [`Solve`]'s state.

use std::collections::VecDeque;
use std::ops::ControlFlow;
use std::time::Instant;

use super::convexify::{on_bound, ActiveTerm, At, Bounds, JtjConvexification};
use super::hessian::{self, variable_blocks, BlockBfgs, Convexifier};
use super::log::{format_record, header, IterationObserver, IterationRecord, Phase};
use super::merit::{dist, l1_violation, merit, predicted_reduction};
use super::qp::{ClarabelQp, ClarabelQpSettings, ElasticQp, QpSolution, QpSolver, QpStatus};
use super::{HessianMode, Residuals, SqpResult, SqpSettings, SqpStatus};
use crate::nlp::{csc_matvec_add, csc_tmatvec_add, CscPattern, HessianBlock, Nlp};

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
}

impl<'a> SqpSolver<'a> {
    /// A solver with the given settings.
    pub fn new(settings: SqpSettings) -> Self {
        Self {
            settings,
            observers: Vec::new(),
            eps_label: f64::NAN,
            phase: Phase::Nlp,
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
        loop {
            let exit = match s.failed_start.take() {
                Some(exit) => exit,
                None => {
                    let kkt = s.evaluate();
                    let record = s.record(&kkt);
                    for o in self.observers.iter_mut() {
                        o.on_iteration(&record);
                    }
                    match s.iterate(&kkt) {
                        ControlFlow::Continue(()) => continue,
                        ControlFlow::Break(exit) => exit,
                    }
                }
            };
            return s.finish(exit);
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

/// The NLP with the objective scaled by `sf` and row `i` by `dc[i]`, timing its evaluations.
struct Scaled<'n> {
    nlp: &'n dyn Nlp,
    sf: f64,
    dc: Vec<f64>,
    jrow: Vec<usize>,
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
    fn derivs(&mut self, x: &[f64], g: &mut [f64], jv: &mut [f64]) {
        let t = Instant::now();
        self.nlp.gradient(x, g);
        g.iter_mut().for_each(|v| *v *= self.sf);
        self.nlp.jacobian_values(x, jv);
        for (v, &r) in jv.iter_mut().zip(&self.jrow) {
            *v *= self.dc[r];
        }
        self.eval_time += t.elapsed().as_secs_f64();
    }
    fn evaluate(&mut self, p: &mut Point) {
        p.f = self.values(&p.x, &mut p.c);
        self.derivs(&p.x, &mut p.g, &mut p.jv);
    }
    /// IPOPT's rule: scale the objective and each row so that its largest gradient entry at
    /// `p` is at most `target` (factors at least `1e-8`).
    fn set_scaling(&mut self, p: &Point, m: usize, target: f64) {
        let gmax = inf_norm(&p.g);
        if gmax > target {
            self.sf = (target / gmax).max(1e-8);
        }
        let mut rmax = vec![0.0f64; m];
        for (k, &r) in self.jrow.iter().enumerate() {
            rmax[r] = rmax[r].max(p.jv[k].abs());
        }
        for i in 0..m {
            if rmax[i] > target {
                self.dc[i] = (target / rmax[i]).max(1e-8);
            }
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
        let qp_solver = Box::new(ClarabelQp::new(ClarabelQpSettings {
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

    /// The log record of the current point (with the last step's columns); printed when
    /// verbose.
    fn record(&mut self, kkt: &Kkt) -> IterationRecord {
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
            duration: None,
        };
        if self.st.verbose {
            if self.iter % 20 == 0 {
                eprintln!("{}", header());
            }
            eprintln!("{}", format_record(&rec));
        }
        self.log.push(rec.clone());
        rec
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

    /// The QP's Hessian: the exact Lagrangian Hessian, if it is not positive definite then
    /// with the `J'J` term, else with its element blocks clipped and `delta I`; or BFGS. Then
    /// the proximal `sigma I`.
    fn form_hessian(&mut self, kkt: &Kkt) -> ControlFlow<Exit, HessianInfo> {
        let n = self.n;
        self.qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
        let mut info = HessianInfo {
            delta: 0.0,
            term: ActiveTerm::default(),
            clipped: false,
        };
        let pinned = {
            let (r, tol) = (kkt.residuals, self.st.tol);
            (r.stationarity <= tol && r.infeasibility <= tol && r.complementarity > tol)
                .then(|| tol * dual_scale(&self.lam, &self.mu))
        };
        let at = At {
            x: &self.p.x,
            c: &self.p.c,
            g: &self.p.g,
            lam: &self.lam,
            mu: &self.mu,
        };
        let bounds = Bounds {
            xl: &self.xl,
            xu: &self.xu,
            cl: &self.cl,
            cu: &self.cu,
        };
        match &mut self.hessian {
            HessianModel::Exact {
                values,
                blocks,
                factor,
                jtj,
            } => {
                let t = Instant::now();
                let lw: Vec<f64> = (0..self.m).map(|i| self.lam[i] * self.sc.dc[i]).collect();
                self.sc
                    .nlp
                    .hessian_values(&self.p.x, self.sc.sf, &lw, values);
                self.sc.eval_time += t.elapsed().as_secs_f64();
                if !finite(values) {
                    return ControlFlow::Break(Exit::at_current(
                        SqpStatus::NumericalFailure,
                        "non-finite Hessian",
                        kkt.residuals,
                    ));
                }
                scatter(&mut self.qp.p_vals, &self.qp.hess_slot, values);
                let nv = self.qp.p_pat.colptr[n];
                if !factor.is_pd(&self.qp.p_vals[..nv]) {
                    if let Some(jtj) = jtj.as_mut().filter(|_| n > 0) {
                        info.term = JtjConvexification::active(&at, &bounds, pinned);
                        jtj.apply(
                            &mut info.term,
                            &mut self.qp,
                            factor,
                            &self.p.jv,
                            self.st.convexify_rho_max,
                        );
                    }
                    if info.term.rho == 0.0 && !blocks.is_empty() {
                        let mut clipped = values.clone();
                        hessian::clip_blocks(&mut clipped, blocks);
                        self.qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
                        scatter(&mut self.qp.p_vals, &self.qp.hess_slot, &clipped);
                        info.clipped = true;
                    }
                    if info.term.rho == 0.0 {
                        let diag = self.qp.diag_slot.clone();
                        info.delta = factor.convexify(&mut self.qp.p_vals, &diag, self.delta_floor);
                    }
                }
            }
            HessianModel::Bfgs(b) => b.write(&mut self.qp.p_vals, &self.qp.block_slot),
        }
        if self.sigma > 0.0 {
            for &s in &self.qp.diag_slot {
                self.qp.p_vals[s] += self.sigma;
            }
        }
        ControlFlow::Continue(info)
    }

    /// One QP solve, counted in the totals and in `its` (the log's qpit).
    fn solve_qp_once(&mut self, its: &mut u32) -> QpSolution {
        let s = self.qp_solver.solve(&self.qp);
        self.qp_solves += 1;
        self.qp_iterations += s.iterations as u64;
        *its += s.iterations;
        s
    }

    /// Sets up the QP at the current point and solves it; a failed QP is retried once with a
    /// heavier `delta I` from a cold QP solver.
    fn solve_qp(&mut self, kkt: &Kkt, h: &mut HessianInfo) -> ControlFlow<Exit, Step> {
        self.qp.set_jacobian(&self.p.jv);
        let (r_row, r_bnd) = if h.term.rho > 0.0 {
            let (gq, r_row, r_bnd) = h.term.gradient(
                &self.at(),
                &self.bounds(),
                &self.p.c,
                &self.jpat,
                &self.jcsc,
            );
            self.qp.set_gradient(&gq, self.nu);
            (r_row, r_bnd)
        } else {
            self.qp.set_gradient(&self.p.g, self.nu);
            (vec![0.0; self.m], vec![0.0; self.n])
        };
        self.qp
            .set_rhs(&self.p.x, &self.xl, &self.xu, &self.p.c, &self.cl, &self.cu);
        if self.iter == 0 && self.warm && self.st.seed_active_set {
            // A warm start (the next eps stage, a flipped piece) usually keeps most of its
            // predecessor's active set: guess it from the multipliers' signs and the bounds
            // at the start, so the first QP can go to the shortcut, not to Clarabel.
            let (rows, bounds) = self.warm_active_set();
            self.qp_solver.seed_active_set(&self.qp, &rows, &bounds);
        }
        let mut its = 0;
        let mut sol = self.solve_qp_once(&mut its);
        if sol.status == QpStatus::Failed {
            let extra = (10.0 * h.delta).max(1.0);
            for &s in &self.qp.diag_slot {
                self.qp.p_vals[s] += extra;
            }
            h.delta += extra;
            if let HessianModel::Bfgs(b) = &mut self.hessian {
                b.reset();
            }
            self.qp_solver.reset();
            sol = self.solve_qp_once(&mut its);
            if sol.status == QpStatus::Failed {
                return ControlFlow::Break(Exit::at_current(
                    SqpStatus::NumericalFailure,
                    "QP subproblem failed repeatedly",
                    kkt.residuals,
                ));
            }
        }
        let lin_viol = self.lin_viol(&sol.d);
        ControlFlow::Continue(Step {
            sol,
            lin_viol,
            r_row,
            r_bnd,
            qp_iterations: its,
        })
    }

    /// The active set a warm start suggests: a row is held at the side its multiplier's sign
    /// points to (IPOPT's convention: lower `< 0 <` upper) when it sits on or beyond that
    /// side, a variable at a bound it sits on (the shortcut releases the wrong-signed ones).
    #[allow(clippy::type_complexity)] // (per-row side, per-variable side)
    fn warm_active_set(&self) -> (Vec<Option<i8>>, Vec<Option<i8>>) {
        let (p, lam) = (&self.p, &self.lam);
        let tiny = 1e-9 * (1.0 + inf_norm(lam));
        let rows = (0..lam.len())
            .map(|i| {
                let c = p.c[i];
                if lam[i] < -tiny && (c <= self.cl[i] || on_bound(c, self.cl[i])) {
                    Some(-1)
                } else if lam[i] > tiny && (c >= self.cu[i] || on_bound(c, self.cu[i])) {
                    Some(1)
                } else {
                    None
                }
            })
            .collect();
        let bounds = (0..p.x.len())
            .map(|j| {
                if on_bound(p.x[j], self.xl[j]) {
                    Some(-1)
                } else if on_bound(p.x[j], self.xu[j]) {
                    Some(1)
                } else {
                    None
                }
            })
            .collect();
        (rows, bounds)
    }

    /// l1 violation of the constraints linearised at the current point, at the step `d`.
    fn lin_viol(&self, d: &[f64]) -> f64 {
        let mut r = self.p.c.clone();
        csc_matvec_add(&self.jpat, &self.jcsc, d, &mut r);
        l1_violation(&r, &self.cl, &self.cu)
    }

    /// Steering (Byrd, Nocedal & Waltz): when the step leaves most of the linearised
    /// violation, a QP with a very large penalty gives the best achievable decrease, and the
    /// penalty grows tenfold until the step achieves `steering_fraction` of it. No achievable
    /// decrease while infeasible, three times, means a stationary point of the violation.
    fn steer(&mut self, kkt: &Kkt, step: &mut Step) -> ControlFlow<Exit> {
        let st = self.st.clone();
        let (viol, r) = (kkt.viol, kkt.residuals);
        let thr = 1e-9_f64.max(1e-8 * viol);
        // The best achievable decrease is at most `viol`: a step already removing the
        // required fraction of it needs no feasibility QP.
        if !(step.lin_viol > thr
            && viol > 0.0
            && step.lin_viol > (1.0 - st.steering_fraction) * viol)
        {
            self.streaks.infeasible_stalls = 0;
            return ControlFlow::Continue(());
        }
        let nu_inf = st.penalty_max.min((1e4 * self.nu).max(1e6));
        self.qp.set_penalty(nu_inf);
        let sol_inf = self.solve_qp_once(&mut step.qp_iterations);
        let lv_inf = if sol_inf.status == QpStatus::Failed {
            step.lin_viol
        } else {
            self.lin_viol(&sol_inf.d)
        };
        if viol - lv_inf <= STALL_FRACTION * viol && r.infeasibility > st.tol {
            self.streaks.infeasible_stalls += 1;
            if self.streaks.infeasible_stalls >= 3 || self.nu >= st.penalty_max {
                return ControlFlow::Break(self.infeasible_exit(kkt));
            }
            self.nu = (self.nu * 10.0).min(st.penalty_max);
            self.qp.set_penalty(self.nu);
            step.sol = self.solve_qp_once(&mut step.qp_iterations);
            step.lin_viol = self.lin_viol(&step.sol.d);
            return ControlFlow::Continue(());
        }
        self.streaks.infeasible_stalls = 0;
        while self.nu < st.penalty_max
            && step.lin_viol > viol - st.steering_fraction * (viol - lv_inf) + thr
        {
            self.nu = (self.nu * 10.0).min(st.penalty_max);
            self.qp.set_penalty(self.nu);
            let s2 = self.solve_qp_once(&mut step.qp_iterations);
            if s2.status == QpStatus::Failed {
                break;
            }
            step.sol = s2;
            step.lin_viol = self.lin_viol(&step.sol.d);
        }
        if st.verbose {
            let model = |d: &[f64]| {
                dot(&self.p.g, d) + 0.5 * sym_quad(&self.qp.p_pat, &self.qp.p_vals, d, self.n)
            };
            eprintln!(
                "      steering: viol {viol:.3e} lin_viol {:.3e} best {lv_inf:.3e} -> nu {:.1e}; model {:.3e} vs {:.3e}; |d| {:.2e} vs {:.2e} status {:?}",
                step.lin_viol,
                self.nu,
                model(&step.sol.d),
                model(&sol_inf.d),
                inf_norm(&step.sol.d),
                inf_norm(&sol_inf.d),
                step.sol.status
            );
        }
        ControlFlow::Continue(())
    }

    /// The exit at a stationary point of the violation: the least infeasible point seen,
    /// locally infeasible, or a numerical failure when that point is feasible.
    fn infeasible_exit(&mut self, kkt: &Kkt) -> Exit {
        let mut pb = self.p.clone();
        pb.x = self.best.1.clone();
        pb.f = self.sc.values(&pb.x, &mut pb.c);
        let residuals = Residuals {
            infeasibility: self.best.2,
            ..kkt.residuals
        };
        let (status, message) = if self.best.2 <= self.st.tol {
            (
                SqpStatus::NumericalFailure,
                "the linearised constraints stopped reducing the violation; returning the \
                 feasible point seen earlier (multipliers and stationarity are the last \
                 iterate's)",
            )
        } else {
            (
                SqpStatus::LocallyInfeasible,
                "stationary point of the constraint violation",
            )
        };
        Exit {
            status,
            message: message.into(),
            point: Some(pb),
            residuals,
        }
    }

    /// Armijo backtracking on the l1 merit `f + nu ||viol||_1` against the QP model's
    /// predicted reduction (the largest of the last `nonmonotone` merit values as the
    /// reference), with up to `max_soc` second-order corrections after a rejected full step.
    fn line_search(&mut self, kkt: &Kkt, h: &HessianInfo, step: &mut Step) -> Option<Accepted> {
        let st = self.st.clone();
        let (n, viol) = (self.n, kkt.viol);
        let d = step.sol.d.clone();
        let gd = dot(&self.p.g, &d);
        let d_bd = sym_quad(&self.qp.p_pat, &self.qp.p_vals, &d, n);
        // Merit penalty large enough for the step to be a descent direction of the model
        // (Nocedal & Wright 18.36, with the elastic linearised violation).
        if viol - step.lin_viol > 1e-12 * (1.0 + viol) {
            let need = (gd + 0.5 * d_bd) / (0.9 * (viol - step.lin_viol));
            if need > self.nu {
                self.nu = (need.max(1.5 * self.nu)).min(st.penalty_max);
            }
        }
        let nu = self.nu;
        let pred = predicted_reduction(gd, d_bd, nu, viol, step.lin_viol).max(0.0);
        self.merit_hist.push_back((self.p.f, viol));
        while self.merit_hist.len() > st.nonmonotone.max(1) {
            self.merit_hist.pop_front();
        }
        let phi0 = self
            .merit_hist
            .iter()
            .fold(f64::NEG_INFINITY, |a, &(f, v)| a.max(merit(f, v, nu)));
        self.qp.set_penalty(nu);
        let mut trial = Point::zeros(n, self.m, self.p.jv.len());
        let noise = 1e-13 * (1.0 + phi0.abs());
        let mut alpha = 1.0;
        for bt in 0..=st.max_backtracks {
            for j in 0..n {
                trial.x[j] = (self.p.x[j] + alpha * d[j]).max(self.xl[j]).min(self.xu[j]);
            }
            trial.f = self.sc.values(&trial.x, &mut trial.c);
            let ok_vals = trial.f.is_finite() && finite(&trial.c);
            let phi = if ok_vals {
                merit(trial.f, l1_violation(&trial.c, &self.cl, &self.cu), nu)
            } else {
                f64::INFINITY
            };
            if phi <= phi0 - st.armijo * alpha * pred + noise {
                return Some(Accepted {
                    trial,
                    alpha,
                    soc: false,
                    d,
                    lambda: step.sol.lambda.clone(),
                    mu: step.sol.mu.clone(),
                });
            }
            if bt == 0 && st.second_order_correction && ok_vals && self.m > 0 {
                let target = phi0 - st.armijo * pred + noise;
                if let Some(acc) = self.second_order_correction(h, step, &trial, phi, target) {
                    return Some(acc);
                }
            }
            alpha *= if ok_vals { 0.5 } else { 0.25 };
        }
        None
    }

    /// Second-order corrections (up to `max_soc`, as in IPOPT) after the full step to `trial`
    /// was rejected: each aims the linearisation at `c(x + d_prev) - J d_prev` and is
    /// accepted when its merit is at most `target`; stops when the merit does not improve
    /// by 1%.
    fn second_order_correction(
        &mut self,
        h: &HessianInfo,
        step: &mut Step,
        trial: &Point,
        phi_full: f64,
        target: f64,
    ) -> Option<Accepted> {
        let (n, m, nu) = (self.n, self.m, self.nu);
        let mut d_prev = step.sol.d.clone();
        let mut c_prev = trial.c.clone();
        let mut phi_prev = phi_full;
        for _ in 0..self.st.max_soc {
            let mut jd = vec![0.0; m];
            csc_matvec_add(&self.jpat, &self.jcsc, &d_prev, &mut jd);
            let csoc: Vec<f64> = (0..m).map(|i| c_prev[i] - jd[i]).collect();
            self.qp
                .set_rhs(&self.p.x, &self.xl, &self.xu, &csoc, &self.cl, &self.cu);
            // The J'J term must aim at the corrected targets too.
            let r_soc = (h.term.rho > 0.0).then(|| {
                let (gq, r, _) =
                    h.term
                        .gradient(&self.at(), &self.bounds(), &csoc, &self.jpat, &self.jcsc);
                self.qp.set_gradient(&gq, nu);
                r
            });
            let ssoc = self.solve_qp_once(&mut step.qp_iterations);
            if ssoc.status == QpStatus::Failed {
                return None;
            }
            let xs: Vec<f64> = (0..n)
                .map(|j| (self.p.x[j] + ssoc.d[j]).max(self.xl[j]).min(self.xu[j]))
                .collect();
            let mut cs = vec![0.0; m];
            let fs = self.sc.values(&xs, &mut cs);
            if !(fs.is_finite() && finite(&cs)) {
                return None;
            }
            let phis = merit(fs, l1_violation(&cs, &self.cl, &self.cu), nu);
            if phis <= target {
                if let Some(r) = r_soc {
                    step.r_row = r;
                }
                let mut t = Point::zeros(n, m, self.p.jv.len());
                t.x = xs;
                t.f = fs;
                t.c = cs;
                return Some(Accepted {
                    trial: t,
                    alpha: 1.0,
                    soc: true,
                    d: ssoc.d,
                    lambda: ssoc.lambda,
                    mu: ssoc.mu,
                });
            }
            // IPOPT stops correcting when the merit does not improve enough.
            if phis > 0.99 * phi_prev {
                return None;
            }
            phi_prev = phis;
            d_prev = ssoc.d;
            c_prev = cs;
        }
        None
    }

    /// A failed line search: a larger `delta` floor and proximal damping, a cold QP solver
    /// (and BFGS); five in a row end the solve.
    fn reject(&mut self, kkt: &Kkt, h: &HessianInfo, step: &Step) -> ControlFlow<Exit> {
        self.streaks.line_search_failures += 1;
        self.delta_floor = (self.delta_floor * 100.0).max(1e-4);
        if self.st.proximal_init > 0.0 {
            self.sigma = (10.0 * self.sigma).max(self.st.proximal_init).min(1e8);
        }
        if let HessianModel::Bfgs(b) = &mut self.hessian {
            b.reset();
        }
        self.qp_solver.reset();
        if self.streaks.line_search_failures >= 5 {
            let s = stalled_status(&kkt.residuals, &self.st);
            return ControlFlow::Break(Exit::at_current(
                s,
                "line search failed repeatedly",
                kkt.residuals,
            ));
        }
        self.prev = StepSummary {
            alpha: 0.0,
            step_norm: 0.0,
            qp_status: Some(step.sol.status),
            qp_iterations: step.qp_iterations,
            regularization: h.delta,
            soc: false,
            clipped: h.clipped,
        };
        self.iter += 1;
        ControlFlow::Continue(())
    }

    /// Moves to the accepted point: adapts `delta` and `sigma` to the step length, evaluates
    /// the derivatives there, updates BFGS, removes the `J'J` shift from the multipliers;
    /// five steps in a row too small to change `x` end the solve.
    fn accept(&mut self, h: &HessianInfo, step: &Step, acc: Accepted) -> ControlFlow<Exit> {
        let st = &self.st;
        let n = self.n;
        self.streaks.line_search_failures = 0;
        self.delta_floor = (self.delta_floor / 10.0).max(st.delta_min);
        if st.proximal_init > 0.0 {
            if acc.alpha < 0.125 {
                self.sigma = (10.0 * self.sigma).max(st.proximal_init).min(1e8);
            } else if acc.alpha >= 1.0 {
                self.sigma = if self.sigma / 10.0 < st.proximal_init {
                    0.0
                } else {
                    self.sigma / 10.0
                };
            }
        }
        let Accepted {
            mut trial,
            alpha,
            soc,
            d,
            mut lambda,
            mut mu,
        } = acc;
        self.sc.derivs(&trial.x, &mut trial.g, &mut trial.jv);
        if !trial.f.is_finite() || !finite(&trial.g) || !finite(&trial.jv) {
            let r = self.log.last().map(record_residuals).unwrap_or_default();
            return ControlFlow::Break(Exit::at_current(
                SqpStatus::NumericalFailure,
                "non-finite derivatives",
                r,
            ));
        }
        let step_norm = (0..n)
            .map(|j| (trial.x[j] - self.p.x[j]).abs())
            .fold(0.0, f64::max);
        if let HessianModel::Bfgs(b) = &mut self.hessian {
            let s: Vec<f64> = (0..n).map(|j| trial.x[j] - self.p.x[j]).collect();
            let mut y: Vec<f64> = (0..n).map(|j| trial.g[j] - self.p.g[j]).collect();
            // y += (J_new - J_old)' lambda, through the triplets.
            for (k, &(i, j)) in self.jstruct.iter().enumerate() {
                y[j] += (trial.jv[k] - self.p.jv[k]) * lambda[i];
            }
            b.update(&s, &y);
        }
        if step_norm <= 1e-14 * (1.0 + inf_norm(&self.p.x)) {
            self.streaks.tiny_steps += 1;
        } else {
            self.streaks.tiny_steps = 0;
        }
        if h.term.rho > 0.0 {
            h.term.unshift(
                &d,
                &step.r_row,
                &step.r_bnd,
                &self.jpat,
                &self.jcsc,
                &mut lambda,
                &mut mu,
            );
        }
        self.p = trial;
        self.lam = lambda;
        self.mu = mu;
        self.prev = StepSummary {
            alpha,
            step_norm,
            qp_status: Some(step.sol.status),
            qp_iterations: step.qp_iterations,
            regularization: if h.term.rho > 0.0 {
                -h.term.rho
            } else {
                h.delta
            },
            soc,
            clipped: h.clipped,
        };
        self.iter += 1;
        if self.streaks.tiny_steps >= 5 {
            let kkt = self.evaluate();
            let s = stalled_status(&kkt.residuals, &self.st);
            return ControlFlow::Break(Exit::at_current(s, "step stalled", kkt.residuals));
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

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, &b| a.max(b.abs()))
}
