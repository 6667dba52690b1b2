//! Bounds and tracking terms on inputs and contact forces (`[[bound]] input = ...`,
//! `[[cost.track]] input = ...` / `force = ...`), solved where the answer is known, and the
//! errors that name a bad table.

use optimizer::transcription::{plan, settings_for, Task, TaskError, Transcription};
use std::path::Path;

const BRICK: &str = r#"
model = "brick_pt"
knots = 30
joint_limits = "bounds"
effort_limits = false

[time]
h = 0.05

[initial]
q = [0.0, 0.0]
v = [0.0, 0.0]
"#;

fn solve(text: &str) -> optimizer::transcription::Plan {
    let lt = Task::parse(text, "terms.toml", Path::new(".")).expect("task");
    plan(&lt, &settings_for(&lt), None).expect("plan")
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
        "gravity = 0.0\n{BRICK}[cost]\ninput = 0.0\nfriction = 0.0\n\
         [[cost.track]]\ninput = \"push\"\ntarget = 1.0\nweight = 1.0\n"
    );
    let p = solve(&text);
    assert_eq!(p.status, "optimal", "{}", p.message);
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
    let goal = "[final]\nq = [1.0, 0.0]\nv = [0.0, 0.0]\n[cost]\ninput = 1.0\nfriction = 1e-4\n";
    let free = solve(&format!("{BRICK}{goal}"));
    assert_eq!(free.status, "optimal", "{}", free.message);
    let peak = free.u.iter().fold(0.0f64, |a, u| a.max(u[0]));
    let cap = 0.9 * peak;
    let capped = solve(&format!(
        "{BRICK}{goal}[[bound]]\ninput = \"push\"\nupper = {cap}\n"
    ));
    assert_eq!(capped.status, "optimal", "{}", capped.message);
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
        "{BRICK}[cost]\ninput = 0.0\nfriction = 0.0\n\
         [[cost.track]]\nforce = \"point\"\ntarget = 7.0\nweight = 3.0\n"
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
    let both = format!("{BRICK}[[bound]]\ncoordinate = \"x\"\ninput = \"push\"\nupper = 1.0\n");
    let e = parse_err(&both);
    assert!(e.contains("bound[0]") && e.contains("exactly one"), "{e}");
    let unknown = format!("{BRICK}[[bound]]\ninput = \"pull\"\nupper = 1.0\n");
    let e = parse_err(&unknown);
    assert!(
        e.contains("no actuator 'pull'") && e.contains("push"),
        "{e}"
    );
    let at_zero = format!("{BRICK}[[bound]]\ninput = \"push\"\nupper = 1.0\nknots = [0, 3]\n");
    assert!(parse_err(&at_zero).contains("knots 1..N-1"));
    let vel = format!(
        "{BRICK}[[cost.track]]\ninput = \"push\"\nvelocity = true\ntarget = 0.0\nweight = 1.0\n"
    );
    let e = parse_err(&vel);
    assert!(
        e.contains("cost.track[0]") && e.contains("'velocity'"),
        "{e}"
    );
    let none = format!("{BRICK}[[cost.track]]\ntarget = 0.0\nweight = 1.0\n");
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
