//! Python objects to scenario trees (`pm_core::value::Value`) and back: dicts (any mapping) to tables in
//! their order, lists and tuples to lists; an object of another type is kept as its type name and `repr`
//! for the error that rejects it.

use pm_core::value::Value;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};

fn other(obj: &Bound<'_, PyAny>) -> Value {
    Value::Other {
        type_name: obj
            .get_type()
            .name()
            .map_or_else(|_| "object".into(), |n| n.to_string()),
        repr: obj
            .repr()
            .map_or_else(|_| "?".into(), |r| r.to_string_lossy().into_owned()),
    }
}

/// The tree of a Python object.
pub fn to_value(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(match obj.extract::<i64>() {
            Ok(i) => Value::Int(i),
            Err(_) => other(obj),
        });
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(Value::Float(f.value()));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::Str(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = Vec::with_capacity(d.len());
        for (k, v) in d.iter() {
            t.push((key_text(&k)?, to_value(&v)?));
        }
        return Ok(Value::Table(t));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<Value>> = obj.try_iter()?.map(|x| to_value(&x?)).collect();
        return Ok(Value::List(items?));
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        let mut t = Vec::new();
        for item in m.items()?.iter() {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            t.push((key_text(&k)?, to_value(&v)?));
        }
        return Ok(Value::Table(t));
    }
    Ok(other(obj))
}

fn key_text(k: &Bound<'_, PyAny>) -> PyResult<String> {
    match k.cast::<PyString>() {
        Ok(s) => Ok(s.to_str()?.to_owned()),
        Err(_) => Ok(k.str()?.to_string_lossy().into_owned()),
    }
}

/// The Python object of a tree (dicts, lists, ints, floats, strings, bools).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Int(i) => i.into_pyobject(py)?.into_any(),
        Value::Float(x) => x.into_pyobject(py)?.into_any(),
        Value::Str(s) => s.into_pyobject(py)?.into_any(),
        Value::List(items) => {
            let l = PyList::empty(py);
            for x in items {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, x) in t {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
        Value::Other { repr, .. } => repr.into_pyobject(py)?.into_any(),
    })
}
