//! GPU kernels against their CPU mirrors (same f32 inputs) and against the f64 reference, on
//! random and real inputs. With `UNFOLD_REQUIRE_GPU=1` (CI) a missing adapter fails; otherwise
//! the tests skip. Tests take a lock: one device, one test at a time.
#![cfg(feature = "gpu")]

mod common;

use std::sync::Mutex;
use unfold::methods::Iterative;

use unfold::backend::CpuArap;
use unfold::gpu::GpuContext;
use unfold::gpu::local_step::{self, LocalInputs};
use unfold::methods::Prepared;
use unfold::methods::lscm::lscm;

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

/// The GPU lock (one test at a time on the device), the shared meshes and the GPU; `None`
/// skips the test (a missing adapter or missing meshes fail instead under
/// `UNFOLD_REQUIRE_GPU=1` / `UNFOLD_REQUIRE_SHARED=1`).
fn gpu_and_meshes() -> Option<(
    std::sync::MutexGuard<'static, ()>,
    std::path::PathBuf,
    &'static GpuContext,
)> {
    let guard = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = common::shared_meshes()?;
    let ctx = gpu()?;
    Some((guard, dir, ctx))
}

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }
}

/// Random triangles, including degenerate ones (zero edges, zero weights, huge weights).
fn random_inputs(n: usize, seed: u64) -> (LocalInputs, Vec<[f32; 2]>) {
    let mut r = Rng(seed);
    let nv = 3 * n;
    let uv: Vec<[f32; 2]> = (0..nv).map(|_| [r.f() * 3.0, r.f() * 3.0]).collect();
    let mut inp = LocalInputs {
        tris: Vec::new(),
        dx: Vec::new(),
        w: Vec::new(),
    };
    for t in 0..n {
        inp.tris
            .extend([(3 * t) as u32, (3 * t + 1) as u32, (3 * t + 2) as u32]);
        let p = [
            [0.0f32, 0.0],
            [1.0 + r.f().abs(), 0.0],
            [r.f(), 0.2 + r.f().abs()],
        ];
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
fn check(
    inp: &LocalInputs,
    uv: &[[f32; 2]],
    gpu: &local_step::LocalOutputs,
    cpu: &local_step::LocalOutputs,
) {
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
            assert!(
                dth <= 1e-5 * sn / r + 1e-6,
                "triangle {t}: rotation angle differs by {dth} (|S| {sn}, r {r})"
            );
        }
        let de = (gpu.energy[t] - cpu.energy[t]).abs() as f64;
        assert!(
            de <= 1e-5 * mag + 1e-30,
            "triangle {t}: energy {} vs {}",
            gpu.energy[t],
            cpu.energy[t]
        );
        for k in 0..3 {
            let (a, bq) = (gpu.q[b + k], cpu.q[b + k]);
            let e = inp.dx[b + k];
            let scale = (inp.w[b + k] as f64).abs() * (e[0] as f64).hypot(e[1] as f64);
            let dq = ((a[0] - bq[0]) as f64).hypot((a[1] - bq[1]) as f64);
            assert!(
                dq <= 1e-5 * scale + 1e-30,
                "triangle {t}, edge {k}: q {a:?} vs {bq:?}"
            );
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
        assert_eq!(
            g.rot[t],
            [1.0, 0.0],
            "degenerate triangle {t} must fall back to the identity"
        );
    }
}

#[test]
fn local_step_matches_mirror_and_f64_reference_on_real_meshes() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    for name in ["gc_cat_head.obj", "bff_spothead.obj"] {
        let p = Prepared::new(unfold::mesh::io::load(&dir.join(name)).unwrap());
        let uv64 = lscm(&p, None).unwrap().uv;
        let uv: Vec<[f32; 2]> = uv64.iter().map(|x| [x[0] as f32, x[1] as f32]).collect();
        let umax = uv64
            .iter()
            .map(|x| x[0].abs().max(x[1].abs()))
            .fold(0.0, f64::max);
        // The kernel reads fixed-point UVs (encoded from f64, resolution q = 2⁻ᶠ ≈ 2e-13 umax).
        let f = unfold::gpu::fixed::Fixed::for_extent(umax);
        let uf = f.encode_uv(&uv64);
        let q = 2f64.powi(-f.frac_bits);
        let inp = LocalInputs::from_prepared(&p);
        let g = local_step::run_fixed(ctx, &inp, &uf, f).unwrap();
        check(&inp, &uv, &g, &local_step::mirror_fixed(&inp, &uf, f));
        // Against the f64 reference. Each Δu is an exact fixed-point difference rounded once
        // to f32 (relative u = 2⁻²⁴), off the f64 Δu by at most 2q; dx and w round with relative
        // u. So δS ≤ Σ_k |c_k| (2q·|Δx_k| + 3u·|Δu_k||Δx_k|), independent of how far the
        // triangle is from the origin (f32 UVs add 2u·max|uv|·|Δx_k| here), and the angle moves
        // by at most ~δS/r (r as above); the test allows 10 δS/r + 1e-6.
        let u32_ = f32::EPSILON as f64 / 2.0;
        let dx = unfold::backend::opposite_edges(&p.frames);
        let (mut e64, mut e32) = (0.0f64, 0.0f64);
        for (t, tri) in p.mesh.triangles.iter().enumerate() {
            let (r, e, _) = CpuArap::fit_reference(*tri, &dx[t], &p.cot.w[t], &uv64);
            let th64 = r[1][0].atan2(r[0][0]);
            let th32 = (g.rot[t][1] as f64).atan2(g.rot[t][0] as f64);
            let d = (th64 - th32)
                .abs()
                .min(std::f64::consts::TAU - (th64 - th32).abs());
            let (mut ds, mut s) = (0.0, [[0.0f64; 2]; 2]);
            for k in 0..3 {
                let (a, b) = (
                    uv64[tri[(k + 1) % 3] as usize],
                    uv64[tri[(k + 2) % 3] as usize],
                );
                let du = [b[0] - a[0], b[1] - a[1]];
                let c = p.cot.w[t][k];
                let lx = dx[t][k][0].hypot(dx[t][k][1]);
                ds += c.abs() * (2.0 * q * lx + 3.0 * u32_ * du[0].hypot(du[1]) * lx);
                for i in 0..2 {
                    for j in 0..2 {
                        s[i][j] += c * du[i] * dx[t][k][j];
                    }
                }
            }
            let r = (s[0][0] + s[1][1]).hypot(s[1][0] - s[0][1]);
            assert!(
                d <= 10.0 * ds / r + 1e-6,
                "{name} triangle {t}: angle {th32} vs f64 {th64} (bound {})",
                10.0 * ds / r
            );
            e64 += e;
            e32 += g.energy[t] as f64;
        }
        assert!(
            (e32 - e64).abs() <= 1e-4 * e64 + 1e-12,
            "{name}: energy {e32} vs f64 {e64}"
        );
    }
}

