//! The Stewart-Trinkle / Anitescu-Potra velocity-level time-stepper.
//!
//! One step from `(q_k, v_k)` with inputs `u_k` over `h` (paper section 2.2):
//!
//! ```text
//! H(q_k)(v+ - v_k) = h (B u - C - G + tau_passive)(q_k, v_k) + Jn' lambda_n + D' beta + Jl' lambda_l + G' eta
//! q+ = q_k + h v+
//! 0 <= lambda_n  _|_  phi/h + Jn v+            >= 0      (non-penetration)
//! 0 <= beta      _|_  gamma e + D v+           >= 0      (friction directions, eqs. 30-34)
//! 0 <= gamma     _|_  mu lambda_n - e' beta    >= 0      (friction cone)
//! 0 <= lambda_l  _|_  phi_l/h + s_l v+_j       >= 0      (joint limits, eqs. 17-19)
//! G v+ + g/h = 0, eta free                               (bilateral constraints)
//! ```
//!
//! with `D = [Jt; -Jt]` the two friction directions of the plane. Eliminating `v+` (and the
//! free bilateral impulses `eta` by a Schur complement, reducing the mixed LCP to an LCP)
//! gives an LCP in `(lambda_n, beta, lambda_l, gamma)` that Lemke's method solves.

mod anderson;
mod assemble;

pub use assemble::{Bilateral, BilateralEval};

use crate::lcp::{LcpProblem, LcpSolution, LcpStatus, LemkeSettings, LemkeSolver};
use robots::{ContactMode, LimitMode, ModeTolerances, Model};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// Settings of the time-stepper, with documented defaults.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StepperSettings {
    /// A contact enters the LCP when its predicted gap after a free step,
    /// `phi + h Jn v_free`, is below this (m). Default 0.02.
    pub contact_margin: f64,
    /// A joint limit enters the LCP when its predicted distance after a free step is below
    /// this (rad or m). Default 0.05.
    pub limit_margin: f64,
    /// Mode classification tolerances (forces in N, speeds in m/s).
    pub modes: ModeTolerances,
    /// Lemke settings for every step's LCP.
    pub lemke: LemkeSettings,
    /// Warm-start each LCP from the previous step's basis. Default true.
    pub warm_start: bool,
    /// Where a failing step's LCP is written (default: the system temporary folder).
    pub dump_dir: Option<PathBuf>,
    /// Steps whose LCP is written to `dump_dir` even when it solves (for `ctopt lcp solve`).
    pub dump_steps: Vec<usize>,
    /// |v| above this is reported as a blow-up. Default 1e4.
    pub max_speed: f64,
    /// A step whose LCP ended in `numerical_failure` is still accepted when the returned
    /// point's residuals (`-min z`, `-min w`, `max |z_i w_i|`, `max |w - (M z + q)|`) are all
    /// below this times `max(1, max |q|)`. Rank-deficient contact LCPs (two feet, four
    /// points, friction rows `+-Jt`) end there with errors of ~1e-8. Default 1e-6.
    pub accept_tolerance: f64,
    /// When a step's LCP ends in ray termination, or in a numerical failure whose point misses
    /// `accept_tolerance`, its regularised copy `M + r I` is solved, `r` = this times
    /// `max(1, max |M_ii|)` (strictly copositive, so in exact arithmetic Lemke's method ends in
    /// a solution), and that solution's basis is tried on the original LCP: the step uses it
    /// only when it solves the original within [`LemkeSettings::tolerance`]
    /// ([`crate::lcp::LemkeSolver::fallback`]); otherwise the step fails as before. Degenerate
    /// grasp LCPs (seven contacts on a ball, rank 16 of 28) ray-terminate in floating point
    /// but solve this way. 0 disables it. Default `1e-10`.
    pub lcp_regularization: f64,
    /// Where mass matrix, forces, Jacobians and gaps are evaluated. Default
    /// [`Evaluation::Start`].
    pub evaluation: Evaluation,
    /// Fixed-point iterations of [`Evaluation::End`] per step. Default 30.
    pub end_iterations: usize,
    /// Anderson acceleration depth of the [`Evaluation::End`] fixed point (0: plain
    /// iteration `v_e <- v+(v_e)`). Default 3.
    pub end_anderson: usize,
    /// [`Evaluation::End`] stops when `max |v+ - v_e|` is below this times `max(1, max |v+|)`.
    /// Default `1e-11`.
    pub end_tolerance: f64,
}

