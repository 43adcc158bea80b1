//! The cut's vertices (one per wedge of a vertex between seams) and the check that every
//! piece of the cut is a disk. Imports `super::surface` and
//! `mesh::topology` only.

use super::surface::{Surface, next};
use crate::mesh::Topology;
use crate::mesh::topology::{Dsu, NONE};

/// The cut's vertices: corners of a vertex joined across every interior edge that is not a seam,
/// the first wedge of `v` keeping index `v`. Returns the triangles and `xref`.
pub(super) fn wedges(topo: &Topology, seam: &[bool]) -> (Vec<[u32; 3]>, Vec<u32>) {
    let tris = &topo.triangles;
    let nt = tris.len();
    let nv = topo.num_vertices;
    let mut corners = Dsu::new(3 * nt);
    for h in 0..3 * nt {
        let th = topo.twin[h];
        if th == NONE || (h as u32) > th || seam[h] {
            continue;
        }
        let (t, k) = (h / 3, h % 3);
        let (t2, k2) = (th as usize / 3, th as usize % 3);
        corners.union((3 * t + k) as u32, (3 * t2 + (k2 + 1) % 3) as u32);
        corners.union((3 * t + (k + 1) % 3) as u32, (3 * t2 + k2) as u32);
    }
    let mut xref: Vec<u32> = (0..nv as u32).collect();
    let mut first_class = vec![u32::MAX; nv];
    let mut id_of = vec![u32::MAX; 3 * nt];
    let mut triangles = vec![[0u32; 3]; nt];
    for c in 0..3 * nt {
        let root = corners.find(c as u32) as usize;
        let v = tris[c / 3][c % 3];
        if id_of[root] == u32::MAX {
            id_of[root] = if first_class[v as usize] == u32::MAX {
                first_class[v as usize] = root as u32;
                v
            } else {
                xref.push(v);
                (xref.len() - 1) as u32
            };
        }
        triangles[c / 3][c % 3] = id_of[root];
    }
    (triangles, xref)
}

/// Is each piece of the cut a disk, as `Topology` would see the cut's triangles: every boundary
/// half-edge (open or seam) joins two different vertices no other boundary half-edge joins, each
/// vertex has one boundary half-edge out, they close one loop, and `V − E + F = 1`?
pub(super) fn disks(
    s: &Surface,
    topo: &Topology,
    seam: &[bool],
    tris: &[[u32; 3]],
    nv: usize,
) -> Vec<bool> {
    let np = s.np;
    let nt = tris.len();
    let mut chi = vec![0i64; np];
    let mut bad = vec![false; np];
    let mut seen = vec![false; nv];
    for (t, tri) in tris.iter().enumerate() {
        let p = s.piece[t] as usize;
        chi[p] += 1;
        for &v in tri {
            if !seen[v as usize] {
                seen[v as usize] = true;
                chi[p] += 1;
            }
        }
    }
    let at = |h: usize| tris[h / 3][h % 3];
    let boundary = |h: usize| topo.twin[h] == NONE || seam[h];
    let mut out = vec![NONE; nv];
    let mut keys = Vec::new();
    for h in 0..3 * nt {
        let p = s.piece[h / 3] as usize;
        if !boundary(h) {
            if (h as u32) < topo.twin[h] {
                chi[p] -= 1;
            }
            continue;
        }
        chi[p] -= 1;
        let (a, b) = (at(h), at(next(h)));
        if a == b || out[a as usize] != NONE {
            bad[p] = true;
        }
        out[a as usize] = h as u32;
        keys.push((a.min(b), a.max(b), p as u32));
    }
    keys.sort_unstable();
    for k in keys.windows(2) {
        if k[0].0 == k[1].0 && k[0].1 == k[1].1 {
            bad[k[0].2 as usize] = true;
        }
    }
    let mut loops = vec![0u32; np];
    let mut walked = vec![false; 3 * nt];
    for start in 0..3 * nt {
        if !boundary(start) || walked[start] {
            continue;
        }
        let p = s.piece[start / 3] as usize;
        loops[p] += 1;
        let mut h = start;
        loop {
            walked[h] = true;
            let n = out[at(next(h)) as usize];
            if n == NONE || s.piece[n as usize / 3] as usize != p {
                bad[p] = true;
                break;
            }
            if n as usize == start {
                break;
            }
            if walked[n as usize] {
                bad[p] = true;
                break;
            }
            h = n as usize;
        }
    }
    (0..np)
        .map(|p| !bad[p] && chi[p] == 1 && loops[p] == 1)
        .collect()
}
