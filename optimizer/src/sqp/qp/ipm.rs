//! [`ElasticIpm`]: a primal-dual interior-point method (Mehrotra's predictor-corrector) for the
//! elastic QP on its *reduced* KKT system, whose pattern is factorised symbolically once per
//! QP structure.
//!
//! Each constraint row `i` gets a slack `t_i` within its targets `[lo_i, hi_i]` (none for an
//! equality, whose target `e_i = lo_i` stands on the right) and the elastic pair `v_i, w_i >= 0`:
//! ```text
//! J_i d - t_i + v_i - w_i = e_i,      lo <= t <= hi,   dl <= d <= du,   v, w >= 0
//! ```
//! with the cost `g'd + 0.5 d'Pd + rho sum(v + w)`. Every finite bound of `d` and `t` has its
//! own slack `s` and dual `z` (an infeasible start: the iteration may begin on a bound).
//! Eliminating `t`, `v`, `w`, the slacks and the duals from the Newton system leaves
//! ```text
//! [ P + Sigma_d   J' ] [  dd     ]   [ -r_d   ]
//! [ J            -D  ] [ -dlambda ] = [  r_row ]
//! ```
//! of size `n + m`, with `Sigma = z / s` summed over a variable's bounds and
//! `D_i = 1/Sigma_t + 1/Sigma_v + 1/Sigma_w > 0`. With `P` positive definite (the SQP's
//! convexified Hessian) the matrix is quasi-definite, so `LDL'` exists in any symmetric order
//! (Vanderbei 1995): QDLDL with a fixed AMD ordering, one numeric factorisation and two solves
//! (predictor, corrector) per iteration. Clarabel's form of the same QP keeps `v`, `w` and a
//! row per bound and slack sign, a KKT system about three times as large.
//!
//! The elastic QP is always feasible and, with `P` definite, bounded: the method has no
//! infeasibility detection; it stops optimal, at reduced accuracy, or failed.

use clarabel::algebra::CscMatrix;
use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

use super::active_set::{ActiveSet, Row};
use super::{ElasticQp, QpSolution, QpStatus};
use crate::nlp::{sym_csc_matvec_add, CscPattern};
use crate::sqp::{dot, inf_norm};

/// Settings of [`ElasticIpm`].
#[derive(Clone, Copy, Debug)]
pub struct IpmSettings {
    /// Relative tolerance of the primal and dual residuals and of the duality gap.
    pub tol: f64,
    /// Iteration limit.
    pub max_iter: u32,
}

/// Static regularisation of the factorised matrix (the scaled QP's units).
const STATIC_REG: f64 = 1e-8;
/// Iterative refinement steps per solve at most.
const REFINE: usize = 6;
/// Fraction of the step to the boundary taken.
const TO_BOUNDARY: f64 = 0.995;
/// A solve at reduced accuracy (status `AlmostSolved`, accepted like Clarabel's): the primal
/// residual within `REDUCED_PRIMAL`, the dual residual and the gap within `REDUCED_DUAL`.
const REDUCED_PRIMAL: f64 = 1e-6;
const REDUCED_DUAL: f64 = 1e-8;

#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// `cl = cu`: no slack `t`.
    Eq,
    /// At least one finite target.
    Ineq,
    /// No finite target: the row constrains nothing, its multiplier is zero.
    Free,
}

/// One finite bound of a component of `x = [d, t]`.
#[derive(Clone, Copy)]
struct Bound {
    /// Component of `x`.
    comp: usize,
    upper: bool,
    value: f64,
}

/// The reduced KKT matrix: pattern, value slots and factorisation.
struct Kkt {
    pat: CscPattern,
    vals: Vec<f64>,
    /// Per diagonal slot, `P_jj` (`d` block, fixed variables 1) as loaded, before `Sigma`.
    base_diag: Vec<f64>,
    /// `(slot in P, slot in K)` for the `d` block of `P` (without fixed variables' entries).
    p_map: Vec<(usize, usize)>,
    /// Per Jacobian triplet, its slot in `K`.
    j_slot: Vec<usize>,
    diag: Vec<usize>,
    all: Vec<usize>,
    /// `vals` with the static regularisation, when it is needed.
    fvals: Vec<f64>,
    factor: Option<QDLDLFactorisation<f64>>,
}

