//! Flip-free symmetric Dirichlet maps by scalable locally injective mappings (SLIM;
//! Rabinovich, Poranne, Panozzo and Sorkine-Hornung 2017).
//!
//! Imports `super::{spec, options, iterative, tutte}`, `distortion` (the degenerate-triangle test),
//! `geometry`, `solve` and `error`; never `gpu`, `atlas` or the CLI.
//!
//! Minimises `E = Σ_t A_t (‖J_t‖²_F + ‖J_t⁻¹‖²_F) / Σ_t A_t`
//! `= Σ_t A_t (s1² + s2² + s1⁻² + s2⁻²) / Σ_t A_t` (Smith and Schaefer 2015; 4 for an isometry).
//! Each iteration:
//! 1. local step: per triangle the signed SVD `J = U diag(s1, s2) Vᵀ`, the closest rotation
//!    `R = U Vᵀ` and the reweighting `W = U diag(w1, w2) Uᵀ`,
//!    `w_i² = f′(s_i) / (2 (s_i − 1)) = (s_i + 1)(s_i² + 1) / s_i³` for `f(s) = s² + s⁻²`;
//! 2. global step: the proxy `Σ_t A_t ‖W_t (J_t − R_t)‖²_F`, a 2n × 2n SPD system
//!    `Σ_t A_t K_t ⊗ W_t²` (`K_t` the triangle's gradient Gram matrix) with one vertex held, whose
//!    pattern never changes: the symbolic Cholesky analysis is done once and each iteration
//!    refactors numerically;
//! 3. line search along `d = x* − x`: the step is at most `0.8 α_max`, `α_max` the smallest
//!    positive root over triangles of `det(J_t(x + α d)) = 0`, a quadratic in `α` (Smith and
//!    Schaefer 2015), then halved (up to 12 times) until the energy decreases; every accepted
//!    map is checked in f64 to have no triangle of zero or negative UV area.
//!
//! Started from a flip-free map (by default [`start_map`]: cotangent-harmonic on the circle,
//! uniform Tutte if that flips, as libigl's tutorial), no iterate ever flips a triangle.
//!
//! ```no_run
//! # use unfold::methods::{Prepared, Iterative, slim::{Slim, SlimOptions, start_map}};
//! # fn f(p: &Prepared) -> unfold::Result<()> {
//! let start = start_map(p)?;
//! let mut slim = Slim::new(p, &start.uv, SlimOptions::default())?;
//! while let Some(step) = slim.step()? {
//!     if step.iteration == 20 { break } // progress, cancel, warm starts: the caller's choice
//! }
//! let uv = slim.uv();
//! # Ok(()) }
//! ```

use faer::Mat;
use faer::sparse::SparseColMat;

use super::Prepared;
use super::iterative::History;
pub use super::iterative::{DEFAULT_TOL, Iterative, Stop};
pub use super::options::SlimOptions;
use super::options::UnwrapOptions;
use super::spec::{Ctx, Detail, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use super::tutte::{Boundary, TutteWeights, min_area_ratio, relaxed, tutte};
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::{Cholesky, Layout, Triplets};

/// Largest fraction of the step to the first degenerate triangle that is tried (libigl's 0.8).
pub const STEP_FRACTION: f64 = 0.8;

/// Halvings of the step before an iteration gives up (libigl's 12).
pub const MAX_HALVINGS: usize = 12;

/// The proximal weight `ρ` of `ρ ‖x − x_k‖²` added to the proxy when its matrix does not
/// factor (libigl's `proximal_p`); then `10⁻⁸` and `10⁻⁴` of the largest diagonal entry.
pub const PROXIMAL: f64 = 1e-4;

/// What one iteration did.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct SlimStep {
    /// 1-based iteration count.
    pub iteration: usize,
    /// Energy before and after the iteration.
    pub energy_before: f64,
    pub energy: f64,
    /// `α_max`: the step along the proxy's direction at which the first triangle degenerates
    /// (`inf` if none does).
    pub max_step: f64,
    /// The step taken (0 when no tried step lowered the energy: the iteration has converged).
    pub step: f64,
}

/// A flip-free start and how it was made.
#[derive(Debug, Clone)]
pub struct Start {
    /// Scaled so that the UV area equals the 3D area.
    pub uv: Vec<[f64; 2]>,
    /// The Tutte weights that gave a flip-free map.
    pub weights: TutteWeights,
}

