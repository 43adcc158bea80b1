//! Confined reads: a file an input refers to (a glTF buffer or image URI) is opened through a
//! handle on the input's own folder that cannot leave it, and the options a mesh is loaded with
//! ([`LoadOptions`]: confinement and [`Limits`]).
//!
//! Imports `crate::error` and `crate::limits` only.
//!
//! On Linux the open is `openat2(folder, name, RESOLVE_BENEATH | RESOLVE_NO_MAGICLINKS)`
//! (Linux 5.6): the kernel resolves the whole name, symbolic links included, and fails with
//! `EXDEV` if any step leaves the folder, so no check-then-open race is left. Where `openat2` is
//! missing or filtered (old kernels, some sandboxes) and on other Unixes, the name is walked one
//! component at a time with `openat(…, O_NOFOLLOW)`, and symbolic links are refused. Each open
//! is `O_NONBLOCK | O_NOCTTY`, so a FIFO cannot block; what was opened must be a regular file.
//! Elsewhere (Windows) the name is checked lexically and the canonical path compared, which a
//! swapped link can race.

use crate::error::{Error, Result};
use crate::limits::Limits;
use std::fs::File;
use std::path::{Path, PathBuf};

/// How a mesh file is read: whether the files it refers to may lie outside its folder, and the
/// resource limits. The mesh keeps them (`Mesh::load`), so reading its UVs back or writing it
/// re-reads the source the same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadOptions {
    /// Follow `..`, and symbolic links out of the folder (`--allow-outside-paths`); absolute
    /// paths, `file:` URIs and non-regular files are refused even so.
    pub allow_outside_paths: bool,
    /// [`Limits::system`] by default.
    pub limits: Limits,
}

/// A refused reference (an [`Error::Confined`]).
pub fn refusal(input: &Path, what: &str, reference: &str, reason: impl Into<String>) -> Error {
    Error::Confined {
        path: input.to_path_buf(),
        what: what.to_string(),
        reference: reference.to_string(),
        reason: reason.into(),
    }
}

/// The folder an input file lives in, to open what it refers to.
pub struct Folder {
    input: PathBuf,
    dir: PathBuf,
    #[cfg(unix)]
    fd: std::os::fd::OwnedFd,
    /// (device, inode) of the input, to refuse a reference to itself.
    #[cfg(unix)]
    input_id: Option<(u64, u64)>,
}

/// Lexically normalised relative components of `rel` (`.` and empty ones dropped, `..` taken
/// back), or `None` when a `..` would climb above the folder.
fn normalise(rel: &str) -> Option<Vec<&str>> {
    let mut parts: Vec<&str> = Vec::new();
    for c in rel.split('/') {
        match c {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            c => parts.push(c),
        }
    }
    Some(parts)
}

/// Whether `rel` is absolute in any convention a glTF might carry (`/x`, `\x`, `C:…`, `//host`).
pub fn is_absolute(rel: &str) -> bool {
    let b = rel.as_bytes();
    Path::new(rel).has_root()
        || rel.starts_with(['/', '\\'])
        || (b.len() >= 2 && b[0].is_ascii_alphabetic() && b[1] == b':')
}

/// Why the relative name `rel` may not be used, judged on its text alone: empty, a NUL byte,
/// absolute, or (unless `allow_outside`) a `..` that climbs above the folder.
pub fn lexical_refusal(rel: &str, allow_outside: bool) -> Option<&'static str> {
    if rel.is_empty() {
        Some("is empty")
    } else if rel.contains('\0') {
        Some("holds a NUL byte")
    } else if is_absolute(rel) {
        Some("is an absolute path (only names relative to the file's folder are read)")
    } else if !allow_outside && normalise(rel).is_none() {
        Some("leaves the file's folder through `..` (allow with --allow-outside-paths)")
    } else {
        None
    }
}

