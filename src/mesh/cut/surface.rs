//! The surface a cut is made on: its pieces, surface vertices (one per fan), edges, their
//! kinds and boundary loops, in compressed rows. Imports nothing above `mesh::`, nothing of
//! `cut::`.

use crate::mesh::topology::{Dsu, NONE};
use crate::mesh::{Mesh, Topology};

/// What an edge may become: open (boundary or orientation flip: no twin), a polygon diagonal
/// (never cut), or free.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Open,
    Diagonal,
    Free,
}

/// Compressed rows: `off[i]..off[i + 1]` indexes `val`.
pub(super) struct Rows {
    pub(super) off: Vec<u32>,
    pub(super) val: Vec<u32>,
}

impl Rows {
    /// Rows of `n` keys from `(key, value)` pairs, values kept in the order given.
    pub(super) fn new(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Rows {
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
    pub(super) fn row(&self, i: usize) -> &[u32] {
        &self.val[self.off[i] as usize..self.off[i + 1] as usize]
    }
}

/// The surface the cut is made on: pieces, their vertices (fans), edges and boundary loops.
pub(super) struct Surface<'a> {
    pub(super) topo: &'a Topology,
    /// Surface vertex (fan) of each corner; corner `3t + k` starts half-edge `3t + k`.
    pub(super) sv: Vec<u32>,
    /// Position of each surface vertex.
    pub(super) pos: Vec<[f64; 3]>,
    /// Piece of each triangle.
    pub(super) piece: Vec<u32>,
    pub(super) np: usize,
    /// One half-edge of each edge (the smaller of a twin pair), and the edge of each half-edge.
    pub(super) edge_h: Vec<u32>,
    pub(super) edge_of: Vec<u32>,
    pub(super) len: Vec<f64>,
    pub(super) kind: Vec<Kind>,
    /// Edges at each surface vertex.
    pub(super) adj: Rows,
    /// Boundary loop of each surface vertex, or `NONE`.
    pub(super) loop_of: Vec<u32>,
    /// Surface vertices of each boundary loop, in order.
    pub(super) loops: Rows,
    /// Surface vertices, edges, triangles and boundary loops of each piece.
    pub(super) piece_sv: Rows,
    pub(super) piece_edges: Rows,
    pub(super) piece_tris: Rows,
    pub(super) piece_loops: Rows,
    /// Pieces whose boundary is not a set of simple loops (left to the fallback).
    pub(super) broken: Vec<bool>,
}

/// The half-edge after `h` in its triangle.
pub(super) fn next(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 1) % 3
}

impl<'a> Surface<'a> {
    pub(super) fn new(mesh: &Mesh, topo: &'a Topology) -> Surface<'a> {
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
    pub(super) fn ends(&self, e: u32) -> (u32, u32) {
        let h = self.edge_h[e as usize] as usize;
        (self.sv[h], self.sv[next(h)])
    }
    /// The end of edge `e` other than `v`.
    pub(super) fn other(&self, e: u32, v: u32) -> u32 {
        let (a, b) = self.ends(e);
        if a == v { b } else { a }
    }
    /// The half-edge of interior edge `e` that leaves `v`.
    pub(super) fn half_from(&self, e: u32, v: u32) -> usize {
        let h = self.edge_h[e as usize] as usize;
        if self.sv[h] == v {
            h
        } else {
            self.topo.twin[h] as usize
        }
    }
    /// Where a branch end may lie: on its boundary loop anywhere, or at this vertex.
    pub(super) fn anchor(&self, v: u32) -> Anchor {
        match self.loop_of[v as usize] {
            NONE => Anchor::Vertex(v),
            l => Anchor::Loop(l),
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Anchor {
    Vertex(u32),
    Loop(u32),
}

/// The half-edge before `h` in its triangle.
pub(super) fn prev(h: usize) -> usize {
    3 * (h / 3) + (h % 3 + 2) % 3
}
