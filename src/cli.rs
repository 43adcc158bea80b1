//! The `unfold` command line: `param`, `atlas`, `info`, `metrics`, `render`, `compare`, `batch`,
//! and a demo with no arguments. Its `--method` values, help and labels come from
//! [`crate::methods::registry`]; its JSON outputs are the typed [`crate::report`]s.
//!
//! Imports every module it drives (unwrap, atlas, report, render, batch, compare and gpu with
//! the `gpu` feature, methods, mesh, distortion, geometry, error); nothing imports it but
//! `main.rs`.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Parser, Subcommand, ValueEnum};

use crate::distortion;
use crate::error::{Error, Result, Shown};
use crate::geometry::Frames;
use crate::mesh::{Mesh, Topology, io};
use crate::methods::DEFAULT_TOL;
use crate::methods::registry;
use crate::methods::tutte::TutteWeights;
use crate::report::{AtlasReport, ParamReport};
mod files;
mod info;
mod orbifold_args;
use files::write_output;
pub use files::{InputArgs, TIMEOUT_EXIT};
use info::info;
pub use orbifold_args::{
    BffBoundaryArg, BffExtensionArg, ConePlacementArg, OrbifoldArg, OrbifoldArgs,
    OrbifoldWeightsArg,
};

use crate::unwrap::{
    ArapOptions, Backend, Boundary, CutMode, Init, Method, Progress, UnwrapOptions, UnwrapResult,
    unwrap,
};

/// The demo mesh: Spot's head, cut to a disk (Keenan Crane, public domain; via
/// boundary-first-flattening, MIT). See assets/LICENSES.md.
pub const DEMO_MESH: &[u8] = include_bytes!("../assets/bff_spothead.obj");

#[derive(Parser, Debug)]
#[command(
    name = "unfold",
    version,
    about = "Flatten triangle meshes to the plane (UV parameterization)."
)]
#[command(
    after_help = "With no command, unwraps the bundled demo mesh with ARAP and writes unfold-demo.obj and its preview unfold-demo.png."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Compute a UV map and write the mesh with UVs (OBJ).
    Param(ParamArgs),
    /// Print topology and validation of a mesh.
    Info {
        mesh: PathBuf,
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        input: InputArgs,
    },
    /// Run ARAP on the CPU reference and on the GPU from one start map and report how far
    /// apart they are, stage by stage (exit 1 when outside the tolerances).
    Compare {
        mesh: PathBuf,
        /// The method to compare (ARAP, the one method with a GPU path).
        #[arg(long, default_value = "arap", value_parser = ["arap"])]
        method: String,
        #[arg(long, default_value_t = 100)]
        iterations: usize,
        /// Midpoint-subdivide the mesh this many times first (benchmarks of large meshes).
        #[arg(long, default_value_t = 0)]
        subdivide: u32,
        /// The GPU CG's relative residual target, ‖r‖ ≤ tol ‖b‖ (default 1e-6).
        #[arg(long, default_value_t = 1e-6)]
        cg_tol: f32,
        /// The GPU CG's preconditioner.
        #[arg(long, value_enum, default_value_t = PreconditionerArg::Multigrid)]
        preconditioner: PreconditionerArg,
        #[arg(long)]
        json: bool,
    },
    /// Measure the GPU's cost of a dependent dispatch, of an empty indirect one, and its
    /// streaming bandwidth: the figures of the cost model (`compare`'s `projected`,
    /// `scripts/gpu-cost.py --dispatch-us --bandwidth-tbs`).
    Probe {
        /// MiB of each of the bandwidth test's two arrays (capped by the largest binding).
        #[arg(long, default_value_t = 256)]
        mib: u64,
        #[arg(long)]
        json: bool,
    },
    /// Print distortion and injectivity metrics of a mesh with UVs (OBJ with vt).
    Metrics {
        mesh: PathBuf,
        #[arg(long)]
        json: bool,
        /// Judge the UVs as an atlas instead: charts, overlaps, spacing, packing efficiency,
        /// ARAP energy at the best uniform scale, stretch (`unfold::atlas::quality`).
        #[arg(long)]
        atlas: bool,
        /// With --atlas: charts nearer than this (UV units) count as too close.
        #[arg(long, default_value_t = 0.0)]
        min_distance: f64,
        #[command(flatten)]
        input: InputArgs,
    },
    /// Build a texture atlas: charts, cut to disks, flattened, split until valid, packed.
    Atlas(AtlasArgs),
    /// Draw the UV layout of an OBJ with `vt` to a PNG: [0,1]² when the UVs are inside it,
    /// else their bounding box; v up; flipped triangles magenta with a marker.
    Render(RenderArgs),
    /// Run `param` or `atlas` on every mesh of a folder, each in its own process, going on
    /// past bad files; writes OUT_DIR/summary.csv and summary.json; exits 1 if any failed.
    Batch(BatchArgs),
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum BatchModeArg {
    Param,
    Atlas,
}

