//! Boundary first flattening of a disk (Sawhney and Crane 2017): a conformal map from one
//! factorisation of the cotangent Laplacian's interior block, with the boundary's scale factor
//! given (`u = 0`: boundary lengths kept), or onto a circle or a polygon (the Neumann problem,
//! a second factorisation). The method itself is [`super::bff`].
//!
//! Imports `super::options`, `geometry` (through `super::Prepared`), `solve` and `error`;
//! never `gpu`, `atlas` or the CLI.
//!
//! With `A` the cotangent Laplacian (`A_ij = −½(cot α_ij + cot β_ij)`, positive semidefinite),
//! `Ω_i = 2π − Σθ` the angle defect of an interior vertex and `k_i = π − Σθ` the turning angle
//! of a boundary one, the flat metric `e^{2u} g` solves the Yamabe problem `A_II u_I = −Ω_I −
//! A_IB u_B`; its boundary turns by `k̃_B = k_B + (A u)_B` (Gauss–Bonnet: `Σ k̃ = 2π`), with
//! edges `l̃_ij = e^{(u_i + u_j)/2} l_ij`. The curve of those turning angles is closed by the
//! smallest change of the lengths in the norm `Σ Δl_j² / l_j`, and the interior follows by
//! harmonic extension, `A_II x_I = −A_IB x_B` for each coordinate.

use faer::Mat;

use super::Prepared;
use super::options::BffExtension;
use crate::error::{Error, MeshErrorKind, Result};
use crate::solve::cholesky::expand_order;
use crate::solve::{Cholesky, Layout, Triplets};

/// A boundary-first flattening.
#[derive(Debug, Clone)]
pub struct Bff {
    pub uv: Vec<[f64; 2]>,
    /// Log scale factor `u` of each vertex (the map multiplies lengths near it by `e^u`).
    pub scale: Vec<f64>,
}

/// `y = A x` over all vertices (the cotangent Laplacian, triangle by triangle).
fn laplacian_apply(p: &Prepared, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
            let c = 0.5 * p.cot.w[t][k];
            let d = c * (x[i] - x[j]);
            y[i] += d;
            y[j] -= d;
        }
    }
}

/// What BFF prescribes along the boundary (Sawhney and Crane 2017, §4.3–4.4).
#[derive(Debug, Clone, Copy)]
pub enum BffTarget<'a> {
    /// Log scale factors along `p.topo.boundary_loops[0]` (`None`: all 0, boundary lengths
    /// kept); the turning angles follow, `k̃ = k + (A u)_B`.
    Scale(Option<&'a [f64]>),
    /// A circle: turning angles `k̃_i = 2π ℓ̃_i / L̃` from the map's own dual boundary lengths
    /// `ℓ̃_i = (l̃_{i−1} + l̃_i)/2` (a fixed point of the Neumann problem), the boundary vertices
    /// on the circle at their arc length.
    Circle,
    /// A convex polygon whose corners are these boundary vertices (component indices), each
    /// turning by `2π / m` for `m` corners (four: a rectangle), straight between them.
    Polygon(&'a [u32]),
}

/// The boundary-first flattening of the disk `p` with the boundary's log scale factors
/// `boundary_scale` along `p.topo.boundary_loops[0]` (`None`: all 0, boundary lengths kept),
/// extended harmonically.
pub fn bff(p: &Prepared, boundary_scale: Option<&[f64]>) -> Result<Bff> {
    bff_to(
        p,
        BffTarget::Scale(boundary_scale),
        BffExtension::Harmonic,
        0.0,
    )
}

/// `A_FF + εI` of the cotangent Laplacian over the vertices not in `fixed` (`ε = shift`, 0 but
/// to reproduce the BFF program, which regularises by 1e-8), factorised once, with the solve
/// `(A_FF + εI) x_F = b_F − (A x̂)_F` for columns whose fixed values `x̂` are set.
pub(super) struct Restricted<'p> {
    p: &'p Prepared,
    used: &'p [bool],
    layout: Layout,
    m: faer::sparse::SparseColMat<usize, f64>,
    chol: Option<Cholesky>,
}

