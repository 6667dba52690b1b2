//! The TOML task file: model, knots, time, costs, constraints, guess, solver settings.
//! Every key is documented in `docs/tasks.md`; unknown keys and bad values are errors that
//! name the key.

use crate::builder::Reformulation;
use crate::sqp::HessianMode;
use robots::Model;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a task file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: {key}: {message}")]
    Invalid {
        file: String,
        key: String,
        message: String,
    },
    #[error("{file}: model: {0}", file = .1)]
    Model(robots::ModelError, String),
}

/// A state given in full (a list, one value per coordinate) or in part (by name).
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum StateValues {
    Full(Vec<f64>),
    Named(BTreeMap<String, f64>),
}

/// Initial, final or waypoint state constraints.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateSpec {
    pub q: Option<StateValues>,
    pub v: Option<StateValues>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaypointSpec {
    /// Knot index (0-based).
    pub knot: usize,
    pub q: Option<StateValues>,
    pub v: Option<StateValues>,
    /// Whether the guess interpolates through this waypoint (default true).
    #[serde(default = "yes")]
    pub guess: bool,
    /// Whether the trajectory must pass through it (default true; false: a guess-only
    /// waypoint).
    #[serde(default = "yes")]
    pub constrain: bool,
}

fn yes() -> bool {
    true
}

/// The most knots a task may have (a guard against a typo allocating terabytes).
pub const MAX_KNOTS: usize = 100_000;

/// Time discretisation: a fixed step `h`, or a variable step bounded by the total duration.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSpec {
    /// Fixed step (s).
    pub h: Option<f64>,
    /// Total duration bounds `[min, max]` (s) for a variable step.
    #[serde(default, deserialize_with = "robots::loader::exact::option")]
    pub duration: Option<[f64; 2]>,
    /// Initial guess of the duration (default: the midpoint of `duration`).
    pub duration_guess: Option<f64>,
    /// With `duration`: one step h_k per interval, tied pairwise by eq. 35
    /// (`h_2j-1 + h_2j = h_2j+1 + h_2j+2`), instead of one h for the whole trajectory.
    #[serde(default)]
    pub per_step: bool,
    /// With `duration`: solve first with the duration held at its guess, then release it and
    /// solve again from that solution (default true). From zero forces, the first QP with a
    /// free step shrinks h to absorb gravity's impulse (measured on gripper_lift).
    #[serde(default = "yes")]
    pub hold_duration_first: bool,
}

/// A quadratic tracking term `weight (x - target)^2` per knot on one coordinate's position
/// or velocity, one input, or one contact's normal force (N): exactly one of `coordinate`,
/// `input`, `force`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackSpec {
    pub coordinate: Option<String>,
    /// An actuator (knots 1..N-1).
    pub input: Option<String>,
    /// A contact, whose normal force is tracked (knots 1..N-1).
    pub force: Option<String>,
    /// Track the coordinate's velocity instead of its position.
    #[serde(default)]
    pub velocity: bool,
    pub target: f64,
    pub weight: f64,
    /// Only the final knot (default: knots 1..N-1).
    #[serde(default)]
    pub final_only: bool,
}

/// Costs (paper eq. 6 and the benchmark definition).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostSpec {
    /// Weight of `sum_k u_k . u_k` (per-actuator weights in `input_weights`). Default 1.
    #[serde(default = "one")]
    pub input: f64,
    pub input_weights: Option<Vec<f64>>,
    /// Multiply the input cost by h (`u'u dt`). Default false (the benchmark form).
    #[serde(default)]
    pub input_dt: bool,
    /// rho of `sum (lambda_x+^2 + lambda_x-^2 + gamma^2)`. Default 1e-4.
    #[serde(default = "rho")]
    pub friction: f64,
    /// Weight of the total time. Default 0.
    #[serde(default)]
    pub time: f64,
    #[serde(default)]
    pub track: Vec<TrackSpec>,
    /// Mechanical cost of transport (eq. 37): `weight * sum_k sum_i |u_i (B_i' v_k)| h /
    /// (m g distance)`, the absolute value split exactly into positive and negative power.
    pub transport: Option<TransportSpec>,
}

/// The cost of transport term (eq. 37).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransportSpec {
    pub weight: f64,
    /// The distance d of eq. 37 (m): the stride the task enforces.
    pub distance: f64,
}

