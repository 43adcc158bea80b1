//! The signed 2x2 singular value decomposition and the closest rotation, in `f64` and in `f32`
//! (the `f32` versions are the CPU mirrors of the GPU kernels' arithmetic).
//!
//! Used by the per-triangle distortion ([`super::jacobian`] and the energies), the CPU ARAP
//! backend and SLIM (the local step's rotation), and the GPU mirrors.
//!
//! Imports nothing from the crate.

type M2 = [[f64; 2]; 2];
const IDENTITY: M2 = [[1.0, 0.0], [0.0, 1.0]];
const IDENTITY_F32: [[f32; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

/// Signed singular value decomposition of a 2x2 matrix: `m = U diag(s[0], s[1]) Vᵀ` with `U`, `V`
/// rotations (det +1), `s[0] >= |s[1]|`, and `s[1] < 0` exactly when `det m < 0`.
/// Matrices are row-major: `m[row][col]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Svd2 {
    pub u: [[f64; 2]; 2],
    pub s: [f64; 2],
    pub v: [[f64; 2]; 2],
}

/// The `f32` counterpart of [`Svd2`], as computed by [`signed_svd2_f32`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Svd2F32 {
    pub u: [[f32; 2]; 2],
    pub s: [f32; 2],
    pub v: [[f32; 2]; 2],
}

