//! Replay in the Stewart-Trinkle LCP time-stepper (`simulator`), converted to the
//! engine-independent [`Trajectory`].

use super::{Engine, EngineError, OpenLoop, Policy, ReplayInput, Settings, Trajectory};
use robots::{ContactMode, LimitMode, ModeTolerances, Model, Workspace};
use simulator::rollout::{simulate_feedback, InputSchedule, Rollout};
use simulator::stepper::{Evaluation, Stepper, StepperSettings};
use std::sync::Arc;

/// The LCP stepper as an [`Engine`] (`"lcp"`): one stepper step per knot interval by default
/// (the plan's own step).
#[derive(Clone, Debug)]
pub struct Lcp {
    pub stepper: StepperSettings,
}

impl Default for Lcp {
    fn default() -> Self {
        Self {
            stepper: default_stepper(),
        }
    }
}

impl Lcp {
    /// The registry's constructor.
    pub fn build(s: &Settings) -> Arc<dyn Engine> {
        Arc::new(Lcp {
            stepper: s.lcp.clone(),
        })
    }
}

impl Engine for Lcp {
    fn name(&self) -> &'static str {
        "lcp"
    }
    fn default_substeps(&self) -> usize {
        1
    }
    fn replay_with(
        &self,
        model: &Model,
        input: &ReplayInput<'_>,
        substeps: usize,
        policy: &mut dyn Policy,
    ) -> Result<Trajectory, EngineError> {
        replay_policy(model, input, substeps, &self.stepper, policy).map(|(tr, _)| tr)
    }
}

/// The stepper settings replays use by default: the plan's own discretisation (backward
/// Euler, eq. 7, [`Evaluation::End`]), so a plan replays without discretisation drift;
/// `--lcp-evaluation start` gives the semi-implicit stepper.
pub fn default_stepper() -> StepperSettings {
    StepperSettings {
        evaluation: Evaluation::End,
        ..StepperSettings::default()
    }
}

/// Where the LCP stepper evaluates the model in each step, as a command-line value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum EvaluationArg {
    /// Backward Euler at q_k+1 by fixed-point iteration (the plan's own discretisation, eq. 7).
    #[default]
    End,
    /// Semi-implicit at q_k, one LCP per step.
    Start,
}

impl From<EvaluationArg> for Evaluation {
    fn from(e: EvaluationArg) -> Evaluation {
        match e {
            EvaluationArg::End => Evaluation::End,
            EvaluationArg::Start => Evaluation::Start,
        }
    }
}

/// Replay `inputs` (held over knot intervals of length `h`) with `substeps` stepper steps of
/// `h / substeps` each, sampled at the knots.
///
/// Forces are averaged over the substeps of an interval. Modes are classified the same way as
/// the plan's ([`optimizer::transcription::evaluate`]) and the rapier replay's: from the
/// interval's average normal force and the tangential velocity `Jt(q) v` at the end of the
/// interval; limit modes from the average limit force.
pub fn replay(
    model: &Model,
    q0: &[f64],
    v0: &[f64],
    inputs: &[Vec<f64>],
    h: f64,
    substeps: usize,
    settings: &StepperSettings,
) -> Result<(Trajectory, Rollout), EngineError> {
    let input = ReplayInput {
        q0,
        v0,
        inputs,
        clutch: &[],
        h,
        steps: &[],
    };
    replay_policy(model, &input, substeps, settings, &mut OpenLoop(inputs))
}

