//! Benchmarks of the SQP solver.
//!
//! ```text
//! cargo run --release -p optimizer --bin sqp_bench              # everything
//! cargo run --release -p optimizer --bin sqp_bench -- scaling   # trajectory N = 25..400
//! cargo run --release -p optimizer --bin sqp_bench -- table     # HS / MacMPEC table
//! cargo run --release -p optimizer --bin sqp_bench -- compare   # settings comparison
//! cargo run --release -p optimizer --bin sqp_bench -- probe     # the first 2 iterations per N
//! SQP_BENCH_VERBOSE=1 ./target/release/sqp_bench single 400     # one N, with the SQP log
//! ```
use std::process::Command;
use std::time::Instant;

use optimizer::problems::{hs, macmpec, synthetic, TestProblem};
use optimizer::*;

fn vm_hwm_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// One trajectory solve in this process; prints a machine-readable line.
fn single(n: usize, hessian: HessianMode) {
    let base = vm_hwm_kb();
    let t = synthetic::swing_up(n);
    let mut st = MpccSettings::default();
    st.sqp.hessian = hessian;
    st.sqp.max_iter = 1000;
    st.sqp.verbose = std::env::var_os("SQP_BENCH_VERBOSE").is_some();
    let t0 = Instant::now();
    let r = solve_mpcc(&t.builder, &st);
    let wall = t0.elapsed().as_secs_f64();
    // Over all stages: the QP's cost per interior-point iteration (the linear algebra) and
    // how many interior-point iterations one SQP iteration needs.
    let (qp_time, ipm) = (r.qp_time(), r.qp_iterations().max(1));
    let iters = r.iterations.max(1);
    // The largest QP of the solve (a relaxed stage's; the pieces' are smaller).
    let size = r
        .stages
        .iter()
        .map(|s| s.qp_size)
        .max_by_key(|q| q.factor_nonzeros)
        .unwrap_or_default();
    println!(
        "RESULT n={} vars={} status={:?} iters={} time={:.4} per_iter_ms={:.4} per_ipm_ms={:.4} ipm_per_iter={:.2} qp_share={:.3} eval_share={:.3} hwm_kb={} base_kb={} f={:.6} compl={:.2e} as_share={:.3} kkt_dim={} kkt_nnz={} factor_nnz={}",
        n,
        t.builder.num_vars(),
        r.status(),
        r.iterations,
        wall,
        1e3 * wall / iters as f64,
        1e3 * qp_time / ipm as f64,
        ipm as f64 / iters as f64,
        qp_time / r.time.max(1e-12),
        r.eval_time() / r.time.max(1e-12),
        vm_hwm_kb(),
        base,
        r.objective,
        r.complementarity,
        r.active_set_solves() as f64 / r.qp_solves().max(1) as f64,
        size.variables + size.rows,
        size.kkt_nonzeros,
        size.factor_nonzeros
    );
}

fn parse(line: &str, key: &str) -> f64 {
    line.split_whitespace()
        .find_map(|t| t.strip_prefix(&format!("{key}=")))
        .and_then(|v| v.parse().ok())
        .unwrap_or(f64::NAN)
}

