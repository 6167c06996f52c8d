//! Combinational models (`Atomic::combinational`): evaluated within the step their input
//! arrives in, with the same messages at the same instants, the same transitions and the same
//! results as the zero-time steps of an ordinary kernel; loops of them are simulated as
//! ordinary models.

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Receiver,
    Sender, Simulation, Time, Transition,
};

use crate::support::{dur, receiver_label, secs, sender_label, Recorder, Scripted};

static INS: [PortDecl; 2] = [PortDecl::any("a"), PortDecl::any("b")];
static OUT: [PortDecl; 1] = [PortDecl::any("out")];

/// `out = gain · (a + b)` of the last values received; emits when the output changes.
struct Gain {
    gain: i64,
    a: i64,
    b: i64,
    emitted: Option<i64>,
    comb: bool,
    /// Number of `δext` calls.
    ext_calls: u32,
}

impl Gain {
    fn new(gain: i64, comb: bool) -> Self {
        Gain {
            gain,
            a: 0,
            b: 0,
            emitted: Some(0),
            comb,
            ext_calls: 0,
        }
    }
    fn value(&self) -> i64 {
        self.gain * (self.a + self.b)
    }
}

impl Atomic for Gain {
    type Msg = i64;
    fn input_ports(&self) -> &[PortDecl] {
        &INS
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn ta(&self) -> Duration {
        if self.emitted != Some(self.value()) {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted = Some(self.value());
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, i64>) -> Result<(), ModelError> {
        self.ext_calls += 1;
        if let Some(&v) = bag.last_on(InPort(0)) {
            self.a = v;
        }
        if let Some(&v) = bag.last_on(InPort(1)) {
            self.b = v;
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, i64>) {
        out.send(OutPort(0), self.value());
    }
    fn combinational(&self) -> bool {
        self.comb
    }
}

/// A source sending 1, 2, 3 at t = 1, 2, 3 s (and 3 again at 4 s: no change downstream).
fn source() -> Scripted<i64> {
    Scripted::new()
        .output("out")
        .fire(dur(1.0), vec![(0, 1)])
        .fire(dur(1.0), vec![(0, 2)])
        .fire(dur(1.0), vec![(0, 3)])
        .fire(dur(1.0), vec![(0, 3)])
}

/// A recording sink.
fn sink() -> Scripted<i64> {
    Scripted::new().input("in")
}

/// What a run shows from outside: every message `(t, sender, receiver, value)` sorted (the
/// fused steps deliver in another order within an instant), every transition
/// `(t, model, kind)` sorted, and the sink's bags.
type Outside = (
    Vec<(Time, String, String, i64)>,
    Vec<(Time, String, &'static str)>,
);

fn outside(sim: &Simulation<i64>, rec: &Recorder<i64>) -> Outside {
    let mut msgs: Vec<_> = rec
        .messages()
        .into_iter()
        .map(|(t, from, to, m): (Time, Sender, Receiver, i64)| {
            (t, sender_label(sim, from), receiver_label(sim, to), m)
        })
        .collect();
    msgs.sort();
    let mut trans: Vec<_> = rec
        .transitions()
        .into_iter()
        .map(|(t, m, kind, _)| (t, sim.model_path(m), kind.as_str()))
        .collect();
    trans.sort();
    (msgs, trans)
}

fn run(top: Coupled<i64>) -> (Simulation<i64>, Outside, Vec<(Time, i64)>, u64) {
    let mut sim = Simulation::new(top).expect("builds");
    let id = sim.add_observer(Recorder::<i64>::default());
    sim.run().expect("runs");
    let rec: &Recorder<i64> = sim.observer(id).expect("recorder");
    let seen = outside(&sim, rec);
    let sink_id = sim.find_model("top.sink").expect("sink");
    let received = rec
        .messages()
        .into_iter()
        .filter(|(_, _, to, _)| matches!(to, Receiver::Model(m, _) if *m == sink_id))
        .map(|(t, _, _, v)| (t, v))
        .collect();
    let steps = sim.stats().steps;
    (sim, seen, received, steps)
}

/// source → g1 → g2 → g3 → sink.
fn chain(comb: bool) -> Coupled<i64> {
    let mut top = Coupled::new("top");
    top.add_atomic("source", source());
    for (name, gain) in [("g1", 2), ("g2", 3), ("g3", -1)] {
        top.add_atomic(name, Gain::new(gain, comb));
    }
    top.add_atomic("sink", sink());
    top.connect("source.out", "g1.a")
        .connect("g1.out", "g2.a")
        .connect("g2.out", "g3.a")
        .connect("g3.out", "sink.in");
    top
}

#[test]
fn a_combinational_chain_answers_in_the_step_of_its_input_with_the_same_messages() {
    let (_, ordinary, got_ordinary, steps_ordinary) = run(chain(false));
    let (_, fused, got_fused, steps_fused) = run(chain(true));
    assert_eq!(
        got_fused,
        vec![(secs(1.0), -6), (secs(2.0), -12), (secs(3.0), -18)]
    );
    assert_eq!(got_fused, got_ordinary);
    assert_eq!(
        fused, ordinary,
        "same messages and transitions at the same instants"
    );
    // 4 source events; the ordinary kernel spends one more step per link that changes.
    assert_eq!(steps_fused, 4);
    assert_eq!(steps_ordinary, 4 + 3 * 3);
}

#[test]
fn a_combinational_model_waits_for_all_its_inputs_of_the_step() {
    // source → a (×1) → c.a and source → b (×10) → c.b: c sees both in one bag, once per instant.
    let diamond = |comb: bool| {
        let mut top = Coupled::new("top");
        top.add_atomic("source", source());
        // Declared out of rank order (c first) so that index order is not topological order.
        top.add_atomic("c", Gain::new(1, comb));
        top.add_atomic("a", Gain::new(1, comb));
        top.add_atomic("b", Gain::new(10, comb));
        top.add_atomic("sink", sink());
        top.connect("source.out", "a.a")
            .connect("source.out", "b.a")
            .connect("a.out", "c.a")
            .connect("b.out", "c.b")
            .connect("c.out", "sink.in");
        top
    };
    let (sim_o, ordinary, got_o, _) = run(diamond(false));
    let (sim_f, fused, got_f, _) = run(diamond(true));
    assert_eq!(
        got_f,
        vec![(secs(1.0), 11), (secs(2.0), 22), (secs(3.0), 33)]
    );
    assert_eq!(got_f, got_o);
    assert_eq!(fused, ordinary);
    let calls = |sim: &Simulation<i64>| {
        let id = sim.find_model("top.c").expect("c");
        sim.model::<Gain>(id).expect("a Gain").ext_calls
    };
    assert_eq!(calls(&sim_f), 3, "one δext per instant with a change");
    assert_eq!(calls(&sim_f), calls(&sim_o));
}

#[test]
fn a_loop_of_combinational_models_is_simulated_as_ordinary_models() {
    // g1 ⇄ g2 (gain 1 and 0: the loop settles after one round), g2 → g3 (downstream of it).
    let looped = |comb: bool| {
        let mut top = Coupled::new("top");
        top.add_atomic("source", source());
        top.add_atomic("g1", Gain::new(1, comb));
        top.add_atomic("g2", Gain::new(0, comb));
        top.add_atomic("g3", Gain::new(5, comb));
        top.add_atomic("sink", sink());
        top.connect("source.out", "g1.a")
            .connect("g1.out", "g2.a")
            .connect("g2.out", "g1.b")
            .connect("g1.out", "g3.a")
            .connect("g3.out", "sink.in");
        top
    };
    let (_, ordinary, got_o, steps_o) = run(looped(false));
    let (_, fused, got_f, steps_f) = run(looped(true));
    assert_eq!(
        got_f,
        vec![(secs(1.0), 5), (secs(2.0), 10), (secs(3.0), 15)]
    );
    assert_eq!((fused, got_f, steps_f), (ordinary, got_o, steps_o));
}

#[test]
fn a_combinational_model_that_is_also_due_runs_as_an_ordinary_one() {
    // g starts with an output to emit (ta = 0 at t = 0) and gets input at t = 0 from a source
    // firing at once: it is imminent, so it takes δcon and emits at the next step.
    let mut top = Coupled::new("top");
    top.add_atomic(
        "source",
        Scripted::new().output("out").fire(dur(0.0), vec![(0, 4)]),
    );
    let mut g = Gain::new(2, true);
    g.emitted = None;
    top.add_atomic("g", g);
    top.add_atomic("sink", sink());
    top.connect("source.out", "g.a").connect("g.out", "sink.in");
    let mut sim = Simulation::new(top).expect("builds");
    let id = sim.add_observer(Recorder::<i64>::default());
    sim.run().expect("runs");
    let rec: &Recorder<i64> = sim.observer(id).expect("recorder");
    let g = sim.find_model("top.g").expect("g");
    let kinds: Vec<Transition> = rec
        .transitions()
        .into_iter()
        .filter(|(_, m, _, _)| *m == g)
        .map(|(_, _, k, _)| k)
        .collect();
    assert_eq!(kinds, vec![Transition::Confluent, Transition::Internal]);
    let sink = sim.find_model("top.sink").expect("sink");
    let got: Vec<i64> = rec
        .messages()
        .into_iter()
        .filter(|(_, _, to, _)| matches!(to, Receiver::Model(m, _) if *m == sink))
        .map(|(_, _, _, v)| v)
        .collect();
    // First the initial output (0), then the answer to 4.
    assert_eq!(got, vec![0, 8]);
}