impl<'p> Restricted<'p> {
    pub(super) fn new(
        p: &'p Prepared,
        used: &'p [bool],
        fixed: impl IntoIterator<Item = usize>,
        shift: f64,
        what: &str,
    ) -> Result<Self> {
        let n = p.mesh.num_vertices();
        let layout = Layout::new(n, fixed);
        // Lower triangle; a vertex in no triangle gets a unit row (it stays at the origin).
        let mut trip = Triplets::new(true);
        for (t, tri) in p.mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
                let c = 0.5 * p.cot.w[t][k];
                for (a, b) in [(i, j), (j, i)] {
                    if let Some(r) = layout.get(a) {
                        trip.push(r, r, c);
                        if let Some(s) = layout.get(b) {
                            trip.push(r, s, -c);
                        }
                    }
                }
            }
        }
        for v in (0..n).filter(|&v| !used[v]) {
            if let Some(r) = layout.get(v) {
                trip.push(r, r, 1.0);
            }
        }
        if shift > 0.0 {
            for r in 0..layout.free {
                trip.push(r, r, shift);
            }
        }
        let mut m = trip.build(layout.free)?;
        let order = p
            .vertex_order()
            .map(|o| expand_order(o, 1, |v| layout.get(v)));
        let chol = if layout.free > 0 {
            Some(
                Cholesky::new_regularized_with(&mut m, order.as_deref())
                    .map_err(|e| Error::Solver(format!("BFF {what} Laplacian: {e}")))?
                    .0,
            )
        } else {
            None
        };
        Ok(Restricted {
            p,
            used,
            layout,
            m,
            chol,
        })
    }

    /// Overwrites the free entries of each column of `x` (its fixed ones set).
    pub(super) fn solve(&self, x: &mut [Vec<f64>], b: &[Vec<f64>]) {
        let (p, layout, n) = (self.p, &self.layout, self.p.mesh.num_vertices());
        let mut rhs = Mat::<f64>::zeros(layout.free, x.len());
        let mut ax = vec![0.0; n];
        for (c, xc) in x.iter_mut().enumerate() {
            for v in 0..n {
                if layout.get(v).is_some() {
                    xc[v] = 0.0;
                }
            }
            laplacian_apply(p, xc, &mut ax);
            for v in 0..n {
                if let Some(r) = layout.get(v) {
                    rhs[(r, c)] = if self.used[v] { b[c][v] - ax[v] } else { 0.0 };
                }
            }
        }
        if let Some(chol) = &self.chol {
            chol.solve_refined(self.m.as_ref(), rhs.as_mut(), 1);
        }
        for (c, xc) in x.iter_mut().enumerate() {
            for v in 0..n {
                if let Some(r) = layout.get(v) {
                    xc[v] = rhs[(r, c)];
                }
            }
        }
    }
}

