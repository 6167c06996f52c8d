//! `run_until`, `run_while`, `step`, and what happens when a model panics.

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, ModelError, OutPort, Outbox, PortDecl, Simulation,
    SimulationError, Time,
};

use crate::support::{dur, model_at, secs, Call, Scripted};

/// One model firing at 1 s, 2 s and 3 s.
fn ticker() -> Coupled<u32> {
    let mut top = Coupled::new("top");
    top.add_atomic(
        "tick",
        Scripted::new()
            .fire(dur(1.0), vec![])
            .fire(dur(1.0), vec![])
            .fire(dur(1.0), vec![]),
    );
    top
}

#[test]
fn run_until_includes_events_at_the_bound_and_advances_the_clock() {
    let mut sim = Simulation::new(ticker()).unwrap();
    sim.run_until(secs(2.0)).unwrap();
    assert_eq!(
        sim.stats().internal_transitions,
        2,
        "the event at 2 s is included"
    );
    assert_eq!(sim.time(), secs(2.0));
    assert_eq!(sim.next_time(), secs(3.0));

    // No event in (2, 2.5]: the clock still moves to the bound.
    sim.run_until(secs(2.5)).unwrap();
    assert_eq!(sim.stats().steps, 2);
    assert_eq!(sim.time(), secs(2.5));

    // A bound in the past changes nothing.
    sim.run_until(secs(1.0)).unwrap();
    assert_eq!(sim.time(), secs(2.5));

    sim.run().unwrap();
    assert_eq!(sim.stats().internal_transitions, 3);
    assert_eq!(
        sim.time(),
        secs(3.0),
        "run() leaves the clock at the last event"
    );
    assert_eq!(sim.next_time(), Time::INFINITY);
}

#[test]
fn run_until_just_before_an_event_does_not_run_it() {
    let mut sim = Simulation::new(ticker()).unwrap();
    let just_before = Time::from_ticks(secs(1.0).ticks() - 1);
    sim.run_until(just_before).unwrap();
    assert_eq!(sim.stats().steps, 0);
    assert_eq!(sim.time(), just_before);
}

#[test]
fn elapsed_time_after_run_until_counts_from_the_last_transition() {
    let mut top = ticker();
    top.add_input("in");
    top.add_atomic("rx", Scripted::<u32>::new().input("in"));
    top.connect("in", "rx.in");
    let mut sim = Simulation::new(top).unwrap();
    sim.run_until(secs(5.0)).unwrap();
    sim.inject_named(secs(5.0), "in", 1).unwrap();
    sim.run().unwrap();
    let log = &model_at::<Scripted<u32>, _>(&sim, "top.rx").log;
    assert!(
        matches!(&log[..], [Call::Ext { e, .. }] if *e == dur(5.0)),
        "{log:?}"
    );
}

#[test]
fn run_while_checks_the_predicate_before_each_step() {
    let mut sim = Simulation::new(ticker()).unwrap();
    sim.run_while(|s| s.stats().internal_transitions < 2)
        .unwrap();
    assert_eq!(sim.stats().internal_transitions, 2);
    assert_eq!(sim.time(), secs(2.0));

    // A predicate that always holds stops when nothing is scheduled.
    sim.run_while(|_| true).unwrap();
    assert_eq!(sim.stats().internal_transitions, 3);

    // A predicate that never holds runs nothing.
    let mut sim = Simulation::new(ticker()).unwrap();
    sim.run_while(|_| false).unwrap();
    assert_eq!(sim.stats().steps, 0);
}

#[test]
fn step_returns_each_time_then_none() {
    let mut sim = Simulation::new(ticker()).unwrap();
    assert_eq!(sim.step(), Ok(Some(secs(1.0))));
    assert_eq!(sim.step(), Ok(Some(secs(2.0))));
    assert_eq!(sim.step(), Ok(Some(secs(3.0))));
    assert_eq!(sim.step(), Ok(None));
    assert_eq!(sim.step(), Ok(None), "idempotent once finished");

    let mut empty = Simulation::new(Coupled::<u32>::new("empty")).unwrap();
    assert!(empty.is_empty());
    assert_eq!(empty.step(), Ok(None));
    let mut passive = Coupled::<u32>::new("top");
    passive.add_atomic("idle", Scripted::<u32>::new());
    let mut passive = Simulation::new(passive).unwrap();
    assert_eq!(passive.next_time(), Time::INFINITY);
    assert_eq!(passive.step(), Ok(None));
    assert_eq!(passive.stats().steps, 0);
}

