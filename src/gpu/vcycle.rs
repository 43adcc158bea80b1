//! Host side of `shaders/vcycle.wgsl`: one smoothed-aggregation V-cycle (Vaněk, Mandel and
//! Brezina 1996; the hierarchy built once on the CPU by `solve::multigrid`) applied on the
//! device to u and v together, `z ≈ A⁻¹ r`. [`Hierarchy`] is the hierarchy in f32,
//! [`plan`] the V-cycle's steps (which kernel, on which level, from which buffers to which),
//! [`VCycle`] their bind groups and [`VCycle::encode`] their dispatches, and [`mirror`] the same
//! steps in f32 on the CPU. Imports only `gpu::` siblings below `arap`/`pcg`, `solve`
//! (the hierarchy) and `error`.

use super::GpuContext;
use super::buffers;
use super::gate::Gate;
use super::program::{Bind, Kernel, Program, Res};
use super::vcycle_tail::{self, TAIL_ROWS, Tail, TailKernel, TailStep, kind};
use crate::error::{GpuError, Result};
use crate::solve::multigrid::{Csr as Csr64, Multigrid};

pub const SHADER: &str = include_str!("../../shaders/vcycle.wgsl");
pub const WG: u32 = 64;

/// `vcycle.wgsl`'s uniform: `n` output rows, `cols` of the dense coarse inverse.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub cols: u32,
    pub _pad: u32,
}

/// Bindings: params, row_ptr, col, val, wdinv, x, b, out.
pub const KERNEL: Kernel = Kernel {
    label: "vcycle",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
    ],
    entries: &[
        "jacobi",
        "jacobi_zero",
        "jacobi_twice_zero",
        "residual",
        "to_coarse",
        "to_fine",
        "coarse",
    ],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// A matrix in compressed rows, f32 (the diagonal inside its row).
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    pub row_ptr: Vec<u32>,
    pub col: Vec<u32>,
    pub val: Vec<f32>,
}

impl Rows {
    fn of(m: &Csr64) -> Rows {
        Rows {
            row_ptr: m.ptr.iter().map(|&p| p as u32).collect(),
            col: m.idx.clone(),
            val: m.val.iter().map(|&v| v as f32).collect(),
        }
    }

    fn rows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// `Σ_e val[e] x[col[e]]` over row `i`, in stored order (as the kernel).
    fn row_dot(&self, i: usize, x: &[[f32; 2]]) -> [f32; 2] {
        let mut acc = [0.0f32; 2];
        for e in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
            let xj = x[self.col[e] as usize];
            acc[0] += self.val[e] * xj[0];
            acc[1] += self.val[e] * xj[1];
        }
        acc
    }
}

/// One level above the coarsest: `A`, `ω / a_ii`, `P` (from the next level) and `R = Pᵀ`.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    pub a: Rows,
    pub wdinv: Vec<f32>,
    pub p: Rows,
    pub r: Rows,
}

/// A [`Multigrid`] in f32: the levels, the coarsest level's dense inverse (row-major) and the
/// sweeps before and after each coarse correction.
#[derive(Debug, Clone, PartialEq)]
pub struct Hierarchy {
    pub levels: Vec<Level>,
    pub coarse_inv: Vec<f32>,
    pub coarse_n: usize,
    pub sweeps: usize,
}

impl Hierarchy {
    pub fn of(m: &Multigrid) -> Hierarchy {
        let levels = m
            .levels()
            .iter()
            .map(|l| Level {
                a: Rows::of(l.a),
                wdinv: l.omega_inv_diag.iter().map(|&v| v as f32).collect(),
                p: Rows::of(l.p),
                r: Rows::of(l.r),
            })
            .collect();
        let coarse_n = *m.sizes().last().unwrap_or(&0);
        Hierarchy {
            levels,
            coarse_inv: m.coarse_inverse().iter().map(|&v| v as f32).collect(),
            coarse_n,
            sweeps: m.sweeps().max(1),
        }
    }

