//! Tutte embeddings (Tutte 1963; Floater 1997, 2003): the boundary loop is fixed on a convex
//! curve and every interior vertex is a weighted average of its neighbours,
//! `Σ_j w_ij (u_i − u_j) = 0`.
//!
//! Imports `super::spec`, `super::options`, `geometry` (the weights), `mesh::topology`, `solve` and
//! `error`; never `gpu`, `atlas` or the CLI.
//!
//! For positive weights — uniform, mean value (Floater 2003), shape preserving (Floater 1997) —
//! the result is a bijection onto the convex boundary polygon, so no triangle flips (Floater
//! 2003). Cotangent (harmonic) weights can be negative on obtuse triangles, and then flips are
//! possible: the guarantee does not hold for `Cotan`.

use faer::Mat;

use super::Prepared;
pub use super::options::{Boundary, TutteWeights};
use super::options::{Method, UnwrapOptions};
use super::spec::{Ctx, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use crate::error::{MeshErrorKind, Result};
use crate::geometry::{floater_weights, mean_value_weights};
use crate::solve::{Cholesky, Layout, SparseLu, Triplets};

/// Boundary positions for the loop `bl` spaced by arc length along the chosen curve,
/// counter-clockwise, `bl[0]` at angle 0 (circle) or at the corner (0, 0) (square).
pub fn boundary_positions(p: &Prepared, bl: &[u32], curve: Boundary) -> Vec<[f64; 2]> {
    let n = bl.len();
    let mut cum = Vec::with_capacity(n + 1);
    cum.push(0.0);
    for i in 0..n {
        let a = p.mesh.positions[bl[i] as usize];
        let b = p.mesh.positions[bl[(i + 1) % n] as usize];
        let l = glam::DVec3::from_array(a).distance(glam::DVec3::from_array(b));
        cum.push(cum[i] + l);
    }
    let total = cum[n];
    let frac = |i: usize| {
        if total > 0.0 {
            cum[i] / total
        } else {
            i as f64 / n as f64
        }
    };
    match curve {
        Boundary::Circle => (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * frac(i);
                [a.cos(), a.sin()]
            })
            .collect(),
        Boundary::Square => {
            // Snap the vertex nearest each quarter to the corner so the square's corners are
            // boundary vertices, then space the rest by arc length on each side.
            let mut corner_at = [0usize; 4];
            for (q, c) in corner_at.iter_mut().enumerate().skip(1) {
                let target = q as f64 / 4.0;
                let mut best = 0;
                for i in 0..n {
                    if (frac(i) - target).abs() < (frac(best) - target).abs() {
                        best = i;
                    }
                }
                *c = best;
            }
            let corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
            let mut out = vec![[0.0; 2]; n];
            for s in 0..4 {
                let a = corner_at[s];
                let b = if s == 3 { n } else { corner_at[s + 1] };
                let (fa, fb) = (cum[a], cum[b.min(n)]);
                for i in a..b.max(a) {
                    let t = if fb > fa {
                        (cum[i] - fa) / (fb - fa)
                    } else if b > a {
                        (i - a) as f64 / (b - a) as f64
                    } else {
                        0.0
                    };
                    let (c0, c1) = (corners[s], corners[(s + 1) % 4]);
                    out[i] = [c0[0] + t * (c1[0] - c0[0]), c0[1] + t * (c1[1] - c0[1])];
                }
            }
            out
        }
    }
}

/// Interior edges whose two endpoints lie on the same side of the square (Floater 2003's
/// "dividing edges"): each collapses the region it cuts off to zero area, so a square boundary
/// is only guaranteed injective when there are none.
pub fn square_dividing_edges(p: &Prepared, uv: &[[f64; 2]]) -> usize {
    let side = |q: [f64; 2]| -> u8 {
        (q[1] == 0.0) as u8
            | ((q[0] == 1.0) as u8) << 1
            | ((q[1] == 1.0) as u8) << 2
            | ((q[0] == 0.0) as u8) << 3
    };
    let mut n = 0;
    for h in 0..3 * p.mesh.num_triangles() {
        let tw = p.topo.twin[h];
        if tw == crate::mesh::topology::NONE || (tw as usize) < h {
            continue;
        }
        let (a, b) = (p.topo.from(h) as usize, p.topo.to(h) as usize);
        if p.topo.on_boundary[a] && p.topo.on_boundary[b] && side(uv[a]) & side(uv[b]) != 0 {
            n += 1;
        }
    }
    n
}