/// `2^k` for `-1022 <= k <= 1023`.
#[inline]
fn pow2(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// Binary exponent `e` of a finite `x > 0`: `2^e <= x < 2^(e+1)` (subnormals included).
#[inline]
fn exponent(x: f64) -> i32 {
    let e = ((x.to_bits() >> 52) & 0x7ff) as i32;
    if e == 0 {
        (((x * pow2(64)).to_bits() >> 52) & 0x7ff) as i32 - 1023 - 64
    } else {
        e - 1023
    }
}

/// `x · 2^k` for `|k| <= 2044`, in two exact steps (exact unless the result is subnormal).
#[inline]
fn ldexp(x: f64, k: i32) -> f64 {
    let k1 = k / 2;
    x * pow2(k1) * pow2(k - k1)
}

/// `2^k` for `-126 <= k <= 127`.
#[inline]
fn pow2_f32(k: i32) -> f32 {
    f32::from_bits(((k + 127) as u32) << 23)
}

/// Binary exponent of a finite `x > 0` (WGSL: `frexp(x).exp - 1`).
#[inline]
fn exponent_f32(x: f32) -> i32 {
    let e = ((x.to_bits() >> 23) & 0xff) as i32;
    if e == 0 {
        (((x * pow2_f32(32)).to_bits() >> 23) & 0xff) as i32 - 127 - 32
    } else {
        e - 127
    }
}

/// `x · 2^k` (WGSL: `ldexp(x, k)`).
#[inline]
fn ldexp_f32(x: f32, k: i32) -> f32 {
    let k1 = k / 2;
    x * pow2_f32(k1) * pow2_f32(k - k1)
}

/// `a d − b c` with Kahan's fused-multiply-add algorithm: error at most ~2 ulp of the result,
/// so its sign is exact (barring underflow) and it is 0 exactly when `a d = b c`.
#[inline]
fn det2(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = b * c;
    let e = (-b).mul_add(c, w); // w − b c, exactly
    let f = a.mul_add(d, -w); // a d − w, rounded once
    f + e
}

/// [`det2`] in `f32` (WGSL: `fma`).
#[inline]
fn det2_f32(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let w = b * c;
    let e = (-b).mul_add(c, w);
    let f = a.mul_add(d, -w);
    f + e
}

#[inline]
pub(super) fn rot(angle: f64) -> M2 {
    let (s, c) = angle.sin_cos();
    [[c, -s], [s, c]]
}

#[inline]
fn rot_f32(angle: f32) -> [[f32; 2]; 2] {
    let (s, c) = angle.sin_cos();
    [[c, -s], [s, c]]
}

/// Closed-form signed SVD of a 2x2 matrix `m = [[a, b], [c, d]]`.
///
/// Split `m` into a similarity and an anti-similarity part,
/// `m = [[E, −H], [H, E]] + [[F, G], [G, −F]]` with `E = (a+d)/2`, `F = (a−d)/2`,
/// `G = (c+b)/2`, `H = (c−b)/2`. With `Q = |(E, H)|`, `R = |(F, G)|`, `α = atan2(H, E)`,
/// `β = atan2(G, F)`:
///
/// `m = Q·Rot(α) + R·Rot(β)·diag(1, −1) = Rot(φ) · diag(Q + R, Q − R) · Rot(θ)`,
/// `φ = (α + β)/2`, `θ = (α − β)/2`, so `U = Rot(φ)`, `V = Rot(−θ)`, `s1 = Q + R`,
/// and `s1·s2 = Q² − R² = det m`.
///
/// For accuracy `s2` is taken as `det m / s1` with `det m` from Kahan's FMA determinant (high
/// relative accuracy even for nearly singular `m`, and exactly the sign of `det m`) rather than
/// from the cancelling `Q − R`; the matrix is first scaled by a power of two so that
/// `1 <= max|m_ij| < 2` (no overflow or harmful underflow anywhere in the range of `f64`; the
/// sign of `s2` is exact unless `|det m| < ~1e-300·s1²`, where the determinant underflows).
/// `m = 0` gives `U = V = I`, `s = 0`. Non-finite input gives `U = V = I` and `s = NaN`.
pub fn signed_svd2(m: [[f64; 2]; 2]) -> Svd2 {
    let [[a, b], [c, d]] = m;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return Svd2 {
            u: IDENTITY,
            s: [f64::NAN; 2],
            v: IDENTITY,
        };
    }
    let mx = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if mx == 0.0 {
        return Svd2 {
            u: IDENTITY,
            s: [0.0, 0.0],
            v: IDENTITY,
        };
    }
    let k = exponent(mx);
    let (a, b, c, d) = (ldexp(a, -k), ldexp(b, -k), ldexp(c, -k), ldexp(d, -k));
    let e = 0.5 * (a + d);
    let f = 0.5 * (a - d);
    let g = 0.5 * (c + b);
    let h = 0.5 * (c - b);
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    // Q² + R² = ‖m‖²_F / 2 >= 1/2 after scaling, so s1 >= 1/√2.
    let s1 = q + r;
    let s2 = (det2(a, b, c, d) / s1).clamp(-s1, s1);
    let alpha = h.atan2(e);
    let beta = g.atan2(f);
    let phi = 0.5 * (alpha + beta);
    let theta = 0.5 * (alpha - beta);
    Svd2 {
        u: rot(phi),
        s: [ldexp(s1, k), ldexp(s2, k)],
        v: rot(-theta),
    }
}

/// The rotation closest to `m` in the Frobenius norm, `U Vᵀ` of [`signed_svd2`]: the rotation
/// factor of the polar decomposition restricted to SO(2), the local step of ARAP (Liu et al.
/// 2008) and SLIM (Rabinovich et al. 2017). Since
/// `‖Rot(γ) − m‖²_F = const − 4 (E cos γ + H sin γ)` with `E = (a + d)/2`, `H = (c − b)/2`, it is
/// `Rot(atan2(H, E))`, i.e. the normalised similarity part `[[E, −H], [H, E]] / Q`,
/// `Q = |(E, H)|`. For `det m > 0` this is the polar factor; when `Q = 0` (including `m = 0`) or
/// the input is not finite, the identity is returned.
///
/// Evaluated as `(E, H) / √(E² + H²)` after scaling `(E, H)` by a power of two (exact) to
/// `1 <= max(|E|, |H|) < 2`: finite for any finite input, and bit for bit the unscaled quotient
/// `(x, y) / √(x² + y²)`, `x = a + d`, `y = c − b`, wherever that neither overflows nor
/// underflows.
pub fn closest_rotation(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let [[a, b], [c, d]] = m;
    // Halving first keeps the sums finite for any finite input (exact above the subnormals).
    let e = 0.5 * a + 0.5 * d;
    let h = 0.5 * c - 0.5 * b;
    let mx = e.abs().max(h.abs());
    if !(e.is_finite() && h.is_finite()) || mx == 0.0 {
        return IDENTITY;
    }
    let k = exponent(mx);
    let (e, h) = (ldexp(e, -k), ldexp(h, -k));
    let q = (e * e + h * h).sqrt();
    let (co, si) = (e / q, h / q);
    [[co, -si], [si, co]]
}

