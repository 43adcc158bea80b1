//! Hostile input through every reader: truncations, garbage, wild indices, absurd header counts,
//! NaN / Inf, empty files, and the category E meshes of `../shared/meshes` through the library
//! and the `unfold` binary. Each input gives a typed error naming the file, or a valid mesh;
//! never a panic, a hang or a huge allocation.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use unfold::mesh::validate::validate;
use unfold::mesh::{Format, Mesh, Topology, io};
use unfold::{Error, MeshErrorKind};

// --- the largest single allocation of this thread -------------------------------------------

struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(l.size())));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = LARGEST.try_with(|c| c.set(c.get().max(n)));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static ALLOC: Tracking = Tracking;

/// Runs `f` on its own thread; fails the test if it panics or runs past `limit` (a hang).
/// Returns `f`'s value and the largest single allocation it made.
fn guarded<T: Send + 'static>(
    what: &str,
    limit: Duration,
    f: impl FnOnce() -> T + Send + 'static,
) -> (T, usize) {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        LARGEST.with(|c| c.set(0));
        let r = f();
        let _ = tx.send((r, LARGEST.with(|c| c.get())));
    });
    match rx.recv_timeout(limit) {
        Ok(r) => r,
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
            panic!("{what}: no answer within {limit:?} (hang?)")
        }
        Err(_) => panic!("{what}: panicked"),
    }
}

/// Checks a reader's answer: a typed error naming `path`, or a mesh whose faces index its
/// vertices and on which topology and validation run.
fn check(r: Result<Mesh, Error>, path: &Path, what: &str) {
    let name = path.display().to_string();
    match r {
        Ok(m) => {
            let nv = m.num_vertices();
            assert!(
                m.face_vertices.iter().all(|&v| (v as usize) < nv),
                "{what}: index out of range in a loaded mesh"
            );
            assert_eq!(m.face_line.len(), m.num_faces(), "{what}");
            assert_eq!(m.vertex_line.len(), nv, "{what}");
            let topo = Topology::new(&m);
            if let Err(e) = validate(&m, &topo) {
                assert!(matches!(e, Error::Mesh(_)), "{what}: {e}");
                assert!(e.to_string().contains(&name), "{what}: {e}");
            }
        }
        Err(e) => {
            match &e {
                Error::Parse { path: p, .. } => assert_eq!(p, path, "{what}"),
                Error::Mesh(m) => assert_eq!(m.path.as_deref(), Some(path), "{what}: {e}"),
                other => panic!("{what}: untyped reader error {other:?}"),
            }
            assert!(e.to_string().starts_with(&name), "{what}: {e}");
        }
    }
}

const OBJ: &str = "# t\nmtllib x.mtl\no a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\n\
vn 0 0 1\ng g1\nusemtl m\ns 1\nf 1/1/1 2/2/1 3/3/1\nf -4//1 -2//1 -1//1\nl 1 2\nf 2 3 4 1\n";
const OFF: &str = "OFF\n# c\n5 3 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0 0.5 0.5 0.5\n2 2 2\n3 0 1 2\n4 0 2 3 1 255 0 0\n3 1 4 2\n";
const PLY: &str = "ply\nformat ascii 1.0\ncomment c\nelement vertex 4\nproperty float x\nproperty float y\n\
property float z\nproperty uchar red\nelement face 2\nproperty list uchar int vertex_indices\n\
element edge 1\nproperty list uchar int junk\nend_header\n0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n3 0 1 2\n4 0 2 3 1\n2 5 6\n";

