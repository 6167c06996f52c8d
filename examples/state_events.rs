//! This example demonstrates located state events in the hybrid layer: a bouncing ball.
//!
//! A ball dropped from h₀ = 10 m (g = 9.81 m/s², coefficient of restitution e = 0.8) is a
//! [`Hybrid`] model (state [height m, velocity m/s], one falling zero crossing g = height)
//! inside a coupled model, run by the DEVS kernel. Every bounce is a located state event: an
//! internal transition whose output goes to a root output port and to a `Counter` atomic model,
//! which reacts at the same instant. The example compares the bounce times with the closed
//! form t₁ = √(2h₀/g), tₖ₊₁ = tₖ + 2·eᵏ·v₁/g (v₁ = g·t₁), and prints
//! `events=N max_event_time_error_s=…`. It exits with status 1 unless there are at least 10
//! bounces, each within 1e-9 s of the closed form, and the counter saw every one at its time.
//!
//! Run with `cargo run --release --example state_events`.

use std::process::ExitCode;

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Simulation, Time,
};
use evdevs::ode::{ContinuousSystem, CrossingDirection, Hybrid, HybridConfig, OutputReason};
use nalgebra::{SVector, Vector1, Vector2};

/// Gravitational acceleration [m/s²].
const G: f64 = 9.81;
/// Drop height [m].
const H0: f64 = 10.0;
/// Coefficient of restitution.
const E: f64 = 0.8;
/// End of the run [s] (the bounces accumulate at t ≈ 12.85 s).
const T_END_S: f64 = 12.5;
/// Required accuracy of every bounce time [s] and minimum number of bounces.
const MAX_ERROR_S: f64 = 1e-9;
const MIN_EVENTS: usize = 10;

/// Messages: the impact speed of a bounce [m/s].
type Msg = f64;

/// The ball: x = [height m, velocity m/s], ẋ = [v, −g]; an event when the height falls to 0.
struct Ball;

static BALL_OUT: [PortDecl; 1] = [PortDecl::new("bounce", "speed_mps")];

impl ContinuousSystem<2, 1> for Ball {
    type Msg = Msg;
    fn output_ports(&self) -> &[PortDecl] {
        &BALL_OUT
    }
    fn derivative(&self, _t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>) {
        dx[0] = x[1];
        dx[1] = -G;
    }
    fn zero_crossings(&self, _t: f64, x: &Vector2<f64>, g: &mut Vector1<f64>) {
        g[0] = x[0];
    }
    fn directions(&self) -> [CrossingDirection; 1] {
        [CrossingDirection::Falling]
    }
    /// Reflects the ball exactly. The located state is up to the tolerance past the contact:
    /// ε = h/v s (h ≤ 0, v < 0), so the contact velocity was v + gε; reverse it scaled by e and
    /// move on by ε. (Just `v ← −e·v` at the located state would make each flight ≈ 0.35·ε
    /// too long and the timing error would grow by ×1.35 per bounce: 7.6e-9 s after 16.)
    fn on_state_event(&mut self, _t: f64, x: &mut Vector2<f64>, _fired: &[bool; 1]) {
        let eps = x[0] / x[1];
        let v_up = -E * (x[1] + G * eps);
        *x = Vector2::new(v_up * eps - 0.5 * G * eps * eps, v_up - G * eps);
    }
    fn output(
        &self,
        _t: f64,
        x: &Vector2<f64>,
        reason: OutputReason<1>,
        out: &mut Outbox<'_, Msg>,
    ) {
        if let OutputReason::StateEvent(_) = reason {
            out.send(OutPort(0), -x[1]);
        }
    }
}

/// Counts bounce messages and records the instant of each (its own exact clock: the sum of the
/// elapsed times it is given).
#[derive(Default)]
struct Counter {
    clock: Time,
    seen: Vec<Time>,
}

static COUNTER_IN: [PortDecl; 1] = [PortDecl::new("bounce", "speed_mps")];

impl Atomic for Counter {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &COUNTER_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &[]
    }
    fn ta(&self) -> Duration {
        Duration::INFINITY
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.clock = self.clock + e;
        for _ in bag.on(InPort(0)) {
            self.seen.push(self.clock);
        }
        Ok(())
    }
    fn lambda(&self, _out: &mut Outbox<'_, Msg>) {}
}

/// Closed-form bounce times up to `t_end` [s].
fn analytic_bounces(t_end: f64) -> Vec<f64> {
    let t1 = (2.0 * H0 / G).sqrt();
    let v1 = G * t1;
    let mut times = vec![t1];
    let mut k = 1;
    loop {
        let t = times[times.len() - 1] + 2.0 * E.powi(k) * v1 / G;
        if t > t_end {
            return times;
        }
        times.push(t);
        k += 1;
    }
}

fn main() -> ExitCode {
    let config = HybridConfig {
        h_max_s: 0.01,
        ..HybridConfig::default()
    };
    let ball = Hybrid::new(Ball, SVector::from([H0, 0.0]), config).expect("valid configuration");
    let mut top = Coupled::new("top");
    top.add_output_port(PortDecl::new("bounce", "speed_mps"));
    top.add_atomic("ball", ball);
    top.add_atomic("counter", Counter::default());
    top.connect("ball.bounce", "bounce")
        .connect("ball.bounce", "counter.bounce");
    let mut sim = Simulation::new(top).expect("valid model");
    sim.record_outputs(true);
    sim.run_until(Time::from_secs(T_END_S).expect("in range"))
        .expect("runs");

    let bounces = sim.take_outputs();
    let expected = analytic_bounces(T_END_S);
    let max_error = bounces
        .iter()
        .zip(&expected)
        .map(|(b, t)| (b.time.as_secs() - t).abs())
        .fold(0.0, f64::max);
    let counter_id = sim.find_model("top.counter").expect("counter exists");
    let counter: &Counter = sim.model(counter_id).expect("is a Counter");
    let same_instant = counter.seen.len() == bounces.len()
        && counter.seen.iter().zip(&bounces).all(|(c, b)| *c == b.time);
    let ball_id = sim.find_model("top.ball").expect("ball exists");
    let ball: &Hybrid<Ball, 2, 1> = sim.model(ball_id).expect("is the ball");

    for (k, (b, t)) in bounces.iter().zip(&expected).enumerate() {
        println!(
            "bounce={:<2} t_s={:.12} analytic_s={t:.12} error_s={:.1e} impact_speed_mps={:.6}",
            k + 1,
            b.time.as_secs(),
            (b.time.as_secs() - t).abs(),
            b.value
        );
    }
    let stats = ball.stats();
    println!(
        "integrator_steps={} look_aheads={} counter_events={} counter_same_instant={same_instant}",
        stats.steps.accepted,
        stats.look_aheads,
        counter.seen.len()
    );
    println!(
        "events={} expected={} max_event_time_error_s={max_error:.3e}",
        bounces.len(),
        expected.len()
    );
    let ok = bounces.len() == expected.len()
        && bounces.len() >= MIN_EVENTS
        && max_error <= MAX_ERROR_S
        && same_instant;
    if ok {
        ExitCode::SUCCESS
    } else {
        eprintln!("FAILED: need ≥ {MIN_EVENTS} bounces within {MAX_ERROR_S:e} s, seen by the counter at the same instants");
        ExitCode::FAILURE
    }
}
