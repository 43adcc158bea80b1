//! Mesh files: OBJ and OFF readers, an OBJ writer that adds one UV per vertex, the dispatch by
//! extension to these and to [`super::ply`], and atomic output.
//!
//! OBJ is read through `tobj`; a fast line scan of the same text supplies what `tobj` does not
//! (file lines, global vertex indices, unreferenced vertices) and reports malformed lines with
//! their line number before `tobj` runs. `tobj` 4.0.5 does not join `\` continuation lines,
//! so the scan does not either: lines are numbered as in the file (`\n`-separated, a trailing
//! `\r` ignored). OFF is parsed by hand.

use super::types::Format;
use crate::error::{Error, MeshError, MeshErrorKind, Result};
use crate::mesh::Mesh;
use std::borrow::Cow;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Loads a mesh; the format follows the extension (`.obj`, `.off`, `.ply`, `.gltf` or `.glb`,
/// any case).
///
/// The mesh gets `source`, `format`, `face_line` and `vertex_line` (1-based lines; 0 for binary
/// PLY).
pub fn load(path: &Path) -> Result<Mesh> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let format = match ext.as_deref() {
        Some("obj") => Format::Obj,
        Some("off") => Format::Off,
        Some("ply") => Format::Ply,
        Some("gltf" | "glb") => Format::Gltf,
        _ => {
            return Err(Error::Invalid(format!(
                "{}: unsupported mesh file extension (supported: .obj, .off, .ply, .gltf, .glb)",
                path.display()
            )));
        }
    };
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_bytes(&bytes, format, path)
}

/// Parses the bytes of a mesh file as `load` does; `path` is for messages and `Mesh::source`
/// (nothing is read from it). `Format::Memory` is an `Error::Invalid`.
pub fn parse_bytes(bytes: &[u8], format: Format, path: &Path) -> Result<Mesh> {
    let mut mesh = match format {
        Format::Obj => parse_obj(bytes, path)?,
        Format::Off => parse_off(bytes, path)?,
        Format::Ply => super::ply::parse_ply(bytes, path)?,
        Format::Gltf => super::gltf::parse(bytes, path)?,
        Format::Memory => {
            return Err(Error::Invalid(format!(
                "{}: no file format given",
                path.display()
            )));
        }
    };
    mesh.source = Some(path.to_path_buf());
    mesh.format = format;
    mesh.choose_fans();
    Ok(mesh)
}

fn perr(path: &Path, line: usize, msg: impl Into<String>) -> Error {
    Error::Parse {
        path: path.to_path_buf(),
        line,
        msg: msg.into(),
    }
}

/// A line number as stored in `Mesh` (0 = unknown, if it does not fit).
fn line_u32(line: usize) -> u32 {
    u32::try_from(line).unwrap_or(0)
}

/// Adds the line and path to a located `MeshError` coming from `Mesh::push_face`.
fn locate(e: Error, line: usize, path: &Path) -> Error {
    match e {
        Error::Mesh(mut m) => {
            m.line = Some(line);
            m.path = Some(path.to_path_buf());
            Error::Mesh(m)
        }
        other => other,
    }
}

// ---------------------------------------------------------------------------------------------
// OBJ
// ---------------------------------------------------------------------------------------------

/// Options under which `tobj` keeps polygons and file order.
// `..Default::default()` covers the fields of tobj's optional `merging`/`reordering` features.
#[allow(clippy::needless_update)]
fn tobj_options() -> tobj::LoadOptions {
    tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    }
}

/// What the line scan learns from an OBJ file.
#[derive(Default)]
struct ObjScan {
    positions: Vec<[f64; 3]>,
    vertex_line: Vec<u32>,
    /// Every element `tobj` turns into a face, in file order (CSR over `corners`): `f` lines,
    /// and `l` lines with 0 or at least 3 points (tobj keeps those as polygons).
    offsets: Vec<usize>,
    /// Global 0-based vertex index of every corner.
    corners: Vec<u32>,
    line: Vec<u32>,
    /// `true` for `f` lines, `false` for the `l` elements.
    is_face: Vec<bool>,
    /// First `v` line whose colour-ness (x y z r g b or not) differs from the first `v` line.
    colour_switch_line: Option<usize>,
}

impl ObjScan {
    fn element(&self, s: usize) -> &[u32] {
        match (self.offsets.get(s), self.offsets.get(s + 1)) {
            (Some(&a), Some(&b)) => self.corners.get(a..b).unwrap_or_default(),
            _ => &[],
        }
    }
    fn element_line(&self, s: usize) -> usize {
        self.line.get(s).map_or(0, |&l| l as usize)
    }
}

/// Lines as `tobj` (`BufRead::lines`) sees them: split at `\n`, one trailing `\r` removed.
fn obj_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

fn count_v_lines(text: &str) -> usize {
    obj_lines(text)
        .filter(|(_, l)| l.split_whitespace().next() == Some("v"))
        .count()
}

/// Resolves an OBJ index (1-based, or negative = relative) against `count` elements so far.
fn resolve(idx: i64, count: usize) -> Option<usize> {
    if idx > 0 {
        let i = usize::try_from(idx - 1).ok()?;
        (i < count).then_some(i)
    } else if idx < 0 {
        let back = usize::try_from(idx.unsigned_abs()).ok()?;
        count.checked_sub(back)
    } else {
        None
    }
}

enum CornerError {
    /// Malformed corner, or a bad `vt` / `vn` reference.
    Syntax(String),
    /// The vertex index does not resolve.
    Vertex(i64),
}

/// Parses one face corner (`v`, `v/vt`, `v//vn`, `v/vt/vn`) into a global 0-based vertex index,
/// checking the `vt` and `vn` references too (`tobj` may panic on wild ones).
fn parse_corner(
    tok: &str,
    nv: usize,
    nvt: usize,
    nvn: usize,
) -> std::result::Result<usize, CornerError> {
    let mut parts = tok.split('/');
    let vs = parts.next().unwrap_or("");
    let vts = parts.next().unwrap_or("");
    let vns = parts.next().unwrap_or("");
    if parts.any(|p| !p.is_empty()) {
        return Err(CornerError::Syntax(format!(
            "corner `{tok}` has more than three `/`-separated fields"
        )));
    }
    if vs.is_empty() {
        return Err(CornerError::Syntax(format!(
            "corner `{tok}` has no vertex index"
        )));
    }
    let vi: i64 = vs
        .parse()
        .map_err(|_| CornerError::Syntax(format!("bad vertex index `{vs}` in corner `{tok}`")))?;
    let v = resolve(vi, nv).ok_or(CornerError::Vertex(vi))?;
    for (s, count, what, key) in [
        (vts, nvt, "texture coordinate", "vt"),
        (vns, nvn, "normal", "vn"),
    ] {
        if s.is_empty() {
            continue;
        }
        let i: i64 = s.parse().map_err(|_| {
            CornerError::Syntax(format!("bad {what} index `{s}` in corner `{tok}`"))
        })?;
        if resolve(i, count).is_none() {
            return Err(CornerError::Syntax(format!(
                "{what} index {i} in corner `{tok}` is out of range ({count} `{key}` lines before this line)"
            )));
        }
    }
    Ok(v)
}

fn parse_f64(t: &str) -> Option<f64> {
    t.parse::<f64>().ok()
}

