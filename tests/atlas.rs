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
    // Page k is u in [k, k + 1]; each chart on its own page.
    for c in &a.charts {
        let (lo, n) = (c.first_vertex as usize, c.vertices as usize);
        let k = c.page as f64;
        assert!(c.page < a.pages, "{name}");
        for p in &a.uv[lo..lo + n] {
            assert!(
                (k..=k + 1.0).contains(&p[0]) && (0.0..=a.height as f64 / side).contains(&p[1]),
                "{name}: UV {p:?} off page {k}"
            );
        }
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
    // Faces reversed for flattening (a piece wound against the rest) are negative as written,
    // every other face positive; `evaluate` below judges each against its chart.
    let reversed = a.repair.faces_reoriented;
    assert!(reversed == 0 || mesh.num_faces() == mesh.num_triangles());
    assert_eq!(m.flipped, reversed, "{name}: flipped triangles");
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
fn a_small_few_chart_atlas_keeps_the_wider_segmentation_where_it_packs_tighter() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    // The example: xatlas cuts bff_hemisphere into 4 charts. At 75° alone it takes
    // 4 segments and 3 stretch splits; at 90° one segment and 3 splits.
    let mesh = io::load(&dir.join("bff_hemisphere.obj")).unwrap();
    let opts = AtlasOptions::default();
    let one = AtlasOptions {
        wide_angle: None,
        ..Default::default()
    };
    let (a, b) = (atlas(&mesh, &opts).unwrap(), atlas(&mesh, &one).unwrap());
    check("bff_hemisphere.obj", &mesh, &a, &opts);
    eprintln!(
        "charts {} / {}, efficiency {:.4} / {:.4}",
        a.charts.len(),
        b.charts.len(),
        a.efficiency,
        b.efficiency
    );
    assert!(a.wide && !b.wide);
    assert!(a.charts.len() <= 4 && a.charts.len() < b.charts.len());
    assert!(a.efficiency > b.efficiency);
    // xatlas (0.0.11, mesh scaled to mean face area 1, resolution 1024, padding 2) packs its
    // 4 charts at 0.6975 (BENCHMARKS.md, judged by `unfold metrics --atlas`).
    assert!(a.efficiency >= 0.6975, "efficiency {}", a.efficiency);
    // The second segmentation is the 90° one, exactly.
    let ninety = AtlasOptions {
        charts: unfold::atlas::charts::ChartOptions {
            max_angle: 90f64.to_radians(),
            ..Default::default()
        },
        wide_angle: None,
        ..Default::default()
    };
    let c = atlas(&mesh, &ninety).unwrap();
    assert_eq!((&a.uv, &a.triangles), (&c.uv, &c.triangles));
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
fn non_manifold_edges_are_repaired_and_odd_inputs_are_charted() {
    // Three triangles on one edge: repaired (two paired, one a seam), then charted.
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
    let opts = AtlasOptions::default();
    let a = atlas(&m, &opts).unwrap();
    check("three fins", &m, &a, &opts);
    assert_eq!(a.repair.non_manifold_edges, 1);
    assert_eq!(a.repair.unpaired_faces, 1);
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
            // Non-manifold edges are repaired now: those files must get an atlas.
            Err(e) => {
                let nm = matches!(
                    row.file.as_str(),
                    "gc_fan3.obj" | "c3d_beetle.obj" | "igl_truck.obj"
                );
                assert!(!nm, "{}: {e}", row.file);
                eprintln!("{}: {e}", row.file);
            }
        }
    }
}

// --- production defects, generated ------------------------------------------------------------

/// An `n × n` grid of the unit square in the plane `z = 0`, bent up along `y` so it is not
/// flat, as two triangles a cell; returns positions and triangles.
fn sheet(n: usize, lift: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f64 / n as f64, j as f64 / n as f64);
            p.push([x, y, lift * (3.0 * y).sin()]);
        }
    }
    let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    let mut t = Vec::new();
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (p, t)
}

