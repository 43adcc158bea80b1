//! Bijective ARAP: the ARAP energy with a vanishing barrier against inversion, minimised by
//! SLIM's reweighted local/global proxy (Rabinovich et al. 2017) over the chart and a scaffold
//! of the plane around it (Jiang, Schaefer, Fu and Kavan 2017, SCAF), with Smith and Schaefer's
//! (2015) bound on every step, so no triangle flips and the boundary never crosses itself.
//!
//! Imports `super::{Prepared, slim, spec, options, untangle}` (the local step, the step bound,
//! the start; the report record; SLIM's options; the flip count), `solve`, `distortion` and
//! `error`; never `gpu`, `atlas` or the CLI.
//!
//! Per chart triangle, with signed singular values `s1, s2` of its Jacobian,
//! `f_λ = (s1 − 1)² + (s2 − 1)² + λ (s1² + s2² + s1⁻² + s2⁻² − 4)`: ARAP plus `λ` times the
//! symmetric Dirichlet excess, both smallest at an isometry, the second infinite at
//! `det J = 0`. SLIM's weights for `h(s) = (s − 1)² + λ (s² + s⁻² − 2)` are
//! `w² = h′(s) / (2 (s − 1)) = 1 + λ (s + 1)(s² + 1) / s³`, i.e. `M = I + λ M_SD`, with
//! `M_SD` SLIM's own ([`super::slim::weights_and_rotation`]). `λ` halves every iteration from
//! `lambda_start` down to `lambda_end`, so the iteration starts as SLIM and ends as ARAP with a
//! thin barrier.
//!
//! The scaffold: each iteration, the constrained Delaunay triangulation (the `spade` crate) of
//! the chart's boundary and a box around it, the triangles outside the chart, each with its
//! current shape as rest shape and `μ` times its symmetric Dirichlet excess in the energy.
//! Their Jacobians start at the identity, so they add stiffness but no force; as they may not
//! invert, the boundary cannot pass through itself or the box. Every accepted step is also
//! checked for boundary crossings exactly (a pocket the triangulation sealed off has no
//! scaffold inside), so every iterate is flip-free and overlap-free: a bijection.

use faer::Mat;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::Prepared;
use super::slim::{
    MAX_HALVINGS, STEP_FRACTION, gradients, jacobian, max_step, weights_and_rotation,
};
pub use super::spec::InjectiveReport;
use crate::distortion::injectivity::{boundary_crossings, boundary_edges};
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::{Cholesky, Layout, Triplets};

/// Options of the bijective ARAP iteration.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct BijectiveOptions {
    /// Iterations at most.
    pub iterations: usize,
    /// Stop once `λ = lambda_end` and an iteration lowers the energy by less than this
    /// (relative).
    pub tol: f64,
    /// The barrier weight of the first iteration and its floor.
    pub lambda_start: f64,
    pub lambda_end: f64,
    /// Weight `μ` of the scaffold's symmetric Dirichlet energy (0: no scaffold, flips are still
    /// prevented but the boundary may overlap itself).
    pub scaffold_weight: f64,
}

impl Default for BijectiveOptions {
    fn default() -> Self {
        BijectiveOptions {
            iterations: 200,
            tol: 1e-6,
            lambda_start: 1.0,
            lambda_end: 1e-3,
            scaffold_weight: 1e-2,
        }
    }
}

/// What one iteration did.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct BijectiveStep {
    pub iteration: usize,
    /// The barrier weight `λ` of this iteration.
    pub lambda: f64,
    /// The energy `E_λ` (chart and scaffold) before and after.
    pub energy_before: f64,
    pub energy: f64,
    /// Scaffold triangles.
    pub scaffold_triangles: usize,
    /// The step taken along the proxy's direction (0: no decrease).
    pub step: f64,
}

/// A scaffold's triangles (over the chart's vertices and, at `n..n + 4`, the box's corners)
/// and the box's corners.
type ScaffoldMesh = (Vec<[u32; 3]>, [[f64; 2]; 4]);

/// UV positions: the chart's vertices, then the box's four corners.
type Positions = Vec<[f64; 2]>;

/// Triangles with their gradient coefficients and energy weights.
struct Elements {
    tris: Vec<[u32; 3]>,
    grad: Vec<[[f64; 2]; 3]>,
    weight: Vec<f64>,
}

