//! The summary of a sweep folder from whatever finished (`ctopt sweep collect`, also the end
//! of every local run): `summary.csv` (one row per job), `report.md` (the best strictly
//! feasible optimum of every point, how many starts reached it, failures) and SVG plots of
//! the best objective and the success rate against each numeric swept key.

use super::job::JobResult;
use super::Manifest;
use crate::io::write_atomic;
use std::collections::BTreeMap;
use std::path::Path;

/// The best job of one point.
#[derive(Clone, Debug, PartialEq)]
pub struct PointBest {
    pub point: usize,
    /// The job with the least objective among the point's strictly feasible optima.
    pub best: Option<usize>,
    pub objective: Option<f64>,
    /// Starts whose strictly feasible optimum equals the best within `objective_rel_tol`.
    pub reached: usize,
    /// Starts that ended at a strictly feasible optimum, and starts that finished.
    pub feasible: usize,
    pub finished: usize,
}

/// A sweep folder's results.
#[derive(Clone, Debug)]
pub struct Collected {
    pub manifest: Manifest,
    /// Per job (manifest order): its result, None when it has not finished.
    pub results: Vec<Option<JobResult>>,
    pub points: Vec<PointBest>,
}

impl Collected {
    /// Read every job's result.
    pub fn read(dir: &Path) -> Result<Collected, String> {
        let manifest = Manifest::read(dir)?;
        let results = manifest
            .jobs
            .iter()
            .map(|j| JobResult::read(dir, j.id))
            .collect::<Result<Vec<_>, _>>()?;
        let npoints = manifest.jobs.iter().map(|j| j.point + 1).max().unwrap_or(0);
        let lim = &manifest.limits;
        let points = (0..npoints)
            .map(|p| {
                let rs: Vec<&JobResult> = results
                    .iter()
                    .flatten()
                    .filter(|r| manifest.jobs[r.id].point == p)
                    .collect();
                let ok: Vec<(usize, f64)> = rs
                    .iter()
                    .filter(|r| r.feasible_optimum(lim.max_residual))
                    .filter_map(|r| r.summary.as_ref().map(|s| (r.id, s.objective)))
                    .collect();
                let best = ok.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
                let reached = best.map_or(0, |(_, f)| {
                    let tol = lim.objective_rel_tol * f.abs().max(1e-6);
                    ok.iter().filter(|(_, g)| g - f <= tol).count()
                });
                PointBest {
                    point: p,
                    best: best.map(|b| b.0),
                    objective: best.map(|b| b.1),
                    reached,
                    feasible: ok.len(),
                    finished: rs.len(),
                }
            })
            .collect();
        Ok(Collected {
            manifest,
            results,
            points,
        })
    }

    /// Jobs without a result.
    pub fn missing(&self) -> Vec<usize> {
        (0..self.results.len())
            .filter(|&i| self.results[i].is_none())
            .collect()
    }
}

/// A parameter value as a CSV or table cell: strings bare, other values as TOML writes them.
pub fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(x: Option<f64>) -> String {
    // Debug: the shortest text that reads back to the same f64, in exponent form when small.
    x.map(|x| format!("{x:?}")).unwrap_or_default()
}

