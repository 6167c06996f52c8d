//! State-event location: sign changes of zero-crossing functions `gᵢ(t, x)`.
//!
//! Sign conventions (all functions, all directions):
//!
//! * A **rising** crossing goes from `g < 0` to `g ≥ 0`; a **falling** one from `g > 0` to
//!   `g ≤ 0`. Reaching exactly zero therefore counts as arriving on the new side.
//! * **Zero-start rule:** a function that is exactly `0.0` at the start of a step (or of a
//!   bracket) has no side and cannot fire there; it fires only after it has left zero. This is
//!   what keeps an event that was just handled (and left `g == 0`) from firing again. As with
//!   any pair of sign changes inside one step, leaving zero and coming back within the very
//!   first step is not seen; keep `h_max` small compared with the dynamics of `g`.
//! * NaN values of `g` never count as a crossing.
//!
//! The located time is the right end of the final bracket, i.e. the first computed time at
//! which `g` is on its new side, so the state handed to the event handler is past the surface.

use super::{Integrator, OdeError, OdeSystem, StepStats};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// Default width of the final bracket around a located event, in the model's time unit (s).
pub const DEFAULT_EVENT_TOLERANCE_S: f64 = 1e-9;
/// Default cap on g-evaluation iterations while locating one event.
pub const DEFAULT_MAX_EVENT_ITERATIONS: usize = 100;

/// With [`EventLocator::anticipate`], a step aimed at a predicted crossing ends this fraction
/// of its length past the prediction, so that the crossing falls inside the step (and is
/// located there) when the prediction is good, with the far side of the surface only in the
/// last ≈ 0.01 % of the step.
pub const ANTICIPATION_MARGIN: f64 = 1e-4;

/// With [`EventLocator::anticipate`], the secant iterations that refine a predicted crossing
/// along the Euler predictor (`g` evaluations, no derivative evaluations).
pub const ANTICIPATION_ITERATIONS: usize = 3;

/// With [`EventLocator::anticipate`], a step is never capped below this many event
/// tolerances (a function that touches zero without crossing would otherwise draw the steps
/// towards the touching point geometrically).
pub const ANTICIPATION_FLOOR_TOLERANCES: f64 = 64.0;

/// Which sign changes of a zero-crossing function are events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum CrossingDirection {
    /// From negative to zero or positive.
    Rising,
    /// From positive to zero or negative.
    Falling,
    /// Either of the above.
    #[default]
    Either,
}

impl CrossingDirection {
    /// Whether going from the value `before` to the value `after` is a crossing in this
    /// direction (see the module docs: `before == 0` or NaN values never cross).
    pub fn crosses(self, before: f64, after: f64) -> bool {
        let rising = before < 0.0 && after >= 0.0;
        let falling = before > 0.0 && after <= 0.0;
        match self {
            CrossingDirection::Rising => rising,
            CrossingDirection::Falling => falling,
            CrossingDirection::Either => rising || falling,
        }
    }
}

/// A located event.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing<const M: usize> {
    /// Event time: right end of the final bracket, where the fired functions have their new sign.
    pub t: f64,
    /// `fired[i]` is true when function `i` crosses inside the final bracket, i.e. at `t`
    /// within the tolerance (several functions can fire together).
    pub fired: [bool; M],
    /// Number of g evaluations spent inside the step.
    pub iterations: usize,
}

impl<const M: usize> Crossing<M> {
    /// Indices of the functions that fire at [`t`](Self::t), in increasing order.
    pub fn indices(&self) -> impl Iterator<Item = usize> + '_ {
        self.fired
            .iter()
            .enumerate()
            .filter(|(_, &f)| f)
            .map(|(i, _)| i)
    }
}

/// Result of [`EventLocator::advance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventAdvance<const M: usize> {
    /// Time reached: the event time if an event fired, otherwise the requested end time.
    pub t: f64,
    /// The earliest event in the interval, if any.
    pub event: Option<Crossing<M>>,
    /// Integrator step counts of this call.
    pub stats: StepStats,
}