/// The single boundary loop of a disk, or a typed error naming why there is none.
pub fn single_loop(p: &Prepared) -> Result<&[u32]> {
    match p.topo.boundary_loops.len() {
        0 => Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into()),
        1 => Ok(&p.topo.boundary_loops[0]),
        k => Err(p
            .mesh
            .error_at_face(MeshErrorKind::SeveralBoundaryLoops { loops: k }, 0)
            .into()),
    }
}

/// The boundary loop placed on `curve` (other vertices at the origin) and the layout of the
/// free (interior) vertices.
fn held_boundary(p: &Prepared, curve: Boundary) -> Result<(Vec<[f64; 2]>, Layout)> {
    let bl = single_loop(p)?;
    let bpos = boundary_positions(p, bl, curve);
    let mut uv = vec![[0.0; 2]; p.mesh.num_vertices()];
    for (k, &v) in bl.iter().enumerate() {
        uv[v as usize] = bpos[k];
    }
    let layout = Layout::new(uv.len(), bl.iter().map(|&v| v as usize));
    Ok((uv, layout))
}

/// The rows `Σ_j w_ij (u_i − u_j) = 0` of the free vertices for the directed weights
/// `(i, j, w_ij)`, the held vertices' terms moved to the right-hand side (two columns, u and v);
/// `lower` keeps the lower triangle only (symmetric weights).
fn weighted_system(
    layout: &Layout,
    directed: impl Iterator<Item = (u32, u32, f64)>,
    uv: &[[f64; 2]],
    lower: bool,
) -> (Triplets, Mat<f64>) {
    let mut trip = Triplets::new(lower);
    let mut rhs = Mat::<f64>::zeros(layout.free, 2);
    for (i, j, w) in directed {
        let Some(r) = layout.get(i as usize) else {
            continue;
        };
        trip.push(r, r, w);
        match layout.get(j as usize) {
            Some(c) => trip.push(r, c, -w),
            None => {
                rhs[(r, 0)] += w * uv[j as usize][0];
                rhs[(r, 1)] += w * uv[j as usize][1];
            }
        }
    }
    (trip, rhs)
}

/// Rounds of reweighting [`relaxed`] runs at most.
pub const RELAX_ROUNDS: usize = 40;

/// [`relaxed`] stops once every triangle's area ratio is at least this.
pub const RELAX_TARGET: f64 = 1e-3;

/// Largest factor `1 / r_t` one round divides a weight by (a flipped or collapsed triangle
/// counts as squeezed by this much).
const RELAX_CAP: f64 = 1e24;

/// A relaxed Tutte map and how it was reached.
#[derive(Debug, Clone)]
pub struct Relaxed {
    pub uv: Vec<[f64; 2]>,
    /// Rounds of reweighting behind `uv` (0: the uniform map).
    pub rounds: usize,
    /// [`min_area_ratio`] of `uv`.
    pub min_ratio: f64,
}

/// The smallest area ratio `r_t = (A_t^uv / Σ A^uv) / (A_t / Σ A)` over the triangles: 1 for
/// an area-preserving map, at most 0 where a triangle is flipped or collapsed.
pub fn min_area_ratio(p: &Prepared, uv: &[[f64; 2]]) -> f64 {
    let areas = uv_areas(p, uv);
    let total: f64 = areas.iter().sum();
    let scale = p.frames.total_area() / total;
    let r = areas
        .iter()
        .zip(&p.frames.area)
        .map(|(a, a3)| a * scale / a3)
        .fold(f64::INFINITY, f64::min);
    if r.is_nan() || !scale.is_finite() { f64::NEG_INFINITY } else { r }
}

/// Signed UV area of every triangle.
fn uv_areas(p: &Prepared, uv: &[[f64; 2]]) -> Vec<f64> {
    p.mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| uv[v as usize]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        })
        .collect()
}

