//! Lemke's complementary pivoting algorithm with a covering vector, lexicographic ratio tests,
//! an LU-factorised basis with eta updates, and warm starts from a guessed basis.
//!
//! The augmented system is `w - M z - d z0 = q` with the covering vector `d > 0` and the
//! artificial variable `z0`. Starting from the basis of all `w`, `z0` enters so that every
//! `w_i = q_i + d_i z0` is non-negative; afterwards the complement of the variable that left
//! enters, until `z0` leaves (a solution) or the entering column has no positive entry in the
//! basis representation (a secondary ray: ray termination).
//!
//! Degeneracy: the minimum-ratio test breaks ties lexicographically, as if `q` were perturbed
//! to `q + (eps, eps^2, ..., eps^n)`: among the tied rows `i` the one that minimises the row
//! `(B^-1)_{i,:} / alpha_i` lexicographically leaves (rows of `B^-1` come from BTRAN, only
//! when there is a tie). With this rule no basis repeats, so the method cannot cycle. When the
//! artificial `z0` is among the tied rows it leaves at once, which ends the run with a solution.
//!
//! Numerics: the basis is never kept as a dense updated tableau. It is held as an LU
//! factorisation with partial pivoting plus product-form eta updates (`basis.rs`), refactored
//! every [`LemkeSettings::refactor_period`] pivots and whenever the residual `|B x_B - q|` of
//! the basic solution exceeds [`LemkeSettings::refactor_tolerance`] (relative); if the residual
//! stays large after a fresh factorisation the run stops with [`LcpStatus::NumericalFailure`].

use super::basis::{DenseLu, EtaBasis};
use super::{LcpError, LcpProblem, LcpResiduals, LcpSolution, LcpStatus, LemkeSettings};
use nalgebra::{DMatrix, DVector};

const NONE: usize = usize::MAX;
/// Relative pivot size below which an LU factorisation is declared singular.
const LU_SINGULAR_TOL: f64 = 1e-13;
/// Relative width of a tie in the minimum-ratio test.
const TIE_TOL: f64 = 1e-12;
/// Relative tolerance when comparing entries in the lexicographic test.
const LEX_TOL: f64 = 1e-10;

/// Lemke's method with a reusable workspace: buffers are sized on the first solve of a given
/// dimension and reused, so repeated solves of problems of one size do not allocate (the
/// output vectors too, with [`LemkeSolver::solve_into`]).
#[derive(Debug, Clone, Default)]
pub struct LemkeSolver {
    settings: LemkeSettings,
    n: usize,
    basis: EtaBasis,
    warm_lu: DenseLu,
    /// Basic variable at each position: `i < n` is `w_i`, `n + i` is `z_i`, `2n` is `z0`.
    basic: Vec<usize>,
    /// Position of each variable in the basis, or `NONE`.
    pos: Vec<usize>,
    x: Vec<f64>,
    d: Vec<f64>,
    alpha: Vec<f64>,
    work: Vec<f64>,
    row: Vec<f64>,
    best_row: Vec<f64>,
    idx: Vec<usize>,
    mz: Vec<f64>,
}

/// Per-solve counters and scales.
struct Run {
    pivots: usize,
    degenerate: usize,
    refactors: usize,
    q_max: f64,
    m_max: f64,
}

impl Run {
    fn new(problem: &LcpProblem) -> Self {
        let amax = |v: &[f64]| v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        Run {
            pivots: 0,
            degenerate: 0,
            refactors: 0,
            q_max: amax(problem.q().as_slice()),
            m_max: amax(problem.m().as_slice()),
        }
    }
}

impl LemkeSolver {
    /// A solver with the given settings (checked against each problem when solving).
    pub fn new(settings: LemkeSettings) -> Self {
        LemkeSolver {
            settings,
            ..Default::default()
        }
    }

    /// The settings.
    pub fn settings(&self) -> &LemkeSettings {
        &self.settings
    }

    /// Mutable settings, e.g. to change the covering vector between solves.
    pub fn settings_mut(&mut self) -> &mut LemkeSettings {
        &mut self.settings
    }

