//! Atlases of the shared corpus: every face once, zero flips, zero overlaps, charts apart by
//! the padding; the same bytes whatever the number of threads.

mod common;

use unfold::atlas::quality::{evaluate, interiors_intersect};
use unfold::atlas::{Atlas, AtlasOptions, atlas};
use unfold::geometry::Frames;
use unfold::mesh::{Mesh, Topology, io};

fn tri_uv(a: &Atlas) -> Vec<[[f64; 2]; 3]> {
    a.triangles
        .iter()
        .map(|t| t.map(|v| a.uv[v as usize]))
        .collect()
}

/// Checks what an atlas of `mesh` must be, from the output alone.
fn check(name: &str, mesh: &Mesh, a: &Atlas, opts: &AtlasOptions) {
    let nt = mesh.num_triangles();
    // Every input triangle once, over copies of its own vertices.
    assert_eq!(a.triangles.len(), nt, "{name}");
    assert_eq!(a.xref.len(), a.uv.len(), "{name}");
    for (t, tri) in a.triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            assert_eq!(
                a.xref[v as usize], mesh.triangles[t][k],
                "{name}: triangle {t} corner {k}"
            );
        }
    }
    // Each UV vertex belongs to one chart; UVs on the page.
    let mut owner = vec![u32::MAX; a.uv.len()];
    for (t, tri) in a.triangles.iter().enumerate() {
        for &v in tri {
            let c = a.triangle_chart[t];
            assert!(
                owner[v as usize] == u32::MAX || owner[v as usize] == c,
                "{name}: UV vertex {v} in two charts"
            );
            owner[v as usize] = c;
        }
    }
    let side = a.width.max(a.height) as f64;
    for p in &a.uv {
        assert!(
            (0.0..=1.0).contains(&p[0]) && (0.0..=a.height as f64 / side).contains(&p[1]),
            "{name}: UV {p:?} off the page"
        );
    }
    // Zero flips, by the metrics module on the UV mesh.
    let positions = a.xref.iter().map(|&v| mesh.positions[v as usize]).collect();
    let uv_mesh = Mesh::from_triangles(positions, a.triangles.clone()).unwrap();
    let m = unfold::distortion::metrics(
        &uv_mesh,
        &Topology::new(&uv_mesh),
        &Frames::new(&uv_mesh),
        &a.uv,
    );
    assert_eq!(m.flipped, 0, "{name}: flipped triangles");
    // Zero overlaps; charts at least the padding apart (a hair less, for rounding in the
    // last bit of the UVs).
    let pad = opts.pack.padding as f64 / side;
    let q = evaluate(mesh, &tri_uv(a), pad * (1.0 - 1e-9));
    assert_eq!(q.flipped, 0, "{name}");
    assert_eq!(q.overlaps, 0, "{name}: overlapping triangles");
    assert_eq!(q.close_charts, 0, "{name}: charts nearer than the padding");
    assert_eq!(q.missing, 0, "{name}");
    // Charts rebuilt from the UVs are the atlas's charts.
    assert_eq!(q.charts, a.charts.len(), "{name}");
    // Efficiency: the same figure from the packer and from the evaluation.
    assert!(
        (q.efficiency - a.efficiency).abs() < 1e-9,
        "{name}: {} vs {}",
        q.efficiency,
        a.efficiency
    );
    eprintln!(
        "{name}: {nt} triangles, {} charts ({} split), efficiency {:.4}, ARAP {:.6}, L2 stretch {:.4}, nearest charts {:.2} texels, {:.2} s",
        a.charts.len(),
        a.splits,
        q.efficiency,
        q.arap_best_scale,
        q.stretch,
        q.min_chart_distance * side,
        a.timings.total
    );
}

#[test]
fn every_category_a_to_d_mesh_gets_a_valid_atlas() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let opts = AtlasOptions::default();
    let mut done = 0;
    for row in common::manifest(&dir) {
        if !matches!(row.category, 'A'..='D') {
            continue;
        }
        let mesh = io::load(&dir.join(&row.file)).unwrap();
        let a = atlas(&mesh, &opts).unwrap_or_else(|e| panic!("{}: {e}", row.file));
        check(&row.file, &mesh, &a, &opts);
        done += 1;
    }
    assert!(done >= 31, "only {done} A–D meshes");
}

