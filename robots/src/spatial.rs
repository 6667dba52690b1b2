//! Planar spatial algebra (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2, restricted
//! to the x-z plane).
//!
//! Conventions: the plane is spanned by world x (forward) and z (up); angles are positive
//! counter-clockwise seen with x to the right and z up (a rotation about -y). All spatial
//! vectors are expressed in world coordinates at the world origin:
//! a motion vector is `(omega, vx, vz)`, `v` being the velocity of the body-fixed point that
//! currently coincides with the origin; a force vector is `(n, fx, fz)`, `n` the moment about
//! the origin.

use crate::scalar::Scalar;
use std::ops::{Add, Sub};

/// A planar point or free vector `(x, z)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec2<T> {
    pub x: T,
    pub z: T,
}

impl<T: Scalar> Vec2<T> {
    #[inline(always)]
    pub fn new(x: T, z: T) -> Self {
        Self { x, z }
    }
    #[inline(always)]
    pub fn zero() -> Self {
        Self::new(T::zero(), T::zero())
    }
    #[inline(always)]
    pub fn from_f64(p: [f64; 2]) -> Self {
        Self::new(T::c(p[0]), T::c(p[1]))
    }
    #[inline(always)]
    pub fn scale(self, s: T) -> Self {
        Self::new(self.x * s, self.z * s)
    }
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.z * o.z
    }
    /// The scalar (about -y) cross product `a x b = a_x b_z - a_z b_x`.
    #[inline(always)]
    pub fn cross(self, o: Self) -> T {
        self.x * o.z - self.z * o.x
    }
    /// `omega x r` for unit `omega`: the vector rotated by +90 degrees, `(-z, x)`.
    #[inline(always)]
    pub fn perp(self) -> Self {
        Self::new(-self.z, self.x)
    }
    #[inline(always)]
    pub fn norm(self) -> T {
        self.dot(self).sqrt()
    }
}

/// A rigid planar transform: rotation by an angle (kept as cos, sin) and a translation.
#[derive(Clone, Copy, Debug)]
pub struct Pose<T> {
    pub cos: T,
    pub sin: T,
    pub p: Vec2<T>,
}

impl<T: Scalar> Pose<T> {
    pub fn identity() -> Self {
        Self {
            cos: T::one(),
            sin: T::zero(),
            p: Vec2::zero(),
        }
    }
    pub fn new(angle: T, p: Vec2<T>) -> Self {
        let (s, c) = crate::scalar::sin_cos(angle);
        Self { cos: c, sin: s, p }
    }
    /// Rotate a vector by this pose's rotation.
    #[inline(always)]
    pub fn rotate(&self, r: Vec2<T>) -> Vec2<T> {
        Vec2::new(
            self.cos * r.x - self.sin * r.z,
            self.sin * r.x + self.cos * r.z,
        )
    }
    /// Map a point from this frame to the parent frame.
    #[inline(always)]
    pub fn apply(&self, r: Vec2<T>) -> Vec2<T> {
        self.rotate(r).add(self.p)
    }
    /// Map a point from the parent frame into this frame.
    #[inline(always)]
    pub fn inverse_apply(&self, r: Vec2<T>) -> Vec2<T> {
        let d = r.sub(self.p);
        Vec2::new(
            self.cos * d.x + self.sin * d.z,
            -self.sin * d.x + self.cos * d.z,
        )
    }
    /// `self * other`: first `other`, then `self`.
    #[inline(always)]
    pub fn compose(&self, o: &Pose<T>) -> Pose<T> {
        Pose {
            cos: self.cos * o.cos - self.sin * o.sin,
            sin: self.sin * o.cos + self.cos * o.sin,
            p: self.apply(o.p),
        }
    }
    /// The rotation angle, in (-pi, pi].
    pub fn angle(&self) -> T {
        self.sin.atan2(self.cos)
    }
}

/// A planar spatial motion vector `(omega, v)`.
#[derive(Clone, Copy, Debug)]
pub struct Motion<T> {
    pub w: T,
    pub v: Vec2<T>,
}

/// A planar spatial force vector `(n, f)`.
#[derive(Clone, Copy, Debug)]
pub struct Force<T> {
    pub n: T,
    pub f: Vec2<T>,
}

impl<T: Scalar> Motion<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            w: T::zero(),
            v: Vec2::zero(),
        }
    }
    #[inline(always)]
    pub fn scale(self, s: T) -> Self {
        Self {
            w: self.w * s,
            v: self.v.scale(s),
        }
    }
    /// Spatial cross product for motions, `self x m` (Featherstone's `crm`).
    #[inline(always)]
    pub fn cross_motion(self, m: Self) -> Self {
        Self {
            w: T::zero(),
            v: m.v.perp().scale(self.w).sub(self.v.perp().scale(m.w)),
        }
    }
    /// Spatial cross product for forces, `self x* f` (Featherstone's `crf`).
    #[inline(always)]
    pub fn cross_force(self, f: Force<T>) -> Force<T> {
        Force {
            n: self.v.cross(f.f),
            f: f.f.perp().scale(self.w),
        }
    }
    /// Power pairing `m . f`.
    #[inline(always)]
    pub fn dot(self, f: Force<T>) -> T {
        self.w * f.n + self.v.dot(f.f)
    }
    /// Linear velocity of the body-fixed point at world position `r`.
    #[inline(always)]
    pub fn point_velocity(self, r: Vec2<T>) -> Vec2<T> {
        self.v.add(r.perp().scale(self.w))
    }
}

impl<T: Scalar> Force<T> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self {
            n: T::zero(),
            f: Vec2::zero(),
        }
    }
    /// A pure force `f` acting at world point `r`.
    #[inline(always)]
    pub fn at_point(r: Vec2<T>, f: Vec2<T>) -> Self {
        Self { n: r.cross(f), f }
    }
}

/// Planar spatial inertia about the world origin: mass `m`, first moment `h = m c` and
/// rotational inertia about the origin `io = I_c + m |c|^2`.
#[derive(Clone, Copy, Debug)]
pub struct Inertia<T> {
    pub m: T,
    pub h: Vec2<T>,
    pub io: T,
}

impl<T: Scalar> Inertia<T> {
    pub fn zero() -> Self {
        Self {
            m: T::zero(),
            h: Vec2::zero(),
            io: T::zero(),
        }
    }
    /// A body of mass `m` and centroidal inertia `ic` with its centre of mass at world `c`.
    #[inline(always)]
    pub fn from_com(m: f64, ic: f64, c: Vec2<T>) -> Self {
        let mt = T::c(m);
        Self {
            m: mt,
            h: c.scale(mt),
            io: T::c(ic) + mt * c.dot(c),
        }
    }
    /// The momentum-like product `I m`.
    #[inline(always)]
    pub fn mul(&self, a: Motion<T>) -> Force<T> {
        Force {
            n: self.io * a.w + self.h.cross(a.v),
            f: a.v.scale(self.m).add(self.h.perp().scale(a.w)),
        }
    }
}

impl<T: Scalar> Add for Vec2<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.z + o.z)
    }
}

impl<T: Scalar> Sub for Vec2<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.z - o.z)
    }
}

impl<T: Scalar> Add for Motion<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            w: self.w + o.w,
            v: self.v.add(o.v),
        }
    }
}

impl<T: Scalar> Add for Force<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            n: self.n + o.n,
            f: self.f.add(o.f),
        }
    }
}

impl<T: Scalar> Add for Inertia<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            m: self.m + o.m,
            h: self.h.add(o.h),
            io: self.io + o.io,
        }
    }
}
