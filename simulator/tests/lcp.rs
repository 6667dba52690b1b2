//! Tests of Lemke's method (`simulator::lcp`). Every check recomputes `w = M z + q`, `min z`,
//! `min w` and `z'w` here, independently of the solver's own residuals, and compares against
//! solutions worked out by hand or found by enumerating all complementary bases.

use nalgebra::{dmatrix, dvector, DMatrix, DVector};
use simulator::lcp::*;

fn solver() -> LemkeSolver {
    LemkeSolver::new(LemkeSettings::default())
}

fn prob(m: DMatrix<f64>, q: DVector<f64>) -> LcpProblem {
    LcpProblem::new(m, q).unwrap()
}

fn close(a: &DVector<f64>, b: &DVector<f64>, tol: f64) -> bool {
    a.len() == b.len() && (a - b).amax() <= tol * (1.0 + b.amax())
}

// ---------------------------------------------------------------- hand-checkable problems

#[test]
fn q_nonnegative_gives_zero_without_pivots() {
    let p = prob(dmatrix![1.0, -3.0; 2.0, 0.0], dvector![0.0, 2.0]);
    let s = solver().solve(&p).unwrap();
    assert_eq!(s.status, LcpStatus::Solved);
    assert_eq!(s.pivots, 0);
    assert_eq!(s.z, dvector![0.0, 0.0]);
    assert_eq!(s.w, dvector![0.0, 2.0]);
    assert_solves(&p, &s, 1e-12);
}

#[test]
fn empty_problem_is_solved() {
    let p = prob(DMatrix::zeros(0, 0), DVector::zeros(0));
    let s = solver().solve(&p).unwrap();
    assert_eq!(s.status, LcpStatus::Solved);
    assert_eq!((s.z.len(), s.pivots), (0, 0));
}

#[test]
fn one_by_one_by_hand() {
    // 2 z - 4 = w, z w = 0: z = 2, w = 0. Pivots: z0 enters, then z replaces z0.
    let p = prob(dmatrix![2.0], dvector![-4.0]);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!((s.z[0] - 2.0).abs() < 1e-14 && s.w[0] == 0.0);
    assert_eq!(s.pivots, 2);
    assert_eq!(s.basis, vec![true]);
    // 0.5 z - 1: z = 2.
    let p = prob(dmatrix![0.5], dvector![-1.0]);
    let s = solver().solve(&p).unwrap();
    assert!((s.z[0] - 2.0).abs() < 1e-14);
    // 3 z + 5: z = 0, w = 5.
    let p = prob(dmatrix![3.0], dvector![5.0]);
    let s = solver().solve(&p).unwrap();
    assert_eq!((s.z[0], s.w[0], s.pivots), (0.0, 5.0, 0));
}

#[test]
fn one_by_one_infeasible_ends_in_ray() {
    // w = -z - 1 < 0 and w = 0 z - 1 < 0 for every z >= 0: no solution.
    for (m, q) in [(-1.0, -1.0), (0.0, -1.0), (-2.0, -0.5)] {
        let p = prob(dmatrix![m], dvector![q]);
        let s = solver().solve(&p).unwrap();
        assert_eq!(s.status, LcpStatus::RayTermination, "M = [{m}], q = [{q}]");
        assert!(s.artificial > 0.0);
        assert!(enumerate_solutions(&p, 1e-9).is_empty());
    }
}

#[test]
fn two_by_two_by_hand() {
    let m = dmatrix![2.0, 1.0; 1.0, 2.0];
    // Both active: 2 z1 + z2 = 5, z1 + 2 z2 = 6 -> z = (4/3, 7/3), w = 0.
    let p = prob(m.clone(), dvector![-5.0, -6.0]);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!(close(&s.z, &dvector![4.0 / 3.0, 7.0 / 3.0], 1e-14));
    assert_eq!(s.basis, vec![true, true]);
    // Only z1: 2 z1 - 1 = 0 -> z1 = 1/2, w2 = 1/2 + 3 = 7/2.
    let p = prob(m, dvector![-1.0, 3.0]);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!(close(&s.z, &dvector![0.5, 0.0], 1e-14));
    assert!(close(&s.w, &dvector![0.0, 3.5], 1e-14));
    // Triangular P-matrix: w2 = z2 - 1 -> z2 = 1; w1 = z1 + 2 - 3 -> z1 = 1.
    let p = prob(dmatrix![1.0, 2.0; 0.0, 1.0], dvector![-3.0, -1.0]);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!(close(&s.z, &dvector![1.0, 1.0], 1e-14));
    // PSD, singular: w1 = z1 - z2 - 1, w2 = -z1 + z2 + 2; the only solution is z = (1, 0).
    let p = prob(dmatrix![1.0, -1.0; -1.0, 1.0], dvector![-1.0, 2.0]);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!(close(&s.z, &dvector![1.0, 0.0], 1e-14));
    assert!(close(&s.w, &dvector![0.0, 1.0], 1e-14));
}

// ---------------------------------------------------------------- matrix classes

/// Unique-solution classes: Lemke's z must equal the single enumerated solution.
fn check_unique(p: &LcpProblem, s: &LcpSolution, what: &str) {
    assert_solves(p, s, 1e-9);
    let sols = enumerate_solutions(p, 1e-9);
    assert_eq!(
        sols.len(),
        1,
        "{what}: enumeration found {} solutions: {:?} for {:?}",
        sols.len(),
        sols,
        p
    );
    assert!(
        close(&s.z, &sols[0], 1e-8),
        "{what}: z = {} but the solution is {}",
        s.z,
        sols[0]
    );
}

#[test]
fn symmetric_positive_definite_matches_enumeration() {
    let mut rng = Rng(11);
    let mut sv = solver();
    for n in 1..=8 {
        for _ in 0..6 {
            let p = prob(random_spd(&mut rng, n), rng.vector(n, -1.0, 1.0));
            let s = sv.solve(&p).unwrap();
            check_unique(&p, &s, &format!("SPD n={n}"));
        }
    }
}

#[test]
fn p_matrices_match_enumeration() {
    let mut rng = Rng(12);
    let mut sv = solver();
    for n in 2..=8 {
        for k in 0..6 {
            let m = match k % 3 {
                // Nonsymmetric positive definite: SPD + skew.
                0 => random_spd(&mut rng, n) + random_skew(&mut rng, n) * 2.0,
                // Strictly row diagonally dominant with positive diagonal.
                1 => {
                    let mut m = rng.matrix(n, n, -1.0, 1.0);
                    for i in 0..n {
                        let off: f64 = (0..n).filter(|&j| j != i).map(|j| m[(i, j)].abs()).sum();
                        m[(i, i)] = off + rng.range(0.1, 1.0);
                    }
                    m
                }
                // Upper triangular with positive diagonal and large off-diagonal entries.
                _ => DMatrix::from_fn(n, n, |i, j| {
                    if i == j {
                        rng.range(0.5, 2.0)
                    } else if j > i {
                        rng.range(-3.0, 3.0)
                    } else {
                        0.0
                    }
                }),
            };
            let p = prob(m, rng.vector(n, -2.0, 1.0));
            let s = sv.solve(&p).unwrap();
            check_unique(&p, &s, &format!("P-matrix kind {k} n={n}"));
        }
    }
}

