//! Solving a task and the plan it produces: trajectory, forces, modes, and residuals
//! recomputed from the trajectory with the robot model alone (not the solver's numbers).

use super::build::Transcription;
use super::task::{Convexify, LoadedTask, Strategy, TaskError};
use crate::builder::{ProgramBuilder, VarBlock};
use crate::mpcc::{solve_mpcc_observed, MpccResult, MpccSettings, StageSummary};
use crate::sqp::log::{DurationPass, IterationRecord};
use crate::sqp::IterationObserverBox;
use crate::sqp::SqpStatus;
use robots::residual::{residual, KnotInputs, ResidualWorkspace};
use robots::{ContactMode, LimitMode, ModeTolerances, Model, Workspace};
use serde::{Deserialize, Serialize};

/// Constraint violations of a trajectory, recomputed from `q, v, u, lambda` with the model.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PlanResiduals {
    /// max |H(q1)(v1 - v0) + h (C + G - B u - J' lambda)| and max |q0 - q1 + h v1| (eq. 7).
    pub dynamics: f64,
    /// max |G_i H_i| over all complementarity pairs (eqs. 13-16, 19), forces in N.
    pub complementarity: f64,
    /// max |min(G_i, H_i)| over the same pairs.
    pub complementarity_min: f64,
    /// max(0, -phi) over all knots and contacts (m).
    pub penetration: f64,
    /// max(0, lambda_x+ + lambda_x- - mu lambda_z) and max(0, -lambda), N.
    pub friction_cone: f64,
    /// max(0, -phi_l) over all knots and joint limits.
    pub joint_limits: f64,
    /// Clutches: max |c^2 - c| (eq. 41) and max |(l(q_k+1) - rest)(c_k+1 - c_k)| (eq. 42, m).
    #[serde(default)]
    pub clutch: f64,
}

/// The modes of one interval (as in the simulator's rollouts).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct IntervalModes {
    pub contacts: Vec<ContactMode>,
    pub limits: Vec<LimitMode>,
}

/// A planned trajectory, as written to `plan.json`.
///
/// States are given at the N knots `t[0..N]`; inputs, forces and modes per interval
/// `[t_k, t_k+1]` (N - 1 of them): interval k uses the decision variables of knot k+1, as
/// the backward-Euler dynamics do, so replaying `u[k]` over `[t_k, t_k+1]` from `q[0], v[0]`
/// reproduces the plan.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Plan {
    pub task: String,
    pub model: String,
    /// The model file, when the task named one rather than a built-in model (a replay loads
    /// it from there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_file: Option<String>,
    /// The gravity the plan was made with, when the task overrides the model's
    /// (e.g. `finger_nogravity`); a replay must use the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<f64>,
    /// The friction coefficient of every contact, when the task overrides the model's (`mu`);
    /// a replay must use the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// The terrain, when the task overrides the model's (`[terrain]`); a replay must use the
    /// same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain: Option<robots::Terrain>,
    /// The periodicity the plan was made with (the task's `[periodic]`, eq. 39), which a
    /// replay of several periods repeats (`ctopt validate --periods K`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodic: Option<PlanPeriodic>,
    /// Why the solve stopped (`"optimal"`, `"acceptable"`, `"locally_infeasible"`,
    /// `"iteration_limit"`, `"time_limit"`, `"numerical_failure"`); optimal or acceptable also
    /// when the MPCC's own stationarity certificate holds where the NLP's test failed.
    pub status: SqpStatus,
    pub message: String,
    pub solver: String,
    pub objective: f64,
    pub iterations: usize,
    pub solve_time_s: f64,
    pub qp_time_s: f64,
    /// Seconds spent evaluating functions and derivatives.
    pub eval_time_s: f64,
    /// The time step (the first one when steps vary).
    pub h: f64,
    /// The step of each interval (all equal to `h` unless the task has per-step h, eq. 35).
    #[serde(default)]
    pub dt: Vec<f64>,
    pub t: Vec<f64>,
    pub coordinates: Vec<String>,
    pub contacts: Vec<String>,
    pub q: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    pub u: Vec<Vec<f64>>,
    /// Per interval, per contact: `[normal, tangential]` force (N).
    pub lambda: Vec<Vec<[f64; 2]>>,
    /// Per interval, per joint limit: force (>= 0, into the range).
    pub lambda_l: Vec<Vec<f64>>,
    /// Per interval, per contact: gamma (the sliding speed, eq. 11-12).
    pub gamma: Vec<Vec<f64>>,
    /// Per knot, per clutch of the model: the engagement c in {0, 1} (eqs. 41-42); empty
    /// when the model has no clutches. Interval k's dynamics use knot k+1's.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clutch: Vec<Vec<f64>>,
    pub modes: Vec<IntervalModes>,
    pub residuals: PlanResiduals,
    /// The MPCC stationarity certificate at the returned point (written, not read back).
    #[serde(default, skip_deserializing)]
    pub stationarity: Option<crate::stationarity::Stationarity>,
    /// Per-stage summaries of the eps schedule (written, not read back).
    #[serde(default, skip_deserializing)]
    pub stages: Vec<StageSummary>,
    /// The SQP iteration log of the whole solve: every stage, piece and polish round (and
    /// both solves when the duration is held first), in order, each record tagged with its
    /// phase (written, not read back).
    #[serde(default, skip_deserializing)]
    pub log: Vec<IterationRecord>,
}

