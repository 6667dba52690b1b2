//! Times the NLP evaluations of a task: `cargo run --release -p optimizer --example eval_profile -- robots/tasks/hopper.toml [THREADS]`
//! (THREADS: threads of the Hessian evaluation, default the program's).
use optimizer::transcription::{Task, Transcription};
use optimizer::{Nlp, Reformulation};
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).expect("task file");
    let lt = Task::load(std::path::Path::new(&path)).unwrap();
    let mut tr = Transcription::new(&lt).unwrap();
    tr.set_interpolated_guess(&lt).unwrap();
    let mut prog = tr.builder.build(Reformulation::Slack);
    if let Some(t) = std::env::args().nth(2) {
        prog.threads = t.parse().expect("THREADS");
    }
    let (n, m) = (prog.n(), prog.m());
    let mut x = vec![0.0; n];
    prog.initial_point(&mut x);
    for v in x.iter_mut() {
        *v += 0.01;
    }
    let mut c = vec![0.0; m];
    let mut g = vec![0.0; n];
    let mut jv = vec![0.0; prog.jacobian_structure().len()];
    let mut hv = vec![0.0; prog.hessian_structure().len()];
    let lam = vec![0.1; m];
    let reps = 20;
    let t = Instant::now();
    for _ in 0..reps {
        prog.objective(&x);
        prog.constraints(&x, &mut c);
    }
    let tv = t.elapsed().as_secs_f64() / reps as f64;
    let t = Instant::now();
    for _ in 0..reps {
        prog.gradient(&x, &mut g);
        prog.jacobian_values(&x, &mut jv);
    }
    let tj = t.elapsed().as_secs_f64() / reps as f64;
    let t = Instant::now();
    for _ in 0..reps {
        prog.hessian_values(&x, 1.0, &lam, &mut hv);
    }
    let th = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "n {n} m {m} jac nnz {} hess nnz {}, {} Hessian threads: values {:.3} ms, gradient+jacobian {:.3} ms, hessian {:.3} ms",
        jv.len(),
        hv.len(),
        prog.threads,
        tv * 1e3,
        tj * 1e3,
        th * 1e3
    );
}
