//! ctopt's SQP and IPOPT side by side, on identical NLPs (the same variables, constraints,
//! reformulation, derivatives and starting point; only the solver differs):
//!
//! ```text
//! cargo run --release -p optimizer --features ipopt --bin ipopt_bench -- table           # HS / MacMPEC
//! cargo run --release -p optimizer --features ipopt --bin ipopt_bench -- tasks [--ipopt-only] [TASK...]
//! ```
//! Tasks default to the benchmark problems of `docs/benchmarks.md` and the two finger tasks. Each
//! is solved four ways: our MPCC driver with the task's schedule, ours with `eps = 0`
//! directly, IPOPT through the slack form with the same schedule warm-started (for the
//! benchmark tasks `1e-2, 1e-4, 1e-6, 0`), and IPOPT with `eps = 0` directly. Residuals are recomputed from
//! the returned trajectory with the robot model (as `plan.json`'s).

use optimizer::ipopt::{solve_mpcc_ipopt, IpoptSettings};
use optimizer::problems::{hs, macmpec, TestProblem};
use optimizer::transcription::{plan, settings_for, Plan, Task, Transcription};
use optimizer::{solve_mpcc, MpccSettings, Reformulation, SqpStatus};
use std::path::PathBuf;

const SCHEDULE: [f64; 4] = [1e-2, 1e-4, 1e-6, 0.0];

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("table") => table(),
        Some("tasks") => tasks(&args[1..]),
        _ => {
            eprintln!("usage: ipopt_bench table | tasks [TASK.toml ...]");
            std::process::exit(2);
        }
    }
}

fn solved(p: &TestProblem, status_ok: bool, f: f64, x: &[f64]) -> bool {
    status_ok && (f - p.fstar).abs() <= 1e-6 * p.fstar.abs().max(1.0) && p.eval_violation(x) <= 1e-6
}