impl StepperSettings {
    /// The absolute fixed-point tolerance of [`Evaluation::End`] at velocity `v`.
    pub fn end_tolerance_for(&self, v: &[f64]) -> f64 {
        self.end_tolerance * v.iter().fold(1.0f64, |a, x| a.max(x.abs()))
    }
}

/// Where one step evaluates the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Evaluation {
    /// At the start `q_k` (semi-implicit; one LCP per step).
    #[default]
    Start,
    /// At the end `q_k+1 = q_k + h v+` (backward Euler, the paper's eq. 7 with every term at
    /// k+1), by fixed-point iteration on `v+`, one LCP each: the discretisation of the
    /// trajectory optimiser, so its plans replay without discretisation drift.
    End,
}

impl Default for StepperSettings {
    fn default() -> Self {
        Self {
            contact_margin: 0.02,
            limit_margin: 0.05,
            modes: ModeTolerances::default(),
            lemke: LemkeSettings::default(),
            warm_start: true,
            dump_dir: None,
            dump_steps: vec![],
            max_speed: 1e4,
            accept_tolerance: 1e-6,
            lcp_regularization: 1e-10,
            evaluation: Evaluation::Start,
            end_iterations: 30,
            end_anderson: 3,
            end_tolerance: 1e-11,
        }
    }
}

/// What happened in one step.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct StepRecord {
    /// Average normal force per contact over the step (impulse / h), N.
    pub lambda_n: Vec<f64>,
    /// Average tangential force per contact along its tangent, N.
    pub lambda_t: Vec<f64>,
    /// Average joint-limit force per limit (>= 0, into the range).
    pub lambda_l: Vec<f64>,
    pub contact_modes: Vec<ContactMode>,
    pub limit_modes: Vec<LimitMode>,
    /// Status of this step's LCP (`solved` when no constraint was near).
    pub lcp_status: LcpStatus,
    pub lcp_size: usize,
    pub pivots: usize,
    pub warm_started: bool,
    /// The LCP ended in `numerical_failure` but its point met `accept_tolerance`.
    pub loose: bool,
    /// The LCP was solved from the basis of its regularised copy
    /// ([`StepperSettings::lcp_regularization`]).
    pub regularized: bool,
    /// Where this step's LCP was written, if it was asked for (`dump_steps`).
    pub dump: Option<String>,
    /// [`Evaluation::End`]: fixed-point iterations used, and the last `max |v+ - v_e|`.
    pub end_iterations: usize,
    pub end_change: f64,
}

/// Why a step failed.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    #[error("step {step} (t = {time:.6} s): the LCP ended in {status} after {pivots} pivots; the LCP was written to {dump}")]
    Lcp {
        step: usize,
        time: f64,
        status: LcpStatus,
        pivots: usize,
        dump: String,
    },
    #[error("step {step} (t = {time:.6} s): {what}")]
    Numerical {
        step: usize,
        time: f64,
        what: String,
    },
    #[error("bad input: {0}")]
    Input(String),
}

/// A reusable time-stepper for one model.
pub struct Stepper {
    pub model: Model,
    pub settings: StepperSettings,
    /// Bilateral constraints (loop closures), if any.
    pub bilateral: Vec<Bilateral>,
    asm: assemble::Assembly,
    lemke: LemkeSolver,
    last_basis: Vec<bool>,
    last_active: Vec<usize>,
    lcp_m: Option<nalgebra::DMatrix<f64>>,
    lcp_q: Option<nalgebra::DVector<f64>>,
    lcp_out: LcpSolution,
}

