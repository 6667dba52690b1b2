//! The QP's active-set shortcut: a solve on the previous active set must give the same step
//! as Clarabel and satisfy the full QP's KKT conditions, recomputed here densely; where the
//! active rows are dependent (multipliers not unique) it must still return valid signs.
use optimizer::sqp::qp::{
    ElasticQp, ElasticQpSettings, ElasticQpSolver, QpMethod, QpSolution, QpSolver, QpStatus,
};

const INF: f64 = f64::INFINITY;

/// A small convex QP: `n` variables, a tridiagonal positive definite `B`, equality rows, one-
/// and two-sided inequality rows, a friction-cone-like row `0.5 z - p - m >= 0` over three
/// variables held at their lower bound zero (dependent with those bounds), and a fixed variable.
struct Data {
    n: usize,
    m: usize,
    hess: Vec<(usize, usize, f64)>,
    jac: Vec<(usize, usize, f64)>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    cl: Vec<f64>,
    cu: Vec<f64>,
    x: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    rho: f64,
}

fn lcg(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
}

fn data(seed: u64) -> Data {
    let mut s = seed;
    let n = 14;
    let mut hess = Vec::new();
    for j in 0..n {
        hess.push((j, j, 3.0 + lcg(&mut s)));
        if j + 1 < n {
            hess.push((j + 1, j, 0.5 * lcg(&mut s)));
        }
    }
    let mut jac = Vec::new();
    let mut cl = Vec::new();
    let mut cu = Vec::new();
    // Rows 0-1: equalities over variables 0..6.
    for i in 0..2 {
        for j in 0..6 {
            jac.push((i, j, lcg(&mut s)));
        }
        cl.push(0.0);
        cu.push(0.0);
    }
    // Rows 2-4: x_j + x_{j+1} <= 0.3, one two-sided row.
    for (i, j) in [(2, 5), (3, 7), (4, 8)] {
        jac.push((i, j, 1.0));
        jac.push((i, j + 1, 1.0));
        cl.push(if i == 4 { -0.2 } else { -INF });
        cu.push(0.3);
    }
    // Row 5: 0.5 z - p - m >= 0 with (z, p, m) = variables 10, 11, 12.
    jac.push((5, 10, 0.5));
    jac.push((5, 11, -1.0));
    jac.push((5, 12, -1.0));
    cl.push(0.0);
    cu.push(INF);
    let m = cl.len();
    let mut xl = vec![-INF; n];
    let mut xu = vec![INF; n];
    for j in 10..13 {
        xl[j] = 0.0;
    }
    xl[13] = 0.25;
    xu[13] = 0.25;
    xu[9] = 0.1;
    let mut x = vec![0.0; n];
    x[13] = 0.25;
    let c = vec![0.0; m];
    let mut g: Vec<f64> = (0..n).map(|_| 3.0 * lcg(&mut s)).collect();
    // Push the cone variables down onto their bounds, the others against rows 2-4.
    for j in 10..13 {
        g[j] = 1.0;
    }
    for j in 5..10 {
        g[j] = -4.0 - lcg(&mut s).abs();
    }
    Data {
        n,
        m,
        hess,
        jac,
        xl,
        xu,
        cl,
        cu,
        x,
        c,
        g,
        rho: 1e3,
    }
}

/// The QP's data and the solver under test (Clarabel, behind the shortcut when `active_set`).
struct Qp {
    data: ElasticQp,
    solver: ElasticQpSolver,
}

impl Qp {
    fn solve(&mut self) -> QpSolution {
        self.solver.solve(&self.data)
    }
    fn seed_active_set(&mut self, rows: &[Option<i8>], bounds: &[Option<i8>]) {
        self.solver.seed_active_set(&self.data, rows, bounds)
    }
    fn active_set_solves(&self) -> usize {
        self.solver.stats().active_set_solves
    }
}

/// The solver under test: the default interior point, behind the shortcut when `active_set`.
fn qp(d: &Data, active_set: bool) -> Qp {
    qp_with(d, active_set, QpMethod::default())
}

/// The reference: Clarabel alone.
fn clarabel(d: &Data) -> Qp {
    qp_with(d, false, QpMethod::Clarabel)
}

