//! `ctopt regress [SUITE.toml]`: plan and validate every task of a suite, compare with the
//! committed baselines (`robots/tasks/baselines/NAME.json`), write `report.md`.
//!
//! # Suite file
//!
//! ```toml
//! baselines = "../baselines"      # folder of NAME.json, relative to the suite (default)
//! [defaults]                      # every key optional; these are the defaults
//! engines = ["lcp", "rapier"]
//! objective_rel_tol = 1e-3        # objective may worsen by at most this, relative
//! max_residual = 1e-6             # feasibility: largest plan residual
//! drift_threshold = 0.05          # largest replay drift (position-error norm)
//! min_mode_agreement = 0.9        # smallest per-contact mode agreement of a replay
//! controller = "none"             # or "tvlqr": check the closed-loop replays
//! [[task]]
//! name = "brick_pt"               # baseline NAME.json and output folder OUT/NAME
//! file = "../brick_pt.toml"       # relative to the suite file
//! # any [defaults] key may be overridden here
//! ```
//!
//! # Checks (any failure makes the exit code 1)
//!
//! * `feasible`: the plan's status is `optimal` and its residuals (stored and recomputed)
//!   are at most `max_residual`;
//! * `objective`: `objective - baseline <= objective_rel_tol * max(|baseline|, 1e-6)`;
//! * `drift/lcp`, `agreement/ENGINE`, `modes/ENGINE`: the LCP stepper's replay (the plan's
//!   own discretisation) within `drift_threshold` of the plan; every other engine within
//!   `drift_threshold` of the LCP stepper at that engine's own step (so that backward Euler's
//!   lag at the plan's step is not counted against it); each replay's mode agreement, and the
//!   replay completed;
//! * `baseline`: a baseline exists (not checked with `--update-baseline`, which rewrites them).

use crate::engines;
use crate::validate::{self, Options, Report, Thresholds};
use optimizer::transcription::Plan;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Thresholds of one task (suite `[defaults]`, overridden per task).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TaskThresholds {
    pub engines: Option<Vec<String>>,
    pub objective_rel_tol: Option<f64>,
    pub max_residual: Option<f64>,
    pub drift_threshold: Option<f64>,
    pub min_mode_agreement: Option<f64>,
    /// `"tvlqr"`: replay closed loop (default weights) and check the closed-loop replays;
    /// `"none"`: open loop (the default).
    pub controller: Option<String>,
}

/// Resolved thresholds.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Limits {
    pub engines: Vec<String>,
    pub objective_rel_tol: f64,
    pub max_residual: f64,
    pub drift_threshold: f64,
    pub min_mode_agreement: f64,
    /// The controller of the checked replays (None: open loop).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller: Option<String>,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            engines: engines::names().into_iter().map(String::from).collect(),
            objective_rel_tol: 1e-3,
            max_residual: 1e-6,
            drift_threshold: 0.05,
            min_mode_agreement: 0.9,
            controller: None,
        }
    }
}

impl Limits {
    /// These limits with the keys `t` sets replaced.
    pub fn apply(mut self, t: &TaskThresholds) -> Limits {
        if let Some(e) = &t.engines {
            self.engines = e.clone();
        }
        if let Some(x) = t.objective_rel_tol {
            self.objective_rel_tol = x;
        }
        if let Some(x) = t.max_residual {
            self.max_residual = x;
        }
        if let Some(x) = t.drift_threshold {
            self.drift_threshold = x;
        }
        if let Some(x) = t.min_mode_agreement {
            self.min_mode_agreement = x;
        }
        if let Some(c) = &t.controller {
            self.controller = (c != "none").then(|| c.clone());
        }
        self
    }
}

/// One task of a suite.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SuiteTask {
    pub name: String,
    pub file: String,
    #[serde(flatten)]
    pub thresholds: TaskThresholds,
}

/// A suite file.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SuiteFile {
    pub baselines: Option<String>,
    #[serde(default)]
    pub defaults: TaskThresholds,
    #[serde(rename = "task", default)]
    pub tasks: Vec<SuiteTask>,
}

