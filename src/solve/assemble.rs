//! Sparse assembly: triplets into compressed columns, with pinned unknowns eliminated.
//!
//! Imports only `error`.

use faer::sparse::{SparseColMat, Triplet};

use crate::error::{Error, Result};

/// Free-unknown numbering: `index[i]` is the row of unknown `i` in the reduced system, or
/// `PINNED` when its value is fixed.
#[derive(Debug, Clone)]
pub struct Layout {
    pub index: Vec<u32>,
    pub free: usize,
}

pub const PINNED: u32 = u32::MAX;

impl Layout {
    /// Numbers the unknowns that are not in `pinned`, in increasing order.
    pub fn new(n: usize, pinned: impl IntoIterator<Item = usize>) -> Layout {
        let mut is_pinned = vec![false; n];
        for p in pinned {
            is_pinned[p] = true;
        }
        let mut index = vec![PINNED; n];
        let mut free = 0;
        for i in 0..n {
            if !is_pinned[i] {
                index[i] = free as u32;
                free += 1;
            }
        }
        Layout { index, free }
    }
    #[inline]
    pub fn get(&self, i: usize) -> Option<usize> {
        let k = self.index[i];
        (k != PINNED).then_some(k as usize)
    }
}

/// Coordinate-format builder for a reduced symmetric or general system `A_ff x_f = b_f`.
///
/// `add(i, j, a)` adds `a` to entry `(i, j)` of the full matrix; entries in a pinned column are
/// moved to the right-hand side (`b_i -= a x_j`) with the pinned value supplied by `pinned_value`.
pub struct Triplets {
    pub entries: Vec<Triplet<usize, usize, f64>>,
    /// Only keep entries with `row >= col` (for a symmetric matrix given to Cholesky).
    pub lower_only: bool,
}

