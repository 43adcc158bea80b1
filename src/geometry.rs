//! Per-triangle geometry: isometric 2D frames, areas, cotangent, mean-value and
//! shape-preserving weights; [`Prepared`], a mesh with all of them; the exact diameter of a
//! point set. Imports `mesh`, and `solve` for the vertex elimination order.

use crate::mesh::{Mesh, Topology};

/// Largest magnitude a cotangent (or half-angle tangent) weight may take, relative to 1.
///
/// `cot θ = cos θ / sin θ` exceeds this only for angles below ~1e-6 rad or above π − 1e-6,
/// i.e. for triangles that are degenerate to working precision.
pub const WEIGHT_CLAMP: f64 = 1e6;

/// Isometric local 2D frame of every triangle: corner 0 at the origin, corner 1 on the +x axis,
/// corner 2 in the upper half plane, so the frame keeps lengths, angles and orientation.
#[derive(Debug, Clone)]
pub struct Frames {
    /// `x1 - x0` in the frame: `(|x1 - x0|, 0)`.
    pub e1: Vec<[f64; 2]>,
    /// `x2 - x0` in the frame, with `y >= 0`.
    pub e2: Vec<[f64; 2]>,
    /// Triangle areas, `|(x1 - x0) × (x2 - x0)| / 2`.
    pub area: Vec<f64>,
}

use glam::DVec3;

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> DVec3 {
    DVec3::from_array(a) - DVec3::from_array(b)
}

impl Frames {
    pub fn new(mesh: &Mesh) -> Frames {
        let n = mesh.triangles.len();
        let mut f = Frames {
            e1: Vec::with_capacity(n),
            e2: Vec::with_capacity(n),
            area: Vec::with_capacity(n),
        };
        for t in &mesh.triangles {
            let p = t.map(|v| mesh.positions[v as usize]);
            let a = sub(p[1], p[0]);
            let b = sub(p[2], p[0]);
            let la = a.length();
            let cr = a.cross(b).length();
            if la > 0.0 {
                f.e1.push([la, 0.0]);
                f.e2.push([a.dot(b) / la, cr / la]);
            } else {
                // Zero-length base edge: the triangle is degenerate; keep the other edge's length.
                f.e1.push([0.0, 0.0]);
                f.e2.push([b.length(), 0.0]);
            }
            f.area.push(0.5 * cr);
        }
        f
    }

    /// Local 2D coordinates of the three corners of triangle `t`.
    #[inline]
    pub fn corners(&self, t: usize) -> [[f64; 2]; 3] {
        [[0.0, 0.0], self.e1[t], self.e2[t]]
    }

    pub fn total_area(&self) -> f64 {
        self.area.iter().sum()
    }
}

/// Cotangent weights of every triangle, `w[t][k] = cot θ_k` for the angle at corner `k`
/// (the weight of the opposite edge `(k+1, k+2)`), made safe for degenerate triangles.
#[derive(Debug, Clone)]
pub struct CotanWeights {
    pub w: Vec<[f64; 3]>,
    /// Triangles whose weights were changed by clamping.
    pub clamped: usize,
}

/// Cotangent of the angle between `a` and `b`, clamped to `±WEIGHT_CLAMP` (sign kept; 0 for
/// a zero-length side).
#[inline]
pub fn cot(a: DVec3, b: DVec3) -> (f64, bool) {
    let d = a.dot(b);
    let c = a.cross(b).length();
    let lim = WEIGHT_CLAMP * c;
    if d.abs() <= lim {
        if c > 0.0 {
            (d / c, false)
        } else {
            (0.0, false)
        }
    } else if d == 0.0 {
        (0.0, false)
    } else {
        (d.signum() * WEIGHT_CLAMP, true)
    }
}

/// Makes the cotan element matrix positive semidefinite by raising the (at most one, after
/// clamping possibly two) negative weights without changing their sign.
///
/// The element `½ Σ_k c_k |u_i - u_j|²` is PSD iff `c0 c1 + c1 c2 + c2 c0 >= 0` and
/// `c0 + c1 + c2 >= 0` (true cotangents give exactly 1, Pinkall and Polthier 1993).
pub fn make_psd(c: &mut [f64; 3]) -> bool {
    let mut changed = false;
    // Two or three negative weights: only possible after clamping; zero them.
    let neg = c.iter().filter(|&&x| x < 0.0).count();
    if neg >= 2 {
        for x in c.iter_mut() {
            if *x < 0.0 {
                *x = 0.0;
                changed = true;
            }
        }
        return changed;
    }
    if let (1, Some(k)) = (neg, c.iter().position(|&x| x < 0.0)) {
        let (a, b) = (c[(k + 1) % 3], c[(k + 2) % 3]);
        // A margin of 1e-6 keeps the element strictly definite on non-constant functions.
        let bound = if a + b > 0.0 {
            -(1.0 - 1e-6) * (a * b) / (a + b)
        } else {
            0.0
        };
        if c[k] < bound {
            c[k] = bound;
            changed = true;
        }
    }
    changed
}

