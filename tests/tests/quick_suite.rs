//! The CI feasibility check: `ctopt regress` on the quick suite (robots/tasks/suites/quick.toml)
//! plans brick_pt, brick_blk, hopper and finger_nogravity, replays them, and compares with the committed
//! baselines (robots/tasks/baselines). Then the physical outcome of each plan, read from its
//! plan.json: the bricks end at the goal at rest with the friction a sliding brick needs,
//! the hopper leaves the ground where the task asks for flight, and the finger spins the
//! ellipse up to the target by contact alone.

use serde_json::Value;
use std::path::Path;

fn plan(dir: &Path, task: &str) -> Value {
    let p = dir.join(task).join("plan.json");
    serde_json::from_str(&std::fs::read_to_string(&p).expect("plan.json")).expect("JSON")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn row(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}

#[test]
fn quick_suite_matches_baselines_and_physics() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = e2e::temp_dir("quick-suite");
    let o = e2e::ctopt()
        .args(["regress", "robots/tasks/suites/quick.toml", "--out"])
        .arg(&dir)
        .current_dir(&root)
        .output()
        .expect("run ctopt");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap_or_default();
    assert_eq!(
        o.status.code(),
        Some(0),
        "stderr:\n{}\nreport:\n{md}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(md.contains("6 of 6 tasks passed"), "{md}");
    // Every task was compared with a committed baseline (none missing).
    assert!(!md.contains("| baseline | **FAIL** |"), "{md}");
    // Each task's folder has its plan's and its replays' pictures.
    for task in ["brick_pt", "hopper", "clutch_bounce"] {
        for f in ["filmstrip.svg", "animation.svg", "validation_filmstrip.svg"] {
            assert!(dir.join(task).join(f).is_file(), "{task}/{f} missing");
        }
    }

    for (task, goal) in [
        ("brick_pt", vec![1.0, 0.0]),
        ("brick_blk", vec![1.0, 0.1, 0.0]),
    ] {
        let p = plan(&dir, task);
        assert_eq!(p["status"], "optimal", "{task}");
        let q = p["q"].as_array().unwrap();
        let v = p["v"].as_array().unwrap();
        for (a, b) in row(q.last().unwrap()).iter().zip(&goal) {
            assert!((a - b).abs() < 1e-6, "{task}: final q {a} vs goal {b}");
        }
        assert!(
            row(v.last().unwrap()).iter().all(|x| x.abs() < 1e-6),
            "{task}: at rest"
        );
        // Friction work: moving 1 m against mu m g needs at least mu m g * 1 m of push work,
        // sum_k u_k h v_k (the input is a horizontal force on x).
        let h = f(&p["h"]);
        let u = p["u"].as_array().unwrap();
        let work: f64 = (0..u.len())
            .map(|k| row(&u[k])[0] * h * row(&v[k + 1])[0])
            .sum();
        assert!(work >= 0.5 * 9.81 - 1e-6, "{task}: push work {work}");
        for r in p["residuals"].as_object().unwrap().values() {
            assert!(f(r) < 1e-6, "{task}: residuals {}", p["residuals"]);
        }
    }

    // hopper: q = (x, z, beta, theta, r), foot height z - r cos(theta).
    let p = plan(&dir, "hopper");
    assert_eq!(p["status"], "optimal");
    let q: Vec<Vec<f64>> = p["q"].as_array().unwrap().iter().map(row).collect();
    let goal = [0.5, 0.5, 0.0, 0.0, 0.5];
    for (a, b) in q.last().unwrap().iter().zip(goal) {
        assert!((a - b).abs() < 1e-6, "hopper: final q {a} vs goal {b}");
    }
    for (k, qk) in q.iter().enumerate().take(23).skip(18) {
        let foot = qk[1] - qk[4] * qk[3].cos();
        assert!(
            foot >= 0.05 - 1e-6,
            "hopper: foot height {foot} at knot {k}"
        );
        // Interval k (index k-1) ends at knot k: no normal force in flight, mode separated.
        let lam = &p["lambda"][k - 1][0];
        assert!(
            f(&lam[0]).abs() < 1e-6,
            "hopper: normal force {lam} in flight"
        );
        assert_eq!(p["modes"][k - 1]["contacts"][0], "separated");
    }
    // And it pushes off and lands: the foot carries weight somewhere before and after.
    let lam_n: Vec<f64> = (0..q.len() - 1).map(|i| f(&p["lambda"][i][0][0])).collect();
    assert!(lam_n[..17].iter().any(|&l| l > 1.0) && lam_n[22..].iter().any(|&l| l > 1.0));

    // finger_nogravity: q = (proximal, distal, spinner). The guess had no contact force; the
    // plan must push the spinner (undamped, pinned at its centre, no gravity) to 6 rad/s, and
    // its angular velocity may change only over intervals with a contact impulse.
    let p = plan(&dir, "finger_nogravity");
    assert_eq!(p["status"], "optimal", "{}", p["message"]);
    for r in p["residuals"].as_object().unwrap().values() {
        assert!(f(r) < 1e-6, "finger: residuals {}", p["residuals"]);
    }
    let w: Vec<f64> = p["v"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| row(v)[2])
        .collect();
    assert!(
        w[3..].iter().all(|x| (x - 6.0).abs() < 1e-2),
        "finger: spinner {w:?}"
    );
    let mut pushed = 0;
    for k in 0..w.len() - 1 {
        let lam = row(&p["lambda"][k][0]);
        if lam.iter().all(|l| l.abs() < 1e-9) {
            assert!(
                (w[k + 1] - w[k]).abs() < 1e-6,
                "finger: spin-up without contact at {k}"
            );
        } else {
            pushed += 1;
            assert!(p["modes"][k]["contacts"][0] != "separated", "interval {k}");
        }
    }
    assert!(pushed >= 1, "finger: no contact impulse");
    let _ = std::fs::remove_dir_all(&dir);
}
