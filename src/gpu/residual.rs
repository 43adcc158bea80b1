//! Host side of `shaders/residual.wgsl`: the true residual `r = b − A x` of the global step in
//! difference form, with the rounding scale `S` of the CG's stopping floor, and its f32 mirror.

use super::fixed::{Fixed, diff_f32, from_f32, pack, to_f32};
use super::spmv::Csr;

pub const SHADER: &str = concat!(
    include_str!("../../shaders/fixed.wgsl"),
    include_str!("../../shaders/residual.wgsl")
);
pub const WG: u32 = 64;

/// `(r, S)`: the residual and its rounding scale, per row.
pub type Residual = (Vec<[f32; 2]>, Vec<[f32; 2]>);

/// The kernels' uniform (`residual.wgsl`'s `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ResidualParams {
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

/// The compiled kernels (`main`, `apply`); bindings: params, row_ptr, col, val, row_sum, x, b,
/// r, scale, d.
pub fn program(ctx: &super::GpuContext) -> crate::Result<super::program::Program> {
    use super::program::{Bind, Program};
    Program::new(
        ctx,
        "residual",
        SHADER,
        &[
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
        &["main", "apply"],
    )
}

/// Runs `main` once on the device on fixed-point rows `x` (no vertex skipped) and reads
/// `(r, S)` back (tests).
pub fn run(
    ctx: &super::GpuContext,
    a: &Csr,
    x: &[[i64; 2]],
    b: &[[f32; 2]],
    f: Fixed,
) -> crate::Result<Residual> {
    use super::buffers;
    let n = a.n() as u32;
    let prog = program(ctx)?;
    let groups = buffers::dispatch_size(ctx, n, WG);
    let params = buffers::uniform(
        ctx,
        "residual params",
        &ResidualParams {
            n,
            row_stride: groups.0 * WG,
            fixed_vertex: n,
            inv_scale: f.inv_scale(),
            scale: f.scale(),
            ..Default::default()
        },
    )?;
    let xf: Vec<[u32; 4]> = x.iter().map(|&v| pack(v)).collect();
    let bufs = [
        buffers::storage(ctx, "row_ptr", &a.row_ptr)?,
        buffers::storage(ctx, "col", &a.col)?,
        buffers::storage(ctx, "val", &a.val)?,
        buffers::storage(ctx, "row_sum", &a.row_sum)?,
        buffers::storage(ctx, "x", &xf)?,
        buffers::storage(ctx, "b", b)?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "r", a.n())?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "scale", a.n())?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "d", a.n())?,
    ];
    let refs: Vec<&wgpu::Buffer> = std::iter::once(&params).chain(bufs.iter()).collect();
    let group = prog.bind(ctx, &refs)?;
    prog.run_once(ctx, "main", &group, groups)?;
    Ok((
        buffers::read(ctx, &bufs[6], a.n())?,
        buffers::read(ctx, &bufs[7], a.n())?,
    ))
}
