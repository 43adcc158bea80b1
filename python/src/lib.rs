//! `unfold_uv._unfold`: the compiled half of the Python package. Thin: numpy arrays in
//! ([`arrays`] checks them), the library's own option structs built as the CLI builds them
//! (`unfold::cli::{ParamArgs, AtlasArgs}::options`), the library called without the GIL
//! ([`run`]), arrays and the CLI's JSON reports (`unfold::report`, as text) out. The pure-Python
//! layer (`unfold_uv/__init__.py`) gives the public signatures, xatlas's option classes and
//! result objects.

use std::path::{Path, PathBuf};

use clap::ValueEnum;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use unfold::cli::{
    AtlasArgs, BackendArg, BffBoundaryArg, BffExtensionArg, BoundaryArg, ChartMethodArg,
    ConePlacementArg, CutArg, InitArg, InputArgs, OnOff, OrbifoldArg, OrbifoldArgs,
    OrbifoldWeightsArg, ParamArgs, PreconditionerArg,
};
use unfold::geometry::Frames;
use unfold::limits::{Job, Limits};
use unfold::methods::registry;
use unfold::report::{AtlasReport, ParamReport, SCHEMA_VERSION};
use unfold::{Mesh, Topology};

mod arrays;
mod batch;
mod errors;
mod run;

use errors::{IntoPy, invalid};

/// Positions and triangles copied out of the arrays.
type Arrays = (Vec<[f64; 3]>, Vec<[u32; 3]>);
/// UVs and, where given per corner, each triangle's UV vertices.
type CornerUvs = (Vec<[f64; 2]>, Option<Vec<[u32; 3]>>);

/// A CLI value name (`--method lscm`, `--boundary square`) as its `ValueEnum`.
fn value<T: ValueEnum>(py: Python<'_>, option: &str, s: &str) -> PyResult<T> {
    T::from_str(s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| v.to_possible_value().map(|p| p.get_name().to_string()))
            .collect();
        invalid(
            py,
            format!(
                "{option}: unknown value {s:?} (one of: {})",
                names.join(", ")
            ),
        )
    })
}

/// The CLI's input limits, with the ones given.
fn input_args(
    max_faces: Option<u64>,
    max_file_bytes: Option<u64>,
    max_memory: Option<u64>,
) -> InputArgs {
    InputArgs {
        max_faces,
        max_file_bytes,
        max_memory,
        allow_outside_paths: false,
        timeout: None,
    }
}

/// A checked mesh of `vertices` `(N, 3)` and `faces` `(F, 3)`, sizes checked against `limits`
/// for `job` before the arrays are copied.
fn mesh_of(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    limits: &Limits,
    job: Job,
) -> PyResult<Mesh> {
    let (pos, tris) = checked(py, vertices, faces, limits, job, NAMES)?;
    Mesh::from_triangles(pos, tris).py(py)
}

/// The arrays' names in messages.
const NAMES: (&str, &str) = ("vertices", "faces");

/// `vertices` and `faces` checked and copied (sizes first), `names` naming them in messages.
fn checked(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    limits: &Limits,
    job: Job,
    (vn, fname): (&str, &str),
) -> PyResult<Arrays> {
    let nv = arrays::rows(py, vn, vertices, ("N", 3))?;
    let nf = arrays::rows(py, fname, faces, ("F", 3))?;
    if nf == 0 {
        return Err(invalid(py, format!("{fname}: no faces (shape (0, 3))")));
    }
    arrays::check_size(py, limits, job, nv, nf)?;
    let pos = arrays::positions(py, vn, vertices)?;
    let tris = arrays::indices(py, fname, faces, nv, vn)?;
    Ok((pos, tris))
}

/// Checks a mesh's arrays as every function does (shapes, dtypes, finite values, indices in
/// range, sizes against the system's limits); returns `(vertices, faces)` counts.
#[pyfunction]
#[pyo3(signature = (vertices, faces, *, names=("vertices".to_string(), "faces".to_string())))]
fn check_mesh(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    names: (String, String),
) -> PyResult<(usize, usize)> {
    let (p, t) = checked(
        py,
        vertices,
        faces,
        &Limits::system(),
        Job::Atlas,
        (&names.0, &names.1),
    )?;
    Ok((p.len(), t.len()))
}

