//! The mesh model: positions, triangles, and the input polygons they came from.
//!
//! Imports only `error` and `mesh::io::confine` (the [`LoadOptions`] a mesh keeps).

use crate::error::{MeshError, MeshErrorKind, Result};
use crate::mesh::io::confine::LoadOptions;
use std::path::PathBuf;

/// File format of a mesh on disk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Obj,
    Off,
    Ply,
    /// glTF 2.0, `.gltf` or `.glb`.
    Gltf,
    /// Built in memory.
    Memory,
}

/// A triangle mesh that remembers its input polygons.
///
/// Polygons are fan-triangulated `(c0, c_i, c_{i+1})`; `tri_face[t]` names the input face of
/// triangle `t`, and `face_line[f]` the 1-based file line of input face `f` (0 if not from a file).
#[derive(Debug, Clone)]
pub struct Mesh {
    pub positions: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Input face of each triangle.
    pub tri_face: Vec<u32>,
    /// CSR offsets into `face_vertices`, one more than the number of input faces.
    pub face_offsets: Vec<u32>,
    /// Corners of every input face, in file order.
    pub face_vertices: Vec<u32>,
    /// 1-based line of each input face (0 if unknown).
    pub face_line: Vec<u32>,
    /// 1-based line of each vertex (0 if unknown).
    pub vertex_line: Vec<u32>,
    /// Where the mesh was read from.
    pub source: Option<PathBuf>,
    pub format: Format,
    /// How `source` was read; reading its UVs back and writing it read it again so.
    pub load: LoadOptions,
    /// Material of each input face (OBJ `usemtl` in order of first use, 1-based, 0 before
    /// any; glTF: the primitive's material + 1); empty when the file names at most one.
    /// Faces of different materials never share an atlas chart.
    pub face_material: Vec<u32>,
}

