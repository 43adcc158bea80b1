// ARAP right-hand side as a per-vertex gather (no scatter, no float atomics):
// b_r = pinned_r + sum over the corners (t, k) of row r's vertex of q_{t,k+1} - q_{t,k+2},
// where q_{t,k} = c_k R_t dx_k comes from the local step.
//
// CPU mirror: gpu::rhs::mirror.

// One dispatch covers rows row0 .. row0 + n and the corners of triangles t0 .. t1: corners
// is bound from entry e_base and q from triangle t0 (arrays split to fit the largest storage
// binding, gpu::segments). A row's corners ascend by triangle, so accumulating triangle range
// after triangle range (first != 0 starts from the pinned term) sums in the same order as one
// pass. Per-row arrays are whole.
struct Params {
    n: u32,
    row_stride: u32,
    row0: u32,
    e_base: u32,
    t0: u32,
    t1: u32,
    first: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> corner_ptr: array<u32>;   // n + 1
@group(0) @binding(2) var<storage, read> corners: array<u32>;      // 3 t + k
@group(0) @binding(3) var<storage, read> q: array<vec2<f32>>;      // 3 per triangle
@group(0) @binding(4) var<storage, read> pinned: array<vec2<f32>>; // per row
@group(0) @binding(5) var<storage, read_write> b: array<vec2<f32>>;

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x + gid.y * params.row_stride;
    if (l >= params.n) {
        return;
    }
    let r = params.row0 + l;
    var acc = b[r];
    if (params.first != 0u) {
        acc = pinned[r];
    }
    for (var e = corner_ptr[r]; e < corner_ptr[r + 1u]; e++) {
        let c = corners[e - params.e_base];
        let t = c / 3u;
        if (t < params.t0 || t >= params.t1) {
            continue;
        }
        let t3 = 3u * (t - params.t0);
        let k = c % 3u;
        acc += q[t3 + (k + 1u) % 3u] - q[t3 + (k + 2u) % 3u];
    }
    b[r] = acc;
}
