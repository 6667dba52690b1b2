//! The replay engines: open-loop replay of planned inputs in independent simulators.
//!
//! Every engine implements [`Engine`]: it takes the same robot model, initial state and
//! zero-order-hold inputs ([`ReplayInput`]) and returns the engine-independent [`Trajectory`]
//! below, or an [`EngineError`], so plans can be compared with what each simulator makes of
//! them. The engines:
//!
//! * [`lcp`]: the Stewart-Trinkle LCP time-stepper of `simulator`;
//! * [`rapier`]: rapier2d (f64), reduced-coordinate multibodies.
//!
//! [`all`] and [`by_name`] are the registry: adding an engine is one new file here with a type
//! implementing [`Engine`] and one line in `REGISTRY`.

use robots::{ContactMode, LimitMode, Model};
use serde::{Deserialize, Serialize};
use simulator::stepper::StepperSettings;
use std::sync::Arc;
use thiserror::Error;

pub mod lcp;
pub mod rapier;

pub use rapier::RapierSettings;

/// Settings the registry builds engines with; each engine reads its own field.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The LCP stepper's settings (default: [`lcp::default_stepper`], the plan's own
    /// discretisation).
    pub lcp: StepperSettings,
    /// The rapier replay's settings.
    pub rapier: RapierSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            lcp: lcp::default_stepper(),
            rapier: RapierSettings::default(),
        }
    }
}

/// An engine's constructor from [`Settings`].
type Build = fn(&Settings) -> Arc<dyn Engine>;

/// Every engine, by its constructor, in the order reports list them. A new engine is one line
/// here.
const REGISTRY: &[Build] = &[lcp::Lcp::build, rapier::Rapier::build];

/// Every engine, with default settings.
pub fn all() -> Vec<Arc<dyn Engine>> {
    all_with(&Settings::default())
}

/// Every engine, built with `settings`.
pub fn all_with(settings: &Settings) -> Vec<Arc<dyn Engine>> {
    REGISTRY.iter().map(|build| build(settings)).collect()
}

/// The names of every engine (`lcp`, `rapier`).
pub fn names() -> Vec<&'static str> {
    all().iter().map(|e| e.name()).collect()
}

/// The engine called `name` (case and surrounding blanks ignored), with default settings.
pub fn by_name(name: &str) -> Result<Arc<dyn Engine>, UnknownEngine> {
    by_name_with(name, &Settings::default())
}

/// The engine called `name` (case and surrounding blanks ignored), built with `settings`.
pub fn by_name_with(name: &str, settings: &Settings) -> Result<Arc<dyn Engine>, UnknownEngine> {
    let key = name.trim().to_ascii_lowercase();
    all_with(settings)
        .into_iter()
        .find(|e| e.name() == key)
        .ok_or_else(|| UnknownEngine {
            name: name.to_string(),
        })
}

/// A name that is not in the registry.
#[derive(Clone, Debug, Error, PartialEq, Eq)]
#[error("unknown engine '{name}' (known: {})", names().join(", "))]
pub struct UnknownEngine {
    pub name: String,
}

/// What an engine replays: a plan's initial state and the inputs it holds over each knot
/// interval of length `h`.
#[derive(Clone, Copy, Debug)]
pub struct ReplayInput<'a> {
    /// Initial generalized coordinates (`dof`).
    pub q0: &'a [f64],
    /// Initial generalized velocities (`dof`).
    pub v0: &'a [f64],
    /// Inputs held over each interval (`N` rows of `n_inputs`).
    pub inputs: &'a [Vec<f64>],
    /// Clutch engagements held over each interval (`N` rows of `n_clutches`, a plan's clutch
    /// variables, eqs. 41-42); empty: every clutch disengaged.
    pub clutch: &'a [Vec<f64>],
    /// Knot interval length (s).
    pub h: f64,
    /// Per-interval lengths of a plan with a step per interval (eq. 35; `N` values); empty:
    /// every interval lasts `h`.
    pub steps: &'a [f64],
}