use unfold::backend::ArapSystem;
use unfold::backend::LocalGlobal;
use unfold::gpu::arap::GpuArap;
use unfold::gpu::residual;
use unfold::gpu::rhs::{self, Incidence};
use unfold::gpu::spmv::{self, Csr};

fn shifted_lscm(p: &Prepared) -> (Vec<[f64; 2]>, u32) {
    let uv = lscm(p, None).unwrap().uv;
    let fixed = p.topo.boundary_loops[0][0];
    let o = uv[fixed as usize];
    (
        uv.iter().map(|x| [x[0] - o[0], x[1] - o[1]]).collect(),
        fixed,
    )
}

/// Per column, `‖b − A x‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞)` in f64.
fn backward_errors(csr: &Csr, b: &[[f32; 2]], x64: &[[f64; 2]]) -> [f64; 2] {
    let ax = csr.apply64(x64);
    std::array::from_fn(|c| {
        let res = (0..x64.len())
            .map(|i| (b[i][c] as f64 - ax[i][c]).abs())
            .fold(0.0, f64::max);
        let xn = x64.iter().map(|v| v[c].abs()).fold(0.0, f64::max);
        let bn = b.iter().map(|v| (v[c] as f64).abs()).fold(0.0, f64::max);
        res / (csr.inf_norm() * xn + bn)
    })
}

