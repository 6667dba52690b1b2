//! Block-structured problem builder (in the spirit of Drake's `MathematicalProgram`).
//!
//! Variables are added in named blocks ([`VarBlock`] handles with index ranges); costs,
//! constraints and complementarity pairs are [`Residual`]s bound to a list of blocks. The
//! builder assembles the global sparse Jacobian and Hessian from the blocks each binding
//! touches; per-binding derivatives are dense and come from automatic differentiation.
//! [`ProgramBuilder::build`] applies a complementarity [`Reformulation`] and returns a
//! [`Program`] implementing [`Nlp`].

use std::ops::Range;
use std::sync::Arc;

use crate::ad::{erase, Affine, AnyResidual, MinusSlack, PairProduct, Product, Residual};
use crate::nlp::{HessianBlock, Nlp};

/// How complementarity constraints are turned into NLP constraints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reformulation {
    /// Fletcher's slack form (paper eqs. 26-29; default): slacks `alpha = G(x)`, `beta = H(x)`,
    /// `alpha, beta >= 0`, `alpha_i beta_i <= eps`.
    Slack,
    /// Anitescu's product form (eqs. 23-25): `G >= 0`, `H >= 0`, `G_i H_i <= eps`.
    Product,
    /// Slack variables with an objective penalty.
    Penalty,
}

/// A handle to a contiguous block of decision variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VarBlock {
    /// First global index.
    pub start: usize,
    /// Number of variables.
    pub len: usize,
}

impl VarBlock {
    /// Global index range.
    pub fn range(&self) -> Range<usize> {
        self.start..self.start + self.len
    }
    /// Global index of element `i`.
    pub fn index(&self, i: usize) -> usize {
        assert!(i < self.len);
        self.start + i
    }
    /// The single variable `i` as a block.
    pub fn at(&self, i: usize) -> VarBlock {
        self.slice(i..i + 1)
    }
    /// A sub-block.
    pub fn slice(&self, r: Range<usize>) -> VarBlock {
        assert!(r.end <= self.len && r.start <= r.end);
        VarBlock {
            start: self.start + r.start,
            len: r.end - r.start,
        }
    }
}

/// Identifies a cost added to a builder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CostId(pub usize);
/// Identifies a constraint added to a builder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ConstraintId(pub usize);
/// Identifies a complementarity constraint added to a builder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ComplementarityId(pub usize);

/// Names the elements of a variable block, a constraint or a complementarity pair for
/// messages: element `i` -> e.g. `kinematics of interval 30 (knot 30 to 31), x`.
pub type RowNames = Arc<dyn Fn(usize) -> String + Send + Sync>;

/// A residual bound to global variable indices.
#[derive(Clone)]
pub struct Binding {
    /// Name for logs and inspection.
    pub name: String,
    /// What each output is, for messages (without it, `name[i]`).
    pub rows: Option<RowNames>,
    /// Global variable indices, in the order the residual sees them.
    pub vars: Vec<usize>,
    pub(crate) res: Arc<dyn AnyResidual>,
}

impl Binding {
    /// Number of outputs.
    pub fn n_out(&self) -> usize {
        self.res.n_out()
    }
    /// Whether the residual was declared linear.
    pub fn is_linear(&self) -> bool {
        self.res.linear()
    }
    /// Gathers the local point of this binding from `x` into `xl` (reused scratch).
    fn gather(&self, x: &[f64], xl: &mut Vec<f64>) {
        xl.clear();
        xl.extend(self.vars.iter().map(|&j| x[j]));
    }
    /// Evaluates the residual into `out` (length `n_out`), with `xl` as scratch.
    fn eval_into(&self, x: &[f64], xl: &mut Vec<f64>, out: &mut [f64]) {
        self.gather(x, xl);
        self.res.value(xl, out);
    }
    /// The dense local Jacobian into `jac` (`n_out x vars.len()`), with scratch `xl`, `out`.
    fn jacobian_into(&self, x: &[f64], xl: &mut Vec<f64>, out: &mut Vec<f64>, jac: &mut [f64]) {
        self.gather(x, xl);
        out.resize(self.n_out(), 0.0);
        self.res.jacobian(xl, out, jac);
    }
    /// The dense local Hessian of `sum_i w_i r_i` into `h` (resized), with scratch `xl`.
    fn hessian_into(&self, x: &[f64], w: &[f64], xl: &mut Vec<f64>, h: &mut Vec<f64>) {
        self.gather(x, xl);
        h.clear();
        h.resize(xl.len() * xl.len(), 0.0);
        self.res.weighted_hessian(xl, w, h);
    }
    /// Evaluates the residual at a global point `x`.
    pub fn eval(&self, x: &[f64]) -> Vec<f64> {
        let xl: Vec<f64> = self.vars.iter().map(|&j| x[j]).collect();
        let mut out = vec![0.0; self.n_out()];
        self.res.value(&xl, &mut out);
        out
    }
    /// Evaluates the dense local Jacobian (`n_out x vars.len()`, row-major).
    pub fn jacobian(&self, x: &[f64]) -> Vec<f64> {
        let xl: Vec<f64> = self.vars.iter().map(|&j| x[j]).collect();
        let mut out = vec![0.0; self.n_out()];
        let mut jac = vec![0.0; self.n_out() * xl.len()];
        self.res.jacobian(&xl, &mut out, &mut jac);
        jac
    }
    /// Evaluates the dense local Hessian of `sum_i w_i r_i`.
    pub fn hessian(&self, x: &[f64], w: &[f64]) -> Vec<f64> {
        let xl: Vec<f64> = self.vars.iter().map(|&j| x[j]).collect();
        let mut h = vec![0.0; xl.len() * xl.len()];
        self.res.weighted_hessian(&xl, w, &mut h);
        h
    }
}

