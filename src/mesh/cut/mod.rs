//! Cutting a mesh to topological disks, one per connected component, for parameterization.
//!
//! Imports nothing above `mesh::` (`error`, the mesh types, `topology`, `validate`); its children
//! do not import this file.
//!
//! Cuts are made per piece: triangles joined across twinned edges, each vertex split into its
//! fans. A piece of genus `g = (2 − χ − b)/2` with `b` boundary loops is cut along a short cut
//! graph `G`:
//!
//! - a disk (`g = 0`, `b = 1`) is left as it is;
//! - a closed genus-0 piece along a shortest path (Dijkstra) between two far-apart vertices:
//!   `u` farthest from an arbitrary vertex, `w` farthest from `u` (two edges at least);
//! - otherwise the greedy system of loops (Erickson and Whittlesey 2005), every boundary loop
//!   contracted to a point: a shortest-path forest `T` from the boundary loops (closed: from the
//!   vertex nearest the centroid); bridges, the edges `uv` joining two loops' trees, taken by
//!   increasing `d(u) + |uv| + d(v)` while they join new trees (Kruskal); a maximum dual spanning
//!   tree over the other edges, weighted by the same `d(u) + |uv| + d(v)`; the `2g` edges left
//!   over each close the shortest loop through its tree. `G` is the boundary, the bridges and
//!   leftover edges and their paths in `T`, dangling edges pruned (Eppstein 2003). For `g ≥ 2`
//!   the complement of a maximum dual spanning tree by edge length, pruned (Gu et al.'s initial
//!   cut), competes, and the shorter straightened cut is kept.
//!
//! Straightening (Gu, Gortler and Hoppe 2002): each branch `B` of `G` (a path between nodes of
//! degree ≠ 2; boundary edges stay) is replaced by the shortest path `P` that keeps the cut a
//! disk, when shorter. `S∖G` is a disk whose boundary runs `B`, `X`, `B` reversed, `Y`; without
//! `B` it is an annulus bounded by `X` and `Y`, and a path through it (over `B`'s own vertices
//! or off `G`) keeps `V − E` of the graph and leaves a disk exactly when it joins `X` to `Y`.
//! So Dijkstra leaves the start from its wedges on `Y` and enters the end from its wedges on
//! `X`; an end on a boundary loop may slide along it, and a branch from a node back to itself is
//! one such path. Longest branches first, up to 8 passes, at most 64 search steps per triangle.
//!
//! Polygon diagonals are never cut. Each piece's result is checked as `Topology` sees it (one
//! boundary loop, `V − E + F = 1`); a piece that fails falls back to the spanning-tree cut
//! ([`CutMethod::Spanning`]: the tree complement on the input's vertices; genus 0 along the
//! longest path of that tree).
//!
//! Seams are duplicated in UV vertices only: the output keeps the input's triangles, with
//! vertex `v` keeping index `v` for its first wedge and the other wedges appended (`xref`).
//!
//! This file holds the entry points and the per-piece driver; `surface` holds the surface the
//! cut is made on, `work` the cut graph being built, `graph` its initial cut graph (system of
//! loops, shortest path, tree complement), `straighten` the straightening, `wedges` the cut
//! vertices and the disk check, `spanning` the spanning-tree cut.

mod graph;
mod spanning;
mod straighten;
mod surface;
mod wedges;
mod work;

use crate::error::Result;
use crate::mesh::topology::NONE;
use crate::mesh::{Mesh, Topology};
use spanning::tree_complement;
use surface::{Kind, Surface};
use wedges::{disks, wedges};
use work::Work;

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
    cut_to_disk_with(mesh, topo, CutMethod::Short)
}

/// Which cut graph [`cut_to_disk_with`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CutMethod {
    /// Shortened and straightened (module docs).
    Short,
    /// The complement of a maximum dual spanning tree by edge length, pruned (genus 0: the
    /// longest path of that tree): cheaper, longer seams.
    Spanning,
}

