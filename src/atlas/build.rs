//! The atlas pipeline, staged as in xatlas: segment into charts ([`super::charts`]), cut each
//! chart to a disk ([`crate::mesh::cut`]), parameterize it (LSCM, or ARAP from LSCM), split
//! any chart that is not valid (`super::chart::valid`) in two and start again on the halves
//! (`super::split`: a chart with a handle is split without a try; one whose map is valid but
//! too stretched is split where its normals part), absorb small charts into a neighbour
//! (`super::merge`), then pack ([`super::pack`]) and emit one UV vertex per chart corner
//! with an `xref` to the input.
//!
//! Imports `super::{chart, charts, merge, pack, split}`, `mesh`, `geometry`, `methods` (LSCM, ARAP),
//! `limits` and `error`; none of the `atlas` files imports this one, and it never imports `gpu` or the CLI.
//!
//! Compact maps come first: a genus-0 chart with holes is flattened as it is, holes kept
//! (smaller charts can be packed into them), and a large chart whose map fails on the
//! spanning-tree cut is tried on the short cut (Gu et al. 2002) before it is split. Where
//! compact charts cover a fifth of the area, the atlas is also built plainly and the one with
//! the higher `efficiency − 0.2 ln(charts)` is kept: more charts must pay for themselves in
//! packing.

use std::time::Instant;

use rayon::prelude::*;

pub use super::chart::{
    AtlasOptions, ChartMethod, MIN_FILL, STRETCH_SHARE, WIDE_ANGLE, stretch_l2,
};

use super::chart::{FILL_SHARE, Piece, Why, signed_area, valid};
use super::charts::ChartOptions;
use super::charts::segment;
use super::merge::{SMALL_SHARE, absorb_small};
use super::pack::{ChartUv, pack_with};
pub use super::progress::{AtlasProgress, Stage};
use super::progress::{Poll, tell};
use super::split::{bisect, bisect_normals, find_fault};
use crate::error::{Error, MeshErrorKind, Result};
use crate::limits::Job;
use crate::mesh::cut::CutMethod;
use crate::mesh::repair::{RepairOptions, RepairReport, needs_repair, repair};
use crate::mesh::{Mesh, Topology};
use crate::methods::arap::{Arap, ArapOptions};
use crate::methods::bff::bff;
use crate::methods::lscm::lscm;
use crate::methods::{Iterative, Prepared};

/// What each doubling of the chart count must buy in packing efficiency (`0.2 ln 2 ≈ 0.14`)
/// for the atlas with more charts to be kept over the compact one.
const CHART_COST: f64 = 0.2;

/// The plain atlas is also built where compact charts cover at least this share of the area.
const COMPACT_SHARE: f64 = 0.2;

/// One chart of the atlas.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ChartInfo {
    /// Input triangles of the chart.
    pub triangles: usize,
    /// Its UV vertices are `first_vertex..first_vertex + vertices` of [`Atlas::uv`].
    pub first_vertex: u32,
    pub vertices: u32,
    /// L2 stretch (module docs).
    pub stretch: f64,
    /// The method whose map was kept.
    pub method: ChartMethod,
    /// Its page (0 unless packed at a fixed texel density onto several).
    pub page: u32,
}

/// Wall-clock seconds of each stage.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct AtlasTimings {
    /// The repair stage (0 where the mesh needs none); not part of `total`.
    pub repair: f64,
    pub segment: f64,
    pub parameterize: f64,
    /// Absorbing small charts into their neighbours.
    pub absorb: f64,
    pub pack: f64,
    /// Every stage but the repair, a second segmentation's too ([`AtlasOptions::wide_angle`]).
    pub total: f64,
}

/// A packed atlas over the input's triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// UV vertices, chart by chart, on the page `[0, 1] × [0, h/w]` (uniform scale).
    pub uv: Vec<[f64; 2]>,
    /// Input vertex of each UV vertex.
    pub xref: Vec<u32>,
    /// UV vertices of each input triangle, in the input's order.
    pub triangles: Vec<[u32; 3]>,
    /// Chart of each input triangle.
    pub triangle_chart: Vec<u32>,
    pub charts: Vec<ChartInfo>,
    /// Charts the segmentation gave, before validity splits.
    pub segmented: usize,
    /// Charts split because their map was not valid (or too stretched).
    pub splits: usize,
    /// Small charts absorbed into a neighbour after the splits (`super::merge`).
    pub absorbed: usize,
    pub width: u32,
    pub height: u32,
    /// Pages: page `k` holds the UVs with `u` in `[k, k + 1]` (one unless
    /// `PackOptions::texels_per_unit` spills charts over).
    pub pages: u32,
    /// Summed UV area over the area of the UVs' bounding box.
    pub efficiency: f64,
    /// Which charts were built and kept: compact maps only, or compact and plain (see
    /// [`atlas`]) with the one kept.
    pub variant: Variant,
    /// Whether the charts come from the second, wider segmentation ([`AtlasOptions::wide_angle`]).
    pub wide: bool,
    /// What [`crate::mesh::repair`] changed to make the mesh manifold (nothing when it was).
    pub repair: RepairReport,
    pub timings: AtlasTimings,
}

/// Which atlas [`atlas`] built and kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Variant {
    /// Compact charts cover under a fifth of the area: one atlas built.
    Single,
    /// Both built; the compact one kept.
    CompactKept,
    /// Both built; the plain one kept.
    PlainKept,
}

