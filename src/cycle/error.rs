//! The error type of drive-cycle loading.

/// Why a drive cycle could not be loaded. Every variant names its source (`file`: the path,
/// `<bundled udds>` for an embedded cycle, or the name given to
/// [`DriveCycle::from_csv_str`](super::DriveCycle::from_csv_str) /
/// [`from_points`](super::DriveCycle::from_points)) and, where it applies, the 1-based `line`
/// (for `from_points`, the 1-based point index). Messages read `file:line: …`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CycleError {
    /// The file could not be read (missing, unreadable).
    #[error("{file}: cannot read drive cycle: {error}")]
    Io {
        /// The path.
        file: String,
        /// The I/O error (quoted in the message, so not also a `source()`: each message once).
        error: std::io::Error,
    },
    /// Malformed CSV (e.g. invalid UTF-8, unbalanced quotes).
    #[error("{file}:{line}: {message}")]
    Csv {
        /// The source.
        file: String,
        /// Line of the record.
        line: usize,
        /// The CSV reader's message.
        message: String,
    },
    /// The header is missing or not `time_s,speed_mps` / `time_s,speed_mps,grade`.
    #[error("{file}:{line}: expected the header `time_s,speed_mps` or `time_s,speed_mps,grade`, found `{found}`")]
    Header {
        /// The source.
        file: String,
        /// Line of the header.
        line: usize,
        /// The header found (comma-joined; empty for an empty file).
        found: String,
    },
    /// A row has the wrong number of cells.
    #[error("{file}:{line}: expected {expected} columns, found {found}")]
    ColumnCount {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Columns in the header.
        expected: usize,
        /// Cells in the row.
        found: usize,
    },
    /// A cell is not a number.
    #[error("{file}:{line}: {column} `{value}` is not a number")]
    NotNumeric {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Column name.
        column: &'static str,
        /// The cell text.
        value: String,
    },
    /// A cell is NaN or infinite.
    #[error("{file}:{line}: {column} is {value}, expected a finite number")]
    NotFinite {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Column name.
        column: &'static str,
        /// The value.
        value: f64,
    },
    /// A target speed is negative.
    #[error("{file}:{line}: speed_mps {value} is negative")]
    NegativeSpeed {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// The speed [m/s].
        value: f64,
    },
    /// The first time is not 0 s.
    #[error("{file}:{line}: a drive cycle must start at time_s = 0, found {time}")]
    StartNotZero {
        /// The source.
        file: String,
        /// Line of the first row.
        line: usize,
        /// The first time \[s\].
        time: f64,
    },
    /// A time is not greater than the one before it.
    #[error("{file}:{line}: time_s {time} does not increase (previous row: {previous})")]
    TimeNotIncreasing {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// Its time \[s\].
        time: f64,
        /// The previous time \[s\].
        previous: f64,
    },
    /// |grade| exceeds [`MAX_GRADE`](super::MAX_GRADE).
    #[error("{file}:{line}: grade {value} is beyond ±{max} (grade is rise/run, not percent)")]
    GradeTooLarge {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// The grade [-].
        value: f64,
        /// The limit [-].
        max: f64,
    },
    /// A speed exceeds [`MAX_SPEED_MPS`](super::MAX_SPEED_MPS).
    #[error("{file}:{line}: speed_mps {value:e} is beyond the ceiling of {max} m/s (540 km/h)")]
    SpeedTooHigh {
        /// The source.
        file: String,
        /// Line of the row.
        line: usize,
        /// The speed [m/s].
        value: f64,
        /// The ceiling [m/s].
        max: f64,
    },
    /// The file is not valid UTF-8; `line` and `column` (1-based, column in characters) are
    /// those of the first invalid byte, `offset` its 0-based byte offset.
    #[error("{file}:{line}:{column}: invalid UTF-8 (byte offset {offset})")]
    InvalidUtf8 {
        /// The source.
        file: String,
        /// Line of the first invalid byte.
        line: usize,
        /// Column of the first invalid byte.
        column: usize,
        /// Its byte offset.
        offset: usize,
    },
    /// Fewer than two points.
    #[error("{file}: a drive cycle needs at least 2 points, found {count}")]
    TooFewPoints {
        /// The source.
        file: String,
        /// Points found.
        count: usize,
    },
    /// [`DriveCycle::from_arrays`](super::DriveCycle::from_arrays): columns of different
    /// lengths.
    #[error(
        "{file}: the columns differ in length: time_s has {time_s} points, speed_mps {speed_mps}{}",
        .grade.map(|g| format!(", grade {g}")).unwrap_or_default()
    )]
    Lengths {
        /// The cycle's name.
        file: String,
        /// Points of `time_s`.
        time_s: usize,
        /// Points of `speed_mps`.
        speed_mps: usize,
        /// Points of `grade`, if given.
        grade: Option<usize>,
    },
    /// A name that is neither bundled nor in `models/cycles`, nor a path.
    #[error(
        "unknown drive cycle \"{name}\"{}; available: {} (or give a path containing '/' or ending in .csv)",
        .suggestion.as_ref().map(|s| format!(" (did you mean \"{s}\"?)")).unwrap_or_default(),
        .available.join(", ")
    )]
    UnknownCycle {
        /// The name asked for.
        name: String,
        /// The nearest available name, if close.
        suggestion: Option<String>,
        /// Bundled names plus cycles found in `models/cycles`, sorted.
        available: Vec<String>,
    },
}
