//! The typed JSON reports of `unfold param --report` and `unfold atlas --report`, and the part of
//! them the batch reads back ([`Summary`]). Reports carry a [`SCHEMA_VERSION`]; later fields are
//! additive, and every key path of an earlier version stays.
//!
//! Imports `unwrap`, `atlas`, `distortion`, `mesh` (types only); nothing imports it but the CLI
//! and the batch. [`InfoReport`] is `unfold info --json`; the batch's own `summary.json` is
//! `batch::BatchSummary`.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::atlas::quality::Quality;
use crate::atlas::{Atlas, AtlasOptions, ChartInfo, ChartMethod};
use crate::distortion::Metrics;
use crate::mesh::Mesh;
use crate::mesh::validate::Validation;
use crate::unwrap::{ComponentResult, UnwrapOptions, UnwrapResult};

/// The reports' schema version: 1 is the first typed one (the key paths of the untyped reports,
/// plus `schema_version`).
pub const SCHEMA_VERSION: u32 = 1;

/// Mesh counts of a report.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MeshCounts {
    pub vertices: usize,
    pub faces: usize,
    pub triangles: usize,
    /// Connected components (`param` only).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub components: Option<usize>,
    pub uv_vertices: usize,
}

/// Wall-clock seconds of `unfold param`'s phases.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct ParamTimings {
    pub load: f64,
    pub prepare: f64,
    pub setup: f64,
    pub solve: f64,
    pub write: f64,
}

/// `unfold param --report`.
#[derive(Debug, Clone, Serialize)]
pub struct ParamReport {
    pub schema_version: u32,
    pub input: PathBuf,
    pub output: PathBuf,
    /// The method's CLI name as given (an alias stays an alias).
    pub method: String,
    pub options: UnwrapOptions,
    pub backend: String,
    pub mesh: MeshCounts,
    /// Input vertex of every UV vertex (`vt` line order): the identity without a cut.
    pub xref: Vec<u32>,
    pub validation: Validation,
    /// With `--cut auto`: what the repair stage changed (all zero for a manifold mesh).
    pub repair: crate::mesh::repair::RepairReport,
    pub timings: ParamTimings,
    /// The most iterations any component ran.
    pub iterations: usize,
    /// Area-weighted energy over components after each iteration.
    pub energies: Vec<f64>,
    pub components: Vec<ComponentResult>,
    pub metrics: Metrics,
}

/// Wall-clock seconds of `unfold atlas`'s stages.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct AtlasReportTimings {
    pub load: f64,
    /// The repair stage (0 where the mesh needs none).
    pub repair: f64,
    pub segment: f64,
    pub parameterize: f64,
    pub absorb: f64,
    pub pack: f64,
    /// The atlas stages together.
    pub atlas: f64,
    pub write: f64,
}

/// The page in texels.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize)]
pub struct Page {
    pub width: u32,
    pub height: u32,
}

/// `unfold atlas --report`.
#[derive(Debug, Clone, Serialize)]
pub struct AtlasReport {
    pub schema_version: u32,
    pub input: PathBuf,
    pub output: PathBuf,
    pub method: ChartMethod,
    pub resolution: u32,
    pub padding: u32,
    /// The L2-stretch bound of a chart, if any.
    pub max_stretch: Option<f64>,
    /// The bound on a chart's 3D area, where one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_chart_area: Option<f64>,
    /// The bound on a chart's boundary length, where one was given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_boundary_length: Option<f64>,
    /// The normal cone the charts were segmented with.
    pub max_angle_degrees: f64,
    /// Whether that is the wider second cone (`--max-angle` not given; see
    /// `AtlasOptions::wide_angle`).
    pub wide_segmentation: bool,
    pub mesh: MeshCounts,
    pub page: Page,
    /// The fixed texel density asked for (texels per mesh unit), if any.
    pub texels_per_unit: Option<f64>,
    /// Pages the charts take (page k: u in [k, k + 1]).
    pub pages: u32,
    pub segmented_charts: usize,
    /// "single", or both atlases built (compact and plain) and which was kept.
    pub variant: crate::atlas::build::Variant,
    pub splits: usize,
    /// Small charts joined to a neighbour after the splits.
    pub absorbed: usize,
    /// What the repair stage changed (all zero for a manifold mesh).
    pub repair: crate::mesh::repair::RepairReport,
    pub charts: Vec<ChartInfo>,
    /// Input vertex of every UV vertex (`vt` line order).
    pub xref: Vec<u32>,
    pub triangle_chart: Vec<u32>,
    pub timings: AtlasReportTimings,
    pub quality: Quality,
}

impl ParamReport {
    /// The report of `res`, the unwrap of `mesh` by `method` (its CLI name as given) with
    /// `opts`, judged `metrics` on the UV mesh whose components have 3D areas `areas`; `files`
    /// are the input and output, `seconds` the load and write times.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        mesh: &Mesh,
        method: &str,
        opts: &UnwrapOptions,
        res: &UnwrapResult,
        metrics: Metrics,
        areas: &[f64],
        files: (PathBuf, PathBuf),
        seconds: (f64, f64),
    ) -> ParamReport {
        ParamReport {
            schema_version: SCHEMA_VERSION,
            input: files.0,
            output: files.1,
            method: method.to_string(),
            options: opts.clone(),
            backend: res.backend.clone(),
            mesh: MeshCounts {
                vertices: mesh.num_vertices(),
                faces: mesh.num_faces(),
                triangles: mesh.num_triangles(),
                components: Some(res.components.len()),
                uv_vertices: res.uv.len(),
            },
            xref: res.xref.clone(),
            validation: res.validation.clone(),
            repair: res.repair.clone(),
            timings: ParamTimings {
                load: seconds.0,
                prepare: res.timings.prepare,
                setup: res.timings.setup,
                solve: res.timings.solve,
                write: seconds.1,
            },
            iterations: res.iterations(),
            energies: res.energies(areas),
            components: res.components.clone(),
            metrics,
        }
    }
}

