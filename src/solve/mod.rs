//! Linear algebra: assembly with pinned unknowns eliminated, sparse Cholesky and LU, and the
//! pieces of a small dense block eigensolver.
//!
//! Imports nothing itself; its children import only `error`.
//!
//! Everything runs sequentially inside faer (`Par::Seq`), so results are bit-identical
//! whatever the number of threads.

pub mod assemble;
pub mod cholesky;
pub mod eigen;

pub use assemble::{Layout, Reassembler, Triplets};
pub use cholesky::{Cholesky, SparseLu};
