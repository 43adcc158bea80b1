//! Repair for flattening: a working copy of a mesh in which every edge has at most two faces,
//! traversed in opposite directions, and every vertex one fan, made by splitting vertices
//! only. Positions, faces, face order and winding stay the input's; the working mesh's
//! vertex `v` is input vertex `xref[v]`, so UVs computed on it belong to the input's corners.
//!
//! Imports `mesh::types`, `mesh::topology` and `error` only.
//!
//! - *Non-manifold edges* (three or more faces): the faces around the edge are sorted radially
//!   about it, and each face traversing the edge `a → b` is paired with the next face
//!   counter-clockwise that traverses it `b → a`, nearest pairs first. Faces at the same angle
//!   (coincident sheets: a double-sided surface on shared vertices) are ordered as if each were
//!   moved a little along its normal, so each side pairs with its own continuation and never
//!   with its mirror image; a face is never paired with a face on the same three vertices.
//!   Unpaired faces meet the edge as boundary (a seam). Pairing by angle alone could join sheets
//!   that cross; the direction rule keeps every pairing orientable.
//! - *Inconsistent orientation* (with `RepairOptions::reorient`): two faces traversing their
//!   shared edge the same way are joined there all the same, and each piece is oriented for
//!   flattening by a breadth-first walk: a face across an edge traversed the same way gets the
//!   opposite orientation. Each piece keeps the orientation of most of its area; the faces
//!   reversed are `Repaired::reoriented` (the working mesh reverses them, the caller reverses
//!   their UV triangles back). An edge the walk meets with the wrong orientation closes a
//!   non-orientable cycle (a Möbius strip) and becomes a seam, so every piece ends orientable.
//!   Without `reorient`, every such edge is a seam and the input's winding is kept throughout.
//! - *Material boundaries and hard edges*: two faces of different materials
//!   (`Mesh::face_material`), or whose normals part by more than `RepairOptions::hard_angle`,
//!   are never joined (a seam), so no chart holds both.
//! - *Non-manifold vertices*: corners joined through paired edges form fans; each fan gets its
//!   own vertex.
//!
//! The first fan of each input vertex keeps its index, later fans are appended: a mesh with
//! nothing to repair comes back unchanged. Whatever the pairing leaves non-manifold (a pinch
//! that joins two fans through both ends of an edge) is detached face by face.

use crate::mesh::topology::Topology;
use crate::mesh::types::Mesh;

/// What [`repair`] changed.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct RepairReport {
    /// Edges with three or more faces, resolved by radial pairing.
    pub non_manifold_edges: usize,
    /// Face sides at such edges left unpaired (seams).
    pub unpaired_faces: usize,
    /// Triangles on the same three vertices as an earlier one (duplicates, double-sided
    /// copies).
    pub duplicate_triangles: usize,
    /// Edges left as seams for orientation: cuts that make a non-orientable piece orientable
    /// (with `reorient`), or every edge whose two faces traverse it the same way (without).
    pub orientation_seams: usize,
    /// Faces reversed for flattening, so that each piece is consistently oriented (their UV
    /// triangles are reversed back: positive against the chart's orientation).
    pub faces_reoriented: usize,
    /// Vertices added: one per extra fan.
    pub vertices_added: usize,
    /// Faces detached whole (given their own vertices) where pairing left a defect.
    pub faces_detached: usize,
    /// Edges between faces of different materials, left as seams.
    pub material_seams: usize,
    /// Edges whose faces' normals part by more than the hard angle, left as seams.
    pub hard_edge_seams: usize,
    /// Connected pieces the seams cut off (the working mesh's components less the input's):
    /// the charts the repair adds at least.
    pub pieces_added: usize,
}

/// Where [`repair`] puts seams besides the defects.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RepairOptions {
    /// Faces of different materials (`Mesh::face_material`) are kept apart (the atlas).
    pub materials: bool,
    /// Edges whose two faces' normals part by more than this (radians) become seams.
    pub hard_angle: Option<f64>,
    /// Faces wound against their neighbours are reversed for flattening instead of cut off.
    pub reorient: bool,
}

