//! Host side of `shaders/pcg.wgsl`: the on-GPU conjugate gradient (Hestenes and Stiefel
//! 1952) of the ARAP global step, preconditioned by Jacobi or by a multigrid V-cycle (flexible
//! CG), [`Pcg`]: its buffers, its dispatch sequence with `spmv.wgsl`, `residual.wgsl` and
//! `vcycle.wgsl` (start; K iterations per submit, the first submit of a round as many as that
//! round ran last time, each followed by one status readback; the iterations after
//! convergence dispatched through a [`Gate`] with no workgroups; restarts from the true
//! residual), and its f32 CPU mirror. Imports only `gpu::` siblings below `arap`, and `error`.

use super::GpuContext;
use super::buffers;
use super::fixed::Fixed;
use super::gate::{Gate, GateState};
use super::program::{self, Bind, Kernel, Program, Segments};
use super::residual::{self, ResidualKernel, Vectors};
use super::segments::Limits;
use super::spmv::{Csr, CsrBuffers, Spmv};
use super::vcycle::{self, Hierarchy, VCycle};
use crate::error::{GpuError, Result};

pub const SHADER: &str = include_str!("../../shaders/pcg.wgsl");
pub const WG: u32 = 256;
/// Iterations per round (between restarts) before the solve gives up on the target.
pub const MAX_ITER: u32 = 2000;
/// Default stopping target: `‖r‖₂ ≤ tol ‖b‖₂` per column (the recurrence residual, in f32,
/// confirmed by recomputing the true residual).
pub const DEFAULT_TOL: f32 = 1e-6;
/// Rounding floor of the stopping test: stop once `‖r‖₂ ≤ η ‖S‖₂`, with `S_i` the sum of the
/// magnitudes of the terms of the difference-form residual ([`super::residual`]): each term
/// rounds at about `2u` relative, so `η = 1e-7 ≈ 2u_f32` is the level below which the computed
/// residual is rounding noise.
pub const ETA: f32 = 1e-7;
/// CG iterations recorded per submit before the status is read back (Jacobi: hundreds of
/// iterations a solve).
pub const ITERATIONS_PER_SUBMIT: u32 = 16;
/// The same with the multigrid preconditioner: tens of iterations a solve, each of some 25
/// dispatches, so fewer no-op iterations after convergence outweigh the extra readbacks.
pub const MULTIGRID_ITERATIONS_PER_SUBMIT: u32 = 4;
/// Restarts from the recomputed true residual after the recurrence reports convergence.
pub const MAX_RESTARTS: u32 = 3;
/// The entries that open or shut the gate: bound to it, so dispatched directly.
const GATE_WRITERS: [&str; 3] = ["reduce_init", "reduce_rz", "reduce_rr"];

/// `pcg.wgsl`'s uniform: `n` rows, `n_partials` workgroup partial sums, `max_iter` per round.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub n_partials: u32,
    pub max_iter: u32,
}

/// Bindings: params, b, x, r, p, ap, z, inv_diag, partials, mail, gate, and the matrix for
/// `spmv_dot_pap`: row_ptr, col, val, diag.
pub const KERNEL: Kernel = Kernel {
    label: "pcg",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::Read,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
    ],
    entries: &[
        "init_residual",
        "dot_bb",
        "dot_pap",
        "reduce_init",
        "reduce_bb",
        "reduce_pap",
        "update_xr",
        "reduce_rz",
        "update_p",
        "init_flexible",
        "update_xr_flexible",
        "reduce_rr",
        "dot_rz",
        "reduce_rz_flexible",
        "update_p_flexible",
        "spmv_dot_pap",
    ],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// The scalars of the iteration, as the shader's `Mail` struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Mail {
    pub rz: [f32; 2],
    pub rz_new: [f32; 2],
    pub pap: [f32; 2],
    pub rr: [f32; 2],
    pub bb: [f32; 2],
    pub tol2: f32,
    pub done: u32,
    pub iters: u32,
    pub _pad0: u32,
    /// `S·S` per column: the rounding scale of the residual, for the floor test.
    pub ss: [f32; 2],
    /// `η²` of the rounding-floor test.
    pub eta2: f32,
    pub _pad1: u32,
    /// Flexible CG: `r_new · z_old` (Polak–Ribière).
    pub rz_mix: [f32; 2],
}

pub use crate::backend::{Preconditioner, SolveCounters as Counters};

