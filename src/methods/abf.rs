//! Angle based flattening: ABF++ (Sheffer, Lévy, Mogilnitsky and Bogomyakov 2005) and linear
//! ABF (Zayer, Lévy and Seidel 2007), with the angle-based LSCM reconstruction of ABF++.
//!
//! Imports `super::spec`, `super::options`, `super::lscm` (the pins), `geometry` (through
//! `super::Prepared`), `solve` and `error`; never `gpu`, `atlas` or the CLI.
//!
//! Unknowns: the corner angles `α` of every triangle. With `β` the 3D angles, scaled by
//! `2π / Σ β` around interior vertices (the "optimal angles" of ABF++), both minimise
//!
//! ```text
//! E(α) = Σ_c w_c (α_c − β_c)²,   w_c = 1 / β_c²,
//! ```
//!
//! subject to, for every triangle `t` and every interior vertex `v`,
//!
//! ```text
//! C_T(t) = α_t1 + α_t2 + α_t3 − π = 0                           (triangle)
//! C_P(v) = Σ_{c at v} α_c − 2π = 0                               (vertex, planarity)
//! C_L(v) = Σ_{c at v} ln sin α_next(c) − ln sin α_prev(c) = 0    (wheel, sine law)
//! ```
//!
//! where `next(c)` / `prev(c)` are the next / previous corners of `c`'s triangle.
//!
//! **ABF++** runs Lagrange–Newton iterations on `∇L = 0`, `L = E + λ·C`, in the reduced form of
//! the paper. With `H` the (diagonal) Hessian of `L` in `α`, `J = [J₁; J₂]` (triangle rows;
//! vertex rows) and `g = ∇_α L`, the Newton system
//!
//! ```text
//! H δα + J₁ᵀ δλ₁ + J₂ᵀ δλ₂ = −g,   J₁ δα = −C_T,   J₂ δα = −C_V
//! ```
//!
//! is reduced by eliminating `δα = H⁻¹(−g − J₁ᵀδλ₁ − J₂ᵀδλ₂)` (diagonal), then `δλ₁`
//! (`J₁H⁻¹J₁ᵀ` is diagonal: one triangle per row), leaving the SPD system in the `2 n_interior`
//! vertex multipliers
//!
//! ```text
//! (Σ_t J₂ₜ Mₜ J₂ₜᵀ) δλ₂ = Σ_t J₂ₜ qₜ + C_V,
//! Mₜ = Hₜ⁻¹ − Hₜ⁻¹𝟙𝟙ᵀHₜ⁻¹ / (𝟙ᵀHₜ⁻¹𝟙),   qₜ = −Hₜ⁻¹gₜ − Hₜ⁻¹𝟙 (−𝟙ᵀHₜ⁻¹gₜ + C_T(t)) / (𝟙ᵀHₜ⁻¹𝟙),
//! ```
//!
//! a sum of dense 6 × 6 blocks per triangle, solved by sparse Cholesky (symbolic analysis once,
//! numeric refactorisation per iteration). By default `H = 2 diag(w)`, the energy's Hessian, as
//! in the paper (an SQP step: quadratic convergence of the constraints, linear of the
//! gradient). The wheel constraint's second derivatives are diagonal too (`−λ/sin² α`), so
//! `exact_hessian: true` uses the Lagrangian's Hessian, floored at `w_c` to keep the reduced
//! system positive definite. Neither choice converges consistently faster (obtuse corners get
//! an indefinite exact Hessian and hit the floor), so the paper's is the default.
//!
//! **Linear ABF** linearises the sine law around `β` (`ln sin(β + e) ≈ ln sin β + cot β · e`)
//! and minimises `Σ w e²` over the corrections `e = α − β` subject to the (now linear)
//! constraints: exactly one step of the Newton iteration above from `α = β`, `λ = 0`, so it
//! is solved through the same reduced SPD system (one sparse Cholesky, not a KKT LU).
//!
//! Angles are kept in `[ANGLE_EPS, π − ANGLE_EPS]` (3D angles and iterates are clamped there),
//! as ABF implementations do, so `ln sin` and `cot` stay finite.
//!
//! **Reconstruction** ([`angles_to_uv`]) is the least-squares angle-based LSCM of ABF++, not a
//! greedy propagation: for each triangle and each corner `k` (corners `k, k+1, k+2`
//! counter-clockwise) the sine law and the angle at `k` give
//! `sin α_{k+2} (u_{k+2} − u_k) = sin α_{k+1} e^{i α_k} (u_{k+1} − u_k)`; the residuals of all
//! three relations of all triangles are minimised in least squares with two boundary vertices
//! pinned ([`default_pins`](super::lscm::default_pins)), by sparse Cholesky of the normal equations. The
//! sine-law ratio is multiplied out (no division by small sines) and the weights are 1, so
//! each residual is a length and larger triangles weigh more (roughly by area). The map is
//! then scaled about the first pin so its signed area equals the 3D area.

use faer::Mat;
use faer::sparse::SparseColMat;

use super::Prepared;
use super::lscm::TwoPins;
use super::options::UnwrapOptions;
use super::spec::{Ctx, Detail, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::{Cholesky, Reassembler, Triplets};
use std::f64::consts::PI;

/// Smallest angle (radians) an angle may take; angles are clamped to `[ANGLE_EPS, π − ANGLE_EPS]`.
pub const ANGLE_EPS: f64 = 1e-6;

const NONE: u32 = u32::MAX;

/// Options of [`abf_plus_plus`].
#[derive(Debug, Clone)]
pub struct AbfOptions {
    /// Newton iterations before giving up with [`Error::Solver`].
    pub max_iterations: usize,
    /// Converged when the largest constraint residual (radians) is at most `tol` …
    pub tol: f64,
    /// … and the largest entry of `H⁻¹ ∇_α L` (the angle change the gradient asks for,
    /// radians) is at most `grad_tol`.
    pub grad_tol: f64,
    /// Use the exact (diagonal) Hessian of the Lagrangian, floored at `w`, instead of the
    /// paper's `2w`.
    pub exact_hessian: bool,
}

impl Default for AbfOptions {
    fn default() -> Self {
        AbfOptions {
            max_iterations: 50,
            tol: 1e-10,
            grad_tol: 1e-10,
            exact_hessian: false,
        }
    }
}

/// An ABF result.
#[derive(Debug, Clone)]
pub struct Abf {
    /// UVs from [`angles_to_uv`], scaled to the 3D area.
    pub uv: Vec<[f64; 2]>,
    /// Corner angles, `angles[t][k]` at corner `k` of triangle `t`.
    pub angles: Vec<[f64; 3]>,
    /// Newton iterations (1 for linear ABF).
    pub iterations: usize,
    /// Largest absolute triangle, vertex or wheel residual of `angles` ([`constraint_residuals`]).
    pub constraint_residual: f64,
    /// `Σ w (α − β)²`.
    pub energy: f64,
}

/// Largest absolute residual of each constraint family.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstraintResiduals {
    /// `|α_t1 + α_t2 + α_t3 − π|` over triangles.
    pub triangle: f64,
    /// `|Σ α − 2π|` over interior vertices.
    pub vertex: f64,
    /// `|Σ ln sin α_next − ln sin α_prev|` over interior vertices.
    pub wheel: f64,
}

