//! Validation of a plan: replay its open-loop inputs in independent simulators (the LCP
//! time-stepper and rapier), sample at the knots and compare with the plan.
//!
//! Inputs are held over each knot interval (zero-order hold) from `q[0], v[0]`. The metrics
//! ([`metrics`]) are computed for the plan itself (its constraint violations recomputed with
//! [`optimizer::transcription::evaluate`], energy, work, cost of transport) and for every
//! replay (drift from the plan, penetration and joint-limit violation from the replayed q,
//! mode agreement, energy). [`write_outputs`] writes `validation.json`, `validation.mcap` and
//! the validation pictures.

pub mod cli;
pub mod mcap_out;
pub mod metrics;
pub mod modes;
pub mod periods;

use crate::engines::{self, Engine, EngineError, ReplayInput, Trajectory};
use metrics::{Drift, Energetics, ModeAgreement, Violations};
use optimizer::transcription::{evaluate, Plan, PlanResiduals};
use robots::{ModeTolerances, Model};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// Pass/fail thresholds of the checks (the CLI flags of `ctopt validate`).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Thresholds {
    /// Largest allowed position-error norm over the knots (also the threshold of the reported
    /// `first_exceed_time`). Default 0.05.
    pub drift: f64,
    /// Smallest allowed per-contact / per-limit mode agreement. Default 0.9.
    pub min_mode_agreement: f64,
    /// Largest allowed penetration of a replay (m). Default 5e-3.
    pub max_penetration: f64,
    /// Largest allowed joint-limit violation of a replay. Default 1e-2.
    pub max_limit_violation: f64,
    /// Largest allowed constraint residual of the plan itself (dynamics, complementarity,
    /// penetration, friction cone, joint limits, recomputed); None: not checked (default).
    pub max_plan_residual: Option<f64>,
}

impl Default for Thresholds {
    fn default() -> Self {
        Self {
            drift: 0.05,
            min_mode_agreement: 0.9,
            max_penetration: 5e-3,
            max_limit_violation: 1e-2,
            max_plan_residual: None,
        }
    }
}

/// How to validate.
#[derive(Clone, Debug)]
pub struct Options {
    /// The engines to replay in, in this order (default: [`engines::all`]).
    pub engines: Vec<Arc<dyn Engine>>,
    /// Whether the engines were requested explicitly (an unavailable engine is then an error,
    /// otherwise it is skipped with a message).
    pub explicit: bool,
    /// Engine steps per knot interval; None: each engine's
    /// [`default_substeps`](Engine::default_substeps) (lcp 1, the plan's own step; rapier 4).
    pub substeps: Option<usize>,
    pub thresholds: Thresholds,
    /// Mode classification of the plan (as the replays classify theirs).
    pub tolerances: ModeTolerances,
    /// Periods of a periodic plan to replay (its inputs repeated under the mirror map,
    /// [`periods`]); 1 (the default): the plan as it is.
    pub periods: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            engines: engines::all(),
            explicit: false,
            substeps: None,
            thresholds: Thresholds::default(),
            tolerances: ModeTolerances::default(),
            periods: 1,
        }
    }
}

/// One pass/fail check.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Check {
    pub name: String,
    pub value: f64,
    /// `value <= threshold` ("max") or `value >= threshold` ("min").
    pub kind: String,
    pub threshold: f64,
    pub pass: bool,
}

impl Check {
    pub fn max(name: &str, value: f64, threshold: f64) -> Check {
        Check {
            name: name.into(),
            value,
            kind: "max".into(),
            threshold,
            pass: value <= threshold,
        }
    }
    pub fn min(name: &str, value: f64, threshold: f64) -> Check {
        Check {
            name: name.into(),
            value,
            kind: "min".into(),
            threshold,
            pass: value >= threshold,
        }
    }
}

/// The plan's own metrics.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PlanReport {
    pub status: String,
    pub objective: f64,
    pub iterations: usize,
    pub solve_time_s: f64,
    /// Constraint violations recomputed from the plan's trajectory with the model.
    pub residuals: PlanResiduals,
    /// The residuals stored in the plan file, for comparison.
    pub stored_residuals: PlanResiduals,
    /// Intervals whose recomputed modes differ from the modes stored in the plan.
    pub stored_mode_mismatches: usize,
    pub energetics: Energetics,
    /// Runs of each contact's and limit's mode sequence, e.g. `[["sticking", 12], ...]`.
    pub mode_runs: Vec<(String, Vec<(String, usize)>)>,
    /// For a periodic plan: its stride, duration and mean speed (one period).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<Gait>,
    pub checks: Vec<Check>,
}

