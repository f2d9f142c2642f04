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

/// A manifest given to `fit` / `predict`: a path, or the section 5 manifest as a dict
/// (its TOML text, named `<manifest>`; a relative `[data] file` is read from the current
/// folder).
pub(crate) enum ManifestSrc {
    Text(String),
    File(PathBuf),
}

impl ManifestSrc {
    fn from_py(m: &Bound<'_, PyAny>, what: &str) -> PyResult<ManifestSrc> {
        if let Ok(d) = m.cast::<PyDict>() {
            let v = py_to_toml_value(d.as_any())?;
            let text = toml::to_string(&v)
                .map_err(|e| PyValueError::new_err(format!("{what}: not a manifest: {e}")))?;
            return Ok(ManifestSrc::Text(text));
        }
        let path: PathBuf = m.extract().map_err(|_| {
            PyValueError::new_err(format!(
                "{what}: give a path to a manifest file or the manifest as a dict, not {}",
                m.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        Ok(ManifestSrc::File(path))
    }

    /// Load with the log from its CSV, or from `cols` in memory.
    fn load(
        &self,
        cols: Option<&BTreeMap<String, Vec<f64>>>,
    ) -> bb_core::Result<bb_core::measured::MeasuredData> {
        match self {
            ManifestSrc::Text(t) => bb_core::measured::MeasuredData::from_manifest_text(
                t,
                std::path::Path::new("<manifest>"),
                cols,
            ),
            ManifestSrc::File(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| bb_core::Error::Io {
                    path: p.display().to_string(),
                    source,
                })?;
                bb_core::measured::MeasuredData::from_manifest_text(&text, p, cols)
            }
        }
    }
}

/// A log in memory: a dict of 1-D arrays (the Python wrapper turns a DataFrame into one).
fn data_columns(d: &Bound<'_, PyAny>) -> PyResult<BTreeMap<String, Vec<f64>>> {
    let d = d.cast::<PyDict>().map_err(|_| {
        PyValueError::new_err("data: give a pandas DataFrame or a dict of 1-D arrays")
    })?;
    let mut out = BTreeMap::new();
    for (k, v) in d.iter() {
        let name: String = k
            .extract()
            .map_err(|_| PyValueError::new_err(format!("data: column name {k} is not a string")))?;
        let vals: Vec<f64> = if let Ok(a) = v.extract::<numpy::PyReadonlyArray1<'_, f64>>() {
            a.as_slice()
                .map(|s| s.to_vec())
                .unwrap_or_else(|_| a.as_array().to_vec())
        } else {
            v.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "data[\"{name}\"]: a 1-D array or sequence of numbers is needed"
                ))
            })?
        };
        out.insert(name, vals);
    }
    Ok(out)
}

/// The series behind a report as numpy arrays: `{"t", "window", "u", OUTPUT: {"measured",
/// "declared", "fitted", "residual"}}`.
fn series_to_py<'py>(py: Python<'py>, s: &bb_core::fit::FitSeries) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", s.t.clone().into_pyarray(py))?;
    d.set_item(
        "window",
        s.window
            .iter()
            .map(|&w| w as u64)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    d.set_item("u", s.u.clone().into_pyarray(py))?;
    for (name, meas, declared, fitted) in &s.outputs {
        let o = PyDict::new(py);
        let resid: Vec<f64> = meas.iter().zip(fitted).map(|(y, p)| y - p).collect();
        o.set_item("measured", meas.clone().into_pyarray(py))?;
        o.set_item("declared", declared.clone().into_pyarray(py))?;
        o.set_item("fitted", fitted.clone().into_pyarray(py))?;
        o.set_item("residual", resid.into_pyarray(py))?;
        d.set_item(name, o)?;
    }
    Ok(d)
}