    /// Unknowns of level `l` (the coarsest is `levels.len()`).
    pub fn n(&self, l: usize) -> usize {
        self.levels.get(l).map_or(self.coarse_n, |v| v.a.rows())
    }

    /// The largest array the V-cycle binds whole, in bytes (it never splits a binding).
    pub fn largest_array_bytes(&self) -> u64 {
        let m = |r: &Rows| 4 * r.col.len().max(r.row_ptr.len()) as u64;
        self.levels
            .iter()
            .map(|l| m(&l.a).max(m(&l.p)).max(m(&l.r)).max(8 * l.a.rows() as u64))
            .fold(4 * self.coarse_inv.len() as u64, u64::max)
    }

    /// Bytes each application reads and writes, from the sizes (counters and cost model).
    pub fn bytes_per_cycle(&self) -> u64 {
        plan(self).iter().map(|s| self.step_bytes(s)).sum()
    }

    /// [`Hierarchy::bytes_per_cycle`] by kernel entry and level (`jacobi L0`, ...), in plan
    /// order of first use.
    pub fn bytes_by_step(&self) -> Vec<(String, u64)> {
        let mut out: Vec<(String, u64)> = Vec::new();
        for s in plan(self) {
            let name = format!("{} L{}", s.entry.name(), s.level);
            let b = self.step_bytes(&s);
            match out.iter_mut().find(|(n, _)| *n == name) {
                Some(e) => e.1 += b,
                None => out.push((name, b)),
            }
        }
        out
    }

    fn step_bytes(&self, s: &Step) -> u64 {
        let n = self.n(s.level) as u64;
        let rows = |m: &Rows| 8 * m.col.len() as u64 + 4 * m.row_ptr.len() as u64;
        // Each stored entry reads its column, its value and its x (vec2, 8 bytes).
        let mat = |m: &Rows| rows(m) + 8 * m.col.len() as u64;
        let l = self.levels.get(s.level);
        let out_rows = match s.entry {
            Entry::ToCoarse => self.n(s.level + 1) as u64,
            _ => n,
        };
        let body = match (s.entry, l) {
            (Entry::Smooth | Entry::Residual, Some(l)) => mat(&l.a),
            // The gathered x1 = ω D⁻¹ b reads b (8 bytes) and ω / a_jj (4) per entry.
            (Entry::SmoothZeroTwice, Some(l)) => mat(&l.a) + 4 * l.a.col.len() as u64,
            (Entry::ToCoarse, Some(l)) => mat(&l.r),
            (Entry::ToFine, Some(l)) => mat(&l.p),
            (Entry::Coarse, _) => 4 * self.coarse_inv.len() as u64 + 8 * n,
            _ => 0,
        };
        // wdinv and b (sweeps, residual, to_fine) and the written vector.
        body + 16 * out_rows + 8 * out_rows
    }
}

/// The kernel's entry points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Entry {
    Smooth,
    SmoothZero,
    /// Two sweeps from `x = 0` in one dispatch (the first recomputed per column).
    SmoothZeroTwice,
    Residual,
    ToCoarse,
    ToFine,
    Coarse,
}

impl Entry {
    pub fn name(self) -> &'static str {
        match self {
            Entry::Smooth => "jacobi",
            Entry::SmoothZero => "jacobi_zero",
            Entry::SmoothZeroTwice => "jacobi_twice_zero",
            Entry::Residual => "residual",
            Entry::ToCoarse => "to_coarse",
            Entry::ToFine => "to_fine",
            Entry::Coarse => "coarse",
        }
    }
}

/// A level's vectors: its right-hand side, two iterates (written in turn) and its residual.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Vector {
    B(usize),
    X0(usize),
    X1(usize),
    T(usize),
}

/// One dispatch of the V-cycle: `out = entry(x, b)` with level `level`'s matrices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Step {
    pub entry: Entry,
    pub level: usize,
    pub x: Vector,
    pub b: Vector,
    pub out: Vector,
}

