//! PLY reader: the header, then ASCII or binary element data (see the `ply` module doc).
//!
//! Imports only `io::confine`, `crate::error` and `crate::mesh` types.

use crate::error::{Error, MeshError, MeshErrorKind, Result};
use crate::mesh::io::confine::LoadOptions;
use crate::mesh::{Format, Mesh};
use std::path::Path;

/// A PLY scalar type (Bourke's names and their `int8`..`float64` aliases).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Scalar> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
    /// Inclusive range of an integer type.
    fn int_range(self) -> (i64, i64) {
        match self {
            Scalar::I8 => (i8::MIN.into(), i8::MAX.into()),
            Scalar::U8 => (0, u8::MAX.into()),
            Scalar::I16 => (i16::MIN.into(), i16::MAX.into()),
            Scalar::U16 => (0, u16::MAX.into()),
            Scalar::I32 => (i32::MIN.into(), i32::MAX.into()),
            Scalar::U32 => (0, u32::MAX.into()),
            Scalar::F32 | Scalar::F64 => (i64::MIN, i64::MAX),
        }
    }
}

/// A value read from the file.
#[derive(Debug, Clone, Copy)]
enum Val {
    Int(i64),
    Float(f64),
}

impl Val {
    fn as_f64(self) -> f64 {
        match self {
            Val::Int(i) => i as f64,
            Val::Float(x) => x,
        }
    }
}

#[derive(Debug, Clone)]
enum Property {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    /// Header line of the `element` line.
    line: usize,
    props: Vec<(String, Property)>,
}

impl Element {
    fn scalar(&self, name: &str) -> Option<usize> {
        self.props
            .iter()
            .position(|(n, p)| n == name && matches!(p, Property::Scalar(_)))
    }
    fn is_face(&self) -> bool {
        self.name == "face"
    }
    /// The property index of the face corner list.
    fn face_list(&self) -> Option<usize> {
        self.props.iter().position(|(n, p)| {
            (n == "vertex_indices" || n == "vertex_index") && matches!(p, Property::List { .. })
        })
    }
    /// The fewest bytes one instance can take (binary: exact sizes; ASCII: a digit and a
    /// separator per value; a list at least its count).
    fn min_size(&self, ascii: bool) -> u128 {
        let mut n = 0u128;
        for (_, p) in &self.props {
            n += match (p, ascii) {
                (_, true) => 2,
                (Property::Scalar(s), false) => s.size() as u128,
                (Property::List { count, .. }, false) => count.size() as u128,
            };
        }
        n
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Little,
    Big,
}

struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    /// Byte offset of the data section.
    body: usize,
    /// Number of header lines (the data section starts on the next line).
    lines: usize,
}

fn perr(path: &Path, line: usize, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        msg: msg.into(),
    }
}

fn berr(path: &Path, offset: usize, msg: impl std::fmt::Display) -> Error {
    perr(path, 0, format!("byte offset {offset}: {msg}"))
}