/// Why two triangles on one edge may not be joined there, if they may not.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Apart {
    Material,
    Hard,
}

/// Whether triangles `t` and `u` must stay apart (materials, hard angle).
fn apart(
    mesh: &Mesh,
    materials: bool,
    normals: Option<&[[f64; 3]]>,
    cos_hard: f64,
    t: u32,
    u: u32,
) -> Option<Apart> {
    let mat = |t: u32| {
        let f = mesh.tri_face.get(t as usize).copied().unwrap_or(0) as usize;
        mesh.face_material.get(f).copied().unwrap_or(0)
    };
    if materials && !mesh.face_material.is_empty() && mat(t) != mat(u) {
        return Some(Apart::Material);
    }
    let n = normals?;
    let (a, b) = (n[t as usize], n[u as usize]);
    let la = dot(a, a).sqrt();
    let lb = dot(b, b).sqrt();
    (la > 0.0 && lb > 0.0 && dot(a, b) < cos_hard * la * lb).then_some(Apart::Hard)
}

/// Whether `mesh` needs [`repair`] for the atlas: a non-manifold edge, an inconsistently wound
/// edge, or an edge between faces that must stay apart.
pub fn needs_repair(mesh: &Mesh, topo: &Topology, opts: &RepairOptions) -> bool {
    if !topo.non_manifold_edges.is_empty() || !topo.orientation_flips.is_empty() {
        return true;
    }
    if (mesh.face_material.is_empty() || !opts.materials) && opts.hard_angle.is_none() {
        return false;
    }
    let n = opts.hard_angle.map(|_| mesh.area_normals());
    let cos_hard = opts.hard_angle.map_or(-2.0, f64::cos);
    (0..topo.twin.len()).any(|h| {
        let g = topo.twin[h];
        g != NONE
            && (g as usize) > h
            && apart(
                mesh,
                opts.materials,
                n.as_deref(),
                cos_hard,
                h as u32 / 3,
                g / 3,
            )
            .is_some()
    })
}

impl RepairReport {
    /// Whether anything was repaired.
    pub fn any(&self) -> bool {
        *self != RepairReport::default()
    }
}

/// A working mesh for flattening and the map back to the input.
pub struct Repaired {
    /// The input's faces on split vertices.
    pub mesh: Mesh,
    /// The topology of `mesh`.
    pub topo: Topology,
    /// Input vertex of each working vertex.
    pub xref: Vec<u32>,
    /// Per triangle, whether the working mesh reverses it (corners 1 and 2 swapped); empty
    /// when none is.
    pub reoriented: Vec<bool>,
    pub report: RepairReport,
}

