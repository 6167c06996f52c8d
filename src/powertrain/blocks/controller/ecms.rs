//! The equivalent-consumption strategies ([`Strategy::Ecms`](super::Strategy::Ecms),
//! [`Strategy::AdaptiveEcms`](super::Strategy::AdaptiveEcms)) and the engine-power split they
//! share with [`Strategy::Replay`](super::Strategy::Replay) ([`with_engine`]).
//!
//! Each decision compares the [`Candidate`] operating points of the controller's context — the
//! components' own maps and limits — over an even grid of engine powers and keeps the one of
//! least equivalent fuel power `P_fuel + s·P_chem`.

use super::candidate::{Budget, Candidate, Layout};
use super::decision::{nonneg_or_zero, ControlState, Mode, Requests, Situation};
use super::series;

/// SOC [-] assumed before the battery has told one and without a battery model.
const DEFAULT_SOC: f64 = 0.5;

/// The SOC [-] to price the battery at: the one received, else the pack's initial SOC.
fn pricing_soc(s: &Situation<'_>) -> f64 {
    if s.soc.is_finite() {
        s.soc
    } else {
        s.ctx()
            .battery
            .as_ref()
            .map_or(DEFAULT_SOC, |b| b.initial_soc)
    }
}

/// The decision's budget: the battery limits as received and the aux load (received, else the
/// battery's own).
fn budget(s: &Situation<'_>) -> Budget {
    let aux = if s.aux_told {
        s.aux
    } else {
        s.ctx()
            .battery
            .as_ref()
            .map_or(0.0, |b| nonneg_or_zero(b.aux_w))
    };
    s.ctx()
        .budget(s.regen_min_speed_mps(), s.v, s.max_dis, s.max_chg, aux)
}

/// The candidate of least `P_fuel + equivalence·P_chem` over engine off and `n` engine powers
/// spread evenly over [`engine_range_w`](super::ControllerContext::engine_range_w); `None`
/// when none is feasible. Ties keep the lower engine power.
pub(super) fn best_candidate(s: &Situation<'_>, equivalence: f64, n: usize) -> Option<Candidate> {
    let ctx = s.ctx();
    let b = budget(s);
    let soc = pricing_soc(s);
    let (lo, hi) = ctx.engine_range_w(s.d, &b);
    let mut best: Option<(f64, Candidate)> = None;
    let mut consider = |p: f64| {
        let Some(c) = ctx.candidate(s.d, p, &b) else {
            return;
        };
        let Some(chem) = ctx.chemical_power_w(soc, c.battery_w) else {
            return;
        };
        let cost = c.fuel_w + equivalence * chem;
        if cost.is_finite() && best.map_or(true, |(j, _)| cost < j) {
            best = Some((cost, c));
        }
    };
    consider(0.0);
    if hi > 0.0 && ctx.engine.is_some() {
        let last = n.saturating_sub(1).max(1) as f64;
        for j in 0..n {
            let p = lo + (hi - lo) * j as f64 / last;
            if p > 0.0 {
                consider(p);
            }
        }
    }
    best.map(|(_, c)| c)
}

/// The requests of candidate `c`.
fn requests(s: &Situation<'_>, c: &Candidate) -> Requests {
    Requests {
        motor_w: c.motor_w,
        brake_w: c.brake_w,
        engine_w: c.engine_w,
        engine_on: c.engine_on,
        mode: if c.engine_on {
            Mode::Engine
        } else {
            Mode::Electric
        },
        shortfall_w: 0.0,
        state: s.turned(c.engine_on),
        wake_at_s: None,
    }
}

/// ECMS with equivalence factor `equivalence` over `n` candidates; inhibit: engine off. When
/// no candidate meets the demand, the engine gives what the limits leave ([`with_engine`] at
/// its maximum).
pub(super) fn ecms(s: &Situation<'_>, equivalence: f64, n: usize) -> Requests {
    let best = best_candidate(s, equivalence, n);
    if s.inhibit && best.map_or(true, |c| c.engine_on) {
        return s.bev(s.prev.charging, Mode::Inhibited);
    }
    match best {
        Some(c) => requests(s, &c),
        None => with_engine(s, s.ctx().engine_max_w(), Mode::Engine),
    }
}