fn parse_header(bytes: &[u8], path: &Path) -> Result<Header> {
    let mut pos = 0usize;
    let mut line = 0usize;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        if pos >= bytes.len() {
            return Err(perr(
                path,
                line.max(1),
                "unexpected end of file in the header: no `end_header` line",
            ));
        }
        let rest = bytes.get(pos..).unwrap_or_default();
        let (raw, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (rest.get(..i).unwrap_or_default(), pos + i + 1),
            None => (rest, bytes.len()),
        };
        pos = next;
        line += 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let text = String::from_utf8_lossy(raw);
        let mut w = text.split_ascii_whitespace();
        let key = w.next().unwrap_or("");
        if line == 1 {
            if key != "ply" || w.next().is_some() {
                return Err(perr(
                    path,
                    1,
                    "not a PLY file: the first line must be `ply`",
                ));
            }
            continue;
        }
        match key {
            "format" => {
                if encoding.is_some() {
                    return Err(perr(path, line, "second `format` line"));
                }
                let enc = match w.next() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Little,
                    Some("binary_big_endian") => Encoding::Big,
                    other => {
                        return Err(perr(
                            path,
                            line,
                            format!(
                                "unknown PLY format `{}` (expected ascii, binary_little_endian or binary_big_endian)",
                                other.unwrap_or("")
                            ),
                        ));
                    }
                };
                match w.next() {
                    Some("1.0") | Some("1") => {}
                    v => {
                        return Err(perr(
                            path,
                            line,
                            format!(
                                "unsupported PLY version `{}` (1.0 expected)",
                                v.unwrap_or("")
                            ),
                        ));
                    }
                }
                encoding = Some(enc);
            }
            "comment" | "obj_info" | "" => {}
            "element" => {
                let (Some(name), Some(count), None) = (w.next(), w.next(), w.next()) else {
                    return Err(perr(path, line, "expected `element <name> <count>`"));
                };
                let count: u64 = count
                    .parse()
                    .map_err(|_| perr(path, line, format!("bad element count `{count}`")))?;
                if elements.iter().any(|e| e.name == name) {
                    return Err(perr(path, line, format!("second `{name}` element")));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    line,
                    props: Vec::new(),
                });
            }
            "property" => {
                let Some(el) = elements.last_mut() else {
                    return Err(perr(path, line, "`property` before any `element`"));
                };
                let words: Vec<&str> = w.collect();
                let ty = |s: &str| {
                    Scalar::parse(s)
                        .ok_or_else(|| perr(path, line, format!("unknown property type `{s}`")))
                };
                let (name, prop) = match words.as_slice() {
                    ["list", c, i, name] => {
                        let (count, item) = (ty(c)?, ty(i)?);
                        if !count.is_int() {
                            return Err(perr(path, line, "a list count type must be an integer"));
                        }
                        (*name, Property::List { count, item })
                    }
                    [t, name] if *t != "list" => (*name, Property::Scalar(ty(t)?)),
                    _ => {
                        return Err(perr(
                            path,
                            line,
                            "expected `property <type> <name>` or `property list <count type> <item type> <name>`",
                        ));
                    }
                };
                if el.props.iter().any(|(n, _)| n == name) {
                    return Err(perr(path, line, format!("second property `{name}`")));
                }
                el.props.push((name.to_string(), prop));
            }
            "end_header" => break,
            other => {
                return Err(perr(
                    path,
                    line,
                    format!("unknown header keyword `{other}`"),
                ));
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(perr(path, line, "the header has no `format` line"));
    };
    Ok(Header {
        encoding,
        elements,
        body: pos,
        lines: line,
    })
}

/// What the reader returns: the mesh and, when the vertices have them, their UVs.
#[derive(Debug, Clone)]
pub struct PlyData {
    pub mesh: Mesh,
    /// Per-vertex `(s, t)`, `(u, v)` or `(texture_u, texture_v)`, if the file has them.
    pub uv: Option<Vec<[f64; 2]>>,
}

