//! Cutting a mesh to topological disks, one per connected component, for parameterization.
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
//! boundary loop, `V − E + F = 1`); a piece that fails falls back to the former cut (the tree
//! complement on the input's vertices; genus 0 along the longest path of that tree).
//!
//! Seams are duplicated in UV vertices only: the output keeps the input's triangles, with
//! vertex `v` keeping index `v` for its first wedge and the other wedges appended (`xref`).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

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
        let old = tree_complement(mesh, topo);
        for (h, sm) in seam.iter_mut().enumerate() {
            if !ok[s.piece[h / 3] as usize] {
                *sm = old[h];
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

/// What an edge may become: open (boundary or orientation flip: no twin), a polygon diagonal
/// (never cut), or free.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Open,
    Diagonal,
    Free,
}

/// Compressed rows: `off[i]..off[i + 1]` indexes `val`.
struct Rows {
    off: Vec<u32>,
    val: Vec<u32>,
}

impl Rows {
    /// Rows of `n` keys from `(key, value)` pairs, values kept in the order given.
    fn new(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Rows {
        let mut off = vec![0u32; n + 1];
        for (k, _) in pairs.clone() {
            off[k as usize + 1] += 1;
        }
        for i in 0..n {
            off[i + 1] += off[i];
        }
        let mut at: Vec<u32> = off[..n].to_vec();
        let mut val = vec![0u32; off[n] as usize];
        for (k, v) in pairs {
            val[at[k as usize] as usize] = v;
            at[k as usize] += 1;
        }
        Rows { off, val }
    }
    fn row(&self, i: usize) -> &[u32] {
        &self.val[self.off[i] as usize..self.off[i + 1] as usize]
    }
}

/// The surface the cut is made on: pieces, their vertices (fans), edges and boundary loops.
struct Surface<'a> {
    topo: &'a Topology,
    /// Surface vertex (fan) of each corner; corner `3t + k` starts half-edge `3t + k`.
    sv: Vec<u32>,
    /// Position of each surface vertex.
    pos: Vec<[f64; 3]>,
    /// Piece of each triangle.
    piece: Vec<u32>,
    np: usize,
    /// One half-edge of each edge (the smaller of a twin pair), and the edge of each half-edge.
    edge_h: Vec<u32>,
    edge_of: Vec<u32>,
    len: Vec<f64>,
    kind: Vec<Kind>,
    /// Edges at each surface vertex.
    adj: Rows,
    /// Boundary loop of each surface vertex, or `NONE`.
    loop_of: Vec<u32>,
    /// Surface vertices of each boundary loop, in order.
    loops: Rows,
    /// Surface vertices, edges, triangles and boundary loops of each piece.
    piece_sv: Rows,
    piece_edges: Rows,
    piece_tris: Rows,
    piece_loops: Rows,
    /// Pieces whose boundary is not a set of simple loops (left to the fallback).
    broken: Vec<bool>,
}

/// The half-edge after `h` in its triangle.
fn next(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 1) % 3
}