/// Checks that the next `n` words are numbers.
fn expect_numbers<'a>(
    words: &mut impl Iterator<Item = &'a str>,
    n: usize,
    key: &str,
    path: &Path,
    ln: usize,
) -> Result<()> {
    for k in 0..n {
        match words.next() {
            None => {
                return Err(perr(
                    path,
                    ln,
                    format!("`{key}` line has {k} value(s); {n} needed"),
                ));
            }
            Some(t) if parse_f64(t).is_none() => {
                return Err(perr(path, ln, format!("bad number `{t}` on `{key}` line")));
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// The line scan: validates what `tobj` would reject (with line numbers) and records lines and
/// global indices.
fn scan_obj(text: &str, path: &Path) -> Result<ObjScan> {
    let mut s = ObjScan {
        offsets: vec![0],
        ..Default::default()
    };
    let (mut nvt, mut nvn, mut nfaces) = (0usize, 0usize, 0usize);
    let mut first_coloured: Option<bool> = None;
    for (ln, line) in obj_lines(text) {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "v" => {
                let mut p = [0.0f64; 3];
                for (k, c) in p.iter_mut().enumerate() {
                    let Some(t) = words.next() else {
                        return Err(perr(
                            path,
                            ln,
                            format!("`v` line has {k} coordinate(s); 3 needed"),
                        ));
                    };
                    *c = parse_f64(t)
                        .ok_or_else(|| perr(path, ln, format!("bad vertex coordinate `{t}`")))?;
                }
                let extra = [words.next(), words.next(), words.next(), words.next()];
                let coloured = match extra {
                    [None, ..] => false,
                    [Some(wt), None, ..] => {
                        let w = parse_f64(wt)
                            .ok_or_else(|| perr(path, ln, format!("bad vertex weight `{wt}`")))?;
                        if w == 0.0 {
                            return Err(perr(path, ln, "vertex weight w is 0"));
                        }
                        for c in &mut p {
                            *c /= w;
                        }
                        false
                    }
                    [Some(_), Some(_), None, _] => {
                        return Err(perr(
                            path,
                            ln,
                            "`v` line has 5 values; expected x y z, x y z w or x y z r g b",
                        ));
                    }
                    [Some(r), Some(g), Some(b), None] => {
                        for t in [r, g, b] {
                            if parse_f64(t).is_none() {
                                return Err(perr(
                                    path,
                                    ln,
                                    format!("bad vertex colour value `{t}`"),
                                ));
                            }
                        }
                        true
                    }
                    _ => {
                        return Err(perr(
                            path,
                            ln,
                            "`v` line has more than 6 values; expected x y z, x y z w or x y z r g b",
                        ));
                    }
                };
                match first_coloured {
                    None => first_coloured = Some(coloured),
                    Some(c) if c != coloured && s.colour_switch_line.is_none() => {
                        s.colour_switch_line = Some(ln)
                    }
                    _ => {}
                }
                if s.positions.len() >= u32::MAX as usize {
                    return Err(perr(path, ln, "too many vertices (more than 2^32 - 1)"));
                }
                s.positions.push(p);
                s.vertex_line.push(line_u32(ln));
            }
            "vt" => {
                expect_numbers(&mut words, 2, "vt", path, ln)?;
                nvt += 1;
            }
            "vn" => {
                expect_numbers(&mut words, 3, "vn", path, ln)?;
                nvn += 1;
            }
            "f" | "l" => {
                let is_face = key == "f";
                let start = s.corners.len();
                let nv = s.positions.len();
                for tok in words {
                    match parse_corner(tok, nv, nvt, nvn) {
                        Ok(v) => s.corners.push(v as u32),
                        Err(CornerError::Syntax(msg)) => return Err(perr(path, ln, msg)),
                        Err(CornerError::Vertex(idx)) => {
                            return Err(vertex_index_error(
                                text,
                                path,
                                ln,
                                idx,
                                nv,
                                is_face.then_some(nfaces),
                            ));
                        }
                    }
                }
                let n = s.corners.len() - start;
                if is_face && n < 3 {
                    return Err(MeshError::new(MeshErrorKind::TooFewCorners { corners: n })
                        .face(nfaces)
                        .line(ln)
                        .path(path)
                        .into());
                }
                if !is_face && (n == 1 || n == 2) {
                    // tobj drops points and lines (`ignore_points`, `ignore_lines`).
                    s.corners.truncate(start);
                    continue;
                }
                if s.corners.len() > u32::MAX as usize {
                    return Err(perr(path, ln, "too many face corners (more than 2^32 - 1)"));
                }
                s.offsets.push(s.corners.len());
                s.line.push(line_u32(ln));
                s.is_face.push(is_face);
                nfaces += usize::from(is_face);
            }
            // tobj takes the name after the first space and rejects an empty one.
            "usemtl" if line.split_once(' ').map_or("", |x| x.1).trim().is_empty() => {
                return Err(perr(path, ln, "`usemtl` without a material name"));
            }
            _ => {}
        }
    }
    Ok(s)
}

/// The error for a vertex index that does not resolve (`face` is `None` for `l` lines).
fn vertex_index_error(
    text: &str,
    path: &Path,
    ln: usize,
    idx: i64,
    nv: usize,
    face: Option<usize>,
) -> Error {
    let total = count_v_lines(text);
    if idx > 0 && usize::try_from(idx).is_ok_and(|i| i <= total) {
        return perr(
            path,
            ln,
            format!(
                "vertex index {idx} refers to a vertex defined later in the file ({nv} defined before this line); forward references are not supported"
            ),
        );
    }
    let count = if idx < 0 { nv } else { total };
    match face {
        Some(f) => MeshError::new(MeshErrorKind::IndexOutOfRange { index: idx, count })
            .face(f)
            .line(ln)
            .path(path)
            .into(),
        None => perr(
            path,
            ln,
            format!("`l` element: vertex index {idx} out of range ({count} vertices)"),
        ),
    }
}

fn tobj_error(e: tobj::LoadError, scan: &ObjScan, path: &Path) -> Error {
    match (e, scan.colour_switch_line) {
        (tobj::LoadError::FaceColorOutOfBounds, Some(l)) => perr(
            path,
            l,
            "vertex colours (x y z r g b) are given on some `v` lines but not on others (first change here)",
        ),
        (e, _) => perr(
            path,
            0,
            format!(
                "tobj failed to read the file: {e} (the line scan found nothing wrong, so no line is known)"
            ),
        ),
    }
}

fn inconsistency(path: &Path, line: usize, msg: String) -> Error {
    perr(
        path,
        line,
        format!("OBJ reader inconsistency (tobj and the line scan disagree): {msg}"),
    )
}

/// Maps `tobj`'s models back onto the scan's global vertices and takes the positions from them.
fn merge_tobj(
    models: &[tobj::Model],
    scan: &ObjScan,
    positions: &mut [[f64; 3]],
    path: &Path,
) -> Result<()> {
    let nseq = scan.is_face.len();
    let last_line = scan.element_line(nseq.saturating_sub(1));
    let mut s = 0usize;
    let mut local_to_global: Vec<u32> = Vec::new();
    for model in models {
        let m = &model.mesh;
        let name = &model.name;
        let nf = if m.face_arities.is_empty() {
            if m.indices.len() % 3 != 0 {
                return Err(inconsistency(
                    path,
                    last_line,
                    format!(
                        "model `{name}`: {} indices in a triangle-only model",
                        m.indices.len()
                    ),
                ));
            }
            m.indices.len() / 3
        } else {
            m.face_arities.len()
        };
        local_to_global.clear();
        let mut at = 0usize;
        for k in 0..nf {
            let arity = if m.face_arities.is_empty() {
                3
            } else {
                m.face_arities.get(k).map_or(0, |&a| a as usize)
            };
            if s >= nseq {
                return Err(inconsistency(
                    path,
                    last_line,
                    format!("tobj reports more faces than the {nseq} found by the line scan"),
                ));
            }
            let line = scan.element_line(s);
            let sc = scan.element(s);
            if sc.len() != arity {
                return Err(inconsistency(
                    path,
                    line,
                    format!(
                        "face has {} corners in the scan but {arity} in tobj (model `{name}`)",
                        sc.len()
                    ),
                ));
            }
            let Some(li) = m.indices.get(at..at + arity) else {
                return Err(inconsistency(
                    path,
                    line,
                    format!("model `{name}`: face indices run past the end"),
                ));
            };
            for (&l, &g) in li.iter().zip(sc) {
                let l = l as usize;
                if l == local_to_global.len() {
                    local_to_global.push(g);
                } else if local_to_global.get(l) != Some(&g) {
                    return Err(inconsistency(
                        path,
                        line,
                        format!(
                            "model `{name}`: local vertex {l} does not map to one global vertex ({} and {g})",
                            local_to_global.get(l).map_or(-1, |&x| x as i64)
                        ),
                    ));
                }
            }
            at += arity;
            s += 1;
        }
        if at != m.indices.len() || local_to_global.len() * 3 != m.positions.len() {
            return Err(inconsistency(
                path,
                scan.element_line(s.saturating_sub(1)),
                format!(
                    "model `{name}`: {} indices / {} positions, but the scan maps {at} corners onto {} vertices",
                    m.indices.len(),
                    m.positions.len() / 3,
                    local_to_global.len()
                ),
            ));
        }
        for (p, &g) in m.positions.chunks_exact(3).zip(&local_to_global) {
            let p = [p[0], p[1], p[2]];
            let Some(q) = positions.get_mut(g as usize) else {
                return Err(inconsistency(
                    path,
                    0,
                    format!("global vertex {g} out of range"),
                ));
            };
            let same = p
                .iter()
                .zip(q.iter())
                .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
            if !same {
                let line = scan.vertex_line.get(g as usize).map_or(0, |&l| l as usize);
                return Err(inconsistency(
                    path,
                    line,
                    format!("coordinates of vertex {g} differ: {p:?} vs {q:?}"),
                ));
            }
            *q = p;
        }
    }
    if s != nseq {
        return Err(inconsistency(
            path,
            scan.element_line(s),
            format!("tobj reports {s} faces, the line scan {nseq}"),
        ));
    }
    Ok(())
}

/// Parses OBJ text (any bytes; invalid UTF-8 is replaced, which only matters in comments/names).
fn parse_obj(bytes: &[u8], path: &Path) -> Result<Mesh> {
    let text: Cow<str> = String::from_utf8_lossy(bytes);
    let text: &str = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let mut scan = scan_obj(text, path)?;

    let mut reader: &[u8] = text.as_bytes();
    // Materials are not needed for parameterization (the writer copies `mtllib`/`usemtl` lines
    // verbatim), so no .mtl file is read: missing ones are no error, malformed ones cannot hurt.
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &tobj_options(), |_| {
        Ok((Vec::new(), Default::default()))
    })
    .map_err(|e| tobj_error(e, &scan, path))?;

    let mut positions = std::mem::take(&mut scan.positions);
    merge_tobj(&models, &scan, &mut positions, path)?;
    drop(models);

    let nfaces = scan.is_face.iter().filter(|&&f| f).count();
    let ntri: usize = (scan.is_face.iter().enumerate())
        .filter(|(_, f)| **f)
        .map(|(s, _)| scan.element(s).len().saturating_sub(2))
        .sum();
    let mut mesh = Mesh {
        positions,
        triangles: Vec::with_capacity(ntri),
        tri_face: Vec::with_capacity(ntri),
        face_offsets: Vec::with_capacity(nfaces + 1),
        face_vertices: Vec::with_capacity(scan.corners.len()),
        face_line: Vec::with_capacity(nfaces),
        vertex_line: Vec::new(),
        source: Some(path.to_path_buf()),
        format: Format::Obj,
    };
    mesh.face_offsets.push(0);
    let mut f = 0usize;
    for (s, &is_face) in scan.is_face.iter().enumerate() {
        if !is_face {
            continue;
        }
        let line = scan.element_line(s);
        mesh.push_face(f, scan.element(s))
            .map_err(|e| locate(e, line, path))?;
        mesh.face_line.push(line_u32(line));
        f += 1;
    }
    mesh.vertex_line = scan.vertex_line;
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------------
// OFF
// ---------------------------------------------------------------------------------------------

/// Non-blank, non-comment lines of an OFF file, with their 1-based numbers.
struct OffLines<'a> {
    rest: &'a [u8],
    line: usize,
}

impl<'a> OffLines<'a> {
    /// The next line with content (comments after `#` removed).
    fn next_content(&mut self) -> Option<(usize, &'a [u8])> {
        while !self.rest.is_empty() {
            let (line, rest) = match self.rest.iter().position(|&b| b == b'\n') {
                Some(i) => (&self.rest[..i], &self.rest[i + 1..]),
                None => (self.rest, &[][..]),
            };
            self.rest = rest;
            self.line += 1;
            let content = match line.iter().position(|&b| b == b'#') {
                Some(i) => &line[..i],
                None => line,
            };
            if content.iter().any(|b| !b.is_ascii_whitespace()) {
                return Some((self.line, content));
            }
        }
        None
    }
}

fn off_tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace())
        .filter(|t| !t.is_empty())
}

