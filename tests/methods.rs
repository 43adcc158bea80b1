//! Analytic cases for the methods: planar inputs come back up to a similarity (LSCM) or a rigid
//! motion (ARAP); weights with linear precision reproduce a planar disk (Tutte).

use unfold::Mesh;
use unfold::align::{Fit, align};
use unfold::methods::Iterative;
use unfold::methods::Prepared;
use unfold::methods::arap::{Arap, ArapOptions};
use unfold::methods::lscm::lscm;
use unfold::methods::tutte::{Boundary, TutteWeights, tutte};

/// A planar triangulated disk of radius 1: `rings` concentric rings of `6k` vertices, the outer
/// one a regular polygon on the unit circle; interior vertices jittered by `jitter`.
fn disk(rings: usize, jitter: f64, seed: u64) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
    let mut s = seed;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut p = vec![[0.0, 0.0]];
    let mut ring_start = vec![0usize];
    let mut ring_len = vec![1usize];
    for k in 1..=rings {
        ring_start.push(p.len());
        ring_len.push(6 * k);
        for j in 0..6 * k {
            let a = std::f64::consts::TAU * j as f64 / (6 * k) as f64;
            let r = k as f64 / rings as f64;
            let (dr, da) = if k < rings {
                (
                    jitter * rnd() / rings as f64,
                    jitter * rnd() / (6 * k) as f64,
                )
            } else {
                (0.0, 0.0)
            };
            p.push([(r + dr) * (a + da).cos(), (r + dr) * (a + da).sin()]);
        }
    }
    let mut t = Vec::new();
    for k in 1..=rings {
        let (ia, na) = (ring_start[k - 1], ring_len[k - 1]);
        let (ib, nb) = (ring_start[k], ring_len[k]);
        if na == 1 {
            for j in 0..nb {
                t.push([ia as u32, (ib + j) as u32, (ib + (j + 1) % nb) as u32]);
            }
            continue;
        }
        // Merge the two rings by angle: fraction j/na vs i/nb.
        let (mut i, mut j) = (0usize, 0usize);
        while i < nb || j < na {
            let fa = (j as f64 + 1.0) / na as f64;
            let fb = (i as f64 + 1.0) / nb as f64;
            if j < na && (i >= nb || fa < fb) {
                t.push([
                    (ia + j % na) as u32,
                    (ib + i % nb) as u32,
                    (ia + (j + 1) % na) as u32,
                ]);
                j += 1;
            } else {
                t.push([
                    (ia + j % na) as u32,
                    (ib + i % nb) as u32,
                    (ib + (i + 1) % nb) as u32,
                ]);
                i += 1;
            }
        }
    }
    (p, t)
}

/// Embeds 2D points in a tilted plane of 3D.
fn embed(p: &[[f64; 2]]) -> Vec<[f64; 3]> {
    let (a, b) = (0.7f64, -0.4f64);
    let e1 = [a.cos(), a.sin() * b.cos(), a.sin() * b.sin()];
    let e2 = [-a.sin(), a.cos() * b.cos(), a.cos() * b.sin()];
    p.iter()
        .map(|q| {
            [
                3.0 + q[0] * e1[0] + q[1] * e2[0],
                -1.0 + q[0] * e1[1] + q[1] * e2[1],
                2.0 + q[0] * e1[2] + q[1] * e2[2],
            ]
        })
        .collect()
}

/// Max residual after the best similarity (or rigid motion) from `a` onto `b`.
fn align_residual(a: &[[f64; 2]], b: &[[f64; 2]], rigid: bool) -> f64 {
    align(a, b, if rigid { Fit::Rigid } else { Fit::Similarity }).max_deviation
}