impl ConstraintResiduals {
    pub fn max(&self) -> f64 {
        self.triangle.max(self.vertex).max(self.wheel)
    }
}

/// Interior-vertex numbering: vertices used by a triangle and not on a boundary.
fn interior_index(p: &Prepared) -> (Vec<u32>, usize) {
    let nv = p.mesh.num_vertices();
    let mut used = vec![false; nv];
    for t in &p.mesh.triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut index = vec![NONE; nv];
    let mut n = 0;
    for v in 0..nv {
        if used[v] && !p.topo.on_boundary.get(v).copied().unwrap_or(true) {
            index[v] = n as u32;
            n += 1;
        }
    }
    (index, n)
}

/// Triangle residuals (`F`) and interleaved vertex / wheel residuals (`2 n_interior`).
fn constraints(
    tris: &[[u32; 3]],
    interior: &[u32],
    n_int: usize,
    a: &[[f64; 3]],
) -> (Vec<f64>, Vec<f64>) {
    let sines: Vec<[f64; 3]> = a.iter().map(|al| al.map(f64::sin)).collect();
    constraints_with_sines(tris, interior, n_int, a, &sines)
}

/// [`constraints`] given `sin α` of every corner.
fn constraints_with_sines(
    tris: &[[u32; 3]],
    interior: &[u32],
    n_int: usize,
    a: &[[f64; 3]],
    sines: &[[f64; 3]],
) -> (Vec<f64>, Vec<f64>) {
    let mut ct = Vec::with_capacity(tris.len());
    let mut cv = vec![0.0; 2 * n_int];
    for ((tri, al), sn) in tris.iter().zip(a).zip(sines) {
        ct.push(al[0] + al[1] + al[2] - PI);
        let ls = sn.map(f64::ln);
        for k in 0..3 {
            let i = interior[tri[k] as usize];
            if i != NONE {
                let i = i as usize;
                cv[2 * i] += al[k];
                cv[2 * i + 1] += ls[(k + 1) % 3] - ls[(k + 2) % 3];
            }
        }
    }
    for i in 0..n_int {
        cv[2 * i] -= 2.0 * PI;
    }
    (ct, cv)
}

fn max_abs(x: impl IntoIterator<Item = f64>) -> f64 {
    x.into_iter().fold(0.0, |m, v| {
        if v.is_nan() {
            f64::INFINITY
        } else {
            m.max(v.abs())
        }
    })
}

/// Residuals of the ABF constraints for `angles` (one `[f64; 3]` per triangle of `p.mesh`).
pub fn constraint_residuals(p: &Prepared, angles: &[[f64; 3]]) -> Result<ConstraintResiduals> {
    if angles.len() != p.mesh.num_triangles() {
        return Err(Error::Invalid(format!(
            "{} angle triples for {} triangles",
            angles.len(),
            p.mesh.num_triangles()
        )));
    }
    let (interior, n) = interior_index(p);
    let (ct, cv) = constraints(&p.mesh.triangles, &interior, n, angles);
    Ok(ConstraintResiduals {
        triangle: max_abs(ct),
        vertex: max_abs(cv.iter().step_by(2).copied()),
        wheel: max_abs(cv.iter().skip(1).step_by(2).copied()),
    })
}

/// The 3D corner angles, `atan2(|a × b|, a · b)`.
pub fn corner_angles_3d(p: &Prepared) -> Vec<[f64; 3]> {
    p.mesh
        .triangles
        .iter()
        .map(|t| {
            let x = t.map(|v| glam::DVec3::from_array(p.mesh.positions[v as usize]));
            let mut a = [0.0; 3];
            for k in 0..3 {
                let e1 = x[(k + 1) % 3] - x[k];
                let e2 = x[(k + 2) % 3] - x[k];
                a[k] = e1.cross(e2).length().atan2(e1.dot(e2));
            }
            a
        })
        .collect()
}

#[inline]
fn clamp_angle(x: f64) -> f64 {
    x.clamp(ANGLE_EPS, PI - ANGLE_EPS)
}

/// The problem data shared by ABF++ and linear ABF.
struct System {
    tris: Vec<[u32; 3]>,
    interior: Vec<u32>,
    n_int: usize,
    beta: Vec<[f64; 3]>,
    w: Vec<[f64; 3]>,
}

/// Gradient, Hessian diagonal and constraint values at one iterate.
struct Kkt {
    g: Vec<[f64; 3]>,
    h: Vec<[f64; 3]>,
    /// `cot α` of every corner (the wheel rows of `J₂`).
    cot: Vec<[f64; 3]>,
    ct: Vec<f64>,
    cv: Vec<f64>,
}

/// A Newton step.
struct Step {
    da: Vec<[f64; 3]>,
    dlt: Vec<f64>,
    dlv: Vec<f64>,
}

/// The reduced system's factor and assembly, kept across iterations.
struct Factor {
    chol: Option<Cholesky>,
    asm: Reassembler,
    /// Diagonal shift used when the first factorisation needed one.
    eps: f64,
}

