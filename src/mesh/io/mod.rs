//! Mesh files: the format registry [`FORMATS`] (each format's extensions, reader, UV read-back
//! and writer, listed once), the dispatch by extension or by [`Format`] to them, and the shared
//! output helpers.
//!
//! Imports its children, `crate::error`, `crate::limits` (through `confine`) and `crate::mesh`
//! types only.
//!
//! One module per format: [`obj`], [`off`], [`ply`], [`gltf`]; each owns its parser, its UV
//! read-back and its writer, and imports only `common` (the [`UvMesh`], the writers' argument
//! checks), `atomic` ([`atomic_write`], [`write_json`]) and `confine` ([`LoadOptions`], the
//! confined opening of files an input names, the size-checked input read), which import no
//! format module. Only this file names every format.

pub mod atomic;
mod common;
pub mod confine;
pub mod gltf;
pub mod obj;
pub mod off;
pub mod ply;

pub use atomic::{atomic_write, same_file, write_json};
pub use common::UvMesh;
pub use confine::LoadOptions;
pub use obj::{write_obj_with_uv, write_obj_with_uv_corners};

use crate::error::{Error, Result};
use crate::mesh::{Format, Mesh};
use std::path::Path;

/// A reader: the bytes of a file, its path (for messages and relative URIs) and how to read
/// what it refers to ([`LoadOptions`]: confinement and limits).
pub type ParseFn = fn(&[u8], &Path, &LoadOptions) -> Result<Mesh>;
/// A UV read-back: the mesh and the file it was loaded from.
pub type ReadUvFn = fn(&Mesh, &Path) -> Result<UvMesh>;
/// A writer with UVs, per vertex or per corner (the contract of [`write_obj_with_uv_corners`]).
pub type WriteFn = fn(&Mesh, &[[f64; 2]], Option<&[u32]>, &Path) -> Result<()>;

/// One file format: what it is called, its extensions (lower case; matched in any case) and
/// what it can do.
#[derive(Debug, Clone, Copy)]
pub struct FormatInfo {
    pub format: Format,
    /// The format's name in messages.
    pub name: &'static str,
    pub extensions: &'static [&'static str],
    pub parse: ParseFn,
    /// `None` where the format holds no UVs.
    pub read_uv: Option<ReadUvFn>,
    /// `None` where the format holds no UVs.
    pub write: Option<WriteFn>,
}

/// Every file format, in the order messages list them.
pub const FORMATS: &[FormatInfo] = &[
    FormatInfo {
        format: Format::Obj,
        name: "OBJ",
        extensions: &["obj"],
        parse: obj::parse,
        read_uv: Some(obj::load_uv_mesh),
        write: Some(obj::write_obj_with_uv_corners),
    },
    FormatInfo {
        format: Format::Off,
        name: "OFF",
        extensions: &["off"],
        parse: off::parse,
        read_uv: None,
        write: None,
    },
    FormatInfo {
        format: Format::Ply,
        name: "PLY",
        extensions: &["ply"],
        parse: ply::parse_ply_opts,
        read_uv: Some(ply::load_uv_mesh),
        write: Some(ply::write_ply_with_uv_corners),
    },
    FormatInfo {
        format: Format::Gltf,
        name: "glTF",
        extensions: &["gltf", "glb"],
        parse: gltf::parse_with,
        read_uv: Some(gltf::load_uv_mesh),
        write: Some(gltf::write_gltf_with_uv_corners),
    },
];

impl Format {
    /// The format whose extension `ext` is (any case), if it is a file format.
    pub fn from_extension(ext: &str) -> Option<Format> {
        FORMATS
            .iter()
            .find(|f| f.extensions.iter().any(|e| e.eq_ignore_ascii_case(ext)))
            .map(|f| f.format)
    }

    /// The format `path`'s extension names (any case), if it is a file format.
    pub fn from_path(path: &Path) -> Option<Format> {
        Format::from_extension(path.extension()?.to_str()?)
    }

    /// The registry entry of a file format (`None` for [`Format::Memory`]).
    pub fn info(self) -> Option<&'static FormatInfo> {
        FORMATS.iter().find(|f| f.format == self)
    }
}

/// The extensions of the formats that `keep` accepts, as `.a, .b, ...`.
fn extension_list(keep: impl Fn(&FormatInfo) -> bool) -> String {
    let exts: Vec<String> = (FORMATS.iter().filter(|f| keep(f)))
        .flat_map(|f| f.extensions.iter().map(|e| format!(".{e}")))
        .collect();
    exts.join(", ")
}

/// The names of the formats that `keep` accepts, as `A, B or C`.
fn name_list(keep: impl Fn(&FormatInfo) -> bool) -> String {
    let names: Vec<&str> = FORMATS.iter().filter(|f| keep(f)).map(|f| f.name).collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => names.concat(),
    }
}

/// Loads a mesh; the format follows the extension ([`Format::from_path`]: `.obj`, `.off`,
/// `.ply`, `.gltf` or `.glb`, any case).
///
/// The mesh gets `source`, `format`, `face_line` and `vertex_line` (1-based lines; 0 for binary
/// PLY). Files it refers to must lie in its folder, and [`crate::limits::Limits::system`]
/// bounds it: [`load_with`] sets both.
pub fn load(path: &Path) -> Result<Mesh> {
    load_with(path, &LoadOptions::default())
}

