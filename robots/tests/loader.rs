//! Model files: every shipped model loads with the paper's counts; bad input gets a typed
//! error naming the file and the element.

use robots::{load_model_from_strings, ModelError};

#[test]
fn every_shipped_model_loads_with_the_papers_counts() {
    let expect = [
        // name, dof, actuators, contacts
        ("brick", 3, 1, 2),
        ("brick_pt", 2, 1, 1),
        ("hopper", 5, 2, 1),
        ("finger", 3, 2, 1),
        ("gripper", 8, 5, 7),
        ("flamingo", 9, 6, 4),
    ];
    for (name, dof, nu, nc) in expect {
        let m = robots::builtin(name).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            (m.dof(), m.n_inputs(), m.n_contacts()),
            (dof, nu, nc),
            "{name}"
        );
    }
    let f = robots::builtin("flamingo").unwrap();
    assert!((f.total_mass() - (12.0 + 2.0 * (0.4598 + 0.306 + 0.3466))).abs() < 1e-12);
    assert_eq!(
        &f.coordinates()[..4],
        &["base_x", "base_z", "base_pitch", "left_hip"]
    );
    // Standing on flat ground at the IHMC standing height, the soles touch the ground.
    let mut q = f.home();
    q[1] = 0.42 + 0.42 + 0.04;
    let mut ws = robots::Workspace::<f64>::new(&f);
    ws.update(&f, &q);
    for c in 0..4 {
        assert!(
            f.contact_frame(&ws, c).phi.abs() < 1e-12,
            "{} not on the ground",
            f.contacts[c].name
        );
    }
}

#[test]
fn the_shipped_files_load_from_disk_too() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    for name in robots::builtin::builtin_names() {
        let m = robots::load_model(&dir.join(name).join(format!("{name}.toml")))
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.name, name);
    }
}

const GOOD_URDF: &str = r#"<robot name="r">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0"/></inertial></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0"/></inertial></link>
</robot>"#;
const GOOD_TOML: &str = "urdf = \"r.urdf\"\nbase = \"planar\"\n[[contact]]\nname = \"tip\"\nlink = \"arm\"\npoint = [0, -1]\nmu = 0.5\nsurface = { type = \"ground\" }\n";

fn load(toml: &str, urdf: &str) -> Result<robots::Model, ModelError> {
    load_model_from_strings(toml, "r.toml", urdf, "r.urdf")
}

