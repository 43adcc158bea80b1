//! The one shape of a method: what it needs of a component ([`Needs`]), how it runs on one
//! ([`MethodSpec::run`]) and what it returns ([`MethodOutput`]). [`crate::unwrap()`] checks the
//! needs on the input, runs the method on each component and lays the components out; the CLI,
//! the batch and the reports read a method's name, help, label and reported energy from here.
//!
//! Imports [`super::options`], [`super::iterative`], [`super::untangle`] (its report record),
//! `mesh` (the cut record), `geometry` and `error` only: the method files import this one,
//! never the other way round.

use std::time::Instant;

use super::iterative::Stop;
use super::options::{Method, TutteWeights, UnwrapOptions};
use crate::error::Result;
use crate::geometry::Prepared;

/// What a method requires of each connected component (beyond being a manifold, oriented,
/// genus-0 surface with a boundary, which every method requires).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Needs {
    /// Exactly one boundary loop (a disk), e.g. for a fixed convex boundary.
    pub one_boundary_loop: bool,
    /// The method has no GPU path: `--backend gpu` is refused.
    pub cpu_only: bool,
    /// The method maps a closed component and cuts it itself (returning the cut in
    /// [`MethodOutput::cut`]); [`crate::unwrap()`] hands it each closed component whole.
    pub closed: bool,
    /// The method maps disks, and closed components too as `closed` methods do: a mesh whose
    /// components are all closed goes that way unless a `--cut` is asked for.
    pub closed_too: bool,
}

/// The energy a batch summary reports for a method that records none of its own (an empty
/// `energies`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReportedEnergy {
    /// The iterative method's own final energy (ARAP's, SLIM's symmetric Dirichlet).
    Own,
    /// The conformal energy of the metrics (what LSCM, SCP and ABF minimise).
    Conformal,
    /// The ARAP energy of the metrics (Tutte maps minimise no energy of their own).
    Arap,
}

/// What a method returns beyond the UVs, per method.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum Detail {
    #[default]
    None,
    /// LSCM (also as ARAP's start): the pins used, in the component's vertex indices.
    Pins((u32, u32)),
    /// SLIM: the Tutte weights of the flip-free start map.
    StartWeights(TutteWeights),
    /// ABF++ / linear ABF: the largest triangle, vertex or wheel residual of the angles.
    ConstraintResidual(f64),
    /// SCP: the eigenvalue `λ` and the generalised eigen-residual reached.
    Eigen { value: f64, residual: f64 },
}

/// The outcome of a method on one component.
#[derive(Debug, Clone, Default)]
pub struct MethodOutput {
    /// One UV per vertex of the component.
    pub uv: Vec<[f64; 2]>,
    /// Iterations run (0 for a direct solve; ABF++'s Newton steps, SCP's eigen-iterations).
    pub iterations: usize,
    /// The energy after each iteration, starting with the start map's (iterative methods), or
    /// the single final energy (ABF).
    pub energies: Vec<f64>,
    /// Why an iterative method stopped.
    pub stop: Option<Stop>,
    pub detail: Detail,
    /// The backend that ran the iterations, when not the CPU.
    pub backend: Option<String>,
    /// Set when `auto` fell back to the CPU, with the reason.
    pub fallback: Option<String>,
    /// Each global step's solve on the GPU (CG iterations, dispatches, submits, readbacks,
    /// bytes); empty on the CPU.
    pub global_steps: Vec<crate::backend::SolveInfo>,
    /// Bytes one CG iteration of the GPU solve moves, by kernel; empty on the CPU.
    pub bytes_per_kernel: Vec<crate::backend::KernelBytes>,
    /// Set when the method's map had flipped triangles and [`super::untangle`] repaired them.
    pub flip_repair: Option<super::untangle::Untangled>,
    /// ARAP with `--injective`: what the bijectivity stage found and did.
    pub injective: Option<InjectiveReport>,
    /// A method that cuts the component itself ([`Needs::closed`]): the cut, with `uv` one per
    /// cut vertex.
    pub cut: Option<crate::mesh::cut::Cut>,
    /// The orbifold method's cones and transitions.
    pub orbifold: Option<OrbifoldReport>,
}

/// Progress of an iterative method, given to the callback.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub component: usize,
    pub components: usize,
    pub iteration: usize,
    pub max_iterations: usize,
    pub energy: f64,
}

/// Wall-clock seconds per phase.
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct Timings {
    /// Topology, validation, frames and weights.
    pub prepare: f64,
    /// Start map and factorisation.
    pub setup: f64,
    /// Iterations (or the direct solve).
    pub solve: f64,
}

/// What a method sees while it runs on one component.
pub struct Ctx<'a> {
    pub opts: &'a UnwrapOptions,
    /// LSCM pins in the component's vertex indices.
    pub pins: Option<(u32, u32)>,
    /// ARAP's fixed vertex in the component's vertex indices.
    pub fixed_vertex: Option<u32>,
    /// BFF's polygon corners in the component's vertex indices.
    pub corners: Vec<u32>,
    pub component: usize,
    pub components: usize,
    /// Returns `false` to cancel.
    pub progress: &'a mut dyn FnMut(&Progress) -> bool,
    pub timings: &'a mut Timings,
    /// Start of the current phase.
    pub clock: Instant,
}