/// Detects and locates the earliest crossing among `M` zero-crossing functions with the
/// Illinois (modified regula falsi) method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventLocator<const M: usize> {
    /// CrossingDirection that counts as an event, per function.
    pub directions: [CrossingDirection; M],
    /// Final bracket width, in the time unit (default [`DEFAULT_EVENT_TOLERANCE_S`]).
    pub tolerance: f64,
    /// Iteration cap (default [`DEFAULT_MAX_EVENT_ITERATIONS`]); when it is reached the
    /// bracket's right end is returned.
    pub max_iterations: usize,
    /// The functions whose crossings [`advance`](Self::advance) steps towards (default none).
    /// Before each step, `g` is evaluated at the Euler predictor `x + h·f(t, x)` of the step
    /// the integrator proposes (`f` is the step's own first stage, so this costs evaluations
    /// of `g`, none of `f`); when an anticipated function crosses there, its crossing along
    /// the predictor is refined by [`ANTICIPATION_ITERATIONS`] secant steps and the step is
    /// capped at `(1 + `[`ANTICIPATION_MARGIN`]`)` times that time (but not below
    /// [`ANTICIPATION_FLOOR_TOLERANCES`] × `tolerance`). Where crossing a surface changes the
    /// dynamics (a kink), a step that would reach far across it is rejected by the error
    /// control, often several times in a row; a step that ends just past it is accepted, and
    /// the crossing is located inside it. The prediction is exact for a state that moves
    /// linearly (a constant force on a speed); meant for RK45: the located events are the
    /// same to the location tolerance, the steps that reach them differ.
    pub anticipate: [bool; M],
}

impl<const M: usize> EventLocator<M> {
    /// A locator with the given directions and default tolerance and iteration cap.
    pub fn new(directions: [CrossingDirection; M]) -> Self {
        Self {
            directions,
            tolerance: DEFAULT_EVENT_TOLERANCE_S,
            max_iterations: DEFAULT_MAX_EVENT_ITERATIONS,
            anticipate: [false; M],
        }
    }

    /// Sets [`anticipate`](Self::anticipate).
    pub fn with_anticipation(mut self, anticipate: [bool; M]) -> Self {
        self.anticipate = anticipate;
        self
    }

    /// Sets the iteration cap.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }

    /// Which functions cross, in their configured direction, between the values `g0` and `g1`.
    pub fn detect(&self, g0: &SVector<f64, M>, g1: &SVector<f64, M>) -> [bool; M] {
        std::array::from_fn(|i| self.directions[i].crosses(g0[i], g1[i]))
    }

    /// Locates the earliest crossing in the step `[t0, t1]` with end values `g0`, `g1`.
    ///
    /// `eval(t, g)` must write all `gᵢ` at a time `t` strictly inside the step (typically
    /// through [`Integrator::state_at`]). Returns `None` when no function crosses between `g0`
    /// and `g1`. Otherwise the bracket is shrunk until it is at most `tolerance` wide or the
    /// iteration cap is hit; each iteration evaluates `g` at the earliest of the functions'
    /// Illinois estimates, so of several crossings in one step the earliest is found.
    pub fn locate<F>(
        &self,
        t0: f64,
        g0: &SVector<f64, M>,
        t1: f64,
        g1: &SVector<f64, M>,
        mut eval: F,
    ) -> Option<Crossing<M>>
    where
        F: FnMut(f64, &mut SVector<f64, M>),
    {
        let fired_in_step = self.detect(g0, g1);
        if !fired_in_step.contains(&true) {
            return None;
        }
        let half_tol = 0.5 * self.tolerance.max(0.0);
        let (mut ta, mut ga, mut wa) = (t0, *g0, 1.0);
        let (mut tb, mut gb, mut wb) = (t1, *g1, 1.0);
        let mut gm = SVector::<f64, M>::zeros();
        // Illinois: an end point kept twice in a row gets its g values halved.
        let mut kept_left_last = None;
        let mut iterations = 0;
        while tb - ta > self.tolerance && iterations < self.max_iterations {
            let mut t_est = tb;
            for i in 0..M {
                if self.directions[i].crosses(ga[i], gb[i]) {
                    let (a, b) = (wa * ga[i], wb * gb[i]);
                    t_est = t_est.min(tb - (tb - ta) * b / (b - a));
                }
            }
            let tm = t_est.max(ta + half_tol).min(tb - half_tol);
            if !(tm > ta && tm < tb) {
                break; // the bracket cannot be split further in floating point
            }
            eval(tm, &mut gm);
            iterations += 1;
            let root_left = (0..M).any(|i| self.directions[i].crosses(ga[i], gm[i]));
            if root_left {
                (tb, gb, wb) = (tm, gm, 1.0);
                if kept_left_last == Some(true) {
                    wa *= 0.5;
                }
            } else {
                (ta, ga, wa) = (tm, gm, 1.0);
                if kept_left_last == Some(false) {
                    wb *= 0.5;
                }
            }
            kept_left_last = Some(root_left);
        }
        let fired = self.detect(&ga, &gb);
        // If NaN values of g destroyed the bracket's sign information, report the step's crossings.
        let fired = if fired.contains(&true) {
            fired
        } else {
            fired_in_step
        };
        Some(Crossing {
            t: tb,
            fired,
            iterations,
        })
    }

