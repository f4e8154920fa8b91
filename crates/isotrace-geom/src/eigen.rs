//! Eigen-decomposition of symmetric 3×3 matrices by cyclic Jacobi rotations.
//!
//! Follows the cyclic Jacobi method as described in Golub and Van Loan, "Matrix Computations"
//! (§8.5) and Press et al., "Numerical Recipes" (§11.1): each sweep zeroes the three off-diagonal
//! entries in turn by a plane rotation chosen with the smaller root of `t² + 2θt − 1 = 0`
//! (θ = (a_qq − a_pp) / 2a_pq), which keeps rotations below 45° and the iteration stable.
//! Convergence is quadratic; sweeps stop when the off-diagonal mass is below `1e-30` of the total
//! (or after 32 sweeps, far more than a 3×3 needs).
//!
//! Invariants: the eigenvectors are orthonormal columns `V` with `A ≈ V diag(λ) Vᵀ`, sorted by
//! decreasing eigenvalue.
//!
//! It is crate-private; its tests reconstruct random matrices from their decomposition.

/// A symmetric 3×3 matrix as rows.
pub(crate) type Symmetric3 = [[f64; 3]; 3];

/// The eigenvalues (decreasing) and matching unit eigenvectors of the symmetric matrix `a`.
#[expect(clippy::needless_range_loop, reason = "rows p and q are updated together from one another")]
pub(crate) fn symmetric_eigen(mut a: Symmetric3) -> ([f64; 3], [[f64; 3]; 3]) {
    // Columns of v are the eigenvectors: v accumulates the rotations.
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..32 {
        let off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        let diagonal = a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2];
        if off <= 1e-30 * (diagonal + off) || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t =
                if theta.is_infinite() { 0.0 } else { theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt()) };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // a ← Jᵀ a J with J the identity except J[p][p] = J[q][q] = c, J[p][q] = s, J[q][p] = −s.
            for row in &mut a {
                let (x, y) = (row[p], row[q]);
                row[p] = c * x - s * y;
                row[q] = s * x + c * y;
            }
            for k in 0..3 {
                // Rows p and q of the same array are read and written together, hence the index.
                let (x, y) = (a[p][k], a[q][k]);
                a[p][k] = c * x - s * y;
                a[q][k] = s * x + c * y;
            }
            for row in &mut v {
                let (x, y) = (row[p], row[q]);
                row[p] = c * x - s * y;
                row[q] = s * x + c * y;
            }
        }
    }
    let mut order = [0, 1, 2];
    order.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let values = order.map(|i| a[i][i]);
    let vectors = order.map(|i| [v[0][i], v[1][i], v[2][i]]);
    (values, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_random::SplitMix;

    #[test]
    #[expect(clippy::needless_range_loop, reason = "a symmetric fill reads and writes a[i][j] and a[j][i]")]
    fn reconstructs_random_symmetric_matrices() {
        let mut random = SplitMix(41);
        for case in 0..2000 {
            let mut a = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in i..3 {
                    a[i][j] = random.range(-10.0, 10.0);
                    a[j][i] = a[i][j];
                }
            }
            if case % 4 == 0 {
                // Repeated eigenvalues: a multiple of the identity plus a rank-one term.
                a = [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]];
                let u = random.direction();
                for i in 0..3 {
                    for j in 0..3 {
                        a[i][j] += 3.0 * u[i] * u[j];
                    }
                }
            }
            let (values, vectors) = symmetric_eigen(a);
            assert!(values[0] >= values[1] && values[1] >= values[2]);
            for i in 0..3 {
                for j in 0..3 {
                    let reconstructed: f64 = (0..3).map(|k| vectors[k][i] * values[k] * vectors[k][j]).sum();
                    assert!((reconstructed - a[i][j]).abs() < 1e-9, "{a:?}");
                    let dot: f64 = (0..3).map(|k| vectors[i][k] * vectors[j][k]).sum();
                    assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn diagonal_and_zero_matrices() {
        let (values, vectors) = symmetric_eigen([[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 2.0]]);
        assert_eq!(values, [3.0, 2.0, 1.0]);
        assert_eq!(vectors[0], [0.0, 1.0, 0.0]);
        let (values, _) = symmetric_eigen([[0.0; 3]; 3]);
        assert_eq!(values, [0.0; 3]);
    }
}
