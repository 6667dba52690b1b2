//! Generic-scalar residuals and their derivatives by forward-mode automatic
//! differentiation (num-dual).
//!
//! A residual maps the concatenation of the variable blocks it is bound to, `x: &[T]`, to
//! `n_out` outputs. It is written once for any [`Scalar`] and instantiated for `f64`
//! (values), `DualSVec64<K>` (first derivatives, `K` the smallest of 4, 8, 16 that covers
//! the inputs, else chunks of 8) and, for second derivatives, `Dual2SVec64<K>` over up to 12
//! inputs or pairs of 8-wide `HyperDualVec` chunks beyond, so any size works, but small
//! per-knot residuals are fastest. Inputs a residual declares linear
//! ([`Residual::linear_inputs`]) are left out of the second-order pass when it also gives the
//! gradient of `w'r` in them ([`Residual::linear_gradient`]), whose first derivatives are then
//! the cross blocks; otherwise they go last and only chunk pairs of linear inputs are skipped.

use nalgebra::{Const, U1};
use num_dual::{Derivative, Dual2SVec64, DualNum, DualSVec64, HyperDualVec};

/// The scalar type residuals are generic over: `f64` and num-dual's static dual numbers.
///
/// Arithmetic with `f64` works on the right (`x[0] * 2.0`, `x[1] - 1.0`); constants on the
/// left are written `T::from(2.0)`. Elementary functions are methods (`x[0].sin()`).
///
/// It is also a [`robots::Scalar`] (an `nalgebra::RealField`), so residuals can call the
/// robot dynamics. Where both traits name a method, call it through one of them:
/// `DualNum::sin(&x)` (or `x.re()`-free forms such as `x * x`).
pub trait Scalar: DualNum<Primitive = f64> + robots::Scalar {}
impl<T: DualNum<Primitive = f64> + robots::Scalar> Scalar for T {}

/// A vector residual `r(x)` of generic scalars.
pub trait Residual: Send + Sync + 'static {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Evaluates `out = r(x)`; `x` is the concatenation of the bound variable blocks.
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]);
    /// Declares the residual linear (or affine): its Hessian is then never computed.
    fn is_linear(&self) -> bool {
        false
    }
    /// Marks the inputs (of `n_in`) in which the residual is affine and which never multiply
    /// one another, so that the Hessian block between any two of them is zero and is not
    /// computed (`gamma + psi` is affine in v and gamma). Default: none.
    fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
        let _ = n_in;
        None
    }
    /// With [`Residual::linear_inputs`]: `out[k] = sum_i w_i d r_i / d x_j` for the `k`-th
    /// linear input `j` (in increasing order of `j`), written as a function of the other
    /// inputs (the linear ones are not read). A residual that gives it has the Hessian's
    /// blocks between nonlinear and linear inputs computed from first derivatives of this,
    /// and its second-order pass runs over the nonlinear inputs only (the dynamics: `H(q)` and
    /// the contact Jacobians instead of the whole residual for every pair of input chunks).
    /// Returns `false` when not given (the default).
    fn linear_gradient<T: Scalar>(&self, x: &[T], w: &[f64], out: &mut [T]) -> bool {
        let _ = (x, w, out);
        false
    }
}

/// Defines a unit struct implementing [`Residual`] from a closure-like body.
///
/// ```
/// optimizer::residual!(Circle, 1, |x, out| { out[0] = x[0] * x[0] + x[1] * x[1] - 1.0; });
/// optimizer::residual!(linear Sum2, 1, |x, out| { out[0] = x[0] + x[1]; });
/// ```
#[macro_export]
macro_rules! residual {
    (linear $name:ident, $nout:expr, |$x:ident, $out:ident| $body:block) => {
        $crate::residual!(@impl $name, $nout, true, |$x, $out| $body);
    };
    ($name:ident, $nout:expr, |$x:ident, $out:ident| $body:block) => {
        $crate::residual!(@impl $name, $nout, false, |$x, $out| $body);
    };
    (@impl $name:ident, $nout:expr, $lin:expr, |$x:ident, $out:ident| $body:block) => {
        #[derive(Clone, Copy, Debug, Default)]
        pub struct $name;
        impl $crate::Residual for $name {
            fn n_out(&self) -> usize {
                $nout
            }
            #[allow(unused_variables, clippy::all)]
            fn eval<T: $crate::Scalar>(&self, $x: &[T], $out: &mut [T]) $body
            fn is_linear(&self) -> bool {
                $lin
            }
        }
    };
}

