//! Raster ("Tetris") chart packing (Lévy, Petitjean, Ray and Maillot 2002; as in xatlas).
//!
//! Imports its children and `error` only; nothing else of `atlas::` (`chart` and `build` import
//! it).
//!
//! Charts are scaled to one texel density, each turned by its minimum-area bounding rectangle
//! (rotating calipers over its convex hull, Toussaint 1983) plus 90° steps — never mirrored —
//! rasterised conservatively into bit-row masks dilated by the padding, and placed largest
//! first (ties by chart id), each turn at its first fit in scanline order, found 64 positions
//! at a time from the page rows' clear windows; of the four turns the one that uses the fewest
//! page rows wins (then the earliest). The density is binary-searched (to 0.2%) so that
//! everything fits one page; ranking by position alone is then tried from just above the
//! density reached, and up to 16 charts are also packed in the order of their rectangles'
//! longer side; the most efficient packing is kept. Up to 4 charts, every other order is
//! then searched up from the density reached and kept where it is more efficient (the order
//! decides the gaps a few charts leave). The turns run two at a time, with no
//! hashing and fixed tie-breaks: the same input gives the same bytes whatever the threads.
//!
//! With [`PackOptions::texels_per_unit`] the density is that instead of searched, and charts
//! that do not fit the page go on to further pages (`pages`).
//!
//! This file holds the density search and the public face; the placements are in `raster`
//! (bit masks, first fit), `rects` (MaxRects, shelves) and `hull` (convex hull, minimum-area
//! rectangle), over what `job` describes (the charts, their transform to texels). None of
//! them imports this file.

mod hull;
mod job;
mod pages;
mod raster;
mod rects;

pub use hull::{convex_hull, min_area_angle};
pub use job::{ChartUv, PackMethod};
pub use pages::MAX_PAGES;

use rayon::prelude::*;

use crate::error::{Error, Result};
use job::{Job, Rank, Transform};
use raster::try_pack;
use rects::{max_rects, shelves};

/// Widest page [`PackOptions::texels_per_unit`] sizes to fit (texels).
pub const MAX_RESOLUTION: u32 = 8192;

/// Above this many charts raster and MaxRects placement (whose cost grows with the charts
/// times the page) give way to shelves.
pub const MAX_CHARTS_SEARCHED: usize = 2000;

/// Page and padding, in texels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackOptions {
    pub method: PackMethod,
    /// Texels along the page's longer side; 0 with `texels_per_unit`: the smallest square
    /// page that holds every chart.
    pub resolution: u32,
    /// Empty texels kept around every chart (so two charts are at least this far apart).
    pub padding: u32,
    /// Page width over height.
    pub aspect: f64,
    /// Steps of the density's binary search.
    pub search_steps: u32,
    /// A fixed density in texels per UV unit (charts come at the 3D scale: texels per mesh
    /// unit) instead of the densest that fits one page; charts that do not fit go on to
    /// further pages.
    pub texels_per_unit: Option<f64>,
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            method: PackMethod::Raster,
            resolution: 1024,
            padding: 2,
            aspect: 1.0,
            search_steps: 8,
            texels_per_unit: None,
        }
    }
}

/// Where one chart went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Rotation applied to the chart's UVs, radians.
    pub angle: f64,
    /// Texel position of the chart's mask corner.
    pub texel: [u32; 2],
    /// Page of the chart (0 unless packed at a fixed density onto several).
    pub page: u32,
}

/// A packed atlas.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// Per chart, the UVs on the page: texel coordinates over the page's longer side, so the
    /// page is `[0, 1] × [0, h/w]` (or the transpose) and the scale is uniform.
    pub uv: Vec<Vec<[f64; 2]>>,
    pub placements: Vec<Placement>,
    pub width: u32,
    pub height: u32,
    /// Texels per input UV unit.
    pub density: f64,
    /// Summed UV triangle area over the area of the bounding box of all packed UVs.
    pub efficiency: f64,
    /// The placement that ran (shelves above [`MAX_CHARTS_SEARCHED`] charts).
    pub method: PackMethod,
    /// Pages used; page `k` holds the UVs with `u` in `[k, k + 1]`.
    pub pages: u32,
}

/// Packs `charts` on one page.
pub fn pack(charts: &[ChartUv], opts: &PackOptions) -> Result<Packing> {
    pack_with(charts, opts, &|| true)
}

/// [`pack`], polling `go` before every density step (from any thread): once it says `false`
/// the packing stops with [`Error::Cancelled`].
pub fn pack_with(
    charts: &[ChartUv],
    opts: &PackOptions,
    go: &(dyn Fn() -> bool + Sync),
) -> Result<Packing> {
    pack_turned(charts, opts, true, true, go)
}