impl Factor {
    fn new() -> Factor {
        Factor {
            chol: None,
            asm: Reassembler::new(true),
            eps: 0.0,
        }
    }
}

impl System {
    fn new(p: &Prepared) -> Result<System> {
        if p.topo.boundary_loops.is_empty() {
            return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
        }
        let (interior, n_int) = interior_index(p);
        let mut beta: Vec<[f64; 3]> = corner_angles_3d(p)
            .into_iter()
            .map(|a| a.map(clamp_angle))
            .collect();
        if beta.iter().flatten().any(|x| !x.is_finite()) {
            return Err(Error::Invalid("non-finite 3D angle".into()));
        }
        let tris = p.mesh.triangles.clone();
        // Optimal angles: scale the 3D angles around interior vertices to sum to 2π.
        let mut sum = vec![0.0; n_int];
        for (tri, b) in tris.iter().zip(&beta) {
            for k in 0..3 {
                let i = interior[tri[k] as usize];
                if i != NONE {
                    sum[i as usize] += b[k];
                }
            }
        }
        for (tri, b) in tris.iter().zip(beta.iter_mut()) {
            for k in 0..3 {
                let i = interior[tri[k] as usize];
                if i != NONE {
                    b[k] = clamp_angle(b[k] * (2.0 * PI / sum[i as usize]));
                }
            }
        }
        let w = beta.iter().map(|b| b.map(|x| 1.0 / (x * x))).collect();
        Ok(System {
            tris,
            interior,
            n_int,
            beta,
            w,
        })
    }

    fn energy(&self, a: &[[f64; 3]]) -> f64 {
        let mut e = 0.0;
        for ((al, b), w) in a.iter().zip(&self.beta).zip(&self.w) {
            for k in 0..3 {
                e += w[k] * (al[k] - b[k]).powi(2);
            }
        }
        e
    }

    /// Rows of `J₂` restricted to triangle `t`: `(row, coefficients on its 3 corners)`.
    fn rows(&self, t: usize, cot: [f64; 3]) -> ([(usize, [f64; 3]); 6], usize) {
        let mut rows = [(0usize, [0.0; 3]); 6];
        let mut n = 0;
        for k in 0..3 {
            let i = self.interior[self.tris[t][k] as usize];
            if i != NONE {
                let mut e = [0.0; 3];
                e[k] = 1.0;
                rows[n] = (2 * i as usize, e);
                let mut l = [0.0; 3];
                l[(k + 1) % 3] = cot[(k + 1) % 3];
                l[(k + 2) % 3] = -cot[(k + 2) % 3];
                rows[n + 1] = (2 * i as usize + 1, l);
                n += 2;
            }
        }
        (rows, n)
    }

    fn kkt(&self, a: &[[f64; 3]], lt: &[f64], lv: &[f64], exact: bool) -> Kkt {
        let sc: Vec<[(f64, f64); 3]> = a.iter().map(|al| al.map(f64::sin_cos)).collect();
        let sines: Vec<[f64; 3]> = sc.iter().map(|x| x.map(|(s, _)| s)).collect();
        let (ct, cv) = constraints_with_sines(&self.tris, &self.interior, self.n_int, a, &sines);
        let nt = self.tris.len();
        let mut g = Vec::with_capacity(nt);
        let mut h = Vec::with_capacity(nt);
        let mut cot = Vec::with_capacity(nt);
        for t in 0..nt {
            let iv = self.tris[t].map(|v| self.interior[v as usize]);
            let lp = |k: usize| {
                if iv[k] == NONE {
                    0.0
                } else {
                    lv[2 * iv[k] as usize]
                }
            };
            let ll = |k: usize| {
                if iv[k] == NONE {
                    0.0
                } else {
                    lv[2 * iv[k] as usize + 1]
                }
            };
            let (mut gt, mut ht) = ([0.0; 3], [0.0; 3]);
            for d in 0..3 {
                let (s, c) = sc[t][d];
                // Corner d is next(c) for the vertex at corner d+2, prev(c) for the one at d+1.
                let dl = ll((d + 2) % 3) - ll((d + 1) % 3);
                let w2 = 2.0 * self.w[t][d];
                gt[d] = w2 * (a[t][d] - self.beta[t][d]) + lt[t] + lp(d) + dl * c / s;
                ht[d] = if exact {
                    (w2 - dl / (s * s)).max(0.5 * w2)
                } else {
                    w2
                };
            }
            g.push(gt);
            h.push(ht);
            cot.push(sc[t].map(|(s, c)| c / s));
        }
        Kkt { g, h, cot, ct, cv }
    }

