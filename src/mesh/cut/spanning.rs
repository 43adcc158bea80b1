//! The spanning-tree cut ([`super::CutMethod::Spanning`]): the edges a maximum dual spanning
//! tree by edge length does not cross, pruned. Imports nothing of `cut::`.

use crate::mesh::topology::{Dsu, NONE};
use crate::mesh::{Mesh, Topology};

/// The spanning-tree cut, also the fallback of the short cut: the edges a maximum dual spanning
/// tree by edge length does not cross, pruned; a closed genus-0 component along the longest
/// path of that tree.
/// Seam flags per half-edge.
pub(super) fn tree_complement(mesh: &Mesh, topo: &Topology) -> Vec<bool> {
    let tris = &topo.triangles;
    let nt = tris.len();
    let nv = topo.num_vertices;
    let len = |h: usize| {
        let (a, b) = (
            mesh.positions[topo.from(h) as usize],
            mesh.positions[topo.to(h) as usize],
        );
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };

    // Dual spanning forest: polygon diagonals first, then longest edges first (ties by index).
    let mut dual: Vec<(bool, f64, usize)> = (0..3 * nt)
        .filter(|&h| topo.twin[h] != NONE && (h as u32) < topo.twin[h])
        .map(|h| {
            let th = topo.twin[h] as usize;
            let same_face = mesh.tri_face.get(h / 3) == mesh.tri_face.get(th / 3);
            (same_face, len(h), h)
        })
        .collect();
    dual.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
    let mut faces = Dsu::new(nt);
    let mut crossed = vec![false; 3 * nt];
    for &(_, _, h) in &dual {
        let th = topo.twin[h] as usize;
        if faces.union((h / 3) as u32, (th / 3) as u32) {
            crossed[h] = true;
            crossed[th] = true;
        }
    }

    // The edges the tree does not cross (boundary ones included), as undirected edges.
    let edges: Vec<usize> = (0..3 * nt)
        .filter(|&h| {
            let th = topo.twin[h];
            th == NONE || ((h as u32) < th && !crossed[h])
        })
        .collect();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); nv];
    for (i, &h) in edges.iter().enumerate() {
        adj[topo.from(h) as usize].push(i as u32);
        adj[topo.to(h) as usize].push(i as u32);
    }
    // Prune leaves until none is left.
    let mut alive = vec![true; edges.len()];
    let mut degree: Vec<u32> = adj.iter().map(|a| a.len() as u32).collect();
    let mut stack: Vec<u32> = (0..nv as u32)
        .filter(|&v| degree[v as usize] == 1)
        .collect();
    while let Some(v) = stack.pop() {
        if degree[v as usize] != 1 {
            continue;
        }
        let Some(&e) = adj[v as usize].iter().find(|&&e| alive[e as usize]) else {
            continue;
        };
        alive[e as usize] = false;
        let h = edges[e as usize];
        for w in [topo.from(h), topo.to(h)] {
            degree[w as usize] -= 1;
            if degree[w as usize] == 1 {
                stack.push(w);
            }
        }
    }
    let mut seam = vec![false; 3 * nt];
    for (i, &h) in edges.iter().enumerate() {
        if alive[i] && topo.twin[h] != NONE {
            seam[h] = true;
            seam[topo.twin[h] as usize] = true;
        }
    }

    // Components with nothing left (closed, genus 0): cut along the longest path of their tree.
    let nc = topo.components.len();
    let mut has_cut = vec![false; nc];
    for (i, &h) in edges.iter().enumerate() {
        if alive[i] {
            has_cut[topo.tri_component[h / 3] as usize] = true;
        }
    }
    let (mut dist, mut via) = (vec![f64::NAN; nv], vec![u32::MAX; nv]);
    let mut visited: Vec<u32> = Vec::new();
    let mut first_tri = vec![usize::MAX; nc];
    for (t, &c) in topo.tri_component.iter().enumerate().rev() {
        first_tri[c as usize] = t;
    }
    for c in 0..nc {
        if has_cut[c] {
            continue;
        }
        let t0 = first_tri[c];
        if t0 == usize::MAX {
            continue;
        }
        // Farthest vertex along the tree from `from`; `via` keeps the edge each vertex was
        // reached by. Only the visited entries are reset, so many small closed components
        // cost their own size, not the mesh's.
        let mut far = |from: u32, dist: &mut Vec<f64>, via: &mut Vec<u32>| -> u32 {
            for &v in &visited {
                dist[v as usize] = f64::NAN;
                via[v as usize] = u32::MAX;
            }
            visited.clear();
            dist[from as usize] = 0.0;
            visited.push(from);
            let mut stack = vec![from];
            let mut best = from;
            while let Some(v) = stack.pop() {
                for &e in &adj[v as usize] {
                    let h = edges[e as usize];
                    let w = if topo.from(h) == v {
                        topo.to(h)
                    } else {
                        topo.from(h)
                    };
                    if dist[w as usize].is_nan() {
                        dist[w as usize] = dist[v as usize] + len(h);
                        via[w as usize] = e;
                        visited.push(w);
                        if dist[w as usize] > dist[best as usize] {
                            best = w;
                        }
                        stack.push(w);
                    }
                }
            }
            best
        };
        let u = far(tris[t0][0], &mut dist, &mut via);
        let w = far(u, &mut dist, &mut via);
        let mut v = w;
        while v != u && via[v as usize] != u32::MAX {
            let h = edges[via[v as usize] as usize];
            seam[h] = true;
            seam[topo.twin[h] as usize] = true;
            v = if topo.from(h) == v {
                topo.to(h)
            } else {
                topo.from(h)
            };
        }
    }
    seam
}
