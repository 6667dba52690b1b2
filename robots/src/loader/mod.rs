//! Model files: a URDF for links, inertias, joints and limits, and a TOML companion file
//! for what URDF cannot say (contacts, friction, actuators, springs, tendons, clutches,
//! the planar base, the terrain). The format is documented in `docs/models.md`.

mod companion;
pub mod exact;
mod tree;

pub use companion::Companion;

use crate::error::ModelError;
use crate::model::Model;
use std::path::Path;

/// Load a model from its companion TOML file; the URDF path inside it is relative to it.
pub fn load_model(companion_path: &Path) -> Result<Model, ModelError> {
    let file = companion_path.display().to_string();
    let text = std::fs::read_to_string(companion_path).map_err(|source| ModelError::Io {
        file: file.clone(),
        source,
    })?;
    let comp = Companion::parse(&text, &file)?;
    let urdf_path = companion_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&comp.urdf);
    let urdf_file = urdf_path.display().to_string();
    let urdf_text = std::fs::read_to_string(&urdf_path).map_err(|source| ModelError::Io {
        file: urdf_file.clone(),
        source,
    })?;
    build_model(&comp, &file, &urdf_text, &urdf_file)
}

/// Build a model from the texts of a companion file and its URDF (names used in errors).
pub fn load_model_from_strings(
    companion: &str,
    companion_file: &str,
    urdf: &str,
    urdf_file: &str,
) -> Result<Model, ModelError> {
    let comp = Companion::parse(companion, companion_file)?;
    build_model(&comp, companion_file, urdf, urdf_file)
}

/// The file being checked, for error messages.
pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn invalid(&self, element: &str, message: impl Into<String>) -> ModelError {
        ModelError::Invalid {
            file: self.file.into(),
            element: element.into(),
            message: message.into(),
        }
    }
    pub(crate) fn finite(&self, element: &str, what: &str, v: f64) -> Result<f64, ModelError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(ModelError::NotFinite {
                file: self.file.into(),
                element: element.into(),
                what: what.into(),
                value: v,
            })
        }
    }
    /// `v`, finite and at least zero, or the error naming `element` and `what`.
    pub(crate) fn non_negative(
        &self,
        element: &str,
        what: &str,
        v: f64,
    ) -> Result<f64, ModelError> {
        if self.finite(element, what, v)? < 0.0 {
            return Err(self.invalid(element, format!("{what} = {v} is negative")));
        }
        Ok(v)
    }
    pub(crate) fn unknown(&self, element: &str, kind: &'static str, name: &str) -> ModelError {
        ModelError::Unknown {
            file: self.file.into(),
            element: element.into(),
            kind,
            name: name.into(),
        }
    }
    pub(crate) fn non_planar(&self, element: &str, why: String) -> ModelError {
        ModelError::NonPlanar {
            file: self.file.into(),
            element: element.into(),
            why,
        }
    }
}

fn build_model(
    comp: &Companion,
    comp_file: &str,
    urdf: &str,
    urdf_file: &str,
) -> Result<Model, ModelError> {
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| ModelError::Urdf {
        file: urdf_file.to_string(),
        message: e.to_string(),
    })?;
    let mut model = tree::build_tree(&robot, comp.base_is_planar(comp_file)?, urdf_file)?;
    model.name = comp.name.clone().unwrap_or_else(|| robot.name.clone());
    comp.apply(&mut model, comp_file)?;
    tree::check_mass_matrix(&model, urdf_file)?;
    Ok(model)
}
