//! Basis factorisation for the pivoting solver: a dense LU factorisation with partial pivoting
//! of the basis at the last refactorisation, followed by a product-form file of eta updates,
//! one per pivot since then.
//!
//! If `B0 = P' L U` and pivots replaced column `r_k` by a column whose representation in the
//! basis before the pivot was `alpha_k`, then `B_k = B0 E_1 ... E_k` with `E_k` the identity
//! with column `r_k` replaced by `alpha_k`. FTRAN (`B^-1 v`) solves with the LU factors and
//! then applies `E_1^-1, ..., E_k^-1`; BTRAN (`B^-T v`) applies `E_k^-T, ..., E_1^-T` and then
//! solves with the transposed factors. All storage is allocated by [`DenseLu::resize`] /
//! [`EtaBasis::resize`]; nothing allocates afterwards.

/// Dense LU factorisation with partial (row) pivoting of a column-major n x n matrix, in place.
#[derive(Debug, Default, Clone)]
pub(crate) struct DenseLu {
    n: usize,
    /// Column-major: the matrix before `factor`, then L (unit lower, below the diagonal) and U.
    a: Vec<f64>,
    /// Row swaps: at step k, rows k and `swaps[k]` were exchanged (LAPACK `ipiv` style).
    swaps: Vec<usize>,
}

impl DenseLu {
    /// Makes room for an n x n matrix (allocates only when n grows beyond the capacity).
    pub(crate) fn resize(&mut self, n: usize) {
        self.n = n;
        self.a.resize(n * n, 0.0);
        self.swaps.resize(n, 0);
    }

    /// The matrix storage (column-major, n x n) to be filled before [`DenseLu::factor`].
    pub(crate) fn matrix_mut(&mut self) -> &mut [f64] {
        &mut self.a[..self.n * self.n]
    }

    /// Factorises the matrix in place. Returns false when a pivot is below
    /// `rel_tol * max|a_ij|` (numerically singular); the factors are then unusable.
    pub(crate) fn factor(&mut self, rel_tol: f64) -> bool {
        let n = self.n;
        let a = &mut self.a[..n * n];
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if n > 0 && scale == 0.0 {
            return false;
        }
        let tiny = rel_tol * scale;
        for k in 0..n {
            // Pivot search in column k.
            let col = k * n;
            let mut p = k;
            let mut best = a[col + k].abs();
            for i in k + 1..n {
                let v = a[col + i].abs();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            self.swaps[k] = p;
            if best.is_nan() || best <= tiny {
                return false;
            }
            if p != k {
                for j in 0..n {
                    a.swap(j * n + k, j * n + p);
                }
            }
            let inv = 1.0 / a[col + k];
            for i in k + 1..n {
                a[col + i] *= inv;
            }
            for j in k + 1..n {
                let cj = j * n;
                let akj = a[cj + k];
                if akj != 0.0 {
                    for i in k + 1..n {
                        a[cj + i] -= a[col + i] * akj;
                    }
                }
            }
        }
        true
    }

    /// Overwrites `b` with `A^-1 b`.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.a;
        for k in 0..n {
            b.swap(k, self.swaps[k]);
        }
        // L y = b (unit lower), column oriented.
        for k in 0..n {
            let bk = b[k];
            if bk != 0.0 {
                let col = k * n;
                for i in k + 1..n {
                    b[i] -= a[col + i] * bk;
                }
            }
        }
        // U x = y, column oriented.
        for k in (0..n).rev() {
            let col = k * n;
            b[k] /= a[col + k];
            let bk = b[k];
            if bk != 0.0 {
                for i in 0..k {
                    b[i] -= a[col + i] * bk;
                }
            }
        }
    }

    /// Overwrites `b` with `A^-T b`.
    pub(crate) fn solve_transpose(&self, b: &mut [f64]) {
        let n = self.n;
        let a = &self.a;
        // U' y = b: forward, row i of U' is column i of U.
        for i in 0..n {
            let col = i * n;
            let mut s = b[i];
            for k in 0..i {
                s -= a[col + k] * b[k];
            }
            b[i] = s / a[col + i];
        }
        // L' x = y: backward.
        for i in (0..n).rev() {
            let col = i * n;
            let mut s = b[i];
            for k in i + 1..n {
                s -= a[col + k] * b[k];
            }
            b[i] = s;
        }
        for k in (0..n).rev() {
            b.swap(k, self.swaps[k]);
        }
    }
}

/// LU factors of the last refactored basis plus the eta file of later pivots.
#[derive(Debug, Default, Clone)]
pub(crate) struct EtaBasis {
    n: usize,
    pub(crate) lu: DenseLu,
    /// `capacity` eta columns of length n, back to back.
    etas: Vec<f64>,
    /// Pivot position of each eta.
    rows: Vec<usize>,
    count: usize,
    capacity: usize,
}

impl EtaBasis {
    /// Makes room for an n x n basis and up to `capacity` eta updates between refactorisations.
    pub(crate) fn resize(&mut self, n: usize, capacity: usize) {
        self.n = n;
        self.capacity = capacity.max(1);
        self.lu.resize(n);
        self.etas.resize(self.capacity * n, 0.0);
        self.rows.resize(self.capacity, 0);
        self.count = 0;
    }

