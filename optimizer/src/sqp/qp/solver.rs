//! [`ElasticQpSolver`]: an interior-point method (the reduced one of `ipm`, or Clarabel)
//! behind the active-set shortcut (KKT solves on the last solve's active set, kept when they
//! satisfy the full QP's KKT conditions; `active_set`).

use std::time::Instant;

use super::active_set::{ActiveSet, ActiveSetData, ActiveSetKkt, Row};
use super::clarabel::ClarabelIpm;
use super::ipm::{ElasticIpm, IpmOutcome, IpmSettings};
use super::{ElasticQp, QpSolution, QpSolver, QpStats, QpStatus, RowSrc, Side};

/// Which interior-point method solves the QPs the shortcut does not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QpMethod {
    /// Mehrotra's predictor-corrector on the reduced KKT system (`n + m` rows, the elastic
    /// slacks and bounds eliminated; `ipm`), handing the QPs it does not solve to Clarabel.
    Reduced,
    /// Clarabel on the QP's conic form (variables `d, v, w`, a row per bound and slack sign).
    #[default]
    Clarabel,
}

impl QpMethod {
    /// The name in logs and results.
    pub fn label(self) -> &'static str {
        match self {
            QpMethod::Reduced => "ipm",
            QpMethod::Clarabel => "clarabel",
        }
    }
}

/// Settings of [`ElasticQpSolver`]. `Default` gives the documented defaults.
#[derive(Clone, Debug)]
pub struct ElasticQpSettings {
    /// The interior-point method. Default [`QpMethod::Clarabel`].
    pub method: QpMethod,
    /// Gap and feasibility tolerance of the interior point (relative). Default `1e-10`.
    pub tol: f64,
    /// Clarabel only: rebuild the solver (fresh equilibration) for every solve instead of
    /// updating its data in place; disables the shortcut. Default false.
    pub rebuild_each_solve: bool,
    /// Try the active-set shortcut before the interior point. Default true.
    pub use_active_set: bool,
    /// Working-set changes the shortcut may make before handing over. Default 12.
    pub active_set_rounds: usize,
}

impl Default for ElasticQpSettings {
    fn default() -> Self {
        Self {
            method: QpMethod::Clarabel,
            tol: 1e-10,
            rebuild_each_solve: false,
            use_active_set: true,
            active_set_rounds: 12,
        }
    }
}

/// QPs the reduced method may hand to Clarabel before Clarabel takes over the solve.
const FALLBACKS_BEFORE_SWITCH: usize = 3;

/// An interior point behind the active-set shortcut.
pub struct ElasticQpSolver {
    /// Settings.
    pub settings: ElasticQpSettings,
    /// The reduced method (with [`QpMethod::Reduced`]).
    reduced: Option<ElasticIpm>,
    /// Clarabel: the method, or the reduced method's fallback.
    clarabel: ClarabelIpm,
    kkt: Option<ActiveSetKkt>,
    active: Option<ActiveSet>,
    stats: QpStats,
}

impl ElasticQpSolver {
    /// A solver with the given settings.
    pub fn new(settings: ElasticQpSettings) -> Self {
        let reduced = (settings.method == QpMethod::Reduced).then(|| {
            ElasticIpm::new(IpmSettings {
                tol: settings.tol,
                max_iter: 60,
            })
        });
        let rebuild = settings.rebuild_each_solve && reduced.is_none();
        let clarabel = ClarabelIpm::new(settings.tol, rebuild);
        Self {
            settings,
            reduced,
            clarabel,
            kkt: None,
            active: None,
            stats: QpStats::default(),
        }
    }

    fn shortcut_allowed(&self) -> bool {
        self.settings.use_active_set
            && !(self.settings.rebuild_each_solve && self.settings.method == QpMethod::Clarabel)
    }

