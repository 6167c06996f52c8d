//! Run outputs: the CSV time [`Series`], the JSON/human [`Summary`], the SVG plot
//! ([`PlotSpec`], [`render_svg`]) and the atomic file writer they share ([`write_atomic`]).
//!
//! Every file is written through an [`OutputBatch`] ([`write_atomic`] is a batch of one): the
//! content goes to a temporary file in the directory of the file the destination resolves to
//! (a symlink's target), which is renamed over it only once every output of the batch is
//! complete, so a failed run leaves no output at all; devices and FIFOs are written in place
//! ([`OutputTarget`]). [`check_distinct`] refuses an output that is an input of the run or
//! another of its outputs. The series can be streamed while the run goes on
//! ([`SeriesSink`], [`CsvSink`]) instead of being kept in memory.
//!
//! All errors are [`ReportError`]s and name the file concerned.

pub mod output;
pub mod plot;
pub mod series;
pub mod summary;

use std::io;
use std::path::{Path, PathBuf};

pub use output::{
    check_distinct, check_writable, copy_spool, write_atomic, write_string_atomic, OutputBatch,
    OutputTarget, WriteMode,
};
pub use plot::{render_svg, render_svg_string, PlotSpec};
pub use series::{column_unit, CsvSink, NullSink, Rescale, Series, SeriesSink};
pub use summary::{ChargeSustaining, PackSummary, Summary, SummaryInputs, Warning};

/// An error and its causes as one line, `outer: inner: …`, each message once (a library error
/// often quotes its source in its own message already): what the CLI prints after `error: `
/// and the Python package raises. `causes` is the error first, then its sources.
pub fn error_chain<'a>(
    causes: impl IntoIterator<Item = &'a (dyn std::error::Error + 'static)>,
) -> String {
    let mut text = String::new();
    for cause in causes {
        let msg = cause.to_string();
        if !text.contains(&msg) {
            if !text.is_empty() {
                text.push_str(": ");
            }
            text.push_str(&msg);
        }
    }
    text
}

/// An error of the report layer. Every variant concerning a file names it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// An I/O error while creating, writing or renaming a file.
    #[error("cannot write {}: {err}", path.display())]
    Io {
        /// The destination file.
        path: PathBuf,
        /// The underlying error.
        err: io::Error,
    },
    /// The destination's directory does not exist (or is not a directory).
    #[error("cannot write {}: directory {} does not exist", path.display(), dir.display())]
    MissingDir {
        /// The destination file.
        path: PathBuf,
        /// Its parent directory.
        dir: PathBuf,
    },
    /// The destination is an existing directory.
    #[error("cannot write {}: it is a directory", path.display())]
    IsDir {
        /// The destination.
        path: PathBuf,
    },
    /// An output path that is one of the run's input files (`other` is the input).
    #[error(
        "{} {} is {} {} ({}): refusing to overwrite an input",
        .0.option,
        .0.output.display(),
        .0.other,
        .0.other_path.display(),
        .0.resolved.display()
    )]
    OutputIsInput(Box<Conflict>),
    /// Two outputs of one run that are the same file (`other` is the first of the two).
    #[error(
        "{} {} and {} {} are the same file ({}): give each output its own path",
        .0.other,
        .0.other_path.display(),
        .0.option,
        .0.output.display(),
        .0.resolved.display()
    )]
    OutputsAlias(Box<Conflict>),
    /// The run was interrupted (a signal): nothing was written.
    #[error("interrupted")]
    Interrupted,
    /// A series row of the wrong width.
    #[error("series row has {got} values but the series has {expected} columns")]
    RowLength {
        /// Number of columns of the series.
        expected: usize,
        /// Number of values in the row.
        got: usize,
    },
    /// A series CSV that cannot be read back.
    #[error("cannot read series CSV: {0}")]
    Csv(String),
    /// The summary could not be serialized.
    #[error("cannot serialize summary: {0}")]
    Json(serde_json::Error),
    /// The plot could not be rendered.
    #[error("cannot render plot{}: {msg}", fmt_opt_path(path))]
    Plot {
        /// The destination, when rendering to a file.
        path: Option<PathBuf>,
        /// What went wrong.
        msg: String,
    },
}

/// An output that resolves to the same file as an input or as another output
/// ([`ReportError::OutputIsInput`], [`ReportError::OutputsAlias`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Conflict {
    /// The option naming the output (`--out`).
    pub option: &'static str,
    /// The output path as given.
    pub output: PathBuf,
    /// What the other file is: an input (`the topology file`) or an option (`--summary`).
    pub other: &'static str,
    /// The other path as given.
    pub other_path: PathBuf,
    /// The file both resolve to.
    pub resolved: PathBuf,
}

impl ReportError {
    pub(crate) fn io(path: &Path, err: io::Error) -> Self {
        ReportError::Io {
            path: path.to_path_buf(),
            err,
        }
    }
}

fn fmt_opt_path(p: &Option<PathBuf>) -> String {
    match p {
        Some(p) => format!(" {}", p.display()),
        None => String::new(),
    }
}

/// Quoted in the message, so not also a `source()`: each message once.
impl From<serde_json::Error> for ReportError {
    fn from(e: serde_json::Error) -> Self {
        ReportError::Json(e)
    }
}