/// A cost term: `weight * sum_i r_i(x)`.
#[derive(Clone)]
pub struct Cost {
    /// The bound residual.
    pub binding: Binding,
    /// Multiplier of the summed outputs.
    pub weight: f64,
}

/// A constraint `lb <= r(x) <= ub`.
#[derive(Clone)]
pub struct Constraint {
    /// The bound residual.
    pub binding: Binding,
    /// Lower bounds.
    pub lb: Vec<f64>,
    /// Upper bounds.
    pub ub: Vec<f64>,
}

/// One violated element, from [`ProgramBuilder::worst_violations`].
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// The bound, constraint or pair and the element, by the names the transcription gave
    /// it (e.g. `dynamics of interval 13 (knot 13 to 14), hip`), else by index
    /// (`dynamics[13][2]`).
    pub what: String,
    /// By how much it is violated (in the units of its residual).
    pub amount: f64,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} by {:.2e}", self.what, self.amount)
    }
}

/// Where a violation is: a variable block, a constraint or a pair (by index).
#[derive(Clone, Copy, Debug)]
enum Place {
    Bound(usize),
    Constraint(usize),
    Pair(usize),
}

/// A complementarity constraint `0 <= G(x) _|_ H(x) >= 0` (elementwise).
#[derive(Clone)]
pub struct Complementarity {
    /// Name.
    pub name: String,
    /// What each element is, for messages (without it, `name[i]`).
    pub rows: Option<RowNames>,
    /// `G` bound to its variables.
    pub g: Binding,
    /// `H` bound to its variables.
    pub h: Binding,
    g_minus: Arc<dyn AnyResidual>,
    h_minus: Arc<dyn AnyResidual>,
    product: Arc<dyn AnyResidual>,
}

/// Builds a block-structured NLP with complementarity constraints.
#[derive(Clone, Default)]
pub struct ProgramBuilder {
    /// Variable block names and handles, in creation order.
    pub blocks: Vec<(String, VarBlock)>,
    /// What each entry of a block is, for messages (parallel to `blocks`).
    block_rows: Vec<Option<RowNames>>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    x0: Vec<f64>,
    /// Costs.
    pub costs: Vec<Cost>,
    /// Constraints.
    pub constraints: Vec<Constraint>,
    /// Complementarity constraints.
    pub complementarities: Vec<Complementarity>,
    /// Threads the built [`Program`] evaluates its Hessian on (`None`: its default).
    pub threads: Option<usize>,
}

fn vars_of(blocks: &[VarBlock]) -> Vec<usize> {
    blocks.iter().flat_map(|b| b.range()).collect()
}