impl<'a> Surface<'a> {
    fn new(mesh: &Mesh, topo: &'a Topology) -> Surface<'a> {
        let tris = &topo.triangles;
        let nt = tris.len();
        let twin = &topo.twin;
        let mut fans = Dsu::new(3 * nt);
        let mut pieces = Dsu::new(nt);
        for h in 0..3 * nt {
            let th = twin[h];
            if th == NONE || (h as u32) > th {
                continue;
            }
            let th = th as usize;
            fans.union(h as u32, next(th) as u32);
            fans.union(next(h) as u32, th as u32);
            pieces.union((h / 3) as u32, (th / 3) as u32);
        }
        let vpos = |v: u32| mesh.positions.get(v as usize).copied().unwrap_or([0.0; 3]);
        let mut id = vec![NONE; 3 * nt];
        let mut sv = vec![0u32; 3 * nt];
        let mut pos = Vec::new();
        for c in 0..3 * nt {
            let r = fans.find(c as u32) as usize;
            if id[r] == NONE {
                id[r] = pos.len() as u32;
                pos.push(vpos(tris[c / 3][c % 3]));
            }
            sv[c] = id[r];
        }
        let nsv = pos.len();
        let mut pid = vec![NONE; nt];
        let mut piece = vec![0u32; nt];
        let mut np = 0;
        for t in 0..nt {
            let r = pieces.find(t as u32) as usize;
            if pid[r] == NONE {
                pid[r] = np;
                np += 1;
            }
            piece[t] = pid[r];
        }
        let np = np as usize;

        let mut edge_h = Vec::new();
        let mut edge_of = vec![NONE; 3 * nt];
        let (mut len, mut kind) = (Vec::new(), Vec::new());
        for h in 0..3 * nt {
            let th = twin[h];
            if th != NONE && (h as u32) > th {
                continue;
            }
            let e = edge_h.len() as u32;
            edge_h.push(h as u32);
            edge_of[h] = e;
            let (a, b) = (vpos(topo.from(h)), vpos(topo.to(h)));
            len.push(
                ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt(),
            );
            kind.push(if th == NONE {
                Kind::Open
            } else {
                edge_of[th as usize] = e;
                if mesh.tri_face.get(h / 3) == mesh.tri_face.get(th as usize / 3) {
                    Kind::Diagonal
                } else {
                    Kind::Free
                }
            });
        }
        let ends = |e: usize| {
            let h = edge_h[e] as usize;
            (sv[h], sv[next(h)])
        };
        let adj = Rows::new(
            nsv,
            (0..edge_h.len()).flat_map(|e| {
                let (a, b) = ends(e);
                std::iter::once((a, e as u32)).chain((b != a).then_some((b, e as u32)))
            }),
        );

        // Boundary loops: each open fan has one open half-edge out and one in.
        let mut broken = vec![false; np];
        let mut open_out = vec![NONE; nsv];
        for h in 0..3 * nt {
            if twin[h] == NONE {
                let a = sv[h] as usize;
                if open_out[a] != NONE {
                    broken[piece[h / 3] as usize] = true;
                }
                open_out[a] = h as u32;
            }
        }
        let mut loop_of = vec![NONE; nsv];
        let mut seen = vec![false; 3 * nt];
        let mut loop_pairs: Vec<(u32, u32)> = Vec::new();
        let mut nl = 0u32;
        for start in 0..3 * nt {
            if twin[start] != NONE || seen[start] {
                continue;
            }
            let mut h = start;
            loop {
                seen[h] = true;
                let a = sv[h];
                if loop_of[a as usize] != NONE {
                    broken[piece[h / 3] as usize] = true;
                }
                loop_of[a as usize] = nl;
                loop_pairs.push((nl, a));
                let n = open_out[sv[next(h)] as usize];
                if n == NONE {
                    broken[piece[h / 3] as usize] = true;
                    break;
                }
                if n as usize == start {
                    break;
                }
                if seen[n as usize] {
                    broken[piece[h / 3] as usize] = true;
                    break;
                }
                h = n as usize;
            }
            nl += 1;
        }
        let loops = Rows::new(nl as usize, loop_pairs.iter().copied());
        let mut sv_piece = vec![0u32; nsv];
        for c in 0..3 * nt {
            sv_piece[sv[c] as usize] = piece[c / 3];
        }
        let piece_sv = Rows::new(np, (0..nsv as u32).map(|v| (sv_piece[v as usize], v)));
        let piece_edges = Rows::new(
            np,
            (0..edge_h.len() as u32).map(|e| (piece[edge_h[e as usize] as usize / 3], e)),
        );
        let piece_tris = Rows::new(np, (0..nt as u32).map(|t| (piece[t as usize], t)));
        let piece_loops = Rows::new(
            np,
            (0..nl).map(|l| (sv_piece[loops.row(l as usize)[0] as usize], l)),
        );
        Surface {
            topo,
            sv,
            pos,
            piece,
            np,
            edge_h,
            edge_of,
            len,
            kind,
            adj,
            loop_of,
            loops,
            piece_sv,
            piece_edges,
            piece_tris,
            piece_loops,
            broken,
        }
    }

    /// Surface vertices at the ends of edge `e`.
    fn ends(&self, e: u32) -> (u32, u32) {
        let h = self.edge_h[e as usize] as usize;
        (self.sv[h], self.sv[next(h)])
    }
    /// The end of edge `e` other than `v`.
    fn other(&self, e: u32, v: u32) -> u32 {
        let (a, b) = self.ends(e);
        if a == v { b } else { a }
    }
    /// The half-edge of interior edge `e` that leaves `v`.
    fn half_from(&self, e: u32, v: u32) -> usize {
        let h = self.edge_h[e as usize] as usize;
        if self.sv[h] == v {
            h
        } else {
            self.topo.twin[h] as usize
        }
    }
    /// Where a branch end may lie: on its boundary loop anywhere, or at this vertex.
    fn anchor(&self, v: u32) -> Anchor {
        match self.loop_of[v as usize] {
            NONE => Anchor::Vertex(v),
            l => Anchor::Loop(l),
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Anchor {
    Vertex(u32),
    Loop(u32),
}

/// A heap entry: the smallest distance first, then the smallest vertex.
#[derive(Clone, Copy)]
struct Near(f64, u32);
impl PartialEq for Near {
    fn eq(&self, o: &Near) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Near {}
impl PartialOrd for Near {
    fn partial_cmp(&self, o: &Near) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Near {
    fn cmp(&self, o: &Near) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}

/// A branch of the cut graph: its half-edges in order, from one node to the next.
struct Branch {
    hs: Vec<u32>,
    len: f64,
}

/// The cut graph being built, and scratch space reset after each use so that each search costs
/// what it visits.
struct Work {
    /// Is the edge in the cut graph (boundary edges included)?
    in_g: Vec<bool>,
    /// Cut-graph edges at each surface vertex.
    deg: Vec<u32>,
    dist: Vec<f64>,
    up_e: Vec<u32>,
    up_v: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Near>,
    /// Stamps: a fresh value marks a set without clearing the others.
    stamp: u32,
    done: Vec<u32>,
    sv_mark: Vec<u32>,
    e_mark: Vec<u32>,
    loop_done: Vec<bool>,
    /// Boundary loop (tree) each vertex was reached from by [`Work::tree`].
    lab: Vec<u32>,
    faces: Dsu,
    faces2: Dsu,
    /// Boundary loops joined by bridges.
    joined: Dsu,
    /// Boundary walk: half-edges numbered along the disk's boundary (those stamped `walked`).
    walked: u32,
    h_mark: Vec<u32>,
    h_pos: Vec<u32>,
    /// Search steps so far, against each piece's bound.
    steps: usize,
}

impl Work {
    fn new(s: &Surface) -> Work {
        let (nsv, ne, nt) = (s.pos.len(), s.edge_h.len(), s.piece.len());
        Work {
            in_g: vec![false; ne],
            deg: vec![0; nsv],
            dist: vec![f64::INFINITY; nsv],
            up_e: vec![NONE; nsv],
            up_v: vec![NONE; nsv],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
            stamp: 0,
            done: vec![0; nsv],
            sv_mark: vec![0; nsv],
            e_mark: vec![0; ne],
            loop_done: vec![false; s.loops.off.len().saturating_sub(1)],
            lab: vec![NONE; nsv],
            faces: Dsu::new(nt),
            faces2: Dsu::new(nt),
            joined: Dsu::new(s.loops.off.len().saturating_sub(1)),
            walked: 0,
            h_mark: vec![0; 3 * nt],
            h_pos: vec![0; 3 * nt],
            steps: 0,
        }
    }

    fn fresh(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        self.stamp
    }

    fn add(&mut self, s: &Surface, e: u32) {
        if !self.in_g[e as usize] {
            self.in_g[e as usize] = true;
            let (a, b) = s.ends(e);
            self.deg[a as usize] += 1;
            self.deg[b as usize] += 1;
        }
    }

    fn remove(&mut self, s: &Surface, e: u32) {
        if self.in_g[e as usize] {
            self.in_g[e as usize] = false;
            let (a, b) = s.ends(e);
            self.deg[a as usize] -= 1;
            self.deg[b as usize] -= 1;
        }
    }

    /// Clears the search state of the vertices the last search reached.
    fn reset(&mut self) {
        for &v in &self.touched {
            self.dist[v as usize] = f64::INFINITY;
            self.up_e[v as usize] = NONE;
            self.up_v[v as usize] = NONE;
        }
        self.touched.clear();
        self.heap.clear();
    }

    /// Sets `v`'s distance and the step it was reached by.
    fn reach(&mut self, v: u32, d: f64, e: u32, from: u32) {
        let v = v as usize;
        if self.dist[v] == f64::INFINITY {
            self.touched.push(v as u32);
        }
        self.dist[v] = d;
        self.up_e[v] = e;
        self.up_v[v] = from;
        self.heap.push(Near(d, v as u32));
    }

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

    /// Shortest-path tree over free edges from `roots` (distance 0), every boundary loop
    /// contracted to a point: reaching one of its vertices reaches all. `up_v` is the vertex each
    /// was reached from, over edge `up_e` (`NONE` across a loop).
    fn tree(&mut self, s: &Surface, roots: &[u32]) {
        for &r in roots {
            self.reach(r, 0.0, NONE, NONE);
            self.lab[r as usize] = s.loop_of[r as usize];
        }
        let done = self.fresh();
        while let Some(Near(d, v)) = self.heap.pop() {
            if self.done[v as usize] == done || d > self.dist[v as usize] {
                continue;
            }
            self.done[v as usize] = done;
            let l = s.loop_of[v as usize];
            if l != NONE && !self.loop_done[l as usize] {
                self.loop_done[l as usize] = true;
                for &m in s.loops.row(l as usize) {
                    if d < self.dist[m as usize] {
                        self.reach(m, d, NONE, v);
                        self.lab[m as usize] = self.lab[v as usize];
                    }
                }
            }
            for &e in s.adj.row(v as usize) {
                if s.kind[e as usize] != Kind::Free {
                    continue;
                }
                let w = s.other(e, v);
                let nd = d + s.len[e as usize];
                if nd < self.dist[w as usize] {
                    self.reach(w, nd, e, v);
                    self.lab[w as usize] = self.lab[v as usize];
                }
            }
        }
    }

    /// The vertex the last search reached farthest (the smallest index among equals).
    fn farthest(&self) -> Option<u32> {
        self.touched.iter().copied().max_by(|&a, &b| {
            self.dist[a as usize]
                .total_cmp(&self.dist[b as usize])
                .then(b.cmp(&a))
        })
    }

    /// A closed genus-0 piece: a shortest path between two far-apart vertices, of two edges at
    /// least (one edge would leave the piece closed).
    fn sphere(&mut self, s: &Surface, p: usize) -> bool {
        let Some(&v0) = s.piece_sv.row(p).first() else {
            return false;
        };
        self.tree(s, &[v0]);
        let u = self.farthest().unwrap_or(v0);
        self.reset();
        self.tree(s, &[u]);
        let w = self.farthest().unwrap_or(u);
        let mut path = Vec::new();
        let mut v = w;
        while self.up_v[v as usize] != NONE {
            path.push(self.up_e[v as usize]);
            v = self.up_v[v as usize];
        }
        self.reset();
        if path.len() == 1 {
            // Go on from either end by its shortest free edge.
            let more = [w, u].into_iter().find_map(|end| {
                s.adj
                    .row(end as usize)
                    .iter()
                    .copied()
                    .filter(|&e| s.kind[e as usize] == Kind::Free && e != path[0])
                    .min_by(|&a, &b| {
                        s.len[a as usize]
                            .total_cmp(&s.len[b as usize])
                            .then(a.cmp(&b))
                    })
            });
            match more {
                Some(e) => path.push(e),
                None => return false,
            }
        }
        if path.is_empty() {
            return false;
        }
        for e in path {
            self.add(s, e);
        }
        true
    }

    /// The greedy system of loops with the boundary contracted, joined to every boundary loop.
    fn loops(&mut self, s: &Surface, p: usize, twice_genus: usize) -> bool {
        let svs = s.piece_sv.row(p);
        let n = svs.len().max(1) as f64;
        let mut c = [0.0; 3];
        for &v in svs {
            for (ci, x) in c.iter_mut().zip(s.pos[v as usize]) {
                *ci += x / n;
            }
        }
        let d2 = |v: u32| {
            let q = s.pos[v as usize];
            (q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2) + (q[2] - c[2]).powi(2)
        };
        let nearest = |it: &mut dyn Iterator<Item = u32>| {
            it.min_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)))
        };
        // Roots: every boundary loop, else the vertex nearest the centroid.
        let here = s.piece_loops.row(p);
        let roots: Vec<u32> = if here.is_empty() {
            nearest(&mut svs.iter().copied()).into_iter().collect()
        } else {
            here.iter()
                .flat_map(|&l| s.loops.row(l as usize).iter().copied())
                .collect()
        };
        self.tree(s, &roots);
        if svs.iter().any(|&v| self.dist[v as usize] == f64::INFINITY) {
            self.reset();
            return false;
        }
        let in_tree = self.fresh();
        for &v in svs {
            let e = self.up_e[v as usize];
            if e != NONE {
                self.e_mark[e as usize] = in_tree;
            }
        }
        // Bridges between the loops' trees, shortest first (Kruskal): a spanning tree of the
        // boundary loops, each bridge closing the shortest path between two of them.
        let mut bridges = Vec::new();
        if here.len() > 1 {
            let mut cand: Vec<(f64, u32)> = s
                .piece_edges
                .row(p)
                .iter()
                .filter(|&&e| {
                    s.kind[e as usize] == Kind::Free && self.e_mark[e as usize] != in_tree
                })
                .filter_map(|&e| {
                    let (a, b) = s.ends(e);
                    let (la, lb) = (self.lab[a as usize], self.lab[b as usize]);
                    (la != lb && la != NONE && lb != NONE).then(|| {
                        let w = self.dist[a as usize] + s.len[e as usize] + self.dist[b as usize];
                        (w, e)
                    })
                })
                .collect();
            cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for (_, e) in cand {
                let (a, b) = s.ends(e);
                if self
                    .joined
                    .union(self.lab[a as usize], self.lab[b as usize])
                {
                    bridges.push(e);
                    self.e_mark[e as usize] = in_tree;
                }
            }
            if bridges.len() + 1 != here.len() {
                self.reset();
                return false;
            }
        }
        // Maximum dual spanning tree: diagonals first, then by d(u) + |uv| + d(v).
        let mut dual: Vec<(bool, f64, u32)> = s
            .piece_edges
            .row(p)
            .iter()
            .filter(|&&e| s.kind[e as usize] != Kind::Open && self.e_mark[e as usize] != in_tree)
            .map(|&e| {
                let (a, b) = s.ends(e);
                let w = self.dist[a as usize] + s.len[e as usize] + self.dist[b as usize];
                (s.kind[e as usize] == Kind::Diagonal, w, e)
            })
            .collect();
        dual.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
        let mut left = Vec::new();
        for &(_, _, e) in &dual {
            let h = s.edge_h[e as usize] as usize;
            let th = s.topo.twin[h] as usize;
            if !self.faces.union((h / 3) as u32, (th / 3) as u32) {
                left.push(e);
            }
        }
        if left.len() != twice_genus {
            self.reset();
            return false;
        }
        // The loops and the tree paths from their ends and from every boundary loop.
        let on_path = self.fresh();
        let climb = |w: &mut Work, mut v: u32| {
            while w.sv_mark[v as usize] != on_path {
                w.sv_mark[v as usize] = on_path;
                let (e, up) = (w.up_e[v as usize], w.up_v[v as usize]);
                if up == NONE {
                    break;
                }
                if e != NONE {
                    w.add(s, e);
                }
                v = up;
            }
        };
        for &e in &left {
            self.add(s, e);
            let (a, b) = s.ends(e);
            climb(self, a);
            climb(self, b);
        }
        for &e in &bridges {
            self.add(s, e);
            let (a, b) = s.ends(e);
            climb(self, a);
            climb(self, b);
        }
        self.reset();
        self.prune(s, p);
        true
    }

    /// Prunes dangling edges (boundary edges stay).
    fn prune(&mut self, s: &Surface, p: usize) {
        let mut stack: Vec<u32> = s
            .piece_sv
            .row(p)
            .iter()
            .copied()
            .filter(|&v| self.deg[v as usize] == 1)
            .collect();
        while let Some(v) = stack.pop() {
            if self.deg[v as usize] != 1 {
                continue;
            }
            let Some(&e) = s
                .adj
                .row(v as usize)
                .iter()
                .find(|&&e| self.in_g[e as usize])
            else {
                continue;
            };
            if s.kind[e as usize] == Kind::Open {
                continue;
            }
            self.remove(s, e);
            let w = s.other(e, v);
            if self.deg[w as usize] == 1 {
                stack.push(w);
            }
        }
    }

    /// The interior edges of piece `p`'s cut graph.
    fn interior_cut(&self, s: &Surface, p: usize) -> Vec<u32> {
        s.piece_edges
            .row(p)
            .iter()
            .copied()
            .filter(|&e| self.in_g[e as usize] && s.kind[e as usize] != Kind::Open)
            .collect()
    }

    /// The edges a maximum dual spanning tree by edge length (diagonals first) does not
    /// cross, pruned: the former cut, on the piece's surface.
    fn complement(&mut self, s: &Surface, p: usize) {
        let mut dual: Vec<(bool, f64, u32)> = s
            .piece_edges
            .row(p)
            .iter()
            .filter(|&&e| s.kind[e as usize] != Kind::Open)
            .map(|&e| (s.kind[e as usize] == Kind::Diagonal, s.len[e as usize], e))
            .collect();
        dual.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)));
        for &(_, _, e) in &dual {
            let h = s.edge_h[e as usize] as usize;
            let th = s.topo.twin[h] as usize;
            if !self.faces2.union((h / 3) as u32, (th / 3) as u32) {
                self.add(s, e);
            }
        }
        self.prune(s, p);
    }

