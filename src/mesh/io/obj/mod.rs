//! OBJ (Wavefront): the reader and UV read-back ([`read`]: a line scan plus `tobj`) and the
//! writer that replaces the UV set ([`write`]).
//!
//! Imports only its two children; they import `io::common` and `io::atomic`, no other format.

mod read;
mod write;

pub(crate) use read::{load_uv_mesh, parse};
pub use write::{write_obj_with_uv, write_obj_with_uv_corners};
