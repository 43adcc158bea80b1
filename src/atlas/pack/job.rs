//! What one placement works on: the charts ([`ChartUv`]), the placement method
//! ([`PackMethod`]), each chart's map to texels ([`Transform`]) and the job of one density
//! step ([`Job`]). Imports nothing of `atlas::`: every other file of `pack` imports this one.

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
    /// time, loosest. Taken instead of the others above [`super::MAX_CHARTS_SEARCHED`]
    /// charts.
    Shelf,
}

/// Chart UV → texel coordinates of its mask, `q = M p + shift`: rotate, scale by the density,
/// shift so the minimum sits at `(padding, padding)`; turns by quarter turns inside the mask's
/// box ([`Transform::turned`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Transform {
    m: [[f64; 2]; 2],
    shift: [f64; 2],
    pub(super) size: [u32; 2],
    /// Width and height of the turned, scaled chart (without padding).
    pub(super) extent: [f64; 2],
}

impl Transform {
    pub(super) fn new(uv: &[[f64; 2]], angle: f64, d: f64, padding: u32) -> Transform {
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
    /// (`raster::Mask::turned`); the padding margins stay at least `padding` wide.
    pub(super) fn turned(&self, k: u32) -> Transform {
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

    pub(super) fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.m[0][0] * p[0] + self.m[0][1] * p[1] + self.shift[0],
            self.m[1][0] * p[0] + self.m[1][1] * p[1] + self.shift[1],
        ]
    }
}

/// What every density step packs: the charts, their orientations and order, the page.
pub(super) struct Job<'a> {
    pub(super) charts: &'a [ChartUv],
    /// Minimum-area-rectangle angle of each chart.
    pub(super) angles: Vec<f64>,
    /// Largest first, ties by chart id.
    pub(super) order: Vec<usize>,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) padding: u32,
    pub(super) method: PackMethod,
    /// How raster placement ranks a chart's turns.
    pub(super) rank: Rank,
    /// Orientations raster placement tries per chart: 4 (quarter turns of the minimum-area
    /// rectangle's angle) or 8 (also those turned by an eighth).
    pub(super) turns: u32,
}

impl Job<'_> {
    /// Chart `c`'s map at density `d` in orientation `k`: `k % 4` quarter turns of the
    /// minimum-area angle, plus an eighth of a turn for `k ≥ 4`.
    pub(super) fn transform(&self, c: usize, d: f64, k: u32) -> Transform {
        let a = if k < 4 {
            self.angles[c]
        } else {
            self.angles[c] + std::f64::consts::FRAC_PI_4
        };
        Transform::new(&self.charts[c].uv, a, d, self.padding).turned(k % 4)
    }

    /// The rotation of orientation `k` of chart `c` (radians).
    pub(super) fn angle(&self, c: usize, k: u32) -> f64 {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
        let a = if k < 4 {
            self.angles[c]
        } else {
            self.angles[c] + FRAC_PI_4
        };
        a + (k % 4) as f64 * FRAC_PI_2
    }
}

/// How raster placement picks among a chart's four turns (each at its first fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Rank {
    /// Fewest page rows used, then the earliest position.
    Rows,
    /// The earliest position in scanline order.
    Scanline,
}