/// A loaded suite: tasks with resolved paths and thresholds.
#[derive(Clone, Debug)]
pub struct Suite {
    pub file: PathBuf,
    pub baselines: PathBuf,
    pub tasks: Vec<Task>,
}

/// One task of a loaded suite.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// The task's name (its baseline is `BASELINES/NAME.json`, its outputs go to `OUT/NAME`).
    pub name: String,
    /// The task file (relative to the suite file in the suite, resolved here).
    pub file: PathBuf,
    /// The suite's defaults with the task's overrides.
    pub limits: Limits,
}

impl Suite {
    pub fn load(path: &Path) -> Result<Suite, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Suite, String> {
        let f: SuiteFile = toml::from_str(text).map_err(|e| format!("{}: {e}", path.display()))?;
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        let base = Limits::default().apply(&f.defaults);
        let mut tasks = Vec::new();
        for t in &f.tasks {
            if t.name.is_empty() || t.name.contains(['/', '\\']) || t.name.starts_with('.') {
                return Err(format!(
                    "{}: task name '{}' must be a plain file name",
                    path.display(),
                    t.name
                ));
            }
            if tasks.iter().any(|task: &Task| task.name == t.name) {
                return Err(format!(
                    "{}: task '{}' is listed twice",
                    path.display(),
                    t.name
                ));
            }
            let lim = base.clone().apply(&t.thresholds);
            for e in &lim.engines {
                if let Err(unknown) = engines::by_name(e) {
                    return Err(format!("{}: task '{}': {unknown}", path.display(), t.name));
                }
            }
            if let Some(c) = lim.controller.as_deref().filter(|c| *c != "tvlqr") {
                return Err(format!(
                    "{}: task '{}': unknown controller '{c}' (known: none, tvlqr)",
                    path.display(),
                    t.name
                ));
            }
            tasks.push(Task {
                name: t.name.clone(),
                file: normalize(&dir.join(&t.file)),
                limits: lim,
            });
        }
        if tasks.is_empty() {
            return Err(format!("{}: no [[task]]", path.display()));
        }
        Ok(Suite {
            file: path.to_path_buf(),
            baselines: normalize(&dir.join(f.baselines.as_deref().unwrap_or("../baselines"))),
            tasks,
        })
    }
}

/// Lexical normalisation: `robots/tasks/suites/../hopper.toml` -> `robots/tasks/hopper.toml`.
pub fn normalize(p: &Path) -> PathBuf {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in p.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir
                if matches!(out.components().next_back(), Some(Component::Normal(_))) =>
            {
                out.pop();
            }
            other => out.push(other.as_os_str()),
        }
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}

/// Replay metrics of one engine kept in a baseline.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EngineSummary {
    /// None: the replay failed (`error`).
    pub drift_max: Option<f64>,
    pub drift_final: Option<f64>,
    pub mode_agreement: Option<f64>,
    pub edit_distance: Option<usize>,
    pub error: Option<String>,
    /// Largest disagreement with the LCP stepper at the same step (engines other than lcp;
    /// [`validate::Agreement`]): the gate of such an engine instead of `drift_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub agreement_max: Option<f64>,
}

/// What a baseline (and the current run) records of a task.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Summary {
    pub name: String,
    pub task: String,
    pub status: String,
    pub objective: f64,
    /// Largest of the plan's stored and recomputed residuals.
    pub max_residual: f64,
    pub residuals: optimizer::transcription::PlanResiduals,
    pub iterations: usize,
    pub solve_time_s: f64,
    pub engines: BTreeMap<String, EngineSummary>,
    pub software_version: String,
}

