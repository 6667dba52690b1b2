//! The backward-Euler manipulator residual of one knot (paper eq. 7) and its exact Jacobian.
//!
//! `r = H(q1)(v1 - v0) + h (C(q1, v1) + G(q1) - B u - tau_passive(q1, v1, c)
//!      - sum_c (Jn_c' lambda_n,c + Jt_c' lambda_t,c) - sum_l s_l lambda_l e_l)`
//! with every matrix evaluated at the end of the interval, `lambda_t = lambda_x+ - lambda_x-`,
//! and joint-limit impulses pushing away from the stop (`s = +1` at a lower limit).

use crate::dynamics::{bias, mass_matrix};
use crate::kinematics::Workspace;
use crate::model::Model;
use crate::scalar::Scalar;
use nalgebra::DMatrix;
use num_dual::DualSVec64;

/// The inputs of one knot's dynamics residual.
#[derive(Clone, Copy, Debug)]
pub struct KnotInputs<'a, T> {
    pub q1: &'a [T],
    pub v1: &'a [T],
    pub v0: &'a [T],
    pub u: &'a [T],
    /// Normal force per contact.
    pub lambda_n: &'a [T],
    /// Net tangential force per contact (`lambda_x+ - lambda_x-`).
    pub lambda_t: &'a [T],
    /// Force per joint limit (>= 0, pushing into the range).
    pub lambda_l: &'a [T],
    /// Clutch engagement per clutch.
    pub clutch: &'a [T],
    pub h: T,
}

/// Scratch space for [`residual`] in scalar type `T`.
#[derive(Clone, Debug)]
pub struct ResidualWorkspace<T> {
    pub ws: Workspace<T>,
    pub mass: DMatrix<T>,
    pub bias: Vec<T>,
    pub jn: Vec<T>,
    pub jt: Vec<T>,
    pub passive: Vec<T>,
}

impl<T: Scalar> ResidualWorkspace<T> {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            ws: Workspace::new(model),
            mass: DMatrix::zeros(n, n),
            bias: vec![T::zero(); n],
            jn: vec![T::zero(); n],
            jt: vec![T::zero(); n],
            passive: vec![T::zero(); n],
        }
    }
}

/// Evaluate the knot residual into `out` (length dof). Allocation-free.
pub fn residual<T: Scalar>(
    model: &Model,
    rw: &mut ResidualWorkspace<T>,
    x: &KnotInputs<T>,
    out: &mut [T],
) {
    let n = model.dof();
    rw.ws.update(model, x.q1);
    mass_matrix(model, &mut rw.ws, &mut rw.mass);
    bias(model, &mut rw.ws, x.v1, &mut rw.bias);
    // f = C + G - tau_passive - B u - J' lambda, then r = H dv + h f.
    for i in 0..n {
        rw.passive[i] = T::zero();
    }
    model.add_passive_forces(&rw.ws, x.q1, x.v1, x.clutch, &mut rw.passive);
    for (o, (&b, &p)) in out[..n].iter_mut().zip(rw.bias.iter().zip(&rw.passive)) {
        *o = b - p;
    }
    for (k, a) in model.actuators.iter().enumerate() {
        for &(i, g) in &a.gains {
            out[i] -= x.u[k] * T::c(g);
        }
    }
    for c in 0..model.n_contacts() {
        model.contact_jacobians(&rw.ws, c, &mut rw.jn, &mut rw.jt);
        let (ln, lt) = (x.lambda_n[c], x.lambda_t[c]);
        for (o, (&jn, &jt)) in out[..n].iter_mut().zip(rw.jn.iter().zip(&rw.jt)) {
            *o -= jn * ln + jt * lt;
        }
    }
    for (k, l) in model.limits.iter().enumerate() {
        out[l.joint] -= x.lambda_l[k] * T::c(l.side.sign());
    }
    for (i, o) in out[..n].iter_mut().enumerate() {
        let mut hdv = T::zero();
        for j in 0..n {
            hdv += rw.mass[(i, j)] * (x.v1[j] - x.v0[j]);
        }
        *o = hdv + x.h * *o;
    }
}

