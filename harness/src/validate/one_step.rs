//! Each knot interval of a plan as one step of the LCP stepper from the plan's own knot.
//!
//! The plan's step (backward Euler, paper eq. 7, every term at `k + 1`) is an implicit
//! equation in the next state, and at a coarse step it can have several solutions: the
//! optimizer may settle on any of them, while the stepper takes the one its fixed point
//! reaches from knot `k`. A plan that is strictly feasible can then still not be replayed at
//! its own step, and the open-loop replay leaves it at the first such interval. Restarting
//! the stepper at every knot shows which intervals those are, independently of the drift
//! that a whole replay accumulates; a finer step removes the extra solutions.

use super::metrics::error_norm;
use super::{ReplayInput, Trajectory};
use crate::engines::Engine;
use robots::Model;
use serde::{Deserialize, Serialize};

/// Largest position-error norm (m and rad mixed, as the drift's) at which a step counts as
/// landing on the plan's next knot: the strict-feasibility tolerance of the plan's residuals.
pub const ONE_STEP_TOLERANCE: f64 = 1e-6;

/// The plan's intervals each stepped once from the plan's knot with the plan's input.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct OneStep {
    /// The engine that stepped (the LCP stepper of the validation, with its settings).
    pub engine: String,
    /// [`ONE_STEP_TOLERANCE`].
    pub tolerance: f64,
    /// Intervals stepped (one period of a periodic plan).
    pub intervals: usize,
    /// Intervals whose step lands farther than `tolerance` from the plan's next knot, or
    /// failed.
    pub elsewhere: Vec<usize>,
    /// Of `elsewhere`, the intervals whose step ended before its implicit equation converged
    /// ([`Trajectory::unconverged_steps`]): there the stepper found no solution, rather than
    /// another one.
    #[serde(default)]
    pub unconverged: Vec<usize>,
    /// Per interval, the position-error norm of the step's end against the plan's next knot
    /// (None where the step failed).
    pub position: Vec<Option<f64>>,
    /// Per interval, the velocity-error norm likewise.
    pub velocity: Vec<Option<f64>>,
    /// Steps that failed, with the engine's error.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<(usize, String)>,
}

impl OneStep {
    /// The interval with the largest position error (a failed step counts as the largest).
    pub fn worst(&self) -> Option<usize> {
        (0..self.position.len()).max_by(|&a, &b| {
            let key = |k: usize| self.position[k].unwrap_or(f64::INFINITY);
            key(a).total_cmp(&key(b))
        })
    }
}

/// Steps `engine` once over each of the first `intervals` intervals of `plan` (the plan's
/// trajectory) from knot `k` with the inputs, clutch engagements and step length of `input`.
pub fn one_step(
    model: &Model,
    plan: &Trajectory,
    input: &ReplayInput<'_>,
    intervals: usize,
    engine: &dyn Engine,
) -> OneStep {
    let mut out = OneStep {
        engine: engine.name().to_string(),
        tolerance: ONE_STEP_TOLERANCE,
        intervals,
        ..Default::default()
    };
    for k in 0..intervals {
        let one = ReplayInput {
            q0: &plan.q[k],
            v0: &plan.v[k],
            inputs: &input.inputs[k..=k],
            clutch: input.clutch.get(k..=k).unwrap_or(&[]),
            h: input.interval(k),
            steps: &[],
        };
        match engine.replay(model, &one, 1) {
            Ok(tr) => {
                let (dq, dv) = (
                    error_norm(&plan.q[k + 1], &tr.q[1]),
                    error_norm(&plan.v[k + 1], &tr.v[1]),
                );
                if !(dq <= ONE_STEP_TOLERANCE) {
                    out.elsewhere.push(k);
                    if tr.unconverged_steps > 0 {
                        out.unconverged.push(k);
                    }
                }
                out.position.push(dq.is_finite().then_some(dq));
                out.velocity.push(dv.is_finite().then_some(dv));
            }
            Err(e) => {
                out.elsewhere.push(k);
                out.position.push(None);
                out.velocity.push(None);
                out.failed.push((k, e.to_string()));
            }
        }
    }
    out
}

/// The report's line for `s`.
pub fn summary(s: &OneStep) -> String {
    let landed = s.intervals - s.elsewhere.len();
    let mut line = format!(
        "one step from each knot ({}): lands on the plan in {landed} of {} intervals",
        s.engine, s.intervals
    );
    if let Some(k) = s.worst().filter(|_| !s.elsewhere.is_empty()) {
        let list: Vec<String> = s.elsewhere.iter().map(|k| k.to_string()).collect();
        let at = match (s.position[k], s.velocity[k]) {
            (Some(p), Some(v)) => format!("position {p:.2e}, velocity {v:.2e}"),
            _ => "the step failed".to_string(),
        };
        let failed = s.failed.len();
        let unconverged = s.unconverged.len();
        let other = s.elsewhere.len() - failed - unconverged;
        let mut why = Vec::new();
        if other > 0 {
            why.push(format!("in {other} the plan's step has another solution"));
        }
        if unconverged > 0 {
            why.push(format!(
                "in {unconverged} ({}) the stepper's step did not converge",
                s.unconverged
                    .iter()
                    .map(|k| k.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if failed > 0 {
            why.push(format!("in {failed} the step failed"));
        }
        line.push_str(&format!(
            "; elsewhere in {} (worst: interval {k}, {at}): {}; a replay at the plan's step \
             leaves the plan there",
            list.join(", "),
            why.join(", ")
        ));
    }
    line
}
