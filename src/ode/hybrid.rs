//! The hybrid atomic wrapper: a continuous system `ẋ = f(t, x, u)` with located state events,
//! run as a Parallel-DEVS [`Atomic`] model.
//!
//! A [`ContinuousSystem`] describes the dynamics, its zero-crossing functions `gᵢ(t, x, u)`,
//! what an input or a state event does, and what it outputs. [`Hybrid`] owns one such system,
//! its state `x`, an [`Integrator`] and an [`EventLocator`], and turns them into DEVS
//! transitions (the full semantics, with a timeline, are in `docs/ARCHITECTURE.md` §8):
//!
//! * **Look-ahead.** After every transition the wrapper integrates a *copy* of the state from
//!   the last transition towards the earliest of: the next sample instant, the horizon
//!   (`horizon_steps · h_max_s` ahead) and the first state event, with steps `≤ h_max_s`. The
//!   end state is cached: `ta` returns its time, `λ` outputs it, and `δint` just adopts it (the
//!   trajectory is never integrated twice along the internal-event path). Euler and RK4 steps are
//!   the arithmetic of [`Integrator::step`] on local variables (bit-identical, but kept in
//!   registers); RK45 runs [`EventLocator::advance`]. With no zero-crossing function (`G == 0`)
//!   and no sampling the model is passive and integrates only when input arrives.
//! * **Inputs.** `δext` at elapsed `e` first integrates `x` from the last transition over `e`
//!   (the look-ahead is discarded), then calls [`ContinuousSystem::on_input`]: the new input acts
//!   from the input instant on. A state event this re-integration finds at or before the input
//!   time (possible only inside the location tolerance of the predicted event, which the kernel
//!   would otherwise have fired first) is handled before the input, and its output is emitted at
//!   the input instant by a zero-time internal transition, so no event is ever lost.
//! * **Confluence.** An input arriving exactly at a predicted event or sample (`δcon`): `λ` has
//!   already emitted the event/sample of the pre-input state; the event is handled, then the input
//!   is applied.
//! * **State events** end the segment at the located time (the right end of the final bracket,
//!   just past the surface): `λ` emits the located state, `δint` calls
//!   [`ContinuousSystem::on_state_event`], and the next look-ahead continues from there, so a
//!   second crossing inside the same step is found next, in order.
//! * **Samples** are at `k · sample_period_s` for `k = 0, 1, 2, …` measured from t = 0 (exact
//!   picosecond multiples), independent of inputs and events, so equally configured models sample
//!   at the same instants.
//!
//! Time: the kernel's exact [`Time`] of the last transition is kept, and the continuous clock is
//! `τ`, `f64` seconds since that transition (the derivative sees `t = t_last.as_secs() + τ`).
//! Sample and horizon instants are exact tick counts that the integrator lands on exactly; a
//! located event at `τₑ` is scheduled at the nearest picosecond (`Duration::from_secs(τₑ)`), and
//! the state adopted there is the located state at `τₑ`. The difference (≤ 0.5 ps) never
//! accumulates: every segment restarts its clock at 0 from an exact `Time`.

use nalgebra::SVector;
use thiserror::Error;

use super::integrator::clip_step;
use super::{
    Crossing, CrossingDirection, EventLocator, Integrator, Method, OdeError, OdeSystem, StepStats,
};
use super::{DEFAULT_EVENT_TOLERANCE_S, DEFAULT_MAX_EVENT_ITERATIONS};
use crate::devs::{Atomic, Bag, Duration, Message, ModelError, Outbox, PortDecl, Time};