/// The measured-data loop on a manifest (FORMATS.md section 5): the fit report (section 7)
/// plus `"series"`, the windowed predictions behind it.
///
/// `manifest` is a path or the manifest as a dict; `data`, if given, is the log as a dict of
/// 1-D arrays named as in `[signals]` (and `[data] time_column`), in place of the CSV.
///
/// `validate`, if given, is the manifest (path or dict) of a second log of the same rig:
/// every step's model (the declared one, then the model after each added effect) is
/// evaluated on it, in the report's `"validation"` section (`steps`, each with `label`,
/// `effects`, `metrics` per output and `weighted_cost`).
///
/// `progress`, if given, is called as `progress(done, total, message)` for every step:
/// `message` is the line `bb fit` prints (the declared model, every candidate tried with its
/// round, delta BIC, cross-validated cost and an estimate of the time left, every effect
/// added); `done` counts the candidate fits made, `total` the ones the search makes if it
/// stops after the current round (it grows when an effect is added). An exception it
/// raises stops the fit and is raised here.
///
/// `discover`: `True` looks beyond the catalogue in every round (the report's
/// `"discovery"`); `None` (default) or `False`: the catalogue alone.
#[pyfunction]
#[pyo3(signature = (manifest, data=None, *, validate=None, progress=None, horizon_s=None, discover=None))]
pub(crate) fn fit(
    py: Python<'_>,
    manifest: &Bound<'_, PyAny>,
    data: Option<&Bound<'_, PyAny>>,
    validate: Option<&Bound<'_, PyAny>>,
    progress: Option<Py<PyAny>>,
    horizon_s: Option<f64>,
    discover: Option<bool>,
) -> PyResult<Py<PyAny>> {
    let src = ManifestSrc::from_py(manifest, "manifest")?;
    let cols = data.map(data_columns).transpose()?;
    let other = validate
        .map(|v| ManifestSrc::from_py(v, "validate"))
        .transpose()?;
    let mut check = SignalCheck {
        callback: progress,
        error: None,
        counts: (0, 0),
    };
    let outcome = run_detached(py, || {
        let data = src.load(cols.as_ref())?;
        let data = match horizon_s {
            Some(h) => data.with_horizon(h)?,
            None => data,
        };
        // The fit's horizon is used on the validation log.
        let other = other.as_ref().map(|o| o.load(None)).transpose()?;
        let outcome = bb_core::fit::fit_validated(
            &data,
            other.as_ref(),
            bb_core::fit::SearchOptions {
                discover: match discover {
                    None => bb_core::fit::discover::DiscoverMode::Off,
                    Some(true) => bb_core::fit::discover::DiscoverMode::On,
                    Some(false) => bb_core::fit::discover::DiscoverMode::Off,
                },
                ..bb_core::fit::SearchOptions::default()
            },
            &mut check,
        )?;
        let v = serde_json::to_value(&outcome.report).map_err(|e| {
            bb_core::Error::Data(bb_core::error::DataError::Invalid {
                file: data.manifest.display().to_string(),
                line: None,
                column: None,
                message: format!("the report could not be written as JSON: {e}"),
            })
        })?;
        Ok((v, outcome.series))
    });
    if let Some(e) = check.error.take() {
        return Err(e);
    }
    let (report, series) = outcome?;
    let d = json_to_py(py, &report)?;
    d.set_item("series", series_to_py(py, &series)?)?;
    Ok(d.unbind())
}

/// Evaluate the declared model and a fitted one (a fit report or its `model`) on a log:
/// `{manifest, horizon_s, before, after, series}`, `series` as in [`fit`] with `fitted` the
/// prediction of `model`.
#[pyfunction]
#[pyo3(signature = (manifest, model, data=None))]
pub(crate) fn predict(
    py: Python<'_>,
    manifest: &Bound<'_, PyAny>,
    model: &Bound<'_, PyAny>,
    data: Option<&Bound<'_, PyAny>>,
) -> PyResult<Py<PyAny>> {
    let src = ManifestSrc::from_py(manifest, "manifest")?;
    let cols = data.map(data_columns).transpose()?;
    // A report's series (numpy arrays) are not part of the model.
    let model = match model.cast::<PyDict>() {
        Ok(d) if d.contains("series")? => {
            let c = d.copy()?;
            c.del_item("series")?;
            c.into_any()
        }
        _ => model.clone(),
    };
    let text_model: String = py
        .import("json")?
        .call_method1("dumps", (model,))?
        .extract()?;
    let model: serde_json::Value =
        serde_json::from_str(&text_model).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let (out, series) = run_detached(py, || {
        let data = src.load(cols.as_ref())?;
        bb_core::fit::predict_with_series(&data, &model)
    })?;
    let d = json_to_py(py, &out)?;
    d.set_item("series", series_to_py(py, &series)?)?;
    Ok(d.unbind())
}
