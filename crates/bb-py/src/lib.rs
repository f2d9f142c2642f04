//! `bbcore`: Python bindings of bb-core. Conversion and GIL handling only: every number is
//! computed by bb-core. Long calls run with the GIL released (`py.detach`), and a Rust panic
//! is caught and raised as `bbcore.BbError`, never unwinding into Python.

use bb_core::scenario::Scenario;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyType};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

/// The error kinds of bb-core, raised as the classes of `bbcore._errors`.
struct PyBbError(bb_core::Error);

fn raise(py: Python<'_>, class: &str, msg: String) -> PyErr {
    match py.import("bbcore._errors").and_then(|m| m.getattr(class)) {
        Ok(cls) => match cls.downcast_into::<PyType>() {
            Ok(t) => PyErr::from_type(t, msg),
            Err(_) => PyValueError::new_err(msg),
        },
        Err(e) => e,
    }
}

impl From<PyBbError> for PyErr {
    fn from(e: PyBbError) -> PyErr {
        let class = match &e.0 {
            bb_core::Error::Scenario(_) => "ScenarioError",
            bb_core::Error::Data(_) => "DataError",
            bb_core::Error::Integration(_) => "IntegrationError",
            bb_core::Error::Analysis(_) => "AnalysisError",
            bb_core::Error::Io { .. } => "DataError",
            bb_core::Error::Interrupted => {
                return pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted");
            }
            _ => "BbError",
        };
        Python::attach(|py| raise(py, class, e.0.to_string()))
    }
}

/// Run `f` without the GIL; a panic becomes a `BbError`.
fn run_detached<T: Send, F: FnOnce() -> bb_core::Result<T> + Send>(
    py: Python<'_>,
    f: F,
) -> PyResult<T> {
    let out = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match out {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(PyBbError(e).into()),
        Err(p) => {
            let msg = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(
                py,
                "BbError",
                format!("internal error (please report): {msg}"),
            ))
        }
    }
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

fn py_to_toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    let json = obj.py().import("json")?.call_method1("dumps", (obj,))?;
    let text: String = json.extract()?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::Value::try_from(v).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A validated scenario (FORMATS.md section 3). Immutable.
#[pyclass(name = "Scenario", module = "bbcore", frozen)]
struct PyScenario {
    inner: Scenario,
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

/// Result of [`simulate`]: arrays indexed (signal, time).
#[pyclass(name = "SimResult", module = "bbcore", frozen)]
struct PySimResult {
    #[pyo3(get)]
    time: Py<PyAny>,
    #[pyo3(get)]
    states: Py<PyAny>,
    #[pyo3(get)]
    inputs: Py<PyAny>,
    #[pyo3(get)]
    theta: Py<PyAny>,
    #[pyo3(get)]
    modes: Py<PyAny>,
    /// Built into Python objects on first access (a sweep of runs rarely reads them).
    events_raw: Vec<bb_core::sim::EventRecord>,
    events: pyo3::sync::PyOnceLock<Py<PyAny>>,
    summary_raw: serde_json::Value,
    summary: pyo3::sync::PyOnceLock<Py<PyAny>>,
    #[pyo3(get)]
    state_names: Vec<String>,
    /// The controller law's own signals at the log times (`Hd`, `Vd` of IDA-PBC, ...).
    #[pyo3(get)]
    law_signals: Py<PyAny>,
}

#[pymethods]
impl PySimResult {
    /// Every located event: dicts with `t`, `guard`, `from`, `to`.
    #[getter]
    fn events(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.events
            .get_or_try_init(py, || -> PyResult<Py<PyAny>> {
                let events = PyList::empty(py);
                for e in &self.events_raw {
                    let d = PyDict::new(py);
                    d.set_item("t", e.t)?;
                    d.set_item("guard", e.guard)?;
                    d.set_item("from", e.from)?;
                    d.set_item("to", e.to)?;
                    events.append(d)?;
                }
                Ok(events.into_any().unbind())
            })
            .map(|v| v.clone_ref(py))
    }

    /// The run summary (FORMATS.md section 8).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.summary
            .get_or_try_init(py, || json_to_py(py, &self.summary_raw).map(|v| v.unbind()))
            .map(|v| v.clone_ref(py))
    }
}

