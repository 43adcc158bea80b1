//! The convex hull of a chart's UVs and the turn of its minimum-area bounding rectangle,
//! which every placement starts from. Imports nothing.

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

#[cfg(test)]
mod tests {
    use super::*;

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
}
