//! `bbcore.fit` and `bbcore.predict`: the measured-data loop.

use crate::*;

/// Progress of a long fit that honours Ctrl-C (the signal is checked between candidates)
/// and passes every progress line to an optional Python callable.
pub(crate) struct SignalCheck {
    /// `progress(line: str)`, called with every line `bb fit` prints.
    callback: Option<Py<PyAny>>,
    /// What the callback raised: the fit stops and this is raised.
    error: Option<PyErr>,
}

impl bb_core::fit::Progress for SignalCheck {
    fn message(&mut self, line: &str) {
        if self.error.is_some() {
            return;
        }
        if let Some(cb) = self.callback.as_ref() {
            let error = &mut self.error;
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (line,)) {
                    *error = Some(e);
                }
            });
        }
    }
    fn cancelled(&mut self) -> bool {
        self.error.is_some() || Python::attach(|py| py.check_signals().is_err())
    }
}

/// The measured-data loop on a manifest (FORMATS.md section 5): the fit report (section 7).
///
/// `progress`, if given, is called with one string per step (the lines `bb fit` prints:
/// the declared model, every candidate tried with its round, delta BIC, cross-validated
/// cost and an estimate of the time left, every effect added). An exception it raises stops
/// the fit and is raised here.
#[pyfunction]
#[pyo3(signature = (manifest, *, horizon_s=None, progress=None))]
pub(crate) fn fit(
    py: Python<'_>,
    manifest: PathBuf,
    horizon_s: Option<f64>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Py<PyAny>> {
    let mut check = SignalCheck {
        callback: progress,
        error: None,
    };
    let report = run_detached(py, || {
        let mut data = bb_core::measured::MeasuredData::load(&manifest)?;
        if let Some(h) = horizon_s {
            data = data.with_horizon(h)?;
        }
        bb_core::fit::fit(&data, bb_core::fit::SearchOptions::default(), &mut check)
    });
    if let Some(e) = check.error.take() {
        return Err(e);
    }
    Ok(json_to_py(py, &report?)?.unbind())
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
