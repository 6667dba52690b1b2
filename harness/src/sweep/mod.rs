//! `ctopt sweep SWEEP.toml --out DIR`: parameter sweeps and multi-start over a base task,
//! run on every core ([`local`]) or as a Slurm job array ([`slurm`]), summarised by
//! [`report`]. The format of a sweep file, the layout of `DIR` and the seeds are documented in
//! `docs/sweeps.md`.
//!
//! A sweep is expanded once into jobs: every combination of the `[[vary]]` values (a grid,
//! the first key varying slowest) is a point, and every point has `starts` jobs. Job `i` is
//! the folder `DIR/jobs/NNNN` with its own complete `task.toml` (the base task with the
//! point's values set and, for starts after the first, a `[guess.perturb]` of its own seed):
//! `ctopt plan DIR/jobs/NNNN/task.toml` solves exactly what the sweep solved. `DIR/sweep.json`
//! (the [`Manifest`]) lists the jobs; a job is finished when its `result.json` exists, which
//! is written last and atomically, so that an interrupted sweep resumes where it stopped.

pub mod cli;
pub mod job;
pub mod keys;
pub mod local;
pub mod report;
pub mod slurm;

use crate::regress::Limits;
use optimizer::transcription::Task;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The most jobs one sweep may expand to (a guard against a typo in a range's count).
pub const MAX_JOBS: usize = 100_000;

/// A sweep file, as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base task, relative to the sweep file.
    pub task: String,
    /// Free text, shown in the report.
    pub description: Option<String>,
    /// Guesses per point: the task's own, then `starts - 1` perturbations of it. Default 1.
    #[serde(default = "one")]
    pub starts: usize,
    /// Seed of the random samples and of the multi-start perturbations. Default 1.
    #[serde(default = "one_u64")]
    pub seed: u64,
    /// Scales of the multi-start perturbation (`[guess.perturb]` `q` and `v`).
    #[serde(default)]
    pub perturb: PerturbScales,
    /// Key paths set to one value in every job, before the varied ones (e.g.
    /// `"terrain.type" = "flat"` where the base task has no terrain).
    #[serde(default)]
    pub set: toml::Table,
    #[serde(default, rename = "vary")]
    pub vary: Vec<VarySpec>,
    /// Validation engines and thresholds, as in a suite's `[defaults]`.
    #[serde(default)]
    pub validate: crate::regress::TaskThresholds,
}

fn one() -> usize {
    1
}
fn one_u64() -> u64 {
    1
}

/// The multi-start perturbation scales (m or rad; per second for `v`).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerturbScales {
    #[serde(default = "default_q")]
    pub q: f64,
    #[serde(default)]
    pub v: f64,
}

fn default_q() -> f64 {
    0.05
}

impl Default for PerturbScales {
    fn default() -> Self {
        Self {
            q: default_q(),
            v: 0.0,
        }
    }
}

/// One `[[vary]]` entry: a task key and its values, given in exactly one of three ways.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VarySpec {
    /// A key path into the task file ([`keys`]): `final.q.x`, `cost.track.0.target`, `mu`; or
    /// a list of key paths that all take the value (the two vertices of a terrain step).
    pub key: KeyPaths,
    /// The parameter's name in summary.csv, the report and the plots (default: the key, or
    /// the keys joined by ` & `).
    pub name: Option<String>,
    /// The values, in order (any TOML values the key accepts).
    pub values: Option<Vec<toml::Value>>,
    /// `count` evenly spaced values from `from` to `to`, both included.
    pub range: Option<RangeSpec>,
    /// `count` values drawn uniformly from `[lower, upper)`, seeded by the sweep's `seed`.
    pub random: Option<RandomSpec>,
}

/// One key path or several.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum KeyPaths {
    One(String),
    Many(Vec<String>),
}

impl KeyPaths {
    /// The key paths, in order.
    pub fn list(&self) -> Vec<&str> {
        match self {
            KeyPaths::One(k) => vec![k.as_str()],
            KeyPaths::Many(ks) => ks.iter().map(String::as_str).collect(),
        }
    }
}

impl VarySpec {
    /// The parameter's name: `name`, or the key paths joined by ` & `.
    pub fn label(&self) -> String {
        self.name
            .clone()
            .unwrap_or_else(|| self.key.list().join(" & "))
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    pub from: f64,
    pub to: f64,
    pub count: usize,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    pub lower: f64,
    pub upper: f64,
    pub count: usize,
}

/// One job: a point of the grid and one start.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct JobSpec {
    pub id: usize,
    pub point: usize,
    /// 0: the task's own guess; from 1 on, a perturbation of it seeded by `seed`.
    pub start: usize,
    /// The perturbation's seed (starts from 1 on).
    pub seed: Option<u64>,
    /// The point's value of each swept key, in the order of the sweep file's `[[vary]]`.
    pub params: Vec<toml::Value>,
}