/// Where the data of one element instance is read from.
trait Source {
    /// Starts the next instance (ASCII: the next non-blank line).
    fn begin(&mut self, what: &dyn Fn() -> String) -> Result<()>;
    fn value(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<Val>;
    /// Ends the instance (ASCII: nothing may be left on the line).
    fn end(&mut self, what: &dyn Fn() -> String) -> Result<()>;
    /// Checks that `n` more values of type `ty` can be there.
    fn room(&self, n: u64, ty: Scalar, what: &dyn Fn() -> String) -> Result<()>;
    fn err(&self, msg: String) -> Error;
    /// Line for `Mesh::face_line` / `vertex_line` (0 for binary).
    fn line(&self) -> u32;
}

struct Ascii<'a, 'p> {
    rest: &'a [u8],
    /// Line of the current instance.
    line: usize,
    tokens: std::vec::IntoIter<&'a [u8]>,
    path: &'p Path,
}

impl Source for Ascii<'_, '_> {
    fn begin(&mut self, what: &dyn Fn() -> String) -> Result<()> {
        loop {
            if self.rest.is_empty() {
                return Err(perr(
                    self.path,
                    self.line,
                    format!("unexpected end of file: expected {}", what()),
                ));
            }
            let (l, rest) = match self.rest.iter().position(|&b| b == b'\n') {
                Some(i) => (
                    self.rest.get(..i).unwrap_or_default(),
                    self.rest.get(i + 1..).unwrap_or_default(),
                ),
                None => (self.rest, &[][..]),
            };
            self.rest = rest;
            self.line += 1;
            let toks: Vec<&[u8]> = l
                .split(|b| b.is_ascii_whitespace())
                .filter(|t| !t.is_empty())
                .collect();
            if !toks.is_empty() {
                self.tokens = toks.into_iter();
                return Ok(());
            }
        }
    }
    fn value(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<Val> {
        let Some(t) = self.tokens.next() else {
            return Err(self.err(format!("the line ends before {}", what())));
        };
        let s = std::str::from_utf8(t).unwrap_or("");
        if ty.is_int() {
            let (lo, hi) = ty.int_range();
            match s.parse::<i64>() {
                Ok(i) if (lo..=hi).contains(&i) => Ok(Val::Int(i)),
                _ => Err(self.err(format!(
                    "bad {ty:?} value `{}` for {}",
                    String::from_utf8_lossy(t),
                    what()
                ))),
            }
        } else {
            s.parse::<f64>().map(Val::Float).map_err(|_| {
                self.err(format!(
                    "bad number `{}` for {}",
                    String::from_utf8_lossy(t),
                    what()
                ))
            })
        }
    }
    fn end(&mut self, what: &dyn Fn() -> String) -> Result<()> {
        match self.tokens.len() {
            0 => Ok(()),
            n => Err(self.err(format!(
                "{n} value(s) left on the line after {} (one element per line)",
                what()
            ))),
        }
    }
    fn room(&self, n: u64, _ty: Scalar, what: &dyn Fn() -> String) -> Result<()> {
        if n > self.tokens.len() as u64 {
            return Err(self.err(format!(
                "{} says {n} items but the line has {} more value(s)",
                what(),
                self.tokens.len()
            )));
        }
        Ok(())
    }
    fn err(&self, msg: String) -> Error {
        perr(self.path, self.line, msg)
    }
    fn line(&self) -> u32 {
        u32::try_from(self.line).unwrap_or(0)
    }
}

struct Binary<'a, 'p> {
    bytes: &'a [u8],
    pos: usize,
    big: bool,
    path: &'p Path,
}

impl Binary<'_, '_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let end = self.pos.checked_add(N)?;
        let b: [u8; N] = self.bytes.get(self.pos..end)?.try_into().ok()?;
        self.pos = end;
        Some(b)
    }
}

impl Source for Binary<'_, '_> {
    fn begin(&mut self, _what: &dyn Fn() -> String) -> Result<()> {
        Ok(())
    }
    fn value(&mut self, ty: Scalar, what: &dyn Fn() -> String) -> Result<Val> {
        let big = self.big;
        macro_rules! rd {
            ($t:ty, $n:literal) => {
                self.take::<$n>().map(|b| {
                    if big {
                        <$t>::from_be_bytes(b)
                    } else {
                        <$t>::from_le_bytes(b)
                    }
                })
            };
        }
        let v = match ty {
            Scalar::I8 => rd!(i8, 1).map(|x| Val::Int(x.into())),
            Scalar::U8 => rd!(u8, 1).map(|x| Val::Int(x.into())),
            Scalar::I16 => rd!(i16, 2).map(|x| Val::Int(x.into())),
            Scalar::U16 => rd!(u16, 2).map(|x| Val::Int(x.into())),
            Scalar::I32 => rd!(i32, 4).map(|x| Val::Int(x.into())),
            Scalar::U32 => rd!(u32, 4).map(|x| Val::Int(x.into())),
            Scalar::F32 => rd!(f32, 4).map(|x| Val::Float(x.into())),
            Scalar::F64 => rd!(f64, 8).map(Val::Float),
        };
        v.ok_or_else(|| {
            berr(
                self.path,
                self.pos,
                format!("unexpected end of file: expected {}", what()),
            )
        })
    }
    fn end(&mut self, _what: &dyn Fn() -> String) -> Result<()> {
        Ok(())
    }
    fn room(&self, n: u64, ty: Scalar, what: &dyn Fn() -> String) -> Result<()> {
        let left = self.bytes.len().saturating_sub(self.pos) as u128;
        let need = u128::from(n) * ty.size() as u128;
        if need > left {
            return Err(berr(
                self.path,
                self.pos,
                format!(
                    "{} says {n} items ({need} bytes) but only {left} bytes are left",
                    what()
                ),
            ));
        }
        Ok(())
    }
    fn err(&self, msg: String) -> Error {
        berr(self.path, self.pos, msg)
    }
    fn line(&self) -> u32 {
        0
    }
}

/// Parses PLY bytes; `path` is for messages and `Mesh::source`.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<Mesh> {
    parse_ply_with_uv(bytes, path).map(|d| d.mesh)
}

