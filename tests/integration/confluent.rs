//! Which transition function runs when an input bag meets (or precedes) an internal event.

use evdevs::devs::{Coupled, Duration, InPort, Simulation, Time, Transition};

use crate::support::{dur, id_of, model_at, secs, Call, Recorder, Scripted};

/// `src` fires at 1 s and sends "x" to `both` (internal event also at 1 s: confluent), to
/// `early` (internal event at 2 s: external first, with e = 1 s) and to `custom` (internal event
/// at 1 s, user-defined δcon).
fn model() -> Coupled<&'static str> {
    let mut top = Coupled::new("top");
    top.add_atomic(
        "src",
        Scripted::new().output("out").fire(dur(1.0), vec![(0, "x")]),
    );
    top.add_atomic("both", Scripted::new().input("in").fire(dur(1.0), vec![]));
    top.add_atomic("early", Scripted::new().input("in").fire(dur(2.0), vec![]));
    top.add_atomic(
        "custom",
        Scripted::new()
            .input("in")
            .fire(dur(1.0), vec![])
            .custom_confluent(),
    );
    top.connect("src.out", "both.in")
        .connect("src.out", "early.in")
        .connect("src.out", "custom.in");
    top
}

#[test]
fn coinciding_input_and_internal_event_give_default_confluent_int_then_ext_zero() {
    let mut sim = Simulation::new(model()).unwrap();
    let obs = sim.add_observer(Recorder::default());
    sim.run().unwrap();

    let both = id_of(&sim, "top.both");
    let log = &model_at::<Scripted<&str>, _>(&sim, "top.both").log;
    assert_eq!(
        log,
        &vec![
            Call::Int,
            Call::Ext {
                e: Duration::ZERO,
                bag: vec![(InPort(0), "x")]
            }
        ],
        "default δcon must be δint followed by δext(0, bag)"
    );
    let rec = sim.observer::<Recorder<&str>>(obs).unwrap();
    let trans: Vec<_> = rec
        .transitions()
        .into_iter()
        .filter(|t| t.1 == both)
        .collect();
    assert_eq!(
        trans,
        vec![(secs(1.0), both, Transition::Confluent, Time::INFINITY)]
    );
}

#[test]
fn user_defined_confluent_replaces_int_and_ext() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.run().unwrap();
    let log = &model_at::<Scripted<&str>, _>(&sim, "top.custom").log;
    assert_eq!(
        log,
        &vec![Call::Con {
            bag: vec![(InPort(0), "x")]
        }]
    );
}

#[test]
fn input_before_internal_event_gives_external_with_elapsed_time() {
    let mut sim = Simulation::new(model()).unwrap();
    let obs = sim.add_observer(Recorder::default());
    sim.run().unwrap();

    let early = id_of(&sim, "top.early");
    let log = &model_at::<Scripted<&str>, _>(&sim, "top.early").log;
    assert_eq!(
        log,
        &vec![
            Call::Ext {
                e: dur(1.0),
                bag: vec![(InPort(0), "x")]
            },
            Call::Int
        ]
    );
    let rec = sim.observer::<Recorder<&str>>(obs).unwrap();
    let trans: Vec<_> = rec
        .transitions()
        .into_iter()
        .filter(|t| t.1 == early)
        .collect();
    // The external transition keeps the internal event at 2 s (σ reduced by e).
    assert_eq!(
        trans,
        vec![
            (secs(1.0), early, Transition::External, secs(2.0)),
            (secs(2.0), early, Transition::Internal, Time::INFINITY),
        ]
    );
}

#[test]
fn elapsed_time_is_measured_from_the_last_transition_not_from_zero() {
    // `src` sends at 1 s and 2.5 s; `rx` has an internal event at 1.75 s in between.
    let mut top = Coupled::new("top");
    top.add_atomic(
        "src",
        Scripted::new()
            .output("out")
            .fire(dur(1.0), vec![(0, 1u32)])
            .fire(dur(1.5), vec![(0, 2u32)]),
    );
    top.add_atomic("rx", Scripted::new().input("in").fire(dur(1.75), vec![]));
    top.connect("src.out", "rx.in");
    let mut sim = Simulation::new(top).unwrap();
    sim.run().unwrap();
    let log = &model_at::<Scripted<u32>, _>(&sim, "top.rx").log;
    assert_eq!(
        log,
        &vec![
            Call::Ext {
                e: dur(1.0),
                bag: vec![(InPort(0), 1)]
            },
            Call::Int,
            Call::Ext {
                e: dur(0.75),
                bag: vec![(InPort(0), 2)]
            },
        ]
    );
}

#[test]
fn stats_count_a_confluent_transition_as_internal_and_external() {
    let mut sim = Simulation::new(model()).unwrap();
    sim.run().unwrap();
    let s = sim.stats();
    // Internal: src@1, both@1 (con), custom@1 (con), early@2. External: both, custom (con), early.
    assert_eq!(s.confluent_transitions, 2);
    assert_eq!(s.internal_transitions, 4);
    assert_eq!(s.external_transitions, 3);
    assert_eq!(s.messages, 3);
    assert_eq!(s.steps, 2);
}
