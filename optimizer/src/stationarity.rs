//! A certificate of MPCC stationarity for a computed point.
//!
//! At a solution of an MPCC with biactive pairs (`G_i = H_i = 0`, e.g. a sticking contact's
//! friction pairs) the NLP multipliers of the reformulated problem need not exist, so an NLP
//! KKT test can fail at a perfectly good point. This module checks the MPCC's own conditions
//! instead (Scheel & Scholtes 2000): with the active constraints at `x`,
//!
//! ```text
//! grad f = sum_eq lambda_e grad c_e + sum_active mu_a grad c_a + sum_bounds nu_j e_j
//!        + sum_pairs (xi_i grad G_i + eta_i grad H_i)
//! ```
//! with `mu, nu` of the sign of their active side, `xi_i` free where only `G_i = 0` (and
//! `eta_i = 0`), and vice versa; at biactive pairs **strong** stationarity asks
//! `xi_i, eta_i >= 0`, **weak** stationarity leaves them free. The best multipliers in the
//! least-squares sense come from one convex QP (Clarabel); the relative residual
//! `||r||_inf / max(1, ||grad f||_inf)` is the stationarity measure.

use crate::builder::ProgramBuilder;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// The result of [`certify`].
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stationarity {
    /// Relative stationarity residual with strong-stationarity signs at biactive pairs.
    pub strong: f64,
    /// The same with free biactive multipliers (weak stationarity).
    pub weak: f64,
    /// Max violation of constraints, bounds and complementarity (`max |min(G, H)|`).
    pub feasibility: f64,
    /// Number of biactive complementarity pairs.
    pub biactive: usize,
    /// Number of active constraints and bounds used.
    pub active: usize,
}

/// Sign of an active term's multiplier.
#[derive(Clone, Copy, PartialEq)]
enum Sign {
    Free,
    NonNegative,
    NonPositive,
}

/// Check MPCC stationarity of `builder`'s problem at its original variables `x`, treating
/// constraints within `act_tol` of a bound as active.
pub fn certify(builder: &ProgramBuilder, x: &[f64], act_tol: f64) -> Stationarity {
    check(builder, x, act_tol, true)
}

/// [`certify`]'s strong-stationarity residual alone (one QP, not two: the piece solves ask
/// only whether a flip is needed).
pub fn strong_residual(builder: &ProgramBuilder, x: &[f64], act_tol: f64) -> f64 {
    check(builder, x, act_tol, false).strong
}

/// [`certify`], with the weak residual left at NaN unless `weak`.
fn check(builder: &ProgramBuilder, x: &[f64], act_tol: f64, weak: bool) -> Stationarity {
    let n = builder.num_vars();
    let mut grad = vec![0.0; n];
    for c in &builder.costs {
        let jac = c.binding.jacobian(x);
        let k = c.binding.vars.len();
        for i in 0..c.binding.n_out() {
            for (j, &v) in c.binding.vars.iter().enumerate() {
                grad[v] += c.weight * jac[i * k + j];
            }
        }
    }
    // Active terms: (sparse gradient, sign, biactive?).
    let mut terms: Vec<Term> = Vec::new();
    let mut feas: f64 = 0.0;
    let row = |jac: &[f64], vars: &[usize], i: usize| -> Vec<(usize, f64)> {
        let k = vars.len();
        vars.iter()
            .enumerate()
            .map(|(j, &v)| (v, jac[i * k + j]))
            .filter(|(_, a)| *a != 0.0)
            .collect()
    };
    for c in &builder.constraints {
        let val = c.binding.eval(x);
        let jac = c.binding.jacobian(x);
        for i in 0..val.len() {
            let (lo, hi) = (c.lb[i], c.ub[i]);
            feas = feas.max(lo - val[i]).max(val[i] - hi);
            let sign = if lo == hi {
                Some(Sign::Free)
            } else if val[i] - lo <= act_tol {
                Some(Sign::NonNegative)
            } else if hi - val[i] <= act_tol {
                Some(Sign::NonPositive)
            } else {
                None
            };
            if let Some(s) = sign {
                terms.push((row(&jac, &c.binding.vars, i), s, false));
            }
        }
    }
    let (xl, xu) = builder.bounds();
    for j in 0..n {
        feas = feas.max(xl[j] - x[j]).max(x[j] - xu[j]);
        if xl[j] == xu[j] {
            terms.push((vec![(j, 1.0)], Sign::Free, false));
        } else if x[j] - xl[j] <= act_tol {
            terms.push((vec![(j, 1.0)], Sign::NonNegative, false));
        } else if xu[j] - x[j] <= act_tol {
            terms.push((vec![(j, 1.0)], Sign::NonPositive, false));
        }
    }
    let mut biactive = 0;
    for p in &builder.complementarities {
        let (gv, hv) = (p.g.eval(x), p.h.eval(x));
        let (gj, hj) = (p.g.jacobian(x), p.h.jacobian(x));
        for i in 0..gv.len() {
            feas = feas.max(gv[i].min(hv[i]).abs()).max(-gv[i]).max(-hv[i]);
            // At a complementary point the smaller side is active; both are when both are small.
            let (ga, ha) = (
                gv[i] <= act_tol || gv[i] <= hv[i],
                hv[i] <= act_tol || hv[i] < gv[i],
            );
            if ga && ha {
                biactive += 1;
                terms.push((row(&gj, &p.g.vars, i), Sign::NonNegative, true));
                terms.push((row(&hj, &p.h.vars, i), Sign::NonNegative, true));
            } else if ga {
                terms.push((row(&gj, &p.g.vars, i), Sign::Free, false));
            } else if ha {
                terms.push((row(&hj, &p.h.vars, i), Sign::Free, false));
            }
        }
    }
    let scale = grad.iter().fold(1.0f64, |a, g| a.max(g.abs()));
    let strong = residual(&grad, &terms, true) / scale;
    let weak = if !weak {
        f64::NAN
    } else if biactive > 0 {
        residual(&grad, &terms, false) / scale
    } else {
        strong
    };
    Stationarity {
        strong,
        weak,
        feasibility: feas,
        biactive,
        active: terms.len(),
    }
}

