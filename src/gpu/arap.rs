//! ARAP local/global on the GPU: the same algorithm as the CPU reference
//! ([`crate::backend::CpuArap`]), with the local step, the right-hand-side gather and a
//! Jacobi-PCG global solve (warm-started from the previous solution) as WGSL kernels in f32.
//!
//! Precision: UVs are stored relative to the fixed vertex (so the pinned term vanishes and
//! coordinates stay near the origin); the CG's true residual is evaluated in difference form
//! ([`super::residual`]), so its rounding noise scales with the edge lengths, not with the
//! coordinates; the per-triangle energies are summed on the host in f64.
//!
//! `GpuArap` assembles the kernels ([`LocalStep`], [`Gather`], [`Pcg`]) and submits them; the
//! solve's dispatch sequence is in [`super::pcg`]. Imports `gpu::` siblings, `backend::`,
//! `methods::Prepared` and `error`.

use super::GpuContext;
use super::buffers;
use super::fixed::Fixed;
use super::local_step::{LocalBinding, LocalInputs, LocalStep};
use super::pcg::{self, Pcg, Preconditioner};
use super::program;
use super::rhs::{Gather, GatherBinding, Incidence};
use super::segments::Limits;
use super::spmv::Csr;
use super::vcycle::Hierarchy;
use crate::backend::ArapSystem;
use crate::backend::{LocalGlobal, SolveInfo};
use crate::error::Result;
use crate::methods::Prepared;
use crate::solve::multigrid::{Multigrid, MultigridOptions};

/// How many dispatches one pass of each kernel takes: 1 each unless arrays exceed the largest
/// storage binding and are bound a range at a time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Splits {
    pub triangle_ranges: usize,
    pub csr_row_ranges: usize,
    pub gather_dispatches: usize,
}

/// Wall-clock seconds spent per phase (each phase ends with a wait, so they add up).
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct PhaseTimes {
    pub local: f64,
    pub rhs: f64,
    /// CG including its status readbacks and the scatter of the solution.
    pub cg: f64,
    /// Energy readbacks.
    pub readback: f64,
    pub cg_iterations: usize,
    pub global_steps: usize,
    /// Building the multigrid hierarchy on the CPU (0 with Jacobi).
    pub multigrid_setup: f64,
}

pub struct GpuArap {
    ctx: &'static GpuContext,
    local: LocalStep,
    local_b: LocalBinding,
    gather: Gather,
    gather_b: GatherBinding,
    pcg: Pcg,
    uv: wgpu::Buffer,
    b: wgpu::Buffer,
    n_free: usize,
    fixed: Fixed,
    /// Vertex of each free row.
    row_vertex: Vec<u32>,
    splits: Splits,
    n_vertices: usize,
    n_tri: usize,
    origin: [f64; 2],
    inv_area: f64,
    tol: f32,
    times: PhaseTimes,
    /// Counters of each global step so far.
    steps: Vec<pcg::Counters>,
    /// The preconditioner the CG runs with.
    preconditioner: Preconditioner,
}

impl GpuArap {
    /// Uploads the mesh and the start map to `ctx`'s device (binding limits from
    /// [`Limits::of`]).
    pub fn new(
        ctx: &'static GpuContext,
        p: &Prepared,
        start: &[[f64; 2]],
        fixed: u32,
    ) -> Result<GpuArap> {
        GpuArap::with_limits(ctx, p, start, fixed, &Limits::of(ctx))
    }

    /// As [`GpuArap::new`], with arrays larger than `lim.binding` bytes bound a range at a
    /// time ([`super::segments`]); the arithmetic and its order do not change.
    pub fn with_limits(
        ctx: &'static GpuContext,
        p: &Prepared,
        start: &[[f64; 2]],
        fixed: u32,
        lim: &Limits,
    ) -> Result<GpuArap> {
        GpuArap::preconditioned(ctx, p, start, fixed, lim, Preconditioner::Jacobi)
    }