impl ProgramBuilder {
    /// An empty program.
    pub fn new() -> Self {
        Self::default()
    }
    /// Number of variables so far.
    pub fn num_vars(&self) -> usize {
        self.x0.len()
    }
    /// Adds a block of `len` free variables with initial value 0.
    pub fn add_variables(&mut self, name: &str, len: usize) -> VarBlock {
        let b = VarBlock {
            start: self.x0.len(),
            len,
        };
        self.xl.extend(std::iter::repeat_n(f64::NEG_INFINITY, len));
        self.xu.extend(std::iter::repeat_n(f64::INFINITY, len));
        self.x0.extend(std::iter::repeat_n(0.0, len));
        self.blocks.push((name.to_string(), b));
        self.block_rows.push(None);
        b
    }
    /// Sets the same bounds on every variable of a block.
    pub fn set_bounds(&mut self, b: VarBlock, lb: f64, ub: f64) {
        for j in b.range() {
            self.xl[j] = lb;
            self.xu[j] = ub;
        }
    }
    /// Sets per-variable bounds of a block.
    pub fn set_bounds_vec(&mut self, b: VarBlock, lb: &[f64], ub: &[f64]) {
        assert!(lb.len() == b.len && ub.len() == b.len);
        self.xl[b.range()].copy_from_slice(lb);
        self.xu[b.range()].copy_from_slice(ub);
    }
    /// Sets the initial guess of a block.
    pub fn set_initial(&mut self, b: VarBlock, x: &[f64]) {
        assert_eq!(x.len(), b.len);
        self.x0[b.range()].copy_from_slice(x);
    }
    /// The current initial guess.
    pub fn initial_guess(&self) -> &[f64] {
        &self.x0
    }
    /// Variable bounds.
    pub fn bounds(&self) -> (&[f64], &[f64]) {
        (&self.xl, &self.xu)
    }
    fn bind<R: Residual>(&self, name: &str, blocks: &[VarBlock], r: R) -> Binding {
        Binding {
            name: name.to_string(),
            rows: None,
            vars: vars_of(blocks),
            res: erase(r),
        }
    }
    /// Adds the cost `sum_i r_i(x)` over the given blocks.
    pub fn add_cost<R: Residual>(&mut self, blocks: &[VarBlock], r: R) -> CostId {
        self.add_weighted_cost("cost", blocks, r, 1.0)
    }
    /// Adds the named cost `weight * sum_i r_i(x)`.
    pub fn add_weighted_cost<R: Residual>(
        &mut self,
        name: &str,
        blocks: &[VarBlock],
        r: R,
        weight: f64,
    ) -> CostId {
        let binding = self.bind(name, blocks, r);
        self.costs.push(Cost { binding, weight });
        CostId(self.costs.len() - 1)
    }
    /// Adds `lb <= r(x) <= ub` (equalities where `lb == ub`).
    pub fn add_constraint<R: Residual>(
        &mut self,
        blocks: &[VarBlock],
        r: R,
        lb: &[f64],
        ub: &[f64],
    ) -> ConstraintId {
        self.add_named_constraint("constraint", blocks, r, lb, ub)
    }
    /// Adds a named constraint `lb <= r(x) <= ub`.
    pub fn add_named_constraint<R: Residual>(
        &mut self,
        name: &str,
        blocks: &[VarBlock],
        r: R,
        lb: &[f64],
        ub: &[f64],
    ) -> ConstraintId {
        assert_eq!(lb.len(), r.n_out(), "lb length");
        assert_eq!(ub.len(), r.n_out(), "ub length");
        let binding = self.bind(name, blocks, r);
        self.constraints.push(Constraint {
            binding,
            lb: lb.to_vec(),
            ub: ub.to_vec(),
        });
        ConstraintId(self.constraints.len() - 1)
    }
    /// Adds `r(x) = 0`.
    pub fn add_equality<R: Residual>(&mut self, blocks: &[VarBlock], r: R) -> ConstraintId {
        let z = vec![0.0; r.n_out()];
        self.add_constraint(blocks, r, &z, &z)
    }
    /// Adds `r(x) >= 0`.
    pub fn add_inequality<R: Residual>(&mut self, blocks: &[VarBlock], r: R) -> ConstraintId {
        let z = vec![0.0; r.n_out()];
        let inf = vec![f64::INFINITY; r.n_out()];
        self.add_constraint(blocks, r, &z, &inf)
    }
    /// Adds the linear constraint `lb <= A x <= ub` with row-major dense `A` over the blocks.
    pub fn add_linear_constraint(
        &mut self,
        blocks: &[VarBlock],
        a: &[f64],
        lb: &[f64],
        ub: &[f64],
    ) -> ConstraintId {
        let r = Affine {
            a: a.to_vec(),
            b: vec![0.0; lb.len()],
        };
        assert_eq!(a.len(), lb.len() * vars_of(blocks).len());
        self.add_named_constraint("linear", blocks, r, lb, ub)
    }
    /// Adds the complementarity constraint `0 <= G(x) _|_ H(x) >= 0`, elementwise over the
    /// outputs of `g` (bound to `g_blocks`) and `h` (bound to `h_blocks`).
    pub fn add_complementarity<G: Residual + Clone, H: Residual + Clone>(
        &mut self,
        g_blocks: &[VarBlock],
        g: G,
        h_blocks: &[VarBlock],
        h: H,
    ) -> ComplementarityId {
        let name = format!("compl{}", self.complementarities.len());
        self.add_named_complementarity(&name, g_blocks, g, h_blocks, h)
    }
    /// [`ProgramBuilder::add_complementarity`] with a name (used in logs and in the report
    /// of violated constraints).
    pub fn add_named_complementarity<G: Residual + Clone, H: Residual + Clone>(
        &mut self,
        name: &str,
        g_blocks: &[VarBlock],
        g: G,
        h_blocks: &[VarBlock],
        h: H,
    ) -> ComplementarityId {
        assert_eq!(
            g.n_out(),
            h.n_out(),
            "G and H must have the same number of outputs"
        );
        let gv = vars_of(g_blocks);
        let ng = gv.len();
        let nh = vars_of(h_blocks).len();
        let c = Complementarity {
            name: name.to_string(),
            rows: None,
            g_minus: erase(MinusSlack { r: g.clone(), ng }),
            h_minus: erase(MinusSlack {
                r: h.clone(),
                ng: nh,
            }),
            product: erase(Product {
                g: g.clone(),
                h: h.clone(),
                ng,
            }),
            g: self.bind(&format!("{name} G"), g_blocks, g),
            h: self.bind(&format!("{name} H"), h_blocks, h),
        };
        self.complementarities.push(c);
        ComplementarityId(self.complementarities.len() - 1)
    }