/// An active term of the MPCC's stationarity conditions: its sparse gradient, the sign its
/// multiplier must have, and whether its pair is biactive.
type Term = (Vec<(usize, f64)>, Sign, bool);

/// `min 0.5 |r|^2` over multipliers with sign constraints, `r = grad - sum coef_k a_k`;
/// returns `|r|_inf` (infinity if the QP fails).
fn residual(grad: &[f64], terms: &[Term], strong: bool) -> f64 {
    let n = grad.len();
    let p = terms.len();
    // z = [coef (p), r (n)]; rows: A' coef + r = grad (zero cone), then sign rows.
    let (mut ai, mut aj, mut av) = (vec![], vec![], vec![]);
    for (k, (a, _, _)) in terms.iter().enumerate() {
        for &(v, val) in a {
            ai.push(v);
            aj.push(k);
            av.push(val);
        }
    }
    for i in 0..n {
        ai.push(i);
        aj.push(p + i);
        av.push(1.0);
    }
    let mut b = grad.to_vec();
    let mut nsign = 0;
    for (k, (_, s, bi)) in terms.iter().enumerate() {
        let s = if *bi && !strong { Sign::Free } else { *s };
        let coef = match s {
            Sign::Free => continue,
            Sign::NonNegative => -1.0,
            Sign::NonPositive => 1.0,
        };
        ai.push(n + nsign);
        aj.push(k);
        av.push(coef);
        b.push(0.0);
        nsign += 1;
    }
    let a = CscMatrix::new_from_triplets(n + nsign, p + n, ai, aj, av);
    let q = vec![0.0; p + n];
    let mut cones = vec![SupportedConeT::ZeroConeT(n)];
    if nsign > 0 {
        cones.push(SupportedConeT::NonnegativeConeT(nsign));
    }
    // Duplicated active terms (a row and a bound on the same variable) leave their split
    // undetermined and Clarabel may stall; a second try with a ridge of 1e-10 on the
    // multipliers makes the QP strictly convex.
    for ridge in [0.0, 1e-10] {
        let mut pv = vec![ridge; p];
        pv.extend(vec![1.0; n]);
        let idx: Vec<usize> = (0..p + n).collect();
        let pm = CscMatrix::new_from_triplets(p + n, p + n, idx.clone(), idx, pv);
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .expect("valid settings");
        let Ok(mut solver) = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings) else {
            continue;
        };
        solver.solve();
        if matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) {
            return solver.solution.x[p..]
                .iter()
                .fold(0.0f64, |m, r| m.max(r.abs()));
        }
    }
    f64::INFINITY
}

/// Which side of a complementarity pair a piece NLP fixes to zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Branch {
    /// `G_i = 0 <= H_i`.
    G,
    /// `H_i = 0 <= G_i`.
    H,
}

impl Branch {
    /// The other side.
    pub fn flipped(self) -> Branch {
        match self {
            Branch::G => Branch::H,
            Branch::H => Branch::G,
        }
    }
}

/// The branch of every pair at `x`: the smaller side is fixed (`G` on ties), unless the
/// variable bounds keep that side away from zero ([`cannot_vanish`]).
pub fn branches_at(builder: &ProgramBuilder, x: &[f64]) -> Vec<Vec<Branch>> {
    let (xl, xu) = builder.bounds();
    builder
        .complementarities
        .iter()
        .map(|p| {
            let (gv, hv) = (p.g.eval(x), p.h.eval(x));
            let (fg, fh) = (
                cannot_vanish(&p.g, x, xl, xu),
                cannot_vanish(&p.h, x, xl, xu),
            );
            (0..gv.len())
                .map(|i| match (fg[i], fh[i]) {
                    (true, false) => Branch::H,
                    (false, true) => Branch::G,
                    _ if gv[i] <= hv[i] => Branch::G,
                    _ => Branch::H,
                })
                .collect()
        })
        .collect()
}

