//! Orbifold Tutte embeddings (Aigerman and Lipman 2015): a closed genus-0 surface mapped
//! seamlessly onto a Euclidean orbifold, the sphere with three or four cones whose angles tile
//! the plane ([`Orbifold`]); with positive (mean-value) weights the map is bijective onto it.
//!
//! A closed genus-1 surface gets the toric case instead ([`super::flat_torus`]).
//!
//! Imports `super::{Prepared, spec, options, flat_torus}`, `mesh` (the cut, edge paths, topology),
//! `geometry` (mean-value weights), `distortion` (the seam check, the flip count), `solve` and
//! `error`; never `gpu`, `atlas` or the CLI.
//!
//! The cut: shortest edge paths `c1 → c2 → … → ck` through the cones, each avoiding the earlier
//! ones and the other cones, so the cut mesh is a disk whose boundary runs from `c1` along one
//! side of the path to `ck` and back along the other. Walking that boundary from `c1` in the
//! triangles' orientation (loop positions `0..m`), the copies at positions `i` and `m − i` are
//! twins `x` (first side) and `x′`. With `R(θ)` the rotation by `θ` and `α_i` the cone angles:
//! - first segment: `x′ − c1 = R(α1) (x − c1)`;
//! - last segment: `x′ − ck = R(−αk) (x − ck)`;
//! - middle segment of `2222`: `x′ = x + (c2′ − c2)` (two half-turns compose to a translation).
//!
//! The cones are fixed: `c1 = (0, 0)` and `ck = (1, 0)`, which fixes every translation,
//! rotation and scale; `c2` of three cones follows from both transitions meeting there,
//! `(R(α1) − R(−α3)) c2 = (I − R(−α3)) c3 − (I − R(α1)) c1`; `2222` also fixes `c2 = (0, −1)`,
//! so `c3 = c2 + c4 − c1`. Unknowns: every vertex but the second copies and the cones, with
//! `x′ = R x + t` substituted. Equations: the Tutte row `Σ_j w_ij (u_i − u_j) = 0` of every cut
//! vertex, a second copy's row turned back by `Rᵀ` and added to its twin's (`Pᵀ L P y = Pᵀ b`):
//! the row of a cut vertex sums its neighbours over both sides. Symmetric for cotangent weights
//! (Cholesky); mean-value weights (Floater 2003) are not symmetric (LU) but positive on any
//! mesh, which makes the map a bijection onto the orbifold (Aigerman and Lipman 2015, Thm. 1).

use faer::Mat;

use super::Prepared;
use super::options::{ConePlacement, Orbifold, OrbifoldOptions, TutteWeights, UnwrapOptions};
use super::spec::{
    Ctx, MethodOutput, MethodSpec, Needs, OrbifoldCone, OrbifoldReport, OrbifoldSeam,
    ReportedEnergy,
};
use crate::error::{Error, Result};
use crate::mesh::cut::{Cut, cut_along, edge_distances, shortest_path};
use crate::mesh::topology::NONE;
use crate::mesh::{Mesh, Topology};
use crate::solve::{Cholesky, SparseLu, Triplets};

type V2 = [f64; 2];

fn rot(a: f64, x: V2) -> V2 {
    let (s, c) = a.sin_cos();
    [c * x[0] - s * x[1], s * x[0] + c * x[1]]
}
fn sub(a: V2, b: V2) -> V2 {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: V2, b: V2) -> V2 {
    [a[0] + b[0], a[1] + b[1]]
}

/// A transition `x′ = center + R(rotation) (x − center) + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    pub rotation: f64,
    pub center: V2,
    pub translation: V2,
}

impl Transition {
    pub fn apply(&self, x: V2) -> V2 {
        add(
            add(self.center, rot(self.rotation, sub(x, self.center))),
            self.translation,
        )
    }
}

