//! Straightening a cut graph (Gu, Gortler and Hoppe 2002): each branch replaced by the
//! shortest path that keeps the cut a disk, when shorter (module docs of `super`). Imports
//! `super::surface`, `super::work` and `mesh::topology` only.

use super::surface::{Anchor, Kind, Surface, next, prev};
use super::work::{Near, Work};
use crate::mesh::topology::NONE;

/// Straightening passes at most.
const PASSES: usize = 8;

/// A branch of the cut graph: its half-edges in order, from one node to the next.
struct Branch {
    hs: Vec<u32>,
    len: f64,
}

impl Work {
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
    pub(super) fn straighten(&mut self, s: &Surface, p: usize) {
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