    /// The branches of piece `p`'s cut graph: paths of interior cut edges between nodes.
    fn branches(&mut self, s: &Surface, p: usize) -> Vec<Branch> {
        let taken = self.fresh();
        let mut out = Vec::new();
        for &v in s.piece_sv.row(p) {
            if self.deg[v as usize] == 0 || self.deg[v as usize] == 2 {
                continue;
            }
            for &e0 in s.adj.row(v as usize) {
                if !self.in_g[e0 as usize]
                    || s.kind[e0 as usize] == Kind::Open
                    || self.e_mark[e0 as usize] == taken
                {
                    continue;
                }
                let (mut cur, mut e) = (v, e0);
                let mut b = Branch {
                    hs: Vec::new(),
                    len: 0.0,
                };
                loop {
                    self.e_mark[e as usize] = taken;
                    let h = s.half_from(e, cur);
                    b.hs.push(h as u32);
                    b.len += s.len[e as usize];
                    cur = s.sv[next(h)];
                    if self.deg[cur as usize] != 2 {
                        break;
                    }
                    let Some(&ne) = s.adj.row(cur as usize).iter().find(|&&x| {
                        x != e
                            && self.in_g[x as usize]
                            && s.kind[x as usize] != Kind::Open
                            && self.e_mark[x as usize] != taken
                    }) else {
                        break;
                    };
                    e = ne;
                }
                out.push(b);
            }
        }
        out
    }

