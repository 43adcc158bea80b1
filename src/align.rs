//! Least-squares alignment of two UV maps by a similarity or a rigid motion (the 2D case of
//! Umeyama 1991, in complex numbers: `b ≈ z a + t`, `z = Σ conj(a′) b′ / Σ |a′|²` over centred
//! points, normalised to `|z| = 1` for a rigid motion), used to compare maps that agree only up
//! to such a transform.
//!
//! Imports nothing from the crate; `compare` imports it.

/// Which transform to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fit {
    Similarity,
    Rigid,
}

/// The fitted map `x ↦ z x + t` (`z` a complex number as `[re, im]`) and how far it misses.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Alignment {
    pub z: [f64; 2],
    pub t: [f64; 2],
    /// Largest distance between a mapped point of `a` and its point of `b`.
    pub max_deviation: f64,
    /// Root mean square of those distances.
    pub rms_deviation: f64,
}

impl Alignment {
    #[inline]
    pub fn apply(&self, x: [f64; 2]) -> [f64; 2] {
        let [zr, zi] = self.z;
        [
            zr * x[0] - zi * x[1] + self.t[0],
            zi * x[0] + zr * x[1] + self.t[1],
        ]
    }
}

fn centroid(p: &[[f64; 2]]) -> [f64; 2] {
    let n = p.len().max(1) as f64;
    let s = p.iter().fold([0.0, 0.0], |s, x| [s[0] + x[0], s[1] + x[1]]);
    [s[0] / n, s[1] / n]
}

/// Fits `a` onto `b` (same length) in least squares.
pub fn align(a: &[[f64; 2]], b: &[[f64; 2]], fit: Fit) -> Alignment {
    let (ca, cb) = (centroid(a), centroid(b));
    let (mut re, mut im, mut nn) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        let (ax, ay, bx, by) = (x[0] - ca[0], x[1] - ca[1], y[0] - cb[0], y[1] - cb[1]);
        re += ax * bx + ay * by;
        im += ax * by - ay * bx;
        nn += ax * ax + ay * ay;
    }
    let mut z = if nn > 0.0 {
        [re / nn, im / nn]
    } else {
        [1.0, 0.0]
    };
    if fit == Fit::Rigid {
        let m = z[0].hypot(z[1]);
        z = if m > 0.0 {
            [z[0] / m, z[1] / m]
        } else {
            [1.0, 0.0]
        };
    }
    let t = [
        cb[0] - (z[0] * ca[0] - z[1] * ca[1]),
        cb[1] - (z[1] * ca[0] + z[0] * ca[1]),
    ];
    let mut al = Alignment {
        z,
        t,
        max_deviation: 0.0,
        rms_deviation: 0.0,
    };
    let mut ss = 0.0;
    for (x, y) in a.iter().zip(b) {
        let p = al.apply(*x);
        let d = (p[0] - y[0]).hypot(p[1] - y[1]);
        al.max_deviation = al.max_deviation.max(d);
        ss += d * d;
    }
    al.rms_deviation = (ss / a.len().max(1) as f64).sqrt();
    al
}

/// Diagonal of the bounding box of a point set (0 when empty).
pub fn bbox_diagonal(p: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for x in p {
        for k in 0..2 {
            lo[k] = lo[k].min(x[k]);
            hi[k] = hi[k].max(x[k]);
        }
    }
    if p.is_empty() {
        0.0
    } else {
        (hi[0] - lo[0]).hypot(hi[1] - lo[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_similarity() {
        let a: Vec<[f64; 2]> = (0..50)
            .map(|i| [(i as f64 * 0.37).sin(), (i as f64 * 0.11).cos() * 2.0])
            .collect();
        let (s, th, t) = (1.7f64, 0.4f64, [3.0, -2.0]);
        let b: Vec<[f64; 2]> = a
            .iter()
            .map(|x| {
                [
                    s * (th.cos() * x[0] - th.sin() * x[1]) + t[0],
                    s * (th.sin() * x[0] + th.cos() * x[1]) + t[1],
                ]
            })
            .collect();
        let al = align(&a, &b, Fit::Similarity);
        assert!(al.max_deviation < 1e-12);
        assert!((al.z[0].hypot(al.z[1]) - s).abs() < 1e-12);
        assert!((al.z[1].atan2(al.z[0]) - th).abs() < 1e-12);
        // A rigid fit cannot absorb the scale.
        assert!(align(&a, &b, Fit::Rigid).max_deviation > 0.1);
        assert!((bbox_diagonal(&[[0.0, 0.0], [3.0, 4.0]]) - 5.0).abs() < 1e-15);
    }
}
