//! Host side of `shaders/triangle_metrics.wgsl`: per-triangle Jacobians, signed singular values,
//! flips and ARAP energy on the GPU ([`TriangleMetrics`]), and the f32 mirror. Imports only
//! `gpu::` siblings below `arap`, `crate::distortion`'s f32 SVD, `geometry::Frames`, `Mesh` and
//! `error`.

use super::GpuContext;
use super::buffers;
use super::fixed::{Fixed, diff_f32, unpack};
use super::program::{Bind, Kernel, Program, Res};
use crate::error::Result;

pub const SHADER: &str = concat!(
    include_str!("../../shaders/fixed.wgsl"),
    include_str!("../../shaders/triangle_metrics.wgsl")
);
pub const WG: u32 = 64;

/// Bindings: params, tris, frame, uv, jac, sv, flags, energy.
pub const KERNEL: Kernel = Kernel {
    label: "triangle_metrics",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::ReadWrite,
    ],
    entries: &["main"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// The kernel's uniform (`triangle_metrics.wgsl`'s `Params`): `n_tri` triangles of a range,
/// laid out `row_stride` to a row of the 2D dispatch, UVs in fixed point of scale `2^F`
/// (`inv_scale = 2^-F`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n_tri: u32,
    pub row_stride: u32,
    pub inv_scale: f32,
    pub _pad1: u32,
}

/// The kernel's pipeline.
pub struct TriangleMetrics {
    program: Program,
}

impl TriangleMetrics {
    pub fn new(ctx: &GpuContext) -> Result<TriangleMetrics> {
        Ok(TriangleMetrics {
            program: Program::of(ctx, &KERNEL)?,
        })
    }

    /// Records the kernel over one triangle range's bind group.
    pub fn encode(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        groups: (u32, u32),
    ) {
        self.program.dispatch(pass, "main", group, groups);
    }
}

/// Kernel inputs: corners and frames `(l, x2, y2, area)` in f32.
#[derive(Debug, Clone)]
pub struct DistortionInputs {
    pub tris: Vec<u32>,
    pub frame: Vec<[f32; 4]>,
}

impl DistortionInputs {
    pub fn new(mesh: &crate::Mesh, frames: &crate::geometry::Frames) -> DistortionInputs {
        DistortionInputs {
            tris: mesh.triangles.iter().flatten().copied().collect(),
            frame: (0..frames.area.len())
                .map(|t| {
                    [
                        frames.e1[t][0] as f32,
                        frames.e2[t][0] as f32,
                        frames.e2[t][1] as f32,
                        frames.area[t] as f32,
                    ]
                })
                .collect(),
        }
    }
}

/// Per-triangle results.
#[derive(Debug, Clone, PartialEq)]
pub struct DistortionOutputs {
    /// `J` row-major `(a, b, c, d)`.
    pub jac: Vec<[f32; 4]>,
    /// Signed singular values `(s1, s2)`.
    pub sv: Vec<[f32; 2]>,
    /// Bit 0: flipped; bit 1: degenerate 3D triangle.
    pub flags: Vec<u32>,
    /// `A_t ((s1 − 1)² + (s2 − 1)²)`.
    pub energy: Vec<f32>,
}

/// Largest height of a triangle's isometric frame, relative to its first edge `l`, taken as
/// degenerate by the `f32` kernels ([`is_degenerate_frame_f32`]).
pub const DEGENERATE_HEIGHT_F32: f32 = 1e-12;

/// The degenerate-triangle test of the `f32` kernels (WGSL: `degenerate_frame` in
/// `shaders/triangle_metrics.wgsl`): the frame `e1 = (l, 0)`, `e2 = (x2, y2)` is degenerate when
/// `l` is not positive or `y2 <= 1e-12 l`, i.e. its area is at most `5e-13 l²`. Stricter than
/// the `f64` rule ([`crate::distortion::is_degenerate_frame`], area at most `1e-300` of the
/// longest squared edge): in `f32` the Jacobian `[du1, du2] [e1, e2]⁻¹` of a thinner sliver
/// overflows.
#[inline]
pub fn is_degenerate_frame_f32(l: f32, y2: f32) -> bool {
    !(l > 0.0) || !(y2 > DEGENERATE_HEIGHT_F32 * l)
}

/// The CPU mirror on f32 UVs (converted to fixed point as [`run`] converts them).
pub fn mirror(inp: &DistortionInputs, uv: &[[f32; 2]]) -> DistortionOutputs {
    let (f, u) = super::local_step::to_fixed(uv);
    mirror_fixed(inp, &u, f)
}

