//! Running a study: every point on every cycle, on a pool of threads, rows in the study's
//! order ([`Sweep`]).
//!
//! The topology is parsed once; each point applies its overrides to a copy of the parsed file
//! and builds a model per cycle (`topology::build_with_overrides`). Points are handed to the
//! threads in chunks; a chunk's rows are collected in point order and written before the next
//! chunk starts, so the memory is that of one chunk whatever the number of points, and the
//! table is the same whatever the number of threads.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use crate::cycle::DriveCycle;
use crate::report::{NullSink, Summary};
use crate::run::{run_with_sink, RunOptions};
use crate::topology::{self, LoadOptions, OverrideError, TopologyError, TopologyFile};

use super::label::{self, LabelOptions, LABEL_KEYS};
use super::perf::{self, PerfOptions, PERF_KEYS};
use super::study::{Metric, ParamValue, Study};
use super::table::{self, Row};
use super::StudyError;

/// Which points of a study this process runs: those whose index is ≡ `index − 1` (mod
/// `count`), `1 ≤ index ≤ count` (`--shard I/N`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based shard number.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

impl Shard {
    /// All the points.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N`.
    pub fn parse(s: &str) -> Result<Shard, String> {
        let bad = || format!("--shard {s:?}: expected I/N with 1 <= I <= N, e.g. --shard 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || count == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    /// The `k`-th point of this shard in a study of `n` points, if any.
    pub fn point(&self, k: u64, n: u64) -> Option<u64> {
        let p = k.checked_mul(self.count)?.checked_add(self.index - 1)?;
        (p < n).then_some(p)
    }

    /// Number of this shard's points in a study of `n` points.
    pub fn len(&self, n: u64) -> u64 {
        if n < self.index {
            0
        } else {
            (n - self.index) / self.count + 1
        }
    }

    /// Whether the shard has no point in a study of `n` points.
    pub fn is_empty(&self, n: u64) -> bool {
        self.len(n) == 0
    }
}

/// How far a sweep has got (for a progress display).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Points done (by this process, including those found done on `--resume`).
    pub done: u64,
    /// Points of the shard.
    pub total: u64,
}

/// A study made ready to run: the topology parsed, the cycles read, the table's columns known.
pub struct Sweep {
    /// The study.
    pub study: Study,
    base: TopologyFile,
    /// One set of load options per cycle, in the study's order.
    loads: Vec<LoadOptions>,
    /// The parameter columns (the parameters' paths).
    pub parameters: Vec<String>,
    /// The metric columns (the summary's numeric keys, flattened, then `perf.…`, `label.…`).
    pub metrics: Vec<String>,
    /// How many of [`Sweep::metrics`] come from the summary (the first ones).
    summary_columns: usize,
    /// The topology file and every file it includes.
    files: Vec<PathBuf>,
}

impl Sweep {
    /// Reads the topology and the cycles of `study`, checks that every parameter path names a
    /// parameter of the topology, and finds the metric columns (from a zero-length run of
    /// the unmodified topology).
    pub fn prepare(study: Study) -> Result<Sweep, StudyError> {
        let base = topology::parse_file(&study.topology)?;
        let mut loads = Vec::with_capacity(study.cycles.len());
        for name in &study.cycles {
            let cycle = DriveCycle::resolve(&cycle_arg(&study, name), Some(study.dir())).map_err(
                |error| StudyError::Cycle {
                    path: study.path.clone(),
                    name: name.clone(),
                    error: Box::new(error),
                },
            )?;
            loads.push(LoadOptions {
                cycle: Some(cycle),
                ..LoadOptions::default()
            });
        }
        let parameters = study.parameters.iter().map(|p| p.path.clone()).collect();
        let mut sweep = Sweep {
            study,
            base,
            loads,
            parameters,
            metrics: Vec::new(),
            summary_columns: 0,
            files: Vec::new(),
        };
        sweep.check_paths()?;
        sweep.metrics = sweep.metric_columns()?;
        Ok(sweep)
    }

