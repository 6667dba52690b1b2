//! Home poses: every built-in model's rests on its surfaces (checked with the contact code),
//! and a companion file's `home` is checked like every other key.

use robots::{load_model_from_strings, ModelError, PENETRATION_TOLERANCE};

/// The contacts each built-in model stands on at home (|phi| <= 1e-9); all others are clear.
const SUPPORTS: &[(&str, &[&str])] = &[
    ("brick", &["left_corner", "right_corner"]),
    ("brick_pt", &["point"]),
    ("hopper", &["foot"]),
    ("finger", &[]),
    (
        "gripper",
        &[
            "right_mid_ground",
            "right_tip_ground",
            "left_tip_ground",
            "ball_ground",
        ],
    ),
    (
        "flamingo",
        &["left_toe", "left_heel", "right_toe", "right_heel"],
    ),
];

#[test]
fn every_builtin_home_pose_rests_on_its_supporting_contacts() {
    for (name, supports) in SUPPORTS {
        let m = robots::builtin(name).unwrap();
        let q = m.home();
        assert_eq!(q.len(), m.dof(), "{name}");
        assert!(
            m.home_pose.is_some(),
            "{name} has no home in its companion file"
        );
        let mut ws = robots::Workspace::<f64>::new(&m);
        ws.update(&m, &q);
        for (c, ct) in m.contacts.iter().enumerate() {
            let phi = m.contact_frame(&ws, c).phi;
            if supports.contains(&ct.name.as_str()) {
                assert!(phi.abs() <= 1e-9, "{name}: {} phi = {phi:e}", ct.name);
            } else {
                assert!(phi > 1e-3, "{name}: {} phi = {phi:e} is not clear", ct.name);
            }
        }
        assert!(m.penetrations(&q, PENETRATION_TOLERANCE).is_empty());
        let mut lim = vec![0.0; m.n_limits()];
        m.limit_distances(&q, &mut lim);
        assert!(lim.iter().all(|d| *d >= 0.0), "{name}: {lim:?}");
    }
    // Known values: the brick's centre of mass at half its 0.2 m height, the flamingo's hip at
    // thigh + shank + foot = 0.42 + 0.42 + 0.04 m, the hopper on its 0.3 m leg stop.
    let q = |n: &str, c: &str| {
        let m = robots::builtin(n).unwrap();
        m.home()[m.coordinate(c).unwrap()]
    };
    assert_eq!(q("brick", "base_z"), 0.1);
    assert_eq!(q("flamingo", "base_z"), 0.88);
    assert_eq!((q("hopper", "z"), q("hopper", "r")), (0.3, 0.3));
}

#[test]
fn penetrations_name_the_contact_and_depth_deepest_first() {
    let m = robots::builtin("brick").unwrap();
    // Tilted by 0.1 rad about its centre at z = 0.1: corners at z = 0.1 -+ 0.2 sin 0.1 - 0.1 cos 0.1.
    let a = 0.1f64;
    let p = m.penetrations(&[0.0, 0.1, a], PENETRATION_TOLERANCE);
    let left = 0.1 - 0.2 * a.sin() - 0.1 * a.cos();
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].name, "left_corner");
    assert!((p[0].depth + left).abs() < 1e-15, "{p:?} vs {left}");
    let p = m.penetrations(&[0.0, 0.05, 0.0], PENETRATION_TOLERANCE);
    assert_eq!(p.len(), 2);
    assert!(p.iter().all(|x| (x.depth - 0.05).abs() < 1e-15));
}

const URDF: &str = r#"<robot name="r">
  <link name="world"/>
  <joint name="z" type="prismatic"><parent link="world"/><child link="b"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="b"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
</robot>"#;
const TOML: &str = "urdf = \"r.urdf\"\n[[contact]]\nname = \"foot\"\nlink = \"b\"\npoint = [0, -0.25]\nmu = 0.5\nsurface = { type = \"ground\" }\n";

fn load(home: &str) -> Result<robots::Model, ModelError> {
    load_model_from_strings(&format!("{home}\n{TOML}"), "r.toml", URDF, "r.urdf")
}

#[test]
fn a_companion_home_is_used_and_checked() {
    assert_eq!(load("home = [0.25]").unwrap().home(), vec![0.25]);
    assert_eq!(load("home = { z = 0.5 }").unwrap().home(), vec![0.5]);
    // Without a home: zeros clamped into the limits, which here is 0.25 m into the ground.
    let m = load("").unwrap();
    assert_eq!(m.home(), vec![0.0]);
    assert_eq!(
        m.penetrations(&m.home(), PENETRATION_TOLERANCE)[0].depth,
        0.25
    );
    for (home, want) in [
        (
            "home = [0.25, 0.0]",
            "r.toml: home: has 2 values; the model has 1 coordinates (z)",
        ),
        (
            "home = { height = 0.3 }",
            "r.toml: home: unknown coordinate 'height'",
        ),
        (
            "home = [2.0]",
            "r.toml: home.z: 2 is outside the joint's limits [-1, 1]",
        ),
        (
            "home = [nan]",
            "r.toml: home.z: value is not a finite number",
        ),
        (
            "home = [0.2]",
            "r.toml: home: contact 'foot' is 5.000e-2 m inside its surface at the home pose",
        ),
    ] {
        let e = load(home).unwrap_err().to_string();
        assert!(e.contains(want), "{home}: '{e}' does not say '{want}'");
    }
    // Within the tolerance is touching.
    assert!(load("home = [0.2499995]").is_ok());
}
