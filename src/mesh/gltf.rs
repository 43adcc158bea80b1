//! glTF 2.0 (`.gltf`, `.glb`) in and out, after the Khronos glTF 2.0 specification
//! (registry.khronos.org/glTF/specs/2.0/glTF-2.0.html).
//!
//! Reading: the GLB container is split here (errors name byte offsets), the JSON is parsed and
//! validated by the `gltf` crate, and accessors are read here with checked bounds. Primitives of
//! mode TRIANGLES, TRIANGLE_STRIP and TRIANGLE_FAN are taken (strips and fans become triangles;
//! strip/fan triangles that repeat an index are dropped); POINTS and LINES primitives are
//! skipped, and kept as they are on output. Vertices are welded by exact position (f32 values,
//! `-0 == 0`) within each glTF mesh, across its primitives; different meshes stay separate.
//! Node transforms are not applied: each mesh is unwrapped once, in its own space.
//!
//! Writing edits the input's JSON as a `serde_json::Value`, so everything it holds survives;
//! each unwrapped primitive gets new accessors in which vertices are split at UV seams (every
//! attribute and morph-target attribute duplicated), a new `TEXCOORD_<uv_set>` and new indices.
//! Old accessors and buffer views keep their indices (and bytes), so whatever else refers to
//! them still works. All buffers become one: the GLB BIN chunk, or for `.gltf` an embedded
//! `data:` URI (one file, written atomically). External images (PNG, JPEG, WebP, KTX2) are
//! embedded as buffer views; others keep their URI, relative to the output.
//! UVs are written as glTF wants them: `(u, 1 - v)`, origin at the top left.

use crate::error::{Error, Result};
use crate::mesh::io::{UvMesh, atomic_write};
use crate::mesh::{Format, Mesh};
use ::gltf::json;
use base64::Engine as _;
use json::accessor::{ComponentType, Type};
use json::mesh::{Mode, Semantic};
use json::validation::Checked;
use serde_json::{Map, Value, json as js};
use std::collections::{BTreeSet, HashMap};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

const CHUNK_JSON: u32 = 0x4E4F_534A;
const CHUNK_BIN: u32 = 0x004E_4942;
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

fn err(path: &Path, msg: impl Into<String>) -> Error {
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
struct Asset {
    path: PathBuf,
    glb: bool,
    value: Value,
    root: json::Root,
    buffers: Vec<Vec<u8>>,
}

/// Splits a GLB container (12-byte header, JSON chunk, optional BIN chunk) into its JSON and
/// BIN bytes; anything else is taken as JSON.
fn split_container<'a>(bytes: &'a [u8], path: &Path) -> Result<(&'a [u8], Option<&'a [u8]>)> {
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
fn percent_decode(uri: &str) -> Option<String> {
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

/// The bytes a URI names: a base64 `data:` URI, or a file relative to the asset's directory.
/// External images larger than this are left as URIs, not embedded.
const MAX_IMAGE: u64 = 1 << 30;

/// At most `max` bytes are read from a file (a buffer's `byteLength`).
fn uri_bytes(uri: &str, path: &Path, what: &str, max: u64) -> Result<Vec<u8>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (head, payload) = rest
            .split_once(',')
            .ok_or_else(|| err(path, format!("{what}: data URI without a comma")))?;
        if !head.ends_with(";base64") {
            return Err(err(path, format!("{what}: data URI is not base64")));
        }
        return base64::engine::general_purpose::STANDARD
            .decode(payload)
            .map_err(|e| err(path, format!("{what}: bad base64 in data URI: {e}")));
    }
    if uri.contains("://") {
        return Err(err(
            path,
            format!("{what}: URI {uri:?} is not a relative file (only files and data: URIs)"),
        ));
    }
    let rel = percent_decode(uri)
        .ok_or_else(|| err(path, format!("{what}: bad percent-encoding in URI {uri:?}")))?;
    // Relative to the asset only, and a regular file: an absolute path or a device such as
    // /dev/zero in a hostile file must not be read (it could hang or exhaust memory).
    if Path::new(&rel).has_root() || rel.starts_with('/') || rel.starts_with('\\') {
        return Err(err(
            path,
            format!("{what}: URI {uri:?} is an absolute path (only relative files and data: URIs)"),
        ));
    }
    let file = match path.parent() {
        Some(p) => p.join(&rel),
        None => PathBuf::from(&rel),
    };
    let cannot =
        |e: std::io::Error| err(path, format!("{what}: cannot read {}: {e}", file.display()));
    // The handle that is checked is the one read, and no more than `max` bytes of it.
    let f = std::fs::File::open(&file).map_err(cannot)?;
    let meta = f.metadata().map_err(cannot)?;
    if !meta.is_file() {
        return Err(err(
            path,
            format!("{what}: {} is not a regular file", file.display()),
        ));
    }
    let mut out = Vec::with_capacity(meta.len().min(max).min(1 << 30) as usize);
    std::io::Read::read_to_end(&mut std::io::Read::take(f, max), &mut out).map_err(cannot)?;
    Ok(out)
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

/// Parses and validates an asset and loads its buffers.
fn read_asset(bytes: &[u8], path: &Path) -> Result<Asset> {
    let (jbytes, bin) = split_container(bytes, path)?;
    let glb = bytes.get(..4) == Some(b"glTF".as_slice());
    let prefix = if glb { "GLB JSON chunk: " } else { "" };
    let json_err = |e: serde_json::Error| Error::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        msg: format!("{prefix}{e}"),
    };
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
    let mut buffers = Vec::with_capacity(root.buffers.len());
    for (i, b) in root.buffers.iter().enumerate() {
        let what = format!("buffers[{i}]");
        let len = to_usize(b.byte_length.0, path, &what)?;
        let mut data = match (&b.uri, bin) {
            (Some(u), _) => uri_bytes(u, path, &what, len as u64)?,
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
    })
}

