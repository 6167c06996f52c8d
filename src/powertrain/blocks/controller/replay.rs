//! [`Strategy::Replay`](super::Strategy::Replay): an engine power schedule read from a CSV
//! file ([`EngineSchedule`]), played back through [`with_engine`](super::ecms::with_engine).

use std::path::{Path, PathBuf};

use super::decision::{Mode, Requests, Situation};
use super::ecms::with_engine;

/// Time slack \[s\] of a schedule lookup: the block wakes at a change time rounded to the
/// kernel's ticks and must then see the new value.
const LOOKUP_SLACK_S: f64 = 1e-9;

/// A schedule file that cannot be used; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum ScheduleError {
    /// The file cannot be read.
    #[error("{path}: cannot read the engine schedule: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a CSV table with the required columns and finite values.
    #[error("{path}:{line}: {message}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line (1: the header).
        line: u64,
        /// What is wrong.
        message: String,
    },
}

/// Engine shaft powers \[W\] held from each time \[s\] to the next.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineSchedule {
    time_s: Vec<f64>,
    engine_w: Vec<f64>,
}

impl EngineSchedule {
    /// A schedule from increasing times \[s\] and engine powers \[W\] (finite, ≥ 0), `None` if
    /// they are not such (or empty, or of different lengths).
    pub fn new(time_s: Vec<f64>, engine_w: Vec<f64>) -> Option<Self> {
        let ok = !time_s.is_empty()
            && time_s.len() == engine_w.len()
            && time_s.iter().all(|t| t.is_finite())
            && time_s.windows(2).all(|w| w[1] > w[0])
            && engine_w.iter().all(|p| p.is_finite() && *p >= 0.0);
        ok.then_some(EngineSchedule { time_s, engine_w })
    }

    /// Reads the columns `time_s` and `engine_w` of a CSV file with a header.
    pub fn load(path: &Path) -> Result<Self, ScheduleError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScheduleError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |line: u64, message: String| ScheduleError::Invalid {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header = rd.headers().map_err(|e| bad(1, e.to_string()))?.clone();
        let column = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| bad(1, format!("no column `{name}` (need time_s and engine_w)")))
        };
        let (it, ie) = (column("time_s")?, column("engine_w")?);
        let (mut time_s, mut engine_w) = (Vec::new(), Vec::new());
        for rec in rd.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                bad(line, e.to_string())
            })?;
            let line = rec.position().map_or(0, |p| p.line());
            let value = |i: usize, name: &str| -> Result<f64, ScheduleError> {
                let s = rec.get(i).unwrap_or("");
                s.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(line, format!("{name} = `{s}`: not a finite number")))
            };
            let (t, p) = (value(it, "time_s")?, value(ie, "engine_w")?);
            if time_s.last().is_some_and(|&t0| t <= t0) {
                return Err(bad(line, format!("time_s = {t}: times must increase")));
            }
            if p < 0.0 {
                return Err(bad(line, format!("engine_w = {p}: must be ≥ 0")));
            }
            time_s.push(t);
            engine_w.push(p);
        }
        if time_s.is_empty() {
            return Err(bad(1, "no rows".into()));
        }
        Ok(EngineSchedule { time_s, engine_w })
    }

    /// The engine power \[W\] at `t_s` and the next time \[s\] it changes, if any.
    pub fn at(&self, t_s: f64) -> (f64, Option<f64>) {
        let k = self.time_s.partition_point(|&t| t <= t_s + LOOKUP_SLACK_S);
        let p = if k == 0 { 0.0 } else { self.engine_w[k - 1] };
        (p, self.time_s.get(k).copied())
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// Never empty (a schedule has at least one entry); for clippy's `len` rule.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }
}

/// The replayed decision: the scheduled engine power (off without a schedule), waking at its
/// next change.
pub(super) fn replay(s: &Situation<'_>, schedule: Option<&EngineSchedule>) -> Requests {
    let (p, next) = schedule.map_or((0.0, None), |sch| sch.at(s.t));
    let mut r = with_engine(s, p, Mode::Engine);
    r.wake_at_s = next;
    r
}
