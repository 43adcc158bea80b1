//! A test-only direct method, to show that a method is one file plus one registry line:
//! orthogonal projection onto the plane of the area-weighted normal `n = Σ_t (x1 − x0) × (x2 − x0)`,
//! `u = ((x − c)·e1, (x − c)·e2)` for an orthonormal basis `e1, e2` of `n⊥`. On a planar disk it
//! is an isometry.
//!
//! Imports [`super::spec`], [`super::options`], `geometry` and `error` only.

use glam::DVec3;

use super::Prepared;
use super::options::UnwrapOptions;
use super::spec::{Ctx, MethodOutput, MethodSpec, Needs, ReportedEnergy};
use crate::error::Result;

/// Projection onto the mean plane as a method.
pub struct PlaneMethod;
pub static PLANE: PlaneMethod = PlaneMethod;

impl MethodSpec for PlaneMethod {
    fn name(&self) -> &'static str {
        "plane-projection"
    }
    fn help(&self) -> &'static str {
        "Orthogonal projection onto the mean plane (test only)"
    }
    fn label(&self) -> &'static str {
        "plane"
    }
    fn needs(&self, _: &UnwrapOptions) -> Needs {
        Needs::default()
    }
    fn reported_energy(&self) -> ReportedEnergy {
        ReportedEnergy::Arap
    }
    fn run(&self, p: &Prepared, ctx: &mut Ctx) -> Result<MethodOutput> {
        let x = |v: u32| DVec3::from_array(p.mesh.positions[v as usize]);
        let n: DVec3 = p
            .mesh
            .triangles
            .iter()
            .map(|t| (x(t[1]) - x(t[0])).cross(x(t[2]) - x(t[0])))
            .sum();
        let n = n.normalize_or(DVec3::Z);
        let e1 = n.any_orthonormal_vector();
        let e2 = n.cross(e1);
        let uv = (0..p.mesh.num_vertices() as u32)
            .map(|v| [x(v).dot(e1), x(v).dot(e2)])
            .collect();
        ctx.solve_done();
        Ok(MethodOutput {
            uv,
            ..Default::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::mesh::Mesh;
    use crate::methods::options::{Method, UnwrapOptions};

    /// A tilted planar fan: the projection keeps every edge length (an independent check: the
    /// 3D distances).
    #[test]
    fn a_registered_test_method_runs_through_unwrap() {
        let (a, b) = (
            glam::DVec3::new(1.0, 2.0, 0.5).normalize(),
            glam::DVec3::new(-0.3, 0.4, 2.0),
        );
        let b = (b - a * a.dot(b)).normalize();
        let mut pos = vec![[0.0; 3]];
        for k in 0..7 {
            let t = k as f64 * 0.8;
            pos.push((a * t.cos() * (1.0 + 0.1 * k as f64) + b * t.sin()).to_array());
        }
        let tris: Vec<[u32; 3]> = (1..7).map(|k| [0, k, k + 1]).collect();
        let mesh = Mesh::from_triangles(pos.clone(), tris.clone()).expect("fan");
        let opts = UnwrapOptions {
            method: crate::methods::registry::method("plane-projection").expect("registered"),
            ..Default::default()
        };
        assert_eq!(opts.method, Method::from_name("plane-projection"));
        let res = crate::unwrap::unwrap(&mesh, &opts, &mut |_| true).expect("unwrap");
        for t in &tris {
            for k in 0..3 {
                let (i, j) = (t[k] as usize, t[(k + 1) % 3] as usize);
                let d3 = glam::DVec3::from_array(pos[i]).distance(glam::DVec3::from_array(pos[j]));
                let d2 =
                    glam::DVec2::from_array(res.uv[i]).distance(glam::DVec2::from_array(res.uv[j]));
                assert!((d3 - d2).abs() < 1e-12 * d3, "edge {i}-{j}: {d3} vs {d2}");
            }
        }
        assert_eq!(res.components.len(), 1);
        assert_eq!(res.components[0].iterations, 0);
    }
}