    /// An unknown component or field in a parameter path is an error of the study (at the
    /// parameter's line), not of a point: tried with point 0's values (a value of the wrong
    /// type is left to the points).
    fn check_paths(&self) -> Result<(), StudyError> {
        if self.study.is_empty() {
            return Ok(());
        }
        let values = self.study.points.point(0);
        for (j, (p, v)) in self.study.parameters.iter().zip(&values).enumerate() {
            let set = [(p.path.as_str(), v.cell())];
            let err = match topology::build_with_overrides(
                &self.base,
                &self.study.topology,
                &self.loads[0],
                &set,
            ) {
                Err(TopologyError::Override { error, .. }) => *error,
                _ => continue,
            };
            if matches!(
                err,
                OverrideError::BadKey { .. }
                    | OverrideError::UnknownComponent { .. }
                    | OverrideError::UnknownField { .. }
            ) {
                return Err(StudyError::Invalid {
                    path: self.study.path.clone(),
                    line_col: self.study.param_line_col.get(j).copied().flatten(),
                    message: format!(
                        "parameter \"{}\" of {}: {err}",
                        p.path,
                        self.study.topology.display()
                    ),
                });
            }
        }
        Ok(())
    }

    /// The summary's numeric keys, from a zero-length run of the topology as written.
    fn metric_columns(&mut self) -> Result<Vec<String>, StudyError> {
        let mut model = topology::build(self.base.clone(), &self.study.topology, &self.loads[0])?;
        self.files = model.files.clone();
        let opts = RunOptions {
            until_s: Some(0.0),
            allow_unbalanced: true,
            ..RunOptions::default()
        };
        let mut totals =
            run_with_sink(&mut model, &opts, &mut NullSink, |_| {}).map_err(|error| {
                StudyError::Template {
                    path: self.study.topology.clone(),
                    message: error.to_string(),
                }
            })?;
        if self.study.charge_sustaining {
            // Its keys where a charge-sustaining summary has them (the values do not matter).
            totals.summary.charge_sustaining = Some(crate::report::ChargeSustaining {
                repetitions: 1,
                converged: true,
                battery_to_fuel: 0.0,
                tolerance: 0.0,
                soc_start: Some(0.0),
            });
        }
        let mut keys = Vec::new();
        for m in &self.study.metrics {
            match m {
                Metric::Summary => {
                    keys.extend(
                        table::numeric_leaves(&totals.summary)
                            .into_iter()
                            .map(|(k, _)| k),
                    );
                    self.summary_columns = keys.len();
                }
                Metric::Perf => keys.extend(PERF_KEYS.iter().map(|k| format!("perf.{k}"))),
                Metric::Label => keys.extend(LABEL_KEYS.iter().map(|k| format!("label.{k}"))),
            }
        }
        Ok(keys)
    }

    /// The table's header.
    pub fn header(&self) -> Vec<String> {
        table::header(&self.parameters, &self.metrics)
    }

    /// The parameter cells of point `i`.
    pub fn param_cells(&self, i: u64) -> Vec<String> {
        self.study
            .points
            .point(i)
            .iter()
            .map(ParamValue::cell)
            .collect()
    }

    /// The topology as parsed (before any point's overrides).
    pub(crate) fn base(&self) -> &TopologyFile {
        &self.base
    }

    /// The load options (the cycle) of the study's cycle `i`.
    pub(crate) fn load(&self, i: usize) -> &LoadOptions {
        &self.loads[i]
    }

    /// The cycle names, in order (one row each per point).
    pub fn cycle_names(&self) -> &[String] {
        &self.study.cycles
    }

    /// Runs point `i` on every cycle: one row per cycle.
    pub fn run_point(&self, i: u64) -> Vec<Row> {
        self.run_values(i, &self.study.points.point(i))
    }

