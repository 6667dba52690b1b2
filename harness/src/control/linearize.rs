//! The plan's discrete dynamics linearised about each knot, with the contacts and joint limits
//! the plan holds active kept as constraints of the step (mode-constrained linearisation,
//! Posa, Tobenkin & Tedrake 2016).
//!
//! One interval of the plan is the backward-Euler step of eq. 7: given `x_k = (q_k, v_k)` and
//! `u_k`, the end state `(q1, v1)` and the active forces solve
//!
//! ```text
//! r(q1, v1, v_k, u_k, lambda) = 0         (the knot residual, robots::residual)
//! q1 - q_k - h v1 = 0
//! phi_c(q1) = 0                           (each contact with a normal force)
//! Jt_c(q1) v1 = 0                         (each of those that sticks)
//! lambda_t,c = -mu s lambda_n,c           (each that slides with s = sign(psi))
//! phi_l(q1) = 0                           (each joint limit pushing)
//! ```
//!
//! with every other force held at zero. The implicit function theorem on that system gives
//! `dx_{k+1} = A_k dx_k + B_k du_k`: a deviation that keeps the plan's modes, so a gain
//! computed from it does not ask a foot to go through the ground or to leave it. Redundant
//! contact constraints (a flat foot on toe and heel sticking: four rows on three degrees of
//! freedom) leave the forces undetermined but not the state: the step is solved in the
//! least-squares sense of a truncated SVD, whose state part is unique.

use nalgebra::DMatrix;
use optimizer::ad::{AnyResidual, Erased};
use optimizer::transcription::residuals::GammaPsi;
use optimizer::transcription::Plan;
use robots::residual::{KnotInputs, KnotJacobian, KnotJacobianBlocks};
use robots::{ContactMode, LimitMode, Model};
use std::sync::Arc;

/// Widest model the linearisation handles (the dual-number width of its Jacobian).
pub const MAX_DOF: usize = 32;

/// Relative size below which a singular value of the step's matrix counts as zero.
const RANK_TOL: f64 = 1e-10;

/// The linearised step of one knot interval.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// `d x_{k+1} / d x_k`, `2 dof` square, `x = (q, v)`.
    pub a: DMatrix<f64>,
    /// `d x_{k+1} / d u_k`, `2 dof x n_inputs`.
    pub b: DMatrix<f64>,
    /// The held constraints' forces (normal, then tangential of a sticking contact, per held
    /// contact; then per held limit): `d lambda / d x_k` (`held x 2 dof`) and `d lambda / d u_k`
    /// (`held x n_inputs`). Forces a redundant set leaves undetermined are its least-norm ones.
    pub c: DMatrix<f64>,
    pub d: DMatrix<f64>,
    /// Constraint rows held (normal, sticking and limit rows).
    pub held: usize,
    /// Rank deficiency of the step's matrix: redundant held constraints.
    pub rank_deficiency: usize,
}

/// Linearise the plan's step about the plan over its first `intervals` intervals:
/// `substeps` steps of `h / substeps` per knot interval, each about the plan's own motion
/// within the interval ([`within`]), with the modes `contact_modes[k]` and `limit_modes[k]` of
/// interval `k` held and its forces. With one step per interval this is the planner's own step
/// about each knot.
pub fn linearize(
    model: &Model,
    p: &Plan,
    contact_modes: &[Vec<ContactMode>],
    limit_modes: &[Vec<LimitMode>],
    substeps: usize,
    intervals: usize,
) -> Result<Vec<Linearization>, String> {
    let s = substeps.max(1);
    let mut scratch = Scratch::new(model)?;
    let mut out = Vec::with_capacity(intervals * s);
    for k in 0..intervals.min(p.u.len()) {
        let h = p.dt.get(k).copied().unwrap_or(p.h) / s as f64;
        let lambda_n: Vec<f64> = p.lambda[k].iter().map(|l| l[0]).collect();
        let lambda_t: Vec<f64> = p.lambda[k].iter().map(|l| l[1]).collect();
        let clutch = p
            .clutch
            .get(k + 1)
            .cloned()
            .unwrap_or_else(|| vec![0.0; model.clutches.len()]);
        for j in 0..s {
            let q1 = within(p, k, (j + 1) as f64 / s as f64);
            let point = KnotInputs {
                q1: &q1,
                v1: &p.v[k + 1],
                v0: if j == 0 { &p.v[k] } else { &p.v[k + 1] },
                u: &p.u[k],
                lambda_n: &lambda_n,
                lambda_t: &lambda_t,
                lambda_l: &p.lambda_l[k],
                clutch: &clutch,
                h,
            };
            let step = scratch
                .step(model, &point, &contact_modes[k], &limit_modes[k])
                .map_err(|e| format!("interval {k}, step {j}: {e}"))?;
            out.push(step);
        }
    }
    Ok(out)
}

