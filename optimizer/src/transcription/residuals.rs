//! The residuals of the transcription, generic over the scalar type so that the solver's
//! automatic differentiation gives their exact Jacobians and Hessians.
//!
//! Forces are decision variables scaled by `fscale` (N): `lambda = fscale * lambda~`.

use crate::ad::{Residual, Scalar};
use robots::residual::{affine_gradient, residual, KnotInputs, ResidualWorkspace};
use robots::{Model, Workspace};
use std::ops::Range;
use std::sync::Arc;

/// Kinematics of backward Euler (paper eq. 7, first line): `q_k - q_k+1 + h v_k+1 = 0`.
/// Variables `[q_k, q_k+1, v_k+1, (h)]`.
#[derive(Clone)]
pub struct Kinematics {
    pub n: usize,
    /// Fixed step, or `None` when h is the last variable.
    pub h: Option<f64>,
}

impl Residual for Kinematics {
    fn n_out(&self) -> usize {
        self.n
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let n = self.n;
        let h = match self.h {
            Some(h) => T::from(h),
            None => x[3 * n],
        };
        for i in 0..n {
            out[i] = x[i] - x[n + i] + h * x[2 * n + i];
        }
    }
    fn is_linear(&self) -> bool {
        self.h.is_some()
    }
}

/// Manipulator dynamics of backward Euler (paper eq. 7, second line), all terms at k+1.
/// Variables `[v_k, q_k+1, v_k+1, u_k+1, lambda_z, lambda_x+, lambda_x-, gamma, (lambda_l),
/// (c_k+1), (h)]` of knot k+1 (gamma does not enter; it is bound so the block stays
/// contiguous; `c` are the clutch engagements, eq. 41).
#[derive(Clone)]
pub struct Dynamics {
    pub model: Arc<Model>,
    pub h: Option<f64>,
    pub fscale: f64,
    /// Whether joint-limit impulses are variables.
    pub limits: bool,
    /// Whether clutch engagements are variables (else every clutch is disengaged).
    pub clutches: bool,
    /// Row `i` is divided by `H_ii` at a reference configuration, so that every row is a
    /// velocity change (rad/s or m/s) and the elastic penalty weighs all rows alike.
    pub row_scale: Vec<f64>,
}

/// Where each input of [`Dynamics`] sits in its variable block (`gamma` is bound but unused).
struct DynamicsLayout {
    v0: Range<usize>,
    q1: Range<usize>,
    v1: Range<usize>,
    u: Range<usize>,
    lambda_z: Range<usize>,
    lambda_xp: Range<usize>,
    lambda_xm: Range<usize>,
    lambda_l: Range<usize>,
    clutch: Range<usize>,
    /// Index of `h` when it is a variable (one past the last input otherwise).
    h: usize,
}

impl Dynamics {
    fn layout(&self) -> DynamicsLayout {
        let m = &*self.model;
        let (n, nc) = (m.dof(), m.n_contacts());
        let mut o = 0;
        let mut take = |len: usize| {
            let r = o..o + len;
            o += len;
            r
        };
        let (v0, q1, v1, u) = (take(n), take(n), take(n), take(m.n_inputs()));
        let (lambda_z, lambda_xp, lambda_xm, _gamma) = (take(nc), take(nc), take(nc), take(nc));
        let lambda_l = take(if self.limits { m.n_limits() } else { 0 });
        let clutch = take(if self.clutches { m.clutches.len() } else { 0 });
        DynamicsLayout {
            v0,
            q1,
            v1,
            u,
            lambda_z,
            lambda_xp,
            lambda_xm,
            lambda_l,
            clutch,
            h: o,
        }
    }
}

impl Dynamics {
    /// The step: fixed, or the input at `l.h`.
    fn step<T: Scalar>(&self, x: &[T], l: &DynamicsLayout) -> T {
        self.h.map_or_else(|| x[l.h], T::from)
    }
}

