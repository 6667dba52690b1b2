//! How much a replay's plan survives (`ctopt validate --robustness`): the replays repeated with
//! the model perturbed, the controller (if any) still the nominal model's.
//!
//! Cases: every body's mass and rotational inertia scaled by 1.1 and 0.9, every contact's
//! friction coefficient by 1.3 and 0.7, and a 10 N horizontal push on the floating base (a
//! generalized force on its horizontal coordinate, a force at the base's origin: the torso of
//! a walker) for 0.1 s from the middle of the first period (the force scaled by each engine
//! step's share of that window, so the impulse is 1 N s). A case survives in an engine when
//! its replay completes and stays within the drift threshold of the plan.

use super::metrics;
use crate::control::Tvlqr;
use crate::engines::Trajectory;
use crate::engines::{Engine, OpenLoop, Policy, ReplayInput};
use robots::{Actuator, JointKind, Model};
use serde::{Deserialize, Serialize};

/// The push's force (N) and duration (s).
pub const PUSH_FORCE: f64 = 10.0;
pub const PUSH_DURATION: f64 = 0.1;

/// A perturbation of the model.
#[derive(Clone, Debug, PartialEq)]
pub enum Perturbation {
    /// Every body's mass and inertia times this.
    Mass(f64),
    /// Every contact's friction coefficient times this.
    Friction(f64),
    /// `force` N along +x on the base from `start` for `duration` s.
    Push {
        force: f64,
        start: f64,
        duration: f64,
    },
}

impl Perturbation {
    /// A name for channels and labels: `mass_up`, `friction_down`, `push`.
    pub fn slug(&self) -> &'static str {
        match self {
            Perturbation::Mass(f) if *f >= 1.0 => "mass_up",
            Perturbation::Mass(_) => "mass_down",
            Perturbation::Friction(f) if *f >= 1.0 => "friction_up",
            Perturbation::Friction(_) => "friction_down",
            Perturbation::Push { .. } => "push",
        }
    }

    /// The case's name in reports, e.g. `mass +10%`, `push 10 N`.
    pub fn name(&self) -> String {
        let pct = |f: f64| format!("{:+.0}%", 100.0 * (f - 1.0));
        match self {
            Perturbation::Mass(f) => format!("mass {}", pct(*f)),
            Perturbation::Friction(f) => format!("friction {}", pct(*f)),
            Perturbation::Push {
                force,
                start,
                duration,
            } => {
                format!("push {force} N at t = {start:.3} s for {duration} s")
            }
        }
    }

    /// The perturbed model; a push adds an actuator on the base's horizontal coordinate
    /// (its input appended after the model's own). None: the model has no such coordinate.
    pub fn apply(&self, model: &Model) -> Option<Model> {
        let mut m = model.clone();
        match self {
            Perturbation::Mass(f) => {
                for b in &mut m.bodies {
                    b.mass *= f;
                    b.inertia *= f;
                }
            }
            Perturbation::Friction(f) => {
                for c in &mut m.contacts {
                    c.mu *= f;
                }
            }
            Perturbation::Push { .. } => {
                let x = horizontal_base(model)?;
                m.actuators.push(Actuator {
                    name: "robustness_push".into(),
                    gains: vec![(x, 1.0)],
                    effort_limit: None,
                });
            }
        }
        Some(m)
    }
}

/// The first horizontal translation from the world (a floating base's x).
fn horizontal_base(model: &Model) -> Option<usize> {
    model.joints.iter().position(|j| {
        j.parent.is_none() && matches!(j.kind, JointKind::Prismatic { axis } if axis[1] == 0.0)
    })
}

/// The standard cases for a plan starting at `t0` whose first period lasts `period` s.
pub fn cases(t0: f64, period: f64) -> Vec<Perturbation> {
    vec![
        Perturbation::Mass(1.1),
        Perturbation::Mass(0.9),
        Perturbation::Friction(1.3),
        Perturbation::Friction(0.7),
        Perturbation::Push {
            force: PUSH_FORCE,
            start: t0 + 0.5 * period,
            duration: PUSH_DURATION,
        },
    ]
}