/// A binary PLY of two triangles (`big`: big endian), encoded here by hand.
fn binary_ply(big: bool, nv: u64, nf: u64) -> Vec<u8> {
    let e = if big { "big" } else { "little" };
    let mut b = format!(
        "ply\nformat binary_{e}_endian 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n\
property float z\nelement face {nf}\nproperty list uchar uint vertex_indices\nproperty ushort tag\nend_header\n"
    )
    .into_bytes();
    let put32 = |b: &mut Vec<u8>, x: u32| {
        b.extend(if big {
            x.to_be_bytes()
        } else {
            x.to_le_bytes()
        })
    };
    for p in [[0.0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
        for x in p {
            put32(&mut b, x.to_bits());
        }
    }
    for f in [[0u32, 1, 2], [0, 2, 3]] {
        b.push(3);
        for v in f {
            put32(&mut b, v);
        }
        b.extend([7, 0]);
    }
    b
}

fn format_of(ext: &str) -> Format {
    match ext {
        "obj" => Format::Obj,
        "off" => Format::Off,
        _ => Format::Ply,
    }
}

#[test]
fn every_prefix_is_an_error_or_a_mesh() {
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("obj", OBJ.as_bytes().to_vec()),
        ("off", OFF.as_bytes().to_vec()),
        ("ply", PLY.as_bytes().to_vec()),
        ("ply", binary_ply(false, 4, 2)),
        ("ply", binary_ply(true, 4, 2)),
    ];
    for (ext, full) in cases {
        // The whole file is a valid mesh: 2 or 3 faces.
        let path = PathBuf::from(format!("prefix.{ext}"));
        let m = io::parse_bytes(&full, format_of(ext), &path).unwrap();
        assert!(m.num_faces() >= 2, "{ext}");
        let ((), _) = guarded(ext, Duration::from_secs(60), move || {
            for n in 0..=full.len() {
                let r = io::parse_bytes(&full[..n], format_of(ext), &path);
                check(r, &path, &format!("{ext} prefix {n}"));
            }
        });
    }
    // Through a file and `io::load` too.
    let d = tempfile::tempdir().unwrap();
    let bin = binary_ply(false, 4, 2);
    for n in [0, 10, bin.len() / 2, bin.len() - 1] {
        let p = d.path().join("cut.ply");
        std::fs::write(&p, &bin[..n]).unwrap();
        check(io::load(&p), &p, &format!("load of prefix {n}"));
        assert!(io::load(&p).is_err(), "prefix {n}");
    }
}

/// xorshift64*: deterministic pseudo-random bytes.
fn garbage(seed: u64, len: usize) -> Vec<u8> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            s ^= s >> 12;
            s ^= s << 25;
            s ^= s >> 27;
            (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 56) as u8
        })
        .collect()
}

#[test]
fn garbage_bytes_are_errors_or_meshes() {
    let d = tempfile::tempdir().unwrap();
    let heads: [&[u8]; 6] = [
        b"",
        b"OFF\n3 1 0\n",
        b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n",
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n",
        b"ply\nformat binary_big_endian 1.0\nelement vertex 8\nproperty double x\nproperty double y\nproperty double z\nelement face 3\nproperty list int short vertex_index\nend_header\n",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf ",
    ];
    for seed in 1..=12u64 {
        for ext in ["obj", "off", "ply"] {
            for (h, head) in heads.iter().enumerate() {
                let len = (seed as usize * 97) % 3000;
                let mut bytes = head.to_vec();
                bytes.extend(garbage(seed * 31 + h as u64, len));
                let path = PathBuf::from(format!("garbage{seed}_{h}.{ext}"));
                let what = format!("{ext} seed {seed} head {h}");
                let ((), _) = guarded(&what.clone(), Duration::from_secs(20), move || {
                    check(io::parse_bytes(&bytes, format_of(ext), &path), &path, &what);
                });
            }
            // One through a file and `io::load`.
            let p = d.path().join(format!("g{seed}.{ext}"));
            std::fs::write(&p, garbage(seed, 512)).unwrap();
            check(io::load(&p), &p, &format!("load {ext} seed {seed}"));
        }
    }
}

fn mesh_err(r: Result<Mesh, Error>) -> unfold::MeshError {
    match r {
        Err(Error::Mesh(m)) => m,
        other => panic!("expected a mesh error, got {other:?}"),
    }
}

fn parse(text: &str, ext: &str) -> Result<Mesh, Error> {
    io::parse_bytes(
        text.as_bytes(),
        format_of(ext),
        Path::new(&format!("t.{ext}")),
    )
}

