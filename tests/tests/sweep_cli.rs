//! `ctopt sweep`: a sweep's rows are the separate `ctopt plan` runs of its job tasks; the
//! physics along a family (a longer push costs more and slides longer, more friction costs
//! more and replays only with the plan's own mu); a killed sweep resumes with exactly the
//! missing jobs; a seeded multi-start is reproducible; bad keys and values name the file and
//! the key.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Output;

type Row = BTreeMap<String, String>;

fn write_sweep(dir: &Path, name: &str, body: &str) -> PathBuf {
    let f = dir.join(name);
    let task = e2e::root().join("robots/tasks");
    let text = body.replace("TASKS", &task.display().to_string());
    std::fs::write(&f, text).unwrap();
    f
}

fn sweep(file: &Path, out: &Path, extra: &[&str]) -> Output {
    e2e::ctopt()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("run ctopt")
}

fn ok(o: &Output) -> String {
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    out.into_owned()
}

fn f(r: &Row, k: &str) -> f64 {
    r[k].parse()
        .unwrap_or_else(|e| panic!("column {k} = '{}': {e}", r[k]))
}

/// Intervals in which the plan's (only) contact slides, from the `plan_modes` column.
fn sliding(r: &Row) -> usize {
    r["plan_modes"]
        .split([':', ','])
        .filter_map(|part| part.trim().strip_prefix("sliding+ "))
        .map(|n| n.parse::<usize>().unwrap())
        .sum()
}

