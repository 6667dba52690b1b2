//! Print every contact's signed distance and the gravity torques at given configurations:
//! `cargo run --release -p robots --example contact_probe -- MODEL q0,q1,... [q0,q1,...]`
use robots::{dynamics, resolve, Workspace};

fn main() {
    if let Err(e) = run() {
        eprintln!("contact_probe: {e}");
        std::process::exit(2);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().collect();
    let name = args
        .get(1)
        .ok_or("usage: contact_probe MODEL q0,q1,... [q0,q1,...]")?;
    let model = resolve(name).map_err(|e| format!("{name}: {e}"))?;
    for spec in &args[2..] {
        let q: Vec<f64> = spec
            .split(',')
            .map(|s| {
                s.trim()
                    .parse()
                    .map_err(|e| format!("'{s}' in '{spec}': {e}"))
            })
            .collect::<Result<_, _>>()?;
        if q.len() != model.dof() {
            return Err(format!(
                "'{spec}' has {} values; {} has {} coordinates ({})",
                q.len(),
                model.name,
                model.dof(),
                model.coordinates().join(", ")
            ));
        }
        let mut ws = Workspace::<f64>::new(&model);
        ws.update(&model, &q);
        println!("q = {q:?}");
        for c in 0..model.n_contacts() {
            let f = model.contact_frame(&ws, c);
            println!(
                "  {:<18} phi {:+.3e}  normal ({:+.3}, {:+.3})  point ({:+.4}, {:+.4})",
                model.contacts[c].name, f.phi, f.normal.x, f.normal.z, f.point_a.x, f.point_a.z
            );
        }
        let mut g = vec![0.0; model.dof()];
        dynamics::bias(&model, &mut ws, &vec![0.0; model.dof()], &mut g);
        println!(
            "  G(q) = {:?}",
            g.iter()
                .map(|x| (x * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
    Ok(())
}
