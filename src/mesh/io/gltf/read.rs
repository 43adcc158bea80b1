//! glTF reading: the GLB container, buffers and URIs, the validated JSON, accessors read with
//! checked bounds, and the weld into one [`Mesh`] (see the `gltf` module doc).
//!
//! Imports only `io::confine`, `crate::error` and `crate::mesh` types.

use crate::error::{Error, Result};
use crate::mesh::io::confine::{Folder, LoadOptions, MISSING, read_capped, read_input, refusal};
use crate::mesh::{Format, Mesh};
use ::gltf::json;
use base64::Engine as _;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;
use serde_json::Value;
use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

pub(super) const CHUNK_JSON: u32 = 0x4E4F_534A;
pub(super) const CHUNK_BIN: u32 = 0x004E_4942;
/// Largest accessor without a buffer view (all zeros) that is materialised, in bytes.
const MAX_ZERO_FILLED: usize = 64 << 20;
/// Extensions that may be required without changing how the geometry is read.
const HONOURED: &[&str] = &[
    "KHR_texture_transform",
    "KHR_texture_basisu",
    "KHR_lights_punctual",
    "KHR_mesh_quantization",
    "EXT_texture_webp",
    "EXT_texture_avif",
];
const COMPRESSIONS: &[&str] = &["EXT_meshopt_compression", "KHR_meshopt_compression"];
const DRACO: &str = "KHR_draco_mesh_compression";

pub(super) fn err(path: &Path, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line: 0,
        msg: msg.into(),
    }
}

fn to_usize(x: u64, path: &Path, what: &str) -> Result<usize> {
    usize::try_from(x).map_err(|_| err(path, format!("{what}: {x} does not fit in memory")))
}

fn le32(b: &[u8], off: usize) -> Option<u32> {
    let s = b.get(off..off.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
}

/// A parsed, validated glTF asset with its buffers loaded.
pub(super) struct Asset {
    pub(super) path: PathBuf,
    pub(super) glb: bool,
    pub(super) value: Value,
    pub(super) root: json::Root,
    pub(super) buffers: Vec<Vec<u8>>,
    /// How the file and its URIs were read; the writer reads image URIs the same way.
    pub(super) opts: LoadOptions,
}

/// Splits a GLB container (12-byte header, JSON chunk, optional BIN chunk) into its JSON and
/// BIN bytes; anything else is taken as JSON.
pub(super) fn split_container<'a>(
    bytes: &'a [u8],
    path: &Path,
) -> Result<(&'a [u8], Option<&'a [u8]>)> {
    if bytes.get(..4) != Some(b"glTF".as_slice()) {
        return Ok((bytes, None));
    }
    let trunc = |off: usize, what: &str| {
        err(
            path,
            format!(
                "GLB truncated: {what} at byte offset {off} runs past the end ({} bytes)",
                bytes.len()
            ),
        )
    };
    let version = le32(bytes, 4).ok_or_else(|| trunc(4, "the header"))?;
    let length = le32(bytes, 8).ok_or_else(|| trunc(8, "the header"))? as usize;
    if version != 2 {
        return Err(err(
            path,
            format!("GLB version {version} at byte offset 4 (only 2 is supported)"),
        ));
    }
    let data = bytes.get(..length).ok_or_else(|| {
        err(
            path,
            format!(
                "GLB truncated: the header (byte offset 8) declares {length} bytes, the file has {}",
                bytes.len()
            ),
        )
    })?;
    let jlen = le32(data, 12).ok_or_else(|| trunc(12, "the JSON chunk header"))? as usize;
    let jtype = le32(data, 16).ok_or_else(|| trunc(16, "the JSON chunk header"))?;
    if jtype != CHUNK_JSON {
        return Err(err(
            path,
            format!("GLB: the first chunk (byte offset 12) has type {jtype:#010x}, not JSON"),
        ));
    }
    let json = data
        .get(20..20usize.saturating_add(jlen))
        .ok_or_else(|| trunc(12, "the JSON chunk"))?;
    let mut off = 20 + jlen;
    let mut bin = None;
    let mut first = true;
    while off < data.len() {
        let clen = le32(data, off).ok_or_else(|| trunc(off, "a chunk header"))? as usize;
        let ctype = le32(data, off + 4).ok_or_else(|| trunc(off, "a chunk header"))?;
        let start = off + 8;
        let chunk = data
            .get(start..start.saturating_add(clen))
            .ok_or_else(|| trunc(off, "a chunk"))?;
        if ctype == CHUNK_BIN && first {
            bin = Some(chunk);
        }
        first = false;
        off = start + clen;
    }
    Ok((json, bin))
}