/// The gait of a periodic plan: stride and speed recomputed from its q over one period.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Gait {
    /// The free coordinate the stride is measured along (the first of `periodic.free`).
    pub coordinate: String,
    /// `q_last - q_0` of that coordinate (m).
    pub stride: f64,
    /// The period's duration (s).
    pub duration: f64,
    /// `stride / duration` (m/s).
    pub mean_speed: f64,
    /// Per contact, the modes it visits in the plan replayed (every period of it: with the
    /// mirror map a contact takes its image's modes every other period), in order of first
    /// appearance.
    pub contact_modes: Vec<(String, Vec<String>)>,
}

/// The gait of the periodic plan `p`, whose period lasts `duration`, with each contact's
/// modes from its run-length sequence `contact_runs` (None unless `p` is periodic with a free
/// coordinate of `model`).
fn gait_of(
    model: &Model,
    p: &Plan,
    duration: f64,
    contact_runs: &[(String, Vec<(String, usize)>)],
) -> Option<Gait> {
    let name = p.periodic.as_ref()?.free.first()?;
    let i = model.coordinate(name)?;
    let (q0, qn) = (p.q.first()?, p.q.last()?);
    let stride = qn[i] - q0[i];
    let contact_modes = contact_runs
        .iter()
        .map(|(c, runs)| {
            let mut seen: Vec<String> = Vec::new();
            for (label, _) in runs {
                if !seen.contains(label) {
                    seen.push(label.clone());
                }
            }
            (c.clone(), seen)
        })
        .collect();
    Some(Gait {
        coordinate: name.clone(),
        stride,
        duration,
        mean_speed: if duration > 0.0 {
            stride / duration
        } else {
            0.0
        },
        contact_modes,
    })
}

/// One engine's replay and its metrics.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EngineReport {
    pub engine: String,
    /// Engine steps per knot interval.
    pub substeps: usize,
    pub wall_time_s: f64,
    /// None when the replay completed; otherwise why it did not (a failed check).
    pub error: Option<String>,
    pub drift: Option<Drift>,
    pub violations: Option<Violations>,
    pub modes: Option<ModeAgreement>,
    pub energetics: Option<Energetics>,
    /// With several periods: the largest position-error norm within each period.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub period_drift: Vec<f64>,
    /// With several periods: the period (from 1) in which the position error first exceeds
    /// the drift threshold (at `drift.first_exceed_time`); None: never.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub divergence_period: Option<usize>,
    pub checks: Vec<Check>,
    pub pass: bool,
}

/// An engine that was not run.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Skipped {
    pub engine: String,
    pub reason: String,
}

/// Everything `validation.json` holds.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Report {
    pub software_version: String,
    pub plan_file: String,
    pub task: String,
    pub model: String,
    pub h: f64,
    pub knots: usize,
    pub intervals: usize,
    /// Periods replayed (1 unless `--periods`); `knots` and `intervals` count all of them.
    #[serde(default = "one")]
    pub periods: usize,
    /// Duration of one period (the plan's), s.
    #[serde(default)]
    pub period_s: f64,
    pub thresholds: Option<Thresholds>,
    pub plan: PlanReport,
    pub engines: Vec<EngineReport>,
    pub skipped: Vec<Skipped>,
    /// Every check of the plan and of every engine passed.
    pub pass: bool,
}

/// A validation: the report and the trajectories it was computed from.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub report: Report,
    /// The plan as a trajectory (modes recomputed).
    pub plan: Trajectory,
    /// The completed replays, in the order of `report.engines` (failed ones are missing).
    pub replays: Vec<Trajectory>,
}

