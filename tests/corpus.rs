//! Every mesh of `../shared/meshes`: topology against the MANIFEST, Tutte and SLIM
//! flip-freedom on every disk, ARAP and SLIM against libigl's figures, and category E: a result or a typed
//! error naming the MANIFEST's defect, never a panic.

mod common;

use unfold::distortion::metrics;
use unfold::geometry::Frames;
use unfold::mesh::{Topology, io};
use unfold::methods::Iterative;
use unfold::methods::Prepared;
use unfold::methods::arap::{Arap, ArapOptions};
use unfold::methods::lscm::lscm;
use unfold::methods::slim::{Slim, SlimOptions, start_map};
use unfold::methods::tutte::{Boundary, TutteWeights, square_dividing_edges, tutte};
use unfold::unwrap::{CutMode, Init, Method, UnwrapOptions, unwrap};
use unfold::{Error, MeshErrorKind};

#[test]
fn topology_matches_manifest() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for row in common::manifest(&dir) {
        let mesh = match io::load(&dir.join(&row.file)) {
            Ok(m) => m,
            Err(e) => panic!("{}: {e}", row.file),
        };
        let topo = Topology::new(&mesh);
        let referenced = mesh.num_vertices() - topo.unreferenced.len();
        assert_eq!(
            referenced, row.vertices,
            "{}: referenced vertices",
            row.file
        );
        assert_eq!(mesh.num_faces(), row.faces, "{}: faces", row.file);
        assert_eq!(
            topo.components.len(),
            row.components,
            "{}: components",
            row.file
        );
        // Boundary loops are only well defined on manifolds (the MANIFEST marks others with *).
        if topo.is_manifold() {
            assert_eq!(
                topo.boundary_loops.len(),
                row.boundary_loops,
                "{}: boundary loops",
                row.file
            );
        }
    }
}

fn disk(dir: &std::path::Path, name: &str) -> Prepared {
    Prepared::new(io::load(&dir.join(name)).unwrap())
}

#[test]
fn every_tutte_variant_is_flip_free_on_every_disk() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let disks = common::disks(&dir, usize::MAX);
    assert!(disks.len() >= 10);
    for path in disks {
        let p = Prepared::new(io::load(&path).unwrap());
        let frames = Frames::new(&p.mesh);
        for w in [
            TutteWeights::Uniform,
            TutteWeights::Cotan,
            TutteWeights::MeanValue,
            TutteWeights::Floater,
        ] {
            for b in [Boundary::Circle, Boundary::Square] {
                let uv = tutte(&p, w, b).unwrap();
                let m = metrics(&p.mesh, &p.topo, &frames, &uv);
                if b == Boundary::Square && square_dividing_edges(&p, &uv) > 0 {
                    // Regions cut off by an interior edge along one side collapse to zero area
                    // (Floater 2003): no folds, only rounding-level signed areas.
                    let total: f64 = uv_areas(&p, &uv).iter().map(|a| a.abs()).sum();
                    let worst = uv_areas(&p, &uv).into_iter().fold(0.0, f64::min);
                    assert!(
                        worst >= -1e-12 * total,
                        "{} {w:?} square: area {worst} is a fold",
                        path.display()
                    );
                    continue;
                }
                // Cotan weights carry no guarantee; on this corpus they happen not to flip.
                assert_eq!(
                    m.flipped,
                    0,
                    "{} {w:?} {b:?}: {} flipped",
                    path.display(),
                    m.flipped
                );
                assert_eq!(m.boundary_crossings, 0, "{} {w:?} {b:?}", path.display());
            }
        }
    }
}

fn uv_areas(p: &Prepared, uv: &[[f64; 2]]) -> Vec<f64> {
    p.mesh
        .triangles
        .iter()
        .map(|t| {
            let q = t.map(|v| uv[v as usize]);
            0.5 * ((q[1][0] - q[0][0]) * (q[2][1] - q[0][1])
                - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]))
        })
        .collect()
}