/// The report as a JSON text, `input` and `output` null where the arrays came from memory.
fn report_json(
    report: &impl serde::Serialize,
    input: Option<&str>,
    output: Option<&str>,
) -> String {
    let mut v = serde_json::to_value(report).unwrap_or_default();
    if let Some(m) = v.as_object_mut() {
        m.insert(
            "input".into(),
            input.map_or(serde_json::Value::Null, Into::into),
        );
        m.insert(
            "output".into(),
            output.map_or(serde_json::Value::Null, Into::into),
        );
    }
    v.to_string()
}

/// `unfold atlas`'s arguments (the CLI's own struct, whose `options()` builds the library's).
#[allow(clippy::too_many_arguments)]
fn atlas_args(
    py: Python<'_>,
    method: &str,
    resolution: Option<u32>,
    padding: u32,
    texels_per_unit: Option<f64>,
    max_stretch: Option<f64>,
    stretch_share: f64,
    min_fill: f64,
    max_angle: Option<f64>,
    iterations: usize,
    fast_pack: bool,
    hard_angle: Option<f64>,
    (max_chart_area, max_boundary_length): (Option<f64>, Option<f64>),
    input_args: InputArgs,
) -> PyResult<AtlasArgs> {
    Ok(AtlasArgs {
        input: PathBuf::new(),
        output: PathBuf::new(),
        in_place: false,
        uv_set: 0,
        method: value::<ChartMethodArg>(py, "method", method)?,
        resolution,
        texels_per_unit,
        padding,
        max_stretch,
        stretch_share,
        min_fill,
        max_angle,
        iterations,
        fast_pack,
        hard_angle,
        max_chart_area,
        max_boundary_length,
        report: None,
        preview: None,
        quiet: true,
        input_args,
    })
}

/// `--method orbifold`'s keyword arguments as Python passes them.
struct OrbifoldKw {
    orbifold: String,
    cones: Option<Vec<u32>>,
    placement: String,
    weights: String,
    max_cones: usize,
    area_distortion: f64,
    bff_boundary: String,
    corners: Option<Vec<u32>>,
    bff_extension: String,
    bff_shift: f64,
}

/// `unfold param`'s arguments (the CLI's own struct, whose `options()` builds the library's).
#[allow(clippy::too_many_arguments)]
fn param_args(
    py: Python<'_>,
    method: &str,
    boundary: &str,
    iterations: usize,
    tol: f64,
    init: &str,
    pins: Option<(u32, u32)>,
    backend: &str,
    preconditioner: &str,
    cut: &str,
    injective: bool,
    orbifold: &OrbifoldKw,
    input_args: InputArgs,
) -> PyResult<ParamArgs> {
    // Also false for NaN.
    if tol.is_nan() || tol < 0.0 {
        return Err(invalid(py, format!("tol must be >= 0, got {tol}")));
    }
    Ok(ParamArgs {
        input: PathBuf::new(),
        output: PathBuf::new(),
        in_place: false,
        uv_set: 0,
        method: method.to_string(),
        boundary: value::<BoundaryArg>(py, "boundary", boundary)?,
        iterations,
        tol,
        init: value::<InitArg>(py, "init", init)?,
        pins,
        backend: value::<BackendArg>(py, "backend", backend)?,
        preconditioner: value::<PreconditionerArg>(py, "preconditioner", preconditioner)?,
        cut: value::<CutArg>(py, "cut", cut)?,
        injective: if injective { OnOff::On } else { OnOff::Off },
        orbifold: OrbifoldArgs {
            orbifold: value::<OrbifoldArg>(py, "orbifold", &orbifold.orbifold)?,
            cones: orbifold.cones.clone().unwrap_or_default(),
            cone_placement: value::<ConePlacementArg>(py, "cone_placement", &orbifold.placement)?,
            orbifold_weights: value::<OrbifoldWeightsArg>(
                py,
                "orbifold_weights",
                &orbifold.weights,
            )?,
            max_cones: orbifold.max_cones,
            area_distortion: orbifold.area_distortion,
            bff_boundary: value::<BffBoundaryArg>(py, "bff_boundary", &orbifold.bff_boundary)?,
            corners: orbifold.corners.clone().unwrap_or_default(),
            bff_extension: value::<BffExtensionArg>(py, "bff_extension", &orbifold.bff_extension)?,
            bff_shift: orbifold.bff_shift,
        },
        report: None,
        preview: None,
        quiet: true,
        input_args,
    })
}