/// Errors that are the input's fault (exit code 2).
#[derive(Debug, Clone, PartialEq)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Read a plan file: the plan and the raw JSON (for the fields `Plan` does not read back:
/// `stages`, `log`).
pub fn load_plan(path: &Path) -> Result<(Plan, serde_json::Value), BadInput> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| BadInput(format!("{}: cannot read: {e}", path.display())))?;
    let raw: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| BadInput(format!("{}: not JSON: {e}", path.display())))?;
    let plan: Plan = serde_json::from_str(&text).map_err(|e| {
        // The line of a pretty-printed plan names the field (e.g. `"h": null` of a failed
        // solve, which cannot be replayed).
        let at = text
            .lines()
            .nth(e.line().saturating_sub(1))
            .map(|l| l.trim().chars().take(60).collect::<String>())
            .filter(|l| !l.is_empty())
            .map(|l| format!(" (at `{l}`)"))
            .unwrap_or_default();
        BadInput(format!(
            "{}: not a plan (as written by `ctopt plan`): {e}{at}",
            path.display()
        ))
    })?;
    Ok((plan, raw))
}

/// The model a plan was made with: `name` resolved (built-in or file), with the plan's
/// gravity, friction coefficient and terrain when it records them (a task may override the
/// model's).
/// The plan's own model (`name == p.model`) comes from its `model_file` when it has one.
pub fn plan_model(name: &str, p: &Plan) -> Result<Model, String> {
    let file = p.model_file.as_deref().filter(|_| name == p.model);
    let mut m = robots::resolve(file.unwrap_or(name)).map_err(|e| e.to_string())?;
    if let Some(g) = p.gravity {
        if !g.is_finite() {
            return Err(format!("the plan's gravity {g} is not a finite number"));
        }
        m.gravity = g;
    }
    if let Some(mu) = p.mu {
        if !(mu >= 0.0 && mu.is_finite()) {
            return Err(format!(
                "the plan's friction coefficient mu = {mu} is not a finite non-negative number"
            ));
        }
        for c in &mut m.contacts {
            c.mu = mu;
        }
    }
    if let Some(t) = &p.terrain {
        t.check().map_err(|e| format!("the plan's terrain: {e}"))?;
        m.terrain = t.clone();
    }
    Ok(m)
}

/// Check that a plan's arrays fit the model and each other.
pub fn check_plan(model: &Model, p: &Plan) -> Result<(), String> {
    let (n, nu, nc, nl) = (
        model.dof(),
        model.n_inputs(),
        model.n_contacts(),
        model.n_limits(),
    );
    if !(p.h.is_finite() && p.h > 0.0) {
        return Err(format!("h = {} must be positive", p.h));
    }
    if p.q.is_empty() {
        return Err("the plan has no knot (q is empty)".into());
    }
    let nk = p.q.len();
    if !p.dt.is_empty() {
        if p.dt.len() != nk - 1 {
            return Err(format!("dt has {} steps, expected {}", p.dt.len(), nk - 1));
        }
        if let Some(k) = p.dt.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
            return Err(format!("dt[{k}] = {} is not a positive step", p.dt[k]));
        }
        // Both engines step uniformly: a plan with per-step h would be replayed at the wrong
        // times.
        if let Some(k) = p.dt.iter().position(|d| (d - p.h).abs() > 1e-9 * p.h) {
            return Err(format!(
                "dt[{k}] = {} differs from h = {}: plans with per-step h (eq. 35) cannot be \
                 replayed (the engines take uniform steps)",
                p.dt[k], p.h
            ));
        }
    }
    // Not greater, NaN included.
    if let Some(k) = (1..p.t.len())
        .find(|&k| p.t[k].partial_cmp(&p.t[k - 1]) != Some(std::cmp::Ordering::Greater))
    {
        return Err(format!("t[{k}] = {} does not increase", p.t[k]));
    }
    let rows = |name: &str, a: &[Vec<f64>], len: usize, width: usize| -> Result<(), String> {
        if a.len() != len {
            return Err(format!("{name} has {} rows, expected {len}", a.len()));
        }
        for (k, r) in a.iter().enumerate() {
            if r.len() != width {
                return Err(format!(
                    "{name}[{k}] has {} values, the model '{}' needs {width}",
                    r.len(),
                    model.name
                ));
            }
            if let Some(i) = r.iter().position(|x| !x.is_finite()) {
                return Err(format!("{name}[{k}][{i}] is not finite"));
            }
        }
        Ok(())
    };
    rows("q", &p.q, nk, n)?;
    rows("v", &p.v, nk, n)?;
    rows("u", &p.u, nk - 1, nu)?;
    rows("lambda_l", &p.lambda_l, nk - 1, nl)?;
    if !p.gamma.is_empty() {
        rows("gamma", &p.gamma, nk - 1, nc)?;
    }
    if !p.t.is_empty() && p.t.len() != nk {
        return Err(format!("t has {} times, expected {nk}", p.t.len()));
    }
    if !p.modes.is_empty() {
        if p.modes.len() != nk - 1 {
            return Err(format!(
                "modes has {} rows, expected {}",
                p.modes.len(),
                nk - 1
            ));
        }
        if let Some(k) = p
            .modes
            .iter()
            .position(|m| m.contacts.len() != nc || m.limits.len() != nl)
        {
            return Err(format!(
                "modes[{k}] has {} contacts and {} limits, the model '{}' has {nc} and {nl}",
                p.modes[k].contacts.len(),
                p.modes[k].limits.len(),
                model.name
            ));
        }
    }
    if !p.clutch.is_empty() {
        rows("clutch", &p.clutch, nk, model.clutches.len())?;
    }
    if p.lambda.len() != nk - 1 {
        return Err(format!(
            "lambda has {} rows, expected {}",
            p.lambda.len(),
            nk - 1
        ));
    }
    for (k, r) in p.lambda.iter().enumerate() {
        if r.len() != nc {
            return Err(format!(
                "lambda[{k}] has {} contacts, the model '{}' has {nc}",
                r.len(),
                model.name
            ));
        }
        if r.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
            return Err(format!("lambda[{k}] is not finite"));
        }
    }
    if !p.coordinates.is_empty()
        && p.coordinates
            .iter()
            .map(String::as_str)
            .ne(model.coordinates())
    {
        return Err(format!(
            "the plan's coordinates {:?} are not those of the model '{}' ({:?})",
            p.coordinates,
            model.name,
            model.coordinates()
        ));
    }
    Ok(())
}

