//! The documented deterministic order of a bag: injections first (in injection order), then
//! senders by ascending model index (depth-first order of the tree), each sender's messages in
//! send order, and for one message its receivers in coupling order.

use evdevs::devs::{Coupled, Duration, InPort, ModelId, ObserverId, Receiver, Sender, Simulation};

use crate::support::{dur, id_of, model_at, receiver_label, secs, Call, Recorder, Scripted};

/// Children in declaration order: `zeta` (index 0), `sub.mid` (1), `alpha` (2), `r` (3), `r2` (4).
/// Names are deliberately not alphabetical, and couplings are declared in a different order
/// than the senders' indices, so only the documented rule can produce the expected bag.
fn model() -> Coupled<&'static str> {
    let mut top = Coupled::new("top");
    top.add_input("in");
    top.add_atomic(
        "zeta",
        Scripted::new()
            .output("out0")
            .output("out1")
            .fire(dur(1.0), vec![(0, "z1"), (1, "z2"), (0, "z3")]),
    );
    let mut sub = Coupled::new("sub");
    sub.add_output("o");
    sub.add_atomic(
        "mid",
        Scripted::new()
            .output("out")
            .fire(dur(1.0), vec![(0, "m1")]),
    );
    sub.connect("mid.out", "o");
    top.add_coupled(sub);
    top.add_atomic(
        "alpha",
        Scripted::new()
            .output("out")
            .fire(dur(1.0), vec![(0, "a1")]),
    );
    top.add_atomic("r", Scripted::new().input("in0").input("in1"));
    // r2 has its own internal event at 1 s: its bag is delivered through δcon.
    top.add_atomic("r2", Scripted::new().input("in").fire(dur(1.0), vec![]));
    top.connect("alpha.out", "r.in1")
        .connect("alpha.out", "r.in0")
        .connect("zeta.out0", "r.in1")
        .connect("zeta.out0", "r2.in")
        .connect("zeta.out1", "r.in0")
        .connect("sub.o", "r.in0")
        .connect("in", "r.in0");
    top
}

fn run() -> (Simulation<&'static str>, ObserverId) {
    let mut sim = Simulation::new(model()).unwrap();
    let obs = sim.add_observer(Recorder::default());
    sim.inject_named(secs(1.0), "in", "i1").unwrap();
    sim.inject_named(secs(1.0), "in", "i2").unwrap();
    sim.run().unwrap();
    (sim, obs)
}

#[test]
fn model_indices_follow_depth_first_declaration_order() {
    let sim = Simulation::new(model()).unwrap();
    assert_eq!(
        sim.model_paths(),
        ["top.zeta", "top.sub.mid", "top.alpha", "top.r", "top.r2"]
    );
}

#[test]
fn bag_holds_injections_then_senders_by_index_then_send_order_then_coupling_order() {
    let (sim, _) = run();
    let (p0, p1) = (InPort(0), InPort(1));
    let r = &model_at::<Scripted<&str>, _>(&sim, "top.r").log;
    assert_eq!(
        r,
        &vec![Call::Ext {
            e: dur(1.0),
            bag: vec![
                (p0, "i1"),
                (p0, "i2"),
                (p1, "z1"),
                (p0, "z2"),
                (p1, "z3"),
                (p0, "m1"),
                (p1, "a1"),
                (p0, "a1"),
            ]
        }]
    );
    let r2 = &model_at::<Scripted<&str>, _>(&sim, "top.r2").log;
    assert_eq!(
        r2,
        &vec![
            Call::Int,
            Call::Ext {
                e: Duration::ZERO,
                bag: vec![(p0, "z1"), (p0, "z3")]
            }
        ]
    );
}

#[test]
fn observer_sees_deliveries_in_the_same_order() {
    let (sim, obs) = run();
    let rec = sim.observer::<Recorder<&str>>(obs).unwrap();
    let got: Vec<(String, String, &str)> = rec
        .messages()
        .into_iter()
        .map(|(t, from, to, m)| {
            assert_eq!(t, secs(1.0));
            let from = match from {
                Sender::Injection(p) => format!("inject#{p}"),
                Sender::Model(id, _) => sim.model_name(id).to_string(),
            };
            (from, receiver_label(&sim, to), m)
        })
        .collect();
    let want: Vec<(String, String, &str)> = [
        ("inject#0", "r.in0", "i1"),
        ("inject#0", "r.in0", "i2"),
        ("zeta", "r.in1", "z1"),
        ("zeta", "r2.in", "z1"),
        ("zeta", "r.in0", "z2"),
        ("zeta", "r.in1", "z3"),
        ("zeta", "r2.in", "z3"),
        ("mid", "r.in0", "m1"),
        ("alpha", "r.in1", "a1"),
        ("alpha", "r.in0", "a1"),
    ]
    .into_iter()
    .map(|(a, b, c)| (a.to_string(), b.to_string(), c))
    .collect();
    assert_eq!(got, want);

    // One step at 1 s with the four imminent models in ascending index order.
    assert_eq!(rec.steps(), vec![(secs(1.0), vec![0, 1, 2, 4])]);
    // Receivers that are not imminent are reported as `Receiver::Model`.
    assert!(rec
        .messages()
        .iter()
        .all(|(_, _, to, _)| matches!(to, Receiver::Model(ModelId(3 | 4), _))));
    assert_eq!(id_of(&sim, "top.r"), ModelId(3));
}
