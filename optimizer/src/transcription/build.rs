//! From a task to a block-structured MPCC: variables per knot, the backward-Euler dynamics,
//! the contact and joint-limit complementarity constraints, costs, bounds and the guess.

use super::residuals::*;
use super::task::{LoadedTask, PerturbSpec, Quantity, TaskError};
use crate::builder::{ProgramBuilder, VarBlock};
use rand_chacha::rand_core::{RngCore, SeedableRng};
use std::sync::Arc;

/// The decision variables of one knot.
#[derive(Clone, Debug)]
pub struct KnotVars {
    pub q: VarBlock,
    pub v: VarBlock,
    /// Knots 1..N-1: inputs, forces `[lambda_z, lambda_x+, lambda_x-, gamma]` (each one per
    /// contact; the forces scaled by `fscale`, gamma a speed, unscaled) and joint-limit
    /// impulses (scaled by `fscale`).
    pub u: Option<VarBlock>,
    pub contact: Option<VarBlock>,
    pub limits: Option<VarBlock>,
    /// Positive and negative actuator power (cost of transport only).
    pub power: Option<VarBlock>,
    /// Clutch engagements, one per clutch of the model (eqs. 41-42), at every knot.
    pub clutch: Option<VarBlock>,
}

/// The transcribed problem: the builder plus where every variable lives.
pub struct Transcription {
    pub builder: ProgramBuilder,
    pub knots: Vec<KnotVars>,
    /// The variable time step(s), if any: one, or one per interval (eq. 35).
    pub h_var: Option<VarBlock>,
    /// The fixed time step, if any.
    pub h_fixed: Option<f64>,
    /// Force scaling: lambda = fscale * variable.
    pub fscale: f64,
    /// One step variable per interval (eq. 35).
    pub per_step: bool,
    pub limits_as_complementarity: bool,
    pub model: Arc<robots::Model>,
}