/// `unfold param IN -o OUT [--report R]` itself (`unfold::cli::run_param`): see
/// `unfold_uv.param_file`.
#[pyfunction]
#[pyo3(signature = (input, output, *, report=None, method="arap", boundary="circle",
    iterations=100, tol=unfold::methods::DEFAULT_TOL, init="lscm", pins=None, backend="auto",
    preconditioner="multigrid", cut="none", injective=false, orbifold="442", cones=None,
    cone_placement="far", orbifold_weights="mean-value", max_cones=8, area_distortion=0.25,
    bff_boundary="lengths", corners=None, bff_extension="harmonic", bff_shift=0.0,
    uv_set=0, allow_outside_paths=false,
    max_faces=None, max_file_bytes=None, max_memory=None))]
#[allow(clippy::too_many_arguments)]
fn param_file(
    py: Python<'_>,
    input: PathBuf,
    output: PathBuf,
    report: Option<PathBuf>,
    method: &str,
    boundary: &str,
    iterations: usize,
    tol: f64,
    init: &str,
    pins: Option<(u32, u32)>,
    backend: &str,
    preconditioner: &str,
    cut: &str,
    injective: bool,
    orbifold: &str,
    cones: Option<Vec<u32>>,
    cone_placement: &str,
    orbifold_weights: &str,
    max_cones: usize,
    area_distortion: f64,
    bff_boundary: &str,
    corners: Option<Vec<u32>>,
    bff_extension: &str,
    bff_shift: f64,
    uv_set: u32,
    allow_outside_paths: bool,
    max_faces: Option<u64>,
    max_file_bytes: Option<u64>,
    max_memory: Option<u64>,
) -> PyResult<()> {
    let mut ia = input_args(max_faces, max_file_bytes, max_memory);
    ia.allow_outside_paths = allow_outside_paths;
    let mut args = param_args(
        py,
        method,
        boundary,
        iterations,
        tol,
        init,
        pins,
        backend,
        preconditioner,
        cut,
        injective,
        &OrbifoldKw {
            orbifold: orbifold.to_string(),
            cones,
            placement: cone_placement.to_string(),
            weights: orbifold_weights.to_string(),
            max_cones,
            area_distortion,
            bff_boundary: bff_boundary.to_string(),
            corners,
            bff_extension: bff_extension.to_string(),
            bff_shift,
        },
        ia,
    )?;
    args.input = input;
    args.output = output;
    args.report = report;
    args.uv_set = uv_set;
    run::run(py, None, |_| unfold::cli::run_param(&args).map(|_| ()))
}

/// `unfold atlas IN -o OUT [--report R]` itself (`unfold::cli::atlas_cmd`): see
/// `unfold_uv.atlas_file`.
#[pyfunction]
#[pyo3(signature = (input, output, *, report=None, method="arap", resolution=None, padding=2,
    texels_per_unit=None, max_stretch=None,
    stretch_share=unfold::atlas::build::STRETCH_SHARE, min_fill=unfold::atlas::build::MIN_FILL,
    max_angle=None, iterations=10, fast_pack=false, hard_angle=None, max_chart_area=None,
    max_boundary_length=None, uv_set=0,
    allow_outside_paths=false, max_faces=None, max_file_bytes=None, max_memory=None))]
