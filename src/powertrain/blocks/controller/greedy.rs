//! [`Strategy::GreedyBuffers`](super::Strategy::GreedyBuffers): a parallel hybrid that uses the
//! battery first and runs the engine, when on, at one efficient power; the engine is forced on
//! below a SOC buffer that grows as the vehicle slows (FASTSim's RGWDB logic).

use super::context::ControllerContext;
use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};
use super::params::SpeedBuffer;

/// Time slack of the minimum on-time check \[s\] (as in the parallel split): the block wakes
/// at the end of the on-time rounded to the kernel's ticks and must then see the hold as over.
const HOLD_SLACK_S: f64 = 1e-9;

/// The settings of [`Strategy::GreedyBuffers`](super::Strategy::GreedyBuffers).
pub(super) struct Greedy {
    pub engine_on_power_w: f64,
    pub engine_power_w: f64,
    pub engine_min_on_s: f64,
    pub engine_forced_on_speed_mps: Option<f64>,
    pub buffer_speed_mps: f64,
    pub buffer_coeff: f64,
    pub disch_buffer: Option<SpeedBuffer>,
    pub regen_buffer: Option<SpeedBuffer>,
}

/// The SOC width [-] of `coeff·½·m·e_v` (`e_v` a difference of squared speeds \[m²/s²\], 0
/// below 0) over the pack's usable energy; `None` without a pack or with an empty window.
fn buffer_width(ctx: &ControllerContext, coeff: f64, e_v: f64) -> Option<(f64, f64, f64)> {
    let pack = ctx.pack?;
    let usable_j = pack.capacity_j * (pack.soc_max - pack.soc_min);
    if usable_j.is_nan() || usable_j <= 0.0 {
        return None;
    }
    Some((
        coeff * nonneg_or_zero(0.5 * ctx.mass_kg * e_v) / usable_j,
        pack.soc_min,
        pack.soc_max,
    ))
}

/// The factor [0, 1] on the battery's discharge limit at `soc` and `v_mps` (FASTSim's
/// `set_pwr_disch_max`): 1 above `soc_min + Δ`, `(soc − soc_min)/Δ` within, 0 at `soc_min`.
pub(super) fn disch_factor(ctx: &ControllerContext, b: &SpeedBuffer, soc: f64, v_mps: f64) -> f64 {
    let vb = b.speed_mps;
    match buffer_width(ctx, b.coeff, vb * vb - v_mps * v_mps) {
        Some((delta, lo, _)) if soc.is_finite() && soc <= lo + delta => {
            if soc > lo && delta > 0.0 {
                (soc - lo) / delta
            } else {
                0.0
            }
        }
        _ => 1.0,
    }
}

/// The factor [0, 1] on the battery's charge limit (FASTSim's `set_pwr_charge_max`): 1 below
/// `soc_max − Δ`, `(soc_max − soc)/Δ` within, 0 at `soc_max`.
pub(super) fn regen_factor(ctx: &ControllerContext, b: &SpeedBuffer, soc: f64, v_mps: f64) -> f64 {
    let vb = b.speed_mps;
    match buffer_width(ctx, b.coeff, v_mps * v_mps - vb * vb) {
        Some((delta, _, hi)) if soc.is_finite() && soc >= hi - delta => {
            if soc < hi && delta > 0.0 {
                (hi - soc) / delta
            } else {
                0.0
            }
        }
        _ => 1.0,
    }
}

/// SOC [-] below which the engine is forced on at speed `v_mps`: the pack's `soc_min` plus
/// the share of its usable energy that `coeff·½·m·(v_b² − v²)⁺` is. Without a pack (or with an
/// empty window) there is no buffer: −∞.
pub(super) fn soc_fc_on_buffer(ctx: &ControllerContext, v_mps: f64, p: &Greedy) -> f64 {
    let Some(pack) = ctx.pack else {
        return f64::NEG_INFINITY;
    };
    let usable_j = pack.capacity_j * (pack.soc_max - pack.soc_min);
    if usable_j.is_nan() || usable_j <= 0.0 {
        return f64::NEG_INFINITY;
    }
    let vb = p.buffer_speed_mps;
    let kinetic_j = nonneg_or_zero(0.5 * ctx.mass_kg * (vb * vb - v_mps * v_mps));
    pack.soc_min + p.buffer_coeff * kinetic_j / usable_j
}

