//! Parameterization methods, one file each. Each works on one connected component; the
//! one-shot [`crate::param`] splits meshes into components and lays them out.

pub mod abf;
pub mod arap;
pub mod lscm;
pub mod scp;
pub mod slim;
pub mod tutte;

use crate::geometry::{CotanWeights, Frames};
use crate::mesh::{Mesh, Topology};

/// A mesh with everything methods precompute from it: topology, frames, cotangent weights.
pub struct Prepared {
    pub mesh: Mesh,
    pub topo: Topology,
    pub frames: Frames,
    pub cot: CotanWeights,
}

impl Prepared {
    pub fn new(mesh: Mesh) -> Prepared {
        let topo = Topology::new(&mesh);
        let frames = Frames::new(&mesh);
        let cot = CotanWeights::new(&mesh);
        Prepared {
            mesh,
            topo,
            frames,
            cot,
        }
    }
    pub fn total_area(&self) -> f64 {
        self.frames.total_area()
    }
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    glam::DVec3::from_array(a).distance(glam::DVec3::from_array(b))
}

/// The exact diameter of a point set: the pair `(i, j)`, `i < j`, farthest apart (ties to the
/// lexicographically smallest pair), by branch and bound around the centroid, which prunes a
/// point `p` once `|p - c| + max_q |q - c|` cannot beat the best pair found.
pub fn diameter_pair(points: &[[f64; 3]], ids: &[u32]) -> Option<(u32, u32, f64)> {
    if ids.len() < 2 {
        return None;
    }
    let m = ids.len() as f64;
    let mut c = [0.0; 3];
    for &i in ids {
        for k in 0..3 {
            c[k] += points[i as usize][k] / m;
        }
    }
    let mut order: Vec<(f64, u32)> = ids
        .iter()
        .map(|&i| (dist3(points[i as usize], c), i))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut best: Option<(u32, u32, f64)> = None;
    let rmax = order[0].0;
    // Exact bound slack for rounding in the triangle inequality.
    let slack = 1e-12 * (rmax + 1e-300);
    for a in 0..order.len() {
        let (ra, ia) = order[a];
        if let Some((_, _, d)) = best
            && ra + rmax < d - slack
        {
            break;
        }
        for &(rb, ib) in order.iter() {
            if ib == ia {
                continue;
            }
            if let Some((_, _, d)) = best
                && ra + rb < d - slack
            {
                break;
            }
            let d = dist3(points[ia as usize], points[ib as usize]);
            let (lo, hi) = if ia < ib { (ia, ib) } else { (ib, ia) };
            let better = match best {
                None => true,
                Some((bl, bh, bd)) => d > bd || (d == bd && (lo, hi) < (bl, bh)),
            };
            if better {
                best = Some((lo, hi, d));
            }
        }
    }
    best
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A closed octahedron, outward oriented (test input for the closed-mesh errors).
    pub(crate) fn octahedron() -> Mesh {
        let pos = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ];
        let tris = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        Mesh::from_triangles(pos, tris).expect("octahedron")
    }

    #[test]
    fn diameter_matches_brute_force() {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in [2usize, 3, 10, 200] {
            for _ in 0..20 {
                let pts: Vec<[f64; 3]> = (0..n).map(|_| [rnd(), rnd(), rnd() * 0.1]).collect();
                let ids: Vec<u32> = (0..n as u32).collect();
                let (i, j, d) = diameter_pair(&pts, &ids).unwrap();
                let mut bd = -1.0;
                for a in 0..n {
                    for b in a + 1..n {
                        bd = f64::max(bd, dist3(pts[a], pts[b]));
                    }
                }
                assert_eq!(d, bd);
                assert_eq!(dist3(pts[i as usize], pts[j as usize]), bd);
            }
        }
    }
}