/// `‖J‖²_F` and `det J`.
#[inline]
fn norms(j: [[f64; 2]; 2]) -> (f64, f64) {
    let [[a, b], [c, d]] = j;
    (a * a + b * b + c * c + d * d, a * d - b * c)
}

/// The bijective ARAP solver: the chart, its scaffold, the barrier weight and the iterate.
pub struct Bijective {
    chart: Elements,
    boundary: Vec<u32>,
    /// The boundary's edges, for the exact crossing test of every accepted step.
    boundary_edges: Vec<[u32; 2]>,
    uv: Vec<[f64; 2]>,
    opts: BijectiveOptions,
    lambda: f64,
    iteration: usize,
    energies: Vec<f64>,
    pin: usize,
    converged: bool,
    /// The last scaffold's triangles and box corners.
    last_scaffold: Option<ScaffoldMesh>,
    /// Iterations that kept the last scaffold (its triangulation failed).
    kept_scaffolds: usize,
    /// Why the iteration stopped early at a bijective map (the proxy did not factor).
    stalled: Option<String>,
}

impl Bijective {
    /// From a start free of flips and boundary overlaps (a Tutte map, [`super::slim::start_map`]).
    pub fn new(p: &Prepared, start: &[[f64; 2]], opts: BijectiveOptions) -> Result<Bijective> {
        let n = p.mesh.num_vertices();
        if start.len() != n {
            return Err(Error::Invalid(format!(
                "bijective ARAP start has {} UVs for {n} vertices",
                start.len()
            )));
        }
        let boundary = match p.topo.boundary_loops.as_slice() {
            [l] => l.clone(),
            _ => {
                return Err(p
                    .mesh
                    .error_at_face(
                        MeshErrorKind::SeveralBoundaryLoops {
                            loops: p.topo.boundary_loops.len(),
                        },
                        0,
                    )
                    .into());
            }
        };
        let total = p.frames.total_area();
        let mut grad = Vec::with_capacity(p.mesh.num_triangles());
        for t in 0..p.mesh.num_triangles() {
            match gradients(p.frames.e1[t], p.frames.e2[t]) {
                Some(g) => grad.push(g),
                None => {
                    return Err(p
                        .mesh
                        .error_at_triangle(MeshErrorKind::DegenerateTriangle, t)
                        .into());
                }
            }
        }
        let chart = Elements {
            tris: p.mesh.triangles.clone(),
            grad,
            weight: p.frames.area.iter().map(|a| a / total).collect(),
        };
        let mut b = Bijective {
            pin: boundary[0] as usize,
            chart,
            boundary_edges: boundary_edges(&p.topo),
            boundary,
            uv: start.to_vec(),
            opts,
            lambda: opts.lambda_start,
            iteration: 0,
            energies: Vec::new(),
            converged: false,
            last_scaffold: None,
            kept_scaffolds: 0,
            stalled: None,
        };
        let e0 = b.chart_energy(&b.uv, b.lambda);
        if !e0.is_finite() {
            return Err(Error::Solver(
                "bijective ARAP needs a start without flipped triangles".into(),
            ));
        }
        b.energies.push(e0);
        Ok(b)
    }

    /// `Σ_t w_t f_λ(J_t)` over the chart; `inf` where a triangle is flipped.
    fn chart_energy(&self, uv: &[[f64; 2]], lambda: f64) -> f64 {
        let mut e = 0.0;
        for ((t, g), w) in self
            .chart
            .tris
            .iter()
            .zip(&self.chart.grad)
            .zip(&self.chart.weight)
        {
            let (fr, det) = norms(jacobian(*t, g, uv));
            if !(det > 0.0) {
                return f64::INFINITY;
            }
            // (s1 − 1)² + (s2 − 1)² = ‖J‖² − 2 (s1 + s2) + 2, (s1 + s2)² = ‖J‖² + 2 det.
            let arap = fr - 2.0 * (fr + 2.0 * det).sqrt() + 2.0;
            let sd = fr * (1.0 + 1.0 / (det * det)) - 4.0;
            e += w * (arap + lambda * sd);
        }
        if e.is_finite() { e } else { f64::INFINITY }
    }

    /// `μ Σ_s w_s (SD(J_s) − 4)` over the scaffold; `inf` where one is flipped.
    fn scaffold_energy(&self, s: &Elements, uv: &[[f64; 2]]) -> f64 {
        let mut e = 0.0;
        for ((t, g), w) in s.tris.iter().zip(&s.grad).zip(&s.weight) {
            let (fr, det) = norms(jacobian(*t, g, uv));
            if !(det > 0.0) {
                return f64::INFINITY;
            }
            e += w * (fr * (1.0 + 1.0 / (det * det)) - 4.0);
        }
        e
    }

