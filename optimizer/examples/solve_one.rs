//! `cargo run --release -p optimizer --example solve_one -- hs071 [exact|bfgs] [slack|product|penalty]`
use optimizer::*;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let p = if let Some(n) = a[1].strip_prefix("traj") {
        let mut t = optimizer::problems::TestProblem::new("traj", f64::NAN);
        t.builder = optimizer::problems::synthetic::swing_up(n.parse().unwrap()).builder;
        t
    } else {
        optimizer::problems::by_name(&a[1]).expect("unknown problem")
    };
    let mut st = MpccSettings::default();
    st.sqp.verbose = true;
    if a.get(2).map(|s| s.as_str()) == Some("bfgs") {
        st.sqp.hessian = HessianMode::Bfgs;
    }
    match a.get(3).map(|s| s.as_str()) {
        Some("product") => st.reformulation = Reformulation::Product,
        Some("penalty") => st.reformulation = Reformulation::Penalty,
        _ => {}
    }
    let r = solve_mpcc(&p.builder, &st);
    for s in &r.stages {
        println!("{:?}", s);
    }
    if r.x.len() < 20 {
        println!("x={:?}", r.x);
    }
    println!(
        "{} {:?} f={:.10} f*={} viol={:e}",
        p.name,
        r.status(),
        r.objective,
        p.fstar,
        p.eval_violation(&r.x)
    );
}
