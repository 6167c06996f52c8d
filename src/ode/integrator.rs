//! Explicit one-step integrators: forward Euler, classic RK4 and adaptive Dormand–Prince 5(4).
//!
//! Everything here is units-free: `t`, `h` and the state are plain numbers in the model's own
//! units, tolerances are in state units (`atol`) or relative (`rtol`), and no method assumes
//! seconds. Integration only runs forward in time (`t1 >= t0`).
//!
//! | method  | local error | global error | f-evaluations per step          |
//! |---------|-------------|--------------|---------------------------------|
//! | Euler   | O(h²)       | O(h)         | 1                               |
//! | RK4     | O(h⁵)       | O(h⁴)        | 4                               |
//! | RK45    | O(h⁶)       | O(h⁵)        | 6 (FSAL), +6 per rejected step  |
//!
//! RK45 advances the 5th-order Dormand–Prince solution (local extrapolation), estimates the
//! error with the embedded 4th-order solution, and offers the 4th-order continuous extension
//! of Dormand & Prince (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.6) as dense output.

use super::OdeSystem;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Integration method. The default is [`Method::Rk4`].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum Method {
    /// Forward Euler, fixed step: local error O(h²), global error O(h).
    Euler,
    /// Classic fourth-order Runge–Kutta, fixed step: local error O(h⁵), global error O(h⁴).
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) with FSAL and dense output: global error O(h⁵).
    ///
    /// A step is accepted when the RMS over components of `errᵢ / (atol + rtol·max(|xᵢ|, |x̂ᵢ|))`
    /// is at most 1. Both tolerances must be finite and non-negative, and not both zero.
    Rk45 {
        /// Relative tolerance (dimensionless).
        rtol: f64,
        /// Absolute tolerance, in state units.
        atol: f64,
    },
}

/// Step-size controller parameters of [`Method::Rk45`].
///
/// After a step with error norm `err` the next step size is
/// `h · min(fac_max, max(fac_min, safety · err^(-1/5)))`; after a rejection the step is not
/// allowed to grow on the following accepted step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepControl {
    /// Safety factor applied to the optimal step-size ratio (typically 0.9).
    pub safety: f64,
    /// Smallest allowed ratio between consecutive step sizes.
    pub fac_min: f64,
    /// Largest allowed ratio between consecutive step sizes.
    pub fac_max: f64,
}

impl Default for StepControl {
    fn default() -> Self {
        Self {
            safety: 0.9,
            fac_min: 0.2,
            fac_max: 10.0,
        }
    }
}

/// Step counters; [`Integrator::stats`] is cumulative, [`Integrator::advance`] returns per-call counts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepStats {
    /// Accepted steps (every fixed step counts as accepted).
    pub accepted: usize,
    /// Rejected adaptive step attempts.
    pub rejected: usize,
    /// Evaluations of the system's derivative.
    pub evaluations: usize,
}

impl StepStats {
    /// Counts accumulated since the snapshot `earlier`.
    pub(crate) fn since(self, earlier: Self) -> Self {
        Self {
            accepted: self.accepted.saturating_sub(earlier.accepted),
            rejected: self.rejected.saturating_sub(earlier.rejected),
            evaluations: self.evaluations.saturating_sub(earlier.evaluations),
        }
    }
}

