//! The deprecated path `unfold::param` of [`crate::unwrap`](mod@crate::unwrap): every item is
//! re-exported, and the items whose names differ keep a deprecated alias.
//!
//! Imports `unwrap`, `methods::arap` and `geometry` only; nothing in the crate imports it.

pub use crate::unwrap::*;

/// Deprecated alias of [`crate::unwrap::UnwrapOptions`].
#[deprecated(note = "renamed to unfold::unwrap::UnwrapOptions")]
pub type ParamOptions = crate::unwrap::UnwrapOptions;

/// Deprecated alias of [`crate::unwrap::UnwrapResult`].
#[deprecated(note = "renamed to unfold::unwrap::UnwrapResult")]
pub type ParamResult = crate::unwrap::UnwrapResult;

/// Deprecated alias of [`crate::unwrap::unwrap()`].
#[deprecated(note = "renamed to unfold::unwrap()")]
pub fn param(
    mesh: &crate::Mesh,
    opts: &crate::unwrap::UnwrapOptions,
    progress: &mut dyn FnMut(&crate::unwrap::Progress) -> bool,
) -> crate::Result<crate::unwrap::UnwrapResult> {
    crate::unwrap::unwrap(mesh, opts, progress)
}

/// An ARAP solver on the chosen backend: a deprecated alias of
/// [`crate::methods::arap::Arap::on_backend`].
#[deprecated(note = "use unfold::methods::arap::Arap::on_backend")]
pub fn make_arap(
    p: &crate::geometry::Prepared,
    start: &[[f64; 2]],
    opts: crate::unwrap::ArapOptions,
    choice: crate::unwrap::Backend,
) -> crate::Result<crate::methods::arap::Arap> {
    crate::methods::arap::Arap::on_backend(p, start, opts, choice)
}