#[allow(clippy::too_many_arguments)]
fn atlas_file(
    py: Python<'_>,
    input: PathBuf,
    output: PathBuf,
    report: Option<PathBuf>,
    method: &str,
    resolution: Option<u32>,
    padding: u32,
    texels_per_unit: Option<f64>,
    max_stretch: Option<f64>,
    stretch_share: f64,
    min_fill: f64,
    max_angle: Option<f64>,
    iterations: usize,
    fast_pack: bool,
    hard_angle: Option<f64>,
    max_chart_area: Option<f64>,
    max_boundary_length: Option<f64>,
    uv_set: u32,
    allow_outside_paths: bool,
    max_faces: Option<u64>,
    max_file_bytes: Option<u64>,
    max_memory: Option<u64>,
) -> PyResult<()> {
    let mut ia = input_args(max_faces, max_file_bytes, max_memory);
    ia.allow_outside_paths = allow_outside_paths;
    let mut args = atlas_args(
        py,
        method,
        resolution,
        padding,
        texels_per_unit,
        max_stretch,
        stretch_share,
        min_fill,
        max_angle,
        iterations,
        fast_pack,
        hard_angle,
        (max_chart_area, max_boundary_length),
        ia,
    )?;
    args.input = input;
    args.output = output;
    args.report = report;
    args.uv_set = uv_set;
    run::run(py, None, |_| unfold::cli::atlas_cmd(&args))
}

/// `unfold atlas` on arrays: see `unfold_uv.atlas`.
#[pyfunction]
#[pyo3(signature = (vertices, faces, *, method="arap", resolution=None, padding=2,
    texels_per_unit=None, max_stretch=None,
    stretch_share=unfold::atlas::build::STRETCH_SHARE, min_fill=unfold::atlas::build::MIN_FILL,
    max_angle=None, iterations=10, fast_pack=false, hard_angle=None, max_chart_area=None,
    max_boundary_length=None, max_faces=None, max_memory=None, progress=None, report=true, input=None, output=None,
    names=("vertices".to_string(), "faces".to_string())))]
#[allow(clippy::too_many_arguments)]
fn atlas<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    method: &str,
    resolution: Option<u32>,
    padding: u32,
    texels_per_unit: Option<f64>,
    max_stretch: Option<f64>,
    stretch_share: f64,
    min_fill: f64,
    max_angle: Option<f64>,
    iterations: usize,
    fast_pack: bool,
    hard_angle: Option<f64>,
    max_chart_area: Option<f64>,
    max_boundary_length: Option<f64>,
    max_faces: Option<u64>,
    max_memory: Option<u64>,
    progress: Option<Py<PyAny>>,
    report: bool,
    input: Option<String>,
    output: Option<String>,
    names: (String, String),
) -> PyResult<Bound<'py, PyDict>> {
    let args = atlas_args(
        py,
        method,
        resolution,
        padding,
        texels_per_unit,
        max_stretch,
        stretch_share,
        min_fill,
        max_angle,
        iterations,
        fast_pack,
        hard_angle,
        (max_chart_area, max_boundary_length),
        input_args(max_faces, None, max_memory),
    )?;
    let opts = args.options().py(py)?;
    let (pos, tris) = checked(
        py,
        vertices,
        faces,
        &opts.limits,
        Job::Atlas,
        (&names.0, &names.1),
    )?;
    let mesh = Mesh::from_triangles(pos, tris).py(py)?;
    let at = run::run(py, progress, |w| {
        unfold::atlas::atlas_with(&mesh, &opts, &|p| w.tell(p.stage.name(), p.done, p.total))
    })?;
    let json = if report {
        // As `unfold atlas --report` judges it: from the UVs alone.
        let q = py.detach(|| unfold::report::atlas_quality(&mesh, &at, opts.pack.padding));
        let files = (PathBuf::new(), PathBuf::new());
        let r = AtlasReport::new(&mesh, &at, &opts, max_angle, q, files, (0.0, 0.0));
        Some(report_json(&r, input.as_deref(), output.as_deref()))
    } else {
        None
    };
    let d = PyDict::new(py);
    d.set_item("uv", arrays::out2(py, &at.uv)?)?;
    d.set_item("xref", arrays::out1(py, at.xref))?;
    d.set_item("indices", arrays::out2(py, &at.triangles)?)?;
    d.set_item("chart", arrays::out1(py, at.triangle_chart))?;
    d.set_item("charts", at.charts.len())?;
    d.set_item("efficiency", at.efficiency)?;
    d.set_item("width", at.width)?;
    d.set_item("height", at.height)?;
    d.set_item("pages", at.pages)?;
    d.set_item("report", json)?;
    Ok(d)
}