/// The greedy split; see [`Strategy::GreedyBuffers`](super::Strategy::GreedyBuffers).
pub(super) fn greedy_buffers(s: &Situation<'_>, p: &Greedy) -> Requests {
    // The battery's limits as RGWDB's buffers derate them.
    let derated;
    let s = if p.disch_buffer.is_some() || p.regen_buffer.is_some() {
        let mut d = s.clone();
        if let Some(b) = &p.disch_buffer {
            d.max_dis *= disch_factor(s.ctx(), b, s.soc, s.v);
        }
        if let Some(b) = &p.regen_buffer {
            d.max_chg *= regen_factor(s.ctx(), b, s.soc, s.v);
        }
        derated = d;
        &derated
    } else {
        s
    };
    let prev = s.prev;
    let low_soc = s.soc < soc_fc_on_buffer(s.ctx(), s.v, p);
    let shaft = nonneg_or_zero(s.d) / s.eta_d();
    let assist_cap = s.motoring_cap_w(nonneg_or_zero(s.max_dis - s.aux));
    let want_on = shaft > p.engine_on_power_w
        || (s.d >= 0.0 && shaft >= assist_cap)
        || low_soc
        || p.engine_forced_on_speed_mps.is_some_and(|vf| s.v > vf);
    let held = prev.engine_on && s.t < prev.engine_on_since_s + p.engine_min_on_s - HOLD_SLACK_S;
    if s.inhibit || !(want_on || held) {
        let mode = if want_on || held {
            Mode::Inhibited
        } else {
            Mode::Electric
        };
        return s.bev(low_soc, mode);
    }
    let state = ControlState {
        charging: low_soc,
        ..s.turned(true)
    };
    let (motor_w, engine_w, brake_w) = if s.d < 0.0 {
        braking_split(s, p)
    } else {
        traction_split(s, p, shaft, assist_cap)
    };
    let shortfall_w = if s.d < 0.0 {
        0.0
    } else {
        nonneg_or_zero((shaft - motor_w - engine_w) * s.eta_d())
    };
    Requests {
        motor_w,
        brake_w,
        engine_w,
        engine_on: true,
        mode: if low_soc {
            Mode::Charging
        } else {
            Mode::Engine
        },
        shortfall_w,
        state,
        wake_at_s: (!want_on).then_some(state.engine_on_since_s + p.engine_min_on_s),
    }
}

/// Engine on, shaft demand `shaft` ≥ 0: the motor first (up to `assist_cap`), the engine at
/// `engine_power_w` or the rest if more; the motor takes what is left (negative: charging).
/// Returns (motor, engine, brake) \[W\].
fn traction_split(s: &Situation<'_>, p: &Greedy, shaft: f64, assist_cap: f64) -> (f64, f64, f64) {
    let gen_cap = s.generating_cap_w(s.max_chg + s.aux);
    let rest = shaft - shaft.min(assist_cap);
    let engine = if rest > p.engine_power_w {
        rest
    } else {
        p.engine_power_w.min(shaft + gen_cap)
    };
    let engine = engine.min(s.ctx().engine_max_w()).max(0.0);
    let motor = (shaft - engine).clamp(-gen_cap, assist_cap);
    (motor, engine, 0.0)
}

/// Engine on, braking: the motor regenerates, the engine charges with what the motor can
/// still absorb, up to `engine_power_w`. Returns (motor, engine, brake) \[W\].
fn braking_split(s: &Situation<'_>, p: &Greedy) -> (f64, f64, f64) {
    let e = s.electric(s.d, s.regen_cap, 0.0, s.max_chg + s.aux);
    let spare = s.generating_cap_w(s.max_chg + s.aux) + e.motor_w;
    let engine = spare
        .min(p.engine_power_w)
        .min(s.ctx().engine_max_w())
        .max(0.0);
    (e.motor_w - engine, engine, e.brake_w)
}
