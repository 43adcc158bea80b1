//! The cut graph being built over a [`Surface`] and the scratch space of its searches
//! ([`Work`], [`Near`]). Imports `super::surface` and
//! `mesh::topology` only.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::surface::Surface;
use crate::mesh::topology::{Dsu, NONE};

/// A heap entry: the smallest distance first, then the smallest vertex.
#[derive(Clone, Copy)]
pub(super) struct Near(pub(super) f64, pub(super) u32);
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

/// The cut graph being built, and scratch space reset after each use so that each search costs
/// what it visits.
pub(super) struct Work {
    /// Is the edge in the cut graph (boundary edges included)?
    pub(super) in_g: Vec<bool>,
    /// Cut-graph edges at each surface vertex.
    pub(super) deg: Vec<u32>,
    pub(super) dist: Vec<f64>,
    pub(super) up_e: Vec<u32>,
    pub(super) up_v: Vec<u32>,
    pub(super) touched: Vec<u32>,
    pub(super) heap: BinaryHeap<Near>,
    /// Stamps: a fresh value marks a set without clearing the others.
    pub(super) stamp: u32,
    pub(super) done: Vec<u32>,
    pub(super) sv_mark: Vec<u32>,
    pub(super) e_mark: Vec<u32>,
    pub(super) loop_done: Vec<bool>,
    /// Boundary loop (tree) each vertex was reached from by [`Work::tree`].
    pub(super) lab: Vec<u32>,
    pub(super) faces: Dsu,
    pub(super) faces2: Dsu,
    /// Boundary loops joined by bridges.
    pub(super) joined: Dsu,
    /// Boundary walk: half-edges numbered along the disk's boundary (those stamped `walked`).
    pub(super) walked: u32,
    pub(super) h_mark: Vec<u32>,
    pub(super) h_pos: Vec<u32>,
    /// Search steps so far, against each piece's bound.
    pub(super) steps: usize,
}

impl Work {
    pub(super) fn new(s: &Surface) -> Work {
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

    pub(super) fn fresh(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        self.stamp
    }

    pub(super) fn add(&mut self, s: &Surface, e: u32) {
        if !self.in_g[e as usize] {
            self.in_g[e as usize] = true;
            let (a, b) = s.ends(e);
            self.deg[a as usize] += 1;
            self.deg[b as usize] += 1;
        }
    }

    pub(super) fn remove(&mut self, s: &Surface, e: u32) {
        if self.in_g[e as usize] {
            self.in_g[e as usize] = false;
            let (a, b) = s.ends(e);
            self.deg[a as usize] -= 1;
            self.deg[b as usize] -= 1;
        }
    }

    /// Clears the search state of the vertices the last search reached.
    pub(super) fn reset(&mut self) {
        for &v in &self.touched {
            self.dist[v as usize] = f64::INFINITY;
            self.up_e[v as usize] = NONE;
            self.up_v[v as usize] = NONE;
        }
        self.touched.clear();
        self.heap.clear();
    }

    /// Sets `v`'s distance and the step it was reached by.
    pub(super) fn reach(&mut self, v: u32, d: f64, e: u32, from: u32) {
        let v = v as usize;
        if self.dist[v] == f64::INFINITY {
            self.touched.push(v as u32);
        }
        self.dist[v] = d;
        self.up_e[v] = e;
        self.up_v[v] = from;
        self.heap.push(Near(d, v as u32));
    }
}