#[test]
fn lscm_reproduces_a_planar_mesh_up_to_similarity() {
    let (p2, t) = disk(8, 0.6, 1);
    let mesh = Mesh::from_triangles(embed(&p2), t).unwrap();
    let p = Prepared::new(mesh);
    let l = lscm(&p, None).unwrap();
    // Residual relative to the diameter 2; rounding level for f64 with a direct solve.
    assert!(
        align_residual(&p2, &l.uv, false) < 1e-10,
        "{}",
        align_residual(&p2, &l.uv, false)
    );
    // Pins at distance d = their 3D distance: the similarity is a rigid motion.
    assert!(align_residual(&p2, &l.uv, true) < 1e-10);
    assert_eq!(l.uv[l.pins.0 as usize], [0.0, 0.0]);
}

#[test]
fn arap_returns_a_planar_mesh_up_to_rigid_motion() {
    let (p2, t) = disk(6, 0.6, 2);
    let mesh = Mesh::from_triangles(embed(&p2), t).unwrap();
    let p = Prepared::new(mesh);
    // From the isometric LSCM start the energy is at rounding level at once.
    let l = lscm(&p, None).unwrap();
    let mut arap = Arap::new(
        &p,
        &l.uv,
        ArapOptions {
            iterations: 5,
            tol: 0.0,
            fixed_vertex: None,
            ..Default::default()
        },
    )
    .unwrap();
    arap.solve(5, |_, _| true).unwrap();
    assert!(arap.energy() < 1e-20, "{}", arap.energy());
    assert!(align_residual(&p2, &arap.uv().unwrap(), true) < 1e-10);
    // From a non-linearly warped start ARAP has to find the rigid map itself.
    let start: Vec<[f64; 2]> = p2
        .iter()
        .map(|q| {
            [
                1.5 * q[0] + 0.3 * q[1] * q[1],
                0.7 * q[1] + 0.2 * (3.0 * q[0]).sin(),
            ]
        })
        .collect();
    let mut arap = Arap::new(
        &p,
        &start,
        ArapOptions {
            iterations: 3000,
            tol: 0.0,
            fixed_vertex: None,
            ..Default::default()
        },
    )
    .unwrap();
    arap.solve(3000, |_, _| true).unwrap();
    let e = arap.energies().to_vec();
    assert!(e[0] > 0.1);
    assert!(arap.energy() < 1e-16, "ARAP energy {}", arap.energy());
    assert!(align_residual(&p2, &arap.uv().unwrap(), true) < 1e-6);
    for k in 1..e.len() {
        // 1e-24: rounding of squared residuals of O(1) coordinates.
        assert!(
            e[k] <= e[k - 1] * (1.0 + 1e-12) + 1e-24,
            "energy rose at {k}: {} -> {}",
            e[k - 1],
            e[k]
        );
    }
}

#[test]
fn linear_precision_weights_reproduce_a_planar_disk() {
    // Cotan, mean-value and shape-preserving weights reproduce linear functions on planar
    // meshes (Floater 1997, 2003); the boundary is already the regular polygon on the unit
    // circle, spaced evenly, so Tutte returns the input up to a rotation.
    let (p2, t) = disk(7, 0.5, 3);
    let mesh = Mesh::from_triangles(embed(&p2), t).unwrap();
    let p = Prepared::new(mesh);
    for w in [
        TutteWeights::Cotan,
        TutteWeights::MeanValue,
        TutteWeights::Floater,
    ] {
        let uv = tutte(&p, w, Boundary::Circle).unwrap();
        let r = align_residual(&p2, &uv, true);
        assert!(r < 1e-10, "{w:?}: residual {r}");
    }
    // Uniform weights do not have linear precision: the jittered interior moves.
    let uv = tutte(&p, TutteWeights::Uniform, Boundary::Circle).unwrap();
    assert!(align_residual(&p2, &uv, true) > 1e-4);
}