impl Ctx<'_> {
    /// Adds the time since the last mark to the setup phase.
    pub fn setup_done(&mut self) {
        self.timings.setup += self.clock.elapsed().as_secs_f64();
        self.clock = Instant::now();
    }
    /// Adds the time since the last mark to the solve phase.
    pub fn solve_done(&mut self) {
        self.timings.solve += self.clock.elapsed().as_secs_f64();
        self.clock = Instant::now();
    }
    /// Reports iteration `iteration` of `max` at `energy`; `false` means cancel.
    pub fn report(&mut self, iteration: usize, max: usize, energy: f64) -> bool {
        (self.progress)(&Progress {
            component: self.component,
            components: self.components,
            iteration,
            max_iterations: max,
            energy,
        })
    }
}

/// A parameterization method: one file under `src/methods/` implements it and one line of the
/// `methods!` list in `methods/mod.rs` declares and lists it ([`super::METHODS`]).
pub trait MethodSpec: Sync {
    /// The registry key and CLI name (`--method NAME`).
    fn name(&self) -> &'static str;
    /// Other CLI names of the same method.
    fn aliases(&self) -> &'static [&'static str] {
        &[]
    }
    /// One line for the CLI's help.
    fn help(&self) -> &'static str;
    /// The progress bar's and summary's label.
    fn label(&self) -> &'static str;
    /// What the method requires of a component under these options.
    fn needs(&self, opts: &UnwrapOptions) -> Needs;
    /// Iterations an iterative method may run under these options (`None` for a direct one).
    fn max_iterations(&self, _opts: &UnwrapOptions) -> Option<usize> {
        None
    }
    /// The energy a batch summary reports when the method records none of its own.
    fn reported_energy(&self) -> ReportedEnergy;
    /// Runs on one prepared component.
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput>;
    /// The nearest method to run where this one fails with a solver error on a valid disk
    /// (reported as the component's `fallback`); `None` for the last resort.
    fn fallback(&self) -> Option<Method> {
        None
    }
}

/// An orbifold map's cut and transitions (`--method orbifold`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbifoldReport {
    /// The orbifold (`"442"`, `"333"`, `"632"`, `"2222"`) and the Tutte weights.
    pub orbifold: String,
    pub weights: String,
    /// The cones in path order.
    pub cones: Vec<OrbifoldCone>,
    /// Each segment of the cut path between consecutive cones, with its transition.
    pub seams: Vec<OrbifoldSeam>,
    /// Triangles of non-positive UV area.
    pub flipped: usize,
    /// The largest `|x′ − T(x)|` over twin vertices, relative to the UV bounding-box diagonal.
    pub seam_mismatch: f64,
    /// The flat torus (genus 1): the lattice vectors `t1, t2`; the seams are its translations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<[[f64; 2]; 2]>,
}

impl OrbifoldReport {
    /// Renames every vertex index through `f` (a component's vertex to the input's).
    pub fn map_vertices(&mut self, f: impl Fn(u32) -> u32) {
        for c in &mut self.cones {
            c.vertex = f(c.vertex);
        }
        for s in &mut self.seams {
            s.from = f(s.from);
            s.to = f(s.to);
            s.path.iter_mut().for_each(|v| *v = f(*v));
        }
    }
}

/// A cone of an orbifold map: input vertex, angle and UV (both copies where the cut splits it).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbifoldCone {
    pub vertex: u32,
    pub angle: f64,
    pub uv: Vec<[f64; 2]>,
}

/// A cut segment from cone `from` to cone `to` (input vertices) along `edges` edges: the copy
/// `x′` on its second side is `center + R(rotation) (x − center) + translation` of the copy `x`
/// on its first (the first side follows the UV boundary counter-clockwise from the first cone).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OrbifoldSeam {
    pub from: u32,
    pub to: u32,
    pub edges: usize,
    pub rotation: f64,
    pub center: [f64; 2],
    pub translation: [f64; 2],
    /// The input vertices along the segment, `from` to `to`.
    pub path: Vec<u32>,
}

/// What `--injective` did to a chart.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InjectiveReport {
    /// Flipped triangles and boundary crossings of the unconstrained ARAP map.
    pub arap_flipped: usize,
    pub arap_crossings: usize,
    /// Whether the barrier iteration ran (false: the ARAP map was bijective already).
    pub barrier: bool,
    /// Its iterations, the last `λ` and whether it met its stopping rule.
    pub iterations: usize,
    pub lambda: f64,
    pub converged: bool,
    /// Iterations whose scaffold could not be triangulated anew and kept the last one.
    #[serde(default)]
    pub kept_scaffolds: usize,
    /// Set when the barrier iteration stopped early at a bijective map (its proxy did not
    /// factor even with a proximal term), with the reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stalled: Option<String>,
    /// The barrier's start: `"slim"` (SLIM's map, where it is bijective) or `"tutte"` (SLIM's
    /// start map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
}