/// An accessor's elements, densely packed (sparse substitution applied).
struct Dense {
    comp: ComponentType,
    comps: usize,
    normalized: bool,
    count: usize,
    data: Vec<u8>,
}

impl Dense {
    fn elem(&self) -> usize {
        self.comps * self.comp.size()
    }
    fn element(&self, i: usize) -> Option<&[u8]> {
        let e = self.elem();
        self.data.get(i.checked_mul(e)?..(i + 1).checked_mul(e)?)
    }
    /// Component `c` of element `i` as stored (no normalisation).
    fn raw(&self, i: usize, c: usize) -> Option<f64> {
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
    fn value(&self, i: usize, c: usize) -> Option<f64> {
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
    fn view(&self, v: usize, what: &str) -> Result<(&[u8], Option<usize>)> {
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
    fn accessor(&self, index: usize, what: &str) -> Result<Dense> {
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
struct Prim {
    mesh: usize,
    prim: usize,
    faces: Range<usize>,
    vertices: usize,
}

/// The welded mesh of an asset, and for each face corner its primitive's vertex index.
struct Welded {
    mesh: Mesh,
    prims: Vec<Prim>,
    /// Original vertex of each face corner (3 per face, in face order).
    orig: Vec<u32>,
    /// Primitives not unwrapped: `(mesh, primitive, reason)`.
    skipped: Vec<(usize, usize, &'static str)>,
}

/// Triangles of a primitive's index list, per the spec's topology rules.
fn triangles(mode: Mode, idx: &[u32], here: &str, path: &Path) -> Result<Vec<[u32; 3]>> {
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
fn reload(mesh: &Mesh, src: &Path) -> Result<(Asset, Welded)> {
    let bytes = std::fs::read(src).map_err(|e| Error::io(src, e))?;
    let asset = read_asset(&bytes, src)?;
    let w = weld(&asset)?;
    if w.mesh.positions != mesh.positions || w.mesh.face_vertices != mesh.face_vertices {
        return Err(Error::Invalid(format!(
            "{}: the file no longer gives this mesh (changed since it was loaded?)",
            src.display()
        )));
    }
    Ok((asset, w))
}

fn weld(asset: &Asset) -> Result<Welded> {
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
    Ok(Welded {
        mesh,
        prims,
        orig,
        skipped,
    })
}

/// Loads a `.gltf` or `.glb` file as one welded mesh (see the module doc).
pub fn load(path: &Path) -> Result<Mesh> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse(&bytes, path)
}

/// Parses glTF JSON or GLB `bytes`; `path` names the file in errors and is where relative
/// URIs are resolved (beside it). The mesh's `source` is `path`, its format [`Format::Gltf`].
pub fn parse(bytes: &[u8], path: &Path) -> Result<Mesh> {
    Ok(weld(&read_asset(bytes, path)?)?.mesh)
}

/// The UVs of `mesh`, loaded from the glTF file `src`: each face corner takes `TEXCOORD_0` of
/// its original (unwelded) vertex, read as `(u, 1 - v)` to undo the writer's flip. Welded
/// vertices are split where their corners' UVs differ, as `io::load_uv_mesh` does for OBJ
/// (extra vertices appended in order of first use). Every triangle primitive needs a VEC2
/// `TEXCOORD_0` with one finite element per vertex; the file must still give `mesh`.
pub fn load_uv_mesh(mesh: &Mesh, src: &Path) -> Result<UvMesh> {
    let (asset, w) = reload(mesh, src)?;
    let n = mesh.num_vertices();
    let too_many = || err(src, "too many vertices once split at UV seams");
    let mut xref: Vec<u32> = (0..u32::try_from(n).map_err(|_| too_many())?).collect();
    let mut uv: Vec<[f64; 2]> = vec![[0.0; 2]; n];
    // UV (as bits) each welded vertex carries, once a corner has claimed it.
    let mut claimed: Vec<Option<[u64; 2]>> = vec![None; n];
    let mut extra: HashMap<(u32, [u64; 2]), u32> = HashMap::new();
    let mut corners: Vec<u32> = Vec::with_capacity(mesh.face_vertices.len());
    for p in &w.prims {
        let here = format!("meshes[{}].primitives[{}]", p.mesh, p.prim);
        let ta = asset
            .root
            .meshes
            .get(p.mesh)
            .and_then(|m| m.primitives.get(p.prim))
            .and_then(|q| q.attributes.get(&Checked::Valid(Semantic::TexCoords(0))))
            .ok_or_else(|| err(src, format!("{here}: no TEXCOORD_0 attribute, so no UVs")))?;
        let what = format!("{here}.attributes.TEXCOORD_0 (accessors[{}])", ta.value());
        let d = asset.accessor(ta.value(), &what)?;
        if d.comps != 2 || d.count != p.vertices {
            return Err(err(
                src,
                format!(
                    "{what}: {} elements of {} components, expected {} VEC2",
                    d.count, d.comps, p.vertices
                ),
            ));
        }
        for j in 3 * p.faces.start..3 * p.faces.end {
            let (Some(&o), Some(&v)) = (w.orig.get(j), w.mesh.face_vertices.get(j)) else {
                return Err(err(src, format!("{here}: corner {j} missing")));
            };
            let t = match (d.value(o as usize, 0), d.value(o as usize, 1)) {
                (Some(a), Some(b)) if a.is_finite() && b.is_finite() => [a, 1.0 - b],
                _ => {
                    return Err(err(
                        src,
                        format!("{what} element {o}: UV is missing, NaN or infinite"),
                    ));
                }
            };
            // `+ 0.0` makes -0 equal to +0.
            let key = t.map(|x| (x + 0.0).to_bits());
            let id = match claimed.get_mut(v as usize) {
                Some(c @ None) => {
                    *c = Some(key);
                    if let Some(slot) = uv.get_mut(v as usize) {
                        *slot = t;
                    }
                    v
                }
                Some(Some(k)) if *k == key => v,
                _ => match extra.get(&(v, key)) {
                    Some(&id) => id,
                    None => {
                        let id = u32::try_from(xref.len()).map_err(|_| too_many())?;
                        xref.push(v);
                        uv.push(t);
                        extra.insert((v, key), id);
                        id
                    }
                },
            };
            corners.push(id);
        }
    }
    if corners.len() != mesh.face_vertices.len() {
        return Err(err(src, "the primitives do not give every face its UVs"));
    }
    UvMesh::split(mesh, xref, uv, &corners)
}

/// What a glTF file holds, for `unfold info`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Description {
    /// `"glb"` or `"gltf"`.
    pub container: &'static str,
    pub meshes: usize,
    pub primitives: usize,
    /// Primitives read as triangles.
    pub triangle_primitives: usize,
    /// Primitives skipped (points, lines, or no triangles).
    pub skipped_primitives: usize,
    pub nodes: usize,
    pub materials: usize,
    pub accessors: usize,
    pub images: usize,
    pub animations: usize,
    pub skins: usize,
    /// Morph targets over all primitives.
    pub morph_targets: usize,
    /// Attribute semantics used by any primitive, sorted.
    pub attributes: Vec<String>,
    pub extensions_used: Vec<String>,
}

/// Describes the glTF file at `path` (reads and validates it as [`load`] does).
pub fn describe(path: &Path) -> Result<Description> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let asset = read_asset(&bytes, path)?;
    let w = weld(&asset)?;
    let r = &asset.root;
    let mut attributes = BTreeSet::new();
    let mut morph_targets = 0;
    for m in &r.meshes {
        for p in &m.primitives {
            for s in p.attributes.keys() {
                if let Checked::Valid(s) = s {
                    attributes.insert(s.to_string());
                }
            }
            morph_targets += p.targets.as_ref().map_or(0, Vec::len);
        }
    }
    Ok(Description {
        container: if asset.glb { "glb" } else { "gltf" },
        meshes: r.meshes.len(),
        primitives: r.meshes.iter().map(|m| m.primitives.len()).sum(),
        triangle_primitives: w.prims.len(),
        skipped_primitives: w.skipped.len(),
        nodes: r.nodes.len(),
        materials: r.materials.len(),
        accessors: r.accessors.len(),
        images: r.images.len(),
        animations: r.animations.len(),
        skins: r.skins.len(),
        morph_targets,
        attributes: attributes.into_iter().collect(),
        extensions_used: r.extensions_used.clone(),
    })
}

/// Options of the glTF writer.
#[derive(Debug, Clone, Copy, Default)]
pub struct WriteOptions {
    /// The UV set written: `TEXCOORD_<uv_set>` (replaced if present).
    pub uv_set: u32,
}

/// Writes `mesh` as glTF (`.glb` if `out` ends so, any case; `.gltf` JSON otherwise) with the
/// UVs `uv`, `corner[j]` naming the UV of polygon corner `j` (`face_vertices` order), or one UV
/// per vertex without `corner` — the contract of `io::write_obj_with_uv_corners`.
///
/// A mesh loaded from glTF is written as its source edited (the source is re-read and
/// re-welded, and must still give `mesh`: typed error otherwise); any other mesh as a fresh
/// glTF with POSITION, TEXCOORD_0 and indices. Atomic; `out` must not be the source.
pub fn write_gltf_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    write_gltf_with_uv_corners_opts(mesh, uv, corner, out, &WriteOptions::default())
}

/// As [`write_gltf_with_uv_corners`], with options (the UV set).
pub fn write_gltf_with_uv_corners_opts(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
    opts: &WriteOptions,
) -> Result<()> {
    super::io::check_uv_args(mesh, uv, corner, out)?;
    let glb = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
    let (json, bin) = match (&mesh.source, mesh.format) {
        (Some(src), Format::Gltf) => {
            let (asset, w) = reload(mesh, src)?;
            edit(&asset, &w, uv, corner, opts)?
        }
        _ => fresh(mesh, uv, corner, opts)?,
    };
    let bytes = if glb {
        glb_bytes(&json, &bin)?
    } else {
        let mut json = json;
        if !bin.is_empty() {
            let uri = format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&bin)
            );
            if let Some(b) = json.pointer_mut("/buffers/0") {
                b["uri"] = Value::from(uri);
            }
        }
        serde_json::to_vec_pretty(&json).map_err(|e| Error::Invalid(e.to_string()))?
    };
    atomic_write(out, |w| w.write_all(&bytes).map_err(|e| Error::io(out, e)))
}

/// The output JSON and its one binary buffer, being built.
struct Out {
    json: Value,
    buf: Vec<u8>,
}

impl Out {
    fn pad(&mut self) {
        while !self.buf.len().is_multiple_of(4) {
            self.buf.push(0);
        }
    }
    fn push(&mut self, key: &str, v: Value) -> usize {
        if !self.json[key].is_array() {
            self.json[key] = Value::Array(Vec::new());
        }
        match self.json[key].as_array_mut() {
            Some(a) => {
                a.push(v);
                a.len() - 1
            }
            None => 0,
        }
    }
    /// Appends `elems` (each `elem` bytes) as a 4-byte aligned buffer view; vertex data gets a
    /// stride rounded up to 4 as the spec asks.
    fn view(&mut self, elems: &[&[u8]], elem: usize, target: Option<u32>) -> usize {
        self.pad();
        let start = self.buf.len();
        let stride = if target == Some(34962) {
            elem.div_ceil(4) * 4
        } else {
            elem
        };
        for e in elems {
            self.buf.extend_from_slice(e);
            self.buf.extend(std::iter::repeat_n(0, stride - e.len()));
        }
        let mut v = js!({"buffer": 0, "byteOffset": start, "byteLength": self.buf.len() - start});
        if let Some(t) = target {
            v["target"] = t.into();
        }
        if stride != elem {
            v["byteStride"] = stride.into();
        }
        self.push("bufferViews", v)
    }
}

fn comp_value(comp: ComponentType, x: f64) -> Value {
    if comp == ComponentType::F32 {
        Value::from(x)
    } else {
        Value::from(x as i64)
    }
}

/// A new accessor holding `orig`'s elements `pick`, like `template` (its JSON), min/max
/// recomputed where it had them.
fn gathered(out: &mut Out, d: &Dense, template: &Value, pick: &[u32], here: &str) -> Result<usize> {
    let mut elems = Vec::with_capacity(pick.len());
    for &v in pick {
        elems.push(
            d.element(v as usize)
                .ok_or_else(|| Error::Invalid(format!("{here}: element {v} missing")))?,
        );
    }
    let view = out.view(&elems, d.elem(), Some(34962));
    let mut a = match template {
        Value::Object(m) => m.clone(),
        _ => Map::new(),
    };
    a.remove("sparse");
    a.remove("byteOffset");
    a.insert("bufferView".into(), view.into());
    a.insert("count".into(), pick.len().into());
    for (key, better) in [("min", f64::min as fn(f64, f64) -> f64), ("max", f64::max)] {
        if a.contains_key(key) {
            let mut m = vec![None::<f64>; d.comps];
            for &v in pick {
                for (c, slot) in m.iter_mut().enumerate() {
                    let x = d.raw(v as usize, c).unwrap_or(0.0);
                    *slot = Some(slot.map_or(x, |s| better(s, x)));
                }
            }
            let vals: Vec<Value> = m
                .into_iter()
                .map(|x| comp_value(d.comp, x.unwrap_or(0.0)))
                .collect();
            a.insert(key.into(), Value::Array(vals));
        }
    }
    Ok(out.push("accessors", Value::Object(a)))
}

fn uv_accessor(out: &mut Out, uv: &[[f64; 2]], pick: &[u32]) -> Result<usize> {
    let mut bytes = Vec::with_capacity(pick.len());
    for &t in pick {
        let p = uv
            .get(t as usize)
            .ok_or_else(|| Error::Invalid(format!("UV {t} missing")))?;
        let mut b = [0u8; 8];
        b[..4].copy_from_slice(&(p[0] as f32).to_le_bytes());
        b[4..].copy_from_slice(&((1.0 - p[1]) as f32).to_le_bytes());
        bytes.push(b);
    }
    let elems: Vec<&[u8]> = bytes.iter().map(|b| b.as_slice()).collect();
    let view = out.view(&elems, 8, Some(34962));
    Ok(out.push(
        "accessors",
        js!({"bufferView": view, "componentType": 5126, "count": pick.len(), "type": "VEC2"}),
    ))
}

fn index_accessor(out: &mut Out, idx: &[u32], vertices: usize) -> usize {
    let small = vertices < 65535;
    let bytes: Vec<u8> = if small {
        idx.iter().flat_map(|&i| (i as u16).to_le_bytes()).collect()
    } else {
        idx.iter().flat_map(|&i| i.to_le_bytes()).collect()
    };
    let elem = if small { 2 } else { 4 };
    let elems: Vec<&[u8]> = bytes.chunks_exact(elem).collect();
    let view = out.view(&elems, elem, Some(34963));
    out.push(
        "accessors",
        js!({"bufferView": view, "componentType": if small { 5123 } else { 5125 },
             "count": idx.len(), "type": "SCALAR"}),
    )
}

/// UV index of polygon corner `j` of a mesh whose vertex there is `v`.
fn uv_of(corner: Option<&[u32]>, j: usize, v: u32) -> Result<u32> {
    match corner {
        None => Ok(v),
        Some(c) => c
            .get(j)
            .copied()
            .ok_or_else(|| Error::Invalid(format!("corner {j} has no UV"))),
    }
}

/// The source asset's JSON and buffers with the UVs written in (see the module doc).
fn edit(
    asset: &Asset,
    w: &Welded,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    opts: &WriteOptions,
) -> Result<(Value, Vec<u8>)> {
    let path = &asset.path;
    let mut out = Out {
        json: asset.value.clone(),
        buf: Vec::new(),
    };
    // All buffers into one; views keep their indices.
    let mut base = Vec::with_capacity(asset.buffers.len());
    for b in &asset.buffers {
        out.pad();
        base.push(out.buf.len());
        out.buf.extend_from_slice(b);
    }
    if let Some(views) = out
        .json
        .get_mut("bufferViews")
        .and_then(Value::as_array_mut)
    {
        for v in views.iter_mut() {
            let b = v.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
            let off = v.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
            v["buffer"] = 0.into();
            v["byteOffset"] = (off + base.get(b).copied().unwrap_or(0)).into();
        }
    }
    let buffer0 = out.json.pointer("/buffers/0").cloned();
    // External images into the buffer.
    let nimages = out
        .json
        .get("images")
        .and_then(Value::as_array)
        .map_or(0, Vec::len);
    for i in 0..nimages {
        let Some(uri) = out.json["images"][i].get("uri").and_then(Value::as_str) else {
            continue;
        };
        if uri.starts_with("data:") {
            continue;
        }
        // An image that cannot be read (remote, missing, too large) keeps its URI.
        let Ok(bytes) = uri_bytes(uri, path, &format!("images[{i}]"), MAX_IMAGE) else {
            continue;
        };
        let mime = if bytes.starts_with(b"\x89PNG") {
            "image/png"
        } else if bytes.starts_with(b"\xff\xd8\xff") {
            "image/jpeg"
        } else if bytes.get(8..12) == Some(b"WEBP".as_slice()) {
            "image/webp"
        } else if bytes.starts_with(b"\xabKTX 20") {
            "image/ktx2"
        } else {
            // Unknown kind: keep the URI.
            continue;
        };
        let view = out.view(&[&bytes], bytes.len(), None);
        let img = &mut out.json["images"][i];
        if let Some(o) = img.as_object_mut() {
            o.remove("uri");
            o.insert("bufferView".into(), view.into());
            o.insert("mimeType".into(), mime.into());
        }
    }
    let texcoord = format!("TEXCOORD_{}", opts.uv_set);
    for p in &w.prims {
        let here = format!("meshes[{}].primitives[{}]", p.mesh, p.prim);
        // Output vertices: (original vertex, UV index) pairs in order of first use.
        let mut map: HashMap<(u32, u32), u32> = HashMap::new();
        let mut pick = Vec::new();
        let mut tpick = Vec::new();
        let mut idx = Vec::with_capacity(3 * p.faces.len());
        for j in 3 * p.faces.start..3 * p.faces.end {
            let v = w.orig[j];
            let t = uv_of(corner, j, w.mesh.face_vertices[j])?;
            let id = *map.entry((v, t)).or_insert_with(|| {
                pick.push(v);
                tpick.push(t);
                (pick.len() - 1) as u32
            });
            idx.push(id);
        }
        let pointer = format!("/meshes/{}/primitives/{}", p.mesh, p.prim);
        let prim = asset
            .value
            .pointer(&pointer)
            .cloned()
            .ok_or_else(|| err(path, format!("{here}: missing")))?;
        let mut new_prim = prim.clone();
        // An attribute or morph-target accessor `a`, one element per original vertex, gathered
        // for the output's vertices: the new accessor's index.
        let carry = |out: &mut Out, a: &Value, what: &str| {
            let ai = a.as_u64().unwrap_or(u64::MAX) as usize;
            let d = asset.accessor(ai, what)?;
            if d.count != p.vertices {
                return Err(err(
                    path,
                    format!(
                        "{what} (accessors[{ai}]): {} elements, POSITION has {}",
                        d.count, p.vertices
                    ),
                ));
            }
            gathered(out, &d, &asset.value["accessors"][ai], &pick, what)
        };
        let attrs = prim
            .get("attributes")
            .and_then(Value::as_object)
            .cloned()
            .unwrap_or_default();
        for (name, a) in &attrs {
            if *name == texcoord {
                continue;
            }
            let what = format!("{here}.attributes.{name}");
            new_prim["attributes"][name] = carry(&mut out, a, &what)?.into();
        }
        let ta = uv_accessor(&mut out, uv, &tpick)?;
        new_prim["attributes"][&texcoord] = ta.into();
        if let Some(targets) = prim.get("targets").and_then(Value::as_array) {
            for (k, target) in targets.iter().enumerate() {
                let Some(tm) = target.as_object() else {
                    continue;
                };
                for (name, a) in tm {
                    let what = format!("{here}.targets[{k}].{name}");
                    new_prim["targets"][k][name] = carry(&mut out, a, &what)?.into();
                }
            }
        }
        let ia = index_accessor(&mut out, &idx, pick.len());
        new_prim["indices"] = ia.into();
        new_prim["mode"] = 4.into();
        if let Some(slot) = out.json.pointer_mut(&pointer) {
            *slot = new_prim;
        }
    }
    let mut b = Map::new();
    if let Some(Value::Object(b0)) = buffer0 {
        for k in ["name", "extras"] {
            if let Some(v) = b0.get(k) {
                b.insert(k.into(), v.clone());
            }
        }
    }
    set_buffer(&mut out, b);
    Ok((out.json, out.buf))
}

/// Makes `out.buf` the one buffer (none if empty).
fn set_buffer(out: &mut Out, mut b: Map<String, Value>) {
    out.pad();
    if let Some(o) = out.json.as_object_mut() {
        if out.buf.is_empty() {
            o.remove("buffers");
        } else {
            b.insert("byteLength".into(), out.buf.len().into());
            o.insert("buffers".into(), Value::Array(vec![Value::Object(b)]));
        }
    }
}

/// A minimal glTF of a mesh not read from glTF: one node, one primitive.
fn fresh(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    opts: &WriteOptions,
) -> Result<(Value, Vec<u8>)> {
    let mut map: HashMap<(u32, u32), u32> = HashMap::new();
    let mut pick = Vec::new();
    let mut tpick = Vec::new();
    let mut idx = Vec::with_capacity(3 * mesh.num_triangles());
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let j = mesh.triangle_corner(t, k).ok_or_else(|| {
                Error::Invalid(format!("triangle {t}: corner {k} not in its face"))
            })?;
            let tt = uv_of(corner, j, v)?;
            let id = *map.entry((v, tt)).or_insert_with(|| {
                pick.push(v);
                tpick.push(tt);
                (pick.len() - 1) as u32
            });
            idx.push(id);
        }
    }
    let mut out = Out {
        json: js!({
            "asset": {"version": "2.0", "generator": "unfold"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
        }),
        buf: Vec::new(),
    };
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    let mut pos = Vec::with_capacity(pick.len());
    for &v in &pick {
        let p = mesh
            .positions
            .get(v as usize)
            .ok_or_else(|| Error::Invalid(format!("vertex {v} missing")))?;
        let mut b = [0u8; 12];
        for k in 0..3 {
            let x = p[k] as f32;
            lo[k] = lo[k].min(x);
            hi[k] = hi[k].max(x);
            b[4 * k..4 * k + 4].copy_from_slice(&x.to_le_bytes());
        }
        pos.push(b);
    }
    let elems: Vec<&[u8]> = pos.iter().map(|b| b.as_slice()).collect();
    let pv = out.view(&elems, 12, Some(34962));
    let pa = out.push(
        "accessors",
        js!({"bufferView": pv, "componentType": 5126, "count": pick.len(), "type": "VEC3",
             "min": lo.map(f64::from), "max": hi.map(f64::from)}),
    );
    let ta = uv_accessor(&mut out, uv, &tpick)?;
    let ia = index_accessor(&mut out, &idx, pick.len());
    let mut attrs = Map::new();
    attrs.insert("POSITION".into(), pa.into());
    attrs.insert(format!("TEXCOORD_{}", opts.uv_set), ta.into());
    out.json["meshes"] = js!([{"primitives": [{"attributes": attrs, "indices": ia, "mode": 4}]}]);
    set_buffer(&mut out, Map::new());
    Ok((out.json, out.buf))
}

