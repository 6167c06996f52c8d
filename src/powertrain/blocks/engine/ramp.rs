//! The Engine's transient power ramp (FASTSim's `pwr_ramp_lag`), in continuous time.
//!
//! FASTSim 3.1 limits a fuel converter's output power each 1-s time step to
//! `clamp(P_prev + (P_max/ramp_lag)·dt, P_init, P_max)`. Here the limit is a linear ramp
//! `a(t) = a₀ + r·(t − t₀)`, `r = P_max/time_to_peak_s`, started when the wanted total output
//! (shaft + aux) rises above `a₀ = max(P_init, current total)`, and realised as a staircase of
//! period `step_s` on the grid `t₀ + k·step_s`. Over the rest of each step the engine holds
//! the mean of `min(a(t), wanted)`, so the energy it delivers is that of the linear ramp
//! clipped at the request, and never more than the request or `P_max`; the staircase ends at
//! the first step boundary (or input) where `a(t) ≥ wanted`, or when the wanted output drops
//! below `a(t)`. An input during a step re-plans the rest of it (same grid, the mean over the
//! rest); a step cut short that way delivers `rate·e·(step_s − e)/2 ≤ rate·step_s²/8` \[J\] more
//! than the linear ramp, `e` its part already held. Turning the engine off resets the ramp.

use serde::{Deserialize, Serialize};

use crate::devs::{Duration, Time};
use crate::powertrain::param::{positive, require, ParamError};

/// Default staircase period \[s\].
pub const DEFAULT_STEP_S: f64 = 0.1;
/// FASTSim's default initial power, as a fraction of `P_max` (used when `pwr_out_max_init` is 0).
pub const DEFAULT_INITIAL_FRACTION: f64 = 0.1;

fn default_step_s() -> f64 {
    DEFAULT_STEP_S
}

/// A transient power ramp. RON: `(time_to_peak_s: 6.0, initial_power_w: Some(21750.0))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PowerRamp {
    /// Time to ramp from 0 to `P_max` \[s\], > 0: the ramp's rate is `P_max/time_to_peak_s`
    /// (FASTSim `pwr_ramp_lag_seconds`).
    pub time_to_peak_s: f64,
    /// Total output the engine may reach at once from standstill or a low output \[W\], in
    /// `[0, P_max]` (FASTSim `pwr_out_max_init_watts`; default `P_max/10`, FASTSim's default).
    #[serde(default)]
    pub initial_power_w: Option<f64>,
    /// Period of the staircase that realises the ramp \[s\], > 0 (default 0.1 s; the loader
    /// refuses less than the topology's minimum time step unless slow runs are allowed).
    #[serde(default = "default_step_s")]
    pub step_s: f64,
}

impl PowerRamp {
    /// Checks the fields against the engine's `P_max` \[W\], naming the field
    /// (`power_ramp.time_to_peak_s`).
    pub fn validate(&self, max_power_w: f64) -> Result<(), ParamError> {
        positive("power_ramp.time_to_peak_s", self.time_to_peak_s)?;
        if let Some(p) = self.initial_power_w {
            require(
                "power_ramp.initial_power_w",
                p,
                (0.0..=max_power_w).contains(&p),
                format!("must be in [0, max_power_w] = [0, {max_power_w}]"),
            )?;
        }
        positive("power_ramp.step_s", self.step_s)?;
        step_duration(self.step_s)
            .map(|_| ())
            .ok_or(ParamError::Invalid {
                field: "power_ramp.step_s",
                value: self.step_s,
                requirement: "must be at least 1 ps and within the scheduler's horizon".into(),
            })
    }

    /// The initial power \[W\] for an engine of `max_power_w` \[W\].
    pub fn initial_w(&self, max_power_w: f64) -> f64 {
        self.initial_power_w
            .unwrap_or(DEFAULT_INITIAL_FRACTION * max_power_w)
    }
}

/// `step_s` as a finite, non-zero [`Duration`].
fn step_duration(step_s: f64) -> Option<Duration> {
    Duration::from_secs(step_s)
        .ok()
        .filter(|d| *d != Duration::ZERO && !d.is_infinite())
}

/// The current step of a staircase: it began at `start`, where the linear ramp was at
/// `level_w` \[W\].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Stair {
    start: Time,
    level_w: f64,
}

/// A running ramp: its parameters and, while it limits the engine, the current step.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Ramp {
    rate_w_per_s: f64,
    initial_w: f64,
    step: Duration,
    stair: Option<Stair>,
}

impl Ramp {
    /// The ramp of validated `params` for an engine of `max_power_w` \[W\].
    pub(super) fn new(params: &PowerRamp, max_power_w: f64) -> Result<Ramp, ParamError> {
        params.validate(max_power_w)?;
        Ok(Ramp {
            rate_w_per_s: max_power_w / params.time_to_peak_s,
            initial_w: params.initial_w(max_power_w),
            step: step_duration(params.step_s).unwrap_or(Duration::INFINITY),
            stair: None,
        })
    }

