//! `bbcore.fit` and `bbcore.predict`: the measured-data loop.

use crate::*;

/// Progress of a long fit that honours Ctrl-C (the signal is checked between candidates)
/// and passes every progress line to an optional Python callable.
pub(crate) struct SignalCheck {
    /// `progress(done: int, total: int, message: str)`, called with every line `bb fit`
    /// prints.
    callback: Option<Py<PyAny>>,
    /// What the callback raised: the fit stops and this is raised.
    error: Option<PyErr>,
    /// The last counts given.
    counts: (usize, usize),
}

impl bb_core::fit::Progress for SignalCheck {
    fn message(&mut self, line: &str) {
        let (done, total) = self.counts;
        self.step(done, total, line);
    }
    fn step(&mut self, done: usize, total: usize, line: &str) {
        self.counts = (done, total);
        if self.error.is_some() {
            return;
        }
        if let Some(cb) = self.callback.as_ref() {
            let error = &mut self.error;
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (done, total, line)) {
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
/// `validate`, if given, is the manifest of a second log of the same rig: every step's
/// model (the declared one, then the model after each added effect) is evaluated on it, in
/// the report's `"validation"` section (`steps`, each with `label`, `effects`, `metrics` per
/// output and `weighted_cost`).
///
/// `progress`, if given, is called as `progress(done, total, message)` for every step:
/// `message` is the line `bb fit` prints (the declared model, every candidate tried with its
/// round, delta BIC, cross-validated cost and an estimate of the time left, every effect
/// added); `done` counts the candidate fits made, `total` the ones the search makes if it
/// stops after the current round (it grows when an effect is added). An exception it
/// raises stops the fit and is raised here.
#[pyfunction]
#[pyo3(signature = (manifest, *, validate=None, progress=None, horizon_s=None))]
pub(crate) fn fit(
    py: Python<'_>,
    manifest: PathBuf,
    validate: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
    horizon_s: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let mut check = SignalCheck {
        callback: progress,
        error: None,
        counts: (0, 0),
    };
    let report = run_detached(py, || {
        let data = bb_core::measured::MeasuredData::load_with_horizon(&manifest, horizon_s)?;
        // The fit's horizon is used on the validation log.
        let other = validate
            .as_deref()
            .map(bb_core::measured::MeasuredData::load)
            .transpose()?;
        let outcome = bb_core::fit::fit_validated(
            &data,
            other.as_ref(),
            bb_core::fit::SearchOptions::default(),
            &mut check,
        )?;
        serde_json::to_value(&outcome.report).map_err(|e| {
            bb_core::Error::Data(bb_core::error::DataError::Invalid {
                file: manifest.display().to_string(),
                line: None,
                column: None,
                message: format!("the report could not be written as JSON: {e}"),
            })
        })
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
