//! PLY reader and writer, after Paul Bourke's "PLY - Polygon File Format"
//! (<https://paulbourke.net/dataformats/ply/>): `ascii 1.0`, `binary_little_endian 1.0` and
//! `binary_big_endian 1.0`.
//!
//! Imports only its children, `io::common`, `io::confine`, `crate::error` and `crate::mesh` types.
//!
//! Reading keeps `vertex` x y z (and s t / u v / texture_u texture_v as UVs when present) and the
//! `face` list `vertex_indices` (or `vertex_index`) as polygons; every other element and property
//! is skipped. ASCII data is read one element per line. Errors: ASCII ones carry the 1-based file
//! line; binary ones are `Error::Parse` with `line: 0` and a message that starts with
//! `byte offset N:` (offset from the start of the file), and binary mesh errors name the face or
//! vertex index (their `line` is `None`). Header counts are checked against the bytes the file
//! has before anything is allocated. NaN / infinite coordinates and empty meshes are kept, as in
//! the OBJ and OFF readers: validation rejects them (`NonFiniteCoordinate`, `NoFaces`).
//!
//! [`read`] holds the reader, [`write`] the writer; this file the UV read-back.

mod read;
mod write;

pub(crate) use read::parse_ply_opts;
pub use read::{PlyData, parse_ply, parse_ply_with_uv};
pub use write::{PlyEncoding, write_ply, write_ply_with_uv_corners};

use crate::error::{Error, Result};
use crate::mesh::io::common::UvMesh;
use crate::mesh::io::confine::read_input;
use crate::mesh::{Format, Mesh};
use std::path::Path;