#[test]
fn sweep_rows_are_separate_plan_runs_and_a_longer_push_costs_more() {
    let dir = e2e::temp_dir("sweep-push");
    let file = write_sweep(
        &dir,
        "push.toml",
        "task = \"TASKS/brick_pt.toml\"\n[[vary]]\nkey = \"final.q.x\"\nvalues = [0.25, 1.0, 2.0]\n[validate]\nengines = [\"lcp\"]\n",
    );
    let out = dir.join("out");
    ok(&sweep(&file, &out, &["--jobs", "2"]));
    let rows = e2e::read_csv(&out.join("summary.csv"));
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_eq!(r["status"], "optimal", "{r:?}");
        assert_eq!(r["feasible_optimum"], "true", "{r:?}");
        assert_eq!(r["best"], "true", "one start: each job is its point's best");
        // The same task solved by `ctopt plan` on its own: the same solve.
        let id: usize = r["id"].parse().unwrap();
        let task = out.join(format!("jobs/{id:04}/task.toml"));
        let p = e2e::plan_ok(&task, &dir.join(format!("plan{id}")), &[]);
        let obj = p["objective"].as_f64().unwrap();
        assert!(
            (obj - f(r, "objective")).abs() <= 1e-9 * obj.abs(),
            "job {id}: sweep {} vs plan {obj}",
            r["objective"]
        );
        assert_eq!(
            p["iterations"].as_u64().unwrap().to_string(),
            r["iterations"]
        );
        // The job's task really has the point's distance: the plan ends there.
        let q = p["q"].as_array().unwrap();
        let x_end = q[q.len() - 1][0].as_f64().unwrap();
        assert!(
            (x_end - f(r, "final.q.x")).abs() < 1e-6,
            "job {id} ends at {x_end}"
        );
    }
    // d = 1 m is brick_pt itself: its committed baseline's optimum.
    let base: serde_json::Value =
        serde_json::from_str(&e2e::robots_file("tasks/baselines/brick_pt.json")).unwrap();
    let b = base["objective"].as_f64().unwrap();
    assert!(
        (f(&rows[1], "objective") - b).abs() <= 1e-6 * b,
        "{} vs {b}",
        rows[1]["objective"]
    );
    // Physics along the family: pushing farther in the same time costs more effort and keeps
    // the brick sliding for more of the horizon.
    assert!(f(&rows[0], "objective") < f(&rows[1], "objective"));
    assert!(f(&rows[1], "objective") < f(&rows[2], "objective"));
    assert!(sliding(&rows[0]) < sliding(&rows[1]) && sliding(&rows[1]) < sliding(&rows[2]));
    // The report and a plot against the swept key.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| 2.0 |") && md.contains("1 of 1"), "{md}");
    let svg = std::fs::read_to_string(out.join("objective_vs_final_q_x.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("final.q.x"));
}

#[test]
fn a_friction_sweep_costs_more_with_mu_and_replays_with_the_plans_mu() {
    let dir = e2e::temp_dir("sweep-mu");
    let file = write_sweep(
        &dir,
        "mu.toml",
        "task = \"TASKS/brick_pt.toml\"\n[[vary]]\nkey = \"mu\"\nvalues = [0.2, 0.5, 0.8]\n[validate]\nengines = [\"lcp\"]\n",
    );
    let out = dir.join("out");
    ok(&sweep(&file, &out, &[]));
    let rows = e2e::read_csv(&out.join("summary.csv"));
    for r in &rows {
        assert_eq!(r["feasible_optimum"], "true", "{r:?}");
        // The LCP replay agrees only when it uses the plan's friction (recorded in plan.json).
        assert_eq!(r["validation_pass"], "true", "{r:?}");
        let id: usize = r["id"].parse().unwrap();
        let p: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(format!("jobs/{id:04}/plan.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(p["mu"].as_f64().unwrap(), f(r, "mu"));
    }
    assert!(f(&rows[0], "objective") < f(&rows[1], "objective"));
    assert!(f(&rows[1], "objective") < f(&rows[2], "objective"));
}

#[test]
fn raising_the_ground_with_the_brick_changes_nothing_and_the_replays_use_the_plans_terrain() {
    let dir = e2e::temp_dir("sweep-terrain");
    // `set` gives the base task a terrain; one [[vary]] moves the ground, the start and the
    // goal together (three keys, one value).
    let file = write_sweep(
        &dir,
        "ground.toml",
        "task = \"TASKS/brick_pt.toml\"\nset = { \"terrain.type\" = \"flat\" }\n[[vary]]\nkey = [\"terrain.height\", \"initial.q.z\", \"final.q.z\"]\nname = \"ground\"\nvalues = [0.0, 0.5]\n[validate]\nengines = [\"lcp\", \"rapier\"]\n",
    );
    let out = dir.join("out");
    ok(&sweep(&file, &out, &[]));
    let rows = e2e::read_csv(&out.join("summary.csv"));
    assert_eq!(rows.len(), 2);
    let (a, b) = (&rows[0], &rows[1]);
    assert_eq!((a["ground"].as_str(), b["ground"].as_str()), ("0.0", "0.5"));
    // Physics is invariant under a vertical shift of everything.
    let (fa, fb) = (f(a, "objective"), f(b, "objective"));
    assert!((fa - fb).abs() <= 1e-9 * fa, "{fa} vs {fb}");
    assert_eq!(b["feasible_optimum"], "true");
    // Both engines replay on the plan's ground: on the model's own (z = 0) the brick would
    // fall 0.5 m.
    for e in ["lcp", "rapier"] {
        let (da, db) = (
            f(a, &format!("{e}_drift_max")),
            f(b, &format!("{e}_drift_max")),
        );
        assert!(
            (da - db).abs() < 1e-6,
            "{e}: drift {da} on the ground, {db} raised"
        );
        assert_eq!(f(b, &format!("{e}_mode_agreement")), 1.0, "{e}");
    }
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("jobs/0001/plan.json")).unwrap())
            .unwrap();
    assert_eq!(p["terrain"]["height"].as_f64(), Some(0.5));
}

fn results(out: &Path, n: usize) -> BTreeMap<usize, Vec<u8>> {
    (0..n)
        .filter_map(|i| {
            std::fs::read(out.join(format!("jobs/{i:04}/result.json")))
                .ok()
                .map(|b| (i, b))
        })
        .collect()
}

#[test]
fn a_killed_sweep_resumes_with_exactly_the_missing_jobs() {
    let dir = e2e::temp_dir("sweep-kill");
    let n = 12;
    let file = write_sweep(
        &dir,
        "push.toml",
        &format!("task = \"TASKS/brick_pt.toml\"\n[[vary]]\nkey = \"final.q.x\"\nrange = {{ from = 0.25, to = 2.0, count = {n} }}\n[validate]\nengines = [\"lcp\"]\n"),
    );
    let out = dir.join("out");
    let mut child = e2e::ctopt()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run ctopt");
    let t0 = std::time::Instant::now();
    while results(&out, n).is_empty() {
        assert!(t0.elapsed().as_secs() < 120, "no job finished in 120 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().expect("kill the sweep");
    child.wait().unwrap();
    let before = results(&out, n);
    assert!(
        before.len() < n,
        "every job finished before the kill: the test needs more or longer jobs"
    );
    // Nothing half-written: a finished job's plan and validation are whole JSON.
    for i in before.keys() {
        for f in ["plan.json", "validation.json"] {
            let p = out.join(format!("jobs/{i:04}/{f}"));
            serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&p).unwrap())
                .unwrap_or_else(|e| panic!("{}: not JSON: {e}", p.display()));
        }
    }
    let text = ok(&sweep(&file, &out, &["--jobs", "2"]));
    let ran = n - before.len();
    assert!(
        text.contains(&format!("{} had finished, {ran} ran now", before.len())),
        "{text}"
    );
    let after = results(&out, n);
    assert_eq!(after.len(), n);
    for (i, b) in &before {
        assert_eq!(
            &after[i], b,
            "job {i} finished before the kill and was run again"
        );
    }
    let rows = e2e::read_csv(&out.join("summary.csv"));
    assert!(rows.iter().all(|r| r["status"] == "optimal"), "{rows:?}");
    // The killed run's temporary files are gone.
    let mut stack = vec![out.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            assert!(
                !name.ends_with(".tmp"),
                "left behind: {}",
                e.path().display()
            );
            if e.path().is_dir() {
                stack.push(e.path());
            }
        }
    }
    // A third run has nothing to do.
    let text = ok(&sweep(&file, &out, &[]));
    assert!(
        text.contains(&format!("{n} had finished, 0 ran now")),
        "{text}"
    );
}