impl Residual for Dynamics {
    fn n_out(&self) -> usize {
        self.model.dof()
    }
    /// Affine in `v0` (`H(q1) (v1 - v0)`), in `u`, the impulses and the clutch engagements
    /// (each times a function of `q1`, `v1` and `h` only); `h` multiplies them, so it is not.
    fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
        let l = self.layout();
        let linear = |j: usize| l.v0.contains(&j) || (l.u.start..l.h).contains(&j);
        Some((0..n_in).map(linear).collect())
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let l = self.layout();
        let s = T::from(self.fscale);
        let h = self.step(x, &l);
        let ln: Vec<T> = x[l.lambda_z].iter().map(|&l| l * s).collect();
        let lt: Vec<T> = x[l.lambda_xp]
            .iter()
            .zip(&x[l.lambda_xm])
            .map(|(&a, &b)| (a - b) * s)
            .collect();
        let ll: Vec<T> = if self.limits {
            x[l.lambda_l].iter().map(|&l| l * s).collect()
        } else {
            vec![T::zero(); m.n_limits()]
        };
        let clutch: Vec<T> = if self.clutches {
            x[l.clutch].to_vec()
        } else {
            vec![T::zero(); m.clutches.len()]
        };
        let mut rw = ResidualWorkspace::<T>::new(m);
        let inputs = KnotInputs {
            q1: &x[l.q1],
            v1: &x[l.v1],
            v0: &x[l.v0],
            u: &x[l.u],
            lambda_n: &ln,
            lambda_t: &lt,
            lambda_l: &ll,
            clutch: &clutch,
            h,
        };
        residual(m, &mut rw, &inputs, out);
        for (o, &w) in out.iter_mut().zip(&self.row_scale) {
            *o *= T::from(w);
        }
    }
    /// From `robots::residual::affine_gradient` (`H(q1)`, the contact Jacobians, the
    /// clutched elements), mapped onto the scaled impulse variables.
    fn linear_gradient<T: Scalar>(&self, x: &[T], w: &[f64], out: &mut [T]) -> bool {
        let m = &*self.model;
        let l = self.layout();
        let (n, nu, nc, nl) = (m.dof(), m.n_inputs(), m.n_contacts(), m.n_limits());
        let ncl = m.clutches.len();
        let s = self.fscale;
        let h = self.step(x, &l);
        let ws: Vec<f64> = w.iter().zip(&self.row_scale).map(|(a, b)| a * b).collect();
        let mut g = vec![T::zero(); n + nu + 2 * nc + nl + ncl];
        let mut rw = ResidualWorkspace::<T>::new(m);
        affine_gradient(m, &mut rw, (&x[l.q1], &x[l.v1], h), &ws, &mut g);
        let (gn, gt) = (&g[n + nu..n + nu + nc], &g[n + nu + nc..n + nu + 2 * nc]);
        let mut k = 0;
        let mut put = |v: T| {
            out[k] = v;
            k += 1;
        };
        g[..n + nu].iter().for_each(|&v| put(v));
        gn.iter().for_each(|&v| put(v * s));
        gt.iter().for_each(|&v| put(v * s));
        gt.iter().for_each(|&v| put(-v * s));
        (0..nc).for_each(|_| put(T::zero()));
        if self.limits {
            let gl = &g[n + nu + 2 * nc..n + nu + 2 * nc + nl];
            gl.iter().for_each(|&v| put(v * s));
        }
        if self.clutches {
            g[n + nu + 2 * nc + nl..].iter().for_each(|&v| put(v));
        }
        debug_assert_eq!(k, out.len());
        true
    }
}

/// Signed distances of all contacts, `phi(q)` (eq. 8). Variables `[q]`.
#[derive(Clone)]
pub struct Phi {
    pub model: Arc<Model>,
    /// Only these contacts (all when empty).
    pub contacts: Vec<usize>,
    /// Divide by this (so that clearance and complementarity rows are well scaled).
    pub scale: f64,
}

