//! Boundary first flattening of a closed genus-0 surface through cones (Sawhney and Crane
//! 2017, §6; the greedy cone placement of Ben-Chen, Gotsman and Bunin 2008): all the curvature
//! gathered into a few cone points, the surface cut through them and flattened conformally.
//!
//! Imports `super::{Prepared, bff_disk, orbifold, spec}` (the disk flattening and its
//! restricted Laplacian, the angle defects, the report record), `mesh` (the cut, edge paths),
//! `distortion` and `error`; never `gpu`, `atlas` or the CLI.
//!
//! With `A` the cotangent Laplacian and `Ω` the angle defects, the scale factor that keeps the
//! cones' `u = 0` and flattens every other vertex solves `A_II u_I = −Ω_I` over the non-cones
//! `I` (Yamabe with the cones as Dirichlet vertices); the cones then carry the defects
//! `Ω̃_S = Ω_S + (A u)_S`, `Σ Ω̃ = 4π`, and the cone angles `2π − Ω̃`. Cones given are used as
//! they are; otherwise the first is the largest defect and each next the vertex of largest
//! `|u|`, until the map's area distortion (area-weighted mean `|ln σ1σ2 − c|` at the best
//! `c`, i.e. at the best uniform scale) reaches the target or `max_cones` are placed (at least
//! 3). The cut is a tree of shortest edge paths joining each
//! cone to the cones before it (never along a polygon diagonal); the cut disk is flattened by
//! [`super::bff_disk::bff`] with the boundary scale factors `u`, so both sides of a cut edge get the
//! same length up to the closing of the boundary curve.

use super::Prepared;
use super::bff_disk::{Restricted, bff};
use super::spec::{OrbifoldCone, OrbifoldReport};
use crate::error::{Error, Result};
use crate::mesh::Mesh;
use crate::mesh::cut::{Cut, cut_along, shortest_path, shortest_path_from};

/// A cone flattening: the cut, one UV per cut vertex, the scale factor per input vertex and
/// the report (cones with their angles, flips, the seam mismatch).
#[derive(Debug, Clone)]
pub struct ConeBff {
    pub cut: Cut,
    pub uv: Vec<[f64; 2]>,
    pub scale: Vec<f64>,
    /// The map's area distortion at the best uniform scale.
    pub area_distortion: f64,
    pub report: OrbifoldReport,
}

/// `u` with `u_S = 0` solving `A_II u_I = −Ω_I` (one factorisation of `A` without the cones).
fn scale_factor(p: &Prepared, used: &[bool], defect: &[f64], cones: &[u32]) -> Result<Vec<f64>> {
    let a = Restricted::new(p, used, cones.iter().map(|&c| c as usize), 0.0, "cone BFF")?;
    let b: Vec<f64> = defect.iter().map(|d| -d).collect();
    let mut u = vec![vec![0.0; p.mesh.num_vertices()]];
    a.solve(&mut u, std::slice::from_ref(&b));
    Ok(u.pop().unwrap_or_default())
}

/// Each cone's defect `Ω̃ = Ω + (A u)` at the cones.
fn cone_defects(p: &Prepared, defect: &[f64], u: &[f64], cones: &[u32]) -> Vec<f64> {
    let mut au = vec![0.0; u.len()];
    for (t, tri) in p.mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (i, j) = (tri[(k + 1) % 3] as usize, tri[(k + 2) % 3] as usize);
            let d = 0.5 * p.cot.w[t][k] * (u[i] - u[j]);
            au[i] += d;
            au[j] -= d;
        }
    }
    cones
        .iter()
        .map(|&c| defect[c as usize] + au[c as usize])
        .collect()
}