/// Gradient of `w' r` with respect to the inputs the residual is affine in, as a function of
/// `q1`, `v1` and `h`: into `out`, in the order
/// `[v0 (dof), u, lambda_n, lambda_t, lambda_l, clutch]`. Its derivatives with respect to
/// `q1`, `v1` and `h` are the Hessian's cross blocks between those and the affine inputs,
/// which this gives from first derivatives of `H(q1)`, the contact Jacobians and the clutched
/// elements instead of second derivatives of the whole residual.
pub fn affine_gradient<T: Scalar>(
    model: &Model,
    rw: &mut ResidualWorkspace<T>,
    (q1, v1, h): (&[T], &[T], T),
    w: &[f64],
    out: &mut [T],
) {
    let n = model.dof();
    let (nu, nc, nl) = (model.n_inputs(), model.n_contacts(), model.n_limits());
    debug_assert_eq!(out.len(), n + nu + 2 * nc + nl + model.clutches.len());
    rw.ws.update(model, q1);
    mass_matrix(model, &mut rw.ws, &mut rw.mass);
    let wdot = |row: &[T]| {
        let mut s = T::zero();
        for (i, &r) in row.iter().enumerate() {
            s += r * T::c(w[i]);
        }
        s
    };
    // r = H (v1 - v0) + h f, f = C + G - tau_passive - B u - J' lambda - limits.
    for (j, o) in out[..n].iter_mut().enumerate() {
        // H is symmetric: column j is row j.
        *o = -wdot(rw.mass.column(j).as_slice());
    }
    let mh = -h;
    for (k, a) in model.actuators.iter().enumerate() {
        let wb: f64 = a.gains.iter().map(|&(i, g)| w[i] * g).sum();
        out[n + k] = mh * T::c(wb);
    }
    for c in 0..nc {
        model.contact_jacobians(&rw.ws, c, &mut rw.jn, &mut rw.jt);
        out[n + nu + c] = mh * wdot(&rw.jn);
        out[n + nu + nc + c] = mh * wdot(&rw.jt);
    }
    for (k, l) in model.limits.iter().enumerate() {
        out[n + nu + 2 * nc + k] = mh * T::c(l.side.sign() * w[l.joint]);
    }
    // f has -tau_passive, affine in each engagement.
    for k in 0..model.clutches.len() {
        rw.passive.iter_mut().for_each(|p| *p = T::zero());
        model.add_clutch_forces(&rw.ws, q1, v1, k, &mut rw.passive);
        out[n + nu + 2 * nc + nl + k] = mh * wdot(&rw.passive);
    }
}

/// The velocity-dependent part of the residual's force term: `C(q, v) + G(q) - tau_passive`.
pub fn velocity_terms<T: Scalar>(
    model: &Model,
    rw: &mut ResidualWorkspace<T>,
    q: &[T],
    v: &[T],
    clutch: &[T],
    out: &mut [T],
) {
    let n = model.dof();
    rw.ws.update(model, q);
    bias(model, &mut rw.ws, v, &mut rw.bias);
    for i in 0..n {
        rw.passive[i] = T::zero();
    }
    model.add_passive_forces(&rw.ws, q, v, clutch, &mut rw.passive);
    for (o, (&b, &p)) in out[..n].iter_mut().zip(rw.bias.iter().zip(&rw.passive)) {
        *o = b - p;
    }
}

/// Exact Jacobian of the knot residual: the `q1` block with `W`-wide dual numbers through
/// the whole residual, the `v1` block as `H + h d(C - tau_passive)/dv1` with duals through
/// the velocity terms only, and the blocks the residual is linear in (v0, u, lambda, h)
/// analytically. `W >= dof`.
pub struct KnotJacobian<const W: usize> {
    rw: ResidualWorkspace<DualSVec64<W>>,
    rf: ResidualWorkspace<f64>,
    buf: Vec<DualSVec64<W>>,
    q1: Vec<DualSVec64<W>>,
    v1: Vec<DualSVec64<W>>,
    rest: Vec<DualSVec64<W>>,
}

/// Blocks of the knot Jacobian, each `dof` rows.
#[derive(Clone, Debug)]
pub struct KnotJacobianBlocks {
    pub residual: Vec<f64>,
    pub d_q1: DMatrix<f64>,
    pub d_v1: DMatrix<f64>,
    /// `-H(q1)`.
    pub d_v0: DMatrix<f64>,
    /// `-h B`.
    pub d_u: DMatrix<f64>,
    /// `-h Jn'` (one column per contact).
    pub d_lambda_n: DMatrix<f64>,
    /// `-h Jt'`.
    pub d_lambda_t: DMatrix<f64>,
    /// `-h s_l e_l`.
    pub d_lambda_l: DMatrix<f64>,
    /// The residual's `f` term (`(r - H dv) / h`).
    pub d_h: Vec<f64>,
}

impl KnotJacobianBlocks {
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            residual: vec![0.0; n],
            d_q1: DMatrix::zeros(n, n),
            d_v1: DMatrix::zeros(n, n),
            d_v0: DMatrix::zeros(n, n),
            d_u: DMatrix::zeros(n, model.n_inputs()),
            d_lambda_n: DMatrix::zeros(n, model.n_contacts()),
            d_lambda_t: DMatrix::zeros(n, model.n_contacts()),
            d_lambda_l: DMatrix::zeros(n, model.n_limits()),
            d_h: vec![0.0; n],
        }
    }
}