/// The steps of one V-cycle from `z = 0` with the right-hand side in `B(0)`; the result ends
/// in the returned vector of level 0. `ν` sweeps before and after (the same damped Jacobi),
/// restriction by `R = Pᵀ`, the coarsest level by its inverse.
pub fn plan(h: &Hierarchy) -> Vec<Step> {
    let mut steps = Vec::new();
    plan_level(h, 0, &mut steps);
    steps
}

/// Where [`plan`] leaves the result.
pub fn result(h: &Hierarchy) -> Vector {
    plan_level(h, 0, &mut Vec::new())
}

fn plan_level(h: &Hierarchy, l: usize, steps: &mut Vec<Step>) -> Vector {
    if l == h.levels.len() {
        steps.push(Step {
            entry: Entry::Coarse,
            level: l,
            x: Vector::B(l),
            b: Vector::B(l),
            out: Vector::X0(l),
        });
        return Vector::X0(l);
    }
    let (mut cur, mut other) = (Vector::X0(l), Vector::X1(l));
    let sweep = |steps: &mut Vec<Step>, cur: &mut Vector, other: &mut Vector| {
        steps.push(Step {
            entry: Entry::Smooth,
            level: l,
            x: *cur,
            b: Vector::B(l),
            out: *other,
        });
        std::mem::swap(cur, other);
    };
    // The first two sweeps from zero are one dispatch.
    let first = if h.sweeps >= 2 { 2 } else { 1 };
    steps.push(Step {
        entry: if first == 2 {
            Entry::SmoothZeroTwice
        } else {
            Entry::SmoothZero
        },
        level: l,
        x: Vector::B(l),
        b: Vector::B(l),
        out: cur,
    });
    for _ in first..h.sweeps {
        sweep(steps, &mut cur, &mut other);
    }
    steps.push(Step {
        entry: Entry::Residual,
        level: l,
        x: cur,
        b: Vector::B(l),
        out: Vector::T(l),
    });
    steps.push(Step {
        entry: Entry::ToCoarse,
        level: l,
        x: Vector::T(l),
        b: Vector::T(l),
        out: Vector::B(l + 1),
    });
    let e = plan_level(h, l + 1, steps);
    steps.push(Step {
        entry: Entry::ToFine,
        level: l,
        x: e,
        b: cur,
        out: other,
    });
    std::mem::swap(&mut cur, &mut other);
    for _ in 0..h.sweeps {
        sweep(steps, &mut cur, &mut other);
    }
    cur
}

/// The vectors of every level, as the mirror holds them.
struct Vectors {
    v: Vec<[Vec<[f32; 2]>; 4]>,
}

impl Vectors {
    /// Every level's four vectors, zero.
    fn zeros(h: &Hierarchy) -> Vectors {
        Vectors {
            v: (0..=h.levels.len())
                .map(|l| {
                    let n = h.n(l);
                    std::array::from_fn(|_| vec![[0.0f32; 2]; n])
                })
                .collect(),
        }
    }

    fn slot(v: Vector) -> (usize, usize) {
        match v {
            Vector::B(l) => (l, 0),
            Vector::X0(l) => (l, 1),
            Vector::X1(l) => (l, 2),
            Vector::T(l) => (l, 3),
        }
    }

    fn get(&self, v: Vector) -> &[[f32; 2]] {
        let (l, k) = Vectors::slot(v);
        &self.v[l][k]
    }
}

