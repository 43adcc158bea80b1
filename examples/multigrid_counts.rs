//! CG iteration counts and times of the ARAP global system (the cotangent Laplacian with one
//! vertex fixed) preconditioned by smoothed-aggregation multigrid or by Jacobi, against a
//! sparse Cholesky factorisation and solve, on meshes midpoint-subdivided 0..=K times.
//!
//! Usage: cargo run --release --example multigrid_counts -- K MESH.obj [MESH.obj ...]

use std::time::Instant;

use unfold::backend::ArapSystem;
use unfold::methods::Prepared;
use unfold::solve::Cholesky;
use unfold::solve::multigrid::{Csr, Multigrid, MultigridOptions};
use unfold::solve::pcg::{pcg, sym_lower_matvec};

fn main() -> unfold::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let k: u32 = args.first().and_then(|s| s.parse().ok()).unwrap_or(2);
    println!(
        "| mesh | vertices | levels | MG iterations | MG setup s | MG solve s | Jacobi iterations | Jacobi s | Cholesky factor s | Cholesky solve s | max error MG |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for path in &args[1..] {
        let mut mesh = unfold::mesh::io::load(std::path::Path::new(path))?;
        for s in 0..=k {
            if s > 0 {
                mesh = mesh.subdivide_midpoint()?;
            }
            let p = Prepared::new(mesh.clone());
            let fixed = p.topo.boundary_loops.first().map_or(0, |l| l[0]);
            let n = p.mesh.num_vertices();
            let sys = ArapSystem::new(&p, &vec![[0.0; 2]; n], fixed)?;
            let a = sys.matrix;
            let m = a.nrows();
            let want: Vec<f64> = (0..m).map(|i| ((i * 37) % 101) as f64 / 101.0).collect();
            let mut b = vec![0.0; m];
            sym_lower_matvec(a.as_ref(), &want, &mut b);
            let t = Instant::now();
            let env = |k: &str, d: f64| {
                std::env::var(k)
                    .ok()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(d)
            };
            let opts = MultigridOptions {
                theta: env("MG_THETA", 0.08),
                sweeps: env("MG_SWEEPS", 2.0) as usize,
                coarse_size: env("MG_COARSE", 400.0) as usize,
                prolongator_steps: env("MG_PSTEPS", 2.0) as usize,
            };
            let mg = Multigrid::new(a.as_ref(), opts)?;
            let setup = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut x = vec![0.0; m];
            let info = pcg(a.as_ref(), &b, &mut x, |r, z| mg.apply(r, z), 1e-8, 500);
            let mg_solve = t.elapsed().as_secs_f64();
            let err = x
                .iter()
                .zip(&want)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if std::env::var("MG_ONLY").is_ok() {
                println!(
                    "| {path} ×{s} | {n} | {:?} | {} | {setup:.3} | {mg_solve:.3} | | | | | {err:.1e} |",
                    mg.sizes(),
                    info.iterations
                );
                continue;
            }
            let diag = Csr::from_lower(a.as_ref()).diagonal();
            let t = Instant::now();
            let mut xj = vec![0.0; m];
            let jac = pcg(
                a.as_ref(),
                &b,
                &mut xj,
                |r, z| {
                    z.iter_mut()
                        .zip(r)
                        .zip(&diag)
                        .for_each(|((z, r), d)| *z = r / d)
                },
                1e-8,
                20000,
            );
            let jac_s = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let chol = Cholesky::new(a.as_ref())?;
            let fac = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut xc = b.clone();
            chol.solve_in_place(faer::MatMut::from_column_major_slice_mut(&mut xc, m, 1));
            let sol = t.elapsed().as_secs_f64();
            let name = std::path::Path::new(path)
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("?");
            println!(
                "| {name} ×{s} | {n} | {:?} | {} | {setup:.3} | {mg_solve:.3} | {} | {jac_s:.3} | {fac:.3} | {sol:.3} | {err:.1e} |",
                mg.sizes(),
                info.iterations,
                jac.iterations,
            );
        }
    }
    Ok(())
}
