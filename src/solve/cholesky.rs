//! Sparse Cholesky (`A = L Lᵀ`, faer's supernodal/simplicial with AMD ordering) and sparse LU,
//! factored once and reused: the symbolic analysis is kept so refactoring with new values of the
//! same pattern is numeric only.
//!
//! Imports only `error`.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMat, SparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Error, Result};

/// A sparse symmetric positive definite factorisation, reusable for many right-hand sides.
pub struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    n: usize,
}

impl Cholesky {
    /// Symbolic analysis and numeric factorisation of the lower triangle of `a`.
    pub fn new(a: SparseColMatRef<'_, usize, f64>) -> Result<Cholesky> {
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| Error::Solver(format!("symbolic Cholesky failed: {e:?}")))?;
        let mut c = Cholesky {
            values: vec![0.0; symbolic.len_val()],
            n: a.nrows(),
            symbolic,
        };
        c.refactor(a)?;
        Ok(c)
    }

    /// Numeric factorisation of a matrix with the pattern given to [`Cholesky::new`].
    pub fn refactor(&mut self, a: SparseColMatRef<'_, usize, f64>) -> Result<()> {
        let par = Par::Seq;
        let req = self
            .symbolic
            .factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut buf = MemBuffer::try_new(req)
            .map_err(|_| Error::Solver("out of memory in Cholesky".into()))?;
        self.symbolic
            .factorize_numeric_llt(
                &mut self.values,
                a,
                Side::Lower,
                LltRegularization::default(),
                par,
                MemStack::new(&mut buf),
                Default::default(),
            )
            .map_err(|e| {
                Error::Solver(format!(
                    "Cholesky factorisation failed (matrix not positive definite): {e:?}"
                ))
            })?;
        Ok(())
    }

    /// Factors `a`; if it is only semidefinite (components of degenerate triangles), retries
    /// with `ε I` added, `ε = 1e-12 max_i a_ii`, and returns the `ε` used.
    pub fn new_regularized(a: &mut SparseColMat<usize, f64>) -> Result<(Cholesky, f64)> {
        match Cholesky::new(a.as_ref()) {
            Ok(c) => Ok((c, 0.0)),
            Err(first) => {
                let n = a.ncols();
                let mut dmax = 0.0f64;
                for j in 0..n {
                    let rows = a.as_ref().symbolic().row_idx_of_col_raw(j);
                    let vals = a.as_ref().val_of_col(j);
                    for (r, v) in rows.iter().zip(vals) {
                        if *r == j {
                            dmax = dmax.max(v.abs());
                        }
                    }
                }
                let eps = 1e-12 * if dmax > 0.0 { dmax } else { 1.0 };
                let mut has_diag = vec![false; n];
                for j in 0..n {
                    let rows: Vec<usize> = a.as_ref().symbolic().row_idx_of_col_raw(j).to_vec();
                    let vals = a.val_of_col_mut(j);
                    for (r, v) in rows.iter().zip(vals.iter_mut()) {
                        if *r == j {
                            *v += eps;
                            has_diag[j] = true;
                        }
                    }
                }
                if has_diag.iter().any(|d| !d) {
                    return Err(first);
                }
                Ok((Cholesky::new(a.as_ref())?, eps))
            }
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves `A X = B` in place for all columns of `rhs`.
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        let par = Par::Seq;
        let req = self
            .symbolic
            .solve_in_place_scratch::<f64>(rhs.ncols(), par);
        let mut buf = MemBuffer::new(req);
        LltRef::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut buf),
        );
    }

    /// Solves `A X = B` and then refines `steps` times: `r = B − A X` accumulated in
    /// double-double arithmetic (error-free products and sums, Ogita, Rump and Oishi 2005), then
    /// `X += A⁻¹ r` — mixed-precision iterative refinement (Wilkinson 1963), which brings the
    /// forward error of ill-conditioned systems (long winding boundaries, near-flat meshes) down
    /// to rounding level as long as `cond(A) · 2⁻⁵³ ≪ 1`. `a` is the lower triangle the factor
    /// was built from.
    pub fn solve_refined(
        &self,
        a: SparseColMatRef<'_, usize, f64>,
        mut rhs: MatMut<'_, f64>,
        steps: usize,
    ) {
        let b = rhs.to_owned();
        self.solve_in_place(rhs.rb_mut());
        for _ in 0..steps {
            let mut r = b.clone();
            sym_lower_residual_dd(a, rhs.rb(), r.as_mut());
            self.solve_in_place(r.as_mut());
            for j in 0..rhs.ncols() {
                for i in 0..rhs.nrows() {
                    rhs[(i, j)] += r[(i, j)];
                }
            }
        }
    }

    /// Nonzeros of the factor.
    pub fn factor_nnz(&self) -> usize {
        self.values.len()
    }
}