/// Errors reported by the integrators instead of looping or panicking.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum OdeError {
    /// The interval is not finite or runs backwards.
    #[error("invalid integration interval [{t0}, {t1}]: bounds must be finite with t0 <= t1")]
    InvalidInterval {
        /// Start time.
        t0: f64,
        /// End time.
        t1: f64,
    },
    /// The maximum step size is not positive (or is NaN).
    #[error("invalid maximum step size {h}: must be positive")]
    InvalidStepSize {
        /// The offending step size.
        h: f64,
    },
    /// The RK45 tolerances are negative, non-finite or both zero.
    #[error("invalid tolerances rtol = {rtol}, atol = {atol}")]
    InvalidTolerance {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
    /// The step size became too small to make progress in floating point.
    #[error("step size underflow at t = {t} (h = {h:e})")]
    StepSizeUnderflow {
        /// Time at which the step failed.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The state or its derivative is NaN or infinite (reported by RK45 only; the fixed-step
    /// methods let non-finite values propagate).
    #[error("non-finite state or derivative at t = {t}")]
    NonFinite {
        /// Time at which the non-finite value was seen.
        t: f64,
    },
}

impl OdeError {
    /// The same error with its times moved by `dt` (local → absolute time).
    pub(crate) fn shifted(self, dt: f64) -> OdeError {
        match self {
            OdeError::InvalidInterval { t0, t1 } => OdeError::InvalidInterval {
                t0: t0 + dt,
                t1: t1 + dt,
            },
            OdeError::StepSizeUnderflow { t, h } => OdeError::StepSizeUnderflow { t: t + dt, h },
            OdeError::NonFinite { t } => OdeError::NonFinite { t: t + dt },
            e => e,
        }
    }
}

/// A final step may exceed the nominal step by this fraction to land exactly on the end time
/// instead of leaving a sliver step.
const SNAP_FRACTION: f64 = 1e-9;
/// Steps shorter than this many ulps of the time scale are a step-size underflow.
const MIN_STEP_ULPS: f64 = 4.0;
/// Upper bound on the shrink ratio after a rejected RK45 step, so that retries always shrink
/// (whatever the [`StepControl`] values) and the retry loop terminates.
const MAX_REJECTION_RATIO: f64 = 0.9;

// Dormand–Prince 5(4) tableau (Hairer's `dopri5`).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Difference between the 5th- and 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense-output coefficients.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// A one-step integrator for `N`-dimensional systems holding all its stage buffers.
///
/// Nothing is allocated after construction. Besides whole-interval integration
/// ([`advance`](Self::advance)) it offers the step-and-report primitive used for event
/// location: [`attempt_step`](Self::attempt_step) takes one step and remembers it, and
/// [`state_at`](Self::state_at) evaluates the state anywhere inside that last step.
#[derive(Debug, Clone)]
pub struct Integrator<const N: usize> {
    method: Method,
    control: StepControl,
    k1: SVector<f64, N>,
    k2: SVector<f64, N>,
    k3: SVector<f64, N>,
    k4: SVector<f64, N>,
    k5: SVector<f64, N>,
    k6: SVector<f64, N>,
    k7: SVector<f64, N>,
    /// Stage argument.
    y: SVector<f64, N>,
    /// Candidate state at the end of the step being computed.
    y_new: SVector<f64, N>,
    t_start: f64,
    x_start: SVector<f64, N>,
    t_end: f64,
    x_end: SVector<f64, N>,
    /// Dense-output polynomial of the last RK45 step (Hairer's `rcont1..5`), formed on first
    /// use ([`state_at`](Self::state_at)).
    dense: [SVector<f64, N>; 5],
    /// The size of the last RK45 step taken under error control while its dense output is not
    /// formed yet; its first stage is then in `k7` (swapped with the FSAL derivative) and its
    /// other stages in `k3..k6`, `k1`.
    dense_pending: Option<f64>,
    /// RK45 step size proposed by the controller, kept across calls.
    h_next: Option<f64>,
    /// `k1` holds f(t_end, x_end) (first-same-as-last), valid within one public call only.
    fsal_valid: bool,
    /// States `controlled..N` are quadratures, with no stage states formed
    /// ([`set_quadratures_from`](Self::set_quadratures_from)); `N` (none) by default.
    controlled: usize,
    stats: StepStats,
}

impl<const N: usize> Integrator<N> {
    /// Creates an integrator using `method` and the default [`StepControl`].
    pub fn new(method: Method) -> Self {
        let z = SVector::zeros();
        Self {
            method,
            control: StepControl::default(),
            k1: z,
            k2: z,
            k3: z,
            k4: z,
            k5: z,
            k6: z,
            k7: z,
            y: z,
            y_new: z,
            t_start: 0.0,
            x_start: z,
            t_end: 0.0,
            x_end: z,
            dense: [z; 5],
            dense_pending: None,
            h_next: None,
            fsal_valid: false,
            controlled: N,
            stats: StepStats::default(),
        }
    }

    /// Declares the states `n..N` *quadratures* (`n` clamped to `1..=N`; the default `N`
    /// declares none): `qᵢ = ∫ fᵢ(t, x) dt` with integrands that do not depend on any
    /// quadrature, so **the system's derivative must not read states `n..N`**.
    ///
    /// RK45 then forms the inner stage states only for `0..n` (the quadratures' stage values
    /// would never be read); the results are bit-identical. The quadratures stay under error
    /// control (leaving them out, as SUNDIALS CVODES does by default, moved a launch cycle's
    /// energy balance from 4e-13 to 1.2e-8). Euler and RK4 are unaffected.
    pub fn set_quadratures_from(&mut self, n: usize) {
        self.controlled = n.clamp(N.min(1), N);
    }

    /// The index of the first quadrature ([`set_quadratures_from`](Self::set_quadratures_from);
    /// `N` when there is none).
    pub fn quadratures_from(&self) -> usize {
        self.controlled
    }

    /// The integration method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The RK45 step-size controller parameters.
    pub fn control(&self) -> StepControl {
        self.control
    }

    /// Cumulative step counters since construction.
    pub fn stats(&self) -> StepStats {
        self.stats
    }

    /// The RK45 step size the controller proposes for the next step, if any step was accepted.
    pub fn suggested_step(&self) -> Option<f64> {
        self.h_next
    }

    /// Start and end time `(t_start, t_end)` of the last step taken (both 0 before any step).
    pub fn last_step(&self) -> (f64, f64) {
        (self.t_start, self.t_end)
    }

    /// Forgets the RK45 step-size history (use after a discontinuity in the dynamics).
    pub fn reset(&mut self) {
        self.h_next = None;
        self.fsal_valid = false;
    }

    /// One step of size `h` from `(t, x)`, overwriting `x` with the state at `t + h`.
    ///
    /// Euler and RK4 take their ordinary fixed step; RK45 takes one Dormand–Prince step of
    /// size `h` without error control (the dense output of that step is still available).
    /// Non-finite inputs propagate into `x`. The step becomes the "last step" for
    /// [`state_at`](Self::state_at).
    pub fn step<S>(&mut self, sys: &S, t: f64, x: &mut SVector<f64, N>, h: f64)
    where
        S: OdeSystem<N> + ?Sized,
    {
        self.fsal_valid = false;
        self.dense_pending = None;
        if let Method::Rk45 { .. } = self.method {
            self.eval_k1(sys, t, x);
            self.dopri_stages(sys, t, x, h);
            self.dense = dense_coefficients(
                x,
                &self.y_new,
                h,
                [&self.k1, &self.k3, &self.k4, &self.k5, &self.k6, &self.k7],
            );
        } else {
            self.fixed_stages(sys, t, x, h);
        }
        self.accept(t, x, t + h);
    }

    /// Takes one accepted step from `(t, x)` of size at most `h_max`, never past `t_stop`, and
    /// returns the new time; `x` is overwritten with the state there.
    ///
    /// Euler and RK4 step by exactly `h_max`, or land exactly on `t_stop` when it is at most
    /// `h_max` away (up to a relative `1e-9` allowance that avoids sliver steps). RK45 starts
    /// from its last proposed step size (or an automatic initial guess), retries rejected
    /// attempts with smaller steps, and lands exactly on `t_stop` when it is reached. If
    /// `t == t_stop` nothing happens. Afterwards [`state_at`](Self::state_at) can evaluate
    /// the state anywhere inside `[t, returned time]`.
    pub fn attempt_step<S>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut SVector<f64, N>,
        h_max: f64,
        t_stop: f64,
    ) -> Result<f64, OdeError>
    where
        S: OdeSystem<N> + ?Sized,
    {
        self.fsal_valid = false;
        self.attempt(sys, t, x, h_max, t_stop)
    }

    /// The state at time `t` inside the last step, written to `out`.
    ///
    /// Euler and RK4 re-step from the start of the last step with the shorter step `t - t_start`
    /// (so `sys` must be the system that took the step); RK45 evaluates its 4th-order dense
    /// output without calling `sys`. The step's end points are returned exactly, and times
    /// outside the step are clamped to it. A NaN `t` yields a NaN state.
    pub fn state_at<S>(&mut self, sys: &S, t: f64, out: &mut SVector<f64, N>)
    where
        S: OdeSystem<N> + ?Sized,
    {
        if t >= self.t_end {
            *out = self.x_end;
        } else if t <= self.t_start {
            *out = self.x_start;
        } else if let Method::Rk45 { .. } = self.method {
            if let Some(h) = self.dense_pending.take() {
                // The first stage is in k7, the FSAL derivative (the last stage) in k1.
                self.dense = dense_coefficients(
                    &self.x_start,
                    &self.x_end,
                    h,
                    [&self.k7, &self.k3, &self.k4, &self.k5, &self.k6, &self.k1],
                );
            }
            let theta = (t - self.t_start) / (self.t_end - self.t_start);
            let [r1, r2, r3, r4, r5] = &self.dense;
            let s1 = 1.0 - theta;
            *out = r1 + (r2 + (r3 + (r4 + r5 * s1) * theta) * s1) * theta;
        } else {
            let x0 = self.x_start;
            self.fixed_stages(sys, self.t_start, &x0, t - self.t_start);
            *out = self.y_new;
        }
    }

    /// Integrates from `t0` to exactly `t1`, overwriting `x` with the state at `t1`.
    ///
    /// Fixed-step methods take steps of `h_max` and shorten the last one; RK45 adapts its step
    /// with `h ≤ h_max` (pass `f64::INFINITY` for no limit) and keeps its last proposed step
    /// size for the next call. The derivative is re-evaluated at the start of every call, so the
    /// system may change between calls (e.g. after a discrete event). Returns this call's
    /// step counts.
    pub fn advance<S>(
        &mut self,
        sys: &S,
        t0: f64,
        x: &mut SVector<f64, N>,
        t1: f64,
        h_max: f64,
    ) -> Result<StepStats, OdeError>
    where
        S: OdeSystem<N> + ?Sized,
    {
        check_arguments(t0, t1, h_max)?;
        let before = self.stats;
        self.fsal_valid = false;
        let mut t = t0;
        while t < t1 {
            t = self.attempt(sys, t, x, h_max, t1)?;
        }
        Ok(self.stats.since(before))
    }

    /// Forgets the cached first-same-as-last derivative.
    pub(crate) fn invalidate_derivative(&mut self) {
        self.fsal_valid = false;
    }

    /// `f(t, x)`, the first stage of the next [`attempt`](Self::attempt) from `(t, x)`: reused
    /// when it is the cached first-same-as-last derivative, otherwise evaluated and cached
    /// (the last step then becomes the empty step at `t`), so that the attempt does not
    /// evaluate it again.
    pub(crate) fn first_stage<S>(
        &mut self,
        sys: &S,
        t: f64,
        x: &SVector<f64, N>,
    ) -> &SVector<f64, N>
    where
        S: OdeSystem<N> + ?Sized,
    {
        if !(self.fsal_valid && t == self.t_end && *x == self.x_end) {
            self.eval_k1(sys, t, x);
            (self.t_start, self.t_end) = (t, t);
            (self.x_start, self.x_end) = (*x, *x);
            self.dense_pending = None;
            self.fsal_valid = true;
        }
        &self.k1
    }

    /// [`attempt_step`](Self::attempt_step) that may reuse the FSAL derivative of the previous
    /// step; callers must clear it (`invalidate_derivative`) whenever the system may have changed.
    pub(crate) fn attempt<S>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut SVector<f64, N>,
        h_max: f64,
        t_stop: f64,
    ) -> Result<f64, OdeError>
    where
        S: OdeSystem<N> + ?Sized,
    {
        check_arguments(t, t_stop, h_max)?;
        if t == t_stop {
            return Ok(t);
        }
        let h_min = MIN_STEP_ULPS * f64::EPSILON * t.abs().max(t_stop.abs());
        match self.method {
            Method::Rk45 { rtol, atol } => {
                self.attempt_dopri(sys, t, x, h_max, t_stop, h_min, rtol, atol)
            }
            Method::Euler | Method::Rk4 => {
                let (h, t_new, landing) = clip_step(t, h_max, t_stop);
                if !landing && h <= h_min {
                    return Err(OdeError::StepSizeUnderflow { t, h });
                }
                self.fixed_stages(sys, t, x, h);
                self.accept(t, x, t_new);
                Ok(t_new)
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn attempt_dopri<S>(
        &mut self,
        sys: &S,
        t: f64,
        x: &mut SVector<f64, N>,
        h_max: f64,
        t_stop: f64,
        h_min: f64,
        rtol: f64,
        atol: f64,
    ) -> Result<f64, OdeError>
    where
        S: OdeSystem<N> + ?Sized,
    {
        let tolerances_ok =
            rtol >= 0.0 && atol >= 0.0 && rtol + atol > 0.0 && (rtol + atol).is_finite();
        if !tolerances_ok {
            return Err(OdeError::InvalidTolerance { rtol, atol });
        }
        if !(self.fsal_valid && t == self.t_end && *x == self.x_end) {
            self.eval_k1(sys, t, x);
        }
        if !all_finite(x) || !all_finite(&self.k1) {
            self.forget_last_step(t, x);
            return Err(OdeError::NonFinite { t });
        }
        let c = self.control;
        let h_cap = h_max.min(t_stop - t);
        let mut h = match self.h_next {
            Some(h) => h.min(h_max),
            None => self.initial_step(sys, t, x, h_cap, rtol, atol),
        };
        let mut rejected = false;
        loop {
            let (h_step, t_new, landing) = clip_step(t, h, t_stop);
            if !(landing || h_step > h_min) {
                self.forget_last_step(t, x);
                return Err(OdeError::StepSizeUnderflow { t, h: h_step });
            }
            self.dopri_stages(sys, t, x, h_step);
            let err = self.error_norm(x, h_step, rtol, atol);
            if err <= 1.0 {
                let mut fac = if err == 0.0 {
                    c.fac_max
                } else {
                    (c.safety * err.powf(-0.2)).max(c.fac_min).min(c.fac_max)
                };
                if rejected {
                    fac = fac.min(1.0);
                }
                // A step shortened to land on t_stop says nothing against the longer proposal.
                let proposal = if landing {
                    (h_step * fac).max(h)
                } else {
                    h_step * fac
                };
                self.h_next = Some(proposal);
                self.accept(t, x, t_new);
                // FSAL: k1 = f(t_new, x_new); the old first stage waits in k7 for the dense
                // output, which most steps never need.
                std::mem::swap(&mut self.k1, &mut self.k7);
                self.dense_pending = Some(h_step);
                self.fsal_valid = true;
                return Ok(t_new);
            }
            // Rejected (a NaN error norm, e.g. from overflow in the stages, shrinks the most).
            self.stats.rejected += 1;
            rejected = true;
            let fac = if err.is_finite() {
                (c.safety * err.powf(-0.2)).max(c.fac_min)
            } else {
                c.fac_min
            };
            h = h_step * fac.min(MAX_REJECTION_RATIO);
        }
    }

    /// Hairer's starting step-size heuristic; uses `k1 = f(t, x)` and clobbers `k2`, `y`.
    fn initial_step<S>(
        &mut self,
        sys: &S,
        t: f64,
        x: &SVector<f64, N>,
        h_cap: f64,
        rtol: f64,
        atol: f64,
    ) -> f64
    where
        S: OdeSystem<N> + ?Sized,
    {
        let scale = |i: usize| atol + rtol * x[i].abs();
        let m = N;
        let d0 = rms(m, |i| x[i] / scale(i));
        let d1 = rms(m, |i| self.k1[i] / scale(i));
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6 * h_cap
        } else {
            (0.01 * d0 / d1).min(h_cap)
        };
        self.y = x + self.k1 * h0;
        sys.derivative(t + h0, &self.y, &mut self.k2);
        self.stats.evaluations += 1;
        let d2 = rms(m, |i| (self.k2[i] - self.k1[i]) / scale(i)) / h0;
        let dmax = d1.max(d2);
        let h1 = if dmax <= 1e-15 {
            // Neither the state nor its derivative changes measurably (a system at rest):
            // try the whole step; the error control rejects it if that was wrong. (Hairer's
            // `max(1e-6, h0·1e-3)` here costs a ladder of tiny steps at every rest.)
            h_cap
        } else {
            (0.01 / dmax).powf(0.2)
        };
        let h = (100.0 * h0).min(h1).min(h_cap);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            h_cap
        }
    }

    fn eval_k1<S>(&mut self, sys: &S, t: f64, x: &SVector<f64, N>)
    where
        S: OdeSystem<N> + ?Sized,
    {
        sys.derivative(t, x, &mut self.k1);
        self.stats.evaluations += 1;
    }

    /// Euler or RK4 step of size `h` from `(t, x)` into `y_new`.
    fn fixed_stages<S>(&mut self, sys: &S, t: f64, x: &SVector<f64, N>, h: f64)
    where
        S: OdeSystem<N> + ?Sized,
    {
        self.eval_k1(sys, t, x);
        if self.method == Method::Euler {
            self.y_new = x + self.k1 * h;
            return;
        }
        let half = 0.5 * h;
        self.y = x + self.k1 * half;
        sys.derivative(t + half, &self.y, &mut self.k2);
        self.y = x + self.k2 * half;
        sys.derivative(t + half, &self.y, &mut self.k3);
        self.y = x + self.k3 * h;
        sys.derivative(t + h, &self.y, &mut self.k4);
        self.stats.evaluations += 3;
        self.y_new = x + (self.k1 + (self.k2 + self.k3) * 2.0 + self.k4) * (h / 6.0);
    }

    /// Dormand–Prince stages 2..7 of size `h` from `(t, x)` given `k1`; the 5th-order result
    /// goes to `y_new` and `k7 = f(t + h, y_new)`.
    fn dopri_stages<S>(&mut self, sys: &S, t: f64, x: &SVector<f64, N>, h: f64)
    where
        S: OdeSystem<N> + ?Sized,
    {
        // Stage states for the non-quadrature states `0..q` only (the derivative does not read
        // the others), element by element with the operations, and their order, of the
        // vector expressions `x + (k1·a₁ + k2·a₂ + …)·h` (bit-identical).
        let q = self.controlled;
        let x0 = &x.as_slice()[..q];
        {
            let (y, k1) = (&mut self.y.as_mut_slice()[..q], &self.k1.as_slice()[..q]);
            for i in 0..q {
                y[i] = x0[i] + k1[i] * (A21 * h);
            }
        }
        sys.derivative(t + C2 * h, &self.y, &mut self.k2);
        {
            let y = &mut self.y.as_mut_slice()[..q];
            let (k1, k2) = (&self.k1.as_slice()[..q], &self.k2.as_slice()[..q]);
            for i in 0..q {
                y[i] = x0[i] + (k1[i] * A31 + k2[i] * A32) * h;
            }
        }
        sys.derivative(t + C3 * h, &self.y, &mut self.k3);
        {
            let y = &mut self.y.as_mut_slice()[..q];
            let (k1, k2) = (&self.k1.as_slice()[..q], &self.k2.as_slice()[..q]);
            let k3 = &self.k3.as_slice()[..q];
            for i in 0..q {
                y[i] = x0[i] + (k1[i] * A41 + k2[i] * A42 + k3[i] * A43) * h;
            }
        }
        sys.derivative(t + C4 * h, &self.y, &mut self.k4);
        {
            let y = &mut self.y.as_mut_slice()[..q];
            let (k1, k2) = (&self.k1.as_slice()[..q], &self.k2.as_slice()[..q]);
            let (k3, k4) = (&self.k3.as_slice()[..q], &self.k4.as_slice()[..q]);
            for i in 0..q {
                y[i] = x0[i] + (k1[i] * A51 + k2[i] * A52 + k3[i] * A53 + k4[i] * A54) * h;
            }
        }
        sys.derivative(t + C5 * h, &self.y, &mut self.k5);
        {
            let y = &mut self.y.as_mut_slice()[..q];
            let (k1, k2) = (&self.k1.as_slice()[..q], &self.k2.as_slice()[..q]);
            let (k3, k4) = (&self.k3.as_slice()[..q], &self.k4.as_slice()[..q]);
            let k5 = &self.k5.as_slice()[..q];
            for i in 0..q {
                y[i] = x0[i]
                    + (k1[i] * A61 + k2[i] * A62 + k3[i] * A63 + k4[i] * A64 + k5[i] * A65) * h;
            }
        }
        sys.derivative(t + h, &self.y, &mut self.k6);
        self.y_new =
            x + (self.k1 * A71 + self.k3 * A73 + self.k4 * A74 + self.k5 * A75 + self.k6 * A76) * h;
        sys.derivative(t + h, &self.y_new, &mut self.k7);
        self.stats.evaluations += 6;
    }

    /// RMS of the embedded error estimate scaled by `atol + rtol·max(|x|, |y_new|)`.
    fn error_norm(&self, x: &SVector<f64, N>, h: f64, rtol: f64, atol: f64) -> f64 {
        rms(N, |i| {
            let e = h
                * (E1 * self.k1[i]
                    + E3 * self.k3[i]
                    + E4 * self.k4[i]
                    + E5 * self.k5[i]
                    + E6 * self.k6[i]
                    + E7 * self.k7[i]);
            e / (atol + rtol * x[i].abs().max(self.y_new[i].abs()))
        })
    }

    /// Makes the last step the empty step at `(t, x)` (after a failed attempt, whose stages
    /// overwrote those of the step before).
    fn forget_last_step(&mut self, t: f64, x: &SVector<f64, N>) {
        (self.t_start, self.t_end) = (t, t);
        (self.x_start, self.x_end) = (*x, *x);
        self.dense_pending = None;
    }

    /// Records the step `(t, x) → (t_new, y_new)` and moves `x` to its end.
    fn accept(&mut self, t: f64, x: &mut SVector<f64, N>, t_new: f64) {
        self.t_start = t;
        self.x_start = *x;
        self.t_end = t_new;
        self.x_end = self.y_new;
        *x = self.y_new;
        self.stats.accepted += 1;
    }
}

