//! Deterministic hard disks (issue: every method on every disk): long thin protrusions
//! (a hand whose fingers have aspect 20–100), spiral ramps, near-degenerate strips and C-shapes
//! whose tips nearly touch, each a single disk (one boundary loop, manifold, no pinched
//! vertex) in 3D. Shared by `tests/methods.rs` and `examples/hard_disks.rs`, which writes them
//! as OBJ for the benchmarks.
#![allow(dead_code)]

use std::collections::HashMap;
use std::f64::consts::PI;

/// Positions and counter-clockwise triangles of one mesh.
pub type Tris = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The union of unit cells `(i, j)` of the integer grid, two triangles a cell (the diagonal
/// alternating like a checkerboard, but through a convex corner, so that no triangle has all
/// three vertices on the outline), vertex `(i, j)` placed at `lift(i, j)`.
pub fn polyomino(cells: &[(i32, i32)], lift: impl Fn(f64, f64) -> [f64; 3]) -> Tris {
    let mut around: HashMap<(i32, i32), u32> = HashMap::new();
    for &(i, j) in cells {
        for v in [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)] {
            *around.entry(v).or_insert(0) += 1;
        }
    }
    let corner = |v: (i32, i32)| around[&v] == 1;
    let mut index: HashMap<(i32, i32), u32> = HashMap::new();
    let mut p = Vec::new();
    let mut t = Vec::with_capacity(cells.len() * 2);
    let mut vid = |i: i32, j: i32, p: &mut Vec<[f64; 3]>| -> u32 {
        *index.entry((i, j)).or_insert_with(|| {
            p.push(lift(i as f64, j as f64));
            (p.len() - 1) as u32
        })
    };
    for &(i, j) in cells {
        let a = vid(i, j, &mut p);
        let b = vid(i + 1, j, &mut p);
        let c = vid(i + 1, j + 1, &mut p);
        let d = vid(i, j + 1, &mut p);
        let ac = corner((i, j)) || corner((i + 1, j + 1));
        let bd = corner((i + 1, j)) || corner((i, j + 1));
        if ac || (!bd && (i + j).rem_euclid(2) == 0) {
            t.push([a, b, c]);
            t.push([a, c, d]);
        } else {
            t.push([a, b, d]);
            t.push([b, c, d]);
        }
    }
    (p, t)
}

/// A strip of `ns × nt` cells over `(s, t) ∈ [0, 1]²`, vertex `(s, t)` at `at(s, t)`.
pub fn strip(ns: usize, nt: usize, at: impl Fn(f64, f64) -> [f64; 3]) -> Tris {
    let cells: Vec<(i32, i32)> = (0..ns as i32)
        .flat_map(|i| (0..nt as i32).map(move |j| (i, j)))
        .collect();
    polyomino(&cells, |i, j| at(i / ns as f64, j / nt as f64))
}

/// A square palm of `palm × palm` cells with four fingers and a thumb, each `width` cells wide
/// and `width · aspect` long (one cell a unit), curled about the x axis with radius `palm`
/// beyond the palm (isometric) and a bump on the palm (not).
pub fn hand(palm: i32, width: i32, aspect: i32) -> Tris {
    let cells = hand_cells(palm, width, aspect);
    let (c, r) = (palm as f64 / 2.0, palm as f64);
    polyomino(&cells, move |x, y| {
        let bump = 0.2 * r * (-((x - c).powi(2) + (y - c).powi(2)) / (c * c)).exp();
        if y <= r {
            [x, y, bump]
        } else {
            let a = (y - r) / r;
            [x, r + r * a.sin(), bump + r * (1.0 - a.cos())]
        }
    })
}

/// The cells of [`hand`]'s outline: a `palm × palm` square with four fingers and a thumb, each
/// `width` cells wide and `width · aspect` long.
pub fn hand_cells(palm: i32, width: i32, aspect: i32) -> Vec<(i32, i32)> {
    let len = width * aspect;
    let gap = ((palm - 4 * width) / 5).max(1);
    let mut cells: Vec<(i32, i32)> = (0..palm)
        .flat_map(|i| (0..palm).map(move |j| (i, j)))
        .collect();
    for f in 0..4 {
        let x0 = gap + f * (width + gap);
        for i in x0..x0 + width {
            for j in palm..palm + len {
                cells.push((i, j));
            }
        }
    }
    for i in -(len / 2)..0 {
        for j in palm / 3..palm / 3 + width {
            cells.push((i, j));
        }
    }
    cells
}

