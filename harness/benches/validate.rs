//! Timing of `ctopt validate` on a 2 s gait-like plan: a flamingo rollout of 200 knot
//! intervals at h = 0.01 (LCP stepper, the rapier bench's swaying inputs) packaged as a plan,
//! validated in both engines (lcp 1 step, rapier 4 steps per interval), metrics and MCAP.
//! Run with `cargo bench -p harness --bench validate`.

use harness::engines;
use harness::validate::{mcap_out, plan_from_rollout, validate, Options};
use simulator::rollout::{simulate, InputSchedule};
use std::time::Instant;

fn main() {
    let m = robots::builtin("flamingo").expect("flamingo model");
    let mut q0 = vec![0.0; m.dof()];
    let q = |name: &str| m.coordinate(name).expect("coordinate");
    for side in ["left", "right"] {
        q0[q(&format!("{side}_knee"))] = -0.3;
        q0[q(&format!("{side}_hip"))] = 0.15;
        q0[q(&format!("{side}_ankle"))] = 0.15;
    }
    q0[q("base_z")] = 0.42 * (0.15f64).cos() * 2.0 + 0.04;
    let v0 = vec![0.0; m.dof()];
    let (h, n) = (0.01, 200);
    let inputs: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            let s = (2.0 * std::f64::consts::PI * k as f64 * h).sin();
            vec![5.0 * s, -10.0, 2.0, -5.0 * s, -10.0, 2.0]
        })
        .collect();
    let r = simulate(
        &m,
        &q0,
        &v0,
        &InputSchedule::PerStep(inputs),
        h,
        n,
        &engines::lcp::default_stepper(),
    )
    .expect("rollout");
    // The rollout uses the replay's own settings (end-of-step evaluation), as a plan would.
    let p = plan_from_rollout(&m, &r, "flamingo sway (bench)");
    let raw = serde_json::to_value(&p).unwrap();
    let opts = Options {
        engines: engines::all(),
        explicit: true,
        ..Options::default()
    };
    let mut best = (f64::INFINITY, f64::INFINITY);
    for run in 0..5 {
        let t0 = Instant::now();
        let o = validate(&m, &p, "bench", &opts).expect("validate");
        let t1 = Instant::now();
        let bytes = mcap_out::mcap_bytes(&m, &o, &raw).expect("mcap");
        let t2 = Instant::now();
        let (tv, tm) = ((t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64());
        best = (best.0.min(tv + tm), best.1.min(tm));
        let engines: Vec<String> = o
            .report
            .engines
            .iter()
            .map(|e| {
                format!(
                    "{} {:.1} ms (drift max {:.2e}, modes {:.0}%)",
                    e.engine,
                    e.wall_time_s * 1e3,
                    e.drift.as_ref().map_or(f64::NAN, |d| d.position.max),
                    100.0 * e.modes.as_ref().map_or(f64::NAN, |m| m.min)
                )
            })
            .collect();
        println!(
            "run {run}: validate {:.1} ms [{}], MCAP {:.1} ms ({} kB)",
            tv * 1e3,
            engines.join("; "),
            tm * 1e3,
            bytes.len() / 1024
        );
    }
    println!("validate, flamingo 2 s at h = {h} in lcp + rapier, metrics + MCAP: best {:.1} ms (MCAP {:.1} ms)", best.0 * 1e3, best.1 * 1e3);
}
