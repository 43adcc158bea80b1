//! The list of methods: one line each. The CLI's `--method` values, labels and help, the batch's
//! energy column and [`crate::unwrap()`]'s dispatch all read it.
//!
//! Imports the method files and [`super::spec`].

use super::options::Method;
use super::spec::MethodSpec;
use super::{abf, arap, lscm, scp, slim, tutte};
use crate::error::{Error, Result};

/// Every method, in the order the CLI lists them.
pub static METHODS: &[&dyn MethodSpec] = &[
    &arap::ARAP,
    &lscm::LSCM,
    &tutte::TUTTE_UNIFORM,
    &tutte::TUTTE_COTAN,
    &tutte::TUTTE_MVC,
    &tutte::TUTTE_FLOATER,
    &slim::SLIM,
    &abf::ABF,
    &abf::LINEAR_ABF,
    &scp::SCP,
    #[cfg(test)]
    &super::plane::PLANE,
];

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