/// Panics in the transition named by `phase` at its first internal event (1 s).
struct Bomb {
    phase: &'static str,
    fired: bool,
}

static BOMB_OUT: [PortDecl; 1] = [PortDecl::any("out")];

impl Atomic for Bomb {
    type Msg = u32;
    fn input_ports(&self) -> &[PortDecl] {
        &[]
    }
    fn output_ports(&self) -> &[PortDecl] {
        &BOMB_OUT
    }
    fn ta(&self) -> Duration {
        if self.fired {
            if self.phase == "ta" {
                panic!("boom in ta");
            }
            Duration::INFINITY
        } else {
            Duration::from_secs(1.0).unwrap()
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        if self.phase == "delta_int" {
            panic!("boom in delta_int");
        }
        self.fired = true;
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, u32>) -> Result<(), ModelError> {
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, u32>) {
        if self.phase == "lambda" {
            panic!("boom in {}", "lambda");
        }
        out.send(OutPort(0), 0);
    }
}

fn bomb(phase: &'static str) -> Simulation<u32> {
    let mut inner = Coupled::new("inner");
    inner.add_atomic("ok", Scripted::<u32>::new().fire(dur(0.5), vec![]));
    inner.add_atomic(
        "bomb",
        Bomb {
            phase,
            fired: false,
        },
    );
    let mut top = Coupled::new("top");
    top.add_coupled(inner);
    Simulation::new(top).unwrap()
}

#[test]
fn a_panicking_model_is_reported_by_path_and_phase_then_the_simulation_is_poisoned() {
    for phase in ["lambda", "delta_int", "ta"] {
        let mut sim = bomb(phase);
        let err = sim.run().unwrap_err();
        match &err {
            SimulationError::ModelPanicked {
                model,
                phase: p,
                time,
                message,
            } => {
                assert_eq!(model, "top.inner.bomb");
                assert_eq!(*p, phase);
                assert_eq!(*time, secs(1.0));
                assert_eq!(message, &format!("boom in {phase}"));
            }
            other => panic!("expected ModelPanicked, got {other:?}"),
        }
        assert!(err.to_string().contains("top.inner.bomb"));
        // The step at 0.5 s completed normally; a panic in `ta` comes after δint was counted.
        let done = if phase == "ta" { 2 } else { 1 };
        assert_eq!(sim.stats().internal_transitions, done, "{phase}");
        assert_eq!(sim.step(), Err(SimulationError::Poisoned));
    }
}

/// Regression: `run`, `run_until` and `run_while` on a poisoned simulation used to return
/// `Ok(())` (and `run_until` moved the clock) whenever nothing was left scheduled, because only
/// `step` checked the poison flag.
#[test]
fn every_run_method_refuses_a_poisoned_simulation_even_with_nothing_scheduled() {
    let mut sim = bomb("delta_int");
    assert!(matches!(
        sim.run(),
        Err(SimulationError::ModelPanicked { .. })
    ));
    assert_eq!(
        sim.next_time(),
        Time::INFINITY,
        "the premise: nothing is scheduled"
    );
    assert_eq!(sim.run(), Err(SimulationError::Poisoned));
    assert_eq!(sim.run_until(secs(10.0)), Err(SimulationError::Poisoned));
    assert_eq!(sim.time(), secs(1.0), "a poisoned clock does not move");
    assert_eq!(sim.run_while(|_| true), Err(SimulationError::Poisoned));
}

#[test]
fn sending_on_an_undeclared_output_port_is_an_error_naming_the_model() {
    let mut top = Coupled::<u32>::new("top");
    // One declared output (index 0); the script sends on index 1.
    top.add_atomic(
        "liar",
        Scripted::new().output("out").fire(dur(1.0), vec![(1, 5)]),
    );
    let mut sim = Simulation::new(top).unwrap();
    let err = sim.run().unwrap_err();
    assert_eq!(
        err,
        SimulationError::BadOutputPort {
            model: "top.liar".into(),
            port: 1,
            declared: 1
        }
    );
    assert!(err.to_string().contains("top.liar"));
    assert_eq!(sim.step(), Err(SimulationError::Poisoned));
}

#[test]
fn a_time_advance_beyond_the_horizon_is_an_error_naming_the_model() {
    // First event 10 ps before the last representable instant, then 20 ps more.
    let near_end = Duration::from_ticks(u64::MAX - 11);
    let mut top = Coupled::<u32>::new("top");
    top.add_atomic(
        "late",
        Scripted::new()
            .fire(near_end, vec![])
            .fire(Duration::from_ticks(20), vec![]),
    );
    let mut sim = Simulation::new(top).unwrap();
    let err = sim.run().unwrap_err();
    assert!(
        matches!(&err, SimulationError::TimeOverflow { model, time }
            if model == "top.late" && time.ticks() == u64::MAX - 11),
        "{err:?}"
    );
    assert_eq!(sim.step(), Err(SimulationError::Poisoned));
}

/// Fails (returns an error) in the transition named by `phase` at its first internal event
/// (1 s), or in `delta_ext` when a message arrives.
struct Failing {
    phase: &'static str,
    fired: bool,
}

#[derive(Debug)]
struct Broken(&'static str);
impl std::fmt::Display for Broken {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "broken in {}", self.0)
    }
}
impl std::error::Error for Broken {}

