//! The `unfold` binary end to end.

mod common;

use assert_cmd::Command;
use std::path::Path;

fn unfold() -> Command {
    Command::cargo_bin("unfold").unwrap()
}

const SQUARE: &str = "# a unit square, two triangles and a quad\n\
o sq\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nvn 0 0 1\n\
g left\nusemtl red\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\ng right\nf 2//1 5//1 6//1 3//1\n";

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn param_streams_the_input_and_adds_uvs() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let out = d.path().join("out.obj");
    let report = d.path().join("r.json");
    unfold()
        .args(["param"])
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args([
            "--method",
            "arap",
            "--iterations",
            "5",
            "--quiet",
            "--report",
        ])
        .arg(&report)
        .assert()
        .success();
    let text = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Everything but vt and f lines is copied verbatim, in order.
    let keep = |l: &str| !l.starts_with("vt ") && !l.starts_with("f ");
    let a: Vec<&str> = lines.iter().copied().filter(|l| keep(l)).collect();
    let b: Vec<&str> = SQUARE.lines().filter(|l| keep(l)).collect();
    assert_eq!(a, b);
    assert_eq!(lines.iter().filter(|l| l.starts_with("vt ")).count(), 6);
    assert!(lines.contains(&"f 2/2/1 5/5/1 6/6/1 3/3/1"), "{text}");
    assert!(lines.contains(&"f 1/1/1 2/2/1 3/3/1"), "{text}");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["method"], "arap");
    assert!(r["timings"]["solve"].as_f64().unwrap() >= 0.0);
    assert!(r["metrics"]["flipped"].as_u64().unwrap() == 0);
    // A planar square: ARAP energy at rounding level.
    assert!(r["metrics"]["arap"].as_f64().unwrap() < 1e-20);
    assert!(!r["energies"].as_array().unwrap().is_empty());
    // metrics reads the UVs back.
    let m = unfold()
        .arg("metrics")
        .arg(&out)
        .arg("--json")
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&m.get_output().stdout).unwrap();
    assert_eq!(v["flipped"], 0);
    assert_eq!(v["triangles"], 4);
}

#[test]
fn bad_input_fails_with_one_line_and_no_output() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n");
    let out = d.path().join("out.obj");
    let a = unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.obj:4"), "{err}");
    assert!(err.contains("out of range"), "{err}");
    assert!(!out.exists());
    // Nothing half-written left in the directory.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
}

#[test]
fn a_failed_run_keeps_the_previous_output() {
    let d = tempfile::tempdir().unwrap();
    let closed = write(
        d.path(),
        "tet.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n",
    );
    let out = write(d.path(), "out.obj", "previous\n");
    let a = unfold()
        .arg("param")
        .arg(&closed)
        .arg("-o")
        .arg(&out)
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("closed") && err.contains("cut"), "{err}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous\n");
}

#[test]
fn tutte_refuses_several_boundary_loops_and_names_the_cut() {
    // An annulus: a square with a square hole.
    let d = tempfile::tempdir().unwrap();
    let mut s = String::new();
    for (x, y) in [
        (0, 0),
        (3, 0),
        (3, 3),
        (0, 3),
        (1, 1),
        (2, 1),
        (2, 2),
        (1, 2),
    ] {
        s += &format!("v {x} {y} 0\n");
    }
    s += "f 1 2 6\nf 1 6 5\nf 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n";
    let input = write(d.path(), "ring.obj", &s);
    let out = d.path().join("o.obj");
    let a = unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--method", "tutte-mvc"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        err.contains("2 boundary loops") && err.contains("cut"),
        "{err}"
    );
    // LSCM and ARAP take holes as they are.
    unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--method", "lscm", "-q"])
        .assert()
        .success();
}

