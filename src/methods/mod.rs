//! Parameterization methods, one file each, all of one shape ([`spec::MethodSpec`]) and listed
//! once in [`registry`]. Each works on one connected component; [`crate::unwrap()`] validates,
//! splits meshes into components, runs the method on each and lays them out.
//!
//! Below the method files: [`options`] (every method's options), [`spec`] (the method shape) and
//! [`iterative`] (the solver loop ARAP and SLIM share). Methods import `geometry`, `solve`,
//! `backend` and `mesh`, never `gpu`, `atlas` or the CLI.

pub mod abf;
pub mod arap;
pub mod iterative;
pub mod lscm;
pub mod options;
#[cfg(test)]
mod plane;
pub mod registry;
pub mod scp;
pub mod slim;
pub mod spec;
pub mod tutte;

pub(crate) use crate::geometry::dist3;
pub use crate::geometry::{Prepared, diameter_pair};
pub use iterative::{DEFAULT_TOL, Iterative, Stop};
pub use options::{Method, UnwrapOptions};
pub use spec::{MethodOutput, MethodSpec, Needs};

#[cfg(test)]
pub(crate) mod tests {
    use crate::mesh::Mesh;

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