#[test]
fn lscm_charts_and_the_stretch_bound_hold_too() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for (file, max_stretch) in [("c3d_spot.obj", None), ("igl_fertility.obj", Some(1.0005))] {
        let mesh = io::load(&dir.join(file)).unwrap();
        let opts = AtlasOptions {
            method: unfold::atlas::ChartMethod::Lscm,
            max_stretch,
            ..Default::default()
        };
        let a = atlas(&mesh, &opts).unwrap();
        check(file, &mesh, &a, &opts);
        if let Some(s) = max_stretch {
            // Each chart's L2 stretch at its own area, recomputed from the output.
            let q = evaluate(&mesh, &tri_uv(&a), 0.0);
            assert!(q.max_chart_stretch <= s * (1.0 + 1e-9), "{file}: {q:?}");
        }
    }
}

#[test]
fn overlap_counts_match_a_brute_force_pass() {
    // The evaluation's grid against all pairs, on small meshes and on UVs made to overlap
    // (every chart moved to the origin).
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for file in ["gc_fox.obj", "igl_decimated_knight.obj"] {
        let mesh = io::load(&dir.join(file)).unwrap();
        let a = atlas(&mesh, &AtlasOptions::default()).unwrap();
        let mut uv = a.uv.clone();
        for c in &a.charts {
            let r = c.first_vertex as usize..(c.first_vertex + c.vertices) as usize;
            let lo = uv[r.clone()]
                .iter()
                .fold([f64::INFINITY; 2], |l, p| [l[0].min(p[0]), l[1].min(p[1])]);
            for p in &mut uv[r] {
                *p = [p[0] - lo[0], p[1] - lo[1]];
            }
        }
        let tris: Vec<[[f64; 2]; 3]> = a
            .triangles
            .iter()
            .map(|t| t.map(|v| uv[v as usize]))
            .collect();
        let mut brute = 0;
        for i in 0..tris.len() {
            for j in i + 1..tris.len() {
                let same = a.triangle_chart[i] == a.triangle_chart[j];
                let shares = (0..3).any(|p| (0..3).any(|q| a.triangles[i][p] == a.triangles[j][q]));
                if interiors_intersect(tris[i], tris[j]) && !(same && shares) {
                    brute += 1;
                }
            }
        }
        let q = evaluate(&mesh, &tris, 0.0);
        assert!(brute > 0, "{file}: the stacked charts must overlap");
        assert_eq!(q.overlaps, brute, "{file}");
        eprintln!("{file}: {brute} overlapping pairs once stacked");
    }
}

#[test]
fn the_same_atlas_whatever_the_number_of_threads() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mesh = io::load(&dir.join("c3d_spot.obj")).unwrap();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| atlas(&mesh, &AtlasOptions::default()).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a.uv, b.uv);
    assert_eq!(a.triangles, b.triangles);
    assert_eq!(a.xref, b.xref);
}

#[test]
fn non_manifold_edges_are_named_and_odd_inputs_are_charted() {
    // Three triangles on one edge: a typed error naming it.
    let m = Mesh::from_triangles(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
        ],
        vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
    )
    .unwrap();
    let e = atlas(&m, &AtlasOptions::default()).unwrap_err().to_string();
    assert!(e.contains("non-manifold edge"), "{e}");
    // Two components and a bow-tie vertex: charts, not an error.
    let m = Mesh::from_triangles(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
            [5.0, 0.0, 0.0],
            [6.0, 0.0, 0.0],
            [5.0, 1.0, 0.0],
        ],
        vec![[0, 1, 2], [0, 3, 4], [5, 6, 7]],
    )
    .unwrap();
    let opts = AtlasOptions::default();
    let a = atlas(&m, &opts).unwrap();
    check("bow tie + island", &m, &a, &opts);
    assert_eq!(a.charts.len(), 3);
}

#[test]
fn category_e_gets_an_atlas_or_a_typed_error() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    for row in common::manifest(&dir) {
        if row.category != 'E' {
            continue;
        }
        let Ok(mesh) = io::load(&dir.join(&row.file)) else {
            continue;
        };
        let opts = AtlasOptions::default();
        match atlas(&mesh, &opts) {
            Ok(a) => {
                assert_eq!(a.triangles.len(), mesh.num_triangles(), "{}", row.file);
                let q = evaluate(&mesh, &tri_uv(&a), 0.0);
                // Degenerate 3D faces have no valid map; every other face must be unflipped.
                let degenerate = Frames::new(&mesh)
                    .area
                    .iter()
                    .filter(|&&x| x == 0.0)
                    .count();
                assert!(q.flipped <= degenerate, "{}: {q:?}", row.file);
                assert_eq!(q.overlaps, 0, "{}", row.file);
                eprintln!("{}: {} charts", row.file, a.charts.len());
            }
            Err(e) => eprintln!("{}: {e}", row.file),
        }
    }
}
