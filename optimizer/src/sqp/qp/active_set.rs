//! Active-set shortcut for the elastic QP: one sparse KKT solve instead of an interior-point
//! solve, accepted only when it provably is the QP's solution.
//!
//! Given a guess of the active set (the rows and bounds an interior-point solution held at
//! equality, and the *elastic* rows whose slack was positive), the equality-constrained QP
//! ```text
//! [ B   J_A' ] [ d      ]   [ -g - rho J_E' e ]
//! [ J_A  0   ] [ lambda ] = [ r_A             ]
//! ```
//! is solved by a sparse `LDL'` factorisation (Clarabel's QDLDL) with iterative refinement;
//! an elastic row `i` violates its side `e_i = -1` (below the lower target) or `+1` (above
//! the upper one) and carries the multiplier `e_i rho` of its slack.
//! Its solution is then checked against every KKT condition of the full elastic QP: primal
//! feasibility of the inactive rows and bounds, the signs of the active multipliers,
//! `|lambda_i| <= rho` (the elastic slacks' dual feasibility), and each elastic row still
//! beyond its side. `B` is positive definite (the convexified Hessian), so the QP's `d` is
//! unique and a point meeting these conditions is its minimiser. Any failed check hands the
//! QP to Clarabel.
//!
//! The KKT matrix keeps every row and bound of the QP in a fixed sparsity pattern (an
//! inactive row's entries are zeros and its diagonal is `-1`, which pins its multiplier at
//! zero), so the symbolic factorisation is done once per QP structure.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

use crate::nlp::{sym_csc_matvec_add, CscPattern};

/// The `-delta` of the active rows that makes the factorised matrix quasi-definite (stable
/// `LDL'` in any order); iterative refinement removes it.
const DELTA: f64 = 1e-9;

/// The state of one QP constraint in a guessed active set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Row {
    /// Inactive: multiplier zero.
    Free,
    /// Held at its lower target (`-1`), its equality (`0`) or its upper target (`+1`).
    Held(i8),
    /// Beyond its lower (`-1`) or upper (`+1`) target, its elastic slack positive: the
    /// multiplier is `side * rho`.
    Elastic(i8),
}

/// A guessed active set: per QP constraint its state, per variable the side held.
#[derive(Clone, Debug)]
pub(crate) struct ActiveSet {
    /// Per constraint.
    pub rows: Vec<Row>,
    /// Per variable: `None` free, `Some(-1)` at its lower bound, `Some(1)` at its upper one,
    /// `Some(0)` fixed (`xl = xu`, a multiplier of either sign).
    pub bounds: Vec<Option<i8>>,
}

/// Inputs of one shortcut attempt, all in the scaled QP's units.
pub(crate) struct ActiveSetData<'a> {
    /// Values of `P` on its pattern (only the `d` block is read).
    pub p_vals: &'a [f64],
    /// Jacobian values, per triplet.
    pub jv: &'a [f64],
    /// Gradient `g`.
    pub g: &'a [f64],
    /// Elastic penalty.
    pub rho: f64,
    /// Per constraint `(lower, upper)` targets of `J_i d` (`cl - c`, `cu - c`).
    pub row_targets: &'a [(f64, f64)],
    /// Per variable `(lower, upper)` limits of `d` (`xl - x`, `xu - x`).
    pub bound_targets: &'a [(f64, f64)],
    /// Tolerance of the multipliers' signs (relative to `1 + max |multiplier|`).
    pub dual_tol: f64,
    /// Tolerance of the inactive rows' and bounds' feasibility (relative to `1 + |target|`).
    pub primal_tol: f64,
}

/// Solution of a verified shortcut: the step and the multipliers, IPOPT's convention
/// (`B d + g + J' lambda + mu = 0`).
pub(crate) struct ActiveSetSolution {
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    /// Sum of the elastic slacks (the elastic rows' violations of their targets).
    pub elastic: f64,
}

/// The KKT system of the shortcut with its fixed pattern and its factorisation.
pub(crate) struct ActiveSetKkt {
    n: usize,
    m: usize,
    pat: CscPattern,
    vals: Vec<f64>,
    /// `(slot in P, slot in K)` for the `d` block of `P`.
    p_map: Vec<(usize, usize)>,
    /// Per Jacobian triplet: `(row, column, slot in K)`.
    j_map: Vec<(usize, usize, usize)>,
    /// Per variable with a finite bound: `(variable, column in K, slot of its unit entry)`.
    bound_cols: Vec<(usize, usize, usize)>,
    /// Slot in `K` of each diagonal entry.
    diag: Vec<usize>,
    all: Vec<usize>,
    factor: Option<QDLDLFactorisation<f64>>,
    /// Values the current factorisation was computed from.
    factored: Vec<f64>,
}

