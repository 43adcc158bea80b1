//! Host side of `shaders/rhs.wgsl`: the right-hand-side gather, with its f32 mirror.

pub const SHADER: &str = include_str!("../../shaders/rhs.wgsl");
pub const WG: u32 = 64;

/// The gather's uniform (`rhs.wgsl`'s `Params`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GatherParams {
    pub n: u32,
    pub row_stride: u32,
    pub row0: u32,
    pub e_base: u32,
    pub t0: u32,
    pub t1: u32,
    pub first: u32,
    pub _pad: u32,
}

/// Row → (triangle, corner) incidence for the gather.
#[derive(Debug, Clone)]
pub struct Incidence {
    pub corner_ptr: Vec<u32>,
    pub corners: Vec<u32>,
    pub row_vertex: Vec<u32>,
}

impl Incidence {
    /// Rows are the free vertices of `sys`, in order.
    pub fn new(sys: &crate::backend::cpu::ArapSystem) -> Incidence {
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