    /// Straightens piece `p`'s cut graph, branch by branch, longest first, for a few passes.
    fn straighten(&mut self, s: &Surface, p: usize) {
        let limit = self
            .steps
            .saturating_add(64 * s.piece_tris.row(p).len() + 4096);
        let Some(mut lc) = self.walk(s, p, limit) else {
            return;
        };
        for _ in 0..PASSES {
            let mut bs = self.branches(s, p);

            bs.sort_by(|a, b| b.len.total_cmp(&a.len).then(a.hs[0].cmp(&b.hs[0])));
            let mut better = false;
            for b in &bs {
                if self.shorten(s, &b.hs, lc, limit) {
                    better = true;
                    match self.walk(s, p, limit) {
                        Some(n) => lc = n,
                        None => return,
                    }
                }
                if self.steps > limit {
                    return;
                }
            }
            if !better {
                return;
            }
        }
    }

    /// Numbers the half-edges along the boundary of the disk piece `p`'s cut leaves, from one
    /// of them; returns the boundary's length, or `None` when it is not one loop.
    fn walk(&mut self, s: &Surface, p: usize, limit: usize) -> Option<usize> {
        let mut total = 0;
        let mut start = None;
        for &e in s.piece_edges.row(p) {
            if self.in_g[e as usize] {
                total += if s.kind[e as usize] == Kind::Open {
                    1
                } else {
                    2
                };
                start = start.or(Some(s.edge_h[e as usize] as usize));
            }
        }
        let start = start?;
        self.walked = self.fresh();
        let mut h = start;
        for i in 0..total {
            if self.h_mark[h] == self.walked {
                return None;
            }
            self.h_mark[h] = self.walked;
            self.h_pos[h] = i as u32;
            h = self.turn(s, next(h), false, limit)?;
        }
        (h == start).then_some(total)
    }

