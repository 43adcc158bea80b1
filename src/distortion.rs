//! Distortion of a UV map and checks that it is injective.
//!
//! * Per triangle the Jacobian `J` of the affine map from the triangle's isometric 2D frame to
//!   UV, and its *signed* singular values `s1 >= |s2|` (`s2 < 0` on flipped triangles).
//! * Area-weighted energies: ARAP, conformal (LSCM), area distortion, MIPS, AMIPS and symmetric
//!   Dirichlet ([`Metrics`], [`metrics`]).
//! * Local injectivity: signed UV angle sums at the vertices ([`local_injectivity`]).
//! * Global injectivity: self-intersections of the UV boundary ([`boundary_crossings`]), with
//!   exact orientation predicates (Shewchuk's adaptive `orient2d`, crate `robust`).
//!
//! Everything is deterministic and independent of the number of threads: per-triangle work is
//! split into fixed-size chunks and partial sums are added in chunk order.

use crate::geometry::Frames;
use crate::mesh::{Mesh, Topology};
use rayon::prelude::*;
use std::f64::consts::TAU;

/// Triangles per parallel work item (fixed, so that sums do not depend on the thread count).
const CHUNK: usize = 4096;

/// Largest deviation of an interior vertex's signed UV angle sum from `2π` still taken as a
/// single winding. In exact arithmetic the sum is `2π·w` (`w` the winding number of the UV
/// one-ring round the vertex) when no incident UV triangle is degenerate; rounding is ~1e-13,
/// so any value well below π would do.
pub const INTERIOR_ANGLE_TOL: f64 = 1e-6;

/// A boundary vertex is locally injective when its signed UV angle sum lies in
/// `(0, 2π − BOUNDARY_ANGLE_TOL)`: a sum reaching `2π` means the two boundary edges at the
/// vertex meet or overlap in UV. The sum is continuous here, so the tolerance only has to exceed
/// rounding (~1e-13).
pub const BOUNDARY_ANGLE_TOL: f64 = 1e-9;

type M2 = [[f64; 2]; 2];
const IDENTITY: M2 = [[1.0, 0.0], [0.0, 1.0]];
const IDENTITY_F32: [[f32; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

// ---------------------------------------------------------------------------------------------
// Signed 2x2 SVD
// ---------------------------------------------------------------------------------------------

/// Signed singular value decomposition of a 2x2 matrix: `m = U diag(s[0], s[1]) Vᵀ` with `U`, `V`
/// rotations (det +1), `s[0] >= |s[1]|`, and `s[1] < 0` exactly when `det m < 0`.
/// Matrices are row-major: `m[row][col]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Svd2 {
    pub u: [[f64; 2]; 2],
    pub s: [f64; 2],
    pub v: [[f64; 2]; 2],
}

/// The `f32` counterpart of [`Svd2`], as computed by [`signed_svd2_f32`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Svd2F32 {
    pub u: [[f32; 2]; 2],
    pub s: [f32; 2],
    pub v: [[f32; 2]; 2],
}

/// `2^k` for `-1022 <= k <= 1023`.
#[inline]
fn pow2(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// Binary exponent `e` of a finite `x > 0`: `2^e <= x < 2^(e+1)` (subnormals included).
#[inline]
fn exponent(x: f64) -> i32 {
    let e = ((x.to_bits() >> 52) & 0x7ff) as i32;
    if e == 0 {
        (((x * pow2(64)).to_bits() >> 52) & 0x7ff) as i32 - 1023 - 64
    } else {
        e - 1023
    }
}

/// `x · 2^k` for `|k| <= 2044`, in two exact steps (exact unless the result is subnormal).
#[inline]
fn ldexp(x: f64, k: i32) -> f64 {
    let k1 = k / 2;
    x * pow2(k1) * pow2(k - k1)
}

/// `2^k` for `-126 <= k <= 127`.
#[inline]
fn pow2_f32(k: i32) -> f32 {
    f32::from_bits(((k + 127) as u32) << 23)
}

/// Binary exponent of a finite `x > 0` (WGSL: `frexp(x).exp - 1`).
#[inline]
fn exponent_f32(x: f32) -> i32 {
    let e = ((x.to_bits() >> 23) & 0xff) as i32;
    if e == 0 {
        (((x * pow2_f32(32)).to_bits() >> 23) & 0xff) as i32 - 127 - 32
    } else {
        e - 127
    }
}

/// `x · 2^k` (WGSL: `ldexp(x, k)`).
#[inline]
fn ldexp_f32(x: f32, k: i32) -> f32 {
    let k1 = k / 2;
    x * pow2_f32(k1) * pow2_f32(k - k1)
}

/// `a d − b c` with Kahan's fused-multiply-add algorithm: error at most ~2 ulp of the result,
/// so its sign is exact (barring underflow) and it is 0 exactly when `a d = b c`.
#[inline]
fn det2(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = b * c;
    let e = (-b).mul_add(c, w); // w − b c, exactly
    let f = a.mul_add(d, -w); // a d − w, rounded once
    f + e
}

/// [`det2`] in `f32` (WGSL: `fma`).
#[inline]
fn det2_f32(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let w = b * c;
    let e = (-b).mul_add(c, w);
    let f = a.mul_add(d, -w);
    f + e
}

#[inline]
fn rot(angle: f64) -> M2 {
    let (s, c) = angle.sin_cos();
    [[c, -s], [s, c]]
}

#[inline]
fn rot_f32(angle: f32) -> [[f32; 2]; 2] {
    let (s, c) = angle.sin_cos();
    [[c, -s], [s, c]]
}

/// Closed-form signed SVD of a 2x2 matrix `m = [[a, b], [c, d]]`.
///
/// Split `m` into a similarity and an anti-similarity part,
/// `m = [[E, −H], [H, E]] + [[F, G], [G, −F]]` with `E = (a+d)/2`, `F = (a−d)/2`,
/// `G = (c+b)/2`, `H = (c−b)/2`. With `Q = |(E, H)|`, `R = |(F, G)|`, `α = atan2(H, E)`,
/// `β = atan2(G, F)`:
///
/// `m = Q·Rot(α) + R·Rot(β)·diag(1, −1) = Rot(φ) · diag(Q + R, Q − R) · Rot(θ)`,
/// `φ = (α + β)/2`, `θ = (α − β)/2`, so `U = Rot(φ)`, `V = Rot(−θ)`, `s1 = Q + R`,
/// and `s1·s2 = Q² − R² = det m`.
///
/// For accuracy `s2` is taken as `det m / s1` with `det m` from Kahan's FMA determinant (high
/// relative accuracy even for nearly singular `m`, and exactly the sign of `det m`) rather than
/// from the cancelling `Q − R`; the matrix is first scaled by a power of two so that
/// `1 <= max|m_ij| < 2` (no overflow or harmful underflow anywhere in the range of `f64`; the
/// sign of `s2` is exact unless `|det m| < ~1e-300·s1²`, where the determinant underflows).
/// `m = 0` gives `U = V = I`, `s = 0`. Non-finite input gives `U = V = I` and `s = NaN`.
pub fn signed_svd2(m: [[f64; 2]; 2]) -> Svd2 {
    let [[a, b], [c, d]] = m;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return Svd2 {
            u: IDENTITY,
            s: [f64::NAN; 2],
            v: IDENTITY,
        };
    }
    let mx = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if mx == 0.0 {
        return Svd2 {
            u: IDENTITY,
            s: [0.0, 0.0],
            v: IDENTITY,
        };
    }
    let k = exponent(mx);
    let (a, b, c, d) = (ldexp(a, -k), ldexp(b, -k), ldexp(c, -k), ldexp(d, -k));
    let e = 0.5 * (a + d);
    let f = 0.5 * (a - d);
    let g = 0.5 * (c + b);
    let h = 0.5 * (c - b);
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    // Q² + R² = ‖m‖²_F / 2 >= 1/2 after scaling, so s1 >= 1/√2.
    let s1 = q + r;
    let s2 = (det2(a, b, c, d) / s1).clamp(-s1, s1);
    let alpha = h.atan2(e);
    let beta = g.atan2(f);
    let phi = 0.5 * (alpha + beta);
    let theta = 0.5 * (alpha - beta);
    Svd2 {
        u: rot(phi),
        s: [ldexp(s1, k), ldexp(s2, k)],
        v: rot(-theta),
    }
}

/// The rotation closest to `m` in the Frobenius norm, `U Vᵀ` of [`signed_svd2`]: the rotation
/// factor of the polar decomposition restricted to SO(2). Since
/// `‖Rot(γ) − m‖²_F = const − 4 (E cos γ + H sin γ)` it is `Rot(atan2(H, E))`, i.e. the
/// normalised similarity part `[[E, −H], [H, E]] / Q`. For `det m > 0` this is the polar factor;
/// when `Q = 0` (including `m = 0`) every rotation is equally close and the identity is returned.
pub fn closest_rotation(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let [[a, b], [c, d]] = m;
    // Halving first keeps the sums finite for any finite input.
    let e = 0.5 * a + 0.5 * d;
    let h = 0.5 * c - 0.5 * b;
    let mx = e.abs().max(h.abs());
    if !(e.is_finite() && h.is_finite()) || mx == 0.0 {
        return IDENTITY;
    }
    let (e, h) = (e / mx, h / mx);
    let q = (e * e + h * h).sqrt();
    let (co, si) = (e / q, h / q);
    [[co, -si], [si, co]]
}

/// `f32` mirror of [`signed_svd2`], written as the GPU shader computes it (same formula, WGSL
/// builtins `frexp`/`ldexp`, `fma`, `sqrt`, `atan2`, `sin`, `cos`). Agrees with the `f64`
/// version (run on the same, `f32`-representable, matrix) to about `16·u·s1` in the singular
/// values, `u = 2⁻²⁴ ≈ 6e-8` (see the tests for the derivation); the sign of `s2` is the exact
/// sign of `det m`.
pub fn signed_svd2_f32(m: [[f32; 2]; 2]) -> Svd2F32 {
    let [[a, b], [c, d]] = m;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return Svd2F32 {
            u: IDENTITY_F32,
            s: [f32::NAN; 2],
            v: IDENTITY_F32,
        };
    }
    let mx = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if mx == 0.0 {
        return Svd2F32 {
            u: IDENTITY_F32,
            s: [0.0, 0.0],
            v: IDENTITY_F32,
        };
    }
    let k = exponent_f32(mx);
    let (a, b, c, d) = (
        ldexp_f32(a, -k),
        ldexp_f32(b, -k),
        ldexp_f32(c, -k),
        ldexp_f32(d, -k),
    );
    let e = 0.5 * (a + d);
    let f = 0.5 * (a - d);
    let g = 0.5 * (c + b);
    let h = 0.5 * (c - b);
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    let s1 = q + r;
    let s2 = (det2_f32(a, b, c, d) / s1).clamp(-s1, s1);
    let alpha = h.atan2(e);
    let beta = g.atan2(f);
    let phi = 0.5 * (alpha + beta);
    let theta = 0.5 * (alpha - beta);
    Svd2F32 {
        u: rot_f32(phi),
        s: [ldexp_f32(s1, k), ldexp_f32(s2, k)],
        v: rot_f32(-theta),
    }
}

