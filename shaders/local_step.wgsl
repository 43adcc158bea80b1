// ARAP local step (Liu et al. 2008), one invocation per triangle.
//
// S = sum_k c_k du_k dx_k^T over the three edges (du from the current UVs, dx from the
// triangle's isometric frame, c the cotangent weights); the closest rotation to S is the angle
// maximising tr(R^T S): theta = atan2(S10 - S01, S00 + S11), i.e. the rotation factor U V^T of
// the signed SVD of S. Near-degenerate triangles (S = 0 or non-finite) fall back to the identity.
// Outputs the rotation (cos, sin), the triangle's energy sum_k c_k/2 |du_k - R dx_k|^2 and the
// rotated weighted edges q_k = c_k R dx_k that the right-hand side gathers. The UVs are 64-bit
// fixed point (fixed.wgsl, prepended): each du_k is an exact difference rounded once.
//
// CPU mirror: gpu::local_step::mirror.

struct Params {
    n_tri: u32,
    row_stride: u32,
    inv_scale: f32, // 2^-F of the fixed-point UVs
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tris: array<u32>;        // 3 per triangle
@group(0) @binding(2) var<storage, read> dx: array<vec2<f32>>;    // 3 per triangle
@group(0) @binding(3) var<storage, read> w: array<f32>;           // 3 per triangle
@group(0) @binding(4) var<storage, read> uv: array<vec4<u32>>;   // fixed point
@group(0) @binding(5) var<storage, read_write> rot: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> energy: array<f32>;
@group(0) @binding(7) var<storage, read_write> q: array<vec2<f32>>; // 3 per triangle

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x + gid.y * params.row_stride;
    if (t >= params.n_tri) {
        return;
    }
    let b = 3u * t;
    var u = array<vec4<u32>, 3>(uv[tris[b]], uv[tris[b + 1u]], uv[tris[b + 2u]]);
    var du: array<vec2<f32>, 3>;
    var s00 = 0.0;
    var s01 = 0.0;
    var s10 = 0.0;
    var s11 = 0.0;
    for (var k = 0u; k < 3u; k++) {
        let c2 = u[(k + 2u) % 3u];
        let c1 = u[(k + 1u) % 3u];
        let d = vec2<f32>(fx_to_f32(fx_sub(c2.xy, c1.xy), params.inv_scale),
                          fx_to_f32(fx_sub(c2.zw, c1.zw), params.inv_scale));
        du[k] = d;
        let e = dx[b + k];
        let c = w[b + k];
        s00 += c * d.x * e.x;
        s01 += c * d.x * e.y;
        s10 += c * d.y * e.x;
        s11 += c * d.y * e.y;
    }
    let x = s00 + s11;
    let y = s10 - s01;
    let r = sqrt(x * x + y * y);
    var cs = 1.0;
    var sn = 0.0;
    // r > 0 and finite (r - r == 0 rejects inf and NaN).
    if (r > 0.0 && (r - r) == 0.0) {
        cs = x / r;
        sn = y / r;
    }
    rot[t] = vec2<f32>(cs, sn);
    var en = 0.0;
    for (var k = 0u; k < 3u; k++) {
        let e = dx[b + k];
        let c = w[b + k];
        let rx = vec2<f32>(cs * e.x - sn * e.y, sn * e.x + cs * e.y);
        let m = du[k] - rx;
        en += 0.5 * c * (m.x * m.x + m.y * m.y);
        q[b + k] = c * rx;
    }
    energy[t] = en;
}