/// Implements [`Atomic`] for a newtype around a [`Hybrid`] model by forwarding every call to
/// its field: `forward_atomic!(Battery, hy, Msg);`.
#[macro_export]
macro_rules! forward_atomic {
    ($ty:ty, $field:ident, $msg:ty) => {
        impl $crate::devs::Atomic for $ty {
            type Msg = $msg;
            fn input_ports(&self) -> &[$crate::devs::PortDecl] {
                self.$field.input_ports()
            }
            fn output_ports(&self) -> &[$crate::devs::PortDecl] {
                self.$field.output_ports()
            }
            fn ta(&self) -> $crate::devs::Duration {
                self.$field.ta()
            }
            fn delta_int(&mut self) -> Result<(), $crate::devs::ModelError> {
                self.$field.delta_int()
            }
            fn delta_ext(
                &mut self,
                e: $crate::devs::Duration,
                bag: $crate::devs::Bag<'_, $msg>,
            ) -> Result<(), $crate::devs::ModelError> {
                self.$field.delta_ext(e, bag)
            }
            fn delta_con(
                &mut self,
                bag: $crate::devs::Bag<'_, $msg>,
            ) -> Result<(), $crate::devs::ModelError> {
                self.$field.delta_con(bag)
            }
            fn lambda(&self, out: &mut $crate::devs::Outbox<'_, $msg>) {
                self.$field.lambda(out)
            }
            fn settles(&self) -> bool {
                self.$field.settles()
            }
            fn settle(&mut self) -> Result<(), $crate::devs::ModelError> {
                self.$field.settle()
            }
        }
    };
}

/// Why [`ContinuousSystem::output`] is called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputReason<const G: usize> {
    /// A sample instant `k · sample_period_s`.
    Sample,
    /// A located state event; `fired[i]` is true for each zero-crossing function that crossed.
    /// The state is the located one, before [`ContinuousSystem::on_state_event`] runs.
    StateEvent([bool; G]),
    /// Right after an input was applied (only with [`HybridConfig::output_on_input`]).
    Input,
}

/// A continuous system `ẋ = f(t, x, u)` with `N` states and `G` zero-crossing functions, to be
/// wrapped in a [`Hybrid`] model. Time `t` is in seconds; the input `u` lives in `self` and is
/// held constant between events. Implementations must not allocate in `derivative` and
/// `zero_crossings` (they run inside the integration loop).
pub trait ContinuousSystem<const N: usize, const G: usize>: 'static {
    /// Message type of the simulation.
    type Msg: Message;

    /// Input ports (default: none).
    fn input_ports(&self) -> &[PortDecl] {
        &[]
    }
    /// Output ports.
    fn output_ports(&self) -> &[PortDecl];

    /// Writes `ẋ` at time `t` \[s\] for state `x` (per second) into `dx`.
    fn derivative(&self, t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>);

    /// Writes the zero-crossing functions `gᵢ(t, x, u)` into `g`; a sign change along the
    /// trajectory, in the direction of [`directions`](Self::directions)`()[i]`, is a state event.
    /// A sign change caused by an input or a reset is not an event (handle it in the callback).
    fn zero_crossings(&self, _t: f64, _x: &SVector<f64, N>, _g: &mut SVector<f64, G>) {}

    /// Direction of each zero-crossing function (default: [`CrossingDirection::Either`]). Read once,
    /// when
    /// the [`Hybrid`] model is built.
    fn directions(&self) -> [CrossingDirection; G] {
        [CrossingDirection::Either; G]
    }

    /// Which zero-crossing surfaces are kinks of the current dynamics (a force law that
    /// changes there), to be stepped towards with [`HybridConfig::anticipate_crossings`]
    /// ([`EventLocator::anticipate`]); default all. Read at the start of every integration
    /// (the system does not change between its transitions).
    fn kinks(&self) -> [bool; G] {
        [true; G]
    }

    /// Applies the inputs in `bag`, which arrived at `t` \[s\] when the state was `x`; may also
    /// reset `x` (a kick, say).
    fn on_input(&mut self, _t: f64, _x: &mut SVector<f64, N>, _bag: Bag<'_, Self::Msg>) {}

    /// With [`HybridConfig::output_on_input`]: whether the input just applied calls for an
    /// [`OutputReason::Input`] output (default true). Returning false when that output would
    /// be empty saves the zero-time internal transition that carries it.
    fn output_after_input(&self) -> bool {
        true
    }

    /// Handles the state event located at `t` \[s\] (`x` is the located state, just past the
    /// surface): reverse a velocity, switch a mode, … `fired[i]` tells which functions crossed.
    fn on_state_event(&mut self, _t: f64, _x: &mut SVector<f64, N>, _fired: &[bool; G]) {}

    /// The name of state `i` (with its unit), for the error of a run whose state turned
    /// NaN or infinite (default: empty, the error gives the index alone).
    fn state_name(&self, _i: usize) -> &'static str {
        ""
    }

    /// Emits outputs for state `x` at `t` \[s\]; see [`OutputReason`]. When one instant is both a
    /// state event and a sample, this is called for the event first, then for the sample.
    fn output(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        reason: OutputReason<G>,
        out: &mut Outbox<'_, Self::Msg>,
    );
}