/// A GLB file: header, JSON chunk (space-padded), BIN chunk (zero-padded) if any.
fn glb_bytes(json: &Value, bin: &[u8]) -> Result<Vec<u8>> {
    let mut j = serde_json::to_vec(json).map_err(|e| Error::Invalid(e.to_string()))?;
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let binpad = bin.len().div_ceil(4) * 4;
    let total = 12 + 8 + j.len() + if bin.is_empty() { 0 } else { 8 + binpad };
    let t32 = u32::try_from(total)
        .map_err(|_| Error::Invalid(format!("GLB output of {total} bytes exceeds 4 GiB")))?;
    let mut o = Vec::with_capacity(total);
    o.extend_from_slice(b"glTF");
    o.extend_from_slice(&2u32.to_le_bytes());
    o.extend_from_slice(&t32.to_le_bytes());
    o.extend_from_slice(&(j.len() as u32).to_le_bytes());
    o.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    o.extend_from_slice(&j);
    if !bin.is_empty() {
        o.extend_from_slice(&(binpad as u32).to_le_bytes());
        o.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        o.extend_from_slice(bin);
        o.resize(total, 0);
    }
    Ok(o)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri_gltf(indices: &[u16], positions: &[[f32; 3]], mode: u32) -> Vec<u8> {
        let mut bin = Vec::new();
        for p in positions {
            for x in p {
                bin.extend_from_slice(&x.to_le_bytes());
            }
        }
        let plen = bin.len();
        for i in indices {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bin)
        );
        let v = js!({
            "asset": {"version": "2.0"},
            "buffers": [{"byteLength": bin.len(), "uri": uri}],
            "bufferViews": [
                {"buffer": 0, "byteLength": plen},
                {"buffer": 0, "byteOffset": plen, "byteLength": bin.len() - plen}
            ],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3",
                 "min": [-10.0, -10.0, -10.0], "max": [10.0, 10.0, 10.0]},
                {"bufferView": 1, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
            ],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": mode}]}]
        });
        serde_json::to_vec(&v).unwrap()
    }

    const QUAD: [[f32; 3]; 4] = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];

    #[test]
    fn strip_and_fan_become_triangles() {
        let p = Path::new("t.gltf");
        // Strip 0 1 3 2: triangles (0,1,3) and (1,2,3) by the spec's odd-triangle rule.
        let m = parse(&tri_gltf(&[0, 1, 3, 2], &QUAD, 5), p).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 3], [1, 2, 3]]);
        // Fan 0 1 2 3: (1,2,0) and (2,3,0).
        let m = parse(&tri_gltf(&[0, 1, 2, 3], &QUAD, 6), p).unwrap();
        assert_eq!(m.triangles, vec![[1, 2, 0], [2, 3, 0]]);
        // Points are skipped: no faces.
        let m = parse(&tri_gltf(&[0, 1, 2, 3], &QUAD, 0), p).unwrap();
        assert_eq!(m.num_faces(), 0);
    }

    #[test]
    fn welds_duplicate_positions_and_signed_zero() {
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [-0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let m = parse(&tri_gltf(&[0, 1, 2, 3, 4, 5], &pos, 4), Path::new("t.gltf")).unwrap();
        assert_eq!(m.num_vertices(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [2, 1, 3]]);
    }

    #[test]
    fn bad_index_and_nan_are_typed() {
        let p = Path::new("t.gltf");
        let e = parse(&tri_gltf(&[0, 1, 4], &QUAD, 4), p).unwrap_err();
        let s = e.to_string();
        assert!(
            matches!(e, Error::Parse { .. }) && s.contains("meshes[0].primitives[0].indices"),
            "{s}"
        );
        let mut q = QUAD;
        q[2][1] = f32::NAN;
        let s = parse(&tri_gltf(&[0, 1, 2], &q, 4), p)
            .unwrap_err()
            .to_string();
        assert!(s.contains("NaN") && s.contains("element 2"), "{s}");
    }

    #[test]
    fn glb_header_errors_name_offsets() {
        let mut g = glb_bytes(&js!({"asset": {"version": "2.0"}}), &[1, 2, 3]).unwrap();
        assert_eq!(g.len() % 4, 0);
        let s = split_container(&g[..10], Path::new("x.glb"))
            .unwrap_err()
            .to_string();
        assert!(s.contains("byte offset 8"), "{s}");
        g[4] = 1;
        let s = split_container(&g, Path::new("x.glb"))
            .unwrap_err()
            .to_string();
        assert!(s.contains("version 1"), "{s}");
    }

    #[test]
    fn percent_decoding() {
        assert_eq!(percent_decode("a%20b.bin").as_deref(), Some("a b.bin"));
        assert_eq!(percent_decode("a%2"), None);
    }
}