/// The plan's configuration a fraction `w` into interval `k`: backward Euler moves `q`
/// linearly from `q_k` to `q_k+1` (at the velocity `v_k+1`).
pub fn within(p: &Plan, k: usize, w: f64) -> Vec<f64> {
    p.q[k]
        .iter()
        .zip(&p.q[k + 1])
        .map(|(a, b)| a + w * (b - a))
        .collect()
}

/// What every step's linearisation reuses: the knot residual's Jacobian (whose force columns
/// `-h Jn'`, `-h Jt'` also give the held contacts' normal rows), and the transcription's sliding-velocity residual `gamma + psi(q, v)` (eq. 11), whose exact
/// Jacobian gives a sticking contact's row `d(Jt(q) v)/dq dq + Jt dv`.
struct Scratch {
    jac: KnotJacobian<MAX_DOF>,
    blocks: KnotJacobianBlocks,
    psi: Erased<GammaPsi>,
    /// `[q, v, gamma]` and the psi residual's values and row-major Jacobian.
    psi_x: Vec<f64>,
    psi_out: Vec<f64>,
    psi_jac: Vec<f64>,
}

impl Scratch {
    fn new(model: &Model) -> Result<Scratch, String> {
        let (n, nc) = (model.dof(), model.n_contacts());
        let jac = KnotJacobian::<MAX_DOF>::new(model).ok_or_else(|| {
            format!(
                "model {} has {n} degrees of freedom; the linearisation handles at most {MAX_DOF}",
                model.name
            )
        })?;
        Ok(Scratch {
            jac,
            blocks: KnotJacobianBlocks::new(model),
            psi: Erased(GammaPsi {
                model: Arc::new(model.clone()),
                sign: 1.0,
            }),
            psi_x: vec![0.0; 2 * n + nc],
            psi_out: vec![0.0; nc],
            psi_jac: vec![0.0; nc * (2 * n + nc)],
        })
    }