impl ActiveSetKkt {
    /// Sets up the pattern from the `P` pattern (upper triangle, `d` block first), the
    /// Jacobian structure and which variables have finite bounds.
    pub fn new(
        n: usize,
        m: usize,
        p_pat: &CscPattern,
        jac: &[(usize, usize)],
        bounded: &[bool],
    ) -> Self {
        let bounded: Vec<usize> = (0..n).filter(|&j| bounded[j]).collect();
        let nb = bounded.len();
        let dim = n + m + nb;
        let mut trip: Vec<(usize, usize)> = Vec::new();
        let mut p_src = Vec::new();
        for c in 0..n {
            for k in p_pat.colptr[c]..p_pat.colptr[c + 1] {
                if p_pat.rowval[k] < n {
                    trip.push((p_pat.rowval[k], c));
                    p_src.push(k);
                }
            }
        }
        let np = trip.len();
        for &(i, j) in jac {
            trip.push((j, n + i));
        }
        let nd = trip.len();
        for c in 0..dim {
            trip.push((c, c));
        }
        let nu = trip.len();
        for (b, &j) in bounded.iter().enumerate() {
            trip.push((j, n + m + b));
        }
        let pat = CscPattern::from_triplets(dim, dim, &trip);
        let p_map = p_src
            .iter()
            .zip(&pat.slot[..np])
            .map(|(&a, &b)| (a, b))
            .collect();
        let j_map = jac
            .iter()
            .zip(&pat.slot[np..nd])
            .map(|(&(i, j), &s)| (i, j, s))
            .collect();
        let diag = pat.slot[nd..nu].to_vec();
        let bound_cols = bounded
            .iter()
            .enumerate()
            .map(|(b, &j)| (j, n + m + b, pat.slot[nu + b]))
            .collect();
        let nnz = pat.nnz();
        Self {
            n,
            m,
            vals: vec![0.0; nnz],
            pat,
            p_map,
            j_map,
            bound_cols,
            diag,
            all: (0..nnz).collect(),
            factor: None,
            factored: Vec::new(),
        }
    }

    fn dim(&self) -> usize {
        self.pat.ncols
    }

    fn factorise(&mut self) -> bool {
        if self.factor.is_some() && self.factored == self.vals {
            return true;
        }
        let ok = match self.factor.as_mut() {
            Some(f) => {
                f.update_values(&self.all, &self.vals);
                f.refactor().is_ok()
            }
            None => {
                let mut signs = vec![-1i8; self.dim()];
                signs[..self.n].iter_mut().for_each(|s| *s = 1);
                let Ok(settings) = QDLDLSettingsBuilder::default().Dsigns(signs).build() else {
                    return false;
                };
                let k = CscMatrix::new(
                    self.dim(),
                    self.dim(),
                    self.pat.colptr.clone(),
                    self.pat.rowval.clone(),
                    self.vals.clone(),
                );
                match QDLDLFactorisation::new(&k, Some(settings)) {
                    Ok(f) => {
                        self.factor = Some(f);
                        true
                    }
                    Err(_) => false,
                }
            }
        };
        if ok {
            self.factored.clone_from(&self.vals);
        } else {
            self.factor = None;
        }
        ok
    }