/// `f32` mirror of [`signed_svd2`], written as the GPU shader computes it (same formula, WGSL
/// builtins `frexp`/`ldexp`, `fma`, `sqrt`, `atan2`, `sin`, `cos`). Agrees with the `f64`
/// version (run on the same, `f32`-representable, matrix) to about `16·u·s1` in the singular
/// values, `u = 2⁻²⁴ ≈ 6e-8` (see the tests for the derivation); the sign of `s2` is the exact
/// sign of `det m`.
pub fn signed_svd2_f32(m: [[f32; 2]; 2]) -> Svd2F32 {
    let [[a, b], [c, d]] = m;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return Svd2F32 {
            u: IDENTITY_F32,
            s: [f32::NAN; 2],
            v: IDENTITY_F32,
        };
    }
    let mx = a.abs().max(b.abs()).max(c.abs()).max(d.abs());
    if mx == 0.0 {
        return Svd2F32 {
            u: IDENTITY_F32,
            s: [0.0, 0.0],
            v: IDENTITY_F32,
        };
    }
    let k = exponent_f32(mx);
    let (a, b, c, d) = (
        ldexp_f32(a, -k),
        ldexp_f32(b, -k),
        ldexp_f32(c, -k),
        ldexp_f32(d, -k),
    );
    let e = 0.5 * (a + d);
    let f = 0.5 * (a - d);
    let g = 0.5 * (c + b);
    let h = 0.5 * (c - b);
    let q = (e * e + h * h).sqrt();
    let r = (f * f + g * g).sqrt();
    let s1 = q + r;
    let s2 = (det2_f32(a, b, c, d) / s1).clamp(-s1, s1);
    let alpha = h.atan2(e);
    let beta = g.atan2(f);
    let phi = 0.5 * (alpha + beta);
    let theta = 0.5 * (alpha - beta);
    Svd2F32 {
        u: rot_f32(phi),
        s: [ldexp_f32(s1, k), ldexp_f32(s2, k)],
        v: rot_f32(-theta),
    }
}

/// `f32` counterpart of [`closest_rotation`], as the ARAP local-step kernel
/// (`shaders/local_step.wgsl`) and its mirror compute it: `(x, y) / √(x² + y²)` with
/// `x = a + d`, `y = c − b`, unscaled (the same rounding as the `f64` version wherever
/// `x² + y²` neither overflows nor underflows, roughly `1e-19 <= |(x, y)| <= 1e19`); the identity
/// when that norm is 0 or not finite.
#[inline]
pub fn closest_rotation_f32(m: [[f32; 2]; 2]) -> [[f32; 2]; 2] {
    let [[a, b], [c, d]] = m;
    let x = a + d;
    let y = c - b;
    let r = (x * x + y * y).sqrt();
    if !(r > 0.0 && r.is_finite()) {
        return IDENTITY_F32;
    }
    let (co, si) = (x / r, y / r);
    [[co, -si], [si, co]]
}

