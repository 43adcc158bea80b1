//! Boundary first flattening of a disk (Sawhney and Crane 2017): a conformal map from one
//! factorisation of the cotangent Laplacian's interior block, with the boundary's scale factor
//! given (`u = 0`: boundary lengths kept).
//!
//! Imports `super::{spec, options}`, `geometry` (through `super::Prepared`), `solve` and
//! `error`; never `gpu`, `atlas` or the CLI.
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
use super::options::UnwrapOptions;
use super::spec::{Ctx, MethodOutput, MethodSpec, Needs, ReportedEnergy};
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

/// The boundary-first flattening of the disk `p` with the boundary's log scale factors
/// `boundary_scale` along `p.topo.boundary_loops[0]` (`None`: all 0, boundary lengths kept).
pub fn bff(p: &Prepared, boundary_scale: Option<&[f64]>) -> Result<Bff> {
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
    let layout = Layout::new(n, bnd.iter().map(|&v| v as usize));
    let mut used = vec![false; n];
    p.mesh.triangles.iter().flatten().for_each(|&v| used[v as usize] = true);

    // A_II, lower triangle; a vertex in no triangle gets a unit row (it stays at the origin).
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
    let mut m = trip.build(layout.free)?;
    let order = p
        .vertex_order()
        .map(|o| expand_order(o, 1, |v| layout.get(v)));
    let chol = if layout.free > 0 {
        Some(
            Cholesky::new_regularized_with(&mut m, order.as_deref())
                .map_err(|e| Error::Solver(format!("BFF interior Laplacian: {e}")))?
                .0,
        )
    } else {
        None
    };
    // Solves A_II x_I = b_I − (A x̂)_I for the columns of `x` (boundary values set, interior
    // overwritten).
    let dirichlet = |x: &mut [Vec<f64>], b: &[Vec<f64>]| {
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
                    rhs[(r, c)] = if used[v] { b[c][v] - ax[v] } else { 0.0 };
                }
            }
        }
        if let Some(chol) = &chol {
            chol.solve_refined(m.as_ref(), rhs.as_mut(), 1);
        }
        for (c, xc) in x.iter_mut().enumerate() {
            for v in 0..n {
                if let Some(r) = layout.get(v) {
                    xc[v] = rhs[(r, c)];
                }
            }
        }
    };

    // Yamabe: the flat metric's scale factors.
    let tau = std::f64::consts::TAU;
    let mut u = vec![vec![0.0; n]];
    for (k, &v) in bnd.iter().enumerate() {
        u[0][v as usize] = ub[k];
    }
    let omega: Vec<f64> = (0..n)
        .map(|v| if used[v] { angle_sum[v] - tau } else { 0.0 })
        .collect();
    dirichlet(&mut u, std::slice::from_ref(&omega));
    let u = u.pop().unwrap_or_default();
    let mut au = vec![0.0; n];
    laplacian_apply(p, &u, &mut au);

    // The boundary curve: turning angles k̃, lengths l̃, closed by the smallest length change.
    let nb = bnd.len();
    let pos = |v: u32| glam::DVec3::from_array(p.mesh.positions[v as usize]);
    let mut len = Vec::with_capacity(nb);
    let mut tangent = Vec::with_capacity(nb);
    let mut phi = 0.0;
    for k in 0..nb {
        let (i, j) = (bnd[k], bnd[(k + 1) % nb]);
        if k > 0 {
            let v = i as usize;
            phi += std::f64::consts::PI - angle_sum[v] + au[v];
        }
        let l = (pos(j) - pos(i)).length() * (0.5 * (u[i as usize] + u[j as usize])).exp();
        len.push(l);
        tangent.push([phi.cos(), phi.sin()]);
    }
    // Minimise Σ (l*_j − l_j)² / l_j subject to Σ l*_j T_j = 0: l* = l + diag(l) Tᵀ λ with
    // (T diag(l) Tᵀ) λ = −T l.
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
    let mut xy = vec![vec![0.0; n], vec![0.0; n]];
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

    // Harmonic extension of both coordinates.
    let zero = vec![0.0; n];
    dirichlet(&mut xy, &[zero.clone(), zero]);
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

/// BFF as a method.
pub struct BffMethod;
pub static BFF: BffMethod = BffMethod;

impl MethodSpec for BffMethod {
    fn name(&self) -> &'static str {
        "bff"
    }
    fn help(&self) -> &'static str {
        "Boundary first flattening (Sawhney and Crane 2017): conformal, boundary lengths kept; closed genus-0 meshes through cones"
    }
    fn label(&self) -> &'static str {
        "BFF"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs {
            one_boundary_loop: true,
            closed_too: true,
            ..Needs::default()
        }
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Conformal
    }
    /// Free-boundary conformal too.
    fn fallback(&self) -> Option<super::options::Method> {
        Some(super::options::Method::Lscm)
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        if p.topo.boundary_loops.is_empty() {
            // A closed component: through cones ([`super::bff_cones`]).
            let o = &ctx.opts.orbifold;
            let c = super::bff_cones::bff_cones(p, &o.cones, o.max_cones, o.area_target)?;
            ctx.solve_done();
            return Ok(MethodOutput {
                uv: c.uv,
                cut: Some(c.cut),
                orbifold: Some(c.report),
                ..Default::default()
            });
        }
        let b = bff(p, None)?;
        ctx.solve_done();
        Ok(MethodOutput {
            uv: b.uv,
            ..Default::default()
        })
    }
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
        let b = bff(&p, None).unwrap();
        let mut worst = 0.0f64;
        for t in &tris {
            for k in 0..3 {
                let (i, j) = (t[k] as usize, t[(k + 1) % 3] as usize);
                let l3 = crate::geometry::dist3(pos[i], pos[j]);
                let l2 = ((b.uv[i][0] - b.uv[j][0]).powi(2) + (b.uv[i][1] - b.uv[j][1]).powi(2))
                    .sqrt();
                worst = worst.max((l2 - l3).abs() / l3);
            }
        }
        assert!(worst < 1e-9, "relative length error {worst:e}");
        assert!(b.scale.iter().all(|u| u.abs() < 1e-9));
    }

    /// A hemisphere's conformal flattening with its boundary length kept is the stereographic
    /// projection scaled by `cos²(θ₀/2)`: `u(θ) = 2 ln(cos(θ₀/2) / cos(θ/2))` at polar angle
    /// `θ` (θ₀ = π/2 at the boundary; `u = ln ½` at the pole).
    #[test]
    fn a_hemisphere_gets_the_stereographic_scale_factor() {
        let rings = 24;
        let (pts, tris) = hex_disk(rings);
        let t0 = std::f64::consts::FRAC_PI_2;
        let pos: Vec<[f64; 3]> = pts
            .iter()
            .map(|q| {
                let r = (q[0] * q[0] + q[1] * q[1]).sqrt();
                let th = r * t0;
                let (c, s) = if r > 0.0 { (q[0] / r, q[1] / r) } else { (1.0, 0.0) };
                [th.sin() * c, th.sin() * s, th.cos()]
            })
            .collect();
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
            .map(|k| crate::geometry::dist3(pos[bnd[k] as usize], pos[bnd[(k + 1) % bnd.len()] as usize]))
            .sum();
        assert!((total / want - 1.0).abs() < 1e-6, "{total} {want}");
        // Every triangle positive.
        for t in &tris {
            let [a, c, d] = t.map(|v| b.uv[v as usize]);
            assert!((c[0] - a[0]) * (d[1] - a[1]) - (c[1] - a[1]) * (d[0] - a[0]) > 0.0);
        }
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
    }
}
