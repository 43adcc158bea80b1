//! Smoothed-aggregation algebraic multigrid (Vaněk, Mandel and Brezina 1996) for a sparse
//! symmetric positive definite matrix whose near-null space is the constants (a Laplacian with
//! a vertex fixed), as a preconditioner for conjugate gradients.
//!
//! Imports `super::{cholesky, assemble}` and `error`.
//!
//! Setup, once: strong connections `−a_ij ≥ θ √(a_ii a_jj)` (positive entries, from obtuse
//! angles, never strong); greedy aggregation in breadth-first order (a node whose strong
//! neighbours are all free starts an aggregate with them, the rest join the neighbour aggregate
//! they are most strongly tied to); the tentative prolongation `P̂` (one column per
//! aggregate, constant over it), smoothed by damped Jacobi steps `P = (I − ω D⁻¹A)ᵏ P̂`,
//! `ω = 4 / (3 ρ(D⁻¹A))`, `k = 2` by default (a smoother of higher degree for aggregates of
//! diameter ~3h keeps the two-level rate from degrading as the mesh is refined; Vaněk,
//! Brezina and Mandel 2001); the Galerkin product `A_c = Pᵀ A P`; repeated until a level is small
//! enough to factor. Apply: a symmetric V-cycle, `ν` damped-Jacobi sweeps before and after
//! (the same smoother both ways, restriction `Pᵀ`), the coarsest level solved exactly.

use faer::sparse::SparseColMatRef;

use super::cholesky::Cholesky;
use crate::error::Result;

/// A square sparse matrix in compressed rows, both triangles stored.
#[derive(Debug, Clone)]
pub struct Csr {
    pub n: usize,
    pub ptr: Vec<usize>,
    pub idx: Vec<u32>,
    pub val: Vec<f64>,
}

impl Csr {
    /// The full matrix of a symmetric one given by its lower triangle.
    pub fn from_lower(a: SparseColMatRef<'_, usize, f64>) -> Csr {
        let n = a.nrows();
        let mut count = vec![0usize; n + 1];
        for j in 0..n {
            for &i in a.symbolic().row_idx_of_col_raw(j) {
                count[i + 1] += 1;
                if i != j {
                    count[j + 1] += 1;
                }
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let nnz = count[n];
        let (mut idx, mut val) = (vec![0u32; nnz], vec![0.0; nnz]);
        for j in 0..n {
            let rows = a.symbolic().row_idx_of_col_raw(j);
            for (&i, &v) in rows.iter().zip(a.val_of_col(j)) {
                idx[fill[i]] = j as u32;
                val[fill[i]] = v;
                fill[i] += 1;
                if i != j {
                    idx[fill[j]] = i as u32;
                    val[fill[j]] = v;
                    fill[j] += 1;
                }
            }
        }
        let mut m = Csr {
            n,
            ptr: count,
            idx,
            val,
        };
        m.sort_rows();
        m
    }

    fn sort_rows(&mut self) {
        for i in 0..self.n {
            let (s, e) = (self.ptr[i], self.ptr[i + 1]);
            let mut row: Vec<(u32, f64)> = (s..e).map(|k| (self.idx[k], self.val[k])).collect();
            row.sort_by_key(|r| r.0);
            for (k, (c, v)) in (s..e).zip(row) {
                self.idx[k] = c;
                self.val[k] = v;
            }
        }
    }

    /// `y = A x`.
    pub fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            let mut s = 0.0;
            for k in self.ptr[i]..self.ptr[i + 1] {
                s += self.val[k] * x[self.idx[k] as usize];
            }
            *yi = s;
        }
    }

    /// The diagonal entries (0 where none is stored).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| {
                (self.ptr[i]..self.ptr[i + 1])
                    .find(|&k| self.idx[k] as usize == i)
                    .map_or(0.0, |k| self.val[k])
            })
            .collect()
    }

    /// The lower triangle in faer's compressed columns (for the coarsest level's factor).
    fn lower(&self) -> Result<faer::sparse::SparseColMat<usize, f64>> {
        let mut t = super::Triplets::new(true);
        for i in 0..self.n {
            for k in self.ptr[i]..self.ptr[i + 1] {
                t.push(i, self.idx[k] as usize, self.val[k]);
            }
        }
        t.build(self.n)
    }
}

