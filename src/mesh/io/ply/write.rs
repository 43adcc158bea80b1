//! PLY writer: `double x y z s t` vertices, seam vertices split, binary or ASCII.
//!
//! Imports only `io::common`, `io::atomic`, `crate::error` and `crate::mesh` types.

use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::mesh::io::atomic::atomic_write;
use crate::mesh::io::common::{check_uv_args, face_corners};
use std::collections::HashMap;
use std::io::Write;
use std::path::Path;

/// PLY data encoding for the writer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// `binary_little_endian 1.0` (the default).
    #[default]
    BinaryLittleEndian,
    /// `ascii 1.0`, numbers in Rust's shortest round-trip form.
    Ascii,
}

/// Output vertices of a mesh with per-corner UVs: input vertices first, then one extra vertex
/// per further (vertex, UV index) pair, in order of first use.
struct Split {
    /// Input vertex of each output vertex.
    xref: Vec<u32>,
    /// UV index of each output vertex (`u32::MAX`: none, written as (0, 0)).
    uv_of: Vec<u32>,
    /// Output vertex of every polygon corner.
    corner: Vec<u32>,
}

fn split_seams(mesh: &Mesh, corner: &[u32]) -> Split {
    let n = mesh.num_vertices();
    let mut xref: Vec<u32> = (0..n as u32).collect();
    let mut uv_of = vec![u32::MAX; n];
    let mut extra: HashMap<(u32, u32), u32> = HashMap::new();
    let mut extra_uv: Vec<u32> = Vec::new();
    let mut out = Vec::with_capacity(corner.len());
    for (&v, &t) in mesh.face_vertices.iter().zip(corner) {
        let o = match uv_of.get_mut(v as usize) {
            Some(c) if *c == u32::MAX || *c == t => {
                *c = t;
                v
            }
            _ => {
                let next = u32::try_from(xref.len()).unwrap_or(u32::MAX);
                *extra.entry((v, t)).or_insert_with(|| {
                    xref.push(v);
                    extra_uv.push(t);
                    next
                })
            }
        };
        out.push(o);
    }
    uv_of.extend(extra_uv);
    Split {
        xref,
        uv_of,
        corner: out,
    }
}

/// Writes `mesh` as PLY with UVs, binary little endian (see [`write_ply`]).
pub fn write_ply_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    write_ply(mesh, uv, corner, out, PlyEncoding::default())
}

/// Writes `mesh` as PLY with vertex properties `double x y z s t` (exact round trip) and faces
/// as `list uchar int vertex_indices`, polygons and face order kept (a face of more than 255
/// corners, or more than 2^31 − 1 output vertices, is an `Error::Invalid`).
///
/// Same contract as [`crate::mesh::io::write_obj_with_uv_corners`]: without `corner`, `uv[i]` is the UV
/// of vertex `i`; with it, `corner[j]` indexes `uv` for polygon corner `j`. PLY has one UV per
/// vertex, so a seam splits vertices: output vertex `i < n` is input vertex `i` (UV of its first
/// corner in face order, (0, 0) if no face uses it), and each further (vertex, UV index) pair is
/// appended as a new vertex, in order of first use. The output is written atomically and may
/// not be the mesh's source. Other properties of a PLY input are not carried over.
pub fn write_ply(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
    encoding: PlyEncoding,
) -> Result<()> {
    check_uv_args(mesh, uv, corner, out)?;
    let n = mesh.num_vertices();
    let split = match corner {
        Some(c) => split_seams(mesh, c),
        None => Split {
            xref: (0..n as u32).collect(),
            uv_of: (0..n as u32).collect(),
            corner: mesh.face_vertices.clone(),
        },
    };
    if i32::try_from(split.xref.len()).is_err() {
        return Err(Error::Invalid(format!(
            "{}: {} vertices do not fit PLY `int` indices",
            out.display(),
            split.xref.len()
        )));
    }
    let nf = mesh.num_faces();
    for f in 0..nf {
        let k = face_corners(mesh, f)?.len();
        if k > 255 {
            return Err(Error::Invalid(format!(
                "face {f} has {k} corners: more than a PLY `uchar` count holds"
            )));
        }
    }
    atomic_write(out, |w| {
        let io = |e| Error::io(out, e);
        let enc = match encoding {
            PlyEncoding::BinaryLittleEndian => "binary_little_endian",
            PlyEncoding::Ascii => "ascii",
        };
        write!(
            w,
            "ply\nformat {enc} 1.0\ncomment written by unfold\nelement vertex {}\n\
property double x\nproperty double y\nproperty double z\nproperty double s\nproperty double t\n\
element face {nf}\nproperty list uchar int vertex_indices\nend_header\n",
            split.xref.len()
        )
        .map_err(io)?;
        for (o, &v) in split.xref.iter().enumerate() {
            let p = mesh.positions.get(v as usize).copied().unwrap_or([0.0; 3]);
            let t = split
                .uv_of
                .get(o)
                .and_then(|&i| uv.get(i as usize))
                .copied()
                .unwrap_or([0.0; 2]);
            let vals = [p[0], p[1], p[2], t[0], t[1]];
            match encoding {
                PlyEncoding::BinaryLittleEndian => {
                    for x in vals {
                        w.write_all(&x.to_le_bytes()).map_err(io)?;
                    }
                }
                PlyEncoding::Ascii => {
                    writeln!(
                        w,
                        "{} {} {} {} {}",
                        vals[0], vals[1], vals[2], vals[3], vals[4]
                    )
                    .map_err(io)?;
                }
            }
        }
        for f in 0..nf {
            let (a, b) = (
                mesh.face_offsets.get(f).copied().unwrap_or(0) as usize,
                mesh.face_offsets.get(f + 1).copied().unwrap_or(0) as usize,
            );
            let c = split.corner.get(a..b).unwrap_or_default();
            match encoding {
                PlyEncoding::BinaryLittleEndian => {
                    w.write_all(&[c.len() as u8]).map_err(io)?;
                    for &v in c {
                        w.write_all(&(v as i32).to_le_bytes()).map_err(io)?;
                    }
                }
                PlyEncoding::Ascii => {
                    write!(w, "{}", c.len()).map_err(io)?;
                    for &v in c {
                        write!(w, " {v}").map_err(io)?;
                    }
                    w.write_all(b"\n").map_err(io)?;
                }
            }
        }
        Ok(())
    })
}