impl Residual for Phi {
    fn n_out(&self) -> usize {
        if self.contacts.is_empty() {
            self.model.n_contacts()
        } else {
            self.contacts.len()
        }
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let mut ws = Workspace::<T>::new(m);
        ws.update(m, x);
        let all: Vec<usize> = (0..m.n_contacts()).collect();
        let list = if self.contacts.is_empty() {
            &all
        } else {
            &self.contacts
        };
        for (k, &c) in list.iter().enumerate() {
            out[k] = m.contact_frame(&ws, c).phi * T::from(1.0 / self.scale);
        }
    }
}

/// `gamma + sign * psi(q, v)` per contact (eqs. 11-12, or 32 with D = +-Jt).
/// Variables `[q, v, gamma]`.
#[derive(Clone)]
pub struct GammaPsi {
    pub model: Arc<Model>,
    pub sign: f64,
}

impl Residual for GammaPsi {
    fn n_out(&self) -> usize {
        self.model.n_contacts()
    }
    /// Affine in `v` (`psi = Jt(q) v`) and in gamma.
    fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
        let n = self.model.dof();
        Some((0..n_in).map(|j| j >= n).collect())
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let n = m.dof();
        let mut ws = Workspace::<T>::new(m);
        ws.update(m, &x[..n]);
        let (mut jn, mut jt) = (vec![T::zero(); n], vec![T::zero(); n]);
        for c in 0..m.n_contacts() {
            m.contact_jacobians(&ws, c, &mut jn, &mut jt);
            let mut psi = T::zero();
            for i in 0..n {
                psi += jt[i] * x[n + i];
            }
            out[c] = x[2 * n + c] + psi * T::from(self.sign);
        }
    }
    /// `sign * sum_c w_c Jt_c(q)` for v, `w` for gamma.
    fn linear_gradient<T: Scalar>(&self, x: &[T], w: &[f64], out: &mut [T]) -> bool {
        let m = &*self.model;
        let n = m.dof();
        let mut ws = Workspace::<T>::new(m);
        ws.update(m, &x[..n]);
        let (mut jn, mut jt) = (vec![T::zero(); n], vec![T::zero(); n]);
        out[..n].iter_mut().for_each(|o| *o = T::zero());
        for (c, &wc) in w.iter().enumerate() {
            m.contact_jacobians(&ws, c, &mut jn, &mut jt);
            for i in 0..n {
                out[i] += jt[i] * (wc * self.sign);
            }
            out[n + c] = T::from(wc);
        }
        true
    }
}

/// The friction cone `mu lambda_z - lambda_x+ - lambda_x-` (eq. 10 / 31).
/// Variables `[lambda_z, lambda_x+, lambda_x-]`.
#[derive(Clone)]
pub struct Cone {
    pub mu: Vec<f64>,
}

