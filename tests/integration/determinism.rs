//! The same model run twice gives the same trace, event for event.

use evdevs::devs::{Coupled, Simulation, Time};
use evdevs::devstone::{self, Kind};

use crate::support::{dur, secs, Event, Recorder, Scripted, Server};

/// Several servers fed by two generators with coinciding and non-coinciding events, so that
/// confluent transitions, multi-message bags and same-instant ties all occur.
fn busy_model() -> Coupled<u32> {
    let mut top = Coupled::new("top");
    top.add_input("in").add_output("out");
    let mut g1 = Scripted::new().output("out");
    let mut g2 = Scripted::new().output("out");
    for k in 0..20u32 {
        g1 = g1.fire(dur(0.25), vec![(0, k)]);
        g2 = g2.fire(dur(0.5), vec![(0, 100 + k), (0, 200 + k)]);
    }
    top.add_atomic("g1", g1);
    top.add_atomic("g2", g2);
    for (name, service) in [("s1", 0.3), ("s2", 0.25), ("s3", 0.5)] {
        top.add_atomic(name, Server::<u32>::new(dur(service)));
    }
    top.connect("g1.out", "s1.in")
        .connect("g2.out", "s1.in")
        .connect("g2.out", "s2.in")
        .connect("s1.out", "s3.in")
        .connect("s2.out", "s3.in")
        .connect("in", "s2.in")
        .connect("s3.out", "out");
    top
}

fn trace_of(model: Coupled<u32>, injections: &[(Time, u32)]) -> Vec<Event<u32>> {
    let mut sim = Simulation::new(model).unwrap();
    let obs = sim.add_observer(Recorder::default());
    for &(t, v) in injections {
        sim.inject_named(t, "in", v).unwrap();
    }
    sim.run().unwrap();
    let rec = sim.observer_mut::<Recorder<u32>>(obs).unwrap();
    std::mem::take(&mut rec.events)
}

#[test]
fn busy_model_run_twice_gives_identical_traces() {
    let inj = [(secs(1.0), 7), (secs(1.0), 8), (secs(2.5), 9)];
    let a = trace_of(busy_model(), &inj);
    let b = trace_of(busy_model(), &inj);
    assert!(a.len() > 200, "non-trivial trace: {} events", a.len());
    assert_eq!(a, b);
}

#[test]
fn devstone_run_twice_gives_identical_traces() {
    let run = || {
        let mut sim = Simulation::new(devstone::build(Kind::HoMod, 4, 4).unwrap()).unwrap();
        sim.set_max_steps_per_instant(u64::MAX);
        let obs = sim.add_observer(Recorder::<u64>::default());
        for p in 0..sim.root_inputs().len() as u32 {
            sim.inject(Time::ZERO, evdevs::devs::RootInput(p), 0)
                .unwrap();
        }
        sim.run().unwrap();
        let stats = sim.stats();
        let events = std::mem::take(&mut sim.observer_mut::<Recorder<u64>>(obs).unwrap().events);
        (stats, events)
    };
    let (sa, a) = run();
    let (sb, b) = run();
    assert_eq!(sa, sb);
    assert_eq!(a, b);
    assert_eq!(
        sa.internal_transitions,
        devstone::expected(Kind::HoMod, 4, 4).internal_transitions
    );
}
