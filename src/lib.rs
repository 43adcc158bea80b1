//! unfold: triangle-mesh parameterization (UV unwrapping).
//!
//! Declares the modules and re-exports the main types; imports nothing itself. Imports between
//! modules go downwards only, lowest first: `error` and `limits`; `mesh` and `geometry`; `solve` and
//! `distortion`; `methods`, `backend` and `gpu` (one layer: a method picks a backend, the GPU
//! backend implements `backend`'s trait; no cycle between files); `atlas` and `render`; `unwrap`,
//! `report` and `param`; `align`, `compare`, `batch` and `cli` at the top.
//!
//! Data flow: `mesh::io` → [`Mesh`] → [`Topology`] → `mesh::validate` → [`unwrap()`] runs a
//! method of [`methods::registry`] (using `solve` and a [`backend`]) on each component → UVs →
//! [`distortion`] metrics → a typed [`report`] and the `mesh::io` writer.

// `!(x > 0.0)` is deliberate: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![allow(clippy::needless_range_loop)]

pub mod align;
pub mod atlas;
pub mod backend;
pub mod batch;
pub mod cli;
#[cfg(feature = "gpu")]
pub mod compare;
pub mod distortion;
pub mod error;
pub mod geometry;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod limits;
pub mod mesh;
pub mod methods;
pub mod param;
pub mod render;
pub mod report;
pub mod solve;
pub mod unwrap;

pub use error::{Error, GpuError, MeshError, MeshErrorKind, Result};
pub use mesh::{Mesh, Topology};
pub use unwrap::{UnwrapOptions, UnwrapResult, unwrap};

/// The README's examples, compiled as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
