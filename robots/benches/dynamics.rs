//! Dynamics speed: `cargo bench -p robots --bench dynamics`.
//!
//! Spring Flamingo in f64: H(q) plus bias C + G, and the exact Jacobian of one knot's
//! backward-Euler residual (paper eq. 7) with respect to all of its variables. A counting
//! allocator checks that the timed loops do not allocate.

use robots::dynamics::{bias, mass_matrix};
use robots::residual::{KnotInputs, KnotJacobian, KnotJacobianBlocks};
use robots::Workspace;
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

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
}
#[global_allocator]
static GLOBAL: Counting = Counting;

fn time<F: FnMut(usize)>(label: &str, iters: usize, mut f: F) -> f64 {
    for i in 0..iters / 10 {
        f(i);
    }
    let a0 = ALLOCS.load(Ordering::Relaxed);
    let t = Instant::now();
    for i in 0..iters {
        f(i);
    }
    let us = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    let allocs = ALLOCS.load(Ordering::Relaxed) - a0;
    println!("{label:<58} {us:>9.3} us/eval   allocations in loop: {allocs}");
    us
}

fn main() {
    let model = robots::builtin("flamingo").expect("flamingo loads");
    let n = model.dof();
    let mut q = model.home();
    q[1] = 0.85;
    let qs: Vec<Vec<f64>> = (0..64)
        .map(|k| {
            q.iter()
                .enumerate()
                .map(|(i, x)| x - 0.01 * ((i + k) % 7) as f64)
                .collect()
        })
        .collect();
    let v: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.3).collect();
    let mut ws = Workspace::<f64>::new(&model);
    let mut h = nalgebra::DMatrix::zeros(n, n);
    let mut b = vec![0.0; n];
    println!(
        "Spring Flamingo: {n} coordinates, {} contacts, {} inputs",
        model.n_contacts(),
        model.n_inputs()
    );
    time("H(q) (composite rigid body)", 1_000_000, |i| {
        ws.update(&model, &qs[i % 64]);
        mass_matrix(&model, &mut ws, &mut h);
        black_box(&h);
    });
    time("C(q, v) + G(q) (recursive Newton-Euler)", 1_000_000, |i| {
        ws.update(&model, &qs[i % 64]);
        bias(&model, &mut ws, &v, &mut b);
        black_box(&b);
    });
    time("H(q) + C + G, kinematics shared", 1_000_000, |i| {
        ws.update(&model, &qs[i % 64]);
        mass_matrix(&model, &mut ws, &mut h);
        bias(&model, &mut ws, &v, &mut b);
        black_box((&h, &b));
    });
    let mut jac = KnotJacobian::<9>::new(&model).expect("W = dof");
    let mut blocks = KnotJacobianBlocks::new(&model);
    let (u, ln, lt, ll) = (vec![1.0; 6], vec![30.0; 4], vec![1.0; 4], vec![0.0; 12]);
    let nvars = 3 * n + 6 + 2 * 4 + 12 + 1;
    time(
        &format!("knot residual + Jacobian ({nvars} variables, eq. 7)"),
        100_000,
        |i| {
            let x = KnotInputs {
                q1: &qs[i % 64],
                v1: &v,
                v0: &v,
                u: &u,
                lambda_n: &ln,
                lambda_t: &lt,
                lambda_l: &ll,
                clutch: &[],
                h: 0.05,
            };
            jac.evaluate(&model, &x, &mut blocks);
            black_box(&blocks);
        },
    );
}