/// The orbifold's fixed cone positions in path order, the second copies of the cones the cut
/// splits (all but the first and last, in order), and each segment's transition.
pub fn cone_layout(kind: Orbifold) -> (Vec<V2>, Vec<V2>, Vec<Transition>) {
    let a = kind.angles();
    let k = a.len();
    let about = |rotation: f64, center: V2| Transition {
        rotation,
        center,
        translation: [0.0, 0.0],
    };
    let mut p = vec![[0.0, 0.0]; k];
    p[k - 1] = [1.0, 0.0];
    let mut t = Vec::with_capacity(k - 1);
    if k == 3 {
        // (R1 − R3) c2 = (I − R3) c3 − (I − R1) c1, a 2×2 solve (R1 ≠ R3: α1 + α3 < 2π).
        let (r1, r3) = (a[0], -a[2]);
        let rhs = sub(sub(p[2], rot(r3, p[2])), sub(p[0], rot(r1, p[0])));
        let col = |x: V2| sub(rot(r1, x), rot(r3, x));
        let (c0, c1) = (col([1.0, 0.0]), col([0.0, 1.0]));
        let det = c0[0] * c1[1] - c1[0] * c0[1];
        p[1] = [
            (rhs[0] * c1[1] - c1[0] * rhs[1]) / det,
            (c0[0] * rhs[1] - rhs[0] * c0[1]) / det,
        ];
        t.push(about(r1, p[0]));
        t.push(about(r3, p[2]));
    } else {
        p[1] = [0.0, -1.0];
        p[2] = add(p[1], sub(p[3], p[0]));
        let first = about(a[0], p[0]);
        let c2 = first.apply(p[1]);
        t.push(first);
        t.push(Transition {
            rotation: 0.0,
            center: [0.0, 0.0],
            translation: sub(c2, p[1]),
        });
        t.push(about(-a[3], p[3]));
    }
    let second = (1..k - 1).map(|s| t[s - 1].apply(p[s])).collect();
    (p, second, t)
}

/// An orbifold map: the cut mesh and one UV per cut vertex.
#[derive(Debug, Clone)]
pub struct OrbifoldMap {
    pub cut: Cut,
    pub uv: Vec<V2>,
    pub report: OrbifoldReport,
}

/// Per half-edge: whether it is a diagonal inside one of the mesh's polygons (both its sides
/// in the same input face), which a cut must not follow.
pub(crate) fn polygon_diagonals(p: &Prepared) -> Vec<bool> {
    let face = |h: usize| p.mesh.tri_face.get(h / 3).copied();
    (0..p.topo.twin.len())
        .map(|h| {
            let g = p.topo.twin[h];
            g != NONE && face(h).is_some() && face(h) == face(g as usize)
        })
        .collect()
}

fn argmax(v: &[f64], ok: impl Fn(usize) -> bool) -> Option<usize> {
    (0..v.len())
        .filter(|&i| ok(i) && v[i].is_finite())
        .max_by(|&a, &b| v[a].total_cmp(&v[b]).then(b.cmp(&a)))
}

