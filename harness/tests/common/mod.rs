//! Plans the harness tests share, made without the optimizer.

use harness::engines::lcp;
use harness::validate::plan_from_rollout;
use optimizer::transcription::Plan;
use robots::{builtin, Model};
use simulator::rollout::{simulate, InputSchedule};

/// The brick resting on its corners, pushed with 8 N for the intervals that start before
/// 0.5 s, then left to slide to rest, over 1 s in intervals of `h`: an LCP-stepper rollout
/// (the planner's own discretisation) packaged as a plan; sliding+ then sticking.
pub fn brick_push(h: f64) -> (Model, Plan) {
    let m = builtin("brick").unwrap();
    let n = (1.0 / h).round() as usize;
    let u: Vec<Vec<f64>> = (0..n)
        .map(|k| vec![if (k as f64 + 0.5) * h < 0.5 { 8.0 } else { 0.0 }])
        .collect();
    let r = simulate(
        &m,
        &[0.0, 0.1, 0.0],
        &[0.0; 3],
        &InputSchedule::PerStep(u),
        h,
        n,
        &lcp::default_stepper(),
    )
    .unwrap();
    let p = plan_from_rollout(&m, &r, "brick_push (test)");
    (m, p)
}
