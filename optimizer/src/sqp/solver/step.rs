//! The steps of an iteration that make and solve the QP: the Hessian, the QP solve (with
//! the warm start's guessed active set) and the steering of the penalty.

use super::*;

impl Solve<'_> {
    /// The QP's Hessian: the exact Lagrangian Hessian, if it is not positive definite then
    /// with the `J'J` term, else with its element blocks clipped and `delta I`; or BFGS. Then
    /// the proximal `sigma I`.
    pub(super) fn form_hessian(&mut self, kkt: &Kkt) -> ControlFlow<Exit, HessianInfo> {
        let n = self.n;
        self.qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
        let mut info = HessianInfo {
            delta: 0.0,
            term: ActiveTerm::default(),
            clipped: false,
        };
        let pinned = {
            let (r, tol) = (kkt.residuals, self.st.tol);
            (r.stationarity <= tol && r.infeasibility <= tol && r.complementarity > tol)
                .then(|| tol * dual_scale(&self.lam, &self.mu))
        };
        let at = At {
            x: &self.p.x,
            c: &self.p.c,
            g: &self.p.g,
            lam: &self.lam,
            mu: &self.mu,
        };
        let bounds = Bounds {
            xl: &self.xl,
            xu: &self.xu,
            cl: &self.cl,
            cu: &self.cu,
        };
        match &mut self.hessian {
            HessianModel::Exact {
                values,
                blocks,
                factor,
                jtj,
            } => {
                let t = Instant::now();
                let lw: Vec<f64> = (0..self.m).map(|i| self.lam[i] * self.sc.dc[i]).collect();
                self.sc
                    .nlp
                    .hessian_values(&self.p.x, self.sc.sf, &lw, values);
                self.sc.eval_time += t.elapsed().as_secs_f64();
                if !finite(values) {
                    return ControlFlow::Break(Exit::at_current(
                        SqpStatus::NumericalFailure,
                        "non-finite Hessian",
                        kkt.residuals,
                    ));
                }
                scatter(&mut self.qp.p_vals, &self.qp.hess_slot, values);
                let nv = self.qp.p_pat.colptr[n];
                if !factor.is_pd(&self.qp.p_vals[..nv]) {
                    if let Some(jtj) = jtj.as_mut().filter(|_| n > 0) {
                        info.term = JtjConvexification::active(&at, &bounds, pinned);
                        jtj.apply(
                            &mut info.term,
                            &mut self.qp,
                            factor,
                            &self.p.jv,
                            self.st.convexify_rho_max,
                        );
                    }
                    if info.term.rho == 0.0 && !blocks.is_empty() {
                        let mut clipped = values.clone();
                        hessian::clip_blocks(&mut clipped, blocks);
                        self.qp.p_vals.iter_mut().for_each(|v| *v = 0.0);
                        scatter(&mut self.qp.p_vals, &self.qp.hess_slot, &clipped);
                        info.clipped = true;
                    }
                    if info.term.rho == 0.0 {
                        let qp = &mut self.qp;
                        // Unclipped, P is the matrix `is_pd` has just refused.
                        info.delta = factor.convexify(
                            &mut qp.p_vals,
                            &qp.diag_slot,
                            self.delta_floor,
                            !info.clipped,
                        );
                    }
                }
            }
            HessianModel::Bfgs(b) => b.write(&mut self.qp.p_vals, &self.qp.block_slot),
        }
        if self.sigma > 0.0 {
            for &s in &self.qp.diag_slot {
                self.qp.p_vals[s] += self.sigma;
            }
        }
        ControlFlow::Continue(info)
    }

    /// One QP solve, counted in the totals and in `its` (the log's qpit).
    pub(super) fn solve_qp_once(&mut self, its: &mut u32) -> QpSolution {
        let s = self.qp_solver.solve(&self.qp);
        self.qp_solves += 1;
        self.qp_iterations += s.iterations as u64;
        *its += s.iterations;
        s
    }

    /// Sets up the QP at the current point and solves it; a failed QP is retried once with a
    /// heavier `delta I` from a cold QP solver.
    pub(super) fn solve_qp(&mut self, kkt: &Kkt, h: &mut HessianInfo) -> ControlFlow<Exit, Step> {
        self.qp.set_jacobian(&self.p.jv);
        let (r_row, r_bnd) = if h.term.rho > 0.0 {
            let (gq, r_row, r_bnd) = h.term.gradient(
                &self.at(),
                &self.bounds(),
                &self.p.c,
                &self.jpat,
                &self.jcsc,
            );
            self.qp.set_gradient(&gq, self.nu);
            (r_row, r_bnd)
        } else {
            self.qp.set_gradient(&self.p.g, self.nu);
            (vec![0.0; self.m], vec![0.0; self.n])
        };
        self.qp
            .set_rhs(&self.p.x, &self.xl, &self.xu, &self.p.c, &self.cl, &self.cu);
        if self.iter == 0 && self.warm && self.st.seed_active_set {
            // A warm start (the next eps stage, a flipped piece) usually keeps most of its
            // predecessor's active set: guess it from the multipliers' signs and the bounds
            // at the start, so the first QP can go to the shortcut, not to Clarabel.
            let (rows, bounds) = self.warm_active_set();
            self.qp_solver.seed_active_set(&self.qp, &rows, &bounds);
        }
        let mut its = 0;
        let mut sol = self.solve_qp_once(&mut its);
        if sol.status == QpStatus::Failed {
            let extra = (10.0 * h.delta).max(1.0);
            for &s in &self.qp.diag_slot {
                self.qp.p_vals[s] += extra;
            }
            h.delta += extra;
            if let HessianModel::Bfgs(b) = &mut self.hessian {
                b.reset();
            }
            self.qp_solver.reset();
            sol = self.solve_qp_once(&mut its);
            if sol.status == QpStatus::Failed {
                return ControlFlow::Break(Exit::at_current(
                    SqpStatus::NumericalFailure,
                    "QP subproblem failed repeatedly",
                    kkt.residuals,
                ));
            }
        }
        let lin_viol = self.lin_viol(&sol.d);
        ControlFlow::Continue(Step {
            sol,
            lin_viol,
            r_row,
            r_bnd,
            qp_iterations: its,
        })
    }

    /// The active set a warm start suggests: a row is held at the side its multiplier's sign
    /// points to (IPOPT's convention: lower `< 0 <` upper) when it sits on or beyond that
    /// side, a variable at a bound it sits on (the shortcut releases the wrong-signed ones).
    #[allow(clippy::type_complexity)] // (per-row side, per-variable side)
    fn warm_active_set(&self) -> (Vec<Option<i8>>, Vec<Option<i8>>) {
        let (p, lam) = (&self.p, &self.lam);
        let tiny = 1e-9 * (1.0 + inf_norm(lam));
        let rows = (0..lam.len())
            .map(|i| {
                let c = p.c[i];
                if lam[i] < -tiny && (c <= self.cl[i] || on_bound(c, self.cl[i])) {
                    Some(-1)
                } else if lam[i] > tiny && (c >= self.cu[i] || on_bound(c, self.cu[i])) {
                    Some(1)
                } else {
                    None
                }
            })
            .collect();
        let bounds = (0..p.x.len())
            .map(|j| {
                if on_bound(p.x[j], self.xl[j]) {
                    Some(-1)
                } else if on_bound(p.x[j], self.xu[j]) {
                    Some(1)
                } else {
                    None
                }
            })
            .collect();
        (rows, bounds)
    }

    /// l1 violation of the constraints linearised at the current point, at the step `d`.
    fn lin_viol(&self, d: &[f64]) -> f64 {
        let mut r = self.p.c.clone();
        csc_matvec_add(&self.jpat, &self.jcsc, d, &mut r);
        l1_violation(&r, &self.cl, &self.cu)
    }

    /// Steering (Byrd, Nocedal & Waltz): when the step leaves most of the linearised
    /// violation, a QP with a very large penalty gives the best achievable decrease, and the
    /// penalty grows tenfold until the step achieves `steering_fraction` of it. No achievable
    /// decrease while infeasible, three times, means a stationary point of the violation.
    pub(super) fn steer(&mut self, kkt: &Kkt, step: &mut Step) -> ControlFlow<Exit> {
        let st = self.st.clone();
        let (viol, r) = (kkt.viol, kkt.residuals);
        let thr = 1e-9_f64.max(1e-8 * viol);
        // The best achievable decrease is at most `viol`: a step already removing the
        // required fraction of it needs no feasibility QP.
        if !(step.lin_viol > thr
            && viol > 0.0
            && step.lin_viol > (1.0 - st.steering_fraction) * viol)
        {
            self.streaks.infeasible_stalls = 0;
            return ControlFlow::Continue(());
        }
        let nu_inf = st.penalty_max.min((1e4 * self.nu).max(1e6));
        self.qp.set_penalty(nu_inf);
        let sol_inf = self.solve_qp_once(&mut step.qp_iterations);
        let lv_inf = if sol_inf.status == QpStatus::Failed {
            step.lin_viol
        } else {
            self.lin_viol(&sol_inf.d)
        };
        if viol - lv_inf <= STALL_FRACTION * viol && r.infeasibility > st.tol {
            self.streaks.infeasible_stalls += 1;
            if self.streaks.infeasible_stalls >= 3 || self.nu >= st.penalty_max {
                return ControlFlow::Break(self.infeasible_exit(kkt));
            }
            self.nu = (self.nu * 10.0).min(st.penalty_max);
            self.qp.set_penalty(self.nu);
            step.sol = self.solve_qp_once(&mut step.qp_iterations);
            step.lin_viol = self.lin_viol(&step.sol.d);
            return ControlFlow::Continue(());
        }
        self.streaks.infeasible_stalls = 0;
        while self.nu < st.penalty_max
            && step.lin_viol > viol - st.steering_fraction * (viol - lv_inf) + thr
        {
            self.nu = (self.nu * 10.0).min(st.penalty_max);
            self.qp.set_penalty(self.nu);
            let s2 = self.solve_qp_once(&mut step.qp_iterations);
            if s2.status == QpStatus::Failed {
                break;
            }
            step.sol = s2;
            step.lin_viol = self.lin_viol(&step.sol.d);
        }
        if st.verbose {
            let model = |d: &[f64]| {
                dot(&self.p.g, d) + 0.5 * sym_quad(&self.qp.p_pat, &self.qp.p_vals, d, self.n)
            };
            eprintln!(
                "      steering: viol {viol:.3e} lin_viol {:.3e} best {lv_inf:.3e} -> nu {:.1e}; model {:.3e} vs {:.3e}; |d| {:.2e} vs {:.2e} status {:?}",
                step.lin_viol,
                self.nu,
                model(&step.sol.d),
                model(&sol_inf.d),
                inf_norm(&step.sol.d),
                inf_norm(&sol_inf.d),
                step.sol.status
            );
        }
        ControlFlow::Continue(())
    }

    /// The exit at a stationary point of the violation: the least infeasible point seen,
    /// locally infeasible, or a numerical failure when that point is feasible.
    fn infeasible_exit(&mut self, kkt: &Kkt) -> Exit {
        let mut pb = self.p.clone();
        pb.x = self.best.1.clone();
        pb.f = self.sc.values(&pb.x, &mut pb.c);
        let residuals = Residuals {
            infeasibility: self.best.2,
            ..kkt.residuals
        };
        let (status, message) = if self.best.2 <= self.st.tol {
            (
                SqpStatus::NumericalFailure,
                "the linearised constraints stopped reducing the violation; returning the \
                 feasible point seen earlier (multipliers and stationarity are the last \
                 iterate's)",
            )
        } else {
            (
                SqpStatus::LocallyInfeasible,
                "stationary point of the constraint violation",
            )
        };
        Exit {
            status,
            message: message.into(),
            point: Some(pb),
            residuals,
        }
    }
}
