//! Raster placement: charts rasterised conservatively into bit-row masks ([`Mask`]), dilated
//! by the padding, and placed at their first fit in scanline order on the page ([`Page`],
//! [`first_fit`]), the best of four quarter turns kept ([`try_pack`]). Imports `super::job`
//! only.

use super::job::{ChartUv, Job, Rank, Transform};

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

/// Per chart (input order), the quarter turns and texel corner.
type Placed = Vec<(u32, [u32; 2])>;

/// Raster placement at density `d` (see [`Job::place`]).
pub(super) fn try_pack(job: &Job<'_>, d: f64) -> Option<Placed> {
    fill(job, d, false).map(|(out, _)| out)
}

/// Raster placement at density `d` of as many charts as fit: with `skip`, a chart that does
/// not fit is passed over (returned, in order) and the smaller ones after it are still
/// tried; without, the first that does not fit ends it (`None`).
pub(super) fn fill(job: &Job<'_>, d: f64, skip: bool) -> Option<(Placed, Vec<usize>)> {
    let rank = job.rank;
    let (charts, order) = (job.charts, &job.order[..]);
    let (width, height, padding) = (job.width, job.height, job.padding);
    let mut page = Page::new(width, height);
    let mut out = vec![(0u32, [0u32; 2]); charts.len()];
    let mut left = Vec::new();
    // Rows used so far: the first rows of the page that hold every placed mask.
    let mut top = 0u64;
    // Each dilated, turned mask met so far (many small charts share one) → the position
    // before which it cannot fit (`u64::MAX`: nowhere). The page only fills, so a later scan
    // of the same mask starts there and finds the same first fit as a scan from the start.
    let seen =
        std::cell::RefCell::new(std::collections::BTreeMap::<(u32, u32, Vec<u64>), u64>::new());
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
        // With eight orientations, the chart turned by an eighth is rasterised too.
        let fits = |t: &Transform| t.size[0] <= width && t.size[1] <= height;
        let bases: Vec<(Transform, Option<(Mask, Mask)>)> = (0..job.turns / 4)
            .map(|e| {
                let t0 = job.transform(c, d, 4 * e);
                let base = (fits(&t0) || fits(&t0.turned(1))).then(|| {
                    let m = rasterize(&charts[c], &t0);
                    let g = m.dilate(padding);
                    (m, g)
                });
                (t0, base)
            })
            .collect();
        let attempt = |k: u32, best: Option<Key>| -> Option<(Key, [u32; 2])> {
            let (t0, base) = &bases[(k / 4) as usize];
            let t = t0.turned(k % 4);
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
            let grown = g0.turned(k % 4);
            // Positions before the bound this mask met earlier are still occupied.
            let key = (grown.width, grown.rows, grown.bits);
            let start = seen.borrow().get(&key).copied().unwrap_or(0);
            if start == u64::MAX || start >= limit {
                return None;
            }
            let grown = Mask {
                width: key.0,
                rows: key.1,
                words: (key.0 as usize).div_ceil(64),
                bits: key.2,
            };
            let found = first_fit(&page, &grown, start, limit);
            let bound = match found {
                Some((x, y)) => y as u64 * width as u64 + x as u64,
                None => limit,
            };
            let key = (grown.width, grown.rows, grown.bits);
            seen.borrow_mut().insert(key, bound);
            found.map(|(x, y)| {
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
        for k in 1..job.turns {
            let r = attempt(k, best.as_ref().map(|b| b.0));
            best = better(best, r);
        }
        let Some((key, pos)) = best else {
            if skip {
                left.push(c);
                continue;
            }
            return None;
        };
        let k = key.turn;
        // Only the winning turn's own texels are stamped.
        let m = bases[(k / 4) as usize].1.as_ref()?.0.turned(k % 4);
        top = key.rows;
        page.stamp(&m, pos[0], pos[1]);
        out[c] = (k, pos);
    }
    Some((out, left))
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

/// The first `(x, y)` in scanline order where `m` fits `page`, if before `limit` (`y·W + x`),
/// scanning from the row of position `start` (the caller knows nothing fits before it).
/// Rows `y` where some mask row's longest run exceeds the page row's longest free run are
/// skipped whole. Otherwise the positions of row `y` are tested 64 at a time, one word of
/// candidates `x` after another: a run of set bits `[a, b]` of mask row `r` fits at `x` when
/// the page row `y + r` has a clear window of `b − a + 1` texels at `x + a`, so a word's
/// candidates are the AND over all runs, and its test stops at the first run that empties
/// it. Runs are tried longest first, starting, for each word, from the one that emptied it
/// on the row before.
fn first_fit(page: &Page, m: &Mask, start: u64, limit: u64) -> Option<(u32, u32)> {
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
    let y0 = (start / pw as u64).min(u32::MAX as u64) as u32;
    for y in y0..=ph.saturating_sub(m.rows) {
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
    use crate::atlas::pack::PackMethod;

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
            turns: 4,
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
            assert_eq!(first_fit(&page, &m, 0, u64::MAX), brute, "case {case}");
        }
    }
}
