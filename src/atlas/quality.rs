//! What an atlas is worth, judged from its UVs alone, whoever made them (this crate, xatlas,
//! Blender): charts, flips, overlaps, spacing, packing efficiency, ARAP energy and stretch.
//!
//! Imports `distortion`, `geometry` and `mesh` only; nothing of `atlas::` or `methods`.
//!
//! The input is the mesh and three UVs per triangle. Charts are rebuilt from the UVs: two
//! triangles on an input edge (any two, at a non-manifold or inconsistently wound edge too)
//! are in one chart when both ends of the edge have the same UV in both. A chart's
//! orientation follows its faces across those edges (across an edge both traverse the same
//! way, a face has the opposite orientation of its neighbour); the orientation class of most
//! 3D area is the chart's, and a face of the other class is judged reversed: its UV triangle
//! must be negative as written. In a consistently wound chart every face must be positive. An *overlap* is a pair of triangles whose interiors intersect (decided with
//! Shewchuk's exact `orient2d`) that lie in different charts, or in one chart without sharing
//! a UV vertex; charts *too close* are pairs of charts with triangles nearer than a given
//! distance (the padding), so a chart inside another counts too.

use rayon::prelude::*;

use crate::distortion::{Energy, jacobian, orient, signed_svd2};
use crate::geometry::Frames;
use crate::mesh::{Mesh, Topology};

/// The figures of [`evaluate`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Quality {
    pub triangles: usize,
    /// Triangles without three finite UVs (a tool that dropped faces).
    pub missing: usize,
    pub charts: usize,
    /// Triangles with non-positive signed UV area (exact), against their chart's orientation
    /// (module doc), among those present, except the degenerate ones below.
    pub flipped: usize,
    /// Triangles of zero 3D area (to rounding) with zero UV area (degenerate input, not a
    /// flip).
    pub degenerate: usize,
    /// Charts whose summed signed UV area is negative (mirrored as a whole, as xatlas does
    /// without `fix_winding`); the energies below read them un-mirrored.
    pub mirrored_charts: usize,
    /// Pairs of triangles whose interiors intersect (module docs).
    pub overlaps: usize,
    /// Pairs of charts closer than the distance asked for.
    pub close_charts: usize,
    /// Smallest distance between two charts (infinite with one chart).
    pub min_chart_distance: f64,
    /// Summed UV area over the area of the UVs' bounding box.
    pub efficiency: f64,
    /// ARAP energy ([`Energy::Arap`]) at the best uniform scale,
    /// `Σ A ((s σ1 − 1)² + (s σ2 − 1)²) / Σ A` with `s = Σ A (σ1 + σ2) / Σ A (σ1² + σ2²)`
    /// (signed singular values, 3D areas `A`). JSON key `arap`.
    #[serde(rename = "arap")]
    pub arap_best_scale: f64,
    /// L2 stretch of the whole atlas, its UV area scaled to the 3D area (Sander et al. 2001).
    pub stretch: f64,
    /// Largest L2 stretch of a chart, each scaled to its own 3D area.
    pub max_chart_stretch: f64,
}

