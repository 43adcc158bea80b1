//! Pieces of a dense block eigensolver for `A x = λ B x` with a B-inner product: a
//! B-orthonormal basis by modified Gram–Schmidt (two passes, a subspace deflated in each), the
//! eigen-decomposition of the small Rayleigh–Ritz matrix by cyclic Jacobi rotations (Jacobi
//! 1846; Golub and Van Loan, §8.5), and Ritz vectors as basis combinations. Imports nothing of
//! the crate.

/// A vector space with an inner product `⟨x, y⟩_B` and a subspace that every basis is kept
/// B-orthogonal to.
pub trait BSpace {
    /// Length of the vectors.
    fn dim(&self) -> usize;
    /// `xᵀ B y`.
    fn b_dot(&self, x: &[f64], y: &[f64]) -> f64;
    /// Makes `x` B-orthogonal to the deflated subspace.
    fn deflate(&self, x: &mut [f64]);
}

/// Deterministic pseudo-random vector (a fill-in when the block loses rank).
fn filler(m: usize, seed: u64) -> Vec<f64> {
    let mut s = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    (0..m)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
        .collect()
}

/// B-orthonormal basis of `cols`, B-orthogonal to the deflated subspace ([`BSpace::deflate`];
/// modified Gram–Schmidt, two passes). A column that loses all but `1e-10` of its B-norm is
/// dropped, or with `fill` replaced by a filler vector (`None` if that keeps failing).
pub fn orthonormalise<S: BSpace>(
    pr: &S,
    cols: Vec<Vec<f64>>,
    fill: bool,
    seed: &mut u64,
) -> Option<Vec<Vec<f64>>> {
    let m = pr.dim();
    let mut out: Vec<Vec<f64>> = Vec::with_capacity(cols.len());
    for c in cols {
        let mut y = c;
        let mut tries = 0;
        loop {
            pr.deflate(&mut y);
            let before = pr.b_dot(&y, &y).sqrt();
            for _ in 0..2 {
                for q in &out {
                    let d = pr.b_dot(q, &y);
                    for (yi, qi) in y.iter_mut().zip(q) {
                        *yi -= d * qi;
                    }
                }
                pr.deflate(&mut y);
            }
            let after = pr.b_dot(&y, &y).sqrt();
            if after.is_finite() && after > 0.0 && after > 1e-10 * before {
                for yi in &mut y {
                    *yi /= after;
                }
                out.push(y);
                break;
            }
            if !fill {
                break;
            }
            tries += 1;
            if tries > 8 {
                return None;
            }
            *seed += 1;
            y = filler(m, *seed);
        }
    }
    Some(out)
}

/// Eigen-decomposition of a small symmetric matrix by cyclic Jacobi rotations: eigenvalues in
/// ascending order (ties by index) and the eigenvectors as columns `v[row][col]`.
pub fn sym_eigen(mut a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let k = a.len();
    let mut v: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for _sweep in 0..64 {
        let mut off = 0.0;
        let mut diag = 0.0;
        for i in 0..k {
            diag += a[i][i] * a[i][i];
            for j in i + 1..k {
                off += a[i][j] * a[i][j];
            }
        }
        if off <= 1e-32 * diag || off == 0.0 {
            break;
        }
        for p in 0..k {
            for q in p + 1..k {
                let apq = a[p][q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
                let t = if theta.abs() > 1e150 {
                    0.5 / theta
                } else {
                    theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt())
                };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A ← Jᵀ A J with J the rotation in the (p, q) plane.
                for r in 0..k {
                    let (arp, arq) = (a[r][p], a[r][q]);
                    a[r][p] = c * arp - s * arq;
                    a[r][q] = s * arp + c * arq;
                }
                for r in 0..k {
                    let (apr, aqr) = (a[p][r], a[q][r]);
                    a[p][r] = c * apr - s * aqr;
                    a[q][r] = s * apr + c * aqr;
                }
                a[p][q] = 0.0;
                a[q][p] = 0.0;
                for row in v.iter_mut() {
                    let (vp, vq) = (row[p], row[q]);
                    row[p] = c * vp - s * vq;
                    row[q] = s * vp + c * vq;
                }
            }
        }
    }
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]).then(i.cmp(&j)));
    let vals = order.iter().map(|&i| a[i][i]).collect();
    let vecs = (0..k)
        .map(|r| order.iter().map(|&c| v[r][c]).collect())
        .collect();
    (vals, vecs)
}

