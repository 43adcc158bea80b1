//! Flip repair: untangling a map by the regularised barrier of Garanzha, Kaporin, Kudryavtseva,
//! Protais, Ray and Sokolov (2021, "Foldover-free maps in 50 lines of code").
//!
//! Imports `super::Prepared`, `geometry` (the triangles' 2D frames) and `error`; never `gpu`,
//! `atlas` or the CLI.
//!
//! Each triangle `t` has a target shape, the 2D edge matrix `R_t = [e1 e2]`, and the map's
//! Jacobian relative to it is `J_t = [u1 − u0, u2 − u0] R_t⁻¹`. The energy
//! `E_ε = Σ_t w_t ((1 − λ) ‖J_t‖²_F + λ (det J_t² + 1)) / χ(det J_t, ε)`,
//! `χ(d, ε) = (d + √(ε² + d²)) / 2`, is finite for every map, flipped or not, and as `ε → 0`
//! becomes the barrier `‖J‖² / det J` (shape) plus `(det² + 1) / det` (area), infinite at
//! `det J = 0`. It is minimised by L-BFGS for a decreasing sequence of `ε` chosen from the
//! smallest `det J` (the paper's schedule) until no triangle is flipped.
//!
//! Only the vertices near flipped triangles move (their rings, grown until the repair succeeds),
//! so a map that is fine elsewhere stays exactly as it was there.

use super::Prepared;
use crate::error::{Error, Result};

/// Weight `λ` of the area term against the shape term.
pub const AREA_WEIGHT: f64 = 0.1;

/// Rounds of `ε` at most per region.
const MAX_ROUNDS: usize = 25;

/// L-BFGS iterations at most per round, and its memory.
const LBFGS_ITERATIONS: usize = 300;
const LBFGS_MEMORY: usize = 8;

/// What [`untangle`] did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Untangled {
    /// Triangles of non-positive UV area before and after.
    pub flipped_before: usize,
    pub flipped_after: usize,
    /// Vertices that were free to move in the last region tried.
    pub free_vertices: usize,
    /// Rounds of `ε` over all regions.
    pub rounds: usize,
}

/// Target edge matrices `R_t⁻¹` of the 3D triangles in their own frames (an isometric target).
pub fn targets_3d(p: &Prepared) -> Vec<[[f64; 2]; 2]> {
    (0..p.mesh.num_triangles())
        .map(|t| inverse([p.frames.e1[t], p.frames.e2[t]]))
        .collect()
}

/// Target edge matrices `R_t⁻¹` of the triangles with corner angles `angles[t]` and the 3D
/// area: by the law of sines `e1 = c (sin α2, 0)`, `e2 = c sin α1 (cos α0, sin α0)`,
/// `c² = 2A / (sin α0 sin α1 sin α2)`.
pub fn targets_from_angles(p: &Prepared, angles: &[[f64; 3]]) -> Vec<[[f64; 2]; 2]> {
    angles
        .iter()
        .zip(&p.frames.area)
        .map(|(a, &area)| {
            let s = a.map(f64::sin);
            let c = (2.0 * area / (s[0] * s[1] * s[2])).sqrt();
            inverse([[c * s[2], 0.0], [c * s[1] * a[0].cos(), c * s[1] * s[0]]])
        })
        .collect()
}

/// `[e1 e2]⁻¹` for the columns `e1`, `e2`, as rows.
fn inverse([e1, e2]: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = e1[0] * e2[1] - e2[0] * e1[1];
    [[e2[1] / det, -e2[0] / det], [-e1[1] / det, e1[0] / det]]
}