/// `unfold param` on arrays: see `unfold_uv.param`.
#[pyfunction]
#[pyo3(signature = (vertices, faces, *, method="arap", boundary="circle", iterations=100,
    tol=unfold::methods::DEFAULT_TOL, init="lscm", pins=None, backend="auto",
    preconditioner="multigrid", cut="none", injective=false, orbifold="442", cones=None,
    cone_placement="far", orbifold_weights="mean-value", max_cones=8, area_distortion=0.25,
    bff_boundary="lengths", corners=None, bff_extension="harmonic", bff_shift=0.0,
    max_faces=None, max_memory=None,
    progress=None, report=true, input=None, output=None))]
#[allow(clippy::too_many_arguments)]
fn param<'py>(
    py: Python<'py>,
    vertices: &Bound<'py, PyAny>,
    faces: &Bound<'py, PyAny>,
    method: &str,
    boundary: &str,
    iterations: usize,
    tol: f64,
    init: &str,
    pins: Option<(u32, u32)>,
    backend: &str,
    preconditioner: &str,
    cut: &str,
    injective: bool,
    orbifold: &str,
    cones: Option<Vec<u32>>,
    cone_placement: &str,
    orbifold_weights: &str,
    max_cones: usize,
    area_distortion: f64,
    bff_boundary: &str,
    corners: Option<Vec<u32>>,
    bff_extension: &str,
    bff_shift: f64,
    max_faces: Option<u64>,
    max_memory: Option<u64>,
    progress: Option<Py<PyAny>>,
    report: bool,
    input: Option<String>,
    output: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let args = param_args(
        py,
        method,
        boundary,
        iterations,
        tol,
        init,
        pins,
        backend,
        preconditioner,
        cut,
        injective,
        &OrbifoldKw {
            orbifold: orbifold.to_string(),
            cones,
            placement: cone_placement.to_string(),
            weights: orbifold_weights.to_string(),
            max_cones,
            area_distortion,
            bff_boundary: bff_boundary.to_string(),
            corners,
            bff_extension: bff_extension.to_string(),
            bff_shift,
        },
        input_args(max_faces, None, max_memory),
    )?;
    let opts = args.options().py(py)?;
    let mesh = mesh_of(py, vertices, faces, &opts.limits, Job::Param)?;
    let res = run::run(py, progress, |w| {
        unfold::unwrap(&mesh, &opts, &mut |p| {
            w.tell("solve", p.iteration, p.max_iterations)
        })
    })?;
    let json = if report {
        // As `unfold param --report` writes it.
        let (m, areas) = py.detach(|| {
            let uv_mesh = res.cut_mesh.as_ref().unwrap_or(&mesh);
            let topo = Topology::new(uv_mesh);
            let frames = Frames::new(uv_mesh);
            let m = unfold::distortion::metrics(uv_mesh, &topo, &frames, &res.uv);
            let mut a = vec![0.0; topo.components.len()];
            for t in 0..uv_mesh.num_triangles() {
                a[topo.tri_component[t] as usize] += frames.area[t];
            }
            (m, a)
        });
        let files = (PathBuf::new(), PathBuf::new());
        let r = ParamReport::new(&mesh, method, &opts, &res, m, &areas, files, (0.0, 0.0));
        Some(report_json(&r, input.as_deref(), output.as_deref()))
    } else {
        None
    };
    let uv_faces: Vec<[u32; 3]> = match &res.corner_uv {
        Some(c) => c.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        None => mesh.triangles.clone(),
    };
    let d = PyDict::new(py);
    d.set_item("uv", arrays::out2(py, &res.uv)?)?;
    d.set_item("xref", arrays::out1(py, res.xref))?;
    d.set_item("uv_faces", arrays::out2(py, &uv_faces)?)?;
    d.set_item("backend", res.backend)?;
    d.set_item("fallback", res.fallback)?;
    d.set_item("report", json)?;
    Ok(d)
}

