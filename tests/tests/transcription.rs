//! The transcription against trajectories known to satisfy it: a brick at rest, and rollouts
//! of the LCP stepper (whose scheme coincides with backward Euler for a point mass).

use optimizer::transcription::{evaluate, Plan, Task, Transcription};
use optimizer::{Nlp, Reformulation};
use robots::ModeTolerances;
use simulator::rollout::{simulate, InputSchedule};
use simulator::stepper::StepperSettings;
use std::path::Path;

fn brick_task() -> optimizer::transcription::LoadedTask {
    Task::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_pt.toml"))
        .unwrap()
}

/// Max violation of all constraint rows and bounds of the product-form NLP at x.
fn violation(tr: &Transcription, x: &[f64]) -> f64 {
    let p = tr.builder.build(Reformulation::Product);
    let (n, m) = (p.n(), p.m());
    assert_eq!(n, x.len(), "the product form adds no variables");
    let (mut xl, mut xu, mut cl, mut cu, mut c) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; m],
        vec![0.0; m],
        vec![0.0; m],
    );
    p.variable_bounds(&mut xl, &mut xu);
    p.constraint_bounds(&mut cl, &mut cu);
    p.constraints(x, &mut c);
    let mut worst: f64 = 0.0;
    for i in 0..n {
        worst = worst.max(xl[i] - x[i]).max(x[i] - xu[i]);
    }
    for i in 0..m {
        worst = worst.max(cl[i] - c[i]).max(c[i] - cu[i]);
    }
    worst
}

#[test]
fn a_brick_resting_on_the_ground_satisfies_every_constraint_except_the_goal() {
    let lt = brick_task();
    let tr = Transcription::new(&lt).unwrap();
    let mut x = vec![0.0; tr.builder.num_vars()];
    for kv in tr.knots.iter().skip(1) {
        // lambda_z = m g, everything else zero (scaled variables).
        x[kv.contact.unwrap().index(0)] = 9.81 / tr.fscale;
    }
    // Only the goal bound (x = 1 at the last knot) is violated, by exactly 1 m.
    let v = violation(&tr, &x);
    assert!((v - 1.0).abs() < 1e-12, "violation {v}");
    // Without the goal bounds the resting brick is feasible; a wrong normal force is not.
    let mut lt2 = lt.clone();
    lt2.task.goal = Default::default();
    let tr2 = Transcription::new(&lt2).unwrap();
    assert!(
        violation(&tr2, &x) < 1e-12,
        "resting brick infeasible: {}",
        violation(&tr2, &x)
    );
    x[tr2.knots[5].contact.unwrap().index(0)] *= 1.1;
    // h * 0.1 m g = 0.049 in the dynamics row of that knot.
    assert!(
        (violation(&tr2, &x) - 0.05 * 0.981).abs() < 1e-9,
        "a 10% weight error must violate the dynamics by h 0.1 m g"
    );
}

/// Package a stepper rollout of brick_pt as a plan.
fn rollout_plan(f: f64) -> (robots::Model, Plan) {
    let m = robots::builtin("brick_pt").unwrap();
    let h = 0.05;
    let r = simulate(
        &m,
        &[0.0, 0.0],
        &[0.0, 0.0],
        &InputSchedule::Constant(vec![f]),
        h,
        29,
        // Backward Euler at k+1, the transcription's own discretisation (eq. 7).
        &StepperSettings {
            evaluation: simulator::stepper::Evaluation::End,
            ..Default::default()
        },
    )
    .unwrap();
    let mut jn = vec![0.0; 2];
    let mut jt = vec![0.0; 2];
    let mut ws = robots::Workspace::<f64>::new(&m);
    let gamma = (0..29)
        .map(|k| {
            ws.update(&m, &r.q[k + 1]);
            m.contact_jacobians(&ws, 0, &mut jn, &mut jt);
            vec![(jt[0] * r.v[k + 1][0] + jt[1] * r.v[k + 1][1]).abs()]
        })
        .collect();
    let p = Plan {
        model: m.name.clone(),
        h,
        dt: vec![h; 29],
        t: r.t.clone(),
        q: r.q.clone(),
        v: r.v.clone(),
        u: r.u.clone(),
        lambda: (0..29)
            .map(|k| vec![[r.lambda_n[k][0], r.lambda_t[k][0]]])
            .collect(),
        lambda_l: vec![vec![]; 29],
        gamma,
        ..Default::default()
    };
    (m, p)
}