impl Folder {
    /// Opens the folder of `input` (its parent, or `.`).
    pub fn of(input: &Path) -> Result<Folder> {
        let dir = match input.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
            let f = std::fs::OpenOptions::new()
                .read(true)
                .custom_flags(libc::O_DIRECTORY | libc::O_CLOEXEC)
                .open(&dir)
                .map_err(|e| Error::io(&dir, e))?;
            let input_id = std::fs::metadata(input).ok().map(|m| (m.dev(), m.ino()));
            Ok(Folder {
                input: input.to_path_buf(),
                dir,
                fd: f.into(),
                input_id,
            })
        }
        #[cfg(not(unix))]
        Ok(Folder {
            input: input.to_path_buf(),
            dir,
        })
    }

    /// Opens `rel` (a decoded relative name; `what` and `reference` name it in errors) for
    /// reading: beneath the folder unless `allow_outside`, and a regular file that is not the
    /// input itself in any case.
    pub fn open(
        &self,
        rel: &str,
        what: &str,
        reference: &str,
        allow_outside: bool,
    ) -> Result<File> {
        let refuse = |reason: String| refusal(&self.input, what, reference, reason);
        if let Some(reason) = lexical_refusal(rel, allow_outside) {
            return Err(refuse(reason.into()));
        }
        let file = if allow_outside {
            let p = self.dir.join(rel);
            open_nonblocking(&p).map_err(|e| refuse(cannot(&e)))?
        } else {
            let parts = normalise(rel).unwrap_or_default();
            if parts.is_empty() {
                return Err(refuse("names the folder itself, not a file".into()));
            }
            self.open_beneath(rel, &parts).map_err(refuse)?
        };
        let meta = file.metadata().map_err(|e| refuse(cannot(&e)))?;
        if !meta.is_file() {
            return Err(refuse(
                "is not a regular file (a folder, device, FIFO or socket)".into(),
            ));
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            if self.input_id == Some((meta.dev(), meta.ino())) {
                return Err(refuse("is the file itself".into()));
            }
        }
        Ok(file)
    }

    /// Opens `rel` beneath the folder (see the module doc); the error is the refusal reason.
    #[cfg(target_os = "linux")]
    fn open_beneath(&self, rel: &str, parts: &[&str]) -> std::result::Result<File, String> {
        match openat2_beneath(&self.fd, rel) {
            Ok(f) => Ok(f),
            Err(e) => match e.raw_os_error() {
                Some(libc::EXDEV) => Err(
                    "leads outside the file's folder through a symbolic link (allow with --allow-outside-paths)"
                        .into(),
                ),
                Some(libc::ELOOP) => Err("has too many symbolic links or a /proc magic link".into()),
                // No openat2 (kernel < 5.6) or a seccomp filter: walk without following links.
                Some(libc::ENOSYS | libc::EPERM | libc::E2BIG | libc::EINVAL) => {
                    walk_nofollow(&self.fd, parts)
                }
                _ => Err(cannot(&e)),
            },
        }
    }

    #[cfg(all(unix, not(target_os = "linux")))]
    fn open_beneath(&self, _rel: &str, parts: &[&str]) -> std::result::Result<File, String> {
        walk_nofollow(&self.fd, parts)
    }

    #[cfg(not(unix))]
    fn open_beneath(&self, _rel: &str, parts: &[&str]) -> std::result::Result<File, String> {
        let p: PathBuf = parts.iter().fold(self.dir.clone(), |p, c| p.join(c));
        let root = self.dir.canonicalize().map_err(|e| cannot(&e))?;
        let real = p.canonicalize().map_err(|e| cannot(&e))?;
        if !real.starts_with(&root) {
            return Err(
                "leads outside the file's folder (allow with --allow-outside-paths)".into(),
            );
        }
        File::open(&real).map_err(|e| cannot(&e))
    }
}

/// The reason of a refusal for a file that is not there.
pub const MISSING: &str = "does not exist";

/// The refusal reason for an I/O error.
fn cannot(e: &std::io::Error) -> String {
    if e.kind() == std::io::ErrorKind::NotFound {
        MISSING.to_string()
    } else {
        format!("cannot be read: {e}")
    }
}

/// Opens `p` read-only without blocking on a FIFO or taking a terminal.
fn open_nonblocking(p: &Path) -> std::io::Result<File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC);
    }
    o.open(p)
}

#[cfg(unix)]
const READ_FLAGS: libc::c_int =
    libc::O_RDONLY | libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC;