/// libigl's figures from the issue (cotan harmonic start on the unit circle, 100 iterations,
/// one boundary vertex fixed): energy and flipped triangles.
const LIBIGL: [(&str, f64, usize); 3] = [
    ("bff_face.obj", 0.0836, 152),
    ("bff_hemisphere.obj", 0.0393, 0),
    ("bff_spothead.obj", 0.591, 0),
];

#[test]
fn arap_matches_libigl_figures() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for (name, e_igl, flips_igl) in LIBIGL {
        let p = disk(&dir, name);
        let frames = Frames::new(&p.mesh);
        let start = tutte(&p, TutteWeights::Cotan, Boundary::Circle).unwrap();
        let mut a = arap_exactly_100(&p, &start);
        a.solve(100, |_, _| true).unwrap();
        assert_eq!(a.iterations(), 100);
        let m = metrics(&p.mesh, &p.topo, &frames, &a.uv().unwrap());
        // 0.1% of libigl's energy, plus half a unit in the last digit the figure was given with.
        let half_ulp = 0.5 * 10f64.powi(e_igl.log10().floor() as i32 - 2);
        assert!(
            (m.arap_energy - e_igl).abs() <= 1e-3 * e_igl + half_ulp,
            "{name}: E {} vs libigl {e_igl}",
            m.arap_energy
        );
        let allowed = 2usize.max((0.005 * flips_igl as f64).ceil() as usize);
        assert!(
            m.flipped.abs_diff(flips_igl) <= allowed,
            "{name}: {} flipped vs libigl {flips_igl}",
            m.flipped
        );
        // The ARAP energy of the solver equals the metric's on these (unclamped) meshes.
        assert!(
            (a.energy() - m.arap_energy).abs() <= 1e-9 * m.arap_energy.max(1e-12),
            "{name}: {} vs {}",
            a.energy(),
            m.arap_energy
        );

        // From the default LSCM start: at most 1.01 times libigl's figure.
        let l = lscm(&p, None).unwrap();
        let mut a = Arap::new(
            &p,
            &l.uv,
            ArapOptions {
                iterations: 100,
                ..Default::default()
            },
        )
        .unwrap();
        a.solve(100, |_, _| true).unwrap();
        let m = metrics(&p.mesh, &p.topo, &frames, &a.uv().unwrap());
        assert!(
            m.arap_energy <= 1.01 * e_igl + half_ulp,
            "{name}: from LSCM E {} vs libigl {e_igl}",
            m.arap_energy
        );
    }
}

#[test]
fn arap_energy_never_increases() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for path in common::disks(&dir, 10_000) {
        let p = Prepared::new(io::load(&path).unwrap());
        for start in [
            lscm(&p, None).unwrap().uv,
            tutte(&p, TutteWeights::Uniform, Boundary::Circle).unwrap(),
        ] {
            let mut a = arap_exactly_100(&p, &start);
            a.solve(100, |_, _| true).unwrap();
            let e = a.energies();
            for k in 1..e.len() {
                assert!(
                    e[k] <= e[k - 1] * (1.0 + 1e-12),
                    "{}: E rose at {k}: {} -> {}",
                    path.display(),
                    e[k - 1],
                    e[k]
                );
            }
        }
    }
}

