//! Shared helpers for integration tests: the `../shared/meshes` corpus and its MANIFEST.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/meshes` beside the repository, or `None` when absent. With
/// `UNFOLD_REQUIRE_SHARED=1` (CI) absence is a failure, not a skip.
pub fn shared_meshes() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if dir.join("MANIFEST.md").is_file() {
        return Some(dir);
    }
    if std::env::var("UNFOLD_REQUIRE_SHARED").as_deref() == Ok("1") {
        panic!("UNFOLD_REQUIRE_SHARED=1 but {} is missing", dir.display());
    }
    eprintln!(
        "skipping: {} not found (set UNFOLD_REQUIRE_SHARED=1 to make this a failure)",
        dir.display()
    );
    None
}

/// One MANIFEST row.
#[derive(Debug, Clone)]
pub struct Row {
    pub file: String,
    /// First letter of the category column (A..E).
    pub category: char,
    pub vertices: usize,
    pub faces: usize,
    pub boundary_loops: usize,
    pub components: usize,
    pub issues: String,
}

/// The manifest's rows of one category (`'A'`..`'E'`).
pub fn category(dir: &std::path::Path, c: char) -> Vec<Row> {
    manifest(dir)
        .into_iter()
        .filter(|r| r.category == c)
        .collect()
}

pub fn manifest(dir: &std::path::Path) -> Vec<Row> {
    let text = std::fs::read_to_string(dir.join("MANIFEST.md")).expect("read MANIFEST.md");
    let mut rows = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for line in text.lines() {
        let cols: Vec<&str> = line.split('|').map(|c| c.trim()).collect();
        if cols.len() < 10 || !cols[1].ends_with(".obj") {
            continue;
        }
        if !seen.insert(cols[1].to_string()) {
            continue;
        }
        let num = |s: &str| s.parse::<usize>().unwrap_or(usize::MAX);
        rows.push(Row {
            file: cols[1].to_string(),
            category: cols[2].chars().next().unwrap_or('?'),
            vertices: num(cols[3]),
            faces: num(cols[4]),
            boundary_loops: num(cols[5]),
            components: num(cols[7]),
            issues: cols[9].to_string(),
        });
    }
    rows
}

/// The disk meshes (category A) with at most `max_faces` faces.
pub fn disks(dir: &std::path::Path, max_faces: usize) -> Vec<PathBuf> {
    manifest(dir)
        .into_iter()
        .filter(|r| r.category == 'A' && r.faces <= max_faces)
        .map(|r| dir.join(r.file))
        .collect()
}
