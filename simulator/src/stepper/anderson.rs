//! Anderson acceleration of the end-of-step fixed point `v_e = Phi(v_e)` of
//! [`super::Evaluation::End`] (backward Euler, paper eq. 7, with every term at k+1).
//!
//! Plain iteration `v_e <- Phi(v_e)` contracts only while `h |dPhi/dv|` stays below one;
//! fast links (the finger's distal joint at 6 rad/s, h = 0.02 s) leave it oscillating or
//! diverging, and the step then is not the plan's discretisation. Anderson's method (type II,
//! Walker & Ni 2011) mixes the last `depth` iterates so that the residual `Phi(v) - v` is
//! least in the span of its recent differences; with `depth = 0` it is plain iteration.

use nalgebra::{DMatrix, DVector};

/// The iterate and residual history of one fixed-point solve.
pub struct Anderson {
    depth: usize,
    /// Previous iterate and residual, to form differences.
    last: Option<(Vec<f64>, Vec<f64>)>,
    /// Differences of iterates and of residuals, newest last.
    dx: Vec<Vec<f64>>,
    df: Vec<Vec<f64>>,
}

impl Anderson {
    pub fn new(depth: usize) -> Self {
        Self {
            depth,
            last: None,
            dx: Vec::new(),
            df: Vec::new(),
        }
    }

    /// The next iterate from the current one `x` and its image `phi = Phi(x)`.
    pub fn next(&mut self, x: &[f64], phi: &[f64]) -> Vec<f64> {
        let f: Vec<f64> = phi.iter().zip(x).map(|(p, x)| p - x).collect();
        if let Some((x0, f0)) = self.last.take() {
            self.dx
                .push(x.iter().zip(&x0).map(|(a, b)| a - b).collect());
            self.df
                .push(f.iter().zip(&f0).map(|(a, b)| a - b).collect());
            if self.dx.len() > self.depth {
                self.dx.remove(0);
                self.df.remove(0);
            }
        }
        self.last = Some((x.to_vec(), f.clone()));
        let plain = phi.to_vec();
        let k = self.df.len();
        if k == 0 {
            return plain;
        }
        // gamma = argmin |f - DF gamma|, by the SVD (the columns may be nearly dependent).
        let n = x.len();
        let dfm = DMatrix::from_fn(n, k, |i, j| self.df[j][i]);
        let svd = dfm.svd(true, true);
        // Singular values below 1e-10 of the largest count as zero: nearly collinear
        // differences would otherwise blow gamma up.
        let cutoff = 1e-10 * svd.singular_values.max();
        let Ok(gamma) = svd.solve(&DVector::from_column_slice(&f), cutoff) else {
            return plain;
        };
        let mut out = plain;
        for (j, (dx, df)) in self.dx.iter().zip(&self.df).enumerate() {
            for (o, (a, b)) in out.iter_mut().zip(dx.iter().zip(df)) {
                *o -= gamma[j] * (a + b);
            }
        }
        if out.iter().all(|v| v.is_finite()) {
            out
        } else {
            phi.to_vec()
        }
    }
}