#[test]
fn info_reports_topology() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let a = unfold()
        .arg("info")
        .arg(&input)
        .arg("--json")
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(v["vertices"], 6);
    assert_eq!(v["faces"], 3);
    assert_eq!(v["triangles"], 4);
    assert_eq!(v["polygons_triangulated"], 1);
    assert_eq!(v["boundary_loops"].as_array().unwrap().len(), 1);
    assert_eq!(v["euler_characteristic"], 1);
    assert_eq!(v["valid"], true);
    assert_eq!(v["sliver_triangles"], 0);
    unfold().arg("info").arg(&input).assert().success();
    // Defects counted: a triangle twice (reversed), a cap (angles of 0.03° and 179.9°), a face
    // repeating a vertex, and the three edges those make non-manifold (1–2, 2–3, 2–4).
    let bad = write(
        d.path(),
        "bad.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 2 0.001 0\nf 1 2 3\nf 1 3 2\nf 1 2 5\nf 2 2 4\nf 2 3 4\n",
    );
    let a = unfold()
        .arg("info")
        .arg(&bad)
        .arg("--json")
        .assert()
        .success();
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).unwrap();
    assert_eq!(v["duplicate_triangles"], 1, "{v}");
    assert_eq!(v["faces_with_repeated_vertex"], 1, "{v}");
    assert_eq!(v["zero_area_triangles"], 1, "{v}");
    assert_eq!(v["sliver_triangles"], 1, "{v}");
    assert_eq!(v["non_manifold_edges"], 3, "{v}");
}

#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let mesh = dir.join("bff_spothead.obj");
    let mut outs = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = d.path().join(format!("o{threads}.obj"));
        unfold()
            .env("RAYON_NUM_THREADS", threads)
            .arg("param")
            .arg(&mesh)
            .arg("-o")
            .arg(&out)
            .args(["--iterations", "20", "--tol", "0", "-q"])
            .assert()
            .success();
        outs.push(std::fs::read(&out).unwrap());
    }
    assert!(
        outs[0] == outs[1] && outs[1] == outs[2],
        "outputs differ between thread counts"
    );
    // The atlas too: parallel segmentation results, split halves, speculative unwraps,
    // absorption and the packer's parallel turns (c3d_spot has splits and absorbed charts).
    let mesh = dir.join("c3d_spot.obj");
    let mut outs = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = d.path().join(format!("a{threads}.obj"));
        unfold()
            .env("RAYON_NUM_THREADS", threads)
            .arg("atlas")
            .arg(&mesh)
            .arg("-o")
            .arg(&out)
            .arg("-q")
            .assert()
            .success();
        outs.push(std::fs::read(&out).unwrap());
    }
    assert!(
        outs[0] == outs[1] && outs[1] == outs[2],
        "atlas outputs differ between thread counts"
    );
}

#[test]
fn the_input_is_replaced_only_with_in_place() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let a = unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&input)
        .args(["--method", "lscm", "-q"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        err.contains("refusing to overwrite") && err.contains("--in-place"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&input).unwrap(), SQUARE);
    unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&input)
        .args(["--method", "lscm", "-q", "--in-place"])
        .assert()
        .success();
    let text = std::fs::read_to_string(&input).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("vt ")).count(), 6);
    assert!(
        text.contains("usemtl red") && text.contains("f 2/2/1 5/5/1 6/6/1 3/3/1"),
        "{text}"
    );
    // No temporary file is left beside it.
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn lscm_pins_are_honoured() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let out = d.path().join("o.obj");
    let report = d.path().join("r.json");
    unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--method", "lscm", "--pins", "0,4", "-q", "--report"])
        .arg(&report)
        .assert()
        .success();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["components"][0]["pins"], serde_json::json!([0, 4]));
    let text = std::fs::read_to_string(&out).unwrap();
    let vts: Vec<&str> = text.lines().filter(|l| l.starts_with("vt ")).collect();
    assert_eq!(vts[0], "vt 0 0");
    assert_eq!(vts[4], "vt 2 0");
    unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--method", "lscm", "--pins", "0,x"])
        .assert()
        .failure();
}

