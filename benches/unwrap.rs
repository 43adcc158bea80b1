//! CPU benchmark of the core methods on every disk mesh of `../shared/meshes`, against
//! libigl's Python binding run in the same process tree (`benches/libigl_ref.py`).
//!
//! `cargo bench --bench unwrap [-- MESH_SUBSTRING ...]`; env `UNFOLD_BENCH_THREADS` (default 1,
//! libigl's binding is single-threaded), `UNFOLD_BENCH_REPEAT` (default 3, best of),
//! `UNFOLD_BENCH_NO_LIBIGL=1` to skip the comparison. Prints a markdown table for BENCHMARKS.md
//! and writes `target/bench-unwrap.json`. Under `cargo test` (no `--bench`) it only smoke-tests
//! the smallest disk, without libigl.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;
use unfold::methods::Iterative;

use unfold::align::{Fit, align, bbox_diagonal};
use unfold::distortion::metrics;
use unfold::geometry::Frames;
use unfold::methods::Prepared;
use unfold::methods::arap::{Arap, ArapOptions};
use unfold::methods::lscm::lscm;
use unfold::methods::tutte::{Boundary, TutteWeights, tutte};
use unfold::solve::Cholesky;

fn best<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeat {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (best, out.unwrap())
}

fn disk_meshes(dir: &Path) -> Vec<(PathBuf, usize)> {
    let text = std::fs::read_to_string(dir.join("MANIFEST.md")).expect("MANIFEST.md");
    let mut v = Vec::new();
    for line in text.lines() {
        let c: Vec<&str> = line.split('|').map(|s| s.trim()).collect();
        if c.len() > 5 && c[1].ends_with(".obj") && c[2] == "A" {
            v.push((dir.join(c[1]), c[4].parse().unwrap_or(0)));
        }
    }
    v
}

/// Max distance after the best similarity from `a` onto `b`, over b's bounding-box diagonal.
fn similarity_deviation(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    align(a, b, Fit::Similarity).max_deviation / bbox_diagonal(b)
}

fn read_uv(path: &Path) -> Option<Vec<[f64; 2]>> {
    let t = std::fs::read_to_string(path).ok()?;
    t.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let mut it = l.split_whitespace().map(|x| x.parse::<f64>());
            Some([it.next()?.ok()?, it.next()?.ok()?])
        })
        .collect()
}

