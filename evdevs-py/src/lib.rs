//! The native part of the Python package `evdevs` (`evdevs._native`): the library's models,
//! cycles, runs and studies behind a Python API. The pure-Python package in `python/evdevs/`
//! wraps what this returns (JSON texts, column bytes) into dicts, numpy arrays and tables.
//!
//! Every call that simulates releases the GIL ([`Python::detach`]); every error is a Python
//! exception of [`errors`]' hierarchy with the library's message; a panic is caught before it
//! reaches Python and raised as `evdevs.Error`.

use pyo3::prelude::*;

mod bytes;
mod cycle;
mod errors;
mod model;
mod studies;
mod value;

/// The module `evdevs._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", py.get_type::<errors::Error>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("CycleError", py.get_type::<errors::CycleError>())?;
    m.add("RunError", py.get_type::<errors::RunError>())?;
    m.add("StudyError", py.get_type::<errors::StudyError>())?;
    m.add_class::<model::Model>()?;
    m.add_class::<model::RunOutput>()?;
    m.add_class::<cycle::Cycle>()?;
    m.add_class::<studies::SweepTable>()?;
    m.add_function(wrap_pyfunction!(cycle::bundled_cycles, m)?)?;
    m.add_function(wrap_pyfunction!(studies::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(studies::perf, m)?)?;
    m.add_function(wrap_pyfunction!(studies::label, m)?)?;
    m.add_function(wrap_pyfunction!(studies::optimum, m)?)?;
    m.add_function(wrap_pyfunction!(studies::column_unit, m)?)?;
    Ok(())
}