#[test]
fn indices_out_of_range_are_typed_with_their_line() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    for (face, index) in [
        ("f 1 2 4", 4),
        ("f 1 2 -4", -4),
        ("f -1 -2 -9", -9),
        ("f 1 2 99999999999", 99999999999),
    ] {
        let e = mesh_err(parse(&format!("{tri}{face}\n"), "obj"));
        assert_eq!(e.line, Some(4), "{face}");
        assert_eq!(e.face, Some(0), "{face}");
        assert!(
            matches!(e.kind, MeshErrorKind::IndexOutOfRange { index: i, count: 3 } if i == index),
            "{face}: {e}"
        );
        assert_eq!(e.path.as_deref(), Some(Path::new("t.obj")));
    }
    // A relative index that resolves before the first vertex of the file.
    let e = mesh_err(parse("v 0 0 0\nf -1 -1 -2\nv 1 0 0\n", "obj"));
    assert!(matches!(
        e.kind,
        MeshErrorKind::IndexOutOfRange {
            index: -2,
            count: 1
        }
    ));
    // Index 0 (OBJ is 1-based): typed.
    assert!(parse(&format!("{tri}f 0 1 2\n"), "obj").is_err());
    for (face, index) in [("3 0 1 3", 3), ("3 0 -1 2", -1)] {
        let e = mesh_err(parse(
            &format!("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n{face}\n"),
            "off",
        ));
        assert_eq!((e.line, e.face), (Some(6), Some(0)), "{face}");
        assert!(
            matches!(e.kind, MeshErrorKind::IndexOutOfRange { index: i, count: 3 } if i == index)
        );
    }
    let head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
    for (face, index) in [
        ("3 0 1 3", 3),
        ("3 0 -1 2", -1),
        ("3 0 1 2147483647", 2147483647),
    ] {
        let e = mesh_err(parse(&format!("{head}{face}\n"), "ply"));
        assert_eq!((e.line, e.face), (Some(13), Some(0)), "{face}");
        assert!(
            matches!(e.kind, MeshErrorKind::IndexOutOfRange { index: i, count: 3 } if i == index)
        );
    }
    // Binary PLY, uint index 2^32 - 1: the face is named.
    let mut b = binary_ply(false, 4, 2);
    let n = b.len();
    b[n - 6..n - 2].copy_from_slice(&u32::MAX.to_le_bytes());
    let e = mesh_err(io::parse_bytes(&b, Format::Ply, Path::new("b.ply")));
    assert_eq!(e.face, Some(1));
    assert!(matches!(
        e.kind,
        MeshErrorKind::IndexOutOfRange {
            index: 4294967295,
            count: 4
        }
    ));
    // Too few corners.
    for (text, ext) in [
        (format!("{tri}f 1 2\n"), "obj"),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n".to_string(),
            "off",
        ),
        (format!("{head}2 0 1\n"), "ply"),
    ] {
        let e = mesh_err(parse(&text, ext));
        assert_eq!(e.kind, MeshErrorKind::TooFewCorners { corners: 2 }, "{ext}");
        assert!(e.line.is_some(), "{ext}");
    }
}

#[test]
fn absurd_header_counts_fail_fast_without_allocating() {
    const BIG: usize = 64 << 20;
    let t40 = 1u64 << 40;
    let v3 = "0 0 0\n1 0 0\n0 1 0\n";
    let cases: Vec<(String, Vec<u8>)> = vec![
        (
            "off".into(),
            format!("OFF\n{t40} 1 0\n{v3}3 0 1 2\n").into_bytes(),
        ),
        (
            "off".into(),
            format!("OFF\n3 {t40} 0\n{v3}3 0 1 2\n").into_bytes(),
        ),
        ("ply".into(), binary_ply(false, t40, 2)),
        ("ply".into(), binary_ply(true, 4, t40)),
        ("ply".into(), binary_ply(false, u64::MAX, u64::MAX)),
        (
            "ply".into(),
            PLY.replace("element vertex 4", &format!("element vertex {t40}"))
                .into_bytes(),
        ),
        (
            "ply".into(),
            PLY.replace("element face 2", &format!("element face {t40}"))
                .into_bytes(),
        ),
        (
            "ply".into(),
            PLY.replace("element edge 1", &format!("element edge {t40}"))
                .into_bytes(),
        ),
        // A face list that claims 255 corners in the last byte.
        ("ply".into(), {
            let mut b = binary_ply(false, 4, 3);
            b.extend([255]);
            b
        }),
    ];
    for (i, (ext, bytes)) in cases.into_iter().enumerate() {
        let path = PathBuf::from(format!("absurd{i}.{ext}"));
        let p2 = path.clone();
        let t = Instant::now();
        let (r, largest) = guarded(&format!("case {i}"), Duration::from_secs(10), move || {
            io::parse_bytes(&bytes, format_of(&ext), &p2)
        });
        let dt = t.elapsed();
        let msg = match &r {
            Err(e) => e.to_string(),
            Ok(_) => panic!("case {i}: absurd counts accepted"),
        };
        check(r, &path, &format!("case {i}"));
        assert!(largest < BIG, "case {i}: allocated {largest} bytes at once");
        eprintln!("case {i}: {dt:?}, largest allocation {largest} B: {msg}");
    }
    // An element with no properties takes no bytes: a huge count is skipped, not looped over.
    let p = PLY.replace(
        "element edge 1\nproperty list uchar int junk\n",
        &format!("element nothing {t40}\nelement edge 1\nproperty list uchar int junk\n"),
    );
    let (r, largest) = guarded("empty element", Duration::from_secs(10), move || {
        io::parse_bytes(p.as_bytes(), Format::Ply, Path::new("e.ply"))
    });
    assert_eq!(r.unwrap().num_faces(), 2);
    assert!(largest < BIG);
    // The binary: the error names the file and the exit code is 1.
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("huge.ply");
    std::fs::write(&f, binary_ply(false, 4, t40)).unwrap();
    let o = run_unfold(&["info"], &f, Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("huge.ply") && err.contains("room for at most"),
        "{err}"
    );
}