#[test]
fn spmv_rhs_and_cg_match_their_mirrors_on_disk_meshes() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    // One CG solve per disk mesh of at most 10k faces (CI budget on lavapipe).
    for path in common::disks(&dir, 10_000) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Prepared::new(unfold::mesh::io::load(&path).unwrap());
        let (start, fixed) = shifted_lscm(&p);
        let sys = ArapSystem::new(&p, &start, fixed).unwrap();
        let csr = Csr::from_lower(sys.matrix.as_ref());
        let mut g = GpuArap::new(ctx, &p, &start, fixed).unwrap();
        g.local_step().unwrap();
        let info = g.global_step().unwrap();
        let b = g.read_rhs().unwrap();
        let x64 = g.read_solution().unwrap();
        let x: Vec<[f32; 2]> = x64.iter().map(|v| [v[0] as f32, v[1] as f32]).collect();
        let fx = g.fixed();

        // Right-hand side: the gather against its mirror on the GPU's own q. Each row sums
        // 2·(corners) f32 terms: |Δb| ≤ 1e-6 Σ|terms| (u = 6e-8 times a few dozen terms).
        let q = g.read_q().unwrap();
        let inc = Incidence::new(&sys);
        let pinned: Vec<[f32; 2]> = sys
            .pinned_rhs
            .iter()
            .map(|x| [x[0] as f32, x[1] as f32])
            .collect();
        let bm = rhs::mirror(&inc, &q, &pinned);
        for r in 0..b.len() {
            let mut mag = [0.0f64; 2];
            for &c in &inc.corners[inc.corner_ptr[r] as usize..inc.corner_ptr[r + 1] as usize] {
                let (t3, k) = ((c - c % 3) as usize, (c % 3) as usize);
                for e in [q[t3 + (k + 1) % 3], q[t3 + (k + 2) % 3]] {
                    mag[0] += (e[0] as f64).abs();
                    mag[1] += (e[1] as f64).abs();
                }
            }
            for c in 0..2 {
                assert!(
                    ((b[r][c] - bm[r][c]) as f64).abs() <= 1e-6 * mag[c] + 1e-30,
                    "{name} row {r}: b {:?} vs {:?}",
                    b[r],
                    bm[r]
                );
            }
        }

        // SpMV on the solution and on random vectors: |Δy_i| ≤ 1e-6 (|A||x|)_i (a row sums
        // about 7 products in f32, each rounding by u = 6e-8; FMA contraction may differ).
        let mut rng = Rng(11);
        let xr: Vec<[f32; 2]> = (0..x.len()).map(|_| [rng.f(), rng.f()]).collect();
        for xv in [&x, &xr] {
            let y = spmv::mirror(&csr, xv);
            let yg = spmv::run(ctx, &csr, xv).unwrap();
            let scale = csr.abs_product(xv);
            for i in 0..xv.len() {
                for c in 0..2 {
                    assert!(
                        ((yg[i][c] - y[i][c]) as f64).abs() <= 1e-6 * scale[i][c] + 1e-30,
                        "{name} row {i}: spmv {:?} vs {:?}",
                        yg[i],
                        y[i]
                    );
                }
            }
        }

        // True residual in difference form (residual.wgsl) on the solution and on random
        // vectors, against its mirror and against b − A x in f64 (same f32 x and b): each of
        // a row's ~7 terms rounds twice at u = 6e-8 (difference, product) and the sum once per
        // term, so |Δr_i| ≤ 1e-6 S_i (≈ 16u S_i; FMA contraction may differ from the mirror),
        // S_i the sum of the terms' magnitudes. The plain form b − (diag x + Σ a x) rounds at
        // u (|A||x|)_i instead, 1/h larger on a smooth x: printed for the record.
        for xv in [&x, &xr] {
            let bv = if std::ptr::eq(xv, &x) {
                b.clone()
            } else {
                xr.iter().map(|v| [v[1], -v[0]]).collect()
            };
            // The kernel reads fixed-point UVs; the f64 reference the same values exactly.
            let xf: Vec<[i64; 2]> = xv
                .iter()
                .map(|v| [fx.encode(v[0] as f64), fx.encode(v[1] as f64)])
                .collect();
            let xe: Vec<[f64; 2]> = xf
                .iter()
                .map(|v| [fx.decode(v[0]), fx.decode(v[1])])
                .collect();
            let (rm, sm) = residual::mirror(&csr, &xf, &bv, fx);
            let (rg, sg) = residual::run(ctx, &csr, &xf, &bv, fx).unwrap();
            let ax = csr.apply64(&xe);
            let plain = spmv::mirror(&csr, xv);
            let (mut worst, mut worst_plain) = (0.0f64, 0.0f64);
            for i in 0..xv.len() {
                for c in 0..2 {
                    let r64 = bv[i][c] as f64 - ax[i][c];
                    let s = sm[i][c] as f64;
                    assert!(
                        ((rg[i][c] - rm[i][c]) as f64).abs() <= 1e-6 * s + 1e-30
                            && ((sg[i][c] - sm[i][c]) as f64).abs() <= 1e-6 * s + 1e-30,
                        "{name} row {i}: residual {:?} vs mirror {:?}",
                        rg[i],
                        rm[i]
                    );
                    let d = (rg[i][c] as f64 - r64).abs();
                    assert!(
                        d <= 1e-6 * s + 1e-30,
                        "{name} row {i}: residual {} vs f64 {r64} (scale {s})",
                        rg[i][c]
                    );
                    if s > 0.0 {
                        worst = worst.max(d / s);
                        let dp = ((bv[i][c] - plain[i][c]) as f64 - r64).abs();
                        worst_plain = worst_plain.max(dp / s);
                    }
                }
            }
            eprintln!(
                "{name}: residual error / S: difference form {worst:.1e}, plain form {worst_plain:.1e}"
            );
        }

        // CG: backward error recomputed in f64, ||b − Ax||∞ / (||A||∞ ||x||∞ + ||b||∞) ≤ 1e-6.
        for (c, be) in backward_errors(&csr, &b, &x64).into_iter().enumerate() {
            eprintln!(
                "{name}: column {c}: CG {} iterations, backward error {be:.2e}",
                info.iterations
            );
            assert!(be <= 1e-6, "{name} column {c}: backward error {be}");
        }
        // The mirror converges to the same solution (both stop at the same residual target).
        let mut xm: Vec<[i64; 2]> = sys
            .free_vertex
            .iter()
            .map(|&v| {
                [
                    fx.encode(start[v as usize][0]),
                    fx.encode(start[v as usize][1]),
                ]
            })
            .collect();
        use unfold::gpu::pcg;
        pcg::mirror(&csr, &b, &mut xm, fx, pcg::DEFAULT_TOL, pcg::MAX_ITER);
        let diag = unfold::align::bbox_diagonal(&x64);
        let dev = x64
            .iter()
            .zip(&xm)
            .map(|(a, b)| (a[0] - fx.decode(b[0])).hypot(a[1] - fx.decode(b[1])))
            .fold(0.0, f64::max);
        assert!(
            dev <= 1e-3 * diag,
            "{name}: GPU CG and mirror differ by {dev} (diag {diag})"
        );
    }
}

