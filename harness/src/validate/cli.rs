//! `ctopt validate PLAN.json` and `ctopt run TASK.toml`: command-line arguments and drivers.

use super::{load_plan, summary_lines, validate, write_outputs, Options, Thresholds};
use crate::engines::{self, lcp::EvaluationArg};
use optimizer::transcription::Plan;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Validation options shared by `ctopt validate` and `ctopt run`.
#[derive(clap::Args, Debug, Clone)]
pub struct ValidateFlags {
    /// Engines to replay in, comma-separated: `lcp`, `rapier` [default: every engine; an engine
    /// that cannot represent the model is then skipped with a message, while an explicitly
    /// requested one is an error].
    #[arg(long, value_delimiter = ',')]
    pub engines: Option<Vec<String>>,
    /// Engine steps per knot interval, inputs held [default: 1 for lcp (the plan's own step),
    /// 4 for rapier].
    #[arg(long)]
    pub substeps: Option<usize>,
    /// Where the LCP stepper evaluates the model in each step.
    #[arg(long, value_enum, default_value_t = EvaluationArg::End)]
    pub lcp_evaluation: EvaluationArg,
    /// Largest allowed drift: position-error norm (over coordinates, max over knots); also the
    /// threshold of the reported time of first exceedance.
    #[arg(long, default_value_t = 0.05)]
    pub drift_threshold: f64,
    /// Smallest allowed fraction of intervals whose mode equals the plan's, per contact and per
    /// joint limit.
    #[arg(long, default_value_t = 0.9)]
    pub min_mode_agreement: f64,
    /// Largest allowed penetration of a replay (m).
    #[arg(long, default_value_t = 5e-3)]
    pub max_penetration: f64,
    /// Largest allowed joint-limit violation of a replay (rad or m).
    #[arg(long, default_value_t = 1e-2)]
    pub max_limit_violation: f64,
    /// Also check the plan's own recomputed constraint residuals (dynamics, complementarity,
    /// penetration, friction cone, joint limits) against this [default: not checked].
    #[arg(long)]
    pub max_plan_residual: Option<f64>,
    /// Periods of a periodic plan to replay: its inputs repeated with the mirror map of its
    /// `[periodic]` applied every other period, the replay continuing from its own state (open
    /// loop), compared with the plan repeated alike; reports the drift per period and the
    /// period in which the replay first leaves the plan.
    #[arg(long, default_value_t = 1)]
    pub periods: usize,
    /// Largest allowed engine disagreement: position-error norm between an engine's replay and
    /// the LCP stepper's at the same step (the open-loop gate of every engine but lcp).
    #[arg(long, default_value_t = 0.05)]
    pub agreement_threshold: f64,
    /// Finest refinement of the discretisation check: the plan against the LCP stepper's
    /// replay with 1, 2, 4, ... up to this many steps per knot interval (0: no check).
    #[arg(long, default_value_t = 16)]
    pub refinement: usize,
    /// Also check the plan's discretisation error (its drift from the finest refinement)
    /// against this [default: reported, not checked].
    #[arg(long)]
    pub max_discretisation_error: Option<f64>,
    /// Feedback in the replays: `none` (open loop) or `tvlqr` (time-varying LQR about the
    /// plan, linearised with its active contacts held; every engine then replays open and
    /// closed loop, and the closed-loop replays are checked).
    #[arg(long, value_enum, default_value_t = ControllerArg::None)]
    pub controller: ControllerArg,
    /// TVLQR state weights per knot: two values (every position, every velocity) or one per
    /// position then one per velocity.
    #[arg(long, value_delimiter = ',', default_values_t = [100.0, 1.0])]
    pub q_weights: Vec<f64>,
    /// TVLQR input weights per knot: one value (every input) or one per actuator.
    #[arg(long, value_delimiter = ',', default_values_t = [0.01])]
    pub r_weights: Vec<f64>,
    /// TVLQR weight per N^2 of the held contact and limit forces' deviation from the plan's
    /// (keeps the feedback from pulling a foot off the ground or out of its friction cone).
    #[arg(long, default_value_t = 0.0)]
    pub force_weight: f64,
    /// Also replay with the model perturbed (masses and inertias +-10%, friction +-30%, a 10 N
    /// push on the base for 0.1 s from mid-period), closed loop with a controller, and report
    /// which replays stay within the drift threshold.
    #[arg(long)]
    pub robustness: bool,
    /// Model to validate against (built-in name or model file) [default: the plan's `model`,
    /// loaded from its `model_file` when it has one].
    #[arg(long)]
    pub model: Option<String>,
}