impl Kkt {
    fn new(qp: &ElasticQp) -> Self {
        let (n, m) = (qp.n, qp.m);
        let dim = n + m;
        let mut trip = Vec::new();
        let mut p_src = Vec::new();
        for c in 0..n {
            for k in qp.p_pat.colptr[c]..qp.p_pat.colptr[c + 1] {
                let r = qp.p_pat.rowval[k];
                if r < n {
                    trip.push((r, c));
                    p_src.push(k);
                }
            }
        }
        let np = trip.len();
        trip.extend(qp.jac.iter().map(|&(i, j)| (j, n + i)));
        let nd = trip.len();
        trip.extend((0..dim).map(|c| (c, c)));
        let pat = CscPattern::from_triplets(dim, dim, &trip);
        let p_map = p_src
            .iter()
            .zip(&trip[..np])
            .zip(&pat.slot[..np])
            .filter(|((_, &(r, c)), _)| !qp.fixed[r] && !qp.fixed[c])
            .map(|((&a, _), &b)| (a, b))
            .collect();
        let nnz = pat.nnz();
        Self {
            j_slot: pat.slot[np..nd].to_vec(),
            diag: pat.slot[nd..].to_vec(),
            vals: vec![0.0; nnz],
            base_diag: vec![0.0; dim],
            fvals: vec![0.0; nnz],
            all: (0..nnz).collect(),
            pat,
            p_map,
            factor: None,
        }
    }

    /// Factorises `K`; where QDLDL meets a tiny or wrong-signed pivot, factorises again with
    /// the static regularisation `+-delta` on the diagonal (`delta = 1e-8 + eps^2 max |K_ii|`,
    /// Clarabel's rule, with the signs of the quasi-definite blocks), which the solves'
    /// refinement removes.
    fn factorise(&mut self, n: usize) -> bool {
        if !self.factor_with(n, 0.0) {
            return false;
        }
        if self
            .factor
            .as_ref()
            .is_some_and(|f| f.regularize_count() == 0)
        {
            return true;
        }
        let dmax = self
            .diag
            .iter()
            .fold(0.0f64, |a, &s| a.max(self.vals[s].abs()));
        self.factor_with(n, STATIC_REG + f64::EPSILON * f64::EPSILON * dmax)
    }

    fn factor_with(&mut self, n: usize, delta: f64) -> bool {
        let vals = if delta > 0.0 {
            self.fvals.clone_from(&self.vals);
            for (c, &s) in self.diag.iter().enumerate() {
                self.fvals[s] += if c < n { delta } else { -delta };
            }
            &self.fvals
        } else {
            &self.vals
        };
        if let Some(f) = self.factor.as_mut() {
            f.update_values(&self.all, vals);
            if f.refactor().is_ok() {
                return true;
            }
            self.factor = None;
            return false;
        }
        let dim = self.pat.ncols;
        let mut signs = vec![-1i8; dim];
        signs[..n].iter_mut().for_each(|s| *s = 1);
        let Ok(settings) = QDLDLSettingsBuilder::default().Dsigns(signs).build() else {
            return false;
        };
        let k = CscMatrix::new(
            dim,
            dim,
            self.pat.colptr.clone(),
            self.pat.rowval.clone(),
            vals.clone(),
        );
        self.factor = QDLDLFactorisation::new(&k, Some(settings)).ok();
        self.factor.is_some()
    }

    /// Solves `K x = rhs` by the regularised factor with iterative refinement against `K`:
    /// up to `REFINE` steps while the residual exceeds `1e-12 |rhs|` and shrinks; the best
    /// iterate is kept.
    fn solve(&mut self, rhs: &[f64], x: &mut [f64], work: &mut [f64]) -> bool {
        let Some(f) = self.factor.as_mut() else {
            return false;
        };
        x.copy_from_slice(rhs);
        f.solve(x);
        let scale = 1.0 + inf_norm(rhs);
        let mut prev = f64::INFINITY;
        for _ in 0..REFINE {
            work.copy_from_slice(rhs);
            work.iter_mut().for_each(|v| *v = -*v);
            sym_csc_matvec_add(&self.pat, &self.vals, x, work);
            let res = inf_norm(work);
            if !(res > 1e-12 * scale) || !(res < 0.5 * prev) {
                break;
            }
            prev = res;
            f.solve(work);
            x.iter_mut().zip(work.iter()).for_each(|(a, b)| *a -= b);
        }
        x.iter().all(|v| v.is_finite())
    }
}

/// The iterate: primal `x = [d, t]`, `v`, `w`, the row multipliers (`L = f - lambda'(row)`),
/// the bounds' slacks and duals, and `v`'s and `w`'s duals.
struct Iterate {
    x: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
    lam: Vec<f64>,
    s: Vec<f64>,
    z: Vec<f64>,
    zv: Vec<f64>,
    zw: Vec<f64>,
}