/// Object-safe, type-erased residual with value and derivative evaluations.
pub trait AnyResidual: Send + Sync {
    /// Number of outputs.
    fn n_out(&self) -> usize;
    /// Whether the Hessian is identically zero.
    fn linear(&self) -> bool;
    /// Values.
    fn value(&self, x: &[f64], out: &mut [f64]);
    /// Values and the dense row-major Jacobian (`n_out x x.len()`).
    fn jacobian(&self, x: &[f64], out: &mut [f64], jac: &mut [f64]);
    /// Dense row-major Hessian of `sum_i w_i r_i(x)` (`x.len() x x.len()`), overwritten.
    fn weighted_hessian(&self, x: &[f64], w: &[f64], hess: &mut [f64]);
}

/// Wraps a [`Residual`] into an [`AnyResidual`].
pub struct Erased<R>(pub R);

fn jac_chunk<R: Residual, const K: usize>(
    r: &R,
    x: &[f64],
    c0: usize,
    out: &mut [f64],
    jac: &mut [f64],
) {
    let n = x.len();
    let xd: Vec<DualSVec64<K>> = x
        .iter()
        .enumerate()
        .map(|(j, &v)| {
            let d = DualSVec64::<K>::from_re(v);
            if j >= c0 && j < c0 + K {
                d.derivative(j - c0)
            } else {
                d
            }
        })
        .collect();
    let mut o = vec![DualSVec64::<K>::from_re(0.0); r.n_out()];
    r.eval(&xd, &mut o);
    for (i, oi) in o.iter().enumerate() {
        out[i] = oi.re;
        if let Some(e) = &oi.eps.0 {
            for j in c0..(c0 + K).min(n) {
                jac[i * n + j] = e[j - c0];
            }
        } else {
            for j in c0..(c0 + K).min(n) {
                jac[i * n + j] = 0.0;
            }
        }
    }
}

/// Hessian by one second-order pass over the inputs `order` (at most `K`; the others are
/// held at their values), added to `hess`.
fn hess_small<R: Residual, const K: usize>(
    r: &R,
    x: &[f64],
    w: &[f64],
    hess: &mut [f64],
    order: &[usize],
) {
    let n = x.len();
    let mut xd: Vec<Dual2SVec64<K>> = x.iter().map(|&v| Dual2SVec64::<K>::from_re(v)).collect();
    for (k, &j) in order.iter().enumerate() {
        xd[j] = xd[j].derivative(k);
    }
    let mut o = vec![Dual2SVec64::<K>::from_re(0.0); r.n_out()];
    r.eval(&xd, &mut o);
    for (i, oi) in o.iter().enumerate() {
        if w[i] == 0.0 {
            continue;
        }
        if let Some(h) = &oi.v2.0 {
            for (a, &ga) in order.iter().enumerate() {
                for (b, &gb) in order.iter().enumerate() {
                    hess[ga * n + gb] += w[i] * h[(a, b)];
                }
            }
        }
    }
}

const CH: usize = 8;
type Hd = HyperDualVec<f64, Const<CH>, Const<CH>>;