/// Cones for `kind` where none are given, in path order. Far: farthest-point sampling along
/// edges. Curvature: the largest angle defects, at least a quarter of the largest distance
/// apart (halved until enough are found). The path order puts the largest defects on the
/// smallest cone angles, and among equal angles takes the shortest path through the cones.
fn place_cones(p: &Prepared, kind: Orbifold, placement: ConePlacement) -> Result<Vec<u32>> {
    let pos = &p.mesh.positions;
    let angles = kind.angles();
    let k = angles.len();
    let used: Vec<bool> = {
        let mut u = vec![false; pos.len()];
        p.mesh.triangles.iter().flatten().for_each(|&v| u[v as usize] = true);
        u
    };
    let start = p.mesh.triangles[0][0];
    let d0 = edge_distances(pos, &p.topo, &[start]);
    let first_far = argmax(&d0, |i| used[i]).unwrap_or(0) as u32;
    let defect = crate::geometry::angle_defects(&p.mesh);
    let mut chosen: Vec<u32> = Vec::with_capacity(k);
    match placement {
        ConePlacement::Far => {
            chosen.push(first_far);
            while chosen.len() < k {
                let d = edge_distances(pos, &p.topo, &chosen);
                let next = argmax(&d, |i| used[i] && d[i] > 0.0);
                chosen.push(next.ok_or_else(|| too_few(k))? as u32);
            }
        }
        ConePlacement::Curvature => {
            let top = argmax(&defect, |i| used[i]).ok_or_else(|| too_few(k))?;
            chosen.push(top as u32);
            let reach = edge_distances(pos, &p.topo, &[top as u32]);
            let mut r = 0.25 * reach.iter().copied().filter(|d| d.is_finite()).fold(0.0, f64::max);
            while chosen.len() < k {
                let d = edge_distances(pos, &p.topo, &chosen);
                match argmax(&defect, |i| used[i] && d[i] >= r && d[i] > 0.0) {
                    Some(v) => chosen.push(v as u32),
                    None if r > 0.0 => r *= 0.5,
                    None => return Err(too_few(k)),
                }
            }
        }
    }
    let dist: Vec<Vec<f64>> = chosen
        .iter()
        .map(|&c| edge_distances(pos, &p.topo, &[c]))
        .collect();
    // Every order of the cones; the best by (defect on angle, path length).
    let mut best: Option<(f64, f64, Vec<usize>)> = None;
    let mut order: Vec<usize> = (0..k).collect();
    permute(&mut order, 0, &mut |o| {
        let fit: f64 = o
            .iter()
            .zip(angles)
            .map(|(&c, &a)| -defect[chosen[c] as usize] * a)
            .sum();
        let fit = if placement == ConePlacement::Curvature { fit } else { 0.0 };
        let len: f64 = o.windows(2).map(|w| dist[w[0]][chosen[w[1]] as usize]).sum();
        let better = match &best {
            None => true,
            Some((f, l, _)) => fit < f - 1e-12 || (fit <= f + 1e-12 && len < *l),
        };
        if better {
            best = Some((fit, len, o.to_vec()));
        }
    });
    let o = best.map(|b| b.2).unwrap_or_default();
    Ok(o.iter().map(|&i| chosen[i]).collect())
}

fn permute(v: &mut Vec<usize>, i: usize, f: &mut impl FnMut(&[usize])) {
    if i == v.len() {
        f(v);
        return;
    }
    for j in i..v.len() {
        v.swap(i, j);
        permute(v, i + 1, f);
        v.swap(i, j);
    }
}

fn too_few(k: usize) -> Error {
    Error::Invalid(format!(
        "orbifold: the mesh has fewer than {k} vertices far enough apart for the cones"
    ))
}

/// How a cut vertex's UV follows from the unknowns: `u = R(θ) y_var + t` (`var = NONE`: `u = t`).
#[derive(Debug, Clone, Copy)]
struct Affine {
    var: u32,
    theta: f64,
    t: V2,
}

