//! Massless passive force elements: springs, dampers, tendons and clutched springs.

use crate::kinematics::Workspace;
use crate::model::{ElementKind, ForceElement, Model};
use crate::scalar::Scalar;
use crate::spatial::Vec2;
use std::ops::Sub;

/// Deflection, its rate, and the unit direction of a point-to-point element.
struct Stretch<T> {
    d: T,
    dd: T,
    dir: Vec2<T>,
    pa: Vec2<T>,
    pb: Vec2<T>,
}

impl Model {
    /// Current length (joint elements: position) of force element `e`; eq. 42's `l(q)` is
    /// `element_length - rest`.
    pub fn element_length<T: Scalar>(&self, ws: &Workspace<T>, q: &[T], e: usize) -> T {
        match &self.elements[e].kind {
            ElementKind::Joint { joint } => q[*joint],
            ElementKind::PointToPoint { a, b } => ws
                .point(a.body, a.point)
                .sub(ws.point(b.body, b.point))
                .norm(),
        }
    }

    /// Adds the generalized forces of every passive element to `tau` (which is not cleared).
    /// `clutch[k]` is the engagement in [0, 1] of clutch `k`.
    pub fn add_passive_forces<T: Scalar>(
        &self,
        ws: &Workspace<T>,
        q: &[T],
        v: &[T],
        clutch: &[T],
        tau: &mut [T],
    ) {
        let engage = |c: Option<usize>| Some(c.map_or(T::one(), |k| clutch[k]));
        self.add_element_forces(ws, q, v, engage, tau);
    }

    /// Adds the generalized forces of clutch `k`'s elements at full engagement to `tau`:
    /// `d tau_passive / d c_k`, since the passive forces are affine in the engagements.
    pub fn add_clutch_forces<T: Scalar>(
        &self,
        ws: &Workspace<T>,
        q: &[T],
        v: &[T],
        k: usize,
        tau: &mut [T],
    ) {
        let engage = |c: Option<usize>| (c == Some(k)).then(T::one);
        self.add_element_forces(ws, q, v, engage, tau);
    }

    /// Adds `engage(clutch) * force` of every element for which `engage` is `Some`.
    fn add_element_forces<T: Scalar>(
        &self,
        ws: &Workspace<T>,
        q: &[T],
        v: &[T],
        engage: impl Fn(Option<usize>) -> Option<T>,
        tau: &mut [T],
    ) {
        for el in &self.elements {
            let Some(engage) = engage(el.clutch) else {
                continue;
            };
            match &el.kind {
                ElementKind::Joint { joint } => {
                    let d = q[*joint] - T::c(el.rest);
                    let f = tension(el, d, v[*joint]) * engage;
                    tau[*joint] -= f;
                }
                ElementKind::PointToPoint { a, b } => {
                    let s = self.stretch(ws, el, v);
                    let f = tension(el, s.d, s.dd) * engage;
                    // The element pulls point a towards b and b towards a when in tension.
                    ws.add_directional_jacobian(self, a.body, s.pa, s.dir, -f, tau);
                    ws.add_directional_jacobian(self, b.body, s.pb, s.dir, f, tau);
                }
            }
        }
    }

    fn stretch<T: Scalar>(&self, ws: &Workspace<T>, el: &ForceElement, v: &[T]) -> Stretch<T> {
        let ElementKind::PointToPoint { a, b } = &el.kind else {
            unreachable!("joint element has no stretch")
        };
        let pa = ws.point(a.body, a.point);
        let pb = ws.point(b.body, b.point);
        let r = pa.sub(pb);
        let len = r.norm();
        let dir = if len.value() > 0.0 {
            r.scale(T::one() / len)
        } else {
            Vec2::new(T::one(), T::zero())
        };
        let va = ws.point_velocity(self, a.body, pa, v);
        let vb = ws.point_velocity(self, b.body, pb, v);
        Stretch {
            d: len - T::c(el.rest),
            dd: va.sub(vb).dot(dir),
            dir,
            pa,
            pb,
        }
    }

    /// Elastic potential energy stored in the (unclutched or engaged) elements.
    pub fn elastic_energy<T: Scalar>(&self, ws: &Workspace<T>, q: &[T], clutch: &[T]) -> T {
        let mut e = T::zero();
        for (k, el) in self.elements.iter().enumerate() {
            let d = self.element_length(ws, q, k) - T::c(el.rest);
            if el.tendon && d.value() <= 0.0 {
                continue;
            }
            let engage = el.clutch.map(|c| clutch[c]).unwrap_or(T::one());
            let mut pk = d;
            for (i, &k) in el.stiffness.iter().enumerate() {
                pk *= d;
                e += pk * T::c(k / (i as f64 + 2.0)) * engage;
            }
        }
        e
    }
}

/// Element tension `sum k_i d^i + c dd`; tendons pull only while stretched.
fn tension<T: Scalar>(el: &ForceElement, d: T, dd: T) -> T {
    if el.tendon && d.value() <= 0.0 {
        return T::zero();
    }
    let mut f = T::zero();
    let mut pk = T::one();
    for &k in &el.stiffness {
        pk *= d;
        f += pk * T::c(k);
    }
    f += dd * T::c(el.damping);
    if el.tendon && f.value() < 0.0 {
        return T::zero();
    }
    f
}