#[cfg(test)]
mod tests {
    use super::super::orient;
    use super::super::testutil::{Rng, diff, frob, mul, transpose};
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn reconstruct(d: &Svd2) -> M2 {
        mul(mul(d.u, [[d.s[0], 0.0], [0.0, d.s[1]]]), transpose(d.v))
    }
    /// Exact sign of det m (orient2d of (a, c), (b, d) about the origin).
    fn det_sign(m: M2) -> f64 {
        let o = orient([m[0][0], m[1][0]], [m[0][1], m[1][1]], [0.0, 0.0]);
        if o > 0.0 {
            1.0
        } else if o < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
    fn assert_rotation(r: M2, tol: f64, what: &str) {
        let rtr = mul(transpose(r), r);
        assert!(
            frob(diff(rtr, IDENTITY)) <= tol,
            "{what}: not orthonormal {r:?}"
        );
        let det = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        assert!((det - 1.0).abs() <= tol, "{what}: det {det}");
    }

    /// Test matrices: generic, reflections, near-singular, special.
    fn test_matrix(rng: &mut Rng, i: usize) -> M2 {
        let scale = 10f64.powf(16.0 * rng.f() - 8.0);
        let m = match i % 8 {
            0 | 1 => [[rng.s(), rng.s()], [rng.s(), rng.s()]],
            2 => {
                // reflection: Rot · diag(x, −y) · Rot
                let (x, y) = (rng.f(), rng.f());
                mul(
                    mul(rot(PI * rng.s()), [[x.max(y), 0.0], [0.0, -x.min(y)]]),
                    rot(PI * rng.s()),
                )
            }
            3 | 4 => {
                // rank 1 plus 1e-12 noise
                let (u, v) = ([rng.s(), rng.s()], [rng.s(), rng.s()]);
                let n = 1e-12;
                [
                    [u[0] * v[0] + n * rng.s(), u[0] * v[1] + n * rng.s()],
                    [u[1] * v[0] + n * rng.s(), u[1] * v[1] + n * rng.s()],
                ]
            }
            5 => {
                // exactly rank 1
                let (u, v) = ([rng.s(), rng.s()], [rng.s(), rng.s()]);
                [[u[0] * v[0], u[0] * v[1]], [u[1] * v[0], u[1] * v[1]]]
            }
            6 => {
                // rotations, scaled rotations, near-similarities
                let r = rot(PI * rng.s());
                let k = if rng.below(2) == 0 { 1.0 } else { rng.f() };
                let n = if rng.below(2) == 0 { 0.0 } else { 1e-10 };
                [
                    [k * r[0][0] + n * rng.s(), k * r[0][1]],
                    [k * r[1][0], k * r[1][1] + n * rng.s()],
                ]
            }
            _ => {
                // sparse entries: zeros, ±1, identity, diag
                let pick = |rng: &mut Rng| [0.0, 1.0, -1.0, 0.5, rng.s()][rng.below(5)];
                [[pick(rng), pick(rng)], [pick(rng), pick(rng)]]
            }
        };
        if i % 8 == 7 && rng.below(2) == 0 {
            m
        } else {
            m.map(|r| r.map(|x| x * scale))
        }
    }

    fn faer_svd(m: M2) -> (M2, [f64; 2], M2) {
        let a = faer::Mat::<f64>::from_fn(2, 2, |i, j| m[i][j]);
        let svd = a.svd().expect("faer svd");
        let (u, s, v) = (svd.U(), svd.S().column_vector(), svd.V());
        let um = [[u[(0, 0)], u[(0, 1)]], [u[(1, 0)], u[(1, 1)]]];
        let vm = [[v[(0, 0)], v[(0, 1)]], [v[(1, 0)], v[(1, 1)]]];
        (um, [s[0], s[1]], vm)
    }

    #[test]
    fn signed_svd_matches_faer() {
        let mut rng = Rng(1);
        let mut worst = [0.0f64; 3];
        for i in 0..100_000 {
            let m = test_matrix(&mut rng, i);
            let d = signed_svd2(m);
            let (_, sf, _) = faer_svd(m);
            let s1 = sf[0];
            let tiny = 1e-300;
            let e0 = (d.s[0] - sf[0]).abs() / (s1 + tiny);
            let e1 = (d.s[1].abs() - sf[1]).abs() / (s1 + tiny);
            assert!(
                e0 <= 1e-12 && e1 <= 1e-12,
                "{m:?}: {:?} vs faer {sf:?}",
                d.s
            );
            assert!(d.s[0] >= d.s[1].abs(), "{m:?}: {:?}", d.s);
            let ds = det_sign(m);
            let ss = if d.s[1] > 0.0 {
                1.0
            } else if d.s[1] < 0.0 {
                -1.0
            } else {
                0.0
            };
            assert_eq!(ss, ds, "{m:?}: s {:?}", d.s);
            assert_rotation(d.u, 1e-12, "U");
            assert_rotation(d.v, 1e-12, "V");
            let nm = frob(m);
            let rec = frob(diff(reconstruct(&d), m)) / (nm + tiny);
            assert!(rec <= 1e-12, "{m:?}: reconstruction error {rec}");
            worst = [worst[0].max(e0), worst[1].max(e1), worst[2].max(rec)];
        }
        eprintln!(
            "signed_svd2 vs faer: max rel. err s1 {:.2e}, |s2| {:.2e}, reconstruction {:.2e}",
            worst[0], worst[1], worst[2]
        );
    }

    #[test]
    fn signed_svd_special_cases() {
        let z = signed_svd2([[0.0, 0.0], [0.0, 0.0]]);
        assert_eq!(
            z,
            Svd2 {
                u: IDENTITY,
                s: [0.0, 0.0],
                v: IDENTITY
            }
        );
        let z = signed_svd2([[-0.0, 0.0], [0.0, -0.0]]);
        assert_eq!(z.s, [0.0, 0.0]);
        assert_eq!(closest_rotation([[0.0; 2]; 2]), IDENTITY);
        assert_eq!(closest_rotation([[1.0, 0.0], [0.0, -1.0]]), IDENTITY);
        let i = signed_svd2(IDENTITY);
        assert_eq!(i.s, [1.0, 1.0]);
        assert!(frob(diff(reconstruct(&i), IDENTITY)) < 1e-15);
        let r = signed_svd2([[1.0, 0.0], [0.0, -1.0]]);
        assert_eq!(r.s, [1.0, -1.0]);
        for th in [0.0, 0.3, PI / 2.0, PI, -PI, 3.0] {
            let m = rot(th);
            let d = signed_svd2(m);
            assert!((d.s[0] - 1.0).abs() < 1e-15 && (d.s[1] - 1.0).abs() < 1e-15);
            assert!(frob(diff(closest_rotation(m), m)) < 1e-15);
        }
        // Extreme scales: exact power-of-two scaling keeps full accuracy.
        for sc in [1e300, 1e-300, 1e-310, f64::MAX / 4.0, 5e-324] {
            let m = [[2.0 * sc, 1.0 * sc], [-0.5 * sc, 1.5 * sc]];
            let d = signed_svd2(m);
            assert!(d.s.iter().all(|x| x.is_finite()));
            let unit = signed_svd2([[2.0, 1.0], [-0.5, 1.5]]);
            if sc >= 1e-300 {
                assert!(
                    (d.s[0] / sc - unit.s[0]).abs() <= 1e-14 * unit.s[0],
                    "{sc}: {:?}",
                    d.s
                );
                assert!(
                    (d.s[1] / sc - unit.s[1]).abs() <= 1e-14 * unit.s[0],
                    "{sc}: {:?}",
                    d.s
                );
            }
            assert_rotation(closest_rotation(m), 1e-15, "closest");
        }
        // Non-finite input: no panic, NaN singular values.
        for x in [f64::NAN, f64::INFINITY] {
            let d = signed_svd2([[x, 0.0], [0.0, 1.0]]);
            assert!(d.s[0].is_nan());
            assert_eq!(closest_rotation([[x, 0.0], [0.0, 1.0]]), IDENTITY);
            assert!(signed_svd2_f32([[x as f32, 0.0], [0.0, 1.0]]).s[0].is_nan());
        }
        assert_eq!(signed_svd2_f32([[0.0; 2]; 2]).s, [0.0, 0.0]);
    }

    #[test]
    fn closest_rotation_is_polar_factor_and_optimal() {
        let mut rng = Rng(2);
        let mut worst: f64 = 0.0;
        for i in 0..20_000 {
            let m = test_matrix(&mut rng, i);
            let r = closest_rotation(m);
            assert_rotation(r, 1e-15 * 4.0, "closest_rotation");
            // Consistent with the SVD: U Vᵀ.
            let d = signed_svd2(m);
            let uvt = mul(d.u, transpose(d.v));
            let e = 0.5 * m[0][0] + 0.5 * m[1][1];
            let h = 0.5 * m[1][0] - 0.5 * m[0][1];
            let qq = e.hypot(h);
            if qq > 1e-6 * frob(m) {
                assert!(frob(diff(uvt, r)) <= 1e-12 * frob(m) / qq, "{m:?}");
            }
            // The polar factor from faer's SVD, sign-corrected (Kabsch): U diag(1, d) Vᵀ with
            // d = det(U Vᵀ). For det m > 0 (clear of rounding) d = 1: the plain polar factor.
            let (uf, _, vf) = faer_svd(m);
            let polar = mul(uf, transpose(vf));
            let dpol = polar[0][0] * polar[1][1] - polar[0][1] * polar[1][0];
            let kabsch = mul(mul(uf, [[1.0, 0.0], [0.0, dpol.signum()]]), transpose(vf));
            if det_sign(m) > 0.0
                && det2(m[0][0], m[0][1], m[1][0], m[1][1]) > 1e-9 * frob(m).powi(2)
            {
                assert!(dpol > 0.0 && frob(diff(polar, kabsch)) < 1e-15);
            }
            // Conditioning: the angle atan2(H, E) moves by ~ε‖m‖/Q.
            if qq > 0.0 {
                let err = frob(diff(kabsch, r)) / (frob(m) / qq);
                worst = worst.max(err);
                assert!(err <= 1e-13, "{m:?}: {r:?} vs polar {kabsch:?}");
            }
        }
        eprintln!(
            "closest_rotation vs faer's sign-corrected polar factor: max error·Q/‖m‖ {worst:.2e}"
        );
        // No rotation on a fine grid of angles is closer.
        let mut rng = Rng(3);
        for i in 0..3000 {
            let m = test_matrix(&mut rng, i);
            let nm = frob(m);
            if nm == 0.0 {
                continue;
            }
            let best = frob(diff(closest_rotation(m), m));
            for k in 0..3600 {
                let th = TAU * k as f64 / 3600.0;
                let dist = frob(diff(rot(th), m));
                assert!(
                    dist >= best - 1e-12 * (1.0 + nm),
                    "{m:?}: angle {th} closer ({dist} < {best})"
                );
            }
        }
    }

    #[test]
    fn closest_rotation_is_the_unscaled_quotient_in_range() {
        // Bit for bit (x, y) / √(x² + y²), x = a + d, y = c − b, where nothing over- or
        // underflows; finite and accurate outside.
        let mut rng = Rng(5);
        for i in 0..20_000 {
            let m = test_matrix(&mut rng, i);
            let x = m[0][0] + m[1][1];
            let y = m[1][0] - m[0][1];
            let r = (x * x + y * y).sqrt();
            if r > 1e-150 && r < 1e150 {
                let (c, s) = (x / r, y / r);
                assert_eq!(closest_rotation(m), [[c, -s], [s, c]], "{m:?}");
            }
        }
        let h = std::f64::consts::FRAC_1_SQRT_2;
        for k in [1e300, 1e-300, 1e-310] {
            let r = closest_rotation([[k, -k], [k, k]]);
            assert!(
                (r[0][0] - h).abs() < 1e-15 && (r[1][0] - h).abs() < 1e-15,
                "{k}: {r:?}"
            );
        }
    }

    #[test]
    fn f32_mirrors_agree_with_f64() {
        // Bound: with u = 2^-24, E..H carry an error <= u·max|m_ij|, the squares, sum and sqrt
        // add ~2u, so s1 = Q + R is off by <= ~5u·‖m‖_F <= 7u·s1; s2 = det/s1 with Kahan's
        // determinant (2u relative) inherits s1's error plus u: |Δs_i| <= 16u·s1 < 1e-6·s1.
        // The angles atan2(H, E), atan2(G, F) are off by ~2u·‖m‖/Q resp. ·/R; weighted by Q and
        // R in the reconstruction, that is again a few u·‖m‖: we allow 2e-6·‖m‖_F.
        // The closest rotation's angle is off by <= ~4u·(|E| + |H|)/Q + 2u: we allow 8u·‖m‖/Q + 4u.
        let u = f32::EPSILON as f64 / 2.0;
        let mut rng = Rng(4);
        let mut worst = [0.0f64; 3];
        for i in 0..100_000 {
            let m64 = test_matrix(&mut rng, i);
            // The same matrix in both precisions: round to f32 first.
            let m32 = m64.map(|r| r.map(|x| x as f32));
            let m = m32.map(|r| r.map(|x| x as f64));
            let d = signed_svd2(m);
            let f = signed_svd2_f32(m32);
            let s1 = d.s[0];
            let nm = frob(m);
            let es = (0..2)
                .map(|k| (f.s[k] as f64 - d.s[k]).abs())
                .fold(0.0, f64::max)
                / (s1 + 1e-300);
            assert!(es <= 16.0 * u, "{m:?}: f32 {:?} vs f64 {:?}", f.s, d.s);
            // Exact sign of the (f32) determinant.
            let ss = if f.s[1] > 0.0 {
                1.0
            } else if f.s[1] < 0.0 {
                -1.0
            } else {
                0.0
            };
            assert_eq!(ss, det_sign(m), "{m:?}: {:?}", f.s);
            let f64of = |a: [[f32; 2]; 2]| a.map(|r| r.map(|x| x as f64));
            let df = Svd2 {
                u: f64of(f.u),
                s: [f.s[0] as f64, f.s[1] as f64],
                v: f64of(f.v),
            };
            let rec = frob(diff(reconstruct(&df), m)) / (nm + 1e-300);
            assert!(rec <= 2e-6, "{m:?}: f32 reconstruction {rec}");
            let r64 = closest_rotation(m);
            let r32 = f64of(closest_rotation_f32(m32));
            let e = 0.5 * m[0][0] + 0.5 * m[1][1];
            let h = 0.5 * m[1][0] - 0.5 * m[0][1];
            let q = e.hypot(h);
            if q > 0.0 {
                let ang = (r32[1][0] * r64[0][0] - r32[0][0] * r64[1][0])
                    .atan2(r32[0][0] * r64[0][0] + r32[1][0] * r64[1][0]);
                let bound = 8.0 * u * nm / q + 4.0 * u;
                assert!(
                    ang.abs() <= bound,
                    "{m:?}: rotation angle differs by {ang} > {bound}"
                );
            }
            worst = [worst[0].max(es / u), worst[1].max(rec / u), worst[2]];
        }
        eprintln!(
            "f32 mirror: max |Δs|/s1 = {:.1}u, reconstruction {:.1}u (u = 2^-24)",
            worst[0], worst[1]
        );
    }
}
