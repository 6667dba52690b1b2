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
        (vec!["simulate", "brick", "--dt=-1"], "must be positive"),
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

/// A start inside the ground is simulated but named: the hopper's foot at z = 0, r = 0.3,
/// theta = 0.3 is r cos(theta) = 0.2866 m deep; standing on the ground is not a warning.
#[test]
fn a_penetrating_start_is_warned_about() {
    let dir = temp_dir("simulate-penetrating");
    let run = |sets: &[&str]| {
        let mut c = ctopt();
        c.args(["simulate", "hopper", "--duration", "0.05"]);
        for s in sets {
            c.args(["--set", s]);
        }
        let out = c.arg("--out").arg(dir.join("x.json")).output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let err = run(&["theta=0.3"]);
    let depth = 0.3 * 0.3f64.cos();
    assert!(
        err.contains(&format!("contact 'foot' starts {depth:.3e} m inside")),
        "{err}"
    );
    let err = run(&["z=0.5", "r=0.5"]);
    assert!(!err.contains("warning"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
