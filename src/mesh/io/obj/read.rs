//! OBJ reader and UV read-back.
//!
//! OBJ is read through `tobj`; a fast line scan of the same text supplies what `tobj` does not
//! (file lines, global vertex indices, unreferenced vertices) and reports malformed lines with
//! their line number before `tobj` runs. `tobj` 4.0.5 does not join `\` continuation lines,
//! so the scan does not either: lines are numbered as in the file (`\n`-separated, a trailing
//! `\r` ignored).
//!
//! Imports only `io::common`, `io::confine`, `crate::error` and `crate::mesh` types.

use crate::error::{Error, MeshError, MeshErrorKind, Result};
use crate::mesh::io::common::{UvMesh, face_corners, line_u32, locate, perr};
use crate::mesh::io::confine::{LoadOptions, lexical_refusal, read_input, refusal};
use crate::mesh::{Format, Mesh};
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::Path;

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
    /// Material of every element: 0 before any `usemtl`, else the name's rank of first use + 1.
    material: Vec<u32>,
    /// Distinct `usemtl` names, in order of first use.
    materials: Vec<String>,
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
pub(super) fn obj_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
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
pub(super) fn resolve(idx: i64, count: usize) -> Option<usize> {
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
/// A `mtllib` is never read, but the writer copies it into the output: one that names a file
/// outside the OBJ's folder is refused unless `opts.allow_outside_paths`.
fn scan_obj(text: &str, path: &Path, opts: &LoadOptions) -> Result<ObjScan> {
    let mut s = ObjScan {
        offsets: vec![0],
        ..Default::default()
    };
    let (mut nvt, mut nvn, mut nfaces) = (0usize, 0usize, 0usize);
    let mut first_coloured: Option<bool> = None;
    let mut current = 0u32;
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
                s.material.push(current);
                nfaces += usize::from(is_face);
            }
            "mtllib" => {
                for name in words {
                    if let Some(why) = lexical_refusal(name, opts.allow_outside_paths) {
                        return Err(refusal(path, &format!("line {ln}: mtllib"), name, why));
                    }
                }
            }
            // tobj takes the name after the first space and rejects an empty one.
            "usemtl" if line.split_once(' ').map_or("", |x| x.1).trim().is_empty() => {
                return Err(perr(path, ln, "`usemtl` without a material name"));
            }
            "usemtl" => {
                let name = line.split_once(' ').map_or("", |x| x.1).trim();
                current = match s.materials.iter().position(|m| m == name) {
                    Some(i) => i as u32 + 1,
                    None => {
                        s.materials.push(name.to_string());
                        s.materials.len() as u32
                    }
                };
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
/// The `f` lines are counted against `opts.limits` before any face is stored.
pub(crate) fn parse(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<Mesh> {
    let text: Cow<str> = String::from_utf8_lossy(bytes);
    let text: &str = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let faces = obj_lines(text)
        .filter(|(_, l)| l.split_whitespace().next() == Some("f"))
        .count();
    opts.limits.check_faces(Some(path), faces as u64)?;
    let mut scan = scan_obj(text, path, opts)?;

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
        load: *opts,
        face_material: Vec::new(),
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
        if scan.materials.len() > 1 || (scan.materials.len() == 1 && scan.material.contains(&0)) {
            mesh.face_material
                .push(scan.material.get(s).copied().unwrap_or(0));
        }
        f += 1;
    }
    mesh.vertex_line = scan.vertex_line;
    Ok(mesh)
}

// ---------------------------------------------------------------------------------------------
// Reading UVs back
// ---------------------------------------------------------------------------------------------

/// Reads the UVs of `mesh` (loaded from the OBJ file `src`) from the `vt` indices of its faces'
/// corners.
///
/// Every corner must have a `vt` index; the file must still have the faces of `mesh`.
pub(crate) fn load_uv_mesh(mesh: &Mesh, src: &Path) -> Result<UvMesh> {
    let bytes = read_input(src, &mesh.load.limits)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::io::load;
    use crate::mesh::io::test_util::*;
    use std::path::PathBuf;
    use std::time::Instant;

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
}