/// A plan's periodicity (eq. 39): the last knot's state is the first knot's with the
/// coordinates of each `mirror` pair exchanged, the `free` coordinates' positions excepted
/// (they advance by the stride).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PlanPeriodic {
    /// Pairs of coordinates exchanged by the mirror map (e.g. left and right hip).
    #[serde(default)]
    pub mirror: Vec<[String; 2]>,
    /// Coordinates whose positions are not periodic (e.g. `base_x`).
    #[serde(default)]
    pub free: Vec<String>,
}

impl PlanPeriodic {
    /// The mirror map on `model`'s coordinates (`map[i]`, the coordinate `i` is exchanged
    /// with; `i` itself when unpaired) and the indices of the free coordinates. Errors name an
    /// unknown coordinate, a coordinate paired twice or with itself, and a free coordinate that
    /// is also mirrored.
    pub fn coordinate_map(&self, model: &Model) -> Result<(Vec<usize>, Vec<usize>), String> {
        let index = |name: &str| {
            model.coordinate(name).ok_or_else(|| {
                format!(
                    "no coordinate '{name}' (the model has {})",
                    model.coordinates().join(", ")
                )
            })
        };
        let n = model.dof();
        let mut map: Vec<usize> = (0..n).collect();
        for [a, b] in &self.mirror {
            let (ia, ib) = (index(a)?, index(b)?);
            if ia == ib || map[ia] != ia || map[ib] != ib {
                return Err(format!("the mirror pair ({a}, {b}) repeats a coordinate"));
            }
            (map[ia], map[ib]) = (ib, ia);
        }
        let free = self
            .free
            .iter()
            .map(|f| {
                let i = index(f)?;
                if map[i] != i {
                    return Err(format!("the free coordinate {f} is also mirrored"));
                }
                Ok(i)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok((map, free))
    }
}

/// Solver settings for a task: the defaults, overridden by the task's `[solver]` table.
pub fn settings_for(lt: &LoadedTask) -> MpccSettings {
    let mut s = MpccSettings {
        eps_schedule: vec![1e-2, 1e-4, 1e-6, 0.0],
        ..Default::default()
    };
    // A large initial elastic penalty keeps the first iterations from trading feasibility for
    // objective (measured on brick_pt, brick_blk and hopper; docs/solver.md, penalty_init).
    s.sqp.penalty_init = 1e4;
    if let Some(sp) = &lt.task.solver {
        if let Some(e) = &sp.eps_schedule {
            s.eps_schedule = e.clone();
        }
        if let Some(r) = sp.reformulation {
            s.reformulation = r;
        }
        if let Some(k) = sp.max_iterations {
            s.sqp.max_iter = k;
        }
        if let Some(t) = sp.time_limit {
            s.sqp.time_limit = t;
        }
        if let Some(t) = sp.tolerance {
            s.sqp.tol = t;
        }
        if let Some(pen) = sp.penalty {
            s.sqp.penalty_init = pen;
        }
        if let Some(q) = sp.qp {
            s.sqp.qp_method = q;
        }
        if let Some(c) = sp.convexify {
            s.sqp.convexify_jtj = c == Convexify::Active;
        }
        if let Some(g) = sp.strategy {
            s.piecewise = g == Strategy::Piecewise;
        }
        if let Some(k) = sp.nonmonotone {
            s.sqp.nonmonotone = k;
        }
        if let Some(k) = sp.identify_iterations {
            s.identify_max_iter = k;
        }
        if let Some(h) = sp.hessian {
            s.sqp.hessian = h;
        }
    }
    s
}

/// Transcribe, set the guess, solve, and extract the plan.
pub fn plan(
    lt: &LoadedTask,
    settings: &MpccSettings,
    observer: Option<IterationObserverBox<'_>>,
) -> Result<Plan, TaskError> {
    let mut tr = Transcription::with_guess(lt)?;
    tr.builder.threads = settings.threads;
    let res = match tr.h_var.filter(|_| lt.task.time.hold_duration_first) {
        Some(hv) => solve_with_duration_held(&mut tr.builder, hv, settings, observer),
        None => solve_mpcc_observed(&tr.builder, settings, observer),
    };
    let mut p = tr.extract(&res.x);
    p.task = lt.file.clone();
    p.mu = lt.task.mu;
    p.terrain = lt.task.terrain.clone();
    p.periodic = lt.task.periodic.as_ref().map(|s| s.symmetry());
    if robots::builtin(&lt.task.model).is_err() {
        let f = lt.dir.join(&lt.task.model);
        p.model_file = Some(std::fs::canonicalize(&f).unwrap_or(f).display().to_string());
    }
    p.status = res.status();
    p.message = res.sqp.message.clone();
    // The NLP's KKT test can fail at biactive pairs where no NLP multipliers exist; the
    // MPCC's own stationarity conditions decide then (crate::stationarity).
    let cert = crate::stationarity::certify(&tr.builder, &res.x, 1e-6);
    let r = &p.residuals;
    let feasible = r
        .dynamics
        .max(r.complementarity_min)
        .max(r.penetration)
        .max(r.friction_cone)
        .max(r.joint_limits)
        .max(r.clutch)
        <= 1e-6
        && cert.feasibility <= 1e-6;
    let tol = settings.sqp.tol;
    if p.status != SqpStatus::Optimal
        && feasible
        && res.status() != crate::SqpStatus::NumericalFailure
    {
        if cert.strong <= tol {
            p.message = format!("strongly stationary point of the MPCC (multiplier residual {:.1e}, {} biactive pairs); the reformulated NLP's own test said: {}", cert.strong, cert.biactive, p.message);
            p.status = SqpStatus::Optimal;
        } else if cert.weak <= tol {
            p.message = format!("weakly stationary point of the MPCC (residual {:.1e}; strong {:.1e}); the reformulated NLP's own test said: {}", cert.weak, cert.strong, p.message);
            p.status = SqpStatus::Acceptable;
        }
    }
    p.stationarity = Some(cert);
    p.solver = res.sqp.solver.to_string();
    p.objective = res.objective;
    p.iterations = res.iterations;
    p.solve_time_s = res.time;
    p.qp_time_s = res.qp_time();
    p.eval_time_s = res.eval_time();
    p.stages = res.stages.clone();
    p.log = res.log;
    Ok(p)
}

/// A borrowing observer that passes records on to `o` (one observer, two solves).
fn forward<'a, 'b: 'a>(
    o: &'a mut Option<IterationObserverBox<'b>>,
) -> Option<IterationObserverBox<'a>> {
    o.as_mut()
        .map(|o| Box::new(move |r: &IterationRecord| o.on_iteration(r)) as IterationObserverBox<'a>)
}

/// The MPCC solved with the step variables `hv` held at their guess, then again with them
/// free from that solution (the eps schedule restarts there, its first stage warm). The
/// stages, iterations and time of both solves are reported together.
fn solve_with_duration_held(
    b: &mut ProgramBuilder,
    hv: VarBlock,
    settings: &MpccSettings,
    mut observer: Option<IterationObserverBox<'_>>,
) -> MpccResult {
    let t0 = std::time::Instant::now();
    let (lo, hi) = (
        b.bounds().0[hv.range()].to_vec(),
        b.bounds().1[hv.range()].to_vec(),
    );
    let h0 = b.initial_guess()[hv.range()].to_vec();
    b.set_bounds_vec(hv, &h0, &h0);
    let held_settings = MpccSettings {
        duration: Some(DurationPass::Held),
        ..settings.clone()
    };
    let mut held = solve_mpcc_observed(b, &held_settings, forward(&mut observer));
    b.set_bounds_vec(hv, &lo, &hi);
    let left = settings.sqp.time_limit - t0.elapsed().as_secs_f64();
    if held.x.iter().any(|v| !v.is_finite()) {
        return held;
    }
    if left <= 0.0 {
        // Converged or not, the held solve does not answer the task with a free duration.
        held.sqp.message = format!(
            "time limit reached before the duration was released; the solve with it held \
             ended {:?}: {}",
            held.status(),
            held.sqp.message
        );
        held.sqp.status = SqpStatus::TimeLimit;
        return held;
    }
    let all = VarBlock {
        start: 0,
        len: b.num_vars(),
    };
    b.set_initial(all, &held.x);
    let mut rest = MpccSettings {
        duration: Some(DurationPass::Free),
        ..settings.clone()
    };
    rest.sqp.time_limit = left;
    let mut free = solve_mpcc_observed(b, &rest, forward(&mut observer));
    let iterations = held.iterations + free.iterations;
    let mut stages = std::mem::take(&mut held.stages);
    stages.append(&mut free.stages);
    let mut log = std::mem::take(&mut held.log);
    log.append(&mut free.log);
    let converged =
        |r: &MpccResult| matches!(r.status(), SqpStatus::Optimal | SqpStatus::Acceptable);
    let mut out = if converged(&free) || !converged(&held) {
        free
    } else {
        // The held optimum is feasible with the duration free too: return it rather than the
        // failed free solve's point, under the free solve's status.
        held.sqp.status = free.status();
        held.sqp.message = format!(
            "the solve with the duration free ended: {}; returned: the optimum with the \
             duration held at its guess",
            free.sqp.message
        );
        held
    };
    out.stages = stages;
    out.log = log;
    out.iterations = iterations;
    out.time = t0.elapsed().as_secs_f64();
    out
}

/// q, v, u of a trajectory file and the whole JSON (a plan file carries more).
type GuessFile = (
    Vec<Vec<f64>>,
    Vec<Vec<f64>>,
    Option<Vec<Vec<f64>>>,
    serde_json::Value,
);

fn read_guess(path: &std::path::Path) -> Result<GuessFile, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let j: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", path.display()))?;
    let rows = |key: &str| -> Result<Vec<Vec<f64>>, String> {
        let a = j
            .get(key)
            .and_then(|x| x.as_array())
            .ok_or_else(|| format!("{}: no '{key}' array", path.display()))?;
        a.iter()
            .enumerate()
            .map(|(k, r)| {
                r.as_array()
                    .and_then(|r| r.iter().map(|x| x.as_f64()).collect::<Option<Vec<f64>>>())
                    .ok_or_else(|| {
                        format!("{}: '{key}'[{k}] is not a list of numbers", path.display())
                    })
            })
            .collect()
    };
    let u = if j.get("u").is_some() {
        Some(rows("u")?)
    } else {
        None
    };
    let (q, v) = (rows("q")?, rows("v")?);
    Ok((q, v, u, j))
}