fn main() {
    // `cargo bench` passes --bench; under `cargo test` this is a smoke run on the smallest disk.
    let bench = std::env::args().any(|a| a == "--bench");
    let mut args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if !bench {
        args = vec!["gc_cat_head".into()];
    }
    let threads: usize = std::env::var("UNFOLD_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let repeat: usize = if bench {
        std::env::var("UNFOLD_BENCH_REPEAT")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(3)
    } else {
        1
    };
    let with_igl = bench && std::env::var("UNFOLD_BENCH_NO_LIBIGL").as_deref() != Ok("1");
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .ok();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("../shared/meshes");
    if !dir.is_dir() {
        eprintln!("bench: {} not found", dir.display());
        std::process::exit(
            if std::env::var("UNFOLD_REQUIRE_SHARED").as_deref() == Ok("1") {
                1
            } else {
                0
            },
        );
    }
    let uvdir = root.join("target/bench-uv");
    std::fs::create_dir_all(&uvdir).ok();
    println!(
        "threads: ours {threads} (rayon), libigl: its Python binding (single-threaded); best of {repeat}"
    );
    println!();
    println!(
        "| mesh | faces | factor ms | 1 it ms | 100 it s | setup+100 it s | libigl s | ratio | E ours | E libigl | dE % | flips ours/igl | E from LSCM | LSCM ms | LSCM dev | Ec (ours-igl)/igl |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut all = Vec::new();
    for (path, faces) in disk_meshes(&dir) {
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        if !args.is_empty() && !args.iter().any(|a| name.contains(a.as_str())) {
            continue;
        }
        let mesh = unfold::mesh::io::load(&path).expect("load");
        let p = Prepared::new(mesh.clone());
        let frames = Frames::new(&mesh);
        let opts = ArapOptions {
            iterations: 100,
            tol: 0.0,
            fixed_vertex: None,
            ..Default::default()
        };
        // Factorisation of the ARAP Laplacian alone (assembly + symbolic + numeric).
        let (t_factor, _) = best(repeat, || {
            let start = vec![[0.0; 2]; p.mesh.num_vertices()];
            unfold::backend::CpuArap::new(&p, &start, p.topo.boundary_loops[0][0]).unwrap()
        });
        let _ = Cholesky::n;
        // libigl's start: cotan harmonic on the unit circle, then 100 iterations, timed as
        // setup (start map + factorisation) + iterations.
        let (t_total, (uv, t_iter1, t_iters)) = best(repeat, || {
            let start = tutte(&p, TutteWeights::Cotan, Boundary::Circle).unwrap();
            let mut a = Arap::new(&p, &start, opts).unwrap();
            let t1 = Instant::now();
            a.step().unwrap();
            let it1 = t1.elapsed().as_secs_f64();
            a.solve(99, |_, _| true).unwrap();
            let its = t1.elapsed().as_secs_f64();
            (a.uv().unwrap(), it1, its)
        });
        let m = metrics(&p.mesh, &p.topo, &frames, &uv);
        // Default start: LSCM.
        let lscm_start = lscm(&p, None).unwrap();
        let mut a = Arap::new(&p, &lscm_start.uv, opts).unwrap();
        a.solve(100, |_, _| true).unwrap();
        let m_lscm = metrics(&p.mesh, &p.topo, &frames, &a.uv().unwrap());
        let (t_lscm, _) = best(repeat, || lscm(&p, None).unwrap());

        let mut row = serde_json::json!({
            "mesh": name, "faces": faces, "threads": threads,
            "factor_s": t_factor, "iter1_s": t_iter1, "iters100_s": t_iters, "total_s": t_total,
            "arap_energy": m.arap_energy, "arap_flipped": m.flipped,
            "arap_from_lscm_energy": m_lscm.arap_energy, "arap_from_lscm_flipped": m_lscm.flipped,
            "lscm_s": t_lscm,
        });
        let mut igl_cols = (
            "-".to_string(),
            "-".to_string(),
            "-".to_string(),
            "-".to_string(),
            "-".to_string(),
            "-".to_string(),
            "-".to_string(),
        );
        if with_igl {
            let out = Command::new("python3")
                .arg(root.join("benches/libigl_ref.py"))
                .arg(&path)
                .args([
                    "--iterations",
                    "100",
                    "--repeat",
                    &repeat.to_string(),
                    "--threads",
                    &threads.to_string(),
                    "--uv-out",
                ])
                .arg(&uvdir)
                .output();
            match out {
                Ok(o) if o.status.success() => {
                    let v: serde_json::Value =
                        serde_json::from_slice(&o.stdout).unwrap_or_default();
                    let ie = v["arap"]["energy"].as_f64().unwrap_or(f64::NAN);
                    let it = v["arap"]["time"]["total"].as_f64().unwrap_or(f64::NAN);
                    let iflip = v["arap"]["flipped"].as_u64().unwrap_or(0);
                    // LSCM with libigl's pins, compared after similarity alignment.
                    let pins = &v["lscm"]["pins"];
                    let (pa, pb) = (
                        pins[0].as_u64().unwrap_or(0) as u32,
                        pins[1].as_u64().unwrap_or(0) as u32,
                    );
                    let ours = lscm(&p, Some((pa, pb))).unwrap();
                    let mo = metrics(&p.mesh, &p.topo, &frames, &ours.uv);
                    let iec = v["lscm"]["conformal_energy"].as_f64().unwrap_or(f64::NAN);
                    let dev = read_uv(&uvdir.join(format!("{name}.lscm.txt")))
                        .map(|r| similarity_deviation(&ours.uv, &r))
                        .unwrap_or(f64::NAN);
                    // Signed: negative means our conformal energy is lower (closer to the minimum).
                    let dec = (mo.conformal - iec) / iec.abs().max(1e-300);
                    igl_cols = (
                        format!("{it:.3}"),
                        format!("{:.2}", t_total / it),
                        format!("{ie:.6}"),
                        format!("{:+.1e}", 100.0 * (m.arap_energy - ie) / ie),
                        format!("{}/{iflip}", m.flipped),
                        format!("{dev:.1e}"),
                        format!("{dec:+.1e}"),
                    );
                    row["libigl"] = v;
                    row["lscm_same_pins_deviation"] = dev.into();
                    row["lscm_same_pins_conformal_rel_diff"] = dec.into();
                }
                Ok(o) => eprintln!(
                    "libigl_ref.py failed on {name}: {}",
                    String::from_utf8_lossy(&o.stderr)
                ),
                Err(e) => eprintln!("cannot run python3: {e}"),
            }
        }
        println!(
            "| {name} | {faces} | {:.1} | {:.2} | {:.3} | {:.3} | {} | {} | {:.6} | {} | {} | {} | {:.6} | {:.1} | {} | {} |",
            t_factor * 1e3,
            t_iter1 * 1e3,
            t_iters,
            t_total,
            igl_cols.0,
            igl_cols.1,
            m.arap_energy,
            igl_cols.2,
            igl_cols.3,
            if with_igl {
                igl_cols.4.clone()
            } else {
                format!("{}/-", m.flipped)
            },
            m_lscm.arap_energy,
            t_lscm * 1e3,
            igl_cols.5,
            igl_cols.6,
        );
        all.push(row);
    }
    let out = root.join("target/bench-unwrap.json");
    std::fs::write(&out, serde_json::to_string_pretty(&all).unwrap()).ok();
    eprintln!("wrote {}", out.display());
}
