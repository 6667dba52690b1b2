//! `ctopt plan robots/tasks/gripper_lift_warm.toml` (paper section 4.2): the gripper grasps the ball
//! resting on the ground and lifts it from z = 0.1 to 0.6. The task starts from a plan file
//! (IPOPT's solution of gripper_lift.toml, a pair's smaller side at 2.2e-3: not strictly
//! feasible); ctopt must end optimal at eps = 0 with residuals below 1e-6, and the plan must
//! show the physics: the ball rests until the grasp, is carried by the fingers (never by the
//! ground once it is off it), and is held at the goal. About 65 s in release mode.

use e2e::{plan_ok, temp_dir};
use serde_json::Value;
use std::path::Path;

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

/// Entry `i` of every row of a per-knot table.
fn column(rows: &Value, i: usize) -> Vec<f64> {
    rows.as_array().unwrap().iter().map(|r| f(&r[i])).collect()
}

fn index(list: &Value, name: &str) -> usize {
    list.as_array()
        .unwrap()
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("{name} not in {list}"))
}

#[test]
fn the_gripper_lifts_the_ball_and_holds_it() {
    let dir = temp_dir("gripper-lift");
    let task = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/tasks/gripper_lift_warm.toml"
    );
    let p = plan_ok(Path::new(task), &dir, &[]);
    assert_eq!(p["status"], "optimal");
    for r in p["residuals"].as_object().unwrap().values() {
        assert!(f(r) < 1e-6, "residuals {}", p["residuals"]);
    }
    assert!(
        f(&p["stationarity"]["strong"]) < 1e-5,
        "{}",
        p["stationarity"]
    );

    let iz = index(&p["coordinates"], "ball_z");
    let (z, vz) = (column(&p["q"], iz), column(&p["v"], iz));
    let h = f(&p["h"]);
    let n = z.len();
    assert_eq!(n, 30);
    let duration = h * (n - 1) as f64;
    assert!((0.1..=6.0).contains(&duration), "duration {duration}");
    // Backward Euler on the ball's height, recomputed: z_k+1 = z_k + h vz_k+1.
    for k in 0..n - 1 {
        assert!(
            (z[k + 1] - z[k] - h * vz[k + 1]).abs() < 1e-6,
            "kinematics at {k}"
        );
    }
    // Resting on the ground until the grasp (knot 14), at the goal and at rest at the end.
    assert!(
        z[..=14].iter().all(|x| (x - 0.1).abs() < 1e-6),
        "ball before the grasp {z:?}"
    );
    assert!((z[n - 1] - 0.6).abs() < 1e-6 && vz[n - 1].abs() < 1e-6);

    let contacts = &p["contacts"];
    let ground = index(contacts, "ball_ground");
    let fingers = ["right_mid_ball", "right_tip_ball", "left_tip_ball"].map(|c| index(contacts, c));
    // lambda[k] is the force (N) of the interval ending at knot k + 1.
    let lam = |k: usize, c: usize| f(&p["lambda"][k][c][0]);
    for k in 0..n - 1 {
        let lifted = z[k + 1] > 0.1 + 1e-6;
        if lifted {
            assert!(
                lam(k, ground).abs() < 1e-6,
                "ground force on a lifted ball at {k}"
            );
            assert!(
                fingers.iter().any(|&c| lam(k, c) > 1e-3),
                "the ball is off the ground with no finger on it at {k}"
            );
        }
        for c in 0..contacts.as_array().unwrap().len() {
            assert!(lam(k, c) >= -1e-9, "pulling contact {c} at {k}");
        }
    }
    // Force closure before lifting (the task's [[force]] bounds, read back from the plan):
    // the three finger points press at knots 14..16.
    for k in 13..=15 {
        for &c in &fingers {
            assert!(
                lam(k, c) >= 0.5 - 1e-6,
                "grasp force {c} at {k}: {}",
                lam(k, c)
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