impl Transcription {
    /// Forces, gamma, joint-limit forces, the step and the clutches of `p` (a plan of the same
    /// task with as many knots) as the guess, in addition to its q, v and u: a solution from
    /// elsewhere (another solver, a coarser tolerance) is then a warm start, not only a path.
    /// Rows whose sizes do not fit the model are left as they are.
    pub fn set_plan_guess(&mut self, p: &Plan) {
        let m = self.model.clone();
        let (nc, nl, ncl) = (m.n_contacts(), m.n_limits(), m.clutches.len());
        let s = self.fscale;
        for k in 1..self.knots.len() {
            let kv = self.knots[k].clone();
            let (Some(lam), Some(cb)) = (p.lambda.get(k - 1), kv.contact) else {
                continue;
            };
            let gam = p.gamma.get(k - 1);
            if lam.len() == nc && gam.is_some_and(|g| g.len() == nc) {
                let g = gam.unwrap();
                let mut x = vec![0.0; 4 * nc];
                for c in 0..nc {
                    x[c] = lam[c][0].max(0.0) / s;
                    x[nc + c] = lam[c][1].max(0.0) / s;
                    x[2 * nc + c] = (-lam[c][1]).max(0.0) / s;
                    x[3 * nc + c] = g[c].max(0.0);
                }
                self.builder.set_initial(cb, &x);
            }
            if let (Some(lb), Some(ll)) = (kv.limits, p.lambda_l.get(k - 1)) {
                if ll.len() == nl {
                    let x: Vec<f64> = ll.iter().map(|l| l.max(0.0) / s).collect();
                    self.builder.set_initial(lb, &x);
                }
            }
        }
        for (k, kv) in self.knots.iter().enumerate() {
            if let (Some(cb), Some(c)) = (kv.clutch, p.clutch.get(k)) {
                if c.len() == ncl {
                    self.builder.set_initial(cb, c);
                }
            }
        }
        if let Some(hv) = self.h_var {
            let h: Vec<f64> = if self.per_step {
                p.dt.clone()
            } else {
                vec![p.h]
            };
            if h.len() == hv.len && h.iter().all(|x| x.is_finite() && *x > 0.0) {
                self.builder.set_initial(hv, &h);
            }
        }
    }