/// The cases a generator or a scanner emits (issue: production meshes), each built on a bent
/// 12 × 12 sheet: a double-sided patch on shared vertices and on separate ones, a flipped
/// patch, a fin standing on a row of edges (non-manifold edges), duplicate faces, and two
/// sheets crossing along a line.
fn defects() -> Vec<(&'static str, Mesh)> {
    let n = 12;
    let (p, t) = sheet(n, 0.2);
    let patch: Vec<usize> = (0..t.len())
        .filter(|&k| (k / 2) % n < 6 && (k / 2) / n < 6)
        .collect();
    let rev = |x: [u32; 3]| [x[0], x[2], x[1]];
    let mut out = Vec::new();
    // The patch again, reversed, on the same vertices (a double-sided sheet).
    let mut t1 = t.clone();
    t1.extend(patch.iter().map(|&k| rev(t[k])));
    out.push(("double-sided, shared vertices", (p.clone(), t1)));
    // The same on vertices of its own.
    let (mut p2, mut t2) = (p.clone(), t.clone());
    let base = p2.len() as u32;
    p2.extend(p.iter().copied());
    t2.extend(patch.iter().map(|&k| rev(t[k]).map(|v| v + base)));
    out.push(("double-sided, separate vertices", (p2, t2)));
    // The patch wound the other way in place.
    let mut t3 = t.clone();
    for &k in &patch {
        t3[k] = rev(t3[k]);
    }
    out.push(("flipped patch", (p.clone(), t3)));
    // A fin of 6 × 3 cells standing on the row y = 0.5 (non-manifold edges along it).
    let (mut p4, mut t4) = (p.clone(), t.clone());
    let row = n / 2;
    let fb = p4.len() as u32;
    for j in 1..=3 {
        for i in 0..=6 {
            let q = p[row * (n + 1) + i];
            p4.push([q[0], q[1], q[2] + j as f64 / n as f64]);
        }
    }
    let fin = |i: usize, j: usize| -> u32 {
        if j == 0 {
            (row * (n + 1) + i) as u32
        } else {
            fb + ((j - 1) * 7 + i) as u32
        }
    };
    for j in 0..3 {
        for i in 0..6 {
            t4.push([fin(i, j), fin(i + 1, j), fin(i + 1, j + 1)]);
            t4.push([fin(i, j), fin(i + 1, j + 1), fin(i, j + 1)]);
        }
    }
    out.push(("fin on a row of edges", (p4, t4)));
    // Every fifth face twice, same winding.
    let mut t5 = t.clone();
    t5.extend(t.iter().step_by(5).copied());
    out.push(("duplicate faces", (p.clone(), t5)));
    // A second sheet through the first along x = 0.5: both sides of it on the column's edges.
    let (mut p6, mut t6) = (p.clone(), t.clone());
    let col = n / 2;
    let cb = p6.len() as u32;
    for j in 0..=n {
        let q = p[j * (n + 1) + col];
        p6.push([q[0], q[1], q[2] + 0.3]);
        p6.push([q[0], q[1], q[2] - 0.3]);
    }
    let on = |j: usize| (j * (n + 1) + col) as u32;
    for j in 0..n {
        let (up, dn) = (cb + 2 * j as u32, cb + 2 * j as u32 + 1);
        t6.push([on(j), on(j + 1), up + 2]);
        t6.push([on(j), up + 2, up]);
        t6.push([on(j + 1), on(j), dn]);
        t6.push([on(j + 1), dn, dn + 2]);
    }
    out.push(("crossing sheets", (p6, t6)));
    out.into_iter()
        .map(|(name, (p, t))| (name, Mesh::from_triangles(p, t).unwrap()))
        .collect()
}

