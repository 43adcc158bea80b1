//! Spectral conformal parameterization (Mullen, Tong, Alliez and Desbrun 2008).
//!
//! Imports `super::spec`, `super::options`, `super::lscm` (the conformal Hessian), `geometry`,
//! `solve` (Cholesky and the block eigensolver) and `error`; never `gpu`, `atlas` or the CLI.
//!
//! Free-boundary conformal map as the first non-trivial solution of the generalised eigenproblem
//!
//! ```text
//! L_C x = λ B x,   x ⟂_B constants,
//! ```
//!
//! i.e. the minimiser of `xᵀ L_C x / xᵀ B x` over maps B-orthogonal to the constants. `L_C` is
//! the 2n × 2n Hessian of LSCM's conformal energy `E_C = ½ xᵀ L_C x = ½ E_D − A_uv`
//! ([`super::lscm`], unknowns `u_i` at `2i`, `v_i` at `2i + 1`) with no pins: positive
//! semidefinite, null space the constants `(u, v) = (c₁, c₂)` (plus, on a developable mesh, the
//! maps `a z` of its isometric flattening `z`, which are then the answer, with `λ = 0`).
//!
//! `B` is the *lumped* boundary mass matrix, the same for `u` and `v`: `B_ii = (ℓ₋ + ℓ₊) / (2 ℓ̄)`
//! on boundary vertices (half the 3D lengths of the two boundary edges at `i`, divided by the mean
//! boundary edge length `ℓ̄`), 0 inside. Lumped rather than consistent because a diagonal `B`
//! makes the deflation and the B-inner products of the iteration trivial, and both discretise
//! the same integral `∫_∂ |x|² ds / ℓ̄`. Length weights (rather than the paper's plain boundary
//! indicator) make that integral independent of how the boundary is sampled; dividing by `ℓ̄`
//! keeps `B`, `λ` and the residual dimensionless (invariant under scaling the mesh), and `B` is
//! the paper's indicator on a uniformly sampled boundary.
//!
//! Solver. `L_C` is singular, so it is not shifted (`L_C + σB` would need `σ` far below
//! `λ₃`, which can be as small as `1e-9 ‖L_C‖∞`, to separate the eigenvalues) but factored once
//! (sparse Cholesky) as `K`, `L_C` without the rows and columns of one boundary vertex: for `f`
//! in the range of `L_C` (its `u` entries and its `v` entries each sum to zero), `K y = f` with
//! that vertex at 0 solves `L_C y = f`, and deflated `y = L_C⁺ f`. `K` is definite unless the
//! mesh is developable (the maps `a (z − z_pin)` are then singular directions of `K`,
//! regularised by [`Cholesky::new_regularized`]; they are the answer, and inverse iteration
//! finds them at once). The iteration keeps a block `X` of six vectors (three eigenvalue pairs:
//! `(u, v)` and `(−v, u)` have the same energy and B-norm, so eigenvalues come in equal pairs,
//! and the bottom of the spectrum of near-developable meshes is nearly four-fold), B-orthonormal
//! and B-orthogonal to the constants (modified Gram–Schmidt, two passes, deflating the
//! constants explicitly in each):
//!
//! 1. `X₀`: the coordinate functions `(x, 0), (0, x), (y, 0), …`, whose span (modulo the
//!    constants) is invariant under rigid motions and relabelling; `X₁`: Rayleigh–Ritz on `L_C⁺ B X₀` (inverse iteration, which
//!    also makes the block discrete-harmonic inside).
//! 2. Then, with the Ritz pairs `(θ_j, x_j)` and residuals `r_j = L_C x_j − θ_j B x_j`, the
//!    corrections `d_j = L_C⁺ r_j` (boundary rows of `r_j`; the interior ones are rounding) and
//!    Rayleigh–Ritz on `span{X, D}` (up to twelve vectors), keeping the lowest six. The span
//!    contains `L_C⁺ B X`, so a step is at least one of block inverse iteration (the first pair
//!    converges like `(λ₁ / λ₇)ᵏ`), and its fixed points are the exact eigenvectors whatever the
//!    regularisation of `K`.
//!
//! It stops when the lowest Ritz pair `(λ, x)` has the residual
//! `‖L_C x − λ B x‖₂ / (‖L_C‖∞ ‖x‖_B) ≤ tol`, `‖L_C‖∞` the largest absolute row sum of `L_C`
//! (an upper bound on its 2-norm) and `‖x‖_B = sqrt(xᵀBx)`, *and* the correction has settled:
//! `δ = ‖d₀ − P d₀‖_B / ‖x‖_B`, `P` the B-projection onto the lowest Ritz pair, is at most `tol`,
//! or at most `√tol` and less than halved by the last step (its rounding floor, about
//! `ε ‖L_C‖∞ / (λ₃ − λ₁)`, large when `λ₃` is close to `λ₁`). `δ` is the error of `x` along the
//! other eigenvectors, weighted by `1 − λ₁/λ_i`; the residual alone does not tell apart
//! eigenvectors of small, nearly equal eigenvalues (a vector of the second pair can have a
//! residual below 1e-8).
//!
//! The result is scaled so its UV area equals the 3D area, translated so its area centroid is at
//! the origin, and rotated so the principal axis of its area second moments lies along `u`, with
//! the third moment of the triangle centroids along `u` non-negative. The lowest eigenvector
//! cannot be orientation-reversing (its mirror image `(u, −v)` has the same B-norm and energy
//! `½E_D + A_uv`, lower if `A_uv < 0`); a non-positive signed area is reported as a solver error.

use faer::Mat;

