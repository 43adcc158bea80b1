//! As-rigid-as-possible parameterization by local/global iteration (Liu, Zhang, Xu, Gotsman
//! and Gortler 2008): the local step fits a rotation `R_t` to each triangle's Jacobian, the
//! global step solves the Poisson system `L u = Σ_t c R_t Δx` with the cotangent Laplacian `L`
//! factored once. Each iteration can only lower `E = Σ_t A_t |J_t − R_t|²_F / Σ_t A_t`.
//!
//! Imports `super::{spec, options, iterative, lscm, tutte}`, `backend` (which picks the CPU or the
//! GPU) and `error`; never `gpu` itself, `atlas` or the CLI.
//!
//! ARAP does not prevent flips and may leave some (libigl's does too); use SLIM for flip-free
//! maps.
//!
//! The solver is precompute-then-solve (as libigl): build it once, then drive the iterations.
//! ```no_run
//! # use unfold::methods::{Prepared, Iterative, arap::{Arap, ArapOptions}};
//! # fn f(p: &Prepared, start: &[[f64; 2]]) -> unfold::Result<()> {
//! let mut arap = Arap::new(p, start, ArapOptions::default())?;
//! while let Some(step) = arap.step()? {
//!     if step.iteration == 10 { break } // progress, cancel, warm starts: the caller's choice
//! }
//! let uv = arap.uv()?;
//! # Ok(()) }
//! ```

use super::Prepared;
use super::iterative::History;
pub use super::iterative::{DEFAULT_TOL, Iterative, Stop};
use super::lscm::lscm;
pub use super::options::ArapOptions;
use super::options::{Backend, Init, UnwrapOptions};
use super::spec::{Ctx, Detail, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use super::tutte::tutte;
use crate::backend::{CpuArap, LocalGlobal, SolveInfo};
use crate::error::Error;
use crate::error::Result;

/// What one iteration did.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Step {
    /// 1-based iteration count.
    pub iteration: usize,
    /// Energy of the map before this iteration's global step (with its fitted rotations).
    pub energy_before: f64,
    pub solve: SolveInfo,
}

/// The ARAP solver object.
pub struct Arap {
    backend: Box<dyn LocalGlobal + Send>,
    history: History,
    n: usize,
    /// What each global step's solve did.
    solves: Vec<SolveInfo>,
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

    /// The solver on the backend `choice` picks ([`crate::backend::select`]).
    pub fn on_backend(
        p: &Prepared,
        start: &[[f64; 2]],
        opts: ArapOptions,
        choice: Backend,
    ) -> Result<Arap> {
        let fixed = Self::fixed_vertex(p, &opts);
        let backend =
            crate::backend::select::arap_backend(p, start, fixed, choice, opts.preconditioner)?;
        Arap::with_backend(backend, p.mesh.num_vertices(), opts)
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
            history: History::new(e0, opts.iterations, opts.tol),
            n,
            solves: Vec::new(),
        })
    }

    /// What each global step's solve did so far (CG iterations and GPU counters).
    pub fn solves(&self) -> &[SolveInfo] {
        &self.solves
    }

    pub fn backend_name(&self) -> String {
        self.backend.name()
    }

    /// Bytes one CG iteration moves, by kernel (GPU; empty on the CPU).
    pub fn bytes_by_kernel(&self) -> Vec<crate::backend::KernelBytes> {
        self.backend.bytes_by_kernel()
    }
    /// The current UVs.
    pub fn uv(&mut self) -> Result<Vec<[f64; 2]>> {
        let mut out = vec![[0.0; 2]; self.n];
        self.backend.read_uv(&mut out)?;
        Ok(out)
    }
}

impl Iterative for Arap {
    type Step = Step;

