//! The elastic QP subproblem and its Clarabel wrapper.
//!
//! Variables `z = [d (n), v (m), w (m)]`:
//! ```text
//! minimize   g'd + 0.5 d'Bd + rho * sum(v + w)
//! subject to cl <= c + J d + v - w <= cu,   xl - x <= d <= xu - x,   v, w >= 0
//! ```
//! in Clarabel's form `A z + s = b, s in K` with the equality rows first (zero cone) and all
//! one-sided rows after (nonnegative cone). The sparsity of `P` and `A` is fixed at
//! construction (explicit zeros kept) and values are updated in place each iteration.

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::active_set::{ActiveSet, ActiveSetData, ActiveSetKkt, Row};
use crate::nlp::CscPattern;

/// Outcome of one QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum QpStatus {
    /// Solved to the requested accuracy.
    Solved,
    /// Solved to reduced accuracy (accepted).
    AlmostSolved,
    /// Solved by KKT solves on the previous active set (at most
    /// `SqpSettings::active_set_rounds` + 1, with working-set changes between them), verified
    /// against the full QP's KKT conditions (the `active_set` module).
    ActiveSet,
    /// Clarabel failed (infeasible/unbounded/numerical/iteration limit).
    Failed,
}

impl QpStatus {
    /// Short label for the log.
    pub fn label(&self) -> &'static str {
        match self {
            QpStatus::Solved => "ok",
            QpStatus::AlmostSolved => "almost",
            QpStatus::ActiveSet => "as",
            QpStatus::Failed => "FAIL",
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum RowSrc {
    /// Constraint row `i` with sign `s` (+1: `J d + v - w <= b`, -1: the negated lower side).
    Con(usize, f64, Side),
    /// Lower (`-d_j <= x_j - xl_j`) or upper bound of variable `j`.
    Bound(usize, Side),
    /// `-v_i <= 0` (`k = 0`) or `-w_i <= 0` (`k = 1`).
    Slack(usize, usize),
}

/// Largest distance of a QP inequality from its bound (scaled units). Far bounds are
/// constraints of the problem (not infinite), but the QP needs none of them farther than
/// this: the point brick with `base_x` in `[-1e9, 1e9]` failed its QPs, with `1e8` it solved.
const FAR: f64 = 1e7;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Side {
    Eq,
    Lower,
    Upper,
}

impl Side {
    /// The active set's side: `-1` lower, `1` upper, `0` equality.
    fn sign(self) -> i8 {
        match self {
            Side::Eq => 0,
            Side::Lower => -1,
            Side::Upper => 1,
        }
    }
}

/// Elastic QP subproblem with a fixed sparsity structure.
pub struct ElasticQp {
    n: usize,
    m: usize,
    nz: usize,
    rows: Vec<RowSrc>,
    n_eq: usize,
    /// `P` pattern (upper triangle, `nz x nz`) and values.
    pub p_pat: CscPattern,
    /// `P` values.
    pub p_vals: Vec<f64>,
    /// Slot in `P` of each Hessian triplet (lower triangle given, stored transposed).
    pub hess_slot: Vec<usize>,
    /// Slot in `P` of the diagonal `(j, j)`, `j < n`.
    pub diag_slot: Vec<usize>,
    /// Slots of the dense upper triangles of extra blocks (quasi-Newton), per block.
    pub block_slot: Vec<Vec<usize>>,
    /// Slots of the extra `(row, col)` entries passed to [`ElasticQp::new`].
    pub extra_slot: Vec<usize>,
    a_pat: CscPattern,
    a_vals: Vec<f64>,
    /// Per A-triplet: (Jacobian triplet index or usize::MAX for constant, coefficient).
    a_src: Vec<(usize, f64)>,
    q: Vec<f64>,
    b: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
    settings: DefaultSettings<f64>,
    /// Rebuild the Clarabel solver (fresh equilibration) instead of updating in place.
    pub rebuild_each_solve: bool,
    /// Try the active-set shortcut before Clarabel. Default true.
    pub use_active_set: bool,
    /// Working-set changes the shortcut may make before handing over to Clarabel. Default 12.
    pub active_set_rounds: usize,
    /// QPs solved by the active-set shortcut.
    pub active_set_solves: usize,
    /// Total QP time, Clarabel and shortcut (s).
    pub time: f64,
    jac: Vec<(usize, usize)>,
    jv: Vec<f64>,
    fixed: Vec<bool>,
    tol: f64,
    kkt: Option<ActiveSetKkt>,
    active: Option<ActiveSet>,
}

/// Dimensions of the elastic QP and of the KKT system each interior-point iteration factors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct QpSize {
    /// QP variables (the step and the elastic slacks).
    pub variables: usize,
    /// QP rows (equalities, one-sided rows, bounds, slack signs).
    pub rows: usize,
    /// Nonzeros of the upper triangle of the KKT matrix `[P A'; A -W]`, diagonal included.
    pub kkt_nonzeros: usize,
    /// Nonzeros of its Cholesky-pattern factor under an approximate minimum degree ordering
    /// (faer's symbolic analysis, simplicial): the fill each factorisation works on.
    pub factor_nonzeros: usize,
}

/// Solution of one QP.
#[derive(Clone, Debug)]
pub struct QpSolution {
    /// Status.
    pub status: QpStatus,
    /// Step `d`.
    pub d: Vec<f64>,
    /// Constraint multipliers (`lambda`, IPOPT sign convention).
    pub lambda: Vec<f64>,
    /// Bound multipliers.
    pub mu: Vec<f64>,
    /// Sum of elastic slacks.
    pub elastic: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl ElasticQp {
    /// Sets up the structure. `jac` is the Jacobian structure, `hess` the lower-triangle
    /// Hessian structure, `blocks` extra dense diagonal blocks (quasi-Newton), `extra` further
    /// entries of `P` (the `J'J` pattern of the convexification), `xl/xu` and
    /// `cl/cu` the (scaled) bounds; only finite bounds produce rows.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n: usize,
        m: usize,
        jac: &[(usize, usize)],
        hess: &[(usize, usize)],
        blocks: &[Vec<usize>],
        extra: &[(usize, usize)],
        xl: &[f64],
        xu: &[f64],
        cl: &[f64],
        cu: &[f64],
        tol: f64,
    ) -> Self {
        let nz = n + 2 * m;
        // P pattern.
        let mut pt: Vec<(usize, usize)> = hess.iter().map(|&(i, j)| (i.min(j), i.max(j))).collect();
        let nh = pt.len();
        for j in 0..n {
            pt.push((j, j));
        }
        let mut block_ranges = Vec::new();
        for blk in blocks {
            let s = pt.len();
            for (a, &i) in blk.iter().enumerate() {
                for &j in &blk[a..] {
                    pt.push((i.min(j), i.max(j)));
                }
            }
            block_ranges.push(s..pt.len());
        }
        let e0 = pt.len();
        pt.extend(extra.iter().map(|&(i, j)| (i.min(j), i.max(j))));
        let p_pat = CscPattern::from_triplets(nz, nz, &pt);
        let extra_slot = p_pat.slot[e0..].to_vec();
        let hess_slot = p_pat.slot[..nh].to_vec();
        let diag_slot = p_pat.slot[nh..nh + n].to_vec();
        let block_slot = block_ranges
            .iter()
            .map(|r| p_pat.slot[r.clone()].to_vec())
            .collect();
        let p_vals = vec![0.0; p_pat.nnz()];

        // Rows: equalities first.
        let mut rows = Vec::new();
        for i in 0..m {
            if cl[i] == cu[i] && cl[i].is_finite() {
                rows.push(RowSrc::Con(i, 1.0, Side::Eq));
            }
        }
        let n_eq = rows.len();
        for i in 0..m {
            if cl[i] == cu[i] && cl[i].is_finite() {
                continue;
            }
            if cl[i].is_finite() {
                rows.push(RowSrc::Con(i, -1.0, Side::Lower));
            }
            if cu[i].is_finite() {
                rows.push(RowSrc::Con(i, 1.0, Side::Upper));
            }
        }
        for j in 0..n {
            if xl[j].is_finite() {
                rows.push(RowSrc::Bound(j, Side::Lower));
            }
            if xu[j].is_finite() {
                rows.push(RowSrc::Bound(j, Side::Upper));
            }
        }
        for i in 0..m {
            rows.push(RowSrc::Slack(i, 0));
            rows.push(RowSrc::Slack(i, 1));
        }
        let mut jac_by_row: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (k, &(i, _)) in jac.iter().enumerate() {
            jac_by_row[i].push(k);
        }
        let mut at = Vec::new();
        let mut a_src = Vec::new();
        for (r, src) in rows.iter().enumerate() {
            match *src {
                RowSrc::Con(i, s, _) => {
                    for &k in &jac_by_row[i] {
                        at.push((r, jac[k].1));
                        a_src.push((k, s));
                    }
                    at.push((r, n + i));
                    a_src.push((usize::MAX, s));
                    at.push((r, n + m + i));
                    a_src.push((usize::MAX, -s));
                }
                RowSrc::Bound(j, side) => {
                    at.push((r, j));
                    a_src.push((usize::MAX, if side == Side::Lower { -1.0 } else { 1.0 }));
                }
                RowSrc::Slack(i, k) => {
                    at.push((r, n + k * m + i));
                    a_src.push((usize::MAX, -1.0));
                }
            }
        }
        let a_pat = CscPattern::from_triplets(rows.len(), nz, &at);
        let a_vals = vec![0.0; a_pat.nnz()];
        let mut settings = DefaultSettings::<f64>::default();
        settings.verbose = false;
        settings.presolve_enable = false;
        settings.input_sparse_dropzeros = false;
        settings.tol_gap_abs = tol;
        settings.tol_gap_rel = tol;
        settings.tol_feas = tol;
        settings.tol_ktratio = 1e-7;
        settings.max_iter = 200;
        Self {
            n,
            m,
            nz,
            b: vec![0.0; rows.len()],
            rows,
            n_eq,
            p_pat,
            p_vals,
            hess_slot,
            diag_slot,
            block_slot,
            extra_slot,
            a_pat,
            a_vals,
            a_src,
            q: vec![0.0; nz],
            solver: None,
            settings,
            rebuild_each_solve: false,
            use_active_set: true,
            active_set_rounds: 12,
            active_set_solves: 0,
            time: 0.0,
            jac: jac.to_vec(),
            jv: vec![0.0; jac.len()],
            fixed: (0..n).map(|j| xl[j] == xu[j]).collect(),
            tol,
            kkt: None,
            active: None,
        }
    }

