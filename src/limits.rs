//! Resource limits for inputs from strangers: faces, bytes per file, and the memory a job may
//! plan for, each checked before the work it bounds is allocated.
//!
//! Imports `crate::error` only (the lowest layer, beside it).
//!
//! Defaults derive from the memory this process may use, [`available_memory`]: the cgroup's
//! `memory.max` (v2; `memory.limit_in_bytes` on v1), else the machine's RAM (`MemTotal`). The
//! planned memory of a job is its face count times the peak resident bytes per face measured
//! for it (BENCHMARKS.md, "Resource limits"), so the default face limit is the largest mesh
//! whose atlas the memory holds.

use crate::error::{Error, Result};
use std::path::Path;

/// Peak resident bytes per face of `unfold atlas` (default options, CPU): 1237 measured at
/// 1.07M faces (1177 at 269k), with a fifth of margin; BENCHMARKS.md "Resource limits".
pub const ATLAS_BYTES_PER_FACE: u64 = 1_500;
/// Peak resident bytes per face of `unfold param --method arap` (CPU): 2618 measured at 1.07M
/// faces, with a seventh of margin; BENCHMARKS.md "Peak memory of `unfold param`".
pub const PARAM_BYTES_PER_FACE: u64 = 3_000;
/// Bytes a face takes in the largest common encoding (an OBJ `f a/b/c …` line and its share of
/// `v`, `vt`, `vn` lines), for the default file-size limit.
pub const FILE_BYTES_PER_FACE: u64 = 256;
/// Share of the available memory the planned memory may take by default (the rest is the
/// estimate's margin and the process's own).
pub const MEMORY_SHARE: f64 = 0.8;
/// Assumed available memory where neither a cgroup limit nor `/proc/meminfo` can be read.
pub const FALLBACK_MEMORY: u64 = 8 << 30;

/// What a run may take. [`Limits::default`] is [`Limits::system`]; [`Limits::none`] lifts all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Limits {
    /// Faces of an input (`--max-faces`).
    pub max_faces: u64,
    /// Bytes of each file read: the input and every file it refers to (`--max-file-bytes`).
    pub max_file_bytes: u64,
    /// Memory a job may plan for, estimated before allocating (`--max-memory`).
    pub max_memory: u64,
}

/// The job a memory estimate is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Job {
    /// `unwrap` / `unfold param`.
    Param,
    /// `atlas::build` / `unfold atlas`.
    Atlas,
}

impl Job {
    /// Measured peak bytes per face of the job.
    pub fn bytes_per_face(self) -> u64 {
        match self {
            Job::Param => PARAM_BYTES_PER_FACE,
            Job::Atlas => ATLAS_BYTES_PER_FACE,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits::system()
    }
}

impl Limits {
    /// No limit at all (trusted input).
    pub const fn none() -> Limits {
        Limits {
            max_faces: u64::MAX,
            max_file_bytes: u64::MAX,
            max_memory: u64::MAX,
        }
    }

    /// Defaults for this machine: `max_memory` = [`MEMORY_SHARE`] × [`available_memory`];
    /// `max_faces` = `max_memory` / [`ATLAS_BYTES_PER_FACE`]; `max_file_bytes` =
    /// `max_faces` × [`FILE_BYTES_PER_FACE`], at most a quarter of the available memory.
    pub fn system() -> Limits {
        static SYSTEM: std::sync::OnceLock<Limits> = std::sync::OnceLock::new();
        *SYSTEM.get_or_init(|| Limits::for_memory(available_memory()))
    }

    /// The defaults [`Limits::system`] derives from `memory` available bytes.
    pub fn for_memory(memory: u64) -> Limits {
        let max_memory = (memory as f64 * MEMORY_SHARE) as u64;
        let max_faces = max_memory / ATLAS_BYTES_PER_FACE;
        Limits {
            max_faces,
            max_file_bytes: max_faces
                .saturating_mul(FILE_BYTES_PER_FACE)
                .min(memory / 4),
            max_memory,
        }
    }

    /// `faces` against `max_faces`.
    pub fn check_faces(&self, path: Option<&Path>, faces: u64) -> Result<()> {
        check(path, "faces", faces, self.max_faces, "--max-faces")
    }

    /// The size of a file against `max_file_bytes`; `what` names it (`file size (bytes)`,
    /// `buffers[2] (bytes)`).
    pub fn check_file_bytes(&self, path: Option<&Path>, what: &str, bytes: u64) -> Result<()> {
        check(path, what, bytes, self.max_file_bytes, "--max-file-bytes")
    }

    /// Planned bytes against `max_memory`; `what` says what is planned.
    pub fn check_memory(&self, path: Option<&Path>, what: &str, bytes: u64) -> Result<()> {
        check(path, what, bytes, self.max_memory, "--max-memory")
    }

