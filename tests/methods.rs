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
