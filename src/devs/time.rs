//! Exact simulation time.
//!
//! The scheduler never compares floating-point times. A [`Time`] is an integer count of
//! **picoseconds** since the start of the run (`u64`), so two events scheduled "at 0.1 s + 0.2 s"
//! and "at 0.3 s" are simultaneous exactly when their tick counts are equal: both conversions
//! round to the nearest picosecond, `Time::from_secs(0.1)? + Duration::from_secs(0.2)?` is
//! 300 000 000 000 ps, and so is `Time::from_secs(0.3)?`. Floats live only inside integrators.
//!
//! Range: `u64::MAX` picoseconds is about 213 days. [`Time::INFINITY`] (the value `u64::MAX`)
//! means "never" (a passive model). Arithmetic that would overflow the range is an error, never a
//! silent wrap.

use std::fmt;
use std::ops::{Add, Sub};

/// Ticks per second: the scheduler's resolution is one picosecond.
pub const TICKS_PER_SECOND: u64 = 1_000_000_000_000;

/// Error converting seconds into exact ticks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimeError {
    /// The value was NaN.
    #[error("time is NaN")]
    NaN,
    /// The value was negative.
    #[error("time {0} s is negative")]
    Negative(f64),
    /// The value is beyond the representable horizon (about 213 days).
    #[error("time {0} s is beyond the scheduler horizon of {max} s", max = u64::MAX as f64 / TICKS_PER_SECOND as f64)]
    Overflow(f64),
}

fn secs_to_ticks(secs: f64) -> Result<u64, TimeError> {
    if secs.is_nan() {
        return Err(TimeError::NaN);
    }
    if secs < 0.0 {
        return Err(TimeError::Negative(secs));
    }
    if secs == f64::INFINITY {
        return Ok(u64::MAX);
    }
    let ticks = (secs * TICKS_PER_SECOND as f64).round();
    // u64::MAX as f64 rounds up to 2^64, so `>=` rejects everything not representable.
    if ticks >= u64::MAX as f64 {
        return Err(TimeError::Overflow(secs));
    }
    Ok(ticks as u64)
}

/// An absolute simulation time [ps ticks]; see the module docs.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Time(u64);

/// A time span [ps ticks]: what `ta` returns and the elapsed time `e` given to `δext`.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Duration(u64);

impl Time {
    /// The start of every run.
    pub const ZERO: Time = Time(0);
    /// Never: the time of a passive model's next internal event.
    pub const INFINITY: Time = Time(u64::MAX);

    /// From an exact tick count \[ps\].
    pub const fn from_ticks(ticks: u64) -> Time {
        Time(ticks)
    }
    /// The tick count \[ps\].
    pub const fn ticks(self) -> u64 {
        self.0
    }
    /// From seconds, rounded to the nearest picosecond. `f64::INFINITY` gives [`Time::INFINITY`].
    pub fn from_secs(secs: f64) -> Result<Time, TimeError> {
        secs_to_ticks(secs).map(Time)
    }
    /// Seconds as `f64` (`f64::INFINITY` for [`Time::INFINITY`]).
    pub fn as_secs(self) -> f64 {
        if self.is_infinite() {
            f64::INFINITY
        } else {
            self.0 as f64 / TICKS_PER_SECOND as f64
        }
    }
    /// True for [`Time::INFINITY`].
    pub const fn is_infinite(self) -> bool {
        self.0 == u64::MAX
    }
    /// `self + d`, or `None` when the sum leaves the finite range (an infinite `d` gives
    /// `Some(INFINITY)`).
    pub fn checked_add(self, d: Duration) -> Option<Time> {
        if d.is_infinite() || self.is_infinite() {
            return Some(Time::INFINITY);
        }
        match self.0.checked_add(d.0) {
            Some(t) if t != u64::MAX => Some(Time(t)),
            _ => None,
        }
    }
    /// Elapsed span from `earlier` to `self` (zero if `earlier` is later).
    pub fn since(self, earlier: Time) -> Duration {
        Duration(self.0.saturating_sub(earlier.0))
    }
}