    /// Runs the parameter values `values` (one per parameter, in order) on every cycle: one
    /// row per cycle, numbered `i` (what an optimiser asks for, a point of no sampling).
    pub fn run_values(&self, i: u64, values: &[ParamValue]) -> Vec<Row> {
        let params: Vec<String> = values.iter().map(ParamValue::cell).collect();
        let set: Vec<(&str, &str)> = self
            .parameters
            .iter()
            .map(String::as_str)
            .zip(params.iter().map(String::as_str))
            .collect();
        let mut file = self.base.clone();
        let applied =
            topology::apply_overrides(&mut file, &set).map_err(|error| TopologyError::Override {
                path: self.study.topology.clone(),
                line_col: None,
                error: Box::new(error),
            });
        let (tests, tests_error) = match &applied {
            Ok(()) => self.point_tests(&file),
            Err(e) => (Vec::new(), Some(chain(e))),
        };
        let summary = self.study.metrics.contains(&Metric::Summary);
        self.study
            .cycles
            .iter()
            .zip(&self.loads)
            .map(|(name, load)| {
                let outcome = match &applied {
                    Ok(()) if summary => self.run_one(&file, load).map(Some),
                    Ok(()) => Ok(None),
                    Err(e) => Err(chain(e)),
                };
                let (mut status, summary) = match outcome {
                    Ok(Some(s)) if !s.warnings.is_empty() => {
                        let w: Vec<String> = s.warnings.iter().map(|w| w.message.clone()).collect();
                        (format!("warning: {}", w.join("; ")), Some(s))
                    }
                    Ok(s) => ("ok".to_string(), s),
                    Err(msg) => (msg, None),
                };
                match &tests_error {
                    Some(e) if status == "ok" => status = e.clone(),
                    Some(e) if summary.is_some() => status = format!("{status}; {e}"),
                    _ => {}
                }
                let mut metrics = self.metric_cells(summary.as_ref());
                metrics.extend(self.test_cells(&tests));
                Row {
                    point: i,
                    cycle: name.clone(),
                    params: params.clone(),
                    status: table::one_line(&status),
                    metrics,
                }
            })
            .collect()
    }

    /// One run of `file` with `load`: its summary, or the error as text.
    fn run_one(&self, file: &TopologyFile, load: &LoadOptions) -> Result<Summary, String> {
        let opts = RunOptions::default();
        if self.study.charge_sustaining {
            return super::charge_sustaining_run(file, &self.study.topology, load, &opts);
        }
        let mut model =
            topology::build(file.clone(), &self.study.topology, load).map_err(|e| chain(&e))?;
        run_with_sink(&mut model, &opts, &mut NullSink, |_| {})
            .map(|t| t.summary)
            .map_err(|e| chain(&e))
    }

    /// The perf and label figures of a point's topology, in column order (`perf.…` then
    /// `label.…`, as the study lists them; `None` = null), and the first error as text.
    fn point_tests(&self, file: &TopologyFile) -> (Vec<Option<f64>>, Option<String>) {
        let path = &self.study.topology;
        let mut cells = Vec::new();
        let mut error = None;
        // The 0–60 mph figure of the perf tests, so that the label need not measure it again.
        let mut net_accel = None;
        for m in &self.study.metrics {
            match m {
                Metric::Summary => {}
                Metric::Perf => match perf::perf(file, path, &PerfOptions::default()) {
                    Ok(p) => {
                        cells.extend(PERF_KEYS.iter().map(|k| p.get(k)));
                        net_accel = p.figures.iter().find(|f| f.key == "t_0_60_mph_s").cloned();
                    }
                    Err(e) => {
                        cells.extend(PERF_KEYS.iter().map(|_| None));
                        error.get_or_insert(format!("perf: {}", chain(&e)));
                    }
                },
                Metric::Label => match label::label(
                    file,
                    path,
                    &LabelOptions {
                        net_accel: net_accel.clone(),
                        ..LabelOptions::default()
                    },
                ) {
                    Ok(l) => cells.extend(LABEL_KEYS.iter().map(|k| l.get(k))),
                    Err(e) => {
                        cells.extend(LABEL_KEYS.iter().map(|_| None));
                        error.get_or_insert(format!("label: {}", chain(&e)));
                    }
                },
            }
        }
        (cells, error)
    }