fn qp_with(d: &Data, active_set: bool, method: QpMethod) -> Qp {
    let js: Vec<(usize, usize)> = d.jac.iter().map(|&(i, j, _)| (i, j)).collect();
    let hs: Vec<(usize, usize)> = d.hess.iter().map(|&(i, j, _)| (i, j)).collect();
    let data = ElasticQp::new(d.n, d.m, &js, &hs, &[], &[], &d.xl, &d.xu, &d.cl, &d.cu);
    let solver = ElasticQpSolver::new(ElasticQpSettings {
        method,
        use_active_set: active_set,
        ..Default::default()
    });
    let mut q = Qp { data, solver };
    load(&mut q, d);
    q
}

fn load(q: &mut Qp, d: &Data) {
    let q = &mut q.data;
    q.p_vals.iter_mut().for_each(|v| *v = 0.0);
    for (k, &(_, _, v)) in d.hess.iter().enumerate() {
        let slot = q.hess_slot[k];
        q.p_vals[slot] += v;
    }
    let jv: Vec<f64> = d.jac.iter().map(|t| t.2).collect();
    q.set_jacobian(&jv);
    q.set_gradient(&d.g, d.rho);
    q.set_rhs(&d.x, &d.xl, &d.xu, &d.c, &d.cl, &d.cu);
}

/// Largest violation of stationarity `g + B d + J' lambda + mu = 0` and of the bounds, and
/// the linearised rows `c + J d`.
fn stationarity_and_rows(d: &Data, s: &QpSolution) -> (f64, Vec<f64>) {
    let mut r = d.g.clone();
    for &(i, j, v) in &d.hess {
        r[i] += v * s.d[j];
        if i != j {
            r[j] += v * s.d[i];
        }
    }
    let mut jd = d.c.clone();
    for &(i, j, v) in &d.jac {
        r[j] += v * s.lambda[i];
        jd[i] += v * s.d[j];
    }
    let mut err = 0.0f64;
    for j in 0..d.n {
        err = err.max((r[j] + s.mu[j]).abs());
        let xj = d.x[j] + s.d[j];
        err = err.max(d.xl[j] - xj).max(xj - d.xu[j]);
    }
    (err, jd)
}

/// Largest violation of the KKT conditions of the QP (without elastic slacks active).
fn kkt_error(d: &Data, s: &QpSolution) -> f64 {
    let (mut err, jd) = stationarity_and_rows(d, s);
    for j in 0..d.n {
        let xj = d.x[j] + s.d[j];
        // Complementarity and sign of the bound multiplier (IPOPT convention).
        if d.xl[j] != d.xu[j] {
            err = err.max((s.mu[j].min(0.0) * (xj - d.xl[j])).abs());
            err = err.max((s.mu[j].max(0.0) * (d.xu[j] - xj)).abs());
            if d.xl[j] == -INF {
                err = err.max(-s.mu[j]);
            }
            if d.xu[j] == INF {
                err = err.max(s.mu[j]);
            }
        }
    }
    for i in 0..d.m {
        let l = s.lambda[i];
        err = err.max(d.cl[i] - jd[i]).max(jd[i] - d.cu[i]);
        err = err.max(l.abs() - d.rho);
        if d.cl[i] != d.cu[i] {
            err = err.max((l.min(0.0) * (jd[i] - d.cl[i])).abs());
            err = err.max((l.max(0.0) * (d.cu[i] - jd[i])).abs());
            if d.cl[i] == -INF {
                err = err.max(-l);
            }
            if d.cu[i] == INF {
                err = err.max(l);
            }
        }
    }
    err
}