impl Iterate {
    fn zeros(n: usize, m: usize, nb: usize) -> Self {
        Self {
            x: vec![0.0; n + m],
            v: vec![0.0; m],
            w: vec![0.0; m],
            lam: vec![0.0; m],
            s: vec![0.0; nb],
            z: vec![0.0; nb],
            zv: vec![0.0; m],
            zw: vec![0.0; m],
        }
    }

    /// `self += alpha dir`.
    fn step(&mut self, alpha: f64, dir: &Iterate) {
        let axpy =
            |a: &mut [f64], b: &[f64]| a.iter_mut().zip(b).for_each(|(u, v)| *u += alpha * v);
        axpy(&mut self.x, &dir.x);
        axpy(&mut self.v, &dir.v);
        axpy(&mut self.w, &dir.w);
        axpy(&mut self.lam, &dir.lam);
        axpy(&mut self.s, &dir.s);
        axpy(&mut self.z, &dir.z);
        axpy(&mut self.zv, &dir.zv);
        axpy(&mut self.zw, &dir.zw);
    }
}

/// Residuals of the optimality conditions at an iterate.
struct Residuals {
    /// Dual, per component of `x` (`P d + g - J' lambda - z_l + z_u`; `lambda - z_l + z_u` for `t`).
    rx: Vec<f64>,
    /// Per bound: `x - l - s` or `u - x - s`.
    rb: Vec<f64>,
    /// `rho - lambda - z_v`, `rho + lambda - z_w`.
    rv: Vec<f64>,
    rw: Vec<f64>,
    /// Rows: `J d - t + v - w - e`.
    rp: Vec<f64>,
    /// Scaled primal and dual residuals and the relative gap.
    primal: f64,
    dual: f64,
    gap: f64,
    /// Mean complementarity product.
    mu: f64,
}

/// The interior-point method with its reduced KKT system (built on the first solve).
pub(crate) struct ElasticIpm {
    settings: IpmSettings,
    kkt: Option<Kkt>,
}

/// A solve's solution with the active set it identifies.
pub(crate) struct IpmOutcome {
    pub sol: QpSolution,
    pub active: Option<ActiveSet>,
}

/// The QP's data in the method's terms.
struct Problem<'a> {
    qp: &'a ElasticQp,
    n: usize,
    m: usize,
    kind: Vec<Kind>,
    /// Equality targets (`lo` of an equality row, else 0).
    e: Vec<f64>,
    bounds: Vec<Bound>,
    rho: f64,
    /// Per row the `(lower, upper)` targets of `J_i d`, per variable the limits of `d`.
    row_targets: Vec<(f64, f64)>,
    bound_targets: Vec<(f64, f64)>,
}

impl ElasticIpm {
    pub fn new(settings: IpmSettings) -> Self {
        Self {
            settings,
            kkt: None,
        }
    }

    /// Forgets the factorisation (the next solve redoes the symbolic analysis).
    pub fn reset(&mut self) {
        self.kkt = None;
    }