impl ReplayInput<'_> {
    /// The length of knot interval `k`.
    pub fn interval(&self, k: usize) -> f64 {
        self.steps.get(k).copied().unwrap_or(self.h)
    }

    /// Check the input against `model`: every length, every value finite, `h` positive.
    /// Both engines check their input with it before they step.
    pub fn check(&self, model: &Model) -> Result<(), EngineError> {
        let n = model.dof();
        check_vec("q0", self.q0, n)?;
        check_vec("v0", self.v0, n)?;
        for (k, u) in self.inputs.iter().enumerate() {
            check_vec(&format!("inputs[{k}]"), u, model.n_inputs())?;
        }
        if !self.clutch.is_empty() && self.clutch.len() != self.inputs.len() {
            return Err(EngineError::BadLength {
                what: "clutch schedule (one row per knot interval)".into(),
                expected: self.inputs.len(),
                got: self.clutch.len(),
            });
        }
        for (k, c) in self.clutch.iter().enumerate() {
            check_vec(&format!("clutch[{k}]"), c, model.clutches.len())?;
        }
        if !(self.h.is_finite() && self.h > 0.0) {
            return Err(EngineError::BadSetting(format!(
                "knot length h = {} must be positive",
                self.h
            )));
        }
        if !self.steps.is_empty() {
            if self.steps.len() != self.inputs.len() {
                return Err(EngineError::BadLength {
                    what: "interval lengths (one per knot interval)".into(),
                    expected: self.inputs.len(),
                    got: self.steps.len(),
                });
            }
            if let Some(k) = self.steps.iter().position(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(EngineError::BadSetting(format!(
                    "interval {k} lasts {} s: it must be positive",
                    self.steps[k]
                )));
            }
        }
        Ok(())
    }
}

/// `x` has `n` finite values, or the error naming `name` and the first bad entry.
pub(crate) fn check_vec(name: &str, x: &[f64], n: usize) -> Result<(), EngineError> {
    if x.len() != n {
        return Err(EngineError::BadLength {
            what: name.into(),
            expected: n,
            got: x.len(),
        });
    }
    for (i, &y) in x.iter().enumerate() {
        if !y.is_finite() {
            return Err(EngineError::NotFinite {
                what: format!("{name}[{i}]"),
                value: y,
            });
        }
    }
    Ok(())
}

/// A replay engine.
pub trait Engine: std::fmt::Debug + Send + Sync {
    /// The engine's name in reports, on the command line and in suites (e.g. `"lcp"`).
    fn name(&self) -> &'static str;
    /// Engine steps per knot interval when none are asked for.
    fn default_substeps(&self) -> usize;
    /// Replay `input` open loop in `model` with `substeps` engine steps per knot interval,
    /// sampled at the knots. A model the engine cannot represent is
    /// [`EngineError::Unavailable`].
    fn replay(
        &self,
        model: &Model,
        input: &ReplayInput<'_>,
        substeps: usize,
    ) -> Result<Trajectory, EngineError> {
        self.replay_with(model, input, substeps, &mut OpenLoop(input.inputs))
    }
    /// [`Engine::replay`] with the inputs of every engine step chosen by `policy` from the
    /// engine's state at the step's start; `input.inputs` gives the number of intervals. The
    /// trajectory's `u` is then each interval's mean input.
    fn replay_with(
        &self,
        model: &Model,
        input: &ReplayInput<'_>,
        substeps: usize,
        policy: &mut dyn Policy,
    ) -> Result<Trajectory, EngineError>;
}

/// What chooses the inputs of every engine step: the plan's own (open loop) or a feedback law
/// of the state at the step's start ([`crate::control`]).
pub trait Policy {
    /// The inputs (`n_inputs` values) of step `step` (from 0) of knot interval `knot`, from
    /// the state `(q, v)` at its start.
    fn input(&mut self, knot: usize, step: usize, q: &[f64], v: &[f64]) -> Vec<f64>;
}