fn err(toml: &str, urdf: &str) -> String {
    match load(toml, urdf) {
        Ok(_) => panic!("expected an error for\n{toml}\n{urdf}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_good_model_loads() {
    let m = load(GOOD_TOML, GOOD_URDF).unwrap();
    assert_eq!(m.dof(), 4);
    assert_eq!(m.n_limits(), 2);
}

#[test]
fn malformed_urdf_elements_are_named_in_the_error() {
    let cases: Vec<(String, &str)> = vec![
        (
            GOOD_URDF.replace("</robot>", "<link name=\"arm\"/></robot>"),
            "link 'arm' is defined more than once",
        ),
        (
            GOOD_URDF.replace("<child link=\"arm\"/>", "<child link=\"hand\"/>"),
            "link 'hand', which does not exist",
        ),
        (
            GOOD_URDF.replace("<axis xyz=\"0 -1 0\"/>", "<axis xyz=\"0 0 1\"/>"),
            "joint 'j' is not planar",
        ),
        (
            GOOD_URDF.replace(
                "<origin xyz=\"0 0 0\"/><axis",
                "<origin xyz=\"0 0 0\" rpy=\"0.3 0 0\"/><axis",
            ),
            "joint 'j' is not planar",
        ),
        (
            GOOD_URDF.replace("<mass value=\"1\"/>", "<mass value=\"-1\"/>"),
            "link 'arm': mass -1 is not positive",
        ),
        (
            GOOD_URDF.replace("iyy=\"0.05\"", "iyy=\"-0.05\""),
            "link 'arm': pitch inertia iyy = -0.05 is not positive",
        ),
        (
            GOOD_URDF.replace("<mass value=\"1\"/>", "<mass value=\"NaN\"/>"),
            "link 'arm': mass is not a finite number",
        ),
        // Only iyy enters a planar model, but a NaN or infinite entry anywhere is refused.
        (
            GOOD_URDF.replace(
                "iyy=\"0.05\" iyz=\"0\" izz=\"0\"",
                "iyy=\"0.05\" iyz=\"0\" izz=\"nan\"",
            ),
            "link 'arm': inertia izz is not a finite number (NaN)",
        ),
        (
            GOOD_URDF.replace(
                "<inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0.05\"",
                "<inertia ixx=\"inf\" ixy=\"0\" ixz=\"0\" iyy=\"0.05\"",
            ),
            "link 'arm': inertia ixx is not a finite number (inf)",
        ),
        (
            GOOD_URDF.replace("iyy=\"0.05\"", "iyy=\"NaN\""),
            "link 'arm': inertia iyy is not a finite number (NaN)",
        ),
        (
            GOOD_URDF.replace("<mass value=\"1\"/>", "<mass value=\"0\"/>"),
            "link 'arm': mass 0 is not positive",
        ),
        (
            GOOD_URDF.replace("lower=\"-1\"", "lower=\"2\""),
            "joint 'j': limit lower = 2 exceeds upper = 1",
        ),
        (
            GOOD_URDF.replace("type=\"revolute\"", "type=\"spherical\""),
            "joint 'j' is not planar",
        ),
        (
            "<robot name=\"r\"><link name=\"a\"/>".to_string(),
            "malformed URDF",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/>
            <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
            <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#
                .to_string(),
            "cycle",
        ),
        (
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
            <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
            <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#
                .to_string(),
            "link 'b' is the child of two joints",
        ),
    ];
    for (urdf, want) in cases {
        let e = err(GOOD_TOML, &urdf);
        assert!(e.contains(want), "error '{e}' does not say '{want}'");
        assert!(
            e.starts_with("r.urdf") || e.starts_with("r.toml"),
            "error '{e}' does not name the file"
        );
    }
}

#[test]
fn malformed_companion_files_are_named_in_the_error() {
    let cases: Vec<(String, &str)> = vec![
        (
            GOOD_TOML.replace("link = \"arm\"", "link = \"leg\""),
            "contact 'tip': unknown link 'leg'",
        ),
        (
            GOOD_TOML.replace("mu = 0.5", "mu = -0.5"),
            "contact 'tip': mu = -0.5 is negative",
        ),
        (
            GOOD_TOML.replace("mu = 0.5", "mu = nan"),
            "contact 'tip': mu is not a finite number",
        ),
        (
            GOOD_TOML.replace("mu = 0.5", "mu = 0.5\nfriction = 2"),
            "unknown field `friction`",
        ),
        (
            GOOD_TOML.replace("base = \"planar\"", "base = \"floating\""),
            "base: 'floating' is neither",
        ),
        (
            GOOD_TOML.replace("type = \"ground\"", "type = \"lava\""),
            "surface type 'lava'",
        ),
        (
            format!("{GOOD_TOML}[[actuator]]\nname = \"m\"\njoint = \"elbow\"\n"),
            "actuator 'm': unknown joint 'elbow'",
        ),
        (
            format!("{GOOD_TOML}[[element]]\nname = \"s\"\njoint = \"j\"\ndamping = -1\n"),
            "element 's': damping = -1 is negative",
        ),
        (
            format!("{GOOD_TOML}[terrain]\ntype = \"profile\"\npoints = [[1, 0], [0, 0]]\n"),
            "terrain: points[1] has x = 0",
        ),
        ("urdf = 3".to_string(), "malformed companion file"),
        // toml alone would read the first two values of a longer array and drop the rest.
        (
            GOOD_TOML.replace("point = [0, -1]", "point = [0, -1, 0.5]"),
            "expected an array of 2 values, found 3",
        ),
        (
            format!("{GOOD_TOML}[terrain]\ntype = \"profile\"\npoints = [[0, 0], [1, 0, 2]]\n"),
            "expected an array of 2 values, found 3",
        ),
    ];
    for (toml, want) in cases {
        let e = err(&toml, GOOD_URDF);
        assert!(e.contains(want), "error '{e}' does not say '{want}'");
        assert!(
            e.starts_with("r.toml") || e.starts_with("r.urdf"),
            "error '{e}' does not name the file"
        );
    }
}

#[test]
fn a_joint_that_moves_nothing_is_reported() {
    let urdf = r#"<robot name="r"><link name="world"/>
      <joint name="ghost" type="continuous"><parent link="world"/><child link="a"/><axis xyz="0 -1 0"/></joint><link name="a"/></robot>"#;
    let e = err("urdf = \"r.urdf\"\n", urdf);
    assert!(e.contains("coordinate 'ghost' moves no mass"), "{e}");
}

#[test]
fn missing_files_and_unknown_builtins_are_errors_not_panics() {
    let e = robots::load_model(std::path::Path::new("/nonexistent/model.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("/nonexistent/model.toml: cannot read"), "{e}");
    let e = robots::builtin("atlas").unwrap_err().to_string();
    assert!(e.contains("unknown built-in model 'atlas'"), "{e}");
}

#[test]
fn link_geometry_is_read_into_the_body_frame() {
    use robots::ShapeKind;
    // The brick's box 0.4 x 0.1 x 0.2 (URDF x y z) is a 0.4 x 0.2 rectangle in x-z.
    let b = robots::builtin("brick").unwrap();
    let l = b.link("brick").unwrap();
    assert_eq!(l.shapes.len(), 1);
    assert_eq!(l.shapes[0].kind, ShapeKind::Rect { half: [0.2, 0.1] });
    // The finger's proximal capsule is centred 0.085 m below its joint, on the proximal body.
    let f = robots::builtin("finger").unwrap();
    let p = f.link("proximal").unwrap();
    assert_eq!(
        p.shapes[0].kind,
        ShapeKind::Capsule {
            radius: 0.03,
            length: 0.17
        }
    );
    assert!((p.shapes[0].frame.xz[1] + 0.085).abs() < 1e-15 && p.shapes[0].frame.xz[0] == 0.0);
    // A link without geometry has none; a negative size is an error naming the link.
    assert!(robots::builtin("hopper")
        .unwrap()
        .links
        .iter()
        .all(|l| l.shapes.is_empty()));
    let urdf = r#"<robot name="r"><link name="a"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
        <visual><geometry><sphere radius="-0.1"/></geometry></visual></link></robot>"#;
    let e = err("name = \"r\"\nurdf = \"r.urdf\"\nbase = \"planar\"\n", urdf);
    assert!(
        e.contains("link 'a' visual 0") && e.contains("sphere radius = -0.1 is negative"),
        "{e}"
    );
}