/// `f32` mirror of [`closest_rotation`] (same formula as the shader).
pub fn closest_rotation_f32(m: [[f32; 2]; 2]) -> [[f32; 2]; 2] {
    let [[a, b], [c, d]] = m;
    let e = 0.5 * a + 0.5 * d;
    let h = 0.5 * c - 0.5 * b;
    let mx = e.abs().max(h.abs());
    if !(e.is_finite() && h.is_finite()) || mx == 0.0 {
        return IDENTITY_F32;
    }
    let (e, h) = (e / mx, h / mx);
    let q = (e * e + h * h).sqrt();
    let (co, si) = (e / q, h / q);
    [[co, -si], [si, co]]
}

// ---------------------------------------------------------------------------------------------
// Jacobians and per-triangle distortion
// ---------------------------------------------------------------------------------------------

/// Jacobian of the affine map from triangle `t`'s isometric frame to UV:
/// `J = [uv1 − uv0, uv2 − uv0] · [e1, e2]⁻¹` (2x2, columns are edge vectors, `J[row][col]`).
///
/// `None` for a degenerate 3D triangle: area at most `1e-300` times its longest squared edge
/// (in practice: exactly zero area), non-finite frame, or `t` out of range.
pub fn jacobian(frames: &Frames, t: usize, uv: [[f64; 2]; 3]) -> Option<[[f64; 2]; 2]> {
    let e1 = *frames.e1.get(t)?;
    let e2 = *frames.e2.get(t)?;
    let det = e1[0] * e2[1] - e2[0] * e1[1];
    let e3 = [e2[0] - e1[0], e2[1] - e1[1]];
    let sq = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
    let l2 = sq(e1).max(sq(e2)).max(sq(e3));
    if !det.is_finite() || 0.5 * det.abs() <= 1e-300 * l2 {
        return None;
    }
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

// ---------------------------------------------------------------------------------------------
// Energies
// ---------------------------------------------------------------------------------------------

/// Distortion and injectivity summary of a UV map.
///
/// Energies are area-weighted means over the non-degenerate triangles (weights: 3D areas,
/// normalised by their total), written with the signed singular values `s1 >= |s2|` of each
/// triangle's Jacobian. With no non-degenerate triangle the means are 0 and the barrier energies
/// `None`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Metrics {
    /// As-rigid-as-possible energy `(s1 − 1)² + (s2 − 1)²` (Liu et al. 2008); 0 for isometries.
    pub arap: f64,
    /// Conformal energy `(s1 − s2)² / 2`, LSCM's energy (Lévy et al. 2002) with signed `s2`;
    /// 0 for similarities.
    pub conformal: f64,
    /// `|ln(s1 s2)|`, area-weighted mean over the non-flipped triangles with `s1 s2 > 0` (and
    /// normalised by *their* area; 0 if there are none); 0 for area-preserving maps.
    pub area_distortion: f64,
    /// MIPS energy `s1/s2 + s2/s1` (Hormann and Greiner 2000); 2 for similarities.
    pub mips: Option<f64>,
    /// Advanced MIPS (Fu, Liu and Guo 2015) with α = 1/2 and exponent scale 1:
    /// `exp(α·(s1/s2 + s2/s1)/2 + (1 − α)·(s1 s2 + 1/(s1 s2))/2)`; `e` for isometries.
    pub amips: Option<f64>,
    /// Symmetric Dirichlet energy `s1² + s2² + s1⁻² + s2⁻²` (Smith and Schaefer 2015); 4 for
    /// isometries.
    pub symmetric_dirichlet: Option<f64>,
    /// Largest `s1` over the non-degenerate triangles (0 if none).
    pub max_stretch: f64,
    /// Smallest (signed) `s2` over the non-degenerate triangles (0 if none).
    pub min_singular: f64,
    /// Triangles with negative signed UV area (degenerate ones included).
    pub flipped: usize,
    /// Degenerate 3D triangles (no Jacobian).
    pub degenerate: usize,
    pub triangles: usize,
    /// Sum of the signed UV areas.
    pub uv_area: f64,
    /// Sum of the 3D areas.
    pub area_3d: f64,
    pub local_injectivity: LocalInjectivity,
    /// Intersecting pairs of UV boundary edges (see [`boundary_crossings`]).
    pub boundary_crossings: usize,
}

#[derive(Clone, Copy)]
struct Acc {
    area: f64,
    arap: f64,
    conformal: f64,
    ad: f64,
    ad_area: f64,
    mips: f64,
    amips: f64,
    symdir: f64,
    barrier_ok: bool,
    max_s1: f64,
    min_s2: f64,
    nondegenerate: usize,
    flipped: usize,
    degenerate: usize,
    uv_area: f64,
    area_3d: f64,
}

impl Acc {
    fn new() -> Acc {
        Acc {
            area: 0.0,
            arap: 0.0,
            conformal: 0.0,
            ad: 0.0,
            ad_area: 0.0,
            mips: 0.0,
            amips: 0.0,
            symdir: 0.0,
            barrier_ok: true,
            max_s1: f64::NEG_INFINITY,
            min_s2: f64::INFINITY,
            nondegenerate: 0,
            flipped: 0,
            degenerate: 0,
            uv_area: 0.0,
            area_3d: 0.0,
        }
    }

    fn add(&mut self, r: &TriEval) {
        self.area_3d += r.area_3d;
        self.uv_area += r.uv_area;
        self.flipped += r.flipped as usize;
        if r.degenerate {
            self.degenerate += 1;
            return;
        }
        let [s1, s2] = r.s;
        let w = r.area_3d;
        self.nondegenerate += 1;
        self.area += w;
        self.arap += w * ((s1 - 1.0).powi(2) + (s2 - 1.0).powi(2));
        self.conformal += w * 0.5 * (s1 - s2).powi(2);
        let j = s1 * s2;
        if !r.flipped && j > 0.0 {
            self.ad += w * j.ln().abs();
            self.ad_area += w;
        }
        if r.flipped || s2.is_nan() || s2 <= 0.0 {
            self.barrier_ok = false;
        } else {
            let ratio = s1 / s2 + s2 / s1;
            self.mips += w * ratio;
            self.amips += w * (0.5 * 0.5 * ratio + 0.5 * 0.5 * (j + 1.0 / j)).exp();
            self.symdir += w * (s1 * s1 + s2 * s2 + 1.0 / (s1 * s1) + 1.0 / (s2 * s2));
        }
        self.max_s1 = self.max_s1.max(s1);
        self.min_s2 = self.min_s2.min(s2);
    }

    fn merge(&mut self, o: &Acc) {
        self.area += o.area;
        self.arap += o.arap;
        self.conformal += o.conformal;
        self.ad += o.ad;
        self.ad_area += o.ad_area;
        self.mips += o.mips;
        self.amips += o.amips;
        self.symdir += o.symdir;
        self.barrier_ok &= o.barrier_ok;
        self.max_s1 = self.max_s1.max(o.max_s1);
        self.min_s2 = self.min_s2.min(o.min_s2);
        self.nondegenerate += o.nondegenerate;
        self.flipped += o.flipped;
        self.degenerate += o.degenerate;
        self.uv_area += o.uv_area;
        self.area_3d += o.area_3d;
    }
}

/// All distortion measures of `uv` on `mesh` ([`Metrics`]); `topo` must be built from `mesh`.
///
/// The barrier energies (MIPS, AMIPS, symmetric Dirichlet) are `None` when any non-degenerate
/// triangle is flipped or has `s2 = 0` (they are infinite there), or when the mean overflows.
pub fn metrics(mesh: &Mesh, topo: &Topology, frames: &Frames, uv: &[[f64; 2]]) -> Metrics {
    let nt = mesh.triangles.len();
    let partials: Vec<Acc> = (0..nt.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut a = Acc::new();
            for t in c * CHUNK..nt.min((c + 1) * CHUNK) {
                a.add(&eval_triangle(mesh, frames, uv, t));
            }
            a
        })
        .collect();
    let mut acc = Acc::new();
    for p in &partials {
        acc.merge(p);
    }
    let have = acc.nondegenerate > 0 && acc.area > 0.0;
    let mean = |x: f64| if have { x / acc.area } else { 0.0 };
    let barrier = |x: f64| {
        if have && acc.barrier_ok {
            let v = x / acc.area;
            v.is_finite().then_some(v)
        } else {
            None
        }
    };
    Metrics {
        arap: mean(acc.arap),
        conformal: mean(acc.conformal),
        area_distortion: if acc.ad_area > 0.0 {
            acc.ad / acc.ad_area
        } else {
            0.0
        },
        mips: barrier(acc.mips),
        amips: barrier(acc.amips),
        symmetric_dirichlet: barrier(acc.symdir),
        max_stretch: if acc.nondegenerate > 0 {
            acc.max_s1
        } else {
            0.0
        },
        min_singular: if acc.nondegenerate > 0 {
            acc.min_s2
        } else {
            0.0
        },
        flipped: acc.flipped,
        degenerate: acc.degenerate,
        triangles: nt,
        uv_area: acc.uv_area,
        area_3d: acc.area_3d,
        local_injectivity: local_injectivity(topo, uv),
        boundary_crossings: boundary_crossings(&boundary_edges(topo), uv),
    }
}

// ---------------------------------------------------------------------------------------------
// Local injectivity
// ---------------------------------------------------------------------------------------------

/// Vertices where the UV map is not locally injective, judged by signed angle sums.
///
/// A map is locally injective iff no triangle is flipped or collapsed (see [`Metrics`]) *and*
/// no vertex is bad here: a flip-free map can still wind twice round a vertex.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct LocalInjectivity {
    /// Interior vertices whose angle sum is not `2π` (within [`INTERIOR_ANGLE_TOL`]).
    pub bad_interior: usize,
    /// Boundary vertices whose angle sum is not in `(0, 2π − BOUNDARY_ANGLE_TOL)`.
    pub bad_boundary: usize,
    /// Smallest bad vertex index.
    pub first_bad_vertex: Option<u32>,
}

