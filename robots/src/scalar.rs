//! The one scalar trait the dynamics are generic over.
//!
//! `f64` gives values; the dual numbers of `num-dual` (`DualSVec64<N>`, `Dual2SVec64<N>`,
//! `HyperDualVec64`, ...) give exact first and second derivatives from the same code.

use nalgebra::RealField;
use num_dual::DualStruct;

/// A real scalar usable by every kinematic and dynamic routine of this crate.
///
/// Model parameters stay `f64`; they enter generic code through [`Scalar::c`].
pub trait Scalar: RealField + Copy + DualStruct<Real = f64> {
    /// A constant (derivative-free) scalar with value `x`.
    #[inline(always)]
    fn c(x: f64) -> Self {
        Self::from_subset(&x)
    }
    /// The primal (real) part.
    #[inline(always)]
    fn value(&self) -> f64 {
        self.re()
    }
}

impl<T: RealField + Copy + DualStruct<Real = f64>> Scalar for T {}

/// `sin` and `cos` of an angle, through `RealField` (unambiguous for dual numbers).
#[inline(always)]
pub fn sin_cos<T: Scalar>(a: T) -> (T, T) {
    (
        nalgebra::ComplexField::sin(a),
        nalgebra::ComplexField::cos(a),
    )
}