/// Evaluates `uv` (three per triangle of `mesh`); charts nearer than `min_distance` count as
/// too close.
pub fn evaluate(mesh: &Mesh, uv: &[[[f64; 2]; 3]], min_distance: f64) -> Quality {
    let nt = mesh.num_triangles();
    let present: Vec<bool> = (0..nt)
        .map(|t| {
            uv.get(t)
                .is_some_and(|c| c.iter().all(|p| p[0].is_finite() && p[1].is_finite()))
        })
        .collect();
    let frames = Frames::new(mesh);
    let (chart, side) = charts(mesh, uv, &present, &frames.area);
    let ncharts = chart
        .iter()
        .filter(|&&c| c != u32::MAX)
        .map(|&c| c as usize + 1)
        .max()
        .unwrap_or(0);
    // Degenerate: a triangle whose 3D area is zero to rounding (under 1e-12 of the square of
    // its longest edge) with UV area zero to rounding (likewise): an input defect that no map
    // can make positive, not a flip.
    let thin = |p: [glam::DVec3; 3], twice_area: f64| {
        let e = (p[1] - p[0])
            .length_squared()
            .max((p[2] - p[1]).length_squared())
            .max((p[0] - p[2]).length_squared());
        twice_area <= 1e-12 * e
    };
    let degenerate_pair = |t: usize| {
        let [a, b, c] =
            mesh.triangles[t].map(|v| glam::DVec3::from_array(mesh.positions[v as usize]));
        let [p, q, r] = uv[t].map(|x| glam::DVec3::new(x[0], x[1], 0.0));
        thin([a, b, c], (b - a).cross(c - a).length())
            && thin([p, q, r], (q - p).cross(r - p).length())
    };
    let (mut flipped, mut degenerate) = (0, 0);
    for t in (0..nt).filter(|&t| present[t]) {
        let o = side[t] * orient(uv[t][0], uv[t][1], uv[t][2]);
        if !(o > 0.0) && degenerate_pair(t) {
            degenerate += 1;
        } else if !(o > 0.0) {
            flipped += 1;
        }
    }
    let (overlaps, close, min_dist) = pairs(mesh, uv, &present, &chart, min_distance);

    // Efficiency.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut area_uv = 0.0;
    for t in (0..nt).filter(|&t| present[t]) {
        for p in &uv[t] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        area_uv += 0.5 * orient_f(uv[t][0], uv[t][1], uv[t][2]).abs();
    }
    let bbox = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    let efficiency = if bbox > 0.0 { area_uv / bbox } else { 0.0 };

    // Energies from the signed singular values, mirrored charts read un-mirrored.
    let mut chart_area = vec![0.0f64; ncharts];
    for t in (0..nt).filter(|&t| present[t]) {
        chart_area[chart[t] as usize] += side[t] * orient_f(uv[t][0], uv[t][1], uv[t][2]);
    }
    let sv: Vec<Option<[f64; 2]>> = (0..nt)
        .map(|t| {
            if !present[t] {
                return None;
            }
            let sign = side[t]
                * if chart_area[chart[t] as usize] < 0.0 {
                    -1.0
                } else {
                    1.0
                };
            jacobian(&frames, t, uv[t]).map(|j| {
                let [s1, s2] = signed_svd2(j).s;
                [s1, sign * s2]
            })
        })
        .collect();
    let (mut a, mut b, mut w) = (0.0, 0.0, 0.0);
    for (t, s) in sv.iter().enumerate() {
        if let Some([s1, s2]) = *s {
            let at = frames.area[t];
            a += at * (s1 + s2);
            b += at * (s1 * s1 + s2 * s2);
            w += at;
        }
    }
    let scale = if b > 0.0 { a / b } else { 0.0 };
    let arap = if w > 0.0 {
        sv.iter()
            .enumerate()
            .filter_map(|(t, s)| {
                s.map(|[s1, s2]| frames.area[t] * Energy::Arap.of(scale * s1, scale * s2))
            })
            .sum::<f64>()
            / w
    } else {
        0.0
    };
    // Stretch: the whole atlas, and each chart at its own area.
    let mut per_chart = vec![(0.0f64, 0.0f64, 0.0f64); ncharts]; // (Σ A L2², Σ A, Σ A_uv)
    for (t, s) in sv.iter().enumerate() {
        if let Some([s1, s2]) = *s {
            let at = frames.area[t];
            let k = &mut per_chart[chart[t] as usize];
            k.0 += at * Energy::L2Stretch.of(s1, s2);
            k.1 += at;
            k.2 += 0.5 * orient_f(uv[t][0], uv[t][1], uv[t][2]).abs();
        }
    }
    // Scaling UVs by r scales σ by r and L2² by 1/r²; r² = A3 / Auv makes the areas equal.
    let l2 = |num: f64, a3: f64, auv: f64| {
        if a3 > 0.0 && auv > 0.0 {
            (num / a3 * (auv / a3)).sqrt()
        } else {
            f64::INFINITY
        }
    };
    let tot = per_chart
        .iter()
        .fold((0.0, 0.0, 0.0), |s, k| (s.0 + k.0, s.1 + k.1, s.2 + k.2));
    let stretch = l2(tot.0, tot.1, tot.2);
    let max_chart_stretch = per_chart
        .iter()
        .filter(|k| k.1 > 0.0)
        .map(|k| l2(k.0, k.1, k.2))
        .fold(0.0, f64::max);
    Quality {
        triangles: nt,
        missing: present.iter().filter(|&&p| !p).count(),
        charts: ncharts,
        flipped,
        degenerate,
        mirrored_charts: chart_area.iter().filter(|&&a| a < 0.0).count(),
        overlaps,
        close_charts: close,
        min_chart_distance: min_dist,
        efficiency,
        arap_best_scale: arap,
        stretch,
        max_chart_stretch,
    }
}