/// What one solve did.
#[derive(Debug, Clone, Copy)]
pub struct Solve {
    /// The status after the last round.
    pub mail: Mail,
    /// CG iterations over all rounds.
    pub iterations: u32,
    /// Work recorded and round trips (every refinement round counted).
    pub counters: Counters,
}

/// The global solve on the device: `A d = b − A u` by PCG, then `u += d` in fixed point,
/// repeated from the recomputed true residual (iterative refinement) up to [`MAX_RESTARTS`]
/// times. `u` is the per-vertex fixed-point UV buffer, `b` the right-hand side.
pub struct Pcg {
    program: Program,
    /// The multigrid preconditioner (flexible CG), or Jacobi where `None`.
    vcycle: Option<VCycle>,
    spmv: Spmv,
    residual: ResidualKernel,
    /// Every entry but [`GATE_WRITERS`] (the gate binding a stand-in).
    group: wgpu::BindGroup,
    /// [`GATE_WRITERS`]: the gate bound.
    group_gate: wgpu::BindGroup,
    gate: Gate,
    rows: (u32, u32),
    spmv_g: Segments,
    residual_g: Segments,
    apply_g: (wgpu::BindGroup, (u32, u32)),
    mail: wgpu::Buffer,
    csr_ranges: usize,
    /// The SpMV and `dot_pap` as one dispatch (`spmv_dot_pap`; one CSR row range).
    fused: bool,
    bytes_iter: u64,
    kernel_bytes: Vec<(String, u64)>,
    /// Iterations each round of the last solve ran: the next solve's first submit of each
    /// round records as many (successive ARAP steps need about the same), the rest
    /// [`ITERATIONS_PER_SUBMIT`] or [`MULTIGRID_ITERATIONS_PER_SUBMIT`] a submit.
    hint: std::cell::Cell<[u32; MAX_RESTARTS as usize + 1]>,
    _keep: Vec<wgpu::Buffer>,
}

impl Pcg {
    /// Uploads `a` and allocates the CG vectors; `uv` skips `fixed_vertex` (its row is
    /// eliminated), `b` is read each solve.
    pub fn new(
        ctx: &GpuContext,
        a: &Csr,
        uv: &wgpu::Buffer,
        b: &wgpu::Buffer,
        fixed_vertex: u32,
        f: Fixed,
        lim: &Limits,
    ) -> Result<Pcg> {
        Pcg::preconditioned(ctx, a, uv, b, fixed_vertex, f, lim, None)
    }