/// [`cut_to_disk`] with the given cut graph.
pub fn cut_to_disk_with(mesh: &Mesh, topo: &Topology, method: CutMethod) -> Result<Cut> {
    if let Some(e) = crate::mesh::validate::non_manifold_edge(mesh, topo) {
        return Err(e.into());
    }
    if method == CutMethod::Spanning {
        let seam = tree_complement(mesh, topo);
        let (triangles, xref) = wedges(topo, &seam);
        return Ok(Cut {
            seams: seam_list(topo, &seam),
            triangles,
            xref,
        });
    }
    let nt = topo.triangles.len();
    let s = Surface::new(mesh, topo);
    let mut w = Work::new(&s);
    let cut: Vec<bool> = (0..s.np).map(|p| w.cut_piece(&s, p)).collect();
    let mut seam: Vec<bool> = (0..3 * nt)
        .map(|h| topo.twin[h] != NONE && w.in_g[s.edge_of[h] as usize])
        .collect();
    drop(w);
    let (mut triangles, mut xref) = wedges(topo, &seam);
    let disk = disks(&s, topo, &seam, &triangles, xref.len());
    let ok: Vec<bool> = cut.iter().zip(&disk).map(|(&c, &d)| c && d).collect();
    if ok.iter().any(|&o| !o) {
        let spanning = tree_complement(mesh, topo);
        for (h, sm) in seam.iter_mut().enumerate() {
            if !ok[s.piece[h / 3] as usize] {
                *sm = spanning[h];
            }
        }
        (triangles, xref) = wedges(topo, &seam);
    }
    Ok(Cut {
        seams: seam_list(topo, &seam),
        triangles,
        xref,
    })
}

/// Cuts `topo`'s triangles open along the given interior edges (vertex pairs, either order),
/// each vertex split into one copy per wedge between cut edges, the first keeping its index.
/// Edges that are not interior edges of the mesh are ignored; the result is not checked to be
/// a disk.
pub fn cut_along(topo: &Topology, edges: &[[u32; 2]]) -> Cut {
    let mut keys: Vec<(u32, u32)> = edges
        .iter()
        .map(|e| (e[0].min(e[1]), e[0].max(e[1])))
        .collect();
    keys.sort_unstable();
    let seam: Vec<bool> = (0..3 * topo.triangles.len())
        .map(|h| {
            let (a, b) = (topo.from(h), topo.to(h));
            topo.twin[h] != NONE && keys.binary_search(&(a.min(b), a.max(b))).is_ok()
        })
        .collect();
    let (triangles, xref) = wedges(topo, &seam);
    Cut {
        seams: seam_list(topo, &seam),
        triangles,
        xref,
    }
}

/// The shortest edge path (Dijkstra, Euclidean edge lengths) from `from` to `to` that enters no
/// vertex with `blocked[v]` (the ends excepted) and walks no half-edge `h` with `closed[h]`
/// (e.g. polygon diagonals, which a per-corner UV output cannot cut), as its vertices in order;
/// `None` when there is none.
pub fn shortest_path(
    positions: &[[f64; 3]],
    topo: &Topology,
    from: u32,
    to: u32,
    blocked: &[bool],
    closed: &[bool],
) -> Option<Vec<u32>> {
    let (dist, prev) = dijkstra(positions, topo, &[from], Some((to, blocked, closed)));
    if !dist[to as usize].is_finite() {
        return None;
    }
    let mut path = vec![to];
    while *path.last()? != from {
        path.push(prev[*path.last()? as usize]);
    }
    path.reverse();
    Some(path)
}

/// [`shortest_path`] from the nearest of several sources (no vertex blocked), as its vertices
/// from that source to `to`.
pub fn shortest_path_from(
    positions: &[[f64; 3]],
    topo: &Topology,
    sources: &[u32],
    to: u32,
    closed: &[bool],
) -> Option<Vec<u32>> {
    let open = vec![false; topo.num_vertices];
    let (dist, prev) = dijkstra(positions, topo, sources, Some((to, &open, closed)));
    if !dist[to as usize].is_finite() {
        return None;
    }
    let mut path = vec![to];
    // Only the sources have no predecessor.
    while prev[*path.last()? as usize] != NONE {
        path.push(prev[*path.last()? as usize]);
    }
    path.reverse();
    Some(path)
}

/// Distances along edges from the nearest of `sources` (Dijkstra, Euclidean edge lengths).
pub fn edge_distances(positions: &[[f64; 3]], topo: &Topology, sources: &[u32]) -> Vec<f64> {
    dijkstra(positions, topo, sources, None).0
}