impl AtlasReport {
    /// The report of `at`, the atlas of `mesh` built with `opts` (`max_angle`: the cone asked
    /// for, `None` for the default), judged `quality` ([`atlas_quality`]); `files` are the
    /// input and output, `seconds` the load and write times.
    pub fn new(
        mesh: &Mesh,
        at: &Atlas,
        opts: &AtlasOptions,
        max_angle: Option<f64>,
        quality: Quality,
        files: (PathBuf, PathBuf),
        seconds: (f64, f64),
    ) -> AtlasReport {
        AtlasReport {
            schema_version: SCHEMA_VERSION,
            input: files.0,
            output: files.1,
            method: opts.method,
            resolution: at.width.max(at.height),
            padding: opts.pack.padding,
            max_stretch: opts.max_stretch,
            max_chart_area: opts.max_chart_area,
            max_boundary_length: opts.max_boundary_length,
            max_angle_degrees: if at.wide {
                crate::atlas::build::WIDE_ANGLE
            } else {
                max_angle.unwrap_or(crate::atlas::charts::MAX_ANGLE)
            },
            wide_segmentation: at.wide,
            mesh: MeshCounts {
                vertices: mesh.num_vertices(),
                faces: mesh.num_faces(),
                triangles: mesh.num_triangles(),
                components: None,
                uv_vertices: at.uv.len(),
            },
            page: Page {
                width: at.width,
                height: at.height,
            },
            texels_per_unit: opts.pack.texels_per_unit,
            pages: at.pages,
            segmented_charts: at.segmented,
            variant: at.variant,
            splits: at.splits,
            absorbed: at.absorbed,
            repair: at.repair.clone(),
            charts: at.charts.clone(),
            xref: at.xref.clone(),
            triangle_chart: at.triangle_chart.clone(),
            timings: AtlasReportTimings {
                load: seconds.0,
                repair: at.timings.repair,
                segment: at.timings.segment,
                parameterize: at.timings.parameterize,
                absorb: at.timings.absorb,
                pack: at.timings.pack,
                atlas: at.timings.total,
                write: seconds.1,
            },
            quality,
        }
    }
}

/// The atlas `at` of `mesh` judged from its UVs alone ([`crate::atlas::quality::evaluate`]),
/// charts nearer than `padding` texels counted as too close.
pub fn atlas_quality(mesh: &Mesh, at: &Atlas, padding: u32) -> Quality {
    let tri_uv: Vec<[[f64; 2]; 3]> = (at.triangles.iter())
        .map(|t| t.map(|v| at.uv[v as usize]))
        .collect();
    let side = at.width.max(at.height) as f64;
    crate::atlas::quality::evaluate(mesh, &tri_uv, padding as f64 / side)
}

/// The energies and flip count a summary reads from `metrics` (param) or `quality` (atlas).
#[derive(Debug, Clone, Copy, Default, Deserialize)]
pub struct SummaryEnergies {
    pub arap: Option<f64>,
    pub conformal: Option<f64>,
    pub flipped: Option<u64>,
}

/// What `unfold batch` reads back from a child's report of either kind.
#[derive(Debug, Clone, Default, Deserialize)]
pub struct Summary {
    #[serde(default)]
    pub schema_version: Option<u32>,
    pub mesh: Option<MeshCounts>,
    pub method: Option<String>,
    #[serde(default)]
    pub energies: Vec<f64>,
    pub metrics: Option<SummaryEnergies>,
    pub quality: Option<SummaryEnergies>,
}

/// `unfold info --json`: counts, topology and the validation verdict of a mesh.
#[derive(Debug, Clone, Serialize)]
pub struct InfoReport<'a> {
    pub schema_version: u32,
    pub file: &'a std::path::Path,
    pub format: crate::mesh::Format,
    /// glTF inputs: meshes, primitives, nodes, materials, morph targets, attributes.
    pub gltf: Option<crate::mesh::io::gltf::Description>,
    pub vertices: usize,
    pub faces: usize,
    pub triangles: usize,
    pub polygons_triangulated: usize,
    pub unreferenced_vertices: usize,
    pub edges: usize,
    pub euler_characteristic: i64,
    pub components: &'a [crate::mesh::topology::Component],
    /// Vertex count of each boundary loop.
    pub boundary_loops: Vec<usize>,
    pub non_manifold_edges: usize,
    pub non_manifold_vertices: usize,
    pub orientation_flips: usize,
    /// Triangles on the same three vertices as an earlier one (either winding).
    pub duplicate_triangles: usize,
    /// Triangles of zero 3D area (a repeated index included).
    pub zero_area_triangles: usize,
    /// Faces that repeat a vertex index.
    pub faces_with_repeated_vertex: usize,
    /// Triangles of non-zero area with an angle under 1° or over 179° (needles and caps).
    pub sliver_triangles: usize,
    /// What `unfold atlas` would repair ([`crate::mesh::repair`]).
    pub repair: crate::mesh::repair::RepairReport,
    pub manifold: bool,
    pub valid: bool,
    pub error: Option<String>,
}
