//! What the format modules share: [`UvMesh`] (a mesh read back with its UVs), the writers'
//! argument checks, checked access to a face's corners, and located parse errors.
//!
//! Imports no format module (only `atomic` beside it, `crate::error` and `crate::mesh` types).

use super::atomic::same_file;
use crate::error::{Error, Result};
use crate::mesh::{Format, Mesh};
use std::path::Path;

/// A mesh with one UV per vertex, read back from an OBJ (`vt`), PLY or glTF file.
#[derive(Debug, Clone)]
pub struct UvMesh {
    /// The input mesh with a vertex split wherever its corners use different UVs (seams).
    /// Vertex `i < n` is input vertex `i`; faces, face order and face lines are the input's;
    /// `source` is kept (for error locations) with `format = Memory`.
    pub mesh: Mesh,
    /// UV of each vertex of `mesh` ((0, 0) for vertices no face uses).
    pub uv: Vec<[f64; 2]>,
    /// Input vertex of each vertex of `mesh`.
    pub xref: Vec<u32>,
}

impl UvMesh {
    /// `mesh` with its vertices split at seams: vertex `i` of the result sits on input vertex
    /// `xref[i]` with UV `uv[i]`, and `corners` (in `face_vertices` order) names the new vertex
    /// of every polygon corner; faces, face order and lines are the input's.
    pub(crate) fn split(
        mesh: &Mesh,
        xref: Vec<u32>,
        uv: Vec<[f64; 2]>,
        corners: &[u32],
    ) -> Result<UvMesh> {
        let at = |o: u32| {
            mesh.positions
                .get(o as usize)
                .copied()
                .unwrap_or([f64::NAN; 3])
        };
        let mut out = Mesh {
            positions: xref.iter().map(|&o| at(o)).collect(),
            triangles: Vec::with_capacity(mesh.triangles.len()),
            tri_face: Vec::with_capacity(mesh.triangles.len()),
            face_offsets: Vec::with_capacity(mesh.num_faces() + 1),
            face_vertices: Vec::with_capacity(corners.len()),
            face_line: mesh.face_line.clone(),
            vertex_line: (xref.iter())
                .map(|&o| mesh.vertex_line.get(o as usize).copied().unwrap_or(0))
                .collect(),
            source: mesh.source.clone(),
            format: Format::Memory,
            load: mesh.load,
            face_material: mesh.face_material.clone(),
        };
        out.face_offsets.push(0);
        for (f, w) in mesh.face_offsets.windows(2).enumerate() {
            let poly = corners
                .get(w[0] as usize..w[1] as usize)
                .unwrap_or_default();
            out.push_face(f, poly)?;
        }
        // The input's own triangulation (`Mesh::choose_fans` picked each polygon's fan), not the
        // plain fans `push_face` makes, so the triangles measured are the ones mapped.
        if out.triangles.len() == mesh.triangles.len() {
            for (t, tri) in mesh.triangles.iter().enumerate() {
                let f = mesh.tri_face[t] as usize;
                let (lo, hi) = (
                    mesh.face_offsets[f] as usize,
                    mesh.face_offsets[f + 1] as usize,
                );
                let face = &mesh.face_vertices[lo..hi];
                let new = tri.map(|v| {
                    face.iter()
                        .position(|&c| c == v)
                        .and_then(|j| corners.get(lo + j).copied())
                });
                if let [Some(a), Some(b), Some(c)] = new {
                    out.triangles[t] = [a, b, c];
                }
            }
        }
        Ok(UvMesh {
            mesh: out,
            uv,
            xref,
        })
    }
}

pub(crate) fn perr(path: &Path, line: usize, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        msg: msg.into(),
    }
}

/// A line number as stored in `Mesh` (0 = unknown, if it does not fit).
pub(crate) fn line_u32(line: usize) -> u32 {
    u32::try_from(line).unwrap_or(0)
}

/// Adds the line and path to a located `MeshError` coming from `Mesh::push_face`.
pub(crate) fn locate(e: Error, line: usize, path: &Path) -> Error {
    match e {
        Error::Mesh(mut m) => {
            m.line = Some(line);
            m.path = Some(path.to_path_buf());
            Error::Mesh(m)
        }
        other => other,
    }
}

/// Corners of face `f`, or an error if the mesh's CSR is inconsistent.
pub(crate) fn face_corners(mesh: &Mesh, f: usize) -> Result<&[u32]> {
    let range = match (mesh.face_offsets.get(f), mesh.face_offsets.get(f + 1)) {
        (Some(&a), Some(&b)) => mesh.face_vertices.get(a as usize..b as usize),
        _ => None,
    };
    range.ok_or_else(|| Error::Invalid(format!("mesh face {f}: inconsistent face offsets")))
}

/// The writers' shared checks: UV and corner counts, and `out` not being the mesh's source.
pub(crate) fn check_uv_args(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    match corner {
        None if uv.len() != mesh.num_vertices() => {
            return Err(Error::Invalid(format!(
                "{} UVs given for a mesh with {} vertices",
                uv.len(),
                mesh.num_vertices()
            )));
        }
        Some(c)
            if c.len() != mesh.face_vertices.len() || c.iter().any(|&i| i as usize >= uv.len()) =>
        {
            return Err(Error::Invalid(format!(
                "{} corner UV indices for {} corners and {} UVs",
                c.len(),
                mesh.face_vertices.len(),
                uv.len()
            )));
        }
        _ => {}
    }
    if let Some(src) = &mesh.source
        && same_file(src, out)
    {
        return Err(Error::Invalid(format!(
            "refusing to overwrite the input mesh {} with the output (--in-place allows it)",
            src.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dart whose fan from its first corner folds: the mesh fans from the notch instead, and
    /// the UV mesh read back keeps that fan rather than re-fanning from the first corner.
    #[test]
    fn uv_mesh_keeps_the_chosen_fans() {
        let pos = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.5, 0.0],
            [2.0, 0.0, 0.0],
            [1.0, 2.0, 0.0],
        ];
        let mesh = Mesh::from_polygons(pos, &[vec![0, 1, 2, 3]]).unwrap();
        assert_eq!(mesh.triangles[0][0], 1, "the fan starts at the notch");
        let uv = vec![[0.0, 0.0], [1.0, 0.5], [2.0, 0.0], [1.0, 2.0]];
        let u = UvMesh::split(&mesh, vec![0, 1, 2, 3], uv, &mesh.face_vertices).unwrap();
        assert_eq!(u.mesh.triangles, mesh.triangles);
    }
}
