//! Shared helpers for the robots tests: a tiny deterministic generator and random states.
#![allow(dead_code)]

use robots::Model;

/// SplitMix64: deterministic, seedable, good enough for sampling test configurations.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// A random configuration inside the joint limits (coordinates without limits in [-1.5, 1.5]).
pub fn random_q(model: &Model, rng: &mut Rng) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| {
            let lo = j.lower.unwrap_or(-1.5).max(-3.0);
            let hi = j.upper.unwrap_or(1.5).min(3.0);
            rng.uniform(lo, hi)
        })
        .collect()
}

pub fn all_models() -> Vec<Model> {
    robots::builtin::builtin_names()
        .into_iter()
        .map(|n| robots::builtin(n).expect("built-in model loads"))
        .collect()
}

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    let scale = 1.0f64.max(a.abs()).max(b.abs());
    assert!(
        (a - b).abs() <= tol * scale,
        "{what}: {a} vs {b} (tol {tol})"
    );
}
