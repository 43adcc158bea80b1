//! Host side of `shaders/vcycle_tail.wgsl`: the V-cycle's coarse tail (every level with at
//! most [`TAIL_ROWS`] unknowns, down to the coarsest level's inverse and back) as one dispatch
//! of one workgroup instead of six launches a level. [`Tail`] is the kernel's table of steps,
//! their matrices as one compressed-row array and their vectors as ranges of one pool
//! (`gpu::vcycle::tail_of` lays a plan out so); [`mirror`] runs the table on the CPU in f32,
//! row for row as `gpu::vcycle::mirror_step`. Imports only `gpu::buffers`, `gpu::program`
//! and `error`.

use super::GpuContext;
use super::buffers;
use super::program::{Bind, Kernel, Program};
use crate::error::Result;

pub const SHADER: &str = include_str!("../../shaders/vcycle_tail.wgsl");
pub const WG: u32 = 256;
/// Levels of at most this many unknowns join the tail: two rows an invocation, so a step of
/// the tail costs about what a launch costs.
pub const TAIL_ROWS: usize = 512;

/// `vcycle_tail.wgsl`'s uniform: the steps of the table.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub steps: u32,
    pub _pad: [u32; 3],
}

/// One row of the kernel's table (its `Step`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct TailStep {
    pub kind: u32,
    pub n: u32,
    pub rows: u32,
    pub wd: u32,
    pub x: u32,
    pub b: u32,
    pub out: u32,
    pub cols: u32,
}

/// Bindings: params, steps, row_ptr, col, val, wdinv, pool.
pub const KERNEL: Kernel = Kernel {
    label: "vcycle_tail",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
    ],
    entries: &["main"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// The kernel's step kinds.
pub mod kind {
    pub const SMOOTH: u32 = 0;
    pub const SMOOTH_ZERO: u32 = 1;
    pub const SMOOTH_ZERO_TWICE: u32 = 2;
    pub const RESIDUAL: u32 = 3;
    pub const TO_COARSE: u32 = 4;
    pub const TO_FINE: u32 = 5;
    pub const COARSE: u32 = 6;
}

/// A V-cycle's tail laid out for the kernel (`gpu::vcycle::tail_of` builds it).
#[derive(Debug, Clone, PartialEq)]
pub struct Tail {
    /// The first level of the tail.
    pub first: usize,
    pub steps: Vec<TailStep>,
    pub row_ptr: Vec<u32>,
    pub col: Vec<u32>,
    pub val: Vec<f32>,
    pub wdinv: Vec<f32>,
    /// `[B, X0, X1, T]` of each level from `first` on: offset in the pool (vec2 items).
    pub offsets: Vec<[u32; 4]>,
    pub pool_len: usize,
}

/// The CPU mirror: the table's steps in order on `pool`, each row as the kernel sums it.
pub fn mirror(t: &Tail, pool: &mut [[f32; 2]]) {
    for s in &t.steps {
        let (x, b, wd) = (s.x as usize, s.b as usize, s.wd as usize);
        let rp = |i: usize| {
            let k = s.rows as usize + i;
            t.row_ptr[k] as usize..t.row_ptr[k + 1] as usize
        };
        let dot = |pool: &[[f32; 2]], i: usize| {
            let mut acc = [0.0f32; 2];
            for e in rp(i) {
                let v = pool[x + t.col[e] as usize];
                acc[0] += t.val[e] * v[0];
                acc[1] += t.val[e] * v[1];
            }
            acc
        };
        let out: Vec<[f32; 2]> = (0..s.n as usize)
            .map(|i| match s.kind {
                kind::SMOOTH => {
                    let (ax, w) = (dot(pool, i), t.wdinv[wd + i]);
                    let (xi, bi) = (pool[x + i], pool[b + i]);
                    [xi[0] + w * (bi[0] - ax[0]), xi[1] + w * (bi[1] - ax[1])]
                }
                kind::SMOOTH_ZERO => {
                    let (w, bi) = (t.wdinv[wd + i], pool[b + i]);
                    [w * bi[0], w * bi[1]]
                }
                kind::SMOOTH_ZERO_TWICE => {
                    let x1 = |j: usize| {
                        let (w, bj) = (t.wdinv[wd + j], pool[b + j]);
                        [w * bj[0], w * bj[1]]
                    };
                    let mut ax = [0.0f32; 2];
                    for e in rp(i) {
                        let v = x1(t.col[e] as usize);
                        ax[0] += t.val[e] * v[0];
                        ax[1] += t.val[e] * v[1];
                    }
                    let (xi, w, bi) = (x1(i), t.wdinv[wd + i], pool[b + i]);
                    [xi[0] + w * (bi[0] - ax[0]), xi[1] + w * (bi[1] - ax[1])]
                }
                kind::RESIDUAL => {
                    let (ax, bi) = (dot(pool, i), pool[b + i]);
                    [bi[0] - ax[0], bi[1] - ax[1]]
                }
                kind::TO_COARSE => dot(pool, i),
                kind::TO_FINE => {
                    let (px, bi) = (dot(pool, i), pool[b + i]);
                    [bi[0] + px[0], bi[1] + px[1]]
                }
                _ => {
                    let c = s.cols as usize;
                    let mut acc = [0.0f32; 2];
                    for j in 0..c {
                        let a = t.val[s.rows as usize + i * c + j];
                        let v = pool[x + j];
                        acc[0] += a * v[0];
                        acc[1] += a * v[1];
                    }
                    acc
                }
            })
            .collect();
        let o = s.out as usize;
        pool[o..o + out.len()].copy_from_slice(&out);
    }
}

/// The tail on the device: its table and arrays uploaded, one bind group.
pub struct TailKernel {
    program: Program,
    group: wgpu::BindGroup,
    /// The pool of the tail's vectors (the levels above bind ranges of it).
    pub pool: wgpu::Buffer,
    _keep: Vec<wgpu::Buffer>,
}

impl TailKernel {
    pub fn new(ctx: &GpuContext, t: &Tail) -> Result<TailKernel> {
        let program = Program::of(ctx, &KERNEL)?;
        let params = buffers::uniform(
            ctx,
            "tail params",
            &Params {
                steps: t.steps.len() as u32,
                _pad: [0; 3],
            },
        )?;
        // `buffers::storage` pads an empty array to 16 zero bytes, so every binding is valid.
        let steps = buffers::storage(ctx, "tail steps", &t.steps)?;
        let row_ptr = buffers::storage(ctx, "tail row_ptr", &t.row_ptr)?;
        let col = buffers::storage(ctx, "tail col", &t.col)?;
        let val = buffers::storage(ctx, "tail val", &t.val)?;
        let wdinv = buffers::storage(ctx, "tail wdinv", &t.wdinv)?;
        let pool = buffers::storage_zeroed::<[f32; 2]>(ctx, "tail pool", t.pool_len)?;
        let group = program.bind(ctx, &[&params, &steps, &row_ptr, &col, &val, &wdinv, &pool])?;
        Ok(TailKernel {
            program,
            group,
            pool,
            _keep: vec![params, steps, row_ptr, col, val, wdinv],
        })
    }

    /// The bind group and program, for a dispatch of one workgroup.
    pub fn parts(&self) -> (&Program, &wgpu::BindGroup) {
        (&self.program, &self.group)
    }
}
