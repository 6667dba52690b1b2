//! The local runner: the unfinished jobs of a sweep folder on a pool of threads, one job per
//! thread (each solve single-threaded), with a progress bar on a terminal and one line per
//! finished job otherwise.

use super::job::{self, JobResult};
use super::Manifest;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What a local run did.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    /// Jobs that had finished before this run (skipped).
    pub skipped: usize,
    /// Jobs this run ran.
    pub ran: Vec<usize>,
    /// Jobs another process was running (or had just finished): left to it.
    pub elsewhere: Vec<usize>,
    /// Of those, the ones that did not end at a strictly feasible optimum (or failed).
    pub failed: usize,
    /// Jobs that could not be run at all (their folder is broken), with the reason.
    pub errors: Vec<(usize, String)>,
    pub wall_time_s: f64,
}

/// The jobs of `dir` without a `result.json`.
pub fn unfinished(dir: &Path, m: &Manifest) -> Result<Vec<usize>, String> {
    let mut out = Vec::new();
    for j in &m.jobs {
        if JobResult::read(dir, j.id)?.is_none() {
            out.push(j.id);
        }
    }
    Ok(out)
}

/// Run the unfinished jobs of the sweep folder `dir` on `threads` threads.
pub fn run(dir: &Path, m: &Manifest, threads: usize, progress: bool) -> Result<RunStats, String> {
    let t0 = std::time::Instant::now();
    let todo = unfinished(dir, m)?;
    let mut stats = RunStats {
        skipped: m.jobs.len() - todo.len(),
        ..Default::default()
    };
    if todo.is_empty() {
        return Ok(stats);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .thread_name(|i| format!("ctopt-sweep-{i}"))
        .build()
        .map_err(|e| format!("cannot start {threads} worker threads: {e}"))?;
    let tty = progress && std::io::stderr().is_terminal();
    let bar = ProgressBar::with_draw_target(
        Some(todo.len() as u64),
        if tty {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} jobs done, {msg} [{elapsed_precise}, about {eta} left]",
        )
        .map_err(|e| e.to_string())?,
    );
    let running = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let status = |bar: &ProgressBar| {
        bar.set_message(format!(
            "{} running, {} failed",
            running.load(Ordering::SeqCst),
            failed.load(Ordering::SeqCst)
        ))
    };
    status(&bar);
    let max_res = m.limits.max_residual;
    let errors = Mutex::new(Vec::new());
    let ran = Mutex::new(Vec::new());
    let elsewhere = Mutex::new(Vec::new());
    pool.install(|| {
        todo.par_iter().with_max_len(1).for_each(|&id| {
            running.fetch_add(1, Ordering::SeqCst);
            status(&bar);
            let res = job::run(dir, m, &m.jobs[id], false);
            running.fetch_sub(1, Ordering::SeqCst);
            let line = match &res {
                Ok(Some(r)) => {
                    ran.lock().expect("no panics hold it").push(id);
                    if !r.feasible_optimum(max_res) {
                        failed.fetch_add(1, Ordering::SeqCst);
                    }
                    describe(m, r)
                }
                Ok(None) => {
                    elsewhere.lock().expect("no panics hold it").push(id);
                    format!(
                        "job {id:04}: another process runs it (or just finished it); left to it"
                    )
                }
                Err(e) => {
                    failed.fetch_add(1, Ordering::SeqCst);
                    errors
                        .lock()
                        .expect("no panics hold it")
                        .push((id, e.clone()));
                    format!("job {id:04}: {e}")
                }
            };
            let n = done.fetch_add(1, Ordering::SeqCst) + 1;
            if progress && !tty {
                eprintln!(
                    "[{n}/{} done, {} failed] {line}",
                    todo.len(),
                    failed.load(Ordering::SeqCst)
                );
            } else if tty {
                bar.println(line);
            }
            bar.inc(1);
            status(&bar);
        })
    });
    bar.finish_and_clear();
    stats.ran = ran.into_inner().expect("no panics hold it");
    stats.ran.sort_unstable();
    stats.elsewhere = elsewhere.into_inner().expect("no panics hold it");
    stats.failed = failed.load(Ordering::SeqCst);
    stats.errors = errors.into_inner().expect("no panics hold it");
    stats.wall_time_s = t0.elapsed().as_secs_f64();
    Ok(stats)
}

/// One line on a finished job.
pub fn describe(m: &Manifest, r: &JobResult) -> String {
    let j = &m.jobs[r.id];
    match (&r.summary, &r.error) {
        (Some(s), _) => format!(
            "job {:04} ({}): {}, objective {:.6}, {} iterations, max residual {:.1e}, {:.2} s",
            r.id,
            m.describe(j),
            s.status,
            s.objective,
            s.iterations,
            s.max_residual,
            r.wall_time_s
        ),
        (None, Some(e)) => format!("job {:04} ({}): error: {e}", r.id, m.describe(j)),
        (None, None) => format!("job {:04} ({}): no result", r.id, m.describe(j)),
    }
}