impl Mesh {
    /// A mesh from triangles; indices are checked against `positions`.
    pub fn from_triangles(positions: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> Result<Mesh> {
        let polys: Vec<Vec<u32>> = triangles.iter().map(|t| t.to_vec()).collect();
        Mesh::from_polygons(positions, &polys)
    }

    /// A mesh from polygons (3 or more corners each), fan-triangulated.
    pub fn from_polygons(positions: Vec<[f64; 3]>, polygons: &[Vec<u32>]) -> Result<Mesh> {
        let n = positions.len();
        let mut m = Mesh {
            vertex_line: vec![0; n],
            positions,
            triangles: Vec::with_capacity(polygons.len()),
            tri_face: Vec::with_capacity(polygons.len()),
            face_offsets: Vec::with_capacity(polygons.len() + 1),
            face_vertices: Vec::new(),
            face_line: vec![0; polygons.len()],
            source: None,
            format: Format::Memory,
            load: LoadOptions::default(),
            face_material: Vec::new(),
        };
        m.face_offsets.push(0);
        for (f, poly) in polygons.iter().enumerate() {
            m.push_face(f, poly)?;
        }
        m.choose_fans();
        Ok(m)
    }

    /// Re-triangulates every polygon as a fan from the corner that (1) creates no diagonal that
    /// is already an edge of the mesh or an earlier diagonal — a fan through such an edge would
    /// make it non-manifold — and (2) among those maximises the smallest fan-triangle area
    /// measured along the polygon's Newell normal, so convex polygons and most concave ones get
    /// no folded triangles. Triangles keep face order; `tri_face` is unchanged.
    pub(crate) fn choose_fans(&mut self) {
        use std::collections::HashSet;
        let nf = self.num_faces();
        if (0..nf).all(|f| self.face(f).len() == 3) {
            return;
        }
        let key = |a: u32, b: u32| if a < b { (a, b) } else { (b, a) };
        let mut edges: HashSet<(u32, u32)> = HashSet::new();
        for f in 0..nf {
            let c = self.face(f);
            for i in 0..c.len() {
                edges.insert(key(c[i], c[(i + 1) % c.len()]));
            }
        }
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let mut tris = Vec::with_capacity(self.triangles.len());
        for f in 0..nf {
            let c = self.face(f).to_vec();
            let k = c.len();
            if k == 3 {
                tris.push([c[0], c[1], c[2]]);
                continue;
            }
            let p: Vec<[f64; 3]> = c.iter().map(|&v| self.positions[v as usize]).collect();
            // Newell normal of the polygon.
            let mut nrm = [0.0; 3];
            for i in 0..k {
                let (a, b) = (p[i], p[(i + 1) % k]);
                nrm[0] += (a[1] - b[1]) * (a[2] + b[2]);
                nrm[1] += (a[2] - b[2]) * (a[0] + b[0]);
                nrm[2] += (a[0] - b[0]) * (a[1] + b[1]);
            }
            let mut best: Option<(bool, f64, usize)> = None;
            for s in 0..k {
                let clash = (2..k - 1).any(|j| edges.contains(&key(c[s], c[(s + j) % k])));
                let mut worst = f64::INFINITY;
                for j in 1..k - 1 {
                    let (a, b, d) = (p[s], p[(s + j) % k], p[(s + j + 1) % k]);
                    let n = cross(sub(b, a), sub(d, a));
                    worst = worst.min(n[0] * nrm[0] + n[1] * nrm[1] + n[2] * nrm[2]);
                }
                let cand = (!clash, worst, s);
                let better = match best {
                    None => true,
                    Some((bc, bw, _)) => (cand.0 && !bc) || (cand.0 == bc && cand.1 > bw),
                };
                if better {
                    best = Some(cand);
                }
            }
            let s = best.map(|b| b.2).unwrap_or(0);
            for j in 2..k - 1 {
                edges.insert(key(c[s], c[(s + j) % k]));
            }
            for j in 1..k - 1 {
                tris.push([c[s], c[(s + j) % k], c[(s + j + 1) % k]]);
            }
        }
        debug_assert_eq!(tris.len(), self.triangles.len());
        self.triangles = tris;
    }

    /// Appends input face `f` (must equal the current face count) and its fan triangles.
    pub(crate) fn push_face(&mut self, f: usize, poly: &[u32]) -> Result<()> {
        debug_assert_eq!(f + 1, self.face_offsets.len());
        if poly.len() < 3 {
            return Err(MeshError::new(MeshErrorKind::TooFewCorners {
                corners: poly.len(),
            })
            .face(f)
            .into());
        }
        let n = self.positions.len();
        for &v in poly {
            if v as usize >= n {
                return Err(MeshError::new(MeshErrorKind::IndexOutOfRange {
                    index: v as i64,
                    count: n,
                })
                .face(f)
                .into());
            }
        }
        self.face_vertices.extend_from_slice(poly);
        self.face_offsets.push(self.face_vertices.len() as u32);
        for i in 1..poly.len() - 1 {
            self.triangles.push([poly[0], poly[i], poly[i + 1]]);
            self.tri_face.push(f as u32);
        }
        Ok(())
    }

    pub fn num_vertices(&self) -> usize {
        self.positions.len()
    }
    pub fn num_triangles(&self) -> usize {
        self.triangles.len()
    }
    /// Number of input faces (polygons).
    pub fn num_faces(&self) -> usize {
        self.face_offsets.len().saturating_sub(1)
    }
    /// Area-weighted normal (twice the area times the unit normal) of each triangle.
    pub fn area_normals(&self) -> Vec<[f64; 3]> {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| self.positions[v as usize]);
                let (u, w) = (
                    [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                    [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
                );
                [
                    u[1] * w[2] - u[2] * w[1],
                    u[2] * w[0] - u[0] * w[2],
                    u[0] * w[1] - u[1] * w[0],
                ]
            })
            .collect()
    }