#[test]
fn a_seeded_multi_start_is_reproducible() {
    let dir = e2e::temp_dir("sweep-starts");
    let body = "task = \"TASKS/brick_blk.toml\"\nstarts = 3\nseed = SEED\nperturb = { q = 0.05 }\n[validate]\nengines = [\"lcp\"]\n";
    let a = write_sweep(&dir, "a.toml", &body.replace("SEED", "11"));
    let c = write_sweep(&dir, "c.toml", &body.replace("SEED", "12"));
    let (oa, ob, oc) = (dir.join("a"), dir.join("b"), dir.join("c"));
    ok(&sweep(&a, &oa, &[]));
    ok(&sweep(&a, &ob, &["--jobs", "1"]));
    ok(&sweep(&c, &oc, &[]));
    let task = |o: &Path, i: usize| {
        std::fs::read_to_string(o.join(format!("jobs/{i:04}/task.toml"))).unwrap()
    };
    for i in 0..3 {
        assert_eq!(
            task(&oa, i),
            task(&ob, i),
            "job {i}'s task differs between two runs"
        );
    }
    assert!(
        !task(&oa, 0).contains("perturb"),
        "start 0 is the task's own guess"
    );
    assert!(task(&oa, 1).contains("perturb") && task(&oa, 1) != task(&oa, 2));
    assert_ne!(
        task(&oa, 1),
        task(&oc, 1),
        "another seed, another perturbation"
    );
    // The guesses differ, not only the seed lines: the first record of each solve's log (the
    // starting point's objective and infeasibility) differs between the starts.
    let first = |o: &Path, i: usize| {
        let log = std::fs::read_to_string(o.join(format!("jobs/{i:04}/log.txt"))).unwrap();
        // The first record: iteration 0 of the first phase.
        let at = log
            .lines()
            .position(|l| l.trim_start().starts_with("iter"))
            .unwrap();
        log.lines().nth(at + 1).unwrap().to_string()
    };
    assert_ne!(first(&oa, 0), first(&oa, 1));
    assert_ne!(first(&oa, 1), first(&oa, 2));
    assert_eq!(first(&oa, 1), first(&ob, 1));
    let (ra, rb) = (
        e2e::read_csv(&oa.join("summary.csv")),
        e2e::read_csv(&ob.join("summary.csv")),
    );
    assert_eq!(e2e::without_times(&ra), e2e::without_times(&rb));
    // Every start reaches a strictly feasible optimum of the same push; the best is reported.
    assert!(ra.iter().all(|r| r["feasible_optimum"] == "true"), "{ra:?}");
    assert_eq!(ra.iter().filter(|r| r["best"] == "true").count(), 1);
    let md = std::fs::read_to_string(oa.join("report.md")).unwrap();
    assert!(md.contains("of 3 |"), "{md}");
}