impl Triplets {
    pub fn new(lower_only: bool) -> Triplets {
        Triplets {
            entries: Vec::new(),
            lower_only,
        }
    }
    #[inline]
    pub fn push(&mut self, row: usize, col: usize, val: f64) {
        if !self.lower_only || row >= col {
            self.entries.push(Triplet::new(row, col, val));
        }
    }
    /// Compressed-column matrix, duplicates summed in the order they were pushed: a counting
    /// sort by column, then each (short) column sorted by row — linear in the entries where a
    /// general sort of all of them is not.
    pub fn build(&self, n: usize) -> Result<SparseColMat<usize, f64>> {
        if let Some(t) = self.entries.iter().find(|t| t.row >= n || t.col >= n) {
            return Err(Error::Solver(format!(
                "sparse assembly failed: entry ({}, {}) outside a {n} × {n} matrix",
                t.row, t.col
            )));
        }
        let mut start = vec![0usize; n + 1];
        for t in &self.entries {
            start[t.col + 1] += 1;
        }
        for j in 0..n {
            start[j + 1] += start[j];
        }
        let mut next = start.clone();
        let mut by_col = vec![(0usize, 0.0f64); self.entries.len()];
        for t in &self.entries {
            by_col[next[t.col]] = (t.row, t.val);
            next[t.col] += 1;
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(self.entries.len());
        let mut vals = Vec::with_capacity(self.entries.len());
        col_ptr.push(0usize);
        for j in 0..n {
            let col = &mut by_col[start[j]..start[j + 1]];
            // Stable: duplicates keep their push order.
            col.sort_by_key(|e| e.0);
            for &(r, v) in col.iter() {
                if row_idx.len() > col_ptr[j] && row_idx.last() == Some(&r) {
                    if let Some(last) = vals.last_mut() {
                        *last += v;
                    }
                } else {
                    row_idx.push(r);
                    vals.push(v);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let symbolic =
            faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        Ok(SparseColMat::new(symbolic, vals))
    }
}

/// Assembles a matrix of one pattern again and again (Newton iterations): the first assembly
/// goes through [`Triplets::build`] and remembers where each pushed entry landed; later ones,
/// which must push the same entries in the same order, add straight into the values.
pub struct Reassembler {
    trip: Triplets,
    /// Value slot of each kept push, once the pattern is known.
    slots: Option<Vec<usize>>,
    matrix: Option<SparseColMat<usize, f64>>,
    next: usize,
}

impl Reassembler {
    pub fn new(lower_only: bool) -> Reassembler {
        Reassembler {
            trip: Triplets::new(lower_only),
            slots: None,
            matrix: None,
            next: 0,
        }
    }

    /// Starts an assembly: values (or entries) cleared.
    pub fn begin(&mut self) {
        self.next = 0;
        self.trip.entries.clear();
        if let Some(m) = self.matrix.as_mut() {
            m.val_mut().fill(0.0);
        }
    }

    #[inline]
    pub fn push(&mut self, row: usize, col: usize, val: f64) {
        match (&self.slots, self.matrix.as_mut()) {
            (Some(slots), Some(m)) => {
                if self.trip.lower_only && row < col {
                    return;
                }
                if let Some(&s) = slots.get(self.next) {
                    m.val_mut()[s] += val;
                }
                self.next += 1;
            }
            _ => self.trip.push(row, col, val),
        }
    }

    /// The assembled `n × n` matrix; an error if the number of pushes differs from the first
    /// assembly's. Pushing the same `(row, col)` sequence is the caller's contract (only its
    /// length is checked).
    pub fn finish(&mut self, n: usize) -> Result<&SparseColMat<usize, f64>> {
        if self.slots.is_none() {
            let m = self.trip.build(n)?;
            let sym = m.symbolic();
            let (col_ptr, rows) = (sym.col_ptr(), sym.row_idx());
            let slots = self
                .trip
                .entries
                .iter()
                .map(|t| {
                    let col = &rows[col_ptr[t.col]..col_ptr[t.col + 1]];
                    col.binary_search(&t.row)
                        .map(|i| col_ptr[t.col] + i)
                        .unwrap_or(0)
                })
                .collect();
            self.slots = Some(slots);
            self.matrix = Some(m);
            self.trip.entries = Vec::new();
        } else if self.slots.as_ref().map(Vec::len) != Some(self.next) {
            return Err(Error::Solver(format!(
                "reassembly pushed {} entries where the pattern has {}",
                self.next,
                self.slots.as_ref().map_or(0, Vec::len)
            )));
        }
        self.matrix
            .as_ref()
            .filter(|m| m.nrows() == n)
            .ok_or_else(|| Error::Solver(format!("reassembly of a {n} × {n} matrix changed size")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reassembly_equals_a_fresh_build() {
        let mut seed = 3u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            seed >> 33
        };
        let n = 30;
        let pos: Vec<(usize, usize)> = (0..400)
            .map(|_| ((rnd() % n as u64) as usize, (rnd() % n as u64) as usize))
            .collect();
        let mut re = Reassembler::new(true);
        for round in 0..3 {
            re.begin();
            let mut fresh = Triplets::new(true);
            for (k, &(r, c)) in pos.iter().enumerate() {
                let v = ((k * 7 + round * 13) % 11) as f64 - 5.0;
                re.push(r, c, v);
                fresh.push(r, c, v);
            }
            let a = re.finish(n).expect("same pattern").to_dense();
            assert_eq!(
                a,
                fresh.build(n).expect("fresh").to_dense(),
                "round {round}"
            );
        }
        // A different number of pushes is refused.
        re.begin();
        re.push(1, 0, 1.0);
        assert!(re.finish(n).is_err());
    }

    #[test]
    fn build_matches_faer_triplet_assembly() {
        // Random entries with many duplicates, against faer's own triplet assembly.
        let mut seed = 7u64;
        let mut rnd = |n: usize| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as usize % n
        };
        for n in [1, 5, 40] {
            let mut t = Triplets::new(false);
            for k in 0..20 * n {
                t.push(rnd(n), rnd(n), (k % 13) as f64 * 0.25 - 1.0);
            }
            let ours = t.build(n).expect("in range");
            let faer = SparseColMat::try_new_from_triplets(n, n, &t.entries).expect("faer");
            assert_eq!(ours.to_dense(), faer.to_dense(), "n = {n}");
            for j in 0..n {
                let rows = ours.symbolic().row_idx_of_col_raw(j);
                assert!(
                    rows.windows(2).all(|w| w[0] < w[1]),
                    "column {j} sorted, unique"
                );
            }
        }
        let mut bad = Triplets::new(false);
        bad.push(3, 0, 1.0);
        assert!(bad.build(3).is_err());
    }
}
