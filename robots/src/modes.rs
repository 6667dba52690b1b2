//! Contact and joint-limit modes (the discrete states of paper Figs. 6 and 8), classified the
//! same way for plans and for every simulator's replay.

use serde::{Deserialize, Serialize};

/// The mode of one contact over one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactMode {
    /// No normal force.
    Separated,
    /// In contact with (numerically) zero tangential velocity.
    Sticking,
    /// In contact, sliding along +tangent.
    #[serde(rename = "sliding+")]
    SlidingPositive,
    /// In contact, sliding along -tangent.
    #[serde(rename = "sliding-")]
    SlidingNegative,
}

/// The mode of one joint limit over one step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitMode {
    Free,
    AtLimit,
}

/// Tolerances for classifying modes from forces and velocities.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct ModeTolerances {
    /// Normal force (N) above which a contact counts as active. Default 1e-6.
    pub force: f64,
    /// Tangential speed (m/s) below which an active contact sticks. Default 1e-4.
    pub slip: f64,
}

impl Default for ModeTolerances {
    fn default() -> Self {
        Self {
            force: 1e-6,
            slip: 1e-4,
        }
    }
}

impl ContactMode {
    /// From the normal force (or impulse per unit time) and the tangential velocity psi.
    pub fn classify(lambda_n: f64, psi: f64, tol: &ModeTolerances) -> ContactMode {
        if lambda_n <= tol.force {
            ContactMode::Separated
        } else if psi > tol.slip {
            ContactMode::SlidingPositive
        } else if psi < -tol.slip {
            ContactMode::SlidingNegative
        } else {
            ContactMode::Sticking
        }
    }
    /// One-character symbol for compact mode strings: `.` separated, `s` stick, `+`, `-`.
    pub fn symbol(self) -> char {
        match self {
            ContactMode::Separated => '.',
            ContactMode::Sticking => 's',
            ContactMode::SlidingPositive => '+',
            ContactMode::SlidingNegative => '-',
        }
    }
}

impl LimitMode {
    pub fn classify(lambda: f64, tol: &ModeTolerances) -> LimitMode {
        if lambda > tol.force {
            LimitMode::AtLimit
        } else {
            LimitMode::Free
        }
    }
    pub fn symbol(self) -> char {
        match self {
            LimitMode::Free => '.',
            LimitMode::AtLimit => 'L',
        }
    }
}
