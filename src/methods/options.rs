//! The options of every method and of [`crate::unwrap()`], in one file below the method files so
//! that each method reads them without a cycle: which method ([`Method`], a key into
//! [`super::registry`]), its start map, boundary curve, iteration limits, backend and cutting.
//!
//! Imports only [`super::iterative`] and `crate::limits`.

use super::iterative::DEFAULT_TOL;
use crate::limits::Limits;

/// A parameterization method: the key of a [`super::registry`] entry (its CLI name).
///
/// The built-in methods are associated constants named like enum variants, so that
/// `Method::Arap` and `Method::Tutte(TutteWeights::Cotan)` read as variants do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Method {
    name: &'static str,
}

/// The Tutte methods' CLI names with their weights.
const TUTTE: [(&str, TutteWeights); 5] = [
    ("tutte-uniform", TutteWeights::Uniform),
    ("tutte-cotan", TutteWeights::Cotan),
    ("tutte-mvc", TutteWeights::MeanValue),
    ("tutte-floater", TutteWeights::Floater),
    ("tutte-relaxed", TutteWeights::Relaxed),
];

#[allow(non_upper_case_globals, non_snake_case)]
impl Method {
    /// As-rigid-as-possible, local/global (Liu et al. 2008).
    pub const Arap: Method = Method::from_name("arap");
    /// Least squares conformal maps (Lévy et al. 2002); ASAP is the same energy.
    pub const Lscm: Method = Method::from_name("lscm");
    /// Flip-free symmetric Dirichlet by SLIM (Rabinovich et al. 2017) from a Tutte start; CPU only.
    pub const Slim: Method = Method::from_name("slim");
    /// ABF++ (Sheffer et al. 2005): angles by Lagrange–Newton, then angle-based LSCM.
    pub const Abf: Method = Method::from_name("abf");
    /// Linear ABF (Zayer, Lévy and Seidel 2007): one sparse solve, then angle-based LSCM.
    pub const LinearAbf: Method = Method::from_name("linear-abf");
    /// Spectral conformal parameterization (Mullen et al. 2008).
    pub const Scp: Method = Method::from_name("scp");
    /// A Tutte embedding with the given weights.
    pub const fn Tutte(w: TutteWeights) -> Method {
        let mut k = 0;
        while k < TUTTE.len() {
            if TUTTE[k].1 as u8 == w as u8 {
                return Method::from_name(TUTTE[k].0);
            }
            k += 1;
        }
        Method::from_name("tutte-uniform")
    }

    /// The method of a registry name, unchecked: [`super::registry::find`] checks and resolves
    /// aliases.
    pub const fn from_name(name: &'static str) -> Method {
        Method { name }
    }
    /// The registry name (the CLI's `--method` value).
    pub fn name(self) -> &'static str {
        self.name
    }
    /// The weights of a Tutte method.
    pub fn tutte_weights(self) -> Option<TutteWeights> {
        TUTTE.iter().find(|(n, _)| *n == self.name).map(|&(_, w)| w)
    }
}

/// Reports write a method as its name, a Tutte method as `{"tutte": weights}`.
impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.tutte_weights() {
            Some(w) => {
                use serde::ser::SerializeMap;
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("tutte", &w)?;
                m.end()
            }
            None => s.serialize_str(self.name),
        }
    }
}

/// Edge weights of the Tutte system.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TutteWeights {
    Uniform,
    /// Harmonic: `w_ij = (cot α_ij + cot β_ij) / 2` (Pinkall and Polthier 1993); may flip.
    Cotan,
    /// Mean value coordinates (Floater 2003).
    MeanValue,
    /// Shape-preserving (Floater 1997).
    Floater,
    /// Uniform weights reweighted by the area ratio until no triangle is squeezed
    /// ([`super::tutte::relaxed`]); positive, so flip-free.
    Relaxed,
}

/// The convex curve the boundary is fixed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// The unit circle, vertices spaced by arc length (as libigl's `map_vertices_to_circle`).
    #[default]
    Circle,
    /// The unit square `[0,1]²`, corners at quarter arc lengths, vertices spaced by arc length.
    Square,
}

/// The start map of ARAP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Init {
    Lscm,
    Tutte(TutteWeights),
}

