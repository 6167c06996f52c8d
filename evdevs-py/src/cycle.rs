//! `evdevs.Cycle`: a validated drive cycle (bundled, from a CSV file, or from arrays).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyByteArray;

use evdevs::cycle::{DriveCycle, BUNDLED_CYCLES};

use crate::bytes::{f64_bytearray, f64_vec};
use crate::errors;

/// A drive cycle: times [s], speeds [m/s] and grades (rise/run), validated (starts at 0 s,
/// strictly increasing times, speeds ≥ 0, finite values).
#[pyclass(module = "evdevs._native", name = "Cycle", frozen)]
#[derive(Clone)]
pub struct Cycle {
    pub inner: DriveCycle,
}

/// A `cycle=` argument, read while the GIL is held and resolved (a file read and parsed)
/// after it is released.
pub enum CycleArg {
    /// A `Cycle` object.
    Given(DriveCycle),
    /// A bundled name or a CSV path.
    Named(String),
}

impl CycleArg {
    /// A `Cycle`, or a bundled name / CSV path (a str or path).
    pub fn extract(arg: &Bound<'_, PyAny>) -> PyResult<CycleArg> {
        if let Ok(c) = arg.extract::<PyRef<'_, Cycle>>() {
            return Ok(CycleArg::Given(c.inner.clone()));
        }
        let name: PathBuf = arg.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "cycle: expected an evdevs.Cycle, a bundled cycle name or a CSV path, got {}",
                arg.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        Ok(CycleArg::Named(name.to_string_lossy().into_owned()))
    }

    /// The cycle, a name resolved as `evdevs run --cycle` does for a topology in `models_dir`
    /// (its `cycles/*.csv` first).
    pub fn resolve(self, models_dir: Option<&Path>) -> PyResult<DriveCycle> {
        match self {
            CycleArg::Given(c) => Ok(c),
            CycleArg::Named(name) => {
                errors::guard("resolving the cycle", || resolve_cached(&name, models_dir))
            }
        }
    }
}

/// A resolved cycle, with the bytes of its file (`None`: an embedded bundled cycle).
struct Cached {
    bytes: Option<Vec<u8>>,
    cycle: DriveCycle,
}

/// Cycles resolved by name or path, per models directory: a run on `cycle="udds"` does not
/// parse the CSV again (0.7 ms of a 2 ms Bolt run) while the file holds the same bytes (it is
/// read, ~10 µs, and compared); an embedded cycle never changes.
static CACHE: Mutex<Vec<(CacheKey, Cached)>> = Mutex::new(Vec::new());

/// (models directory, name or path as given).
type CacheKey = (Option<PathBuf>, String);

/// Most cycles [`CACHE`] keeps (the oldest is dropped).
const CACHE_SIZE: usize = 32;

/// [`DriveCycle::resolve`] through [`CACHE`]: the file is read as the library reads it (a FIFO
/// or a device refused), its bytes compared with the cached ones and parsed only when they
/// differ.
fn resolve_cached(name: &str, models_dir: Option<&Path>) -> PyResult<DriveCycle> {
    // Absolute, so that a change of working directory is a change of key.
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let key = (models_dir.map(absolute), name.to_string());
    let bytes = match DriveCycle::resolve_path(name, models_dir) {
        Some(file) => Some((DriveCycle::read_file(&file).map_err(errors::cycle)?, file)),
        None => None,
    };
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    if let Some((_, c)) = cache.iter().find(|(k, _)| *k == key) {
        if c.bytes.as_deref() == bytes.as_ref().map(|(b, _)| b.as_slice()) {
            return Ok(c.cycle.clone());
        }
    }
    let (cycle, bytes) = match bytes {
        Some((b, file)) => (DriveCycle::from_file_bytes(&file, &b), Some(b)),
        // An embedded cycle, or a name that is neither (the library says so).
        None => (DriveCycle::resolve(name, models_dir), None),
    };
    let cycle = cycle.map_err(errors::cycle)?;
    cache.retain(|(k, _)| *k != key);
    if cache.len() >= CACHE_SIZE {
        cache.remove(0);
    }
    let cached = Cached {
        bytes,
        cycle: cycle.clone(),
    };
    cache.push((key, cached));
    Ok(cycle)
}

#[pymethods]
impl Cycle {
    /// A bundled cycle by name (`udds`, `hwfet`; case-insensitive).
    #[staticmethod]
    fn bundled(name: &str) -> PyResult<Cycle> {
        errors::guard("Cycle.bundled", || {
            DriveCycle::bundled(name)
                .map(|inner| Cycle { inner })
                .map_err(errors::cycle)
        })
    }

    /// A cycle from a CSV file `time_s,speed_mps[,grade]`; its name is the file stem.
    #[staticmethod]
    fn from_csv(path: PathBuf) -> PyResult<Cycle> {
        errors::guard("Cycle.from_csv", || {
            DriveCycle::from_path(&path)
                .map(|inner| Cycle { inner })
                .map_err(errors::cycle)
        })
    }

    /// A bundled name or a CSV path, as `evdevs run --cycle` takes it (a name is looked up in
    /// `models_dir/cycles/*.csv` first, when given).
    #[staticmethod]
    #[pyo3(signature = (name_or_path, models_dir=None))]
    fn load(name_or_path: PathBuf, models_dir: Option<PathBuf>) -> PyResult<Cycle> {
        errors::guard("Cycle.load", || {
            resolve_cached(&name_or_path.to_string_lossy(), models_dir.as_deref())
                .map(|inner| Cycle { inner })
        })
    }

    /// Native: the columns as native-endian f64 bytes (`evdevs.Cycle.from_arrays` passes them).
    #[staticmethod]
    #[pyo3(signature = (name, time_s, speed_mps, grade=None))]
    fn _from_bytes(
        name: &str,
        time_s: &[u8],
        speed_mps: &[u8],
        grade: Option<&[u8]>,
    ) -> PyResult<Cycle> {
        errors::guard("Cycle.from_arrays", || {
            let g = grade.map(f64_vec);
            DriveCycle::from_arrays(name, &f64_vec(time_s), &f64_vec(speed_mps), g.as_deref())
                .map(|inner| Cycle { inner })
                .map_err(errors::cycle)
        })
    }

    /// The cycle's name.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// Duration [s].
    #[getter]
    fn duration_s(&self) -> f64 {
        self.inner.duration_s()
    }

    /// Distance at the target speed [m].
    #[getter]
    fn distance_m(&self) -> f64 {
        self.inner.distance_m()
    }

    fn __len__(&self) -> usize {
        self.inner.num_points()
    }

    /// Native: one column (`time_s`, `speed_mps` or `grade`) as f64 bytes.
    fn _column<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyByteArray>> {
        let c = match name {
            "time_s" => self.inner.time_s(),
            "speed_mps" => self.inner.speed_mps(),
            "grade" => self.inner.grade(),
            _ => {
                return Err(pyo3::exceptions::PyKeyError::new_err(name.to_string()));
            }
        };
        f64_bytearray(py, c.iter().copied())
    }

    fn __repr__(&self) -> String {
        format!(
            "Cycle({:?}, {} points, {:.0} s, {:.3} km)",
            self.inner.name(),
            self.inner.num_points(),
            self.inner.duration_s(),
            self.inner.distance_m() / 1000.0
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .extract::<PyRef<'_, Cycle>>()
            .is_ok_and(|o| o.inner == self.inner)
    }
}

/// The names of the bundled cycles.
#[pyfunction]
pub fn bundled_cycles() -> Vec<&'static str> {
    BUNDLED_CYCLES.to_vec()
}
