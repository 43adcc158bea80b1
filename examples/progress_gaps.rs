//! The longest waits between two calls of the atlas's progress callback, by stage: how soon a
//! caller that polls for an interrupt there (the Python package's Ctrl-C) is heard.
//!
//! Usage: cargo run --release --example progress_gaps -- MESH [MESH ...]

use std::sync::Mutex;
use std::time::Instant;

use unfold::atlas::{AtlasOptions, atlas_with};

fn main() -> unfold::Result<()> {
    println!("| mesh | faces | atlas s | calls | longest gap s (stage after it) |");
    println!("|---|---|---|---|---|");
    for path in std::env::args().skip(1) {
        let mesh = unfold::mesh::io::load(std::path::Path::new(&path))?;
        let t0 = Instant::now();
        let last = Mutex::new((Instant::now(), 0usize, 0.0f64, String::new()));
        atlas_with(&mesh, &AtlasOptions::default(), &|p| {
            let mut l = last.lock().unwrap();
            let gap = l.0.elapsed().as_secs_f64();
            if gap > l.2 {
                l.2 = gap;
                l.3 = format!("{} {}/{}", p.stage.name(), p.done, p.total);
            }
            l.0 = Instant::now();
            l.1 += 1;
            true
        })?;
        let l = last.into_inner().unwrap();
        println!(
            "| {path} | {} | {:.2} | {} | {:.3} ({}) |",
            mesh.num_triangles(),
            t0.elapsed().as_secs_f64(),
            l.1,
            l.2,
            l.3
        );
    }
    Ok(())
}
