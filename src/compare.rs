//! `unfold compare`: the same ARAP run on the CPU reference and on the GPU, from one start map
//! computed once on the CPU, with a per-stage equivalence report. Users run it to certify a GPU
//! and driver against the f64 reference.
//!
//! Imports `align`, `backend`, `distortion`, `gpu`, `methods`, `solve` and `error` (it is built
//! with the `gpu` feature only); never `atlas`, `unwrap` or the CLI, which imports it.

use std::time::Instant;

use crate::align::{Fit, align, bbox_diagonal};
use crate::backend::LocalGlobal;
use crate::backend::cpu::{ArapSystem, CpuArap, opposite_edges};
use crate::distortion::{jacobian, metrics};
use crate::error::{Error, MeshErrorKind, Result};
use crate::gpu::GpuContext;
use crate::gpu::arap::GpuArap;
use crate::gpu::triangle_metrics::{self as gd, DistortionInputs};
use crate::methods::arap::{Arap, ArapOptions};
use crate::methods::lscm::lscm;
use crate::methods::{Iterative, Prepared};
use crate::solve::Cholesky;

/// Largest absolute and relative difference of one stage.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct Diff {
    pub max_abs: f64,
    pub max_rel: f64,
}

impl Diff {
    fn add(&mut self, abs: f64, scale: f64) {
        self.max_abs = self.max_abs.max(abs);
        if scale > 0.0 {
            self.max_rel = self.max_rel.max(abs / scale);
        }
    }
}

/// The equivalence report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CompareReport {
    pub adapter: String,
    pub vertices: usize,
    pub triangles: usize,
    pub iterations: usize,
    /// Jacobians of the start map (relative to ‖J‖_F per triangle).
    pub jacobians: Diff,
    /// Rotation angles of the first local step, radians (relative: `dθ · r / ‖S‖_F`).
    pub rotations: Diff,
    /// Right-hand side of the first global step (relative to the row's `Σ |q|`).
    pub rhs: Diff,
    /// Solution of the first global step (relative to the bounding-box diagonal).
    pub solve: Diff,
    pub cg_iterations_first_step: usize,
    pub energy_cpu: Vec<f64>,
    pub energy_gpu: Vec<f64>,
    /// `|E_gpu − E_cpu| / E_cpu` after the last iteration.
    pub energy_rel_diff: f64,
    /// Final UV deviation after rigid alignment over the bounding-box diagonal.
    pub uv_deviation: f64,
    /// Conditioning of the run itself: the same CPU run from the start map rounded to f32, its
    /// UV deviation from the CPU run after rigid alignment over the diagonal. A GPU deviation
    /// near this figure is at the limit an f32-sized perturbation allows.
    pub cpu_f32_start_deviation: f64,
    pub flipped_cpu: usize,
    pub flipped_gpu: usize,
    /// Setup plus iterations on each side (the start map not included).
    pub time_cpu_s: f64,
    pub time_gpu_s: f64,
    /// The LSCM start map, computed once on the CPU for both sides.
    pub start_s: f64,
    /// CPU: system assembly and Cholesky factorisation; GPU: assembly, upload and pipelines.
    pub setup_cpu_s: f64,
    pub setup_gpu_s: f64,
    /// The iterations alone (energies of the final map included).
    pub iterations_cpu_s: f64,
    pub iterations_gpu_s: f64,
    /// The CG stopping target the GPU ran with (`‖r‖ ≤ tol ‖b‖`).
    pub cg_tol: f32,
    /// Dispatches per kernel pass (above 1 where arrays exceed the largest storage binding).
    pub gpu_splits: crate::gpu::arap::Splits,
    /// The GPU CG's preconditioner as it ran (Jacobi where the hierarchy does not fit the
    /// device's bindings) and the dispatches of one of its iterations.
    pub preconditioner: crate::backend::Preconditioner,
    pub dispatches_per_cg_iteration: usize,
    /// Bytes one CG iteration reads and writes (from the array sizes).
    pub bytes_per_cg_iteration: u64,
    /// The same by kernel: `spmv`, `cg vectors` (the updates and reductions), and each
    /// V-cycle step by entry and level (`vcycle jacobi L0`, ...); they sum to the above.
    pub bytes_per_kernel: Vec<crate::backend::KernelBytes>,
    /// The GPU run's global steps, each: CG iterations (every refinement round), iterations
    /// recorded, dispatches, submits, status readbacks, bytes.
    pub gpu_steps: Vec<crate::gpu::pcg::Counters>,
    /// Their sum.
    pub gpu_total: crate::gpu::pcg::Counters,
    /// The CG's projected time on a device of the stated launch cost and bandwidth.
    pub projected: Projection,
    /// GPU time per phase over the whole run, and CG iterations.
    pub gpu_phases: crate::gpu::arap::PhaseTimes,
    /// The acceptance test of a GPU against the reference: energy within 0.5% + 1e-7, flips
    /// within max(2, 1%), UV deviation below 1e-3 of the diagonal.
    pub pass: bool,
}