/// `DIR/sweep.json`: what a sweep folder holds, written when the folder is made.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    /// The sweep file it was made from, and its base task (absolute paths).
    pub sweep_file: String,
    pub task: String,
    pub description: Option<String>,
    /// The swept keys (the columns of `params`).
    pub keys: Vec<String>,
    pub starts: usize,
    pub seed: u64,
    pub perturb: PerturbScales,
    pub limits: Limits,
    pub jobs: Vec<JobSpec>,
    pub software_version: String,
}

/// A loaded sweep: the manifest and the task text of every job (same order).
#[derive(Clone, Debug)]
pub struct Sweep {
    pub manifest: Manifest,
    pub tasks: Vec<String>,
}

/// Why a sweep file cannot be used; names the file and, where one is at fault, the key.
fn err(file: &Path, msg: impl std::fmt::Display) -> String {
    format!("{}: {msg}", file.display())
}

impl Sweep {
    /// Read a sweep file and expand it into jobs; every job's task is parsed and checked
    /// here, so that a bad key or value is reported before anything runs.
    pub fn load(path: &Path) -> Result<Sweep, String> {
        let text =
            std::fs::read_to_string(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
        let f: SweepFile = toml::from_str(&text).map_err(|e| err(path, e))?;
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let task_path = dir.join(&f.task);
        let task_path = std::fs::canonicalize(&task_path)
            .map_err(|e| err(path, format!("task '{}': {e}", task_path.display())))?;
        let base_text = std::fs::read_to_string(&task_path).map_err(|e| {
            err(
                path,
                format!("task {}: cannot read: {e}", task_path.display()),
            )
        })?;
        let task_dir = task_path.parent().unwrap_or(Path::new("/")).to_path_buf();
        let base = Task::parse(&base_text, &task_path.display().to_string(), &task_dir)
            .map_err(|e| err(path, format!("task: {e}")))?;
        let mut table: toml::Table = toml::from_str(&base_text)
            .map_err(|e| err(path, format!("task {}: {e}", task_path.display())))?;
        // `[set] solver.penalty = 10` reads as a nested table: set its leaves, not the table.
        for (key, value) in keys::leaves(&f.set) {
            keys::check_finite(&value).map_err(|m| err(path, format!("set: key '{key}': {m}")))?;
            keys::set(&mut table, &key, value, &base.model)
                .map_err(|m| err(path, format!("set: key '{key}': {m}")))?;
        }
        if f.starts == 0 {
            return Err(err(path, "starts: must be at least 1"));
        }
        for (k, x) in [("perturb.q", f.perturb.q), ("perturb.v", f.perturb.v)] {
            if !(x >= 0.0 && x.is_finite()) {
                return Err(err(
                    path,
                    format!("{k}: {x} is not a finite non-negative number"),
                ));
            }
        }
        let values = expand_values(path, &f, &table)?;
        let total = values
            .iter()
            .map(Vec::len)
            .try_fold(f.starts, |acc, n| acc.checked_mul(n))
            .filter(|&t| t <= MAX_JOBS)
            .ok_or_else(|| {
                let sizes: Vec<String> = values.iter().map(|v| v.len().to_string()).collect();
                err(
                    path,
                    format!(
                        "{} values x {} starts: more than the {MAX_JOBS} jobs a sweep may have",
                        sizes.join(" x "),
                        f.starts
                    ),
                )
            })?;
        let points = total / f.starts;
        let limits = Limits::default().apply(&f.validate);
        for e in &limits.engines {
            crate::engines::by_name(e).map_err(|u| err(path, format!("validate.engines: {u}")))?;
        }
        let mut seeds = rand_chacha::ChaCha8Rng::seed_from_u64(f.seed);
        seeds.set_stream(STARTS_STREAM);
        let mut jobs = Vec::with_capacity(total);
        let mut tasks = Vec::with_capacity(total);
        for point in 0..points {
            // Mixed radix, the first key the most significant digit.
            let mut rest = point;
            let mut params = vec![toml::Value::Boolean(false); values.len()];
            for (i, vs) in values.iter().enumerate().rev() {
                params[i] = vs[rest % vs.len()].clone();
                rest /= vs.len();
            }
            let mut t = table.clone();
            for (i, (v, value)) in f.vary.iter().zip(&params).enumerate() {
                for key in v.key.list() {
                    keys::set(&mut t, key, value.clone(), &base.model)
                        .map_err(|m| err(path, format!("vary[{i}] key '{key}': {m}")))?;
                }
            }
            for start in 0..f.starts {
                // 63 bits: a TOML integer is an i64.
                let seed = (start > 0).then(|| seeds.next_u64() >> 1);
                let mut ts = t.clone();
                if let Some(s) = seed {
                    keys::set_perturbation(&mut ts, s, &f.perturb);
                }
                // After the sweep's own values, which may name files too.
                keys::absolutize_paths(&mut ts, &task_dir);
                let text = toml::to_string(&ts)
                    .map_err(|e| err(path, format!("point {point}: cannot write its task: {e}")))?;
                let id = jobs.len();
                Task::parse(&text, &task_path.display().to_string(), &task_dir).map_err(|e| {
                    let at: Vec<String> = f
                        .vary
                        .iter()
                        .zip(&params)
                        .map(|(v, x)| format!("{} = {x}", v.label()))
                        .collect();
                    err(path, format!("job {id} ({}): {e}", at.join(", ")))
                })?;
                jobs.push(JobSpec {
                    id,
                    point,
                    start,
                    seed,
                    params: params.clone(),
                });
                tasks.push(text);
            }
        }
        let sweep_file = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
        Ok(Sweep {
            manifest: Manifest {
                sweep_file: sweep_file.display().to_string(),
                task: task_path.display().to_string(),
                description: f.description.clone(),
                keys: f.vary.iter().map(VarySpec::label).collect(),
                starts: f.starts,
                seed: f.seed,
                perturb: f.perturb.clone(),
                limits,
                jobs,
                software_version: env!("CARGO_PKG_VERSION").into(),
            },
            tasks,
        })
    }
}

/// The ChaCha8 streams of a sweep's seed: random samples, then multi-start seeds.
const SAMPLES_STREAM: u64 = 1;
const STARTS_STREAM: u64 = 2;

/// The values of each `[[vary]]`, in order.
fn expand_values(
    path: &Path,
    f: &SweepFile,
    table: &toml::Table,
) -> Result<Vec<Vec<toml::Value>>, String> {
    let mut samples = rand_chacha::ChaCha8Rng::seed_from_u64(f.seed);
    samples.set_stream(SAMPLES_STREAM);
    let mut out = Vec::new();
    for (i, v) in f.vary.iter().enumerate() {
        let at = |m: String| err(path, format!("vary[{i}] key '{}': {m}", v.label()));
        let list = v.key.list();
        if list.is_empty() || list.iter().any(|k| k.trim().is_empty()) {
            return Err(at("a key is empty".into()));
        }
        let earlier: Vec<&str> = f.vary[..i].iter().flat_map(|w| w.key.list()).collect();
        if let Some(k) = list
            .iter()
            .enumerate()
            .find(|(j, k)| earlier.contains(k) || list[..*j].contains(k))
        {
            return Err(at(format!("'{}' is varied twice", k.1)));
        }
        if f.vary[..i].iter().any(|w| w.label() == v.label()) {
            return Err(at("two [[vary]] entries have this name".into()));
        }
        // An integer key (e.g. `knots`) keeps integer values where a range lands on them.
        let integer = matches!(keys::get(table, list[0]), Some(toml::Value::Integer(_)));
        let number = |x: f64| {
            if integer && x.fract() == 0.0 && x.abs() < 9e15 {
                toml::Value::Integer(x as i64)
            } else {
                toml::Value::Float(x)
            }
        };
        let given = [v.values.is_some(), v.range.is_some(), v.random.is_some()];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(at("give exactly one of values, range and random".into()));
        }
        let count = v
            .range
            .as_ref()
            .map(|r| r.count)
            .or(v.random.as_ref().map(|r| r.count))
            .unwrap_or(0);
        if count > MAX_JOBS {
            return Err(at(format!(
                "count {count}: more than the {MAX_JOBS} jobs a sweep may have"
            )));
        }
        let vs: Vec<toml::Value> = if let Some(list) = &v.values {
            for x in list {
                keys::check_finite(x).map_err(at)?;
            }
            list.clone()
        } else if let Some(r) = &v.range {
            if !(r.from.is_finite() && r.to.is_finite()) {
                return Err(at(format!(
                    "range: from {} and to {} must be finite",
                    r.from, r.to
                )));
            }
            if r.count == 0 || (r.count == 1 && r.from != r.to) {
                return Err(at(format!(
                    "range: count {} must be at least 2 (or 1 with from = to)",
                    r.count
                )));
            }
            (0..r.count)
                .map(|k| {
                    let s = if r.count > 1 {
                        k as f64 / (r.count - 1) as f64
                    } else {
                        0.0
                    };
                    number(if k + 1 == r.count {
                        r.to
                    } else {
                        r.from + s * (r.to - r.from)
                    })
                })
                .collect()
        } else {
            let r = v.random.as_ref().expect("one of the three");
            if !(r.lower.is_finite() && r.upper.is_finite() && r.lower < r.upper) {
                return Err(at(format!(
                    "random: lower {} must be below upper {} (both finite)",
                    r.lower, r.upper
                )));
            }
            (0..r.count)
                .map(|_| {
                    let unit = (samples.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    toml::Value::Float(r.lower + unit * (r.upper - r.lower))
                })
                .collect()
        };
        if vs.is_empty() {
            return Err(at("has no values".into()));
        }
        out.push(vs);
    }
    Ok(out)
}

/// The folder of job `id`.
pub fn job_dir(dir: &Path, id: usize) -> PathBuf {
    dir.join("jobs").join(format!("{id:04}"))
}

impl Manifest {
    /// Read `DIR/sweep.json`.
    pub fn read(dir: &Path) -> Result<Manifest, String> {
        let f = dir.join("sweep.json");
        let text = std::fs::read_to_string(&f).map_err(|e| {
            format!(
                "{}: cannot read ({e}): is {} a sweep folder made by `ctopt sweep`?",
                f.display(),
                dir.display()
            )
        })?;
        serde_json::from_str(&text)
            .map_err(|e| format!("{}: not a sweep manifest: {e}", f.display()))
    }

