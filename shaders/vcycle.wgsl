// The steps of one multigrid V-cycle (smoothed aggregation, solve::multigrid) on u and v
// together as vec2<f32>: damped-Jacobi sweeps (the first two from zero in one dispatch), the residual, restriction by R = Pᵀ,
// prolongation by P and the coarsest level's dense inverse. Matrices are compressed rows
// (the diagonal inside its row); one invocation per output row, no atomics, each row summed
// in its stored order.
//
// CPU mirror: gpu::vcycle::mirror_step (and gpu::vcycle::mirror for the whole cycle).

struct Params {
    // Output rows.
    n: u32,
    row_stride: u32,
    // Columns of the dense coarse inverse (entry `coarse`).
    cols: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(2) var<storage, read> col: array<u32>;
@group(0) @binding(3) var<storage, read> val: array<f32>;
// ω / a_ii per row (the sweeps).
@group(0) @binding(4) var<storage, read> wdinv: array<f32>;
// The vector the matrix multiplies.
@group(0) @binding(5) var<storage, read> x: array<vec2<f32>>;
// The right-hand side (sweeps, residual) or the vector the correction is added to (prolong).
@group(0) @binding(6) var<storage, read> b: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read_write> out: array<vec2<f32>>;

fn row_of(gid: vec3<u32>) -> u32 {
    return gid.x + gid.y * params.row_stride;
}

// Σ_e val[e] x[col[e]] over row i, in stored order.
fn row_dot(i: u32) -> vec2<f32> {
    var acc = vec2<f32>(0.0, 0.0);
    for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
        acc += val[e] * x[col[e]];
    }
    return acc;
}

// out = x + ω D⁻¹ (b − A x): one damped-Jacobi sweep.
@compute @workgroup_size(64)
fn jacobi(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    out[i] = x[i] + wdinv[i] * (b[i] - row_dot(i));
}

// out = ω D⁻¹ b: the first sweep from x = 0.
@compute @workgroup_size(64)
fn jacobi_zero(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    out[i] = wdinv[i] * b[i];
}

// Two sweeps from x = 0 in one pass: x1 = ω D⁻¹ b, out = x1 + ω D⁻¹ (b − A x1), each x1_j
// recomputed where row i needs it (the same products as jacobi_zero then jacobi).
@compute @workgroup_size(64)
fn jacobi_twice_zero(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    var acc = vec2<f32>(0.0, 0.0);
    for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
        let j = col[e];
        acc += val[e] * (wdinv[j] * b[j]);
    }
    let xi = wdinv[i] * b[i];
    out[i] = xi + wdinv[i] * (b[i] - acc);
}

// out = b − A x.
@compute @workgroup_size(64)
fn residual(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    out[i] = b[i] - row_dot(i);
}

// out = R x (R = Pᵀ, the coarse rows).
@compute @workgroup_size(64)
fn to_coarse(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    out[i] = row_dot(i);
}

// out = b + P x: the coarse correction added to the fine iterate.
@compute @workgroup_size(64)
fn to_fine(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    out[i] = b[i] + row_dot(i);
}

// out = A_c⁻¹ x with the inverse dense, row-major in `val`.
@compute @workgroup_size(64)
fn coarse(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = row_of(gid);
    if (i >= params.n) {
        return;
    }
    var acc = vec2<f32>(0.0, 0.0);
    for (var j = 0u; j < params.cols; j++) {
        acc += val[i * params.cols + j] * x[j];
    }
    out[i] = acc;
}