/// Signed UV corner angles of a triangle: `atan2(|cross|, dot)` at each corner, signed by the
/// triangle's exact UV orientation; 0 for a triangle of zero UV area, NaN for non-finite UVs.
fn corner_angles(p: [[f64; 2]; 3]) -> [f64; 3] {
    let o = orient(p[0], p[1], p[2]);
    if o.is_nan() {
        return [f64::NAN; 3];
    }
    if o == 0.0 {
        return [0.0; 3];
    }
    let sign = o.signum();
    let mut a = [0.0; 3];
    for k in 0..3 {
        let (p0, p1, p2) = (p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
        let q = [p1[0] - p0[0], p1[1] - p0[1]];
        let r = [p2[0] - p0[0], p2[1] - p0[1]];
        let cross = q[0] * r[1] - q[1] * r[0];
        let dot = q[0] * r[0] + q[1] * r[1];
        a[k] = sign * cross.abs().atan2(dot);
    }
    a
}

/// Per vertex, the sum of the signed UV corner angles of its triangles ([`corner_angles`]):
/// interior vertices must sum to `2π` (within [`INTERIOR_ANGLE_TOL`]), boundary vertices
/// (`topo.on_boundary`) to a value in `(0, 2π − BOUNDARY_ANGLE_TOL)`. Unreferenced vertices are
/// skipped; a vertex with a non-finite or missing UV is bad.
pub fn local_injectivity(topo: &Topology, uv: &[[f64; 2]]) -> LocalInjectivity {
    let tris = &topo.triangles;
    let nv = topo.num_vertices;
    let mut ang = vec![[0.0f64; 3]; tris.len()];
    ang.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
        for (k, o) in out.iter_mut().enumerate() {
            *o = corner_angles(tris[c * CHUNK + k].map(|v| uv_at(uv, v)));
        }
    });
    let mut sum = vec![0.0f64; nv];
    let mut used = vec![false; nv];
    for (t, a) in tris.iter().zip(&ang) {
        for k in 0..3 {
            let v = t[k] as usize;
            if v < nv {
                sum[v] += a[k];
                used[v] = true;
            }
        }
    }
    let mut li = LocalInjectivity {
        bad_interior: 0,
        bad_boundary: 0,
        first_bad_vertex: None,
    };
    for v in 0..nv {
        if !used[v] {
            continue;
        }
        let boundary = topo.on_boundary.get(v).copied().unwrap_or(false);
        let ok = if boundary {
            sum[v] > 0.0 && sum[v] < TAU - BOUNDARY_ANGLE_TOL
        } else {
            (sum[v] - TAU).abs() <= INTERIOR_ANGLE_TOL
        };
        if !ok {
            if boundary {
                li.bad_boundary += 1;
            } else {
                li.bad_interior += 1;
            }
            li.first_bad_vertex.get_or_insert(v as u32);
        }
    }
    li
}

// ---------------------------------------------------------------------------------------------
// Global injectivity: boundary self-intersections
// ---------------------------------------------------------------------------------------------

/// Boundary edges `[a, b]` of every loop of `topo.boundary_loops`, in loop order and following
/// the triangles' orientation (closing edge included; edges from a vertex to itself skipped).
pub fn boundary_edges(topo: &Topology) -> Vec<[u32; 2]> {
    let mut out = Vec::with_capacity(topo.boundary_loops.iter().map(|l| l.len()).sum());
    for lp in &topo.boundary_loops {
        let n = lp.len();
        for i in 0..n {
            let (a, b) = (lp[i], lp[(i + 1) % n]);
            if a != b {
                out.push([a, b]);
            }
        }
    }
    out
}

#[derive(Clone, Copy, Debug)]
struct Seg {
    a: [f64; 2],
    b: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    ia: u32,
    ib: u32,
}

impl Seg {
    fn new(a: [f64; 2], b: [f64; 2], ia: u32, ib: u32) -> Seg {
        Seg {
            a,
            b,
            lo: [a[0].min(b[0]), a[1].min(b[1])],
            hi: [a[0].max(b[0]), a[1].max(b[1])],
            ia,
            ib,
        }
    }
}

/// Do `u` and `v` (collinear) point the same way? Exact: compares component signs.
#[inline]
fn same_direction(u: [f64; 2], v: [f64; 2]) -> bool {
    (u[0] > 0.0 && v[0] > 0.0)
        || (u[0] < 0.0 && v[0] < 0.0)
        || (u[1] > 0.0 && v[1] > 0.0)
        || (u[1] < 0.0 && v[1] < 0.0)
}

/// Do the closed segments touch, not counting a shared endpoint vertex (same index) when that
/// endpoint is their only contact? Exact (Shewchuk's orientation predicate), coordinates finite.
fn segments_touch(s: &Seg, t: &Seg) -> bool {
    if s.hi[0] < t.lo[0] || t.hi[0] < s.lo[0] || s.hi[1] < t.lo[1] || t.hi[1] < s.lo[1] {
        return false;
    }
    // Shared vertex P, other endpoints A (of s) and B (of t): two segments from P meet elsewhere
    // only if they are collinear and point the same way (and neither is a single point).
    let shared = if s.ia == t.ia {
        Some((s.a, s.b, t.b))
    } else if s.ia == t.ib {
        Some((s.a, s.b, t.a))
    } else if s.ib == t.ia {
        Some((s.b, s.a, t.b))
    } else if s.ib == t.ib {
        Some((s.b, s.a, t.a))
    } else {
        None
    };
    if let Some((p, a, b)) = shared {
        return orient(p, a, b) == 0.0
            && same_direction([a[0] - p[0], a[1] - p[1]], [b[0] - p[0], b[1] - p[1]]);
    }
    let o1 = orient(s.a, s.b, t.a);
    let o2 = orient(s.a, s.b, t.b);
    if (o1 > 0.0 && o2 > 0.0) || (o1 < 0.0 && o2 < 0.0) {
        return false;
    }
    let o3 = orient(t.a, t.b, s.a);
    let o4 = orient(t.a, t.b, s.b);
    if (o3 > 0.0 && o4 > 0.0) || (o3 < 0.0 && o4 < 0.0) {
        return false;
    }
    // Not strictly separated either way: they cross, or one endpoint lies on the other segment,
    // or (all four orientations zero) they are collinear, where the bounding boxes decide.
    true
}

/// A segment as the subdivision sees it: endpoints in the (possibly rotated) working frame,
/// known only to within `delta`, with its bounding box already grown by `delta`.
#[derive(Clone, Copy, Debug)]
struct FilterSeg {
    a: [f64; 2],
    b: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    delta: f64,
}

impl FilterSeg {
    fn new(a: [f64; 2], b: [f64; 2], delta: f64) -> FilterSeg {
        FilterSeg {
            a,
            b,
            lo: [a[0].min(b[0]) - delta, a[1].min(b[1]) - delta],
            hi: [a[0].max(b[0]) + delta, a[1].max(b[1]) + delta],
            delta,
        }
    }
}

/// Conservative "may the segment, grown by `delta`, touch the closed box": bounding boxes
/// overlap and the box's corners are not all on one side of the segment's line farther than
/// `delta` (separating axes; the signed distance is linear, so corners suffice), with a generous
/// tolerance so that rounding can only include, never exclude.
fn seg_touches_box(s: &FilterSeg, lo: [f64; 2], hi: [f64; 2]) -> bool {
    if s.hi[0] < lo[0] || s.lo[0] > hi[0] || s.hi[1] < lo[1] || s.lo[1] > hi[1] {
        return false;
    }
    let d = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
    let grow = s.delta * (d[0].abs() + d[1].abs()); // >= delta·|d|
    let (mut pos, mut neg) = (false, false);
    for c in [
        [lo[0], lo[1]],
        [hi[0], lo[1]],
        [lo[0], hi[1]],
        [hi[0], hi[1]],
    ] {
        let t1 = d[0] * (c[1] - s.a[1]);
        let t2 = d[1] * (c[0] - s.a[0]);
        let v = t1 - t2;
        let tol = grow + 1e-9 * (t1.abs() + t2.abs()) + 1e-290;
        if v > tol {
            pos = true;
        } else if v < -tol {
            neg = true;
        } else {
            return true; // near the line, or not finite
        }
    }
    pos && neg
}

/// The segments in the frame the subdivision works in. When the segments share a dominant
/// direction (length-weighted mean of their doubled-angle unit vectors at least 1/4 long), the
/// frame is rotated to put it on the x axis, so that dense families of parallel slanted edges
/// separate like an axis-aligned comb. The rotation `L = [[c, s], [−s, c]]` (with the rounded
/// `c`, `s`) is an exact linear map, so contacts map to contacts; evaluating it in floating point
/// moves each endpoint by at most `2√2·ε·max(|x| + |y|)`, covered by `delta = 8ε·max(|x| + |y|)`.
fn filter_frame(segs: &[Seg]) -> Vec<FilterSeg> {
    let (mut x, mut y, mut w, mut m) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for s in segs {
        let d = [s.b[0] - s.a[0], s.b[1] - s.a[1]];
        let l = d[0].hypot(d[1]);
        if l > 0.0 && l.is_finite() {
            x += (d[0] * d[0] - d[1] * d[1]) / l;
            y += 2.0 * d[0] * (d[1] / l);
            w += l;
        }
        for p in [s.a, s.b] {
            m = m.max(p[0].abs() + p[1].abs());
        }
    }
    let r = x.hypot(y);
    let anisotropic = r > 0.25 * w && r.is_finite() && (8.0 * m).is_finite();
    if !anisotropic {
        return segs.iter().map(|s| FilterSeg::new(s.a, s.b, 0.0)).collect();
    }
    let (sn, cs) = (0.5 * y.atan2(x)).sin_cos();
    let delta = 8.0 * f64::EPSILON * m;
    let rot = |p: [f64; 2]| [cs * p[0] + sn * p[1], cs * p[1] - sn * p[0]];
    segs.iter()
        .map(|s| FilterSeg::new(rot(s.a), rot(s.b), delta))
        .collect()
}

/// Segments per leaf below which a node is not split.
const LEAF_SIZE: usize = 12;
/// Deepest split.
const MAX_DEPTH: u32 = 56;