impl Summary {
    /// Summarise a plan and its validation report.
    pub fn of(name: &str, plan: &Plan, report: &Report) -> Summary {
        let r = &report.plan.residuals;
        let max_residual =
            validate::plan_max_residual(r).max(validate::plan_max_residual(&plan.residuals));
        let engines = report
            .engines
            .iter()
            .map(|e| {
                let s = EngineSummary {
                    drift_max: e.drift.as_ref().map(|d| d.position.max),
                    drift_final: e.drift.as_ref().map(|d| d.final_position_error),
                    mode_agreement: e.modes.as_ref().map(|m| m.min),
                    edit_distance: e.modes.as_ref().map(|m| m.edit_distance),
                    error: e.error.clone(),
                    agreement_max: e
                        .agreement
                        .as_ref()
                        .filter(|_| e.controller.is_none())
                        .map(|a| a.drift.as_ref().map_or(f64::INFINITY, |d| d.position.max)),
                };
                (e.label(), s)
            })
            .collect();
        Summary {
            name: name.into(),
            task: plan.task.clone(),
            status: plan.status.to_string(),
            objective: plan.objective,
            max_residual,
            residuals: r.clone(),
            iterations: plan.iterations,
            solve_time_s: plan.solve_time_s,
            engines,
            software_version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// One regression check.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct RegressionCheck {
    pub name: String,
    pub pass: bool,
    pub detail: String,
}

fn chk(name: &str, pass: bool, detail: String) -> RegressionCheck {
    RegressionCheck {
        name: name.into(),
        pass,
        detail,
    }
}

/// The regression checks of `cur` against `base` (None: no baseline) under `lim`.
/// `require_baseline`: the file the baseline was looked for at; when it is given and `base` is
/// None, the failed `baseline` check names it and its folder (the suite's `baselines`).
pub fn compare(
    cur: &Summary,
    base: Option<&Summary>,
    lim: &Limits,
    require_baseline: Option<&Path>,
) -> Vec<RegressionCheck> {
    let mut out = Vec::new();
    let feasible = cur.status == "optimal" && cur.max_residual <= lim.max_residual;
    out.push(chk(
        "feasible",
        feasible,
        format!(
            "status {}, max residual {:.2e} (limit {:.0e})",
            cur.status, cur.max_residual, lim.max_residual
        ),
    ));
    match base {
        Some(b) => {
            let allowed = lim.objective_rel_tol * b.objective.abs().max(1e-6);
            let worse = cur.objective - b.objective;
            let ok = cur.objective.is_finite() && worse <= allowed;
            out.push(chk(
                "objective",
                ok,
                format!(
                    "{:.6e} vs baseline {:.6e} (change {:+.2e}, allowed +{:.2e})",
                    cur.objective, b.objective, worse, allowed
                ),
            ));
        }
        None => {
            if let Some(file) = require_baseline {
                let folder = file
                    .parent()
                    .filter(|d| !d.as_os_str().is_empty())
                    .unwrap_or(Path::new("."));
                out.push(chk(
                    "baseline",
                    false,
                    format!(
                        "no baseline {}: run this suite with `ctopt regress SUITE \
                         --update-baseline` and commit the folder {}",
                        file.display(),
                        folder.display()
                    ),
                ));
            }
        }
    }
    for name in &lim.engines {
        // With a controller the closed-loop replays are the checked ones.
        let label = match &lim.controller {
            Some(c) => format!("{name}_{c}"),
            None => name.clone(),
        };
        let e = &label;
        match cur.engines.get(e) {
            None => out.push(chk(
                &format!("replay/{e}"),
                false,
                format!("engine {e} did not run"),
            )),
            Some(s) => {
                if let Some(err) = &s.error {
                    out.push(chk(&format!("replay/{e}"), false, err.clone()));
                    continue;
                }
                // An engine other than the planner's own stepper is held to agreeing with
                // that stepper at its own step, the plan's discretisation not counted.
                match s.agreement_max {
                    Some(a) => out.push(chk(
                        &format!("agreement/{e}"),
                        a <= lim.drift_threshold,
                        format!(
                            "max {a:.3e} against lcp at the same step (limit {}); drift from the plan {:.3e}",
                            lim.drift_threshold,
                            s.drift_max.unwrap_or(f64::NAN)
                        ),
                    )),
                    None => {
                        let d = s.drift_max.unwrap_or(f64::INFINITY);
                        out.push(chk(
                            &format!("drift/{e}"),
                            d <= lim.drift_threshold,
                            format!("max {d:.3e} (limit {})", lim.drift_threshold),
                        ));
                    }
                }
                let m = s.mode_agreement.unwrap_or(0.0);
                out.push(chk(
                    &format!("modes/{e}"),
                    m >= lim.min_mode_agreement,
                    format!(
                        "min agreement {:.1}% (limit {:.1}%)",
                        100.0 * m,
                        100.0 * lim.min_mode_agreement
                    ),
                ));
            }
        }
    }
    out
}

/// The outcome of one task.
#[derive(Clone, Debug)]
pub struct TaskOutcome {
    pub name: String,
    pub file: PathBuf,
    pub out: PathBuf,
    pub current: Option<Summary>,
    pub baseline: Option<Summary>,
    pub checks: Vec<RegressionCheck>,
    /// Planning or validation could not run.
    pub error: Option<String>,
    pub wall_time_s: f64,
}

impl TaskOutcome {
    pub fn pass(&self) -> bool {
        self.error.is_none() && self.checks.iter().all(|c| c.pass)
    }
}

fn read_baseline(path: &Path) -> Result<Option<Summary>, String> {
    match std::fs::read_to_string(path) {
        Ok(t) => serde_json::from_str(&t)
            .map(Some)
            .map_err(|e| format!("{}: not a baseline: {e}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(format!("{}: cannot read: {e}", path.display())),
    }
}

/// Validation options for a task's limits.
pub fn options_for(lim: &Limits) -> Options {
    Options {
        engines: lim
            .engines
            .iter()
            .filter_map(|e| engines::by_name(e).ok())
            .collect(),
        explicit: true,
        thresholds: Thresholds {
            drift: lim.drift_threshold,
            min_mode_agreement: lim.min_mode_agreement,
            // The suite's agreement/ENGINE check uses the same threshold.
            agreement: lim.drift_threshold,
            ..Thresholds::default()
        },
        controller: lim
            .controller
            .as_ref()
            .map(|_| crate::control::TvlqrSettings::default()),
        ..Options::default()
    }
}

/// Validate `plan` (written as `out/plan.json`) with the engines and thresholds of `lim`,
/// write the validation files into `out`, and summarise the plan and its replays as `name`;
/// also whether every validation check passed.
pub fn validate_into(
    name: &str,
    plan: &Plan,
    out: &Path,
    lim: &Limits,
) -> Result<(Summary, bool), String> {
    let model = validate::plan_model(&plan.model, plan)
        .map_err(|e| format!("model '{}': {e}", plan.model))?;
    let raw = serde_json::to_value(plan).unwrap_or(serde_json::Value::Null);
    let plan_file = out.join("plan.json").display().to_string();
    let v = validate::validate(&model, plan, &plan_file, &options_for(lim)).map_err(|e| e.0)?;
    validate::write_outputs(out, &model, &v, &raw)?;
    Ok((Summary::of(name, plan, &v.report), v.report.pass))
}

/// Run one task: plan with `planner` into `out`, validate, compare.
pub fn run_task(
    name: &str,
    file: &Path,
    lim: &Limits,
    baselines: &Path,
    out: &Path,
    update: bool,
    planner: &dyn Fn(&Path, &Path) -> Result<Plan, String>,
) -> TaskOutcome {
    let t0 = std::time::Instant::now();
    let mut o = TaskOutcome {
        name: name.into(),
        file: file.into(),
        out: out.into(),
        current: None,
        baseline: None,
        checks: vec![],
        error: None,
        wall_time_s: 0.0,
    };
    let bpath = baselines.join(format!("{name}.json"));
    match read_baseline(&bpath) {
        Ok(b) => o.baseline = b,
        Err(e) => o.error = Some(e),
    }
    let res = (|| -> Result<Summary, String> {
        let plan = planner(file, out)?;
        let (mut s, _) = validate_into(name, &plan, out, lim)?;
        s.task = file.display().to_string();
        Ok(s)
    })();
    match res {
        Ok(s) => {
            if update {
                if let Err(e) = crate::io::write_json(&bpath, &s) {
                    o.error = Some(e);
                }
            }
            o.checks = compare(
                &s,
                if update {
                    Some(&s)
                } else {
                    o.baseline.as_ref()
                },
                lim,
                (!update).then_some(bpath.as_path()),
            );
            o.current = Some(s);
        }
        Err(e) => o.error = Some(o.error.take().map(|x| format!("{x}; {e}")).unwrap_or(e)),
    }
    o.wall_time_s = t0.elapsed().as_secs_f64();
    o
}

/// A labelled metric of a table row.
type Row<T, R> = (&'static str, fn(&T) -> R);

fn fmt_opt(x: Option<f64>) -> String {
    match x {
        Some(v) if v.fract() == 0.0 && v.abs() < 1e9 => format!("{v:.0}"),
        Some(v) => format!("{v:.4e}"),
        None => "-".into(),
    }
}

fn delta(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) => format!("{:+.3e}", a - b),
        _ => "-".into(),
    }
}

/// `report.md`: a table per task (baseline, current, delta), the checks, links to plots.
pub fn report_markdown(suite: &Path, outcomes: &[TaskOutcome], report_dir: &Path) -> String {
    let mut s = String::new();
    let passed = outcomes.iter().filter(|o| o.pass()).count();
    s.push_str(&format!(
        "# Regression report\n\nSuite `{}`: {passed} of {} tasks passed. ctopt {}.\n\n",
        suite.display(),
        outcomes.len(),
        env!("CARGO_PKG_VERSION")
    ));
    s.push_str(
        "| task | result | status | objective | wall time (s) |\n| --- | --- | --- | --- | --- |\n",
    );
    for o in outcomes {
        let c = o.current.as_ref();
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.1} |\n",
            o.name,
            if o.pass() { "pass" } else { "**FAIL**" },
            c.map(|c| c.status.as_str()).unwrap_or("-"),
            fmt_opt(c.map(|c| c.objective)),
            o.wall_time_s
        ));
    }
    for o in outcomes {
        s.push_str(&format!(
            "\n## {}\n\nTask `{}`, output `{}`.\n\n",
            o.name,
            o.file.display(),
            o.out.display()
        ));
        if let Some(e) = &o.error {
            s.push_str(&format!("Error: {e}\n\n"));
        }
        let (c, b) = (o.current.as_ref(), o.baseline.as_ref());
        s.push_str("| metric | baseline | current | delta |\n| --- | --- | --- | --- |\n");
        s.push_str(&format!(
            "| status | {} | {} | |\n",
            b.map(|b| b.status.as_str()).unwrap_or("-"),
            c.map(|c| c.status.as_str()).unwrap_or("-")
        ));
        let rows: [Row<Summary, f64>; 4] = [
            ("objective", |x| x.objective),
            ("max residual", |x| x.max_residual),
            ("iterations", |x| x.iterations as f64),
            ("solve time (s)", |x| x.solve_time_s),
        ];
        for (label, f) in rows {
            let (bv, cv) = (b.map(f), c.map(f));
            s.push_str(&format!(
                "| {label} | {} | {} | {} |\n",
                fmt_opt(bv),
                fmt_opt(cv),
                delta(cv, bv)
            ));
        }
        let mut engines: Vec<&String> = c.map(|c| c.engines.keys().collect()).unwrap_or_default();
        for k in b
            .map(|b| b.engines.keys().collect::<Vec<_>>())
            .unwrap_or_default()
        {
            if !engines.contains(&k) {
                engines.push(k);
            }
        }
        for e in engines {
            let (be, ce) = (
                b.and_then(|b| b.engines.get(e)),
                c.and_then(|c| c.engines.get(e)),
            );
            let rows: [Row<EngineSummary, Option<f64>>; 5] = [
                ("drift max", |x| x.drift_max),
                ("agreement with lcp (max)", |x| x.agreement_max),
                ("drift final", |x| x.drift_final),
                ("mode agreement (min)", |x| x.mode_agreement),
                ("mode edit distance", |x| x.edit_distance.map(|d| d as f64)),
            ];
            for (label, f) in rows {
                let (bv, cv) = (be.and_then(f), ce.and_then(f));
                s.push_str(&format!(
                    "| {e}: {label} | {} | {} | {} |\n",
                    fmt_opt(bv),
                    fmt_opt(cv),
                    delta(cv, bv)
                ));
            }
        }
        if !o.checks.is_empty() {
            s.push_str("\n| check | result | detail |\n| --- | --- | --- |\n");
            for k in &o.checks {
                s.push_str(&format!(
                    "| {} | {} | {} |\n",
                    k.name,
                    if k.pass { "pass" } else { "**FAIL**" },
                    k.detail
                ));
            }
        }
        let mut svgs: Vec<String> = std::fs::read_dir(&o.out)
            .map(|d| {
                d.filter_map(|e| e.ok())
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.ends_with(".svg"))
                    .collect()
            })
            .unwrap_or_default();
        svgs.sort();
        if !svgs.is_empty() {
            let rel = o
                .out
                .strip_prefix(report_dir)
                .map(Path::to_path_buf)
                .unwrap_or_else(|_| o.out.clone());
            s.push_str("\nPlots: ");
            s.push_str(
                &svgs
                    .iter()
                    .map(|n| format!("[{n}]({}/{n})", rel.display()))
                    .collect::<Vec<_>>()
                    .join(", "),
            );
            s.push('\n');
        }
    }
    s
}