    /// Names the entries of the block `b` (as added by [`Self::add_variables`]) in messages.
    pub fn name_block_entries(
        &mut self,
        b: VarBlock,
        names: impl Fn(usize) -> String + Send + Sync + 'static,
    ) {
        if let Some(k) = self.blocks.iter().position(|(_, x)| *x == b) {
            self.block_rows[k] = Some(Arc::new(names));
        }
    }
    /// Names the rows of the constraint `id` in messages.
    pub fn name_constraint_rows(
        &mut self,
        id: ConstraintId,
        names: impl Fn(usize) -> String + Send + Sync + 'static,
    ) {
        self.constraints[id.0].binding.rows = Some(Arc::new(names));
    }
    /// Names every row of constraint `id` `label` in messages (a one-row constraint, or rows
    /// that share one meaning).
    pub fn name_constraint(&mut self, id: ConstraintId, label: String) {
        self.name_constraint_rows(id, move |_| label.clone());
    }
    /// Names the elements of the pair `id` in messages (its sides add `side G` / `side H`).
    pub fn name_pair_rows(
        &mut self,
        id: ComplementarityId,
        names: impl Fn(usize) -> String + Send + Sync + 'static,
    ) {
        let names: RowNames = Arc::new(names);
        let c = &mut self.complementarities[id.0];
        // A piece NLP (crate::stationarity::piece) holds each side as a constraint.
        let (g, h) = (names.clone(), names.clone());
        c.g.rows = Some(Arc::new(move |i| format!("{}, side G", g(i))));
        c.h.rows = Some(Arc::new(move |i| format!("{}, side H", h(i))));
        c.rows = Some(names);
    }

    /// The `count` largest violations at `x` of the bounds, the constraints and the
    /// complementarity pairs (a side below zero, or `min(G_i, H_i) > 0`), largest first, each
    /// named by its block, constraint or pair and the element index.
    pub fn worst_violations(&self, x: &[f64], count: usize) -> Vec<Violation> {
        let mut all = self.violations(x);
        all.sort_by(|a, b| b.0.total_cmp(&a.0));
        all.truncate(count);
        all.into_iter()
            .map(|(amount, place, i)| {
                let what = match place {
                    Place::Bound(k) => match &self.block_rows[k] {
                        Some(f) => format!("bound on {}", f(i)),
                        None => format!("bound {}[{i}]", self.blocks[k].0),
                    },
                    Place::Constraint(k) => {
                        let b = &self.constraints[k].binding;
                        match &b.rows {
                            Some(f) => f(i),
                            None => format!("{}[{i}]", b.name),
                        }
                    }
                    Place::Pair(k) => {
                        let c = &self.complementarities[k];
                        match &c.rows {
                            Some(f) => f(i),
                            None => format!("{}[{i}]", c.name),
                        }
                    }
                };
                Violation { what, amount }
            })
            .collect()
    }