/// Options of the ARAP iteration.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ArapOptions {
    /// Maximum number of iterations (default 100).
    pub iterations: usize,
    /// Stop when the relative energy decrease falls below this (default [`DEFAULT_TOL`]);
    /// 0 runs every iteration.
    pub tol: f64,
    /// The vertex kept at its start position; `None` picks the first boundary vertex (or 0).
    pub fixed_vertex: Option<u32>,
    /// The GPU CG's preconditioner (the CPU backend factors the system instead).
    pub preconditioner: crate::backend::Preconditioner,
    /// Where the ARAP map flips a triangle or overlaps its boundary, minimise ARAP with a
    /// vanishing barrier over the chart and a scaffold instead ([`super::bijective`]).
    pub injective: bool,
}

impl Default for ArapOptions {
    fn default() -> Self {
        ArapOptions {
            iterations: 100,
            tol: DEFAULT_TOL,
            fixed_vertex: None,
            preconditioner: crate::backend::Preconditioner::Multigrid,
            injective: false,
        }
    }
}

/// Options of the SLIM iteration.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct SlimOptions {
    /// Maximum number of iterations (default 100, as ARAP's and the CLI's `--iterations`).
    pub iterations: usize,
    /// Stop when the relative energy decrease falls below this (default [`DEFAULT_TOL`]); 0 runs
    /// every iteration.
    pub tol: f64,
}

impl Default for SlimOptions {
    fn default() -> Self {
        SlimOptions {
            iterations: 100,
            tol: DEFAULT_TOL,
        }
    }
}

/// Cutting to disks before parameterizing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CutMode {
    /// Components must be disks already (a typed error names one that is not).
    #[default]
    None,
    /// Every component is cut to a disk (closed, higher-genus and several-loop ones get seams,
    /// vertices where several fans meet are split); seams duplicate UV vertices only.
    Auto,
}

/// Where the hot loops of iterative methods run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Backend {
    /// The f64 reference.
    Cpu,
    /// The wgpu path; software adapters (lavapipe) are accepted; failures are errors.
    Gpu,
    /// A hardware GPU when one exists (software ones only with `UNFOLD_ALLOW_SOFTWARE_GPU=1`),
    /// else the CPU; falls back to the CPU if the GPU fails mid-run.
    #[default]
    Auto,
}

/// A Euclidean orbifold: the sphere with three or four cones whose angles tile the plane, in
/// Conway's notation (a cone of angle `2π/n` is an `n`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
pub enum Orbifold {
    /// Cones {π/2, π, π/2}: the map fills a square.
    #[default]
    #[serde(rename = "442")]
    O442,
    /// Cones {2π/3, 2π/3, 2π/3}: a rhombus of two equilateral triangles.
    #[serde(rename = "333")]
    O333,
    /// Cones {π, 2π/3, π/3}: an equilateral triangle.
    #[serde(rename = "632")]
    O632,
    /// Cones {π, π, π, π}: a rectangle (the pillowcase).
    #[serde(rename = "2222")]
    O2222,
}

impl Orbifold {
    pub const ALL: [Orbifold; 4] = [
        Orbifold::O442,
        Orbifold::O333,
        Orbifold::O632,
        Orbifold::O2222,
    ];
    /// The cone angles in the order of the cut path `c1 → c2 → …`; they sum to
    /// `2π (k − 2)` for `k` cones (Gauss–Bonnet: `Σ (2π − α_i) = 4π`).
    pub fn angles(self) -> &'static [f64] {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_3, PI};
        match self {
            Orbifold::O442 => &[FRAC_PI_2, PI, FRAC_PI_2],
            Orbifold::O333 => &[2.0 * FRAC_PI_3, 2.0 * FRAC_PI_3, 2.0 * FRAC_PI_3],
            Orbifold::O632 => &[PI, 2.0 * FRAC_PI_3, FRAC_PI_3],
            Orbifold::O2222 => &[PI, PI, PI, PI],
        }
    }
    /// The CLI name.
    pub fn name(self) -> &'static str {
        match self {
            Orbifold::O442 => "442",
            Orbifold::O333 => "333",
            Orbifold::O632 => "632",
            Orbifold::O2222 => "2222",
        }
    }
    pub fn parse(s: &str) -> Option<Orbifold> {
        Orbifold::ALL.into_iter().find(|o| o.name() == s)
    }
}

/// Where the orbifold map's cones go when none are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ConePlacement {
    /// Far apart: farthest-point sampling along edges.
    #[default]
    Far,
    /// At the largest angle defects `2π − Σθ`, kept a quarter of the largest distance apart.
    Curvature,
}

/// BFF's boundary target on a disk ([`super::bff::BffTarget`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BffBoundary {
    /// `u = 0`: boundary lengths kept.
    #[default]
    Lengths,
    /// A circle.
    Circle,
    /// A convex polygon with the given corners, equal turning angles (four: a rectangle).
    Polygon,
}

