//! The studies from Python: `sweep`, `perf`, `label`, `optimum`, each with the GIL released.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyByteArray;
use serde_json::json;

use evdevs::studies::ems;
use evdevs::studies::label::{self as label_study, LabelOptions};
use evdevs::studies::optimum::{self as dp, OptimumOptions};
use evdevs::studies::perf::{self as perf_study, PerfOptions};
use evdevs::studies::{Row, Shard, Study, StudyError, Sweep, SweepOptions};
use evdevs::topology;

use crate::bytes::f64_bytearray;
use crate::cycle::Cycle;
use crate::errors;
use crate::model::Model;

/// A sweep's table, kept on the Rust side: one row per (point, cycle), the CLI's columns.
#[pyclass(module = "evdevs._native", name = "SweepTable", frozen)]
pub struct SweepTable {
    header: Vec<String>,
    /// Whether each column holds numbers (the point, numeric parameters, every metric).
    numeric: Vec<bool>,
    /// Number of parameter columns (after `point` and `cycle`).
    params: usize,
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
            params: sweep.parameters.len(),
            rows,
        }
    }

    /// Cell `j` of `row` as text.
    fn cell(row: &Row, j: usize, params: usize) -> &str {
        match j {
            0 => "",
            1 => &row.cycle,
            j if j < 2 + params => &row.params[j - 2],
            j if j == 2 + params => &row.status,
            j => &row.metrics[j - 3 - params],
        }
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
    /// cell has a value (a point whose run failed has none).
    fn numeric_column<'py>(
        &self,
        py: Python<'py>,
        j: usize,
    ) -> PyResult<(Bound<'py, PyByteArray>, Bound<'py, PyByteArray>)> {
        if !self.numeric.get(j).copied().unwrap_or(false) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "column {j} is not numeric"
            )));
        }
        let p = self.params;
        let values: Vec<Option<f64>> = self
            .rows
            .iter()
            .map(|r| {
                if j == 0 {
                    Some(r.point as f64)
                } else {
                    let c = SweepTable::cell(r, j, p);
                    if c.is_empty() {
                        None
                    } else {
                        c.parse::<f64>().ok()
                    }
                }
            })
            .collect();
        let data = f64_bytearray(py, values.iter().map(|v| v.unwrap_or(0.0)))?;
        let present: Vec<u8> = values.iter().map(|v| u8::from(v.is_some())).collect();
        Ok((data, PyByteArray::new(py, &present)))
    }

    /// A text column.
    fn text_column(&self, j: usize) -> PyResult<Vec<String>> {
        if j >= self.header.len() || self.numeric[j] {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "column {j} is not a text column"
            )));
        }
        let p = self.params;
        Ok(self
            .rows
            .iter()
            .map(|r| SweepTable::cell(r, j, p).to_string())
            .collect())
    }
}

/// Native: runs a study (a file, or JSON text standing at `path`) on `jobs` threads.
#[pyfunction]
#[pyo3(signature = (path, json_text=None, jobs=None))]
pub fn sweep(
    py: Python<'_>,
    path: PathBuf,
    json_text: Option<String>,
    jobs: Option<usize>,
) -> PyResult<SweepTable> {
    let jobs = match jobs {
        Some(0) => {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "jobs=0: give at least 1 worker thread",
            ))
        }
        Some(j) => j,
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
pub fn perf(py: Python<'_>, model: PyRef<'_, Model>, hold: Option<f64>) -> PyResult<String> {
    let hold = hold.unwrap_or(perf_study::HOLD_S);
    let (lo, hi) = (perf_study::HOLD_RATE_WINDOW_S, perf_study::ACCEL_MAX_S);
    if !(hold.is_finite() && (lo..=hi).contains(&hold)) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "hold={hold}: must be between {lo} and {hi} s"
        )));
    }
    let (file, path) = (&model.file, &model.path);
    py.detach(|| {
        errors::guard("perf", || {
            let p = perf_study::perf(file, path, &PerfOptions { hold_s: hold })
                .map_err(errors::study)?;
            Ok(p.to_json().to_string())
        })
    })
}

