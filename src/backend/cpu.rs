//! The CPU reference backend: f64, rayon over triangles and vertices (each item computed
//! independently, so results do not depend on the thread count), faer sparse Cholesky factored
//! once, one back-substitution for u and v together per global step.
//!
//! Imports `backend::system`, `geometry`, `solve`, `distortion::closest_rotation` and `error`;
//! never `gpu`, `atlas` or the CLI.

use faer::Mat;
use rayon::prelude::*;

use super::{LocalGlobal, SolveInfo};
use crate::error::{Error, Result};
use crate::methods::Prepared;
use crate::solve::cholesky::expand_order;
use crate::solve::{Cholesky, Layout};

pub use super::system::{ArapSystem, opposite_edges};

/// ARAP local/global on the CPU. The energy is the cotangent form
/// `E = Σ_t Σ_k (c_k / 2) |Δu_k − R_t Δx_k|² / Σ_t A_t`, which equals
/// `Σ_t A_t |J_t − R_t|²_F / Σ_t A_t` for unclamped weights (Liu et al. 2008).
pub struct CpuArap {
    tris: Vec<[u32; 3]>,
    /// Edge opposite each corner in the local frame, `Δx_k = x_{k+2} − x_{k+1}`.
    dx: Vec<[[f64; 2]; 3]>,
    /// Cotangent weight of the edge opposite each corner.
    w: Vec<[f64; 3]>,
    rot: Vec<[[f64; 2]; 2]>,
    /// `q_k = c_k R_t Δx_k`, the rotated weighted edges the right-hand side gathers.
    q: Vec<[[f64; 2]; 3]>,
    tri_energy: Vec<f64>,
    uv: Vec<[f64; 2]>,
    layout: Layout,
    /// Vertex → (triangle, corner) incidence, CSR.
    vt_off: Vec<u32>,
    vt_idx: Vec<u32>,
    /// `−L_fp u_p` for the pinned vertex, per free row (constant).
    pinned_rhs: Vec<[f64; 2]>,
    chol: Cholesky,
    rhs: Mat<f64>,
    /// Vertex of each free row.
    free_vertex: Vec<u32>,
    scratch: Vec<[f64; 2]>,
    inv_area: f64,
}

/// The rotation closest to `s` in the Frobenius norm (the angle maximising `tr(Rᵀ S)`).
#[deprecated(note = "renamed to unfold::distortion::closest_rotation")]
#[inline]
pub fn fit_rotation(s: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    crate::distortion::closest_rotation(s)
}

impl CpuArap {
    /// Precomputes the Laplacian, factors it, and takes `start` as the current UVs. Vertex
    /// `fixed` keeps its start position (it removes the translation).
    pub fn new(p: &Prepared, start: &[[f64; 2]], fixed: u32) -> Result<CpuArap> {
        let ArapSystem {
            tris,
            dx,
            w,
            layout,
            mut matrix,
            pinned_rhs,
            vt_off,
            vt_idx,
            free_vertex,
            total_area,
        } = ArapSystem::new(p, start, fixed)?;
        let order = (p.vertex_order()).map(|o| expand_order(o, 1, |v| layout.get(v)));
        let (chol, _eps) = Cholesky::new_regularized_with(&mut matrix, order.as_deref())?;
        Ok(CpuArap {
            rot: vec![[[1.0, 0.0], [0.0, 1.0]]; tris.len()],
            q: vec![[[0.0; 2]; 3]; tris.len()],
            tri_energy: vec![0.0; tris.len()],
            tris,
            dx,
            w,
            uv: start.to_vec(),
            rhs: Mat::zeros(layout.free, 2),
            free_vertex,
            scratch: Vec::new(),
            layout,
            vt_off,
            vt_idx,
            pinned_rhs,
            chol,
            inv_area: if total_area > 0.0 {
                1.0 / total_area
            } else {
                0.0
            },
        })
    }

    /// Nonzeros of the Cholesky factor.
    pub fn factor_nnz(&self) -> usize {
        self.chol.factor_nnz()
    }

    /// Current per-triangle rotations.
    pub fn rotations(&self) -> &[[[f64; 2]; 2]] {
        &self.rot
    }

    /// The f64 reference of one triangle's local step (for GPU comparisons).
    #[doc(hidden)]
    pub fn fit_reference(
        tri: [u32; 3],
        dx: &[[f64; 2]; 3],
        w: &[f64; 3],
        uv: &[[f64; 2]],
    ) -> ([[f64; 2]; 2], f64, [[f64; 2]; 3]) {
        Self::fit(tri, dx, w, uv)
    }