    /// Cold start: Lemke's method from the all-`w` basis.
    ///
    /// Errors only for settings that do not fit the problem ([`LcpError::Settings`]).
    pub fn solve(&mut self, problem: &LcpProblem) -> Result<LcpSolution, LcpError> {
        let mut out = LcpSolution::default();
        self.solve_into(problem, None, &mut out)?;
        Ok(out)
    }

    /// Warm start from a guessed complementary basis (`basis[i]` true when `z_i` is basic,
    /// e.g. [`LcpSolution::basis`] of the previous time step): solves `M_AA z_A = -q_A` for
    /// the guessed active set `A` and accepts the point when `z >= 0` and `w >= 0` within the
    /// tolerance; otherwise falls back to a cold start. [`LcpSolution::warm_started`] tells
    /// which happened.
    pub fn solve_warm(
        &mut self,
        problem: &LcpProblem,
        basis: &[bool],
    ) -> Result<LcpSolution, LcpError> {
        let mut out = LcpSolution::default();
        self.solve_into(problem, Some(basis), &mut out)?;
        Ok(out)
    }

    /// Solves into `out`, reusing its vectors when they already have the right length; with
    /// `warm` as in [`LemkeSolver::solve_warm`].
    pub fn solve_into(
        &mut self,
        problem: &LcpProblem,
        warm: Option<&[bool]>,
        out: &mut LcpSolution,
    ) -> Result<(), LcpError> {
        let n = problem.dim();
        self.check_settings(n, warm)?;
        self.prepare(n);
        let m = problem.m();
        let q = problem.q().as_slice();
        let mut run = Run::new(problem);
        out.warm_started = false;
        // z = 0 already meets the acceptance test when q >= -tol * s_w (s_w = max(1, max|q|)):
        // rounding noise of order 1e-16 in q must not start a pivot sequence.
        let trivial_tol = self.settings.tolerance * run.q_max.max(1.0);
        if q.iter().all(|&v| v >= -trivial_tol) {
            self.basic.iter_mut().enumerate().for_each(|(i, b)| *b = i);
            self.x.copy_from_slice(q);
            self.finish(m, q, LcpStatus::Solved, &run, out);
            return Ok(());
        }
        if let Some(guess) = warm {
            if self.try_warm(m, q, guess, &run, out) {
                return Ok(());
            }
        }
        let status = self.lemke(m, q, &mut run);
        self.finish(m, q, status, &run, out);
        if out.status == LcpStatus::Solved && !self.accept(&run, out) {
            // One more chance: a fresh factorisation of the final basis.
            if self.refactor(m, &mut run) {
                self.recompute_x(q);
                self.finish(m, q, LcpStatus::Solved, &run, out);
            }
            if !self.accept(&run, out) {
                out.status = LcpStatus::NumericalFailure;
            }
        }
        Ok(())
    }

    /// For an LCP that ended in ray termination or a numerical failure: solves its
    /// regularised copy `LCP(q, M + r I)`, `r = rel * max(1, max |M_ii|)` (strictly
    /// copositive for a copositive `M`, so in exact arithmetic Lemke's method ends in a
    /// solution), then tries that solution's basis on `problem` itself, without pivoting.
    /// Returns true, with `out` the solution of `problem` (`out.pivots` counts the
    /// regularised run), when the basis solves it within [`LemkeSettings::tolerance`], with
    /// `min w` measured against `max(1, max |q|)` alone; false leaves in `out` the
    /// regularised run's pivot count and nothing else of use.
    pub fn solve_regularized(
        &mut self,
        problem: &LcpProblem,
        rel: f64,
        out: &mut LcpSolution,
    ) -> Result<bool, LcpError> {
        let m = problem.m();
        let d = (0..m.nrows()).fold(1.0f64, |a, i| a.max(m[(i, i)].abs()));
        if !(rel >= 0.0 && (rel * d).is_finite()) {
            return Err(LcpError::Settings(format!(
                "the regularisation {rel} (times max |M_ii| = {d}) is not a finite number >= 0"
            )));
        }
        let mut mr = m.clone();
        for i in 0..mr.nrows() {
            mr[(i, i)] += rel * d;
        }
        let reg = LcpProblem::new(mr, problem.q().clone())?;
        let mut first = LcpSolution::default();
        self.solve_into(&reg, None, &mut first)?;
        if first.status != LcpStatus::Solved {
            out.pivots = first.pivots;
            return Ok(false);
        }
        let n = problem.dim();
        self.check_settings(n, Some(&first.basis))?;
        self.prepare(n);
        let run = Run::new(problem);
        let warm = self.try_warm(problem.m(), problem.q().as_slice(), &first.basis, &run, out);
        out.pivots = first.pivots;
        // A basis of the regularised copy may carry z of order 1/r: the w test must not
        // scale with it.
        Ok(warm && -out.residuals.min_w <= self.settings.tolerance * run.q_max.max(1.0))
    }