    /// The scaffold of `uv`: triangles between the boundary loop and a box around the chart
    /// (its bounding box grown by half its diagonal), over the chart's vertices and the box's
    /// four corners (indices `n..n + 4` of the returned positions).
    fn scaffold(&self) -> Result<(Vec<[u32; 3]>, Positions)> {
        let n = self.uv.len();
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &v in &self.boundary {
            let q = self.uv[v as usize];
            for o in 0..2 {
                lo[o] = lo[o].min(q[o]);
                hi[o] = hi[o].max(q[o]);
            }
        }
        let m = 0.5 * ((hi[0] - lo[0]).hypot(hi[1] - lo[1]));
        let corners = [
            [lo[0] - m, lo[1] - m],
            [hi[0] + m, lo[1] - m],
            [hi[0] + m, hi[1] + m],
            [lo[0] - m, hi[1] + m],
        ];
        let mut pos = self.uv.clone();
        pos.extend_from_slice(&corners);
        let fail = |why: &str| Error::Solver(format!("bijective ARAP scaffold: {why}"));
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        // Vertex handle index → position index.
        let mut id: Vec<u32> = Vec::with_capacity(self.boundary.len() + 4);
        let mut handles = Vec::with_capacity(self.boundary.len());
        let mut put =
            |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, k: u32, q: [f64; 2]| {
                let h = cdt
                    .insert(Point2::new(q[0], q[1]))
                    .map_err(|e| fail(&format!("{e:?}")))?;
                if h.index() == id.len() {
                    id.push(k);
                    Ok(h)
                } else {
                    Err(fail("two boundary vertices at one point"))
                }
            };
        for (c, q) in corners.iter().enumerate() {
            put(&mut cdt, (n + c) as u32, *q)?;
        }
        for &v in &self.boundary {
            handles.push(put(&mut cdt, v, self.uv[v as usize])?);
        }
        for k in 0..handles.len() {
            let (a, b) = (handles[k], handles[(k + 1) % handles.len()]);
            if cdt.try_add_constraint(a, b).is_empty() && !cdt.exists_constraint(a, b) {
                return Err(fail("the boundary crosses itself"));
            }
        }
        // Faces outside the chart: reached from the box across edges that are not boundary.
        let mut outside = vec![false; cdt.num_all_faces()];
        let mut stack = Vec::new();
        for f in cdt.inner_faces() {
            if f.adjacent_edges().iter().any(|e| e.rev().face().is_outer()) {
                outside[f.fix().index()] = true;
                stack.push(f.fix());
            }
        }
        while let Some(f) = stack.pop() {
            for e in cdt.face(f).adjacent_edges() {
                if e.is_constraint_edge() {
                    continue;
                }
                if let Some(g) = e.rev().face().as_inner() {
                    let k = g.fix().index();
                    if !outside[k] {
                        outside[k] = true;
                        stack.push(g.fix());
                    }
                }
            }
        }
        let tris = cdt
            .inner_faces()
            .filter(|f| outside[f.fix().index()])
            .map(|f| f.vertices().map(|v| id[v.fix().index()]))
            .collect();
        Ok((tris, pos))
    }

    /// Scaffold elements over `tris` with their shapes in `pos` as rest shapes (degenerate
    /// ones left out), weighted by area to a total of `μ`.
    fn elements(&self, tris: &[[u32; 3]], pos: &[[f64; 2]]) -> Elements {
        let mut s = Elements {
            tris: Vec::with_capacity(tris.len()),
            grad: Vec::with_capacity(tris.len()),
            weight: Vec::with_capacity(tris.len()),
        };
        let mut areas = Vec::with_capacity(tris.len());
        for &t in tris {
            let [a, b, c] = t.map(|v| pos[v as usize]);
            let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
            let Some(g) = gradients(e1, e2) else {
                continue;
            };
            s.tris.push(t);
            s.grad.push(g);
            areas.push(0.5 * (e1[0] * e2[1] - e1[1] * e2[0]));
        }
        let total: f64 = areas.iter().sum();
        s.weight = areas
            .iter()
            .map(|a| self.opts.scaffold_weight * a / total)
            .collect();
        s
    }