impl Atlas {
    /// UV vertex of every polygon corner of `mesh` (the input of [`atlas`]): whole polygons lie
    /// in one chart and their diagonals are never cut, so the polygon's triangles agree.
    pub fn corner_uv(&self, mesh: &Mesh) -> Vec<u32> {
        mesh.polygon_corners(&self.triangles)
    }
}

/// Builds an atlas of `mesh`: every triangle lands in exactly one chart.
///
/// A mesh with non-manifold edges is repaired first ([`crate::mesh::repair`]: radial pairing,
/// seams where sheets meet, faces wound against their piece reversed for flattening,
/// duplicates apart); vertices where several fans
/// meet and separate components simply become separate charts.
pub fn atlas(mesh: &Mesh, opts: &AtlasOptions) -> Result<Atlas> {
    atlas_with(mesh, opts, &|_| true)
}

/// [`atlas`] with a progress callback, called from the atlas's threads (hence `Sync`) at every
/// stage's start and end, every chart flattened, and at least every
/// [`super::progress::HEARTBEAT`] while charts are flattened; returning `false` cancels: the
/// atlas stops at the next step of a chart (an ARAP iteration, a cut, a map) and returns
/// [`Error::Cancelled`].
pub fn atlas_with(
    mesh: &Mesh,
    opts: &AtlasOptions,
    progress: &(dyn Fn(&AtlasProgress) -> bool + Sync),
) -> Result<Atlas> {
    // Splits recurse (in parallel) once per level: threads with deep stacks, as many as the
    // caller's pool has (the result does not depend on their number).
    match rayon::ThreadPoolBuilder::new()
        .num_threads(rayon::current_num_threads())
        .stack_size(ATLAS_STACK)
        .build()
    {
        Ok(pool) => pool.install(|| atlas_in_pool(mesh, opts, progress)),
        Err(_) => atlas_in_pool(mesh, opts, progress),
    }
}

/// Per chart, whether it is mirrored for the input's winding: where the repair reversed
/// (`reversed`, per triangle) more of the chart's 3D area than it kept, or as much with its
/// first triangle reversed. Its faces are then positive as written where they are the input's
/// majority orientation, which is how [`super::quality`] judges a chart (areas summed in
/// triangle order there and here, so both decide a near tie alike).
fn mirrored(all: &[Piece], reversed: &[bool], area: &[f64]) -> Vec<bool> {
    if !reversed.contains(&true) {
        return vec![false; all.len()];
    }
    let mut chart = vec![u32::MAX; reversed.len()];
    for (c, p) in all.iter().enumerate() {
        for &t in &p.tris {
            chart[t as usize] = c as u32;
        }
    }
    // Per chart: area kept, area reversed, whether its first triangle is reversed.
    let mut sum = vec![(0.0f64, 0.0f64, None::<bool>); all.len()];
    for (t, &c) in chart.iter().enumerate().filter(|p| *p.1 != u32::MAX) {
        let k = &mut sum[c as usize];
        if reversed[t] {
            k.1 += area[t];
        } else {
            k.0 += area[t];
        }
        k.2.get_or_insert(reversed[t]);
    }
    sum.iter()
        .map(|&(kept, rev, first)| rev > kept || (rev == kept && first == Some(true)))
        .collect()
}

/// Stack of each atlas thread: room for thousands of nested splits.
const ATLAS_STACK: usize = 64 << 20;

/// [`atlas_of`] segments again with the wider cone up to this many charts …
const WIDE_CHARTS: usize = 8;

/// … on meshes of at most this many triangles (a second unwrap of 20k triangles takes
/// about 0.2 s here).
const WIDE_TRIANGLES: usize = 20_000;

fn atlas_in_pool(
    mesh: &Mesh,
    opts: &AtlasOptions,
    progress: &(dyn Fn(&AtlasProgress) -> bool + Sync),
) -> Result<Atlas> {
    (opts.limits).check_job(mesh.source.as_deref(), Job::Atlas, mesh.num_faces() as u64)?;
    let topo = Topology::new(mesh);
    let ropts = RepairOptions {
        materials: true,
        hard_angle: opts.hard_angle,
        reorient: true,
    };
    if !needs_repair(mesh, &topo, &ropts) {
        return atlas_of(mesh, topo, &[], opts, progress);
    }
    tell(progress, Stage::Repair, 0, 1)?;
    let t_repair = Instant::now();
    let rep = repair(mesh, &topo, &ropts);
    drop(topo);
    if let Some(e) = crate::mesh::validate::non_manifold_edge(&rep.mesh, &rep.topo) {
        return Err(e.into());
    }
    tell(progress, Stage::Repair, 1, 1)?;
    let crate::mesh::repair::Repaired {
        mesh: wm,
        topo: wt,
        xref,
        reoriented,
        report,
    } = rep;
    let mut at = atlas_of(&wm, wt, &reoriented, opts, progress)?;
    for x in &mut at.xref {
        *x = xref[*x as usize];
    }
    // Faces reversed for flattening get the input's winding back (negative as written,
    // positive against their chart's orientation).
    for (tri, _) in at.triangles.iter_mut().zip(&reoriented).filter(|p| *p.1) {
        tri.swap(1, 2);
    }
    at.repair = report;
    at.timings.repair = t_repair.elapsed().as_secs_f64() - at.timings.total;
    Ok(at)
}