    /// Solves the equality-constrained QP on `act`; returns the refined KKT solution
    /// `[d, lambda, mu]`, or `None` when the system is singular or not finite.
    fn solve_eqp(&mut self, act: &ActiveSet, data: &ActiveSetData) -> Option<Vec<f64>> {
        let n = self.n;
        let dim = self.dim();
        self.vals.iter_mut().for_each(|v| *v = 0.0);
        for &(ps, ks) in &self.p_map {
            self.vals[ks] += data.p_vals[ps];
        }
        for (t, &(i, _, s)) in self.j_map.iter().enumerate() {
            if matches!(act.rows[i], Row::Held(_)) {
                self.vals[s] += data.jv[t];
            }
        }
        let mut rhs = vec![0.0; dim];
        for (r, g) in rhs.iter_mut().zip(data.g) {
            *r = -g;
        }
        for (i, a) in act.rows.iter().enumerate() {
            self.vals[self.diag[n + i]] = match *a {
                Row::Held(side) => {
                    let (lo, hi) = data.row_targets[i];
                    rhs[n + i] = if side < 0 { lo } else { hi };
                    -DELTA
                }
                Row::Free | Row::Elastic(_) => -1.0,
            };
        }
        for &(j, c, unit) in &self.bound_cols {
            self.vals[self.diag[c]] = match act.bounds[j] {
                Some(side) => {
                    let (lo, hi) = data.bound_targets[j];
                    rhs[c] = if side < 0 { lo } else { hi };
                    self.vals[unit] = 1.0;
                    -DELTA
                }
                None => -1.0,
            };
        }
        let scale = 1.0 + rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        // The elastic rows' `rho J_i' e_i` (rho up to the steering QP's 1e8) joins the
        // right-hand side after the refinement's scale, which it would loosen for every row.
        for (t, &(i, j, _)) in self.j_map.iter().enumerate() {
            if let Row::Elastic(e) = act.rows[i] {
                rhs[j] -= f64::from(e) * data.rho * data.jv[t];
            }
        }
        if rhs.iter().any(|v| !v.is_finite()) || !self.factorise() {
            return None;
        }
        // Iterative refinement against the unregularised matrix (no -delta on active rows).
        let regularised: Vec<usize> = (0..self.m)
            .filter(|&i| matches!(act.rows[i], Row::Held(_)))
            .map(|i| n + i)
            .chain(
                self.bound_cols
                    .iter()
                    .filter(|b| act.bounds[b.0].is_some())
                    .map(|b| b.1),
            )
            .collect();
        let mut x = rhs.clone();
        self.factor.as_mut()?.solve(&mut x);
        // |K| |x| at the first solve (refinement moves x by rounding-level amounts).
        let abs_vals: Vec<f64> = self.vals.iter().map(|v| v.abs()).collect();
        let xabs: Vec<f64> = x.iter().map(|v| v.abs()).collect();
        let mut kabs = vec![0.0; dim];
        sym_csc_matvec_add(&self.pat, &abs_vals, &xabs, &mut kabs);
        let mut kx = vec![0.0; dim];
        // Refine to the rounding level (the linearised violation of the step must be tiny, or
        // the SQP's steering sees an inconsistent linearisation), stopping on stagnation;
        // keep the best iterate with its own error. A row's residual counts against
        // `1e-13 scale + 1e-14 (|K| |x|)_i`: the first term for rows of moderate entries, the
        // second where large Hessian entries put the rounding floor of `K x` above it.
        let mut best: Option<(Vec<f64>, f64)> = None;
        for _ in 0..10 {
            kx.iter_mut().for_each(|v| *v = 0.0);
            sym_csc_matvec_add(&self.pat, &self.vals, &x, &mut kx);
            for &c in &regularised {
                kx[c] += DELTA * x[c];
            }
            let mut res: Vec<f64> = rhs.iter().zip(&kx).map(|(b, k)| b - k).collect();
            let err = (0..dim).fold(0.0f64, |a, i| {
                a.max(res[i].abs() / (1e-13 * scale + 1e-14 * kabs[i]))
            });
            if !err.is_finite() {
                return None;
            }
            let prev = best.as_ref().map_or(f64::INFINITY, |b| b.1);
            if err < prev {
                best = Some((x.clone(), err));
            }
            if err <= 1e-2 || err > 0.5 * prev {
                break;
            }
            self.factor.as_mut()?.solve(&mut res);
            x.iter_mut().zip(&res).for_each(|(a, b)| *a += b);
        }
        best.and_then(|(x, err)| (err <= 1.0).then_some(x))
    }

    /// Solves the QP from the guessed active set `act`, updating it like a primal-dual
    /// active-set method for at most `rounds` further KKT solves: each round releases every
    /// wrong-signed multiplier (needed where active rows are dependent, so that the
    /// multipliers are not unique) and adds every violated row and bound. Returns the
    /// solution once it satisfies every KKT condition of the full elastic QP.
    pub fn solve(
        &mut self,
        act: &mut ActiveSet,
        data: &ActiveSetData,
        rounds: usize,
    ) -> Option<ActiveSetSolution> {
        for _ in 0..=rounds {
            let x = self.solve_eqp(act, data)?;
            match self.check(act, data, x) {
                Check::Optimal(s) => return Some(s),
                Check::Reject => return None,
                Check::Elastic(rows) => {
                    for (i, e) in rows {
                        act.rows[i] = Row::Elastic(e);
                    }
                }
                Check::Change { release, add } => {
                    for r in release {
                        r.apply(act, None);
                    }
                    for (r, side) in add {
                        r.apply(act, Some(side));
                    }
                }
            }
        }
        None
    }