    /// Factorises the matrix filled into `lu.matrix_mut()` and clears the eta file.
    pub(crate) fn refactor(&mut self, rel_tol: f64) -> bool {
        self.count = 0;
        self.lu.factor(rel_tol)
    }

    /// True when the eta file is full and the next update needs a refactorisation instead.
    pub(crate) fn is_full(&self) -> bool {
        self.count >= self.capacity
    }

    /// Number of eta updates since the last refactorisation.
    pub(crate) fn updates(&self) -> usize {
        self.count
    }

    /// Records the pivot that replaces basis column `r`; `alpha = B^-1 a` for the entering
    /// column `a` (computed with [`EtaBasis::ftran`] before the pivot). The caller checks
    /// [`EtaBasis::is_full`] first.
    pub(crate) fn update(&mut self, r: usize, alpha: &[f64]) {
        debug_assert!(!self.is_full());
        let n = self.n;
        let k = self.count;
        self.etas[k * n..(k + 1) * n].copy_from_slice(&alpha[..n]);
        self.rows[k] = r;
        self.count += 1;
    }

    /// Overwrites `v` with `B^-1 v`.
    pub(crate) fn ftran(&self, v: &mut [f64]) {
        let n = self.n;
        self.lu.solve(v);
        for k in 0..self.count {
            let eta = &self.etas[k * n..(k + 1) * n];
            let r = self.rows[k];
            let vr = v[r] / eta[r];
            if vr != 0.0 {
                for i in 0..n {
                    v[i] -= eta[i] * vr;
                }
            }
            v[r] = vr;
        }
    }

    /// Overwrites `v` with `B^-T v` (so row i of `B^-1` is `btran(e_i)`).
    pub(crate) fn btran(&self, v: &mut [f64]) {
        let n = self.n;
        for k in (0..self.count).rev() {
            let eta = &self.etas[k * n..(k + 1) * n];
            let r = self.rows[k];
            let mut s = v[r];
            for i in 0..n {
                if i != r {
                    s -= eta[i] * v[i];
                }
            }
            v[r] = s / eta[r];
        }
        self.lu.solve_transpose(v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n * n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
            })
            .collect()
    }

    fn matvec(n: usize, a: &[f64], x: &[f64]) -> Vec<f64> {
        (0..n)
            .map(|i| (0..n).map(|j| a[j * n + i] * x[j]).sum())
            .collect()
    }

    fn matvec_t(n: usize, a: &[f64], x: &[f64]) -> Vec<f64> {
        (0..n)
            .map(|j| (0..n).map(|i| a[j * n + i] * x[i]).sum())
            .collect()
    }

    #[test]
    fn lu_solves_and_transposed_solves() {
        let n = 7;
        let a = mat(n, 3);
        let mut lu = DenseLu::default();
        lu.resize(n);
        lu.matrix_mut().copy_from_slice(&a);
        assert!(lu.factor(1e-14));
        let b: Vec<f64> = (0..n).map(|i| i as f64 - 2.0).collect();
        let mut x = b.clone();
        lu.solve(&mut x);
        let r = matvec(n, &a, &x);
        assert!(r.iter().zip(&b).all(|(u, v)| (u - v).abs() < 1e-12));
        let mut y = b.clone();
        lu.solve_transpose(&mut y);
        let r = matvec_t(n, &a, &y);
        assert!(r.iter().zip(&b).all(|(u, v)| (u - v).abs() < 1e-12));
    }

    #[test]
    fn singular_matrix_is_detected() {
        let mut lu = DenseLu::default();
        lu.resize(2);
        lu.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert!(!lu.factor(1e-13));
    }

    #[test]
    fn eta_updates_match_refactorisation() {
        let n = 6;
        let mut b = mat(n, 9);
        let mut eb = EtaBasis::default();
        eb.resize(n, 8);
        eb.lu.matrix_mut().copy_from_slice(&b);
        assert!(eb.refactor(1e-14));
        for step in 0..5 {
            let a = mat(n, 100 + step as u64)[..n].to_vec();
            let mut alpha = a.clone();
            eb.ftran(&mut alpha);
            let r = (step * 5) % n;
            eb.update(r, &alpha);
            b[r * n..(r + 1) * n].copy_from_slice(&a);
            let rhs: Vec<f64> = (0..n).map(|i| (i * i) as f64 - 3.0).collect();
            let mut x = rhs.clone();
            eb.ftran(&mut x);
            let res = matvec(n, &b, &x);
            assert!(
                res.iter().zip(&rhs).all(|(u, v)| (u - v).abs() < 1e-9),
                "ftran step {step}"
            );
            let mut y = rhs.clone();
            eb.btran(&mut y);
            let res = matvec_t(n, &b, &y);
            assert!(
                res.iter().zip(&rhs).all(|(u, v)| (u - v).abs() < 1e-9),
                "btran step {step}"
            );
        }
    }
}
