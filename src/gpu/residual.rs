//! Host side of `shaders/residual.wgsl`: the true residual `r = b − A x` of the global step in
//! difference form, with the rounding scale `S` of the CG's stopping floor, and its f32 mirror.

use super::spmv::Csr;

pub const SHADER: &str = include_str!("../../shaders/residual.wgsl");
pub const WG: u32 = 64;

/// `(r, S)`: the residual and its rounding scale, per row.
pub type Residual = (Vec<[f32; 2]>, Vec<[f32; 2]>);

/// The CPU mirror of the kernel: `r_i = b_i − s_i x_i + Σ_e a_e (x_i − x_j)` in f32, column
/// order, and `S_i = |b_i| + |s_i x_i| + Σ_e |a_e (x_i − x_j)|`.
pub fn mirror(a: &Csr, x: &[[f32; 2]], b: &[[f32; 2]]) -> Residual {
    let n = a.n();
    let mut r = vec![[0.0f32; 2]; n];
    let mut s = vec![[0.0f32; 2]; n];
    for i in 0..n {
        for c in 0..2 {
            let pinned = a.row_sum[i] * x[i][c];
            let mut acc = b[i][c] - pinned;
            let mut sc = b[i][c].abs() + pinned.abs();
            for e in a.row_ptr[i] as usize..a.row_ptr[i + 1] as usize {
                let t = a.val[e] * (x[i][c] - x[a.col[e] as usize][c]);
                acc += t;
                sc += t.abs();
            }
            r[i][c] = acc;
            s[i][c] = sc;
        }
    }
    (r, s)
}

/// The compiled kernel; bindings: params, row_ptr, col, val, row_sum, x, b, r, scale.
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
            Bind::Read,
            Bind::Read,
            Bind::ReadWrite,
            Bind::ReadWrite,
        ],
        &["main"],
    )
}

/// Runs the kernel once on the device and reads `(r, S)` back (tests).
pub fn run(
    ctx: &super::GpuContext,
    a: &Csr,
    x: &[[f32; 2]],
    b: &[[f32; 2]],
) -> crate::Result<Residual> {
    use super::buffers;
    use super::program::Params;
    let n = a.n() as u32;
    let prog = program(ctx)?;
    let groups = buffers::dispatch_size(ctx, n, WG);
    let params = buffers::uniform(
        ctx,
        "residual params",
        &Params {
            n,
            row_stride: groups.0 * WG,
            a: 0,
            b: 0,
        },
    )?;
    let bufs = [
        buffers::storage(ctx, "row_ptr", &a.row_ptr)?,
        buffers::storage(ctx, "col", &a.col)?,
        buffers::storage(ctx, "val", &a.val)?,
        buffers::storage(ctx, "row_sum", &a.row_sum)?,
        buffers::storage(ctx, "x", x)?,
        buffers::storage(ctx, "b", b)?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "r", a.n())?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "scale", a.n())?,
    ];
    let refs: Vec<&wgpu::Buffer> = std::iter::once(&params).chain(bufs.iter()).collect();
    let group = prog.bind(ctx, &refs)?;
    prog.run_once(ctx, "main", &group, groups)?;
    Ok((
        buffers::read(ctx, &bufs[6], a.n())?,
        buffers::read(ctx, &bufs[7], a.n())?,
    ))
}
