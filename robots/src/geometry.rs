//! Signed distances with exact derivatives: point to ellipse, point to terrain profile.

use crate::model::Terrain;
use crate::scalar::Scalar;
use crate::spatial::Vec2;
use std::ops::Sub;

/// Closest point on an axis-aligned ellipse `(x/a)^2 + (z/b)^2 = 1` to `p`, and the outward
/// unit normal there. The signed distance is `normal . (p - closest)` (negative inside).
///
/// The root of Eberly's secular equation is bracketed and bisected in `f64` (robust for any
/// point, inside or out, however eccentric the ellipse), then two Newton steps in `T` carry
/// exact first and second derivatives through the implicit solution.
pub fn ellipse_closest<T: Scalar>(a: f64, b: f64, p: Vec2<T>) -> (Vec2<T>, Vec2<T>) {
    if a < b {
        // Swap the roles of the axes so that e0 >= e1.
        let (c, n) = ellipse_closest(b, a, Vec2::new(p.z, p.x));
        return (Vec2::new(c.z, c.x), Vec2::new(n.z, n.x));
    }
    let (e0, e1) = (a, b);
    let sx = if p.x.value() < 0.0 {
        -T::one()
    } else {
        T::one()
    };
    let sz = if p.z.value() < 0.0 {
        -T::one()
    } else {
        T::one()
    };
    let y0 = p.x * sx;
    let y1 = p.z * sz;
    let (y0f, y1f) = (y0.value(), y1.value());
    let (x0, x1) = if y1f > 0.0 && y0f > 0.0 {
        let r0 = T::c((e0 / e1) * (e0 / e1));
        let z0 = y0 / T::c(e0);
        let z1 = y1 / T::c(e1);
        let sf = secular_root((e0 / e1).powi(2), z0.value(), z1.value());
        let mut s = T::c(sf);
        for _ in 0..2 {
            let d0 = s + r0;
            let d1 = s + T::one();
            let g0 = r0 * z0 / d0;
            let g1 = z1 / d1;
            let f = g0 * g0 + g1 * g1 - T::one();
            let df = -(g0 * g0 / d0 + g1 * g1 / d1) * T::c(2.0);
            s -= f / df;
        }
        (r0 * y0 / (s + r0), y1 / (s + T::one()))
    } else if y1f > 0.0 {
        (T::zero(), T::c(e1))
    } else {
        let numer0 = e0 * y0f;
        let denom0 = e0 * e0 - e1 * e1;
        if numer0 < denom0 {
            let xde0 = y0 * T::c(e0 / denom0);
            let x1 = T::c(e1) * (T::one() - xde0 * xde0).sqrt();
            (xde0 * T::c(e0), x1)
        } else {
            (T::c(e0), T::zero())
        }
    };
    let nx = x0 / T::c(e0 * e0);
    let nz = x1 / T::c(e1 * e1);
    let nn = (nx * nx + nz * nz).sqrt();
    let closest = Vec2::new(x0 * sx, x1 * sz);
    let normal = Vec2::new(nx / nn * sx, nz / nn * sz);
    (closest, normal)
}

/// Root `s > -1` of `(r0 z0 / (s + r0))^2 + (z1 / (s + 1))^2 = 1` by bisection (Eberly).
fn secular_root(r0: f64, z0: f64, z1: f64) -> f64 {
    let n0 = r0 * z0;
    let g = z0 * z0 + z1 * z1 - 1.0;
    if g == 0.0 {
        return 0.0;
    }
    let mut s0 = z1 - 1.0;
    let mut s1 = if g < 0.0 { 0.0 } else { n0.hypot(z1) - 1.0 };
    let mut s = 0.5 * (s0 + s1);
    for _ in 0..200 {
        s = 0.5 * (s0 + s1);
        if s == s0 || s == s1 {
            break;
        }
        let r0s = n0 / (s + r0);
        let r1s = z1 / (s + 1.0);
        let gs = r0s * r0s + r1s * r1s - 1.0;
        if gs > 0.0 {
            s0 = s;
        } else if gs < 0.0 {
            s1 = s;
        } else {
            break;
        }
    }
    s
}