    /// As [`Pcg::new`], preconditioned by one V-cycle of `mg` (a hierarchy of the same
    /// matrix) instead of Jacobi where given: flexible CG.
    #[allow(clippy::too_many_arguments)]
    pub fn preconditioned(
        ctx: &GpuContext,
        a: &Csr,
        uv: &wgpu::Buffer,
        b: &wgpu::Buffer,
        fixed_vertex: u32,
        f: Fixed,
        lim: &Limits,
        mg: Option<&Hierarchy>,
    ) -> Result<Pcg> {
        let nf = a.n() as u32;
        let program = Program::of(ctx, &KERNEL)?;
        let spmv = Spmv::new(ctx)?;
        let residual = ResidualKernel::new(ctx)?;
        let inv_diag: Vec<f32> = a
            .diag
            .iter()
            .map(|&d| if d != 0.0 { 1.0 / d } else { 0.0 })
            .collect();
        let rows = buffers::dispatch_size(ctx, nf, WG);
        let n_partials = rows.0 * rows.1;
        let params = buffers::uniform(
            ctx,
            "pcg params",
            &Params {
                n: nf,
                row_stride: rows.0 * WG,
                n_partials,
                max_iter: MAX_ITER,
            },
        )?;
        let m = CsrBuffers::upload(ctx, a)?;
        let d = buffers::storage_zeroed::<[f32; 2]>(ctx, "d", nf as usize)?;
        let r = buffers::storage_zeroed::<[f32; 2]>(ctx, "r", nf as usize)?;
        let p = buffers::storage_zeroed::<[f32; 2]>(ctx, "p", nf as usize)?;
        let ap = buffers::storage_zeroed::<[f32; 2]>(ctx, "ap", nf as usize)?;
        let vcycle = match mg {
            Some(h) if h.n(0) == nf as usize => Some(VCycle::reading(ctx, h, Some(&r))?),
            Some(h) => {
                return Err(GpuError::Other(format!(
                    "multigrid hierarchy of {} unknowns for a system of {nf}",
                    h.n(0)
                ))
                .into());
            }
            None => None,
        };
        let z = match &vcycle {
            Some(v) => v.z.clone(),
            None => buffers::storage_zeroed::<[f32; 2]>(ctx, "z", nf as usize)?,
        };
        let invd = buffers::storage(ctx, "inv_diag", &inv_diag)?;
        let partials = buffers::storage_zeroed::<[f32; 4]>(ctx, "partials", n_partials as usize)?;
        lim.check_whole("CG partial sums", 16 * n_partials as u64)?;
        let mail = buffers::storage(ctx, "mail", &[Mail::default()])?;
        let mut keep = Vec::new();
        // SpMV and the residual: one dispatch per row range whose CSR entries bind. The
        // residual's rounding scale goes into `ap`, free until the first CG iteration.
        let csr_ranges = lim.by_rows(&a.row_ptr, 4)?;
        let spmv_g = spmv.bind_ranges(ctx, &m, &csr_ranges, &p, &ap, &mut keep)?;
        let v = Vectors {
            x: uv,
            b,
            r: &r,
            scale: &ap,
            d: &d,
        };
        let residual_g =
            residual.bind_ranges(ctx, &m, &csr_ranges, fixed_vertex, f, &v, &mut keep)?;
        let apply_g =
            residual.bind_apply(ctx, &m, &csr_ranges[0], nf, fixed_vertex, f, &v, &mut keep)?;
        for (label, bytes) in [
            ("CG vectors", 8 * nf as u64),
            ("row pointers", 4 * (nf as u64 + 1)),
        ] {
            lim.check_whole(label, bytes)?;
        }
        let gate = Gate::new(
            ctx,
            std::iter::once(rows)
                .chain(std::iter::once((1, 1)))
                .chain(spmv_g.iter().map(|s| s.1))
                .chain(vcycle.iter().flat_map(|v| v.workgroups())),
        )?;
        let stand_in = buffers::storage_zeroed::<[u32; 4]>(ctx, "gate stand-in", 2)?;
        // Bytes a CG iteration reads and writes, by kernel: the SpMV (row pointers, entries'
        // column, value and gathered x, the diagonal, x, y), the vector updates and reductions
        // (about ten n-vectors of 8 bytes), and each step of the V-cycle.
        // Fused with the SpMV, dot_pap reads nothing of its own (p and Ap are in registers).
        let fused = csr_ranges.len() == 1;
        let kernel_bytes: Vec<(String, u64)> = {
            let (n, nnz) = (nf as u64, a.col.len() as u64);
            let spmv = 4 * (n + 1) + 16 * nnz + 4 * n + 8 * n + 8 * n;
            let mut k = if fused {
                vec![
                    ("spmv_dot_pap".to_string(), spmv),
                    ("cg vectors".to_string(), 64 * n),
                ]
            } else {
                vec![
                    ("spmv".to_string(), spmv),
                    ("cg vectors".to_string(), 80 * n),
                ]
            };
            if let Some(h) = mg {
                k.extend(
                    h.bytes_by_step()
                        .into_iter()
                        .map(|(s, b)| (format!("vcycle {s}"), b)),
                );
            }
            k
        };
        // The SpMV and its dot product fuse where the matrix binds whole (one row range).
        let no_matrix = buffers::storage_zeroed::<u32>(ctx, "matrix stand-in", 4)?;
        let matrix: [&wgpu::Buffer; 4] = if fused {
            [&m.row_ptr, &m.col, &m.val, &m.diag]
        } else {
            [&no_matrix; 4]
        };
        let bound = [&params, b, &d, &r, &p, &ap, &z, &invd, &partials, &mail];
        let group = program.bind(ctx, &[&bound[..], &[&stand_in], &matrix[..]].concat())?;
        let group_gate = program.bind(ctx, &[&bound[..], &[&gate.buffer], &matrix[..]].concat())?;
        let CsrBuffers {
            row_ptr,
            col,
            val,
            diag,
            row_sum,
        } = m;
        keep.extend([
            params, row_ptr, col, val, diag, row_sum, d, r, p, ap, z, invd, partials, stand_in,
            no_matrix,
        ]);
        Ok(Pcg {
            program,
            vcycle,
            spmv,
            residual,
            group,
            group_gate,
            gate,
            rows,
            spmv_g,
            residual_g,
            apply_g,
            mail,
            csr_ranges: csr_ranges.len(),
            fused,
            bytes_iter: kernel_bytes.iter().map(|k| k.1).sum(),
            kernel_bytes,
            hint: std::cell::Cell::new([0; MAX_RESTARTS as usize + 1]),
            _keep: keep,
        })
    }

