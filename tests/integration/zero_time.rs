//! Zero-time loops are detected and reported with the models involved.

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Simulation,
    SimulationError,
};

use crate::support::{dur, secs, Scripted};

/// Active (σ = 0) after any input; sends one message when active. With `sustain`, it stays
/// active forever once started (each confluent transition restarts it).
struct Bouncer {
    active: bool,
    remaining: Option<u32>,
}

static IN: [PortDecl; 1] = [PortDecl::any("in")];
static OUT: [PortDecl; 1] = [PortDecl::any("out")];

impl Atomic for Bouncer {
    type Msg = u32;
    fn input_ports(&self) -> &[PortDecl] {
        &IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn ta(&self) -> Duration {
        if self.active {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.active = false;
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, u32>) -> Result<(), ModelError> {
        // With a finite budget the bouncer stops after that many bounces.
        if let Some(n) = self.remaining.as_mut() {
            if *n == 0 {
                return Ok(());
            }
            *n -= 1;
        }
        self.active = bag.on(InPort(0)).count() > 0;
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, u32>) {
        out.send(OutPort(0), 1);
    }
}

/// `ping` and `pong` coupled in a ring; `both_active` starts both at t = 0, otherwise only ping.
fn ring(both_active: bool, budget: Option<u32>) -> Coupled<u32> {
    let mut top = Coupled::new("top");
    top.add_atomic(
        "ping",
        Bouncer {
            active: true,
            remaining: budget,
        },
    );
    top.add_atomic(
        "pong",
        Bouncer {
            active: both_active,
            remaining: budget,
        },
    );
    top.connect("ping.out", "pong.in")
        .connect("pong.out", "ping.in");
    top
}

const LIMIT: u64 = 10;

#[test]
fn endless_ping_pong_at_one_instant_is_a_zero_time_loop_naming_both_models() {
    let mut sim = Simulation::new(ring(true, None)).unwrap();
    sim.set_max_steps_per_instant(LIMIT);
    let err = sim.run().unwrap_err();
    match &err {
        SimulationError::ZeroTimeLoop {
            time,
            limit,
            models,
        } => {
            assert_eq!(*time, secs(0.0));
            assert_eq!(*limit, LIMIT);
            assert_eq!(models, &["top.ping", "top.pong"]);
        }
        other => panic!("expected ZeroTimeLoop, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("top.ping") && msg.contains("top.pong"),
        "{msg}"
    );
    // Exactly LIMIT steps ran before the error.
    assert_eq!(sim.stats().steps, LIMIT);
    assert_eq!(sim.step(), Err(SimulationError::Poisoned));
}

#[test]
fn alternating_ping_pong_is_a_zero_time_loop() {
    // Only one of the two models is imminent in each step here.
    let mut sim = Simulation::new(ring(false, None)).unwrap();
    sim.set_max_steps_per_instant(LIMIT);
    let err = sim.run().unwrap_err();
    let SimulationError::ZeroTimeLoop { models, .. } = &err else {
        panic!("expected ZeroTimeLoop, got {err:?}");
    };
    assert!(!models.is_empty());
    assert!(models.iter().all(|m| m == "top.ping" || m == "top.pong"));
}

/// Pins a diagnostic gap: in the classic alternating ping-pong (ping fires, pong receives and
/// fires next step, and so on) the error lists only the model imminent in the last step, so the
/// user is never told which other model keeps the loop going.
#[test]
fn alternating_ping_pong_names_both_models() {
    let mut sim = Simulation::new(ring(false, None)).unwrap();
    sim.set_max_steps_per_instant(LIMIT);
    let err = sim.run().unwrap_err();
    let SimulationError::ZeroTimeLoop { models, .. } = &err else {
        panic!("expected ZeroTimeLoop, got {err:?}");
    };
    assert_eq!(models, &["top.ping", "top.pong"]);
}

#[test]
fn a_finite_zero_time_cascade_within_the_limit_is_fine() {
    // Each bouncer bounces 3 times: 1 + 3 + 3 = 7 steps at t = 0, below the limit of 10.
    let mut sim = Simulation::new(ring(false, Some(3))).unwrap();
    sim.set_max_steps_per_instant(LIMIT);
    sim.run().unwrap();
    assert_eq!(sim.stats().steps, 7);
    assert_eq!(sim.time(), secs(0.0));
}

/// Bursts of zero-time steps: at 1 s and 2 s, one internal event followed by five more at the
/// same instant (six steps per instant, twelve in all).
fn bursts() -> Coupled<u32> {
    let mut s = Scripted::new();
    for _ in 0..2 {
        s = s.fire(dur(1.0), vec![]);
        for _ in 0..5 {
            s = s.fire(Duration::ZERO, vec![]);
        }
    }
    let mut top = Coupled::new("top");
    top.add_atomic("burst", s);
    top
}

#[test]
fn the_step_bound_counts_steps_per_instant_not_per_run() {
    let mut sim = Simulation::new(bursts()).unwrap();
    sim.set_max_steps_per_instant(6);
    sim.run().unwrap();
    assert_eq!(sim.stats().steps, 12);
    assert_eq!(sim.time(), secs(2.0));

    let mut sim = Simulation::new(bursts()).unwrap();
    sim.set_max_steps_per_instant(5);
    let err = sim.run().unwrap_err();
    assert!(
        matches!(&err, SimulationError::ZeroTimeLoop { time, limit: 5, models }
            if *time == secs(1.0) && models == &["top.burst"]),
        "{err:?}"
    );
}
