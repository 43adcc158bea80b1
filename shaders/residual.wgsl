// True residual of the ARAP global step in difference form: r = b - A x with
//   (A x)_i = sum_e w_e (x_i - x_{col e}) + s_i x_i,
// w_e = -val_e the off-diagonal cotangent weights and s_i = sum_j a_ij the row sum (the weight
// to the eliminated pinned vertex; zero elsewhere). Evaluated as diag_i x_i + sum_e val_e x_j,
// the product rounds at u (|A| |x|)_i ~ u |x|, and A^-1 amplifies that noise in the smooth
// modes; here each term rounds at u w_e |x_i - x_j| ~ u h, 1/h times less (the iterative
// refinement residual of Wilkinson 1963, made accurate by the form, not by wider floats).
// Also writes the rounding scale S_i = sum_e |w_e| |x_i - x_j| + |s_i x_i| + |b_i| that the
// CG's stopping floor |r| <= eta |S| reads.
//
// CPU mirror: gpu::residual::mirror.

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
@group(0) @binding(4) var<storage, read> row_sum: array<f32>;
@group(0) @binding(5) var<storage, read> x: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read> b: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read_write> r: array<vec2<f32>>;
@group(0) @binding(8) var<storage, read_write> scale: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x + gid.y * params.row_stride;
    if (l >= params.n) {
        return;
    }
    let i = params.row0 + l;
    let xi = x[i];
    let pinned = row_sum[i] * xi;
    var acc = b[i] - pinned;
    var s = abs(b[i]) + abs(pinned);
    for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
        // val_e = -w_e: r_i -= w_e (x_i - x_j) is r_i += val_e (x_i - x_j).
        let t = val[e - params.e_base] * (xi - x[col[e - params.e_base]]);
        acc += t;
        s += abs(t);
    }
    r[i] = acc;
    scale[i] = s;
}
