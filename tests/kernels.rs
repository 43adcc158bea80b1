//! GPU kernels against their CPU mirrors (same f32 inputs) and against the f64 reference, on
//! random and real inputs. With `UNFOLD_REQUIRE_GPU=1` (CI) a missing adapter fails; otherwise
//! the tests skip. Tests take a lock: one device, one test at a time.

mod common;

use std::sync::Mutex;

use unfold::backend::CpuArap;
use unfold::gpu::local_step::{self, LocalInputs};
use unfold::gpu::GpuContext;
use unfold::methods::lscm::lscm;
use unfold::methods::Prepared;

static GPU_LOCK: Mutex<()> = Mutex::new(());

fn gpu() -> Option<&'static GpuContext> {
    match GpuContext::shared(true) {
        Ok(c) => {
            eprintln!("GPU: {}", c.describe());
            Some(c)
        }
        Err(e) if std::env::var("UNFOLD_REQUIRE_GPU").as_deref() == Ok("1") => {
            panic!("UNFOLD_REQUIRE_GPU=1 but no GPU adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// Random triangles, including degenerate ones (zero edges, zero weights, huge weights).
fn random_inputs(n: usize, seed: u64) -> (LocalInputs, Vec<[f32; 2]>) {
    let mut r = Rng(seed);
    let nv = 3 * n;
    let uv: Vec<[f32; 2]> = (0..nv).map(|_| [r.f() * 3.0, r.f() * 3.0]).collect();
    let mut inp = LocalInputs { tris: Vec::new(), dx: Vec::new(), w: Vec::new() };
    for t in 0..n {
        inp.tris.extend([(3 * t) as u32, (3 * t + 1) as u32, (3 * t + 2) as u32]);
        let p = [[0.0f32, 0.0], [1.0 + r.f().abs(), 0.0], [r.f(), 0.2 + r.f().abs()]];
        for k in 0..3 {
            let (a, b) = (p[(k + 1) % 3], p[(k + 2) % 3]);
            inp.dx.push([b[0] - a[0], b[1] - a[1]]);
            inp.w.push(match t % 50 {
                0 => 0.0,
                1 => 1e6 * r.f(),
                _ => r.f() * 2.0,
            });
        }
    }
    (inp, uv)
}

/// Tolerances, per triangle. f32 has unit roundoff u = 2⁻²⁴ ≈ 6e-8; S sums 12 products, the
/// angle from atan2-free normalisation loses O(u · ‖S‖_F / r) with r = |(s₀₀+s₁₁, s₁₀−s₀₁)| (the
/// sum of S's signed singular values); 1e-5 leaves two orders of magnitude for FMA contraction
/// and driver sqrt/division accuracy (WGSL allows 2.5 ulp for division, 1 ulp for sqrt' inverse).
fn check(inp: &LocalInputs, uv: &[[f32; 2]], gpu: &local_step::LocalOutputs, cpu: &local_step::LocalOutputs) {
    let n = inp.tris.len() / 3;
    for t in 0..n {
        let b = 3 * t;
        let u: Vec<[f32; 2]> = (0..3).map(|k| uv[inp.tris[b + k] as usize]).collect();
        let (mut sn, mut mag) = (0.0f64, 0.0f64);
        let mut s = [[0.0f64; 2]; 2];
        for k in 0..3 {
            let (a, c) = (u[(k + 1) % 3], u[(k + 2) % 3]);
            let d = [(c[0] - a[0]) as f64, (c[1] - a[1]) as f64];
            let e = [inp.dx[b + k][0] as f64, inp.dx[b + k][1] as f64];
            let w = inp.w[b + k] as f64;
            for i in 0..2 {
                for j in 0..2 {
                    s[i][j] += w * d[i] * e[j];
                    sn += (w * d[i] * e[j]).powi(2);
                }
            }
            mag += w.abs() * (d[0] * d[0] + d[1] * d[1] + e[0] * e[0] + e[1] * e[1]);
        }
        let sn = sn.sqrt();
        let r = (s[0][0] + s[1][1]).hypot(s[1][0] - s[0][1]);
        let (g, c) = (gpu.rot[t], cpu.rot[t]);
        if r > 1e-3 * sn {
            let dth = ((g[1] as f64).atan2(g[0] as f64) - (c[1] as f64).atan2(c[0] as f64)).abs();
            let dth = dth.min(std::f64::consts::TAU - dth);
            assert!(dth <= 1e-5 * sn / r + 1e-6, "triangle {t}: rotation angle differs by {dth} (|S| {sn}, r {r})");
        }
        let de = (gpu.energy[t] - cpu.energy[t]).abs() as f64;
        assert!(de <= 1e-5 * mag + 1e-30, "triangle {t}: energy {} vs {}", gpu.energy[t], cpu.energy[t]);
        for k in 0..3 {
            let (a, bq) = (gpu.q[b + k], cpu.q[b + k]);
            let e = inp.dx[b + k];
            let scale = (inp.w[b + k] as f64).abs() * (e[0] as f64).hypot(e[1] as f64);
            let dq = ((a[0] - bq[0]) as f64).hypot((a[1] - bq[1]) as f64);
            assert!(dq <= 1e-5 * scale + 1e-30, "triangle {t}, edge {k}: q {a:?} vs {bq:?}");
        }
    }
}

#[test]
fn local_step_matches_its_mirror_on_random_triangles() {
    let _g = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = gpu() else { return };
    let (mut inp, mut uv) = random_inputs(5000, 7);
    // A few exactly degenerate triangles: all three UVs equal, and zero weights.
    for t in [3usize, 500, 4999] {
        let i = inp.tris[3 * t] as usize;
        uv[i + 1] = uv[i];
        uv[i + 2] = uv[i];
        inp.w[3 * t..3 * t + 3].copy_from_slice(&[0.0, 0.0, 0.0]);
    }
    let g = local_step::run(ctx, &inp, &uv).unwrap();
    let c = local_step::mirror(&inp, &uv);
    check(&inp, &uv, &g, &c);
    for t in [3usize, 500, 4999] {
        assert_eq!(g.rot[t], [1.0, 0.0], "degenerate triangle {t} must fall back to the identity");
    }
}

#[test]
fn local_step_matches_mirror_and_f64_reference_on_real_meshes() {
    let _g = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(dir) = common::shared_meshes() else { return };
    let Some(ctx) = gpu() else { return };
    for name in ["gc_cat_head.obj", "bff_spothead.obj"] {
        let p = Prepared::new(unfold::mesh::io::load(&dir.join(name)).unwrap());
        let uv64 = lscm(&p, None).unwrap().uv;
        let uv: Vec<[f32; 2]> = uv64.iter().map(|x| [x[0] as f32, x[1] as f32]).collect();
        let inp = LocalInputs::from_prepared(&p);
        let g = local_step::run(ctx, &inp, &uv).unwrap();
        check(&inp, &uv, &g, &local_step::mirror(&inp, &uv));
        // Against the f64 reference. Rounding the UVs to f32 moves each Δu by up to
        // 2u·max|uv| (u = 2⁻²⁴), which for small triangles far from the origin dominates; dx and w
        // round with relative u. So δS ≤ Σ_k |c_k| (2u·max|uv|·|Δx_k| + 3u·|Δu_k||Δx_k|) and the
        // angle moves by at most ~δS/r (r as above); the test allows 10 δS/r + 1e-6.
        let u32_ = f32::EPSILON as f64 / 2.0;
        let umax = uv64.iter().map(|x| x[0].abs().max(x[1].abs())).fold(0.0, f64::max);
        let dx = unfold::backend::cpu::opposite_edges(&p.frames);
        let (mut e64, mut e32) = (0.0f64, 0.0f64);
        for (t, tri) in p.mesh.triangles.iter().enumerate() {
            let (r, e, _) = CpuArap::fit_reference(*tri, &dx[t], &p.cot.w[t], &uv64);
            let th64 = r[1][0].atan2(r[0][0]);
            let th32 = (g.rot[t][1] as f64).atan2(g.rot[t][0] as f64);
            let d = (th64 - th32).abs().min(std::f64::consts::TAU - (th64 - th32).abs());
            let (mut ds, mut s) = (0.0, [[0.0f64; 2]; 2]);
            for k in 0..3 {
                let (a, b) = (uv64[tri[(k + 1) % 3] as usize], uv64[tri[(k + 2) % 3] as usize]);
                let du = [b[0] - a[0], b[1] - a[1]];
                let c = p.cot.w[t][k];
                let lx = dx[t][k][0].hypot(dx[t][k][1]);
                ds += c.abs() * (2.0 * u32_ * umax * lx + 3.0 * u32_ * du[0].hypot(du[1]) * lx);
                for i in 0..2 {
                    for j in 0..2 {
                        s[i][j] += c * du[i] * dx[t][k][j];
                    }
                }
            }
            let r = (s[0][0] + s[1][1]).hypot(s[1][0] - s[0][1]);
            assert!(d <= 10.0 * ds / r + 1e-6, "{name} triangle {t}: angle {th32} vs f64 {th64} (bound {})", 10.0 * ds / r);
            e64 += e;
            e32 += g.energy[t] as f64;
        }
        assert!((e32 - e64).abs() <= 1e-4 * e64 + 1e-12, "{name}: energy {e32} vs f64 {e64}");
    }
}
