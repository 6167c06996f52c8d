//! The study file: which topology, which cycles, which parameters take which values, and how
//! the points are drawn ([`Study::load`]).
//!
//! ```ron
//! (
//!     topology: "../bev_bolt.ron",          // relative to the study file
//!     cycles: ["udds", "hwfet", "cycles/us06.csv"],
//!     charge_sustaining: false,
//!     parameters: [
//!         (path: "wheels.road_load.mass_kg", values: Linspace(start: 1400.0, end: 2000.0, count: 7)),
//!         (path: "wheels.road_load.drag_coef", values: List([0.25, 0.30])),
//!     ],
//!     sampling: Grid,                       // or LatinHypercube(points: 500, seed: 7)
//! )
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::sampling::{Points, Sampling};
use super::StudyError;

/// Most points a study may have (a grid's product of value counts, or a Latin hypercube's
/// `points`): 10⁹, some 20 core-days of Bolt UDDS runs.
pub const MAX_POINTS: u64 = 1_000_000_000;

/// One value of a parameter: a number, or a RON expression for a value that is not one
/// (`EnergyWh(60000.0)`, `Some(0.3)`, `true`).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// A number (what a numeric field is set to).
    Number(f64),
    /// A RON expression, as written.
    Ron(String),
}

impl ParamValue {
    /// The value as a table cell: a number as [`super::table::number`] writes it, a RON
    /// expression as written.
    pub fn cell(&self) -> String {
        match self {
            ParamValue::Number(x) => super::table::number(*x),
            ParamValue::Ron(s) => s.clone(),
        }
    }
}

/// The values a parameter takes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Values {
    /// `count` evenly spaced numbers from `start` to `end`, both included (`count: 1` is
    /// `start`).
    Linspace {
        /// First value.
        start: f64,
        /// Last value.
        end: f64,
        /// How many.
        count: u64,
    },
    /// These values, in this order: numbers, booleans, or RON expressions written as strings
    /// (`List(["EnergyWh(60000.0)", "EnergyWh(75000.0)"])`).
    List(Vec<ListItem>),
    /// Any number in `[min, max]` (Latin-hypercube sampling).
    Range {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

/// One element of a `List`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ListItem {
    /// A number.
    Number(f64),
    /// `true` or `false`.
    Bool(bool),
    /// A RON expression.
    Ron(String),
}

impl ListItem {
    fn value(&self) -> ParamValue {
        match self {
            ListItem::Number(x) => ParamValue::Number(*x),
            ListItem::Bool(b) => ParamValue::Ron(b.to_string()),
            ListItem::Ron(s) => ParamValue::Ron(s.trim().to_string()),
        }
    }
}

/// Value `i` of `count` evenly spaced numbers from `start` to `end` (both ends exact).
pub fn linspace(start: f64, end: f64, count: u64, i: u64) -> f64 {
    if count == 1 || i == 0 {
        start
    } else if i + 1 == count {
        end
    } else {
        start + (end - start) * i as f64 / (count - 1) as f64
    }
}

/// A parameter of the study: an override path and its values.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    /// `component[.sub…].field[.field…]`, as `evdevs run --set` takes it.
    pub path: String,
    /// What it takes.
    pub values: Values,
}

impl Parameter {
    /// The discrete values of a `Linspace` or a `List` (`None` for a `Range`).
    pub fn discrete(&self) -> Option<Vec<ParamValue>> {
        match &self.values {
            Values::Linspace { start, end, count } => Some(
                (0..*count)
                    .map(|i| ParamValue::Number(linspace(*start, *end, *count, i)))
                    .collect(),
            ),
            Values::List(items) => Some(items.iter().map(ListItem::value).collect()),
            Values::Range { .. } => None,
        }
    }

    /// Whether every value is a number (the column is numeric).
    pub fn numeric(&self) -> bool {
        match &self.values {
            Values::List(items) => items.iter().all(|i| matches!(i, ListItem::Number(_))),
            _ => true,
        }
    }
}

/// The study file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Study")]
struct StudyFile {
    topology: String,
    cycles: Vec<String>,
    #[serde(default)]
    charge_sustaining: bool,
    #[serde(default)]
    parameters: Vec<Parameter>,
    #[serde(default)]
    sampling: Sampling,
    #[serde(default = "default_metrics")]
    metrics: Vec<Metric>,
}

