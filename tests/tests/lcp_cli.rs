//! End-to-end tests of `ctopt lcp solve FILE.json`: runs the release binary on files written
//! to the temporary directory and checks stdout JSON, stderr and exit codes.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The `ctopt` binary that `cargo test --release --workspace` built next to this test.
fn ctopt() -> PathBuf {
    let bin = e2e::ctopt_path();
    assert!(
        bin.exists(),
        "{} not found: run `cargo test --release --workspace`",
        bin.display()
    );
    bin
}

/// Writes `text` to a uniquely named file under the temporary directory.
fn temp_file(tag: &str, text: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let path = std::env::temp_dir().join(format!(
        "ctopt_lcp_cli_{}_{}_{}.json",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed),
        tag
    ));
    std::fs::write(&path, text).unwrap();
    path
}

fn solve(path: &Path) -> Output {
    solve_with(path, &[])
}

fn solve_with(path: &Path, flags: &[&str]) -> Output {
    Command::new(ctopt())
        .args(["lcp", "solve"])
        .args(flags)
        .arg(path)
        .output()
        .expect("run ctopt")
}

/// Removes the file when dropped, also when a test panics.
struct Remove(PathBuf);

impl Drop for Remove {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn solve_text(tag: &str, text: &str) -> (Output, PathBuf) {
    let guard = Remove(temp_file(tag, text));
    let out = solve(&guard.0);
    (out, guard.0.clone())
}

fn json_vec(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Checks the printed z and w against M and q independently.
fn check_solution(m: &[Vec<f64>], q: &[f64], out: &Value) {
    let z = json_vec(&out["z"]);
    let w = json_vec(&out["w"]);
    let n = q.len();
    assert_eq!((z.len(), w.len()), (n, n));
    for i in 0..n {
        let wi: f64 = q[i] + (0..n).map(|j| m[i][j] * z[j]).sum::<f64>();
        assert!(
            (wi - w[i]).abs() < 1e-9,
            "w[{i}] = {} but (Mz+q)[{i}] = {wi}",
            w[i]
        );
        assert!(
            z[i] >= -1e-12 && wi >= -1e-9,
            "z[{i}] = {}, w[{i}] = {wi}",
            z[i]
        );
        assert!((z[i] * wi).abs() < 1e-9, "complementarity at {i}");
    }
}

fn problem_json(m: &[Vec<f64>], q: &[f64]) -> String {
    serde_json::json!({ "M": m, "q": q }).to_string()
}

#[test]
fn solvable_problems_print_a_checked_solution() {
    let cases: Vec<(Vec<Vec<f64>>, Vec<f64>)> = vec![
        (vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![-5.0, -6.0]),
        (vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![-1.0, 3.0]),
        (
            // Nonsymmetric positive definite 4x4.
            vec![
                vec![4.0, 1.0, -1.0, 0.5],
                vec![-1.0, 3.0, 0.5, 1.0],
                vec![1.0, -0.5, 5.0, -2.0],
                vec![-0.5, -1.0, 2.0, 2.5],
            ],
            vec![-1.0, 0.5, -2.0, -0.3],
        ),
    ];
    for (m, q) in cases {
        let (out, path) = solve_text("ok", &problem_json(&m, &q));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: stderr {stderr}",
            path.display()
        );
        let v: Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
        assert_eq!(v["status"], "solved");
        assert!(v["pivots"].as_u64().unwrap() >= 1);
        assert!(v["residuals"]["max_linear"].as_f64().unwrap() < 1e-9);
        check_solution(&m, &q, &v);
    }
    // Known values for the first one: z = (4/3, 7/3).
    let (out, _) = solve_text("known", "{\"M\": [[2, 1], [1, 2]], \"q\": [-5, -6]}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let z = json_vec(&v["z"]);
    assert!((z[0] - 4.0 / 3.0).abs() < 1e-12 && (z[1] - 7.0 / 3.0).abs() < 1e-12);
}

#[test]
fn nonnegative_q_needs_no_pivots() {
    let (out, _) = solve_text("trivial", "{\"M\": [[1, -3], [2, 0]], \"q\": [0, 2]}");
    assert_eq!(out.status.code(), Some(0));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pivots"], 0);
    assert_eq!(json_vec(&v["z"]), vec![0.0, 0.0]);
    assert_eq!(json_vec(&v["w"]), vec![0.0, 2.0]);
}

#[test]
fn infeasible_problem_exits_1_with_ray_termination() {
    // w2 = -z1 - 1 < 0 for all z >= 0; M is skew (copositive-plus).
    let (out, _) = solve_text("ray", "{\"M\": [[0, 1], [-1, 0]], \"q\": [-1, -1]}");
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(v["status"], "ray_termination");
    assert!(v["pivots"].as_u64().unwrap() >= 1);
}

/// Murty's exponential example for Lemke's method: 1 on the diagonal, 2 on one side of it,
/// q = -1 (a P-matrix: the solution is unique). All q_i tie in the first ratio test, and this
/// solver breaks ties by the lowest index, so the exponential orientation is 2 *below* the
/// diagonal, solved by z = e_1, w = (0, 1, .., 1); its transpose (2 above) takes 2 pivots.
fn murty(n: usize, two_below: bool) -> (Vec<Vec<f64>>, Vec<f64>) {
    let m = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    if i == j {
                        1.0
                    } else if (i > j) == two_below {
                        2.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    (m, vec![-1.0; n])
}

/// Murty's n = 14 example needs 2^14 - 1 = 16 383 pivots: the old fixed limit of 10 000 stopped
/// it; the default limit, max(10 000, 2^(n+1)), solves it, and `--max-pivots` sets the limit.
#[test]
fn the_pivot_limit_scales_with_the_problem_and_max_pivots_sets_it() {
    let n = 14;
    let (m, q) = murty(n, true);
    let guard = Remove(temp_file("murty", &problem_json(&m, &q)));
    let out = solve(&guard.0);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "solved");
    check_solution(&m, &q, &v);
    let z = json_vec(&v["z"]);
    assert!(
        (z[0] - 1.0).abs() < 1e-9 && z[1..].iter().all(|x| x.abs() < 1e-9),
        "{z:?}"
    );
    let pivots = v["pivots"].as_u64().unwrap();
    assert!(pivots > 10_000 && pivots < 1 << (n + 1), "{pivots} pivots");
    // The old limit reproduced with the flag: stopped, exit 1.
    let out = solve_with(&guard.0, &["--max-pivots", "10000"]);
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "pivot_limit");
    assert_eq!(v["pivots"], 10_000);
    // Enough pivots by the flag also solve it.
    let out = solve_with(&guard.0, &["--max-pivots", &pivots.to_string()]);
    assert_eq!(out.status.code(), Some(0));
    for bad in ["0", "-5", "many"] {
        let out = solve_with(&guard.0, &["--max-pivots", bad]);
        assert_eq!(out.status.code(), Some(2), "--max-pivots {bad}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("max-pivots"));
    }
    // The transpose is easy for Lemke: z = e_n after 2 pivots.
    let (mt, q) = murty(n, false);
    let (out, _) = solve_text("murty-t", &problem_json(&mt, &q));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (out.status.code(), v["pivots"].as_u64()),
        (Some(0), Some(2))
    );
    check_solution(&mt, &q, &v);
    assert!((json_vec(&v["z"])[n - 1] - 1.0).abs() < 1e-9);
}

#[test]
fn malformed_files_exit_2_with_a_message() {
    let cases = [
        (
            "nonsquare",
            "{\"M\": [[1, 2, 3], [4, 5, 6]], \"q\": [1, 2]}",
            "M is 2x3, not square",
        ),
        (
            "qlen",
            "{\"M\": [[1, 0], [0, 1]], \"q\": [1, 2, 3]}",
            "q has length 3 but M is 2x2",
        ),
        (
            "nan",
            "{\"M\": [[1, \"NaN\"], [0, 1]], \"q\": [1, 2]}",
            "M[0][1] is NaN",
        ),
        (
            "inf",
            "{\"M\": [[1, 0], [0, 1]], \"q\": [\"Infinity\", 2]}",
            "q[0] is inf",
        ),
        (
            "neginf",
            "{\"M\": [[1, 0], [0, \"-inf\"]], \"q\": [1, 2]}",
            "M[1][1] is -inf",
        ),
        (
            "string",
            "{\"M\": [[1, 0], [0, \"x\"]], \"q\": [1, 2]}",
            "M[1][1] is the string \"x\", not a number",
        ),
        (
            "null",
            "{\"M\": [[1, 0], [0, 1]], \"q\": [1, null]}",
            "q[1] is null, not a number",
        ),
        ("huge", "{\"M\": [[1e999]], \"q\": [1]}", "out of range"),
        (
            "ragged",
            "{\"M\": [[1, 0], [0]], \"q\": [1, 2]}",
            "M row 1 has 1 entries but row 0 has 2",
        ),
        ("missing", "{\"M\": [[1]]}", "missing field \"q\""),
        ("notjson", "M = [[1]], q = [1]", "not valid JSON"),
        (
            "truncated",
            "{\"M\": [[1, 0], [0, 1]], \"q\": [1,",
            "not valid JSON",
        ),
        ("empty", "", "not valid JSON"),
        ("array", "[1, 2]", "expected a JSON object"),
    ];
    for (tag, text, message) in cases {
        let (out, path) = solve_text(tag, text);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{tag}: stderr {stderr}");
        assert!(
            stderr.contains(message),
            "{tag}: stderr {stderr:?} lacks {message:?}"
        );
        assert!(
            stderr.contains(&path.display().to_string()),
            "{tag}: file not named: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{tag}: {stderr}");
        assert!(out.stdout.is_empty(), "{tag}: nothing on stdout");
    }
    // A file that does not exist.
    let path =
        std::env::temp_dir().join(format!("ctopt_lcp_cli_{}_absent.json", std::process::id()));
    let out = solve(&path);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr.contains(&path.display().to_string()) && stderr.contains("cannot read"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"));
}

#[test]
fn degenerate_grasp_lcp_is_solved_by_the_steppers_fallback_and_not_by_plain_lemke() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../simulator/tests/data/grasp_lcp.json"
    ));
    let data: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let m: Vec<Vec<f64>> = data["M"].as_array().unwrap().iter().map(json_vec).collect();
    let q = json_vec(&data["q"]);
    let out = solve(path);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(v["status"], "solved");
    assert_eq!(v["regularized"], true);
    check_solution(&m, &q, &v);

    let plain = solve_with(path, &["--regularization", "0"]);
    assert_eq!(plain.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&plain.stdout).expect("stdout is JSON");
    assert_eq!(v["status"], "ray_termination");
    assert_eq!(v["regularized"], false);

    let bad = solve_with(path, &["--regularization", "nan"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--regularization"));
}