/// Periodicity with a symmetry map (eqs. 38-40): the last knot equals the first with the
/// mirrored coordinates swapped; `free` coordinates (e.g. the forward position) are exempt,
/// and `stride` adds `q_N-1[coordinate] >= q_0[coordinate] + min`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PeriodicSpec {
    #[serde(default)]
    pub mirror: Vec<[String; 2]>,
    #[serde(default)]
    pub free: Vec<String>,
    pub stride: Option<StrideSpec>,
    /// The mean speed: `q_N-1[coordinate] - q_0[coordinate] >= min T` over the duration `T`
    /// (linear in the knots and the step).
    pub speed: Option<StrideSpec>,
}

impl PeriodicSpec {
    /// The symmetry part of the spec (mirror pairs and free coordinates), as a plan records it.
    pub fn symmetry(&self) -> super::plan::PlanPeriodic {
        super::plan::PlanPeriodic {
            mirror: self.mirror.clone(),
            free: self.free.clone(),
        }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrideSpec {
    pub coordinate: String,
    pub min: f64,
}

/// A foot-placement region: the contact point's x must lie in `x` over the knots.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub contact: String,
    #[serde(deserialize_with = "robots::loader::exact::array")]
    pub x: [f64; 2],
    #[serde(deserialize_with = "robots::loader::exact::array")]
    pub knots: [usize; 2],
}

fn one() -> f64 {
    1.0
}
fn rho() -> f64 {
    1e-4
}

impl Default for CostSpec {
    fn default() -> Self {
        Self {
            input: 1.0,
            input_weights: None,
            input_dt: false,
            friction: 1e-4,
            time: 0.0,
            track: vec![],
            transport: None,
        }
    }
}

/// Bounds on one coordinate (position or velocity) or one input over a knot range.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundSpec {
    /// A coordinate (its position, or its velocity with `velocity = true`), or
    pub coordinate: Option<String>,
    /// an actuator (knots 1..N-1; intersected with its effort limit): exactly one of the two.
    pub input: Option<String>,
    #[serde(default)]
    pub velocity: bool,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// Inclusive knot range `[first, last]`; default all knots (an input's: 1..N-1).
    #[serde(default, deserialize_with = "robots::loader::exact::option")]
    pub knots: Option<[usize; 2]>,
}

/// `phi_c(q_k) >= min` for a contact over a knot range (e.g. a flight phase).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClearanceSpec {
    pub contact: String,
    pub min: f64,
    #[serde(deserialize_with = "robots::loader::exact::array")]
    pub knots: [usize; 2],
}

/// Bounds on a contact's normal force over a knot range (force closure, gentle handling).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSpec {
    pub contact: String,
    pub min: Option<f64>,
    pub max: Option<f64>,
    #[serde(deserialize_with = "robots::loader::exact::array")]
    pub knots: [usize; 2],
}

/// Clutch engagements (eqs. 41-42). Every clutch of the model is a decision variable
/// `c_k in {0, 1}` at every knot, free to switch where its springs are at rest; this table
/// only pins or guesses them.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClutchSpec {
    /// Engagement per clutch at knot 0 (each 0 or 1); default free.
    pub initial: Option<Vec<f64>>,
    /// Engagement per clutch at the last knot; default free.
    #[serde(rename = "final")]
    pub goal: Option<Vec<f64>>,
    /// Guess at every knot (in [0, 1]; default 0, disengaged).
    pub guess: Option<f64>,
}

/// The initial guess.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuessSpec {
    /// "interpolate" (linear in q through start, waypoints and goal; v, u, forces zero) or
    /// "file" (a plan.json or trajectory JSON with `q`, `v` and optionally `u`).
    #[serde(default = "interp")]
    pub kind: String,
    pub file: Option<PathBuf>,
    /// Velocities of an interpolated guess: "zero" (default) or "differences".
    #[serde(default = "zero")]
    pub velocities: String,
    /// A seeded random perturbation of the guess (multi-start, `ctopt sweep` `starts`).
    pub perturb: Option<PerturbSpec>,
    /// The sketch of a gait (`kind = "gait"`).
    pub gait: Option<GaitSpec>,
}

/// `[guess.gait]`: a person's sketch of a gait, made into knots by inverse kinematics. The
/// named `coordinates` (the base, say) move linearly from their first to their second value
/// over the knots; every foot's contacts follow their foot (linear in x from its first to its
/// second value, on the ground, lifted by `lift sin(pi s)` at phase `s` in [0, 1]); the other
/// coordinates (the joints) are solved for, knot by knot, by damped least squares on the
/// contact positions within the joint limits, from `start` at the first knot and from the
/// previous knot's solution after it. Velocities are the finite differences of the knots,
/// inputs and forces zero.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GaitSpec {
    /// Coordinates moved linearly: `{ base_x = [0.0, 0.57], base_z = [0.8, 0.8] }`.
    #[serde(default)]
    pub coordinates: BTreeMap<String, [f64; 2]>,
    #[serde(default, rename = "foot")]
    pub feet: Vec<FootSpec>,
    /// The solved coordinates' values where the first knot's solve starts (the branch of a
    /// knee); default the model's home pose.
    #[serde(default)]
    pub start: BTreeMap<String, f64>,
}

