//! Host side of `shaders/probe.wgsl`: the two device figures of the cost model of
//! `unfold compare` and `scripts/gpu-cost.py`, measured on the adapter in use ([`measure`]).
//! The per-dispatch cost is the wall time of a submit of many dependent one-workgroup
//! dispatches (host encoding included, as the CG pays it) over their count; the empty-dispatch
//! cost the same with indirect dispatches of no workgroups (the CG's gated iterations); the
//! bandwidth is the bytes a streaming triad `y = a x + y` reads and writes over its time, less
//! its launches. Each figure is the best of a few repeats. Imports only `gpu::` siblings and
//! `error`.

use std::time::Instant;

use super::GpuContext;
use super::buffers;
use super::program::{self, Bind, Kernel, Program};
use crate::error::Result;

pub const SHADER: &str = include_str!("../../shaders/probe.wgsl");
pub const WG: u32 = 256;

/// `probe.wgsl`'s uniform: `n` vec4 items, the row stride of a 2D grid, the triad's `a`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub a: f32,
    pub _pad: u32,
}

/// Bindings: params, x, y.
pub const KERNEL: Kernel = Kernel {
    label: "probe",
    source: SHADER,
    binds: &[Bind::Uniform, Bind::Read, Bind::ReadWrite],
    entries: &["triad", "touch"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// What to measure.
#[derive(Debug, Clone, Copy)]
pub struct ProbeOptions {
    /// Dependent dispatches in the timed submit.
    pub dispatches: u32,
    /// Bytes of each of the triad's two arrays (capped by the adapter's largest binding).
    pub bytes: u64,
    /// Triad passes in the timed submit.
    pub passes: u32,
    /// Repeats; the best is kept.
    pub repeats: u32,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        ProbeOptions {
            dispatches: 2000,
            bytes: 256 << 20,
            passes: 10,
            repeats: 3,
        }
    }
}

/// The measured figures.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Probe {
    /// Seconds a dependent dispatch of one workgroup costs (wall time over count).
    pub dispatch_s: f64,
    /// Seconds an indirect dispatch of no workgroups costs.
    pub empty_dispatch_s: f64,
    /// Bytes a second the triad reads and writes.
    pub bytes_per_s: f64,
    /// Bytes of each triad array as run.
    pub triad_array_bytes: u64,
    pub dispatches: u32,
    pub passes: u32,
}

/// `y = a x + y`, each lane in f32 as the kernel (which may fuse the multiply-add: one
/// rounding instead of two).
pub fn mirror_triad(a: f32, x: &[[f32; 4]], y: &mut [[f32; 4]]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        for k in 0..4 {
            yi[k] += a * xi[k];
        }
    }
}

/// `touch` run `k` times on `y[0]`.
pub fn mirror_touch(k: u32, y: &mut [[f32; 4]]) {
    for _ in 0..k {
        for v in &mut y[0] {
            *v += 1.0;
        }
    }
}

/// The kernel's buffers for arrays of `n` vec4 items.
pub struct ProbeKernel {
    program: Program,
    group: wgpu::BindGroup,
    groups: (u32, u32),
    pub x: wgpu::Buffer,
    pub y: wgpu::Buffer,
    gate: wgpu::Buffer,
    _params: wgpu::Buffer,
}

impl ProbeKernel {
    pub fn new(ctx: &GpuContext, x: &[[f32; 4]], y: &[[f32; 4]], a: f32) -> Result<ProbeKernel> {
        let program = Program::of(ctx, &KERNEL)?;
        let n = x.len() as u32;
        let groups = buffers::dispatch_size(ctx, n, WG);
        let params = buffers::uniform(
            ctx,
            "probe params",
            &Params {
                n,
                row_stride: groups.0 * WG,
                a,
                _pad: 0,
            },
        )?;
        let xb = buffers::storage(ctx, "probe x", x)?;
        let yb = buffers::storage(ctx, "probe y", y)?;
        let gate = buffers::indirect(ctx, "probe empty", &[[0u32, 1, 1, 0]])?;
        let group = program.bind(ctx, &[&params, &xb, &yb])?;
        Ok(ProbeKernel {
            program,
            group,
            groups,
            x: xb,
            y: yb,
            gate,
            _params: params,
        })
    }

    /// Records `k` triad passes.
    pub fn encode_triad(&self, pass: &mut wgpu::ComputePass<'_>, k: u32) {
        for _ in 0..k {
            self.program
                .dispatch(pass, "triad", &self.group, self.groups);
        }
    }

    /// Records `k` dependent touches (or `k` indirect dispatches of no workgroups).
    pub fn encode_touch(&self, pass: &mut wgpu::ComputePass<'_>, k: u32, empty: bool) {
        pass.set_pipeline(self.program.pipeline("touch"));
        pass.set_bind_group(0, &self.group, &[]);
        for _ in 0..k {
            if empty {
                pass.dispatch_workgroups_indirect(&self.gate, 0);
            } else {
                pass.dispatch_workgroups(1, 1, 1);
            }
        }
    }

    /// Submits what `f` records and waits: the wall time in seconds.
    pub fn timed(
        &self,
        ctx: &GpuContext,
        f: impl FnOnce(&mut wgpu::ComputePass<'_>),
    ) -> Result<f64> {
        let t = Instant::now();
        program::submit(ctx, "probe", f)?;
        ctx.wait("probe")?;
        Ok(t.elapsed().as_secs_f64())
    }
}

/// Measures the per-dispatch cost and the bandwidth of `ctx`'s adapter.
pub fn measure(ctx: &GpuContext, opts: &ProbeOptions) -> Result<Probe> {
    let cap = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let bytes = (opts.bytes.min(cap) / 16 * 16).max(16);
    let n = (bytes / 16) as usize;
    let x: Vec<[f32; 4]> = (0..n).map(|i| [(i % 7) as f32; 4]).collect();
    let y = vec![[0.0f32; 4]; n];
    let k = ProbeKernel::new(ctx, &x, &y, 0.5)?;
    drop((x, y));
    let best = |f: &dyn Fn() -> Result<f64>| -> Result<f64> {
        f()?; // warm-up: pipelines, first touch of the memory
        let mut b = f64::INFINITY;
        for _ in 0..opts.repeats.max(1) {
            b = b.min(f()?);
        }
        Ok(b)
    };
    let d = opts.dispatches.max(1);
    let t_touch = best(&|| k.timed(ctx, |p| k.encode_touch(p, d, false)))?;
    let t_empty = best(&|| k.timed(ctx, |p| k.encode_touch(p, d, true)))?;
    let passes = opts.passes.max(1);
    let t_triad = best(&|| k.timed(ctx, |p| k.encode_triad(p, passes)))?;
    let dispatch_s = t_touch / d as f64;
    let moved = 3.0 * bytes as f64 * passes as f64;
    let streaming = (t_triad - passes as f64 * dispatch_s).max(t_triad * 0.5);
    Ok(Probe {
        dispatch_s,
        empty_dispatch_s: t_empty / d as f64,
        bytes_per_s: moved / streaming,
        triad_array_bytes: bytes,
        dispatches: d,
        passes,
    })
}