    /// Integrates from `t0` towards `t1` with steps `≤ h_max`, stopping at the earliest event.
    ///
    /// `g(t, x, out)` writes the zero-crossing functions for state `x` at time `t`. On return
    /// `x` is the state at the returned time: the event time if an event fired (just past the
    /// surface, see the module docs), otherwise `t1`. To continue after handling an event, call
    /// again from the event time with the (possibly reset) state; the zero-start rule prevents
    /// the same event from firing again. The derivative is re-evaluated at the start of every
    /// call, so `sys` may change between calls.
    #[allow(clippy::too_many_arguments)]
    pub fn advance<const N: usize, S, G>(
        &self,
        integrator: &mut Integrator<N>,
        sys: &S,
        mut g: G,
        t0: f64,
        x: &mut SVector<f64, N>,
        t1: f64,
        h_max: f64,
    ) -> Result<EventAdvance<M>, OdeError>
    where
        S: OdeSystem<N> + ?Sized,
        G: FnMut(f64, &SVector<f64, N>, &mut SVector<f64, M>),
    {
        let before = integrator.stats();
        integrator.invalidate_derivative();
        let (mut g0, mut g1) = (SVector::<f64, M>::zeros(), SVector::<f64, M>::zeros());
        let mut x_inner = SVector::<f64, N>::zeros();
        let mut t = t0;
        g(t, x, &mut g0);
        loop {
            let h_step = if self.anticipate.contains(&true) {
                self.anticipated_step(integrator, sys, &mut g, t, x, &g0, t1, h_max)
            } else {
                h_max
            };
            let t_new = integrator.attempt(sys, t, x, h_step, t1)?;
            if t_new == t {
                return Ok(EventAdvance {
                    t,
                    event: None,
                    stats: integrator.stats().since(before),
                });
            }
            g(t_new, x, &mut g1);
            let event = self.locate(t, &g0, t_new, &g1, |tm, out| {
                integrator.state_at(sys, tm, &mut x_inner);
                g(tm, &x_inner, out);
            });
            if let Some(crossing) = event {
                integrator.state_at(sys, crossing.t, x);
                let stats = integrator.stats().since(before);
                return Ok(EventAdvance {
                    t: crossing.t,
                    event: Some(crossing),
                    stats,
                });
            }
            (t, g0) = (t_new, g1);
        }
    }