/// Run a whole suite; writes `out/NAME/...` and `out/report.md`. Returns the outcomes.
pub fn run_suite(
    suite: &Suite,
    out: &Path,
    update: bool,
    planner: &dyn Fn(&Path, &Path) -> Result<Plan, String>,
    progress: &dyn Fn(&TaskOutcome),
) -> Result<Vec<TaskOutcome>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: cannot create: {e}", out.display()))?;
    let mut outcomes = Vec::new();
    for t in &suite.tasks {
        let o = run_task(
            &t.name,
            &t.file,
            &t.limits,
            &suite.baselines,
            &out.join(&t.name),
            update,
            planner,
        );
        progress(&o);
        outcomes.push(o);
    }
    let md = report_markdown(&suite.file, &outcomes, out);
    crate::io::write_atomic(&out.join("report.md"), md.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", out.join("report.md").display()))?;
    Ok(outcomes)
}

/// Arguments of `ctopt regress`.
#[derive(clap::Args, Debug)]
pub struct RegressArgs {
    /// The suite file [default: robots/tasks/suites/quick.toml].
    pub suite: Option<PathBuf>,
    /// Rewrite the baselines (BASELINES/NAME.json, atomically) from this run; BASELINES is the
    /// suite's `baselines` folder (default: `../baselines` from the suite file).
    #[arg(long)]
    pub update_baseline: bool,
    /// Output folder: one subfolder per task and report.md.
    #[arg(long, default_value = "out/regress")]
    pub out: PathBuf,
}