impl Transcription {
    /// Transcribe a loaded task (paper section 3).
    pub fn new(lt: &LoadedTask) -> Result<Transcription, TaskError> {
        let t = &lt.task;
        let model = Arc::new(lt.model.clone());
        let m = &*model;
        let (n, nu, nc, nl) = (m.dof(), m.n_inputs(), m.n_contacts(), m.n_limits());
        let big_n = t.knots;
        let ncl = m.clutches.len();
        let clutch_spec = t.clutch.clone().unwrap_or_default();
        let limits_c = t.joint_limits.as_deref() != Some("bounds") && nl > 0;
        // Forces of the order of the robot's weight shared by its contacts are O(1) variables.
        let fscale = (m.total_mass() * m.gravity.max(1.0) / nc.max(1) as f64).max(1e-3);
        let mut b = ProgramBuilder::new();
        let names = Names::of(m);
        let (h_fixed, h_var) = match (t.time.h, t.time.duration) {
            (Some(h), _) => (Some(h), None),
            (None, Some([lo, hi])) => {
                let count = if t.time.per_step { big_n - 1 } else { 1 };
                let hv = b.add_variables("h", count);
                let steps = (big_n - 1) as f64;
                let d0 = t
                    .time
                    .duration_guess
                    .unwrap_or(0.5 * (lo + hi))
                    .clamp(lo, hi);
                if t.time.per_step {
                    // Each step may stretch or shrink by 2x around the mean; the total is bounded below.
                    b.set_bounds(hv, 0.5 * lo / steps, 2.0 * hi / steps);
                    let id = b.add_linear_constraint(&[hv], &vec![1.0; count], &[lo], &[hi]);
                    b.name_constraint_rows(id, |_| "duration: the sum of the steps".into());
                } else {
                    b.set_bounds(hv, lo / steps, hi / steps);
                }
                b.set_initial(hv, &vec![d0 / steps; count]);
                (None, Some(hv))
            }
            _ => unreachable!("checked by the task loader"),
        };
        let mut knots = Vec::with_capacity(big_n);
        for k in 0..big_n {
            let q = b.add_variables(&format!("q[{k}]"), n);
            let v = b.add_variables(&format!("v[{k}]"), n);
            let (mut u, mut contact, mut limits) = (None, None, None);
            if k > 0 {
                let ub = b.add_variables(&format!("u[{k}]"), nu);
                if t.effort_limits.unwrap_or(true) {
                    let lim: Vec<f64> = m
                        .actuators
                        .iter()
                        .map(|a| a.effort_limit.unwrap_or(f64::INFINITY))
                        .collect();
                    let neg: Vec<f64> = lim.iter().map(|x| -x).collect();
                    b.set_bounds_vec(ub, &neg, &lim);
                }
                u = Some(ub);
                let cb = b.add_variables(&format!("contact[{k}]"), 4 * nc);
                b.set_bounds(cb, 0.0, f64::INFINITY);
                contact = Some(cb);
                if limits_c {
                    let lb = b.add_variables(&format!("limits[{k}]"), nl);
                    b.set_bounds(lb, 0.0, f64::INFINITY);
                    limits = Some(lb);
                }
            }
            let power = if k > 0 && t.cost.transport.is_some() && nu > 0 {
                let pb = b.add_variables(&format!("power[{k}]"), 2 * nu);
                b.set_bounds(pb, 0.0, f64::INFINITY);
                Some(pb)
            } else {
                None
            };
            let clutch = if ncl > 0 {
                let cb = b.add_variables(&format!("clutch[{k}]"), ncl);
                let fixed = match k {
                    0 => clutch_spec.initial.as_ref(),
                    _ if k == big_n - 1 => clutch_spec.goal.as_ref(),
                    _ => None,
                };
                match fixed {
                    Some(c) => b.set_bounds_vec(cb, c, c),
                    None => b.set_bounds(cb, 0.0, 1.0),
                }
                b.set_initial(cb, &vec![clutch_spec.guess.unwrap_or(0.0); ncl]);
                Some(cb)
            } else {
                None
            };
            knots.push(KnotVars {
                q,
                v,
                u,
                contact,
                limits,
                power,
                clutch,
            });
        }
        let per_step = t.time.per_step && h_var.is_some();
        // The step variable of interval k (between knots k and k+1), if h is a variable.
        let h_of = |k: usize| -> Vec<VarBlock> {
            h_var
                .map(|h| vec![if per_step { h.at(k) } else { h.at(0) }])
                .unwrap_or_default()
        };
        if per_step {
            // Eq. 35: h_2j-1 + h_2j = h_2j+1 + h_2j+2 (0-based pairs (2j, 2j+1) and (2j+2, 2j+3)).
            let hv = h_var.unwrap();
            let mut j = 0;
            while 2 * j + 3 < big_n - 1 {
                let id = b.add_linear_constraint(
                    &[hv.slice(2 * j..2 * j + 4)],
                    &[1.0, 1.0, -1.0, -1.0],
                    &[0.0],
                    &[0.0],
                );
                let first = 2 * j;
                b.name_constraint_rows(id, move |_| {
                    format!(
                        "step pairs (eq. 35): intervals {first}, {} against {}, {}",
                        first + 1,
                        first + 2,
                        first + 3
                    )
                });
                j += 1;
            }
        }
        // Dynamics, eq. 7; with `solver.dynamics_scaling = "inertia"` each light row is
        // divided by H_ii at the initial configuration (the given coordinates of `initial.q`,
        // zero for the rest).
        let inertia_scaling = t.solver.as_ref().and_then(|s| s.dynamics_scaling)
            == Some(super::task::DynamicsScaling::Inertia);
        let row_scale = if inertia_scaling {
            let q_ref: Vec<f64> = lt
                .resolve_state("initial.q", &t.initial.q)?
                .iter()
                .map(|x| x.unwrap_or(0.0))
                .collect();
            dynamics_row_scale(m, &q_ref)
        } else {
            vec![1.0; n]
        };
        for k in 0..big_n - 1 {
            let (a, c) = (&knots[k], &knots[k + 1]);
            let mut blocks = vec![a.q, c.q, c.v];
            blocks.extend(h_of(k));
            let id = b.add_named_constraint(
                &format!("kinematics[{k}]"),
                &blocks,
                Kinematics { n, h: h_fixed },
                &vec![0.0; n],
                &vec![0.0; n],
            );
            b.name_constraint_rows(
                id,
                names.each(&names.coordinates, interval("kinematics", k)),
            );
            let mut blocks = vec![a.v, c.q, c.v, c.u.unwrap(), c.contact.unwrap()];
            if let Some(l) = c.limits {
                blocks.push(l);
            }
            blocks.extend(c.clutch);
            blocks.extend(h_of(k));
            let id = b.add_named_constraint(
                &format!("dynamics[{k}]"),
                &blocks,
                Dynamics {
                    model: model.clone(),
                    h: h_fixed,
                    fscale,
                    limits: limits_c,
                    clutches: ncl > 0,
                    row_scale: row_scale.clone(),
                },
                &vec![0.0; n],
                &vec![0.0; n],
            );
            b.name_constraint_rows(id, names.each(&names.coordinates, interval("dynamics", k)));
        }
        // Clutches: binary engagement (eq. 41) as the pair 0 <= c _|_ 1 - c >= 0, and a switch
        // only with the clutched springs at rest (eq. 42).
        let clutched: Vec<(usize, usize)> = m
            .elements
            .iter()
            .enumerate()
            .filter_map(|(e, el)| el.clutch.map(|c| (e, c)))
            .collect();
        for (k, kv) in knots.iter().enumerate() {
            let Some(c) = kv.clutch else { continue };
            let id = b.add_named_complementarity(
                &format!("clutch[{k}] c _|_ 1 - c"),
                &[c],
                Identity { n: ncl },
                &[c],
                OneMinus { n: ncl },
            );
            let what = format!("clutch c _|_ 1 - c at knot {k}");
            b.name_pair_rows(id, names.each(&names.clutches, what));
            if k + 1 < big_n && !clutched.is_empty() {
                let next = &knots[k + 1];
                let id = b.add_named_constraint(
                    &format!("clutch[{k}] switch at rest"),
                    &[next.q, c, next.clutch.expect("every knot has clutches")],
                    ClutchNeutral {
                        model: model.clone(),
                        elements: clutched.clone(),
                    },
                    &vec![0.0; clutched.len()],
                    &vec![0.0; clutched.len()],
                );
                let els: Arc<[String]> = clutched
                    .iter()
                    .map(|&(e, _)| m.elements[e].name.clone())
                    .collect();
                let what = interval("clutch switch at rest", k);
                b.name_constraint_rows(id, names.each(&els, what));
            }
        }
        // Contact and limit complementarity, eqs. 8-16 (and 17-19), at knots 1..N-1.
        let mu: Vec<f64> = m.contacts.iter().map(|c| c.mu).collect();
        for (k, kv) in knots.iter().enumerate().skip(1) {
            let cb = kv.contact.unwrap();
            if nc > 0 {
                let lz = cb.slice(0..nc);
                let lp = cb.slice(nc..2 * nc);
                let lm = cb.slice(2 * nc..3 * nc);
                let g = cb.slice(3 * nc..4 * nc);
                let id = b.add_named_complementarity(
                    &format!("contact[{k}] phi _|_ lambda_z"),
                    &[kv.q],
                    Phi {
                        model: model.clone(),
                        contacts: vec![],
                        scale: 1.0,
                    },
                    &[lz],
                    Identity { n: nc },
                );
                let what = format!("contact phi _|_ lambda_z at knot {k}");
                b.name_pair_rows(id, names.each(&names.contacts, what));
                let id = b.add_named_complementarity(
                    &format!("contact[{k}] gamma + psi _|_ lambda_x+"),
                    &[kv.q, kv.v, g],
                    GammaPsi {
                        model: model.clone(),
                        sign: 1.0,
                    },
                    &[lp],
                    Identity { n: nc },
                );
                let what = format!("contact gamma + psi _|_ lambda_x+ at knot {k}");
                b.name_pair_rows(id, names.each(&names.contacts, what));
                let id = b.add_named_complementarity(
                    &format!("contact[{k}] gamma - psi _|_ lambda_x-"),
                    &[kv.q, kv.v, g],
                    GammaPsi {
                        model: model.clone(),
                        sign: -1.0,
                    },
                    &[lm],
                    Identity { n: nc },
                );
                let what = format!("contact gamma - psi _|_ lambda_x- at knot {k}");
                b.name_pair_rows(id, names.each(&names.contacts, what));
                let id = b.add_named_complementarity(
                    &format!("contact[{k}] cone _|_ gamma"),
                    &[lz, lp, lm],
                    Cone { mu: mu.clone() },
                    &[g],
                    Identity { n: nc },
                );
                let what = format!("contact cone _|_ gamma at knot {k}");
                b.name_pair_rows(id, names.each(&names.contacts, what));
            }
            if let Some(l) = kv.limits {
                let id = b.add_named_complementarity(
                    &format!("limits[{k}] phi _|_ lambda"),
                    &[kv.q],
                    LimitPhi {
                        model: model.clone(),
                    },
                    &[l],
                    Identity { n: nl },
                );
                let what = format!("joint limit phi _|_ lambda at knot {k}");
                b.name_pair_rows(id, names.each(&names.limits, what));
            }
        }
        // Knot 0 has no impulses; when `initial.q` leaves a coordinate free, its start must
        // still be outside every surface and within the joint limits.
        if lt
            .resolve_state("initial.q", &t.initial.q)?
            .iter()
            .any(|q| q.is_none())
        {
            if nc > 0 {
                let r = Phi {
                    model: model.clone(),
                    contacts: vec![],
                    scale: 1.0,
                };
                let id = b.add_named_constraint(
                    "contact[0] phi",
                    &[knots[0].q],
                    r,
                    &vec![0.0; nc],
                    &vec![f64::INFINITY; nc],
                );
                b.name_constraint_rows(id, names.each(&names.contacts, "phi at knot 0".into()));
            }
            if limits_c {
                let r = LimitPhi {
                    model: model.clone(),
                };
                let id = b.add_named_constraint(
                    "limits[0] phi",
                    &[knots[0].q],
                    r,
                    &vec![0.0; nl],
                    &vec![f64::INFINITY; nl],
                );
                let what = "joint limit phi at knot 0".to_string();
                b.name_constraint_rows(id, names.each(&names.limits, what));
            }
        }
        // Power split for the cost of transport (eq. 37).
        for (k, kv) in knots.iter().enumerate().skip(1) {
            if let Some(p) = kv.power {
                let id = b.add_named_constraint(
                    "power",
                    &[kv.u.unwrap(), kv.v, p],
                    PowerSplit {
                        model: model.clone(),
                    },
                    &vec![0.0; nu],
                    &vec![0.0; nu],
                );
                let what = format!("power split at knot {k}");
                b.name_constraint_rows(id, names.each(&names.actuators, what));
            }
        }
        names.name_blocks(&mut b, &knots, h_var, per_step);
        let tr = Transcription {
            builder: b,
            knots,
            h_var,
            h_fixed,
            per_step,
            fscale,
            limits_as_complementarity: limits_c,
            model: model.clone(),
        };
        let mut tr = tr;
        tr.add_costs(lt)?;
        tr.add_bounds(lt)?;
        Ok(tr)
    }