/// Smallest area ratio ([`min_area_ratio`]) a harmonic or uniform start may have. Below it the
/// SLIM weights (`w² ≈ s⁻³`, `s ≈ √r`, so about `3 · 10¹³` at `r = 10⁻⁹`) approach what an f64
/// Cholesky factorisation of the proxy survives (it fails near `r = 10⁻¹¹`), and the start is
/// relaxed. The most squeezed corpus disk start, gp_bunny_tutte's, has `r = 5 · 10⁻⁹`.
pub const START_MIN_RATIO: f64 = 1e-9;

/// Cotangent-harmonic map of the boundary (arc length on the unit circle), or the uniform Tutte
/// map when that flips a triangle (Tutte 1963: convex boundary and positive weights give an
/// embedding), as libigl's tutorial; where either squeezes a triangle below
/// [`START_MIN_RATIO`] (long closed protrusions), the [`relaxed`] Tutte map instead. Scaled to
/// the 3D area. An error if none is free of flipped triangles.
pub fn start_map(p: &Prepared) -> Result<Start> {
    for w in [TutteWeights::Cotan, TutteWeights::Uniform] {
        let uv = tutte(p, w, Boundary::Circle)?;
        if flipped(&p.mesh.triangles, &uv).is_none() && min_area_ratio(p, &uv) >= START_MIN_RATIO {
            return Ok(Start { uv: scaled(p, uv), weights: w });
        }
    }
    match relaxed(p, Boundary::Circle) {
        Ok(r) if flipped(&p.mesh.triangles, &r.uv).is_none() => Ok(Start {
            uv: scaled(p, r.uv),
            weights: TutteWeights::Relaxed,
        }),
        _ => {
            let t = flipped(
                &p.mesh.triangles,
                &tutte(p, TutteWeights::Uniform, Boundary::Circle)?,
            )
            .unwrap_or(0);
            Err(Error::Solver(format!(
                "SLIM needs a flip-free start, but even the relaxed Tutte map has a degenerate triangle (face {})",
                p.mesh.tri_face.get(t).copied().unwrap_or(t as u32)
            )))
        }
    }
}

/// `uv` scaled uniformly so that its area equals the 3D area.
fn scaled(p: &Prepared, mut uv: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    let a: f64 = p
        .mesh
        .triangles
        .iter()
        .map(|t| 0.5 * cross_uv(&uv, t))
        .sum();
    let s = (p.total_area() / a).sqrt();
    if s.is_finite() && s > 0.0 {
        for x in &mut uv {
            x[0] *= s;
            x[1] *= s;
        }
    }
    uv
}