/// The atlas of a mesh without non-manifold edges, `topo` its topology; the triangles in
/// `reversed` (empty: none) are the input's reversed by the repair.
///
/// Where a few large charts decide the packing, their shapes matter more than a second
/// unwrap costs: a mesh of at most [`WIDE_TRIANGLES`] triangles whose atlas has 2 to
/// [`WIDE_CHARTS`] charts is segmented again with [`AtlasOptions::wide_angle`], and that atlas
/// kept where it has no more charts and a higher packing efficiency.
fn atlas_of(
    mesh: &Mesh,
    topo: Topology,
    reversed: &[bool],
    opts: &AtlasOptions,
    progress: &(dyn Fn(&AtlasProgress) -> bool + Sync),
) -> Result<Atlas> {
    let once = |o: &AtlasOptions, max: usize| atlas_once(mesh, &topo, reversed, o, progress, max);
    let first = once(opts, usize::MAX)?
        .ok_or_else(|| Error::Invalid("internal: an atlas without a chart bound".into()))?;
    let Some(wide) = opts.wide_angle.filter(|&w| w > opts.charts.max_angle) else {
        return Ok(first);
    };
    // One chart stays one under a wider cone.
    let n = first.charts.len();
    if !(2..=WIDE_CHARTS).contains(&n) || mesh.num_triangles() > WIDE_TRIANGLES {
        return Ok(first);
    }
    let o = AtlasOptions {
        charts: ChartOptions {
            max_angle: wide,
            ..opts.charts
        },
        ..*opts
    };
    let t = Instant::now();
    match once(&o, first.charts.len())? {
        Some(mut second) if second.efficiency > first.efficiency => {
            second.wide = true;
            second.timings.total += first.timings.total;
            Ok(second)
        }
        _ => {
            let mut first = first;
            first.timings.total += t.elapsed().as_secs_f64();
            Ok(first)
        }
    }
}

