//! Mesh types, file I/O, topology and validation.
//!
//! Imports nothing itself; its children import only each other and `error`, never anything above
//! `mesh`.

pub mod cut;
pub mod io;
pub mod repair;
pub mod topology;
pub mod types;
pub mod validate;

pub use io::{gltf, ply};
pub use topology::Topology;
pub use types::{Format, Mesh};