/// One step in f32 on the CPU: the kernel's loop, row by row in the same order.
pub fn mirror_step(h: &Hierarchy, s: &Step, x: &[[f32; 2]], b: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let l = h.levels.get(s.level);
    let n = match s.entry {
        Entry::ToCoarse => h.n(s.level + 1),
        _ => h.n(s.level),
    };
    (0..n)
        .map(|i| match (s.entry, l) {
            (Entry::Smooth, Some(l)) => {
                let ax = l.a.row_dot(i, x);
                let w = l.wdinv[i];
                [
                    x[i][0] + w * (b[i][0] - ax[0]),
                    x[i][1] + w * (b[i][1] - ax[1]),
                ]
            }
            (Entry::SmoothZero, Some(l)) => [l.wdinv[i] * b[i][0], l.wdinv[i] * b[i][1]],
            (Entry::SmoothZeroTwice, Some(l)) => {
                // x1 = ω D⁻¹ b, then x1 + ω D⁻¹ (b − A x1), x1 recomputed per column.
                let x1 = |j: usize| [l.wdinv[j] * b[j][0], l.wdinv[j] * b[j][1]];
                let mut ax = [0.0f32; 2];
                for e in l.a.row_ptr[i] as usize..l.a.row_ptr[i + 1] as usize {
                    let xj = x1(l.a.col[e] as usize);
                    ax[0] += l.a.val[e] * xj[0];
                    ax[1] += l.a.val[e] * xj[1];
                }
                let (xi, w) = (x1(i), l.wdinv[i]);
                [xi[0] + w * (b[i][0] - ax[0]), xi[1] + w * (b[i][1] - ax[1])]
            }
            (Entry::Residual, Some(l)) => {
                let ax = l.a.row_dot(i, x);
                [b[i][0] - ax[0], b[i][1] - ax[1]]
            }
            (Entry::ToCoarse, Some(l)) => l.r.row_dot(i, x),
            (Entry::ToFine, Some(l)) => {
                let px = l.p.row_dot(i, x);
                [b[i][0] + px[0], b[i][1] + px[1]]
            }
            (Entry::Coarse, _) => {
                let mut acc = [0.0f32; 2];
                for (j, xj) in x.iter().enumerate().take(h.coarse_n) {
                    let a = h.coarse_inv[i * h.coarse_n + j];
                    acc[0] += a * xj[0];
                    acc[1] += a * xj[1];
                }
                acc
            }
            _ => [0.0; 2],
        })
        .collect()
}

/// The CPU mirror of one V-cycle: [`plan`]'s steps through [`mirror_step`].
pub fn mirror(h: &Hierarchy, r: &[[f32; 2]]) -> Vec<[f32; 2]> {
    let mut vs = Vectors::zeros(h);
    vs.v[0][0] = r.to_vec();
    for s in plan(h) {
        let y = mirror_step(h, &s, vs.get(s.x), vs.get(s.b));
        let (l, k) = Vectors::slot(s.out);
        vs.v[l][k] = y;
    }
    vs.get(result(h)).to_vec()
}

/// The kernel's kind of a step.
fn tail_kind(e: Entry) -> u32 {
    match e {
        Entry::Smooth => kind::SMOOTH,
        Entry::SmoothZero => kind::SMOOTH_ZERO,
        Entry::SmoothZeroTwice => kind::SMOOTH_ZERO_TWICE,
        Entry::Residual => kind::RESIDUAL,
        Entry::ToCoarse => kind::TO_COARSE,
        Entry::ToFine => kind::TO_FINE,
        Entry::Coarse => kind::COARSE,
    }
}