impl CotanWeights {
    pub fn new(mesh: &Mesh) -> CotanWeights {
        let mut clamped = 0;
        let w = mesh
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|v| mesh.positions[v as usize]);
                let mut c = [0.0; 3];
                let mut any = false;
                for k in 0..3 {
                    let a = sub(p[(k + 1) % 3], p[k]);
                    let b = sub(p[(k + 2) % 3], p[k]);
                    let (x, cl) = cot(a, b);
                    c[k] = x;
                    any |= cl;
                }
                any |= make_psd(&mut c);
                if any {
                    clamped += 1;
                }
                c
            })
            .collect();
        CotanWeights { w, clamped }
    }

    /// Scale of the conformal area term for triangle `t`: `sqrt(c0 c1 + c1 c2 + c2 c0)`, which is
    /// 1 for unclamped weights; using it keeps the LSCM element PSD after clamping.
    pub fn area_scale(&self, t: usize) -> f64 {
        let c = self.w[t];
        let s = c[0] * c[1] + c[1] * c[2] + c[2] * c[0];
        if (s - 1.0).abs() < 1e-9 {
            1.0
        } else {
            s.max(0.0).sqrt()
        }
    }
}

/// Half-angle tangent `tan(θ/2) = |a×b| / (|a||b| + a·b)`, clamped to `WEIGHT_CLAMP`.
#[inline]
fn tan_half(a: DVec3, b: DVec3) -> f64 {
    let c = a.cross(b).length();
    let den = a.length() * b.length() + a.dot(b);
    if c <= WEIGHT_CLAMP * den {
        if den > 0.0 { c / den } else { 0.0 }
    } else {
        WEIGHT_CLAMP
    }
}

/// Directed weights `(i, j, w_ij)`, one entry per half-edge, duplicates summed by the caller.
pub type DirectedWeights = Vec<(u32, u32, f64)>;

/// Mean-value weights (Floater 2003): `w_ij = (tan(α_ij/2) + tan(β_ij/2)) / |x_j - x_i|`, with
/// α, β the angles at `i` of the two triangles beside edge `ij`. Always positive.
pub fn mean_value_weights(mesh: &Mesh) -> DirectedWeights {
    let mut out = Vec::with_capacity(mesh.triangles.len() * 6);
    for t in &mesh.triangles {
        let p = t.map(|v| mesh.positions[v as usize]);
        for k in 0..3 {
            let (j, l) = ((k + 1) % 3, (k + 2) % 3);
            let a = sub(p[j], p[k]);
            let b = sub(p[l], p[k]);
            let th = tan_half(a, b);
            let inv = |e: DVec3| {
                let n = e.length();
                if n * WEIGHT_CLAMP > 1.0 {
                    1.0 / n
                } else {
                    WEIGHT_CLAMP
                }
            };
            out.push((t[k], t[j], th * inv(a)));
            out.push((t[k], t[l], th * inv(b)));
        }
    }
    out
}

