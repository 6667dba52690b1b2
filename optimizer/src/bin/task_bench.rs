//! Planning speed per task:
//! `cargo run --release -p optimizer --bin task_bench -- [--qp reduced|clarabel] [TASK.toml ...]`
//! (default: every shipped task that plans to optimal from its own guess; `--qp` overrides the
//! QPs' interior point of every task, for side-by-side runs). Prints a Markdown
//! table: per task the status, objective, SQP iterations over all stages, wall time, the
//! shares of time in the QP solver and in function and derivative evaluation, the QPs (of
//! them by the active-set shortcut), the strong-stationarity residual of the MPCC and the
//! peak resident memory of the solve. Each task runs in its own child process (this binary
//! with `--one TASK`), so that its peak memory (`VmHWM` of /proc/self/status, Linux) is its
//! own. `docs/results.sh` runs it for docs/results.md and the README.

use optimizer::sqp::QpMethod;
use optimizer::transcription::{plan, settings_for, Task};
use std::path::PathBuf;

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut method = None;
    if let Some(i) = args.iter().position(|a| a == "--qp") {
        method = match args.get(i + 1).map(String::as_str) {
            Some("reduced") => Some(QpMethod::Reduced),
            Some("clarabel") => Some(QpMethod::Clarabel),
            other => {
                eprintln!("--qp takes reduced or clarabel, not {other:?}");
                std::process::exit(2);
            }
        };
        args.drain(i..i + 2);
    }
    if let Some(i) = args.iter().position(|a| a == "--one") {
        let Some(path) = args.get(i + 1) else {
            eprintln!("--one takes a task file");
            std::process::exit(2);
        };
        run_one(&PathBuf::from(path), method);
        return;
    }
    let mut tasks: Vec<PathBuf> = args.into_iter().map(PathBuf::from).collect();
    if tasks.is_empty() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
        for t in [
            "brick_pt",
            "brick_blk",
            "hopper",
            "finger_spin",
            "finger_nogravity",
            "clutch_bounce",
            "gripper_lift_warm",
            "finger_far",
            "flamingo_effort",
        ] {
            tasks.push(root.join(format!("{t}.toml")));
        }
    }
    println!(
        "| task | status | objective | SQP iterations | time (s) | QP share (shortcut) | eval share | QPs (active set, fallback) | QP iterations | strong stationarity | peak memory (MB) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("cannot find this binary to run each task in a child: {e}");
            std::process::exit(2);
        }
    };
    for path in &tasks {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg("--one").arg(path);
        if let Some(m) = method {
            cmd.args([
                "--qp",
                if m == QpMethod::Reduced {
                    "reduced"
                } else {
                    "clarabel"
                },
            ]);
        }
        let name = path.file_stem().unwrap_or_default().to_string_lossy();
        match cmd.output() {
            Ok(o) if o.status.success() => print!("{}", String::from_utf8_lossy(&o.stdout)),
            Ok(o) => {
                eprint!("{}", String::from_utf8_lossy(&o.stderr));
                std::process::exit(o.status.code().unwrap_or(2));
            }
            Err(e) => println!("| {name} | error: cannot run the child: {e} | | | | | | | | | |"),
        }
    }
}

/// Plan one task and print its row, with this process's peak resident memory.
fn run_one(path: &std::path::Path, method: Option<QpMethod>) {
    let name = path.file_stem().unwrap_or_default().to_string_lossy();
    let lt = match Task::load(path) {
        Ok(lt) => lt,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let mut settings = settings_for(&lt);
    if let Some(m) = method {
        settings.sqp.qp_method = m;
    }
    match plan(&lt, &settings, None) {
        Ok(p) => {
            let t = p.solve_time_s.max(1e-12);
            println!(
                "| {name} | {} | {:.4} | {} | {:.2} | {:.0}% ({:.0}%) | {:.0}% | {} ({}, {}) | {} | {} | {} |",
                p.status,
                p.objective,
                p.iterations,
                p.solve_time_s,
                100.0 * p.qp_time_s / t,
                100.0 * p.stages.iter().map(|s| s.shortcut_time).sum::<f64>() / t,
                100.0 * p.eval_time_s / t,
                p.stages.iter().map(|s| s.qp_solves).sum::<usize>(),
                p.stages.iter().map(|s| s.active_set_solves).sum::<usize>(),
                p.stages.iter().map(|s| s.qp_fallbacks).sum::<usize>(),
                p.stages.iter().map(|s| s.qp_iterations).sum::<u64>(),
                p.stationarity
                    .as_ref()
                    .map_or("-".into(), |s| format!("{:.1e}", s.strong)),
                peak_memory_mb().map_or("-".into(), |m| format!("{m:.0}")),
            );
        }
        Err(e) => println!("| {name} | error: {e} | | | | | | | | | |"),
    }
}

/// This process's peak resident set size (MB), from `VmHWM` in /proc/self/status (Linux);
/// None elsewhere.
fn peak_memory_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
