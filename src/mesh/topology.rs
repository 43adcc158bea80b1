//! Half-edge topology: twins, boundary loops, components, Euler characteristic and genus,
//! non-manifold edges and vertices, orientation consistency.
//!
//! Imports only `mesh::types`.

use super::Mesh;

/// No half-edge / no vertex.
pub const NONE: u32 = u32::MAX;

/// Connectivity of a triangle mesh. Half-edge `h = 3t + k` runs from corner `k` of triangle `t`
/// to corner `k+1`.
#[derive(Debug, Clone)]
pub struct Topology {
    pub num_vertices: usize,
    /// The triangles the topology was built from.
    pub triangles: Vec<[u32; 3]>,
    /// Opposite half-edge of each half-edge, or `NONE` on the boundary or at a defective edge.
    pub twin: Vec<u32>,
    /// One outgoing half-edge per vertex (a boundary one when the vertex is on the boundary).
    pub out: Vec<u32>,
    /// Edges used by three or more triangles: `(a, b, count, first triangle)`.
    pub non_manifold_edges: Vec<(u32, u32, usize, u32)>,
    /// Vertices whose triangles form several fans: `(vertex, fans)`.
    pub non_manifold_vertices: Vec<(u32, usize)>,
    /// Edges whose two triangles traverse them the same way: `(triangle, other triangle)`.
    pub orientation_flips: Vec<(u32, u32)>,
    /// Boundary loops as vertex cycles, following the triangles' orientation.
    pub boundary_loops: Vec<Vec<u32>>,
    /// Component of each triangle (triangles connected through shared vertices).
    pub tri_component: Vec<u32>,
    pub components: Vec<Component>,
    /// Vertices used by no triangle.
    pub unreferenced: Vec<u32>,
    /// Number of distinct edges.
    pub num_edges: usize,
    /// Is the vertex on a boundary?
    pub on_boundary: Vec<bool>,
}

/// One connected component.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Component {
    pub vertices: usize,
    pub edges: usize,
    pub triangles: usize,
    /// Indices into `Topology::boundary_loops`.
    pub boundary_loops: Vec<usize>,
    /// `V - E + F`.
    pub euler: i64,
    /// `(2 - χ - b) / 2`; half-integers mean the component is not an orientable manifold.
    pub genus: f64,
}

/// Disjoint sets over `0..n` (path halving; the smaller root wins, so results do not depend on
/// the order of unions beyond their sets).
pub(crate) struct Dsu(Vec<u32>);
impl Dsu {
    pub(crate) fn new(n: usize) -> Dsu {
        Dsu((0..n as u32).collect())
    }
    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let p = self.0[x as usize];
            self.0[x as usize] = self.0[p as usize];
            x = p;
        }
        x
    }
    /// Joins the sets of `a` and `b`; false when they were one already.
    pub(crate) fn union(&mut self, a: u32, b: u32) -> bool {
        let (a, b) = (self.find(a), self.find(b));
        if a == b {
            return false;
        }
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        self.0[hi as usize] = lo;
        true
    }
}