#[test]
fn generated_production_defects_get_valid_atlases() {
    let opts = AtlasOptions::default();
    for (name, m) in defects() {
        let topo = Topology::new(&m);
        let a = atlas(&m, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        check(name, &m, &a, &opts);
        // The repair stage ran exactly where the mesh has a defect it repairs.
        let defective = !topo.non_manifold_edges.is_empty() || !topo.orientation_flips.is_empty();
        assert_eq!(a.repair.any(), defective, "{name}: {:?}", a.repair);
        eprintln!("{name}: {:?}", a.repair);
        if name == "flipped patch" {
            // The patch is reversed for flattening, not cut off: no seam, no chart added.
            assert_eq!(a.repair.faces_reoriented, 72, "{name}");
            assert_eq!(a.repair.orientation_seams, 0, "{name}");
            let clean = atlas(
                &Mesh::from_triangles(m.positions.clone(), sheet(12, 0.2).1).unwrap(),
                &opts,
            )
            .unwrap();
            assert_eq!(a.charts.len(), clean.charts.len(), "{name}");
        }
        // `param --cut auto` repairs the same way: a finite UV on every corner.
        let uo = unfold::UnwrapOptions {
            cut: unfold::unwrap::CutMode::Auto,
            method: unfold::unwrap::Method::Lscm,
            ..Default::default()
        };
        let r = unfold::unwrap(&m, &uo, &mut |_| true).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(
            r.repair.non_manifold_edges, a.repair.non_manifold_edges,
            "{name}"
        );
        let corner = r.corner_uv.as_ref().expect("a cut gives corner UVs");
        assert_eq!(corner.len(), m.face_vertices.len());
        for (j, &c) in corner.iter().enumerate() {
            assert_eq!(r.xref[c as usize], m.face_vertices[j], "{name}: corner {j}");
            assert!(r.uv[c as usize].iter().all(|x| x.is_finite()), "{name}");
        }
    }
}

#[test]
fn a_fixed_texel_density_holds_on_every_chart_and_spills_onto_pages() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mesh = io::load(&dir.join("c3d_spot.obj")).unwrap();
    let area3 = Frames::new(&mesh).area;
    for (resolution, tpu) in [(600, 250.0), (0, 400.0)] {
        let mut opts = AtlasOptions::default();
        opts.pack.resolution = resolution;
        opts.pack.texels_per_unit = Some(tpu);
        let a = atlas(&mesh, &opts).unwrap();
        check("spot", &mesh, &a, &opts);
        if resolution == 0 {
            assert_eq!(a.pages, 1, "sized to fit one page");
        } else {
            assert!(a.pages >= 2, "{} pages", a.pages);
        }
        // Texels per unit, chart by chart: its UV area in texels over its 3D area is tpu².
        let side = a.width.max(a.height) as f64;
        let q = tri_uv(&a);
        let mut sum = vec![(0.0, 0.0); a.charts.len()];
        for (t, &c) in a.triangle_chart.iter().enumerate() {
            let [p, r, s] = q[t];
            let uv = 0.5 * ((r[0] - p[0]) * (s[1] - p[1]) - (s[0] - p[0]) * (r[1] - p[1])).abs();
            sum[c as usize].0 += uv * side * side;
            sum[c as usize].1 += area3[t];
        }
        for (c, (texels, a3)) in sum.iter().enumerate() {
            let density = (texels / a3).sqrt();
            assert!(
                (density / tpu - 1.0).abs() < 1e-6,
                "chart {c}: {density} texels per unit"
            );
        }
    }
}

#[test]
fn the_progress_callback_sees_every_stage_and_can_cancel() {
    use std::sync::Mutex;
    use unfold::atlas::{AtlasProgress, Stage, atlas_with};
    let (p, t) = sheet(12, 0.2);
    let m = Mesh::from_triangles(p, t).unwrap();
    let opts = AtlasOptions::default();
    let seen: Mutex<Vec<AtlasProgress>> = Mutex::new(Vec::new());
    let a = atlas_with(&m, &opts, &|p| {
        seen.lock().unwrap().push(*p);
        true
    })
    .unwrap();
    let b = atlas(&m, &opts).unwrap();
    assert_eq!((a.uv, a.triangles), (b.uv, b.triangles));
    let seen = seen.into_inner().unwrap();
    let stages: Vec<Stage> = seen.iter().map(|p| p.stage).collect();
    let first = |s: Stage| stages.iter().position(|&x| x == s).unwrap();
    assert!(first(Stage::Segment) < first(Stage::Parameterize));
    assert!(first(Stage::Parameterize) < first(Stage::Absorb));
    assert!(first(Stage::Absorb) < first(Stage::Pack));
    assert!(
        !stages.contains(&Stage::Repair),
        "a clean mesh is not repaired"
    );
    assert!(
        seen.iter()
            .any(|p| p.stage == Stage::Parameterize && p.done == p.total)
    );
    assert_eq!(
        seen.last().map(|p| (p.stage, p.done, p.total)),
        Some((Stage::Pack, 1, 1))
    );
    // `false` at any report stops the atlas with Cancelled.
    for stop_at in [Stage::Segment, Stage::Parameterize, Stage::Pack] {
        let r = atlas_with(&m, &opts, &|p| p.stage != stop_at);
        assert!(matches!(r, Err(unfold::Error::Cancelled)), "{stop_at:?}");
    }
}

