//! Time-stepper speed: `cargo bench -p simulator --bench stepper`.
//!
//! Spring Flamingo standing on its four contacts under constant joint torques that hold it
//! up (a realistic contact LCP every step), then the same robot dropped from 0.3 m.

use simulator::rollout::{simulate, InputSchedule};
use simulator::stepper::{Stepper, StepperSettings};
use std::time::Instant;

fn main() {
    let model = robots::builtin("flamingo").expect("flamingo loads");
    let mut q = model.home();
    q[1] = 0.88;
    let v = vec![0.0; model.dof()];
    // Gravity-compensating torques for the standing pose are unknown in closed form; zero
    // torques let the robot sag onto its knee stops, which keeps all contacts and two limits
    // active: a harder LCP than quiet standing.
    let steps = 20_000;
    let h = 0.001;
    let mut st = Stepper::new(model.clone(), StepperSettings::default());
    let (mut qq, mut vv) = (q.clone(), v.clone());
    let u = vec![0.0; model.n_inputs()];
    let mut lcp_sizes = 0usize;
    let mut pivots = 0usize;
    let mut warm = 0usize;
    let t = Instant::now();
    for k in 0..steps {
        let r = st
            .step(&mut qq, &mut vv, &u, &[], h, k, k as f64 * h)
            .expect("step");
        lcp_sizes += r.lcp_size;
        pivots += r.pivots;
        warm += r.warm_started as usize;
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "flamingo standing/sagging, h = {h}: {:.0} steps/s ({:.2} us/step); mean LCP size {:.1}, mean pivots {:.2}, warm-started {:.0}%",
        steps as f64 / dt,
        dt * 1e6 / steps as f64,
        lcp_sizes as f64 / steps as f64,
        pivots as f64 / steps as f64,
        100.0 * warm as f64 / steps as f64
    );
    q[1] = 1.2;
    let t = Instant::now();
    let r = simulate(
        &model,
        &q,
        &v,
        &InputSchedule::Zero,
        0.005,
        400,
        &StepperSettings::default(),
    )
    .expect("rollout");
    let dt = t.elapsed().as_secs_f64();
    println!(
        "flamingo dropped from 0.3 m, 2 s at h = 0.005: {:.0} steps/s; max LCP size {}",
        400.0 / dt,
        r.lcp_size.iter().max().unwrap()
    );
}