impl Topology {
    pub fn new(mesh: &Mesh) -> Topology {
        let nv = mesh.positions.len();
        let nt = mesh.triangles.len();
        let tris = &mesh.triangles;
        let he_from = |h: usize| tris[h / 3][h % 3];
        let he_to = |h: usize| tris[h / 3][(h % 3 + 1) % 3];

        // Group half-edges by undirected edge: ordered by (lower end, upper end, half-edge),
        // a counting sort on the lower end (stable, so half-edges stay in order), then each
        // vertex's few entries by the upper end.
        let ends: Vec<(u32, u32)> = (0..3 * nt)
            .map(|h| {
                let (a, b) = (he_from(h), he_to(h));
                if a < b { (a, b) } else { (b, a) }
            })
            .collect();
        let mut start = vec![0usize; nv + 1];
        for &(lo, _) in &ends {
            start[lo as usize + 1] += 1;
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut order = vec![0u32; 3 * nt];
        let mut next = start.clone();
        for (h, &(lo, _)) in ends.iter().enumerate() {
            order[next[lo as usize]] = h as u32;
            next[lo as usize] += 1;
        }
        for v in 0..nv {
            order[start[v]..start[v + 1]].sort_by_key(|&h| ends[h as usize].1);
        }

        // Runs of `order` that share one undirected edge.
        let mut groups: Vec<std::ops::Range<usize>> = Vec::new();
        {
            let mut i = 0;
            while i < order.len() {
                let k0 = ends[order[i] as usize];
                let mut j = i + 1;
                while j < order.len() && ends[order[j] as usize] == k0 {
                    j += 1;
                }
                groups.push(i..j);
                i = j;
            }
        }

        let mut twin = vec![NONE; 3 * nt];
        let mut non_manifold_edges = Vec::new();
        let mut orientation_flips = Vec::new();
        let mut num_edges = 0;
        // Corner union-find for fans: corner id = half-edge id (corner k of t ↔ half-edge 3t+k).
        let mut fans = Dsu::new(3 * nt);
        for g in &groups {
            num_edges += 1;
            let group = &order[g.clone()];
            let degenerate = he_from(group[0] as usize) == he_to(group[0] as usize);
            if degenerate {
                // An edge from a vertex to itself (a face repeating a vertex): validation reports it.
            } else if group.len() == 2 {
                let (h1, h2) = (group[0] as usize, group[1] as usize);
                let (t1, t2) = (h1 / 3, h2 / 3);
                let opposite = he_from(h1) == he_to(h2);
                if opposite {
                    twin[h1] = h2 as u32;
                    twin[h2] = h1 as u32;
                } else {
                    orientation_flips.push((t1.min(t2) as u32, t1.max(t2) as u32));
                }
                // Join the fans of both ends across this edge (orientation aside).
                let corner = |h: usize, v: u32| {
                    let t = h / 3;
                    (0..3)
                        .map(|k| 3 * t + k)
                        .find(|&c| tris[t][c % 3] == v)
                        // Both triangles contain both ends of their shared edge.
                        .unwrap_or(3 * t) as u32
                };
                for v in [he_from(h1), he_to(h1)] {
                    fans.union(corner(h1, v), corner(h2, v));
                }
            } else if group.len() >= 3 {
                let h = group[0] as usize;
                non_manifold_edges.push((
                    he_from(h).min(he_to(h)),
                    he_from(h).max(he_to(h)),
                    group.len(),
                    (h / 3) as u32,
                ));
            }
        }

        // Fans per vertex.
        let mut fan_roots: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for c in 0..3 * nt {
            let v = tris[c / 3][c % 3] as usize;
            let r = fans.find(c as u32);
            if !fan_roots[v].contains(&r) {
                fan_roots[v].push(r);
            }
        }
        let non_manifold_vertices: Vec<(u32, usize)> = fan_roots
            .iter()
            .enumerate()
            .filter(|(_, r)| r.len() > 1)
            .map(|(v, r)| (v as u32, r.len()))
            .collect();
        drop(fan_roots);

        // Outgoing half-edges; prefer a boundary one.
        let mut out = vec![NONE; nv];
        let mut on_boundary = vec![false; nv];
        let is_boundary_he = |h: usize, twin: &[u32]| twin[h] == NONE && he_from(h) != he_to(h);
        let mut non_manifold_he = vec![false; 3 * nt];
        for g in groups.iter().filter(|g| g.len() > 2) {
            for &h in &order[g.clone()] {
                non_manifold_he[h as usize] = true;
            }
        }
        for h in 0..3 * nt {
            let v = he_from(h) as usize;
            let b = is_boundary_he(h, &twin) && !non_manifold_he[h];
            if b {
                on_boundary[v] = true;
                on_boundary[he_to(h) as usize] = true;
            }
            if out[v] == NONE || (b && !is_boundary_he(out[v] as usize, &twin)) {
                out[v] = h as u32;
            }
        }

        // Boundary loops: follow boundary half-edges a→b, then the boundary half-edge leaving b.
        let mut bnd_out: Vec<Vec<u32>> = vec![Vec::new(); nv];
        for h in 0..3 * nt {
            if is_boundary_he(h, &twin) && !non_manifold_he[h] {
                // Half-edges of an orientation flip have no twin but are interior: skip them.
                bnd_out[he_from(h) as usize].push(h as u32);
            }
        }
        let mut flip_he = vec![false; 3 * nt];
        for g in groups.iter().filter(|g| g.len() == 2) {
            if twin[order[g.start] as usize] == NONE {
                flip_he[order[g.start] as usize] = true;
                flip_he[order[g.start + 1] as usize] = true;
            }
        }
        for v in bnd_out.iter_mut() {
            v.retain(|&h| !flip_he[h as usize]);
        }
        on_boundary.iter_mut().for_each(|b| *b = false);
        for h in 0..3 * nt {
            if is_boundary_he(h, &twin) && !non_manifold_he[h] && !flip_he[h] {
                on_boundary[he_from(h) as usize] = true;
                on_boundary[he_to(h) as usize] = true;
            }
        }
        let mut used = vec![false; 3 * nt];
        let mut boundary_loops = Vec::new();
        for start in 0..3 * nt {
            if used[start]
                || flip_he[start]
                || !is_boundary_he(start, &twin)
                || non_manifold_he[start]
            {
                continue;
            }
            let mut lp = Vec::new();
            let mut h = start;
            loop {
                used[h] = true;
                lp.push(he_from(h));
                let b = he_to(h) as usize;
                match bnd_out[b].iter().find(|&&x| !used[x as usize]) {
                    Some(&n) => h = n as usize,
                    None => break,
                }
            }
            boundary_loops.push(lp);
        }

        // Components through shared vertices.
        let mut vd = Dsu::new(nv);
        for t in tris {
            vd.union(t[0], t[1]);
            vd.union(t[0], t[2]);
        }
        let referenced = mesh.referenced();
        let unreferenced: Vec<u32> = (0..nv as u32)
            .filter(|&v| !referenced[v as usize])
            .collect();
        let mut comp_of_root = std::collections::HashMap::new();
        let mut tri_component = Vec::with_capacity(nt);
        for t in tris {
            let r = vd.find(t[0]);
            let n = comp_of_root.len() as u32;
            tri_component.push(*comp_of_root.entry(r).or_insert(n));
        }
        let nc = comp_of_root.len();
        let mut components = vec![
            Component {
                vertices: 0,
                edges: 0,
                triangles: 0,
                boundary_loops: vec![],
                euler: 0,
                genus: 0.0
            };
            nc
        ];
        for v in 0..nv {
            if referenced[v] {
                let c = comp_of_root[&vd.find(v as u32)];
                components[c as usize].vertices += 1;
            }
        }
        for &c in &tri_component {
            components[c as usize].triangles += 1;
        }
        for g in &groups {
            let c = tri_component[order[g.start] as usize / 3];
            components[c as usize].edges += 1;
        }
        for (l, lp) in boundary_loops.iter().enumerate() {
            let c = comp_of_root[&vd.find(lp[0])];
            components[c as usize].boundary_loops.push(l);
        }
        for c in components.iter_mut() {
            c.euler = c.vertices as i64 - c.edges as i64 + c.triangles as i64;
            c.genus = (2.0 - c.euler as f64 - c.boundary_loops.len() as f64) / 2.0;
        }

        Topology {
            num_vertices: nv,
            triangles: tris.clone(),
            twin,
            out,
            non_manifold_edges,
            non_manifold_vertices,
            orientation_flips,
            boundary_loops,
            tri_component,
            components,
            unreferenced,
            num_edges,
            on_boundary,
        }
    }

    /// Is the mesh a consistently oriented 2-manifold (with or without boundary)?
    pub fn is_manifold(&self) -> bool {
        self.non_manifold_edges.is_empty()
            && self.non_manifold_vertices.is_empty()
            && self.orientation_flips.is_empty()
    }

    /// Sum of Euler characteristics.
    pub fn euler(&self) -> i64 {
        self.components.iter().map(|c| c.euler).sum()
    }

    /// Counter-clockwise ordered neighbours of an interior manifold vertex, or `None` on the
    /// boundary or where the fan does not close.
    pub fn interior_ring(&self, v: usize) -> Option<Vec<u32>> {
        if self.on_boundary[v] || self.out[v] == NONE {
            return None;
        }
        let start = self.out[v] as usize;
        let mut ring = Vec::new();
        let mut h = start;
        loop {
            // h = v -> j
            let t = h / 3;
            let k = h % 3;
            ring.push(self.triangles[t][(k + 1) % 3]);
            let prev = 3 * t + (k + 2) % 3; // k2 -> v
            let tw = self.twin[prev];
            if tw == NONE {
                return None;
            }
            h = tw as usize;
            if h == start {
                break;
            }
            if ring.len() > self.twin.len() {
                return None;
            }
        }
        Some(ring)
    }

    /// Start vertex of half-edge `h`.
    #[inline]
    pub fn from(&self, h: usize) -> u32 {
        self.triangles[h / 3][h % 3]
    }
    /// End vertex of half-edge `h`.
    #[inline]
    pub fn to(&self, h: usize) -> u32 {
        self.triangles[h / 3][(h % 3 + 1) % 3]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Twins from a direct search over all half-edge pairs: `h` and `g` are twins when their
    /// undirected edge has exactly these two half-edges and they run opposite ways.
    fn brute_twins(tris: &[[u32; 3]]) -> Vec<u32> {
        let he = |h: usize| (tris[h / 3][h % 3], tris[h / 3][(h % 3 + 1) % 3]);
        let n = 3 * tris.len();
        let same = |h: usize, g: usize| {
            let ((a, b), (c, d)) = (he(h), he(g));
            (a, b) == (c, d) || (a, b) == (d, c)
        };
        (0..n)
            .map(|h| {
                let others: Vec<usize> = (0..n).filter(|&g| g != h && same(h, g)).collect();
                match others[..] {
                    [g] if he(g) == (he(h).1, he(h).0) => g as u32,
                    _ => NONE,
                }
            })
            .collect()
    }

    #[test]
    fn twins_match_a_brute_force_pairing() {
        // A 5×4 vertex grid (boundary edges), vertex ids scrambled so that the lower end of
        // an edge is not the first corner, plus a third triangle on one interior edge
        // (non-manifold) and one flipped triangle beside the grid.
        let (w, h) = (5u32, 4u32);
        let id = |x: u32, y: u32| (y * w + x) * 7 % (w * h);
        let mut tris = Vec::new();
        for y in 0..h - 1 {
            for x in 0..w - 1 {
                tris.push([id(x, y), id(x + 1, y), id(x + 1, y + 1)]);
                tris.push([id(x, y), id(x + 1, y + 1), id(x, y + 1)]);
            }
        }
        let extra = w * h;
        tris.push([id(1, 1), id(2, 2), extra]);
        tris.push([id(4, 3), extra + 1, id(4, 2)]);
        tris.push([id(4, 2), extra + 1, id(4, 3)]);
        let positions: Vec<[f64; 3]> = (0..extra + 2)
            .map(|v| [v as f64, (v * v % 11) as f64, 0.0])
            .collect();
        let mesh = Mesh::from_triangles(positions, tris.clone()).unwrap();
        let topo = Topology::new(&mesh);
        assert_eq!(topo.twin, brute_twins(&tris));
        assert!(topo.twin.iter().filter(|&&t| t != NONE).count() > 40);
    }
}
