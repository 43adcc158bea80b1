//! The toric case of the orbifold maps: a closed genus-1 surface mapped seamlessly onto a flat
//! torus `R² / (Z t1 + Z t2)`, the transitions across the cut pure translations (Tutte on the
//! torus: Gortler, Gotsman and Thurston 2006; the lattice of the discrete conformal structure
//! from the period matrix of the cotangent energy).
//!
//! Imports `super::{Prepared, spec, options}`, `mesh` (the cut, topology), `geometry`
//! (mean-value weights), `distortion` (the flip count), `solve` and `error`; never `gpu`,
//! `atlas` or the CLI.
//!
//! The cut is [`crate::mesh::cut::cut_to_disk`]'s (a system of loops, straightened): a disk
//! whose boundary pairs every edge `k` with its twin `j`. Runs of pairs `(k, j), (k+1, j−1), …`
//! are the cut's branches `b`; the copy across branch `b` is the copy on its first side plus
//! `τ_b`. Around a vertex of the cut graph the translations must close up, `Σ ± τ_b = 0`; the
//! solutions form a rank-2 lattice, `τ_b = n1_b t1 + n2_b t2` with integer `n1, n2`. So each cut
//! vertex copy `c` of vertex `v` sits at `u_c = y_v + o1_c t1 + o2_c t2`, and the unknowns are
//! one `y_v` per vertex, the first pinned at 0.
//!
//! The lattice: with `t1 = (1, 0)` (rotation and scale are free) and cotangent weights, the
//! harmonic map's Dirichlet energy is `E = [1 x] S [1 x]ᵀ + S22 y²` for `t2 = (x, y)`, where
//! `S_ij` is the energy cross term of the two unit period responses (two scalar solves);
//! `E / A` with the area `A = det(t1, t2) = y` is smallest at `x = −S12/S22`,
//! `y = √det S / S22`: the conformal lattice (`E − A` is the conformal energy). The map itself
//! uses the chosen weights, symmetrised (`(w_ij + w_ji)/2`: a flat torus map needs symmetric
//! weights; positive ones make it an embedding, Gortler et al. 2006): for translations the two
//! coordinates decouple, one scalar system (Cholesky) with two right-hand sides.

use faer::Mat;

use super::Prepared;
use super::options::{OrbifoldOptions, TutteWeights};
use super::spec::{OrbifoldReport, OrbifoldSeam};
use crate::error::{Error, Result};
use crate::mesh::cut::{Cut, cut_to_disk};
use crate::mesh::{Mesh, Topology};
use crate::solve::{Cholesky, SparseLu, Triplets};

type V2 = [f64; 2];

/// The boundary loop of the cut disk, each edge's twin edge on it, each edge's branch and
/// side sign, and the number of branches.
struct Pairing {
    lp: Vec<u32>,
    twin: Vec<usize>,
    branch: Vec<usize>,
    sign: Vec<i32>,
    branches: usize,
}

fn pairing(cut: &Cut, ct: &Topology) -> Result<Pairing> {
    let bad = || Error::Invalid("flat torus: the cut is not a disk with paired sides".into());
    if ct.boundary_loops.len() != 1 {
        return Err(bad());
    }
    let raw = &ct.boundary_loops[0];
    let m = raw.len();
    let input = |c: u32| cut.xref[c as usize];
    let key = |l: &[u32], k: usize| (input(l[k]), input(l[(k + 1) % m]));
    let mut at = std::collections::HashMap::with_capacity(m);
    for k in 0..m {
        at.insert(key(raw, k), k);
    }
    let twin_raw: Vec<usize> = (0..m)
        .map(|k| {
            let (a, b) = key(raw, k);
            at.get(&(b, a)).copied().ok_or_else(bad)
        })
        .collect::<Result<_>>()?;
    // Start the loop at a corner, where consecutive edges' twins stop running backwards, so no
    // branch straddles the start.
    let corner = (0..m)
        .find(|&k| twin_raw[(k + m - 1) % m] != (twin_raw[k] + 1) % m)
        .ok_or_else(bad)?;
    let lp: Vec<u32> = (0..m).map(|i| raw[(corner + i) % m]).collect();
    let twin: Vec<usize> = (0..m)
        .map(|i| (twin_raw[(corner + i) % m] + m - corner) % m)
        .collect();
    let mut branch = vec![usize::MAX; m];
    let mut sign = vec![0i32; m];
    let mut branches = 0;
    for k in 0..m {
        if branch[k] != usize::MAX {
            continue;
        }
        let continues = k > 0 && sign[k - 1] == 1 && twin[k - 1] == twin[k] + 1;
        let b = if continues {
            branch[k - 1]
        } else {
            branches += 1;
            branches - 1
        };
        branch[k] = b;
        branch[twin[k]] = b;
        sign[k] = 1;
        sign[twin[k]] = -1;
    }
    Ok(Pairing {
        lp,
        twin,
        branch,
        sign,
        branches,
    })
}

