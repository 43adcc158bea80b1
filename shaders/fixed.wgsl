// 64-bit fixed-point coordinates, a library prepended to the kernels that read UVs
// (local_step.wgsl, residual.wgsl). A coordinate is n 2^-F with n a two's-complement i64 held
// as vec2<u32>(lo, hi); a UV is vec4<u32>(u.lo, u.hi, v.lo, v.hi). Differences are exact in
// integer arithmetic and rounded once to f32, so an edge u_j - u_i keeps 24 bits however far
// the triangle is from the origin (an f32 UV loses u |u| / |u_j - u_i| of them), and no
// floating-point evaluation order or contraction can change them.
//
// CPU mirror: gpu::fixed.

fn fx_add(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let lo = a.x + b.x;
    let carry = select(0u, 1u, lo < a.x);
    return vec2<u32>(lo, a.y + b.y + carry);
}

fn fx_sub(a: vec2<u32>, b: vec2<u32>) -> vec2<u32> {
    let borrow = select(0u, 1u, a.x < b.x);
    return vec2<u32>(a.x - b.x, a.y - b.y - borrow);
}

// n 2^-F as f32 (inv_scale = 2^-F): the magnitude's halves converted and summed, then the sign.
fn fx_to_f32(a: vec2<u32>, inv_scale: f32) -> f32 {
    let neg = (a.y & 0x80000000u) != 0u;
    var m = a;
    if (neg) {
        m = fx_sub(vec2<u32>(0u, 0u), a);
    }
    let v = (f32(m.y) * 4294967296.0 + f32(m.x)) * inv_scale;
    return select(v, -v, neg);
}

// round(x 2^F) as fixed point (scale = 2^F); magnitudes from 2^62 up (and NaN) give 0.
fn fx_from_f32(x: f32, scale: f32) -> vec2<u32> {
    let m = round(abs(x) * scale);
    if (!(m < 4.6116860e18)) {
        return vec2<u32>(0u, 0u);
    }
    let hi = floor(m * (1.0 / 4294967296.0));
    let lo = m - hi * 4294967296.0;
    let p = vec2<u32>(u32(lo), u32(hi));
    if (x < 0.0) {
        return fx_sub(vec2<u32>(0u, 0u), p);
    }
    return p;
}
