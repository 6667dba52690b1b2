//! `ctopt sweep`: command-line arguments and drivers.

use super::report::{self, Collected};
use super::slurm::{self, SlurmOptions};
use super::{job, local, prepare, Manifest, Sweep};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `ctopt sweep`.
#[derive(clap::Args, Debug)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep file (TOML; see docs/sweeps.md).
    #[arg(required = true)]
    pub sweep: Option<PathBuf>,
    /// The sweep folder: sweep.json, jobs/NNNN/, summary.csv, report.md. Re-running the same
    /// sweep into it runs only the jobs that have not finished.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Jobs run at once [default: the available cores]; each solve is single-threaded.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Instead of running here, write DIR/sweep.sbatch (a Slurm job array of the unfinished
    /// jobs) and submit it with sbatch.
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: only write DIR/sweep.sbatch.
    #[arg(long, requires = "slurm")]
    pub no_submit: bool,
    /// With --slurm: the partition (`#SBATCH --partition`).
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// With --slurm: the wall-time limit of each array task (`#SBATCH --time`, e.g. 00:30:00).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
    /// With --slurm: at most N array tasks at once (`--array=...%N`).
    #[arg(long, requires = "slurm", value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub throttle: Option<u32>,
    /// With --slurm: memory per array task (`#SBATCH --mem`, e.g. 2G).
    #[arg(long, requires = "slurm")]
    pub mem: Option<String>,
    /// With --slurm: the ctopt binary the array tasks run [default: this one]; it must be
    /// reachable at that path on the compute nodes.
    #[arg(long, requires = "slurm", value_name = "PATH")]
    pub ctopt: Option<String>,
}

#[derive(clap::Subcommand, Debug)]
pub enum SweepAction {
    /// Run one job of a sweep folder, as the local runner does (what each Slurm array task
    /// runs); a finished job is left alone unless --force.
    RunOne {
        /// The sweep folder.
        dir: PathBuf,
        /// The job's id (its folder jobs/NNNN; $SLURM_ARRAY_TASK_ID).
        id: usize,
        /// Run it again even if it has finished.
        #[arg(long)]
        force: bool,
    },
    /// Build summary.csv, report.md and the plots of a sweep folder from the jobs that have
    /// finished; exit 1 when some have not.
    Collect {
        /// The sweep folder.
        dir: PathBuf,
    },
}

/// `ctopt sweep ...`.
pub fn run(a: &SweepArgs) -> ExitCode {
    let res = match &a.action {
        Some(SweepAction::RunOne { dir, id, force }) => run_one(dir, *id, *force),
        Some(SweepAction::Collect { dir }) => collect(dir),
        None => match (&a.sweep, &a.out) {
            (Some(s), Some(o)) if a.slurm => submit(s, o, a),
            (Some(s), Some(o)) => run_local(s, o, a.jobs),
            _ => Err("give a sweep file and --out DIR".into()),
        },
    };
    match res {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("ctopt sweep: {e}");
            ExitCode::from(2)
        }
    }
}

/// Load the sweep and write (or check) its folder; the folder's absolute path.
fn open(sweep: &Path, out: &Path) -> Result<(Sweep, PathBuf), String> {
    let s = Sweep::load(sweep)?;
    prepare(&s, out)?;
    let dir = std::fs::canonicalize(out).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok((s, dir))
}

fn run_local(sweep: &Path, out: &Path, jobs: Option<u32>) -> Result<bool, String> {
    let (s, dir) = open(sweep, out)?;
    let threads = match jobs {
        Some(n) => n as usize,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let m = &s.manifest;
    let st = local::run(&dir, m, threads, true)?;
    let c = Collected::read(&dir)?;
    report::write(&dir, &c)?;
    for (id, e) in &st.errors {
        eprintln!("ctopt sweep: job {id:04} could not run: {e}");
    }
    let missing = c.missing();
    if !st.elsewhere.is_empty() {
        eprintln!(
            "ctopt sweep: jobs {} are being run by another process; left to it",
            slurm::id_ranges(&st.elsewhere)
        );
    }
    println!(
        "{}: {} jobs ({} points x {} starts): {} had finished, {} ran now on {threads} threads in {:.1} s ({} not at a strictly feasible optimum){}; wrote {} and {}",
        sweep.display(),
        m.jobs.len(),
        c.points.len(),
        m.starts,
        st.skipped,
        st.ran.len(),
        st.wall_time_s,
        st.failed,
        if missing.is_empty() {
            String::new()
        } else {
            format!("; {} unfinished: {}", missing.len(), slurm::id_ranges(&missing))
        },
        dir.join("summary.csv").display(),
        dir.join("report.md").display()
    );
    Ok(missing.is_empty())
}

fn submit(sweep: &Path, out: &Path, a: &SweepArgs) -> Result<bool, String> {
    let (s, dir) = open(sweep, out)?;
    let todo = local::unfinished(&dir, &s.manifest)?;
    if todo.is_empty() {
        println!(
            "{}: every job has finished; nothing to submit (ctopt sweep collect {})",
            dir.display(),
            dir.display()
        );
        return Ok(true);
    }
    let o = SlurmOptions {
        partition: a.partition.clone(),
        time: a.time.clone(),
        throttle: a.throttle.map(|n| n as usize),
        mem: a.mem.clone(),
        ctopt: a.ctopt.clone(),
    };
    let script = slurm::write_script(&dir, &todo, &o)?;
    if a.no_submit {
        println!(
            "wrote {} ({} array tasks: {}); submit it with `sbatch {}`",
            script.display(),
            todo.len(),
            slurm::id_ranges(&todo),
            script.display()
        );
        return Ok(true);
    }
    let id = slurm::submit(&script)?;
    println!(
        "submitted Slurm job array {id} ({} tasks: {}) from {}; follow it with `squeue -j {id}`, then `ctopt sweep collect {}`",
        todo.len(),
        slurm::id_ranges(&todo),
        script.display(),
        dir.display()
    );
    Ok(true)
}

fn run_one(dir: &Path, id: usize, force: bool) -> Result<bool, String> {
    let m = Manifest::read(dir)?;
    let Some(j) = m.jobs.get(id) else {
        return Err(format!(
            "{}: job {id}: the sweep has jobs 0..{}",
            dir.display(),
            m.jobs.len().saturating_sub(1)
        ));
    };
    if !force {
        if let Some(r) = job::JobResult::read(dir, id)? {
            println!("already finished: {}", local::describe(&m, &r));
            return Ok(true);
        }
    }
    match job::run(dir, &m, j, force)? {
        Some(r) => println!("{}", local::describe(&m, &r)),
        None => println!(
            "job {id:04}: another process is running it (or has just finished it); skipped"
        ),
    }
    Ok(true)
}

fn collect(dir: &Path) -> Result<bool, String> {
    let c = Collected::read(dir)?;
    report::write(dir, &c)?;
    let missing = c.missing();
    let ok = c
        .results
        .iter()
        .flatten()
        .filter(|r| r.feasible_optimum(c.manifest.limits.max_residual))
        .count();
    println!(
        "{}: {} of {} jobs finished ({ok} at a strictly feasible optimum){}; wrote {} and {}",
        dir.display(),
        c.results.len() - missing.len(),
        c.results.len(),
        if missing.is_empty() {
            String::new()
        } else {
            format!(
                "; unfinished: {} (submit them again with the same `ctopt sweep ... --slurm`)",
                slurm::id_ranges(&missing)
            )
        },
        dir.join("summary.csv").display(),
        dir.join("report.md").display()
    );
    Ok(missing.is_empty())
}