/// `C = A B` for compressed-row `A` (`n × m`) and `B` (`m × p`), by Gustavson's row-wise
/// accumulation.
fn matmul(a: &Csr, b: &Csr, p: usize) -> Csr {
    let mut ptr = vec![0usize];
    let (mut idx, mut val) = (Vec::new(), Vec::new());
    let mut acc = vec![0.0; p];
    let mut mark = vec![usize::MAX; p];
    let mut cols: Vec<u32> = Vec::new();
    for i in 0..a.n {
        cols.clear();
        for ka in a.ptr[i]..a.ptr[i + 1] {
            let (j, va) = (a.idx[ka] as usize, a.val[ka]);
            for kb in b.ptr[j]..b.ptr[j + 1] {
                let c = b.idx[kb] as usize;
                if mark[c] != i {
                    mark[c] = i;
                    acc[c] = 0.0;
                    cols.push(c as u32);
                }
                acc[c] += va * b.val[kb];
            }
        }
        cols.sort_unstable();
        for &c in &cols {
            idx.push(c);
            val.push(acc[c as usize]);
        }
        ptr.push(idx.len());
    }
    Csr {
        n: a.n,
        ptr,
        idx,
        val,
    }
}

/// The transpose of an `n × m` compressed-row matrix.
fn transpose(a: &Csr, m: usize) -> Csr {
    let mut count = vec![0usize; m + 1];
    for &c in &a.idx {
        count[c as usize + 1] += 1;
    }
    for c in 0..m {
        count[c + 1] += count[c];
    }
    let mut fill = count.clone();
    let (mut idx, mut val) = (vec![0u32; a.idx.len()], vec![0.0; a.idx.len()]);
    for i in 0..a.n {
        for k in a.ptr[i]..a.ptr[i + 1] {
            let c = a.idx[k] as usize;
            idx[fill[c]] = i as u32;
            val[fill[c]] = a.val[k];
            fill[c] += 1;
        }
    }
    Csr {
        n: m,
        ptr: count,
        idx,
        val,
    }
}

/// Options of [`Multigrid::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultigridOptions {
    /// Strength threshold `θ`.
    pub theta: f64,
    /// Damped-Jacobi sweeps before and after the coarse correction.
    pub sweeps: usize,
    /// Levels of at most this many unknowns are factored.
    pub coarse_size: usize,
    /// Damped-Jacobi steps smoothing the tentative prolongation, `P = Sᵏ P̂`.
    pub prolongator_steps: usize,
}

impl Default for MultigridOptions {
    fn default() -> Self {
        MultigridOptions {
            theta: 0.08,
            sweeps: 2,
            coarse_size: 400,
            prolongator_steps: 2,
        }
    }
}

struct Level {
    a: Csr,
    inv_diag: Vec<f64>,
    /// Jacobi damping `2 / (λ_max(D⁻¹A) (1 + 1/3))`, safe for `λ ≤ λ_max`.
    omega: f64,
    /// Prolongation from the next level (`n × n_coarse`) and its transpose.
    p: Csr,
    r: Csr,
}

/// One level of a [`Multigrid`] as the GPU V-cycle uploads it: the matrix, `ω / a_ii`, the
/// prolongation from the next level and its transpose.
pub struct LevelParts<'a> {
    pub a: &'a Csr,
    pub omega_inv_diag: Vec<f64>,
    pub p: &'a Csr,
    pub r: &'a Csr,
}

/// A smoothed-aggregation hierarchy, built once for a matrix and applied as a V-cycle.
pub struct Multigrid {
    levels: Vec<Level>,
    coarse: Option<Cholesky>,
    coarse_n: usize,
    sweeps: usize,
}

/// The largest eigenvalue of `D⁻¹ A` by 20 power iterations from a fixed start (`D⁻¹A` is
/// similar to a symmetric matrix, so the estimate approaches from below; callers inflate it).
fn spectral_radius(a: &Csr, inv_diag: &[f64]) -> f64 {
    let n = a.n;
    let mut x: Vec<f64> = (0..n)
        .map(|i| 1.0 + ((i * 7919) % 13) as f64 / 13.0)
        .collect();
    let mut y = vec![0.0; n];
    let mut lambda = 1.0;
    for _ in 0..20 {
        a.apply(&x, &mut y);
        for i in 0..n {
            y[i] *= inv_diag[i];
        }
        let norm = y.iter().map(|v| v * v).sum::<f64>().sqrt();
        let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 0.0) {
            break;
        }
        lambda = norm / xn;
        for i in 0..n {
            x[i] = y[i] / norm;
        }
    }
    lambda
}

