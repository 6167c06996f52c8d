//! Regressions: numerics.