/// Configuration of a [`Hybrid`] model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HybridConfig {
    /// Integration method (default [`Method::Rk4`]).
    pub method: Method,
    /// Maximum (for Euler and RK4: nominal) step \[s\], default 1e-3 s.
    pub h_max_s: f64,
    /// Output sample period \[s\]: samples at `k · period` from t = 0, `k = 0, 1, …` (default none).
    pub sample_period_s: Option<f64>,
    /// Width of the final bracket around a located state event \[s\] (default
    /// [`DEFAULT_EVENT_TOLERANCE_S`] = 1e-9 s).
    pub event_tolerance_s: f64,
    /// Emit an [`OutputReason::Input`] output at the instant of every input (default false) for
    /// which [`ContinuousSystem::output_after_input`] holds.
    pub output_on_input: bool,
    /// The look-ahead stops after at most `horizon_steps · h_max_s` (default 100), bounding the
    /// work discarded when an input arrives; reaching the horizon is a silent internal transition.
    pub horizon_steps: u32,
    /// States `n..N` are quadratures, which the derivative must not read: RK45 forms no
    /// inner stage states for them ([`Integrator::set_quadratures_from`]; bit-identical;
    /// default `None`: no quadratures).
    pub quadratures_from: Option<usize>,
    /// RK45 steps towards the predicted crossings of the [kinks](ContinuousSystem::kinks),
    /// ending just past them ([`EventLocator::anticipate`]; default false). Euler and RK4 take
    /// their fixed steps regardless.
    pub anticipate_crossings: bool,
}

impl Default for HybridConfig {
    fn default() -> Self {
        Self {
            method: Method::Rk4,
            h_max_s: 1e-3,
            sample_period_s: None,
            event_tolerance_s: DEFAULT_EVENT_TOLERANCE_S,
            output_on_input: false,
            horizon_steps: 100,
            quadratures_from: None,
            anticipate_crossings: false,
        }
    }
}

/// Why a [`Hybrid`] model could not be built, or could not go on integrating during a run.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum HybridError {
    /// `h_max_s` is not a number of picoseconds the scheduler can hold (≥ 1 ps, finite,
    /// within its horizon of about 213 days).
    #[error("invalid maximum step {0} s: must be at least 1 ps and within the scheduler horizon (about 213 days)")]
    Step(f64),
    /// The sample period is not a number of picoseconds the scheduler can hold.
    #[error("invalid sample period {0} s: must be at least 1 ps and within the scheduler horizon (about 213 days)")]
    SamplePeriod(f64),
    /// The event tolerance is not positive and finite.
    #[error("invalid event tolerance {0} s: must be positive and finite")]
    Tolerance(f64),
    /// `horizon_steps` is zero.
    #[error("horizon_steps must be at least 1")]
    Horizon,
    /// The first look-ahead failed (e.g. invalid RK45 tolerances).
    #[error("integration failed: {0}")]
    Ode(OdeError),
    /// Integration failed during the run (a step-size underflow, a non-finite state): the
    /// error a [`Hybrid`] transition returns to the kernel.
    #[error("integration from t = {from} failed: {error}{}", state.map(|(i, name)| if name.is_empty() { format!(" (state {i})") } else { format!(" (state {i}, {name})") }).unwrap_or_default())]
    Integration {
        /// The last transition, where the failed integration started.
        from: Time,
        /// What went wrong (times in seconds since t = 0).
        error: OdeError,
        /// The index and [name](ContinuousSystem::state_name) of the first non-finite state,
        /// when the failure is a non-finite state.
        state: Option<(usize, &'static str)>,
    },
}

/// Quoted in the message, so not also a `source()`: each message once.
impl From<OdeError> for HybridError {
    fn from(e: OdeError) -> Self {
        HybridError::Ode(e)
    }
}

/// Counters of a [`Hybrid`] model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct HybridStats {
    /// Look-ahead integrations (at most one per instant at which the model made a transition).
    pub look_aheads: u64,
    /// State events handled.
    pub state_events: u64,
    /// Samples emitted.
    pub samples: u64,
    /// Inputs applied (`δext` and `δcon`).
    pub inputs: u64,
    /// Integration steps and derivative evaluations (look-ahead, re-integration over inputs' elapsed
    /// times, and in-step evaluations during event location).
    pub steps: StepStats,
}

