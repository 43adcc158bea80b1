//! Host side of `shaders/rhs.wgsl`: the right-hand-side gather ([`Gather`]), with its f32
//! mirror. Imports only `gpu::` siblings below `arap`, `backend::ArapSystem` and `error`.

use super::GpuContext;
use super::buffers;
use super::program::{Bind, Kernel, Program, Res, Segments};
use super::segments::Limits;
use crate::error::Result;

pub const SHADER: &str = include_str!("../../shaders/rhs.wgsl");
pub const WG: u32 = 64;

/// The gather's uniform (`rhs.wgsl`'s `Params`): rows `row0 .. row0 + n`, `corners` bound from
/// entry `e_base`, `q` from triangle `t0` to `t1`; `first` starts from the pinned term.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n: u32,
    pub row_stride: u32,
    pub row0: u32,
    pub e_base: u32,
    pub t0: u32,
    pub t1: u32,
    pub first: u32,
    pub _pad: u32,
}

#[deprecated(note = "renamed to rhs::Params")]
pub type GatherParams = Params;

/// Bindings: params, corner_ptr, corners, q, pinned, b.
pub const KERNEL: Kernel = Kernel {
    label: "rhs",
    source: SHADER,
    binds: &[
        Bind::Uniform,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::Read,
        Bind::ReadWrite,
    ],
    entries: &["gather"],
    workgroup_size: WG,
    params_size: std::mem::size_of::<Params>(),
};

/// Row → (triangle, corner) incidence for the gather.
#[derive(Debug, Clone)]
pub struct Incidence {
    pub corner_ptr: Vec<u32>,
    pub corners: Vec<u32>,
    pub row_vertex: Vec<u32>,
}

impl Incidence {
    /// Rows are the free vertices of `sys`, in order.
    pub fn new(sys: &crate::backend::ArapSystem) -> Incidence {
        let mut corner_ptr = vec![0u32];
        let mut corners = Vec::new();
        for &v in &sys.free_vertex {
            let v = v as usize;
            let start = corners.len();
            corners
                .extend_from_slice(&sys.vt_idx[sys.vt_off[v] as usize..sys.vt_off[v + 1] as usize]);
            // Ascending by triangle, so a gather split into triangle ranges sums in this order.
            corners[start..].sort_unstable();
            corner_ptr.push(corners.len() as u32);
        }
        Incidence {
            corner_ptr,
            corners,
            row_vertex: sys.free_vertex.clone(),
        }
    }
}

/// The CPU mirror of `gather`: `b_r = pinned_r + Σ q_{k+1} − q_{k+2}` in f32, corner order.
pub fn mirror(inc: &Incidence, q: &[[f32; 2]], pinned: &[[f32; 2]]) -> Vec<[f32; 2]> {
    (0..inc.row_vertex.len())
        .map(|r| {
            let mut acc = pinned[r];
            for &c in &inc.corners[inc.corner_ptr[r] as usize..inc.corner_ptr[r + 1] as usize] {
                let (t3, k) = ((c - c % 3) as usize, (c % 3) as usize);
                let (a, b) = (q[t3 + (k + 1) % 3], q[t3 + (k + 2) % 3]);
                acc[0] += a[0] - b[0];
                acc[1] += a[1] - b[1];
            }
            acc
        })
        .collect()
}

/// The compiled kernel.
pub struct Gather {
    program: Program,
}

/// An incidence bound to the gather: one dispatch per (triangle range of `q`, row range of
/// `corners`), each range fitting the largest storage binding.
pub struct GatherBinding {
    segments: Segments,
    _keep: Vec<wgpu::Buffer>,
}

impl GatherBinding {
    /// Dispatches per gather (1 unless the arrays were split).
    pub fn dispatches(&self) -> usize {
        self.segments.len()
    }
}

impl Gather {
    pub fn new(ctx: &GpuContext) -> Result<Gather> {
        Ok(Gather {
            program: Program::of(ctx, &KERNEL)?,
        })
    }

    /// Uploads `inc` and the pinned term, and binds them with the local step's `q` (3 per
    /// triangle, `n_tri` triangles) and the output `b`.
    #[allow(clippy::too_many_arguments)]
    pub fn bind(
        &self,
        ctx: &GpuContext,
        inc: &Incidence,
        pinned: &[[f32; 2]],
        q: &wgpu::Buffer,
        n_tri: u32,
        b: &wgpu::Buffer,
        lim: &Limits,
    ) -> Result<GatherBinding> {
        let cptr = buffers::storage(ctx, "corner_ptr", &inc.corner_ptr)?;
        let corners = buffers::storage(ctx, "corners", &inc.corners)?;
        let pinned_b = buffers::storage(ctx, "pinned", pinned)?;
        let q_ranges = lim.by_items(n_tri, 24)?;
        let corner_rows = lim.by_rows(&inc.corner_ptr, 4)?;
        let mut segments = Vec::new();
        let mut keep = Vec::new();
        for (k, qr) in q_ranges.iter().enumerate() {
            for cr in &corner_rows {
                let groups = buffers::dispatch_size(ctx, cr.rows.len() as u32, WG);
                let params = buffers::uniform(
                    ctx,
                    "gather params",
                    &Params {
                        n: cr.rows.len() as u32,
                        row_stride: groups.0 * WG,
                        row0: cr.rows.start,
                        e_base: cr.base,
                        t0: qr.start,
                        t1: qr.end,
                        first: (k == 0) as u32,
                        _pad: 0,
                    },
                )?;
                use Res::Whole as W;
                let group = self.program.bind_res(
                    ctx,
                    &[
                        W(&params),
                        W(&cptr),
                        Res::items(&corners, cr.base..cr.end, 4),
                        Res::items(q, 3 * qr.start..3 * qr.end, 8),
                        W(&pinned_b),
                        W(b),
                    ],
                )?;
                segments.push((group, groups));
                keep.push(params);
            }
        }
        keep.extend([cptr, corners, pinned_b]);
        Ok(GatherBinding {
            segments,
            _keep: keep,
        })
    }

    /// Records one gather (one dispatch per segment, in order).
    pub fn encode(&self, pass: &mut wgpu::ComputePass<'_>, g: &GatherBinding) {
        self.program.dispatch_all(pass, "gather", &g.segments);
    }
}
