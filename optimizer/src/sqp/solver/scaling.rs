//! The NLP as the SQP sees it: objective and rows scaled, evaluations timed.

use std::time::Instant;

use super::{inf_norm, Point};
use crate::nlp::Nlp;

/// The NLP with the objective scaled by `sf` and row `i` by `dc[i]`, timing its evaluations.
pub(super) struct Scaled<'n> {
    pub nlp: &'n dyn Nlp,
    pub sf: f64,
    pub dc: Vec<f64>,
    pub jrow: Vec<usize>,
    pub eval_time: f64,
}

impl Scaled<'_> {
    pub fn values(&mut self, x: &[f64], c: &mut [f64]) -> f64 {
        let t = Instant::now();
        let f = self.nlp.objective(x) * self.sf;
        self.nlp.constraints(x, c);
        for (ci, d) in c.iter_mut().zip(&self.dc) {
            *ci *= d;
        }
        self.eval_time += t.elapsed().as_secs_f64();
        f
    }
    pub fn derivs(&mut self, x: &[f64], g: &mut [f64], jv: &mut [f64]) {
        let t = Instant::now();
        self.nlp.gradient(x, g);
        g.iter_mut().for_each(|v| *v *= self.sf);
        self.nlp.jacobian_values(x, jv);
        for (v, &r) in jv.iter_mut().zip(&self.jrow) {
            *v *= self.dc[r];
        }
        self.eval_time += t.elapsed().as_secs_f64();
    }
    pub fn evaluate(&mut self, p: &mut Point) {
        p.f = self.values(&p.x, &mut p.c);
        self.derivs(&p.x, &mut p.g, &mut p.jv);
    }
    /// IPOPT's rule: scale the objective and each row so that its largest gradient entry at
    /// `p` is at most `target` (factors at least `1e-8`).
    pub fn set_scaling(&mut self, p: &Point, m: usize, target: f64) {
        let gmax = inf_norm(&p.g);
        if gmax > target {
            self.sf = (target / gmax).max(1e-8);
        }
        let mut rmax = vec![0.0f64; m];
        for (k, &r) in self.jrow.iter().enumerate() {
            rmax[r] = rmax[r].max(p.jv[k].abs());
        }
        for i in 0..m {
            if rmax[i] > target {
                self.dc[i] = (target / rmax[i]).max(1e-8);
            }
        }
    }
}
