//! Bounds and tracking terms on inputs and contact forces (`[[bound]] input = ...`,
//! `[[cost.track]] input = ...` / `force = ...`), solved where the answer is known, and the
//! errors that name a bad table.

mod common;
use common::{brick_pt, plan_text, ONE_METRE_ON};
use optimizer::transcription::{Task, TaskError, Transcription};
use std::path::Path;

/// The point brick, 30 knots of 0.05 s from rest at the origin; `top` at the top level.
fn brick(top: &str) -> String {
    brick_pt(top, 30, "h = 0.05")
}

fn solve(text: &str) -> optimizer::transcription::Plan {
    plan_text(text, "terms.toml")
}

fn parse_err(text: &str) -> String {
    match Task::parse(text, "terms.toml", Path::new(".")) {
        Err(e @ TaskError::Invalid { .. }) => e.to_string(),
        Err(e) => panic!("expected an invalid key, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

/// Without gravity (so without friction) and with no goal, tracking `u = 1` alone is met
/// exactly: the push is 1 N throughout and backward Euler gives `v_k = k h / m`.
#[test]
fn a_tracked_input_is_met_exactly() {
    let text = format!(
        "{}[cost]\ninput = 0.0\nfriction = 0.0\n\
         [[cost.track]]\ninput = \"push\"\ntarget = 1.0\nweight = 1.0\n",
        brick("gravity = 0.0")
    );
    let p = solve(&text);
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    assert!(p.objective.abs() < 1e-10, "objective {}", p.objective);
    for (k, u) in p.u.iter().enumerate() {
        assert!((u[0] - 1.0).abs() < 1e-6, "u[{k}] = {}", u[0]);
    }
    for (k, v) in p.v.iter().enumerate() {
        assert!((v[0] - 0.05 * k as f64).abs() < 1e-6, "v[{k}] = {}", v[0]);
    }
}

/// The brick_pt benchmark push with its input bounded below the unconstrained peak: the bound
/// holds, binds, and costs effort.
#[test]
fn an_input_bound_holds_and_binds() {
    let goal = format!(
        "{}{ONE_METRE_ON}[cost]\ninput = 1.0\nfriction = 1e-4\n",
        brick("")
    );
    let free = solve(&goal);
    assert_eq!(free.status.as_str(), "optimal", "{}", free.message);
    let peak = free.u.iter().fold(0.0f64, |a, u| a.max(u[0]));
    let cap = 0.9 * peak;
    let capped = solve(&format!(
        "{goal}[[bound]]\ninput = \"push\"\nupper = {cap}\n"
    ));
    assert_eq!(capped.status.as_str(), "optimal", "{}", capped.message);
    let top = capped.u.iter().fold(f64::NEG_INFINITY, |a, u| a.max(u[0]));
    assert!(top <= cap + 1e-9, "u reaches {top} above the bound {cap}");
    assert!(
        top >= cap - 1e-6,
        "the bound does not bind: max u {top}, bound {cap}"
    );
    assert!(capped.objective > free.objective + 1e-6);
}

/// A tracked normal force is the force in newtons: the variable is scaled by `fscale`, so
/// the term is zero at the target and `weight` one newton away.
#[test]
fn a_tracked_force_is_in_newtons() {
    let text = format!(
        "{}[cost]\ninput = 0.0\nfriction = 0.0\n\
         [[cost.track]]\nforce = \"point\"\ntarget = 7.0\nweight = 3.0\n",
        brick("")
    );
    let lt = Task::parse(&text, "terms.toml", Path::new(".")).unwrap();
    let tr = Transcription::new(&lt).unwrap();
    let cost = tr
        .builder
        .costs
        .iter()
        .find(|c| c.binding.name == "track[0][5]")
        .expect("a track term at knot 5");
    let var = tr.knots[5].contact.unwrap().at(0).start;
    assert_eq!(cost.binding.vars, vec![var]);
    let mut x = vec![0.0; tr.builder.num_vars()];
    x[var] = 7.0 / tr.fscale;
    assert!(cost.binding.eval(&x)[0].abs() < 1e-12);
    x[var] = 8.0 / tr.fscale;
    assert!((cost.weight * cost.binding.eval(&x)[0] - 3.0).abs() < 1e-9);
}

#[test]
fn bad_bound_and_track_tables_are_errors_that_name_them() {
    let b = brick("");
    let both = format!("{b}[[bound]]\ncoordinate = \"x\"\ninput = \"push\"\nupper = 1.0\n");
    let e = parse_err(&both);
    assert!(e.contains("bound[0]") && e.contains("exactly one"), "{e}");
    let unknown = format!("{b}[[bound]]\ninput = \"pull\"\nupper = 1.0\n");
    let e = parse_err(&unknown);
    assert!(
        e.contains("no actuator 'pull'") && e.contains("push"),
        "{e}"
    );
    let at_zero = format!("{b}[[bound]]\ninput = \"push\"\nupper = 1.0\nknots = [0, 3]\n");
    assert!(parse_err(&at_zero).contains("knots 1..N-1"));
    let vel = format!(
        "{b}[[cost.track]]\ninput = \"push\"\nvelocity = true\ntarget = 0.0\nweight = 1.0\n"
    );
    let e = parse_err(&vel);
    assert!(
        e.contains("cost.track[0]") && e.contains("'velocity'"),
        "{e}"
    );
    let none = format!("{b}[[cost.track]]\ntarget = 0.0\nweight = 1.0\n");
    assert!(parse_err(&none).contains("exactly one"));
}

/// An input bound is intersected with the model's effort limit (the finger's 2 N m), only at
/// its knots and on its actuator; bounds that leave nothing are an error naming the table.
#[test]
fn input_bounds_meet_the_effort_limit() {
    let task = |bound: &str| {
        format!("model = \"finger\"\nknots = 6\n[time]\nh = 0.02\n[[bound]]\ninput = \"proximal\"\n{bound}knots = [2, 3]\n")
    };
    let lt = Task::parse(&task("lower = 0.5\n"), "terms.toml", Path::new(".")).unwrap();
    assert!(lt.task.effort_limits.unwrap_or(true));
    let tr = Transcription::new(&lt).unwrap();
    let (xl, xu) = tr.builder.bounds();
    let ub = |k: usize, a: usize| {
        let j = tr.knots[k].u.unwrap().at(a).start;
        (xl[j], xu[j])
    };
    assert_eq!(ub(2, 0), (0.5, 2.0));
    assert_eq!(ub(3, 0), (0.5, 2.0));
    assert_eq!(ub(1, 0), (-2.0, 2.0));
    assert_eq!(ub(4, 0), (-2.0, 2.0));
    assert_eq!(ub(2, 1), (-2.0, 2.0), "the distal input is not bounded");
    let lt = Task::parse(&task("lower = 3.0\n"), "terms.toml", Path::new(".")).unwrap();
    match Transcription::new(&lt) {
        Err(e) => {
            let e = e.to_string();
            assert!(e.contains("bound[0]") && e.contains("empty"), "{e}");
        }
        Ok(_) => panic!("a lower bound above the effort limit must be an error"),
    }
}

/// A foot-placement region (`[[region]]`) on the block's left corner at one knot, ahead of
/// where the benchmark push has it: the corner, recomputed from q by hand
/// (`x + p_x cos(theta) - p_z sin(theta)`, p = (-0.2, -0.1), docs/benchmarks.md), lands on the
/// region's near edge, and the detour costs effort.
#[test]
fn a_placement_region_moves_the_corner_into_it() {
    let block = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_blk.toml"),
    )
    .unwrap();
    let free = solve(&block);
    let corner = |q: &[f64]| q[0] - 0.2 * q[2].cos() + 0.1 * q[2].sin();
    assert!(
        corner(&free.q[10]) < 0.6,
        "the benchmark push is already there"
    );
    let region = "[[region]]\ncontact = \"left_corner\"\nx = [0.6, 0.7]\nknots = [10, 10]\n\n";
    let p = solve(&block.replace("[cost]", &format!("{region}[cost]")));
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    let c = corner(&p.q[10]);
    assert!((c - 0.6).abs() < 1e-7, "the corner at knot 10 is at {c}");
    assert!(p.objective > free.objective + 1.0);
}
