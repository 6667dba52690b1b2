//! AD derivatives (builder Jacobian, gradient and Lagrangian Hessian) against central finite
//! differences at random points.
use optimizer::problems::{hs, macmpec, synthetic};
use optimizer::*;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A residual touching 40 variables: exercises the chunked Jacobian and Hessian paths.
#[derive(Clone)]
struct Big;
impl Residual for Big {
    fn n_out(&self) -> usize {
        2
    }
    fn eval<T: Scalar>(&self, x: &[T], o: &mut [T]) {
        let mut s = T::from(0.0);
        let mut q = T::from(0.0);
        for i in 0..x.len() {
            s += x[i] * x[(i * 7 + 3) % x.len()] * ((i % 5) as f64 + 1.0);
            q += (x[i] * 0.3).sin() * x[(i + 1) % x.len()];
        }
        o[0] = s;
        o[1] = q.exp() * 0.1;
    }
}

fn check_nlp(name: &str, nlp: &dyn Nlp, rng: &mut Lcg) {
    let (n, m) = (nlp.n(), nlp.m());
    let mut x0 = vec![0.0; n];
    nlp.initial_point(&mut x0);
    let x: Vec<f64> = x0.iter().map(|v| v + 0.5 * rng.next()).collect();
    let lam: Vec<f64> = (0..m).map(|_| rng.next()).collect();
    let sigma = 0.7;
    let h = 1e-6;
    // Gradient.
    let mut g = vec![0.0; n];
    nlp.gradient(&x, &mut g);
    for j in 0..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        let fd = (nlp.objective(&xp) - nlp.objective(&xm)) / (2.0 * h);
        assert!(
            (fd - g[j]).abs() <= 1e-6 * (1.0 + fd.abs()),
            "{name}: grad[{j}] {} vs fd {}",
            g[j],
            fd
        );
    }
    // Jacobian (triplets summed into a dense matrix for the check).
    let js = nlp.jacobian_structure().to_vec();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(&x, &mut jv);
    let mut jd = vec![0.0; m * n];
    for (k, &(i, j)) in js.iter().enumerate() {
        jd[i * n + j] += jv[k];
    }
    for j in 0..n {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[j] += h;
        xm[j] -= h;
        let (mut cp, mut cm) = (vec![0.0; m], vec![0.0; m]);
        nlp.constraints(&xp, &mut cp);
        nlp.constraints(&xm, &mut cm);
        for i in 0..m {
            let fd = (cp[i] - cm[i]) / (2.0 * h);
            assert!(
                (fd - jd[i * n + j]).abs() <= 1e-6 * (1.0 + fd.abs()),
                "{name}: J[{i},{j}] {} vs fd {}",
                jd[i * n + j],
                fd
            );
        }
    }
    // Lagrangian Hessian against second differences of L = sigma f + lambda'c.
    let lag = |x: &[f64]| {
        let mut c = vec![0.0; m];
        nlp.constraints(x, &mut c);
        sigma * nlp.objective(x) + c.iter().zip(&lam).map(|(a, b)| a * b).sum::<f64>()
    };
    let hs_ = nlp.hessian_structure().to_vec();
    let mut hv = vec![0.0; hs_.len()];
    nlp.hessian_values(&x, sigma, &lam, &mut hv);
    let mut hd = vec![0.0; n * n];
    for (k, &(i, j)) in hs_.iter().enumerate() {
        assert!(i >= j, "{name}: Hessian structure must be lower triangle");
        hd[i * n + j] += hv[k];
        if i != j {
            hd[j * n + i] += hv[k];
        }
    }
    let h2 = 1e-4;
    for i in 0..n {
        for j in 0..=i {
            let e = |di: f64, dj: f64| {
                let mut y = x.clone();
                y[i] += di;
                y[j] += dj;
                lag(&y)
            };
            let fd = (e(h2, h2) - e(h2, -h2) - e(-h2, h2) + e(-h2, -h2)) / (4.0 * h2 * h2);
            assert!(
                (fd - hd[i * n + j]).abs() <= 1e-4 * (1.0 + fd.abs()),
                "{name}: H[{i},{j}] {} vs fd {}",
                hd[i * n + j],
                fd
            );
        }
    }
}

#[test]
fn hs_residuals_match_finite_differences() {
    let mut rng = Lcg(42);
    for p in [
        hs::hs077(),
        hs::hs080(),
        hs::hs100(),
        hs::hs071(),
        hs::hs040(),
        hs::hs007(),
    ] {
        for rep in 0..3 {
            let prog = p.builder.build(Reformulation::Slack);
            check_nlp(&format!("{} #{rep}", p.name), &prog, &mut rng);
        }
    }
}

#[test]
fn mpcc_reformulations_match_finite_differences() {
    let mut rng = Lcg(7);
    for form in [
        Reformulation::Slack,
        Reformulation::Product,
        Reformulation::Penalty,
    ] {
        for p in [
            macmpec::scholtes1(),
            macmpec::desilva(),
            macmpec::bard1(),
            macmpec::jr1(),
            macmpec::scholtes5(),
        ] {
            let mut prog = p.builder.build(form);
            prog.set_penalty(3.0);
            prog.set_eps(1e-3);
            check_nlp(&format!("{} {form:?}", p.name), &prog, &mut rng);
        }
    }
}

#[test]
fn trajectory_dynamics_match_finite_differences() {
    let mut rng = Lcg(3);
    let t = synthetic::swing_up(3);
    let prog = t.builder.build(Reformulation::Slack);
    check_nlp("swing_up(3)", &prog, &mut rng);
}

#[test]
fn large_residual_uses_chunked_derivatives() {
    let mut rng = Lcg(11);
    let mut b = ProgramBuilder::new();
    let x = b.add_variables("x", 40);
    let init: Vec<f64> = (0..40).map(|_| rng.next()).collect();
    b.set_initial(x, &init);
    b.add_cost(&[x], Big);
    // The same block twice: duplicated indices must be summed.
    b.add_constraint(
        &[x.slice(0..20), x.slice(10..30)],
        Big,
        &[0.0, 0.0],
        &[1.0, 1.0],
    );
    let prog = b.build(Reformulation::Slack);
    check_nlp("big", &prog, &mut rng);
}

#[test]
fn the_hessian_split_over_threads_equals_the_serial_one() {
    // The hopper task: 40 knots, 400 Hessian blocks, over 1, 2 and 3 threads.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/tasks/hopper.toml");
    let task = transcription::Task::load(&path).unwrap();
    let mut tr = transcription::Transcription::new(&task).unwrap();
    tr.set_interpolated_guess(&task).unwrap();
    let mut prog = tr.builder.build(Reformulation::Slack);
    let mut rng = Lcg(5);
    let mut x = vec![0.0; prog.n()];
    prog.initial_point(&mut x);
    x.iter_mut().for_each(|v| *v += 0.05 * rng.next());
    let lam: Vec<f64> = (0..prog.m()).map(|_| rng.next()).collect();
    let nnz = prog.hessian_structure().len();
    let mut serial = vec![f64::NAN; nnz];
    prog.threads = 1;
    prog.hessian_values(&x, 0.7, &lam, &mut serial);
    assert!(serial.iter().all(|v| v.is_finite()));
    assert!(serial.iter().filter(|v| **v != 0.0).count() > nnz / 10);
    for threads in [2, 3] {
        let mut par = vec![f64::NAN; nnz];
        prog.threads = threads;
        prog.hessian_values(&x, 0.7, &lam, &mut par);
        assert_eq!(par, serial, "{threads} threads");
    }
}