impl Repaired {
    /// Per working vertex, whether it lies on a seam the repair cut: a boundary edge of `mesh`
    /// whose input edge (in `input`, the mesh given to [`repair`]) has two or more faces.
    pub fn seam_vertices(&self, input: &Mesh) -> Vec<bool> {
        let key = |a: u32, b: u32| if a < b { (a, b) } else { (b, a) };
        let mut faces = std::collections::HashMap::<(u32, u32), u32>::new();
        for t in &input.triangles {
            for k in 0..3 {
                *faces.entry(key(t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let mut seam = vec![false; self.mesh.num_vertices()];
        for (h, _) in self.topo.twin.iter().enumerate().filter(|p| *p.1 == NONE) {
            let (a, b) = (self.topo.from(h), self.topo.to(h));
            let input_edge = key(self.xref[a as usize], self.xref[b as usize]);
            if a != b && faces.get(&input_edge).is_some_and(|&n| n >= 2) {
                seam[a as usize] = true;
                seam[b as usize] = true;
            }
        }
        seam
    }
}

const NONE: u32 = u32::MAX;

/// A triangle's side of an edge: `(triangle, half-edge k, traverses it low → high)`.
type Side = (u32, u8, bool);

fn find(p: &mut [u32], mut x: u32) -> u32 {
    while p[x as usize] != x {
        let g = p[p[x as usize] as usize];
        p[x as usize] = g;
        x = g;
    }
    x
}

fn union(p: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(p, a), find(p, b));
    if ra != rb {
        // The smaller index is the root: classes are named by their first corner.
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        p[hi as usize] = lo;
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Sorted vertex triple of a triangle (its identity up to orientation).
fn key(t: [u32; 3]) -> [u32; 3] {
    let mut k = t;
    k.sort_unstable();
    k
}

/// Pairs the half-edges of one edge `(a, b)`: `sides` are `(triangle, k, forward)` with
/// `forward` when the triangle traverses `a → b` (its half-edge `k`). Returns the pairs.
fn pair_radially(
    mesh: &Mesh,
    a: u32,
    b: u32,
    sides: &[Side],
    joinable: &dyn Fn(u32, u32) -> bool,
) -> Vec<(usize, usize)> {
    let pa = mesh.positions[a as usize];
    let d = sub(mesh.positions[b as usize], pa);
    let dd = dot(d, d).max(f64::MIN_POSITIVE);
    // Each side's angle about the axis, from its third vertex, and its nudge along its normal
    // (forward faces' normals point counter-clockwise about `d`, backward ones clockwise).
    let mut r: Option<[f64; 3]> = None;
    let mut ang: Vec<(f64, i8, u32, usize)> = Vec::with_capacity(sides.len());
    for (i, &(t, k, fwd)) in sides.iter().enumerate() {
        let c = mesh.triangles[t as usize][(k as usize + 2) % 3];
        let w = sub(mesh.positions[c as usize], pa);
        let s = dot(w, d) / dd;
        let w = [w[0] - s * d[0], w[1] - s * d[1], w[2] - s * d[2]];
        let r0 = *r.get_or_insert(w);
        let y = dot(cross(r0, w), d) / dd.sqrt();
        let x = dot(r0, w);
        let theta = y.atan2(x).rem_euclid(std::f64::consts::TAU);
        ang.push((theta, if fwd { 1 } else { -1 }, t, i));
    }
    // Counter-clockwise order; at one angle backward sides first (nudged clockwise), then by
    // triangle.
    ang.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)).then(p.2.cmp(&q.2)));
    let mut ring: Vec<(f64, i8, u32, usize)> = ang;
    let mut pairs = Vec::new();
    loop {
        let n = ring.len();
        if n < 2 {
            break;
        }
        // The nearest (forward, next backward counter-clockwise) neighbours not on the same
        // three vertices.
        let mut best: Option<(f64, usize)> = None;
        for i in 0..n {
            let (p, q) = (ring[i], ring[(i + 1) % n]);
            if p.1 != 1 || q.1 != -1 {
                continue;
            }
            let (tp, tq) = (p.2 as usize, q.2 as usize);
            if key(mesh.triangles[tp]) == key(mesh.triangles[tq]) || !joinable(p.2, q.2) {
                continue;
            }
            let gap = (q.0 - p.0).rem_euclid(std::f64::consts::TAU);
            if best.is_none_or(|(g, _)| gap < g) {
                best = Some((gap, i));
            }
        }
        let Some((_, i)) = best else { break };
        let j = (i + 1) % n;
        pairs.push((ring[i].3, ring[j].3));
        let (hi, lo) = if i > j { (i, j) } else { (j, i) };
        ring.remove(hi);
        ring.remove(lo);
    }
    pairs
}

/// Triangles on the same three vertices as an earlier one (either winding).
pub fn duplicate_triangles(mesh: &Mesh) -> usize {
    let mut seen = std::collections::HashSet::with_capacity(mesh.triangles.len());
    mesh.triangles
        .iter()
        .filter(|t| !seen.insert(key(**t)))
        .count()
}

/// The working mesh of `mesh` (see the module doc). `topo` is `mesh`'s topology.
pub fn repair(mesh: &Mesh, topo: &Topology, opts: &RepairOptions) -> Repaired {
    let nt = mesh.triangles.len();
    let nv = mesh.positions.len();
    let mut report = RepairReport::default();
    if topo.non_manifold_vertices.is_empty() && !needs_repair(mesh, topo, opts) {
        return Repaired {
            mesh: mesh.clone(),
            topo: topo.clone(),
            xref: (0..nv as u32).collect(),
            reoriented: Vec::new(),
            report,
        };
    }
    report.duplicate_triangles = duplicate_triangles(mesh);
    // Half-edges of every undirected edge.
    let mut edges: std::collections::HashMap<(u32, u32), Vec<Side>> =
        std::collections::HashMap::with_capacity(nt * 3 / 2 + 1);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let (lo, hi, fwd) = if a < b { (a, b, true) } else { (b, a, false) };
            edges
                .entry((lo, hi))
                .or_default()
                .push((t as u32, k as u8, fwd));
        }
    }
    let n = opts.hard_angle.map(|_| mesh.area_normals());
    let cos_hard = opts.hard_angle.map_or(-2.0, f64::cos);
    let why = |t: u32, u: u32| apart(mesh, opts.materials, n.as_deref(), cos_hard, t, u);
    let mut twin = vec![NONE; 3 * nt];
    let mut keys: Vec<&(u32, u32)> = edges.keys().collect();
    keys.sort_unstable();
    for e in keys {
        let sides = &edges[e];
        let pairs = match sides.as_slice() {
            [_] => Vec::new(),
            [p, q] if p.2 != q.2 || opts.reorient => {
                let same = key(mesh.triangles[p.0 as usize]) == key(mesh.triangles[q.0 as usize]);
                match why(p.0, q.0) {
                    _ if same => Vec::new(),
                    Some(Apart::Material) => {
                        report.material_seams += 1;
                        Vec::new()
                    }
                    Some(Apart::Hard) => {
                        report.hard_edge_seams += 1;
                        Vec::new()
                    }
                    None => vec![(0, 1)],
                }
            }
            [_, _] => {
                report.orientation_seams += 1;
                Vec::new()
            }
            _ => {
                report.non_manifold_edges += 1;
                let p = pair_radially(mesh, e.0, e.1, sides, &|t, u| why(t, u).is_none());
                report.unpaired_faces += sides.len() - 2 * p.len();
                p
            }
        };
        for (i, j) in pairs {
            let (hi, hj) = (sides[i], sides[j]);
            twin[3 * hi.0 as usize + hi.1 as usize] = 3 * hj.0 + hj.1 as u32;
            twin[3 * hj.0 as usize + hj.1 as usize] = 3 * hi.0 + hi.1 as u32;
        }
    }
    drop(edges);
    let flip = if opts.reorient {
        let (flip, cuts) = orient(mesh, &mut twin);
        report.orientation_seams += cuts;
        report.faces_reoriented = flip.iter().filter(|&&f| f).count();
        flip
    } else {
        Vec::new()
    };
    let reoriented: Vec<bool> = if flip.iter().any(|&f| f) {
        mesh.tri_face.iter().map(|&f| flip[f as usize]).collect()
    } else {
        Vec::new()
    };
    let mut detached = vec![false; mesh.num_faces()];
    let mut round = 0;
    loop {
        let out = build(mesh, &twin, &detached, &reoriented);
        let wt = Topology::new(&out.mesh);
        // A triangle at each remaining defect (for a vertex: the first triangle on it).
        let mut first_tri = vec![NONE; out.mesh.positions.len()];
        if !wt.non_manifold_vertices.is_empty() {
            for (t, tri) in out.mesh.triangles.iter().enumerate().rev() {
                for &v in tri {
                    first_tri[v as usize] = t as u32;
                }
            }
        }
        let bad: Vec<u32> = (wt.non_manifold_edges.iter().map(|e| e.3))
            .chain(wt.orientation_flips.iter().flat_map(|f| [f.0, f.1]))
            .chain(
                wt.non_manifold_vertices
                    .iter()
                    .map(|&(v, _)| first_tri[v as usize]),
            )
            .filter(|&t| t != NONE)
            .collect();
        // Four rounds at most: each detaches whole faces, which cannot fail again.
        if bad.is_empty() || round == 3 {
            let mut report = report;
            report.faces_detached = detached.iter().filter(|&&d| d).count();
            report.vertices_added = out.xref.len() - nv;
            report.pieces_added = wt.components.len().saturating_sub(topo.components.len());
            return Repaired {
                mesh: out.mesh,
                topo: wt,
                xref: out.xref,
                reoriented,
                report,
            };
        }
        for t in bad {
            if let Some(&f) = mesh.tri_face.get(t as usize) {
                detached[f as usize] = true;
            }
        }
        round += 1;
    }
}