    fn add_costs(&mut self, lt: &LoadedTask) -> Result<(), TaskError> {
        let t = &lt.task;
        let m = &*self.model;
        let (nu, nc) = (m.n_inputs(), m.n_contacts());
        let c = &t.cost;
        let w_in = c.input_weights.clone().unwrap_or_else(|| vec![1.0; nu]);
        for k in 1..self.knots.len() {
            let kv = self.knots[k].clone();
            let hk = self.h_block(k - 1);
            if c.input > 0.0 && nu > 0 {
                let mut blocks = vec![kv.u.unwrap()];
                if c.input_dt {
                    blocks.extend(hk.clone());
                }
                let r = Squares {
                    weights: w_in.clone(),
                    targets: vec![0.0; nu],
                    times_h: c.input_dt,
                    h: self.h_fixed,
                };
                self.builder
                    .add_weighted_cost(&format!("input[{k}]"), &blocks, r, c.input);
            }
            if c.friction > 0.0 && nc > 0 {
                let cb = kv.contact.unwrap();
                let s2 = self.fscale * self.fscale;
                let mut weights = vec![s2; 2 * nc];
                weights.extend(vec![1.0; nc]);
                let r = Squares {
                    weights,
                    targets: vec![0.0; 3 * nc],
                    times_h: false,
                    h: None,
                };
                self.builder.add_weighted_cost(
                    &format!("friction[{k}]"),
                    &[cb.slice(nc..4 * nc)],
                    r,
                    c.friction,
                );
            }
        }
        for (i, tr) in c.track.iter().enumerate() {
            let what = lt.track_quantity(i)?;
            let first = if tr.final_only {
                self.knots.len() - 1
            } else {
                1
            };
            for k in first..self.knots.len() {
                let kv = &self.knots[k];
                // Forces are variables scaled by fscale: (f s - T)^2 = s^2 (f - T / s)^2.
                let (var, scale) = match what {
                    Quantity::Position(j) => (kv.q.at(j), 1.0),
                    Quantity::Velocity(j) => (kv.v.at(j), 1.0),
                    Quantity::Input(a) => (kv.u.expect("inputs at knots 1..N-1").at(a), 1.0),
                    Quantity::NormalForce(c) => (
                        kv.contact.expect("forces at knots 1..N-1").at(c),
                        self.fscale,
                    ),
                };
                let r = Squares {
                    weights: vec![scale * scale],
                    targets: vec![tr.target / scale],
                    times_h: false,
                    h: None,
                };
                self.builder
                    .add_weighted_cost(&format!("track[{i}][{k}]"), &[var], r, tr.weight);
            }
        }
        if c.time > 0.0 {
            if let Some(h) = self.h_var {
                let steps = if self.per_step {
                    1.0
                } else {
                    (self.knots.len() - 1) as f64
                };
                self.builder.add_weighted_cost(
                    "time",
                    &[h],
                    WeightedSum {
                        coeffs: vec![steps; h.len],
                        times_h: false,
                        h: None,
                    },
                    c.time,
                );
            }
        }
        if let Some(tp) = &c.transport {
            let mg = m.total_mass() * m.gravity.max(1e-9);
            for k in 1..self.knots.len() {
                let mut blocks = vec![self.knots[k].power.unwrap()];
                blocks.extend(self.h_block(k - 1));
                let r = WeightedSum {
                    coeffs: vec![1.0 / (mg * tp.distance); 2 * nu],
                    times_h: true,
                    h: self.h_fixed,
                };
                self.builder
                    .add_weighted_cost(&format!("transport[{k}]"), &blocks, r, tp.weight);
            }
        }
        Ok(())
    }