    /// Number of QP variables.
    pub fn n_vars(&self) -> usize {
        self.nz
    }
    /// Number of QP rows.
    pub fn n_rows(&self) -> usize {
        self.rows.len()
    }
    /// The QP's dimensions and its KKT system's fill (one symbolic analysis).
    pub fn size(&self) -> QpSize {
        use faer::sparse::linalg::cholesky::{
            factorize_symbolic_cholesky, CholeskySymbolicParams, SymmetricOrdering,
        };
        use faer::sparse::linalg::SupernodalThreshold;
        let (nz, nr) = (self.nz, self.rows.len());
        let dim = nz + nr;
        let mut trip: Vec<(usize, usize)> = (0..dim).map(|j| (j, j)).collect();
        for c in 0..nz {
            for k in self.p_pat.colptr[c]..self.p_pat.colptr[c + 1] {
                trip.push((self.p_pat.rowval[k], c));
            }
            // A(r, c) sits above the diagonal at (c, nz + r).
            for k in self.a_pat.colptr[c]..self.a_pat.colptr[c + 1] {
                trip.push((c, nz + self.a_pat.rowval[k]));
            }
        }
        let kkt = CscPattern::from_triplets(dim, dim, &trip);
        let sym = faer::sparse::SymbolicSparseColMatRef::new_checked(
            dim,
            dim,
            &kkt.colptr,
            None,
            &kkt.rowval,
        );
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        };
        let factor_nonzeros =
            factorize_symbolic_cholesky(sym, faer::Side::Upper, SymmetricOrdering::Amd, params)
                .map(|f| f.len_val())
                .unwrap_or(0);
        QpSize {
            variables: nz,
            rows: nr,
            kkt_nonzeros: kkt.nnz(),
            factor_nonzeros,
        }
    }