    /// Adds `w ‖W (J − R)‖²` of every element to the system over the free unknowns.
    fn assemble(
        els: &Elements,
        pos: &[[f64; 2]],
        lambda: Option<f64>,
        layout: &Layout,
        trip: &mut Triplets,
        rhs: &mut Mat<f64>,
    ) {
        for ((t, g), &w) in els.tris.iter().zip(&els.grad).zip(&els.weight) {
            let j = jacobian(*t, g, pos);
            let (msd, r) = weights_and_rotation(j);
            // Chart: M = I + λ M_SD; scaffold: M_SD.
            let m = match lambda {
                Some(l) => [
                    [1.0 + l * msd[0][0], l * msd[0][1]],
                    [l * msd[1][0], 1.0 + l * msd[1][1]],
                ],
                None => msd,
            };
            // (M R) columns: M r_c.
            let mr = [0, 1].map(|c| {
                [
                    m[0][0] * r[0][c] + m[0][1] * r[1][c],
                    m[1][0] * r[0][c] + m[1][1] * r[1][c],
                ]
            });
            let dof = |k: usize, a: usize| layout.get(2 * t[k] as usize + a);
            for k in 0..3 {
                for a in 0..2 {
                    let Some(i) = dof(k, a) else {
                        continue;
                    };
                    rhs[(i, 0)] += w * (g[k][0] * mr[0][a] + g[k][1] * mr[1][a]);
                    for l in 0..3 {
                        let gg = g[k][0] * g[l][0] + g[k][1] * g[l][1];
                        for b in 0..2 {
                            let h = w * gg * m[a][b];
                            match dof(l, b) {
                                Some(c) => trip.push(i, c, h),
                                None => rhs[(i, 0)] -= h * pos[t[l] as usize][b],
                            }
                        }
                    }
                }
            }
        }
    }

