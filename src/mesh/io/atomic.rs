//! Atomic output: [`atomic_write`] (temp file, fsync, rename), [`same_file`] and the JSON
//! report writer [`write_json`], shared by the format writers, the CLI and the batch.
//!
//! Temporary files are created with `O_CREAT | O_EXCL` (`create_new`), which never follows a
//! symbolic link planted at their name, and `rename` replaces a link at the destination rather
//! than writing through it. Every temporary file in progress is registered, so a process
//! that must end at once (`--timeout`) removes them with [`abandon_pending`].
//!
//! Imports nothing above `crate::error`.

use crate::error::{Error, Result};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Temporary files being written; renames happen while it is locked.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|p| p.into_inner())
}

/// Registers `tmp` as a file in progress ([`abandon_pending`] removes it).
pub fn register_pending(tmp: &Path) {
    pending().push(tmp.to_path_buf());
}

/// Renames the registered `tmp` over `dest` and forgets it, under the registry's lock, so
/// [`abandon_pending`] sees either the temporary file or the finished output.
pub fn commit_pending(tmp: &Path, dest: &Path) -> std::io::Result<()> {
    let mut p = pending();
    let r = std::fs::rename(tmp, dest);
    p.retain(|x| x != tmp);
    r
}

/// Forgets the registered `tmp` (removing it).
pub fn discard_pending(tmp: &Path) {
    let mut p = pending();
    let _ = std::fs::remove_file(tmp);
    p.retain(|x| x != tmp);
}

/// Removes every temporary file in progress and keeps the registry locked, so no write of
/// this process can finish afterwards; for a process about to exit.
pub fn abandon_pending() {
    let p = pending();
    for f in p.iter() {
        let _ = std::fs::remove_file(f);
    }
    std::mem::forget(p);
}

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
            Ok(file) => {
                register_pending(&tmp);
                break (tmp, file);
            }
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
        // The mode of a file being replaced carries over; a symbolic link there is not
        // followed for it (nor written through: the rename replaces the link).
        if let Ok(meta) = std::fs::symlink_metadata(path)
            && meta.is_file()
        {
            let _ = std::fs::set_permissions(&tmp, meta.permissions());
        }
        commit_pending(&tmp, path).map_err(|e| Error::io(path, e))
    })();
    match &result {
        Err(_) => discard_pending(&tmp),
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

/// Writes pretty JSON atomically, with a final newline.
pub fn write_json(path: &Path, v: &impl serde::Serialize) -> Result<()> {
    atomic_write(path, |w| {
        serde_json::to_writer_pretty(&mut *w, v).map_err(|e| Error::io(path, e.into()))?;
        use std::io::Write;
        writeln!(w).map_err(|e| Error::io(path, e))
    })
}