/// Shape-preserving weights (Floater 1997) for interior vertices.
///
/// The one-ring of `i` is laid out by the geodesic polar map (lengths kept, angles scaled to sum
/// to 2π); for each neighbour `p_l` the ray from `p_l` through the origin leaves the ring through a
/// segment `(p_r, p_{r+1})`, and the origin's barycentric coordinates in `(p_l, p_r, p_{r+1})`
/// are averaged over `l`: `λ_ij = (1/d) Σ_l μ_{l,j}`. Weights are positive and sum to 1.
pub fn floater_weights(mesh: &Mesh, topo: &Topology) -> DirectedWeights {
    let mut out = Vec::new();
    let mut ring_pts: Vec<[f64; 2]> = Vec::new();
    let mut lam: Vec<f64> = Vec::new();
    for i in 0..mesh.positions.len() {
        let Some(ring) = topo.interior_ring(i) else {
            continue;
        };
        let d = ring.len();
        if d < 3 {
            continue;
        }
        let xi = mesh.positions[i];
        // Angles between consecutive spokes.
        let spokes: Vec<DVec3> = ring
            .iter()
            .map(|&j| sub(mesh.positions[j as usize], xi))
            .collect();
        let mut ang = Vec::with_capacity(d);
        for l in 0..d {
            let a = spokes[l];
            let b = spokes[(l + 1) % d];
            ang.push(a.cross(b).length().atan2(a.dot(b)));
        }
        let total: f64 = ang.iter().sum();
        ring_pts.clear();
        let mut phi: f64 = 0.0;
        for l in 0..d {
            let r = spokes[l].length();
            ring_pts.push([r * phi.cos(), r * phi.sin()]);
            let step = if total > 0.0 {
                ang[l] * std::f64::consts::TAU / total
            } else {
                std::f64::consts::TAU / d as f64
            };
            phi += step;
        }
        lam.clear();
        lam.resize(d, 0.0);
        let mut ok = true;
        for l in 0..d {
            let pl = ring_pts[l];
            // Find segment (r, r+1), r != l, r+1 != l, crossed by the ray from p_l through 0.
            let mut found = false;
            for s in 1..d - 1 {
                let r = (l + s) % d;
                let r1 = (r + 1) % d;
                let (a, b) = (ring_pts[r], ring_pts[r1]);
                // Barycentric coordinates of the origin in (pl, a, b).
                let det = (a[0] - pl[0]) * (b[1] - pl[1]) - (b[0] - pl[0]) * (a[1] - pl[1]);
                if det.abs() < 1e-300 {
                    continue;
                }
                // Barycentric coordinates of the origin in (pl, a, b).
                let wr = ((-pl[0]) * (b[1] - pl[1]) - (b[0] - pl[0]) * (-pl[1])) / det;
                let wr1 = ((a[0] - pl[0]) * (-pl[1]) - (-pl[0]) * (a[1] - pl[1])) / det;
                let w0 = 1.0 - wr - wr1;
                let eps = -1e-12;
                if w0 >= eps && wr >= eps && wr1 >= eps {
                    lam[l] += w0.max(0.0);
                    lam[r] += wr.max(0.0);
                    lam[r1] += wr1.max(0.0);
                    found = true;
                    break;
                }
            }
            if !found {
                ok = false;
                break;
            }
        }
        let s: f64 = lam.iter().sum();
        if !ok || !(s > 0.0) || !s.is_finite() {
            // Degenerate ring: fall back to uniform weights (still positive).
            for &j in &ring {
                out.push((i as u32, j, 1.0 / d as f64));
            }
            continue;
        }
        for (l, &j) in ring.iter().enumerate() {
            out.push((i as u32, j, lam[l] / s));
        }
    }
    out
}

/// A mesh with everything methods precompute from it: topology, frames, cotangent weights.
pub struct Prepared {
    pub mesh: Mesh,
    pub topo: Topology,
    pub frames: Frames,
    pub cot: CotanWeights,
    /// AMD order of the vertices over the mesh's edges, made on first use
    /// ([`Prepared::vertex_order`]).
    order: std::sync::OnceLock<Option<Vec<usize>>>,
}

impl Prepared {
    pub fn new(mesh: Mesh) -> Prepared {
        let topo = Topology::new(&mesh);
        let frames = Frames::new(&mesh);
        let cot = CotanWeights::new(&mesh);
        Prepared {
            mesh,
            topo,
            frames,
            cot,
            order: Default::default(),
        }
    }

    /// A fill-reducing elimination order of the vertices (AMD over the mesh's edges), made
    /// once and shared by every solve on the mesh (LSCM's two unknowns a vertex, ARAP's one);
    /// `None` if AMD failed (the solvers then order their own matrices).
    pub fn vertex_order(&self) -> Option<&[usize]> {
        self.order
            .get_or_init(|| {
                let edges: Vec<(u32, u32)> = (self.mesh.triangles.iter())
                    .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
                    .collect();
                crate::solve::cholesky::amd_order(self.mesh.num_vertices(), &edges).ok()
            })
            .as_deref()
    }

    pub fn total_area(&self) -> f64 {
        self.frames.total_area()
    }
}

pub(crate) fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    glam::DVec3::from_array(a).distance(glam::DVec3::from_array(b))
}