impl Stepper {
    pub fn new(model: Model, settings: StepperSettings) -> Self {
        let asm = assemble::Assembly::new(&model);
        let lemke = LemkeSolver::new(settings.lemke.clone());
        Self {
            model,
            settings,
            bilateral: vec![],
            asm,
            lemke,
            last_basis: vec![],
            last_active: vec![],
            lcp_m: None,
            lcp_q: None,
            lcp_out: LcpSolution::default(),
        }
    }

    /// Where the LCP of `step` is written.
    pub fn dump_path(&self, step: usize) -> PathBuf {
        let dir = self
            .settings
            .dump_dir
            .clone()
            .unwrap_or_else(std::env::temp_dir);
        dir.join(format!("ctopt-lcp-step{step}-{}.json", std::process::id()))
    }

    /// Advance `(q, v)` in place by one step of length `h` with inputs `u` and clutch
    /// engagements `clutch`. `step` and `time` only label errors.
    #[allow(clippy::too_many_arguments)] // the state, its inputs and h, and two error labels
    pub fn step(
        &mut self,
        q: &mut [f64],
        v: &mut [f64],
        u: &[f64],
        clutch: &[f64],
        h: f64,
        step: usize,
        time: f64,
    ) -> Result<StepRecord, StepError> {
        let n = self.model.dof();
        if q.len() != n
            || v.len() != n
            || u.len() != self.model.n_inputs()
            || clutch.len() != self.model.clutches.len()
        {
            return Err(StepError::Input(format!(
                "expected q, v of length {n}, u of length {}, clutch of length {}; got {}, {}, {}, {}",
                self.model.n_inputs(),
                self.model.clutches.len(),
                q.len(),
                v.len(),
                u.len(),
                clutch.len()
            )));
        }
        if !(h > 0.0 && h.is_finite()) {
            return Err(StepError::Input(format!(
                "time step h = {h} is not positive"
            )));
        }
        let num = |what: String| StepError::Numerical { step, time, what };
        if let Some(i) = q
            .iter()
            .chain(v.iter())
            .chain(u.iter())
            .position(|x| !x.is_finite())
        {
            return Err(num(format!(
                "non-finite state or input (entry {i} of q, v, u)"
            )));
        }
        if self.settings.evaluation == Evaluation::Start {
            self.asm
                .free_step(
                    &self.model,
                    &self.bilateral,
                    q,
                    v,
                    u,
                    clutch,
                    h,
                    &self.settings,
                )
                .map_err(num)?;
            return self.solve_step(q, v, h, step, time);
        }
        // Backward Euler by fixed-point iteration: v_e <- v+(q_k + h v_e, v_e).
        let (q0, v0) = (q.to_vec(), v.to_vec());
        let mut ve = v0.clone();
        let mut qe = vec![0.0; n];
        let mut last: Option<StepRecord> = None;
        let mut accel = anderson::Anderson::new(self.settings.end_anderson);
        for it in 0..self.settings.end_iterations.max(1) {
            for i in 0..n {
                qe[i] = q0[i] + h * ve[i];
            }
            self.asm
                .free_step_at(
                    &self.model,
                    &self.bilateral,
                    &qe,
                    &ve,
                    &v0,
                    u,
                    clutch,
                    h,
                    Some(&ve),
                )
                .map_err(num)?;
            q.copy_from_slice(&q0);
            v.copy_from_slice(&v0);
            let mut rec = self.solve_step(q, v, h, step, time)?;
            let change = v
                .iter()
                .zip(&ve)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            let next = accel.next(&ve, v);
            ve.copy_from_slice(&next);
            rec.end_iterations = it + 1;
            rec.end_change = change;
            last = Some(rec);
            if change <= self.settings.end_tolerance_for(v) {
                break;
            }
        }
        Ok(last.expect("at least one iteration"))
    }

