//! Discrete-time LQR by the backward Riccati recursion, finite-horizon and periodic.
//!
//! For `dx_{k+1} = A_k dx_k + B_k du_k` and the cost `sum_k dx_k' Q dx_k + du_k' R du_k`
//! (plus `dx_N' P_N dx_N`):
//!
//! ```text
//! K_k = (R + B_k' P_{k+1} B_k)^-1 B_k' P_{k+1} A_k
//! P_k = Q + A_k' P_{k+1} (A_k - B_k K_k)
//! ```
//!
//! and `du_k = -K_k dx_k` is optimal. A periodic plan (its last knot the image `M x_0` of its
//! first) has the periodic solution: `P_N = M P_0 M'` swept until `P_0` stops changing, so
//! that the gains repeat from period to period (mapped by `M`).

use super::linearize::Linearization;
use nalgebra::DMatrix;

/// Gains and cost-to-go matrices of one recursion.
#[derive(Clone, Debug)]
pub struct Riccati {
    /// `K_k` per interval (`n_inputs x 2 dof`).
    pub gains: Vec<DMatrix<f64>>,
    /// `P_k` per knot (`N + 1` of them, `P_N` the terminal cost).
    pub cost_to_go: Vec<DMatrix<f64>>,
    /// Backward sweeps of a periodic solution (1 for a finite horizon).
    pub sweeps: usize,
}

/// The stage cost of the recursion: `dx' Q dx + du' R du`, plus `w |dlambda|^2` on the
/// deviation of the held constraints' forces (`dlambda = C dx + D du`, [`Linearization`]),
/// which keeps the feedback from asking a contact for forces it may not give (pulling on the
/// ground, leaving the friction cone).
#[derive(Clone, Debug)]
pub struct StageCost<'a> {
    pub q: &'a DMatrix<f64>,
    pub r: &'a DMatrix<f64>,
    /// `w`, per N^2 (0: no force term).
    pub force: f64,
}

/// The finite-horizon recursion from the terminal cost `p_n`. `R` must be positive definite.
pub fn riccati(
    steps: &[Linearization],
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p_n: DMatrix<f64>,
) -> Result<Riccati, String> {
    riccati_with(steps, &StageCost { q, r, force: 0.0 }, p_n)
}

/// [`riccati`] with the force term of [`StageCost`]: with the cross term
/// `N = w C' D` of the stage cost, `K = (R' + B'PB)^-1 (B'PA + N')` and
/// `P = Q' + A'PA - (A'PB + N) K` (`Q' = Q + w C'C`, `R' = R + w D'D`).
pub fn riccati_with(
    steps: &[Linearization],
    cost: &StageCost<'_>,
    p_n: DMatrix<f64>,
) -> Result<Riccati, String> {
    let n = steps.len();
    let mut gains = vec![DMatrix::zeros(0, 0); n];
    let mut cost_to_go = vec![DMatrix::zeros(0, 0); n + 1];
    cost_to_go[n] = p_n;
    for k in (0..n).rev() {
        let st = &steps[k];
        let (a, b) = (&st.a, &st.b);
        let p = &cost_to_go[k + 1];
        let pb = p * b;
        // R + B'PB, B'PA and Q + A'PA, each with its force term (R', N', Q') when forces are held.
        let mut s = cost.r + b.transpose() * &pb;
        let mut bpa = pb.transpose() * a;
        let mut pk = cost.q + a.transpose() * p * a;
        if cost.force > 0.0 && st.c.nrows() > 0 {
            let w = cost.force;
            s += st.d.transpose() * &st.d * w;
            bpa += st.d.transpose() * &st.c * w;
            pk += st.c.transpose() * &st.c * w;
        }
        let chol = s.cholesky().ok_or_else(|| {
            format!("interval {k}: R + B' P B is not positive definite (R must be)")
        })?;
        let kk = chol.solve(&bpa);
        // (A'PB + N) = (B'PA + N')'.
        pk -= bpa.transpose() * &kk;
        // Symmetric in exact arithmetic; keep it so.
        pk = (&pk + pk.transpose()) * 0.5;
        if pk.iter().any(|x| !x.is_finite()) {
            return Err(format!("interval {k}: the cost-to-go is not finite"));
        }
        gains[k] = kk;
        cost_to_go[k] = pk;
    }
    Ok(Riccati {
        gains,
        cost_to_go,
        sweeps: 1,
    })
}

/// The periodic solution for a plan whose knot `N` is the image `M x_0` of its first (`m`
/// the permutation matrix of the state): sweeps of [`riccati`] with `P_N = M P_0 M'` from
/// `P_N = Q`, until `max |P_0 - P_0,prev| <= tol max(1, max |P_0|)`; an error after
/// `max_sweeps`.
pub fn periodic_riccati(
    steps: &[Linearization],
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    m: &DMatrix<f64>,
    tol: f64,
    max_sweeps: usize,
) -> Result<Riccati, String> {
    periodic_riccati_with(steps, &StageCost { q, r, force: 0.0 }, m, tol, max_sweeps)
}

/// [`periodic_riccati`] with the force term of [`StageCost`].
pub fn periodic_riccati_with(
    steps: &[Linearization],
    cost: &StageCost<'_>,
    m: &DMatrix<f64>,
    tol: f64,
    max_sweeps: usize,
) -> Result<Riccati, String> {
    let mut p_n = cost.q.clone();
    let mut prev: Option<DMatrix<f64>> = None;
    for sweep in 1..=max_sweeps {
        let mut sol = riccati_with(steps, cost, p_n)?;
        let p0 = &sol.cost_to_go[0];
        if let Some(old) = &prev {
            let change = (p0 - old).amax();
            if change <= tol * p0.amax().max(1.0) {
                sol.sweeps = sweep;
                return Ok(sol);
            }
        }
        p_n = m * p0 * m.transpose();
        prev = Some(p0.clone());
    }
    Err(format!(
        "the periodic Riccati recursion did not converge in {max_sweeps} sweeps (the periodic \
         linearisation may not be stabilisable)"
    ))
}