/// The boundary-first flattening of the disk `p` onto `target`, extended inside by
/// `extension`; every Laplacian shifted by `shift·I` (0; the BFF program's 1e-8 reproduces its
/// maps, whose low modes the shift moves by about 1e-5 of the UV diagonal).
pub fn bff_to(p: &Prepared, target: BffTarget, extension: BffExtension, shift: f64) -> Result<Bff> {
    if !(shift.is_finite() && shift >= 0.0) {
        return Err(Error::Invalid(format!(
            "the BFF Laplacian shift must be finite and >= 0, got {shift}"
        )));
    }
    let boundary_scale = match target {
        BffTarget::Scale(s) => s,
        _ => None,
    };
    let n = p.mesh.num_vertices();
    let loops = &p.topo.boundary_loops;
    if loops.is_empty() {
        return Err(p.mesh.error_at_face(MeshErrorKind::Closed, 0).into());
    }
    if loops.len() != 1 || p.topo.components.len() != 1 {
        return Err(Error::Invalid(format!(
            "BFF maps a disk: this mesh has {} boundary loops and {} components",
            loops.len(),
            p.topo.components.len()
        )));
    }
    let bnd = &loops[0];
    if bnd.len() < 3 {
        return Err(Error::Invalid(format!(
            "BFF needs a boundary of at least 3 vertices; it has {}",
            bnd.len()
        )));
    }
    let ub: Vec<f64> = match boundary_scale {
        Some(s) if s.len() == bnd.len() && s.iter().all(|x| x.is_finite()) => s.to_vec(),
        Some(s) => {
            return Err(Error::Invalid(format!(
                "BFF boundary scale factors: {} finite values needed, {} given",
                bnd.len(),
                s.len()
            )));
        }
        None => vec![0.0; bnd.len()],
    };

    // Angle sums, defects and turning angles.
    let mut angle_sum = vec![0.0; n];
    for tri in &p.mesh.triangles {
        let x = tri.map(|v| glam::DVec3::from_array(p.mesh.positions[v as usize]));
        for k in 0..3 {
            let (a, b) = (x[(k + 1) % 3] - x[k], x[(k + 2) % 3] - x[k]);
            angle_sum[tri[k] as usize] += a.cross(b).length().atan2(a.dot(b));
        }
    }
    let mut used = vec![false; n];
    p.mesh
        .triangles
        .iter()
        .flatten()
        .for_each(|&v| used[v as usize] = true);
    let interior = Restricted::new(p, &used, bnd.iter().map(|&v| v as usize), shift, "interior")?;
    let dirichlet = |x: &mut [Vec<f64>], b: &[Vec<f64>]| interior.solve(x, b);

    // Yamabe: the flat metric's scale factors, and the boundary's turning angles k̃.
    let tau = std::f64::consts::TAU;
    let pi = std::f64::consts::PI;
    let nb = bnd.len();
    let omega: Vec<f64> = (0..n)
        .map(|v| if used[v] { angle_sum[v] - tau } else { 0.0 })
        .collect();
    let pos = |v: u32| glam::DVec3::from_array(p.mesh.positions[v as usize]);
    let lengths = |u: &[f64]| -> Vec<f64> {
        (0..nb)
            .map(|k| {
                let (i, j) = (bnd[k], bnd[(k + 1) % nb]);
                (pos(j) - pos(i)).length() * (0.5 * (u[i as usize] + u[j as usize])).exp()
            })
            .collect()
    };
    // The Neumann problems (a pinned boundary vertex fixes the constant, or the shift makes the
    // matrix regular) of the circle and polygon targets and of the conjugate extension.
    let neumann = if matches!(target, BffTarget::Scale(_)) && extension == BffExtension::Harmonic {
        None
    } else {
        let pin = (shift == 0.0).then_some(bnd[0] as usize);
        Some(Restricted::new(p, &used, pin, shift, "Neumann")?)
    };
    let (u, turning) = match (target, &neumann) {
        (BffTarget::Scale(_), _) | (_, None) => {
            let mut u = vec![vec![0.0; n]];
            for (k, &v) in bnd.iter().enumerate() {
                u[0][v as usize] = ub[k];
            }
            dirichlet(&mut u, std::slice::from_ref(&omega));
            let u = u.pop().unwrap_or_default();
            let mut au = vec![0.0; n];
            laplacian_apply(p, &u, &mut au);
            let turning: Vec<f64> = bnd
                .iter()
                .map(|&v| pi - angle_sum[v as usize] + au[v as usize])
                .collect();
            (u, turning)
        }
        (BffTarget::Circle | BffTarget::Polygon(_), Some(neumann)) => {
            // Neumann: A u = −Ω inside, (A u)_B = k̃ − k on the boundary; Σ k̃ = 2π makes it
            // solvable; the pinned vertex (u = 0) or the shift fixes the constant.
            let solve = |kt: &[f64]| -> Vec<f64> {
                let mut g = omega.clone();
                for (k, &v) in bnd.iter().enumerate() {
                    g[v as usize] = kt[k] - pi + angle_sum[v as usize];
                }
                let mut u = vec![vec![0.0; n]];
                neumann.solve(&mut u, std::slice::from_ref(&g));
                u.pop().unwrap_or_default()
            };
            match target {
                BffTarget::Polygon(corners) => {
                    let kt = polygon_turning(bnd, corners)?;
                    (solve(&kt), kt)
                }
                _ => {
                    // k̃ from the lengths of the last u, until k̃ settles (see CIRCLE_ITERATIONS).
                    let circle = |u: &[f64]| -> Vec<f64> {
                        let l = lengths(u);
                        let total: f64 = l.iter().sum();
                        (0..nb)
                            .map(|k| tau * 0.5 * (l[(k + nb - 1) % nb] + l[k]) / total)
                            .collect()
                    };
                    let mut kt = circle(&vec![0.0; n]);
                    let mut u = solve(&kt);
                    let mut last = f64::INFINITY;
                    for _ in 0..CIRCLE_ITERATIONS {
                        let next = circle(&u);
                        let change = next
                            .iter()
                            .zip(&kt)
                            .map(|(a, b)| (a - b).abs())
                            .fold(0.0, f64::max)
                            * nb as f64
                            / tau;
                        kt = next;
                        u = solve(&kt);
                        // Converged, or no longer contracting: what still changes is a drift
                        // along the disk's Möbius maps, which keep the boundary round.
                        if change < CIRCLE_TOL || change > 0.9 * last {
                            break;
                        }
                        last = change;
                    }
                    (u, kt)
                }
            }
        }
    };

    let len = lengths(&u);
    let mut xy = vec![vec![0.0; n], vec![0.0; n]];
    if let BffTarget::Circle = target {
        // On the circle of length L̃ at each vertex's arc length: the inscribed polygon turns by
        // exactly k̃ at every vertex.
        let total: f64 = len.iter().sum();
        let radius = total / tau;
        let mut arc = 0.0;
        for k in 0..nb {
            let v = bnd[k] as usize;
            let th = tau * arc / total;
            xy[0][v] = radius * th.sin();
            xy[1][v] = radius * (1.0 - th.cos());
            arc += len[k];
        }
    } else {
        close_curve(bnd, &len, &turning, &mut xy)?;
    }

    // Harmonic extension of both coordinates; with `Conjugate`, `y` replaced by the conjugate
    // of `x` (its boundary flux the tangential change of `x`).
    let zero = vec![0.0; n];
    dirichlet(&mut xy, &[zero.clone(), zero]);
    if let (BffExtension::Conjugate, Some(neumann)) = (extension, &neumann) {
        let mut h = vec![0.0; n];
        for k in 0..nb {
            let (prev, next) = (bnd[(k + nb - 1) % nb] as usize, bnd[(k + 1) % nb] as usize);
            h[bnd[k] as usize] = 0.5 * (xy[0][next] - xy[0][prev]);
        }
        let mut y = vec![vec![0.0; n]];
        neumann.solve(&mut y, std::slice::from_ref(&h));
        xy[1] = y.pop().unwrap_or_default();
    }
    let mut uv: Vec<[f64; 2]> = (0..n).map(|v| [xy[0][v], xy[1][v]]).collect();
    // The boundary runs with the triangles' orientation, so the map comes out positive; a
    // mesh wound clockwise throughout gives a mirrored curve, turned back here.
    let signed: f64 = p
        .mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| uv[v as usize]);
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        })
        .sum();
    if signed < 0.0 {
        uv.iter_mut().for_each(|q| q[1] = -q[1]);
    }
    if uv.iter().any(|q| !q[0].is_finite() || !q[1].is_finite()) || u.iter().any(|x| !x.is_finite())
    {
        return Err(Error::Solver("BFF produced a non-finite map".into()));
    }
    Ok(Bff { uv, scale: u })
}

