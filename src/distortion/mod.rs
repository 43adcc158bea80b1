//! Distortion of a UV map and checks that it is injective.
//!
//! Imports nothing above `geometry::` and `mesh::`.
//!
//! * [`svd2`]: the signed 2x2 SVD and the closest rotation (`f64`, and the `f32` mirrors of the
//!   GPU kernels).
//! * Per triangle (this file) the Jacobian `J` of the affine map from the triangle's isometric 2D
//!   frame to UV, and its *signed* singular values `s1 >= |s2|` (`s2 < 0` on flipped triangles).
//! * [`energy`]: the table of per-triangle energies as functions of `(s1, s2)` ([`Energy`]).
//! * [`metrics`](mod@metrics): area-weighted energies: ARAP, conformal (LSCM), area distortion,
//!   MIPS, AMIPS and symmetric Dirichlet ([`Metrics`], [`metrics()`]).
//! * [`injectivity`]: local injectivity, signed UV angle sums at the vertices
//!   ([`local_injectivity`]); global injectivity, self-intersections of the UV boundary
//!   ([`boundary_crossings`]), with exact orientation predicates (Shewchuk's adaptive
//!   `orient2d`, crate `robust`).
//! * [`seams`]: the seam check of a cut map (one rigid motion per seam segment).
//!
//! Everything is deterministic and independent of the number of threads: per-triangle work is
//! split into fixed-size chunks and partial sums are added in chunk order.

pub mod energy;
pub mod injectivity;
pub mod metrics;
pub mod seams;
pub mod svd2;
#[cfg(test)]
pub(crate) mod testutil;

pub use energy::Energy;
pub use injectivity::{
    BOUNDARY_ANGLE_TOL, INTERIOR_ANGLE_TOL, LocalInjectivity, boundary_crossings, boundary_edges,
    local_injectivity, non_positive_triangles,
};
pub use metrics::{Metrics, metrics};
pub use svd2::{
    Svd2, Svd2F32, closest_rotation, closest_rotation_f32, signed_svd2, signed_svd2_f32,
};

use crate::geometry::Frames;
use crate::mesh::Mesh;
use rayon::prelude::*;

/// Triangles per parallel work item (fixed, so that sums do not depend on the thread count).
const CHUNK: usize = 4096;

// ---------------------------------------------------------------------------------------------
// Jacobians and per-triangle distortion
// ---------------------------------------------------------------------------------------------

/// Largest area, relative to the square of the longest edge, of a triangle taken as degenerate
/// by [`is_degenerate_frame`].
pub const DEGENERATE_AREA: f64 = 1e-300;

/// The degenerate-triangle test of the `f64` code (Jacobians, SLIM's gradients): the triangle
/// with isometric frame edges `e1`, `e2` has no usable Jacobian when its area `|e1 × e2| / 2`
/// is at most [`DEGENERATE_AREA`] times its longest squared edge (in practice: exactly zero
/// area), or the frame is not finite.
#[inline]
pub fn is_degenerate_frame(e1: [f64; 2], e2: [f64; 2]) -> bool {
    let det = e1[0] * e2[1] - e2[0] * e1[1];
    let e3 = [e2[0] - e1[0], e2[1] - e1[1]];
    let sq = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    let l2 = sq(e1).max(sq(e2)).max(sq(e3));
    !det.is_finite() || 0.5 * det.abs() <= DEGENERATE_AREA * l2
}

/// Jacobian of the affine map from triangle `t`'s isometric frame to UV:
/// `J = [uv1 − uv0, uv2 − uv0] · [e1, e2]⁻¹` (2x2, columns are edge vectors, `J[row][col]`).
///
/// `None` for a degenerate 3D triangle ([`is_degenerate_frame`]) or `t` out of range.
pub fn jacobian(frames: &Frames, t: usize, uv: [[f64; 2]; 3]) -> Option<[[f64; 2]; 2]> {
    let e1 = *frames.e1.get(t)?;
    let e2 = *frames.e2.get(t)?;
    if is_degenerate_frame(e1, e2) {
        return None;
    }
    let det = e1[0] * e2[1] - e2[0] * e1[1];
    // [e1, e2]⁻¹ = [[e2y, −e2x], [−e1y, e1x]] / det
    let inv = [[e2[1] / det, -e2[0] / det], [-e1[1] / det, e1[0] / det]];
    let d1 = [uv[1][0] - uv[0][0], uv[1][1] - uv[0][1]];
    let d2 = [uv[2][0] - uv[0][0], uv[2][1] - uv[0][1]];
    Some([
        [
            d1[0] * inv[0][0] + d2[0] * inv[1][0],
            d1[0] * inv[0][1] + d2[0] * inv[1][1],
        ],
        [
            d1[1] * inv[0][0] + d2[1] * inv[1][0],
            d1[1] * inv[0][1] + d2[1] * inv[1][1],
        ],
    ])
}