fn scaling(hessian: &str) {
    println!("Trajectory swing-up (pendulum + contact mass), per-knot blocks, Hessian = {hessian}");
    println!(
        "{:>5} {:>7} {:>18} {:>6} {:>9} {:>12} {:>12} {:>10} {:>8} {:>8} {:>10} {:>8} {:>8} {:>9} {:>10}",
        "N",
        "vars",
        "status",
        "iters",
        "time[s]",
        "ms/iter",
        "ms/IPM-it",
        "IPM/iter",
        "qp%",
        "eval%",
        "VmHWM[MB]",
        "AS-QPs",
        "KKT dim",
        "KKT nnz",
        "LDL' nnz"
    );
    let exe = std::env::current_exe().unwrap();
    let mut pts = Vec::new();
    let mut fill = Vec::new();
    for n in [25usize, 50, 100, 200, 400] {
        let out = Command::new(&exe)
            .args(["single", &n.to_string(), hessian])
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&out.stdout);
        let Some(line) = s.lines().find(|l| l.starts_with("RESULT")) else {
            println!("{n}: failed: {}", String::from_utf8_lossy(&out.stderr));
            continue;
        };
        let status = line
            .split_whitespace()
            .find_map(|t| t.strip_prefix("status="))
            .unwrap_or("?")
            .to_string();
        let per = parse(line, "per_iter_ms");
        let hwm = parse(line, "hwm_kb") / 1024.0;
        println!(
            "{:>5} {:>7} {:>18} {:>6} {:>9.3} {:>12.3} {:>12.4} {:>10.1} {:>7.1}% {:>7.1}% {:>10.1} {:>7.1}% {:>8} {:>9} {:>10}",
            n,
            parse(line, "vars"),
            status,
            parse(line, "iters"),
            parse(line, "time"),
            per,
            parse(line, "per_ipm_ms"),
            parse(line, "ipm_per_iter"),
            100.0 * parse(line, "qp_share"),
            100.0 * parse(line, "eval_share"),
            hwm,
            100.0 * parse(line, "as_share"),
            parse(line, "kkt_dim"),
            parse(line, "kkt_nnz"),
            parse(line, "factor_nnz")
        );
        pts.push((n as f64, per, hwm, parse(line, "per_ipm_ms")));
        fill.push((n as f64, parse(line, "factor_nnz")));
    }
    let fit = |ys: Vec<(f64, f64)>| {
        let k = ys.len() as f64;
        let (sx, sy) = ys
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0.ln(), a.1 + p.1.ln()));
        let (mx, my) = (sx / k, sy / k);
        let num: f64 = ys.iter().map(|p| (p.0.ln() - mx) * (p.1.ln() - my)).sum();
        let den: f64 = ys.iter().map(|p| (p.0.ln() - mx).powi(2)).sum();
        num / den
    };
    if pts.len() >= 2 {
        println!(
            "fitted exponent of time per SQP iteration vs N: {:.3}",
            fit(pts.iter().map(|p| (p.0, p.1)).collect())
        );
        println!(
            "fitted exponent of time per QP interior-point iteration vs N: {:.3}",
            fit(pts.iter().map(|p| (p.0, p.3)).collect())
        );
        println!(
            "fitted exponent of peak memory (VmHWM) vs N:   {:.3}",
            fit(pts.iter().map(|p| (p.0, p.2)).collect())
        );
        println!(
            "fitted exponent of the KKT factor's nonzeros vs N: {:.3}",
            fit(fill)
        );
    }
}

fn solve_ok(p: &TestProblem, st: &MpccSettings) -> (bool, MpccResult) {
    let r = solve_mpcc(&p.builder, st);
    let tol = 1e-6 * p.fstar.abs().max(1.0);
    let ok = r.status() == SqpStatus::Optimal
        && (r.objective - p.fstar).abs() <= tol
        && p.eval_violation(&r.x) <= 1e-6;
    (ok, r)
}

fn table() {
    println!(
        "{:<12} {:>18} {:>16} {:>16} {:>6} {:>10}",
        "problem", "status", "f", "f*", "iters", "time[ms]"
    );
    for p in hs::all().into_iter().chain(macmpec::all()) {
        let (ok, r) = solve_ok(&p, &MpccSettings::default());
        println!(
            "{:<12} {:>18} {:>16.9} {:>16.9} {:>6} {:>10.3}{}",
            p.name,
            format!("{:?}", r.status()),
            r.objective,
            p.fstar,
            r.iterations,
            1e3 * r.time,
            if ok { "" } else { "  <- not solved" }
        );
    }
}

