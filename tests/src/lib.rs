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
