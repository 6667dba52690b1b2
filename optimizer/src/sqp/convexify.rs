//! The augmented-Lagrangian convexification of the exact Hessian: `H + rho (J_A'J_A +
//! I_bounds)` over the active rows `A` and the active bounds.
//!
//! On the linearised active set the term is zero, so the QP step there is unchanged, and for
//! large `rho` the sum is positive definite exactly when the reduced Hessian is. The QP gets
//! `rho/2 ||J_A d - r_A||^2` (with `r_A` the linearised target of each active row), which
//! pulls towards feasibility instead of against it; its multipliers carry a shift
//! `rho (J_A d - r_A)` that [`JtjConvexification::unshift`] removes. When no `rho` up to
//! [`super::SqpSettings::convexify_rho_max`] makes the matrix definite, the SQP falls back
//! to per-block clipping and `delta I` (`super::hessian`).

use super::hessian::Convexifier;
use super::merit::dist;
use super::qp::ElasticQp;
use crate::nlp::{csc_matvec_add, csc_tmatvec_add, CscPattern};

/// Rows with more Jacobian entries than this are left out of `J_A'J_A` (its pattern would
/// be dense in them).
const MAX_ROW_ENTRIES: usize = 64;

/// Whether `v` sits on the finite bound `b` (to `1e-7` relative): the active test of the
/// convexification and of a warm start's guessed active set.
pub(super) fn on_bound(v: f64, b: f64) -> bool {
    b.is_finite() && (v - b).abs() <= 1e-7 * (1.0 + b.abs())
}

/// The active rows and bounds one iteration convexifies over, and the `rho` it used.
#[derive(Clone, Debug, Default)]
pub(super) struct ActiveTerm {
    /// `rho` of the term; zero when it is not used this iteration.
    pub rho: f64,
    pub rows: Vec<bool>,
    pub bounds: Vec<bool>,
}

/// The data of one point the term is formed at.
pub(super) struct At<'a> {
    pub x: &'a [f64],
    pub c: &'a [f64],
    pub g: &'a [f64],
    pub lam: &'a [f64],
    pub mu: &'a [f64],
}

/// The bounds of the (scaled) problem.
pub(super) struct Bounds<'a> {
    pub xl: &'a [f64],
    pub xu: &'a [f64],
    pub cl: &'a [f64],
    pub cu: &'a [f64],
}

/// The `J'J` pattern and the `rho` of the last iteration (the next one starts from a tenth).
pub(super) struct JtjConvexification {
    /// `(Jacobian triplet a, Jacobian triplet b, row)` for each entry of `J'J`'s upper part.
    pairs: Vec<(usize, usize, usize)>,
    rho_last: f64,
}

impl JtjConvexification {
    /// The entries of `J'J` (upper triangle) of the rows with at most 64 entries, and their
    /// `(column, column)` pattern for the QP's `P`.
    pub fn new(m: usize, jstruct: &[(usize, usize)]) -> (Self, Vec<(usize, usize)>) {
        let mut pairs = Vec::new();
        let mut pattern = Vec::new();
        let mut jrows: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (k, &(i, _)) in jstruct.iter().enumerate() {
            jrows[i].push(k);
        }
        for (i, row) in jrows.iter().enumerate() {
            if row.len() > MAX_ROW_ENTRIES {
                continue;
            }
            for &ka in row {
                for &kb in row {
                    let (ja, jb) = (jstruct[ka].1, jstruct[kb].1);
                    if ja <= jb {
                        pairs.push((ka, kb, i));
                        pattern.push((ja, jb));
                    }
                }
            }
        }
        (
            Self {
                pairs,
                rho_last: 0.0,
            },
            pattern,
        )
    }

    /// The rows and bounds the term holds at `at`. Equalities and violated rows always; a
    /// row or bound on its side unless its multiplier has the wrong sign for that side
    /// (IPOPT's convention: lower `<= 0 <=` upper): `rho` pins what it holds, and a bound the
    /// multipliers ask to release would creep off it by `~1/rho` per iteration. Rows with a
    /// wrong-signed multiplier stay, except at a point converged but for complementarity
    /// (`pinned`): there a row is pinned by its own `rho` term (the objective's pull off the
    /// row balances `rho` times its offset, a fixed point with `d = 0`), and rows and bounds
    /// wrong by more than `pinned_tol` are left out.
    pub fn active(at: &At, b: &Bounds, pinned: Option<f64>) -> ActiveTerm {
        let big = at
            .lam
            .iter()
            .chain(at.mu)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        let (wrong, row_wrong) = match pinned {
            Some(w) => (w, w),
            None => (1e-5 * (1.0 + big), f64::INFINITY),
        };
        let rows = (0..at.c.len())
            .map(|i| {
                let (c, l) = (at.c[i], at.lam[i]);
                b.cl[i] == b.cu[i]
                    || dist(c, b.cl[i], b.cu[i]) > 0.0
                    || (on_bound(c, b.cl[i]) && l <= row_wrong)
                    || (on_bound(c, b.cu[i]) && l >= -row_wrong)
            })
            .collect();
        let bounds = (0..at.x.len())
            .map(|j| {
                (on_bound(at.x[j], b.xl[j]) && at.mu[j] <= wrong)
                    || (on_bound(at.x[j], b.xu[j]) && at.mu[j] >= -wrong)
            })
            .collect();
        ActiveTerm {
            rho: 0.0,
            rows,
            bounds,
        }
    }

