//! Parameterization methods, one file each, all of one shape ([`spec::MethodSpec`]) and listed
//! once, by one line of the `methods!` list below ([`METHODS`], looked up by [`registry`]).
//! Each works on one connected component; [`crate::unwrap()`] validates, splits meshes into
//! components, runs the method on each and lays them out.
//!
//! Below the method files: [`options`] (every method's options), [`spec`] (the method shape),
//! [`iterative`] (the solver loop ARAP and SLIM share) and [`untangle`] (the flip repair the
//! angle-based methods use).
//!
//! Imports `geometry` only (and declares the method files); the method files import `geometry`,
//! `solve`, `backend`, `distortion` and `mesh`, never `gpu`, `atlas` or the CLI.

pub mod bff_cones;
pub mod bff_disk;
pub mod bijective;
pub mod flat_torus;
pub mod iterative;
pub mod options;
pub mod registry;
pub mod spec;
pub mod untangle;

/// Declares each method file as a module and lists its entries in [`METHODS`], in CLI order.
macro_rules! methods {
    ($($(#[$attr:meta])* $vis:vis $module:ident => [$($entry:ident),+]),* $(,)?) => {
        $($(#[$attr])* $vis mod $module;)*
        /// Every method, in the order the CLI lists them ([`registry`] looks them up).
        pub static METHODS: &[&dyn spec::MethodSpec] = &[$($(#[$attr])* $(&$module::$entry,)+)*];
    };
}

// The registry: a method is one file and one line here.
methods! {
    pub arap => [ARAP],
    pub lscm => [LSCM],
    pub tutte => [TUTTE_UNIFORM, TUTTE_COTAN, TUTTE_MVC, TUTTE_FLOATER, TUTTE_RELAXED],
    pub slim => [SLIM],
    pub abf => [ABF, LINEAR_ABF],
    pub scp => [SCP],
    pub bff => [BFF],
    pub orbifold => [ORBIFOLD],
    #[cfg(test)]
    plane => [PLANE],
}

pub(crate) use crate::geometry::dist3;
pub use crate::geometry::{Prepared, diameter_pair};
pub use iterative::{DEFAULT_TOL, Iterative, Stop};
pub use options::{Method, UnwrapOptions};
pub use spec::{MethodOutput, MethodSpec, Needs};

#[cfg(test)]
pub(crate) mod tests {
    use crate::mesh::Mesh;

    /// A disk of `rings` concentric rings, ring `k` of `6k` vertices at radius `k / rings`,
    /// neighbouring rings joined by a strip ordered by angle; counter-clockwise.
    pub(crate) fn hex_disk(rings: usize) -> (Vec<[f64; 2]>, Vec<[u32; 3]>) {
        let mut pts = vec![[0.0, 0.0]];
        let mut first = vec![0usize];
        for k in 1..=rings {
            first.push(pts.len());
            let m = 6 * k;
            for j in 0..m {
                let a = std::f64::consts::TAU * j as f64 / m as f64;
                let r = k as f64 / rings as f64;
                pts.push([r * a.cos(), r * a.sin()]);
            }
        }
        let mut tris = Vec::new();
        for k in 1..=rings {
            let (inner, outer) = (if k == 1 { 1 } else { 6 * (k - 1) }, 6 * k);
            let (fi, fo) = (first[k - 1], first[k]);
            let (mut i, mut o) = (0usize, 0usize);
            // Walk both rings by angle, closing the loop.
            while i < inner || o < outer {
                let ai = i as f64 / inner as f64;
                let ao = o as f64 / outer as f64;
                let vi = (fi + i % inner) as u32;
                let vo = (fo + o % outer) as u32;
                if o < outer && (i >= inner || ao + 0.5 / outer as f64 <= ai + 0.5 / inner as f64) {
                    tris.push([vi, vo, (fo + (o + 1) % outer) as u32]);
                    o += 1;
                } else if inner > 1 {
                    tris.push([vi, vo, (fi + (i + 1) % inner) as u32]);
                    i += 1;
                } else {
                    i += 1;
                }
            }
        }
        (pts, tris)
    }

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
}
