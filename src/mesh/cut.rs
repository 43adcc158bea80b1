//! Cutting a mesh to topological disks, one per connected component, for parameterization.
//!
//! The cut graph is the set of primal edges that a dual spanning tree does not cross, with its
//! tree parts pruned away (Eppstein 2003; Erickson and Whittlesey 2005): what remains are the
//! boundary loops and 2g generator loops joined into one graph, and cutting along its interior
//! edges leaves every component a disk. The dual tree is a maximum spanning tree by edge length
//! (Kruskal), so the cut runs along short edges; the diagonals of a triangulated polygon are
//! always in the tree, so seams follow input faces' edges. A closed genus-0 component has no
//! loop left after pruning; it is cut along the longest path of the unpruned tree.
//!
//! Seams are duplicated in UV vertices only: the output keeps the input's triangles, with
//! vertex `v` keeping index `v` for its first wedge and the other wedges appended (`xref`).

use crate::error::Result;
use crate::mesh::topology::{Dsu, NONE};
use crate::mesh::{Mesh, Topology};

/// A mesh cut to disks.
#[derive(Debug, Clone, PartialEq)]
pub struct Cut {
    /// The input's triangles over the cut's vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Input vertex of each cut vertex; `xref[v] = v` for the input's vertices.
    pub xref: Vec<u32>,
    /// The interior edges cut open, as input vertex pairs `[a, b]` with `a < b`, sorted.
    pub seams: Vec<[u32; 2]>,
}

impl Cut {
    /// Positions of the cut's vertices.
    pub fn positions(&self, mesh: &Mesh) -> Vec<[f64; 3]> {
        self.xref
            .iter()
            .map(|&v| mesh.positions[v as usize])
            .collect()
    }
}

/// Cuts every component of `mesh` to a disk. Non-manifold edges are a typed error; vertices
/// where several fans meet are split into one vertex per fan.
pub fn cut_to_disk(mesh: &Mesh, topo: &Topology) -> Result<Cut> {
    if let Some(e) = crate::mesh::validate::non_manifold_edge(mesh, topo) {
        return Err(e.into());
    }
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

    // Wedges: corners of a vertex joined across every interior edge that is not a seam.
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
    let mut seams: Vec<[u32; 2]> = (0..3 * nt)
        .filter(|&h| seam[h] && (h as u32) < topo.twin[h])
        .map(|h| {
            let (a, b) = (topo.from(h), topo.to(h));
            [a.min(b), a.max(b)]
        })
        .collect();
    seams.sort_unstable();
    Ok(Cut {
        triangles,
        xref,
        seams,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every component of the cut is a disk: one boundary loop, Euler characteristic 1.
    pub(crate) fn assert_disks(mesh: &Mesh, cut: &Cut) {
        let m = Mesh::from_triangles(cut.positions(mesh), cut.triangles.clone()).unwrap();
        let t = Topology::new(&m);
        for (i, c) in t.components.iter().enumerate() {
            assert_eq!(c.boundary_loops.len(), 1, "component {i}: {c:?}");
            assert_eq!(c.euler, 1, "component {i}: {c:?}");
        }
        // The same triangles, through xref.
        let topo = Topology::new(mesh);
        for (a, b) in cut.triangles.iter().zip(&topo.triangles) {
            assert_eq!(a.map(|v| cut.xref[v as usize]), *b);
        }
    }

    fn torus(n: usize, m: usize) -> Mesh {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let (u, v) = (
                    i as f64 / n as f64 * std::f64::consts::TAU,
                    j as f64 / m as f64 * std::f64::consts::TAU,
                );
                let r = 2.0 + v.cos();
                pos.push([r * u.cos(), r * u.sin(), v.sin()]);
            }
        }
        let id = |i: usize, j: usize| ((i % n) * m + j % m) as u32;
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..m {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        Mesh::from_triangles(pos, tris).unwrap()
    }

    #[test]
    fn tetrahedron_torus_and_disk() {
        let tet = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        )
        .unwrap();
        let c = cut_to_disk(&tet, &Topology::new(&tet)).unwrap();
        assert_disks(&tet, &c);
        assert!(!c.seams.is_empty());

        let t = torus(8, 6);
        let topo = Topology::new(&t);
        assert_eq!(topo.components[0].genus, 1.0);
        let c = cut_to_disk(&t, &topo).unwrap();
        assert_disks(&t, &c);

        // A disk is left as it is.
        let disk = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let c = cut_to_disk(&disk, &Topology::new(&disk)).unwrap();
        assert!(c.seams.is_empty());
        assert_eq!(c.xref, vec![0, 1, 2, 3]);
    }
}
