//! Helpers of the `io` unit tests: temp files, loading a string, and picking errors apart.
//!
//! Test-only. Imports only `io`, `crate::error` and `crate::mesh` types.

use crate::error::{Error, MeshError, Result};
use crate::mesh::Mesh;
use crate::mesh::io::load;
use std::path::PathBuf;

pub(crate) fn write(dir: &tempfile::TempDir, name: &str, contents: &[u8]) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, contents).unwrap();
    p
}

pub(crate) fn load_str(name: &str, contents: &str) -> (tempfile::TempDir, PathBuf, Result<Mesh>) {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, name, contents.as_bytes());
    let r = load(&p);
    (dir, p, r)
}

pub(crate) fn mesh_err(r: Result<Mesh>) -> MeshError {
    match r {
        Err(Error::Mesh(m)) => m,
        Err(e) => panic!("expected a mesh error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

pub(crate) fn parse_line(r: Result<Mesh>) -> (usize, String) {
    match r {
        Err(Error::Parse { line, msg, .. }) => (line, msg),
        Err(e) => panic!("expected a parse error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

pub(crate) fn faces(m: &Mesh) -> Vec<Vec<u32>> {
    (0..m.num_faces()).map(|f| m.face(f).to_vec()).collect()
}