/// Simulate a scenario.
#[pyfunction]
fn simulate(py: Python<'_>, scenario: &Bound<'_, PyScenario>) -> PyResult<PySimResult> {
    let sc = &scenario.get().inner;
    let (r, summary) = run_detached(py, || {
        let r = bb_core::sim::simulate(sc)?;
        let s = bb_core::analysis::summarize(sc, &r);
        Ok((r, s))
    })?;
    let summary =
        serde_json::to_value(&summary).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let states =
        PyArray2::from_vec2(py, &r.states).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let law_signals = PyDict::new(py);
    for (n, v) in r.signal_names.iter().zip(&r.signals) {
        law_signals.set_item(*n, v.clone().into_pyarray(py))?;
    }
    Ok(PySimResult {
        law_signals: law_signals.into_any().unbind(),
        time: r.time.into_pyarray(py).into_any().unbind(),
        states: states.into_any().unbind(),
        inputs: r.inputs.into_pyarray(py).into_any().unbind(),
        theta: r.theta.into_pyarray(py).into_any().unbind(),
        modes: r.modes.into_pyarray(py).into_any().unbind(),
        events_raw: r.events,
        events: pyo3::sync::PyOnceLock::new(),
        summary_raw: summary,
        summary: pyo3::sync::PyOnceLock::new(),
        state_names: r.state_names.iter().map(|s| s.to_string()).collect(),
    })
}

/// Progress of a long fit that honours Ctrl-C: the signal is checked between candidates.
struct SignalCheck;

impl bb_core::fit::Progress for SignalCheck {
    fn message(&mut self, _line: &str) {}
    fn cancelled(&mut self) -> bool {
        Python::attach(|py| py.check_signals().is_err())
    }
}