/// A Tutte embedding relaxed towards equal areas: from uniform weights, each round divides the
/// weight of every edge by the mean of `1 / r_t` (capped) over its triangles, `r_t` the area
/// ratio of the last map, and re-solves. Squeezed triangles (`r_t ≪ 1`) lose weight towards
/// their side, so the next map widens them; harmonic and uniform maps shrink a closed protrusion
/// (a finger of a glove) by about `exp(−4π · length / circumference)`, far below f64's
/// resolution, and this undoes it a factor of up to 10²⁴ a round. Yoshizawa, Belyaev and Seidel
/// (2004) divide by the stretch; dividing by its square, the area, needs fewer rounds. Every
/// round's weights are positive, so every map is a bijection onto the convex boundary (Floater
/// 2003) up to rounding; the result is the round with the largest [`min_area_ratio`] among
/// those with no flipped triangle, after [`RELAX_TARGET`] is reached, [`RELAX_ROUNDS`] are run
/// or 5 rounds bring no improvement.
pub fn relaxed(p: &Prepared, curve: Boundary) -> Result<Relaxed> {
    let (uv, layout) = held_boundary(p, curve)?;
    let none = crate::mesh::topology::NONE;
    // Each edge once, with its one or two triangles.
    let mut edges: Vec<(u32, u32, u32, u32)> = Vec::with_capacity(3 * p.mesh.num_triangles() / 2 + 1);
    for h in 0..3 * p.mesh.num_triangles() {
        let tw = p.topo.twin[h];
        if tw != none && (tw as usize) < h {
            continue;
        }
        let t2 = if tw == none { none } else { tw / 3 };
        edges.push((p.topo.from(h), p.topo.to(h), (h / 3) as u32, t2));
    }
    let mut w = vec![1.0f64; edges.len()];
    let mut chol: Option<Cholesky> = None;
    let mut best: Option<Relaxed> = None;
    let mut stale = 0;
    for round in 0..=RELAX_ROUNDS {
        let mut x = uv.clone();
        if layout.free > 0 {
            let directed = edges
                .iter()
                .zip(&w)
                .flat_map(|(&(a, b, _, _), &we)| [(a, b, we), (b, a, we)]);
            let (trip, mut rhs) = weighted_system(&layout, directed, &uv, true);
            let a = trip.build(layout.free)?;
            match &mut chol {
                Some(c) => c.refactor(a.as_ref())?,
                None => chol = Some(Cholesky::new(a.as_ref())?),
            }
            if let Some(c) = &chol {
                c.solve_in_place(rhs.as_mut());
            }
            for (i, q) in x.iter_mut().enumerate() {
                if let Some(r) = layout.get(i) {
                    *q = [rhs[(r, 0)], rhs[(r, 1)]];
                }
            }
        }
        let areas = uv_areas(p, &x);
        let total: f64 = areas.iter().sum();
        let scale = p.frames.total_area() / total;
        let ratio: Vec<f64> = areas.iter().zip(&p.frames.area).map(|(a, a3)| a * scale / a3).collect();
        let min = ratio.iter().copied().fold(f64::INFINITY, f64::min);
        let finite = scale.is_finite() && x.iter().all(|q| q[0].is_finite() && q[1].is_finite());
        if finite && min > 0.0 && best.as_ref().is_none_or(|b| min > b.min_ratio) {
            best = Some(Relaxed { uv: x, rounds: round, min_ratio: min });
            stale = 0;
        } else {
            stale += 1;
        }
        if best.as_ref().is_some_and(|b| b.min_ratio >= RELAX_TARGET) || stale >= 5 || !finite {
            break;
        }
        // Reweight, then rescale to a geometric mean of 1 so the weights stay in range.
        let squeeze = |t: u32| {
            let r = ratio[t as usize];
            if r > 0.0 { (1.0 / r).min(RELAX_CAP) } else { RELAX_CAP }
        };
        let mut log_sum = 0.0;
        for (we, &(_, _, t1, t2)) in w.iter_mut().zip(&edges) {
            let f = if t2 == none { squeeze(t1) } else { 0.5 * (squeeze(t1) + squeeze(t2)) };
            *we /= f;
            log_sum += we.ln();
        }
        let g = (log_sum / w.len().max(1) as f64).exp();
        if g.is_finite() && g > 0.0 {
            for we in &mut w {
                *we /= g;
            }
        }
    }
    best.ok_or_else(|| {
        crate::Error::Solver("relaxed Tutte: no round gave a map without flipped triangles".into())
    })
}

