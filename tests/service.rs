//! The hostile-input suite for services (ROBUSTNESS.md, "Running unfold as a service"): inputs
//! that try to read files outside their folder (traversal, absolute and `file:` URIs, symbolic
//! links, FIFOs, an OBJ `mtllib`), to exhaust memory (a 10 GB declared count, accessors shared
//! many times, thousands of morph targets), or to break the container, the JSON, the output
//! names or the summary CSV. Every case runs the `unfold` binary as a service would, with a
//! random canary written outside the input's folder: the canary must appear in no output,
//! report or message (raw, hex, or base64 at any alignment), each refused case exits non-zero
//! naming the offending reference, and nothing is written.

#![cfg(unix)]

use base64::Engine as _;
use std::ffi::OsStr;
use std::os::unix::ffi::OsStrExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

// --- the canary ------------------------------------------------------------------------------

/// A canary no test input holds: 24 random hex bytes from the clock, the pid and a counter.
fn canary() -> String {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let mut x = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
        ^ (u64::from(std::process::id()) << 32)
        ^ N.fetch_add(1, Ordering::Relaxed)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut s = String::from("CANARY-");
    for _ in 0..3 {
        // xorshift64*
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        s.push_str(&format!("{:016x}", x.wrapping_mul(0x2545_F491_4F6C_DD1D)));
    }
    s
}

/// Every spelling of `canary` that would betray a leak: raw, hex (either case) and base64
/// (standard and URL alphabets) at each of the three alignments a copy can start at.
fn spellings(canary: &str) -> Vec<Vec<u8>> {
    let b = canary.as_bytes();
    let mut out = vec![b.to_vec()];
    let hex: String = b.iter().map(|x| format!("{x:02x}")).collect();
    out.push(hex.clone().into_bytes());
    out.push(hex.to_uppercase().into_bytes());
    for off in 0..3 {
        let s = &b[off..];
        let s = &s[..s.len() / 3 * 3];
        out.push(
            base64::engine::general_purpose::STANDARD
                .encode(s)
                .into_bytes(),
        );
        out.push(
            base64::engine::general_purpose::URL_SAFE
                .encode(s)
                .into_bytes(),
        );
    }
    out
}

fn contains(hay: &[u8], needle: &[u8]) -> bool {
    hay.windows(needle.len()).any(|w| w == needle)
}

/// Fails if any spelling of `canary` is in `bytes`.
fn assert_clean(bytes: &[u8], canary: &str, what: &str) {
    for s in spellings(canary) {
        assert!(
            !contains(bytes, &s),
            "{what}: the canary leaked as {:?}",
            String::from_utf8_lossy(&s)
        );
    }
}

/// Every file under `dir` (recursively, links not followed) with its bytes.
fn files_under(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        let Ok(t) = e.file_type() else { continue };
        if t.is_dir() {
            out.extend(files_under(&p));
        } else if t.is_file() {
            out.push((p.clone(), std::fs::read(&p).unwrap_or_default()));
        }
    }
    out
}

// --- running the binary ----------------------------------------------------------------------

struct Run {
    code: Option<i32>,
    stdout: Vec<u8>,
    stderr: Vec<u8>,
    /// Peak resident set of the child, bytes (`wait4`'s `ru_maxrss`). Linux starts a child's
    /// count from its parent's resident set at the fork, so this is an upper bound.
    peak_rss: u64,
}

