//! Mesh types, file I/O, topology and validation.

pub mod cut;
pub mod io;
pub mod topology;
pub mod types;
pub mod validate;

pub use io::{gltf, ply};
pub use topology::Topology;
pub use types::{Format, Mesh};
