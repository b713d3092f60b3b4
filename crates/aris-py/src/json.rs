//! The CLI's JSON documents (`aris_lib::json`: the same functions `aris tune --json` and
//! `aris modes --json` call, so the numbers agree by construction) and their conversion to
//! Python objects.

use aris_lib::config::Model;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

pub use aris_lib::json::{modes, tunings};

/// The model's kind as a word.
pub fn kind(model: &Model) -> &'static str {
    match model.kind {
        aris_lib::config::Kind::Rig(_) => "rig",
        aris_lib::config::Kind::System(_) => "system",
        aris_lib::config::Kind::Generic => "generic",
    }
}

/// A JSON value as the Python object `json.loads` would give (dict, list, float, int, str,
/// bool, None).
pub fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}
