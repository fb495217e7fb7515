//! Arrays between Python and Rust: inputs checked for kind, shape and
//! finiteness before any work starts; outputs as fresh numpy arrays.
//!
//! Inputs may be numpy arrays of any real dtype (floats, integers) or nested
//! sequences of numbers; anything else (strings, objects, complex numbers)
//! is a `TypeError`, a wrong shape or a NaN/infinity a `ValueError` naming
//! the argument. Outputs are `float64`: the core computes in `f32`, and
//! every `f32` widens to `f64` exactly, so no bit is lost.

use numpy::ndarray::{Array, ArrayD, IxDyn};
use numpy::{
    AllowTypeChange, PyArray, PyArrayDescrMethods, PyArrayLike, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyString};

use crate::errors::{invalid, wrong_type};

/// A real array from Python, in row-major order.
#[derive(Debug, Clone, PartialEq)]
pub struct Real {
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its values, row-major.
    pub data: Vec<f64>,
}

/// `value` as a real array; `what` names it in errors.
pub fn real(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Real> {
    if value.is_none() {
        return Err(wrong_type(format!(
            "{what} must be an array of numbers, not None"
        )));
    }
    if value.is_instance_of::<PyString>() || value.is_instance_of::<PyBytes>() {
        return Err(wrong_type(format!(
            "{what} must be an array of numbers, not a string"
        )));
    }
    if let Ok(array) = value.cast::<PyUntypedArray>() {
        let dtype = array.dtype();
        if !matches!(dtype.kind(), b'f' | b'i' | b'u' | b'b') {
            let name = dtype.str().map(|s| s.to_string()).unwrap_or_default();
            return Err(wrong_type(format!(
                "{what} must be a real-valued array, got dtype {name}"
            )));
        }
    }
    let array: PyArrayLike<'_, f64, IxDyn, AllowTypeChange> =
        value.extract().map_err(|e: PyErr| {
            wrong_type(format!(
                "{what} must be an array of numbers ({})",
                e.value(value.py())
            ))
        })?;
    let view = array.as_array();
    Ok(Real {
        shape: view.shape().to_vec(),
        data: view.iter().copied().collect(),
    })
}

/// `value` as a finite real array; `what` names it in errors.
pub fn finite(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Real> {
    let array = real(value, what)?;
    if let Some(i) = array.data.iter().position(|v| !v.is_finite()) {
        return Err(invalid(format!(
            "{what} must be finite, entry {i} (row-major) is {}",
            array.data[i]
        )));
    }
    Ok(array)
}

/// `value` as a finite vector of `len` entries (any length if `None`).
pub fn vector(value: &Bound<'_, PyAny>, what: &str, len: Option<usize>) -> PyResult<Vec<f64>> {
    let array = finite(value, what)?;
    match (array.shape.as_slice(), len) {
        ([n], Some(expected)) if *n != expected => Err(invalid(format!(
            "{what} must have shape ({expected},), got ({n},)"
        ))),
        ([_], _) => Ok(array.data),
        (shape, Some(expected)) => Err(invalid(format!(
            "{what} must have shape ({expected},), got {}",
            shape_text(shape)
        ))),
        (shape, None) => Err(invalid(format!(
            "{what} must be one-dimensional, got shape {}",
            shape_text(shape)
        ))),
    }
}

/// `value` as a finite array of exactly `shape`.
pub fn exact(value: &Bound<'_, PyAny>, what: &str, shape: &[usize]) -> PyResult<Vec<f64>> {
    let array = finite(value, what)?;
    if array.shape != shape {
        return Err(invalid(format!(
            "{what} must have shape {}, got {}",
            shape_text(shape),
            shape_text(&array.shape)
        )));
    }
    Ok(array.data)
}

/// A shape as Python prints it.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// A `float64` array of `shape` from row-major `data` (whose length is the
/// product of `shape`, by construction at every call).
pub fn output<'py>(
    py: Python<'py>,
    shape: &[usize],
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let array: ArrayD<f64> = Array::from_shape_vec(IxDyn(shape), data)
        .map_err(|e| invalid(format!("internal shape mismatch: {e}")))?;
    Ok(PyArray::from_owned_array(py, array).into_any())
}

/// A one-dimensional `float64` array of `values`.
pub fn output_vec(py: Python<'_>, values: Vec<f64>) -> Bound<'_, PyAny> {
    PyArray::from_vec(py, values).into_any()
}