/// Hessian by pairs of `CH`-wide chunks of hyper-dual seeds over the inputs `order`
/// (original indices; the others are held at their values), whose first `n_nl` are the
/// nonlinear ones, added to `hess`: a pair of chunks holding only linear inputs has a zero
/// block and is skipped.
fn hess_big<R: Residual>(
    r: &R,
    x: &[f64],
    w: &[f64],
    hess: &mut [f64],
    order: &[usize],
    n_nl: usize,
) {
    let n = x.len();
    let m = order.len();
    let nch = m.div_ceil(CH);
    let nch_nl = n_nl.div_ceil(CH);
    let mut o = vec![Hd::from_re(0.0); r.n_out()];
    let mut xd: Vec<Hd> = x.iter().map(|&v| Hd::from_re(v)).collect();
    for a in 0..nch_nl {
        for b in a..nch {
            for (k, &j) in order.iter().enumerate() {
                let e1 = if k / CH == a {
                    Derivative::derivative_generic(Const::<CH>, U1, k % CH)
                } else {
                    Derivative::none()
                };
                let e2 = if k / CH == b {
                    Derivative::derivative_generic(U1, Const::<CH>, k % CH)
                } else {
                    Derivative::none()
                };
                xd[j] = Hd::new(x[j], e1, e2, Derivative::none());
            }
            r.eval(&xd, &mut o);
            for (i, oi) in o.iter().enumerate() {
                if w[i] == 0.0 {
                    continue;
                }
                if let Some(h) = &oi.eps1eps2.0 {
                    for p in 0..CH.min(m - a * CH) {
                        for q in 0..CH.min(m - b * CH) {
                            let (ga, gb) = (order[a * CH + p], order[b * CH + q]);
                            hess[ga * n + gb] += w[i] * h[(p, q)];
                            if a != b {
                                hess[gb * n + ga] += w[i] * h[(p, q)];
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Adds the Hessian's blocks between the nonlinear inputs `nl` and the linear ones `li`
/// (both in increasing order) from first derivatives of [`Residual::linear_gradient`], in
/// `CH`-wide chunks of `nl`. Returns `false` (and adds nothing) if the residual does not
/// give that gradient.
fn hess_cross<R: Residual>(
    r: &R,
    x: &[f64],
    w: &[f64],
    hess: &mut [f64],
    nl: &[usize],
    li: &[usize],
) -> bool {
    type D = DualSVec64<CH>;
    let n = x.len();
    let mut xd: Vec<D> = x.iter().map(|&v| D::from_re(v)).collect();
    let mut o = vec![D::from_re(0.0); li.len()];
    for c0 in (0..nl.len()).step_by(CH) {
        for (k, &j) in nl.iter().enumerate() {
            xd[j] = D::from_re(x[j]);
            if (c0..c0 + CH).contains(&k) {
                xd[j] = xd[j].derivative(k - c0);
            }
        }
        if !r.linear_gradient(&xd, w, &mut o) {
            return false;
        }
        for (k, ok) in o.iter().enumerate() {
            let Some(e) = &ok.eps.0 else { continue };
            let b = li[k];
            for p in 0..CH.min(nl.len() - c0) {
                let a = nl[c0 + p];
                hess[a * n + b] += e[p];
                hess[b * n + a] += e[p];
            }
        }
    }
    true
}

impl<R: Residual> AnyResidual for Erased<R> {
    fn n_out(&self) -> usize {
        self.0.n_out()
    }
    fn linear(&self) -> bool {
        self.0.is_linear()
    }
    fn value(&self, x: &[f64], out: &mut [f64]) {
        self.0.eval(x, out);
    }
    fn jacobian(&self, x: &[f64], out: &mut [f64], jac: &mut [f64]) {
        let r = &self.0;
        match x.len() {
            0 => r.eval(x, out),
            1..=4 => jac_chunk::<R, 4>(r, x, 0, out, jac),
            5..=8 => jac_chunk::<R, 8>(r, x, 0, out, jac),
            9..=16 => jac_chunk::<R, 16>(r, x, 0, out, jac),
            n => {
                for c0 in (0..n).step_by(CH) {
                    jac_chunk::<R, CH>(r, x, c0, out, jac);
                }
            }
        }
    }
    fn weighted_hessian(&self, x: &[f64], w: &[f64], hess: &mut [f64]) {
        let r = &self.0;
        let n = x.len();
        if r.is_linear() {
            hess[..n * n].iter_mut().for_each(|h| *h = 0.0);
            return;
        }
        hess[..n * n].iter_mut().for_each(|h| *h = 0.0);
        let all: Vec<usize> = (0..n).collect();
        let lin = r
            .linear_inputs(n)
            .filter(|l| l.len() == n && l.iter().any(|&b| b) && n > 4);
        let Some(lin) = lin else {
            return second_order(r, x, w, hess, &all);
        };
        let nl: Vec<usize> = (0..n).filter(|&j| !lin[j]).collect();
        let li: Vec<usize> = (0..n).filter(|&j| lin[j]).collect();
        // The cross blocks from the residual's linear gradient when it gives one, then second
        // order over the nonlinear inputs only; else the inputs declared linear go last, so
        // that hyper-dual chunk pairs of linear inputs only (zero blocks) are skipped.
        if hess_cross(r, x, w, hess, &nl, &li) {
            second_order(r, x, w, hess, &nl);
        } else {
            let order: Vec<usize> = nl.iter().chain(&li).copied().collect();
            hess_big(r, x, w, hess, &order, nl.len());
        }
    }
}

/// Adds the Hessian over the inputs `order`, all treated as nonlinear: one second-order pass
/// up to 12 of them, else hyper-dual chunk pairs (faster than one 16-wide pass: the hopper's
/// dynamics, 10 nonlinear inputs, 12 against 20 ms for the whole Hessian, `eval_profile`).
fn second_order<R: Residual>(r: &R, x: &[f64], w: &[f64], hess: &mut [f64], order: &[usize]) {
    match order.len() {
        0 => {}
        1..=4 => hess_small::<R, 4>(r, x, w, hess, order),
        5..=8 => hess_small::<R, 8>(r, x, w, hess, order),
        9..=10 => hess_small::<R, 10>(r, x, w, hess, order),
        11..=12 => hess_small::<R, 12>(r, x, w, hess, order),
        m => hess_big(r, x, w, hess, order, m),
    }
}

/// `r(x[..ng]) - x[ng..]`: a residual minus slack variables (Fletcher's slack form).
pub(crate) struct MinusSlack<R> {
    pub r: R,
    pub ng: usize,
}
impl<R: Residual> Residual for MinusSlack<R> {
    fn n_out(&self) -> usize {
        self.r.n_out()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        self.r.eval(&x[..self.ng], out);
        for (i, o) in out.iter_mut().enumerate() {
            *o -= x[self.ng + i];
        }
    }
    fn is_linear(&self) -> bool {
        self.r.is_linear()
    }
    /// The residual's linear inputs and the slacks (which enter as `-s`).
    fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
        let mut lin = self.r.linear_inputs(self.ng)?;
        lin.resize(n_in, true);
        Some(lin)
    }
    fn linear_gradient<T: Scalar>(&self, x: &[T], w: &[f64], out: &mut [T]) -> bool {
        let k = out.len() - w.len();
        if !self.r.linear_gradient(&x[..self.ng], w, &mut out[..k]) {
            return false;
        }
        for (o, &wi) in out[k..].iter_mut().zip(w) {
            *o = T::from(-wi);
        }
        true
    }
}

/// `G_i(x[..ng]) * H_i(x[ng..])` elementwise (Anitescu's product form).
pub(crate) struct Product<G, H> {
    pub g: G,
    pub h: H,
    pub ng: usize,
}
impl<G: Residual, H: Residual> Residual for Product<G, H> {
    fn n_out(&self) -> usize {
        self.g.n_out()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let p = self.g.n_out();
        let mut hv = vec![T::from(0.0); p];
        self.g.eval(&x[..self.ng], out);
        self.h.eval(&x[self.ng..], &mut hv);
        for i in 0..p {
            out[i] *= hv[i];
        }
    }
}

/// `x[0] * x[1]`.
pub(crate) struct PairProduct;
impl Residual for PairProduct {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        out[0] = x[0] * x[1];
    }
}

/// Dense linear map `out = A x + b` (row-major `A`).
#[derive(Clone, Debug)]
pub struct Affine {
    /// Row-major coefficients, `n_out x n_in`.
    pub a: Vec<f64>,
    /// Constant term, `n_out`.
    pub b: Vec<f64>,
}
impl Residual for Affine {
    fn n_out(&self) -> usize {
        self.b.len()
    }
    fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
        let n = x.len();
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = T::from(self.b[i]);
            for j in 0..n {
                let a = self.a[i * n + j];
                if a != 0.0 {
                    s += x[j] * a;
                }
            }
            *o = s;
        }
    }
    fn is_linear(&self) -> bool {
        true
    }
}

/// Cloneable residuals are needed because complementarity stores several forms of G and H.
pub(crate) fn erase<R: Residual>(r: R) -> std::sync::Arc<dyn AnyResidual> {
    std::sync::Arc::new(Erased(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x0 * x1 + x2 + x3^2`: affine in `x2` only.
    struct Bilinear;
    impl Residual for Bilinear {
        fn n_out(&self) -> usize {
            1
        }
        fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
            out[0] = x[0] * x[1] + x[2] + x[3] * x[3];
        }
        fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
            Some((0..n_in).map(|j| j == 2).collect())
        }
    }

    /// `(a0^2 b0 + sin(a1) b1 + a0 a1, a1 b0 - b1)` over `[a0, a1, b0, b1]`: affine in `b`,
    /// with its gradient in `b` given, and the same residual without either declaration.
    struct Mixed(bool);
    impl Residual for Mixed {
        fn n_out(&self) -> usize {
            2
        }
        fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
            out[0] = x[0] * x[0] * x[2] + DualNum::sin(&x[1]) * x[3] + x[0] * x[1];
            out[1] = x[1] * x[2] - x[3];
        }
        fn linear_inputs(&self, n_in: usize) -> Option<Vec<bool>> {
            self.0.then(|| (0..n_in).map(|j| j >= 2).collect())
        }
        fn linear_gradient<T: Scalar>(&self, x: &[T], w: &[f64], out: &mut [T]) -> bool {
            out[0] = x[0] * x[0] * w[0] + x[1] * w[1];
            out[1] = DualNum::sin(&x[1]) * w[0] - w[1];
            self.0
        }
    }

    /// `((a'x)^3 + sum_i x_i^2 x_{i+1 mod n}, sin(x_0 x_{n-1}))`, `a_i = 1 + i/10`: every
    /// input couples with every other, so each pass and chunk pair of the Hessian is read.
    struct Coupled(usize);
    impl Residual for Coupled {
        fn n_out(&self) -> usize {
            2
        }
        fn eval<T: Scalar>(&self, x: &[T], out: &mut [T]) {
            let n = self.0;
            let mut ax = T::zero();
            for (i, &xi) in x.iter().enumerate() {
                ax += xi * (1.0 + i as f64 / 10.0);
            }
            out[0] = ax * ax * ax;
            for i in 0..n {
                out[0] += x[i] * x[i] * x[(i + 1) % n];
            }
            out[1] = DualNum::sin(&(x[0] * x[n - 1]));
        }
    }

    #[test]
    fn the_hessian_is_exact_at_every_pass_width() {
        // 4 / 8 / 10 / 12: one second-order pass of that width; 3, 9, 11: the next wider one;
        // 13 and 17: hyper-dual chunk pairs (two and three chunks).
        for n in [3usize, 4, 8, 9, 10, 11, 12, 13, 17] {
            let x: Vec<f64> = (0..n).map(|i| 0.3 - 0.07 * i as f64).collect();
            let w = [0.7, -1.3];
            let a: Vec<f64> = (0..n).map(|i| 1.0 + i as f64 / 10.0).collect();
            let ax: f64 = a.iter().zip(&x).map(|(a, x)| a * x).sum();
            let mut want = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    want[i * n + j] += w[0] * 6.0 * ax * a[i] * a[j];
                }
                let k = (i + 1) % n;
                want[i * n + i] += w[0] * 2.0 * x[k];
                want[i * n + k] += w[0] * 2.0 * x[i];
                want[k * n + i] += w[0] * 2.0 * x[i];
            }
            // d2 sin(x0 xl) = -sin(p) (xl, x0)(xl, x0)' + cos(p) [[0, 1], [1, 0]], p = x0 xl.
            let (l, p) = (n - 1, x[0] * x[n - 1]);
            let (x0, xl) = (x[0], x[l]);
            want[0] += -w[1] * p.sin() * xl * xl;
            want[l * n + l] += -w[1] * p.sin() * x0 * x0;
            want[l] += w[1] * (-p.sin() * x0 * xl + p.cos());
            want[l * n] += w[1] * (-p.sin() * x0 * xl + p.cos());
            let mut h = vec![f64::NAN; n * n];
            Erased(Coupled(n)).weighted_hessian(&x, &w, &mut h);
            for k in 0..n * n {
                let tol = 1e-12 * (1.0 + want[k].abs());
                assert!(
                    (h[k] - want[k]).abs() < tol,
                    "n = {n}, H[{}, {}]: {} vs {}",
                    k / n,
                    k % n,
                    h[k],
                    want[k]
                );
            }
        }
    }

    #[test]
    fn the_slack_form_passes_the_linear_gradient_on() {
        // Six inputs (four and two slacks): the split path, against every pair of inputs.
        let x = [0.3, -0.7, 0.5, 1.1, 0.2, -0.4];
        let w = [1.5, -0.8];
        let (mut hs, mut hf) = (vec![f64::NAN; 36], vec![f64::NAN; 36]);
        let split = MinusSlack {
            r: Mixed(true),
            ng: 4,
        };
        let mut g = vec![0.0; 4];
        assert!(split.linear_gradient(&x, &w, &mut g));
        assert_eq!(&g[2..], &[-1.5, 0.8], "the slacks enter as -s");
        Erased(split).weighted_hessian(&x, &w, &mut hs);
        Erased(MinusSlack {
            r: Mixed(false),
            ng: 4,
        })
        .weighted_hessian(&x, &w, &mut hf);
        for k in 0..36 {
            assert!(
                (hs[k] - hf[k]).abs() < 1e-14,
                "H[{}, {}]: {} vs {}",
                k / 6,
                k % 6,
                hs[k],
                hf[k]
            );
        }
        // d2/da0 db0 of w0 a0^2 b0 = 2 w0 a0; d2/da1 db1 of w0 sin(a1) b1 = w0 cos(a1).
        assert!((hs[2] - 2.0 * 1.5 * 0.3).abs() < 1e-14);
        assert!((hs[6 + 3] - 1.5 * f64::cos(-0.7)).abs() < 1e-14);
    }

    #[test]
    fn the_slack_form_keeps_the_linear_inputs_and_adds_its_slacks() {
        let r = MinusSlack { r: Bilinear, ng: 4 };
        let lin = r.linear_inputs(5);
        assert_eq!(lin, Some(vec![false, false, true, false, true]));
        // Five inputs: the chunked path over the reordered inputs (x0, x1, x3 first), its
        // entries written back in place.
        let mut h = vec![f64::NAN; 25];
        Erased(r).weighted_hessian(&[0.3, -0.2, 0.5, 0.7, 0.1], &[2.0], &mut h);
        let mut want = vec![0.0; 25];
        want[1] = 2.0;
        want[5] = 2.0;
        want[3 * 5 + 3] = 4.0;
        assert_eq!(h, want);
    }
}
