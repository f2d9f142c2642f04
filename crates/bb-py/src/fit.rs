//! `bbcore.fit` and `bbcore.predict`: the measured-data loop.

use crate::*;

/// Progress of a long fit that honours Ctrl-C: the signal is checked between candidates.
pub(crate) struct SignalCheck;

impl bb_core::fit::Progress for SignalCheck {
    fn message(&mut self, _line: &str) {}
    fn cancelled(&mut self) -> bool {
        Python::attach(|py| py.check_signals().is_err())
    }
}

/// The measured-data loop on a manifest (FORMATS.md section 5): the fit report (section 7).
#[pyfunction]
#[pyo3(signature = (manifest, *, horizon_s=None))]
pub(crate) fn fit(
    py: Python<'_>,
    manifest: PathBuf,
    horizon_s: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let report = run_detached(py, || {
        let mut data = bb_core::measured::MeasuredData::load(&manifest)?;
        if let Some(h) = horizon_s {
            data = data.with_horizon(h)?;
        }
        bb_core::fit::fit(
            &data,
            bb_core::fit::SearchOptions::default(),
            &mut SignalCheck,
        )
    })?;
    Ok(json_to_py(py, &report)?.unbind())
}

/// Evaluate the declared model and a fitted one (a fit report or its `model`) on a log.
#[pyfunction]
pub(crate) fn predict(
    py: Python<'_>,
    manifest: PathBuf,
    model: &Bound<'_, PyAny>,
) -> PyResult<Py<PyAny>> {
    let text: String = py
        .import("json")?
        .call_method1("dumps", (model,))?
        .extract()?;
    let model: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let out = run_detached(py, || {
        let data = bb_core::measured::MeasuredData::load(&manifest)?;
        bb_core::fit::predict(&data, &model)
    })?;
    Ok(json_to_py(py, &out)?.unbind())
}