/// Dijkstra from `sources` over the edges of `topo`'s triangles: distances and predecessors.
/// With `target = Some((to, blocked, closed))` it stops at `to`, never enters another blocked
/// vertex and never walks a closed half-edge (nor its twin).
fn dijkstra(
    positions: &[[f64; 3]],
    topo: &Topology,
    sources: &[u32],
    target: Option<(u32, &[bool], &[bool])>,
) -> (Vec<f64>, Vec<u32>) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = topo.num_vertices;
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for h in 0..3 * topo.triangles.len() {
        if target.is_some_and(|(_, _, closed)| closed[h]) {
            continue;
        }
        let (a, b) = (topo.from(h), topo.to(h));
        adj[a as usize].push(b);
        adj[b as usize].push(a);
    }
    let mut dist = vec![f64::INFINITY; n];
    let mut prev = vec![NONE; n];
    let mut heap = BinaryHeap::new();
    for &s in sources {
        dist[s as usize] = 0.0;
        heap.push((Reverse(OrdF64(0.0)), s));
    }
    while let Some((Reverse(OrdF64(d)), v)) = heap.pop() {
        if d > dist[v as usize] {
            continue;
        }
        if target.is_some_and(|(to, _, _)| to == v) {
            break;
        }
        for &w in &adj[v as usize] {
            if target.is_some_and(|(to, blocked, _)| w != to && blocked[w as usize]) {
                continue;
            }
            let (p, q) = (positions[v as usize], positions[w as usize]);
            let l = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if d + l < dist[w as usize] {
                dist[w as usize] = d + l;
                prev[w as usize] = v;
                heap.push((Reverse(OrdF64(d + l)), w));
            }
        }
    }
    (dist, prev)
}

/// A finite `f64` with a total order, for the heaps above.
#[derive(Debug, Clone, Copy)]
struct OrdF64(f64);
impl PartialEq for OrdF64 {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}
impl Eq for OrdF64 {}
impl PartialOrd for OrdF64 {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for OrdF64 {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The cut interior edges as sorted input vertex pairs.
fn seam_list(topo: &Topology, seam: &[bool]) -> Vec<[u32; 2]> {
    let mut seams: Vec<[u32; 2]> = (0..seam.len())
        .filter(|&h| seam[h] && (h as u32) < topo.twin[h])
        .map(|h| {
            let (a, b) = (topo.from(h), topo.to(h));
            [a.min(b), a.max(b)]
        })
        .collect();
    seams.sort_unstable();
    seams
}

impl Work {
    /// Cuts piece `p`; false when its cut graph could not be built.
    fn cut_piece(&mut self, s: &Surface, p: usize) -> bool {
        if s.broken[p] {
            return false;
        }
        let (v, e, f, b) = (
            s.piece_sv.row(p).len() as i64,
            s.piece_edges.row(p).len() as i64,
            s.piece_tris.row(p).len() as i64,
            s.piece_loops.row(p).len() as i64,
        );
        let twice_genus = 2 - (v - e + f) - b;
        if twice_genus < 0 || twice_genus % 2 != 0 {
            return false;
        }
        for &e in s.piece_edges.row(p) {
            if s.kind[e as usize] == Kind::Open {
                self.add(s, e);
            }
        }
        match (twice_genus, b) {
            (0, 1) => true,
            (0, 0) => self.sphere(s, p),
            _ => {
                let ok = self.loops(s, p, twice_genus as usize);
                if ok {
                    self.straighten(s, p);
                }
                if twice_genus < 4 {
                    return ok;
                }
                // Loops through one root grow long on many handles: the straightened complement
                // of a dual spanning tree by edge length (Gu et al.'s initial cut) competes, and
                // the shorter cut is kept.
                let first = self.interior_cut(s, p);
                for &e in &first {
                    self.remove(s, e);
                }
                self.complement(s, p);
                self.straighten(s, p);
                let second = self.interior_cut(s, p);
                let length = |c: &[u32]| c.iter().map(|&e| s.len[e as usize]).sum::<f64>();
                if ok && length(&first) <= length(&second) {
                    for &e in &second {
                        self.remove(s, e);
                    }
                    for &e in &first {
                        self.add(s, e);
                    }
                }
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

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
        assert_eq!(t.components.len(), topo.components.len());
    }

    fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    }

    fn seam_length(mesh: &Mesh, seams: &[[u32; 2]]) -> f64 {
        seams
            .iter()
            .map(|&[a, b]| dist(mesh.positions[a as usize], mesh.positions[b as usize]))
            .sum()
    }

    /// Seam length of the spanning-tree cut (also the fallback of the short cut).
    fn spanning_length(mesh: &Mesh) -> f64 {
        let cut = cut_to_disk_with(mesh, &Topology::new(mesh), CutMethod::Spanning).unwrap();
        seam_length(mesh, &cut.seams)
    }

    /// Faces of an `n` × `m` quad grid over `id(i, j)`, as quads or split into triangles
    /// (along alternating diagonals when `alternate`).
    fn grid_faces(
        n: usize,
        m: usize,
        id: impl Fn(usize, usize) -> u32,
        quads: bool,
        alternate: bool,
    ) -> Vec<Vec<u32>> {
        let mut faces = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let q = [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)];
                if quads {
                    faces.push(q.to_vec());
                } else if !alternate || (i + j) % 2 == 0 {
                    faces.push(vec![q[0], q[1], q[2]]);
                    faces.push(vec![q[0], q[2], q[3]]);
                } else {
                    faces.push(vec![q[0], q[1], q[3]]);
                    faces.push(vec![q[1], q[2], q[3]]);
                }
            }
        }
        faces
    }

