//! Assembly of one step's LCP from the model: free velocity, constraint Jacobians, the
//! Delassus matrix `W' A W`, and the update of the state from the LCP solution.

use super::{StepRecord, StepperSettings};
use robots::dynamics::{bias, mass_matrix};
use robots::{ContactMode, LimitMode, LimitSide, Model, Workspace};

/// A bilateral velocity constraint `g_row . v+ + g / h = 0` (e.g. a loop closure), given as a
/// function of the configuration returning the rows and the position error.
pub struct Bilateral {
    pub name: String,
    /// Returns `(rows, errors)`: `rows[r]` has length dof, `errors[r]` the position error.
    pub eval: Box<BilateralEval>,
}

/// A bilateral constraint's rows and position errors at a configuration (`Bilateral::eval`).
pub type BilateralEval =
    dyn Fn(&Model, &Workspace<f64>, &[f64]) -> (Vec<Vec<f64>>, Vec<f64>) + Send + Sync;

/// Dense Cholesky `H = L L'` of a row-major `n x n` matrix, in place (lower triangle).
fn cholesky(a: &mut [f64], n: usize) -> Result<(), String> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(format!(
                "the mass matrix is not positive definite (pivot {j} = {d:e})"
            ));
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    Ok(())
}

/// Solve `L L' x = b` in place.
fn chol_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Buffers for one step, sized once per model.
pub(crate) struct Assembly {
    n: usize,
    ws: Workspace<f64>,
    h: nalgebra::DMatrix<f64>,
    l: Vec<f64>,
    f: Vec<f64>,
    v_free: Vec<f64>,
    phi: Vec<f64>,
    jn: Vec<Vec<f64>>,
    jt: Vec<Vec<f64>>,
    phi_l: Vec<f64>,
    act_c: Vec<usize>,
    act_l: Vec<usize>,
    /// Constraint columns W (each of length n) for the active set, and A W.
    w: Vec<Vec<f64>>,
    aw: Vec<Vec<f64>>,
    /// Bilateral: rows G, Y = A G', Cholesky of S = G Y.
    g_rows: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    s_l: Vec<f64>,
    mu: Vec<f64>,
}

impl Assembly {
    pub(crate) fn new(model: &Model) -> Self {
        let n = model.dof();
        let nc = model.n_contacts();
        Self {
            n,
            ws: Workspace::new(model),
            h: nalgebra::DMatrix::zeros(n, n),
            l: vec![0.0; n * n],
            f: vec![0.0; n],
            v_free: vec![0.0; n],
            phi: vec![0.0; nc],
            jn: vec![vec![0.0; n]; nc],
            jt: vec![vec![0.0; n]; nc],
            phi_l: vec![0.0; model.n_limits()],
            act_c: vec![],
            act_l: vec![],
            w: vec![],
            aw: vec![],
            g_rows: vec![],
            y: vec![],
            s_l: vec![],
            mu: model.contacts.iter().map(|c| c.mu).collect(),
        }
    }

    /// `A x` with the (bilateral-projected) inverse mass matrix.
    fn apply_a(&self, x: &mut [f64]) {
        chol_solve(&self.l, self.n, x);
        let nb = self.g_rows.len();
        if nb > 0 {
            // x <- x - Y S^-1 G x
            let mut gx: Vec<f64> = self
                .g_rows
                .iter()
                .map(|g| g.iter().zip(x.iter()).map(|(a, b)| a * b).sum())
                .collect();
            chol_solve(&self.s_l, nb, &mut gx);
            for (r, yr) in self.y.iter().enumerate() {
                for i in 0..self.n {
                    x[i] -= yr[i] * gx[r];
                }
            }
        }
    }