/// The feedback of a replay, as a command-line value.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerArg {
    /// Open loop: the plan's inputs.
    #[default]
    None,
    /// Time-varying LQR about the plan through contact.
    Tvlqr,
}

/// Arguments of `ctopt validate`.
#[derive(clap::Args, Debug)]
pub struct ValidateArgs {
    /// A plan file written by `ctopt plan` (plan.json).
    pub plan: PathBuf,
    /// Output folder for validation.json and validation.mcap [default: the plan's folder].
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub flags: ValidateFlags,
}

/// Arguments of `ctopt run`.
#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// What `ctopt plan` takes (validation.json and validation.mcap go to the same folder).
    #[command(flatten)]
    pub plan: crate::plan_cmd::PlanArgs,
    #[command(flatten)]
    pub flags: ValidateFlags,
}

impl ValidateFlags {
    /// The validation options these flags describe.
    pub fn options(&self) -> Result<Options, String> {
        let mut o = Options::default();
        let mut settings = engines::Settings::default();
        settings.lcp.evaluation = self.lcp_evaluation.into();
        if let Some(list) = &self.engines {
            let mut chosen: Vec<std::sync::Arc<dyn engines::Engine>> = Vec::new();
            for s in list.iter().filter(|s| !s.trim().is_empty()) {
                let e =
                    engines::by_name_with(s, &settings).map_err(|e| format!("--engines: {e}"))?;
                if !chosen.iter().any(|c| c.name() == e.name()) {
                    chosen.push(e);
                }
            }
            if chosen.is_empty() {
                return Err("--engines: no engine given".into());
            }
            o.engines = chosen;
            o.explicit = true;
            o.reference = engines::by_name_with("lcp", &settings).ok();
        } else {
            o.engines = engines::all_with(&settings);
        }
        if let Some(k) = self.substeps {
            if k == 0 {
                return Err("--substeps must be at least 1".into());
            }
            if k > 10_000 {
                return Err(format!(
                    "--substeps {k}: at most 10000 per step are supported"
                ));
            }
            o.substeps = Some(k);
        }
        if self.periods == 0 || self.periods > 10_000 {
            return Err(format!(
                "--periods {}: give a count from 1 to 10000",
                self.periods
            ));
        }
        o.periods = self.periods;
        let pos = |name: &str, x: f64| {
            if x.is_finite() && x >= 0.0 {
                Ok(x)
            } else {
                Err(format!("--{name} {x} must be a finite non-negative number"))
            }
        };
        o.thresholds = Thresholds {
            drift: pos("drift-threshold", self.drift_threshold)?,
            min_mode_agreement: pos("min-mode-agreement", self.min_mode_agreement)?,
            max_penetration: pos("max-penetration", self.max_penetration)?,
            max_limit_violation: pos("max-limit-violation", self.max_limit_violation)?,
            max_plan_residual: self
                .max_plan_residual
                .map(|x| pos("max-plan-residual", x))
                .transpose()?,
            agreement: pos("agreement-threshold", self.agreement_threshold)?,
            max_discretisation_error: self
                .max_discretisation_error
                .map(|x| pos("max-discretisation-error", x))
                .transpose()?,
        };
        if self.refinement > 4096 {
            return Err(format!(
                "--refinement {}: at most 4096 steps per interval are supported",
                self.refinement
            ));
        }
        o.refinement = self.refinement;
        o.robustness = self.robustness;
        if self.controller == ControllerArg::Tvlqr {
            o.controller = Some(crate::control::TvlqrSettings {
                q_weights: self.q_weights.clone(),
                r_weights: self.r_weights.clone(),
                force_weight: self.force_weight,
            });
        }
        Ok(o)
    }
}