    fn check(&self, act: &ActiveSet, data: &ActiveSetData, x: Vec<f64>) -> Check {
        let (n, m) = (self.n, self.m);
        let tol = data.dual_tol;
        let d = x[..n].to_vec();
        let lambda: Vec<f64> = (0..m)
            .map(|i| match act.rows[i] {
                Row::Held(_) => x[n + i],
                Row::Elastic(e) => f64::from(e) * data.rho,
                Row::Free => 0.0,
            })
            .collect();
        let mut mu = vec![0.0; n];
        for &(j, c, _) in &self.bound_cols {
            if act.bounds[j].is_some() {
                mu[j] = x[c];
            }
        }
        // Over the held multipliers: the elastic rows' `+-rho` would loosen the sign test.
        let held = (0..m)
            .filter(|&i| matches!(act.rows[i], Row::Held(_)))
            .map(|i| lambda[i]);
        let lam_scale = 1.0
            + held
                .chain(mu.iter().copied())
                .fold(0.0f64, |a, v| a.max(v.abs()));
        // Active rows and bounds whose multiplier has the wrong sign.
        let mut release = Vec::new();
        let mut consider = |mbr: Member, side: i8, y: f64| {
            if side != 0 && (side as f64) * y < -tol * lam_scale {
                release.push(mbr);
            }
        };
        for (i, a) in act.rows.iter().enumerate() {
            if let Row::Held(side) = *a {
                consider(Member::Row(i), side, lambda[i]);
            }
        }
        for (j, a) in act.bounds.iter().enumerate() {
            if let Some(side) = *a {
                consider(Member::Bound(j), side, mu[j]);
            }
        }
        let mut jd = vec![0.0; m];
        for (t, &(i, j, _)) in self.j_map.iter().enumerate() {
            jd[i] += data.jv[t] * d[j];
        }
        let tol = data.primal_tol;
        let violated = |v: f64, (lo, hi): (f64, f64)| -> Option<i8> {
            if v < lo - tol * (1.0 + lo.abs()) {
                Some(-1)
            } else if v > hi + tol * (1.0 + hi.abs()) {
                Some(1)
            } else {
                None
            }
        };
        let mut add = Vec::new();
        let mut elastic = 0.0;
        for (i, a) in act.rows.iter().enumerate() {
            let (lo, hi) = data.row_targets[i];
            match *a {
                Row::Free => {
                    if let Some(side) = violated(jd[i], (lo, hi)) {
                        add.push((Member::Row(i), side));
                    }
                }
                // An elastic row back within its side is held at that side instead (or at the
                // other side, if it jumped past it).
                Row::Elastic(e) => {
                    let (target, beyond) = if e < 0 {
                        (lo, lo - jd[i])
                    } else {
                        (hi, jd[i] - hi)
                    };
                    if !target.is_finite() {
                        return Check::Reject;
                    }
                    if beyond < -tol * (1.0 + target.abs()) {
                        let side = violated(jd[i], (lo, hi)).unwrap_or(e);
                        add.push((Member::Row(i), if lo == hi { 0 } else { side }));
                    }
                    elastic += beyond.max(0.0);
                }
                Row::Held(_) => {}
            }
        }
        for (j, a) in act.bounds.iter().enumerate() {
            if a.is_none() {
                if let Some(side) = violated(d[j], data.bound_targets[j]) {
                    add.push((Member::Bound(j), side));
                }
            }
        }
        if release.is_empty() && add.is_empty() {
            // A held row's slack stays at zero only while |lambda_i| <= rho; beyond, the row
            // turns elastic (checked last: a release can redistribute the multipliers of
            // dependent rows).
            let to_elastic: Vec<(usize, i8)> = (0..m)
                .filter(|&i| {
                    matches!(act.rows[i], Row::Held(_))
                        && lambda[i].abs() > data.rho * (1.0 + data.dual_tol)
                })
                .map(|i| (i, if lambda[i] > 0.0 { 1 } else { -1 }))
                .collect();
            if !to_elastic.is_empty() {
                if !data.rho.is_finite() {
                    return Check::Reject;
                }
                return Check::Elastic(to_elastic);
            }
            Check::Optimal(ActiveSetSolution {
                d,
                lambda,
                mu,
                elastic,
            })
        } else {
            Check::Change { release, add }
        }
    }
}

/// A row or a variable bound of the QP.
#[derive(Clone, Copy, Debug)]
enum Member {
    Row(usize),
    Bound(usize),
}

impl Member {
    fn apply(self, act: &mut ActiveSet, side: Option<i8>) {
        match self {
            Member::Row(i) => act.rows[i] = side.map_or(Row::Free, Row::Held),
            Member::Bound(j) => act.bounds[j] = side,
        }
    }
}

enum Check {
    /// Every KKT condition of the full QP holds.
    Optimal(ActiveSetSolution),
    /// The working set must change.
    Change {
        release: Vec<Member>,
        add: Vec<(Member, i8)>,
    },
    /// Held rows whose multiplier exceeds the penalty turn elastic on the given side.
    Elastic(Vec<(usize, i8)>),
    /// Leave the QP to the interior-point method: a multiplier beyond an infinite penalty
    /// (no rows), or an elastic row on a side without a target.
    Reject,
}
