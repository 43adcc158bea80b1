//! Host side of `shaders/local_step.wgsl`: the ARAP local step (rotation fit, energy, rotated
//! edges for the right-hand side), and its f32 CPU mirror. Imports only `gpu::` siblings below
//! `arap`, `backend::opposite_edges`, `distortion::closest_rotation_f32`, `methods::Prepared`
//! and `error`.

use super::GpuContext;
use super::buffers;
use super::fixed::{Fixed, diff_f32, unpack};
use super::program::{Bind, Kernel, Program, Res, Segments};
use super::segments::Limits;
use crate::error::Result;

pub const SHADER: &str = concat!(
    include_str!("../../shaders/fixed.wgsl"),
    include_str!("../../shaders/local_step.wgsl")
);
pub const WG: u32 = 64;

/// `local_step.wgsl`'s uniform: `n_tri` triangles, `inv_scale = 2^-F` of the fixed-point UVs.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n_tri: u32,
    pub row_stride: u32,
    pub inv_scale: f32,
    pub _pad1: u32,
}

/// Bindings: params, tris, dx, w, uv, rot, energy, q.
pub const KERNEL: Kernel = Kernel {
    label: "local_step",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
    ],
    entries: &["main"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// Per-triangle inputs in the layout the kernel reads.
#[derive(Debug, Clone)]
pub struct LocalInputs {
    /// Flat corner indices, 3 per triangle.
    pub tris: Vec<u32>,
    /// Edge opposite each corner in the triangle's frame, `x_{k+2} − x_{k+1}`, 3 per triangle.
    pub dx: Vec<[f32; 2]>,
    /// Cotangent weight of that edge, 3 per triangle.
    pub w: Vec<f32>,
}

impl LocalInputs {
    /// The inputs of a prepared mesh, rounded to f32.
    pub fn from_prepared(p: &crate::methods::Prepared) -> LocalInputs {
        let dx = crate::backend::opposite_edges(&p.frames);
        LocalInputs {
            tris: p.mesh.triangles.iter().flatten().copied().collect(),
            dx: dx
                .iter()
                .flatten()
                .map(|e| [e[0] as f32, e[1] as f32])
                .collect(),
            w: p.cot.w.iter().flatten().map(|&c| c as f32).collect(),
        }
    }
}

/// What the local step produces.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalOutputs {
    /// `(cos θ, sin θ)` of each triangle's rotation.
    pub rot: Vec<[f32; 2]>,
    /// `Σ_k c_k/2 |Δu_k − R Δx_k|²` per triangle.
    pub energy: Vec<f32>,
    /// `q_k = c_k R Δx_k`, 3 per triangle.
    pub q: Vec<[f32; 2]>,
}

/// f32 UVs in fixed point (the format of [`Fixed::for_extent`] their largest magnitude).
pub fn to_fixed(uv: &[[f32; 2]]) -> (Fixed, Vec<[u32; 4]>) {
    let ext = uv
        .iter()
        .map(|x| x[0].abs().max(x[1].abs()) as f64)
        .fold(0.0, f64::max);
    let f = Fixed::for_extent(ext);
    let uv64: Vec<[f64; 2]> = uv.iter().map(|x| [x[0] as f64, x[1] as f64]).collect();
    (f, f.encode_uv(&uv64))
}

/// The CPU mirror on f32 UVs (converted as [`run`] converts them).
pub fn mirror(inp: &LocalInputs, uv: &[[f32; 2]]) -> LocalOutputs {
    let (f, u) = to_fixed(uv);
    mirror_fixed(inp, &u, f)
}

/// The CPU mirror of the kernel: the same loop in f32, in the same order, on fixed-point UVs.
pub fn mirror_fixed(inp: &LocalInputs, uv: &[[u32; 4]], f: Fixed) -> LocalOutputs {
    let s = f.inv_scale();
    let n = inp.tris.len() / 3;
    let mut out = LocalOutputs {
        rot: vec![[0.0; 2]; n],
        energy: vec![0.0; n],
        q: vec![[0.0; 2]; 3 * n],
    };
    for t in 0..n {
        let b = 3 * t;
        let u = [
            unpack(uv[inp.tris[b] as usize]),
            unpack(uv[inp.tris[b + 1] as usize]),
            unpack(uv[inp.tris[b + 2] as usize]),
        ];
        let mut du = [[0.0f32; 2]; 3];
        let (mut s00, mut s01, mut s10, mut s11) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for k in 0..3 {
            let (a, c2) = (u[(k + 1) % 3], u[(k + 2) % 3]);
            let d = [diff_f32(c2[0], a[0], s), diff_f32(c2[1], a[1], s)];
            du[k] = d;
            let e = inp.dx[b + k];
            let c = inp.w[b + k];
            s00 += c * d[0] * e[0];
            s01 += c * d[0] * e[1];
            s10 += c * d[1] * e[0];
            s11 += c * d[1] * e[1];
        }
        let rot = crate::distortion::closest_rotation_f32([[s00, s01], [s10, s11]]);
        let (cs, sn) = (rot[0][0], rot[1][0]);
        out.rot[t] = [cs, sn];
        let mut en = 0.0f32;
        for k in 0..3 {
            let e = inp.dx[b + k];
            let c = inp.w[b + k];
            let rx = [cs * e[0] - sn * e[1], sn * e[0] + cs * e[1]];
            let m = [du[k][0] - rx[0], du[k][1] - rx[1]];
            en += 0.5 * c * (m[0] * m[0] + m[1] * m[1]);
            out.q[b + k] = [c * rx[0], c * rx[1]];
        }
        out.energy[t] = en;
    }
    out
}