    /// The LCP of the assembled step, and the state update.
    fn solve_step(
        &mut self,
        q: &mut [f64],
        v: &mut [f64],
        h: f64,
        step: usize,
        time: f64,
    ) -> Result<StepRecord, StepError> {
        let num = |what: String| StepError::Numerical { step, time, what };
        let active = self.asm.select_active(&self.model, h, &self.settings);
        let size = self.asm.lcp_size();
        let mut rec = StepRecord {
            lcp_size: size,
            lcp_status: LcpStatus::Solved,
            ..Default::default()
        };
        let mut z = vec![0.0; size];
        if size > 0 {
            let (mut m, mut qv) = match (self.lcp_m.take(), self.lcp_q.take()) {
                (Some(m), Some(qv)) if m.nrows() == size => (m, qv),
                _ => (
                    nalgebra::DMatrix::zeros(size, size),
                    nalgebra::DVector::zeros(size),
                ),
            };
            self.asm.lcp(&mut m, &mut qv, h);
            let problem = LcpProblem::new(m, qv).map_err(|e| num(format!("LCP data: {e}")))?;
            if self.settings.dump_steps.contains(&step) {
                let path = self.dump_path(step);
                problem
                    .write_json(&path)
                    .map_err(|e| num(format!("cannot dump the LCP to {}: {e}", path.display())))?;
                rec.dump = Some(path.display().to_string());
            }
            let warm = self.settings.warm_start
                && active == self.last_active
                && self.last_basis.len() == size;
            let basis = std::mem::take(&mut self.last_basis);
            let res = self.lemke.solve_into(
                &problem,
                if warm { Some(&basis) } else { None },
                &mut self.lcp_out,
            );
            res.map_err(|e| num(format!("LCP settings: {e}")))?;
            let scale = problem.q().iter().fold(1.0f64, |a, x| a.max(x.abs()));
            let loose = |sol: &LcpSolution| {
                let r = &sol.residuals;
                sol.status == LcpStatus::NumericalFailure
                    && [-r.min_z, -r.min_w, r.complementarity, r.linear]
                        .iter()
                        .all(|e| *e <= self.settings.accept_tolerance * scale)
            };
            if !loose(&self.lcp_out) {
                rec.regularized = self
                    .lemke
                    .fallback(
                        &problem,
                        self.settings.lcp_regularization,
                        &mut self.lcp_out,
                    )
                    .map_err(|e| num(format!("LCP settings: {e}")))?;
            }
            let loose = loose(&self.lcp_out);
            let sol = &self.lcp_out;
            rec.lcp_status = sol.status;
            rec.pivots = sol.pivots;
            // From the previous step's basis, not from the regularised copy's.
            rec.warm_started = sol.warm_started && !rec.regularized;
            if loose {
                rec.loose = true;
            }
            if sol.status != LcpStatus::Solved && !loose {
                let dir = self
                    .settings
                    .dump_dir
                    .clone()
                    .unwrap_or_else(std::env::temp_dir);
                let path = dir.join(format!("ctopt-lcp-step{step}-{}.json", std::process::id()));
                let dump = match problem.write_json(&path) {
                    Ok(()) => path.display().to_string(),
                    Err(e) => format!("(could not write {}: {e})", path.display()),
                };
                return Err(StepError::Lcp {
                    step,
                    time,
                    status: sol.status,
                    pivots: sol.pivots,
                    dump,
                });
            }
            z.copy_from_slice(sol.z.as_slice());
            self.last_basis = sol.basis.clone();
            let (m, qv) = problem.into_parts();
            self.lcp_m = Some(m);
            self.lcp_q = Some(qv);
        }
        self.last_active = active;
        self.asm
            .finish(&self.model, q, v, &z, h, &self.settings, &mut rec)
            .map_err(num)?;
        if let Some(i) = v
            .iter()
            .position(|x| !x.is_finite() || x.abs() > self.settings.max_speed)
        {
            return Err(num(format!(
                "blow-up: v[{i}] = {:.3e} ({})",
                v[i], self.model.joints[i].name
            )));
        }
        Ok(rec)
    }
}
