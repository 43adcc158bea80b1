//! OFF (Geomview's Object File Format) reader: `OFF`, `COFF`, `NOFF`, `CNOFF` and `ST…OFF`,
//! ASCII, one vertex or face per line. OFF holds no UVs: it is read, never written.
//!
//! Imports only `common` and `confine` beside it, `crate::error` and `crate::mesh` types.

use super::common::{line_u32, locate, perr};
use super::confine::LoadOptions;
use crate::error::{MeshError, MeshErrorKind, Result};
use crate::mesh::{Format, Mesh};
use std::borrow::Cow;
use std::path::Path;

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
/// The face count of the header is checked against `opts.limits` before anything is allocated.
pub(crate) fn parse(bytes: &[u8], path: &Path, opts: &LoadOptions) -> Result<Mesh> {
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
    opts.limits.check_faces(Some(path), nf)?;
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
        load: *opts,
        face_material: Vec::new(),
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

#[cfg(test)]
mod tests {
    use crate::error::MeshErrorKind;
    use crate::mesh::Format;
    use crate::mesh::io::test_util::*;
    use std::time::Instant;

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
}
