//! `evdevs.Model`: a parsed topology, its parameters overridden in place, run on a cycle.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyByteArray;

use std::time::{Duration, Instant};

use evdevs::report::{ReportError, Rescale, Series, SeriesSink};
use evdevs::run::{self, RunOptions, RunTotals, SustainRule};
use evdevs::topology::{self, EventScript, LoadOptions, Override, TopologyFile};

use crate::bytes::f64_bytearray;
use crate::cycle::CycleArg;
use crate::errors;
use crate::value;

/// A topology, parsed: `Model.from_file(path)` or `Model.from_str(ron)`. Relative paths in it
/// (sub-topology files, tables, a cycle name's `cycles/*.csv`) are resolved against the file's
/// directory, as `evdevs run` does.
#[pyclass(module = "evdevs._native", name = "Model")]
#[derive(Clone)]
pub struct Model {
    pub file: TopologyFile,
    pub path: PathBuf,
    /// Accept time steps below 3.6e-5 s (`--allow-slow`).
    allow_slow: bool,
}

impl Model {
    /// The directory a bundled cycle name is first looked up in (`<dir>/cycles/NAME.csv`).
    pub fn models_dir(&self) -> PathBuf {
        evdevs::cycle::models_dir(&self.path)
    }

    /// The label of this model in messages: the file.
    pub fn label(&self) -> String {
        self.path.display().to_string()
    }
}

/// What a run needs from its model and arguments, copied while the GIL is held: the GIL is
/// then released with owned data (another thread may `set` the model meanwhile), and the
/// cycle and the event script are read without it.
pub struct Job {
    pub file: TopologyFile,
    pub path: PathBuf,
    models_dir: PathBuf,
    allow_slow: bool,
    cycle: Option<CycleArg>,
    events: Option<PathBuf>,
}

impl Job {
    /// The load options: the cycle resolved and the event script read (no GIL needed).
    pub fn load_options(&mut self) -> PyResult<LoadOptions> {
        let cycle = match self.cycle.take() {
            Some(c) => Some(c.resolve(Some(&self.models_dir))?),
            None => None,
        };
        let events = match self.events.take() {
            Some(p) => Some(errors::guard("reading the event script", || {
                EventScript::load(&p).map_err(errors::model)
            })?),
            None => None,
        };
        Ok(LoadOptions {
            cycle,
            events,
            allow_slow: self.allow_slow,
            ..LoadOptions::default()
        })
    }
}

impl Model {
    /// The [`Job`] of a run of this model on `cycle` with `events`.
    pub fn job(
        slf: &Bound<'_, Self>,
        cycle: Option<&Bound<'_, PyAny>>,
        events: Option<PathBuf>,
    ) -> PyResult<Job> {
        let cycle = match cycle {
            Some(c) if !c.is_none() => Some(CycleArg::extract(c)?),
            _ => None,
        };
        let m = slf.borrow();
        Ok(Job {
            file: m.file.clone(),
            path: m.path.clone(),
            models_dir: m.models_dir(),
            allow_slow: m.allow_slow,
            cycle,
            events,
        })
    }

    /// Applies the `(path, RON)` overrides to a copy of the file, which replaces the model's
    /// only when every one is accepted.
    fn apply(
        mut slf: PyRefMut<'_, Self>,
        set: Vec<(String, String)>,
    ) -> PyResult<PyRefMut<'_, Self>> {
        let overrides: Vec<Override> = set
            .iter()
            .map(|(k, v)| Override::new(k.trim(), v.trim()))
            .collect();
        let mut file = slf.file.clone();
        let label = slf.label();
        errors::guard("Model.set", || {
            topology::apply_all(&mut file, &overrides).map_err(|(i, e)| {
                let (k, v) = &set[i];
                let v = shorten(v);
                let e = errors::chain(&*e);
                errors::ModelError::new_err(format!("{label}: set {k}={v}: {e}"))
            })
        })?;
        slf.file = file;
        Ok(slf)
    }
}

/// `v`, at most 80 characters of it (a value quoted in a message).
fn shorten(v: &str) -> String {
    match v.char_indices().nth(80) {
        Some((at, _)) => format!("{}…", &v[..at]),
        None => v.to_string(),
    }
}

/// What a run leaves, kept on the Rust side until Python asks for it.
#[pyclass(module = "evdevs._native", name = "RunOutput", frozen)]
pub struct RunOutput {
    totals: RunTotals,
    series: Series,
    /// Every warning of the run ([`RunTotals::warning_messages`]).
    warnings: Vec<String>,
}

#[pymethods]
impl RunOutput {
    /// The summary as `evdevs run --summary` writes it (JSON).
    fn summary_json(&self) -> PyResult<String> {
        errors::guard("Result.summary", || {
            self.totals.summary.to_json_pretty().map_err(errors::model)
        })
    }

    /// The series' column names, in order.
    fn columns(&self) -> Vec<String> {
        self.series.columns.clone()
    }

