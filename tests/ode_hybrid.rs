//! The hybrid layer through the DEVS kernel: `Hybrid` models in a `Simulation`, checked against
//! closed forms.

use std::f64::consts::PI;

use evdevs::devs::{
    Bag, Coupled, InPort, OutPort, Outbox, PortDecl, Simulation, SimulationError, Time,
};
use evdevs::ode::{
    ContinuousSystem, CrossingDirection, Hybrid, HybridConfig, HybridError, Integrator, Method,
    OdeError, OutputReason,
};
use nalgebra::SVector;

/// RK4 at h = 1 ms on ẋ = −x/τ (τ = 2 s) over 10 s: global error ≈ 1e-14 · x.
const DECAY_ERROR: f64 = 1e-12;
/// Relative RK4 energy drift allowed per oscillator period at h = 0.01 s (theory ≈ 9e-12).
const ENERGY_DRIFT_PER_PERIOD: f64 = 1e-10;
/// RC charging at h = 0.1 s (τ = RC = 10 s): RK4 error ≈ 3e-9 C.
const RC_ERROR_C: f64 = 5e-9;
/// Located event times against closed forms [s].
const EVENT_TIME_ERROR_S: f64 = 1e-9;
/// State against the closed form for RK4 at h = 0.05 s on ẋ = u − x (observed ≈ 3e-8).
const INPUT_STATE_ERROR: f64 = 1e-7;
/// Gravitational acceleration [m/s²].
const G: f64 = 9.81;

/// What the test systems emit: `(reason, t [s], state)` or an input value.
#[derive(Clone, Debug, PartialEq)]
enum Msg {
    In(f64),
    Sample(f64, Vec<f64>),
    Event(f64, Vec<f64>, Vec<bool>),
    Input(f64, Vec<f64>),
}

static IN: [PortDecl; 1] = [PortDecl::any("in")];
static OUT: [PortDecl; 1] = [PortDecl::any("out")];

fn emit<const N: usize, const M: usize>(
    t: f64,
    x: &SVector<f64, N>,
    reason: OutputReason<M>,
    out: &mut Outbox<'_, Msg>,
) {
    let x = x.iter().copied().collect();
    out.send(
        OutPort(0),
        match reason {
            OutputReason::Sample => Msg::Sample(t, x),
            OutputReason::StateEvent(fired) => Msg::Event(t, x, fired.to_vec()),
            OutputReason::Input => Msg::Input(t, x),
        },
    );
}

/// Runs `model` in a coupled model `top` (root `in` → `m.in`, `m.out` → root `out`) with the
/// given injections until `t_end` [s]; returns the root outputs with their kernel times.
fn run<S, const N: usize, const M: usize>(
    model: Hybrid<S, N, M>,
    inputs: &[(Time, f64)],
    t_end: f64,
) -> Vec<(Time, Msg)>
where
    S: ContinuousSystem<N, M, Msg = Msg>,
{
    let mut top = Coupled::new("top");
    top.add_input("in").add_output("out");
    top.add_atomic("m", model);
    top.connect("m.out", "out");
    if !inputs.is_empty() {
        top.connect("in", "m.in");
    }
    let mut sim = Simulation::new(top).expect("valid model");
    sim.record_outputs(true);
    for &(t, u) in inputs {
        sim.inject_named(t, "in", Msg::In(u)).expect("inject");
    }
    sim.run_until(Time::from_secs(t_end).unwrap())
        .expect("runs");
    sim.take_outputs()
        .into_iter()
        .map(|o| (o.time, o.value))
        .collect()
}

fn samples(out: &[(Time, Msg)]) -> Vec<(Time, f64, Vec<f64>)> {
    out.iter()
        .filter_map(|(tk, m)| match m {
            Msg::Sample(t, x) => Some((*tk, *t, x.clone())),
            _ => None,
        })
        .collect()
}

/// A reported state event: (kernel time, model time [s], located state, fired flags).
type Event = (Time, f64, Vec<f64>, Vec<bool>);

fn events(out: &[(Time, Msg)]) -> Vec<Event> {
    out.iter()
        .filter_map(|(tk, m)| match m {
            Msg::Event(t, x, f) => Some((*tk, *t, x.clone(), f.clone())),
            _ => None,
        })
        .collect()
}