/// One foot of a [`GaitSpec`]: its contacts keep their offsets from the first one at the
/// model's home pose (a foot flat on flat ground at home stays flat).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FootSpec {
    pub contacts: Vec<String>,
    /// World x of the first contact at the first and at the last knot (m).
    pub x: [f64; 2],
    /// Height of the swing arc at mid-phase (m); 0 for a stance foot. Default 0.
    #[serde(default)]
    pub lift: f64,
}

/// `[guess.perturb]`: after the guess is built, each position of the interior knots
/// 1..N-2 gets an offset drawn uniformly from `[-q, q]`, each velocity one from `[-v, v]`
/// (the coordinate's unit: m or rad, per second), then clipped to the variable's bounds.
/// The knots 0 and N-1 are left alone, so that the boundary conditions keep holding. The
/// offsets are a ChaCha8 stream seeded by `seed`, drawn knot by knot, coordinate by
/// coordinate: the same seed gives the same guess on every machine.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PerturbSpec {
    pub seed: u64,
    #[serde(default)]
    pub q: f64,
    #[serde(default)]
    pub v: f64,
}

fn interp() -> String {
    "interpolate".into()
}
fn zero() -> String {
    "zero".into()
}

impl Default for GuessSpec {
    fn default() -> Self {
        Self {
            kind: interp(),
            file: None,
            velocities: zero(),
            perturb: None,
            gait: None,
        }
    }
}

/// Solver settings a task may set.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSpec {
    /// Relaxation schedule `alpha beta <= eps` (default `[1e-2, 1e-4, 1e-6, 0]`).
    pub eps_schedule: Option<Vec<f64>>,
    /// Complementarity reformulation (default slack).
    pub reformulation: Option<Reformulation>,
    pub max_iterations: Option<usize>,
    pub time_limit: Option<f64>,
    pub tolerance: Option<f64>,
    /// Hessian of the QPs (default exact).
    pub hessian: Option<HessianMode>,
    /// Convexification of the exact Hessian (default active).
    pub convexify: Option<Convexify>,
    /// Interior-point method of the QPs (default the reduced one).
    pub qp: Option<crate::sqp::QpMethod>,
    /// Initial exact-penalty weight of the elastic mode (scaled problem; default `1e4`).
    pub penalty: Option<f64>,
    /// How the eps schedule is used (default piecewise).
    pub strategy: Option<Strategy>,
    /// Iteration cap of the identifying eps stages of the piecewise strategy (default 10).
    pub identify_iterations: Option<usize>,
    /// Merit values of the non-monotone Armijo test (`SqpSettings::nonmonotone`, default 1).
    pub nonmonotone: Option<usize>,
    /// Row scaling of the dynamics, eq. 7 (default none).
    pub dynamics_scaling: Option<DynamicsScaling>,
}

/// `[solver] convexify`: how the exact Hessian is made positive definite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Convexify {
    /// `rho J_A'J_A` on the active set first, then per-block clipping and `delta I` (default).
    Active,
    /// Per-block clipping and `delta I` only.
    Shift,
}

/// `[solver] strategy`: how the eps schedule is used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Each eps stage, capped at `identify_iterations`, only identifies a branch, which is
    /// then solved as a regular piece NLP with branch flips (default).
    Piecewise,
    /// Every stage solved in full.
    Schedule,
}

/// `[solver] dynamics_scaling`: row scaling of the dynamics residual (eq. 7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DynamicsScaling {
    /// Unscaled rows (default).
    None,
    /// Each row of a coordinate with `H_ii < 1` divided by `H_ii` at the initial
    /// configuration, so that it reads as a velocity change (light mechanisms such as the
    /// finger's spinner).
    Inertia,
}

