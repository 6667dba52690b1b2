//! Independent read-back of validation.mcap with the Python `mcap` package, every message
//! validated against its channel's JSON schema by `jsonschema` (pip install mcap jsonschema).
//! Without python3 or the package the test is skipped with a printed reason, unless CI is set
//! (CI=true): then it fails.

use harness::validate::{plan_from_rollout, validate, write_outputs, Options};
use simulator::rollout::{simulate, InputSchedule};
use std::process::Command;

const CHECK: &str = r#"
import json, sys
import jsonschema
from mcap.reader import make_reader

def objects_have_properties(node, where):
    # Foxglove's JSON-schema parser walks `properties` of every object (and array item).
    if isinstance(node, dict):
        if node.get("type") == "object":
            assert "properties" in node, where
        for k, v in node.items():
            objects_have_properties(v, f"{where}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            objects_have_properties(v, f"{where}[{i}]")

path, n, h = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
with open(path, "rb") as f:
    r = make_reader(f)
    s = r.get_summary()
    topics = {c.topic: c for c in s.channels.values()}
    want = {"/metrics": 1, "/plan/input": n, "/scene/ground": 1, "/solver/log": 0}
    for src in ("plan", "lcp", "rapier"):
        want.update({f"/{src}/state": n + 1, f"/{src}/tf": n + 1, f"/{src}/scene": n + 1, f"/{src}/contacts": n})
    assert set(topics) == set(want), (sorted(topics), sorted(want))
    want = {k: v for k, v in want.items() if v > 0}
    for t, c in topics.items():
        sc = s.schemas[c.schema_id]
        assert c.message_encoding == "json" and sc.encoding == "jsonschema", t
        assert json.loads(sc.data)["title"] == sc.name, t
        objects_have_properties(json.loads(sc.data), sc.name)
    validators = {sid: jsonschema.Draft202012Validator(json.loads(sc.data)) for sid, sc in s.schemas.items()}
    assert s.schemas[topics["/lcp/tf"].schema_id].name == "foxglove.FrameTransforms"
    assert s.schemas[topics["/lcp/scene"].schema_id].name == "foxglove.SceneUpdate"
    counts = {}
    last = {}
    for schema, channel, msg in r.iter_messages(log_time_order=True):
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        d = json.loads(msg.data)
        errors = list(validators[channel.schema_id].iter_errors(d))
        assert not errors, (channel.topic, [e.message for e in errors[:3]])
        if channel.topic.endswith("/state"):
            assert msg.log_time == round(d["t"] * 1e9), (channel.topic, msg.log_time, d["t"])
            k = round(d["t"] / h)
            assert abs(d["t"] - k * h) < 1e-9
            assert last.get(channel.topic, -1) < msg.log_time
            last[channel.topic] = msg.log_time
    assert counts == want, (counts, want)
    assert s.statistics.message_end_time == round(n * h * 1e9)
    md = list(r.iter_metadata())
    assert len(md) == 1 and md[0].name == "ctopt" and md[0].metadata["model"] == "brick", md
print("python mcap: ok", sum(counts.values()), "messages on", len(topics), "channels")
"#;

fn in_ci() -> bool {
    std::env::var("CI")
        .map(|v| !v.is_empty() && v != "false" && v != "0")
        .unwrap_or(false)
}

fn skip_or_fail(reason: &str) {
    if in_ci() {
        panic!("CI is set and the Python mcap check cannot run: {reason} (.ci/run installs them with `pip install mcap jsonschema`)");
    }
    println!("SKIPPED validate_mcap_python: {reason} (install with `pip install mcap jsonschema`; with CI=true this fails)");
}

#[test]
fn python_mcap_package_reads_the_validation_file() {
    match Command::new("python3")
        .args(["-c", "import mcap.reader, jsonschema"])
        .output()
    {
        Err(e) => return skip_or_fail(&format!("python3 cannot be run: {e}")),
        Ok(o) if !o.status.success() => {
            return skip_or_fail(&format!(
                "the Python package mcap or jsonschema is missing: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ))
        }
        Ok(_) => {}
    }
    let m = robots::builtin("brick").unwrap();
    let u: Vec<Vec<f64>> = (0..40)
        .map(|k| vec![if k < 20 { 8.0 } else { 0.0 }])
        .collect();
    let r = simulate(
        &m,
        &[0.0, 0.1, 0.0],
        &[0.0; 3],
        &InputSchedule::PerStep(u),
        0.025,
        40,
        &harness::engines::lcp::default_stepper(),
    )
    .unwrap();
    let p = plan_from_rollout(&m, &r, "python check");
    let o = validate(
        &m,
        &p,
        "test",
        &Options {
            engines: harness::engines::all(),
            explicit: true,
            ..Options::default()
        },
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("ctopt-validate-py-{}", std::process::id()));
    write_outputs(&dir, &m, &o, &serde_json::to_value(&p).unwrap()).unwrap();
    let out = Command::new("python3")
        .args(["-c", CHECK])
        .arg(dir.join("validation.mcap"))
        .arg(p.u.len().to_string())
        .arg(p.h.to_string())
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        out.status.success(),
        "python check failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    println!("{}", String::from_utf8_lossy(&out.stdout).trim());
}