fn config(h: f64, period: Option<f64>) -> HybridConfig {
    HybridConfig {
        h_max_s: h,
        sample_period_s: period,
        ..HybridConfig::default()
    }
}

// ---- systems -----------------------------------------------------------------------------

/// ẋ = (u − x)/τ with input u (u = 0: pure decay).
struct Lag {
    tau_s: f64,
    u: f64,
}

impl ContinuousSystem<1, 0> for Lag {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, _t: f64, x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>) {
        dx[0] = (self.u - x[0]) / self.tau_s;
    }
    fn on_input(&mut self, _t: f64, _x: &mut SVector<f64, 1>, bag: Bag<'_, Msg>) {
        if let Some(Msg::In(u)) = bag.last_on(InPort(0)) {
            self.u = *u;
        }
    }
    fn output(&self, t: f64, x: &SVector<f64, 1>, r: OutputReason<0>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

/// Harmonic oscillator ẍ = −ω²x.
struct Oscillator {
    omega: f64,
}

impl ContinuousSystem<2, 0> for Oscillator {
    type Msg = Msg;
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, _t: f64, x: &SVector<f64, 2>, dx: &mut SVector<f64, 2>) {
        dx[0] = x[1];
        dx[1] = -self.omega * self.omega * x[0];
    }
    fn output(&self, t: f64, x: &SVector<f64, 2>, r: OutputReason<0>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

/// The paper's eq. 25: dQ/dt = I/η − Q/(R·C), with the current I [A] set by input.
struct Rc {
    i_a: f64,
}
const ETA: f64 = 0.95;
const R_OHM: f64 = 2.0;
const C_F: f64 = 5.0;

impl ContinuousSystem<1, 0> for Rc {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, _t: f64, q: &SVector<f64, 1>, dq: &mut SVector<f64, 1>) {
        dq[0] = self.i_a / ETA - q[0] / (R_OHM * C_F);
    }
    fn on_input(&mut self, _t: f64, _q: &mut SVector<f64, 1>, bag: Bag<'_, Msg>) {
        if let Some(Msg::In(i)) = bag.last_on(InPort(0)) {
            self.i_a = *i;
        }
    }
    fn output(&self, t: f64, x: &SVector<f64, 1>, r: OutputReason<0>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

/// Falling ball x = [height m, velocity m/s]; an event when the height falls to 0, then an
/// exact reflection with restitution `e` (see examples/state_events.rs). An input kicks the
/// velocity to the given value.
struct Ball {
    e: f64,
}

impl ContinuousSystem<2, 1> for Ball {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, _t: f64, x: &SVector<f64, 2>, dx: &mut SVector<f64, 2>) {
        dx[0] = x[1];
        dx[1] = -G;
    }
    fn zero_crossings(&self, _t: f64, x: &SVector<f64, 2>, g: &mut SVector<f64, 1>) {
        g[0] = x[0];
    }
    fn directions(&self) -> [CrossingDirection; 1] {
        [CrossingDirection::Falling]
    }
    fn on_input(&mut self, _t: f64, x: &mut SVector<f64, 2>, bag: Bag<'_, Msg>) {
        if let Some(Msg::In(v)) = bag.last_on(InPort(0)) {
            x[1] = *v;
        }
    }
    fn on_state_event(&mut self, _t: f64, x: &mut SVector<f64, 2>, _fired: &[bool; 1]) {
        let eps = x[0] / x[1];
        let v_up = -self.e * (x[1] + G * eps);
        *x = SVector::from([v_up * eps - 0.5 * G * eps * eps, v_up - G * eps]);
    }
    fn output(&self, t: f64, x: &SVector<f64, 2>, r: OutputReason<1>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

/// A clock ẋ = 1 with two thresholds g = [x − a, x − b] (rising).
struct Thresholds {
    a: f64,
    b: f64,
}

impl ContinuousSystem<1, 2> for Thresholds {
    type Msg = Msg;
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, _t: f64, _x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>) {
        dx[0] = 1.0;
    }
    fn zero_crossings(&self, _t: f64, x: &SVector<f64, 1>, g: &mut SVector<f64, 2>) {
        g[0] = x[0] - self.a;
        g[1] = x[0] - self.b;
    }
    fn directions(&self) -> [CrossingDirection; 2] {
        [CrossingDirection::Rising; 2]
    }
    fn output(&self, t: f64, x: &SVector<f64, 1>, r: OutputReason<2>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

// ---- tests -------------------------------------------------------------------------------

#[test]
fn exponential_decay_matches_closed_form() {
    const TAU: f64 = 2.0;
    let model = Hybrid::new(
        Lag { tau_s: TAU, u: 0.0 },
        SVector::from([1.0]),
        config(1e-3, Some(0.5)),
    )
    .unwrap();
    let s = samples(&run(model, &[], 10.0));
    assert_eq!(s.len(), 21, "samples at 0, 0.5, …, 10 s");
    for (_, t, x) in &s {
        let exact = (-t / TAU).exp();
        assert!(
            (x[0] - exact).abs() <= DECAY_ERROR,
            "t = {t}: {} vs {exact}",
            x[0]
        );
    }
}

#[test]
fn oscillator_energy_drift_per_period_is_bounded() {
    const PERIODS: f64 = 10.0;
    let omega = 1.0;
    let period = 2.0 * PI / omega;
    let model = Hybrid::new(
        Oscillator { omega },
        SVector::from([1.0, 0.0]),
        config(0.01, Some(0.05)),
    )
    .unwrap();
    let s = samples(&run(model, &[], PERIODS * period));
    let energy = |x: &[f64]| 0.5 * (x[1] * x[1] + omega * omega * x[0] * x[0]);
    let e0 = energy(&s[0].2);
    let (_, t_last, x_last) = s.last().unwrap();
    let drift = ((energy(x_last) - e0) / e0).abs() / (t_last / period);
    assert!(
        drift < ENERGY_DRIFT_PER_PERIOD,
        "drift per period {drift:e}"
    );
    assert!(*t_last > (PERIODS - 0.01) * period);
}

#[test]
fn rc_charging_with_injected_current_step_matches_piecewise_closed_form() {
    // I = 10 A from t = 0, then 2 A from t = 7.25 s (not on the step grid of h = 0.1 s).
    const Q0: f64 = 3.0;
    const T_SWITCH: f64 = 7.25;
    const I1: f64 = 10.0;
    const I2: f64 = 2.0;
    let tau = R_OHM * C_F;
    let q_after = |q_start: f64, i: f64, dt: f64| {
        let q_inf = i * R_OHM * C_F / ETA;
        q_inf + (q_start - q_inf) * (-dt / tau).exp()
    };
    let exact = |t: f64| {
        if t <= T_SWITCH {
            q_after(Q0, I1, t)
        } else {
            q_after(q_after(Q0, I1, T_SWITCH), I2, t - T_SWITCH)
        }
    };
    let model = Hybrid::new(Rc { i_a: I1 }, SVector::from([Q0]), config(0.1, Some(0.5))).unwrap();
    let out = run(model, &[(Time::from_secs(T_SWITCH).unwrap(), I2)], 30.0);
    let s = samples(&out);
    assert_eq!(s.len(), 61);
    for (_, t, q) in &s {
        assert!(
            (q[0] - exact(*t)).abs() <= RC_ERROR_C,
            "t = {t}: Q = {} vs {}",
            q[0],
            exact(*t)
        );
    }
}

#[test]
fn falling_ball_first_impact_time_is_located() {
    let t_hit = (2.0 * 10.0 / G).sqrt();
    for method in [
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-10,
            atol: 1e-12,
        },
    ] {
        let cfg = HybridConfig {
            method,
            h_max_s: 0.05,
            ..HybridConfig::default()
        };
        let model = Hybrid::new(Ball { e: 0.8 }, SVector::from([10.0, 0.0]), cfg).unwrap();
        let ev = events(&run(model, &[], 2.0));
        assert_eq!(ev.len(), 1, "{method:?}");
        let (tk, t, x, fired) = &ev[0];
        assert!((t - t_hit).abs() <= EVENT_TIME_ERROR_S, "{method:?}: {t}");
        assert!(
            (tk.as_secs() - t).abs() <= 0.5e-12,
            "kernel time is the nearest ps"
        );
        assert!(
            x[0] <= 0.0 && x[0] > -1e-7,
            "located state just past the surface"
        );
        assert_eq!(fired, &[true]);
    }
}

#[test]
fn input_in_the_middle_of_a_step_takes_effect_from_its_time() {
    // ẋ = u − x with h = 0.05 s; u: 1 → 3 at t = 0.2625 s (mid-step); output at the input
    // instant.
    const T_IN: f64 = 0.2625;
    let cfg = HybridConfig {
        output_on_input: true,
        ..config(0.05, Some(0.05))
    };
    let model = Hybrid::new(Lag { tau_s: 1.0, u: 1.0 }, SVector::from([0.0]), cfg).unwrap();
    let out = run(model, &[(Time::from_secs(T_IN).unwrap(), 3.0)], 2.0);
    let x_in = 1.0 - (-T_IN).exp();
    let inputs: Vec<_> = out
        .iter()
        .filter_map(|(tk, m)| match m {
            Msg::Input(t, x) => Some((*tk, *t, x[0])),
            _ => None,
        })
        .collect();
    assert_eq!(inputs.len(), 1);
    let (tk, t, x) = inputs[0];
    assert_eq!(tk, Time::from_secs(T_IN).unwrap());
    assert_eq!(t, T_IN);
    assert!((x - x_in).abs() <= INPUT_STATE_ERROR, "{x} vs {x_in}");
    // Exactly the bare RK4 steps 0 → 0.05 → … → 0.25 → 0.2625: the input arrival does not
    // perturb the trajectory before it.
    let mut bare = SVector::from([0.0]);
    let mut integ = Integrator::new(Method::Rk4);
    let f = |_t: f64, x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>| dx[0] = 1.0 - x[0];
    for k in 0..5 {
        integ.step(&f, k as f64 * 0.05, &mut bare, 0.05);
    }
    integ.step(&f, 0.25, &mut bare, 0.0125);
    assert_eq!(x.to_bits(), bare[0].to_bits());
    for (_, t, x) in samples(&out) {
        let exact = if t <= T_IN {
            1.0 - (-t).exp()
        } else {
            3.0 + (x_in - 3.0) * (-(t - T_IN)).exp()
        };
        assert!(
            (x[0] - exact).abs() <= INPUT_STATE_ERROR,
            "t = {t}: {x:?} vs {exact}"
        );
    }
}

#[test]
fn two_state_events_in_one_step_are_both_found_in_order() {
    // One RK4 step of 1 s covers both thresholds.
    let cfg = HybridConfig {
        horizon_steps: 1,
        ..config(1.0, None)
    };
    let model = Hybrid::new(Thresholds { a: 0.3, b: 0.6 }, SVector::from([0.0]), cfg).unwrap();
    let ev = events(&run(model, &[], 2.0));
    assert_eq!(ev.len(), 2);
    assert!((ev[0].1 - 0.3).abs() <= EVENT_TIME_ERROR_S, "{ev:?}");
    assert_eq!(ev[0].3, [true, false]);
    assert!((ev[1].1 - 0.6).abs() <= EVENT_TIME_ERROR_S, "{ev:?}");
    assert_eq!(ev[1].3, [false, true]);
    assert!(ev[0].0 < ev[1].0);
}

#[test]
fn samples_are_at_multiples_of_the_period_from_zero() {
    // Period 0.25 s, with an input at 0.1 s and bounces in between (from 2 m, kicked down at
    // 1 m/s; the bounces accumulate at ≈ 1.9 s, so stop at 1.5 s).
    const PERIOD_PS: u64 = 250_000_000_000;
    let cfg = HybridConfig {
        h_max_s: 0.01,
        sample_period_s: Some(0.25),
        ..HybridConfig::default()
    };
    let model = Hybrid::new(Ball { e: 0.5 }, SVector::from([2.0, 0.0]), cfg).unwrap();
    let out = run(model, &[(Time::from_secs(0.1).unwrap(), -1.0)], 1.5);
    let s = samples(&out);
    assert_eq!(s.len(), 7, "0, 0.25, …, 1.5 s");
    for (k, (tk, t, _)) in s.iter().enumerate() {
        assert_eq!(*tk, Time::from_ticks(k as u64 * PERIOD_PS));
        assert_eq!(*t, tk.as_secs());
    }
    assert!(!events(&out).is_empty());
}

#[test]
fn input_at_a_sample_instant_is_applied_after_the_sample() {
    // Confluent: the sample at t = 1 s shows the pre-input trajectory; the input acts after it.
    let model = Hybrid::new(
        Lag { tau_s: 1.0, u: 0.0 },
        SVector::from([1.0]),
        config(1e-3, Some(0.5)),
    )
    .unwrap();
    let out = run(model, &[(Time::from_secs(1.0).unwrap(), 2.0)], 1.5);
    let s = samples(&out);
    assert!((s[2].2[0] - (-1.0f64).exp()).abs() <= DECAY_ERROR);
    let x1 = (-1.0f64).exp();
    let exact = 2.0 + (x1 - 2.0) * (-0.5f64).exp();
    assert!((s[3].2[0] - exact).abs() <= 1e-12, "{s:?}");
}

/// Runs a ball dropped from 10 m with event tolerance `tol` [s] and kicks it to −20 m/s one
/// picosecond before its scheduled impact. Returns (scheduled impact, kick time, reported events,
/// handled events).
fn kick_before_impact(tol: f64) -> (Time, Time, Vec<Event>, u64) {
    let cfg = HybridConfig {
        event_tolerance_s: tol,
        ..config(0.01, None)
    };
    let mut top = Coupled::new("top");
    top.add_input("in").add_output("out");
    top.add_atomic(
        "m",
        Hybrid::new(Ball { e: 0.8 }, SVector::from([10.0, 0.0]), cfg).unwrap(),
    );
    top.connect("in", "m.in").connect("m.out", "out");
    let mut sim = Simulation::new(top).unwrap();
    let id = sim.find_model("top.m").unwrap();
    sim.record_outputs(true);
    sim.run_until(Time::from_secs(1.4).unwrap()).unwrap();
    let t_event = sim.next_event_time(id);
    let t_kick = Time::from_ticks(t_event.ticks() - 1);
    sim.inject_named(t_kick, "in", Msg::In(-20.0)).unwrap();
    sim.run_until(Time::from_secs(1.5).unwrap()).unwrap();
    let out: Vec<_> = sim
        .take_outputs()
        .into_iter()
        .map(|o| (o.time, o.value))
        .collect();
    let m: &Hybrid<Ball, 2, 1> = sim.model(id).unwrap();
    assert_eq!(m.stats().inputs, 1);
    (t_event, t_kick, events(&out), m.stats().state_events)
}

#[test]
fn event_located_just_before_an_input_is_not_lost() {
    let t_hit = (2.0 * 10.0 / G).sqrt();
    // Coarse tolerance: the scheduled impact (right end of a 1 µs bracket) lies after the true
    // crossing, so the kick 1 ps before it comes after the crossing. Integrating up to the kick
    // finds the impact: it is handled (the ball bounces) before the kick and reported at the
    // kick instant. The kick then drives the ball into the ground again: a second impact.
    let tol = 1e-6;
    let (t_event, t_kick, ev, handled) = kick_before_impact(tol);
    assert!((t_event.as_secs() - t_hit).abs() <= tol);
    assert_eq!((ev.len(), handled), (2, 2), "{ev:?}");
    let (tk, t, x, _) = &ev[0];
    assert_eq!(*tk, t_kick, "reported at the input instant");
    assert!(*t <= t_kick.as_secs() + 1e-12 && (t - t_hit).abs() <= tol);
    assert!(
        (x[1] + G * t_hit).abs() < 1e-3,
        "pre-kick impact velocity {x:?}"
    );
    assert!(
        ev[1].0 > t_kick && (ev[1].2[1] + 20.0).abs() < 1e-3,
        "{ev:?}"
    );

    // Default tolerance: here the true crossing is after the kick; the kicked ball hits the
    // ground right away and that impact is the (single) event.
    let (_, t_kick, ev, handled) = kick_before_impact(1e-9);
    assert_eq!((ev.len(), handled), (1, 1), "{ev:?}");
    assert!(ev[0].0 >= t_kick && (ev[0].1 - t_hit).abs() <= EVENT_TIME_ERROR_S);
}

#[test]
fn runs_are_bit_identical() {
    let once = || {
        let cfg = HybridConfig {
            h_max_s: 0.01,
            sample_period_s: Some(0.1),
            ..HybridConfig::default()
        };
        let model = Hybrid::new(Ball { e: 0.8 }, SVector::from([10.0, 0.0]), cfg).unwrap();
        let out = run(model, &[(Time::from_secs(2.345).unwrap(), 5.0)], 10.0);
        format!("{out:?}") // Debug of f64 round-trips, so equal strings mean equal bits
    };
    let (a, b) = (once(), once());
    assert!(a.contains("Event"));
    assert_eq!(a, b);
}

#[test]
fn invalid_configurations_are_rejected() {
    let lag = || Lag { tau_s: 1.0, u: 0.0 };
    let x0 = SVector::from([0.0]);
    let bad = |cfg| Hybrid::new(lag(), x0, cfg).err();
    assert_eq!(bad(config(0.0, None)), Some(HybridError::Step(0.0)));
    assert!(bad(config(f64::NAN, None)).is_some());
    assert_eq!(
        bad(config(0.1, Some(-1.0))),
        Some(HybridError::SamplePeriod(-1.0))
    );
    assert_eq!(
        bad(HybridConfig {
            event_tolerance_s: 0.0,
            ..config(0.1, None)
        }),
        Some(HybridError::Tolerance(0.0))
    );
    assert_eq!(
        bad(HybridConfig {
            horizon_steps: 0,
            ..config(0.1, None)
        }),
        Some(HybridError::Horizon)
    );
}

/// ẋ = 1 until `t_bad` [s], then NaN: a system whose integration cannot go on.
struct GoesNonFinite {
    t_bad: f64,
}

impl ContinuousSystem<1, 0> for GoesNonFinite {
    type Msg = Msg;
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn derivative(&self, t: f64, _x: &SVector<f64, 1>, dx: &mut SVector<f64, 1>) {
        dx[0] = if t > self.t_bad { f64::NAN } else { 1.0 };
    }
    fn output(&self, t: f64, x: &SVector<f64, 1>, r: OutputReason<0>, out: &mut Outbox<'_, Msg>) {
        emit(t, x, r, out);
    }
}

/// Regression: an integration failure inside a run used to panic
/// ("hybrid model: integration failed after t = …"); it is a typed error naming the model path
/// and the time, for every method (the fixed-step ones used to let NaN through to the outputs).
#[test]
fn integration_failure_is_a_model_error_naming_path_and_time() {
    for method in [
        Method::Euler,
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-6,
            atol: 1e-9,
        },
    ] {
        let cfg = HybridConfig {
            method,
            ..config(0.01, Some(0.1))
        };
        let model = Hybrid::new(GoesNonFinite { t_bad: 0.55 }, SVector::from([0.0]), cfg)
            .expect("the first look-ahead (to 0.1 s) is fine");
        let mut top = Coupled::new("top");
        top.add_output("out");
        top.add_atomic("m", model);
        top.connect("m.out", "out");
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        let err = sim.run_until(Time::from_secs(2.0).unwrap()).unwrap_err();
        let SimulationError::ModelFailed {
            model,
            time,
            error: source,
            ..
        } = &err
        else {
            panic!("{method:?}: expected ModelFailed, got {err:?}");
        };
        assert_eq!(model, "top.m");
        assert_eq!(*time, Time::from_secs(0.5).unwrap(), "{method:?}");
        let hy = source.downcast_ref::<HybridError>().expect("a HybridError");
        assert!(
            // RK45 rejects the NaN steps and shrinks them until the step size underflows.
            matches!(hy, HybridError::Integration {
                error: OdeError::NonFinite { t } | OdeError::StepSizeUnderflow { t, .. }, ..
            } if *t > 0.5 && *t <= 0.6),
            "{method:?}: {hy:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains("top.m") && msg.contains("0.5s"), "{msg}");
        // Nothing non-finite was emitted before the failure.
        for o in sim.take_outputs() {
            if let Msg::Sample(_, x) = o.value {
                assert!(x.iter().all(|v| v.is_finite()), "{method:?}: {x:?}");
            }
        }
        assert_eq!(sim.step(), Err(SimulationError::Poisoned));
    }
}