/// Decodes `%XX` escapes of a relative URI.
pub(super) fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// External images larger than this are left as URIs, not embedded.
pub(super) const MAX_IMAGE: u64 = 1 << 30;

/// The bytes a URI names: a base64 `data:` URI, or a file of the asset's folder opened through
/// [`Folder::open`] (confined unless `opts.allow_outside_paths`), at most `max` bytes of it (a
/// buffer's `byteLength`). Anything else is an [`Error::Confined`] naming the URI.
pub(super) fn uri_bytes(
    uri: &str,
    path: &Path,
    what: &str,
    max: u64,
    opts: &LoadOptions,
) -> Result<Vec<u8>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (head, payload) = rest
            .split_once(',')
            .ok_or_else(|| err(path, format!("{what}: data URI without a comma")))?;
        if !head.ends_with(";base64") {
            return Err(err(path, format!("{what}: data URI is not base64")));
        }
        // The decoded size is known before decoding: 3 bytes per 4 characters.
        let decoded = (payload.len() as u64 / 4).saturating_mul(3);
        opts.limits
            .check_file_bytes(Some(path), &format!("{what} data URI (bytes)"), decoded)?;
        return base64::engine::general_purpose::STANDARD
            .decode(payload)
            .map_err(|e| err(path, format!("{what}: bad base64 in data URI: {e}")));
    }
    let f = open_uri(uri, path, what, opts)?;
    read_capped(f, max, path, what, &opts.limits)
}

/// Opens the file a relative URI names (see [`uri_bytes`]).
pub(super) fn open_uri(
    uri: &str,
    path: &Path,
    what: &str,
    opts: &LoadOptions,
) -> Result<std::fs::File> {
    if has_scheme(uri) {
        return Err(refusal(
            path,
            what,
            uri,
            "is not a relative file name (only files in the glTF's folder and data: URIs are read)",
        ));
    }
    let rel = percent_decode(uri)
        .ok_or_else(|| err(path, format!("{what}: bad percent-encoding in URI {uri:?}")))?;
    Folder::of(path)?.open(&rel, what, uri, opts.allow_outside_paths)
}

/// Whether a refused image is one the writer keeps as a URI (a remote URI, or a file that is
/// not there) rather than one that would reach outside.
pub(super) fn is_remote_or_missing(e: &Error) -> bool {
    match e {
        Error::Confined {
            reference, reason, ..
        } => {
            (has_scheme(reference) && !reference.to_ascii_lowercase().starts_with("file:"))
                || reason == MISSING
        }
        _ => false,
    }
}

/// Whether `uri` starts with an RFC 3986 scheme (`file:`, `http:`, …; a drive letter `C:` is
/// one too, and is refused as well).
fn has_scheme(uri: &str) -> bool {
    let Some((scheme, _)) = uri.split_once(':') else {
        return false;
    };
    let mut c = scheme.chars();
    c.next().is_some_and(|c| c.is_ascii_alphabetic())
        && c.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'))
}

