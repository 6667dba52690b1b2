//! The nominal gait of a `[guess.gait]` sketch ([`GaitSpec`]): the knots' configurations by
//! inverse kinematics of the feet's contact points.

use super::task::GaitSpec;
use nalgebra::{DMatrix, DVector};
use robots::{Model, Vec2, Workspace};

/// Largest distance (m) between a contact and its sketched position that the solve accepts.
pub const REACH_TOLERANCE: f64 = 1e-4;

/// One contact's target: its index, and its position relative to the foot's first contact
/// at the model's home pose.
struct Follower {
    contact: usize,
    offset: [f64; 2],
    /// Clearance above the ground at home (0 for a contact resting on it).
    clearance: f64,
}

/// The configuration at each of `knots` knots of the sketch `g` (names checked by the task).
pub fn sketch(model: &Model, g: &GaitSpec, knots: usize) -> Result<Vec<Vec<f64>>, String> {
    let n = model.dof();
    let index = |name: &str| {
        model
            .coordinate(name)
            .ok_or_else(|| format!("no coordinate '{name}'"))
    };
    let contact = |name: &str| {
        model
            .contacts
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| format!("no contact '{name}'"))
    };
    let mut fixed = vec![None; n];
    for (name, v) in &g.coordinates {
        fixed[index(name)?] = Some(*v);
    }
    let free: Vec<usize> = (0..n).filter(|&j| fixed[j].is_none()).collect();
    // The feet's shapes at home.
    let home = model.home();
    let mut ws = Workspace::<f64>::new(model);
    ws.update(model, &home);
    let at = |ws: &Workspace<f64>, c: usize| {
        let ct = &model.contacts[c];
        ws.point(Some(ct.body), ct.point)
    };
    let mut feet: Vec<Vec<Follower>> = Vec::new();
    for f in &g.feet {
        let ids = f
            .contacts
            .iter()
            .map(|c| contact(c))
            .collect::<Result<Vec<_>, _>>()?;
        let p0 = at(&ws, ids[0]);
        feet.push(
            ids.iter()
                .map(|&c| {
                    let p = at(&ws, c);
                    Follower {
                        contact: c,
                        offset: [p.x - p0.x, p.z - p0.z],
                        clearance: p.z - model.terrain.height(p.x),
                    }
                })
                .collect(),
        );
    }
    let mut q = home.clone();
    for (name, v) in &g.start {
        q[index(name)?] = *v;
    }
    let mut out = Vec::with_capacity(knots);
    for k in 0..knots {
        let s = if knots > 1 {
            k as f64 / (knots - 1) as f64
        } else {
            0.0
        };
        for j in 0..n {
            if let Some([a, b]) = fixed[j] {
                q[j] = a + s * (b - a);
            }
        }
        let mut targets: Vec<(usize, [f64; 2])> = Vec::new();
        for (f, foot) in g.feet.iter().zip(&feet) {
            let x_ref = f.x[0] + s * (f.x[1] - f.x[0]);
            let lift = f.lift * (std::f64::consts::PI * s).sin();
            for fl in foot {
                let x = x_ref + fl.offset[0];
                targets.push((
                    fl.contact,
                    [x, model.terrain.height(x) + fl.clearance + lift],
                ));
            }
        }
        solve(model, &mut ws, &mut q, &free, &targets);
        ws.update(model, &q);
        for &(c, t) in &targets {
            let p = at(&ws, c);
            let miss = ((p.x - t[0]).powi(2) + (p.z - t[1]).powi(2)).sqrt();
            if !(miss <= REACH_TOLERANCE) {
                return Err(format!(
                    "knot {k}: contact '{}' stays {miss:.4} m from its sketched position \
                     ({:.4}, {:.4}): out of reach of the legs (lower the base, bring the \
                     feet closer, or start the solve on another branch with `start`)",
                    model.contacts[c].name, t[0], t[1]
                ));
            }
        }
        out.push(q.clone());
    }
    Ok(out)
}

/// Damped least squares (Levenberg-Marquardt) on the contacts' positions over the `free`
/// coordinates of `q`, each kept within its joint limits.
fn solve(
    model: &Model,
    ws: &mut Workspace<f64>,
    q: &mut [f64],
    free: &[usize],
    targets: &[(usize, [f64; 2])],
) {
    let n = model.dof();
    let m = 2 * targets.len();
    let clamp = |q: &mut [f64]| {
        for &j in free {
            let jt = &model.joints[j];
            if let Some(lo) = jt.lower {
                q[j] = q[j].max(lo);
            }
            if let Some(hi) = jt.upper {
                q[j] = q[j].min(hi);
            }
        }
    };
    let residual = |ws: &mut Workspace<f64>, q: &[f64], r: &mut DVector<f64>| {
        ws.update(model, q);
        for (i, &(c, t)) in targets.iter().enumerate() {
            let ct = &model.contacts[c];
            let p = ws.point(Some(ct.body), ct.point);
            r[2 * i] = p.x - t[0];
            r[2 * i + 1] = p.z - t[1];
        }
    };
    clamp(q);
    let mut r = DVector::zeros(m);
    residual(ws, q, &mut r);
    let mut cost = r.norm_squared();
    let mut mu = 1e-3;
    let mut cols = vec![Vec2::<f64>::zero(); n];
    let mut trial = q.to_vec();
    let mut rt = DVector::zeros(m);
    for _ in 0..500 {
        if cost < 1e-24 {
            break;
        }
        let mut jac = DMatrix::zeros(m, free.len());
        for (i, &(c, _)) in targets.iter().enumerate() {
            let ct = &model.contacts[c];
            let p = ws.point(Some(ct.body), ct.point);
            ws.point_jacobian(model, Some(ct.body), p, &mut cols);
            for (a, &j) in free.iter().enumerate() {
                jac[(2 * i, a)] = cols[j].x;
                jac[(2 * i + 1, a)] = cols[j].z;
            }
        }
        let g = jac.transpose() * &r;
        let mut accepted = false;
        while mu < 1e12 {
            let mut h = jac.transpose() * &jac;
            for a in 0..free.len() {
                h[(a, a)] += mu;
            }
            let Some(step) = h.cholesky().map(|c| c.solve(&(-&g))) else {
                mu *= 10.0;
                continue;
            };
            trial.copy_from_slice(q);
            for (a, &j) in free.iter().enumerate() {
                trial[j] += step[a];
            }
            clamp(&mut trial);
            residual(ws, &trial, &mut rt);
            let c = rt.norm_squared();
            if c < cost {
                q.copy_from_slice(&trial);
                std::mem::swap(&mut r, &mut rt);
                cost = c;
                mu = (mu / 3.0).max(1e-12);
                accepted = true;
                break;
            }
            mu *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    ws.update(model, q);
}