/// The plan as a trajectory, with modes recomputed by `evaluate`.
pub fn plan_trajectory(
    model: &Model,
    p: &Plan,
    tol: &ModeTolerances,
) -> (Trajectory, PlanResiduals) {
    let (res, modes) = evaluate(model, p, tol);
    let nk = p.q.len();
    let t = if p.t.len() == nk {
        p.t.clone()
    } else {
        (0..nk).map(|k| k as f64 * p.h).collect()
    };
    let tr = Trajectory {
        engine: "plan".into(),
        t,
        q: p.q.clone(),
        v: p.v.clone(),
        u: p.u.clone(),
        lambda_n: p
            .lambda
            .iter()
            .map(|r| r.iter().map(|l| l[0]).collect())
            .collect(),
        lambda_t: p
            .lambda
            .iter()
            .map(|r| r.iter().map(|l| l[1]).collect())
            .collect(),
        contact_modes: modes.iter().map(|m| m.contacts.clone()).collect(),
        limit_modes: modes.iter().map(|m| m.limits.clone()).collect(),
        // Interval k runs with knot k+1's engagements, as the plan's backward Euler does.
        clutch: p.clutch.iter().skip(1).cloned().collect(),
    };
    (tr, res)
}

fn max_residual(r: &PlanResiduals) -> f64 {
    [
        r.dynamics,
        r.complementarity,
        r.penetration,
        r.friction_cone,
        r.joint_limits,
    ]
    .into_iter()
    .fold(0.0, f64::max)
}

/// The largest of a plan's residuals (dynamics, complementarity, penetration, friction cone,
/// joint limits).
pub fn plan_max_residual(r: &PlanResiduals) -> f64 {
    max_residual(r)
}

fn one() -> usize {
    1
}