/// Area-weighted mean `|ln(σ1σ2) − c|` over the triangles at the best `c` (the weighted median
/// of `ln σ1σ2`), with `σ1σ2` the ratio of UV to 3D area; infinite where a triangle flips.
pub fn best_scale_area_distortion(tris: &[[u32; 3]], pos: &[[f64; 3]], uv: &[[f64; 2]]) -> f64 {
    let mut v: Vec<(f64, f64)> = Vec::with_capacity(tris.len());
    for t in tris {
        let [a, b, c] = t.map(|i| pos[i as usize]);
        let (e, f) = (
            [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
            [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
        );
        let cr = [
            e[1] * f[2] - e[2] * f[1],
            e[2] * f[0] - e[0] * f[2],
            e[0] * f[1] - e[1] * f[0],
        ];
        let a3 = 0.5 * (cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]).sqrt();
        let [p, q, r] = t.map(|i| uv[i as usize]);
        let a2 = 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
        if a3 <= 0.0 {
            continue;
        }
        if a2 <= 0.0 {
            return f64::INFINITY;
        }
        v.push(((a2 / a3).ln(), a3));
    }
    crate::distortion::metrics::best_scale_log_area(&mut v)
}

/// Cuts `p` through `cones` (a tree of shortest paths) and flattens the disk with the scale
/// factor `u` on its boundary.
fn flatten(
    p: &Prepared,
    cones: &[u32],
    u: &[f64],
    closed: &[bool],
) -> Result<(Cut, Vec<[f64; 2]>)> {
    let mut edges: Vec<[u32; 2]> = Vec::new();
    let mut tree: Vec<u32> = vec![cones[0]];
    for (i, &c) in cones.iter().enumerate().skip(1) {
        let path = if i == 1 {
            shortest_path(
                &p.mesh.positions,
                &p.topo,
                cones[0],
                c,
                &vec![false; u.len()],
                closed,
            )
        } else {
            shortest_path_from(&p.mesh.positions, &p.topo, &tree, c, closed)
        }
        .ok_or_else(|| Error::Invalid(format!("cone BFF: no edge path reaches cone {c}")))?;
        for w in path.windows(2) {
            edges.push([w[0], w[1]]);
        }
        tree.extend(path);
        tree.sort_unstable();
        tree.dedup();
    }
    let cut = cut_along(&p.topo, &edges);
    let mut cm = Mesh::from_triangles(cut.positions(&p.mesh), cut.triangles.clone())?;
    cm.source = p.mesh.source.clone();
    let cp = Prepared::new(cm);
    if cp.topo.boundary_loops.len() != 1 {
        return Err(Error::Invalid(
            "cone BFF: the cut through the cones is not a disk".into(),
        ));
    }
    let scale: Vec<f64> = cp.topo.boundary_loops[0]
        .iter()
        .map(|&c| u[cut.xref[c as usize] as usize])
        .collect();
    let b = bff(&cp, Some(&scale))?;
    Ok((cut, b.uv))
}

/// The cone flattening of the closed genus-0 component `p` (module docs); `given` cones are
/// used as they are.
pub fn bff_cones(
    p: &Prepared,
    given: &[u32],
    max_cones: usize,
    area_target: f64,
) -> Result<ConeBff> {
    let comps = &p.topo.components;
    if comps.len() != 1 || !p.topo.boundary_loops.is_empty() || comps[0].genus != 0.0 {
        return Err(Error::Invalid(
            "cone BFF maps one closed genus-0 surface".into(),
        ));
    }
    let n = p.mesh.num_vertices();
    if let Some(&c) = given.iter().find(|&&c| c as usize >= n) {
        return Err(Error::Invalid(format!(
            "cone {c} is not a vertex ({n} vertices)"
        )));
    }
    let defect = crate::geometry::angle_defects(&p.mesh);
    let closed = super::orbifold::polygon_diagonals(p);
    let used = {
        let mut u = vec![false; n];
        p.mesh
            .triangles
            .iter()
            .flatten()
            .for_each(|&v| u[v as usize] = true);
        u
    };
    let mut cones: Vec<u32> = given.to_vec();
    if cones.is_empty() {
        let top = (0..n)
            .filter(|&v| used[v])
            .max_by(|&a, &b| defect[a].total_cmp(&defect[b]))
            .ok_or_else(|| Error::Invalid("cone BFF: no vertex".into()))?;
        cones.push(top as u32);
    }
    let max = max_cones.max(3);
    loop {
        let u = scale_factor(p, &used, &defect, &cones)?;
        let greedy = given.is_empty();
        if greedy && cones.len() < 3 {
            cones.push(next_cone(&u, &cones, &used)?);
            continue;
        }
        let angles: Vec<f64> = cone_defects(p, &defect, &u, &cones)
            .iter()
            .map(|d| std::f64::consts::TAU - d)
            .collect();
        let (cut, uv) = flatten(p, &cones, &u, &closed)?;
        let ad = best_scale_area_distortion(&cut.triangles, &cut.positions(&p.mesh), &uv);
        let done =
            !greedy || cones.len() >= max || (ad <= area_target && angles.iter().all(|&a| a > 0.0));
        if !done {
            cones.push(next_cone(&u, &cones, &used)?);
            continue;
        }
        let flipped = crate::distortion::non_positive_triangles(&cut.triangles, &uv);
        let corner: Vec<[[f64; 2]; 3]> = cut
            .triangles
            .iter()
            .map(|t| t.map(|c| uv[c as usize]))
            .collect();
        let seams = crate::distortion::seams::seam_check(&p.topo, &corner);
        let copies = |c: u32| -> Vec<[f64; 2]> {
            (0..cut.xref.len())
                .filter(|&k| cut.xref[k] == c)
                .map(|k| uv[k])
                .collect()
        };
        let report = OrbifoldReport {
            orbifold: "bff-cones".into(),
            weights: "cotan".into(),
            cones: cones
                .iter()
                .zip(&angles)
                .map(|(&c, &a)| OrbifoldCone {
                    vertex: c,
                    angle: a,
                    uv: copies(c),
                })
                .collect(),
            seams: Vec::new(),
            flipped,
            seam_mismatch: seams.max_mismatch,
            lattice: None,
        };
        return Ok(ConeBff {
            cut,
            uv,
            scale: u,
            area_distortion: ad,
            report,
        });
    }
}

/// The vertex of largest `|u|` not yet a cone (Ben-Chen, Gotsman and Bunin 2008; the BFF
/// program's rule): where the flattening shrinks or grows the surface most, curvature left to
/// gather. Measured against the most negative `u` (a positive defect at every cone): lower
/// area distortion on 5 of the 9 closed corpus meshes tried, higher on igl_cow
/// (BENCHMARKS.md).
fn next_cone(u: &[f64], cones: &[u32], used: &[bool]) -> Result<u32> {
    (0..u.len())
        .filter(|&v| used[v] && !cones.contains(&(v as u32)))
        .max_by(|&a, &b| u[a].abs().total_cmp(&u[b].abs()))
        .map(|v| v as u32)
        .ok_or_else(|| Error::Invalid("cone BFF: no vertex left for a cone".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A latitude–longitude sphere of radius 1.
    fn sphere(rings: usize, sectors: usize) -> Mesh {
        let mut pos = vec![[0.0, 0.0, 1.0]];
        for i in 1..rings {
            let th = std::f64::consts::PI * i as f64 / rings as f64;
            for j in 0..sectors {
                let ph = std::f64::consts::TAU * j as f64 / sectors as f64;
                pos.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
            }
        }
        pos.push([0.0, 0.0, -1.0]);
        let last = (pos.len() - 1) as u32;
        let at = |i: usize, j: usize| (1 + (i - 1) * sectors + j % sectors) as u32;
        let mut tris = Vec::new();
        for j in 0..sectors {
            tris.push([0, at(1, j), at(1, j + 1)]);
            tris.push([last, at(rings - 1, j + 1), at(rings - 1, j)]);
        }
        for i in 1..rings - 1 {
            for j in 0..sectors {
                tris.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                tris.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        Mesh::from_triangles(pos, tris).unwrap()
    }

    /// On a sphere the cones are placed until the map's area distortion, measured here from
    /// its UVs, reaches the target; the cone angles close up by Gauss–Bonnet
    /// (`Σ (2π − α) = 4π`), and the map has no flip.
    #[test]
    fn a_sphere_reaches_its_area_distortion_target() {
        let p = Prepared::new(sphere(24, 48));
        for target in [0.8, 0.6] {
            let c = bff_cones(&p, &[], 8, target).unwrap();
            let ad = best_scale_area_distortion(&c.cut.triangles, &c.cut.positions(&p.mesh), &c.uv);
            assert!(
                ad <= target,
                "{} cones: {ad} > {target}",
                c.report.cones.len()
            );
            assert_eq!(c.report.flipped, 0);
            let total: f64 = c
                .report
                .cones
                .iter()
                .map(|k| std::f64::consts::TAU - k.angle)
                .sum();
            assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-8, "{total}");
        }
    }

    /// The best-scale measure: 0 for any similarity, positive once the triangles' area ratios
    /// differ.
    #[test]
    fn best_scale_area_distortion_is_scale_free() {
        let pos = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        let tris = vec![[0, 1, 2], [1, 3, 2]];
        let uv: Vec<[f64; 2]> = pos.iter().map(|p| [3.0 * p[0], 3.0 * p[1]]).collect();
        assert!(best_scale_area_distortion(&tris, &pos, &uv).abs() < 1e-12);
        let mut uv2 = uv.clone();
        uv2[3] = [9.0, 9.0];
        let d = best_scale_area_distortion(&tris, &pos, &uv2);
        assert!(d > 0.1 && d.is_finite());
    }
}