    /// Solves the QP: the start, then per iteration one factorisation, the affine direction
    /// and Mehrotra's corrector.
    pub fn solve(&mut self, qp: &ElasticQp) -> IpmOutcome {
        let pb = Problem::new(qp);
        let kkt = self.kkt.get_or_insert_with(|| Kkt::new(qp));
        pb.load(kkt);
        let (n, m) = (pb.n, pb.m);
        let nb = pb.bounds.len();
        let npairs = (nb + 2 * m).max(1) as f64;
        let mut w = Work::new(n, m, nb);
        let mut dir = Iterate::zeros(n, m, nb);
        let mut aff = Iterate::zeros(n, m, nb);
        let mut it = pb.neutral();
        {
            let r = pb.residuals(&it);
            w.targets.fill(0.0);
            if pb.factorise(kkt, &it, &mut w) && pb.direction(kkt, &it, &r, &mut w, &mut aff) {
                it.step(1.0, &aff);
                pb.recentre(&mut it);
            } else {
                it = pb.neutral();
            }
        }
        let tol = self.settings.tol;
        let mut status = QpStatus::Failed;
        let mut iterations = 0;
        let mut almost = false;
        let (mut best, mut since_best) = (f64::INFINITY, 0);
        for k in 0..=self.settings.max_iter {
            let r = pb.residuals(&it);
            let worst = r.primal.max(r.dual).max(r.gap);
            if !worst.is_finite() {
                break;
            }
            if worst <= tol {
                status = QpStatus::Solved;
                break;
            }
            // Rounding can floor a residual once the gap is closed: stop at reduced accuracy
            // when five iterations have not halved the worst.
            if worst < 0.5 * best {
                (best, since_best) = (worst, 0);
            } else {
                since_best += 1;
            }
            almost = r.primal <= REDUCED_PRIMAL && r.dual.max(r.gap) <= REDUCED_DUAL;
            if k == self.settings.max_iter || (since_best >= 5 && almost) {
                break;
            }
            iterations = k + 1;
            if !pb.factorise(kkt, &it, &mut w) {
                break;
            }
            // Predictor: the affine-scaling direction (complementarity targets zero).
            w.targets.fill(0.0);
            if !pb.direction(kkt, &it, &r, &mut w, &mut aff) {
                break;
            }
            let a_aff = pb.max_step(&it, &aff);
            let mu_aff = pb.complementarity(&it, &aff, a_aff) / npairs;
            let sigma = (mu_aff / r.mu).clamp(0.0, 1.0).powi(3);
            // Mehrotra: centring at `sigma mu` and the second-order term.
            w.targets.mehrotra(sigma * r.mu, &aff);
            if !pb.direction(kkt, &it, &r, &mut w, &mut dir) {
                break;
            }
            let alpha = TO_BOUNDARY * pb.max_step(&it, &dir);
            if !(alpha > 1e-12) {
                break;
            }
            it.step(alpha, &dir);
        }
        if status == QpStatus::Failed && almost {
            status = QpStatus::AlmostSolved;
        }
        if status == QpStatus::Failed {
            return IpmOutcome {
                sol: QpSolution {
                    status,
                    d: vec![0.0; n],
                    lambda: vec![0.0; m],
                    mu: vec![0.0; n],
                    elastic: 0.0,
                    iterations,
                },
                active: None,
            };
        }
        pb.finish(&it, status, iterations)
    }
}

/// Complementarity targets per pair: the bounds', `v`'s and `w`'s.
struct Targets {
    b: Vec<f64>,
    v: Vec<f64>,
    w: Vec<f64>,
}

impl Targets {
    fn fill(&mut self, t: f64) {
        self.b.fill(t);
        self.v.fill(t);
        self.w.fill(t);
    }

    /// `tau - ds dz` of the affine direction, per pair.
    fn mehrotra(&mut self, tau: f64, aff: &Iterate) {
        for (t, (s, z)) in self.b.iter_mut().zip(aff.s.iter().zip(&aff.z)) {
            *t = tau - s * z;
        }
        for i in 0..self.v.len() {
            self.v[i] = tau - aff.v[i] * aff.zv[i];
            self.w[i] = tau - aff.w[i] * aff.zw[i];
        }
    }
}

/// The iteration's work arrays: the scalings, the right-hand side and solution of the
/// reduced system, and the targets.
struct Work {
    sig_x: Vec<f64>,
    sig_v: Vec<f64>,
    sig_w: Vec<f64>,
    rhs: Vec<f64>,
    sol: Vec<f64>,
    res: Vec<f64>,
    rhat: Vec<f64>,
    rv_hat: Vec<f64>,
    rw_hat: Vec<f64>,
    targets: Targets,
}

impl Work {
    fn new(n: usize, m: usize, nb: usize) -> Self {
        let dim = n + m;
        Self {
            sig_x: vec![0.0; dim],
            sig_v: vec![0.0; m],
            sig_w: vec![0.0; m],
            rhs: vec![0.0; dim],
            sol: vec![0.0; dim],
            res: vec![0.0; dim],
            rhat: vec![0.0; dim],
            rv_hat: vec![0.0; m],
            rw_hat: vec![0.0; m],
            targets: Targets {
                b: vec![0.0; nb],
                v: vec![0.0; m],
                w: vec![0.0; m],
            },
        }
    }
}

