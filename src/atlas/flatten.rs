//! One region flattened: [`flatten`] cuts it to a disk (the spanning-tree cut, then the
//! short cut for a large chart in compact mode, Gu et al. 2002), or keeps a genus-0 chart's
//! holes, maps it ([`map_chart`]: LSCM, or BFF for a large disk, then ARAP from it) and says
//! what came of it ([`Outcome`]): a valid chart, or where and why it is to be split.
//!
//! Imports `super::{chart, progress, split}`, `mesh`, `geometry` and `methods`;
//! `super::build` imports this file, never the reverse.

use super::chart::{AtlasOptions, ChartMethod, FILL_SHARE, Why, oversized, valid};
use super::progress::Poll;
use super::split::find_fault;
use crate::error::Result;
use crate::mesh::cut::CutMethod;
use crate::mesh::{Mesh, Topology};
use crate::methods::arap::{Arap, ArapOptions};
use crate::methods::bff::bff;
use crate::methods::lscm::lscm;
use crate::methods::{Iterative, Prepared};

/// A flattened chart over its cut vertices.
#[derive(Clone)]
pub(super) struct Flat {
    pub(super) triangles: Vec<[u32; 3]>,
    /// Submesh vertex of each UV vertex.
    pub(super) xref: Vec<u32>,
    pub(super) uv: Vec<[f64; 2]>,
    pub(super) stretch: f64,
    pub(super) method: ChartMethod,
}

/// With `--method arap`, the LSCM map of a chart whose ARAP map is not valid is kept only up
/// to this L2 stretch; beyond it the chart is split.
const LSCM_FALLBACK_STRETCH: f64 = 1.01;

/// Cuts a connected submesh to a disk and flattens it; `seam` marks the vertices on seams the
/// repair cut (empty: none).
pub(super) fn flatten(
    sub: &Mesh,
    topo: &Topology,
    seam: &[bool],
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
    // Over the size bounds before a cut adds seams to its boundary: halved unsolved.
    if sub.num_triangles() > 1 && oversized(sub, topo, None, opts) {
        return Ok(Outcome::Invalid(None));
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
        if overfull_boundary_vertex(&p, seam, &xref).is_none()
            && let Outcome::Flat(f) = map_chart(&p, &xref, opts, total, poll)
        {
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
        let outcome = match overfull_boundary_vertex(&p, seam, &cut.xref) {
            Some(v) => {
                let v = cut.xref[v as usize];
                Outcome::Invalid(Some([v, v]))
            }
            // The cut's seams are boundary too.
            None if oversized(&p.mesh, &p.topo, Some(&p.frames), opts) => Outcome::Invalid(None),
            None => map_chart(&p, &cut.xref, opts, total, poll),
        };
        match outcome {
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

/// The vertex of a cut chart `p` on a seam the repair cut (`seam[xref[v]]`) and on the
/// chart's boundary whose 3D angles sum past `2π` the most, by more than [`OVERFULL_EXCESS`]:
/// `2π − Σθ < −OVERFULL_EXCESS`. Such a vertex is the tip of a slit that the repair opened
/// where sheets met; a locally injective map must close its fan below `2π`, which LSCM (angles
/// kept) and ARAP (lengths kept) do not, so the chart is split there without being solved
/// ([`Outcome::Invalid`] with the vertex as the fault). Away from repair seams the same excess
/// is often flattened validly (bff_beetle, os_boot) and the chart is solved.
fn overfull_boundary_vertex(p: &Prepared, seam: &[bool], xref: &[u32]) -> Option<u32> {
    if seam.is_empty() {
        return None;
    }
    let defect = crate::geometry::angle_defects(&p.mesh);
    (0..defect.len())
        .filter(|&v| p.topo.on_boundary[v] && seam[xref[v] as usize])
        .filter(|&v| defect[v] < -OVERFULL_EXCESS)
        .min_by(|&a, &b| defect[a].total_cmp(&defect[b]))
        .map(|v| v as u32)
}

/// Excess of a boundary vertex's angle sum over `2π` (radians) past which its chart is split
/// unsolved ([`overfull_boundary_vertex`]). On the four repaired benchmark meshes (three
/// vertex clusterings, one with double-sided patches), 205 of the 208 charts with a larger
/// excess at a repair seam had no valid map (BENCHMARKS.md).
const OVERFULL_EXCESS: f64 = 0.005;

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
pub(super) enum Outcome {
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
pub(super) fn single_face(sub: &Mesh) -> Flat {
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
    use super::super::progress::Stage;
    use super::*;
    use crate::error::Error;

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
        let r = flatten(
            &mesh,
            &topo,
            &[],
            &AtlasOptions::default(),
            area,
            false,
            &stop,
        );
        assert!(matches!(r, Err(Error::Cancelled)));
    }

    /// A fan of `n` triangles round vertex 0 over the circle `(cos φ, sin φ, a cos 3φ)`, open
    /// along the spoke φ = 0 (vertices 1 and n + 1 lie there): a slit whose tip is vertex 0.
    fn slit_fan(n: usize, a: f64) -> Mesh {
        let mut pos = vec![[0.0; 3]];
        for k in 0..=n {
            let f = std::f64::consts::TAU * k as f64 / n as f64;
            pos.push([f.cos(), f.sin(), a * (3.0 * f).cos()]);
        }
        let tris = (1..=n as u32).map(|k| [0, k, k + 1]).collect();
        Mesh::from_triangles(pos, tris).expect("fan")
    }

    /// The slit's tip on a monkey saddle sums its angles (by `acos` of the spokes' dot
    /// products) past 2π + [`OVERFULL_EXCESS`] and is found on a repair seam (not elsewhere);
    /// in the plane it sums to 2π and is not.
    #[test]
    fn a_slit_tip_on_a_saddle_is_overfull_on_a_repair_seam() {
        let sum = |m: &Mesh| -> f64 {
            m.triangles
                .iter()
                .map(|t| {
                    let [o, b, c] = t.map(|v| glam::DVec3::from_array(m.positions[v as usize]));
                    ((b - o).normalize().dot((c - o).normalize())).acos()
                })
                .sum()
        };
        let saddle = slit_fan(48, 0.5);
        assert!(
            sum(&saddle) > std::f64::consts::TAU + 0.1,
            "{}",
            sum(&saddle)
        );
        let id: Vec<u32> = (0..50).collect();
        let (seam, none) = (vec![true; 50], vec![false; 50]);
        let p = Prepared::new(saddle);
        assert_eq!(overfull_boundary_vertex(&p, &seam, &id), Some(0));
        // Away from repair seams the chart is solved.
        assert_eq!(overfull_boundary_vertex(&p, &none, &id), None);
        assert_eq!(overfull_boundary_vertex(&p, &[], &id), None);
        let flat = slit_fan(48, 0.0);
        assert!((sum(&flat) - std::f64::consts::TAU).abs() < 1e-9);
        assert_eq!(
            overfull_boundary_vertex(&Prepared::new(flat), &seam, &id),
            None
        );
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
        let Ok(Outcome::Compact(f)) = flatten(&mesh, &topo, &[], &opts, area, true, &going())
        else {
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
        match flatten(&mesh, &topo, &[], &opts, area, false, &going()) {
            Ok(Outcome::Flat(c)) => assert!(c.uv.len() > mesh.num_vertices()),
            Ok(Outcome::Invalid(_)) => {}
            _ => panic!("unexpected outcome cut open"),
        }
    }
}