/// Replay a whole [`ReplayInput`] (its clutch engagements `clutch[k]` held over knot interval
/// `k`, a plan's clutch variables, eqs. 41-42; its interval lengths) with the inputs of every
/// stepper step chosen by `policy` from the state at its start.
pub fn replay_policy(
    model: &Model,
    input: &ReplayInput<'_>,
    substeps: usize,
    settings: &StepperSettings,
    policy: &mut dyn Policy,
) -> Result<(Trajectory, Rollout), EngineError> {
    input.check(model)?;
    let &ReplayInput {
        q0,
        v0,
        inputs,
        clutch,
        h,
        ..
    } = input;
    let k = substeps.max(1);
    let clutch_steps = InputSchedule::PerStep(
        clutch
            .iter()
            .flat_map(|c| std::iter::repeat_n(c.clone(), k))
            .collect(),
    );
    let n = inputs.len();
    let r = if n == 0 {
        Rollout {
            model: model.name.clone(),
            h,
            t: vec![0.0],
            q: vec![q0.to_vec()],
            v: vec![v0.to_vec()],
            ..Default::default()
        }
    } else {
        let mut stepper = Stepper::new(model.clone(), settings.clone());
        let mut per_step = |s: usize, q: &[f64], v: &[f64]| policy.input(s / k, s % k, q, v);
        let lengths: Vec<f64> = (0..n)
            .flat_map(|i| std::iter::repeat_n(input.interval(i) / k as f64, k))
            .collect();
        simulate_feedback(&mut stepper, q0, v0, &mut per_step, &clutch_steps, &lengths).map_err(
            |e| EngineError::Failed {
                solver: "LCP stepper",
                what: e.to_string(),
            },
        )?
    };
    Ok((from_rollout(model, &r, k, &settings.modes), r))
}

/// Sample a rollout with `k` steps per knot interval at the knots.
pub fn from_rollout(model: &Model, r: &Rollout, k: usize, tol: &ModeTolerances) -> Trajectory {
    let k = k.max(1);
    let n = r.u.len() / k;
    let (nc, nl, dof) = (model.n_contacts(), model.n_limits(), model.dof());
    let mut tr = Trajectory {
        engine: "lcp".into(),
        t: Vec::with_capacity(n + 1),
        q: Vec::with_capacity(n + 1),
        v: Vec::with_capacity(n + 1),
        u: Vec::with_capacity(n),
        lambda_n: Vec::with_capacity(n),
        lambda_t: Vec::with_capacity(n),
        contact_modes: Vec::with_capacity(n),
        limit_modes: Vec::with_capacity(n),
        clutch: if r.clutch.is_empty() {
            vec![]
        } else {
            (0..n).map(|i| r.clutch[i * k].clone()).collect()
        },
        unconverged_steps: r.end_unconverged,
    };
    let mut ws = Workspace::<f64>::new(model);
    let (mut jn, mut jt) = (vec![0.0; dof], vec![0.0; dof]);
    for i in 0..=n {
        tr.t.push(r.t[i * k]);
        tr.q.push(r.q[i * k].clone());
        tr.v.push(r.v[i * k].clone());
    }
    for i in 0..n {
        let s = i * k..(i + 1) * k;
        let avg = |rows: &[Vec<f64>], m: usize| -> Vec<f64> {
            let mut a = vec![0.0; m];
            for row in &rows[s.clone()] {
                for (x, y) in a.iter_mut().zip(row) {
                    *x += y / k as f64;
                }
            }
            a
        };
        let ln = avg(&r.lambda_n, nc);
        let lt = avg(&r.lambda_t, nc);
        let ll = avg(&r.lambda_l, nl);
        tr.u.push(avg(&r.u, model.n_inputs()));
        let (q1, v1) = (&tr.q[i + 1], &tr.v[i + 1]);
        ws.update(model, q1);
        let mut cm = Vec::with_capacity(nc);
        for (c, &lc) in ln.iter().enumerate() {
            model.contact_jacobians(&ws, c, &mut jn, &mut jt);
            let psi: f64 = jt.iter().zip(v1).map(|(a, b)| a * b).sum();
            cm.push(ContactMode::classify(lc, psi, tol));
        }
        tr.contact_modes.push(cm);
        tr.limit_modes
            .push(ll.iter().map(|&l| LimitMode::classify(l, tol)).collect());
        tr.lambda_n.push(ln);
        tr.lambda_t.push(lt);
    }
    tr
}
