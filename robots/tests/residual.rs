//! The knot residual of paper eq. 7 and its exact Jacobian against central differences.

mod common;

use common::{all_models, random_q, Rng};
use robots::residual::{residual, KnotInputs, KnotJacobian, KnotJacobianBlocks, ResidualWorkspace};
use robots::Model;

#[derive(Clone)]
struct Knot {
    q1: Vec<f64>,
    v1: Vec<f64>,
    v0: Vec<f64>,
    u: Vec<f64>,
    ln: Vec<f64>,
    lt: Vec<f64>,
    ll: Vec<f64>,
    cl: Vec<f64>,
    h: f64,
}

impl Knot {
    fn random(m: &Model, rng: &mut Rng) -> Knot {
        let n = m.dof();
        Knot {
            q1: random_q(m, rng),
            v1: rng.vec(n, -1.0, 1.0),
            v0: rng.vec(n, -1.0, 1.0),
            u: rng.vec(m.n_inputs(), -3.0, 3.0),
            ln: rng.vec(m.n_contacts(), 0.0, 10.0),
            lt: rng.vec(m.n_contacts(), -3.0, 3.0),
            ll: rng.vec(m.n_limits(), 0.0, 2.0),
            cl: rng.vec(m.clutches.len(), 0.0, 1.0),
            h: rng.uniform(0.01, 0.1),
        }
    }
    fn inputs(&self) -> KnotInputs<'_, f64> {
        KnotInputs {
            q1: &self.q1,
            v1: &self.v1,
            v0: &self.v0,
            u: &self.u,
            lambda_n: &self.ln,
            lambda_t: &self.lt,
            lambda_l: &self.ll,
            clutch: &self.cl,
            h: self.h,
        }
    }
}

fn eval(m: &Model, k: &Knot) -> Vec<f64> {
    let mut rw = ResidualWorkspace::<f64>::new(m);
    let mut out = vec![0.0; m.dof()];
    residual(m, &mut rw, &k.inputs(), &mut out);
    out
}

#[test]
fn knot_jacobian_blocks_match_central_differences() {
    let mut rng = Rng::new(21);
    for model in all_models() {
        let n = model.dof();
        let mut jac = KnotJacobian::<18>::new(&model).expect("18 >= 2 dof");
        let mut blocks = KnotJacobianBlocks::new(&model);
        for _ in 0..5 {
            let k = Knot::random(&model, &mut rng);
            jac.evaluate(&model, &k.inputs(), &mut blocks);
            let r0 = eval(&model, &k);
            for (r, r0) in blocks.residual.iter().zip(&r0).take(n) {
                assert!((r - r0).abs() < 1e-12, "residual value");
            }
            let e = 1e-6;
            // Perturb one variable of one group, compare a column of the matching block.
            let check = |name: &str,
                         len: usize,
                         get: &dyn Fn(&mut Knot) -> &mut Vec<f64>,
                         col: &dyn Fn(usize, usize) -> f64| {
                for j in 0..len {
                    let mut kp = k.clone();
                    let mut km = k.clone();
                    get(&mut kp)[j] += e;
                    get(&mut km)[j] -= e;
                    let (rp, rm) = (eval(&model, &kp), eval(&model, &km));
                    for i in 0..n {
                        let fd = (rp[i] - rm[i]) / (2.0 * e);
                        let exact = col(i, j);
                        assert!(
                            (exact - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                            "{}: d r[{i}] / d {name}[{j}] = {exact} vs {fd}",
                            model.name
                        );
                    }
                }
            };
            check("q1", n, &|k| &mut k.q1, &|i, j| blocks.d_q1[(i, j)]);
            check("v1", n, &|k| &mut k.v1, &|i, j| blocks.d_v1[(i, j)]);
            check("v0", n, &|k| &mut k.v0, &|i, j| blocks.d_v0[(i, j)]);
            check("u", model.n_inputs(), &|k| &mut k.u, &|i, j| {
                blocks.d_u[(i, j)]
            });
            check("lambda_n", model.n_contacts(), &|k| &mut k.ln, &|i, j| {
                blocks.d_lambda_n[(i, j)]
            });
            check("lambda_t", model.n_contacts(), &|k| &mut k.lt, &|i, j| {
                blocks.d_lambda_t[(i, j)]
            });
            check("lambda_l", model.n_limits(), &|k| &mut k.ll, &|i, j| {
                blocks.d_lambda_l[(i, j)]
            });
            let mut kp = Knot {
                h: k.h + e,
                ..k.clone()
            };
            let rp = eval(&model, &kp);
            kp.h = k.h - e;
            let rm = eval(&model, &kp);
            for i in 0..n {
                let fd = (rp[i] - rm[i]) / (2.0 * e);
                assert!(
                    (blocks.d_h[i] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "{}: dr/dh",
                    model.name
                );
            }
        }
    }
}

#[test]
fn residual_vanishes_for_a_brick_resting_on_the_ground() {
    // At rest on flat ground, each corner carries m g / 2 and nothing else moves.
    let m = robots::builtin("brick").unwrap();
    let k = Knot {
        q1: vec![0.3, 0.1, 0.0],
        v1: vec![0.0; 3],
        v0: vec![0.0; 3],
        u: vec![0.0],
        ln: vec![9.81 / 2.0; 2],
        lt: vec![0.0; 2],
        ll: vec![],
        cl: vec![],
        h: 0.05,
    };
    let r = eval(&m, &k);
    assert!(r.iter().all(|x| x.abs() < 1e-14), "{r:?}");
    // A push of 2 N balanced by friction of 1 N at each corner: the friction acts 0.1 m
    // below the centre of mass, so the front corner must carry 0.5 N more than m g / 2.
    let k = Knot {
        u: vec![2.0],
        lt: vec![-1.0, -1.0],
        ln: vec![9.81 / 2.0 - 0.5, 9.81 / 2.0 + 0.5],
        ..k
    };
    let r = eval(&m, &k);
    assert!(r.iter().all(|x| x.abs() < 1e-14), "{r:?}");
}