/// Adaptive kd-subdivision of the segments: leaves (lists of segment ids) whose closed boxes
/// cover the bounding box, every segment in every leaf its (conservative) box test admits.
fn build_leaves(segs: &[FilterSeg]) -> Vec<Vec<u32>> {
    let n = segs.len();
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for s in segs {
        for k in 0..2 {
            lo[k] = lo[k].min(s.lo[k]);
            hi[k] = hi[k].max(s.hi[k]);
        }
    }
    // Total ids over all nodes may grow to this before splitting stops (duplicated straddlers).
    let budget = 24 * n + 4096;
    let mut coverage = n;
    let mut leaves = Vec::new();
    // (segment ids, box, depth)
    type Node = (Vec<u32>, [f64; 2], [f64; 2], u32);
    let mut stack: Vec<Node> = vec![((0..n as u32).collect(), lo, hi, 0)];
    let mut mids: Vec<f64> = Vec::new();
    while let Some((ids, lo, hi, depth)) = stack.pop() {
        let m = ids.len();
        if m <= LEAF_SIZE || depth >= MAX_DEPTH || coverage > budget {
            leaves.push(ids);
            continue;
        }
        // Try a median split on each axis; keep the one that leaves the least pair work.
        // (pair work, left ids, right ids, left box's hi, right box's lo)
        type Split = (f64, Vec<u32>, Vec<u32>, [f64; 2], [f64; 2]);
        let mut best: Option<Split> = None;
        for axis in 0..2 {
            if hi[axis] <= lo[axis] {
                continue;
            }
            mids.clear();
            mids.extend(ids.iter().map(|&i| {
                let s = &segs[i as usize];
                0.5 * s.lo[axis] + 0.5 * s.hi[axis]
            }));
            let (_, med, _) = mids.select_nth_unstable_by(m / 2, f64::total_cmp);
            let mut cut = *med;
            if !(cut > lo[axis] && cut < hi[axis]) {
                cut = 0.5 * lo[axis] + 0.5 * hi[axis];
                if !(cut > lo[axis] && cut < hi[axis]) {
                    continue;
                }
            }
            let (mut hi_l, mut lo_r) = (hi, lo);
            hi_l[axis] = cut;
            lo_r[axis] = cut;
            let left: Vec<u32> = ids
                .iter()
                .copied()
                .filter(|&i| seg_touches_box(&segs[i as usize], lo, hi_l))
                .collect();
            let right: Vec<u32> = ids
                .iter()
                .copied()
                .filter(|&i| seg_touches_box(&segs[i as usize], lo_r, hi))
                .collect();
            let cost = (left.len() as f64).powi(2) + (right.len() as f64).powi(2);
            if best.as_ref().is_none_or(|b| cost < b.0) {
                best = Some((cost, left, right, hi_l, lo_r));
            }
        }
        match best {
            Some((cost, left, right, hi_l, lo_r)) if cost <= 0.8 * (m as f64).powi(2) => {
                coverage += left.len() + right.len() - m;
                // Right pushed first: the left child is processed (numbered) first.
                stack.push((right, lo_r, hi, depth + 1));
                stack.push((left, lo, hi_l, depth + 1));
            }
            _ => leaves.push(ids),
        }
    }
    leaves
}

