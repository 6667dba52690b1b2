//! The TVLQR of `ctopt validate --controller tvlqr`: the Riccati recursion against closed
//! forms, the mode-constrained linearisation against finite differences of the LCP stepper,
//! and closed-loop replays that return to the plan where open-loop ones do not.

use harness::control::linearize::{linearize, Linearization};
use harness::control::riccati::{periodic_riccati, riccati, riccati_with, StageCost};
use harness::control::{Tvlqr, TvlqrSettings};
use harness::engines::{lcp, Engine, ReplayInput};
use harness::validate::{plan_from_rollout, plan_trajectory};
use nalgebra::{dmatrix, DMatrix};
use optimizer::transcription::Plan;
use robots::{builtin, ModeTolerances, Model};
use simulator::rollout::{simulate, InputSchedule};
use simulator::stepper::{Stepper, StepperSettings};

mod common;
use common::brick_push;

fn constant(a: DMatrix<f64>, b: DMatrix<f64>, n: usize) -> Vec<Linearization> {
    (0..n)
        .map(|_| Linearization {
            a: a.clone(),
            b: b.clone(),
            c: DMatrix::zeros(0, a.ncols()),
            d: DMatrix::zeros(0, b.ncols()),
            held: 0,
            rank_deficiency: 0,
        })
        .collect()
}

