//! Contact geometry: J = dphi/dq for every contact pair, tangential velocity, the
//! point-ellipse distance against brute force, terrain profiles, joint limits, elements.

mod common;

use common::{all_models, assert_close, random_q, Rng};
use robots::geometry::ellipse_signed_distance;
use robots::{Model, Terrain, Vec2, Workspace};
use std::ops::Sub;

fn phi(model: &Model, q: &[f64], c: usize) -> f64 {
    let mut ws = Workspace::<f64>::new(model);
    ws.update(model, q);
    model.contact_frame(&ws, c).phi
}

#[test]
fn normal_jacobian_is_the_gradient_of_phi_for_every_contact_of_every_model() {
    let mut rng = Rng::new(11);
    for model in all_models() {
        let n = model.dof();
        for _ in 0..20 {
            let q = random_q(&model, &mut rng);
            let mut ws = Workspace::<f64>::new(&model);
            ws.update(&model, &q);
            for c in 0..model.n_contacts() {
                let (mut jn, mut jt) = (vec![0.0; n], vec![0.0; n]);
                model.contact_jacobians(&ws, c, &mut jn, &mut jt);
                for k in 0..n {
                    let e = 1e-6;
                    let mut qp = q.clone();
                    qp[k] += e;
                    let mut qm = q.clone();
                    qm[k] -= e;
                    let fd = (phi(&model, &qp, c) - phi(&model, &qm, c)) / (2.0 * e);
                    assert!(
                        (jn[k] - fd).abs() < 1e-6,
                        "{} contact {}: Jn[{k}] = {} vs dphi/dq = {fd} at {q:?}",
                        model.name,
                        model.contacts[c].name,
                        jn[k]
                    );
                }
            }
        }
    }
}

#[test]
fn tangent_jacobian_gives_the_relative_sliding_velocity_of_the_material_points() {
    let mut rng = Rng::new(12);
    for model in all_models() {
        let n = model.dof();
        for _ in 0..10 {
            let q = random_q(&model, &mut rng);
            let v = rng.vec(n, -1.0, 1.0);
            let mut ws = Workspace::<f64>::new(&model);
            ws.update(&model, &q);
            for c in 0..model.n_contacts() {
                let (mut jn, mut jt) = (vec![0.0; n], vec![0.0; n]);
                let f = model.contact_jacobians(&ws, c, &mut jn, &mut jt);
                let psi: f64 = jt.iter().zip(&v).map(|(a, b)| a * b).sum();
                // Material points: fixed in their bodies at the current contact points.
                let ba = model.contacts[c].body;
                let la = ws.pose[ba].inverse_apply(f.point_a);
                let lb = match f.body_b {
                    Some(b) => ws.pose[b].inverse_apply(f.point_b),
                    None => f.point_b,
                };
                let rel = |qq: &[f64]| -> Vec2<f64> {
                    let mut w = Workspace::<f64>::new(&model);
                    w.update(&model, qq);
                    let pa = w.pose[ba].apply(la);
                    let pb = match f.body_b {
                        Some(b) => w.pose[b].apply(lb),
                        None => lb,
                    };
                    pa.sub(pb)
                };
                let e = 1e-6;
                let qp: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a + e * b).collect();
                let qm: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a - e * b).collect();
                let vel = rel(&qp).sub(rel(&qm)).scale(1.0 / (2.0 * e));
                assert!(
                    (psi - vel.dot(f.tangent)).abs() < 1e-6,
                    "{} {}: psi {psi} vs {}",
                    model.name,
                    model.contacts[c].name,
                    vel.dot(f.tangent)
                );
            }
        }
    }
}