    /// The largest step from `(t, x)` (where `g = g0`) that [`anticipate`](Self::anticipate)
    /// allows, at most `h_max`.
    #[allow(clippy::too_many_arguments)]
    fn anticipated_step<const N: usize, S, G>(
        &self,
        integrator: &mut Integrator<N>,
        sys: &S,
        g: &mut G,
        t: f64,
        x: &SVector<f64, N>,
        g0: &SVector<f64, M>,
        t1: f64,
        h_max: f64,
    ) -> f64
    where
        S: OdeSystem<N> + ?Sized,
        G: FnMut(f64, &SVector<f64, N>, &mut SVector<f64, M>),
    {
        let h = integrator
            .suggested_step()
            .unwrap_or(h_max)
            .min(h_max)
            .min(t1 - t);
        if h.is_nan() || h <= 0.0 {
            return h_max;
        }
        let k1 = *integrator.first_stage(sys, t, x);
        let mut g_at = |tau: f64, out: &mut SVector<f64, M>| {
            g(
                t + tau,
                &SVector::<f64, N>::from_fn(|i, _| x[i] + tau * k1[i]),
                out,
            )
        };
        let mut g_pred = SVector::<f64, M>::zeros();
        g_at(h, &mut g_pred);
        let mut limit = h_max;
        for i in 0..M {
            if !(self.anticipate[i] && self.directions[i].crosses(g0[i], g_pred[i])) {
                continue;
            }
            // Secant steps on the bracket [a, b] of gᵢ along the predictor (g0 ≠ 0 is on the
            // other side of gᵢ(b), so every estimate is inside the bracket).
            let (mut a, mut ga, mut b, mut gb) = (0.0, g0[i], h, g_pred[i]);
            let mut est = b - gb * (b - a) / (gb - ga);
            let mut gm = SVector::<f64, M>::zeros();
            for _ in 0..ANTICIPATION_ITERATIONS {
                if !(est > a && est < b) {
                    break;
                }
                g_at(est, &mut gm);
                if self.directions[i].crosses(ga, gm[i]) {
                    (b, gb) = (est, gm[i]);
                } else {
                    (a, ga) = (est, gm[i]);
                }
                est = b - gb * (b - a) / (gb - ga);
            }
            if est.is_finite() {
                limit = limit.min(est.clamp(a, b) * (1.0 + ANTICIPATION_MARGIN));
            }
        }
        let limit = limit.max(ANTICIPATION_FLOOR_TOLERANCES * self.tolerance);
        // Not positive (or NaN) only for a degenerate tolerance or non-finite g: no cap.
        if limit > 0.0 {
            limit.min(h_max)
        } else {
            h_max
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ode::Method;
    use approx::assert_abs_diff_eq;
    use nalgebra::{Vector1, Vector2};

    /// Gravitational acceleration of the falling-ball tests, m/s².
    const G: f64 = 9.81;
    /// Required accuracy of located event times, s.
    const EVENT_TIME_ERROR_S: f64 = 1e-9;

    /// x = [height, velocity].
    fn ball(_t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>) {
        dx[0] = x[1];
        dx[1] = -G;
    }

    fn height(_t: f64, x: &Vector2<f64>, g: &mut Vector1<f64>) {
        g[0] = x[0];
    }

    /// ẋ = 1 from x = 0, so x equals t.
    fn clock(_t: f64, _x: &Vector1<f64>, dx: &mut Vector1<f64>) {
        dx[0] = 1.0;
    }

    const METHODS: [Method; 3] = [
        Method::Euler,
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-8,
            atol: 1e-10,
        },
    ];

    #[test]
    fn falling_ball_hits_ground_at_analytic_time() {
        let t_hit = (2.0 * 10.0 / G).sqrt();
        for method in [
            Method::Rk4,
            Method::Rk45 {
                rtol: 1e-8,
                atol: 1e-10,
            },
        ] {
            let locator = EventLocator::new([CrossingDirection::Falling]);
            let mut integ = Integrator::new(method);
            let mut x = Vector2::new(10.0, 0.0);
            let out = locator
                .advance(&mut integ, &ball, height, 0.0, &mut x, 5.0, 0.1)
                .unwrap();
            let event = out.event.expect("the ball reaches the ground");
            assert_abs_diff_eq!(event.t, t_hit, epsilon = EVENT_TIME_ERROR_S);
            assert_eq!(out.t, event.t);
            assert_eq!(event.indices().collect::<Vec<_>>(), vec![0]);
            assert!(
                x[0] <= 0.0 && x[0] > -1e-7,
                "state is just past the surface: {x}"
            );
            assert!(event.iterations < DEFAULT_MAX_EVENT_ITERATIONS);
        }
    }

    #[test]
    fn earliest_of_two_crossings_in_one_step_is_reported() {
        let both = |_t: f64, x: &Vector1<f64>, g: &mut Vector2<f64>| {
            *g = Vector2::new(x[0] - 0.6, x[0] - 0.3)
        };
        for method in METHODS {
            let locator = EventLocator::new([CrossingDirection::Rising; 2]);
            let mut x = Vector1::new(0.0);
            let out = locator
                .advance(
                    &mut Integrator::new(method),
                    &clock,
                    both,
                    0.0,
                    &mut x,
                    1.0,
                    1.0,
                )
                .unwrap();
            let event = out.event.unwrap();
            assert_abs_diff_eq!(event.t, 0.3, epsilon = EVENT_TIME_ERROR_S);
            assert_eq!(event.fired, [false, true], "{method:?}");
        }
    }

    #[test]
    fn simultaneous_crossings_all_fire() {
        let pair = |_t: f64, x: &Vector1<f64>, g: &mut Vector2<f64>| {
            *g = Vector2::new(x[0] - 0.5, 0.5 - x[0])
        };
        let locator = EventLocator::new([CrossingDirection::Either; 2]);
        let mut x = Vector1::new(0.0);
        let out = locator
            .advance(
                &mut Integrator::new(Method::Rk4),
                &clock,
                pair,
                0.0,
                &mut x,
                1.0,
                1.0,
            )
            .unwrap();
        let event = out.event.unwrap();
        assert_abs_diff_eq!(event.t, 0.5, epsilon = EVENT_TIME_ERROR_S);
        assert_eq!(event.indices().collect::<Vec<_>>(), vec![0, 1]);
    }

    #[test]
    fn crossing_in_wrong_direction_is_ignored() {
        let rising = |_t: f64, x: &Vector1<f64>, g: &mut Vector1<f64>| g[0] = x[0] - 0.5;
        let mut x = Vector1::new(0.0);
        let falling_only = EventLocator::new([CrossingDirection::Falling]);
        let out = falling_only
            .advance(
                &mut Integrator::new(Method::Rk4),
                &clock,
                rising,
                0.0,
                &mut x,
                1.0,
                0.1,
            )
            .unwrap();
        assert_eq!((out.t, out.event), (1.0, None));
        assert_abs_diff_eq!(x[0], 1.0, epsilon = 1e-12);

        let mut x = Vector1::new(0.0);
        let rising_only = EventLocator::new([CrossingDirection::Rising]);
        let out = rising_only
            .advance(
                &mut Integrator::new(Method::Rk4),
                &clock,
                rising,
                0.0,
                &mut x,
                1.0,
                0.1,
            )
            .unwrap();
        assert_abs_diff_eq!(out.event.unwrap().t, 0.5, epsilon = EVENT_TIME_ERROR_S);
    }

    #[test]
    fn zero_at_step_start_does_not_refire() {
        let locator = EventLocator::new([CrossingDirection::Either]);
        assert_eq!(
            locator.locate(0.0, &Vector1::new(0.0), 1.0, &Vector1::new(-1.0), |_, _| {}),
            None
        );
        // Ball on the ground, launched upwards (as after a bounce): the next event is the landing.
        for method in METHODS {
            let mut x = Vector2::new(0.0, 5.0);
            let mut integ = Integrator::new(method);
            let out = locator
                .advance(&mut integ, &ball, height, 0.0, &mut x, 3.0, 0.1)
                .unwrap();
            let t_land = 2.0 * 5.0 / G;
            let tolerance = if method == Method::Euler {
                0.1
            } else {
                EVENT_TIME_ERROR_S
            };
            assert_abs_diff_eq!(out.event.unwrap().t, t_land, epsilon = tolerance);
        }
    }

    #[test]
    fn handled_event_does_not_fire_again() {
        // Continue from the located event without resetting the state: no second event.
        let locator = EventLocator::new([CrossingDirection::Falling]);
        let mut integ = Integrator::new(Method::Rk4);
        let mut x = Vector2::new(10.0, 0.0);
        let first = locator
            .advance(&mut integ, &ball, height, 0.0, &mut x, 5.0, 0.1)
            .unwrap();
        let second = locator
            .advance(&mut integ, &ball, height, first.t, &mut x, 5.0, 0.1)
            .unwrap();
        assert_eq!((second.t, second.event), (5.0, None));
    }

    #[test]
    fn iteration_cap_returns_right_end_of_bracket() {
        let g = |t: f64| t.powi(5) - 0.2;
        let locator = EventLocator::new([CrossingDirection::Rising]).with_max_iterations(3);
        let c = locator
            .locate(
                0.0,
                &Vector1::new(g(0.0)),
                1.0,
                &Vector1::new(g(1.0)),
                |t, out| out[0] = g(t),
            )
            .unwrap();
        assert_eq!(c.iterations, 3);
        assert!(g(c.t) >= 0.0 && c.t <= 1.0 && c.t >= 0.2f64.powf(0.2));
        assert_eq!(c.fired, [true]);
    }

    #[test]
    fn nan_g_terminates() {
        let locator = EventLocator::new([CrossingDirection::Either]);
        let c = locator
            .locate(
                0.0,
                &Vector1::new(-1.0),
                1.0,
                &Vector1::new(1.0),
                |_, out| out[0] = f64::NAN,
            )
            .unwrap();
        assert!(c.iterations <= DEFAULT_MAX_EVENT_ITERATIONS && c.t <= 1.0);
        assert_eq!(c.fired, [true]);
        assert_eq!(
            locator.detect(&Vector1::new(f64::NAN), &Vector1::new(1.0)),
            [false]
        );
    }

    #[test]
    fn event_location_is_bit_identical_when_repeated() {
        let run = |method| {
            let locator = EventLocator::new([CrossingDirection::Falling]);
            let mut integ = Integrator::new(method);
            let mut x = Vector2::new(10.0, 0.0);
            let out = locator
                .advance(&mut integ, &ball, height, 0.0, &mut x, 5.0, 0.1)
                .unwrap();
            (out.t.to_bits(), x.map(f64::to_bits), out.stats)
        };
        for method in METHODS {
            assert_eq!(run(method), run(method));
        }
    }

    #[test]
    fn direction_serde_round_trip() {
        for d in [
            CrossingDirection::Rising,
            CrossingDirection::Falling,
            CrossingDirection::Either,
        ] {
            let json = serde_json::to_string(&d).unwrap();
            assert_eq!(serde_json::from_str::<CrossingDirection>(&json).unwrap(), d);
        }
        assert_eq!(CrossingDirection::default(), CrossingDirection::Either);
    }

    /// Accuracy of an event located inside a step across a kink, s (the step's tolerance in
    /// `v`, 1.1e-6 m/s, over the acceleration 2 m/s², doubled).
    const KINK_EVENT_TIME_ERROR_S: f64 = 1.1e-6;

    /// `v' = a` below `v_min`, `v' = a·v_min/v` above (the kink of `F = P/max(v, v_min)`),
    /// from rest with the whole `h_max` proposed (kept from a phase at rest): with
    /// anticipation the first step ends just past the crossing and is accepted; without, the
    /// steps reaching across the kink are rejected.
    #[test]
    fn anticipation_steps_to_a_kink_without_rejection() {
        const A: f64 = 2.0; // m/s²
        const V_MIN: f64 = 0.1; // m/s
        let launch = |_t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>| {
            dx[0] = A * V_MIN / x[0].max(V_MIN);
        };
        let rest = |_t: f64, _x: &Vector1<f64>, dx: &mut Vector1<f64>| dx[0] = 0.0;
        let g = |_t: f64, x: &Vector1<f64>, g: &mut Vector1<f64>| g[0] = x[0] - V_MIN;
        let run = |anticipate: bool| {
            let mut integ = Integrator::new(Method::Rk45 {
                rtol: 1e-6,
                atol: 1e-6,
            });
            let mut x = Vector1::new(0.0);
            integ.advance(&rest, 0.0, &mut x, 5.0, 1.0).unwrap();
            assert_eq!(integ.suggested_step().map(|h| h >= 1.0), Some(true));
            let locator =
                EventLocator::new([CrossingDirection::Rising]).with_anticipation([anticipate]);
            let out = locator
                .advance(&mut integ, &launch, g, 5.0, &mut x, 6.0, 1.0)
                .unwrap();
            let event = out.event.expect("v_min is crossed");
            (out.stats, event.t)
        };
        let (with, t_with) = run(true);
        assert_eq!((with.accepted, with.rejected), (1, 0), "{with:?}");
        // Located on the dense output of a step with the kink inside: to the step's accuracy
        // in v over A, not to the bracket width.
        assert_abs_diff_eq!(t_with, 5.0 + V_MIN / A, epsilon = KINK_EVENT_TIME_ERROR_S);
        let (without, _) = run(false);
        assert!(without.rejected > 0, "{without:?}");
    }
}