/// The scalar discrete algebraic Riccati equation `b^2 P^2 + (r - q b^2 - a^2 r) P - q r = 0`.
fn scalar_dare(a: f64, b: f64, q: f64, r: f64) -> f64 {
    let c = r - q * b * b - a * a * r;
    (-c + (c * c + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b)
}

#[test]
fn riccati_of_an_unstable_scalar_system_converges_to_the_algebraic_solution() {
    let (a, b, q, r) = (1.3, 0.5, 2.0, 0.7);
    let p = scalar_dare(a, b, q, r);
    let sol = riccati(
        &constant(dmatrix![a], dmatrix![b], 200),
        &dmatrix![q],
        &dmatrix![r],
        dmatrix![q],
    )
    .unwrap();
    assert!((sol.cost_to_go[0][(0, 0)] - p).abs() < 1e-10 * p);
    let k = a * b * p / (r + b * b * p);
    assert!((sol.gains[0][(0, 0)] - k).abs() < 1e-10 * k);
    // The closed loop is stable, the open loop is not.
    assert!((a - b * k).abs() < 1.0);
    // The last gain sees only the terminal cost q: K = a b q / (r + b^2 q).
    let k_last = a * b * q / (r + b * b * q);
    assert!((sol.gains[199][(0, 0)] - k_last).abs() < 1e-12);
}

#[test]
fn riccati_of_a_finely_sampled_double_integrator_approaches_the_continuous_lqr() {
    // x'' = u with cost integral of x^2 + x'^2 + u^2: P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3].
    let h = 1e-3;
    let a = dmatrix![1.0, h; 0.0, 1.0];
    let b = dmatrix![0.5 * h * h; h];
    let steps = constant(a, b, 20_000);
    let sol = riccati(
        &steps,
        &(DMatrix::identity(2, 2) * h),
        &dmatrix![h],
        DMatrix::zeros(2, 2),
    )
    .unwrap();
    let s3 = 3f64.sqrt();
    let p = &sol.cost_to_go[0];
    for (got, want) in [(p[(0, 0)], s3), (p[(0, 1)], 1.0), (p[(1, 1)], s3)] {
        assert!((got - want).abs() < 5e-3, "P = {p}");
    }
    let k = &sol.gains[0];
    assert!(
        (k[(0, 0)] - 1.0).abs() < 5e-3 && (k[(0, 1)] - s3).abs() < 5e-3,
        "K = {k}"
    );
}

#[test]
fn periodic_riccati_under_a_swap_gives_the_algebraic_solution_of_each_half() {
    // Two identical scalar systems whose roles swap every period: the periodic solution is
    // the algebraic one on each.
    let (a, b, q, r) = (1.1, 0.3, 1.0, 0.2);
    let steps = constant(dmatrix![a, 0.0; 0.0, a], dmatrix![b, 0.0; 0.0, 0.5 * b], 7);
    let swap = dmatrix![0.0, 1.0; 1.0, 0.0];
    let qm = DMatrix::identity(2, 2) * q;
    let rm = DMatrix::identity(2, 2) * r;
    let sol = periodic_riccati(&steps, &qm, &rm, &swap, 1e-12, 1000).unwrap();
    assert!(sol.sweeps > 1);
    // Independently: the same systems written out over 60 periods, the inputs' roles
    // exchanged every other period; far from the end, its cost-to-go is the periodic one.
    let swapped = constant(dmatrix![a, 0.0; 0.0, a], dmatrix![0.5 * b, 0.0; 0.0, b], 7);
    let long: Vec<Linearization> = (0..60)
        .flat_map(|j| {
            if j % 2 == 0 {
                steps.clone()
            } else {
                swapped.clone()
            }
        })
        .collect();
    let direct = riccati(&long, &qm, &rm, qm.clone()).unwrap();
    let p0 = &sol.cost_to_go[0];
    assert!(
        (&direct.cost_to_go[0] - p0).amax() < 1e-9 * p0.amax(),
        "periodic {p0} vs written out {}",
        direct.cost_to_go[0]
    );
    // Each state's cost differs: one is driven through b first, the other through b/2.
    assert!((p0[(0, 0)] - p0[(1, 1)]).abs() > 1e-3);
    // With the identity map and equal inputs it is the DARE.
    let steps = constant(dmatrix![a], dmatrix![b], 7);
    let sol = periodic_riccati(
        &steps,
        &dmatrix![q],
        &dmatrix![r],
        &dmatrix![1.0],
        1e-13,
        1000,
    )
    .unwrap();
    let p = scalar_dare(a, b, q, r);
    assert!((sol.cost_to_go[0][(0, 0)] - p).abs() < 1e-9 * p);
}

#[test]
fn the_force_penalty_is_the_lqr_with_its_cross_term() {
    // A scalar step whose held force is lambda = c x + d u: the cost w lambda^2 adds w c^2 to
    // Q, w d^2 to R and the cross term N = w c d; the converged P solves
    // P = Q' + a^2 P - (a b P + N)^2 / (R' + b^2 P).
    let (a, b, q, r, c, d, w) = (1.2, 0.4, 1.0, 0.3, 0.8, -0.5, 2.0);
    let steps: Vec<Linearization> = (0..300)
        .map(|_| Linearization {
            a: dmatrix![a],
            b: dmatrix![b],
            c: dmatrix![c],
            d: dmatrix![d],
            held: 1,
            rank_deficiency: 0,
        })
        .collect();
    let (qm, rm) = (dmatrix![q], dmatrix![r]);
    let sol = riccati_with(
        &steps,
        &StageCost {
            q: &qm,
            r: &rm,
            force: w,
        },
        dmatrix![q],
    )
    .unwrap();
    let p = sol.cost_to_go[0][(0, 0)];
    let (q2, r2, n) = (q + w * c * c, r + w * d * d, w * c * d);
    let residual = q2 + a * a * p - (a * b * p + n).powi(2) / (r2 + b * b * p) - p;
    assert!(residual.abs() < 1e-9 * p, "residual {residual}, P = {p}");
    let k = (a * b * p + n) / (r2 + b * b * p);
    assert!((sol.gains[0][(0, 0)] - k).abs() < 1e-10 * k.abs());
    // Without the force term it is the plain recursion, and the gain differs.
    let plain = riccati(&steps, &qm, &rm, dmatrix![q]).unwrap();
    assert!((plain.gains[0][(0, 0)] - k).abs() > 1e-3);
}

/// The stepper's one-step map `x -> x+` differentiated by central differences at knot `k`.
fn stepper_jacobian(m: &Model, p: &Plan, k: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = m.dof();
    let nu = m.n_inputs();
    let settings = StepperSettings {
        end_tolerance: 1e-15,
        end_iterations: 200,
        ..lcp::default_stepper()
    };
    let mut stepper = Stepper::new(m.clone(), settings);
    let mut step = |x: &[f64], u: &[f64]| -> Vec<f64> {
        let (mut q, mut v) = (x[..n].to_vec(), x[n..].to_vec());
        stepper.step(&mut q, &mut v, u, &[], p.h, k, 0.0).unwrap();
        q.into_iter().chain(v).collect()
    };
    let x0: Vec<f64> = p.q[k].iter().chain(&p.v[k]).copied().collect();
    let eps = 1e-6;
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for j in 0..2 * n {
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[j] += eps;
        xm[j] -= eps;
        let (fp, fm) = (step(&xp, &p.u[k]), step(&xm, &p.u[k]));
        for i in 0..2 * n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    let mut b = DMatrix::zeros(2 * n, nu);
    for j in 0..nu {
        let (mut up, mut um) = (p.u[k].clone(), p.u[k].clone());
        up[j] += eps;
        um[j] -= eps;
        let (fp, fm) = (step(&x0, &up), step(&x0, &um));
        for i in 0..2 * n {
            b[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    (a, b)
}

fn assert_close(name: &str, got: &DMatrix<f64>, want: &DMatrix<f64>, tol: f64) {
    let err = (got - want).amax();
    assert!(
        err <= tol * (1.0 + want.amax()),
        "{name}: linearisation differs from the stepper's finite differences by {err:.3e}\n\
         linearisation {got}\nfinite differences {want}"
    );
}

#[test]
fn the_mode_constrained_linearisation_is_the_stepper_s_derivative() {
    let (m, p) = brick_push(0.02);
    let (ptr, _) = plan_trajectory(&m, &p, &ModeTolerances::default());
    let lin = linearize(&m, &p, &ptr.contact_modes, &ptr.limit_modes, 1, p.u.len()).unwrap();
    // Interval 10 slides on both corners, interval 45 sticks on both (four constraint rows
    // on three coordinates: one redundant).
    use robots::ContactMode::*;
    assert_eq!(
        ptr.contact_modes[10],
        vec![SlidingPositive, SlidingPositive]
    );
    assert_eq!(ptr.contact_modes[45], vec![Sticking, Sticking]);
    assert_eq!((lin[10].held, lin[10].rank_deficiency), (2, 0));
    assert_eq!((lin[45].held, lin[45].rank_deficiency), (4, 1));
    for k in [10, 45] {
        let (a, b) = stepper_jacobian(&m, &p, k);
        assert_close(&format!("A of interval {k}"), &lin[k].a, &a, 1e-6);
        assert_close(&format!("B of interval {k}"), &lin[k].b, &b, 1e-6);
    }
    // Sliding, the push moves the brick (dv_x/du = h / m); sticking, it does not.
    assert!(lin[10].b[(3, 0)] > 1e-3);
    assert!(lin[45].b[(3, 0)].abs() < 1e-12);
}

#[test]
fn the_linearisation_of_an_articulated_robot_in_flight_is_the_stepper_s_derivative() {
    // The Spring Flamingo in the air with its legs swinging under torques: no contact held,
    // the whole manipulator equation (mass matrix, Coriolis, gravity) differentiated.
    let m = builtin("flamingo").unwrap();
    let mut q0 = m.home();
    let z = m.coordinate("base_z").unwrap();
    q0[z] += 0.3;
    let v0: Vec<f64> = (0..m.dof())
        .map(|i| 0.3 * ((i as f64) * 1.7).sin())
        .collect();
    let u: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            (0..m.n_inputs())
                .map(|i| 2.0 * ((i + k) as f64).cos())
                .collect()
        })
        .collect();
    let r = simulate(
        &m,
        &q0,
        &v0,
        &InputSchedule::PerStep(u),
        0.01,
        3,
        &lcp::default_stepper(),
    )
    .unwrap();
    let p = plan_from_rollout(&m, &r, "flamingo flight (test)");
    let (ptr, _) = plan_trajectory(&m, &p, &ModeTolerances::default());
    assert!(ptr
        .contact_modes
        .iter()
        .flatten()
        .all(|c| *c == robots::ContactMode::Separated));
    let lin = linearize(&m, &p, &ptr.contact_modes, &ptr.limit_modes, 1, p.u.len()).unwrap();
    let (a, b) = stepper_jacobian(&m, &p, 1);
    assert_close("A in flight", &lin[1].a, &a, 1e-6);
    assert_close("B in flight", &lin[1].b, &b, 1e-6);
}

/// The position-error norm of the last knot of `q` against the plan's.
fn final_error(q: &[Vec<f64>], p: &Plan) -> f64 {
    let (a, b) = (q.last().unwrap(), p.q.last().unwrap());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn closed_loop_the_pushed_brick_returns_to_its_plan_from_a_wrong_start() {
    let (m, p) = brick_push(0.02);
    let (ptr, _) = plan_trajectory(&m, &p, &ModeTolerances::default());
    // Started 3 cm behind and slower than planned.
    let mut q0 = p.q[0].clone();
    q0[0] -= 0.03;
    let v0 = vec![-0.05, 0.0, 0.0];
    let input = ReplayInput {
        q0: &q0,
        v0: &v0,
        inputs: &p.u,
        clutch: &[],
        h: p.h,
        steps: &[],
    };
    for (engine, substeps) in [
        (
            std::sync::Arc::new(lcp::Lcp::default()) as std::sync::Arc<dyn Engine>,
            1,
        ),
        (
            std::sync::Arc::new(harness::engines::rapier::Rapier::default()),
            4,
        ),
    ] {
        let open = engine.replay(&m, &input, substeps).unwrap();
        let lqr = Tvlqr::new(
            &m,
            &p,
            &ptr.contact_modes,
            &ptr.limit_modes,
            &TvlqrSettings::default(),
            None,
            substeps,
        )
        .unwrap();
        let mut policy = lqr.policy();
        let closed = engine
            .replay_with(&m, &input, substeps, &mut policy)
            .unwrap();
        let (eo, ec) = (final_error(&open.q, &p), final_error(&closed.q, &p));
        assert!(
            eo > 0.03,
            "{}: open loop ends {eo:.3e} from the plan",
            engine.name()
        );
        assert!(
            ec < 0.1 * eo,
            "{}: closed loop ends {ec:.3e} from the plan, open loop {eo:.3e}",
            engine.name()
        );
        // The correction went through the push, within its limits.
        assert!(policy.feedback.iter().any(|f| *f > 0.1));
    }
}

#[test]
fn a_sticking_foot_under_a_rotating_leg_linearises_as_the_stepper_steps() {
    // The hopper on its foot, tipped by the hip torque and pushed by the leg: the foot sticks
    // while the leg rotates about it, so the sticking row's d(Jt v)/dq term is not zero.
    let mut m = builtin("hopper").unwrap();
    // Enough friction that the foot does not slip.
    m.contacts[0].mu = 3.0;
    let u: Vec<Vec<f64>> = (0..12).map(|_| vec![1.0, 8.0]).collect();
    let r = simulate(
        &m,
        &[0.0, 0.5, 0.0, 0.1, 0.5 / 0.1f64.cos()],
        &[0.0; 5],
        &InputSchedule::PerStep(u),
        0.01,
        12,
        &lcp::default_stepper(),
    )
    .unwrap();
    let p = plan_from_rollout(&m, &r, "hopper tipping (test)");
    let (ptr, _) = plan_trajectory(&m, &p, &ModeTolerances::default());
    let lin = linearize(&m, &p, &ptr.contact_modes, &ptr.limit_modes, 1, p.u.len()).unwrap();
    let theta = m.coordinate("theta").unwrap();
    let k = (0..p.u.len())
        .rev()
        .find(|&k| {
            ptr.contact_modes[k][0] == robots::ContactMode::Sticking
                && p.v[k + 1][theta].abs() > 0.05
        })
        .unwrap_or_else(|| {
            panic!(
                "no interval sticking with the leg rotating: {:?} {:?}",
                ptr.contact_modes, p.v
            )
        });
    let (a, b) = stepper_jacobian(&m, &p, k);
    assert_close(&format!("A of interval {k}"), &lin[k].a, &a, 1e-6);
    assert_close(&format!("B of interval {k}"), &lin[k].b, &b, 1e-6);
}