    /// The step variable of interval k, if h is a variable.
    pub fn h_block(&self, k: usize) -> Vec<VarBlock> {
        self.h_var
            .map(|h| vec![if self.per_step { h.at(k) } else { h.at(0) }])
            .unwrap_or_default()
    }

    /// The step of interval k at the point x.
    pub fn h_at(&self, x: &[f64], k: usize) -> f64 {
        match (self.h_fixed, self.h_block(k).first()) {
            (Some(h), _) => h,
            (None, Some(b)) => x[b.index(0)],
            (None, None) => unreachable!("h is fixed or a variable"),
        }
    }

    fn add_bounds(&mut self, lt: &LoadedTask) -> Result<(), TaskError> {
        let t = &lt.task;
        let m = &*self.model;
        let n = m.dof();
        let last = self.knots.len() - 1;
        let (mut ql, mut qu): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (
            vec![vec![f64::NEG_INFINITY; n]; last + 1],
            vec![vec![f64::INFINITY; n]; last + 1],
        );
        let (mut vl, mut vu) = (ql.clone(), qu.clone());
        if !self.limits_as_complementarity {
            for k in 0..=last {
                for j in &m.joints {
                    let i = m.coordinate(&j.name).unwrap();
                    if let Some(lo) = j.lower {
                        ql[k][i] = lo;
                    }
                    if let Some(hi) = j.upper {
                        qu[k][i] = hi;
                    }
                }
            }
        }
        let mut input_bounds = Vec::new();
        for (i, bnd) in t.bounds.iter().enumerate() {
            let j = match lt.bound_quantity(i)? {
                Quantity::Position(j) | Quantity::Velocity(j) => j,
                Quantity::Input(a) => {
                    input_bounds.push((i, a));
                    continue;
                }
                Quantity::NormalForce(_) => unreachable!("bounds name no force"),
            };
            let [a, z] = bnd.knots.unwrap_or([0, last]);
            for k in a..=z {
                let (lo, hi) = if bnd.velocity {
                    (&mut vl[k][j], &mut vu[k][j])
                } else {
                    (&mut ql[k][j], &mut qu[k][j])
                };
                if let Some(l) = bnd.lower {
                    *lo = lo.max(l);
                }
                if let Some(u) = bnd.upper {
                    *hi = hi.min(u);
                }
            }
        }
        // A state given at a knot must lie within what the joint limits, the bounds and the
        // states given there before allow: a conflict is an error, not an override.
        let mut fix = |key: &str, k: usize, q: Vec<Option<f64>>, v: Vec<Option<f64>>| {
            for (what, vals, lo, hi) in [
                ("q", q, &mut ql[k], &mut qu[k]),
                ("v", v, &mut vl[k], &mut vu[k]),
            ] {
                for i in 0..n {
                    let Some(x) = vals[i] else { continue };
                    let slack = 1e-12 * (1.0 + x.abs());
                    if x < lo[i] - slack || x > hi[i] + slack {
                        return Err(lt.invalid(
                            &format!("{key}.{what}"),
                            format!(
                                "'{}' = {x} at knot {k} is outside [{}, {}], which the joint \
                                 limits, the bounds or a state given before allow there",
                                m.joints[i].name, lo[i], hi[i]
                            ),
                        ));
                    }
                    lo[i] = x;
                    hi[i] = x;
                }
            }
            Ok(())
        };
        fix(
            "initial",
            0,
            lt.resolve_state("initial.q", &t.initial.q)?,
            lt.resolve_state("initial.v", &t.initial.v)?,
        )?;
        fix(
            "final",
            last,
            lt.resolve_state("final.q", &t.goal.q)?,
            lt.resolve_state("final.v", &t.goal.v)?,
        )?;
        for (i, w) in t.waypoints.iter().enumerate().filter(|(_, w)| w.constrain) {
            fix(
                &format!("waypoint[{i}]"),
                w.knot,
                lt.resolve_state(&format!("waypoint[{i}].q"), &w.q)?,
                lt.resolve_state(&format!("waypoint[{i}].v"), &w.v)?,
            )?;
        }
        for k in 0..=last {
            for i in 0..n {
                if ql[k][i] > qu[k][i] || vl[k][i] > vu[k][i] {
                    return Err(lt.invalid(
                        "bound",
                        format!("the bounds on '{}' at knot {k} are empty", m.joints[i].name),
                    ));
                }
            }
            self.builder.set_bounds_vec(self.knots[k].q, &ql[k], &qu[k]);
            self.builder.set_bounds_vec(self.knots[k].v, &vl[k], &vu[k]);
        }
        for (i, a) in input_bounds {
            let bnd = &t.bounds[i];
            let [k0, k1] = bnd.knots.unwrap_or([1, last]);
            for k in k0..=k1 {
                let blk = self.knots[k].u.expect("inputs at knots 1..N-1").at(a);
                let (xl, xu) = self.builder.bounds();
                let (lo, hi) = (xl[blk.start], xu[blk.start]);
                let (lo, hi) = (
                    lo.max(bnd.lower.unwrap_or(lo)),
                    hi.min(bnd.upper.unwrap_or(hi)),
                );
                if lo > hi {
                    return Err(lt.invalid(
                        &format!("bound[{i}]"),
                        format!(
                            "the input's bounds at knot {k} are empty (with its effort limit \
                             and any other bound on it)"
                        ),
                    ));
                }
                self.builder.set_bounds(blk, lo, hi);
            }
        }
        for (i, f) in t.forces.iter().enumerate() {
            let c = lt.contact(&format!("force[{i}]"), &f.contact)?;
            for k in f.knots[0]..=f.knots[1] {
                let blk = self.knots[k].contact.unwrap().at(c);
                self.builder.set_bounds(
                    blk,
                    f.min.unwrap_or(0.0).max(0.0) / self.fscale,
                    f.max.unwrap_or(f64::INFINITY) / self.fscale,
                );
            }
        }
        for (i, cl) in t.clearances.iter().enumerate() {
            let c = lt.contact(&format!("clearance[{i}]"), &cl.contact)?;
            for k in cl.knots[0]..=cl.knots[1] {
                let r = Phi {
                    model: self.model.clone(),
                    contacts: vec![c],
                    scale: 1.0,
                };
                let id = self.builder.add_named_constraint(
                    &format!("clearance[{i}][{k}]"),
                    &[self.knots[k].q],
                    r,
                    &[cl.min],
                    &[f64::INFINITY],
                );
                let what = format!("clearance[{i}] at knot {k}, contact {}", cl.contact);
                self.builder.name_constraint_rows(id, move |_| what.clone());
            }
        }
        for (i, r) in t.regions.iter().enumerate() {
            let c = lt.contact(&format!("region[{i}]"), &r.contact)?;
            for k in r.knots[0]..=r.knots[1] {
                let res = ContactX {
                    model: self.model.clone(),
                    contact: c,
                };
                let id = self.builder.add_named_constraint(
                    &format!("region[{i}][{k}]"),
                    &[self.knots[k].q],
                    res,
                    &[r.x[0]],
                    &[r.x[1]],
                );
                let what = format!("region[{i}] at knot {k}, contact {}", r.contact);
                self.builder.name_constraint_rows(id, move |_| what.clone());
            }
        }
        if let Some(p) = &t.periodic {
            // q_N-1[i] - q_0[map(i)] = 0 and the same for v (eq. 39); free coordinates exempt.
            let (map, free) = p
                .symmetry()
                .coordinate_map(&self.model)
                .map_err(|m| lt.invalid("periodic", m))?;
            let (first, lastk) = (self.knots[0].clone(), self.knots[last].clone());
            let coords = self.model.coordinates();
            for (what, blk0, blk1) in [("q", first.q, lastk.q), ("v", first.v, lastk.v)] {
                for i in 0..n {
                    if blk0 == first.q && free.contains(&i) {
                        continue;
                    }
                    let id = self.builder.add_linear_constraint(
                        &[blk1.at(i), blk0.at(map[i])],
                        &[1.0, -1.0],
                        &[0.0],
                        &[0.0],
                    );
                    let label = format!(
                        "periodic (eq. 39): {what} {} at the last knot against {} at the first",
                        coords[i], coords[map[i]]
                    );
                    self.builder.name_constraint(id, label);
                }
            }
            if let Some(s) = &p.stride {
                let i = lt.coordinate("periodic.stride", &s.coordinate)?;
                // Eq. 40: x_N >= x_1 + d_min.
                let id = self.builder.add_linear_constraint(
                    &[lastk.q.at(i), first.q.at(i)],
                    &[1.0, -1.0],
                    &[s.min],
                    &[f64::INFINITY],
                );
                let label = format!("stride (eq. 40): {}", s.coordinate);
                self.builder.name_constraint(id, label);
            }
            if let Some(s) = &p.speed {
                let i = lt.coordinate("periodic.speed", &s.coordinate)?;
                // x_N - x_1 - min T >= 0, T the sum of the steps.
                let (mut vars, mut coefs) = (vec![lastk.q.at(i), first.q.at(i)], vec![1.0, -1.0]);
                let mut lower = 0.0;
                match (self.h_var, self.per_step) {
                    (Some(hv), true) => {
                        vars.push(hv);
                        coefs.extend(std::iter::repeat_n(-s.min, hv.len));
                    }
                    (Some(hv), false) => {
                        vars.push(hv);
                        coefs.push(-s.min * last as f64);
                    }
                    (None, _) => lower = s.min * last as f64 * self.h_fixed.unwrap_or(0.0),
                }
                let id =
                    self.builder
                        .add_linear_constraint(&vars, &coefs, &[lower], &[f64::INFINITY]);
                let label = format!("mean speed: {}", s.coordinate);
                self.builder.name_constraint(id, label);
            }
        }
        Ok(())
    }