#[test]
fn covering_vector_is_configurable() {
    let mut rng = Rng(13);
    for n in [3, 6, 8] {
        let p = prob(random_spd(&mut rng, n), rng.vector(n, -1.0, 0.5));
        let cold = solver().solve(&p).unwrap();
        let d: Vec<f64> = (0..n).map(|_| rng.range(0.1, 5.0)).collect();
        let mut sv = LemkeSolver::new(LemkeSettings {
            covering_vector: Some(d),
            ..Default::default()
        });
        let s = sv.solve(&p).unwrap();
        assert_solves(&p, &s, 1e-9);
        assert!(close(&s.z, &cold.z, 1e-9));
    }
    // With d = e_1-heavy covering the first pivot changes: q = (-1, -1), d = (1, 4) makes
    // row 0 (ratio 1 vs 1/4) leave first, unlike the all-ones tie.
    let p = prob(dmatrix![1.0, 0.0; 0.0, 1.0], dvector![-1.0, -1.0]);
    let mut sv = LemkeSolver::new(LemkeSettings {
        covering_vector: Some(vec![1.0, 4.0]),
        ..Default::default()
    });
    let s = sv.solve(&p).unwrap();
    assert_eq!(s.degenerate_pivots, 0);
    assert!(close(&s.z, &dvector![1.0, 1.0], 1e-14));
}

#[test]
fn positive_semidefinite_and_copositive_plus_agree_with_enumeration() {
    // For copositive-plus M (PSD, PSD + skew), Lemke solves the LCP iff it has a solution.
    let mut rng = Rng(14);
    let mut sv = solver();
    let (mut solved, mut rays) = (0, 0);
    for n in 2..=7 {
        for k in 0..12 {
            let r = 1 + rng.below(n);
            let m = match k % 3 {
                0 => random_psd(&mut rng, n, r),
                1 => random_psd(&mut rng, n, r) + random_skew(&mut rng, n),
                _ => random_skew(&mut rng, n),
            };
            let q = rng.vector(n, -1.0, 1.0);
            let p = prob(m, q);
            let s = sv.solve(&p).unwrap();
            let sols = enumerate_solutions(&p, 1e-9);
            if sols.is_empty() {
                assert_eq!(s.status, LcpStatus::RayTermination, "kind {k} n={n}");
                rays += 1;
            } else {
                assert_solves(&p, &s, 1e-9);
                assert!(sols.iter().any(|z| close(&s.z, z, 1e-7)), "kind {k} n={n}");
                solved += 1;
            }
        }
    }
    assert!(
        solved > 10 && rays > 5,
        "solved {solved}, rays {rays}: both outcomes exercised"
    );
}

#[test]
fn positive_semidefinite_with_planted_solution() {
    let mut rng = Rng(15);
    let mut sv = solver();
    for n in [4, 8, 12, 20] {
        let m = random_psd(&mut rng, n, n / 2);
        // Planted complementary pair (z*, w*): q = w* - M z*.
        let mut zs = DVector::zeros(n);
        let mut ws = DVector::zeros(n);
        for i in 0..n {
            if rng.uniform() < 0.5 {
                zs[i] = rng.range(0.1, 2.0);
            } else {
                ws[i] = rng.range(0.1, 2.0);
            }
        }
        let q = &ws - &m * &zs;
        let p = prob(m, q);
        let s = sv.solve(&p).unwrap();
        assert_solves(&p, &s, 1e-9);
        // For symmetric PSD M, M z is the same at every solution.
        assert!(close(&(p.m() * &s.z), &(p.m() * &zs), 1e-7));
    }
}

#[test]
fn strictly_copositive_not_psd_always_solved() {
    // Positive matrices are strictly copositive (hence copositive-plus and Q-matrices): every
    // q has a solution. Many of these are not PSD.
    let mut rng = Rng(16);
    let mut sv = solver();
    let mut not_psd = 0;
    for n in 2..=7 {
        for _ in 0..8 {
            let m = rng.matrix(n, n, 0.05, 2.0);
            let sym = (&m + m.transpose()) * 0.5;
            if sym.symmetric_eigenvalues().min() < 0.0 {
                not_psd += 1;
            }
            let p = prob(m, rng.vector(n, -1.0, 1.0));
            let s = sv.solve(&p).unwrap();
            assert_solves(&p, &s, 1e-9);
            let sols = enumerate_solutions(&p, 1e-9);
            assert!(sols.iter().any(|z| close(&s.z, z, 1e-7)));
        }
    }
    assert!(not_psd > 10);
}

#[test]
fn infeasible_copositive_plus_ends_in_ray() {
    let cases = [
        // Skew: w2 = -z1 - 1 < 0.
        (dmatrix![0.0, 1.0; -1.0, 0.0], dvector![-1.0, -1.0]),
        // PSD: w1 + w2 = -2 < 0.
        (dmatrix![1.0, -1.0; -1.0, 1.0], dvector![-1.0, -1.0]),
        // Zero matrix with a negative q entry.
        (DMatrix::zeros(2, 2), dvector![-1.0, 2.0]),
        // PSD 3x3 (rank 1, v = (1, -1, 0)), w1 + w2 = -2 + 0.
        (
            dmatrix![1.0, -1.0, 0.0; -1.0, 1.0, 0.0; 0.0, 0.0, 0.0],
            dvector![-1.0, -1.0, 0.0],
        ),
        // PSD + skew 3x3: w3 = -z1 - 0.5 < 0.
        (
            dmatrix![1.0, 0.0, 1.0; 0.0, 1.0, 0.0; -1.0, 0.0, 0.0],
            dvector![1.0, -1.0, -0.5],
        ),
    ];
    for (m, q) in cases {
        let p = prob(m, q);
        let s = solver().solve(&p).unwrap();
        assert_eq!(s.status, LcpStatus::RayTermination, "{:?}", p);
        assert!(s.artificial > 0.0);
        assert!(enumerate_solutions(&p, 1e-9).is_empty());
    }
}

// ---------------------------------------------------------------- degeneracy

