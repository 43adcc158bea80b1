//! Rectangle placements: each chart's padded bounding rectangle in its minimum-area turn
//! placed by MaxRects ([`max_rects`], Jylänki 2010) or on shelves ([`shelves`]). Imports
//! `super::job` only.

use super::job::{Job, Transform};

/// MaxRects (Jylänki 2010) on each chart's padded bounding rectangle in its min-area
/// orientation or turned 90°, best short side fit, free rectangles split and pruned after each
/// placement. Rectangles carry the padding on every side, so charts end up at least twice the
/// padding apart.
pub(super) fn max_rects(job: &Job<'_>, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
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
/// height, the job's charts tallest first (ties by chart id), left to right on shelves as high as their first
/// rectangle. Rectangles carry the padding on every side.
pub(super) fn shelves(job: &Job<'_>, d: f64) -> Option<Vec<(u32, [u32; 2])>> {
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
    // The job's charts, tallest first, ties by chart id.
    let mut order = job.order.clone();
    order.sort_unstable_by_key(|&c| (std::cmp::Reverse(size[c].1[1]), c));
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
