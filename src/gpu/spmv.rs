//! Host side of `shaders/spmv.wgsl`: the reduced cotangent Laplacian as gather-CSR with the
//! diagonal apart, the kernel `y = A x` ([`Spmv`]) and its f32 mirror. Imports only `gpu::`
//! siblings below `arap`/`pcg`, `error` and faer.

use faer::sparse::SparseColMatRef;

use super::GpuContext;
use super::buffers;
use super::gate::Gate;
use super::program::{Bind, Kernel, Program, Res, Segments};
use super::segments::RowRange;
use crate::error::Result;

pub const SHADER: &str = include_str!("../../shaders/spmv.wgsl");
pub const WG: u32 = 64;

/// `spmv.wgsl`'s uniform: rows `row0 .. row0 + n`, `col` and `val` bound from entry `e_base`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub row0: u32,
    pub e_base: u32,
}

/// Bindings: params, row_ptr, col, val, diag, x, y.
pub const KERNEL: Kernel = Kernel {
    label: "spmv",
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

/// A symmetric matrix as full rows: off-diagonal entries in column order, the diagonal apart.
#[derive(Debug, Clone)]
pub struct Csr {
    pub row_ptr: Vec<u32>,
    pub col: Vec<u32>,
    pub val: Vec<f32>,
    pub diag: Vec<f32>,
    /// The same entries in f64, for residuals.
    pub val64: Vec<f64>,
    pub diag64: Vec<f64>,
    /// `s_i = Σ_j a_ij` (summed in f64): the weight to the eliminated pinned vertex, zero up to
    /// rounding elsewhere; the difference-form residual ([`super::residual`]) reads it.
    pub row_sum: Vec<f32>,
}

impl Csr {
    /// Full rows of the symmetric matrix whose lower triangle is `a` (compressed columns).
    pub fn from_lower(a: SparseColMatRef<'_, usize, f64>) -> Csr {
        let n = a.nrows();
        let mut diag64 = vec![0.0; n];
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        for j in 0..n {
            for (&i, &v) in a
                .symbolic()
                .row_idx_of_col_raw(j)
                .iter()
                .zip(a.val_of_col(j))
            {
                if i == j {
                    diag64[i] += v;
                } else {
                    rows[i].push((j as u32, v));
                    rows[j].push((i as u32, v));
                }
            }
        }
        let mut row_ptr = Vec::with_capacity(n + 1);
        let (mut col, mut val64) = (Vec::new(), Vec::new());
        row_ptr.push(0u32);
        for r in rows.iter_mut() {
            r.sort_by_key(|e| e.0);
            for &(c, v) in r.iter() {
                col.push(c);
                val64.push(v);
            }
            row_ptr.push(col.len() as u32);
        }
        let row_sum = (0..n)
            .map(|i| {
                (diag64[i]
                    + val64[row_ptr[i] as usize..row_ptr[i + 1] as usize]
                        .iter()
                        .sum::<f64>()) as f32
            })
            .collect();
        Csr {
            row_sum,
            row_ptr,
            col,
            val: val64.iter().map(|&v| v as f32).collect(),
            diag: diag64.iter().map(|&v| v as f32).collect(),
            val64,
            diag64,
        }
    }

    pub fn n(&self) -> usize {
        self.diag.len()
    }

    /// `Σ_j |a_ij|`, the absolute sum of row `i`.
    fn row_abs_sum(&self, i: usize) -> f64 {
        self.diag64[i].abs()
            + (self.row_ptr[i]..self.row_ptr[i + 1])
                .map(|e| self.val64[e as usize].abs())
                .sum::<f64>()
    }

    /// Root mean square of the absolute row sums: `‖|A| |x|‖₂ / ‖x‖₂` for an `x` spread over
    /// the mesh, the scale of the rounding floor of `A x` (the largest row sum, `‖A‖∞`, would
    /// overstate it wherever a few rows are heavy).
    pub fn rms_row_sum(&self) -> f64 {
        let n = self.n().max(1) as f64;
        ((0..self.n())
            .map(|i| self.row_abs_sum(i).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    }

    /// `‖A‖∞`, the largest absolute row sum.
    pub fn inf_norm(&self) -> f64 {
        (0..self.n())
            .map(|i| self.row_abs_sum(i))
            .fold(0.0, f64::max)
    }

    /// `y = A x` in f64, or `|A| x` when `abs` (x given already as `|x|` then).
    fn apply_f64(&self, x: &[[f64; 2]], abs: bool) -> Vec<[f64; 2]> {
        let v = |a: f64| if abs { a.abs() } else { a };
        (0..self.n())
            .map(|i| {
                let d = v(self.diag64[i]);
                let mut acc = [d * x[i][0], d * x[i][1]];
                for e in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
                    let (a, xj) = (v(self.val64[e]), x[self.col[e] as usize]);
                    acc[0] += a * xj[0];
                    acc[1] += a * xj[1];
                }
                acc
            })
            .collect()
    }

    /// `(|A| |x|)_i` in f64: the scale of each row's rounding error.
    pub fn abs_product(&self, x: &[[f32; 2]]) -> Vec<[f64; 2]> {
        let ax: Vec<[f64; 2]> = x
            .iter()
            .map(|v| [(v[0] as f64).abs(), (v[1] as f64).abs()])
            .collect();
        self.apply_f64(&ax, true)
    }

    /// `y = A x` in f64 (for backward errors).
    pub fn apply64(&self, x: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.apply_f64(x, false)
    }
}

/// The CPU mirror of the kernel: the same loop in f32.
pub fn mirror(a: &Csr, x: &[[f32; 2]]) -> Vec<[f32; 2]> {
    (0..a.n())
        .map(|i| {
            let mut acc = [a.diag[i] * x[i][0], a.diag[i] * x[i][1]];
            for e in a.row_ptr[i] as usize..a.row_ptr[i + 1] as usize {
                let xj = x[a.col[e] as usize];
                acc[0] += a.val[e] * xj[0];
                acc[1] += a.val[e] * xj[1];
            }
            acc
        })
        .collect()
}

/// A [`Csr`] on the device.
pub struct CsrBuffers {
    pub row_ptr: wgpu::Buffer,
    pub col: wgpu::Buffer,
    pub val: wgpu::Buffer,
    pub diag: wgpu::Buffer,
    pub row_sum: wgpu::Buffer,
}

impl CsrBuffers {
    pub fn upload(ctx: &GpuContext, a: &Csr) -> Result<CsrBuffers> {
        Ok(CsrBuffers {
            row_ptr: buffers::storage(ctx, "row_ptr", &a.row_ptr)?,
            col: buffers::storage(ctx, "col", &a.col)?,
            val: buffers::storage(ctx, "val", &a.val)?,
            diag: buffers::storage(ctx, "diag", &a.diag)?,
            row_sum: buffers::storage(ctx, "row_sum", &a.row_sum)?,
        })
    }
}

/// The compiled kernel.
pub struct Spmv {
    program: Program,
}

impl Spmv {
    pub fn new(ctx: &GpuContext) -> Result<Spmv> {
        Ok(Spmv {
            program: Program::of(ctx, &KERNEL)?,
        })
    }

    /// `y = A x` over `ranges`, one dispatch per row range whose CSR entries bind; the
    /// uniforms go to `keep`.
    pub fn bind_ranges(
        &self,
        ctx: &GpuContext,
        a: &CsrBuffers,
        ranges: &[RowRange],
        x: &wgpu::Buffer,
        y: &wgpu::Buffer,
        keep: &mut Vec<wgpu::Buffer>,
    ) -> Result<Segments> {
        let mut out = Vec::new();
        for rr in ranges {
            let groups = buffers::dispatch_size(ctx, rr.rows.len() as u32, WG);
            let params = buffers::uniform(
                ctx,
                "spmv params",
                &Params {
                    n: rr.rows.len() as u32,
                    row_stride: groups.0 * WG,
                    row0: rr.rows.start,
                    e_base: rr.base,
                },
            )?;
            use Res::Whole as W;
            let group = self.program.bind_res(
                ctx,
                &[
                    W(&params),
                    W(&a.row_ptr),
                    Res::items(&a.col, rr.base..rr.end, 4),
                    Res::items(&a.val, rr.base..rr.end, 4),
                    W(&a.diag),
                    W(x),
                    W(y),
                ],
            )?;
            out.push((group, groups));
            keep.push(params);
        }
        Ok(out)
    }

    /// Records `y = A x` (one dispatch per segment).
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, segments: &Segments) {
        self.program.dispatch_all(pass, "main", segments);
    }

    /// As [`Spmv::encode`], through `gate` (no workgroups once it is shut).
    pub fn encode_gated(&self, pass: &mut wgpu::ComputePass<'_>, segments: &Segments, gate: &Gate) {
        for (group, groups) in segments {
            gate.dispatch(&self.program, pass, "main", group, *groups);
        }
    }
}

/// The compiled kernel as a bare [`Program`].
#[deprecated(note = "use Spmv::new")]
pub fn program(ctx: &GpuContext) -> Result<Program> {
    Program::of(ctx, &KERNEL)
}

/// Runs the kernel once, `y = A x` on the device, and reads `y` back (tests, `unfold compare`).
pub fn run(ctx: &GpuContext, a: &Csr, x: &[[f32; 2]]) -> Result<Vec<[f32; 2]>> {
    let k = Spmv::new(ctx)?;
    let m = CsrBuffers::upload(ctx, a)?;
    let xb = buffers::storage(ctx, "x", x)?;
    let y = buffers::storage_zeroed::<[f32; 2]>(ctx, "y", a.n())?;
    let ranges = super::segments::Limits::of(ctx).by_rows(&a.row_ptr, 4)?;
    let mut keep = Vec::new();
    let segments = k.bind_ranges(ctx, &m, &ranges, &xb, &y, &mut keep)?;
    super::program::submit(ctx, "spmv", |pass| k.encode(pass, &segments))?;
    ctx.wait("spmv")?;
    buffers::read(ctx, &y, a.n())
}