    /// One proxy solve and bounded line search; `None` once converged or out of iterations.
    pub fn step(&mut self) -> Result<Option<BijectiveStep>> {
        if self.converged || self.iteration >= self.opts.iterations {
            return Ok(None);
        }
        let lambda = self.lambda;
        let n = self.uv.len();
        let (scaffold, pos) = if self.opts.scaffold_weight > 0.0 {
            // Where the triangulation fails (boundary vertices within rounding of each other's
            // edges), the last scaffold goes on: every step kept its triangles positive, so it
            // still tiles the box around the chart.
            let (tris, pos) = match (self.scaffold(), &self.last_scaffold) {
                (Ok(built), _) => built,
                (Err(_), Some((tris, corners))) => {
                    self.kept_scaffolds += 1;
                    let mut pos = self.uv.clone();
                    pos.extend_from_slice(corners);
                    (tris.clone(), pos)
                }
                (Err(e), None) => return Err(e),
            };
            self.last_scaffold = Some((tris.clone(), [pos[n], pos[n + 1], pos[n + 2], pos[n + 3]]));
            (self.elements(&tris, &pos), pos)
        } else {
            (
                Elements {
                    tris: Vec::new(),
                    grad: Vec::new(),
                    weight: Vec::new(),
                },
                self.uv.clone(),
            )
        };
        let before = self.chart_energy(&self.uv, lambda) + self.scaffold_energy(&scaffold, &pos);
        // Unknowns: the chart's vertices but the pin; the box corners are held.
        let layout = Layout::new(
            2 * pos.len(),
            (0..8)
                .map(|k| 2 * n + k)
                .chain([2 * self.pin, 2 * self.pin + 1]),
        );
        let mut trip = Triplets::new(true);
        let mut rhs = Mat::<f64>::zeros(layout.free, 1);
        Self::assemble(
            &self.chart,
            &pos,
            Some(lambda),
            &layout,
            &mut trip,
            &mut rhs,
        );
        Self::assemble(&scaffold, &pos, None, &layout, &mut trip, &mut rhs);
        let mut a = trip.build(layout.free)?;
        let chol = match Cholesky::new(a.as_ref()) {
            Ok(c) => c,
            Err(first) => {
                // A proximal term `ρ ‖x − x_k‖²` (as SLIM's), ρ from the largest diagonal entry;
                // if even that fails, the iteration stops at the current map, which is bijective.
                let (cols, vals) = (a.symbolic().col_ptr().to_vec(), a.val_mut());
                let dmax = (0..layout.free).map(|c| vals[cols[c]]).fold(0.0, f64::max);
                let rho = 1e-8 * dmax;
                for c in 0..layout.free {
                    vals[cols[c]] += rho;
                }
                for (i, q) in pos.iter().enumerate().take(n) {
                    for o in 0..2 {
                        if let Some(r) = layout.get(2 * i + o) {
                            rhs[(r, 0)] += rho * q[o];
                        }
                    }
                }
                match Cholesky::new(a.as_ref()) {
                    Ok(c) => c,
                    Err(_) => {
                        self.stalled = Some(format!("iteration {}: {first}", self.iteration + 1));
                        self.converged = true;
                        return Ok(None);
                    }
                }
            }
        };
        chol.solve_in_place(rhs.as_mut());
        let mut dir = vec![[0.0; 2]; pos.len()];
        for (i, d) in dir.iter_mut().enumerate().take(n) {
            for o in 0..2 {
                if let Some(r) = layout.get(2 * i + o) {
                    d[o] = rhs[(r, 0)] - pos[i][o];
                }
            }
        }
        if dir.iter().any(|d| !d[0].is_finite() || !d[1].is_finite()) {
            return Err(Error::Solver(
                "bijective ARAP: the global step is not finite".into(),
            ));
        }
        let amax = max_step(&self.chart.tris, &pos, &dir).min(max_step(&scaffold.tris, &pos, &dir));
        let mut alpha = (STEP_FRACTION * amax).min(1.0);
        let mut taken = 0.0;
        let mut energy = before;
        let mut trial = pos.clone();
        for _ in 0..=MAX_HALVINGS {
            for ((t, x), d) in trial.iter_mut().zip(&pos).zip(&dir) {
                *t = [x[0] + alpha * d[0], x[1] + alpha * d[1]];
            }
            let e = self.chart_energy(&trial, lambda) + self.scaffold_energy(&scaffold, &trial);
            // The scaffold keeps the boundary from crossing itself; the exact test makes sure
            // of it (a pocket the triangulation sealed off has no scaffold inside).
            if e < before && boundary_crossings(&self.boundary_edges, &trial[..n]) == 0 {
                taken = alpha;
                energy = e;
                self.uv.copy_from_slice(&trial[..n]);
                break;
            }
            alpha *= 0.5;
        }
        self.iteration += 1;
        let at_floor = lambda <= self.opts.lambda_end;
        if at_floor && (taken == 0.0 || before - energy <= self.opts.tol * before.abs()) {
            self.converged = true;
        }
        self.lambda = (lambda * 0.5).max(self.opts.lambda_end);
        self.energies.push(self.chart_energy(&self.uv, self.lambda));
        Ok(Some(BijectiveStep {
            iteration: self.iteration,
            lambda,
            energy_before: before,
            energy,
            scaffold_triangles: scaffold.tris.len(),
            step: taken,
        }))
    }

    /// The current UVs.
    pub fn uv(&self) -> &[[f64; 2]] {
        &self.uv
    }
    /// Iterations run.
    pub fn iterations(&self) -> usize {
        self.iteration
    }
    /// `E_λ` of the chart after each iteration (at the next iteration's `λ`), from the start's.
    pub fn energies(&self) -> &[f64] {
        &self.energies
    }
    /// Whether the last iteration met the stopping rule.
    pub fn converged(&self) -> bool {
        self.converged
    }
    /// Iterations whose scaffold could not be triangulated anew and kept the last one.
    pub fn kept_scaffolds(&self) -> usize {
        self.kept_scaffolds
    }
    /// Set when the iteration stopped early, at a bijective map, because its proxy did not
    /// factor even with a proximal term.
    pub fn stalled(&self) -> Option<&str> {
        self.stalled.as_deref()
    }
}

/// The barrier's start: SLIM's map ([`SlimOptions`](super::options::SlimOptions)' default
/// iterations) where it has no boundary crossing, else SLIM's own start map. SLIM's map is
/// flip-free and already at SLIM's ARAP energy, so the barrier only has to lower it; from the
/// Tutte map, long protrusions start squeezed and, once `λ` is small, ARAP's weights stretch
/// them out far more slowly than SLIM's `w² ∼ s⁻³`.
fn start(p: &Prepared, edges: &[[u32; 2]]) -> Result<(Vec<[f64; 2]>, &'static str)> {
    use super::slim::Iterative;
    let tutte = super::slim::start_map(p)?;
    let opts = super::options::SlimOptions::default();
    let slim = super::slim::Slim::new(p, &tutte.uv, opts).and_then(|mut s| {
        s.solve(opts.iterations, |_, _| true)?;
        Ok(s.uv().to_vec())
    });
    match slim {
        Ok(uv)
            if super::untangle::flipped(p, &uv).is_empty()
                && boundary_crossings(edges, &uv) == 0 =>
        {
            Ok((uv, "slim"))
        }
        _ => Ok((tutte.uv, "tutte")),
    }
}