    /// After a solve into `out`: when it ended in ray termination or a numerical failure and
    /// `rel > 0`, [`LemkeSolver::solve_regularized`]. On success `out` becomes that solution;
    /// otherwise it keeps the failed solve. Either way `out.pivots` counts every run. Returns
    /// whether the regularised basis solved the problem (false when it was not tried).
    pub fn fallback(
        &mut self,
        problem: &LcpProblem,
        rel: f64,
        out: &mut LcpSolution,
    ) -> Result<bool, LcpError> {
        let failed = matches!(
            out.status,
            LcpStatus::RayTermination | LcpStatus::NumericalFailure
        );
        if !failed || rel == 0.0 {
            return Ok(false);
        }
        let mut reg = LcpSolution::default();
        let solved = self.solve_regularized(problem, rel, &mut reg)?;
        if solved {
            reg.pivots += out.pivots;
            std::mem::swap(out, &mut reg);
        } else {
            out.pivots += reg.pivots;
        }
        Ok(solved)
    }

    fn check_settings(&self, n: usize, warm: Option<&[bool]>) -> Result<(), LcpError> {
        let s = &self.settings;
        for (name, v) in [
            ("tolerance", s.tolerance),
            ("pivot_tolerance", s.pivot_tolerance),
            ("refactor_tolerance", s.refactor_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(LcpError::Settings(format!(
                    "{name} is {v}, not a finite number >= 0"
                )));
            }
        }
        if let Some(d) = &s.covering_vector {
            if d.len() != n {
                return Err(LcpError::Settings(format!(
                    "covering vector has length {} but the problem has n = {n}",
                    d.len()
                )));
            }
            if let Some((i, v)) = d
                .iter()
                .enumerate()
                .find(|(_, v)| !(v.is_finite() && **v > 0.0))
            {
                return Err(LcpError::Settings(format!(
                    "covering vector entry d[{i}] is {v}, not a finite positive number"
                )));
            }
        }
        if let Some(g) = warm {
            if g.len() != n {
                return Err(LcpError::Settings(format!(
                    "warm-start basis has length {} but the problem has n = {n}",
                    g.len()
                )));
            }
        }
        Ok(())
    }

    fn prepare(&mut self, n: usize) {
        self.n = n;
        self.basis.resize(n, self.settings.refactor_period);
        self.basic.resize(n, 0);
        self.pos.resize(2 * n + 1, NONE);
        for v in [
            &mut self.x,
            &mut self.d,
            &mut self.alpha,
            &mut self.work,
            &mut self.row,
        ] {
            v.resize(n, 0.0);
        }
        self.best_row.resize(n, 0.0);
        self.mz.resize(n, 0.0);
        self.idx.clear();
        self.idx.reserve(n);
        match &self.settings.covering_vector {
            Some(d) => self.d.copy_from_slice(d),
            None => self.d.fill(1.0),
        }
    }

    /// Column of variable `var` in `[I, -M, -d]`.
    fn column(n: usize, m: &DMatrix<f64>, d: &[f64], var: usize, out: &mut [f64]) {
        if var < n {
            out.fill(0.0);
            out[var] = 1.0;
        } else if var < 2 * n {
            let j = var - n;
            let col = &m.as_slice()[j * n..(j + 1) * n];
            for (o, c) in out.iter_mut().zip(col) {
                *o = -c;
            }
        } else {
            for (o, c) in out.iter_mut().zip(d) {
                *o = -c;
            }
        }
    }