    /// Set the initial guess: linear interpolation of q through the start, the waypoints and
    /// the goal (unspecified coordinates from the start, else the model's home), v zero or
    /// finite differences, inputs and forces zero.
    pub fn set_interpolated_guess(&mut self, lt: &LoadedTask) -> Result<(), TaskError> {
        let t = &lt.task;
        let m = &*self.model;
        let n = m.dof();
        let last = self.knots.len() - 1;
        let home = m.home();
        let start = lt.resolve_state("initial.q", &t.initial.q)?;
        let q0: Vec<f64> = (0..n).map(|i| start[i].unwrap_or(home[i])).collect();
        let goal = lt.resolve_state("final.q", &t.goal.q)?;
        let mut anchors: Vec<(usize, Vec<f64>)> = vec![(0, q0.clone())];
        let mut wps: Vec<(usize, Vec<Option<f64>>)> = Vec::new();
        for (i, w) in t.waypoints.iter().enumerate() {
            if w.guess {
                wps.push((w.knot, lt.resolve_state(&format!("waypoint[{i}].q"), &w.q)?));
            }
        }
        wps.sort_by_key(|w| w.0);
        let mut prev = q0;
        for (k, w) in wps {
            let q: Vec<f64> = (0..n).map(|i| w[i].unwrap_or(prev[i])).collect();
            anchors.push((k, q.clone()));
            prev = q;
        }
        let qn: Vec<f64> = (0..n).map(|i| goal[i].unwrap_or(prev[i])).collect();
        match anchors.last_mut() {
            // A waypoint at the last knot: the goal's given coordinates take precedence.
            Some(a) if a.0 == last => {
                for i in 0..n {
                    if let Some(g) = goal[i] {
                        a.1[i] = g;
                    }
                }
            }
            _ => anchors.push((last, qn)),
        }
        let mut qs = vec![vec![0.0; n]; last + 1];
        for w in anchors.windows(2) {
            let ((ka, qa), (kb, qb)) = (&w[0], &w[1]);
            for k in *ka..=*kb {
                let s = if kb > ka {
                    (k - ka) as f64 / (kb - ka) as f64
                } else {
                    0.0
                };
                qs[k] = (0..n).map(|i| qa[i] + s * (qb[i] - qa[i])).collect();
            }
        }
        let h = self.h_at(self.builder.initial_guess(), 0);
        for k in 0..=last {
            self.builder.set_initial(self.knots[k].q, &qs[k]);
            let v: Vec<f64> = if t.guess.velocities == "differences" && k > 0 {
                (0..n).map(|i| (qs[k][i] - qs[k - 1][i]) / h).collect()
            } else {
                vec![0.0; n]
            };
            self.builder.set_initial(self.knots[k].v, &v);
        }
        Ok(())
    }

