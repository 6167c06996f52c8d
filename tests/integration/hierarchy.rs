//! A hierarchy of coupled models behaves exactly like the same model written flat.

use evdevs::devs::{Coupled, ObserverId, RootOutputEvent, Simulation, Time};

use crate::support::{dur, model_at, named_trace, secs, Call, Named, Recorder, Scripted, Server};

/// The generator: three messages, 0.5 s apart.
fn gen() -> Scripted<u32> {
    Scripted::new()
        .output("out")
        .fire(dur(0.5), vec![(0, 1)])
        .fire(dur(0.5), vec![(0, 2)])
        .fire(dur(0.5), vec![(0, 3)])
}

fn sink() -> Scripted<u32> {
    Scripted::new().input("in0").input("in1")
}

/// gen → d1 (0.3 s) → d2 (0.2 s) → sink.in0 and root `out`; gen and d1 also feed sink.in1;
/// root `in` feeds d1.
fn flat() -> Coupled<u32> {
    let mut top = Coupled::new("top");
    top.add_input("in").add_output("out");
    top.add_atomic("gen", gen());
    top.add_atomic("d1", Server::new(dur(0.3)));
    top.add_atomic("d2", Server::new(dur(0.2)));
    top.add_atomic("sink", sink());
    top.connect("gen.out", "d1.in")
        .connect("gen.out", "sink.in1")
        .connect("d1.out", "d2.in")
        .connect("d1.out", "sink.in1")
        .connect("d2.out", "sink.in0")
        .connect("d2.out", "out")
        .connect("in", "d1.in");
    top
}

/// The same model with d1 inside `mid` and d2 inside `mid.inner` (same depth-first order of
/// atomics, same coupling order from every sender).
fn nested() -> Coupled<u32> {
    let mut inner = Coupled::new("inner");
    inner.add_input("a").add_output("b");
    inner.add_atomic("d2", Server::new(dur(0.2)));
    inner.connect("a", "d2.in").connect("d2.out", "b");

    let mut mid = Coupled::new("mid");
    mid.add_input("x")
        .add_input("inj")
        .add_output("y")
        .add_output("z");
    mid.add_atomic("d1", Server::new(dur(0.3)));
    mid.add_coupled(inner);
    mid.connect("x", "d1.in")
        .connect("inj", "d1.in")
        .connect("d1.out", "inner.a")
        .connect("d1.out", "z")
        .connect("inner.b", "y");

    let mut top = Coupled::new("top");
    top.add_input("in").add_output("out");
    top.add_atomic("gen", gen());
    top.add_coupled(mid);
    top.add_atomic("sink", sink());
    top.connect("gen.out", "mid.x")
        .connect("gen.out", "sink.in1")
        .connect("mid.z", "sink.in1")
        .connect("mid.y", "sink.in0")
        .connect("mid.y", "out")
        .connect("in", "mid.inj");
    top
}

type Outcome = (Vec<Named<u32>>, Vec<RootOutputEvent<u32>>, Vec<Call<u32>>);

fn run(model: Coupled<u32>) -> Outcome {
    let mut sim = Simulation::new(model).unwrap();
    let obs: ObserverId = sim.add_observer(Recorder::default());
    sim.record_outputs(true);
    // Coincides with gen's second message (1.0 s) and with nothing else at 1.9 s.
    sim.inject_named(secs(1.0), "in", 10).unwrap();
    sim.inject_named(secs(1.9), "in", 20).unwrap();
    sim.run().unwrap();
    let trace = named_trace(&sim, sim.observer::<Recorder<u32>>(obs).unwrap());
    let sink_log = model_at::<Scripted<u32>, _>(
        &sim,
        &sim.model_paths()
            .into_iter()
            .find(|p| p.ends_with(".sink"))
            .unwrap(),
    )
    .log
    .clone();
    (trace, sim.take_outputs(), sink_log)
}

#[test]
fn nested_model_has_the_paths_of_its_hierarchy() {
    let sim = Simulation::new(nested()).unwrap();
    assert_eq!(
        sim.model_paths(),
        ["top.gen", "top.mid.d1", "top.mid.inner.d2", "top.sink"]
    );
    assert_eq!(sim.coupled_paths(), ["top", "top.mid", "top.mid.inner"]);
    assert_eq!(
        sim.routes_of(sim.find_model("top.mid.d1").unwrap()),
        vec![(
            "out".to_string(),
            vec![
                "top.mid.inner.d2.in".to_string(),
                "top.sink.in1".to_string()
            ]
        )]
    );
}

#[test]
fn nested_model_gives_the_same_trace_as_the_flat_one() {
    let (flat_trace, flat_out, flat_sink) = run(flat());
    let (nested_trace, nested_out, nested_sink) = run(nested());
    assert!(
        flat_trace.len() > 30,
        "the scenario should exercise the kernel: {} events",
        flat_trace.len()
    );
    assert_eq!(flat_trace, nested_trace);
    assert_eq!(flat_out, nested_out);
    assert_eq!(flat_sink, nested_sink);
}

#[test]
fn flat_reference_trace_is_what_the_model_means() {
    // Hand-derived: d1 (0.3 s, FIFO) gets 1@0.5 → out 0.8; at 1.0 the bag is [10 (injection
    // first), 2 (gen)] → out 1.3, 1.6; 3@1.5 waits → out 1.9; at 1.9 d1 is confluent: it emits 3
    // and takes 20 → out 2.2. d2 adds 0.2 s to each (never more than one waiting).
    let (_, out, sink) = run(flat());
    let got: Vec<(Time, u32)> = out.iter().map(|o| (o.time, o.value)).collect();
    let want: Vec<(Time, u32)> = [(1.0, 1), (1.5, 10), (1.8, 2), (2.1, 3), (2.4, 20)]
        .into_iter()
        .map(|(t, v)| (secs(t), v))
        .collect();
    assert_eq!(got, want);
    // sink.in0 gets every d2 output, sink.in1 every gen and d1 output: 5 + 3 + 5 messages.
    let delivered: usize = sink
        .iter()
        .map(|c| match c {
            Call::Ext { bag, .. } => bag.len(),
            _ => 0,
        })
        .sum();
    assert_eq!(delivered, 13);
}