/// `(uv1 − uv0) × (uv2 − uv0)`: twice the signed UV area of a triangle.
#[inline]
fn cross_uv(uv: &[[f64; 2]], t: &[u32; 3]) -> f64 {
    let [a, b, c] = t.map(|v| uv[v as usize]);
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The first triangle whose UV area is not positive (or not finite), if any.
fn flipped(tris: &[[u32; 3]], uv: &[[f64; 2]]) -> Option<usize> {
    tris.iter().position(|t| !(cross_uv(uv, t) > 0.0))
}

/// Smallest positive root of `a α² + b α + c` (`c > 0`), `inf` if there is none; roots by the
/// cancellation-free pair `q / a`, `c / q`, `q = −(b + sign(b) √(b² − 4ac)) / 2`.
pub fn smallest_positive_root(a: f64, b: f64, c: f64) -> f64 {
    let mut best = f64::INFINITY;
    let mut take = |r: f64| {
        if r > 0.0 && r < best {
            best = r;
        }
    };
    if a == 0.0 {
        if b != 0.0 {
            take(-c / b);
        }
        return best;
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return best;
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q != 0.0 {
        take(q / a);
        take(c / q);
    } else {
        // b = 0 and 4ac = 0 cannot both hold with c > 0 and a ≠ 0 unless disc = −4ac = 0.
        take((-c / a).sqrt());
    }
    best
}

/// `α_max`: the largest step along `d` before some triangle's UV area reaches zero, from the
/// per-triangle quadratic `det(e1 + α f1, e2 + α f2) = 0` (Smith and Schaefer 2015).
pub fn max_step(tris: &[[u32; 3]], uv: &[[f64; 2]], d: &[[f64; 2]]) -> f64 {
    let cr = |x: [f64; 2], y: [f64; 2]| x[0] * y[1] - x[1] * y[0];
    let sub = |x: [f64; 2], y: [f64; 2]| [x[0] - y[0], x[1] - y[1]];
    let mut best = f64::INFINITY;
    for t in tris {
        let [p0, p1, p2] = t.map(|v| uv[v as usize]);
        let [d0, d1, d2] = t.map(|v| d[v as usize]);
        let (e1, e2) = (sub(p1, p0), sub(p2, p0));
        let (f1, f2) = (sub(d1, d0), sub(d2, d0));
        let c = cr(e1, e2);
        let b = cr(e1, f2) + cr(f1, e2);
        let a = cr(f1, f2);
        best = best.min(smallest_positive_root(a, b, c));
    }
    best
}

/// Gradient coefficients `g_k` of a triangle with rest edges `e1`, `e2` (2D):
/// `J[a][c] = Σ_k uv_k[a] g_k[c]`, from `[e1, e2]⁻¹ = [[e2y, −e2x], [−e1y, e1x]] / det` (rows
/// `g_1`, `g_2`); `None` for a degenerate one.
pub(crate) fn gradients(e1: [f64; 2], e2: [f64; 2]) -> Option<[[f64; 2]; 3]> {
    let det = e1[0] * e2[1] - e2[0] * e1[1];
    if !(det.abs() > 0.0) || !det.is_finite() {
        return None;
    }
    let g1 = [e2[1] / det, -e2[0] / det];
    let g2 = [-e1[1] / det, e1[0] / det];
    Some([[-g1[0] - g2[0], -g1[1] - g2[1]], g1, g2])
}

/// `J_t` of triangle `t` for `uv`, from edge differences (no cancellation at large offsets).
#[inline]
pub(crate) fn jacobian(tri: [u32; 3], g: &[[f64; 2]; 3], uv: &[[f64; 2]]) -> [[f64; 2]; 2] {
    let [a, b, c] = tri.map(|v| uv[v as usize]);
    let (d1, d2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let [_, g1, g2] = *g;
    [
        [d1[0] * g1[0] + d2[0] * g2[0], d1[0] * g1[1] + d2[0] * g2[1]],
        [d1[1] * g1[0] + d2[1] * g2[0], d1[1] * g1[1] + d2[1] * g2[1]],
    ]
}

/// SLIM's local step for one Jacobian `J` (`det J > 0`): the reweighting `M = W²` and the
/// closest rotation `R`, without trigonometry.
///
/// With `E, H, F, G = (a + d)/2, (c − b)/2, (a − d)/2, (c + b)/2` for `J = [[a, b], [c, d]]`,
/// `q = |(E, H)|`, `r = |(F, G)|`, the signed singular values are `s1 = q + r`,
/// `s2 = det J / s1` and `R = [[E, −H], [H, E]] / q` (as [`crate::distortion::closest_rotation`]).
/// `M = U diag(w²(s1), w²(s2)) Uᵀ` with `w²(s) = 1 + s⁻¹ + s⁻² + s⁻³` is a function of
/// `S = J Jᵀ` (eigenvalues `s_i²`, vectors `U`), so `M = α I + β S` with the divided difference
/// `β = (w²(s1) − w²(s2)) / (s1² − s2²) = −(1 + 2q/D + (4q² − D)/D²) / (2qD)`, `D = det J`
/// (no cancellation, and `g′` itself when `s1 = s2`), and `α = w²(s1) − β s1²`.
pub fn weights_and_rotation(j: [[f64; 2]; 2]) -> ([[f64; 2]; 2], [[f64; 2]; 2]) {
    let [[a, b], [c, d]] = j;
    let (e, h) = (0.5 * (a + d), 0.5 * (c - b));
    let (f, g) = (0.5 * (a - d), 0.5 * (c + b));
    let q = e.hypot(h);
    let s1 = q + f.hypot(g);
    let det = a * d - b * c;
    let w2 = |s: f64| {
        let i = 1.0 / s;
        1.0 + i * (1.0 + i * (1.0 + i))
    };
    let beta = -(1.0 + 2.0 * q / det + (4.0 * q * q - det) / (det * det)) / (2.0 * q * det);
    let alpha = w2(s1) - beta * s1 * s1;
    // S = J Jᵀ.
    let (s00, s01, s11) = (a * a + b * b, a * c + b * d, c * c + d * d);
    let m = [
        [alpha + beta * s00, beta * s01],
        [beta * s01, alpha + beta * s11],
    ];
    // The closest rotation by SLIM's own operation order (`e / hypot(e, h)`), not
    // `distortion::closest_rotation` (`e / √(e² + h²)` after scaling): SLIM's iterations
    // amplify a last-bit difference in `R` to ~1e-6 of the diagonal after 100 iterations.
    let r = [[e / q, -h / q], [h / q, e / q]];
    (m, r)
}

/// The SLIM solver object: built once (gradients, pattern, symbolic factorisation), then driven
/// by the caller one iteration at a time.
pub struct Slim {
    tris: Vec<[u32; 3]>,
    /// Per triangle and corner `k`, the gradient coefficients `g_k`: `J[a][c] = Σ_k uv_k[a] g_k[c]`.
    grad: Vec<[[f64; 2]; 3]>,
    area: Vec<f64>,
    total_area: f64,
    uv: Vec<[f64; 2]>,
    layout: Layout,
    matrix: SparseColMat<usize, f64>,
    /// Per triangle, the value slot of each of the 21 local pairs `p <= q` of its 6 unknowns
    /// (`usize::MAX` where one is held).
    slots: Vec<[usize; 21]>,
    chol: Option<Cholesky>,
    /// Value slot of each free unknown's diagonal entry.
    diag: Vec<usize>,
    /// Iterations that needed the proximal term.
    proximal_steps: usize,
    rhs: Mat<f64>,
    dir: Vec<[f64; 2]>,
    trial: Vec<[f64; 2]>,
    history: History,
}

/// The 21 pairs `(p, q)`, `p <= q`, of a triangle's unknowns `2k + a`.
const PAIRS: [(usize, usize); 21] = {
    let mut out = [(0, 0); 21];
    let mut n = 0;
    let mut p = 0;
    while p < 6 {
        let mut q = p;
        while q < 6 {
            out[n] = (p, q);
            n += 1;
            q += 1;
        }
        p += 1;
    }
    out
};

impl Slim {
    /// Precomputes gradients and the system's pattern and checks the start: every triangle must
    /// have positive UV area (a typed error names the first that does not).
    pub fn new(p: &Prepared, start: &[[f64; 2]], opts: SlimOptions) -> Result<Slim> {
        let n = p.mesh.num_vertices();
        if start.len() != n {
            return Err(Error::Invalid(format!(
                "SLIM start has {} UVs for {n} vertices",
                start.len()
            )));
        }
        let tris = p.mesh.triangles.clone();
        let mut grad = Vec::with_capacity(tris.len());
        for t in 0..tris.len() {
            let (e1, e2) = (p.frames.e1[t], p.frames.e2[t]);
            let g = gradients(e1, e2);
            match g {
                Some(g) if !crate::distortion::is_degenerate_frame(e1, e2) && p.frames.area[t] > 0.0 => {
                    grad.push(g)
                }
                _ => {
                    return Err(p
                        .mesh
                        .error_at_triangle(MeshErrorKind::DegenerateTriangle, t)
                        .into());
                }
            }
        }
        if let Some(t) = flipped(&tris, start) {
            return Err(Error::Solver(format!(
                "SLIM start map is not flip-free: face {} has non-positive UV area",
                p.mesh.tri_face.get(t).copied().unwrap_or(t as u32)
            )));
        }
        let pin = p.topo.boundary_loops.first().map(|l| l[0]).unwrap_or(0) as usize;
        let layout = Layout::new(2 * n, [2 * pin, 2 * pin + 1]);
        let dof = |t: &[u32; 3], l: usize| layout.get(2 * t[l / 2] as usize + l % 2);
        let mut trip = Triplets::new(true);
        for t in &tris {
            for &(a, b) in &PAIRS {
                if let (Some(x), Some(y)) = (dof(t, a), dof(t, b)) {
                    trip.push(x.max(y), x.min(y), 0.0);
                }
            }
        }
        let matrix = trip.build(layout.free)?;
        let slots = {
            let sym = matrix.symbolic();
            let col_ptr = sym.col_ptr();
            let rows = sym.row_idx();
            tris.iter()
                .map(|t| {
                    let mut s = [usize::MAX; 21];
                    for (k, &(a, b)) in PAIRS.iter().enumerate() {
                        if let (Some(x), Some(y)) = (dof(t, a), dof(t, b)) {
                            let (r, c) = (x.max(y), x.min(y));
                            let col = &rows[col_ptr[c]..col_ptr[c + 1]];
                            if let Ok(i) = col.binary_search(&r) {
                                s[k] = col_ptr[c] + i;
                            }
                        }
                    }
                    s
                })
                .collect()
        };
        let diag = {
            let sym = matrix.symbolic();
            let (col_ptr, rows) = (sym.col_ptr(), sym.row_idx());
            (0..layout.free)
                .map(|c| col_ptr[c] + rows[col_ptr[c]..col_ptr[c + 1]].partition_point(|&r| r < c))
                .collect()
        };
        let mut slim = Slim {
            diag,
            proximal_steps: 0,
            area: p.frames.area.clone(),
            total_area: p.frames.total_area(),
            grad,
            uv: start.to_vec(),
            rhs: Mat::zeros(layout.free, 1),
            layout,
            matrix,
            slots,
            chol: None,
            dir: vec![[0.0; 2]; n],
            trial: vec![[0.0; 2]; n],
            history: History::new(f64::NAN, opts.iterations, opts.tol),
            tris,
        };
        let e0 = slim.energy_of(&slim.uv);
        if !e0.is_finite() {
            return Err(Error::Solver(
                "SLIM start map has infinite symmetric Dirichlet energy".into(),
            ));
        }
        slim.history = History::new(e0, opts.iterations, opts.tol);
        Ok(slim)
    }

    /// Symmetric Dirichlet energy of `uv`, `Σ A_t ‖J‖²(1 + det(J)⁻²) / Σ A_t` (as
    /// `‖J⁻¹‖²_F = ‖J‖²_F / det²`); `inf` if any triangle has non-positive UV area.
    pub fn energy_of(&self, uv: &[[f64; 2]]) -> f64 {
        let mut e = 0.0;
        for t in 0..self.tris.len() {
            if !(cross_uv(uv, &self.tris[t]) > 0.0) {
                return f64::INFINITY;
            }
            let [[a, b], [c, d]] = jacobian(self.tris[t], &self.grad[t], uv);
            let det = a * d - b * c;
            let f = a * a + b * b + c * c + d * d;
            e += self.area[t] * f * (1.0 + 1.0 / (det * det));
        }
        let e = e / self.total_area;
        if e.is_finite() { e } else { f64::INFINITY }
    }

    /// Local step and assembly: fills the matrix values and the right-hand side of the proxy.
    fn assemble(&mut self) {
        let vals = self.matrix.val_mut();
        vals.fill(0.0);
        let rhs = &mut self.rhs;
        rhs.fill(0.0);
        for t in 0..self.tris.len() {
            let (m, r) = weights_and_rotation(jacobian(self.tris[t], &self.grad[t], &self.uv));
            let g = self.grad[t];
            let at = self.area[t];
            let tri = self.tris[t];
            // M r_c for the two columns c of R.
            let mr = [0, 1].map(|c| {
                [
                    m[0][0] * r[0][c] + m[0][1] * r[1][c],
                    m[1][0] * r[0][c] + m[1][1] * r[1][c],
                ]
            });
            let dof = |l: usize| self.layout.get(2 * tri[l / 2] as usize + l % 2);
            let held = |l: usize| self.uv[tri[l / 2] as usize][l % 2];
            for l in 0..6 {
                if let Some(i) = dof(l) {
                    let k = l / 2;
                    rhs[(i, 0)] += at * (g[k][0] * mr[0][l % 2] + g[k][1] * mr[1][l % 2]);
                }
            }
            for (s, &(pp, qq)) in self.slots[t].iter().zip(&PAIRS) {
                let (kp, kq) = (pp / 2, qq / 2);
                let h = at * (g[kp][0] * g[kq][0] + g[kp][1] * g[kq][1]) * m[pp % 2][qq % 2];
                if *s != usize::MAX {
                    vals[*s] += h;
                    continue;
                }
                match (dof(pp), dof(qq)) {
                    (Some(i), None) => rhs[(i, 0)] -= h * held(qq),
                    (None, Some(j)) => rhs[(j, 0)] -= h * held(pp),
                    _ => {}
                }
            }
        }
    }

    /// The current UVs.
    pub fn uv(&self) -> &[[f64; 2]] {
        &self.uv
    }

    /// Iterations whose proxy matrix needed the proximal term to factor.
    pub fn proximal_steps(&self) -> usize {
        self.proximal_steps
    }

    /// Numeric factorisation of the assembled proxy (symbolic analysis the first time).
    fn factor(&mut self) -> Result<()> {
        match &mut self.chol {
            Some(c) => c.refactor(self.matrix.as_ref()),
            None => {
                self.chol = Some(Cholesky::new(self.matrix.as_ref())?);
                Ok(())
            }
        }
    }
}

impl Iterative for Slim {
    type Step = SlimStep;

    /// One proxy solve and line search.
    fn step(&mut self) -> Result<Option<SlimStep>> {
        if !self.history.may_step() {
            return Ok(None);
        }
        let before = self.history.energy();
        self.assemble();
        if let Err(first) = self.factor() {
            // The proximal term `ρ ‖x − x_k‖²`: `ρ I` on the diagonal, `ρ x_k` on the right.
            let dmax = self.diag.iter().map(|&d| self.matrix.val()[d]).fold(0.0, f64::max);
            let mut added = 0.0;
            let mut ok = false;
            for rho in [PROXIMAL, 1e-8 * dmax, 1e-4 * dmax] {
                if !(rho > added) {
                    continue;
                }
                let extra = rho - added;
                for i in 0..self.uv.len() {
                    for o in 0..2 {
                        if let Some(r) = self.layout.get(2 * i + o) {
                            self.matrix.val_mut()[self.diag[r]] += extra;
                            self.rhs[(r, 0)] += extra * self.uv[i][o];
                        }
                    }
                }
                added = rho;
                if self.factor().is_ok() {
                    ok = true;
                    break;
                }
            }
            if !ok {
                return Err(Error::Solver(format!(
                    "SLIM iteration {}: the proxy system does not factor even with a proximal term ({first})",
                    self.history.iterations() + 1
                )));
            }
            self.proximal_steps += 1;
        }
        if let Some(c) = &self.chol {
            c.solve_in_place(self.rhs.as_mut());
        }
        for (i, x) in self.uv.iter().enumerate() {
            for o in 0..2 {
                self.dir[i][o] = match self.layout.get(2 * i + o) {
                    Some(r) => self.rhs[(r, 0)] - x[o],
                    None => 0.0,
                };
            }
        }
        if self
            .dir
            .iter()
            .any(|d| !d[0].is_finite() || !d[1].is_finite())
        {
            return Err(Error::Solver(
                "SLIM global step produced a non-finite solution".into(),
            ));
        }
        let amax = max_step(&self.tris, &self.uv, &self.dir);
        let mut alpha = (STEP_FRACTION * amax).min(1.0);
        let mut taken = 0.0;
        let mut energy = before;
        for _ in 0..=MAX_HALVINGS {
            for ((t, x), d) in self.trial.iter_mut().zip(&self.uv).zip(&self.dir) {
                *t = [x[0] + alpha * d[0], x[1] + alpha * d[1]];
            }
            // energy_of is infinite for any triangle of non-positive area: the f64 check.
            let e = self.energy_of(&self.trial);
            if e < before {
                std::mem::swap(&mut self.uv, &mut self.trial);
                taken = alpha;
                energy = e;
                break;
            }
            alpha *= 0.5;
        }
        // No tried step lowered the energy, or the decrease fell below the tolerance.
        let converged = taken == 0.0 || self.history.below_tol(before, energy);
        self.history.record(energy, converged);
        Ok(Some(SlimStep {
            iteration: self.history.iterations(),
            energy_before: before,
            energy,
            max_step: amax,
            step: taken,
        }))
    }

    fn history(&self) -> &History {
        &self.history
    }
    fn history_mut(&mut self) -> &mut History {
        &mut self.history
    }
}

/// SLIM from [`start_map`] as a method.
pub struct SlimMethod;
pub static SLIM: SlimMethod = SlimMethod;

impl MethodSpec for SlimMethod {
    fn name(&self) -> &'static str {
        "slim"
    }
    fn help(&self) -> &'static str {
        "Flip-free symmetric Dirichlet (SLIM, Rabinovich et al. 2017) from a Tutte start; CPU"
    }
    fn label(&self) -> &'static str {
        "SLIM"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs {
            one_boundary_loop: true,
            cpu_only: true,
            ..Needs::default()
        }
    }
    fn max_iterations(&self, opts: &UnwrapOptions) -> Option<usize> {
        Some(opts.slim.iterations)
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Own
    }
    /// A flip-free map: the relaxed Tutte map SLIM starts from.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Tutte(super::options::TutteWeights::Relaxed))
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let start = start_map(p)?;
        let mut slim = Slim::new(p, &start.uv, ctx.opts.slim)?;
        ctx.setup_done();
        let max = ctx.opts.slim.iterations;
        let stop = slim.solve(max, |s, _| ctx.report(s.iteration, max, s.energy))?;
        if stop == Stop::Cancelled {
            return Err(Error::Cancelled);
        }
        ctx.solve_done();
        Ok(MethodOutput {
            iterations: slim.iterations(),
            energies: slim.energies().to_vec(),
            stop: Some(slim.stop_reason()),
            detail: Detail::StartWeights(start.weights),
            uv: slim.uv().to_vec(),
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{Fit, align};
    use crate::mesh::Mesh;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// An m × m grid in the plane z = 0.3 x − 0.2 y (so not axis-aligned), vertices jittered.
    fn planar_grid(m: usize, seed: u64) -> Mesh {
        let mut r = rng(seed);
        let mut pos = Vec::new();
        for j in 0..=m {
            for i in 0..=m {
                let (x, y) = (
                    i as f64 + 0.3 * (r() - 0.5) * (i > 0 && i < m) as u8 as f64,
                    j as f64 + 0.3 * (r() - 0.5) * (j > 0 && j < m) as u8 as f64,
                );
                pos.push([x, y, 0.3 * x - 0.2 * y]);
            }
        }
        let id = |i: usize, j: usize| (j * (m + 1) + i) as u32;
        let mut tris = Vec::new();
        for j in 0..m {
            for i in 0..m {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        Mesh::from_triangles(pos, tris).expect("grid")
    }

    #[test]
    fn weights_and_rotation_match_the_svd() {
        // Against the SVD form U diag(w²(s1), w²(s2)) Uᵀ, R = U Vᵀ (distortion::signed_svd2).
        let mut r = rng(21);
        let mut cases: Vec<[[f64; 2]; 2]> = (0..5000)
            .map(|_| {
                let k = 10f64.powf(4.0 * r() - 2.0);
                [
                    [k * (r() - 0.3), k * (r() - 0.5)],
                    [k * (r() - 0.5), k * (r() - 0.3)],
                ]
            })
            .filter(|j| j[0][0] * j[1][1] - j[0][1] * j[1][0] > 0.0)
            .collect();
        // Similarities (s1 = s2, the divided difference's limit) and near-isometries.
        cases.push([[1.0, 0.0], [0.0, 1.0]]);
        cases.push([[0.6, -0.8], [0.8, 0.6]]);
        cases.push([[2.0, -1e-9], [1e-9, 2.0]]);
        cases.push([[1.0 + 1e-12, 0.0], [0.0, 1.0]]);
        for j in cases {
            let svd = crate::distortion::signed_svd2(j);
            let (u, v) = (svd.u, svd.v);
            let w2 = svd.s.map(|s| (s + 1.0) * (s * s + 1.0) / (s * s * s));
            let (m, rot) = weights_and_rotation(j);
            for a in 0..2 {
                for b in 0..2 {
                    let want_m = u[a][0] * u[b][0] * w2[0] + u[a][1] * u[b][1] * w2[1];
                    let want_r = u[a][0] * v[b][0] + u[a][1] * v[b][1];
                    // 1e-9 relative to the largest weight: both are f64 closed forms; the SVD's
                    // angles lose ~1e-12 of relative accuracy where s1 ≈ s2.
                    assert!(
                        (m[a][b] - want_m).abs() <= 1e-9 * w2[0].max(w2[1]),
                        "{j:?}: M[{a}][{b}] {} vs {want_m}",
                        m[a][b]
                    );
                    assert!((rot[a][b] - want_r).abs() <= 1e-9, "{j:?}: R[{a}][{b}]");
                }
            }
        }
    }

    #[test]
    fn smallest_positive_root_matches_the_roots() {
        let mut r = rng(3);
        for _ in 0..2000 {
            let (a, b, c) = (r() * 4.0 - 2.0, r() * 4.0 - 2.0, r() * 2.0 + 1e-3);
            let got = smallest_positive_root(a, b, c);
            // Reference: the textbook formula (fine here: coefficients of order 1).
            let disc = b * b - 4.0 * a * c;
            let mut want = f64::INFINITY;
            if disc >= 0.0 {
                for x in [
                    (-b + disc.sqrt()) / (2.0 * a),
                    (-b - disc.sqrt()) / (2.0 * a),
                ] {
                    if x > 0.0 {
                        want = want.min(x);
                    }
                }
            }
            if want.is_finite() {
                // 1e-9 relative: both are O(1) roots computed in f64 from O(1) coefficients,
                // away from double roots except by chance.
                assert!(
                    (got - want).abs() <= 1e-9 * want.max(1.0),
                    "{a} {b} {c}: {got} vs {want}"
                );
            } else {
                assert!(got.is_infinite(), "{a} {b} {c}: {got}");
            }
        }
        // Linear case and a double root.
        assert_eq!(smallest_positive_root(0.0, -2.0, 1.0), 0.5);
        assert!((smallest_positive_root(1.0, -2.0, 1.0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn max_step_is_where_the_first_triangle_degenerates() {
        let mesh = planar_grid(6, 5);
        let p = Prepared::new(mesh);
        let uv: Vec<[f64; 2]> = p.mesh.positions.iter().map(|x| [x[0], x[1]]).collect();
        let mut r = rng(9);
        for _ in 0..20 {
            let d: Vec<[f64; 2]> = uv.iter().map(|_| [r() - 0.5, r() - 0.5]).collect();
            let a = max_step(&p.mesh.triangles, &uv, &d);
            assert!(a.is_finite() && a > 0.0);
            let at = |s: f64| -> Vec<[f64; 2]> {
                uv.iter()
                    .zip(&d)
                    .map(|(x, y)| [x[0] + s * y[0], x[1] + s * y[1]])
                    .collect()
            };
            // Just before α_max every triangle is positive, just after one is not (1e-9: the
            // root is accurate to ~1e-15 relative, far inside that margin).
            assert!(flipped(&p.mesh.triangles, &at(a * (1.0 - 1e-9))).is_none());
            assert!(flipped(&p.mesh.triangles, &at(a * (1.0 + 1e-9))).is_some());
        }
    }

    #[test]
    fn a_planar_mesh_comes_back_isometric() {
        let p = Prepared::new(planar_grid(8, 11));
        let start = start_map(&p).expect("start");
        let mut slim = Slim::new(
            &p,
            &start.uv,
            SlimOptions {
                iterations: 300,
                tol: 0.0,
            },
        )
        .expect("slim");
        let mut last = slim.energy();
        while let Some(s) = slim.step().expect("step") {
            assert!(s.energy <= last, "energy rose at {}", s.iteration);
            assert!(flipped(&p.mesh.triangles, slim.uv()).is_none());
            last = s.energy;
        }
        // The planar input is the unique minimiser up to a rigid motion (E = 4).
        // 1e-9: SLIM converges linearly near the optimum; 300 iterations take this grid far below.
        assert!(slim.energy() - 4.0 < 1e-9, "E = {}", slim.energy());
        let flat: Vec<[f64; 2]> = {
            // The input in its own plane, through an orthonormal basis of it.
            let e1 = glam::DVec3::new(1.0, 0.0, 0.3).normalize();
            let n = glam::DVec3::new(-0.3, 0.2, 1.0).normalize();
            let e2 = n.cross(e1);
            p.mesh
                .positions
                .iter()
                .map(|x| {
                    let v = glam::DVec3::from_array(*x);
                    [v.dot(e1), v.dot(e2)]
                })
                .collect()
        };
        let al = align(slim.uv(), &flat, Fit::Rigid);
        // Grid of side 8: 1e-6 absolute is 1e-7 of the size, what E − 4 < 1e-9 allows.
        assert!(al.max_deviation < 1e-6, "deviation {}", al.max_deviation);
    }

    #[test]
    fn bad_starts_and_degenerate_triangles_are_refused() {
        let p = Prepared::new(planar_grid(3, 2));
        let mut uv: Vec<[f64; 2]> = p.mesh.positions.iter().map(|x| [x[0], x[1]]).collect();
        uv[5] = [10.0, 10.0];
        let e = Slim::new(&p, &uv, SlimOptions::default())
            .err()
            .expect("flipped start");
        assert!(e.to_string().contains("not flip-free"), "{e}");
        let mut m = planar_grid(3, 2);
        m.positions[5] = m.positions[6]; // two triangles collapse.
        let q = Prepared::new(m);
        let start: Vec<[f64; 2]> = (0..q.mesh.num_vertices())
            .map(|i| [i as f64, 0.0])
            .collect();
        let e = Slim::new(&q, &start, SlimOptions::default())
            .err()
            .expect("degenerate");
        assert!(e.to_string().contains("zero area"), "{e}");
    }
}
