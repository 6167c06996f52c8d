//! The exceptions: `evdevs.Error` and one subclass per kind of input, each carrying the
//! library's message (file, line:column, model path), its causes joined as the CLI prints them.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::PyErr;

create_exception!(
    evdevs,
    Error,
    PyException,
    "Any error of evdevs: its message names the file, line:column or model path."
);
create_exception!(
    evdevs,
    ModelError,
    Error,
    "A topology that cannot be read, parsed, overridden (`Model.set`) or built."
);
create_exception!(
    evdevs,
    CycleError,
    Error,
    "A drive cycle that cannot be read or is not valid."
);
create_exception!(
    evdevs,
    RunError,
    Error,
    "A run that failed: bad options, an event script, physics that degenerated, an open ledger."
);
create_exception!(
    evdevs,
    StudyError,
    Error,
    "A study (sweep, perf, label, optimum) that cannot be prepared or run."
);

/// The error and its causes as the CLI prints them after `error: `
/// ([`evdevs::report::error_chain`]).
pub fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    evdevs::report::error_chain(std::iter::successors(Some(e), |e| e.source()))
}

/// `e` as a `ModelError`.
pub fn model(e: impl std::error::Error + 'static) -> PyErr {
    ModelError::new_err(chain(&e))
}

/// `e` as a `CycleError`.
pub fn cycle(e: impl std::error::Error + 'static) -> PyErr {
    CycleError::new_err(chain(&e))
}

/// `e` as a `RunError`, after `prefix: ` (the CLI's `running PATH`).
pub fn run(prefix: &str, e: impl std::error::Error + 'static) -> PyErr {
    RunError::new_err(format!("{prefix}: {}", chain(&e)))
}

/// `e` as a `StudyError`.
pub fn study(e: impl std::error::Error + 'static) -> PyErr {
    StudyError::new_err(chain(&e))
}

/// Runs `f`, a panic in it (a bug) raised as `evdevs.Error` instead of crossing into Python.
pub fn guard<T>(what: &str, f: impl FnOnce() -> pyo3::PyResult<T>) -> pyo3::PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
        let msg = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        Err(Error::new_err(format!(
            "{what}: internal error (a bug in evdevs; please report it): {msg}"
        )))
    })
}