/// `summary.csv`: one row per job of the manifest (unfinished ones with status `missing`).
pub fn summary_csv(c: &Collected) -> String {
    let m = &c.manifest;
    let mut head: Vec<String> = ["id", "point", "start", "seed"].map(String::from).to_vec();
    head.extend(m.keys.iter().cloned());
    head.extend(
        [
            "status",
            "objective",
            "iterations",
            "solve_time_s",
            "wall_time_s",
            "max_residual",
            "dynamics",
            "complementarity",
            "penetration",
            "friction_cone",
            "joint_limits",
        ]
        .map(String::from),
    );
    for e in &m.limits.engines {
        head.push(format!("{e}_drift_max"));
        head.push(format!("{e}_drift_final"));
        head.push(format!("{e}_mode_agreement"));
    }
    head.extend(
        [
            "validation_pass",
            "feasible_optimum",
            "best",
            "plan_modes",
            "error",
        ]
        .map(String::from),
    );
    let mut out = head
        .iter()
        .map(|h| csv_field(h))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    let best: Vec<Option<usize>> = c.points.iter().map(|p| p.best).collect();
    for (j, r) in m.jobs.iter().zip(&c.results) {
        let mut row: Vec<String> = vec![
            j.id.to_string(),
            j.point.to_string(),
            j.start.to_string(),
            j.seed.map(|s| s.to_string()).unwrap_or_default(),
        ];
        row.extend(j.params.iter().map(cell));
        let s = r.as_ref().and_then(|r| r.summary.as_ref());
        let status = match (r, s) {
            (None, _) => "missing".to_string(),
            (Some(_), None) => "error".to_string(),
            (_, Some(s)) => s.status.clone(),
        };
        row.push(status);
        row.push(num(s.map(|s| s.objective)));
        row.push(s.map(|s| s.iterations.to_string()).unwrap_or_default());
        row.push(num(s.map(|s| s.solve_time_s)));
        row.push(num(r.as_ref().map(|r| r.wall_time_s)));
        row.push(num(s.map(|s| s.max_residual)));
        let res = s.map(|s| &s.residuals);
        row.push(num(res.map(|x| x.dynamics)));
        row.push(num(res.map(|x| x.complementarity)));
        row.push(num(res.map(|x| x.penetration)));
        row.push(num(res.map(|x| x.friction_cone)));
        row.push(num(res.map(|x| x.joint_limits)));
        for e in &m.limits.engines {
            let es = s.and_then(|s| s.engines.get(e));
            row.push(num(es.and_then(|x| x.drift_max)));
            row.push(num(es.and_then(|x| x.drift_final)));
            row.push(num(es.and_then(|x| x.mode_agreement)));
        }
        row.push(
            r.as_ref()
                .and_then(|r| r.validation_pass)
                .map(|b| b.to_string())
                .unwrap_or_default(),
        );
        row.push(
            r.as_ref()
                .map(|r| r.feasible_optimum(m.limits.max_residual).to_string())
                .unwrap_or_default(),
        );
        row.push((best[j.point] == Some(j.id)).to_string());
        row.push(r.as_ref().and_then(|r| r.modes.clone()).unwrap_or_default());
        row.push(r.as_ref().and_then(|r| r.error.clone()).unwrap_or_default());
        out.push_str(
            &row.iter()
                .map(|f| csv_field(f))
                .collect::<Vec<_>>()
                .join(","),
        );
        out.push('\n');
    }
    out
}

