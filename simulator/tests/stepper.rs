//! The Stewart-Trinkle stepper against known physics. Discrete-time results are compared
//! with the exact solution of the same (semi-implicit Euler) recurrence where one exists.

use robots::{ContactMode, LimitMode, Model, Terrain};
use simulator::rollout::{simulate, InputSchedule};
use simulator::stepper::{StepError, Stepper, StepperSettings};

fn brick_pt() -> Model {
    robots::builtin("brick_pt").unwrap()
}

/// Constant acceleration a from rest under semi-implicit Euler: x_N = h^2 a N (N + 1) / 2.
fn discrete_distance(a: f64, h: f64, n: usize) -> f64 {
    h * h * a * (n * (n + 1)) as f64 / 2.0
}

fn incline(model: &mut Model, alpha: f64) {
    let s = alpha.tan();
    model.terrain = Terrain::Profile {
        points: vec![[-50.0, 50.0 * s], [50.0, -50.0 * s]],
    };
}

#[test]
fn a_block_on_an_incline_sticks_below_the_friction_angle_and_slides_above_it() {
    let (g, mu, h, n) = (9.81, 0.5, 0.01, 100);
    for alpha in [0.3f64, 0.6] {
        let mut m = brick_pt();
        incline(&mut m, alpha);
        let r = simulate(
            &m,
            &[0.0, 0.0],
            &[0.0, 0.0],
            &InputSchedule::Zero,
            h,
            n,
            &StepperSettings::default(),
        )
        .unwrap();
        let q = r.q.last().unwrap();
        let along = q[0] / alpha.cos();
        if alpha.tan() < mu {
            assert!(
                along.abs() < 1e-9,
                "alpha {alpha}: moved {along} but tan(alpha) < mu"
            );
            assert!(
                r.modes[10..]
                    .iter()
                    .all(|s| s.contacts[0] == ContactMode::Sticking),
                "alpha {alpha}: not sticking"
            );
        } else {
            let a = g * (alpha.sin() - mu * alpha.cos());
            let expect = discrete_distance(a, h, n);
            assert!(
                (along - expect).abs() < 1e-9 * expect.max(1.0),
                "alpha {alpha}: slid {along}, expected {expect}"
            );
            // Downhill is +x and the tangent of a down-right slope is +x too.
            assert!(
                r.modes[10..]
                    .iter()
                    .all(|s| s.contacts[0] == ContactMode::SlidingPositive),
                "alpha {alpha}: {:?}",
                r.modes[50]
            );
            // On the surface throughout: phi = 0.
            let phi = q[1] + q[0] * alpha.tan();
            assert!(phi.abs() < 1e-9, "left the incline: phi = {phi}");
        }
    }
}

#[test]
fn a_pushed_block_accelerates_at_f_minus_mu_m_g_over_m_and_a_weak_push_does_nothing() {
    let (g, mu, h, n) = (9.81, 0.5, 0.01, 100);
    let m = brick_pt();
    for f in [8.0, 3.0] {
        let r = simulate(
            &m,
            &[0.0, 0.0],
            &[0.0, 0.0],
            &InputSchedule::Constant(vec![f]),
            h,
            n,
            &StepperSettings::default(),
        )
        .unwrap();
        let x = r.q.last().unwrap()[0];
        if f > mu * g {
            let expect = discrete_distance(f - mu * g, h, n);
            assert!(
                (x - expect).abs() < 1e-9,
                "F = {f}: x = {x}, expected {expect}"
            );
            let ft = r.lambda_t.last().unwrap()[0];
            assert!(
                (ft + mu * g).abs() < 1e-9,
                "friction force {ft} is not -mu m g"
            );
        } else {
            assert!(x.abs() < 1e-12, "F = {f} < mu m g moved the block to {x}");
            assert!(
                (r.lambda_t.last().unwrap()[0] + f).abs() < 1e-9,
                "static friction does not balance the push"
            );
        }
        assert!(
            r.q.iter().all(|q| q[1].abs() < 1e-12),
            "the block left the ground"
        );
    }
}

