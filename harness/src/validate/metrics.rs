//! Metrics of a trajectory against the plan: drift, constraint violations, mode agreement,
//! energy, work and cost of transport. Everything is recomputed from `q, v, u, lambda` with
//! the robot model; nothing is taken from the optimizer's own numbers.

use super::modes::{agreement, named_runs, run_edit_distance};
use crate::engines::Trajectory;
use robots::{Model, Workspace};
use serde::{Deserialize, Serialize};

/// RMS (over knots) and maximum of an error.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Stat {
    pub rms: f64,
    pub max: f64,
}

impl Stat {
    fn of(x: &[f64]) -> Stat {
        if x.is_empty() {
            return Stat::default();
        }
        let rms = (x.iter().map(|e| e * e).sum::<f64>() / x.len() as f64).sqrt();
        let max = x.iter().fold(0.0f64, |m, e| m.max(e.abs()));
        Stat { rms, max }
    }
}

/// Drift of one coordinate: replayed minus planned, over the knots.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CoordinateDrift {
    pub name: String,
    pub position: Stat,
    pub velocity: Stat,
    /// Replayed minus planned at the last knot.
    pub final_position: f64,
    pub final_velocity: f64,
}

/// Drift of a replay from the plan.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Drift {
    /// Euclidean norm over coordinates of `q_replay - q_plan` at each knot: RMS over knots, max.
    pub position: Stat,
    /// The same for `v`.
    pub velocity: Stat,
    pub per_coordinate: Vec<CoordinateDrift>,
    /// The position-norm threshold of `first_exceed_time`.
    pub threshold: f64,
    /// First knot time at which the position-error norm exceeds `threshold` (None: never).
    pub first_exceed_time: Option<f64>,
    /// Norm of the position (velocity) error at the last knot.
    pub final_position_error: f64,
    pub final_velocity_error: f64,
}

/// Constraint violations of a replayed trajectory (from its q and its forces).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Violations {
    /// max(0, -phi) over knots and contacts (m).
    pub penetration: f64,
    /// max(0, -phi_l) over knots and joint limits.
    pub joint_limits: f64,
    /// max(0, |lambda_t| - mu lambda_n, -lambda_n) over intervals and contacts (N).
    pub friction_cone: f64,
}

/// Agreement of one contact's or joint limit's mode sequence with the plan's.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ModeColumn {
    /// Contact or limit name.
    pub name: String,
    /// "contact" or "limit".
    pub kind: String,
    /// Fraction of intervals whose mode equals the plan's.
    pub agreement: f64,
    /// Levenshtein distance between the planned and replayed run-label sequences.
    pub edit_distance: usize,
    pub plan_runs: Vec<(String, usize)>,
    pub replay_runs: Vec<(String, usize)>,
}

/// Mode-sequence agreement of a replay with the plan.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ModeAgreement {
    /// Fraction of intervals in which every contact and limit mode equals the plan's.
    pub all: f64,
    /// Smallest per-column agreement (1 when there is no contact and no limit).
    pub min: f64,
    /// Sum of the per-column edit distances.
    pub edit_distance: usize,
    pub columns: Vec<ModeColumn>,
}

/// Energy and work along a trajectory.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Energetics {
    /// Total mechanical energy (kinetic + gravitational + elastic, J) at the first and last knot
    /// and its extremes.
    pub initial: f64,
    #[serde(rename = "final")]
    pub last: f64,
    pub min: f64,
    pub max: f64,
    /// Mechanical work of the inputs: sum over intervals of `u_k . (B' v_k+1) h` (J).
    pub work: f64,
    /// `initial + work - final`: what contacts, limits and damping took out (J).
    pub dissipated: f64,
    /// x displacement of the first coordinate (m).
    pub displacement: f64,
    /// Mechanical cost of transport `sum |u_i (B'v)_i| h / (m g |d|)` (paper eq. 37); None when
    /// |d| < 1e-3 m or m g = 0.
    pub cost_of_transport: Option<f64>,
    /// Energy at every knot (not written to validation.json).
    #[serde(skip)]
    pub series: Vec<f64>,
}