#[test]
fn demo_runs_without_arguments() {
    let d = tempfile::tempdir().unwrap();
    let a = unfold().current_dir(d.path()).assert().success();
    let s = String::from_utf8_lossy(&a.get_output().stdout).to_string();
    assert!(
        s.contains("bff_spothead") && s.contains("flipped") && s.contains("energy"),
        "{s}"
    );
    assert!(d.path().join("unfold-demo.obj").is_file());
    // The preview beside it, and the output says where: a PNG (its signature) of the default
    // preview size.
    let png = std::fs::read(d.path().join("unfold-demo.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(s.contains("unfold-demo.png"), "{s}");
}

#[cfg(not(feature = "gpu"))]
#[test]
fn without_the_gpu_feature_backend_gpu_is_a_clear_error() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let out = d.path().join("o.obj");
    let a = unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(&out)
        .args(["--backend", "gpu"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("without the `gpu` feature"), "{err}");
    assert!(!out.exists());
    // The CPU reference runs as in the full build: `auto` and `cpu` both unwrap.
    for backend in ["auto", "cpu"] {
        unfold()
            .arg("param")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--backend", backend, "-q"])
            .assert()
            .success();
        assert!(std::fs::read_to_string(&out).unwrap().contains("\nvt "));
    }
    let a = unfold().arg("compare").arg(&input).assert().failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("without the `gpu` feature"), "{err}");
}

#[cfg(feature = "gpu")]
#[test]
fn compare_certifies_the_gpu_and_backend_gpu_runs() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let mesh = dir.join("gc_cat_head.obj");
    let probe = unfold()
        .arg("compare")
        .arg(&mesh)
        .args(["--iterations", "10", "--json"])
        .output()
        .unwrap();
    if !probe.status.success() && String::from_utf8_lossy(&probe.stderr).contains("no GPU adapter")
    {
        assert!(
            std::env::var("UNFOLD_REQUIRE_GPU").as_deref() != Ok("1"),
            "UNFOLD_REQUIRE_GPU=1 but no adapter"
        );
        eprintln!("skipping: no GPU adapter");
        return;
    }
    assert!(
        probe.status.success(),
        "{}",
        String::from_utf8_lossy(&probe.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&probe.stdout).unwrap();
    assert_eq!(v["pass"], true);
    assert_eq!(v["energy_gpu"].as_array().unwrap().len(), 11);
    assert!(v["uv_deviation"].as_f64().unwrap() < 1e-3);
    assert!(v["cpu_f32_start_deviation"].as_f64().unwrap() < 1e-3);
    assert_eq!(v["gpu_splits"]["triangle_ranges"], 1);
    // Bytes a CG iteration moves, by kernel, add up to the total.
    let by_kernel = v["bytes_per_kernel"].as_array().unwrap();
    let sum: u64 = by_kernel.iter().map(|k| k["bytes"].as_u64().unwrap()).sum();
    assert_eq!(sum, v["bytes_per_cg_iteration"].as_u64().unwrap());
    // One CSR range: the SpMV runs fused with its dot product.
    assert_eq!(by_kernel[0]["kernel"], "spmv_dot_pap");
    // A binding limit below the per-triangle arrays (248 triangles × 24 bytes) but above the
    // vertex vectors splits the dispatches and gives the same energies, bit for bit.
    let split = unfold()
        .env("UNFOLD_GPU_MAX_BINDING", "4096")
        .arg("compare")
        .arg(&mesh)
        .args(["--iterations", "10", "--json"])
        .output()
        .unwrap();
    assert!(
        split.status.success(),
        "{}",
        String::from_utf8_lossy(&split.stderr)
    );
    let w: serde_json::Value = serde_json::from_slice(&split.stdout).unwrap();
    assert!(
        w["gpu_splits"]["triangle_ranges"].as_u64().unwrap() >= 2,
        "{}",
        w["gpu_splits"]
    );
    assert_eq!(w["energy_gpu"], v["energy_gpu"]);
    // --backend gpu runs ARAP on the GPU and names the adapter.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.obj");
    let report = d.path().join("r.json");
    let a = unfold()
        .arg("param")
        .arg(&mesh)
        .arg("-o")
        .arg(&out)
        .arg("--report")
        .arg(&report)
        .args(["--backend", "gpu", "--iterations", "10", "--tol", "0"])
        .assert()
        .success();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("unfold: backend: gpu ("), "{err}");
    // Each global step's counters are in the report, and scripts/gpu-cost.py projects the
    // same time from compare's counters as compare's own `projected` field.
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let steps = r["components"][0]["global_steps"].as_array().unwrap();
    assert_eq!(steps.len(), 10);
    // Each step's bytes are its CG iterations times the bytes a CG iteration's kernels move.
    let per: u64 = r["components"][0]["bytes_per_kernel"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k["bytes"].as_u64().unwrap())
        .sum();
    for s in steps {
        let c = &s["counters"];
        assert_eq!(
            c["bytes"].as_u64().unwrap(),
            c["cg_iterations"].as_u64().unwrap() * per,
            "{c}"
        );
    }
    assert!(
        steps
            .iter()
            .all(|s| s["counters"]["dispatches"].as_u64() > Some(0))
    );
    let cmp_json = d.path().join("compare.json");
    std::fs::write(&cmp_json, &probe.stdout).unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/gpu-cost.py");
    match std::process::Command::new("python3")
        .args([script, "--json"])
        .arg(&cmp_json)
        .output()
    {
        Ok(o) => {
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let p: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            let (a, b) = (
                p["total"]["seconds"].as_f64().unwrap(),
                v["projected"]["seconds"].as_f64().unwrap(),
            );
            assert!(b > 0.0 && (a - b).abs() <= 1e-12 * b, "{a} against {b}");
            let o = std::process::Command::new("python3")
                .args([script, "--json"])
                .arg(&report)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        Err(e) => eprintln!("skipping gpu-cost.py: no python3 ({e})"),
    }
    // `unfold probe` measures the cost model's figures; scripts/h100-table.py turns a probe
    // and compare reports into the device run's table.
    let pj = unfold()
        .args(["probe", "--json", "--mib", "1"])
        .output()
        .unwrap();
    assert!(
        pj.status.success(),
        "{}",
        String::from_utf8_lossy(&pj.stderr)
    );
    let pv: serde_json::Value = serde_json::from_slice(&pj.stdout).unwrap();
    for k in ["dispatch_s", "empty_dispatch_s", "bytes_per_s"] {
        assert!(pv["probe"][k].as_f64().unwrap() > 0.0, "{pv}");
    }
    let probe_json = d.path().join("probe.json");
    std::fs::write(&probe_json, &pj.stdout).unwrap();
    let named = d.path().join("gc_cat_head.x0.multigrid.json");
    std::fs::write(&named, &probe.stdout).unwrap();
    let table = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/h100-table.py");
    if let Ok(o) = std::process::Command::new("python3")
        .arg(table)
        .arg(&probe_json)
        .arg(&named)
        .output()
    {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let t = String::from_utf8_lossy(&o.stdout);
        assert!(t.contains("| gc_cat_head.x0 | 248 | multigrid |"), "{t}");
        assert!(t.contains("dependent dispatch"), "{t}");
    }
    // --backend cpu names the CPU.
    let a = unfold()
        .arg("param")
        .arg(&mesh)
        .arg("-o")
        .arg(&out)
        .args(["--backend", "cpu", "--iterations", "10"])
        .assert()
        .success();
    assert!(String::from_utf8_lossy(&a.get_output().stderr).contains("unfold: backend: cpu"));
}

#[test]
fn cut_auto_unwraps_closed_and_higher_genus_meshes() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    // Without a cut a closed mesh is refused, and the message names the option.
    let a = unfold()
        .arg("param")
        .arg(dir.join("c3d_spot.obj"))
        .arg("-o")
        .arg(d.path().join("no.obj"))
        .args(["--method", "lscm"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("--cut auto"), "{err}");
    assert!(!d.path().join("no.obj").exists());
    // Closed genus 0, genus 1, and 27 holes.
    for name in ["c3d_spot.obj", "os_torus.obj", "os_plane_holes.obj"] {
        let out = d.path().join(name);
        let rep = d.path().join(format!("{name}.json"));
        unfold()
            .arg("param")
            .arg(dir.join(name))
            .arg("-o")
            .arg(&out)
            .args([
                "--method",
                "lscm",
                "--cut",
                "auto",
                "--backend",
                "cpu",
                "--quiet",
            ])
            .arg("--report")
            .arg(&rep)
            .assert()
            .success();
        // Read back: per-corner UVs whose mesh is one disk, no flipped triangle, every face.
        let back = unfold::mesh::io::load(&out).unwrap();
        let uvm = unfold::mesh::io::load_uv_mesh(&back).unwrap();
        let input = unfold::mesh::io::load(&dir.join(name)).unwrap();
        assert_eq!(uvm.mesh.num_triangles(), input.num_triangles(), "{name}");
        let topo = unfold::mesh::Topology::new(&uvm.mesh);
        assert_eq!(topo.components.len(), 1, "{name}");
        assert_eq!(topo.boundary_loops.len(), 1, "{name}");
        assert_eq!(topo.euler(), 1, "{name}");
        let frames = unfold::geometry::Frames::new(&uvm.mesh);
        let m = unfold::distortion::metrics(&uvm.mesh, &topo, &frames, &uvm.uv);
        assert_eq!(m.flipped, 0, "{name}");
        // The report's xref maps every UV vertex to an input vertex, the first copies to
        // themselves.
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
        let xref: Vec<u64> = r["xref"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let nv = input.num_vertices();
        assert!(xref.len() > nv, "{name}: seams add UV vertices");
        assert!(xref[..nv].iter().enumerate().all(|(i, &v)| v == i as u64));
        assert!(xref.iter().all(|&v| (v as usize) < nv));
    }
}

#[test]
fn atlas_writes_per_corner_uvs_an_xref_and_a_report_that_metrics_agrees_with() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("fox.obj");
    let rep = d.path().join("fox.json");
    unfold()
        .arg("atlas")
        .arg(dir.join("gc_fox.obj"))
        .arg("-o")
        .arg(&out)
        .args(["--resolution", "512", "--padding", "3", "--quiet"])
        .arg("--report")
        .arg(&rep)
        .assert()
        .success();
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let vts: Vec<[f64; 2]> = text
        .lines()
        .filter_map(|l| l.strip_prefix("vt "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1]]
        })
        .collect();
    let xref = r["xref"].as_array().unwrap();
    assert_eq!(xref.len(), vts.len(), "one xref entry per vt line");
    // Every face's corners: `v/vt` with the vt's xref equal to v.
    let mut faces = 0;
    for l in text.lines().filter_map(|l| l.strip_prefix("f ")) {
        faces += 1;
        for c in l.split_whitespace() {
            let mut it = c.split('/');
            let v: usize = it.next().unwrap().parse().unwrap();
            let t: usize = it.next().unwrap().parse().unwrap();
            assert_eq!(xref[t - 1].as_u64().unwrap() as usize, v - 1, "corner {c}");
            let p = vts[t - 1];
            assert!((0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1]));
        }
    }
    assert_eq!(faces, 622);
    let q = &r["quality"];
    assert_eq!(q["flipped"], 0);
    assert_eq!(q["overlaps"], 0);
    assert_eq!(q["close_charts"], 0);
    // `unfold metrics --atlas` on the written file finds the same charts and no fault, with
    // the padding (3 of 512 texels, a hair less for rounding) as the distance.
    let m = unfold()
        .args([
            "metrics",
            "--atlas",
            "--json",
            "--min-distance",
            "0.0058593",
        ])
        .arg(&out)
        .assert()
        .success();
    let mq: serde_json::Value = serde_json::from_slice(&m.get_output().stdout).unwrap();
    assert_eq!(mq["charts"], q["charts"]);
    assert_eq!(
        r["charts"].as_array().unwrap().len() as u64,
        q["charts"].as_u64().unwrap()
    );
    assert_eq!(mq["overlaps"], 0);
    assert_eq!(mq["close_charts"], 0);
    assert_eq!(mq["flipped"], 0);
    // A non-manifold edge is repaired, and the report says so.
    let bad = write(
        d.path(),
        "nm.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    );
    let rep = d.path().join("nm.json");
    unfold()
        .arg("atlas")
        .arg(&bad)
        .arg("-o")
        .arg(d.path().join("nm-out.obj"))
        .arg("--report")
        .arg(&rep)
        .assert()
        .success();
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(r["repair"]["non_manifold_edges"], 1);
    assert_eq!(r["repair"]["unpaired_faces"], 1);
    assert_eq!(r["quality"]["flipped"], 0);
    assert_eq!(r["quality"]["overlaps"], 0);
}

