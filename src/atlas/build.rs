//! The atlas pipeline, staged as in xatlas: segment into charts ([`super::charts`]), cut each
//! chart to a disk ([`crate::mesh::cut`]), parameterize it (LSCM, or ARAP from LSCM), split
//! any chart that is not valid (`super::chart::valid`) in two and start again on the halves
//! (`super::split`: a chart with a handle is split without a try; one whose map is valid but
//! too stretched is split where its normals part), absorb small charts into a neighbour
//! (`super::merge`), then pack ([`super::pack`]) and emit one UV vertex per chart corner
//! with an `xref` to the input.
//!
//! Imports `super::{chart, charts, flatten, merge, pack, split}`, `mesh`, `geometry`,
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

use super::chart::{Piece, signed_area};
use super::charts::ChartOptions;
use super::charts::segment;
use super::flatten::{Outcome, flatten, single_face};
use super::merge::{SMALL_SHARE, absorb_small};
use super::pack::{ChartUv, pack_with};
pub use super::progress::{AtlasProgress, Stage};
use super::progress::{Poll, tell};
use super::split::{bisect, bisect_normals};
use crate::error::{Error, MeshErrorKind, Result};
use crate::limits::Job;
use crate::mesh::repair::{RepairOptions, RepairReport, needs_repair, repair};
use crate::mesh::{Mesh, Topology};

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
        return atlas_of(mesh, topo, &[], &[], opts, progress);
    }
    tell(progress, Stage::Repair, 0, 1)?;
    let t_repair = Instant::now();
    let rep = repair(mesh, &topo, &ropts);
    drop(topo);
    let seam = rep.seam_vertices(mesh);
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
    let mut at = atlas_of(&wm, wt, &reoriented, &seam, opts, progress)?;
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
/// `reversed` are the input's reversed by the repair, the vertices in `seam` lie on seams it
/// cut (both empty: none).
///
/// Where a few large charts decide the packing, their shapes matter more than a second
/// unwrap costs: a mesh of at most [`WIDE_TRIANGLES`] triangles whose atlas has 2 to
/// [`WIDE_CHARTS`] charts is segmented again with [`AtlasOptions::wide_angle`], and that atlas
/// kept where it has no more charts and a higher packing efficiency.
fn atlas_of(
    mesh: &Mesh,
    topo: Topology,
    reversed: &[bool],
    seam: &[bool],
    opts: &AtlasOptions,
    progress: &(dyn Fn(&AtlasProgress) -> bool + Sync),
) -> Result<Atlas> {
    let once =
        |o: &AtlasOptions, max: usize| atlas_once(mesh, &topo, reversed, seam, o, progress, max);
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
    seam: &[bool],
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
        seam,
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
    /// Per vertex, whether it lies on a seam the repair cut (empty: none).
    seam: &'a [bool],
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
        None => {
            let seam: Vec<bool> = match faces.seam {
                [] => Vec::new(),
                s => xref.iter().map(|&v| s[v as usize]).collect(),
            };
            flatten(&sub, &topo, &seam, opts, faces.area, compact, poll)?
        }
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