impl<const N: usize> Default for Integrator<N> {
    fn default() -> Self {
        Self::new(Method::default())
    }
}

/// Continuous-extension coefficients (Hairer's `rcont1..5`) of the Dormand–Prince step
/// `x0 → x1` of size `h` with stages `[k1, k3, k4, k5, k6, k7]`.
fn dense_coefficients<const N: usize>(
    x0: &SVector<f64, N>,
    x1: &SVector<f64, N>,
    h: f64,
    [k1, k3, k4, k5, k6, k7]: [&SVector<f64, N>; 6],
) -> [SVector<f64, N>; 5] {
    let dy = x1 - x0;
    let bspl = k1 * h - dy;
    let r5 = (k1 * D1 + k3 * D3 + k4 * D4 + k5 * D5 + k6 * D6 + k7 * D7) * h;
    [*x0, dy, bspl, dy - k7 * h - bspl, r5]
}

/// Validates a forward interval and a positive maximum step.
fn check_arguments(t0: f64, t1: f64, h_max: f64) -> Result<(), OdeError> {
    if !(t0.is_finite() && t1.is_finite() && t0 <= t1) {
        return Err(OdeError::InvalidInterval { t0, t1 });
    }
    if h_max.is_nan() || h_max <= 0.0 {
        return Err(OdeError::InvalidStepSize { h: h_max });
    }
    Ok(())
}

/// Step `(h, t_new, landing)` of nominal size `h` from `t`, landing exactly on `t_stop` when it
/// is within `h` (plus the snap allowance).
pub(super) fn clip_step(t: f64, h: f64, t_stop: f64) -> (f64, f64, bool) {
    if t_stop - t <= h * (1.0 + SNAP_FRACTION) {
        (t_stop - t, t_stop, true)
    } else {
        (h, t + h, false)
    }
}

fn all_finite<const N: usize>(x: &SVector<f64, N>) -> bool {
    x.iter().all(|v| v.is_finite())
}

/// Root mean square of `f(i)` over `i in 0..n` (0 for `n == 0`).
fn rms(n: usize, f: impl Fn(usize) -> f64) -> f64 {
    let sum: f64 = (0..n).map(|i| f(i).powi(2)).sum();
    (sum / n.max(1) as f64).sqrt()
}

#[cfg(test)]
#[path = "integrator_tests.rs"]
mod tests;