/// The whole task file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Built-in model name, or path of a model companion file relative to the task file.
    pub model: String,
    /// Number of knots N (k = 0..N-1).
    pub knots: usize,
    pub time: TimeSpec,
    /// Override the model's gravity (e.g. 0 for `finger_nogravity`).
    pub gravity: Option<f64>,
    /// Override every contact's Coulomb friction coefficient.
    pub mu: Option<f64>,
    /// Override the model's terrain (what every ground contact touches), in the model file's
    /// `[terrain]` format.
    pub terrain: Option<robots::Terrain>,
    /// "complementarity" (default: limit impulses, eqs. 17-19) or "bounds" (plain bounds on q).
    pub joint_limits: Option<String>,
    /// Bound |u| by the model's effort limits (default true).
    pub effort_limits: Option<bool>,
    #[serde(default)]
    pub initial: StateSpec,
    #[serde(rename = "final", default)]
    pub goal: StateSpec,
    #[serde(default, rename = "waypoint")]
    pub waypoints: Vec<WaypointSpec>,
    #[serde(default)]
    pub cost: CostSpec,
    #[serde(default, rename = "bound")]
    pub bounds: Vec<BoundSpec>,
    #[serde(default, rename = "clearance")]
    pub clearances: Vec<ClearanceSpec>,
    #[serde(default, rename = "force")]
    pub forces: Vec<ForceSpec>,
    #[serde(default, rename = "region")]
    pub regions: Vec<RegionSpec>,
    pub periodic: Option<PeriodicSpec>,
    pub clutch: Option<ClutchSpec>,
    #[serde(default)]
    pub guess: GuessSpec,
    #[serde(default)]
    pub solver: Option<SolverSpec>,
    /// Free-form description.
    pub description: Option<String>,
}

/// A task with its model loaded and every name resolved.
#[derive(Clone, Debug)]
pub struct LoadedTask {
    pub task: Task,
    pub model: Model,
    /// The task file (for messages) and its folder (for relative paths).
    pub file: String,
    pub dir: PathBuf,
}

/// What a bound or a tracking term applies to, resolved from its names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// Coordinate `i`'s position.
    Position(usize),
    /// Coordinate `i`'s velocity.
    Velocity(usize),
    /// Actuator `a`'s input (knots 1..N-1).
    Input(usize),
    /// Contact `c`'s normal force (knots 1..N-1).
    NormalForce(usize),
}

impl Task {
    /// Read and check a task file.
    pub fn load(path: &Path) -> Result<LoadedTask, TaskError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| TaskError::Io {
            file: file.clone(),
            source,
        })?;
        let dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Self::parse(&text, &file, &dir)
    }

    /// Parse and check task text; `file` names it in errors, `dir` resolves relative paths.
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<LoadedTask, TaskError> {
        let task: Task = toml::from_str(text).map_err(|e| TaskError::Parse {
            file: file.into(),
            message: e.to_string(),
        })?;
        let mut model = match robots::builtin(&task.model) {
            Ok(m) => m,
            // A bare name that is no file is a misspelt built-in: say so, as `simulate` does.
            Err(e @ robots::ModelError::UnknownBuiltin(_))
                if !dir.join(&task.model).exists() && !task.model.ends_with(".toml") =>
            {
                return Err(TaskError::Model(e, file.into()))
            }
            Err(robots::ModelError::UnknownBuiltin(_)) => {
                robots::load_model(&dir.join(&task.model))
                    .map_err(|e| TaskError::Model(e, file.into()))?
            }
            Err(e) => return Err(TaskError::Model(e, file.into())),
        };
        if let Some(g) = task.gravity {
            if !(g >= 0.0 && g.is_finite()) {
                return Err(TaskError::Invalid {
                    file: file.into(),
                    key: "gravity".into(),
                    message: format!("{g} is not a finite non-negative number"),
                });
            }
            model.gravity = g;
        }
        if let Some(mu) = task.mu {
            if !(mu >= 0.0 && mu.is_finite()) {
                return Err(TaskError::Invalid {
                    file: file.into(),
                    key: "mu".into(),
                    message: format!("{mu} is not a finite non-negative number"),
                });
            }
            for c in &mut model.contacts {
                c.mu = mu;
            }
        }
        if let Some(t) = &task.terrain {
            t.check().map_err(|message| TaskError::Invalid {
                file: file.into(),
                key: "terrain".into(),
                message,
            })?;
            model.terrain = t.clone();
        }
        let lt = LoadedTask {
            task,
            model,
            file: file.into(),
            dir: dir.to_path_buf(),
        };
        lt.check()?;
        Ok(lt)
    }
}