/// Brute-force signed distance to an ellipse: dense sampling of the boundary, then a
/// golden-section refinement of the best sample.
fn brute_force_ellipse(a: f64, b: f64, p: [f64; 2]) -> f64 {
    let d = |t: f64| ((a * t.cos() - p[0]).powi(2) + (b * t.sin() - p[1]).powi(2)).sqrt();
    let m = 20000;
    let (mut best, mut bt) = (f64::INFINITY, 0.0);
    for i in 0..m {
        let t = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
        if d(t) < best {
            best = d(t);
            bt = t;
        }
    }
    let h = 2.0 * std::f64::consts::PI / m as f64;
    let (mut lo, mut hi) = (bt - h, bt + h);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (x1, x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
        if d(x1) < d(x2) {
            hi = x2;
        } else {
            lo = x1;
        }
    }
    let dist = d(0.5 * (lo + hi));
    let inside = (p[0] / a).powi(2) + (p[1] / b).powi(2) < 1.0;
    if inside {
        -dist
    } else {
        dist
    }
}

#[test]
fn point_ellipse_distance_matches_brute_force_inside_and_out() {
    let mut rng = Rng::new(13);
    for &(a, b) in &[
        (0.12, 0.06),
        (0.06, 0.12),
        (1.0, 1.0),
        (2.0, 0.05),
        (0.3, 0.29),
    ] {
        for _ in 0..200 {
            let p = [
                rng.uniform(-2.0 * a, 2.0 * a),
                rng.uniform(-2.0 * b, 2.0 * b),
            ];
            let (d, c, nrm) = ellipse_signed_distance(a, b, Vec2::new(p[0], p[1]));
            let bf = brute_force_ellipse(a, b, p);
            assert!(
                (d - bf).abs() < 1e-9 * (1.0 + a),
                "ellipse {a}x{b} at {p:?}: {d} vs brute force {bf}"
            );
            assert!(
                ((c.x / a).powi(2) + (c.z / b).powi(2) - 1.0).abs() < 1e-12,
                "closest point off the ellipse"
            );
            assert!((nrm.norm() - 1.0).abs() < 1e-12);
        }
        // Points on the axes and at the centre, the degenerate cases of the iteration.
        for p in [
            [0.0, 0.0],
            [0.5 * a, 0.0],
            [0.0, 0.5 * b],
            [3.0 * a, 0.0],
            [0.0, -3.0 * b],
        ] {
            let (d, _, _) = ellipse_signed_distance(a, b, Vec2::new(p[0], p[1]));
            let bf = brute_force_ellipse(a, b, p);
            assert!(
                (d - bf).abs() < 1e-9,
                "ellipse {a}x{b} at {p:?}: {d} vs {bf}"
            );
        }
    }
}

#[test]
fn ellipse_distance_has_exact_first_and_second_derivatives() {
    type D2 = num_dual::Dual2SVec64<2>;
    let mut rng = Rng::new(14);
    let (a, b) = (0.12, 0.06);
    for _ in 0..50 {
        let p = [rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2)];
        if p[0].abs() < 1e-3 || p[1].abs() < 1e-3 {
            continue;
        }
        let pd = Vec2::new(
            D2::from_re(p[0]).derivative(0),
            D2::from_re(p[1]).derivative(1),
        );
        let (d, _, _) = ellipse_signed_distance(a, b, pd);
        let g =
            d.v1.unwrap_generic(nalgebra::Const::<1>, nalgebra::Const::<2>);
        let h =
            d.v2.unwrap_generic(nalgebra::Const::<2>, nalgebra::Const::<2>);
        let f = |x: f64, z: f64| ellipse_signed_distance(a, b, Vec2::new(x, z)).0;
        let e = 1e-5;
        let gx = (f(p[0] + e, p[1]) - f(p[0] - e, p[1])) / (2.0 * e);
        let gz = (f(p[0], p[1] + e) - f(p[0], p[1] - e)) / (2.0 * e);
        assert!(
            (g[0] - gx).abs() < 1e-7 && (g[1] - gz).abs() < 1e-7,
            "gradient {g:?} vs ({gx}, {gz})"
        );
        let grad = |x: f64, z: f64| {
            let pd = Vec2::new(D2::from_re(x).derivative(0), D2::from_re(z).derivative(1));
            ellipse_signed_distance(a, b, pd)
                .0
                .v1
                .unwrap_generic(nalgebra::Const::<1>, nalgebra::Const::<2>)
        };
        let hx = (grad(p[0] + e, p[1]) - grad(p[0] - e, p[1])) / (2.0 * e);
        let hz = (grad(p[0], p[1] + e) - grad(p[0], p[1] - e)) / (2.0 * e);
        for k in 0..2 {
            assert!(
                (h[(0, k)] - hx[k]).abs() < 1e-4 * (1.0 + hx[k].abs()),
                "Hessian row x {h:?} vs {hx:?} at {p:?}"
            );
            assert!(
                (h[(1, k)] - hz[k]).abs() < 1e-4 * (1.0 + hz[k].abs()),
                "Hessian row z {h:?} vs {hz:?} at {p:?}"
            );
        }
    }
}