fn fails(dir: &Path, name: &str, body: &str) -> String {
    let file = write_sweep(dir, name, body);
    let out = dir.join(format!("{name}.out"));
    let o = sweep(&file, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(
        err.contains(&file.display().to_string()),
        "{name}: names the file: {err}"
    );
    assert!(!out.exists(), "{name}: a bad sweep writes nothing");
    err
}

#[test]
fn bad_keys_and_values_name_the_sweep_file_and_the_key() {
    let dir = e2e::temp_dir("sweep-bad");
    let head = "task = \"TASKS/brick_pt.toml\"\n[[vary]]\n";
    let e = fails(
        &dir,
        "coordinate.toml",
        &format!("{head}key = \"final.q.y\"\nvalues = [1.0]\n"),
    );
    assert!(
        e.contains("vary[0] key 'final.q.y'") && e.contains("x, z"),
        "{e}"
    );
    let e = fails(
        &dir,
        "value.toml",
        &format!("{head}key = \"final.q.x\"\nvalues = [\"far\"]\n"),
    );
    assert!(
        e.contains("final.q.x = \"far\"") && e.contains("final"),
        "{e}"
    );
    let e = fails(
        &dir,
        "unknown.toml",
        &format!("{head}key = \"cost.nonsense\"\nvalues = [1.0]\n"),
    );
    assert!(
        e.contains("(cost.nonsense = 1.0)") && e.contains("unknown field `nonsense`"),
        "{e}"
    );
    let e = fails(
        &dir,
        "range.toml",
        &format!("{head}key = \"mu\"\nrange = {{ from = 0.1, to = 0.5, count = 1 }}\n"),
    );
    assert!(e.contains("vary[0] key 'mu'") && e.contains("count"), "{e}");
    let e = fails(
        &dir,
        "negative.toml",
        &format!("{head}key = \"mu\"\nvalues = [-0.5]\n"),
    );
    assert!(e.contains("mu = -0.5") && e.contains("non-negative"), "{e}");
    let e = fails(
        &dir,
        "engine.toml",
        "task = \"TASKS/brick_pt.toml\"\n[validate]\nengines = [\"bullet\"]\n",
    );
    assert!(
        e.contains("validate.engines") && e.contains("bullet"),
        "{e}"
    );
    // A folder that holds something else is not written into.
    let file = write_sweep(&dir, "good.toml", "task = \"TASKS/brick_pt.toml\"\n");
    let o = sweep(&file, &dir, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("is not a sweep folder") && err.contains("good.toml"),
        "{err}"
    );
    assert!(!dir.join("sweep.json").exists() && !dir.join("jobs").exists());
}

/// `--slurm --no-submit` prepares the folder and the batch script without running anything;
/// `run-one` leaves a job whose lock another process holds, runs it once the lock is free, and
/// leaves it alone once it has finished.
#[test]
fn run_one_respects_another_runners_lock_and_a_finished_job() {
    let dir = e2e::temp_dir("sweep-lock");
    let file = write_sweep(
        &dir,
        "push.toml",
        "task = \"TASKS/brick_pt.toml\"\n[[vary]]\nkey = \"final.q.x\"\nvalues = [0.5, 1.0]\n[validate]\nengines = [\"lcp\"]\n",
    );
    let out = dir.join("out");
    let text = ok(&sweep(&file, &out, &["--slurm", "--no-submit"]));
    assert!(text.contains("2 array tasks: 0-1"), "{text}");
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1\n") && script.contains("sweep run-one"));
    assert!(!out.join("jobs/0000/result.json").exists(), "nothing ran");
    let lock = out.join("jobs/0000/.lock");
    // -o: the lock stays with flock itself (not its sleep), so killing flock frees it.
    let mut holder = std::process::Command::new("flock")
        .arg("-o")
        .arg(&lock)
        .args(["sleep", "60"])
        .spawn()
        .expect("run flock (util-linux)");
    let t0 = std::time::Instant::now();
    while std::process::Command::new("flock")
        .args(["-n"])
        .arg(&lock)
        .arg("true")
        .status()
        .unwrap()
        .success()
    {
        assert!(t0.elapsed().as_secs() < 10, "the lock was never taken");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let run_one = || {
        ok(&e2e::ctopt()
            .args(["sweep", "run-one"])
            .arg(&out)
            .arg("0")
            .output()
            .unwrap())
    };
    let text = run_one();
    assert!(text.contains("another process is running it"), "{text}");
    assert!(!out.join("jobs/0000/result.json").exists());
    holder.kill().unwrap();
    holder.wait().unwrap();
    let text = run_one();
    assert!(
        text.contains("job 0000 (final.q.x = 0.5): optimal"),
        "{text}"
    );
    assert!(out.join("jobs/0000/result.json").exists());
    let text = run_one();
    assert!(text.starts_with("already finished"), "{text}");
    // collect: one of two finished, exit 1, the missing one named.
    let o = e2e::ctopt()
        .args(["sweep", "collect"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{text}");
    assert!(
        text.contains("1 of 2 jobs finished") && text.contains("unfinished: 1"),
        "{text}"
    );
}
