//! Reading Python arguments: array-likes, pairs, horizon vectors and keyword values, with
//! `InvalidInput` naming the argument (never numpy's or pyo3's own TypeError or ValueError).

use crate::errors::invalid;
use numpy::{AllowTypeChange, PyArray1, PyArrayLikeDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyList, PyTuple};

pub type ArrayIn<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

/// An array-like of floats, or `InvalidInput` naming the argument (never numpy's own TypeError or
/// ValueError).
pub fn array_arg<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<ArrayIn<'py>> {
    obj.extract::<ArrayIn<'py>>()
        .map_err(|_| invalid(format!("{name}: must be an array of numbers")))
}

/// The elements of an array-like in C order (any layout accepted).
pub fn flat(a: &ArrayIn<'_>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

pub fn pair(a: &ArrayIn<'_>, name: &str) -> PyResult<[f64; 2]> {
    let v = flat(a);
    if a.ndim() != 1 || v.len() != 2 {
        return Err(invalid(format!(
            "{name}: must have shape (2,), got {:?}",
            a.shape()
        )));
    }
    Ok([v[0], v[1]])
}

pub fn horizon_vec(a: &ArrayIn<'_>, name: &str, n2: usize) -> PyResult<Vec<f64>> {
    let v = flat(a);
    if a.ndim() != 1 || v.len() != n2 {
        return Err(invalid(format!(
            "{name}: must have shape ({n2},) (p_l, p_r per stage), got {:?}",
            a.shape()
        )));
    }
    Ok(v)
}

pub fn non_negative_int(v: i64, field: &str) -> PyResult<usize> {
    usize::try_from(v).map_err(|_| invalid(format!("{field}: must be >= 0 (got {v})")))
}

/// A keyword's number (`default` when not given); `InvalidInput` naming `field` otherwise.
pub fn arg_f64(v: Option<&Bound<'_, PyAny>>, field: &str, default: f64) -> PyResult<f64> {
    match v {
        None => Ok(default),
        Some(o) if o.is_instance_of::<pyo3::types::PyBool>() => {
            Err(invalid(format!("{field}: must be a number, got a bool")))
        }
        Some(o) => o.extract::<f64>().map_err(|_| {
            invalid(format!(
                "{field}: must be a number, got {}",
                o.get_type()
                    .name()
                    .map_or_else(|_| "?".into(), |n| n.to_string())
            ))
        }),
    }
}

/// A keyword's whole number >= 0 (`default` when not given); `InvalidInput` naming `field` otherwise.
pub fn arg_int(v: Option<&Bound<'_, PyAny>>, field: &str, default: usize) -> PyResult<usize> {
    match v {
        None => Ok(default),
        Some(o) if o.is_instance_of::<pyo3::types::PyBool>() => {
            Err(invalid(format!("{field}: must be an integer, got a bool")))
        }
        Some(o) => {
            let i = o
                .extract::<i64>()
                .map_err(|_| invalid(format!("{field}: must be an integer in 0..2^63")))?;
            non_negative_int(i, field)
        }
    }
}

/// A keyword's name; `InvalidInput` naming `field` if it is not a string.
pub fn arg_str(v: &Bound<'_, PyAny>, field: &str) -> PyResult<String> {
    v.extract::<String>()
        .map_err(|_| invalid(format!("{field}: must be a string")))
}

/// Two floats from a tuple or list of two numbers, or a contiguous float64 array of shape (2,), without
/// the general array conversion; `None` for anything else (the caller falls back to it).
pub fn pair_fast(obj: &Bound<'_, PyAny>) -> Option<[f64; 2]> {
    let num = |o: Borrowed<'_, '_, PyAny>| -> Option<f64> {
        match o.cast::<PyFloat>() {
            Ok(f) => Some(f.value()),
            Err(_) => o.extract::<f64>().ok(),
        }
    };
    if let Ok(t) = obj.cast::<PyTuple>() {
        if t.len() != 2 {
            return None;
        }
        return Some([
            num(t.get_borrowed_item(0).ok()?)?,
            num(t.get_borrowed_item(1).ok()?)?,
        ]);
    }
    if let Ok(l) = obj.cast::<PyList>() {
        if l.len() != 2 {
            return None;
        }
        return Some([
            num(l.get_item(0).ok()?.as_borrowed())?,
            num(l.get_item(1).ok()?.as_borrowed())?,
        ]);
    }
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        return Some([a.get_owned(0)?, a.get_owned(1)?]).filter(|_| a.len() == 2);
    }
    None
}

/// A pair argument: the fast path, else any array-like of shape (2,).
pub fn pair_arg(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; 2]> {
    match pair_fast(obj) {
        Some(p) => Ok(p),
        None => pair(&array_arg(obj, name)?, name),
    }
}