    /// The largest violation at `x` (0 at a feasible point), measured as in
    /// [`ProgramBuilder::worst_violations`].
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        self.violations(x).iter().fold(0.0, |a, v| a.max(v.0))
    }

    /// Every positive violation at `x`: (amount, where, element).
    fn violations(&self, x: &[f64]) -> Vec<(f64, Place, usize)> {
        let mut out = Vec::new();
        let mut push = |amount: f64, place: Place, i: usize| {
            if amount > 0.0 {
                out.push((amount, place, i));
            }
        };
        for (k, (_, blk)) in self.blocks.iter().enumerate() {
            for i in 0..blk.len {
                let j = blk.start + i;
                push(
                    (self.xl[j] - x[j]).max(x[j] - self.xu[j]),
                    Place::Bound(k),
                    i,
                );
            }
        }
        for (k, c) in self.constraints.iter().enumerate() {
            for (i, v) in c.binding.eval(x).into_iter().enumerate() {
                push((c.lb[i] - v).max(v - c.ub[i]), Place::Constraint(k), i);
            }
        }
        for (k, p) in self.complementarities.iter().enumerate() {
            let (g, h) = (p.g.eval(x), p.h.eval(x));
            for i in 0..g.len() {
                push((-g[i]).max(-h[i]).max(g[i].min(h[i])), Place::Pair(k), i);
            }
        }
        out
    }

    /// Assembles the NLP with the chosen reformulation of the complementarity constraints.
    /// `eps` is the initial relaxation (`alpha_i beta_i <= eps`) and `rho` the initial
    /// penalty weight (penalty form only); both can be changed on the [`Program`].
    pub fn build(&self, form: Reformulation) -> Program {
        let mut xl = self.xl.clone();
        let mut xu = self.xu.clone();
        let mut x0 = self.x0.clone();
        // Project the guess into the bounds: the SQP keeps iterates within them.
        for j in 0..x0.len() {
            x0[j] = x0[j].max(xl[j]).min(xu[j]);
        }
        let mut rows: Vec<Constraint> = self.constraints.clone();
        let mut costs: Vec<Cost> = self.costs.clone();
        let mut eps_rows = Vec::new();
        let mut penalty_costs = Vec::new();
        let mut comps = Vec::new();
        let inf = f64::INFINITY;
        for c in &self.complementarities {
            let p = c.g.n_out();
            let gv = c.g.eval(&x0);
            let hv = c.h.eval(&x0);
            match form {
                Reformulation::Slack | Reformulation::Penalty => {
                    let a0 = x0.len();
                    for i in 0..p {
                        xl.push(0.0);
                        xu.push(inf);
                        x0.push(gv[i].max(0.0));
                    }
                    let b0 = x0.len();
                    for i in 0..p {
                        xl.push(0.0);
                        xu.push(inf);
                        x0.push(hv[i].max(0.0));
                    }
                    let z = vec![0.0; p];
                    let mut gvars = c.g.vars.clone();
                    gvars.extend(a0..a0 + p);
                    let mut hvars = c.h.vars.clone();
                    hvars.extend(b0..b0 + p);
                    rows.push(Constraint {
                        binding: Binding {
                            name: format!("{}:G-alpha", c.name),
                            rows: None,
                            vars: gvars,
                            res: c.g_minus.clone(),
                        },
                        lb: z.clone(),
                        ub: z.clone(),
                    });
                    rows.push(Constraint {
                        binding: Binding {
                            name: format!("{}:H-beta", c.name),
                            rows: None,
                            vars: hvars,
                            res: c.h_minus.clone(),
                        },
                        lb: z.clone(),
                        ub: z,
                    });
                    for i in 0..p {
                        let b = Binding {
                            name: format!("{}:alpha*beta[{i}]", c.name),
                            rows: None,
                            vars: vec![a0 + i, b0 + i],
                            res: erase(PairProduct),
                        };
                        if form == Reformulation::Slack {
                            eps_rows.push(rows.len());
                            rows.push(Constraint {
                                binding: b,
                                lb: vec![-inf],
                                ub: vec![0.0],
                            });
                        } else {
                            penalty_costs.push(costs.len());
                            costs.push(Cost {
                                binding: b,
                                weight: 1.0,
                            });
                        }
                    }
                    comps.push((a0..a0 + p, b0..b0 + p));
                }
                Reformulation::Product => {
                    let z = vec![0.0; p];
                    let infs = vec![inf; p];
                    rows.push(Constraint {
                        binding: c.g.clone(),
                        lb: z.clone(),
                        ub: infs.clone(),
                    });
                    rows.push(Constraint {
                        binding: c.h.clone(),
                        lb: z,
                        ub: infs,
                    });
                    let mut vars = c.g.vars.clone();
                    vars.extend(c.h.vars.iter().copied());
                    eps_rows.push(rows.len());
                    rows.push(Constraint {
                        binding: Binding {
                            name: format!("{}:G*H", c.name),
                            rows: None,
                            vars,
                            res: c.product.clone(),
                        },
                        lb: vec![-inf; p],
                        ub: vec![0.0; p],
                    });
                }
            }
        }
        let mut p = Program::assemble(
            xl,
            xu,
            x0,
            costs,
            rows,
            eps_rows,
            penalty_costs,
            self.complementarities.clone(),
            comps,
        );
        if let Some(t) = self.threads {
            p.threads = t.max(1);
        }
        p
    }
}

