//! [`Strategy::Bev`](super::Strategy::Bev): battery only.

use super::decision::{Mode, Requests, Situation};

/// The motor takes the demand within the discharge and motor limits; the engine is never on.
pub(super) fn bev(s: &Situation<'_>) -> Requests {
    s.bev(false, Mode::Electric)
}