/// The defect each category E file must be refused for (`None`: it must give a result).
fn expected_e(file: &str) -> Option<fn(&MeshErrorKind) -> bool> {
    use MeshErrorKind::*;
    Some(match file {
        "gp_bunny_quad.obj"
        | "xatlas_duplicate_edge.obj"
        | "xatlas_zero_length_edge.obj"
        | "xatlas_zero_area_face.obj" => return None,
        "cgal_non_manifold_face_graph.obj" | "c3d_suzanne.obj" | "c3d_stanford_bunny.obj" => {
            return None;
        }
        "xatlas_degenerate_edge.obj" => |k| matches!(k, RepeatedVertex),
        "gc_fan3.obj" | "c3d_beetle.obj" | "igl_truck.obj" => {
            |k| matches!(k, NonManifoldEdge { .. })
        }
        "gc_hourglass_ico.obj"
        | "cgal_fused_vertices.obj"
        | "c3d_cow.obj"
        | "os_falconstatue_boundary.obj" => |k| matches!(k, NonManifoldVertex { .. }),
        "gc_moebius.obj" | "bff_inverted_triangles.obj" => {
            |k| matches!(k, InconsistentOrientation { .. })
        }
        "gc_platonic_shelf.obj" | "gp_slice.obj" | "c3d_beast.obj" => |k| matches!(k, Closed),
        other => panic!("category E file {other} has no expectation: add one"),
    })
}

#[test]
fn category_e_gets_a_result_or_the_named_defect() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let rows = common::category(&dir, 'E');
    assert!(rows.len() >= 20);
    for row in rows {
        let path = dir.join(&row.file);
        let expect = expected_e(&row.file);
        for method in [
            Method::Lscm,
            Method::Arap,
            Method::Tutte(TutteWeights::MeanValue),
        ] {
            let opts = UnwrapOptions {
                method,
                init: Init::Lscm,
                arap: ArapOptions {
                    iterations: 20,
                    ..Default::default()
                },
                ..Default::default()
            };
            let r = io::load(&path).and_then(|m| unwrap(&m, &opts, &mut |_| true).map(|r| (m, r)));
            match (&r, expect) {
                (Ok((m, res)), None) => {
                    assert_eq!(res.uv.len(), m.num_vertices());
                    assert!(
                        res.uv.iter().flatten().all(|x| x.is_finite()),
                        "{}: non-finite UV",
                        row.file
                    );
                }
                // Tutte needs one boundary loop per component: several loops are a typed error.
                (Err(Error::Mesh(e)), None) if method.tutte_weights().is_some() => {
                    assert!(
                        matches!(e.kind, MeshErrorKind::SeveralBoundaryLoops { .. }),
                        "{}: {e}",
                        row.file
                    );
                    assert!(
                        e.to_string().contains("cut"),
                        "{}: the message must say a cut is needed",
                        row.file
                    );
                }
                (Err(Error::Mesh(e)), Some(ok)) => {
                    assert!(
                        ok(&e.kind),
                        "{} ({method:?}): unexpected defect {e}",
                        row.file
                    );
                    assert!(
                        e.face.is_some() || e.vertex.is_some(),
                        "{}: error must say where: {e}",
                        row.file
                    );
                    assert!(
                        e.to_string().contains(&row.file),
                        "{}: error must name the file: {e}",
                        row.file
                    );
                }
                (Ok(_), Some(_)) => {
                    panic!("{} ({method:?}): expected an error, got a result", row.file)
                }
                (Err(e), _) => panic!("{} ({method:?}): unexpected error {e}", row.file),
            }
        }
    }
}

#[test]
fn several_components_are_laid_out_apart() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let m = io::load(&dir.join("xatlas_duplicate_edge.obj")).unwrap();
    let r = unwrap(
        &m,
        &UnwrapOptions {
            method: Method::Lscm,
            ..Default::default()
        },
        &mut |_| true,
    )
    .unwrap();
    assert_eq!(r.components.len(), 2);
    let topo = Topology::new(&m);
    // Bounding boxes of the components do not overlap.
    let mut boxes = vec![[f64::INFINITY, f64::NEG_INFINITY]; 2];
    for (t, tri) in m.triangles.iter().enumerate() {
        let c = topo.tri_component[t] as usize;
        for &v in tri {
            boxes[c][0] = boxes[c][0].min(r.uv[v as usize][0]);
            boxes[c][1] = boxes[c][1].max(r.uv[v as usize][0]);
        }
    }
    assert!(
        boxes[0][1] < boxes[1][0] || boxes[1][1] < boxes[0][0],
        "{boxes:?}"
    );
}