/// Integer lattice coefficients, one pair per cut vertex copy or per branch.
type Coefficients = Vec<[i64; 2]>;

/// Integer offsets `(o1, o2)` of every cut vertex copy and the branches' lattice coefficients.
fn offsets(cut: &Cut, pr: &Pairing) -> Result<(Coefficients, Coefficients)> {
    let m = pr.lp.len();
    let nb = pr.branches;
    let nc = cut.xref.len();
    // Moves between copies: from the copy at the start (end) of edge k to the copy at the end
    // (start) of its twin, adding sign_k · τ_branch.
    let mut moves: Vec<Vec<(usize, usize, i32)>> = vec![Vec::new(); nc];
    for k in 0..m {
        let j = pr.twin[k];
        let (b, s) = (pr.branch[k], pr.sign[k]);
        for (c, d) in [
            (pr.lp[k], pr.lp[(j + 1) % m]),
            (pr.lp[(k + 1) % m], pr.lp[j]),
        ] {
            moves[c as usize].push((d as usize, b, s));
            moves[d as usize].push((c as usize, b, -s));
        }
    }
    // Symbolic offsets (coefficients of each τ_b) by a walk over each vertex's copies; a copy
    // reached twice gives a closing relation.
    let mut sym: Vec<Option<Vec<i64>>> = vec![None; nc];
    let mut relations: Vec<Vec<i64>> = Vec::new();
    for c0 in 0..nc {
        if sym[c0].is_some() || moves[c0].is_empty() {
            continue;
        }
        sym[c0] = Some(vec![0; nb]);
        let mut stack = vec![c0];
        while let Some(c) = stack.pop() {
            let here = sym[c].clone().unwrap_or_default();
            for &(d, b, s) in &moves[c] {
                let mut there = here.clone();
                there[b] += s as i64;
                match &sym[d] {
                    None => {
                        sym[d] = Some(there);
                        stack.push(d);
                    }
                    Some(old) => {
                        let r: Vec<i64> = there.iter().zip(old).map(|(a, b)| a - b).collect();
                        if r.iter().any(|&x| x != 0) {
                            relations.push(r);
                        }
                    }
                }
            }
        }
    }
    let basis = null_basis(&relations, nb)?;
    let coef: Vec<[i64; 2]> = (0..nb).map(|b| [basis[0][b], basis[1][b]]).collect();
    let off = sym
        .iter()
        .map(|s| match s {
            None => [0, 0],
            Some(s) => [0, 1].map(|i| s.iter().zip(&basis[i]).map(|(a, b)| a * b).sum()),
        })
        .collect();
    Ok((off, coef))
}