/// Whether half-edges `h` and `g` start at the same vertex (traverse their edge the same way).
fn same_start(mesh: &Mesh, h: usize, g: usize) -> bool {
    mesh.triangles[h / 3][h % 3] == mesh.triangles[g / 3][g % 3]
}

/// Orients every piece joined by `twin` for flattening (module doc): per face, whether it is
/// reversed, and how many pairs were cut (removed from `twin`) to make the pieces orientable.
fn orient(mesh: &Mesh, twin: &mut [u32]) -> (Vec<bool>, usize) {
    let nf = mesh.num_faces();
    // Triangles of each face (CSR; a face's triangles are consecutive).
    let mut first = vec![0u32; nf + 1];
    for &f in &mesh.tri_face {
        first[f as usize + 1] += 1;
    }
    for f in 0..nf {
        first[f + 1] += first[f];
    }
    let normals = mesh.area_normals();
    let mut flip = vec![false; nf];
    let mut piece = vec![u32::MAX; nf];
    // Per piece, the area kept as written and the area reversed.
    let mut area: Vec<[f64; 2]> = Vec::new();
    let mut cuts = 0;
    let mut queue = std::collections::VecDeque::new();
    for f0 in 0..nf {
        if piece[f0] != u32::MAX {
            continue;
        }
        let id = area.len() as u32;
        area.push([0.0; 2]);
        piece[f0] = id;
        queue.push_back(f0);
        while let Some(f) = queue.pop_front() {
            for t in first[f]..first[f + 1] {
                let t = t as usize;
                let n = normals[t];
                area[id as usize][flip[f] as usize] += dot(n, n).sqrt();
                for h in 3 * t..3 * t + 3 {
                    let g = twin[h];
                    if g == NONE {
                        continue;
                    }
                    let fu = mesh.tri_face[g as usize / 3] as usize;
                    if fu == f {
                        continue;
                    }
                    let want = flip[f] ^ same_start(mesh, h, g as usize);
                    if piece[fu] == u32::MAX {
                        piece[fu] = id;
                        flip[fu] = want;
                        queue.push_back(fu);
                    } else if flip[fu] != want {
                        twin[h] = NONE;
                        twin[g as usize] = NONE;
                        cuts += 1;
                    }
                }
            }
        }
    }
    for f in 0..nf {
        let [kept, reversed] = area[piece[f] as usize];
        if reversed > kept {
            flip[f] = !flip[f];
        }
    }
    (flip, cuts)
}