/// The measured-data loop on a manifest (FORMATS.md section 5): the fit report (section 7).
#[pyfunction]
#[pyo3(signature = (manifest, *, horizon_s=None))]
fn fit(py: Python<'_>, manifest: PathBuf, horizon_s: Option<f64>) -> PyResult<Py<PyAny>> {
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
fn predict(py: Python<'_>, manifest: PathBuf, model: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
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

/// Describing-function analysis of a scenario's band against its loop (FORMATS.md
/// section 10): `nonlinearity`, `intersections`, `approximations`, and Nyquist arrays.
#[pyfunction]
fn describing_function(py: Python<'_>, scenario: &Bound<'_, PyScenario>) -> PyResult<Py<PyAny>> {
    let sc = &scenario.get().inner;
    let rep = run_detached(py, || bb_core::describing_function::analyse(sc))?;
    let v = serde_json::to_value(&rep).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let d = json_to_py(py, &v)?;
    // The curves as numpy arrays: frequencies, amplitudes, and complex -G and -1/N.
    let cplx = |pts: &[[f64; 2]]| -> Vec<num_complex::Complex64> {
        pts.iter()
            .map(|p| num_complex::Complex64::new(p[0], p[1]))
            .collect()
    };
    d.set_item("nyquist_omega", rep.nyquist_omega.clone().into_pyarray(py))?;
    d.set_item(
        "nyquist_minus_g",
        cplx(&rep.nyquist_minus_g).into_pyarray(py),
    )?;
    d.set_item(
        "locus_amplitude",
        rep.locus_amplitude.clone().into_pyarray(py),
    )?;
    d.set_item(
        "locus_minus_inv_n",
        cplx(&rep.locus_minus_inv_n).into_pyarray(py),
    )?;
    Ok(d.unbind())
}

/// Sweep scenario parameters by dotted path: `{"effect.0.a2": (lo, hi)}` draws uniformly
/// (`samples` draws), a list or array gives values (their grid when no `samples`).
/// Returns a dict of numpy arrays (FORMATS.md section 11).
#[pyfunction]
#[pyo3(signature = (scenario, params, *, samples=None, seed=0, threads=None, start=None, stop=None, keep_trajectories=false))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    params: &Bound<'py, PyDict>,
    samples: Option<usize>,
    seed: u64,
    threads: Option<usize>,
    start: Option<usize>,
    stop: Option<usize>,
    keep_trajectories: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let range = match (start, stop) {
        (None, None) => None,
        (a, b) => Some((a.unwrap_or(0), b.unwrap_or(usize::MAX))),
    };
    use bb_core::sweep::{Draw, Plan, SweepOptions, SweepParam};
    let mut ps = Vec::new();
    let mut all_values = true;
    for (k, v) in params.iter() {
        let path: String = k.extract()?;
        let draw = if let Ok((lo, hi)) = v.extract::<(f64, f64)>() {
            all_values = false;
            Draw::Uniform { lo, hi }
        } else if let Ok(vals) = v.extract::<Vec<f64>>() {
            Draw::Values(vals)
        } else {
            return Err(PyValueError::new_err(format!(
                "params[{path:?}]: give (low, high) or a sequence of values"
            )));
        };
        ps.push(SweepParam { path, draw });
    }
    let plan = match samples {
        Some(n) => Plan::Random { samples: n },
        None if all_values => Plan::Grid,
        None => return Err(PyValueError::new_err("uniform ranges need samples=")),
    };
    let sc = &scenario.get().inner;
    let rows = run_detached(py, || {
        let mut rows = Vec::new();
        bb_core::sweep::sweep(
            sc,
            &ps,
            plan,
            SweepOptions {
                seed,
                threads,
                chunk: 256,
                range,
                keep_trajectories,
            },
            |r| {
                rows.extend_from_slice(r);
                Ok(())
            },
            |_, _| {
                // Ctrl-C between chunks.
                if Python::attach(|py| py.check_signals()).is_err() {
                    std::ops::ControlFlow::Break(())
                } else {
                    std::ops::ControlFlow::Continue(())
                }
            },
        )?;
        Ok(rows)
    })?;
    py.check_signals()?;
    let out = PyDict::new(py);
    if keep_trajectories {
        let list = PyList::empty(py);
        for r in &rows {
            match &r.trajectory {
                Some(tr) => {
                    let d = PyDict::new(py);
                    d.set_item("time", tr.time.clone().into_pyarray(py))?;
                    d.set_item(
                        "states",
                        PyArray2::from_vec2(py, &tr.states)
                            .map_err(|e| PyValueError::new_err(e.to_string()))?,
                    )?;
                    list.append(d)?;
                }
                None => list.append(py.None())?,
            }
        }
        out.set_item("trajectories", list)?;
    }
    for (d, p) in ps.iter().enumerate() {
        let v: Vec<f64> = rows.iter().map(|r| r.values[d]).collect();
        out.set_item(&p.path, v.into_pyarray(py))?;
    }
    out.set_item(
        "lc_detected",
        rows.iter()
            .map(|r| r.lc_detected)
            .collect::<Vec<bool>>()
            .into_pyarray(py),
    )?;
    out.set_item(
        "lc_frequency_rad_s",
        rows.iter()
            .map(|r| r.lc_frequency_rad_s)
            .collect::<Vec<f64>>()
            .into_pyarray(py),
    )?;
    out.set_item(
        "lc_peak_to_peak",
        rows.iter()
            .map(|r| r.lc_peak_to_peak)
            .collect::<Vec<f64>>()
            .into_pyarray(py),
    )?;
    let nseg = rows
        .iter()
        .map(|r| r.segment_outcomes.len())
        .max()
        .unwrap_or(0);
    let seg: Vec<Vec<u8>> = rows
        .iter()
        .map(|r| {
            (0..nseg)
                .map(|k| r.segment_outcomes.get(k).copied().unwrap_or(0))
                .collect()
        })
        .collect();
    let seg = if rows.is_empty() || nseg == 0 {
        numpy::PyArray2::<u8>::zeros(py, [rows.len(), nseg], false)
    } else {
        numpy::PyArray2::from_vec2(py, &seg).map_err(|e| PyValueError::new_err(e.to_string()))?
    };
    out.set_item("segment_outcomes", seg)?;
    out.set_item(
        "final_error",
        rows.iter()
            .map(|r| r.final_error)
            .collect::<Vec<f64>>()
            .into_pyarray(py),
    )?;
    let errors: Vec<Option<String>> = rows.iter().map(|r| r.error.clone()).collect();
    out.set_item("error", errors)?;
    out.set_item(
        "sample",
        rows.iter()
            .map(|r| r.index as u64)
            .collect::<Vec<u64>>()
            .into_pyarray(py),
    )?;
    Ok(out)
}

/// The linear model of a scenario's rig at the origin, `(A, B, C, D)` as numpy arrays
/// (ready for `control.ss`): smooth effects included, memory effects left out.
#[pyfunction]
fn linearize<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
    let (a, b, c, d) = scenario.get().inner.rig.linearize();
    let conv = |m: &nalgebra::DMatrix<f64>| -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    };
    pyo3::types::PyTuple::new(py, [conv(&a)?, conv(&b)?, conv(&c)?, conv(&d)?])
}

/// The Python module.
#[pymodule]
fn _bbcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimResult>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(predict, m)?)?;
    m.add_function(wrap_pyfunction!(describing_function, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    Ok(())
}