/// The system seen by the integrator, in local time `τ` \[s since the last transition\].
struct Local<'a, S, const G: usize> {
    sys: &'a S,
    t0: f64,
}

impl<S, const N: usize, const G: usize> OdeSystem<N> for Local<'_, S, G>
where
    S: ContinuousSystem<N, G>,
{
    #[inline]
    fn derivative(&self, tau: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        self.sys.derivative(self.t0 + tau, x, dx);
    }
}

/// The cached result of the look-ahead: the next internal event.
#[derive(Debug, Clone, Copy)]
struct Next<const N: usize, const G: usize> {
    /// Time advance from the last transition \[ps\].
    ta: Duration,
    /// Local time of `x` \[s\]: `ta` exactly for samples and horizons, the located time for events.
    tau: f64,
    /// State at `tau`.
    x: SVector<f64, N>,
    /// The event is a sample instant.
    sample: bool,
    /// The event is a located state event with these functions fired.
    event: Option<[bool; G]>,
}

/// Outputs owed at the current instant by a zero-time internal transition (after an input).
#[derive(Debug, Clone, Copy)]
struct Pending<const N: usize, const G: usize> {
    /// An `Input` output is owed.
    input: bool,
    /// A state event found while integrating over an input's elapsed time: `(t \[s\], x, fired)`.
    event: Option<(f64, SVector<f64, N>, [bool; G])>,
}

impl<const N: usize, const G: usize> Pending<N, G> {
    const NONE: Self = Pending {
        input: false,
        event: None,
    };
    /// Some output is owed at this instant.
    fn active(&self) -> bool {
        self.input || self.event.is_some()
    }
}

/// A [`ContinuousSystem`] as a DEVS atomic model; see the module docs for the semantics.
pub struct Hybrid<S, const N: usize, const G: usize> {
    sys: S,
    /// State at `t_last`.
    x: SVector<f64, N>,
    /// Exact time of the last transition, and the same in seconds.
    t_last: Time,
    t_last_s: f64,
    config: HybridConfig,
    /// The RK45 integrator (Euler and RK4 steps are taken by [`fixed_step`]).
    integrator: Integrator<N>,
    locator: EventLocator<G>,
    /// Sample period \[ps\] (`None` without sampling).
    period: Option<Duration>,
    /// Horizon \[ps\] (`INFINITY` when passive).
    horizon: Duration,
    /// The next sample instant not yet emitted (`INFINITY` without sampling).
    next_sample: Time,
    next: Next<N, G>,
    /// `next` is out of date: a transition happened and the look-ahead waits for
    /// [`Atomic::settle`] at the end of the instant.
    stale: bool,
    pending: Pending<N, G>,
    stats: HybridStats,
}

/// One Euler or classic RK4 step of size `h` from `(t, x)`: the arithmetic of
/// [`Integrator::step`], operation for operation (a unit test checks the results are
/// bit-identical), but on locals, so the look-ahead loop keeps the stages in registers whatever
/// the inliner decides about `Integrator::step`.
#[inline(always)]
fn fixed_step<S: OdeSystem<N>, const N: usize>(
    euler: bool,
    sys: &S,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let mut k1 = SVector::zeros();
    sys.derivative(t, x, &mut k1);
    if euler {
        return SVector::from_fn(|i, _| x[i] + k1[i] * h);
    }
    let (mut k2, mut k3, mut k4) = (SVector::zeros(), SVector::zeros(), SVector::zeros());
    let half = 0.5 * h;
    // Element by element, with the same operations in the same order as nalgebra's vector
    // expressions (bit-identical results). The vector form returned a wrong position component
    // for the Wheels' 10-state system in release builds only (rustc 1.95; the coast-down,
    // road and driver tests pinned it); this form is correct in both profiles.
    sys.derivative(
        t + half,
        &SVector::from_fn(|i, _| x[i] + k1[i] * half),
        &mut k2,
    );
    sys.derivative(
        t + half,
        &SVector::from_fn(|i, _| x[i] + k2[i] * half),
        &mut k3,
    );
    sys.derivative(t + h, &SVector::from_fn(|i, _| x[i] + k3[i] * h), &mut k4);
    let sixth = h / 6.0;
    SVector::from_fn(|i, _| x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth)
}

