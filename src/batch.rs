//! `unfold batch`: one `unfold param` or `unfold atlas` run per mesh of a folder, each in its
//! own child process (so a per-file timeout can stop it: a thread inside a factorisation
//! cannot be stopped), `jobs` at a time, going on past files that fail, with a summary of
//! every file written as CSV and JSON (atomically) beside the outputs.
//!
//! Imports `error`, `mesh` (formats, atomic writes), `methods::registry`, `methods::spec` and
//! `report`; never the CLI, which imports it.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::mesh::{Format, io};
use crate::methods::spec::ReportedEnergy;

/// Which command runs on each mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    Param,
    Atlas,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Param => "param",
            Mode::Atlas => "atlas",
        }
    }
}

/// A batch job.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    pub mode: Mode,
    pub input_dir: PathBuf,
    pub output_dir: PathBuf,
    /// Files processed at once (at least 1).
    pub jobs: usize,
    /// Wall-clock limit per file; the child is killed past it.
    pub timeout: Option<Duration>,
    /// Extra options of every `param` / `atlas` run (`-o` and `--report` are the batch's).
    pub options: Vec<String>,
    /// The `unfold` executable to run (normally the running one).
    pub exe: PathBuf,
    /// Draw a progress bar (on a terminal).
    pub progress: bool,
}

/// How one file ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Ok,
    Failed,
    Timeout,
}

/// One row of the summary.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FileResult {
    #[serde(serialize_with = "lossy")]
    pub file: PathBuf,
    #[serde(serialize_with = "lossy")]
    pub output: PathBuf,
    pub status: Status,
    /// The child's error message (its last `unfold: error:` line), if it failed.
    pub error: Option<String>,
    pub faces: Option<u64>,
    /// Wall-clock seconds of the child.
    pub seconds: f64,
    /// `param`: the final energy of ARAP or SLIM, the conformal energy of LSCM, SCP and ABF,
    /// the ARAP energy of a Tutte map; `atlas`: the atlas's ARAP energy (best scale).
    pub energy: Option<f64>,
    pub flips: Option<u64>,
}

/// A path as JSON text, bytes that are not UTF-8 as U+FFFD (serde refuses such paths).
fn lossy<S: serde::Serializer>(p: &impl AsRef<Path>, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(&p.as_ref().to_string_lossy())
}

/// The meshes of `dir` (by extension, not recursing), sorted by name: regular files, and
/// symbolic links whose target is a regular file inside `dir`.
pub fn mesh_files(dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(scan(dir)?
        .into_iter()
        .filter_map(|(p, bad)| bad.is_none().then_some(p))
        .collect())
}

/// Every mesh file of `dir` by extension, sorted, each with why it is skipped (a symbolic link
/// leading outside `dir`, or to something other than a regular file), if it is.
fn scan(dir: &Path) -> Result<Vec<(PathBuf, Option<String>)>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let root = dir.canonicalize().map_err(|e| Error::io(dir, e))?;
    let mut out = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let p = entry.path();
        // Mesh files the readers know, by extension (the format registry).
        if Format::from_path(&p).is_none() {
            continue;
        }
        let ty = entry.file_type().map_err(|e| Error::io(&p, e))?;
        if ty.is_file() {
            out.push((p, None));
        } else if ty.is_symlink() {
            let bad = match p.canonicalize() {
                Ok(t) if !t.starts_with(&root) => {
                    Some("a symbolic link leading outside the input folder (not followed)")
                }
                Ok(t) if !t.is_file() => Some("a symbolic link to something other than a file"),
                Ok(_) => None,
                Err(_) => Some("a broken symbolic link"),
            };
            out.push((p, bad.map(str::to_string)));
        }
    }
    out.sort();
    Ok(out)
}

/// A file name as the batch writes it: control characters, path separators and bytes that
/// are not UTF-8 become `_`, so an output can only be a plain name inside the output folder.
fn safe_name(name: &std::ffi::OsStr) -> String {
    let s: String = name
        .to_string_lossy()
        .chars()
        .map(|c| {
            if c.is_control() || matches!(c, '/' | '\\' | '\u{fffd}') {
                '_'
            } else {
                c
            }
        })
        .collect();
    match s.as_str() {
        "" | "." | ".." => format!("_{s}"),
        _ => s,
    }
}

