//! Raster ("Tetris") chart packing (Lévy, Petitjean, Ray and Maillot 2002; as in xatlas).
//!
//! Charts are scaled to one texel density, each turned by its minimum-area bounding rectangle
//! (rotating calipers over its convex hull, Toussaint 1983) plus 90° steps — never mirrored —
//! rasterised conservatively into bit-row masks dilated by the padding, and placed largest
//! first (ties by chart id), each turn at its first fit in scanline order, found 64 positions
//! at a time from the page rows' clear windows; of the four turns the one that uses the fewest
//! page rows wins (then the earliest). The density is binary-searched (to 0.2%) so that
//! everything fits one page; ranking by position alone is then tried from just above the
//! density reached, and up to 16 charts are also packed in the order of their rectangles'
//! longer side; the most efficient packing is kept. The turns run two at a time, with no
//! hashing and fixed tie-breaks: the same input gives the same bytes whatever the threads.

use rayon::prelude::*;

use crate::error::{Error, Result};

/// One chart: UVs at any scale and triangles over them.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartUv {
    pub uv: Vec<[f64; 2]>,
    pub tris: Vec<[u32; 3]>,
}

/// How charts are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PackMethod {
    /// Bit masks of the charts' texels, first fit in scanline order (tight, slower).
    Raster,
    /// Bounding rectangles by MaxRects (Jylänki 2010), best short side fit (fast, looser).
    MaxRects,
    /// Bounding rectangles on shelves, tallest first (next fit decreasing height): linear
    /// time, loosest. Taken instead of the others above [`MAX_CHARTS_SEARCHED`] charts.
    Shelf,
}

/// Above this many charts raster and MaxRects placement (whose cost grows with the charts
/// times the page) give way to shelves.
pub const MAX_CHARTS_SEARCHED: usize = 2000;

/// Page and padding, in texels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackOptions {
    pub method: PackMethod,
    /// Texels along the page's longer side.
    pub resolution: u32,
    /// Empty texels kept around every chart (so two charts are at least this far apart).
    pub padding: u32,
    /// Page width over height.
    pub aspect: f64,
    /// Steps of the density's binary search.
    pub search_steps: u32,
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            method: PackMethod::Raster,
            resolution: 1024,
            padding: 2,
            aspect: 1.0,
            search_steps: 8,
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
}

