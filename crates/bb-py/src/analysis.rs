//! `bbcore.describing_function` and `bbcore.linearize`.

use crate::*;

/// Describing-function analysis of a scenario's band against its loop (FORMATS.md
/// section 10): `nonlinearity`, `intersections`, `approximations`, and Nyquist arrays.
#[pyfunction]
pub(crate) fn describing_function(
    py: Python<'_>,
    scenario: &Bound<'_, PyScenario>,
) -> PyResult<Py<PyAny>> {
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

fn mat<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    if rows.is_empty() || m.ncols() == 0 {
        return Ok(PyArray2::zeros(py, [m.nrows(), m.ncols()], false));
    }
    PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The linear model of a scenario's rig at an operating point, as a dict: `A B C D` (numpy),
/// `state_names`, `input_name`, `output_names`, `state` and `input` of the point, `reference`
/// (the set point of an equilibrium, else None), `residual` (largest |dx/dt| left there) and
/// `closed_loop` (`A B dt K`, or None without a controller or at a given point).
///
/// `at`: None, the closed loop's equilibrium for the scenario's reference at t = 0; a number,
/// the equilibrium for that set point (m); `"origin"`; or `{"state": [...], "input": u}`.
/// Memory effects (band, dry friction) and delays are left out.
#[pyfunction]
#[pyo3(signature = (scenario, at=None))]
pub(crate) fn linearize<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyScenario>,
    at: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    use bb_core::linear::At;
    let sc = &scenario.get().inner;
    let n = sc.rig.nx();
    let at = match at {
        None => At::Equilibrium(None),
        Some(v) => {
            if let Ok(r) = v.extract::<f64>() {
                At::Equilibrium(Some(r))
            } else if let Ok(s) = v.extract::<String>() {
                if s != "origin" {
                    return Err(PyValueError::new_err(format!(
                        "at = {s:?}: give None (the equilibrium), a set point in m, \"origin\" or {{\"state\": [...], \"input\": u}}"
                    )));
                }
                At::Point {
                    state: vec![0.0; n],
                    input: 0.0,
                }
            } else if let Ok(d) = v.cast::<PyDict>() {
                for k in d.keys() {
                    let k: String = k.extract()?;
                    if k != "state" && k != "input" {
                        return Err(PyValueError::new_err(format!(
                            "at: unknown key {k:?} (give \"state\" and \"input\")"
                        )));
                    }
                }
                let state: Vec<f64> = match d.get_item("state")? {
                    Some(s) => s.extract().map_err(|_| {
                        PyValueError::new_err("at[\"state\"]: a sequence of numbers is needed")
                    })?,
                    None => return Err(PyValueError::new_err("at: \"state\" is missing")),
                };
                let input: f64 = match d.get_item("input")? {
                    Some(u) => u
                        .extract()
                        .map_err(|_| PyValueError::new_err("at[\"input\"]: a number is needed"))?,
                    None => 0.0,
                };
                At::Point { state, input }
            } else {
                return Err(PyValueError::new_err(
                    "at: give None (the equilibrium), a set point in m, \"origin\" or {\"state\": [...], \"input\": u}",
                ));
            }
        }
    };
    let lm = run_detached(py, || bb_core::linear::linearize(sc, &at))?;
    let d = PyDict::new(py);
    d.set_item("A", mat(py, &lm.a)?)?;
    d.set_item("B", mat(py, &lm.b)?)?;
    d.set_item("C", mat(py, &lm.c)?)?;
    d.set_item("D", mat(py, &lm.d)?)?;
    d.set_item("state_names", lm.state_names)?;
    d.set_item("input_name", lm.input_name)?;
    d.set_item("output_names", lm.output_names)?;
    d.set_item("state", lm.point.state.into_pyarray(py))?;
    d.set_item("input", lm.point.input)?;
    d.set_item("reference", lm.point.reference)?;
    d.set_item("residual", lm.point.residual)?;
    match lm.closed_loop {
        Some(cl) => {
            let c = PyDict::new(py);
            c.set_item("A", mat(py, &cl.a)?)?;
            c.set_item("B", mat(py, &cl.b)?)?;
            c.set_item("dt", cl.dt)?;
            c.set_item("K", cl.k.into_pyarray(py))?;
            d.set_item("closed_loop", c)?;
        }
        None => d.set_item("closed_loop", py.None())?,
    }
    Ok(d)
}