    /// `faces` against `max_faces`, and the memory `job` plans for them
    /// (`faces` × [`Job::bytes_per_face`]) against `max_memory`.
    pub fn check_job(&self, path: Option<&Path>, job: Job, faces: u64) -> Result<()> {
        self.check_faces(path, faces)?;
        let what = match job {
            Job::Param => "planned memory of the unwrap (bytes)",
            Job::Atlas => "planned memory of the atlas (bytes)",
        };
        self.check_memory(path, what, faces.saturating_mul(job.bytes_per_face()))
    }
}

fn check(
    path: Option<&Path>,
    what: &str,
    value: u64,
    limit: u64,
    option: &'static str,
) -> Result<()> {
    if value <= limit {
        return Ok(());
    }
    Err(Error::Limit {
        path: path.map(Path::to_path_buf),
        what: what.to_string(),
        value,
        limit,
        option,
    })
}

/// Bytes this process may use: the smaller of its cgroup's memory limit and the machine's RAM
/// ([`FALLBACK_MEMORY`] where neither can be read).
pub fn available_memory() -> u64 {
    let ram = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| mem_total(&t));
    let cgroup = cgroup_limit();
    match (ram, cgroup) {
        (Some(r), Some(c)) => r.min(c),
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => FALLBACK_MEMORY,
    }
}

/// `MemTotal` of `/proc/meminfo` text, in bytes.
fn mem_total(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kb.checked_mul(1024)
}

/// The memory limit of this process's cgroup (v2 `memory.max` along the path of
/// `/proc/self/cgroup`, the tightest of it and its ancestors; v1 `memory.limit_in_bytes`).
fn cgroup_limit() -> Option<u64> {
    let own = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let mut best: Option<u64> = None;
    let mut take = |v: Option<u64>| {
        if let Some(v) = v {
            best = Some(best.map_or(v, |b| b.min(v)));
        }
    };
    for line in own.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(_), Some(ctrl), Some(rel)) = (parts.next(), parts.next(), parts.next()) else {
            continue;
        };
        let (root, file) = if ctrl.is_empty() {
            ("/sys/fs/cgroup", "memory.max")
        } else if ctrl.split(',').any(|c| c == "memory") {
            ("/sys/fs/cgroup/memory", "memory.limit_in_bytes")
        } else {
            continue;
        };
        // The cgroup and each ancestor below the root.
        let mut dir = std::path::PathBuf::from(root);
        dir.push(rel.trim_start_matches('/'));
        loop {
            take(limit_value(
                &std::fs::read_to_string(dir.join(file)).unwrap_or_default(),
            ));
            if dir.as_os_str().len() <= root.len() || !dir.pop() {
                break;
            }
        }
    }
    best
}

/// A cgroup limit file's value: `max` (or v1's near-2^63 "unlimited") is none.
fn limit_value(text: &str) -> Option<u64> {
    let v: u64 = text.trim().parse().ok()?;
    (v < 1 << 60).then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_and_cgroup_values_are_read() {
        let t = "MemTotal:       24608232 kB\nMemFree:        1 kB\n";
        assert_eq!(mem_total(t), Some(24608232 * 1024));
        assert_eq!(mem_total("MemFree: 3 kB\n"), None);
        assert_eq!(limit_value("max\n"), None);
        assert_eq!(limit_value("9223372036854771712\n"), None);
        assert_eq!(limit_value("1073741824\n"), Some(1 << 30));
        assert_eq!(limit_value(""), None);
    }

    #[test]
    fn defaults_follow_the_memory_and_hold_a_5m_face_atlas_in_24_gib() {
        let l = Limits::for_memory(24 << 30);
        assert_eq!(l.max_memory, ((24u64 << 30) as f64 * MEMORY_SHARE) as u64);
        assert_eq!(l.max_faces, l.max_memory / ATLAS_BYTES_PER_FACE);
        assert!(l.max_faces >= 5_000_000, "{l:?}");
        assert!(l.max_file_bytes <= 6 << 30);
        // The machine's own defaults are these for its memory.
        assert_eq!(Limits::system(), Limits::for_memory(available_memory()));
    }

    #[test]
    fn a_limit_is_a_typed_error_naming_the_option() {
        let l = Limits {
            max_faces: 10,
            max_file_bytes: 100,
            max_memory: 1000,
        };
        assert!(l.check_faces(None, 10).is_ok());
        let e = l.check_faces(Some(Path::new("m.obj")), 11).unwrap_err();
        assert!(matches!(
            &e,
            Error::Limit {
                value: 11,
                limit: 10,
                option: "--max-faces",
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "m.obj: faces: 11 is over the limit of 10 (raise it with --max-faces)"
        );
        // 10 faces pass the face limit but plan 15000 bytes.
        let e = l.check_job(None, Job::Atlas, 10).unwrap_err();
        assert!(matches!(
            e,
            Error::Limit {
                option: "--max-memory",
                value: 15_000,
                ..
            }
        ));
        assert!(Limits::none().check_job(None, Job::Atlas, u64::MAX).is_ok());
    }
}