/// [`parse_ply`] under `opts` (the format registry's reader).
pub(crate) fn parse_ply_opts(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<Mesh> {
    parse_ply_with(bytes, path, opts).map(|d| d.mesh)
}

/// Parses PLY bytes, keeping per-vertex UVs when the file has them.
pub fn parse_ply_with_uv(bytes: &[u8], path: &Path) -> Result<PlyData> {
    parse_ply_with(bytes, path, &LoadOptions::default())
}

/// [`parse_ply_with_uv`] under `opts`: the header's face count is checked against
/// `opts.limits` before anything is allocated.
pub(crate) fn parse_ply_with(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<PlyData> {
    let h = parse_header(bytes, path)?;
    let ascii = h.encoding == Encoding::Ascii;
    let body_len = bytes.len().saturating_sub(h.body) as u128;
    // Fail fast on counts the file cannot hold, before anything is allocated.
    let mut used = 0u128;
    for e in &h.elements {
        let min = e.min_size(ascii);
        let need = u128::from(e.count) * min;
        if used + need > body_len {
            let room = body_len.saturating_sub(used) / min.max(1);
            return Err(perr(
                path,
                e.line,
                format!(
                    "header claims {} `{}` elements but the file ({} data bytes) has room for at most {room}",
                    e.count, e.name, body_len
                ),
            ));
        }
        used += need;
    }
    let vertex = h.elements.iter().find(|e| e.name == "vertex");
    let nv = vertex.map_or(0, |e| e.count);
    if nv > u64::from(u32::MAX) {
        return Err(perr(
            path,
            vertex.map_or(0, |e| e.line),
            "more than 2^32 - 1 vertices",
        ));
    }
    if let Some(face) = h.elements.iter().find(|e| e.name == "face") {
        opts.limits.check_faces(Some(path), face.count)?;
    }
    let body = bytes.get(h.body..).unwrap_or_default();
    let mut data = match h.encoding {
        Encoding::Ascii => read_body(
            &h,
            Ascii {
                rest: body,
                line: h.lines,
                tokens: Vec::new().into_iter(),
                path,
            },
            path,
        ),
        enc => read_body(
            &h,
            Binary {
                bytes,
                pos: h.body,
                big: enc == Encoding::Big,
                path,
            },
            path,
        ),
    }?;
    data.mesh.load = *opts;
    Ok(data)
}

fn read_body(h: &Header, mut src: impl Source, path: &Path) -> Result<PlyData> {
    let vertex = h.elements.iter().find(|e| e.name == "vertex");
    // Both counts were checked against the file size by `parse_ply_with_uv`.
    let too_many = |e: &Element| perr(path, e.line, format!("too many `{}` elements", e.name));
    let nv = match vertex {
        Some(e) => usize::try_from(e.count).map_err(|_| too_many(e))?,
        None => 0,
    };
    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut vertex_line: Vec<u32> = Vec::new();
    let mut uv: Option<Vec<[f64; 2]>> = None;
    let mut offsets: Vec<u32> = vec![0];
    let mut corners: Vec<u32> = Vec::new();
    let mut face_line: Vec<u32> = Vec::new();
    for e in &h.elements {
        if e.props.is_empty() {
            continue; // no data at all
        }
        let count = usize::try_from(e.count).map_err(|_| too_many(e))?;
        let is_vertex = e.name == "vertex";
        let is_face = e.is_face();
        let (ix, iy, iz) = (e.scalar("x"), e.scalar("y"), e.scalar("z"));
        let (iu, iv) = [("s", "t"), ("u", "v"), ("texture_u", "texture_v")]
            .iter()
            .find_map(|(a, b)| Some((e.scalar(a)?, e.scalar(b)?)))
            .map_or((None, None), |(a, b)| (Some(a), Some(b)));
        let ilist = if is_face { e.face_list() } else { None };
        if is_vertex {
            if ix.is_none() || iy.is_none() || iz.is_none() {
                return Err(perr(
                    path,
                    e.line,
                    "the `vertex` element needs scalar properties x, y and z",
                ));
            }
            positions.reserve_exact(count);
            vertex_line.reserve_exact(count);
            if iu.is_some() {
                uv = Some(Vec::with_capacity(count));
            }
        }
        if is_face {
            match (ilist, ilist.and_then(|i| e.props.get(i))) {
                (Some(_), Some((_, Property::List { item, .. }))) if item.is_int() => {}
                (Some(_), _) => {
                    return Err(perr(
                        path,
                        e.line,
                        "the face vertex index list must have an integer item type",
                    ));
                }
                (None, _) => {
                    return Err(perr(
                        path,
                        e.line,
                        "the `face` element needs a list property `vertex_indices` (or `vertex_index`)",
                    ));
                }
            }
            offsets.reserve_exact(count);
            face_line.reserve_exact(count);
        }
        for i in 0..count {
            let what_el = || format!("`{}` element {i}", e.name);
            src.begin(&what_el)?;
            let line = src.line();
            let mut p = [0.0f64; 3];
            let mut t = [0.0f64; 2];
            let mut face_err: Option<MeshError> = None;
            for (k, (name, prop)) in e.props.iter().enumerate() {
                let what = || format!("property `{name}` of `{}` element {i}", e.name);
                match prop {
                    Property::Scalar(ty) => {
                        let v = src.value(*ty, &what)?.as_f64();
                        for (slot, dst) in [(ix, 0), (iy, 1), (iz, 2)] {
                            if slot == Some(k) {
                                p[dst] = v;
                            }
                        }
                        for (slot, dst) in [(iu, 0), (iv, 1)] {
                            if slot == Some(k) {
                                t[dst] = v;
                            }
                        }
                    }
                    Property::List { count: cty, item } => {
                        let n = match src.value(*cty, &what)? {
                            Val::Int(n) if n >= 0 => n as u64,
                            v => {
                                return Err(src.err(format!(
                                    "negative list count {} for {}",
                                    v.as_f64(),
                                    what()
                                )));
                            }
                        };
                        src.room(n, *item, &what)?;
                        let corners_here = ilist == Some(k);
                        if corners_here && n < 3 && face_err.is_none() {
                            face_err = Some(
                                MeshError::new(MeshErrorKind::TooFewCorners {
                                    corners: n as usize,
                                })
                                .face(face_line.len()),
                            );
                        }
                        for _ in 0..n {
                            let v = src.value(*item, &what)?;
                            if !corners_here {
                                continue;
                            }
                            let idx = match v {
                                Val::Int(x) => x,
                                Val::Float(x) => x as i64,
                            };
                            match usize::try_from(idx) {
                                Ok(x) if x < nv => corners.push(x as u32),
                                _ => {
                                    if face_err.is_none() {
                                        face_err = Some(
                                            MeshError::new(MeshErrorKind::IndexOutOfRange {
                                                index: idx,
                                                count: nv,
                                            })
                                            .face(face_line.len()),
                                        );
                                    }
                                }
                            }
                        }
                    }
                }
            }
            src.end(&what_el)?;
            if is_vertex {
                positions.push(p);
                vertex_line.push(line);
                if let Some(uv) = &mut uv {
                    uv.push(t);
                }
            }
            if is_face {
                if let Some(mut err) = face_err {
                    // A face error is reported at once, with where it is.
                    if line > 0 {
                        err.line = Some(line as usize);
                    }
                    err.path = Some(path.to_path_buf());
                    return Err(err.into());
                }
                let len = u32::try_from(corners.len())
                    .map_err(|_| src.err("more than 2^32 - 1 face corners".into()))?;
                offsets.push(len);
                face_line.push(line);
            }
        }
    }
    let nfaces = face_line.len();
    let mut mesh = Mesh {
        positions,
        triangles: Vec::with_capacity(nfaces),
        tri_face: Vec::with_capacity(nfaces),
        face_offsets: Vec::with_capacity(nfaces + 1),
        face_vertices: Vec::with_capacity(corners.len()),
        face_line: Vec::with_capacity(nfaces),
        vertex_line,
        source: Some(path.to_path_buf()),
        format: Format::Ply,
        load: LoadOptions::default(),
        face_material: Vec::new(),
    };
    mesh.face_offsets.push(0);
    for (f, w) in offsets.windows(2).enumerate() {
        let poly = corners
            .get(w[0] as usize..w[1] as usize)
            .unwrap_or_default();
        let line = face_line.get(f).copied().unwrap_or(0);
        mesh.push_face(f, poly).map_err(|e| match e {
            Error::Mesh(mut m) => {
                if line > 0 {
                    m.line = Some(line as usize);
                }
                m.path = Some(path.to_path_buf());
                Error::Mesh(m)
            }
            other => other,
        })?;
        mesh.face_line.push(line);
    }
    Ok(PlyData { mesh, uv })
}