#[test]
fn square_boundary_is_the_unit_square() {
    let (p2, t) = disk(5, 0.3, 4);
    let mesh = Mesh::from_triangles(embed(&p2), t).unwrap();
    let p = Prepared::new(mesh);
    let uv = tutte(&p, TutteWeights::MeanValue, Boundary::Square).unwrap();
    for &v in &p.topo.boundary_loops[0] {
        let q = uv[v as usize];
        let on_side = q[0].abs() < 1e-15
            || (q[0] - 1.0).abs() < 1e-15
            || q[1].abs() < 1e-15
            || (q[1] - 1.0).abs() < 1e-15;
        assert!(on_side, "{q:?}");
    }
    for c in [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]] {
        assert!(
            p.topo.boundary_loops[0]
                .iter()
                .any(|&v| uv[v as usize] == c),
            "corner {c:?} missing"
        );
    }
}

#[test]
fn degenerate_triangles_give_finite_maps() {
    // A strip whose middle triangle has zero area (collinear) and one with a zero-length edge.
    let pos = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    let tris = vec![
        [0, 1, 4],
        [0, 4, 3],
        [1, 2, 5],
        [1, 5, 4],
        [0, 2, 1],
        [4, 5, 6],
    ];
    // [0,2,1] is collinear; [4,5,6] has a zero-length edge 4-6.
    let mesh = Mesh::from_triangles(pos, tris).unwrap();
    let p = Prepared::new(mesh);
    assert!(p.cot.clamped >= 1);
    assert!(p.cot.w.iter().flatten().all(|x| x.is_finite()));
    if let Ok(l) = lscm(&p, None) {
        assert!(l.uv.iter().flatten().all(|x| x.is_finite()));
        let mut a = Arap::new(&p, &l.uv, ArapOptions::default()).unwrap();
        a.solve(20, |_, e| e.is_finite()).unwrap();
        assert!(a.uv().unwrap().iter().flatten().all(|x| x.is_finite()));
    }
}

#[test]
fn the_caller_drives_cancels_and_warm_starts_arap() {
    use unfold::methods::arap::Stop;
    let (p2, t) = disk(6, 0.6, 5);
    let mesh = Mesh::from_triangles(embed(&p2), t).unwrap();
    let p = Prepared::new(mesh);
    let start: Vec<[f64; 2]> = p2
        .iter()
        .map(|q| [q[0] + 0.3 * q[1] * q[1], q[1]])
        .collect();
    let opts = ArapOptions {
        iterations: 50,
        tol: 0.0,
        fixed_vertex: None,
        ..Default::default()
    };
    let mut a = Arap::new(&p, &start, opts).unwrap();
    let stop = a.solve(50, |s, _| s.iteration < 3).unwrap();
    assert_eq!(stop, Stop::Cancelled);
    assert_eq!(a.iterations(), 3);
    assert!(
        a.step().unwrap().is_none(),
        "a cancelled solver stays stopped"
    );
    // Warm start: 3 + 7 iterations from the saved map equal 10 in one go.
    let mut b = Arap::new(&p, &a.uv().unwrap(), opts).unwrap();
    b.solve(7, |_, _| true).unwrap();
    let mut c = Arap::new(&p, &start, opts).unwrap();
    c.solve(10, |_, _| true).unwrap();
    assert_eq!(c.iterations(), 10);
    assert!(
        (b.energy() - c.energy()).abs() <= 1e-12 * c.energy(),
        "{} vs {}",
        b.energy(),
        c.energy()
    );
}

// --- hard disks (tests/common/hard_disks.rs) ---------------------------------------------------

#[path = "common/hard_disks.rs"]
mod hard_disks;

use unfold::methods::options::{Method, UnwrapOptions};
use unfold::methods::slim::{Slim, SlimOptions};

/// Triangles of non-positive signed UV area, counted here from the UVs alone.
fn flips(t: &[[u32; 3]], uv: &[[f64; 2]]) -> usize {
    t.iter()
        .filter(|f| {
            let [a, b, c] = f.map(|v| uv[v as usize]);
            let area2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            area2.is_nan() || area2 <= 0.0
        })
        .count()
}