/// One case in one replay.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CaseResult {
    /// The perturbation ([`Perturbation::name`]).
    pub case: String,
    /// The replay's label (`rapier_tvlqr`).
    pub replay: String,
    /// Largest and final position-error norm against the plan (None: the replay failed).
    pub drift_max: Option<f64>,
    pub drift_final: Option<f64>,
    /// First knot time the error exceeds the drift threshold.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_exceed_time: Option<f64>,
    /// Why the replay failed, or why the case does not apply.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Completed within the drift threshold.
    pub survived: bool,
}

/// The robustness table of a validation.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Robustness {
    /// `tvlqr` or `none` (open loop).
    pub controller: String,
    /// The drift threshold a surviving replay stays within.
    pub threshold: f64,
    pub cases: Vec<CaseResult>,
}

/// The push added to another policy's inputs at the engine steps inside its window.
struct Pushed<'a> {
    inner: &'a mut dyn Policy,
    /// Knot times and engine steps per interval, to time each step.
    t: &'a [f64],
    substeps: usize,
    force: f64,
    window: (f64, f64),
    /// The nominal model's inputs (the push is appended after them).
    inputs: usize,
}

impl Policy for Pushed<'_> {
    fn input(&mut self, knot: usize, step: usize, q: &[f64], v: &[f64]) -> Vec<f64> {
        let mut u = self.inner.input(knot, step, q, v);
        u.truncate(self.inputs);
        // The step's share of the window, so the impulse is the force times the duration
        // whatever the steps.
        let dt = (self.t[knot + 1] - self.t[knot]) / self.substeps as f64;
        let start = self.t[knot] + step as f64 * dt;
        let overlap = (start + dt).min(self.window.1) - start.max(self.window.0);
        u.push(self.force * overlap.max(0.0) / dt);
        u
    }
}

/// Everything one engine's robustness replays need.
pub struct Setup<'a> {
    pub model: &'a Model,
    pub input: &'a ReplayInput<'a>,
    /// The plan as a trajectory (its knot times and states).
    pub plan: &'a Trajectory,
    pub lqr: Option<&'a Tvlqr>,
    pub threshold: f64,
}

/// Replay `case` in `engine` with `substeps` per interval; the result and the trajectory.
pub fn run_case(
    s: &Setup<'_>,
    engine: &dyn Engine,
    substeps: usize,
    case: &Perturbation,
    label: &str,
) -> (CaseResult, Option<Trajectory>) {
    let mut out = CaseResult {
        case: case.name(),
        replay: label.to_string(),
        ..Default::default()
    };
    let Some(model) = case.apply(s.model) else {
        out.error = Some("the model has no horizontal base coordinate to push".into());
        return (out, None);
    };
    let nu = s.model.n_inputs();
    let padded: Vec<Vec<f64>>;
    let mut input = *s.input;
    if model.n_inputs() > nu {
        padded = s
            .input
            .inputs
            .iter()
            .map(|u| [u.as_slice(), &[0.0]].concat())
            .collect();
        input.inputs = &padded;
    }
    let mut open = OpenLoop(s.input.inputs);
    let mut closed = s.lqr.map(|l| l.policy());
    let inner: &mut dyn Policy = match &mut closed {
        Some(p) => p,
        None => &mut open,
    };
    let res = match case {
        Perturbation::Push {
            force,
            start,
            duration,
        } => {
            let mut pol = Pushed {
                inner,
                t: &s.plan.t,
                substeps,
                force: *force,
                window: (*start, start + duration),
                inputs: nu,
            };
            engine.replay_with(&model, &input, substeps, &mut pol)
        }
        _ => engine.replay_with(&model, &input, substeps, inner),
    };
    match res {
        Ok(tr) => {
            let d = metrics::drift(s.model, s.plan, &tr, s.threshold);
            out.drift_max = Some(d.position.max);
            out.drift_final = Some(d.final_position_error);
            out.first_exceed_time = d.first_exceed_time;
            out.survived = d.position.max <= s.threshold;
            (out, Some(tr))
        }
        Err(e) => {
            out.error = Some(e.to_string());
            (out, None)
        }
    }
}
