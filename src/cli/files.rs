//! What the CLI reads and writes: [`InputArgs`] (the limits, confinement and `--timeout` of
//! every command that reads a mesh) and [`write_output`] (the atomic, optionally in-place
//! write of a result).
//!
//! Imports `mesh::io`, `limits` and `error`; only `cli` imports it.

use std::path::Path;

use crate::error::{Error, Result};
use crate::mesh::{Format, Mesh, io};

/// What an input from a stranger may take and reach ([`crate::limits`],
/// [`crate::mesh::io::confine`]); every command that reads a mesh has these.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct InputArgs {
    /// Refuse a mesh with more faces than this, before its faces are read (default: the largest
    /// atlas the memory holds).
    #[arg(long, value_parser = parse_size, value_name = "N")]
    pub max_faces: Option<u64>,
    /// Refuse a file larger than this: the input and every file it refers to (K, M, G, T:
    /// powers of 1024; default from the memory).
    #[arg(long, value_parser = parse_size, value_name = "BYTES")]
    pub max_file_bytes: Option<u64>,
    /// Refuse a job whose memory, estimated from its face count before anything is allocated,
    /// exceeds this (K, M, G, T; default 80% of the cgroup's memory.max, else of the RAM).
    #[arg(long, value_parser = parse_size, value_name = "BYTES")]
    pub max_memory: Option<u64>,
    /// Read files a glTF or OBJ names outside its own folder (`..`, symbolic links leading
    /// out). Trusted input only.
    #[arg(long)]
    pub allow_outside_paths: bool,
    /// Stop after this many seconds: exit code 124, nothing written.
    #[arg(long, value_name = "SECONDS")]
    pub timeout: Option<f64>,
}

/// Exit code of a run stopped by `--timeout` (as coreutils' `timeout`).
pub const TIMEOUT_EXIT: i32 = 124;

/// A count or byte size: digits with an optional K, M, G or T (powers of 1024; `KiB`, `KB`
/// and `k` also read as 1024).
fn parse_size(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let digits = t.trim_end_matches(|c: char| c.is_ascii_alphabetic());
    let unit = &t[digits.len()..];
    let n: u64 = digits
        .parse()
        .map_err(|_| format!("`{s}`: expected a whole number, optionally with K, M, G or T"))?;
    let shift = match unit
        .to_ascii_lowercase()
        .trim_end_matches("ib")
        .trim_end_matches('b')
    {
        "" => 0,
        "k" => 10,
        "m" => 20,
        "g" => 30,
        "t" => 40,
        _ => return Err(format!("`{s}`: unknown unit `{unit}` (K, M, G or T)")),
    };
    n.checked_mul(1u64 << shift)
        .ok_or_else(|| format!("`{s}`: too large"))
}

impl InputArgs {
    /// The machine's default limits with the options given.
    pub fn limits(&self) -> crate::limits::Limits {
        let d = crate::limits::Limits::system();
        crate::limits::Limits {
            max_faces: self.max_faces.unwrap_or(d.max_faces),
            max_file_bytes: self.max_file_bytes.unwrap_or(d.max_file_bytes),
            max_memory: self.max_memory.unwrap_or(d.max_memory),
        }
    }

    pub fn load_options(&self) -> io::LoadOptions {
        io::LoadOptions {
            allow_outside_paths: self.allow_outside_paths,
            limits: self.limits(),
        }
    }

    /// Starts the `--timeout` watchdog: at the deadline it removes the temporary files of
    /// writes in progress ([`io::atomic::abandon_pending`]), names `input` and exits with
    /// [`TIMEOUT_EXIT`]. A factorisation cannot be interrupted, so the process is ended.
    pub(super) fn arm(&self, input: &Path) -> Result<()> {
        let Some(t) = self.timeout else {
            return Ok(());
        };
        let limit = std::time::Duration::try_from_secs_f64(t)
            .ok()
            .filter(|d| !d.is_zero())
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "--timeout must be a positive number of seconds, got {t}"
                ))
            })?;
        let input = input.to_path_buf();
        std::thread::spawn(move || {
            std::thread::sleep(limit);
            io::atomic::abandon_pending();
            let e = Error::Timeout { seconds: t };
            eprintln!("unfold: error: {}: {e}", crate::error::Shown(&input));
            std::process::exit(TIMEOUT_EXIT);
        });
        Ok(())
    }
}

/// Writes the result; with `in_place` the output may be the input: the result goes to a
/// hidden sibling first (itself written atomically), which then replaces the input in one
/// rename, so a failure leaves the input as it was.
pub(super) fn write_output(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    out: &Path,
    in_place: bool,
    uv_set: u32,
) -> Result<()> {
    let ext = out
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let gltf = Format::from_path(out) == Some(Format::Gltf);
    if uv_set != 0 && !gltf {
        return Err(Error::Invalid(format!(
            "--uv-set {uv_set}: {} is not glTF, whose format holds one UV set",
            out.display()
        )));
    }
    let write = |path: &Path| {
        if gltf {
            let opts = crate::mesh::gltf::WriteOptions { uv_set };
            crate::mesh::gltf::write_gltf_with_uv_corners_opts(mesh, uv, corner, path, &opts)
        } else {
            io::write_with_uv_corners(mesh, uv, corner, path)
        }
    };
    let same = mesh
        .source
        .as_deref()
        .is_some_and(|src| io::same_file(src, out));
    if !(same && in_place) {
        return write(out);
    }
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    // Unique per process; the input's permissions are carried over before the rename.
    let tmp = out.with_file_name(format!(
        ".{name}.unfold-in-place.{}.{ext}",
        std::process::id()
    ));
    let r = write(&tmp).and_then(|()| {
        io::atomic::register_pending(&tmp);
        if let Ok(meta) = std::fs::metadata(out) {
            let _ = std::fs::set_permissions(&tmp, meta.permissions());
        }
        io::atomic::commit_pending(&tmp, out).map_err(|e| Error::io(out, e))
    });
    if r.is_err() {
        io::atomic::discard_pending(&tmp);
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_take_binary_suffixes() {
        assert_eq!(parse_size("12"), Ok(12));
        assert_eq!(parse_size("4K"), Ok(4096));
        assert_eq!(parse_size("2M"), Ok(2 << 20));
        assert_eq!(parse_size("3GiB"), Ok(3 << 30));
        assert_eq!(parse_size("1tb"), Ok(1 << 40));
        assert!(parse_size("1.5G").is_err());
        assert!(parse_size("-1").is_err());
        assert!(parse_size("7X").unwrap_err().contains("unknown unit"));
        assert!(parse_size("20000000T").unwrap_err().contains("too large"));
    }
}