/// Output of `input` in `out_dir`: the same file name made safe ([`safe_name`]; OFF, which has
/// no UVs, gets `.obj` appended; [`run`] refuses two inputs that would share one). Whatever
/// `input` is (`..`, absolute), the output is a child of `out_dir`.
pub fn output_for(input: &Path, out_dir: &Path) -> PathBuf {
    let name = input.file_name().unwrap_or(input.as_os_str());
    let off = input
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("off"));
    let mut name = safe_name(name);
    if off {
        name.push_str(".obj");
    }
    out_dir.join(name)
}

/// Runs the batch: every mesh of `input_dir`, the summary in `output_dir/summary.{csv,json}`.
/// Returns every file's result (an error only where the batch itself cannot run).
pub fn run(opts: &BatchOptions) -> Result<Vec<FileResult>> {
    if opts.jobs == 0 {
        return Err(Error::Invalid("--jobs must be at least 1".into()));
    }
    if let Some(t) = opts.timeout
        && t.is_zero()
    {
        return Err(Error::Invalid("--timeout must be positive".into()));
    }
    for o in &opts.options {
        if matches!(
            o.as_str(),
            "-o" | "--output" | "--report" | "--in-place" | "--preview"
        ) || o.starts_with("--output=")
            || o.starts_with("--report=")
            || o.starts_with("--preview=")
        {
            return Err(Error::Invalid(format!(
                "batch options cannot include {o}: the batch names each output and report \
                 (and never overwrites its inputs)"
            )));
        }
    }
    let scanned = scan(&opts.input_dir)?;
    let files: Vec<PathBuf> = scanned.iter().map(|(p, _)| p.clone()).collect();
    // Two inputs with one output (`a.off` and `a.off.obj`) would overwrite each other.
    let mut seen = std::collections::HashMap::new();
    for f in &files {
        if let Some(other) = seen.insert(output_for(f, &opts.output_dir), f) {
            return Err(Error::Invalid(format!(
                "{} and {} would both be written to {}",
                crate::error::Shown(other),
                crate::error::Shown(f),
                crate::error::Shown(&output_for(f, &opts.output_dir))
            )));
        }
    }
    std::fs::create_dir_all(&opts.output_dir).map_err(|e| Error::io(&opts.output_dir, e))?;
    let same = match (
        opts.input_dir.canonicalize(),
        opts.output_dir.canonicalize(),
    ) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if same {
        return Err(Error::Invalid(format!(
            "the output folder {} is the input folder: unfold never overwrites its inputs",
            opts.output_dir.display()
        )));
    }
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(files.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "unfold batch {bar:30} {pos}/{len} files, {elapsed} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FileResult>>> = Mutex::new(vec![None; files.len()]);
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.min(files.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(f) = files.get(i) else { break };
                    let r = match scanned.get(i).and_then(|(_, bad)| bad.as_ref()) {
                        Some(why) => skipped(opts, f, why),
                        None => run_one(opts, f),
                    };
                    if r.status != Status::Ok {
                        bar.println(format!(
                            "unfold batch: {} {}: {}",
                            crate::error::Shown(f),
                            match r.status {
                                Status::Timeout => "timed out",
                                _ => "failed",
                            },
                            r.error.as_deref().unwrap_or("")
                        ));
                    }
                    if let Ok(mut v) = results.lock()
                        && let Some(slot) = v.get_mut(i)
                    {
                        *slot = Some(r);
                    }
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    let results: Vec<FileResult> = results
        .into_inner()
        .map_err(|_| Error::Invalid("internal: a batch worker panicked".into()))?
        .into_iter()
        .flatten()
        .collect();
    write_summary(opts, &results)?;
    Ok(results)
}

/// The row of a file that is not run.
fn skipped(opts: &BatchOptions, file: &Path, why: &str) -> FileResult {
    FileResult {
        file: file.to_path_buf(),
        output: output_for(file, &opts.output_dir),
        status: Status::Failed,
        error: Some(why.to_string()),
        faces: None,
        seconds: 0.0,
        energy: None,
        flips: None,
    }
}

/// One child process: `unfold MODE FILE -o OUT --report OUT.json -q OPTIONS`.
fn run_one(opts: &BatchOptions, file: &Path) -> FileResult {
    let output = output_for(file, &opts.output_dir);
    let mut report = output.clone().into_os_string();
    report.push(".report.json");
    let report = PathBuf::from(report);
    let mut res = FileResult {
        file: file.to_path_buf(),
        output: output.clone(),
        status: Status::Failed,
        error: None,
        faces: None,
        seconds: 0.0,
        energy: None,
        flips: None,
    };
    // A stale report from an earlier run must not be read as this run's.
    let _ = std::fs::remove_file(&report);
    let t0 = Instant::now();
    let quiet = opts.options.iter().any(|o| o == "-q" || o == "--quiet");
    let child = Command::new(&opts.exe)
        .arg(opts.mode.name())
        .arg(file)
        .arg("-o")
        .arg(&output)
        .arg("--report")
        .arg(&report)
        .args((!quiet).then_some("-q"))
        .args(&opts.options)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match child {
        Ok(c) => c,
        Err(e) => {
            res.error = Some(format!("cannot start {}: {e}", opts.exe.display()));
            return res;
        }
    };
    // Stderr is drained on its own thread so a chatty child cannot fill the pipe and stall.
    let stderr = child.stderr.take().map(|mut s| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = s.read_to_end(&mut bytes);
            String::from_utf8_lossy(&bytes).into_owned()
        })
    });
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break Some(st),
            Ok(None) => {
                if let Some(t) = opts.timeout
                    && t0.elapsed() > t
                {
                    let _ = child.kill();
                    let _ = child.wait();
                    remove_temporaries(&output, child.id());
                    remove_temporaries(&report, child.id());
                    break None;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(e) => {
                let _ = child.kill();
                let _ = child.wait();
                res.error = Some(format!("waiting for the child failed: {e}"));
                break None;
            }
        }
    };
    res.seconds = t0.elapsed().as_secs_f64();
    let text = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    match status {
        None if res.error.is_none() => {
            res.status = Status::Timeout;
            res.error = Some(format!(
                "stopped after {:.1} s (--timeout)",
                opts.timeout.map_or(0.0, |t| t.as_secs_f64())
            ));
        }
        None => {}
        Some(st) if st.success() => {
            res.status = Status::Ok;
            read_report(opts.mode, &report, &mut res);
        }
        Some(st) => {
            let line = text
                .lines()
                .rev()
                .find(|l| l.contains("error"))
                .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()));
            res.error = Some(match (line, st.code()) {
                (Some(l), _) => l.trim().trim_start_matches("unfold: error: ").to_string(),
                (None, Some(c)) => format!("exit code {c}"),
                (None, None) => "killed by a signal".to_string(),
            });
        }
    }
    res
}