    /// The total output \[W\] to hold from `now` when `wanted_w` (≤ `P_max`) is wanted and
    /// `current_w` is held: `wanted_w` itself when the ramp allows it, else the staircase
    /// value (starting the staircase if it was not running). See the module docs.
    pub(super) fn limit(&mut self, now: Time, wanted_w: f64, current_w: f64) -> f64 {
        let (level_w, end) = match self.stair {
            Some(s) => (self.ramp_at(s, now), s.start + self.step),
            None => (self.initial_w.max(current_w), now + self.step),
        };
        if wanted_w <= level_w {
            self.stair = None;
            return wanted_w;
        }
        if self.stair.is_none() {
            self.stair = Some(Stair {
                start: now,
                level_w,
            });
        }
        clipped_mean(
            level_w,
            wanted_w,
            self.rate_w_per_s,
            end.since(now).as_secs(),
        )
    }

    /// The linear ramp of step `s` at `t` \[W\].
    fn ramp_at(&self, s: Stair, t: Time) -> f64 {
        s.level_w + self.rate_w_per_s * t.since(s.start).as_secs()
    }

    /// The next step boundary while the staircase runs.
    pub(super) fn next_step(&self) -> Option<Time> {
        self.stair.map(|s| s.start + self.step)
    }

    /// At a step boundary: the next step begins where the linear ramp is.
    pub(super) fn advance(&mut self) {
        if let Some(s) = self.stair {
            let start = s.start + self.step;
            self.stair = Some(Stair {
                start,
                level_w: self.ramp_at(s, start),
            });
        }
    }

    /// Whether the staircase runs (the ramp limits the engine).
    pub(super) fn is_limiting(&self) -> bool {
        self.stair.is_some()
    }

    /// The most total output \[W\] the ramp lets an engine holding `current_w` deliver at once:
    /// the staircase value held (`current_w`) while it limits, else `max(P_init, current_w)`.
    pub(super) fn available_w(&self, current_w: f64) -> f64 {
        if self.is_limiting() {
            current_w
        } else {
            self.initial_w.max(current_w)
        }
    }

    /// The engine stopped: the next start ramps from `P_init`.
    pub(super) fn reset(&mut self) {
        self.stair = None;
    }
}

/// Mean over `span_s` \[s\] of `min(level_w + rate·τ, cap_w)` \[W\], `level_w < cap_w`, `rate > 0`
/// \[W/s\]: `level + rate·span/2` while the ramp stays below the cap, else
/// `cap − (cap − level)²/(2·rate·span)`. A non-positive span gives `level_w`.
fn clipped_mean(level_w: f64, cap_w: f64, rate_w_per_s: f64, span_s: f64) -> f64 {
    if span_s <= 0.0 {
        return level_w;
    }
    let gap = cap_w - level_w;
    let rise = rate_w_per_s * span_s;
    if rise <= gap {
        level_w + 0.5 * rise
    } else {
        cap_w - gap * gap / (2.0 * rise)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative tolerance of closed-form means: rounding only.
    const MEAN_TOL: f64 = 1e-12;

    #[test]
    fn clipped_mean_is_the_integral_of_the_clipped_ramp() {
        let (level, cap, rate, span) = (10.0, 20.0, 50.0, 0.4);
        // Crosses the cap at 0.2 s: ∫ = 10·0.2 + 50·0.2²/2 + 20·0.2 = 7.
        let m = clipped_mean(level, cap, rate, span);
        assert!((m - 7.0 / span).abs() < MEAN_TOL * cap, "{m}");
        // Below the cap the whole span: the midpoint value.
        let m = clipped_mean(level, cap, rate, 0.1);
        assert!((m - (level + rate * 0.05)).abs() < MEAN_TOL * cap, "{m}");
        assert!(clipped_mean(level, cap, rate, 1e6) <= cap);
        assert_eq!(clipped_mean(level, cap, rate, 0.0), level);
    }

    #[test]
    fn bad_ramps_name_the_field() {
        let bad = |r: PowerRamp| r.validate(1000.0).unwrap_err().field();
        let ok = PowerRamp {
            time_to_peak_s: 6.0,
            initial_power_w: None,
            step_s: DEFAULT_STEP_S,
        };
        assert!(ok.validate(1000.0).is_ok());
        let with = |f: fn(&mut PowerRamp)| {
            let mut r = ok.clone();
            f(&mut r);
            r
        };
        assert_eq!(
            bad(with(|r| r.time_to_peak_s = 0.0)),
            "power_ramp.time_to_peak_s"
        );
        assert_eq!(
            bad(with(|r| r.time_to_peak_s = f64::NAN)),
            "power_ramp.time_to_peak_s"
        );
        assert_eq!(
            bad(with(|r| r.initial_power_w = Some(1000.5))),
            "power_ramp.initial_power_w"
        );
        assert_eq!(
            bad(with(|r| r.initial_power_w = Some(-1.0))),
            "power_ramp.initial_power_w"
        );
        assert_eq!(bad(with(|r| r.step_s = -0.1)), "power_ramp.step_s");
        assert_eq!(bad(with(|r| r.step_s = 1e-15)), "power_ramp.step_s");
        assert_eq!(bad(with(|r| r.step_s = 1e300)), "power_ramp.step_s");
        assert_eq!(ok.initial_w(1000.0), 100.0);
        let r: PowerRamp = ron::from_str("(time_to_peak_s: 6.0)").unwrap();
        assert_eq!(r, ok);
        assert!(ron::from_str::<PowerRamp>("(time_to_peak_s: 6.0, lag: 1.0)").is_err());
    }
}