/// Validate an in-memory plan, write the outputs into `out`, print the summary; exit code
/// 0 (every check passed), 1 (a check failed) or 2 (bad input).
pub fn validate_and_report(
    plan: &Plan,
    raw: &serde_json::Value,
    plan_file: &str,
    out: &Path,
    flags: &ValidateFlags,
) -> ExitCode {
    match validate_inner(plan, raw, plan_file, out, flags) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("ctopt validate: {e}");
            ExitCode::from(2)
        }
    }
}

fn validate_inner(
    plan: &Plan,
    raw: &serde_json::Value,
    plan_file: &str,
    out: &Path,
    flags: &ValidateFlags,
) -> Result<bool, String> {
    let opts = flags.options()?;
    let model_name = flags.model.clone().unwrap_or_else(|| plan.model.clone());
    let model = super::plan_model(&model_name, plan)
        .map_err(|e| format!("{plan_file}: model '{model_name}': {e}"))?;
    let o = validate(&model, plan, plan_file, &opts).map_err(|e| e.0)?;
    write_outputs(out, &model, &o, raw)?;
    for l in summary_lines(&o.report) {
        println!("{l}");
    }
    println!(
        "{}: {}; wrote {} and {}",
        plan_file,
        if o.report.pass {
            "all checks passed"
        } else {
            "CHECKS FAILED"
        },
        out.join("validation.json").display(),
        out.join("validation.mcap").display()
    );
    Ok(o.report.pass)
}

/// `ctopt validate`.
pub fn run_validate(a: &ValidateArgs) -> ExitCode {
    let file = a.plan.display().to_string();
    let (plan, raw) = match load_plan(&a.plan) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("ctopt validate: {e}");
            return ExitCode::from(2);
        }
    };
    let out = a.out.clone().unwrap_or_else(|| {
        a.plan
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    });
    validate_and_report(&plan, &raw, &file, &out, &a.flags)
}

/// `ctopt run`: plan (writes OUT/plan.json and the plots), then validate into OUT. Exit code
/// 2 when planning could not run, 1 when the solver did not reach "optimal" or a check failed.
pub fn run_task(args: &RunArgs) -> ExitCode {
    let a = &args.plan;
    if let Err(e) = args.flags.options() {
        eprintln!("ctopt run: {e}");
        return ExitCode::from(2);
    }
    let o = crate::plan_cmd::SolveOptions {
        guess: a.guess.as_deref(),
        verbose: a.verbose,
        plots: !a.no_plots,
        ..Default::default()
    };
    let plan = match crate::plan_cmd::solve_task(&a.task, &a.out, &o) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("ctopt run: {e}");
            return ExitCode::from(2);
        }
    };
    println!(
        "{}: plan {} in {} SQP iterations, {:.3} s; objective {:.6}; wrote {}",
        a.task.display(),
        plan.status,
        plan.iterations,
        plan.solve_time_s,
        plan.objective,
        a.out.join("plan.json").display()
    );
    let raw = serde_json::to_value(&plan).unwrap_or(serde_json::Value::Null);
    let file = a.out.join("plan.json").display().to_string();
    let code = validate_and_report(&plan, &raw, &file, &a.out, &args.flags);
    if plan.status != optimizer::SqpStatus::Optimal && code == ExitCode::SUCCESS {
        eprintln!(
            "ctopt run: the solver stopped with status {} ({})",
            plan.status, plan.message
        );
        return ExitCode::from(1);
    }
    code
}
