//! Splitting a chart in two: at the fault of an invalid map ([`bisect`]), across the middle
//! of a large or handled one, or where the normals of a too-stretched one part
//! ([`bisect_normals`]). Imports `super::chart`, `super::charts`, `distortion`, `mesh` and
//! `methods::Prepared`; never `super::build` or `super::merge`.

use super::chart::orient;
use crate::distortion::{boundary_edges, local_injectivity};
use crate::mesh::topology::NONE;
use crate::mesh::{Mesh, Topology};
use crate::methods::Prepared;

/// Splits of charts of at least this many triangles are kept balanced ([`bisect`]).
const BALANCE_MIN: usize = 4000;
/// The smallest share of a large chart's triangles a split may peel off ([`bisect`]).
const BALANCE_SHARE: f64 = 0.2;

/// Two halves of a connected submesh: breadth-first from two triangles at once — on either
/// side of the fault when one is known, else far apart (the farthest from triangle 0, then the
/// farthest from that); where the fault's halves of a large chart would be unbalanced, two
/// equal halves grown in turn from seeds far apart (see the body); label 1 marks the second
/// half.
pub(super) fn bisect(sub: &Mesh, topo: &Topology, hint: Option<[u32; 2]>) -> Vec<u32> {
    let nt = sub.num_triangles();
    let bfs = |seeds: &[usize]| {
        let mut label = vec![u32::MAX; nt];
        let mut queue = std::collections::VecDeque::new();
        for (i, &s) in seeds.iter().enumerate() {
            label[s] = i as u32;
            queue.push_back(s);
        }
        let mut last = seeds[0];
        while let Some(t) = queue.pop_front() {
            last = t;
            for n in across(topo, t) {
                if label[n] == u32::MAX {
                    label[n] = label[t];
                    queue.push_back(n);
                }
            }
        }
        (label, last)
    };
    // Both halves grown in turn, breadth-first, the smaller first: equal halves whatever the
    // shape (the plain breadth-first split of a body with a long leg gives the leg's tip alone).
    let even = |seeds: [usize; 2]| {
        let mut label = vec![u32::MAX; nt];
        let mut queues = [
            std::collections::VecDeque::new(),
            std::collections::VecDeque::new(),
        ];
        let mut count = [0usize; 2];
        for (i, &s) in seeds.iter().enumerate() {
            label[s] = i as u32;
            queues[i].push_back(s);
            count[i] += 1;
        }
        loop {
            let r = if queues[0].is_empty() {
                1
            } else if queues[1].is_empty() || count[0] <= count[1] {
                0
            } else {
                1
            };
            let Some(t) = queues[r].pop_front() else {
                break;
            };
            for n in across(topo, t) {
                if label[n] == u32::MAX {
                    label[n] = r as u32;
                    count[r] += 1;
                    queues[r].push_back(n);
                }
            }
        }
        label
    };
    let (a, b) = match hint.and_then(|h| seeds(sub, h)) {
        Some(s) => s,
        None => {
            let (_, a) = bfs(&[0]);
            let (_, b) = bfs(&[a]);
            (a, b)
        }
    };
    let b = if b == a { (a + 1) % nt } else { b };
    let (label, _) = bfs(&[a, b]);
    // A split at a local fault tends to peel a small piece off a large chart, leaving the rest
    // to be flattened, found invalid and split again, level after level. Where the smaller part would hold under BALANCE_SHARE of a chart of at least
    // BALANCE_MIN triangles, the chart is split into two equal halves instead (seeds far
    // apart, grown in turn); a fault left in one half is met again there.
    let ones = label.iter().filter(|&&l| l == 1).count();
    let small = ones.min(nt - ones);
    if nt >= BALANCE_MIN && (small as f64) < BALANCE_SHARE * nt as f64 {
        let (_, a) = bfs(&[0]);
        let (_, b) = bfs(&[a]);
        if a != b {
            let label = even([a, b]);
            return label.iter().map(|&l| (l == 1) as u32).collect();
        }
    }
    label.iter().map(|&l| (l == 1) as u32).collect()
}

