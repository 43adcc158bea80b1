//! Preconditioned conjugate gradients for a sparse symmetric positive definite system stored as
//! its lower triangle: `x ← A⁻¹ b` to a relative residual `‖b − A x‖ / ‖b‖ ≤ tol`.
//!
//! Imports nothing of the crate.
//!
//! The step uses the Polak–Ribière form `β = rₖ₊₁ᵀ(zₖ₊₁ − zₖ) / rₖᵀzₖ` (flexible CG, Notay
//! 2000), which converges as Hestenes and Stiefel's (1952) for a fixed symmetric
//! preconditioner and keeps converging for one that is only approximately so.

use faer::sparse::SparseColMatRef;

/// How a CG solve ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PcgInfo {
    pub iterations: usize,
    /// `‖b − A x‖ / ‖b‖` of the returned `x` (recomputed, not the recursive estimate).
    pub relative_residual: f64,
    pub converged: bool,
}

/// `y = A x` for a symmetric `A` given by its lower triangle (every entry on or below the
/// diagonal once).
pub fn sym_lower_matvec(a: SparseColMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..a.ncols() {
        let rows = a.symbolic().row_idx_of_col_raw(j);
        let vals = a.val_of_col(j);
        let xj = x[j];
        let mut acc = 0.0;
        for (&i, &v) in rows.iter().zip(vals) {
            y[i] += v * xj;
            if i != j {
                acc += v * x[i];
            }
        }
        y[j] += acc;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `A x = b` from the start `x`, with `precond(r, z)` applying `z ≈ A⁻¹ r`, until the
/// relative residual is at most `tol` or `max_iter` iterations have run.
pub fn pcg(
    a: SparseColMatRef<'_, usize, f64>,
    b: &[f64],
    x: &mut [f64],
    mut precond: impl FnMut(&[f64], &mut [f64]),
    tol: f64,
    max_iter: usize,
) -> PcgInfo {
    let n = b.len();
    let bnorm = dot(b, b).sqrt();
    if bnorm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return PcgInfo {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    let mut r = vec![0.0; n];
    sym_lower_matvec(a, x, &mut r);
    r.iter_mut().zip(b).for_each(|(ri, bi)| *ri = bi - *ri);
    let mut z = vec![0.0; n];
    precond(&r, &mut z);
    let mut d = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut z_old = z.clone();
    let mut iterations = 0;
    while iterations < max_iter && dot(&r, &r).sqrt() > tol * bnorm {
        sym_lower_matvec(a, &d, &mut q);
        let dq = dot(&d, &q);
        if !(dq > 0.0) {
            break;
        }
        let alpha = rz / dq;
        for i in 0..n {
            x[i] += alpha * d[i];
            r[i] -= alpha * q[i];
        }
        iterations += 1;
        std::mem::swap(&mut z, &mut z_old);
        precond(&r, &mut z);
        let rz_new = dot(&r, &z);
        let beta = ((rz_new - dot(&r, &z_old)) / rz).max(0.0);
        rz = rz_new;
        for i in 0..n {
            d[i] = z[i] + beta * d[i];
        }
    }
    sym_lower_matvec(a, x, &mut r);
    let res = r
        .iter()
        .zip(b)
        .map(|(ri, bi)| (bi - ri) * (bi - ri))
        .sum::<f64>()
        .sqrt()
        / bnorm;
    PcgInfo {
        iterations,
        relative_residual: res,
        converged: res <= tol,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Triplets;

    /// The 1D Laplacian with a Dirichlet end: CG without a preconditioner solves it exactly in
    /// `n` steps; the solution of `A x = A x*` is `x*`.
    #[test]
    fn solves_a_laplacian() {
        let n = 60;
        let mut t = Triplets::new(true);
        for i in 0..n {
            t.push(i, i, 2.0);
            if i + 1 < n {
                t.push(i + 1, i, -1.0);
            }
        }
        let a = t.build(n).unwrap();
        let want: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
        let mut b = vec![0.0; n];
        sym_lower_matvec(a.as_ref(), &want, &mut b);
        let mut x = vec![0.0; n];
        let info = pcg(
            a.as_ref(),
            &b,
            &mut x,
            |r, z| z.copy_from_slice(r),
            1e-12,
            200,
        );
        assert!(info.converged, "{info:?}");
        assert!(info.iterations <= n);
        for (xi, wi) in x.iter().zip(&want) {
            assert!((xi - wi).abs() < 1e-9, "{xi} {wi}");
        }
        // The exact inverse as preconditioner: one step.
        let chol = crate::solve::Cholesky::new(a.as_ref()).unwrap();
        let mut x = vec![0.0; n];
        let info = pcg(
            a.as_ref(),
            &b,
            &mut x,
            |r, z| {
                z.copy_from_slice(r);
                let mut m = faer::MatMut::from_column_major_slice_mut(z, n, 1);
                chol.solve_in_place(m.as_mut());
            },
            1e-12,
            200,
        );
        assert!(info.converged && info.iterations == 1, "{info:?}");
    }
}
