//! The steps of an iteration after the QP: the line search on the l1 merit with
//! second-order corrections, and accepting or rejecting the step.

use super::*;

impl Solve<'_> {
    /// Armijo backtracking on the l1 merit `f + nu ||viol||_1` against the QP model's
    /// predicted reduction (the largest of the last `nonmonotone` merit values as the
    /// reference), with up to `max_soc` second-order corrections after a rejected full step.
    pub(super) fn line_search(
        &mut self,
        kkt: &Kkt,
        h: &HessianInfo,
        step: &mut Step,
    ) -> Option<Accepted> {
        let st = self.st.clone();
        let (n, viol) = (self.n, kkt.viol);
        let d = step.sol.d.clone();
        let gd = dot(&self.p.g, &d);
        let d_bd = sym_quad(&self.qp.p_pat, &self.qp.p_vals, &d, n);
        // Merit penalty large enough for the step to be a descent direction of the model
        // (Nocedal & Wright 18.36, with the elastic linearised violation).
        if viol - step.lin_viol > 1e-12 * (1.0 + viol) {
            let need = (gd + 0.5 * d_bd) / (0.9 * (viol - step.lin_viol));
            if need > self.nu {
                self.nu = (need.max(1.5 * self.nu)).min(st.penalty_max);
            }
        }
        let nu = self.nu;
        let pred = predicted_reduction(gd, d_bd, nu, viol, step.lin_viol).max(0.0);
        self.merit_hist.push_back((self.p.f, viol));
        while self.merit_hist.len() > st.nonmonotone.max(1) {
            self.merit_hist.pop_front();
        }
        let phi0 = self
            .merit_hist
            .iter()
            .fold(f64::NEG_INFINITY, |a, &(f, v)| a.max(merit(f, v, nu)));
        self.qp.set_penalty(nu);
        let mut trial = Point::zeros(n, self.m, self.p.jv.len());
        let noise = 1e-13 * (1.0 + phi0.abs());
        let mut alpha = 1.0;
        for bt in 0..=st.max_backtracks {
            for j in 0..n {
                trial.x[j] = (self.p.x[j] + alpha * d[j]).max(self.xl[j]).min(self.xu[j]);
            }
            trial.f = self.sc.values(&trial.x, &mut trial.c);
            let ok_vals = trial.f.is_finite() && finite(&trial.c);
            let phi = if ok_vals {
                merit(trial.f, l1_violation(&trial.c, &self.cl, &self.cu), nu)
            } else {
                f64::INFINITY
            };
            if phi <= phi0 - st.armijo * alpha * pred + noise {
                return Some(Accepted {
                    trial,
                    alpha,
                    soc: false,
                    d,
                    lambda: step.sol.lambda.clone(),
                    mu: step.sol.mu.clone(),
                });
            }
            if bt == 0 && st.second_order_correction && ok_vals && self.m > 0 {
                let target = phi0 - st.armijo * pred + noise;
                if let Some(acc) = self.second_order_correction(h, step, &trial, phi, target) {
                    return Some(acc);
                }
            }
            alpha *= if ok_vals { 0.5 } else { 0.25 };
        }
        None
    }

    /// Second-order corrections (up to `max_soc`, as in IPOPT) after the full step to `trial`
    /// was rejected: each aims the linearisation at `c(x + d_prev) - J d_prev` and is
    /// accepted when its merit is at most `target`; stops when the merit does not improve
    /// by 1%.
    fn second_order_correction(
        &mut self,
        h: &HessianInfo,
        step: &mut Step,
        trial: &Point,
        phi_full: f64,
        target: f64,
    ) -> Option<Accepted> {
        let (n, m, nu) = (self.n, self.m, self.nu);
        let mut d_prev = step.sol.d.clone();
        let mut c_prev = trial.c.clone();
        let mut phi_prev = phi_full;
        for _ in 0..self.st.max_soc {
            let mut jd = vec![0.0; m];
            csc_matvec_add(&self.jpat, &self.jcsc, &d_prev, &mut jd);
            let csoc: Vec<f64> = (0..m).map(|i| c_prev[i] - jd[i]).collect();
            self.qp
                .set_rhs(&self.p.x, &self.xl, &self.xu, &csoc, &self.cl, &self.cu);
            // The J'J term must aim at the corrected targets too.
            let r_soc = (h.term.rho > 0.0).then(|| {
                let (gq, r, _) =
                    h.term
                        .gradient(&self.at(), &self.bounds(), &csoc, &self.jpat, &self.jcsc);
                self.qp.set_gradient(&gq, nu);
                r
            });
            let ssoc = self.solve_qp_once(&mut step.qp_iterations);
            if ssoc.status == QpStatus::Failed {
                return None;
            }
            let xs: Vec<f64> = (0..n)
                .map(|j| (self.p.x[j] + ssoc.d[j]).max(self.xl[j]).min(self.xu[j]))
                .collect();
            let mut cs = vec![0.0; m];
            let fs = self.sc.values(&xs, &mut cs);
            if !(fs.is_finite() && finite(&cs)) {
                return None;
            }
            let phis = merit(fs, l1_violation(&cs, &self.cl, &self.cu), nu);
            if phis <= target {
                if let Some(r) = r_soc {
                    step.r_row = r;
                }
                let mut t = Point::zeros(n, m, self.p.jv.len());
                t.x = xs;
                t.f = fs;
                t.c = cs;
                return Some(Accepted {
                    trial: t,
                    alpha: 1.0,
                    soc: true,
                    d: ssoc.d,
                    lambda: ssoc.lambda,
                    mu: ssoc.mu,
                });
            }
            // IPOPT stops correcting when the merit does not improve enough.
            if phis > 0.99 * phi_prev {
                return None;
            }
            phi_prev = phis;
            d_prev = ssoc.d;
            c_prev = cs;
        }
        None
    }

    /// A failed line search: a larger `delta` floor and proximal damping, a cold QP solver
    /// (and BFGS); five in a row end the solve.
    pub(super) fn reject(&mut self, kkt: &Kkt, h: &HessianInfo, step: &Step) -> ControlFlow<Exit> {
        self.streaks.line_search_failures += 1;
        self.delta_floor = (self.delta_floor * 100.0).max(1e-4);
        if self.st.proximal_init > 0.0 {
            self.sigma = (10.0 * self.sigma).max(self.st.proximal_init).min(1e8);
        }
        if let HessianModel::Bfgs(b) = &mut self.hessian {
            b.reset();
        }
        self.qp_solver.reset();
        if self.streaks.line_search_failures >= 5 {
            let s = stalled_status(&kkt.residuals, &self.st);
            return ControlFlow::Break(Exit::at_current(
                s,
                "line search failed repeatedly",
                kkt.residuals,
            ));
        }
        self.prev = StepSummary {
            alpha: 0.0,
            step_norm: 0.0,
            qp_status: Some(step.sol.status),
            qp_iterations: step.qp_iterations,
            regularization: h.delta,
            soc: false,
            clipped: h.clipped,
        };
        self.iter += 1;
        ControlFlow::Continue(())
    }

    /// Moves to the accepted point: adapts `delta` and `sigma` to the step length, evaluates
    /// the derivatives there, updates BFGS, removes the `J'J` shift from the multipliers;
    /// five steps in a row too small to change `x` end the solve.
    pub(super) fn accept(
        &mut self,
        h: &HessianInfo,
        step: &Step,
        acc: Accepted,
    ) -> ControlFlow<Exit> {
        let st = &self.st;
        let n = self.n;
        self.streaks.line_search_failures = 0;
        self.delta_floor = (self.delta_floor / 10.0).max(st.delta_min);
        if st.proximal_init > 0.0 {
            if acc.alpha < 0.125 {
                self.sigma = (10.0 * self.sigma).max(st.proximal_init).min(1e8);
            } else if acc.alpha >= 1.0 {
                self.sigma = if self.sigma / 10.0 < st.proximal_init {
                    0.0
                } else {
                    self.sigma / 10.0
                };
            }
        }
        let Accepted {
            mut trial,
            alpha,
            soc,
            d,
            mut lambda,
            mut mu,
        } = acc;
        self.sc.derivs(&trial.x, &mut trial.g, &mut trial.jv);
        if !trial.f.is_finite() || !finite(&trial.g) || !finite(&trial.jv) {
            let r = self.log.last().map(record_residuals).unwrap_or_default();
            return ControlFlow::Break(Exit::at_current(
                SqpStatus::NumericalFailure,
                "non-finite derivatives",
                r,
            ));
        }
        let step_norm = (0..n)
            .map(|j| (trial.x[j] - self.p.x[j]).abs())
            .fold(0.0, f64::max);
        if let HessianModel::Bfgs(b) = &mut self.hessian {
            let s: Vec<f64> = (0..n).map(|j| trial.x[j] - self.p.x[j]).collect();
            let mut y: Vec<f64> = (0..n).map(|j| trial.g[j] - self.p.g[j]).collect();
            // y += (J_new - J_old)' lambda, through the triplets.
            for (k, &(i, j)) in self.jstruct.iter().enumerate() {
                y[j] += (trial.jv[k] - self.p.jv[k]) * lambda[i];
            }
            b.update(&s, &y);
        }
        if step_norm <= 1e-14 * (1.0 + inf_norm(&self.p.x)) {
            self.streaks.tiny_steps += 1;
        } else {
            self.streaks.tiny_steps = 0;
        }
        if h.term.rho > 0.0 {
            h.term.unshift(
                &d,
                &step.r_row,
                &step.r_bnd,
                &self.jpat,
                &self.jcsc,
                &mut lambda,
                &mut mu,
            );
        }
        self.p = trial;
        self.lam = lambda;
        self.mu = mu;
        self.prev = StepSummary {
            alpha,
            step_norm,
            qp_status: Some(step.sol.status),
            qp_iterations: step.qp_iterations,
            regularization: if h.term.rho > 0.0 {
                -h.term.rho
            } else {
                h.delta
            },
            soc,
            clipped: h.clipped,
        };
        self.iter += 1;
        if self.streaks.tiny_steps >= 5 {
            let kkt = self.evaluate();
            let s = stalled_status(&kkt.residuals, &self.st);
            return ControlFlow::Break(Exit::at_current(s, "step stalled", kkt.residuals));
        }
        ControlFlow::Continue(())
    }
}