#[test]
fn terrain_profile_distance_matches_brute_force_over_steps_and_gaps() {
    // A 20 cm step up, then a gap 0.3 m wide and 0.5 m deep.
    let t = Terrain::Profile {
        points: vec![
            [0.0, 0.0],
            [0.0, 0.2],
            [1.0, 0.2],
            [1.0, -0.3],
            [1.3, -0.3],
            [1.3, 0.2],
            [3.0, 0.2],
        ],
    };
    let segs: Vec<([f64; 2], [f64; 2])> = {
        let Terrain::Profile { points } = &t else {
            unreachable!()
        };
        let mut s = vec![([-10.0, 0.0], points[0])];
        s.extend(points.windows(2).map(|w| (w[0], w[1])));
        s.push((points[points.len() - 1], [10.0, 0.2]));
        s
    };
    let mut rng = Rng::new(15);
    for _ in 0..2000 {
        let p = [rng.uniform(-1.0, 4.0), rng.uniform(-0.6, 1.0)];
        let brute = segs
            .iter()
            .map(|(a, b)| {
                let d = [b[0] - a[0], b[1] - a[1]];
                let l2 = d[0] * d[0] + d[1] * d[1];
                let s = (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0);
                ((p[0] - a[0] - s * d[0]).powi(2) + (p[1] - a[1] - s * d[1]).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        let above = p[1] >= t.height(p[0]);
        let (d, _, _) = t.signed_distance(Vec2::new(p[0], p[1]));
        let expect = if above { brute } else { -brute };
        assert!(
            (d - expect).abs() < 1e-12,
            "terrain at {p:?}: {d} vs {expect}"
        );
    }
    assert_eq!(t.height(0.5), 0.2);
    assert_eq!(t.height(1.1), -0.3);
    assert_eq!(t.height(-5.0), 0.0);
}

#[test]
fn joint_limit_distances_are_positive_inside_the_range() {
    let model = robots::builtin("flamingo").unwrap();
    assert_eq!(model.n_limits(), 12);
    let mut q = model.home();
    let knee = model.coordinate("left_knee").unwrap();
    q[knee] = -0.5;
    let mut phi = vec![0.0; model.n_limits()];
    model.limit_distances(&q, &mut phi);
    for (k, l) in model.limits.iter().enumerate() {
        assert!(
            phi[k] >= 0.0,
            "limit {k} of joint {} violated at home",
            model.joints[l.joint].name
        );
        if l.joint == knee {
            let expect = if l.side == robots::LimitSide::Upper {
                0.5
            } else {
                -0.5 + std::f64::consts::PI
            };
            assert!((phi[k] - expect).abs() < 1e-6, "knee limit phi {}", phi[k]);
        }
    }
}

fn spring_model() -> Model {
    let urdf = r#"<robot name="springy">
  <link name="world"/>
  <joint name="a" type="continuous"><parent link="world"/><child link="l1"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/></joint>
  <link name="l1"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/></inertial></link>
  <joint name="b" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -1" rpy="0 0 0"/><axis xyz="0 -1 0"/></joint>
  <link name="l2"><inertial><origin xyz="0 0 -0.5"/><mass value="0.5"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/></inertial></link>
</robot>"#;
    let toml = r#"urdf = "springy.urdf"
base = "fixed"
[[element]]
name = "torsion"
joint = "b"
rest = 0.3
stiffness = [5.0, 0.0, 2.0]
[[element]]
name = "cable"
a = { link = "world", point = [0.8, 0.2] }
b = { link = "l2", point = [0.0, -1.0] }
rest = 0.5
stiffness = [40.0]
tendon = true
[[element]]
name = "clutched"
a = { link = "l1", point = [0.0, -0.3] }
b = { link = "world", point = [-0.7, 0.0] }
rest = 0.4
stiffness = [30.0]
clutch = "knee_clutch"
"#;
    robots::load_model_from_strings(toml, "springy.toml", urdf, "springy.urdf")
        .expect("spring model loads")
}

#[test]
fn spring_tendon_and_clutch_forces_are_minus_the_gradient_of_their_energy() {
    let model = spring_model();
    assert_eq!(model.clutches, vec!["knee_clutch".to_string()]);
    let mut rng = Rng::new(16);
    for _ in 0..50 {
        let q = rng.vec(2, -2.0, 2.0);
        let c = [rng.uniform(0.0, 1.0)];
        let mut ws = Workspace::<f64>::new(&model);
        ws.update(&model, &q);
        let mut tau = vec![0.0; 2];
        model.add_passive_forces(&ws, &q, &[0.0, 0.0], &c, &mut tau);
        for k in 0..2 {
            let e = 1e-6;
            let energy = |dq: f64| {
                let mut qq = q.clone();
                qq[k] += dq;
                let mut w = Workspace::<f64>::new(&model);
                w.update(&model, &qq);
                model.elastic_energy(&w, &qq, &c)
            };
            let fd = -(energy(e) - energy(-e)) / (2.0 * e);
            assert_close(tau[k], fd, 1e-6, &format!("passive force on q{k} at {q:?}"));
        }
        // Disengaged, the clutched spring does nothing.
        let mut t0 = vec![0.0; 2];
        model.add_passive_forces(&ws, &q, &[0.0, 0.0], &[0.0], &mut t0);
        let mut t1 = vec![0.0; 2];
        model.add_passive_forces(&ws, &q, &[0.0, 0.0], &[1.0], &mut t1);
        let mut th = vec![0.0; 2];
        model.add_passive_forces(&ws, &q, &[0.0, 0.0], &[0.5], &mut th);
        for k in 0..2 {
            assert_close(
                th[k],
                0.5 * (t0[k] + t1[k]),
                1e-12,
                "clutch engagement is linear",
            );
        }
    }
}

#[test]
fn tendons_only_pull() {
    let model = spring_model();
    // Find a configuration where the cable is slack and one where it is taut.
    let mut ws = Workspace::<f64>::new(&model);
    let cable = model
        .elements
        .iter()
        .position(|e| e.name == "cable")
        .unwrap();
    let mut found = (false, false);
    let mut rng = Rng::new(17);
    for _ in 0..500 {
        let q = rng.vec(2, -3.0, 3.0);
        ws.update(&model, &q);
        let l = model.element_length(&ws, &q, cable);
        let only_cable = {
            let mut m = model.clone();
            m.elements.retain(|e| e.name == "cable");
            m
        };
        let mut tau = vec![0.0; 2];
        only_cable.add_passive_forces(&ws, &q, &[0.0, 0.0], &[0.0], &mut tau);
        if l < 0.5 {
            assert!(
                tau.iter().all(|t| *t == 0.0),
                "slack tendon pushes: {tau:?}"
            );
            found.0 = true;
        } else {
            found.1 = true;
        }
    }
    assert!(
        found.0 && found.1,
        "sampled both slack and taut configurations"
    );
}