/// Number of pairs of boundary edges whose UV images intersect: proper crossings, touching
/// (an endpoint on the other edge, coincident endpoints of different vertices) and collinear
/// overlaps. Pairs that share an endpoint vertex index count only if they meet elsewhere than
/// that endpoint (i.e. they overlap collinearly). 0 for an injective boundary.
///
/// Exact: the decisions use Shewchuk's adaptive `orient2d` (crate `robust`), valid while the
/// coordinates' products neither overflow nor underflow (|uv| within ~1e-150..1e150). Edges with
/// a non-finite or missing UV endpoint are ignored.
///
/// Acceleration: an adaptive kd-subdivision (median cuts on the axis that leaves the least pair
/// work, each segment sent to the children its line actually touches, so long and diagonal edges
/// are not duplicated over their bounding boxes), in a frame rotated to the segments' dominant
/// direction if they have one; all pairs are tested within each leaf and a pair is counted only
/// in the lowest-numbered leaf holding both. Cost is near `O(n log n)` for mesh boundaries, fine
/// circles, combs (axis-aligned or slanted), random walks and mixed edge lengths. Inputs with many
/// mutually close edges that no axis-aligned cut separates (a dense star, dense parallel families
/// in several slanted directions, all edges at one point) degrade towards `O(n²)`, as they would
/// with any grid. The count is an integer sum and does not depend on the thread count.
pub fn boundary_crossings(boundary_edges: &[[u32; 2]], uv: &[[f64; 2]]) -> usize {
    let segs: Vec<Seg> = boundary_edges
        .iter()
        .filter_map(|&[ia, ib]| {
            let (a, b) = (uv_at(uv, ia), uv_at(uv, ib));
            (finite2(a) && finite2(b)).then(|| Seg::new(a, b, ia, ib))
        })
        .collect();
    if segs.len() < 2 {
        return 0;
    }
    let leaves = build_leaves(&filter_frame(&segs));
    // Leaves of each segment, ascending (CSR).
    let mut offs = vec![0u32; segs.len() + 1];
    for l in &leaves {
        for &i in l {
            offs[i as usize + 1] += 1;
        }
    }
    for i in 0..segs.len() {
        offs[i + 1] += offs[i];
    }
    let mut fill = offs.clone();
    let mut seg_leaves = vec![0u32; offs[segs.len()] as usize];
    for (li, l) in leaves.iter().enumerate() {
        for &i in l {
            seg_leaves[fill[i as usize] as usize] = li as u32;
            fill[i as usize] += 1;
        }
    }
    let leaves_of = |i: u32| &seg_leaves[offs[i as usize] as usize..offs[i as usize + 1] as usize];
    // Is `leaf` the lowest leaf holding both i and j?
    let first_common = |leaf: u32, i: u32, j: u32| {
        let (a, b) = (leaves_of(i), leaves_of(j));
        let (mut p, mut q) = (0, 0);
        while p < a.len() && q < b.len() {
            if a[p] == b[q] {
                return a[p] == leaf;
            }
            if a[p] < b[q] { p += 1 } else { q += 1 }
        }
        false
    };
    let count_row = |leaf: u32, ids: &[u32], r: usize| {
        let i = ids[r];
        let si = &segs[i as usize];
        ids[r + 1..]
            .iter()
            .filter(|&&j| segments_touch(si, &segs[j as usize]) && first_common(leaf, i, j))
            .count()
    };
    leaves
        .par_iter()
        .enumerate()
        .map(|(li, ids)| {
            let leaf = li as u32;
            if ids.len() > 256 {
                (0..ids.len())
                    .into_par_iter()
                    .map(|r| count_row(leaf, ids, r))
                    .sum::<usize>()
            } else {
                (0..ids.len())
                    .map(|r| count_row(leaf, ids, r))
                    .sum::<usize>()
            }
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{E, PI};

    /// SplitMix64: small, deterministic test randomness.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        fn f(&mut self) -> f64 {
            (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
        }
        /// Uniform in [-1, 1).
        fn s(&mut self) -> f64 {
            2.0 * self.f() - 1.0
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next() % n as u64) as usize
        }
    }

    fn mul(a: M2, b: M2) -> M2 {
        let mut c = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
            }
        }
        c
    }
    fn transpose(a: M2) -> M2 {
        [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
    }
    fn frob(a: M2) -> f64 {
        (a[0][0].powi(2) + a[0][1].powi(2) + a[1][0].powi(2) + a[1][1].powi(2)).sqrt()
    }
    fn diff(a: M2, b: M2) -> M2 {
        [
            [a[0][0] - b[0][0], a[0][1] - b[0][1]],
            [a[1][0] - b[1][0], a[1][1] - b[1][1]],
        ]
    }
    fn reconstruct(d: &Svd2) -> M2 {
        mul(mul(d.u, [[d.s[0], 0.0], [0.0, d.s[1]]]), transpose(d.v))
    }
    /// Exact sign of det m (orient2d of (a, c), (b, d) about the origin).
    fn det_sign(m: M2) -> f64 {
        let o = orient([m[0][0], m[1][0]], [m[0][1], m[1][1]], [0.0, 0.0]);
        if o > 0.0 {
            1.0
        } else if o < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
    fn assert_rotation(r: M2, tol: f64, what: &str) {
        let rtr = mul(transpose(r), r);
        assert!(
            frob(diff(rtr, IDENTITY)) <= tol,
            "{what}: not orthonormal {r:?}"
        );
        let det = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        assert!((det - 1.0).abs() <= tol, "{what}: det {det}");
    }

    /// Test matrices: generic, reflections, near-singular, special.
    fn test_matrix(rng: &mut Rng, i: usize) -> M2 {
        let scale = 10f64.powf(16.0 * rng.f() - 8.0);
        let m = match i % 8 {
            0 | 1 => [[rng.s(), rng.s()], [rng.s(), rng.s()]],
            2 => {
                // reflection: Rot · diag(x, −y) · Rot
                let (x, y) = (rng.f(), rng.f());
                mul(
                    mul(rot(PI * rng.s()), [[x.max(y), 0.0], [0.0, -x.min(y)]]),
                    rot(PI * rng.s()),
                )
            }
            3 | 4 => {
                // rank 1 plus 1e-12 noise
                let (u, v) = ([rng.s(), rng.s()], [rng.s(), rng.s()]);
                let n = 1e-12;
                [
                    [u[0] * v[0] + n * rng.s(), u[0] * v[1] + n * rng.s()],
                    [u[1] * v[0] + n * rng.s(), u[1] * v[1] + n * rng.s()],
                ]
            }
            5 => {
                // exactly rank 1
                let (u, v) = ([rng.s(), rng.s()], [rng.s(), rng.s()]);
                [[u[0] * v[0], u[0] * v[1]], [u[1] * v[0], u[1] * v[1]]]
            }
            6 => {
                // rotations, scaled rotations, near-similarities
                let r = rot(PI * rng.s());
                let k = if rng.below(2) == 0 { 1.0 } else { rng.f() };
                let n = if rng.below(2) == 0 { 0.0 } else { 1e-10 };
                [
                    [k * r[0][0] + n * rng.s(), k * r[0][1]],
                    [k * r[1][0], k * r[1][1] + n * rng.s()],
                ]
            }
            _ => {
                // sparse entries: zeros, ±1, identity, diag
                let pick = |rng: &mut Rng| [0.0, 1.0, -1.0, 0.5, rng.s()][rng.below(5)];
                [[pick(rng), pick(rng)], [pick(rng), pick(rng)]]
            }
        };
        if i % 8 == 7 && rng.below(2) == 0 {
            m
        } else {
            m.map(|r| r.map(|x| x * scale))
        }
    }

    fn faer_svd(m: M2) -> (M2, [f64; 2], M2) {
        let a = faer::Mat::<f64>::from_fn(2, 2, |i, j| m[i][j]);
        let svd = a.svd().expect("faer svd");
        let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
        let um = [[u[(0, 0)], u[(0, 1)]], [u[(1, 0)], u[(1, 1)]]];
        let vm = [[v[(0, 0)], v[(0, 1)]], [v[(1, 0)], v[(1, 1)]]];
        (um, [s[0], s[1]], vm)
    }

    #[test]
    fn signed_svd_matches_faer() {
        let mut rng = Rng(1);
        let mut worst = [0.0f64; 3];
        for i in 0..100_000 {
            let m = test_matrix(&mut rng, i);
            let d = signed_svd2(m);
            let (_, sf, _) = faer_svd(m);
            let s1 = sf[0];
            let tiny = 1e-300;
            let e0 = (d.s[0] - sf[0]).abs() / (s1 + tiny);
            let e1 = (d.s[1].abs() - sf[1]).abs() / (s1 + tiny);
            assert!(
                e0 <= 1e-12 && e1 <= 1e-12,
                "{m:?}: {:?} vs faer {sf:?}",
                d.s
            );
            assert!(d.s[0] >= d.s[1].abs(), "{m:?}: {:?}", d.s);
            let ds = det_sign(m);
            let ss = if d.s[1] > 0.0 {
                1.0
            } else if d.s[1] < 0.0 {
                -1.0
            } else {
                0.0
            };
            assert_eq!(ss, ds, "{m:?}: s {:?}", d.s);
            assert_rotation(d.u, 1e-12, "U");
            assert_rotation(d.v, 1e-12, "V");
            let nm = frob(m);
            let rec = frob(diff(reconstruct(&d), m)) / (nm + tiny);
            assert!(rec <= 1e-12, "{m:?}: reconstruction error {rec}");
            worst = [worst[0].max(e0), worst[1].max(e1), worst[2].max(rec)];
        }
        eprintln!(
            "signed_svd2 vs faer: max rel. err s1 {:.2e}, |s2| {:.2e}, reconstruction {:.2e}",
            worst[0], worst[1], worst[2]
        );
    }

    #[test]
    fn signed_svd_special_cases() {
        let z = signed_svd2([[0.0, 0.0], [0.0, 0.0]]);
        assert_eq!(
            z,
            Svd2 {
                u: IDENTITY,
                s: [0.0, 0.0],
                v: IDENTITY
            }
        );
        let z = signed_svd2([[-0.0, 0.0], [0.0, -0.0]]);
        assert_eq!(z.s, [0.0, 0.0]);
        assert_eq!(closest_rotation([[0.0; 2]; 2]), IDENTITY);
        assert_eq!(closest_rotation([[1.0, 0.0], [0.0, -1.0]]), IDENTITY);
        let i = signed_svd2(IDENTITY);
        assert_eq!(i.s, [1.0, 1.0]);
        assert!(frob(diff(reconstruct(&i), IDENTITY)) < 1e-15);
        let r = signed_svd2([[1.0, 0.0], [0.0, -1.0]]);
        assert_eq!(r.s, [1.0, -1.0]);
        for th in [0.0, 0.3, PI / 2.0, PI, -PI, 3.0] {
            let m = rot(th);
            let d = signed_svd2(m);
            assert!((d.s[0] - 1.0).abs() < 1e-15 && (d.s[1] - 1.0).abs() < 1e-15);
            assert!(frob(diff(closest_rotation(m), m)) < 1e-15);
        }
        // Extreme scales: exact power-of-two scaling keeps full accuracy.
        for sc in [1e300, 1e-300, 1e-310, f64::MAX / 4.0, 5e-324] {
            let m = [[2.0 * sc, 1.0 * sc], [-0.5 * sc, 1.5 * sc]];
            let d = signed_svd2(m);
            assert!(d.s.iter().all(|x| x.is_finite()));
            let unit = signed_svd2([[2.0, 1.0], [-0.5, 1.5]]);
            if sc >= 1e-300 {
                assert!(
                    (d.s[0] / sc - unit.s[0]).abs() <= 1e-14 * unit.s[0],
                    "{sc}: {:?}",
                    d.s
                );
                assert!(
                    (d.s[1] / sc - unit.s[1]).abs() <= 1e-14 * unit.s[0],
                    "{sc}: {:?}",
                    d.s
                );
            }
            assert_rotation(closest_rotation(m), 1e-15, "closest");
        }
        // Non-finite input: no panic, NaN singular values.
        for x in [f64::NAN, f64::INFINITY] {
            let d = signed_svd2([[x, 0.0], [0.0, 1.0]]);
            assert!(d.s[0].is_nan());
            assert_eq!(closest_rotation([[x, 0.0], [0.0, 1.0]]), IDENTITY);
            assert!(signed_svd2_f32([[x as f32, 0.0], [0.0, 1.0]]).s[0].is_nan());
        }
        assert_eq!(signed_svd2_f32([[0.0; 2]; 2]).s, [0.0, 0.0]);
    }

    #[test]
    fn closest_rotation_is_polar_factor_and_optimal() {
        let mut rng = Rng(2);
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let m = test_matrix(&mut rng, i);
            let r = closest_rotation(m);
            assert_rotation(r, 1e-15 * 4.0, "closest_rotation");
            // Consistent with the SVD: U Vᵀ.
            let d = signed_svd2(m);
            let uvt = mul(d.u, transpose(d.v));
            let e = 0.5 * m[0][0] + 0.5 * m[1][1];
            let h = 0.5 * m[1][0] - 0.5 * m[0][1];
            let qq = e.hypot(h);
            if qq > 1e-6 * frob(m) {
                assert!(frob(diff(uvt, r)) <= 1e-12 * frob(m) / qq, "{m:?}");
            }
            // The polar factor from faer's SVD, sign-corrected (Kabsch): U diag(1, d) Vᵀ with
            // d = det(U Vᵀ). For det m > 0 (clear of rounding) d = 1: the plain polar factor.
            let (uf, _, vf) = faer_svd(m);
            let polar = mul(uf, transpose(vf));
            let dpol = polar[0][0] * polar[1][1] - polar[0][1] * polar[1][0];
            let kabsch = mul(mul(uf, [[1.0, 0.0], [0.0, dpol.signum()]]), transpose(vf));
            if det_sign(m) > 0.0
                && det2(m[0][0], m[0][1], m[1][0], m[1][1]) > 1e-9 * frob(m).powi(2)
            {
                assert!(dpol > 0.0 && frob(diff(polar, kabsch)) < 1e-15);
            }
            // Conditioning: the angle atan2(H, E) moves by ~ε‖m‖/Q.
            if qq > 0.0 {
                let err = frob(diff(kabsch, r)) / (frob(m) / qq);
                worst = worst.max(err);
                assert!(err <= 1e-13, "{m:?}: {r:?} vs polar {kabsch:?}");
            }
        }
        eprintln!(
            "closest_rotation vs faer's sign-corrected polar factor: max error·Q/‖m‖ {worst:.2e}"
        );
        // No rotation on a fine grid of angles is closer.
        let mut rng = Rng(3);
        for i in 0..3000 {
            let m = test_matrix(&mut rng, i);
            let nm = frob(m);
            if nm == 0.0 {
                continue;
            }
            let best = frob(diff(closest_rotation(m), m));
            for k in 0..3600 {
                let th = TAU * k as f64 / 3600.0;
                let dist = frob(diff(rot(th), m));
                assert!(
                    dist >= best - 1e-12 * (1.0 + nm),
                    "{m:?}: angle {th} closer ({dist} < {best})"
                );
            }
        }
    }

    #[test]
    fn f32_mirrors_agree_with_f64() {
        // Bound: with u = 2^-24, E..H carry an error <= u·max|m_ij|, the squares, sum and sqrt
        // add ~2u, so s1 = Q + R is off by <= ~5u·‖m‖_F <= 7u·s1; s2 = det/s1 with Kahan's
        // determinant (2u relative) inherits s1's error plus u: |Δs_i| <= 16u·s1 < 1e-6·s1.
        // The angles atan2(H, E), atan2(G, F) are off by ~2u·‖m‖/Q resp. ·/R; weighted by Q and
        // R in the reconstruction, that is again a few u·‖m‖: we allow 2e-6·‖m‖_F.
        // The closest rotation's angle is off by <= ~4u·(|E| + |H|)/Q + 2u: we allow 8u·‖m‖/Q + 4u.
        let u = f32::EPSILON as f64 / 2.0;
        let mut rng = Rng(4);
        let mut worst = [0.0f64; 3];
        for i in 0..100_000 {
            let m64 = test_matrix(&mut rng, i);
            // The same matrix in both precisions: round to f32 first.
            let m32 = m64.map(|r| r.map(|x| x as f32));
            let m = m32.map(|r| r.map(|x| x as f64));
            let d = signed_svd2(m);
            let f = signed_svd2_f32(m32);
            let s1 = d.s[0];
            let nm = frob(m);
            let es = (0..2)
                .map(|k| (f.s[k] as f64 - d.s[k]).abs())
                .fold(0.0, f64::max)
                / (s1 + 1e-300);
            assert!(es <= 16.0 * u, "{m:?}: f32 {:?} vs f64 {:?}", f.s, d.s);
            // Exact sign of the (f32) determinant.
            let ss = if f.s[1] > 0.0 {
                1.0
            } else if f.s[1] < 0.0 {
                -1.0
            } else {
                0.0
            };
            assert_eq!(ss, det_sign(m), "{m:?}: {:?}", f.s);
            let f64of = |a: [[f32; 2]; 2]| a.map(|r| r.map(|x| x as f64));
            let df = Svd2 {
                u: f64of(f.u),
                s: [f.s[0] as f64, f.s[1] as f64],
                v: f64of(f.v),
            };
            let rec = frob(diff(reconstruct(&df), m)) / (nm + 1e-300);
            assert!(rec <= 2e-6, "{m:?}: f32 reconstruction {rec}");
            let r64 = closest_rotation(m);
            let r32 = f64of(closest_rotation_f32(m32));
            let e = 0.5 * m[0][0] + 0.5 * m[1][1];
            let h = 0.5 * m[1][0] - 0.5 * m[0][1];
            let q = e.hypot(h);
            if q > 0.0 {
                let ang = (r32[1][0] * r64[0][0] - r32[0][0] * r64[1][0])
                    .atan2(r32[0][0] * r64[0][0] + r32[1][0] * r64[1][0]);
                let bound = 8.0 * u * nm / q + 4.0 * u;
                assert!(
                    ang.abs() <= bound,
                    "{m:?}: rotation angle differs by {ang} > {bound}"
                );
            }
            worst = [worst[0].max(es / u), worst[1].max(rec / u), worst[2]];
        }
        eprintln!(
            "f32 mirror: max |Δs|/s1 = {:.1}u, reconstruction {:.1}u (u = 2^-24)",
            worst[0], worst[1]
        );
    }

    // ---- meshes ------------------------------------------------------------------------------

    /// A k×k grid of unit-spaced squares in the plane z = 0 with jittered interior vertices.
    fn grid(k: usize, jitter: f64, rng: &mut Rng) -> Mesh {
        let mut p = Vec::new();
        for j in 0..=k {
            for i in 0..=k {
                let inner = i > 0 && j > 0 && i < k && j < k;
                let (dx, dy) = if inner {
                    (jitter * rng.s(), jitter * rng.s())
                } else {
                    (0.0, 0.0)
                };
                p.push([i as f64 + dx, j as f64 + dy, 0.0]);
            }
        }
        let id = |i: usize, j: usize| (j * (k + 1) + i) as u32;
        let mut t = Vec::new();
        for j in 0..k {
            for i in 0..k {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        Mesh::from_triangles(p, t).unwrap()
    }

    fn xy(mesh: &Mesh) -> Vec<[f64; 2]> {
        mesh.positions.iter().map(|p| [p[0], p[1]]).collect()
    }

    fn all_metrics(mesh: &Mesh, uv: &[[f64; 2]]) -> Metrics {
        metrics(mesh, &Topology::new(mesh), &Frames::new(mesh), uv)
    }

    #[test]
    fn jacobian_recovers_affine_maps() {
        let mut rng = Rng(5);
        for _ in 0..1000 {
            let p: Vec<[f64; 3]> = (0..3).map(|_| [rng.s(), rng.s(), rng.s()]).collect();
            let mesh = Mesh::from_triangles(p, vec![[0, 1, 2]]).unwrap();
            let fr = Frames::new(&mesh);
            let c = fr.corners(0);
            let j = jacobian(&fr, 0, c).unwrap();
            assert!(
                frob(diff(j, IDENTITY)) < 1e-12,
                "frame corners map by the identity: {j:?}"
            );
            let a = [[rng.s(), rng.s()], [rng.s(), rng.s()]];
            let tr = [rng.s(), rng.s()];
            let uv = c.map(|x| {
                [
                    a[0][0] * x[0] + a[0][1] * x[1] + tr[0],
                    a[1][0] * x[0] + a[1][1] * x[1] + tr[1],
                ]
            });
            let j = jacobian(&fr, 0, uv).unwrap();
            let area = fr.area[0];
            let l2 = (fr.e1[0][0])
                .powi(2)
                .max(fr.e2[0][0].powi(2) + fr.e2[0][1].powi(2));
            assert!(
                frob(diff(j, a)) <= 1e-13 * l2 / area * (1.0 + frob(a)),
                "{j:?} vs {a:?}"
            );
        }
        let fr = Frames::new(
            &Mesh::from_triangles(
                vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
                vec![[0, 1, 2]],
            )
            .unwrap(),
        );
        assert_eq!(jacobian(&fr, 0, [[0.0; 2]; 3]), None);
        assert_eq!(jacobian(&fr, 7, [[0.0; 2]; 3]), None);
    }

    #[test]
    fn energies_of_identity_scale_and_mirror() {
        let mut rng = Rng(6);
        let mesh = grid(6, 0.3, &mut rng);
        let uv = xy(&mesh);
        let tol = 1e-12;
        let m = all_metrics(&mesh, &uv);
        assert!(
            m.arap.abs() < tol && m.conformal.abs() < tol && m.area_distortion.abs() < tol,
            "{m:?}"
        );
        assert!((m.mips.unwrap() - 2.0).abs() < tol);
        assert!((m.symmetric_dirichlet.unwrap() - 4.0).abs() < tol);
        assert!(
            (m.amips.unwrap() - E).abs() < tol,
            "amips at identity = e^(1/2·1 + 1/2·1) = e"
        );
        assert!((m.max_stretch - 1.0).abs() < tol && (m.min_singular - 1.0).abs() < tol);
        assert_eq!((m.flipped, m.degenerate, m.triangles), (0, 0, 72));
        assert!((m.uv_area - 36.0).abs() < 1e-12 && (m.area_3d - 36.0).abs() < 1e-12);
        assert_eq!(
            m.local_injectivity,
            LocalInjectivity {
                bad_interior: 0,
                bad_boundary: 0,
                first_bad_vertex: None
            }
        );
        assert_eq!(m.boundary_crossings, 0);
        // Rotated and translated: still an isometry.
        let r = rot(0.7);
        let uvr: Vec<[f64; 2]> = uv
            .iter()
            .map(|p| {
                [
                    r[0][0] * p[0] + r[0][1] * p[1] + 3.0,
                    r[1][0] * p[0] + r[1][1] * p[1] - 1.0,
                ]
            })
            .collect();
        let m = all_metrics(&mesh, &uvr);
        assert!(m.arap.abs() < tol && (m.symmetric_dirichlet.unwrap() - 4.0).abs() < tol);

        let uv2: Vec<[f64; 2]> = uv.iter().map(|p| [2.0 * p[0], 2.0 * p[1]]).collect();
        let m = all_metrics(&mesh, &uv2);
        assert!(
            (m.arap - 2.0).abs() < tol && m.conformal.abs() < tol,
            "{m:?}"
        );
        assert!((m.area_distortion - 4f64.ln()).abs() < tol);
        assert!((m.mips.unwrap() - 2.0).abs() < tol);
        assert!((m.symmetric_dirichlet.unwrap() - (8.0 + 0.5)).abs() < tol);
        let amips2 = (0.5f64 + 0.25 * (4.0 + 0.25)).exp();
        assert!((m.amips.unwrap() - amips2).abs() < tol * amips2);
        assert!((m.uv_area - 144.0).abs() < 1e-10);

        // Anisotropic stretch diag(3, 1): conformal = (3 − 1)²/2 = 2, arap = 4.
        let uv3: Vec<[f64; 2]> = uv.iter().map(|p| [3.0 * p[0], p[1]]).collect();
        let m = all_metrics(&mesh, &uv3);
        assert!(
            (m.conformal - 2.0).abs() < tol && (m.arap - 4.0).abs() < tol,
            "{m:?}"
        );
        assert!((m.mips.unwrap() - (3.0 + 1.0 / 3.0)).abs() < tol);

        let mirror: Vec<[f64; 2]> = uv.iter().map(|p| [p[0], -p[1]]).collect();
        let m = all_metrics(&mesh, &mirror);
        assert_eq!(m.flipped, 72);
        assert_eq!((m.mips, m.amips, m.symmetric_dirichlet), (None, None, None));
        assert!((m.min_singular + 1.0).abs() < tol && (m.max_stretch - 1.0).abs() < tol);
        assert!((m.conformal - 2.0).abs() < tol && (m.arap - 4.0).abs() < tol);
        assert_eq!(m.area_distortion, 0.0);
        assert!((m.uv_area + 36.0).abs() < 1e-12);
        // Every interior vertex winds −1 times; boundary sums are negative.
        assert_eq!(m.local_injectivity.bad_interior, 25);
        assert_eq!(m.local_injectivity.bad_boundary, 24);
        assert_eq!(m.local_injectivity.first_bad_vertex, Some(0));
        assert_eq!(m.boundary_crossings, 0);
        let d = triangle_distortion(&mesh, &Frames::new(&mesh), &mirror);
        assert!(
            d.flipped.iter().all(|&f| f)
                && d.s.iter().all(|s| s[1] < 0.0)
                && !d.degenerate.iter().any(|&x| x)
        );

        // One flipped triangle: the barrier energies go, the others stay.
        let mut one = uv.clone();
        one[7 + 7] = [2.5, 2.5]; // vertex (1, 2) pulled across its neighbours
        let m = all_metrics(&mesh, &one);
        assert!(m.flipped > 0 && m.mips.is_none() && m.arap.is_finite());
        assert!(m.local_injectivity.bad_interior + m.local_injectivity.bad_boundary > 0);
    }

    fn assert_finite(m: &Metrics) {
        let f = [
            m.arap,
            m.conformal,
            m.area_distortion,
            m.max_stretch,
            m.min_singular,
            m.uv_area,
            m.area_3d,
        ];
        assert!(f.iter().all(|x| x.is_finite()), "{m:?}");
        for x in [m.mips, m.amips, m.symmetric_dirichlet]
            .into_iter()
            .flatten()
        {
            assert!(x.is_finite(), "{m:?}");
        }
        let json = serde_json::to_string(m).unwrap();
        assert!(!json.contains("NaN") && !json.contains("inf"), "{json}");
    }

    #[test]
    fn degenerate_input_is_nan_free() {
        // Degenerate 3D triangles: collinear, repeated positions, a point.
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [5.0, 5.0, 5.0],
            [1.0, 1.0, 0.0],
        ];
        let t = vec![[0, 1, 2], [0, 3, 4], [5, 5, 5], [0, 1, 6], [0, 6, 3]];
        let mesh = Mesh::from_triangles(p, t).unwrap();
        let uv_sets: Vec<Vec<[f64; 2]>> = vec![
            xy(&mesh),
            vec![[0.0, 0.0]; 7], // coincident UVs
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [2.0, 0.0],
                [3.0, 0.0],
                [4.0, 0.0],
                [5.0, 0.0],
                [6.0, 0.0],
            ], // zero-area UV
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [0.0, 0.0],
                [0.0, 1.0],
                [0.0, 1.0],
                [1.0, 1.0],
                [1.0, 0.0],
            ], // UV 0-area & coincident
            vec![
                [0.0, 0.0],
                [1e-300, 0.0],
                [0.0, 0.0],
                [0.0, 1e-300],
                [0.0, 1.0],
                [1.0, 1.0],
                [1e-300, 1e-300],
            ],
        ];
        for uv in &uv_sets {
            let m = all_metrics(&mesh, uv);
            assert_finite(&m);
            assert_eq!(m.degenerate, 3, "{m:?}");
            let d = triangle_distortion(&mesh, &Frames::new(&mesh), uv);
            assert!(d.s.iter().all(|s| s[0].is_finite() && s[1].is_finite()));
            assert_eq!(d.degenerate, vec![true, true, true, false, false]);
        }
        // Only degenerate triangles.
        let mesh = Mesh::from_triangles(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let m = all_metrics(&mesh, &[[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert_finite(&m);
        assert_eq!((m.degenerate, m.flipped, m.mips), (1, 0, None));
        let m = all_metrics(&mesh, &[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]]);
        assert_eq!(
            m.flipped, 1,
            "flipped is the UV orientation, degenerate or not"
        );
        // Nearly degenerate 3D triangle and a collapsed UV triangle.
        let mesh = Mesh::from_triangles(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.5, 1e-14, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        for uv in [
            vec![[0.0, 0.0], [1.0, 0.0], [0.5, 1e-14]],
            vec![[0.0, 0.0], [1.0, 0.0], [0.5, 0.0]],
            vec![[0.0, 0.0]; 3],
        ] {
            assert_finite(&all_metrics(&mesh, &uv));
        }
        // Too few UVs / NaN UVs: no panic.
        let mesh = grid(2, 0.0, &mut Rng(1));
        let _ = all_metrics(&mesh, &[[0.0, 0.0]]);
        let mut uv = xy(&mesh);
        uv[4] = [f64::NAN, 0.0];
        let m = all_metrics(&mesh, &uv);
        // The centre and the 6 vertices sharing a triangle with it (all but two corners) are bad.
        assert_eq!(
            m.local_injectivity.bad_interior + m.local_injectivity.bad_boundary,
            7
        );
        assert!(serde_json::to_string(&m).is_ok());
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let mut rng = Rng(7);
        let mesh = grid(80, 0.45, &mut rng); // 12800 triangles: several chunks
        let uv: Vec<[f64; 2]> = xy(&mesh)
            .iter()
            .map(|p| [p[0] + 0.8 * rng.s(), p[1] * 1.3 + 0.8 * rng.s()])
            .collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let m = all_metrics(&mesh, &uv);
                let d = triangle_distortion(&mesh, &Frames::new(&mesh), &uv);
                (serde_json::to_string(&m).unwrap(), d)
            })
        };
        let (a, da) = run(1);
        let (b, db) = run(2);
        let (c, dc) = run(5);
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert!(da == db && da == dc);
        assert!(
            a.contains("\"flipped\":") && !a.contains("\"flipped\":0,"),
            "{a}"
        );
    }

    // ---- local injectivity --------------------------------------------------------------------

    /// A fan round vertex 0 with `n` ring vertices at the given UV angles and radii.
    fn fan(n: usize, closed: bool, angle: impl Fn(usize) -> f64) -> (Mesh, Vec<[f64; 2]>) {
        let mut p = vec![[0.0, 0.0, 0.0]];
        let mut uv = vec![[0.0, 0.0]];
        for k in 0..n {
            let a = TAU * k as f64 / n as f64;
            p.push([a.cos(), a.sin(), 0.0]);
            let r = 1.0 + 0.1 * k as f64;
            let b = angle(k);
            uv.push([r * b.cos(), r * b.sin()]);
        }
        let m = if closed { n } else { n - 1 };
        let t = (0..m)
            .map(|k| [0, 1 + k as u32, 1 + ((k + 1) % n) as u32])
            .collect();
        (Mesh::from_triangles(p, t).unwrap(), uv)
    }

    #[test]
    fn fan_winding_twice_is_caught() {
        let (mesh, uv) = fan(6, true, |k| TAU * k as f64 / 6.0);
        let topo = Topology::new(&mesh);
        assert_eq!(
            local_injectivity(&topo, &uv),
            LocalInjectivity {
                bad_interior: 0,
                bad_boundary: 0,
                first_bad_vertex: None
            }
        );
        // The same fan whose UV ring goes round twice: 120° steps, every triangle positive.
        let (mesh, uv) = fan(6, true, |k| 2.0 * TAU * k as f64 / 6.0);
        let topo = Topology::new(&mesh);
        let d = triangle_distortion(&mesh, &Frames::new(&mesh), &uv);
        assert!(d.flipped.iter().all(|&f| !f) && d.s.iter().all(|s| s[1] > 0.0));
        let li = local_injectivity(&topo, &uv);
        assert_eq!(
            li,
            LocalInjectivity {
                bad_interior: 1,
                bad_boundary: 0,
                first_bad_vertex: Some(0)
            }
        );
        let m = metrics(&mesh, &topo, &Frames::new(&mesh), &uv);
        assert_eq!(m.flipped, 0);
        assert!(m.mips.is_some());
        assert!(
            m.boundary_crossings > 0,
            "the doubly wound boundary crosses itself"
        );
        // An open fan at a boundary vertex spanning 5 × 80° = 400° > 360°.
        let (mesh, uv) = fan(6, false, |k| (80.0f64 * k as f64).to_radians());
        let topo = Topology::new(&mesh);
        let li = local_injectivity(&topo, &uv);
        assert_eq!(
            li,
            LocalInjectivity {
                bad_interior: 0,
                bad_boundary: 1,
                first_bad_vertex: Some(0)
            }
        );
        // ...and 5 × 70° = 350° is fine.
        let (mesh, uv) = fan(6, false, |k| (70.0f64 * k as f64).to_radians());
        assert_eq!(
            local_injectivity(&Topology::new(&mesh), &uv).first_bad_vertex,
            None
        );
        // A collapsed UV triangle contributes no angle: the centre of a fan with one triangle
        // flattened into a segment through it only sums to π.
        let (mesh, mut uv) = fan(4, true, |k| TAU * k as f64 / 4.0);
        uv[1] = [1.0, 0.0];
        uv[2] = [0.0, 1.0];
        uv[3] = [-1.0, 0.0];
        uv[4] = [-0.5, 0.0]; // triangle (0, 3, 4) has zero UV area, (0, 4, 1) is flat too
        let li = local_injectivity(&Topology::new(&mesh), &uv);
        assert_eq!(li.bad_interior, 1);
    }

    // ---- boundary crossings -------------------------------------------------------------------

    fn brute_force(edges: &[[u32; 2]], uv: &[[f64; 2]]) -> usize {
        let segs: Vec<Seg> = edges
            .iter()
            .filter_map(|&[a, b]| {
                let (pa, pb) = (uv_at(uv, a), uv_at(uv, b));
                (finite2(pa) && finite2(pb)).then(|| Seg::new(pa, pb, a, b))
            })
            .collect();
        let mut n = 0;
        for i in 0..segs.len() {
            for j in i + 1..segs.len() {
                n += segments_touch(&segs[i], &segs[j]) as usize;
            }
        }
        n
    }

    /// Independent exact oracle for integer coordinates: does the intersection of the closed
    /// segments contain a point other than `shared`?
    fn oracle(
        p1: [i64; 2],
        p2: [i64; 2],
        q1: [i64; 2],
        q2: [i64; 2],
        shared: Option<[i64; 2]>,
    ) -> bool {
        let c = |a: [i128; 2], b: [i128; 2]| a[0] * b[1] - a[1] * b[0];
        let dt = |a: [i128; 2], b: [i128; 2]| a[0] * b[0] + a[1] * b[1];
        let sub = |a: [i64; 2], b: [i64; 2]| [(a[0] - b[0]) as i128, (a[1] - b[1]) as i128];
        let w = |a: [i64; 2]| [a[0] as i128, a[1] as i128];
        let (r, s, qp) = (sub(p2, p1), sub(q2, q1), sub(q1, p1));
        let den = c(r, s);
        // A single intersection point p1 + (num/den)·r: is it `shared`?
        let is_shared = |num: i128, den: i128| match shared {
            None => false,
            Some(x) => (0..2).all(|k| w(p1)[k] * den + num * r[k] == w(x)[k] * den),
        };
        let point_on = |x: [i64; 2], a: [i64; 2], b: [i64; 2]| {
            let (ab, ax) = (sub(b, a), sub(x, a));
            c(ab, ax) == 0 && dt(ax, ab) >= 0 && dt(ax, ab) <= dt(ab, ab)
        };
        let only = |x: [i64; 2]| shared != Some(x);
        if den != 0 {
            let (tn, un) = (c(qp, s), c(qp, r));
            let (tn, un, den) = if den < 0 {
                (-tn, -un, -den)
            } else {
                (tn, un, den)
            };
            if tn < 0 || tn > den || un < 0 || un > den {
                return false;
            }
            return !is_shared(tn, den);
        }
        let (rz, sz) = (r == [0, 0], s == [0, 0]);
        if rz && sz {
            return p1 == q1 && only(p1);
        }
        if rz {
            return point_on(p1, q1, q2) && only(p1);
        }
        if sz {
            return point_on(q1, p1, p2) && only(q1);
        }
        if c(qp, r) != 0 {
            return false; // parallel, not collinear
        }
        let rr = dt(r, r);
        let (t1, t2) = (dt(qp, r), dt(sub(q2, p1), r));
        let lo = t1.min(t2).max(0);
        let hi = t1.max(t2).min(rr);
        if lo > hi {
            return false;
        }
        if lo < hi {
            return true;
        }
        !is_shared(lo, rr)
    }

    #[test]
    fn segment_predicate_hand_cases() {
        let uv = vec![
            [0.0, 0.0],  // 0
            [4.0, 0.0],  // 1
            [2.0, 0.0],  // 2
            [6.0, 0.0],  // 3
            [2.0, 3.0],  // 4
            [2.0, -3.0], // 5
            [8.0, 0.0],  // 6
            [0.0, 0.0],  // 7  (same position as 0)
            [0.0, 5.0],  // 8
            [3.0, 0.0],  // 9
        ];
        let count = |e: &[[u32; 2]]| {
            let b = brute_force(e, &uv);
            assert_eq!(boundary_crossings(e, &uv), b, "{e:?}");
            b
        };
        assert_eq!(count(&[[0, 1], [4, 5]]), 1, "proper crossing");
        assert_eq!(
            count(&[[0, 1], [2, 4]]),
            1,
            "T-junction: endpoint on the interior"
        );
        assert_eq!(count(&[[0, 1], [2, 3]]), 1, "collinear overlap");
        assert_eq!(
            count(&[[0, 1], [1, 6]]),
            0,
            "shared endpoint, collinear, pointing apart"
        );
        assert_eq!(
            count(&[[0, 1], [1, 9]]),
            1,
            "shared endpoint, folding back onto the edge"
        );
        assert_eq!(count(&[[0, 1], [1, 4]]), 0, "shared endpoint only");
        assert_eq!(
            count(&[[0, 1], [7, 8]]),
            1,
            "endpoints of different vertices coincide"
        );
        assert_eq!(count(&[[0, 2], [1, 3]]), 0, "collinear, disjoint");
        assert_eq!(count(&[[0, 2], [2, 1]]), 0, "collinear chain");
        assert_eq!(count(&[[1, 3], [3, 6]]), 0);
        assert_eq!(count(&[[0, 1], [1, 0]]), 1, "the same edge twice");
        assert_eq!(
            count(&[[0, 7], [7, 8]]),
            0,
            "zero-length edge at a shared vertex"
        );
        assert_eq!(count(&[[0, 7], [8, 7]]), 0);
        assert_eq!(count(&[[0, 7], [1, 8]]), 0);
        assert_eq!(count(&[[0, 7], [8, 1]]), 0);
        assert_eq!(count(&[[0, 7], [7, 1]]), 0);
        assert_eq!(
            count(&[[2, 7], [8, 0]]),
            1,
            "coincident endpoints (vertices 7 and 0)"
        );
        assert_eq!(count(&[[0, 1], [4, 5], [2, 3], [7, 8]]), 4);
        assert_eq!(count(&[[0, 1], [99, 4]]), 0, "missing UV is ignored");
        // Near-degenerate: an endpoint 1 ulp off the line.
        let y = f64::from_bits(1); // smallest subnormal
        let uv2 = vec![
            [0.0, 0.0],
            [1.0, 1.0],
            [0.5, 0.5],
            [0.5, 2.0],
            [0.5, 0.5 + 1e-16],
            [0.25, 0.25 - 1e-17],
            [0.3, y],
        ];
        let e = [[0u32, 1u32], [2, 3]];
        assert_eq!(boundary_crossings(&e, &uv2), 1);
        assert_eq!(
            boundary_crossings(&[[0, 1], [4, 3]], &uv2),
            0,
            "endpoint just above the diagonal"
        );
        assert_eq!(
            boundary_crossings(&[[0, 1], [5, 3]], &uv2),
            1,
            "endpoint just below: crosses"
        );
        assert_eq!(boundary_crossings(&[[0, 1], [6, 3]], &uv2), 1);
    }

    /// Random soups of segments over a pool of vertices (shared endpoints when the pool is small).
    fn soup(rng: &mut Rng, n: usize, kind: usize) -> (Vec<[u32; 2]>, Vec<[f64; 2]>) {
        let pool = match kind % 3 {
            0 => 2 * n,
            1 => n / 2 + 2,
            _ => n + 1,
        };
        let uv: Vec<[f64; 2]> = match kind % 5 {
            // integer grid: many collinear, touching and coincident cases
            0 => (0..pool)
                .map(|_| [rng.below(9) as f64, rng.below(9) as f64])
                .collect(),
            1 => (0..pool)
                .map(|_| [rng.below(40) as f64, rng.below(40) as f64])
                .collect(),
            // random floats
            2 => (0..pool).map(|_| [rng.s(), rng.s()]).collect(),
            // short segments: points clustered by index pairs below
            3 => (0..pool)
                .map(|_| [10.0 * rng.s(), 10.0 * rng.s()])
                .collect(),
            // points on a few lines (collinear floats)
            _ => (0..pool)
                .map(|_| {
                    let t = rng.s();
                    match rng.below(3) {
                        0 => [t, 0.5 * t],
                        1 => [t, -t + 0.25],
                        _ => [0.125, t],
                    }
                })
                .collect(),
        };
        let edges: Vec<[u32; 2]> = if kind % 4 == 3 {
            // a closed polyline (consecutive edges share endpoints)
            let m = pool.min(n).max(3);
            (0..m).map(|i| [i as u32, ((i + 1) % m) as u32]).collect()
        } else {
            (0..n)
                .map(|_| {
                    let a = rng.below(pool);
                    let mut b = if kind % 5 == 3 {
                        (a + 1 + rng.below(3)) % pool
                    } else {
                        rng.below(pool)
                    };
                    if b == a {
                        b = (a + 1) % pool;
                    }
                    [a as u32, b as u32]
                })
                .collect()
        };
        (edges, uv)
    }

    #[test]
    fn boundary_crossings_match_brute_force_and_oracle() {
        let mut rng = Rng(8);
        let mut total = 0usize;
        let mut checked_pairs = 0usize;
        for case in 0..3000 {
            let n = 100 + rng.below(if case % 10 == 0 { 700 } else { 400 });
            let (edges, uv) = soup(&mut rng, n, case);
            let fast = boundary_crossings(&edges, &uv);
            let slow = brute_force(&edges, &uv);
            assert_eq!(fast, slow, "case {case}: kd {fast} vs brute force {slow}");
            total += slow;
            // Integer cases: the predicate against the exact oracle, pair by pair.
            if case % 5 <= 1 {
                for i in 0..edges.len() {
                    for j in i + 1..edges.len() {
                        let (e, f) = (edges[i], edges[j]);
                        let gi = |v: u32| [uv[v as usize][0] as i64, uv[v as usize][1] as i64];
                        let shared = if e[0] == f[0] || e[0] == f[1] {
                            Some(gi(e[0]))
                        } else if e[1] == f[0] || e[1] == f[1] {
                            Some(gi(e[1]))
                        } else {
                            None
                        };
                        let want = oracle(gi(e[0]), gi(e[1]), gi(f[0]), gi(f[1]), shared);
                        let got = segments_touch(
                            &Seg::new(uv[e[0] as usize], uv[e[1] as usize], e[0], e[1]),
                            &Seg::new(uv[f[0] as usize], uv[f[1] as usize], f[0], f[1]),
                        );
                        assert_eq!(
                            got,
                            want,
                            "case {case}: edges {e:?} {f:?} at {:?} {:?} {:?} {:?}",
                            gi(e[0]),
                            gi(e[1]),
                            gi(f[0]),
                            gi(f[1])
                        );
                        checked_pairs += 1;
                    }
                }
            }
        }
        eprintln!(
            "3000 soups: {total} intersecting pairs, {checked_pairs} pairs checked against the exact oracle"
        );
    }

    /// Dense families of nearly parallel slanted segments (the rotated frame is used), some
    /// crossing, some touching end to end.
    #[test]
    fn boundary_crossings_in_a_rotated_frame() {
        let mut rng = Rng(10);
        let mut rotated = 0;
        for case in 0..600 {
            let n = 50 + rng.below(300);
            let ang = PI * rng.s();
            let (dir, nor) = ([ang.cos(), ang.sin()], [-ang.sin(), ang.cos()]);
            let spread = [1e-3, 1e-1, 1.0][case % 3];
            let mut uv = Vec::new();
            let mut edges = Vec::new();
            for i in 0..n {
                let (t, o, l) = (rng.s(), spread * rng.s(), 0.2 + rng.f());
                let wob = 0.02 * spread * rng.s();
                let a = [t * dir[0] + o * nor[0], t * dir[1] + o * nor[1]];
                let b = [
                    a[0] + l * dir[0] + wob * nor[0],
                    a[1] + l * dir[1] + wob * nor[1],
                ];
                if case % 4 == 0 && i > 0 && rng.below(3) == 0 {
                    // chain onto the previous segment's end (shared vertex index)
                    let j = uv.len() as u32 - 1;
                    uv.push(b);
                    edges.push([j, j + 1]);
                } else {
                    let j = uv.len() as u32;
                    uv.extend([a, b]);
                    edges.push([j, j + 1]);
                }
            }
            let segs: Vec<Seg> = edges
                .iter()
                .map(|e| Seg::new(uv[e[0] as usize], uv[e[1] as usize], e[0], e[1]))
                .collect();
            rotated += (filter_frame(&segs)[0].delta > 0.0) as usize;
            assert_eq!(
                boundary_crossings(&edges, &uv),
                brute_force(&edges, &uv),
                "case {case}"
            );
        }
        assert!(rotated > 500, "{rotated}");
    }

    #[test]
    fn boundary_of_a_mesh_and_timing() {
        use std::time::Instant;
        let mut rng = Rng(9);
        let k = 388; // 301,088 faces
        let mesh = grid(k, 0.2, &mut rng);
        let topo = Topology::new(&mesh);
        let edges = boundary_edges(&topo);
        assert_eq!(edges.len(), 4 * k);
        let mut uv = xy(&mesh);
        let t0 = Instant::now();
        let n0 = boundary_crossings(&edges, &uv);
        let dt_mesh = t0.elapsed();
        assert_eq!(n0, 0);
        let frames = Frames::new(&mesh);
        let t0 = Instant::now();
        let m = metrics(&mesh, &topo, &frames, &uv);
        eprintln!(
            "metrics on {} triangles: {:.1} ms",
            mesh.num_triangles(),
            t0.elapsed().as_secs_f64() * 1e3
        );
        assert!(m.arap < 1e-20 && m.flipped == 0 && m.boundary_crossings == 0);
        // Fold a corner of the boundary over the opposite side: crossings appear.
        uv[0] = [k as f64 * 0.5, k as f64 + 1.0];
        assert!(boundary_crossings(&edges, &uv) >= 2);

        let time = |name: &str, edges: &[[u32; 2]], uv: &[[f64; 2]]| {
            let t0 = Instant::now();
            let n = boundary_crossings(edges, uv);
            eprintln!(
                "boundary_crossings {name}: {} edges, {n} crossings, {:.1} ms",
                edges.len(),
                t0.elapsed().as_secs_f64() * 1e3
            );
            n
        };
        eprintln!(
            "boundary_crossings 300k-face grid: {} edges, {:.2} ms",
            edges.len(),
            dt_mesh.as_secs_f64() * 1e3
        );
        let ring = |n: usize| {
            (0..n)
                .map(|i| [i as u32, ((i + 1) % n) as u32])
                .collect::<Vec<_>>()
        };
        let n = 100_000;
        // A fine circle: tiny edges in a large box.
        let circle: Vec<[f64; 2]> = (0..n)
            .map(|i| (TAU * i as f64 / n as f64).sin_cos())
            .map(|(s, c)| [1e3 * c, 1e3 * s])
            .collect();
        assert_eq!(time("circle", &ring(n), &circle), 0);
        // A comb: 25k long thin teeth, close together.
        let mut comb = vec![[0.0, -1.0]];
        let m = n / 4;
        let (pitch, w) = (1.0 / m as f64, 0.4 / m as f64);
        for i in 0..m {
            let x = i as f64 * pitch;
            comb.extend([[x, 0.0], [x, 1.0], [x + w, 1.0], [x + w, 0.0]]);
        }
        comb.push([1.0, -1.0]);
        assert_eq!(time("comb", &ring(comb.len()), &comb), 0);
        // The comb turned by 30°, and a slanted zigzag of long, nearly parallel edges.
        let r30 = rot(PI / 6.0);
        let comb30: Vec<[f64; 2]> = comb
            .iter()
            .map(|p| {
                [
                    r30[0][0] * p[0] + r30[0][1] * p[1],
                    r30[1][0] * p[0] + r30[1][1] * p[1],
                ]
            })
            .collect();
        assert_eq!(time("comb turned 30°", &ring(comb30.len()), &comb30), 0);
        let zz: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                [
                    i as f64 * 1e-4 + if i % 2 == 0 { 0.0 } else { 10.0 },
                    if i % 2 == 0 { 0.0 } else { 6.0 },
                ]
            })
            .collect();
        let zz_edges: Vec<[u32; 2]> = (0..n - 1).map(|i| [i as u32, i as u32 + 1]).collect();
        assert_eq!(time("slanted zigzag", &zz_edges, &zz), 0);
        // 50 long edges across a fine circle.
        let mut mixed = circle.clone();
        let mut medges = ring(n);
        for i in 0..50 {
            let a = mixed.len() as u32;
            mixed.push([-2e3, -2e3 + 80.0 * i as f64]);
            mixed.push([2e3, 2e3 - 80.0 * i as f64 + 1.0]);
            medges.push([a, a + 1]);
        }
        let nm = time("circle + 50 long edges", &medges, &mixed);
        assert_eq!(nm, brute_force_subset(&medges, &mixed, n));
        // A random walk loop: many crossings.
        let mut p = [0.0f64, 0.0];
        let walk: Vec<[f64; 2]> = (0..n)
            .map(|_| {
                p = [p[0] + rng.s(), p[1] + rng.s()];
                p
            })
            .collect();
        time("random walk", &ring(n), &walk);
    }

    /// Crossings involving the edges after the first `n` (the long ones), counted by brute force
    /// (the first `n` form a simple polygon among themselves).
    fn brute_force_subset(edges: &[[u32; 2]], uv: &[[f64; 2]], n: usize) -> usize {
        let seg = |e: [u32; 2]| Seg::new(uv[e[0] as usize], uv[e[1] as usize], e[0], e[1]);
        let mut c = 0;
        for i in n..edges.len() {
            for j in 0..i {
                c += segments_touch(&seg(edges[i]), &seg(edges[j])) as usize;
            }
        }
        c
    }
}
