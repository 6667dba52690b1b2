//! `ctopt simulate`: open-loop rollout in the Stewart-Trinkle LCP time-stepper.

use crate::io::write_json;
use simulator::rollout::InputSchedule;
use simulator::stepper::StepperSettings;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `ctopt simulate`.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Built-in model name or path to a model's companion `.toml` file.
    pub model: String,
    /// Initial configuration, comma-separated, one value per coordinate (default: the
    /// model's home pose, resting on its surfaces; `ctopt model inspect` prints it).
    #[arg(long, value_name = "Q,Q,...", allow_hyphen_values = true)]
    pub q0: Option<String>,
    /// Initial velocities, comma-separated (default: zeros).
    #[arg(long, value_name = "V,V,...", allow_hyphen_values = true)]
    pub v0: Option<String>,
    /// Set one initial coordinate by name, e.g. `--set base_z=0.3` (repeatable; applied
    /// after --q0).
    #[arg(long = "set", value_name = "NAME=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Inputs: `zero`, `constant:U,U,...` (one value per actuator), or a JSON file with
    /// `{"u": [[...], ...]}` (one input vector per step, e.g. a plan.json; the last is held).
    #[arg(long, default_value = "zero", allow_hyphen_values = true)]
    pub input: String,
    /// Time step in seconds (positive).
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub dt: f64,
    /// Duration in seconds (positive; rounded to a whole number of steps).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Start even when a contact begins more than 1e-6 m inside its surface (the stepper
    /// then pushes it out within one step, at about depth / dt). Without it such a start is
    /// an error naming the contact and its depth.
    #[arg(long)]
    pub allow_penetration: bool,
    /// Where to write the trajectory JSON (`t`, `q`, `v`, `u`, `modes`, forces).
    #[arg(long, default_value = "trajectory.json")]
    pub out: PathBuf,
    /// Also write the LCP of these steps (0-based, repeatable) as JSON next to --out, for
    /// `ctopt lcp solve`. A failing step's LCP is always written.
    #[arg(long = "dump-lcp", value_name = "STEP")]
    pub dump_lcp: Vec<usize>,
    /// Where each step evaluates the model: `start` (semi-implicit at q_k, one LCP per step)
    /// or `end` (backward Euler at q_k+1 by fixed-point iteration, the planner's
    /// discretisation, eq. 7; what `ctopt validate` replays with by default).
    #[arg(long, default_value = "start")]
    pub evaluation: String,
}

fn parse_list(s: &str, what: &str, n: usize) -> Result<Vec<f64>, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    let v = v.map_err(|e| format!("--{what} '{s}': {e}"))?;
    if v.len() != n {
        return Err(format!(
            "--{what} has {} values; the model needs {n}",
            v.len()
        ));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(format!(
            "--{what}: the value at position {i} ({}) is not finite",
            v[i]
        ));
    }
    Ok(v)
}

/// The input kinds `--input` knows, for messages.
const INPUT_KINDS: &str = "zero, constant:U,..., FILE.json";

fn inputs(spec: &str, nu: usize) -> Result<InputSchedule, String> {
    if spec == "zero" {
        return Ok(InputSchedule::Zero);
    }
    if let Some(rest) = spec.strip_prefix("constant:") {
        return Ok(InputSchedule::Constant(parse_list(
            rest,
            "input constant",
            nu,
        )?));
    }
    let exists = std::path::Path::new(spec).exists();
    if !exists {
        // `kind:values` with a kind that is not one of ours is a misspelt kind, not a file.
        if let Some((kind, _)) = spec.split_once(':') {
            return Err(format!(
                "--input {spec}: unknown input kind '{kind}' (known: {INPUT_KINDS})"
            ));
        }
        return Err(format!(
            "--input {spec}: no such file, and not an input kind (known: {INPUT_KINDS})"
        ));
    }
    let text =
        std::fs::read_to_string(spec).map_err(|e| format!("--input {spec}: cannot read: {e}"))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("--input {spec}: not JSON: {e}"))?;
    let rows = json
        .get("u")
        .unwrap_or(&json)
        .as_array()
        .ok_or_else(|| format!("--input {spec}: expected {{\"u\": [[...], ...]}}"))?;
    let mut us = Vec::with_capacity(rows.len());
    for (k, r) in rows.iter().enumerate() {
        let row: Option<Vec<f64>> = r
            .as_array()
            .map(|a| a.iter().filter_map(|x| x.as_f64()).collect());
        match row {
            Some(row) if row.len() == nu && row.iter().all(|x| x.is_finite()) => us.push(row),
            _ => {
                return Err(format!(
                    "--input {spec}: u[{k}] is not a list of {nu} finite numbers"
                ))
            }
        }
    }
    if us.is_empty() {
        return Err(format!("--input {spec}: no inputs"));
    }
    Ok(InputSchedule::PerStep(us))
}

/// The most steps one rollout may take (its trajectory is kept in memory).
const MAX_STEPS: usize = 10_000_000;