    /// With a free duration and no `time.duration_guess`, a guess file's duration (clamped to
    /// `time.duration`) is the guess, spread evenly over the steps.
    fn set_duration_guess_from(&mut self, lt: &LoadedTask, span: f64) {
        let (Some(hv), Some([lo, hi])) = (self.h_var, lt.task.time.duration) else {
            return;
        };
        if lt.task.time.duration_guess.is_some() || !(span.is_finite() && span > 0.0) {
            return;
        }
        let steps = (self.knots.len() - 1) as f64;
        let h = span.clamp(lo, hi) / steps;
        self.builder.set_initial(hv, &vec![h; hv.len]);
    }

    /// The task transcribed, with the initial guess its `[guess]` table asks for.
    pub fn with_guess(lt: &LoadedTask) -> Result<Transcription, TaskError> {
        let mut tr = Transcription::new(lt)?;
        match lt.task.guess.kind.as_str() {
            "file" => {
                let path = lt.dir.join(lt.task.guess.file.as_ref().expect("checked"));
                let (q, v, u, json) = read_guess(&path).map_err(|m| lt.invalid("guess.file", m))?;
                let t: Option<Vec<f64>> = json
                    .get("t")
                    .map(|t| serde_json::from_value(t.clone()))
                    .transpose()
                    .map_err(|e| {
                        lt.invalid("guess.file", format!("{}: 't': {e}", path.display()))
                    })?;
                if let Some(t) = t.as_deref().filter(|t| t.len() >= 2) {
                    tr.set_duration_guess_from(lt, t[t.len() - 1] - t[0]);
                }
                // A plan file with as many knots also gives forces, step and clutches; its
                // step first, so that its path is resampled onto its own knot times. A file
                // with a solver and a status is a plan, and must read as one.
                let is_plan = json.get("solver").is_some() && json.get("status").is_some();
                let plan: Option<Plan> = match serde_json::from_value(json) {
                    Ok(p) => Some(p),
                    Err(e) if is_plan => {
                        return Err(lt.invalid(
                            "guess.file",
                            format!("{}: not a plan file: {e}", path.display()),
                        ))
                    }
                    Err(_) => None,
                };
                if let Some(p) = plan.filter(|p| p.q.len() == tr.knots.len()) {
                    tr.set_plan_guess(&p);
                }
                tr.set_trajectory_guess(&q, &v, u.as_deref(), t.as_deref())
                    .map_err(|m| lt.invalid("guess.file", format!("{}: {m}", path.display())))?;
            }
            "gait" => tr.set_gait_guess(lt)?,
            _ => tr.set_interpolated_guess(lt)?,
        }
        if let Some(p) = &lt.task.guess.perturb {
            tr.perturb_guess(p);
        }
        Ok(tr)
    }