/// The orbifold Tutte embedding of the closed genus-0 component `p` (module docs).
pub fn orbifold(p: &Prepared, opts: &OrbifoldOptions) -> Result<OrbifoldMap> {
    let n = p.mesh.num_vertices();
    let comps = &p.topo.components;
    let closed = comps.len() == 1 && p.topo.boundary_loops.is_empty();
    if closed && comps[0].genus == 1.0 {
        let (cut, uv, report) = super::flat_torus::flat_torus(p, opts)?;
        return Ok(OrbifoldMap { cut, uv, report });
    }
    if !closed || comps[0].genus != 0.0 {
        return Err(Error::Invalid(format!(
            "orbifold maps one closed surface of genus 0 or 1: this one has {} components, {} boundary loops, genus {}",
            comps.len(),
            p.topo.boundary_loops.len(),
            comps.first().map_or(0.0, |c| c.genus)
        )));
    }
    if !matches!(opts.weights, TutteWeights::MeanValue | TutteWeights::Cotan) {
        return Err(Error::Invalid(
            "orbifold weights are mean-value or cotan".into(),
        ));
    }
    let angles = opts.kind.angles();
    let k = angles.len();
    let cones = if opts.cones.is_empty() {
        place_cones(p, opts.kind, opts.placement)?
    } else {
        check_cones(p, &opts.cones, opts.kind)?;
        opts.cones.clone()
    };
    // The cut path through the cones, segment by segment.
    let mut blocked = vec![false; n];
    for &c in &cones {
        blocked[c as usize] = true;
    }
    // Polygon diagonals stay uncut: an output with one UV per polygon corner could not hold
    // a seam inside a polygon.
    let closed = polygon_diagonals(p);
    let mut path = vec![cones[0]];
    let mut at = vec![0usize];
    for s in 0..k - 1 {
        let seg = shortest_path(&p.mesh.positions, &p.topo, cones[s], cones[s + 1], &blocked, &closed)
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "orbifold: no edge path joins cone {} to cone {} without crossing the cut so far",
                    cones[s],
                    cones[s + 1]
                ))
            })?;
        for &v in &seg[1..] {
            blocked[v as usize] = true;
            path.push(v);
        }
        at.push(path.len() - 1);
    }
    let edges: Vec<[u32; 2]> = path.windows(2).map(|w| [w[0], w[1]]).collect();
    let cut = cut_along(&p.topo, &edges);
    let cm = Mesh::from_triangles(cut.positions(&p.mesh), cut.triangles.clone())?;
    let ct = Topology::new(&cm);
    let m = 2 * edges.len();
    let lp = ct
        .boundary_loops
        .iter()
        .find(|l| l.contains(&cones[0]))
        .filter(|l| ct.boundary_loops.len() == 1 && l.len() == m)
        .ok_or_else(|| Error::Invalid("orbifold: the cut along the cone path is not a disk".into()))?;
    let r0 = lp.iter().position(|&v| v == cones[0]).unwrap_or(0);
    let lp: Vec<u32> = (0..m).map(|i| lp[(r0 + i) % m]).collect();
    for i in 0..=m / 2 {
        let (a, b) = (lp[i], lp[(m - i) % m]);
        if cut.xref[a as usize] != path[i] || cut.xref[b as usize] != path[i] {
            return Err(Error::Invalid(
                "orbifold: the cut's boundary does not run along the cone path".into(),
            ));
        }
    }
    let (fixed, second, trans) = cone_layout(opts.kind);
    let nc = cut.xref.len();
    let mut aff = vec![
        Affine {
            var: 0,
            theta: 0.0,
            t: [0.0, 0.0]
        };
        nc
    ];
    let mut twin_of = vec![(NONE, 0usize); nc];
    let mut constant = vec![false; nc];
    for s in 0..k {
        let c = lp[at[s]] as usize;
        constant[c] = true;
        aff[c].t = fixed[s];
        if s > 0 && s + 1 < k {
            let c2 = lp[m - at[s]] as usize;
            constant[c2] = true;
            aff[c2].t = second[s - 1];
        }
    }
    for i in 1..m / 2 {
        let s = (0..k - 1).find(|&s| at[s] < i && i < at[s + 1]);
        if let Some(s) = s {
            twin_of[lp[m - i] as usize] = (lp[i], s);
        }
    }
    let mut nvar = 0u32;
    for c in 0..nc {
        if !constant[c] && twin_of[c].0 == NONE {
            aff[c].var = nvar;
            nvar += 1;
        } else if constant[c] {
            aff[c].var = NONE;
        }
    }
    for c in 0..nc {
        let (a, s) = twin_of[c];
        if a != NONE {
            let tr = trans[s];
            // T(x) = R x + (center − R center + translation).
            aff[c] = Affine {
                var: aff[a as usize].var,
                theta: tr.rotation,
                t: add(sub(tr.center, rot(tr.rotation, tr.center)), tr.translation),
            };
        }
    }
    let symmetric = opts.weights == TutteWeights::Cotan;
    let directed: Vec<(u32, u32, f64)> = if symmetric {
        let mut e = Vec::with_capacity(6 * cut.triangles.len());
        for (t, tri) in cut.triangles.iter().enumerate() {
            for kk in 0..3 {
                let (a, b) = (tri[(kk + 1) % 3], tri[(kk + 2) % 3]);
                let w = 0.5 * p.cot.w[t][kk];
                e.push((a, b, w));
                e.push((b, a, w));
            }
        }
        e
    } else {
        crate::geometry::mean_value_weights(&cm)
    };
    let y = solve(&aff, &directed, nvar as usize, symmetric)?;
    let uv: Vec<V2> = aff
        .iter()
        .map(|a| {
            if a.var == NONE {
                a.t
            } else {
                let v = a.var as usize;
                add(rot(a.theta, [y[2 * v], y[2 * v + 1]]), a.t)
            }
        })
        .collect();
    if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return Err(Error::Solver(
            "orbifold system is singular (non-finite solution)".into(),
        ));
    }
    let flipped = crate::distortion::non_positive_triangles(&cut.triangles, &uv);
    let (lo, hi) = uv.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(l, h), x| ([l[0].min(x[0]), l[1].min(x[1])], [h[0].max(x[0]), h[1].max(x[1])]),
    );
    let diag = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    let mut mismatch: f64 = 0.0;
    for i in 1..m / 2 {
        if let Some(s) = (0..k - 1).find(|&s| at[s] <= i && i <= at[s + 1]) {
            let d = sub(uv[lp[m - i] as usize], trans[s].apply(uv[lp[i] as usize]));
            mismatch = mismatch.max(d[0].hypot(d[1]));
        }
    }
    let report = OrbifoldReport {
        orbifold: opts.kind.name().to_string(),
        weights: if symmetric { "cotan" } else { "mean-value" }.to_string(),
        cones: (0..k)
            .map(|s| {
                let mut cu = vec![uv[lp[at[s]] as usize]];
                if s > 0 && s + 1 < k {
                    cu.push(uv[lp[m - at[s]] as usize]);
                }
                OrbifoldCone {
                    vertex: cones[s],
                    angle: angles[s],
                    uv: cu,
                }
            })
            .collect(),
        seams: (0..k - 1)
            .map(|s| OrbifoldSeam {
                from: cones[s],
                to: cones[s + 1],
                edges: at[s + 1] - at[s],
                rotation: trans[s].rotation,
                center: trans[s].center,
                translation: trans[s].translation,
                path: path[at[s]..=at[s + 1]].to_vec(),
            })
            .collect(),
        flipped,
        seam_mismatch: if diag > 0.0 { mismatch / diag } else { mismatch },
        lattice: None,
    };
    Ok(OrbifoldMap { cut, uv, report })
}

