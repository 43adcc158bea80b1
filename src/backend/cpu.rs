//! The CPU reference backend: f64, rayon over triangles and vertices (each item computed
//! independently, so results do not depend on the thread count), faer sparse Cholesky factored
//! once, one back-substitution for u and v together per global step.

use faer::Mat;
use rayon::prelude::*;

use super::{LocalGlobal, SolveInfo};
use crate::error::{Error, Result};
use crate::methods::Prepared;
use crate::solve::{Cholesky, Layout, Triplets};

/// ARAP local/global on the CPU. The energy is the cotangent form
/// `E = Σ_t Σ_k (c_k / 2) |Δu_k − R_t Δx_k|² / Σ_t A_t`, which equals
/// `Σ_t A_t |J_t − R_t|²_F / Σ_t A_t` for unclamped weights (Liu et al. 2008).
pub struct CpuArap {
    tris: Vec<[u32; 3]>,
    /// Local 2D corner positions of each triangle.
    corners: Vec<[[f64; 2]; 3]>,
    /// Cotangent weight of the edge opposite each corner.
    w: Vec<[f64; 3]>,
    rot: Vec<[[f64; 2]; 2]>,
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
    inv_area: f64,
}

/// The rotation closest to `s` in the Frobenius norm: the angle maximising `tr(Rᵀ S)`,
/// `θ = atan2(s₁₀ − s₀₁, s₀₀ + s₁₁)` (identity for `s = 0`), i.e. the rotation factor of the
/// signed SVD `U Vᵀ`.
#[inline]
pub fn fit_rotation(s: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let x = s[0][0] + s[1][1];
    let y = s[1][0] - s[0][1];
    let r = x.hypot(y);
    if !(r > 0.0) || !r.is_finite() {
        return [[1.0, 0.0], [0.0, 1.0]];
    }
    let (c, sn) = (x / r, y / r);
    [[c, -sn], [sn, c]]
}