/// Tutte embedding of a disk: boundary on `curve`, interior from the weighted-average system.
pub fn tutte(p: &Prepared, weights: TutteWeights, curve: Boundary) -> Result<Vec<[f64; 2]>> {
    if weights == TutteWeights::Relaxed {
        return relaxed(p, curve).map(|r| r.uv);
    }
    let (mut uv, layout) = held_boundary(p, curve)?;
    let n = p.mesh.num_vertices();
    if layout.free == 0 {
        return Ok(uv);
    }
    // Directed weights (i, j, w_ij).
    let directed: Vec<(u32, u32, f64)> = match weights {
        TutteWeights::Uniform => {
            let mut e = Vec::with_capacity(6 * p.mesh.num_triangles());
            for h in 0..3 * p.mesh.num_triangles() {
                let (a, b) = (p.topo.from(h), p.topo.to(h));
                // Each interior edge appears as two half-edges; count it once per direction.
                let tw = p.topo.twin[h];
                let w = if tw == crate::mesh::topology::NONE {
                    1.0
                } else {
                    0.5
                };
                e.push((a, b, w));
                e.push((b, a, w));
            }
            e
        }
        TutteWeights::Cotan => {
            let mut e = Vec::with_capacity(6 * p.mesh.num_triangles());
            for (t, tri) in p.mesh.triangles.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                    let w = 0.5 * p.cot.w[t][k];
                    e.push((a, b, w));
                    e.push((b, a, w));
                }
            }
            e
        }
        TutteWeights::MeanValue => mean_value_weights(&p.mesh),
        TutteWeights::Floater => floater_weights(&p.mesh, &p.topo),
        TutteWeights::Relaxed => unreachable!("handled above"),
    };
    let symmetric = matches!(weights, TutteWeights::Uniform | TutteWeights::Cotan);
    let (trip, mut rhs) = weighted_system(&layout, directed.iter().copied(), &uv, symmetric);
    let mut a = trip.build(layout.free)?;
    if symmetric {
        match Cholesky::new_regularized(&mut a) {
            Ok((c, _)) => c.solve_in_place(rhs.as_mut()),
            Err(_) => {
                // Cotan weights with many obtuse angles can make the system indefinite.
                let mut full = Triplets::new(false);
                for &(i, j, w) in &directed {
                    let Some(r) = layout.get(i as usize) else {
                        continue;
                    };
                    full.push(r, r, w);
                    if let Some(c) = layout.get(j as usize) {
                        full.push(r, c, -w);
                    }
                }
                SparseLu::new(&full.build(layout.free)?)?.solve_in_place(rhs.as_mut());
            }
        }
    } else {
        SparseLu::new(&a)?.solve_in_place(rhs.as_mut());
    }
    for i in 0..n {
        if let Some(r) = layout.get(i) {
            uv[i] = [rhs[(r, 0)], rhs[(r, 1)]];
        }
    }
    if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return Err(crate::Error::Solver(
            "Tutte system is singular (non-finite solution)".into(),
        ));
    }
    Ok(uv)
}
/// A Tutte embedding as a method (one registry entry per weight).
pub struct TutteMethod(pub TutteWeights);

pub static TUTTE_UNIFORM: TutteMethod = TutteMethod(TutteWeights::Uniform);
pub static TUTTE_COTAN: TutteMethod = TutteMethod(TutteWeights::Cotan);
pub static TUTTE_MVC: TutteMethod = TutteMethod(TutteWeights::MeanValue);
pub static TUTTE_FLOATER: TutteMethod = TutteMethod(TutteWeights::Floater);
pub static TUTTE_RELAXED: TutteMethod = TutteMethod(TutteWeights::Relaxed);

impl MethodSpec for TutteMethod {
    fn name(&self) -> &'static str {
        Method::Tutte(self.0).name()
    }
    fn help(&self) -> &'static str {
        match self.0 {
            TutteWeights::Uniform => "Tutte embedding, uniform weights (Tutte 1963)",
            TutteWeights::Cotan => "Tutte embedding, cotangent weights (harmonic; may flip)",
            TutteWeights::MeanValue => "Tutte embedding, mean value weights (Floater 2003)",
            TutteWeights::Floater => "Tutte embedding, shape-preserving weights (Floater 1997)",
            TutteWeights::Relaxed => {
                "Tutte embedding, weights relaxed towards equal areas (flip-free, no squeezed triangles)"
            }
        }
    }
    fn label(&self) -> &'static str {
        "Tutte"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs {
            one_boundary_loop: true,
            ..Needs::default()
        }
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Arap
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let uv = tutte(p, self.0, ctx.opts.boundary)?;
        ctx.setup_done();
        Ok(MethodOutput {
            uv,
            ..Default::default()
        })
    }
}