/// A-ECMS: the equivalence `s0 + gain_p·e + gain_i·∫e dt` (`e = soc_target − soc`, clamped at
/// 0), the integral kept in the controller state, bounded so that `|gain_i·∫e dt| ≤ s0` and
/// frozen while the equivalence is clamped (anti-windup).
pub(super) fn adaptive_ecms(s: &Situation<'_>, a: &Adaptive) -> Requests {
    let (equivalence, integral, time) = if s.soc.is_finite() {
        let e = a.soc_target - s.soc;
        let integral = match s.prev.soc_time_s {
            Some(t0) if s.t > t0 => s.prev.soc_error_integral_s + e * (s.t - t0),
            _ => s.prev.soc_error_integral_s,
        };
        // Anti-windup: the integral term stays within ±s0, and does not grow while the
        // equivalence is clamped at 0.
        let bound = if a.gain_i > 0.0 {
            a.equivalence / a.gain_i
        } else {
            f64::INFINITY
        };
        let integral = integral.clamp(-bound, bound);
        let eq = a.equivalence + a.gain_p * e + a.gain_i * integral;
        if eq < 0.0 {
            (0.0, s.prev.soc_error_integral_s, Some(s.t))
        } else {
            (eq, integral, Some(s.t))
        }
    } else {
        (
            a.equivalence,
            s.prev.soc_error_integral_s,
            s.prev.soc_time_s,
        )
    };
    let mut r = ecms(s, equivalence, a.candidates);
    r.state = ControlState {
        soc_error_integral_s: integral,
        soc_time_s: time,
        ..r.state
    };
    r
}

/// The settings of [`Strategy::AdaptiveEcms`](super::Strategy::AdaptiveEcms).
pub(super) struct Adaptive {
    pub equivalence: f64,
    pub soc_target: f64,
    pub gain_p: f64,
    pub gain_i: f64,
    pub candidates: usize,
}

/// The engine at `engine_w` \[W\] (0: off) and the motor taking the rest of the demand within
/// its limits: series, the generator feeds the bus; parallel traction, the motor takes
/// `S − engine_w` (generating within the charge limit, the engine turned down when the motor
/// cannot absorb its surplus); parallel braking, the motor regenerates and the engine charges
/// with what it can still absorb. Engine off (or inhibited): battery only.
pub(super) fn with_engine(s: &Situation<'_>, engine_w: f64, mode: Mode) -> Requests {
    let ctx = s.ctx();
    let engine_w = engine_w.min(ctx.engine_max_w());
    if s.inhibit || engine_w.is_nan() || engine_w <= 0.0 || ctx.engine.is_none() {
        let mode = if s.inhibit && engine_w > 0.0 {
            Mode::Inhibited
        } else {
            Mode::Electric
        };
        return s.bev(s.prev.charging, mode);
    }
    if ctx.layout() == Layout::Series {
        return series::series(s, true, engine_w, s.prev.charging, mode);
    }
    let (motor_w, engine_w, brake_w, shortfall_w) = if s.d < 0.0 {
        let gen_cap = if s.regen_ok {
            s.generating_cap_w(s.max_chg + s.aux)
        } else {
            0.0
        };
        let e = s.electric(s.d, s.regen_cap, 0.0, s.max_chg + s.aux);
        let spare = nonneg_or_zero(gen_cap + e.motor_w);
        let engine = engine_w.min(spare);
        (e.motor_w - engine, engine, e.brake_w, 0.0)
    } else {
        let (motor, engine, short) = s.parallel_traction(engine_w);
        (motor, engine, 0.0, short)
    };
    Requests {
        motor_w,
        brake_w,
        engine_w,
        engine_on: true,
        mode,
        shortfall_w,
        state: s.turned(true),
        wake_at_s: None,
    }
}