/// Two integer vectors spanning `{x : R x = 0}`, by elimination with the ±1 pivots the cut's
/// relations have; an error unless the null space has rank 2 (a torus).
fn null_basis(rows: &[Vec<i64>], n: usize) -> Result<[Vec<i64>; 2]> {
    let mut r: Vec<Vec<i64>> = rows.to_vec();
    let mut pivots: Vec<(usize, usize)> = Vec::new();
    let mut row = 0;
    for col in 0..n {
        let Some(p) = (row..r.len()).find(|&i| r[i][col].abs() == 1) else {
            if (row..r.len()).any(|i| r[i][col] != 0) {
                return Err(Error::Invalid(
                    "flat torus: the cut's relations are not unimodular".into(),
                ));
            }
            continue;
        };
        r.swap(row, p);
        let pr = r[row].clone();
        for (i, ri) in r.iter_mut().enumerate() {
            if i != row && ri[col] != 0 {
                let f = ri[col] * pr[col];
                for (x, y) in ri.iter_mut().zip(&pr) {
                    *x -= f * y;
                }
            }
        }
        pivots.push((row, col));
        row += 1;
    }
    let free: Vec<usize> = (0..n)
        .filter(|c| !pivots.iter().any(|p| p.1 == *c))
        .collect();
    if free.len() != 2 {
        return Err(Error::Invalid(format!(
            "flat torus: the cut's translations have {} degrees of freedom, not 2",
            free.len()
        )));
    }
    Ok([free[0], free[1]].map(|f| {
        let mut x = vec![0i64; n];
        x[f] = 1;
        for &(pr, pc) in &pivots {
            // r[pr][pc] = ±1: x_pc = −(Σ_free r[pr][f] x_f) / r[pr][pc].
            x[pc] = -r[pr][f] * r[pr][pc];
        }
        x
    }))
}

/// Solves the scalar Tutte system over one unknown per vertex (vertex `pin` at 0) for each
/// right-hand side column: rows `Σ_j w_cj (y_j + o_j − y_c − o_c) = 0` of every copy `c`,
/// summed per vertex, with the offsets `o` of each column.
fn solve(
    cut: &Cut,
    n: usize,
    pin: usize,
    directed: &[(u32, u32, f64)],
    offsets: &[Vec<f64>],
    symmetric: bool,
) -> Result<Vec<Vec<f64>>> {
    let var = |v: usize| match v.cmp(&pin) {
        std::cmp::Ordering::Less => Some(v),
        std::cmp::Ordering::Equal => None,
        std::cmp::Ordering::Greater => Some(v - 1),
    };
    let assemble = |lower: bool| {
        let mut a = Triplets::new(lower);
        let mut b = Mat::<f64>::zeros(n - 1, offsets.len());
        for &(c, d, w) in directed {
            let (vc, vd) = (cut.xref[c as usize] as usize, cut.xref[d as usize] as usize);
            let Some(r) = var(vc) else { continue };
            a.push(r, r, w);
            if let Some(s) = var(vd) {
                a.push(r, s, -w);
            }
            for (k, o) in offsets.iter().enumerate() {
                b[(r, k)] += w * (o[d as usize] - o[c as usize]);
            }
        }
        (a, b)
    };
    let out = |b: Mat<f64>| {
        (0..offsets.len())
            .map(|k| (0..n).map(|v| var(v).map_or(0.0, |r| b[(r, k)])).collect())
            .collect::<Vec<Vec<f64>>>()
    };
    if symmetric {
        let (a, mut b) = assemble(true);
        if let Ok(c) = Cholesky::new(a.build(n - 1)?.as_ref()) {
            c.solve_in_place(b.as_mut());
            return Ok(out(b));
        }
    }
    let (a, mut b) = assemble(false);
    SparseLu::new(&a.build(n - 1)?)?.solve_in_place(b.as_mut());
    Ok(out(b))
}

