//! A trajectory-shaped synthetic MPCC: a pendulum swing-up coupled with a point mass that
//! can rest on the ground (contact force complementary to the height), backward-Euler
//! transcription with per-knot variable blocks. Banded: knot `k` only touches `k` and
//! `k + 1`.

use crate::ad::{Residual, Scalar};
use crate::builder::{ProgramBuilder, VarBlock};
use crate::residual;

const G: f64 = 9.81;

/// Backward-Euler dynamics between two knots: inputs `[x_k (4), x_k+1 (4), u_k (3)]`,
/// state `(y, v, theta, omega)`, input `(thrust, torque, contact force)`.
#[derive(Clone, Copy, Debug)]
pub struct Dynamics {
    /// Time step.
    pub h: f64,
}

impl Residual for Dynamics {
    fn n_out(&self) -> usize {
        4
    }
    fn eval<T: Scalar>(&self, x: &[T], o: &mut [T]) {
        let (a, b, u) = (&x[0..4], &x[4..8], &x[8..11]);
        let h = self.h;
        o[0] = b[0] - a[0] - b[1] * h;
        o[1] = b[1] - a[1] - (u[0] + u[2] - G) * h;
        o[2] = b[2] - a[2] - b[3] * h;
        o[3] = b[3] - a[3] - (u[1] - b[2].sin() * G) * h;
    }
}

/// Effort cost `h (thrust^2 + torque^2) + small force regularisation`.
#[derive(Clone, Copy, Debug)]
pub struct Effort {
    /// Time step.
    pub h: f64,
}

impl Residual for Effort {
    fn n_out(&self) -> usize {
        1
    }
    fn eval<T: Scalar>(&self, x: &[T], o: &mut [T]) {
        o[0] = (x[0] * x[0] + x[1] * x[1]) * self.h + x[2] * x[2] * (1e-3 * self.h);
    }
}

residual!(linear Height, 1, |x, o| { o[0] = x[0]; });
residual!(linear Force, 1, |x, o| { o[0] = x[0]; });
residual!(linear StateId, 4, |x, o| { o[0] = x[0]; o[1] = x[1]; o[2] = x[2]; o[3] = x[3]; });

/// Handles of the synthetic problem.
pub struct Trajectory {
    /// The builder.
    pub builder: ProgramBuilder,
    /// State blocks, `N + 1`.
    pub states: Vec<VarBlock>,
    /// Input blocks, `N`.
    pub inputs: Vec<VarBlock>,
}

/// Builds the swing-up with `n` intervals over 2 s, from a poor initial guess (all states
/// at the initial state, zero inputs).
pub fn swing_up(n: usize) -> Trajectory {
    let h = 2.0 / n as f64;
    let mut b = ProgramBuilder::new();
    let x0 = [1.0, 0.0, 0.0, 0.0];
    let xf = [0.0, 0.0, std::f64::consts::PI, 0.0];
    let mut states = Vec::with_capacity(n + 1);
    let mut inputs = Vec::with_capacity(n);
    for k in 0..=n {
        let s = b.add_variables(&format!("x{k}"), 4);
        b.set_bounds_vec(s, &[-10.0, -50.0, -10.0, -50.0], &[10.0, 50.0, 10.0, 50.0]);
        b.set_initial(s, &x0);
        states.push(s);
    }
    for k in 0..n {
        let u = b.add_variables(&format!("u{k}"), 3);
        b.set_bounds_vec(u, &[-50.0, -50.0, 0.0], &[50.0, 50.0, 200.0]);
        inputs.push(u);
    }
    b.add_constraint(&[states[0]], StateId, &x0, &x0);
    b.add_constraint(&[states[n]], StateId, &xf, &xf);
    for k in 0..n {
        b.add_equality(&[states[k], states[k + 1], inputs[k]], Dynamics { h });
        b.add_cost(&[inputs[k]], Effort { h });
        b.add_complementarity(&[states[k + 1].at(0)], Height, &[inputs[k].at(2)], Force);
    }
    Trajectory {
        builder: b,
        states,
        inputs,
    }
}