/// [`pack`], with eighth turns tried (up to [`FEW_CHARTS`] charts) or not, and every order
/// (up to [`PERMUTED_CHARTS`]) or not.
fn pack_turned(
    charts: &[ChartUv],
    opts: &PackOptions,
    eighths: bool,
    permute: bool,
    go: &(dyn Fn() -> bool + Sync),
) -> Result<Packing> {
    validate(charts, opts)?;
    let (width, height) = page(opts);
    let angles: Vec<f64> = charts.iter().map(|c| min_area_angle(&c.uv)).collect();
    let areas: Vec<f64> = charts.iter().map(chart_area).collect();
    let total: f64 = areas.iter().sum();
    let mut order: Vec<usize> = (0..charts.len()).collect();
    // Largest first, ties by chart id (a stable sort keeps the id order).
    order.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]));
    let method = if charts.len() > MAX_CHARTS_SEARCHED {
        PackMethod::Shelf
    } else {
        opts.method
    };
    if let Some(d) = opts.texels_per_unit {
        return pack_pages(charts, opts, &angles, order, method, d, go);
    }
    let mut orders = vec![order];
    let mut turns = vec![4];
    // A few large charts leave gaps that their order and orientations decide, and packing
    // them is cheap: the order by the minimum-area rectangle's longer side is tried too, and
    // each order with eighth turns as well as quarter turns (an eighth turn can nest a chart
    // in a corner, or lay a long one along the diagonal: denser but less efficient); the
    // most efficient packing is kept (the first on a tie).
    if method == PackMethod::Raster && charts.len() <= FEW_CHARTS {
        let rect: Vec<[f64; 2]> = charts
            .iter()
            .zip(&angles)
            .map(|(c, &a)| Transform::new(&c.uv, a, 1.0, 0).extent)
            .collect();
        let side = |c: usize| rect[c][0].max(rect[c][1]);
        let mut o: Vec<usize> = (0..charts.len()).collect();
        o.sort_by(|&a, &b| side(b).total_cmp(&side(a)));
        if o != orders[0] {
            orders.push(o);
        }
        if eighths {
            turns.push(8);
        }
    }
    let jobs: Vec<(Vec<usize>, u32)> = turns
        .iter()
        .flat_map(|&t| orders.iter().map(move |o| (o.clone(), t)))
        .collect();
    // One order and set of turns, ranked by rows.
    let job_of = |order: Vec<usize>, turns: u32| Job {
        charts,
        angles: angles.clone(),
        order,
        width,
        height,
        padding: opts.padding,
        method,
        rank: Rank::Rows,
        turns,
    };
    // The candidates are packed side by side; the first most efficient is kept, as in
    // sequence.
    let packed: Vec<Packing> = jobs
        .into_par_iter()
        .map(|(order, turns)| -> Result<Packing> {
            let mut job = job_of(order, turns);
            let mut p = search(&job, total, opts, None, go)?.ok_or_else(|| {
                Error::Invalid("internal: the density search found nothing".into())
            })?;
            // Ranking by scanline position alone sometimes packs denser: searched from just
            // above the density reached, so it costs one pass where it does not.
            if method == PackMethod::Raster {
                job.rank = Rank::Scanline;
                if let Some(q) = search(&job, total, opts, Some(p.density * 1.0025), go)?
                    && q.efficiency > p.efficiency
                {
                    p = q;
                }
            }
            Ok(p)
        })
        .collect::<Result<_>>()?;
    let mut best: Option<Packing> = None;
    for p in packed {
        if best.as_ref().is_none_or(|b| p.efficiency > b.efficiency) {
            best = Some(p);
        }
    }
    let best = best.ok_or_else(|| Error::Invalid("no packing order".into()))?;
    if !permute || method != PackMethod::Raster || charts.len() > PERMUTED_CHARTS {
        return Ok(best);
    }
    // A handful of charts: every other order too (quarter turns), each searched up from the
    // density reached (so the density never drops), and kept where it is more efficient.
    let rest: Vec<Vec<usize>> = permutations(&orders[0])
        .into_iter()
        .filter(|o| !orders.contains(o))
        .collect();
    let found: Vec<Option<Packing>> = rest
        .into_par_iter()
        .map(|order| search(&job_of(order, 4), total, opts, Some(best.density), go))
        .collect::<Result<_>>()?;
    let mut best = best;
    for p in found.into_iter().flatten() {
        if p.efficiency > best.efficiency {
            best = p;
        }
    }
    Ok(best)
}

/// Up to this many charts raster placement tries every order of them.
const PERMUTED_CHARTS: usize = 4;