/// [`atlas_of`] with one segmentation; `None` (nothing packed) where it gives more than
/// `max_charts` charts.
fn atlas_once(
    mesh: &Mesh,
    topo: &Topology,
    reversed: &[bool],
    opts: &AtlasOptions,
    progress: &(dyn Fn(&AtlasProgress) -> bool + Sync),
    max_charts: usize,
) -> Result<Option<Atlas>> {
    let t0 = Instant::now();
    if let Some(m) = opts.max_stretch
        && !(m >= 1.0)
    {
        return Err(Error::Invalid(format!(
            "--max-stretch must be at least 1 (the L2 stretch of an isometry); got {m}"
        )));
    }
    let nt = mesh.num_triangles();
    if nt == 0 {
        let mut e = crate::error::MeshError::new(MeshErrorKind::NoFaces);
        e.path = mesh.source.clone();
        return Err(e.into());
    }
    // A NaN or infinite coordinate would reach the maps and the packer as garbage.
    let used = mesh.referenced();
    if let Some(v) = (0..mesh.num_vertices())
        .find(|&v| used[v] && mesh.positions[v].iter().any(|x| !x.is_finite()))
    {
        return Err(mesh
            .error_at_vertex(MeshErrorKind::NonFiniteCoordinate, v)
            .into());
    }
    tell(progress, Stage::Segment, 0, 1)?;
    let seg = segment(mesh, topo, &opts.charts);
    // Whole polygons: each face goes to the chart of its first triangle.
    let mut regions: Vec<Vec<u32>> = Vec::new();
    let mut face_first = vec![0u32; mesh.num_faces() + 1];
    for (t, &f) in mesh.tri_face.iter().enumerate().rev() {
        face_first[f as usize] = t as u32;
    }
    face_first[mesh.num_faces()] = nt as u32;
    for f in 0..mesh.num_faces() {
        let c = seg[face_first[f] as usize] as usize;
        if c >= regions.len() {
            regions.resize(c + 1, Vec::new());
        }
        regions[c].push(f as u32);
    }
    let segmented = regions.len();
    let t_seg = t0.elapsed().as_secs_f64();
    tell(progress, Stage::Segment, 1, 1)?;

    let t1 = Instant::now();
    let tri_area = crate::geometry::Frames::new(mesh).area;
    let faces = Faces {
        mesh,
        first: &face_first,
        area: tri_area.iter().sum(),
        memo: Default::default(),
    };
    // Every region flattened counts once (twice where the plain variant runs too); a `false`
    // from the callback stops the regions not yet started, and the charts being flattened at
    // their next step (`Poll`).
    let total = regions.len();
    let poll = Poll::new(progress, Stage::Parameterize, total);
    let run = |r: &Vec<u32>, compact: bool| {
        poll.check()?;
        let u = unwrap_region(&faces, r.clone(), opts, compact, &poll);
        poll.chart_done();
        u
    };
    tell(progress, Stage::Parameterize, 0, total)?;
    let first: Vec<Unwrapped> = regions
        .par_iter()
        .map(|r| run(r, true))
        .collect::<Result<_>>()?;
    // Compact maps (holes kept, or short seams) give fewer charts, but pack badly when nothing
    // fills the holes or the shape is a long arc: the regions that have one are also unwrapped
    // plainly (spanning-tree cuts, splits), both atlases are packed, and the one with the
    // higher `efficiency − CHART_COST · ln(charts)` is kept (the first on a tie).
    // Small compact charts cannot change the packing much: only where they cover at least
    // COMPACT_SHARE of the area. The plain unwrap takes every part that was not a compact map
    // from the compact one's memo (`Faces::memo`): only the compact charts are flattened anew.
    let compact: f64 = first.iter().map(|u| u.compact_area).sum();
    let rerun = compact >= COMPACT_SHARE * faces.area;
    if !rerun {
        faces.memo_clear();
    }
    poll.restart();
    let plain: Vec<Option<Unwrapped>> = regions
        .par_iter()
        .zip(&first)
        .map(|(r, u)| {
            if rerun && u.compact_area > 0.0 {
                run(r, false).map(Some)
            } else {
                Ok(None)
            }
        })
        .collect::<Result<_>>()?;
    if poll.stopped() {
        return Err(Error::Cancelled);
    }
    faces.memo_clear();
    let t_param = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    tell(progress, Stage::Absorb, 0, 1)?;
    let gather = |alt: bool| -> (Vec<&Piece>, usize) {
        let mut all = Vec::new();
        let mut splits = 0;
        for (u, c) in first.iter().zip(&plain) {
            let u = match c {
                Some(c) if alt => c,
                _ => u,
            };
            all.extend(&u.pieces);
            splits += u.splits;
        }
        (all, splits)
    };
    // A chart in which most of the area is reversed (see `mirrored`) is packed mirrored.
    let pack_poll = Poll::new(progress, Stage::Pack, 1);
    let pack_all = |all: &[Piece]| {
        let flip = mirrored(all, reversed, &tri_area);
        let charts: Vec<ChartUv> = all
            .iter()
            .zip(&flip)
            .map(|(p, &m)| ChartUv {
                uv: if m {
                    p.uv.iter().map(|q| [-q[0], q[1]]).collect()
                } else {
                    p.uv.clone()
                },
                tris: p.local.clone(),
            })
            .collect();
        pack_with(&charts, &opts.pack, &|| pack_poll.go())
    };
    // Small charts join a neighbour where the union is a valid chart (super::merge).
    let absorb =
        |all: &[&Piece]| absorb_small(all, mesh, topo, &tri_area, opts, faces.area, SMALL_SHARE);
    let two = plain.iter().any(Option::is_some);
    let ((all, splits, absorbed), alt) = rayon::join(
        || {
            let (all, splits) = gather(false);
            let (all, absorbed) = absorb(&all);
            (all, splits, absorbed)
        },
        || {
            two.then(|| {
                let (alt, splits) = gather(true);
                let (alt, absorbed) = absorb(&alt);
                (alt, splits, absorbed)
            })
        },
    );
    let t_absorb = t2.elapsed().as_secs_f64();
    tell(progress, Stage::Absorb, 1, 1)?;
    let fewest = alt.as_ref().map_or(all.len(), |a| a.0.len().min(all.len()));
    if fewest > max_charts {
        return Ok(None);
    }
    tell(progress, Stage::Pack, 0, 1)?;
    let t2 = Instant::now();
    // Both atlases are packed side by side (each packing is deterministic on its own).
    let (packing, alt_packing) = rayon::join(
        || pack_all(&all),
        || alt.as_ref().map(|a| pack_all(&a.0)).transpose(),
    );
    let mut packing = packing?;
    let (mut all, mut splits, mut absorbed) = (all, splits, absorbed);
    let mut variant = Variant::Single;
    if let (Some(p), Some((alt, alt_splits, alt_absorbed))) = (alt_packing?, alt) {
        variant = Variant::CompactKept;
        let score =
            |p: &super::pack::Packing, n: usize| p.efficiency - CHART_COST * (n.max(1) as f64).ln();
        if score(&p, alt.len()) > score(&packing, all.len()) {
            (all, splits, absorbed, packing) = (alt, alt_splits, alt_absorbed, p);
            variant = Variant::PlainKept;
        }
    }
    let t_pack = t2.elapsed().as_secs_f64();
    tell(progress, Stage::Pack, 1, 1)?;

    let mut uv = Vec::new();
    let mut xref = Vec::new();
    let mut triangles = vec![[0u32; 3]; nt];
    let mut triangle_chart = vec![0u32; nt];
    let mut infos = Vec::with_capacity(all.len());
    for (c, (p, puv)) in all.iter().zip(&packing.uv).enumerate() {
        let first = uv.len() as u32;
        uv.extend_from_slice(puv);
        xref.extend_from_slice(&p.xref);
        for (&t, l) in p.tris.iter().zip(&p.local) {
            triangles[t as usize] = l.map(|v| v + first);
            triangle_chart[t as usize] = c as u32;
        }
        infos.push(ChartInfo {
            triangles: p.tris.len(),
            first_vertex: first,
            vertices: p.uv.len() as u32,
            stretch: p.stretch,
            method: p.method,
            page: packing.placements[c].page,
        });
    }
    Ok(Some(Atlas {
        uv,
        xref,
        triangles,
        triangle_chart,
        charts: infos,
        segmented,
        splits,
        absorbed,
        width: packing.width,
        height: packing.height,
        pages: packing.pages,
        efficiency: packing.efficiency,
        variant,
        wide: false,
        repair: RepairReport::default(),
        timings: AtlasTimings {
            repair: 0.0,
            segment: t_seg,
            parameterize: t_param,
            absorb: t_absorb,
            pack: t_pack,
            total: t0.elapsed().as_secs_f64(),
        },
    }))
}

/// The input's faces and the first triangle of each (`first[f]..first[f + 1]`).
struct Faces<'a> {
    mesh: &'a Mesh,
    first: &'a [u32],
    /// The mesh's 3D area.
    area: f64,
    /// What [`flatten`] made of each region in compact mode, where it was not a compact map:
    /// the plain unwrap would make the same of it, so it takes it from here.
    memo: std::sync::Mutex<std::collections::HashMap<Vec<u32>, Outcome>>,
}

