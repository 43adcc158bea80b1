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
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

use crate::error::{Error, Result};

/// A sparse symmetric positive definite factorisation, reusable for many right-hand sides.
pub struct Cholesky {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    n: usize,
}

/// AMD ordering (Amestoy, Davis and Duff 1996) of the graph on `n` nodes with edges `edges`
/// (either direction, repeats and loops allowed): `order[k]` is the node eliminated `k`-th.
pub fn amd_order(n: usize, edges: &[(u32, u32)]) -> Result<Vec<usize>> {
    // Lower-triangle pattern, column by column (unsorted, with repeats: AMD accepts both).
    let mut col_ptr = vec![0usize; n + 1];
    for &(a, b) in edges {
        if a != b {
            col_ptr[a.min(b) as usize + 1] += 1;
        }
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    let mut fill = col_ptr.clone();
    let mut row_idx = vec![0usize; col_ptr[n]];
    for &(a, b) in edges {
        if a != b {
            let j = a.min(b) as usize;
            row_idx[fill[j]] = a.max(b) as usize;
            fill[j] += 1;
        }
    }
    let pattern = SymbolicSparseColMatRef::new_unsorted_checked(n, n, &col_ptr, None, &row_idx);
    let (mut perm, mut inv) = (vec![0usize; n], vec![0usize; n]);
    let req = faer::sparse::linalg::amd::order_maybe_unsorted_scratch::<usize>(n, row_idx.len());
    let mut buf =
        MemBuffer::try_new(req).map_err(|_| Error::Solver("out of memory in AMD".into()))?;
    faer::sparse::linalg::amd::order_maybe_unsorted(
        &mut perm,
        &mut inv,
        pattern,
        Default::default(),
        MemStack::new(&mut buf),
    )
    .map_err(|e| Error::Solver(format!("AMD ordering failed: {e:?}")))?;
    Ok(perm)
}

/// The elimination order of the unknowns `per · v + o` (`o < per`) of the nodes `v` in
/// `order`, node by node, where `free` numbers them (pinned ones are left out): an AMD order of
/// a mesh's vertices serves a system over `per` unknowns per vertex without ordering the
/// `per²`-times larger graph.
pub fn expand_order(
    order: &[usize],
    per: usize,
    free: impl Fn(usize) -> Option<usize>,
) -> Vec<usize> {
    let mut out = Vec::with_capacity(order.len() * per);
    for &v in order {
        out.extend((0..per).filter_map(|o| free(per * v + o)));
    }
    out
}

impl Cholesky {
    /// Symbolic analysis and numeric factorisation of the lower triangle of `a`.
    pub fn new(a: SparseColMatRef<'_, usize, f64>) -> Result<Cholesky> {
        Cholesky::with_order(a, None)
    }

    /// [`Cholesky::new`] with a given elimination order (`order[k]`: the unknown eliminated
    /// `k`-th; see [`expand_order`]) instead of AMD on `a`.
    pub fn with_order(
        a: SparseColMatRef<'_, usize, f64>,
        order: Option<&[usize]>,
    ) -> Result<Cholesky> {
        let n = a.nrows();
        let inv: Vec<usize> = match order {
            Some(o) => {
                let mut inv = vec![usize::MAX; n];
                for (k, &i) in o.iter().enumerate() {
                    if i >= n || inv[i] != usize::MAX {
                        return Err(Error::Solver(
                            "elimination order is not a permutation".into(),
                        ));
                    }
                    inv[i] = k;
                }
                if o.len() != n {
                    return Err(Error::Solver(
                        "elimination order is not a permutation".into(),
                    ));
                }
                inv
            }
            None => Vec::new(),
        };
        let ordering = match order {
            Some(o) => SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(o, &inv, n)),
            None => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(
            a.symbolic(),
            Side::Lower,
            ordering,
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
        Cholesky::new_regularized_with(a, None)
    }

    /// [`Cholesky::new_regularized`] with a given elimination order ([`Cholesky::with_order`]).
    pub fn new_regularized_with(
        a: &mut SparseColMat<usize, f64>,
        order: Option<&[usize]>,
    ) -> Result<(Cholesky, f64)> {
        match Cholesky::with_order(a.as_ref(), order) {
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
                Ok((Cholesky::with_order(a.as_ref(), order)?, eps))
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

    /// A `w × w` grid's vertices with two unknowns each, coupled in 2 × 2 blocks along the
    /// grid's edges and diagonals (the pattern of LSCM): ordered vertex by vertex from the
    /// vertices' AMD order, the factor fills no more than with AMD on the whole matrix (the
    /// reversed permutation would fill far more), and solves the same system.
    #[test]
    fn a_vertex_order_serves_two_unknowns_a_vertex() {
        let w = 30u32;
        let v = |i: u32, j: u32| j * w + i;
        let mut edges = Vec::new();
        for j in 0..w {
            for i in 0..w {
                if i + 1 < w {
                    edges.push((v(i, j), v(i + 1, j)));
                }
                if j + 1 < w {
                    edges.push((v(i, j), v(i, j + 1)));
                }
                if i + 1 < w && j + 1 < w {
                    edges.push((v(i, j), v(i + 1, j + 1)));
                }
            }
        }
        let n = (w * w) as usize;
        let mut t = Triplets::new(true);
        let mut deg = vec![0.0; n];
        for &(a, b) in &edges {
            let (a, b) = (a as usize, b as usize);
            deg[a] += 1.0;
            deg[b] += 1.0;
            for (p, q, x) in [(0, 0, -1.0), (1, 1, -1.0), (0, 1, 0.25), (1, 0, -0.25)] {
                let (r, c) = (2 * a.max(b) + p, 2 * a.min(b) + q);
                t.push(r, c, x);
            }
        }
        for (i, d) in deg.iter().enumerate() {
            t.push(2 * i, 2 * i, d + 1.0);
            t.push(2 * i + 1, 2 * i + 1, d + 1.0);
        }
        let a = t.build(2 * n).unwrap();
        let amd = Cholesky::new(a.as_ref()).unwrap();
        let order = amd_order(n, &edges).unwrap();
        let mut seen = vec![false; n];
        for &i in &order {
            assert!(!seen[i]);
            seen[i] = true;
        }
        let by_vertex =
            Cholesky::with_order(a.as_ref(), Some(&expand_order(&order, 2, Some))).unwrap();
        assert!(
            by_vertex.factor_nnz() as f64 <= 1.1 * amd.factor_nnz() as f64,
            "{} against {}",
            by_vertex.factor_nnz(),
            amd.factor_nnz()
        );
        let mut b1 = faer::Mat::<f64>::from_fn(2 * n, 1, |i, _| (i % 7) as f64);
        let mut b2 = b1.clone();
        amd.solve_in_place(b1.as_mut());
        by_vertex.solve_in_place(b2.as_mut());
        for i in 0..2 * n {
            assert!((b1[(i, 0)] - b2[(i, 0)]).abs() < 1e-10 * (1.0 + b1[(i, 0)].abs()));
        }
        // Not a permutation: refused.
        assert!(Cholesky::with_order(a.as_ref(), Some(&[0, 0])).is_err());
    }
}