/// Every order of `v`'s items, `v` first, then lexicographic in the positions of `v`.
fn permutations(v: &[usize]) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..v.len()).collect();
    let mut all = vec![v.to_vec()];
    // Next permutation (Narayana Pandita): the longest non-increasing suffix, swap its
    // predecessor with the last larger item, reverse the suffix.
    loop {
        let Some(i) = (1..idx.len()).rev().find(|&i| idx[i - 1] < idx[i]) else {
            return all;
        };
        let j = (i..idx.len())
            .rev()
            .find(|&j| idx[j] > idx[i - 1])
            .unwrap_or(i);
        idx.swap(i - 1, j);
        idx[i..].reverse();
        all.push(idx.iter().map(|&k| v[k]).collect());
    }
}

/// Raster placement tries a second chart order, and eighth turns, up to this many charts.
const FEW_CHARTS: usize = 16;

/// The density search of [`pack`] for one order of the charts and one ranking: from 3/4 of
/// the full-page density down until a packing fits (an error if none does), or from `above`
/// (`None` if that does not fit), then a search of the bracket. Densities are packed two at a
/// time, side by side (each packing runs on one thread and is the same whatever runs beside
/// it): the bracket shrinks threefold a round, and the result does not depend on the number
/// of threads.
fn search(
    job: &Job<'_>,
    total: f64,
    opts: &PackOptions,
    above: Option<f64>,
    go: &(dyn Fn() -> bool + Sync),
) -> Result<Option<Packing>> {
    let go = || if go() { Ok(()) } else { Err(Error::Cancelled) };
    let (charts, width, height) = (job.charts, job.width, job.height);
    // Density bounds: at `hi` the charts alone would cover the page; `lo` is searched down.
    let hi = if total > 0.0 {
        ((width as f64 * height as f64) / total).sqrt()
    } else {
        1.0
    };
    let two = |a: f64, b: f64| rayon::join(|| job.place(a), || job.place(b));
    let (mut d_ok, mut placed, mut d_bad) = match above {
        Some(d) => {
            // `d` and 2% above it, then up in steps of 2% (the other ranking is rarely far
            // off), two steps a round, to a bracket.
            let (mut ok, mut bad) = (d, (hi * 1.0001).max(d * 1.0001));
            let mut p = None;
            let mut next = (d, d * 1.02);
            for _ in 0..opts.search_steps {
                go()?;
                let (a, b) = next;
                if a >= bad {
                    break;
                }
                let (pa, pb) = if b < bad {
                    two(a, b)
                } else {
                    (job.place(a), None)
                };
                match (pa, pb) {
                    (Some(_), Some(q)) => {
                        (ok, p) = (b, Some(q));
                        next = (b * 1.02, b * 1.02 * 1.02);
                    }
                    (Some(q), None) => {
                        (ok, p) = (a, Some(q));
                        bad = bad.min(b);
                        break;
                    }
                    _ => {
                        bad = a;
                        break;
                    }
                }
            }
            let Some(p) = p else {
                return Ok(None);
            };
            (ok, p, bad)
        }
        None => {
            // Find a density that fits, from 3/4 of `hi` (a page 56% full), halving, two
            // densities a round.
            let mut lo = 0.75 * hi;
            let mut bad = hi * 1.0001;
            let mut best = None;
            for _ in 0..20 {
                go()?;
                match two(lo, 0.5 * lo) {
                    (Some(p), _) => best = Some((lo, p)),
                    (None, Some(p)) => {
                        bad = lo;
                        best = Some((0.5 * lo, p));
                    }
                    (None, None) => {
                        lo *= 0.25;
                        bad = 2.0 * lo;
                        continue;
                    }
                }
                break;
            }
            let Some((d, p)) = best else {
                return Err(Error::Invalid(format!(
                    "{} charts do not fit a {width}×{height} page with padding {} at any density",
                    charts.len(),
                    opts.padding
                )));
            };
            // Between the density that fits and the smallest known not to.
            let (mut d, mut p) = (d, p);
            // The charts' area grows as d², so a packing that uses a share `f` of the page
            // rows suggests the densest fit near d / √f: tried just below that, and 2% below
            // it beside, while `f` is under 0.9, it narrows the bracket in a few rounds
            // instead of searching from a factor of 2.
            for _ in 0..4 {
                go()?;
                let f = job.rows_used(d, &p) as f64 / height as f64;
                // Near a full page the guess gains little over the search, and can cost steps.
                if f >= 0.9 {
                    break;
                }
                let guess = (d / f.sqrt() * 0.995).min(bad / 1.0001);
                if guess <= d * 1.002 {
                    break;
                }
                let lower = guess * 0.98;
                let paired = lower > d * 1.002;
                let (pg, pl) = if paired {
                    two(guess, lower)
                } else {
                    (job.place(guess), None)
                };
                match (pg, pl) {
                    (Some(q), _) => (d, p) = (guess, q),
                    (None, Some(q)) => {
                        (d, p, bad) = (lower, q, guess);
                        break;
                    }
                    (None, None) => {
                        bad = if paired { lower } else { guess };
                        break;
                    }
                }
            }
            (d, p, bad)
        }
    };
    for _ in 0..opts.search_steps {
        go()?;
        // Down to 0.5% of the density (1% of the efficiency), in thirds.
        if d_bad <= d_ok * 1.005 {
            break;
        }
        let a = d_ok + (d_bad - d_ok) / 3.0;
        let b = d_ok + 2.0 * (d_bad - d_ok) / 3.0;
        match two(a, b) {
            (_, Some(q)) => (d_ok, placed) = (b, q),
            (Some(q), None) => (d_ok, placed, d_bad) = (a, q, b),
            (None, None) => d_bad = a,
        }
    }
    Ok(Some(packing_at(job, d_ok, &placed)))
}