fn compare() {
    let configs: Vec<(&str, MpccSettings)> = {
        let d = MpccSettings::default();
        let mut v = vec![("default (exact, slack, eps [1e-2,1e-4,0])", d.clone())];
        let mut s = d.clone();
        s.sqp.hessian = HessianMode::Bfgs;
        v.push(("damped block BFGS", s));
        let mut s = d.clone();
        s.sqp.convexify_jtj = false;
        v.push(("exact, delta*I only", s));
        let mut s = d.clone();
        s.reformulation = Reformulation::Product;
        v.push(("product form", s));
        let mut s = d.clone();
        s.reformulation = Reformulation::Penalty;
        v.push(("penalty form", s));
        let mut s = d.clone();
        s.eps_schedule = vec![0.0];
        v.push(("slack, eps [0] only", s));
        let mut s = d.clone();
        s.eps_schedule = vec![1e-2, 1e-4, 1e-6, 0.0];
        v.push(("slack, eps [1e-2,1e-4,1e-6,0]", s));
        let mut s = d.clone();
        s.branch_polish = false;
        v.push(("no branch polish", s));
        v
    };
    println!(
        "{:<44} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "configuration", "HS ok", "MPEC ok", "iters", "time[ms]", "traj100"
    );
    for (name, st) in configs {
        let (mut hs_ok, mut mp_ok, mut it, mut tm) = (0, 0, 0, 0.0);
        for p in hs::all() {
            let (ok, r) = solve_ok(&p, &st);
            hs_ok += ok as usize;
            it += r.iterations;
            tm += r.time;
        }
        for p in macmpec::all() {
            let (ok, r) = solve_ok(&p, &st);
            mp_ok += ok as usize;
            it += r.iterations;
            tm += r.time;
        }
        let t = synthetic::swing_up(100);
        let mut st2 = st.clone();
        st2.sqp.max_iter = 1000;
        let r = solve_mpcc(&t.builder, &st2);
        println!(
            "{:<44} {:>5}/{:<2} {:>5}/{:<2} {:>8} {:>10.1} {:>10}",
            name,
            hs_ok,
            hs::all().len(),
            mp_ok,
            macmpec::all().len(),
            it,
            1e3 * tm,
            format!("{:?}/{}it/{:.2}s", r.status(), r.iterations, r.time)
        );
    }
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    match a.get(1).map(|s| s.as_str()) {
        Some("single") => {
            let h = if a.get(3).map(|s| s.as_str()) == Some("bfgs") {
                HessianMode::Bfgs
            } else {
                HessianMode::Exact
            };
            single(a[2].parse().unwrap(), h)
        }
        Some("scaling") => scaling(a.get(2).map(|s| s.as_str()).unwrap_or("exact")),
        Some("table") => table(),
        Some("probe") => {
            // Fixed work: the first 2 SQP iterations of the eps = 1e-2 stage at each N (the
            // stage converges within 2-10 iterations depending on N, so more would not be
            // the same work).
            let mut pts = Vec::new();
            for n in [25usize, 50, 100, 200, 400] {
                let t = synthetic::swing_up(n);
                let mut st = MpccSettings {
                    eps_schedule: vec![1e-2],
                    branch_polish: false,
                    piecewise: false,
                    ..Default::default()
                };
                st.sqp.max_iter = 2;
                let r = solve_mpcc(&t.builder, &st);
                let per = 1e3 * r.sqp.time / r.sqp.iterations.max(1) as f64;
                pts.push((n as f64, per));
                println!(
                    "N={n:4} sqp_iters={} ms/sqp_iter={per:.3} qp_solves={} ipm_iters={} ms/ipm_iter={:.3} ms/qp={:.3} eval_ms/iter={:.3}",
                    r.sqp.iterations,
                    r.sqp.qp_solves,
                    r.sqp.qp_iterations,
                    1e3 * r.sqp.qp_time / r.sqp.qp_iterations.max(1) as f64,
                    1e3 * r.sqp.qp_time / r.sqp.qp_solves.max(1) as f64,
                    1e3 * r.sqp.eval_time / r.sqp.iterations.max(1) as f64
                );
            }
            let k = pts.len() as f64;
            let (mx, my) = pts
                .iter()
                .fold((0.0, 0.0), |a, p| (a.0 + p.0.ln() / k, a.1 + p.1.ln() / k));
            let num: f64 = pts.iter().map(|p| (p.0.ln() - mx) * (p.1.ln() - my)).sum();
            let den: f64 = pts.iter().map(|p| (p.0.ln() - mx).powi(2)).sum();
            println!(
                "fitted exponent of ms per SQP iteration (the first 2 iterations) vs N: {:.3}",
                num / den
            );
        }
        Some("compare") => compare(),
        _ => {
            scaling("exact");
            println!();
            table();
            println!();
            compare();
        }
    }
}