/// Chart of each present triangle (`u32::MAX` for missing ones), numbered by first triangle,
/// and its side: `1.0` where its orientation is its chart's, `-1.0` where it is reversed.
fn charts(
    mesh: &Mesh,
    uv: &[[[f64; 2]; 3]],
    present: &[bool],
    area: &[f64],
) -> (Vec<u32>, Vec<f64>) {
    let topo = Topology::new(mesh);
    let nt = mesh.num_triangles();
    let mut dsu = ParityDsu::new(nt);
    // Manifold edges through their twins; every other edge (boundary, non-manifold or
    // inconsistently wound) by its vertex pair, joining the triangles whose UVs agree.
    // Per vertex pair: the triangles on it, their UV ends and whether they run low → high.
    type Side = (u32, [[f64; 2]; 2], bool);
    let mut loose: std::collections::HashMap<(u32, u32), Vec<Side>> = Default::default();
    for h in 0..3 * nt {
        let t = h / 3;
        if !present[t] {
            continue;
        }
        let th = topo.twin[h];
        if th == crate::mesh::topology::NONE {
            let tri = mesh.triangles[t];
            let (a, b) = (tri[h % 3], tri[(h + 1) % 3]);
            let (ua, ub) = (uv[t][h % 3], uv[t][(h + 1) % 3]);
            let (key, ends) = if a < b {
                ((a, b), [ua, ub])
            } else {
                ((b, a), [ub, ua])
            };
            let list = loose.entry(key).or_default();
            for &(u, e, fwd) in list.iter() {
                if e == ends {
                    // Traversed the same way: opposite orientations.
                    dsu.union(t as u32, u, fwd == (a < b));
                }
            }
            list.push((t as u32, ends, a < b));
            continue;
        }
        if (th as usize) < h {
            continue;
        }
        let u = th as usize / 3;
        if !present[u] {
            continue;
        }
        // Edge (a → b) in t is (b → a) in u.
        let (a, b) = (uv[t][h % 3], uv[t][(h + 1) % 3]);
        let (b2, a2) = (uv[u][th as usize % 3], uv[u][(th as usize + 1) % 3]);
        if a == a2 && b == b2 {
            dsu.union(t as u32, u as u32, false);
        }
    }
    let mut id = vec![u32::MAX; nt];
    let mut chart = vec![u32::MAX; nt];
    // Per root, the 3D area of its class (parity 0) and of the other.
    let mut class_area = vec![[0.0f64; 2]; nt];
    let mut parity = vec![false; nt];
    let mut next = 0;
    for t in 0..nt {
        if !present[t] {
            continue;
        }
        let (r, odd) = dsu.find(t as u32);
        let r = r as usize;
        if id[r] == u32::MAX {
            id[r] = next;
            next += 1;
        }
        chart[t] = id[r];
        parity[t] = odd;
        class_area[r][odd as usize] += area[t];
    }
    let side = (0..nt)
        .map(|t| {
            if !present[t] {
                return 1.0;
            }
            let [even, odd] = class_area[dsu.find(t as u32).0 as usize];
            // The chart's orientation: the class of most area (the root's on a tie).
            if parity[t] == (odd > even) { 1.0 } else { -1.0 }
        })
        .collect();
    (chart, side)
}