    /// Index into `face_vertices` of corner `k` of triangle `t` (its polygon's corner).
    pub fn triangle_corner(&self, t: usize, k: usize) -> Option<usize> {
        let f = *self.tri_face.get(t)? as usize;
        let v = self.triangles.get(t)?[k];
        let (lo, hi) = (
            *self.face_offsets.get(f)? as usize,
            *self.face_offsets.get(f + 1)? as usize,
        );
        (lo..hi).find(|&j| self.face_vertices[j] == v)
    }

    /// Per polygon corner, the value `per_triangle` gives its vertex in a triangle of the
    /// polygon (`u32::MAX` where none does): triangle data (UV indices) on the input's faces.
    pub fn polygon_corners(&self, per_triangle: &[[u32; 3]]) -> Vec<u32> {
        let mut corner = vec![u32::MAX; self.face_vertices.len()];
        for (t, tri) in per_triangle.iter().enumerate().take(self.triangles.len()) {
            for (k, &x) in tri.iter().enumerate() {
                if let Some(j) = self.triangle_corner(t, k) {
                    corner[j] = x;
                }
            }
        }
        // A polygon that repeats a vertex: its later corners take the value of its first.
        for w in self.face_offsets.windows(2) {
            let (lo, hi) = (w[0] as usize, w[1] as usize);
            for j in lo..hi {
                if corner[j] == u32::MAX
                    && let Some(i) = (lo..hi).find(|&i| {
                        self.face_vertices[i] == self.face_vertices[j] && corner[i] != u32::MAX
                    })
                {
                    corner[j] = corner[i];
                }
            }
        }
        corner
    }

    /// Corners of input face `f`.
    pub fn face(&self, f: usize) -> &[u32] {
        &self.face_vertices[self.face_offsets[f] as usize..self.face_offsets[f + 1] as usize]
    }
    /// Number of input faces with more than three corners (they were triangulated).
    pub fn num_polygons_triangulated(&self) -> usize {
        (0..self.num_faces())
            .filter(|&f| self.face(f).len() > 3)
            .count()
    }
    /// A `MeshError` located at triangle `t`: its input face, file line and path.
    pub fn error_at_triangle(&self, kind: MeshErrorKind, t: usize) -> MeshError {
        self.error_at_face(kind, self.tri_face[t] as usize)
    }
    /// A `MeshError` located at input face `f`.
    pub fn error_at_face(&self, kind: MeshErrorKind, f: usize) -> MeshError {
        let mut e = MeshError::new(kind).face(f);
        e.path = self.source.clone();
        let l = self.face_line.get(f).copied().unwrap_or(0);
        if l > 0 {
            e.line = Some(l as usize);
        }
        e
    }
    /// A `MeshError` located at vertex `v`.
    pub fn error_at_vertex(&self, kind: MeshErrorKind, v: usize) -> MeshError {
        let mut e = MeshError::new(kind).vertex(v);
        e.path = self.source.clone();
        let l = self.vertex_line.get(v).copied().unwrap_or(0);
        if l > 0 {
            e.line = Some(l as usize);
        }
        e
    }
    /// Vertices referenced by at least one triangle.
    pub fn referenced(&self) -> Vec<bool> {
        let mut r = vec![false; self.positions.len()];
        for t in &self.triangles {
            for &v in t {
                r[v as usize] = true;
            }
        }
        r
    }
    /// One step of midpoint subdivision: every triangle becomes four, a new vertex at the
    /// midpoint of every edge (shared across the edge). Polygon structure is not kept.
    pub fn subdivide_midpoint(&self) -> Result<Mesh> {
        let mut positions = self.positions.clone();
        let mut mid = std::collections::HashMap::with_capacity(self.triangles.len() * 3 / 2);
        let mut tris = Vec::with_capacity(4 * self.triangles.len());
        for t in &self.triangles {
            let m = [0, 1, 2].map(|k| {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = if a < b { (a, b) } else { (b, a) };
                *mid.entry(key).or_insert_with(|| {
                    let (p, q) = (positions[a as usize], positions[b as usize]);
                    positions.push([
                        0.5 * (p[0] + q[0]),
                        0.5 * (p[1] + q[1]),
                        0.5 * (p[2] + q[2]),
                    ]);
                    (positions.len() - 1) as u32
                })
            });
            tris.push([t[0], m[0], m[2]]);
            tris.push([m[0], t[1], m[1]]);
            tris.push([m[2], m[1], t[2]]);
            tris.push([m[0], m[1], m[2]]);
        }
        Mesh::from_triangles(positions, tris)
    }

