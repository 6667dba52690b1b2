//! [`ClarabelIpm`]: the elastic QP solved by Clarabel's interior point, in Clarabel's conic
//! form `A z + s = b, s in K` (the reference the reduced method is checked against).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::active_set::{ActiveSet, Row};
use super::ipm::IpmOutcome;
use super::{ElasticQp, QpSolution, QpStatus, RowSrc, Side};
use crate::nlp::CscPattern;

/// Clarabel on the elastic QP in its conic form: data updated in place (same sparsity),
/// iterate cold.
pub(crate) struct ClarabelIpm {
    solver: Option<DefaultSolver<f64>>,
    settings: DefaultSettings<f64>,
    rebuild_each_solve: bool,
}

impl ClarabelIpm {
    /// Clarabel with gap and feasibility tolerance `tol`; `rebuild_each_solve` sets it up
    /// afresh (new equilibration) for every QP.
    pub fn new(tol: f64, rebuild_each_solve: bool) -> Self {
        let settings = DefaultSettings::<f64> {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            tol_ktratio: 1e-7,
            max_iter: 200,
            ..Default::default()
        };
        Self {
            solver: None,
            settings,
            rebuild_each_solve,
        }
    }

    /// Drops the solver (the next solve sets it up afresh).
    pub fn reset(&mut self) {
        self.solver = None;
    }

    /// Solves the QP; on success also returns the active set the solution holds.
    pub fn solve(&mut self, qp: &ElasticQp) -> IpmOutcome {
        let mut fresh = false;
        if self.rebuild_each_solve {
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
        let active = (sol.status != QpStatus::Failed)
            .then(|| self.active_set(qp))
            .flatten();
        IpmOutcome { sol, active }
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

    /// Which rows the solution holds at equality (`s < z`) and which are elastic (a slack
    /// with `s >= z`, off its bound).
    fn active_set(&self, qp: &ElasticQp) -> Option<ActiveSet> {
        let s = self.solver.as_ref()?;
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
        Some(act)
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
        DefaultSolver::new(&p, &qp.q, &a, &qp.b, &cones, self.settings.clone()).ok()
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