/// The assembled NLP: implements [`Nlp`]. Constraint rows are laid out constraint by
/// constraint in the order they were added, followed by the reformulated complementarity
/// rows.
pub struct Program {
    xl: Vec<f64>,
    xu: Vec<f64>,
    x0: Vec<f64>,
    /// Costs (including penalty terms).
    pub costs: Vec<Cost>,
    /// Constraint blocks.
    pub rows: Vec<Constraint>,
    row0: Vec<usize>,
    m: usize,
    cl: Vec<f64>,
    cu: Vec<f64>,
    eps_rows: Vec<usize>,
    penalty_costs: Vec<usize>,
    /// The original complementarity constraints (for residual reporting).
    pub complementarities: Vec<Complementarity>,
    /// Slack ranges `(alpha, beta)` per complementarity (slack and penalty forms).
    pub slack_ranges: Vec<(Range<usize>, Range<usize>)>,
    jac_struct: Vec<(usize, usize)>,
    hess_struct: Vec<(usize, usize)>,
    /// Per cost / row block: offset into the Hessian values (`usize::MAX` if linear).
    hess_off_cost: Vec<usize>,
    hess_off_row: Vec<usize>,
    linear_row: Vec<bool>,
    compl_row: Vec<bool>,
    eps: f64,
    /// Threads the Lagrangian Hessian is evaluated on (its blocks are independent), used
    /// from 64 blocks on. Default: the available parallelism, at most 4.
    pub threads: usize,
}

/// A block of the Lagrangian Hessian: cost `k` or constraint block `k`.
#[derive(Clone, Copy)]
enum HessianTerm {
    Cost(usize),
    Row(usize),
}

fn push_local_hessian(vars: &[usize], hs: &mut Vec<(usize, usize)>) {
    for a in 0..vars.len() {
        for b in 0..=a {
            let (i, j) = (vars[a], vars[b]);
            hs.push((i.max(j), i.min(j)));
        }
    }
}

fn scatter_local_hessian(vars: &[usize], h: &[f64], w: f64, out: &mut [f64]) {
    let n = vars.len();
    let mut k = 0;
    for a in 0..n {
        for b in 0..=a {
            // Two local entries landing on one global diagonal count twice.
            let f = if a != b && vars[a] == vars[b] {
                2.0
            } else {
                1.0
            };
            out[k] = w * f * h[a * n + b];
            k += 1;
        }
    }
}