#[test]
fn gpu_arap_matches_the_cpu_reference() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    use unfold::backend::Preconditioner;
    use unfold::methods::arap::{Arap, ArapOptions};
    // CI budget on lavapipe: meshes of at most 5k faces, 20 iterations.
    for path in common::disks(&dir, 5_000) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Prepared::new(unfold::mesh::io::load(&path).unwrap());
        let start = lscm(&p, None).unwrap().uv;
        let fixed = p.topo.boundary_loops[0][0];
        let opts = ArapOptions {
            iterations: 20,
            tol: 0.0,
            fixed_vertex: Some(fixed),
            ..Default::default()
        };
        let mut cpu = Arap::new(&p, &start, opts).unwrap();
        cpu.solve(20, |_, _| true).unwrap();
        // Both preconditioners meet the same figures.
        for pre in [Preconditioner::Jacobi, Preconditioner::Multigrid] {
            let lim = unfold::gpu::segments::Limits::of(ctx);
            let g = GpuArap::preconditioned(ctx, &p, &start, fixed, &lim, pre).unwrap();
            let mut gpu = Arap::with_backend(Box::new(g), p.mesh.num_vertices(), opts).unwrap();
            gpu.solve(20, |_, _| true).unwrap();
            let (ec, eg) = (cpu.energy(), gpu.energy());
            eprintln!("{name} {pre:?}: E cpu {ec:.8} gpu {eg:.8}");
            assert!(
                (eg - ec).abs() <= 0.005 * ec + 1e-7,
                "{name} {pre:?}: E gpu {eg} vs cpu {ec}"
            );
            let (uc, ug) = (cpu.uv().unwrap(), gpu.uv().unwrap());
            let dev = unfold::align::align(&ug, &uc, unfold::align::Fit::Rigid).max_deviation
                / unfold::align::bbox_diagonal(&uc);
            assert!(
                dev < 1e-3,
                "{name} {pre:?}: UV deviation {dev} of the diagonal"
            );
        }
    }
}

