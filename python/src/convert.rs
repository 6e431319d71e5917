//! Python values in and out: `set=` dicts to RON assignments, `(t, v)`
//! arrays to contours, and JSON values (summary.json, the node list) to
//! Python dicts and lists through the `json` module, which reads every
//! number back to the same float.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

/// The RON text of one `set=` value: a str is RON as written (as after
/// `--set PATH=`), so a file name is `'"my.csv"'`; a bool, int or float is
/// that number; a sequence of numbers is a RON list.
fn ron_value(path: &str, v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>();
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? { "true" } else { "false" }.to_string());
    }
    if v.is_instance_of::<PyInt>() {
        return v.str()?.extract::<String>();
    }
    if v.is_instance_of::<PyFloat>() || v.hasattr("__float__")? && !v.hasattr("__len__")? {
        // Debug is the shortest text that reads back to the same f64, as a sweep's values.
        return Ok(format!("{:?}", v.extract::<f64>()?));
    }
    if let Ok(xs) = v.extract::<Vec<f64>>() {
        return Ok(format!("[{}]", xs.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(", ")));
    }
    Err(PyTypeError::new_err(format!("set[{path:?}]: expected a RON text (str), a number, a bool or a list of numbers, got {}", v.get_type().name()?)))
}

/// `set={"NODE.FIELD": value, …}` as (path, RON value) pairs, in dict order.
pub fn sets(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String)>> {
    let Some(d) = set else { return Ok(Vec::new()) };
    d.iter()
        .map(|(k, v)| {
            let path: String = k.extract().map_err(|_| PyTypeError::new_err("set: keys are NODE.FIELD strings"))?;
            let value = ron_value(&path, &v)?;
            Ok((path, value))
        })
        .collect()
}

/// A 1-D sequence of floats (a numpy array, a list): its values.
pub fn floats(what: &str, v: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
        return Ok(a.as_array().to_vec());
    }
    v.extract::<Vec<f64>>().map_err(|_| PyTypeError::new_err(format!("{what}: expected a 1-D array or list of numbers, got {}", v.get_type().name().map(|n| n.to_string()).unwrap_or_default())))
}

/// `controls={"NODE.FIELD": (t_s, values), …}` as contours (linear between
/// the points, held outside them, as `--control`); the load checks them.
pub fn controls(controls: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<phonate_core::graph::ControlInput>> {
    let Some(d) = controls else { return Ok(Vec::new()) };
    d.iter()
        .map(|(k, v)| {
            let path: String = k.extract().map_err(|_| PyTypeError::new_err("controls: keys are NODE.FIELD strings"))?;
            let label = format!("controls[{path:?}]");
            let (t, x): (Bound<'_, PyAny>, Bound<'_, PyAny>) = v.extract().map_err(|_| PyTypeError::new_err(format!("{label}: expected a (t_s, values) pair of arrays")))?;
            Ok(phonate_api::load::control_from_arrays(&path, floats(&format!("{label} t_s"), &t)?, floats(&format!("{label} values"), &x)?, label))
        })
        .collect()
}

/// A JSON value as Python objects (through `json.loads`, exact for floats).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).expect("a JSON value serializes");
    py.import("json")?.call_method1("loads", (text,))
}