/// Smallest `(A_uv / ΣA_uv) / (A_3d / ΣA_3d)` over the triangles, from positions and UVs.
fn min_area_ratio(p: &[[f64; 3]], t: &[[u32; 3]], uv: &[[f64; 2]]) -> f64 {
    let a3: Vec<f64> = t
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| glam::DVec3::from_array(p[v as usize]));
            0.5 * (b - a).cross(c - a).length()
        })
        .collect();
    let a2: Vec<f64> = t
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| uv[v as usize]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        })
        .collect();
    let (s3, s2): (f64, f64) = (a3.iter().sum(), a2.iter().sum());
    a2.iter()
        .zip(&a3)
        .map(|(x, y)| (x / s2) / (y / s3))
        .fold(f64::INFINITY, f64::min)
}

fn run(name: &str, (p, t): &hard_disks::Tris, method: &str) -> unfold::UnwrapResult {
    let mesh = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    let opts = UnwrapOptions {
        method: unfold::methods::registry::method(method).unwrap(),
        backend: unfold::methods::options::Backend::Cpu,
        ..Default::default()
    };
    unfold::unwrap(&mesh, &opts, &mut |_| true).unwrap_or_else(|e| panic!("{name} {method}: {e}"))
}

/// Every method returns a map on every hard disk (protrusions of aspect 20–100, closed
/// fingers, spirals, slivers, C-shapes, caps, spikes), falling back where it must, and the
/// flip-free methods have no flipped triangle (counted here).
#[test]
fn every_method_maps_every_hard_disk() {
    let methods = [
        "tutte-relaxed",
        "lscm",
        "scp",
        "abf",
        "linear-abf",
        "arap",
        "slim",
        "bff",
    ];
    for (name, m) in hard_disks::all() {
        // The largest two are benchmark meshes; the shapes are covered by their smaller kin.
        if m.1.len() > 9000 {
            continue;
        }
        for method in methods {
            let r = run(&name, &m, method);
            let f = flips(&m.1, &r.uv);
            if ["tutte-relaxed", "slim", "abf", "linear-abf"].contains(&method) {
                assert_eq!(f, 0, "{name} {method}: {f} flipped triangles");
            }
            assert!(
                r.uv.iter().all(|q| q[0].is_finite() && q[1].is_finite()),
                "{name} {method}"
            );
        }
    }
}

/// On a glove whose fingers are closed tubes, harmonic and uniform Tutte maps squeeze the
/// fingertips below `10⁻¹⁰` of their area share; the relaxed map reaches its target, SLIM
/// starts from it and ends within 0.5% of libigl's SLIM energy from the harmonic start (15.7134
/// on this mesh, 100 iterations, UVs scaled to the 3D area, `benches/slim_ref.py`; unfold's own
/// SLIM stopped there with a negative pivot).
#[test]
fn slim_survives_squeezed_protrusions() {
    let (p, t) = hard_disks::glove(24, 4, 5);
    let mesh = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    let prep = Prepared::new(mesh.clone());
    for w in [TutteWeights::Uniform, TutteWeights::Cotan] {
        let uv = tutte(&prep, w, Boundary::Circle).unwrap();
        assert!(min_area_ratio(&p, &t, &uv) < 1e-10, "{w:?}");
    }
    let relaxed = unfold::methods::tutte::relaxed(&prep, Boundary::Circle).unwrap();
    assert_eq!(flips(&t, &relaxed.uv), 0);
    assert!(min_area_ratio(&p, &t, &relaxed.uv) >= unfold::methods::tutte::RELAX_TARGET);
    let r = run("glove", &(p.clone(), t.clone()), "slim");
    assert_eq!(r.components[0].start_weights, Some(TutteWeights::Relaxed));
    assert_eq!(flips(&t, &r.uv), 0);
    // Symmetric Dirichlet with the UVs scaled to the 3D area, computed here.
    let js = jacobian_norms(&p, &t, &r.uv);
    let (a3, a2): (f64, f64) = (
        js.iter().map(|j| j.0).sum(),
        js.iter().map(|j| j.0 * j.2).sum(),
    );
    let k2 = a3 / a2;
    let e = js
        .iter()
        .map(|j| j.0 * j.1 * k2 * (1.0 + 1.0 / (j.2 * j.2 * k2 * k2)))
        .sum::<f64>()
        / a3;
    assert!(e <= 1.005 * 15.7134, "SLIM energy {e}");
    // From the squeezed harmonic start itself the proxy matrix does not factor (a negative
    // pivot); the proximal term lets SLIM go on, flip-free, with a lower energy.
    let cot = tutte(&prep, TutteWeights::Cotan, Boundary::Circle).unwrap();
    let mut slim = Slim::new(&prep, &cot, SlimOptions::default()).unwrap();
    let e0 = slim.energies()[0];
    for _ in 0..10 {
        slim.step().unwrap();
    }
    assert!(slim.proximal_steps() > 0);
    assert_eq!(flips(&t, slim.uv()), 0);
    assert!(*slim.energies().last().unwrap() < e0);
}

