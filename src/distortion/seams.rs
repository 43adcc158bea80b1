//! Seam check of a cut map: across every seam the two sides' UVs should differ by one rigid
//! motion per seam segment (a seamless map: Aigerman and Lipman 2015; Bommes, Zimmer and
//! Kobbelt 2009 for the rotations by multiples of π/2).
//!
//! Imports `mesh::topology` only.
//!
//! A seam edge is an interior edge of the position mesh whose two triangles give its ends
//! different UVs. Seam edges are chained into segments between nodes: vertices where the seam
//! does not simply pass through (branch points, seam ends) and cones, the vertices whose UV
//! angles sum to other than 2π (by more than [`CONE_TOL`]), where the transition may change. Each segment is walked from one end;
//! its left triangles' UVs `x` and right triangles' UVs `x′` give the rotation
//! `θ = arg Σ_e (Δx′_e · conj Δx_e)` over its edges' vectors and the translation
//! `t = mean(x′ − R(θ) x)` over its vertices; the mismatch is `max |x′ − R(θ) x − t|`.

use crate::mesh::Topology;
use crate::mesh::topology::NONE;

/// A vertex is a cone where its UV angles (signed, over all its corners) sum to other than 2π
/// by more than this (radians).
pub const CONE_TOL: f64 = 1e-6;

/// The seams of a map with per-corner UVs.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeamCheck {
    /// Seam edges and the segments they form.
    pub edges: usize,
    pub segments: usize,
    /// The largest mismatch of any segment, relative to the UV bounding-box diagonal.
    pub max_mismatch: f64,
    /// Each segment's rotation (radians, in `(−π, π]`), its edges and its relative mismatch.
    pub rotations: Vec<SeamSegment>,
    /// The cones on the seams (interior vertices only): vertex and UV angle sum.
    pub cones: Vec<(u32, f64)>,
}

#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SeamSegment {
    pub rotation: f64,
    pub edges: usize,
    pub mismatch: f64,
}