    /// Adds `rho (J_A'J_A + I_bounds)` to the Hessian already in `qp.p_vals` with the
    /// smallest `rho` of a tenfold sequence (from a tenth of the last one, at least `1e-2`,
    /// or from 1) up to `rho_max` that makes it positive definite; sets `term.rho` (zero:
    /// none did, `qp.p_vals` unchanged).
    pub fn apply(
        &mut self,
        term: &mut ActiveTerm,
        qp: &mut ElasticQp,
        cv: &mut Convexifier,
        jv: &[f64],
        rho_max: f64,
    ) {
        let n = term.bounds.len();
        let nv = qp.p_pat.colptr[n];
        let mut rho = if self.rho_last > 0.0 {
            (self.rho_last / 10.0).max(1e-2)
        } else {
            1.0
        };
        let mut work = qp.p_vals.clone();
        term.rho = 0.0;
        while rho <= rho_max {
            work.copy_from_slice(&qp.p_vals);
            for (t, &(ka, kb, i)) in self.pairs.iter().enumerate() {
                if term.rows[i] {
                    work[qp.extra_slot[t]] += rho * jv[ka] * jv[kb];
                }
            }
            for j in 0..n {
                if term.bounds[j] {
                    work[qp.diag_slot[j]] += rho;
                }
            }
            if cv.is_pd(&work[..nv]) {
                term.rho = rho;
                break;
            }
            rho *= 10.0;
        }
        if term.rho > 0.0 {
            qp.p_vals.copy_from_slice(&work);
            self.rho_last = term.rho;
        } else {
            self.rho_last = 0.0;
        }
    }
}

impl ActiveTerm {
    /// The QP gradient with the term, for constraint values `c` (the linearisation's
    /// targets): `g - rho (J_A' r_A + r_bounds)` with `r_A = target - c` on the active rows
    /// (the side nearest at `at`); returns it with `r_A` and `r_bounds`.
    pub fn gradient(
        &self,
        at: &At,
        b: &Bounds,
        c: &[f64],
        jpat: &CscPattern,
        jcsc: &[f64],
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, m) = (at.x.len(), c.len());
        let mut gq = at.g.to_vec();
        let mut r_row = vec![0.0; m];
        let mut r_bnd = vec![0.0; n];
        for i in 0..m {
            if self.rows[i] {
                // An equality's target is its value; else the nearer side.
                let lower =
                    b.cl[i] == b.cu[i] || (at.c[i] - b.cl[i]).abs() <= (at.c[i] - b.cu[i]).abs();
                let target = if lower { b.cl[i] } else { b.cu[i] };
                r_row[i] = target - c[i];
            }
        }
        for j in 0..n {
            if self.bounds[j] {
                let bj = if (at.x[j] - b.xl[j]).abs() <= (at.x[j] - b.xu[j]).abs() {
                    b.xl[j]
                } else {
                    b.xu[j]
                };
                r_bnd[j] = bj - at.x[j];
                gq[j] -= self.rho * r_bnd[j];
            }
        }
        let mut jtr = vec![0.0; n];
        csc_tmatvec_add(jpat, jcsc, &r_row, &mut jtr);
        for j in 0..n {
            gq[j] -= self.rho * jtr[j];
        }
        (gq, r_row, r_bnd)
    }

    /// Removes the shift `rho (J_A d - r_A)` (rows) and `rho (d - r_bounds)` (bounds) that
    /// the term puts into the QP's multipliers for the step `d`.
    #[allow(clippy::too_many_arguments)] // the step, its targets and the multipliers
    pub fn unshift(
        &self,
        d: &[f64],
        r_row: &[f64],
        r_bnd: &[f64],
        jpat: &CscPattern,
        jcsc: &[f64],
        lambda: &mut [f64],
        mu: &mut [f64],
    ) {
        let m = lambda.len();
        let mut jd = vec![0.0; m];
        csc_matvec_add(jpat, jcsc, d, &mut jd);
        for i in 0..m {
            if self.rows[i] {
                lambda[i] += self.rho * (jd[i] - r_row[i]);
            }
        }
        for (j, &held) in self.bounds.iter().enumerate() {
            if held {
                mu[j] += self.rho * (d[j] - r_bnd[j]);
            }
        }
    }
}