impl CpuArap {
    /// Precomputes the Laplacian, factors it, and takes `start` as the current UVs. Vertex
    /// `fixed` keeps its start position (it removes the translation).
    pub fn new(p: &Prepared, start: &[[f64; 2]], fixed: u32) -> Result<CpuArap> {
        let n = p.mesh.num_vertices();
        if start.len() != n {
            return Err(Error::Invalid(format!("start map has {} UVs for {n} vertices", start.len())));
        }
        let tris = p.mesh.triangles.clone();
        let corners: Vec<[[f64; 2]; 3]> = (0..tris.len()).map(|t| p.frames.corners(t)).collect();
        let w = p.cot.w.clone();
        let layout = Layout::new(n, [fixed as usize]);
        let mut trip = Triplets::new(true);
        let mut pinned_rhs = vec![[0.0; 2]; layout.free];
        for (t, tri) in tris.iter().enumerate() {
            for k in 0..3 {
                let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
                let c = w[t][k];
                for (a, b) in [(i, j), (j, i)] {
                    if let Some(r) = layout.get(a) {
                        trip.push(r, r, c);
                        match layout.get(b) {
                            Some(cc) => trip.push(r, cc, -c),
                            None => {
                                // Move −c·u_p to the right-hand side.
                                pinned_rhs[r][0] += c * start[b][0];
                                pinned_rhs[r][1] += c * start[b][1];
                            }
                        }
                    }
                }
            }
        }
        let mut a = trip.build(layout.free)?;
        let (chol, _eps) = Cholesky::new_regularized(&mut a)?;
        // Vertex → corner incidence.
        let mut vt_off = vec![0u32; n + 1];
        for tri in &tris {
            for &v in tri {
                vt_off[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            vt_off[i + 1] += vt_off[i];
        }
        let mut fill = vt_off.clone();
        let mut vt_idx = vec![0u32; 3 * tris.len()];
        for (t, tri) in tris.iter().enumerate() {
            for (k, &v) in tri.iter().enumerate() {
                vt_idx[fill[v as usize] as usize] = (3 * t + k) as u32;
                fill[v as usize] += 1;
            }
        }
        let area = p.total_area();
        Ok(CpuArap {
            rot: vec![[[1.0, 0.0], [0.0, 1.0]]; tris.len()],
            tri_energy: vec![0.0; tris.len()],
            tris,
            corners,
            w,
            uv: start.to_vec(),
            rhs: Mat::zeros(layout.free, 2),
            layout,
            vt_off,
            vt_idx,
            pinned_rhs,
            chol,
            inv_area: if area > 0.0 { 1.0 / area } else { 0.0 },
        })
    }

    /// Current per-triangle rotations.
    pub fn rotations(&self) -> &[[[f64; 2]; 2]] {
        &self.rot
    }

    fn fit(&self, t: usize) -> ([[f64; 2]; 2], f64) {
        let tri = self.tris[t];
        let p = &self.corners[t];
        let mut s = [[0.0; 2]; 2];
        let mut du = [[0.0; 2]; 3];
        let mut dx = [[0.0; 2]; 3];
        for k in 0..3 {
            let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            du[k] = [self.uv[j][0] - self.uv[i][0], self.uv[j][1] - self.uv[i][1]];
            dx[k] = [p[b][0] - p[a][0], p[b][1] - p[a][1]];
            let c = self.w[t][k];
            for r in 0..2 {
                for q in 0..2 {
                    s[r][q] += c * du[k][r] * dx[k][q];
                }
            }
        }
        let rot = fit_rotation(s);
        let mut e = 0.0;
        for k in 0..3 {
            let rx = [rot[0][0] * dx[k][0] + rot[0][1] * dx[k][1], rot[1][0] * dx[k][0] + rot[1][1] * dx[k][1]];
            e += 0.5 * self.w[t][k] * ((du[k][0] - rx[0]).powi(2) + (du[k][1] - rx[1]).powi(2));
        }
        (rot, e)
    }

    fn sum_energy(&self) -> f64 {
        // Sequential sum in triangle order: the same bits whatever the thread count.
        self.tri_energy.iter().sum::<f64>() * self.inv_area
    }
}

impl LocalGlobal for CpuArap {
    fn local_step(&mut self) -> Result<f64> {
        let this = &*self;
        let fitted: Vec<([[f64; 2]; 2], f64)> = (0..this.tris.len()).into_par_iter().with_min_len(1024).map(|t| this.fit(t)).collect();
        for (t, (r, e)) in fitted.into_iter().enumerate() {
            self.rot[t] = r;
            self.tri_energy[t] = e;
        }
        Ok(self.sum_energy())
    }

    fn global_step(&mut self) -> Result<SolveInfo> {
        // Right-hand side as a per-vertex gather: b_i = Σ_{corners of i} c R_t (x_i − x_j).
        let this = &*self;
        let n = this.uv.len();
        let rows: Vec<(usize, [f64; 2])> = (0..n)
            .into_par_iter()
            .with_min_len(1024)
            .filter_map(|i| {
                let r = this.layout.get(i)?;
                let mut b = this.pinned_rhs[r];
                for &c in &this.vt_idx[this.vt_off[i] as usize..this.vt_off[i + 1] as usize] {
                    let (t, k) = (c as usize / 3, c as usize % 3);
                    let p = &this.corners[t];
                    let rot = &this.rot[t];
                    for (o, wk) in [((k + 1) % 3, (k + 2) % 3), ((k + 2) % 3, (k + 1) % 3)] {
                        // Edge (i, o) is opposite corner wk.
                        let c = this.w[t][wk];
                        let d = [p[k][0] - p[o][0], p[k][1] - p[o][1]];
                        b[0] += c * (rot[0][0] * d[0] + rot[0][1] * d[1]);
                        b[1] += c * (rot[1][0] * d[0] + rot[1][1] * d[1]);
                    }
                }
                Some((r, b))
            })
            .collect();
        for (r, b) in rows {
            self.rhs[(r, 0)] = b[0];
            self.rhs[(r, 1)] = b[1];
        }
        self.chol.solve_in_place(self.rhs.as_mut());
        for i in 0..n {
            if let Some(r) = self.layout.get(i) {
                self.uv[i] = [self.rhs[(r, 0)], self.rhs[(r, 1)]];
            }
        }
        if self.uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
            return Err(Error::Solver("ARAP global step produced a non-finite solution".into()));
        }
        Ok(SolveInfo::default())
    }

    fn energy(&mut self) -> Result<f64> {
        let this = &*self;
        let e: Vec<f64> = (0..this.tris.len()).into_par_iter().with_min_len(1024).map(|t| this.fit(t).1).collect();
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
