//! The shipped task files: they load, name valid coordinates and contacts, and their states
//! are physically consistent with the models (nothing penetrates; the grasp touches); bad
//! values and conflicting states are errors naming the key.

use optimizer::transcription::{settings_for, Task, Transcription};
use std::path::Path;

fn task_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../robots/tasks")
        .join(name)
}

/// Every task file in robots/tasks/ (sorted).
fn shipped_tasks() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(task_path(""))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml") && n != "Cargo.toml")
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_task_loads_and_transcribes() {
    let tasks = shipped_tasks();
    for t in [
        "brick_pt.toml",
        "hopper.toml",
        "gripper_lift.toml",
        "clutch_bounce.toml",
    ] {
        assert!(tasks.iter().any(|n| n == t), "{t} missing from {tasks:?}");
    }
    for name in &tasks {
        let lt = Task::load(&task_path(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut tr = Transcription::new(&lt).unwrap_or_else(|e| panic!("{name}: {e}"));
        tr.set_interpolated_guess(&lt).unwrap();
        let n = lt.model.dof();
        let (nu, nc) = (lt.model.n_inputs(), lt.model.n_contacts());
        let nl = if tr.limits_as_complementarity {
            lt.model.n_limits()
        } else {
            0
        };
        let per_knot = 2 * n + nu + 4 * nc + nl;
        let power = if lt.task.cost.transport.is_some() {
            2 * nu
        } else {
            0
        };
        let expect = lt.task.knots * (2 * n + lt.model.clutches.len())
            + (lt.task.knots - 1) * (per_knot - 2 * n + power)
            + tr.h_var.map_or(0, |h| h.len);
        assert_eq!(tr.builder.num_vars(), expect, "{name}: variable count");
    }
}

#[test]
fn the_benchmark_tasks_are_the_benchmark_problems() {
    let b = Task::load(&task_path("brick_pt.toml")).unwrap();
    assert_eq!(
        (b.task.knots, b.task.time.h, b.model.dof()),
        (30, Some(0.05), 2)
    );
    let h = Task::load(&task_path("hopper.toml")).unwrap();
    assert_eq!((h.task.knots, h.task.time.h), (40, Some(0.05)));
    assert_eq!(h.task.clearances[0].knots, [18, 22]);
    assert_eq!(h.task.clearances[0].min, 0.05);
    assert_eq!(h.task.joint_limits.as_deref(), Some("bounds"));
}

/// The grasp and the final state both hold the ball between the three finger points. The
/// waypoint is a hard constraint, so a touch off by more than the solver's 1e-6 tolerance makes
/// the task infeasible (a grasp rounded to 5 decimals left a fingertip 3.3e-6 m in the ball).
#[test]
fn the_gripper_grasp_and_final_state_touch_the_ball_with_three_fingers() {
    let lt = Task::load(&task_path("gripper_lift.toml")).unwrap();
    let m = &lt.model;
    let wp = &lt.task.waypoints[0];
    let full = |s: Vec<Option<f64>>| -> Vec<f64> {
        s.iter()
            .zip(m.home())
            .map(|(a, h)| a.unwrap_or(h))
            .collect()
    };
    let grasp = full(lt.resolve_state("waypoint[0].q", &wp.q).unwrap());
    let lifted = full(lt.resolve_state("final.q", &lt.task.goal.q).unwrap());
    let mut ws = robots::Workspace::<f64>::new(m);
    for (what, q) in [("grasp", &grasp), ("final state", &lifted)] {
        ws.update(m, q);
        for c in ["right_mid_ball", "right_tip_ball", "left_tip_ball"] {
            let i = m.contacts.iter().position(|x| x.name == c).unwrap();
            let phi = m.contact_frame(&ws, i).phi;
            assert!(phi.abs() < 1e-9, "{c}: phi = {phi:e} at the {what}");
        }
    }
    // Lifted by 0.5 m with the same finger joints: the same grasp, carried.
    assert_eq!(lifted[6] - grasp[6], 0.5);
    assert_eq!(&lifted[2..5], &grasp[2..5]);
    let mut ws = robots::Workspace::<f64>::new(m);
    // At the start the fingers are clear of the ball and the ground; the ball rests.
    let q0: Vec<f64> = lt
        .resolve_state("initial.q", &lt.task.initial.q)
        .unwrap()
        .iter()
        .map(|a| a.unwrap())
        .collect();
    ws.update(m, &q0);
    for (i, c) in m.contacts.iter().enumerate() {
        let phi = m.contact_frame(&ws, i).phi;
        if c.name == "ball_ground" {
            assert!(
                phi.abs() < 1e-12,
                "the ball does not rest on the ground: {phi}"
            );
        } else {
            assert!(phi > 0.05, "{}: phi = {phi} at the start", c.name);
        }
    }
}

#[test]
fn a_bad_task_names_the_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
    let good = std::fs::read_to_string(task_path("hopper.toml")).unwrap();
    let cases = [
        (
            good.replace("knots = 40", "knots = 40\nkonts = 3"),
            "unknown field `konts`",
        ),
        (
            good.replace("contact = \"foot\"", "contact = \"toe\""),
            "clearance[0]: the model has no contact 'toe'",
        ),
        (
            good.replace("knots = [18, 22]", "knots = [18, 52]"),
            "clearance[0]: knots [18, 52]",
        ),
        (
            good.replace("h = 0.05", "h = -0.05"),
            "time.h: -0.05 is not a positive step",
        ),
        (
            good.replace("q = [0.0, 0.5, 0.0, 0.0, 0.5]", "q = [0.0, 0.5]"),
            "initial.q: has 2 values",
        ),
        (
            good.replace("model = \"hopper\"", "model = \"kangaroo\""),
            "kangaroo",
        ),
        (
            good.replace("[solver]", "[solver]\nhessian = \"magic\""),
            // The line (`hessian = "magic"`), the value and the values allowed.
            "unknown variant `magic`, expected `exact` or `bfgs`",
        ),
        // toml alone would read the first two values of a longer array and drop the rest.
        (
            good.replace("knots = [18, 22]", "knots = [18, 22, 30]"),
            "expected an array of 2 values, found 3",
        ),
        (
            good.replace("h = 0.05", "duration = [1.0, 2.0, 9.0]"),
            "expected an array of 2 values, found 3",
        ),
        // A coordinate in two mirror pairs would make eq. 39's map no permutation.
        (
            good.replace(
                "[time]",
                "[periodic]\nmirror = [[\"x\", \"z\"], [\"z\", \"theta\"]]\n\n[time]",
            ),
            "periodic: the mirror pair (z, theta) repeats a coordinate",
        ),
        (
            good.replace("[time]", "[periodic]\nfree = [\"nose\"]\n\n[time]"),
            "periodic: no coordinate 'nose'",
        ),
    ];
    for (text, want) in cases {
        let e = Task::parse(&text, "bad.toml", &dir)
            .map(|_| ())
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "'{e}' does not say '{want}'");
        assert!(e.starts_with("bad.toml"), "'{e}' does not name the file");
    }
}