/// The exact diameter of a point set: the pair `(i, j)`, `i < j`, farthest apart (ties to the
/// lexicographically smallest pair), by branch and bound around the centroid, which prunes a
/// point `p` once `|p - c| + max_q |q - c|` cannot beat the best pair found.
pub fn diameter_pair(points: &[[f64; 3]], ids: &[u32]) -> Option<(u32, u32, f64)> {
    if ids.len() < 2 {
        return None;
    }
    let m = ids.len() as f64;
    let mut c = [0.0; 3];
    for &i in ids {
        for k in 0..3 {
            c[k] += points[i as usize][k] / m;
        }
    }
    let mut order: Vec<(f64, u32)> = ids
        .iter()
        .map(|&i| (dist3(points[i as usize], c), i))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut best: Option<(u32, u32, f64)> = None;
    let rmax = order[0].0;
    // Exact bound slack for rounding in the triangle inequality.
    let slack = 1e-12 * (rmax + 1e-300);
    for a in 0..order.len() {
        let (ra, ia) = order[a];
        if let Some((_, _, d)) = best
            && ra + rmax < d - slack
        {
            break;
        }
        for &(rb, ib) in order.iter() {
            if ib == ia {
                continue;
            }
            if let Some((_, _, d)) = best
                && ra + rb < d - slack
            {
                break;
            }
            let d = dist3(points[ia as usize], points[ib as usize]);
            let (lo, hi) = if ia < ib { (ia, ib) } else { (ib, ia) };
            let better = match best {
                None => true,
                Some((bl, bh, bd)) => d > bd || (d == bd && (lo, hi) < (bl, bh)),
            };
            if better {
                best = Some((lo, hi, d));
            }
        }
    }
    best
}

/// Angle defect `2π − Σθ` of every vertex.
pub fn angle_defects(mesh: &Mesh) -> Vec<f64> {
    let mut k = vec![std::f64::consts::TAU; mesh.num_vertices()];
    for t in &mesh.triangles {
        let p = t.map(|v| mesh.positions[v as usize]);
        for c in 0..3 {
            let (a, b, o) = (p[(c + 1) % 3], p[(c + 2) % 3], p[c]);
            let u = [a[0] - o[0], a[1] - o[1], a[2] - o[2]];
            let v = [b[0] - o[0], b[1] - o[1], b[2] - o[2]];
            let cr = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let dot = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            let s = (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
            k[t[c] as usize] -= s.atan2(dot);
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(p: [[f64; 3]; 3]) -> Mesh {
        Mesh::from_triangles(p.to_vec(), vec![[0, 1, 2]]).unwrap()
    }

    #[test]
    fn frame_is_isometric() {
        let m = tri([[1.0, 2.0, 3.0], [4.0, 6.0, 3.0], [1.0, 2.0, 8.0]]);
        let f = Frames::new(&m);
        assert!((f.e1[0][0] - 5.0).abs() < 1e-12);
        let l2 = (f.e2[0][0].powi(2) + f.e2[0][1].powi(2)).sqrt();
        assert!((l2 - 5.0).abs() < 1e-12);
        assert!((f.area[0] - 12.5).abs() < 1e-12);
        // angle at corner 0 is 90 degrees
        assert!(f.e2[0][0].abs() < 1e-12);
    }

    #[test]
    fn cotangents_of_right_isoceles() {
        let m = tri([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
        let w = CotanWeights::new(&m);
        assert!(w.w[0][0].abs() < 1e-15);
        assert!((w.w[0][1] - 1.0).abs() < 1e-15);
        assert!((w.w[0][2] - 1.0).abs() < 1e-15);
        assert_eq!(w.clamped, 0);
        assert_eq!(w.area_scale(0), 1.0);
    }

    #[test]
    fn degenerate_triangles_stay_finite_and_psd() {
        for p in [
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-12, 0.0]],
        ] {
            let m = tri(p);
            let w = CotanWeights::new(&m);
            let c = w.w[0];
            assert!(c.iter().all(|x| x.is_finite()), "{c:?}");
            assert!(
                c[0] * c[1] + c[1] * c[2] + c[2] * c[0]
                    >= -1e-6 * c.iter().map(|x| x * x).sum::<f64>()
            );
            assert!(c.iter().sum::<f64>() >= 0.0);
            assert!(w.area_scale(0).is_finite());
            for (_, _, x) in mean_value_weights(&m) {
                assert!(x.is_finite() && x >= 0.0);
            }
        }
    }

    #[test]
    fn diameter_matches_brute_force() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [2usize, 3, 10, 200] {
            for _ in 0..20 {
                let pts: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd() * 0.1]).collect();
                let ids: Vec<u32> = (0..n as u32).collect();
                let (i, j, d) = diameter_pair(&pts, &ids).unwrap();
                let mut bd = -1.0;
                for a in 0..n {
                    for b in a + 1..n {
                        bd = f64::max(bd, dist3(pts[a], pts[b]));
                    }
                }
                assert_eq!(d, bd);
                assert_eq!(dist3(pts[i as usize], pts[j as usize]), bd);
            }
        }
    }
}