impl<const W: usize> KnotJacobian<W> {
    /// `W` must be at least `dof`.
    pub fn new(model: &Model) -> Option<Self> {
        if W < model.dof() {
            return None;
        }
        let n = model.dof();
        let z = DualSVec64::<W>::from_re(0.0);
        Some(Self {
            rw: ResidualWorkspace::new(model),
            rf: ResidualWorkspace::new(model),
            buf: vec![z; n],
            q1: vec![z; n],
            v1: vec![z; n],
            rest: vec![
                z;
                model.n_inputs()
                    + 2 * model.n_contacts()
                    + model.n_limits()
                    + model.clutches.len()
                    + n
            ],
        })
    }

    /// Fill `out` with the residual and all its Jacobian blocks at `x`.
    pub fn evaluate(&mut self, model: &Model, x: &KnotInputs<f64>, out: &mut KnotJacobianBlocks) {
        let n = model.dof();
        for i in 0..n {
            self.q1[i] = DualSVec64::from_re(x.q1[i]);
            self.q1[i].eps = num_dual::Derivative::derivative_generic(
                nalgebra::Const::<W>,
                nalgebra::Const::<1>,
                i,
            );
            self.v1[i] = DualSVec64::from_re(x.v1[i]);
        }
        let (nu, nc, nl, ncl) = (
            model.n_inputs(),
            model.n_contacts(),
            model.n_limits(),
            model.clutches.len(),
        );
        let rest = &mut self.rest;
        let mut k = 0;
        let mut lift = |src: &[f64]| {
            let s = k;
            for &v in src {
                rest[k] = DualSVec64::from_re(v);
                k += 1;
            }
            s
        };
        let (iu, in_, it, il, ic, iv0) = (
            lift(x.u),
            lift(x.lambda_n),
            lift(x.lambda_t),
            lift(x.lambda_l),
            lift(x.clutch),
            lift(x.v0),
        );
        let xi = KnotInputs {
            q1: &self.q1,
            v1: &self.v1,
            v0: &rest[iv0..iv0 + n],
            u: &rest[iu..iu + nu],
            lambda_n: &rest[in_..in_ + nc],
            lambda_t: &rest[it..it + nc],
            lambda_l: &rest[il..il + nl],
            clutch: &rest[ic..ic + ncl],
            h: DualSVec64::from_re(x.h),
        };
        residual(model, &mut self.rw, &xi, &mut self.buf);
        for i in 0..n {
            out.residual[i] = self.buf[i].re;
            let d = self.buf[i]
                .eps
                .unwrap_generic(nalgebra::Const::<W>, nalgebra::Const::<1>);
            for j in 0..n {
                out.d_q1[(i, j)] = d[j];
            }
        }
        // Velocity block: constant q1 (cheap, derivative-free duals), seeded v1.
        for i in 0..n {
            self.q1[i] = DualSVec64::from_re(x.q1[i]);
            self.v1[i].eps = num_dual::Derivative::derivative_generic(
                nalgebra::Const::<W>,
                nalgebra::Const::<1>,
                i,
            );
        }
        let clutch = &self.rest[ic..ic + ncl];
        velocity_terms(
            model,
            &mut self.rw,
            &self.q1,
            &self.v1,
            clutch,
            &mut self.buf,
        );
        for i in 0..n {
            let d = self.buf[i]
                .eps
                .unwrap_generic(nalgebra::Const::<W>, nalgebra::Const::<1>);
            for j in 0..n {
                out.d_v1[(i, j)] = x.h * d[j];
            }
        }
        // The linear blocks, from f64 kinematics at q1.
        let rf = &mut self.rf;
        rf.ws.update(model, x.q1);
        mass_matrix(model, &mut rf.ws, &mut rf.mass);
        for i in 0..n {
            for j in 0..n {
                out.d_v0[(i, j)] = -rf.mass[(i, j)];
                out.d_v1[(i, j)] += rf.mass[(i, j)];
            }
            let mut hdv = 0.0;
            for j in 0..n {
                hdv += rf.mass[(i, j)] * (x.v1[j] - x.v0[j]);
            }
            out.d_h[i] = if x.h != 0.0 {
                (out.residual[i] - hdv) / x.h
            } else {
                0.0
            };
        }
        out.d_u.fill(0.0);
        for (k, a) in model.actuators.iter().enumerate() {
            for &(i, g) in &a.gains {
                out.d_u[(i, k)] -= x.h * g;
            }
        }
        for c in 0..nc {
            model.contact_jacobians(&rf.ws, c, &mut rf.jn, &mut rf.jt);
            for i in 0..n {
                out.d_lambda_n[(i, c)] = -x.h * rf.jn[i];
                out.d_lambda_t[(i, c)] = -x.h * rf.jt[i];
            }
        }
        out.d_lambda_l.fill(0.0);
        for (k, l) in model.limits.iter().enumerate() {
            out.d_lambda_l[(l.joint, k)] = -x.h * l.side.sign();
        }
    }
}
