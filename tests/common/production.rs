//! Deterministic production-like meshes (issue: production meshes): the marching-tetrahedra
//! surface of a noisy metaball field with floaters (what 3D-generation pipelines extract), a
//! thickened gyroid sheet in a ball (genus in the hundreds), the vertex clustering of a mesh
//! (what scanners' and fast decimators' grids do, making non-manifold edges and vertices), its
//! quadric decimation (Garland and Heckbert 1997, without the link test, as fast simplifiers
//! run), and double-sided and flipped patches. Shared by `tests/atlas.rs` and
//! `examples/production_meshes.rs`, which writes the large ones for the benchmark.

/// Value noise in [-1, 1] from a hash of the lattice point (no state, any platform).
fn hash_noise(i: i64, j: i64, k: i64, seed: u64) -> f64 {
    let mut h = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (j as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (k as u64).wrapping_mul(0x1656_67B1_9E37_79F9)
        ^ seed;
    h ^= h >> 33;
    h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    h ^= h >> 33;
    (h >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Trilinear value noise at `p` with lattice spacing `s`.
fn noise(p: [f64; 3], s: f64, seed: u64) -> f64 {
    let q = p.map(|x| x / s);
    let b = q.map(|x| x.floor());
    let f = [q[0] - b[0], q[1] - b[1], q[2] - b[2]];
    let mut v = 0.0;
    for c in 0..8 {
        let d = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
        let w: f64 = (0..3)
            .map(|a| if d[a] == 1 { f[a] } else { 1.0 - f[a] })
            .product();
        v += w * hash_noise(
            b[0] as i64 + d[0] as i64,
            b[1] as i64 + d[1] as i64,
            b[2] as i64 + d[2] as i64,
            seed,
        );
    }
    v
}

/// The field: metaballs `Σ r² / |p − c|²` minus 1, plus noise; inside where positive.
fn field(p: [f64; 3], seed: u64) -> f64 {
    // Three overlapping blobs and two small floaters.
    const BALLS: [([f64; 3], f64); 5] = [
        ([0.0, 0.0, 0.0], 0.45),
        ([0.45, 0.1, 0.0], 0.35),
        ([-0.3, 0.35, 0.15], 0.3),
        ([0.85, 0.8, 0.7], 0.08),
        ([-0.8, -0.75, 0.8], 0.06),
    ];
    let mut s = -1.0;
    for (c, r) in BALLS {
        let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
        s += r * r / d2.max(1e-12);
    }
    s + 0.15 * noise(p, 0.15, seed)
}

/// Marching tetrahedra of [`field`] on an `n³` grid over [-1, 1]³ (see [`marching_tetrahedra`]).
pub fn metaballs(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    marching_tetrahedra(n, &|p| field(p, seed))
}

/// A gyroid sheet `|sin x cos y + sin y cos z + sin z cos x| < thickness` (coordinates scaled
/// to `periods` periods across [-1, 1]), inside the ball of radius 0.95, by marching tetrahedra
/// on an `n³` grid: a closed surface of genus in the hundreds at 4 periods.
pub fn gyroid(n: usize, periods: f64, thickness: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let w = std::f64::consts::PI * periods;
    marching_tetrahedra(n, &|p| {
        let [x, y, z] = p.map(|c| c * w);
        let g = x.sin() * y.cos() + y.sin() * z.cos() + z.sin() * x.cos();
        let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        (thickness - g.abs()).min(0.95 - r)
    })
}

/// Marching tetrahedra of `field` on an `n³` grid over [-1, 1]³: positions and triangles,
/// vertices shared across cells (one per crossed grid edge), wound outwards (inside where the
/// field is positive).
pub fn marching_tetrahedra(
    n: usize,
    field: &dyn Fn([f64; 3]) -> f64,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = n + 1;
    let at = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    let id = |i: usize, j: usize, k: usize| (i + m * (j + m * k)) as u32;
    let mut val = vec![0.0; m * m * m];
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                val[id(i, j, k) as usize] = field([at(i), at(j), at(k)]);
            }
        }
    }
    let pos = |g: u32| {
        let g = g as usize;
        [at(g % m), at((g / m) % m), at(g / (m * m))]
    };
    let mut verts: std::collections::HashMap<(u32, u32), u32> = Default::default();
    let mut p: Vec<[f64; 3]> = Vec::new();
    let mut t: Vec<[u32; 3]> = Vec::new();
    let mut cross = |a: u32, b: u32, p: &mut Vec<[f64; 3]>| -> u32 {
        let key = (a.min(b), a.max(b));
        *verts.entry(key).or_insert_with(|| {
            let (fa, fb) = (val[a as usize], val[b as usize]);
            let s = fa / (fa - fb);
            let (pa, pb) = (pos(a), pos(b));
            p.push([0, 1, 2].map(|c| pa[c] + s * (pb[c] - pa[c])));
            (p.len() - 1) as u32
        })
    };
    // Six tetrahedra about the cube's 0–6 diagonal: the same split in every cell, so faces match.
    const TETS: [[usize; 4]; 6] = [
        [0, 5, 1, 6],
        [0, 1, 2, 6],
        [0, 2, 3, 6],
        [0, 3, 7, 6],
        [0, 7, 4, 6],
        [0, 4, 5, 6],
    ];
    const CORNER: [[usize; 3]; 8] = [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],
    ];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let g = CORNER.map(|c| id(i + c[0], j + c[1], k + c[2]));
                for tet in TETS {
                    let v = tet.map(|c| g[c]);
                    let (ins, outs): (Vec<u32>, Vec<u32>) =
                        v.iter().partition(|&&x| val[x as usize] > 0.0);
                    let mut tris: Vec<[u32; 3]> = Vec::new();
                    match (ins.len(), outs.len()) {
                        (1, 3) => tris.push([0, 1, 2].map(|q| cross(ins[0], outs[q], &mut p))),
                        (3, 1) => tris.push([0, 1, 2].map(|q| cross(ins[q], outs[0], &mut p))),
                        (2, 2) => {
                            let q = [
                                cross(ins[0], outs[0], &mut p),
                                cross(ins[0], outs[1], &mut p),
                                cross(ins[1], outs[1], &mut p),
                                cross(ins[1], outs[0], &mut p),
                            ];
                            tris.push([q[0], q[1], q[2]]);
                            tris.push([q[0], q[2], q[3]]);
                        }
                        _ => {}
                    }
                    // Outwards: the normal points from an inside corner to an outside one.
                    let (pi, po) = (
                        pos(ins.first().copied().unwrap_or(0)),
                        pos(outs.first().copied().unwrap_or(0)),
                    );
                    let dir = [po[0] - pi[0], po[1] - pi[1], po[2] - pi[2]];
                    for mut tri in tris {
                        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                            continue;
                        }
                        let [a, b, c] = tri.map(|x| p[x as usize]);
                        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                        let nrm = [
                            e1[1] * e2[2] - e1[2] * e2[1],
                            e1[2] * e2[0] - e1[0] * e2[2],
                            e1[0] * e2[1] - e1[1] * e2[0],
                        ];
                        if nrm[0] * dir[0] + nrm[1] * dir[1] + nrm[2] * dir[2] < 0.0 {
                            tri.swap(1, 2);
                        }
                        t.push(tri);
                    }
                }
            }
        }
    }
    (p, t)
}

