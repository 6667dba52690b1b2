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
    let status = |bar: &ProgressBar| {
        bar.set_message(format!(
            "{} running, {} failed",
            running.load(Ordering::SeqCst),
            failed.load(Ordering::SeqCst)
        ))
    };
    status(&bar);
    let max_res = m.limits.max_residual;
    let outcomes: Vec<(usize, Result<Option<JobResult>, String>)> = pool.install(|| {
        todo.par_iter()
            .with_max_len(1)
            .map(|&id| {
                running.fetch_add(1, Ordering::SeqCst);
                status(&bar);
                let res = job::run(dir, m, &m.jobs[id], false);
                running.fetch_sub(1, Ordering::SeqCst);
                let line = match &res {
                    Ok(Some(r)) => {
                        if !r.feasible_optimum(max_res) {
                            failed.fetch_add(1, Ordering::SeqCst);
                        }
                        describe(m, r)
                    }
                    Ok(None) => format!(
                        "job {id:04}: another process runs it (or just finished it); left to it"
                    ),
                    Err(e) => {
                        failed.fetch_add(1, Ordering::SeqCst);
                        format!("job {id:04}: {e}")
                    }
                };
                bar.inc(1);
                if tty {
                    bar.println(line);
                } else if progress {
                    eprintln!(
                        "[{}/{} done, {} failed] {line}",
                        bar.position(),
                        todo.len(),
                        failed.load(Ordering::SeqCst)
                    );
                }
                status(&bar);
                (id, res)
            })
            .collect()
    });
    bar.finish_and_clear();
    for (id, res) in outcomes {
        match res {
            Ok(Some(_)) => stats.ran.push(id),
            Ok(None) => stats.elsewhere.push(id),
            Err(e) => stats.errors.push((id, e)),
        }
    }
    stats.failed = failed.load(Ordering::SeqCst);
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
