//! The ARAP global system both backends take (the CPU factors it, the GPU uploads it as CSR):
//! the cotangent Laplacian with the fixed vertex eliminated, its constant right-hand-side term,
//! and the vertex → corner incidence the right-hand-side gather walks (Liu et al. 2008).
//! Imports `methods::Prepared`, `geometry`, `solve::` and `error`; nothing from either backend.

use crate::error::{Error, Result};
use crate::methods::Prepared;
use crate::solve::{Layout, Triplets};

/// The edge opposite each corner of every triangle in its isometric frame,
/// `Δx_k = x_{k+2} − x_{k+1}`.
pub fn opposite_edges(frames: &crate::geometry::Frames) -> Vec<[[f64; 2]; 3]> {
    (0..frames.area.len())
        .map(|t| {
            let c = frames.corners(t);
            [0, 1, 2].map(|k| {
                let (a, b) = (c[(k + 1) % 3], c[(k + 2) % 3]);
                [b[0] - a[0], b[1] - a[1]]
            })
        })
        .collect()
}

/// The ARAP global system shared by every backend: the cotangent Laplacian with the fixed
/// vertex eliminated (lower triangle), its constant right-hand-side term, and the incidence the
/// right-hand-side gather walks.
pub struct ArapSystem {
    pub tris: Vec<[u32; 3]>,
    /// `Δx_k` per triangle (see [`opposite_edges`]).
    pub dx: Vec<[[f64; 2]; 3]>,
    /// Cotangent weights per triangle.
    pub w: Vec<[f64; 3]>,
    pub layout: Layout,
    /// Lower triangle of `L_ff` (`L_ij = −Σ c`, `L_ii = Σ c`).
    pub matrix: faer::sparse::SparseColMat<usize, f64>,
    /// `−L_fp u_p` per free row.
    pub pinned_rhs: Vec<[f64; 2]>,
    /// Vertex → (triangle, corner) incidence as CSR over vertices: corner id `3t + k`.
    pub vt_off: Vec<u32>,
    pub vt_idx: Vec<u32>,
    /// Vertex of each free row.
    pub free_vertex: Vec<u32>,
    pub total_area: f64,
}

impl ArapSystem {
    /// Assembles the system for `start`, vertex `fixed` kept at its start position.
    pub fn new(p: &Prepared, start: &[[f64; 2]], fixed: u32) -> Result<ArapSystem> {
        let n = p.mesh.num_vertices();
        if start.len() != n {
            return Err(Error::Invalid(format!(
                "start map has {} UVs for {n} vertices",
                start.len()
            )));
        }
        if fixed as usize >= n {
            return Err(Error::Invalid(format!(
                "fixed vertex {fixed} out of range ({n} vertices)"
            )));
        }
        let tris = p.mesh.triangles.clone();
        let dx = opposite_edges(&p.frames);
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
        let matrix = trip.build(layout.free)?;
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
        let free_vertex = (0..n as u32)
            .filter(|&v| layout.get(v as usize).is_some())
            .collect();
        Ok(ArapSystem {
            tris,
            dx,
            w,
            layout,
            matrix,
            pinned_rhs,
            vt_off,
            vt_idx,
            free_vertex,
            total_area: p.total_area(),
        })
    }
}