/// Removes the temporary files a killed child `pid` left beside `path`
/// ([`io::atomic_write`] names them `.NAME.PID.N.tmp`).
fn remove_temporaries(path: &Path, pid: u32) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else {
        return;
    };
    let stem: String = name.to_string_lossy().chars().take(64).collect();
    let prefix = format!(".{stem}.{pid}.");
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if n.starts_with(&prefix) && n.ends_with(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// `summary.json`: the run's options and every file's outcome.
#[derive(Debug, serde::Serialize)]
pub struct BatchSummary<'a> {
    pub schema_version: u32,
    pub mode: Mode,
    /// The folder `unfold batch` read (absent for a list of files: `inputs`).
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "lossy_some")]
    pub input_dir: Option<&'a Path>,
    /// The files given one by one (Python's `unfold_uv.ray.run`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inputs: Option<Vec<String>>,
    #[serde(serialize_with = "lossy")]
    pub output_dir: &'a Path,
    /// The CLI's extra arguments, or Python's keyword options.
    pub options: serde_json::Value,
    pub files: usize,
    pub failed: usize,
    pub results: &'a [FileResult],
}

/// [`lossy`] of an `Option` that `skip_serializing_if` has found `Some`.
fn lossy_some<S: serde::Serializer>(
    p: &Option<&Path>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(&p.map(|p| p.to_string_lossy()).unwrap_or_default())
}

/// The columns of `summary.csv`.
pub const COLUMNS: [&str; 8] = [
    "file", "status", "error", "faces", "seconds", "energy", "flips", "output",
];

/// Faces, energy and flips from a child's JSON report ([`crate::report::Summary`]).
pub fn read_report(mode: Mode, path: &Path, res: &mut FileResult) {
    let Ok(text) = std::fs::read_to_string(path) else {
        return;
    };
    let Ok(v) = serde_json::from_str::<crate::report::Summary>(&text) else {
        return;
    };
    res.faces = v.mesh.map(|m| m.faces as u64);
    match mode {
        Mode::Param => {
            // The method's own final energy; else the one the registry names for it.
            let m = v.metrics.unwrap_or_default();
            let spec = v.method.as_deref().and_then(crate::methods::registry::find);
            let fallback = match spec.map(|s| s.reported_energy()) {
                Some(ReportedEnergy::Conformal) => m.conformal,
                _ => m.arap,
            };
            res.energy = v.energies.last().copied().or(fallback);
            res.flips = m.flipped;
        }
        Mode::Atlas => {
            let q = v.quality.unwrap_or_default();
            res.energy = q.arap;
            res.flips = q.flipped;
        }
    }
}

