//! `unfold::Error` as the Python exceptions of `unfold_uv._errors` (one class per variant, with
//! the variant's fields as attributes), and the argument errors of the binding itself.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// An instance of `unfold_uv._errors.<class>(message, **fields)` as a `PyErr`.
fn raise(py: Python<'_>, class: &str, message: String, fields: &[(&str, Py<PyAny>)]) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let cls = py.import("unfold_uv._errors")?.getattr(class)?;
        let kw = PyDict::new(py);
        for (k, v) in fields {
            kw.set_item(*k, v)?;
        }
        Ok(PyErr::from_value(cls.call((message.clone(),), Some(&kw))?))
    };
    // Without the Python package (the module imported on its own) the message still arrives.
    build().unwrap_or_else(|e| e)
}

fn obj<'py, T: IntoPyObject<'py>>(py: Python<'py>, v: T) -> Py<PyAny> {
    use pyo3::IntoPyObjectExt;
    v.into_py_any(py).unwrap_or_else(|_| py.None())
}

fn path(py: Python<'_>, p: Option<&std::path::Path>) -> Py<PyAny> {
    obj(py, p.map(|p| p.to_string_lossy().into_owned()))
}

/// `CamelCase` of a `Debug` name (up to its fields) as `snake_case`.
fn snake(debug: &str) -> String {
    let head = debug
        .split(|c: char| !c.is_alphanumeric())
        .next()
        .unwrap_or("");
    let mut s = String::new();
    for (i, c) in head.chars().enumerate() {
        if c.is_uppercase() && i > 0 {
            s.push('_');
        }
        s.extend(c.to_lowercase());
    }
    s
}

/// The Python exception of a library error.
pub fn to_py(py: Python<'_>, e: unfold::Error) -> PyErr {
    use unfold::Error as E;
    let msg = unfold::error::escape_controls(&e.to_string()).into_owned();
    match e {
        E::Parse { path: p, line, .. } => raise(
            py,
            "ParseError",
            msg,
            &[
                ("path", path(py, Some(&p))),
                ("line", obj(py, (line > 0).then_some(line))),
            ],
        ),
        E::Mesh(m) => raise(
            py,
            "MeshError",
            msg,
            &[
                ("kind", obj(py, snake(&format!("{:?}", m.kind)))),
                ("face", obj(py, m.face)),
                ("vertex", obj(py, m.vertex)),
                ("line", obj(py, m.line)),
                ("path", path(py, m.path.as_deref())),
            ],
        ),
        E::Solver(_) => raise(py, "SolverError", msg, &[]),
        E::Io { path: p, source } => raise(
            py,
            "IoError",
            msg,
            &[
                ("path", path(py, Some(&p))),
                ("errno", obj(py, source.raw_os_error())),
            ],
        ),
        E::Invalid(_) => raise(py, "InvalidArgument", msg, &[]),
        E::Gpu(g) => raise(
            py,
            "GpuError",
            msg,
            &[("kind", obj(py, snake(&format!("{g:?}"))))],
        ),
        E::Cancelled => raise(py, "Cancelled", msg, &[]),
        E::Confined {
            path: p,
            what,
            reference,
            reason,
        } => raise(
            py,
            "ConfinedError",
            msg,
            &[
                ("path", path(py, Some(&p))),
                ("what", obj(py, what)),
                ("reference", obj(py, reference)),
                ("reason", obj(py, reason)),
            ],
        ),
        E::Limit {
            path: p,
            what,
            value,
            limit,
            option,
        } => raise(
            py,
            "LimitError",
            // The keyword that raises it here, beside the CLI's option.
            msg.replace(
                option,
                &format!(
                    "{}= ({option})",
                    option.trim_start_matches('-').replace('-', "_")
                ),
            ),
            &[
                ("path", path(py, p.as_deref())),
                ("what", obj(py, what)),
                ("value", obj(py, value)),
                ("limit", obj(py, limit)),
                ("option", obj(py, option)),
            ],
        ),
        E::Timeout { seconds } => raise(py, "Timeout", msg, &[("seconds", obj(py, seconds))]),
    }
}

/// A bad argument of the binding (array shape, dtype, value): `unfold_uv.InvalidArgument`, a
/// `ValueError`.
pub fn invalid(py: Python<'_>, msg: impl Into<String>) -> PyErr {
    raise(py, "InvalidArgument", msg.into(), &[])
}

/// A result of the library as a Python result.
pub trait IntoPy<T> {
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPy<T> for unfold::Result<T> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| to_py(py, e))
    }
}