impl<'a> Problem<'a> {
    fn new(qp: &'a ElasticQp) -> Self {
        let (n, m) = (qp.n, qp.m);
        let (rt, bt) = qp.targets();
        let mut kind = vec![Kind::Free; m];
        let mut e = vec![0.0; m];
        let mut bounds = Vec::new();
        for (j, &(lo, hi)) in bt.iter().enumerate() {
            if qp.fixed[j] {
                continue;
            }
            if lo.is_finite() {
                bounds.push(Bound {
                    comp: j,
                    upper: false,
                    value: lo,
                });
            }
            if hi.is_finite() {
                bounds.push(Bound {
                    comp: j,
                    upper: true,
                    value: hi,
                });
            }
        }
        for (i, &(lo, hi)) in rt.iter().enumerate() {
            if lo == hi && lo.is_finite() {
                kind[i] = Kind::Eq;
                e[i] = lo;
                continue;
            }
            for (value, upper) in [(lo, false), (hi, true)] {
                if value.is_finite() {
                    kind[i] = Kind::Ineq;
                    bounds.push(Bound {
                        comp: n + i,
                        upper,
                        value,
                    });
                }
            }
        }
        Self {
            qp,
            n,
            m,
            kind,
            e,
            bounds,
            rho: qp.penalty(),
            row_targets: rt,
            bound_targets: bt,
        }
    }

    /// The neutral point: `d = 0` (the SQP's current point) projected onto its bounds, `t` the
    /// projection of `J d`, `lambda = 0`, every slack and dual 1.
    fn neutral(&self) -> Iterate {
        let (n, m) = (self.n, self.m);
        let mut it = Iterate::zeros(n, m, self.bounds.len());
        let (rt, bt) = (&self.row_targets, &self.bound_targets);
        for j in 0..n {
            let (lo, hi) = bt[j];
            it.x[j] = if self.qp.fixed[j] {
                lo
            } else {
                0.0f64.clamp(lo, hi)
            };
        }
        let jd = self.jd(&it.x);
        for i in 0..m {
            if self.kind[i] == Kind::Ineq {
                it.x[n + i] = jd[i].clamp(rt[i].0, rt[i].1);
            }
        }
        it.s.iter_mut().for_each(|v| *v = 1.0);
        it.z.iter_mut().for_each(|v| *v = 1.0);
        for i in 0..m {
            if self.kind[i] != Kind::Free {
                (it.v[i], it.w[i], it.zv[i], it.zw[i]) = (1.0, 1.0, 1.0, 1.0);
            }
        }
        it
    }

    /// The start from a point reached by a full Newton step from the neutral point: the
    /// bounds' slacks and duals shifted inside (`shift_pairs`); the elastic
    /// pairs, whose duals are of the penalty's size, set apart: duals from dual feasibility
    /// (`rho -+ lambda`, `lambda` within `+-rho / 2`), `v - w` closing each row, each at least
    /// the bounds' mean product over its dual.
    fn recentre(&self, it: &mut Iterate) {
        let mu = shift_pairs(&mut it.s, &mut it.z).unwrap_or(1.0);
        let jd = self.jd(&it.x);
        let rho = self.rho;
        for i in 0..self.m {
            if self.kind[i] == Kind::Free {
                continue;
            }
            let lam = it.lam[i].clamp(-0.5 * rho, 0.5 * rho);
            it.lam[i] = lam;
            let q = jd[i] - self.t(it, i) - self.e[i];
            (it.zv[i], it.zw[i]) = (rho - lam, rho + lam);
            it.v[i] = (-q).max(0.0) + mu / it.zv[i];
            it.w[i] = q.max(0.0) + mu / it.zw[i];
        }
    }

    fn t(&self, it: &Iterate, i: usize) -> f64 {
        if self.kind[i] == Kind::Ineq {
            it.x[self.n + i]
        } else {
            0.0
        }
    }

    /// `J d` over the non-free rows.
    fn jd(&self, x: &[f64]) -> Vec<f64> {
        let mut jd = vec![0.0; self.m];
        for (k, &(i, j)) in self.qp.jac.iter().enumerate() {
            jd[i] += self.qp.jv[k] * x[j];
        }
        jd
    }