/// The packing of `job` at density `d` with each chart's orientation and texel `placed`.
fn packing_at(job: &Job<'_>, d: f64, placed: &[(u32, [u32; 2])]) -> Packing {
    let (charts, width, height) = (job.charts, job.width, job.height);
    let side = width.max(height) as f64;
    let mut uv = Vec::with_capacity(charts.len());
    let mut placements = Vec::with_capacity(charts.len());
    for (i, (c, &(k, texel))) in charts.iter().zip(placed).enumerate() {
        let angle = job.angle(i, k);
        let t = job.transform(i, d, k);
        uv.push(
            c.uv.iter()
                .map(|&p| {
                    let q = t.apply(p);
                    [
                        (q[0] + texel[0] as f64) / side,
                        (q[1] + texel[1] as f64) / side,
                    ]
                })
                .collect(),
        );
        placements.push(Placement {
            angle,
            texel,
            page: 0,
        });
    }
    let efficiency = packing_efficiency(charts, &uv);
    Packing {
        uv,
        placements,
        width,
        height,
        density: d,
        efficiency,
        method: job.method,
        pages: 1,
    }
}

/// [`pack`] at the fixed density `d` onto as many pages as it takes (`pages`).
fn pack_pages(
    charts: &[ChartUv],
    opts: &PackOptions,
    angles: &[f64],
    order: Vec<usize>,
    method: PackMethod,
    d: f64,
    go: &(dyn Fn() -> bool + Sync),
) -> Result<Packing> {
    let (width, height, placed) = if opts.resolution == 0 {
        // The smallest square page (to 4%) that holds every chart: from the charts' texel
        // area over 0.8, and at least the largest chart's side, up.
        let sizes: Vec<[u32; 2]> = (charts.iter().zip(angles))
            .map(|(c, &a)| Transform::new(&c.uv, a, d, opts.padding).size)
            .collect();
        let area: f64 = sizes.iter().map(|s| s[0] as f64 * s[1] as f64).sum();
        let longest = sizes.iter().map(|s| s[0].max(s[1])).max().unwrap_or(1);
        let mut r = ((area / 0.8).sqrt().ceil() as u32).max(longest).max(1);
        loop {
            if !go() {
                return Err(Error::Cancelled);
            }
            if r > MAX_RESOLUTION {
                return Err(Error::Invalid(format!(
                    "the charts need a page over {MAX_RESOLUTION} texels wide at {d} texels                      per unit: lower --texels-per-unit"
                )));
            }
            let p = pages::place_pages(
                charts,
                angles,
                order.clone(),
                method,
                (r, r, opts.padding),
                d,
            )?;
            if p.iter().all(|q| q.0 == 0) {
                break (r, r, p);
            }
            r = r + r / 25 + 1;
        }
    } else {
        let (width, height) = page(opts);
        let p = pages::place_pages(
            charts,
            angles,
            order,
            method,
            (width, height, opts.padding),
            d,
        )?;
        (width, height, p)
    };
    let side = width.max(height) as f64;
    let mut uv = Vec::with_capacity(charts.len());
    let mut placements = Vec::with_capacity(charts.len());
    for (i, (c, &(page, k, texel))) in charts.iter().zip(&placed).enumerate() {
        let t = Transform::new(&c.uv, angles[i], d, opts.padding).turned(k);
        let u0 = page as f64;
        uv.push(
            c.uv.iter()
                .map(|&p| {
                    let q = t.apply(p);
                    [
                        u0 + (q[0] + texel[0] as f64) / side,
                        (q[1] + texel[1] as f64) / side,
                    ]
                })
                .collect(),
        );
        placements.push(Placement {
            angle: angles[i] + k as f64 * std::f64::consts::FRAC_PI_2,
            texel,
            page,
        });
    }
    let efficiency = packing_efficiency(charts, &uv);
    let pages = placed.iter().map(|p| p.0 + 1).max().unwrap_or(1);
    Ok(Packing {
        uv,
        placements,
        width,
        height,
        density: d,
        efficiency,
        method,
        pages,
    })
}

