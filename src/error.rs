//! One error type for the crate. Every variant says *where*: file and line, face or vertex.
//!
//! Imports nothing from the crate; every other module imports it.

use std::path::{Path, PathBuf};

/// A path as messages show it: control characters escaped (`\n`, `\u{1b}`), bytes that are
/// not UTF-8 as U+FFFD, so a hostile file name can neither break a log line nor drive a terminal.
pub struct Shown<'a>(pub &'a Path);

impl std::fmt::Display for Shown<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", escape_controls(&self.0.to_string_lossy()))
    }
}

/// `s` with every control character escaped as Rust writes it (`\n`, `\t`, `\u{1b}`).
pub fn escape_controls(s: &str) -> std::borrow::Cow<'_, str> {
    if !s.chars().any(char::is_control) {
        return s.into();
    }
    s.chars()
        .map(|c| {
            if c.is_control() {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect::<String>()
        .into()
}

/// What is wrong with a mesh, with the place it is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MeshErrorKind {
    /// A face refers to a vertex index that does not exist.
    IndexOutOfRange { index: i64, count: usize },
    /// A vertex coordinate is NaN or infinite.
    NonFiniteCoordinate,
    /// The file holds no faces.
    NoFaces,
    /// A face lists the same vertex twice.
    RepeatedVertex,
    /// An edge is used by three or more faces.
    NonManifoldEdge { other_vertex: usize, faces: usize },
    /// A vertex whose faces form more than one fan.
    NonManifoldVertex { fans: usize },
    /// Two faces traverse their shared edge in the same direction.
    InconsistentOrientation { other_face: usize },
    /// A face with fewer than three corners.
    TooFewCorners { corners: usize },
    /// A component without boundary: a cut is needed first.
    Closed,
    /// Several boundary loops where the method needs one: a cut is needed first.
    SeveralBoundaryLoops { loops: usize },
    /// A component of genus > 0 (handles): no planar map without a cut.
    HigherGenus { genus: usize },
    /// A component that is not a closed surface of genus 0 or 1, where the method maps only
    /// those (the orbifold maps).
    NotSphere { loops: usize, euler: i64 },
    /// A triangle of zero 3D area, where a method's energy is undefined (SLIM's is infinite).
    DegenerateTriangle,
    /// ABF++ did not converge, and its Newton iterates collapse triangles: `corners` angles sit at
    /// the lower bound (`ANGLE_EPS`). The angle energy's optimum degenerates where the disk is
    /// too curved for angle-based flattening (sharp features far from the cut).
    AngleCollapse { corners: usize, iterations: usize },
}

/// A mesh defect and where it is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshError {
    pub kind: MeshErrorKind,
    /// Input face (polygon) index, 0-based, if the defect has one.
    pub face: Option<usize>,
    /// Vertex index, 0-based, if the defect has one.
    pub vertex: Option<usize>,
    /// 1-based line of the input file, if known.
    pub line: Option<usize>,
    /// The input file, if known.
    pub path: Option<PathBuf>,
}

impl MeshError {
    pub fn new(kind: MeshErrorKind) -> Self {
        MeshError {
            kind,
            face: None,
            vertex: None,
            line: None,
            path: None,
        }
    }
    pub fn face(mut self, f: usize) -> Self {
        self.face = Some(f);
        self
    }
    pub fn vertex(mut self, v: usize) -> Self {
        self.vertex = Some(v);
        self
    }
    pub fn line(mut self, l: usize) -> Self {
        self.line = Some(l);
        self
    }
    pub fn path(mut self, p: impl Into<PathBuf>) -> Self {
        self.path = Some(p.into());
        self
    }
}