/// Native: the EPA label of `model`, as the JSON `evdevs label --json` prints.
#[pyfunction]
#[pyo3(signature = (model, model_year=None))]
pub fn label(py: Python<'_>, model: PyRef<'_, Model>, model_year: Option<u32>) -> PyResult<String> {
    let (file, path) = (&model.file, &model.path);
    let opts = LabelOptions {
        model_year,
        ..LabelOptions::default()
    };
    py.detach(|| {
        errors::guard("label", || {
            let l = label_study::label(file, path, &opts).map_err(errors::study)?;
            Ok(l.to_json().to_string())
        })
    })
}

/// Native: the DP optimum of a hybrid on a cycle and its replay through the forward model,
/// as JSON (the trajectory as columns, the replay's summary).
#[pyfunction]
#[pyo3(signature = (model, cycle, soc_points=None, controls=None, parallel=false, allow_infeasible=false, replay=true))]
#[allow(clippy::too_many_arguments)]
pub fn optimum(
    py: Python<'_>,
    model: PyRef<'_, Model>,
    cycle: &Bound<'_, PyAny>,
    soc_points: Option<usize>,
    controls: Option<usize>,
    parallel: bool,
    allow_infeasible: bool,
    replay: bool,
) -> PyResult<String> {
    let cycle = Cycle::from_arg(cycle, Some(&model.models_dir()))?;
    let opts = OptimumOptions {
        soc_points: soc_points.unwrap_or(dp::DEFAULT_SOC_POINTS),
        controls: controls.unwrap_or(dp::DEFAULT_CONTROLS),
        parallel,
        allow_infeasible,
    };
    let (file, path) = (&model.file, &model.path);
    py.detach(|| {
        errors::guard("optimum", || {
            let load = topology::LoadOptions {
                cycle: Some(cycle.clone()),
                ..topology::LoadOptions::default()
            };
            let built = topology::build(file.clone(), path, &load).map_err(errors::model)?;
            let o = dp::optimum(&built, &cycle, &opts).map_err(errors::study)?;
            let columns = ems::TRAJECTORY_COLUMNS;
            let mut trajectory = serde_json::Map::new();
            for (k, name) in columns.iter().enumerate() {
                let col: Vec<f64> = o.trajectory.iter().map(|s| s.values()[k]).collect();
                trajectory.insert(name.to_string(), json!(col));
            }
            let mut v = json!({
                "topology": o.topology,
                "cycle": o.cycle,
                "fuel_l_per_100km": o.fuel_l_per_100km,
                "fuel_kg": o.fuel_kg,
                "soc_initial": o.soc_initial,
                "soc_final": o.soc_final,
                "soc_points": o.soc_points,
                "controls": o.controls,
                "seconds": o.seconds,
                "distance_km": o.distance_m / 1000.0,
                "infeasible_steps": o.infeasible_steps,
                "shortfall_kwh": o.shortfall_j / 3.6e6,
                "warnings": o.warnings,
                "trajectory": trajectory,
            });
            if replay {
                let summary = replay_summary(file, path, &cycle, &o)?;
                v["replay"] = summary;
            }
            Ok(v.to_string())
        })
    })
}

/// The optimum's schedule played back through the forward model: its summary.
fn replay_summary(
    file: &topology::TopologyFile,
    path: &Path,
    cycle: &evdevs::cycle::DriveCycle,
    o: &dp::Optimum,
) -> PyResult<serde_json::Value> {
    let csv = ems::trajectory_csv(o, cycle.duration_s());
    let tmp = tempfile::Builder::new()
        .prefix("evdevs-optimum-")
        .suffix(".csv")
        .tempfile()
        .map_err(|e| errors::Error::new_err(format!("creating the replay schedule: {e}")))?;
    std::fs::write(tmp.path(), &csv)
        .map_err(|e| errors::Error::new_err(format!("writing the replay schedule: {e}")))?;
    let r = ems::replay(file, path, cycle, tmp.path()).map_err(errors::study)?;
    // The value itself, not its JSON text read back: serde_json's reader (without its
    // float_roundtrip feature) may round the last bit differently.
    serde_json::to_value(&r.summary).map_err(|e| errors::Error::new_err(e.to_string()))
}

/// The unit of a series column (`"s"`, `"m/s"`, `"W"`, …), or None.
#[pyfunction]
pub fn column_unit(name: &str) -> Option<&'static str> {
    evdevs::report::column_unit(name)
}
