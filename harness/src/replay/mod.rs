//! Open-loop replay of planned inputs in independent simulators.
//!
//! Every engine takes the same robot model, initial state and zero-order-hold inputs and
//! returns the engine-independent [`Trajectory`] below, so plans can be compared with what
//! each simulator makes of them.

use robots::{ContactMode, LimitMode};
use serde::{Deserialize, Serialize};

pub mod rapier;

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
