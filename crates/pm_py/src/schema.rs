//! Python access to the scenario schema (`pm_axis._core.schema()`): every key with its kind, unit,
//! default, range or choices and doc line, as a list of dicts.

use pm_core::schema::{keys, Default, Kind};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn default_value<'py>(py: Python<'py>, d: Default) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(Some(match d {
        Default::None | Default::Table => return Ok(None),
        Default::Float(x) => x.into_pyobject(py)?.into_any(),
        Default::Int(i) => i.into_pyobject(py)?.into_any(),
        Default::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Default::Str(s) => s.into_pyobject(py)?.into_any(),
        Default::Floats(v) => PyList::new(py, v)?.into_any(),
        Default::Ints(v) => PyList::new(py, v)?.into_any(),
        Default::EmptyList => PyList::empty(py).into_any(),
    }))
}

/// Every scenario key: `path`, `kind`, `unit`, `default` (absent where there is none), `range`
/// (`[lo, lo_inclusive, hi, hi_inclusive]` or None), `choices` (names, or None), `length` (of a fixed
/// list, or None) and `doc`.
#[pyfunction]
pub fn schema(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for k in keys() {
        let d = PyDict::new(py);
        d.set_item("path", k.path)?;
        d.set_item("kind", k.kind.name())?;
        d.set_item("unit", k.unit)?;
        if let Some(v) = default_value(py, k.default)? {
            d.set_item("default", v)?;
        }
        let range = k
            .range()
            .map(|r| (r.lo, r.lo_inclusive, r.hi, r.hi_inclusive));
        d.set_item("range", range)?;
        let choices = match k.kind {
            Kind::Choice(c) | Kind::PresetOrTable(c) => Some(c.to_vec()),
            _ => None,
        };
        d.set_item("choices", choices)?;
        d.set_item(
            "length",
            match k.kind {
                Kind::Floats(n) => Some(n),
                _ => None,
            },
        )?;
        d.set_item("doc", k.doc)?;
        out.append(d)?;
    }
    Ok(out)
}

/// The range of the key at `path` in the reference's notation (e.g. `(0, 1e+04]`), or None for a key
/// without one (the core's `Range::text`, the notation of its error messages).
#[pyfunction]
pub fn range_text(path: &str) -> Option<String> {
    pm_core::schema::key(path)
        .and_then(|k| k.range())
        .map(|r| r.text())
}