/// Plain Lemke on a dense tableau: min-ratio test, ties broken by the first row index.
/// Returns (outcome, pivots) with outcome "solved", "ray", "cycle" or "limit".
fn naive_lemke(m: &DMatrix<f64>, q: &DVector<f64>, limit: usize) -> (&'static str, usize) {
    let n = q.len();
    // Columns: w 0..n, z n..2n, z0 2n, rhs 2n+1.
    let mut t = DMatrix::zeros(n, 2 * n + 2);
    for i in 0..n {
        t[(i, i)] = 1.0;
        for j in 0..n {
            t[(i, n + j)] = -m[(i, j)];
        }
        t[(i, 2 * n)] = -1.0;
        t[(i, 2 * n + 1)] = q[i];
    }
    let mut basic: Vec<usize> = (0..n).collect();
    let mut seen: Vec<Vec<usize>> = Vec::new();
    if q.iter().all(|&v| v >= 0.0) {
        return ("solved", 0);
    }
    // first pivot: most negative q, first index on ties
    let mut r = 0;
    for i in 0..n {
        if q[i] < q[r] - 1e-12 {
            r = i;
        }
    }
    let mut entering = 2 * n;
    let mut pivots = 0;
    loop {
        // pivot on (r, entering)
        let piv = t[(r, entering)];
        for c in 0..2 * n + 2 {
            t[(r, c)] /= piv;
        }
        for i in 0..n {
            if i != r {
                let f = t[(i, entering)];
                if f != 0.0 {
                    for c in 0..2 * n + 2 {
                        let v = t[(r, c)];
                        t[(i, c)] -= f * v;
                    }
                }
            }
        }
        let leaving = basic[r];
        basic[r] = entering;
        pivots += 1;
        if leaving == 2 * n {
            return ("solved", pivots);
        }
        let mut key = basic.clone();
        key.sort();
        if seen.contains(&key) {
            return ("cycle", pivots);
        }
        seen.push(key);
        if pivots >= limit {
            return ("limit", pivots);
        }
        entering = if leaving < n {
            leaving + n
        } else {
            leaving - n
        };
        // ratio test on column entering: rows with t[(i,entering)] < 0 (x_B = rhs - t col * s)
        let mut best: Option<(usize, f64)> = None;
        for i in 0..n {
            let a = t[(i, entering)];
            if a > 1e-12 {
                let ratio = t[(i, 2 * n + 1)].max(0.0) / a;
                if best.is_none_or(|(_, b)| ratio < b - 1e-12) {
                    best = Some((i, ratio));
                }
            }
        }
        match best {
            None => return ("ray", pivots),
            Some((i, _)) => r = i,
        }
        // the pivot element in tableau form is t[(r, entering)] (negative); fine
    }
}

#[test]
fn degenerate_problems_that_cycle_without_the_lexicographic_rule() {
    // Found by a search with `naive_lemke`: with first-index tie breaking Lemke revisits a
    // basis (a cycle, so it never terminates); the lexicographic rule solves both.
    let cases = [
        (
            dmatrix![1.0, 2.0, -2.0; -2.0, 1.0, 1.0; 2.0, 0.0, -1.0],
            dvector![-1.0, -1.0, -1.0],
        ),
        (
            dmatrix![
                1.0, 1.0, -2.0, 2.0;
                2.0, 0.0, -2.0, 2.0;
                2.0, 0.0, -1.0, 1.0;
                -2.0, -2.0, -2.0, 0.0
            ],
            dvector![0.0, 0.0, -1.0, 1.0],
        ),
    ];
    for (m, q) in cases {
        let (outcome, _) = naive_lemke(&m, &q, 1000);
        assert_eq!(outcome, "cycle");
        let p = prob(m, q);
        let s = solver().solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        assert!(s.degenerate_pivots > 0, "ties were present and resolved");
        assert!(enumerate_solutions(&p, 1e-9)
            .iter()
            .any(|z| close(&s.z, z, 1e-9)));
    }
}

#[test]
fn degenerate_integer_problems_agree_with_enumeration() {
    // Small integer data makes exact ties common; the lexicographic rule must still end at a
    // solution whenever one exists (P-matrices: always, and it is unique; copositive-plus:
    // exactly when enumeration finds one).
    let mut rng = Rng(26);
    let mut sv = solver();
    let (mut ties, mut rays) = (0, 0);
    for trial in 0..400 {
        let n = 2 + rng.below(5);
        let q = DVector::from_fn(n, |_, _| [-2.0, -1.0, -1.0, 0.0, 1.0][rng.below(5)]);
        let m = if trial % 2 == 0 {
            // Integer, strictly diagonally dominant with positive diagonal: a P-matrix.
            let mut m = DMatrix::from_fn(n, n, |_, _| (rng.below(5) as f64) - 2.0);
            for i in 0..n {
                let off: f64 = (0..n).filter(|&j| j != i).map(|j| m[(i, j)].abs()).sum();
                m[(i, i)] = off + 1.0;
            }
            m
        } else {
            // Integer PSD (rank <= 2) plus integer skew: copositive-plus.
            let b = DMatrix::from_fn(n, 2, |_, _| (rng.below(3) as f64) - 1.0);
            let k = DMatrix::from_fn(n, n, |i, j| {
                if i < j {
                    (rng.below(3) as f64) - 1.0
                } else {
                    0.0
                }
            });
            &b * b.transpose() + &k - k.transpose()
        };
        let p = prob(m, q);
        let s = sv.solve(&p).unwrap();
        ties += s.degenerate_pivots;
        let sols = enumerate_solutions(&p, 1e-9);
        if trial % 2 == 0 {
            check_unique(&p, &s, &format!("integer P-matrix, trial {trial}"));
        } else if sols.is_empty() {
            assert_eq!(s.status, LcpStatus::RayTermination, "trial {trial}: {p:?}");
            rays += 1;
        } else {
            assert_solves(&p, &s, 1e-12);
        }
    }
    assert!(ties > 100 && rays > 10, "ties {ties}, rays {rays}");
}

#[test]
fn degenerate_zeros_and_repeated_rows() {
    // q with zeros (the solution is degenerate: z_i = w_i = 0).
    let mut rng = Rng(17);
    let mut sv = solver();
    for n in [3, 5, 8] {
        let m = random_spd(&mut rng, n);
        let q = DVector::from_fn(n, |i, _| if i % 2 == 0 { 0.0 } else { -1.0 });
        let p = prob(m, q);
        check_unique(&p, &sv.solve(&p).unwrap(), "zeros in q");
    }
    // Repeated rows and columns (a duplicated variable): M singular PSD, q = -1:
    // z = (1/3, 0, 1/3) solves it; every minimum-ratio test ties.
    let p = prob(
        dmatrix![2.0, 2.0, 1.0; 2.0, 2.0, 1.0; 1.0, 1.0, 2.0],
        dvector![-1.0, -1.0, -1.0],
    );
    let s = sv.solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert!(s.degenerate_pivots > 0);
    assert!(close(&(p.m() * &s.z), &dvector![1.0, 1.0, 1.0], 1e-12));
    // Identical rows in a P-matrix-like block with equal q entries.
    let p = prob(
        dmatrix![1.0, 0.0, 0.0; 0.0, 1.0, 0.0; 1.0, 1.0, 1.0],
        dvector![-1.0, -1.0, -1.0],
    );
    let s = sv.solve(&p).unwrap();
    check_unique(&p, &s, "equal q");
}

