//! Throughput of the local sweep runner: 24 brick_pt pushes (0.25-2 m, about 0.2 s each: plan,
//! LCP replay, MCAP, result), run with 1 worker and with every core, three interleaved rounds
//! into fresh folders; prints the median jobs per second of each and their ratio.
//! Run with `cargo bench -p harness --bench sweep`.

use harness::sweep::{local, prepare, Sweep};
use std::path::Path;

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let tmp = std::env::temp_dir().join(format!("ctopt-sweep-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir_all(&tmp).expect("temporary folder");
    let task = Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/brick_pt.toml");
    let file = tmp.join("push.toml");
    let jobs = 24;
    std::fs::write(
        &file,
        format!(
            "task = \"{}\"\n[[vary]]\nkey = \"final.q.x\"\nrange = {{ from = 0.25, to = 2.0, count = {jobs} }}\n[validate]\nengines = [\"lcp\"]\n",
            task.display()
        ),
    )
    .expect("sweep file");
    let sweep = Sweep::load(&file).expect("sweep");
    let mut rates: Vec<(usize, Vec<f64>)> = vec![(1, vec![]), (cores, vec![])];
    for round in 0..3 {
        for (threads, r) in rates.iter_mut() {
            let dir = tmp.join(format!("r{round}-t{threads}"));
            prepare(&sweep, &dir).expect("sweep folder");
            let st = local::run(&dir, &sweep.manifest, *threads, false).expect("run");
            assert_eq!(st.ran.len(), jobs);
            assert!(st.errors.is_empty(), "{:?}", st.errors);
            r.push(jobs as f64 / st.wall_time_s);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let one = median(&mut rates[0].1);
    let all = median(&mut rates[1].1);
    println!("sweep runner, {jobs} brick_pt jobs (plan + lcp replay), median of 3 rounds:");
    println!("  1 worker:   {one:.2} jobs/s");
    println!(
        "  {cores} workers:  {all:.2} jobs/s  ({:.2}x one worker, on {cores} cores)",
        all / one
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
