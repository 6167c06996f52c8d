//! Injecting messages into root inputs and observing root outputs.

use evdevs::devs::{
    Coupled, InPort, RootInput, RootOutputEvent, Simulation, SimulationError, Time, Transition,
};

use crate::support::{dur, id_of, model_at, secs, Call, Recorder, Scripted, Server};

/// `m` fires at 1 s (sending 7 on `out`) and is fed by root `input`; `echo` serves every
/// injected message for 0.25 s and re-emits it on root `echoed`; root `direct` is a
/// feed-through from root `input`.
fn model() -> Coupled<u32> {
    let mut top = Coupled::new("top");
    top.add_input("input")
        .add_output("out")
        .add_output("echoed")
        .add_output("direct");
    top.add_atomic(
        "m",
        Scripted::new()
            .input("in")
            .output("out")
            .fire(dur(1.0), vec![(0, 7)]),
    );
    top.add_atomic("echo", Server::<u32>::new(dur(0.25)));
    top.connect("input", "m.in")
        .connect("input", "echo.in")
        .connect("input", "direct")
        .connect("m.out", "out")
        .connect("echo.out", "echoed");
    top
}

#[test]
fn injection_is_delivered_at_exactly_its_time_with_the_right_elapsed_time() {
    let mut sim = Simulation::new(model()).unwrap();
    let obs = sim.add_observer(Recorder::default());
    sim.inject_named(secs(2.5), "input", 42).unwrap();
    sim.run().unwrap();

    // m's last transition was its internal event at 1 s, so e = 1.5 s.
    let log = &model_at::<Scripted<u32>, _>(&sim, "top.m").log;
    assert_eq!(
        log,
        &vec![
            Call::Int,
            Call::Ext {
                e: dur(1.5),
                bag: vec![(InPort(0), 42)]
            }
        ]
    );
    let m = id_of(&sim, "top.m");
    let rec = sim.observer::<Recorder<u32>>(obs).unwrap();
    let m_trans: Vec<_> = rec
        .transitions()
        .into_iter()
        .filter(|t| t.1 == m)
        .map(|t| (t.0, t.2))
        .collect();
    assert_eq!(
        m_trans,
        vec![
            (secs(1.0), Transition::Internal),
            (secs(2.5), Transition::External)
        ]
    );
}

#[test]
fn root_outputs_are_recorded_with_their_times() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.record_outputs(true);
    sim.inject_named(secs(2.5), "input", 42).unwrap();
    sim.run().unwrap();
    let out = sim.take_outputs();
    let ev = |t: f64, port: u32, value: u32| RootOutputEvent {
        time: secs(t),
        port,
        value,
    };
    // Ports: out = 0, echoed = 1, direct = 2.
    assert_eq!(out, vec![ev(1.0, 0, 7), ev(2.5, 2, 42), ev(2.75, 1, 42)]);
    assert_eq!(sim.stats().outputs, 3);
    assert!(sim.take_outputs().is_empty(), "take_outputs drains");
}

#[test]
fn outputs_are_not_recorded_unless_asked() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.inject_named(secs(2.5), "input", 42).unwrap();
    sim.run().unwrap();
    assert!(sim.take_outputs().is_empty());
    assert_eq!(sim.stats().outputs, 3, "counted even when not recorded");
}

#[test]
fn injection_at_the_current_time_is_allowed_and_into_the_past_is_an_error() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.run_until(secs(3.0)).unwrap();
    assert_eq!(sim.time(), secs(3.0));
    let err = sim.inject_named(secs(2.0), "input", 1).unwrap_err();
    assert_eq!(
        err,
        SimulationError::InjectInPast {
            at: secs(2.0),
            now: secs(3.0)
        }
    );
    assert!(err.to_string().contains("2s") && err.to_string().contains("3s"));

    sim.record_outputs(true);
    sim.inject_named(secs(3.0), "input", 9).unwrap();
    assert_eq!(sim.next_time(), secs(3.0));
    sim.run().unwrap();
    let out = sim.take_outputs();
    assert_eq!(out[0].time, secs(3.0));
    assert_eq!(out[0].value, 9);
}

#[test]
fn unknown_input_name_suggests_the_nearest_port() {
    let mut sim = Simulation::new(model()).unwrap();
    let err = sim.inject_named(secs(1.0), "inptu", 1).unwrap_err();
    assert_eq!(
        err,
        SimulationError::UnknownInput {
            port: "inptu".into(),
            suggestion: Some("input".into())
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("\"inptu\""), "{msg}");
    assert!(msg.contains("did you mean \"input\""), "{msg}");

    // Nothing close: no suggestion.
    let err = sim.input("zzzzzzzz").unwrap_err();
    assert!(matches!(
        err,
        SimulationError::UnknownInput {
            suggestion: None,
            ..
        }
    ));
    // A port handle out of range is an error too, not a panic.
    assert!(matches!(
        sim.inject(secs(1.0), RootInput(9), 1),
        Err(SimulationError::UnknownInput { .. })
    ));
}

#[test]
fn injections_for_one_instant_keep_injection_order_across_calls() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.record_outputs(true);
    let input = sim.input("input").unwrap();
    // Injected out of time order; same-time ones must keep their relative order.
    sim.inject(secs(2.0), input, 3).unwrap();
    sim.inject(secs(1.5), input, 1).unwrap();
    sim.inject(secs(2.0), input, 4).unwrap();
    sim.inject(secs(1.5), input, 2).unwrap();
    sim.run().unwrap();
    let direct: Vec<(Time, u32)> = sim
        .take_outputs()
        .into_iter()
        .filter(|o| o.port == 2)
        .map(|o| (o.time, o.value))
        .collect();
    assert_eq!(
        direct,
        vec![
            (secs(1.5), 1),
            (secs(1.5), 2),
            (secs(2.0), 3),
            (secs(2.0), 4)
        ]
    );
}

#[test]
fn injection_at_infinity_is_an_error_not_a_lost_message() {
    let mut sim = Simulation::new(model()).unwrap();
    let err = sim
        .inject_named(evdevs::devs::Time::INFINITY, "input", 1)
        .unwrap_err();
    assert_eq!(err, SimulationError::InjectAtInfinity);
    assert!(err.to_string().contains("never be delivered"));
}
