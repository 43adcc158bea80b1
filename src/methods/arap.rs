//! As-rigid-as-possible parameterization by local/global iteration (Liu, Zhang, Xu, Gotsman
//! and Gortler 2008): the local step fits a rotation `R_t` to each triangle's Jacobian, the
//! global step solves the Poisson system `L u = Σ_t c R_t Δx` with the cotangent Laplacian `L`
//! factored once. Each iteration can only lower `E = Σ_t A_t |J_t − R_t|²_F / Σ_t A_t`.
//!
//! ARAP does not prevent flips and may leave some (libigl's does too); use SLIM for flip-free
//! maps.
//!
//! The solver is precompute-then-solve (as libigl): build it once, then drive the iterations.
//! ```no_run
//! # use unfold::methods::{Prepared, arap::{Arap, ArapOptions}};
//! # fn f(p: &Prepared, start: &[[f64; 2]]) -> unfold::Result<()> {
//! let mut arap = Arap::new(p, start, ArapOptions::default())?;
//! while let Some(step) = arap.step()? {
//!     if step.iteration == 10 { break } // progress, cancel, warm starts: the caller's choice
//! }
//! let uv = arap.uv()?;
//! # Ok(()) }
//! ```

use super::Prepared;
use crate::backend::{CpuArap, LocalGlobal, SolveInfo};
use crate::error::Result;

/// Default stopping threshold on the relative energy decrease `(E_{k-1} − E_k) / E_{k-1}`.
pub const DEFAULT_TOL: f64 = 1e-7;

/// Options of the ARAP iteration.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ArapOptions {
    /// Maximum number of iterations (default 100).
    pub iterations: usize,
    /// Stop when the relative energy decrease falls below this (default [`DEFAULT_TOL`]);
    /// 0 runs every iteration.
    pub tol: f64,
    /// The vertex kept at its start position; `None` picks the first boundary vertex (or 0).
    pub fixed_vertex: Option<u32>,
}

impl Default for ArapOptions {
    fn default() -> Self {
        ArapOptions {
            iterations: 100,
            tol: DEFAULT_TOL,
            fixed_vertex: None,
        }
    }
}

/// What one iteration did.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Step {
    /// 1-based iteration count.
    pub iteration: usize,
    /// Energy of the map before this iteration's global step (with its fitted rotations).
    pub energy_before: f64,
    pub solve: SolveInfo,
}

/// Why the iteration ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    Running,
    MaxIterations,
    Converged,
    Cancelled,
}

/// The ARAP solver object.
pub struct Arap {
    backend: Box<dyn LocalGlobal + Send>,
    opts: ArapOptions,
    /// `energies[k]` is the energy after `k` iterations (`energies[0]` of the start map).
    energies: Vec<f64>,
    iteration: usize,
    stop: Stop,
    n: usize,
}

impl Arap {
    /// The vertex kept fixed: the option's, else the first boundary vertex, else 0.
    pub fn fixed_vertex(p: &Prepared, opts: &ArapOptions) -> u32 {
        opts.fixed_vertex
            .or_else(|| p.topo.boundary_loops.first().map(|l| l[0]))
            .unwrap_or(0)
    }

    /// Builds the CPU reference solver: precomputes and factors once.
    pub fn new(p: &Prepared, start: &[[f64; 2]], opts: ArapOptions) -> Result<Arap> {
        let fixed = Self::fixed_vertex(p, &opts);
        let backend = CpuArap::new(p, start, fixed)?;
        Arap::with_backend(Box::new(backend), p.mesh.num_vertices(), opts)
    }

    /// A solver on a given backend whose UVs already hold the start map.
    pub fn with_backend(
        mut backend: Box<dyn LocalGlobal + Send>,
        n: usize,
        opts: ArapOptions,
    ) -> Result<Arap> {
        let e0 = backend.local_step()?;
        Ok(Arap {
            backend,
            opts,
            energies: vec![e0],
            iteration: 0,
            stop: Stop::Running,
            n,
        })
    }

    /// Runs one local + global iteration; `None` once the iteration has stopped.
    pub fn step(&mut self) -> Result<Option<Step>> {
        if self.stop != Stop::Running {
            return Ok(None);
        }
        if self.iteration >= self.opts.iterations {
            self.stop = Stop::MaxIterations;
            return Ok(None);
        }
        // Rotations for the current UVs were fitted by the previous local step.
        let before = self.last_energy();
        let solve = self.backend.global_step()?;
        let e = self.backend.local_step()?;
        self.iteration += 1;
        self.energies.push(e);
        if self.opts.tol > 0.0 && before > 0.0 && (before - e) / before < self.opts.tol {
            self.stop = Stop::Converged;
        } else if self.iteration >= self.opts.iterations {
            self.stop = Stop::MaxIterations;
        }
        if e == 0.0 {
            self.stop = Stop::Converged;
        }
        Ok(Some(Step {
            iteration: self.iteration,
            energy_before: before,
            solve,
        }))
    }

    /// Runs up to `n` more iterations; `progress` sees every step and may cancel by returning
    /// `false`. Returns why the run stopped.
    pub fn solve(
        &mut self,
        n: usize,
        mut progress: impl FnMut(&Step, f64) -> bool,
    ) -> Result<Stop> {
        for _ in 0..n {
            match self.step()? {
                Some(s) => {
                    if !progress(&s, self.last_energy()) {
                        self.stop = Stop::Cancelled;
                        return Ok(Stop::Cancelled);
                    }
                }
                None => break,
            }
        }
        Ok(if self.stop == Stop::Running {
            Stop::MaxIterations
        } else {
            self.stop
        })
    }

    /// The latest energy (`energies` always holds the start map's at least).
    fn last_energy(&self) -> f64 {
        self.energies.last().copied().unwrap_or(f64::NAN)
    }

    /// Energy after each iteration, starting with the start map's.
    pub fn energies(&self) -> &[f64] {
        &self.energies
    }
    pub fn energy(&self) -> f64 {
        self.last_energy()
    }
    pub fn iterations(&self) -> usize {
        self.iteration
    }
    pub fn stop_reason(&self) -> Stop {
        self.stop
    }
    pub fn backend_name(&self) -> String {
        self.backend.name()
    }
    /// The current UVs.
    pub fn uv(&mut self) -> Result<Vec<[f64; 2]>> {
        let mut out = vec![[0.0; 2]; self.n];
        self.backend.read_uv(&mut out)?;
        Ok(out)
    }
}