impl CompareReport {
    /// The report as `unfold compare` prints it, `name` the mesh.
    pub fn summary(&self, name: &str) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{}: {} vertices, {} triangles, ARAP {} iterations from one LSCM start",
            name, self.vertices, self.triangles, self.iterations
        );
        let _ = writeln!(out, "  adapter      {}", self.adapter);
        let _ = writeln!(out, "  stage        max abs     max rel");
        for (name, d) in [
            ("jacobians", self.jacobians),
            ("rotations", self.rotations),
            ("rhs", self.rhs),
            ("global solve", self.solve),
        ] {
            let _ = writeln!(out, "  {name:<12} {:<11.3e} {:.3e}", d.max_abs, d.max_rel);
        }
        let _ = writeln!(
            out,
            "  CG iterations in the first global step: {}",
            self.cg_iterations_first_step
        );
        let (ec, eg) = (
            self.energy_cpu.last().copied().unwrap_or(0.0),
            self.energy_gpu.last().copied().unwrap_or(0.0),
        );
        let _ = writeln!(
            out,
            "  energy       cpu {ec:.8}  gpu {eg:.8}  (rel diff {:.2e})",
            self.energy_rel_diff
        );
        let _ = writeln!(
            out,
            "  flipped      cpu {}  gpu {}",
            self.flipped_cpu, self.flipped_gpu
        );
        let _ = writeln!(
            out,
            "  UV deviation after rigid alignment: {:.2e} of the bounding-box diagonal",
            self.uv_deviation
        );
        let _ = writeln!(
            out,
            "  conditioning: the CPU from the f32-rounded start deviates {:.2e}",
            self.cpu_f32_start_deviation
        );
        let _ = writeln!(
            out,
            "  time         cpu {:.3} s  gpu {:.3} s  (setup cpu {:.3} s, gpu {:.3} s; LSCM start {:.3} s)",
            self.time_cpu_s, self.time_gpu_s, self.setup_cpu_s, self.setup_gpu_s, self.start_s
        );
        let ph = self.gpu_phases;
        let it = self.iterations.max(1) as f64;
        let _ = writeln!(
            out,
            "  gpu per iteration: local {:.2} ms, rhs {:.2} ms, CG {:.2} ms ({:.1} CG iterations), readback {:.2} ms",
            1e3 * ph.local / (it + 1.0),
            1e3 * ph.rhs / it,
            1e3 * ph.cg / it,
            ph.cg_iterations as f64 / ph.global_steps.max(1) as f64,
            1e3 * ph.readback / (it + 1.0)
        );
        let _ = writeln!(
            out,
            "  gpu counters: {} CG iterations, {} dispatches ({} an iteration, {} gated), {} submits, {} readbacks, {:.2} GB; projected {:.4} s at {} µs a dispatch and {} TB/s",
            self.gpu_total.cg_iterations,
            self.gpu_total.dispatches,
            self.dispatches_per_cg_iteration,
            self.gpu_total.dispatches_gated,
            self.gpu_total.submits,
            self.gpu_total.readbacks,
            self.gpu_total.bytes as f64 / 1e9,
            self.projected.seconds,
            self.projected.dispatch_s * 1e6,
            self.projected.bytes_per_s / 1e12
        );
        let _ = writeln!(
            out,
            "  verdict      {}",
            if self.pass { "PASS" } else { "FAIL" }
        );
        out
    }
}

