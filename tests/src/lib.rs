//! Helpers for the end-to-end tests of the `ctopt` command line (the tests are in `tests/`).

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Path of the `ctopt` binary built by the same `cargo test` run.
///
/// `cargo test --workspace` builds every binary of the workspace before any test runs, and
/// puts it next to the test executable's `deps/` folder, whatever `CARGO_TARGET_DIR` is.
pub fn ctopt_path() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|d| d.parent())
        .expect("target profile folder");
    dir.join(format!("ctopt{}", std::env::consts::EXE_SUFFIX))
}

/// A `Command` for `ctopt`, with a clear failure if the binary was not built.
pub fn ctopt() -> Command {
    let p = ctopt_path();
    assert!(
        p.exists(),
        "{} not found: run the tests with `cargo test --release --workspace`",
        p.display()
    );
    Command::new(p)
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ctopt-e2e-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create temp dir");
    d
}

/// The text of a file shipped under `robots/` (e.g. `tasks/brick_pt.toml`, `models/brick/brick.urdf`).
pub fn robots_file(path: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../robots")
        .join(path);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Runs `ctopt plan TASK --no-plots --out OUT` and the `extra` arguments, asserts that it
/// exits 0 and returns the plan.json it wrote; a failure shows the plan's message and stderr.
pub fn plan_ok(task: &Path, out: &Path, extra: &[&OsStr]) -> serde_json::Value {
    let o = ctopt()
        .arg("plan")
        .arg(task)
        .arg("--no-plots")
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("run ctopt");
    let stderr = String::from_utf8_lossy(&o.stderr);
    let text = std::fs::read_to_string(out.join("plan.json"))
        .unwrap_or_else(|e| panic!("no plan.json ({e}); ctopt said:\n{stderr}"));
    let p: serde_json::Value = serde_json::from_str(&text).expect("plan.json is JSON");
    assert_eq!(o.status.code(), Some(0), "{}\n{stderr}", p["message"]);
    p
}

/// The rows of a CSV file (RFC 4180: quoted fields may hold commas, quotes and newlines), each
/// as column name -> text.
pub fn read_csv(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut rows: Vec<Vec<String>> = Vec::new();
    let (mut row, mut field) = (Vec::new(), String::new());
    let (mut quoted, mut chars) = (false, text.chars().peekable());
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => field.push(c),
            (false, '"') => quoted = true,
            (false, ',') => row.push(std::mem::take(&mut field)),
            (false, '\n') => {
                row.push(std::mem::take(&mut field));
                rows.push(std::mem::take(&mut row));
            }
            (false, c) => field.push(c),
        }
    }
    assert!(
        field.is_empty() && row.is_empty(),
        "{}: no newline at the end",
        path.display()
    );
    let head = rows.remove(0);
    rows.into_iter()
        .map(|r| {
            assert_eq!(
                r.len(),
                head.len(),
                "{}: a row of {} fields",
                path.display(),
                r.len()
            );
            head.iter().cloned().zip(r).collect()
        })
        .collect()
}

/// The repository's root folder.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// CSV rows without the columns that depend on the machine's speed (`*time_s`).
pub fn without_times(
    rows: &[std::collections::BTreeMap<String, String>],
) -> Vec<std::collections::BTreeMap<String, String>> {
    rows.iter()
        .map(|r| {
            r.iter()
                .filter(|(k, _)| !k.ends_with("time_s"))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect()
        })
        .collect()
}

/// A periodic task: the point brick's least-cost-of-transport slide with x free and a stride
/// of 0.5 m (its optimum is a steady slide), 20 knots of 0.05 s.
pub const PERIODIC_SLIDE: &str = "model = \"brick_pt\"\nknots = 20\njoint_limits = \"bounds\"\n\
    effort_limits = false\n\n[time]\nh = 0.05\n\n[initial]\nq = [0.0, 0.0]\n\n\
    [periodic]\nfree = [\"x\"]\nstride = { coordinate = \"x\", min = 0.5 }\n\n\
    [cost]\ninput = 0.0\nfriction = 0.0\ntransport = { weight = 1.0, distance = 0.5 }\n\n\
    [guess]\nkind = \"interpolate\"\nvelocities = \"differences\"\n\n\
    [solver]\neps_schedule = [1e-2, 1e-4, 1e-6, 0.0]\n";