pub fn run(a: &SimulateArgs) -> ExitCode {
    match run_inner(a) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ctopt simulate: {e}");
            ExitCode::from(2)
        }
    }
}

fn run_inner(a: &SimulateArgs) -> Result<(), String> {
    let model = robots::resolve(&a.model).map_err(|e| e.to_string())?;
    let n = model.dof();
    let mut q0 = match &a.q0 {
        Some(s) => parse_list(s, "q0", n)?,
        None => model.home(),
    };
    for s in &a.set {
        let (name, val) = s
            .split_once('=')
            .ok_or_else(|| format!("--set '{s}': expected NAME=VALUE"))?;
        let i = model.coordinate(name).ok_or_else(|| {
            format!(
                "--set '{s}': the model has no coordinate '{name}' (it has {})",
                model.coordinates().join(", ")
            )
        })?;
        q0[i] = val
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("--set '{s}': '{val}' is not a finite number"))?;
    }
    let v0 = match &a.v0 {
        Some(s) => parse_list(s, "v0", n)?,
        None => vec![0.0; n],
    };
    if !(a.dt > 0.0 && a.dt.is_finite()) {
        return Err(format!("--dt: {} is not a positive step", a.dt));
    }
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        return Err(format!(
            "--duration: {} is not a positive duration",
            a.duration
        ));
    }
    let steps = (a.duration / a.dt).round().max(1.0);
    if steps > MAX_STEPS as f64 {
        return Err(format!(
            "--duration {:e} / --dt {:e} is {steps:.3e} steps; at most {MAX_STEPS} are supported",
            a.duration, a.dt
        ));
    }
    let steps = steps as usize;
    // The stepper's phi/h term pushes a penetrating contact out within one step, at a large,
    // non-physical velocity: such a start is refused unless asked for.
    let tol = robots::PENETRATION_TOLERANCE;
    let deep = model.penetrations(&q0, tol);
    if let Some(p) = deep.first() {
        if !a.allow_penetration {
            let start = if a.q0.is_some() || !a.set.is_empty() {
                "the start (--q0 / --set)"
            } else {
                "the model's default start (zeros clamped into the limits: it has no home pose)"
            };
            let others = match deep.len() {
                1 => String::new(),
                k => format!(" (the deepest of {k} penetrating contacts)"),
            };
            return Err(format!(
                "{start} puts contact '{}' {:.3e} m inside its surface{others}; at most {tol:e} m \
                 is allowed. Give a start with every contact outside its surface, or pass \
                 --allow-penetration",
                p.name, p.depth
            ));
        }
        for p in &deep {
            eprintln!(
                "ctopt simulate: warning: contact '{}' starts {:.3e} m inside its surface; the \
                 first step pushes it out at about {:.2e} m/s",
                p.name,
                p.depth,
                p.depth / a.dt
            );
        }
    }
    let sched = inputs(&a.input, model.n_inputs())?;
    let t0 = std::time::Instant::now();
    let dump_dir = a
        .out
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map(|d| d.to_path_buf())
        .unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&dump_dir)
        .map_err(|e| format!("{}: cannot create: {e}", dump_dir.display()))?;
    let evaluation = match a.evaluation.as_str() {
        "start" => simulator::stepper::Evaluation::Start,
        "end" => simulator::stepper::Evaluation::End,
        other => {
            return Err(format!(
                "--evaluation: '{other}' is neither 'start' nor 'end'"
            ))
        }
    };
    let settings = StepperSettings {
        dump_dir: Some(dump_dir),
        dump_steps: a.dump_lcp.clone(),
        evaluation,
        ..Default::default()
    };
    let mut stepper = simulator::stepper::Stepper::new(model.clone(), settings);
    let r = simulator::rollout::simulate_with(&mut stepper, &q0, &v0, &sched, a.dt, steps)
        .map_err(|e| e.to_string())?;
    for k in a.dump_lcp.iter().filter(|k| **k < steps) {
        eprintln!(
            "step {k}: LCP written to {}",
            stepper.dump_path(*k).display()
        );
    }
    let wall = t0.elapsed().as_secs_f64();
    write_json(&a.out, &r)?;
    let active = r
        .modes
        .iter()
        .map(|m| {
            m.contacts
                .iter()
                .filter(|c| **c != robots::ContactMode::Separated)
                .count()
        })
        .sum::<usize>();
    let e = r.energies(&model);
    println!(
        "{}: {} steps of {} s in {:.3} ms ({:.0} steps/s); contact-steps active {}; max LCP size {}; pivots {}; energy {:.4} -> {:.4} J; wrote {}",
        model.name,
        steps,
        a.dt,
        wall * 1e3,
        steps as f64 / wall,
        active,
        r.lcp_size.iter().max().unwrap_or(&0),
        r.pivots.iter().sum::<usize>(),
        e[0],
        e[e.len() - 1],
        a.out.display()
    );
    Ok(())
}