/// Three UVs per triangle: `uv` per vertex, or per corner through `uv_faces`.
fn corner_uvs(
    py: Python<'_>,
    mesh: &Mesh,
    uv: &Bound<'_, PyAny>,
    uv_faces: Option<&Bound<'_, PyAny>>,
) -> PyResult<CornerUvs> {
    match uv_faces {
        None => Ok((
            arrays::uvs(py, "uv", uv, Some((mesh.num_vertices(), "vertex")))?,
            None,
        )),
        Some(f) => {
            let uvs = arrays::uvs(py, "uv", uv, None)?;
            let n = arrays::rows(py, "uv_faces", f, ("F", 3))?;
            if n != mesh.num_triangles() {
                return Err(invalid(
                    py,
                    format!(
                        "uv_faces: expected {} rows (one per face), got {n}",
                        mesh.num_triangles()
                    ),
                ));
            }
            let tf = arrays::indices(py, "uv_faces", f, uvs.len(), "uv")?;
            Ok((uvs, Some(tf)))
        }
    }
}

/// `unfold metrics [--atlas] --json` on arrays: see `unfold_uv.metrics`.
#[pyfunction]
#[pyo3(signature = (vertices, faces, uv, *, uv_faces=None, atlas=false, min_distance=0.0))]
fn metrics(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    uv: &Bound<'_, PyAny>,
    uv_faces: Option<&Bound<'_, PyAny>>,
    atlas: bool,
    min_distance: f64,
) -> PyResult<String> {
    let limits = Limits::system();
    let mesh = mesh_of(py, vertices, faces, &limits, Job::Atlas)?;
    let (uvs, tf) = corner_uvs(py, &mesh, uv, uv_faces)?;
    run::run(py, None, |_| {
        if atlas {
            let tri_uv: Vec<[[f64; 2]; 3]> = match &tf {
                Some(tf) => tf.iter().map(|t| t.map(|v| uvs[v as usize])).collect(),
                None => (mesh.triangles.iter())
                    .map(|t| t.map(|v| uvs[v as usize]))
                    .collect(),
            };
            let q = unfold::atlas::quality::evaluate(&mesh, &tri_uv, min_distance);
            return Ok(serde_json::to_string(&q).unwrap_or_default());
        }
        // The mesh over the UV vertices (seams split), as `unfold metrics` reads a file back.
        let uv_mesh = match &tf {
            None => mesh.clone(),
            Some(tf) => {
                let mut pos = vec![[0.0; 3]; uvs.len()];
                for (t, tri) in tf.iter().enumerate() {
                    for k in 0..3 {
                        pos[tri[k] as usize] = mesh.positions[mesh.triangles[t][k] as usize];
                    }
                }
                Mesh::from_triangles(pos, tf.clone())?
            }
        };
        let topo = Topology::new(&uv_mesh);
        let frames = Frames::new(&uv_mesh);
        let m = unfold::distortion::metrics(&uv_mesh, &topo, &frames, &uvs);
        // As `unfold metrics --json`: the seams across the input's edges.
        let corner: Vec<[[f64; 2]; 3]> = match &tf {
            Some(tf) => tf.iter().map(|t| t.map(|v| uvs[v as usize])).collect(),
            None => (mesh.triangles.iter())
                .map(|t| t.map(|v| uvs[v as usize]))
                .collect(),
        };
        let seams = unfold::distortion::seams::seam_check(&Topology::new(&mesh), &corner);
        let mut j = serde_json::to_value(&m).unwrap_or_default();
        if let Some(o) = j.as_object_mut() {
            o.insert(
                "seams".into(),
                serde_json::to_value(&seams).unwrap_or_default(),
            );
        }
        Ok(j.to_string())
    })
}

/// `unfold compare --json` on arrays: see `unfold_uv.compare`.
#[pyfunction]
#[pyo3(signature = (vertices, faces, *, iterations=100, cg_tol=1e-6, preconditioner="multigrid",
    subdivide=0))]