#[test]
fn jacobians_and_singular_values_match_mirror_and_f64() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    use unfold::gpu::triangle_metrics::{self as gd, DistortionInputs};
    use unfold::methods::arap::{Arap, ArapOptions};
    use unfold::methods::tutte::{Boundary, TutteWeights, tutte};
    // gp_bunny_tutte after ARAP has 154 flipped triangles: flips must be found on both sides.
    for name in ["gc_cat_head.obj", "bff_spothead.obj", "gp_bunny_tutte.obj"] {
        let p = Prepared::new(unfold::mesh::io::load(&dir.join(name)).unwrap());
        let start = tutte(&p, TutteWeights::Cotan, Boundary::Circle).unwrap();
        let mut a = Arap::new(
            &p,
            &start,
            ArapOptions {
                iterations: 30,
                tol: 0.0,
                fixed_vertex: None,
                ..Default::default()
            },
        )
        .unwrap();
        a.solve(30, |_, _| true).unwrap();
        let uv64 = a.uv().unwrap();
        let uv: Vec<[f32; 2]> = uv64.iter().map(|x| [x[0] as f32, x[1] as f32]).collect();
        let inp = DistortionInputs::new(&p.mesh, &p.frames);
        // The kernel reads fixed-point UVs, encoded from the f64 map (resolution ~2e-13 of it).
        let umax = uv64
            .iter()
            .map(|x| x[0].abs().max(x[1].abs()))
            .fold(0.0, f64::max);
        let f = unfold::gpu::fixed::Fixed::for_extent(umax);
        let uf = f.encode_uv(&uv64);
        let lim = unfold::gpu::segments::Limits::of(ctx);
        let g = gd::run_with_limits(ctx, &inp, &uf, f, &lim).unwrap();
        let m = gd::mirror_fixed(&inp, &uf, f);
        assert_eq!(gd::run(ctx, &inp, &uv).unwrap().flags.len(), g.flags.len());
        let f64d = unfold::distortion::triangle_distortion(&p.mesh, &p.frames, &uv64);
        let mut flips = (0, 0);
        for t in 0..inp.frame.len() {
            let jn = g.jac[t]
                .iter()
                .map(|x| (*x as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            let dj = g.jac[t]
                .iter()
                .zip(&m.jac[t])
                .map(|(a, b)| ((a - b) as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            // Issue figure: ||dJ||_F <= 1e-5 ||J||_F against the mirror on the same f32 inputs.
            assert!(
                dj <= 1e-5 * jn + 1e-30,
                "{name} t {t}: J {:?} vs {:?}",
                g.jac[t],
                m.jac[t]
            );
            let s1 = g.sv[t][0] as f64;
            for k in 0..2 {
                assert!(
                    ((g.sv[t][k] - m.sv[t][k]) as f64).abs() <= 1e-5 * s1 + 1e-30,
                    "{name} t {t}: s {:?} vs {:?}",
                    g.sv[t],
                    m.sv[t]
                );
                // Against f64: each edge vector is an exact fixed-point difference rounded
                // once (u = 6e-8), the frame rounds at u, the closed-form SVD adds a few u:
                // 1e-5 s1 + 1e-9. (f32 UVs would round the edges by u·max|uv|, up to 1e-3
                // relative on the small triangles of these meshes.)
                if !f64d.degenerate[t] {
                    assert!(
                        ((g.sv[t][k] as f64) - f64d.s[t][k]).abs() <= 1e-5 * s1 + 1e-9,
                        "{name} t {t}: s {:?} vs f64 {:?}",
                        g.sv[t],
                        f64d.s[t]
                    );
                }
            }
            flips.0 += (g.flags[t] & 1) as usize;
            flips.1 += f64d.flipped[t] as usize;
        }
        eprintln!("{name}: flips gpu {} f64 {}", flips.0, flips.1);
        assert!(
            flips.0.abs_diff(flips.1) <= 2.max(flips.1 / 100),
            "{name}: flips {flips:?}"
        );
    }
}

#[test]
fn gpu_arap_gives_the_same_bits_twice() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    let p = Prepared::new(unfold::mesh::io::load(&dir.join("bff_hemisphere.obj")).unwrap());
    let start = lscm(&p, None).unwrap().uv;
    let fixed = p.topo.boundary_loops[0][0];
    let run = || {
        let mut g = GpuArap::new(ctx, &p, &start, fixed).unwrap();
        let mut e = vec![g.local_step().unwrap()];
        for _ in 0..5 {
            g.global_step().unwrap();
            e.push(g.local_step().unwrap());
        }
        let mut uv = vec![[0.0; 2]; p.mesh.num_vertices()];
        g.read_uv(&mut uv).unwrap();
        (e, uv)
    };
    let (a, b) = (run(), run());
    // Fixed-order reductions: bit-identical energies and UVs on the same adapter.
    assert_eq!(
        a.0.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.0.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert!(
        a.1.iter()
            .zip(&b.1)
            .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits())
    );
}

#[test]
fn split_bindings_give_the_same_bits() {
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    use unfold::gpu::segments::Limits;
    // The size requirement, shrunk: a binding limit just above the per-vertex UVs (16
    // bytes a vertex in fixed point)
    // splits every per-triangle array, the CSR entries and the corners into several ranges.
    let p = Prepared::new(unfold::mesh::io::load(&dir.join("bff_hemisphere.obj")).unwrap());
    let (n, nt) = (p.mesh.num_vertices() as u64, p.mesh.num_triangles() as u64);
    let lim = Limits::of(ctx).lowered((16 * n).div_ceil(256) * 256);
    assert!(24 * nt > 2 * lim.binding, "the limit must split the arrays");
    let start = lscm(&p, None).unwrap().uv;
    let fixed = p.topo.boundary_loops[0][0];
    let mut whole = GpuArap::new(ctx, &p, &start, fixed).unwrap();
    let mut split = GpuArap::with_limits(ctx, &p, &start, fixed, &lim).unwrap();
    let s = split.splits();
    eprintln!("splits at {} bytes: {s:?}", lim.binding);
    assert_eq!(whole.splits().gather_dispatches, 1);
    assert!(s.triangle_ranges >= 3 && s.csr_row_ranges >= 2 && s.gather_dispatches >= 6);
    // Same arithmetic in the same order: the same bits, iteration by iteration.
    for it in 0..5 {
        let (ew, es) = (whole.local_step().unwrap(), split.local_step().unwrap());
        assert_eq!(
            ew.to_bits(),
            es.to_bits(),
            "iteration {it}: energy {ew} vs {es}"
        );
        assert_eq!(whole.read_rhs().unwrap(), split.read_rhs().unwrap());
        let (iw, is) = (whole.global_step().unwrap(), split.global_step().unwrap());
        assert_eq!(iw.iterations, is.iterations, "iteration {it}");
        assert_eq!(
            whole.read_solution().unwrap(),
            split.read_solution().unwrap()
        );
    }
    let mut uw = vec![[0.0; 2]; n as usize];
    let mut us = uw.clone();
    whole.read_uv(&mut uw).unwrap();
    split.read_uv(&mut us).unwrap();
    assert_eq!(uw, us);

    // The distortion kernel split the same way.
    use unfold::gpu::triangle_metrics::{self as gd, DistortionInputs};
    let inp = DistortionInputs::new(&p.mesh, &p.frames);
    let uv32: Vec<[f32; 2]> = us.iter().map(|x| [x[0] as f32, x[1] as f32]).collect();
    // Its per-triangle arrays take up to 16 bytes a triangle.
    assert!(16 * nt > lim.binding);
    let (f, uf) = unfold::gpu::local_step::to_fixed(&uv32);
    assert_eq!(
        gd::run(ctx, &inp, &uv32).unwrap(),
        gd::run_with_limits(ctx, &inp, &uf, f, &lim).unwrap()
    );

    // Below the per-vertex vectors: a typed error that says so, not a panic.
    let tiny = Limits::of(ctx).lowered(16 * n - 256);
    match GpuArap::with_limits(ctx, &p, &start, fixed, &tiny) {
        Err(unfold::Error::Gpu(unfold::error::GpuError::OutOfMemory(m))) => {
            assert!(m.contains("per-vertex"), "{m}")
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("a limit below the vertex vectors must fail"),
    }
}

#[test]
fn the_v_cycle_matches_its_mirror_and_the_f64_v_cycle_on_disk_meshes() {
    use unfold::gpu::vcycle::{self, Hierarchy};
    use unfold::gpu::vcycle_tail;
    use unfold::solve::multigrid::{Multigrid, MultigridOptions};
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    let mut tried = 0;
    for path in common::disks(&dir, 10_000) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Prepared::new(unfold::mesh::io::load(&path).unwrap());
        let (start, fixed) = shifted_lscm(&p);
        let sys = ArapSystem::new(&p, &start, fixed).unwrap();
        let mg = Multigrid::new(sys.matrix.as_ref(), MultigridOptions::default()).unwrap();
        let h = Hierarchy::of(&mg);
        let n = sys.matrix.nrows();
        let mut rng = Rng(7);
        let r: Vec<[f32; 2]> = (0..n).map(|_| [rng.f() - 0.5, rng.f() - 0.5]).collect();
        let zm = vcycle::mirror(&h, &r);
        // Step by step, with the default tail, and with every level below the finest in the
        // one-workgroup tail (the tail computes the same rows).
        for tail in [0, vcycle_tail::TAIL_ROWS, n - 1] {
            let zg = vcycle::run_with_tail(ctx, &h, &r, tail).unwrap();
            // The same steps in the same order, each row summed as stored: only FMA contraction
            // can differ, a few f32 roundings per step (~1e-7 relative) through ~20 dependent
            // steps: 1e-5 of the largest entry leaves an order of magnitude.
            for c in 0..2 {
                let norm = zm.iter().fold(0.0f64, |m, v| m.max((v[c] as f64).abs()));
                let dev = (0..n).fold(0.0f64, |m, i| m.max(((zg[i][c] - zm[i][c]) as f64).abs()));
                eprintln!(
                    "{name}: levels {:?}, tail {tail}, GPU against mirror {:.2e}",
                    mg.sizes(),
                    dev / norm
                );
                assert!(dev <= 1e-5 * norm, "{name} column {c}: {dev} of {norm}");
                // And the f64 V-cycle of the same hierarchy (unit test: 1e-4).
                let rc: Vec<f64> = r.iter().map(|v| v[c] as f64).collect();
                let mut want = vec![0.0; n];
                mg.apply(&rc, &mut want);
                let w = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let d64 = (0..n).fold(0.0f64, |m, i| m.max((zg[i][c] as f64 - want[i]).abs()));
                assert!(
                    d64 <= 1e-4 * w,
                    "{name} column {c}: {d64} of {w} against f64"
                );
            }
        }
        tried += 1;
    }
    assert!(tried > 0);
}

#[test]
fn the_multigrid_cg_solves_the_arap_system_in_fewer_iterations_and_matches_its_mirror() {
    use unfold::gpu::pcg::{self, Preconditioner};
    use unfold::gpu::segments::Limits;
    use unfold::gpu::vcycle::Hierarchy;
    use unfold::solve::multigrid::{Multigrid, MultigridOptions};
    let Some((_g, dir, ctx)) = gpu_and_meshes() else {
        return;
    };
    for path in common::disks(&dir, 10_000) {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let p = Prepared::new(unfold::mesh::io::load(&path).unwrap());
        let (start, fixed) = shifted_lscm(&p);
        let sys = ArapSystem::new(&p, &start, fixed).unwrap();
        let csr = Csr::from_lower(sys.matrix.as_ref());
        let lim = Limits::of(ctx);
        let mut its = Vec::new();
        for pre in [Preconditioner::Jacobi, Preconditioner::Multigrid] {
            let mut g = GpuArap::preconditioned(ctx, &p, &start, fixed, &lim, pre).unwrap();
            assert_eq!(
                g.preconditioner(),
                pre,
                "{name}: the hierarchy fits lavapipe"
            );
            g.local_step().unwrap();
            let info = g.global_step().unwrap();
            // The solve ended converged: every slot of the gate is shut (no workgroups), and
            // its full sizes are the dispatches' own.
            let (live, full) = g.gate_state().unwrap();
            assert!(live.iter().all(|s| s.0 == 0), "{name} {pre:?}: {live:?}");
            assert!(full.iter().all(|s| s.0 > 0), "{name} {pre:?}: {full:?}");
            let b = g.read_rhs().unwrap();
            let x64 = g.read_solution().unwrap();
            let fx = g.fixed();
            // The same backward-error figure as the Jacobi CG (above): ≤ 1e-6.
            for (c, be) in backward_errors(&csr, &b, &x64).into_iter().enumerate() {
                assert!(be <= 1e-6, "{name} {pre:?} column {c}: backward error {be}");
            }
            its.push(info.iterations);
            if pre == Preconditioner::Multigrid {
                // The mirror of the flexible CG reaches the same solution.
                let h = Hierarchy::of(
                    &Multigrid::new(sys.matrix.as_ref(), MultigridOptions::default()).unwrap(),
                );
                let mut xm: Vec<[i64; 2]> = sys
                    .free_vertex
                    .iter()
                    .map(|&v| {
                        [
                            fx.encode(start[v as usize][0]),
                            fx.encode(start[v as usize][1]),
                        ]
                    })
                    .collect();
                let mi = pcg::mirror_preconditioned(
                    &csr,
                    &b,
                    &mut xm,
                    fx,
                    pcg::DEFAULT_TOL,
                    pcg::MAX_ITER,
                    Some(&h),
                );
                let diag = unfold::align::bbox_diagonal(&x64);
                let dev = x64
                    .iter()
                    .zip(&xm)
                    .map(|(a, b)| (a[0] - fx.decode(b[0])).hypot(a[1] - fx.decode(b[1])))
                    .fold(0.0, f64::max);
                eprintln!(
                    "{name}: CG iterations Jacobi {} / multigrid {} (mirror {mi}), {} dispatches \
                     an iteration, mirror deviation {:.1e} of the diagonal",
                    its[0],
                    its[1],
                    g.dispatches_per_cg_iteration(),
                    dev / diag
                );
                assert!(dev <= 1e-3 * diag, "{name}: {dev} of {diag}");
            }
        }
        // Never more iterations than Jacobi; past a thousand unknowns fewer, wherever the
        // start is not already the solution (c3d_alligator is developable: 0 and 0).
        assert!(its[1] <= its[0], "{name}: {its:?}");
        if sys.matrix.nrows() > 1000 && its[0] > 0 {
            assert!(its[1] < its[0], "{name}: {its:?}");
        }
    }
}

#[test]
fn every_global_step_reports_its_dispatches_submits_and_readbacks() {
    use unfold::backend::Preconditioner;
    use unfold::methods::arap::Arap;
    use unfold::methods::options::{ArapOptions, Backend};
    let Some((_g, dir, _ctx)) = gpu_and_meshes() else {
        return;
    };
    let p = Prepared::new(unfold::mesh::io::load(&dir.join("bff_hemisphere.obj")).unwrap());
    let start = lscm(&p, None).unwrap().uv;
    for pre in [Preconditioner::Jacobi, Preconditioner::Multigrid] {
        let opts = ArapOptions {
            iterations: 5,
            tol: 0.0,
            preconditioner: pre,
            ..Default::default()
        };
        let mut a = Arap::on_backend(&p, &start, opts, Backend::Gpu).unwrap();
        a.solve(5, |_, _| true).unwrap();
        assert_eq!(a.solves().len(), 5);
        for (i, s) in a.solves().iter().enumerate() {
            let c = s.counters;
            assert_eq!(c.cg_iterations as usize, s.iterations);
            // The first submit of each round records as many iterations as that round ran in
            // the previous solve (none in the first solve), the others `batch` (16 with Jacobi,
            // 4 with the V-cycle), each submit followed by one readback.
            let k = if pre == Preconditioner::Jacobi { 16 } else { 4 };
            assert_eq!(c.batch, k);
            if i == 0 {
                assert_eq!(c.hinted_submits, 0, "{c:?}");
            }
            assert!(c.hinted_iterations <= c.iterations_recorded, "{c:?}");
            let rest = c.iterations_recorded - c.hinted_iterations;
            assert_eq!(rest % k, 0, "{c:?}");
            assert!(c.cg_iterations <= c.iterations_recorded);
            let batches = c.hinted_submits + rest / k;
            let restarts = c.readbacks - 1 - batches;
            // Submits: the start, the iteration batches, one update of u per round and one
            // restart between rounds; readbacks: the start's, each batch's, each restart's.
            let applies = c.submits - 1 - batches - restarts;
            assert!(applies == restarts || applies == restarts + 1, "{c:?}");
            if pre == Preconditioner::Jacobi {
                // One CSR range: the SpMV fused with its dot product, then 4 a CG iteration;
                // the start is the residual, two reductions of b, init, reduce; a restart
                // three; an update one.
                let want = 5 + 5 * c.iterations_recorded + applies + 3 * restarts;
                assert_eq!(c.dispatches, want, "{c:?}");
                // After convergence the gate shuts all but reduce_rz of each iteration, and
                // update_p of the converged one, once per round that iterated.
                let idle = 4 * (c.iterations_recorded - c.cg_iterations);
                let tails = c.dispatches_gated - idle;
                assert!(c.dispatches_gated > idle && tails <= restarts + 1, "{c:?}");
            } else {
                assert!(c.dispatches > 6 * c.iterations_recorded, "{c:?}");
            }
            assert!(c.bytes > 0);
            // Bytes count the iterations run, not those the gate shut.
            assert_eq!(c.bytes % c.cg_iterations.max(1), 0, "{c:?}");
            assert!(c.dispatches_gated < c.dispatches, "{c:?}");
        }
        eprintln!("{pre:?}: {:?}", a.solves()[0]);
    }
}

#[test]
fn the_probe_kernels_match_their_mirrors_and_measure_finite_figures() {
    use unfold::gpu::buffers;
    use unfold::gpu::probe::{self, ProbeKernel, ProbeOptions};
    let _g = GPU_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(ctx) = gpu() else {
        return;
    };
    let mut rng = Rng(11);
    let n = 1000;
    let mut quad = || [rng.f(), rng.f(), rng.f(), rng.f()];
    let x: Vec<[f32; 4]> = (0..n).map(|_| quad()).collect();
    let y0: Vec<[f32; 4]> = (0..n).map(|_| quad()).collect();
    let a = 0.75f32;
    let k = ProbeKernel::new(ctx, &x, &y0, a).unwrap();
    k.timed(ctx, |p| k.encode_triad(p, 3)).unwrap();
    let got = buffers::read::<[f32; 4]>(ctx, &k.y, n).unwrap();
    let mut want = y0.clone();
    for _ in 0..3 {
        probe::mirror_triad(a, &x, &mut want);
    }
    // Three multiply-adds a lane, fused on the device or not: the two differ by at most one
    // rounding of each product, 2⁻²⁴ |a x| a pass, plus the sums' own roundings.
    for i in 0..n {
        for c in 0..4 {
            let bound = 4.0 * f32::EPSILON * (want[i][c].abs() + 3.0 * (a * x[i][c]).abs());
            assert!(
                (got[i][c] - want[i][c]).abs() <= bound,
                "lane {i}.{c}: {} against {}",
                got[i][c],
                want[i][c]
            );
        }
    }
    // Touches add one each, in order (50 is exact in f32); empty dispatches run nothing.
    let zero = vec![[0.0f32; 4]; 4];
    let t = ProbeKernel::new(ctx, &zero, &zero, 1.0).unwrap();
    t.timed(ctx, |p| t.encode_touch(p, 50, false)).unwrap();
    t.timed(ctx, |p| t.encode_touch(p, 20, true)).unwrap();
    let got = buffers::read::<[f32; 4]>(ctx, &t.y, 4).unwrap();
    let mut want = zero.clone();
    probe::mirror_touch(50, &mut want);
    assert_eq!(got, want);
    // The measurement itself: finite positive figures (their size is a benchmark's business).
    let m = probe::measure(
        ctx,
        &ProbeOptions {
            dispatches: 50,
            bytes: 1 << 20,
            passes: 2,
            repeats: 1,
        },
    )
    .unwrap();
    for v in [m.dispatch_s, m.empty_dispatch_s, m.bytes_per_s] {
        assert!(v.is_finite() && v > 0.0, "{m:?}");
    }
    assert_eq!(m.triad_array_bytes, 1 << 20);
}