/// Drift of `r` from the plan `p` (same number of knots; extra knots of either are ignored).
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN error exceeds any threshold
pub fn drift(model: &Model, p: &Trajectory, r: &Trajectory, threshold: f64) -> Drift {
    let n = p.q.len().min(r.q.len());
    let dof = model.dof();
    let eq_norm = position_errors(p, r);
    let mut ev_norm = Vec::with_capacity(n);
    let mut per_q = vec![Vec::with_capacity(n); dof];
    let mut per_v = vec![Vec::with_capacity(n); dof];
    for k in 0..n {
        for i in 0..dof {
            per_q[i].push(r.q[k][i] - p.q[k][i]);
            per_v[i].push(r.v[k][i] - p.v[k][i]);
        }
        ev_norm.push(error_norm(&p.v[k], &r.v[k]));
    }
    let first = first_exceed(&eq_norm, threshold).map(|k| p.t.get(k).copied().unwrap_or(k as f64));
    let names = model.coordinates();
    Drift {
        position: Stat::of(&eq_norm),
        velocity: Stat::of(&ev_norm),
        per_coordinate: (0..dof)
            .map(|i| CoordinateDrift {
                name: names[i].to_string(),
                position: Stat::of(&per_q[i]),
                velocity: Stat::of(&per_v[i]),
                final_position: per_q[i].last().copied().unwrap_or(0.0),
                final_velocity: per_v[i].last().copied().unwrap_or(0.0),
            })
            .collect(),
        threshold,
        first_exceed_time: first,
        final_position_error: eq_norm.last().copied().unwrap_or(0.0),
        final_velocity_error: ev_norm.last().copied().unwrap_or(0.0),
    }
}

/// Per knot (of those both have), the Euclidean norm over coordinates of `r.q - p.q`.
pub fn position_errors(p: &Trajectory, r: &Trajectory) -> Vec<f64> {
    p.q.iter()
        .zip(&r.q)
        .map(|(a, b)| error_norm(a, b))
        .collect()
}

/// The Euclidean norm of `b - a` (m and rad mixed for positions, as every drift norm is).
pub fn error_norm(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (y - x) * (y - x))
        .sum::<f64>()
        .sqrt()
}

/// The first knot whose error norm exceeds `threshold` (NaN counts as exceeding).
fn first_exceed(norms: &[f64], threshold: f64) -> Option<usize> {
    norms.iter().position(|&e| !(e <= threshold))
}

/// A replay of several periods of `intervals` intervals each: per period the largest
/// position-error norm over its knots (`j * intervals ..= (j + 1) * intervals`), and the
/// period (from 1) holding the first knot whose error exceeds `threshold` (a knot shared by
/// two periods counts in the earlier one).
pub fn period_drift(
    p: &Trajectory,
    r: &Trajectory,
    intervals: usize,
    threshold: f64,
) -> (Vec<f64>, Option<usize>) {
    let norms = position_errors(p, r);
    if intervals == 0 || norms.len() < 2 {
        return (Vec::new(), None);
    }
    let periods = (norms.len() - 1).div_ceil(intervals);
    let per = (0..periods)
        .map(|j| {
            let hi = ((j + 1) * intervals).min(norms.len() - 1);
            norms[j * intervals..=hi]
                .iter()
                .fold(0.0, |a: f64, &x| a.max(x))
        })
        .collect();
    let first = first_exceed(&norms, threshold).map(|k| k.saturating_sub(1) / intervals + 1);
    (per, first)
}

/// Penetration and joint-limit violation from `q`, friction-cone violation from the forces.
pub fn violations(model: &Model, tr: &Trajectory) -> Violations {
    let mut out = Violations::default();
    let mut ws = Workspace::<f64>::new(model);
    let mut phi_l = vec![0.0; model.n_limits()];
    for q in &tr.q {
        ws.update(model, q);
        for c in 0..model.n_contacts() {
            out.penetration = out.penetration.max(-model.contact_frame(&ws, c).phi);
        }
        model.limit_distances(q, &mut phi_l);
        for x in &phi_l {
            out.joint_limits = out.joint_limits.max(-x);
        }
    }
    for (ln, lt) in tr.lambda_n.iter().zip(&tr.lambda_t) {
        for c in 0..model.n_contacts().min(ln.len()).min(lt.len()) {
            out.friction_cone = out
                .friction_cone
                .max(lt[c].abs() - model.contacts[c].mu * ln[c])
                .max(-ln[c]);
        }
    }
    out
}