    /// Factorises the current basis (from `basic`) from scratch; false when singular.
    fn refactor(&mut self, m: &DMatrix<f64>, run: &mut Run) -> bool {
        let n = self.n;
        run.refactors += 1;
        {
            let a = self.basis.lu.matrix_mut();
            for p in 0..n {
                Self::column(n, m, &self.d, self.basic[p], &mut a[p * n..(p + 1) * n]);
            }
        }
        self.basis.refactor(LU_SINGULAR_TOL)
    }

    /// `x = B^-1 q` with the current factors.
    fn recompute_x(&mut self, q: &[f64]) {
        self.x.copy_from_slice(q);
        self.basis.ftran(&mut self.x);
    }

    /// `max |q - B x|` relative to `1 + max|q| + max|M| max|x|`.
    fn basic_residual(&mut self, m: &DMatrix<f64>, q: &[f64], run: &Run) -> f64 {
        let n = self.n;
        let r = &mut self.work;
        r.copy_from_slice(q);
        let mut xmax = 0.0f64;
        for p in 0..n {
            let xp = self.x[p];
            xmax = xmax.max(xp.abs());
            let var = self.basic[p];
            if var < n {
                r[var] -= xp;
            } else if var < 2 * n {
                let j = var - n;
                let col = &m.as_slice()[j * n..(j + 1) * n];
                for (ri, c) in r.iter_mut().zip(col) {
                    *ri += xp * c;
                }
            } else {
                for (ri, c) in r.iter_mut().zip(&self.d) {
                    *ri += xp * c;
                }
            }
        }
        let res = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let dmax = self.d.iter().fold(1.0f64, |a, v| a.max(v.abs()));
        res / (1.0 + run.q_max + run.m_max.max(dmax) * xmax)
    }

    /// Lemke's method from the all-`w` basis; leaves the final basis in `basic`/`x`.
    fn lemke(&mut self, m: &DMatrix<f64>, q: &[f64], run: &mut Run) -> LcpStatus {
        let n = self.n;
        let z0 = 2 * n;
        self.pos.fill(NONE);
        for i in 0..n {
            self.basic[i] = i;
            self.pos[i] = i;
        }
        if !self.refactor(m, run) {
            return LcpStatus::NumericalFailure;
        }
        self.x.copy_from_slice(q);
        if self.settings.max_pivots == 0 {
            return LcpStatus::PivotLimit;
        }

        // First pivot: z0 enters at the value that makes every w_i = q_i + d_i z0 >= 0; the
        // leaving row is the lexicographic minimum of (q_i + eps^i) / d_i, i.e. among tied
        // ratios the largest index.
        let t = q
            .iter()
            .zip(&self.d)
            .fold(f64::NEG_INFINITY, |t, (qi, di)| t.max(-qi / di));
        let mut r = 0;
        let mut ties = 0;
        for (i, (qi, di)) in q.iter().zip(&self.d).enumerate() {
            if -qi / di >= t - TIE_TOL * (1.0 + t.abs()) {
                r = i;
                ties += 1;
            }
        }
        if ties > 1 {
            run.degenerate += 1;
        }
        let t = -q[r] / self.d[r];
        for i in 0..n {
            self.alpha[i] = -self.d[i];
        }
        let mut leaving = match self.pivot(m, q, r, z0, t, run) {
            Some(l) => l,
            None => return LcpStatus::NumericalFailure,
        };

        loop {
            if leaving == z0 {
                return LcpStatus::Solved;
            }
            if run.pivots >= self.settings.max_pivots {
                return LcpStatus::PivotLimit;
            }
            let entering = if leaving < n {
                leaving + n
            } else {
                leaving - n
            };
            Self::column(n, m, &self.d, entering, &mut self.alpha);
            self.basis.ftran(&mut self.alpha);
            let amax = self.alpha.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let thr = self.settings.pivot_tolerance * amax.max(1.0);
            let mut t_min = f64::INFINITY;
            for i in 0..n {
                if self.alpha[i] > thr {
                    t_min = t_min.min(self.x[i].max(0.0) / self.alpha[i]);
                }
            }
            if t_min == f64::INFINITY {
                return LcpStatus::RayTermination;
            }
            let band = t_min + TIE_TOL * (1.0 + t_min);
            self.idx.clear();
            let mut z0_tied = false;
            for i in 0..n {
                if self.alpha[i] > thr && self.x[i].max(0.0) / self.alpha[i] <= band {
                    self.idx.push(i);
                    z0_tied |= self.basic[i] == z0;
                }
            }
            let r = if z0_tied {
                self.pos[z0]
            } else if self.idx.len() == 1 {
                self.idx[0]
            } else {
                run.degenerate += 1;
                self.lexicographic_row()
            };
            let t = self.x[r].max(0.0) / self.alpha[r];
            leaving = match self.pivot(m, q, r, entering, t, run) {
                Some(l) => l,
                None => return LcpStatus::NumericalFailure,
            };
        }
    }

