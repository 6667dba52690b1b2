//! `ctopt plan robots/tasks/finger_spin.toml` (paper section 4.1 with gravity): status optimal at
//! eps = 0, residuals below 1e-6, and the physical outcome. The spinner is pinned at its
//! centre of mass and undamped, so gravity exerts no torque on it: its angular velocity may
//! change only over intervals with a contact impulse, and once the finger lets go it keeps
//! the speed it was given, which must be the target (6 rad/s).

use e2e::{plan_ok, temp_dir};
use serde_json::Value;
use std::path::Path;

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

#[test]
fn the_finger_spins_the_ellipse_up_to_the_target_by_contact() {
    let dir = temp_dir("finger-spin");
    let task = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/tasks/finger_spin.toml"
    );
    let p = plan_ok(Path::new(task), &dir, &[]);
    assert_eq!(p["status"], "optimal");
    for r in p["residuals"].as_object().unwrap().values() {
        assert!(f(r) < 1e-6, "residuals {}", p["residuals"]);
    }
    let w: Vec<f64> = p["v"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| f(&v[2]))
        .collect();
    assert_eq!(w[0], 0.0, "from rest");
    assert!(
        w[3..].iter().all(|x| (x - 6.0).abs() < 1e-2),
        "spinner {w:?}"
    );
    let mut pushed = 0;
    for k in 0..w.len() - 1 {
        let lam = &p["lambda"][k][0];
        let (ln, lt) = (f(&lam[0]), f(&lam[1]));
        if ln.abs() < 1e-9 && lt.abs() < 1e-9 {
            assert!(
                (w[k + 1] - w[k]).abs() < 1e-6,
                "spin-up without contact at {k}"
            );
            assert_eq!(p["modes"][k]["contacts"][0], "separated", "interval {k}");
        } else {
            pushed += 1;
            assert!(
                ln > 0.0 && lt.abs() <= 1.0 * ln + 1e-9,
                "cone (mu = 1): {lam}"
            );
        }
    }
    assert!(pushed >= 1, "no contact impulse");
    let _ = std::fs::remove_dir_all(&dir);
}