    /// No seam is a diagonal of an input polygon.
    fn assert_no_diagonal(mesh: &Mesh, cut: &Cut) {
        for &[a, b] in &cut.seams {
            let on_face_edge = (0..mesh.num_faces()).any(|f| {
                let c = mesh.face(f);
                (0..c.len()).any(|i| {
                    let (x, y) = (c[i], c[(i + 1) % c.len()]);
                    (x.min(y), x.max(y)) == (a, b)
                })
            });
            assert!(on_face_edge, "seam {a}-{b} is a polygon diagonal");
        }
    }

    /// Torus of `n` × `m` vertices (radii 2 and 1), as quads or split into triangles.
    fn torus_grid(n: usize, m: usize, quads: bool) -> Mesh {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let (u, v) = (i as f64 / n as f64 * TAU, j as f64 / m as f64 * TAU);
                let r = 2.0 + v.cos();
                pos.push([r * u.cos(), r * u.sin(), v.sin()]);
            }
        }
        let id = |i: usize, j: usize| ((i % n) * m + j % m) as u32;
        Mesh::from_polygons(pos, &grid_faces(n, m, id, quads, false)).unwrap()
    }

    fn torus(n: usize, m: usize) -> Mesh {
        torus_grid(n, m, false)
    }

    /// Open tube of `n` × `m` quads around and along the z axis, radius 1, height `h`, as
    /// quads or split into triangles.
    fn cylinder(n: usize, m: usize, h: f64, quads: bool) -> Mesh {
        let mut pos = Vec::new();
        for j in 0..=m {
            for i in 0..n {
                let u = i as f64 / n as f64 * TAU;
                pos.push([u.cos(), u.sin(), h * j as f64 / m as f64]);
            }
        }
        let id = |i: usize, j: usize| (j * n + i % n) as u32;
        Mesh::from_polygons(pos, &grid_faces(n, m, id, quads, true)).unwrap()
    }

    /// Octahedron, each face split into `k²` triangles, on the unit sphere.
    fn sphere(k: usize) -> Mesh {
        let corners = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        let (mut pos, mut tris): (Vec<[f64; 3]>, Vec<[u32; 3]>) = (Vec::new(), Vec::new());
        let mut index = std::collections::BTreeMap::new();
        let mut vertex = |p: [f64; 3], pos: &mut Vec<[f64; 3]>| {
            let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let q = p.map(|x| x / n);
            let key = q.map(|x| (x * 1e9).round() as i64);
            *index.entry(key).or_insert_with(|| {
                pos.push(q);
                (pos.len() - 1) as u32
            })
        };
        for pole in [1.0, -1.0] {
            for s in 0..4 {
                let (a, b, c) = (corners[s], corners[(s + 1) % 4], [0.0, 0.0, pole]);
                let (a, b) = if pole > 0.0 { (a, b) } else { (b, a) };
                let at = |i: usize, j: usize| {
                    // i steps from a towards b, j from a towards c.
                    let (x, y) = (i as f64 / k as f64, j as f64 / k as f64);
                    [0, 1, 2].map(|d| a[d] + x * (b[d] - a[d]) + y * (c[d] - a[d]))
                };
                for j in 0..k {
                    for i in 0..k - j {
                        let p = [at(i, j), at(i + 1, j), at(i, j + 1)].map(|p| vertex(p, &mut pos));
                        tris.push(p);
                        if i + j + 1 < k {
                            let q = [at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]
                                .map(|p| vertex(p, &mut pos));
                            tris.push(q);
                        }
                    }
                }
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

    /// A tube's two boundary loops are joined by one straight line along its axis: the seam is
    /// `m` axial edges of length `h / m`, the tube's height.
    #[test]
    fn tube_is_cut_along_its_axis() {
        for (n, m, h, quads) in [
            (24, 10, 3.0, true),
            (16, 12, 5.0, false),
            (40, 3, 0.5, false),
        ] {
            let tube = cylinder(n, m, h, quads);
            let topo = Topology::new(&tube);
            assert_eq!(topo.boundary_loops.len(), 2);
            let c = cut_to_disk(&tube, &topo).unwrap();
            assert_disks(&tube, &c);
            assert_no_diagonal(&tube, &c);
            let len = seam_length(&tube, &c.seams);
            let spanning = spanning_length(&tube);
            eprintln!(
                "tube {n}×{m} quads={quads}: seam {len:.4} (height {h}), spanning-tree cut {spanning:.4}"
            );
            assert_eq!(c.seams.len(), m);
            assert!((len - h).abs() < 1e-9, "{len}");
            for &[a, b] in &c.seams {
                assert_eq!(a as usize % n, b as usize % n, "seam {a}-{b} is not axial");
            }
        }
    }

    /// A torus is cut along one meridian and one longitude circle, no longer than the grid's
    /// own meridian plus its inner (shortest) longitude, and shorter than the spanning-tree cut.
    #[test]
    fn torus_cut_is_one_meridian_and_one_longitude() {
        for (n, m, quads) in [
            (24, 12, false),
            (32, 16, true),
            (9, 6, false),
            (7, 20, true),
        ] {
            let t = torus_grid(n, m, quads);
            let c = cut_to_disk(&t, &Topology::new(&t)).unwrap();
            assert_disks(&t, &c);
            assert_no_diagonal(&t, &c);
            let p = |i: usize, j: usize| t.positions[(i % n) * m + j % m];
            let meridian: f64 = (0..m).map(|j| dist(p(0, j), p(0, j + 1))).sum();
            let inner: f64 = (0..n).map(|i| dist(p(i, m / 2), p(i + 1, m / 2))).sum();
            let outer: f64 = (0..n).map(|i| dist(p(i, 0), p(i + 1, 0))).sum();
            let len = seam_length(&t, &c.seams);
            let spanning = spanning_length(&t);
            eprintln!(
                "torus {n}×{m} quads={quads}: seam {len:.4}, meridian + inner longitude {:.4} \
                 (outer {outer:.4}), spanning-tree cut {spanning:.4}",
                meridian + inner
            );
            assert!(len <= (meridian + inner) * (1.0 + 1e-9), "{len}");
            assert!(len <= spanning * (1.0 + 1e-9), "{len} vs {spanning}");
            if n >= 24 {
                assert!(len < 0.9 * spanning, "{len} vs {spanning}");
            }
        }
    }

    /// A closed genus-0 mesh is cut along one short path and stays one disk.
    #[test]
    fn sphere_is_cut_along_a_short_path() {
        for k in [1, 2, 6] {
            let s = sphere(k);
            let topo = Topology::new(&s);
            assert_eq!(topo.components.len(), 1);
            assert_eq!(topo.components[0].euler, 2);
            let c = cut_to_disk(&s, &topo).unwrap();
            assert_disks(&s, &c);
            let len = seam_length(&s, &c.seams);
            eprintln!(
                "octahedron k={k}: seam {len:.4} ({} edges), spanning-tree cut {:.4}",
                c.seams.len(),
                spanning_length(&s)
            );
            assert!(c.seams.len() >= 2);
            // At most half a great circle, as long as a far pair's path along edges may be.
            assert!(len <= PI * 1.25, "{len}");
        }
    }

    /// Straightening alone, from the (wiggly) spanning-tree cut: shorter, and still a disk.
    #[test]
    fn straightening_shortens_the_spanning_tree_cut() {
        let t = torus(24, 12);
        let topo = Topology::new(&t);
        let s = Surface::new(&t, &topo);
        let mut w = Work::new(&s);
        let spanning = tree_complement(&t, &topo);
        for h in 0..spanning.len() {
            if spanning[h] || topo.twin[h] == NONE {
                w.add(&s, s.edge_of[h]);
            }
        }
        let length = |w: &Work| -> f64 {
            (0..w.in_g.len())
                .filter(|&e| w.in_g[e] && s.kind[e] != Kind::Open)
                .map(|e| s.len[e])
                .sum()
        };
        let before = length(&w);
        w.straighten(&s, 0);
        let after = length(&w);
        eprintln!("straightening the spanning-tree torus cut: {before:.4} -> {after:.4}");
        assert!(after < 0.9 * before, "{before} -> {after}");
        let seam: Vec<bool> = (0..3 * topo.triangles.len())
            .map(|h| topo.twin[h] != NONE && w.in_g[s.edge_of[h] as usize])
            .collect();
        let (triangles, xref) = wedges(&topo, &seam);
        assert_eq!(disks(&s, &topo, &seam, &triangles, xref.len()), vec![true]);
        let cut = Cut {
            triangles,
            xref,
            seams: Vec::new(),
        };
        assert_disks(&t, &cut);
    }

    /// The spanning-tree cut also leaves disks, with seams at least as long as the short cut's.
    #[test]
    fn spanning_cut_leaves_disks_too() {
        for m in [
            torus_grid(24, 12, false),
            cylinder(16, 12, 5.0, false),
            sphere(2),
        ] {
            let topo = Topology::new(&m);
            let long = cut_to_disk_with(&m, &topo, CutMethod::Spanning).unwrap();
            assert_disks(&m, &long);
            let short = cut_to_disk(&m, &topo).unwrap();
            assert!(seam_length(&m, &short.seams) <= seam_length(&m, &long.seams) * (1.0 + 1e-9));
        }
    }

    /// Two tori sharing a vertex, and a tube with a handle: each piece one disk.
    #[test]
    fn several_pieces_and_boundaries_with_genus() {
        let a = torus(10, 6);
        let mut pos = a.positions.clone();
        let mut tris = a.triangles.clone();
        let off = pos.len() as u32;
        pos.extend(a.positions.iter().map(|p| [p[0] + 10.0, p[1], p[2]]));
        tris.extend(a.triangles.iter().map(|t| t.map(|v| v + off)));
        let two = Mesh::from_triangles(pos, tris).unwrap();
        let c = cut_to_disk(&two, &Topology::new(&two)).unwrap();
        assert_disks(&two, &c);

        // A torus with two holes (two quads removed far apart).
        let t = torus_grid(16, 8, true);
        let faces: Vec<Vec<u32>> = (0..t.num_faces())
            .filter(|&f| f != 3 && f != 70)
            .map(|f| t.face(f).to_vec())
            .collect();
        let holed = Mesh::from_polygons(t.positions.clone(), &faces).unwrap();
        let topo = Topology::new(&holed);
        assert_eq!(topo.boundary_loops.len(), 2);
        let c = cut_to_disk(&holed, &topo).unwrap();
        assert_disks(&holed, &c);
        assert_no_diagonal(&holed, &c);
        eprintln!(
            "torus with two holes: seam {:.4}, spanning-tree cut {:.4}",
            seam_length(&holed, &c.seams),
            spanning_length(&holed)
        );
        // Deterministic.
        assert_eq!(c, cut_to_disk(&holed, &topo).unwrap());
    }
}