#[test]
fn nan_and_inf_coordinates_are_named_by_validation() {
    let cases = [
        ("obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2),
        ("off", "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", 4),
        (
            "ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 -inf\n0 1 0\n3 0 1 2\n",
            11,
        ),
    ];
    for (ext, text, line) in cases {
        let m = parse(text, ext).unwrap();
        let e = validate(&m, &Topology::new(&m)).unwrap_err();
        match e {
            Error::Mesh(e) => {
                assert_eq!(e.kind, MeshErrorKind::NonFiniteCoordinate, "{ext}");
                assert_eq!((e.vertex, e.line), (Some(1), Some(line)), "{ext}");
            }
            other => panic!("{ext}: {other}"),
        }
    }
    // Binary PLY: a NaN float, named by vertex.
    let mut b = binary_ply(false, 4, 2);
    let at = b.len() - 2 * 15 - 4 * 12 + 2 * 12 + 4;
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let m = io::parse_bytes(&b, Format::Ply, Path::new("n.ply")).unwrap();
    assert!(m.positions[2][1].is_nan());
    let e = validate(&m, &Topology::new(&m)).unwrap_err();
    assert!(
        matches!(&e, Error::Mesh(m) if m.kind == MeshErrorKind::NonFiniteCoordinate && m.vertex == Some(2)),
        "{e}"
    );
}

#[test]
fn empty_files_and_meshes_without_faces() {
    let d = tempfile::tempdir().unwrap();
    for ext in ["obj", "off", "ply", "OBJ", "Ply"] {
        for text in ["", "\n", "   \r\n\n"] {
            let p = d.path().join(format!("empty.{ext}"));
            std::fs::write(&p, text).unwrap();
            let r = io::load(&p);
            check(r, &p, ext);
            // Either the reader or validation says so: never a mesh that passes.
            if let Ok(m) = io::load(&p) {
                let e = validate(&m, &Topology::new(&m)).unwrap_err();
                assert!(
                    matches!(&e, Error::Mesh(m) if m.kind == MeshErrorKind::NoFaces),
                    "{e}"
                );
            }
        }
    }
    for (ext, text) in [
        ("obj", "v 0 0 0\n"),
        ("off", "OFF\n1 0 0\n0 0 0\n"),
        (
            "ply",
            "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n",
        ),
    ] {
        let m = parse(text, ext).unwrap();
        let e = validate(&m, &Topology::new(&m)).unwrap_err();
        assert!(
            matches!(&e, Error::Mesh(m) if m.kind == MeshErrorKind::NoFaces),
            "{ext}: {e}"
        );
    }
    // Unknown extension: typed, listing the supported ones.
    let p = d.path().join("x.stl");
    std::fs::write(&p, "solid").unwrap();
    assert!(matches!(io::load(&p), Err(Error::Invalid(s)) if s.contains(".ply")));
}

/// Known defects outside the readers (see ROBUSTNESS.md), reported rather than fixed here:
/// they are tolerated, every other problem fails the test.
const KNOWN: &[&str] = &[];

/// Fails on any problem not in `KNOWN`; notes known ones that did not occur (fixed?).
fn judge(problems: Vec<String>) {
    for p in &problems {
        eprintln!("problem: {p}");
    }
    let new: Vec<&String> = problems
        .iter()
        .filter(|p| !KNOWN.contains(&p.as_str()))
        .collect();
    assert!(new.is_empty(), "new problems: {new:#?}");
}

/// Runs `unfold <args> <input> <rest>` with a time limit.
fn run_unfold(args: &[&str], input: &Path, limit: Duration) -> std::process::Output {
    run_unfold_with(args, input, &[], limit)
}

fn run_unfold_with(
    args: &[&str],
    input: &Path,
    rest: &[&std::ffi::OsStr],
    limit: Duration,
) -> std::process::Output {
    let t = Instant::now();
    let o = assert_cmd::Command::cargo_bin("unfold")
        .unwrap()
        .args(args)
        .arg(input)
        .args(rest)
        .timeout(limit)
        .output()
        .unwrap();
    assert!(
        o.status.code().is_some(),
        "unfold {args:?} {}: killed by a signal after {:?} (crash, or the {limit:?} limit: a hang)\n{}",
        input.display(),
        t.elapsed(),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn hostile_files_on_the_command_line() {
    let d = tempfile::tempdir().unwrap();
    let bin = binary_ply(true, 4, 2);
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("cut.ply", bin[..bin.len() - 3].to_vec()),
        ("garbage.ply", garbage(7, 800)),
        ("garbage.obj", garbage(8, 800)),
        ("garbage.off", garbage(9, 800)),
        (
            "nan.off",
            b"OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n".to_vec(),
        ),
        ("empty.ply", Vec::new()),
    ];
    let mut problems = Vec::new();
    for (name, bytes) in files {
        let p = d.path().join(name);
        std::fs::write(&p, bytes).unwrap();
        for cmd in ["param", "atlas"] {
            let out = d.path().join(format!("out-{name}.obj"));
            let o = run_unfold_with(
                &[cmd, "--quiet"],
                &p,
                &["-o".as_ref(), out.as_os_str()],
                Duration::from_secs(60),
            );
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{cmd} {name}: {err}");
            if !err.contains(name) {
                problems.push(format!("{cmd} {name}: error does not name the file"));
            }
            assert!(!out.exists(), "{cmd} {name}");
        }
    }
    judge(problems);
    // A valid binary PLY goes through `param` to a PLY output with UVs.
    let p = d.path().join("ok.ply");
    std::fs::write(&p, binary_ply(false, 4, 2)).unwrap();
    let out = d.path().join("ok-uv.ply");
    let o = run_unfold_with(
        &["param", "--quiet", "--backend", "cpu"],
        &p,
        &["-o".as_ref(), out.as_os_str()],
        Duration::from_secs(60),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let back = unfold::mesh::ply::parse_ply_with_uv(&std::fs::read(&out).unwrap(), &out).unwrap();
    assert_eq!(back.mesh.num_faces(), 2);
    assert_eq!(back.uv.map(|u| u.len()), Some(4));
}

#[test]
fn category_e_meshes_give_errors_or_results() {
    let Some(dir) = common::shared_meshes() else {
        return;
    };
    let rows = common::category(&dir, 'E');
    assert!(rows.len() >= 10, "{} category E rows", rows.len());
    let d = tempfile::tempdir().unwrap();
    let mut problems = Vec::new();
    for row in rows {
        let path = dir.join(&row.file);
        let p2 = path.clone();
        let ((), _) = guarded(&row.file, Duration::from_secs(120), move || {
            check(io::load(&p2), &p2, "load");
        });
        let out = d.path().join(format!("atlas-{}", row.file));
        let rep = d.path().join(format!("atlas-{}.json", row.file));
        let o = run_unfold_with(
            &["atlas", "--quiet", "--resolution", "256"],
            &path,
            &[
                "-o".as_ref(),
                out.as_os_str(),
                "--report".as_ref(),
                rep.as_os_str(),
            ],
            Duration::from_secs(300),
        );
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        match o.status.code() {
            Some(0) => {
                assert!(out.is_file(), "{}", row.file);
                let r: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&rep).unwrap()).unwrap();
                for key in ["flipped", "overlaps"] {
                    if r["quality"][key] != 0 {
                        problems.push(format!("atlas {}: {} {key}", row.file, r["quality"][key]));
                    }
                }
            }
            Some(1 | 2) => {
                if !err.contains(&row.file) {
                    problems.push(format!("atlas {}: error does not name the file", row.file));
                }
                assert!(!out.exists(), "{}", row.file);
            }
            c => panic!("atlas {}: exit {c:?}: {err}", row.file),
        }
        eprintln!("atlas {}: {:?} {}", row.file, o.status.code(), err.trim());
        let out = d.path().join(format!("param-{}", row.file));
        let o = run_unfold_with(
            &[
                "param",
                "--quiet",
                "--backend",
                "cpu",
                "--cut",
                "auto",
                "--iterations",
                "5",
            ],
            &path,
            &["-o".as_ref(), out.as_os_str()],
            Duration::from_secs(300),
        );
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        match o.status.code() {
            Some(0) => assert!(out.is_file(), "{}", row.file),
            Some(1 | 2) => {
                if !err.contains(&row.file) {
                    problems.push(format!("param {}: error does not name the file", row.file));
                }
                assert!(!out.exists(), "{}", row.file);
            }
            c => panic!("param {}: exit {c:?}: {err}", row.file),
        }
        eprintln!("param {}: {:?} {}", row.file, o.status.code(), err.trim());
    }
    judge(problems);
}