    /// Set the guess from the task's `[guess.gait]` sketch ([`super::gait::sketch`]): the
    /// knots' configurations by inverse kinematics, velocities their finite differences over
    /// the step guess (the first knot's equal to the second's), inputs and forces zero.
    pub fn set_gait_guess(&mut self, lt: &LoadedTask) -> Result<(), TaskError> {
        let g = lt
            .task
            .guess
            .gait
            .as_ref()
            .expect("checked: kind gait has a gait");
        let qs = super::gait::sketch(&self.model, g, self.knots.len())
            .map_err(|m| lt.invalid("guess.gait", m))?;
        let x0 = self.builder.initial_guess().to_vec();
        let n = self.model.dof();
        for k in 0..qs.len() {
            self.builder.set_initial(self.knots[k].q, &qs[k]);
            let (a, b) = if k == 0 { (0, 1) } else { (k - 1, k) };
            let h = self.h_at(&x0, a);
            let v: Vec<f64> = (0..n).map(|i| (qs[b][i] - qs[a][i]) / h).collect();
            self.builder.set_initial(self.knots[k].v, &v);
        }
        Ok(())
    }

    /// Perturb the guess of the interior knots (`[guess.perturb]`, [`PerturbSpec`]): offsets
    /// uniform in `[-q, q]` on positions and `[-v, v]` on velocities, from a ChaCha8 stream
    /// seeded by `seed`, then clipped to the variable bounds.
    pub fn perturb_guess(&mut self, p: &PerturbSpec) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
        let x = self.builder.initial_guess().to_vec();
        let (lo, hi) = self.builder.bounds();
        let (lo, hi) = (lo.to_vec(), hi.to_vec());
        for k in 1..self.knots.len() - 1 {
            for (block, scale) in [(self.knots[k].q, p.q), (self.knots[k].v, p.v)] {
                let values: Vec<f64> = block
                    .range()
                    .map(|j| {
                        // 53 random bits to a uniform in [-1, 1).
                        let unit = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                        (x[j] + scale * (2.0 * unit - 1.0)).max(lo[j]).min(hi[j])
                    })
                    .collect();
                self.builder.set_initial(block, &values);
            }
        }
    }

    /// Set the guess from a trajectory: q and v per sample, u optionally per step (the input
    /// of the step ending at sample i + 1), and the sample times `t` if known. The file's time
    /// span is mapped onto the task's knot times (those of the current step guess) and every
    /// row is interpolated linearly in time; without `t` the samples are taken as uniform.
    /// When the two spans differ, v is scaled by their ratio so that it stays the time
    /// derivative of the stretched path.
    pub fn set_trajectory_guess(
        &mut self,
        q: &[Vec<f64>],
        v: &[Vec<f64>],
        u: Option<&[Vec<f64>]>,
        t: Option<&[f64]>,
    ) -> Result<(), String> {
        let n = self.model.dof();
        let nk = self.knots.len();
        if q.is_empty() || q.len() != v.len() {
            return Err(format!(
                "the guess needs q and v with as many rows ({} and {})",
                q.len(),
                v.len()
            ));
        }
        for (key, rows) in [("q", q), ("v", v)] {
            if let Some(k) = rows.iter().position(|r| r.len() != n) {
                return Err(format!(
                    "'{key}'[{k}] has {} values; the model has {n} coordinates",
                    rows[k].len()
                ));
            }
        }
        if let Some(us) = u {
            let nu = self.model.n_inputs();
            if let Some(k) = us.iter().position(|r| r.len() != nu) {
                return Err(format!(
                    "'u'[{k}] has {} values; the model has {nu} inputs",
                    us[k].len()
                ));
            }
        }
        let src_times = match t {
            Some(t) => sample_times(t, q.len())?,
            None => uniform(q.len()),
        };
        let x0 = self.builder.initial_guess().to_vec();
        let steps: Vec<f64> = (0..nk - 1).map(|k| self.h_at(&x0, k)).collect();
        let task_span: f64 = steps.iter().sum();
        let mut knot_times = vec![0.0; nk];
        for k in 1..nk {
            knot_times[k] = knot_times[k - 1] + steps[k - 1] / task_span;
        }
        // Velocities of a path stretched from the file's span to the task's.
        let v_scale = match t {
            Some(t) if t.len() >= 2 && task_span > 0.0 => (t[t.len() - 1] - t[0]) / task_span,
            _ => 1.0,
        };
        for k in 0..nk {
            let qk = interpolate(q, &src_times, knot_times[k]);
            let vk: Vec<f64> = interpolate(v, &src_times, knot_times[k])
                .iter()
                .map(|x| x * v_scale)
                .collect();
            self.builder.set_initial(self.knots[k].q, &qk);
            self.builder.set_initial(self.knots[k].v, &vk);
            if let (Some(us), Some(ub)) = (u, self.knots[k].u) {
                if k >= 1 && !us.is_empty() {
                    // Row i is the input of the step that ends at sample i + 1.
                    let u_times = if us.len() + 1 == q.len() {
                        src_times[1..].to_vec()
                    } else {
                        uniform(us.len())
                    };
                    let uk = interpolate(us, &u_times, knot_times[k]);
                    if uk.len() == ub.len {
                        self.builder.set_initial(ub, &uk);
                    }
                }
            }
        }
        Ok(())
    }
}