    fn residuals(&self, it: &Iterate) -> Residuals {
        let (n, m, qp) = (self.n, self.m, self.qp);
        let mut rx = vec![0.0; n + m];
        let (stat, pd, jtl) = self.stationarity_parts(it);
        let g = &qp.q[..n];
        for j in 0..n {
            rx[j] = if qp.fixed[j] { 0.0 } else { stat[j] };
        }
        for i in 0..m {
            if self.kind[i] == Kind::Ineq {
                rx[n + i] = it.lam[i];
            }
        }
        let mut rb = vec![0.0; self.bounds.len()];
        let mut comp = 0.0;
        for (b, bd) in self.bounds.iter().enumerate() {
            let xc = it.x[bd.comp];
            if bd.upper {
                rx[bd.comp] += it.z[b];
                rb[b] = bd.value - xc - it.s[b];
            } else {
                rx[bd.comp] -= it.z[b];
                rb[b] = xc - bd.value - it.s[b];
            }
            comp += it.s[b] * it.z[b];
        }
        let jd = self.jd(&it.x);
        let (mut rv, mut rw, mut rp) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        let mut elastic = 0.0;
        for i in 0..m {
            if self.kind[i] == Kind::Free {
                continue;
            }
            rv[i] = self.rho - it.lam[i] - it.zv[i];
            rw[i] = self.rho + it.lam[i] - it.zw[i];
            rp[i] = jd[i] - self.t(it, i) + it.v[i] - it.w[i] - self.e[i];
            comp += it.v[i] * it.zv[i] + it.w[i] * it.zw[i];
            elastic += it.v[i] + it.w[i];
        }
        let rho = if self.rho.is_finite() { self.rho } else { 0.0 };
        let obj = dot(g, &it.x[..n]) + 0.5 * dot(&pd, &it.x[..n]) + rho * elastic;
        let pscale = 1.0 + inf_norm(&jd).max(inf_norm(&self.e)).max(inf_norm(&it.x));
        let dscale = 1.0 + inf_norm(g).max(inf_norm(&pd)).max(inf_norm(&jtl));
        let primal = inf_norm(&rp).max(inf_norm(&rb)) / pscale;
        let dual = (inf_norm(&rx) / dscale).max(inf_norm(&rv).max(inf_norm(&rw)) / (1.0 + rho));
        let npairs = (self.bounds.len() + 2 * m).max(1) as f64;
        Residuals {
            rx,
            rb,
            rv,
            rw,
            rp,
            primal,
            dual,
            gap: comp / (1.0 + obj.abs()),
            mu: comp / npairs,
        }
    }

    /// `Sigma = z / s` per component of `x` and for `v`, `w`.
    fn sigmas(&self, it: &Iterate, sx: &mut [f64], sv: &mut [f64], sw: &mut [f64]) {
        sx.iter_mut().for_each(|v| *v = 0.0);
        for (b, bd) in self.bounds.iter().enumerate() {
            sx[bd.comp] += it.z[b] / it.s[b];
        }
        for i in 0..self.m {
            if self.kind[i] != Kind::Free {
                sv[i] = it.zv[i] / it.v[i];
                sw[i] = it.zw[i] / it.w[i];
            }
        }
    }

    /// Loads `P` and `J` into the reduced matrix (once per solve: only the diagonal changes
    /// between iterations). A fixed variable's row and column reduce to the identity (its
    /// step is 0); a free row's to `-1`.
    fn load(&self, kkt: &mut Kkt) {
        let (n, qp) = (self.n, self.qp);
        kkt.vals.fill(0.0);
        for &(ps, ks) in &kkt.p_map {
            kkt.vals[ks] += qp.p_vals[ps];
        }
        for (k, &(i, j)) in qp.jac.iter().enumerate() {
            if !qp.fixed[j] && self.kind[i] != Kind::Free {
                kkt.vals[kkt.j_slot[k]] += qp.jv[k];
            }
        }
        for j in 0..n {
            kkt.base_diag[j] = if qp.fixed[j] {
                1.0
            } else {
                kkt.vals[kkt.diag[j]]
            };
        }
    }

    /// The diagonal at the iterate's scalings: `P_jj + Sigma_j`, and `-D_i` per row.
    fn set_diagonal(&self, kkt: &mut Kkt, sx: &[f64], sv: &[f64], sw: &[f64]) {
        let (n, qp) = (self.n, self.qp);
        for j in 0..n {
            let extra = if qp.fixed[j] { 0.0 } else { sx[j] };
            kkt.vals[kkt.diag[j]] = kkt.base_diag[j] + extra;
        }
        for i in 0..self.m {
            kkt.vals[kkt.diag[n + i]] = match self.kind[i] {
                Kind::Free => -1.0,
                Kind::Eq => -(1.0 / sv[i] + 1.0 / sw[i]),
                Kind::Ineq => -(1.0 / sx[n + i] + 1.0 / sv[i] + 1.0 / sw[i]),
            };
        }
    }

    /// The scalings at `it`, the reduced matrix, its factorisation.
    fn factorise(&self, kkt: &mut Kkt, it: &Iterate, w: &mut Work) -> bool {
        self.sigmas(it, &mut w.sig_x, &mut w.sig_v, &mut w.sig_w);
        self.set_diagonal(kkt, &w.sig_x, &w.sig_v, &w.sig_w);
        kkt.factorise(self.n)
    }