impl Faces<'_> {
    fn tris(&self, f: u32) -> std::ops::Range<u32> {
        self.first[f as usize]..self.first[f as usize + 1]
    }

    fn memo(&self) -> std::sync::MutexGuard<'_, std::collections::HashMap<Vec<u32>, Outcome>> {
        self.memo.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn memo_clear(&self) {
        *self.memo() = Default::default();
    }
}

/// A region of whole faces as a mesh of its own.
fn submesh(faces: &Faces, region: &[u32]) -> Result<Sub> {
    let mesh = faces.mesh;
    let mut local = std::collections::HashMap::new();
    let mut xref = Vec::new();
    let mut polys = Vec::with_capacity(region.len());
    let mut tris = Vec::new();
    let mut face_tri = Vec::with_capacity(region.len());
    for &f in region {
        face_tri.push(tris.len());
        let poly: Vec<u32> = mesh
            .face(f as usize)
            .iter()
            .map(|&v| {
                *local.entry(v).or_insert_with(|| {
                    xref.push(v);
                    xref.len() as u32 - 1
                })
            })
            .collect();
        polys.push(poly);
        tris.extend(faces.tris(f));
    }
    let positions = xref.iter().map(|&v| mesh.positions[v as usize]).collect();
    let mut sub = Mesh::from_polygons(positions, &polys)?;
    if sub.num_triangles() != tris.len() {
        return Err(Error::Invalid(format!(
            "internal: a chart's {} faces triangulate to {} triangles, not the input's {}",
            region.len(),
            sub.num_triangles(),
            tris.len()
        )));
    }
    // The input's own fans (a polygon's fan is chosen against the whole mesh, so the
    // submesh's may differ); each polygon keeps its number of triangles.
    sub.triangles = tris
        .iter()
        .map(|&t| mesh.triangles[t as usize].map(|v| local[&v]))
        .collect();
    Ok(Sub {
        mesh: sub,
        xref,
        tris,
        face_tri,
    })
}

/// A region as a mesh of its own.
struct Sub {
    mesh: Mesh,
    /// Input vertex of each vertex.
    xref: Vec<u32>,
    /// Input triangle of each triangle.
    tris: Vec<u32>,
    /// First triangle of each of the region's faces.
    face_tri: Vec<usize>,
}

/// Flattens one region (whole faces) into valid charts. With `compact`, a genus-0 chart with
/// holes keeps them when its map is valid, and a chart whose map fails on the spanning-tree
/// cut tries the short cut before it is split. The parts of a region (components, pieces of
/// a cut, the halves of a split) are flattened in parallel and concatenated in order: the
/// same charts in the same order whatever the number of threads.
fn unwrap_region(
    faces: &Faces,
    region: Vec<u32>,
    opts: &AtlasOptions,
    compact: bool,
    poll: &Poll,
) -> Result<Unwrapped> {
    poll.check()?;
    let Sub {
        mesh: sub,
        xref,
        tris,
        face_tri,
    } = submesh(faces, &region)?;
    let topo = Topology::new(&sub);
    // The region's faces by the label of their first triangle, at least two parts when there
    // are two faces (halving the face list if every face got one label), so that every pass
    // makes progress.
    let parts_of = |label: &[u32], n: usize| -> Vec<Vec<u32>> {
        let mut parts = vec![Vec::new(); n];
        for (&f, &t) in region.iter().zip(&face_tri) {
            parts[label[t] as usize].push(f);
        }
        let mut parts: Vec<Vec<u32>> = parts.into_iter().filter(|p| !p.is_empty()).collect();
        if parts.len() == 1
            && let Some(mut a) = parts.pop()
        {
            let b = a.split_off(a.len() / 2);
            parts = vec![a, b];
        }
        parts
    };
    let each = |parts: Vec<Vec<u32>>, splits: usize| -> Result<Unwrapped> {
        let done: Vec<Unwrapped> = parts
            .into_par_iter()
            .map(|p| unwrap_region(faces, p, opts, compact, poll))
            .collect::<Result<_>>()?;
        let mut u = Unwrapped {
            pieces: Vec::new(),
            splits,
            compact_area: 0.0,
        };
        for d in done {
            u.pieces.extend(d.pieces);
            u.splits += d.splits;
            u.compact_area += d.compact_area;
        }
        Ok(u)
    };
    if topo.components.len() > 1 {
        // One region per connected component.
        return each(parts_of(&topo.tri_component, topo.components.len()), 0);
    }
    // A region with a handle, cut to a disk, rarely maps validly and costs a full try: it is
    // split across its middle without one.
    if topo.components[0].genus > 0.0 && region.len() > 1 {
        return each(parts_of(&bisect(&sub, &topo, None), 2), 1);
    }
    let mut compact_area = 0.0;
    // A region's outcome in plain mode is its compact-mode outcome unless that was a compact
    // map (flatten tries the compact maps first and falls back to the plain steps).
    let memo = if compact {
        None
    } else {
        faces.memo().remove(&region)
    };
    let outcome = match memo {
        Some(o) => o,
        None => flatten(&sub, &topo, opts, faces.area, compact, poll)?,
    };
    // A map cut short is not an outcome.
    poll.check()?;
    if compact && !matches!(outcome, Outcome::Compact(_)) {
        faces.memo().insert(region.clone(), outcome.clone());
    }
    let flat = match outcome {
        Outcome::Compact(f) => {
            compact_area += f
                .triangles
                .iter()
                .map(|t| signed_area(&f.uv, t))
                .sum::<f64>();
            f
        }
        // The cut came apart (fans meeting at a vertex only): one region per piece.
        Outcome::Parts(comp, n) if region.len() > 1 => return each(parts_of(&comp, n), 0),
        Outcome::Invalid(hint) if region.len() > 1 => {
            return each(parts_of(&bisect(&sub, &topo, hint), 2), 1);
        }
        Outcome::Stretched if region.len() > 1 => {
            return each(parts_of(&bisect_normals(&sub, &topo), 2), 1);
        }
        Outcome::Flat(f) => f,
        // A single face that no map makes valid (degenerate in 3D): kept as it is.
        Outcome::Parts(..) | Outcome::Invalid(_) | Outcome::Stretched => single_face(&sub),
    };
    Ok(Unwrapped {
        splits: 0,
        compact_area,
        pieces: vec![Piece {
            local: flat.triangles,
            xref: flat.xref.iter().map(|&v| xref[v as usize]).collect(),
            tris,
            uv: flat.uv,
            stretch: flat.stretch,
            method: flat.method,
        }],
    })
}