/// The format reference in docs/tasks.md (its first TOML block) uses only keys the task
/// format has, with values of their types: it deserializes as a `Task` (unknown keys are
/// errors), so the documentation cannot drift from the parser.
#[test]
fn the_documented_task_format_parses() {
    let doc =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/tasks.md"))
            .unwrap();
    let start = doc.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    let t: Task = toml::from_str(block).unwrap_or_else(|e| panic!("docs/tasks.md: {e}"));
    assert_eq!((t.model.as_str(), t.knots), ("hopper", 40));
    assert!(t.periodic.is_some() && !t.regions.is_empty() && t.cost.transport.is_some());
    assert_eq!(t.cost.track.len(), 1);
    assert!(t.mu.is_some() && t.guess.perturb.is_some());
}

/// The README's "Writing a task" example is a whole task: it loads and transcribes.
#[test]
fn the_readme_task_example_loads() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let doc = std::fs::read_to_string(root.join("README.md")).unwrap();
    let section = &doc[doc.find("## Writing a task").expect("the section")..];
    let start = section.find("```toml\n").expect("a toml block") + "```toml\n".len();
    let block = &section[start..start + section[start..].find("```").unwrap()];
    let lt = Task::parse(block, "README.md", &root.join("robots/tasks"))
        .unwrap_or_else(|e| panic!("README.md: {e}"));
    Transcription::new(&lt).unwrap_or_else(|e| panic!("README.md: {e}"));
}