    /// The step about `point` (its end state, start velocity, inputs, forces and length) with
    /// the given modes held.
    fn step(
        &mut self,
        model: &Model,
        point: &KnotInputs<f64>,
        contact_modes: &[ContactMode],
        limit_modes: &[LimitMode],
    ) -> Result<Linearization, String> {
        let (n, nu) = (model.dof(), model.n_inputs());
        let (q1, v1, h) = (point.q1, point.v1, point.h);
        let blocks = &mut self.blocks;
        self.jac.evaluate(model, point, blocks);
        let (contacts, limits) = held(contact_modes, limit_modes);
        let sticking = contacts.iter().filter(|(_, s)| s.is_none()).count();
        let extra = contacts.len() + sticking + limits.len();
        let m = 2 * n + extra;
        // Unknowns: dq1, dv1, then one force per held row; rows: dynamics, kinematics, held.
        let mut e = DMatrix::<f64>::zeros(m, m);
        let mut f = DMatrix::<f64>::zeros(m, 2 * n + nu);
        e.view_mut((0, 0), (n, n)).copy_from(&blocks.d_q1);
        e.view_mut((0, n), (n, n)).copy_from(&blocks.d_v1);
        f.view_mut((0, n), (n, n)).copy_from(&(-&blocks.d_v0));
        f.view_mut((0, 2 * n), (n, nu)).copy_from(&(-&blocks.d_u));
        for i in 0..n {
            e[(n + i, i)] = 1.0;
            e[(n + i, n + i)] = -h;
            f[(n + i, i)] = 1.0;
        }
        if sticking > 0 {
            self.psi_x[..n].copy_from_slice(q1);
            self.psi_x[n..2 * n].copy_from_slice(v1);
            self.psi
                .jacobian(&self.psi_x, &mut self.psi_out, &mut self.psi_jac);
        }
        let width = self.psi_x.len();
        let (mut col, mut row) = (2 * n, 2 * n);
        for &(c, slide) in &contacts {
            // The normal force's column, with the sliding friction it drags along, and the
            // row `Jn(q1) dq1 = 0` (the force column is `-h Jn'`).
            let mu = model.contacts[c].mu;
            for i in 0..n {
                e[(i, col)] = blocks.d_lambda_n[(i, c)]
                    + slide.map_or(0.0, |s| -mu * s * blocks.d_lambda_t[(i, c)]);
                e[(row, i)] = -blocks.d_lambda_n[(i, c)] / h;
            }
            col += 1;
            row += 1;
            if slide.is_none() {
                // psi's Jacobian row: d psi / dq, then Jt (d psi / dv).
                let dpsi = &self.psi_jac[c * width..c * width + 2 * n];
                for i in 0..n {
                    e[(i, col)] = blocks.d_lambda_t[(i, c)];
                }
                for (i, &d) in dpsi.iter().enumerate() {
                    e[(row, i)] = d;
                }
                col += 1;
                row += 1;
            }
        }
        for &l in &limits {
            let j = model.limits[l].joint;
            for i in 0..n {
                e[(i, col)] = blocks.d_lambda_l[(i, l)];
            }
            e[(row, j)] = 1.0;
            col += 1;
            row += 1;
        }
        if let Some((r, c)) = first_non_finite(&e).or_else(|| first_non_finite(&f)) {
            return Err(format!(
                "the step's derivatives are not finite (row {r}, column {c})"
            ));
        }
        let svd = e.svd(true, true);
        let smax = svd.singular_values.max();
        if !(smax > 0.0) {
            return Err("the step's matrix is zero".into());
        }
        let tol = RANK_TOL * smax;
        let rank_deficiency = svd.singular_values.iter().filter(|s| **s <= tol).count();
        let y = svd
            .solve(&f, tol)
            .map_err(|e| format!("the step's matrix cannot be solved: {e}"))?;
        Ok(Linearization {
            a: y.view((0, 0), (2 * n, 2 * n)).into_owned(),
            b: y.view((0, 2 * n), (2 * n, nu)).into_owned(),
            c: y.view((2 * n, 0), (extra, 2 * n)).into_owned(),
            d: y.view((2 * n, 2 * n), (extra, nu)).into_owned(),
            held: extra,
            rank_deficiency,
        })
    }
}

/// The step's held constraints of interval `k`: for each contact that pushes, whether it
/// sticks (else the sign of its sliding); the limits that push.
fn held(contact: &[ContactMode], limit: &[LimitMode]) -> (Vec<(usize, Option<f64>)>, Vec<usize>) {
    let contacts = contact
        .iter()
        .enumerate()
        .filter_map(|(c, m)| match m {
            ContactMode::Separated => None,
            ContactMode::Sticking => Some((c, None)),
            ContactMode::SlidingPositive => Some((c, Some(1.0))),
            ContactMode::SlidingNegative => Some((c, Some(-1.0))),
        })
        .collect();
    let limits = limit
        .iter()
        .enumerate()
        .filter(|(_, m)| **m == LimitMode::AtLimit)
        .map(|(l, _)| l)
        .collect();
    (contacts, limits)
}

fn first_non_finite(m: &DMatrix<f64>) -> Option<(usize, usize)> {
    let i = m.iter().position(|x| !x.is_finite())?;
    Some((i % m.nrows(), i / m.nrows()))
}
