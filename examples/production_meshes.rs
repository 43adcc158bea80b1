//! Writes the production-like benchmark meshes (tests/common/production.rs) as OBJ:
//! `metaballs_<faces>.obj` (marching tetrahedra of a noisy metaball field with floaters) and
//! `clustered_<faces>.obj` (its vertex clustering at 1.5 grid cells: non-manifold edges and
//! vertices), for grids of 88, 175 and 277 cells a side (about 100k, 400k and 1M faces).
//!
//! Usage: `cargo run --release --example production_meshes -- OUT_DIR [GRID ...]`

#[path = "../tests/common/production.rs"]
mod production;

use std::io::Write;

fn write(path: &std::path::Path, p: &[[f64; 3]], t: &[[u32; 3]]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    for q in p {
        writeln!(w, "v {} {} {}", q[0], q[1], q[2])?;
    }
    for f in t {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    w.flush()
}

fn main() -> std::io::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/production".into()));
    let grids: Vec<usize> = args.filter_map(|a| a.parse().ok()).collect();
    let grids = if grids.is_empty() {
        vec![88, 175, 277]
    } else {
        grids
    };
    std::fs::create_dir_all(&out)?;
    for n in grids {
        let (p, t) = production::metaballs(n, 7);
        let name = out.join(format!("metaballs_{}.obj", t.len()));
        write(&name, &p, &t)?;
        println!("{} {} faces", name.display(), t.len());
        let (pc, tc) = production::cluster(&p, &t, 1.5 * 2.0 / n as f64);
        let name = out.join(format!("clustered_{}.obj", tc.len()));
        write(&name, &pc, &tc)?;
        println!("{} {} faces", name.display(), tc.len());
    }
    Ok(())
}