/// Validate a plan against `model` (over [`Options::periods`] periods of a periodic plan).
pub fn validate(
    model: &Model,
    p: &Plan,
    plan_file: &str,
    o: &Options,
) -> Result<Outcome, BadInput> {
    check_plan(model, p).map_err(|m| BadInput(format!("{plan_file}: {m}")))?;
    // Steps are uniform (checked above): one period is the plan's intervals times h.
    let period_s = p.h * p.u.len() as f64;
    let (one_period, half_intervals) = (p, p.u.len());
    let repeated;
    let p = if o.periods > 1 {
        let bad = |m: String| BadInput(format!("{plan_file}: --periods {}: {m}", o.periods));
        let spec = p.periodic.as_ref().ok_or_else(|| {
            bad("the plan is not periodic (its task has no [periodic] table)".into())
        })?;
        let mirror = periods::Mirror::new(model, spec).map_err(bad)?;
        repeated = mirror.repeat(p, o.periods).map_err(bad)?;
        &repeated
    } else {
        p
    };
    let th = &o.thresholds;
    let (ptr, residuals) = plan_trajectory(model, p, &o.tolerances);
    let stored_mode_mismatches = ptr
        .contact_modes
        .iter()
        .zip(&ptr.limit_modes)
        .enumerate()
        .filter(|(k, (c, l))| {
            p.modes
                .get(*k)
                .is_none_or(|m| &m.contacts != *c || &m.limits != *l)
        })
        .count();
    let mut plan_checks = Vec::new();
    if let Some(t) = th.max_plan_residual {
        plan_checks.push(Check::max("plan_residual", max_residual(&residuals), t));
    }
    let mut mode_runs = Vec::new();
    for (c, ct) in model.contacts.iter().enumerate() {
        let seq: Vec<_> = ptr.contact_modes.iter().map(|m| m[c]).collect();
        mode_runs.push((ct.name.clone(), modes::named_runs(&seq)));
    }
    for (l, lim) in model.limits.iter().enumerate() {
        let seq: Vec<_> = ptr.limit_modes.iter().map(|m| m[l]).collect();
        mode_runs.push((lim.name(model), modes::named_runs(&seq)));
    }
    let gait = gait_of(
        model,
        one_period,
        period_s,
        &mode_runs[..model.n_contacts()],
    );
    let plan_report = PlanReport {
        status: p.status.to_string(),
        objective: p.objective,
        iterations: p.iterations,
        solve_time_s: p.solve_time_s,
        residuals,
        stored_residuals: p.residuals.clone(),
        stored_mode_mismatches,
        energetics: metrics::energetics(model, &ptr, p.h),
        mode_runs,
        gait,
        checks: plan_checks,
    };
    let mut engines = Vec::new();
    let mut skipped = Vec::new();
    let mut replays = Vec::new();
    let input = ReplayInput {
        q0: &p.q[0],
        v0: &p.v[0],
        inputs: &p.u,
        clutch: &ptr.clutch,
        h: p.h,
    };
    for e in &o.engines {
        let substeps = o.substeps.unwrap_or_else(|| e.default_substeps());
        let t0 = std::time::Instant::now();
        let res = e.replay(model, &input, substeps);
        let wall = t0.elapsed().as_secs_f64();
        match res {
            Err(why @ EngineError::Unavailable { .. }) if !o.explicit => {
                skipped.push(Skipped {
                    engine: e.name().into(),
                    reason: why.to_string(),
                });
            }
            Err(why @ EngineError::Unavailable { .. }) => {
                return Err(BadInput(format!(
                    "engine {} was requested but is not available for this plan: {why}",
                    e.name()
                )))
            }
            Err(why) => engines.push(EngineReport {
                engine: e.name().into(),
                substeps,
                wall_time_s: wall,
                error: Some(why.to_string()),
                checks: vec![Check::max("replay_failed", 1.0, 0.0)],
                pass: false,
                ..Default::default()
            }),
            Ok(tr) => {
                let drift = metrics::drift(model, &ptr, &tr, th.drift);
                let viol = metrics::violations(model, &tr);
                let modes = metrics::mode_agreement(model, &ptr, &tr);
                let en = metrics::energetics(model, &tr, p.h);
                let (period_drift, divergence_period) = if o.periods > 1 {
                    metrics::period_drift(&ptr, &tr, half_intervals, th.drift)
                } else {
                    (Vec::new(), None)
                };
                let checks = vec![
                    Check::max("drift", drift.position.max, th.drift),
                    Check::min("mode_agreement", modes.min, th.min_mode_agreement),
                    Check::max("penetration", viol.penetration, th.max_penetration),
                    Check::max("joint_limits", viol.joint_limits, th.max_limit_violation),
                ];
                let pass = checks.iter().all(|c| c.pass);
                engines.push(EngineReport {
                    engine: e.name().into(),
                    substeps,
                    wall_time_s: wall,
                    error: None,
                    drift: Some(drift),
                    violations: Some(viol),
                    modes: Some(modes),
                    energetics: Some(en),
                    period_drift,
                    divergence_period,
                    checks,
                    pass,
                });
                replays.push(tr);
            }
        }
    }
    let pass = plan_report.checks.iter().all(|c| c.pass) && engines.iter().all(|e| e.pass);
    let report = Report {
        software_version: env!("CARGO_PKG_VERSION").into(),
        plan_file: plan_file.into(),
        task: p.task.clone(),
        model: p.model.clone(),
        h: p.h,
        knots: p.q.len(),
        intervals: p.u.len(),
        periods: o.periods.max(1),
        period_s,
        thresholds: Some(th.clone()),
        plan: plan_report,
        engines,
        skipped,
        pass,
    };
    Ok(Outcome {
        report,
        plan: ptr,
        replays,
    })
}