    /// From half-edge `h` leaving a vertex, the cut half-edge that leaves (`back` false) or
    /// enters (`back` true) the same wedge: a rotation about the vertex that crosses only
    /// uncut edges.
    fn turn(&mut self, s: &Surface, mut h: usize, back: bool, limit: usize) -> Option<usize> {
        while !self.in_g[s.edge_of[h] as usize] {
            self.steps += 1;
            let th = s.topo.twin[h];
            if th == NONE || self.steps > limit {
                return None;
            }
            h = if back {
                prev(th as usize)
            } else {
                next(th as usize)
            };
        }
        Some(h)
    }

    /// Replaces the cut path `hs` (from node to node) by the shortest path that leaves the
    /// piece a disk, through vertices off the rest of the cut graph, when that is shorter.
    ///
    /// The disk's boundary (`lc` half-edges, numbered by [`Work::walk`]) runs `hs` (one side),
    /// `X`, the twins of `hs` reversed (the other side), `Y`. Without `hs` the disk becomes an
    /// annulus bounded by `X` and by `Y`, and a path through its inside leaves a disk exactly
    /// when it joins the two: it leaves its start (the path's start, anywhere on its boundary
    /// loop if that is on one) from a wedge on `Y`, and enters its end from a wedge on `X`.
    fn shorten(&mut self, s: &Surface, hs: &[u32], lc: usize, limit: usize) -> bool {
        let (Some(&first), Some(&last)) = (hs.first(), hs.last()) else {
            return false;
        };
        let (b1, bk, k) = (first as usize, last as usize, hs.len());
        let tbk = s.topo.twin[bk];
        if tbk == NONE || self.h_mark[b1] != self.walked || self.h_mark[tbk as usize] != self.walked
        {
            return false;
        }
        let p0 = self.h_pos[b1] as usize;
        let rel = |w: &Work, h: usize| (w.h_pos[h] as usize + lc - p0) % lc;
        let d1 = rel(self, tbk as usize);
        if d1 < k || d1 + k > lc {
            return false;
        }
        // Side of the wedge at `v` that edge `e` leaves from: Some(true) for `Y`, Some(false)
        // for `X`, None on the path itself.
        let side = |w: &mut Work, e: u32, v: u32| -> Option<bool> {
            let o = w.turn(s, s.half_from(e, v), false, limit)?;
            if w.h_mark[o] != w.walked {
                return None;
            }
            let r = rel(w, o);
            if r == 0 || r >= d1 + k {
                Some(true)
            } else if (k..=d1).contains(&r) {
                Some(false)
            } else {
                None
            }
        };
        let old: f64 = hs
            .iter()
            .map(|&h| s.len[s.edge_of[h as usize] as usize])
            .sum();
        let mut best = (old * (1.0 - 1e-9), NONE, NONE);
        let [src, dst, both, inner, own] = [(); 5].map(|_| self.fresh());
        for &h in hs {
            self.e_mark[s.edge_of[h as usize] as usize] = own;
        }
        for &h in &hs[1..] {
            self.sv_mark[s.sv[h as usize] as usize] = inner;
        }
        let (from, to) = (s.anchor(s.sv[b1]), s.anchor(s.sv[next(bk)]));
        let set = |a: Anchor| -> Vec<u32> {
            match a {
                Anchor::Vertex(v) => vec![v],
                Anchor::Loop(l) => s.loops.row(l as usize).to_vec(),
            }
        };
        let sources = set(from);
        for &v in &sources {
            self.sv_mark[v as usize] = if from == to { both } else { src };
            self.reach(v, 0.0, NONE, NONE);
        }
        if from != to {
            for v in set(to) {
                self.sv_mark[v as usize] = dst;
            }
        }
        let done = self.fresh();
        while let Some(Near(d, v)) = self.heap.pop() {
            self.steps += 1;
            if d >= best.0 || self.steps > limit {
                break;
            }
            if self.done[v as usize] == done || d > self.dist[v as usize] {
                continue;
            }
            self.done[v as usize] = done;
            let start = matches!(self.sv_mark[v as usize], m if m == src || m == both);
            for &e in s.adj.row(v as usize) {
                self.steps += 1;
                if s.kind[e as usize] != Kind::Free
                    || (self.in_g[e as usize] && self.e_mark[e as usize] != own)
                    || (start && side(self, e, v) != Some(true))
                {
                    continue;
                }
                let w = s.other(e, v);
                let m = self.sv_mark[w as usize];
                let nd = d + s.len[e as usize];
                if m == dst || m == both {
                    if nd < best.0 && side(self, e, w) == Some(false) {
                        best = (nd, e, v);
                    }
                    continue;
                }
                if m == src || (self.deg[w as usize] > 0 && m != inner) {
                    continue;
                }
                if nd < self.dist[w as usize] {
                    self.reach(w, nd, e, v);
                }
            }
        }
        let (_, e_last, mut v) = best;
        let mut path = Vec::new();
        if e_last != NONE {
            path.push(e_last);
            while self.up_v[v as usize] != NONE {
                path.push(self.up_e[v as usize]);
                v = self.up_v[v as usize];
            }
        }
        self.reset();
        if path.is_empty() {
            return false;
        }
        for &h in hs {
            self.remove(s, s.edge_of[h as usize]);
        }
        for &e in &path {
            self.add(s, e);
        }
        true
    }
}