#[test]
fn murty_exponential_family() {
    // Murty's lower triangular matrix (1 on the diagonal, 2 below) with Murty's
    // nondegenerate q_i = -(2^n + 2^(n-1) + ... + 2^(n-i)) (0-based i): Lemke's method with
    // d = e needs 2^n pivots, counting the first one where z0 enters (2^n - 1 complementary
    // pivots). The plain tableau implementation in this file (`naive_lemke`, no ties here)
    // takes exactly the same number. The unique solution is z = 2^n e_1: w_0 = z_0 - 2^n, and
    // for i > 0, w_i = z_i + 2 z_0 + q_i = z_i + 2^(n-i) > 0.
    let mut sv = solver();
    for n in 6..=10 {
        let m = murty_lower(n);
        let q = DVector::from_fn(n, |i, _| {
            -(0..=i).map(|k| 2f64.powi((n - k) as i32)).sum::<f64>()
        });
        let p = prob(m.clone(), q.clone());
        let s = sv.solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        let mut z = DVector::zeros(n);
        z[0] = 2f64.powi(n as i32);
        assert!(close(&s.z, &z, 1e-12));
        assert_eq!(s.pivots, 1 << n, "n = {n}");
        assert_eq!(s.degenerate_pivots, 0);
        assert_eq!(naive_lemke(&m, &q, 1 << 12), ("solved", 1 << n));
        // q = -e: every ratio test ties, the lexicographic rule still takes 2^n pivots and
        // reaches z = e_1 (w_0 = z_0 - 1, w_i = z_i + 2 z_0 - 1).
        let p = prob(m, DVector::from_element(n, -1.0));
        let s = sv.solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        let mut e1 = DVector::zeros(n);
        e1[0] = 1.0;
        assert!(close(&s.z, &e1, 1e-12));
        assert_eq!(s.pivots, 1 << n, "n = {n}");
        assert!(s.degenerate_pivots > (1 << n) / 2);
        // The upper triangular variant with q = -e is easy: z = e_n in 2 pivots.
        let p = prob(murty_upper(n), DVector::from_element(n, -1.0));
        let s = sv.solve(&p).unwrap();
        let mut en = DVector::zeros(n);
        en[n - 1] = 1.0;
        assert!(close(&s.z, &en, 1e-12));
        assert_eq!(s.pivots, 2);
    }
}

#[test]
fn pivot_limit_is_respected() {
    let p = prob(murty_lower(8), DVector::from_element(8, -1.0));
    let mut sv = LemkeSolver::new(LemkeSettings {
        max_pivots: 100,
        ..Default::default()
    });
    let s = sv.solve(&p).unwrap();
    assert_eq!(s.status, LcpStatus::PivotLimit);
    assert_eq!(s.pivots, 100);
    let s0 = LemkeSolver::new(LemkeSettings {
        max_pivots: 0,
        ..Default::default()
    })
    .solve(&p)
    .unwrap();
    assert_eq!((s0.status, s0.pivots), (LcpStatus::PivotLimit, 0));
    assert!(s.artificial > 0.0);
    // The reported point is the almost-complementary one: w = M z + q + d z0.
    let w = p.m() * &s.z + p.q() + DVector::from_element(8, s.artificial);
    assert!((w - &s.w).amax() < 1e-12);
}

#[test]
fn badly_scaled_problems() {
    let mut rng = Rng(18);
    let mut sv = solver();
    for scale in [1e-8, 1e-4, 1e4, 1e8] {
        for n in [4, 8] {
            let m = random_spd(&mut rng, n) * scale;
            let p = prob(m, rng.vector(n, -1.0, 1.0) * scale);
            check_unique(&p, &sv.solve(&p).unwrap(), &format!("scale {scale}"));
        }
    }
}

#[test]
fn long_runs_refactor_and_stay_accurate() {
    // 1024 pivots with a refactor period of 32: many refactorisations, solution still exact.
    let p = prob(murty_lower(10), DVector::from_element(10, -1.0));
    let s = solver().solve(&p).unwrap();
    assert!(s.refactorizations >= 1024 / 32);
    assert_solves(&p, &s, 1e-12);
    // Same with a refactor period of 1 (refactor at every pivot) and of 1000.
    for period in [1, 1000] {
        let mut sv = LemkeSolver::new(LemkeSettings {
            refactor_period: period,
            ..Default::default()
        });
        let t = sv.solve(&p).unwrap();
        assert_eq!((t.status, t.pivots), (s.status, s.pivots));
        assert!(close(&t.z, &s.z, 1e-12));
    }
    // A larger nonsymmetric P-matrix (n = 40) solved with several pivots.
    let mut rng = Rng(19);
    let m = random_spd(&mut rng, 40) + random_skew(&mut rng, 40);
    let p = prob(m, rng.vector(40, -1.0, 0.2));
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-9);
    assert!(s.pivots > 10);
}

#[test]
fn impossible_accuracy_demand_is_a_numerical_failure_not_a_wrong_answer() {
    // refactor_tolerance = 0 cannot be met in floating point once the basis is not trivial:
    // the solver refactors, still misses it, and reports NumericalFailure (no panic).
    let mut rng = Rng(25);
    let p = prob(
        random_spd(&mut rng, 6) + random_skew(&mut rng, 6),
        rng.vector(6, -1.0, -0.1),
    );
    let mut sv = LemkeSolver::new(LemkeSettings {
        refactor_tolerance: 0.0,
        ..Default::default()
    });
    let s = sv.solve(&p).unwrap();
    assert_eq!(s.status, LcpStatus::NumericalFailure);
    assert!(s.refactorizations >= 2);
    // The same problem with the default settings is solved.
    assert_solves(&p, &solver().solve(&p).unwrap(), 1e-9);
}

#[test]
fn status_names() {
    let names: Vec<String> = [
        LcpStatus::Solved,
        LcpStatus::RayTermination,
        LcpStatus::PivotLimit,
        LcpStatus::NumericalFailure,
    ]
    .iter()
    .map(|s| {
        assert_eq!(serde_json::to_value(s).unwrap(), s.as_str());
        s.to_string()
    })
    .collect();
    assert_eq!(
        names,
        [
            "solved",
            "ray_termination",
            "pivot_limit",
            "numerical_failure"
        ]
    );
}

// ---------------------------------------------------------------- contact LCPs

const G: f64 = 9.81;

/// Post-step velocity of the point mass from the LCP impulses.
fn point_mass_velocity(
    m: f64,
    g: f64,
    h: f64,
    fx: f64,
    vx: f64,
    vy: f64,
    z: &DVector<f64>,
) -> (f64, f64) {
    (
        vx + (h * fx + z[1] - z[2]) / m,
        vy + (-h * m * g + z[0]) / m,
    )
}

#[test]
fn resting_block_has_normal_impulse_mgh_and_no_friction() {
    for (m, h, mu) in [(1.0, 0.01, 0.5), (3.0, 0.001, 0.8), (0.2, 0.02, 0.1)] {
        let p = point_mass_contact(m, G, h, mu, 0.0, 0.0, 0.0);
        let s = solver().solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        assert!(
            (s.z[0] - m * G * h).abs() < 1e-12 * m * G * h,
            "c_n = {}",
            s.z[0]
        );
        assert!(s.z[1].abs() < 1e-14 && s.z[2].abs() < 1e-14, "no friction");
        let (vx, vy) = point_mass_velocity(m, G, h, 0.0, 0.0, 0.0, &s.z);
        assert!(vx.abs() < 1e-14 && vy.abs() < 1e-14);
    }
}

