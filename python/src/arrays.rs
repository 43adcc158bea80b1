//! numpy arrays in and out: shapes, dtypes and values checked (each message names the array),
//! sizes checked against `unfold::limits` before anything is copied.

use numpy::ndarray::{ArrayView2, Axis};
use numpy::{
    Element, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use unfold::limits::{Job, Limits};

use crate::errors::invalid;

/// `obj` as a 2-D array of `cols` columns; its row count.
fn matrix<'a, 'py>(
    py: Python<'py>,
    name: &str,
    obj: &'a Bound<'py, PyAny>,
    (rows, cols): (&str, usize),
) -> PyResult<(&'a Bound<'py, PyUntypedArray>, usize)> {
    let arr = obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default();
        invalid(
            py,
            format!("{name}: expected a numpy array of shape ({rows}, {cols}), got {ty}"),
        )
    })?;
    let shape = arr.shape();
    if arr.ndim() != 2 || shape[1] != cols {
        return Err(invalid(
            py,
            format!(
                "{name}: expected shape ({rows}, {cols}), got shape {}",
                shape_text(shape)
            ),
        ));
    }
    Ok((arr, shape[0]))
}

fn shape_text(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn dtype_text(arr: &Bound<'_, PyUntypedArray>) -> String {
    arr.dtype()
        .str()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "?".into())
}

fn is<T: Element>(py: Python<'_>, arr: &Bound<'_, PyUntypedArray>) -> bool {
    arr.dtype().is_equiv_to(&numpy::dtype::<T>(py))
}

/// Calls `f` with a view of `obj` as `T` (C order, Fortran order or any strides).
fn view<T: Element, R>(
    obj: &Bound<'_, PyAny>,
    f: impl FnOnce(ArrayView2<'_, T>) -> PyResult<R>,
) -> PyResult<R> {
    let a = obj.cast::<PyArray2<T>>()?.try_readonly()?;
    f(a.as_array())
}

/// Refuses `faces` faces over `limits` for `job` (faces and planned memory), before the arrays
/// are copied.
pub fn check_size(
    py: Python<'_>,
    limits: &Limits,
    job: Job,
    vertices: usize,
    faces: usize,
) -> PyResult<()> {
    use crate::errors::IntoPy;
    if vertices > u32::MAX as usize {
        return Err(invalid(
            py,
            format!(
                "vertices: {vertices} rows, more than the {} vertex indices unfold holds",
                u32::MAX
            ),
        ));
    }
    limits.check_job(None, job, faces as u64).py(py)?;
    limits
        .check_memory(
            None,
            "vertex array (bytes)",
            (vertices as u64).saturating_mul(24),
        )
        .py(py)
}

/// The rows of `obj` (`arr`, `C` columns), float32 or float64, as f64, every value finite;
/// `what` names a value in messages.
fn float_rows<const C: usize>(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    arr: &Bound<'_, PyUntypedArray>,
    what: &str,
) -> PyResult<Vec<[f64; C]>> {
    let out: Vec<[f64; C]> = if is::<f64>(py, arr) {
        view::<f64, _>(obj, |v| {
            Ok(v.axis_iter(Axis(0))
                .map(|r| std::array::from_fn(|k| r[k]))
                .collect())
        })?
    } else if is::<f32>(py, arr) {
        view::<f32, _>(obj, |v| {
            Ok(v.axis_iter(Axis(0))
                .map(|r| std::array::from_fn(|k| r[k] as f64))
                .collect())
        })?
    } else {
        return Err(invalid(
            py,
            format!(
                "{name}: expected dtype float32 or float64, got {}",
                dtype_text(arr)
            ),
        ));
    };
    if let Some(i) = out.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
        return Err(invalid(
            py,
            format!("{name}: row {i} has a NaN or infinite {what} {:?}", out[i]),
        ));
    }
    Ok(out)
}

/// An `(N, 3)` float32 or float64 array as positions, every coordinate finite.
pub fn positions(py: Python<'_>, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 3]>> {
    let (arr, _) = matrix(py, name, obj, ("N", 3))?;
    float_rows(py, name, obj, arr, "coordinate")
}

/// The row count of an `(N, 3)` array, checked as [`positions`] checks it (before copying).
pub fn rows(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: (&str, usize),
) -> PyResult<usize> {
    Ok(matrix(py, name, obj, shape)?.1)
}

/// An `(N, 2)` float32 or float64 array of UVs, every value finite; `expected` rows if given.
pub fn uvs(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    expected: Option<(usize, &str)>,
) -> PyResult<Vec<[f64; 2]>> {
    let (arr, n) = matrix(py, name, obj, ("N", 2))?;
    if let Some((want, what)) = expected
        && n != want
    {
        return Err(invalid(
            py,
            format!("{name}: expected {want} rows (one per {what}), got {n}"),
        ));
    }
    float_rows(py, name, obj, arr, "value")
}

/// An `(F, 3)` integer array (int32, int64, uint32 or uint64) of indices into `count` rows of
/// `of`.
pub fn indices(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    count: usize,
    of: &str,
) -> PyResult<Vec<[u32; 3]>> {
    let (arr, _) = matrix(py, name, obj, ("F", 3))?;
    // The first index outside 0..count, as (row, column, value).
    fn convert<T: Copy + TryInto<i128>>(
        v: ArrayView2<'_, T>,
        count: usize,
    ) -> Result<Vec<[u32; 3]>, (usize, usize, i128)> {
        let mut out = Vec::with_capacity(v.nrows());
        for (i, r) in v.axis_iter(Axis(0)).enumerate() {
            let mut t = [0u32; 3];
            for k in 0..3 {
                let x: i128 = r[k].try_into().unwrap_or(i128::MAX);
                if x < 0 || x >= count as i128 {
                    return Err((i, k, x));
                }
                t[k] = x as u32;
            }
            out.push(t);
        }
        Ok(out)
    }
    let r = if is::<i64>(py, arr) {
        view::<i64, _>(obj, |v| Ok(convert(v, count)))?
    } else if is::<i32>(py, arr) {
        view::<i32, _>(obj, |v| Ok(convert(v, count)))?
    } else if is::<u32>(py, arr) {
        view::<u32, _>(obj, |v| Ok(convert(v, count)))?
    } else if is::<u64>(py, arr) {
        view::<u64, _>(obj, |v| Ok(convert(v, count)))?
    } else {
        return Err(invalid(
            py,
            format!(
                "{name}: expected an integer dtype (int32 or int64), got {}",
                dtype_text(arr)
            ),
        ));
    };
    r.map_err(|(i, k, x)| {
        invalid(
            py,
            format!("{name}: index {x} at [{i}, {k}] is out of range ({of} has {count} rows)"),
        )
    })
}

/// `(N, C)` rows as a numpy array.
pub fn out2<'py, T: Element + Copy, const C: usize>(
    py: Python<'py>,
    rows: &[[T; C]],
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let flat: Vec<T> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), C])
}

/// A vector as a 1-D numpy array.
pub fn out1<'py, T: Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}
