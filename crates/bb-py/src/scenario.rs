//! `bbcore.Scenario`.

use crate::*;

/// A validated scenario (FORMATS.md section 3). Immutable.
#[pyclass(name = "Scenario", module = "bbcore", frozen)]
pub(crate) struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Parse a scenario from TOML text.
    #[staticmethod]
    fn from_toml(py: Python<'_>, text: String) -> PyResult<PyScenario> {
        let inner = run_detached(py, || Scenario::from_toml_str(&text, "<string>", None))?;
        Ok(PyScenario { inner })
    }

    /// Load a scenario file.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyScenario> {
        let inner = run_detached(py, || Scenario::load(&path))?;
        Ok(PyScenario { inner })
    }

    /// Parse a scenario from a dict with the file's structure.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>) -> PyResult<PyScenario> {
        let v = py_to_toml_value(d.as_any())?;
        let text = toml::to_string(&v).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let inner = run_detached(py, || Scenario::from_toml_str(&text, "<dict>", None))?;
        Ok(PyScenario { inner })
    }

    /// A copy with parameters replaced by dotted path, e.g. `{"effect.0.a2": 0.0063}`.
    fn with_overrides(
        &self,
        py: Python<'_>,
        overrides: &Bound<'_, PyDict>,
    ) -> PyResult<PyScenario> {
        let mut pairs = Vec::new();
        for (k, v) in overrides.iter() {
            pairs.push((k.extract::<String>()?, py_to_toml_value(&v)?));
        }
        let sc = &self.inner;
        let inner = run_detached(py, || {
            let refs: Vec<(&str, toml::Value)> =
                pairs.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
            sc.with_overrides(&refs)
        })?;
        Ok(PyScenario { inner })
    }

    /// The scenario as TOML text.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Names of the states, in order.
    #[getter]
    fn state_names(&self) -> Vec<String> {
        self.inner
            .rig
            .state_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, plant={})",
            self.inner.name,
            self.inner.rig.plant.family()
        )
    }
}
