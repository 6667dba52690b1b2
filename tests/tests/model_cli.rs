//! `ctopt model inspect` end to end.

use e2e::{ctopt, robots_file, temp_dir};

fn inspect(model: &str) -> (i32, serde_json::Value, String) {
    let out = ctopt()
        .args(["model", "inspect", model])
        .output()
        .expect("run ctopt");
    let json = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn flamingo_has_9_dof_6_actuators_4_contacts() {
    let (code, j, err) = inspect("flamingo");
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["name"], "flamingo");
    assert_eq!(j["dof"], 9);
    assert_eq!(j["actuators"].as_array().unwrap().len(), 6);
    assert_eq!(j["contacts"], 4);
    assert_eq!(j["joint_limits"], 12);
    assert_eq!(j["coordinates"].as_array().unwrap().len(), 9);
    let mass = j["total_mass"].as_f64().unwrap();
    assert!((mass - 14.2248).abs() < 1e-9, "{mass}");
}

#[test]
fn every_builtin_is_inspectable_and_the_gripper_has_seven_contacts() {
    for m in [
        "brick", "brick_pt", "hopper", "finger", "gripper", "flamingo",
    ] {
        let (code, j, err) = inspect(m);
        assert_eq!(code, 0, "{m}: {err}");
        for key in [
            "name",
            "dof",
            "coordinates",
            "actuators",
            "contacts",
            "joint_limits",
            "springs",
            "total_mass",
        ] {
            assert!(!j[key].is_null(), "{m}: missing {key}");
        }
    }
    let (_, g, _) = inspect("gripper");
    assert_eq!(
        (
            g["dof"].as_u64(),
            g["contacts"].as_u64(),
            g["actuators"].as_array().map(|a| a.len())
        ),
        (Some(8), Some(7), Some(5))
    );
}

#[test]
fn a_model_file_path_works_and_a_broken_one_is_a_clear_error() {
    let dir = temp_dir("model-inspect");
    let urdf = robots_file("models/brick/brick.urdf");
    std::fs::write(dir.join("brick.urdf"), &urdf).unwrap();
    let toml = robots_file("models/brick/brick.toml");
    std::fs::write(
        dir.join("mine.toml"),
        toml.replace("name = \"brick\"", "name = \"mine\""),
    )
    .unwrap();
    let (code, j, err) = inspect(dir.join("mine.toml").to_str().unwrap());
    assert_eq!(code, 0, "{err}");
    assert_eq!(j["name"], "mine");
    std::fs::write(
        dir.join("bad.toml"),
        toml.replace("link = \"brick\"", "link = \"nowhere\""),
    )
    .unwrap();
    let (code, _, err) = inspect(dir.join("bad.toml").to_str().unwrap());
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.toml") && err.contains("unknown link 'nowhere'"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // Two actuators of one name: a task's `input = "push"` could not tell them apart.
    let first = toml
        .find("[[actuator]]")
        .expect("the brick has an actuator");
    let end = toml[first + 1..]
        .find("\n[")
        .map(|i| first + 1 + i)
        .unwrap_or(toml.len());
    let twice = format!("{toml}\n{}\n", &toml[first..end]);
    std::fs::write(dir.join("twice.toml"), twice).unwrap();
    let (code, _, err) = inspect(dir.join("twice.toml").to_str().unwrap());
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("twice.toml") && err.contains("is given to two actuators"),
        "{err}"
    );
    let (code, _, err) = inspect("no_such_model");
    assert_eq!(code, 2);
    assert!(
        err.contains("unknown built-in model 'no_such_model'"),
        "{err}"
    );
}
