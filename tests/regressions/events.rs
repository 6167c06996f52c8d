//! Regressions: events.