    /// The reduced system's solve and back-substitution.
    fn step(&self, k: &Kkt, fac: &mut Factor, refine: usize) -> Result<Step> {
        let nt = self.tris.len();
        let m = 2 * self.n_int;
        let trip = &mut fac.asm;
        trip.begin();
        let mut rhs = Mat::<f64>::zeros(m, 1);
        for r in 0..m {
            rhs[(r, 0)] = k.cv[r];
        }
        for t in 0..nt {
            let inv = k.h[t].map(|x| 1.0 / x);
            let s = inv[0] + inv[1] + inv[2];
            let ba = k.g[t].map(|x| -x);
            let b1 = -k.ct[t];
            let ib: f64 = (0..3).map(|d| inv[d] * ba[d]).sum();
            let q: [f64; 3] = std::array::from_fn(|d| inv[d] * ba[d] - inv[d] * (ib - b1) / s);
            let (rows, n) = self.rows(t, k.cot[t]);
            // Per row: H⁻¹ j and its sum 𝟙ᵀH⁻¹j.
            let mj: [[f64; 3]; 6] =
                std::array::from_fn(|r| std::array::from_fn(|d| inv[d] * rows[r].1[d]));
            let smj: [f64; 6] = std::array::from_fn(|r| mj[r][0] + mj[r][1] + mj[r][2]);
            for (a, (ra, ja)) in rows[..n].iter().enumerate() {
                for (b, (rb, jb)) in rows[..n].iter().enumerate() {
                    // jaᵀ M jb = Σ inv ja jb − (Σ inv ja)(Σ inv jb) / s.
                    let v = mj[a][0] * jb[0] + mj[a][1] * jb[1] + mj[a][2] * jb[2]
                        - smj[a] * smj[b] / s;
                    trip.push(*ra, *rb, v);
                }
                rhs[(*ra, 0)] += (0..3).map(|d| ja[d] * q[d]).sum::<f64>();
            }
        }
        if m > 0 {
            // Pushed every time (0 until a shift is needed): the same pattern each iteration.
            for r in 0..m {
                trip.push(r, r, fac.eps);
            }
            let mat = fac.asm.finish(m)?;
            match fac.chol.as_mut() {
                // Later iterations: the shift (if any) is in the pushed diagonal already.
                Some(c) => {
                    c.refactor(mat.as_ref())?;
                    c.solve_refined(mat.as_ref(), rhs.as_mut(), refine);
                }
                None => {
                    let mut first: SparseColMat<usize, f64> = mat.clone();
                    let (c, eps) = Cholesky::new_regularized(&mut first).map_err(|e| {
                        Error::Solver(format!(
                            "ABF reduced system is singular ({e}): dependent constraints?"
                        ))
                    })?;
                    c.solve_refined(first.as_ref(), rhs.as_mut(), refine);
                    fac.eps = eps;
                    fac.chol = Some(c);
                }
            }
        }
        let dlv: Vec<f64> = (0..m).map(|r| rhs[(r, 0)]).collect();
        let mut da = Vec::with_capacity(nt);
        let mut dlt = Vec::with_capacity(nt);
        for t in 0..nt {
            let inv = k.h[t].map(|x| 1.0 / x);
            let s = inv[0] + inv[1] + inv[2];
            let ba = k.g[t].map(|x| -x);
            let b1 = -k.ct[t];
            let (rows, n) = self.rows(t, k.cot[t]);
            // y = J₂ₜᵀ δλ₂.
            let mut y = [0.0; 3];
            for (r, j) in &rows[..n] {
                for d in 0..3 {
                    y[d] += j[d] * dlv[*r];
                }
            }
            let l1 = (0..3).map(|d| inv[d] * (ba[d] - y[d])).sum::<f64>() - b1;
            let l1 = l1 / s;
            dlt.push(l1);
            da.push(std::array::from_fn(|d| inv[d] * (ba[d] - l1 - y[d])));
        }
        if da.iter().flatten().any(|x: &f64| !x.is_finite()) {
            return Err(Error::Solver("ABF Newton step is not finite".into()));
        }
        Ok(Step { da, dlt, dlv })
    }
}

fn max_scaled_gradient(k: &Kkt) -> f64 {
    max_abs(
        k.g.iter()
            .zip(&k.h)
            .flat_map(|(g, h)| (0..3).map(move |d| g[d] / h[d])),
    )
}

/// The error of an ABF++ run that did not converge, located: at the smallest angle when some
/// angles sit at the lower bound (the iterates collapse triangles there), else at the interior
/// vertex (or triangle) with the largest constraint residual.
fn not_converged(
    p: &Prepared,
    s: &System,
    a: &[[f64; 3]],
    k: &Kkt,
    iterations: usize,
    res: f64,
    grad: f64,
) -> Error {
    // Corners driven to the bound (a 3D sliver's own angle may start there: not counted).
    let floor = 2.0 * ANGLE_EPS;
    let collapsed = |t: usize, j: usize| a[t][j] <= floor && s.beta[t][j] > floor;
    let corners = (0..a.len())
        .map(|t| (0..3).filter(|&j| collapsed(t, j)).count())
        .sum::<usize>();
    if corners > 0 {
        let smallest = |t: usize| {
            (0..3)
                .filter(|&j| collapsed(t, j))
                .fold(f64::INFINITY, |m, j| m.min(a[t][j]))
        };
        let t = (0..a.len())
            .min_by(|&i, &j| smallest(i).total_cmp(&smallest(j)))
            .unwrap_or(0);
        let kind = MeshErrorKind::AngleCollapse {
            corners,
            iterations,
        };
        return p.mesh.error_at_triangle(kind, t).into();
    }
    let at_max = |x: &[f64]| {
        (0..x.len())
            .max_by(|&i, &j| x[i].abs().total_cmp(&x[j].abs()))
            .map(|i| (i, x[i].abs()))
    };
    let place = match (at_max(&k.cv), at_max(&k.ct)) {
        (Some((r, cv)), ct) if ct.is_none_or(|(_, c)| cv >= c) => {
            let i = (r / 2) as u32;
            // An interior vertex is never a seam copy, so after `--cut` it keeps its input index.
            let v = s.interior.iter().position(|&x| x == i).unwrap_or(0);
            let line = p.mesh.vertex_line.get(v).copied().unwrap_or(0);
            let what = if r % 2 == 0 { "angle sum" } else { "wheel" };
            format!("largest at vertex {v} (line {line}), its {what} constraint")
        }
        (_, Some((t, _))) => {
            let f = p.mesh.tri_face.get(t).copied().unwrap_or(0) as usize;
            let line = p.mesh.face_line.get(f).copied().unwrap_or(0);
            format!("largest at face {f} (line {line}), its angle sum")
        }
        _ => String::new(),
    };
    Error::Solver(format!(
        "ABF++ did not converge in {iterations} iterations (constraint residual {res:.3e}, \
         {place}; gradient {grad:.3e})"
    ))
}

fn finish(p: &Prepared, s: &System, angles: Vec<[f64; 3]>, iterations: usize) -> Result<Abf> {
    let constraint_residual = constraint_residuals(p, &angles)?.max();
    let energy = s.energy(&angles);
    let uv = angles_to_uv(p, &angles, None)?;
    Ok(Abf {
        uv,
        angles,
        iterations,
        constraint_residual,
        energy,
    })
}