/// Write `dir/validation.json`, `dir/validation.mcap` (both atomically) and the pictures of
/// [`write_pictures`]. `raw` is the plan as JSON (its `stages` and `log` go to the MCAP file).
pub fn write_outputs(
    dir: &Path,
    model: &Model,
    o: &Outcome,
    raw: &serde_json::Value,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    crate::io::write_json(&dir.join("validation.json"), &o.report)?;
    let bytes = mcap_out::mcap_bytes(model, o, raw).map_err(|e| {
        format!(
            "{}: cannot encode MCAP: {e}",
            dir.join("validation.mcap").display()
        )
    })?;
    crate::io::write_atomic(&dir.join("validation.mcap"), &bytes).map_err(|e| {
        format!(
            "{}: cannot write: {e}",
            dir.join("validation.mcap").display()
        )
    })?;
    write_pictures(dir, model, o)
}

/// Write `validation_filmstrip.svg` and `validation_animation.svg` into `dir`: the plan and
/// every completed replay overlaid, in their `validation.mcap` colours.
pub fn write_pictures(dir: &Path, model: &Model, o: &Outcome) -> Result<(), String> {
    // The plan's trajectory is named "plan" like a replay is named by its engine.
    let motions: Vec<crate::pictures::Motion> = std::iter::once(&o.plan)
        .chain(&o.replays)
        .map(|tr| crate::pictures::Motion {
            label: tr.engine.clone(),
            color: crate::pictures::color_of(&tr.engine),
            t: &tr.t,
            q: &tr.q,
        })
        .collect();
    let title = format!("{}: plan and open-loop replays", o.report.task);
    crate::pictures::write_pictures(model, &motions, &title, dir, "validation_")
}

/// One line per engine, e.g.
/// `lcp: PASS drift max 1.2e-3 (rms 4.0e-4), final 1.1e-3, first > 0.05 never; modes 100.0% (edit 0); penetration 0.0e0; 3.1 ms`.
/// `x` with `digits` decimals, or in scientific notation when that would print more than a
/// dozen digits before the point.
fn fixed_or_sci(x: f64, digits: usize) -> String {
    if x.is_finite() && x.abs() >= 1e12 {
        format!("{x:.digits$e}")
    } else {
        format!("{x:.digits$}")
    }
}