#[test]
fn a_stepper_rollout_of_a_point_mass_satisfies_the_backward_euler_transcription() {
    for f in [3.0, 8.0] {
        let (m, p) = rollout_plan(f);
        let (res, modes) = evaluate(&m, &p, &ModeTolerances::default());
        assert!(
            res.dynamics < 1e-12,
            "F = {f}: dynamics residual {}",
            res.dynamics
        );
        assert!(
            res.complementarity < 1e-9 && res.complementarity_min < 1e-9,
            "F = {f}: {res:?}"
        );
        assert!(
            res.penetration < 1e-12 && res.friction_cone < 1e-9,
            "F = {f}: {res:?}"
        );
        let expect = if f > 0.5 * 9.81 {
            robots::ContactMode::SlidingPositive
        } else {
            robots::ContactMode::Sticking
        };
        assert!(
            modes.iter().all(|s| s.contacts[0] == expect),
            "F = {f}: modes {:?}",
            modes[3]
        );
    }
    // The same plan with its inputs scaled is no longer dynamically consistent.
    let (m, mut p) = rollout_plan(8.0);
    for u in &mut p.u {
        u[0] *= 1.5;
    }
    assert!(evaluate(&m, &p, &ModeTolerances::default()).0.dynamics > 0.1);
}

#[test]
fn periodic_per_step_tasks_transcribe_with_the_papers_extra_constraints() {
    let text = r#"
model = "flamingo"
knots = 15
[time]
duration = [0.8, 1.5]
per_step = true
[[bound]]
coordinate = "base_pitch"
lower = -0.1
upper = 0.1
knots = [0, 0]
[periodic]
mirror = [["left_hip", "right_hip"], ["left_knee", "right_knee"], ["left_ankle", "right_ankle"]]
free = ["base_x"]
stride = { coordinate = "base_x", min = 0.57 }
[cost]
input = 0.0
transport = { weight = 1.0, distance = 0.57 }
[[region]]
contact = "left_toe"
x = [0.3, 0.6]
knots = [7, 9]
"#;
    let lt = Task::parse(text, "gait.toml", Path::new(".")).unwrap();
    let mut tr = Transcription::new(&lt).unwrap();
    tr.set_interpolated_guess(&lt).unwrap();
    assert!(tr.per_step && tr.h_var.unwrap().len == 14);
    let names: Vec<String> = tr
        .builder
        .constraints
        .iter()
        .map(|c| c.binding.name.clone())
        .collect();
    // Eq. 35 pairs, eq. 39 (17 of 18 position/velocity rows: base_x is free), eq. 40, regions.
    let linear = names.iter().filter(|n| *n == "linear").count();
    assert_eq!(
        linear,
        1 + 6 + 17 + 1,
        "linear rows: total time, eq. 35 (6 pairs of pairs), eq. 39, eq. 40"
    );
    assert_eq!(names.iter().filter(|n| n.starts_with("region")).count(), 3);
    assert_eq!(names.iter().filter(|n| *n == "power").count(), 14);

    // Eq. 39 ties the last knot's coordinate i to the first knot's mirror image of i (left
    // and right joints swapped), positions except base_x and every velocity: its rows vanish
    // at a point whose last state is the mirrored first one, and only there.
    let m = &lt.model;
    let idx = |c: &str| m.coordinate(c).unwrap();
    let mut mirror: Vec<usize> = (0..m.dof()).collect();
    for j in ["hip", "knee", "ankle"] {
        let (l, r) = (idx(&format!("left_{j}")), idx(&format!("right_{j}")));
        mirror.swap(l, r);
    }
    let (first, last) = (&tr.knots[0], &tr.knots[14]);
    let mut x: Vec<f64> = (0..tr.builder.num_vars())
        .map(|j| 0.1 + 0.37 * ((j * 7919) % 101) as f64 / 101.0)
        .collect();
    for i in 0..m.dof() {
        x[last.q.at(i).start] = x[first.q.at(mirror[i]).start];
        x[last.v.at(i).start] = x[first.v.at(mirror[i]).start];
    }
    let periodic: Vec<_> = tr
        .builder
        .constraints
        .iter()
        .filter(|c| {
            let v = &c.binding.vars;
            // Equalities only: eq. 40's stride row pairs base_x with itself, one-sided.
            c.binding.name == "linear"
                && c.lb == c.ub
                && v.len() == 2
                && (last.q.range().contains(&v[0]) || last.v.range().contains(&v[0]))
                && (first.q.range().contains(&v[1]) || first.v.range().contains(&v[1]))
        })
        .collect();
    assert_eq!(periodic.len(), 17);
    for c in &periodic {
        assert!(
            c.binding.eval(&x)[0].abs() < 1e-15,
            "mirrored point off row {:?}",
            c.binding.vars
        );
        assert_eq!(c.lb[0], 0.0);
    }
    // Perturb the first knot's left hip: exactly the rows of the last knot's right hip move.
    x[first.q.at(idx("left_hip")).start] += 0.1;
    let moved: Vec<usize> = periodic
        .iter()
        .filter(|c| c.binding.eval(&x)[0].abs() > 1e-3)
        .map(|c| c.binding.vars[0])
        .collect();
    assert_eq!(moved, vec![last.q.at(idx("right_hip")).start]);
}