    /// Nonzeros of `P` and `A`.
    pub fn nnz(&self) -> (usize, usize) {
        (self.p_pat.nnz(), self.a_pat.nnz())
    }

    /// Sets `A` from the (scaled) Jacobian values.
    pub fn set_jacobian(&mut self, jv: &[f64]) {
        self.jv.copy_from_slice(jv);
        self.a_vals.iter_mut().for_each(|v| *v = 0.0);
        for (t, &(k, s)) in self.a_src.iter().enumerate() {
            let v = if k == usize::MAX { s } else { s * jv[k] };
            self.a_vals[self.a_pat.slot[t]] += v;
        }
    }

    /// Sets `q` from the gradient and the elastic penalty.
    pub fn set_gradient(&mut self, g: &[f64], rho: f64) {
        self.q[..self.n].copy_from_slice(g);
        self.q[self.n..].iter_mut().for_each(|v| *v = rho);
    }
    /// Changes only the elastic penalty.
    pub fn set_penalty(&mut self, rho: f64) {
        self.q[self.n..].iter_mut().for_each(|v| *v = rho);
    }

    /// Sets `b` from constraint values and bounds at the current point.
    pub fn set_rhs(
        &mut self,
        x: &[f64],
        xl: &[f64],
        xu: &[f64],
        c: &[f64],
        cl: &[f64],
        cu: &[f64],
    ) {
        for (r, src) in self.rows.iter().enumerate() {
            // An inequality's distance is capped at FAR: a step of that length is never
            // taken, and slacks of 1e9 and more cost the interior point its accuracy.
            self.b[r] = match *src {
                RowSrc::Con(i, _, Side::Eq) => cl[i] - c[i],
                RowSrc::Con(i, _, Side::Lower) => (c[i] - cl[i]).min(FAR),
                RowSrc::Con(i, _, Side::Upper) => (cu[i] - c[i]).min(FAR),
                RowSrc::Bound(j, Side::Lower) => (x[j] - xl[j]).min(FAR),
                RowSrc::Bound(j, _) => (xu[j] - x[j]).min(FAR),
                RowSrc::Slack(..) => 0.0,
            };
        }
    }

