//! Host side of `shaders/residual.wgsl`: the true residual `r = b − A x` of the global step in
//! difference form, with the rounding scale `S` of the CG's stopping floor, the update
//! `x += d` in fixed point ([`ResidualKernel`]), and their f32 mirrors. Imports only `gpu::`
//! siblings below `arap`/`pcg`, and `error`.

use super::GpuContext;
use super::buffers;
use super::fixed::{Fixed, diff_f32, from_f32, pack, to_f32};
use super::program::{Bind, Kernel, Program, Res, Segments};
use super::segments::RowRange;
use super::spmv::{Csr, CsrBuffers};
use crate::error::Result;

pub const SHADER: &str = concat!(
    include_str!("../../shaders/fixed.wgsl"),
    include_str!("../../shaders/residual.wgsl")
);
pub const WG: u32 = 64;

#[deprecated(note = "renamed to residual::Params")]
pub type ResidualParams = Params;

/// Bindings: params, row_ptr, col, val, row_sum, x, b, r, scale, d.
pub const KERNEL: Kernel = Kernel {
    label: "residual",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
        Bind::Read,
        Bind::ReadWrite,
        Bind::ReadWrite,
        Bind::Read,
    ],
    entries: &["main", "apply"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// `(r, S)`: the residual and its rounding scale, per row.
pub type Residual = (Vec<[f32; 2]>, Vec<[f32; 2]>);

/// The kernels' uniform (`residual.wgsl`'s `Params`): rows `row0 .. row0 + n`, `col` and
/// `val` bound from entry `e_base`, the fixed-point scale `2^F` and its inverse.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub row0: u32,
    pub e_base: u32,
    pub fixed_vertex: u32,
    pub inv_scale: f32,
    pub scale: f32,
    pub _pad: u32,
}

/// The CPU mirror of the kernel on fixed-point rows `x`: `r_i = b_i − s_i x_i + Σ_e a_e (x_i −
/// x_j)` in f32, column order, each difference exact then rounded once, and `S_i = |b_i| +
/// |s_i x_i| + Σ_e |a_e (x_i − x_j)|`.
pub fn mirror(a: &Csr, x: &[[i64; 2]], b: &[[f32; 2]], f: Fixed) -> Residual {
    let n = a.n();
    let inv = f.inv_scale();
    let mut r = vec![[0.0f32; 2]; n];
    let mut s = vec![[0.0f32; 2]; n];
    for i in 0..n {
        for c in 0..2 {
            let pinned = a.row_sum[i] * to_f32(x[i][c], inv);
            let mut acc = b[i][c] - pinned;
            let mut sc = b[i][c].abs() + pinned.abs();
            for e in a.row_ptr[i] as usize..a.row_ptr[i + 1] as usize {
                let t = a.val[e] * diff_f32(x[i][c], x[a.col[e] as usize][c], inv);
                acc += t;
                sc += t.abs();
            }
            r[i][c] = acc;
            s[i][c] = sc;
        }
    }
    (r, s)
}

/// The CPU mirror of `apply`: `x += round(d 2^F)` per row.
pub fn apply_mirror(x: &mut [[i64; 2]], d: &[[f32; 2]], f: Fixed) {
    let sc = f.scale();
    for (xi, di) in x.iter_mut().zip(d) {
        for c in 0..2 {
            xi[c] = xi[c].wrapping_add(from_f32(di[c], sc));
        }
    }
}

/// The per-row vectors the kernels read and write: the fixed-point UVs `x` (per vertex), the
/// right-hand side `b`, the residual `r`, its rounding scale and the correction `d`.
pub struct Vectors<'a> {
    pub x: &'a wgpu::Buffer,
    pub b: &'a wgpu::Buffer,
    pub r: &'a wgpu::Buffer,
    pub scale: &'a wgpu::Buffer,
    pub d: &'a wgpu::Buffer,
}

/// The compiled kernels: `main` (`r = b − A x` and `S`) and `apply` (`x += d`).
pub struct ResidualKernel {
    program: Program,
}

impl ResidualKernel {
    pub fn new(ctx: &GpuContext) -> Result<ResidualKernel> {
        Ok(ResidualKernel {
            program: Program::of(ctx, &KERNEL)?,
        })
    }

    fn group(
        &self,
        ctx: &GpuContext,
        params: &wgpu::Buffer,
        a: &CsrBuffers,
        rr: &RowRange,
        v: &Vectors<'_>,
    ) -> Result<wgpu::BindGroup> {
        use Res::Whole as W;
        self.program.bind_res(
            ctx,
            &[
                W(params),
                W(&a.row_ptr),
                Res::items(&a.col, rr.base..rr.end, 4),
                Res::items(&a.val, rr.base..rr.end, 4),
                W(&a.row_sum),
                W(v.x),
                W(v.b),
                W(v.r),
                W(v.scale),
                W(v.d),
            ],
        )
    }