/// The UVs of a PLY file (per-vertex `s t`, `u v` or `texture_u texture_v`, as the PLY writer
/// stores them, seam vertices already split): `mesh` with them, every vertex its own.
pub(crate) fn load_uv_mesh(mesh: &Mesh, src: &Path) -> Result<UvMesh> {
    let bytes = read_input(src, &mesh.load.limits)?;
    let d = read::parse_ply_with(&bytes, src, &mesh.load)?;
    let Some(uv) = d.uv else {
        return Err(Error::Invalid(format!(
            "{}: the PLY file has no per-vertex UVs (s t, u v or texture_u texture_v)",
            src.display()
        )));
    };
    if uv.len() != mesh.num_vertices() || d.mesh.face_vertices != mesh.face_vertices {
        return Err(Error::Invalid(format!(
            "{}: the file no longer matches the loaded mesh; it changed on disk since it was loaded",
            src.display()
        )));
    }
    let mut m = mesh.clone();
    m.format = Format::Memory;
    Ok(UvMesh {
        mesh: m,
        xref: (0..uv.len() as u32).collect(),
        uv,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::{MeshError, MeshErrorKind};
    use crate::mesh::io;
    use std::path::PathBuf;

    const ASCII: &str = "ply\r\nformat ascii 1.0\ncomment a quad and a triangle\nobj_info made by hand\n\
element vertex 5\nproperty float x\nproperty float y\nproperty double z\nproperty uchar red\n\
property float s\nproperty float t\n\
element face 2\nproperty list uchar float texcoord\nproperty list uchar int vertex_indices\nproperty uchar flags\n\
element edge 1\nproperty list ushort uint junk\nproperty int v1\n\
end_header\n\
0 0 0 255 0 0\n1 0 0 0 1 0\n\n1 1 0 7 1 1\n0 1 0 0 0 1\n2 0.5 -1e-3 1 0.25 0.75\n\
2 0.5 0.5 4 0 1 2 3 9\n0 3 1 4 2 0\n2 10 11 -4\n";

    fn p() -> PathBuf {
        PathBuf::from("t.ply")
    }

    fn faces(m: &Mesh) -> Vec<Vec<u32>> {
        (0..m.num_faces()).map(|f| m.face(f).to_vec()).collect()
    }

    fn expect_positions() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 0.5, -1e-3],
        ]
    }

    #[test]
    fn ascii_reads_positions_faces_lines_and_uvs() {
        let d = parse_ply_with_uv(ASCII.as_bytes(), &p()).unwrap();
        let m = &d.mesh;
        assert_eq!(m.positions, expect_positions());
        assert_eq!(faces(m), vec![vec![0, 1, 2, 3], vec![1, 4, 2]]);
        assert_eq!(m.num_triangles(), 3);
        // 19 header lines; a blank line between vertices 1 and 2.
        assert_eq!(m.vertex_line, vec![20, 21, 23, 24, 25]);
        assert_eq!(m.face_line, vec![26, 27]);
        assert_eq!(m.format, Format::Ply);
        assert_eq!(
            d.uv.unwrap(),
            vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.25, 0.75]]
        );
    }

    /// An independent binary encoder of the same mesh as `ASCII` (without UVs and extras).
    fn binary(big: bool, faces: &[&[i32]], nv_claim: u64, nf_claim: u64) -> Vec<u8> {
        let enc = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\nformat binary_{enc}_endian 1.0\nelement vertex {nv_claim}\nproperty double x\n\
property float y\nproperty short z\nproperty char pad\nelement face {nf_claim}\n\
property uchar flags\nproperty list uchar int vertex_indices\nend_header\n"
        )
        .into_bytes();
        for q in expect_positions() {
            let y = q[1] as f32;
            let z = q[2] as i16;
            if big {
                b.extend(q[0].to_be_bytes());
                b.extend(y.to_be_bytes());
                b.extend(z.to_be_bytes());
            } else {
                b.extend(q[0].to_le_bytes());
                b.extend(y.to_le_bytes());
                b.extend(z.to_le_bytes());
            }
            b.push(0x80);
        }
        for f in faces {
            b.push(3);
            b.push(f.len() as u8);
            for &i in *f {
                b.extend(if big {
                    i.to_be_bytes()
                } else {
                    i.to_le_bytes()
                });
            }
        }
        b
    }

    #[test]
    fn binary_both_endians() {
        for big in [false, true] {
            let b = binary(big, &[&[0, 1, 2, 3], &[1, 4, 2]], 5, 2);
            let m = parse_ply(&b, &p()).unwrap();
            let mut want = expect_positions();
            want[4][2] = 0.0; // short z
            assert_eq!(m.positions, want);
            assert_eq!(faces(&m), vec![vec![0, 1, 2, 3], vec![1, 4, 2]]);
            assert_eq!(m.face_line, vec![0, 0]);
            assert_eq!(m.vertex_line, vec![0; 5]);
        }
    }

    fn parse_msg(r: Result<Mesh>) -> (usize, String) {
        match r {
            Err(Error::Parse { line, msg, .. }) => (line, msg),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    fn mesh_err(r: Result<Mesh>) -> MeshError {
        match r {
            Err(Error::Mesh(m)) => m,
            other => panic!("expected a mesh error, got {other:?}"),
        }
    }

    #[test]
    fn binary_errors_have_offsets() {
        let full = binary(false, &[&[0, 1, 2, 3], &[1, 4, 2]], 5, 2);
        let header = full.len() - 5 * 15 - (2 + 16) - (2 + 12);
        // Cut inside face 1: before its corner count, then inside its indices.
        let n = full.len();
        let (line, msg) = parse_msg(parse_ply(&full[..n - 13], &p()));
        assert_eq!(line, 0);
        assert!(
            msg.starts_with(&format!("byte offset {}:", n - 13)),
            "{msg}"
        );
        assert!(msg.contains("end of file"), "{msg}");
        let (_, msg) = parse_msg(parse_ply(&full[..n - 8], &p()));
        assert!(
            msg.starts_with(&format!("byte offset {}:", n - 12)),
            "{msg}"
        );
        assert!(msg.contains("says 3 items"), "{msg}");
        // Truncation inside the vertices is caught by the size check of the header.
        let (line, msg) = parse_msg(parse_ply(&full[..header + 20], &p()));
        assert_eq!(line, 3);
        assert!(msg.contains("room for at most 1"), "{msg}");
        // Out of range, negative, too few corners: typed, with the face.
        let e = mesh_err(parse_ply(&binary(false, &[&[0, 1, 5]], 5, 1), &p()));
        assert_eq!(
            (e.kind, e.face, e.line),
            (
                MeshErrorKind::IndexOutOfRange { index: 5, count: 5 },
                Some(0),
                None
            )
        );
        let e = mesh_err(parse_ply(
            &binary(true, &[&[0, 1, 2], &[0, -1, 2]], 5, 2),
            &p(),
        ));
        assert_eq!(
            (e.kind, e.face),
            (
                MeshErrorKind::IndexOutOfRange {
                    index: -1,
                    count: 5
                },
                Some(1)
            )
        );
        let e = mesh_err(parse_ply(&binary(false, &[&[0, 1]], 5, 1), &p()));
        assert_eq!(e.kind, MeshErrorKind::TooFewCorners { corners: 2 });
    }

    #[test]
    fn absurd_counts_fail_before_allocating() {
        let b = binary(false, &[&[0, 1, 2]], 1 << 40, 1);
        let (line, msg) = parse_msg(parse_ply(&b, &p()));
        assert_eq!(line, 3);
        assert!(
            msg.contains("claims 1099511627776 `vertex` elements")
                && msg.contains("room for at most"),
            "{msg}"
        );
        let b = binary(false, &[&[0, 1, 2]], 5, 1 << 40);
        let (line, msg) = parse_msg(parse_ply(&b, &p()));
        assert_eq!(line, 8);
        // 5 vertices of 15 bytes, then 14 bytes: one face of at least 2 bytes fits 7 times.
        assert!(msg.contains("room for at most 7"), "{msg}");
        let a = ASCII.replace("element face 2", "element face 18446744073709551615");
        let (line, _) = parse_msg(parse_ply(a.as_bytes(), &p()));
        assert_eq!(line, 12);
        // A huge list count in one face: checked against the bytes left.
        let mut b = binary(false, &[], 5, 1);
        b.extend([0, 255, 1, 2]);
        let (_, msg) = parse_msg(parse_ply(&b, &p()));
        assert!(msg.contains("says 255 items"), "{msg}");
    }

    #[test]
    fn ascii_errors_have_lines() {
        let bad = |from: &str, to: &str| parse_ply(ASCII.replacen(from, to, 1).as_bytes(), &p());
        let e = mesh_err(bad("0 3 1 4 2 0", "0 3 1 -4 2 0"));
        assert_eq!(
            (e.kind.clone(), e.face, e.line),
            (
                MeshErrorKind::IndexOutOfRange {
                    index: -4,
                    count: 5
                },
                Some(1),
                Some(27)
            )
        );
        assert!(e.to_string().starts_with("t.ply:27: "), "{e}");
        let e = mesh_err(bad("0 3 1 4 2 0", "0 2 1 4 0"));
        assert_eq!(e.kind, MeshErrorKind::TooFewCorners { corners: 2 });
        assert_eq!(parse_msg(bad("1 1 0 7 1 1", "1 1 0 300 1 1")).0, 23);
        assert_eq!(parse_msg(bad("1 1 0 7 1 1", "1 1 0 7 1 1 9")).0, 23);
        assert_eq!(parse_msg(bad("1 1 0 7 1 1", "1 1 0 7 1")).0, 23);
        assert_eq!(parse_msg(bad("1 1 0 7 1 1", "1 x 0 7 1 1")).0, 23);
        assert_eq!(parse_msg(bad("2 0.5 0.5 4", "2 0.5 0.5 9")).0, 26);
        assert_eq!(parse_msg(bad("2 10 11 -4\n", "")).0, 27);
        assert_eq!(parse_msg(bad("ply\r\n", "plyx\n")).0, 1);
        assert_eq!(parse_msg(bad("format ascii 1.0", "format ascii 2.0")).0, 2);
        assert_eq!(parse_msg(bad("format ascii 1.0", "comment")).0, 19);
        assert_eq!(parse_msg(bad("property double z", "property real z")).0, 8);
        assert_eq!(parse_msg(bad("property float y", "property float x")).0, 7);
        assert_eq!(parse_msg(bad("end_header", "end_head")).0, 19);
        assert_eq!(
            parse_msg(bad("property double z", "property list uchar int z")).0,
            5
        );
        assert_eq!(parse_msg(parse_ply(b"", &p())).0, 1);
        assert_eq!(parse_msg(parse_ply(b"ply\nformat ascii 1.0\n", &p())).0, 2);
        // NaN and infinities load; validation names them.
        let m = bad("1 1 0 7 1 1", "nan inf -inf 7 1 1").unwrap();
        assert!(m.positions[2][0].is_nan() && m.positions[2][2] == f64::NEG_INFINITY);
        let e = crate::mesh::validate::validate(&m, &crate::Topology::new(&m)).unwrap_err();
        assert!(
            matches!(&e, Error::Mesh(m) if m.kind == MeshErrorKind::NonFiniteCoordinate && m.line == Some(23)),
            "{e}"
        );
    }

    #[test]
    fn point_cloud_loads_without_faces() {
        let m = parse_ply(
            b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n",
            &p(),
        )
        .unwrap();
        assert_eq!((m.num_vertices(), m.num_faces()), (1, 0));
        let e = crate::mesh::validate::validate(&m, &crate::Topology::new(&m)).unwrap_err();
        assert!(matches!(e, Error::Mesh(m) if m.kind == MeshErrorKind::NoFaces));
    }

    #[test]
    fn writer_splits_seams_and_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("in.ply");
        std::fs::write(&src, ASCII).unwrap();
        let m = io::load(&src).unwrap();
        assert_eq!(m.source.as_deref(), Some(src.as_path()));
        // Corners: face 0 = (0 1 2 3), face 1 = (1 4 2). Vertex 1 gets UV 5 in face 1: a seam.
        let uv: Vec<[f64; 2]> = (0..7)
            .map(|i| [i as f64 * 0.1, 1.0 / (i as f64 + 3.0)])
            .collect();
        let corner = [0u32, 1, 2, 3, 5, 4, 2];
        for enc in [PlyEncoding::BinaryLittleEndian, PlyEncoding::Ascii] {
            let out = dir.path().join(format!("out-{enc:?}.ply"));
            write_ply(&m, &uv, Some(&corner), &out, enc).unwrap();
            let back = parse_ply_with_uv(&std::fs::read(&out).unwrap(), &out).unwrap();
            let bm = &back.mesh;
            let mut pos = expect_positions();
            pos.push(pos[1]);
            assert_eq!(bm.positions, pos);
            assert_eq!(faces(bm), vec![vec![0, 1, 2, 3], vec![5, 4, 2]]);
            assert_eq!(
                back.uv.unwrap(),
                vec![uv[0], uv[1], uv[2], uv[3], uv[4], uv[5]]
            );
        }
        // Without corners: one UV per vertex, no split, through the extension dispatch.
        let out = dir.path().join("plain.PLY");
        let uv5 = &uv[..5];
        io::write_with_uv_corners(&m, uv5, None, &out).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
        let back = parse_ply_with_uv(&bytes, &out).unwrap();
        assert_eq!(back.mesh.positions, expect_positions());
        assert_eq!(back.uv.unwrap(), uv5);
        // A vertex no face uses gets (0, 0) with corners.
        let mut m2 = m.clone();
        m2.positions.push([9.0, 9.0, 9.0]);
        write_ply(&m2, &uv, Some(&corner), &out, PlyEncoding::Ascii).unwrap();
        let back = parse_ply_with_uv(&std::fs::read(&out).unwrap(), &out).unwrap();
        assert_eq!(back.uv.unwrap()[5], [0.0, 0.0]);
        assert_eq!(back.mesh.positions[6], expect_positions()[1]);
        // Refuses the input, bad counts, unknown extension; nothing is written.
        let e = write_ply_with_uv_corners(&m, uv5, None, &src).unwrap_err();
        assert!(e.to_string().contains("refusing to overwrite"), "{e}");
        assert_eq!(std::fs::read_to_string(&src).unwrap(), ASCII);
        assert!(write_ply_with_uv_corners(&m, &uv[..4], None, &out).is_err());
        assert!(write_ply_with_uv_corners(&m, &uv[..4], Some(&corner), &out).is_err());
        let e = io::write_with_uv_corners(&m, uv5, None, &dir.path().join("x.stl")).unwrap_err();
        assert!(e.to_string().contains(".obj, .ply"), "{e}");
        assert!(!dir.path().join("x.stl").exists());
    }
}
