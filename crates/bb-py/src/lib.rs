//! `bbcore`: Python bindings of bb-core. Conversion and GIL handling only: every number is
//! computed by bb-core. Long calls run with the GIL released (`py.detach`), and a Rust panic
//! is caught and raised as `bbcore.BbError`, never unwinding into Python.

use bb_core::scenario::Scenario;
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyType};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

mod analysis;
mod convert;
mod errors;
mod fit;
mod scenario;
mod simulate;
mod sweep;
use convert::*;
use errors::*;
use scenario::*;
use simulate::*;

/// The Python module.
#[pymodule]
fn _bbcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimResult>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit::predict, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::describing_function, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(analysis::linearize, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::threshold, m)?)?;
    Ok(())
}
