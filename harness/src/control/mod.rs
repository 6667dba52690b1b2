//! Feedback about a plan: time-varying LQR through contact (`ctopt validate --controller
//! tvlqr`).
//!
//! The plan's backward-Euler step is linearised about each knot with the contacts and limits
//! it holds active kept as constraints ([`linearize`]), the Riccati recursion gives a gain per
//! engine step ([`riccati`]; the periodic solution for a periodic plan), and the replay engines
//! apply `u = u_plan(k) + K_i (x_plan(i) - x)` at the start of every step `i`, clipped to the
//! actuators' effort limits ([`TvlqrPolicy`]). The controller runs at the engine's step: with
//! the LCP stepper at the plan's own step (one per interval) it is the knot-rate TVLQR on the
//! planner's dynamics; with finer steps it is linearised about the plan's motion within each
//! interval. Feedback only at the knots cannot hold a coarse plan: from the plan's own state,
//! one interval of finer steps already leaves the hopper's plan (h = 0.05 s) by up to 0.09.

pub mod linearize;
pub mod riccati;

use crate::engines::Policy;
use linearize::linearize;
use nalgebra::{DMatrix, DVector};
use optimizer::transcription::Plan;
use riccati::{periodic_riccati_with, riccati_with, StageCost};
use robots::{ContactMode, LimitMode, Model};
use serde::{Deserialize, Serialize};

/// Weights of the LQR cost per knot, `dx' Q dx + du' R du` with diagonal `Q` and `R`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TvlqrSettings {
    /// Two values (every position, every velocity) or `2 dof` values (each position, then
    /// each velocity). Default `[100, 1]`: a centimetre weighs as much as 0.1 m/s.
    pub q_weights: Vec<f64>,
    /// One value (every input) or one per actuator. Default `[0.01]`: a centimetre of error
    /// is worth 1 N (or N m) of correction.
    pub r_weights: Vec<f64>,
    /// Weight per N^2 of the held contact and limit forces' deviation from the plan's
    /// ([`riccati::StageCost`]). Default 0.
    #[serde(default)]
    pub force_weight: f64,
}

impl Default for TvlqrSettings {
    fn default() -> Self {
        Self {
            q_weights: vec![100.0, 1.0],
            r_weights: vec![0.01],
            force_weight: 0.0,
        }
    }
}

/// Sweeps of the periodic Riccati recursion before it is declared divergent.
const MAX_SWEEPS: usize = 500;
/// Convergence of the periodic solution (relative change of `P_0` between sweeps).
const PERIODIC_TOL: f64 = 1e-9;

impl TvlqrSettings {
    /// `Q` and `R` for `model`, or what is wrong with the settings: weights that do not fit
    /// the model, a force weight that is not a non-negative number, or, for a periodic plan,
    /// weights its mirror map does not leave as they are (its gains then would not repeat).
    pub fn matrices(
        &self,
        model: &Model,
        periodic: Option<&Periodicity>,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
        let (n, nu) = (model.dof(), model.n_inputs());
        let qd: Vec<f64> = match self.q_weights.len() {
            2 => (0..2 * n)
                .map(|i| self.q_weights[usize::from(i >= n)])
                .collect(),
            l if l == 2 * n => self.q_weights.clone(),
            l => {
                return Err(format!(
                    "q weights: {l} values given; give 2 (positions, velocities) or {} (each of \
                     the {n} positions, then each velocity)",
                    2 * n
                ))
            }
        };
        let rd: Vec<f64> = match self.r_weights.len() {
            1 => vec![self.r_weights[0]; nu],
            l if l == nu => self.r_weights.clone(),
            l => {
                return Err(format!(
                    "r weights: {l} values given; give 1 or {nu} (one per actuator)"
                ))
            }
        };
        if let Some(w) = qd.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(format!(
                "q weights: {w} is not a finite non-negative number"
            ));
        }
        if let Some(w) = rd.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(format!("r weights: {w} is not a finite positive number"));
        }
        if !(self.force_weight.is_finite() && self.force_weight >= 0.0) {
            return Err(format!(
                "force weight {} is not a finite non-negative number",
                self.force_weight
            ));
        }
        if let Some(s) = periodic {
            let name = |i: usize| &model.joints[i % n].name;
            if let Some((i, j)) = (0..2 * n)
                .map(|i| (i, (i / n) * n + s.coordinates[i % n]))
                .find(|&(i, j)| qd[i] != qd[j])
            {
                return Err(format!(
                    "q weights: the mirror map exchanges {} and {}, whose {} weights differ ({} \
                     and {}): the periodic gains need them equal",
                    name(i),
                    name(j),
                    if i < n { "position" } else { "velocity" },
                    qd[i],
                    qd[j]
                ));
            }
            if let Some(i) = (0..nu).find(|&i| rd[i] != rd[s.actuators[i]]) {
                return Err(format!(
                    "r weights: the mirror map exchanges actuators {} and {}, whose weights \
                     differ: the periodic gains need them equal",
                    model.actuators[i].name, model.actuators[s.actuators[i]].name
                ));
            }
        }
        Ok((
            DMatrix::from_diagonal(&DVector::from_vec(qd)),
            DMatrix::from_diagonal(&DVector::from_vec(rd)),
        ))
    }
}

