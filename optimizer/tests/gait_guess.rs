//! `[guess] kind = "gait"`: the sketch's knots put every foot contact where the sketch says
//! (stance feet planted, swing feet on their arc), move the named coordinates linearly, keep
//! the joints within their limits; a sketch out of the legs' reach, or with a bad name, is an
//! error naming the key.

use optimizer::transcription::{Task, Transcription};
use robots::Workspace;
use std::path::Path;

/// A Spring Flamingo half step: base 0.80 m high moving 0.57 m, the left foot planted with
/// its ankle 0.285 m ahead of the hip at the start, the right foot swung from 0.285 m behind
/// to 0.285 m ahead of the hip's final position, lifted 3 cm mid-swing.
const SKETCH: &str = r#"
model = "flamingo"
knots = 11
[time]
h = 0.1
[guess]
kind = "gait"
[guess.gait]
coordinates = { base_x = [0.0, 0.57], base_z = [Z, Z], base_pitch = [0.0, 0.0] }
start = { left_knee = -0.5, right_knee = -0.5 }
[[guess.gait.foot]]
contacts = ["left_toe", "left_heel"]
x = [0.4575, 0.4575]
[[guess.gait.foot]]
contacts = ["right_toe", "right_heel"]
x = [-0.1125, 1.0275]
lift = 0.03
"#;

fn load(text: &str) -> Result<Transcription, String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
    let lt = Task::parse(text, "sketch.toml", &dir).map_err(|e| e.to_string())?;
    Transcription::with_guess(&lt).map_err(|e| e.to_string())
}

#[test]
fn the_sketched_feet_are_where_the_sketch_puts_them() {
    let tr = load(&SKETCH.replace('Z', "0.80")).unwrap();
    let m = &tr.model;
    let x = tr.builder.initial_guess();
    let mut ws = Workspace::<f64>::new(m);
    let c = |name: &str| m.contacts.iter().position(|c| c.name == name).unwrap();
    let n = tr.knots.len();
    for (k, kv) in tr.knots.iter().enumerate() {
        let q = &x[kv.q.range()];
        let s = k as f64 / (n - 1) as f64;
        assert!((q[m.coordinate("base_x").unwrap()] - 0.57 * s).abs() < 1e-12);
        assert!((q[m.coordinate("base_z").unwrap()] - 0.80).abs() < 1e-12);
        for (j, jt) in m.joints.iter().enumerate() {
            assert!(
                jt.lower.is_none_or(|lo| q[j] >= lo - 1e-12),
                "knot {k}: joint {j}"
            );
            assert!(
                jt.upper.is_none_or(|hi| q[j] <= hi + 1e-12),
                "knot {k}: joint {j}"
            );
        }
        ws.update(m, q);
        let at = |name: &str| {
            let ct = &m.contacts[c(name)];
            ws.point(Some(ct.body), ct.point)
        };
        // The stance foot stays planted and flat.
        let (lt, lh) = (at("left_toe"), at("left_heel"));
        assert!(
            (lt.x - 0.4575).abs() < 1e-4 && lt.z.abs() < 1e-4,
            "knot {k}: {lt:?}"
        );
        assert!(
            (lh.x - 0.2275).abs() < 1e-4 && lh.z.abs() < 1e-4,
            "knot {k}: {lh:?}"
        );
        // The swing foot travels on its arc, flat.
        let (rt, rh) = (at("right_toe"), at("right_heel"));
        let arc = 0.03 * (std::f64::consts::PI * s).sin();
        assert!(
            (rt.x - (-0.1125 + 1.14 * s)).abs() < 1e-4,
            "knot {k}: {rt:?}"
        );
        assert!(
            (rt.z - arc).abs() < 1e-4 && (rh.z - arc).abs() < 1e-4,
            "knot {k}"
        );
        // Velocities are the finite differences of the knots.
        if k > 0 {
            let qp = &x[tr.knots[k - 1].q.range()];
            let v = &x[kv.v.range()];
            for i in 0..m.dof() {
                assert!((v[i] - (q[i] - qp[i]) / 0.1).abs() < 1e-9);
            }
        }
    }
    // The knees bend forward (the branch `start` chose), never at the straight stop.
    let knee = m.coordinate("left_knee").unwrap();
    assert!(tr.knots.iter().all(|kv| x[kv.q.range()][knee] < -0.05));
}

#[test]
fn a_sketch_out_of_reach_or_with_a_bad_name_is_an_error_naming_the_key() {
    // A hip 0.9 m high cannot reach a foot 0.285 m ahead on the ground (legs 0.84 m + 0.04 m).
    let e = load(&SKETCH.replace('Z', "0.90")).err().unwrap();
    assert!(
        e.contains("guess.gait") && e.contains("knot 0") && e.contains("out of reach"),
        "{e}"
    );
    let e = load(
        &SKETCH
            .replace('Z', "0.8")
            .replace("\"left_heel\"]", "\"left_heal\"]"),
    )
    .err()
    .unwrap();
    assert!(
        e.contains("guess.gait.foot[0].contacts") && e.contains("left_heal"),
        "{e}"
    );
    let e = load(
        &SKETCH
            .replace('Z', "0.8")
            .replace("kind = \"gait\"", "kind = \"interpolate\""),
    )
    .err()
    .unwrap();
    assert!(e.contains("guess.gait") && e.contains("set kind"), "{e}");
    let e = load(
        &SKETCH
            .replace('Z', "0.8")
            .replace("lift = 0.03", "lift = -0.03"),
    )
    .err()
    .unwrap();
    assert!(e.contains("guess.gait.foot[1].lift"), "{e}");
}
