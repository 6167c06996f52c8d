//! [`Strategy::ParallelSplit`](super::Strategy::ParallelSplit): engine and motor both to the
//! wheels (eq. 3), a rule set inspired by FASTSim's RGWDB control.

use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};

/// Time slack of the minimum on-time check \[s\]: the block wakes at the end of the on-time
/// rounded to the kernel's picosecond ticks, and must then see the hold as over.
const HOLD_SLACK_S: f64 = 1e-9;

/// The settings of [`Strategy::ParallelSplit`](super::Strategy::ParallelSplit).
pub(super) struct Split {
    pub engine_on_power_w: f64,
    pub soc_low: f64,
    pub soc_high: f64,
    pub charge_power_w: f64,
    pub engine_min_power_w: f64,
    pub engine_min_on_s: f64,
    pub engine_forced_on_speed_mps: Option<f64>,
}

/// The parallel split; see [`Strategy::ParallelSplit`](super::Strategy::ParallelSplit).
pub(super) fn parallel_split(s: &Situation<'_>, p: &Split) -> Requests {
    let ctx = s.ctx();
    let prev = s.prev;
    let charging = s.hysteresis(p.soc_low, p.soc_high);
    let shaft = nonneg_or_zero(s.d) / s.eta_d();
    let assist_cap = s.motoring_cap_w(nonneg_or_zero(s.max_dis - s.aux));
    let want_on = s.d > p.engine_on_power_w
        || shaft > assist_cap
        || charging
        || p.engine_forced_on_speed_mps.is_some_and(|vf| s.v >= vf);
    let held = prev.engine_on && s.t < prev.engine_on_since_s + p.engine_min_on_s - HOLD_SLACK_S;
    let on = !s.inhibit && (want_on || held);
    if !on {
        let mode = if want_on || held {
            Mode::Inhibited
        } else {
            Mode::Electric
        };
        return s.bev(charging, mode);
    }
    let state = ControlState {
        charging,
        ..s.turned(true)
    };
    let wake_at_s = (!want_on).then_some(state.engine_on_since_s + p.engine_min_on_s);
    let mode = if charging {
        Mode::Charging
    } else {
        Mode::Engine
    };
    if s.d < 0.0 {
        // Braking: the engine idles, the motor regenerates, the rest is friction.
        let e = s.electric(s.d, s.regen_cap, 0.0, s.max_chg + s.aux);
        return Requests {
            motor_w: e.motor_w,
            brake_w: e.brake_w,
            engine_w: 0.0,
            engine_on: true,
            mode,
            shortfall_w: 0.0,
            state,
            wake_at_s,
        };
    }
    let charge = if charging { p.charge_power_w } else { 0.0 };
    let target = (shaft + charge)
        .max(p.engine_min_power_w)
        .min(ctx.engine_max_w());
    let (motor_w, engine_w, shortfall_w) = s.parallel_traction(target);
    Requests {
        motor_w,
        brake_w: 0.0,
        engine_w,
        engine_on: true,
        mode,
        shortfall_w,
        state,
        wake_at_s,
    }
}