use super::Prepared;
use super::options::UnwrapOptions;
use super::spec::{Ctx, Detail, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::cholesky::sym_lower_matvec_sub;
use crate::solve::eigen::{BSpace, combine, orthonormalise, sym_eigen};
use crate::solve::{Cholesky, Layout, Triplets};

/// SCP options.
#[derive(Debug, Clone)]
pub struct ScpOptions {
    /// Stop at generalised eigen-residual `‖L_C x − λ B x‖₂ / (‖L_C‖∞ ‖x‖_B)` at most this
    /// (and a settled correction, module docs).
    pub tol: f64,
    /// Iterations (block solves) before giving up with [`Error::Solver`].
    pub max_iterations: usize,
}

impl Default for ScpOptions {
    fn default() -> Self {
        ScpOptions {
            tol: 1e-8,
            max_iterations: 100,
        }
    }
}

/// The SCP result.
#[derive(Debug, Clone)]
pub struct Scp {
    pub uv: Vec<[f64; 2]>,
    /// `λ`, the Rayleigh quotient `xᵀ L_C x / xᵀ B x` of the map (dimensionless, see the module).
    pub eigenvalue: f64,
    /// The generalised eigen-residual reached (module docs).
    pub residual: f64,
    /// Rayleigh–Ritz steps, one block solve each (plus the correction solve of the last
    /// stopping test).
    pub iterations: usize,
    /// `δ`, the last correction (module docs): about the relative error of the eigenvector.
    pub correction: f64,
}

/// Vectors in the block (three eigenvalue pairs).
const BLOCK: usize = 6;

/// Free unknowns, the boundary mass and the constants of the problem.
struct Problem {
    /// Lower triangle of `L_C` on the free unknowns.
    l: faer::sparse::SparseColMat<usize, f64>,
    /// Diagonal of `B` on the free unknowns.
    b: Vec<f64>,
    /// Whether free unknown `r` is a `u` (else a `v`).
    is_u: Vec<bool>,
    /// `Σ B_rr` over the `u` unknowns (the same over the `v` unknowns).
    b_sum: f64,
    l_norm: f64,
}

impl BSpace for Problem {
    fn dim(&self) -> usize {
        self.b.len()
    }

    fn b_dot(&self, x: &[f64], y: &[f64]) -> f64 {
        self.b
            .iter()
            .zip(x)
            .zip(y)
            .map(|((b, x), y)| b * x * y)
            .sum()
    }

    /// Makes `x` B-orthogonal to the constants `(1, 0)` and `(0, 1)`.
    fn deflate(&self, x: &mut [f64]) {
        let (mut su, mut sv) = (0.0, 0.0);
        for ((&b, &xi), &u) in self.b.iter().zip(x.iter()).zip(&self.is_u) {
            if u {
                su += b * xi;
            } else {
                sv += b * xi;
            }
        }
        let (mu, mv) = (su / self.b_sum, sv / self.b_sum);
        for (xi, &u) in x.iter_mut().zip(&self.is_u) {
            *xi -= if u { mu } else { mv };
        }
    }
}

impl Problem {
    /// `L_C x` for every column.
    fn apply_l(&self, cols: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let m = self.b.len();
        let x = Mat::<f64>::from_fn(m, cols.len(), |i, j| cols[j][i]);
        let mut r = Mat::<f64>::zeros(m, cols.len());
        sym_lower_matvec_sub(self.l.as_ref(), x.as_ref(), r.as_mut());
        (0..cols.len())
            .map(|j| (0..m).map(|i| -r[(i, j)]).collect())
            .collect()
    }
}

/// Spectral conformal parameterization of a connected mesh with boundary (module docs).
pub fn scp(p: &Prepared, opts: &ScpOptions) -> Result<Scp> {
    let n = p.mesh.num_vertices();
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    if !(opts.tol > 0.0) || opts.max_iterations == 0 {
        return Err(Error::Invalid(format!(
            "SCP needs tol > 0 and max_iterations > 0; got {} and {}",
            opts.tol, opts.max_iterations
        )));
    }
    // B spans 2·nb − 2 directions besides the constants; the block needs BLOCK of them.
    let nb: usize = p.topo.boundary_loops.iter().map(Vec::len).sum();
    if 2 * nb < BLOCK + 2 {
        return Err(Error::Invalid(format!(
            "SCP needs at least {} boundary vertices (this mesh has {nb}); use lscm",
            (BLOCK + 2).div_ceil(2)
        )));
    }
    if p.topo.components.len() > 1 {
        return Err(Error::Invalid(format!(
            "SCP maps one connected component; this mesh has {}",
            p.topo.components.len()
        )));
    }
    // Vertices in no triangle carry no energy: they are left out and put at the origin.
    let mut used = vec![false; n];
    for t in &p.mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let layout = Layout::new(
        2 * n,
        (0..n)
            .filter(|&i| !used[i])
            .flat_map(|i| [2 * i, 2 * i + 1]),
    );
    let m = layout.free;

    // Lumped boundary mass, normalised by the mean boundary edge length.
    let mut bv = vec![0.0; n];
    let (mut total, mut edges) = (0.0, 0usize);
    for lp in &p.topo.boundary_loops {
        for k in 0..lp.len() {
            let (i, j) = (lp[k] as usize, lp[(k + 1) % lp.len()] as usize);
            let len = super::dist3(p.mesh.positions[i], p.mesh.positions[j]);
            bv[i] += 0.5 * len;
            bv[j] += 0.5 * len;
            total += len;
            edges += 1;
        }
    }
    let mean_len = total / edges.max(1) as f64;
    if !(mean_len > 0.0 && mean_len.is_finite()) {
        return Err(Error::Invalid(
            "SCP needs a boundary of positive, finite length".into(),
        ));
    }
    let mut b = vec![0.0; m];
    let mut is_u = vec![false; m];
    for i in 0..n {
        for o in 0..2 {
            if let Some(r) = layout.get(2 * i + o) {
                b[r] = bv[i] / mean_len;
                is_u[r] = o == 0;
            }
        }
    }
    let b_sum: f64 = b
        .iter()
        .zip(&is_u)
        .filter(|(_, u)| **u)
        .map(|(b, _)| b)
        .sum();

    // L_C, assembled as in LSCM (Dirichlet part minus the signed-area part), no pins.
    let mut trip = Triplets::new(true);
    super::lscm::conformal_hessian(p, |r, c, val| {
        if let (Some(rr), Some(cc)) = (layout.get(r), layout.get(c)) {
            trip.push(rr, cc, val);
        }
    });
    let l = trip.build(m)?;
    let mut row_sum = vec![0.0f64; m];
    for j in 0..m {
        let rows = l.as_ref().symbolic().row_idx_of_col_raw(j);
        for (&i, &v) in rows.iter().zip(l.as_ref().val_of_col(j)) {
            row_sum[i] += v.abs();
            if i != j {
                row_sum[j] += v.abs();
            }
        }
    }
    let l_norm = row_sum.iter().fold(0.0f64, |a, &x| a.max(x));
    if !(l_norm > 0.0 && l_norm.is_finite()) {
        return Err(Error::Solver(
            "SCP: the conformal energy matrix is zero or not finite".into(),
        ));
    }
    // K: L_C without the rows and columns of one boundary vertex (module docs).
    let pin = p.topo.boundary_loops[0][0] as usize;
    let (Some(pu), Some(pv)) = (layout.get(2 * pin), layout.get(2 * pin + 1)) else {
        return Err(Error::Solver("SCP: boundary vertex in no triangle".into()));
    };
    let kl = Layout::new(m, [pu, pv]);
    let mut kt = Triplets::new(true);
    for j in 0..m {
        let rows = l.as_ref().symbolic().row_idx_of_col_raw(j);
        for (&i, &v) in rows.iter().zip(l.as_ref().val_of_col(j)) {
            if let (Some(ki), Some(kj)) = (kl.get(i), kl.get(j)) {
                kt.push(ki, kj, v);
            }
        }
    }
    let mut k = kt.build(kl.free)?;
    drop(kt);
    let (chol, _eps) = Cholesky::new_regularized(&mut k).map_err(|e| {
        Error::Solver(format!(
            "SCP: the conformal energy matrix with one vertex pinned is not positive definite \
             ({e}); is the component connected?"
        ))
    })?;
    let pr = Problem {
        l,
        b,
        is_u,
        b_sum,
        l_norm,
    };
    // y = L_C⁺ f for right-hand sides f with zero sum over the u and over the v unknowns: the
    // pinned solve, then deflated.
    let solve = |cols: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        let mut rhs = Mat::<f64>::zeros(kl.free, cols.len());
        for (j, c) in cols.iter().enumerate() {
            for (i, &f) in c.iter().enumerate() {
                if let Some(ki) = kl.get(i) {
                    rhs[(ki, j)] = f;
                }
            }
        }
        chol.solve_in_place(rhs.as_mut());
        (0..cols.len())
            .map(|j| {
                let mut y: Vec<f64> = (0..m)
                    .map(|i| kl.get(i).map_or(0.0, |ki| rhs[(ki, j)]))
                    .collect();
                pr.deflate(&mut y);
                y
            })
            .collect()
    };

    // Start block: the coordinate functions, in u and in v.
    let mut start = Vec::with_capacity(BLOCK);
    for c in 0..3 {
        for o in 0..2 {
            let mut col = vec![0.0; m];
            for i in 0..n {
                if let Some(r) = layout.get(2 * i + o) {
                    col[r] = p.mesh.positions[i][c];
                }
            }
            start.push(col);
        }
    }
    let mut seed = 0u64;
    let not_orth = || Error::Solver("SCP: the iteration block lost rank".into());
    let x0 = orthonormalise(&pr, start, true, &mut seed).ok_or_else(not_orth)?;
    // First step: plain inverse iteration, which makes the block discrete-harmonic inside.
    let bx: Vec<Vec<f64>> = x0
        .iter()
        .map(|c| c.iter().zip(&pr.b).map(|(x, b)| x * b).collect())
        .collect();
    let mut q = orthonormalise(&pr, solve(bx), true, &mut seed).ok_or_else(not_orth)?;
    let mut iterations = 1;
    let mut delta_prev = f64::INFINITY;
    let (x, lambda, residual, correction) = loop {
        // Rayleigh–Ritz on span(q) (B-orthonormal).
        let lq = pr.apply_l(&q);
        let a: Vec<Vec<f64>> = (0..q.len())
            .map(|i| {
                (0..q.len())
                    .map(|j| {
                        let s: f64 = q[i].iter().zip(&lq[j]).map(|(a, b)| a * b).sum();
                        let t: f64 = q[j].iter().zip(&lq[i]).map(|(a, b)| a * b).sum();
                        0.5 * (s + t)
                    })
                    .collect()
            })
            .collect();
        let (theta, v) = sym_eigen(a);
        let keep: Vec<Vec<f64>> = v.iter().map(|r| r[..BLOCK].to_vec()).collect();
        let x = combine(&q, &keep);
        let lx = combine(&lq, &keep);
        // Residuals r_j = L x_j − θ_j B x_j.
        let r: Vec<Vec<f64>> = (0..BLOCK)
            .map(|j| {
                lx[j]
                    .iter()
                    .zip(&x[j])
                    .zip(&pr.b)
                    .map(|((l, x), b)| l - theta[j] * b * x)
                    .collect()
            })
            .collect();
        let r0: f64 = r[0].iter().map(|v| v * v).sum();
        let residual = r0.sqrt() / (pr.l_norm * pr.b_dot(&x[0], &x[0]).sqrt());
        if !residual.is_finite() {
            return Err(Error::Solver(
                "SCP iteration produced non-finite values".into(),
            ));
        }
        // Preconditioned residuals d_j = L⁺ r_j, boundary rows only (the Ritz vectors are
        // discrete-harmonic inside, so the interior rows of r_j are rounding).
        let rb: Vec<Vec<f64>> = r
            .iter()
            .map(|c| {
                c.iter()
                    .zip(&pr.b)
                    .map(|(v, b)| if *b > 0.0 { *v } else { 0.0 })
                    .collect()
            })
            .collect();
        let d = solve(rb);
        // δ: the part of d_0 B-orthogonal to the lowest Ritz pair.
        let mut d0 = d[0].clone();
        for _ in 0..2 {
            for xj in &x[..2] {
                let c = pr.b_dot(xj, &d0);
                for (di, xi) in d0.iter_mut().zip(xj) {
                    *di -= c * xi;
                }
            }
        }
        let delta = pr.b_dot(&d0, &d0).sqrt();
        let settled = delta <= opts.tol || (delta <= opts.tol.sqrt() && delta > 0.5 * delta_prev);
        // At the iteration cap a residual within tolerance is accepted however large the
        // correction: the backward error is small, and where the two lowest eigenvalues nearly
        // coincide (near-degenerate strips) the eigenvector itself is ill-conditioned.
        if residual <= opts.tol && (settled || iterations >= opts.max_iterations) {
            break (x, theta[0], residual, delta);
        }
        if iterations >= opts.max_iterations {
            return Err(Error::Solver(format!(
                "SCP did not converge: eigen-residual {residual:.3e} (tolerance {:.1e}), \
                 correction {delta:.3e} after {iterations} iterations",
                opts.tol
            )));
        }
        delta_prev = delta;
        iterations += 1;
        let mut basis = x;
        basis.extend(d);
        q = orthonormalise(&pr, basis, false, &mut seed).ok_or_else(not_orth)?;
        if q.len() < BLOCK {
            return Err(not_orth());
        }
    };

    let mut uv = vec![[0.0; 2]; n];
    for (i, w) in uv.iter_mut().enumerate() {
        for o in 0..2 {
            if let Some(r) = layout.get(2 * i + o) {
                w[o] = x[0][r];
            }
        }
    }
    normalise_placement(p, &mut uv, &used)?;
    Ok(Scp {
        uv,
        eigenvalue: lambda,
        residual,
        iterations,
        correction,
    })
}