/// `cols · V` for a basis `cols` and a small coefficient matrix `v[row][col]`.
pub fn combine(cols: &[Vec<f64>], v: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let m = cols.first().map_or(0, Vec::len);
    (0..v.first().map_or(0, Vec::len))
        .map(|j| {
            let mut out = vec![0.0; m];
            for (q, row) in cols.iter().zip(v) {
                let c = row[j];
                for (o, qi) in out.iter_mut().zip(q) {
                    *o += c * qi;
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `R^m` with `B = diag(b)`, the constants deflated.
    struct Diag(Vec<f64>);

    impl BSpace for Diag {
        fn dim(&self) -> usize {
            self.0.len()
        }
        fn b_dot(&self, x: &[f64], y: &[f64]) -> f64 {
            self.0
                .iter()
                .zip(x)
                .zip(y)
                .map(|((b, x), y)| b * x * y)
                .sum()
        }
        fn deflate(&self, x: &mut [f64]) {
            let mean = self.b_dot(x, &vec![1.0; x.len()]) / self.0.iter().sum::<f64>();
            x.iter_mut().for_each(|xi| *xi -= mean);
        }
    }

    #[test]
    fn jacobi_eigenpairs_of_a_symmetric_matrix() {
        let a = vec![
            vec![4.0, 1.0, -2.0],
            vec![1.0, 2.0, 0.5],
            vec![-2.0, 0.5, 3.0],
        ];
        let (vals, vecs) = sym_eigen(a.clone());
        assert!(vals.windows(2).all(|w| w[0] <= w[1]), "{vals:?}");
        for (j, &l) in vals.iter().enumerate() {
            for i in 0..3 {
                let av: f64 = (0..3).map(|k| a[i][k] * vecs[k][j]).sum();
                assert!((av - l * vecs[i][j]).abs() < 1e-12, "pair {j}, row {i}");
            }
        }
        // The eigenvectors are orthonormal.
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|r| vecs[r][i] * vecs[r][j]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-12, "{i} {j}");
            }
        }
        // Combined over the unit basis, the coefficients are the eigenvectors; over a scaled
        // basis, scaled.
        let unit: Vec<Vec<f64>> = (0..3)
            .map(|q| (0..3).map(|r| if r == q { 2.0 } else { 0.0 }).collect())
            .collect();
        let x = combine(&unit, &vecs);
        for (j, col) in x.iter().enumerate() {
            for (k, &v) in col.iter().enumerate() {
                assert_eq!(v, 2.0 * vecs[k][j], "{j} {k}");
            }
        }
    }

    #[test]
    fn orthonormalised_columns_are_b_orthonormal_and_deflated() {
        let sp = Diag(vec![1.0, 2.0, 0.5, 3.0, 1.5]);
        let cols = vec![
            vec![1.0, 0.0, 2.0, -1.0, 0.5],
            vec![1.0, 1.0, 1.0, 1.0, 1.0], // a constant: dropped
            vec![0.0, 1.0, 0.0, 1.0, -3.0],
        ];
        let mut seed = 0;
        let q = orthonormalise(&sp, cols.clone(), false, &mut seed).unwrap();
        assert_eq!(q.len(), 2);
        let ones = vec![1.0; 5];
        for (i, a) in q.iter().enumerate() {
            assert!(sp.b_dot(a, &ones).abs() < 1e-12);
            for (j, b) in q.iter().enumerate() {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((sp.b_dot(a, b) - want).abs() < 1e-12, "{i} {j}");
            }
        }
        // With `fill`, the constant is replaced and the basis keeps three columns.
        let q = orthonormalise(&sp, cols, true, &mut seed).unwrap();
        assert_eq!(q.len(), 3);
    }
}