fn table() {
    println!("| problem | f* | ctopt status | ctopt iters | ctopt ms | IPOPT status (schedule) | IPOPT iters | IPOPT ms | IPOPT status (eps = 0) | iters | ms |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let (mut ours_ok, mut ip_ok, mut ip0_ok, mut total) = (0, 0, 0, 0);
    let st = IpoptSettings::default();
    for p in hs::all().into_iter().chain(macmpec::all()) {
        total += 1;
        let r = solve_mpcc(&p.builder, &MpccSettings::default());
        let ok = solved(&p, r.status() == SqpStatus::Optimal, r.objective, &r.x);
        ours_ok += ok as usize;
        let has_c = !p.builder.complementarities.is_empty();
        let sched: &[f64] = if has_c { &SCHEDULE } else { &[0.0] };
        let run = |s: &[f64]| match solve_mpcc_ipopt(&p.builder, Reformulation::Slack, s, &st) {
            Ok(i) => {
                let ok = solved(&p, i.status.converged(), i.objective, &i.x);
                let why = if ok {
                    String::new()
                } else {
                    format!(
                        " (not solved: f = {:.6}, violation {:.1e})",
                        i.objective,
                        p.eval_violation(&i.x)
                    )
                };
                (
                    ok,
                    format!("{:?}{why}", i.status),
                    i.iterations,
                    1e3 * i.time,
                )
            }
            Err(e) => (false, format!("error: {e}"), 0, 0.0),
        };
        let a = run(sched);
        ip_ok += a.0 as usize;
        let b = if has_c { run(&[0.0]) } else { a.clone() };
        ip0_ok += b.0 as usize;
        let mark = |ok: bool| if ok { "" } else { " (not solved)" };
        println!(
            "| {} | {:.6} | {:?}{} | {} | {:.2} | {} | {} | {:.2} | {} | {} | {:.2} |",
            p.name,
            p.fstar,
            r.status(),
            mark(ok),
            r.iterations,
            1e3 * r.time,
            a.1,
            a.2,
            a.3,
            b.1,
            b.2,
            b.3
        );
    }
    println!("\nsolved (status, f to 1e-6 relative, violation 1e-6): ctopt {ours_ok}/{total}, IPOPT schedule {ip_ok}/{total}, IPOPT eps = 0 {ip0_ok}/{total}");
}

fn tasks(args: &[String]) {
    // `--ipopt-only`: skip ctopt's solves (for tasks where they run into their time limit).
    let ipopt_only = args.iter().any(|a| a == "--ipopt-only");
    // `--write DIR`: IPOPT's scheduled solution of each task as DIR/TASK.json (a plan file,
    // usable as `[guess] kind = "file"`).
    let write_dir = args
        .iter()
        .position(|a| a == "--write")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    let mut paths: Vec<PathBuf> = args
        .iter()
        .filter(|a| !a.starts_with("--") && Some(PathBuf::from(a)) != write_dir)
        .map(PathBuf::from)
        .collect();
    if paths.is_empty() {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
        for t in [
            "brick_pt",
            "brick_blk",
            "hopper",
            "finger_nogravity",
            "finger_spin",
        ] {
            paths.push(root.join(format!("{t}.toml")));
        }
    }
    println!("| task | solver | eps | status | objective | max abs(G H) | max abs(min(G, H)) | dynamics | iterations | time (s) | eval share |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for path in &paths {
        let name = path
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let lt = match Task::load(path) {
            Ok(lt) => lt,
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        };
        for direct in [false, true].into_iter().filter(|_| !ipopt_only) {
            let mut s = settings_for(&lt);
            if direct {
                s.eps_schedule = vec![0.0];
            }
            let label = if direct { "0" } else { "schedule" };
            match plan(&lt, &s, None) {
                Ok(p) => row(
                    &name,
                    "ctopt SQP",
                    label,
                    p.status.as_str(),
                    &p,
                    p.eval_time_s,
                ),
                Err(e) => println!("| {name} | ctopt SQP | {label} | error: {e} | | | | | | | |"),
            }
        }
        for direct in [false, true] {
            let tr = match Transcription::with_guess(&lt) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!("{e}");
                    std::process::exit(2);
                }
            };
            let task_schedule = settings_for(&lt).eps_schedule;
            let sched: &[f64] = if direct { &[0.0] } else { &task_schedule };
            let label = if direct { "0" } else { "schedule" };
            let st = IpoptSettings {
                max_cpu_time: 300.0,
                ..Default::default()
            };
            match solve_mpcc_ipopt(&tr.builder, Reformulation::Slack, sched, &st) {
                Ok(r) => {
                    let mut p = tr.extract(&r.x);
                    p.task = path.display().to_string();
                    p.status = r.status.as_sqp_status();
                    p.message = format!("IPOPT: {:?}", r.status);
                    p.solver = "ipopt".into();
                    p.objective = r.objective;
                    p.iterations = r.iterations;
                    p.solve_time_s = r.time;
                    if let (Some(dir), false) = (&write_dir, direct) {
                        let f = dir.join(format!("{name}.json"));
                        let text = serde_json::to_string(&p).expect("a plan serialises");
                        // Written whole or not at all: a temporary file, then a rename.
                        let tmp = f.with_extension("json.tmp");
                        let written = std::fs::create_dir_all(dir)
                            .and_then(|_| std::fs::write(&tmp, text))
                            .and_then(|_| std::fs::rename(&tmp, &f));
                        if let Err(e) = written {
                            eprintln!("{}: {e}", f.display());
                        }
                    }
                    row(
                        &name,
                        "IPOPT",
                        label,
                        &format!("{:?}", r.status),
                        &p,
                        r.eval_time,
                    );
                }
                Err(e) => println!("| {name} | IPOPT | {label} | error: {e} | | | | | | | |"),
            }
        }
    }
}

/// One table row: the plan's objective, residuals recomputed from its trajectory, iterations
/// and time, and the share of that time in function and derivative evaluation.
fn row(name: &str, solver: &str, eps: &str, status: &str, p: &Plan, eval_time: f64) {
    println!(
        "| {name} | {solver} | {eps} | {status} | {:.4} | {:.1e} | {:.1e} | {:.1e} | {} | {:.2} | {:.0}% |",
        p.objective,
        p.residuals.complementarity,
        p.residuals.complementarity_min,
        p.residuals.dynamics,
        p.iterations,
        p.solve_time_s,
        100.0 * eval_time / p.solve_time_s.max(1e-12)
    );
}
