//! The IPOPT binding (feature `ipopt`): `cargo test --release -p optimizer --features ipopt
//! --test ipopt`. IPOPT is driven through the same `Nlp` callbacks as our SQP, so a wrong
//! index, sign or Hessian triangle in the binding shows up as a wrong optimum here.
#![cfg(feature = "ipopt")]

use optimizer::ipopt::{solve_ipopt, solve_mpcc_ipopt, IpoptSettings, IpoptStatus};
use optimizer::nlp::Nlp;
use optimizer::problems::{hs, macmpec, TestProblem};
use optimizer::Reformulation;

fn ipopt_on(p: &TestProblem) -> optimizer::ipopt::IpoptResult {
    let prog = p.builder.build(Reformulation::Slack);
    solve_ipopt(&prog, None, None, &IpoptSettings::default()).expect("IPOPT accepts the problem")
}

/// Published optima of HS problems with nonlinear constraints and a non-diagonal Hessian.
#[test]
fn hock_schittkowski_optima() {
    for p in [
        hs::hs071(),
        hs::hs076(),
        hs::hs100(),
        hs::hs043(),
        hs::hs080(),
    ] {
        let r = ipopt_on(&p);
        assert_eq!(r.status, IpoptStatus::SolveSucceeded, "{}", p.name);
        let f = p.eval_objective(&r.x);
        assert!(
            (f - p.fstar).abs() <= 1e-6 * p.fstar.abs().max(1.0),
            "{}: f = {f}, published {}",
            p.name,
            p.fstar
        );
        assert!(p.eval_violation(&r.x) <= 1e-6, "{}", p.name);
    }
}

/// IPOPT's multipliers satisfy our KKT conditions, recomputed from the `Nlp`:
/// grad f + J' lambda - z_L + z_U = 0 (the sign convention of `Nlp`).
#[test]
fn multipliers_follow_the_nlp_convention() {
    let p = hs::hs071();
    let prog = p.builder.build(Reformulation::Slack);
    let r = solve_ipopt(&prog, None, None, &IpoptSettings::default()).unwrap();
    let (n, m) = (prog.n(), prog.m());
    let mut g = vec![0.0; n];
    prog.gradient(&r.x, &mut g);
    let jac = prog.jacobian_structure().to_vec();
    let mut vals = vec![0.0; jac.len()];
    prog.jacobian_values(&r.x, &mut vals);
    for (&(i, j), v) in jac.iter().zip(&vals) {
        g[j] += v * r.lambda[i];
    }
    for (j, gj) in g.iter_mut().enumerate() {
        *gj += r.z_upper[j] - r.z_lower[j];
    }
    let worst = g.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(worst <= 1e-6, "stationarity residual {worst:e} (m = {m})");
}

/// MPECs through the slack form and a warm-started eps schedule reach their published
/// optima (bard1: f* = 17, gauvin: f* = 20). Not every MPEC does: scale4 ends at f = 1.96
/// instead of 1, others with a pair at 1e-3 (`ipopt_bench table`).
#[test]
fn mpec_through_the_schedule() {
    for p in [macmpec::bard1(), macmpec::gauvin()] {
        let r = solve_mpcc_ipopt(
            &p.builder,
            Reformulation::Slack,
            &[1e-2, 1e-4, 1e-6, 1e-8],
            &IpoptSettings::default(),
        )
        .unwrap();
        assert!(r.status.converged(), "{}: {:?}", p.name, r.status);
        assert_eq!(r.stages.len(), 4);
        assert!(
            r.complementarity <= 1e-3,
            "{}: {}",
            p.name,
            r.complementarity
        );
        assert!(
            (r.objective - p.fstar).abs() <= 1e-3 * p.fstar.abs().max(1.0),
            "{}: f = {}, published {}",
            p.name,
            r.objective,
            p.fstar
        );
    }
}

/// A wrong starting-point length is a typed error, not undefined behaviour.
#[test]
fn wrong_start_length_is_an_error() {
    let p = hs::hs071();
    let prog = p.builder.build(Reformulation::Slack);
    let e = solve_ipopt(&prog, Some(&[1.0, 2.0]), None, &IpoptSettings::default()).unwrap_err();
    assert!(e.to_string().contains("length 2"), "{e}");
}