/// `ctopt regress`: exit 0 when every task passes, 1 when one fails, 2 for a bad suite.
pub fn run(
    a: &RegressArgs,
    planner: &dyn Fn(&Path, &Path) -> Result<Plan, String>,
) -> std::process::ExitCode {
    let path = a
        .suite
        .clone()
        .unwrap_or_else(|| PathBuf::from("robots/tasks/suites/quick.toml"));
    let suite = match Suite::load(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("ctopt regress: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    let progress = |o: &TaskOutcome| {
        let failed: Vec<String> = o
            .checks
            .iter()
            .filter(|c| !c.pass)
            .map(|c| format!("{}: {}", c.name, c.detail))
            .collect();
        let what = match (&o.error, failed.is_empty()) {
            (Some(e), _) => format!("FAIL ({e})"),
            (None, true) => "pass".to_string(),
            (None, false) => format!("FAIL ({})", failed.join("; ")),
        };
        println!("{}: {what} [{:.1} s]", o.name, o.wall_time_s);
    };
    match run_suite(&suite, &a.out, a.update_baseline, planner, &progress) {
        Ok(outs) => {
            let failed = outs.iter().filter(|o| !o.pass()).count();
            if a.update_baseline {
                println!(
                    "rewrote {} baselines in {}",
                    outs.iter().filter(|o| o.current.is_some()).count(),
                    suite.baselines.display()
                );
            }
            println!(
                "{} of {} tasks passed; wrote {}",
                outs.len() - failed,
                outs.len(),
                a.out.join("report.md").display()
            );
            if failed == 0 {
                std::process::ExitCode::SUCCESS
            } else {
                std::process::ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("ctopt regress: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