#[test]
fn block_pushed_below_friction_limit_sticks() {
    let (m, h, mu) = (2.0, 0.01, 0.5);
    for fx in [0.3 * mu * m * G, -0.7 * mu * m * G, 0.99 * mu * m * G] {
        let p = point_mass_contact(m, G, h, mu, fx, 0.0, 0.0);
        let s = solver().solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        assert!((s.z[0] - m * G * h).abs() < 1e-12);
        // Friction impulse cancels the push exactly: beta_+ - beta_- = -h fx.
        assert!((s.z[1] - s.z[2] + h * fx).abs() < 1e-13, "z = {}", s.z);
        assert!(
            s.z[1].min(s.z[2]).abs() < 1e-14,
            "only one direction is used"
        );
        let (vx, vy) = point_mass_velocity(m, G, h, fx, 0.0, 0.0, &s.z);
        assert!(vx.abs() < 1e-13 && vy.abs() < 1e-13, "sticks");
    }
}

#[test]
fn block_pushed_above_friction_limit_slides() {
    let (m, h, mu) = (2.0, 0.01, 0.5);
    for fx in [1.5 * mu * m * G, -3.0 * mu * m * G] {
        let p = point_mass_contact(m, G, h, mu, fx, 0.0, 0.0);
        let s = solver().solve(&p).unwrap();
        assert_solves(&p, &s, 1e-12);
        assert!((s.z[0] - m * G * h).abs() < 1e-12);
        // Full friction mu m g h against the motion.
        let friction = s.z[1] - s.z[2];
        assert!(
            (friction + fx.signum() * mu * m * G * h).abs() < 1e-12,
            "friction {friction}"
        );
        let (vx, vy) = point_mass_velocity(m, G, h, fx, 0.0, 0.0, &s.z);
        assert!((vx - h * (fx - fx.signum() * mu * m * G) / m).abs() < 1e-12);
        assert!(vy.abs() < 1e-13);
        // lambda is the sliding speed.
        assert!((s.z[3] - vx.abs()).abs() < 1e-12);
    }
    // A block already sliding at 1 m/s with no push decelerates by mu g h.
    let p = point_mass_contact(m, G, h, mu, 0.0, 1.0, 0.0);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    let (vx, _) = point_mass_velocity(m, G, h, 0.0, 1.0, 0.0, &s.z);
    assert!((vx - (1.0 - mu * G * h)).abs() < 1e-12);
    // A block moving up and away: no contact impulse at all.
    // (lambda is not unique when the contact separates, so only the impulses are checked.)
    let p = point_mass_contact(m, G, h, mu, 0.0, 0.5, 1.0);
    let s = solver().solve(&p).unwrap();
    assert_solves(&p, &s, 1e-12);
    assert_eq!((s.z[0], s.z[1], s.z[2]), (0.0, 0.0, 0.0));
}

#[test]
fn multi_contact_lcps_are_solved() {
    let mut rng = Rng(20);
    let mut sv = solver();
    for nc in [1, 2] {
        for _ in 0..20 {
            let data = ContactData::random(&mut rng, nc, 5);
            let v = rng.vector(5, -1.0, 1.0);
            let phi: Vec<f64> = (0..nc).map(|_| rng.range(-0.001, 0.001)).collect();
            let p = data.lcp(&v, &phi, 0.01);
            let s = sv.solve(&p).unwrap();
            assert_solves(&p, &s, 1e-9);
            let sols = enumerate_solutions(&p, 1e-9);
            assert!(sols.iter().any(|z| close(&s.z, z, 1e-6)));
        }
    }
    for _ in 0..50 {
        let data = ContactData::random(&mut rng, 4, 9);
        let v = rng.vector(9, -1.0, 1.0);
        let phi: Vec<f64> = (0..4).map(|_| rng.range(-0.001, 0.001)).collect();
        let p = data.lcp(&v, &phi, 0.005);
        assert_solves(&p, &sv.solve(&p).unwrap(), 1e-9);
    }
}

// ---------------------------------------------------------------- warm starts

#[test]
fn warm_start_sequence_matches_cold_start_with_fewer_pivots() {
    let mut rng = Rng(21);
    let n = 12;
    let m = random_spd(&mut rng, n) + random_skew(&mut rng, n) * 0.5;
    let q0 = rng.vector(n, -1.0, 1.0);
    let mut warm = solver();
    let mut cold = solver();
    let mut basis = vec![false; n];
    let (mut warm_pivots, mut cold_pivots, mut used) = (0, 0, 0);
    for k in 0..200 {
        let q = &q0 + rng.vector(n, -1.0, 1.0) * 0.002 * (k as f64).sqrt();
        let p = prob(m.clone(), q);
        let sw = warm.solve_warm(&p, &basis).unwrap();
        let sc = cold.solve(&p).unwrap();
        assert_solves(&p, &sw, 1e-9);
        assert_solves(&p, &sc, 1e-9);
        assert!(close(&sw.z, &sc.z, 1e-9), "step {k}");
        if sw.warm_started {
            used += 1;
            assert_eq!(sw.pivots, 0);
        }
        warm_pivots += sw.pivots;
        cold_pivots += sc.pivots;
        basis = sw.basis.clone();
    }
    assert!(used >= 150, "warm start used {used} of 200 times");
    assert!(
        warm_pivots * 4 < cold_pivots,
        "warm {warm_pivots} vs cold {cold_pivots}"
    );
}

#[test]
fn warm_start_on_contact_sequence() {
    let mut rng = Rng(22);
    let data = ContactData::random(&mut rng, 4, 9);
    let mut v = rng.vector(9, -1.0, 1.0);
    let phi = [0.0005, -0.0002, 0.001, -0.0008];
    let mut warm = solver();
    let mut cold = solver();
    let mut basis = vec![false; 16];
    let (mut warm_pivots, mut cold_pivots, mut used) = (0, 0, 0);
    for k in 0..100 {
        v += rng.vector(9, -1.0, 1.0) * 0.001;
        let p = data.lcp(&v, &phi, 0.005);
        let sw = warm.solve_warm(&p, &basis).unwrap();
        let sc = cold.solve(&p).unwrap();
        assert_solves(&p, &sw, 1e-9);
        assert_solves(&p, &sc, 1e-9);
        // The contact impulses J' z (what the dynamics sees) agree.
        let jz = |z: &DVector<f64>| data.j.transpose() * z.rows(0, 12);
        assert!(close(&jz(&sw.z), &jz(&sc.z), 1e-7), "step {k}");
        used += sw.warm_started as usize;
        warm_pivots += sw.pivots;
        cold_pivots += sc.pivots;
        basis = sw.basis.clone();
    }
    assert!(used >= 80, "warm start used {used} of 100 times");
    assert!(
        warm_pivots < cold_pivots / 4,
        "warm {warm_pivots} vs cold {cold_pivots}"
    );
}

