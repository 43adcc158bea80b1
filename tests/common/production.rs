//! Deterministic production-like meshes (issue: production meshes): the marching-tetrahedra
//! surface of a noisy metaball field with floaters (what 3D-generation pipelines extract), and
//! its vertex clustering (what decimators and scanners do, making non-manifold edges and
//! vertices). Shared by `tests/atlas.rs` and `examples/production_meshes.rs`, which writes the
//! large ones for the benchmark.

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

/// Marching tetrahedra of [`field`] on an `n³` grid over [-1, 1]³: positions and triangles,
/// vertices shared across cells (one per crossed grid edge), wound outwards.
pub fn metaballs(n: usize, seed: u64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let m = n + 1;
    let at = |i: usize| -1.0 + 2.0 * i as f64 / n as f64;
    let id = |i: usize, j: usize, k: usize| (i + m * (j + m * k)) as u32;
    let mut val = vec![0.0; m * m * m];
    for k in 0..m {
        for j in 0..m {
            for i in 0..m {
                val[id(i, j, k) as usize] = field([at(i), at(j), at(k)], seed);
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