/// Fixed-point rounds of the circle target at most, each one solve. The circle's solutions
/// form a family (the disk's Möbius maps), along which the rounds drift once they stop
/// contracting: they stop then (10–20 rounds on the corpus disks, the turning angles settled
/// to 1e-4 to 1e-3 of their mean), or once no turning angle changes by `CIRCLE_TOL` of the mean
/// `2π / n_B`.
const CIRCLE_ITERATIONS: usize = 50;
const CIRCLE_TOL: f64 = 1e-9;

/// The turning angles of a convex polygon with `corners` (vertices of the loop `bnd`): `2π/m`
/// at each of the `m` corners, 0 elsewhere.
fn polygon_turning(bnd: &[u32], corners: &[u32]) -> Result<Vec<f64>> {
    let mut kt = vec![0.0; bnd.len()];
    let m = corners.len();
    if m < 3 {
        return Err(Error::Invalid(format!(
            "a BFF polygon needs at least 3 corners; {m} given"
        )));
    }
    for &c in corners {
        let k = bnd.iter().position(|&v| v == c).ok_or_else(|| {
            Error::Invalid(format!("BFF polygon corner {c} is not a boundary vertex"))
        })?;
        if kt[k] != 0.0 {
            return Err(Error::Invalid(format!(
                "BFF polygon corner {c} is given twice"
            )));
        }
        kt[k] = std::f64::consts::TAU / m as f64;
    }
    Ok(kt)
}

