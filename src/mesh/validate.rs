//! Validation: every defect that would make a method fail or produce garbage becomes a typed
//! error naming the defect and where it is (face, vertex, file line).
//!
//! Imports only `mesh::types`, `mesh::topology` and `error`.

use super::{Mesh, Topology};
use crate::error::{MeshErrorKind, Result};

/// What validation found that is not an error.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Validation {
    /// Vertices no face uses (they get UV (0, 0)).
    pub unreferenced: usize,
    /// Input faces with more than three corners, fan-triangulated.
    pub polygons_triangulated: usize,
    /// Triangles of exactly zero area.
    pub zero_area_triangles: usize,
}

/// Checks, in this order: no faces; non-finite coordinates; faces repeating a vertex;
/// non-manifold edges; non-manifold vertices; inconsistent orientation.
pub fn validate(mesh: &Mesh, topo: &Topology) -> Result<Validation> {
    if mesh.num_faces() == 0 || mesh.triangles.is_empty() {
        let mut e = crate::error::MeshError::new(MeshErrorKind::NoFaces);
        e.path = mesh.source.clone();
        return Err(e.into());
    }
    for (v, p) in mesh.positions.iter().enumerate() {
        if !p.iter().all(|x| x.is_finite()) {
            return Err(mesh
                .error_at_vertex(MeshErrorKind::NonFiniteCoordinate, v)
                .into());
        }
    }
    for f in 0..mesh.num_faces() {
        let c = mesh.face(f);
        for i in 0..c.len() {
            if c[i + 1..].contains(&c[i]) {
                let mut e = mesh.error_at_face(MeshErrorKind::RepeatedVertex, f);
                e.vertex = Some(c[i] as usize);
                return Err(e.into());
            }
        }
    }
    if let Some(e) = non_manifold_edge(mesh, topo) {
        return Err(e.into());
    }
    if let Some(&(v, fans)) = topo.non_manifold_vertices.first() {
        return Err(mesh
            .error_at_vertex(MeshErrorKind::NonManifoldVertex { fans }, v as usize)
            .into());
    }
    if let Some(&(t1, t2)) = topo.orientation_flips.first() {
        let other = mesh.tri_face[t2 as usize] as usize;
        return Err(mesh
            .error_at_triangle(
                MeshErrorKind::InconsistentOrientation { other_face: other },
                t1 as usize,
            )
            .into());
    }
    let zero_area_triangles = mesh
        .triangles
        .iter()
        .filter(|t| {
            let p = t.map(|v| glam::DVec3::from_array(mesh.positions[v as usize]));
            (p[1] - p[0]).cross(p[2] - p[0]) == glam::DVec3::ZERO
        })
        .count();
    Ok(Validation {
        unreferenced: topo.unreferenced.len(),
        polygons_triangulated: mesh.num_polygons_triangulated(),
        zero_area_triangles,
    })
}

/// The first edge of `topo` shared by three or more triangles, as an error naming its face,
/// line and vertices.
pub fn non_manifold_edge(mesh: &Mesh, topo: &Topology) -> Option<crate::error::MeshError> {
    let &(a, b, count, t) = topo.non_manifold_edges.first()?;
    let mut e = mesh.error_at_triangle(
        MeshErrorKind::NonManifoldEdge {
            other_vertex: b as usize,
            faces: count,
        },
        t as usize,
    );
    e.vertex = Some(a as usize);
    Some(e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    fn kind(r: Result<Validation>) -> MeshErrorKind {
        match r {
            Err(Error::Mesh(m)) => m.kind,
            other => panic!("expected a mesh error, got {other:?}"),
        }
    }

    fn quad() -> Vec<[f64; 3]> {
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 1.0],
        ]
    }

    #[test]
    fn defects_are_named() {
        let m = Mesh::from_triangles(quad(), vec![[0, 1, 2], [0, 2, 3]]).unwrap();
        let ok = validate(&m, &Topology::new(&m)).unwrap();
        assert_eq!(ok.unreferenced, 1);

        let mut p = quad();
        p[2][1] = f64::NAN;
        let m = Mesh::from_triangles(p, vec![[0, 1, 2]]).unwrap();
        assert_eq!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::NonFiniteCoordinate
        );

        let m = Mesh::from_triangles(quad(), vec![[0, 1, 1]]).unwrap();
        assert_eq!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::RepeatedVertex
        );

        let m = Mesh::from_triangles(quad(), vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap();
        assert!(matches!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::NonManifoldEdge { faces: 3, .. }
        ));

        let m = Mesh::from_triangles(quad(), vec![[0, 1, 2], [0, 3, 2]]).unwrap();
        assert!(matches!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::InconsistentOrientation { other_face: 1 }
        ));

        // Two triangles sharing only vertex 0.
        let mut p = quad();
        p.push([-1.0, 0.0, 0.0]);
        p.push([-1.0, -1.0, 0.0]);
        let m = Mesh::from_triangles(p, vec![[0, 1, 2], [0, 5, 6]]).unwrap();
        assert!(matches!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::NonManifoldVertex { fans: 2 }
        ));

        let m = Mesh::from_triangles(quad(), vec![]).unwrap();
        assert_eq!(
            kind(validate(&m, &Topology::new(&m))),
            MeshErrorKind::NoFaces
        );
    }
}
