//! Sparse assembly: triplets into compressed columns, with pinned unknowns eliminated.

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
    /// Compressed-column matrix, duplicates summed.
    pub fn build(&self, n: usize) -> Result<SparseColMat<usize, f64>> {
        SparseColMat::try_new_from_triplets(n, n, &self.entries)
            .map_err(|e| Error::Solver(format!("sparse assembly failed: {e:?}")))
    }
}