fn compare(
    py: Python<'_>,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    iterations: usize,
    cg_tol: f32,
    preconditioner: &str,
    subdivide: u32,
) -> PyResult<String> {
    let pre: PreconditionerArg = value(py, "preconditioner", preconditioner)?;
    let limits = Limits::system();
    let mut mesh = mesh_of(py, vertices, faces, &limits, Job::Param)?;
    let opts = unfold::compare::CompareOptions {
        iterations,
        cg_tol,
        preconditioner: pre.into(),
    };
    run::run(py, None, |_| {
        for _ in 0..subdivide {
            mesh = mesh.subdivide_midpoint()?;
            limits.check_job(None, Job::Param, mesh.num_faces() as u64)?;
        }
        let topo = Topology::new(&mesh);
        unfold::mesh::validate::validate(&mesh, &topo)?;
        let ctx = unfold::gpu::GpuContext::shared(true)?;
        let p = unfold::methods::Prepared::new(mesh);
        let r = unfold::compare::compare(&p, ctx, &opts)?;
        Ok(serde_json::to_string(&r).unwrap_or_default())
    })
}

/// The GPU adapter `backend="gpu"` (software allowed) or `"auto"` would use; a `GpuError` where
/// there is none.
#[pyfunction]
#[pyo3(signature = (allow_software=true))]
fn gpu_adapter(py: Python<'_>, allow_software: bool) -> PyResult<String> {
    run::run(py, None, |_| {
        Ok(unfold::gpu::GpuContext::shared(allow_software)?.describe())
    })
}

/// A mesh file through the crate's readers: see `unfold_uv.load`.
#[pyfunction]
#[pyo3(signature = (path, *, allow_outside_paths=false, max_faces=None, max_file_bytes=None,
    max_memory=None))]
fn load<'py>(
    py: Python<'py>,
    path: PathBuf,
    allow_outside_paths: bool,
    max_faces: Option<u64>,
    max_file_bytes: Option<u64>,
    max_memory: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut ia = input_args(max_faces, max_file_bytes, max_memory);
    ia.allow_outside_paths = allow_outside_paths;
    let lo = ia.load_options();
    let (mesh, uv) = run::run(py, None, |_| {
        let mesh = unfold::mesh::io::load_with(&path, &lo)?;
        // UVs where the format holds them and every corner has one.
        let uv = match mesh.format.info().and_then(|f| f.read_uv) {
            Some(_) => unfold::mesh::io::load_uv_mesh(&mesh).ok().map(|u| {
                let tf: Vec<[u32; 3]> = (0..mesh.num_triangles())
                    .map(|t| {
                        [0, 1, 2].map(|k| {
                            mesh.triangle_corner(t, k)
                                .and_then(|j| u.mesh.face_vertices.get(j).copied())
                                .unwrap_or(0)
                        })
                    })
                    .collect();
                (u.uv, tf)
            }),
            None => None,
        };
        Ok((mesh, uv))
    })?;
    let d = PyDict::new(py);
    d.set_item("vertices", arrays::out2(py, &mesh.positions)?)?;
    d.set_item("faces", arrays::out2(py, &mesh.triangles)?)?;
    d.set_item("triangle_face", arrays::out1(py, mesh.tri_face.clone()))?;
    d.set_item("polygons", mesh.num_polygons_triangulated())?;
    d.set_item(
        "format",
        serde_json::to_value(mesh.format)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string)),
    )?;
    d.set_item("path", path.to_string_lossy().into_owned())?;
    match uv {
        Some((uv, tf)) => {
            d.set_item("uv", arrays::out2(py, &uv)?)?;
            d.set_item("uv_faces", arrays::out2(py, &tf)?)?;
        }
        None => {
            d.set_item("uv", py.None())?;
            d.set_item("uv_faces", py.None())?;
        }
    }
    Ok(d)
}

/// The bundled demo mesh (Spot's head cut to a disk, the CLI demo's): `(vertices, faces)`.
#[pyfunction]
fn demo_mesh<'py>(py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let mesh = unfold::mesh::io::parse_bytes(
        unfold::cli::DEMO_MESH,
        unfold::mesh::Format::Obj,
        Path::new("bff_spothead.obj"),
    )
    .py(py)?;
    Ok((
        arrays::out2(py, &mesh.positions)?.into_any(),
        arrays::out2(py, &mesh.triangles)?.into_any(),
    ))
}