    /// Kinematics, dynamics and the unconstrained (but bilateral-projected) velocity.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn free_step(
        &mut self,
        model: &Model,
        bil: &[super::Bilateral],
        q: &[f64],
        v: &[f64],
        u: &[f64],
        clutch: &[f64],
        h: f64,
        _s: &StepperSettings,
    ) -> Result<(), String> {
        self.free_step_at(model, bil, q, v, v, u, clutch, h, None)
    }

    /// [`Self::free_step`] with the dynamics, Jacobians and gaps evaluated at `(q_e, v_e)`
    /// while the step starts from velocity `v0`. With `end = Some(v_e)`, `q_e` is the
    /// predicted end of the step `q_k + h v_e`, and the gaps are shifted so that the LCP
    /// keeps `phi(q_e) + h J (v+ - v_e) >= 0`, the linearisation of `phi(q_k + h v+)` there.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn free_step_at(
        &mut self,
        model: &Model,
        bil: &[super::Bilateral],
        q: &[f64],
        v: &[f64],
        v0: &[f64],
        u: &[f64],
        clutch: &[f64],
        h: f64,
        end: Option<&[f64]>,
    ) -> Result<(), String> {
        let n = self.n;
        self.ws.update(model, q);
        mass_matrix(model, &mut self.ws, &mut self.h);
        for i in 0..n {
            for j in 0..n {
                self.l[i * n + j] = self.h[(i, j)];
            }
        }
        cholesky(&mut self.l, n)?;
        bias(model, &mut self.ws, v, &mut self.f);
        for x in self.f.iter_mut() {
            *x = -*x;
        }
        model.add_passive_forces(&self.ws, q, v, clutch, &mut self.f);
        for (k, a) in model.actuators.iter().enumerate() {
            for &(i, g) in &a.gains {
                self.f[i] += g * u[k];
            }
        }
        for c in 0..model.n_contacts() {
            let fr = model.contact_jacobians(&self.ws, c, &mut self.jn[c], &mut self.jt[c]);
            self.phi[c] = fr.phi;
        }
        model.limit_distances(q, &mut self.phi_l);
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        if let Some(ve) = end {
            for c in 0..model.n_contacts() {
                self.phi[c] -= h * dot(&self.jn[c], ve);
            }
            for (k, l) in model.limits.iter().enumerate() {
                let sg = if l.side == LimitSide::Lower {
                    1.0
                } else {
                    -1.0
                };
                self.phi_l[k] -= h * sg * ve[l.joint];
            }
        }
        // Bilateral constraints: Y = H^-1 G', S = G Y.
        self.g_rows.clear();
        self.y.clear();
        let mut g_err = Vec::new();
        for b in bil {
            let (rows, mut errs) = (b.eval)(model, &self.ws, q);
            if let Some(ve) = end {
                for (e, r) in errs.iter_mut().zip(&rows) {
                    *e -= h * dot(r, ve);
                }
            }
            self.g_rows.extend(rows);
            g_err.extend(errs);
        }
        let nb = self.g_rows.len();
        if nb > 0 {
            for g in &self.g_rows {
                let mut y = g.clone();
                chol_solve(&self.l, n, &mut y);
                self.y.push(y);
            }
            self.s_l = vec![0.0; nb * nb];
            for r in 0..nb {
                for c in 0..nb {
                    self.s_l[r * nb + c] = self.g_rows[r]
                        .iter()
                        .zip(&self.y[c])
                        .map(|(a, b)| a * b)
                        .sum();
                }
            }
            cholesky(&mut self.s_l, nb)
                .map_err(|e| format!("bilateral constraints are redundant or singular: {e}"))?;
        }
        // v_free = v + A h f, then satisfy G v_free + g/h = 0.
        let mut dv: Vec<f64> = self.f.iter().map(|x| h * x).collect();
        chol_solve(&self.l, n, &mut dv);
        for i in 0..n {
            self.v_free[i] = v0[i] + dv[i];
        }
        if nb > 0 {
            let mut viol: Vec<f64> = (0..nb)
                .map(|r| {
                    self.g_rows[r]
                        .iter()
                        .zip(&self.v_free)
                        .map(|(a, b)| a * b)
                        .sum::<f64>()
                        + g_err[r] / h
                })
                .collect();
            chol_solve(&self.s_l, nb, &mut viol);
            for (yr, &vr) in self.y.iter().zip(&viol) {
                for (vf, &y) in self.v_free[..n].iter_mut().zip(yr) {
                    *vf -= y * vr;
                }
            }
        }
        Ok(())
    }

    /// Pick the contacts and limits that may be active after this step; returns their ids.
    pub(crate) fn select_active(
        &mut self,
        model: &Model,
        h: f64,
        s: &StepperSettings,
    ) -> Vec<usize> {
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        self.act_c.clear();
        self.act_l.clear();
        for c in 0..model.n_contacts() {
            if self.phi[c] + h * dot(&self.jn[c], &self.v_free) < s.contact_margin {
                self.act_c.push(c);
            }
        }
        for (k, l) in model.limits.iter().enumerate() {
            let sg = if l.side == LimitSide::Lower {
                1.0
            } else {
                -1.0
            };
            if self.phi_l[k] + h * sg * self.v_free[l.joint] < s.limit_margin {
                self.act_l.push(k);
            }
        }
        // Constraint columns: normals, friction +/-, limits.
        self.w.clear();
        for &c in &self.act_c {
            self.w.push(self.jn[c].clone());
        }
        for &c in &self.act_c {
            self.w.push(self.jt[c].clone());
            self.w.push(self.jt[c].iter().map(|x| -x).collect());
        }
        for &k in &self.act_l {
            let l = &model.limits[k];
            let mut col = vec![0.0; self.n];
            col[l.joint] = if l.side == LimitSide::Lower {
                1.0
            } else {
                -1.0
            };
            self.w.push(col);
        }
        self.aw.clear();
        for i in 0..self.w.len() {
            let mut x = self.w[i].clone();
            self.apply_a(&mut x);
            self.aw.push(x);
        }
        let mut ids: Vec<usize> = self.act_c.clone();
        ids.extend(self.act_l.iter().map(|k| model.n_contacts() + k));
        ids
    }

    pub(crate) fn lcp_size(&self) -> usize {
        4 * self.act_c.len() + self.act_l.len()
    }

    /// The LCP in `z = (lambda_n, beta, lambda_l, gamma)` (impulses).
    pub(crate) fn lcp(
        &self,
        m: &mut nalgebra::DMatrix<f64>,
        q: &mut nalgebra::DVector<f64>,
        h: f64,
    ) {
        let nca = self.act_c.len();
        let p = self.w.len();
        m.fill(0.0);
        for r in 0..p {
            for c in 0..p {
                m[(r, c)] = self.w[r].iter().zip(&self.aw[c]).map(|(a, b)| a * b).sum();
            }
            q[r] = self.w[r].iter().zip(&self.v_free).map(|(a, b)| a * b).sum();
        }
        for (i, &c) in self.act_c.iter().enumerate() {
            q[i] += self.phi[c] / h;
            let g = p + i;
            // Friction rows get + gamma; the cone row is mu lambda_n - beta+ - beta-.
            m[(nca + 2 * i, g)] = 1.0;
            m[(nca + 2 * i + 1, g)] = 1.0;
            m[(g, i)] = self.mu_of(c);
            m[(g, nca + 2 * i)] = -1.0;
            m[(g, nca + 2 * i + 1)] = -1.0;
            q[g] = 0.0;
        }
        for (j, &k) in self.act_l.iter().enumerate() {
            q[3 * nca + j] += self.phi_l[k] / h;
        }
    }

    fn mu_of(&self, c: usize) -> f64 {
        self.mu.get(c).copied().unwrap_or(0.0)
    }

    /// Apply the impulses, integrate the positions, and record forces and modes.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn finish(
        &mut self,
        model: &Model,
        q: &mut [f64],
        v: &mut [f64],
        z: &[f64],
        h: f64,
        s: &StepperSettings,
        rec: &mut StepRecord,
    ) -> Result<(), String> {
        let n = self.n;
        let nca = self.act_c.len();
        let p = self.w.len();
        v[..n].copy_from_slice(&self.v_free[..n]);
        for (aw, &zk) in self.aw.iter().zip(z).take(p) {
            if zk != 0.0 {
                for (vi, &a) in v[..n].iter_mut().zip(aw) {
                    *vi += a * zk;
                }
            }
        }
        for i in 0..n {
            q[i] += h * v[i];
        }
        let nc = model.n_contacts();
        rec.lambda_n = vec![0.0; nc];
        rec.lambda_t = vec![0.0; nc];
        rec.contact_modes = vec![ContactMode::Separated; nc];
        for (i, &c) in self.act_c.iter().enumerate() {
            rec.lambda_n[c] = z[i] / h;
            rec.lambda_t[c] = (z[nca + 2 * i] - z[nca + 2 * i + 1]) / h;
            let psi: f64 = self.jt[c].iter().zip(v.iter()).map(|(a, b)| a * b).sum();
            rec.contact_modes[c] = ContactMode::classify(rec.lambda_n[c], psi, &s.modes);
        }
        rec.lambda_l = vec![0.0; model.n_limits()];
        rec.limit_modes = vec![LimitMode::Free; model.n_limits()];
        for (j, &k) in self.act_l.iter().enumerate() {
            rec.lambda_l[k] = z[3 * nca + j] / h;
            rec.limit_modes[k] = LimitMode::classify(rec.lambda_l[k], &s.modes);
        }
        if q.iter().any(|x| !x.is_finite()) {
            return Err("non-finite configuration after the step".into());
        }
        Ok(())
    }
}
