//! Chart segmentation by region growing under a normal-cone bound (in the spirit of D-Charts,
//! Julius, Kraevoy and Sheffer 2005, and of xatlas): a chart grows from a seed across manifold
//! edges, best-aligned face first, while every face it takes stays within `max_angle` of the
//! chart's area-weighted mean normal; charts smaller than `min_faces` are merged into the
//! neighbour whose normal is closest. Deterministic (ties by triangle index).
//!
//! Imports `mesh` only; nothing of `atlas::`, so every other file of `atlas` may import it.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::mesh::topology::NONE;
use crate::mesh::{Mesh, Topology};

/// Segmentation bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChartOptions {
    /// Largest angle (radians) between a face normal and its chart's mean normal.
    pub max_angle: f64,
    /// Charts with fewer faces are merged into a neighbour.
    pub min_faces: usize,
}

/// Default of [`ChartOptions::max_angle`] (degrees).
pub const MAX_ANGLE: f64 = 75.0;

impl Default for ChartOptions {
    fn default() -> Self {
        ChartOptions {
            max_angle: MAX_ANGLE.to_radians(),
            min_faces: 4,
        }
    }
}

pub(super) fn unit(n: [f64; 3]) -> [f64; 3] {
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if l > 0.0 {
        [n[0] / l, n[1] / l, n[2] / l]
    } else {
        [0.0; 3]
    }
}

pub(super) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A candidate face: larger `cos` first, then the lower triangle index.
#[derive(PartialEq)]
pub(super) struct Cand(pub(super) f64, pub(super) u32);
impl Eq for Cand {}
impl PartialOrd for Cand {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Cand {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.total_cmp(&o.0).then(o.1.cmp(&self.1))
    }
}

/// Chart id of every triangle (ids `0..count`, in order of first triangle).
pub fn segment(mesh: &Mesh, topo: &Topology, opts: &ChartOptions) -> Vec<u32> {
    let nt = mesh.num_triangles();
    let an = mesh.area_normals();
    let un: Vec<[f64; 3]> = an.iter().map(|&n| unit(n)).collect();
    let cos_max = opts.max_angle.cos();
    let mut chart = vec![u32::MAX; nt];
    let mut sums: Vec<[f64; 3]> = Vec::new();
    let neighbours = |t: usize| {
        (0..3).filter_map(move |k| {
            let th = topo.twin[3 * t + k];
            (th != NONE).then_some(th as usize / 3)
        })
    };
    for seed in 0..nt {
        if chart[seed] != u32::MAX {
            continue;
        }
        let id = sums.len() as u32;
        chart[seed] = id;
        let mut sum = an[seed];
        let mut heap = BinaryHeap::new();
        let mean = unit(sum);
        for n in neighbours(seed) {
            if chart[n] == u32::MAX {
                heap.push(Cand(dot(un[n], mean), n as u32));
            }
        }
        while let Some(Cand(_, t)) = heap.pop() {
            let t = t as usize;
            if chart[t] != u32::MAX {
                continue;
            }
            // Re-check against the current mean (it moved since the face was queued).
            let mean = unit(sum);
            if dot(un[t], mean) < cos_max {
                continue;
            }
            let next = [sum[0] + an[t][0], sum[1] + an[t][1], sum[2] + an[t][2]];
            // Taking the face must keep the chart's own faces inside the cone of the new mean:
            // the seed's normal is the one most likely to fall out.
            if dot(un[seed], unit(next)) < cos_max {
                continue;
            }
            chart[t] = id;
            sum = next;
            let mean = unit(sum);
            for n in neighbours(t) {
                if chart[n] == u32::MAX {
                    heap.push(Cand(dot(un[n], mean), n as u32));
                }
            }
        }
        sums.push(sum);
    }
    merge_small(&mut chart, &mut sums, topo, opts.min_faces);
    merge_enclosed(&mut chart, topo);
    chart
}

/// Fills the holes of charts: removing a chart from the chart adjacency graph leaves one part
/// per boundary loop; each part with no open edge and no more triangles than the chart (the
/// largest part stays outside when all are closed) is merged into it. Flattening a chart
/// with holes needs seams from each hole, and the seam's two sides tend to overlap. Repeated
/// while something merges (at most 4 passes), then renumbered.
fn merge_enclosed(chart: &mut [u32], topo: &Topology) {
    for _ in 0..4 {
        let nc = chart.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        let mut size = vec![0usize; nc];
        let mut open = vec![false; nc];
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nc];
        for (h, &th) in topo.twin.iter().enumerate() {
            let c = chart[h / 3] as usize;
            if h % 3 == 0 {
                size[c] += 1;
            }
            if th == NONE {
                open[c] = true;
            } else if chart[th as usize / 3] as usize != c {
                adj[c].push(chart[th as usize / 3]);
            }
        }
        for a in adj.iter_mut() {
            a.sort_unstable();
            a.dedup();
        }
        let mut into: Vec<u32> = (0..nc as u32).collect();
        let mut seen = vec![u32::MAX; nc];
        let mut merged = false;
        for c in 0..nc {
            if into[c] != c as u32 || adj[c].is_empty() {
                continue;
            }
            // Parts of the graph without `c`: (charts, triangles, open).
            let mut parts: Vec<(Vec<u32>, usize, bool)> = Vec::new();
            seen[c] = c as u32;
            for &n in &adj[c] {
                if seen[n as usize] == c as u32 {
                    continue;
                }
                let mut part = vec![n];
                seen[n as usize] = c as u32;
                let mut i = 0;
                while i < part.len() {
                    let x = part[i] as usize;
                    i += 1;
                    for &y in &adj[x] {
                        if seen[y as usize] != c as u32 {
                            seen[y as usize] = c as u32;
                            part.push(y);
                        }
                    }
                }
                let tri = part.iter().map(|&x| size[x as usize]).sum();
                let op = part.iter().any(|&x| open[x as usize]);
                parts.push((part, tri, op));
            }
            if parts.len() < 2 {
                continue;
            }
            let keep = if parts.iter().any(|p| p.2) {
                usize::MAX
            } else {
                // The largest part (ties: the first) is the outside.
                (0..parts.len())
                    .max_by(|&a, &b| parts[a].1.cmp(&parts[b].1).then(b.cmp(&a)))
                    .unwrap_or(0)
            };
            for (i, (part, tri, op)) in parts.iter().enumerate() {
                if i == keep || *op || *tri > size[c] || part.iter().any(|&x| into[x as usize] != x)
                {
                    continue;
                }
                for &x in part {
                    into[x as usize] = c as u32;
                }
                merged = true;
            }
        }
        if !merged {
            break;
        }
        for c in chart.iter_mut() {
            let mut r = *c;
            while into[r as usize] != r {
                r = into[r as usize];
            }
            *c = r;
        }
        renumber(chart);
    }
}

