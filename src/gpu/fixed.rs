//! 64-bit fixed-point UVs for the GPU kernels (`shaders/fixed.wgsl`) and their CPU mirror.
//!
//! Imports nothing from the crate.
//!
//! A coordinate is `n · 2⁻ᶠ` with `n` an `i64`, stored as `[lo, hi]` `u32` halves; a UV as
//! `[u.lo, u.hi, v.lo, v.hi]`. Edge vectors `u_j − u_i` are exact integer differences rounded
//! once to f32 (relative error `u = 2⁻²⁴`), where f32 UVs round them at `u |u| / |u_j − u_i|`,
//! large on small triangles far from the origin. The CG's corrections are added in integer
//! arithmetic, so the solution accumulates without rounding.

/// The WGSL library the UV-reading kernels are prepended with.
pub const SOURCE: &str = include_str!("../../shaders/fixed.wgsl");

/// Headroom, in bits, between the start map's extent and the largest representable coordinate.
const HEADROOM_BITS: i32 = 20;

/// A fixed-point format: `frac_bits` = F.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fixed {
    pub frac_bits: i32,
}

impl Fixed {
    /// The format for coordinates up to `extent` in magnitude with 2²⁰ headroom: values below
    /// `2⁶² · 2⁻ᶠ = 2²⁰ extent` are representable, at a resolution of `2⁻⁴² extent` (2e-13).
    pub fn for_extent(extent: f64) -> Fixed {
        let e = if extent.is_finite() && extent > 0.0 {
            extent.log2().ceil() as i32
        } else {
            0
        };
        Fixed {
            frac_bits: (62 - HEADROOM_BITS - e).clamp(-100, 100),
        }
    }

    /// `2^F` (exact in f32).
    pub fn scale(&self) -> f32 {
        2f32.powi(self.frac_bits)
    }

    /// `2^-F` (exact in f32).
    pub fn inv_scale(&self) -> f32 {
        2f32.powi(-self.frac_bits)
    }

    pub fn encode(&self, x: f64) -> i64 {
        (x * 2f64.powi(self.frac_bits)).round() as i64
    }

    pub fn decode(&self, n: i64) -> f64 {
        n as f64 * 2f64.powi(-self.frac_bits)
    }

    /// UVs in the GPU's layout.
    pub fn encode_uv(&self, uv: &[[f64; 2]]) -> Vec<[u32; 4]> {
        uv.iter()
            .map(|x| pack([self.encode(x[0]), self.encode(x[1])]))
            .collect()
    }

    pub fn decode_uv(&self, uv: &[[u32; 4]]) -> Vec<[f64; 2]> {
        uv.iter()
            .map(|&p| {
                let n = unpack(p);
                [self.decode(n[0]), self.decode(n[1])]
            })
            .collect()
    }
}

/// `[u, v]` as `[u.lo, u.hi, v.lo, v.hi]`.
pub fn pack(n: [i64; 2]) -> [u32; 4] {
    let (u, v) = (n[0] as u64, n[1] as u64);
    [u as u32, (u >> 32) as u32, v as u32, (v >> 32) as u32]
}

pub fn unpack(p: [u32; 4]) -> [i64; 2] {
    [
        ((p[1] as u64) << 32 | p[0] as u64) as i64,
        ((p[3] as u64) << 32 | p[2] as u64) as i64,
    ]
}

/// Mirror of `fx_to_f32(fx_sub(a, b))`: `(a − b) · 2⁻ᶠ` rounded to f32.
pub fn diff_f32(a: i64, b: i64, inv_scale: f32) -> f32 {
    to_f32(a.wrapping_sub(b), inv_scale)
}

/// Mirror of `fx_to_f32`.
pub fn to_f32(d: i64, inv_scale: f32) -> f32 {
    let m = d.unsigned_abs();
    let v = (((m >> 32) as u32) as f32 * 4294967296.0 + (m as u32) as f32) * inv_scale;
    if d < 0 { -v } else { v }
}

/// Mirror of `fx_from_f32`: `round(x · 2^F)`, 0 from 2⁶² up and for NaN.
pub fn from_f32(x: f32, scale: f32) -> i64 {
    let m = (x.abs() * scale).round_ties_even();
    if !(m < 4.611_686e18) {
        return 0;
    }
    let hi = (m * (1.0 / 4294967296.0)).floor();
    let lo = m - hi * 4294967296.0;
    let p = ((hi as u64) << 32 | lo as u64) as i64;
    if x < 0.0 { -p } else { p }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_differences_are_exact_or_once_rounded() {
        let f = Fixed::for_extent(3.0);
        assert_eq!(f.frac_bits, 62 - 20 - 2);
        for x in [0.0, 1.0, -2.5, 2.9999, 1e-9, -1e-13] {
            let n = f.encode(x);
            assert!((f.decode(n) - x).abs() <= 2f64.powi(-f.frac_bits));
            assert_eq!(unpack(pack([n, -n])), [n, -n]);
        }
        // A tiny edge far from the origin: f32 coordinates lose it, fixed point keeps 24 bits.
        let (a, b) = (2.0 + 1e-6, 2.0);
        let d = diff_f32(f.encode(a), f.encode(b), f.inv_scale()) as f64;
        let q = 2f64.powi(-f.frac_bits);
        assert!((d - 1e-6).abs() <= 2.0 * q + 1e-6 * 1e-7, "{d}");
        let d32 = (a as f32 - b as f32) as f64;
        assert!((d32 - 1e-6).abs() > 1e-6 * 1e-2, "f32 keeps it? {d32}");
        // Corrections: the f32 → fixed conversion rounds to the nearest step.
        for x in [1.0f32, -0.375, 3.0e-5, -7.25e-9, 2.5] {
            let n = from_f32(x, f.scale());
            assert!(
                (f.decode(n) - x as f64).abs() <= 2f64.powi(-f.frac_bits),
                "{x}"
            );
        }
        assert_eq!(from_f32(f32::NAN, f.scale()), 0);
        assert_eq!(from_f32(1e30, f.scale()), 0);
    }
}
