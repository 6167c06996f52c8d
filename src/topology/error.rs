//! Errors of loading a topology or an event script. Each names the file and, where the problem
//! is in the text, its line and column; cross-reference problems name the component path.
//! An error quotes the error it wraps in its message and does not also return it from
//! `source()`, so that a report walking the chain shows each message once.

use std::path::PathBuf;

use crate::devs::BuildError;

/// Why a topology (or an event script) could not be loaded or built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TopologyError {
    /// The file could not be read.
    #[error("{}: cannot read: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error (quoted in the message, so not also a `source()`: each message once).
        error: std::io::Error,
    },
    /// The RON text is malformed, or a field is unknown, missing or of the wrong type.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// What is wrong, with a did-you-mean where one applies.
        message: String,
    },
    /// A component's parameters are out of range.
    #[error("{}: component \"{component}\": {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Component path (`top.sub.battery`).
        component: String,
        /// What is wrong, naming the field.
        message: String,
    },
    /// The model tree failed validation (unknown port, wrong direction, kind mismatch, …).
    #[error("{}: {error}", path.display())]
    Build {
        /// The top-level file.
        path: PathBuf,
        /// The kernel's error, naming the model path and coupling (quoted in the message, so
        /// not also a `source()`).
        error: Box<BuildError>,
    },
    /// A coupling is not of the form `component.port` or `port`.
    #[error("{}: couplings[{index}]: {message}", path.display())]
    Coupling {
        /// The file.
        path: PathBuf,
        /// Index in the `couplings` list.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A required input port has no coupling.
    #[error("{}: component \"{component}\": required input port \"{port}\" is not connected", path.display())]
    Unconnected {
        /// The file.
        path: PathBuf,
        /// Component path.
        component: String,
        /// The port.
        port: String,
    },
    /// A topology's own port declares a kind that is not a signal kind.
    #[error("{}: port \"{port}\": kind \"{kind}\" is not a signal kind{}; the kinds are {kinds}", path.display(), suggestion.as_ref().map(|s| format!(" (did you mean \"{s}\"?)")).unwrap_or_default())]
    PortKind {
        /// The file.
        path: PathBuf,
        /// The port.
        port: String,
        /// Its kind as written.
        kind: String,
        /// The nearest known kind.
        suggestion: Option<String>,
        /// The known kinds, comma-separated.
        kinds: String,
    },
    /// Sub-topology files nest deeper than [`MAX_INCLUDE_DEPTH`](super::MAX_INCLUDE_DEPTH).
    #[error("sub-topology files nest deeper than {max} levels: {}", chain.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" -> "))]
    IncludeTooDeep {
        /// The limit.
        max: usize,
        /// The chain of files, outermost first.
        chain: Vec<PathBuf>,
    },
    /// A parameter makes the run absurdly slow (more than 10⁸ steps or samples per simulated
    /// hour); [`LoadOptions::allow_slow`](super::LoadOptions::allow_slow) (`--allow-slow`)
    /// accepts it.
    #[error("{}: component \"{component}\": {field} = {value:e} s means more than 1e8 steps per simulated hour (minimum {min:e} s); pass --allow-slow to run it anyway", path.display())]
    TooSlow {
        /// The file.
        path: PathBuf,
        /// Component path.
        component: String,
        /// The field (`h_max_s`, `sample_period_s`).
        field: &'static str,
        /// Its value \[s\].
        value: f64,
        /// The smallest value accepted without `allow_slow` \[s\].
        min: f64,
    },
    /// Sub-topology files include each other.
    #[error("sub-topologies include each other: {}", chain.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" -> "))]
    IncludeLoop {
        /// The chain of files.
        chain: Vec<PathBuf>,
    },
    /// An event of a script cannot be delivered (or is malformed).
    #[error("{}{}: events[{index}] (target \"{target}\"): {message}", path.display(), line_col.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Event {
        /// The event script.
        path: PathBuf,
        /// Line and column of the event in the script, when known.
        line_col: Option<(usize, usize)>,
        /// The event's index in the script.
        index: usize,
        /// Its target as written.
        target: String,
        /// What is wrong, with a did-you-mean where one applies.
        message: String,
    },
    /// A parameter override (`set:`) cannot be applied.
    #[error("{}{}: {error}", path.display(), line_col.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Override {
        /// The file the override is written in (or the file it was applied to).
        path: PathBuf,
        /// Line and column of the key, when known.
        line_col: Option<(usize, usize)>,
        /// What is wrong (quoted here, not returned as the source: each message once).
        error: Box<super::overrides::OverrideError>,
    },
    /// Something the topology needs is missing (a drive cycle for a Driver, say).
    #[error("{}: {message}", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
}

/// Turn a RON error into [`TopologyError::Syntax`], adding a did-you-mean to unknown
/// variants and fields.
pub(crate) fn syntax(path: &std::path::Path, e: ron::error::SpannedError) -> TopologyError {
    use ron::error::Error as E;
    let hint = match &e.code {
        E::NoSuchEnumVariant {
            expected, found, ..
        }
        | E::NoSuchStructField {
            expected, found, ..
        } => crate::devs::did_you_mean(found, expected.iter().copied())
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default(),
        _ => String::new(),
    };
    TopologyError::Syntax {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        message: format!("{}{hint}", e.code),
    }
}