/// The piece NLP of `branches`: every pair `0 <= G_i _|_ H_i >= 0` replaced by its branch
/// (`G_i = 0 <= H_i` or `H_i = 0 <= G_i`), a regular NLP whose solutions are MPCC-feasible.
/// The pair constraints follow the original ones, `G` then `H` for each pair, in order.
/// Starts from `x`.
///
/// A side that is a single variable (`a x_j`, e.g. an impulse `lambda_z`) becomes a bound on
/// `x_j` and its row is left free: a row `x_j >= 0` next to the bound `x_j >= 0` would make
/// the constraint gradients dependent wherever the side is zero.
pub fn piece(builder: &ProgramBuilder, x: &[f64], branches: &[Vec<Branch>]) -> ProgramBuilder {
    let mut t = builder.clone();
    t.complementarities.clear();
    let inf = f64::INFINITY;
    let (mut xl, mut xu) = (builder.bounds().0.to_vec(), builder.bounds().1.to_vec());
    for (p, br) in builder.complementarities.iter().zip(branches) {
        for (binding, side) in [(&p.g, Branch::G), (&p.h, Branch::H)] {
            let mut lb = vec![0.0; br.len()];
            let mut ub: Vec<f64> = br
                .iter()
                .map(|&b| if b == side { 0.0 } else { inf })
                .collect();
            for (i, sv) in single_variables(binding, x).into_iter().enumerate() {
                let Some((j, a)) = sv else {
                    continue;
                };
                // a x_j in [lb_i, ub_i] as a bound on x_j.
                let (lo, hi) = if a > 0.0 {
                    (lb[i] / a, ub[i] / a)
                } else {
                    (ub[i] / a, lb[i] / a)
                };
                xl[j] = xl[j].max(lo);
                xu[j] = xu[j].min(hi);
                lb[i] = -inf;
                ub[i] = inf;
            }
            t.constraints.push(crate::builder::Constraint {
                binding: binding.clone(),
                lb,
                ub,
            });
        }
    }
    let all = crate::builder::VarBlock {
        start: 0,
        len: builder.num_vars(),
    };
    t.set_bounds_vec(all, &xl, &xu);
    let all = crate::builder::VarBlock {
        start: 0,
        len: builder.num_vars(),
    };
    t.set_initial(all, x);
    t
}

/// A side fixed by its variables' bounds whose value exceeds this is not zero on any piece.
const PINNED_ZERO: f64 = 1e-9;

/// Per output `i` of `b`: whether the variable bounds keep it away from zero, so that a piece
/// holding it at zero would be infeasible. Two cases: a single-variable side `a x_j` whose
/// bounds exclude zero (a minimum contact force), and a side whose variables (those with a
/// nonzero partial at `x`) are all fixed, `xl == xu`, at a value that is not zero (phi at a
/// waypoint knot).
fn cannot_vanish(b: &crate::builder::Binding, x: &[f64], xl: &[f64], xu: &[f64]) -> Vec<bool> {
    let fixed = |j: usize| xl[j] == xu[j];
    let mut out: Vec<bool> = single_variables(b, x)
        .into_iter()
        .map(|sv| sv.is_some_and(|(j, _)| xl[j] > 0.0 || xu[j] < 0.0))
        .collect();
    if !b.vars.iter().any(|&j| fixed(j)) {
        return out;
    }
    let (nv, val, jac) = (b.vars.len(), b.eval(x), b.jacobian(x));
    for (i, o) in out.iter_mut().enumerate() {
        let pinned = (0..nv).all(|c| jac[i * nv + c] == 0.0 || fixed(b.vars[c]));
        *o |= pinned && val[i].abs() > PINNED_ZERO;
    }
    out
}

/// Per output `i` of a linear binding, `Some((j, a))` if it is `a x_j` (one variable, no
/// offset); all `None` for a nonlinear binding.
pub(crate) fn single_variables(
    b: &crate::builder::Binding,
    x: &[f64],
) -> Vec<Option<(usize, f64)>> {
    let m = b.n_out();
    if !b.is_linear() {
        return vec![None; m];
    }
    let nv = b.vars.len();
    let (jac, val) = (b.jacobian(x), b.eval(x));
    (0..m)
        .map(|i| {
            let row = &jac[i * nv..(i + 1) * nv];
            let mut nz = (0..nv).filter(|&c| row[c] != 0.0);
            let c = nz.next()?;
            if nz.next().is_some() {
                return None;
            }
            let (j, a) = (b.vars[c], row[c]);
            ((val[i] - a * x[j]).abs() <= 1e-14 * (1.0 + val[i].abs())).then_some((j, a))
        })
        .collect()
}