fn tok_str(t: &[u8]) -> Cow<'_, str> {
    String::from_utf8_lossy(t)
}

fn tok_f64(t: &[u8]) -> Option<f64> {
    std::str::from_utf8(t).ok()?.parse().ok()
}

fn tok_u64(t: &[u8]) -> Option<u64> {
    std::str::from_utf8(t).ok()?.parse().ok()
}

fn tok_i64(t: &[u8]) -> Option<i64> {
    std::str::from_utf8(t).ok()?.parse().ok()
}

/// Parses OFF (also COFF, NOFF, CNOFF, ST…OFF: values after x y z are ignored; colours after a
/// face's indices too). One vertex or face per line.
fn parse_off(bytes: &[u8], path: &Path) -> Result<Mesh> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let newlines = bytes.iter().filter(|&&b| b == b'\n').count();
    let total_lines = (newlines + usize::from(!bytes.ends_with(b"\n"))).max(1);
    let mut lines = OffLines {
        rest: bytes,
        line: 0,
    };
    let eof = |what: String| perr(path, total_lines, format!("unexpected end of file: {what}"));

    let Some((hl, header)) = lines.next_content() else {
        return Err(perr(path, 1, "empty file: expected an `OFF` header"));
    };
    let mut toks = off_tokens(header);
    let first = toks.next().unwrap_or_default();
    let upper = first.to_ascii_uppercase();
    let (cl, counts_line): (usize, Vec<&[u8]>) = if let Some(prefix) = upper.strip_suffix(b"OFF") {
        // `4OFF` (homogeneous) and `nOFF` (n-dimensional) have other vertex layouts.
        let orig_prefix = first.get(..prefix.len()).unwrap_or_default();
        if orig_prefix.contains(&b'4') || orig_prefix.contains(&b'n') {
            return Err(perr(
                path,
                hl,
                format!(
                    "`{}` (homogeneous or n-dimensional OFF) is not supported",
                    tok_str(first)
                ),
            ));
        }
        if !matches!(
            prefix,
            b"" | b"C" | b"N" | b"CN" | b"NC" | b"ST" | b"STC" | b"STN" | b"STCN" | b"STNC"
        ) {
            return Err(perr(
                path,
                hl,
                format!("unknown OFF header `{}`", tok_str(first)),
            ));
        }
        let rest: Vec<&[u8]> = toks.collect();
        if rest
            .first()
            .is_some_and(|t| t.eq_ignore_ascii_case(b"BINARY"))
        {
            return Err(perr(path, hl, "binary OFF is not supported"));
        }
        if rest.is_empty() {
            match lines.next_content() {
                Some((l, c)) => (l, off_tokens(c).collect()),
                None => return Err(eof("expected the counts `nv nf ne`".into())),
            }
        } else {
            (hl, rest)
        }
    } else if tok_u64(first).is_some() {
        // The header keyword is optional in OFF.
        (hl, off_tokens(header).collect())
    } else {
        return Err(perr(
            path,
            hl,
            format!("expected an `OFF` header, found `{}`", tok_str(first)),
        ));
    };
    if counts_line.len() < 2 || counts_line.len() > 3 {
        return Err(perr(
            path,
            cl,
            "expected the counts `nv nf ne` (vertices, faces, edges)",
        ));
    }
    let count = |t: &[u8], what: &str| {
        tok_u64(t).ok_or_else(|| perr(path, cl, format!("bad {what} count `{}`", tok_str(t))))
    };
    let nv = count(counts_line[0], "vertex")?;
    let nf = count(counts_line[1], "face")?;
    if let Some(t) = counts_line.get(2) {
        count(t, "edge")?;
    }
    // Fail fast on counts the file cannot hold: a vertex line takes at least 6 bytes
    // ("0 0 0\n"), a face line at least 7 ("3 0 1 2").
    let need = u128::from(nv) * 6 + u128::from(nf) * 7;
    if need > bytes.len() as u128 || nv > u64::from(u32::MAX) || nf > u64::from(u32::MAX) {
        return Err(perr(
            path,
            cl,
            format!(
                "header says {nv} vertices and {nf} faces, which cannot fit in a file of {} bytes",
                bytes.len()
            ),
        ));
    }
    let (nv, nf) = (nv as usize, nf as usize);

    let mut positions = Vec::with_capacity(nv);
    let mut vertex_line = Vec::with_capacity(nv);
    for i in 0..nv {
        let Some((l, c)) = lines.next_content() else {
            return Err(eof(format!("expected {nv} vertices, found {i}")));
        };
        let mut t = off_tokens(c);
        let mut p = [0.0f64; 3];
        for (k, x) in p.iter_mut().enumerate() {
            let Some(tok) = t.next() else {
                return Err(perr(
                    path,
                    l,
                    format!("vertex {i}: {k} coordinate(s), 3 needed"),
                ));
            };
            *x = tok_f64(tok).ok_or_else(|| {
                perr(
                    path,
                    l,
                    format!("vertex {i}: bad coordinate `{}`", tok_str(tok)),
                )
            })?;
        }
        positions.push(p);
        vertex_line.push(line_u32(l));
    }

    let mut mesh = Mesh {
        positions,
        triangles: Vec::with_capacity(nf),
        tri_face: Vec::with_capacity(nf),
        face_offsets: Vec::with_capacity(nf + 1),
        face_vertices: Vec::with_capacity(nf.saturating_mul(3)),
        face_line: Vec::with_capacity(nf),
        vertex_line,
        source: Some(path.to_path_buf()),
        format: Format::Off,
    };
    mesh.face_offsets.push(0);
    let mut poly: Vec<u32> = Vec::new();
    for f in 0..nf {
        let Some((l, c)) = lines.next_content() else {
            return Err(eof(format!("expected {nf} faces, found {f}")));
        };
        let mut t = off_tokens(c);
        let kt = t.next().unwrap_or_default();
        let k = tok_u64(kt).ok_or_else(|| {
            perr(
                path,
                l,
                format!("face {f}: bad corner count `{}`", tok_str(kt)),
            )
        })?;
        if k < 3 {
            return Err(MeshError::new(MeshErrorKind::TooFewCorners {
                corners: k as usize,
            })
            .face(f)
            .line(l)
            .path(path)
            .into());
        }
        poly.clear();
        for j in 0..k {
            let Some(tok) = t.next() else {
                return Err(perr(
                    path,
                    l,
                    format!("face {f}: says {k} corners but lists {j}"),
                ));
            };
            let idx = tok_i64(tok).ok_or_else(|| {
                perr(
                    path,
                    l,
                    format!("face {f}: bad vertex index `{}`", tok_str(tok)),
                )
            })?;
            match usize::try_from(idx) {
                Ok(v) if v < nv => poly.push(v as u32),
                _ => {
                    return Err(MeshError::new(MeshErrorKind::IndexOutOfRange {
                        index: idx,
                        count: nv,
                    })
                    .face(f)
                    .line(l)
                    .path(path)
                    .into());
                }
            }
        }
        // Anything after the indices (a colour) is ignored.
        mesh.push_face(f, &poly).map_err(|e| locate(e, l, path))?;
        mesh.face_line.push(line_u32(l));
    }
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------------
// Reading UVs back
// ---------------------------------------------------------------------------------------------