/// Integrates `x` from local time `tau` \[s\] towards `tau_end` with steps `≤ h_max`, stopping at
/// the earliest state event; returns the time reached and the event, and adds to `stats`.
///
/// Euler and RK4 run a lean version of [`EventLocator::advance`]: fixed steps of `h_max` (the
/// last one shortened to land on `tau_end`), `g` checked after each step, and the locator called
/// only for a step in which a crossing was detected (in-step states are re-stepped from the
/// step's start, as [`Integrator::state_at`] does). RK45 goes through `EventLocator::advance`.
#[allow(clippy::too_many_arguments)]
fn advance<S, const N: usize, const G: usize>(
    integ: &mut Integrator<N>,
    locator: &EventLocator<G>,
    sys: &S,
    t0: f64,
    mut tau: f64,
    x: &mut SVector<f64, N>,
    tau_end: f64,
    h_max: f64,
    stats: &mut StepStats,
) -> Result<(f64, Option<Crossing<G>>), OdeError>
where
    S: ContinuousSystem<N, G>,
{
    let local = Local::<S, G> { sys, t0 };
    let euler = match integ.method() {
        Method::Euler => true,
        Method::Rk4 => false,
        Method::Rk45 { .. } => {
            let g = |tau: f64, x: &SVector<f64, N>, g: &mut SVector<f64, G>| {
                sys.zero_crossings(t0 + tau, x, g)
            };
            // The anticipated crossings: the configured ones that are kinks now.
            let mut locator = *locator;
            if locator.anticipate.contains(&true) {
                let kinks = sys.kinks();
                locator.anticipate = std::array::from_fn(|i| locator.anticipate[i] && kinks[i]);
            }
            let adv = locator.advance(integ, &local, g, tau, x, tau_end, h_max)?;
            stats.accepted += adv.stats.accepted;
            stats.rejected += adv.stats.rejected;
            stats.evaluations += adv.stats.evaluations;
            return Ok((adv.t, adv.event));
        }
    };
    let evals_per_step = if euler { 1 } else { 4 };
    let (mut g0, mut g1) = (SVector::<f64, G>::zeros(), SVector::<f64, G>::zeros());
    if G > 0 {
        sys.zero_crossings(t0 + tau, x, &mut g0);
    }
    // `CrossingDirection::crosses` without branches on the (loop-invariant) directions, which would
    // otherwise be unswitched into one copy of the loop per direction.
    let rising = locator.directions.map(|d| d != CrossingDirection::Falling);
    let falling = locator.directions.map(|d| d != CrossingDirection::Rising);
    let (mut tau_prev, mut x_prev) = (tau, *x);
    let mut steps = 0;
    let mut crossed = false;
    while tau < tau_end && !crossed {
        (tau_prev, x_prev) = (tau, *x);
        // The integrator's landing rule: the last step lands exactly on tau_end.
        let (h, tau_new, _) = clip_step(tau, h_max, tau_end);
        *x = fixed_step(euler, &local, tau, x, h);
        tau = tau_new;
        steps += 1;
        if G > 0 {
            sys.zero_crossings(t0 + tau, x, &mut g1);
            crossed = (0..G).any(|i| {
                (rising[i] & (g0[i] < 0.0) & (g1[i] >= 0.0))
                    | (falling[i] & (g0[i] > 0.0) & (g1[i] <= 0.0))
            });
            g0 = if crossed { g0 } else { g1 };
        }
    }
    stats.accepted += steps;
    stats.evaluations += steps * evals_per_step;
    if !crossed {
        return Ok((tau, None));
    }
    let mut restep = |tm: f64| {
        stats.evaluations += evals_per_step;
        fixed_step(euler, &local, tau_prev, &x_prev, tm - tau_prev)
    };
    // `locate` finds a crossing wherever `crossed` saw one (the same sign test).
    let Some(c) = locator.locate(tau_prev, &g0, tau, &g1, |tm, out| {
        sys.zero_crossings(t0 + tm, &restep(tm), out)
    }) else {
        return Ok((tau, None));
    };
    if c.t < tau {
        *x = restep(c.t);
    }
    Ok((c.t, Some(c)))
}