    /// The active-set shortcut on the last active set, if it verifies.
    fn try_active_set(&mut self, qp: &ElasticQp) -> Option<QpSolution> {
        let mut act = self.active.clone()?;
        let (rt, bt) = qp.targets();
        let kkt = self.kkt.get_or_insert_with(|| {
            let mut bounded = vec![false; qp.n];
            for src in &qp.rows {
                if let RowSrc::Bound(j, _) = *src {
                    bounded[j] = true;
                }
            }
            ActiveSetKkt::new(qp.n, qp.m, &qp.p_pat, &qp.jac, &bounded)
        });
        let data = ActiveSetData {
            p_vals: &qp.p_vals,
            jv: &qp.jv,
            g: &qp.q[..qp.n],
            rho: qp.penalty(),
            row_targets: &rt,
            bound_targets: &bt,
            dual_tol: self.settings.tol,
            primal_tol: 1e-13,
        };
        let s = kkt.solve(&mut act, &data, self.settings.active_set_rounds)?;
        self.active = Some(act);
        self.stats.active_set_solves += 1;
        Some(QpSolution {
            status: QpStatus::ActiveSet,
            d: s.d,
            lambda: s.lambda,
            mu: s.mu,
            elastic: s.elastic,
            iterations: 0,
        })
    }

    /// The interior point. The reduced method hands a QP it fails on to Clarabel, and after
    /// `FALLBACKS_BEFORE_SWITCH` such QPs leaves the rest of the solve to Clarabel (the
    /// finger_far and gripper QPs, where it fails on a third or more).
    fn interior_point(&mut self, qp: &ElasticQp) -> IpmOutcome {
        if let Some(ipm) = self.reduced.as_mut() {
            if self.stats.fallbacks < FALLBACKS_BEFORE_SWITCH {
                let out = ipm.solve(qp);
                if out.sol.status != QpStatus::Failed {
                    return out;
                }
                self.stats.fallbacks += 1;
                let mut second = self.clarabel.solve(qp);
                second.sol.iterations += out.sol.iterations;
                return second;
            }
        }
        self.clarabel.solve(qp)
    }
}

impl QpSolver for ElasticQpSolver {
    fn name(&self) -> &'static str {
        self.settings.method.label()
    }

    fn solve(&mut self, qp: &ElasticQp) -> QpSolution {
        let t0 = Instant::now();
        if self.shortcut_allowed() && self.active.is_some() {
            let sol = self.try_active_set(qp);
            self.stats.shortcut_time += t0.elapsed().as_secs_f64();
            if let Some(sol) = sol {
                self.stats.time += t0.elapsed().as_secs_f64();
                return sol;
            }
        }
        let out = self.interior_point(qp);
        self.active = out.active;
        self.stats.time += t0.elapsed().as_secs_f64();
        out.sol
    }

    /// Drops the interior point's state and the active set, so the next solve starts afresh.
    fn reset(&mut self) {
        if let Some(ipm) = self.reduced.as_mut() {
            ipm.reset();
        }
        self.clarabel.reset();
        self.active = None;
    }

    /// Seeds the shortcut's active set before the first QP of a warm-started solve, when no
    /// interior-point solve has recorded one. Equalities are always held, and fixed variables
    /// whatever is given; only sides the QP has (finite bounds) can be held. An earlier
    /// recorded set is kept.
    fn seed_active_set(&mut self, qp: &ElasticQp, rows: &[Option<i8>], bounds: &[Option<i8>]) {
        if self.active.is_some() || !self.settings.use_active_set {
            return;
        }
        let mut act = ActiveSet {
            rows: vec![Row::Free; qp.m],
            bounds: vec![None; qp.n],
        };
        for src in &qp.rows {
            match *src {
                RowSrc::Con(i, _, Side::Eq) => act.rows[i] = Row::Held(0),
                RowSrc::Con(i, _, side) if rows[i] == Some(side.sign()) => {
                    act.rows[i] = Row::Held(side.sign())
                }
                RowSrc::Bound(j, _) if qp.fixed[j] => act.bounds[j] = Some(0),
                RowSrc::Bound(j, side) if bounds[j] == Some(side.sign()) => {
                    act.bounds[j] = Some(side.sign())
                }
                _ => {}
            }
        }
        self.active = Some(act);
    }

    fn stats(&self) -> QpStats {
        self.stats
    }
}