/// ABF++ collapses angles at sharp cone tips and hands over to linear ABF, whose flipped
/// triangles are untangled; the report says both.
#[test]
fn abf_on_spikes_falls_back_and_repairs_flips() {
    let (p, t) = hard_disks::spikes(5, 1.0);
    let r = run("spikes", &(p, t.clone()), "abf");
    let c = &r.components[0];
    let fb = c.fallback.as_ref().expect("a fallback");
    assert_eq!(fb.method, Method::LinearAbf.name());
    assert!(fb.reason.contains("abf failed"), "{}", fb.reason);
    assert!(r.fallback.is_some());
    let fr = c.flip_repair.expect("a flip repair");
    assert!(fr.flipped_before > 0 && fr.flipped_after == 0);
    assert_eq!(flips(&t, &r.uv), 0);
}

/// A triangle's area, `X⁻¹` (`X = [[e1·x, e2·x], [e1·y, e2·y]]` its edges in an isometric frame,
/// `x` along `e1`) and the Jacobian `J = U X⁻¹` of the map `uv` on it.
fn triangle_jacobian(
    p: &[[f64; 3]],
    f: &[u32; 3],
    uv: &[[f64; 2]],
) -> (f64, [[f64; 2]; 2], [[f64; 2]; 2]) {
    let [p0, p1, p2] = f.map(|v| glam::DVec3::from_array(p[v as usize]));
    let (e1, e2) = (p1 - p0, p2 - p0);
    let n = e1.cross(e2);
    let x = e1.normalize();
    let y = n.normalize().cross(x);
    let (a, b, c, d) = (e1.dot(x), e2.dot(x), e1.dot(y), e2.dot(y));
    let det = a * d - b * c;
    let xi = [[d / det, -b / det], [-c / det, a / det]];
    let [u0, u1, u2] = f.map(|v| uv[v as usize]);
    let u = [
        [u1[0] - u0[0], u2[0] - u0[0]],
        [u1[1] - u0[1], u2[1] - u0[1]],
    ];
    let j = |r: usize, s: usize| u[r][0] * xi[0][s] + u[r][1] * xi[1][s];
    (
        0.5 * n.length(),
        xi,
        [[j(0, 0), j(0, 1)], [j(1, 0), j(1, 1)]],
    )
}