#[cfg(unix)]
fn cstring(s: &str) -> std::io::Result<std::ffi::CString> {
    std::ffi::CString::new(s).map_err(|_| std::io::Error::from_raw_os_error(libc::EINVAL))
}

/// `openat2(dir, rel, O_RDONLY…, RESOLVE_BENEATH | RESOLVE_NO_MAGICLINKS)`.
#[cfg(target_os = "linux")]
fn openat2_beneath(dir: &std::os::fd::OwnedFd, rel: &str) -> std::io::Result<File> {
    use std::os::fd::{AsRawFd, FromRawFd};
    let name = cstring(rel)?;
    // SAFETY: `open_how` is plain data; zeroed is its documented default.
    let mut how: libc::open_how = unsafe { std::mem::zeroed() };
    how.flags = READ_FLAGS as u64;
    how.resolve = libc::RESOLVE_BENEATH | libc::RESOLVE_NO_MAGICLINKS;
    // SAFETY: valid fd, NUL-terminated name, `how` lives across the call with its true size.
    let fd = unsafe {
        libc::syscall(
            libc::SYS_openat2,
            dir.as_raw_fd(),
            name.as_ptr(),
            &how as *const libc::open_how,
            std::mem::size_of::<libc::open_how>(),
        )
    };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: the kernel returned a new descriptor that nothing else owns.
    Ok(unsafe { File::from_raw_fd(fd as libc::c_int) })
}

/// Opens `parts` one component at a time with `O_NOFOLLOW`: a symbolic link anywhere is
/// refused, so nothing outside the folder can be reached.
#[cfg(unix)]
fn walk_nofollow(dir: &std::os::fd::OwnedFd, parts: &[&str]) -> std::result::Result<File, String> {
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    let refused = |e: std::io::Error| match e.raw_os_error() {
        Some(libc::ELOOP) => {
            "passes through a symbolic link, which is not followed here (no openat2 on this system)"
                .to_string()
        }
        _ => cannot(&e),
    };
    let mut cur: Option<OwnedFd> = None;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let flags = if last {
            READ_FLAGS | libc::O_NOFOLLOW
        } else {
            libc::O_RDONLY | libc::O_DIRECTORY | libc::O_NOFOLLOW | libc::O_CLOEXEC
        };
        let name = cstring(part).map_err(refused)?;
        let at = cur.as_ref().map_or(dir.as_raw_fd(), |f| f.as_raw_fd());
        // SAFETY: valid directory fd and NUL-terminated name.
        let fd = unsafe { libc::openat(at, name.as_ptr(), flags) };
        if fd < 0 {
            return Err(refused(std::io::Error::last_os_error()));
        }
        // SAFETY: a new descriptor that nothing else owns.
        let owned = unsafe { OwnedFd::from_raw_fd(fd) };
        if last {
            return Ok(File::from(owned));
        }
        cur = Some(owned);
    }
    Err("names the folder itself, not a file".into())
}

/// Reads the input file `path`, refusing one over `limits.max_file_bytes` before reading it
/// (and one that grows past the limit while it is read).
pub fn read_input(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    use std::io::Read;
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    let len = f.metadata().map_err(|e| Error::io(path, e))?.len();
    limits.check_file_bytes(Some(path), "file size (bytes)", len)?;
    let mut out = Vec::with_capacity(len.min(1 << 30) as usize);
    let cap = limits.max_file_bytes.saturating_add(1);
    f.take(cap)
        .read_to_end(&mut out)
        .map_err(|e| Error::io(path, e))?;
    limits.check_file_bytes(Some(path), "file size (bytes)", out.len() as u64)?;
    Ok(out)
}