/// Mode agreement of `r` with the plan `p`, per contact and per joint limit.
pub fn mode_agreement(model: &Model, p: &Trajectory, r: &Trajectory) -> ModeAgreement {
    let n = p
        .contact_modes
        .len()
        .min(r.contact_modes.len())
        .min(p.limit_modes.len())
        .min(r.limit_modes.len());
    let mut columns = Vec::new();
    for (c, ct) in model.contacts.iter().enumerate() {
        let a: Vec<_> = p.contact_modes[..n].iter().map(|m| m[c]).collect();
        let b: Vec<_> = r.contact_modes[..n].iter().map(|m| m[c]).collect();
        columns.push(ModeColumn {
            name: ct.name.clone(),
            kind: "contact".into(),
            agreement: agreement(&a, &b),
            edit_distance: run_edit_distance(&a, &b),
            plan_runs: named_runs(&a),
            replay_runs: named_runs(&b),
        });
    }
    for (l, lim) in model.limits.iter().enumerate() {
        let a: Vec<_> = p.limit_modes[..n].iter().map(|m| m[l]).collect();
        let b: Vec<_> = r.limit_modes[..n].iter().map(|m| m[l]).collect();
        columns.push(ModeColumn {
            name: lim.name(model),
            kind: "limit".into(),
            agreement: agreement(&a, &b),
            edit_distance: run_edit_distance(&a, &b),
            plan_runs: named_runs(&a),
            replay_runs: named_runs(&b),
        });
    }
    let all = if n == 0 {
        1.0
    } else {
        (0..n)
            .filter(|&k| {
                p.contact_modes[k] == r.contact_modes[k] && p.limit_modes[k] == r.limit_modes[k]
            })
            .count() as f64
            / n as f64
    };
    ModeAgreement {
        all,
        min: columns.iter().map(|c| c.agreement).fold(1.0, f64::min),
        edit_distance: columns.iter().map(|c| c.edit_distance).sum(),
        columns,
    }
}

/// Total mechanical energy at each knot ([`robots::dynamics::energies`], a clutched spring with
/// the engagement of the interval ending at the knot).
pub fn energy_series(model: &Model, tr: &Trajectory) -> Vec<f64> {
    robots::dynamics::energies(model, &tr.q, &tr.v, &tr.clutch)
}

/// Energy, work of the inputs and cost of transport of a trajectory (interval `k` lasting
/// `t[k+1] - t[k]`).
pub fn energetics(model: &Model, tr: &Trajectory) -> Energetics {
    let series = energy_series(model, tr);
    let b = model.input_matrix();
    let (mut work, mut abs_work) = (0.0, 0.0);
    for (k, u) in tr.u.iter().enumerate() {
        let (Some(v), Some(t1)) = (tr.v.get(k + 1), tr.t.get(k + 1)) else {
            break;
        };
        let h = t1 - tr.t[k];
        for (j, uj) in u.iter().enumerate() {
            let qdot: f64 = (0..model.dof()).map(|i| b[(i, j)] * v[i]).sum();
            work += uj * qdot * h;
            abs_work += (uj * qdot).abs() * h;
        }
    }
    let displacement = match (tr.q.first(), tr.q.last()) {
        (Some(a), Some(z)) if !a.is_empty() => z[0] - a[0],
        _ => 0.0,
    };
    let mg = model.total_mass() * model.gravity.abs();
    let cost_of_transport =
        (displacement.abs() >= 1e-3 && mg > 0.0).then(|| abs_work / (mg * displacement.abs()));
    let initial = series.first().copied().unwrap_or(0.0);
    let last = series.last().copied().unwrap_or(0.0);
    Energetics {
        initial,
        last,
        min: series.iter().copied().fold(f64::INFINITY, f64::min),
        max: series.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        work,
        dissipated: initial + work - last,
        displacement,
        cost_of_transport,
        series,
    }
}