/// The compiled kernel.
pub struct LocalStep {
    program: Program,
}

impl LocalStep {
    pub fn new(ctx: &GpuContext) -> Result<LocalStep> {
        Ok(LocalStep {
            program: Program::of(ctx, &KERNEL)?,
        })
    }

    /// Device buffers for one mesh: inputs uploaded, outputs allocated; the per-triangle
    /// arrays bound a triangle range at a time when they exceed `lim`'s binding size.
    pub fn bind(
        &self,
        ctx: &GpuContext,
        inp: &LocalInputs,
        uv: &wgpu::Buffer,
        fixed: Fixed,
        lim: &Limits,
    ) -> Result<LocalBinding> {
        let n = (inp.tris.len() / 3) as u32;
        let tris = buffers::storage(ctx, "tris", &inp.tris)?;
        let dx = buffers::storage(ctx, "dx", &inp.dx)?;
        let w = buffers::storage(ctx, "w", &inp.w)?;
        let rot = buffers::storage_zeroed::<[f32; 2]>(ctx, "rot", n as usize)?;
        let energy = buffers::storage_zeroed::<f32>(ctx, "tri energy", n as usize)?;
        let q = buffers::storage_zeroed::<[f32; 2]>(ctx, "q", 3 * n as usize)?;
        let mut segments = Vec::new();
        let mut params_keep = Vec::new();
        // The widest per-triangle arrays (dx, q) take 24 bytes a triangle.
        for r in lim.by_items(n, 24)? {
            let (gx, gy) = buffers::dispatch_size(ctx, r.end - r.start, WG);
            let params = buffers::uniform(
                ctx,
                "local_step params",
                &Params {
                    n_tri: r.end - r.start,
                    row_stride: gx * WG,
                    inv_scale: fixed.inv_scale(),
                    _pad1: 0,
                },
            )?;
            let res = [
                Res::Whole(&params),
                Res::items(&tris, r.clone(), 12),
                Res::items(&dx, r.clone(), 24),
                Res::items(&w, r.clone(), 12),
                Res::Whole(uv),
                Res::items(&rot, r.clone(), 8),
                Res::items(&energy, r.clone(), 4),
                Res::items(&q, r.clone(), 24),
            ];
            segments.push((self.program.bind_res(ctx, &res)?, (gx, gy)));
            params_keep.push(params);
        }
        Ok(LocalBinding {
            segments,
            n,
            rot,
            energy,
            q,
            _keep: [tris, dx, w],
            _params: params_keep,
        })
    }

    /// Records one local step into `pass` (one dispatch per triangle range).
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, b: &LocalBinding) {
        self.program.dispatch_all(pass, "main", &b.segments);
    }
}

/// A mesh bound to the local-step kernel.
pub struct LocalBinding {
    segments: Segments,
    pub n: u32,
    pub rot: wgpu::Buffer,
    pub energy: wgpu::Buffer,
    pub q: wgpu::Buffer,
    _keep: [wgpu::Buffer; 3],
    _params: Vec<wgpu::Buffer>,
}

impl LocalBinding {
    /// Triangle ranges the kernel is dispatched over (1 unless the arrays were split).
    pub fn segments(&self) -> usize {
        self.segments.len()
    }
}

/// Runs the kernel once on f32 `uv` (converted to fixed point as [`mirror`] does) and reads
/// everything back (for tests and `unfold compare`).
pub fn run(ctx: &GpuContext, inp: &LocalInputs, uv: &[[f32; 2]]) -> Result<LocalOutputs> {
    let (f, u) = to_fixed(uv);
    run_fixed(ctx, inp, &u, f)
}

/// Runs the kernel once on fixed-point UVs and reads everything back.
pub fn run_fixed(
    ctx: &GpuContext,
    inp: &LocalInputs,
    uv: &[[u32; 4]],
    fixed: Fixed,
) -> Result<LocalOutputs> {
    let k = LocalStep::new(ctx)?;
    let uvb = buffers::storage(ctx, "uv", uv)?;
    let b = k.bind(ctx, inp, &uvb, fixed, &Limits::of(ctx))?;
    super::program::submit(ctx, "local_step", |pass| k.encode(pass, &b))?;
    ctx.wait("local_step")?;
    let n = b.n as usize;
    Ok(LocalOutputs {
        rot: buffers::read(ctx, &b.rot, n)?,
        energy: buffers::read(ctx, &b.energy, n)?,
        q: buffers::read(ctx, &b.q, 3 * n)?,
    })
}