#[test]
fn closed_and_higher_genus_meshes_say_a_cut_is_needed() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for row in common::manifest(&dir)
        .into_iter()
        .filter(|r| matches!(r.category, 'B' | 'C') && r.faces <= 60_000)
    {
        let m = io::load(&dir.join(&row.file)).unwrap();
        let topo = Topology::new(&m);
        let r = unwrap(
            &m,
            &UnwrapOptions {
                method: Method::Lscm,
                ..Default::default()
            },
            &mut |_| true,
        );
        let genus = topo.components.iter().map(|c| c.genus).fold(0.0, f64::max);
        match r {
            Ok(res) => {
                // Only genus-0 meshes with boundary (holes) are unwrapped as they are.
                assert!(
                    row.boundary_loops > 0 && genus == 0.0,
                    "{}: unexpected result",
                    row.file
                );
                assert!(res.uv.iter().flatten().all(|x| x.is_finite()));
            }
            Err(Error::Mesh(e)) => {
                let ok = match e.kind {
                    MeshErrorKind::Closed => {
                        row.boundary_loops == 0
                            || topo.components.iter().any(|c| c.boundary_loops.is_empty())
                    }
                    MeshErrorKind::HigherGenus { genus: g } => g as f64 == genus && genus > 0.0,
                    _ => false,
                };
                assert!(ok, "{}: {e}", row.file);
                assert!(e.to_string().contains("cut"), "{}: {e}", row.file);
            }
            Err(e) => panic!("{}: {e}", row.file),
        }
    }
}

/// ABF++ on the B and C meshes cut to disks: a converged map, or (where the cut leaves sharp
/// features, and the angle energy's optimum collapses triangles) the typed `AngleCollapse`
/// error at an input face and its line; never an unlocated solver error.
#[test]
fn abf_on_cut_meshes_converges_or_names_the_collapse() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mut converged = 0;
    for row in common::manifest(&dir)
        .into_iter()
        .filter(|r| matches!(r.category, 'B' | 'C') && r.faces <= 30_000)
    {
        let m = io::load(&dir.join(&row.file)).unwrap();
        let r = unwrap(
            &m,
            &UnwrapOptions {
                method: Method::Abf,
                cut: CutMode::Auto,
                ..Default::default()
            },
            &mut |_| true,
        );
        match r {
            Ok(res) => {
                assert!(
                    res.uv.iter().flatten().all(|x| x.is_finite()),
                    "{}",
                    row.file
                );
                converged += 1;
            }
            Err(Error::Mesh(e)) => {
                assert!(
                    matches!(e.kind, MeshErrorKind::AngleCollapse { corners, .. } if corners > 0),
                    "{}: {e}",
                    row.file
                );
                // Named on the input: a face of it, and that face's line in the file.
                let f = e.face.unwrap();
                assert!(f < m.num_faces(), "{}: {e}", row.file);
                assert_eq!(e.line, Some(m.face_line[f] as usize), "{}: {e}", row.file);
                assert!(e.to_string().contains("unfold atlas"), "{}: {e}", row.file);
            }
            Err(e) => panic!("{}: {e}", row.file),
        }
    }
    assert!(converged > 0, "ABF++ converged on no cut mesh");
}