impl Duration {
    /// No time at all: an instantaneous transition.
    pub const ZERO: Duration = Duration(0);
    /// Forever: `ta` of a passive model.
    pub const INFINITY: Duration = Duration(u64::MAX);

    /// From an exact tick count \[ps\].
    pub const fn from_ticks(ticks: u64) -> Duration {
        Duration(ticks)
    }
    /// The tick count \[ps\].
    pub const fn ticks(self) -> u64 {
        self.0
    }
    /// From seconds, rounded to the nearest picosecond. `f64::INFINITY` gives [`Duration::INFINITY`].
    pub fn from_secs(secs: f64) -> Result<Duration, TimeError> {
        secs_to_ticks(secs).map(Duration)
    }
    /// From whole milliseconds.
    pub const fn from_millis(ms: u64) -> Duration {
        Duration(ms * 1_000_000_000)
    }
    /// Seconds as `f64` (`f64::INFINITY` for [`Duration::INFINITY`]).
    pub fn as_secs(self) -> f64 {
        if self.is_infinite() {
            f64::INFINITY
        } else {
            self.0 as f64 / TICKS_PER_SECOND as f64
        }
    }
    /// True for [`Duration::INFINITY`].
    pub const fn is_infinite(self) -> bool {
        self.0 == u64::MAX
    }
}

impl Add<Duration> for Time {
    type Output = Time;
    /// Saturates at [`Time::INFINITY`]; use [`Time::checked_add`] to detect overflow.
    fn add(self, d: Duration) -> Time {
        self.checked_add(d).unwrap_or(Time::INFINITY)
    }
}

impl Add for Duration {
    type Output = Duration;
    /// Saturates at [`Duration::INFINITY`].
    fn add(self, d: Duration) -> Duration {
        Duration(self.0.saturating_add(d.0))
    }
}

impl Sub for Time {
    type Output = Duration;
    /// Saturates at zero.
    fn sub(self, earlier: Time) -> Duration {
        self.since(earlier)
    }
}

impl fmt::Debug for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}
impl fmt::Display for Time {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_infinite() {
            write!(f, "inf")
        } else {
            write!(f, "{}s", self.as_secs())
        }
    }
}
impl fmt::Debug for Duration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}
impl fmt::Display for Duration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_infinite() {
            write!(f, "inf")
        } else {
            write!(f, "{}s", self.as_secs())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_one_plus_point_two_is_point_three_in_ticks() {
        let a = Time::from_secs(0.1).unwrap() + Duration::from_secs(0.2).unwrap();
        let b = Time::from_secs(0.3).unwrap();
        assert_eq!(a, b);
        // The float sum 0.1 + 0.2 = 0.30000000000000004 also rounds to the same tick.
        assert_eq!(Time::from_secs(0.1 + 0.2).unwrap(), b);
        assert_ne!(0.1 + 0.2, 0.3);
    }

    #[test]
    fn bad_seconds_are_errors() {
        assert_eq!(Time::from_secs(f64::NAN), Err(TimeError::NaN));
        assert!(matches!(Time::from_secs(-1.0), Err(TimeError::Negative(_))));
        assert!(matches!(Time::from_secs(1e12), Err(TimeError::Overflow(_))));
        assert_eq!(Time::from_secs(f64::INFINITY), Ok(Time::INFINITY));
    }

    #[test]
    fn addition_saturates_and_checks() {
        assert_eq!(Time::ZERO + Duration::INFINITY, Time::INFINITY);
        assert_eq!(
            Time::from_ticks(u64::MAX - 2).checked_add(Duration::from_ticks(5)),
            None
        );
        assert_eq!(
            Time::from_ticks(10) - Time::from_ticks(4),
            Duration::from_ticks(6)
        );
        assert_eq!(Time::from_ticks(4) - Time::from_ticks(10), Duration::ZERO);
    }

    #[test]
    fn display() {
        assert_eq!(Time::from_secs(1.5).unwrap().to_string(), "1.5s");
        assert_eq!(Time::INFINITY.to_string(), "inf");
    }
}