/// Signed distance of `p` to an ellipse (negative inside), with the closest point and normal.
pub fn ellipse_signed_distance<T: Scalar>(a: f64, b: f64, p: Vec2<T>) -> (T, Vec2<T>, Vec2<T>) {
    let (c, n) = ellipse_closest(a, b, p);
    (n.dot(p.sub(c)), c, n)
}

impl Terrain {
    /// Surface height at `x` (for profiles: the highest point above `x`).
    pub fn height(&self, x: f64) -> f64 {
        match self {
            Terrain::Flat { height } => *height,
            Terrain::Profile { points } => {
                let first = points[0];
                let last = points[points.len() - 1];
                if x <= first[0] {
                    return first[1];
                }
                if x >= last[0] {
                    return last[1];
                }
                let mut h = f64::NEG_INFINITY;
                for w in points.windows(2) {
                    let (p, q) = (w[0], w[1]);
                    if x >= p[0] && x <= q[0] {
                        let z = if q[0] > p[0] {
                            p[1] + (q[1] - p[1]) * (x - p[0]) / (q[0] - p[0])
                        } else {
                            p[1].max(q[1])
                        };
                        h = h.max(z);
                    }
                }
                h
            }
        }
    }

    /// Signed distance from `p` to the terrain (positive above), the closest surface point and
    /// the outward normal there.
    pub fn signed_distance<T: Scalar>(&self, p: Vec2<T>) -> (T, Vec2<T>, Vec2<T>) {
        match self {
            Terrain::Flat { height } => {
                let h = T::c(*height);
                (p.z - h, Vec2::new(p.x, h), Vec2::new(T::zero(), T::one()))
            }
            Terrain::Profile { points } => profile_distance(points, p, self.height(p.x.value())),
        }
    }
}

fn profile_distance<T: Scalar>(points: &[[f64; 2]], p: Vec2<T>, h: f64) -> (T, Vec2<T>, Vec2<T>) {
    let (px, pz) = (p.x.value(), p.z.value());
    let sign = if pz >= h { 1.0 } else { -1.0 };
    let first = points[0];
    let last = points[points.len() - 1];
    // Candidate segments: the polyline plus flat rays beyond both ends (the rays as
    // segments to a point straight below/above p's x, so no huge lengths lose precision).
    let mut best = (f64::INFINITY, [0.0; 2], [0.0; 2], 0.0);
    let mut consider = |a: [f64; 2], b: [f64; 2]| {
        let d = [b[0] - a[0], b[1] - a[1]];
        let l2 = d[0] * d[0] + d[1] * d[1];
        let t = if l2 > 0.0 {
            (((px - a[0]) * d[0] + (pz - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = [a[0] + t * d[0], a[1] + t * d[1]];
        let dist = ((px - c[0]).powi(2) + (pz - c[1]).powi(2)).sqrt();
        if dist < best.0 {
            best = (dist, a, b, t);
        }
    };
    if px < first[0] {
        consider([px - 1.0, first[1]], first);
    }
    for w in points.windows(2) {
        consider(w[0], w[1]);
    }
    if px > last[0] {
        consider(last, [px + 1.0, last[1]]);
    }
    consider(first, first);
    let (_, a, b, t) = best;
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if t > 0.0 && t < 1.0 && l > 0.0 {
        // Interior of a segment: the normal is the segment's left normal (up for +x travel).
        let n = Vec2::new(T::c(-d[1] / l), T::c(d[0] / l));
        let dist = n.dot(p.sub(Vec2::from_f64(a)));
        let c = p.sub(n.scale(dist));
        (dist, c, n)
    } else {
        let v = Vec2::from_f64(if t <= 0.0 { a } else { b });
        let r = p.sub(v);
        let dist = r.norm();
        if dist.value() == 0.0 {
            return (dist, v, Vec2::new(T::zero(), T::one()));
        }
        let n = r.scale(T::c(sign) / dist);
        (dist * T::c(sign), v, n)
    }
}