/// The gradient of `E_C = Σ_t A_t ((a − d)² + (b + c)²) / 2` in the UVs (pins' rows zeroed),
/// computed here from the triangles' own isometric frames, and `E_C`.
fn conformal_gradient(
    p: &[[f64; 3]],
    t: &[[u32; 3]],
    uv: &[[f64; 2]],
    pins: (u32, u32),
) -> (f64, Vec<[f64; 2]>) {
    let mut g = vec![[0.0; 2]; uv.len()];
    let mut e = 0.0;
    for f in t {
        let (area, xi, [[j00, j01], [j10, j11]]) = triangle_jacobian(p, f, uv);
        e += area * ((j00 - j11).powi(2) + (j01 + j10).powi(2)) / 2.0;
        // ∂E/∂J, then ∂E/∂U = ∂E/∂J X⁻ᵀ (columns: u1 − u0, u2 − u0).
        let gj = [
            [area * (j00 - j11), area * (j01 + j10)],
            [area * (j01 + j10), -area * (j00 - j11)],
        ];
        let gu = |r: usize, s: usize| gj[r][0] * xi[s][0] + gj[r][1] * xi[s][1];
        let (d1, d2) = ([gu(0, 0), gu(1, 0)], [gu(0, 1), gu(1, 1)]);
        for r in 0..2 {
            g[f[1] as usize][r] += d1[r];
            g[f[2] as usize][r] += d2[r];
            g[f[0] as usize][r] -= d1[r] + d2[r];
        }
    }
    g[pins.0 as usize] = [0.0; 2];
    g[pins.1 as usize] = [0.0; 2];
    (e, g)
}

/// LSCM is at its minimum to 1e-9 relative on long-boundary disks (a spiral of 9608 boundary
/// vertices, fingers of aspect 100) with libigl's tutorial pins (the boundary loop's first
/// vertex and the one half a loop on): the exact line search along the gradient, computed here
/// from the triangles, lowers the energy by at most `1e-9 E` (or `1e-18` absolute), so no
/// solver with these pins, libigl's included, ends more than that below it.
#[test]
fn lscm_is_at_its_minimum_on_long_boundaries() {
    for (name, (p, t)) in [
        ("spiral_t40", hard_disks::spiral(40.0, 0.1, 0.0)),
        ("spiral_t8", hard_disks::spiral(8.0, 0.5, 0.5)),
        ("hand_p12_w2_a100", hard_disks::hand(12, 2, 100)),
        ("sliver_1e-5", hard_disks::sliver(1e-5)),
    ] {
        let mesh = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
        let prep = Prepared::new(mesh);
        let bl = &prep.topo.boundary_loops[0];
        let pins = (bl[0], bl[bl.len() / 2]);
        let uv = lscm(&prep, Some(pins)).unwrap().uv;
        let (e, g) = conformal_gradient(&p, &t, &uv, pins);
        // E is a quadratic form in all the UVs, E(x) = xᵀHx / 2, and g vanishes at the pins:
        // along −g the exact line search lowers E by (gᵀg)² / (2 gᵀHg), gᵀHg = 2 E(g).
        let gg: f64 = g.iter().map(|q| q[0] * q[0] + q[1] * q[1]).sum();
        let vhv = 2.0 * conformal_gradient(&p, &t, &g, pins).0;
        let drop = if vhv > 0.0 {
            gg * gg / (2.0 * vhv)
        } else {
            0.0
        };
        assert!(
            drop <= 1e-9 * e || drop <= 1e-18,
            "{name}: E {e:e}, a gradient step lowers it by {drop:e}"
        );
    }
}

/// Per triangle `(A, ‖J‖²_F, det J)` of the map `uv`, from isometric frames computed here.
fn jacobian_norms(p: &[[f64; 3]], t: &[[u32; 3]], uv: &[[f64; 2]]) -> Vec<(f64, f64, f64)> {
    t.iter()
        .map(|f| {
            let (area, _, [[j00, j01], [j10, j11]]) = triangle_jacobian(p, f, uv);
            let fr = j00 * j00 + j01 * j01 + j10 * j10 + j11 * j11;
            (area, fr, j00 * j11 - j01 * j10)
        })
        .collect()
}

/// ARAP energy `Σ A ((k s1 − 1)² + (k s2 − 1)²) / Σ A` at the best uniform scale `k`, from
/// `s1 + s2 = √(‖J‖² + 2 det)` and `s1² + s2² = ‖J‖²` (flip-free maps).
fn arap_best_scale(p: &[[f64; 3]], t: &[[u32; 3]], uv: &[[f64; 2]]) -> f64 {
    let js = jacobian_norms(p, t, uv);
    let sum = |f: &dyn Fn(&(f64, f64, f64)) -> f64| js.iter().map(f).sum::<f64>();
    let area = sum(&|j| j.0);
    let k = sum(&|j| j.0 * (j.1 + 2.0 * j.2).sqrt()) / sum(&|j| j.0 * j.1);
    sum(&|j| j.0 * (k * k * j.1 - 2.0 * k * (j.1 + 2.0 * j.2).sqrt() + 2.0)) / area
}