/// The steps of `plan` (of `h`) from the first level with at most `rows` unknowns, laid out
/// for `vcycle_tail.wgsl`, each pool range at a multiple of `align` items; `None` where that
/// leaves fewer than two steps to fold into one launch.
pub fn tail_of(h: &Hierarchy, plan: &[Step], rows: usize, align: usize) -> Option<Tail> {
    let first = (1..=h.levels.len()).find(|&l| h.n(l) <= rows)?;
    let steps: Vec<&Step> = plan.iter().filter(|s| s.level >= first).collect();
    if steps.len() < 2 {
        return None;
    }
    let align = align.max(1);
    let mut t = Tail {
        first,
        steps: Vec::new(),
        row_ptr: Vec::new(),
        col: Vec::new(),
        val: Vec::new(),
        wdinv: Vec::new(),
        offsets: Vec::new(),
        pool_len: 0,
    };
    for l in first..=h.levels.len() {
        let mut o = [0u32; 4];
        for slot in &mut o {
            *slot = t.pool_len as u32;
            t.pool_len += h.n(l).max(1).div_ceil(align) * align;
        }
        t.offsets.push(o);
    }
    // Each level's A, R, P and ω / a_ii once, then the dense inverse.
    let append = |t: &mut Tail, m: &Rows| -> u32 {
        let at = t.row_ptr.len() as u32;
        let e0 = t.col.len() as u32;
        t.row_ptr.extend(m.row_ptr.iter().map(|&p| p + e0));
        t.col.extend(&m.col);
        t.val.extend(&m.val);
        at
    };
    let mut mats = Vec::new();
    for lv in &h.levels[first..] {
        let a = append(&mut t, &lv.a);
        let r = append(&mut t, &lv.r);
        let p = append(&mut t, &lv.p);
        let wd = t.wdinv.len() as u32;
        t.wdinv.extend(&lv.wdinv);
        mats.push((a, r, p, wd));
    }
    let inverse = t.val.len() as u32;
    t.val.extend(&h.coarse_inv);
    for s in steps {
        let (a, r, p, wd) = mats.get(s.level - first).copied().unwrap_or((0, 0, 0, 0));
        let rows = match s.entry {
            Entry::ToCoarse => r,
            Entry::ToFine => p,
            Entry::Coarse => inverse,
            _ => a,
        };
        let n = match s.entry {
            Entry::ToCoarse => h.n(s.level + 1),
            _ => h.n(s.level),
        } as u32;
        let step = TailStep {
            kind: tail_kind(s.entry),
            n,
            rows,
            wd,
            x: tail_offset(&t, s.x),
            b: tail_offset(&t, s.b),
            out: tail_offset(&t, s.out),
            cols: h.coarse_n as u32,
        };
        t.steps.push(step);
    }
    Some(t)
}

/// Where `v`, a vector of a level of the tail, starts in its pool.
fn tail_offset(t: &Tail, v: Vector) -> u32 {
    let (l, k) = Vectors::slot(v);
    t.offsets[l - t.first][k]
}

/// [`mirror`] with the levels of `t` run by the tail's mirror instead of step by step (the
/// same bits: each row is summed the same way).
pub fn mirror_with_tail(h: &Hierarchy, r: &[[f32; 2]], t: &Tail) -> Vec<[f32; 2]> {
    let mut vs = Vectors::zeros(h);
    let mut pool = vec![[0.0f32; 2]; t.pool_len];
    let mut ran = false;
    vs.v[0][0] = r.to_vec();
    let level = |v: Vector| Vectors::slot(v).0;
    for s in plan(h) {
        if s.level >= t.first {
            if !ran {
                vcycle_tail::mirror(t, &mut pool);
                ran = true;
            }
            continue;
        }
        let get = |v: Vector| -> Vec<[f32; 2]> {
            if level(v) >= t.first {
                let o = tail_offset(t, v) as usize;
                pool[o..o + h.n(level(v))].to_vec()
            } else {
                vs.get(v).to_vec()
            }
        };
        let y = mirror_step(h, &s, &get(s.x), &get(s.b));
        if level(s.out) >= t.first {
            let o = tail_offset(t, s.out) as usize;
            pool[o..o + y.len()].copy_from_slice(&y);
        } else {
            let (l, k) = Vectors::slot(s.out);
            vs.v[l][k] = y;
        }
    }
    vs.get(result(h)).to_vec()
}

/// A level's matrices and vectors on the device.
struct LevelBuffers {
    a: [wgpu::Buffer; 3],
    p: Option<[wgpu::Buffer; 3]>,
    r: Option<[wgpu::Buffer; 3]>,
    wdinv: wgpu::Buffer,
    vectors: [wgpu::Buffer; 4],
}

/// The V-cycle on the device: the hierarchy uploaded once and every step's bind group built
/// once; [`VCycle::encode`] records the dispatches reading `r` and leaving `z`.
pub struct VCycle {
    program: Program,
    /// Each launch: a step of `vcycle.wgsl`, or the tail (`None`: one workgroup of
    /// `vcycle_tail.wgsl`).
    steps: Vec<(Option<Entry>, wgpu::BindGroup, (u32, u32))>,
    tail: Option<TailKernel>,
    /// `B(0)`: the right-hand side the caller writes.
    pub r: wgpu::Buffer,
    /// The buffer the result ends in.
    pub z: wgpu::Buffer,
    _keep: Vec<wgpu::Buffer>,
    _levels: Vec<LevelBuffers>,
}

