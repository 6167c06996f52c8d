//! Regressions: outputs.