/// ABF++: Lagrange–Newton on the full nonlinear ABF problem with the reduced system (module
/// docs), starting from `α = β`, `λ = 0`, then [`angles_to_uv`].
pub fn abf_plus_plus(p: &Prepared, opts: &AbfOptions) -> Result<Abf> {
    let s = System::new(p)?;
    let nt = s.tris.len();
    let mut a = s.beta.clone();
    let mut lt = vec![0.0; nt];
    let mut lv = vec![0.0; 2 * s.n_int];
    let mut fac = Factor::new();
    let mut it = 0;
    loop {
        let k = s.kkt(&a, &lt, &lv, opts.exact_hessian);
        let res = max_abs(k.ct.iter().chain(&k.cv).copied());
        let grad = max_scaled_gradient(&k);
        if res <= opts.tol && grad <= opts.grad_tol {
            break;
        }
        if it >= opts.max_iterations {
            return Err(not_converged(p, &s, &a, &k, it, res, grad));
        }
        // No refinement of the reduced solve: the next Newton step corrects its error (on the
        // shared disks the iteration counts are those with one refinement step, and the
        // conformal energies agree to 1e-10).
        let st = s.step(&k, &mut fac, 0)?;
        for (al, d) in a.iter_mut().zip(&st.da) {
            for j in 0..3 {
                al[j] = clamp_angle(al[j] + d[j]);
            }
        }
        for (l, d) in lt.iter_mut().zip(&st.dlt) {
            *l += d;
        }
        for (l, d) in lv.iter_mut().zip(&st.dlv) {
            *l += d;
        }
        it += 1;
    }
    finish(p, &s, a, it)
}

/// Linear ABF: one solve of the linearised problem for `e = α − β` (module docs), clamped to
/// `[ANGLE_EPS, π − ANGLE_EPS]`, then [`angles_to_uv`]. The triangle and vertex constraints hold
/// exactly; the wheel constraint to first order only.
pub fn linear_abf(p: &Prepared) -> Result<Abf> {
    let s = System::new(p)?;
    let lt = vec![0.0; s.tris.len()];
    let lv = vec![0.0; 2 * s.n_int];
    let k = s.kkt(&s.beta, &lt, &lv, false);
    let st = s.step(&k, &mut Factor::new(), 2)?;
    let a: Vec<[f64; 3]> = s
        .beta
        .iter()
        .zip(&st.da)
        .map(|(b, d)| std::array::from_fn(|j| clamp_angle(b[j] + d[j])))
        .collect();
    finish(p, &s, a, 1)
}

/// UVs from corner angles by the least-squares angle-based LSCM (module docs): `pins.0` at
/// `(0, 0)`, `pins.1` on the positive `u` axis (default [`default_pins`](super::lscm::default_pins)), then scaled about
/// `pins.0` so the signed UV area equals the 3D area. Angles must lie in `(0, π)`.
pub fn angles_to_uv(
    p: &Prepared,
    angles: &[[f64; 3]],
    pins: Option<(u32, u32)>,
) -> Result<Vec<[f64; 2]>> {
    let n = p.mesh.num_vertices();
    if p.topo.boundary_loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    if angles.len() != p.mesh.num_triangles() {
        return Err(Error::Invalid(format!(
            "{} angle triples for {} triangles",
            angles.len(),
            p.mesh.num_triangles()
        )));
    }
    if let Some(t) = angles
        .iter()
        .position(|a| a.iter().any(|&x| !(x > 0.0 && x < PI)))
    {
        return Err(Error::Invalid(format!(
            "angles of triangle {t} are not all in (0, π): {:?}",
            angles[t]
        )));
    }
    let pins = TwoPins::new(p, pins, "angle-based LSCM")?;
    let layout = &pins.layout;
    let mut trip = Triplets::new(true);
    let mut rhs = Mat::<f64>::zeros(layout.free, 1);
    for (tri, al) in p.mesh.triangles.iter().zip(angles) {
        let sn = al.map(f64::sin);
        // The triangle's 6 × 6 block of the normal equations, over (u, v) of its corners 0, 1, 2:
        // the sum of the outer products of its six real residual rows.
        let mut block = [[0.0f64; 6]; 6];
        for k in 0..3 {
            let (k1, k2) = ((k + 1) % 3, (k + 2) % 3);
            // r = s₂ (u_{k2} − u_k) − z (u_{k1} − u_k), z = s₁ e^{iα_k}: coefficients on u_k,
            // u_{k1}, u_{k2} are (z − s₂, −z, s₂).
            let (zr, zi) = (sn[k1] * al[k].cos(), sn[k1] * al[k].sin());
            let coef = [(k, zr - sn[k2], zi), (k1, -zr, -zi), (k2, sn[k2], 0.0)];
            // Real rows of the complex residual: Re = Σ cr x − ci y, Im = Σ ci x + cr y.
            for part in 0..2 {
                let mut row = [0.0f64; 6];
                for &(c, cr, ci) in &coef {
                    row[2 * c] = if part == 0 { cr } else { ci };
                    row[2 * c + 1] = if part == 0 { -ci } else { cr };
                }
                for (bi, ri) in block.iter_mut().zip(row) {
                    for (b, rj) in bi.iter_mut().zip(row) {
                        *b += ri * rj;
                    }
                }
            }
        }
        let unknown = |i: usize| 2 * tri[i / 2] as usize + i % 2;
        for (i, bi) in block.iter().enumerate() {
            for (j, &b) in bi.iter().enumerate() {
                pins.add(unknown(i), unknown(j), b, &mut trip, &mut rhs);
            }
        }
    }
    let mut uv = pins.solve(&trip, rhs, n, "angle-based LSCM", p.vertex_order())?;
    let mut area = 0.0;
    for t in &p.mesh.triangles {
        let [p0, p1, p2] = t.map(|v| uv[v as usize]);
        area += 0.5 * ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]));
    }
    let area_3d = p.total_area();
    if !(area > 0.0) || !area.is_finite() {
        return Err(Error::Solver(format!(
            "angle-based LSCM gave a map of signed area {area:e}"
        )));
    }
    let f = (area_3d / area).sqrt();
    for x in uv.iter_mut() {
        x[0] *= f;
        x[1] *= f;
    }
    if uv.iter().any(|x| !x[0].is_finite() || !x[1].is_finite()) {
        return Err(Error::Solver(
            "angle-based LSCM produced a non-finite solution".into(),
        ));
    }
    Ok(uv)
}

