//! Looking methods up by name in [`METHODS`] (declared, one line a method, by the `methods!`
//! list in `methods/mod.rs`). The CLI's `--method` values, labels and help, the batch's energy
//! column and [`crate::unwrap()`]'s dispatch all read it.
//!
//! Imports [`super::spec`], [`super::options`] and `error` only.

pub use super::METHODS;
use super::options::Method;
use super::spec::MethodSpec;
use crate::error::{Error, Result};

/// The method of a CLI name or alias.
pub fn find(name: &str) -> Option<&'static dyn MethodSpec> {
    METHODS
        .iter()
        .copied()
        .find(|m| m.name() == name || m.aliases().contains(&name))
}

/// The method of a CLI name or alias, as the options' key.
pub fn method(name: &str) -> Option<Method> {
    find(name).map(|m| Method::from_name(m.name()))
}

/// The registry entry of a method.
pub fn spec(m: Method) -> Result<&'static dyn MethodSpec> {
    find(m.name()).ok_or_else(|| Error::Invalid(format!("unknown method '{}'", m.name())))
}

/// Every CLI name, aliases after their method's name.
pub fn names() -> Vec<&'static str> {
    METHODS
        .iter()
        .flat_map(|m| std::iter::once(m.name()).chain(m.aliases().iter().copied()))
        .collect()
}
