//! Writing generated meshes as OBJ for the benchmarks (`examples/production_meshes.rs`,
//! `examples/hard_disks.rs`): positions in Rust's shortest round-trip form, 1-based faces,
//! through a temporary file renamed into place.

use std::io::Write;

/// Writes `OUT/<name>.obj` and prints its path and face count.
pub fn write(
    out: &std::path::Path,
    name: &str,
    p: &[[f64; 3]],
    t: &[[u32; 3]],
) -> std::io::Result<()> {
    let path = out.join(format!("{name}.obj"));
    let tmp = path.with_extension("obj.part");
    let mut w = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
    for q in p {
        writeln!(w, "v {} {} {}", q[0], q[1], q[2])?;
    }
    for f in t {
        writeln!(w, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
    }
    w.flush()?;
    drop(w);
    std::fs::rename(&tmp, &path)?;
    println!("{} {} faces", path.display(), t.len());
    Ok(())
}