#[test]
fn slim_abf_linear_abf_and_scp_run_from_the_command_line() {
    // The bundled demo mesh (Spot's head, a disk): no dependence on ../shared.
    let d = tempfile::tempdir().unwrap();
    let input = d.path().join("spot.obj");
    std::fs::write(&input, unfold::cli::DEMO_MESH).unwrap();
    for method in ["slim", "abf", "linear-abf", "scp"] {
        let out = d.path().join(format!("{method}.obj"));
        let report = d.path().join(format!("{method}.json"));
        let a = unfold()
            .arg("param")
            .arg(&input)
            .arg("-o")
            .arg(&out)
            .args(["--method", method, "--iterations", "10", "--report"])
            .arg(&report)
            .assert()
            .success();
        let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
        assert!(err.contains(&format!("unfold: {method} on")), "{err}");
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        assert_eq!(r["method"], method);
        assert_eq!(r["metrics"]["flipped"], 0, "{method}");
        let c = &r["components"][0];
        match method {
            "slim" => {
                assert!(err.contains("SLIM runs on the CPU"), "{err}");
                assert_eq!(c["iterations"], 10);
                assert_eq!(c["start_weights"], "cotan");
                // The energies never rise, and the last is the metric's symmetric Dirichlet.
                let e: Vec<f64> = c["energies"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert!(e.windows(2).all(|w| w[1] <= w[0]), "{e:?}");
                let sd = r["metrics"]["symmetric_dirichlet"].as_f64().unwrap();
                assert!((sd - e[e.len() - 1]).abs() <= 1e-9 * sd, "{sd} vs {e:?}");
            }
            "abf" => assert!(c["constraint_residual"].as_f64().unwrap() <= 1e-8),
            "scp" => assert!(c["eigen_residual"].as_f64().unwrap() <= 1e-8),
            _ => assert!(c["constraint_residual"].as_f64().is_some()),
        }
    }
    // SLIM has no GPU path: asking for one is a clear error, not a silent CPU run.
    let a = unfold()
        .arg("param")
        .arg(&input)
        .arg("-o")
        .arg(d.path().join("g.obj"))
        .args(["--method", "slim", "--backend", "gpu"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(err.contains("SLIM runs on the CPU only"), "{err}");
    assert!(!d.path().join("g.obj").exists());
}

#[test]
fn an_atlas_written_as_ply_reads_back_with_the_same_quality() {
    let d = tempfile::tempdir().unwrap();
    let input = write(d.path(), "sq.obj", SQUARE);
    let (ply, obj) = (d.path().join("a.ply"), d.path().join("a.obj"));
    for out in [&ply, &obj] {
        unfold()
            .arg("atlas")
            .arg(&input)
            .arg("-o")
            .arg(out)
            .args(["-q", "--resolution", "64"])
            .assert()
            .success();
    }
    let quality = |p: &Path| -> serde_json::Value {
        let o = unfold()
            .args(["metrics", "--atlas", "--json"])
            .arg(p)
            .assert()
            .success();
        serde_json::from_slice(&o.get_output().stdout).unwrap()
    };
    let (a, b) = (quality(&ply), quality(&obj));
    assert_eq!(a["charts"], b["charts"]);
    assert_eq!(a["flipped"], 0);
    let (ea, eb) = (
        a["efficiency"].as_f64().unwrap(),
        b["efficiency"].as_f64().unwrap(),
    );
    // OBJ prints the shortest round-trip decimal, PLY stores doubles: the same UVs.
    assert!((ea - eb).abs() < 1e-12 && ea > 0.3, "{ea} {eb}");
}

/// `--method orbifold` writes a seamless OBJ: `unfold metrics` finds the cones with the
/// orbifold's angles, no flips and a seam mismatch at the OBJ's printed precision; the report
/// names the cones (here given) and each seam's rotation.
#[test]
fn orbifold_writes_a_seamless_obj() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("spot.obj");
    let report = d.path().join("r.json");
    unfold()
        .arg("param")
        .arg(dir.join("c3d_spot.obj"))
        .arg("-o")
        .arg(&out)
        .args([
            "--method",
            "orbifold",
            "--orbifold",
            "632",
            "--cones",
            "2471,2202,1091",
            "-q",
            "--report",
        ])
        .arg(&report)
        .assert()
        .success();
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let o = &r["components"][0]["orbifold"];
    assert_eq!(o["orbifold"], "632");
    let cones: Vec<u64> = o["cones"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["vertex"].as_u64().unwrap())
        .collect();
    assert_eq!(cones, [2471, 2202, 1091]);
    let rot: Vec<f64> = o["seams"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["rotation"].as_f64().unwrap())
        .collect();
    let pi = std::f64::consts::PI;
    assert!(
        (rot[0] - pi).abs() < 1e-12 && (rot[1] + pi / 3.0).abs() < 1e-12,
        "{rot:?}"
    );
    let m = unfold()
        .arg("metrics")
        .arg(&out)
        .arg("--json")
        .assert()
        .success();
    let m: serde_json::Value = serde_json::from_slice(&m.get_output().stdout).unwrap();
    assert_eq!(m["flipped"], 0);
    assert!(
        m["seams"]["max_mismatch"].as_f64().unwrap() <= 1e-8,
        "{}",
        m["seams"]
    );
    let mut angles: Vec<f64> = m["seams"]["cones"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c[1].as_f64().unwrap())
        .collect();
    angles.sort_by(f64::total_cmp);
    for (a, w) in angles.iter().zip([pi / 3.0, 2.0 * pi / 3.0, pi]) {
        assert!((a - w).abs() < 1e-9, "{angles:?}");
    }
    // A disk is refused, naming why.
    let e = unfold()
        .arg("param")
        .arg(dir.join("bff_face.obj"))
        .arg("-o")
        .arg(d.path().join("f.obj"))
        .args(["--method", "orbifold", "-q"])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&e.get_output().stderr).to_string();
    assert!(err.contains("closed genus-0"), "{err}");
}

/// BFF's disk targets from the command line: a polygon corner off the boundary is refused
/// naming the input vertex; a circle on a maze crowds beyond f64 and is handed to LSCM, which
/// the report's fallback says.
#[test]
fn bff_targets_refuse_or_fall_back_with_the_reason() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let d = tempfile::tempdir().unwrap();
    let face = dir.join("bff_face.obj");
    let a = unfold()
        .arg("param")
        .arg(&face)
        .arg("-o")
        .arg(d.path().join("p.obj"))
        .args([
            "--method",
            "bff",
            "--bff-boundary",
            "polygon",
            "--corners",
            "0,1,2",
        ])
        .assert()
        .failure();
    let err = String::from_utf8_lossy(&a.get_output().stderr).to_string();
    assert!(
        err.contains("BFF polygon corner 0 is not a boundary vertex"),
        "{err}"
    );
    let report = d.path().join("r.json");
    unfold()
        .arg("param")
        .arg(dir.join("bff_maze.obj"))
        .arg("-o")
        .arg(d.path().join("m.obj"))
        .args([
            "--method",
            "bff",
            "--bff-boundary",
            "circle",
            "-q",
            "--report",
        ])
        .arg(&report)
        .assert()
        .success();
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let f = &r["components"][0]["fallback"];
    assert_eq!(f["method"], "lscm", "{r}");
    assert!(
        f["reason"].as_str().unwrap().contains("collapse or flip"),
        "{f}"
    );
}