/// What [`unwrap_region`] made of a region.
struct Unwrapped {
    pieces: Vec<Piece>,
    /// Validity splits.
    splits: usize,
    /// 3D area of the charts with a compact map (see [`flatten`]).
    compact_area: f64,
}

/// A flattened chart over its cut vertices.
#[derive(Clone)]
struct Flat {
    triangles: Vec<[u32; 3]>,
    /// Submesh vertex of each UV vertex.
    xref: Vec<u32>,
    uv: Vec<[f64; 2]>,
    stretch: f64,
    method: ChartMethod,
}

/// With `--method arap`, the LSCM map of a chart whose ARAP map is not valid is kept only up
/// to this L2 stretch; beyond it the chart is split.
const LSCM_FALLBACK_STRETCH: f64 = 1.01;

/// Cuts a connected submesh to a disk and flattens it.
fn flatten(
    sub: &Mesh,
    topo: &Topology,
    opts: &AtlasOptions,
    total: f64,
    compact: bool,
    poll: &Poll,
) -> Result<Outcome> {
    if sub.num_triangles() == 1 {
        let f = single_face(sub);
        let frames = crate::geometry::Frames::new(sub);
        return Ok(
            match valid(sub, &f.triangles, &f.uv, &frames, None, opts, total) {
                Ok(_) => Outcome::Flat(f),
                Err(_) => Outcome::Invalid(None),
            },
        );
    }
    // A genus-0 chart with holes (an annulus, a disk with holes) is planar as it is: left
    // uncut it keeps its holes, which the packer fills, where a cut opens it into an arc.
    // Its map is kept when valid (every triangle positive, every ring winding once and no
    // boundary edges crossing leave each point of the plane covered 0 or 1 times).
    let c = &topo.components;
    if compact
        && c.len() == 1
        && c[0].boundary_loops.len() >= 2
        && c[0].genus == 0.0
        && topo.non_manifold_vertices.is_empty()
        && topo.orientation_flips.is_empty()
    {
        let p = Prepared::new(sub.clone());
        let xref: Vec<u32> = (0..sub.num_vertices() as u32).collect();
        if let Outcome::Flat(f) = map_chart(&p, &xref, opts, total, poll) {
            return Ok(Outcome::Compact(f));
        }
    }
    // The spanning-tree cut first (its longer seams tend to open rings into shapes that
    // pack well); where its map is not valid, in compact mode the short cut (Gu et al.) is
    // tried before splitting, on charts large enough to matter (5% of the area or more).
    let large = || crate::geometry::Frames::new(sub).area.iter().sum::<f64>() >= FILL_SHARE * total;
    let methods: &[CutMethod] = if compact && large() {
        &[CutMethod::Spanning, CutMethod::Short]
    } else {
        &[CutMethod::Spanning]
    };
    let mut first = None;
    for &method in methods {
        poll.check()?;
        let cut = crate::mesh::cut::cut_to_disk_with(sub, topo, method)?;
        let cm = Mesh::from_triangles(cut.positions(sub), cut.triangles.clone())?;
        let p = Prepared::new(cm);
        if p.topo.components.len() > 1 {
            // The spanning-tree cut came apart (fans meeting at a vertex): split there. A short
            // cut that comes apart is not used.
            if method == CutMethod::Short {
                break;
            }
            return Ok(Outcome::Parts(
                p.topo.tri_component.clone(),
                p.topo.components.len(),
            ));
        }
        match map_chart(&p, &cut.xref, opts, total, poll) {
            Outcome::Flat(f) if method == CutMethod::Short => return Ok(Outcome::Compact(f)),
            Outcome::Flat(f) => return Ok(Outcome::Flat(f)),
            o => {
                if first.is_none() {
                    first = Some(o);
                }
                if cut.seams.is_empty() {
                    break;
                }
            }
        }
    }
    Ok(first.unwrap_or(Outcome::Invalid(None)))
}

/// The start map of a chart (LSCM, or BFF for a large disk), and ARAP from it when asked,
/// of a connected chart `p` (vertex `i` over submesh vertex `xref[i]`): the first valid map,
/// else where the first map failed.
///
/// A disk of at least [`BFF_START_VERTICES`] vertices starts from its boundary-first
/// flattening, whose scalar factorisation costs about an eighth of LSCM's coupled one (the
/// LSCM factor dominates a large chart's time). ARAP from it keeps the boundary's lengths and
/// can bring the boundary into contact, so it is tried after all iterations, then halfway,
/// then BFF itself; where none is valid the chart is split at the fault, which on large charts
/// costs less than LSCM's start (measurements in BENCHMARKS.md).
fn map_chart(p: &Prepared, xref: &[u32], opts: &AtlasOptions, total: f64, poll: &Poll) -> Outcome {
    if !poll.go() {
        return Outcome::Invalid(None);
    }
    if opts.method == ChartMethod::Arap
        && p.mesh.num_vertices() >= BFF_START_VERTICES
        && p.topo.boundary_loops.len() == 1
        && let Ok(b) = bff(p, None)
    {
        return from_start(p, xref, opts, total, b.uv, ChartMethod::Bff, poll);
    }
    let Ok(l) = lscm(p, None) else {
        return Outcome::Invalid(None);
    };
    from_start(p, xref, opts, total, l.uv, ChartMethod::Lscm, poll)
}

