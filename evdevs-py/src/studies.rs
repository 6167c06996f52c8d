//! The studies from Python: `sweep`, `perf`, `label`, `optimum`, each with the GIL released.

use std::path::PathBuf;

use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyByteArray;
use serde_json::json;

use evdevs::studies::ems;
use evdevs::studies::label::{self as label_study, LabelOptions};
use evdevs::studies::optimum::{self as dp, OptimumOptions};
use evdevs::studies::perf::{self as perf_study, PerfOptions};
use evdevs::studies::{Row, Shard, Study, StudyError, Sweep, SweepOptions};
use evdevs::topology::{self, TopologyFile};

use crate::bytes::f64_bytearray;
use crate::cycle::CycleArg;
use crate::errors;
use crate::model::Model;

/// A sweep's table, kept on the Rust side: one row per (point, cycle), the CLI's columns.
#[pyclass(module = "evdevs._native", name = "SweepTable", frozen)]
pub struct SweepTable {
    header: Vec<String>,
    /// Whether each column holds numbers (the point, numeric parameters, every metric).
    numeric: Vec<bool>,
    rows: Vec<Row>,
}

impl SweepTable {
    fn new(sweep: &Sweep, rows: Vec<Row>) -> SweepTable {
        let header = evdevs::studies::table::header(&sweep.parameters, &sweep.metrics);
        let mut numeric = vec![true, false];
        numeric.extend(sweep.study.parameters.iter().map(|p| p.numeric()));
        numeric.push(false);
        numeric.extend(sweep.metrics.iter().map(|_| true));
        SweepTable {
            header,
            numeric,
            rows,
        }
    }

    /// Cell `j ≥ 1` of `row` as text ([`Row::cells`] is the header after `point`).
    fn cell(row: &Row, j: usize) -> &str {
        row.cells().nth(j - 1).unwrap_or("")
    }
}

#[pymethods]
impl SweepTable {
    /// The column names, in the CLI table's order.
    fn header(&self) -> Vec<String> {
        self.header.clone()
    }

    /// Whether each column is numeric.
    fn numeric(&self) -> Vec<bool> {
        self.numeric.clone()
    }

    fn __len__(&self) -> usize {
        self.rows.len()
    }

    /// A numeric column as `(values, present)`: f64 bytes, and one byte per row, 1 where the
    /// cell has a value (a point whose run failed has none; its value bytes are 0).
    fn numeric_column<'py>(
        &self,
        py: Python<'py>,
        j: usize,
    ) -> PyResult<(Bound<'py, PyByteArray>, Bound<'py, PyByteArray>)> {
        if !self.numeric.get(j).copied().unwrap_or(false) {
            return Err(PyIndexError::new_err(format!("column {j} is not numeric")));
        }
        let mut values = Vec::with_capacity(self.rows.len());
        for r in &self.rows {
            let v = if j == 0 {
                Some(r.point as f64)
            } else {
                let c = SweepTable::cell(r, j);
                // The cells are `table::number`s, which read back exactly, or empty.
                match c {
                    "" => None,
                    c => Some(c.parse::<f64>().map_err(|_| {
                        errors::Error::new_err(format!(
                            "internal error: point {} column {}: {c:?} is not a number",
                            r.point, self.header[j]
                        ))
                    })?),
                }
            };
            values.push(v);
        }
        let data = f64_bytearray(py, values.iter().map(|v| v.unwrap_or(0.0)))?;
        let present: Vec<u8> = values.iter().map(|v| u8::from(v.is_some())).collect();
        Ok((data, PyByteArray::new(py, &present)))
    }

    /// A text column.
    fn text_column(&self, j: usize) -> PyResult<Vec<String>> {
        if j == 0 || j >= self.header.len() || self.numeric[j] {
            return Err(PyIndexError::new_err(format!(
                "column {j} is not a text column"
            )));
        }
        Ok(self
            .rows
            .iter()
            .map(|r| SweepTable::cell(r, j).to_string())
            .collect())
    }
}

/// `value`, a count of at least 1 given to the Python argument `name`.
fn positive(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value)
        .ok()
        .filter(|&v| v >= 1)
        .ok_or_else(|| PyValueError::new_err(format!("{name}={value}: give at least 1")))
}

/// The topology and path of `model`, copied under a short borrow (the GIL is then released
/// with owned data, so another thread may `set` meanwhile).
fn snapshot(model: &Bound<'_, Model>) -> (TopologyFile, PathBuf) {
    let m = model.borrow();
    (m.file.clone(), m.path.clone())
}

