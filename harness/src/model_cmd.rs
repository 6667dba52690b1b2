//! `ctopt model inspect MODEL`: a JSON summary of a built-in model or a model file.
use serde_json::json;
use std::process::ExitCode;

/// The summary printed by `ctopt model inspect`.
pub fn summary(model: &robots::Model) -> serde_json::Value {
    json!({
        "name": model.name,
        "dof": model.dof(),
        "coordinates": model.coordinates(),
        "actuators": model.actuators.iter().map(|a| {
            let joints: Vec<&str> = a.gains.iter().map(|(j, _)| model.joints[*j].name.as_str()).collect();
            if joints.len() == 1 { json!(joints[0]) } else { json!(joints) }
        }).collect::<Vec<_>>(),
        "actuator_names": model.actuators.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(),
        "contacts": model.n_contacts(),
        "contact_names": model.contacts.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        "joint_limits": model.n_limits(),
        "springs": model.elements.len(),
        "clutches": model.clutches.len(),
        "total_mass": model.total_mass(),
        "gravity": model.gravity,
    })
}

pub fn inspect(model: &str) -> ExitCode {
    match robots::resolve(model) {
        Ok(m) => {
            println!(
                "{}",
                serde_json::to_string_pretty(&summary(&m)).expect("JSON of plain values")
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("ctopt model inspect: {e}");
            ExitCode::from(2)
        }
    }
}