#[test]
fn a_dropped_brick_comes_to_rest_without_bouncing() {
    let m = robots::builtin("brick").unwrap();
    let h = 0.005;
    let r = simulate(
        &m,
        &[0.0, 0.3, 0.0],
        &[0.0, 0.0, 0.0],
        &InputSchedule::Zero,
        h,
        200,
        &StepperSettings::default(),
    )
    .unwrap();
    let first = r
        .modes
        .iter()
        .position(|s| s.contacts.iter().any(|c| *c != ContactMode::Separated))
        .expect("the brick lands");
    // The landing step ends exactly on the ground (phi(q_k+1) = 0, the impulse stops the
    // approach); from then on it stays there at rest.
    assert!(
        (r.q[first + 1][1] - 0.1).abs() < 1e-9,
        "landing step ends at z = {}",
        r.q[first + 1][1]
    );
    for k in first + 1..r.q.len() {
        assert!(
            r.q[k][1] <= 0.1 + 1e-9,
            "bounced: z = {} at step {k}",
            r.q[k][1]
        );
        if k > first + 1 {
            assert!(
                r.v[k][1].abs() < 1e-9,
                "vertical velocity {} after landing",
                r.v[k][1]
            );
        }
    }
    let last = r.q.last().unwrap();
    assert!(
        (last[1] - 0.1).abs() < 1e-9 && last[2].abs() < 1e-12,
        "rest state {last:?}"
    );
    let weight: f64 = r.lambda_n.last().unwrap().iter().sum();
    assert!(
        (weight - 9.81).abs() < 1e-6,
        "normal forces {weight} do not carry m g"
    );
}

#[test]
fn the_energy_of_a_passive_tumbling_brick_never_increases() {
    let m = robots::builtin("brick").unwrap();
    let r = simulate(
        &m,
        &[0.0, 0.5, 0.3],
        &[1.0, 0.5, 4.0],
        &InputSchedule::Zero,
        0.002,
        1000,
        &StepperSettings::default(),
    )
    .unwrap();
    let e = r.energies(&m);
    for k in 1..e.len() {
        assert!(
            e[k] <= e[k - 1] + 1e-9,
            "energy rose from {} to {} at step {k}",
            e[k - 1],
            e[k]
        );
    }
    assert!(
        e.last().unwrap() < &(0.5 * e[0]),
        "impacts dissipated too little"
    );
}

fn pendulum() -> Model {
    let urdf = r#"<robot name="pendulum"><link name="world"/>
      <joint name="swing" type="revolute"><parent link="world"/><child link="bob"/><origin xyz="0 0 1"/><axis xyz="0 -1 0"/>
        <limit lower="0.5" upper="1.0" effort="1" velocity="10"/></joint>
      <link name="bob"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/></inertial></link></robot>"#;
    robots::load_model_from_strings("urdf = \"p.urdf\"\n", "p.toml", urdf, "p.urdf").unwrap()
}

#[test]
fn a_pendulum_stops_at_its_joint_limit() {
    // Range [0.5, 1.0] rad: gravity pulls the bob towards 0, onto the lower stop.
    let m = pendulum();
    // A kick towards the upper stop first.
    let r = simulate(
        &m,
        &[0.6],
        &[6.0],
        &InputSchedule::Zero,
        0.005,
        400,
        &StepperSettings::default(),
    )
    .unwrap();
    let top = r.q.iter().map(|q| q[0]).fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (top - 1.0).abs() < 1e-9,
        "did not stop exactly at the upper stop: {top}"
    );
    for k in 0..r.q.len() {
        assert!(
            r.q[k][0] >= 0.5 - 1e-9 && r.q[k][0] <= 1.0 + 1e-9,
            "out of range at {k}: {}",
            r.q[k][0]
        );
    }
    let upper_hit = r
        .modes
        .iter()
        .position(|s| s.limits[1] == LimitMode::AtLimit)
        .expect("the upper stop is hit");
    assert!(
        (r.q[upper_hit + 1][0] - 1.0).abs() < 1e-9,
        "upper limit active away from the stop"
    );
    // It ends resting on the lower stop, the stop carrying the gravity torque m g l sin(q).
    let last = r.q.last().unwrap()[0];
    assert!((last - 0.5).abs() < 1e-9, "final angle {last}");
    assert!(r.v.last().unwrap()[0].abs() < 1e-9);
    let torque = r.lambda_l.last().unwrap()[0];
    assert!(
        (torque - 9.81 * 0.5 * 0.5f64.sin()).abs() < 1e-6,
        "limit torque {torque}"
    );
    assert_eq!(
        r.modes.last().unwrap().limits,
        vec![LimitMode::AtLimit, LimitMode::Free]
    );
}