/// Union–find whose elements carry a parity relative to their root (orientation classes).
struct ParityDsu {
    parent: Vec<u32>,
    /// Parity of each element relative to its parent.
    odd: Vec<bool>,
}

impl ParityDsu {
    fn new(n: usize) -> Self {
        ParityDsu {
            parent: (0..n as u32).collect(),
            odd: vec![false; n],
        }
    }

    /// Root of `x` and the parity of `x` relative to it (paths compressed).
    fn find(&mut self, x: u32) -> (u32, bool) {
        let (mut r, mut par) = (x, false);
        while self.parent[r as usize] != r {
            par ^= self.odd[r as usize];
            r = self.parent[r as usize];
        }
        let (mut y, mut cur) = (x, par);
        while self.parent[y as usize] != r && y != r {
            let (up, o) = (self.parent[y as usize], self.odd[y as usize]);
            self.parent[y as usize] = r;
            self.odd[y as usize] = cur;
            cur ^= o;
            y = up;
        }
        (r, par)
    }

    /// Joins `a` and `b`, `b` of parity `odd` relative to `a`; a join that contradicts the
    /// parities already known (a non-orientable cycle) is ignored.
    fn union(&mut self, a: u32, b: u32, odd: bool) {
        let (ra, pa) = self.find(a);
        let (rb, pb) = self.find(b);
        if ra == rb {
            return;
        }
        // The smaller index is the root: charts are numbered by their first triangle.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[hi as usize] = lo;
        self.odd[hi as usize] = pa ^ pb ^ odd;
    }
}

fn orient_f(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
}

/// Whether the interiors of two triangles intersect, exactly: they do unless an edge line of
/// one has the other in its closed outer half-plane (separating axis theorem for convex
/// polygons). Degenerate triangles have no interior.
pub fn interiors_intersect(p: [[f64; 2]; 3], q: [[f64; 2]; 3]) -> bool {
    let sp = orient(p[0], p[1], p[2]);
    let sq = orient(q[0], q[1], q[2]);
    if sp == 0.0 || sq == 0.0 {
        return false;
    }
    let separates = |a: [[f64; 2]; 3], sa: f64, b: [[f64; 2]; 3]| {
        (0..3).any(|k| {
            let (e0, e1) = (a[k], a[(k + 1) % 3]);
            // `a`'s interior lies on the side of sign `sa`; `b` outside or on the line.
            b.iter().all(|&v| orient(e0, e1, v) * sa <= 0.0)
        })
    };
    !(separates(p, sp, q) || separates(q, sq, p))
}

fn seg_point(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l = d[0] * d[0] + d[1] * d[1];
    let t = if l > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a[0] + t * d[0] - p[0]).hypot(a[1] + t * d[1] - p[1])
}

/// Distance between two closed triangles (0 if they touch or intersect).
pub fn triangle_distance(p: [[f64; 2]; 3], q: [[f64; 2]; 3]) -> f64 {
    let inside = |t: [[f64; 2]; 3], v: [f64; 2]| {
        let s = [
            orient(t[0], t[1], v),
            orient(t[1], t[2], v),
            orient(t[2], t[0], v),
        ];
        s.iter().all(|&x| x >= 0.0) || s.iter().all(|&x| x <= 0.0)
    };
    if inside(p, q[0]) || inside(q, p[0]) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..3 {
        let (a, b) = (p[i], p[(i + 1) % 3]);
        for j in 0..3 {
            let (c, e) = (q[j], q[(j + 1) % 3]);
            let o1 = orient(a, b, c);
            let o2 = orient(a, b, e);
            let o3 = orient(c, e, a);
            let o4 = orient(c, e, b);
            if o1 * o2 <= 0.0 && o3 * o4 <= 0.0 && (o1 != 0.0 || o2 != 0.0 || o3 != 0.0) {
                return 0.0;
            }
            d = d
                .min(seg_point(a, b, c))
                .min(seg_point(a, b, e))
                .min(seg_point(c, e, a))
                .min(seg_point(c, e, b));
        }
    }
    d
}