/// Renumbers chart ids `0..` in order of first triangle.
fn renumber(chart: &mut [u32]) {
    let nc = chart.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let mut renum = vec![u32::MAX; nc];
    let mut next = 0u32;
    for c in chart.iter_mut() {
        if renum[*c as usize] == u32::MAX {
            renum[*c as usize] = next;
            next += 1;
        }
        *c = renum[*c as usize];
    }
}

/// Merges charts under `min_faces` faces into the adjacent chart whose mean normal is closest,
/// smallest first, then renumbers in order of first triangle.
fn merge_small(chart: &mut [u32], sums: &mut [[f64; 3]], topo: &Topology, min_faces: usize) {
    let nc = sums.len();
    let mut size = vec![0usize; nc];
    for &c in chart.iter() {
        size[c as usize] += 1;
    }
    // Triangles of each chart, kept for the roots as charts merge (each triangle moves at most
    // once per merge of its set, so the neighbour search costs the small charts' sizes).
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); nc];
    for (t, &c) in chart.iter().enumerate() {
        members[c as usize].push(t as u32);
    }
    let mut order: Vec<usize> = (0..nc).filter(|&c| size[c] < min_faces).collect();
    order.sort_by_key(|&c| (size[c], c));
    let mut parent: Vec<u32> = (0..nc as u32).collect();
    let root = |parent: &[u32], mut c: u32| {
        while parent[c as usize] != c {
            c = parent[c as usize];
        }
        c
    };
    for c in order {
        let rc = root(&parent, c as u32);
        if size[rc as usize] >= min_faces {
            continue;
        }
        let mean = unit(sums[rc as usize]);
        let mut best: Option<(f64, u32)> = None;
        for &t in &members[rc as usize] {
            let t = t as usize;
            for k in 0..3 {
                let th = topo.twin[3 * t + k];
                if th == NONE {
                    continue;
                }
                let rn = root(&parent, chart[th as usize / 3]);
                if rn == rc {
                    continue;
                }
                let d = dot(mean, unit(sums[rn as usize]));
                if best.is_none_or(|b| d > b.0 || (d == b.0 && rn < b.1)) {
                    best = Some((d, rn));
                }
            }
        }
        if let Some((_, rn)) = best {
            parent[rc as usize] = rn;
            let moved = std::mem::take(&mut members[rc as usize]);
            members[rn as usize].extend(moved);
            size[rn as usize] += size[rc as usize];
            let s = sums[rc as usize];
            for i in 0..3 {
                sums[rn as usize][i] += s[i];
            }
        }
    }
    let mut renum = vec![u32::MAX; nc];
    let mut next = 0u32;
    for c in chart.iter_mut() {
        let r = root(&parent, *c) as usize;
        if renum[r] == u32::MAX {
            renum[r] = next;
            next += 1;
        }
        *c = renum[r];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Mesh {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [0.0, 1.0, 1.0],
        ];
        let quads = [
            [0, 3, 2, 1],
            [4, 5, 6, 7],
            [0, 1, 5, 4],
            [1, 2, 6, 5],
            [2, 3, 7, 6],
            [3, 0, 4, 7],
        ];
        let tris: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        Mesh::from_triangles(p.to_vec(), tris).unwrap()
    }

    #[test]
    fn a_cube_gives_its_six_faces_and_every_chart_stays_in_its_cone() {
        let m = cube();
        let topo = Topology::new(&m);
        let opts = ChartOptions {
            max_angle: 30f64.to_radians(),
            min_faces: 1,
        };
        let c = segment(&m, &topo, &opts);
        assert_eq!(c, vec![0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5]);
        // With a bound past 90° faces of neighbouring sides join.
        let wide = segment(
            &m,
            &topo,
            &ChartOptions {
                max_angle: 100f64.to_radians(),
                min_faces: 1,
            },
        );
        assert!(wide.iter().max().unwrap() < &5);
        // Merging: no chart under 4 faces is left.
        let merged = segment(
            &m,
            &topo,
            &ChartOptions {
                max_angle: 30f64.to_radians(),
                min_faces: 4,
            },
        );
        let n = merged.iter().max().unwrap() + 1;
        for k in 0..n {
            assert!(merged.iter().filter(|&&x| x == k).count() >= 4);
        }
    }
}
