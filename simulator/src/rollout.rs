//! Open-loop rollouts: a sequence of steps from an initial state under given inputs.

use crate::stepper::{StepError, Stepper, StepperSettings};
use robots::{ContactMode, LimitMode, Model};
use serde::{Deserialize, Serialize};

/// Inputs over a rollout.
#[derive(Clone, Debug)]
pub enum InputSchedule {
    /// All inputs zero.
    Zero,
    /// The same input vector every step.
    Constant(Vec<f64>),
    /// One input vector per step (the last one is held if the rollout is longer).
    PerStep(Vec<Vec<f64>>),
}

impl InputSchedule {
    fn at(&self, k: usize, nu: usize) -> Vec<f64> {
        match self {
            InputSchedule::Zero => vec![0.0; nu],
            InputSchedule::Constant(u) => u.clone(),
            InputSchedule::PerStep(us) => us
                .get(k)
                .or(us.last())
                .cloned()
                .unwrap_or_else(|| vec![0.0; nu]),
        }
    }
}

/// A simulated trajectory: states at `t[0..=N]`, per-step inputs, forces and modes.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Rollout {
    pub model: String,
    pub h: f64,
    /// Knot times, N + 1 of them.
    pub t: Vec<f64>,
    pub q: Vec<Vec<f64>>,
    pub v: Vec<Vec<f64>>,
    /// Inputs of step k (held over [t_k, t_k+1]), N of them.
    pub u: Vec<Vec<f64>>,
    /// Clutch engagements of each step (empty when the model has no clutches).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub clutch: Vec<Vec<f64>>,
    /// Per step, per contact: average normal and tangential force (N).
    pub lambda_n: Vec<Vec<f64>>,
    pub lambda_t: Vec<Vec<f64>>,
    /// Per step, per joint limit: average force (>= 0).
    pub lambda_l: Vec<Vec<f64>>,
    /// Per step: contact modes and joint-limit modes.
    pub modes: Vec<StepModes>,
    /// Per step: LCP size and pivots.
    pub lcp_size: Vec<usize>,
    pub pivots: Vec<usize>,
    /// Total mechanical energy (kinetic + gravitational + elastic, J) at each knot.
    pub energy: Vec<f64>,
    /// Steps whose [`crate::stepper::Evaluation::End`] fixed point did not converge within
    /// `end_iterations` (their last iterate was kept).
    #[serde(default)]
    pub end_unconverged: usize,
}

/// The modes of one step.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StepModes {
    pub contacts: Vec<ContactMode>,
    pub limits: Vec<LimitMode>,
}

impl Rollout {
    /// Total mechanical energy (kinetic + gravitational + elastic) at each knot; a clutched
    /// spring counts with the engagement of the step that ends at the knot (the first step's at
    /// knot 0).
    pub fn energies(&self, model: &Model) -> Vec<f64> {
        robots::dynamics::energies(model, &self.q, &self.v, &self.clutch)
    }
}

/// Simulate `steps` steps of length `h` from `(q0, v0)`.
pub fn simulate(
    model: &Model,
    q0: &[f64],
    v0: &[f64],
    inputs: &InputSchedule,
    h: f64,
    steps: usize,
    settings: &StepperSettings,
) -> Result<Rollout, StepError> {
    let mut stepper = Stepper::new(model.clone(), settings.clone());
    simulate_with(&mut stepper, q0, v0, inputs, h, steps)
}

/// [`simulate`] with a stepper the caller keeps (for its settings, bilateral constraints and
/// dump paths). Clutches stay disengaged.
pub fn simulate_with(
    stepper: &mut Stepper,
    q0: &[f64],
    v0: &[f64],
    inputs: &InputSchedule,
    h: f64,
    steps: usize,
) -> Result<Rollout, StepError> {
    simulate_clutched(stepper, q0, v0, inputs, &InputSchedule::Zero, h, steps)
}

/// [`simulate_with`] with a clutch schedule: step `k` uses the engagements `clutch.at(k)`
/// (one per clutch of the model, in [0, 1]; paper eqs. 41-42), recorded in
/// [`Rollout::clutch`].
pub fn simulate_clutched(
    stepper: &mut Stepper,
    q0: &[f64],
    v0: &[f64],
    inputs: &InputSchedule,
    clutch: &InputSchedule,
    h: f64,
    steps: usize,
) -> Result<Rollout, StepError> {
    let nu = stepper.model.n_inputs();
    simulate_feedback(
        stepper,
        q0,
        v0,
        &mut |k, _, _| inputs.at(k, nu),
        clutch,
        &vec![h; steps],
    )
}

/// A feedback law of the stepper's state: the inputs of step `k` from `(k, q_k, v_k)`.
pub type StepPolicy<'a> = dyn FnMut(usize, &[f64], &[f64]) -> Vec<f64> + 'a;

/// [`simulate_clutched`] with step `k` of length `steps[k]` (uniform or not) and its inputs
/// chosen from the state at its start: `policy(k, q_k, v_k)` (a feedback law; an open-loop
/// schedule ignores the state). [`Rollout::h`] is the first step's length.
pub fn simulate_feedback(
    stepper: &mut Stepper,
    q0: &[f64],
    v0: &[f64],
    policy: &mut StepPolicy<'_>,
    clutch: &InputSchedule,
    steps: &[f64],
) -> Result<Rollout, StepError> {
    let model = stepper.model.clone();
    let model = &model;
    let (mut q, mut v) = (q0.to_vec(), v0.to_vec());
    let ncl = model.clutches.len();
    let mut r = Rollout {
        model: model.name.clone(),
        h: steps.first().copied().unwrap_or(0.0),
        t: vec![0.0],
        q: vec![q.clone()],
        v: vec![v.clone()],
        ..Default::default()
    };
    let mut time = 0.0;
    for (k, &h) in steps.iter().enumerate() {
        let u = policy(k, &q, &v);
        let c = clutch.at(k, ncl);
        let rec = stepper.step(&mut q, &mut v, &u, &c, h, k, time)?;
        time += h;
        r.t.push(time);
        r.q.push(q.clone());
        r.v.push(v.clone());
        r.u.push(u);
        if ncl > 0 {
            r.clutch.push(c);
        }
        r.lambda_n.push(rec.lambda_n);
        r.lambda_t.push(rec.lambda_t);
        r.lambda_l.push(rec.lambda_l);
        r.modes.push(StepModes {
            contacts: rec.contact_modes,
            limits: rec.limit_modes,
        });
        if rec.end_iterations > 0 && rec.end_change > stepper.settings.end_tolerance_for(&v) {
            r.end_unconverged += 1;
        }
        r.lcp_size.push(rec.lcp_size);
        r.pivots.push(rec.pivots);
    }
    r.energy = r.energies(model);
    Ok(r)
}