/// The open-loop policy: every step of interval `k` gets `inputs[k]`.
#[derive(Clone, Copy, Debug)]
pub struct OpenLoop<'a>(pub &'a [Vec<f64>]);

impl Policy for OpenLoop<'_> {
    fn input(&mut self, knot: usize, _step: usize, _q: &[f64], _v: &[f64]) -> Vec<f64> {
        self.0[knot].clone()
    }
}

/// What can go wrong in a replay.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum EngineError {
    /// The engine cannot represent the model (e.g. rapier and a contact surface it has no
    /// shape for): validation skips the engine unless it was requested.
    #[error("model '{model}': {element} cannot be represented in {engine}: {why}")]
    Unavailable {
        engine: &'static str,
        model: String,
        element: String,
        why: String,
    },
    /// An input has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    BadLength {
        what: String,
        expected: usize,
        got: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what} = {value} is not finite")]
    NotFinite { what: String, value: f64 },
    /// A setting or the knot length is invalid.
    #[error("bad setting: {0}")]
    BadSetting(String),
    /// Inputs that do not fit the model or each other, in the engine's words.
    #[error("{0}")]
    BadInput(String),
    /// The simulation produced non-finite or absurd values.
    #[error("{engine} blew up in knot {knot} (t = {time} s): {what}")]
    Diverged {
        engine: &'static str,
        knot: usize,
        time: f64,
        what: String,
    },
    /// The engine's solver failed (e.g. an LCP the stepper could not solve).
    #[error("{solver}: {what}")]
    Failed { solver: &'static str, what: String },
}

/// A replayed trajectory sampled at the knots of the plan.
///
/// With `N` inputs (knot intervals) there are `N + 1` samples of time and state and `N`
/// per-interval records of inputs, contact forces and modes. Contact and limit columns follow
/// the order of `model.contacts` and `model.limits`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Name of the engine that produced this trajectory (e.g. `"rapier"`).
    pub engine: String,
    /// Knot times (s), `N + 1` values starting at 0.
    pub t: Vec<f64>,
    /// Generalized coordinates of the robots model at each knot (`N + 1` rows of `dof`).
    pub q: Vec<Vec<f64>>,
    /// Generalized velocities at each knot (`N + 1` rows of `dof`).
    pub v: Vec<Vec<f64>>,
    /// Inputs held over each interval (`N` rows of `n_inputs`), as replayed.
    pub u: Vec<Vec<f64>>,
    /// Average normal contact force over each interval (N), per contact: total normal impulse
    /// over the interval divided by its length. Non-negative.
    pub lambda_n: Vec<Vec<f64>>,
    /// Average tangential (friction) force over each interval (N), per contact: the force on
    /// the contact's own body along the contact tangent of [`robots::ContactFrame`]
    /// (`(n_z, -n_x)`, +x on flat ground), so a contact sliding along +tangent has
    /// `lambda_t` close to `-mu lambda_n`.
    pub lambda_t: Vec<Vec<f64>>,
    /// Mode of each contact over each interval (`N` rows of `n_contacts`).
    pub contact_modes: Vec<Vec<ContactMode>>,
    /// Mode of each joint limit over each interval (`N` rows of `n_limits`).
    pub limit_modes: Vec<Vec<LimitMode>>,
    /// Clutch engagements held over each interval (`N` rows of `n_clutches`); empty: every
    /// clutch disengaged.
    pub clutch: Vec<Vec<f64>>,
    /// Engine steps whose implicit step ended before it converged (the LCP stepper's
    /// end-of-step fixed point within `StepperSettings::end_iterations`; the last iterate was
    /// kept). Zero for engines without implicit steps.
    #[serde(default)]
    pub unconverged_steps: usize,
}

impl Trajectory {
    /// Number of knot intervals (inputs).
    pub fn len(&self) -> usize {
        self.u.len()
    }
    /// Whether the trajectory has no interval.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }
}