/// A file-name form of a key: `final.q.x` -> `final_q_x`.
fn slug(key: &str) -> String {
    key.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// The numeric value of a parameter (integers and floats).
fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The plots of each numeric key: best objective per point and success rate (jobs at a
/// strictly feasible optimum / jobs finished) against the key's value, one line per value of
/// the other keys. Returns the file names written.
fn plots(c: &Collected, dir: &Path) -> Result<Vec<String>, String> {
    let m = &c.manifest;
    let mut files = Vec::new();
    // The point's parameters, from its first job.
    let mut point_params: BTreeMap<usize, &Vec<toml::Value>> = BTreeMap::new();
    for j in &m.jobs {
        point_params.entry(j.point).or_insert(&j.params);
    }
    for (k, key) in m.keys.iter().enumerate() {
        if !point_params.values().all(|p| as_f64(&p[k]).is_some()) {
            continue;
        }
        let others = |p: &Vec<toml::Value>| -> String {
            let o: Vec<String> = m
                .keys
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(i, kk)| format!("{kk} = {}", cell(&p[i])))
                .collect();
            if o.is_empty() {
                "best of the starts".into()
            } else {
                o.join(", ")
            }
        };
        let mut objective: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        let mut success: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for pb in &c.points {
            let p = point_params[&pb.point];
            let x = as_f64(&p[k]).expect("checked numeric");
            let label = others(p);
            // A point without a strictly feasible optimum has no objective to draw.
            let line = objective.entry(label.clone()).or_default();
            if let Some(f) = pb.objective {
                line.push((x, f));
            }
            if pb.finished > 0 {
                success
                    .entry(label)
                    .or_default()
                    .push((x, pb.feasible as f64 / pb.finished as f64));
            }
        }
        let sorted = |m: BTreeMap<String, Vec<(f64, f64)>>| -> Vec<(String, Vec<(f64, f64)>)> {
            m.into_iter()
                .map(|(l, mut v)| {
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                    (l, v)
                })
                .collect()
        };
        let name = format!("objective_vs_{}.svg", slug(key));
        crate::plots::lines_xy(
            &dir.join(&name),
            &format!("best strictly feasible objective against {key}"),
            key,
            "objective",
            &sorted(objective),
            true,
        )?;
        files.push(name);
        let name = format!("success_vs_{}.svg", slug(key));
        crate::plots::lines_xy(
            &dir.join(&name),
            &format!("fraction of jobs at a strictly feasible optimum against {key}"),
            key,
            "success rate",
            &sorted(success),
            true,
        )?;
        files.push(name);
    }
    Ok(files)
}

/// `report.md`.
fn report_md(c: &Collected, plots: &[String]) -> String {
    let m = &c.manifest;
    let finished = c.results.iter().flatten().count();
    let feasible = c
        .results
        .iter()
        .flatten()
        .filter(|r| r.feasible_optimum(m.limits.max_residual))
        .count();
    let mut s = String::new();
    s.push_str(&format!("# Sweep: {}\n\n", m.sweep_file));
    if let Some(d) = &m.description {
        s.push_str(&format!("{d}\n\n"));
    }
    s.push_str(&format!(
        "Base task `{}`; {} points x {} starts = {} jobs; {finished} finished, {} missing; \
         {feasible} at a strictly feasible optimum (status optimal, every residual <= {:.0e}). \
         Engines: {}. Seed {}; starts after the first perturb the guess by q +- {}, v +- {} \
         (`[guess.perturb]` in each job's task.toml).\n\n",
        m.task,
        c.points.len(),
        m.starts,
        m.jobs.len(),
        m.jobs.len() - finished,
        m.limits.max_residual,
        m.limits.engines.join(", "),
        m.seed,
        m.perturb.q,
        m.perturb.v,
    ));
    s.push_str("## Best per point\n\n|");
    for k in &m.keys {
        s.push_str(&format!(" `{k}` |"));
    }
    s.push_str(
        " best objective | best job | starts reaching it | feasible / finished | plan's modes (best job) |\n|",
    );
    for _ in 0..m.keys.len() + 5 {
        s.push_str("---|");
    }
    s.push('\n');
    for pb in &c.points {
        let Some(j) = m.jobs.iter().find(|j| j.point == pb.point) else {
            continue;
        };
        s.push('|');
        for v in &j.params {
            s.push_str(&format!(" {} |", cell(v)));
        }
        match (pb.best, pb.objective) {
            (Some(b), Some(f)) => {
                let modes = c.results[b].as_ref().and_then(|r| r.modes.clone());
                s.push_str(&format!(
                    " {f:.6} | {b:04} | {} of {} | {} / {} | {} |\n",
                    pb.reached,
                    m.starts,
                    pb.feasible,
                    pb.finished,
                    modes.unwrap_or_default()
                ))
            }
            _ => s.push_str(&format!(
                " none | - | 0 of {} | {} / {} | |\n",
                m.starts, pb.feasible, pb.finished
            )),
        }
    }
    let failed: Vec<String> = c
        .results
        .iter()
        .flatten()
        .filter(|r| !r.feasible_optimum(m.limits.max_residual))
        .map(|r| {
            let why = match (&r.summary, &r.error) {
                (_, Some(e)) => format!("error: {e}"),
                (Some(x), None) => {
                    format!("status {}, max residual {:.1e}", x.status, x.max_residual)
                }
                _ => "no result".into(),
            };
            format!("- job {:04} ({}): {why}\n", r.id, m.describe(&m.jobs[r.id]))
        })
        .collect();
    if !failed.is_empty() {
        s.push_str("\n## Jobs not at a strictly feasible optimum\n\n");
        s.extend(failed);
    }
    let missing = c.missing();
    if !missing.is_empty() {
        s.push_str(&format!(
            "\n## Unfinished jobs\n\n{} (re-run the same `ctopt sweep` command, or submit again \
             with `--slurm`: only these run).\n",
            super::slurm::id_ranges(&missing)
        ));
    }
    if !plots.is_empty() {
        s.push_str("\n## Plots\n\n");
        for p in plots {
            s.push_str(&format!("![{p}]({p})\n\n"));
        }
    }
    s.push_str("\nEvery job's files are in `jobs/NNNN/` (task.toml, plan.json, log.txt, validation.json, validation.mcap, result.json); one row per job in `summary.csv`.\n");
    s
}

/// Write `summary.csv`, `report.md` and the plots into `dir`.
pub fn write(dir: &Path, c: &Collected) -> Result<(), String> {
    let csv = dir.join("summary.csv");
    write_atomic(&csv, summary_csv(c).as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", csv.display()))?;
    let files = plots(c, dir)?;
    let md = dir.join("report.md");
    write_atomic(&md, report_md(c, &files).as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", md.display()))
}