/// Runs `unfold ARGS` in `cwd`, reaping it with `wait4` for its own peak memory; fails on a
/// signal or after `limit` (a hang).
fn unfold(args: &[&OsStr], cwd: &Path, limit: Duration) -> Run {
    let logs = tempfile::tempdir().unwrap();
    let (out, err) = (logs.path().join("out"), logs.path().join("err"));
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_unfold"))
        .args(args)
        .current_dir(cwd)
        .stdin(std::process::Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let t0 = Instant::now();
    let mut status = 0;
    // SAFETY: plain data, zeroed is valid.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: our own child; `status` and `ru` outlive the call.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut ru) };
        if r == pid {
            break;
        }
        assert!(r == 0, "wait4 failed: {}", std::io::Error::last_os_error());
        if t0.elapsed() > limit {
            // SAFETY: signalling our own child.
            unsafe { libc::kill(pid, libc::SIGKILL) };
            panic!("unfold {args:?}: no exit within {limit:?} (hang?)");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::mem::forget(child);
    assert!(
        libc::WIFEXITED(status),
        "unfold {args:?}: killed by signal {}",
        libc::WTERMSIG(status)
    );
    Run {
        code: Some(libc::WEXITSTATUS(status)),
        stdout: std::fs::read(&out).unwrap_or_default(),
        stderr: std::fs::read(&err).unwrap_or_default(),
        peak_rss: ru.ru_maxrss as u64 * 1024,
    }
}

/// A service's layout: `root/secret` (the canary, outside), `root/in` (the upload),
/// `root/out` (where results go).
struct Site {
    root: tempfile::TempDir,
    canary: String,
}

impl Site {
    fn new() -> Site {
        let root = tempfile::tempdir().unwrap();
        let canary = canary();
        std::fs::create_dir_all(root.path().join("in/sub")).unwrap();
        std::fs::create_dir_all(root.path().join("out")).unwrap();
        // Raw canary, and a PNG and a mesh that carry it, outside the input folder.
        std::fs::write(root.path().join("secret"), canary.as_bytes()).unwrap();
        let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
        png.extend_from_slice(canary.as_bytes());
        std::fs::write(root.path().join("secret.png"), png).unwrap();
        std::fs::write(root.path().join("secret.mtl"), format!("newmtl {canary}\n")).unwrap();
        let c = &canary;
        std::fs::write(
            root.path().join("secret.obj"),
            format!("# {c}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        )
        .unwrap();
        Site { root, canary }
    }
    fn path(&self, rel: &str) -> PathBuf {
        self.root.path().join(rel)
    }
    fn input(&self) -> PathBuf {
        self.path("in")
    }
    fn out(&self) -> PathBuf {
        self.path("out")
    }
    fn put(&self, name: impl AsRef<OsStr>, bytes: &[u8]) -> PathBuf {
        let p = self.input().join(name.as_ref());
        std::fs::write(&p, bytes).unwrap();
        p
    }

    /// Runs `unfold param|atlas INPUT -o out/NAME --report out/NAME.json`, then checks that
    /// no output, report or message holds the canary; returns the run.
    fn run(&self, cmd: &str, input: &Path, out_name: &str, extra: &[&str]) -> Run {
        let out = self.out().join(out_name);
        let report = self.out().join(format!("{out_name}.json"));
        let mut args: Vec<&OsStr> = vec![OsStr::new(cmd), input.as_os_str()];
        args.extend([OsStr::new("-o"), out.as_os_str(), OsStr::new("--report")]);
        args.push(report.as_os_str());
        args.extend(extra.iter().map(OsStr::new));
        let r = unfold(&args, self.root.path(), Duration::from_secs(120));
        assert_clean(&r.stdout, &self.canary, "stdout");
        assert_clean(&r.stderr, &self.canary, "stderr");
        for (p, bytes) in files_under(&self.out()) {
            assert_clean(&bytes, &self.canary, &p.display().to_string());
        }
        r
    }

    /// [`Site::run`] of a case that must be refused: exit 1, a one-line message naming the
    /// input and `names`, and an empty output folder (no result, report or temporary file).
    fn refused(&self, input: &Path, names: &str, extra: &[&str]) -> String {
        let r = self.run("param", input, "result.glb", extra);
        let msg = String::from_utf8_lossy(&r.stderr).into_owned();
        assert_eq!(
            r.code,
            Some(1),
            "{}: expected exit 1, got {:?}: {msg}",
            input.display(),
            r.code
        );
        assert!(
            msg.contains(names),
            "{}: the message does not name {names:?}: {msg}",
            input.display()
        );
        assert_eq!(msg.trim_end().lines().count(), 1, "one line: {msg:?}");
        let left: Vec<_> = files_under(&self.out())
            .into_iter()
            .map(|(p, _)| p)
            .collect();
        assert!(left.is_empty(), "{}: wrote {left:?}", input.display());
        msg
    }
}

impl Site {
    /// A refused case (exit 1, `names` in the message, nothing written) whose child stayed
    /// under 100 MB resident.
    fn refused_small(&self, input: &Path, names: &str, extra: &[&str]) {
        let r = self.run("param", input, "result.obj", extra);
        let msg = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.code, Some(1), "{}: {msg}", input.display());
        assert!(msg.contains(names), "{}: {msg}", input.display());
        let rss = r.peak_rss;
        assert!(rss < 100 << 20, "{}: peak RSS {rss} bytes", input.display());
        assert!(files_under(&self.out()).is_empty());
    }
}

// --- glTF builders -----------------------------------------------------------------------------

/// A one-triangle glTF whose geometry is an embedded buffer, plus `extra` buffers (URI,
/// byteLength) and images (URI) that no mesh uses.
fn gltf_with(extra_buffers: &[(&str, u64)], images: &[&str]) -> Vec<u8> {
    let mut buf = Vec::new();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        buf.extend_from_slice(&x.to_le_bytes());
    }
    for i in [0u16, 1, 2, 0] {
        buf.extend_from_slice(&i.to_le_bytes());
    }
    let data = base64::engine::general_purpose::STANDARD.encode(&buf);
    let mut buffers = vec![serde_json::json!({
        "byteLength": buf.len(),
        "uri": format!("data:application/octet-stream;base64,{data}")
    })];
    for (uri, len) in extra_buffers {
        buffers.push(serde_json::json!({"byteLength": len, "uri": uri}));
    }
    let images: Vec<_> = images
        .iter()
        .map(|u| serde_json::json!({"uri": u}))
        .collect();
    let mut g = serde_json::json!({
        "asset": {"version": "2.0"},
        "buffers": buffers,
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 6}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"}
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}]
    });
    if !images.is_empty() {
        g["images"] = images.into();
    }
    serde_json::to_vec(&g).unwrap()
}