/// Packs `charts` on one page.
pub fn pack(charts: &[ChartUv], opts: &PackOptions) -> Result<Packing> {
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
    let mut orders = vec![order];
    // A few large charts leave gaps that their order decides, and packing them is cheap: the
    // order by the minimum-area rectangle's longer side is tried too, and the more efficient
    // packing kept (the first on a tie).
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
    }
    // The orders are packed side by side; the first most efficient is kept, as in sequence.
    let packed: Vec<Packing> = orders
        .into_par_iter()
        .map(|order| -> Result<Packing> {
            let mut job = Job {
                charts,
                angles: angles.clone(),
                order,
                width,
                height,
                padding: opts.padding,
                method,
                rank: Rank::Rows,
            };
            let mut p = search(&job, total, opts, None)?.ok_or_else(|| {
                Error::Invalid("internal: the density search found nothing".into())
            })?;
            // Ranking by scanline position alone sometimes packs denser: searched from just
            // above the density reached, so it costs one pass where it does not.
            if method == PackMethod::Raster {
                job.rank = Rank::Scanline;
                if let Some(q) = search(&job, total, opts, Some(p.density * 1.0025))?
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
    best.ok_or_else(|| Error::Invalid("no packing order".into()))
}

/// Raster placement tries a second chart order up to this many charts.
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
) -> Result<Option<Packing>> {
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
    let side = width.max(height) as f64;
    let mut uv = Vec::with_capacity(charts.len());
    let mut placements = Vec::with_capacity(charts.len());
    for (i, (c, &(k, texel))) in charts.iter().zip(&placed).enumerate() {
        let angle = job.angles[i] + k as f64 * std::f64::consts::FRAC_PI_2;
        let t = Transform::new(&c.uv, job.angles[i], d_ok, opts.padding).turned(k);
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
        placements.push(Placement { angle, texel });
    }
    let efficiency = packing_efficiency(charts, &uv);
    Ok(Some(Packing {
        uv,
        placements,
        width,
        height,
        density: d_ok,
        efficiency,
        method: job.method,
    }))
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
    if opts.resolution == 0 || !(opts.aspect > 0.0 && opts.aspect.is_finite()) {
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

/// Convex hull, counter-clockwise, without collinear points (Andrew's monotone chain).
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let pts: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in pts {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// The rotation (radians) that turns the minimum-area bounding rectangle of `points` axis-
/// aligned: rotating calipers over the convex hull (the optimal rectangle has a side on a hull
/// edge, Freeman and Shapira 1975), O(h) after the hull.
pub fn min_area_angle(points: &[[f64; 2]]) -> f64 {
    let h = convex_hull(points);
    let n = h.len();
    if n < 3 {
        return match n {
            2 => -(h[1][1] - h[0][1]).atan2(h[1][0] - h[0][0]),
            _ => 0.0,
        };
    }
    let dot = |a: [f64; 2], e: [f64; 2]| a[0] * e[0] + a[1] * e[1];
    let (mut j, mut k, mut l) = (1usize, 1usize, 1usize);
    let (mut best, mut best_angle) = (f64::INFINITY, 0.0);
    for i in 0..n {
        let (a, b) = (h[i], h[(i + 1) % n]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        if len == 0.0 {
            continue;
        }
        let e = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let nrm = [-e[1], e[0]];
        // Each caliper moves forward while that increases its projection on `dir` (times
        // `sign`), at most n steps.
        let advance = |mut p: usize, dir: [f64; 2], sign: f64| {
            for _ in 0..n {
                if sign * dot(h[(p + 1) % n], dir) > sign * dot(h[p], dir) {
                    p = (p + 1) % n;
                } else {
                    break;
                }
            }
            p
        };
        j = advance(j, e, 1.0);
        if i == 0 {
            k = j;
        }
        k = advance(k, nrm, 1.0);
        if i == 0 {
            l = k;
        }
        l = advance(l, e, -1.0);
        let w = dot(h[j], e) - dot(h[l], e);
        let ht = dot(h[k], nrm) - dot(a, nrm);
        let area = w * ht;
        if area < best {
            best = area;
            best_angle = -e[1].atan2(e[0]);
        }
    }
    best_angle
}

/// Chart UV → texel coordinates of its mask, `q = M p + shift`: rotate, scale by the density,
/// shift so the minimum sits at `(padding, padding)`; turns by quarter turns inside the mask's
/// box ([`Transform::turned`]).
#[derive(Debug, Clone, Copy)]
struct Transform {
    m: [[f64; 2]; 2],
    shift: [f64; 2],
    size: [u32; 2],
    /// Width and height of the turned, scaled chart (without padding).
    extent: [f64; 2],
}

impl Transform {
    fn new(uv: &[[f64; 2]], angle: f64, d: f64, padding: u32) -> Transform {
        let (sin, cos) = angle.sin_cos();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in uv {
            let q = [cos * p[0] - sin * p[1], sin * p[0] + cos * p[1]];
            for k in 0..2 {
                lo[k] = lo[k].min(q[k] * d);
                hi[k] = hi[k].max(q[k] * d);
            }
        }
        if uv.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let pad = padding as f64;
        let size = [
            ((hi[0] - lo[0]).ceil() as u32).max(1) + 2 * padding,
            ((hi[1] - lo[1]).ceil() as u32).max(1) + 2 * padding,
        ];
        Transform {
            m: [[cos * d, -sin * d], [sin * d, cos * d]],
            shift: [pad - lo[0], pad - lo[1]],
            size,
            extent: [hi[0] - lo[0], hi[1] - lo[1]],
        }
    }

    /// The map turned by `k` quarter turns (counter-clockwise) about the centre of its
    /// `W × H` mask box: `(x, y) ↦ (H − y, x)` per turn, so texel `(x, y)` goes to
    /// `(H − 1 − y, x)` and the turned chart's mask is exactly the mask turned
    /// ([`Mask::turned`]); the padding margins stay at least `padding` wide.
    fn turned(&self, k: u32) -> Transform {
        let mut t = *self;
        for _ in 0..k % 4 {
            let h = t.size[1] as f64;
            t = Transform {
                m: [[-t.m[1][0], -t.m[1][1]], [t.m[0][0], t.m[0][1]]],
                shift: [h - t.shift[1], t.shift[0]],
                size: [t.size[1], t.size[0]],
                extent: [t.extent[1], t.extent[0]],
            };
        }
        t
    }

    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.m[0][0] * p[0] + self.m[0][1] * p[1] + self.shift[0],
            self.m[1][0] * p[0] + self.m[1][1] * p[1] + self.shift[1],
        ]
    }
}

/// A bit-row mask: `rows` rows of `words` 64-bit words, bit `x` of row `y` = texel `(x, y)`.
#[derive(Debug, Clone, PartialEq)]
struct Mask {
    width: u32,
    rows: u32,
    words: usize,
    bits: Vec<u64>,
}

impl Mask {
    fn new(width: u32, rows: u32) -> Mask {
        let words = (width as usize).div_ceil(64);
        Mask {
            width,
            rows,
            words,
            bits: vec![0; words * rows as usize],
        }
    }

    #[cfg(test)]
    fn set(&mut self, x: u32, y: u32) {
        self.bits[y as usize * self.words + x as usize / 64] |= 1u64 << (x % 64);
    }

    /// Sets bits `lo..=hi` of row `y`.
    fn set_range(&mut self, y: u32, lo: u32, hi: u32) {
        let base = y as usize * self.words;
        let (wl, wh) = (lo as usize / 64, hi as usize / 64);
        for w in wl..=wh {
            let mut bits = !0u64;
            if w == wh && hi % 64 != 63 {
                bits &= (1u64 << (hi % 64 + 1)) - 1;
            }
            if w == wl {
                bits &= !0u64 << (lo % 64);
            }
            self.bits[base + w] |= bits;
        }
    }

    fn row(&self, y: u32) -> &[u64] {
        &self.bits[y as usize * self.words..(y as usize + 1) * self.words]
    }

    /// Every texel within `r` (Chebyshev distance) of a set texel, clipped to the mask.
    fn dilate(&self, r: u32) -> Mask {
        if r == 0 {
            return self.clone();
        }
        // Horizontally: OR of the row shifted by −r..=r bits, a word at a time.
        let mut h = self.clone();
        for y in 0..self.rows {
            let row = self.row(y).to_vec();
            let out = &mut h.bits[y as usize * self.words..(y as usize + 1) * self.words];
            for s in 1..=r.min(63) {
                for w in 0..self.words {
                    let mut up = row[w] << s;
                    let mut down = row[w] >> s;
                    if w > 0 {
                        up |= row[w - 1] >> (64 - s);
                    }
                    if w + 1 < self.words {
                        down |= row[w + 1] << (64 - s);
                    }
                    out[w] |= up | down;
                }
            }
            // Clip the bits past the width.
            if !self.width.is_multiple_of(64) {
                out[self.words - 1] &= (1u64 << (self.width % 64)) - 1;
            }
        }
        // Vertically.
        let mut out = Mask::new(self.width, self.rows);
        for y in 0..self.rows {
            let lo = y.saturating_sub(r);
            let hi = (y + r).min(self.rows - 1);
            for w in 0..self.words {
                let mut acc = 0u64;
                for s in lo..=hi {
                    acc |= h.row(s)[w];
                }
                out.bits[y as usize * self.words + w] = acc;
            }
        }
        out
    }

    /// The mask turned by `k` quarter turns as [`Transform::turned`]: bit `(x, y)` goes to
    /// `(rows − 1 − y, x)` per turn; set runs are copied a bit at a time.
    fn turned(&self, k: u32) -> Mask {
        let k = k % 4;
        if k == 0 {
            return self.clone();
        }
        let (w, h) = (self.width, self.rows);
        let mut out = if k == 2 {
            Mask::new(w, h)
        } else {
            Mask::new(h, w)
        };
        for y in 0..h {
            for (a, b) in self.row_runs(y) {
                match k {
                    // (x, y) -> (W − 1 − x, H − 1 − y): a run reversed in the mirrored row.
                    2 => out.set_range(h - 1 - y, w - 1 - b, w - 1 - a),
                    _ => {
                        for x in a..=b {
                            let (nx, ny) = if k == 1 {
                                (h - 1 - y, x)
                            } else {
                                (y, w - 1 - x)
                            };
                            out.bits[ny as usize * out.words + nx as usize / 64] |=
                                1u64 << (nx % 64);
                        }
                    }
                }
            }
        }
        out
    }

    /// Longest run of clear bits in row `y`.
    fn free_run(&self, y: u32) -> u32 {
        let (mut best, mut x) = (0u32, 0u32);
        for (a, b) in self.row_runs(y) {
            best = best.max(a - x);
            x = b + 1;
        }
        best.max(self.width - x)
    }

    /// The first bit at or after `x` in row `y` that is set (`want`) or clear, the width if
    /// none; a word at a time.
    fn next_bit(&self, y: u32, x: u32, want: bool) -> u32 {
        if x >= self.width {
            return self.width;
        }
        let row = self.row(y);
        let word = |w: usize| if want { row[w] } else { !row[w] };
        let mut w = x as usize / 64;
        let mut bits = word(w) & (!0u64 << (x % 64));
        loop {
            if bits != 0 {
                return (64 * w as u32 + bits.trailing_zeros()).min(self.width);
            }
            w += 1;
            if w == row.len() {
                return self.width;
            }
            bits = word(w);
        }
    }

    /// Runs of set bits of row `y`, `(first, last)` inclusive, found a word at a time.
    fn row_runs(&self, y: u32) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        let mut x = self.next_bit(y, 0, true);
        while x < self.width {
            let end = self.next_bit(y, x, false);
            out.push((x, end - 1));
            x = self.next_bit(y, end, true);
        }
        out
    }

    #[cfg(test)]
    fn get(&self, x: u32, y: u32) -> bool {
        self.bits[y as usize * self.words + x as usize / 64] >> (x % 64) & 1 == 1
    }

    /// Runs of set bits of each row, `(first, last)` inclusive.
    fn runs(&self) -> Vec<Vec<(u32, u32)>> {
        (0..self.rows).map(|y| self.row_runs(y)).collect()
    }

    #[cfg(test)]
    /// Whether `m` placed with its corner at `(x, y)` overlaps a set bit (`m` inside `self`).
    fn collides(&self, m: &Mask, x: u32, y: u32) -> bool {
        let (wo, sh) = (x as usize / 64, x % 64);
        for r in 0..m.rows {
            let page = self.row(y + r);
            let row = m.row(r);
            for (k, &bits) in row.iter().enumerate() {
                if bits == 0 {
                    continue;
                }
                let lo = bits << sh;
                if page[wo + k] & lo != 0 {
                    return true;
                }
                if sh != 0 {
                    let hi = bits >> (64 - sh);
                    if hi != 0 && wo + k + 1 < page.len() && page[wo + k + 1] & hi != 0 {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Sets the bits of `m` placed at `(x, y)`.
    fn stamp(&mut self, m: &Mask, x: u32, y: u32) {
        let (wo, sh) = (x as usize / 64, x % 64);
        for r in 0..m.rows {
            let base = (y + r) as usize * self.words;
            for k in 0..m.words {
                let bits = m.bits[r as usize * m.words + k];
                self.bits[base + wo + k] |= bits << sh;
                if sh != 0 && wo + k + 1 < self.words {
                    self.bits[base + wo + k + 1] |= bits >> (64 - sh);
                }
            }
        }
    }
}

/// Texels of the mask a chart covers: every texel whose square meets a triangle (conservative).
/// Scanline by scanline: a triangle meets row `y` of texels over the x range of its part in
/// the strip `y ≤ v ≤ y + 1` (from its corners inside the strip and its edges' crossings of
/// the strip's two lines), widened by a hair against rounding.
fn rasterize(c: &ChartUv, t: &Transform) -> Mask {
    let mut m = Mask::new(t.size[0], t.size[1]);
    let p: Vec<[f64; 2]> = c.uv.iter().map(|&q| t.apply(q)).collect();
    let (wmax, hmax) = (t.size[0] - 1, t.size[1] - 1);
    const HAIR: f64 = 1e-7;
    for tri in &c.tris {
        let v = tri.map(|i| p[i as usize]);
        let ylo = v[0][1].min(v[1][1]).min(v[2][1]) - HAIR;
        let yhi = v[0][1].max(v[1][1]).max(v[2][1]) + HAIR;
        // `x.max(0) as u32` is `floor(x).max(0)` (the cast truncates) without a libm call.
        let y0 = (ylo.max(0.0) as u32).min(hmax);
        let y1 = (yhi.max(0.0) as u32).min(hmax);
        for y in y0..=y1 {
            let (s0, s1) = (y as f64 - HAIR, y as f64 + 1.0 + HAIR);
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                if (s0..=s1).contains(&a[1]) {
                    lo = lo.min(a[0]);
                    hi = hi.max(a[0]);
                }
                if a[1] != b[1] {
                    for line in [s0, s1] {
                        if (a[1].min(b[1])..=a[1].max(b[1])).contains(&line) {
                            let x = a[0] + (line - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                            lo = lo.min(x);
                            hi = hi.max(x);
                        }
                    }
                }
            }
            if lo > hi {
                continue;
            }
            let xa = ((lo - HAIR).max(0.0) as u32).min(wmax);
            let xb = ((hi + HAIR).max(0.0) as u32).min(wmax);
            m.set_range(y, xa, xb);
        }
    }
    m
}

/// What every density step packs: the charts, their orientations and order, the page.
struct Job<'a> {
    charts: &'a [ChartUv],
    /// Minimum-area-rectangle angle of each chart.
    angles: Vec<f64>,
    /// Largest first, ties by chart id.
    order: Vec<usize>,
    width: u32,
    height: u32,
    padding: u32,
    method: PackMethod,
    /// How raster placement ranks a chart's turns.
    rank: Rank,
}

impl Job<'_> {
    /// Page rows that the placements `placed` at density `d` cover, padding included.
    fn rows_used(&self, d: f64, placed: &[(u32, [u32; 2])]) -> u32 {
        placed
            .iter()
            .enumerate()
            .map(|(c, &(k, pos))| {
                let t = Transform::new(&self.charts[c].uv, self.angles[c], d, self.padding);
                pos[1] + t.turned(k).size[1]
            })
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

/// MaxRects (Jylänki 2010) on each chart's padded bounding rectangle in its min-area
/// orientation or turned 90°, best short side fit, free rectangles split and pruned after each
/// placement. Rectangles carry the padding on every side, so charts end up at least twice the
/// padding apart.
fn max_rects(job: &Job<'_>, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
    let (charts, angles, order) = (job.charts, &job.angles[..], &job.order[..]);
    let (width, height, padding) = (job.width, job.height, job.padding);
    // Free rectangles as [x, y, w, h].
    let mut free: Vec<[u32; 4]> = vec![[0, 0, width, height]];
    let mut out = vec![(0u32, [0u32; 2]); charts.len()];
    for &c in order {
        let mut best: Option<(u32, u32, u32, [u32; 4])> = None; // (short, long, k, rect)
        for k in 0..2u32 {
            let t = Transform::new(&charts[c].uv, angles[c], d, padding).turned(k);
            let (w, h) = (t.size[0], t.size[1]);
            for f in &free {
                if w <= f[2] && h <= f[3] {
                    let (dw, dh) = (f[2] - w, f[3] - h);
                    let key = (dw.min(dh), dw.max(dh));
                    if best.is_none_or(|b| key < (b.0, b.1)) {
                        best = Some((key.0, key.1, k, [f[0], f[1], w, h]));
                    }
                }
            }
        }
        let (_, _, k, r) = best?;
        out[c] = (k, [r[0], r[1]]);
        // Split every free rectangle the placed one overlaps into up to four maximal parts.
        let mut next = Vec::with_capacity(free.len() + 4);
        for f in &free {
            let overlaps = r[0] < f[0] + f[2]
                && f[0] < r[0] + r[2]
                && r[1] < f[1] + f[3]
                && f[1] < r[1] + r[3];
            if !overlaps {
                next.push(*f);
                continue;
            }
            if r[0] > f[0] {
                next.push([f[0], f[1], r[0] - f[0], f[3]]);
            }
            if r[0] + r[2] < f[0] + f[2] {
                next.push([r[0] + r[2], f[1], f[0] + f[2] - r[0] - r[2], f[3]]);
            }
            if r[1] > f[1] {
                next.push([f[0], f[1], f[2], r[1] - f[1]]);
            }
            if r[1] + r[3] < f[1] + f[3] {
                next.push([f[0], r[1] + r[3], f[2], f[1] + f[3] - r[1] - r[3]]);
            }
        }
        // Drop rectangles contained in another (keep the first of equal ones).
        let contains = |a: &[u32; 4], b: &[u32; 4]| {
            a[0] <= b[0] && a[1] <= b[1] && a[0] + a[2] >= b[0] + b[2] && a[1] + a[3] >= b[1] + b[3]
        };
        free = next
            .iter()
            .enumerate()
            .filter(|&(i, f)| {
                !next
                    .iter()
                    .enumerate()
                    .any(|(j, g)| j != i && contains(g, f) && (g != f || j < i))
            })
            .map(|(_, f)| *f)
            .collect();
    }
    Some(out)
}

/// Shelf placement: each chart's padded bounding rectangle turned (by 0 or 90°) to its lower
/// height, tallest first (ties by chart id), left to right on shelves as high as their first
/// rectangle. Rectangles carry the padding on every side.
fn shelves(job: &Job<'_>, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
    let n = job.charts.len();
    let size: Vec<(u32, [u32; 2])> = (0..n)
        .map(|c| {
            let s = |k: u32| {
                Transform::new(&job.charts[c].uv, job.angles[c], d, job.padding)
                    .turned(k)
                    .size
            };
            let (s0, s1) = (s(0), s(1));
            if s1[1] < s0[1] { (1, s1) } else { (0, s0) }
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&c| std::cmp::Reverse(size[c].1[1]));
    let mut out = vec![(0u32, [0u32; 2]); n];
    let (mut x, mut y, mut shelf) = (0u32, 0u32, 0u32);
    for c in order {
        let (k, [w, h]) = size[c];
        if w > job.width {
            return None;
        }
        if x + w > job.width {
            y += shelf;
            x = 0;
            shelf = 0;
        }
        if y + h > job.height {
            return None;
        }
        out[c] = (k, [x, y]);
        x += w;
        shelf = shelf.max(h);
    }
    Some(out)
}

/// Raster placement at density `d` (see [`Job::place`]).
fn try_pack(job: &Job<'_>, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
    let rank = job.rank;
    let (charts, angles, order) = (job.charts, &job.angles[..], &job.order[..]);
    let (width, height, padding) = (job.width, job.height, job.padding);
    let mut page = Page::new(width, height);
    let mut out = vec![(0u32, [0u32; 2]); charts.len()];
    // Rows used so far: the first rows of the page that hold every placed mask.
    let mut top = 0u64;
    for &c in order {
        // The dilated mask is tested against the charts placed so far, the chart's own texels
        // are stamped: charts end up at least `padding` texels apart (and from the page edge,
        // as each mask has a `padding` margin).
        // Of the four turns, each at its first fit, the one that grows the used rows least
        // wins, then the earliest position, then the lower turn (xatlas likewise weighs a
        // placement by the atlas extent it leaves). They run in turn, each scan stopping where no
        // position can beat the best so far (densities, not turns, run in parallel: a chart's
        // scans are too short to share).
        // The chart is rasterised and dilated once; its turns are those masks turned.
        let t0 = Transform::new(&charts[c].uv, angles[c], d, padding);
        let fits = |t: &Transform| t.size[0] <= width && t.size[1] <= height;
        let base = (fits(&t0) || fits(&t0.turned(1))).then(|| {
            let m = rasterize(&charts[c], &t0);
            let g = m.dilate(padding);
            (m, g)
        });
        let attempt = |k: u32, best: Option<Key>| -> Option<(Key, [u32; 2])> {
            let t = t0.turned(k);
            let (_, g0) = base.as_ref()?;
            if t.size[0] > width || t.size[1] > height {
                return None;
            }
            let rows = t.size[1] as u64;
            // For one turn the key grows with the position, so its first fit is its best;
            // a position can beat `best` only before `best`'s or on a row that keeps the
            // used rows within `best`'s.
            let limit = best.map_or(u64::MAX, |b| {
                let by_rows = (b.rows + 1).saturating_sub(rows) * width as u64;
                by_rows.max(b.pos + 1)
            });
            let grown = g0.turned(k);
            first_fit(&page, &grown, limit).map(|(x, y)| {
                let key = Key {
                    rows: match rank {
                        Rank::Rows => top.max(y as u64 + rows),
                        Rank::Scanline => 0,
                    },
                    pos: y as u64 * width as u64 + x as u64,
                    turn: k,
                };
                (key, [x, y])
            })
        };
        let better = |a: Option<(Key, [u32; 2])>, b: Option<(Key, [u32; 2])>| match (a, b) {
            (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
            (a, b) => a.or(b),
        };
        let mut best = attempt(0, None);
        for k in 1..4 {
            let r = attempt(k, best.as_ref().map(|b| b.0));
            best = better(best, r);
        }
        let (key, pos) = best?;
        let k = key.turn;
        // Only the winning turn's own texels are stamped.
        let m = base.as_ref()?.0.turned(k);
        top = key.rows;
        page.stamp(&m, pos[0], pos[1]);
        out[c] = (k, pos);
    }
    Some(out)
}

/// How raster placement picks among a chart's four turns (each at its first fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Rank {
    /// Fewest page rows used, then the earliest position.
    Rows,
    /// The earliest position in scanline order.
    Scanline,
}

/// How a placement ranks (lower is better): the page rows used after it, its position
/// (`y·W + x`), its turn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Key {
    rows: u64,
    pos: u64,
    turn: u32,
}

/// The raster packer's page: its bits, each row's longest free run, and each row's clear
/// windows: bit `x` of level `j` is set when texels `x..x + 2^j` of the row are all clear
/// (within the width), so a window of any length `L` is the AND of two overlapping
/// power-of-two windows, `W_j(x) & W_j(x + L − 2^j)` with `2^j ≤ L < 2^(j+1)`.
struct Page {
    bits: Mask,
    free: Vec<u32>,
    levels: usize,
    /// Level `j`, row `y`, word `w` at `(j · rows + y) · stride + w`, `stride = words + 1`:
    /// a level's rows are contiguous, as a scan reads them, and each ends in a zero word, so a
    /// shifted read of word `w + 1` needs no bounds test.
    windows: Vec<u64>,
    stride: usize,
}

impl Page {
    fn new(width: u32, height: u32) -> Page {
        Page::from_mask(Mask::new(width, height))
    }

    fn from_mask(bits: Mask) -> Page {
        let levels = (32 - bits.width.leading_zeros()) as usize;
        let stride = bits.words + 1;
        let mut p = Page {
            free: vec![0; bits.rows as usize],
            windows: vec![0; bits.rows as usize * levels * stride],
            stride,
            levels,
            bits,
        };
        for y in 0..p.bits.rows {
            p.update(y);
        }
        p
    }

    /// Recomputes row `y`'s free run and windows from its bits.
    fn update(&mut self, y: u32) {
        let (words, levels) = (self.bits.words, self.levels);
        self.free[y as usize] = self.bits.free_run(y);
        let rows = self.bits.rows as usize;
        let at = |j: usize| (j * rows + y as usize) * self.stride;
        let mut prev: Vec<u64> = self.bits.row(y).iter().map(|&b| !b).collect();
        if !self.bits.width.is_multiple_of(64) {
            prev[words - 1] &= (1u64 << (self.bits.width % 64)) - 1;
        }
        self.windows[at(0)..at(0) + words].copy_from_slice(&prev);
        let mut next = vec![0u64; words];
        for j in 1..levels {
            for (w, n) in next.iter_mut().enumerate() {
                *n = prev[w] & shifted(&prev, 1 << (j - 1), w);
            }
            self.windows[at(j)..at(j) + words].copy_from_slice(&next);
            std::mem::swap(&mut prev, &mut next);
        }
    }

    #[cfg(test)]
    fn window(&self, y: u32, j: usize) -> &[u64] {
        let at = (j * self.bits.rows as usize + y as usize) * self.stride;
        &self.windows[at..at + self.bits.words]
    }

    fn stamp(&mut self, m: &Mask, x: u32, y: u32) {
        self.bits.stamp(m, x, y);
        for r in y..y + m.rows {
            self.update(r);
        }
    }
}

/// Word `w` of the multi-word bit string `bits` shifted down by `s` bits (bit `x` of the
/// result is bit `x + s` of `bits`; zeros come in past the end).
fn shifted(bits: &[u64], s: u32, w: usize) -> u64 {
    let (q, r) = ((s / 64) as usize, s % 64);
    let get = |i: usize| bits.get(i).copied().unwrap_or(0);
    if r == 0 {
        get(w + q)
    } else {
        (get(w + q) >> r) | (get(w + q + 1) << (64 - r))
    }
}

/// The first `(x, y)` in scanline order where `m` fits `page`, if before `limit` (`y·W + x`).
/// Rows `y` where some mask row's longest run exceeds the page row's longest free run are
/// skipped whole. Otherwise the positions of row `y` are tested 64 at a time, one word of
/// candidates `x` after another: a run of set bits `[a, b]` of mask row `r` fits at `x` when
/// the page row `y + r` has a clear window of `b − a + 1` texels at `x + a`, so a word's
/// candidates are the AND over all runs, and its test stops at the first run that empties
/// it. Runs are tried longest first, starting, for each word, from the one that emptied it
/// on the row before.
fn first_fit(page: &Page, m: &Mask, limit: u64) -> Option<(u32, u32)> {
    let (pw, ph) = (page.bits.width, page.bits.rows);
    if m.width > pw || m.rows > ph {
        return None;
    }
    let runs = m.runs();
    let longest: Vec<u32> = runs
        .iter()
        .map(|r| r.iter().map(|&(a, b)| b - a + 1).max().unwrap_or(0))
        .collect();
    // Every run as a probe: (mask row, first texel, start of its second window, level,
    // length).
    let mut probes: Vec<(u32, u32, u32, usize, u32)> = runs
        .iter()
        .enumerate()
        .flat_map(|(r, rr)| {
            rr.iter().map(move |&(a, b)| {
                let len = b - a + 1;
                let j = (31 - len.leading_zeros()) as usize;
                (r as u32, a, a + len - (1 << j), j, len)
            })
        })
        .collect();
    // Longest first (the most selective), ties in row order: a stable sort.
    probes.sort_by_key(|p| std::cmp::Reverse(p.4));
    // Each probe's two windows as (word offset in `page.windows` at row 0 and word 0, bit
    // shift): row `y`, word `w` adds `y · stride + w`. With `64 w + a < pw` (every candidate
    // `x` and run start `a` keep the window inside the row) the word after it is at most the
    // row's zero pad word.
    let (rows, stride) = (ph as usize, page.stride);
    let at =
        |r: u32, j: usize, x: u32| ((j * rows + r as usize) * stride + x as usize / 64, x % 64);
    let probes: Vec<[(usize, u32); 2]> = probes
        .iter()
        .map(|&(r, a, far, j, _)| [at(r, j, a), at(r, j, far)])
        .collect();
    let n = probes.len();
    let win = &page.windows[..];
    // Bits `s..s + 64` of the words from `i` on (`s < 64`; `(hi << 1) << (63 − s)` is 0 at
    // `s = 0`, where a shift by 64 would not be).
    let read = |i: usize, s: u32| (win[i] >> s) | ((win[i + 1] << 1) << (63 - s));
    let mut hints = vec![0usize; page.bits.words];
    // Rows that can reject a `y` by their longest run, longest first (the most selective).
    let mut check: Vec<u32> = (0..m.rows).filter(|&r| longest[r as usize] > 0).collect();
    check.sort_by_key(|&r| std::cmp::Reverse(longest[r as usize]));
    // Candidate positions `0..=pw − m.width`.
    let xmax = pw - m.width;
    let last = xmax as usize / 64;
    let tail = if xmax % 64 == 63 {
        !0
    } else {
        (1u64 << (xmax % 64 + 1)) - 1
    };
    for y in 0..=ph - m.rows {
        if y as u64 * pw as u64 >= limit {
            return None;
        }
        if check
            .iter()
            .any(|&r| longest[r as usize] > page.free[(y + r) as usize])
        {
            continue;
        }
        let row = y as usize * stride;
        for w in 0..=last {
            let hint = hints[w];
            let mut acc = if w == last { tail } else { !0 };
            let o = row + w;
            for i in 0..n {
                let k = if hint + i < n { hint + i } else { hint + i - n };
                let [(ia, sa), (ib, sb)] = probes[k];
                acc &= read(ia + o, sa) & read(ib + o, sb);
                if acc == 0 {
                    hints[w] = k;
                    break;
                }
            }
            if acc != 0 {
                let x = 64 * w as u32 + acc.trailing_zeros();
                return (y as u64 * pw as u64 + (x as u64) < limit).then_some((x, y));
            }
        }
    }
    None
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

    /// A `w × h` rectangle chart with its corner at the origin.
    fn rect(w: f64, h: f64) -> ChartUv {
        ChartUv {
            uv: vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]],
            tris: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn turns_ranked_by_rows_used_or_by_position() {
        // On a 100 × 100 page at density 1, an 80 × 30 chart takes the top-left corner. An
        // 18 × 60 chart fits first (in scanline order) upright at x = 80, y = 0, using 60 rows;
        // lying down it fits at y = 30, using 48. Ranked by rows it lies down, by position it
        // stands.
        let charts = [rect(80.0, 30.0), rect(18.0, 60.0)];
        let job = |rank| Job {
            charts: &charts,
            angles: vec![0.0, 0.0],
            order: vec![0, 1],
            width: 100,
            height: 100,
            padding: 0,
            method: PackMethod::Raster,
            rank,
        };
        let (rows, scan) = (
            try_pack(&job(Rank::Rows), 1.0).expect("fits"),
            try_pack(&job(Rank::Scanline), 1.0).expect("fits"),
        );
        assert_eq!(rows[0].1, [0, 0]);
        assert_eq!(scan[0].1, [0, 0]);
        assert_eq!(rows[1].1, [0, 30], "{rows:?}");
        assert_eq!(rows[1].0 % 2, 1, "lying down: {rows:?}");
        assert_eq!(scan[1].1, [80, 0], "{scan:?}");
        assert_eq!(scan[1].0 % 2, 0, "upright: {scan:?}");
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

    #[test]
    fn mask_runs_and_collisions_match_a_bit_by_bit_count() {
        let mut m = Mask::new(150, 3);
        for x in [0, 5, 6, 63, 64, 100, 149] {
            m.set(x, 0);
        }
        for x in 10..140 {
            m.set(x, 1);
        }
        let naive = |m: &Mask, y: u32| {
            let (mut best, mut run) = (0, 0);
            for x in 0..m.width {
                run = if m.get(x, y) { 0 } else { run + 1 };
                best = best.max(run);
            }
            best
        };
        for y in 0..3 {
            assert_eq!(m.free_run(y), naive(&m, y), "row {y}");
        }
        let mut small = Mask::new(3, 1);
        small.set(0, 0);
        small.set(2, 0);
        // At x = 62 the bits land on 62 and 64: 64 is set.
        assert!(m.collides(&small, 62, 0));
        assert!(!m.collides(&small, 65, 0));
        let g = small.dilate(1);
        assert_eq!((0..3).filter(|&x| g.get(x, 0)).count(), 3);
        assert_eq!(
            m.runs()[0],
            vec![(0, 0), (5, 6), (63, 64), (100, 100), (149, 149)]
        );
        assert_eq!(m.runs()[1], vec![(10, 139)]);
        // The page's clear windows against a texel-by-texel check, on every level.
        let page = Page::from_mask(m.clone());
        for y in 0..3 {
            for j in 0..page.levels {
                let win = page.window(y, j);
                for x in 0..m.width {
                    let clear = x + (1 << j) <= m.width && (x..x + (1 << j)).all(|t| !m.get(t, y));
                    let bit = win[x as usize / 64] >> (x % 64) & 1 == 1;
                    assert_eq!(bit, clear, "row {y}, level {j}, x {x}");
                }
            }
            assert_eq!(page.free[y as usize], naive(&m, y));
        }
    }

    #[test]
    fn turned_masks_are_the_masks_of_the_turned_charts() {
        let mut seed = 17u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for case in 0..30 {
            // A fan of thin random triangles: many rows, partial texels, runs across words.
            let n = 3 + case % 7;
            let mut uv = vec![[rnd() * 3.0, rnd() * 2.0]];
            let mut tris = Vec::new();
            for i in 0..n {
                uv.push([rnd() * 9.0 - 3.0, rnd() * 7.0 - 2.0]);
                if i > 0 {
                    tris.push([0, i as u32, i as u32 + 1]);
                }
            }
            let c = ChartUv { uv, tris };
            let t0 = Transform::new(&c.uv, rnd() * 6.0, 9.0 + 20.0 * rnd(), 2);
            let m0 = rasterize(&c, &t0);
            for k in 0..4 {
                let t = t0.turned(k);
                let m = m0.turned(k);
                assert_eq!((m.width, m.rows), (t.size[0], t.size[1]));
                // Conservative for the turned chart: every sampled point of every turned
                // triangle lies in a set texel (the turn maps texels onto texels).
                for tri in &c.tris {
                    let v = tri.map(|i| t.apply(c.uv[i as usize]));
                    for _ in 0..200 {
                        let (mut a, mut b) = (rnd(), rnd());
                        if a + b > 1.0 {
                            (a, b) = (1.0 - a, 1.0 - b);
                        }
                        let p = [0, 1]
                            .map(|o| v[0][o] + a * (v[1][o] - v[0][o]) + b * (v[2][o] - v[0][o]));
                        let (x, y) = (p[0] as u32, p[1] as u32);
                        assert!(
                            m.get(x.min(m.width - 1), y.min(m.rows - 1)),
                            "case {case}, turn {k}"
                        );
                    }
                }
                // Exactly the mask rasterised from the turned map, up to the rounding hair:
                // texels that differ must be within 1e-6 of a triangle (none in practice).
                let direct = rasterize(&c, &t);
                let differ = (0..m.rows)
                    .flat_map(|y| (0..m.width).map(move |x| (x, y)))
                    .filter(|&(x, y)| m.get(x, y) != direct.get(x, y))
                    .count();
                assert!(differ <= 2, "case {case}, turn {k}: {differ} texels differ");
                // Four turns are the identity; dilation commutes with turning.
                assert_eq!(m.turned(4 - k), m0, "case {case}, turn {k}");
                assert_eq!(m0.dilate(2).turned(k), m.dilate(2), "case {case}, turn {k}");
            }
        }
    }

    #[test]
    fn window_first_fit_finds_the_brute_force_position() {
        // Random pages and masks: the window scan against trying every position with the
        // bit-by-bit collision test.
        let mut seed = 11u64;
        let mut rnd = |n: u32| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) % n as u64) as u32
        };
        for case in 0..300 {
            let (w, h) = (40 + rnd(200), 10 + rnd(60));
            let mut page = Mask::new(w, h);
            let fill = 1 + rnd(8);
            for y in 0..h {
                for x in 0..w {
                    if rnd(10) < fill {
                        page.set(x, y);
                    }
                }
            }
            let (mw, mh) = (1 + rnd(12), 1 + rnd(6));
            let mut m = Mask::new(mw, mh);
            for y in 0..mh {
                for x in 0..mw {
                    if rnd(3) > 0 {
                        m.set(x, y);
                    }
                }
            }
            let brute = (0..=h.saturating_sub(mh))
                .flat_map(|y| (0..=w.saturating_sub(mw)).map(move |x| (x, y)))
                .find(|&(x, y)| !page.collides(&m, x, y));
            let page = Page::from_mask(page);
            assert_eq!(first_fit(&page, &m, u64::MAX), brute, "case {case}");
        }
    }

    #[test]
    fn hull_and_min_area_rectangle_of_a_turned_rectangle() {
        // A 4 × 1 rectangle turned by 30°: the minimum-area rectangle is the rectangle itself.
        let th = 30f64.to_radians();
        let (s, c) = th.sin_cos();
        let pts: Vec<[f64; 2]> = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0], [2.0, 0.5]]
            .iter()
            .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
            .collect();
        assert_eq!(convex_hull(&pts).len(), 4);
        let a = min_area_angle(&pts);
        // Undoing the turn, modulo 90°.
        let r = (a + th).rem_euclid(std::f64::consts::FRAC_PI_2);
        assert!(r.min(std::f64::consts::FRAC_PI_2 - r) < 1e-12, "angle {a}");
    }

    #[test]
    fn packed_charts_are_disjoint_padded_inside_the_page_and_deterministic() {
        let mut charts = Vec::new();
        let mut seed = 5u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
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
        let side = 128.0;
        let pad = 2.0 / side;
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
        eprintln!("efficiency {:.3}, density {:.3}", p.efficiency, p.density);
        assert!(p.efficiency > 0.3, "efficiency {}", p.efficiency);
    }

    /// Axis-aligned bounding boxes of the packed charts: inside the unit page and pairwise at
    /// least `pad` apart.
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
}
