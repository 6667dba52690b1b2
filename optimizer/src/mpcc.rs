//! Complementarity reformulations and the relaxation schedule.
//!
//! A complementarity constraint `0 <= G(x) _|_ H(x) >= 0` becomes plain constraints:
//! - [`Reformulation::Slack`] (Fletcher et al., paper eqs. 26-29): slacks `alpha = G(x)`,
//!   `beta = H(x)`, bounds `alpha, beta >= 0`, and `alpha_i beta_i <= eps`. Bounds and the
//!   linear parts stay satisfied by every QP step.
//! - [`Reformulation::Product`] (Anitescu, eqs. 23-25): `G >= 0`, `H >= 0`, `G_i H_i <= eps`.
//! - [`Reformulation::Penalty`]: slacks as above and `rho sum alpha_i beta_i` in the
//!   objective, with `rho` increased along [`MpccSettings::penalty_schedule`] until the
//!   complementarity residual is below tolerance.
//!
//! With the relaxation, [`solve_mpcc`] solves a sequence of problems with
//! `eps` from [`MpccSettings::eps_schedule`] (the last entry should be 0), each warm-started
//! from the previous solution and multipliers. At `eps = 0` the problem has no constraint
//! qualification; the elastic mode of the SQP keeps the QPs feasible (Anitescu 2005).

use std::time::Instant;

use crate::builder::{Program, ProgramBuilder};
use crate::nlp::Nlp;
use crate::sqp::{IterationObserverBox, SqpResult, SqpSettings, SqpSolver, SqpStatus};

/// How complementarity constraints are turned into NLP constraints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Reformulation {
    /// Fletcher's slack form (default).
    Slack,
    /// Anitescu's product form.
    Product,
    /// Slack variables with an objective penalty.
    Penalty,
}

/// Settings of the MPCC driver.
#[derive(Clone, Debug)]
pub struct MpccSettings {
    /// Reformulation. Default [`Reformulation::Slack`].
    pub reformulation: Reformulation,
    /// Relaxation schedule (slack and product forms). Default `[1e-2, 1e-4, 0]`.
    pub eps_schedule: Vec<f64>,
    /// Penalty schedule (penalty form). Default `[10, 100, 1e3, 1e4, 1e5]`.
    pub penalty_schedule: Vec<f64>,
    /// KKT tolerance of the intermediate (`eps > 0`) solves. Default `1e-4`.
    pub intermediate_tol: f64,
    /// After the schedule, re-solve with the branch fixed at degenerate pairs that are not
    /// strongly stationary (or when the solve did not reach `Optimal`). Default true.
    pub branch_polish: bool,
    /// Before the final (`eps = 0`) solve, fix the branch of each clearly separated pair
    /// (`max >= 10 min` at the relaxed solution: the smaller of `alpha_i, beta_i` to 0), making
    /// the last solve regular where the relaxation has decided; wrong
    /// branches are flipped by the polish step using the bound multipliers.
    pub fix_branches: bool,
    /// When the schedule ends feasible (complementarity <= 1e-6) but not `Optimal` (the NLP
    /// test stalls near biactive pairs), solve the tightened NLP of the identified branch
    /// ([`crate::stationarity::tightened`]) from that point, and keep it when it is optimal
    /// and not worse. Default true.
    pub tightened_polish: bool,
    /// Settings of each SQP solve (the final one uses `sqp.tol`).
    pub sqp: SqpSettings,
}

impl Default for MpccSettings {
    fn default() -> Self {
        Self {
            reformulation: Reformulation::Slack,
            eps_schedule: vec![1e-2, 1e-4, 0.0],
            penalty_schedule: vec![10.0, 100.0, 1e3, 1e4, 1e5],
            intermediate_tol: 1e-4,
            branch_polish: true,
            fix_branches: true,
            tightened_polish: true,
            sqp: SqpSettings::default(),
        }
    }
}

/// Summary of one stage of the schedule.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StageSummary {
    /// Relaxation eps (or penalty rho for the penalty form).
    pub parameter: f64,
    /// SQP status.
    pub status: SqpStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// Objective (of the original problem, without penalty terms).
    pub objective: f64,
    /// `max |min(G_i, H_i)|`.
    pub complementarity: f64,
    /// Seconds.
    pub time: f64,
}

/// Result of [`solve_mpcc`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct MpccResult {
    /// The final SQP result (its `x` includes the slack variables, after the original ones).
    pub sqp: SqpResult,
    /// Original variables only.
    pub x: Vec<f64>,
    /// Objective of the original problem at `x`.
    pub objective: f64,
    /// `max_i |min(G_i(x), H_i(x))|`.
    pub complementarity: f64,
    /// Per-stage summaries.
    pub stages: Vec<StageSummary>,
    /// Total SQP iterations over all stages.
    pub iterations: usize,
    /// Total seconds.
    pub time: f64,
}