/// Disks of at least this many vertices start ARAP from BFF ([`map_chart`]).
const BFF_START_VERTICES: usize = 40_000;

/// [`map_chart`] from the start map `start` (made by `method`): ARAP's maps from it when
/// asked (after all iterations, and for a BFF start also halfway), then the start map itself.
fn from_start(
    p: &Prepared,
    xref: &[u32],
    opts: &AtlasOptions,
    total: f64,
    start: Vec<[f64; 2]>,
    method: ChartMethod,
    poll: &Poll,
) -> Outcome {
    let mut candidates = Vec::with_capacity(3);
    // Cancelled: the caller discards what comes back.
    if !poll.go() {
        return Outcome::Invalid(None);
    }
    if opts.method == ChartMethod::Arap
        && let Ok(mut a) = Arap::new(
            p,
            &start,
            ArapOptions {
                iterations: opts.arap_iterations,
                tol: 1e-4,
                fixed_vertex: None,
                ..Default::default()
            },
        )
    {
        let half = if method == ChartMethod::Bff {
            opts.arap_iterations / 2
        } else {
            0
        };
        let mut early = None;
        if half > 0 && a.solve(half, |_, _| poll.go()).is_ok() {
            early = a.uv().ok();
        }
        if a.solve(opts.arap_iterations - half, |_, _| poll.go())
            .is_ok()
            && let Ok(uv) = a.uv()
        {
            // Converged by halfway, the two maps are one: it is checked once.
            if early.as_ref() == Some(&uv) {
                early = None;
            }
            candidates.push((uv, ChartMethod::Arap));
        }
        if let Some(uv) = early {
            candidates.push((uv, ChartMethod::Arap));
        }
    }
    candidates.push((start, method));
    let mut fault = None;
    let mut why = None;
    for (uv, method) in candidates {
        if !poll.go() {
            return Outcome::Invalid(None);
        }
        let (uv, stretch) = match valid(
            &p.mesh,
            &p.mesh.triangles,
            &uv,
            &p.frames,
            Some(&p.topo),
            opts,
            total,
        ) {
            Ok(v) => v,
            Err(w) => {
                // Located only where the map failed (the first failing map's fault).
                if why.is_none() {
                    why = Some(w);
                }
                if fault.is_none() && w == Why::Map {
                    fault = find_fault(p, &uv);
                }
                continue;
            }
        };
        // Where ARAP was asked for and failed, a stretched start map is not kept: the two
        // halves will get ARAP maps instead.
        if opts.method == ChartMethod::Arap
            && method != ChartMethod::Arap
            && stretch > LSCM_FALLBACK_STRETCH
        {
            return Outcome::Invalid(None);
        }
        let flat = Flat {
            triangles: p.mesh.triangles.clone(),
            xref: xref.to_vec(),
            uv,
            stretch,
            method,
        };
        return Outcome::Flat(flat);
    }
    // A map that is valid but too stretched is split where its normals part.
    if why == Some(Why::Stretch) && fault.is_none() {
        return Outcome::Stretched;
    }
    Outcome::Invalid(fault)
}

/// What [`flatten`] made of a region.
#[derive(Clone)]
enum Outcome {
    Flat(Flat),
    /// A valid map that only `compact` mode makes: holes kept, or the short cut.
    Compact(Flat),
    /// No valid map; where known, two cut vertices at the fault (a crossing's two edges, or
    /// a vertex whose ring winds twice, given twice) for the split to separate.
    Invalid(Option<[u32; 2]>),
    /// A valid map over the stretch bounds: the chart is split by its normals.
    Stretched,
    /// The cut has several pieces: the piece of each triangle, and their number.
    Parts(Vec<u32>, usize),
}