/// Keeps the ARAP map `uv` where it is bijective (no flipped triangle, no boundary crossing),
/// else runs [`Bijective`] from [`start`]. `progress(iteration, energy)`
/// returning `false` cancels.
pub fn make_injective(
    p: &Prepared,
    uv: Vec<[f64; 2]>,
    opts: BijectiveOptions,
    mut progress: impl FnMut(usize, f64) -> bool,
) -> Result<(Vec<[f64; 2]>, InjectiveReport)> {
    let edges = boundary_edges(&p.topo);
    let mut rep = InjectiveReport {
        arap_flipped: super::untangle::flipped(p, &uv).len(),
        arap_crossings: boundary_crossings(&edges, &uv),
        ..Default::default()
    };
    if rep.arap_flipped == 0 && rep.arap_crossings == 0 {
        return Ok((uv, rep));
    }
    let (start, name) = start(p, &edges)?;
    rep.start = Some(name.to_string());
    let mut b = Bijective::new(p, &start, opts)?;
    while let Some(s) = b.step()? {
        if !progress(s.iteration, s.energy) {
            return Err(Error::Cancelled);
        }
        rep.lambda = s.lambda;
    }
    rep.barrier = true;
    rep.iterations = b.iterations();
    rep.converged = b.converged();
    rep.kept_scaffolds = b.kept_scaffolds();
    rep.stalled = b.stalled().map(str::to_string);
    Ok((b.uv().to_vec(), rep))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disk: an `m × m` grid on the unit square, bent out of the plane.
    fn grid(m: usize) -> Prepared {
        let h = 1.0 / m as f64;
        let lift = |i: f64, j: f64| [i * h, j * h, 0.3 * (3.0 * i * h).sin() * j * h];
        Prepared::new(crate::distortion::testutil::grid_with(m, lift))
    }

    /// The scaffold and the chart tile the box: their UV areas add up to the box's, and every
    /// scaffold triangle is positive.
    #[test]
    fn scaffold_and_chart_tile_the_box() {
        let p = grid(8);
        let start = super::super::slim::start_map(&p).unwrap();
        let b = Bijective::new(&p, &start.uv, BijectiveOptions::default()).unwrap();
        let (tris, pos) = b.scaffold().unwrap();
        let s = b.elements(&tris, &pos);
        let area = |t: &[u32; 3]| {
            let [a, b, c] = t.map(|v| pos[v as usize]);
            0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
        };
        assert!(s.tris.iter().all(|t| area(t) > 0.0));
        let n = p.mesh.num_vertices();
        let boxa = (pos[n + 1][0] - pos[n][0]) * (pos[n + 2][1] - pos[n + 1][1]);
        let total: f64 =
            s.tris.iter().map(area).sum::<f64>() + p.mesh.triangles.iter().map(area).sum::<f64>();
        assert!((total - boxa).abs() < 1e-12 * boxa, "{total} {boxa}");
        // Every boundary edge borders one scaffold triangle.
        let nb = p.topo.boundary_loops[0].len();
        let on_boundary = s
            .tris
            .iter()
            .filter(|t| t.iter().filter(|&&v| (v as usize) < n).count() >= 2)
            .count();
        assert!(on_boundary >= nb, "{on_boundary} {nb}");
    }

    /// `λ` halves each iteration down to its floor, and every iterate is flip-free.
    #[test]
    fn lambda_anneals_and_iterates_stay_flip_free() {
        let p = grid(10);
        let start = super::super::slim::start_map(&p).unwrap();
        let mut b = Bijective::new(&p, &start.uv, BijectiveOptions::default()).unwrap();
        let mut last = f64::INFINITY;
        for k in 0..14 {
            let Some(s) = b.step().unwrap() else { break };
            assert_eq!(s.lambda, (0.5f64.powi(k)).max(1e-3));
            assert!(s.energy <= s.energy_before);
            assert!(b.chart_energy(b.uv(), s.lambda).is_finite());
            last = s.lambda;
        }
        assert_eq!(last, 1e-3);
    }
}
