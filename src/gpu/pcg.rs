//! Host side of `shaders/pcg.wgsl`: the on-GPU Jacobi-preconditioned conjugate gradient
//! (scalars stay on the device; K iterations per submit, then one 64-byte status readback),
//! and its f32 CPU mirror.

use super::spmv::Csr;

pub const SHADER: &str = include_str!("../../shaders/pcg.wgsl");
pub const WG: u32 = 256;
/// Default stopping target: `‖r‖₂ ≤ tol ‖b‖₂` per column (the recurrence residual, in f32,
/// confirmed by recomputing the true residual).
pub const DEFAULT_TOL: f32 = 1e-6;
/// Rounding floor of the stopping test: stop once `‖r‖ ≤ η (ρ ‖x‖ + ‖b‖)`, with ρ the RMS
/// absolute row sum ([`super::spmv::Csr::rms_row_sum`]) and η ≈ u_f32 = 6e-8. (With the
/// largest row sum as ρ and η = 1e-7 the floor was loose enough to let 100 ARAP iterations on
/// bff_face drift 5e-3 of the diagonal from the CPU; with this one they stay within 6e-4.)
pub const ETA: f32 = 5e-8;
/// CG iterations recorded per submit before the status is read back.
pub const ITERATIONS_PER_SUBMIT: u32 = 16;

/// The scalars of the iteration, as the shader's `Mail` struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Mail {
    pub rz: [f32; 2],
    pub rz_new: [f32; 2],
    pub pap: [f32; 2],
    pub rr: [f32; 2],
    pub bb: [f32; 2],
    pub tol2: f32,
    pub done: u32,
    pub iters: u32,
    /// ρ, the RMS absolute row sum, for the rounding-floor test.
    pub anorm: f32,
    /// `x·x` per column at the start (the warm start).
    pub xx: [f32; 2],
    /// `η²` of the rounding-floor test.
    pub eta2: f32,
    pub _pad: u32,
}

/// The CPU mirror: the same preconditioned CG in f32 (sums in f64, so it is the reference the
/// GPU's f32 tree sums are compared with). Returns the iterations run.
pub fn mirror(a: &Csr, b: &[[f32; 2]], x: &mut [[f32; 2]], tol: f32, max_iter: u32) -> u32 {
    let n = a.n();
    let inv: Vec<f32> = a
        .diag
        .iter()
        .map(|&d| if d != 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    let dot = |u: &[[f32; 2]], v: &[[f32; 2]]| {
        let mut s = [0.0f64; 2];
        for i in 0..n {
            s[0] += (u[i][0] * v[i][0]) as f64;
            s[1] += (u[i][1] * v[i][1]) as f64;
        }
        [s[0] as f32, s[1] as f32]
    };
    let ax = super::spmv::mirror(a, x);
    let mut r: Vec<[f32; 2]> = (0..n)
        .map(|i| [b[i][0] - ax[i][0], b[i][1] - ax[i][1]])
        .collect();
    let mut z: Vec<[f32; 2]> = (0..n)
        .map(|i| [inv[i] * r[i][0], inv[i] * r[i][1]])
        .collect();
    let mut p = z.clone();
    let bb = dot(b, b);
    let xx = dot(x, x);
    let mut rz = dot(&r, &z);
    let mut rr = dot(&r, &r);
    let tol2 = tol * tol;
    let anorm = a.rms_row_sum() as f32;
    let eta2 = ETA * ETA;
    let conv = |rr: [f32; 2]| {
        (0..2).all(|c| {
            let floor = anorm * xx[c].sqrt() + bb[c].sqrt();
            rr[c] <= tol2 * bb[c] || rr[c] <= eta2 * floor * floor
        })
    };
    let div = |a: f32, d: f32| if d != 0.0 { a / d } else { 0.0 };
    let mut it = 0;
    while !conv(rr) && it < max_iter {
        let ap = super::spmv::mirror(a, &p);
        let pap = dot(&p, &ap);
        let alpha = [div(rz[0], pap[0]), div(rz[1], pap[1])];
        for i in 0..n {
            for c in 0..2 {
                x[i][c] += alpha[c] * p[i][c];
                r[i][c] -= alpha[c] * ap[i][c];
                z[i][c] = inv[i] * r[i][c];
            }
        }
        let rz_new = dot(&r, &z);
        rr = dot(&r, &r);
        it += 1;
        if conv(rr) {
            break;
        }
        let beta = [div(rz_new[0], rz[0]), div(rz_new[1], rz[1])];
        for i in 0..n {
            for c in 0..2 {
                p[i][c] = z[i][c] + beta[c] * p[i][c];
            }
        }
        rz = rz_new;
    }
    it
}