/// Two halves of a connected submesh by its normals, for a chart too stretched: seeds at the
/// two most opposed normals (the one farthest from the mean normal, then the one farthest from
/// it), both halves grown at once across edges, best-aligned face first (to its half's seed
/// normal, then, for `LLOYD` rounds, to its half's mean normal from the seed nearest that
/// mean), as in D-Charts' Lloyd iterations (Julius et al. 2005). Falls back to [`bisect`]
/// where all normals agree.
pub(super) fn bisect_normals(sub: &Mesh, topo: &Topology) -> Vec<u32> {
    const LLOYD: usize = 2;
    let nt = sub.num_triangles();
    let an = sub.area_normals();
    let un: Vec<[f64; 3]> = an.iter().map(|&n| super::charts::unit(n)).collect();
    let dot = super::charts::dot;
    let sum = an
        .iter()
        .fold([0.0; 3], |s, n| [s[0] + n[0], s[1] + n[1], s[2] + n[2]]);
    let mean = super::charts::unit(sum);
    let argmin =
        |f: &dyn Fn(usize) -> f64| (0..nt).min_by(|&x, &y| f(x).total_cmp(&f(y)).then(x.cmp(&y)));
    let Some(a) = argmin(&|t| dot(un[t], mean)) else {
        return bisect(sub, topo, None);
    };
    let Some(b) = argmin(&|t| dot(un[t], un[a])) else {
        return bisect(sub, topo, None);
    };
    if a == b {
        return bisect(sub, topo, None);
    }
    let grow = |seeds: [usize; 2], normals: [[f64; 3]; 2]| {
        let mut label = vec![u32::MAX; nt];
        let mut heap = std::collections::BinaryHeap::new();
        for r in 0..2 {
            heap.push(super::charts::Cand(
                f64::INFINITY,
                (2 * seeds[r] + r) as u32,
            ));
        }
        while let Some(super::charts::Cand(_, key)) = heap.pop() {
            let (t, r) = (key as usize / 2, key as usize % 2);
            if label[t] != u32::MAX {
                continue;
            }
            label[t] = r as u32;
            for n in across(topo, t) {
                if label[n] == u32::MAX {
                    heap.push(super::charts::Cand(
                        dot(un[n], normals[r]),
                        (2 * n + r) as u32,
                    ));
                }
            }
        }
        label
    };
    let mut seeds = [a, b];
    let mut label = grow(seeds, [un[a], un[b]]);
    for _ in 0..LLOYD {
        let mut sums = [[0.0; 3]; 2];
        for t in 0..nt {
            let r = label[t] as usize;
            for i in 0..3 {
                sums[r][i] += an[t][i];
            }
        }
        let means = sums.map(super::charts::unit);
        // Each half holds at least its seed, so each gets a new one.
        seeds = [0, 1].map(|r| {
            (0..nt)
                .filter(|&t| label[t] == r as u32)
                .min_by(|&x, &y| {
                    dot(un[y], means[r])
                        .total_cmp(&dot(un[x], means[r]))
                        .then(x.cmp(&y))
                })
                .unwrap_or(seeds[r])
        });
        label = grow(seeds, means);
    }
    label
}

/// The triangles across the edges of triangle `t`.
fn across(topo: &Topology, t: usize) -> impl Iterator<Item = usize> + '_ {
    (0..3).filter_map(move |k| {
        let th = topo.twin[3 * t + k];
        (th != NONE).then_some(th as usize / 3)
    })
}

/// Two seed triangles around a fault: for one vertex, the triangle of its fan farthest (3D
/// centroids) from the first; for two, a triangle at each.
fn seeds(sub: &Mesh, hint: [u32; 2]) -> Option<(usize, usize)> {
    let at = |v: u32| -> Vec<usize> {
        (0..sub.num_triangles())
            .filter(|&t| sub.triangles[t].contains(&v))
            .collect()
    };
    let centroid = |t: usize| {
        let p = sub.triangles[t].map(|v| sub.positions[v as usize]);
        [0, 1, 2].map(|k| (p[0][k] + p[1][k] + p[2][k]) / 3.0)
    };
    let d2 = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>();
    if hint[0] == hint[1] {
        let fan = at(hint[0]);
        let a = *fan.first()?;
        let ca = centroid(a);
        let b = fan
            .iter()
            .copied()
            .max_by(|&x, &y| d2(centroid(x), ca).total_cmp(&d2(centroid(y), ca)))?;
        (b != a).then_some((a, b))
    } else {
        let (a, b) = (*at(hint[0]).first()?, *at(hint[1]).first()?);
        (a != b).then_some((a, b))
    }
}