/// Area 3D-equal, area centroid at the origin, principal axis along `u` with a non-negative third
/// moment; vertices in no triangle at the origin.
fn normalise_placement(p: &Prepared, uv: &mut [[f64; 2]], used: &[bool]) -> Result<()> {
    let tri_uv = |uv: &[[f64; 2]], t: &[u32; 3]| t.map(|v| uv[v as usize]);
    let signed = |q: [[f64; 2]; 3]| {
        0.5 * ((q[1][0] - q[0][0]) * (q[2][1] - q[0][1])
            - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]))
    };
    let area: f64 = p.mesh.triangles.iter().map(|t| signed(tri_uv(uv, t))).sum();
    let area_3d = p.total_area();
    if !(area > 0.0 && area.is_finite()) {
        return Err(Error::Solver(format!(
            "SCP: the eigenvector has signed UV area {area:e} (orientation-reversing or degenerate)"
        )));
    }
    let s = (area_3d / area).sqrt();
    let mut c = [0.0; 2];
    for t in &p.mesh.triangles {
        let q = tri_uv(uv, t);
        let a = signed(q);
        for k in 0..2 {
            c[k] += a * (q[0][k] + q[1][k] + q[2][k]) / 3.0;
        }
    }
    let c = [c[0] / area, c[1] / area];
    for w in uv.iter_mut() {
        *w = [s * (w[0] - c[0]), s * (w[1] - c[1])];
    }
    // Second moments ∫ x xᵀ = A/12 (Σ p_k p_kᵀ + S Sᵀ), S = Σ p_k.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for t in &p.mesh.triangles {
        let q = tri_uv(uv, t);
        let a = signed(q) / 12.0;
        let sx = q[0][0] + q[1][0] + q[2][0];
        let sy = q[0][1] + q[1][1] + q[2][1];
        sxx += a * (q.iter().map(|v| v[0] * v[0]).sum::<f64>() + sx * sx);
        syy += a * (q.iter().map(|v| v[1] * v[1]).sum::<f64>() + sy * sy);
        sxy += a * (q.iter().map(|v| v[0] * v[1]).sum::<f64>() + sx * sy);
    }
    let phi = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (sn, cs) = phi.sin_cos();
    for w in uv.iter_mut() {
        *w = [cs * w[0] + sn * w[1], -sn * w[0] + cs * w[1]];
    }
    let m3: f64 = p
        .mesh
        .triangles
        .iter()
        .map(|t| {
            let q = tri_uv(uv, t);
            signed(q) * ((q[0][0] + q[1][0] + q[2][0]) / 3.0).powi(3)
        })
        .sum();
    for (w, &u) in uv.iter_mut().zip(used) {
        if !u {
            *w = [0.0, 0.0];
        } else if m3 < 0.0 {
            *w = [-w[0], -w[1]];
        }
    }
    Ok(())
}