#[test]
fn wrong_or_singular_warm_start_falls_back_to_cold() {
    let p = prob(dmatrix![2.0, 1.0; 1.0, 2.0], dvector![-1.0, 3.0]);
    let cold = solver().solve(&p).unwrap();
    // Wrong active set: both active gives z2 < 0.
    let s = solver().solve_warm(&p, &[true, true]).unwrap();
    assert!(!s.warm_started);
    assert_eq!(s.pivots, cold.pivots);
    assert!(close(&s.z, &cold.z, 1e-14));
    // Right active set: accepted with 0 pivots.
    let s = solver().solve_warm(&p, &[true, false]).unwrap();
    assert!(s.warm_started);
    assert_eq!(s.pivots, 0);
    assert!(close(&s.z, &cold.z, 1e-14));
    // Singular guessed submatrix.
    let p = prob(dmatrix![1.0, 1.0; 1.0, 1.0], dvector![-1.0, -1.0]);
    let s = solver().solve_warm(&p, &[true, true]).unwrap();
    assert!(!s.warm_started);
    assert_solves(&p, &s, 1e-12);
}

#[test]
fn solve_into_reuses_the_output() {
    let mut rng = Rng(23);
    let mut sv = solver();
    let mut out = LcpSolution::default();
    for n in [5, 5, 7, 5] {
        let p = prob(random_spd(&mut rng, n), rng.vector(n, -1.0, 1.0));
        sv.solve_into(&p, None, &mut out).unwrap();
        assert_solves(&p, &out, 1e-9);
        let again = solver().solve(&p).unwrap();
        assert_eq!(out, again);
    }
}

// ---------------------------------------------------------------- bad input

#[test]
fn malformed_problems_give_typed_errors() {
    let e = LcpProblem::new(DMatrix::zeros(3, 4), DVector::zeros(3)).unwrap_err();
    assert!(matches!(e, LcpError::NotSquare { rows: 3, cols: 4 }));
    assert_eq!(e.to_string(), "M is 3x4, not square");
    let e = LcpProblem::new(DMatrix::zeros(3, 3), DVector::zeros(2)).unwrap_err();
    assert!(matches!(e, LcpError::QLength { len: 2, n: 3 }));
    assert_eq!(e.to_string(), "q has length 2 but M is 3x3");
    let mut m = DMatrix::zeros(3, 3);
    m[(1, 2)] = f64::NAN;
    let e = LcpProblem::new(m, DVector::zeros(3)).unwrap_err();
    assert!(matches!(e, LcpError::NonFiniteM { row: 1, col: 2, .. }));
    assert_eq!(e.to_string(), "M[1][2] is NaN");
    let mut m = DMatrix::zeros(2, 2);
    m[(0, 1)] = f64::NEG_INFINITY;
    assert_eq!(
        LcpProblem::new(m, DVector::zeros(2))
            .unwrap_err()
            .to_string(),
        "M[0][1] is -inf"
    );
    let e = LcpProblem::new(DMatrix::zeros(2, 2), dvector![0.0, f64::INFINITY]).unwrap_err();
    assert!(matches!(e, LcpError::NonFiniteQ { index: 1, .. }));
    assert_eq!(e.to_string(), "q[1] is inf");
}