/// Native: runs a study (a file, or JSON text standing at `path`) on `jobs` threads.
#[pyfunction]
#[pyo3(signature = (path, json_text=None, jobs=None))]
pub fn sweep(
    py: Python<'_>,
    path: PathBuf,
    json_text: Option<String>,
    jobs: Option<i64>,
) -> PyResult<SweepTable> {
    let jobs = match jobs {
        Some(j) => positive("jobs", j)?,
        None => SweepOptions::default().jobs,
    };
    let label = format!("study {}", path.display());
    let study_err =
        |e: StudyError| errors::StudyError::new_err(format!("{label}: {}", errors::chain(&e)));
    py.detach(|| {
        errors::guard("sweep", || {
            let study = match &json_text {
                Some(t) => Study::parse_json(t, &path),
                None => Study::load(&path),
            }
            .map_err(errors::study)?;
            let sweep = Sweep::prepare(study).map_err(study_err)?;
            let mut rows = Vec::new();
            let mut interrupt = None;
            let res = sweep.run_points(
                Shard::ALL,
                0,
                jobs,
                &mut |chunk: &[Row]| {
                    rows.extend_from_slice(chunk);
                    // Between chunks, in the calling thread: a Ctrl-C stops the sweep.
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        interrupt = Some(e);
                        return Err(StudyError::Merge("interrupted".into()));
                    }
                    Ok(())
                },
                &|_| {},
                &|| false,
            );
            if let Some(e) = interrupt {
                return Err(e);
            }
            res.map_err(study_err)?;
            Ok(SweepTable::new(&sweep, rows))
        })
    })
}

/// Native: the performance tests of `model`, as the JSON `evdevs perf --json` prints.
#[pyfunction]
#[pyo3(signature = (model, hold=None))]
pub fn perf(model: &Bound<'_, Model>, hold: Option<f64>) -> PyResult<String> {
    // The library checks the range (a `StudyError` naming the topology).
    let hold = hold.unwrap_or(perf_study::HOLD_S);
    let (file, path) = snapshot(model);
    model.py().detach(|| {
        errors::guard("perf", || {
            let p = perf_study::perf(&file, &path, &PerfOptions { hold_s: hold })
                .map_err(errors::study)?;
            Ok(p.to_json().to_string())
        })
    })
}

/// Native: the EPA label of `model`, as the JSON `evdevs label --json` prints.
#[pyfunction]
#[pyo3(signature = (model, model_year=None))]
pub fn label(model: &Bound<'_, Model>, model_year: Option<u32>) -> PyResult<String> {
    let opts = LabelOptions {
        model_year,
        ..LabelOptions::default()
    };
    let (file, path) = snapshot(model);
    model.py().detach(|| {
        errors::guard("label", || {
            let l = label_study::label(&file, &path, &opts).map_err(errors::study)?;
            Ok(l.to_json().to_string())
        })
    })
}

/// Native: the DP optimum of a hybrid on a cycle as the JSON `evdevs optimum --json` prints,
/// plus its trajectory (columns) and, with `replay`, the replay's whole summary (`replay`;
/// without it the `replay…` keys are null).
#[pyfunction]
#[pyo3(signature = (model, cycle, soc_points=None, controls=None, parallel=false, allow_infeasible=false, replay=true))]
#[allow(clippy::too_many_arguments)]
pub fn optimum(
    model: &Bound<'_, Model>,
    cycle: &Bound<'_, PyAny>,
    soc_points: Option<i64>,
    controls: Option<i64>,
    parallel: bool,
    allow_infeasible: bool,
    replay: bool,
) -> PyResult<String> {
    let dir = model.borrow().models_dir();
    let cycle = CycleArg::extract(cycle)?;
    let opts = OptimumOptions {
        soc_points: soc_points.map_or(Ok(dp::DEFAULT_SOC_POINTS), |n| positive("soc_points", n))?,
        controls: controls.map_or(Ok(dp::DEFAULT_CONTROLS), |n| positive("controls", n))?,
        parallel,
        allow_infeasible,
    };
    let (file, path) = snapshot(model);
    model.py().detach(|| {
        errors::guard("optimum", || {
            let cycle = cycle.resolve(Some(&dir))?;
            let load = topology::LoadOptions {
                cycle: Some(cycle.clone()),
                ..topology::LoadOptions::default()
            };
            let built = topology::build(file.clone(), &path, &load).map_err(errors::model)?;
            let o = dp::optimum(&built, &cycle, &opts).map_err(errors::study)?;
            let mut trajectory = serde_json::Map::new();
            for (k, name) in ems::TRAJECTORY_COLUMNS.iter().enumerate() {
                let col: Vec<f64> = o.trajectory.iter().map(|s| s.values()[k]).collect();
                trajectory.insert(name.to_string(), json!(col));
            }
            let mut v = if replay {
                let r = ems::replay_optimum(&file, &path, &cycle, &o).map_err(errors::study)?;
                let mut v = ems::optimum_json(&o, Some(&r.summary), &[]);
                // The value itself, not its JSON text read back: serde_json's reader (without
                // its float_roundtrip feature) may round the last bit differently.
                v["replay"] = serde_json::to_value(&r.summary)
                    .map_err(|e| errors::Error::new_err(e.to_string()))?;
                v
            } else {
                ems::optimum_json(&o, None, &[])
            };
            if let Some(m) = v.as_object_mut() {
                m.remove("compare");
            }
            v["trajectory"] = serde_json::Value::Object(trajectory);
            Ok(v.to_string())
        })
    })
}

/// The unit of a series column (`"s"`, `"m/s"`, `"W"`, …), or None.
#[pyfunction]
pub fn column_unit(name: &str) -> Option<&'static str> {
    evdevs::report::column_unit(name)
}