#[test]
fn halving_the_step_of_a_smooth_rollout_halves_the_error() {
    let urdf = r#"<robot name="dp"><link name="world"/>
      <joint name="a" type="continuous"><parent link="world"/><child link="l1"/><origin xyz="0 0 2"/><axis xyz="0 -1 0"/></joint>
      <link name="l1"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/></inertial></link>
      <joint name="b" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -1"/><axis xyz="0 -1 0"/></joint>
      <link name="l2"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0"/></inertial></link></robot>"#;
    let m = robots::load_model_from_strings("urdf = \"dp.urdf\"\n", "dp.toml", urdf, "dp.urdf")
        .unwrap();
    let end = |h: f64| {
        let n = (1.0 / h).round() as usize;
        let r = simulate(
            &m,
            &[1.0, -0.5],
            &[0.0, 0.0],
            &InputSchedule::Zero,
            h,
            n,
            &StepperSettings::default(),
        )
        .unwrap();
        r.q.last().unwrap().clone()
    };
    let (a, b, c) = (end(0.004), end(0.002), end(0.001));
    let d1 = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let d2 = ((b[0] - c[0]).powi(2) + (b[1] - c[1]).powi(2)).sqrt();
    let ratio = d1 / d2;
    assert!(
        (1.8..2.2).contains(&ratio),
        "first-order convergence expected: ratio {ratio} ({d1:e}, {d2:e})"
    );
}