    /// `main` over `ranges` (one dispatch per row range whose CSR entries bind), vertex
    /// `fixed_vertex` skipped; the uniforms go to `keep`.
    #[allow(clippy::too_many_arguments)]
    pub fn bind_ranges(
        &self,
        ctx: &GpuContext,
        a: &CsrBuffers,
        ranges: &[RowRange],
        fixed_vertex: u32,
        f: Fixed,
        v: &Vectors<'_>,
        keep: &mut Vec<wgpu::Buffer>,
    ) -> Result<Segments> {
        let mut out = Vec::new();
        for rr in ranges {
            let groups = buffers::dispatch_size(ctx, rr.rows.len() as u32, WG);
            let params = buffers::uniform(
                ctx,
                "residual params",
                &Params {
                    n: rr.rows.len() as u32,
                    row_stride: groups.0 * WG,
                    row0: rr.rows.start,
                    e_base: rr.base,
                    fixed_vertex,
                    inv_scale: f.inv_scale(),
                    scale: f.scale(),
                    _pad: 0,
                },
            )?;
            out.push((self.group(ctx, &params, a, rr, v)?, groups));
            keep.push(params);
        }
        Ok(out)
    }

    /// `apply` over all `n` rows. It reads per-row arrays only: its CSR bindings are those of
    /// `first`, any valid range.
    #[allow(clippy::too_many_arguments)]
    pub fn bind_apply(
        &self,
        ctx: &GpuContext,
        a: &CsrBuffers,
        first: &RowRange,
        n: u32,
        fixed_vertex: u32,
        f: Fixed,
        v: &Vectors<'_>,
        keep: &mut Vec<wgpu::Buffer>,
    ) -> Result<(wgpu::BindGroup, (u32, u32))> {
        let groups = buffers::dispatch_size(ctx, n, WG);
        let params = buffers::uniform(
            ctx,
            "apply params",
            &Params {
                n,
                row_stride: groups.0 * WG,
                fixed_vertex,
                inv_scale: f.inv_scale(),
                scale: f.scale(),
                ..Default::default()
            },
        )?;
        let group = self.group(ctx, &params, a, first, v)?;
        keep.push(params);
        Ok((group, groups))
    }

    /// Records `r = b − A x` and `S` (one dispatch per segment).
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, segments: &Segments) {
        self.program.dispatch_all(pass, "main", segments);
    }

    /// Records `x += d`.
    pub fn encode_apply(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        apply: &(wgpu::BindGroup, (u32, u32)),
    ) {
        self.program.dispatch(pass, "apply", &apply.0, apply.1);
    }
}

/// The compiled kernels as a bare [`Program`].
#[deprecated(note = "use ResidualKernel::new")]
pub fn program(ctx: &GpuContext) -> Result<Program> {
    Program::of(ctx, &KERNEL)
}

/// Runs `main` once on the device on fixed-point rows `x` (no vertex skipped) and reads
/// `(r, S)` back (tests).
pub fn run(
    ctx: &GpuContext,
    a: &Csr,
    x: &[[i64; 2]],
    b: &[[f32; 2]],
    f: Fixed,
) -> Result<Residual> {
    let n = a.n() as u32;
    let k = ResidualKernel::new(ctx)?;
    let m = CsrBuffers::upload(ctx, a)?;
    let xf: Vec<[u32; 4]> = x.iter().map(|&v| pack(v)).collect();
    let xb = buffers::storage(ctx, "x", &xf)?;
    let bb = buffers::storage(ctx, "b", b)?;
    let r = buffers::storage_zeroed::<[f32; 2]>(ctx, "r", a.n())?;
    let scale = buffers::storage_zeroed::<[f32; 2]>(ctx, "scale", a.n())?;
    let d = buffers::storage_zeroed::<[f32; 2]>(ctx, "d", a.n())?;
    let v = Vectors {
        x: &xb,
        b: &bb,
        r: &r,
        scale: &scale,
        d: &d,
    };
    let ranges = super::segments::Limits::of(ctx).by_rows(&a.row_ptr, 4)?;
    let mut keep = Vec::new();
    let segments = k.bind_ranges(ctx, &m, &ranges, n, f, &v, &mut keep)?;
    super::program::submit(ctx, "residual", |pass| k.encode(pass, &segments))?;
    ctx.wait("residual")?;
    Ok((
        buffers::read(ctx, &r, a.n())?,
        buffers::read(ctx, &scale, a.n())?,
    ))
}