/// `r −= A x` for a symmetric `A` stored as its lower triangle.
pub fn sym_lower_matvec_sub(
    a: SparseColMatRef<'_, usize, f64>,
    x: faer::MatRef<'_, f64>,
    mut r: MatMut<'_, f64>,
) {
    for j in 0..a.ncols() {
        let rows = a.symbolic().row_idx_of_col_raw(j);
        let vals = a.val_of_col(j);
        for (&i, &v) in rows.iter().zip(vals) {
            for c in 0..x.ncols() {
                r[(i, c)] -= v * x[(j, c)];
                if i != j {
                    r[(j, c)] -= v * x[(i, c)];
                }
            }
        }
    }
}

/// `r ← r − A x` for a symmetric `A` stored as its lower triangle, accumulated in
/// double-double (TwoProduct by FMA, TwoSum) and rounded once at the end.
pub fn sym_lower_residual_dd(
    a: SparseColMatRef<'_, usize, f64>,
    x: faer::MatRef<'_, f64>,
    mut r: MatMut<'_, f64>,
) {
    #[inline]
    fn add(hi: &mut f64, lo: &mut f64, p: f64, e: f64) {
        // (hi, lo) += (p, e) with an error-free TwoSum on the leading parts.
        let s = *hi + p;
        let bb = s - *hi;
        let err = (*hi - (s - bb)) + (p - bb);
        *hi = s;
        *lo += err + e;
    }
    for c in 0..x.ncols() {
        let mut hi: Vec<f64> = (0..r.nrows()).map(|i| r[(i, c)]).collect();
        let mut lo = vec![0.0; r.nrows()];
        for j in 0..a.ncols() {
            let rows = a.symbolic().row_idx_of_col_raw(j);
            let vals = a.val_of_col(j);
            for (&i, &v) in rows.iter().zip(vals) {
                let p = -v * x[(j, c)];
                add(&mut hi[i], &mut lo[i], p, (-v).mul_add(x[(j, c)], -p));
                if i != j {
                    let p = -v * x[(i, c)];
                    add(&mut hi[j], &mut lo[j], p, (-v).mul_add(x[(i, c)], -p));
                }
            }
        }
        for i in 0..r.nrows() {
            r[(i, c)] = hi[i] + lo[i];
        }
    }
}

/// A sparse LU factorisation for non-symmetric systems (mean-value and shape-preserving Tutte).
pub struct SparseLu {
    lu: faer::sparse::linalg::solvers::Lu<usize, f64>,
}

impl SparseLu {
    pub fn new(a: &SparseColMat<usize, f64>) -> Result<SparseLu> {
        let lu = a
            .sp_lu()
            .map_err(|e| Error::Solver(format!("sparse LU failed: {e:?}")))?;
        Ok(SparseLu { lu })
    }
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) {
        use faer::linalg::solvers::Solve;
        self.lu.solve_in_place(rhs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::Triplets;

    #[test]
    fn solves_a_1d_laplacian() {
        let n = 50;
        let mut t = Triplets::new(true);
        for i in 0..n {
            t.push(i, i, 2.0);
            if i + 1 < n {
                t.push(i + 1, i, -1.0);
                t.push(i, i + 1, -1.0);
            }
        }
        let a = t.build(n).unwrap();
        let c = Cholesky::new(a.as_ref()).unwrap();
        // A x = e_0 has x_i = (n - i) / (n + 1).
        let mut b = faer::Mat::<f64>::zeros(n, 1);
        b[(0, 0)] = 1.0;
        c.solve_in_place(b.as_mut());
        for i in 0..n {
            let exact = (n - i) as f64 / (n + 1) as f64;
            assert!((b[(i, 0)] - exact).abs() < 1e-13);
        }
    }

    #[test]
    fn rejects_indefinite() {
        let mut t = Triplets::new(true);
        t.push(0, 0, 1.0);
        t.push(1, 1, -1.0);
        let a = t.build(2).unwrap();
        assert!(Cholesky::new(a.as_ref()).is_err());
    }
}
