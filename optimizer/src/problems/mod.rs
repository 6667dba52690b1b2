//! Test and benchmark problems: Hock-Schittkowski, MacMPEC and a synthetic trajectory
//! problem. Each test problem carries its published optimum and feasibility checks that
//! evaluate the residuals directly (in `f64`, without the assembled program or scaling).

pub mod hs;
pub mod macmpec;
pub mod synthetic;

use crate::ad::Residual;
use crate::builder::{ProgramBuilder, VarBlock};

/// A violation check evaluated directly on the original variables.
pub type Check = Box<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// A test problem with its reference optimum.
pub struct TestProblem {
    /// Name as in the collection (e.g. `hs071`, `scholtes4`).
    pub name: &'static str,
    /// The problem.
    pub builder: ProgramBuilder,
    /// Published optimal objective value.
    pub fstar: f64,
    /// Violation checks (constraint, bound and complementarity), each `>= 0`.
    pub checks: Vec<Check>,
    /// Objective evaluated directly.
    pub objective: Vec<Check>,
    /// Whether the solution is degenerate (`G_i = H_i = 0` for some pair).
    pub degenerate: bool,
}

fn gather(blocks: &[VarBlock], x: &[f64]) -> Vec<f64> {
    blocks
        .iter()
        .flat_map(|b| b.range())
        .map(|j| x[j])
        .collect()
}

impl TestProblem {
    /// An empty problem.
    pub fn new(name: &'static str, fstar: f64) -> Self {
        Self {
            name,
            builder: ProgramBuilder::new(),
            fstar,
            checks: vec![],
            objective: vec![],
            degenerate: false,
        }
    }
    /// Adds variables with bounds and a starting point.
    pub fn vars(&mut self, n: usize, lb: f64, ub: f64, x0: &[f64]) -> VarBlock {
        let b = self.builder.add_variables("x", n);
        self.builder.set_bounds(b, lb, ub);
        self.builder.set_initial(b, x0);
        b
    }
    /// Adds a cost term.
    pub fn cost<R: Residual + Clone>(&mut self, blocks: &[VarBlock], r: R) {
        let bl = blocks.to_vec();
        let rc = r.clone();
        self.objective.push(Box::new(move |x| {
            let xl = gather(&bl, x);
            let mut o = vec![0.0; rc.n_out()];
            rc.eval(&xl, &mut o);
            o.iter().sum()
        }));
        self.builder.add_cost(blocks, r);
    }
    /// Adds `lb <= r <= ub`.
    pub fn con<R: Residual + Clone>(&mut self, blocks: &[VarBlock], r: R, lb: f64, ub: f64) {
        let p = r.n_out();
        let bl = blocks.to_vec();
        let rc = r.clone();
        self.checks.push(Box::new(move |x| {
            let xl = gather(&bl, x);
            let mut o = vec![0.0; rc.n_out()];
            rc.eval(&xl, &mut o);
            o.iter()
                .map(|&v| (lb - v).max(v - ub).max(0.0))
                .fold(0.0, f64::max)
        }));
        self.builder
            .add_constraint(blocks, r, &vec![lb; p], &vec![ub; p]);
    }
    /// Adds `0 <= G _|_ H >= 0`.
    pub fn comp<G: Residual + Clone, H: Residual + Clone>(
        &mut self,
        gb: &[VarBlock],
        g: G,
        hb: &[VarBlock],
        h: H,
    ) {
        let (gbl, hbl, gc, hc) = (gb.to_vec(), hb.to_vec(), g.clone(), h.clone());
        self.checks.push(Box::new(move |x| {
            let (xg, xh) = (gather(&gbl, x), gather(&hbl, x));
            let (mut og, mut oh) = (vec![0.0; gc.n_out()], vec![0.0; hc.n_out()]);
            gc.eval(&xg, &mut og);
            hc.eval(&xh, &mut oh);
            og.iter()
                .zip(&oh)
                .map(|(&a, &b)| (-a).max(-b).max(0.0).max(a.min(b).abs()))
                .fold(0.0, f64::max)
        }));
        self.builder.add_complementarity(gb, g, hb, h);
    }
    /// Objective computed directly.
    pub fn eval_objective(&self, x: &[f64]) -> f64 {
        self.objective.iter().map(|c| c(x)).sum()
    }
    /// Max violation computed directly (constraints, bounds, complementarity).
    pub fn eval_violation(&self, x: &[f64]) -> f64 {
        let (xl, xu) = self.builder.bounds();
        let mut v: f64 = 0.0;
        for j in 0..xl.len() {
            v = v.max(xl[j] - x[j]).max(x[j] - xu[j]);
        }
        self.checks.iter().map(|c| c(x)).fold(v, f64::max)
    }
}

/// Looks a test problem up by name (HS, MacMPEC and the infeasible ones).
pub fn by_name(name: &str) -> Option<TestProblem> {
    hs::all()
        .into_iter()
        .chain(macmpec::all())
        .chain([hs::infeasible_disk(), hs::infeasible_square()])
        .find(|p| p.name == name)
}
