//! Injectivity checks of a UV map: local (signed UV angle sums at the vertices,
//! [`local_injectivity`]) and global (self-intersections of the UV boundary,
//! [`boundary_crossings`], exact with Shewchuk's adaptive `orient2d`, crate `robust`).
//!
//! Imports nothing above `mesh::`.

use super::{CHUNK, finite2, orient, uv_at};
use crate::mesh::Topology;
use rayon::prelude::*;
use std::f64::consts::TAU;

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

/// Triangles whose UV triangle is not positively oriented (exact `orient2d ≤ 0`, or a
/// non-finite corner): the flipped and collapsed ones.
pub fn non_positive_triangles(triangles: &[[u32; 3]], uv: &[[f64; 2]]) -> usize {
    triangles
        .par_iter()
        .filter(|t| {
            let [a, b, c] = t.map(|v| uv[v as usize]);
            !(orient(a, b, c) > 0.0)
        })
        .count()
}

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
    use super::super::svd2::rot;
    use super::super::testutil::{Rng, grid, xy};
    use super::super::*;
    use super::*;

    #[test]
    fn non_positive_triangles_counts_flipped_collapsed_and_non_finite() {
        let uv = [
            [0.0, 0.0],
            [1.0, 0.0],
            [0.0, 1.0],
            [2.0, 0.0],
            [f64::NAN, 0.0],
        ];
        // Positive; the same wound back; collapsed (three collinear corners); a NaN corner.
        let tris = [[0, 1, 2], [0, 2, 1], [0, 1, 3], [0, 1, 4]];
        assert_eq!(non_positive_triangles(&tris, &uv), 3);
        assert_eq!(non_positive_triangles(&tris[..1], &uv), 0);
    }
    use crate::geometry::Frames;
    use crate::mesh::Mesh;
    use std::f64::consts::PI;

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
        assert!(m.arap_energy < 1e-20 && m.flipped == 0 && m.boundary_crossings == 0);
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