    /// The plan at the original variables `x` (status fields left for the caller).
    pub fn extract(&self, x: &[f64]) -> Plan {
        let m = &*self.model;
        let (nc, nl) = (m.n_contacts(), m.n_limits());
        let h = self.h_at(x, 0);
        let get = |b: crate::builder::VarBlock| x[b.range()].to_vec();
        let mut p = Plan {
            model: m.name.clone(),
            gravity: Some(m.gravity),
            h,
            coordinates: m.coordinates().iter().map(|s| s.to_string()).collect(),
            contacts: m.contacts.iter().map(|c| c.name.clone()).collect(),
            ..Default::default()
        };
        let mut time = 0.0;
        for (k, kv) in self.knots.iter().enumerate() {
            if k > 0 {
                let hk = self.h_at(x, k - 1);
                p.dt.push(hk);
                time += hk;
            }
            p.t.push(time);
            p.q.push(get(kv.q));
            p.v.push(get(kv.v));
            if let Some(c) = kv.clutch {
                p.clutch.push(get(c));
            }
            if k == 0 {
                continue;
            }
            p.u.push(get(kv.u.unwrap()));
            let c = get(kv.contact.unwrap());
            let s = self.fscale;
            p.lambda.push(
                (0..nc)
                    .map(|i| [c[i] * s, (c[nc + i] - c[2 * nc + i]) * s])
                    .collect(),
            );
            p.gamma.push((0..nc).map(|i| c[3 * nc + i]).collect());
            p.lambda_l.push(match kv.limits {
                Some(l) => get(l).iter().map(|x| x * s).collect(),
                None => vec![0.0; nl],
            });
        }
        let (res, modes) = evaluate(m, &p, &ModeTolerances::default());
        p.residuals = res;
        p.modes = modes;
        // Raw impulse split for the complementarity check of the friction directions.
        p.residuals.complementarity = p.residuals.complementarity.max(self.friction_products(x));
        p
    }