/// Signed singular values of every triangle's Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleDistortion {
    /// `[s1, s2]`, `s1 >= |s2|`, `s2 < 0` on flipped triangles; `[0, 0]` on degenerate ones.
    pub s: Vec<[f64; 2]>,
    /// Negative signed UV area (exact orientation test), degenerate triangles included.
    pub flipped: Vec<bool>,
    /// Degenerate 3D triangle: no Jacobian (see [`jacobian`]).
    pub degenerate: Vec<bool>,
}

#[inline]
fn uv_at(uv: &[[f64; 2]], v: u32) -> [f64; 2] {
    uv.get(v as usize).copied().unwrap_or([f64::NAN; 2])
}

#[inline]
fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// Exact orientation of `(a, b, c)`: positive counter-clockwise, 0 collinear; its magnitude is
/// twice the signed area (to within rounding). NaN if a coordinate is not finite.
#[inline]
pub(crate) fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    if !(finite2(a) && finite2(b) && finite2(c)) {
        return f64::NAN;
    }
    robust::orient2d(
        robust::Coord { x: a[0], y: a[1] },
        robust::Coord { x: b[0], y: b[1] },
        robust::Coord { x: c[0], y: c[1] },
    )
}

/// Everything known about one triangle.
struct TriEval {
    s: [f64; 2],
    flipped: bool,
    degenerate: bool,
    /// Signed UV area.
    uv_area: f64,
    area_3d: f64,
}

fn eval_triangle(mesh: &Mesh, frames: &Frames, uv: &[[f64; 2]], t: usize) -> TriEval {
    let p = mesh.triangles[t].map(|v| uv_at(uv, v));
    let o = orient(p[0], p[1], p[2]);
    let area_3d = frames.area.get(t).copied().unwrap_or(0.0);
    let flipped = o < 0.0;
    let (s, degenerate) = match jacobian(frames, t, p) {
        None => ([0.0, 0.0], true),
        Some(j) => {
            let mut s = signed_svd2(j).s;
            // Make the sign of s2 follow the exact UV orientation (they can only disagree when
            // |s2| is at rounding level), so that flipped ⇔ s2 < 0.
            if o == 0.0 {
                s[1] = 0.0;
            } else if (o < 0.0) != (s[1] < 0.0) && s[1] != 0.0 {
                s[1] = -s[1];
            }
            (s, false)
        }
    };
    TriEval {
        s,
        flipped,
        degenerate,
        uv_area: 0.5 * o,
        area_3d,
    }
}

/// Signed singular values, flips and degeneracy of every triangle of `mesh` under `uv`.
///
/// `uv` is indexed by vertex; a vertex without a UV (index past the end) counts as NaN.
pub fn triangle_distortion(mesh: &Mesh, frames: &Frames, uv: &[[f64; 2]]) -> TriangleDistortion {
    let nt = mesh.triangles.len();
    let mut s = vec![[0.0; 2]; nt];
    let mut flipped = vec![false; nt];
    let mut degenerate = vec![false; nt];
    s.par_chunks_mut(CHUNK)
        .zip(flipped.par_chunks_mut(CHUNK))
        .zip(degenerate.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, ((s, f), d))| {
            for k in 0..s.len() {
                let r = eval_triangle(mesh, frames, uv, ci * CHUNK + k);
                s[k] = r.s;
                f[k] = r.flipped;
                d[k] = r.degenerate;
            }
        });
    TriangleDistortion {
        s,
        flipped,
        degenerate,
    }
}
