//! Python values in: frequency arrays, study specifications (a dict → the study file's TOML).

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A 1-D array of frequencies, Hz: a contiguous float64 array is copied as one slice; a
/// float32, strided or list input goes through `numpy.asarray(x, dtype=float64)`. Anything
/// that is not 1-D, or holds a value that is not finite or is negative, is a ValueError.
pub fn frequencies(py: Python<'_>, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let v = if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        let ro = a.readonly();
        match ro.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => ro.as_array().to_vec(),
        }
    } else {
        let np = py.import("numpy")?;
        let arr = np
            .call_method1("asarray", (obj, "float64"))
            .map_err(|e| PyValueError::new_err(format!("freqs: not an array of numbers: {e}")))?;
        let ndim: usize = arr.getattr("ndim")?.extract()?;
        if ndim != 1 {
            return Err(PyValueError::new_err(format!(
                "freqs: a 1-D array of frequencies in Hz is needed, not a {ndim}-D one (shape {})",
                arr.getattr("shape")?.str()?
            )));
        }
        let a = arr
            .cast_into::<PyArray1<f64>>()
            .map_err(|e| PyValueError::new_err(format!("freqs: not a float64 array: {e}")))?;
        let ro = a.readonly();
        debug_assert_eq!(ro.ndim(), 1);
        ro.as_array().to_vec()
    };
    if let Some((k, f)) = v
        .iter()
        .enumerate()
        .find(|(_, f)| !(f.is_finite() && **f >= 0.0))
    {
        return Err(PyValueError::new_err(format!(
            "freqs[{k}] = {f}: every frequency must be finite and at least 0 Hz"
        )));
    }
    Ok(v)
}

/// A list of strings (a lone string is one name).
pub fn names(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    match obj {
        None => Ok(vec![]),
        Some(o) if o.is_none() => Ok(vec![]),
        Some(o) => {
            if let Ok(s) = o.cast::<PyString>() {
                return Ok(vec![s.to_cow()?.into_owned()]);
            }
            o.try_iter()?
                .map(|x| x?.extract::<String>())
                .collect::<PyResult<Vec<_>>>()
        }
    }
}

/// A Python value (dict, list, tuple, str, bool, int, float, numpy scalar) as TOML.
pub fn toml_value(obj: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(obj.extract().map_err(|_| {
            PyValueError::new_err(format!("`{at}`: integer out of range"))
        })?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("`{at}`: keys must be strings")))?;
            let sub = if at.is_empty() {
                k.clone()
            } else {
                format!("{at}.{k}")
            };
            if v.is_none() {
                continue;
            }
            t.insert(k, toml_value(&v, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if obj.is_instance_of::<PyList>()
        || obj.is_instance_of::<PyTuple>()
        || obj.hasattr("__array__")?
    {
        // numpy arrays and sequences; a numpy scalar has `__array__` too but is 0-d.
        if let Ok(x) = obj.extract::<f64>() {
            if obj
                .getattr("ndim")
                .and_then(|n| n.extract::<usize>())
                .unwrap_or(1)
                == 0
            {
                return Ok(toml::Value::Float(x));
            }
        }
        let items = obj
            .try_iter()?
            .enumerate()
            .map(|(k, x)| toml_value(&x?, &format!("{at}[{k}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(items));
    }
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    Err(PyTypeError::new_err(format!(
        "`{at}`: a {} cannot be written in a study (use str, int, float, bool, list or dict)",
        obj.get_type().name()?
    )))
}