/// A glTF whose one external buffer `geom.bin` (written beside it) holds `n` VEC3 positions,
/// used as the POSITION of `prims` primitives each with its own accessor on the same view,
/// with `targets` morph targets each on the same accessor again. Written as text: a JSON tree
/// of this size would grow the test process, whose memory a child's `ru_maxrss` starts from.
fn amplifying(site: &Site, name: &str, n: usize, prims: usize, targets: usize) -> PathBuf {
    let len = n * 12;
    std::fs::write(site.input().join("geom.bin"), vec![0u8; len]).unwrap();
    let acc = format!(
        r#"{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":[0,0,0],"max":[0,0,0]}}"#
    );
    let accessors = vec![acc; prims.max(1)].join(",");
    let targets = vec![r#"{"POSITION":0}"#; targets].join(",");
    let primitives: Vec<String> = (0..prims)
        .map(|k| format!(r#"{{"attributes":{{"POSITION":{k}}},"targets":[{targets}]}}"#))
        .collect();
    let g = format!(
        r#"{{"asset":{{"version":"2.0"}},"buffers":[{{"byteLength":{len},"uri":"geom.bin"}}],"bufferViews":[{{"buffer":0,"byteLength":{len}}}],"accessors":[{accessors}],"meshes":[{{"primitives":[{}]}}]}}"#,
        primitives.join(",")
    );
    site.put(name, g.as_bytes())
}

// --- the cases ---------------------------------------------------------------------------------

#[test]
fn buffer_uris_that_leave_the_folder_are_refused_and_named() {
    let s = Site::new();
    let abs = s.path("secret");
    let abs = abs.to_str().unwrap();
    let deep = format!("../../../../../../..{abs}");
    let file_uri = format!("file://{abs}");
    let upper = format!("FILE://{abs}");
    std::os::unix::fs::symlink(s.path("secret"), s.input().join("link.bin")).unwrap();
    std::os::unix::fs::symlink(s.root.path(), s.input().join("up")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", s.input().join("zero.bin")).unwrap();
    std::os::unix::fs::symlink(s.path("secret"), s.input().join("sub/deeper.bin")).unwrap();
    let fifo = std::ffi::CString::new(s.input().join("pipe.bin").as_os_str().as_bytes()).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
    let cases: Vec<(&str, String)> = vec![
        ("parent", "../secret".into()),
        ("issue", deep),
        ("encoded", "..%2Fsecret".into()),
        ("encoded-dots", "%2e%2e/secret".into()),
        ("inside-then-out", "sub/../../secret".into()),
        ("absolute", abs.into()),
        ("file-uri", file_uri),
        ("file-upper", upper),
        ("link", "link.bin".into()),
        ("link-dir", "up/secret".into()),
        ("link-in-sub", "sub/deeper.bin".into()),
        ("device", "zero.bin".into()),
        ("fifo", "pipe.bin".into()),
        ("backslash", "..\\secret".into()),
    ];
    let len = s.canary.len() as u64;
    for (name, uri) in &cases {
        let p = s.put(format!("{name}.gltf"), &gltf_with(&[(uri, len)], &[]));
        let msg = s.refused(&p, "buffers[1]", &[]);
        // The message names the URI as written.
        let shown = format!("{uri:?}");
        assert!(msg.contains(&shown), "{name}: {msg}");
    }
    // The same files through --allow-outside-paths read the secret (the test can see a leak).
    let p = s.input().join("parent.gltf");
    let r = unfold(
        &[
            OsStr::new("param"),
            p.as_os_str(),
            OsStr::new("-o"),
            s.out().join("open.glb").as_os_str(),
            OsStr::new("--allow-outside-paths"),
        ],
        s.root.path(),
        Duration::from_secs(60),
    );
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let glb = std::fs::read(s.out().join("open.glb")).unwrap();
    assert!(
        contains(&glb, s.canary.as_bytes()),
        "the detector sees a real leak"
    );
}

#[test]
fn image_uris_that_leave_the_folder_are_refused_and_named() {
    let s = Site::new();
    std::os::unix::fs::symlink(s.path("secret.png"), s.input().join("tex.png")).unwrap();
    for (name, uri) in [("img-parent", "../secret.png"), ("img-link", "tex.png")] {
        let p = s.put(format!("{name}.gltf"), &gltf_with(&[], &[uri]));
        s.refused(&p, "images[0]", &[]);
    }
    // A missing or remote image is kept as a URI, not an error; a PNG inside is embedded.
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend_from_slice(b"inside");
    s.put("ok.png", &png);
    let p = s.put(
        "fine.gltf",
        &gltf_with(&[], &["missing.png", "https://example.com/t.png", "ok.png"]),
    );
    let r = s.run("param", &p, "fine.glb", &[]);
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    let glb = std::fs::read(s.out().join("fine.glb")).unwrap();
    assert!(contains(&glb, b"inside") && contains(&glb, b"missing.png"));
}

#[test]
fn uri_spellings_not_seen_before_never_reach_the_canary() {
    // Random walks through `..`, `.`, encoded dots and separators, a link to the parent and
    // the secret's name, some of which stay inside (then name a decoy): none may read it.
    let s = Site::new();
    std::os::unix::fs::symlink(s.root.path(), s.input().join("up")).unwrap();
    std::fs::write(s.input().join("sub/secret"), b"decoy-inside-000").unwrap();
    let parts = [
        "..", ".", "%2e%2e", "%2E%2E", ".%2e", "sub", "up", "", "in", "%2e",
    ];
    let seps = ["/", "%2F", "%2f", "//"];
    let names = ["secret", "%73ecret", "secre%74", "secret%00", "secret/."];
    let mut x: u64 = 0x1234_5678_9abc_def1;
    let mut next = |n: usize| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x % n as u64) as usize
    };
    let mut uris = Vec::new();
    for _ in 0..300 {
        let mut u = String::new();
        for _ in 0..1 + next(6) {
            u.push_str(parts[next(parts.len())]);
            u.push_str(seps[next(seps.len())]);
        }
        u.push_str(names[next(names.len())]);
        uris.push(u);
    }
    // Through the library: every spelling is an error or reads no canary.
    let mut refused = 0;
    for (k, uri) in uris.iter().enumerate() {
        let p = s.put(format!("r{k}.gltf"), &gltf_with(&[(uri, 16)], &[]));
        match unfold::mesh::io::load(&p) {
            Err(e) => {
                refused += 1;
                assert_clean(e.to_string().as_bytes(), &s.canary, uri);
            }
            Ok(m) => assert_eq!(m.num_faces(), 1, "{uri}"),
        }
    }
    assert!(refused > 200, "only {refused} of {} refused", uris.len());
    // And a sample through the binary, outputs and messages searched.
    for (k, _) in uris.iter().enumerate().step_by(25) {
        let p = s.input().join(format!("r{k}.gltf"));
        let r = s.run("param", &p, &format!("r{k}.glb"), &[]);
        assert!(r.code.is_some());
    }
}

#[test]
fn a_buffer_shorter_than_its_byte_length_is_an_error_not_a_short_read() {
    let s = Site::new();
    s.put("short.bin", b"abc");
    let p = s.put("short.gltf", &gltf_with(&[("short.bin", 100)], &[]));
    let msg = s.refused(&p, "buffers[1]", &[]);
    assert!(
        msg.contains("byteLength 100") && msg.contains("3 bytes"),
        "{msg}"
    );
    // Past the byteLength nothing is read: a longer file is cut to it.
    s.put("long.bin", &[7u8; 64]);
    let p = s.put("long.gltf", &gltf_with(&[("long.bin", 8)], &[]));
    let r = s.run("param", &p, "long.glb", &[]);
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn declared_sizes_are_refused_before_anything_is_allocated() {
    let s = Site::new();
    // A 10 GB count in every format that declares one, each in a tiny file.
    let mut g: serde_json::Value = serde_json::from_slice(&gltf_with(&[], &[])).unwrap();
    g["accessors"][0]["count"] = 900_000_000u64.into();
    let gltf = s.put("count.gltf", &serde_json::to_vec(&g).unwrap());
    let mut g2: serde_json::Value = serde_json::from_slice(&gltf_with(&[], &[])).unwrap();
    g2["buffers"][0]["byteLength"] = 10_000_000_000u64.into();
    let gltf_len = s.put("length.gltf", &serde_json::to_vec(&g2).unwrap());
    let mut ply = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 10000000000\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    ply.extend_from_slice(&[0u8; 36 + 13]);
    let ply = s.put("count.ply", &ply);
    let off = s.put(
        "count.off",
        b"OFF\n3 10000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    for (p, names) in [
        (&gltf, "over the limit"),
        (&gltf_len, "buffers[0]"),
        (&ply, "10000000000"),
        (&off, "10000000000"),
    ] {
        s.refused_small(p, names, &[]);
    }
}

#[test]
fn shared_accessors_and_morph_targets_are_refused_by_their_planned_memory() {
    let s = Site::new();
    // 20000 primitives on one 1.2 MB view: 24 GB read, 96 GB planned (and 666M faces).
    let shared = amplifying(&s, "shared.gltf", 100_000, 20_000, 0);
    s.refused_small(&shared, "over the limit", &["--max-memory", "4G"]);
    // 5000 morph targets on one 100k-vertex accessor: 6 GB of target data to split.
    let morph = amplifying(&s, "morph.gltf", 100_000, 1, 5_000);
    s.refused_small(&morph, "planned memory", &["--max-memory", "4G"]);
}

#[test]
fn broken_containers_and_json_are_typed_errors() {
    let s = Site::new();
    let json = gltf_with(&[], &[]);
    // A GLB whose JSON chunk claims more bytes than the file has.
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(12 + 8 + json.len() as u32).to_le_bytes());
    glb.extend_from_slice(&(json.len() as u32 + 1000).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&json);
    let past = s.put("past.glb", &glb);
    s.refused(&past, "past.glb", &[]);
    // JSON nested 100000 deep (serde_json stops at 128).
    let mut deep = b"{\"asset\":{\"version\":\"2.0\"},\"extras\":".to_vec();
    deep.extend(std::iter::repeat_n(b'[', 100_000));
    deep.extend(std::iter::repeat_n(b']', 100_000));
    deep.push(b'}');
    let deep = s.put("deep.gltf", &deep);
    s.refused(&deep, "deep.gltf", &[]);
    // A glTF whose buffer is itself.
    let me = s.put("me.gltf", &gltf_with(&[("me.gltf", 4)], &[]));
    let msg = s.refused(&me, "buffers[1]", &[]);
    assert!(msg.contains("the file itself"), "{msg}");
}

#[test]
fn an_obj_mtllib_outside_the_folder_is_refused() {
    let s = Site::new();
    let abs = s.path("secret.mtl");
    for (name, lib) in [
        ("up", "../secret.mtl".to_string()),
        ("abs", abs.display().to_string()),
    ] {
        let p = s.put(
            format!("{name}.obj"),
            format!("mtllib {lib}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").as_bytes(),
        );
        let r = s.run("param", &p, "result.obj", &[]);
        let msg = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.code, Some(1), "{msg}");
        assert!(
            msg.contains("line 1: mtllib") && msg.contains(&lib),
            "{msg}"
        );
        assert!(files_under(&s.out()).is_empty());
    }
    // A material beside the OBJ is fine, and copied as a name only.
    let p = s.put(
        "ok.obj",
        b"mtllib sub/m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let r = s.run("param", &p, "ok.obj", &[]);
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn control_characters_in_names_never_reach_a_message_raw() {
    let s = Site::new();
    let name = OsStr::from_bytes(b"evil\n\x1b[31mred\r\xff.gltf");
    let p = s.put(name, &gltf_with(&[("../secret", 8)], &[]));
    let r = s.run("param", &p, "result.glb", &[]);
    assert_eq!(r.code, Some(1));
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(msg.trim_end().lines().count(), 1, "{msg:?}");
    assert!(
        !msg.contains('\x1b') && !msg.trim_end().contains('\r'),
        "{msg:?}"
    );
    assert!(msg.contains("evil\\n\\u{1b}[31mred\\r"), "{msg:?}");
}

#[test]
fn limits_refuse_before_any_output_is_written() {
    let s = Site::new();
    let obj = s.put(
        "m.obj",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    );
    for (extra, names) in [
        (&["--max-faces", "1"][..], "--max-faces"),
        (&["--max-file-bytes", "10"][..], "--max-file-bytes"),
        (&["--max-memory", "1K"][..], "--max-memory"),
    ] {
        for cmd in ["param", "atlas"] {
            let r = s.run(cmd, &obj, "result.obj", extra);
            let msg = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.code, Some(1), "{cmd} {extra:?}: {msg}");
            assert!(msg.contains(names) && msg.contains("m.obj"), "{msg}");
            assert!(files_under(&s.out()).is_empty(), "{cmd} {extra:?}");
        }
    }
    // At the limits it runs.
    let r = s.run(
        "param",
        &obj,
        "ok.obj",
        &["--max-faces", "2", "--max-file-bytes", "1M"],
    );
    assert_eq!(r.code, Some(0), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn a_timeout_stops_a_single_command_and_leaves_nothing() {
    let Some(dir) = common_meshes() else { return };
    let s = Site::new();
    let mesh = dir.join("c3d_igea.obj");
    let t0 = Instant::now();
    let r = s.run("atlas", &mesh, "igea.obj", &["--timeout", "0.5"]);
    let msg = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.code, Some(124), "{msg}");
    assert!(
        msg.contains("stopped after 0.5 s (--timeout)") && msg.contains("c3d_igea.obj"),
        "{msg}"
    );
    assert!(t0.elapsed() < Duration::from_secs(30));
    assert!(
        files_under(&s.out()).is_empty(),
        "{:?}",
        files_under(&s.out())
            .iter()
            .map(|f| &f.0)
            .collect::<Vec<_>>()
    );
}

fn common_meshes() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes");
    if d.join("c3d_igea.obj").is_file() {
        return Some(d);
    }
    assert!(
        std::env::var_os("UNFOLD_REQUIRE_SHARED").is_none(),
        "../shared/meshes is missing and UNFOLD_REQUIRE_SHARED is set"
    );
    None
}

#[test]
fn batch_stays_in_its_folders_and_escapes_its_summary() {
    let s = Site::new();
    let tri = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    s.put("plain.obj", tri);
    s.put(OsStr::from_bytes(b"new\nline.obj"), tri);
    s.put(OsStr::from_bytes(b"bytes\xff.obj"), tri);
    s.put("=HYPERLINK(1).obj", tri);
    s.put("-2+3.obj", tri);
    std::os::unix::fs::symlink(s.path("secret.obj"), s.input().join("leak.obj")).unwrap();
    std::os::unix::fs::symlink("plain.obj", s.input().join("alias.obj")).unwrap();
    // A link planted in the output folder at an output's name is replaced, not written through.
    std::os::unix::fs::symlink(s.path("secret"), s.out().join("plain.obj")).unwrap();
    let (i, o) = (s.input(), s.out());
    let r = unfold(
        &[OsStr::new("batch"), i.as_os_str(), o.as_os_str()],
        s.root.path(),
        Duration::from_secs(120),
    );
    assert_eq!(
        r.code,
        Some(1),
        "the link out fails: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert_clean(&r.stderr, &s.canary, "batch stderr");
    assert_eq!(
        std::fs::read(s.path("secret")).unwrap(),
        s.canary.as_bytes()
    );
    let mut names: Vec<String> = std::fs::read_dir(s.out())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| !n.ends_with(".report.json"))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "-2+3.obj",
            "=HYPERLINK(1).obj",
            "alias.obj",
            "bytes_.obj",
            "new_line.obj",
            "plain.obj",
            "summary.csv",
            "summary.json"
        ]
    );
    assert!(
        std::fs::symlink_metadata(s.out().join("plain.obj"))
            .unwrap()
            .is_file()
    );
    for (p, bytes) in files_under(&s.out()) {
        assert_clean(&bytes, &s.canary, &p.display().to_string());
    }
    let csv = std::fs::read_to_string(s.out().join("summary.csv")).unwrap();
    assert!(
        csv.contains("leak.obj") && csv.contains("outside the input folder"),
        "{csv}"
    );
    for line in csv.lines().skip(1) {
        for cell in line.split(',') {
            let c = cell.trim_start_matches('"');
            assert!(
                !c.starts_with(['=', '+', '-', '@']),
                "formula cell {cell:?} in {line:?}"
            );
        }
    }
}

#[test]
fn temporary_files_never_follow_a_planted_link() {
    let s = Site::new();
    let victim = s.path("secret");
    let out = s.out().join("r.obj");
    // Links at every temporary name this process could pick next.
    let pid = std::process::id();
    for n in 0..2000 {
        let _ = std::os::unix::fs::symlink(&victim, s.out().join(format!(".r.obj.{pid}.{n}.tmp")));
    }
    let r = unfold::mesh::io::atomic_write(&out, |w| {
        use std::io::Write;
        w.write_all(b"result")
            .map_err(|e| unfold::Error::io(&out, e))
    });
    // Every name taken: a typed error; otherwise a fresh file. The victim is never written.
    match r {
        Ok(()) => assert_eq!(std::fs::read(&out).unwrap(), b"result"),
        Err(e) => assert!(matches!(e, unfold::Error::Io { .. }), "{e}"),
    }
    assert_eq!(std::fs::read(&victim).unwrap(), s.canary.as_bytes());
}
