//! Planar multibody dynamics and the robot models of ctopt.
//!
//! * [`Model`]: a planar kinematic tree with actuators, contacts, joint limits and massless
//!   force elements, loaded from URDF plus a TOML companion file ([`load_model`],
//!   [`builtin`]).
//! * [`Workspace`] and [`dynamics`]: the mass matrix by the composite rigid body algorithm,
//!   the bias `C + G` by recursive Newton-Euler, point Jacobians, all generic over
//!   [`Scalar`] (f64 for values, `num-dual` dual numbers for exact derivatives).
//! * [`Model::contact_jacobians`]: signed distance phi(q), J = dphi/dq and the tangent
//!   Jacobian for every contact (paper eqs. 8-16); joint limits (eqs. 17-19).

pub mod builtin;
pub mod contact;
pub mod dynamics;
pub mod elements;
pub mod error;
pub mod geometry;
pub mod kinematics;
pub mod loader;
pub mod model;
pub mod modes;
pub mod residual;
pub mod scalar;
pub mod spatial;

pub use builtin::builtin;
pub use contact::ContactFrame;
pub use error::ModelError;
pub use kinematics::Workspace;
pub use loader::{load_model, load_model_from_strings};
pub use model::*;
pub use modes::{ContactMode, LimitMode, ModeTolerances};
pub use scalar::Scalar;
pub use spatial::{Force, Inertia, Motion, Pose, Vec2};

/// Load a built-in model by name, or a model from a companion-file path.
pub fn resolve(name_or_path: &str) -> Result<Model, ModelError> {
    match builtin(name_or_path) {
        Ok(m) => Ok(m),
        Err(ModelError::UnknownBuiltin(_))
            if std::path::Path::new(name_or_path).exists() || name_or_path.ends_with(".toml") =>
        {
            load_model(std::path::Path::new(name_or_path))
        }
        Err(e) => Err(e),
    }
}
