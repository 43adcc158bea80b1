//! Orbifold Tutte embeddings on every closed genus-0 mesh of `../shared/meshes` (and the
//! flat-torus maps of its genus-1 ones) and on
//! generated marching-tetrahedra surfaces: flip-free with mean-value weights and seamless, both
//! judged here from the returned UVs alone (flips by signed area; seams by
//! `distortion::seams::seam_check` on the input's edges, which also recovers the cones and
//! their angles).

mod common;
#[path = "common/production.rs"]
#[allow(dead_code)]
mod production;

use std::f64::consts::PI;

use unfold::distortion::seams::seam_check;
use unfold::mesh::repair::{RepairOptions, repair};
use unfold::mesh::{Mesh, Topology, io};
use unfold::methods::options::{ConePlacement, Orbifold, OrbifoldOptions};
use unfold::unwrap::{Method, UnwrapOptions, unwrap};
use unfold::{Error, MeshErrorKind};

fn orbifold_opts(kind: Orbifold, placement: ConePlacement) -> UnwrapOptions {
    UnwrapOptions {
        method: Method::from_name("orbifold"),
        orbifold: OrbifoldOptions {
            kind,
            placement,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Maps `mesh` and checks the result from its UVs; `None` where the mesh is not closed genus 0.
fn check(name: &str, mesh: &Mesh, kind: Orbifold, placement: ConePlacement) -> Option<()> {
    let r = match unwrap(mesh, &orbifold_opts(kind, placement), &mut |_| true) {
        Ok(r) => r,
        // Not closed genus 0, or a defect validation names (the corpus's category E).
        Err(Error::Mesh(_)) => return None,
        Err(e) => panic!("{name} {kind:?}: {e}"),
    };
    let cut = r.cut_mesh.as_ref().expect("a cut mesh");
    let corner: Vec<[[f64; 2]; 3]> = cut
        .triangles
        .iter()
        .map(|t| t.map(|c| r.uv[c as usize]))
        .collect();
    let flipped = corner
        .iter()
        .filter(|[a, b, c]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) <= 0.0)
        .count();
    assert_eq!(flipped, 0, "{name} {kind:?}: flipped triangles");
    // The seams as the input's edges see them: one rigid motion per segment between cones,
    // and the cones' UV angles are the orbifold's.
    // Pinched vertices are seen split into their fans, as the method's repair splits them
    // (same triangles, same order).
    let topo = Topology::new(mesh);
    let topo = if topo.is_manifold() {
        topo
    } else {
        repair(mesh, &topo, &RepairOptions::default()).topo
    };
    let s = seam_check(&topo, &corner);
    assert!(
        s.max_mismatch <= 1e-12,
        "{name} {kind:?}: seam mismatch {}",
        s.max_mismatch
    );
    let torus = r
        .components
        .iter()
        .any(|c| c.orbifold.as_ref().is_some_and(|o| o.orbifold == "torus"));
    if torus {
        // A flat torus has no cones: every seam vertex's UV angles sum to 2π.
        assert!(s.cones.is_empty(), "{name}: cones on a torus {:?}", s.cones);
        assert_eq!(r.components.len(), 1);
        let o = r.components[0].orbifold.as_ref().unwrap();
        assert_eq!((o.flipped, o.cones.len()), (0, 0));
        assert!(o.lattice.is_some() && o.seam_mismatch <= 1e-12);
        return Some(());
    }
    let k = kind.angles().len();
    let comps = r.components.len();
    let mut want: Vec<f64> = (0..comps)
        .flat_map(|_| kind.angles().iter().copied())
        .collect();
    let mut got: Vec<f64> = s.cones.iter().map(|c| c.1).collect();
    // A component whose cut crosses no triangle pair with different UVs (a tetrahedron cut
    // along two edges) still has its cones; the recovered ones must be among the orbifold's.
    want.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    assert!(got.len() <= k * comps, "{name} {kind:?}: cones {got:?}");
    for a in &got {
        assert!(
            want.iter().any(|w| (w - a).abs() < 1e-9),
            "{name} {kind:?}: cone angle {a} not in {want:?}"
        );
    }
    for c in &r.components {
        let o = c.orbifold.as_ref().expect("an orbifold report");
        assert_eq!(o.flipped, 0);
        assert!(o.seam_mismatch <= 1e-12);
        assert_eq!(o.cones.len(), k);
    }
    if comps == 1 && mesh.num_triangles() > 100 {
        assert_eq!(got.len(), k, "{name} {kind:?}: cones found {got:?}");
    }
    Some(())
}

#[test]
fn every_closed_genus_0_corpus_mesh_maps_seamlessly_without_flips() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mut mapped = Vec::new();
    for row in common::manifest(&dir) {
        let Ok(mesh) = io::load(&dir.join(&row.file)) else {
            continue;
        };
        if check(&row.file, &mesh, Orbifold::O442, ConePlacement::Far).is_none() {
            continue;
        }
        mapped.push(row.file.clone());
        if mesh.num_triangles() <= 30_000 {
            for kind in [Orbifold::O333, Orbifold::O632, Orbifold::O2222] {
                check(&row.file, &mesh, kind, ConePlacement::Far);
            }
            check(&row.file, &mesh, Orbifold::O442, ConePlacement::Curvature);
        }
    }
    // 12 closed genus-0 meshes, the platonic shelf (5 closed components), two that are closed
    // genus 0 once a pinched vertex is split (the hourglass, c3d_cow), and two tori.
    assert!(mapped.len() >= 17, "only {mapped:?}");
    for name in [
        "c3d_igea.obj",
        "gc_hourglass_ico.obj",
        "c3d_cow.obj",
        "gc_platonic_shelf.obj",
    ] {
        assert!(
            mapped.iter().any(|m| m == name),
            "{name} not mapped: {mapped:?}"
        );
    }
}

#[test]
fn generated_marching_surfaces_map_seamlessly_without_flips() {
    for seed in 0..3 {
        let (p, t) = production::metaballs(24, seed);
        let mesh = Mesh::from_triangles(p, t).unwrap();
        for kind in Orbifold::ALL {
            check(
                &format!("metaballs seed {seed}"),
                &mesh,
                kind,
                ConePlacement::Far,
            )
            .expect("closed genus 0");
        }
    }
}

#[test]
fn a_disk_is_refused_with_the_reason() {
    let mesh = Mesh::from_triangles(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let e = unwrap(
        &mesh,
        &orbifold_opts(Orbifold::O442, ConePlacement::Far),
        &mut |_| true,
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::Mesh(m) if m.kind == MeshErrorKind::NotSphere { loops: 1, euler: 1 }),
        "{e}"
    );
    assert!(e.to_string().contains("closed genus-0"));
    let _ = PI;
}

/// `bff` on a closed genus-0 mesh: cones placed greedily, the cut through them flattened with
/// BFF; no flips on these two, and less area distortion (mean `|ln σ1σ2|` at the best scale)
/// than one cut flattened by LSCM.
#[test]
fn bff_through_cones_beats_a_single_cut_lscm_on_area() {
    use unfold::methods::bff_cones::best_scale_area_distortion;
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for name in ["c3d_spot.obj", "bff_bunny.obj"] {
        let mesh = io::load(&dir.join(name)).unwrap();
        let run = |method: &str, cut: unfold::unwrap::CutMode| {
            let opts = UnwrapOptions {
                method: unfold::methods::registry::method(method).unwrap(),
                cut,
                ..Default::default()
            };
            let r = unwrap(&mesh, &opts, &mut |_| true).unwrap();
            let cm = r.cut_mesh.clone().expect("a cut");
            (
                best_scale_area_distortion(&cm.triangles, &cm.positions, &r.uv),
                r,
            )
        };
        let (bff, r) = run("bff", unfold::unwrap::CutMode::None);
        let (lscm, _) = run("lscm", unfold::unwrap::CutMode::Auto);
        let o = r.components[0].orbifold.as_ref().expect("a cone report");
        assert_eq!(o.orbifold, "bff-cones");
        assert_eq!(o.flipped, 0, "{name}");
        assert!(o.cones.len() >= 3 && o.cones.len() <= 8);
        assert!(
            bff.is_finite() && bff < lscm,
            "{name}: BFF {bff} against LSCM {lscm}"
        );
    }
}

/// BFF of a disk onto a circle and onto a rectangle (four corners a quarter of the boundary
/// apart), on a scanned face: no flips, the boundary on the circle or on four straight sides
/// meeting at right angles, and as conformal as keeping the boundary lengths (MIPS within 1%
/// of it; a different boundary changes the conformal map only by its discretisation).
#[test]
fn bff_onto_a_circle_and_a_rectangle() {
    use unfold::methods::options::BffBoundary;
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mesh = io::load(&dir.join("bff_face.obj")).unwrap();
    let topo = Topology::new(&mesh);
    let bnd = topo.boundary_loops[0].clone();
    let nb = bnd.len();
    let corners: Vec<u32> = (0..4).map(|k| bnd[k * nb / 4]).collect();
    let run = |boundary: BffBoundary| {
        let opts = UnwrapOptions {
            method: Method::from_name("bff"),
            orbifold: OrbifoldOptions {
                bff_boundary: boundary,
                corners: corners.clone(),
                ..Default::default()
            },
            ..Default::default()
        };
        let r = unwrap(&mesh, &opts, &mut |_| true).unwrap();
        assert!(r.components[0].fallback.is_none(), "{boundary:?}");
        let frames = unfold::geometry::Frames::new(&mesh);
        let m = unfold::distortion::metrics(&mesh, &topo, &frames, &r.uv);
        assert_eq!(m.flipped, 0, "{boundary:?}");
        (r.uv, m.mips.unwrap())
    };
    let (_, mips_lengths) = run(BffBoundary::Lengths);
    let (uv, mips) = run(BffBoundary::Circle);
    assert!(
        mips < 1.01 * mips_lengths,
        "circle MIPS {mips} against {mips_lengths}"
    );
    let q = |k: usize| uv[bnd[k % nb] as usize];
    let c = (0..nb).fold([0.0, 0.0], |a, k| {
        [a[0] + q(k)[0] / nb as f64, a[1] + q(k)[1] / nb as f64]
    });
    let r: Vec<f64> = (0..nb)
        .map(|k| (q(k)[0] - c[0]).hypot(q(k)[1] - c[1]))
        .collect();
    let (lo, hi) = r
        .iter()
        .fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    // The mean of the boundary vertices is not the circle's centre where they are uneven:
    // judged against the circle through three of them instead.
    let [a, b, d] = [q(0), q(nb / 3), q(2 * nb / 3)];
    let det = 2.0 * (a[0] * (b[1] - d[1]) + b[0] * (d[1] - a[1]) + d[0] * (a[1] - b[1]));
    let s = |p: [f64; 2]| p[0] * p[0] + p[1] * p[1];
    let centre = [
        (s(a) * (b[1] - d[1]) + s(b) * (d[1] - a[1]) + s(d) * (a[1] - b[1])) / det,
        (s(a) * (d[0] - b[0]) + s(b) * (a[0] - d[0]) + s(d) * (b[0] - a[0])) / det,
    ];
    let rad = (a[0] - centre[0]).hypot(a[1] - centre[1]);
    for k in 0..nb {
        let e = ((q(k)[0] - centre[0]).hypot(q(k)[1] - centre[1]) / rad - 1.0).abs();
        assert!(
            e < 1e-9,
            "boundary vertex {k} off the circle by {e:e} ({lo} to {hi})"
        );
    }
    let (uv, mips) = run(BffBoundary::Polygon);
    assert!(
        mips < 1.01 * mips_lengths,
        "rectangle MIPS {mips} against {mips_lengths}"
    );
    let q = |k: usize| uv[bnd[k % nb] as usize];
    for s in 0..4 {
        let (k0, k1, k2) = (s * nb / 4, (s + 1) * nb / 4, (s + 2) * nb / 4);
        let (d, e) = (
            [q(k1)[0] - q(k0)[0], q(k1)[1] - q(k0)[1]],
            [q(k2)[0] - q(k1)[0], q(k2)[1] - q(k1)[1]],
        );
        let (ld, le) = (d[0].hypot(d[1]), e[0].hypot(e[1]));
        assert!(
            (d[0] * e[0] + d[1] * e[1]).abs() < 1e-9 * ld * le,
            "corner {s} not square"
        );
        for k in k0..=k1 {
            let f = [q(k)[0] - q(k0)[0], q(k)[1] - q(k0)[1]];
            assert!(
                (d[0] * f[1] - d[1] * f[0]).abs() < 1e-9 * ld * ld,
                "side {s} bends at {k}"
            );
        }
    }
}