/// A one-face submesh laid out isometrically (first edge along +u).
fn single_face(sub: &Mesh) -> Flat {
    let n = sub.num_vertices();
    let pos = &sub.positions;
    let sub3 = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let e = sub3(pos[1 % n], pos[0]);
    let le = dot(e, e).sqrt();
    let ex = if le > 0.0 {
        e.map(|x| x / le)
    } else {
        [1.0, 0.0, 0.0]
    };
    // A polygon's corners projected on the plane of its first triangle.
    let nrm = {
        let f = sub3(pos[2 % n], pos[0]);
        [
            e[1] * f[2] - e[2] * f[1],
            e[2] * f[0] - e[0] * f[2],
            e[0] * f[1] - e[1] * f[0],
        ]
    };
    let ey = [
        nrm[1] * ex[2] - nrm[2] * ex[1],
        nrm[2] * ex[0] - nrm[0] * ex[2],
        nrm[0] * ex[1] - nrm[1] * ex[0],
    ];
    let ly = dot(ey, ey).sqrt();
    let ey = if ly > 0.0 {
        ey.map(|x| x / ly)
    } else {
        [0.0; 3]
    };
    let uv = pos
        .iter()
        .map(|&p| {
            let d = sub3(p, pos[0]);
            [dot(d, ex), dot(d, ey)]
        })
        .collect();
    Flat {
        triangles: sub.triangles.clone(),
        xref: (0..n as u32).collect(),
        uv,
        stretch: 1.0,
        method: ChartMethod::Lscm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cancellation point that never cancels.
    fn going() -> Poll<'static> {
        Poll::new(&|_| true, Stage::Parameterize, 1)
    }

    #[test]
    fn a_cancelled_poll_stops_a_chart_before_its_map() {
        let mesh = annulus(4, 24);
        let topo = Topology::new(&mesh);
        let area = crate::geometry::Frames::new(&mesh).area.iter().sum();
        let stop = Poll::new(&|_| false, Stage::Parameterize, 1);
        stop.chart_done();
        let r = flatten(&mesh, &topo, &AtlasOptions::default(), area, false, &stop);
        assert!(matches!(r, Err(Error::Cancelled)));
    }

    /// A planar annulus: `rings` + 1 circles from radius 1 to 2, `seg` vertices each.
    fn annulus(rings: usize, seg: usize) -> Mesh {
        let mut pos = Vec::new();
        for i in 0..=rings {
            let r = 1.0 + i as f64 / rings as f64;
            for j in 0..seg {
                let a = std::f64::consts::TAU * j as f64 / seg as f64;
                pos.push([r * a.cos(), r * a.sin(), 0.0]);
            }
        }
        let id = |i: usize, j: usize| (i * seg + j % seg) as u32;
        let mut tris = Vec::new();
        for i in 0..rings {
            for j in 0..seg {
                tris.push([id(i, j), id(i, j + 1), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i + 1, j)]);
            }
        }
        Mesh::from_triangles(pos, tris).expect("annulus")
    }

    /// A spherical cap of 40717 vertices (over [`BFF_START_VERTICES`]) maps from its BFF start
    /// as from LSCM's: both valid ARAP maps whose stretch above 1 agrees to 0.1%.
    #[test]
    fn a_large_disk_starts_from_bff_as_well_as_from_lscm() {
        let (pts, tris) = crate::methods::tests::hex_disk(116);
        let t0 = std::f64::consts::FRAC_PI_3;
        let pos: Vec<[f64; 3]> = pts
            .iter()
            .map(|q| {
                let r = q[0].hypot(q[1]);
                let (c, s) = if r > 0.0 {
                    (q[0] / r, q[1] / r)
                } else {
                    (1.0, 0.0)
                };
                let th = r * t0;
                [th.sin() * c, th.sin() * s, th.cos()]
            })
            .collect();
        let p = Prepared::new(Mesh::from_triangles(pos, tris).unwrap());
        assert!(p.mesh.num_vertices() >= BFF_START_VERTICES);
        let opts = AtlasOptions {
            stretch_share: None,
            ..Default::default()
        };
        let total = p.total_area();
        let xref: Vec<u32> = (0..p.mesh.num_vertices() as u32).collect();
        let Outcome::Flat(b) = map_chart(&p, &xref, &opts, total, &going()) else {
            panic!("no valid map from BFF");
        };
        let l = lscm(&p, None).unwrap();
        let Outcome::Flat(a) =
            from_start(&p, &xref, &opts, total, l.uv, ChartMethod::Lscm, &going())
        else {
            panic!("no valid map from LSCM");
        };
        assert_eq!((a.method, b.method), (ChartMethod::Arap, ChartMethod::Arap));
        assert!(b.stretch > 1.0 && a.stretch > 1.0);
        assert!(
            ((b.stretch - 1.0) / (a.stretch - 1.0) - 1.0).abs() < 1e-3,
            "stretch from BFF {} from LSCM {}",
            b.stretch,
            a.stretch
        );
    }

    #[test]
    fn a_planar_annulus_keeps_its_hole_and_its_shape() {
        let mesh = annulus(4, 32);
        let topo = Topology::new(&mesh);
        let opts = AtlasOptions::default();
        let area: f64 = crate::geometry::Frames::new(&mesh).area.iter().sum();
        let Ok(Outcome::Compact(f)) = flatten(&mesh, &topo, &opts, area, true, &going()) else {
            panic!("a planar annulus has a valid map without a cut");
        };
        // Every vertex once (no seam), and the map a similarity of the plane (LSCM and ARAP
        // reproduce a planar mesh; scaled to the 3D area, a rigid motion): every edge keeps
        // its length, to rounding.
        assert_eq!(f.uv.len(), mesh.num_vertices());
        assert_eq!(f.xref, (0..mesh.num_vertices() as u32).collect::<Vec<_>>());
        for t in &f.triangles {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                let (p, q) = (mesh.positions[a], mesh.positions[b]);
                let l3 = (p[0] - q[0]).hypot(p[1] - q[1]);
                let l2 = (f.uv[a][0] - f.uv[b][0]).hypot(f.uv[a][1] - f.uv[b][1]);
                assert!((l2 - l3).abs() < 1e-9 * l3, "edge {a}-{b}: {l2} vs {l3}");
            }
        }
        assert!((f.stretch - 1.0).abs() < 1e-9);
        // Cut open instead, the ring gets seams (more UV vertices than input vertices).
        match flatten(&mesh, &topo, &opts, area, false, &going()) {
            Ok(Outcome::Flat(c)) => assert!(c.uv.len() > mesh.num_vertices()),
            Ok(Outcome::Invalid(_)) => {}
            _ => panic!("unexpected outcome cut open"),
        }
    }
}