/// A CSV field (RFC 4180): quoted when it holds a comma, quote or line break. A cell that a
/// spreadsheet would run as a formula (leading `=`, `+`, `-`, `@`, tab or carriage return)
/// gets a leading `'` and is quoted (OWASP, "CSV Injection").
fn csv_field(s: &str) -> String {
    let formula = s.starts_with(['=', '+', '-', '@', '\t', '\r']);
    let s = if formula {
        format!("'{s}")
    } else {
        s.to_string()
    };
    if formula || s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

fn write_summary(opts: &BatchOptions, results: &[FileResult]) -> Result<()> {
    let failed = results.iter().filter(|r| r.status != Status::Ok).count();
    write_summary_files(&BatchSummary {
        schema_version: crate::report::SCHEMA_VERSION,
        mode: opts.mode,
        input_dir: Some(&opts.input_dir),
        inputs: None,
        output_dir: &opts.output_dir,
        options: serde_json::json!(opts.options),
        files: results.len(),
        failed,
        results,
    })
}

/// `summary.csv` (the [`COLUMNS`] of every result, fields quoted by [`csv_field`]) and
/// `summary.json` in `summary.output_dir`, each written atomically.
pub fn write_summary_files(summary: &BatchSummary<'_>) -> Result<()> {
    use std::io::Write;
    let csv = summary.output_dir.join("summary.csv");
    io::atomic_write(&csv, |w| {
        let e = |err: std::io::Error| Error::io(&csv, err);
        writeln!(w, "{}", COLUMNS.join(",")).map_err(e)?;
        for r in summary.results {
            let opt = |x: Option<String>| x.unwrap_or_default();
            writeln!(
                w,
                "{},{},{},{},{:.3},{},{},{}",
                csv_field(&r.file.display().to_string()),
                match r.status {
                    Status::Ok => "ok",
                    Status::Failed => "failed",
                    Status::Timeout => "timeout",
                },
                csv_field(r.error.as_deref().unwrap_or("")),
                opt(r.faces.map(|x| x.to_string())),
                r.seconds,
                opt(r.energy.map(|x| format!("{x:e}"))),
                opt(r.flips.map(|x| x.to_string())),
                csv_field(&r.output.display().to_string()),
            )
            .map_err(e)?;
        }
        Ok(())
    })?;
    io::write_json(&summary.output_dir.join("summary.json"), summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_with_commas_and_quotes_are_quoted() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"x\""), "\"say \"\"x\"\"\"");
        assert_eq!(csv_field("a\nb"), "\"a\nb\"");
    }

    #[test]
    fn csv_cells_that_a_spreadsheet_would_run_are_escaped() {
        assert_eq!(csv_field("=HYPERLINK(\"x\")"), "\"'=HYPERLINK(\"\"x\"\")\"");
        for lead in ["+1", "-1+2", "@SUM(A1)", "\tx", "\rx"] {
            let f = csv_field(lead);
            assert!(f.starts_with("\"'"), "{lead:?} -> {f:?}");
        }
        // Only the first character matters.
        assert_eq!(csv_field("a=b"), "a=b");
    }

    #[test]
    fn outputs_stay_plain_names_in_the_output_folder() {
        let out = Path::new("/o");
        for (input, want) in [
            ("/i/../../etc/passwd.obj", "/o/passwd.obj"),
            ("a\nb.obj", "/o/a_b.obj"),
            ("/i/\u{1b}[31mred.ply", "/o/_[31mred.ply"),
            ("..", "/o/_.."),
            ("/", "/o/_"),
        ] {
            assert_eq!(
                output_for(Path::new(input), out),
                Path::new(want),
                "{input:?}"
            );
        }
        #[cfg(unix)]
        {
            use std::os::unix::ffi::OsStrExt;
            let p = Path::new(std::ffi::OsStr::from_bytes(b"/i/bad\xff\xfe.obj"));
            assert_eq!(output_for(p, out), Path::new("/o/bad__.obj"));
        }
    }

    #[test]
    fn outputs_keep_the_file_name_and_off_gets_obj() {
        let out = Path::new("/o");
        assert_eq!(
            output_for(Path::new("/i/a.obj"), out),
            Path::new("/o/a.obj")
        );
        assert_eq!(
            output_for(Path::new("/i/a.off"), out),
            Path::new("/o/a.off.obj")
        );
        assert_eq!(
            output_for(Path::new("/i/b.PLY"), out),
            Path::new("/o/b.PLY")
        );
    }
}
