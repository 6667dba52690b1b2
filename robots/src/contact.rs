//! Contact kinematics (paper eqs. 8-16): signed distance phi(q), the normal Jacobian
//! J = dphi/dq, the tangent Jacobian and the tangential velocity psi(q, v) = Jt v.

use crate::geometry::ellipse_signed_distance;
use crate::kinematics::{frame_pose, Workspace};
use crate::model::{Model, Surface};
use crate::scalar::Scalar;
use crate::spatial::Vec2;
use std::ops::{Add, Sub};

/// Geometry of one contact at one configuration.
#[derive(Clone, Copy, Debug)]
pub struct ContactFrame<T> {
    /// Signed distance (negative when penetrating).
    pub phi: T,
    /// Unit normal at the surface, pointing from the surface towards the contact point.
    pub normal: Vec2<T>,
    /// Unit tangent `(n_z, -n_x)`: +x on flat ground.
    pub tangent: Vec2<T>,
    /// The contact point's nearest point on its own surface (world).
    pub point_a: Vec2<T>,
    /// The nearest point on the other surface (world).
    pub point_b: Vec2<T>,
    /// Body carrying the surface (None: world).
    pub body_b: Option<usize>,
}

impl Model {
    /// Geometry of contact `c` at the configuration `ws` was updated with.
    pub fn contact_frame<T: Scalar>(&self, ws: &Workspace<T>, c: usize) -> ContactFrame<T> {
        let ct = &self.contacts[c];
        let pa = ws.point(Some(ct.body), ct.point);
        let ra = T::c(ct.radius);
        let (dist, pb, n, body_b) = match &ct.surface {
            Surface::Ground => {
                let (d, c, n) = self.terrain.signed_distance(pa);
                (d, c, n, None)
            }
            Surface::Disc {
                body,
                center,
                radius,
            } => {
                let cb = ws.point(*body, *center);
                let r = pa.sub(cb);
                let len = r.norm();
                let n = if len.value() > 0.0 {
                    r.scale(T::one() / len)
                } else {
                    Vec2::new(T::zero(), T::one())
                };
                (
                    len - T::c(*radius),
                    cb.add(n.scale(T::c(*radius))),
                    n,
                    *body,
                )
            }
            Surface::Ellipse { body, frame, a, b } => {
                let e = match body {
                    Some(bi) => ws.pose[*bi].compose(&frame_pose(frame)),
                    None => frame_pose(frame),
                };
                let local = e.inverse_apply(pa);
                let (d, cl, nl) = ellipse_signed_distance(*a, *b, local);
                (d, e.apply(cl), e.rotate(nl), *body)
            }
        };
        ContactFrame {
            phi: dist - ra,
            normal: n,
            tangent: Vec2::new(n.z, -n.x),
            point_a: pa.sub(n.scale(ra)),
            point_b: pb,
            body_b,
        }
    }

    /// Normal and tangent Jacobian rows of contact `c` (each of length dof), and its frame.
    /// `jn` is exactly d phi / d q; `jt . v` is the relative tangential velocity psi.
    pub fn contact_jacobians<T: Scalar>(
        &self,
        ws: &Workspace<T>,
        c: usize,
        jn: &mut [T],
        jt: &mut [T],
    ) -> ContactFrame<T> {
        let f = self.contact_frame(ws, c);
        let body_a = Some(self.contacts[c].body);
        for x in jn.iter_mut() {
            *x = T::zero();
        }
        for x in jt.iter_mut() {
            *x = T::zero();
        }
        ws.add_directional_jacobian(self, body_a, f.point_a, f.normal, T::one(), jn);
        ws.add_directional_jacobian(self, f.body_b, f.point_b, f.normal, -T::one(), jn);
        ws.add_directional_jacobian(self, body_a, f.point_a, f.tangent, T::one(), jt);
        ws.add_directional_jacobian(self, f.body_b, f.point_b, f.tangent, -T::one(), jt);
        f
    }

    /// Signed distances of all joint limits (paper eq. 17), `phi >= 0` when within range.
    pub fn limit_distances<T: Scalar>(&self, q: &[T], out: &mut [T]) {
        for (k, l) in self.limits.iter().enumerate() {
            out[k] = match l.side {
                crate::model::LimitSide::Lower => q[l.joint] - T::c(l.value),
                crate::model::LimitSide::Upper => T::c(l.value) - q[l.joint],
            };
        }
    }
}
