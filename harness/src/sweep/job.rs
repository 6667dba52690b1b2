//! One job of a sweep: plan its `task.toml`, validate the plan, write the job's files. The
//! local runner and `ctopt sweep run-one` (a Slurm array task) both run jobs through
//! [`run`].

use super::{job_dir, JobSpec, Manifest};
use crate::plan_cmd::{solve_task, SolveOptions};
use crate::regress::{validate_into, Summary};
use optimizer::sqp::log::{format_record, header, DurationPass};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// `jobs/NNNN/result.json`: what a finished job gave. Its presence marks the job finished.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JobResult {
    /// The job (its point, start, seed and values are the manifest's `jobs[id]`).
    pub id: usize,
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
            Ok(t) => {
                let r: JobResult = serde_json::from_str(&t)
                    .map_err(|e| format!("{}: not a job result: {e}", f.display()))?;
                if r.id != id {
                    return Err(format!(
                        "{}: the result of job {}, not of job {id}",
                        f.display(),
                        r.id
                    ));
                }
                Ok(Some(r))
            }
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

/// An exclusive lock on one job's folder (`jobs/NNNN/.lock`, `flock`), held while the job
/// runs, so that two runners on one sweep folder (a local run beside a Slurm array, an array
/// submitted twice) never run the same job at once. Released when dropped.
struct JobLock {
    _file: std::fs::File,
}

impl JobLock {
    /// The lock, or None when another process holds it.
    fn try_acquire(jd: &Path) -> Result<Option<JobLock>, String> {
        let f = jd.join(".lock");
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&f)
            .map_err(|e| format!("{}: cannot open: {e}", f.display()))?;
        #[cfg(unix)]
        {
            use std::os::unix::io::AsRawFd;
            // SAFETY: flock on a descriptor this function owns; no memory is shared.
            let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
            if rc != 0 {
                let e = std::io::Error::last_os_error();
                return match e.raw_os_error() {
                    Some(libc::EWOULDBLOCK) => Ok(None),
                    _ => Err(format!("{}: cannot lock: {e}", f.display())),
                };
            }
        }
        Ok(Some(JobLock { _file: file }))
    }
}

/// The text of a panic's payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// Run job `j` of the sweep in `dir`: plan (single-threaded, quiet), write `log.txt` (the SQP
/// iteration log), validate into the job's folder, then write `result.json`. What was there
/// from an interrupted run is removed first, but for `task.toml`. `Ok(None)`: another process
/// is running the job, or (unless `force`) it finished before this one got to it. A panic in
/// planning or validation is the job's error, not the runner's end.
pub fn run(
    dir: &Path,
    m: &Manifest,
    j: &JobSpec,
    force: bool,
) -> Result<Option<JobResult>, String> {
    let t0 = Instant::now();
    let jd = job_dir(dir, j.id);
    let task = jd.join("task.toml");
    if !task.is_file() {
        return Err(format!(
            "{}: missing: the sweep folder is incomplete (re-run `ctopt sweep` to rewrite it)",
            task.display()
        ));
    }
    let Some(_lock) = JobLock::try_acquire(&jd)? else {
        return Ok(None);
    };
    if !force && JobResult::read(dir, j.id)?.is_some() {
        return Ok(None);
    }
    for e in std::fs::read_dir(&jd).map_err(|e| format!("{}: {e}", jd.display()))? {
        let e = e.map_err(|e| format!("{}: {e}", jd.display()))?;
        if e.file_name() != "task.toml" && e.file_name() != ".lock" && e.path().is_file() {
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
        summary: None,
        validation_pass: None,
        modes: None,
        error: None,
        wall_time_s: 0.0,
        host: host(),
    };
    let work = || -> Result<(Summary, bool, String), String> {
        let plan = solve_task(&task, &jd, &opts)?;
        // One heading and column header per phase (stage, piece, polish), as `--verbose`.
        let mut log = String::new();
        let mut phase = None;
        for rec in &plan.log {
            if phase != Some((rec.phase, rec.duration)) {
                phase = Some((rec.phase, rec.duration));
                let pass = match rec.duration {
                    Some(DurationPass::Held) => "duration held: ",
                    Some(DurationPass::Free) => "duration free: ",
                    None => "",
                };
                log.push_str(&format!("# {pass}{}\n{}\n", rec.phase.describe(), header()));
            }
            log.push_str(&format_record(rec));
            log.push('\n');
        }
        crate::io::write_atomic(&jd.join("log.txt"), log.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", jd.join("log.txt").display()))?;
        let (mut s, pass) = validate_into(&format!("{:04}", j.id), &plan, &jd, &m.limits)?;
        s.task = task.display().to_string();
        Ok((s, pass, mode_runs(&plan)))
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(work))
        .unwrap_or_else(|p| Err(format!("panicked: {}", panic_text(&*p))));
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
    Ok(Some(r))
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
