// Per-triangle Jacobian J = [u1-u0, u2-u0] [e1, e2]^-1 (e1 = (l, 0), e2 = (x2, y2): the
// triangle's isometric frame) and its signed singular values by the closed form
// E = (a+d)/2, F = (a-d)/2, G = (c+b)/2, H = (c-b)/2, s1 = |(E,H)| + |(F,G)|,
// s2 = det J / s1 (det by Kahan's FMA algorithm, so its sign is exact): s2 < 0 exactly when
// the triangle is flipped. The matrix is scaled by a power of two first, so no overflow.
// Degenerate 3D triangles (degenerate_frame: y2 <= 1e-12 l or l = 0) get J = 0, s = 0 and the
// flag bit 2, with bit 1 set from the sign of the UV area. ARAP energy per triangle:
// A ((s1-1)^2 + (s2-1)^2).
// The UVs are 64-bit fixed point (fixed.wgsl, prepended): u1 - u0, u2 - u0 are exact
// differences rounded once, so small triangles far from the origin keep full precision.
//
// CPU mirror: gpu::triangle_metrics::mirror.

struct Params {
    n_tri: u32,
    row_stride: u32,
    inv_scale: f32, // 2^-F of the fixed-point UVs
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> tris: array<u32>;
@group(0) @binding(2) var<storage, read> frame: array<vec4<f32>>;   // (l, x2, y2, area)
@group(0) @binding(3) var<storage, read> uv: array<vec4<u32>>;    // fixed point
@group(0) @binding(4) var<storage, read_write> jac: array<vec4<f32>>; // (a, b, c, d)
@group(0) @binding(5) var<storage, read_write> sv: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> flags: array<u32>;     // 1 flipped, 2 degenerate
@group(0) @binding(7) var<storage, read_write> energy: array<f32>;

// The degenerate-triangle test of the f32 kernels (mirror: gpu::triangle_metrics::
// is_degenerate_frame_f32): frame edge l not positive, or height y2 at most 1e-12 l.
fn degenerate_frame(l: f32, y2: f32) -> bool {
    return !(l > 0.0) || !(y2 > 1e-12 * l);
}

fn det2(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let w = b * c;
    let e = fma(-b, c, w);
    let f = fma(a, d, -w);
    return f + e;
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x + gid.y * params.row_stride;
    if (t >= params.n_tri) {
        return;
    }
    let u0 = uv[tris[3u * t]];
    let u1 = uv[tris[3u * t + 1u]];
    let u2 = uv[tris[3u * t + 2u]];
    let s = params.inv_scale;
    let du1 = vec2<f32>(fx_to_f32(fx_sub(u1.xy, u0.xy), s), fx_to_f32(fx_sub(u1.zw, u0.zw), s));
    let du2 = vec2<f32>(fx_to_f32(fx_sub(u2.xy, u0.xy), s), fx_to_f32(fx_sub(u2.zw, u0.zw), s));
    let fr = frame[t];
    let l = fr.x;
    let x2 = fr.y;
    let y2 = fr.z;
    if (degenerate_frame(l, y2)) {
        jac[t] = vec4<f32>(0.0);
        sv[t] = vec2<f32>(0.0);
        let area = du1.x * du2.y - du2.x * du1.y;
        flags[t] = 2u | select(0u, 1u, area < 0.0);
        energy[t] = 0.0;
        return;
    }
    let c0 = du1 / l;
    let c1 = (du2 - du1 * (x2 / l)) / y2;
    let a = c0.x;
    let b = c1.x;
    let c = c0.y;
    let d = c1.y;
    jac[t] = vec4<f32>(a, b, c, d);
    let mx = max(max(abs(a), abs(b)), max(abs(c), abs(d)));
    if (mx == 0.0) {
        sv[t] = vec2<f32>(0.0);
        flags[t] = 0u;
        energy[t] = fr.w * 2.0;
        return;
    }
    let k = frexp(mx).exp;
    let as_ = ldexp(a, -k);
    let bs = ldexp(b, -k);
    let cs = ldexp(c, -k);
    let ds = ldexp(d, -k);
    let e = 0.5 * (as_ + ds);
    let f = 0.5 * (as_ - ds);
    let g = 0.5 * (cs + bs);
    let h = 0.5 * (cs - bs);
    let s1 = sqrt(e * e + h * h) + sqrt(f * f + g * g);
    let s2 = clamp(det2(as_, bs, cs, ds) / s1, -s1, s1);
    let sg = vec2<f32>(ldexp(s1, k), ldexp(s2, k));
    sv[t] = sg;
    flags[t] = select(0u, 1u, sg.y < 0.0);
    energy[t] = fr.w * ((sg.x - 1.0) * (sg.x - 1.0) + (sg.y - 1.0) * (sg.y - 1.0));
}
