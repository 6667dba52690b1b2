//! plan.json and validation.json against their JSON Schemas (docs/schema/), on real outputs
//! of the built `ctopt` binary: the point brick (`brick_pt`) and the clutch task
//! (`clutch_bounce`), planned and validated, and a periodic slide validated over three
//! periods. The schemas are checked with Python's
//! `jsonschema` (Draft 2020-12), as harness/tests/validate_mcap_python.rs does; without python3
//! or the package the schema part is skipped with a printed reason, unless CI is set (then it
//! fails). Mutated plans (a missing `u`, an unknown status, an unknown field, a force pair of
//! three entries, an unknown phase) must fail. The progress lines and the whole-solve log are
//! checked here too, without Python.

use e2e::{ctopt, robots_file, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Command;

const CHECK: &str = r#"
import copy, json, sys
import jsonschema
from mcap.reader import make_reader

schema_dir, out_dirs = sys.argv[1], sys.argv[2:]
schemas = {}
for name in ("plan", "validation"):
    with open(f"{schema_dir}/{name}.schema.json") as f:
        s = json.load(f)
    jsonschema.Draft202012Validator.check_schema(s)
    schemas[name] = jsonschema.Draft202012Validator(s)

def errors(name, doc):
    return [f"{list(e.absolute_path)}: {e.message[:200]}" for e in schemas[name].iter_errors(doc)]

for d in out_dirs:
    with open(f"{d}/plan.json") as f:
        plan = json.load(f)
    with open(f"{d}/validation.json") as f:
        val = json.load(f)
    assert not errors("plan", plan), (d, errors("plan", plan)[:5])
    assert not errors("validation", val), (d, errors("validation", val)[:5])

    # What the schema's descriptions say about lengths, checked on the file.
    n = len(plan["t"])
    nq, nc = len(plan["coordinates"]), len(plan["contacts"])
    assert len(plan["q"]) == len(plan["v"]) == n
    for key in ("dt", "u", "lambda", "lambda_l", "gamma", "modes"):
        assert len(plan[key]) == n - 1, (d, key, len(plan[key]), n)
    assert all(len(r) == nq for r in plan["q"] + plan["v"])
    assert all(len(r) == nc for r in plan["lambda"] + plan["gamma"])
    assert all(len(m["contacts"]) == nc for m in plan["modes"])
    assert plan["t"][0] == 0.0
    for k in range(n - 1):
        assert abs(plan["t"][k + 1] - plan["t"][k] - plan["dt"][k]) < 1e-12, (d, k)
    if "clutch" in plan:
        assert len(plan["clutch"]) == n
    k = val["periods"]
    assert val["knots"] == k * (n - 1) + 1 and val["intervals"] == k * (n - 1), (d, k)
    for name, runs in val["plan"]["mode_runs"]:
        assert sum(r[1] for r in runs) == k * (n - 1), (d, name, runs)
    if k > 1:
        assert all(len(e["period_drift"]) == k for e in val["engines"]), d
    closed = any("controller" in e for e in val["engines"])
    if closed:
        labels = [e["engine"] + "_" + e["controller"] if "controller" in e else e["engine"] for e in val["engines"]]
        assert labels == ["lcp", "lcp_tvlqr", "rapier", "rapier_tvlqr"], (d, labels)
        assert all(e["gating"] == ("controller" in e) for e in val["engines"]), d
        assert all(e["agreement"]["substeps"] == e["substeps"] for e in val["engines"][2:]), d
        assert all("feedback" in e for e in val["engines"] if "controller" in e), d
        v = copy.deepcopy(val)
        v["engines"][1]["feedback"]["extra"] = 1
        assert errors("validation", v), (d, "unknown feedback field passed")
        cases = val["robustness"]["cases"]
        assert [c["replay"] for c in cases] == ["lcp_tvlqr"] * 5 + ["rapier_tvlqr"] * 5, (d, cases)
    levels = val["plan"]["discretisation"]["levels"]
    assert [l["substeps"] for l in levels] == [1, 2, 4, 8, 16], (d, levels)

    # Negative checks: each mutation must be rejected.
    def mutated(f):
        p = copy.deepcopy(plan)
        f(p)
        return p
    bad = {
        "missing u": mutated(lambda p: p.pop("u")),
        "unknown status": mutated(lambda p: p.update(status="converged")),
        "unknown field": mutated(lambda p: p.update(extra=1)),
        "force pair of three": mutated(lambda p: p["lambda"].__setitem__(0, [[1.0, 0.0, 0.0]])),
        "unknown phase": mutated(lambda p: p["log"][0]["phase"].update(kind="warmup")),
        "stage phase without eps": mutated(lambda p: p["stages"][0]["phase"].pop("eps")),
        "mode not in the enum": mutated(lambda p: p["modes"][0].update(contacts=["rolling"])),
    }
    for what, p in bad.items():
        assert errors("plan", p), (d, what, "passed validation")
    v = copy.deepcopy(val)
    v["engines"][0]["checks"][0]["kind"] = "at_most"
    assert errors("validation", v), (d, "unknown check kind passed")
    v = copy.deepcopy(val)
    del v["plan"]["residuals"]["dynamics"]
    assert errors("validation", v), (d, "missing residual passed")

    # validation.mcap publishes the whole log, phases included, each record valid against its
    # channel's schema.
    with open(f"{d}/validation.mcap", "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        logged = []
        for schema, channel, msg in r.iter_messages(topics=["/solver/log"]):
            rec = json.loads(msg.data)
            e = list(jsonschema.Draft202012Validator(json.loads(schema.data)).iter_errors(rec))
            assert not e, (d, e[0].message)
            logged.append(rec)
    assert [x["phase"] for x in logged] == [x["phase"] for x in plan["log"]], d
    topics = {c.topic for c in s.channels.values()}
    if closed:
        assert {"/rapier_tvlqr/state", "/lcp_tvlqr/state", "/rapier/state"} <= topics, (d, topics)
print("schemas: ok", len(out_dirs), "plans and validations")
"#;

fn in_ci() -> bool {
    std::env::var("CI")
        .map(|v| !v.is_empty() && v != "false" && v != "0")
        .unwrap_or(false)
}

fn schema_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("docs")
        .join("schema")
}

/// Plans `task_text` as `name.toml` in `dir` and validates it (`--engines lcp` unless `extra`
/// names the engines); returns the
/// output folder and `ctopt plan`'s stderr.
fn plan_and_validate(dir: &Path, name: &str, task_text: &str, extra: &[&str]) -> (PathBuf, String) {
    let task = dir.join(format!("{name}.toml"));
    std::fs::write(&task, task_text).unwrap();
    let out = dir.join(name);
    let plan = ctopt()
        .arg("plan")
        .arg(&task)
        .arg("--out")
        .arg(&out)
        .arg("--no-plots")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&plan.stderr).to_string();
    assert_eq!(plan.status.code(), Some(0), "{name}: {stderr}");
    let engines: &[&str] = if extra.contains(&"--engines") {
        &[]
    } else {
        &["--engines", "lcp"]
    };
    let val = ctopt()
        .arg("validate")
        .arg(out.join("plan.json"))
        .args(engines)
        .args(extra)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        val.status.code(),
        Some(0),
        "{name}: {}",
        String::from_utf8_lossy(&val.stderr)
    );
    (out, stderr)
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The log holds every solve (one record per iteration plus each solve's start), grouped in
/// the order of the stage summaries, each group tagged with its stage's phase.
fn assert_whole_log(name: &str, p: &serde_json::Value) {
    let log = p["log"].as_array().unwrap();
    let stages = p["stages"].as_array().unwrap();
    let iterations = p["iterations"].as_u64().unwrap() as usize;
    assert_eq!(log.len(), iterations + stages.len(), "{name}");
    let mut at = 0;
    for s in stages {
        let k = s["iterations"].as_u64().unwrap() as usize + 1;
        let recs = &log[at..at + k];
        assert_eq!(recs[0]["iter"], 0, "{name}");
        assert!(recs.iter().all(|r| r["phase"] == s["phase"]), "{name}: {s}");
        at += k;
    }
}

#[test]
fn plan_and_validation_files_match_their_schemas() {
    let dir = temp_dir("schemas");
    // brick_pt with a time limit, so that the progress lines show the budget, and the model's
    // friction and ground given as task overrides, so that plan.json records both.
    let brick = robots_file("tasks/brick_pt.toml")
        .replace(
            "max_iterations = 100",
            "max_iterations = 100\ntime_limit = 60.0",
        )
        .replace("knots = 30\n", "knots = 30\nmu = 0.5\n")
        + "\n[terrain]\ntype = \"flat\"\nheight = 0.0\n";
    assert!(brick.contains("time_limit = 60.0") && brick.contains("mu = 0.5"));
    let (brick_out, stderr) = plan_and_validate(&dir, "brick_pt", &brick, &[]);
    // Its model file is named relative to the task file: point it at the shipped one.
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/models/");
    let clutch = robots_file("tasks/clutch_bounce.toml")
        .replace("../models/", &format!("{}/", models.display()));
    // Closed loop in both engines: agreement with the LCP stepper, feedback, the controller.
    let (clutch_out, _) = plan_and_validate(
        &dir,
        "clutch_bounce",
        &clutch,
        &[
            "--engines",
            "lcp,rapier",
            "--controller",
            "tvlqr",
            "--robustness",
        ],
    );
    // A periodic plan replayed over three periods: `periodic` in plan.json, the per-period
    // drift in validation.json.
    let (slide_out, _) = plan_and_validate(&dir, "slide", e2e::PERIODIC_SLIDE, &["--periods", "3"]);

    // Progress (stderr is a pipe here, as in CI): plain lines at every phase change, in the
    // solver's terms, with the elapsed time against the limit.
    let p = read_json(&brick_out.join("plan.json"));
    assert_whole_log("brick_pt", &p);
    assert_eq!(p["mu"].as_f64(), Some(0.5));
    assert_eq!(p["terrain"]["type"].as_str(), Some("flat"));
    assert_whole_log("clutch_bounce", &read_json(&clutch_out.join("plan.json")));
    let lines: Vec<&str> = stderr.lines().collect();
    assert!(
        lines[0].starts_with("stage 1 of 4 (eps 1e-2)  iter 0  "),
        "{stderr}"
    );
    assert!(lines.iter().all(|l| l.ends_with(" s of 60 s")), "{stderr}");
    let phase_starts = lines.iter().filter(|l| l.contains("  iter 0  ")).count();
    let solves = p["stages"].as_array().unwrap().len();
    assert_eq!(phase_starts, solves, "one line per phase start: {stderr}");
    assert!(
        stderr.contains("piece 1 after stage 1 of 4\u{20}\u{20}iter 0"),
        "{stderr}"
    );
    if solves > 2 {
        assert!(stderr.contains("(flip round 1)"), "{stderr}");
    }

    let run = Command::new("python3")
        .args(["-c", "import jsonschema, mcap.reader"])
        .output();
    match run {
        Ok(o) if o.status.success() => {}
        other => {
            let reason = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
                Err(e) => format!("python3: {e}"),
            };
            if in_ci() {
                panic!("CI is set and the schema check cannot run: {reason} (.ci/run installs `pip install mcap jsonschema`)");
            }
            println!("SKIPPED schema check: {reason} (install with `pip install mcap jsonschema`; with CI=true this fails)");
            return;
        }
    }
    let out = Command::new("python3")
        .arg("-c")
        .arg(CHECK)
        .arg(schema_dir())
        .arg(&brick_out)
        .arg(&clutch_out)
        .arg(&slide_out)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("schemas: ok 3"));
}
