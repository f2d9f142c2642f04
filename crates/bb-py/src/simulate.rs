//! `bbcore.SimResult` and `bbcore.simulate`.

use crate::*;

/// Result of [`simulate`]: arrays indexed (signal, time), logged every `sim.log_dt`.
#[pyclass(name = "SimResult", module = "bbcore", frozen)]
pub(crate) struct PySimResult {
    /// Log times (s), shape (n,).
    #[pyo3(get)]
    time: Py<PyAny>,
    /// States (SI units: m, m/s, rad, rad/s; `state_names` gives the order), shape
    /// (n_states, n).
    #[pyo3(get)]
    states: Py<PyAny>,
    /// Controller output (or open-loop input) held at the log times, in the plant's input
    /// units (he2007: N m per `input_gain`; yu2009: V), shape (n,).
    #[pyo3(get)]
    inputs: Py<PyAny>,
    /// Input reaching the plant at the log times (after `input_delay`, before saturation
    /// and actuator lag), shape (n,).
    #[pyo3(get)]
    applied: Py<PyAny>,
    /// Reference of the ball position at the log times (m), shape (n,).
    #[pyo3(get)]
    x_ref: Py<PyAny>,
    /// Angle the ball sees (rad): the band's output plus `angle_offset`, shape (n,).
    #[pyo3(get)]
    theta: Py<PyAny>,
    /// Mode codes (`bbcore.Mode`): bits 0-1 the band (0 hold, 1 contact+, 2 contact-,
    /// 3 Omega), bit 2 beam stuck, bit 3 ball stuck; shape (n,), uint8.
    #[pyo3(get)]
    modes: Py<PyAny>,
    /// Built into Python objects on first access (a sweep of runs rarely reads them).
    events_raw: Vec<bb_core::sim::EventRecord>,
    events: pyo3::sync::PyOnceLock<Py<PyAny>>,
    summary_raw: serde_json::Value,
    summary: pyo3::sync::PyOnceLock<Py<PyAny>>,
    /// Names of the states, in the order of `states`' rows.
    #[pyo3(get)]
    state_names: Vec<String>,
    /// The controller law's own signals at the log times (`Hd`, `Vd` of IDA-PBC, ...).
    #[pyo3(get)]
    law_signals: Py<PyAny>,
}

#[pymethods]
impl PySimResult {
    /// Every located event, in time order: dicts with `t` (s), `guard` (the guard's name),
    /// `from` and `to` (mode codes, `bbcore.Mode`).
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

    /// The run as a pandas DataFrame, one row per log time: `t` (s), the state names, `x_ref`
    /// (m), `u` (the applied input), `u_cmd` (the controller's output), `theta` (rad), `mode`
    /// (categorical, `bbcore.Mode` names) and the law's signals. Needs pandas.
    fn to_pandas(slf: &Bound<'_, Self>) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        Ok(py
            .import("bbcore._frames")?
            .call_method1("sim_frame", (slf,))?
            .unbind())
    }

    /// The run summary (FORMATS.md section 8).
    #[getter]
    fn summary(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.summary
            .get_or_try_init(py, || json_to_py(py, &self.summary_raw).map(|v| v.unbind()))
            .map(|v| v.clone_ref(py))
    }
}

/// Simulate a scenario: the sampled-data loop with its hybrid plant, every mode switch
/// located, from `[initial]` to `sim.t_end`. Raises `IntegrationError` when the run cannot be
/// continued (the ball leaves the beam, a step budget is spent). The GIL is released while
/// it runs.
#[pyfunction]
pub(crate) fn simulate(py: Python<'_>, scenario: &Bound<'_, PyScenario>) -> PyResult<PySimResult> {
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
        applied: r.applied.into_pyarray(py).into_any().unbind(),
        x_ref: r.reference.into_pyarray(py).into_any().unbind(),
        theta: r.theta.into_pyarray(py).into_any().unbind(),
        modes: r.modes.into_pyarray(py).into_any().unbind(),
        events_raw: r.events,
        events: pyo3::sync::PyOnceLock::new(),
        summary_raw: summary,
        summary: pyo3::sync::PyOnceLock::new(),
        state_names: r.state_names.iter().map(|s| s.to_string()).collect(),
    })
}