impl VCycle {
    pub fn new(ctx: &GpuContext, h: &Hierarchy) -> Result<VCycle> {
        VCycle::reading(ctx, h, None)
    }

    /// As [`VCycle::new`], reading the right-hand side from `input` (the CG's residual) where
    /// given; the levels of at most [`TAIL_ROWS`] unknowns in one launch.
    pub fn reading(
        ctx: &GpuContext,
        h: &Hierarchy,
        input: Option<&wgpu::Buffer>,
    ) -> Result<VCycle> {
        VCycle::with_tail(ctx, h, input, TAIL_ROWS)
    }

    /// As [`VCycle::reading`], the tail from the first level of at most `tail_rows` unknowns
    /// (0: no tail).
    pub fn with_tail(
        ctx: &GpuContext,
        h: &Hierarchy,
        input: Option<&wgpu::Buffer>,
        tail_rows: usize,
    ) -> Result<VCycle> {
        let program = Program::of(ctx, &KERNEL)?;
        let max = ctx.device.limits().max_storage_buffer_binding_size;
        let upload = |name: &str, m: &Rows| -> Result<[wgpu::Buffer; 3]> {
            if 4 * m.col.len() as u64 > max {
                return Err(GpuError::Other(format!(
                    "multigrid {name}: {} entries exceed the largest storage binding ({max} bytes)",
                    m.col.len()
                ))
                .into());
            }
            Ok([
                buffers::storage(ctx, name, &m.row_ptr)?,
                buffers::storage(ctx, name, &m.col)?,
                buffers::storage(ctx, name, &m.val)?,
            ])
        };
        let mut levels = Vec::new();
        for l in 0..=h.levels.len() {
            let n = h.n(l).max(1);
            let vec = |name: &str| buffers::storage_zeroed::<[f32; 2]>(ctx, name, n);
            let b = match input {
                Some(r) if l == 0 => r.clone(),
                _ => vec("mg b")?,
            };
            let vectors = [b, vec("mg x0")?, vec("mg x1")?, vec("mg t")?];
            levels.push(match h.levels.get(l) {
                Some(lv) => LevelBuffers {
                    a: upload("mg A", &lv.a)?,
                    p: Some(upload("mg P", &lv.p)?),
                    r: Some(upload("mg R", &lv.r)?),
                    wdinv: buffers::storage(ctx, "mg wdinv", &lv.wdinv)?,
                    vectors,
                },
                None => {
                    if 4 * h.coarse_inv.len() as u64 > max {
                        return Err(GpuError::Other(format!(
                            "multigrid coarse inverse of {} unknowns exceeds the largest storage binding",
                            h.coarse_n
                        ))
                        .into());
                    }
                    LevelBuffers {
                        a: [
                            buffers::storage(ctx, "mg none", &[0u32, 0])?,
                            buffers::storage(ctx, "mg none", &[0u32])?,
                            buffers::storage(ctx, "mg inverse", &h.coarse_inv)?,
                        ],
                        p: None,
                        r: None,
                        wdinv: buffers::storage(ctx, "mg none", &[0f32])?,
                        vectors,
                    }
                }
            });
        }
        let steps_planned = plan(h);
        let align = (ctx.limits.min_storage_buffer_offset_alignment as usize / 8).max(1);
        let tail = tail_of(h, &steps_planned, tail_rows, align);
        let tail_kernel = match &tail {
            Some(t) => Some(TailKernel::new(ctx, t)?),
            None => None,
        };
        let buf = |v: Vector| -> Res<'_> {
            let (l, k) = Vectors::slot(v);
            match (&tail, &tail_kernel) {
                (Some(t), Some(tk)) if l >= t.first => {
                    let off = tail_offset(t, v) as u64;
                    Res::Part(&tk.pool, 8 * off, 8 * h.n(l).max(1) as u64)
                }
                _ => Res::Whole(&levels[l].vectors[k]),
            }
        };
        let mut keep = Vec::new();
        let mut steps = Vec::new();
        for s in steps_planned {
            if let (Some(t), Some(tk)) = (&tail, &tail_kernel)
                && s.level >= t.first
            {
                // The tail's steps are contiguous in the plan: one launch in their place.
                if steps
                    .iter()
                    .all(|st: &(Option<Entry>, _, _)| st.0.is_some())
                {
                    steps.push((None, tk.parts().1.clone(), (1, 1)));
                }
                continue;
            }
            let lv = &levels[s.level];
            let mat = match s.entry {
                Entry::ToCoarse => lv.r.as_ref().unwrap_or(&lv.a),
                Entry::ToFine => lv.p.as_ref().unwrap_or(&lv.a),
                _ => &lv.a,
            };
            let n = match s.entry {
                Entry::ToCoarse => h.n(s.level + 1),
                _ => h.n(s.level),
            } as u32;
            let groups = buffers::dispatch_size(ctx, n, WG);
            let params = buffers::uniform(
                ctx,
                "vcycle params",
                &Params {
                    n,
                    row_stride: groups.0 * WG,
                    cols: h.coarse_n as u32,
                    _pad: 0,
                },
            )?;
            let group = program.bind_res(
                ctx,
                &[
                    Res::Whole(&params),
                    Res::Whole(&mat[0]),
                    Res::Whole(&mat[1]),
                    Res::Whole(&mat[2]),
                    Res::Whole(&lv.wdinv),
                    buf(s.x),
                    buf(s.b),
                    buf(s.out),
                ],
            )?;
            keep.push(params);
            steps.push((Some(s.entry), group, groups));
        }
        let (rl, rk) = Vectors::slot(Vector::B(0));
        let (zl, zk) = Vectors::slot(result(h));
        Ok(VCycle {
            program,
            steps,
            tail: tail_kernel,
            r: levels[rl].vectors[rk].clone(),
            z: levels[zl].vectors[zk].clone(),
            _keep: keep,
            _levels: levels,
        })
    }

    /// Dispatches per application.
    pub fn dispatches(&self) -> usize {
        self.steps.len()
    }

    /// Records one V-cycle: `z ≈ A⁻¹ r`.
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>) {
        self.encode_gated(pass, None);
    }

    /// As [`VCycle::encode`], through `gate` where given (no workgroups once it is shut).
    pub fn encode_gated(&self, pass: &mut wgpu::ComputePass<'_>, gate: Option<&Gate>) {
        for (entry, group, groups) in &self.steps {
            let (program, name) = match (entry, &self.tail) {
                (Some(e), _) => (&self.program, e.name()),
                (None, Some(t)) => (t.parts().0, "main"),
                (None, None) => continue,
            };
            match gate {
                Some(g) => g.dispatch(program, pass, name, group, *groups),
                None => program.dispatch(pass, name, group, *groups),
            }
        }
    }

    /// The workgroup count of each dispatch, in order.
    pub fn workgroups(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.steps.iter().map(|s| s.2)
    }
}