/// SCP as a method.
pub struct ScpMethod;
pub static SCP: ScpMethod = ScpMethod;

impl MethodSpec for ScpMethod {
    fn name(&self) -> &'static str {
        "scp"
    }
    fn help(&self) -> &'static str {
        "Spectral conformal parameterization (Mullen et al. 2008)"
    }
    fn label(&self) -> &'static str {
        "SCP"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs::default()
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    /// Free-boundary conformal too.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Lscm)
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let s = scp(p, &ScpOptions::default())?;
        ctx.solve_done();
        Ok(MethodOutput {
            uv: s.uv,
            iterations: s.iterations,
            detail: Detail::Eigen {
                value: s.eigenvalue,
                residual: s.residual,
            },
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{Fit, align, bbox_diagonal};
    use crate::distortion::metrics;
    use crate::mesh::Mesh;
    use std::path::PathBuf;
    use std::time::Instant;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn below(&mut self, n: usize) -> usize {
            ((self.next() * n as f64) as usize).min(n - 1)
        }
    }

    /// `../shared/meshes`, or `None` (skip) when absent; a failure with `UNFOLD_REQUIRE_SHARED=1`.
    fn shared() -> Option<PathBuf> {
        let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/meshes"));
        if dir.join("MANIFEST.md").is_file() {
            return Some(dir);
        }
        assert!(
            std::env::var("UNFOLD_REQUIRE_SHARED").as_deref() != Ok("1"),
            "UNFOLD_REQUIRE_SHARED=1 but {} is missing",
            dir.display()
        );
        eprintln!("skipping: {} not found", dir.display());
        None
    }

    /// Category-A (disk) files of the MANIFEST and their faces.
    fn disks(dir: &std::path::Path) -> Vec<(String, usize)> {
        let text = std::fs::read_to_string(dir.join("MANIFEST.md")).expect("MANIFEST.md");
        let mut out = Vec::new();
        for line in text.lines() {
            let cols: Vec<&str> = line.split('|').map(str::trim).collect();
            if cols.len() > 5 && cols[1].ends_with(".obj") && cols[2] == "A" {
                let faces: usize = cols[4].parse().expect("faces column");
                out.push((cols[1].to_string(), faces));
            }
        }
        assert!(!out.is_empty(), "no category-A meshes in the MANIFEST");
        out
    }

    fn load(dir: &std::path::Path, file: &str) -> Prepared {
        Prepared::new(crate::mesh::io::load(&dir.join(file)).expect("load"))
    }

    /// `uv` scaled so its signed UV area equals the 3D area.
    fn area_scaled(p: &Prepared, uv: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let m = metrics(&p.mesh, &p.topo, &p.frames, uv);
        let s = (m.area_3d / m.uv_area).sqrt();
        uv.iter().map(|w| [s * w[0], s * w[1]]).collect()
    }

    /// `2 E_C / ‖x‖²_B` of a map, with `E_C` from the distortion metrics (independent of the
    /// assembly above) and `B` recomputed from its definition; the map is first made
    /// B-orthogonal to the constants.
    fn rayleigh_quotient(p: &Prepared, uv: &[[f64; 2]]) -> f64 {
        let n = p.mesh.num_vertices();
        let mut bv = vec![0.0; n];
        let (mut total, mut edges) = (0.0, 0.0);
        for lp in &p.topo.boundary_loops {
            for k in 0..lp.len() {
                let (i, j) = (lp[k] as usize, lp[(k + 1) % lp.len()] as usize);
                let d = crate::methods::dist3(p.mesh.positions[i], p.mesh.positions[j]);
                bv[i] += 0.5 * d;
                bv[j] += 0.5 * d;
                total += d;
                edges += 1.0;
            }
        }
        let mean_len = total / edges;
        let bsum: f64 = bv.iter().sum();
        let mut c = [0.0; 2];
        for (w, b) in uv.iter().zip(&bv) {
            c[0] += b * w[0] / bsum;
            c[1] += b * w[1] / bsum;
        }
        let norm2: f64 = uv
            .iter()
            .zip(&bv)
            .map(|(w, b)| b / mean_len * ((w[0] - c[0]).powi(2) + (w[1] - c[1]).powi(2)))
            .sum();
        let m = metrics(&p.mesh, &p.topo, &p.frames, uv);
        2.0 * m.conformal * m.area_3d / norm2
    }

    /// A flat, irregular disk: concentric rings of `6k` vertices at radius `k / rings`, angles
    /// and radii jittered, consecutive rings zipped together by angle, on a tilted plane in 3D.
    /// Returns the mesh and its plane coordinates.
    fn flat_disk(rings: usize, seed: u64) -> (Mesh, Vec<[f64; 2]>) {
        use std::f64::consts::TAU;
        let mut rng = Rng(seed);
        let mut flat = vec![[0.0, 0.0]];
        let mut ring_ids: Vec<Vec<u32>> = vec![vec![0]];
        let mut ring_angles: Vec<Vec<f64>> = vec![vec![0.0]];
        for k in 1..=rings {
            let cnt = 6 * k;
            let (mut ids, mut angs) = (Vec::new(), Vec::new());
            for j in 0..cnt {
                let a = (j as f64 + 0.6 * (rng.next() - 0.5)) * TAU / cnt as f64;
                let r = (k as f64 + 0.5 * (rng.next() - 0.5)) / rings as f64;
                ids.push(flat.len() as u32);
                angs.push(a);
                flat.push([r * a.cos(), r * a.sin()]);
            }
            ring_ids.push(ids);
            ring_angles.push(angs);
        }
        let mut tris = Vec::new();
        for j in 0..6 {
            tris.push([0, ring_ids[1][j], ring_ids[1][(j + 1) % 6]]);
        }
        for k in 2..=rings {
            let (ia, aa, ib, ab) = (
                &ring_ids[k - 1],
                &ring_angles[k - 1],
                &ring_ids[k],
                &ring_angles[k],
            );
            let (na, nb) = (ia.len(), ib.len());
            // Next angle along a ring, unwrapped past 2π.
            let next = |angs: &Vec<f64>, i: usize| {
                if i + 1 < angs.len() {
                    angs[i + 1]
                } else {
                    angs[0] + TAU
                }
            };
            let (mut a, mut b) = (0, 0);
            while a < na || b < nb {
                if b < nb && (a == na || next(ab, b) < next(aa, a)) {
                    tris.push([ia[a % na], ib[b], ib[(b + 1) % nb]]);
                    b += 1;
                } else {
                    tris.push([ia[a], ib[b % nb], ia[(a + 1) % na]]);
                    a += 1;
                }
            }
        }
        // Plane spanned by two orthonormal vectors, offset from the origin.
        let e1 = [0.6, 0.8, 0.0];
        let e2 = [-0.48, 0.36, 0.8];
        let o = [0.3, 1.0, 2.0];
        let pos = flat
            .iter()
            .map(|q| std::array::from_fn(|c| o[c] + q[0] * e1[c] + q[1] * e2[c]))
            .collect();
        (Mesh::from_triangles(pos, tris).expect("mesh"), flat)
    }

    /// Largest vertex error, relative to the diameter, that the stopping rule allows when it
    /// stops at a correction `δ ≤ 1e-8` (asserted wherever this bound is used). The error `e` of
    /// the B-normalised map has `‖e‖_B ≲ δ / (1 − λ₁/λ₃)` (δ weights the error along eigenvector
    /// `i` by `1 − λ₁/λ_i`; `λ₁/λ₃ ≤ 0.1` on the meshes used here, so a factor 1.2); the harmonic
    /// interior is bounded by the boundary values, a boundary value is at most
    /// `‖e‖_B / sqrt(min B_ii)`, and `‖x‖_B² ≈ Σ B_ii R² = n_b R²` (boundary at radius about `R`,
    /// diameter about `2R`). So `max |e_i| / diameter ≲ 1.2 δ sqrt(n_b / min B_ii) / 2`; a factor
    /// 2.5 on top covers the boundary's departure from a circle.
    fn deviation_bound(p: &Prepared) -> f64 {
        let n = p.mesh.num_vertices();
        let mut bv = vec![0.0; n];
        let (mut total, mut nb) = (0.0, 0usize);
        for lp in &p.topo.boundary_loops {
            for k in 0..lp.len() {
                let (i, j) = (lp[k] as usize, lp[(k + 1) % lp.len()] as usize);
                let d = crate::methods::dist3(p.mesh.positions[i], p.mesh.positions[j]);
                bv[i] += 0.5 * d;
                bv[j] += 0.5 * d;
                total += d;
                nb += 1;
            }
        }
        let mean = total / nb as f64;
        let min_b = bv
            .iter()
            .filter(|&&b| b > 0.0)
            .fold(f64::INFINITY, |a, &b| a.min(b / mean));
        2.5 * 1.2 * 1e-8 * (nb as f64 / min_b).sqrt() / 2.0
    }

    #[test]
    fn planar_disk_is_reproduced_up_to_a_similarity() {
        let (mesh, flat) = flat_disk(20, 3);
        let p = Prepared::new(mesh);
        // The test mesh itself: a disk, embedded without flips by its plane coordinates.
        assert_eq!(p.topo.boundary_loops.len(), 1);
        assert_eq!(p.topo.components.len(), 1);
        let mflat = metrics(&p.mesh, &p.topo, &p.frames, &flat);
        assert_eq!(mflat.flipped, 0);
        assert!(mflat.conformal < 1e-20, "{}", mflat.conformal);
        let r = scp(&p, &ScpOptions::default()).expect("scp");
        let al = align(&r.uv, &flat, Fit::Similarity);
        let dev = al.max_deviation / bbox_diagonal(&flat);
        eprintln!(
            "planar: λ = {:.3e}, residual {:.2e}, {} iterations, deviation {dev:.2e}",
            r.eigenvalue, r.residual, r.iterations
        );
        // The plane's own coordinates span the exact null space {a z} of L_C beyond the
        // constants, so λ is 0 to rounding (‖L_C‖∞ is O(10) here, so 1e-10 is far above rounding
        // and far below any non-similarity map's quotient).
        assert!(r.eigenvalue.abs() < 1e-10, "λ = {}", r.eigenvalue);
        assert!(r.correction <= 1e-8, "correction {:e}", r.correction);
        assert!(dev <= deviation_bound(&p), "deviation {dev:e}");
        // Orientation kept, area normalised.
        let m = metrics(&p.mesh, &p.topo, &p.frames, &r.uv);
        assert_eq!(m.flipped, 0);
        assert!((m.uv_area - m.area_3d).abs() < 1e-12 * m.area_3d);
    }

    /// Relative least-squares misfit of the best map `(u, v) = A (x, y, z) + t` to `target`:
    /// how far `target` is from the span of the coordinate functions SCP starts from.
    fn coordinate_misfit(pos: &[[f64; 3]], target: &[[f64; 2]]) -> f64 {
        let f = |x: &[f64; 3]| [x[0], x[1], x[2], 1.0];
        let mut g = vec![vec![0.0; 4]; 4];
        for x in pos {
            let fx = f(x);
            for i in 0..4 {
                for j in 0..4 {
                    g[i][j] += fx[i] * fx[j];
                }
            }
        }
        let (vals, vecs) = sym_eigen(g);
        let (mut miss, mut total) = (0.0, 0.0);
        for o in 0..2 {
            let mean = target.iter().map(|t| t[o]).sum::<f64>() / target.len() as f64;
            let mut rhs = [0.0; 4];
            for (x, t) in pos.iter().zip(target) {
                let fx = f(x);
                for i in 0..4 {
                    rhs[i] += fx[i] * t[o];
                }
            }
            // coefficients = V Θ⁻¹ Vᵀ rhs
            let mut coef = [0.0; 4];
            for k in 0..4 {
                let proj: f64 = (0..4).map(|i| vecs[i][k] * rhs[i]).sum::<f64>() / vals[k];
                for i in 0..4 {
                    coef[i] += vecs[i][k] * proj;
                }
            }
            for (x, t) in pos.iter().zip(target) {
                let fx = f(x);
                let fit: f64 = (0..4).map(|i| coef[i] * fx[i]).sum();
                miss += (fit - t[o]).powi(2);
                total += (t[o] - mean).powi(2);
            }
        }
        (miss / total).sqrt()
    }

    #[test]
    fn folded_developable_disk_is_unfolded() {
        // A jittered grid on [−1, 1]², cells split along random diagonals, its two outer strips
        // folded up by 70° along the columns of edges on x = ±1/2: every triangle keeps its
        // shape, so the unfolded grid has E_C = 0 and is the answer (λ = 0), and, unlike a single
        // fold, it is not an affine function of the 3D coordinates the iteration starts from.
        let k = 16;
        let mut rng = Rng(11);
        let mut flat = Vec::new();
        for i in 0..=k {
            for j in 0..=k {
                let (mut x, mut y) = (
                    2.0 * i as f64 / k as f64 - 1.0,
                    2.0 * j as f64 / k as f64 - 1.0,
                );
                if j > 0 && j < k {
                    y += (rng.next() - 0.5) * 0.6 / k as f64;
                    if i > 0 && i < k && i != k / 4 && i != 3 * k / 4 {
                        x += (rng.next() - 0.5) * 0.6 / k as f64;
                    }
                }
                flat.push([x, y]);
            }
        }
        let id = |i: usize, j: usize| (i * (k + 1) + j) as u32;
        let mut tris = Vec::new();
        for i in 0..k {
            for j in 0..k {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                if rng.next() < 0.5 {
                    tris.extend([[a, b, c], [a, c, d]]);
                } else {
                    tris.extend([[a, b, d], [b, c, d]]);
                }
            }
        }
        let (s, c) = 70f64.to_radians().sin_cos();
        let pos: Vec<[f64; 3]> = flat
            .iter()
            .map(|q| {
                let h = q[0].abs() - 0.5;
                if h > 0.0 {
                    [q[0].signum() * (0.5 + h * c), q[1], h * s]
                } else {
                    [q[0], q[1], 0.0]
                }
            })
            .collect();
        let misfit = coordinate_misfit(&pos, &flat);
        let p = Prepared::new(Mesh::from_triangles(pos, tris).expect("mesh"));
        let mflat = metrics(&p.mesh, &p.topo, &p.frames, &flat);
        assert_eq!(mflat.flipped, 0);
        assert!(mflat.conformal < 1e-20, "{}", mflat.conformal);
        let r = scp(&p, &ScpOptions::default()).expect("scp");
        let dev = align(&r.uv, &flat, Fit::Similarity).max_deviation / bbox_diagonal(&flat);
        eprintln!(
            "folded: start-span misfit {misfit:.3}, λ = {:.3e}, residual {:.2e}, {} iterations, \
             deviation {dev:.2e}",
            r.eigenvalue, r.residual, r.iterations
        );
        assert!(misfit > 0.01, "the answer must not be in the start block");
        assert!(r.eigenvalue.abs() < 1e-10, "λ = {}", r.eigenvalue);
        assert!(r.correction <= 1e-8, "correction {:e}", r.correction);
        assert!(dev <= deviation_bound(&p), "deviation {dev:e}");
    }

    /// `mesh` with its vertices and triangles relabelled at random, each triangle's corners
    /// rotated at random, and a random rotation and translation applied; returns the new mesh
    /// and the new index of every old vertex.
    fn relabelled_moved(mesh: &Mesh, seed: u64) -> (Mesh, Vec<usize>) {
        let mut rng = Rng(seed);
        let n = mesh.num_vertices();
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        // Random rotation from a random unit quaternion.
        let q = glam::DQuat::from_xyzw(
            rng.next() - 0.5,
            rng.next() - 0.5,
            rng.next() - 0.5,
            rng.next() - 0.5,
        )
        .normalize();
        let t = glam::DVec3::new(3.0 * rng.next(), -2.0 * rng.next(), 5.0 * rng.next());
        let mut pos = vec![[0.0; 3]; n];
        for (i, x) in mesh.positions.iter().enumerate() {
            pos[perm[i]] = (q * glam::DVec3::from_array(*x) + t).to_array();
        }
        let mut tris: Vec<[u32; 3]> = mesh
            .triangles
            .iter()
            .map(|tr| {
                let r = rng.below(3);
                std::array::from_fn(|c| perm[tr[(c + r) % 3] as usize] as u32)
            })
            .collect();
        for i in (1..tris.len()).rev() {
            tris.swap(i, rng.below(i + 1));
        }
        (Mesh::from_triangles(pos, tris).expect("mesh"), perm)
    }

    #[test]
    fn invariant_under_relabelling_and_rigid_motion() {
        let Some(dir) = shared() else { return };
        for (file, seed) in [
            ("gc_cat_head.obj", 5),
            ("bff_hemisphere.obj", 6),
            ("gp_bunny_tutte.obj", 7),
        ] {
            let p = load(&dir, file);
            let r = scp(&p, &ScpOptions::default()).expect("scp");
            let (mesh, perm) = relabelled_moved(&p.mesh, seed);
            let q = Prepared::new(mesh);
            let s = scp(&q, &ScpOptions::default()).expect("scp moved");
            let back: Vec<[f64; 2]> = (0..perm.len()).map(|i| s.uv[perm[i]]).collect();
            let al = align(&back, &r.uv, Fit::Similarity);
            let dev = al.max_deviation / bbox_diagonal(&r.uv);
            eprintln!(
                "{file}: λ {:.9e} vs {:.9e}, iterations {} vs {}, deviation {dev:.2e}, scale {:.12}",
                r.eigenvalue,
                s.eigenvalue,
                r.iterations,
                s.iterations,
                al.z[0].hypot(al.z[1])
            );
            assert!(r.correction <= 1e-8 && s.correction <= 1e-8, "{file}");
            // Both maps are within `deviation_bound` of the same eigenvector (its pair partner
            // is a rotation, which the alignment absorbs).
            assert!(
                dev <= 2.0 * deviation_bound(&p),
                "{file}: deviation {dev:e}"
            );
            // The quotient's error is quadratic in the eigenvector's (1e-16 here) plus rounding
            // of xᵀL_C x, about 1e-16 ‖L_C‖∞ ‖x‖²/‖x‖²_B ≲ 1e-13.
            assert!(
                (s.eigenvalue - r.eigenvalue).abs() <= 1e-9 * r.eigenvalue + 1e-13,
                "{file}"
            );
        }
    }

    #[test]
    fn unreferenced_vertices_are_left_at_the_origin_and_components_refused() {
        let (mesh, _) = flat_disk(6, 9);
        let base = scp(&Prepared::new(mesh.clone()), &ScpOptions::default()).expect("scp");
        let mut pos = mesh.positions.clone();
        pos.push([5.0, 5.0, 5.0]);
        let p = Prepared::new(Mesh::from_triangles(pos, mesh.triangles.clone()).expect("mesh"));
        let r = scp(&p, &ScpOptions::default()).expect("scp");
        assert_eq!(r.uv.last(), Some(&[0.0, 0.0]));
        // Same unknowns, same arithmetic: the same map to rounding.
        let dev = align(&r.uv[..base.uv.len()], &base.uv, Fit::Rigid).max_deviation;
        assert!(dev < 1e-12 * bbox_diagonal(&base.uv), "{dev:e}");
        // Two disjoint copies: refused.
        let n = mesh.num_vertices() as u32;
        let mut pos = mesh.positions.clone();
        pos.extend(mesh.positions.iter().map(|x| [x[0] + 9.0, x[1], x[2]]));
        let mut tris = mesh.triangles.clone();
        tris.extend(mesh.triangles.iter().map(|t| t.map(|v| v + n)));
        let two = Prepared::new(Mesh::from_triangles(pos, tris).expect("mesh"));
        assert!(matches!(
            scp(&two, &ScpOptions::default()),
            Err(Error::Invalid(_))
        ));
    }

    #[test]
    fn too_few_boundary_vertices_are_named() {
        // One triangle: 3 boundary vertices span 4 non-constant directions, the block needs 6.
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .expect("triangle");
        let e = scp(&Prepared::new(m), &ScpOptions::default()).expect_err("refused");
        assert!(
            e.to_string().contains("at least 4 boundary vertices"),
            "{e}"
        );
    }

    #[test]
    fn closed_mesh_is_a_typed_error() {
        let p = Prepared::new(crate::methods::tests::octahedron());
        match scp(&p, &ScpOptions::default()) {
            Err(Error::Mesh(e)) => assert_eq!(e.kind, MeshErrorKind::Closed),
            other => panic!("expected a Closed mesh error, got {other:?}"),
        }
    }

    #[test]
    fn small_iteration_limit_is_a_typed_error() {
        let Some(dir) = shared() else { return };
        let p = load(&dir, "gc_cat_head.obj");
        let opts = ScpOptions {
            tol: 1e-14,
            max_iterations: 1,
        };
        assert!(matches!(scp(&p, &opts), Err(Error::Solver(_))));
    }

    #[test]
    fn residual_and_conformal_energy_on_shared_disks() {
        let Some(dir) = shared() else { return };
        let mut failures = Vec::new();
        eprintln!(
            "| mesh | faces | iterations | λ | residual | SCP conformal | LSCM conformal | SCP time s |"
        );
        for (file, faces) in disks(&dir) {
            let p = load(&dir, &file);
            let t0 = Instant::now();
            let r = scp(&p, &ScpOptions::default()).expect("scp");
            let secs = t0.elapsed().as_secs_f64();
            let l = crate::methods::lscm::lscm(&p, None).expect("lscm");
            let cs = metrics(&p.mesh, &p.topo, &p.frames, &area_scaled(&p, &r.uv)).conformal;
            let cl = metrics(&p.mesh, &p.topo, &p.frames, &area_scaled(&p, &l.uv)).conformal;
            eprintln!(
                "| {file} | {faces} | {} | {:.6e} | {:.2e} | {cs:.9e} | {cl:.9e} | {secs:.2} |",
                r.iterations, r.eigenvalue, r.residual
            );
            // The stopping rule itself.
            assert!(r.residual <= 1e-8, "{file}: residual {:e}", r.residual);
            // The reported λ is the Rayleigh quotient of the returned map, recomputed from the
            // distortion metrics: equal up to the eigenvector error (the quotient is stationary,
            // so its error is quadratic in that of x: 1e-8² ≪ 1e-9) and rounding.
            let rq = rayleigh_quotient(&p, &r.uv);
            assert!(
                (rq - r.eigenvalue).abs() <= 1e-9 * rq.abs().max(1e-3),
                "{file}: Rayleigh quotient {rq:e} vs λ {:e}",
                r.eigenvalue
            );
            // Minimality: LSCM's map is a competitor for the same quotient.
            let rq_lscm = rayleigh_quotient(&p, &l.uv);
            assert!(
                r.eigenvalue <= rq_lscm * (1.0 + 1e-9) + 1e-12,
                "{file}: λ {} > LSCM's quotient {rq_lscm}",
                r.eigenvalue
            );
            // E_C / A_uv: SCP at most LSCM (+1e-9, the comparison's rounding slack).
            if cs > cl + 1e-9 {
                failures.push(format!("{file}: SCP {cs:e} > LSCM {cl:e}"));
            }
        }
        assert!(
            failures.is_empty(),
            "conformal energy above LSCM's: {failures:?}"
        );
    }
}
