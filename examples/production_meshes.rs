//! Writes the production-like benchmark meshes (tests/common/production.rs) as OBJ, each named
//! `<kind>_<faces>.obj`:
//! - `metaballs`: marching tetrahedra of a noisy metaball field with floaters, grids of 88,
//!   175 and 277 cells a side (about 100k, 400k and 1M faces);
//! - `clustered`: their vertex clustering at 1.5 grid cells (non-manifold edges and vertices);
//! - `gyroid`: a thickened gyroid sheet of 4 periods in a ball (genus in the hundreds), grids
//!   of 32 and 64 (about 90k and 370k faces);
//! - `decimated`: the 400k metaballs decimated by quadrics to 40k faces;
//! - `patched`: the 100k metaballs with 60 double-sided (shared and separate vertices) and
//!   flipped patches of 200 faces.
//!
//! Usage: `cargo run --release --example production_meshes -- OUT_DIR [KIND:GRID ...]`
//! (e.g. `metaballs:392 metaballs:620` for about 2M and 5M faces; no KIND:GRID: the set
//! above).

#[path = "../tests/common/production.rs"]
mod production;

#[path = "../tests/common/obj_out.rs"]
mod obj_out;

type Tris = (Vec<[f64; 3]>, Vec<[u32; 3]>);

fn write(out: &std::path::Path, kind: &str, (p, t): &Tris) -> std::io::Result<()> {
    obj_out::write(out, &format!("{kind}_{}", t.len()), p, t)
}

fn make(out: &std::path::Path, kind: &str, n: usize) -> std::io::Result<()> {
    let bad = |what: &str| std::io::Error::new(std::io::ErrorKind::InvalidInput, what.to_string());
    match kind {
        "metaballs" => write(out, kind, &production::metaballs(n, 7)),
        "clustered" => {
            let (p, t) = production::metaballs(n, 7);
            write(
                out,
                kind,
                &production::cluster(&p, &t, 1.5 * 2.0 / n as f64),
            )
        }
        "gyroid" => write(out, kind, &production::gyroid(n, 4.0, 0.3)),
        "decimated" => {
            let (p, t) = production::metaballs(n, 7);
            write(out, kind, &production::decimate(&p, &t, 40_000))
        }
        "patched" => {
            let (p, t) = production::metaballs(n, 7);
            write(out, kind, &production::with_patches(&p, &t, 60, 200))
        }
        _ => Err(bad(&format!("unknown kind {kind:?}"))),
    }
}

fn main() -> std::io::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "target/production".into()));
    let mut sets: Vec<(String, usize)> = args
        .filter_map(|a| {
            let (k, n) = a.split_once(':')?;
            Some((k.to_string(), n.parse().ok()?))
        })
        .collect();
    if sets.is_empty() {
        for n in [88, 175, 277] {
            sets.push(("metaballs".into(), n));
            sets.push(("clustered".into(), n));
        }
        sets.extend([
            ("gyroid".into(), 32),
            ("gyroid".into(), 64),
            ("decimated".into(), 175),
            ("patched".into(), 88),
        ]);
    }
    std::fs::create_dir_all(&out)?;
    for (kind, n) in sets {
        make(&out, &kind, n)?;
    }
    Ok(())
}