struct Built {
    mesh: Mesh,
    xref: Vec<u32>,
}

/// The working mesh for the pairing `twin` (half-edges of a pair traverse their edge either
/// way), with the faces in `detached` on vertices of their own and the triangles in
/// `reversed` (empty: none) with corners 1 and 2 swapped.
fn build(mesh: &Mesh, twin: &[u32], detached: &[bool], reversed: &[bool]) -> Built {
    let nt = mesh.triangles.len();
    let nv = mesh.positions.len();
    // Corners 3t + k; a polygon corner's triangles' corners are one class.
    let mut parent: Vec<u32> = (0..3 * nt as u32).collect();
    let mut poly_first: Vec<u32> = vec![NONE; mesh.face_vertices.len()];
    let mut corner_of = vec![NONE; 3 * nt];
    for t in 0..nt {
        for k in 0..3 {
            if let Some(j) = mesh.triangle_corner(t, k) {
                corner_of[3 * t + k] = j as u32;
                match poly_first[j] {
                    NONE => poly_first[j] = (3 * t + k) as u32,
                    c => union(&mut parent, c, (3 * t + k) as u32),
                }
            }
        }
    }
    let face = |t: usize| mesh.tri_face[t] as usize;
    for h in 0..3 * nt {
        let g = twin[h] as usize;
        if twin[h] == NONE || g < h || detached[face(h / 3)] || detached[face(g / 3)] {
            continue;
        }
        // h: a → b in triangle h/3. Where g is b → a, the corner of a in g is next(g); where
        // g is a → b too (joined for reorientation), it is g.
        let next = |x: usize| 3 * (x / 3) + (x % 3 + 1) % 3;
        if same_start(mesh, h, g) {
            union(&mut parent, h as u32, g as u32);
            union(&mut parent, next(h) as u32, next(g) as u32);
        } else {
            union(&mut parent, h as u32, next(g) as u32);
            union(&mut parent, next(h) as u32, g as u32);
        }
    }
    // Each class's vertex: the first class of an input vertex keeps it, later ones are added.
    let mut xref: Vec<u32> = (0..nv as u32).collect();
    let mut taken = vec![false; nv];
    let mut class_vertex: std::collections::HashMap<u32, u32> = Default::default();
    let mut tris = mesh.triangles.clone();
    for t in 0..nt {
        for k in 0..3 {
            let v = mesh.triangles[t][k];
            let root = find(&mut parent, (3 * t + k) as u32);
            let w = *class_vertex.entry(root).or_insert_with(|| {
                if !taken[v as usize] {
                    taken[v as usize] = true;
                    v
                } else {
                    xref.push(v);
                    (xref.len() - 1) as u32
                }
            });
            tris[t][k] = w;
        }
    }
    let mut face_vertices = mesh.face_vertices.clone();
    for (c, &j) in corner_of.iter().enumerate() {
        if j != NONE {
            face_vertices[j as usize] = tris[c / 3][c % 3];
        }
    }
    for (t, tri) in tris.iter_mut().enumerate() {
        if reversed.get(t) == Some(&true) {
            tri.swap(1, 2);
        }
    }
    let mut out = mesh.clone();
    out.positions = xref.iter().map(|&v| mesh.positions[v as usize]).collect();
    out.vertex_line = xref
        .iter()
        .map(|&v| mesh.vertex_line.get(v as usize).copied().unwrap_or(0))
        .collect();
    out.triangles = tris;
    out.face_vertices = face_vertices;
    Built { mesh: out, xref }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(p: &[[f64; 3]], t: &[[u32; 3]]) -> Mesh {
        Mesh::from_triangles(p.to_vec(), t.to_vec()).unwrap()
    }

    /// The working mesh is manifold, consistently oriented, and each corner is its input
    /// corner's vertex.
    fn clean(m: &Mesh, r: &Repaired) {
        let t = Topology::new(&r.mesh);
        assert!(
            t.non_manifold_edges.is_empty(),
            "{:?}",
            t.non_manifold_edges
        );
        assert!(t.non_manifold_vertices.is_empty());
        assert!(t.orientation_flips.is_empty());
        for (w, tri) in r.mesh.triangles.iter().enumerate() {
            let mut tri = tri.map(|v| r.xref[v as usize]);
            if r.reoriented.get(w) == Some(&true) {
                tri.swap(1, 2);
            }
            assert_eq!(tri, m.triangles[w]);
        }
        assert_eq!(r.mesh.positions.len(), r.xref.len());
    }

    #[test]
    fn a_clean_mesh_comes_back_unchanged() {
        let m = mesh(
            &[[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]],
            &[[0, 1, 2], [1, 3, 2]],
        );
        let r = repair(&m, &Topology::new(&m), &RepairOptions::default());
        assert!(!r.report.any(), "{:?}", r.report);
        assert_eq!(r.mesh.triangles, m.triangles);
        assert_eq!(r.xref, [0, 1, 2, 3]);
    }

    #[test]
    fn three_sheets_on_one_edge_pair_by_direction_and_angle() {
        // Edge 0–1 along x; fins at 0°, 100° and 200° about it.
        let fin = |deg: f64| {
            let a = deg.to_radians();
            [0.5, a.cos(), a.sin()]
        };
        let p = [[0., 0., 0.], [1., 0., 0.], fin(0.0), fin(100.0), fin(200.0)];
        // Fin 0 traverses 0 → 1, fins 1 and 2 traverse 1 → 0.
        let m = mesh(&p, &[[0, 1, 2], [1, 0, 3], [1, 0, 4]]);
        let r = repair(&m, &Topology::new(&m), &RepairOptions::default());
        clean(&m, &r);
        assert_eq!(r.report.non_manifold_edges, 1);
        assert_eq!(r.report.unpaired_faces, 1);
        // Fin 0 (forward) pairs with the next backward fin counter-clockwise: fin 1 at 100°.
        let t = &r.mesh.triangles;
        let shares = |a: usize, b: usize| t[a].iter().filter(|v| t[b].contains(v)).count();
        assert_eq!(shares(0, 1), 2);
        assert_eq!(shares(0, 2), 0);
        assert_eq!(r.report.vertices_added, 2);
        // The seam is the unpaired fin's copy of edge 0–1: its two ends and nothing else (the
        // fins' outer edges were boundary in the input already).
        let seam = r.seam_vertices(&m);
        let mut want = vec![false; r.mesh.num_vertices()];
        for &v in &t[2] {
            want[v as usize] = r.xref[v as usize] <= 1;
        }
        assert_eq!(seam, want);
    }

    #[test]
    fn a_double_sided_sheet_on_shared_vertices_becomes_two_sheets() {
        // A strip of two triangles and its mirror copy on the same vertices.
        let p = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
        let top = [[0, 1, 2], [1, 3, 2]];
        let bottom = [[0, 2, 1], [1, 2, 3]];
        let m = mesh(&p, &[top[0], bottom[0], top[1], bottom[1]]);
        let r = repair(&m, &Topology::new(&m), &RepairOptions::default());
        clean(&m, &r);
        assert_eq!(r.report.duplicate_triangles, 2);
        let t = &r.mesh.triangles;
        let shares = |a: usize, b: usize| t[a].iter().filter(|v| t[b].contains(v)).count();
        // Each side keeps its shared edge, and the two sides share no vertex.
        assert_eq!(shares(0, 2), 2);
        assert_eq!(shares(1, 3), 2);
        assert_eq!(shares(0, 1) + shares(0, 3) + shares(2, 1) + shares(2, 3), 0);
    }

    #[test]
    fn same_direction_edges_become_seams() {
        let p = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
        // The second triangle is wound against the first.
        let m = mesh(&p, &[[0, 1, 2], [1, 2, 3]]);
        let r = repair(&m, &Topology::new(&m), &RepairOptions::default());
        clean(&m, &r);
        assert_eq!(r.report.orientation_seams, 1);
        assert_eq!(r.report.vertices_added, 2);
    }

    const REORIENT: RepairOptions = RepairOptions {
        materials: false,
        hard_angle: None,
        reorient: true,
    };

    #[test]
    fn a_face_wound_against_its_neighbour_is_reversed_not_cut() {
        let p = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.], [1., 1., 0.]];
        let m = mesh(&p, &[[0, 1, 2], [1, 2, 3]]);
        let r = repair(&m, &Topology::new(&m), &REORIENT);
        clean(&m, &r);
        assert_eq!(r.report.orientation_seams, 0);
        assert_eq!(r.report.faces_reoriented, 1);
        assert_eq!(r.report.vertices_added, 0);
        // Equal areas: the first face keeps its winding.
        assert_eq!(r.reoriented, [false, true]);
    }

    /// A `w × w` grid of unit squares in the plane, two triangles each.
    fn grid(w: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let p = (0..=w)
            .flat_map(|j| (0..=w).map(move |i| [i as f64, j as f64, 0.0]))
            .collect();
        let v = |i: u32, j: u32| j * (w + 1) + i;
        let t = (0..w)
            .flat_map(|j| {
                (0..w).flat_map(move |i| {
                    [
                        [v(i, j), v(i + 1, j), v(i + 1, j + 1)],
                        [v(i, j), v(i + 1, j + 1), v(i, j + 1)],
                    ]
                })
            })
            .collect();
        (p, t)
    }

    #[test]
    fn a_flipped_patch_is_reversed_and_the_rest_kept() {
        let (p, mut t) = grid(6);
        // Flip the four squares of the middle 2 × 2 block (8 triangles).
        let mut flipped = Vec::new();
        for j in 2..4 {
            for i in 2..4 {
                for k in 0..2 {
                    let tr = ((j * 6 + i) * 2 + k) as usize;
                    t[tr].swap(1, 2);
                    flipped.push(tr);
                }
            }
        }
        let m = mesh(&p, &t);
        let r = repair(&m, &Topology::new(&m), &REORIENT);
        clean(&m, &r);
        assert_eq!(r.report.faces_reoriented, 8);
        assert_eq!(r.report.orientation_seams, 0);
        assert_eq!(r.mesh.positions.len(), p.len());
        for (tr, &rev) in r.reoriented.iter().enumerate() {
            assert_eq!(rev, flipped.contains(&tr), "triangle {tr}");
        }
        // Without reorientation the patch is cut out along its 8 boundary edges.
        let seams = repair(&m, &Topology::new(&m), &RepairOptions::default());
        clean(&m, &seams);
        assert_eq!(seams.report.orientation_seams, 8);
        assert!(seams.reoriented.is_empty());
    }

    #[test]
    fn a_moebius_strip_is_cut_until_orientable() {
        // n quads about a circle with a half twist: the last joins top to bottom.
        let n = 24u32;
        let mut p = Vec::new();
        for i in 0..n {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let (c, d) = ([3.0 * a.cos(), 3.0 * a.sin(), 0.0], (a / 2.0).cos());
            let z = (a / 2.0).sin();
            for s in [1.0, -1.0] {
                p.push([
                    c[0] * (1.0 + s * d / 3.0),
                    c[1] * (1.0 + s * d / 3.0),
                    s * z,
                ]);
            }
        }
        let (top, bot) = (|i: u32| 2 * (i % n), |i: u32| 2 * (i % n) + 1);
        let mut t = Vec::new();
        for i in 0..n {
            let (t0, b0) = (top(i), bot(i));
            let (t1, b1) = if i + 1 == n {
                (bot(0), top(0))
            } else {
                (top(i + 1), bot(i + 1))
            };
            t.push([t0, b0, b1]);
            t.push([t0, b1, t1]);
        }
        let m = mesh(&p, &t);
        let topo = Topology::new(&m);
        assert!(
            !topo.orientation_flips.is_empty(),
            "the strip is not orientable"
        );
        let r = repair(&m, &topo, &REORIENT);
        clean(&m, &r);
        assert!(r.report.orientation_seams >= 1);
        // Cut open once, it is a single strip: one component, one boundary loop.
        let wt = Topology::new(&r.mesh);
        assert_eq!(wt.boundary_loops.len(), 1);
    }
}