    /// One local + global iteration: the rotations fitted to the current UVs (by the previous
    /// local step) give the global step's right-hand side, then the new UVs get their rotations.
    fn step(&mut self) -> Result<Option<Step>> {
        if !self.history.may_step() {
            return Ok(None);
        }
        let before = self.history.energy();
        let solve = self.backend.global_step()?;
        self.solves.push(solve);
        let e = self.backend.local_step()?;
        let converged = self.history.below_tol(before, e) || e == 0.0;
        self.history.record(e, converged);
        Ok(Some(Step {
            iteration: self.history.iterations(),
            energy_before: before,
            solve,
        }))
    }
    fn history(&self) -> &History {
        &self.history
    }
    fn history_mut(&mut self) -> &mut History {
        &mut self.history
    }
}
/// ARAP from an LSCM or Tutte start, on the chosen backend, as a method.
pub struct ArapMethod;
pub static ARAP: ArapMethod = ArapMethod;

impl MethodSpec for ArapMethod {
    fn name(&self) -> &'static str {
        "arap"
    }
    fn help(&self) -> &'static str {
        "As-rigid-as-possible, local/global (Liu et al. 2008), from an LSCM or Tutte start"
    }
    fn label(&self) -> &'static str {
        "ARAP"
    }
    fn needs(&self, opts: &UnwrapOptions) -> Needs {
        Needs {
            one_boundary_loop: matches!(opts.init, Init::Tutte(_)),
            ..Needs::default()
        }
    }
    fn max_iterations(&self, opts: &UnwrapOptions) -> Option<usize> {
        Some(opts.arap.iterations)
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Own
    }
    /// The flip-free distortion minimiser.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Slim)
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let opts = ctx.opts;
        let mut detail = Detail::None;
        let start = match opts.init {
            Init::Lscm => {
                let l = lscm(p, ctx.pins)?;
                detail = Detail::Pins(l.pins);
                l.uv
            }
            Init::Tutte(w) => tutte(p, w, opts.boundary)?,
        };
        let arap_opts = ArapOptions {
            fixed_vertex: ctx.fixed_vertex,
            ..opts.arap
        };
        ctx.setup_done();
        let max = opts.arap.iterations;
        let run = |choice: Backend, ctx: &mut Ctx| -> Result<(Arap, Stop, Vec<[f64; 2]>)> {
            ctx.clock = std::time::Instant::now();
            let mut arap = Arap::on_backend(p, &start, arap_opts, choice)?;
            ctx.setup_done();
            let stop = arap.solve(max, |s, e| ctx.report(s.iteration, max, e))?;
            let uv = arap.uv()?;
            ctx.solve_done();
            Ok((arap, stop, uv))
        };
        let mut fallback = None;
        let (arap, stop, uv) = match run(opts.backend, ctx) {
            // Auto falls back to the CPU when the GPU fails (lost, out of memory, ...).
            Err(Error::Gpu(e)) if opts.backend == Backend::Auto => {
                fallback = Some(format!("the GPU failed ({e}); reran on the CPU"));
                run(Backend::Cpu, ctx)?
            }
            other => other?,
        };
        if stop == Stop::Cancelled {
            return Err(Error::Cancelled);
        }
        let (uv, injective) = if opts.arap.injective {
            let bo = super::bijective::BijectiveOptions::default();
            let max = bo.iterations;
            let (uv, r) = super::bijective::make_injective(p, uv, bo, |i, e| ctx.report(i, max, e))?;
            ctx.solve_done();
            (uv, Some(r))
        } else {
            (uv, None)
        };
        Ok(MethodOutput {
            injective,
            uv,
            iterations: arap.iterations(),
            energies: arap.energies().to_vec(),
            stop: Some(arap.stop_reason()),
            detail,
            backend: Some(arap.backend_name()),
            fallback,
            // Only a GPU solve has counters to report.
            global_steps: if arap.solves().iter().any(|s| s.counters.dispatches > 0) {
                arap.solves().to_vec()
            } else {
                Vec::new()
            },
            bytes_per_kernel: arap.bytes_by_kernel(),
            flip_repair: None,
            ..Default::default()
        })
    }
}
