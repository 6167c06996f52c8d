//! Python values as the RON expressions `--set PATH=VALUE` takes.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyList, PyString, PyTuple};

/// `v` as RON: `bool` → `true`/`false`, `int` → an integer, `float` → a float (`1800.0`),
/// `str` → the text itself (a RON expression, as after `--set PATH=`: `"EnergyWh(6e4)"`,
/// `"Some(0.3)"`), `None` → `None`, a list or tuple → `[…]` of its items.
pub fn to_ron(v: &Bound<'_, PyAny>) -> PyResult<String> {
    to_ron_at(v, 0)
}

/// Deepest nesting of lists [`to_ron`] follows: a list that holds itself, or one nested
/// deeper, is refused (it would overflow the stack).
const MAX_DEPTH: usize = 64;

fn to_ron_at(v: &Bound<'_, PyAny>, depth: usize) -> PyResult<String> {
    if depth > MAX_DEPTH {
        return Err(PyValueError::new_err(format!(
            "cannot set a parameter to a list nested more than {MAX_DEPTH} deep (or one that holds itself)"
        )));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(v.extract::<bool>()?.to_string());
    }
    if v.is_instance_of::<PyInt>() {
        // Python's own decimal text: exact however large (RON then says if it fits).
        // (through `__index__`: an IntEnum's text is its name, not its value).
        return Ok(v.call_method0("__index__")?.str()?.to_string());
    }
    if v.is_instance_of::<PyFloat>() {
        let x: f64 = v.extract()?;
        return Ok(format!("{x:?}"));
    }
    if v.is_instance_of::<PyString>() {
        return v.extract::<String>();
    }
    if v.is_none() {
        return Ok("None".into());
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<String>> =
            v.try_iter()?.map(|i| to_ron_at(&i?, depth + 1)).collect();
        return Ok(format!("[{}]", items?.join(", ")));
    }
    // numpy scalars and arrays: their Python value (`np.bool_(True)` is `True`, not 1.0).
    if v.hasattr("tolist")? {
        let plain = v.call_method0("tolist")?;
        if !plain.is(v) {
            return to_ron_at(&plain, depth + 1);
        }
    }
    Err(PyTypeError::new_err(format!(
        "cannot set a parameter to a {}: give a bool, int, float, None, a list, or a str holding a RON expression",
        v.get_type().name()?
    )))
}
