//! OBJ writer: the source OBJ streamed with its UV set replaced, or a fresh OBJ.
//!
//! Imports only `obj::read` beside it, `io::common`, `io::atomic`, `crate::error` and
//! `crate::mesh` types.

use super::read::resolve;
use crate::error::{Error, MeshError, MeshErrorKind, Result};
use crate::mesh::io::atomic::atomic_write;
use crate::mesh::io::common::{check_uv_args, face_corners};
use crate::mesh::{Format, Mesh};
use std::fs::File;
use std::io::{BufRead, BufReader, Write};
use std::path::Path;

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
    use crate::mesh::io::test_util::*;
    use crate::mesh::io::{load, load_uv_mesh};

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