/// A projected CG time: `dispatches · dispatch_s + bytes / bandwidth` (launch-bound and
/// bandwidth-bound parts added; defaults 5 µs a dispatch, 2.5 TB/s, to be replaced by
/// measured values).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Projection {
    pub dispatch_s: f64,
    pub bytes_per_s: f64,
    pub seconds: f64,
}

impl Projection {
    pub fn of(c: &crate::gpu::pcg::Counters, dispatch_s: f64, bytes_per_s: f64) -> Projection {
        Projection {
            dispatch_s,
            bytes_per_s,
            seconds: c.dispatches as f64 * dispatch_s + c.bytes as f64 / bytes_per_s,
        }
    }
}

/// What to compare.
#[derive(Debug, Clone, Copy)]
pub struct CompareOptions {
    /// ARAP iterations on each side.
    pub iterations: usize,
    /// The GPU CG's relative residual target ([`crate::gpu::pcg::DEFAULT_TOL`] by default).
    pub cg_tol: f32,
    /// The GPU CG's preconditioner.
    pub preconditioner: crate::backend::Preconditioner,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            iterations: 100,
            cg_tol: crate::gpu::pcg::DEFAULT_TOL,
            preconditioner: crate::backend::Preconditioner::Multigrid,
        }
    }
}

/// Runs the comparison on a single-component disk-like mesh.
pub fn compare(
    p: &Prepared,
    ctx: &'static GpuContext,
    opts: &CompareOptions,
) -> Result<CompareReport> {
    let iterations = opts.iterations;
    if p.topo.components.len() != 1 {
        return Err(Error::Invalid(format!(
            "compare needs one connected component; the mesh has {}",
            p.topo.components.len()
        )));
    }
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    let t_start = Instant::now();
    let start = lscm(p, None)?.uv;
    let start_s = t_start.elapsed().as_secs_f64();
    let fixed = p.topo.boundary_loops[0][0];
    let o = start[fixed as usize];
    let shifted: Vec<[f64; 2]> = start.iter().map(|x| [x[0] - o[0], x[1] - o[1]]).collect();
    let uv32: Vec<[f32; 2]> = shifted.iter().map(|x| [x[0] as f32, x[1] as f32]).collect();
    let nt = p.mesh.num_triangles();

    // Stage 1: Jacobians, on the fixed-point start as the GPU path stores it.
    let lim = crate::gpu::segments::Limits::of(ctx);
    let mut gpu = GpuArap::preconditioned(ctx, p, &start, fixed, &lim, opts.preconditioner)?;
    gpu.set_tolerance(opts.cg_tol);
    let fx = gpu.fixed();
    let mut jacobians = Diff::default();
    let g = gd::run_with_limits(
        ctx,
        &DistortionInputs::new(&p.mesh, &p.frames),
        &fx.encode_uv(&shifted),
        fx,
        &crate::gpu::segments::Limits::of(ctx),
    )?;
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        let Some(j) = jacobian(&p.frames, t, tri.map(|v| shifted[v as usize])) else {
            continue;
        };
        let gj = g.jac[t];
        let d = ((gj[0] as f64 - j[0][0]).powi(2)
            + (gj[1] as f64 - j[0][1]).powi(2)
            + (gj[2] as f64 - j[1][0]).powi(2)
            + (gj[3] as f64 - j[1][1]).powi(2))
        .sqrt();
        let n = (j[0][0].powi(2) + j[0][1].powi(2) + j[1][0].powi(2) + j[1][1].powi(2)).sqrt();
        jacobians.add(d, n);
    }

    // Stages 2–4 on one local + global step.
    let sys = ArapSystem::new(p, &shifted, fixed)?;
    let dx = opposite_edges(&p.frames);
    gpu.local_step()?;
    let info = gpu.global_step()?;
    let (b32, x_gpu) = (gpu.read_rhs()?, gpu.read_solution()?);
    let mut rotations = Diff::default();
    let mut q64 = vec![[[0.0; 2]; 3]; nt];
    // The local step as the ARAP path runs it: on the fixed-point start.
    let rot_gpu = crate::gpu::local_step::run_fixed(
        ctx,
        &crate::gpu::local_step::LocalInputs::from_prepared(p),
        &fx.encode_uv(&shifted),
        fx,
    )?;
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        let (r, _, q) = CpuArap::fit_reference(*tri, &dx[t], &p.cot.w[t], &shifted);
        q64[t] = q;
        let th = r[1][0].atan2(r[0][0]);
        let tg = (rot_gpu.rot[t][1] as f64).atan2(rot_gpu.rot[t][0] as f64);
        let d = (th - tg).abs().min(std::f64::consts::TAU - (th - tg).abs());
        // Relative: the angle is determined to ~‖S‖/r; r/‖S‖ = 1 for well-shaped fits.
        rotations.add(d, 1.0);
    }
    let mut rhs = Diff::default();
    let mut b64 = faer::Mat::<f64>::zeros(sys.layout.free, 2);
    for (r, &v) in sys.free_vertex.iter().enumerate() {
        let v = v as usize;
        let mut acc = sys.pinned_rhs[r];
        let mut mag = 0.0;
        for &c in &sys.vt_idx[sys.vt_off[v] as usize..sys.vt_off[v + 1] as usize] {
            let (t, k) = (c as usize / 3, c as usize % 3);
            let (a, d) = (q64[t][(k + 1) % 3], q64[t][(k + 2) % 3]);
            acc[0] += a[0] - d[0];
            acc[1] += a[1] - d[1];
            mag += a[0].hypot(a[1]) + d[0].hypot(d[1]);
        }
        b64[(r, 0)] = acc[0];
        b64[(r, 1)] = acc[1];
        rhs.add(
            (acc[0] - b32[r][0] as f64).hypot(acc[1] - b32[r][1] as f64),
            mag,
        );
    }
    let mut m = sys.matrix.clone();
    let (chol, _) = Cholesky::new_regularized(&mut m)?;
    chol.solve_in_place(b64.as_mut());
    let diag = bbox_diagonal(&shifted);
    let mut solve = Diff::default();
    for r in 0..sys.layout.free {
        solve.add(
            (b64[(r, 0)] - x_gpu[r][0]).hypot(b64[(r, 1)] - x_gpu[r][1]),
            diag,
        );
    }
    drop(gpu);

    // Full runs.
    let opts_cg_tol = opts.cg_tol;
    let opts = ArapOptions {
        iterations,
        tol: 0.0,
        fixed_vertex: Some(fixed),
        preconditioner: opts.preconditioner,
        injective: false,
    };
    let t0 = Instant::now();
    let mut cpu = Arap::new(p, &start, opts)?;
    let setup_cpu_s = t0.elapsed().as_secs_f64();
    cpu.solve(iterations, |_, _| true)?;
    let uv_cpu = cpu.uv()?;
    let time_cpu_s = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    // The GPU run drives the backend directly (the same order as `Arap::step`) to keep its
    // phase timings.
    let mut g = GpuArap::preconditioned(ctx, p, &start, fixed, &lim, opts.preconditioner)?;
    g.set_tolerance(opts_cg_tol);
    let setup_gpu_s = t1.elapsed().as_secs_f64();
    let mut energy_gpu = vec![g.local_step()?];
    for _ in 0..iterations {
        g.global_step()?;
        energy_gpu.push(g.local_step()?);
    }
    let t_read = Instant::now();
    let mut uv_gpu = vec![[0.0; 2]; p.mesh.num_vertices()];
    g.read_uv(&mut uv_gpu)?;
    let mut gpu_phases = g.times();
    let gpu_splits = g.splits();
    let dispatches_per_cg_iteration = g.dispatches_per_cg_iteration();
    let preconditioner = g.preconditioner();
    let bytes_per_cg_iteration = g.bytes_per_cg_iteration();
    let bytes_per_kernel = crate::backend::LocalGlobal::bytes_by_kernel(&g);
    let gpu_steps = g.step_counters().to_vec();
    let mut gpu_total = crate::gpu::pcg::Counters::default();
    gpu_steps.iter().for_each(|c| gpu_total.add(c));
    gpu_phases.readback += t_read.elapsed().as_secs_f64();
    let time_gpu_s = t1.elapsed().as_secs_f64();
    // The CPU again, from the start rounded to f32 (relative to the fixed vertex): how far an
    // f32-sized perturbation of the input moves the result.
    let rounded: Vec<[f64; 2]> = uv32
        .iter()
        .map(|x| [x[0] as f64 + o[0], x[1] as f64 + o[1]])
        .collect();
    let mut cpu32 = Arap::new(p, &rounded, opts)?;
    cpu32.solve(iterations, |_, _| true)?;
    let cpu_f32_start_deviation = align(&cpu32.uv()?, &uv_cpu, Fit::Rigid).max_deviation
        / bbox_diagonal(&uv_cpu).max(f64::MIN_POSITIVE);
    let mc = metrics(&p.mesh, &p.topo, &p.frames, &uv_cpu);
    let mg = metrics(&p.mesh, &p.topo, &p.frames, &uv_gpu);
    let uv_deviation = align(&uv_gpu, &uv_cpu, Fit::Rigid).max_deviation
        / bbox_diagonal(&uv_cpu).max(f64::MIN_POSITIVE);
    let energy_rel_diff =
        (mg.arap_energy - mc.arap_energy).abs() / mc.arap_energy.max(f64::MIN_POSITIVE);
    let pass = (mg.arap_energy - mc.arap_energy).abs() <= 0.005 * mc.arap_energy + 1e-7
        && mg.flipped.abs_diff(mc.flipped) <= 2usize.max(mc.flipped / 100)
        && uv_deviation < 1e-3;
    Ok(CompareReport {
        adapter: ctx.describe(),
        vertices: p.mesh.num_vertices(),
        triangles: nt,
        iterations,
        jacobians,
        rotations,
        rhs,
        solve,
        cg_iterations_first_step: info.iterations,
        energy_cpu: cpu.energies().to_vec(),
        energy_gpu,
        gpu_phases,
        energy_rel_diff,
        uv_deviation,
        cpu_f32_start_deviation,
        flipped_cpu: mc.flipped,
        flipped_gpu: mg.flipped,
        time_cpu_s,
        time_gpu_s,
        start_s,
        setup_cpu_s,
        setup_gpu_s,
        iterations_cpu_s: time_cpu_s - setup_cpu_s,
        iterations_gpu_s: time_gpu_s - setup_gpu_s,
        cg_tol: opts_cg_tol,
        gpu_splits,
        preconditioner,
        dispatches_per_cg_iteration,
        bytes_per_cg_iteration,
        bytes_per_kernel,
        projected: Projection::of(&gpu_total, 5e-6, 2.5e12),
        gpu_steps,
        gpu_total,
        pass,
    })
}