#[derive(clap::Args, Debug)]
pub struct BatchArgs {
    /// Folder of meshes (.obj, .off, .ply, .gltf, .glb; not recursive).
    pub input_dir: PathBuf,
    /// Folder for the outputs (same file names), their reports (NAME.report.json) and the
    /// summary; must not be the input folder.
    pub output_dir: PathBuf,
    /// Run `unfold param` or `unfold atlas` on each mesh.
    #[arg(long, value_enum, default_value_t = BatchModeArg::Param)]
    pub mode: BatchModeArg,
    /// Files processed at once (each run uses every core itself).
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Stop a file's run after this many seconds (the child process is killed).
    #[arg(long)]
    pub timeout: Option<f64>,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
    /// Options of every run, as for `unfold param` or `unfold atlas` (for example
    /// `--method lscm` or `--resolution 2048`); `-o` and `--report` are the batch's.
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub options: Vec<String>,
}

/// Fill colours of `unfold render`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorArg {
    /// One colour per chart (connected component in UV).
    Chart,
    /// Sander et al. 2001 L2 stretch sqrt((1/s1² + 1/s2²)/2) of the surface-to-UV map scaled
    /// to equal total area (1: isometric).
    Stretch,
    /// Quasi-conformal distortion s1/s2 (1: conformal).
    Conformal,
    /// log2(s1·s2) at equal total area: UV over 3D area, diverging around 0.
    Area,
}

