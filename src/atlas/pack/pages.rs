//! Packing at a given texel density onto as many pages as it takes (xatlas's
//! `texelsPerUnit` with a fixed resolution): charts are placed largest first on the first
//! page where they fit, page after page; page `k` holds UVs `[k, k + 1] × [0, h/w]` (UDIM
//! tiles side by side along `u`).
//!
//! Imports `job` and `raster` of `pack`, and `error`.

use super::job::{ChartUv, Job, PackMethod, Rank, Transform};
use super::raster::fill;
use crate::error::{Error, Result};

/// Most pages one packing may take (a texel density far too high for the page fails here,
/// instead of allocating a page per chart without end).
pub const MAX_PAGES: u32 = 4096;

/// Per chart (input order): page, quarter turns and texel corner, for `order` (largest first)
/// at density `d` on `width × height` pages.
pub(super) fn place_pages(
    charts: &[ChartUv],
    angles: &[f64],
    order: Vec<usize>,
    method: PackMethod,
    (width, height, padding): (u32, u32, u32),
    d: f64,
) -> Result<Vec<(u32, u32, [u32; 2])>> {
    // A chart larger than a page in both turns never fits.
    for &c in &order {
        let t = Transform::new(&charts[c].uv, angles[c], d, padding);
        let fits = |s: [u32; 2]| s[0] <= width && s[1] <= height;
        if !fits(t.size) && !fits([t.size[1], t.size[0]]) {
            return Err(Error::Invalid(format!(
                "chart {c} takes {}×{} texels at {d} texels per unit (padding included), more \
                 than a {width}×{height} page: lower --texels-per-unit or raise --resolution",
                t.size[0], t.size[1]
            )));
        }
    }
    let mut out = vec![(0u32, 0u32, [0u32; 2]); charts.len()];
    let mut rest = order;
    let mut page = 0u32;
    while !rest.is_empty() {
        if page == MAX_PAGES {
            return Err(Error::Invalid(format!(
                "the charts need more than {MAX_PAGES} pages of {width}×{height} at {d} texels \
                 per unit: lower --texels-per-unit or raise --resolution"
            )));
        }
        let mut job = Job {
            charts,
            angles: angles.to_vec(),
            order: rest.clone(),
            width,
            height,
            padding,
            method,
            rank: Rank::Rows,
            turns: 4,
        };
        let (placed, left) = match method {
            PackMethod::Raster => fill(&job, d, true)
                .ok_or_else(|| Error::Invalid("internal: raster fill gave up".into()))?,
            _ => {
                // Rectangle placements fit all or nothing: the longest prefix of the order
                // that fits (bisected; one chart always fits an empty page).
                let (mut lo, mut hi) = (1usize, rest.len());
                let whole = job.place(d);
                let placed = if let Some(p) = whole {
                    lo = hi;
                    p
                } else {
                    let mut best = None;
                    while lo < hi {
                        let mid = (lo + hi).div_ceil(2);
                        job.order = rest[..mid].to_vec();
                        match job.place(d) {
                            Some(p) => {
                                lo = mid;
                                best = Some(p);
                            }
                            None => hi = mid - 1,
                        }
                    }
                    match best {
                        Some(p) => p,
                        None => {
                            job.order = rest[..1].to_vec();
                            job.place(d).ok_or_else(|| {
                                Error::Invalid("internal: a chart fits no page".into())
                            })?
                        }
                    }
                };
                (placed, rest[lo..].to_vec())
            }
        };
        if left.len() == rest.len() {
            return Err(Error::Invalid(
                "internal: no chart fits an empty page".into(),
            ));
        }
        let mut is_left = vec![false; charts.len()];
        for &c in &left {
            is_left[c] = true;
        }
        for &c in &rest {
            if !is_left[c] {
                let (k, texel) = placed[c];
                out[c] = (page, k, texel);
            }
        }
        rest = left;
        page += 1;
    }
    Ok(out)
}
