//! `ctopt simulate` end to end: the trajectory file, the LCP dumps, and bad input.

use e2e::{ctopt, temp_dir};

#[test]
fn a_resting_brick_writes_its_trajectory_and_a_reproducible_lcp() {
    let dir = temp_dir("simulate");
    let out = dir.join("brick.json");
    let run = ctopt()
        .args([
            "simulate",
            "brick",
            "--set",
            "base_z=0.1",
            "--dt",
            "0.01",
            "--duration",
            "0.1",
            "--dump-lcp",
            "3",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(j["t"].as_array().unwrap().len(), 11);
    for key in ["q", "v", "u", "modes", "lambda_n", "energy"] {
        assert!(j[key].is_array(), "missing {key}");
    }
    assert_eq!(
        j["modes"][5]["contacts"],
        serde_json::json!(["sticking", "sticking"])
    );
    // The dumped LCP of step 3 gives the same impulses as the rollout's forces times h.
    let dump = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("ctopt-lcp-step3-"))
        .expect("LCP dump written");
    let solve = ctopt().args(["lcp", "solve"]).arg(&dump).output().unwrap();
    assert!(solve.status.success());
    let s: serde_json::Value = serde_json::from_slice(&solve.stdout).unwrap();
    let z0 = s["z"][0].as_f64().unwrap();
    let ln = j["lambda_n"][3][0].as_f64().unwrap();
    assert!(
        (z0 - ln * 0.01).abs() < 1e-12,
        "dumped impulse {z0} vs rollout {ln} * h"
    );
    assert!(
        (ln - 9.81 / 2.0).abs() < 1e-9,
        "each corner carries half the weight: {ln}"
    );
}

#[test]
fn bad_simulate_arguments_are_clear_errors() {
    let dir = temp_dir("simulate-bad");
    for (args, want) in [
        (
            vec!["simulate", "brick", "--set", "height=1"],
            "no coordinate 'height'",
        ),
        (
            vec!["simulate", "brick", "--q0", "1,2"],
            "--q0 has 2 values; the model needs 3",
        ),
        (
            vec!["simulate", "brick", "--input", "constant:1,2"],
            "has 2 values; the model needs 1",
        ),
        (
            vec!["simulate", "brick", "--dt=-1"],
            "--dt: -1 is not a positive step",
        ),
        (vec!["simulate", "nosuchmodel"], "unknown built-in model"),
        (
            vec!["simulate", "brick", "--evaluation", "middle"],
            "--evaluation: 'middle' is neither 'start' nor 'end'",
        ),
        // A rollout is kept in memory: a duration of 1e300 s is refused, not attempted.
        (
            vec!["simulate", "brick", "--duration", "1e300"],
            "steps; at most 10000000 are supported",
        ),
        (
            vec!["simulate", "brick", "--q0", "0,nan,0"],
            "--q0: the value at position 1 (NaN) is not finite",
        ),
    ] {
        let out = ctopt()
            .args(&args)
            .arg("--out")
            .arg(dir.join("x.json"))
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}

/// A start inside the ground is refused (exit 2) with the contact and its depth: the hopper's
/// foot at z = 0, r = 0.3, theta = 0.3 is r cos(theta) = 0.2866 m deep. `--allow-penetration`
/// simulates it and names it in a warning; standing on the ground is neither.
#[test]
fn a_penetrating_start_is_refused_unless_allowed() {
    let dir = temp_dir("simulate-penetrating");
    let run = |sets: &[&str], allow: bool| {
        let mut c = ctopt();
        c.args(["simulate", "hopper", "--duration", "0.05"]);
        for s in sets {
            c.args(["--set", s]);
        }
        if allow {
            c.arg("--allow-penetration");
        }
        let out = c.arg("--out").arg(dir.join("x.json")).output().unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).to_string(),
        )
    };
    let depth = 0.3 * 0.3f64.cos();
    let (code, err) = run(&["z=0", "theta=0.3"], false);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "puts contact 'foot' {depth:.3e} m inside its surface"
        )) && err.contains("--allow-penetration")
            && !err.contains("panicked"),
        "{err}"
    );
    assert!(
        !dir.join("x.json").exists(),
        "a refused start wrote a trajectory"
    );
    let (code, err) = run(&["z=0", "theta=0.3"], true);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains(&format!("contact 'foot' starts {depth:.3e} m inside")),
        "{err}"
    );
    // Within the tolerance of 1e-6 m is a touch, not a penetration.
    let (code, err) = run(&["z=0.4999995", "r=0.5"], false);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("warning"), "{err}");
    let (code, err) = run(&["z=0.499998", "r=0.5"], false);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("contact 'foot' 2.000e-6 m inside"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Negative numbers reach the validation (not clap's "unexpected argument '-0'"), and a
/// misspelt input kind is named as such, not as a missing file.
#[test]
fn negative_steps_and_unknown_input_kinds_are_named() {
    let dir = temp_dir("simulate-flags");
    for (args, want) in [
        (vec!["--dt", "-0.01"], "--dt: -0.01 is not a positive step"),
        (vec!["--dt", "0"], "--dt: 0 is not a positive step"),
        (
            vec!["--duration", "-2"],
            "--duration: -2 is not a positive duration",
        ),
        (
            vec!["--input", "constnt:1"],
            "unknown input kind 'constnt' (known: zero, constant:U,..., FILE.json)",
        ),
        (
            vec!["--input", "zeros"],
            "--input zeros: no such file, and not an input kind (known: zero",
        ),
    ] {
        let out = ctopt()
            .args(["simulate", "brick"])
            .args(&args)
            .arg("--out")
            .arg(dir.join("x.json"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(want) && !err.contains("unexpected argument"),
            "{args:?}: {err}"
        );
    }
    // A file whose name has a colon is still a file when it exists.
    let f = dir.join("u:1.json");
    std::fs::write(&f, r#"{"u": [[2.0]]}"#).unwrap();
    let out = ctopt()
        .args(["simulate", "brick", "--duration", "0.02", "--input"])
        .arg(&f)
        .arg("--out")
        .arg(dir.join("x.json"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("x.json")).unwrap()).unwrap();
    assert_eq!(j["u"][1], serde_json::json!([2.0]));
    let _ = std::fs::remove_dir_all(&dir);
}

fn rollout(model: &str, dir: &std::path::Path) -> serde_json::Value {
    let out = dir.join(format!("{model}.json"));
    let run = ctopt()
        .args([
            "simulate",
            model,
            "--dt",
            "0.01",
            "--duration",
            "1",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{model}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

fn rows(j: &serde_json::Value, key: &str) -> Vec<Vec<f64>> {
    j[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

/// From its home pose (the default start) with zero input, no built-in model gains energy
/// over 1 s (allowed: 1e-6 J of rounding over the 100 steps; measured at most 3.1e-8 J, the
/// flamingo's). Every home pose but the flamingo's stays put to 1e-9 (the gripper hangs on its
/// fingertips, the hopper stands on its leg stop), and the bricks stay at rest to 1e-9.
#[test]
fn no_builtin_model_gains_energy_from_its_home_pose() {
    let dir = temp_dir("simulate-home");
    for model in [
        "brick", "brick_pt", "hopper", "finger", "gripper", "flamingo",
    ] {
        let j = rollout(model, &dir);
        let e: Vec<f64> = j["energy"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(e.len(), 101, "{model}");
        let gain = e.iter().map(|x| x - e[0]).fold(f64::MIN, f64::max);
        assert!(
            gain <= 1e-6,
            "{model}: energy rose by {gain:e} J from {}",
            e[0]
        );
        let q = rows(&j, "q");
        let v = rows(&j, "v");
        assert!(q.iter().flatten().all(|x| x.is_finite()), "{model}");
        // The flamingo stands in an unstable upright equilibrium: rounding grows to mm in 1 s.
        if model != "flamingo" {
            let moved = q
                .iter()
                .flat_map(|qk| qk.iter().zip(&q[0]).map(|(a, b)| (a - b).abs()))
                .fold(0.0, f64::max);
            let speed = v.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
            assert!(
                moved <= 1e-9 && speed <= 1e-7,
                "{model}: moved {moved:e}, speed {speed:e}"
            );
        }
        if model.starts_with("brick") {
            // At rest on the ground: potential energy m g z of the centre of mass only.
            let z = q[0][1];
            assert!(
                (e[0] - 9.81 * z).abs() < 1e-12,
                "{model}: E0 {} vs m g z",
                e[0]
            );
            let speed = v.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
            assert!(speed <= 1e-9, "{model}: speed {speed:e}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