    /// Rotation fit of triangle `t` (maximising `tr(Rᵀ S)`, `S = Σ_k c_k Δu_k Δx_kᵀ`), its
    /// energy `Σ_k (c_k/2)|Δu_k − R Δx_k|²`, and the gathered edges `q_k = c_k R Δx_k`.
    #[inline]
    fn fit(
        tri: [u32; 3],
        dx: &[[f64; 2]; 3],
        w: &[f64; 3],
        uv: &[[f64; 2]],
    ) -> ([[f64; 2]; 2], f64, [[f64; 2]; 3]) {
        let u = tri.map(|v| uv[v as usize]);
        let du = [0, 1, 2].map(|k| {
            let (a, b) = (u[(k + 1) % 3], u[(k + 2) % 3]);
            [b[0] - a[0], b[1] - a[1]]
        });
        let mut s = [[0.0; 2]; 2];
        for k in 0..3 {
            let c = w[k];
            s[0][0] += c * du[k][0] * dx[k][0];
            s[0][1] += c * du[k][0] * dx[k][1];
            s[1][0] += c * du[k][1] * dx[k][0];
            s[1][1] += c * du[k][1] * dx[k][1];
        }
        let rot = crate::distortion::closest_rotation(s);
        let mut e = 0.0;
        let mut q = [[0.0; 2]; 3];
        for k in 0..3 {
            let rx = [
                rot[0][0] * dx[k][0] + rot[0][1] * dx[k][1],
                rot[1][0] * dx[k][0] + rot[1][1] * dx[k][1],
            ];
            e += 0.5 * w[k] * ((du[k][0] - rx[0]).powi(2) + (du[k][1] - rx[1]).powi(2));
            q[k] = [w[k] * rx[0], w[k] * rx[1]];
        }
        (rot, e, q)
    }

    fn sum_energy(&self) -> f64 {
        // Sequential sum in triangle order: the same bits whatever the thread count.
        self.tri_energy.iter().sum::<f64>() * self.inv_area
    }
}

impl LocalGlobal for CpuArap {
    fn local_step(&mut self) -> Result<f64> {
        let (tris, dx, w, uv) = (&self.tris, &self.dx, &self.w, &self.uv);
        self.rot
            .par_iter_mut()
            .zip(self.tri_energy.par_iter_mut())
            .zip(self.q.par_iter_mut())
            .enumerate()
            .with_min_len(2048)
            .for_each(|(t, ((r, e), q))| {
                (*r, *e, *q) = Self::fit(tris[t], &dx[t], &w[t], uv);
            });
        Ok(self.sum_energy())
    }

    fn global_step(&mut self) -> Result<SolveInfo> {
        // Right-hand side as a per-vertex gather (no scatter, no atomics): for corner k of
        // triangle t at vertex i, b_i += q_{k+1} − q_{k+2} (the rotated edges i→·).
        let (layout, vt_off, vt_idx, q, pinned) = (
            &self.layout,
            &self.vt_off,
            &self.vt_idx,
            &self.q,
            &self.pinned_rhs,
        );
        let n = self.uv.len();
        let mut col = std::mem::take(&mut self.scratch);
        col.resize(layout.free, [0.0; 2]);
        col.par_iter_mut()
            .enumerate()
            .with_min_len(2048)
            .for_each(|(r, out)| {
                let i = self.free_vertex[r] as usize;
                let mut b = pinned[r];
                for &c in &vt_idx[vt_off[i] as usize..vt_off[i + 1] as usize] {
                    let (t, k) = (c as usize / 3, c as usize % 3);
                    let (a, d) = (q[t][(k + 1) % 3], q[t][(k + 2) % 3]);
                    b[0] += a[0] - d[0];
                    b[1] += a[1] - d[1];
                }
                *out = b;
            });
        for (r, b) in col.iter().enumerate() {
            self.rhs[(r, 0)] = b[0];
            self.rhs[(r, 1)] = b[1];
        }
        self.scratch = col;
        self.chol.solve_in_place(self.rhs.as_mut());
        for i in 0..n {
            if let Some(r) = self.layout.get(i) {
                self.uv[i] = [self.rhs[(r, 0)], self.rhs[(r, 1)]];
            }
        }
        if self
            .uv
            .iter()
            .any(|x| !x[0].is_finite() || !x[1].is_finite())
        {
            return Err(Error::Solver(
                "ARAP global step produced a non-finite solution".into(),
            ));
        }
        Ok(SolveInfo::default())
    }

    fn energy(&mut self) -> Result<f64> {
        let this = &*self;
        let e: Vec<f64> = (0..this.tris.len())
            .into_par_iter()
            .with_min_len(2048)
            .map(|t| Self::fit(this.tris[t], &this.dx[t], &this.w[t], &this.uv).1)
            .collect();
        Ok(e.iter().sum::<f64>() * self.inv_area)
    }

    fn read_uv(&mut self, out: &mut [[f64; 2]]) -> Result<()> {
        out.copy_from_slice(&self.uv);
        Ok(())
    }

    fn name(&self) -> String {
        "cpu (f64, faer sparse Cholesky)".into()
    }
}