#[test]
fn malformed_json_gives_typed_errors() {
    let err = |s: &str| LcpProblem::from_json_str(s).unwrap_err();
    assert!(matches!(
        err("{\"M\": [[1]], \"q\": [1]"),
        LcpError::Json(_)
    ));
    assert!(matches!(err("not json"), LcpError::Json(_)));
    let e = err("{\"M\": [[1, 2, 3], [4, 5, 6]], \"q\": [1, 2]}");
    assert_eq!(e.to_string(), "M is 2x3, not square");
    let e = err("{\"M\": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], \"q\": [1, 2]}");
    assert_eq!(e.to_string(), "q has length 2 but M is 3x3");
    let e = err("{\"M\": [[1, 0], [\"NaN\", 1]], \"q\": [1, 2]}");
    assert!(matches!(e, LcpError::NonFiniteM { row: 1, col: 0, .. }));
    assert_eq!(e.to_string(), "M[1][0] is NaN");
    let e = err("{\"M\": [[1, 0], [0, 1]], \"q\": [\"-Infinity\", 2]}");
    assert_eq!(e.to_string(), "q[0] is -inf");
    let e = err("{\"M\": [[1, 0], [0, \"abc\"]], \"q\": [1, 2]}");
    assert!(matches!(e, LcpError::Format(_)));
    assert_eq!(e.to_string(), "M[1][1] is the string \"abc\", not a number");
    let e = err("{\"M\": [[1, 0], [0, null]], \"q\": [1, 2]}");
    assert_eq!(e.to_string(), "M[1][1] is null, not a number");
    let e = err("{\"M\": [[1, 0], [0, 1]], \"q\": [true, 2]}");
    assert_eq!(e.to_string(), "q[0] is the boolean true, not a number");
    assert_eq!(err("{\"q\": [1]}").to_string(), "missing field \"M\"");
    assert_eq!(err("{\"M\": [[1]]}").to_string(), "missing field \"q\"");
    assert!(matches!(err("[1, 2]"), LcpError::Format(_)));
    assert!(matches!(err("{\"M\": 3, \"q\": [1]}"), LcpError::Format(_)));
    assert!(matches!(
        err("{\"M\": [1], \"q\": [1]}"),
        LcpError::Format(_)
    ));
    let e = err("{\"M\": [[1, 0], [0]], \"q\": [1, 2]}");
    assert_eq!(e.to_string(), "M row 1 has 1 entries but row 0 has 2");
    // 1e999 overflows to infinity in JSON parsing: reported as not JSON or non-finite.
    assert!(LcpProblem::from_json_str("{\"M\": [[1e999]], \"q\": [1]}").is_err());
    // serde's Deserialize goes through the same validation.
    let e = serde_json::from_str::<LcpProblem>("{\"M\": [[1, 2]], \"q\": [1]}").unwrap_err();
    assert!(e.to_string().contains("M is 1x2, not square"), "{e}");
    // Missing file.
    let e = LcpProblem::from_json_file(std::path::Path::new("/nonexistent/lcp.json")).unwrap_err();
    assert!(matches!(e, LcpError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/lcp.json"));
}

#[test]
fn settings_that_do_not_fit_give_typed_errors() {
    let p = prob(dmatrix![2.0, 1.0; 1.0, 2.0], dvector![-1.0, -1.0]);
    let mut sv = LemkeSolver::new(LemkeSettings {
        covering_vector: Some(vec![1.0]),
        ..Default::default()
    });
    let e = sv.solve(&p).unwrap_err();
    assert!(matches!(e, LcpError::Settings(_)));
    assert!(e.to_string().contains("covering vector has length 1"));
    sv.settings_mut().covering_vector = Some(vec![1.0, 0.0]);
    assert!(sv.solve(&p).unwrap_err().to_string().contains("d[1] is 0"));
    sv.settings_mut().covering_vector = None;
    sv.settings_mut().tolerance = f64::NAN;
    assert!(matches!(sv.solve(&p), Err(LcpError::Settings(_))));
    let e = solver().solve_warm(&p, &[true]).unwrap_err();
    assert!(e.to_string().contains("warm-start basis has length 1"));
}

// ---------------------------------------------------------------- file format

#[test]
fn json_round_trip_and_atomic_write() {
    let mut rng = Rng(24);
    let p = prob(rng.matrix(5, 5, -1.0, 1.0), rng.vector(5, -1.0, 1.0));
    // Text round trip is exact.
    let text = p.to_json_string();
    assert_eq!(LcpProblem::from_json_str(&text).unwrap(), p);
    // serde round trip, row-major M.
    let v: serde_json::Value = serde_json::to_value(&p).unwrap();
    assert_eq!(v["M"][1][3].as_f64().unwrap(), p.m()[(1, 3)]);
    assert_eq!(serde_json::from_value::<LcpProblem>(v).unwrap(), p);
    // Atomic write into a fresh directory: the file appears, no temporary is left.
    let dir = std::env::temp_dir().join(format!(
        "lcp_test_{}_{}",
        std::process::id(),
        rng.next_u64()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("step_17.json");
    p.write_json(&path).unwrap();
    p.write_json(&path).unwrap(); // overwrite
    assert_eq!(LcpProblem::from_json_file(&path).unwrap(), p);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("step_17.json")]);
    // Writing into a missing directory fails with the path named and leaves nothing.
    let bad = dir.join("missing").join("x.json");
    let e = p.write_json(&bad).unwrap_err();
    assert!(e.to_string().contains("missing"));
    std::fs::remove_dir_all(&dir).unwrap();
    // Empty problem.
    let e = prob(DMatrix::zeros(0, 0), DVector::zeros(0));
    assert_eq!(LcpProblem::from_json_str(&e.to_json_string()).unwrap(), e);
}

// ================================================================ helpers

struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    pub fn matrix(&mut self, r: usize, c: usize, a: f64, b: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.range(a, b))
    }
    pub fn vector(&mut self, n: usize, a: f64, b: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.range(a, b))
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Independent residuals of a claimed solution: (min z, min w, max |z_i w_i|) with
/// w = M z + q recomputed here.
fn residuals(p: &LcpProblem, z: &DVector<f64>) -> (f64, f64, f64) {
    let w = p.m() * z + p.q();
    let min_z = z.iter().cloned().fold(f64::INFINITY, f64::min);
    let min_w = w.iter().cloned().fold(f64::INFINITY, f64::min);
    let comp = z
        .iter()
        .zip(w.iter())
        .map(|(a, b)| (a * b).abs())
        .fold(0.0, f64::max);
    (min_z, min_w, comp)
}

/// Asserts `s` is solved and that z solves the LCP (checked independently), and that the
/// returned w agrees with M z + q.
fn assert_solves(p: &LcpProblem, s: &LcpSolution, tol: f64) {
    assert_eq!(s.status, LcpStatus::Solved, "status (pivots {})", s.pivots);
    let scale = 1.0 + p.q().amax() + p.m().amax() * s.z.amax();
    let (min_z, min_w, comp) = residuals(p, &s.z);
    assert!(min_z >= -tol * (1.0 + s.z.amax()), "min z = {min_z}");
    assert!(min_w >= -tol * scale, "min w = {min_w}");
    assert!(
        comp <= tol * scale * (1.0 + s.z.amax()),
        "complementarity = {comp}"
    );
    let w = p.m() * &s.z + p.q();
    assert!(
        (&w - &s.w).amax() <= tol * scale,
        "returned w differs from M z + q"
    );
    // The reported residuals must be honest too.
    assert!((s.residuals.min_z - min_z).abs() <= tol * scale);
    assert!(s.residuals.linear <= tol * scale);
}

/// All solutions of the LCP at complementary bases with a well-conditioned principal
/// submatrix M_AA, found by enumerating all 2^n index sets A (n <= 12) and solving
/// M_AA z_A = -q_A with an SVD (independent of the solver's LU code).
fn enumerate_solutions(p: &LcpProblem, tol: f64) -> Vec<DVector<f64>> {
    let n = p.dim();
    assert!(n <= 12);
    let mut sols: Vec<DVector<f64>> = Vec::new();
    for mask in 0u32..(1u32 << n) {
        let a: Vec<usize> = (0..n).filter(|&i| mask & (1 << i) != 0).collect();
        let k = a.len();
        let mut z = DVector::zeros(n);
        if k > 0 {
            let maa = DMatrix::from_fn(k, k, |i, j| p.m()[(a[i], a[j])]);
            let rhs = DVector::from_fn(k, |i, _| -p.q()[a[i]]);
            let svd = maa.clone().svd(true, true);
            let smax = svd.singular_values.max();
            let smin = svd.singular_values.min();
            if smin.is_nan() || smin <= 1e-9 * smax.max(1e-300) {
                continue;
            }
            let za = svd.solve(&rhs, 0.0).unwrap();
            for (l, &i) in a.iter().enumerate() {
                z[i] = za[l];
            }
        }
        let (min_z, min_w, comp) = residuals(p, &z);
        let scale = 1.0 + p.q().amax() + p.m().amax() * z.amax();
        let is_solution = min_z >= -tol * (1.0 + z.amax())
            && min_w >= -tol * scale
            && comp <= tol * scale * (1.0 + z.amax());
        let is_new = || {
            !sols
                .iter()
                .any(|s| (s - &z).amax() <= 1e-7 * (1.0 + z.amax()))
        };
        if is_solution && is_new() {
            sols.push(z);
        }
    }
    sols
}

/// Random symmetric positive definite n x n matrix.
fn random_spd(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let a = rng.matrix(n, n, -1.0, 1.0);
    &a * a.transpose() + DMatrix::identity(n, n) * 0.1 * n as f64
}

/// Random positive semidefinite matrix of rank r (n x n).
fn random_psd(rng: &mut Rng, n: usize, r: usize) -> DMatrix<f64> {
    let b = rng.matrix(n, r, -1.0, 1.0);
    &b * b.transpose()
}

/// Random skew-symmetric matrix.
fn random_skew(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let a = rng.matrix(n, n, -1.0, 1.0);
    &a - a.transpose()
}

/// Murty's matrix: upper triangular, 1 on the diagonal and 2 above.
fn murty_upper(n: usize) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            1.0
        } else if j > i {
            2.0
        } else {
            0.0
        }
    })
}

/// Murty's matrix transposed: lower triangular, 1 on the diagonal and 2 below.
fn murty_lower(n: usize) -> DMatrix<f64> {
    murty_upper(n).transpose()
}

/// A point mass on the ground in the plane (Stewart-Trinkle, one contact): variables
/// `(c_n, beta_+, beta_-, lambda)`, friction directions `+x` and `-x`. Impulses over a step
/// `h` with horizontal push `fx`, gravity `g`, initial velocity `(vx, vy)`.
fn point_mass_contact(m: f64, g: f64, h: f64, mu: f64, fx: f64, vx: f64, vy: f64) -> LcpProblem {
    let im = 1.0 / m;
    let mm = DMatrix::from_row_slice(
        4,
        4,
        &[
            im, 0.0, 0.0, 0.0, //
            0.0, im, -im, 1.0, //
            0.0, -im, im, 1.0, //
            mu, -1.0, -1.0, 0.0,
        ],
    );
    let vfx = vx + h * fx / m; // free velocity
    let vfy = vy - h * g;
    let q = DVector::from_vec(vec![vfy, vfx, -vfx, 0.0]);
    LcpProblem::new(mm, q).unwrap()
}