#[test]
fn bad_numbers_and_conflicting_states_name_the_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
    let good = std::fs::read_to_string(task_path("brick_pt.toml")).unwrap();
    let with = |from: &str, to: &str| {
        assert!(good.contains(from), "brick_pt.toml has no '{from}'");
        good.replacen(from, to, 1)
    };
    let plus = |table: &str| format!("{good}\n{table}\n");
    let cases = [
        (
            with("input = 1.0", "input = nan"),
            "cost.input: NaN is not a finite weight",
        ),
        (
            with("friction = 1e-4", "friction = -1.0"),
            "cost.friction: -1",
        ),
        (
            with("[solver]", "[solver]\ntolerance = inf"),
            "solver.tolerance: inf",
        ),
        (
            with("[solver]", "[solver]\ntime_limit = nan"),
            "solver.time_limit: NaN",
        ),
        (
            with("h = 0.05", "duration = [0.5, 3.0]\nduration_guess = 4.0"),
            "time.duration_guess: 4 is not within",
        ),
        (
            with("velocities = \"zero\"", "velocities = \"foo\""),
            "guess.velocities: 'foo'",
        ),
        (
            with(
                "kind = \"interpolate\"",
                "kind = \"interpolate\"\nfile = \"x.json\"",
            ),
            "guess.file: a file is given",
        ),
        (
            with("knots = 30", "knots = 1000000"),
            "knots: 1000000 knots; at most",
        ),
        (
            plus("[[waypoint]]\nknot = 0\nq = { x = 0.1 }"),
            "waypoint[0].q: 'x' = 0.1 at knot 0 is outside [0, 0]",
        ),
        (
            plus(
                "[[waypoint]]\nknot = 3\nq = { x = 0.1 }\n[[waypoint]]\nknot = 3\nq = { x = 0.2 }",
            ),
            "waypoint[1].q: 'x' = 0.2 at knot 3 is outside [0.1, 0.1]",
        ),
        (
            plus("[[bound]]\ncoordinate = \"x\"\nlower = 0.5\nupper = 1.0\nknots = [0, 0]"),
            "initial.q: 'x' = 0 at knot 0 is outside [0.5, 1]",
        ),
        (
            with("knots = 30", "knots = 30\ngravity = 0.0").replace(
                "input = 1.0",
                "input = 1.0\ntransport = { weight = 1.0, distance = 1.0 }",
            ),
            "cost.transport: the cost of transport divides by m g d",
        ),
        (
            plus("[[force]]\ncontact = \"point\"\nmin = 2.0\nmax = 1.0\nknots = [1, 5]"),
            "force[0]: min 2 > max 1",
        ),
        (
            plus("[[cost.track]]\ncoordinate = \"x\"\ntarget = 0.5\nweight = -1.0"),
            "cost.track[0].weight: -1",
        ),
    ];
    for (text, want) in cases {
        let e = Task::parse(&text, "bad.toml", &dir)
            .and_then(|lt| Transcription::new(&lt).map(|_| ()))
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "'{e}' does not say '{want}'");
        assert!(e.starts_with("bad.toml"), "'{e}' does not name the file");
    }
}

/// Without `initial.q` the start is free, but not inside the ground: knot 0 has no impulses,
/// so its `phi >= 0` is a constraint of its own (without it the brick started 8.6 cm deep
/// and the first step pushed it out).
#[test]
fn a_free_start_stays_outside_the_surfaces() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks");
    let text = "model = \"brick_pt\"\nknots = 8\njoint_limits = \"bounds\"\n\
                effort_limits = false\n[time]\nh = 0.05\n";
    let lt = Task::parse(text, "free_start.toml", &dir).unwrap();
    let p = optimizer::transcription::plan(&lt, &settings_for(&lt), None).unwrap();
    assert_eq!(p.status.as_str(), "optimal", "{}", p.message);
    assert!(p.q[0][1] >= -1e-9, "the start is {} m deep", -p.q[0][1]);
    assert!(
        p.residuals.penetration <= 1e-6,
        "{}",
        p.residuals.penetration
    );
}