/// The seam check of `corner_uv[t][k]`, the UV of corner `k` of triangle `t` of `topo`.
pub fn seam_check(topo: &Topology, corner_uv: &[[[f64; 2]; 3]]) -> SeamCheck {
    let nh = topo.twin.len();
    let uv_at = |h: usize, from_end: bool| {
        let (t, k) = (h / 3, h % 3);
        corner_uv[t][if from_end { (k + 1) % 3 } else { k }]
    };
    // Seam half-edges (both directions), and each vertex's seam degree.
    let seam: Vec<bool> = (0..nh)
        .map(|h| {
            let g = topo.twin[h];
            g != NONE
                && (uv_at(h, false) != uv_at(g as usize, true)
                    || uv_at(h, true) != uv_at(g as usize, false))
        })
        .collect();
    let mut angle = vec![0.0f64; topo.num_vertices];
    for (t, tri) in topo.triangles.iter().enumerate() {
        for k in 0..3 {
            let (o, a, b) = (
                corner_uv[t][k],
                corner_uv[t][(k + 1) % 3],
                corner_uv[t][(k + 2) % 3],
            );
            let (u, v) = ([a[0] - o[0], a[1] - o[1]], [b[0] - o[0], b[1] - o[1]]);
            angle[tri[k] as usize] += (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1]);
        }
    }
    let mut degree = vec![0u32; topo.num_vertices];
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); topo.num_vertices];
    for h in (0..nh).filter(|&h| seam[h]) {
        degree[topo.from(h) as usize] += 1;
        out[topo.from(h) as usize].push(h);
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for x in corner_uv.iter().flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let scale = if diag > 0.0 && diag.is_finite() {
        diag
    } else {
        1.0
    };
    let mut check = SeamCheck::default();
    let mut node: Vec<bool> = degree.iter().map(|&d| d != 2).collect();
    for v in 0..topo.num_vertices {
        if degree[v] > 0
            && !topo.on_boundary[v]
            && (angle[v] - std::f64::consts::TAU).abs() > CONE_TOL
        {
            check.cones.push((v as u32, angle[v]));
            node[v] = true;
        }
    }
    let mut done = vec![false; nh];
    // Segments start at a node (seam degree ≠ 2); closed seam loops start anywhere.
    let starts: Vec<usize> = (0..nh)
        .filter(|&h| seam[h] && node[topo.from(h) as usize])
        .chain((0..nh).filter(|&h| seam[h]))
        .collect();
    for h0 in starts {
        if done[h0] {
            continue;
        }
        let mut chain = Vec::new();
        let mut h = h0;
        loop {
            done[h] = true;
            done[topo.twin[h] as usize] = true;
            chain.push(h);
            let v = topo.to(h) as usize;
            if node[v] {
                break;
            }
            let back = topo.from(h);
            match out[v]
                .iter()
                .copied()
                .find(|&n| topo.to(n) != back && !done[n])
            {
                Some(n) => h = n,
                None => break,
            }
        }
        // Left side: the chain's own half-edges; right side: their twins, reversed.
        let pairs: Vec<([f64; 2], [f64; 2])> = chain
            .iter()
            .flat_map(|&h| {
                let g = topo.twin[h] as usize;
                [
                    (uv_at(h, false), uv_at(g, true)),
                    (uv_at(h, true), uv_at(g, false)),
                ]
            })
            .collect();
        let (mut re, mut im) = (0.0, 0.0);
        for &h in &chain {
            let g = topo.twin[h] as usize;
            let (a, b) = (uv_at(h, false), uv_at(h, true));
            let (a2, b2) = (uv_at(g, true), uv_at(g, false));
            let d = [b[0] - a[0], b[1] - a[1]];
            let d2 = [b2[0] - a2[0], b2[1] - a2[1]];
            re += d2[0] * d[0] + d2[1] * d[1];
            im += d2[1] * d[0] - d2[0] * d[1];
        }
        let theta = im.atan2(re);
        let (s, c) = theta.sin_cos();
        let r = |x: [f64; 2]| [c * x[0] - s * x[1], s * x[0] + c * x[1]];
        let np = pairs.len() as f64;
        let t = pairs.iter().fold([0.0, 0.0], |acc, &(x, x2)| {
            let rx = r(x);
            [acc[0] + (x2[0] - rx[0]) / np, acc[1] + (x2[1] - rx[1]) / np]
        });
        let mismatch = pairs
            .iter()
            .map(|&(x, x2)| {
                let rx = r(x);
                (x2[0] - rx[0] - t[0]).hypot(x2[1] - rx[1] - t[1])
            })
            .fold(0.0, f64::max)
            / scale;
        check.edges += chain.len();
        check.segments += 1;
        check.max_mismatch = check.max_mismatch.max(mismatch);
        check.rotations.push(SeamSegment {
            rotation: theta,
            edges: chain.len(),
            mismatch,
        });
    }
    check
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;

    /// A 3×3-vertex grid whose middle column of edges is a seam: the right half's UVs are the
    /// left half's turned by `theta` about a point and moved, then nudged by `eps` at one
    /// corner.
    fn grid(theta: f64, eps: f64) -> (Topology, Vec<[[f64; 2]; 3]>) {
        let pos: Vec<[f64; 3]> = (0..9)
            .map(|i| [(i % 3) as f64, (i / 3) as f64, 0.0])
            .collect();
        let mut tris = Vec::new();
        for y in 0..2u32 {
            for x in 0..2u32 {
                let v = 3 * y + x;
                tris.push([v, v + 1, v + 4]);
                tris.push([v, v + 4, v + 3]);
            }
        }
        let mesh = Mesh::from_triangles(pos.clone(), tris.clone()).unwrap();
        let topo = Topology::new(&mesh);
        let (s, c) = theta.sin_cos();
        let corner = tris
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let right = t % 4 >= 2;
                tri.map(|v| {
                    let p = pos[v as usize];
                    if right {
                        // The right half's copy of the seam column x = 1 moves rigidly.
                        let q = [p[0] - 1.0, p[1]];
                        let mut u = [c * q[0] - s * q[1] + 5.0, s * q[0] + c * q[1] - 2.0];
                        if v == 7 {
                            u[0] += eps;
                        }
                        u
                    } else {
                        [p[0] - 1.0, p[1]]
                    }
                })
            })
            .collect();
        (topo, corner)
    }

    #[test]
    fn finds_the_rotation_and_the_mismatch() {
        let (topo, corner) = grid(std::f64::consts::FRAC_PI_2, 0.0);
        let c = seam_check(&topo, &corner);
        assert_eq!((c.edges, c.segments, c.cones.len()), (2, 1, 0));
        assert!(c.max_mismatch < 1e-15, "{c:?}");
        // The right side is the left side turned by +π/2 or −π/2, depending on the walk.
        assert!((c.rotations[0].rotation.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        let (topo, corner) = grid(std::f64::consts::FRAC_PI_2, 1e-3);
        let c = seam_check(&topo, &corner);
        assert!(c.max_mismatch > 1e-4, "{c:?}");
    }

    #[test]
    fn a_map_without_seams_has_none() {
        let (topo, mut corner) = grid(0.0, 0.0);
        // Undo the right half's move: one UV per vertex.
        for (t, c) in corner.iter_mut().enumerate() {
            if t % 4 >= 2 {
                for x in c.iter_mut() {
                    *x = [x[0] - 5.0, x[1] + 2.0];
                }
            }
        }
        assert_eq!(seam_check(&topo, &corner), SeamCheck::default());
    }
}