    /// max |(gamma +- psi) lambda_x+-| and |(mu lambda_z - lambda_x+ - lambda_x-) gamma|, from the
    /// split friction variables (the plan keeps only their difference).
    fn friction_products(&self, x: &[f64]) -> f64 {
        let m = &*self.model;
        let (n, nc) = (m.dof(), m.n_contacts());
        let mut worst: f64 = 0.0;
        let mut ws = Workspace::<f64>::new(m);
        let (mut jn, mut jt) = (vec![0.0; n], vec![0.0; n]);
        for kv in self.knots.iter().skip(1) {
            let q = &x[kv.q.range()];
            let v = &x[kv.v.range()];
            let c = &x[kv.contact.unwrap().range()];
            ws.update(m, q);
            for i in 0..nc {
                m.contact_jacobians(&ws, i, &mut jn, &mut jt);
                let psi: f64 = jt.iter().zip(v).map(|(a, b)| a * b).sum();
                let (lz, lp, lm, g) = (
                    c[i] * self.fscale,
                    c[nc + i] * self.fscale,
                    c[2 * nc + i] * self.fscale,
                    c[3 * nc + i],
                );
                worst = worst
                    .max(((g + psi) * lp).abs())
                    .max(((g - psi) * lm).abs())
                    .max(((m.contacts[i].mu * lz - lp - lm) * g).abs());
            }
        }
        worst
    }
}