/// Breadth-first order of the matrix graph from node 0 (each component in turn).
fn bfs_order(a: &Csr) -> Vec<usize> {
    let n = a.n;
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    for s in 0..n {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        let mut head = order.len();
        order.push(s);
        while head < order.len() {
            let i = order[head];
            head += 1;
            for k in a.ptr[i]..a.ptr[i + 1] {
                let j = a.idx[k] as usize;
                if !seen[j] {
                    seen[j] = true;
                    order.push(j);
                }
            }
        }
    }
    order
}

/// Greedy aggregation over the strong graph: the aggregate of each node.
fn aggregate(a: &Csr, theta: f64) -> (Vec<u32>, usize) {
    let n = a.n;
    let d = a.diagonal();
    // Positive off-diagonal entries (obtuse angles: negative cotangent weights) never count.
    let strong = |i: usize, k: usize| {
        let j = a.idx[k] as usize;
        j != i && a.val[k] < 0.0 && -a.val[k] >= theta * (d[i] * d[j]).abs().sqrt()
    };
    const FREE: u32 = u32::MAX;
    let mut agg = vec![FREE; n];
    let mut count = 0u32;
    // Pass 1, in breadth-first order (roots spread evenly whatever the numbering): roots whose
    // strong neighbours are all free.
    for &i in &bfs_order(a) {
        if agg[i] != FREE {
            continue;
        }
        let ks = a.ptr[i]..a.ptr[i + 1];
        if ks
            .clone()
            .filter(|&k| strong(i, k))
            .all(|k| agg[a.idx[k] as usize] == FREE)
        {
            agg[i] = count;
            for k in ks.filter(|&k| strong(i, k)) {
                agg[a.idx[k] as usize] = count;
            }
            count += 1;
        }
    }
    // Pass 2: the rest join the aggregate they are most strongly tied to (pass-1 ones only).
    let first = agg.clone();
    for i in 0..n {
        if agg[i] != FREE {
            continue;
        }
        let mut best = (0.0, FREE);
        for k in a.ptr[i]..a.ptr[i + 1] {
            let j = a.idx[k] as usize;
            if strong(i, k) && first[j] != FREE && a.val[k].abs() > best.0 {
                best = (a.val[k].abs(), first[j]);
            }
        }
        agg[i] = best.1;
    }
    // Pass 3: nodes with no strong tie to an aggregate start their own.
    for i in 0..n {
        if agg[i] == FREE {
            agg[i] = count;
            count += 1;
        }
    }
    (agg, count as usize)
}

impl Multigrid {
    /// The hierarchy of the symmetric positive definite matrix `a` (lower triangle).
    pub fn new(a: SparseColMatRef<'_, usize, f64>, opts: MultigridOptions) -> Result<Multigrid> {
        let mut a = Csr::from_lower(a);
        let mut levels = Vec::new();
        while a.n > opts.coarse_size && levels.len() < 30 {
            let d = a.diagonal();
            let inv_diag: Vec<f64> = d
                .iter()
                .map(|&v| if v > 0.0 { 1.0 / v } else { 0.0 })
                .collect();
            let rho = spectral_radius(&a, &inv_diag) * 1.05;
            let (agg, nc) = aggregate(&a, opts.theta);
            if nc * 10 > a.n * 9 {
                break;
            }
            // Tentative prolongation: column `agg[i]` of row `i` holds 1/√|aggregate|.
            let mut size = vec![0usize; nc];
            agg.iter().for_each(|&g| size[g as usize] += 1);
            let tentative = Csr {
                n: a.n,
                ptr: (0..=a.n).collect(),
                idx: agg.clone(),
                val: agg
                    .iter()
                    .map(|&g| 1.0 / (size[g as usize] as f64).sqrt())
                    .collect(),
            };
            // P = (I − ω D⁻¹ A)ᵏ P̂, ω = 4 / (3ρ).
            let w = 4.0 / (3.0 * rho);
            let mut s = a.clone();
            for i in 0..s.n {
                for k in s.ptr[i]..s.ptr[i + 1] {
                    s.val[k] *= -w * inv_diag[i];
                    if s.idx[k] as usize == i {
                        s.val[k] += 1.0;
                    }
                }
            }
            let mut p = matmul(&s, &tentative, nc);
            for _ in 1..opts.prolongator_steps {
                p = matmul(&s, &p, nc);
            }
            let r = transpose(&p, nc);
            let coarse = matmul(&r, &matmul(&a, &p, nc), nc);
            let omega = 2.0 / (rho * (1.0 + 1.0 / 3.0));
            levels.push(Level {
                a,
                inv_diag,
                omega,
                p,
                r,
            });
            a = coarse;
        }
        let coarse_n = a.n;
        let coarse = if coarse_n > 0 {
            let mut m = a.lower()?;
            Some(Cholesky::new_regularized(&mut m)?.0)
        } else {
            None
        };
        Ok(Multigrid {
            levels,
            coarse,
            coarse_n,
            sweeps: opts.sweeps,
        })
    }

