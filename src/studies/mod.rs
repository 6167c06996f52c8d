//! Studies: one topology run many times with different parameters.
//!
//! A [`Study`] file names a topology, drive cycles and parameters with their values; its
//! points are a full-factorial grid or a Latin hypercube ([`sampling`]). A [`Sweep`] runs
//! every point on every cycle on a pool of threads and writes one table row per (point,
//! cycle) ([`table`]) — streamed to disk in the study's order, resumable, shardable across
//! machines and merged back ([`output`], [`mod@merge`]), as CSV or Parquet ([`parquet`]), with a
//! plot of a metric against one or two parameters ([`plot`]). See `docs/STUDIES.md`.

pub mod ems;
pub mod label;
pub mod merge;
pub mod optimize;
pub mod optimum;
pub mod output;
pub mod pareto;
pub mod parquet;
pub mod perf;
pub mod plot;
pub mod sampling;
pub mod study;
pub mod sweep;
pub mod table;

use std::path::PathBuf;

pub use merge::{merge, MergeOutcome};
pub use output::{sweep_to_file, Format, SweepOptions, SweepOutcome};
pub use sampling::{Axis, Points, Sampling};
pub use study::{ParamValue, Parameter, Study, Values};
pub use sweep::{Progress, Shard, Sweep};
pub use table::Row;

use crate::cycle::CycleError;
use crate::report::{NullSink, ReportError, Summary};
use crate::run::RunOptions;
use crate::topology::{LoadOptions, TopologyError, TopologyFile};

/// Why a study cannot be read, run, written or merged. Each message names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A file cannot be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
    /// The study file is not valid RON for a study.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Syntax {
        /// The study file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong.
        message: String,
    },
    /// The study is well-formed but wrong (a duplicated cycle, an empty list, a path the
    /// topology does not have).
    #[error("{}{}: {message}", path.display(), line_col.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Invalid {
        /// The study file.
        path: PathBuf,
        /// Where, when known.
        line_col: Option<(usize, usize)>,
        /// What is wrong.
        message: String,
    },
    /// The topology cannot be read or built.
    #[error(transparent)]
    Topology(Box<TopologyError>),
    /// A cycle of the study cannot be read.
    #[error("{}: cycle \"{name}\": {error}", path.display())]
    Cycle {
        /// The study file.
        path: PathBuf,
        /// The cycle as written.
        name: String,
        /// Why.
        error: Box<CycleError>,
    },
    /// The unmodified topology does not run (needed to know the table's columns).
    #[error("{}: the topology as written does not run: {message}", path.display())]
    Template {
        /// The topology file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A performance test or a label run cannot be run (the topology does not build, a run
    /// fails, the topology lacks what the test needs).
    #[error("{}: {message}", path.display())]
    Test {
        /// The topology file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The thread pool cannot be started.
    #[error("cannot start the worker threads: {0}")]
    Threads(String),
    /// An output cannot be written.
    #[error(transparent)]
    Output(#[from] ReportError),
    /// A table (a partial file being resumed, a part being merged) is not what it should be.
    #[error("{}: {message}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Parts cannot be merged: points missing or duplicated, headers that differ.
    #[error("cannot merge: {0}")]
    Merge(String),
    /// The sweep stopped before its last point; what was done is kept for `--resume`.
    #[error("interrupted after {done} of {total} points; `--resume` continues from {}", partial.display())]
    Interrupted {
        /// Points done.
        done: u64,
        /// Points of the shard.
        total: u64,
        /// The file holding the rows written.
        partial: PathBuf,
    },
    /// A Parquet table cannot be written or read.
    #[error(transparent)]
    Parquet(#[from] parquet::ParquetError),
}

/// A [`StudyError::Test`] of the topology at `path`: `e` as the message.
pub(crate) fn test_error(path: &std::path::Path, e: impl std::fmt::Display) -> StudyError {
    StudyError::Test {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl From<TopologyError> for StudyError {
    fn from(e: TopologyError) -> StudyError {
        StudyError::Topology(Box::new(e))
    }
}

/// A charge-sustaining run of `file` ([`crate::run::run_charge_sustaining`], FASTSim's rule):
/// its summary, or the error as text (a run that does not converge is an error).
fn charge_sustaining_run(
    file: &TopologyFile,
    path: &std::path::Path,
    load: &LoadOptions,
    opts: &RunOptions,
) -> Result<Summary, String> {
    let rule = crate::run::SustainRule::default();
    crate::run::run_charge_sustaining(file, path, load, opts, &rule, &mut NullSink, |_| {})
        .map(|s| s.totals.summary)
        .map_err(|e| e.to_string())
}
