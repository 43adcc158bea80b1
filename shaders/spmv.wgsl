// y = A x for the reduced ARAP Laplacian (pinned vertex eliminated), u and v together as
// vec2<f32>. Gather-CSR per row: the diagonal apart (it is also the Jacobi preconditioner),
// off-diagonal entries in column order. One invocation per row, no atomics, fixed order.
//
// CPU mirror: gpu::spmv::mirror.

// One dispatch covers rows row0 .. row0 + n; col and val are bound from entry e_base (the
// arrays split to fit the largest storage binding, gpu::segments); per-row arrays are whole.
struct Params {
    n: u32,
    row_stride: u32,
    row0: u32,
    e_base: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(2) var<storage, read> col: array<u32>;
@group(0) @binding(3) var<storage, read> val: array<f32>;
@group(0) @binding(4) var<storage, read> diag: array<f32>;
@group(0) @binding(5) var<storage, read> x: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> y: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x + gid.y * params.row_stride;
    if (l >= params.n) {
        return;
    }
    let i = params.row0 + l;
    var acc = diag[i] * x[i];
    for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
        acc += val[e - params.e_base] * x[col[e - params.e_base]];
    }
    y[i] = acc;
}
