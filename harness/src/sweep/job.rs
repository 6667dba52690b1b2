//! One job of a sweep: plan its `task.toml`, validate the plan, write the job's files. The
//! local runner and `ctopt sweep run-one` (a Slurm array task) both run jobs through
//! [`run`].

use super::{job_dir, JobSpec, Manifest};
use crate::plan_cmd::{solve_task, SolveOptions};
use crate::regress::{options_for, Summary};
use crate::validate;
use optimizer::sqp::log::{format_record, header};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// `jobs/NNNN/result.json`: what a finished job gave. Its presence marks the job finished.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JobResult {
    pub id: usize,
    pub point: usize,
    pub start: usize,
    pub seed: Option<u64>,
    pub params: Vec<toml::Value>,
    /// The plan and its replays (None when planning or validation could not run).
    pub summary: Option<Summary>,
    /// Whether every validation check passed.
    pub validation_pass: Option<bool>,
    /// The plan's mode sequence per contact, run-length encoded
    /// (`point: sticking 2, sliding+ 24, sticking 3`), contacts separated by `; `.
    pub modes: Option<String>,
    /// Why planning or validation could not run.
    pub error: Option<String>,
    /// Wall time of the whole job (plan and validate), s.
    pub wall_time_s: f64,
    /// Where it ran (host name), for a cluster's logs.
    pub host: String,
}

impl JobResult {
    /// Optimal, with every plan residual (stored and recomputed) within `max_residual`: a
    /// strictly feasible optimum.
    pub fn feasible_optimum(&self, max_residual: f64) -> bool {
        self.summary
            .as_ref()
            .is_some_and(|s| s.status == "optimal" && s.max_residual <= max_residual)
    }

    /// Read a job's result; None when the job has not finished.
    pub fn read(dir: &Path, id: usize) -> Result<Option<JobResult>, String> {
        let f = job_dir(dir, id).join("result.json");
        match std::fs::read_to_string(&f) {
            Ok(t) => serde_json::from_str(&t)
                .map(Some)
                .map_err(|e| format!("{}: not a job result: {e}", f.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: cannot read: {e}", f.display())),
        }
    }
}

/// The host name, or "unknown".
fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// Run job `j` of the sweep in `dir`: plan (single-threaded, quiet), write `log.txt` (the SQP
/// iteration log), validate into the job's folder, then write `result.json`. What was there
/// from an interrupted run is removed first, but for `task.toml`.
pub fn run(dir: &Path, m: &Manifest, j: &JobSpec) -> Result<JobResult, String> {
    let t0 = Instant::now();
    let jd = job_dir(dir, j.id);
    let task = jd.join("task.toml");
    if !task.is_file() {
        return Err(format!(
            "{}: missing: the sweep folder is incomplete (re-run `ctopt sweep` to rewrite it)",
            task.display()
        ));
    }
    for e in std::fs::read_dir(&jd).map_err(|e| format!("{}: {e}", jd.display()))? {
        let e = e.map_err(|e| format!("{}: {e}", jd.display()))?;
        if e.file_name() != "task.toml" && e.path().is_file() {
            std::fs::remove_file(e.path()).map_err(|x| format!("{}: {x}", e.path().display()))?;
        }
    }
    let opts = SolveOptions {
        quiet: true,
        threads: Some(1),
        ..Default::default()
    };
    let mut r = JobResult {
        id: j.id,
        point: j.point,
        start: j.start,
        seed: j.seed,
        params: j.params.clone(),
        summary: None,
        validation_pass: None,
        modes: None,
        error: None,
        wall_time_s: 0.0,
        host: host(),
    };
    let outcome = (|| -> Result<(Summary, bool, String), String> {
        let plan = solve_task(&task, &jd, &opts)?;
        let mut log = header();
        log.push('\n');
        for rec in &plan.log {
            log.push_str(&format_record(rec));
            log.push('\n');
        }
        crate::io::write_atomic(&jd.join("log.txt"), log.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", jd.join("log.txt").display()))?;
        let model = validate::plan_model(&plan.model, &plan)
            .map_err(|e| format!("model '{}': {e}", plan.model))?;
        let plan_file = jd.join("plan.json").display().to_string();
        let v = validate::validate(&model, &plan, &plan_file, &options_for(&m.limits))
            .map_err(|e| e.0)?;
        let raw = serde_json::to_value(&plan).unwrap_or(serde_json::Value::Null);
        validate::write_outputs(&jd, &model, &v, &raw)?;
        let mut s = Summary::of(&format!("{:04}", j.id), &plan, &v.report);
        s.task = task.display().to_string();
        Ok((s, v.report.pass, mode_runs(&plan)))
    })();
    match outcome {
        Ok((s, pass, modes)) => {
            r.summary = Some(s);
            r.validation_pass = Some(pass);
            r.modes = Some(modes);
        }
        Err(e) => r.error = Some(e),
    }
    r.wall_time_s = t0.elapsed().as_secs_f64();
    crate::io::write_json(&jd.join("result.json"), &r)?;
    Ok(r)
}

/// The plan's contact modes per contact, run-length encoded.
pub fn mode_runs(p: &optimizer::transcription::Plan) -> String {
    let name = |m: &robots::ContactMode| {
        serde_json::to_value(m)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_else(|| format!("{m:?}"))
    };
    p.contacts
        .iter()
        .enumerate()
        .map(|(c, cname)| {
            let mut runs: Vec<(String, usize)> = Vec::new();
            for m in p.modes.iter().filter_map(|im| im.contacts.get(c)) {
                let n = name(m);
                match runs.last_mut() {
                    Some((last, k)) if *last == n => *k += 1,
                    _ => runs.push((n, 1)),
                }
            }
            let r: Vec<String> = runs.iter().map(|(n, k)| format!("{n} {k}")).collect();
            format!("{cname}: {}", r.join(", "))
        })
        .collect::<Vec<_>>()
        .join("; ")
}
