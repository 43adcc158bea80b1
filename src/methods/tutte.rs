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

/// Tutte embedding of a disk: boundary on `curve`, interior from the weighted-average system.
pub fn tutte(p: &Prepared, weights: TutteWeights, curve: Boundary) -> Result<Vec<[f64; 2]>> {
    let bl = single_loop(p)?;
    let n = p.mesh.num_vertices();
    let bpos = boundary_positions(p, bl, curve);
    let mut uv = vec![[0.0; 2]; n];
    for (k, &v) in bl.iter().enumerate() {
        uv[v as usize] = bpos[k];
    }
    let layout = Layout::new(n, bl.iter().map(|&v| v as usize));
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
    };
    let symmetric = matches!(weights, TutteWeights::Uniform | TutteWeights::Cotan);
    let mut trip = Triplets::new(symmetric);
    let mut rhs = Mat::<f64>::zeros(layout.free, 2);
    for &(i, j, w) in &directed {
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
