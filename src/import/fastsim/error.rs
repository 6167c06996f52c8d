//! Why a FASTSim vehicle file could not be imported.

use std::path::PathBuf;

/// An import failure. Every variant names the file; those about a place in it give its
/// 1-based line and column (0 when the place is not known).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// The file could not be read.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// Not YAML, or not a FASTSim 3.1 vehicle: a syntax error, an unknown or missing field, a
    /// value of the wrong type.
    #[error("{}:{line}:{col}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// Line.
        line: usize,
        /// Column.
        col: usize,
        /// What the YAML reader says.
        message: String,
    },
    /// A FASTSim feature evdevs cannot express (a PHEV, a start-stop controller, …): refused
    /// rather than approximated.
    #[error("{}:{line}:{col}: {field}: {what} is not supported by the importer; {hint}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// Line.
        line: usize,
        /// Column.
        col: usize,
        /// The FASTSim field, e.g. `pt_type.Conv.pt_cntrl`.
        field: String,
        /// What it holds.
        what: String,
        /// What to do instead.
        hint: String,
    },
    /// A value FASTSim would also refuse or that has no meaning (not finite, negative mass, an
    /// efficiency above 1, a grid that is not increasing, …).
    #[error("{}:{line}:{col}: {field} = {value}: {requirement}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Line.
        line: usize,
        /// Column.
        col: usize,
        /// The FASTSim field.
        field: String,
        /// The value, as written.
        value: String,
        /// What it must be.
        requirement: String,
    },
    /// The topology the importer wrote was refused by the loader: a value that passes the
    /// import checks but not a block's. `field` is the FASTSim field the refused value came
    /// from and the block parameter it became, where known.
    #[error("{}: {field}: {message}", path.display())]
    Rejected {
        /// The FASTSim file.
        path: PathBuf,
        /// `fc.eff_interp_from_pwr_out (engine.efficiency)`, or `the imported model`.
        field: String,
        /// The loader's message.
        message: String,
    },
}
