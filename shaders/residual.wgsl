// True residual of the ARAP global step in difference form: r = b - A x with
//   (A x)_i = sum_e w_e (x_i - x_{col e}) + s_i x_i,
// w_e = -val_e the off-diagonal cotangent weights and s_i = sum_j a_ij the row sum (the weight
// to the eliminated pinned vertex; zero elsewhere). Evaluated as diag_i x_i + sum_e val_e x_j,
// the product rounds at u (|A| |x|)_i ~ u |x|, and A^-1 amplifies that noise in the smooth
// modes; here each term rounds at u w_e |x_i - x_j| ~ u h, 1/h times less (the iterative
// refinement residual of Wilkinson 1963, made accurate by the form, not by wider floats).
// Also writes the rounding scale S_i = sum_e |w_e| |x_i - x_j| + |s_i x_i| + |b_i| that the
// CG's stopping floor |r| <= eta |S| reads. x is the per-vertex UV in 64-bit fixed point
// (fixed.wgsl, prepended), so x_i - x_j is exact before its one rounding to f32; row i is
// vertex i, or i + 1 from the fixed vertex on. Entry `apply` adds the CG's correction d to x in
// integer arithmetic (iterative refinement without rounding the solution).
//
// CPU mirror: gpu::residual::mirror.

// One dispatch covers rows row0 .. row0 + n; col and val are bound from entry e_base (the
// arrays split to fit the largest storage binding, gpu::segments); per-row arrays are whole.
struct Params {
    n: u32,
    row_stride: u32,
    row0: u32,
    e_base: u32,
    fixed_vertex: u32,
    inv_scale: f32, // 2^-F
    scale: f32,     // 2^F
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(2) var<storage, read> col: array<u32>;
@group(0) @binding(3) var<storage, read> val: array<f32>;
@group(0) @binding(4) var<storage, read> row_sum: array<f32>;
@group(0) @binding(5) var<storage, read_write> x: array<vec4<u32>>; // per vertex, fixed point
@group(0) @binding(6) var<storage, read> b: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read_write> r: array<vec2<f32>>;
@group(0) @binding(8) var<storage, read_write> scale: array<vec2<f32>>;
@group(0) @binding(9) var<storage, read> d: array<vec2<f32>>;       // CG correction per row

fn vertex(row: u32) -> u32 {
    return row + select(0u, 1u, row >= params.fixed_vertex);
}

fn diff(a: vec4<u32>, c: vec4<u32>) -> vec2<f32> {
    return vec2<f32>(fx_to_f32(fx_sub(a.xy, c.xy), params.inv_scale),
                     fx_to_f32(fx_sub(a.zw, c.zw), params.inv_scale));
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x + gid.y * params.row_stride;
    if (l >= params.n) {
        return;
    }
    let i = params.row0 + l;
    let xi = x[vertex(i)];
    let pinned = row_sum[i] * diff(xi, vec4<u32>(0u));
    var acc = b[i] - pinned;
    var s = abs(b[i]) + abs(pinned);
    for (var e = row_ptr[i]; e < row_ptr[i + 1u]; e++) {
        // val_e = -w_e: r_i -= w_e (x_i - x_j) is r_i += val_e (x_i - x_j).
        let t = val[e - params.e_base] * diff(xi, x[vertex(col[e - params.e_base])]);
        acc += t;
        s += abs(t);
    }
    r[i] = acc;
    scale[i] = s;
}

// x += d for each row, in fixed point.
@compute @workgroup_size(64)
fn apply(@builtin(global_invocation_id) gid: vec3<u32>) {
    let l = gid.x + gid.y * params.row_stride;
    if (l >= params.n) {
        return;
    }
    let i = params.row0 + l;
    let v = vertex(i);
    let u = x[v];
    let di = d[i];
    x[v] = vec4<u32>(fx_add(u.xy, fx_from_f32(di.x, params.scale)),
                     fx_add(u.zw, fx_from_f32(di.y, params.scale)));
}