    /// The series column-major as f64 bytes: column `j` is values `j·n .. (j+1)·n`.
    fn series_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyByteArray>> {
        let (w, n) = (self.series.width(), self.series.len());
        let rows = &self.series.rows;
        f64_bytearray(py, (0..w * n).map(|k| rows[(k % n) * w + k / n]))
    }

    /// Rows of the series.
    fn num_rows(&self) -> usize {
        self.series.len()
    }

    /// The energy ledger: every entry `(name, "source" | "sink", J)`.
    fn ledger(&self) -> Vec<Term> {
        ledger_terms(&self.totals.ledger)
    }

    /// Each component's own booking: `(path, block type, [(name, side, J)…])`, in model order.
    fn components(&self) -> Vec<(String, &'static str, Vec<Term>)> {
        self.totals
            .components
            .iter()
            .map(|c| (c.component.clone(), c.kind, ledger_terms(&c.ledger)))
            .collect()
    }

    /// Every warning of the run: the summary's (`warnings[].message`), then an imbalance let
    /// through by `allow_unbalanced`.
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
}

/// A ledger entry: (name, `"source"` or `"sink"`, J).
type Term = (&'static str, &'static str, f64);

fn ledger_terms(l: &evdevs::powertrain::Ledger) -> Vec<Term> {
    l.terms()
        .iter()
        .map(|&(name, side, j)| {
            let side = match side {
                evdevs::powertrain::ledger::Side::Source => "source",
                evdevs::powertrain::ledger::Side::Sink => "sink",
            };
            (name, side, j)
        })
        .collect()
}

/// The in-memory series of a run that, when `interruptible` (a run in Python's main thread),
/// looks for a pending signal (Ctrl-C) every [`CHECK_ROWS`] rows once [`CHECK_AFTER`] has
/// passed since the last look, and stops the run there.
struct Interruptible {
    series: Series,
    interruptible: bool,
    rows: u32,
    last: Instant,
    /// The signal's exception (KeyboardInterrupt), once one was found.
    interrupt: Option<PyErr>,
}

/// Rows between two looks at the clock.
const CHECK_ROWS: u32 = 256;

/// Least time between two looks for a signal (each takes the GIL).
const CHECK_AFTER: Duration = Duration::from_millis(100);

impl SeriesSink for Interruptible {
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError> {
        self.series.begin(columns)
    }

    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        self.rows = self.rows.wrapping_add(1);
        if self.interruptible && self.rows % CHECK_ROWS == 0 && self.last.elapsed() >= CHECK_AFTER {
            self.last = Instant::now();
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.interrupt = Some(e);
                return Err(ReportError::Interrupted);
            }
        }
        self.series.push_row(row)
    }

    fn finish(&mut self, rescale: Option<Rescale>) -> Result<(), ReportError> {
        self.series.finish(rescale)
    }

    fn expect_rows(&mut self, rows: usize) {
        self.series.expect_rows(rows);
    }
}

/// Runs `file` once (or charge-sustaining) into an in-memory series.
fn simulate(
    file: TopologyFile,
    path: &Path,
    load: &LoadOptions,
    opts: &RunOptions,
    charge_sustaining: bool,
    interruptible: bool,
) -> PyResult<(RunTotals, Series)> {
    let label = format!("running {}", path.display());
    let mut sink = Interruptible {
        series: Series::default(),
        interruptible,
        rows: 0,
        last: Instant::now(),
        interrupt: None,
    };
    let res = simulate_into(file, path, load, opts, charge_sustaining, &mut sink, &label);
    match sink.interrupt {
        Some(e) => Err(e),
        None => res.map(|totals| (totals, sink.series)),
    }
}

/// [`simulate`] into `sink`.
fn simulate_into(
    file: TopologyFile,
    path: &Path,
    load: &LoadOptions,
    opts: &RunOptions,
    charge_sustaining: bool,
    sink: &mut Interruptible,
    label: &str,
) -> PyResult<RunTotals> {
    let totals = if charge_sustaining {
        run::run_charge_sustaining(
            &file,
            path,
            load,
            opts,
            &SustainRule::default(),
            sink as &mut dyn SeriesSink,
            |_| {},
        )
        .map_err(|e| match e {
            // A model that cannot be built is the same error as for a single run.
            run::SustainError::Build { .. } => errors::ModelError::new_err(errors::chain(&e)),
            e => errors::run(label, e),
        })?
        .totals
    } else {
        let mut model = topology::build(file, path, load).map_err(errors::model)?;
        run::run_with_sink(&mut model, opts, sink, |_| {}).map_err(|e| errors::run(label, e))?
    };
    Ok(totals)
}

#[pymethods]
impl Model {
    /// Reads and parses a topology file (RON).
    #[staticmethod]
    #[pyo3(signature = (path, allow_slow=false))]
    fn from_file(path: PathBuf, allow_slow: bool) -> PyResult<Model> {
        let file = errors::guard("Model.from_file", || {
            topology::parse_file(&path).map_err(errors::model)
        })?;
        Ok(Model {
            file,
            path,
            allow_slow,
        })
    }

