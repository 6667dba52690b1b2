//! [`ClarabelQp`]: the elastic QP solved by Clarabel's interior point, behind the active-set
//! shortcut (one KKT solve on the last solve's active set, kept when it satisfies the full
//! QP's KKT conditions; `active_set`).

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::active_set::{ActiveSet, ActiveSetData, ActiveSetKkt, Row};
use super::{ElasticQp, QpSolution, QpSolver, QpStats, QpStatus, RowSrc, Side};
use crate::nlp::CscPattern;

/// Settings of [`ClarabelQp`]. `Default` gives the documented defaults.
#[derive(Clone, Debug)]
pub struct ClarabelQpSettings {
    /// Clarabel's gap and feasibility tolerance. Default `1e-10`.
    pub tol: f64,
    /// Rebuild the Clarabel solver (fresh equilibration) for every solve instead of updating
    /// its data in place; disables the shortcut. Default false.
    pub rebuild_each_solve: bool,
    /// Try the active-set shortcut before Clarabel. Default true.
    pub use_active_set: bool,
    /// Working-set changes the shortcut may make before handing over to Clarabel. Default 12.
    pub active_set_rounds: usize,
}

impl Default for ClarabelQpSettings {
    fn default() -> Self {
        Self {
            tol: 1e-10,
            rebuild_each_solve: false,
            use_active_set: true,
            active_set_rounds: 12,
        }
    }
}

/// Clarabel (interior point, warm data, cold iterate) behind the active-set shortcut.
pub struct ClarabelQp {
    /// Settings.
    pub settings: ClarabelQpSettings,
    solver: Option<DefaultSolver<f64>>,
    clarabel: DefaultSettings<f64>,
    kkt: Option<ActiveSetKkt>,
    active: Option<ActiveSet>,
    stats: QpStats,
}

impl ClarabelQp {
    /// A solver with the given settings.
    pub fn new(settings: ClarabelQpSettings) -> Self {
        let clarabel = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            tol_gap_abs: settings.tol,
            tol_gap_rel: settings.tol,
            tol_feas: settings.tol,
            tol_ktratio: 1e-7,
            max_iter: 200,
            ..Default::default()
        };
        Self {
            settings,
            solver: None,
            clarabel,
            kkt: None,
            active: None,
            stats: QpStats::default(),
        }
    }

    fn csc(p: &CscPattern, v: &[f64]) -> CscMatrix<f64> {
        CscMatrix::new(
            p.nrows,
            p.ncols,
            p.colptr.clone(),
            p.rowval.clone(),
            v.to_vec(),
        )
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

    /// Records which rows the interior-point solution holds at equality (`s < z`) and which
    /// are elastic (a slack with `s >= z`, off its bound).
    fn record_active_set(&mut self, qp: &ElasticQp) {
        self.active = None;
        let Some(s) = self.solver.as_ref() else {
            return;
        };
        let sol = &s.solution;
        let mut act = ActiveSet {
            rows: vec![Row::Free; qp.m],
            bounds: vec![None; qp.n],
        };
        // The slack rows come after every constraint row: a positive slack overrides `Held`.
        for (r, src) in qp.rows.iter().enumerate() {
            let on = r < qp.n_eq || sol.s[r] < sol.z[r];
            match *src {
                RowSrc::Con(i, _, Side::Eq) => act.rows[i] = Row::Held(0),
                RowSrc::Con(i, _, side) if on => act.rows[i] = Row::Held(side.sign()),
                // A fixed variable's multiplier has either sign.
                RowSrc::Bound(j, _) if qp.fixed[j] => act.bounds[j] = Some(0),
                RowSrc::Bound(j, side) if on => act.bounds[j] = Some(side.sign()),
                RowSrc::Slack(i, k) if !on => {
                    act.rows[i] = Row::Elastic(if k == 0 { -1 } else { 1 })
                }
                _ => {}
            }
        }
        self.active = Some(act);
    }

    fn build(&self, qp: &ElasticQp) -> Option<DefaultSolver<f64>> {
        let p = Self::csc(&qp.p_pat, &qp.p_vals);
        let a = Self::csc(&qp.a_pat, &qp.a_vals);
        let mut cones = Vec::new();
        if qp.n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(qp.n_eq));
        }
        if qp.rows.len() > qp.n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(qp.rows.len() - qp.n_eq));
        }
        DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, self.clarabel.clone()).ok()
    }

    fn run(&mut self, qp: &ElasticQp) -> QpSolution {
        let (n, m) = (qp.n, qp.m);
        let mut out = QpSolution {
            status: QpStatus::Failed,
            d: vec![0.0; n],
            lambda: vec![0.0; m],
            mu: vec![0.0; n],
            elastic: 0.0,
            iterations: 0,
        };
        let Some(s) = self.solver.as_mut() else {
            return out;
        };
        s.solve();
        let sol = &s.solution;
        out.iterations = sol.iterations;
        out.status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            _ => QpStatus::Failed,
        };
        if out.status == QpStatus::Failed || sol.x.iter().any(|v| !v.is_finite()) {
            out.status = QpStatus::Failed;
            return out;
        }
        out.d.copy_from_slice(&sol.x[..n]);
        out.elastic = sol.x[n..].iter().map(|v| v.max(0.0)).sum();
        for (r, src) in qp.rows.iter().enumerate() {
            let y = sol.z[r];
            match *src {
                RowSrc::Con(i, s, _) => out.lambda[i] += s * y,
                RowSrc::Bound(j, Side::Lower) => out.mu[j] -= y,
                RowSrc::Bound(j, _) => out.mu[j] += y,
                RowSrc::Slack(..) => {}
            }
        }
        out
    }
}

impl QpSolver for ClarabelQp {
    fn name(&self) -> &'static str {
        "clarabel"
    }

    fn solve(&mut self, qp: &ElasticQp) -> QpSolution {
        let t0 = Instant::now();
        if self.settings.use_active_set && !self.settings.rebuild_each_solve {
            if let Some(sol) = self.try_active_set(qp) {
                self.stats.time += t0.elapsed().as_secs_f64();
                return sol;
            }
        }
        let mut fresh = false;
        if self.settings.rebuild_each_solve {
            self.solver = None;
        }
        if let Some(s) = self.solver.as_mut() {
            let ok = s.update_P(&qp.p_vals).is_ok()
                && s.update_A(&qp.a_vals).is_ok()
                && s.update_q(&qp.q).is_ok()
                && s.update_b(&qp.b).is_ok();
            if !ok {
                self.solver = None;
            }
        }
        if self.solver.is_none() {
            fresh = true;
            self.solver = self.build(qp);
        }
        let mut sol = self.run(qp);
        if sol.status == QpStatus::Failed && !fresh {
            // Equilibration from an earlier iterate can be poor: retry from scratch.
            self.solver = self.build(qp);
            sol = self.run(qp);
        }
        if sol.status == QpStatus::Failed {
            self.active = None;
        } else {
            self.record_active_set(qp);
        }
        self.stats.time += t0.elapsed().as_secs_f64();
        sol
    }

    /// Drops the Clarabel solver and the active set, so the next solve sets them up afresh.
    fn reset(&mut self) {
        self.solver = None;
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
