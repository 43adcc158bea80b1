//! Host side of `shaders/spmv.wgsl`: the reduced cotangent Laplacian as gather-CSR with the
//! diagonal apart, and the f32 mirror of `y = A x`.

use faer::sparse::SparseColMatRef;

pub const SHADER: &str = include_str!("../../shaders/spmv.wgsl");
pub const WG: u32 = 64;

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

/// The compiled kernel; bindings: params, row_ptr, col, val, diag, x, y.
pub fn program(ctx: &super::GpuContext) -> crate::Result<super::program::Program> {
    use super::program::{Bind, Program};
    Program::new(
        ctx,
        "spmv",
        SHADER,
        &[
            Bind::Uniform,
            Bind::Read,
            Bind::Read,
            Bind::Read,
            Bind::Read,
            Bind::Read,
            Bind::ReadWrite,
        ],
        &["main"],
    )
}

/// Runs the kernel once, `y = A x` on the device, and reads `y` back (tests, `unfold compare`).
pub fn run(ctx: &super::GpuContext, a: &Csr, x: &[[f32; 2]]) -> crate::Result<Vec<[f32; 2]>> {
    use super::buffers;
    use super::program::Params;
    let n = a.n() as u32;
    let prog = program(ctx)?;
    let groups = buffers::dispatch_size(ctx, n, WG);
    let params = buffers::uniform(
        ctx,
        "spmv params",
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
        buffers::storage(ctx, "diag", &a.diag)?,
        buffers::storage(ctx, "x", x)?,
        buffers::storage_zeroed::<[f32; 2]>(ctx, "y", a.n())?,
    ];
    let group = prog.bind(
        ctx,
        &[
            &params, &bufs[0], &bufs[1], &bufs[2], &bufs[3], &bufs[4], &bufs[5],
        ],
    )?;
    prog.run_once(ctx, "main", &group, groups)?;
    buffers::read(ctx, &bufs[5], a.n())
}
