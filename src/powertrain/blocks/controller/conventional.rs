//! [`Strategy::Conventional`](super::Strategy::Conventional): engine only; and
//! [`Strategy::ConventionalStartStop`](super::Strategy::ConventionalStartStop), with start-stop
//! and deceleration fuel cut-off.

use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};
use super::params::{FuelCutOff, StartStop};

/// Time slack of the on-time and delay checks \[s\]: the block wakes at their end rounded
/// to the kernel's ticks and must then see them as over.
const SLACK_S: f64 = 1e-9;

/// [`Strategy::ConventionalStartStop`](super::Strategy::ConventionalStartStop).
pub(super) fn start_stop(
    s: &Situation<'_>,
    ss: Option<&StartStop>,
    dfco: Option<&FuelCutOff>,
) -> Requests {
    let mut r = conventional(s);
    let prev = s.prev;
    let at_rest = ss.is_some_and(|p| s.v <= p.stopped_speed_mps);
    let stopped_since = if at_rest {
        prev.stopped_since_s.or(Some(s.t))
    } else {
        None
    };
    let mut wake = None;
    let stop = ss.is_some_and(|p| {
        let since = stopped_since.unwrap_or(s.t);
        let delay_over = s.t + SLACK_S >= since + p.stop_delay_s;
        let on_long_enough =
            !prev.engine_on || s.t + SLACK_S >= prev.engine_on_since_s + p.engine_min_on_s;
        if at_rest && s.d <= 0.0 && !(delay_over && on_long_enough) {
            let until = (since + p.stop_delay_s).max(if prev.engine_on {
                prev.engine_on_since_s + p.engine_min_on_s
            } else {
                s.t
            });
            wake = Some(until);
        }
        at_rest && s.d <= 0.0 && delay_over && on_long_enough
    });
    // The acceleration between the last two speeds told (a new speed, not a new decision).
    let (sample, accel) = match prev.speed_sample {
        Some((t0, v0)) if s.v != v0 && s.t > t0 => (Some((s.t, s.v)), (s.v - v0) / (s.t - t0)),
        // A newer speed at the same instant replaces the sample.
        Some((t0, v0)) if s.v != v0 => (Some((t0, s.v)), prev.accel_mps2),
        Some(x) => (Some(x), prev.accel_mps2),
        None => (Some((s.t, s.v)), 0.0),
    };
    let cut = dfco.is_some_and(|f| {
        s.d <= 0.0 && s.v >= f.min_speed_mps && accel < 0.0 && accel <= f.max_accel_mps2
    });
    if (stop || cut) && !s.inhibit {
        r.engine_w = 0.0;
        r.engine_on = false;
        r.mode = Mode::Electric;
        r.state = s.turned(false);
    }
    r.state.stopped_since_s = stopped_since;
    r.state.speed_sample = sample;
    r.state.accel_mps2 = accel;
    r.wake_at_s = wake;
    r
}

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