pub fn summary_lines(r: &Report) -> Vec<String> {
    let mut out = Vec::new();
    let pr = &r.plan.residuals;
    out.push(format!(
        "plan: status {}; objective {}; residuals dynamics {:.1e}, complementarity {:.1e}, penetration {:.1e}, friction cone {:.1e}, limits {:.1e}; energy {} -> {} J, work {} J{}",
        r.plan.status,
        fixed_or_sci(r.plan.objective, 6),
        pr.dynamics,
        pr.complementarity,
        pr.penetration,
        pr.friction_cone,
        pr.joint_limits,
        fixed_or_sci(r.plan.energetics.initial, 4),
        fixed_or_sci(r.plan.energetics.last, 4),
        fixed_or_sci(r.plan.energetics.work, 4),
        r.plan.energetics.cost_of_transport.map(|c| format!(", CoT {c:.3}")).unwrap_or_default()
    ));
    if let Some(g) = &r.plan.gait {
        let modes: Vec<String> = g
            .contact_modes
            .iter()
            .map(|(c, m)| format!("{c} {}", m.join("/")))
            .collect();
        out.push(format!(
            "gait: stride {:.4} m ({}) in {:.4} s, mean speed {:.4} m/s; contacts visit: {}",
            g.stride,
            g.coordinate,
            g.duration,
            g.mean_speed,
            modes.join(", ")
        ));
    }
    if r.periods > 1 {
        out.push(format!(
            "periods: {} of {:.3} s, the mirror map applied every other one",
            r.periods, r.period_s
        ));
    }
    for e in &r.engines {
        let verdict = if e.pass { "PASS" } else { "FAIL" };
        let failed: Vec<&str> = e
            .checks
            .iter()
            .filter(|c| !c.pass)
            .map(|c| c.name.as_str())
            .collect();
        let failed = if failed.is_empty() {
            String::new()
        } else {
            format!(" [failed: {}]", failed.join(", "))
        };
        match (&e.error, &e.drift, &e.modes, &e.violations) {
            (Some(err), ..) => out.push(format!("{}: {verdict} replay failed: {err}{failed}", e.engine)),
            (None, Some(d), Some(m), Some(v)) => out.push(format!(
                "{}: {verdict} drift max {:.2e} (rms {:.2e}), final {:.2e}, first > {} {}; modes min {:.1}% all {:.1}% (edit {}); penetration {:.1e}, limits {:.1e}; {:.1} ms{failed}",
                e.engine,
                d.position.max,
                d.position.rms,
                d.final_position_error,
                d.threshold,
                d.first_exceed_time.map(|t| format!("at t = {t:.3} s")).unwrap_or_else(|| "never".into()),
                100.0 * m.min,
                100.0 * m.all,
                m.edit_distance,
                v.penetration,
                v.joint_limits,
                1e3 * e.wall_time_s
            )),
            _ => out.push(format!("{}: {verdict}{failed}", e.engine)),
        }
        if !e.period_drift.is_empty() {
            let per: Vec<String> = e.period_drift.iter().map(|d| format!("{d:.2e}")).collect();
            out.push(format!(
                "{}: drift per period {}; leaves the plan {}",
                e.engine,
                per.join(", "),
                e.divergence_period
                    .map(|k| format!("in period {k}"))
                    .unwrap_or_else(|| "in none".into())
            ));
        }
    }
    for s in &r.skipped {
        out.push(format!("{}: skipped: {}", s.engine, s.reason));
    }
    out
}

/// Package a simulator rollout as a [`Plan`] (status "optimal", objective 0): states at the
/// rollout's knots, its inputs, forces and limit forces per interval; residuals and modes
/// recomputed with [`evaluate`]. Test plans and benchmarks are made this way: replaying such a
/// plan in the LCP stepper with one step per interval reproduces it exactly.
pub fn plan_from_rollout(model: &Model, r: &simulator::rollout::Rollout, task: &str) -> Plan {
    let mut p = Plan {
        task: task.into(),
        model: model.name.clone(),
        gravity: Some(model.gravity),
        status: optimizer::SqpStatus::Optimal,
        message: "packaged from a simulator rollout".into(),
        solver: "simulator".into(),
        h: r.h,
        t: r.t.clone(),
        coordinates: model.coordinates().iter().map(|s| s.to_string()).collect(),
        contacts: model.contacts.iter().map(|c| c.name.clone()).collect(),
        q: r.q.clone(),
        v: r.v.clone(),
        u: r.u.clone(),
        lambda: r
            .lambda_n
            .iter()
            .zip(&r.lambda_t)
            .map(|(n, t)| n.iter().zip(t).map(|(a, b)| [*a, *b]).collect())
            .collect(),
        lambda_l: r
            .lambda_l
            .iter()
            .map(|l| {
                if l.len() == model.n_limits() {
                    l.clone()
                } else {
                    vec![0.0; model.n_limits()]
                }
            })
            .collect(),
        ..Default::default()
    };
    // gamma = |psi| (the sliding speed) at the end of each interval.
    let mut ws = robots::Workspace::<f64>::new(model);
    let (mut jn, mut jt) = (vec![0.0; model.dof()], vec![0.0; model.dof()]);
    for k in 1..r.q.len() {
        ws.update(model, &r.q[k]);
        p.gamma.push(
            (0..model.n_contacts())
                .map(|c| {
                    model.contact_jacobians(&ws, c, &mut jn, &mut jt);
                    jt.iter()
                        .zip(&r.v[k])
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                        .abs()
                })
                .collect(),
        );
    }
    let (res, modes) = evaluate(model, &p, &ModeTolerances::default());
    p.residuals = res;
    p.modes = modes;
    p
}