    /// Among the tied rows in `idx`, the one whose row of `B^-1`, divided by `alpha_i`, is
    /// lexicographically smallest.
    fn lexicographic_row(&mut self) -> usize {
        let mut best = NONE;
        for k in 0..self.idx.len() {
            let i = self.idx[k];
            self.row.fill(0.0);
            self.row[i] = 1.0;
            self.basis.btran(&mut self.row);
            let inv = 1.0 / self.alpha[i];
            self.row.iter_mut().for_each(|v| *v *= inv);
            if best == NONE || lex_less(&self.row, &self.best_row) {
                best = i;
                std::mem::swap(&mut self.row, &mut self.best_row);
            }
        }
        best
    }

    /// Pivots `entering` into position `r` at value `t` (with `alpha` = its column in the
    /// current basis), updates the factorisation and checks the basic solution's residual.
    /// Returns the leaving variable, or None on a numerical failure.
    fn pivot(
        &mut self,
        m: &DMatrix<f64>,
        q: &[f64],
        r: usize,
        entering: usize,
        t: f64,
        run: &mut Run,
    ) -> Option<usize> {
        for i in 0..self.n {
            self.x[i] -= t * self.alpha[i];
        }
        self.x[r] = t;
        let leaving = self.basic[r];
        self.pos[leaving] = NONE;
        self.basic[r] = entering;
        self.pos[entering] = r;
        run.pivots += 1;
        if self.basis.is_full() {
            if !self.refactor(m, run) {
                return None;
            }
            self.recompute_x(q);
        } else {
            self.basis.update(r, &self.alpha);
        }
        if self.basic_residual(m, q, run) > self.settings.refactor_tolerance {
            if self.basis.updates() == 0 {
                // Just refactored and still inaccurate.
                return None;
            }
            if !self.refactor(m, run) {
                return None;
            }
            self.recompute_x(q);
            if self.basic_residual(m, q, run) > self.settings.refactor_tolerance {
                return None;
            }
        }
        Some(leaving)
    }

    /// Tries the guessed basis; on success fills `out` and returns true.
    fn try_warm(
        &mut self,
        m: &DMatrix<f64>,
        q: &[f64],
        guess: &[bool],
        run: &Run,
        out: &mut LcpSolution,
    ) -> bool {
        let n = self.n;
        self.idx.clear();
        self.idx.extend((0..n).filter(|&i| guess[i]));
        let k = self.idx.len();
        self.warm_lu.resize(k);
        {
            let a = self.warm_lu.matrix_mut();
            let ms = m.as_slice();
            for (cj, &j) in self.idx.iter().enumerate() {
                for (ci, &i) in self.idx.iter().enumerate() {
                    a[cj * k + ci] = ms[j * n + i];
                }
            }
        }
        if k > 0 && !self.warm_lu.factor(LU_SINGULAR_TOL) {
            return false;
        }
        for (l, &i) in self.idx.iter().enumerate() {
            self.work[l] = -q[i];
        }
        self.warm_lu.solve(&mut self.work[..k]);
        // Express the point as the basic solution of the guessed basis.
        for (i, (b, &g)) in self.basic.iter_mut().zip(guess).enumerate() {
            *b = if g { n + i } else { i };
        }
        for (l, &i) in self.idx.iter().enumerate() {
            self.x[i] = self.work[l];
        }
        for i in 0..n {
            if !guess[i] {
                let mut s = q[i];
                for &j in &self.idx {
                    s += m[(i, j)] * self.x[j];
                }
                self.x[i] = s;
            }
        }
        self.finish(m, q, LcpStatus::Solved, run, out);
        if self.accept(run, out) {
            out.warm_started = true;
            true
        } else {
            false
        }
    }