impl ColorArg {
    fn coloring(self) -> crate::render::Coloring {
        use crate::render::{Coloring, Heat};
        match self {
            ColorArg::Chart => Coloring::Chart,
            ColorArg::Stretch => Coloring::Heat(Heat::Stretch),
            ColorArg::Conformal => Coloring::Heat(Heat::Conformal),
            ColorArg::Area => Coloring::Heat(Heat::Area),
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Input OBJ with texture coordinates (`vt` on every face corner).
    pub input: PathBuf,
    /// Output PNG.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image side in pixels (16 to 8192).
    #[arg(long, default_value_t = crate::render::DEFAULT_SIZE)]
    pub size: u32,
    /// Fill colours; heat maps (stretch, conformal, area; singular values s1 >= s2 of each
    /// triangle's surface-to-UV Jacobian) get a colour bar with their range.
    #[arg(long, value_enum, default_value_t = ColorArg::Chart)]
    pub color: ColorArg,
    #[command(flatten)]
    pub input_args: InputArgs,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ChartMethodArg {
    Lscm,
    Arap,
}

#[derive(clap::Args, Debug)]
pub struct AtlasArgs {
    /// Input mesh (.obj, .off, .ply, .gltf or .glb); any manifold-edged mesh: closed, any
    /// genus, many components.
    pub input: PathBuf,
    /// Output mesh, format by extension (.obj, .ply, .gltf, .glb), per-corner UVs.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Allow the output to be the input file (replaced atomically once the result is written).
    #[arg(long)]
    pub in_place: bool,
    /// glTF output: write the UVs as TEXCOORD_<N> (replaced if the input has it); other
    /// formats hold one UV set (N = 0).
    #[arg(long, default_value_t = 0)]
    pub uv_set: u32,
    /// How each chart is flattened (ARAP starts from LSCM, from BFF on disks of 40k vertices or more).
    #[arg(long, value_enum, default_value_t = ChartMethodArg::Arap)]
    pub method: ChartMethodArg,
    /// Texels along the page's side [default: 1024; with --texels-per-unit alone, the
    /// smallest page that holds every chart].
    #[arg(long)]
    pub resolution: Option<u32>,
    /// Texels per mesh unit, fixed, instead of the densest packing that fits the page; with
    /// --resolution, charts that do not fit go on to further pages (page k: u in [k, k+1]).
    #[arg(long)]
    pub texels_per_unit: Option<f64>,
    /// Empty texels kept between charts.
    #[arg(long, default_value_t = 2)]
    pub padding: u32,
    /// Split charts whose L2 stretch (Sander et al. 2001; 1 for an isometry) exceeds this.
    #[arg(long)]
    pub max_stretch: Option<f64>,
    /// Split charts whose share of the atlas's stretch, (chart area / area)·(L2² − 1), exceeds
    /// this (`inf`: never).
    #[arg(long, default_value_t = crate::atlas::build::STRETCH_SHARE)]
    pub stretch_share: f64,
    /// Split charts of more than 5% of the area that fill less than this fraction of their
    /// minimum-area bounding rectangle (higher: more charts, tighter packing; 0: never).
    #[arg(long, default_value_t = crate::atlas::build::MIN_FILL)]
    pub min_fill: f64,
    /// Largest angle (degrees) between a face normal and its chart's mean normal [default: 75;
    /// meshes of up to 20k triangles whose atlas has 2 to 8 charts also try 90, kept where
    /// it gives no more charts and packs tighter].
    #[arg(long)]
    pub max_angle: Option<f64>,
    /// ARAP iterations per chart (with --method arap).
    #[arg(long, default_value_t = 10)]
    pub iterations: usize,
    /// Place charts by bounding rectangles (MaxRects): faster, looser.
    #[arg(long)]
    pub fast_pack: bool,
    /// Hard edges: no chart crosses an edge whose faces' normals part by more than this
    /// (degrees). Faces of different materials never share a chart in any case.
    #[arg(long, value_name = "DEGREES")]
    pub hard_angle: Option<f64>,
    /// Halve charts whose 3D area exceeds this (mesh units², as xatlas's maxChartArea).
    #[arg(long, value_name = "AREA")]
    pub max_chart_area: Option<f64>,
    /// Halve charts whose boundary (3D length, holes and seams included) exceeds this (mesh
    /// units, as xatlas's maxBoundaryLength).
    #[arg(long, value_name = "LENGTH")]
    pub max_boundary_length: Option<f64>,
    /// Write a JSON report here (charts, xref, timings, quality).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also draw the atlas (one colour per chart) to this PNG (1024 px).
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// No summary line.
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub input_args: InputArgs,
}

/// `--method`'s values and their help, from the registry.
fn method_values() -> clap::builder::PossibleValuesParser {
    let mut values = Vec::new();
    for m in registry::METHODS {
        values.push(clap::builder::PossibleValue::new(m.name()).help(m.help()));
        for &alias in m.aliases() {
            let help = format!("the same as {}", m.name());
            values.push(clap::builder::PossibleValue::new(alias).help(help));
        }
    }
    clap::builder::PossibleValuesParser::new(values)
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum InitArg {
    Lscm,
    TutteUniform,
    TutteCotan,
    TutteMvc,
    TutteFloater,
    TutteRelaxed,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum CutArg {
    /// Components must be disks already.
    None,
    /// Cut every component to a disk first (closed, higher genus, several boundary loops).
    Auto,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// The f64 reference.
    Cpu,
    /// The GPU (wgpu); software adapters accepted; a GPU failure is an error.
    Gpu,
    /// A hardware GPU when one exists, else the CPU; falls back to the CPU if the GPU fails.
    Auto,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum PreconditionerArg {
    /// Diagonal scaling, fused into the CG's vector updates.
    Jacobi,
    /// One smoothed-aggregation V-cycle, built once on the CPU (flexible CG).
    Multigrid,
}

impl From<PreconditionerArg> for crate::backend::Preconditioner {
    fn from(p: PreconditionerArg) -> Self {
        match p {
            PreconditionerArg::Jacobi => crate::backend::Preconditioner::Jacobi,
            PreconditionerArg::Multigrid => crate::backend::Preconditioner::Multigrid,
        }
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum BoundaryArg {
    Circle,
    Square,
}

#[derive(clap::Args, Debug)]
pub struct ParamArgs {
    /// Input mesh (.obj, .off, .ply, .gltf or .glb).
    pub input: PathBuf,
    /// Output mesh, format by extension (.obj: the input's lines with `vt` added and `f`
    /// rewritten; .ply; .gltf/.glb: the input's glTF with a UV set added).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Allow the output to be the input file (replaced atomically once the result is written).
    #[arg(long)]
    pub in_place: bool,
    /// glTF output: write the UVs as TEXCOORD_<N> (replaced if the input has it); other
    /// formats hold one UV set (N = 0).
    #[arg(long, default_value_t = 0)]
    pub uv_set: u32,
    /// The method (`unfold::methods::registry`).
    #[arg(long, default_value = "arap", value_parser = method_values())]
    pub method: String,
    /// Boundary curve of Tutte maps.
    #[arg(long, value_enum, default_value_t = BoundaryArg::Circle)]
    pub boundary: BoundaryArg,
    /// Maximum iterations of ARAP and SLIM.
    #[arg(long, default_value_t = 100)]
    pub iterations: usize,
    /// Stop ARAP or SLIM when the relative energy decrease falls below this; 0 runs every
    /// iteration.
    #[arg(long, default_value_t = DEFAULT_TOL)]
    pub tol: f64,
    /// Start map of ARAP.
    #[arg(long, value_enum, default_value_t = InitArg::Lscm)]
    pub init: InitArg,
    /// LSCM pins `i,j` (0-based vertex indices): i at (0,0), j at (d,0).
    #[arg(long, value_parser = parse_pins)]
    pub pins: Option<(u32, u32)>,
    /// Where ARAP iterations run.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// The GPU CG's preconditioner (the CPU factors the system instead).
    #[arg(long, value_enum, default_value_t = PreconditionerArg::Multigrid)]
    pub preconditioner: PreconditionerArg,
    /// Cut components that are not disks to disks first (seams duplicate UVs only).
    #[arg(long, value_enum, default_value_t = CutArg::None)]
    pub cut: CutArg,
    /// ARAP: where the map flips a triangle or overlaps its boundary, minimise ARAP with a
    /// vanishing barrier and a scaffold instead (bijective; `--injective` alone means on).
    #[arg(long, value_enum, default_value_t = OnOff::Off, num_args = 0..=1, default_missing_value = "on")]
    pub injective: OnOff,
    #[command(flatten)]
    pub orbifold: OrbifoldArgs,
    /// Write a JSON report here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Also draw the UV layout, coloured by L2 stretch, to this PNG (1024 px).
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// No progress bar or summary.
    #[arg(short, long)]
    pub quiet: bool,
    #[command(flatten)]
    pub input_args: InputArgs,
}

fn parse_pins(s: &str) -> std::result::Result<(u32, u32), String> {
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected i,j, got '{s}'"))?;
    let p = |x: &str| {
        x.trim()
            .parse::<u32>()
            .map_err(|e| format!("bad vertex index '{x}': {e}"))
    };
    Ok((p(a)?, p(b)?))
}

fn tutte_of(m: InitArg) -> Option<TutteWeights> {
    match m {
        InitArg::Lscm => None,
        InitArg::TutteUniform => Some(TutteWeights::Uniform),
        InitArg::TutteCotan => Some(TutteWeights::Cotan),
        InitArg::TutteMvc => Some(TutteWeights::MeanValue),
        InitArg::TutteFloater => Some(TutteWeights::Floater),
        InitArg::TutteRelaxed => Some(TutteWeights::Relaxed),
    }
}

impl ParamArgs {
    /// The library's options; an unknown `method` is an error.
    pub fn options(&self) -> Result<UnwrapOptions> {
        let method = registry::method(&self.method)
            .ok_or_else(|| Error::Invalid(format!("unknown method '{}'", self.method)))?;
        Ok(UnwrapOptions {
            method,
            boundary: match self.boundary {
                BoundaryArg::Circle => Boundary::Circle,
                BoundaryArg::Square => Boundary::Square,
            },
            init: tutte_of(self.init).map(Init::Tutte).unwrap_or(Init::Lscm),
            arap: ArapOptions {
                iterations: self.iterations,
                tol: self.tol,
                fixed_vertex: None,
                preconditioner: self.preconditioner.into(),
                injective: self.injective == OnOff::On,
            },
            slim: crate::methods::slim::SlimOptions {
                iterations: self.iterations,
                tol: self.tol,
            },
            pins: self.pins,
            backend: match self.backend {
                BackendArg::Cpu => Backend::Cpu,
                BackendArg::Gpu => Backend::Gpu,
                BackendArg::Auto => Backend::Auto,
            },
            cut: match self.cut {
                CutArg::None => CutMode::None,
                CutArg::Auto => CutMode::Auto,
            },
            orbifold: self.orbifold.options(),
            limits: self.input_args.limits(),
        })
    }
}

/// Runs the CLI; returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let armed = match &cli.command {
        Some(Command::Param(a)) => a.input_args.arm(&a.input),
        Some(Command::Atlas(a)) => a.input_args.arm(&a.input),
        Some(Command::Render(a)) => a.input_args.arm(&a.input),
        Some(Command::Info { mesh, input, .. } | Command::Metrics { mesh, input, .. }) => {
            input.arm(mesh)
        }
        _ => Ok(()),
    };
    if let Err(e) = armed {
        eprintln!(
            "unfold: error: {}",
            crate::error::escape_controls(&e.to_string())
        );
        return 1;
    }
    let r = match cli.command {
        None => demo(),
        Some(Command::Param(a)) => run_param(&a).map(|_| ()),
        Some(Command::Info { mesh, json, input }) => info(&mesh, json, &input.load_options()),
        Some(Command::Metrics {
            mesh,
            json,
            atlas: false,
            input,
            ..
        }) => metrics_cmd(&mesh, json, &input.load_options()),
        Some(Command::Metrics {
            mesh,
            json,
            min_distance,
            input,
            ..
        }) => atlas_metrics_cmd(&mesh, min_distance, json, &input.load_options()),
        Some(Command::Atlas(a)) => atlas_cmd(&a),
        Some(Command::Render(a)) => render_cmd(&a),
        Some(Command::Batch(a)) => batch_cmd(&a),
        Some(Command::Compare {
            mesh,
            iterations,
            subdivide,
            cg_tol,
            preconditioner,
            json,
            ..
        }) => {
            #[cfg(feature = "gpu")]
            let r = compare_cmd(
                &mesh,
                &crate::compare::CompareOptions {
                    iterations,
                    cg_tol,
                    preconditioner: preconditioner.into(),
                },
                subdivide,
                json,
            );
            #[cfg(not(feature = "gpu"))]
            let r = {
                let _ = (mesh, iterations, cg_tol, preconditioner, subdivide, json);
                Err(crate::backend::select::no_gpu_feature())
            };
            r
        }
        Some(Command::Probe { mib, json }) => {
            #[cfg(feature = "gpu")]
            let r = probe_cmd(mib, json);
            #[cfg(not(feature = "gpu"))]
            let r = {
                let _ = (mib, json);
                Err(crate::backend::select::no_gpu_feature())
            };
            r
        }
    };
    match r {
        Ok(()) => 0,
        // One line, whatever the names in the message hold.
        Err(e) => {
            eprintln!(
                "unfold: error: {}",
                crate::error::escape_controls(&e.to_string())
            );
            1
        }
    }
}

/// `unfold param`: returns the result for callers (the demo prints a summary).
pub fn run_param(a: &ParamArgs) -> Result<(Mesh, UnwrapResult, distortion::Metrics)> {
    if !(a.tol >= 0.0) {
        return Err(Error::Invalid(format!("--tol must be >= 0, got {}", a.tol)));
    }
    let t_load = Instant::now();
    let mesh = io::load_with(&a.input, &a.input_args.load_options())?;
    let load = t_load.elapsed().as_secs_f64();
    let opts = a.options()?;
    let spec = registry::spec(opts.method)?;
    let max_iterations = spec.max_iterations(&opts);
    let show_bar = !a.quiet && std::io::stderr().is_terminal() && max_iterations.is_some();
    let bar = show_bar.then(|| {
        let b = indicatif::ProgressBar::new(max_iterations.unwrap_or(0) as u64);
        let label = spec.label();
        b.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{{spinner}} {label} [{{bar:30}}] {{pos}}/{{len}} {{msg}}"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let mut cb = |p: &Progress| {
        if let Some(b) = &bar {
            b.set_position(p.iteration as u64);
            b.set_message(format!(
                "E={:.6} (component {}/{})",
                p.energy,
                p.component + 1,
                p.components
            ));
        }
        true
    };
    let res = unwrap(&mesh, &opts, &mut cb)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // After a cut the UVs belong to the cut mesh (same triangles, seam vertices doubled).
    let uv_mesh = res.cut_mesh.as_ref().unwrap_or(&mesh);
    let topo = Topology::new(uv_mesh);
    let frames = Frames::new(uv_mesh);
    let m = distortion::metrics(uv_mesh, &topo, &frames, &res.uv);
    let t_write = Instant::now();
    write_output(
        &mesh,
        &res.uv,
        res.corner_uv.as_deref(),
        &a.output,
        a.in_place,
        a.uv_set,
    )?;
    let write = t_write.elapsed().as_secs_f64();
    if let Some(p) = &a.preview {
        let opts = crate::render::RenderOptions {
            coloring: crate::render::Coloring::Heat(crate::render::Heat::Stretch),
            ..Default::default()
        };
        crate::render::write_png(&crate::render::render_uv(uv_mesh, &res.uv, &opts)?, p)?;
    }
    if let Some(r) = &a.report {
        let areas = component_areas(uv_mesh, &topo, &frames);
        let files = (a.input.clone(), a.output.clone());
        let report = ParamReport::new(
            &mesh,
            &a.method,
            &opts,
            &res,
            m.clone(),
            &areas,
            files,
            (load, write),
        );
        write_json(r, &report)?;
    }
    if !a.quiet && opts.method == Method::Slim {
        eprintln!("unfold: backend: {} (SLIM runs on the CPU)", res.backend);
    }
    if !a.quiet && opts.method == Method::Arap {
        eprintln!("unfold: backend: {}", res.backend);
        if a.backend == BackendArg::Auto
            && res.fallback.is_none()
            && !res.backend.starts_with("gpu")
        {
            #[cfg(feature = "gpu")]
            {
                if let Err(e) = crate::gpu::GpuContext::shared(crate::gpu::software_allowed()) {
                    eprintln!("unfold: note: auto chose the CPU: {e}");
                }
            }
            #[cfg(not(feature = "gpu"))]
            eprintln!("unfold: note: auto chose the CPU: built without the `gpu` feature");
        }
    }
    if !a.quiet
        && let Some(f) = &res.fallback
    {
        eprintln!("unfold: note: {f}");
    }
    if !a.quiet {
        let iters = res.iterations();
        eprintln!(
            "unfold: {} on {} ({} triangles, {} component{}), backend {}: {} iterations, ARAP energy {:.6}, conformal {:.3e}{}, {} flipped, {:.3} s -> {}",
            a.method,
            a.input.display(),
            mesh.num_triangles(),
            res.components.len(),
            if res.components.len() == 1 { "" } else { "s" },
            res.backend,
            iters,
            m.arap_energy,
            m.conformal,
            match m.symmetric_dirichlet {
                Some(e) if opts.method == Method::Slim => format!(", symmetric Dirichlet {e:.6}"),
                _ => String::new(),
            },
            m.flipped,
            res.timings.prepare + res.timings.setup + res.timings.solve,
            a.output.display()
        );
        let clamped: usize = res.components.iter().map(|c| c.clamped_triangles).sum();
        if clamped > 0 {
            eprintln!(
                "unfold: note: cotangent weights of {clamped} near-degenerate triangles were clamped"
            );
        }
        if res.validation.polygons_triangulated > 0 {
            eprintln!(
                "unfold: note: {} polygons were triangulated (the output keeps them as polygons)",
                res.validation.polygons_triangulated
            );
        }
        if res.validation.unreferenced > 0 {
            eprintln!(
                "unfold: note: {} unreferenced vertices got UV (0, 0)",
                res.validation.unreferenced
            );
        }
    }
    Ok((mesh, res, m))
}

fn component_areas(mesh: &Mesh, topo: &Topology, frames: &Frames) -> Vec<f64> {
    let mut a = vec![0.0; topo.components.len()];
    for t in 0..mesh.num_triangles() {
        a[topo.tri_component[t] as usize] += frames.area[t];
    }
    a
}

/// Writes pretty JSON atomically (the CLI's and the batch's reports).
pub use crate::mesh::io::write_json;

fn demo() -> Result<()> {
    let dir = std::env::temp_dir().join(format!("unfold-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let input = dir.join("bff_spothead.obj");
    std::fs::write(&input, DEMO_MESH).map_err(|e| Error::io(&input, e))?;
    let args = ParamArgs {
        input: input.clone(),
        output: PathBuf::from("unfold-demo.obj"),
        method: "arap".into(),
        boundary: BoundaryArg::Circle,
        iterations: 100,
        tol: DEFAULT_TOL,
        init: InitArg::Lscm,
        pins: None,
        report: None,
        preview: Some(PathBuf::from("unfold-demo.png")),
        in_place: false,
        uv_set: 0,
        quiet: true,
        backend: BackendArg::Auto,
        preconditioner: PreconditionerArg::Multigrid,
        cut: CutArg::None,
        injective: OnOff::Off,
        orbifold: OrbifoldArgs::default(),
        input_args: InputArgs::default(),
    };
    let r = run_param(&args);
    let _ = std::fs::remove_dir_all(&dir);
    let (mesh, res, m) = r?;
    let iters = res.iterations();
    println!(
        "unfold demo: bundled mesh bff_spothead ({} vertices, {} triangles)",
        mesh.num_vertices(),
        mesh.num_triangles()
    );
    println!("  method     ARAP from LSCM, backend {}", res.backend);
    println!("  iterations {iters}");
    println!("  energy     {:.6} (ARAP, area-weighted)", m.arap_energy);
    println!("  flipped    {}", m.flipped);
    println!(
        "  time       {:.3} s (setup {:.3} s, iterations {:.3} s)",
        res.timings.prepare + res.timings.setup + res.timings.solve,
        res.timings.prepare + res.timings.setup,
        res.timings.solve
    );
    let here = std::env::current_dir().unwrap_or_default();
    println!("  wrote      {}", Shown(&here.join("unfold-demo.obj")));
    println!(
        "  preview    {} (the UV layout, coloured by L2 stretch)",
        Shown(&here.join("unfold-demo.png"))
    );
    Ok(())
}

fn metrics_cmd(path: &Path, as_json: bool, load: &io::LoadOptions) -> Result<()> {
    let mesh = io::load_with(path, load)?;
    let uvm = io::load_uv_mesh(&mesh)?;
    let topo = Topology::new(&uvm.mesh);
    let frames = Frames::new(&uvm.mesh);
    let m = distortion::metrics(&uvm.mesh, &topo, &frames, &uvm.uv);
    // Seams: across the position mesh's edges, where the two sides' UVs differ.
    let seams = distortion::seams::seam_check(&Topology::new(&mesh), &corner_uvs(&mesh)?);
    if as_json {
        let mut j = serde_json::to_value(&m).unwrap_or_default();
        if let Some(o) = j.as_object_mut() {
            o.insert(
                "seams".into(),
                serde_json::to_value(&seams).unwrap_or_default(),
            );
        }
        println!("{}", serde_json::to_string_pretty(&j).unwrap_or_default());
        return Ok(());
    }
    let opt = |x: Option<f64>| {
        x.map(|v| format!("{v:.6}"))
            .unwrap_or_else(|| "inf (flipped triangles)".into())
    };
    println!("{}", path.display());
    println!(
        "  triangles {}  flipped {}  degenerate {}",
        m.triangles, m.flipped, m.degenerate
    );
    println!("  ARAP                {:.6}", m.arap_energy);
    println!("  conformal (LSCM)    {:.6e}", m.conformal);
    println!("  MIPS                {}", opt(m.mips));
    println!("  AMIPS               {}", opt(m.amips));
    println!("  symmetric Dirichlet {}", opt(m.symmetric_dirichlet));
    println!(
        "  area distortion     {:.6}  at the best scale {:.6}",
        m.area_distortion, m.area_distortion_best_scale
    );
    println!(
        "  stretch max s1 {:.6}  min s2 {:.6}",
        m.max_sigma, m.min_singular
    );
    println!("  UV area {:.6}  3D area {:.6}", m.uv_area, m.area_3d);
    println!(
        "  local injectivity: {} interior and {} boundary vertices wind wrongly",
        m.local_injectivity.bad_interior, m.local_injectivity.bad_boundary
    );
    println!("  boundary crossings  {}", m.boundary_crossings);
    println!(
        "  seams {} segments, {} edges, largest mismatch {:.3e} of the UV diagonal",
        seams.segments, seams.edges, seams.max_mismatch
    );
    Ok(())
}

/// Per-triangle corner UVs of an OBJ with `vt`, over `mesh`'s own triangles (the UV mesh
/// keeps the faces and their corners, not necessarily the fans).
fn corner_uvs(mesh: &Mesh) -> Result<Vec<[[f64; 2]; 3]>> {
    let uvm = io::load_uv_mesh(mesh)?;
    Ok(mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(t, _)| {
            [0, 1, 2].map(|k| {
                mesh.triangle_corner(t, k)
                    .and_then(|j| uvm.mesh.face_vertices.get(j))
                    .and_then(|&u| uvm.uv.get(u as usize))
                    .copied()
                    .unwrap_or([f64::NAN; 2])
            })
        })
        .collect())
}

fn atlas_metrics_cmd(
    path: &Path,
    min_distance: f64,
    as_json: bool,
    load: &io::LoadOptions,
) -> Result<()> {
    let mesh = io::load_with(path, load)?;
    let q = crate::atlas::quality::evaluate(&mesh, &corner_uvs(&mesh)?, min_distance);
    if as_json {
        println!("{}", serde_json::to_string_pretty(&q).unwrap_or_default());
        return Ok(());
    }
    println!("{}", path.display());
    print_quality(&q);
    Ok(())
}

fn print_quality(q: &crate::atlas::quality::Quality) {
    println!(
        "  triangles {} (missing {})  charts {}  flipped {}  mirrored charts {}",
        q.triangles, q.missing, q.charts, q.flipped, q.mirrored_charts
    );
    println!(
        "  overlaps {}  charts too close {}  nearest charts {:.3e}",
        q.overlaps, q.close_charts, q.min_chart_distance
    );
    println!(
        "  packing efficiency {:.4}  ARAP (best scale) {:.6}  L2 stretch {:.4} (max chart {:.4})",
        q.efficiency, q.arap_best_scale, q.stretch, q.max_chart_stretch
    );
}

impl AtlasArgs {
    pub fn options(&self) -> Result<crate::atlas::AtlasOptions> {
        if let Some(a) = self.max_angle
            && !(a > 0.0 && a <= 180.0)
        {
            return Err(Error::Invalid(format!(
                "--max-angle must be in (0, 180] degrees, got {a}"
            )));
        }
        if let Some(h) = self.hard_angle
            && !(h > 0.0 && h <= 180.0)
        {
            return Err(Error::Invalid(format!(
                "--hard-angle must be in (0, 180] degrees, got {h}"
            )));
        }
        // A size bound is a positive finite number.
        let positive = |name: &str, v: Option<f64>| match v {
            Some(x) if !(x > 0.0 && x.is_finite()) => Err(Error::Invalid(format!(
                "{name} must be a positive number, got {x}"
            ))),
            v => Ok(v),
        };
        let d = crate::atlas::AtlasOptions::default();
        Ok(crate::atlas::AtlasOptions {
            method: match self.method {
                ChartMethodArg::Lscm => crate::atlas::ChartMethod::Lscm,
                ChartMethodArg::Arap => crate::atlas::ChartMethod::Arap,
            },
            charts: crate::atlas::charts::ChartOptions {
                max_angle: self.max_angle.map_or(d.charts.max_angle, f64::to_radians),
                ..d.charts
            },
            // A cone the user chose is the only one.
            wide_angle: d.wide_angle.filter(|_| self.max_angle.is_none()),
            pack: crate::atlas::pack::PackOptions {
                method: if self.fast_pack {
                    crate::atlas::pack::PackMethod::MaxRects
                } else {
                    crate::atlas::pack::PackMethod::Raster
                },
                resolution: match (self.resolution, self.texels_per_unit) {
                    (Some(r), _) => r,
                    (None, Some(_)) => 0,
                    (None, None) => d.pack.resolution,
                },
                padding: self.padding,
                texels_per_unit: self.texels_per_unit,
                ..d.pack
            },
            max_stretch: self.max_stretch,
            stretch_share: self.stretch_share.is_finite().then_some(self.stretch_share),
            arap_iterations: self.iterations,
            limits: self.input_args.limits(),
            hard_angle: self.hard_angle.map(f64::to_radians),
            min_fill: (self.min_fill > 0.0).then_some(self.min_fill),
            max_chart_area: positive("--max-chart-area", self.max_chart_area)?,
            max_boundary_length: positive("--max-boundary-length", self.max_boundary_length)?,
        })
    }
}

/// `unfold atlas`.
pub fn atlas_cmd(a: &AtlasArgs) -> Result<()> {
    let opts = a.options()?;
    let t_load = Instant::now();
    let mesh = io::load_with(&a.input, &a.input_args.load_options())?;
    let load = t_load.elapsed().as_secs_f64();
    // A bar on a terminal: the stage, and the charts flattened so far.
    let bar = (!a.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(1);
        b.set_style(
            indicatif::ProgressStyle::with_template("atlas {msg:>12} [{bar:30}] {pos}/{len}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let show = |p: &crate::atlas::AtlasProgress| {
        if let Some(b) = &bar {
            b.set_message(p.stage.name());
            b.set_length(p.total as u64);
            b.set_position(p.done as u64);
        }
        true
    };
    let at = crate::atlas::atlas_with(&mesh, &opts, &show);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    // Errors that carry no place of their own (a page too small for the charts) name the file.
    let at = at.map_err(|e| match e {
        Error::Invalid(m) => Error::Invalid(format!("{}: {m}", a.input.display())),
        Error::Solver(m) => Error::Solver(format!("{}: {m}", a.input.display())),
        e => e,
    })?;
    let corner = at.corner_uv(&mesh);
    let t_write = Instant::now();
    write_output(
        &mesh,
        &at.uv,
        Some(&corner),
        &a.output,
        a.in_place,
        a.uv_set,
    )?;
    let write = t_write.elapsed().as_secs_f64();
    if let Some(p) = &a.preview {
        // The atlas's own triangles over its UV vertices, at their input vertices' positions.
        let pos = (at.xref.iter())
            .map(|&v| {
                mesh.positions
                    .get(v as usize)
                    .copied()
                    .unwrap_or([f64::NAN; 3])
            })
            .collect();
        let uv_mesh = Mesh::from_triangles(pos, at.triangles.clone())?;
        let img = crate::render::render_uv(&uv_mesh, &at.uv, &Default::default())?;
        crate::render::write_png(&img, p)?;
    }
    // The atlas judged from its UVs alone, for the report and the summary line (neither
    // asked for with --quiet and no --report: then it is not computed).
    if a.quiet && a.report.is_none() {
        return Ok(());
    }
    let q = crate::report::atlas_quality(&mesh, &at, opts.pack.padding);
    if let Some(r) = &a.report {
        let files = (a.input.clone(), a.output.clone());
        let report = AtlasReport::new(
            &mesh,
            &at,
            &opts,
            a.max_angle,
            q.clone(),
            files,
            (load, write),
        );
        write_json(r, &report)?;
    }
    if !a.quiet {
        eprintln!(
            "unfold: atlas of {} ({} triangles), {:?} charts on the CPU: {} charts{} ({} from segmentation, {} splits, {} absorbed), efficiency {:.4}, ARAP {:.6}, L2 stretch {:.4}, {} flipped, {} overlaps, {:.3} s -> {}",
            a.input.display(),
            mesh.num_triangles(),
            opts.method,
            at.charts.len(),
            if at.pages > 1 {
                format!(" on {} pages of {}×{}", at.pages, at.width, at.height)
            } else {
                String::new()
            },
            at.segmented,
            at.splits,
            at.absorbed,
            q.efficiency,
            q.arap_best_scale,
            q.stretch,
            q.flipped,
            q.overlaps,
            at.timings.total,
            a.output.display()
        );
    }
    Ok(())
}

/// `unfold batch`: the options are checked by parsing them as a run's before any file starts.
fn batch_cmd(a: &BatchArgs) -> Result<()> {
    let mode = match a.mode {
        BatchModeArg::Param => crate::batch::Mode::Param,
        BatchModeArg::Atlas => crate::batch::Mode::Atlas,
    };
    let mut probe = vec!["unfold", mode.name(), "in.obj", "-o", "out.obj"];
    probe.extend(a.options.iter().map(String::as_str));
    if let Err(e) = Cli::try_parse_from(&probe) {
        return Err(Error::Invalid(format!(
            "batch options {:?} are not valid for `unfold {}`: {}",
            a.options,
            mode.name(),
            e.to_string().lines().next().unwrap_or("")
        )));
    }
    let timeout = match a.timeout {
        Some(t) if !(t > 0.0 && t.is_finite()) => {
            return Err(Error::Invalid(format!(
                "--timeout must be a positive number of seconds, got {t}"
            )));
        }
        Some(t) => Some(std::time::Duration::try_from_secs_f64(t).map_err(|_| {
            Error::Invalid(format!("--timeout {t}: too large a number of seconds"))
        })?),
        None => None,
    };
    let exe = std::env::current_exe().map_err(|e| Error::io("unfold executable", e))?;
    let opts = crate::batch::BatchOptions {
        mode,
        input_dir: a.input_dir.clone(),
        output_dir: a.output_dir.clone(),
        jobs: a.jobs,
        timeout,
        options: a.options.clone(),
        exe,
        progress: !a.quiet && std::io::stderr().is_terminal(),
    };
    let results = crate::batch::run(&opts)?;
    let failed = results
        .iter()
        .filter(|r| r.status != crate::batch::Status::Ok)
        .count();
    if !a.quiet {
        eprintln!(
            "unfold batch: {} of {} files done, {} failed; summary in {}",
            results.len() - failed,
            results.len(),
            failed,
            a.output_dir.join("summary.csv").display()
        );
    }
    if failed > 0 {
        return Err(Error::Invalid(format!(
            "{failed} of {} files failed (see {})",
            results.len(),
            a.output_dir.join("summary.csv").display()
        )));
    }
    Ok(())
}

/// `unfold render`.
fn render_cmd(a: &RenderArgs) -> Result<()> {
    let opts = crate::render::RenderOptions {
        size: a.size,
        coloring: a.color.coloring(),
        ..Default::default()
    };
    crate::render::render_file_with(&a.input, &a.output, &opts, &a.input_args.load_options())?;
    Ok(())
}

/// `unfold probe`.
#[cfg(feature = "gpu")]
fn probe_cmd(mib: u64, as_json: bool) -> Result<()> {
    let ctx = crate::gpu::GpuContext::shared(true)?;
    let opts = crate::gpu::probe::ProbeOptions {
        bytes: mib.max(1) << 20,
        ..Default::default()
    };
    let p = crate::gpu::probe::measure(ctx, &opts)?;
    if as_json {
        let v = serde_json::json!({"adapter": ctx.describe(), "probe": p});
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
    } else {
        println!("adapter          {}", ctx.describe());
        println!(
            "dispatch         {:.2} µs (dependent, one workgroup; {} in one submit)",
            1e6 * p.dispatch_s,
            p.dispatches
        );
        println!(
            "empty dispatch   {:.2} µs (indirect, no workgroups)",
            1e6 * p.empty_dispatch_s
        );
        println!(
            "bandwidth        {:.1} GB/s (triad over 2 × {} MiB, {} passes)",
            p.bytes_per_s / 1e9,
            p.triad_array_bytes >> 20,
            p.passes
        );
    }
    Ok(())
}

#[cfg(feature = "gpu")]
fn compare_cmd(
    path: &Path,
    opts: &crate::compare::CompareOptions,
    subdivide: u32,
    as_json: bool,
) -> Result<()> {
    let mut mesh = io::load(path)?;
    for _ in 0..subdivide {
        mesh = mesh.subdivide_midpoint()?;
    }
    let topo = Topology::new(&mesh);
    crate::mesh::validate::validate(&mesh, &topo)?;
    let ctx = crate::gpu::GpuContext::shared(true)?;
    let p = crate::methods::Prepared::new(mesh);
    let r = crate::compare::compare(&p, ctx, opts)?;
    if as_json {
        println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default());
    } else {
        print!("{}", r.summary(&path.display().to_string()));
    }
    if r.pass {
        Ok(())
    } else {
        Err(Error::Invalid("the GPU result is outside the tolerances of the CPU reference (energy 0.5% + 1e-7, flips max(2, 1%), UV 1e-3 of the diagonal)".into()))
    }
}