/// Every component of a cut is a topological disk (one boundary loop, Euler characteristic 1),
/// over the input's triangles (through `xref`), with as many components as the input.
fn assert_cut_to_disks(name: &str, mesh: &unfold::Mesh, cut: &unfold::mesh::cut::Cut) {
    use unfold::mesh::Topology;
    let m = unfold::Mesh::from_triangles(cut.positions(mesh), cut.triangles.clone()).unwrap();
    let t = Topology::new(&m);
    let topo = Topology::new(mesh);
    // Vertices where several fans meet are split, and edges between inconsistently oriented
    // faces are open: either may split a component.
    if topo.non_manifold_vertices.is_empty() && topo.orientation_flips.is_empty() {
        assert_eq!(
            t.components.len(),
            topo.components.len(),
            "{name}: components"
        );
    } else {
        assert!(t.components.len() >= topo.components.len(), "{name}");
    }
    for (i, c) in t.components.iter().enumerate() {
        assert_eq!(c.boundary_loops.len(), 1, "{name} component {i}: {c:?}");
        assert_eq!(c.euler, 1, "{name} component {i}: {c:?}");
    }
    assert_eq!(cut.triangles.len(), topo.triangles.len(), "{name}: faces");
    for (a, b) in cut.triangles.iter().zip(&topo.triangles) {
        assert_eq!(a.map(|v| cut.xref[v as usize]), *b, "{name}");
    }
}

#[test]
fn every_mesh_cuts_to_disks_or_names_its_defect() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    use unfold::mesh::{Topology, cut::cut_to_disk};
    for row in common::manifest(&dir) {
        let path = dir.join(&row.file);
        let Ok(mesh) = unfold::mesh::io::load(&path) else {
            assert_eq!(row.category, 'E', "{}: A–D meshes load", row.file);
            continue;
        };
        let topo = Topology::new(&mesh);
        match cut_to_disk(&mesh, &topo) {
            Ok(cut) => {
                assert_cut_to_disks(&row.file, &mesh, &cut);
                // Components that are not disks (closed, or several loops) need a cut (edges
                // between inconsistently oriented faces are open already).
                if topo.orientation_flips.is_empty()
                    && topo.non_manifold_vertices.is_empty()
                    && topo.components.iter().any(|c| c.boundary_loops.len() != 1)
                {
                    assert!(!cut.seams.is_empty(), "{}: a cut is needed", row.file);
                }
                if row.category == 'A' {
                    assert!(cut.seams.is_empty(), "{}: a disk needs no cut", row.file);
                }
            }
            Err(e) => {
                assert_eq!(row.category, 'E', "{}: {e}", row.file);
                assert!(e.to_string().contains("non-manifold"), "{}: {e}", row.file);
            }
        }
    }
}

#[test]
fn charts_cover_every_face_once_and_are_connected() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    use unfold::atlas::charts::{ChartOptions, segment};
    use unfold::mesh::Topology;
    for row in common::manifest(&dir) {
        if !matches!(row.category, 'B' | 'C' | 'D') {
            continue;
        }
        let mesh = unfold::mesh::io::load(&dir.join(&row.file)).unwrap();
        let topo = Topology::new(&mesh);
        let opts = ChartOptions::default();
        let c = segment(&mesh, &topo, &opts);
        assert_eq!(
            c,
            segment(&mesh, &topo, &opts),
            "{}: deterministic",
            row.file
        );
        assert_eq!(c.len(), mesh.num_triangles());
        let n = *c.iter().max().unwrap() as usize + 1;
        // Each chart is connected across manifold edges, and at least min_faces large (or a
        // whole component).
        let mut seen = vec![false; c.len()];
        let mut count = vec![0usize; n];
        for start in 0..c.len() {
            if seen[start] {
                continue;
            }
            let id = c[start] as usize;
            assert_eq!(count[id], 0, "{}: chart {id} is not connected", row.file);
            let mut stack = vec![start];
            seen[start] = true;
            while let Some(t) = stack.pop() {
                count[id] += 1;
                for k in 0..3 {
                    let th = topo.twin[3 * t + k];
                    if th != unfold::mesh::topology::NONE {
                        let u = th as usize / 3;
                        if !seen[u] && c[u] as usize == id {
                            seen[u] = true;
                            stack.push(u);
                        }
                    }
                }
            }
        }
        eprintln!("{}: {} charts for {} triangles", row.file, n, c.len());
        assert!(count.iter().all(|&k| k >= opts.min_faces), "{}", row.file);
    }
}