/// The UVs of a PLY file (per-vertex `s t`, `u v` or `texture_u texture_v`, as the PLY writer
/// stores them, seam vertices already split): `mesh` with them, every vertex its own.
fn load_ply_uv_mesh(mesh: &Mesh, src: &Path) -> Result<UvMesh> {
    let bytes = std::fs::read(src).map_err(|e| Error::io(src, e))?;
    let d = super::ply::parse_ply_with_uv(&bytes, src)?;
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

/// Reads the UVs of `mesh` (loaded from an OBJ file) from the `vt` indices of its faces' corners;
/// PLY and glTF meshes go to their readers (`gltf::load_uv_mesh`).
///
/// Every corner must have a `vt` index; the file must still have the faces of `mesh`.
pub fn load_uv_mesh(mesh: &Mesh) -> Result<UvMesh> {
    let src = match (&mesh.source, mesh.format) {
        (Some(s), Format::Obj) => s,
        (Some(s), Format::Ply) => return load_ply_uv_mesh(mesh, s),
        (Some(s), Format::Gltf) => return super::gltf::load_uv_mesh(mesh, s),
        _ => {
            return Err(Error::Invalid(
                "reading UVs needs a mesh loaded from an OBJ, PLY or glTF file".into(),
            ));
        }
    };
    let bytes = std::fs::read(src).map_err(|e| Error::io(src, e))?;
    let text: Cow<str> = String::from_utf8_lossy(&bytes);
    let text: &str = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let changed = |line: usize, what: String| {
        Error::Invalid(format!(
            "{}:{line}: the file no longer matches the loaded mesh ({what}); it changed on disk since it was loaded",
            src.display()
        ))
    };
    let n = mesh.num_vertices();
    let nfaces = mesh.num_faces();
    let mut vts: Vec<[f64; 2]> = Vec::new();
    // vt index used by input vertex v (u32::MAX: none yet); extra vertices for other UVs.
    let mut claimed: Vec<u32> = vec![u32::MAX; n];
    let mut extra: HashMap<(u32, u32), u32> = HashMap::new();
    let mut xref: Vec<u32> = (0..n as u32).collect();
    let mut extra_vt: Vec<u32> = Vec::new();
    let mut corners: Vec<u32> = Vec::with_capacity(mesh.face_vertices.len());
    let (mut nv, mut fi, mut last) = (0usize, 0usize, 0usize);
    for (ln, line) in obj_lines(text) {
        last = ln;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => nv += 1,
            Some("vt") => {
                let mut t = [0.0f64; 2];
                for c in &mut t {
                    *c = words
                        .next()
                        .and_then(parse_f64)
                        .ok_or_else(|| perr(src, ln, "`vt` line needs 2 numbers"))?;
                }
                vts.push(t);
            }
            Some("f") => {
                if fi >= nfaces {
                    return Err(changed(ln, format!("more than the {nfaces} faces loaded")));
                }
                let face = face_corners(mesh, fi)?;
                let mut k = 0usize;
                for tok in words {
                    let mut parts = tok.split('/');
                    let vs = parts.next().unwrap_or("");
                    let ts = parts.next().unwrap_or("");
                    let v = vs.parse::<i64>().ok().and_then(|i| resolve(i, nv));
                    let v = match v {
                        Some(v) if face.get(k) == Some(&(v as u32)) => v,
                        _ => {
                            return Err(changed(
                                ln,
                                format!("face {fi}, corner {k} `{tok}` differs"),
                            ));
                        }
                    };
                    let Some(t) = ts.parse::<i64>().ok().and_then(|i| resolve(i, vts.len())) else {
                        return Err(Error::Invalid(format!(
                            "{}:{ln}: corner `{tok}` of face {fi} has no valid texture coordinate (`vt`) index",
                            src.display()
                        )));
                    };
                    let t = t as u32;
                    let nv_new = match claimed.get_mut(v) {
                        Some(c) if *c == u32::MAX || *c == t => {
                            *c = t;
                            v as u32
                        }
                        _ => {
                            let next = (n + extra_vt.len()) as u32;
                            *extra.entry((v as u32, t)).or_insert_with(|| {
                                xref.push(v as u32);
                                extra_vt.push(t);
                                next
                            })
                        }
                    };
                    corners.push(nv_new);
                    k += 1;
                }
                if k != face.len() {
                    return Err(changed(
                        ln,
                        format!("face {fi} has {k} corners, {} loaded", face.len()),
                    ));
                }
                fi += 1;
            }
            _ => {}
        }
    }
    if fi != nfaces || nv != n {
        return Err(changed(
            last,
            format!("{nv} vertices and {fi} faces in the file, {n} and {nfaces} loaded"),
        ));
    }
    let pick = |i: u32| vts.get(i as usize).copied().unwrap_or([0.0, 0.0]);
    let uv: Vec<[f64; 2]> = claimed.iter().chain(&extra_vt).map(|&t| pick(t)).collect();
    UvMesh::split(mesh, xref, uv, &corners)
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
        };
        out.face_offsets.push(0);
        for (f, w) in mesh.face_offsets.windows(2).enumerate() {
            let poly = corners
                .get(w[0] as usize..w[1] as usize)
                .unwrap_or_default();
            out.push_face(f, poly)?;
        }
        Ok(UvMesh {
            mesh: out,
            uv,
            xref,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `path` atomically: `f` writes to a hidden temp file in the same directory, which is
/// flushed, fsynced and renamed over `path`. On any error the temp file is removed and an
/// existing file at `path` is left as it was.
pub fn atomic_write(path: &Path, f: impl FnOnce(&mut BufWriter<File>) -> Result<()>) -> Result<()> {
    let name = path
        .file_name()
        .ok_or_else(|| Error::Invalid(format!("{}: not a file path", path.display())))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let stem: String = name.to_string_lossy().chars().take(64).collect();
    let pid = std::process::id();
    let (tmp, file) = loop {
        let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{stem}.{pid}.{n}.tmp"));
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(file) => break (tmp, file),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && n % 1000 != 999 => continue,
            Err(e) => return Err(Error::io(path, e)),
        }
    };
    let result = (|| {
        let mut w = BufWriter::with_capacity(1 << 16, file);
        f(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(path, e.into_error()))?;
        file.sync_all().map_err(|e| Error::io(path, e))?;
        drop(file);
        if let Ok(meta) = std::fs::metadata(path) {
            let _ = std::fs::set_permissions(&tmp, meta.permissions());
        }
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    match &result {
        Err(_) => {
            let _ = std::fs::remove_file(&tmp);
        }
        Ok(()) => {
            // Make the rename durable too (best effort).
            #[cfg(unix)]
            if let Ok(d) = File::open(&dir) {
                let _ = d.sync_all();
            }
        }
    }
    result
}

/// Whether `a` and `b` name the same file (canonical paths, or the same inode on Unix).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let Ok(ca) = std::fs::canonicalize(a) else {
        return false;
    };
    let cb = std::fs::canonicalize(b).ok().or_else(|| {
        let parent = match b.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        Some(std::fs::canonicalize(parent).ok()?.join(b.file_name()?))
    });
    if cb.as_deref() == Some(ca.as_path()) {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    false
}

/// Corners of face `f`, or an error if the mesh's CSR is inconsistent.
pub(crate) fn face_corners(mesh: &Mesh, f: usize) -> Result<&[u32]> {
    let range = match (mesh.face_offsets.get(f), mesh.face_offsets.get(f + 1)) {
        (Some(&a), Some(&b)) => mesh.face_vertices.get(a as usize..b as usize),
        _ => None,
    };
    range.ok_or_else(|| Error::Invalid(format!("mesh face {f}: inconsistent face offsets")))
}

/// Writes `mesh` as OBJ with one UV per vertex (`uv[i]` is `vt` number `i + 1`).
///
/// If the mesh was loaded from an OBJ file (`format == Obj`, `source` set), that file is
/// streamed to `out` and every line is copied byte for byte (line endings included), except:
/// its `vt` lines are dropped (the UV set is replaced), the new `vt` lines are written just
/// before the first `f` line, and every `f` corner becomes `V/T` or `V/T/N` (V and N as in the
/// input, T the new absolute `vt` index). So positions, order, polygons, groups, materials,
/// smoothing groups and normals come back unchanged. If the file no longer has the faces of
/// `mesh`, nothing is written and an error is returned. Otherwise a fresh OBJ is written from
/// `mesh` (`v`, `vt`, `f v/vt ...`, polygons kept). Numbers use `{}` (shortest round trip).
/// The output is written atomically ([`atomic_write`]); `out` must not be the mesh's source.
pub fn write_obj_with_uv(mesh: &Mesh, uv: &[[f64; 2]], out: &Path) -> Result<()> {
    write_obj_with_uv_corners(mesh, uv, None, out)
}

/// As [`write_obj_with_uv`], with `corner[j]` the `vt` (0-based) of polygon corner `j` (in
/// `face_vertices` order) when given: UVs cut along seams, positions and faces as in the input.
pub fn write_obj_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    check_uv_args(mesh, uv, corner, out)?;
    match (&mesh.source, mesh.format) {
        (Some(src), Format::Obj) => {
            let file = File::open(src).map_err(|e| Error::io(src, e))?;
            let reader = BufReader::with_capacity(1 << 16, file);
            atomic_write(out, |w| stream_obj(mesh, uv, corner, src, reader, w, out))
        }
        _ => atomic_write(out, |w| write_fresh_obj(mesh, uv, corner, w, out)),
    }
}

/// Writes `mesh` with UVs in the format `out`'s extension names: `.obj`
/// ([`write_obj_with_uv_corners`]) or `.ply` ([`super::ply::write_ply_with_uv_corners`]).
pub fn write_with_uv_corners(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
) -> Result<()> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("obj") => write_obj_with_uv_corners(mesh, uv, corner, out),
        Some("ply") => super::ply::write_ply_with_uv_corners(mesh, uv, corner, out),
        Some("gltf" | "glb") => super::gltf::write_gltf_with_uv_corners(mesh, uv, corner, out),
        _ => Err(Error::Invalid(format!(
            "{}: unsupported output file extension (supported: .obj, .ply, .gltf, .glb)",
            out.display()
        ))),
    }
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

fn write_vts(w: &mut impl Write, uv: &[[f64; 2]], eol: &[u8]) -> std::io::Result<()> {
    for t in uv {
        write!(w, "vt {} {}", t[0], t[1])?;
        w.write_all(eol)?;
    }
    Ok(())
}

fn write_fresh_obj(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    w: &mut impl Write,
    out: &Path,
) -> Result<()> {
    let io = |e| Error::io(out, e);
    let nv = mesh.num_vertices();
    writeln!(
        w,
        "# written by unfold: {nv} vertices, {} faces, {} UVs (vt)",
        mesh.num_faces(),
        uv.len()
    )
    .map_err(io)?;
    for p in &mesh.positions {
        writeln!(w, "v {} {} {}", p[0], p[1], p[2]).map_err(io)?;
    }
    write_vts(w, uv, b"\n").map_err(io)?;
    for f in 0..mesh.num_faces() {
        let corners = face_corners(mesh, f)?;
        let base = mesh.face_offsets[f] as usize;
        w.write_all(b"f").map_err(io)?;
        for (k, &v) in corners.iter().enumerate() {
            if v as usize >= nv {
                return Err(MeshError::new(MeshErrorKind::IndexOutOfRange {
                    index: v as i64,
                    count: nv,
                })
                .face(f)
                .into());
            }
            let t = corner.map_or(v, |c| c[base + k]);
            write!(w, " {}/{}", v as u64 + 1, t as u64 + 1).map_err(io)?;
        }
        w.write_all(b"\n").map_err(io)?;
    }
    Ok(())
}

