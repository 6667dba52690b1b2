//! The elastic QP's dimensions and the fill of its KKT factor (`ElasticQp::size`), on
//! structures whose fill is known: a KKT graph that is a tree factors without fill under a
//! minimum-degree ordering (leaves first), and a cycle of length k needs exactly k - 3 fill
//! edges (a chordal completion of a k-cycle has k - 3 chords, and eliminating a degree-2
//! node adds one).

use optimizer::sqp::qp::ElasticQp;

const INF: f64 = f64::INFINITY;

/// Five step variables with a tridiagonal Hessian (a path d0 - d1 - d2 - d3 - d4) and one
/// equality row on the variables `row` (2 elastic slacks, 2 sign rows).
fn qp(row: &[usize]) -> ElasticQp {
    let n = 5;
    let hess: Vec<(usize, usize)> = (0..n - 1).map(|i| (i + 1, i)).collect();
    let jac: Vec<(usize, usize)> = row.iter().map(|&j| (0, j)).collect();
    ElasticQp::new(
        n,
        1,
        &jac,
        &hess,
        &[],
        &[],
        &[-INF; 5],
        &[INF; 5],
        &[0.0],
        &[0.0],
    )
}

#[test]
fn the_kkt_fill_is_none_on_a_tree_and_k_minus_3_on_a_k_cycle() {
    // The row touches d0 only: the KKT graph is a tree (the path, the row and its slacks).
    let tree = qp(&[0]).size();
    assert_eq!(tree.variables, 5 + 2);
    assert_eq!(tree.rows, 1 + 2);
    // Diagonal 10, the path's 4 edges, the row's d0, v, w and the two sign rows' v and w.
    assert_eq!(tree.kkt_nonzeros, 10 + 4 + 3 + 2);
    assert_eq!(tree.factor_nonzeros, tree.kkt_nonzeros);
    // A row on d0 and d4 closes the cycle d0 - d1 - d2 - d3 - d4 - row - d0 (length 6).
    let cycle = qp(&[0, 4]).size();
    assert_eq!(cycle.kkt_nonzeros, 10 + 4 + 4 + 2);
    assert_eq!(cycle.factor_nonzeros, cycle.kkt_nonzeros + 3);
}
