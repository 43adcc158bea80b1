//! Linear algebra: assembly with pinned unknowns eliminated, sparse Cholesky and LU,
//! conjugate gradients with a smoothed-aggregation multigrid preconditioner, and the pieces of
//! a small dense block eigensolver.
//!
//! Imports nothing itself; its children import only `error` and each other (`multigrid` factors
//! its coarsest level with `cholesky`).
//!
//! Everything runs sequentially inside faer (`Par::Seq`), so results are bit-identical
//! whatever the number of threads.

pub mod assemble;
pub mod cholesky;
pub mod eigen;
pub mod multigrid;
pub mod pcg;

pub use assemble::{Layout, Reassembler, Triplets};
pub use cholesky::{Cholesky, SparseLu};
