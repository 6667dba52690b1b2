//! The general sparse NLP interface solved by [`crate::sqp::SqpSolver`].
//!
//! ```text
//! minimize f(x)  subject to  xl <= x <= xu,  cl <= c(x) <= cu
//! ```
//! Equality rows have `cl == cu`; infinite bounds are `f64::INFINITY`/`NEG_INFINITY`.
//! Sparsity is declared once (`jacobian_structure`, `hessian_structure`) and the values are
//! filled in the same order at every evaluation.

/// A general sparse nonlinear program.
///
/// Sign convention for multipliers (as IPOPT): the Lagrangian is
/// `L = sigma f(x) + lambda' c(x)`, so `lambda_i > 0` at an active upper bound and
/// `lambda_i < 0` at an active lower bound.
pub trait Nlp {
    /// Number of variables.
    fn n(&self) -> usize;
    /// Number of general constraints.
    fn m(&self) -> usize;
    /// Variable bounds `(xl, xu)`.
    fn variable_bounds(&self, xl: &mut [f64], xu: &mut [f64]);
    /// Constraint bounds `(cl, cu)`.
    fn constraint_bounds(&self, cl: &mut [f64], cu: &mut [f64]);
    /// Default starting point.
    fn initial_point(&self, x: &mut [f64]);
    /// Objective value.
    fn objective(&self, x: &[f64]) -> f64;
    /// Dense objective gradient.
    fn gradient(&self, x: &[f64], g: &mut [f64]);
    /// Constraint values.
    fn constraints(&self, x: &[f64], c: &mut [f64]);
    /// Jacobian sparsity as `(row, col)` triplets (duplicates allowed, they are summed).
    fn jacobian_structure(&self) -> &[(usize, usize)];
    /// Jacobian values in the order of [`Nlp::jacobian_structure`].
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]);
    /// Lower-triangle (`row >= col`) sparsity of the Lagrangian Hessian.
    fn hessian_structure(&self) -> &[(usize, usize)];
    /// Values of `sigma * hess f + sum_i lambda_i hess c_i` in the order of
    /// [`Nlp::hessian_structure`].
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]);
    /// Whether constraint row `i` is linear (used to skip work; `false` is always safe).
    fn is_linear_row(&self, _i: usize) -> bool {
        false
    }
    /// Whether row `i` is a complementarity product `G_i H_i <= eps` with `G_i, H_i >= 0`
    /// enforced elsewhere. The solver measures its infeasibility as `sqrt(violation)`, a bound
    /// on `min(G_i, H_i)`, so that the feasibility tolerance applies to the pair itself.
    fn is_complementarity_row(&self, _i: usize) -> bool {
        false
    }
    /// Element structure of the Hessian, if the values are a sum of dense element blocks:
    /// block `k` owns the triplets `offset .. offset + len (len + 1) / 2` of
    /// [`Nlp::hessian_structure`], the local lower triangle of `vars` (row-major, `a >= b`),
    /// where an off-diagonal local entry whose two variables coincide holds twice the local
    /// value. Used for per-block eigenvalue convexification; empty means unknown.
    fn hessian_blocks(&self) -> Vec<HessianBlock> {
        Vec::new()
    }
}

/// One dense element of the Hessian (see [`Nlp::hessian_blocks`]).
#[derive(Clone, Debug)]
pub struct HessianBlock {
    /// First triplet.
    pub offset: usize,
    /// Variables of the element, in local order.
    pub vars: Vec<usize>,
}

/// A fixed sparsity pattern in compressed sparse column form with a map from the
/// triplets it was built from to their value slot (duplicates share a slot).
#[derive(Clone, Debug)]
pub struct CscPattern {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Column pointers (`ncols + 1`).
    pub colptr: Vec<usize>,
    /// Row indices, sorted within each column.
    pub rowval: Vec<usize>,
    /// For triplet `k`, the index into `rowval` / the value array.
    pub slot: Vec<usize>,
}

impl CscPattern {
    /// Builds the pattern from `(row, col)` triplets.
    pub fn from_triplets(nrows: usize, ncols: usize, trip: &[(usize, usize)]) -> Self {
        let mut order: Vec<usize> = (0..trip.len()).collect();
        order.sort_unstable_by_key(|&k| (trip[k].1, trip[k].0));
        let mut colptr = vec![0usize; ncols + 1];
        let mut rowval = Vec::with_capacity(trip.len());
        let mut slot = vec![0usize; trip.len()];
        let mut last: Option<(usize, usize)> = None;
        for &k in &order {
            let (r, c) = trip[k];
            assert!(r < nrows && c < ncols, "triplet ({r},{c}) out of range");
            if last != Some((r, c)) {
                rowval.push(r);
                colptr[c + 1] += 1;
                last = Some((r, c));
            }
            slot[k] = rowval.len() - 1;
        }
        for c in 0..ncols {
            colptr[c + 1] += colptr[c];
        }
        Self {
            nrows,
            ncols,
            colptr,
            rowval,
            slot,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.rowval.len()
    }
}

/// Sparse `y += A x` for CSC `A`.
pub fn csc_matvec_add(p: &CscPattern, vals: &[f64], x: &[f64], y: &mut [f64]) {
    for c in 0..p.ncols {
        let xc = x[c];
        if xc == 0.0 {
            continue;
        }
        for k in p.colptr[c]..p.colptr[c + 1] {
            y[p.rowval[k]] += vals[k] * xc;
        }
    }
}

/// Sparse `y += A' x` for CSC `A`.
pub fn csc_tmatvec_add(p: &CscPattern, vals: &[f64], x: &[f64], y: &mut [f64]) {
    for c in 0..p.ncols {
        let mut s = 0.0;
        for k in p.colptr[c]..p.colptr[c + 1] {
            s += vals[k] * x[p.rowval[k]];
        }
        y[c] += s;
    }
}

/// `y += K x` for a symmetric CSC matrix stored by one triangle.
pub fn sym_csc_matvec_add(p: &CscPattern, vals: &[f64], x: &[f64], y: &mut [f64]) {
    for c in 0..p.ncols {
        for k in p.colptr[c]..p.colptr[c + 1] {
            let (r, v) = (p.rowval[k], vals[k]);
            y[r] += v * x[c];
            if r != c {
                y[c] += v * x[r];
            }
        }
    }
}

/// `y += H x` for a symmetric matrix stored by one triangle as triplets.
pub fn sym_triplet_matvec_add(trip: &[(usize, usize)], vals: &[f64], x: &[f64], y: &mut [f64]) {
    for (k, &(i, j)) in trip.iter().enumerate() {
        y[i] += vals[k] * x[j];
        if i != j {
            y[j] += vals[k] * x[i];
        }
    }
}