/// Recompute a plan's residuals and modes from its trajectory with the robot model.
pub fn evaluate(m: &Model, p: &Plan, tol: &ModeTolerances) -> (PlanResiduals, Vec<IntervalModes>) {
    let (n, nc, nl) = (m.dof(), m.n_contacts(), m.n_limits());
    let mut r = PlanResiduals::default();
    let mut rw = ResidualWorkspace::<f64>::new(m);
    let mut ws = Workspace::<f64>::new(m);
    let mut out = vec![0.0; n];
    let (mut jn, mut jt) = (vec![0.0; n], vec![0.0; n]);
    let mut modes = Vec::new();
    let mut phi_l = vec![0.0; nl];
    for k in 0..p.q.len() {
        ws.update(m, &p.q[k]);
        for c in 0..nc {
            let f = m.contact_frame(&ws, c);
            r.penetration = r.penetration.max(-f.phi);
        }
        m.limit_distances(&p.q[k], &mut phi_l);
        for x in &phi_l {
            r.joint_limits = r.joint_limits.max(-x);
        }
        if k == 0 {
            continue;
        }
        let j = k - 1;
        let ln: Vec<f64> = p.lambda[j].iter().map(|l| l[0]).collect();
        let lt: Vec<f64> = p.lambda[j].iter().map(|l| l[1]).collect();
        let clutch = clutch_at(m, p, k);
        let h = p.dt.get(j).copied().unwrap_or(p.h);
        let inputs = KnotInputs {
            q1: &p.q[k],
            v1: &p.v[k],
            v0: &p.v[k - 1],
            u: &p.u[j],
            lambda_n: &ln,
            lambda_t: &lt,
            lambda_l: &p.lambda_l[j],
            clutch: &clutch,
            h,
        };
        residual(m, &mut rw, &inputs, &mut out);
        for i in 0..n {
            r.dynamics = r
                .dynamics
                .max(out[i].abs())
                .max((p.q[k - 1][i] - p.q[k][i] + h * p.v[k][i]).abs());
        }
        let mut cm = Vec::with_capacity(nc);
        for c in 0..nc {
            let f = m.contact_jacobians(&ws, c, &mut jn, &mut jt);
            let psi: f64 = jt.iter().zip(&p.v[k]).map(|(a, b)| a * b).sum();
            r.complementarity = r.complementarity.max((f.phi * ln[c]).abs());
            r.complementarity_min = r.complementarity_min.max(f.phi.min(ln[c]).abs());
            let mu = m.contacts[c].mu;
            r.friction_cone = r.friction_cone.max(lt[c].abs() - mu * ln[c]).max(-ln[c]);
            if let Some(g) = p.gamma.get(j).and_then(|g| g.get(c)) {
                // Sliding: |lambda_t| = mu lambda_z and gamma = |psi|; sticking: psi = 0.
                r.complementarity_min = r
                    .complementarity_min
                    .max((g - psi.abs()).abs().min((mu * ln[c] - lt[c].abs()).abs()));
            }
            cm.push(ContactMode::classify(ln[c], psi, tol));
        }
        let mut lmodes = Vec::with_capacity(nl);
        for li in 0..m.limits.len() {
            let ll = p.lambda_l[j][li];
            r.complementarity = r.complementarity.max((phi_l[li] * ll).abs());
            r.complementarity_min = r.complementarity_min.max(phi_l[li].min(ll).abs());
            lmodes.push(LimitMode::classify(ll, tol));
        }
        modes.push(IntervalModes {
            contacts: cm,
            limits: lmodes,
        });
    }
    r.friction_cone = r.friction_cone.max(0.0);
    r.clutch = clutch_residual(m, p);
    (r, modes)
}

/// The clutch engagements of knot `k` (all disengaged when the plan has none, or a row of the
/// wrong length, which `ctopt validate` rejects before it gets here).
fn clutch_at(m: &Model, p: &Plan, k: usize) -> Vec<f64> {
    p.clutch
        .get(k)
        .filter(|c| c.len() == m.clutches.len())
        .cloned()
        .unwrap_or_else(|| vec![0.0; m.clutches.len()])
}

/// Eqs. 41-42 recomputed from the plan: max |c^2 - c| and max |(l(q_k+1) - rest) (c_k+1 - c_k)|.
fn clutch_residual(m: &Model, p: &Plan) -> f64 {
    let mut worst: f64 = 0.0;
    let mut ws = Workspace::<f64>::new(m);
    for k in 0..p.q.len() {
        let c1 = clutch_at(m, p, k);
        worst = c1.iter().fold(worst, |w, c| w.max((c * c - c).abs()));
        if k == 0 {
            continue;
        }
        let c0 = clutch_at(m, p, k - 1);
        ws.update(m, &p.q[k]);
        for (e, el) in m.elements.iter().enumerate() {
            if let Some(c) = el.clutch {
                let d = m.element_length(&ws, &p.q[k], e) - el.rest;
                worst = worst.max((d * (c1[c] - c0[c])).abs());
            }
        }
    }
    worst
}