/// Uploads `h`, runs one V-cycle on `r` and reads `z` back (tests, `unfold compare`).
pub fn run(ctx: &GpuContext, h: &Hierarchy, r: &[[f32; 2]]) -> Result<Vec<[f32; 2]>> {
    run_with_tail(ctx, h, r, TAIL_ROWS)
}

/// As [`run`], the tail from the first level of at most `tail_rows` unknowns (0: none).
pub fn run_with_tail(
    ctx: &GpuContext,
    h: &Hierarchy,
    r: &[[f32; 2]],
    tail_rows: usize,
) -> Result<Vec<[f32; 2]>> {
    let v = VCycle::with_tail(ctx, h, None, tail_rows)?;
    ctx.queue.write_buffer(&v.r, 0, bytemuck::cast_slice(r));
    super::program::submit(ctx, "vcycle", |pass| v.encode(pass))?;
    ctx.wait("vcycle")?;
    buffers::read(ctx, &v.z, r.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tail_table_computes_the_plans_steps_bit_for_bit() {
        for (rings, rows) in [(40, 200), (60, 512), (60, 3000)] {
            let a = laplacian(rings);
            let m = Multigrid::new(
                a.as_ref(),
                MultigridOptions {
                    coarse_size: 30,
                    ..Default::default()
                },
            )
            .unwrap();
            let h = Hierarchy::of(&m);
            let steps = plan(&h);
            let t = tail_of(&h, &steps, rows, 8).expect("a tail of several levels");
            assert!(t.first >= 1 && t.steps.len() >= 2);
            assert!(t.offsets.iter().flatten().all(|o| o % 8 == 0));
            assert!(h.n(t.first) <= rows && h.n(t.first - 1) > rows);
            // The plan step by step on the CPU, then with the tail's table in place of its
            // steps: the same bits.
            let r: Vec<[f32; 2]> = (0..h.n(0))
                .map(|i| [(i as f32 * 0.37).sin(), (i as f32 * 0.11).cos()])
                .collect();
            let want = mirror(&h, &r);
            let got = mirror_with_tail(&h, &r, &t);
            assert_eq!(want, got, "{rings} rings, tail from {rows} rows");
        }
    }
    use crate::solve::multigrid::{MultigridOptions, tests::laplacian};

    fn random(n: usize, seed: u64) -> Vec<[f32; 2]> {
        let mut s = seed;
        let mut f = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) as f32
        };
        (0..n).map(|_| [f(), f()]).collect()
    }

    #[test]
    fn the_mirror_is_the_f64_v_cycle_to_f32_rounding() {
        let a = laplacian(40);
        let mg = Multigrid::new(a.as_ref(), MultigridOptions::default()).unwrap();
        let h = Hierarchy::of(&mg);
        assert!(h.levels.len() >= 2, "levels {:?}", mg.sizes());
        let n = a.nrows();
        let r = random(n, 3);
        let z = mirror(&h, &r);
        for c in 0..2 {
            let rc: Vec<f64> = r.iter().map(|v| v[c] as f64).collect();
            let mut want = vec![0.0; n];
            mg.apply(&rc, &mut want);
            let norm = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let dev = (0..n).fold(0.0f64, |m, i| m.max((z[i][c] as f64 - want[i]).abs()));
            // A linear map through about 20 dependent f32 steps of up to ~20 terms each:
            // rounding of order 20 · 20 · 6e-8 ≈ 2.4e-5 of the largest entry at worst.
            eprintln!("column {c}: deviation {:.2e} of {norm:.3e}", dev / norm);
            assert!(dev <= 1e-4 * norm, "column {c}: {dev} against {norm}");
        }
    }

    #[test]
    fn the_plan_sweeps_restricts_solves_and_prolongs_each_level() {
        let a = laplacian(40);
        let mg = Multigrid::new(a.as_ref(), MultigridOptions::default()).unwrap();
        let h = Hierarchy::of(&mg);
        let steps = plan(&h);
        let nu = h.sweeps;
        // Per level: ν sweeps (the first two from zero one step), the residual, R, P, ν
        // sweeps; one coarse solve.
        assert_eq!(nu, 2);
        assert_eq!(steps.len(), h.levels.len() * (2 * nu + 2) + 1);
        assert_eq!(
            steps
                .iter()
                .filter(|s| s.entry == Entry::SmoothZeroTwice)
                .count(),
            h.levels.len()
        );
        assert_eq!(steps.iter().filter(|s| s.entry == Entry::Coarse).count(), 1);
        // No step writes a vector it reads.
        for s in &steps {
            assert!(s.out != s.x && s.out != s.b, "{s:?}");
        }
        assert!(matches!(result(&h), Vector::X0(0) | Vector::X1(0)));
        assert!(h.bytes_per_cycle() > 0);
        // The finest matrix's entries and the coarse inverse both bind whole.
        let big = h.largest_array_bytes();
        assert!(big >= 4 * h.levels[0].a.col.len() as u64);
        assert!(big >= 4 * (h.coarse_n * h.coarse_n) as u64);
    }
}