    /// Unknowns of each level, finest first (the last one factored).
    pub fn sizes(&self) -> Vec<usize> {
        let mut s: Vec<usize> = self.levels.iter().map(|l| l.a.n).collect();
        s.push(self.coarse_n);
        s
    }

    /// Damped-Jacobi sweeps before and after the coarse correction.
    pub fn sweeps(&self) -> usize {
        self.sweeps
    }

    /// Each level above the coarsest, finest first, as the V-cycle reads it.
    pub fn levels(&self) -> Vec<LevelParts<'_>> {
        self.levels
            .iter()
            .map(|l| LevelParts {
                a: &l.a,
                omega_inv_diag: l.inv_diag.iter().map(|d| l.omega * d).collect(),
                p: &l.p,
                r: &l.r,
            })
            .collect()
    }

    /// The coarsest level's inverse, dense and row-major (`n_c × n_c`, from its factor).
    pub fn coarse_inverse(&self) -> Vec<f64> {
        let n = self.coarse_n;
        let mut m = vec![0.0; n * n];
        for j in 0..n {
            m[j * n + j] = 1.0;
        }
        if let Some(c) = &self.coarse {
            // Column-major identity solved in place: column j of A⁻¹, which is also row j
            // (A⁻¹ is symmetric).
            c.solve_in_place(faer::MatMut::from_column_major_slice_mut(&mut m, n, n));
        }
        m
    }

    /// `z ≈ A⁻¹ r`: one V-cycle from `z = 0`.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        self.cycle(0, r, z);
    }

    fn cycle(&self, l: usize, b: &[f64], x: &mut [f64]) {
        let Some(level) = self.levels.get(l) else {
            x.copy_from_slice(b);
            if let Some(c) = &self.coarse {
                c.solve_in_place(faer::MatMut::from_column_major_slice_mut(
                    x,
                    self.coarse_n,
                    1,
                ));
            }
            return;
        };
        let n = level.a.n;
        let mut ax = vec![0.0; n];
        x.iter_mut().for_each(|v| *v = 0.0);
        let smooth = |x: &mut [f64], ax: &mut [f64]| {
            for _ in 0..self.sweeps {
                level.a.apply(x, ax);
                for i in 0..n {
                    x[i] += level.omega * level.inv_diag[i] * (b[i] - ax[i]);
                }
            }
        };
        smooth(x, &mut ax);
        level.a.apply(x, &mut ax);
        let res: Vec<f64> = (0..n).map(|i| b[i] - ax[i]).collect();
        let nc = level.r.n;
        let mut rc = vec![0.0; nc];
        level.r.apply(&res, &mut rc);
        let mut ec = vec![0.0; nc];
        self.cycle(l + 1, &rc, &mut ec);
        let mut e = vec![0.0; n];
        level.p.apply(&ec, &mut e);
        for i in 0..n {
            x[i] += e[i];
        }
        smooth(x, &mut ax);
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::solve::pcg::{pcg, sym_lower_matvec};

    /// The cotangent Laplacian of a planar hexagonal disk of `rings` rings, jittered, with
    /// vertex 0 eliminated (lower triangle).
    pub(crate) fn laplacian(rings: usize) -> faer::sparse::SparseColMat<usize, f64> {
        let (pts, tris) = crate::methods::tests::hex_disk(rings);
        let pos: Vec<[f64; 2]> = pts
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let j = ((i * 2654435761) % 1000) as f64 / 1000.0 - 0.5;
                let h = 0.2 / rings as f64;
                [q[0] + h * j, q[1] - h * j * 0.5]
            })
            .collect();
        let n = pos.len();
        let mut t = crate::solve::Triplets::new(true);
        for tri in &tris {
            for k in 0..3 {
                let (o, i, j) = (
                    tri[k] as usize,
                    tri[(k + 1) % 3] as usize,
                    tri[(k + 2) % 3] as usize,
                );
                let (a, b) = (
                    [pos[i][0] - pos[o][0], pos[i][1] - pos[o][1]],
                    [pos[j][0] - pos[o][0], pos[j][1] - pos[o][1]],
                );
                let c = 0.5 * (a[0] * b[0] + a[1] * b[1]) / (a[0] * b[1] - a[1] * b[0]).abs();
                for (r, s) in [(i, j), (j, i)] {
                    if r > 0 {
                        t.push(r - 1, r - 1, c);
                        if s > 0 {
                            t.push(r - 1, s - 1, -c);
                        }
                    }
                }
            }
        }
        t.build(n - 1).unwrap()
    }

    fn solve(
        a: &faer::sparse::SparseColMat<usize, f64>,
        mg: Option<&Multigrid>,
    ) -> (Vec<f64>, Vec<f64>, crate::solve::pcg::PcgInfo) {
        let n = a.nrows();
        let want: Vec<f64> = (0..n).map(|i| ((i * 37) % 101) as f64 / 101.0).collect();
        let mut b = vec![0.0; n];
        sym_lower_matvec(a.as_ref(), &want, &mut b);
        let mut x = vec![0.0; n];
        let info = match mg {
            Some(m) => pcg(a.as_ref(), &b, &mut x, |r, z| m.apply(r, z), 1e-10, 1000),
            None => {
                let d = Csr::from_lower(a.as_ref()).diagonal();
                pcg(
                    a.as_ref(),
                    &b,
                    &mut x,
                    |r, z| {
                        z.iter_mut()
                            .zip(r)
                            .zip(&d)
                            .for_each(|((z, r), d)| *z = r / d)
                    },
                    1e-10,
                    5000,
                )
            }
        };
        (x, want, info)
    }

    /// On a 64 times larger disk the multigrid-preconditioned CG needs at most twice the
    /// iterations, where Jacobi-preconditioned CG needs several times more than it; both reach
    /// the solution.
    #[test]
    fn iterations_grow_far_slower_than_jacobis() {
        let mut counts = Vec::new();
        for rings in [12, 48, 96] {
            let a = laplacian(rings);
            let mg = Multigrid::new(a.as_ref(), MultigridOptions::default()).unwrap();
            let (x, want, info) = solve(&a, Some(&mg));
            assert!(info.converged, "{rings} rings: {info:?}");
            let err = x
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-6, "{rings} rings: error {err}");
            let (_, _, jac) = solve(&a, None);
            assert!(jac.converged);
            counts.push((a.nrows(), mg.sizes(), info.iterations, jac.iterations));
        }
        let (first, last) = (counts[0].2, counts[counts.len() - 1].2);
        assert!(last <= 2 * first.max(8), "{counts:?}");
        assert!(counts[counts.len() - 1].3 > 3 * last, "{counts:?}");
    }

    #[test]
    fn the_galerkin_product_matches_a_dense_one() {
        let a = Csr::from_lower(laplacian(4).as_ref());
        let (agg, nc) = aggregate(&a, 0.08);
        let p = Csr {
            n: a.n,
            ptr: (0..=a.n).collect(),
            idx: agg,
            val: vec![1.0; a.n],
        };
        let c = matmul(&transpose(&p, nc), &matmul(&a, &p, nc), nc);
        let mut dense = vec![vec![0.0; nc]; nc];
        for i in 0..a.n {
            for k in a.ptr[i]..a.ptr[i + 1] {
                dense[p.idx[i] as usize][p.idx[a.idx[k] as usize] as usize] += a.val[k];
            }
        }
        for i in 0..nc {
            for k in c.ptr[i]..c.ptr[i + 1] {
                let j = c.idx[k] as usize;
                assert!((c.val[k] - dense[i][j]).abs() < 1e-12);
                dense[i][j] = 0.0;
            }
        }
        assert!(dense.iter().flatten().all(|v| v.abs() < 1e-12));
    }
}