    /// The point's values as `key = value` text.
    pub fn describe(&self, j: &JobSpec) -> String {
        let mut parts: Vec<String> = self
            .keys
            .iter()
            .zip(&j.params)
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        if self.starts > 1 {
            parts.push(format!("start {}", j.start));
        }
        parts.join(", ")
    }
}

/// Write the sweep folder: `sweep.json` and every job's `task.toml`. A folder that already
/// holds a sweep must hold this one (same jobs and tasks): then nothing is rewritten and
/// finished jobs stay finished.
pub fn prepare(sweep: &Sweep, dir: &Path) -> Result<(), String> {
    if dir.exists() && !dir.is_dir() {
        return Err(format!(
            "--out {}: is a file, not a directory",
            dir.display()
        ));
    }
    let mpath = dir.join("sweep.json");
    if dir.is_dir() && !mpath.exists() {
        // Only a folder this command left half-made (jobs/ without the manifest) is reused.
        let foreign: Vec<String> = std::fs::read_dir(dir)
            .map_err(|e| format!("--out {}: {e}", dir.display()))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n != "jobs" && !n.ends_with(".tmp"))
            .collect();
        if !foreign.is_empty() {
            return Err(format!(
                "--out {}: exists and is not a sweep folder (it holds {}); give a new or empty folder",
                dir.display(),
                foreign.join(", ")
            ));
        }
    }
    remove_temporaries(dir);
    if mpath.exists() {
        let old = Manifest::read(dir)?;
        // Job identities and task texts; the values are in the texts (and floats read back
        // from JSON are not compared).
        let ident = |j: &JobSpec| (j.id, j.point, j.start, j.seed);
        let same = old
            .jobs
            .iter()
            .map(ident)
            .eq(sweep.manifest.jobs.iter().map(ident))
            && old.keys == sweep.manifest.keys
            && old.limits == sweep.manifest.limits
            && (0..sweep.tasks.len()).all(|i| {
                std::fs::read_to_string(job_dir(dir, i).join("task.toml"))
                    .ok()
                    .as_deref()
                    == Some(sweep.tasks[i].as_str())
            });
        if !same {
            return Err(format!(
                "--out {}: holds a different sweep (made from {}); its jobs or tasks differ \
                 from {}'s: choose another --out or remove that folder",
                dir.display(),
                old.sweep_file,
                sweep.manifest.sweep_file
            ));
        }
        return Ok(());
    }
    for (i, text) in sweep.tasks.iter().enumerate() {
        crate::io::write_atomic(&job_dir(dir, i).join("task.toml"), text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", job_dir(dir, i).display()))?;
    }
    // The manifest last: a folder without it is rewritten in full on the next run.
    crate::io::write_json(&mpath, &sweep.manifest)
}

/// Remove the temporary files of writes that a killed run did not finish (`.NAME.PID.tmp`,
/// `io::write_atomic`) from the sweep folder.
fn remove_temporaries(dir: &Path) {
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if name.starts_with('.') && name.ends_with(".tmp") && e.path().is_file() {
                // `.NAME.PID.tmp`: a file of a process that is still writing stays.
                let pid = name
                    .trim_end_matches(".tmp")
                    .rsplit('.')
                    .next()
                    .unwrap_or("");
                if !Path::new("/proc").join(pid).exists() || pid.is_empty() {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}