    /// As [`GpuArap::with_limits`], with the CG preconditioned by `pre` (the multigrid
    /// hierarchy of the system built here, once, on the CPU).
    pub fn preconditioned(
        ctx: &'static GpuContext,
        p: &Prepared,
        start: &[[f64; 2]],
        fixed: u32,
        lim: &Limits,
        pre: Preconditioner,
    ) -> Result<GpuArap> {
        let n = p.mesh.num_vertices();
        if fixed as usize >= n || start.len() != n {
            return Err(crate::Error::Invalid(
                "GPU ARAP: start map or fixed vertex out of range".into(),
            ));
        }
        let origin = start[fixed as usize];
        let shifted: Vec<[f64; 2]> = start
            .iter()
            .map(|x| [x[0] - origin[0], x[1] - origin[1]])
            .collect();
        let sys = ArapSystem::new(p, &shifted, fixed)?;
        let csr = Csr::from_lower(sys.matrix.as_ref());
        let inc = Incidence::new(&sys);
        let nf = sys.layout.free as u32;
        // Fixed point for UVs up to 2^20 times the start map's or the surface's extent.
        let extent = shifted
            .iter()
            .map(|x| x[0].abs().max(x[1].abs()))
            .fold(bbox_extent(&p.mesh.positions), f64::max);
        let fx = Fixed::for_extent(extent);
        let pinned: Vec<[f32; 2]> = sys
            .pinned_rhs
            .iter()
            .map(|x| [x[0] as f32, x[1] as f32])
            .collect();

        let local = LocalStep::new(ctx)?;
        let uv = buffers::storage(ctx, "uv", &fx.encode_uv(&shifted))?;
        // Per-vertex and per-row vectors bind whole.
        lim.check_whole("per-vertex UVs", 16 * n as u64)?;
        let local_b = local.bind(ctx, &LocalInputs::from_prepared(p), &uv, fx, lim)?;
        let b = buffers::storage_zeroed::<[f32; 2]>(ctx, "b", nf as usize)?;
        let t = std::time::Instant::now();
        let mg = match pre {
            Preconditioner::Jacobi => None,
            Preconditioner::Multigrid => Some(Hierarchy::of(&Multigrid::new(
                sys.matrix.as_ref(),
                MultigridOptions::default(),
            )?)),
        };
        // The V-cycle binds every array whole: past the device's largest binding (not the
        // lowered one of `lim`, so that splitting the other kernels' arrays never changes the
        // preconditioner), the CG keeps Jacobi, and `preconditioner()` says so.
        let mg =
            mg.filter(|h| h.largest_array_bytes() <= ctx.limits.max_storage_buffer_binding_size);
        let used = if mg.is_some() {
            Preconditioner::Multigrid
        } else {
            Preconditioner::Jacobi
        };
        let setup = t.elapsed().as_secs_f64();
        let pcg = Pcg::preconditioned(ctx, &csr, &uv, &b, fixed, fx, lim, mg.as_ref())?;
        let gather = Gather::new(ctx)?;
        let n_tri = p.mesh.num_triangles();
        let gather_b = gather.bind(ctx, &inc, &pinned, &local_b.q, n_tri as u32, &b, lim)?;
        let splits = Splits {
            triangle_ranges: local_b.segments(),
            csr_row_ranges: pcg.csr_row_ranges(),
            gather_dispatches: gather_b.dispatches(),
        };
        Ok(GpuArap {
            ctx,
            local,
            local_b,
            gather,
            gather_b,
            pcg,
            uv,
            b,
            n_free: nf as usize,
            fixed: fx,
            row_vertex: inc.row_vertex,
            splits,
            n_vertices: n,
            n_tri,
            origin,
            inv_area: if sys.total_area > 0.0 {
                1.0 / sys.total_area
            } else {
                0.0
            },
            tol: pcg::DEFAULT_TOL,
            times: PhaseTimes {
                multigrid_setup: setup,
                ..Default::default()
            },
            steps: Vec::new(),
            preconditioner: used,
        })
    }

    /// Dispatches per kernel pass (more than 1 where arrays were split to fit a binding).
    pub fn splits(&self) -> Splits {
        self.splits
    }

    /// The preconditioner the CG runs with: Jacobi where the multigrid hierarchy was asked for
    /// but does not fit the device's bindings.
    pub fn preconditioner(&self) -> Preconditioner {
        self.preconditioner
    }

    /// The CG's gate: live indirect-dispatch slots and their full sizes (tests).
    pub fn gate_state(&self) -> Result<super::gate::GateState> {
        self.pcg.gate_state(self.ctx)
    }

    /// Dispatches of one CG iteration.
    pub fn dispatches_per_cg_iteration(&self) -> usize {
        self.pcg.dispatches_per_iteration()
    }

    /// Counters of each global step so far (CG iterations, dispatches, submits, readbacks,
    /// bytes).
    pub fn step_counters(&self) -> &[pcg::Counters] {
        &self.steps
    }

    /// Bytes one CG iteration reads and writes (from the sizes).
    pub fn bytes_per_cg_iteration(&self) -> u64 {
        self.pcg.bytes_per_iteration()
    }