    /// Whether `out` passes the solution test of [`LemkeSettings::tolerance`].
    fn accept(&self, run: &Run, out: &LcpSolution) -> bool {
        // An overflowed basis (z of order 1/M_ii past f64's range) solves nothing.
        if !out.z.iter().chain(out.w.iter()).all(|v| v.is_finite()) {
            return false;
        }
        let zmax = out.z.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tol = self.settings.tolerance;
        let tol_z = tol * zmax.max(1.0);
        let tol_w = tol * 1.0f64.max(run.q_max).max(run.m_max * zmax);
        let r = &out.residuals;
        r.min_z >= -tol_z
            && r.min_w >= -tol_w
            && r.complementarity <= tol_w * zmax.max(1.0)
            && r.linear <= tol_w
    }

    /// Reads `z`, `w`, `z0` from the basis in `basic`/`x` and fills `out` with them and the
    /// recomputed residuals.
    fn finish(
        &mut self,
        m: &DMatrix<f64>,
        q: &[f64],
        status: LcpStatus,
        run: &Run,
        out: &mut LcpSolution,
    ) {
        let n = self.n;
        if out.z.len() != n {
            out.z = DVector::zeros(n);
        }
        if out.w.len() != n {
            out.w = DVector::zeros(n);
        }
        out.basis.resize(n, false);
        out.z.fill(0.0);
        out.w.fill(0.0);
        out.basis.fill(false);
        let mut z0 = 0.0;
        for p in 0..n {
            let var = self.basic[p];
            let v = self.x[p];
            if var < n {
                out.w[var] = v;
            } else if var < 2 * n {
                out.z[var - n] = v;
                out.basis[var - n] = true;
            } else {
                z0 = v;
            }
        }
        // M z + q + d z0, with M z over the nonzero z only.
        self.mz.copy_from_slice(q);
        for j in 0..n {
            let zj = out.z[j];
            if zj != 0.0 {
                let col = &m.as_slice()[j * n..(j + 1) * n];
                for (a, c) in self.mz.iter_mut().zip(col) {
                    *a += c * zj;
                }
            }
        }
        let mut res = LcpResiduals {
            min_z: f64::INFINITY,
            min_w: f64::INFINITY,
            complementarity: 0.0,
            linear: 0.0,
        };
        for i in 0..n {
            let (z, w) = (out.z[i], out.w[i]);
            res.min_z = res.min_z.min(z);
            res.min_w = res.min_w.min(w);
            res.complementarity = res.complementarity.max((z * w).abs());
            res.linear = res.linear.max((w - self.mz[i] - self.d[i] * z0).abs());
        }
        if n == 0 {
            res.min_z = 0.0;
            res.min_w = 0.0;
        }
        out.status = status;
        out.residuals = res;
        out.pivots = run.pivots;
        out.artificial = z0;
        out.degenerate_pivots = run.degenerate;
        out.refactorizations = run.refactors;
    }
}

/// Lexicographic `a < b` with a relative tolerance for equal entries.
fn lex_less(a: &[f64], b: &[f64]) -> bool {
    let scale = a.iter().chain(b).fold(0.0f64, |m, v| m.max(v.abs()));
    for (x, y) in a.iter().zip(b) {
        let tol = LEX_TOL * x.abs().max(y.abs()) + 1e-3 * LEX_TOL * scale;
        if (x - y).abs() > tol {
            return x < y;
        }
    }
    false
}