impl MpccResult {
    /// Final status.
    pub fn status(&self) -> SqpStatus {
        self.sqp.status
    }
}

fn original_objective(b: &ProgramBuilder, x: &[f64]) -> f64 {
    b.costs
        .iter()
        .map(|c| c.weight * c.binding.eval(x).iter().sum::<f64>())
        .sum()
}

/// Solves the program built by `builder` with the configured reformulation and schedule.
pub fn solve_mpcc(builder: &ProgramBuilder, settings: &MpccSettings) -> MpccResult {
    solve_mpcc_observed(builder, settings, None)
}

/// [`solve_mpcc`] with an observer receiving the iteration records of every stage.
pub fn solve_mpcc_observed(
    builder: &ProgramBuilder,
    settings: &MpccSettings,
    observer: Option<IterationObserverBox<'_>>,
) -> MpccResult {
    let mut res = solve_schedule(builder, settings, observer);
    let feasible_not_optimal = res.status() != SqpStatus::Optimal && res.complementarity <= 1e-6;
    if settings.tightened_polish && !builder.complementarities.is_empty() && feasible_not_optimal {
        let tn = crate::stationarity::tightened(builder, &res.x);
        let plain = MpccSettings {
            tightened_polish: false,
            ..settings.clone()
        };
        let polished = solve_schedule(&tn, &plain, None);
        let not_worse = polished.objective <= res.objective + 1e-9 * res.objective.abs().max(1.0);
        if polished.status() == SqpStatus::Optimal && not_worse {
            let (iters, time) = (
                res.iterations + polished.iterations,
                res.time + polished.time,
            );
            let mut stages = std::mem::take(&mut res.stages);
            stages.extend(polished.stages.iter().cloned());
            res = polished;
            res.iterations = iters;
            res.time = time;
            res.stages = stages;
            res.sqp.message = format!(
                "optimal on the branch the eps schedule identified (tightened NLP): {}",
                res.sqp.message
            );
        }
    }
    res
}