/// The symmetry a periodic plan repeats under: state and input permutations (`x -> M x`,
/// `u -> Mu u`, as [`crate::validate::periods::Mirror`] maps them) and the intervals of one
/// period.
#[derive(Clone, Debug)]
pub struct Periodicity {
    /// Per coordinate, its image (`(M q)[perm[i]] = q[i]`), for positions and velocities.
    pub coordinates: Vec<usize>,
    /// Per actuator, its image.
    pub actuators: Vec<usize>,
    /// Intervals of one period.
    pub intervals: usize,
}

fn permutation(perm: &[usize], blocks: usize) -> DMatrix<f64> {
    let n = perm.len();
    let mut m = DMatrix::zeros(blocks * n, blocks * n);
    for b in 0..blocks {
        for (i, &j) in perm.iter().enumerate() {
            m[(b * n + j, b * n + i)] = 1.0;
        }
    }
    m
}

/// A time-varying LQR about a plan: a gain per interval of the replayed plan.
#[derive(Clone, Debug)]
pub struct Tvlqr {
    /// `K_k` per interval (`n_inputs x 2 dof`).
    pub gains: Vec<DMatrix<f64>>,
    /// Whether the gains are the periodic solution (else a finite horizon from `P_N = Q`).
    pub periodic: bool,
    /// Backward sweeps of the periodic solution (1 for a finite horizon).
    pub sweeps: usize,
    /// The plan's state at the start of every engine step (`(q, v)`).
    x_plan: Vec<Vec<f64>>,
    u_plan: Vec<Vec<f64>>,
    substeps: usize,
    effort: Vec<Option<f64>>,
}

/// The plan's state at the start of each of `sub` steps per interval: at a knot its own, within
/// interval `k` backward Euler's motion (`q` linear from `q_k` to `q_k+1`, velocity `v_k+1`).
fn reference(p: &Plan, sub: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(p.u.len() * sub);
    for k in 0..p.u.len() {
        for j in 0..sub {
            let mut x = linearize::within(p, k, j as f64 / sub as f64);
            x.extend_from_slice(if j == 0 { &p.v[k] } else { &p.v[k + 1] });
            out.push(x);
        }
    }
    out
}

impl Tvlqr {
    /// The gains about the plan `p` (with its recomputed interval modes) for a controller
    /// that acts at every step of an engine taking `substeps` steps per knot interval: the
    /// cost per step is `(dx' Q dx + du' R du) / substeps`. With `periodic`, `p` is periods of
    /// a periodic plan: the first period is linearised, the periodic Riccati solution computed
    /// on it, and the gains of period `j` are `Mu^j K M^-j`.
    pub fn new(
        model: &Model,
        p: &Plan,
        contact_modes: &[Vec<ContactMode>],
        limit_modes: &[Vec<LimitMode>],
        settings: &TvlqrSettings,
        periodic: Option<&Periodicity>,
        substeps: usize,
    ) -> Result<Tvlqr, String> {
        let sub = substeps.max(1);
        let (q_knot, r) = settings.matrices(model, periodic)?;
        let (q, r) = (&q_knot / sub as f64, r / sub as f64);
        let cost = StageCost {
            q: &q,
            r: &r,
            force: settings.force_weight / sub as f64,
        };
        let total = p.u.len() * sub;
        let (sol, per) = match periodic {
            Some(s) => {
                let steps = linearize(model, p, contact_modes, limit_modes, sub, s.intervals)?;
                let mx = permutation(&s.coordinates, 2);
                let sol = periodic_riccati_with(&steps, &cost, &mx, PERIODIC_TOL, MAX_SWEEPS)?;
                (
                    sol,
                    Some((mx, permutation(&s.actuators, 1), s.intervals * sub)),
                )
            }
            None => {
                let steps = linearize(model, p, contact_modes, limit_modes, sub, p.u.len())?;
                (riccati_with(&steps, &cost, q_knot)?, None)
            }
        };
        let gains = match &per {
            None => sol.gains.clone(),
            Some((mx, mu, n)) => {
                // Period j's gain: Mu^j K M^-j (M a permutation: M^-1 = M').
                let (mut mxj, mut muj) = (
                    DMatrix::identity(mx.nrows(), mx.ncols()),
                    DMatrix::identity(mu.nrows(), mu.ncols()),
                );
                let mut out = Vec::with_capacity(total);
                for k in 0..total {
                    if k > 0 && k % n == 0 {
                        mxj = mx * mxj;
                        muj = mu * muj;
                    }
                    out.push(&muj * &sol.gains[k % n] * mxj.transpose());
                }
                out
            }
        };
        Ok(Tvlqr {
            gains,
            periodic: per.is_some(),
            sweeps: sol.sweeps,
            x_plan: reference(p, sub),
            u_plan: p.u.clone(),
            substeps: sub,
            effort: model.actuators.iter().map(|a| a.effort_limit).collect(),
        })
    }