#[test]
fn the_shortcut_matches_the_interior_point_and_satisfies_the_kkt_conditions() {
    for seed in 1..6u64 {
        let mut d = data(seed);
        let mut fast = qp(&d, true);
        let first = fast.solve();
        assert_eq!(
            first.status,
            QpStatus::Solved,
            "seed {seed}: the first solve is the interior point's"
        );
        assert!(
            kkt_error(&d, &first) < 1e-7,
            "seed {seed}: {}",
            kkt_error(&d, &first)
        );
        // A nearby QP (as in the next SQP iteration): same active set, new data.
        for v in d.g.iter_mut() {
            *v *= 1.01;
        }
        d.hess[0].2 += 0.05;
        load(&mut fast, &d);
        let second = fast.solve();
        assert_eq!(second.status, QpStatus::ActiveSet, "seed {seed}");
        assert_eq!(second.iterations, 0);
        let reference = clarabel(&d).solve();
        assert_eq!(reference.status, QpStatus::Solved);
        let dd = second
            .d
            .iter()
            .zip(&reference.d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(dd < 1e-7, "seed {seed}: steps differ by {dd}");
        let e = kkt_error(&d, &second);
        assert!(e < 1e-9, "seed {seed}: KKT error {e}");
        // The cone row is active and dependent with the three bounds: its multiplier must
        // not take the wrong sign (lower side: lambda <= 0).
        assert!(
            second.lambda[5] <= 1e-12,
            "seed {seed}: {}",
            second.lambda[5]
        );
        assert_eq!(fast.active_set_solves(), 1);
    }
}

#[test]
fn a_changed_active_set_is_repaired_or_handed_to_the_interior_point() {
    let mut d = data(7);
    let mut fast = qp(&d, true);
    assert_eq!(fast.solve().status, QpStatus::Solved);
    // Reverse the gradient: the previous active rows are now wrong.
    for v in d.g.iter_mut() {
        *v = -*v;
    }
    load(&mut fast, &d);
    let s = fast.solve();
    assert_ne!(s.status, QpStatus::Failed);
    let reference = clarabel(&d).solve();
    let dd =
        s.d.iter()
            .zip(&reference.d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(dd < 1e-7, "steps differ by {dd} ({:?})", s.status);
    assert!(kkt_error(&d, &s) < 1e-7);
}

/// Largest violation of the KKT conditions of the elastic QP: a row beyond its bounds must
/// carry the multiplier `rho` of its slack on that side (`+rho` above `cu`, `-rho` below `cl`),
/// and the elastic sum must be the rows' total violation.
fn elastic_kkt_error(d: &Data, s: &QpSolution) -> f64 {
    elastic_kkt_error_within(d, s, 1e-9)
}

/// [`elastic_kkt_error`] counting a row as beyond its bounds only when it is by more than
/// `beyond` (an interior-point solution meets its rows to its tolerance, not exactly).
fn elastic_kkt_error_within(d: &Data, s: &QpSolution, beyond: f64) -> f64 {
    let (mut err, jd) = stationarity_and_rows(d, s);
    let mut total = 0.0;
    for i in 0..d.m {
        let (l, below, above) = (s.lambda[i], d.cl[i] - jd[i], jd[i] - d.cu[i]);
        err = err.max(l.abs() - d.rho);
        if above > beyond {
            err = err.max((l - d.rho).abs());
        }
        if below > beyond {
            err = err.max((l + d.rho).abs());
        }
        total += above.max(0.0) + below.max(0.0);
    }
    err.max((total - s.elastic).abs())
}

#[test]
fn active_elastic_slacks_are_solved_by_the_shortcut() {
    // x_8 + x_9 = 5 against x_8, x_9 <= 0.1: only the elastic slacks make the QP feasible.
    let mut d = data(3);
    d.cl[4] = 5.0;
    d.cu[4] = 5.0;
    d.xu[8] = 0.1;
    d.rho = 1.0;
    let mut q = qp(&d, true);
    let s1 = q.solve();
    assert_eq!(s1.status, QpStatus::Solved);
    assert!(s1.elastic > 1.0, "elastic {}", s1.elastic);
    assert!(
        elastic_kkt_error(&d, &s1) < 1e-7,
        "{}",
        elastic_kkt_error(&d, &s1)
    );
    // The next QP: new gradient, the same row elastic. One KKT solve with the row's
    // multiplier fixed at -rho (it is below its target).
    for v in d.g.iter_mut() {
        *v *= 1.02;
    }
    load(&mut q, &d);
    let s2 = q.solve();
    assert_eq!(s2.status, QpStatus::ActiveSet);
    assert_eq!(q.active_set_solves(), 1);
    assert!(
        (s2.lambda[4] + d.rho).abs() < 1e-12,
        "lambda {}",
        s2.lambda[4]
    );
    let e = elastic_kkt_error(&d, &s2);
    assert!(e < 1e-9, "KKT error {e}");
    let reference = clarabel(&d).solve();
    let dd =
        s2.d.iter()
            .zip(&reference.d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(dd < 1e-7, "steps differ by {dd}");
    assert!((s2.elastic - reference.elastic).abs() < 1e-7);
    // A penalty above the row's multiplier makes it feasible again: the shortcut must not
    // keep it elastic (its multiplier would exceed what the row needs).
    d.cl[4] = 0.1;
    d.cu[4] = 0.1;
    d.rho = 1e3;
    load(&mut q, &d);
    let s3 = q.solve();
    assert!(
        s3.elastic < 1e-9,
        "elastic {} ({:?})",
        s3.elastic,
        s3.status
    );
    assert!(kkt_error(&d, &s3) < 1e-7, "{}", kkt_error(&d, &s3));
}

#[test]
fn a_held_row_whose_multiplier_passes_the_penalty_turns_elastic() {
    // x_5 + x_6 <= 0.3 is held with a multiplier pushed up by the gradient; a penalty
    // below that multiplier makes the row elastic (above its upper side, lambda = +rho).
    let mut d = data(2);
    let mut q = qp(&d, true);
    let s1 = q.solve();
    assert_eq!(s1.status, QpStatus::Solved);
    let lam = s1.lambda[2];
    assert!(lam > 1.0, "row 2 held at its upper side with lambda {lam}");
    d.rho = 0.5 * lam;
    load(&mut q, &d);
    let s2 = q.solve();
    let reference = clarabel(&d).solve();
    assert_eq!(s2.status, QpStatus::ActiveSet);
    assert!(
        (s2.lambda[2] - d.rho).abs() < 1e-12,
        "lambda {}",
        s2.lambda[2]
    );
    assert!(s2.elastic > 1e-3 && (s2.elastic - reference.elastic).abs() < 1e-7);
    let e = elastic_kkt_error(&d, &s2);
    assert!(e < 1e-9, "KKT error {e}");
    let dd =
        s2.d.iter()
            .zip(&reference.d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    assert!(dd < 1e-7, "steps differ by {dd}");
    // And back: with the penalty above the multiplier again the row is held at its side.
    d.rho = 2.0 * lam;
    load(&mut q, &d);
    let s3 = q.solve();
    assert_eq!(
        s3.status,
        QpStatus::ActiveSet,
        "the elastic row is held again"
    );
    assert!(s3.elastic < 1e-12, "elastic {}", s3.elastic);
    assert!(
        (s3.lambda[2] - lam).abs() < 1e-6 * lam,
        "lambda {} vs {lam}",
        s3.lambda[2]
    );
    assert!(kkt_error(&d, &s3) < 1e-9, "{}", kkt_error(&d, &s3));
}

#[test]
fn large_hessian_entries_do_not_defeat_the_shortcut() {
    // A J'J-like term 1e8 (e0 - e1)(e0 - e1)': K x cancels 1e8-sized products to O(1), so
    // its rounding floor (~1e-8) is far above 1e-13 of the right-hand side; the refinement
    // must judge each row against |K| |x|.
    for seed in 1..4u64 {
        let mut d = data(seed);
        let big = 1e8;
        for t in d.hess.iter_mut() {
            match (t.0, t.1) {
                (0, 0) | (1, 1) => t.2 += big,
                (1, 0) => t.2 -= big,
                _ => {}
            }
        }
        let mut q = qp(&d, true);
        assert_ne!(q.solve().status, QpStatus::Failed);
        for v in d.g.iter_mut() {
            *v *= 1.01;
        }
        load(&mut q, &d);
        let s = q.solve();
        assert_eq!(s.status, QpStatus::ActiveSet, "seed {seed}");
        let e = kkt_error(&d, &s);
        assert!(e < 1e-6, "seed {seed}: KKT error {e}");
        // Rows of moderate entries are still solved to the rounding level.
        let mut jd = d.c.clone();
        for &(i, j, v) in &d.jac {
            jd[i] += v * s.d[j];
        }
        for i in 0..2 {
            assert!(jd[i].abs() < 1e-12, "seed {seed}: row {i} at {}", jd[i]);
        }
    }
}

/// The active set a warm start suggests (the signs of an earlier solution's multipliers, the
/// bounds it holds) lets the very first solve go to the shortcut, with Clarabel's step; a
/// guess of nothing held is repaired by the shortcut's rounds or handed to Clarabel, never
/// returned wrong.
#[test]
fn a_seeded_active_set_solves_the_first_qp() {
    let sign = |v: f64| {
        if v < -1e-8 {
            Some(-1)
        } else if v > 1e-8 {
            Some(1)
        } else {
            None
        }
    };
    for seed in 1..6u64 {
        let d = data(seed);
        let reference = clarabel(&d).solve();
        assert_eq!(reference.status, QpStatus::Solved, "seed {seed}");
        let rows: Vec<Option<i8>> = reference.lambda.iter().map(|&l| sign(l)).collect();
        let bounds: Vec<Option<i8>> = reference.mu.iter().map(|&m| sign(m)).collect();
        let none = (vec![None; d.m], vec![None; d.n]);
        for (guess, exact) in [((rows, bounds), true), (none, false)] {
            let mut fast = qp(&d, true);
            fast.seed_active_set(&guess.0, &guess.1);
            let s = fast.solve();
            if exact {
                assert_eq!(s.status, QpStatus::ActiveSet, "seed {seed}");
                assert_eq!(fast.active_set_solves(), 1);
            }
            assert_ne!(s.status, QpStatus::Failed, "seed {seed}");
            let dd =
                s.d.iter()
                    .zip(&reference.d)
                    .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            assert!(dd < 1e-7, "seed {seed} exact {exact}: steps differ by {dd}");
            let e = kkt_error(&d, &s);
            assert!(e < 1e-7, "seed {seed} exact {exact}: KKT error {e}");
        }
    }
}

/// The reduced interior point against Clarabel on the same QPs: plain, with elastic rows
/// (an infeasible equality against bounds, a penalty below a held row's multiplier), with the
/// steering's large penalty, and with a gradient and constraint values that push rows to their
/// sides. The solver's answer (the reduced method's, or Clarabel's where it hands a QP over)
/// must be Clarabel's step and satisfy the elastic QP's KKT conditions; the reduced method
/// must solve most of the QPs itself, each in fewer iterations than its limit.
#[test]
fn the_reduced_interior_point_matches_clarabel() {
    let mut cases: Vec<(String, Data)> = Vec::new();
    for seed in 1..9u64 {
        cases.push((format!("seed {seed}"), data(seed)));
        let mut d = data(seed);
        d.cl[4] = 5.0;
        d.cu[4] = 5.0;
        d.xu[8] = 0.1;
        d.rho = 1.0;
        cases.push((format!("seed {seed} elastic"), d));
        let mut d = data(seed);
        d.rho = 1e8;
        cases.push((format!("seed {seed} rho 1e8"), d));
        let mut d = data(seed);
        d.g.iter_mut().for_each(|v| *v *= -10.0);
        d.c.iter_mut()
            .enumerate()
            .for_each(|(i, c)| *c = 0.05 * i as f64);
        cases.push((format!("seed {seed} pushed"), d));
    }
    let mut by_reduced = 0;
    for (name, d) in &cases {
        let mut q = qp_with(d, false, QpMethod::Reduced);
        let ours = q.solve();
        let handed_over = q.solver.stats().fallbacks;
        let reference = clarabel(d).solve();
        assert!(
            matches!(ours.status, QpStatus::Solved | QpStatus::AlmostSolved),
            "{name}"
        );
        assert_eq!(reference.status, QpStatus::Solved, "{name}");
        if handed_over == 0 {
            by_reduced += 1;
            assert!(
                ours.iterations < 60,
                "{name}: {} iterations",
                ours.iterations
            );
        }
        let dd = ours
            .d
            .iter()
            .zip(&reference.d)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(dd < 1e-6, "{name}: steps differ by {dd}");
        let scale = 1.0 + d.rho.min(1e4);
        let e = elastic_kkt_error_within(d, &ours, 1e-7);
        assert!(e < 1e-6 * scale, "{name}: KKT error {e}");
        assert!((ours.elastic - reference.elastic).abs() < 1e-6, "{name}");
    }
    assert!(
        4 * by_reduced >= 3 * cases.len(),
        "the reduced method solved {by_reduced} of {} QPs itself",
        cases.len()
    );
}