impl Atomic for Failing {
    type Msg = u32;
    fn input_ports(&self) -> &[PortDecl] {
        &BOMB_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &BOMB_OUT
    }
    fn ta(&self) -> Duration {
        if self.fired {
            Duration::INFINITY
        } else {
            Duration::from_secs(1.0).unwrap()
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.fired = true;
        if self.phase == "delta_int" {
            return Err(Box::new(Broken("delta_int")));
        }
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, u32>) -> Result<(), ModelError> {
        if self.phase == "delta_ext" {
            return Err("broken in delta_ext".into());
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, u32>) {
        out.send(OutPort(0), 0);
    }
}

static BOMB_IN: [PortDecl; 1] = [PortDecl::any("in")];

#[test]
fn a_failing_transition_is_reported_by_path_phase_and_time_then_the_simulation_is_poisoned() {
    for phase in ["delta_int", "delta_ext"] {
        let mut inner = Coupled::new("inner");
        // The sender fires at 0.5 s into the failing model's input.
        inner.add_atomic(
            "ok",
            Scripted::<u32>::new()
                .output("out")
                .fire(dur(0.5), vec![(0, 7)]),
        );
        inner.add_atomic(
            "m",
            Failing {
                phase,
                fired: false,
            },
        );
        inner.connect("ok.out", "m.in");
        let mut top = Coupled::new("top");
        top.add_coupled(inner);
        let mut sim = Simulation::new(top).unwrap();
        let err = sim.run().unwrap_err();
        // δext at 0.5 s; the internal event comes ta = 1 s after it.
        let expected_t = if phase == "delta_ext" { 0.5 } else { 1.5 };
        match &err {
            SimulationError::ModelFailed {
                model,
                phase: p,
                time,
                error: source,
            } => {
                assert_eq!(model, "top.inner.m");
                assert_eq!(*p, phase);
                assert_eq!(*time, secs(expected_t));
                assert_eq!(source.to_string(), format!("broken in {phase}"));
                if phase == "delta_int" {
                    assert!(source.downcast_ref::<Broken>().is_some());
                }
            }
            other => panic!("expected ModelFailed, got {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("top.inner.m") && msg.contains(phase), "{msg}");
        assert_eq!(sim.step(), Err(SimulationError::Poisoned));
    }
}