/// A glove: the two sides of [`hand_cells`]'s outline, glued along the outline but for the
/// wrist (the palm's bottom edge, `j = 0`), inflated to a thickness of about `width`. The
/// fingers are closed tubes of circumference about `2.6 width` and length `aspect · width`, the
/// wrist is the one boundary loop: a disk whose harmonic (Tutte) maps shrink each finger by
/// about `exp(−4π · length / circumference)` towards its tip.
pub fn glove(palm: i32, width: i32, aspect: i32) -> Tris {
    let cells = hand_cells(palm, width, aspect);
    let (p, top) = polyomino(&cells, |x, y| [x, y, 0.0]);
    // Outline edges (one face) and their vertices; the wrist's edges stay open.
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &top {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *count.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let n = p.len();
    let mut seam = vec![false; n];
    for (&(a, b), &c) in &count {
        if c == 1 && !(p[a as usize][1] == 0.0 && p[b as usize][1] == 0.0) {
            seam[a as usize] = true;
            seam[b as usize] = true;
        }
    }
    // The wrist's two corners are glued too (they end the seam).
    // Grid distance to the seam, by breadth-first search over mesh edges.
    let mut adj = vec![Vec::new(); n];
    for &(a, b) in count.keys() {
        adj[a as usize].push(b as usize);
        adj[b as usize].push(a as usize);
    }
    let mut dist = vec![u32::MAX; n];
    let mut queue = std::collections::VecDeque::new();
    for v in 0..n {
        if seam[v] {
            dist[v] = 0;
            queue.push_back(v);
        }
    }
    while let Some(v) = queue.pop_front() {
        for &w in &adj[v] {
            if dist[w] == u32::MAX {
                dist[w] = dist[v] + 1;
                queue.push_back(w);
            }
        }
    }
    let half = (width as f64 / 2.0).max(0.5);
    let h = |v: usize| 0.5 * width as f64 * (dist[v] as f64 / half).min(1.0).sqrt();
    // Bottom sheet: its own copy of every vertex off the seam, faces reversed.
    let mut positions: Vec<[f64; 3]> = (0..n).map(|v| [p[v][0], p[v][1], h(v)]).collect();
    let mut other = vec![0u32; n];
    for v in 0..n {
        other[v] = if seam[v] {
            v as u32
        } else {
            positions.push([p[v][0], p[v][1], -h(v)]);
            (positions.len() - 1) as u32
        };
    }
    let mut tris = top.clone();
    tris.extend(top.iter().map(|t| {
        [
            other[t[0] as usize],
            other[t[2] as usize],
            other[t[1] as usize],
        ]
    }));
    (positions, tris)
}

/// A ramp along an Archimedean spiral of `turns` turns, `width` wide, rising `rise` a turn
/// (a helicoid-like strip: not developable).
pub fn spiral(turns: f64, width: f64, rise: f64) -> Tris {
    let ns = (turns * 120.0) as usize;
    strip(ns, 4, move |s, t| {
        let th = 2.0 * PI * turns * s + 2.0 * PI;
        let r = (th / (2.0 * PI)) * 2.5 * width + width * (t - 0.5);
        [
            r * th.cos(),
            r * th.sin(),
            rise * th / (2.0 * PI) + 0.3 * width * t * t,
        ]
    })
}

/// A strip of length 1 and width `width` (aspect `1 / width`, triangles of aspect about
/// `1 / (200 width)`), bent gently out of the plane.
pub fn sliver(width: f64) -> Tris {
    strip(200, 2, move |s, t| {
        [s, width * t, 0.1 * (PI * s).sin() + 0.05 * width * t * s]
    })
}

/// An annular sector of radii 1 and 2 around all but `gap` radians, lifted as the saddle
/// `z = k r² cos 2θ`: with `k > 0` its angle excess makes any near-isometric flattening close
/// the gap, so only a map that prevents boundary overlaps keeps the tips apart.
pub fn c_shape(gap: f64, k: f64) -> Tris {
    strip(240, 8, move |s, t| {
        let th = gap / 2.0 + s * (2.0 * PI - gap);
        let r = 1.0 + t;
        [r * th.cos(), r * th.sin(), k * r * r * (2.0 * th).cos()]
    })
}

/// A disk of `rings` rings of `sectors` vertices around a centre vertex, vertex at radius
/// `r ∈ (0, 1]` and angle `θ` placed at `at(r, θ)` (the centre at `at(0, 0)`).
pub fn polar(rings: usize, sectors: usize, at: impl Fn(f64, f64) -> [f64; 3]) -> Tris {
    let mut p = vec![at(0.0, 0.0)];
    for i in 1..=rings {
        for j in 0..sectors {
            p.push(at(
                i as f64 / rings as f64,
                2.0 * PI * j as f64 / sectors as f64,
            ));
        }
    }
    let v = |i: usize, j: usize| {
        if i == 0 {
            0
        } else {
            (1 + (i - 1) * sectors + j % sectors) as u32
        }
    };
    let mut t = Vec::new();
    for j in 0..sectors {
        t.push([0, v(1, j), v(1, j + 1)]);
    }
    for i in 1..rings {
        for j in 0..sectors {
            t.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            t.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    (p, t)
}

/// A spherical cap of polar angle `theta` (π/2 a hemisphere, near π almost the whole sphere):
/// most of the curvature of a closed surface on one disk.
pub fn cap(theta: f64) -> Tris {
    polar(40, 96, move |r, a| {
        let phi = r * theta;
        [phi.sin() * a.cos(), phi.sin() * a.sin(), -phi.cos()]
    })
}

/// A disk with `k` sharp spikes (cone tips of height `h` over radius 0.15) on a wavy ground:
/// angle deficits far from the plane's, concentrated at a few vertices.
pub fn spikes(k: usize, h: f64) -> Tris {
    polar(48, 128, move |r, a| {
        let (x, y) = (r * a.cos(), r * a.sin());
        let mut z = 0.05 * (7.0 * x).sin() * (5.0 * y).cos();
        for s in 0..k {
            let b = 2.0 * PI * s as f64 / k as f64;
            let (cx, cy) = (0.5 * b.cos(), 0.5 * b.sin());
            let d = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
            z += h * (1.0 - d / 0.15).max(0.0);
        }
        [x, y, z]
    })
}

/// Every hard disk, by name.
pub fn all() -> Vec<(String, Tris)> {
    vec![
        ("hand_p12_w2_a20".into(), hand(12, 2, 20)),
        ("hand_p12_w2_a100".into(), hand(12, 2, 100)),
        ("hand_p40_w4_a20".into(), hand(40, 4, 20)),
        ("hand_p40_w4_a50".into(), hand(40, 4, 50)),
        ("hand_p30_w1_a100".into(), hand(30, 1, 100)),
        ("hand_p24_w4_a100".into(), hand(24, 4, 100)),
        ("glove_p24_w4_a2".into(), glove(24, 4, 2)),
        ("glove_p24_w4_a3".into(), glove(24, 4, 3)),
        ("glove_p24_w4_a5".into(), glove(24, 4, 5)),
        ("glove_p24_w4_a20".into(), glove(24, 4, 20)),
        ("cap_150".into(), cap(150f64.to_radians())),
        ("cap_175".into(), cap(175f64.to_radians())),
        ("spikes_k5_h1".into(), spikes(5, 1.0)),
        ("spikes_k8_h3".into(), spikes(8, 3.0)),
        ("spiral_t4".into(), spiral(4.0, 1.0, 1.5)),
        ("spiral_t8".into(), spiral(8.0, 0.5, 0.5)),
        ("spiral_t40".into(), spiral(40.0, 0.1, 0.0)),
        ("sliver_1e-3".into(), sliver(1e-3)),
        ("sliver_1e-5".into(), sliver(1e-5)),
        ("c_gap0.05_flat".into(), c_shape(0.05, 0.0)),
        ("c_gap0.05_saddle".into(), c_shape(0.05, 0.15)),
        ("c_gap0.01_saddle".into(), c_shape(0.01, 0.3)),
    ]
}