/// `count` times spread evenly over [0, 1].
fn uniform(count: usize) -> Vec<f64> {
    (0..count)
        .map(|i| i as f64 / (count - 1).max(1) as f64)
        .collect()
}

/// The sample times `t` mapped onto [0, 1]: one per sample, finite and increasing.
fn sample_times(t: &[f64], count: usize) -> Result<Vec<f64>, String> {
    if t.len() != count {
        return Err(format!(
            "'t' has {} times for {count} samples of q",
            t.len()
        ));
    }
    if let Some(i) = (0..t.len()).find(|&i| !t[i].is_finite() || (i > 0 && t[i] <= t[i - 1])) {
        return Err(format!(
            "'t' must be finite and increasing; t[{i}] = {} is not",
            t[i]
        ));
    }
    let (t0, span) = (t[0], t[count - 1] - t[0]);
    Ok(t.iter()
        .map(|x| if span > 0.0 { (x - t0) / span } else { 0.0 })
        .collect())
}

/// The rows `src` at the times `at` (increasing, in [0, 1]), linearly interpolated at `s`;
/// a sample within 1e-12 of `s` is returned exactly.
fn interpolate(src: &[Vec<f64>], at: &[f64], s: f64) -> Vec<f64> {
    let b = at.partition_point(|&x| x < s).min(src.len() - 1);
    if (at[b] - s).abs() <= 1e-12 || b == 0 {
        return src[b].clone();
    }
    let a = b - 1;
    if (s - at[a]).abs() <= 1e-12 {
        return src[a].clone();
    }
    let frac = ((s - at[a]) / (at[b] - at[a])).clamp(0.0, 1.0);
    src[a]
        .iter()
        .zip(&src[b])
        .map(|(x, y)| x + frac * (y - x))
        .collect()
}

