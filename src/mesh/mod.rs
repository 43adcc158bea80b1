//! Mesh types, file I/O, topology and validation.

pub mod cut;
pub mod gltf;
pub mod io;
pub mod ply;
pub mod topology;
pub mod types;
pub mod validate;

pub use topology::Topology;
pub use types::{Format, Mesh};