impl std::fmt::Display for MeshError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(p) = &self.path {
            write!(f, "{}", Shown(p))?;
            if let Some(l) = self.line {
                write!(f, ":{l}")?;
            }
            write!(f, ": ")?;
        } else if let Some(l) = self.line {
            write!(f, "line {l}: ")?;
        }
        use MeshErrorKind::*;
        match &self.kind {
            IndexOutOfRange { index, count } => write!(
                f,
                "vertex index {index} out of range (the file has {count} vertices)"
            )?,
            NonFiniteCoordinate => write!(f, "vertex coordinate is NaN or infinite")?,
            NoFaces => write!(f, "mesh has no faces")?,
            RepeatedVertex => write!(f, "face repeats a vertex")?,
            NonManifoldEdge {
                other_vertex,
                faces,
            } => write!(
                f,
                "non-manifold edge to vertex {other_vertex}: used by {faces} faces (at most 2 allowed)"
            )?,
            NonManifoldVertex { fans } => write!(
                f,
                "non-manifold vertex: its faces form {fans} separate fans"
            )?,
            InconsistentOrientation { other_face } => write!(
                f,
                "inconsistent orientation: shares an edge with face {other_face} traversed in the same direction"
            )?,
            TooFewCorners { corners } => {
                write!(f, "face has {corners} corners (at least 3 needed)")?
            }
            Closed => write!(
                f,
                "component is closed (no boundary): it needs a cut to a disk first (`--cut auto`)"
            )?,
            HigherGenus { genus } => write!(
                f,
                "component has genus {genus} (handles): it needs a cut to a disk first (`--cut auto`)"
            )?,
            NotSphere { loops, euler } => write!(
                f,
                "component has {loops} boundary loops and Euler characteristic {euler}: this method maps closed genus-0 and genus-1 surfaces only (0 loops, Euler characteristic 2 or 0; fill the holes first, or use `--cut auto` with a disk method)"
            )?,
            DegenerateTriangle => write!(
                f,
                "triangle has zero area in 3D: the symmetric Dirichlet energy is undefined there (remove or fix it, or use lscm/arap)"
            )?,
            AngleCollapse {
                corners,
                iterations,
            } => write!(
                f,
                "ABF++ did not converge in {iterations} iterations: it collapses triangles here ({corners} angles at the 1e-6 rad bound), where the disk is too curved for angle-based flattening; cut it further (`unfold atlas`) or use lscm/arap/slim"
            )?,
            SeveralBoundaryLoops { loops } => write!(
                f,
                "component has {loops} boundary loops but this method needs exactly one: a cut to a disk is needed first (or use lscm/arap, which accept holes)"
            )?,
        }
        if let Some(face) = self.face {
            write!(f, " (face {face})")?;
        }
        if let Some(v) = self.vertex {
            write!(f, " (vertex {v})")?;
        }
        Ok(())
    }
}

/// A GPU failure.
#[derive(Debug, Clone, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched (none at all, or only software ones where they are not allowed).
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The device could not be created.
    #[error("GPU device request failed: {0}")]
    Device(String),
    /// An allocation failed.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// The device was lost (driver reset, removal, or a fatal error).
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// A poll did not finish within the timeout.
    #[error("GPU timed out after {seconds} s waiting for {what}")]
    Timeout { seconds: u64, what: String },
    /// A validation or other error reported by wgpu.
    #[error("GPU error: {0}")]
    Other(String),
}

/// The crate's error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be parsed. `line` is 1-based, 0 where there is no line (binary PLY: the
    /// message then starts with `byte offset N:`).
    #[error("{}{}: {msg}", Shown(path), if *line > 0 { format!(":{line}") } else { String::new() })]
    Parse {
        path: PathBuf,
        line: usize,
        msg: String,
    },
    /// The mesh has a defect the method cannot take.
    #[error("{0}")]
    Mesh(MeshError),
    /// A linear solve or factorisation failed.
    #[error("solver: {0}")]
    Solver(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", Shown(path))]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A bad option or argument.
    #[error("invalid argument: {0}")]
    Invalid(String),
    /// The GPU backend failed.
    #[error("{0}")]
    Gpu(#[from] GpuError),
    /// The caller cancelled through the progress callback.
    #[error("cancelled")]
    Cancelled,
    /// A file the input refers to (a glTF buffer or image URI, an OBJ `mtllib`) that it may
    /// not use: outside the input's folder (`..`, an absolute path, a `file:` URI, a symbolic
    /// link leading out), not a regular file, or the input itself. `what` is the referring
    /// place (`buffers[1]`, `line 3: mtllib`), `reference` the name as written.
    #[error("{}: {what}: {reference:?} {reason}", Shown(path))]
    Confined {
        path: PathBuf,
        what: String,
        reference: String,
        reason: String,
    },
    /// An input over a resource limit, refused before the work is allocated. `what` says what
    /// was counted (`faces`, `bytes`, `planned memory (bytes)`), `option` the CLI option (and
    /// `Limits` field) that sets the limit.
    #[error("{}{what}: {value} is over the limit of {limit} (raise it with {option})", path.as_deref().map(|p| format!("{}: ", Shown(p))).unwrap_or_default())]
    Limit {
        path: Option<PathBuf>,
        what: String,
        value: u64,
        limit: u64,
        option: &'static str,
    },
    /// A run stopped at its deadline (`--timeout`, or a deadline in the caller's options).
    #[error("stopped after {seconds} s (--timeout)")]
    Timeout { seconds: f64 },
}

impl From<MeshError> for Error {
    fn from(e: MeshError) -> Self {
        Error::Mesh(e)
    }
}

impl Error {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