    /// Dispatches per SpMV or residual pass (1 unless the CSR entries were split).
    pub fn csr_row_ranges(&self) -> usize {
        self.csr_ranges
    }

    fn groups(&self, entry: &str) -> (u32, u32) {
        if entry.starts_with("reduce") {
            (1, 1)
        } else {
            self.rows
        }
    }

    /// Records `entry`: a reduction runs in one workgroup, the rest one invocation per row.
    fn dispatch(&self, pass: &mut wgpu::ComputePass<'_>, entry: &str) {
        let group = if GATE_WRITERS.contains(&entry) {
            &self.group_gate
        } else {
            &self.group
        };
        self.program
            .dispatch(pass, entry, group, self.groups(entry));
    }

    /// As [`Pcg::dispatch`], with no workgroups once the gate is shut (the writers run).
    fn gated(&self, pass: &mut wgpu::ComputePass<'_>, entry: &str) {
        if GATE_WRITERS.contains(&entry) {
            self.dispatch(pass, entry);
        } else {
            self.gate
                .dispatch(&self.program, pass, entry, &self.group, self.groups(entry));
        }
    }

    /// The gate's live slots on the device, and their full sizes (tests).
    pub fn gate_state(&self, ctx: &GpuContext) -> Result<GateState> {
        Ok((self.gate.read(ctx)?, self.gate.sizes().to_vec()))
    }

    /// Records the start: the true residual and its scale, `b·b` and `S·S`, then `r·z`, `r·r`.
    pub fn encode_start(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.residual.encode(pass, &self.residual_g);
        for e in ["dot_bb", "reduce_bb"] {
            self.dispatch(pass, e);
        }
        self.encode_init(pass);
    }

    /// `z = M⁻¹ r`, `p = z`, `d = 0` and the status from the true residual in `r`.
    fn encode_init(&self, pass: &mut wgpu::ComputePass<'_>) {
        match &self.vcycle {
            Some(v) => {
                v.encode(pass);
                self.dispatch(pass, "init_flexible");
            }
            None => self.dispatch(pass, "init_residual"),
        }
        self.dispatch(pass, "reduce_init");
    }

    /// Records `k` CG iterations, dispatched through the gate: once the status says done the
    /// rest run no workgroups.
    pub fn encode_iterations(&self, pass: &mut wgpu::ComputePass<'_>, k: u32) {
        for _ in 0..k {
            if self.fused {
                self.gated(pass, "spmv_dot_pap");
            } else {
                self.spmv.encode_gated(pass, &self.spmv_g, &self.gate);
                self.gated(pass, "dot_pap");
            }
            match &self.vcycle {
                None => {
                    for e in ["reduce_pap", "update_xr", "reduce_rz", "update_p"] {
                        self.gated(pass, e);
                    }
                }
                Some(v) => {
                    for e in ["reduce_pap", "update_xr_flexible", "reduce_rr"] {
                        self.gated(pass, e);
                    }
                    v.encode_gated(pass, Some(&self.gate));
                    for e in ["dot_rz", "reduce_rz_flexible", "update_p_flexible"] {
                        self.gated(pass, e);
                    }
                }
            }
        }
    }

    /// Dispatches of an iteration after the one that converged (all but the gate writer),
    /// and of the converged iteration after its status reduction, that the gate shuts.
    fn dispatches_shut(&self) -> (u64, u64) {
        let per = self.dispatches_per_iteration() as u64;
        let tail = match &self.vcycle {
            None => 1,
            Some(v) => v.dispatches() as u64 + 3,
        };
        (per - 1, tail)
    }

    /// Dispatches of one CG iteration.
    pub fn dispatches_per_iteration(&self) -> usize {
        let spmv = if self.fused { 0 } else { self.csr_ranges };
        match &self.vcycle {
            None => spmv + 5,
            Some(v) => spmv + 7 + v.dispatches(),
        }
    }

    /// Dispatches of the start (a restart runs the same but `dot_bb`, `reduce_bb`).
    fn dispatches_start(&self) -> usize {
        self.csr_ranges + 4 + self.vcycle.as_ref().map_or(0, |v| v.dispatches())
    }

