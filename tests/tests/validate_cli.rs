//! End-to-end tests of `ctopt validate`, `ctopt run` and `ctopt regress` with the release
//! binary. Plans are made without the optimizer: `ctopt simulate` rolls out a known push of
//! the brick in the LCP stepper and the rollout is packaged as a plan.json.

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Output;

fn run(args: &[&str], cwd: &Path) -> Output {
    e2e::ctopt()
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("run ctopt")
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A plan.json from a `ctopt simulate` rollout of the brick pushed with `force` N for 0.5 s.
fn brick_plan(dir: &Path, name: &str, scale: f64) -> PathBuf {
    let traj = dir.join("traj.json");
    let u: Vec<Vec<f64>> = (0..50)
        .map(|k| vec![if k < 25 { 8.0 } else { 0.0 }])
        .collect();
    std::fs::write(dir.join("u.json"), json!({ "u": u }).to_string()).unwrap();
    let o = run(
        &[
            "simulate",
            "brick",
            "--set",
            "base_z=0.1",
            "--input",
            "u.json",
            "--dt",
            "0.02",
            "--duration",
            "1",
            "--out",
            "traj.json",
        ],
        dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&traj).unwrap()).unwrap();
    let n = r["u"].as_array().unwrap().len();
    let lambda: Vec<Value> = (0..n)
        .map(|k| {
            json!((0..2)
                .map(|c| json!([r["lambda_n"][k][c], r["lambda_t"][k][c]]))
                .collect::<Vec<_>>())
        })
        .collect();
    let u: Vec<Value> = r["u"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| {
            json!(row
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() * scale)
                .collect::<Vec<_>>())
        })
        .collect();
    let plan = json!({
        "task": "brick push (e2e)", "model": "brick", "status": "optimal", "message": "", "solver": "simulator",
        "objective": 0.0, "iterations": 0, "solve_time_s": 0.0, "qp_time_s": 0.0, "eval_time_s": 0.0,
        "h": r["h"], "t": r["t"], "coordinates": ["base_x", "base_z", "base_pitch"], "contacts": ["left_corner", "right_corner"],
        "q": r["q"], "v": r["v"], "u": u, "lambda": lambda, "lambda_l": vec![json!([]); n], "gamma": vec![json!([0.0, 0.0]); n],
        "modes": r["modes"],
        "residuals": {"dynamics": 0.0, "complementarity": 0.0, "complementarity_min": 0.0, "penetration": 0.0, "friction_cone": 0.0, "joint_limits": 0.0},
        "log": [{"iter": 0, "objective": 0.0}],
    });
    let p = dir.join(name);
    std::fs::write(&p, serde_json::to_string_pretty(&plan).unwrap()).unwrap();
    p
}