/// Straightening passes at most.
const PASSES: usize = 8;

/// The half-edge before `h` in its triangle.
fn prev(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 2) % 3
}

/// The cut's vertices: corners of a vertex joined across every interior edge that is not a seam,
/// the first wedge of `v` keeping index `v`. Returns the triangles and `xref`.
fn wedges(topo: &Topology, seam: &[bool]) -> (Vec<[u32; 3]>, Vec<u32>) {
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
fn disks(s: &Surface, topo: &Topology, seam: &[bool], tris: &[[u32; 3]], nv: usize) -> Vec<bool> {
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

/// The former cut, kept as the fallback: the edges a maximum dual spanning tree by edge length
/// does not cross, pruned; a closed genus-0 component along the longest path of that tree.
/// Seam flags per half-edge.
fn tree_complement(mesh: &Mesh, topo: &Topology) -> Vec<bool> {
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

    /// Seam length of the former cut (the spanning-tree cut, also the fallback).
    fn old_length(mesh: &Mesh) -> f64 {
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
            let old = old_length(&tube);
            eprintln!(
                "tube {n}×{m} quads={quads}: seam {len:.4} (height {h}), former cut {old:.4}"
            );
            assert_eq!(c.seams.len(), m);
            assert!((len - h).abs() < 1e-9, "{len}");
            for &[a, b] in &c.seams {
                assert_eq!(a as usize % n, b as usize % n, "seam {a}-{b} is not axial");
            }
        }
    }

    /// A torus is cut along one meridian and one longitude circle, no longer than the grid's
    /// own meridian plus its inner (shortest) longitude, and shorter than the former cut.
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
            let old = old_length(&t);
            eprintln!(
                "torus {n}×{m} quads={quads}: seam {len:.4}, meridian + inner longitude {:.4} \
                 (outer {outer:.4}), former cut {old:.4}",
                meridian + inner
            );
            assert!(len <= (meridian + inner) * (1.0 + 1e-9), "{len}");
            assert!(len <= old * (1.0 + 1e-9), "{len} vs {old}");
            if n >= 24 {
                assert!(len < 0.9 * old, "{len} vs {old}");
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
                "octahedron k={k}: seam {len:.4} ({} edges), former cut {:.4}",
                c.seams.len(),
                old_length(&s)
            );
            assert!(c.seams.len() >= 2);
            // At most half a great circle, as long as a far pair's path along edges may be.
            assert!(len <= PI * 1.25, "{len}");
        }
    }

    /// Straightening alone, from the former (wiggly) cut: shorter, and still a disk.
    #[test]
    fn straightening_shortens_the_former_cut() {
        let t = torus(24, 12);
        let topo = Topology::new(&t);
        let s = Surface::new(&t, &topo);
        let mut w = Work::new(&s);
        let old = tree_complement(&t, &topo);
        for h in 0..old.len() {
            if old[h] || topo.twin[h] == NONE {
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
        eprintln!("straightening the former torus cut: {before:.4} -> {after:.4}");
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
            "torus with two holes: seam {:.4}, former cut {:.4}",
            seam_length(&holed, &c.seams),
            old_length(&holed)
        );
        // Deterministic.
        assert_eq!(c, cut_to_disk(&holed, &topo).unwrap());
    }
}
