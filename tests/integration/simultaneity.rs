//! Exact time: events scheduled "at 0.1 s + 0.2 s" and "at 0.3 s" are one instant.

use evdevs::devs::{Coupled, Duration, Simulation, Time};

use crate::support::{dur, id_of, model_at, Call, Recorder, Scripted};

#[test]
fn point_one_plus_point_two_and_point_three_fire_in_the_same_step() {
    let t01 = Time::from_secs(0.1).unwrap();
    let d02 = Duration::from_secs(0.2).unwrap();
    let t03 = Time::from_secs(0.3).unwrap();
    assert_eq!(
        t01 + d02,
        t03,
        "the premise of the test: exact tick arithmetic"
    );

    let mut top = Coupled::<u32>::new("top");
    // `a` fires at 0.1 s, then 0.2 s later; `b` fires once, 0.3 s after t = 0.
    top.add_atomic(
        "a",
        Scripted::new()
            .fire(Duration::from_secs(0.1).unwrap(), vec![])
            .fire(d02, vec![]),
    );
    top.add_atomic(
        "b",
        Scripted::new().fire(Duration::from_secs(0.3).unwrap(), vec![]),
    );
    let mut sim = Simulation::new(top).unwrap();
    let obs = sim.add_observer(Recorder::default());
    sim.run().unwrap();

    let (a, b) = (id_of(&sim, "top.a"), id_of(&sim, "top.b"));
    let rec = sim.observer::<Recorder<u32>>(obs).unwrap();
    assert_eq!(rec.steps(), vec![(t01, vec![a.0]), (t03, vec![a.0, b.0])]);
    assert_eq!(sim.stats().steps, 2);
    assert_eq!(sim.time(), t03);
}

#[test]
fn injection_at_point_one_plus_point_two_meets_an_internal_event_at_point_three() {
    // The injected message and `rx`'s own internal event coincide: one step, one δcon.
    let mut top = Coupled::<u32>::new("top");
    top.add_input("in");
    top.add_atomic(
        "rx",
        Scripted::new()
            .input("in")
            .fire(Duration::from_secs(0.3).unwrap(), vec![]),
    );
    top.connect("in", "rx.in");
    let mut sim = Simulation::new(top).unwrap();
    let at = Time::from_secs(0.1).unwrap() + Duration::from_secs(0.2).unwrap();
    sim.inject_named(at, "in", 5).unwrap();
    sim.run().unwrap();
    assert_eq!(sim.stats().steps, 1);
    assert_eq!(sim.stats().confluent_transitions, 1);
    let log = &model_at::<Scripted<u32>, _>(&sim, "top.rx").log;
    assert_eq!(log.len(), 2);
    assert_eq!(log[0], Call::Int);
}

#[test]
fn float_sum_that_is_not_point_three_still_lands_on_the_point_three_tick() {
    // 0.1 + 0.2 = 0.30000000000000004 in f64, yet it rounds to the same picosecond.
    let float_sum = 0.1 + 0.2;
    assert_ne!(float_sum, 0.3);
    let mut top = Coupled::<u32>::new("top");
    top.add_atomic("a", Scripted::new().fire(dur(float_sum), vec![]));
    top.add_atomic("b", Scripted::new().fire(dur(0.3), vec![]));
    let mut sim = Simulation::new(top).unwrap();
    sim.run().unwrap();
    assert_eq!(sim.stats().steps, 1);
    assert_eq!(sim.stats().internal_transitions, 2);
}