/// The eps (or penalty) schedule with branch fixing, without the tightened-NLP polish.
fn solve_schedule(
    builder: &ProgramBuilder,
    settings: &MpccSettings,
    mut observer: Option<IterationObserverBox<'_>>,
) -> MpccResult {
    let t0 = Instant::now();
    let mut prog: Program = builder.build(settings.reformulation);
    let n0 = builder.num_vars();
    let has_c = prog.has_complementarity();
    let params: Vec<f64> = if !has_c {
        vec![0.0]
    } else if settings.reformulation == Reformulation::Penalty {
        settings.penalty_schedule.clone()
    } else {
        settings.eps_schedule.clone()
    };
    let mut x = vec![0.0; prog.n()];
    prog.initial_point(&mut x);
    let mut lam: Option<Vec<f64>> = None;
    let mut stages = Vec::new();
    let mut last: Option<SqpResult> = None;
    let mut total_iter = 0;
    for (k, &par) in params.iter().enumerate() {
        let final_stage = k + 1 == params.len();
        let mut st = settings.sqp.clone();
        let label;
        if settings.reformulation == Reformulation::Penalty {
            prog.set_penalty(par);
            label = par;
        } else {
            prog.set_eps(par);
            label = if has_c { par } else { f64::NAN };
        }
        if !final_stage {
            st.tol = settings.intermediate_tol.max(st.tol);
            st.acceptable_feas_tol = st.acceptable_feas_tol.max(st.tol);
        }
        if final_stage
            && k > 0
            && settings.fix_branches
            && settings.reformulation != Reformulation::Product
            && lam.is_some()
        {
            // Fix each pair's branch from the relaxed solution (the smaller slack to 0): the
            // last solve is then a regular NLP; the polish below flips wrong branches.
            for (ar, br) in prog.slack_ranges.clone() {
                for (ja, jb) in ar.zip(br) {
                    // Only clearly separated pairs: ambiguous ones (both ~sqrt(eps)) stay free.
                    let (hi, lo) = (x[ja].max(x[jb]), x[ja].min(x[jb]));
                    if hi > 0.0 && hi >= 10.0 * lo {
                        let j = if x[ja] >= x[jb] { jb } else { ja };
                        prog.set_variable_bounds(j, 0.0, 0.0);
                        x[j] = 0.0;
                    }
                }
            }
        }
        let ts = Instant::now();
        let mut solver = SqpSolver::new(st);
        solver.eps_label = label;
        if let Some(obs) = observer.as_mut() {
            solver.add_observer(|r: &crate::sqp::log::IterationRecord| obs.on_iteration(r));
        }
        let res = solver.solve_from(&prog, &x, lam.as_deref());
        total_iter += res.iterations;
        let compl = prog.complementarity_residual(&res.x);
        stages.push(StageSummary {
            parameter: par,
            status: res.status,
            iterations: res.iterations,
            objective: original_objective(builder, &res.x),
            complementarity: compl,
            time: ts.elapsed().as_secs_f64(),
        });
        let usable = matches!(
            res.status,
            SqpStatus::Optimal | SqpStatus::Acceptable | SqpStatus::IterationLimit
        );
        if usable {
            x.copy_from_slice(&res.x);
            lam = Some(res.lambda.clone());
        }
        let done = settings.reformulation == Reformulation::Penalty
            && matches!(res.status, SqpStatus::Optimal | SqpStatus::Acceptable)
            && compl <= settings.sqp.tol;
        last = Some(res);
        if done || (final_stage && !usable) {
            break;
        }
        if !usable && res_is_fatal(last.as_ref().unwrap()) {
            break;
        }
    }
    let mut sqp = last.unwrap();
    if settings.branch_polish && settings.reformulation != Reformulation::Product && has_c {
        // Degenerate pairs (alpha_i = beta_i = 0) where a bound multiplier has the wrong sign
        // are not strongly stationary (or the solve failed near them): fix the branch the
        // objective does not want (the other slack to 0) and re-solve the restricted, regular
        // problem from the current point. Accepted only if it is optimal and not worse.
        for _round in 0..3 {
            let tiny = 1e-4;
            let mut fixes = Vec::new();
            let optimal = sqp.status == SqpStatus::Optimal;
            let mut unfixes = Vec::new();
            let wrong_tol = 10.0 * settings.sqp.tol;
            for (ar, br) in prog.slack_ranges.clone() {
                for (ja, jb) in ar.zip(br) {
                    let (a, b) = (sqp.x[ja], sqp.x[jb]);
                    let (_, xu) = prog.variable_bounds_vec();
                    let (ma, mb) = (sqp.mu[ja], sqp.mu[jb]);
                    if xu[ja] == 0.0 || xu[jb] == 0.0 {
                        // A fixed branch: flip it if the fixed slack wants to grow while the
                        // other one is at zero.
                        let (jf, jo) = if xu[ja] == 0.0 { (ja, jb) } else { (jb, ja) };
                        if sqp.x[jo] <= tiny && sqp.mu[jf] > wrong_tol && sqp.mu[jf] > sqp.mu[jo] {
                            unfixes.push(jf);
                            fixes.push(jo);
                        }
                        continue;
                    }
                    if a <= tiny && b <= tiny {
                        let wrong = ma.max(mb) > wrong_tol;
                        if !optimal || wrong {
                            fixes.push(if ma >= mb { jb } else { ja });
                        }
                    }
                }
            }
            if fixes.is_empty() {
                break;
            }
            let mut trial_prog_x = sqp.x.clone();
            for &j in &unfixes {
                prog.set_variable_bounds(j, 0.0, f64::INFINITY);
            }
            for &j in &fixes {
                prog.set_variable_bounds(j, 0.0, 0.0);
                trial_prog_x[j] = 0.0;
            }
            prog.set_eps(0.0);
            let ts = Instant::now();
            let mut solver = SqpSolver::new(settings.sqp.clone());
            solver.eps_label = 0.0;
            if let Some(obs) = observer.as_mut() {
                solver.add_observer(|r: &crate::sqp::log::IterationRecord| obs.on_iteration(r));
            }
            let res = solver.solve_from(&prog, &trial_prog_x, Some(&sqp.lambda));
            total_iter += res.iterations;
            let compl = prog.complementarity_residual(&res.x);
            stages.push(StageSummary {
                parameter: 0.0,
                status: res.status,
                iterations: res.iterations,
                objective: original_objective(builder, &res.x),
                complementarity: compl,
                time: ts.elapsed().as_secs_f64(),
            });
            let better = res.status == SqpStatus::Optimal
                && (!optimal
                    || res.objective <= sqp.objective + 1e-8 * (1.0 + sqp.objective.abs()));
            if better {
                sqp = res;
            } else {
                for &j in &fixes {
                    prog.set_variable_bounds(j, 0.0, f64::INFINITY);
                }
                for &j in &unfixes {
                    prog.set_variable_bounds(j, 0.0, 0.0);
                }
                break;
            }
        }
    }
    let xo = sqp.x[..n0].to_vec();
    MpccResult {
        objective: original_objective(builder, &sqp.x),
        complementarity: prog.complementarity_residual(&sqp.x),
        x: xo,
        sqp,
        stages,
        iterations: total_iter,
        time: t0.elapsed().as_secs_f64(),
    }
}

fn res_is_fatal(r: &SqpResult) -> bool {
    r.status == SqpStatus::TimeLimit
}