/// Vertex clustering on a grid of cell `h`: each cell's vertices become their mean, and
/// triangles that lose a corner are dropped; edges and vertices where clusters meet turn
/// non-manifold, as in a decimator's or a scanner's output.
pub fn cluster(p: &[[f64; 3]], t: &[[u32; 3]], h: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut cell: std::collections::HashMap<[i64; 3], u32> = Default::default();
    let mut sum: Vec<([f64; 3], f64)> = Vec::new();
    let map: Vec<u32> = p
        .iter()
        .map(|q| {
            let key = q.map(|x| (x / h).floor() as i64);
            let id = *cell.entry(key).or_insert_with(|| {
                sum.push(([0.0; 3], 0.0));
                (sum.len() - 1) as u32
            });
            let s = &mut sum[id as usize];
            for (acc, x) in s.0.iter_mut().zip(q) {
                *acc += x;
            }
            s.1 += 1.0;
            id
        })
        .collect();
    let pos = sum.iter().map(|(s, n)| s.map(|x| x / n)).collect();
    let tris = t
        .iter()
        .map(|tri| tri.map(|v| map[v as usize]))
        .filter(|x| x[0] != x[1] && x[1] != x[2] && x[0] != x[2])
        .collect();
    (pos, tris)
}

/// Quadric error decimation (Garland and Heckbert 1997) to about `target` triangles: edges
/// collapse cheapest first to the point minimising the summed squared distances to their
/// vertices' planes (or the better end or midpoint where that is singular); a collapse that
/// would turn a remaining face over is skipped. No link test, as in fast simplifiers: the
/// result may have non-manifold edges and vertices. Deterministic (ties by vertex ids).
pub fn decimate(p: &[[f64; 3]], t: &[[u32; 3]], target: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    use std::cmp::Reverse;
    type Q = [f64; 10]; // a², ab, ac, ad, b², bc, bd, c², cd, d² of the plane (a, b, c, d)
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let eval = |q: &Q, x: [f64; 3]| {
        let [a2, ab, ac, ad, b2, bc, bd, c2, cd, d2] = *q;
        a2 * x[0] * x[0]
            + 2.0 * ab * x[0] * x[1]
            + 2.0 * ac * x[0] * x[2]
            + 2.0 * ad * x[0]
            + b2 * x[1] * x[1]
            + 2.0 * bc * x[1] * x[2]
            + 2.0 * bd * x[1]
            + c2 * x[2] * x[2]
            + 2.0 * cd * x[2]
            + d2
    };
    let mut pos = p.to_vec();
    let mut tris = t.to_vec();
    let mut alive = vec![true; tris.len()];
    let mut quad = vec![[0.0f64; 10]; pos.len()];
    let mut faces: Vec<Vec<u32>> = vec![Vec::new(); pos.len()];
    for (f, tri) in tris.iter().enumerate() {
        let [a, b, c] = tri.map(|v| pos[v as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let l = dot(n, n).sqrt();
        if l > 0.0 {
            let n = n.map(|x| x / l);
            let d = -dot(n, a);
            let k = [
                n[0] * n[0],
                n[0] * n[1],
                n[0] * n[2],
                n[0] * d,
                n[1] * n[1],
                n[1] * n[2],
                n[1] * d,
                n[2] * n[2],
                n[2] * d,
                d * d,
            ];
            for &v in tri {
                for (q, x) in quad[v as usize].iter_mut().zip(k) {
                    *q += x;
                }
            }
        }
        for &v in tri {
            faces[v as usize].push(f as u32);
        }
    }
    // The collapse point of edge (u, v) and its cost.
    let best = |quad: &[Q], pos: &[[f64; 3]], u: u32, v: u32| -> (f64, [f64; 3]) {
        let mut q = quad[u as usize];
        for (a, b) in q.iter_mut().zip(&quad[v as usize]) {
            *a += b;
        }
        let [a2, ab, ac, ad, b2, bc, bd, c2, cd, _] = q;
        let det = a2 * (b2 * c2 - bc * bc) - ab * (ab * c2 - bc * ac) + ac * (ab * bc - b2 * ac);
        let scale = (a2 + b2 + c2).powi(3);
        let mut cands = vec![pos[u as usize], pos[v as usize]];
        cands.push([0, 1, 2].map(|k| 0.5 * (pos[u as usize][k] + pos[v as usize][k])));
        if det.abs() > 1e-9 * scale {
            // Cramer's rule on A x = -b.
            let r = [-ad, -bd, -cd];
            let x = (r[0] * (b2 * c2 - bc * bc) - ab * (r[1] * c2 - bc * r[2])
                + ac * (r[1] * bc - b2 * r[2]))
                / det;
            let y = (a2 * (r[1] * c2 - bc * r[2]) - r[0] * (ab * c2 - bc * ac)
                + ac * (ab * r[2] - r[1] * ac))
                / det;
            let z = (a2 * (b2 * r[2] - r[1] * bc) - ab * (ab * r[2] - r[1] * ac)
                + r[0] * (ab * bc - b2 * ac))
                / det;
            cands.insert(0, [x, y, z]);
        }
        cands.into_iter().map(|x| (eval(&q, x).max(0.0), x)).fold(
            (f64::INFINITY, [0.0; 3]),
            |b, c| if c.0 < b.0 { c } else { b },
        )
    };
    let mut stamp = vec![0u32; pos.len()];
    let mut heap = std::collections::BinaryHeap::new();
    let mut edges: Vec<(u32, u32)> = tris
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    for (u, v) in edges {
        let (c, _) = best(&quad, &pos, u, v);
        heap.push(Reverse((c.to_bits(), u, v, 0u32, 0u32)));
    }
    let mut count = tris.len();
    let dead = u32::MAX;
    while count > target {
        let Some(Reverse((_, u, v, su, sv))) = heap.pop() else {
            break;
        };
        if stamp[u as usize] != su || stamp[v as usize] != sv {
            continue;
        }
        let (_, x) = best(&quad, &pos, u, v);
        // Faces of u or v that stay: none may turn over or collapse.
        let turns = [u, v].iter().any(|&w| {
            faces[w as usize].iter().any(|&f| {
                let tri = tris[f as usize];
                if !alive[f as usize] || (tri.contains(&u) && tri.contains(&v)) {
                    return false;
                }
                let old = tri.map(|y| pos[y as usize]);
                let new = tri.map(|y| if y == w { x } else { pos[y as usize] });
                let n0 = cross(sub(old[1], old[0]), sub(old[2], old[0]));
                let n1 = cross(sub(new[1], new[0]), sub(new[2], new[0]));
                dot(n0, n1) <= 0.0
            })
        });
        if turns {
            continue;
        }
        pos[u as usize] = x;
        let qv = quad[v as usize];
        for (a, b) in quad[u as usize].iter_mut().zip(qv) {
            *a += b;
        }
        let moved = std::mem::take(&mut faces[v as usize]);
        for &f in &moved {
            if !alive[f as usize] {
                continue;
            }
            let tri = &mut tris[f as usize];
            if tri.contains(&u) {
                alive[f as usize] = false;
                count -= 1;
            } else {
                for y in tri.iter_mut() {
                    if *y == v {
                        *y = u;
                    }
                }
                faces[u as usize].push(f);
            }
        }
        faces[u as usize].retain(|&f| alive[f as usize]);
        stamp[v as usize] = dead;
        stamp[u as usize] += 1;
        let mut around: Vec<u32> = faces[u as usize]
            .iter()
            .flat_map(|&f| tris[f as usize])
            .filter(|&y| y != u)
            .collect();
        around.sort_unstable();
        around.dedup();
        for y in around {
            let (c, _) = best(&quad, &pos, u, y);
            let (a, b) = (u.min(y), u.max(y));
            heap.push(Reverse((
                c.to_bits(),
                a,
                b,
                stamp[a as usize],
                stamp[b as usize],
            )));
        }
    }
    // Compact: the vertices still used, in order.
    let mut map = vec![u32::MAX; pos.len()];
    let mut out_p = Vec::new();
    let mut out_t = Vec::new();
    for (f, tri) in tris.iter().enumerate() {
        if !alive[f] {
            continue;
        }
        out_t.push(tri.map(|v| {
            if map[v as usize] == u32::MAX {
                map[v as usize] = out_p.len() as u32;
                out_p.push(pos[v as usize]);
            }
            map[v as usize]
        }));
    }
    (out_p, out_t)
}

/// Stamps `count` patches of about `size` faces each (grown breadth-first over shared edges from
/// evenly spaced seed faces) in turn as a double-sided copy on shared vertices, a double-sided
/// copy on vertices of its own, and a flip in place: the defects a generator's or a scanner's
/// output carries. Faces of the mesh keep their order; copies are appended.
pub fn with_patches(
    p: &[[f64; 3]],
    t: &[[u32; 3]],
    count: usize,
    size: usize,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let mut by_edge: std::collections::HashMap<(u32, u32), Vec<u32>> = Default::default();
    for (f, tri) in t.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            by_edge
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push(f as u32);
        }
    }
    let mut taken = vec![false; t.len()];
    let (mut pos, mut tris) = (p.to_vec(), t.to_vec());
    for i in 0..count {
        let seed = (i * t.len()) / count.max(1);
        if taken[seed] {
            continue;
        }
        let mut patch = vec![seed as u32];
        taken[seed] = true;
        let mut head = 0;
        while head < patch.len() && patch.len() < size {
            let tri = t[patch[head] as usize];
            head += 1;
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                for &g in &by_edge[&(a.min(b), a.max(b))] {
                    if !taken[g as usize] && patch.len() < size {
                        taken[g as usize] = true;
                        patch.push(g);
                    }
                }
            }
        }
        let rev = |x: [u32; 3]| [x[0], x[2], x[1]];
        match i % 3 {
            0 => tris.extend(patch.iter().map(|&f| rev(t[f as usize]))),
            1 => {
                let mut own: std::collections::HashMap<u32, u32> = Default::default();
                for &f in &patch {
                    let tri = rev(t[f as usize]).map(|v| {
                        *own.entry(v).or_insert_with(|| {
                            pos.push(p[v as usize]);
                            (pos.len() - 1) as u32
                        })
                    });
                    tris.push(tri);
                }
            }
            _ => {
                for &f in &patch {
                    tris[f as usize] = rev(t[f as usize]);
                }
            }
        }
    }
    (pos, tris)
}