    /// Bytes one CG iteration reads and writes: the SpMV (indices, values, the gathered
    /// `x`, the diagonal and `y`), the vector updates and reductions (about ten `n`-vectors of
    /// 8 bytes), and the V-cycle's own (`Hierarchy::bytes_per_cycle`).
    pub fn bytes_per_iteration(&self) -> u64 {
        self.bytes_iter
    }

    /// [`Pcg::bytes_per_iteration`] by kernel: `spmv`, `cg vectors`, `vcycle ENTRY Llevel`.
    pub fn bytes_by_kernel(&self) -> &[(String, u64)] {
        &self.kernel_bytes
    }

    /// Records `u += d`.
    pub fn encode_apply(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.residual.encode_apply(pass, &self.apply_g);
    }

    /// Records a restart from the true residual of the updated `u`.
    pub fn encode_restart(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.residual.encode(pass, &self.residual_g);
        self.encode_init(pass);
    }

    fn read_mail(&self, ctx: &GpuContext) -> Result<Mail> {
        Ok(buffers::read::<Mail>(ctx, &self.mail, 1)?[0])
    }

    /// Solves to the relative residual `tol` per column (or the rounding floor [`ETA`]),
    /// [`ITERATIONS_PER_SUBMIT`] iterations per submit ([`MULTIGRID_ITERATIONS_PER_SUBMIT`] with
    /// the V-cycle), and waits for the last update of `u`.
    pub fn solve(&self, ctx: &GpuContext, tol: f32) -> Result<Solve> {
        let mail0 = Mail {
            tol2: tol * tol,
            eta2: ETA * ETA,
            ..Default::default()
        };
        ctx.queue
            .write_buffer(&self.mail, 0, bytemuck::bytes_of(&mail0));
        program::submit(ctx, "pcg start", |pass| self.encode_start(pass))?;
        let mut mail = self.read_mail(ctx)?;
        let per = self.dispatches_per_iteration() as u64;
        let batch = if self.vcycle.is_some() {
            MULTIGRID_ITERATIONS_PER_SUBMIT
        } else {
            ITERATIONS_PER_SUBMIT
        };
        let mut c = Counters {
            batch: batch as u64,
            dispatches: self.dispatches_start() as u64,
            submits: 1,
            readbacks: 1,
            ..Default::default()
        };
        let mut submits = 0;
        let mut total = 0u32;
        let mut restarts = 0;
        loop {
            let hint = self.hint.get()[restarts as usize].min(MAX_ITER);
            let mut k = if hint > 0 { hint } else { batch };
            let mut hinted = hint > 0;
            while mail.done == 0 {
                if hinted {
                    c.hinted_submits += 1;
                    c.hinted_iterations += k as u64;
                    hinted = false;
                }
                program::submit(ctx, "pcg iterations", |pass| {
                    self.encode_iterations(pass, k)
                })?;
                let before = mail.iters as u64;
                mail = self.read_mail(ctx)?;
                let k_run = k;
                k = batch;
                let k = k_run as u64;
                if mail.done != 0 {
                    let (idle, tail) = self.dispatches_shut();
                    let run = mail.iters as u64 - before;
                    c.dispatches_gated += (k - run) * idle + if run > 0 { tail } else { 0 };
                }
                c.iterations_recorded += k;
                c.dispatches += k * per;
                c.submits += 1;
                c.readbacks += 1;
                submits += 1;
                if submits > 4 * (MAX_ITER / batch + 2) {
                    return Err(GpuError::Other("PCG did not report completion".into()).into());
                }
            }
            total += mail.iters;
            let mut h = self.hint.get();
            h[restarts as usize] = mail.iters;
            self.hint.set(h);
            // u += d in fixed point. The f32 recurrence residual drifts from the true one on
            // ill-conditioned systems: recompute r = b − A u and solve for a further correction
            // until the true residual meets the target (iterative refinement).
            program::submit(ctx, "pcg apply", |pass| self.encode_apply(pass))?;
            c.submits += 1;
            c.dispatches += 1;
            if restarts == MAX_RESTARTS || mail.iters >= MAX_ITER {
                break;
            }
            restarts += 1;
            program::submit(ctx, "pcg restart", |pass| self.encode_restart(pass))?;
            mail = self.read_mail(ctx)?;
            c.submits += 1;
            c.readbacks += 1;
            c.dispatches += self.dispatches_start() as u64 - 2;
            if mail.done != 0 {
                break;
            }
        }
        ctx.wait("pcg apply")?;
        c.cg_iterations = total as u64;
        // Iterations the gate shut read and write nothing.
        c.bytes = c.cg_iterations * self.bytes_iter;
        Ok(Solve {
            mail,
            iterations: total,
            counters: c,
        })
    }
}