    fn csc(p: &CscPattern, v: &[f64]) -> CscMatrix<f64> {
        CscMatrix::new(
            p.nrows,
            p.ncols,
            p.colptr.clone(),
            p.rowval.clone(),
            v.to_vec(),
        )
    }

    /// Drops the Clarabel solver so the next solve sets it up afresh.
    pub fn reset(&mut self) {
        self.solver = None;
        self.active = None;
    }

    /// Per constraint the `(lower, upper)` targets of `J_i d`, per variable the limits of `d`,
    /// read back from `b`.
    #[allow(clippy::type_complexity)]
    fn targets(&self) -> (Vec<(f64, f64)>, Vec<(f64, f64)>) {
        let inf = f64::INFINITY;
        let mut rt = vec![(-inf, inf); self.m];
        let mut bt = vec![(-inf, inf); self.n];
        for (r, src) in self.rows.iter().enumerate() {
            let b = self.b[r];
            match *src {
                RowSrc::Con(i, _, Side::Eq) => rt[i] = (b, b),
                RowSrc::Con(i, _, Side::Lower) => rt[i].0 = -b,
                RowSrc::Con(i, _, Side::Upper) => rt[i].1 = b,
                RowSrc::Bound(j, Side::Lower) => bt[j].0 = -b,
                RowSrc::Bound(j, _) => bt[j].1 = b,
                RowSrc::Slack(..) => {}
            }
        }
        (rt, bt)
    }

    /// Seeds the shortcut's active set before the first QP of a warm-started solve, when no
    /// interior-point solve has recorded one: per constraint the side held (`Some(-1)` lower,
    /// `Some(1)` upper; equalities are always held), per variable the bound held. Fixed
    /// variables are held whatever is given. An earlier recorded set is kept.
    pub fn seed_active_set(&mut self, rows: &[Option<i8>], bounds: &[Option<i8>]) {
        if self.active.is_some() || !self.use_active_set {
            return;
        }
        let mut act = ActiveSet {
            rows: vec![Row::Free; self.m],
            bounds: vec![None; self.n],
        };
        // Only sides the QP has (finite bounds) can be held.
        for src in &self.rows {
            match *src {
                RowSrc::Con(i, _, Side::Eq) => act.rows[i] = Row::Held(0),
                RowSrc::Con(i, _, side) if rows[i] == Some(side.sign()) => {
                    act.rows[i] = Row::Held(side.sign())
                }
                RowSrc::Bound(j, _) if self.fixed[j] => act.bounds[j] = Some(0),
                RowSrc::Bound(j, side) if bounds[j] == Some(side.sign()) => {
                    act.bounds[j] = Some(side.sign())
                }
                _ => {}
            }
        }
        self.active = Some(act);
    }

    /// The active-set shortcut on the last active set, if it verifies.
    fn try_active_set(&mut self) -> Option<QpSolution> {
        let mut act = self.active.clone()?;
        let (rt, bt) = self.targets();
        let (n, m, rows) = (self.n, self.m, &self.rows);
        let kkt = self.kkt.get_or_insert_with(|| {
            let mut bounded = vec![false; n];
            for src in rows {
                if let RowSrc::Bound(j, _) = *src {
                    bounded[j] = true;
                }
            }
            ActiveSetKkt::new(n, m, &self.p_pat, &self.jac, &bounded)
        });
        let data = ActiveSetData {
            p_vals: &self.p_vals,
            jv: &self.jv,
            g: &self.q[..self.n],
            rho: if self.m > 0 {
                self.q[self.n]
            } else {
                f64::INFINITY
            },
            row_targets: &rt,
            bound_targets: &bt,
            dual_tol: self.tol,
            primal_tol: 1e-13,
        };
        let s = kkt.solve(&mut act, &data, self.active_set_rounds)?;
        self.active = Some(act);
        self.active_set_solves += 1;
        Some(QpSolution {
            status: QpStatus::ActiveSet,
            d: s.d,
            lambda: s.lambda,
            mu: s.mu,
            elastic: s.elastic,
            iterations: 0,
        })
    }