/// Data of a random planar multi-contact LCP (Stewart-Trinkle form).
struct ContactData {
    pub nc: usize,
    pub hinv: DMatrix<f64>,
    /// 3 nc x ndof: normal rows, then (t_i, -t_i) pairs.
    pub j: DMatrix<f64>,
    pub mu: Vec<f64>,
}

impl ContactData {
    /// Random mass matrix (SPD) and contact Jacobian for `nc` contacts and `ndof` velocities.
    pub fn random(rng: &mut Rng, nc: usize, ndof: usize) -> ContactData {
        let h = random_spd(rng, ndof);
        let hinv = h.try_inverse().unwrap();
        let jn = rng.matrix(nc, ndof, -1.0, 1.0);
        let jt = rng.matrix(nc, ndof, -1.0, 1.0);
        let mut j = DMatrix::zeros(3 * nc, ndof);
        for i in 0..nc {
            j.row_mut(i).copy_from(&jn.row(i));
            j.row_mut(nc + 2 * i).copy_from(&jt.row(i));
            j.row_mut(nc + 2 * i + 1).copy_from(&(-jt.row(i)));
        }
        let mu = (0..nc).map(|_| rng.range(0.3, 1.0)).collect();
        ContactData { nc, hinv, j, mu }
    }

    /// The LCP for free velocity `vfree` (ndof) and normal gaps `phi` (nc) over step `h`:
    /// variables `(c_n (nc), beta (2 nc), lambda (nc))`, n = 4 nc.
    pub fn lcp(&self, vfree: &DVector<f64>, phi: &[f64], h: f64) -> LcpProblem {
        let nc = self.nc;
        let n = 4 * nc;
        let a = &self.j * &self.hinv * self.j.transpose();
        let mut m = DMatrix::zeros(n, n);
        m.view_mut((0, 0), (3 * nc, 3 * nc)).copy_from(&a);
        for i in 0..nc {
            // E: lambda_i enters both friction rows of contact i.
            m[(nc + 2 * i, 3 * nc + i)] = 1.0;
            m[(nc + 2 * i + 1, 3 * nc + i)] = 1.0;
            // mu c_n - E' beta.
            m[(3 * nc + i, i)] = self.mu[i];
            m[(3 * nc + i, nc + 2 * i)] = -1.0;
            m[(3 * nc + i, nc + 2 * i + 1)] = -1.0;
        }
        let jv = &self.j * vfree;
        let mut q = DVector::zeros(n);
        for r in 0..3 * nc {
            q[r] = jv[r];
        }
        for i in 0..nc {
            q[i] += phi[i] / h;
        }
        LcpProblem::new(m, q).unwrap()
    }
}

// ---------------------------------------------------------------- regularised fallback

/// The LCP of step 21 of the gripper_lift plan's replay (`ctopt validate` of gripper_lift_warm's plan): seven
/// contacts on the grasped ball and the fingers, 28 unknowns (normal, two friction, gamma per
/// contact), `M` of rank 16. Lemke's method ends in ray termination on it in floating point;
/// the regularised copy `M + r I` solves, and its basis solves the original exactly.
fn grasp_lcp() -> LcpProblem {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/grasp_lcp.json");
    LcpProblem::from_json_file(std::path::Path::new(path)).unwrap()
}

#[test]
fn degenerate_grasp_lcp_is_solved_from_the_regularised_basis() {
    let p = grasp_lcp();
    let mut lemke = solver();
    let plain = lemke.solve(&p).unwrap();
    assert_ne!(
        plain.status,
        LcpStatus::Solved,
        "the fixture no longer fails plain Lemke"
    );
    for rel in [1e-12, 1e-10, 1e-8] {
        let mut s = plain.clone();
        assert!(lemke.fallback(&p, rel, &mut s).unwrap(), "r = {rel}");
        assert_eq!(s.status, LcpStatus::Solved);
        assert!(s.pivots > plain.pivots, "pivots of both runs counted");
        // The original LCP, recomputed here: z >= 0, w = M z + q >= 0, z'w = 0.
        let z = &s.z;
        let w = p.m() * z + p.q();
        let scale = 1.0 + p.q().amax();
        assert!(
            z.min() >= -1e-10 * (1.0 + z.amax()),
            "min z {} (r = {rel})",
            z.min()
        );
        assert!(w.min() >= -1e-10 * scale, "min w {} (r = {rel})", w.min());
        let zw = z.component_mul(&w).amax();
        assert!(
            zw <= 1e-10 * scale * (1.0 + z.amax()),
            "z'w {zw} (r = {rel})"
        );
        // A real grasp: the ball is pressed, some normal impulse is positive.
        assert!(z.amax() > 1.0);
    }
}

#[test]
fn infeasible_lcps_stay_infeasible_through_the_regularised_fallback() {
    let (m, q) = (dmatrix![0.0, 1.0; -1.0, 0.0], dvector![-1.0, -1.0]);
    let p = prob(m.clone(), q.clone());
    let mut lemke = solver();
    let plain = lemke.solve(&p).unwrap();
    assert_eq!(plain.status, LcpStatus::RayTermination);
    // Skew M + r I is positive definite: the regularised copy solves...
    let reg = prob(m + 1e-10 * DMatrix::identity(2, 2), q);
    assert_eq!(lemke.solve(&reg).unwrap().status, LcpStatus::Solved);
    // ...but its basis cannot solve the original, which has no solution.
    let mut s = plain.clone();
    assert!(!lemke.fallback(&p, 1e-10, &mut s).unwrap());
    assert_eq!(s.status, LcpStatus::RayTermination);
    assert!(s.pivots > plain.pivots, "the fallback's pivots are counted");
    assert!(enumerate_solutions(&p, 1e-9).is_empty());
}

/// `w = 1e-320 z - 1 >= 0` needs z >= 1e320, past f64's range: whatever the regularised
/// copy's basis gives (z = inf), it solves nothing, and the LCP stays unsolved.
#[test]
fn an_overflowing_basis_is_not_a_solution() {
    for (m, q) in [
        (dmatrix![1e-320], dvector![-1.0]),
        (dmatrix![-1e-320], dvector![-1.0]),
        (dmatrix![1e-320, 0.0; 0.0, 1e-320], dvector![-1.0, -1.0]),
    ] {
        let p = prob(m, q);
        let mut lemke = solver();
        let mut s = lemke.solve(&p).unwrap();
        assert_ne!(s.status, LcpStatus::Solved, "{:?}", s.z);
        assert!(!lemke.fallback(&p, 1e-10, &mut s).unwrap(), "z = {:?}", s.z);
        assert_ne!(s.status, LcpStatus::Solved);
    }
}

#[test]
fn a_bad_regularisation_is_a_settings_error() {
    let p = grasp_lcp();
    for rel in [f64::NAN, -1e-10, f64::INFINITY, 1e308] {
        let mut s = LcpSolution::default();
        assert!(
            matches!(
                solver().solve_regularized(&p, rel, &mut s),
                Err(LcpError::Settings(_))
            ),
            "r = {rel}"
        );
    }
}