/// Streams the source OBJ to `w`, replacing the UV set (see [`write_obj_with_uv`]).
fn stream_obj(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    src: &Path,
    mut r: impl BufRead,
    w: &mut impl Write,
    out: &Path,
) -> Result<()> {
    let io = |e| Error::io(out, e);
    let changed = |line: usize, what: String| {
        Error::Invalid(format!(
            "{}:{line}: the file no longer matches the loaded mesh ({what}); it changed on disk since it was loaded, so {} was not written",
            src.display(),
            out.display()
        ))
    };
    let mut buf: Vec<u8> = Vec::with_capacity(256);
    let (mut ln, mut nv, mut fi) = (0usize, 0usize, 0usize);
    let mut vt_written = false;
    let mut eol: &'static [u8] = b"\n";
    let mut last_terminated = true;
    loop {
        buf.clear();
        if r.read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(src, e))?
            == 0
        {
            break;
        }
        ln += 1;
        let (body, ending): (&[u8], &'static [u8]) = if let Some(b) = buf.strip_suffix(b"\r\n") {
            (b, b"\r\n")
        } else if let Some(b) = buf.strip_suffix(b"\n") {
            (b, b"\n")
        } else {
            (&buf[..], b"")
        };
        last_terminated = !ending.is_empty();
        if last_terminated {
            eol = ending;
        }
        let cls = if ln == 1 {
            body.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(body)
        } else {
            body
        };
        let text = String::from_utf8_lossy(cls);
        let mut words = text.split_whitespace();
        match words.next() {
            Some("vt") => continue,
            Some("v") => {
                nv += 1;
                w.write_all(&buf).map_err(io)?;
            }
            Some("f") => {
                if !vt_written {
                    write_vts(w, uv, eol).map_err(io)?;
                    vt_written = true;
                }
                if fi >= mesh.num_faces() {
                    return Err(changed(
                        ln,
                        format!("more than the {} faces loaded", mesh.num_faces()),
                    ));
                }
                let face = face_corners(mesh, fi)?;
                w.write_all(b"f").map_err(io)?;
                let mut k = 0usize;
                for tok in words {
                    let mut parts = tok.split('/');
                    let vs = parts.next().unwrap_or("");
                    let _old_vt = parts.next();
                    let vn = parts.next().filter(|s| !s.is_empty());
                    let g = vs.parse::<i64>().ok().and_then(|i| resolve(i, nv));
                    match g {
                        Some(g) if face.get(k) == Some(&(g as u32)) => {
                            let t = corner
                                .map_or(g, |c| c[mesh.face_offsets[fi] as usize + k] as usize);
                            write!(w, " {vs}/{}", t + 1).map_err(io)?;
                            if let Some(n) = vn {
                                write!(w, "/{n}").map_err(io)?;
                            }
                        }
                        _ => {
                            return Err(changed(
                                ln,
                                format!("face {fi}, corner {k} `{tok}` differs"),
                            ));
                        }
                    }
                    k += 1;
                }
                if k != face.len() {
                    return Err(changed(
                        ln,
                        format!("face {fi} has {k} corners, {} loaded", face.len()),
                    ));
                }
                w.write_all(ending).map_err(io)?;
                fi += 1;
            }
            Some("l") if cls.contains(&b'/') => {
                // Polyline corners may reference the dropped `vt` lines: point them at the new ones.
                w.write_all(b"l").map_err(io)?;
                for tok in words {
                    let vs = tok.split('/').next().unwrap_or("");
                    let Some(g) = vs.parse::<i64>().ok().and_then(|i| resolve(i, nv)) else {
                        return Err(changed(ln, format!("`l` corner `{tok}` does not resolve")));
                    };
                    write!(w, " {vs}/{}", g + 1).map_err(io)?;
                }
                w.write_all(ending).map_err(io)?;
            }
            _ => w.write_all(&buf).map_err(io)?,
        }
    }
    if fi != mesh.num_faces() {
        return Err(changed(
            ln,
            format!("{fi} faces in the file, {} loaded", mesh.num_faces()),
        ));
    }
    if nv != mesh.num_vertices() {
        return Err(changed(
            ln,
            format!("{nv} vertices in the file, {} loaded", mesh.num_vertices()),
        ));
    }
    if !vt_written && !uv.is_empty() {
        if !last_terminated {
            w.write_all(eol).map_err(io)?;
        }
        write_vts(w, uv, eol).map_err(io)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn write(dir: &tempfile::TempDir, name: &str, contents: &[u8]) -> PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, contents).unwrap();
        p
    }

    fn load_str(name: &str, contents: &str) -> (tempfile::TempDir, PathBuf, Result<Mesh>) {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, name, contents.as_bytes());
        let r = load(&p);
        (dir, p, r)
    }

    fn mesh_err(r: Result<Mesh>) -> MeshError {
        match r {
            Err(Error::Mesh(m)) => m,
            Err(e) => panic!("expected a mesh error, got {e}"),
            Ok(_) => panic!("expected an error"),
        }
    }

    fn parse_line(r: Result<Mesh>) -> (usize, String) {
        match r {
            Err(Error::Parse { line, msg, .. }) => (line, msg),
            Err(e) => panic!("expected a parse error, got {e}"),
            Ok(_) => panic!("expected an error"),
        }
    }

    fn faces(m: &Mesh) -> Vec<Vec<u32>> {
        (0..m.num_faces()).map(|f| m.face(f).to_vec()).collect()
    }

    const POLYS: &str = "# polygons\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\nv 3 0.5 0\n\
f 1 2 3 4\nf 2 5 6 3\nf 5 7 6 3 2\nf 1 2 3\n";

    #[test]
    fn obj_polygons_are_fan_triangulated() {
        let (_d, p, r) = load_str("polys.obj", POLYS);
        let m = r.unwrap();
        assert_eq!(m.num_vertices(), 7);
        assert_eq!(
            faces(&m),
            vec![
                vec![0, 1, 2, 3],
                vec![1, 4, 5, 2],
                vec![4, 6, 5, 2, 1],
                vec![0, 1, 2]
            ]
        );
        assert_eq!(m.num_triangles(), 2 + 2 + 3 + 1);
        assert_eq!(m.tri_face, vec![0, 0, 1, 1, 2, 2, 2, 3]);
        // Each polygon's triangles are a fan over its own corners (the fan start is chosen by
        // `Mesh::choose_fans`), covering the polygon's area.
        for (t, tri) in m.triangles.iter().enumerate() {
            let f = m.tri_face[t] as usize;
            assert!(
                tri.iter().all(|v| m.face(f).contains(v)),
                "{tri:?} not in face {f}"
            );
        }
        assert_eq!(m.face_line, vec![9, 10, 11, 12]);
        assert_eq!(m.vertex_line, vec![2, 3, 4, 5, 6, 7, 8]);
        assert_eq!(m.positions[6], [3.0, 0.5, 0.0]);
        assert_eq!(m.format, Format::Obj);
        assert_eq!(m.source.as_deref(), Some(p.as_path()));
    }

    #[test]
    fn obj_negative_indices() {
        let (_d, _p, r) = load_str(
            "neg.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\nf 1 -3 4\n",
        );
        let m = r.unwrap();
        assert_eq!(faces(&m), vec![vec![0, 1, 2], vec![1, 3, 2], vec![0, 1, 3]]);
        assert_eq!(m.face_line, vec![4, 6, 7]);
    }

    #[test]
    fn obj_corner_forms() {
        let (_d, _p, r) = load_str(
            "forms.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n\
f 1/1/1 2/2/1 3/3/1\nf 2//1 4//1 3//1\nf 1/1 2/2 4/3\nf 4 -1/-1/-1 -2//-1\n",
        );
        let m = r.unwrap();
        assert_eq!(
            faces(&m),
            vec![vec![0, 1, 2], vec![1, 3, 2], vec![0, 1, 3], vec![3, 3, 2]]
        );
    }

    #[test]
    fn obj_out_of_range_has_line() {
        let (_d, p, r) = load_str(
            "oor.obj",
            "v 0 0 0\nv 1 0 0\nv 0 1 0\n\n# c\nf 1 2 3\nf 1 2 4\n",
        );
        let e = mesh_err(r);
        assert_eq!(
            e.kind,
            MeshErrorKind::IndexOutOfRange { index: 4, count: 3 }
        );
        assert_eq!(e.line, Some(7));
        assert_eq!(e.face, Some(1));
        assert_eq!(e.path.as_deref(), Some(p.as_path()));
        let (_d, _p, r) = load_str("neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n");
        let e = mesh_err(r);
        assert_eq!(
            e.kind,
            MeshErrorKind::IndexOutOfRange {
                index: -4,
                count: 3
            }
        );
        assert_eq!(e.line, Some(4));
        // The error text names file and line.
        let (_d, p, r) = load_str("oor2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
        let s = r.unwrap_err().to_string();
        assert!(s.contains(&format!("{}:4", p.display())), "{s}");
    }

    #[test]
    fn obj_index_zero_and_bad_tokens() {
        let (_d, _p, r) = load_str("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
        let e = mesh_err(r);
        assert_eq!(
            e.kind,
            MeshErrorKind::IndexOutOfRange { index: 0, count: 3 }
        );
        assert_eq!(e.line, Some(4));
        for (bad, want) in [
            ("f 1 2 x\n", "bad vertex index"),
            ("f 1 2 3/1\n", "texture coordinate index 1"),
            ("f 1 2 3//1\n", "normal index 1"),
            ("f 1 2 /3\n", "no vertex index"),
            ("f 1 2 3/1/1/1\n", "more than three"),
            ("f 1 2 99999999999999999999\n", "bad vertex index"),
            ("f 1 2 3 # comment\n", "bad vertex index"),
            ("f 1 2 3/-9223372036854775808\n", "texture coordinate index"),
        ] {
            let (_d, _p, r) = load_str("bad.obj", &format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{bad}"));
            let (line, msg) = parse_line(r);
            assert_eq!(line, 4, "{bad}");
            assert!(msg.contains(want), "{bad}: {msg}");
        }
        let (_d, _p, r) = load_str("fwd.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n");
        let (line, msg) = parse_line(r);
        assert_eq!(line, 3);
        assert!(msg.contains("defined later"), "{msg}");
    }

    #[test]
    fn obj_too_few_corners_and_bad_v_lines() {
        let (_d, _p, r) = load_str("few.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n");
        let e = mesh_err(r);
        assert_eq!(e.kind, MeshErrorKind::TooFewCorners { corners: 2 });
        assert_eq!((e.face, e.line), (Some(1), Some(5)));
        for (bad, want) in [
            ("v 1 2\n", "2 coordinate"),
            ("v 1 2 z\n", "bad vertex coordinate"),
            ("v 1 2 3 0\n", "w is 0"),
            ("v 1 2 3 4 5\n", "5 values"),
            ("v 1 2 3 4 5 6 7\n", "more than 6"),
            ("v 1 2 3 a b c\n", "colour"),
            ("vt 1\n", "`vt` line has 1"),
            ("vn 1 2 q\n", "bad number"),
            ("usemtl\n", "usemtl"),
        ] {
            let (_d, _p, r) = load_str("badv.obj", &format!("# x\n{bad}v 0 0 0\n"));
            let (line, msg) = parse_line(r);
            assert_eq!(line, 2, "{bad}");
            assert!(msg.contains(want), "{bad}: {msg}");
        }
    }

    #[test]
    fn obj_vertex_weight_colour_and_nan() {
        let (_d, _p, r) = load_str(
            "w.obj",
            "v 2 4 6 2\nv 1 0 0\nv nan inf -inf\nv 0 0 1\nf 1 2 3\nf 1 2 4\n",
        );
        let m = r.unwrap();
        assert_eq!(m.positions[0], [1.0, 2.0, 3.0]);
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
        assert!(m.positions[2][0].is_nan() && m.positions[2][1] == f64::INFINITY);
        assert_eq!(m.vertex_line[2], 3);
        // Colours on every vertex are fine; on some only, tobj refuses: the line is named.
        let (_d, _p, r) = load_str(
            "c.obj",
            "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n",
        );
        assert_eq!(r.unwrap().positions[2], [0.0, 1.0, 0.0]);
        let (_d, _p, r) = load_str("c.obj", "v 0 0 0 1 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        let (line, msg) = parse_line(r);
        assert_eq!(line, 2);
        assert!(msg.contains("colours"), "{msg}");
    }

    #[test]
    fn obj_groups_and_materials_keep_global_indices() {
        let src = "mtllib missing_file.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\no first\nusemtl red\n\
f 3 4 1\ng second\nv 2 0 0\nv 2 1 0\nf 2 5 6 3\nusemtl blue\nf 6 3 2\no third\nusemtl red\nf 4 1 2 3\n";
        let (_d, _p, r) = load_str("groups.obj", src);
        let m = r.unwrap();
        let pos: Vec<[f64; 3]> = vec![
            [0., 0., 0.],
            [1., 0., 0.],
            [1., 1., 0.],
            [0., 1., 0.],
            [2., 0., 0.],
            [2., 1., 0.],
        ];
        assert_eq!(m.positions, pos);
        assert_eq!(
            faces(&m),
            vec![
                vec![2, 3, 0],
                vec![1, 4, 5, 2],
                vec![5, 2, 1],
                vec![3, 0, 1, 2]
            ]
        );
        // Triangle corners are corners of their face (global indices, the file's positions).
        assert_eq!(m.tri_face, vec![0, 1, 1, 2, 3, 3]);
        for (t, tri) in m.triangles.iter().enumerate() {
            let f = m.tri_face[t] as usize;
            assert!(
                tri.iter().all(|v| m.face(f).contains(v)),
                "{tri:?} not in face {f}"
            );
        }
        assert_eq!(m.face_line, vec![8, 12, 14, 17]);
    }

    #[test]
    fn obj_unreferenced_vertices_keep_positions() {
        let (_d, _p, r) = load_str(
            "unref.obj",
            "v 9 9 9\nv 0 0 0\nv 1 0 0\nv 7 7 7\nv 0 1 0\nf 2 3 5\nv -1 -2 -3\n",
        );
        let m = r.unwrap();
        assert_eq!(m.num_vertices(), 6);
        assert_eq!(m.positions[0], [9.0, 9.0, 9.0]);
        assert_eq!(m.positions[3], [7.0, 7.0, 7.0]);
        assert_eq!(m.positions[5], [-1.0, -2.0, -3.0]);
        assert_eq!(m.vertex_line, vec![1, 2, 3, 4, 5, 7]);
        assert_eq!(faces(&m), vec![vec![1, 2, 4]]);
    }

    #[test]
    fn obj_crlf_bom_comments_whitespace() {
        let src = "\u{feff}# c\r\nv 0 0 0\r\n  v 1 0 0 \r\n\tv 0 1 0\r\n\r\n   \r\n  f 1 2 3\r\nl 1 2\r\nl 1 2 3\r\nl\r\nf 3 2 1\r\n";
        let (_d, _p, r) = load_str("crlf.obj", src);
        let m = r.unwrap();
        assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
        assert_eq!(faces(&m), vec![vec![0, 1, 2], vec![2, 1, 0]]);
        assert_eq!(m.face_line, vec![7, 11]);
        assert_eq!(m.vertex_line, vec![2, 3, 4]);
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

    #[test]
    fn obj_garbage_never_panics() {
        let base = format!(
            "{POLYS}vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 -1//1\no x\nusemtl m\nl 1 2 3\ng\nf 1 -2 3 4\n"
        );
        let bytes = base.as_bytes();
        let dir = tempfile::tempdir().unwrap();
        for cut in 0..bytes.len() {
            let p = write(&dir, "cut.obj", &bytes[..cut]);
            let _ = load(&p);
        }
        let mut x: u64 = 0x9E3779B97F4A7C15;
        let alphabet = b" \n\r/-0123456789vftnl#.eog";
        for _ in 0..400 {
            let mut b = bytes.to_vec();
            for _ in 0..4 {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let i = (x % b.len() as u64) as usize;
                b[i] = alphabet[((x >> 32) % alphabet.len() as u64) as usize];
            }
            let p = write(&dir, "mut.obj", &b);
            if let Ok(m) = load(&p) {
                let tri: usize = (0..m.num_faces()).map(|f| m.face(f).len() - 2).sum();
                assert_eq!(tri, m.num_triangles());
            }
            let p = write(&dir, "mut.off", &b);
            let _ = load(&p);
        }
    }

    // --- OFF -------------------------------------------------------------------------------

    #[test]
    fn off_basic() {
        let (_d, _p, r) = load_str(
            "a.off",
            "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3\n",
        );
        let m = r.unwrap();
        assert_eq!(m.format, Format::Off);
        assert_eq!(faces(&m), vec![vec![0, 1, 2], vec![0, 1, 2, 3]]);
        assert_eq!(m.num_triangles(), 3);
        assert_eq!(m.vertex_line, vec![3, 4, 5, 6]);
        assert_eq!(m.face_line, vec![7, 8]);
        assert_eq!(m.positions[2], [1.0, 1.0, 0.0]);
    }

    #[test]
    fn off_comments_colours_variants() {
        let src = "# head\r\nCOFF # colours\r\n\r\n# counts next\r\n3 1 3\r\n0 0 0 255 0 0 255\r\n# mid\r\n1 0 0 0 255 0 255\r\n  0 1 0 0 0 255 255  \r\n\r\n3 0 1 2 0.5 0.5 0.5 # grey\r\n";
        let (_d, _p, r) = load_str("c.off", src);
        let m = r.unwrap();
        assert_eq!(m.positions, vec![[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]]);
        assert_eq!(m.vertex_line, vec![6, 8, 9]);
        assert_eq!(m.face_line, vec![11]);
        for header in [
            "OFF 3 1 0",
            "NOFF\n3 1",
            "CNOFF 3 1 0",
            "STOFF\n3 1 0",
            "3 1 0",
        ] {
            let (_d, _p, r) = load_str(
                "v.off",
                &format!("{header}\n0 0 0 1 1\n1 0 0 1 1\n0 1 0 1 1\n3 2 1 0\n"),
            );
            assert_eq!(faces(&r.unwrap()), vec![vec![2, 1, 0]], "{header}");
        }
    }

    #[test]
    fn off_errors() {
        let cases: &[(&str, usize, &str)] = &[
            (
                "OFF\n3 1 0\n0.000000 0.000000 0.000000\n1.000000 0.000000 0.000000\n",
                4,
                "expected 3 vertices, found 2",
            ),
            (
                "OFF\n3 2 0\n0.0 0.0 0.0\n1.0 0.0 0.0\n0.0 1.0 0.0\n3 0 1 2\n",
                6,
                "expected 2 faces, found 1",
            ),
            ("OFF\n3 1 0\n0 0 0\n1 0 0\n", 2, "cannot fit"),
            (
                "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n",
                4,
                "bad coordinate",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n",
                4,
                "2 coordinate",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n",
                6,
                "says 4 corners but lists 3",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 b\n",
                6,
                "bad vertex index",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\nq 0 1 2\n",
                6,
                "bad corner count",
            ),
            ("OFF\n3 x 0\n", 2, "bad face count"),
            ("OFF\n3\n", 2, "expected the counts"),
            ("OFF\n", 1, "end of file"),
            ("PLY\n3 1 0\n", 1, "expected an `OFF` header"),
            ("4OFF\n3 1 0\n", 1, "not supported"),
            ("nOFF\n3\n3 1 0\n", 1, "not supported"),
            ("XOFF\n3 1 0\n", 1, "unknown OFF header"),
            ("OFF BINARY\n", 1, "binary"),
            ("", 1, "empty file"),
            ("# only a comment\n", 1, "empty file"),
        ];
        for (src, line, want) in cases {
            let (_d, _p, r) = load_str("e.off", src);
            let (l, msg) = parse_line(r);
            assert_eq!(l, *line, "{src:?}: {msg}");
            assert!(msg.contains(want), "{src:?}: {msg}");
        }
        let (_d, _p, r) = load_str("k.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n2 0 1\n");
        let e = mesh_err(r);
        assert_eq!(e.kind, MeshErrorKind::TooFewCorners { corners: 2 });
        assert_eq!((e.face, e.line), (Some(1), Some(7)));
        let (_d, _p, r) = load_str("o.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
        let e = mesh_err(r);
        assert_eq!(
            e.kind,
            MeshErrorKind::IndexOutOfRange { index: 3, count: 3 }
        );
        assert_eq!((e.face, e.line), (Some(0), Some(6)));
        let (_d, _p, r) = load_str("n.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n");
        assert_eq!(
            mesh_err(r).kind,
            MeshErrorKind::IndexOutOfRange {
                index: -1,
                count: 3
            }
        );
    }

    #[test]
    fn off_absurd_counts_fail_fast() {
        for header in [
            "OFF\n1000000000000 1 0\n",
            "OFF\n3 1000000000000 0\n",
            "OFF\n18446744073709551615 18446744073709551615 0\n",
        ] {
            let t = Instant::now();
            let (_d, _p, r) = load_str(
                "big.off",
                &format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
            );
            let (line, msg) = parse_line(r);
            assert_eq!(line, 2);
            assert!(msg.contains("cannot fit"), "{msg}");
            assert!(t.elapsed().as_secs_f64() < 1.0);
        }
        // A face claiming a huge corner count just runs out of tokens.
        let (_d, _p, r) = load_str(
            "k.off",
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n1000000000000 0 1 2\n",
        );
        let (line, msg) = parse_line(r);
        assert_eq!(line, 6);
        assert!(msg.contains("lists 3"), "{msg}");
    }

    // --- writer ------------------------------------------------------------------------------

    fn uv_for(m: &Mesh) -> Vec<[f64; 2]> {
        m.positions
            .iter()
            .enumerate()
            .map(|(i, p)| [p[0] * 0.5 + 0.125, i as f64 / 3.0])
            .collect()
    }

    fn lines_of(b: &[u8]) -> Vec<&[u8]> {
        b.split_inclusive(|&c| c == b'\n').collect()
    }

    fn first_token(l: &[u8]) -> String {
        String::from_utf8_lossy(l)
            .split_whitespace()
            .next()
            .unwrap_or("")
            .to_string()
    }

    const RICH: &str = "# header comment\nmtllib nowhere.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n\
vt 0.5 0.5\nvt 0.25 0.75\nvn 0 0 1\no part1\ng left\nusemtl red\ns 1\nf 1/1/1 2/2/1 3/1/1 4/2/1\n\
# between\ng right\ns off\nf 2//1 5//1 3//1\nf -4/-1 -3/-2 -5/-1\nv 9 9 9\n";

    #[test]
    fn writer_streams_source_verbatim() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", RICH.as_bytes());
        let m = load(&src).unwrap();
        let uv = uv_for(&m);
        let out = dir.path().join("out.obj");
        write_obj_with_uv(&m, &uv, &out).unwrap();
        let a = std::fs::read(&src).unwrap();
        let b = std::fs::read(&out).unwrap();
        let keep = |ls: Vec<&[u8]>| -> Vec<Vec<u8>> {
            ls.into_iter()
                .filter(|l| !matches!(first_token(l).as_str(), "f" | "vt"))
                .map(|l| l.to_vec())
                .collect()
        };
        assert_eq!(keep(lines_of(&a)), keep(lines_of(&b)));
        let text = String::from_utf8(b.clone()).unwrap();
        let fl: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
        assert_eq!(
            fl,
            vec![
                "f 1/1/1 2/2/1 3/3/1 4/4/1",
                "f 2/2/1 5/5/1 3/3/1",
                "f -4/2 -3/3 -5/1"
            ]
        );
        // The new vt lines come right before the first f line.
        let ls: Vec<&str> = text.lines().collect();
        let first_f = ls.iter().position(|l| l.starts_with("f ")).unwrap();
        let vts: Vec<&str> = ls
            .iter()
            .copied()
            .filter(|l| l.starts_with("vt "))
            .collect();
        assert_eq!(vts.len(), m.num_vertices());
        assert_eq!(&ls[first_f - vts.len()..first_f], &vts[..]);
        assert_eq!(vts[1], format!("vt {} {}", uv[1][0], uv[1][1]));
        // Round trip through the loader.
        let m2 = load(&out).unwrap();
        assert_eq!(m2.positions, m.positions);
        assert_eq!(faces(&m2), faces(&m));
        assert_eq!(m2.triangles, m.triangles);
        assert_eq!(vts.len(), m2.num_vertices());
        // vt i+1 belongs to vertex i in every face.
        for l in &fl {
            for c in l.split_whitespace().skip(1) {
                let p: Vec<&str> = c.split('/').collect();
                let v: i64 = p[0].parse().unwrap();
                let t: usize = p[1].parse().unwrap();
                let g = resolve(v, 5).unwrap();
                assert_eq!(t, g + 1);
            }
        }
    }

    #[test]
    fn writer_keeps_crlf() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", RICH.replace('\n', "\r\n").as_bytes());
        let m = load(&src).unwrap();
        let out = dir.path().join("out.obj");
        write_obj_with_uv(&m, &uv_for(&m), &out).unwrap();
        let b = std::fs::read(&out).unwrap();
        let ls = lines_of(&b);
        assert!(
            ls.iter().all(|l| l.ends_with(b"\r\n")),
            "{}",
            String::from_utf8_lossy(&b)
        );
        assert_eq!(
            b.iter().filter(|&&c| c == b'\n').count(),
            b.windows(2).filter(|w| w == b"\r\n").count()
        );
        let m2 = load(&out).unwrap();
        assert_eq!(faces(&m2), faces(&m));
        assert_eq!(
            ls.iter().filter(|l| l.starts_with(b"vt ")).count(),
            m.num_vertices()
        );
    }

    #[test]
    fn writer_without_trailing_newline_and_without_faces() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3");
        let m = load(&src).unwrap();
        let out = dir.path().join("out.obj");
        write_obj_with_uv(&m, &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], &out).unwrap();
        assert_eq!(
            std::fs::read_to_string(&out).unwrap(),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3"
        );
    }

    #[test]
    fn writer_fresh_for_off_and_memory() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(
            &dir,
            "in.off",
            b"OFF\n5 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.1 1e-9\n4 0 1 2 3\n3 1 4 2\n",
        );
        let m = load(&src).unwrap();
        let uv = uv_for(&m);
        let out = dir.path().join("out.obj");
        write_obj_with_uv(&m, &uv, &out).unwrap();
        let text = std::fs::read_to_string(&out).unwrap();
        assert!(text.starts_with("# "));
        assert!(
            text.contains("\nf 1/1 2/2 3/3 4/4\nf 2/2 5/5 3/3\n"),
            "{text}"
        );
        let m2 = load(&out).unwrap();
        assert_eq!(m2.positions, m.positions);
        assert_eq!(faces(&m2), faces(&m));
        assert_eq!(
            text.lines().filter(|l| l.starts_with("vt ")).count(),
            m.num_vertices()
        );
        let vt: Vec<[f64; 2]> = text
            .lines()
            .filter_map(|l| l.strip_prefix("vt "))
            .map(|l| {
                let v: Vec<f64> = l.split(' ').map(|x| x.parse().unwrap()).collect();
                [v[0], v[1]]
            })
            .collect();
        assert_eq!(vt, uv);
        let mem = Mesh::from_polygons(m.positions.clone(), &faces(&m)).unwrap();
        let out2 = dir.path().join("mem.obj");
        write_obj_with_uv(&mem, &uv, &out2).unwrap();
        assert_eq!(std::fs::read_to_string(&out2).unwrap(), text);
    }

    #[test]
    fn uv_mesh_reads_back_written_uvs() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", RICH.as_bytes());
        let m = load(&src).unwrap();
        let uv = uv_for(&m);
        let out = dir.path().join("out.obj");
        write_obj_with_uv(&m, &uv, &out).unwrap();
        let back = load(&out).unwrap();
        let u = load_uv_mesh(&back).unwrap();
        assert_eq!(u.mesh.positions, m.positions);
        assert_eq!(faces(&u.mesh), faces(&m));
        assert_eq!(u.mesh.face_line, back.face_line);
        assert_eq!(u.xref, (0..m.num_vertices() as u32).collect::<Vec<_>>());
        // Vertex 5 is used by no face: (0, 0); the others get their UV back exactly.
        assert_eq!(&u.uv[..5], &uv[..5]);
        assert_eq!(u.uv[5], [0.0, 0.0]);
        // A corner without vt: an error naming the line; not an OBJ: an error.
        assert!(matches!(load_uv_mesh(&m), Err(Error::Invalid(s)) if s.contains(":19:")));
        assert!(
            load_uv_mesh(&Mesh::from_triangles(vec![[0.0; 3]; 3], vec![[0, 1, 2]]).unwrap())
                .is_err()
        );
    }

    #[test]
    fn uv_mesh_splits_seams() {
        let src = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 5 5\n\
f 1/1 2/2 3/3\nf 1/5 3/3 4/4\nf 4/4 1/5 3/3\n";
        let (_d, _p, r) = load_str("seam.obj", src);
        let m = r.unwrap();
        let u = load_uv_mesh(&m).unwrap();
        assert_eq!(
            faces(&u.mesh),
            vec![vec![0, 1, 2], vec![4, 2, 3], vec![3, 4, 2]]
        );
        assert_eq!(u.xref, vec![0, 1, 2, 3, 0]);
        assert_eq!(u.uv, vec![[0., 0.], [1., 0.], [1., 1.], [0., 1.], [5., 5.]]);
        assert_eq!(u.mesh.positions[4], [0.0, 0.0, 0.0]);
        assert_eq!(u.mesh.vertex_line[4], 1);
        assert_eq!(u.mesh.num_triangles(), 3);
    }

    fn dir_names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writer_errors_leave_existing_output() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", RICH.as_bytes());
        let out = write(&dir, "out.obj", b"old contents\n");
        let m = load(&src).unwrap();
        // Wrong UV count.
        let e = write_obj_with_uv(&m, &[[0.0, 0.0]], &out).unwrap_err();
        assert!(matches!(e, Error::Invalid(_)));
        assert_eq!(std::fs::read(&out).unwrap(), b"old contents\n");
        // The source changed on disk: faces differ.
        std::fs::write(&src, RICH.replace("f 2//1 5//1 3//1", "f 2//1 5//1 4//1")).unwrap();
        let e = write_obj_with_uv(&m, &uv_for(&m), &out).unwrap_err();
        assert!(e.to_string().contains("changed on disk"), "{e}");
        assert_eq!(std::fs::read(&out).unwrap(), b"old contents\n");
        // One face more.
        std::fs::write(&src, format!("{RICH}f 1 2 3\n")).unwrap();
        assert!(write_obj_with_uv(&m, &uv_for(&m), &out).is_err());
        // One vertex more.
        std::fs::write(&src, format!("{RICH}v 1 2 3\n")).unwrap();
        assert!(write_obj_with_uv(&m, &uv_for(&m), &out).is_err());
        assert_eq!(std::fs::read(&out).unwrap(), b"old contents\n");
        assert_eq!(dir_names(dir.path()), vec!["in.obj", "out.obj"]);
        // Restored: it works.
        std::fs::write(&src, RICH).unwrap();
        write_obj_with_uv(&m, &uv_for(&m), &out).unwrap();
        assert_eq!(load(&out).unwrap().num_faces(), 3);
        assert_eq!(dir_names(dir.path()), vec!["in.obj", "out.obj"]);
    }

    #[test]
    fn writer_refuses_to_overwrite_input() {
        let dir = tempfile::tempdir().unwrap();
        let src = write(&dir, "in.obj", RICH.as_bytes());
        let m = load(&src).unwrap();
        let uv = uv_for(&m);
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        for out in [src.clone(), sub.join("..").join("in.obj")] {
            let e = write_obj_with_uv(&m, &uv, &out).unwrap_err();
            assert!(
                matches!(&e, Error::Invalid(s) if s.contains("refusing to overwrite the input")),
                "{e}"
            );
        }
        #[cfg(unix)]
        {
            let link = dir.path().join("link.obj");
            std::fs::hard_link(&src, &link).unwrap();
            assert!(write_obj_with_uv(&m, &uv, &link).is_err());
            std::fs::remove_file(&link).unwrap();
        }
        assert_eq!(std::fs::read(&src).unwrap(), RICH.as_bytes());
        assert_eq!(dir_names(dir.path()), vec!["in.obj", "sub"]);
    }

    #[test]
    fn atomic_write_cleans_up_on_error() {
        let dir = tempfile::tempdir().unwrap();
        let out = write(&dir, "r.json", b"{}\n");
        let e = atomic_write(&out, |w| {
            w.write_all(&[b'x'; 100_000])
                .map_err(|e| Error::io("r.json", e))?;
            Err(Error::Invalid("boom".into()))
        })
        .unwrap_err();
        assert!(matches!(e, Error::Invalid(s) if s == "boom"));
        assert_eq!(std::fs::read(&out).unwrap(), b"{}\n");
        assert_eq!(dir_names(dir.path()), vec!["r.json"]);
        atomic_write(&out, |w| {
            w.write_all(b"new").map_err(|e| Error::io("r.json", e))
        })
        .unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"new");
        assert_eq!(dir_names(dir.path()), vec!["r.json"]);
        // A directory in the way: error, nothing left behind.
        std::fs::create_dir(dir.path().join("d")).unwrap();
        assert!(atomic_write(&dir.path().join("d"), |_| Ok(())).is_err());
        assert_eq!(dir_names(dir.path()), vec!["d", "r.json"]);
        // Missing directory: Io error.
        assert!(matches!(
            atomic_write(&dir.path().join("no/x.obj"), |_| Ok(())),
            Err(Error::Io { .. })
        ));
    }

    // --- shared corpus -----------------------------------------------------------------------

    /// (vertices referenced by faces, faces) per file, from MANIFEST.md.
    fn manifest(dir: &Path) -> HashMap<String, (usize, usize)> {
        let text = std::fs::read_to_string(dir.join("MANIFEST.md")).unwrap_or_default();
        let mut m = HashMap::new();
        for line in text.lines() {
            let cols: Vec<&str> = line.split('|').map(str::trim).collect();
            if cols.len() > 4
                && cols[1].ends_with(".obj")
                && let (Ok(v), Ok(f)) = (cols[3].parse(), cols[4].parse())
            {
                m.insert(cols[1].to_string(), (v, f));
            }
        }
        m
    }

    #[test]
    fn shared_meshes_load() {
        let dir = Path::new("/work/shared/meshes");
        if !dir.is_dir() {
            assert!(
                std::env::var("UNFOLD_REQUIRE_SHARED").as_deref() != Ok("1"),
                "{} is missing but UNFOLD_REQUIRE_SHARED=1",
                dir.display()
            );
            eprintln!("skipping: {} not found", dir.display());
            return;
        }
        let man = manifest(dir);
        assert!(man.len() > 40, "MANIFEST.md parse: {} rows", man.len());
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "obj"))
            .collect();
        files.sort();
        let mut loaded = 0;
        for p in &files {
            let t = Instant::now();
            let r = load(p);
            let dt = t.elapsed().as_secs_f64();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let m = match r {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("{name}: error {e}");
                    continue;
                }
            };
            loaded += 1;
            let bytes = std::fs::read(p).unwrap();
            let text = String::from_utf8_lossy(&bytes);
            let nv = count_v_lines(&text);
            let nf = obj_lines(&text)
                .filter(|(_, l)| l.split_whitespace().next() == Some("f"))
                .count();
            assert_eq!(m.num_vertices(), nv, "{name}");
            assert_eq!(m.num_faces(), nf, "{name}");
            let tri: usize = (0..m.num_faces()).map(|f| m.face(f).len() - 2).sum();
            assert_eq!(m.num_triangles(), tri, "{name}");
            assert_eq!(m.face_line.len(), nf, "{name}");
            assert_eq!(m.vertex_line.len(), nv, "{name}");
            assert!(m.face_line.iter().all(|&l| l > 0) && m.vertex_line.iter().all(|&l| l > 0));
            let referenced = m.referenced().iter().filter(|&&r| r).count();
            if let Some(&(mv, mf)) = man.get(&name) {
                assert_eq!(
                    (referenced, m.num_faces()),
                    (mv, mf),
                    "{name} vs MANIFEST.md"
                );
            }
            eprintln!(
                "{name}: {} v, {} f, {} tri, {:.3}s",
                nv,
                nf,
                m.num_triangles(),
                dt
            );
        }
        assert_eq!(loaded, files.len(), "every shared mesh should load");
        let cat = load(&dir.join("gc_cat_head.obj")).unwrap();
        assert_eq!((cat.num_vertices(), cat.num_faces()), (131, 248));
        let suz = load(&dir.join("c3d_suzanne.obj")).unwrap();
        assert_eq!(suz.num_faces(), 500);
        assert_eq!(suz.num_polygons_triangulated(), 468);
        let slice = load(&dir.join("gp_slice.obj")).unwrap();
        assert_eq!(
            slice.num_vertices() - slice.referenced().iter().filter(|&&r| r).count(),
            45
        );
    }

    #[test]
    fn shared_meshes_round_trip() {
        let dir = Path::new("/work/shared/meshes");
        if !dir.is_dir() {
            return;
        }
        let tmp = tempfile::tempdir().unwrap();
        for name in [
            "gc_cat_head.obj",
            "c3d_suzanne.obj",
            "bff_punctured_torus.obj",
            "bff_inverted_triangles.obj",
            "vkp_heptoroid.obj",
            "gp_slice.obj",
        ] {
            let src = dir.join(name);
            let m = load(&src).unwrap();
            let out = tmp.path().join(name);
            write_obj_with_uv(&m, &uv_for(&m), &out).unwrap();
            let m2 = load(&out).unwrap();
            assert_eq!(m2.positions, m.positions, "{name}");
            assert_eq!(faces(&m2), faces(&m), "{name}");
            let a = std::fs::read(&src).unwrap();
            let b = std::fs::read(&out).unwrap();
            let keep = |ls: Vec<&[u8]>| -> Vec<Vec<u8>> {
                ls.into_iter()
                    .filter(|l| !matches!(first_token(l).as_str(), "f" | "vt"))
                    .map(|l| l.to_vec())
                    .collect()
            };
            assert_eq!(keep(lines_of(&a)), keep(lines_of(&b)), "{name}");
            let nvt = lines_of(&b)
                .iter()
                .filter(|l| first_token(l) == "vt")
                .count();
            assert_eq!(nvt, m.num_vertices(), "{name}");
        }
    }
}
