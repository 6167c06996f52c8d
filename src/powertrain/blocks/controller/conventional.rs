//! [`Strategy::Conventional`](super::Strategy::Conventional): engine only.

use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};

/// The engine always on (unless inhibited) takes `demand/η_d` up to its maximum; braking is
/// all friction; the motor request is 0.
pub(super) fn conventional(s: &Situation<'_>) -> Requests {
    let on = !s.inhibit;
    let (engine_w, brake_w, shortfall_w) = if s.d >= 0.0 {
        let shaft = s.d / s.eta_d();
        let p = if on {
            shaft.min(s.ctx().engine_max_w())
        } else {
            0.0
        };
        (p, 0.0, nonneg_or_zero((shaft - p) * s.eta_d()))
    } else {
        (0.0, -s.d, 0.0)
    };
    let state: ControlState = s.turned(on);
    Requests {
        motor_w: 0.0,
        brake_w,
        engine_w,
        engine_on: on,
        mode: if on { Mode::Engine } else { Mode::Inhibited },
        shortfall_w,
        state,
        wake_at_s: None,
    }
}
