//! One chart of an atlas and the test every chart must pass: [`ChartMethod`] and
//! [`AtlasOptions`] (the bounds it is held to), [`Piece`] (a parameterized chart before
//! packing) and [`valid`]. Imports `super::charts` and `super::pack` for their options (and
//! `crate::limits`) and nothing else of `atlas::`: `build`, `merge` and `split` import this file, never the reverse.
//!
//! A chart is valid when no triangle has a non-positive signed UV area (exact `orient2d`),
//! every vertex's ring winds once around it, no two of its UV boundary edges cross (so the
//! disk is embedded), its L2 stretch is within `max_stretch`, and it is within the size
//! bounds (`max_chart_area`, `max_boundary_length`).
//!
//! L2 stretch (Sander, Snyder, Gortler and Hoppe 2001), of the map from UV to surface, whose
//! singular values are `1/s2` and `1/s1` for the surface-to-UV Jacobian's `s1 >= s2`:
//! `L2(T)² = (1/s1² + 1/s2²) / 2`, and of a chart `L2 = sqrt(Σ A_T L2(T)² / Σ A_T)` (3D areas
//! `A_T`) with the chart's UVs scaled so its UV area equals its 3D area. It is 1 for an
//! isometry and larger otherwise.

use super::charts::ChartOptions;
use super::pack::PackOptions;
use crate::distortion::{
    Energy, boundary_crossings, boundary_edges, local_injectivity, triangle_distortion,
};
use crate::limits::Limits;
use crate::mesh::{Mesh, Topology};

/// How each chart is flattened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChartMethod {
    /// Least squares conformal maps (Lévy et al. 2002).
    Lscm,
    /// ARAP (Liu et al. 2008) from the LSCM map (from BFF on large disks); the start map is
    /// kept where ARAP's map is not valid.
    Arap,
    /// Boundary first flattening (Sawhney and Crane 2017): the start of ARAP on large disks,
    /// kept where ARAP's map is not valid (never asked for itself).
    Bff,
}

/// Options of [`super::atlas`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AtlasOptions {
    pub method: ChartMethod,
    pub charts: ChartOptions,
    pub pack: PackOptions,
    /// Charts whose L2 stretch exceeds this are split (`None`: no bound).
    pub max_stretch: Option<f64>,
    /// Charts whose share of the atlas's stretch, `(A_c / A) (L2_c² − 1)` (3D areas), exceeds
    /// this are split: the charts that make the atlas's L2 stretch are split first, small
    /// stretched ones are left alone (`None`: no bound).
    pub stretch_share: Option<f64>,
    /// Charts of more than 5% of the area that fill less than this fraction of their
    /// minimum-area bounding rectangle are split (a long bent strip or a ring packs badly;
    /// its halves pack better); `None`: never.
    pub min_fill: Option<f64>,
    /// ARAP iterations per chart.
    pub arap_iterations: usize,
    /// Faces and planned memory the atlas may take, checked before it allocates.
    pub limits: Limits,
    /// Edges whose faces' normals part by more than this (radians) are seams: no chart
    /// crosses them (`None`: no hard edges).
    pub hard_angle: Option<f64>,
    /// Small atlases of few charts are also segmented with this normal cone (radians, wider
    /// than [`ChartOptions::max_angle`]) and that atlas kept where it has no more charts and
    /// packs tighter (`None`: one segmentation).
    pub wide_angle: Option<f64>,
    /// Charts of a larger 3D area are halved (xatlas's `maxChartArea`; `None`: no bound).
    pub max_chart_area: Option<f64>,
    /// Charts whose boundary as flattened (3D lengths, holes and cut seams included) is
    /// longer are halved (xatlas's `maxBoundaryLength`; `None`: no bound). Both bounds are
    /// checked before a region is solved where it already exceeds them ([`oversized`]).
    pub max_boundary_length: Option<f64>,
}

impl Default for AtlasOptions {
    fn default() -> Self {
        AtlasOptions {
            method: ChartMethod::Arap,
            charts: ChartOptions::default(),
            pack: PackOptions::default(),
            max_stretch: None,
            stretch_share: Some(STRETCH_SHARE),
            min_fill: Some(MIN_FILL),
            arap_iterations: 10,
            limits: Limits::default(),
            hard_angle: None,
            wide_angle: Some(WIDE_ANGLE.to_radians()),
            max_chart_area: None,
            max_boundary_length: None,
        }
    }
}

/// Default of [`AtlasOptions::wide_angle`] (degrees).
pub const WIDE_ANGLE: f64 = 90.0;

/// Charts above this share of the area are held to [`AtlasOptions::min_fill`].
pub(super) const FILL_SHARE: f64 = 0.05;

/// Default of [`AtlasOptions::min_fill`].
pub const MIN_FILL: f64 = 0.3;

/// Default of [`AtlasOptions::stretch_share`].
pub const STRETCH_SHARE: f64 = 0.0008;

/// A parameterized chart before packing.
#[derive(Clone)]
pub(super) struct Piece {
    /// Input triangles.
    pub(super) tris: Vec<u32>,
    /// Input vertex of each UV vertex.
    pub(super) xref: Vec<u32>,
    /// Triangles over the UV vertices, aligned with `tris`.
    pub(super) local: Vec<[u32; 3]>,
    /// UVs at the 3D scale (UV area = 3D area).
    pub(super) uv: Vec<[f64; 2]>,
    pub(super) stretch: f64,
    pub(super) method: ChartMethod,
}