/// Where a map of a cut chart fails: a vertex whose ring does not wind once, or the first
/// pair of crossing boundary edges (a sweep over x with exact orientation tests).
pub(super) fn find_fault(p: &Prepared, uv: &[[f64; 2]]) -> Option<[u32; 2]> {
    if let Some(v) = local_injectivity(&p.topo, uv).first_bad_vertex {
        return Some([v, v]);
    }
    let edges = boundary_edges(&p.topo);
    let mut order: Vec<usize> = (0..edges.len()).collect();
    let lo = |e: [u32; 2]| uv[e[0] as usize][0].min(uv[e[1] as usize][0]);
    let hi = |e: [u32; 2]| uv[e[0] as usize][0].max(uv[e[1] as usize][0]);
    order.sort_by(|&i, &j| lo(edges[i]).total_cmp(&lo(edges[j])));
    let o = |a: u32, b: u32, c: u32| orient(uv, &[a, b, c]);
    let mut active: Vec<usize> = Vec::new();
    for &i in &order {
        let e = edges[i];
        active.retain(|&j| hi(edges[j]) >= lo(e));
        for &j in &active {
            let f = edges[j];
            if e.iter().any(|v| f.contains(v)) {
                continue;
            }
            let (o1, o2) = (o(e[0], e[1], f[0]), o(e[0], e[1], f[1]));
            let (o3, o4) = (o(f[0], f[1], e[0]), o(f[0], f[1], e[1]));
            if o1 * o2 <= 0.0 && o3 * o4 <= 0.0 {
                let ylo = |g: [u32; 2]| uv[g[0] as usize][1].min(uv[g[1] as usize][1]);
                let yhi = |g: [u32; 2]| uv[g[0] as usize][1].max(uv[g[1] as usize][1]);
                if ylo(e) <= yhi(f) && ylo(f) <= yhi(e) {
                    return Some([e[0], f[0]]);
                }
            }
        }
        active.push(i);
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stretched_chart_is_split_at_its_crease_not_across_its_middle() {
        // A 16 × 4 grid of unit squares, flat for x ≤ 4 and rising at 45° beyond: the crease is
        // at x = 4, a quarter of the way along, where a split by distance alone would not go.
        let (w, h) = (16u32, 4u32);
        let mut pos = Vec::new();
        for j in 0..=h {
            for i in 0..=w {
                let x = i as f64;
                pos.push([
                    x.min(4.0) + (x - 4.0).max(0.0) / 2f64.sqrt(),
                    j as f64,
                    (x - 4.0).max(0.0) / 2f64.sqrt(),
                ]);
            }
        }
        let mut tris = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let v = j * (w + 1) + i;
                tris.push([v, v + 1, v + w + 2]);
                tris.push([v, v + w + 2, v + w + 1]);
            }
        }
        let mesh = Mesh::from_triangles(pos, tris.clone()).unwrap();
        let topo = Topology::new(&mesh);
        let label = bisect_normals(&mesh, &topo);
        // Side of each triangle by its first vertex's column (triangles never straddle x = 4).
        let side: Vec<u32> = tris
            .iter()
            .map(|t| ((t[0] % (w + 1)) >= 4) as u32)
            .collect();
        let same = label.iter().zip(&side).filter(|(a, b)| a == b).count();
        assert!(
            same == tris.len() || same == 0,
            "{same} of {} on the crease's sides",
            tris.len()
        );
        // The distance split does not find it.
        let far = bisect(&mesh, &topo, None);
        let same = far.iter().zip(&side).filter(|(a, b)| a == b).count();
        assert!(same != tris.len() && same != 0);
    }

    #[test]
    fn a_large_chart_with_a_long_leg_is_split_into_equal_connected_halves() {
        // A 40 × 40 block of unit squares with a 2 × 300 strip off one side: 4400 triangles.
        // Split at a fault at the strip's tip, breadth-first halves would peel the tip alone,
        // and from far-apart seeds they would give the strip most of one half.
        let mut pos = Vec::new();
        let mut tris = Vec::new();
        // A unit square at corner (x, y), two triangles.
        let mut square = |x: f64, y: f64, pos: &mut Vec<[f64; 3]>| {
            let v = pos.len() as u32;
            pos.extend([
                [x, y, 0.0],
                [x + 1.0, y, 0.0],
                [x + 1.0, y + 1.0, 0.0],
                [x, y + 1.0, 0.0],
            ]);
            tris.push([v, v + 1, v + 2]);
            tris.push([v, v + 2, v + 3]);
        };
        for j in 0..40 {
            for i in 0..40 {
                square(i as f64, j as f64, &mut pos);
            }
        }
        for j in 0..300 {
            for i in 0..2 {
                square(19.0 + i as f64, 40.0 + j as f64, &mut pos);
            }
        }
        // Weld the quads' corners.
        let mut id = std::collections::HashMap::new();
        let mut welded = Vec::new();
        let remap: Vec<u32> = pos
            .iter()
            .map(|p| {
                let key = (p[0] as i64, p[1] as i64);
                *id.entry(key).or_insert_with(|| {
                    welded.push(*p);
                    welded.len() as u32 - 1
                })
            })
            .collect();
        let tris: Vec<[u32; 3]> = tris.iter().map(|t| t.map(|v| remap[v as usize])).collect();
        let tip = id[&(20, 339)];
        let mesh = Mesh::from_triangles(welded, tris).unwrap();
        let topo = Topology::new(&mesh);
        assert_eq!(topo.components.len(), 1);
        let label = bisect(&mesh, &topo, Some([tip, tip]));
        let ones = label.iter().filter(|&&l| l == 1).count();
        let nt = label.len();
        assert_eq!(nt, 4400);
        assert!(ones.abs_diff(nt - ones) <= 1, "{ones} of {nt}");
        // Each half is connected across edges.
        for side in 0..2 {
            let start = (0..nt).find(|&t| label[t] == side).unwrap();
            let mut seen = vec![false; nt];
            let mut stack = vec![start];
            seen[start] = true;
            let mut n = 0;
            while let Some(t) = stack.pop() {
                n += 1;
                for u in across(&topo, t) {
                    if label[u] == side && !seen[u] {
                        seen[u] = true;
                        stack.push(u);
                    }
                }
            }
            assert_eq!(n, label.iter().filter(|&&l| l == side).count());
        }
    }
}