/// Given cones: as many as the orbifold has, distinct, and vertices of the mesh's triangles.
fn check_cones(p: &Prepared, cones: &[u32], kind: Orbifold) -> Result<()> {
    let k = kind.angles().len();
    if cones.len() != k {
        return Err(Error::Invalid(format!(
            "orbifold {} has {k} cones: {} given",
            kind.name(),
            cones.len()
        )));
    }
    let mut used = vec![false; p.mesh.num_vertices()];
    p.mesh.triangles.iter().flatten().for_each(|&v| used[v as usize] = true);
    for (i, &c) in cones.iter().enumerate() {
        if !used.get(c as usize).copied().unwrap_or(false) {
            return Err(Error::Invalid(format!(
                "orbifold cone {c} is not a vertex of the mesh's faces ({} vertices)",
                p.mesh.num_vertices()
            )));
        }
        if cones[..i].contains(&c) {
            return Err(Error::Invalid(format!("orbifold cone {c} is given twice")));
        }
    }
    Ok(())
}

/// Assembles and solves `Pᵀ L P y = Pᵀ b` over the `nvar` unknowns (two coordinates each):
/// per directed weight `w_ij` with `u_i = R_i y_r + t_i`, `u_j = R_j y_s + t_j`, the row
/// `R_iᵀ w_ij (u_i − u_j)` adds `w I` at `(r, r)`, `−w R(θ_j − θ_i)` at `(r, s)` and
/// `w R(−θ_i)(t_j − t_i)` to the right-hand side.
fn solve(aff: &[Affine], directed: &[(u32, u32, f64)], nvar: usize, symmetric: bool) -> Result<Vec<f64>> {
    let assemble = |lower: bool| {
        let mut a = Triplets::new(lower);
        let mut b = Mat::<f64>::zeros(2 * nvar, 1);
        for &(i, j, w) in directed {
            let (ai, aj) = (aff[i as usize], aff[j as usize]);
            if ai.var == NONE {
                continue;
            }
            let r = 2 * ai.var as usize;
            a.push(r, r, w);
            a.push(r + 1, r + 1, w);
            let rhs = rot(-ai.theta, sub(aj.t, ai.t));
            if aj.var != NONE {
                let s = 2 * aj.var as usize;
                let (sn, cs) = (aj.theta - ai.theta).sin_cos();
                a.push(r, s, -w * cs);
                a.push(r, s + 1, w * sn);
                a.push(r + 1, s, -w * sn);
                a.push(r + 1, s + 1, -w * cs);
            }
            b[(r, 0)] += w * rhs[0];
            b[(r + 1, 0)] += w * rhs[1];
        }
        (a, b)
    };
    if nvar == 0 {
        return Ok(Vec::new());
    }
    if symmetric {
        let (a, mut b) = assemble(true);
        let m = a.build(2 * nvar)?;
        if let Ok(c) = Cholesky::new(m.as_ref()) {
            c.solve_in_place(b.as_mut());
            return Ok((0..2 * nvar).map(|i| b[(i, 0)]).collect());
        }
    }
    let (a, mut b) = assemble(false);
    SparseLu::new(&a.build(2 * nvar)?)?.solve_in_place(b.as_mut());
    Ok((0..2 * nvar).map(|i| b[(i, 0)]).collect())
}