    /// Parses topology text (RON); `path` is where it stands for (messages, relative paths;
    /// default `<string>` in the working directory).
    #[staticmethod]
    #[pyo3(signature = (text, path=None, allow_slow=false))]
    fn from_str(text: &str, path: Option<PathBuf>, allow_slow: bool) -> PyResult<Model> {
        let path = path.unwrap_or_else(|| PathBuf::from("<string>"));
        let file = errors::guard("Model.from_str", || {
            topology::parse_str(text, &path).map_err(errors::model)
        })?;
        Ok(Model {
            file,
            path,
            allow_slow,
        })
    }

    /// Overrides a parameter, as `evdevs run --set PATH=VALUE`: `path` is
    /// `component[.sub…].field[.field…]`, `value` a bool, number, None, list, or a str
    /// holding a RON expression. Checked at once (a refused value leaves the model as it
    /// was); returns the model, so that calls chain.
    fn set<'py>(
        slf: PyRefMut<'py, Self>,
        path: &str,
        value: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let set = vec![(path.to_string(), value::to_ron(value)?)];
        Model::apply(slf, set)
    }

    /// Overrides several parameters together, `{path: value, …}`, as repeated `--set`s: all
    /// applied in order, then each block they touched checked once (so that two bounds may
    /// move past each other). A refused value leaves the model as it was.
    fn update<'py>(
        slf: PyRefMut<'py, Self>,
        values: &Bound<'py, pyo3::types::PyDict>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let mut set = Vec::with_capacity(values.len());
        for (k, v) in values.iter() {
            set.push((k.extract::<String>()?, value::to_ron(&v)?));
        }
        Model::apply(slf, set)
    }

    /// A copy, to be changed without changing this one.
    fn copy(&self) -> Model {
        self.clone()
    }

    fn __copy__(&self) -> Model {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Model {
        self.clone()
    }

    /// The topology as RON text (with the overrides applied).
    fn to_ron(&self) -> PyResult<String> {
        errors::guard("Model.to_ron", || {
            topology::write::to_ron(&self.file).map_err(errors::model)
        })
    }

    /// The topology's name (the root of every model path).
    #[getter]
    fn name(&self) -> &str {
        &self.file.name
    }

    /// Whether time steps below 3.6e-5 s are accepted (`allow_slow`).
    #[getter]
    fn allow_slow(&self) -> bool {
        self.allow_slow
    }

    /// The file it was read from (or the `path` given to `from_str`).
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Builds the model and checks it (blocks, wiring) without running it; returns the block
    /// paths and types.
    #[pyo3(signature = (cycle=None, events=None))]
    fn check(
        slf: &Bound<'_, Self>,
        cycle: Option<&Bound<'_, PyAny>>,
        events: Option<PathBuf>,
    ) -> PyResult<Vec<(String, String)>> {
        let mut job = Model::job(slf, cycle, events)?;
        slf.py().detach(|| {
            errors::guard("check", || {
                let mut load = job.load_options()?;
                if load.cycle.is_none() {
                    load.cycle =
                        Some(evdevs::cycle::DriveCycle::bundled("udds").map_err(errors::cycle)?);
                }
                let m = topology::build(job.file, &job.path, &load).map_err(errors::model)?;
                Ok(m.blocks
                    .iter()
                    .map(|b| (b.path.clone(), b.kind.to_string()))
                    .collect())
            })
        })
    }

    /// Native: runs the model (the GIL released); `evdevs.Model.run` wraps it.
    #[pyo3(signature = (cycle=None, events=None, until=None, sample=1.0, charge_sustaining=false, allow_unbalanced=false, strict=false, interruptible=false))]
    #[allow(clippy::too_many_arguments)]
    fn _run(
        slf: &Bound<'_, Self>,
        cycle: Option<&Bound<'_, PyAny>>,
        events: Option<PathBuf>,
        until: Option<f64>,
        sample: f64,
        charge_sustaining: bool,
        allow_unbalanced: bool,
        strict: bool,
        interruptible: bool,
    ) -> PyResult<RunOutput> {
        let mut job = Model::job(slf, cycle, events)?;
        let opts = RunOptions {
            until_s: until,
            sample_s: sample,
            allow_unbalanced,
        };
        let path = job.path.clone();
        let (totals, series) = slf.py().detach(|| {
            errors::guard("run", || {
                let load = job.load_options()?;
                simulate(
                    job.file,
                    &path,
                    &load,
                    &opts,
                    charge_sustaining,
                    interruptible,
                )
            })
        })?;
        let warnings = totals.warning_messages();
        if strict && !warnings.is_empty() {
            return Err(errors::RunError::new_err(format!(
                "{}: strict: the run has {} warning{}: {}",
                path.display(),
                warnings.len(),
                if warnings.len() == 1 { "" } else { "s" },
                warnings.join("; ")
            )));
        }
        Ok(RunOutput {
            totals,
            series,
            warnings,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({:?}, {} components, from {})",
            self.file.name,
            self.file.components.len(),
            self.path.display()
        )
    }
}