/// Twice the signed UV area of triangle `t`.
fn cross(uv: &[[f64; 2]], t: [u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Flipped or collapsed triangles of `uv`.
pub fn flipped(p: &Prepared, uv: &[[f64; 2]]) -> Vec<usize> {
    (0..p.mesh.num_triangles())
        .filter(|&t| !(cross(uv, p.mesh.triangles[t]) > 0.0))
        .collect()
}

/// `χ(d, ε)` and its derivative in `d`.
#[inline]
fn chi(d: f64, eps: f64) -> (f64, f64) {
    let r = (eps * eps + d * d).sqrt();
    (0.5 * (d + r), 0.5 + 0.5 * d / r)
}

/// The region's energy problem: free vertices, the triangles touching them and their targets.
struct Region<'a> {
    p: &'a Prepared,
    /// Triangles with a free vertex.
    tris: Vec<usize>,
    /// Unknown index of each vertex (`usize::MAX`: fixed).
    slot: Vec<usize>,
    free: Vec<u32>,
    /// `R_t⁻¹` (scaled to the region's UV size) and weight per triangle of `tris`.
    rinv: Vec<[[f64; 2]; 2]>,
    weight: Vec<f64>,
}

impl Region<'_> {
    /// The Jacobian of triangle `k` of the region for the map `uv` with the unknowns `x`.
    #[inline]
    fn jacobian(&self, k: usize, uv: &[[f64; 2]], x: &[f64]) -> [[f64; 2]; 2] {
        let t = self.p.mesh.triangles[self.tris[k]];
        let at = |v: u32| {
            let s = self.slot[v as usize];
            if s == usize::MAX {
                uv[v as usize]
            } else {
                [x[2 * s], x[2 * s + 1]]
            }
        };
        let (a, b, c) = (at(t[0]), at(t[1]), at(t[2]));
        let d = [[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]];
        let r = self.rinv[k];
        [
            [
                d[0][0] * r[0][0] + d[0][1] * r[1][0],
                d[0][0] * r[0][1] + d[0][1] * r[1][1],
            ],
            [
                d[1][0] * r[0][0] + d[1][1] * r[1][0],
                d[1][0] * r[0][1] + d[1][1] * r[1][1],
            ],
        ]
    }

    /// Smallest `det J` over the region.
    fn min_det(&self, uv: &[[f64; 2]], x: &[f64]) -> f64 {
        (0..self.tris.len())
            .map(|k| {
                let j = self.jacobian(k, uv, x);
                j[0][0] * j[1][1] - j[0][1] * j[1][0]
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// `E_ε` and, if `grad` is given, its gradient in the unknowns.
    fn energy(&self, uv: &[[f64; 2]], x: &[f64], eps: f64, mut grad: Option<&mut [f64]>) -> f64 {
        if let Some(g) = grad.as_deref_mut() {
            g.fill(0.0);
        }
        let lam = AREA_WEIGHT;
        let mut e = 0.0;
        for k in 0..self.tris.len() {
            let j = self.jacobian(k, uv, x);
            let d = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            let fr = j[0][0] * j[0][0] + j[0][1] * j[0][1] + j[1][0] * j[1][0] + j[1][1] * j[1][1];
            let (c, dc) = chi(d, eps);
            let num = (1.0 - lam) * fr + lam * (d * d + 1.0);
            let w = self.weight[k];
            e += w * num / c;
            let Some(g) = grad.as_deref_mut() else {
                continue;
            };
            // ∂/∂J = w (2 (1 − λ) J / χ + (2 λ d / χ − num χ′ / χ²) cof J), cof J = ∂ det / ∂J.
            let a = w * 2.0 * (1.0 - lam) / c;
            let b = w * (2.0 * lam * d / c - num * dc / (c * c));
            let cof = [[j[1][1], -j[1][0]], [-j[0][1], j[0][0]]];
            let gj = [
                [a * j[0][0] + b * cof[0][0], a * j[0][1] + b * cof[0][1]],
                [a * j[1][0] + b * cof[1][0], a * j[1][1] + b * cof[1][1]],
            ];
            // ∂/∂D = (∂/∂J) R⁻ᵀ; the columns of D are u1 − u0 and u2 − u0.
            let r = self.rinv[k];
            let gd = [
                [
                    gj[0][0] * r[0][0] + gj[0][1] * r[0][1],
                    gj[0][0] * r[1][0] + gj[0][1] * r[1][1],
                ],
                [
                    gj[1][0] * r[0][0] + gj[1][1] * r[0][1],
                    gj[1][0] * r[1][0] + gj[1][1] * r[1][1],
                ],
            ];
            let t = self.p.mesh.triangles[self.tris[k]];
            for (corner, coef) in [(0usize, [-1.0, -1.0]), (1, [1.0, 0.0]), (2, [0.0, 1.0])] {
                let s = self.slot[t[corner] as usize];
                if s == usize::MAX {
                    continue;
                }
                for o in 0..2 {
                    g[2 * s + o] += coef[0] * gd[o][0] + coef[1] * gd[o][1];
                }
            }
        }
        e
    }
}

/// Minimises `E_ε` over `x` by L-BFGS (Nocedal 1980) with a backtracking Armijo line search.
fn lbfgs(r: &Region, uv: &[[f64; 2]], x: &mut [f64], eps: f64) {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut e = r.energy(uv, x, eps, Some(&mut g));
    let mut s_hist: Vec<Vec<f64>> = Vec::new();
    let mut y_hist: Vec<Vec<f64>> = Vec::new();
    let mut trial = vec![0.0; n];
    let mut g_new = vec![0.0; n];
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let g0 = dot(&g, &g).sqrt();
    for _ in 0..LBFGS_ITERATIONS {
        // Two-loop recursion: d = −H g.
        let mut q = g.clone();
        let m = s_hist.len();
        let mut alpha = vec![0.0; m];
        for i in (0..m).rev() {
            let rho = 1.0 / dot(&y_hist[i], &s_hist[i]);
            alpha[i] = rho * dot(&s_hist[i], &q);
            for (qk, yk) in q.iter_mut().zip(&y_hist[i]) {
                *qk -= alpha[i] * yk;
            }
        }
        let gamma = match m {
            0 => 1.0 / dot(&g, &g).sqrt().max(f64::MIN_POSITIVE) * 1e-2 * scale_of(r, uv),
            _ => dot(&s_hist[m - 1], &y_hist[m - 1]) / dot(&y_hist[m - 1], &y_hist[m - 1]),
        };
        for qk in q.iter_mut() {
            *qk *= gamma;
        }
        for i in 0..m {
            let rho = 1.0 / dot(&y_hist[i], &s_hist[i]);
            let beta = rho * dot(&y_hist[i], &q);
            for (qk, sk) in q.iter_mut().zip(&s_hist[i]) {
                *qk += (alpha[i] - beta) * sk;
            }
        }
        let mut dir: Vec<f64> = q.iter().map(|v| -v).collect();
        let mut slope = dot(&g, &dir);
        if !(slope < 0.0) {
            s_hist.clear();
            y_hist.clear();
            let k = 1e-2 * scale_of(r, uv) / dot(&g, &g).sqrt().max(f64::MIN_POSITIVE);
            dir = g.iter().map(|v| -k * v).collect();
            slope = dot(&g, &dir);
        }
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            for ((t, xi), di) in trial.iter_mut().zip(x.iter()).zip(&dir) {
                *t = xi + step * di;
            }
            let et = r.energy(uv, &trial, eps, Some(&mut g_new));
            if et.is_finite() && et <= e + 1e-4 * step * slope {
                accepted = Some(et);
                break;
            }
            step *= 0.5;
        }
        let Some(et) = accepted else {
            break;
        };
        let s: Vec<f64> = dir.iter().map(|d| step * d).collect();
        let y: Vec<f64> = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        x.copy_from_slice(&trial);
        std::mem::swap(&mut g, &mut g_new);
        let de = e - et;
        e = et;
        if dot(&s, &y) > 1e-300 {
            s_hist.push(s);
            y_hist.push(y);
            if s_hist.len() > LBFGS_MEMORY {
                s_hist.remove(0);
                y_hist.remove(0);
            }
        }
        if de <= 1e-12 * e.abs() || dot(&g, &g).sqrt() <= 1e-10 * g0 {
            break;
        }
    }
}

/// A typical edge length of the region's UVs (the first step's size).
fn scale_of(r: &Region, uv: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for &t in &r.tris {
        let [a, b, _] = r.p.mesh.triangles[t].map(|v| uv[v as usize]);
        s += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
    }
    (s / r.tris.len().max(1) as f64).max(f64::MIN_POSITIVE)
}

/// Repairs the flipped triangles of `uv` in place: the vertices within two rings of them move
/// to a minimum of `E_ε` for the given targets (`R_t⁻¹`, [`targets_3d`] or
/// [`targets_from_angles`]), weighted by the 3D areas; where that leaves a flip, the rings are
/// doubled (at last the whole mesh moves). An error if even that leaves a flipped triangle.
pub fn untangle(p: &Prepared, uv: &mut [[f64; 2]], targets: &[[[f64; 2]; 2]]) -> Result<Untangled> {
    let bad = flipped(p, uv);
    let mut out = Untangled {
        flipped_before: bad.len(),
        ..Default::default()
    };
    if bad.is_empty() {
        return Ok(out);
    }
    let n = p.mesh.num_vertices();
    // Triangles around each vertex, for growing the region ring by ring.
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        for &v in tri {
            around[v as usize].push(t as u32);
        }
    }
    let mut rings = 2;
    loop {
        let bad = flipped(p, uv);
        if bad.is_empty() {
            break;
        }
        let mut free = vec![false; n];
        for &t in &bad {
            for &v in &p.mesh.triangles[t] {
                free[v as usize] = true;
            }
        }
        for _ in 0..rings {
            let now: Vec<usize> = (0..n).filter(|&v| free[v]).collect();
            for v in now {
                for &t in &around[v] {
                    for &w in &p.mesh.triangles[t as usize] {
                        free[w as usize] = true;
                    }
                }
            }
        }
        let whole = free.iter().all(|&f| f);
        out.rounds += untangle_region(p, uv, targets, &free)?;
        out.free_vertices = free.iter().filter(|&&f| f).count();
        if whole {
            break;
        }
        rings *= 2;
    }
    out.flipped_after = flipped(p, uv).len();
    if out.flipped_after > 0 {
        return Err(Error::Solver(format!(
            "flip repair left {} of {} flipped triangles",
            out.flipped_after, out.flipped_before
        )));
    }
    Ok(out)
}

/// One region's rounds of `ε`; returns how many ran.
fn untangle_region(
    p: &Prepared,
    uv: &mut [[f64; 2]],
    targets: &[[[f64; 2]; 2]],
    free: &[bool],
) -> Result<usize> {
    let n = p.mesh.num_vertices();
    let mut slot = vec![usize::MAX; n];
    let free_list: Vec<u32> = (0..n as u32).filter(|&v| free[v as usize]).collect();
    for (k, &v) in free_list.iter().enumerate() {
        slot[v as usize] = k;
    }
    let tris: Vec<usize> = (0..p.mesh.num_triangles())
        .filter(|&t| p.mesh.triangles[t].iter().any(|&v| free[v as usize]))
        .collect();
    // Targets scaled to the region's UV area (the map's own scale there).
    let uv_area: f64 = tris
        .iter()
        .map(|&t| 0.5 * cross(uv, p.mesh.triangles[t]).abs())
        .sum();
    let target_area: f64 = tris.iter().map(|&t| p.frames.area[t]).sum();
    let k = (target_area / uv_area).sqrt();
    if !(k.is_finite() && k > 0.0) {
        return Err(Error::Solver(
            "flip repair: the region has no UV area".into(),
        ));
    }
    let region = Region {
        p,
        rinv: tris
            .iter()
            .map(|&t| targets[t].map(|r| r.map(|v| v * k)))
            .collect(),
        weight: tris
            .iter()
            .map(|&t| p.frames.area[t] / target_area)
            .collect(),
        tris,
        slot,
        free: free_list,
    };
    let mut x: Vec<f64> = region.free.iter().flat_map(|&v| uv[v as usize]).collect();
    let dmin = region.min_det(uv, &x);
    let mut eps = (1e-8 + 0.04 * dmin.min(0.0).powi(2)).sqrt();
    let mut e_prev = region.energy(uv, &x, eps, None);
    let mut rounds = 0;
    while rounds < MAX_ROUNDS {
        lbfgs(&region, uv, &mut x, eps);
        rounds += 1;
        let e = region.energy(uv, &x, eps, None);
        let dmin = region.min_det(uv, &x);
        let sigma = (1.0 - e / e_prev).max(0.1);
        let mu = (1.0 - sigma) * chi(dmin, eps).0;
        eps = if dmin < mu {
            2.0 * (mu * (mu - dmin)).sqrt()
        } else {
            1e-10
        };
        for (k, &v) in region.free.iter().enumerate() {
            uv[v as usize] = [x[2 * k], x[2 * k + 1]];
        }
        // The first round without a flip ends the repair: later rounds trade shape for a
        // wider margin from det J = 0, which a repair does not need.
        if region
            .tris
            .iter()
            .all(|&t| cross(uv, p.mesh.triangles[t]) > 0.0)
        {
            break;
        }
        e_prev = e;
    }
    Ok(rounds)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `m × m` grid in a tilted plane, and its planar coordinates (an isometric map).
    fn grid(m: usize) -> (Prepared, Vec<[f64; 2]>) {
        // (x, y) ↦ x a + y b with a ⟂ b unit vectors.
        let s = 1.0 / 1.09f64.sqrt();
        let mesh = crate::distortion::testutil::grid_with(m, |x, y| [x * s, y, 0.3 * x * s]);
        let uv = (0..=m)
            .flat_map(|j| (0..=m).map(move |i| [i as f64, j as f64]))
            .collect();
        (Prepared::new(mesh), uv)
    }

    /// A vertex dragged across its neighbours flips its fan; the repair brings it back near
    /// its isometric place (the minimum of the energy for isometric targets) and leaves every
    /// vertex outside the repaired region bit for bit as it was.
    #[test]
    fn repairs_a_dragged_vertex_and_nothing_far_away() {
        let m = 24;
        let (p, exact) = grid(m);
        let mut uv = exact.clone();
        let v = 12 * (m + 1) + 12;
        uv[v] = [14.6, 12.7];
        let before = flipped(&p, &uv).len();
        assert!(before >= 2, "{before}");
        let r = untangle(&p, &mut uv, &targets_3d(&p)).unwrap();
        assert_eq!((r.flipped_before, r.flipped_after), (before, 0));
        assert!(flipped(&p, &uv).is_empty());
        let d = ((uv[v][0] - 12.0).powi(2) + (uv[v][1] - 12.0).powi(2)).sqrt();
        assert!(d < 0.05, "vertex {d} from its place");
        let moved = (0..uv.len()).filter(|&k| uv[k] != exact[k]).count();
        assert!(
            moved <= r.free_vertices && r.free_vertices < uv.len() / 4,
            "{moved} {r:?}"
        );
        let far = (0..=m)
            .flat_map(|j| (0..=m).map(move |i| (i, j)))
            .filter(|&(i, j)| i.abs_diff(12) > 6 || j.abs_diff(12) > 6);
        for (i, j) in far {
            assert_eq!(uv[j * (m + 1) + i], exact[j * (m + 1) + i]);
        }
    }

    /// A map with no flipped triangle is returned untouched.
    #[test]
    fn leaves_a_flip_free_map_alone() {
        let (p, exact) = grid(6);
        let mut uv = exact.clone();
        let r = untangle(&p, &mut uv, &targets_3d(&p)).unwrap();
        assert_eq!(r, Untangled::default());
        assert_eq!(uv, exact);
    }

    /// Targets from the angles of a 3D triangle are that triangle up to a rotation `Q`
    /// (`R ↦ Q R`): the same `R⁻¹ R⁻ᵀ` as the 3D frame's.
    #[test]
    fn angle_targets_match_the_3d_triangles() {
        let (p, _) = grid(3);
        let angles = crate::methods::abf::corner_angles_3d(&p);
        let a = targets_from_angles(&p, &angles);
        let b = targets_3d(&p);
        for (x, y) in a.iter().zip(&b) {
            let g = |r: &[[f64; 2]; 2]| {
                let c = |i: usize, j: usize| r[i][0] * r[j][0] + r[i][1] * r[j][1];
                [c(0, 0), c(0, 1), c(1, 1)]
            };
            for (u, w) in g(x).iter().zip(g(y)) {
                assert!((u - w).abs() < 1e-12 * (1.0 + w.abs()), "{u} {w}");
            }
        }
    }
}