/// Summed UV triangle area over the area of the bounding box of `uv` (all charts).
pub fn packing_efficiency(charts: &[ChartUv], uv: &[Vec<[f64; 2]>]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut area = 0.0;
    for (c, u) in charts.iter().zip(uv) {
        for p in u {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        area += chart_area(&ChartUv {
            uv: u.clone(),
            tris: c.tris.clone(),
        });
    }
    let bbox = (hi[0] - lo[0]) * (hi[1] - lo[1]);
    if bbox > 0.0 { area / bbox } else { 0.0 }
}

fn validate(charts: &[ChartUv], opts: &PackOptions) -> Result<()> {
    if let Some(d) = opts.texels_per_unit
        && !(d > 0.0 && d.is_finite())
    {
        return Err(Error::Invalid(format!(
            "texels per unit must be finite and > 0 (got {d})"
        )));
    }
    let fit = opts.resolution == 0 && opts.texels_per_unit.is_some();
    if (opts.resolution == 0 && !fit) || !(opts.aspect > 0.0 && opts.aspect.is_finite()) {
        return Err(Error::Invalid(format!(
            "packing needs a resolution > 0 and a finite aspect > 0 (got {} and {})",
            opts.resolution, opts.aspect
        )));
    }
    for (i, c) in charts.iter().enumerate() {
        if let Some(v) =
            c.uv.iter()
                .position(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return Err(Error::Invalid(format!("chart {i}: UV {v} is not finite")));
        }
        if let Some(t) = c
            .tris
            .iter()
            .position(|t| t.iter().any(|&v| v as usize >= c.uv.len()))
        {
            return Err(Error::Invalid(format!(
                "chart {i}: triangle {t} has a vertex index out of range ({} UVs)",
                c.uv.len()
            )));
        }
    }
    Ok(())
}

/// Page size in texels: `resolution` along the longer side.
fn page(opts: &PackOptions) -> (u32, u32) {
    let r = opts.resolution;
    if opts.aspect >= 1.0 {
        (r, ((r as f64 / opts.aspect).round() as u32).max(1))
    } else {
        (((r as f64 * opts.aspect).round() as u32).max(1), r)
    }
}

/// Summed unsigned triangle area.
fn chart_area(c: &ChartUv) -> f64 {
    c.tris
        .iter()
        .map(|t| {
            let (a, b, d) = (
                c.uv[t[0] as usize],
                c.uv[t[1] as usize],
                c.uv[t[2] as usize],
            );
            0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (d[0] - a[0]) * (b[1] - a[1])).abs()
        })
        .sum()
}

