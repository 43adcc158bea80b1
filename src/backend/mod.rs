//! Backends supply the hot loops of local/global methods: the local step, the global solve and
//! the energy. The method (`methods::arap`) reads the same whatever backend runs it.
//!
//! Imports `error` only (its children say what they import); never `atlas`, `unwrap` or the CLI.

pub mod cpu;
pub mod select;
pub mod system;

pub use cpu::CpuArap;
pub use system::{ArapSystem, opposite_edges};

use crate::error::Result;

/// What a global solve did.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct SolveInfo {
    /// Iterations of an iterative solver (0 for a direct solve).
    pub iterations: usize,
    /// Final relative residual, where known.
    pub residual: f64,
}

/// The local/global iteration of ARAP-like methods (Liu et al. 2008).
pub trait LocalGlobal {
    /// Local step: fits the per-triangle rotations to the current UVs and returns the energy of
    /// the current UVs with those rotations (the ARAP energy of the current map).
    fn local_step(&mut self) -> Result<f64>;
    /// Global step: solves for the UVs that best fit the current rotations.
    fn global_step(&mut self) -> Result<SolveInfo>;
    /// The energy of the current UVs (a local fit; backends may keep its rotations).
    fn energy(&mut self) -> Result<f64>;
    /// Copies the current UVs out.
    fn read_uv(&mut self, out: &mut [[f64; 2]]) -> Result<()>;
    /// One line naming the backend (and adapter).
    fn name(&self) -> String;
}