impl Program {
    /// The nonlinear costs and constraint blocks, each with the offset of its lower-triangle
    /// block in the Hessian values (consecutive, costs first) and its binding.
    fn hessian_terms(&self) -> impl Iterator<Item = (HessianTerm, usize, &Binding)> + '_ {
        let costs = (self.costs.iter().enumerate())
            .map(|(k, c)| (HessianTerm::Cost(k), self.hess_off_cost[k], &c.binding));
        let rows = (self.rows.iter().enumerate())
            .map(|(k, r)| (HessianTerm::Row(k), self.hess_off_row[k], &r.binding));
        costs.chain(rows).filter(|t| t.1 != usize::MAX)
    }

    #[allow(clippy::too_many_arguments)]
    fn assemble(
        xl: Vec<f64>,
        xu: Vec<f64>,
        x0: Vec<f64>,
        costs: Vec<Cost>,
        rows: Vec<Constraint>,
        eps_rows: Vec<usize>,
        penalty_costs: Vec<usize>,
        complementarities: Vec<Complementarity>,
        slack_ranges: Vec<(Range<usize>, Range<usize>)>,
    ) -> Self {
        let mut row0 = Vec::with_capacity(rows.len());
        let mut m = 0;
        let (mut cl, mut cu, mut jac_struct, mut linear_row) = (vec![], vec![], vec![], vec![]);
        for r in &rows {
            row0.push(m);
            let p = r.binding.n_out();
            for i in 0..p {
                for &j in &r.binding.vars {
                    jac_struct.push((m + i, j));
                }
                linear_row.push(r.binding.is_linear());
            }
            cl.extend_from_slice(&r.lb);
            cu.extend_from_slice(&r.ub);
            m += p;
        }
        let mut compl_row = vec![false; m];
        for &r in &eps_rows {
            for i in 0..rows[r].binding.n_out() {
                compl_row[row0[r] + i] = true;
            }
        }
        let mut hess_struct = Vec::new();
        let mut hess_off_cost = Vec::new();
        for c in &costs {
            if c.binding.is_linear() {
                hess_off_cost.push(usize::MAX);
            } else {
                hess_off_cost.push(hess_struct.len());
                push_local_hessian(&c.binding.vars, &mut hess_struct);
            }
        }
        let mut hess_off_row = Vec::new();
        for r in &rows {
            if r.binding.is_linear() {
                hess_off_row.push(usize::MAX);
            } else {
                hess_off_row.push(hess_struct.len());
                push_local_hessian(&r.binding.vars, &mut hess_struct);
            }
        }
        Self {
            xl,
            xu,
            x0,
            costs,
            rows,
            row0,
            m,
            cl,
            cu,
            eps_rows,
            penalty_costs,
            complementarities,
            slack_ranges,
            jac_struct,
            hess_struct,
            hess_off_cost,
            hess_off_row,
            linear_row,
            compl_row,
            eps: 0.0,
            threads: std::thread::available_parallelism().map_or(1, |n| n.get().min(4)),
        }
    }

    /// Sets the complementarity relaxation `G_i H_i <= eps` (slack and product forms).
    pub fn set_eps(&mut self, eps: f64) {
        self.eps = eps;
        for &r in &self.eps_rows {
            let r0 = self.row0[r];
            for i in 0..self.rows[r].binding.n_out() {
                self.cu[r0 + i] = eps;
                self.rows[r].ub[i] = eps;
            }
        }
    }
    /// Current relaxation.
    pub fn eps(&self) -> f64 {
        self.eps
    }
    /// Sets the weight `rho` of the complementarity penalty (penalty form).
    pub fn set_penalty(&mut self, rho: f64) {
        for &c in &self.penalty_costs {
            self.costs[c].weight = rho;
        }
    }
    /// Whether the program has complementarity constraints.
    pub fn has_complementarity(&self) -> bool {
        !self.complementarities.is_empty()
    }
    /// Replaces the starting point (projected into the bounds).
    pub fn set_initial_point(&mut self, x: &[f64]) {
        for j in 0..self.x0.len() {
            self.x0[j] = x[j].max(self.xl[j]).min(self.xu[j]);
        }
    }
    /// Overrides the bounds of variable `j` (used to fix a complementarity branch).
    pub fn set_variable_bounds(&mut self, j: usize, lb: f64, ub: f64) {
        self.xl[j] = lb;
        self.xu[j] = ub;
    }
    /// Variable bounds of the assembled program (including slacks).
    pub fn variable_bounds_vec(&self) -> (&[f64], &[f64]) {
        (&self.xl, &self.xu)
    }
    /// First row of constraint block `k`.
    pub fn row_offset(&self, k: usize) -> usize {
        self.row0[k]
    }
}