/// Reads at most `max` bytes of `f`; more is an error (`limits` names the option).
pub fn read_capped(
    f: File,
    max: u64,
    input: &Path,
    what: &str,
    limits: &Limits,
) -> Result<Vec<u8>> {
    use std::io::Read;
    let len = f.metadata().map(|m| m.len()).unwrap_or(0);
    limits.check_file_bytes(Some(input), &format!("{what} (bytes)"), len.min(max))?;
    let mut out = Vec::with_capacity(len.min(max).min(1 << 30) as usize);
    f.take(max)
        .read_to_end(&mut out)
        .map_err(|e| Error::io(input, e))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder() -> (tempfile::TempDir, PathBuf, Folder) {
        let root = tempfile::tempdir().unwrap();
        let inner = root.path().join("in");
        std::fs::create_dir_all(inner.join("sub")).unwrap();
        std::fs::write(inner.join("a.bin"), b"inside").unwrap();
        std::fs::write(inner.join("sub/b.bin"), b"below").unwrap();
        std::fs::write(root.path().join("secret"), b"outside").unwrap();
        let input = inner.join("m.gltf");
        std::fs::write(&input, b"{}").unwrap();
        let f = Folder::of(&input).unwrap();
        (root, inner, f)
    }

    fn read(f: &Folder, rel: &str, allow: bool) -> std::result::Result<Vec<u8>, String> {
        use std::io::Read;
        match f.open(rel, "buffers[0]", rel, allow) {
            Ok(mut h) => {
                let mut v = Vec::new();
                h.read_to_end(&mut v).unwrap();
                Ok(v)
            }
            Err(Error::Confined { reason, .. }) => Err(reason),
            Err(e) => panic!("{rel}: not a Confined error: {e}"),
        }
    }

    #[test]
    fn names_inside_are_read_and_names_leaving_are_refused() {
        let (_root, _inner, f) = folder();
        assert_eq!(read(&f, "a.bin", false).unwrap(), b"inside");
        assert_eq!(read(&f, "./sub/../sub//b.bin", false).unwrap(), b"below");
        for rel in [
            "../secret",
            "sub/../../secret",
            "/etc/hostname",
            "\\x",
            "C:x",
            "",
        ] {
            let e = read(&f, rel, false).unwrap_err();
            assert!(!e.is_empty(), "{rel}");
        }
        assert!(read(&f, "../secret", false).unwrap_err().contains("`..`"));
        assert!(
            read(&f, "m.gltf", false)
                .unwrap_err()
                .contains("the file itself")
        );
        assert!(read(&f, "sub", false).unwrap_err().contains("regular file"));
        assert_eq!(read(&f, "missing", false).unwrap_err(), MISSING);
        // The old behaviour on request; absolute paths stay refused.
        assert_eq!(read(&f, "../secret", true).unwrap(), b"outside");
        assert!(read(&f, "/etc/hostname", true).is_err());
    }

    #[cfg(unix)]
    #[test]
    fn symbolic_links_out_of_the_folder_are_refused_and_links_inside_are_followed() {
        let (root, inner, f) = folder();
        std::os::unix::fs::symlink(root.path().join("secret"), inner.join("out.bin")).unwrap();
        std::os::unix::fs::symlink(root.path(), inner.join("up")).unwrap();
        std::os::unix::fs::symlink("a.bin", inner.join("in.bin")).unwrap();
        for rel in ["out.bin", "up/secret", "up/in/a.bin"] {
            let e = read(&f, rel, false).unwrap_err();
            assert!(e.contains("symbolic link"), "{rel}: {e}");
        }
        // openat2 follows a link that stays inside; the fallback walk refuses every link.
        match read(&f, "in.bin", false) {
            Ok(b) => assert_eq!(b, b"inside"),
            Err(e) => assert!(e.contains("no openat2"), "{e}"),
        }
        assert_eq!(read(&f, "out.bin", true).unwrap(), b"outside");
        // The fallback walk on its own refuses a link inside too.
        let e = walk_nofollow(&f.fd, &["in.bin"]).unwrap_err();
        assert!(e.contains("symbolic link"), "{e}");
        assert!(walk_nofollow(&f.fd, &["sub", "b.bin"]).is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let (_root, inner, f) = folder();
        let p = std::ffi::CString::new(inner.join("pipe").to_str().unwrap()).unwrap();
        // SAFETY: a NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(p.as_ptr(), 0o600) }, 0);
        let e = read(&f, "pipe", false).unwrap_err();
        assert!(e.contains("regular file"), "{e}");
        let e = read(&f, "pipe", true).unwrap_err();
        assert!(e.contains("regular file"), "{e}");
    }
}