    /// A policy applying these gains, recording its feedback.
    pub fn policy(&self) -> TvlqrPolicy<'_> {
        TvlqrPolicy {
            lqr: self,
            feedback: Vec::with_capacity(self.gains.len()),
            clipped: 0,
        }
    }
}

/// [`Tvlqr`] as a replay [`Policy`]: `u = u_plan(k) - K_i (x - x_plan(i))` at every engine
/// step `i` (of interval `k`), clipped to the effort limits. Its engine must take the steps per
/// interval the gains were computed for.
#[derive(Clone, Debug)]
pub struct TvlqrPolicy<'a> {
    lqr: &'a Tvlqr,
    /// Per engine step, `|K_i (x_plan(i) - x)|` (before clipping).
    pub feedback: Vec<f64>,
    /// Engine steps in which an input was clipped to its effort limit.
    pub clipped: usize,
}

impl Policy for TvlqrPolicy<'_> {
    fn input(&mut self, knot: usize, step: usize, q: &[f64], v: &[f64]) -> Vec<f64> {
        let l = self.lqr;
        let i = knot * l.substeps + step.min(l.substeps - 1);
        let xp = &l.x_plan[i];
        let dx = DVector::from_iterator(xp.len(), q.iter().chain(v).zip(xp).map(|(x, p)| x - p));
        let du = -&l.gains[i] * dx;
        self.feedback.push(du.norm());
        let mut clipped = false;
        let u = l.u_plan[knot]
            .iter()
            .zip(du.iter())
            .zip(&l.effort)
            .map(|((u, d), lim)| {
                let x = u + d;
                match lim {
                    Some(m) if x.abs() > *m => {
                        clipped = true;
                        x.clamp(-m, *m)
                    }
                    _ => x,
                }
            })
            .collect();
        self.clipped += usize::from(clipped);
        u
    }
}

/// The feedback a closed-loop replay used, against the plan's own inputs.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Feedback {
    /// RMS over engine steps of `|K_i (x_plan(i) - x)|`.
    pub rms: f64,
    /// Its largest value.
    pub max: f64,
    /// RMS over intervals of `|u_plan(k)|`, for scale.
    pub plan_rms: f64,
    /// Engine steps in which an input was clipped to its effort limit.
    pub clipped_steps: usize,
    /// The Riccati solution the gains came from: `periodic, N sweeps` or `finite horizon`.
    #[serde(default)]
    pub recursion: String,
}

impl Feedback {
    /// The feedback `policy` recorded, against its plan's inputs.
    pub fn of(policy: &TvlqrPolicy<'_>) -> Feedback {
        let lqr = policy.lqr;
        let rms = |x: &mut dyn Iterator<Item = f64>, n: usize| {
            (x.map(|e| e * e).sum::<f64>() / n.max(1) as f64).sqrt()
        };
        Feedback {
            rms: rms(&mut policy.feedback.iter().copied(), policy.feedback.len()),
            max: policy.feedback.iter().fold(0.0, |a, b| a.max(*b)),
            plan_rms: rms(
                &mut lqr
                    .u_plan
                    .iter()
                    .map(|u| u.iter().map(|x| x * x).sum::<f64>().sqrt()),
                lqr.u_plan.len(),
            ),
            clipped_steps: policy.clipped,
            recursion: if lqr.periodic {
                format!("periodic, {} sweeps", lqr.sweeps)
            } else {
                "finite horizon".into()
            },
        }
    }
}