/// The orbifold Tutte embedding as a method.
pub struct OrbifoldMethod;
pub static ORBIFOLD: OrbifoldMethod = OrbifoldMethod;

impl MethodSpec for OrbifoldMethod {
    fn name(&self) -> &'static str {
        "orbifold"
    }
    fn help(&self) -> &'static str {
        "Seamless orbifold Tutte embedding of a closed genus-0 mesh (Aigerman and Lipman 2015): cut through 3 or 4 cones, bijective with mean-value weights; CPU"
    }
    fn label(&self) -> &'static str {
        "orbifold Tutte"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs {
            cpu_only: true,
            closed: true,
            ..Needs::default()
        }
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        ctx.setup_done();
        let m = orbifold(p, &ctx.opts.orbifold)?;
        ctx.solve_done();
        Ok(MethodOutput {
            uv: m.uv,
            cut: Some(m.cut),
            orbifold: Some(m.report),
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Interior angle of the polygon `q` at corner `i` (counter-clockwise polygon).
    fn corner_angle(q: &[V2], i: usize) -> f64 {
        let n = q.len();
        let (a, o, b) = (q[(i + n - 1) % n], q[i], q[(i + 1) % n]);
        let (u, v) = (sub(b, o), sub(a, o));
        (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
    }

    /// The fixed cones make the fundamental polygon `c1, c2, …, ck, …, c2′` counter-clockwise
    /// with the cone angles at `c1` and `ck` and the split cones' two corners summing to theirs,
    /// and every transition maps its segment's first end onto its second side's.
    #[test]
    fn cone_layout_is_the_orbifold_polygon() {
        for kind in Orbifold::ALL {
            let a = kind.angles();
            let k = a.len();
            assert!((a.iter().sum::<f64>() - 2.0 * PI * (k as f64 - 2.0)).abs() < 1e-12);
            let (p, second, t) = cone_layout(kind);
            let mut poly: Vec<V2> = p.clone();
            poly.extend(second.iter().rev());
            let area: f64 = (0..poly.len())
                .map(|i| {
                    let (x, y) = (poly[i], poly[(i + 1) % poly.len()]);
                    x[0] * y[1] - x[1] * y[0]
                })
                .sum();
            assert!(area > 0.0, "{kind:?} clockwise");
            let at = |i: usize| corner_angle(&poly, i).rem_euclid(2.0 * PI);
            assert!((at(0) - a[0]).abs() < 1e-12, "{kind:?} c1 {}", at(0));
            assert!((at(k - 1) - a[k - 1]).abs() < 1e-12, "{kind:?} ck");
            for s in 1..k - 1 {
                let twin = poly.len() - s;
                assert!((at(s) + at(twin) - a[s]).abs() < 1e-12, "{kind:?} cone {s}");
            }
            // Each segment's transition takes its start (first side) to its start's copy and
            // its end to its end's copy.
            let copy = |s: usize| if s == 0 || s == k - 1 { p[s] } else { second[s - 1] };
            for s in 0..k - 1 {
                for (x, y) in [(p[s], copy(s)), (p[s + 1], copy(s + 1))] {
                    let d = sub(t[s].apply(x), y);
                    assert!(d[0].hypot(d[1]) < 1e-12, "{kind:?} segment {s}");
                }
            }
        }
        let (p, _, _) = cone_layout(Orbifold::O442);
        assert!((p[1][0] - 0.5).abs() < 1e-15 && (p[1][1] + 0.5).abs() < 1e-15);
    }

    /// A polygon (triangle or square, counter-clockwise, in the plane z = 0) triangulated as a
    /// grid of `n` steps a side, and a second copy reversed behind it sharing its boundary:
    /// a closed genus-0 surface, flat but for its corners, whose cone angles are twice the
    /// polygon's. Returns the mesh and the corner vertices.
    fn doubled(corners: &[V2], n: usize) -> (Mesh, Vec<u32>) {
        let key = |x: V2| ((x[0] * 1e9).round() as i64, (x[1] * 1e9).round() as i64);
        let mut keys: Vec<(i64, i64)> = Vec::new();
        let mut pts: Vec<V2> = Vec::new();
        let mut front: Vec<[u32; 3]> = Vec::new();
        let mut id = |x: V2| {
            let k = key(x);
            match keys.iter().position(|&q| q == k) {
                Some(i) => i as u32,
                None => {
                    keys.push(k);
                    pts.push(x);
                    (pts.len() - 1) as u32
                }
            }
        };
        // The polygon as a fan of triangles from corner 0, each a barycentric grid.
        for f in 1..corners.len() - 1 {
            let (a, b, c) = (corners[0], corners[f], corners[f + 1]);
            let pt = |i: usize, j: usize| {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                [
                    a[0] + s * (b[0] - a[0]) + t * (c[0] - a[0]),
                    a[1] + s * (b[1] - a[1]) + t * (c[1] - a[1]),
                ]
            };
            for i in 0..n {
                for j in 0..n - i {
                    front.push([id(pt(i, j)), id(pt(i + 1, j)), id(pt(i, j + 1))]);
                    if i + j + 1 < n {
                        front.push([id(pt(i + 1, j)), id(pt(i + 1, j + 1)), id(pt(i, j + 1))]);
                    }
                }
            }
        }
        let on_boundary = |x: V2| {
            (0..corners.len()).any(|e| {
                let (a, b) = (corners[e], corners[(e + 1) % corners.len()]);
                let (d, q) = (sub(b, a), sub(x, a));
                let cross = d[0] * q[1] - d[1] * q[0];
                let t = (d[0] * q[0] + d[1] * q[1]) / (d[0] * d[0] + d[1] * d[1]);
                cross.abs() < 1e-9 && (-1e-9..=1.0 + 1e-9).contains(&t)
            })
        };
        let cones: Vec<u32> = corners.iter().map(|&c| id(c)).collect();
        let nf = pts.len();
        let mut pos: Vec<[f64; 3]> = pts.iter().map(|x| [x[0], x[1], 0.0]).collect();
        let back: Vec<u32> = (0..nf)
            .map(|v| {
                if on_boundary(pts[v]) {
                    v as u32
                } else {
                    pos.push([pts[v][0], pts[v][1], 0.0]);
                    (pos.len() - 1) as u32
                }
            })
            .collect();
        let mut rear: Vec<[u32; 3]> = front
            .iter()
            .map(|t| [back[t[0] as usize], back[t[2] as usize], back[t[1] as usize]])
            .collect();
        // A front edge between two boundary vertices that is not a boundary edge (at the
        // corners) would be shared by four faces: flip it on the back, where its quad is flat.
        let mut uses = std::collections::HashMap::new();
        for t in &front {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
        for (&(a, b), &c) in &uses {
            if c != 2 || back[a as usize] != a || back[b as usize] != b {
                continue;
            }
            let has = |t: &[u32; 3], x: u32, y: u32| (0..3).any(|e| t[e] == x && t[(e + 1) % 3] == y);
            let i = rear.iter().position(|t| has(t, a, b)).unwrap();
            let j = rear.iter().position(|t| has(t, b, a)).unwrap();
            let c = *rear[i].iter().find(|&&v| v != a && v != b).unwrap();
            let x = *rear[j].iter().find(|&&v| v != a && v != b).unwrap();
            rear[i] = [c, a, x];
            rear[j] = [c, x, b];
        }
        let mut tris = front;
        tris.extend(rear);
        (Mesh::from_triangles(pos, tris).unwrap(), cones)
    }

    /// On a doubled polygon whose corners are the orbifold's cones (a right isosceles
    /// triangle for 442, an equilateral one for 333, a 30-60-90 one for 632, a square for
    /// 2222), the flat map is harmonic for both weights, so the orbifold map is an isometry:
    /// every edge keeps its 3D length.
    #[test]
    fn doubled_polygons_map_isometrically() {
        let h = 3f64.sqrt();
        let cases: [(Orbifold, Vec<V2>); 4] = [
            (Orbifold::O442, vec![[0.0, 0.0], [0.5, -0.5], [1.0, 0.0]]),
            (Orbifold::O333, vec![[0.0, 0.0], [0.5, -h / 2.0], [1.0, 0.0]]),
            (Orbifold::O632, vec![[0.0, 0.0], [0.0, -1.0 / h], [1.0, 0.0]]),
            (Orbifold::O2222, vec![[0.0, 0.0], [0.0, -1.0], [1.0, -1.0], [1.0, 0.0]]),
        ];
        for (kind, corners) in cases {
            let (mesh, cones) = doubled(&corners, 8);
            let p = Prepared::new(mesh);
            assert_eq!(p.topo.components[0].euler, 2, "{kind:?}");
            for weights in [TutteWeights::MeanValue, TutteWeights::Cotan] {
                let opts = OrbifoldOptions {
                    kind,
                    cones: cones.clone(),
                    weights,
                    ..Default::default()
                };
                let m = orbifold(&p, &opts).unwrap();
                assert_eq!(m.report.flipped, 0, "{kind:?} {weights:?}");
                assert!(m.report.seam_mismatch < 1e-13);
                let mut worst: f64 = 0.0;
                for tri in &m.cut.triangles {
                    for e in 0..3 {
                        let (a, b) = (tri[e] as usize, tri[(e + 1) % 3] as usize);
                        let (pa, pb) = (p.mesh.positions[m.cut.xref[a] as usize], p.mesh.positions[m.cut.xref[b] as usize]);
                        let l3 = (pa[0] - pb[0]).hypot(pa[1] - pb[1]);
                        let d = sub(m.uv[a], m.uv[b]);
                        worst = worst.max((d[0].hypot(d[1]) - l3).abs());
                    }
                }
                assert!(worst < 1e-10, "{kind:?} {weights:?}: edge length off by {worst}");
            }
        }
        let _ = FRAC_PI_2;
    }

    #[test]
    fn bad_cones_are_named() {
        let (mesh, cones) = doubled(&[[0.0, 0.0], [0.5, -0.5], [1.0, 0.0]], 2);
        let p = Prepared::new(mesh);
        let run = |c: Vec<u32>| {
            orbifold(&p, &OrbifoldOptions { cones: c, ..Default::default() })
                .unwrap_err()
                .to_string()
        };
        assert!(run(cones[..2].to_vec()).contains("has 3 cones: 2 given"));
        assert!(run(vec![cones[0], cones[0], cones[1]]).contains("given twice"));
        assert!(run(vec![cones[0], cones[1], 999]).contains("cone 999"));
    }
}
