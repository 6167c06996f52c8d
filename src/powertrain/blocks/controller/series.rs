//! The series hybrids (engine → generator → bus; the motor drives the wheels as in
//! [`Strategy::Bev`](super::Strategy::Bev)):
//! [`Strategy::SeriesThermostat`](super::Strategy::SeriesThermostat) and
//! [`Strategy::PowerFollower`](super::Strategy::PowerFollower), sharing [`series`].

use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};

/// The thermostat: the engine on below `soc_low` at `engine_power_w` until `soc ≥ soc_high`.
pub(super) fn thermostat(
    s: &Situation<'_>,
    soc_low: f64,
    soc_high: f64,
    engine_power_w: f64,
) -> Requests {
    let charging = s.hysteresis(soc_low, soc_high);
    let on = charging && !s.inhibit;
    let mode = match (charging, on) {
        (_, true) => Mode::Charging,
        (true, false) => Mode::Inhibited,
        _ => Mode::Electric,
    };
    series(s, on, engine_power_w, charging, mode)
}

/// The power follower: the engine supplies the bus (motor DC for the demand plus aux),
/// corrected by `gain_w_per_soc·(soc_target − soc)`, within `[min_power_w, max_power_w]`.
pub(super) fn power_follower(
    s: &Situation<'_>,
    soc_target: f64,
    gain_w_per_soc: f64,
    min_power_w: f64,
    max_power_w: f64,
) -> Requests {
    let ctx = s.ctx();
    let on = !s.inhibit;
    let shaft = (nonneg_or_zero(s.d) / s.eta_d()).min(ctx.motor_max_w());
    let bus = nonneg_or_zero(ctx.dc_for_shaft_w(shaft)) + s.aux;
    let correction = if s.soc.is_finite() {
        gain_w_per_soc * (soc_target - s.soc)
    } else {
        0.0
    };
    let p = ((bus + correction) / ctx.eta_gen()).clamp(min_power_w, max_power_w);
    let mode = if on { Mode::Engine } else { Mode::Inhibited };
    series(s, on, p, false, mode)
}

/// The motor path with the generator fed by an engine at `p_engine` \[W\] (clamped to its
/// maximum) when `on`, the engine cut back to keep the battery within its charge limit (regen
/// first); electric only when off.
pub(super) fn series(
    s: &Situation<'_>,
    on: bool,
    p_engine: f64,
    charging: bool,
    mode: Mode,
) -> Requests {
    if !on {
        return s.bev(charging, mode);
    }
    let ctx = s.ctx();
    let eta_g = ctx.eta_gen();
    let p_engine = p_engine.clamp(0.0, ctx.engine_max_w());
    let gen_wanted = eta_g * p_engine;
    let e = if s.d >= 0.0 {
        s.electric(
            s.d,
            s.regen_cap,
            nonneg_or_zero(s.max_dis - s.aux + gen_wanted),
            0.0,
        )
    } else {
        s.electric(s.d, s.regen_cap, 0.0, s.max_chg + s.aux)
    };
    let dc = ctx.dc_for_shaft_w(e.motor_w);
    let gen = gen_wanted.min(nonneg_or_zero(s.max_chg + s.aux + dc));
    let engine_w = if gen < gen_wanted {
        gen / eta_g
    } else {
        p_engine
    };
    Requests {
        motor_w: e.motor_w,
        brake_w: e.brake_w,
        engine_w,
        engine_on: true,
        mode,
        shortfall_w: e.shortfall_w,
        state: ControlState {
            charging,
            ..s.turned(true)
        },
        wake_at_s: None,
    }
}
