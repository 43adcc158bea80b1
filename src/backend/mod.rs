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

/// The preconditioner of an iterative global solve (the GPU's CG; the CPU factors directly).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preconditioner {
    /// `z = D⁻¹ r`, fused into the vector updates.
    Jacobi,
    /// One smoothed-aggregation V-cycle (Vaněk, Mandel and Brezina 1996; `solve::multigrid`),
    /// built once on the CPU; the CG then takes Polak–Ribière's β (flexible CG). The default:
    /// 10–330 times fewer CG iterations than Jacobi on the disk meshes (BENCHMARKS.md).
    #[default]
    Multigrid,
}

/// What a GPU global solve recorded (zero on the CPU): dispatches (recorded, also those after
/// convergence, which `dispatches_gated` counts: indirect, with no workgroups), CG iterations
/// run and recorded, submits, status readbacks and the bytes the iterations run read and write
/// (from the array sizes).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveCounters {
    /// CG iterations recorded per submit after the first (one status readback each).
    pub batch: u64,
    pub cg_iterations: u64,
    pub iterations_recorded: u64,
    pub dispatches: u64,
    pub submits: u64,
    pub readbacks: u64,
    pub bytes: u64,
    /// Dispatches recorded after the solve converged, launched with no workgroups.
    #[serde(default)]
    pub dispatches_gated: u64,
    /// Submits that recorded as many iterations as the same round of the previous solve ran
    /// (the first of each round from the second solve on), and those iterations.
    #[serde(default)]
    pub hinted_submits: u64,
    #[serde(default)]
    pub hinted_iterations: u64,
}

impl SolveCounters {
    pub fn add(&mut self, o: &SolveCounters) {
        self.batch = self.batch.max(o.batch);
        self.cg_iterations += o.cg_iterations;
        self.iterations_recorded += o.iterations_recorded;
        self.dispatches += o.dispatches;
        self.submits += o.submits;
        self.readbacks += o.readbacks;
        self.bytes += o.bytes;
        self.dispatches_gated += o.dispatches_gated;
        self.hinted_submits += o.hinted_submits;
        self.hinted_iterations += o.hinted_iterations;
    }
}

/// What a global solve did.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct SolveInfo {
    /// Iterations of an iterative solver (0 for a direct solve).
    pub iterations: usize,
    /// Final relative residual, where known.
    pub residual: f64,
    /// Dispatches, submits, readbacks and bytes of a GPU solve.
    #[serde(default)]
    pub counters: SolveCounters,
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
    /// Bytes one iteration of an iterative global solve reads and writes, by kernel (from the
    /// array sizes); empty for a direct solve.
    fn bytes_by_kernel(&self) -> Vec<KernelBytes> {
        Vec::new()
    }
}

/// Bytes one CG iteration's kernel reads and writes, from the array sizes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KernelBytes {
    pub kernel: String,
    pub bytes: u64,
}
