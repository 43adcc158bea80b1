//! Host side of `shaders/pcg.wgsl`: the on-GPU Jacobi-preconditioned conjugate gradient
//! (scalars stay on the device; K iterations per submit, then one 64-byte status readback),
//! and its f32 CPU mirror.

use super::fixed::Fixed;
use super::spmv::Csr;

pub const SHADER: &str = include_str!("../../shaders/pcg.wgsl");
pub const WG: u32 = 256;
/// Default stopping target: `‖r‖₂ ≤ tol ‖b‖₂` per column (the recurrence residual, in f32,
/// confirmed by recomputing the true residual).
pub const DEFAULT_TOL: f32 = 1e-6;
/// Rounding floor of the stopping test: stop once `‖r‖₂ ≤ η ‖S‖₂`, with `S_i` the sum of the
/// magnitudes of the terms of the difference-form residual ([`super::residual`]): each term
/// rounds at about `2u` relative, so `η = 1e-7 ≈ 2u_f32` is the level below which the computed
/// residual is rounding noise.
pub const ETA: f32 = 1e-7;
/// CG iterations recorded per submit before the status is read back.
pub const ITERATIONS_PER_SUBMIT: u32 = 16;
/// Restarts from the recomputed true residual after the recurrence reports convergence.
pub const MAX_RESTARTS: u32 = 3;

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
    pub _pad0: u32,
    /// `S·S` per column: the rounding scale of the residual, for the floor test.
    pub ss: [f32; 2],
    /// `η²` of the rounding-floor test.
    pub eta2: f32,
    pub _pad1: u32,
}

/// The CPU mirror: the same preconditioned CG in f32 on the correction of the fixed-point rows
/// `x`, with the same true-residual restarts (sums in f64, so it is the reference the GPU's
/// f32 tree sums are compared with). Returns the iterations run.
pub fn mirror(
    a: &Csr,
    b: &[[f32; 2]],
    x: &mut [[i64; 2]],
    f: Fixed,
    tol: f32,
    max_iter: u32,
) -> u32 {
    use super::residual;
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
    let (mut r, scale) = residual::mirror(a, x, b, f);
    let bb = dot(b, b);
    let ss = dot(&scale, &scale);
    let (tol2, eta2) = (tol * tol, ETA * ETA);
    let conv = |rr: [f32; 2]| (0..2).all(|c| rr[c] <= tol2 * bb[c] || rr[c] <= eta2 * ss[c]);
    let div = |a: f32, d: f32| if d != 0.0 { a / d } else { 0.0 };
    let mut it = 0;
    let mut d = vec![[0.0f32; 2]; n];
    for restart in 0..=MAX_RESTARTS {
        if restart > 0 {
            r = residual::mirror(a, x, b, f).0;
        }
        d.iter_mut().for_each(|v| *v = [0.0; 2]);
        let mut z: Vec<[f32; 2]> = (0..n)
            .map(|i| [inv[i] * r[i][0], inv[i] * r[i][1]])
            .collect();
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let mut rr = dot(&r, &r);
        if conv(rr) {
            break;
        }
        // Each round runs at most `max_iter` iterations, as on the GPU.
        let mut k = 0;
        while !conv(rr) && k < max_iter {
            let ap = super::spmv::mirror(a, &p);
            let pap = dot(&p, &ap);
            let alpha = [div(rz[0], pap[0]), div(rz[1], pap[1])];
            for i in 0..n {
                for c in 0..2 {
                    d[i][c] += alpha[c] * p[i][c];
                    r[i][c] -= alpha[c] * ap[i][c];
                    z[i][c] = inv[i] * r[i][c];
                }
            }
            let rz_new = dot(&r, &z);
            rr = dot(&r, &r);
            k += 1;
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
        residual::apply_mirror(x, &d, f);
        it += k;
        if k >= max_iter {
            break;
        }
    }
    it
}