/// The CPU mirror: the same formulas in f32 ([`crate::distortion::signed_svd2_f32`]) on
/// fixed-point UVs.
pub fn mirror_fixed(inp: &DistortionInputs, uv: &[[u32; 4]], f: Fixed) -> DistortionOutputs {
    let s = f.inv_scale();
    let d = |a: [i64; 2], b: [i64; 2]| [diff_f32(a[0], b[0], s), diff_f32(a[1], b[1], s)];
    let n = inp.frame.len();
    let mut o = DistortionOutputs {
        jac: vec![[0.0; 4]; n],
        sv: vec![[0.0; 2]; n],
        flags: vec![0; n],
        energy: vec![0.0; n],
    };
    for t in 0..n {
        let u0 = unpack(uv[inp.tris[3 * t] as usize]);
        let (u1, u2) = (
            unpack(uv[inp.tris[3 * t + 1] as usize]),
            unpack(uv[inp.tris[3 * t + 2] as usize]),
        );
        let (du1, du2) = (d(u1, u0), d(u2, u0));
        let [l, x2, y2, area] = inp.frame[t];
        if is_degenerate_frame_f32(l, y2) {
            let a = du1[0] * du2[1] - du2[0] * du1[1];
            o.flags[t] = 2 | (a < 0.0) as u32;
            continue;
        }
        let c0 = [du1[0] / l, du1[1] / l];
        let r = x2 / l;
        let c1 = [(du2[0] - du1[0] * r) / y2, (du2[1] - du1[1] * r) / y2];
        let (a, b, c, d) = (c0[0], c1[0], c0[1], c1[1]);
        o.jac[t] = [a, b, c, d];
        let s = crate::distortion::signed_svd2_f32([[a, b], [c, d]]).s;
        o.sv[t] = s;
        o.flags[t] = (s[1] < 0.0) as u32;
        o.energy[t] = area * ((s[0] - 1.0) * (s[0] - 1.0) + (s[1] - 1.0) * (s[1] - 1.0));
    }
    o
}

/// Runs the kernel once on f32 UVs (converted to fixed point) and reads everything back.
pub fn run(ctx: &GpuContext, inp: &DistortionInputs, uv: &[[f32; 2]]) -> Result<DistortionOutputs> {
    let (f, u) = super::local_step::to_fixed(uv);
    run_with_limits(ctx, inp, &u, f, &super::segments::Limits::of(ctx))
}

/// Runs the kernel once on fixed-point UVs, one dispatch per triangle range whose arrays bind
/// within `lim`.
pub fn run_with_limits(
    ctx: &GpuContext,
    inp: &DistortionInputs,
    uv: &[[u32; 4]],
    f: Fixed,
    lim: &super::segments::Limits,
) -> Result<DistortionOutputs> {
    let n = inp.frame.len();
    let kernel = TriangleMetrics::new(ctx)?;
    let tris = buffers::storage(ctx, "tris", &inp.tris)?;
    let frame = buffers::storage(ctx, "frame", &inp.frame)?;
    let uvb = buffers::storage(ctx, "uv", uv)?;
    let jac = buffers::storage_zeroed::<[f32; 4]>(ctx, "jac", n)?;
    let sv = buffers::storage_zeroed::<[f32; 2]>(ctx, "sv", n)?;
    let flags = buffers::storage_zeroed::<u32>(ctx, "flags", n)?;
    let energy = buffers::storage_zeroed::<f32>(ctx, "energy", n)?;
    lim.check_whole("per-vertex UVs", 16 * uv.len() as u64)?;
    // One dispatch per triangle range whose arrays (16 bytes a triangle at most) bind.
    for r in lim.by_items(n as u32, 16)? {
        let groups = buffers::dispatch_size(ctx, r.end - r.start, WG);
        let params = buffers::uniform(
            ctx,
            "triangle_metrics params",
            &Params {
                n_tri: r.end - r.start,
                row_stride: groups.0 * WG,
                inv_scale: f.inv_scale(),
                _pad1: 0,
            },
        )?;
        let group = kernel.program.bind_res(
            ctx,
            &[
                Res::Whole(&params),
                Res::items(&tris, r.clone(), 12),
                Res::items(&frame, r.clone(), 16),
                Res::Whole(&uvb),
                Res::items(&jac, r.clone(), 16),
                Res::items(&sv, r.clone(), 8),
                Res::items(&flags, r.clone(), 4),
                Res::items(&energy, r.clone(), 4),
            ],
        )?;
        super::program::submit(ctx, KERNEL.label, |pass| {
            kernel.encode(pass, &group, groups)
        })?;
        ctx.wait(KERNEL.label)?;
    }
    Ok(DistortionOutputs {
        jac: buffers::read(ctx, &jac, n)?,
        sv: buffers::read(ctx, &sv, n)?,
        flags: buffers::read(ctx, &flags, n)?,
        energy: buffers::read(ctx, &energy, n)?,
    })
}
