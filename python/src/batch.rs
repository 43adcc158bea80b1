//! `unfold batch`'s file naming, report reading and summary writing (`unfold::batch`) for
//! `unfold_uv.ray`, so that a Ray job and the CLI's batch name, read and write alike.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use unfold::batch::{self, BatchSummary, FileResult, Mode, Status};

use crate::errors::{IntoPy, invalid};

fn mode(py: Python<'_>, s: &str) -> PyResult<Mode> {
    match s {
        "param" => Ok(Mode::Param),
        "atlas" => Ok(Mode::Atlas),
        _ => Err(invalid(
            py,
            format!("mode: expected 'param' or 'atlas', got {s:?}"),
        )),
    }
}

/// `unfold::batch::output_for`: the output of `input` in `out_dir`.
#[pyfunction]
pub fn batch_output_for(input: PathBuf, out_dir: PathBuf) -> PathBuf {
    batch::output_for(&input, &out_dir)
}

/// Faces, energy and flips of a `param` or `atlas` report, as `unfold batch` reads them
/// (each `None` where the report lacks it or cannot be read).
#[pyfunction]
pub fn batch_report_fields(
    py: Python<'_>,
    mode_name: &str,
    report: PathBuf,
) -> PyResult<(Option<u64>, Option<f64>, Option<u64>)> {
    let mut r = FileResult {
        file: PathBuf::new(),
        output: PathBuf::new(),
        status: Status::Ok,
        error: None,
        faces: None,
        seconds: 0.0,
        energy: None,
        flips: None,
    };
    batch::read_report(mode(py, mode_name)?, &report, &mut r);
    Ok((r.faces, r.energy, r.flips))
}

/// One summary row (a dict with the keys of `unfold::batch::COLUMNS`) as a `FileResult`.
fn row(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<FileResult> {
    let get = |k: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(k)?
            .ok_or_else(|| invalid(py, format!("summary row: no {k:?}")))
    };
    let status = match get("status")?.extract::<String>()?.as_str() {
        "ok" => Status::Ok,
        "failed" => Status::Failed,
        "timeout" => Status::Timeout,
        s => return Err(invalid(py, format!("summary row: status {s:?}"))),
    };
    Ok(FileResult {
        file: get("file")?.extract()?,
        output: get("output")?.extract()?,
        status,
        error: get("error")?.extract()?,
        faces: get("faces")?.extract()?,
        seconds: get("seconds")?.extract()?,
        energy: get("energy")?.extract()?,
        flips: get("flips")?.extract()?,
    })
}

/// `summary.csv` and `summary.json` in `out_dir` as `unfold batch` writes them, for the files
/// `inputs` run with the keyword options `options_json` (a JSON object).
#[pyfunction]
pub fn batch_write_summary(
    py: Python<'_>,
    out_dir: PathBuf,
    mode_name: &str,
    inputs: Vec<String>,
    options_json: &str,
    rows: Vec<Bound<'_, PyDict>>,
) -> PyResult<()> {
    let mode = mode(py, mode_name)?;
    let options: serde_json::Value = serde_json::from_str(options_json)
        .map_err(|e| invalid(py, format!("options: not JSON ({e})")))?;
    let results = rows
        .iter()
        .map(|d| row(py, d))
        .collect::<PyResult<Vec<_>>>()?;
    let failed = results.iter().filter(|r| r.status != Status::Ok).count();
    batch::write_summary_files(&BatchSummary {
        schema_version: unfold::report::SCHEMA_VERSION,
        mode,
        input_dir: None,
        inputs: Some(inputs),
        output_dir: &out_dir,
        options,
        files: results.len(),
        failed,
        results: &results,
    })
    .py(py)
}
