//! The initial cut graph of a piece: a shortest path on a closed genus-0 piece, the greedy
//! system of loops (Erickson and Whittlesey 2005) with the boundary contracted, or the
//! complement of a maximum dual spanning tree (Gu et al. 2002); dangling edges pruned
//! (Eppstein 2003). Imports `super::surface`, `super::work` and `mesh::topology` only.

use super::surface::{Kind, Surface};
use super::work::{Near, Work};
use crate::mesh::topology::NONE;

impl Work {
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
    pub(super) fn sphere(&mut self, s: &Surface, p: usize) -> bool {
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
    pub(super) fn loops(&mut self, s: &Surface, p: usize, twice_genus: usize) -> bool {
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
    pub(super) fn interior_cut(&self, s: &Surface, p: usize) -> Vec<u32> {
        s.piece_edges
            .row(p)
            .iter()
            .copied()
            .filter(|&e| self.in_g[e as usize] && s.kind[e as usize] != Kind::Open)
            .collect()
    }

    /// The edges a maximum dual spanning tree by edge length (diagonals first) does not
    /// cross, pruned: the spanning-tree cut, on the piece's surface.
    pub(super) fn complement(&mut self, s: &Surface, p: usize) {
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
}