/// Pairs of boundary edges without a common vertex that cross, by the orientation test.
fn crossings(t: &[[u32; 3]], uv: &[[f64; 2]]) -> usize {
    let mut count = std::collections::HashMap::new();
    for f in t {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let edges: Vec<(u32, u32)> = count
        .into_iter()
        .filter(|&(_, c)| c == 1)
        .map(|(e, _)| e)
        .collect();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).signum()
    };
    let mut n = 0;
    for (i, &(a, b)) in edges.iter().enumerate() {
        for &(c, d) in &edges[i + 1..] {
            if a == c || a == d || b == c || b == d {
                continue;
            }
            let (pa, pb, pc, pd) = (
                uv[a as usize],
                uv[b as usize],
                uv[c as usize],
                uv[d as usize],
            );
            if orient(pa, pb, pc) * orient(pa, pb, pd) < 0.0
                && orient(pc, pd, pa) * orient(pc, pd, pb) < 0.0
            {
                n += 1;
            }
        }
    }
    n
}

fn run_injective(name: &str, (p, t): &hard_disks::Tris, injective: bool) -> unfold::UnwrapResult {
    let mesh = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    let mut opts = UnwrapOptions {
        method: Method::Arap,
        backend: unfold::methods::options::Backend::Cpu,
        ..Default::default()
    };
    opts.arap.injective = injective;
    unfold::unwrap(&mesh, &opts, &mut |_| true).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// Where ARAP flips triangles (a closed finger, a cap of 175°, sharp cones) or overlaps its
/// boundary (a C-shape whose saddle closes the gap), `--injective` gives a map with neither
/// (both counted here) and a lower ARAP energy (at the best scale, computed here) than SLIM's
/// flip-free map.
#[test]
fn injective_arap_neither_flips_nor_overlaps() {
    for (name, m) in [
        ("glove", hard_disks::glove(24, 4, 2)),
        ("cap_175", hard_disks::cap(175f64.to_radians())),
        ("c_shape", hard_disks::c_shape(0.05, 0.15)),
    ] {
        let (p, t) = &m;
        let plain = run_injective(name, &m, false);
        assert!(
            flips(t, &plain.uv) > 0 || crossings(t, &plain.uv) > 0,
            "{name}: ARAP is bijective already"
        );
        let r = run_injective(name, &m, true);
        let rep = r.components[0]
            .injective
            .clone()
            .expect("an injective report");
        assert!(rep.barrier);
        // SLIM's map is bijective on these, so the barrier starts there.
        assert_eq!(rep.start.as_deref(), Some("slim"), "{name}");
        assert_eq!((flips(t, &r.uv), crossings(t, &r.uv)), (0, 0), "{name}");
        let slim = run(name, &m, "slim");
        let (e, e_slim) = (
            arap_best_scale(p, t, &r.uv),
            arap_best_scale(p, t, &slim.uv),
        );
        assert!(
            e < e_slim,
            "{name}: bijective ARAP {e} against SLIM's {e_slim}"
        );
    }
}

/// Where the ARAP map has no flip and no boundary crossing it is the answer, bit for bit.
#[test]
fn injective_arap_keeps_a_bijective_arap_map() {
    let m = hard_disks::cap(150f64.to_radians());
    let plain = run_injective("cap_150", &m, false);
    assert_eq!((flips(&m.1, &plain.uv), crossings(&m.1, &plain.uv)), (0, 0));
    let r = run_injective("cap_150", &m, true);
    assert!(!r.components[0].injective.as_ref().unwrap().barrier);
    assert_eq!(r.uv, plain.uv);
}
