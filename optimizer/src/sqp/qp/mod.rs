//! The elastic QP subproblem: its formulation ([`ElasticQp`]), the solver seam ([`QpSolver`])
//! and its implementation ([`ElasticQpSolver`]): an interior point (the reduced-KKT method of
//! `ipm`, or Clarabel) behind the active-set shortcut.
//!
//! Variables `z = [d (n), v (m), w (m)]`:
//! ```text
//! minimize   g'd + 0.5 d'Bd + rho * sum(v + w)
//! subject to cl <= c + J d + v - w <= cu,   xl - x <= d <= xu - x,   v, w >= 0
//! ```
//! in Clarabel's form `A z + s = b, s in K` with the equality rows first (zero cone) and all
//! one-sided rows after (nonnegative cone). The sparsity of `P` and `A` is fixed at
//! construction (explicit zeros kept) and values are updated in place each iteration: the SQP
//! writes the data, a [`QpSolver`] reads it.

mod active_set;
mod clarabel;
mod ipm;
mod solver;

pub use self::solver::{ElasticQpSettings, ElasticQpSolver, QpMethod};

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
    /// The interior point failed (numerical trouble, iteration limit; Clarabel also:
    /// infeasible or unbounded).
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
pub(crate) enum RowSrc {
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
pub(crate) enum Side {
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

/// The elastic QP subproblem with a fixed sparsity structure: the data a [`QpSolver`] solves.
pub struct ElasticQp {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) nz: usize,
    pub(crate) rows: Vec<RowSrc>,
    pub(crate) n_eq: usize,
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
    pub(crate) a_pat: CscPattern,
    pub(crate) a_vals: Vec<f64>,
    /// Per A-triplet: (Jacobian triplet index or usize::MAX for constant, coefficient).
    a_src: Vec<(usize, f64)>,
    pub(crate) q: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) jac: Vec<(usize, usize)>,
    pub(crate) jv: Vec<f64>,
    pub(crate) fixed: Vec<bool>,
}

/// What solves an [`ElasticQp`]: the seam between the SQP loop and a QP method. The SQP sets
/// the data ([`ElasticQp::set_jacobian`], [`ElasticQp::set_gradient`], [`ElasticQp::set_rhs`],
/// the `P` values) and calls [`QpSolver::solve`]; a solver may keep state between solves
/// (factorisations, an active set) and must drop it on [`QpSolver::reset`].
pub trait QpSolver {
    /// The method's name, for logs and results.
    fn name(&self) -> &'static str;
    /// Solves the QP with its current data.
    fn solve(&mut self, qp: &ElasticQp) -> QpSolution;
    /// Forgets everything kept from earlier solves (the next solve starts cold).
    fn reset(&mut self);
    /// A guess of the first solve's active set, for a warm-started SQP: per constraint the
    /// side held (`Some(-1)` lower, `Some(1)` upper), per variable the bound held. A solver
    /// without a use for it ignores it.
    fn seed_active_set(&mut self, qp: &ElasticQp, rows: &[Option<i8>], bounds: &[Option<i8>]);
    /// Counters over every solve so far.
    fn stats(&self) -> QpStats;
}

/// Counters of a [`QpSolver`] over its solves.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct QpStats {
    /// QPs solved by the active-set shortcut (no interior-point iterations).
    pub active_set_solves: usize,
    /// Time in the QP solver, interior point and shortcut (s).
    pub time: f64,
    /// Of `time`, the shortcut's attempts, those that verified and those handed over (s).
    pub shortcut_time: f64,
    /// QPs the reduced interior point handed to Clarabel.
    pub fallbacks: usize,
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
    #[allow(clippy::too_many_arguments)] // the QP's structure: dimensions, patterns, bounds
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
            jac: jac.to_vec(),
            jv: vec![0.0; jac.len()],
            fixed: (0..n).map(|j| xl[j] == xu[j]).collect(),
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

    /// Per constraint the `(lower, upper)` targets of `J_i d`, per variable the limits of `d`,
    /// read back from `b`.
    #[allow(clippy::type_complexity)]
    pub(crate) fn targets(&self) -> (Vec<(f64, f64)>, Vec<(f64, f64)>) {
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

    /// The elastic penalty (infinite for a QP without rows).
    pub fn penalty(&self) -> f64 {
        if self.m > 0 {
            self.q[self.n]
        } else {
            f64::INFINITY
        }
    }
}