    /// The Newton direction for the complementarity targets in `w.targets`, by the reduced
    /// system.
    fn direction(
        &self,
        kkt: &mut Kkt,
        it: &Iterate,
        r: &Residuals,
        w: &mut Work,
        out: &mut Iterate,
    ) -> bool {
        let (n, m) = (self.n, self.m);
        let (sx, sv, sw) = (&w.sig_x, &w.sig_v, &w.sig_w);
        let tg = &w.targets;
        // r_hat per component of x.
        w.rhat.copy_from_slice(&r.rx);
        for (b, bd) in self.bounds.iter().enumerate() {
            let (s, z) = (it.s[b], it.z[b]);
            let t = (tg.b[b] - s * z - z * r.rb[b]) / s;
            w.rhat[bd.comp] += if bd.upper { t } else { -t };
        }
        for i in 0..m {
            if self.kind[i] == Kind::Free {
                continue;
            }
            w.rv_hat[i] = r.rv[i] - (tg.v[i] - it.v[i] * it.zv[i]) / it.v[i];
            w.rw_hat[i] = r.rw[i] - (tg.w[i] - it.w[i] * it.zw[i]) / it.w[i];
        }
        for j in 0..n {
            w.rhs[j] = if self.qp.fixed[j] { 0.0 } else { -w.rhat[j] };
        }
        for i in 0..m {
            let elastic = w.rv_hat[i] / sv[i] - w.rw_hat[i] / sw[i];
            w.rhs[n + i] = match self.kind[i] {
                Kind::Free => 0.0,
                Kind::Eq => -r.rp[i] + elastic,
                Kind::Ineq => -r.rp[i] - w.rhat[n + i] / sx[n + i] + elastic,
            };
        }
        if !kkt.solve(&w.rhs, &mut w.sol, &mut w.res) {
            return false;
        }
        out.x[..n].copy_from_slice(&w.sol[..n]);
        for i in 0..m {
            if self.kind[i] == Kind::Free {
                out.lam[i] = 0.0;
                out.x[n + i] = 0.0;
                (out.v[i], out.w[i], out.zv[i], out.zw[i]) = (0.0, 0.0, 0.0, 0.0);
                continue;
            }
            let dl = -w.sol[n + i];
            out.lam[i] = dl;
            out.x[n + i] = if self.kind[i] == Kind::Ineq {
                (-dl - w.rhat[n + i]) / sx[n + i]
            } else {
                0.0
            };
            out.v[i] = (dl - w.rv_hat[i]) / sv[i];
            out.w[i] = (-dl - w.rw_hat[i]) / sw[i];
            out.zv[i] = (tg.v[i] - it.v[i] * it.zv[i] - it.zv[i] * out.v[i]) / it.v[i];
            out.zw[i] = (tg.w[i] - it.w[i] * it.zw[i] - it.zw[i] * out.w[i]) / it.w[i];
        }
        for (b, bd) in self.bounds.iter().enumerate() {
            let dx = out.x[bd.comp];
            out.s[b] = if bd.upper { r.rb[b] - dx } else { dx + r.rb[b] };
            let (s, z) = (it.s[b], it.z[b]);
            out.z[b] = (tg.b[b] - s * z - z * out.s[b]) / s;
        }
        out.x.iter().all(|v| v.is_finite())
    }

    /// Largest `alpha <= 1` keeping every slack and dual nonnegative.
    fn max_step(&self, it: &Iterate, dir: &Iterate) -> f64 {
        let mut alpha = 1.0f64;
        let mut limit = |x: f64, dx: f64| {
            if dx < 0.0 {
                alpha = alpha.min(-x / dx);
            }
        };
        for b in 0..self.bounds.len() {
            limit(it.s[b], dir.s[b]);
            limit(it.z[b], dir.z[b]);
        }
        for i in 0..self.m {
            if self.kind[i] != Kind::Free {
                limit(it.v[i], dir.v[i]);
                limit(it.w[i], dir.w[i]);
                limit(it.zv[i], dir.zv[i]);
                limit(it.zw[i], dir.zw[i]);
            }
        }
        alpha
    }

    /// Sum of the complementarity products after a step `alpha dir`.
    fn complementarity(&self, it: &Iterate, dir: &Iterate, alpha: f64) -> f64 {
        let mut c = 0.0;
        for b in 0..self.bounds.len() {
            c += (it.s[b] + alpha * dir.s[b]) * (it.z[b] + alpha * dir.z[b]);
        }
        for i in 0..self.m {
            if self.kind[i] != Kind::Free {
                c += (it.v[i] + alpha * dir.v[i]) * (it.zv[i] + alpha * dir.zv[i]);
                c += (it.w[i] + alpha * dir.w[i]) * (it.zw[i] + alpha * dir.zw[i]);
            }
        }
        c
    }

