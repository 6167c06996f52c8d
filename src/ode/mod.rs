//! The hybrid layer: integrators, zero crossings and the hybrid atomic wrapper.
//!
//! * [`OdeSystem`]: continuous dynamics `ẋ = f(t, x)` on a stack state `SVector<f64, N>`.
//! * [`Integrator`]: Euler, RK4 and adaptive Dormand–Prince RK45 with in-step evaluation
//!   ([`Integrator::attempt_step`] + [`Integrator::state_at`]).
//! * [`EventLocator`]: detection and Illinois location of state events `gᵢ(t, x) = 0`, and
//!   [`EventLocator::advance`], which integrates up to a time or the earliest event.
//! * [`Hybrid`]: a [`ContinuousSystem`] with located state events as a DEVS atomic model
//!   (semantics in `docs/ARCHITECTURE.md` §8).

pub mod hybrid;
pub mod integrator;
pub mod system;
pub mod zero_crossing;

pub use hybrid::{ContinuousSystem, Hybrid, HybridConfig, HybridError, HybridStats, OutputReason};
pub use integrator::{Integrator, Method, OdeError, StepControl, StepStats};
pub use system::OdeSystem;
pub use zero_crossing::{
    Crossing, CrossingDirection, EventAdvance, EventLocator, DEFAULT_EVENT_TOLERANCE_S,
    DEFAULT_MAX_EVENT_ITERATIONS,
};