/// Overlapping triangle pairs, chart pairs nearer than `min_distance`, and the smallest
/// distance between charts, from a uniform grid over the UVs.
fn pairs(
    mesh: &Mesh,
    uv: &[[[f64; 2]; 3]],
    present: &[bool],
    chart: &[u32],
    min_distance: f64,
) -> (usize, usize, f64) {
    let tris: Vec<usize> = (0..mesh.num_triangles()).filter(|&t| present[t]).collect();
    if tris.is_empty() {
        return (0, 0, f64::INFINITY);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &t in &tris {
        for p in &uv[t] {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let pad = min_distance.max(0.0);
    let ext = [(hi[0] - lo[0]).max(1e-300), (hi[1] - lo[1]).max(1e-300)];
    // About two triangles a cell, and cells no smaller than the padding (so a pair within the
    // padding shares a cell).
    let n = ((tris.len() as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 4096);
    let cell = (ext[0].max(ext[1]) / n as f64).max(pad);
    let nx = ((ext[0] / cell).ceil() as usize).max(1);
    let ny = ((ext[1] / cell).ceil() as usize).max(1);
    let range = |t: usize| {
        let (mut a, mut b) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &uv[t] {
            for k in 0..2 {
                a[k] = a[k].min(p[k]);
                b[k] = b[k].max(p[k]);
            }
        }
        let c = |x: f64, k: usize, m: usize| {
            (((x - lo[k]) / cell).floor().max(0.0) as usize).min(m - 1)
        };
        (
            [c(a[0] - pad, 0, nx), c(a[1] - pad, 1, ny)],
            [c(b[0] + pad, 0, nx), c(b[1] + pad, 1, ny)],
        )
    };
    let ranges: Vec<([usize; 2], [usize; 2])> = tris.iter().map(|&t| range(t)).collect();
    // Bounding boxes: disjoint ones cannot overlap, and their gap bounds the triangles'
    // distance from below, so the exact tests run only where they can change a figure.
    let boxes: Vec<[f64; 4]> = (tris.iter())
        .map(|&t| {
            let [a, b, c] = uv[t];
            [
                a[0].min(b[0]).min(c[0]),
                a[1].min(b[1]).min(c[1]),
                a[0].max(b[0]).max(c[0]),
                a[1].max(b[1]).max(c[1]),
            ]
        })
        .collect();
    let gap = |p: &[f64; 4], q: &[f64; 4]| {
        let dx = (q[0] - p[2]).max(p[0] - q[2]).max(0.0);
        let dy = (q[1] - p[3]).max(p[1] - q[3]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    };
    // Cell lists (CSR).
    let mut count = vec![0u32; nx * ny + 1];
    for r in &ranges {
        for y in r.0[1]..=r.1[1] {
            for x in r.0[0]..=r.1[0] {
                count[y * nx + x + 1] += 1;
            }
        }
    }
    for i in 0..nx * ny {
        count[i + 1] += count[i];
    }
    let mut fill = count.clone();
    let mut items = vec![0u32; count[nx * ny] as usize];
    for (i, r) in ranges.iter().enumerate() {
        for y in r.0[1]..=r.1[1] {
            for x in r.0[0]..=r.1[0] {
                items[fill[y * nx + x] as usize] = i as u32;
                fill[y * nx + x] += 1;
            }
        }
    }
    let shares_vertex = |t: usize, u: usize| {
        let (a, b) = (mesh.triangles[t], mesh.triangles[u]);
        (0..3).any(|i| (0..3).any(|j| a[i] == b[j] && uv[t][i] == uv[u][j]))
    };
    // Per cell: overlapping pairs, chart pairs too close, nearest chart distance.
    type Cell = (usize, Vec<(u32, u32)>, f64);
    let per_cell: Vec<Cell> = (0..nx * ny)
        .into_par_iter()
        .map(|c| {
            let (cx, cy) = (c % nx, c / nx);
            let list = &items[count[c] as usize..count[c + 1] as usize];
            let mut over = 0;
            let mut close = Vec::new();
            let mut dmin = f64::INFINITY;
            for (ii, &i) in list.iter().enumerate() {
                for &j in &list[ii + 1..] {
                    let (ri, rj) = (ranges[i as usize], ranges[j as usize]);
                    // Visit each pair once: in the lowest cell both ranges cover.
                    if ri.0[0].max(rj.0[0]) != cx || ri.0[1].max(rj.0[1]) != cy {
                        continue;
                    }
                    let (t, u) = (tris[i as usize], tris[j as usize]);
                    let same = chart[t] == chart[u];
                    let (bi, bj) = (&boxes[i as usize], &boxes[j as usize]);
                    let apart =
                        bi[2] <= bj[0] || bj[2] <= bi[0] || bi[3] <= bj[1] || bj[3] <= bi[1];
                    if !apart
                        && interiors_intersect(uv[t], uv[u])
                        && (!same || !shares_vertex(t, u))
                    {
                        over += 1;
                    }
                    // A box gap of at least both the padding and the nearest distance so far
                    // can change neither.
                    let g = gap(bi, bj);
                    if !same && (g < pad || g < dmin) {
                        let d = triangle_distance(uv[t], uv[u]);
                        dmin = dmin.min(d);
                        if d < pad {
                            let (a, b) = (chart[t].min(chart[u]), chart[t].max(chart[u]));
                            close.push((a, b));
                        }
                    }
                }
            }
            (over, close, dmin)
        })
        .collect();
    let overlaps = per_cell.iter().map(|c| c.0).sum();
    let mut close: Vec<(u32, u32)> = per_cell.iter().flat_map(|c| c.1.iter().copied()).collect();
    close.sort_unstable();
    close.dedup();
    let dmin = per_cell.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    (overlaps, close.len(), dmin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interiors_and_distances_on_hand_made_triangles() {
        let a = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        // Sharing the hypotenuse from the other side: touching, interiors apart.
        let b = [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(!interiors_intersect(a, b));
        assert_eq!(triangle_distance(a, b), 0.0);
        // Shifted by a hair across it: interiors meet.
        let c = [[0.9, 0.0], [0.9, 1.0], [-0.1, 1.0]];
        assert!(interiors_intersect(a, c));
        // Inside: distance 0, interiors meet.
        let d = [[0.1, 0.1], [0.2, 0.1], [0.1, 0.2]];
        assert!(interiors_intersect(a, d));
        assert_eq!(triangle_distance(a, d), 0.0);
        // Apart by 0.5 along x (from (1, 0) to (1.5, 0)).
        let e = [[1.5, 0.0], [2.5, 0.0], [1.5, 1.0]];
        assert!(!interiors_intersect(a, e));
        assert!((triangle_distance(a, e) - 0.5).abs() < 1e-15);
        // Orientation does not matter.
        let er = [e[0], e[2], e[1]];
        assert!((triangle_distance(a, er) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn a_zero_area_triangle_is_degenerate_and_a_collapsed_one_is_flipped() {
        // Triangle 0 has three collinear corners in 3D; triangle 1 is a proper triangle.
        let m = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [5.0, 0.0, 0.0],
                [6.0, 0.0, 0.0],
                [5.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        )
        .unwrap();
        let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        let good = [[3.0, 0.0], [4.0, 0.0], [3.0, 1.0]];
        let q = evaluate(&m, &[line, good], 0.0);
        assert_eq!((q.flipped, q.degenerate), (0, 1));
        // The proper triangle collapsed to a segment in UV is a failure of the map.
        let collapsed = [[3.0, 0.0], [4.0, 0.0], [5.0, 0.0]];
        let q = evaluate(&m, &[line, collapsed], 0.0);
        assert_eq!((q.flipped, q.degenerate), (1, 1));
        // The degenerate one mapped to a proper (mirrored) triangle is a flip.
        let mirrored = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
        let q = evaluate(&m, &[mirrored, good], 0.0);
        assert_eq!((q.flipped, q.degenerate), (1, 0));
    }

    #[test]
    fn a_chart_inside_another_and_a_mirrored_chart_are_caught() {
        // Two separate triangles (two charts) of one mesh.
        let m = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [5.0, 0.0, 0.0],
                [6.0, 0.0, 0.0],
                [5.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        )
        .unwrap();
        let big = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let apart = [[2.0, 0.0], [3.0, 0.0], [2.0, 1.0]];
        let q = evaluate(&m, &[big, apart], 0.5);
        assert_eq!(
            (q.charts, q.flipped, q.overlaps, q.close_charts),
            (2, 0, 0, 0)
        );
        assert!((q.min_chart_distance - 1.0).abs() < 1e-15);
        assert!((q.efficiency - 1.0 / 3.0).abs() < 1e-12);
        assert!(q.arap_best_scale < 1e-24 && (q.stretch - 1.0).abs() < 1e-12);
        // Scaled down inside the first: one overlap, too close.
        let inner = [[0.1, 0.1], [0.3, 0.1], [0.1, 0.3]];
        let q = evaluate(&m, &[big, inner], 0.01);
        assert_eq!((q.overlaps, q.close_charts), (1, 1));
        // 0.3 apart with padding 0.5: too close, no overlap.
        let near = [[1.3, 0.0], [2.3, 0.0], [1.3, 1.0]];
        let q = evaluate(&m, &[big, near], 0.5);
        assert_eq!((q.overlaps, q.close_charts), (0, 1));
        // Mirrored: flipped.
        let mirrored = [[2.0, 0.0], [2.0, 1.0], [3.0, 0.0]];
        let q = evaluate(&m, &[big, mirrored], 0.5);
        assert_eq!((q.flipped, q.mirrored_charts), (1, 1));
        // A whole chart mirrored is read un-mirrored: still an isometry.
        assert!(q.arap_best_scale < 1e-24, "{}", q.arap_best_scale);
        // Half size: best-scale ARAP energy of (s, s) against (1, 1) with s = 1 (one at 1,
        // one at 1/2): s* = (2 + 1) / (2 + 1/2) = 1.2, E = ((0.2)²·2 + (0.4)²·2) / 2 = 0.2.
        let half = [[2.0, 0.0], [2.5, 0.0], [2.0, 0.5]];
        let q = evaluate(&m, &[big, half], 0.5);
        assert!(
            (q.arap_best_scale - 0.2).abs() < 1e-12,
            "{}",
            q.arap_best_scale
        );
    }

    #[test]
    fn a_reversed_face_is_judged_against_its_chart() {
        // Two triangles on edge 1–2, the second wound the same way along it (reversed).
        let p = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
        let m = Mesh::from_triangles(p.to_vec(), vec![[0, 1, 2], [1, 2, 3]]).unwrap();
        let uv = |v: u32| [p[v as usize][0], p[v as usize][1]];
        // Laid flat as in 3D: the reversed face is negative as written, and that is right.
        let flat: Vec<[[f64; 2]; 3]> = m.triangles.iter().map(|t| t.map(uv)).collect();
        let q = evaluate(&m, &flat, 0.0);
        assert_eq!((q.charts, q.flipped, q.overlaps), (1, 0, 0));
        assert!(q.arap_best_scale < 1e-12, "{}", q.arap_best_scale);
        // Folded over the shared edge: the reversed face turns positive as written, a flip.
        let mut folded = flat.clone();
        folded[1][2] = [0.0, 0.0];
        let q = evaluate(&m, &folded, 0.0);
        assert_eq!((q.charts, q.flipped), (1, 1));
    }
}
