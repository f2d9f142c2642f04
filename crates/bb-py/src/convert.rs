//! Conversion between JSON values, Python objects and TOML values.

use crate::*;

pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    v: &serde_json::Value,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

pub(crate) fn py_to_toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let json = obj.py().import("json")?.call_method1("dumps", (obj,))?;
    let text: String = json.extract()?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::Value::try_from(v).map_err(|e| PyValueError::new_err(e.to_string()))
}
