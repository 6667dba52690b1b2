//! `ctopt sweep --slurm` against a real Slurm: tests/slurm/local-cluster.sh starts a one-node
//! cluster on this machine (munged, slurmctld, slurmd), the sweep is submitted as a job array
//! with sbatch, waited for with squeue, collected, and its summary compared with the local
//! runner's on the same sweep. Under CI a cluster that cannot start fails the test with the
//! reason; elsewhere the test is skipped with a message.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// Start the cluster; Err with the reason when it cannot.
fn cluster() -> Result<(), String> {
    let script = e2e::root().join("tests/slurm/local-cluster.sh");
    let o = Command::new("bash")
        .arg(&script)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", script.display()))?;
    if o.status.success() {
        Ok(())
    } else {
        Err(format!(
            "{} failed ({}):\n{}{}",
            script.display(),
            o.status,
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ))
    }
}

fn run(cmd: &mut Command) -> String {
    let o = cmd.output().expect("run ctopt");
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(0), "stdout:\n{out}\nstderr:\n{err}");
    out.into_owned()
}

/// Wait until squeue no longer lists the job (every array task has ended).
fn wait_for(job: &str, dir: &Path, timeout: Duration) {
    let t0 = Instant::now();
    loop {
        let o = Command::new("squeue")
            .args(["-h", "-j", job, "-o", "%i %T"])
            .output()
            .expect("run squeue");
        let listed = String::from_utf8_lossy(&o.stdout).trim().to_string();
        if o.status.success() && listed.is_empty() {
            return;
        }
        assert!(
            t0.elapsed() < timeout,
            "Slurm job {job} still listed after {timeout:?}: {listed}; logs in {}",
            dir.join("slurm").display()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn a_sweep_run_as_a_slurm_job_array_matches_the_local_run() {
    if let Err(why) = cluster() {
        if under_ci() {
            panic!("Slurm could not start, so the Slurm path is untested: {why}");
        }
        eprintln!("skipped: Slurm could not start on this machine: {why}");
        return;
    }
    let dir = e2e::temp_dir("sweep-slurm");
    let file = dir.join("push.toml");
    let task = e2e::root().join("robots/tasks/brick_pt.toml");
    std::fs::write(
        &file,
        format!(
            "task = \"{}\"\nstarts = 2\n[[vary]]\nkey = \"final.q.x\"\nvalues = [0.5, 1.5]\n[validate]\nengines = [\"lcp\"]\n",
            task.display()
        ),
    )
    .unwrap();
    let (local, cluster) = (dir.join("local"), dir.join("cluster"));
    run(e2e::ctopt()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&local));
    let text = run(e2e::ctopt()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&cluster)
        .args(["--slurm", "--throttle", "2", "--time", "00:10:00"]));
    let job = text
        .split_whitespace()
        .skip_while(|w| *w != "array")
        .nth(1)
        .unwrap_or_else(|| panic!("no job id in: {text}"))
        .to_string();
    let script = std::fs::read_to_string(cluster.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3%2"), "{script}");
    wait_for(&job, &cluster, Duration::from_secs(300));
    let text = run(e2e::ctopt().args(["sweep", "collect"]).arg(&cluster));
    assert!(text.contains("4 of 4 jobs finished"), "{text}");
    // Each array task wrote its Slurm log and ran on the node.
    for i in 0..4 {
        let log = cluster.join(format!("slurm/{job}_{i}.out"));
        let t = std::fs::read_to_string(&log).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
        assert!(t.contains(&format!("job {i:04}")), "{}: {t}", log.display());
    }
    let (a, b) = (
        e2e::read_csv(&local.join("summary.csv")),
        e2e::read_csv(&cluster.join("summary.csv")),
    );
    assert_eq!(e2e::without_times(&a), e2e::without_times(&b));
    assert!(a.iter().all(|r| r["status"] == "optimal"), "{a:?}");
    // Submitting again finds nothing left to run.
    let text = run(e2e::ctopt()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&cluster)
        .arg("--slurm"));
    assert!(text.contains("nothing to submit"), "{text}");
}