/// A mesh with UVs through the crate's writers (atomic): see `unfold_uv.save`.
#[pyfunction]
#[pyo3(signature = (path, vertices, faces, uv, *, uv_faces=None, uv_set=0))]
fn save(
    py: Python<'_>,
    path: PathBuf,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    uv: &Bound<'_, PyAny>,
    uv_faces: Option<&Bound<'_, PyAny>>,
    uv_set: u32,
) -> PyResult<()> {
    let limits = Limits::system();
    let mesh = mesh_of(py, vertices, faces, &limits, Job::Param)?;
    let (uvs, tf) = corner_uvs(py, &mesh, uv, uv_faces)?;
    let gltf = unfold::mesh::Format::from_path(&path) == Some(unfold::mesh::Format::Gltf);
    if uv_set != 0 && !gltf {
        return Err(invalid(
            py,
            format!(
                "uv_set {uv_set}: {} is not glTF, whose format holds one UV set",
                path.display()
            ),
        ));
    }
    let corner: Option<Vec<u32>> = tf.map(|t| t.into_iter().flatten().collect());
    run::run(py, None, |_| {
        write(&mesh, &uvs, corner.as_deref(), &path, uv_set)
    })
}

fn write(
    mesh: &Mesh,
    uv: &[[f64; 2]],
    corner: Option<&[u32]>,
    path: &Path,
    uv_set: u32,
) -> unfold::Result<()> {
    if unfold::mesh::Format::from_path(path) == Some(unfold::mesh::Format::Gltf) {
        let opts = unfold::mesh::gltf::WriteOptions { uv_set };
        unfold::mesh::gltf::write_gltf_with_uv_corners_opts(mesh, uv, corner, path, &opts)
    } else {
        unfold::mesh::io::write_with_uv_corners(mesh, uv, corner, path)
    }
}

/// Every method of `param`, in the CLI's order: name, aliases, label, help, the energy a batch
/// summary reports for it (`own`, `conformal`, `arap`), and whether it has an iteration limit.
#[pyfunction]
fn methods(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for m in registry::METHODS {
        let d = PyDict::new(py);
        d.set_item("name", m.name())?;
        d.set_item("aliases", m.aliases().to_vec())?;
        d.set_item("label", m.label())?;
        d.set_item("help", m.help())?;
        use unfold::methods::spec::ReportedEnergy as R;
        d.set_item(
            "reported_energy",
            match m.reported_energy() {
                R::Own => "own",
                R::Conformal => "conformal",
                R::Arap => "arap",
            },
        )?;
        d.set_item("iterative", m.max_iterations(&Default::default()).is_some())?;
        out.append(d)?;
    }
    Ok(out)
}

/// The machine's default limits (`unfold::limits::Limits::system`).
#[pyfunction]
fn system_limits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let l = Limits::system();
    let d = PyDict::new(py);
    d.set_item("max_faces", l.max_faces)?;
    d.set_item("max_file_bytes", l.max_file_bytes)?;
    d.set_item("max_memory", l.max_memory)?;
    Ok(d)
}

/// Whether the crate was built with the GPU backend.
const GPU: bool = true;

#[pymodule]
fn _unfold(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(atlas, m)?)?;
    m.add_function(wrap_pyfunction!(check_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(param, m)?)?;
    m.add_function(wrap_pyfunction!(param_file, m)?)?;
    m.add_function(wrap_pyfunction!(atlas_file, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(gpu_adapter, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(demo_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(save, m)?)?;
    m.add_function(wrap_pyfunction!(methods, m)?)?;
    m.add_function(wrap_pyfunction!(system_limits, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_output_for, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_report_fields, m)?)?;
    m.add_function(wrap_pyfunction!(batch::batch_write_summary, m)?)?;
    m.add("BATCH_COLUMNS", unfold::batch::COLUMNS.to_vec())?;
    m.add("GPU", GPU)?;
    m.add("STRETCH_SHARE", unfold::atlas::build::STRETCH_SHARE)?;
    m.add("MIN_FILL", unfold::atlas::build::MIN_FILL)?;
    m.add("DEFAULT_TOL", unfold::methods::DEFAULT_TOL)?;
    m.add("SCHEMA_VERSION", SCHEMA_VERSION)?;
    Ok(())
}