    /// Records which rows the interior-point solution holds at equality (`s < z`) and which
    /// are elastic (a slack with `s >= z`, off its bound).
    fn record_active_set(&mut self) {
        self.active = None;
        let Some(s) = self.solver.as_ref() else {
            return;
        };
        let sol = &s.solution;
        let mut act = ActiveSet {
            rows: vec![Row::Free; self.m],
            bounds: vec![None; self.n],
        };
        // The slack rows come after every constraint row: a positive slack overrides `Held`.
        for (r, src) in self.rows.iter().enumerate() {
            let on = r < self.n_eq || sol.s[r] < sol.z[r];
            match *src {
                RowSrc::Con(i, _, Side::Eq) => act.rows[i] = Row::Held(0),
                RowSrc::Con(i, _, side) if on => act.rows[i] = Row::Held(side.sign()),
                // A fixed variable's multiplier has either sign.
                RowSrc::Bound(j, _) if self.fixed[j] => act.bounds[j] = Some(0),
                RowSrc::Bound(j, side) if on => act.bounds[j] = Some(side.sign()),
                RowSrc::Slack(i, k) if !on => {
                    act.rows[i] = Row::Elastic(if k == 0 { -1 } else { 1 })
                }
                _ => {}
            }
        }
        self.active = Some(act);
    }

    /// Solves the QP with the current data.
    pub fn solve(&mut self) -> QpSolution {
        let t0 = Instant::now();
        if self.use_active_set && !self.rebuild_each_solve {
            if let Some(sol) = self.try_active_set() {
                self.time += t0.elapsed().as_secs_f64();
                return sol;
            }
        }
        let mut fresh = false;
        if self.rebuild_each_solve {
            self.solver = None;
        }
        if let Some(s) = self.solver.as_mut() {
            let ok = s.update_P(&self.p_vals).is_ok()
                && s.update_A(&self.a_vals).is_ok()
                && s.update_q(&self.q).is_ok()
                && s.update_b(&self.b).is_ok();
            if !ok {
                self.solver = None;
            }
        }
        if self.solver.is_none() {
            fresh = true;
            self.solver = self.build();
        }
        let mut sol = self.run();
        if sol.status == QpStatus::Failed && !fresh {
            // Equilibration from an earlier iterate can be poor: retry from scratch.
            self.solver = self.build();
            sol = self.run();
        }
        if sol.status == QpStatus::Failed {
            self.active = None;
        } else {
            self.record_active_set();
        }
        self.time += t0.elapsed().as_secs_f64();
        sol
    }

    fn build(&self) -> Option<DefaultSolver<f64>> {
        let p = Self::csc(&self.p_pat, &self.p_vals);
        let a = Self::csc(&self.a_pat, &self.a_vals);
        let mut cones = Vec::new();
        if self.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(self.n_eq));
        }
        if self.rows.len() > self.n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(
                self.rows.len() - self.n_eq,
            ));
        }
        DefaultSolver::new(&p, &self.q, &a, &self.b, &cones, self.settings.clone()).ok()
    }

    fn run(&mut self) -> QpSolution {
        let (n, m) = (self.n, self.m);
        let mut out = QpSolution {
            status: QpStatus::Failed,
            d: vec![0.0; n],
            lambda: vec![0.0; m],
            mu: vec![0.0; n],
            elastic: 0.0,
            iterations: 0,
        };
        let Some(s) = self.solver.as_mut() else {
            return out;
        };
        s.solve();
        let sol = &s.solution;
        out.iterations = sol.iterations;
        out.status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            _ => QpStatus::Failed,
        };
        if out.status == QpStatus::Failed || sol.x.iter().any(|v| !v.is_finite()) {
            out.status = QpStatus::Failed;
            return out;
        }
        out.d.copy_from_slice(&sol.x[..n]);
        out.elastic = sol.x[n..].iter().map(|v| v.max(0.0)).sum();
        for (r, src) in self.rows.iter().enumerate() {
            let y = sol.z[r];
            match *src {
                RowSrc::Con(i, s, _) => out.lambda[i] += s * y,
                RowSrc::Bound(j, Side::Lower) => out.mu[j] -= y,
                RowSrc::Bound(j, _) => out.mu[j] += y,
                RowSrc::Slack(..) => {}
            }
        }
        out
    }
}