/// `[guess.perturb]`: the same seed gives the same guess; the offsets stay within the scale
/// (and the bounds), move every interior knot and leave the first and last knots alone.
#[test]
fn a_perturbed_guess_is_seeded_bounded_and_keeps_the_boundary_knots() {
    let good = std::fs::read_to_string(task_path("brick_blk.toml")).unwrap();
    let dir = task_path("");
    let guess = |extra: &str| {
        let text = good.replace("[guess]\n", &format!("[guess]\n{extra}\n"));
        let lt = Task::parse(&text, "brick_blk.toml", &dir).unwrap();
        let tr = Transcription::with_guess(&lt).unwrap();
        let x = tr.builder.initial_guess().to_vec();
        let (lo, hi) = (
            tr.builder.bounds().0.to_vec(),
            tr.builder.bounds().1.to_vec(),
        );
        (tr.knots, x, lo, hi)
    };
    let (knots, x0, _, _) = guess("");
    let (_, xa, lo, hi) = guess("perturb = { seed = 3, q = 0.1, v = 0.2 }");
    let (_, xb, _, _) = guess("perturb = { seed = 3, q = 0.1, v = 0.2 }");
    let (_, xc, _, _) = guess("perturb = { seed = 4, q = 0.1, v = 0.2 }");
    assert_eq!(xa, xb, "the same seed, the same guess");
    assert_ne!(xa, xc, "another seed, another guess");
    let last = knots.len() - 1;
    for (k, kv) in knots.iter().enumerate() {
        for (block, scale) in [(kv.q, 0.1), (kv.v, 0.2)] {
            for j in block.range() {
                let d = xa[j] - x0[j];
                if k == 0 || k == last {
                    assert_eq!(d, 0.0, "knot {k} moved");
                } else {
                    assert!(
                        d.abs() <= scale + 1e-15,
                        "knot {k}: offset {d} beyond {scale}"
                    );
                    assert!(
                        xa[j] >= lo[j] && xa[j] <= hi[j],
                        "knot {k}: outside the bounds"
                    );
                }
            }
        }
        if k > 0 && k < last {
            assert!(
                kv.q.range().any(|j| xa[j] != x0[j]),
                "knot {k} was not perturbed"
            );
        }
    }
    // The offsets are spread over the range, not a constant shift: their mean is near 0.
    let offs: Vec<f64> = (1..last)
        .flat_map(|k| knots[k].q.range())
        .map(|j| xa[j] - x0[j])
        .collect();
    let mean = offs.iter().sum::<f64>() / offs.len() as f64;
    assert!(mean.abs() < 0.03, "mean offset {mean}");
    let err = Task::parse(
        &good.replace("[guess]\n", "[guess]\nperturb = { seed = 1, q = -1.0 }\n"),
        "brick_blk.toml",
        &dir,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("guess.perturb.q"), "{err}");
}

/// `mu` overrides every contact's friction coefficient; a negative one names the key.
#[test]
fn the_task_mu_overrides_every_contact() {
    let good = std::fs::read_to_string(task_path("brick_blk.toml")).unwrap();
    let dir = task_path("");
    let text = good.replace("knots = 30\n", "knots = 30\nmu = 0.25\n");
    let lt = Task::parse(&text, "brick_blk.toml", &dir).unwrap();
    assert!(lt.model.contacts.len() >= 2 && lt.model.contacts.iter().all(|c| c.mu == 0.25));
    let bad = good.replace("knots = 30\n", "knots = 30\nmu = -1.0\n");
    let err = Task::parse(&bad, "brick_blk.toml", &dir)
        .unwrap_err()
        .to_string();
    assert!(err.contains("brick_blk.toml: mu:"), "{err}");
}

/// `[terrain]` replaces the model's; a profile whose x decreases names the key and the point.
#[test]
fn the_task_terrain_overrides_the_models() {
    let good = std::fs::read_to_string(task_path("brick_blk.toml")).unwrap();
    let dir = task_path("");
    let step = "[terrain]\ntype = \"profile\"\npoints = [[-1.0, 0.0], [2.0, 0.0], [2.0, 0.3]]\n";
    let lt = Task::parse(&format!("{good}{step}"), "brick_blk.toml", &dir).unwrap();
    assert_eq!(
        lt.model.terrain,
        robots::Terrain::Profile {
            points: vec![[-1.0, 0.0], [2.0, 0.0], [2.0, 0.3]]
        }
    );
    let bad = "[terrain]\ntype = \"profile\"\npoints = [[1.0, 0.0], [0.0, 0.0]]\n";
    let err = Task::parse(&format!("{good}{bad}"), "brick_blk.toml", &dir)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("brick_blk.toml: terrain: points[1] has x = 0"),
        "{err}"
    );
    let odd = "[terrain]\ntype = \"hills\"\n";
    assert!(Task::parse(&format!("{good}{odd}"), "brick_blk.toml", &dir).is_err());
}
