//! Lemke timing on contact LCPs of size 16: 4 planar contacts x (normal, 2 friction
//! directions, gamma), as in one Spring Flamingo time step (9 velocities).
//!
//! Run: `cargo bench -p simulator --bench lcp`. Reports mean microseconds per solve for cold
//! starts and for warm starts from the previous step's basis along a slowly varying sequence.

use nalgebra::{DMatrix, DVector};
use simulator::lcp::{LcpProblem, LcpSolution, LcpStatus, LemkeSettings, LemkeSolver};
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Counts heap allocations, to check that repeated solves do not allocate.
struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(p, l, n) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
}

/// Stewart-Trinkle LCP `(c_n, beta, lambda)` for a random SPD mass matrix and Jacobian.
struct Contact {
    m: DMatrix<f64>,
    jn: DMatrix<f64>,
    jt: DMatrix<f64>,
}

impl Contact {
    fn random(rng: &mut Rng, nc: usize, ndof: usize) -> Contact {
        let a = DMatrix::from_fn(ndof, ndof, |_, _| rng.range(-1.0, 1.0));
        let h = &a * a.transpose() + DMatrix::identity(ndof, ndof) * ndof as f64 * 0.1;
        let hinv = h.try_inverse().unwrap();
        let jn = DMatrix::from_fn(nc, ndof, |_, _| rng.range(-1.0, 1.0));
        let jt = DMatrix::from_fn(nc, ndof, |_, _| rng.range(-1.0, 1.0));
        let mut j = DMatrix::zeros(3 * nc, ndof);
        for i in 0..nc {
            j.row_mut(i).copy_from(&jn.row(i));
            j.row_mut(nc + 2 * i).copy_from(&jt.row(i));
            j.row_mut(nc + 2 * i + 1).copy_from(&(-jt.row(i)));
        }
        let delassus = &j * &hinv * j.transpose(); // PSD, rank <= 2 nc
        let n = 4 * nc;
        let mut m = DMatrix::zeros(n, n);
        m.view_mut((0, 0), (3 * nc, 3 * nc)).copy_from(&delassus);
        for i in 0..nc {
            let mu = rng.range(0.4, 1.0);
            m[(nc + 2 * i, 3 * nc + i)] = 1.0;
            m[(nc + 2 * i + 1, 3 * nc + i)] = 1.0;
            m[(3 * nc + i, i)] = mu;
            m[(3 * nc + i, nc + 2 * i)] = -1.0;
            m[(3 * nc + i, nc + 2 * i + 1)] = -1.0;
        }
        Contact { m, jn, jt }
    }

    fn lcp(&self, v: &DVector<f64>, phi: &[f64], h: f64) -> LcpProblem {
        let nc = self.jn.nrows();
        let vn = &self.jn * v;
        let vt = &self.jt * v;
        let mut q = DVector::zeros(4 * nc);
        for i in 0..nc {
            q[i] = vn[i] + phi[i] / h;
            q[nc + 2 * i] = vt[i];
            q[nc + 2 * i + 1] = -vt[i];
        }
        LcpProblem::new(self.m.clone(), q).unwrap()
    }
}

fn main() {
    // Smooth: the active set changes rarely (typical of a resting or slowly walking robot).
    scenario("smooth", 0.05, 0.01);
    // Rough: larger, faster changes of the free velocity, so warm starts miss more often.
    scenario("rough", 1.0, 0.2);
}