    /// The QP's solution in IPOPT's convention (`B d + g + J' lambda + mu = 0`) and the active
    /// set it identifies: a bound is held where its slack is below its dual, a row is elastic
    /// where `v` (below its lower target) or `w` (above its upper one) is above its dual.
    fn finish(&self, it: &Iterate, status: QpStatus, iterations: u32) -> IpmOutcome {
        let (n, m, qp) = (self.n, self.m, self.qp);
        let d = it.x[..n].to_vec();
        let lambda: Vec<f64> = (0..m)
            .map(|i| {
                if self.kind[i] == Kind::Free {
                    0.0
                } else {
                    -it.lam[i]
                }
            })
            .collect();
        let mut mu = vec![0.0; n];
        let mut act = ActiveSet {
            rows: vec![Row::Free; m],
            bounds: vec![None; n],
        };
        for (b, bd) in self.bounds.iter().enumerate() {
            let side = if bd.upper { 1 } else { -1 };
            if bd.comp < n {
                mu[bd.comp] += f64::from(side) * it.z[b];
                if it.s[b] < it.z[b] {
                    act.bounds[bd.comp] = Some(side);
                }
            } else if it.s[b] < it.z[b] {
                act.rows[bd.comp - n] = Row::Held(side);
            }
        }
        // A fixed variable's multiplier closes its stationarity row.
        if qp.fixed.iter().any(|&f| f) {
            let (stat, _, _) = self.stationarity_parts(it);
            for j in (0..n).filter(|&j| qp.fixed[j]) {
                mu[j] = -stat[j];
                act.bounds[j] = Some(0);
            }
        }
        let mut elastic = 0.0;
        for i in 0..m {
            match self.kind[i] {
                Kind::Free => continue,
                Kind::Eq => act.rows[i] = Row::Held(0),
                Kind::Ineq => {}
            }
            if it.v[i] > it.zv[i] {
                act.rows[i] = Row::Elastic(-1);
            } else if it.w[i] > it.zw[i] {
                act.rows[i] = Row::Elastic(1);
            }
            elastic += it.v[i] + it.w[i];
        }
        IpmOutcome {
            sol: QpSolution {
                status,
                d,
                lambda,
                mu,
                elastic,
                iterations,
            },
            active: Some(act),
        }
    }

    /// `P d + g - J' lambda` and its parts `P d` and `J' lambda`.
    fn stationarity_parts(&self, it: &Iterate) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (n, qp) = (self.n, self.qp);
        // `P` is `nz x nz` with entries only in its `d` block (`v`, `w` enter linearly).
        let mut xd = vec![0.0; qp.nz];
        xd[..n].copy_from_slice(&it.x[..n]);
        let mut pd = vec![0.0; qp.nz];
        sym_csc_matvec_add(&qp.p_pat, &qp.p_vals, &xd, &mut pd);
        pd.truncate(n);
        let mut jtl = vec![0.0; n];
        for (k, &(i, j)) in qp.jac.iter().enumerate() {
            if self.kind[i] != Kind::Free {
                jtl[j] += qp.jv[k] * it.lam[i];
            }
        }
        let stat = (0..n).map(|j| pd[j] + qp.q[j] - jtl[j]).collect();
        (stat, pd, jtl)
    }
}

/// The shift of the complementarity pairs `(s, z)` into the interior: the slacks up
/// by what brings the smallest to 1 (if it is below), the duals likewise (Clarabel's rule;
/// Mehrotra's balancing shift took more iterations on the SQP's QPs). Returns the mean
/// product.
fn shift_pairs(s: &mut [f64], z: &mut [f64]) -> Option<f64> {
    let pmin = s.iter().copied().fold(f64::INFINITY, f64::min);
    let dmin = z.iter().copied().fold(f64::INFINITY, f64::min);
    if !pmin.is_finite() || !dmin.is_finite() {
        return None;
    }
    let (dp, dd) = ((1.0 - pmin).max(0.0), (1.0 - dmin).max(0.0));
    s.iter_mut().for_each(|v| *v += dp);
    z.iter_mut().for_each(|v| *v += dd);
    Some(dot(s, z) / s.len() as f64)
}