/// The CPU mirror: the same preconditioned CG in f32 on the correction of the fixed-point rows
/// `x`, with the same true-residual restarts (sums in f64, so it is the reference the GPU's
/// f32 tree sums are compared with). Returns the iterations run.
pub fn mirror(
    a: &Csr,
    b: &[[f32; 2]],
    x: &mut [[i64; 2]],
    f: Fixed,
    tol: f32,
    max_iter: u32,
) -> u32 {
    mirror_preconditioned(a, b, x, f, tol, max_iter, None)
}

/// [`mirror`] with one V-cycle of `mg` as the preconditioner where given (flexible CG, the
/// Polak–Ribière `β` as on the GPU).
pub fn mirror_preconditioned(
    a: &Csr,
    b: &[[f32; 2]],
    x: &mut [[i64; 2]],
    f: Fixed,
    tol: f32,
    max_iter: u32,
    mg: Option<&Hierarchy>,
) -> u32 {
    let n = a.n();
    let inv: Vec<f32> = a
        .diag
        .iter()
        .map(|&d| if d != 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    let dot = |u: &[[f32; 2]], v: &[[f32; 2]]| {
        let mut s = [0.0f64; 2];
        for i in 0..n {
            s[0] += (u[i][0] * v[i][0]) as f64;
            s[1] += (u[i][1] * v[i][1]) as f64;
        }
        [s[0] as f32, s[1] as f32]
    };
    let (mut r, scale) = residual::mirror(a, x, b, f);
    let bb = dot(b, b);
    let ss = dot(&scale, &scale);
    let (tol2, eta2) = (tol * tol, ETA * ETA);
    let conv = |rr: [f32; 2]| (0..2).all(|c| rr[c] <= tol2 * bb[c] || rr[c] <= eta2 * ss[c]);
    let div = |a: f32, d: f32| if d != 0.0 { a / d } else { 0.0 };
    let mut it = 0;
    let mut d = vec![[0.0f32; 2]; n];
    for restart in 0..=MAX_RESTARTS {
        if restart > 0 {
            r = residual::mirror(a, x, b, f).0;
        }
        d.iter_mut().for_each(|v| *v = [0.0; 2]);
        let precondition = |r: &[[f32; 2]]| -> Vec<[f32; 2]> {
            match mg {
                Some(h) => vcycle::mirror(h, r),
                None => (0..n)
                    .map(|i| [inv[i] * r[i][0], inv[i] * r[i][1]])
                    .collect(),
            }
        };
        let mut z = precondition(&r);
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut rr = dot(&r, &r);
        if conv(rr) {
            break;
        }
        // Each round runs at most `max_iter` iterations, as on the GPU.
        let mut k = 0;
        while !conv(rr) && k < max_iter {
            let ap = super::spmv::mirror(a, &p);
            let pap = dot(&p, &ap);
            let alpha = [div(rz[0], pap[0]), div(rz[1], pap[1])];
            for i in 0..n {
                for c in 0..2 {
                    d[i][c] += alpha[c] * p[i][c];
                    r[i][c] -= alpha[c] * ap[i][c];
                }
            }
            // Flexible CG subtracts r_new · z_old (Polak–Ribière); Jacobi's is symmetric.
            let mix = if mg.is_some() { dot(&r, &z) } else { [0.0; 2] };
            z = precondition(&r);
            let rz_new = dot(&r, &z);
            rr = dot(&r, &r);
            k += 1;
            if conv(rr) {
                break;
            }
            let beta = [
                div(rz_new[0] - mix[0], rz[0]),
                div(rz_new[1] - mix[1], rz[1]),
            ];
            for i in 0..n {
                for c in 0..2 {
                    p[i][c] = z[i][c] + beta[c] * p[i][c];
                }
            }
            rz = rz_new;
        }
        residual::apply_mirror(x, &d, f);
        it += k;
        if k >= max_iter {
            break;
        }
    }
    it
}