    /// Time spent per phase so far.
    pub fn times(&self) -> PhaseTimes {
        self.times
    }

    /// The CG stopping target (relative residual per column).
    pub fn set_tolerance(&mut self, tol: f32) {
        self.tol = tol;
    }
}

impl LocalGlobal for GpuArap {
    /// `spmv`, `cg vectors` (the updates and reductions), each V-cycle step by entry and
    /// level (`vcycle jacobi L0`, ...).
    fn bytes_by_kernel(&self) -> Vec<crate::backend::KernelBytes> {
        self.pcg
            .bytes_by_kernel()
            .iter()
            .map(|(kernel, bytes)| crate::backend::KernelBytes {
                kernel: kernel.clone(),
                bytes: *bytes,
            })
            .collect()
    }

    fn local_step(&mut self) -> Result<f64> {
        let t = std::time::Instant::now();
        program::submit(self.ctx, "local step", |pass| {
            self.local.encode(pass, &self.local_b)
        })?;
        self.ctx.wait("local step")?;
        self.times.local += t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let e: Vec<f32> = buffers::read(self.ctx, &self.local_b.energy, self.n_tri)?;
        self.times.readback += t.elapsed().as_secs_f64();
        Ok(e.iter().map(|&x| x as f64).sum::<f64>() * self.inv_area)
    }

    fn global_step(&mut self) -> Result<SolveInfo> {
        let t = std::time::Instant::now();
        program::submit(self.ctx, "rhs", |pass| {
            self.gather.encode(pass, &self.gather_b)
        })?;
        self.ctx.wait("rhs")?;
        self.times.rhs += t.elapsed().as_secs_f64();
        let t_cg = std::time::Instant::now();
        let solve = self.pcg.solve(self.ctx, self.tol)?;
        self.times.cg += t_cg.elapsed().as_secs_f64();
        self.times.cg_iterations += solve.iterations as usize;
        self.times.global_steps += 1;
        self.steps.push(solve.counters);
        let mail = solve.mail;
        let rel = |c: usize| {
            if mail.bb[c] > 0.0 {
                (mail.rr[c] / mail.bb[c]).sqrt() as f64
            } else {
                0.0
            }
        };
        Ok(SolveInfo {
            iterations: solve.iterations as usize,
            residual: rel(0).max(rel(1)),
            counters: solve.counters,
        })
    }

    fn energy(&mut self) -> Result<f64> {
        self.local_step()
    }

    fn read_uv(&mut self, out: &mut [[f64; 2]]) -> Result<()> {
        let uv: Vec<[u32; 4]> = buffers::read(self.ctx, &self.uv, self.n_vertices)?;
        for (o, u) in out.iter_mut().zip(self.fixed.decode_uv(&uv)) {
            *o = [u[0] + self.origin[0], u[1] + self.origin[1]];
        }
        Ok(())
    }

    fn name(&self) -> String {
        format!("gpu ({})", self.ctx.describe())
    }
}

impl GpuArap {
    /// The current solution of the free rows (relative to the fixed vertex), from the
    /// fixed-point UVs (test hook).
    #[doc(hidden)]
    pub fn read_solution(&self) -> Result<Vec<[f64; 2]>> {
        let uv: Vec<[u32; 4]> = buffers::read(self.ctx, &self.uv, self.n_vertices)?;
        let uv = self.fixed.decode_uv(&uv);
        Ok(self.row_vertex.iter().map(|&v| uv[v as usize]).collect())
    }

    /// The fixed-point format of the UVs.
    pub fn fixed(&self) -> Fixed {
        self.fixed
    }
    /// The right-hand side of the last global step (test hook).
    #[doc(hidden)]
    pub fn read_rhs(&self) -> Result<Vec<[f32; 2]>> {
        buffers::read(self.ctx, &self.b, self.n_free)
    }
    /// The per-triangle rotated edges `q` of the last local step (test hook).
    #[doc(hidden)]
    pub fn read_q(&self) -> Result<Vec<[f32; 2]>> {
        buffers::read(self.ctx, &self.local_b.q, 3 * self.n_tri)
    }
}

/// Largest absolute coordinate of `pos` (the scale of an isometric flattening).
fn bbox_extent(pos: &[[f64; 3]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in pos {
        for c in 0..3 {
            lo[c] = lo[c].min(x[c]);
            hi[c] = hi[c].max(x[c]);
        }
    }
    (0..3)
        .map(|c| hi[c] - lo[c])
        .filter(|d| d.is_finite())
        .fold(0.0, f64::max)
}
