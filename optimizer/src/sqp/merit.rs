//! The l1 exact penalty merit function `phi(x) = f(x) + nu * sum_i dist(c_i(x), [cl_i, cu_i])`.

/// `dist(v, [l, u])`.
#[inline]
pub fn dist(v: f64, l: f64, u: f64) -> f64 {
    if v < l {
        l - v
    } else if v > u {
        v - u
    } else {
        0.0
    }
}

/// l1 constraint violation.
pub fn l1_violation(c: &[f64], cl: &[f64], cu: &[f64]) -> f64 {
    c.iter()
        .zip(cl)
        .zip(cu)
        .map(|((&v, &l), &u)| dist(v, l, u))
        .sum()
}

/// Max constraint violation.
pub fn max_violation(c: &[f64], cl: &[f64], cu: &[f64]) -> f64 {
    c.iter()
        .zip(cl)
        .zip(cu)
        .map(|((&v, &l), &u)| dist(v, l, u))
        .fold(0.0, f64::max)
}

/// Merit value.
pub fn merit(f: f64, viol_l1: f64, nu: f64) -> f64 {
    f + nu * viol_l1
}

/// Predicted reduction of the merit model by the QP step: `-(g'd + d'Bd/2) + nu (viol - lin_viol)`.
pub fn predicted_reduction(gd: f64, dbd: f64, nu: f64, viol: f64, lin_viol: f64) -> f64 {
    -(gd + 0.5 * dbd) + nu * (viol - lin_viol)
}
