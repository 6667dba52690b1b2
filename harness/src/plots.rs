//! SVG plots of a plan: states, inputs, contact forces and the mode sequence (like the
//! paper's Figures 6 and 8).

use optimizer::transcription::Plan;
use plotters::prelude::*;
use robots::{ContactMode, LimitMode};
use std::path::Path;

const W: u32 = 900;
const H: u32 = 420;

fn palette(i: usize) -> RGBColor {
    const C: [RGBColor; 10] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    C[i % C.len()]
}

/// Line plot of several named series over time, written atomically.
fn lines(
    path: &Path,
    title: &str,
    ylabel: &str,
    t: &[f64],
    series: &[(String, Vec<f64>)],
) -> Result<(), String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, s) in series {
            for &v in s.iter().filter(|v| v.is_finite()) {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(1e-6);
        let (t0, t1) = (
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(1.0).max(1e-9),
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(ylabel)
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (name, s)) in series.iter().enumerate() {
            let c = palette(i);
            chart
                .draw_series(LineSeries::new(
                    t.iter().copied().zip(s.iter().copied()),
                    c.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    crate::io::write_atomic(path, svg.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// One row per contact and joint limit, one coloured cell per interval (paper Fig. 6).
fn modes_chart(path: &Path, model: &robots::Model, p: &Plan) -> Result<(), String> {
    let rows: Vec<String> = model
        .contacts
        .iter()
        .map(|c| c.name.clone())
        .chain(
            model
                .limits
                .iter()
                .map(|l| format!("{} {:?}", model.joints[l.joint].name, l.side).to_lowercase()),
        )
        .chain(model.clutches.iter().map(|c| format!("clutch {c}")))
        .collect();
    let nk = p.modes.len();
    let mut svg = String::new();
    {
        let height = 80 + 22 * rows.len() as u32;
        let root = SVGBackend::with_string(&mut svg, (W, height.max(160))).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let t1 = p.t.last().copied().unwrap_or(1.0).max(1e-9);
        // The left 30% of the x range holds the row names.
        let x0 = -0.3 * t1;
        let mut chart = ChartBuilder::on(&root)
            .caption("mode sequence (separated white, sticking blue, sliding+ orange, sliding- red, at limit black, clutch engaged green)", ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(10)
            .build_cartesian_2d(x0..t1, 0.0..rows.len() as f64)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .disable_y_axis()
            .x_desc("time (s)")
            .x_label_formatter(&|x| {
                if *x >= 0.0 {
                    format!("{x:.2}")
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(rows.iter().enumerate().map(|(i, name)| {
                Text::new(
                    name.clone(),
                    (x0, i as f64 + 0.65),
                    ("sans-serif", 13).into_font(),
                )
            }))
            .map_err(|e| e.to_string())?;
        let mut cells = Vec::new();
        for k in 0..nk {
            let (a, b) = (p.t[k], p.t[k + 1]);
            for (c, m) in p.modes[k].contacts.iter().enumerate() {
                let col = match m {
                    ContactMode::Separated => WHITE,
                    ContactMode::Sticking => RGBColor(31, 119, 180),
                    ContactMode::SlidingPositive => RGBColor(255, 127, 14),
                    ContactMode::SlidingNegative => RGBColor(214, 39, 40),
                };
                cells.push(Rectangle::new(
                    [(a, c as f64 + 0.1), (b, c as f64 + 0.9)],
                    col.filled(),
                ));
            }
            for (l, m) in p.modes[k].limits.iter().enumerate() {
                let y = (model.n_contacts() + l) as f64;
                let col = if *m == LimitMode::AtLimit {
                    BLACK
                } else {
                    WHITE
                };
                cells.push(Rectangle::new([(a, y + 0.1), (b, y + 0.9)], col.filled()));
            }
            // Interval k runs with knot k+1's engagement, as the dynamics do.
            for (j, &c) in p.clutch.get(k + 1).into_iter().flatten().enumerate() {
                let y = (model.n_contacts() + model.n_limits() + j) as f64;
                let col = if c >= 0.5 {
                    RGBColor(44, 160, 44)
                } else {
                    WHITE
                };
                cells.push(Rectangle::new([(a, y + 0.1), (b, y + 0.9)], col.filled()));
            }
        }
        chart.draw_series(cells).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    crate::io::write_atomic(path, svg.as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}

/// Write states.svg, velocities.svg, inputs.svg, forces.svg and modes.svg into `out`.
pub fn plan_plots(model: &robots::Model, p: &Plan, out: &Path) -> Result<(), String> {
    let n = p.coordinates.len();
    let col = |rows: &[Vec<f64>], i: usize| rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
    let qs: Vec<(String, Vec<f64>)> = (0..n)
        .map(|i| (p.coordinates[i].clone(), col(&p.q, i)))
        .collect();
    lines(&out.join("states.svg"), "positions q", "q", &p.t, &qs)?;
    let vs: Vec<(String, Vec<f64>)> = (0..n)
        .map(|i| (p.coordinates[i].clone(), col(&p.v, i)))
        .collect();
    lines(&out.join("velocities.svg"), "velocities v", "v", &p.t, &vs)?;
    let ti = &p.t[1..];
    let us: Vec<(String, Vec<f64>)> = model
        .actuators
        .iter()
        .enumerate()
        .map(|(i, a)| (a.name.clone(), col(&p.u, i)))
        .collect();
    lines(
        &out.join("inputs.svg"),
        "inputs u (held over each interval)",
        "u",
        ti,
        &us,
    )?;
    let mut fs: Vec<(String, Vec<f64>)> = Vec::new();
    for (c, ct) in model.contacts.iter().enumerate() {
        fs.push((
            format!("{} normal", ct.name),
            p.lambda.iter().map(|l| l[c][0]).collect(),
        ));
        fs.push((
            format!("{} tangential", ct.name),
            p.lambda.iter().map(|l| l[c][1]).collect(),
        ));
    }
    lines(&out.join("forces.svg"), "contact forces", "N", ti, &fs)?;
    modes_chart(&out.join("modes.svg"), model, p)
}