/// `Ok` when every component of `x` is finite: the fixed-step methods let NaN and ∞ through,
/// and a non-finite state must stop the run rather than reach an output.
fn finite<const N: usize>(x: &SVector<f64, N>, tau: f64) -> Result<(), OdeError> {
    if x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(OdeError::NonFinite { t: tau })
    }
}

/// The integrator `config` asks for: its method and quadratures.
fn new_integrator<const N: usize>(config: &HybridConfig) -> Integrator<N> {
    let mut integ = Integrator::new(config.method);
    if let Some(n) = config.quadratures_from {
        integ.set_quadratures_from(n);
    }
    integ
}

fn positive_ticks(secs: f64) -> Option<Duration> {
    if secs.is_finite() && secs > 0.0 {
        Duration::from_secs(secs).ok().filter(|d| d.ticks() > 0)
    } else {
        None
    }
}

impl<S, const N: usize, const G: usize> Hybrid<S, N, G>
where
    S: ContinuousSystem<N, G>,
{
    /// A model starting at t = 0 in state `x0`. With sampling, the first sample (of `x0`) is at
    /// t = 0. Fails on an invalid configuration or if the first look-ahead fails.
    pub fn new(sys: S, x0: SVector<f64, N>, config: HybridConfig) -> Result<Self, HybridError> {
        let h = positive_ticks(config.h_max_s).ok_or(HybridError::Step(config.h_max_s))?;
        let period = match config.sample_period_s {
            Some(p) => Some(positive_ticks(p).ok_or(HybridError::SamplePeriod(p))?),
            None => None,
        };
        let tol = config.event_tolerance_s;
        if !(tol.is_finite() && tol > 0.0) {
            return Err(HybridError::Tolerance(tol));
        }
        if config.horizon_steps == 0 {
            return Err(HybridError::Horizon);
        }
        let horizon = if G == 0 && period.is_none() {
            Duration::INFINITY
        } else {
            Duration::from_ticks(h.ticks().saturating_mul(u64::from(config.horizon_steps)))
        };
        let locator = EventLocator {
            directions: sys.directions(),
            tolerance: tol,
            max_iterations: DEFAULT_MAX_EVENT_ITERATIONS,
            anticipate: [config.anticipate_crossings; G],
        };
        let mut model = Hybrid {
            sys,
            x: x0,
            t_last: Time::ZERO,
            t_last_s: 0.0,
            config,
            integrator: new_integrator(&config),
            locator,
            period,
            horizon,
            next_sample: if period.is_some() {
                Time::ZERO
            } else {
                Time::INFINITY
            },
            next: Next {
                ta: Duration::INFINITY,
                tau: f64::INFINITY,
                x: x0,
                sample: false,
                event: None,
            },
            stale: false,
            pending: Pending::NONE,
            stats: HybridStats::default(),
        };
        model.look_ahead()?;
        Ok(model)
    }

    /// The wrapped system.
    pub fn system(&self) -> &S {
        &self.sys
    }
    /// The state at [`last_time`](Self::last_time).
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }
    /// Exact time of the last transition.
    pub fn last_time(&self) -> Time {
        self.t_last
    }
    /// The state at `t` (at or after [`last_time`](Self::last_time)), integrated on a copy
    /// with the model's method and maximum step, inputs held; the model is unchanged. This is
    /// what recorders and ledgers read between transitions. A state event on the way is not
    /// handled here: before it, the kernel has already fired it as an internal transition.
    pub fn state_at(&self, t: Time) -> Result<SVector<f64, N>, OdeError> {
        let mut x = self.x;
        if t <= self.t_last {
            return Ok(x);
        }
        let local = Local::<S, G> {
            sys: &self.sys,
            t0: self.t_last_s,
        };
        let mut integ = new_integrator::<N>(&self.config);
        integ.advance(
            &local,
            0.0,
            &mut x,
            t.since(self.t_last).as_secs(),
            self.config.h_max_s,
        )?;
        Ok(x)
    }
    /// The configuration.
    pub fn config(&self) -> &HybridConfig {
        &self.config
    }
    /// Counters so far.
    pub fn stats(&self) -> HybridStats {
        self.stats
    }

    /// Time from `t_last` to the earlier of the next sample and the horizon: the time advance
    /// when no state event comes first.
    fn stop(&self) -> Duration {
        self.next_sample.since(self.t_last).min(self.horizon)
    }

    /// Integrates a copy of `x` from `t_last` to the earliest of the next sample, the horizon and
    /// the first state event, and caches the result in `self.next`.
    fn look_ahead(&mut self) -> Result<(), OdeError> {
        self.stale = false;
        let to_sample = self.next_sample.since(self.t_last);
        let stop = to_sample.min(self.horizon);
        let sample = !self.next_sample.is_infinite() && stop == to_sample;
        self.next = Next {
            ta: stop,
            tau: stop.as_secs(),
            x: self.x,
            sample,
            event: None,
        };
        if stop.is_infinite() || stop == Duration::ZERO {
            return Ok(());
        }
        self.stats.look_aheads += 1;
        let (_, event) = advance(
            &mut self.integrator,
            &self.locator,
            &self.sys,
            self.t_last_s,
            0.0,
            &mut self.next.x,
            self.next.tau,
            self.config.h_max_s,
            &mut self.stats.steps,
        )?;
        finite(&self.next.x, self.next.tau)?;
        if let Some(c) = event {
            let ta = Duration::from_secs(c.t).unwrap_or(stop).min(stop);
            self.next.ta = ta;
            self.next.tau = c.t;
            self.next.sample = sample && ta == stop;
            self.next.event = Some(c.fired);
        }
        Ok(())
    }

    /// Integrates `x` from `t_last` over `e`, handling (and recording for output) any state event
    /// found on the way.
    fn integrate_over(&mut self, e: Duration) -> Result<(), OdeError> {
        let (t0, tau_end) = (self.t_last_s, e.as_secs());
        let mut tau = 0.0;
        while tau < tau_end {
            let (t, event) = advance(
                &mut self.integrator,
                &self.locator,
                &self.sys,
                t0,
                tau,
                &mut self.x,
                tau_end,
                self.config.h_max_s,
                &mut self.stats.steps,
            )?;
            finite(&self.x, t)?;
            tau = t;
            if let Some(c) = event {
                match &mut self.pending.event {
                    Some((_, _, fired)) => fired.iter_mut().zip(c.fired).for_each(|(f, c)| *f |= c),
                    None => self.pending.event = Some((t0 + c.t, self.x, c.fired)),
                }
                self.sys.on_state_event(t0 + c.t, &mut self.x, &c.fired);
                self.integrator.reset();
                self.stats.state_events += 1;
            }
        }
        Ok(())
    }

    /// Adopts the cached look-ahead (the internal event). Returns false for a zero-time
    /// transition that only emitted pending outputs (the look-ahead stays valid).
    fn internal(&mut self) -> bool {
        if self.pending.active() {
            self.pending = Pending::NONE;
            return false;
        }
        let next = self.next;
        let t = self.t_last_s + next.tau;
        self.move_by(next.ta);
        self.x = next.x;
        if next.sample {
            self.stats.samples += 1;
            self.next_sample = self.next_sample + self.period.unwrap_or(Duration::INFINITY);
        }
        if let Some(fired) = next.event {
            self.sys.on_state_event(t, &mut self.x, &fired);
            self.integrator.reset();
            self.stats.state_events += 1;
        }
        true
    }

    /// Moves the clock `d` ahead.
    fn move_by(&mut self, d: Duration) {
        self.t_last = self.t_last + d;
        self.t_last_s = self.t_last.as_secs();
    }

    /// Applies `bag` at `t_last` (the state is already there).
    fn input(&mut self, bag: Bag<'_, S::Msg>) {
        self.sys.on_input(self.t_last_s, &mut self.x, bag);
        // The integrator is not reset: every integration call starts with a fresh first
        // stage (the FSAL derivative never outlives a call), but the RK45 step proposal is
        // kept. Re-estimating it after every input cost an extra derivative evaluation per
        // look-ahead (~30 % more evaluations on bev_bolt/UDDS); the step controller rejects a
        // kept step that is too long for the new input.
        self.stats.inputs += 1;
        if self.config.output_on_input && self.sys.output_after_input() {
            self.pending.input = true;
        }
    }

    /// Marks the look-ahead out of date; it is integrated in [`Atomic::settle`], once the
    /// instant's inputs are all in. A look-ahead with nothing to integrate (the next sample is
    /// now, or the model is passive) is done at once.
    fn defer_look_ahead(&mut self) -> Result<(), HybridError> {
        let stop = self.stop();
        if stop == Duration::ZERO || stop.is_infinite() {
            self.redo_look_ahead()
        } else {
            self.stale = true;
            Ok(())
        }
    }

    fn redo_look_ahead(&mut self) -> Result<(), HybridError> {
        self.look_ahead().map_err(|error| self.failure(error))
    }

    /// The run-time error for `error`, met integrating from the last transition.
    #[cold]
    fn failure(&self, error: OdeError) -> HybridError {
        let bad = |x: &SVector<f64, N>| x.iter().position(|v| !v.is_finite());
        let state = match error {
            OdeError::NonFinite { .. } => bad(&self.next.x)
                .or_else(|| bad(&self.x))
                .map(|i| (i, self.sys.state_name(i))),
            _ => None,
        };
        HybridError::Integration {
            from: self.t_last,
            error: error.shifted(self.t_last_s),
            state,
        }
    }
}