impl Nlp for Program {
    fn n(&self) -> usize {
        self.x0.len()
    }
    fn m(&self) -> usize {
        self.m
    }
    fn variable_bounds(&self, xl: &mut [f64], xu: &mut [f64]) {
        xl.copy_from_slice(&self.xl);
        xu.copy_from_slice(&self.xu);
    }
    fn constraint_bounds(&self, cl: &mut [f64], cu: &mut [f64]) {
        cl.copy_from_slice(&self.cl);
        cu.copy_from_slice(&self.cu);
    }
    fn initial_point(&self, x: &mut [f64]) {
        x.copy_from_slice(&self.x0);
    }
    fn objective(&self, x: &[f64]) -> f64 {
        let (mut xl, mut out) = (Vec::new(), Vec::new());
        self.costs
            .iter()
            .map(|c| {
                out.resize(c.binding.n_out(), 0.0);
                c.binding.eval_into(x, &mut xl, &mut out);
                c.weight * out.iter().sum::<f64>()
            })
            .sum()
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g.iter_mut().for_each(|v| *v = 0.0);
        let (mut xl, mut out, mut jac) = (Vec::new(), Vec::new(), Vec::new());
        for c in &self.costs {
            let b = &c.binding;
            let nl = b.vars.len();
            jac.resize(b.n_out() * nl, 0.0);
            b.jacobian_into(x, &mut xl, &mut out, &mut jac);
            for i in 0..b.n_out() {
                for (a, &j) in b.vars.iter().enumerate() {
                    g[j] += c.weight * jac[i * nl + a];
                }
            }
        }
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        let mut xl = Vec::new();
        for (k, r) in self.rows.iter().enumerate() {
            let r0 = self.row0[k];
            r.binding
                .eval_into(x, &mut xl, &mut c[r0..r0 + r.binding.n_out()]);
        }
    }
    fn jacobian_structure(&self) -> &[(usize, usize)] {
        &self.jac_struct
    }
    fn jacobian_values(&self, x: &[f64], vals: &mut [f64]) {
        let (mut xl, mut out) = (Vec::new(), Vec::new());
        let mut off = 0;
        for r in &self.rows {
            let len = r.binding.n_out() * r.binding.vars.len();
            r.binding
                .jacobian_into(x, &mut xl, &mut out, &mut vals[off..off + len]);
            off += len;
        }
    }
    fn hessian_structure(&self) -> &[(usize, usize)] {
        &self.hess_struct
    }
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], vals: &mut [f64]) {
        // One block of `vals` per nonlinear cost and row, consecutive in this order.
        let mut blocks: Vec<(HessianTerm, &mut [f64])> = Vec::new();
        let mut rest: &mut [f64] = vals;
        for (term, off, b) in self.hessian_terms() {
            let nl = b.vars.len();
            assert_eq!(
                off + rest.len(),
                self.hess_struct.len(),
                "Hessian blocks are consecutive"
            );
            let (blk, tail) = std::mem::take(&mut rest).split_at_mut(nl * (nl + 1) / 2);
            blocks.push((term, blk));
            rest = tail;
        }
        let fill = |group: &mut [(HessianTerm, &mut [f64])]| {
            let (mut xl, mut h, mut ones) = (Vec::new(), Vec::new(), Vec::new());
            for (term, out) in group.iter_mut() {
                let (b, w, scale) = match *term {
                    HessianTerm::Cost(k) => {
                        let c = &self.costs[k];
                        ones.resize(c.binding.n_out(), 1.0);
                        (&c.binding, &ones[..c.binding.n_out()], sigma * c.weight)
                    }
                    HessianTerm::Row(k) => {
                        let b = &self.rows[k].binding;
                        (b, &lambda[self.row0[k]..self.row0[k] + b.n_out()], 1.0)
                    }
                };
                if scale == 0.0 || w.iter().all(|&v| v == 0.0) {
                    out.iter_mut().for_each(|v| *v = 0.0);
                    continue;
                }
                b.hessian_into(x, w, &mut xl, &mut h);
                scatter_local_hessian(&b.vars, &h, scale, out);
            }
        };
        // The blocks are independent: split them over the cores in contiguous groups of
        // about equal size (a block's size stands for its cost).
        let threads = if blocks.len() >= 64 { self.threads } else { 1 };
        if threads <= 1 {
            fill(&mut blocks);
            return;
        }
        let total: usize = blocks.iter().map(|b| b.1.len() + 1).sum();
        let mut groups: Vec<&mut [(HessianTerm, &mut [f64])]> = Vec::new();
        let mut rest = blocks.as_mut_slice();
        let mut acc = 0;
        for g in 1..threads {
            let mut cut = 0;
            while cut < rest.len() && acc < total * g / threads {
                acc += rest[cut].1.len() + 1;
                cut += 1;
            }
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(cut);
            groups.push(head);
            rest = tail;
        }
        std::thread::scope(|s| {
            for g in groups {
                s.spawn(|| fill(g));
            }
            fill(rest);
        });
    }
    fn is_linear_row(&self, i: usize) -> bool {
        self.linear_row[i]
    }
    fn is_complementarity_row(&self, i: usize) -> bool {
        self.compl_row[i]
    }
    fn hessian_blocks(&self) -> Vec<HessianBlock> {
        self.hessian_terms()
            .map(|(_, offset, b)| HessianBlock {
                offset,
                vars: b.vars.clone(),
            })
            .collect()
    }
}