/// Lays out the boundary curve of edge lengths `len` turning by `turning[k]` at `bnd[k]`,
/// closed by the smallest change of the lengths: minimise `Σ (l*_j − l_j)² / l_j` subject to
/// `Σ l*_j T_j = 0`, i.e. `l* = l + diag(l) Tᵀ λ` with `(T diag(l) Tᵀ) λ = −T l`.
fn close_curve(bnd: &[u32], len: &[f64], turning: &[f64], xy: &mut [Vec<f64>]) -> Result<()> {
    let nb = bnd.len();
    let mut tangent = Vec::with_capacity(nb);
    let mut phi = 0.0;
    for (k, kt) in turning.iter().enumerate() {
        if k > 0 {
            phi += kt;
        }
        tangent.push([phi.cos(), phi.sin()]);
    }
    let (mut g, mut r) = ([[0.0; 2]; 2], [0.0; 2]);
    for (l, t) in len.iter().zip(&tangent) {
        for a in 0..2 {
            r[a] -= l * t[a];
            for b in 0..2 {
                g[a][b] += l * t[a] * t[b];
            }
        }
    }
    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    if !(det.abs() > 1e-300) {
        return Err(Error::Solver(
            "BFF: the boundary curve cannot be closed (its tangents are parallel)".into(),
        ));
    }
    let lam = [
        (g[1][1] * r[0] - g[0][1] * r[1]) / det,
        (g[0][0] * r[1] - g[1][0] * r[0]) / det,
    ];
    let mut at = [0.0; 2];
    for k in 0..nb {
        let t = tangent[k];
        let l = len[k] * (1.0 + t[0] * lam[0] + t[1] * lam[1]);
        if !(l > 0.0) {
            return Err(Error::Solver(format!(
                "BFF: closing the boundary curve makes boundary edge {k} non-positive"
            )));
        }
        let v = bnd[k] as usize;
        xy[0][v] = at[0];
        xy[1][v] = at[1];
        at = [at[0] + l * t[0], at[1] + l * t[1]];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::methods::tests::hex_disk;

    /// A planar disk, unevenly sampled, is its own flattening: lengths kept to rounding.
    #[test]
    fn a_planar_disk_comes_back_as_it_was() {
        let (pts, tris) = hex_disk(8);
        let pos: Vec<[f64; 3]> = pts
            .iter()
            .map(|q| {
                let s = 1.0 + 0.3 * q[0] * q[0];
                [s * q[0] + 0.1 * q[1] * q[1], q[1], 0.0]
            })
            .collect();
        let p = Prepared::new(Mesh::from_triangles(pos.clone(), tris.clone()).unwrap());
        // With the conjugate extension too: `y` is the discrete conjugate of `x` exactly on a
        // flat mesh (the cotangent flux of a linear function through a boundary vertex's dual
        // cell is half the change of its conjugate across the two boundary edges).
        for extension in [BffExtension::Harmonic, BffExtension::Conjugate] {
            let b = bff_to(&p, BffTarget::Scale(None), extension, 0.0).unwrap();
            let mut worst = 0.0f64;
            for t in &tris {
                for k in 0..3 {
                    let (i, j) = (t[k] as usize, t[(k + 1) % 3] as usize);
                    let l3 = crate::geometry::dist3(pos[i], pos[j]);
                    let l2 = ((b.uv[i][0] - b.uv[j][0]).powi(2)
                        + (b.uv[i][1] - b.uv[j][1]).powi(2))
                    .sqrt();
                    worst = worst.max((l2 - l3).abs() / l3);
                }
            }
            assert!(
                worst < 1e-9,
                "{extension:?}: relative length error {worst:e}"
            );
            assert!(b.scale.iter().all(|u| u.abs() < 1e-9));
        }
    }

    /// A hemisphere's conformal flattening with its boundary length kept is the stereographic
    /// projection scaled by `cos²(θ₀/2)`: `u(θ) = 2 ln(cos(θ₀/2) / cos(θ/2))` at polar angle
    /// `θ` (θ₀ = π/2 at the boundary; `u = ln ½` at the pole).
    #[test]
    fn a_hemisphere_gets_the_stereographic_scale_factor() {
        let t0 = std::f64::consts::FRAC_PI_2;
        let (pos, tris) = hemisphere(24);
        let p = Prepared::new(Mesh::from_triangles(pos.clone(), tris.clone()).unwrap());
        let b = bff(&p, None).unwrap();
        let mut worst = 0.0f64;
        for (v, x) in pos.iter().enumerate() {
            let th = x[2].clamp(-1.0, 1.0).acos();
            let want = 2.0 * ((t0 / 2.0).cos() / (th / 2.0).cos()).ln();
            worst = worst.max((b.scale[v] - want).abs());
        }
        assert!(worst < 2e-3, "scale factor off by {worst}");
        // Boundary lengths kept: the curve's total length is the equator's.
        let bnd = &p.topo.boundary_loops[0];
        let total: f64 = (0..bnd.len())
            .map(|k| {
                let (i, j) = (bnd[k] as usize, bnd[(k + 1) % bnd.len()] as usize);
                ((b.uv[i][0] - b.uv[j][0]).powi(2) + (b.uv[i][1] - b.uv[j][1]).powi(2)).sqrt()
            })
            .sum();
        let want: f64 = (0..bnd.len())
            .map(|k| {
                crate::geometry::dist3(pos[bnd[k] as usize], pos[bnd[(k + 1) % bnd.len()] as usize])
            })
            .sum();
        assert!((total / want - 1.0).abs() < 1e-6, "{total} {want}");
        // Every triangle positive.
        for t in &tris {
            let [a, c, d] = t.map(|v| b.uv[v as usize]);
            assert!((c[0] - a[0]) * (d[1] - a[1]) - (c[1] - a[1]) * (d[0] - a[0]) > 0.0);
        }
    }

    /// `hex_disk(rings)` lifted onto the unit hemisphere (polar angle `θ = r π/2`).
    fn hemisphere(rings: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let (pts, tris) = hex_disk(rings);
        let pos = pts
            .iter()
            .map(|q| {
                let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
                let th = r * std::f64::consts::FRAC_PI_2;
                let (c, s) = if r > 0.0 {
                    (q[0] / r, q[1] / r)
                } else {
                    (1.0, 0.0)
                };
                [th.sin() * c, th.sin() * s, th.cos()]
            })
            .collect();
        (pos, tris)
    }

    fn flips(tris: &[[u32; 3]], uv: &[[f64; 2]]) -> usize {
        tris.iter()
            .filter(|t| {
                let [a, c, d] = t.map(|v| uv[v as usize]);
                (c[0] - a[0]) * (d[1] - a[1]) - (c[1] - a[1]) * (d[0] - a[0]) <= 0.0
            })
            .count()
    }

    /// A flat disk bounded by a regular polygon is already a circle, and a polygon with every
    /// boundary vertex a corner: both targets give it back up to a similarity (every edge
    /// scaled by one factor).
    #[test]
    fn a_flat_round_disk_is_its_own_circle_and_polygon() {
        let rings = 8;
        let (pts, tris) = hex_disk(rings);
        // Interior vertices moved, the boundary ring (radius 1) kept.
        let pos: Vec<[f64; 3]> = pts
            .iter()
            .map(|q| {
                let r2 = q[0] * q[0] + q[1] * q[1];
                let w = 0.15 * (1.0 - r2);
                [q[0] + w * q[1], q[1] - 0.5 * w * q[0], 0.0]
            })
            .collect();
        let p = Prepared::new(Mesh::from_triangles(pos.clone(), tris.clone()).unwrap());
        let bnd = p.topo.boundary_loops[0].clone();
        for target in [BffTarget::Circle, BffTarget::Polygon(&bnd)] {
            let b = bff_to(&p, target, BffExtension::Harmonic, 0.0).unwrap();
            let ratio = |i: usize, j: usize| {
                let l2 =
                    ((b.uv[i][0] - b.uv[j][0]).powi(2) + (b.uv[i][1] - b.uv[j][1]).powi(2)).sqrt();
                l2 / crate::geometry::dist3(pos[i], pos[j])
            };
            let s0 = ratio(tris[0][0] as usize, tris[0][1] as usize);
            let mut worst = 0.0f64;
            for t in &tris {
                for k in 0..3 {
                    let r = ratio(t[k] as usize, t[(k + 1) % 3] as usize);
                    worst = worst.max((r / s0 - 1.0).abs());
                }
            }
            assert!(worst < 1e-9, "{target:?}: edge scale varies by {worst:e}");
            assert_eq!(flips(&tris, &b.uv), 0);
        }
    }

    /// The hemisphere onto a circle: the boundary on a circle, and the scale factor the
    /// stereographic one up to a constant (the hemisphere's conformal maps onto a disk are its
    /// stereographic projection up to a Möbius map of the disk; by symmetry a scaling).
    #[test]
    fn a_hemisphere_onto_a_circle_is_stereographic() {
        let (pos, tris) = hemisphere(24);
        let p = Prepared::new(Mesh::from_triangles(pos.clone(), tris.clone()).unwrap());
        let b = bff_to(&p, BffTarget::Circle, BffExtension::Harmonic, 0.0).unwrap();
        let bnd = &p.topo.boundary_loops[0];
        let c = bnd.iter().fold([0.0, 0.0], |a, &v| {
            let q = b.uv[v as usize];
            [
                a[0] + q[0] / bnd.len() as f64,
                a[1] + q[1] / bnd.len() as f64,
            ]
        });
        let r: Vec<f64> = bnd
            .iter()
            .map(|&v| {
                ((b.uv[v as usize][0] - c[0]).powi(2) + (b.uv[v as usize][1] - c[1]).powi(2)).sqrt()
            })
            .collect();
        let (lo, hi) = r
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi / lo - 1.0 < 1e-9, "boundary radii {lo} to {hi}");
        let stereo = |x: &[f64; 3]| -2.0 * ((x[2].clamp(-1.0, 1.0).acos() / 2.0).cos()).ln();
        let shift = b.scale[0] - stereo(&pos[0]);
        let worst = pos
            .iter()
            .enumerate()
            .map(|(v, x)| (b.scale[v] - stereo(x) - shift).abs())
            .fold(0.0, f64::max);
        assert!(worst < 2e-3, "scale factor off by {worst}");
        assert_eq!(flips(&tris, &b.uv), 0);
    }

    /// Four corners a quarter of the boundary apart: a rectangle (right angles, straight
    /// sides; by the hemisphere's symmetry a square).
    #[test]
    fn four_corners_make_a_rectangle() {
        let (pos, tris) = hemisphere(16);
        let p = Prepared::new(Mesh::from_triangles(pos, tris.clone()).unwrap());
        let bnd = p.topo.boundary_loops[0].clone();
        let nb = bnd.len();
        let at: Vec<usize> = (0..4).map(|k| k * nb / 4).collect();
        let corners: Vec<u32> = at.iter().map(|&k| bnd[k]).collect();
        let b = bff_to(
            &p,
            BffTarget::Polygon(&corners),
            BffExtension::Harmonic,
            0.0,
        )
        .unwrap();
        let q = |k: usize| b.uv[bnd[k % nb] as usize];
        let side = |a: [f64; 2], c: [f64; 2]| [c[0] - a[0], c[1] - a[1]];
        let norm = |d: [f64; 2]| (d[0] * d[0] + d[1] * d[1]).sqrt();
        let mut sides = Vec::new();
        for s in 0..4 {
            let (k0, k1) = (at[s], if s == 3 { nb } else { at[s + 1] });
            let d = side(q(k0), q(k1));
            sides.push(norm(d));
            // Every boundary vertex between two corners on the straight side.
            for k in k0..=k1 {
                let e = side(q(k0), q(k));
                assert!((d[0] * e[1] - d[1] * e[0]).abs() / norm(d) < 1e-9 * norm(d));
            }
            let e = side(
                q(k1),
                q(if s == 3 {
                    at[1] + nb
                } else if s == 2 {
                    nb
                } else {
                    at[s + 2]
                }),
            );
            assert!(
                (d[0] * e[0] + d[1] * e[1]).abs() < 1e-9 * norm(d) * norm(e),
                "corner {s}"
            );
        }
        let (lo, hi) = sides
            .iter()
            .fold((f64::MAX, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
        assert!(hi / lo - 1.0 < 1e-6, "sides {sides:?}");
        assert_eq!(flips(&tris, &b.uv), 0);
        // Too few corners, or one off the boundary: refused.
        assert!(
            bff_to(
                &p,
                BffTarget::Polygon(&corners[..2]),
                BffExtension::Harmonic,
                0.0
            )
            .is_err()
        );
        assert!(
            bff_to(
                &p,
                BffTarget::Polygon(&[0, corners[1], corners[2]]),
                BffExtension::Harmonic,
                0.0
            )
            .is_err()
        );
    }

    #[test]
    fn refuses_what_is_not_a_disk() {
        let p = Prepared::new(crate::methods::tests::octahedron());
        assert!(bff(&p, None).is_err());
        let (pts, tris) = hex_disk(3);
        let pos: Vec<[f64; 3]> = pts.iter().map(|q| [q[0], q[1], 0.0]).collect();
        let p = Prepared::new(Mesh::from_triangles(pos, tris).unwrap());
        let bad = vec![0.0; 3];
        assert!(bff(&p, Some(&bad)).is_err());
        for shift in [-1.0, f64::NAN] {
            assert!(bff_to(&p, BffTarget::Scale(None), BffExtension::Harmonic, shift).is_err());
        }
    }
}