/// Times cold and warm solves along sequences whose free velocity is `v0 + amp sin(freq k) dv`.
fn scenario(name: &str, amp: f64, freq: f64) {
    let (nc, ndof, h) = (4, 9, 0.005);
    let steps = 2000;
    let mut rng = Rng(2024);
    let mut seqs = Vec::new();
    for _ in 0..5 {
        let c = Contact::random(&mut rng, nc, ndof);
        let v0 = DVector::from_fn(ndof, |_, _| rng.range(-1.0, 1.0));
        let dv = DVector::from_fn(ndof, |_, _| rng.range(-1.0, 1.0));
        let phi: Vec<f64> = (0..nc).map(|_| rng.range(-2e-3, 1e-3)).collect();
        let mut seq = Vec::with_capacity(steps);
        for k in 0..steps {
            let s = (k as f64 * freq).sin();
            seq.push(c.lcp(&(&v0 + &dv * (amp * s)), &phi, h));
        }
        seqs.push(seq);
    }
    let total = (seqs.len() * steps) as f64;

    let mut solver = LemkeSolver::new(LemkeSettings::default());
    let mut out = LcpSolution::default();
    let mut basis = vec![false; 4 * nc];

    for pass in 0..2 {
        // Cold starts.
        let mut modes = [0usize; 3]; // separated, sticking, sliding contacts
        let (mut pivots, mut solved) = (0usize, 0usize);
        let a0 = ALLOCS.load(Ordering::Relaxed);
        let t0 = Instant::now();
        for seq in &seqs {
            for p in seq {
                solver.solve_into(black_box(p), None, &mut out).unwrap();
                pivots += out.pivots;
                solved += (out.status == LcpStatus::Solved) as usize;
                for i in 0..nc {
                    if out.z[i] > 0.0 {
                        modes[if out.z[3 * nc + i] > 0.0 { 2 } else { 1 }] += 1;
                    } else {
                        modes[0] += 1;
                    }
                }
            }
        }
        let cold_us = t0.elapsed().as_secs_f64() * 1e6 / total;
        let cold_allocs = ALLOCS.load(Ordering::Relaxed) - a0;
        let cold_piv = pivots as f64 / total;
        let cold_solved = solved;

        // Warm starts from the previous step's basis.
        let (mut pivots, mut solved, mut warm) = (0usize, 0usize, 0usize);
        let a0 = ALLOCS.load(Ordering::Relaxed);
        let t0 = Instant::now();
        for seq in &seqs {
            basis.fill(false);
            for p in seq {
                solver
                    .solve_into(black_box(p), Some(&basis), &mut out)
                    .unwrap();
                basis.copy_from_slice(&out.basis);
                pivots += out.pivots;
                solved += (out.status == LcpStatus::Solved) as usize;
                warm += out.warm_started as usize;
            }
        }
        let warm_us = t0.elapsed().as_secs_f64() * 1e6 / total;
        let warm_allocs = ALLOCS.load(Ordering::Relaxed) - a0;

        // Warm-start hits only (the guessed basis is right): the steady-state cost.
        let (mut hit_time, mut hits) = (0.0f64, 0usize);
        for seq in &seqs {
            for w in seq.windows(2) {
                solver.solve_into(&w[0], None, &mut out).unwrap();
                basis.copy_from_slice(&out.basis);
                let t0 = Instant::now();
                solver
                    .solve_into(black_box(&w[1]), Some(&basis), &mut out)
                    .unwrap();
                let dt = t0.elapsed().as_secs_f64();
                if out.warm_started {
                    hit_time += dt;
                    hits += 1;
                }
            }
        }
        if pass == 1 {
            println!(
                "{name}: Lemke on {} contact LCPs of size {} ({} sequences x {} steps)",
                total,
                4 * nc,
                seqs.len(),
                steps
            );
            let all = (modes[0] + modes[1] + modes[2]) as f64 / 100.0;
            println!(
                "  contacts: {:.0}% separated, {:.0}% sticking, {:.0}% sliding",
                modes[0] as f64 / all,
                modes[1] as f64 / all,
                modes[2] as f64 / all
            );
            println!(
                "  cold: {cold_us:8.3} us/solve, {cold_piv:.1} pivots/solve, \
                 solved {cold_solved}/{total}, {cold_allocs} allocations"
            );
            println!(
                "  warm: {warm_us:8.3} us/solve, {:.2} pivots/solve, solved {solved}/{total}, \
                 warm start used {:.1}%, {warm_allocs} allocations",
                pivots as f64 / total,
                100.0 * warm as f64 / total
            );
            println!(
                "  warm-start hits alone: {:8.3} us/solve ({hits} hits, timed one by one)",
                hit_time * 1e6 / hits.max(1) as f64
            );
        }
    }
}