impl LoadedTask {
    pub(crate) fn invalid(&self, key: &str, message: impl Into<String>) -> TaskError {
        TaskError::Invalid {
            file: self.file.clone(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// Resolve a state spec into per-coordinate optional values.
    pub fn resolve_state(
        &self,
        key: &str,
        s: &Option<StateValues>,
    ) -> Result<Vec<Option<f64>>, TaskError> {
        let n = self.model.dof();
        let mut out = vec![None; n];
        match s {
            None => {}
            Some(StateValues::Full(v)) => {
                if v.len() != n {
                    return Err(self.invalid(
                        key,
                        format!(
                            "has {} values; the model '{}' has {n} coordinates ({})",
                            v.len(),
                            self.model.name,
                            self.model.coordinates().join(", ")
                        ),
                    ));
                }
                for (i, x) in v.iter().enumerate() {
                    out[i] = Some(self.finite(key, *x)?);
                }
            }
            Some(StateValues::Named(m)) => {
                for (name, x) in m {
                    let i = self.coordinate(&format!("{key}.{name}"), name)?;
                    out[i] = Some(self.finite(&format!("{key}.{name}"), *x)?);
                }
            }
        }
        Ok(out)
    }

    pub(crate) fn coordinate(&self, key: &str, name: &str) -> Result<usize, TaskError> {
        self.model.coordinate(name).ok_or_else(|| {
            self.invalid(
                key,
                format!(
                    "the model has no coordinate '{name}' (it has {})",
                    self.model.coordinates().join(", ")
                ),
            )
        })
    }

    pub(crate) fn contact(&self, key: &str, name: &str) -> Result<usize, TaskError> {
        self.model
            .contacts
            .iter()
            .position(|c| c.name == name)
            .ok_or_else(|| {
                self.invalid(
                    key,
                    format!(
                        "the model has no contact '{name}' (it has {})",
                        self.model
                            .contacts
                            .iter()
                            .map(|c| c.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )
            })
    }

    fn finite(&self, key: &str, x: f64) -> Result<f64, TaskError> {
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.invalid(key, format!("{x} is not finite")))
        }
    }

    pub(crate) fn actuator(&self, key: &str, name: &str) -> Result<usize, TaskError> {
        let a = &self.model.actuators;
        a.iter().position(|x| x.name == name).ok_or_else(|| {
            let names: Vec<&str> = a.iter().map(|x| x.name.as_str()).collect();
            let have = if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            };
            self.invalid(
                key,
                format!("the model has no actuator '{name}' (it has {have})"),
            )
        })
    }

    /// Resolves exactly one of a coordinate (with `velocity`), an input or a contact force;
    /// `keys` names the ones the table has, for the message.
    pub(crate) fn quantity(
        &self,
        key: &str,
        keys: &str,
        (coordinate, velocity): (Option<&str>, bool),
        input: Option<&str>,
        force: Option<&str>,
    ) -> Result<Quantity, TaskError> {
        let q = match (coordinate, input, force) {
            (Some(c), None, None) => {
                let i = self.coordinate(key, c)?;
                if velocity {
                    Quantity::Velocity(i)
                } else {
                    Quantity::Position(i)
                }
            }
            (None, Some(a), None) => Quantity::Input(self.actuator(key, a)?),
            (None, None, Some(c)) => Quantity::NormalForce(self.contact(key, c)?),
            _ => return Err(self.invalid(key, format!("needs exactly one of {keys}"))),
        };
        if velocity && coordinate.is_none() {
            return Err(self.invalid(key, "'velocity' applies to a 'coordinate' only"));
        }
        Ok(q)
    }

    /// The quantity of bound `i`.
    pub(crate) fn bound_quantity(&self, i: usize) -> Result<Quantity, TaskError> {
        let b = &self.task.bounds[i];
        let (c, a) = (b.coordinate.as_deref(), b.input.as_deref());
        let keys = "'coordinate', 'input'";
        self.quantity(&format!("bound[{i}]"), keys, (c, b.velocity), a, None)
    }

    /// The quantity of tracking term `i`.
    pub(crate) fn track_quantity(&self, i: usize) -> Result<Quantity, TaskError> {
        let t = &self.task.cost.track[i];
        let (c, a, f) = (
            t.coordinate.as_deref(),
            t.input.as_deref(),
            t.force.as_deref(),
        );
        let keys = "'coordinate', 'input', 'force'";
        self.quantity(&format!("cost.track[{i}]"), keys, (c, t.velocity), a, f)
    }

    fn knot_range(&self, key: &str, r: [usize; 2]) -> Result<(), TaskError> {
        if r[0] > r[1] || r[1] >= self.task.knots {
            return Err(self.invalid(
                key,
                format!(
                    "knots [{}, {}] is not a range within 0..{}",
                    r[0],
                    r[1],
                    self.task.knots - 1
                ),
            ));
        }
        Ok(())
    }

    fn check_clutch(&self) -> Result<(), TaskError> {
        let Some(c) = &self.task.clutch else {
            return Ok(());
        };
        let names = &self.model.clutches;
        if names.is_empty() {
            return Err(self.invalid(
                "clutch",
                format!("the model '{}' has no clutches", self.model.name),
            ));
        }
        for (key, vals) in [("clutch.initial", &c.initial), ("clutch.final", &c.goal)] {
            let Some(vals) = vals else { continue };
            if vals.len() != names.len() {
                return Err(self.invalid(
                    key,
                    format!(
                        "has {} values; the model has {} clutches ({})",
                        vals.len(),
                        names.len(),
                        names.join(", ")
                    ),
                ));
            }
            if let Some(x) = vals.iter().find(|&&x| x != 0.0 && x != 1.0) {
                return Err(self.invalid(key, format!("{x} is not 0 or 1 (eq. 41)")));
            }
        }
        if let Some(g) = c.guess {
            if !(0.0..=1.0).contains(&g) {
                return Err(self.invalid("clutch.guess", format!("{g} is not in [0, 1]")));
            }
        }
        Ok(())
    }

    /// Weights, targets and limits: finite where a number is meant, non-negative where a
    /// weight is meant (a NaN would otherwise reach the solver as a silent zero or a failure).
    fn check_numbers(&self) -> Result<(), TaskError> {
        let t = &self.task;
        let weight = |key: &str, w: f64| -> Result<(), TaskError> {
            if w >= 0.0 && w.is_finite() {
                Ok(())
            } else {
                Err(self.invalid(key, format!("{w} is not a finite weight >= 0")))
            }
        };
        let finite = |key: &str, x: f64| -> Result<(), TaskError> {
            if x.is_finite() {
                Ok(())
            } else {
                Err(self.invalid(key, format!("{x} is not a finite number")))
            }
        };
        let c = &t.cost;
        weight("cost.input", c.input)?;
        weight("cost.friction", c.friction)?;
        weight("cost.time", c.time)?;
        for (i, w) in c.input_weights.iter().flatten().enumerate() {
            weight(&format!("cost.input_weights[{i}]"), *w)?;
        }
        for (i, tr) in c.track.iter().enumerate() {
            weight(&format!("cost.track[{i}].weight"), tr.weight)?;
            finite(&format!("cost.track[{i}].target"), tr.target)?;
        }
        if let Some(tp) = &c.transport {
            weight("cost.transport.weight", tp.weight)?;
            finite("cost.transport.distance", tp.distance)?;
            if !(self.model.total_mass() * self.model.gravity > 0.0) {
                return Err(self.invalid(
                    "cost.transport",
                    "the cost of transport divides by m g d: it needs gravity > 0",
                ));
            }
        }
        for (i, b) in t.bounds.iter().enumerate() {
            for (side, v) in [("lower", b.lower), ("upper", b.upper)] {
                if v.is_some_and(f64::is_nan) {
                    return Err(self.invalid(&format!("bound[{i}].{side}"), "is NaN"));
                }
            }
        }
        for (i, cl) in t.clearances.iter().enumerate() {
            finite(&format!("clearance[{i}].min"), cl.min)?;
        }
        for (i, f) in t.forces.iter().enumerate() {
            for (side, v) in [("min", f.min), ("max", f.max)] {
                if let Some(v) = v {
                    finite(&format!("force[{i}].{side}"), v)?;
                }
            }
            if let (Some(lo), Some(hi)) = (f.min, f.max) {
                if lo > hi {
                    return Err(
                        self.invalid(&format!("force[{i}]"), format!("min {lo} > max {hi}"))
                    );
                }
            }
        }
        for (i, r) in t.regions.iter().enumerate() {
            for x in r.x {
                finite(&format!("region[{i}].x"), x)?;
            }
        }
        if let Some(s) = t.periodic.as_ref().and_then(|p| p.stride.as_ref()) {
            finite("periodic.stride.min", s.min)?;
        }
        if let Some(g) = t.time.duration_guess {
            match t.time.duration {
                Some([lo, hi]) if (lo..=hi).contains(&g) => {}
                Some(d) => {
                    return Err(self.invalid(
                        "time.duration_guess",
                        format!("{g} is not within time.duration {d:?}"),
                    ))
                }
                None => {
                    return Err(self.invalid(
                        "time.duration_guess",
                        "a duration guess needs a variable duration (time.duration)",
                    ))
                }
            }
        }
        if let Some(s) = &t.solver {
            if let Some(tol) = s.tolerance {
                if !(tol > 0.0 && tol.is_finite()) {
                    return Err(self.invalid(
                        "solver.tolerance",
                        format!("{tol} is not a positive finite number"),
                    ));
                }
            }
            if let Some(l) = s.time_limit {
                if !(l > 0.0) {
                    return Err(self.invalid(
                        "solver.time_limit",
                        format!("{l} is not a positive number of seconds"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `[guess.gait]`: names that resolve, finite values, each contact in one foot only.
    fn check_gait(&self) -> Result<(), TaskError> {
        let g = self.task.guess.gait.as_ref().ok_or_else(|| {
            self.invalid("guess.gait", "kind = \"gait\" needs a [guess.gait] table")
        })?;
        for (name, v) in &g.coordinates {
            let key = format!("guess.gait.coordinates.{name}");
            self.coordinate(&key, name)?;
            for x in v {
                self.finite(&key, *x)?;
            }
        }
        for (name, v) in &g.start {
            let key = format!("guess.gait.start.{name}");
            self.coordinate(&key, name)?;
            self.finite(&key, *v)?;
        }
        let mut seen: Vec<&str> = Vec::new();
        for (i, f) in g.feet.iter().enumerate() {
            let key = format!("guess.gait.foot[{i}]");
            if f.contacts.is_empty() {
                return Err(self.invalid(&key, "a foot needs at least one contact"));
            }
            for c in &f.contacts {
                self.contact(&format!("{key}.contacts"), c)?;
                if seen.contains(&c.as_str()) {
                    return Err(self.invalid(&key, format!("contact '{c}' is in two feet")));
                }
                seen.push(c);
            }
            for x in f.x {
                self.finite(&format!("{key}.x"), x)?;
            }
            if !(f.lift >= 0.0 && f.lift.is_finite()) {
                return Err(self.invalid(
                    &format!("{key}.lift"),
                    format!("{} is not a finite non-negative number", f.lift),
                ));
            }
        }
        if g.feet.is_empty() {
            return Err(self.invalid(
                "guess.gait",
                "a gait needs at least one [[guess.gait.foot]]",
            ));
        }
        Ok(())
    }

    fn check(&self) -> Result<(), TaskError> {
        self.check_clutch()?;
        let t = &self.task;
        if t.knots < 3 {
            return Err(self.invalid("knots", format!("{} knots; at least 3 are needed", t.knots)));
        }
        if t.knots > MAX_KNOTS {
            return Err(self.invalid(
                "knots",
                format!("{} knots; at most {MAX_KNOTS} are supported", t.knots),
            ));
        }
        if self.model.dof() == 0 {
            return Err(self.invalid("model", "the model has no coordinates to plan"));
        }
        self.check_numbers()?;
        match (t.time.h, t.time.duration) {
            (Some(h), None) if h > 0.0 && h.is_finite() => {}
            (None, Some([a, b])) if a > 0.0 && b >= a && b.is_finite() => {}
            (Some(h), None) => {
                return Err(self.invalid("time.h", format!("{h} is not a positive step")))
            }
            (None, Some(d)) => {
                return Err(self.invalid(
                    "time.duration",
                    format!("{d:?} is not a range [min, max] with 0 < min <= max"),
                ))
            }
            _ => return Err(self.invalid(
                "time",
                "give exactly one of 'h' (fixed step) and 'duration' ([min, max], variable step)",
            )),
        }
        match t.joint_limits.as_deref() {
            None | Some("complementarity") | Some("bounds") => {}
            Some(o) => {
                return Err(self.invalid(
                    "joint_limits",
                    format!("'{o}' is neither 'complementarity' nor 'bounds'"),
                ))
            }
        }
        self.resolve_state("initial.q", &t.initial.q)?;
        self.resolve_state("initial.v", &t.initial.v)?;
        self.resolve_state("final.q", &t.goal.q)?;
        self.resolve_state("final.v", &t.goal.v)?;
        for (i, w) in t.waypoints.iter().enumerate() {
            if w.knot >= t.knots {
                return Err(self.invalid(
                    &format!("waypoint[{i}].knot"),
                    format!("{} is beyond the last knot {}", w.knot, t.knots - 1),
                ));
            }
            self.resolve_state(&format!("waypoint[{i}].q"), &w.q)?;
            self.resolve_state(&format!("waypoint[{i}].v"), &w.v)?;
        }
        for (i, b) in t.bounds.iter().enumerate() {
            let key = format!("bound[{i}]");
            let q = self.bound_quantity(i)?;
            if let Some(r) = b.knots {
                self.knot_range(&key, r)?;
                if matches!(q, Quantity::Input(_)) && r[0] == 0 {
                    return Err(self.invalid(&key, "inputs exist at knots 1..N-1 only"));
                }
            }
            if let (Some(l), Some(u)) = (b.lower, b.upper) {
                if l > u {
                    return Err(self.invalid(&key, format!("lower {l} > upper {u}")));
                }
            }
        }
        for (i, c) in t.clearances.iter().enumerate() {
            let key = format!("clearance[{i}]");
            self.contact(&key, &c.contact)?;
            self.knot_range(&key, c.knots)?;
        }
        for (i, f) in t.forces.iter().enumerate() {
            let key = format!("force[{i}]");
            self.contact(&key, &f.contact)?;
            self.knot_range(&key, f.knots)?;
            if f.knots[0] == 0 {
                return Err(self.invalid(&key, "contact forces exist at knots 1..N-1 only"));
            }
        }
        for (i, r) in t.regions.iter().enumerate() {
            let key = format!("region[{i}]");
            self.contact(&key, &r.contact)?;
            self.knot_range(&key, r.knots)?;
            if r.x[0] > r.x[1] {
                return Err(self.invalid(&key, format!("x range {:?} is empty", r.x)));
            }
        }
        if let Some(p) = &t.periodic {
            p.symmetry()
                .coordinate_map(&self.model)
                .map_err(|m| self.invalid("periodic", m))?;
            if let Some(s) = &p.stride {
                self.coordinate("periodic.stride", &s.coordinate)?;
            }
        }
        if let Some(tp) = &t.cost.transport {
            if !(tp.distance > 0.0 && tp.weight >= 0.0) {
                return Err(self.invalid("cost.transport", "needs weight >= 0 and distance > 0"));
            }
        }
        if t.time.per_step && t.time.duration.is_none() {
            return Err(self.invalid("time.per_step", "per-step h needs a variable duration"));
        }
        for i in 0..t.cost.track.len() {
            self.track_quantity(i)?;
        }
        if let Some(w) = &t.cost.input_weights {
            if w.len() != self.model.n_inputs() {
                return Err(self.invalid(
                    "cost.input_weights",
                    format!("{} weights for {} inputs", w.len(), self.model.n_inputs()),
                ));
            }
        }
        if !matches!(t.guess.velocities.as_str(), "zero" | "differences") {
            return Err(self.invalid(
                "guess.velocities",
                format!(
                    "'{}' is neither 'zero' nor 'differences'",
                    t.guess.velocities
                ),
            ));
        }
        match t.guess.kind.as_str() {
            "interpolate" if t.guess.file.is_some() => {
                return Err(self.invalid(
                    "guess.file",
                    "a file is given but guess.kind is 'interpolate' (set kind = \"file\")",
                ))
            }
            "interpolate" => {}
            "file" if t.guess.file.is_some() => {}
            "file" => return Err(self.invalid("guess.file", "a file guess needs 'file'")),
            "gait" => self.check_gait()?,
            o => {
                return Err(self.invalid(
                    "guess.kind",
                    format!("'{o}' is none of 'interpolate', 'file' and 'gait'"),
                ))
            }
        }
        if t.guess.gait.is_some() && t.guess.kind != "gait" {
            return Err(self.invalid(
                "guess.gait",
                format!(
                    "a gait is given but guess.kind is '{}' (set kind = \"gait\")",
                    t.guess.kind
                ),
            ));
        }
        if let Some(p) = &t.guess.perturb {
            for (key, x) in [("guess.perturb.q", p.q), ("guess.perturb.v", p.v)] {
                if !(x >= 0.0 && x.is_finite()) {
                    return Err(
                        self.invalid(key, format!("{x} is not a finite non-negative number"))
                    );
                }
            }
        }
        if let Some(s) = &t.solver {
            if let Some(p) = s.penalty {
                if !(p > 0.0 && p.is_finite()) {
                    return Err(
                        self.invalid("solver.penalty", format!("{p} is not a positive number"))
                    );
                }
            }
            if s.nonmonotone == Some(0) {
                return Err(self.invalid("solver.nonmonotone", "must be at least 1"));
            }
            if s.identify_iterations == Some(0) {
                return Err(self.invalid("solver.identify_iterations", "must be at least 1"));
            }
            if let Some(e) = &s.eps_schedule {
                if e.is_empty() || e.iter().any(|x| !(*x >= 0.0 && x.is_finite())) {
                    return Err(self.invalid(
                        "solver.eps_schedule",
                        "must be a non-empty list of non-negative numbers",
                    ));
                }
            }
        }
        Ok(())
    }
}