#[test]
fn materials_and_hard_edges_never_share_a_chart() {
    let opts = AtlasOptions::default();
    // A bent sheet whose left and right halves have different materials (OBJ `usemtl`).
    let (p, t) = sheet(12, 0.2);
    let mut obj = String::new();
    for q in &p {
        obj.push_str(&format!("v {} {} {}\n", q[0], q[1], q[2]));
    }
    let mut side = Vec::new();
    for tri in &t {
        let left = tri.iter().all(|&v| p[v as usize][0] <= 0.5);
        side.push(left);
    }
    for (pass, want) in [(0, true), (1, false)] {
        obj.push_str(if pass == 0 {
            "usemtl left\n"
        } else {
            "usemtl right\n"
        });
        for (tri, &l) in t.iter().zip(&side) {
            if l == want {
                obj.push_str(&format!("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1));
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.obj");
    std::fs::write(&path, obj).unwrap();
    let m = io::load(&path).unwrap();
    assert_eq!(m.face_material.len(), m.num_faces());
    let a = atlas(&m, &opts).unwrap();
    check("two materials", &m, &a, &opts);
    assert!(a.repair.material_seams > 0, "{:?}", a.repair);
    let mut chart_mat = std::collections::HashMap::new();
    for (tri, &c) in a.triangle_chart.iter().enumerate() {
        let mat = m.face_material[m.tri_face[tri] as usize];
        assert_eq!(
            *chart_mat.entry(c).or_insert(mat),
            mat,
            "chart {c} holds two materials"
        );
    }
    // A sheet folded by 90° along x = 0.5: with a 45° hard angle no chart crosses the fold.
    let (mut p, t) = sheet(12, 0.0);
    for q in &mut p {
        if q[0] > 0.5 {
            q[2] = q[0] - 0.5;
            q[0] = 0.5;
        }
    }
    let m = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    let hard = AtlasOptions {
        hard_angle: Some(45f64.to_radians()),
        ..opts
    };
    let a = atlas(&m, &hard).unwrap();
    check("folded, hard edges", &m, &a, &hard);
    assert_eq!(a.repair.hard_edge_seams, 12);
    for (tri, &c) in a.triangle_chart.iter().enumerate() {
        let flat = t[tri].iter().all(|&v| p[v as usize][2] == 0.0);
        for (u, &d) in a.triangle_chart.iter().enumerate() {
            if d == c {
                assert_eq!(t[u].iter().all(|&v| p[v as usize][2] == 0.0), flat);
            }
        }
    }
}

#[path = "common/production.rs"]
mod production;

#[test]
fn marching_tetrahedra_and_their_clustering_get_valid_atlases() {
    let opts = AtlasOptions::default();
    let (p, t) = production::metaballs(20, 7);
    let mc = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    let topo = Topology::new(&mc);
    // The extraction is watertight and oriented: closed components, floaters among them.
    assert!(topo.non_manifold_edges.is_empty() && topo.orientation_flips.is_empty());
    assert!(topo.boundary_loops.is_empty());
    assert!(
        topo.components.len() >= 3,
        "{} components",
        topo.components.len()
    );
    let a = atlas(&mc, &opts).unwrap();
    check("marching tetrahedra", &mc, &a, &opts);
    // Clustering at 1.5 grid cells pinches it: non-manifold edges and vertices.
    let (pc, tc) = production::cluster(&p, &t, 1.5 * 2.0 / 20.0);
    let cl = Mesh::from_triangles(pc, tc).unwrap();
    let topo = Topology::new(&cl);
    assert!(
        !topo.non_manifold_edges.is_empty(),
        "clustering made no non-manifold edge"
    );
    let a = atlas(&cl, &opts).unwrap();
    check("clustered", &cl, &a, &opts);
    assert!(a.repair.non_manifold_edges > 0);
    eprintln!(
        "marching tetrahedra: {} triangles; clustered: {} triangles, {:?}",
        mc.num_triangles(),
        cl.num_triangles(),
        a.repair
    );
}

#[test]
fn gyroid_decimated_and_patched_meshes_get_valid_atlases() {
    let opts = AtlasOptions::default();
    // A gyroid sheet of 2 periods in a ball: closed, of high genus (χ = 2 − 2g per component).
    let (p, t) = production::gyroid(24, 2.0, 0.3);
    let g = Mesh::from_triangles(p, t).unwrap();
    let topo = Topology::new(&g);
    assert!(topo.non_manifold_edges.is_empty() && topo.boundary_loops.is_empty());
    let chi =
        g.num_vertices() as i64 - (3 * g.num_triangles() / 2) as i64 + g.num_triangles() as i64;
    let genus = (2 * topo.components.len() as i64 - chi) / 2;
    assert!(genus >= 10, "genus {genus}");
    let a = atlas(&g, &opts).unwrap();
    check("gyroid", &g, &a, &opts);
    // Quadric decimation of the metaballs to a fifth: fewer faces, the same surface.
    let (p, t) = production::metaballs(24, 7);
    let (pd, td) = production::decimate(&p, &t, t.len() / 5);
    assert!(
        td.len() <= t.len() / 5 + 2 && td.len() > t.len() / 6,
        "{} of {}",
        td.len(),
        t.len()
    );
    let d = Mesh::from_triangles(pd, td).unwrap();
    let area = |m: &Mesh| Frames::new(m).total_area();
    let full = Mesh::from_triangles(p.clone(), t.clone()).unwrap();
    assert!(
        (area(&d) / area(&full) - 1.0).abs() < 0.05,
        "area {} vs {}",
        area(&d),
        area(&full)
    );
    let a = atlas(&d, &opts).unwrap();
    check("decimated", &d, &a, &opts);
    // Double-sided patches on shared and on separate vertices, and flipped ones.
    let (pp, tp) = production::with_patches(&p, &t, 6, 40);
    let m = Mesh::from_triangles(pp, tp).unwrap();
    let a = atlas(&m, &opts).unwrap();
    check("patched", &m, &a, &opts);
    assert!(a.repair.duplicate_triangles >= 80, "{:?}", a.repair);
    assert!(a.repair.faces_reoriented >= 80, "{:?}", a.repair);
    eprintln!(
        "gyroid: {} triangles, genus {genus}, {} charts; decimated {}; patched {:?}",
        g.num_triangles(),
        a.charts.len(),
        d.num_triangles(),
        a.repair
    );
}

/// xatlas's `maxChartArea` and `maxBoundaryLength`: on a unit sheet of 24 × 24 squares, every
/// chart's 3D area (or its boundary's 3D length: the edges between UV vertices that only one
/// of its triangles has, seams included) is within the bound, the atlas stays valid, and a
/// bound gives more charts than none.
#[test]
fn chart_area_and_boundary_length_bounds_hold_on_every_chart() {
    let (p, t) = sheet(24, 0.0);
    let mesh = Mesh::from_triangles(p, t).expect("sheet");
    let frames = Frames::new(&mesh);
    let free = atlas(&mesh, &AtlasOptions::default()).expect("atlas");
    for (area, length) in [(Some(0.2), None), (None, Some(1.5))] {
        let opts = AtlasOptions {
            max_chart_area: area,
            max_boundary_length: length,
            ..Default::default()
        };
        let a = atlas(&mesh, &opts).expect("atlas");
        check("sheet", &mesh, &a, &opts);
        assert!(
            a.charts.len() > free.charts.len().max(3),
            "{} charts",
            a.charts.len()
        );
        for c in 0..a.charts.len() as u32 {
            let tris: Vec<usize> = (0..mesh.num_triangles())
                .filter(|&t| a.triangle_chart[t] == c)
                .collect();
            let chart_area: f64 = tris.iter().map(|&t| frames.area[t]).sum();
            let mut edges = std::collections::HashMap::<(u32, u32), u32>::new();
            for &t in &tris {
                let v = a.triangles[t];
                for k in 0..3 {
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    *edges.entry((a.min(b), a.max(b))).or_default() += 1;
                }
            }
            let at = |v: u32| mesh.positions[a.xref[v as usize] as usize];
            let boundary: f64 = edges
                .iter()
                .filter(|e| *e.1 == 1)
                .map(|((u, v), _)| {
                    let (p, q) = (at(*u), at(*v));
                    ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
                })
                .sum();
            if let Some(m) = area {
                assert!(chart_area <= m + 1e-12, "chart {c}: area {chart_area}");
            }
            if let Some(m) = length {
                assert!(boundary <= m + 1e-12, "chart {c}: boundary {boundary}");
            }
        }
    }
}