#[test]
fn a_failing_lcp_names_the_step_and_dumps_a_reproducible_file() {
    let m = robots::builtin("brick").unwrap();
    let dir = std::env::temp_dir().join(format!("ctopt-stepper-dump-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut s = StepperSettings {
        dump_dir: Some(dir.clone()),
        ..Default::default()
    };
    s.lemke.max_pivots = 1;
    let err = simulate(
        &m,
        &[0.0, 0.1, 0.0],
        &[0.0; 3],
        &InputSchedule::Zero,
        0.01,
        10,
        &s,
    )
    .unwrap_err();
    let StepError::Lcp { step, dump, .. } = &err else {
        panic!("expected an LCP error, got {err}")
    };
    assert_eq!(*step, 0);
    let text = err.to_string();
    assert!(
        text.contains("step 0") && text.contains("pivot_limit") && text.contains(dump.as_str()),
        "{text}"
    );
    let p = simulator::lcp::LcpProblem::from_json_file(std::path::Path::new(dump)).unwrap();
    let sol = simulator::lcp::LemkeSolver::new(Default::default())
        .solve(&p)
        .unwrap();
    assert_eq!(
        sol.status,
        simulator::lcp::LcpStatus::Solved,
        "the dumped LCP is solvable with enough pivots"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn nan_inputs_and_wrong_lengths_are_errors() {
    let m = robots::builtin("brick").unwrap();
    let mut st = Stepper::new(m, StepperSettings::default());
    let (mut q, mut v) = (vec![0.0, 0.2, 0.0], vec![0.0; 3]);
    let e = st
        .step(&mut q, &mut v, &[f64::NAN], &[], 0.01, 3, 0.03)
        .unwrap_err();
    assert!(
        e.to_string().contains("step 3") && e.to_string().contains("non-finite"),
        "{e}"
    );
    let e = st
        .step(&mut q, &mut v, &[0.0, 1.0], &[], 0.01, 0, 0.0)
        .unwrap_err();
    assert!(e.to_string().contains("u of length 1"), "{e}");
    let e = st
        .step(&mut q, &mut v, &[0.0], &[], -0.01, 0, 0.0)
        .unwrap_err();
    assert!(e.to_string().contains("not positive"), "{e}");
}

#[test]
fn a_dropped_flamingo_lands_on_rank_deficient_contacts_without_lcp_failures() {
    // Four coplanar sole points on two feet give singular Delassus matrices and rounding
    // noise in q: every step must still solve, and the passive robot loses energy, up to the
    // O(h^2) per step that explicit Coriolis forces of semi-implicit Euler can add (large
    // once the unactuated robot has folded up and tumbles, after about 1.5 s).
    let m = robots::builtin("flamingo").unwrap();
    let mut q = m.home();
    q[1] = 1.2;
    let r = simulate(
        &m,
        &q,
        &vec![0.0; m.dof()],
        &InputSchedule::Zero,
        0.005,
        250,
        &StepperSettings::default(),
    )
    .expect("every step solves");
    let e = r.energies(&m);
    for k in 1..e.len() {
        assert!(
            e[k] <= e[k - 1] + 1e-5 * e[0].abs(),
            "energy rose at step {k}: {} -> {}",
            e[k - 1],
            e[k]
        );
    }
    assert!(
        e[e.len() - 1] < e[0] - 10.0,
        "the fall and the impacts dissipate energy: {} -> {}",
        e[0],
        e[e.len() - 1]
    );
    let landed = r
        .modes
        .iter()
        .filter(|s| {
            s.contacts
                .iter()
                .filter(|c| **c != ContactMode::Separated)
                .count()
                >= 2
        })
        .count();
    assert!(
        landed > 80,
        "the feet should carry the robot after landing ({landed} steps)"
    );
    // Nothing sinks into the ground by more than the stepper's rounding.
    let mut ws = robots::Workspace::<f64>::new(&m);
    for q in &r.q {
        ws.update(&m, q);
        for c in 0..m.n_contacts() {
            assert!(m.contact_frame(&ws, c).phi > -1e-9, "penetration");
        }
    }
}

#[test]
fn a_bilateral_constraint_turns_a_free_point_mass_into_a_pendulum() {
    // brick_pt lifted off the ground, its point tied to (0, 1) by a massless rod of length
    // L: a loop closure, solved through the mixed-LCP reduction. Small oscillations have the
    // period 2 pi sqrt(L / g).
    let (l, g) = (0.5, 9.81);
    let mut st = Stepper::new(brick_pt(), StepperSettings::default());
    st.bilateral.push(simulator::stepper::Bilateral {
        name: "rod".into(),
        eval: Box::new(move |_m, _ws, q| {
            let (dx, dz) = (q[0], q[1] - 1.0);
            let r = (dx * dx + dz * dz).sqrt();
            (vec![vec![dx / r, dz / r]], vec![r - l])
        }),
    });
    let a0: f64 = 0.1;
    let (mut q, mut v) = (vec![l * a0.sin(), 1.0 - l * a0.cos()], vec![0.0, 0.0]);
    let h = 1e-4;
    let mut crossings = Vec::new();
    let mut prev = q[0];
    for k in 0..30_000 {
        st.step(&mut q, &mut v, &[0.0], &[], h, k, k as f64 * h)
            .unwrap();
        let r = (q[0] * q[0] + (q[1] - 1.0).powi(2)).sqrt();
        assert!(
            (r - l).abs() < 1e-6,
            "rod length drifted to {r} at step {k}"
        );
        if (prev > 0.0) != (q[0] > 0.0) {
            crossings.push(k as f64 * h);
        }
        prev = q[0];
    }
    assert!(crossings.len() >= 4, "it swings: {crossings:?}");
    // Zero crossings come every half period.
    let period =
        2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    // Small-angle period, corrected for the 0.1 rad amplitude (1 + a0^2 / 16).
    let expect = 2.0 * std::f64::consts::PI * (l / g).sqrt() * (1.0 + a0 * a0 / 16.0);
    assert!(
        (period - expect).abs() < 2e-3 * expect,
        "period {period} vs {expect}"
    );
}

/// `Evaluation::End` is backward Euler with every term at k+1 (the paper's eq. 7): each step
/// must satisfy `H(q1)(v1 - v0) + h bias(q1, v1) = 0` with `q1 = q0 + h v1`, recomputed here
/// from `robots::dynamics`; the semi-implicit `Start` step does not, and backward Euler
/// dissipates the pendulum's energy step by step.
#[test]
fn end_of_step_evaluation_is_backward_euler() {
    let urdf = r#"<robot name="pendulum"><link name="world"/>
      <joint name="swing" type="continuous"><parent link="world"/><child link="bob"/><origin xyz="0 0 1"/><axis xyz="0 -1 0"/></joint>
      <link name="bob"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/></inertial></link></robot>"#;
    let model =
        robots::load_model_from_strings("urdf = \"p.urdf\"\n", "p.toml", urdf, "p.urdf").unwrap();
    let h = 0.02;
    let residual = |q1: f64, v0: f64, v1: f64| {
        let mut ws = robots::Workspace::new(&model);
        ws.update(&model, &[q1]);
        let mut hm = nalgebra::DMatrix::zeros(1, 1);
        robots::dynamics::mass_matrix(&model, &mut ws, &mut hm);
        let mut b = [0.0];
        robots::dynamics::bias(&model, &mut ws, &[v1], &mut b);
        hm[(0, 0)] * (v1 - v0) + h * b[0]
    };
    let energy = |q: f64, v: f64| {
        let mut ws = robots::Workspace::new(&model);
        ws.update(&model, &[q]);
        robots::dynamics::kinetic_energy(&model, &mut ws, &[v])
            + robots::dynamics::potential_energy(&model, &ws)
    };
    for (evaluation, backward) in [
        (simulator::stepper::Evaluation::End, true),
        (simulator::stepper::Evaluation::Start, false),
    ] {
        let settings = StepperSettings {
            evaluation,
            ..Default::default()
        };
        let mut st = Stepper::new(model.clone(), settings);
        let (mut q, mut v) = (vec![1.2], vec![0.0]);
        let mut worst: f64 = 0.0;
        let mut e_prev = energy(q[0], v[0]);
        for k in 0..60 {
            let (q0, v0) = (q[0], v[0]);
            let rec = st
                .step(&mut q, &mut v, &[], &[], h, k, k as f64 * h)
                .unwrap();
            assert!((q[0] - (q0 + h * v[0])).abs() < 1e-14);
            worst = worst.max(residual(q[0], v0, v[0]).abs());
            if backward {
                let tol = st.settings.end_tolerance_for(&v);
                assert!(
                    rec.end_change <= tol,
                    "step {k}: fixed point {}",
                    rec.end_change
                );
                let e = energy(q[0], v[0]);
                assert!(e <= e_prev + 1e-12, "step {k}: energy {e} > {e_prev}");
                e_prev = e;
            }
        }
        if backward {
            assert!(worst < 1e-9, "backward Euler residual {worst:e}");
        } else {
            assert!(
                worst > 1e-4,
                "the semi-implicit step is not backward Euler: {worst:e}"
            );
        }
    }
}

/// The end-of-step fixed point on a fast free swing of the finger (the state of the
/// finger_spin plan at t = 0.24 s: 3.7 and 6.0 rad/s, h = 0.02 s, no contact): plain
/// iteration `v_e <- v+(v_e)` does not converge within its 30 iterations there, and the
/// replay of that plan left it 2.2 rad off; with Anderson acceleration (the default) the step
/// converges and satisfies backward Euler, `H(q1)(v1 - v0) + h (bias(q1, v1) - tau) = 0`,
/// recomputed with `robots::residual`.
#[test]
fn anderson_acceleration_converges_where_plain_iteration_does_not() {
    let model = robots::builtin("finger").unwrap();
    let (q0, v0) = (vec![0.09126, 0.50144, 1.40911], vec![-3.718, -6.003, 6.0]);
    let u = vec![0.0; model.n_inputs()];
    let h = 0.02;
    let step = |depth: usize| {
        let settings = StepperSettings {
            evaluation: simulator::stepper::Evaluation::End,
            end_anderson: depth,
            ..Default::default()
        };
        let mut st = Stepper::new(model.clone(), settings);
        let (mut q, mut v) = (q0.clone(), v0.clone());
        let rec = st.step(&mut q, &mut v, &u, &[], h, 0, 0.0).unwrap();
        let tol = st.settings.end_tolerance_for(&v);
        (q, v, rec, tol)
    };
    let (_, _, plain, tol) = step(0);
    assert!(
        plain.end_change > tol,
        "plain iteration converged here ({:e}): the test no longer shows the difference",
        plain.end_change
    );
    let (q, v, rec, tol) = step(3);
    assert!(
        rec.end_change <= tol,
        "Anderson: fixed point {:e}",
        rec.end_change
    );
    assert!(rec.end_iterations < 30, "{} iterations", rec.end_iterations);
    assert!(rec.lambda_n.iter().chain(&rec.lambda_l).all(|l| *l == 0.0));
    let n = model.dof();
    let mut rw = robots::residual::ResidualWorkspace::<f64>::new(&model);
    let zero_c = vec![0.0; model.n_contacts()];
    let zero_l = vec![0.0; model.n_limits()];
    let inputs = robots::residual::KnotInputs {
        q1: &q,
        v1: &v,
        v0: &v0,
        u: &u,
        lambda_n: &zero_c,
        lambda_t: &zero_c,
        lambda_l: &zero_l,
        clutch: &[],
        h,
    };
    let mut out = vec![0.0; n];
    robots::residual::residual(&model, &mut rw, &inputs, &mut out);
    let worst = out.iter().fold(0.0f64, |a, r| a.max(r.abs()));
    assert!(worst < 1e-9, "backward Euler residual {worst:e}");
    for i in 0..n {
        assert!((q[i] - (q0[i] + h * v[i])).abs() < 1e-14);
    }
}

/// In flight only gravity acts on the whole robot: whatever the hip, knee and ankle torques
/// (and the knee stops they drive a leg into) do to the legs, the Spring Flamingo's centre of
/// mass (`Workspace::center_of_mass`, the mass-weighted mean of every body's) moves on the
/// parabola of its initial velocity. Its initial velocity is `dc/dq v0` by central
/// differences; after 0.1 s of 1 ms steps the centre of mass must be within 2 mm of the
/// parabola (the legs themselves move by decimetres).
#[test]
fn the_flamingo_in_flight_moves_its_centre_of_mass_ballistically() {
    let m = robots::builtin("flamingo").unwrap();
    let mut q0 = m.home();
    q0[1] += 1.0; // a metre above its standing height: no contact for 0.1 s
    let v0 = vec![0.8, 1.5, 0.6, 3.0, -2.0, 1.0, -2.5, 1.5, -1.0];
    let (h, steps) = (1e-3, 100);
    let u: Vec<Vec<f64>> = (0..steps)
        .map(|k| {
            let s = k as f64 * 0.05;
            vec![
                20.0 * s.sin(),
                -15.0,
                5.0 * s.cos(),
                -20.0,
                10.0 * s.sin(),
                -5.0,
            ]
        })
        .collect();
    let st = StepperSettings {
        evaluation: simulator::stepper::Evaluation::End,
        ..StepperSettings::default()
    };
    let r = simulate(&m, &q0, &v0, &InputSchedule::PerStep(u), h, steps, &st).unwrap();
    assert!(
        r.lambda_n.iter().flatten().all(|&f| f == 0.0),
        "a contact touched"
    );
    let mut ws = robots::Workspace::<f64>::new(&m);
    let mut com = |q: &[f64]| {
        ws.update(&m, q);
        let c = ws.center_of_mass(&m);
        [c.x, c.z]
    };
    let eps = 1e-6;
    let shifted = |s: f64| -> Vec<f64> { q0.iter().zip(&v0).map(|(q, v)| q + s * v).collect() };
    let (cp, cm) = (com(&shifted(eps)), com(&shifted(-eps)));
    let cdot = [(cp[0] - cm[0]) / (2.0 * eps), (cp[1] - cm[1]) / (2.0 * eps)];
    let (c0, cn) = (com(&q0), com(&r.q[steps]));
    let t = h * steps as f64;
    let expect = [
        c0[0] + cdot[0] * t,
        c0[1] + cdot[1] * t - 0.5 * m.gravity * t * t,
    ];
    // The legs do move: far from a rigid body's motion.
    let swing = (r.q[steps][3] - q0[3])
        .abs()
        .max((r.q[steps][6] - q0[6]).abs());
    assert!(swing > 0.2, "the hips moved {swing} rad");
    for (i, axis) in ["x", "z"].iter().enumerate() {
        assert!(
            (cn[i] - expect[i]).abs() < 2e-3,
            "centre of mass {axis} at {:.5} m after {t} s, the parabola's {:.5} m",
            cn[i],
            expect[i]
        );
    }
}
