//! Warm-started CG iterations per ARAP step, as the GPU path solves them, prototyped in f64 on
//! the CPU: ARAP (CPU reference, Cholesky) from LSCM for S steps; before each global step the
//! previous UVs are the start and `b = A x_next` the right-hand side, solved by flexible CG
//! preconditioned by the multigrid V-cycle to `‖r‖ ≤ tol ‖b‖` per column; the larger count of
//! the two columns is the step's. On meshes midpoint-subdivided 0..=K times.
//!
//! Usage: cargo run --release --example multigrid_steps -- K STEPS MESH.obj [MESH.obj ...]
//! (`MG_THETA`, `MG_SWEEPS`, `MG_COARSE`, `MG_PSTEPS`, `MG_TOL` as in `multigrid_counts`.)

use unfold::backend::{CpuArap, LocalGlobal};
use unfold::methods::Prepared;
use unfold::methods::lscm::lscm;
use unfold::solve::multigrid::{Multigrid, MultigridOptions};
use unfold::solve::pcg::{pcg, sym_lower_matvec};

fn main() -> unfold::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let k: u32 = args.first().and_then(|s| s.parse().ok()).unwrap_or(2);
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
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
    let tol = env("MG_TOL", 1e-6);
    println!(
        "| mesh | faces | per step after the first: max / mean | first step | decades per iteration | start residual, step 2 / middle step | counts |"
    );
    println!("|---|---|---|---|---|---|---|");
    for path in &args[2..] {
        let mut mesh = unfold::mesh::io::load(std::path::Path::new(path))?;
        for s in 0..=k {
            if s > 0 {
                mesh = mesh.subdivide_midpoint()?;
            }
            let p = Prepared::new(mesh.clone());
            let fixed = p.topo.boundary_loops[0][0];
            let start = lscm(&p, None)?.uv;
            let mut arap = CpuArap::new(&p, &start, fixed)?;
            let sys = unfold::backend::ArapSystem::new(&p, &start, fixed)?;
            let a = sys.matrix.as_ref();
            let mg = Multigrid::new(a, opts)?;
            eprintln!("{path} ×{s}: level sizes {:?}", mg.sizes());
            let n = p.mesh.num_vertices();
            let free: Vec<usize> = (0..n).filter(|&i| i != fixed as usize).collect();
            let mut prev = start.clone();
            let mut next = vec![[0.0; 2]; n];
            let mut counts = Vec::new();
            let (mut decades, mut spent, mut starts) = (Vec::new(), Vec::new(), Vec::new());
            for _ in 0..steps {
                arap.local_step()?;
                arap.global_step()?;
                arap.read_uv(&mut next)?;
                let mut most = 0;
                for c in 0..2 {
                    let want: Vec<f64> = free.iter().map(|&i| next[i][c]).collect();
                    let mut b = vec![0.0; want.len()];
                    sym_lower_matvec(a, &want, &mut b);
                    let mut x: Vec<f64> = free.iter().map(|&i| prev[i][c]).collect();
                    let mut r0 = vec![0.0; b.len()];
                    sym_lower_matvec(a, &x, &mut r0);
                    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                    let start_res = r0
                        .iter()
                        .zip(&b)
                        .map(|(p, q)| (q - p) * (q - p))
                        .sum::<f64>()
                        .sqrt()
                        / norm(&b);
                    let info = pcg(a, &b, &mut x, |r, z| mg.apply(r, z), tol, 500);
                    most = most.max(info.iterations);
                    if !counts.is_empty() && info.iterations > 0 {
                        decades.push((start_res / info.relative_residual).log10());
                        spent.push(info.iterations as f64);
                    }
                    if c == 0 {
                        starts.push(start_res);
                    }
                }
                counts.push(most);
                prev.copy_from_slice(&next);
            }
            let rest = &counts[1..];
            let max = rest.iter().max().copied().unwrap_or(0);
            let mean = rest.iter().sum::<usize>() as f64 / rest.len().max(1) as f64;
            let name = std::path::Path::new(path)
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("?");
            // Residual decades gained per iteration over the steps after the first (each
            // column that iterated): the contraction the preconditioner achieves, whatever the
            // step asks of it.
            let per = decades.iter().sum::<f64>() / spent.iter().sum::<f64>().max(1.0);
            let mid = starts.get(starts.len() / 2).copied().unwrap_or(0.0);
            println!(
                "| {name} ×{s} | {} | {max} / {mean:.1} | {} | {per:.2} | {:.1e} / {mid:.1e} | {counts:?} |",
                p.mesh.num_triangles(),
                counts[0],
                starts.get(1).copied().unwrap_or(0.0)
            );
        }
    }
    Ok(())
}