/// Refuses compressed primitives (Draco, meshopt) naming the extension and primitive, and
/// required extensions that change how geometry is read.
fn check_extensions(v: &Value, path: &Path) -> Result<()> {
    let arr = |v: &Value, k: &str| {
        v.get(k)
            .and_then(Value::as_array)
            .cloned()
            .unwrap_or_default()
    };
    let meshes = arr(v, "meshes");
    for (m, mesh) in meshes.iter().enumerate() {
        for (p, prim) in arr(mesh, "primitives").iter().enumerate() {
            if prim.get("extensions").and_then(|e| e.get(DRACO)).is_some() {
                return Err(err(
                    path,
                    format!(
                        "meshes[{m}].primitives[{p}]: compressed with {DRACO}, which unfold cannot decode (decompress the file first)"
                    ),
                ));
            }
        }
    }
    let accessors = arr(v, "accessors");
    for (k, view) in arr(v, "bufferViews").iter().enumerate() {
        let Some(ext) = COMPRESSIONS
            .iter()
            .find(|e| view.get("extensions").and_then(|x| x.get(**e)).is_some())
        else {
            continue;
        };
        let uses = |a: &Value| {
            a.as_u64()
                .and_then(|a| accessors.get(a as usize))
                .and_then(|a| a.get("bufferView"))
                .and_then(Value::as_u64)
                == Some(k as u64)
        };
        let mut place = format!("bufferViews[{k}]");
        'find: for (m, mesh) in meshes.iter().enumerate() {
            for (p, prim) in arr(mesh, "primitives").iter().enumerate() {
                let attrs = prim.get("attributes").and_then(Value::as_object);
                if prim.get("indices").is_some_and(uses)
                    || attrs.is_some_and(|a| a.values().any(uses))
                {
                    place = format!("meshes[{m}].primitives[{p}] (bufferViews[{k}])");
                    break 'find;
                }
            }
        }
        return Err(err(
            path,
            format!(
                "{place}: compressed with {ext}, which unfold cannot decode (decompress the file first)"
            ),
        ));
    }
    for (i, e) in arr(v, "extensionsRequired").iter().enumerate() {
        let name = e.as_str().unwrap_or("?");
        if !HONOURED.contains(&name) && !name.starts_with("KHR_materials_") {
            return Err(err(
                path,
                format!("extensionsRequired[{i}]: {name} is required, and unfold cannot honour it"),
            ));
        }
    }
    Ok(())
}