#[test]
fn validate_a_stepper_plan_passes_and_writes_json_and_mcap() {
    let dir = e2e::temp_dir("validate-good");
    brick_plan(&dir, "plan.json", 1.0);
    let o = run(&["validate", "plan.json", "--out", "v"], &dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines().any(|l| l.starts_with("lcp: PASS drift max ")),
        "{out}"
    );
    assert!(out.lines().any(|l| l.starts_with("rapier: PASS")), "{out}");
    let v: Value = read_json(&dir.join("v/validation.json"));
    assert_eq!(v["pass"], true);
    assert_eq!(v["engines"][0]["engine"], "lcp");
    assert_eq!(v["engines"][0]["modes"]["edit_distance"], 0);
    // The stepper reproduces its own rollout (up to the JSON round trip of the numbers).
    assert!(
        v["engines"][0]["drift"]["position"]["max"]
            .as_f64()
            .unwrap()
            < 1e-9,
        "{}",
        v["engines"][0]["drift"]
    );
    assert_eq!(v["plan"]["mode_runs"][0][1][0][0], "sliding+");
    let mcap = std::fs::read(dir.join("v/validation.mcap")).unwrap();
    assert_eq!(&mcap[..8], b"\x89MCAP0\r\n");
    assert_eq!(&mcap[mcap.len() - 8..], b"\x89MCAP0\r\n");
    // No temporary files left behind.
    let names: Vec<String> = std::fs::read_dir(dir.join("v"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
    for f in ["validation_filmstrip.svg", "validation_animation.svg"] {
        assert!(names.iter().any(|n| n == f), "{f} written: {names:?}");
    }
    // Engine selection and default output folder (the plan's).
    let o = run(
        &[
            "validate",
            "plan.json",
            "--engines",
            "lcp",
            "--substeps",
            "2",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("rapier"));
    assert!(dir.join("validation.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn validate_a_corrupted_plan_exits_1_with_large_drift() {
    let dir = e2e::temp_dir("validate-bad");
    brick_plan(&dir, "bad.json", 3.0);
    let o = run(&["validate", "bad.json", "--out", "v"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.lines()
            .any(|l| l.starts_with("lcp: FAIL") && l.contains("[failed: drift")),
        "{out}"
    );
    let v: Value = read_json(&dir.join("v/validation.json"));
    assert_eq!(v["pass"], false);
    assert!(
        v["engines"][0]["drift"]["position"]["max"]
            .as_f64()
            .unwrap()
            > 1.0
    );
    // A looser threshold lets it pass: the thresholds are flags.
    let o = run(
        &[
            "validate",
            "bad.json",
            "--out",
            "v",
            "--engines",
            "lcp",
            "--drift-threshold",
            "100",
            "--min-mode-agreement",
            "0",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn validate_bad_input_exits_2_naming_the_file() {
    let dir = e2e::temp_dir("validate-input");
    let o = run(&["validate", "missing.json"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("missing.json"),
        "{}",
        text(&o)
    );
    std::fs::write(dir.join("garbage.json"), "{not json").unwrap();
    let o = run(&["validate", "garbage.json"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("garbage.json: not JSON"),
        "{}",
        text(&o)
    );
    let p = brick_plan(&dir, "plan.json", 1.0);
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    v["u"].as_array_mut().unwrap().pop();
    std::fs::write(dir.join("short.json"), v.to_string()).unwrap();
    let o = run(&["validate", "short.json"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("short.json: u has 49 rows"),
        "{}",
        text(&o)
    );
    // Steps: each positive and agreeing with the times; times increasing; a null (a failed
    // solve's NaN) named by its line.
    let h = v["h"].as_f64().unwrap();
    let n = v["q"].as_array().unwrap().len();
    let steps = |f: &dyn Fn(usize) -> f64| Value::from((0..n - 1).map(f).collect::<Vec<f64>>());
    let p0: Value = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    // (file name, how the plan is corrupted, what the error says)
    type Case<'a> = (&'a str, Box<dyn Fn(&mut Value) + 'a>, &'a str);
    let cases: [Case; 4] = [
        (
            "negative.json",
            Box::new(|v: &mut Value| v["dt"] = steps(&|k| if k == 3 { -h } else { h })),
            "dt[3] = -0.",
        ),
        (
            "per_step.json",
            Box::new(|v: &mut Value| {
                v["dt"] = steps(&|k| if k % 2 == 0 { 0.5 * h } else { 1.5 * h })
            }),
            "but the interval lasts 0.01 (dt)",
        ),
        (
            "t_back.json",
            Box::new(|v: &mut Value| v["t"][2] = Value::from(-1.0)),
            "t[2] = -1 does not increase",
        ),
        (
            "null_h.json",
            Box::new(|v: &mut Value| v["h"] = Value::Null),
            "(at `\"h\": null",
        ),
    ];
    for (name, edit, want) in cases {
        let mut v = p0.clone();
        edit(&mut v);
        std::fs::write(dir.join(name), serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let o = run(&["validate", name], &dir);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(name) && err.contains(want), "{name}: {err}");
    }
    let o = run(&["validate", "plan.json", "--engines", "bullet"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A suite whose task gets 1 SQP iteration per solve: planning is real but quick, ends short
/// of optimal, and must be reported as a lost-feasibility regression (exit 1).
#[test]
fn regress_reports_infeasible_tasks_and_writes_baselines() {
    let dir = e2e::temp_dir("regress");
    let task = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_pt.toml"),
    )
    .unwrap();
    let task = task.replace("max_iterations = 100", "max_iterations = 1");
    std::fs::write(dir.join("pt.toml"), task).unwrap();
    std::fs::write(dir.join("suite.toml"), "baselines = \"baselines\"\n[defaults]\nengines = [\"lcp\"]\n[[task]]\nname = \"pt\"\nfile = \"pt.toml\"\n").unwrap();
    let o = run(&["regress", "suite.toml", "--out", "r"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let md = std::fs::read_to_string(dir.join("r/report.md")).unwrap();
    assert!(
        md.contains("| pt | **FAIL** |")
            && md.contains("| feasible | **FAIL** |")
            && md.contains("| baseline | **FAIL** |"),
        "{md}"
    );
    assert!(dir.join("r/pt/plan.json").exists() && dir.join("r/pt/validation.mcap").exists());
    let o = run(
        &["regress", "suite.toml", "--out", "r", "--update-baseline"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let b: Value = read_json(&dir.join("baselines/pt.json"));
    // One iteration per solve: either a solve stops at the limit, or a piece is optimal but
    // its flipped re-solve stops there (acceptable); never optimal.
    assert!(
        b["status"] == "iteration_limit" || b["status"] == "acceptable",
        "{b}"
    );
    assert!(b["iterations"].as_u64().unwrap() <= 20, "{b}");
    let o = run(&["regress", "suite.toml", "--out", "r"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let md = std::fs::read_to_string(dir.join("r/report.md")).unwrap();
    assert!(
        md.contains("| objective | pass |") && !md.contains("| baseline | **FAIL**"),
        "{md}"
    );
    // A bad suite is bad input.
    std::fs::write(dir.join("bad.toml"), "[[task]]\nname = \"x\"\n").unwrap();
    let o = run(&["regress", "bad.toml"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("bad.toml"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The cost of transport two ways: `ctopt plan` minimising eq. 37 on the point brick (its
/// objective, from the power slacks of the transcription) and `ctopt validate`'s energetics
/// (recomputed from u, v and the displacement by the harness): the same number, and the LCP
/// replay of that plan passes.
#[test]
fn validate_recomputes_the_planned_cost_of_transport() {
    let dir = e2e::temp_dir("validate-cot");
    let task = e2e::robots_file("tasks/brick_pt.toml")
        .replace(
            "input = 1.0\nfriction = 1e-4",
            "input = 0.0\nfriction = 0.0\ntransport = { weight = 1.0, distance = 1.0 }",
        )
        .replace("velocities = \"zero\"", "velocities = \"differences\"");
    assert!(
        task.contains("transport"),
        "the brick task's cost table changed"
    );
    std::fs::write(dir.join("cot.toml"), task).unwrap();
    let p = e2e::plan_ok(&dir.join("cot.toml"), &dir.join("p"), &[]);
    let objective = p["objective"].as_f64().unwrap();
    let o = run(
        &["validate", "p/plan.json", "--engines", "lcp", "--out", "v"],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: Value = read_json(&dir.join("v/validation.json"));
    let e = &v["plan"]["energetics"];
    assert!((e["displacement"].as_f64().unwrap() - 1.0).abs() < 1e-9);
    let cot = e["cost_of_transport"].as_f64().unwrap();
    assert!(
        (cot - objective).abs() <= 1e-9 * objective,
        "validate {cot} against the plan's {objective}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--periods K` on a periodic plan: the point brick's least-cost-of-transport periodic slide
/// (x free, a stride of 0.5 m: the optimum is a steady slide) replayed over three periods in
/// the LCP stepper. The repeated plan still satisfies the dynamics (recomputed over all 58
/// knots), the replay stays on it in every period and ends 1.5 m on; a plan without
/// `[periodic]` is refused with exit code 2.
#[test]
fn validate_replays_several_periods_of_a_periodic_plan() {
    let dir = e2e::temp_dir("validate-periods");
    let task = e2e::PERIODIC_SLIDE;
    std::fs::write(dir.join("slide.toml"), task).unwrap();
    let p = e2e::plan_ok(&dir.join("slide.toml"), &dir.join("p"), &[]);
    assert_eq!(p["periodic"]["free"], json!(["x"]));
    let n = p["q"].as_array().unwrap().len();
    let o = run(
        &[
            "validate",
            "p/plan.json",
            "--engines",
            "lcp",
            "--periods",
            "3",
            "--out",
            "v",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("drift per period"),
        "{}",
        text(&o)
    );
    let v: Value = read_json(&dir.join("v/validation.json"));
    assert_eq!(v["periods"], 3);
    assert_eq!(v["knots"].as_u64().unwrap() as usize, 3 * (n - 1) + 1);
    let dynamics = v["plan"]["residuals"]["dynamics"].as_f64().unwrap();
    assert!(
        dynamics <= 1e-6,
        "dynamics residual over 3 periods {dynamics}"
    );
    let e = &v["engines"][0];
    let per = e["period_drift"].as_array().unwrap();
    assert_eq!(per.len(), 3);
    for d in per {
        assert!(d.as_f64().unwrap() <= 1e-6, "drift per period {per:?}");
    }
    assert!(e.get("divergence_period").is_none(), "{e}");
    // Closed loop over the three periods: the periodic Riccati solution, and the plan's own
    // step reproduces the plan with no feedback to speak of.
    let o = run(
        &[
            "validate",
            "p/plan.json",
            "--engines",
            "lcp",
            "--periods",
            "3",
            "--controller",
            "tvlqr",
            "--out",
            "vc",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let vc: Value = read_json(&dir.join("vc/validation.json"));
    let closed = &vc["engines"][1];
    assert_eq!(closed["controller"], "tvlqr", "{closed}");
    let recursion = closed["feedback"]["recursion"].as_str().unwrap();
    assert!(recursion.starts_with("periodic, "), "{recursion}");
    assert!(
        closed["feedback"]["rms"].as_f64().unwrap() < 1e-6,
        "{closed}"
    );
    for d in closed["period_drift"].as_array().unwrap() {
        assert!(d.as_f64().unwrap() <= 1e-6, "{closed}");
    }
    let x0 = p["q"][0][0].as_f64().unwrap();
    let stride = p["q"][n - 1][0].as_f64().unwrap() - x0;
    assert!(stride >= 0.5 - 1e-6, "stride {stride}");
    // The gait, recomputed from the plan's q over one period: a steady slide.
    let g = &v["plan"]["gait"];
    let duration = p["t"][n - 1].as_f64().unwrap();
    assert!(
        (g["stride"].as_f64().unwrap() - stride).abs() <= 1e-12,
        "{g}"
    );
    let speed = g["mean_speed"].as_f64().unwrap();
    assert!((speed - stride / duration).abs() <= 1e-12, "{g}");
    assert_eq!(g["contact_modes"], json!([["point", ["sliding+"]]]), "{g}");
    let disp = v["plan"]["energetics"]["displacement"].as_f64().unwrap();
    assert!(
        (disp - 3.0 * stride).abs() <= 1e-6,
        "displacement {disp} against 3 x {stride}"
    );

    let plain = brick_plan(&dir, "plain.json", 1.0);
    let o = run(
        &[
            "validate",
            plain.to_str().unwrap(),
            "--periods",
            "2",
            "--out",
            "w",
        ],
        &dir,
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("not periodic"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