impl Job<'_> {
    /// Page rows that the placements `placed` at density `d` cover, padding included.
    fn rows_used(&self, d: f64, placed: &[(u32, [u32; 2])]) -> u32 {
        placed
            .iter()
            .enumerate()
            .map(|(c, &(k, pos))| pos[1] + self.transform(c, d, k).size[1])
            .max()
            .unwrap_or(0)
            .max(1)
    }

    /// Packs at density `d`; per chart (in input order), the 90° step and texel corner, or
    /// `None` when something does not fit.
    fn place(&self, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
        match self.method {
            PackMethod::Raster => try_pack(self, d),
            PackMethod::MaxRects => max_rects(self, d),
            PackMethod::Shelf => shelves(self, d),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(cx: f64, cy: f64, s: f64, angle: f64) -> ChartUv {
        let (sn, cs) = angle.sin_cos();
        let c = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
        ChartUv {
            uv: c
                .iter()
                .map(|p| {
                    [
                        cx + s * (cs * p[0] - sn * p[1]),
                        cy + s * (sn * p[0] + cs * p[1]),
                    ]
                })
                .collect(),
            tris: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    /// Exact orientation of three points (Shewchuk's adaptive predicate).
    fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
        robust::orient2d(
            robust::Coord { x: a[0], y: a[1] },
            robust::Coord { x: b[0], y: b[1] },
            robust::Coord { x: c[0], y: c[1] },
        )
    }

    /// Whether two triangles' closed sets intersect (separating axis with exact predicates).
    fn touch(t: [[f64; 2]; 3], u: [[f64; 2]; 3]) -> bool {
        let sep = |a: [[f64; 2]; 3], b: [[f64; 2]; 3]| {
            let s = orient(a[0], a[1], a[2]).signum();
            (0..3).any(|e| b.iter().all(|&q| orient(a[e], a[(e + 1) % 3], q) * s < 0.0))
        };
        !(sep(t, u) || sep(u, t))
    }

    /// Uniform numbers in [0, 1) from a 64-bit LCG seeded with `seed`.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Every packed chart inside the unit page, its shape kept (area scaled by the density
    /// squared, never mirrored), and no two nearer than `padding` texels of a `side` page.
    /// `n` positive triangles with corners uniform in `[0, 10]²` (seeded).
    fn random_triangles(seed: u64, n: usize) -> Vec<ChartUv> {
        let mut rnd = uniform(seed);
        (0..n)
            .map(|_| ChartUv {
                uv: (0..3).map(|_| [10.0 * rnd(), 10.0 * rnd()]).collect(),
                tris: vec![[0, 1, 2]],
            })
            .map(|mut c| {
                if orient(c.uv[0], c.uv[1], c.uv[2]) < 0.0 {
                    c.uv.swap(1, 2);
                }
                c
            })
            .collect()
    }

    fn assert_placed_apart(charts: &[ChartUv], p: &Packing, side: f64, padding: f64) {
        let pad = padding / side;
        for (i, u) in p.uv.iter().enumerate() {
            for q in u {
                assert!(
                    (0.0..=1.0).contains(&q[0]) && (0.0..=1.0).contains(&q[1]),
                    "{q:?}"
                );
            }
            // Shapes are kept: areas scale by the density squared, never mirrored.
            let a0: f64 = chart_area(&charts[i]);
            let a1: f64 = chart_area(&ChartUv {
                uv: u.clone(),
                tris: charts[i].tris.clone(),
            });
            let s = p.density / side;
            assert!((a1 - a0 * s * s).abs() <= 1e-9 * a1.max(1e-30), "chart {i}");
            for t in &charts[i].tris {
                let o0 = orient(
                    charts[i].uv[t[0] as usize],
                    charts[i].uv[t[1] as usize],
                    charts[i].uv[t[2] as usize],
                );
                let o1 = orient(u[t[0] as usize], u[t[1] as usize], u[t[2] as usize]);
                assert_eq!(o0.signum(), o1.signum(), "chart {i} mirrored");
            }
        }
        // No two charts meet, even grown by the padding (checked on triangles and on
        // triangles shifted by ±padding: a chart nearer than the padding would touch).
        for i in 0..charts.len() {
            for j in i + 1..charts.len() {
                for ti in &charts[i].tris {
                    let a = ti.map(|v| p.uv[i][v as usize]);
                    for tj in &charts[j].tris {
                        let b = tj.map(|v| p.uv[j][v as usize]);
                        for (dx, dy) in
                            [(0.0, 0.0), (pad, 0.0), (-pad, 0.0), (0.0, pad), (0.0, -pad)]
                        {
                            let bs = b.map(|q| [q[0] + dx * 0.99, q[1] + dy * 0.99]);
                            assert!(!touch(a, bs), "charts {i} and {j} closer than the padding");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn packed_charts_are_disjoint_padded_inside_the_page_and_deterministic() {
        let mut charts = Vec::new();
        let mut rnd = uniform(5);
        for _ in 0..25 {
            let (s, a) = (0.2 + 2.0 * rnd(), 6.0 * rnd());
            charts.push(square(100.0 * rnd(), -50.0 * rnd(), s, a));
        }
        // A thin triangle fan too.
        charts.push(ChartUv {
            uv: vec![[0.0, 0.0], [5.0, 0.1], [5.0, 0.3], [0.2, 0.4]],
            tris: vec![[0, 1, 2], [0, 2, 3]],
        });
        let opts = PackOptions {
            resolution: 128,
            padding: 2,
            ..Default::default()
        };
        let p = pack(&charts, &opts).unwrap();
        assert_eq!(p, pack(&charts, &opts).unwrap(), "deterministic");
        assert_placed_apart(&charts, &p, 128.0, 2.0);
        eprintln!("efficiency {:.3}, density {:.3}", p.efficiency, p.density);
        assert!(p.efficiency > 0.3, "efficiency {}", p.efficiency);
    }

    #[test]
    fn eighth_turns_pack_a_few_triangles_tighter_and_still_apart() {
        // Twelve random triangles where an eighth turn nests some in the gaps the others leave
        // (of seeds 1 to 8, it gains on 6 and 8; here 0.710 against 0.619).
        let charts = random_triangles(8, 12);
        let opts = PackOptions {
            resolution: 256,
            padding: 2,
            ..Default::default()
        };
        let p = pack(&charts, &opts).unwrap();
        let q = pack_turned(&charts, &opts, false, true, &|| true).unwrap();
        assert_placed_apart(&charts, &p, 256.0, 2.0);
        // Some chart sits at an eighth turn of its minimum-area angle, and the packing kept is
        // more efficient than the best of quarter turns alone.
        let eighth = p.placements.iter().zip(&charts).any(|(pl, c)| {
            let r = (pl.angle - min_area_angle(&c.uv)).rem_euclid(std::f64::consts::FRAC_PI_2);
            (r - std::f64::consts::FRAC_PI_4).abs() < 1e-9
        });
        eprintln!(
            "efficiency {:.4} against {:.4} in quarter turns",
            p.efficiency, q.efficiency
        );
        assert!(eighth, "no chart at an eighth turn");
        assert!(
            p.efficiency > q.efficiency,
            "{} against {}",
            p.efficiency,
            q.efficiency
        );
    }

    /// Axis-aligned bounding boxes of the packed charts: inside the unit page and pairwise at
    /// least `pad` apart.
    #[test]
    fn every_order_of_a_few_charts_is_tried_and_the_density_kept() {
        // Four random triangles whose packing their order decides: of seeds 1 to 15, every
        // order gains on 5 (here 0.6870 against 0.6480, and 0.5115 against 0.4123) and loses
        // on none.
        for seed in [7, 13] {
            let charts = random_triangles(seed, 4);
            let opts = PackOptions {
                resolution: 256,
                padding: 2,
                ..Default::default()
            };
            let p = pack(&charts, &opts).unwrap();
            let q = pack_turned(&charts, &opts, true, false, &|| true).unwrap();
            assert_placed_apart(&charts, &p, 256.0, 2.0);
            assert!(
                p.efficiency > q.efficiency,
                "seed {seed}: {} against {}",
                p.efficiency,
                q.efficiency
            );
            assert!(
                p.density >= q.density,
                "seed {seed}: density {} against {}",
                p.density,
                q.density
            );
        }
        // A `false` from the poll stops the packing, at a fixed density too.
        let charts = vec![square(0.0, 0.0, 1.0, 0.0), square(0.0, 0.0, 2.0, 0.3)];
        let opts = PackOptions::default();
        assert!(matches!(
            pack_with(&charts, &opts, &|| false),
            Err(Error::Cancelled)
        ));
        let fixed = PackOptions {
            texels_per_unit: Some(50.0),
            resolution: 0,
            ..Default::default()
        };
        assert!(matches!(
            pack_with(&charts, &fixed, &|| false),
            Err(Error::Cancelled)
        ));
        assert!(pack_with(&charts, &fixed, &|| true).is_ok());
        let all = permutations(&[3, 1, 2, 0]);
        assert_eq!(all.len(), 24);
        assert_eq!(all[0], vec![3, 1, 2, 0]);
        let mut sorted = all.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 24);
        assert!(all.iter().all(|o| {
            let mut s = o.clone();
            s.sort();
            s == [0, 1, 2, 3]
        }));
    }

    fn boxes_apart_on_the_page(p: &Packing, pad: f64) {
        let bb: Vec<[f64; 4]> =
            p.uv.iter()
                .map(|u| {
                    let inf = f64::INFINITY;
                    u.iter().fold([inf, inf, -inf, -inf], |b, q| {
                        [
                            b[0].min(q[0]),
                            b[1].min(q[1]),
                            b[2].max(q[0]),
                            b[3].max(q[1]),
                        ]
                    })
                })
                .collect();
        for (i, a) in bb.iter().enumerate() {
            assert!(a[0] >= 0.0 && a[1] >= 0.0 && a[2] <= 1.0 && a[3] <= 1.0);
            for b in &bb[i + 1..] {
                let apart = a[2] + pad <= b[0]
                    || b[2] + pad <= a[0]
                    || a[3] + pad <= b[1]
                    || b[3] + pad <= a[1];
                assert!(apart, "boxes {a:?} and {b:?}");
            }
        }
    }

    #[test]
    fn max_rects_places_padded_rectangles_apart_inside_the_page() {
        let charts: Vec<ChartUv> = (0..30)
            .map(|i| square(i as f64, 0.0, 0.3 + (i % 7) as f64 * 0.4, i as f64))
            .collect();
        let opts = PackOptions {
            method: PackMethod::MaxRects,
            resolution: 256,
            padding: 2,
            ..Default::default()
        };
        let p = pack(&charts, &opts).unwrap();
        // Axis-aligned bounding boxes of the packed charts: pairwise at least the padding
        // apart (MaxRects keeps twice that), all inside the page.
        boxes_apart_on_the_page(&p, 2.0 / 256.0);
        eprintln!("max rects efficiency {:.3}", p.efficiency);
        assert!(p.efficiency > 0.3);
    }

    #[test]
    fn many_charts_go_on_shelves_padded_apart() {
        let n = MAX_CHARTS_SEARCHED + 500;
        let charts: Vec<ChartUv> = (0..n)
            .map(|i| square(i as f64, 0.0, 0.5 + (i % 5) as f64 * 0.2, i as f64))
            .collect();
        let opts = PackOptions {
            resolution: 1024,
            padding: 1,
            ..Default::default()
        };
        let p = pack(&charts, &opts).unwrap();
        assert_eq!(p.method, PackMethod::Shelf);
        boxes_apart_on_the_page(&p, 1.0 / 1024.0);
        eprintln!("shelf efficiency {:.3}", p.efficiency);
        assert!(p.efficiency > 0.3);
    }

    #[test]
    fn equal_squares_pack_tightly_and_bad_input_is_an_error() {
        // 16 unit squares on a 64-texel page with padding 1: each takes (s + 2)² texels, so
        // the best density has 4 × 4 of them, s + 2 ≈ 16 texels: efficiency ≥ (14/16)².
        let charts: Vec<ChartUv> = (0..16)
            .map(|i| square(i as f64 * 3.0, 0.0, 1.0, 0.3))
            .collect();
        let p = pack(
            &charts,
            &PackOptions {
                resolution: 64,
                padding: 1,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(p.efficiency >= 0.7, "efficiency {}", p.efficiency);
        let bad = vec![ChartUv {
            uv: vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]],
            tris: vec![[0, 1, 2]],
        }];
        let e = pack(&bad, &PackOptions::default()).unwrap_err().to_string();
        assert!(e.contains("chart 0") && e.contains("UV 1"), "{e}");
        let bad = vec![ChartUv {
            uv: vec![[0.0, 0.0]],
            tris: vec![[0, 1, 2]],
        }];
        assert!(pack(&bad, &PackOptions::default()).is_err());
    }

    /// Unit squares at 30 texels each on 100 × 100 pages, padding 2. Rectangles are 34 texels
    /// with their margins (3 · 34 = 102 > 100): 2 × 2 a page, so 10 squares take pages of
    /// 4, 4, 2. Raster masks share their margins (2 + 3 · 32 = 98 ≤ 100): 3 × 3 a page, 9 and 1.
    #[test]
    fn a_fixed_density_spills_onto_pages_and_keeps_the_scale() {
        let charts: Vec<ChartUv> = (0..10)
            .map(|i| square(3.0 * i as f64, 0.0, 1.0, 0.0))
            .collect();
        for method in [PackMethod::Raster, PackMethod::MaxRects, PackMethod::Shelf] {
            let opts = PackOptions {
                method,
                resolution: 100,
                padding: 2,
                texels_per_unit: Some(30.0),
                ..Default::default()
            };
            let p = pack(&charts, &opts).unwrap();
            let expect: &[usize] = if method == PackMethod::Raster {
                &[9, 1]
            } else {
                &[4, 4, 2]
            };
            assert_eq!(p.pages as usize, expect.len(), "{method:?}");
            assert_eq!(p.density, 30.0);
            let mut per_page = vec![0; expect.len()];
            for (u, pl) in p.uv.iter().zip(&p.placements) {
                per_page[pl.page as usize] += 1;
                // Inside page k's tile, and 30 × 30 texels: area (30/100)² in page units.
                let k = pl.page as f64;
                assert!(
                    u.iter()
                        .all(|q| q[0] >= k && q[0] <= k + 1.0 && (0.0..=1.0).contains(&q[1]))
                );
                let a = chart_area(&ChartUv {
                    uv: u.clone(),
                    tris: charts[0].tris.clone(),
                });
                assert!((a - 0.09).abs() < 1e-12, "{a}");
            }
            assert_eq!(per_page, expect, "{method:?}");
            // On each page, the boxes are apart by the padding.
            for page in 0..p.pages {
                let on: Vec<Vec<[f64; 2]>> = (p.uv.iter().zip(&p.placements))
                    .filter(|(_, pl)| pl.page == page)
                    .map(|(u, _)| u.iter().map(|q| [q[0] - page as f64, q[1]]).collect())
                    .collect();
                let sub = Packing {
                    uv: on,
                    ..p.clone()
                };
                boxes_apart_on_the_page(&sub, 2.0 / 100.0 * 0.99);
            }
        }
    }

    #[test]
    fn a_fixed_density_alone_sizes_one_page_to_fit() {
        let charts: Vec<ChartUv> = (0..10)
            .map(|i| square(3.0 * i as f64, 0.0, 1.0, 0.0))
            .collect();
        let opts = PackOptions {
            resolution: 0,
            padding: 2,
            texels_per_unit: Some(30.0),
            ..Default::default()
        };
        let p = pack(&charts, &opts).unwrap();
        assert_eq!(p.pages, 1);
        // Ten 34 × 34 masks need at least √(10 · 34²) ≈ 108 texels a side; a 4 × 3 grid
        // (136) certainly holds them, within the sizing's 4% steps.
        assert!(
            p.width >= 108 && p.width <= 136 * 104 / 100 + 1,
            "{}",
            p.width
        );
        assert_eq!(p.width, p.height);
        let side = p.width as f64;
        boxes_apart_on_the_page(&p, 2.0 / side * 0.99);
        // A chart wider than the page, or a density that is not finite, is refused.
        let big = PackOptions {
            resolution: 20,
            ..opts
        };
        let e = pack(&charts, &big).unwrap_err().to_string();
        assert!(e.contains("more than a 20×20 page"), "{e}");
        let nan = PackOptions {
            texels_per_unit: Some(f64::NAN),
            ..opts
        };
        assert!(pack(&charts, &nan).is_err());
    }
}
