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

/// The linear model of a scenario's rig at the origin, `(A, B, C, D)` as numpy arrays
/// (ready for `control.ss`): smooth effects included, memory effects left out.
#[pyfunction]
pub(crate) fn linearize<'py>(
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