impl Residual for Cone {
    fn n_out(&self) -> usize {
        self.mu.len()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let nc = self.mu.len();
        for c in 0..nc {
            out[c] = x[c] * self.mu[c] - x[nc + c] - x[2 * nc + c];
        }
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// The identity on a block (the `H(x) = lambda` side of a complementarity pair).
#[derive(Clone)]
pub struct Identity {
    pub n: usize,
}

impl Residual for Identity {
    fn n_out(&self) -> usize {
        self.n
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        out[..self.n].copy_from_slice(&x[..self.n]);
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// `1 - x` on a block: with [`Identity`], the pair `0 <= c _|_ 1 - c >= 0` that makes a
/// clutch engagement binary (eq. 41, `c^2 - c = 0`, within the bounds `0 <= c <= 1`).
#[derive(Clone)]
pub struct OneMinus {
    pub n: usize,
}

impl Residual for OneMinus {
    fn n_out(&self) -> usize {
        self.n
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        for (o, &c) in out[..self.n].iter_mut().zip(x) {
            *o = T::one() - c;
        }
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// Eq. 42: a clutch may engage or release only with its spring at rest,
/// `(l_e(q_k+1) - rest_e) (c_k+1 - c_k) = 0` for every element `e` on a clutch.
/// Variables `[q_k+1, c_k, c_k+1]`.
#[derive(Clone)]
pub struct ClutchNeutral {
    pub model: Arc<Model>,
    /// `(element, clutch)` for every clutched element.
    pub elements: Vec<(usize, usize)>,
}

impl Residual for ClutchNeutral {
    fn n_out(&self) -> usize {
        self.elements.len()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let (n, ncl) = (m.dof(), m.clutches.len());
        let (q, c0, c1) = (&x[..n], &x[n..n + ncl], &x[n + ncl..n + 2 * ncl]);
        let mut ws = Workspace::<T>::new(m);
        ws.update(m, q);
        for (o, &(e, c)) in out.iter_mut().zip(&self.elements) {
            let d = m.element_length(&ws, q, e) - T::from(m.elements[e].rest);
            *o = d * (c1[c] - c0[c]);
        }
    }
}

/// Joint-limit distances `q - lower` and `upper - q` (eq. 17). Variables `[q]`.
#[derive(Clone)]
pub struct LimitPhi {
    pub model: Arc<Model>,
}

impl Residual for LimitPhi {
    fn n_out(&self) -> usize {
        self.model.n_limits()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        for (k, l) in self.model.limits.iter().enumerate() {
            out[k] = match l.side {
                robots::LimitSide::Lower => x[l.joint] - l.value,
                robots::LimitSide::Upper => T::from(l.value) - x[l.joint],
            };
        }
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// The factor h of a per-second cost: 1, a fixed step, or the variable `x[at]`.
fn step_factor<T: Scalar>(times_h: bool, fixed: Option<f64>, x: &[T], at: usize) -> T {
    match (times_h, fixed) {
        (false, _) => T::from(1.0),
        (true, Some(h)) => T::from(h),
        (true, None) => x[at],
    }
}

/// Weighted squares `w_i (x_i - target_i)^2`, optionally times h (the last variable).
#[derive(Clone)]
pub struct Squares {
    pub weights: Vec<f64>,
    pub targets: Vec<f64>,
    /// Multiply by a fixed h, or by the variable h when `None` and `times_h`.
    pub times_h: bool,
    pub h: Option<f64>,
}

impl Residual for Squares {
    fn n_out(&self) -> usize {
        self.weights.len()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let n = self.weights.len();
        let h = step_factor(self.times_h, self.h, x, n);
        for i in 0..n {
            let d = x[i] - self.targets[i];
            out[i] = d * d * self.weights[i] * h;
        }
    }
}

/// Mechanical power of each actuator minus its positive/negative split (eq. 37):
/// `u_a (b_a . v) - (p+_a - p-_a)`. Variables `[u, v, p+, p-]`.
#[derive(Clone)]
pub struct PowerSplit {
    pub model: Arc<Model>,
}

impl Residual for PowerSplit {
    fn n_out(&self) -> usize {
        self.model.n_inputs()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let (n, nu) = (m.dof(), m.n_inputs());
        for (a, act) in m.actuators.iter().enumerate() {
            let mut qd = T::zero();
            for &(i, g) in &act.gains {
                qd += x[nu + i] * g;
            }
            out[a] = x[a] * qd - (x[nu + n + a] - x[nu + n + nu + a]);
        }
    }
}

/// `sum_i c_i x_i`, optionally times h (the last variable). Variables `[x.., (h)]`.
#[derive(Clone)]
pub struct WeightedSum {
    pub coeffs: Vec<f64>,
    pub times_h: bool,
    pub h: Option<f64>,
}

impl Residual for WeightedSum {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let n = self.coeffs.len();
        let mut s = T::zero();
        for i in 0..n {
            s += x[i] * self.coeffs[i];
        }
        let h = step_factor(self.times_h, self.h, x, n);
        out[0] = s * h;
    }
    fn is_linear(&self) -> bool {
        !self.times_h || self.h.is_some()
    }
}

/// World x of a contact point (foot placement). Variables `[q]`.
#[derive(Clone)]
pub struct ContactX {
    pub model: Arc<Model>,
    pub contact: usize,
}

impl Residual for ContactX {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let m = &*self.model;
        let mut ws = Workspace::<T>::new(m);
        ws.update(m, x);
        out[0] = m.contact_frame(&ws, self.contact).point_a.x;
    }
}