/// What each row of a sweep reports (`metrics: [Summary, Perf, Label]`, default `[Summary]`);
/// the columns come in this order whatever the order in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Deserialize)]
pub enum Metric {
    /// The run's summary on the row's cycle (its numeric keys, flattened).
    Summary,
    /// The performance tests of the point (`perf.<key>`, the same on every cycle's row).
    Perf,
    /// The EPA label of the point (`label.<key>`, the same on every cycle's row).
    Label,
}

fn default_metrics() -> Vec<Metric> {
    vec![Metric::Summary]
}

/// A study, read and checked: paths resolved against the study file's directory.
#[derive(Clone, Debug)]
pub struct Study {
    /// The study file.
    pub path: PathBuf,
    /// The topology file, resolved.
    pub topology: PathBuf,
    /// The cycles as written (bundled names, or paths relative to the study file).
    pub cycles: Vec<String>,
    /// Whether each run repeats the cycle until it is charge-sustaining (hybrids).
    pub charge_sustaining: bool,
    /// The parameters, in order (the table's parameter columns).
    pub parameters: Vec<Parameter>,
    /// How the points are drawn.
    pub sampling: Sampling,
    /// What each row reports, in column order, each once.
    pub metrics: Vec<Metric>,
    /// The points.
    pub points: Points,
    /// Line and column of each parameter's `path` in the study file, when found.
    pub(crate) param_line_col: Vec<Option<(usize, usize)>>,
}

impl Study {
    /// Reads and checks the study file at `path`.
    pub fn load(path: &Path) -> Result<Study, StudyError> {
        Study::parse(&read_study_text(path)?, path)
    }

    /// Reads and checks study text; `path` is where it came from (errors, relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<Study, StudyError> {
        let file: StudyFile =
            ron::Options::default()
                .from_str(text)
                .map_err(|e| StudyError::Syntax {
                    path: path.to_path_buf(),
                    line: e.span.start.line,
                    col: e.span.start.col,
                    message: e.code.to_string(),
                })?;
        Study::check(file, text, path)
    }

    /// Reads and checks a study written as JSON, the same fields as the RON file in serde's
    /// mapping (an enum variant with fields is an object of one key:
    /// `"values": {"Linspace": {"start": 1400, "end": 2000, "count": 7}}`, a unit variant a
    /// string: `"sampling": "Grid"`); `path` is where it came from, its directory what the
    /// relative paths are resolved against (the Python package's `sweep(dict)`). An error
    /// names the key path (`parameters[0].values: unknown variant …`) after the line:column.
    pub fn parse_json(text: &str, path: &Path) -> Result<Study, StudyError> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: StudyFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let mut at = e.path().to_string();
            let e = e.into_inner();
            // serde_json's message without its own " at line L column C", after the key.
            let m = e.to_string();
            let m = m.rsplit_once(" at line ").map_or(m.as_str(), |(m, _)| m);
            if m.starts_with("unknown field") {
                // The path ends in the unknown field, which the message names: its parent.
                at = at
                    .rsplit_once('.')
                    .map_or(".".into(), |(p, _)| p.to_string());
            }
            StudyError::Syntax {
                path: path.to_path_buf(),
                line: e.line(),
                col: e.column(),
                message: if at == "." {
                    m.to_string()
                } else {
                    format!("{at}: {m}")
                },
            }
        })?;
        Study::check(file, text, path)
    }

    /// Checks a study as written (`text`, for the positions of errors).
    fn check(file: StudyFile, text: &str, path: &Path) -> Result<Study, StudyError> {
        let dir = path.parent().unwrap_or(Path::new(""));
        let param_line_col: Vec<_> = file
            .parameters
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let nth = file.parameters[..i]
                    .iter()
                    .filter(|q| q.path == p.path)
                    .count();
                locate(text, &p.path, nth)
            })
            .collect();
        let invalid = |line_col: Option<(usize, usize)>, message: String| StudyError::Invalid {
            path: path.to_path_buf(),
            line_col,
            message,
        };
        if file.cycles.is_empty() {
            return Err(invalid(None, "`cycles` is empty: name at least one".into()));
        }
        for (i, c) in file.cycles.iter().enumerate() {
            if file.cycles[..i].contains(c) {
                return Err(invalid(
                    locate(text, c, 1),
                    format!("cycle \"{c}\" is listed twice"),
                ));
            }
        }
        if file.metrics.is_empty() {
            return Err(invalid(
                text.find("metrics")
                    .map(|at| crate::text::line_col(text.as_bytes(), at)),
                "`metrics` is empty: list Summary, Perf and/or Label".into(),
            ));
        }
        for (i, m) in file.metrics.iter().enumerate() {
            if file.metrics[..i].contains(m) {
                return Err(invalid(
                    text.find("metrics")
                        .map(|at| crate::text::line_col(text.as_bytes(), at)),
                    format!("metric {m:?} is listed twice"),
                ));
            }
        }
        for (i, p) in file.parameters.iter().enumerate() {
            let at = param_line_col[i];
            if file.parameters[..i].iter().any(|q| q.path == p.path) {
                return Err(invalid(
                    at,
                    format!("parameter \"{}\" is listed twice", p.path),
                ));
            }
            check_values(p).map_err(|m| invalid(at, format!("parameter \"{}\": {m}", p.path)))?;
        }
        let points = Points::new(&file.parameters, &file.sampling).map_err(|m| invalid(None, m))?;
        Ok(Study {
            path: path.to_path_buf(),
            topology: dir.join(&file.topology),
            cycles: file.cycles,
            charge_sustaining: file.charge_sustaining,
            metrics: {
                let mut m = file.metrics;
                m.sort();
                m
            },
            parameters: file.parameters,
            sampling: file.sampling,
            points,
            param_line_col,
        })
    }

    /// The directory relative paths are resolved against.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// Number of points.
    pub fn len(&self) -> u64 {
        self.points.len()
    }

    /// Whether the study has no point (never: a study has at least one).
    pub fn is_empty(&self) -> bool {
        self.points.len() == 0
    }
}