    /// The cells of a point's perf and label figures (empty where null).
    fn test_cells(&self, tests: &[Option<f64>]) -> Vec<String> {
        let n = self.metrics.len() - self.summary_columns;
        (0..n)
            .map(|i| {
                tests
                    .get(i)
                    .copied()
                    .flatten()
                    .map(table::number)
                    .unwrap_or_default()
            })
            .collect()
    }

    /// The metric cells of a summary (all empty without one), the summary's columns only.
    fn metric_cells(&self, summary: Option<&Summary>) -> Vec<String> {
        let n = self.summary_columns;
        let Some(s) = summary else {
            return vec![String::new(); n];
        };
        let leaves = table::numeric_leaves(s);
        let cell = |v: Option<f64>| v.map(table::number).unwrap_or_default();
        let columns = &self.metrics[..n];
        if leaves.len() == n && leaves.iter().zip(columns).all(|((k, _), m)| k == m) {
            return leaves.into_iter().map(|(_, v)| cell(v)).collect();
        }
        columns
            .iter()
            .map(|m| cell(leaves.iter().find(|(k, _)| k == m).and_then(|(_, v)| *v)))
            .collect()
    }

    /// Runs the points `from..` of `shard` (`from` counted within the shard) on `jobs`
    /// threads, handing each chunk's rows, in order, to `write`. Stops between points when
    /// `cancel` says so (the rows of the points finished in order are still written) and
    /// returns the number of the shard's points done.
    pub fn run_points(
        &self,
        shard: Shard,
        from: u64,
        jobs: usize,
        write: &mut dyn FnMut(&[Row]) -> Result<(), StudyError>,
        progress: &(dyn Fn(Progress) + Sync),
        cancel: &(dyn Fn() -> bool + Sync),
    ) -> Result<u64, StudyError> {
        let n = self.study.len();
        let total = shard.len(n);
        let done = AtomicU64::new(from);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.max(1))
            .build()
            .map_err(|e| StudyError::Threads(e.to_string()))?;
        let chunk = (64 * jobs.max(1) as u64).max(256);
        let mut k = from;
        while k < total {
            let end = (k + chunk).min(total);
            let run = |kk: u64| -> Option<Vec<Row>> {
                if cancel() {
                    return None;
                }
                let p = shard.point(kk, n)?;
                let rows = self.run_point(p);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress(Progress { done: d, total });
                Some(rows)
            };
            let results: Vec<Option<Vec<Row>>> = if jobs <= 1 {
                (k..end).map(run).collect()
            } else {
                pool.install(|| (k..end).into_par_iter().map(run).collect())
            };
            // The points finished in order; a cancelled one ends the sweep there.
            let mut rows = Vec::new();
            let mut finished = 0;
            for r in results {
                match r {
                    Some(r) => {
                        rows.extend(r);
                        finished += 1;
                    }
                    None => break,
                }
            }
            write(&rows)?;
            k += finished;
            if k < end {
                return Ok(k);
            }
        }
        Ok(k)
    }

    /// The study file, the topology and every file it names, the cycle files: what an output
    /// must not overwrite.
    pub fn inputs(&self) -> Vec<PathBuf> {
        let mut v = vec![self.study.path.clone(), self.study.topology.clone()];
        v.extend(self.files.iter().skip(1).cloned());
        for name in &self.study.cycles {
            if let Some(p) =
                DriveCycle::resolve_path(&cycle_arg(&self.study, name), Some(self.study.dir()))
            {
                v.push(p);
            }
        }
        v
    }
}

/// A cycle of the study as `DriveCycle::resolve` takes it: a relative path is relative to the
/// study file, a name is looked up in `<study dir>/cycles/` and among the bundled cycles.
fn cycle_arg(study: &Study, name: &str) -> String {
    if crate::cycle::is_path_like(name) && Path::new(name).is_relative() {
        study.dir().join(name).to_string_lossy().into_owned()
    } else {
        name.to_string()
    }
}

/// An error and its sources, `outer: inner`, each message once.
fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let m = s.to_string();
        if !text.contains(&m) {
            text.push_str(": ");
            text.push_str(&m);
        }
        source = s.source();
    }
    text
}