/// The flat-torus map of the closed genus-1 component `p`: the cut, one UV per cut vertex and
/// the report (orbifold `"torus"`, no cones, one seam per branch with its translation).
pub fn flat_torus(p: &Prepared, opts: &OrbifoldOptions) -> Result<(Cut, Vec<V2>, OrbifoldReport)> {
    let n = p.mesh.num_vertices();
    let cut = cut_to_disk(&p.mesh, &p.topo)?;
    let cm = Mesh::from_triangles(cut.positions(&p.mesh), cut.triangles.clone())?;
    let ct = Topology::new(&cm);
    let pr = pairing(&cut, &ct)?;
    let (off, coef) = offsets(&cut, &pr)?;
    let pin = p.mesh.triangles[0][0] as usize;
    let cot: Vec<(u32, u32, f64)> = {
        let mut e = Vec::with_capacity(6 * cut.triangles.len());
        for (t, tri) in cut.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let w = 0.5 * p.cot.w[t][k];
                e.push((a, b, w));
                e.push((b, a, w));
            }
        }
        e
    };
    // The period matrix S from the two unit responses (cotangent weights).
    let unit: Vec<Vec<f64>> = (0..2)
        .map(|i| off.iter().map(|o| o[i] as f64).collect())
        .collect();
    let resp = solve(&cut, n, pin, &cot, &unit, true)?;
    let mut s = [[0.0f64; 2]; 2];
    for &(c, d, w) in &cot {
        let val = |i: usize, x: u32| resp[i][cut.xref[x as usize] as usize] + unit[i][x as usize];
        let (di, dj) = (val(0, d) - val(0, c), val(1, d) - val(1, c));
        // Each edge appears in both directions: ½ Σ over directed pairs.
        s[0][0] += 0.5 * w * di * di;
        s[0][1] += 0.5 * w * di * dj;
        s[1][1] += 0.5 * w * dj * dj;
    }
    let det = s[0][0] * s[1][1] - s[0][1] * s[0][1];
    if !(det > 0.0 && s[1][1] > 0.0) {
        return Err(Error::Solver(format!(
            "flat torus: the period matrix is not positive definite ({s:?})"
        )));
    }
    let t1 = [1.0, 0.0];
    let t2 = [-s[0][1] / s[1][1], det.sqrt() / s[1][1]];
    let coords: Vec<Vec<f64>> = (0..2)
        .map(|a| {
            off.iter()
                .map(|o| o[0] as f64 * t1[a] + o[1] as f64 * t2[a])
                .collect()
        })
        .collect();
    // Symmetric weights only: with `w_ij ≠ w_ji` the `n` vertex equations are independent, so
    // a closed one-form harmonic at every vertex has one period pair per coordinate, not two,
    // and no flat torus map exists. Mean-value weights are symmetrised, `(w_ij + w_ji) / 2`:
    // still positive, so the map embeds (Gortler et al. 2006).
    let cotan = opts.weights == TutteWeights::Cotan;
    let directed: Vec<(u32, u32, f64)> = if cotan {
        cot
    } else {
        crate::geometry::mean_value_weights(&cm)
            .into_iter()
            .flat_map(|(i, j, w)| [(i, j, 0.5 * w), (j, i, 0.5 * w)])
            .collect()
    };
    let y = solve(&cut, n, pin, &directed, &coords, true)?;
    let uv: Vec<V2> = (0..cut.xref.len())
        .map(|c| {
            let v = cut.xref[c] as usize;
            [y[0][v] + coords[0][c], y[1][v] + coords[1][c]]
        })
        .collect();
    if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return Err(Error::Solver("flat torus system is singular".into()));
    }
    // The report: flips, each branch's translation and vertices, the seam mismatch.
    let sub = |a: V2, b: V2| [a[0] - b[0], a[1] - b[1]];
    let flipped = crate::distortion::non_positive_triangles(&cut.triangles, &uv);
    let tau = |b: usize| {
        let [n1, n2] = coef[b];
        [
            n1 as f64 * t1[0] + n2 as f64 * t2[0],
            n1 as f64 * t1[1] + n2 as f64 * t2[1],
        ]
    };
    let m = pr.lp.len();
    let mut mismatch: f64 = 0.0;
    let mut seams: Vec<OrbifoldSeam> = Vec::new();
    for k in 0..m {
        if pr.sign[k] != 1 {
            continue;
        }
        let (b, j) = (pr.branch[k], pr.twin[k]);
        let t = tau(b);
        for (c, d) in [
            (pr.lp[k], pr.lp[(j + 1) % m]),
            (pr.lp[(k + 1) % m], pr.lp[j]),
        ] {
            let e = sub(
                uv[d as usize],
                [uv[c as usize][0] + t[0], uv[c as usize][1] + t[1]],
            );
            mismatch = mismatch.max(e[0].hypot(e[1]));
        }
        let input = |i: usize| cut.xref[pr.lp[i % m] as usize];
        match seams.get_mut(b) {
            Some(sm) => {
                sm.edges += 1;
                sm.to = input(k + 1);
                sm.path.push(input(k + 1));
            }
            None => seams.push(OrbifoldSeam {
                from: input(k),
                to: input(k + 1),
                edges: 1,
                rotation: 0.0,
                center: [0.0, 0.0],
                translation: t,
                path: vec![input(k), input(k + 1)],
            }),
        }
    }
    let (lo, hi) = uv
        .iter()
        .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(l, h), x| {
            (
                [l[0].min(x[0]), l[1].min(x[1])],
                [h[0].max(x[0]), h[1].max(x[1])],
            )
        });
    let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let report = OrbifoldReport {
        orbifold: "torus".into(),
        weights: if cotan {
            "cotan"
        } else {
            "mean-value (symmetrised)"
        }
        .into(),
        cones: Vec::new(),
        seams,
        flipped,
        seam_mismatch: if diag > 0.0 {
            mismatch / diag
        } else {
            mismatch
        },
        lattice: Some([t1, t2]),
    };
    Ok((cut, uv, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A torus of revolution, radii `big` and `small`, `nu × nv` quads split in two.
    fn torus(big: f64, small: f64, nu: usize, nv: usize) -> Mesh {
        let tau = std::f64::consts::TAU;
        let mut pos = Vec::with_capacity(nu * nv);
        for i in 0..nu {
            for j in 0..nv {
                let (u, v) = (tau * i as f64 / nu as f64, tau * j as f64 / nv as f64);
                let r = big + small * v.cos();
                pos.push([r * u.cos(), r * u.sin(), small * v.sin()]);
            }
        }
        let id = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
        let mut tris = Vec::new();
        for i in 0..nu {
            for j in 0..nv {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        Mesh::from_triangles(pos, tris).unwrap()
    }

    /// The conformal structure of a torus of revolution is the rectangle of sides `2π` and
    /// `2π r / √(R² − r²)` (the meridian's length element `r dv / (R + r cos v)` integrated): the
    /// lattice from the cotangent period matrix has that aspect to discretisation error, and
    /// both weights give a flip-free seamless map.
    #[test]
    fn a_torus_of_revolution_gets_its_conformal_rectangle() {
        let (big, small) = (3.0, 1.0);
        let p = Prepared::new(torus(big, small, 120, 48));
        let want = small / (big * big - small * small).sqrt();
        for weights in [TutteWeights::Cotan, TutteWeights::MeanValue] {
            let opts = OrbifoldOptions {
                weights,
                ..Default::default()
            };
            let (cut, uv, r) = flat_torus(&p, &opts).unwrap();
            let [t1, t2] = r.lattice.unwrap();
            assert_eq!(t1, [1.0, 0.0]);
            assert!(t2[0].abs() < 1e-6, "{t2:?}");
            let aspect = t2[1].min(1.0 / t2[1]);
            assert!(
                (aspect / want - 1.0).abs() < 0.01,
                "aspect {aspect} against {want}"
            );
            assert_eq!(r.flipped, 0, "{weights:?}");
            assert!(r.seam_mismatch < 1e-12);
            assert_eq!(uv.len(), cut.xref.len());
            assert!(r.cones.is_empty() && r.seams.len() >= 2);
        }
    }

    #[test]
    fn relations_have_a_rank_2_lattice() {
        // A theta graph's one relation τ_a − τ_b + τ_c = 0, and none for a bouquet.
        let b = null_basis(&[vec![1, -1, 1]], 3).unwrap();
        for x in &b {
            assert_eq!(x[0] - x[1] + x[2], 0);
        }
        assert_ne!(b[0], b[1]);
        assert_eq!(null_basis(&[], 2).unwrap(), [vec![1, 0], vec![0, 1]]);
        assert!(null_basis(&[], 3).is_err());
    }
}