/// The text of a study file: an unreadable file or invalid UTF-8 is an error naming it (and
/// the line and column of the first invalid byte).
pub(crate) fn read_study_text(path: &Path) -> Result<String, StudyError> {
    let bytes = crate::text::read_input(path).map_err(|error| StudyError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    crate::text::utf8(&bytes)
        .map(str::to_string)
        .map_err(|(offset, line, col)| StudyError::Syntax {
            path: path.to_path_buf(),
            line,
            col,
            message: format!("invalid UTF-8 (byte offset {offset})"),
        })
}

/// Checks one parameter's values.
fn check_values(p: &Parameter) -> Result<(), String> {
    match &p.values {
        Values::Linspace { start, end, count } => {
            if !(start.is_finite() && end.is_finite()) {
                return Err(format!(
                    "Linspace start and end must be finite, got {start} and {end}"
                ));
            }
            if *count == 0 {
                return Err("Linspace count must be at least 1".into());
            }
            if !(end - start).is_finite() {
                // Regression: ±1e308 ends gave an infinite step, so inner values of ±inf.
                return Err(format!(
                    "Linspace from {start:e} to {end:e} spans more than the largest number"
                ));
            }
        }
        Values::List(items) => {
            if items.is_empty() {
                return Err("List is empty".into());
            }
            if let Some(x) = items.iter().find_map(|i| match i {
                ListItem::Number(x) if !x.is_finite() => Some(*x),
                _ => None,
            }) {
                return Err(format!("List holds {x}, not a finite number"));
            }
            if items
                .iter()
                .any(|i| matches!(i, ListItem::Ron(s) if s.trim().is_empty()))
            {
                return Err("List holds an empty RON expression".into());
            }
        }
        Values::Range { min, max } => {
            if !(min.is_finite() && max.is_finite() && min <= max) {
                return Err(format!(
                    "Range needs finite bounds with min <= max, got min {min}, max {max}"
                ));
            }
        }
    }
    Ok(())
}

/// Line and column of the `nth` (0-based) string literal `"needle"` in `text`.
pub(crate) fn locate(text: &str, needle: &str, nth: usize) -> Option<(usize, usize)> {
    let quoted = format!("\"{needle}\"");
    text.match_indices(&quoted)
        .nth(nth)
        .map(|(at, _)| crate::text::line_col(text.as_bytes(), at))
}
