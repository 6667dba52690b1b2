//! Iteration log: fixed columns, printed to stderr on request and passed to observers.

use super::qp::QpStatus;

/// What an SQP solve is, in the MPCC driver's terms ([`crate::mpcc`]): every iteration record
/// carries the phase it belongs to, so that progress can be told and the log read per phase.
/// Stages, pieces and rounds are numbered from 1.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Phase {
    /// A plain NLP solve, not driven by the MPCC driver.
    Nlp,
    /// Stage `stage` of `stages` of the relaxation schedule, with `alpha_i beta_i <= eps`
    /// (slack form) or `G_i H_i <= eps` (product form).
    Stage {
        /// The stage, 1..=stages.
        stage: usize,
        /// Entries in the schedule.
        stages: usize,
        /// The relaxation of this stage.
        eps: f64,
    },
    /// Stage `stage` of `stages` of the penalty schedule, `rho sum alpha_i beta_i` in the
    /// objective.
    PenaltyStage {
        /// The stage, 1..=stages.
        stage: usize,
        /// Entries in the schedule.
        stages: usize,
        /// The penalty weight of this stage.
        rho: f64,
    },
    /// A piece NLP (every pair fixed to one side) after stage `stage` of `stages`: piece 1
    /// is the branch the stage identified, piece `j > 1` follows `j - 1` rounds of flips of
    /// biactive pairs. After the last stage this is also the tightened polish.
    Piece {
        /// The stage the branch came from, 1..=stages.
        stage: usize,
        /// Entries in the schedule.
        stages: usize,
        /// The piece, 1..; `piece - 1` flip rounds precede it.
        piece: usize,
    },
    /// Round `round` of the branch polish after the schedule: degenerate pairs whose
    /// multipliers have the wrong sign fixed to the other side, at eps = 0.
    Polish {
        /// The round, 1..=3.
        round: usize,
    },
}

impl Phase {
    /// The phase in words: `stage 2 of 4 (eps 1e-4)`, `piece 3 after stage 2 of 4 (flip
    /// round 2)`, `polish round 1`.
    pub fn describe(&self) -> String {
        match *self {
            Phase::Nlp => "NLP".into(),
            Phase::Stage { stage, stages, eps } => {
                format!("stage {stage} of {stages} (eps {})", short(eps))
            }
            Phase::PenaltyStage { stage, stages, rho } => {
                format!("stage {stage} of {stages} (penalty {})", short(rho))
            }
            Phase::Piece {
                stage,
                stages,
                piece,
            } => {
                if piece > 1 {
                    format!(
                        "piece {piece} after stage {stage} of {stages} (flip round {})",
                        piece - 1
                    )
                } else {
                    format!("piece 1 after stage {stage} of {stages}")
                }
            }
            Phase::Polish { round } => format!("polish round {round}"),
        }
    }
}

/// A schedule parameter with as few digits as it needs (`0`, `1e-4`, `2.5e-1`).
fn short(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else {
        let s = format!("{x:e}");
        s.strip_suffix("e0").map(str::to_string).unwrap_or(s)
    }
}

/// Which of the two solves of a task with a free duration and `time.hold_duration_first`
/// (`optimizer::transcription::plan`) a record belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DurationPass {
    /// The first solve, with the step variables held at their guess.
    Held,
    /// The second solve, from the first one's solution, with the duration free.
    Free,
}

/// One line of the iteration log.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct IterationRecord {
    /// Iteration number (0 is the starting point).
    pub iter: usize,
    /// Objective (unscaled).
    pub objective: f64,
    /// Max constraint/bound violation (unscaled).
    pub infeasibility: f64,
    /// Scaled stationarity residual.
    pub stationarity: f64,
    /// Scaled complementarity residual (multipliers times slacks).
    pub complementarity: f64,
    /// Step length alpha of the previous iteration (0 at the start).
    pub step: f64,
    /// Infinity norm of the previous step `alpha d`.
    pub step_norm: f64,
    /// l1 merit function value (scaled problem).
    pub merit: f64,
    /// Penalty parameter (elastic QP and merit).
    pub penalty: f64,
    /// Complementarity relaxation eps (NaN when not an MPCC stage).
    pub eps: f64,
    /// Status of the previous QP.
    pub qp_status: Option<QpStatus>,
    /// Interior-point iterations of the previous QP(s).
    pub qp_iterations: u32,
    /// Convexification of the previous iteration: `delta` of `H + delta I` (>= 0) or
    /// `-rho` of `H + rho J_A'J_A` (< 0).
    pub regularization: f64,
    /// Whether the previous Hessian had element blocks clipped to PSD.
    pub clipped: bool,
    /// Whether the previous step used a second-order correction.
    pub soc: bool,
    /// Seconds since this SQP solve (this phase) started.
    pub time: f64,
    /// The phase of the MPCC solve this iteration belongs to.
    pub phase: Phase,
    /// With the duration held first: which of the two solves (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration: Option<DurationPass>,
}

/// Receives each iteration record.
pub trait IterationObserver {
    /// Called once per iteration, after the convergence test.
    fn on_iteration(&mut self, rec: &IterationRecord);
}

impl<F: FnMut(&IterationRecord)> IterationObserver for F {
    fn on_iteration(&mut self, rec: &IterationRecord) {
        self(rec)
    }
}

/// Header line matching [`format_record`].
pub fn header() -> String {
    format!(
        "{:>5} {:>14} {:>9} {:>9} {:>9} {:>8} {:>10} {:>8} {:>8} {:>6} {:>5} {:>9}",
        "iter",
        "objective",
        "infeas",
        "station",
        "compl",
        "step",
        "merit",
        "penalty",
        "eps",
        "qp",
        "qpit",
        "reg"
    )
}

/// One fixed-width line.
pub fn format_record(r: &IterationRecord) -> String {
    let eps = if r.eps.is_nan() {
        "-".to_string()
    } else {
        format!("{:8.1e}", r.eps)
    };
    format!(
        "{:>5} {:>14.7e} {:>9.2e} {:>9.2e} {:>9.2e} {:>8.1e} {:>10.3e} {:>8.1e} {:>8} {:>6} {:>5} {:>9.1e}{}{}",
        r.iter,
        r.objective,
        r.infeasibility,
        r.stationarity,
        r.complementarity,
        r.step,
        r.merit,
        r.penalty,
        eps,
        r.qp_status.map(|s| s.label()).unwrap_or("-"),
        r.qp_iterations,
        r.regularization,
        if r.soc { " s" } else { "" },
        if r.clipped { " c" } else { "" }
    )
}
