//! `bbcore.sweep`.

use crate::*;

/// One parameter's spec: `(lo, hi)` uniform; `("uniform", lo, hi)`, `("normal", mean,
/// std)`, `("values", [v, ...])` (what `bbcore.Uniform`, `Normal`, `Values` and `Grid` pass);
/// a list or array: values.
fn param_draw(path: &str, v: &Bound<'_, PyAny>) -> PyResult<(bb_core::sweep::Draw, bool)> {
    use bb_core::sweep::Draw;
    let bad = |what: String| PyValueError::new_err(format!("params[{path:?}]: {what}"));
    if let Ok((tag, a, b)) = v.extract::<(String, f64, f64)>() {
        return match tag.as_str() {
            "uniform" => Ok((Draw::Uniform { lo: a, hi: b }, false)),
            "normal" => Ok((Draw::Normal { mean: a, std: b }, false)),
            _ => Err(bad(format!(
                "unknown draw {tag:?} (uniform, normal, values)"
            ))),
        };
    }
    if let Ok((tag, vals)) = v.extract::<(String, Vec<f64>)>() {
        return match tag.as_str() {
            "values" => Ok((Draw::Values(vals), true)),
            _ => Err(bad(format!(
                "unknown draw {tag:?} (uniform, normal, values)"
            ))),
        };
    }
    if let Ok((lo, hi)) = v.extract::<(f64, f64)>() {
        if v.cast::<pyo3::types::PyTuple>().is_ok() {
            return Ok((Draw::Uniform { lo, hi }, false));
        }
    }
    if let Ok(vals) = v.extract::<Vec<f64>>() {
        return Ok((Draw::Values(vals), true));
    }
    Err(bad(
        "give bbcore.Uniform(lo, hi), bbcore.Normal(mean, std), bbcore.Values([...]), bbcore.Grid(lo, hi, n), (low, high) or an array of values".into(),
    ))
}

/// Sweep scenario parameters by dotted path. Each parameter: `(lo, hi)` or
/// `("uniform", lo, hi)` draws uniformly, `("normal", mean, std)` normally, `("values",
/// [...])` or a sequence gives values. With `samples`, that many draws (a Latin hypercube with
/// `lhs=True`; values are drawn from); without, the grid of every parameter's values.
/// Returns a dict of numpy arrays (FORMATS.md section 11).
#[pyfunction]
#[pyo3(signature = (scenario, params, *, samples=None, seed=0, threads=None, start=None, stop=None, keep_trajectories=false, lhs=false, progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    params: &Bound<'py, PyDict>,
    samples: Option<usize>,
    seed: u64,
    threads: Option<usize>,
    start: Option<usize>,
    stop: Option<usize>,
    keep_trajectories: bool,
    lhs: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let range = match (start, stop) {
        (None, None) => None,
        (a, b) => Some((a.unwrap_or(0), b.unwrap_or(usize::MAX))),
    };
    use bb_core::sweep::{Plan, SweepOptions, SweepParam};
    let mut ps = Vec::new();
    let mut all_values = true;
    for (k, v) in params.iter() {
        let path: String = k.extract()?;
        let (draw, is_values) = param_draw(&path, &v)?;
        all_values &= is_values;
        ps.push(SweepParam { path, draw });
    }
    let plan =
        match (samples, lhs) {
            (Some(n), false) => Plan::Random { samples: n },
            (Some(n), true) => Plan::LatinHypercube { samples: n },
            (None, true) => return Err(PyValueError::new_err("lhs=True needs samples=")),
            (None, false) if all_values => Plan::Grid,
            (None, false) => return Err(PyValueError::new_err(
                "uniform and normal draws need samples= (a grid needs values for every parameter)",
            )),
        };
    let sc = &scenario.get().inner;
    let cb_error: std::sync::Mutex<Option<PyErr>> = std::sync::Mutex::new(None);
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
            |done, total| {
                // Ctrl-C between chunks; the callback (an exception it raises stops the sweep).
                Python::attach(|py| {
                    if py.check_signals().is_err() {
                        return std::ops::ControlFlow::Break(());
                    }
                    if let Some(cb) = progress.as_ref() {
                        if let Err(e) = cb.call1(py, (done, total)) {
                            *cb_error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                            return std::ops::ControlFlow::Break(());
                        }
                    }
                    std::ops::ControlFlow::Continue(())
                })
            },
        )?;
        Ok(rows)
    })?;
    if let Some(e) = cb_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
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

/// The value of a parameter at which a binary outcome switches: `(cut, misclassified,
/// outcome_below)`, or None with fewer than two finite values.
#[pyfunction]
pub(crate) fn threshold(
    values: Vec<f64>,
    outcome: Vec<bool>,
) -> PyResult<Option<(f64, usize, bool)>> {
    if values.len() != outcome.len() {
        return Err(PyValueError::new_err(format!(
            "threshold: {} values but {} outcomes",
            values.len(),
            outcome.len()
        )));
    }
    Ok(bb_core::sweep::threshold(&values, &outcome))
}