/// ARAP from `start` for exactly 100 iterations (no early stop), one boundary vertex fixed by
/// default: libigl's protocol.
fn arap_exactly_100(p: &Prepared, start: &[[f64; 2]]) -> Arap {
    Arap::new(
        p,
        start,
        ArapOptions {
            iterations: 100,
            tol: 0.0,
            fixed_vertex: None,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Twice the signed UV area of every triangle, computed here (not by the code under test).
fn signed_areas2(p: &Prepared, uv: &[[f64; 2]]) -> Vec<f64> {
    p.mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| uv[v as usize]);
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        })
        .collect()
}

/// `uv` scaled uniformly so that its area is the 3D area.
fn scaled_to_3d_area(p: &Prepared, uv: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let a: f64 = signed_areas2(p, uv).iter().sum::<f64>() / 2.0;
    let s = (p.total_area() / a).sqrt();
    uv.iter().map(|x| [x[0] * s, x[1] * s]).collect()
}

#[test]
fn slim_never_flips_on_any_disk() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let disks = common::disks(&dir, usize::MAX);
    assert!(disks.len() >= 10);
    for path in disks {
        let p = Prepared::new(io::load(&path).unwrap());
        let start = start_map(&p).unwrap();
        let mut slim = Slim::new(
            &p,
            &start.uv,
            SlimOptions {
                iterations: 15,
                tol: 0.0,
            },
        )
        .unwrap();
        let mut last = slim.energy();
        // Every iterate, not just the last: the line search must never let a triangle flip.
        while let Some(s) = slim.step().unwrap() {
            let worst = signed_areas2(&p, slim.uv())
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            assert!(
                worst > 0.0,
                "{}: iteration {} has a triangle of area {worst}",
                path.display(),
                s.iteration
            );
            assert!(s.energy <= last, "{}: energy rose", path.display());
            last = s.energy;
        }
        let frames = Frames::new(&p.mesh);
        let m = metrics(&p.mesh, &p.topo, &frames, slim.uv());
        assert_eq!(m.flipped, 0, "{}", path.display());
        assert_eq!(m.boundary_crossings, 0, "{}", path.display());
    }
}

/// libigl's SLIM (symmetric Dirichlet, 50 iterations from the cotangent-harmonic start on the
/// circle), as given in issue 5.
const LIBIGL_SLIM: [(&str, f64); 3] = [
    ("bff_face.obj", 4.522),
    ("bff_hemisphere.obj", 4.142),
    ("bff_spothead.obj", 6.541),
];

#[test]
fn slim_matches_libigl_figures() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for (name, e_igl) in LIBIGL_SLIM {
        let p = disk(&dir, name);
        let start = start_map(&p).unwrap();
        assert_eq!(
            start.weights,
            TutteWeights::Cotan,
            "{name}: the cotan start is flip-free"
        );
        let mut slim = Slim::new(
            &p,
            &start.uv,
            SlimOptions {
                iterations: 50,
                tol: 0.0,
            },
        )
        .unwrap();
        slim.solve(50, |_, _| true).unwrap();
        let frames = Frames::new(&p.mesh);
        let uv = scaled_to_3d_area(&p, slim.uv());
        let m = metrics(&p.mesh, &p.topo, &frames, &uv);
        let e = m.symmetric_dirichlet.expect("flip-free");
        // The bound: at most 1.005 times libigl's figure after the same iterations.
        assert!(e <= 1.005 * e_igl, "{name}: E {e} vs libigl {e_igl}");
        // And not implausibly below it (the same algorithm from the same start; a much lower
        // figure would mean the energy is measured differently): within 0.5% below.
        assert!(e >= 0.995 * e_igl, "{name}: E {e} vs libigl {e_igl}");
    }
}