/// Parses and validates an asset and loads its buffers. Before any buffer is read, the faces
/// and memory the JSON plans for ([`super::plan::plan`]) are checked against `opts.limits`, and every
/// external image URI is opened as [`uri_bytes`] would (a refused one is an error here).
pub(super) fn read_asset(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<Asset> {
    let (jbytes, bin) = split_container(bytes, path)?;
    let glb = bytes.get(..4) == Some(b"glTF".as_slice());
    let prefix = if glb { "GLB JSON chunk: " } else { "" };
    let json_err = |e: serde_json::Error| Error::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        msg: format!("{prefix}{e}"),
    };
    // Sizes first, from a compact parse, so that a refused file never becomes a JSON tree.
    let (faces, planned) = super::plan::plan(jbytes);
    opts.limits.check_faces(Some(path), faces)?;
    opts.limits.check_memory(
        Some(path),
        "planned memory of the accessors its primitives read and write (bytes)",
        planned,
    )?;
    let value: Value = serde_json::from_slice(jbytes).map_err(json_err)?;
    check_extensions(&value, path)?;
    let mut root: json::Root = serde_json::from_slice(jbytes).map_err(json_err)?;
    // Checked above; the crate would refuse every extension it does not implement itself.
    root.extensions_required.clear();
    // The crate's POSITION check indexes the accessors without a bounds check.
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (s, a) in &prim.attributes {
                if a.value() >= root.accessors.len() {
                    let name = match s {
                        Checked::Valid(s) => s.to_string(),
                        Checked::Invalid => "?".into(),
                    };
                    return Err(err(
                        path,
                        format!(
                            "meshes[{m}].primitives[{p}].attributes.{name}: accessor {} out of range ({} accessors)",
                            a.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    let root = match ::gltf::Document::from_json(root) {
        Ok(d) => d.into_json(),
        Err(::gltf::Error::Validation(errs)) => {
            let list: Vec<String> = errs
                .iter()
                .take(5)
                .map(|(p, e)| format!("{p}: {e}"))
                .collect();
            return Err(err(path, format!("invalid glTF: {}", list.join("; "))));
        }
        Err(e) => return Err(err(path, format!("invalid glTF: {e}"))),
    };
    for (i, img) in root.images.iter().enumerate() {
        if let Some(u) = img.uri.as_deref().filter(|u| !u.starts_with("data:")) {
            let what = format!("images[{i}]");
            match open_uri(u, path, &what, opts) {
                // A remote or missing image is kept as a URI by the writer; a refused one is
                // an error.
                Err(e @ Error::Confined { .. }) if !is_remote_or_missing(&e) => return Err(e),
                _ => {}
            }
        }
    }
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, b) in root.buffers.iter().enumerate() {
        let what = format!("buffers[{i}]");
        let len = to_usize(b.byte_length.0, path, &what)?;
        opts.limits
            .check_file_bytes(Some(path), &format!("{what} byteLength"), len as u64)?;
        let mut data = match (&b.uri, bin) {
            (Some(u), _) => uri_bytes(u, path, &what, len as u64, opts)?,
            (None, Some(bin)) if i == 0 => bin.to_vec(),
            (None, _) => {
                return Err(err(
                    path,
                    format!("{what}: no uri and no GLB BIN chunk for it (missing buffer)"),
                ));
            }
        };
        if data.len() < len {
            return Err(err(
                path,
                format!(
                    "{what}: byteLength {len} but only {} bytes are there",
                    data.len()
                ),
            ));
        }
        data.truncate(len);
        buffers.push(data);
    }
    Ok(Asset {
        path: path.to_path_buf(),
        glb,
        value,
        root,
        buffers,
        opts: *opts,
    })
}

/// An accessor's elements, densely packed (sparse substitution applied).
pub(super) struct Dense {
    pub(super) comp: ComponentType,
    pub(super) comps: usize,
    pub(super) normalized: bool,
    pub(super) count: usize,
    pub(super) data: Vec<u8>,
}

impl Dense {
    pub(super) fn elem(&self) -> usize {
        self.comps * self.comp.size()
    }
    pub(super) fn element(&self, i: usize) -> Option<&[u8]> {
        let e = self.elem();
        self.data.get(i.checked_mul(e)?..(i + 1).checked_mul(e)?)
    }
    /// Component `c` of element `i` as stored (no normalisation).
    pub(super) fn raw(&self, i: usize, c: usize) -> Option<f64> {
        let e = self.element(i)?;
        let s = self.comp.size();
        let b = e.get(c * s..(c + 1) * s)?;
        Some(match self.comp {
            ComponentType::I8 => b[0] as i8 as f64,
            ComponentType::U8 => b[0] as f64,
            ComponentType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            ComponentType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            ComponentType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            ComponentType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        })
    }
    /// Component value as the shader sees it (normalised integers mapped to [-1, 1] / [0, 1]).
    pub(super) fn value(&self, i: usize, c: usize) -> Option<f64> {
        let x = self.raw(i, c)?;
        Some(if !self.normalized {
            x
        } else {
            match self.comp {
                ComponentType::I8 => (x / 127.0).max(-1.0),
                ComponentType::U8 => x / 255.0,
                ComponentType::I16 => (x / 32767.0).max(-1.0),
                ComponentType::U16 => x / 65535.0,
                _ => x,
            }
        })
    }
}

impl Asset {
    pub(super) fn view(&self, v: usize, what: &str) -> Result<(&[u8], Option<usize>)> {
        let p = &self.path;
        let view = self
            .root
            .buffer_views
            .get(v)
            .ok_or_else(|| err(p, format!("{what}: bufferViews[{v}] does not exist")))?;
        let b = view.buffer.value();
        let buf = self
            .buffers
            .get(b)
            .ok_or_else(|| err(p, format!("bufferViews[{v}]: buffers[{b}] does not exist")))?;
        let off = to_usize(view.byte_offset.map_or(0, |o| o.0), p, what)?;
        let len = to_usize(view.byte_length.0, p, what)?;
        let bytes = off
            .checked_add(len)
            .and_then(|end| buf.get(off..end))
            .ok_or_else(|| {
                err(
                    p,
                    format!(
                        "bufferViews[{v}]: bytes {off}..{} lie past the end of buffers[{b}] ({} bytes)",
                        off as u128 + len as u128,
                        buf.len()
                    ),
                )
            })?;
        Ok((bytes, view.byte_stride.map(|s| s.0).filter(|&s| s > 0)))
    }

    /// Reads accessor `index`; `what` is the JSON path that refers to it.
    pub(super) fn accessor(&self, index: usize, what: &str) -> Result<Dense> {
        let p = &self.path;
        let here = format!("{what} (accessors[{index}])");
        let acc = self
            .root
            .accessors
            .get(index)
            .ok_or_else(|| err(p, format!("{what}: accessor {index} out of range")))?;
        let (Checked::Valid(comp), Checked::Valid(ty)) = (&acc.component_type, &acc.type_) else {
            return Err(err(p, format!("{here}: invalid componentType or type")));
        };
        let comp = comp.0;
        if matches!(ty, Type::Mat2 | Type::Mat3 | Type::Mat4) {
            return Err(err(
                p,
                format!("{here}: matrix accessors are not vertex data"),
            ));
        }
        let comps = ty.multiplicity();
        let elem = comps * comp.size();
        let count = to_usize(acc.count.0, p, &here)?;
        let total = count
            .checked_mul(elem)
            .ok_or_else(|| err(p, format!("{here}: count {count} too large")))?;
        let mut data = match acc.buffer_view {
            Some(v) => {
                let (bytes, stride) = self.view(v.value(), &here)?;
                let stride = stride.unwrap_or(elem);
                if stride < elem {
                    return Err(err(
                        p,
                        format!("{here}: byteStride {stride} is less than the element size {elem}"),
                    ));
                }
                let off = to_usize(acc.byte_offset.map_or(0, |o| o.0), p, &here)?;
                let need = if count == 0 {
                    Some(off)
                } else {
                    (count - 1)
                        .checked_mul(stride)
                        .and_then(|x| x.checked_add(off))
                        .and_then(|x| x.checked_add(elem))
                };
                match need {
                    Some(n) if n <= bytes.len() => {}
                    _ => {
                        return Err(err(
                            p,
                            format!(
                                "{here}: {count} elements of {elem} bytes (stride {stride}, offset {off}) do not fit in bufferViews[{}] ({} bytes)",
                                v.value(),
                                bytes.len()
                            ),
                        ));
                    }
                }
                let mut d = Vec::with_capacity(total);
                for i in 0..count {
                    let s = off + i * stride;
                    d.extend_from_slice(&bytes[s..s + elem]);
                }
                d
            }
            None => {
                if total > MAX_ZERO_FILLED {
                    return Err(err(
                        p,
                        format!(
                            "{here}: {count} elements without a bufferView (over {MAX_ZERO_FILLED} bytes)"
                        ),
                    ));
                }
                vec![0; total]
            }
        };
        if let Some(sp) = &acc.sparse {
            let n = to_usize(sp.count.0, p, &here)?;
            if n > count {
                return Err(err(
                    p,
                    format!("{here}.sparse: count {n} exceeds the accessor's {count}"),
                ));
            }
            let Checked::Valid(it) = &sp.indices.component_type else {
                return Err(err(
                    p,
                    format!("{here}.sparse.indices: invalid componentType"),
                ));
            };
            let isz = it.0.size();
            let (ib, _) = self.view(sp.indices.buffer_view.value(), &here)?;
            let ioff = to_usize(sp.indices.byte_offset.0, p, &here)?;
            let ib = n
                .checked_mul(isz)
                .and_then(|l| ib.get(ioff..ioff.checked_add(l)?))
                .ok_or_else(|| err(p, format!("{here}.sparse.indices: out of its bufferView")))?;
            let (vb, _) = self.view(sp.values.buffer_view.value(), &here)?;
            let voff = to_usize(sp.values.byte_offset.0, p, &here)?;
            let vb = n
                .checked_mul(elem)
                .and_then(|l| vb.get(voff..voff.checked_add(l)?))
                .ok_or_else(|| err(p, format!("{here}.sparse.values: out of its bufferView")))?;
            for k in 0..n {
                let b = &ib[k * isz..(k + 1) * isz];
                let i = match isz {
                    1 => b[0] as usize,
                    2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                };
                let dst = i
                    .checked_mul(elem)
                    .and_then(|s| data.get_mut(s..s + elem))
                    .ok_or_else(|| {
                        err(
                            p,
                            format!("{here}.sparse.indices[{k}]: index {i} out of range ({count} elements)"),
                        )
                    })?;
                dst.copy_from_slice(&vb[k * elem..(k + 1) * elem]);
            }
        }
        Ok(Dense {
            comp,
            comps,
            normalized: acc.normalized,
            count,
            data,
        })
    }
}

/// One unwrapped primitive: its faces in the welded mesh and its vertex count.
pub(super) struct Prim {
    pub(super) mesh: usize,
    pub(super) prim: usize,
    pub(super) faces: Range<usize>,
    pub(super) vertices: usize,
}

/// The welded mesh of an asset, and for each face corner its primitive's vertex index.
pub(super) struct Welded {
    pub(super) mesh: Mesh,
    pub(super) prims: Vec<Prim>,
    /// Original vertex of each face corner (3 per face, in face order).
    pub(super) orig: Vec<u32>,
    /// Primitives not unwrapped: `(mesh, primitive, reason)`.
    pub(super) skipped: Vec<(usize, usize, &'static str)>,
}

/// Triangles of a primitive's index list, per the spec's topology rules.
pub(super) fn triangles(mode: Mode, idx: &[u32], here: &str, path: &Path) -> Result<Vec<[u32; 3]>> {
    let n = idx.len();
    let mut t = Vec::new();
    match mode {
        Mode::Triangles => {
            if !n.is_multiple_of(3) {
                return Err(err(
                    path,
                    format!("{here}: {n} indices is not a multiple of 3 (mode TRIANGLES)"),
                ));
            }
            t.extend(idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]));
        }
        Mode::TriangleStrip => {
            for i in 0..n.saturating_sub(2) {
                let o = i % 2;
                t.push([idx[i], idx[i + 1 + o], idx[i + 2 - o]]);
            }
            t.retain(|c| c[0] != c[1] && c[1] != c[2] && c[0] != c[2]);
        }
        Mode::TriangleFan => {
            for i in 0..n.saturating_sub(2) {
                t.push([idx[i + 1], idx[i + 2], idx[0]]);
            }
            t.retain(|c| c[0] != c[1] && c[1] != c[2] && c[0] != c[2]);
        }
        _ => {}
    }
    Ok(t)
}

/// Reads `src` again and welds it; an error unless it still gives `mesh` (the UV read-back
/// and the writer both edit the file `mesh` was loaded from).
pub(super) fn reload(mesh: &Mesh, src: &Path) -> Result<(Asset, Welded)> {
    let bytes = read_input(src, &mesh.load.limits)?;
    let asset = read_asset(&bytes, src, &mesh.load)?;
    let w = weld(&asset)?;
    if w.mesh.positions != mesh.positions || w.mesh.face_vertices != mesh.face_vertices {
        return Err(Error::Invalid(format!(
            "{}: the file no longer gives this mesh (changed since it was loaded?)",
            src.display()
        )));
    }
    Ok((asset, w))
}

pub(super) fn weld(asset: &Asset) -> Result<Welded> {
    let path = &asset.path;
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut tris: Vec<[u32; 3]> = Vec::new();
    let mut orig = Vec::new();
    let mut prims = Vec::new();
    let mut skipped = Vec::new();
    for (mi, m) in asset.root.meshes.iter().enumerate() {
        let mut map: HashMap<[u64; 3], u32> = HashMap::new();
        for (pi, p) in m.primitives.iter().enumerate() {
            let here = format!("meshes[{mi}].primitives[{pi}]");
            let Checked::Valid(mode) = p.mode else {
                return Err(err(path, format!("{here}.mode: invalid")));
            };
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                skipped.push((mi, pi, "points or lines"));
                continue;
            }
            let Some(pa) = p.attributes.get(&Checked::Valid(Semantic::Positions)) else {
                return Err(err(path, format!("{here}: no POSITION attribute")));
            };
            let what = format!("{here}.attributes.POSITION");
            let pos = asset.accessor(pa.value(), &what)?;
            if pos.comps != 3 {
                return Err(err(path, format!("{what}: not VEC3")));
            }
            let n = pos.count;
            let mut wv = Vec::with_capacity(n);
            for v in 0..n {
                let mut c = [0.0; 3];
                for (k, x) in c.iter_mut().enumerate() {
                    *x = pos.value(v, k).unwrap_or(f64::NAN);
                }
                if !c.iter().all(|x| x.is_finite()) {
                    return Err(err(
                        path,
                        format!(
                            "{what} (accessors[{}]) element {v}: coordinate is NaN or infinite",
                            pa.value()
                        ),
                    ));
                }
                // `+ 0.0` makes -0 equal to +0.
                let key = c.map(|x| (x + 0.0).to_bits());
                let next = u32::try_from(positions.len())
                    .map_err(|_| err(path, format!("{what}: too many vertices")))?;
                let id = *map.entry(key).or_insert_with(|| {
                    positions.push(c);
                    next
                });
                wv.push(id);
            }
            let idx: Vec<u32> = match p.indices {
                Some(ia) => {
                    let what = format!("{here}.indices");
                    let d = asset.accessor(ia.value(), &what)?;
                    if d.comps != 1
                        || d.normalized
                        || !matches!(
                            d.comp,
                            ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                        )
                    {
                        return Err(err(
                            path,
                            format!("{what} (accessors[{}]): not unsigned SCALAR", ia.value()),
                        ));
                    }
                    let mut out = Vec::with_capacity(d.count);
                    for e in 0..d.count {
                        let x = d.raw(e, 0).unwrap_or(f64::INFINITY);
                        if !(x < n as f64) {
                            return Err(err(
                                path,
                                format!(
                                    "{what} (accessors[{}]) element {e}: vertex index {x} out of range ({n} vertices)",
                                    ia.value()
                                ),
                            ));
                        }
                        out.push(x as u32);
                    }
                    out
                }
                None => (0..n)
                    .map(|v| u32::try_from(v).unwrap_or(u32::MAX))
                    .collect(),
            };
            let t = triangles(mode, &idx, &here, path)?;
            if t.is_empty() {
                skipped.push((mi, pi, "no triangles"));
                continue;
            }
            let start = tris.len();
            for c in &t {
                tris.push(c.map(|v| wv[v as usize]));
                orig.extend_from_slice(c);
            }
            prims.push(Prim {
                mesh: mi,
                prim: pi,
                faces: start..tris.len(),
                vertices: n,
            });
        }
    }
    let mut mesh = Mesh::from_triangles(positions, tris)?;
    mesh.source = Some(path.clone());
    mesh.format = Format::Gltf;
    // Each triangle primitive's material (+ 1; 0 for none), kept where there are several.
    let material = |p: &Prim| {
        let prim = asset
            .root
            .meshes
            .get(p.mesh)
            .and_then(|m| m.primitives.get(p.prim));
        prim.and_then(|q| q.material)
            .map_or(0, |m| m.value() as u32 + 1)
    };
    let first = prims.first().map(material);
    if prims.iter().any(|p| Some(material(p)) != first) {
        mesh.face_material = vec![0; mesh.num_faces()];
        for p in &prims {
            let m = material(p);
            for f in p.faces.clone() {
                if let Some(slot) = mesh.face_material.get_mut(f) {
                    *slot = m;
                }
            }
        }
    }
    Ok(Welded {
        mesh,
        prims,
        orig,
        skipped,
    })
}
