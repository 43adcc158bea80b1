//! Parameterization methods, one file each, all of one shape ([`spec::MethodSpec`]) and listed
//! once, by one line of the `methods!` list below ([`METHODS`], looked up by [`registry`]).
//! Each works on one connected component; [`crate::unwrap()`] validates, splits meshes into
//! components, runs the method on each and lays them out.
//!
//! Below the method files: [`options`] (every method's options), [`spec`] (the method shape) and
//! [`iterative`] (the solver loop ARAP and SLIM share).
//!
//! Imports `geometry` only (and declares the method files); the method files import `geometry`,
//! `solve`, `backend`, `distortion` and `mesh`, never `gpu`, `atlas` or the CLI.

pub mod iterative;
pub mod options;
pub mod registry;
pub mod spec;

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
    pub tutte => [TUTTE_UNIFORM, TUTTE_COTAN, TUTTE_MVC, TUTTE_FLOATER],
    pub slim => [SLIM],
    pub abf => [ABF, LINEAR_ABF],
    pub scp => [SCP],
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