impl<S, const N: usize, const G: usize> Atomic for Hybrid<S, N, G>
where
    S: ContinuousSystem<N, G>,
{
    type Msg = S::Msg;

    fn input_ports(&self) -> &[PortDecl] {
        self.sys.input_ports()
    }
    fn output_ports(&self) -> &[PortDecl] {
        self.sys.output_ports()
    }

    /// Zero while outputs are owed at this instant; otherwise the cached look-ahead's time
    /// advance, or, before [`settle`](Atomic::settle), the provisional time to the next sample
    /// or horizon (a state event may come earlier: the kernel reads `ta` again after
    /// `settle`).
    #[inline]
    fn ta(&self) -> Duration {
        if self.pending.active() {
            Duration::ZERO
        } else if self.stale {
            self.stop()
        } else {
            self.next.ta
        }
    }

    fn delta_int(&mut self) -> Result<(), ModelError> {
        if self.internal() {
            self.defer_look_ahead()?;
        }
        Ok(())
    }

    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, S::Msg>) -> Result<(), ModelError> {
        self.integrate_over(e)
            .map_err(|error| self.failure(error))?;
        self.move_by(e);
        self.input(bag);
        Ok(self.defer_look_ahead()?)
    }

    fn delta_con(&mut self, bag: Bag<'_, S::Msg>) -> Result<(), ModelError> {
        self.internal();
        self.input(bag);
        Ok(self.defer_look_ahead()?)
    }

    /// A passive model (no sampling, no zero crossings) has nothing to integrate ahead.
    fn settles(&self) -> bool {
        !self.horizon.is_infinite()
    }

    fn settle(&mut self) -> Result<(), ModelError> {
        if self.stale {
            self.redo_look_ahead()?;
        }
        Ok(())
    }

    fn lambda(&self, out: &mut Outbox<'_, S::Msg>) {
        let t0 = self.t_last_s;
        if self.pending.active() {
            if let Some((t, x, fired)) = &self.pending.event {
                self.sys
                    .output(*t, x, OutputReason::StateEvent(*fired), out);
            }
            if self.pending.input {
                self.sys.output(t0, &self.x, OutputReason::Input, out);
            }
            return;
        }
        let next = &self.next;
        if let Some(fired) = next.event {
            self.sys
                .output(t0 + next.tau, &next.x, OutputReason::StateEvent(fired), out);
        }
        if next.sample {
            self.sys
                .output(t0 + next.tau, &next.x, OutputReason::Sample, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn oscillator(_t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>) {
        dx[0] = x[1];
        dx[1] = -x[0] - 0.1 * x[1] + 0.3;
    }

    #[test]
    fn fixed_step_is_bit_identical_to_integrator_step() {
        for (method, euler) in [(Method::Euler, true), (Method::Rk4, false)] {
            let mut integ = Integrator::new(method);
            let (mut a, mut b) = (Vector2::new(1.0, -0.5), Vector2::new(1.0, -0.5));
            for k in 0..1000 {
                let (t, h) = (k as f64 * 0.013, 0.013 + 1e-4 * (k % 7) as f64);
                integ.step(&oscillator, t, &mut a, h);
                b = fixed_step(euler, &oscillator, t, &b, h);
            }
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{method:?}");
        }
    }
}