/// ABF++ (`linear: false`) or linear ABF as a method.
pub struct AbfMethod {
    pub linear: bool,
}
pub static ABF: AbfMethod = AbfMethod { linear: false };
pub static LINEAR_ABF: AbfMethod = AbfMethod { linear: true };

impl MethodSpec for AbfMethod {
    fn name(&self) -> &'static str {
        if self.linear { "linear-abf" } else { "abf" }
    }
    fn help(&self) -> &'static str {
        if self.linear {
            "Linear ABF (Zayer, Lévy and Seidel 2007): one sparse solve for the angles"
        } else {
            "ABF++ (Sheffer et al. 2005), angles to UVs by angle-based LSCM"
        }
    }
    fn label(&self) -> &'static str {
        if self.linear { "linear ABF" } else { "ABF++" }
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs::default()
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    /// ABF++ hands over to linear ABF, linear ABF to LSCM (both angle-preserving).
    fn fallback(&self) -> Option<super::options::Method> {
        Some(if self.linear { super::options::Method::Lscm } else { super::options::Method::LinearAbf })
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let mut a = if self.linear {
            linear_abf(p)?
        } else {
            abf_plus_plus(p, &AbfOptions::default())?
        };
        // Where the reconstruction flips triangles (angles far from the 3D ones, as on sharp
        // cones), untangle towards the 3D triangles (the solved angles there are often at
        // their clamp, so their triangles are slivers, no target to aim at).
        let targets = super::untangle::targets_3d(p);
        let repair = super::untangle::untangle(p, &mut a.uv, &targets)?;
        ctx.solve_done();
        Ok(MethodOutput {
            flip_repair: (repair.flipped_before > 0).then_some(repair),
            uv: a.uv,
            iterations: a.iterations,
            energies: vec![a.energy],
            detail: Detail::ConstraintResidual(a.constraint_residual),
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{Fit, align, bbox_diagonal};
    use crate::distortion::metrics;
    use crate::mesh::Mesh;
    use crate::solve::SparseLu;
    use std::path::{Path, PathBuf};

    fn rng(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// An `n × n` grid with in-plane jitter of ±0.2 spacing and random diagonals, laid in a
    /// tilted plane of 3D (heights `z(x, y)` added when `bump`), with its 2D coordinates.
    fn grid_disk(n: usize, seed: u64, bump: bool) -> (Prepared, Vec<[f64; 2]>) {
        let mut r = rng(seed);
        let mut xy = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                let (mut x, mut y) = (i as f64, j as f64);
                if i > 0 && i < n {
                    x += 0.4 * (r() - 0.5);
                }
                if j > 0 && j < n {
                    y += 0.4 * (r() - 0.5);
                }
                xy.push([x, y]);
            }
        }
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                if r() < 0.5 {
                    tris.push([a, b, c]);
                    tris.push([a, c, d]);
                } else {
                    tris.push([a, b, d]);
                    tris.push([b, c, d]);
                }
            }
        }
        let e1 = glam::DVec3::new(1.0, 2.0, 0.5).normalize();
        let e2 = e1.cross(glam::DVec3::new(0.3, -1.0, 2.0)).normalize();
        let nrm = e1.cross(e2);
        let o = glam::DVec3::new(3.0, -1.0, 2.0);
        let pos = xy
            .iter()
            .map(|p| {
                let h = if bump {
                    0.3 * n as f64
                        * ((p[0] / n as f64) * 2.5).sin()
                        * ((p[1] / n as f64) * 2.0).cos()
                } else {
                    0.0
                };
                (o + p[0] * e1 + p[1] * e2 + h * nrm).to_array()
            })
            .collect();
        let mesh = Mesh::from_triangles(pos, tris).expect("valid grid");
        (Prepared::new(mesh), xy)
    }

    fn angles_2d(tris: &[[u32; 3]], xy: &[[f64; 2]]) -> Vec<[f64; 3]> {
        tris.iter()
            .map(|t| {
                let q = t.map(|v| xy[v as usize]);
                std::array::from_fn(|k| {
                    let (a, b, c) = (q[k], q[(k + 1) % 3], q[(k + 2) % 3]);
                    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
                    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
                })
            })
            .collect()
    }

    fn rel_dev(uv: &[[f64; 2]], xy: &[[f64; 2]]) -> f64 {
        align(uv, xy, Fit::Similarity).max_deviation / bbox_diagonal(xy)
    }

    #[test]
    fn planar_mesh_is_reproduced() {
        let (p, xy) = grid_disk(14, 3, false);
        // The grid's triangles are counter-clockwise in 2D (the jitter cannot fold them).
        assert!(
            angles_2d(&p.mesh.triangles, &xy)
                .iter()
                .flatten()
                .all(|&a| a > 0.0)
        );
        let abf = abf_plus_plus(&p, &AbfOptions::default()).unwrap();
        // β of a flat mesh satisfies every constraint up to rounding (~1e-15 < tol = 1e-10):
        // no Newton step is needed (one would be allowed if rounding in the 3D angles hit tol).
        assert!(abf.iterations <= 1, "{} iterations", abf.iterations);
        assert!(abf.constraint_residual < 1e-12);
        let lin = linear_abf(&p).unwrap();
        // The reconstruction from exact angles is exact: only rounding in the angles (1e-15)
        // and in the solve (condition ~ n² for the Laplacian-like system) remains, so a
        // deviation of 1e-8 of the diameter leaves many orders of margin while any wrong
        // angle or wrong orientation gives deviations of order 1.
        for (name, uv) in [("ABF++", &abf.uv), ("linear ABF", &lin.uv)] {
            let d = rel_dev(uv, &xy);
            assert!(d < 1e-8, "{name}: relative deviation {d:e}");
        }
    }

    #[test]
    fn reconstruction_from_exact_angles() {
        // Exact angles of a flat mesh given directly (not from 3D): the least-squares system
        // has a zero-residual solution, unique once pinned; 1e-9 of the diameter is far above
        // rounding and far below any error of a wrong relation (order 1).
        let (p, xy) = grid_disk(10, 11, true);
        let ang = angles_2d(&p.mesh.triangles, &xy);
        let uv = angles_to_uv(&p, &ang, None).unwrap();
        let d = rel_dev(&uv, &xy);
        assert!(d < 1e-9, "relative deviation {d:e}");
        // Explicit pins give the same shape; the first pin sits at the origin, the second on
        // the +u axis (exactly: pinned values scaled by a positive factor).
        let uv2 = angles_to_uv(&p, &ang, Some((0, 5))).unwrap();
        assert_eq!(uv2[0], [0.0, 0.0]);
        assert_eq!(uv2[5][1], 0.0);
        assert!(uv2[5][0] > 0.0);
        assert!(rel_dev(&uv2, &xy) < 1e-9);
        // Bad input is an error, not a panic.
        let mut bad = ang.clone();
        bad[3][1] = 0.0;
        assert!(matches!(
            angles_to_uv(&p, &bad, None),
            Err(Error::Invalid(_))
        ));
        assert!(angles_to_uv(&p, &ang[1..], None).is_err());
    }

    #[test]
    fn closed_mesh_is_a_typed_error() {
        let p = Prepared::new(crate::methods::tests::octahedron());
        let closed =
            |r: Result<_>| matches!(r, Err(Error::Mesh(ref e)) if e.kind == MeshErrorKind::Closed);
        assert!(closed(
            abf_plus_plus(&p, &AbfOptions::default()).map(|_| ())
        ));
        assert!(closed(linear_abf(&p).map(|_| ())));
        let ang = vec![[PI / 3.0; 3]; 8];
        assert!(closed(angles_to_uv(&p, &ang, None).map(|_| ())));
    }

    /// The full KKT system, assembled directly (no elimination) and solved by sparse LU.
    fn kkt_step_direct(s: &System, a: &[[f64; 3]], k: &Kkt) -> Vec<f64> {
        let nt = s.tris.len();
        let na = 3 * nt;
        let m = 2 * s.n_int;
        let n = na + nt + m;
        let mut trip = Triplets::new(false);
        let mut rhs = Mat::<f64>::zeros(n, 1);
        for t in 0..nt {
            let cot = a[t].map(|x| 1.0 / x.tan());
            for d in 0..3 {
                trip.push(3 * t + d, 3 * t + d, k.h[t][d]);
                rhs[(3 * t + d, 0)] = -k.g[t][d];
                trip.push(3 * t + d, na + t, 1.0);
                trip.push(na + t, 3 * t + d, 1.0);
            }
            rhs[(na + t, 0)] = -k.ct[t];
            let (rows, nr) = s.rows(t, cot);
            for (r, j) in &rows[..nr] {
                for d in 0..3 {
                    if j[d] != 0.0 {
                        trip.push(3 * t + d, na + nt + r, j[d]);
                        trip.push(na + nt + r, 3 * t + d, j[d]);
                    }
                }
            }
        }
        for r in 0..m {
            rhs[(na + nt + r, 0)] = -k.cv[r];
        }
        let lu = SparseLu::new(&trip.build(n).unwrap()).unwrap();
        lu.solve_in_place(rhs.as_mut());
        (0..n).map(|i| rhs[(i, 0)]).collect()
    }

    #[test]
    fn reduced_step_matches_the_full_kkt_system() {
        // A curved mesh, an iterate away from β and nonzero multipliers, so every term of the
        // gradient, of the exact Hessian and of the constraints is exercised. Both solves are
        // backward stable on a well-conditioned system of ~600 unknowns: 1e-9 relative to the
        // step is far above rounding, far below any missing or wrong term.
        let (p, _) = grid_disk(6, 5, true);
        let s = System::new(&p).unwrap();
        let mut r = rng(9);
        let a: Vec<[f64; 3]> = s
            .beta
            .iter()
            .map(|b| b.map(|x| x + 0.02 * (r() - 0.5)))
            .collect();
        let lt: Vec<f64> = (0..s.tris.len()).map(|_| r() - 0.5).collect();
        let lv: Vec<f64> = (0..2 * s.n_int).map(|_| 0.2 * (r() - 0.5)).collect();
        for exact in [true, false] {
            let k = s.kkt(&a, &lt, &lv, exact);
            let st = s.step(&k, &mut Factor::new(), 2).unwrap();
            let x = kkt_step_direct(&s, &a, &k);
            let ours: Vec<f64> = st
                .da
                .iter()
                .flatten()
                .copied()
                .chain(st.dlt.iter().copied())
                .chain(st.dlv.iter().copied())
                .collect();
            let scale = max_abs(x.iter().copied());
            let err = max_abs(ours.iter().zip(&x).map(|(u, v)| u - v));
            assert!(err <= 1e-9 * scale, "exact {exact}: {err:e} vs {scale:e}");
        }
    }

    #[test]
    fn curved_grid_converges_with_either_hessian() {
        // The paper's H = 2w (default) and the floored exact Hessian reach the same
        // constrained minimum, whose angles agree to the tolerances (1e-10 on residual and
        // gradient; 1e-7 allows for the conditioning of the minimiser in the angles).
        let (p, _) = grid_disk(12, 8, true);
        let a = abf_plus_plus(&p, &AbfOptions::default()).unwrap();
        let opts = AbfOptions {
            exact_hessian: true,
            max_iterations: 200,
            ..Default::default()
        };
        let b = abf_plus_plus(&p, &opts).unwrap();
        assert!(a.iterations >= 2, "a curved mesh needs Newton steps");
        let diff = max_abs(
            a.angles
                .iter()
                .flatten()
                .zip(b.angles.iter().flatten())
                .map(|(x, y)| x - y),
        );
        assert!(diff < 1e-7, "angles differ by {diff:e}");
        let r = constraint_residuals(&p, &a.angles).unwrap();
        assert!(r.max() <= 1e-10, "{r:?}");
        // Too few iterations is a typed error.
        let few = AbfOptions {
            max_iterations: 1,
            ..Default::default()
        };
        match abf_plus_plus(&p, &few) {
            // Not collapsing (no angle near the bound): located at the worst residual.
            Err(Error::Solver(m)) => assert!(m.contains("largest at "), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn collapsed_iterates_are_located_at_their_smallest_angle() {
        // Iterates with angles at the bound (as ABF++ leaves them on disks too curved for it)
        // give AngleCollapse at the triangle holding the smallest one.
        let (p, _) = grid_disk(6, 3, true);
        let mut s = System::new(&p).unwrap();
        let mut a = s.beta.clone();
        a[7] = [ANGLE_EPS, PI / 2.0, PI / 2.0 - ANGLE_EPS];
        a[3][1] = 1.5 * ANGLE_EPS;
        // A 3D sliver's angle at the bound from the start is not a collapse.
        s.beta[5][2] = ANGLE_EPS;
        a[5][2] = ANGLE_EPS;
        let k = s.kkt(&a, &vec![0.0; a.len()], &vec![0.0; 2 * s.n_int], false);
        match not_converged(&p, &s, &a, &k, 50, 1.0, 1.0) {
            Error::Mesh(e) => {
                assert_eq!(
                    e.kind,
                    MeshErrorKind::AngleCollapse {
                        corners: 2,
                        iterations: 50
                    }
                );
                assert_eq!(e.face, Some(p.mesh.tri_face[7] as usize));
            }
            e => panic!("{e:?}"),
        }
    }

    fn shared_dir() -> Option<PathBuf> {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/meshes"));
        if dir.is_dir() {
            return Some(dir.to_path_buf());
        }
        assert!(
            std::env::var("UNFOLD_REQUIRE_SHARED").as_deref() != Ok("1"),
            "{} is missing but UNFOLD_REQUIRE_SHARED=1",
            dir.display()
        );
        eprintln!("skipping: {} not found", dir.display());
        None
    }

    fn conformal(p: &Prepared, uv: &[[f64; 2]]) -> (f64, usize) {
        let m = metrics(&p.mesh, &p.topo, &p.frames, uv);
        (m.conformal, m.flipped)
    }

    /// LSCM scaled to the 3D area, for comparison.
    fn lscm_scaled(p: &Prepared) -> Vec<[f64; 2]> {
        let mut uv = super::super::lscm::lscm(p, None).unwrap().uv;
        let m = metrics(&p.mesh, &p.topo, &p.frames, &uv);
        let f = (m.area_3d / m.uv_area).sqrt();
        for x in uv.iter_mut() {
            x[0] *= f;
            x[1] *= f;
        }
        uv
    }

    fn check_disk(dir: &Path, name: &str, strict: bool, opts: &AbfOptions) -> String {
        let mesh = crate::mesh::io::load(&dir.join(name)).unwrap();
        let p = Prepared::new(mesh);
        let t0 = std::time::Instant::now();
        let abf = abf_plus_plus(&p, opts).unwrap();
        let t_abf = t0.elapsed().as_secs_f64();
        let t0 = std::time::Instant::now();
        let lin = linear_abf(&p).unwrap();
        let t_lin = t0.elapsed().as_secs_f64();
        // Converged to tol = 1e-10 on each residual; the requirement is 1e-8.
        let r = constraint_residuals(&p, &abf.angles).unwrap();
        assert!(r.max() <= 1e-8, "{name}: {r:?}");
        assert_eq!(abf.constraint_residual, r.max());
        // Linear ABF meets the linear constraints exactly (up to rounding: sums of a few
        // angles, 1e-12 is generous), the wheel only to first order.
        let rl = constraint_residuals(&p, &lin.angles).unwrap();
        assert!(rl.triangle <= 1e-12 && rl.vertex <= 1e-12, "{name}: {rl:?}");
        let (ca, fa) = conformal(&p, &abf.uv);
        let (cl, fl) = conformal(&p, &lin.uv);
        let (cs, fs) = conformal(&p, &lscm_scaled(&p));
        // Zayer et al. report linear ABF close to ABF++ at low distortion: 5%, plus an
        // absolute 1e-16 (|s1 − s2| ~ 1e-8) for flat meshes, whose energies are rounding
        // noise (~1e-23) where a relative bound means nothing.
        let within = ca > 0.01 || (cl - ca).abs() <= 0.05 * ca + 1e-16;
        if strict {
            assert!(within, "{name}: linear {cl:e} vs ABF++ {ca:e}");
        }
        format!(
            "| {name} | {} | {} | {:.1e} | {ca:.3e} | {cl:.3e}{} | {cs:.3e} | {fa}/{fl}/{fs} | {t_abf:.2} | {t_lin:.2} | {:.1e} |",
            p.mesh.num_triangles(),
            abf.iterations,
            r.max(),
            if within { "" } else { " (>5%)" },
            rl.wheel
        )
    }

    #[test]
    fn disk_meshes_converge() {
        let Some(dir) = shared_dir() else { return };
        for name in [
            "gc_cat_head.obj",
            "bff_hemisphere.obj",
            "c3d_alligator.obj",
            "bff_spothead.obj",
        ] {
            eprintln!("{}", check_disk(&dir, name, true, &AbfOptions::default()));
        }
    }

    /// All category-A meshes with timings (`cargo test --lib abf_report -- --ignored
    /// --nocapture`; `ABF_MESHES="a b"` picks meshes).
    #[test]
    #[ignore]
    fn abf_report() {
        let Some(dir) = shared_dir() else { return };
        eprintln!(
            "| mesh | faces | ABF++ it | residual | conf ABF++ | conf linABF | conf LSCM | flipped (ABF++/lin/LSCM) | t ABF++ s | t lin s | lin wheel res |"
        );
        let names = std::env::var("ABF_MESHES").unwrap_or_else(|_| {
            "gc_cat_head gp_bunny_tutte bff_hemisphere c3d_alligator bff_spothead bff_maze \
             os_demosthenes_lowres igl_camelhead wrapd_hilbert bff_face os_mountain graphite_violin"
                .into()
        });
        // ABF_EXACT_HESSIAN=1: the floored exact Hessian instead of the paper's H = 2w.
        let opts = AbfOptions {
            exact_hessian: std::env::var("ABF_EXACT_HESSIAN").as_deref() == Ok("1"),
            max_iterations: 500,
            ..Default::default()
        };
        for n in names.split_whitespace() {
            eprintln!("{}", check_disk(&dir, &format!("{n}.obj"), false, &opts));
        }
    }
}