/// How BFF extends the boundary curve `γ = x + iy` inside ([`super::bff::bff_to`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BffExtension {
    /// Both coordinates harmonically, `A_II x_I = −A_IB x_B` (the boundary exactly `γ`).
    #[default]
    Harmonic,
    /// `x` harmonically and `y` its conjugate harmonic function: the Neumann problem
    /// `A y = h` with `h_j = ½(x_{j+1} − x_{j−1})` on the boundary (the discrete
    /// Cauchy–Riemann equations; Sawhney and Crane 2017, §4.5): more conformal near the
    /// boundary, whose `y` then only approximates `γ`'s. The BFF program's choice for given
    /// scale factors.
    Conjugate,
}

/// Options of the cone methods: the orbifold Tutte embedding ([`super::orbifold`]) and BFF on
/// closed meshes ([`super::bff_cones`]); `cones` serves both.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OrbifoldOptions {
    pub kind: Orbifold,
    /// Cone vertices in path order (input vertex indices); empty: placed by `placement`.
    pub cones: Vec<u32>,
    pub placement: ConePlacement,
    /// Mean-value weights (positive on any mesh, so the map is bijective) or cotangent weights
    /// (a symmetric system, the discrete harmonic map; may flip where weights are negative).
    pub weights: TutteWeights,
    /// BFF on a closed mesh ([`super::bff_cones`]): cones placed at most (without `cones`),
    /// and the area distortion (mean `|ln σ1σ2|` at the best scale) at which placing stops.
    pub max_cones: usize,
    pub area_target: f64,
    /// BFF on a disk: what the boundary becomes, and the polygon's corners (input vertex
    /// indices, boundary vertices of one component).
    pub bff_boundary: BffBoundary,
    pub corners: Vec<u32>,
    pub bff_extension: BffExtension,
    /// BFF on a disk: every Laplacian shifted by this times `I` (0; 1e-8 as the BFF program).
    pub bff_shift: f64,
}

impl Default for OrbifoldOptions {
    fn default() -> Self {
        OrbifoldOptions {
            kind: Orbifold::O442,
            cones: Vec::new(),
            placement: ConePlacement::Far,
            weights: TutteWeights::MeanValue,
            max_cones: 8,
            area_target: 0.25,
            bff_boundary: BffBoundary::Lengths,
            corners: Vec::new(),
            bff_extension: BffExtension::Harmonic,
            bff_shift: 0.0,
        }
    }
}

/// Options of [`crate::unwrap()`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct UnwrapOptions {
    pub method: Method,
    /// Boundary curve of Tutte maps (also of a Tutte start of ARAP).
    pub boundary: Boundary,
    pub init: Init,
    pub arap: ArapOptions,
    /// Iterations and stopping rule of SLIM.
    pub slim: SlimOptions,
    /// LSCM pins (global vertex indices); `None` picks the boundary diameter.
    pub pins: Option<(u32, u32)>,
    /// Where iterative methods run.
    pub backend: Backend,
    /// Whether components that are not disks are cut to disks first ([`crate::mesh::cut`]).
    pub cut: CutMode,
    /// The orbifold method's orbifold, cones and weights.
    pub orbifold: OrbifoldOptions,
    /// Faces and planned memory the run may take, checked before it allocates.
    #[serde(skip)]
    pub limits: Limits,
}

impl Default for UnwrapOptions {
    fn default() -> Self {
        UnwrapOptions {
            method: Method::Arap,
            boundary: Boundary::Circle,
            init: Init::Lscm,
            arap: ArapOptions::default(),
            slim: SlimOptions::default(),
            pins: None,
            backend: Backend::Auto,
            cut: CutMode::None,
            orbifold: OrbifoldOptions::default(),
            limits: Limits::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_serialize_as_before() {
        let j = |m: Method| serde_json::to_string(&m).expect("json");
        assert_eq!(j(Method::Arap), "\"arap\"");
        assert_eq!(j(Method::LinearAbf), "\"linear-abf\"");
        assert_eq!(
            j(Method::Tutte(TutteWeights::MeanValue)),
            r#"{"tutte":"mean-value"}"#
        );
        for (name, w) in TUTTE {
            assert_eq!(Method::Tutte(w).name(), name);
            assert_eq!(Method::Tutte(w).tutte_weights(), Some(w));
        }
        assert_eq!(Method::Arap.tutte_weights(), None);
    }
}