/// The map scaled to the 3D area and its stretch, if it is valid (module docs).
/// `topo` is `None` for a single face (which cannot cross itself).
pub(super) fn valid(
    mesh: &Mesh,
    tris: &[[u32; 3]],
    uv: &[[f64; 2]],
    frames: &crate::geometry::Frames,
    topo: Option<&Topology>,
    opts: &AtlasOptions,
    total: f64,
) -> std::result::Result<(Vec<[f64; 2]>, f64), Why> {
    if let Some(topo) = topo
        && oversized(mesh, topo, Some(frames), opts)
    {
        return Err(Why::Size);
    }
    let area3: f64 = frames.area.iter().sum();
    let area_uv: f64 = tris.iter().map(|t| signed_area(uv, t)).sum();
    if !(area_uv > 0.0 && area3 > 0.0) {
        return Err(Why::Map);
    }
    let s = (area3 / area_uv).sqrt();
    let uv: Vec<[f64; 2]> = uv.iter().map(|q| [q[0] * s, q[1] * s]).collect();
    if tris.iter().any(|t| !(orient(&uv, t) > 0.0)) {
        return Err(Why::Map);
    }
    // One face cannot cross itself; a chart's boundary can, and a vertex's ring can wind
    // around it twice with every triangle positive. With neither, the disk is embedded.
    if let Some(topo) = topo {
        let li = local_injectivity(topo, &uv);
        if li.bad_interior + li.bad_boundary > 0
            || boundary_crossings(&boundary_edges(topo), &uv) > 0
        {
            return Err(Why::Map);
        }
    }
    let st = stretch_l2(mesh, frames, &uv);
    if let Some(m) = opts.max_stretch
        && !(st <= m)
    {
        return Err(Why::Stretch);
    }
    if let Some(share) = opts.stretch_share
        && tris.len() > 1
        && !(area3 / total * (st * st - 1.0) <= share)
    {
        return Err(Why::Stretch);
    }
    // A large chart that fills little of its smallest bounding rectangle (a C, an L, a long
    // bent strip) packs badly: halves pack better.
    if let Some(fill) = opts.min_fill
        && tris.len() > 1
        && area3 / total > FILL_SHARE
        && rect_fill(&uv, area3) < fill
    {
        return Err(Why::Fill);
    }
    Ok((uv, st))
}

/// Whether a chart of several triangles exceeds [`AtlasOptions::max_chart_area`] (its 3D
/// area) or [`AtlasOptions::max_boundary_length`] (the 3D length of `topo`'s boundary loops:
/// a flattened chart's seams included); `frames`, where at hand, gives the areas.
pub(super) fn oversized(
    mesh: &Mesh,
    topo: &Topology,
    frames: Option<&crate::geometry::Frames>,
    opts: &AtlasOptions,
) -> bool {
    if mesh.num_triangles() < 2 {
        return false;
    }
    let area = || match frames {
        Some(f) => f.area.iter().sum::<f64>(),
        None => crate::geometry::Frames::new(mesh).area.iter().sum(),
    };
    let boundary = || {
        let p = &mesh.positions;
        let d = |a: u32, b: u32| {
            let (a, b) = (p[a as usize], p[b as usize]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        topo.boundary_loops
            .iter()
            .map(|l| {
                (0..l.len())
                    .map(|i| d(l[i], l[(i + 1) % l.len()]))
                    .sum::<f64>()
            })
            .sum::<f64>()
    };
    opts.max_chart_area.is_some_and(|m| area() > m)
        || opts.max_boundary_length.is_some_and(|m| boundary() > m)
}

/// Why [`valid`] refused a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Why {
    /// A flipped triangle, a ring winding twice or crossing boundary edges.
    Map,
    /// Over `max_stretch` or the stretch share.
    Stretch,
    /// A large chart filling too little of its rectangle.
    Fill,
    /// Over the size bounds ([`oversized`]).
    Size,
}

pub(super) fn signed_area(uv: &[[f64; 2]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
}

/// Exact sign of a triangle's UV area (Shewchuk's adaptive `orient2d`; NaN if not finite).
pub(super) fn orient(uv: &[[f64; 2]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    crate::distortion::orient(a, b, c)
}

/// L2 stretch of a chart at its present scale (module docs); infinite if a triangle is
/// degenerate in UV.
pub fn stretch_l2(mesh: &Mesh, frames: &crate::geometry::Frames, uv: &[[f64; 2]]) -> f64 {
    let d = triangle_distortion(mesh, frames, uv);
    let (mut num, mut den) = (0.0, 0.0);
    for (t, s) in d.s.iter().enumerate() {
        if d.degenerate[t] {
            continue;
        }
        let a = frames.area[t];
        let (s1, s2) = (s[0].abs(), s[1].abs());
        num += a * Energy::L2Stretch.of(s1, s2);
        den += a;
    }
    if den > 0.0 { (num / den).sqrt() } else { 1.0 }
}

/// UV area (here equal to the 3D area) over the area of the minimum-area bounding rectangle.
pub(super) fn rect_fill(uv: &[[f64; 2]], area: f64) -> f64 {
    let angle = super::pack::min_area_angle(uv);
    let (sn, cs) = angle.sin_cos();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in uv {
        let q = [cs * p[0] - sn * p[1], sn * p[0] + cs * p[1]];
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    let rect = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    if rect > 0.0 { area / rect } else { 1.0 }
}