    /// Axis-aligned bounding-box diagonal of the referenced vertices.
    pub fn bbox_diagonal(&self) -> f64 {
        let r = self.referenced();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (p, _) in self.positions.iter().zip(&r).filter(|(_, r)| **r) {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if lo[0] > hi[0] {
            return 0.0;
        }
        ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fan_triangulation_keeps_face_map() {
        let p = vec![[0.0; 3]; 5];
        let m = Mesh::from_polygons(p, &[vec![0, 1, 2, 3], vec![1, 4, 2]]).unwrap();
        assert_eq!(m.triangles.len(), 3);
        assert_eq!(m.triangles[2], [1, 4, 2]);
        assert_eq!(m.tri_face, vec![0, 0, 1]);
        assert_eq!(m.num_faces(), 2);
        assert_eq!(m.face(0), &[0, 1, 2, 3]);
        assert_eq!(m.num_polygons_triangulated(), 1);
    }

    #[test]
    fn fans_avoid_existing_edges() {
        // Two quads that share the opposite corners 0 and 2 but not an edge: fanning both from
        // corner 0 would use the diagonal 0-2 four times.
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [2.0, 2.0, 1.0],
            [-1.0, -1.0, 1.0],
        ];
        let m = Mesh::from_polygons(p, &[vec![0, 1, 2, 3], vec![0, 5, 2, 4]]).unwrap();
        let diag02 = m
            .triangles
            .iter()
            .filter(|t| t.contains(&0) && t.contains(&2))
            .count();
        assert!(diag02 <= 2, "{:?}", m.triangles);
    }

    #[test]
    fn concave_polygon_gets_no_folded_fan() {
        // An arrow-head quad, concave at corner 2: only the fan from corner 2 is valid.
        let p = vec![
            [0.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.5, 1.0, 0.0],
            [0.0, 2.0, 0.0],
        ];
        let m = Mesh::from_polygons(p.clone(), &[vec![0, 1, 2, 3]]).unwrap();
        for t in &m.triangles {
            let a = t.map(|v| p[v as usize]);
            let z = (a[1][0] - a[0][0]) * (a[2][1] - a[0][1])
                - (a[2][0] - a[0][0]) * (a[1][1] - a[0][1]);
            assert!(z > 0.0, "{:?}", m.triangles);
        }
    }

    #[test]
    fn midpoint_subdivision_quadruples_and_keeps_euler() {
        let p = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let m = Mesh::from_triangles(p, vec![[0, 1, 2], [0, 2, 3]]).unwrap();
        let s = m.subdivide_midpoint().unwrap();
        assert_eq!(s.num_triangles(), 8);
        // 4 corners + 5 edges.
        assert_eq!(s.num_vertices(), 9);
        let t = crate::Topology::new(&s);
        assert_eq!(t.euler(), 1);
        assert_eq!(t.boundary_loops.len(), 1);
    }

    #[test]
    fn out_of_range_is_typed() {
        let e = Mesh::from_triangles(vec![[0.0; 3]; 3], vec![[0, 1, 3]]).unwrap_err();
        match e {
            crate::Error::Mesh(m) => {
                assert!(matches!(
                    m.kind,
                    MeshErrorKind::IndexOutOfRange { index: 3, count: 3 }
                ));
                assert_eq!(m.face, Some(0));
            }
            other => panic!("{other}"),
        }
    }
}