/// `max(1, 1 / H_ii(q))` per coordinate: rows of light coordinates are scaled up to velocity
/// units; no row is scaled down, so a scaled residual below a tolerance bounds the force one.
fn dynamics_row_scale(m: &robots::Model, q: &[f64]) -> Vec<f64> {
    let n = m.dof();
    let mut ws = robots::kinematics::Workspace::<f64>::new(m);
    ws.update(m, q);
    let mut h = nalgebra::DMatrix::<f64>::zeros(n, n);
    robots::dynamics::mass_matrix(m, &mut ws, &mut h);
    (0..n)
        .map(|i| {
            if h[(i, i)] > 1e-12 {
                (1.0 / h[(i, i)]).max(1.0)
            } else {
                1.0
            }
        })
        .collect()
}

/// `"{what} of interval {k} (knot {k} to {k+1})"`.
fn interval(what: &str, k: usize) -> String {
    format!("{what} of interval {k} (knot {k} to {})", k + 1)
}

/// The model's names that the transcription's rows are named with in messages
/// ([`ProgramBuilder::worst_violations`]): `kinematics of interval 30 (knot 30 to 31), x`.
struct Names {
    coordinates: Arc<[String]>,
    actuators: Arc<[String]>,
    contacts: Arc<[String]>,
    /// `"JOINT lower"` / `"JOINT upper"`.
    limits: Arc<[String]>,
    clutches: Arc<[String]>,
}

impl Names {
    fn of(m: &robots::Model) -> Names {
        Names {
            coordinates: m.coordinates().iter().map(|s| s.to_string()).collect(),
            actuators: m.actuators.iter().map(|a| a.name.clone()).collect(),
            contacts: m.contacts.iter().map(|c| c.name.clone()).collect(),
            limits: m
                .limits
                .iter()
                .map(|l| format!("{} {}", m.joints[l.joint].name, l.side.name()))
                .collect(),
            clutches: m.clutches.clone().into(),
        }
    }

    /// Element `i` is `"{what}, {list[i]}"`.
    fn each(
        &self,
        list: &Arc<[String]>,
        what: String,
    ) -> impl Fn(usize) -> String + Send + Sync + 'static {
        let list = list.clone();
        move |i| match list.get(i) {
            Some(name) => format!("{what}, {name}"),
            None => format!("{what}, element {i}"),
        }
    }

    /// Names the entries of every variable block: `q at knot 3, x`, `lambda_z at knot 3,
    /// contact c`, and so on.
    fn name_blocks(
        &self,
        b: &mut ProgramBuilder,
        knots: &[KnotVars],
        h_var: Option<VarBlock>,
        per_step: bool,
    ) {
        for (k, kv) in knots.iter().enumerate() {
            b.name_block_entries(kv.q, self.each(&self.coordinates, format!("q at knot {k}")));
            b.name_block_entries(kv.v, self.each(&self.coordinates, format!("v at knot {k}")));
            if let Some(u) = kv.u {
                let what = format!("u at knot {k} (held over interval {})", k - 1);
                b.name_block_entries(u, self.each(&self.actuators, what));
            }
            if let Some(c) = kv.contact {
                let contacts = self.contacts.clone();
                let nc = contacts.len().max(1);
                b.name_block_entries(c, move |i| {
                    let part = ["lambda_z", "lambda_x+", "lambda_x-", "gamma"][(i / nc).min(3)];
                    let name = contacts.get(i % nc).map(String::as_str).unwrap_or("?");
                    format!("{part} at knot {k}, contact {name}")
                });
            }
            if let Some(l) = kv.limits {
                let what = format!("joint-limit impulse at knot {k}");
                b.name_block_entries(l, self.each(&self.limits, what));
            }
            if let Some(p) = kv.power {
                let acts = self.actuators.clone();
                let na = acts.len().max(1);
                b.name_block_entries(p, move |i| {
                    let part = if i < na { "p+" } else { "p-" };
                    let name = acts.get(i % na).map(String::as_str).unwrap_or("?");
                    format!("power {part} at knot {k}, {name}")
                });
            }
            if let Some(c) = kv.clutch {
                b.name_block_entries(c, self.each(&self.clutches, format!("clutch at knot {k}")));
            }
        }
        if let Some(h) = h_var {
            if per_step {
                b.name_block_entries(h, |i| format!("h of interval {i}"));
            } else {
                b.name_block_entries(h, |_| "h (every interval)".to_string());
            }
        }
    }
}