/// [`load`] under `opts`: the file size is checked before reading, the face count before the
/// faces are allocated, and references are opened through [`confine::Folder`].
pub fn load_with(path: &Path, opts: &LoadOptions) -> Result<Mesh> {
    let Some(format) = Format::from_path(path) else {
        return Err(Error::Invalid(format!(
            "{}: unsupported mesh file extension (supported: {})",
            path.display(),
            extension_list(|_| true)
        )));
    };
    let bytes = confine::read_input(path, &opts.limits)?;
    parse_bytes_with(&bytes, format, path, opts)
}

/// Parses the bytes of a mesh file as `load` does; `path` is for messages and `Mesh::source`
/// (nothing is read from it). `Format::Memory` is an `Error::Invalid`.
pub fn parse_bytes(bytes: &[u8], format: Format, path: &Path) -> Result<Mesh> {
    parse_bytes_with(bytes, format, path, &LoadOptions::default())
}

/// [`parse_bytes`] under `opts`; the face count is checked against `opts.limits` once more
/// after parsing (formats without a count up front).
pub fn parse_bytes_with(
    bytes: &[u8],
    format: Format,
    path: &Path,
    opts: &LoadOptions,
) -> Result<Mesh> {
    let Some(info) = format.info() else {
        return Err(Error::Invalid(format!(
            "{}: no file format given",
            path.display()
        )));
    };
    opts.limits
        .check_file_bytes(Some(path), "file size (bytes)", bytes.len() as u64)?;
    let mut mesh = (info.parse)(bytes, path, opts)?;
    opts.limits
        .check_faces(Some(path), mesh.num_faces() as u64)?;
    mesh.source = Some(path.to_path_buf());
    mesh.format = format;
    mesh.load = *opts;
    mesh.choose_fans();
    Ok(mesh)
}

/// Reads the UVs of `mesh` back from the file it was loaded from, with its format's reader
/// (OBJ `vt` indices, PLY per-vertex UVs, glTF `TEXCOORD_0`); seam vertices are split.
///
/// Every corner must have a UV; the file must still have the faces of `mesh`.
pub fn load_uv_mesh(mesh: &Mesh) -> Result<UvMesh> {
    let read = mesh.format.info().and_then(|f| f.read_uv);
    match (&mesh.source, read) {
        (Some(src), Some(read)) => read(mesh, src),
        _ => Err(Error::Invalid(format!(
            "reading UVs needs a mesh loaded from an {} file",
            name_list(|f| f.read_uv.is_some())
        ))),
    }
}

/// Writes `mesh` with UVs in the format `out`'s extension names (any case), with that format's
/// writer: `.obj` ([`write_obj_with_uv_corners`]), `.ply` ([`ply::write_ply_with_uv_corners`]),
/// `.gltf` or `.glb` ([`gltf::write_gltf_with_uv_corners`]).
pub fn write_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    let write = Format::from_path(out)
        .and_then(Format::info)
        .and_then(|f| f.write);
    match write {
        Some(write) => write(mesh, uv, corner, out),
        None => Err(Error::Invalid(format!(
            "{}: unsupported output file extension (supported: {})",
            out.display(),
            extension_list(|f| f.write.is_some())
        ))),
    }
}

#[cfg(test)]
mod test_util;

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;

    #[test]
    fn registry_lists_every_extension_once() {
        let all: Vec<&str> = FORMATS
            .iter()
            .flat_map(|f| f.extensions.iter().copied())
            .collect();
        assert_eq!(all, ["obj", "off", "ply", "gltf", "glb"]);
        assert_eq!(extension_list(|_| true), ".obj, .off, .ply, .gltf, .glb");
        assert_eq!(
            extension_list(|f| f.write.is_some()),
            ".obj, .ply, .gltf, .glb"
        );
        assert_eq!(name_list(|f| f.read_uv.is_some()), "OBJ, PLY or glTF");
        assert_eq!(Format::from_path(Path::new("a/B.GlB")), Some(Format::Gltf));
        assert_eq!(Format::from_path(Path::new("a.stl")), None);
        assert_eq!(Format::from_path(Path::new("obj")), None);
        assert!(Format::Memory.info().is_none());
    }

    #[test]
    fn extension_and_missing_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "a.stl", b"solid\n");
        let e = load(&p).unwrap_err();
        assert!(
            matches!(&e, Error::Invalid(s) if s.contains("a.stl") && s.contains(".obj") && s.contains(".off") && s.contains(".ply"))
        );
        // A `.ply` goes to the PLY reader.
        let p = write(&dir, "a.ply", b"ply\n");
        assert!(matches!(load(&p), Err(Error::Parse { line: 1, .. })));
        let p = write(&dir, "A.OBJ", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        assert_eq!(load(&p).unwrap().num_faces(), 1);
        let missing = dir.path().join("missing.obj");
        assert!(matches!(load(&missing), Err(Error::Io { path, .. }) if path == missing));
    }
}
