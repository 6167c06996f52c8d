//! Property tests on random coupled topologies: determinism, monotone time, exact delivery,
//! and flat/nested equivalence.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, InPort, ModelError, ModelId, OutPort, Outbox, PortDecl,
    Receiver, Sender, Simulation, Time,
};
use proptest::prelude::*;

use crate::support::{named_trace, Event, Named, Recorder};

/// `origin` of an injected message.
const INJECTED: u32 = u32::MAX;
/// Cases per property (each case runs the model three times).
const CASES: u32 = 48;

/// A message: who first sent it, that sender's sequence number, and the hops it may still take.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
struct Msg {
    origin: u32,
    seq: u32,
    ttl: u8,
}

/// A FIFO relay: every received message with `ttl > 0` is queued with `ttl - 1` and re-sent
/// `delay` later on `out0`, and also on `out1` when its ttl is odd. It logs what it sent and
/// received.
struct Node {
    id: u32,
    delay: Duration,
    queue: VecDeque<u8>,
    sigma: Duration,
    seq: u32,
    sent: Vec<(u32, u8)>,
    received: Vec<(InPort, Msg)>,
}

static NODE_IN: [PortDecl; 2] = [PortDecl::any("in0"), PortDecl::any("in1")];
static NODE_OUT: [PortDecl; 2] = [PortDecl::any("out0"), PortDecl::any("out1")];

impl Node {
    fn new(id: u32, delay_ms: u64, initial: &[u8]) -> Node {
        let delay = Duration::from_millis(delay_ms);
        Node {
            id,
            delay,
            queue: initial.iter().copied().collect(),
            sigma: if initial.is_empty() {
                Duration::INFINITY
            } else {
                delay
            },
            seq: 0,
            sent: Vec::new(),
            received: Vec::new(),
        }
    }
}

/// Output ports a message with this ttl is sent on.
fn ports_for(ttl: u8) -> &'static [u32] {
    if ttl % 2 == 1 {
        &[0, 1]
    } else {
        &[0]
    }
}

impl Atomic for Node {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &NODE_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &NODE_OUT
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        let ttl = self.queue.pop_front().expect("δint only when busy");
        self.sent.push((self.seq, ttl));
        self.seq += 1;
        self.sigma = if self.queue.is_empty() {
            Duration::INFINITY
        } else {
            self.delay
        };
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        let was_idle = self.queue.is_empty();
        for (p, m) in bag.iter() {
            self.received.push((p, m.clone()));
            if m.ttl > 0 {
                self.queue.push_back(m.ttl - 1);
            }
        }
        if was_idle {
            if !self.queue.is_empty() {
                self.sigma = self.delay;
            }
        } else {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        let ttl = *self.queue.front().expect("λ only when busy");
        for &p in ports_for(ttl) {
            out.send(
                OutPort(p),
                Msg {
                    origin: self.id,
                    seq: self.seq,
                    ttl,
                },
            );
        }
    }
}

/// A random topology of `delays_ms.len()` nodes.
#[derive(Clone, Debug)]
struct Spec {
    delays_ms: Vec<u64>,
    initial: Vec<Vec<u8>>,
    /// Nodes `nested.0..nested.1` live in a coupled model `sub` (when nesting is on).
    nested: (usize, usize),
    /// `(src node, out port, dst node, in port)`, distinct, no self-coupling.
    couplings: Vec<(usize, u32, usize, u32)>,
    /// `(root input, dst node, in port)`, distinct.
    root_in: Vec<(u32, usize, u32)>,
    /// `(src node, out port, root output)`, distinct.
    root_out: Vec<(usize, u32, u32)>,
    /// `(time ms, root input, ttl)`.
    injections: Vec<(u64, u32, u8)>,
}

fn dedup<T: Ord>(mut v: Vec<T>) -> Vec<T> {
    v.sort();
    v.dedup();
    v
}

fn spec() -> impl Strategy<Value = Spec> {
    (2usize..=7)
        .prop_flat_map(|n| {
            (
                prop::collection::vec(1u64..=4, n),
                prop::collection::vec(prop::collection::vec(0u8..=3, 0..=3), n),
                (0..=n, 0..=n),
                prop::collection::vec((0..n, 0u32..2, 0..n, 0u32..2), 0..=16),
                prop::collection::vec((0u32..2, 0..n, 0u32..2), 0..=4),
                prop::collection::vec((0..n, 0u32..2, 0u32..2), 0..=4),
                prop::collection::vec((0u64..=12, 0u32..2, 0u8..=4), 0..=6),
            )
        })
        .prop_map(
            |(delays_ms, initial, (x, y), couplings, root_in, root_out, injections)| Spec {
                delays_ms,
                initial,
                nested: (x.min(y), x.max(y)),
                couplings: dedup(couplings.into_iter().filter(|c| c.0 != c.2).collect()),
                root_in: dedup(root_in),
                root_out: dedup(root_out),
                injections,
            },
        )
}

/// Build the model; with `nest`, nodes in `spec.nested` are put in a coupled model `sub`
/// (placed so that the depth-first order of the nodes is unchanged), and every coupling that
/// crosses its boundary goes through one `sub` port per atomic port.
fn build(spec: &Spec, nest: bool) -> Coupled<Msg> {
    let n = spec.delays_ms.len();
    let (a, b) = spec.nested;
    let inside = |i: usize| nest && a <= i && i < b;
    let node = |i: usize| Node::new(i as u32, spec.delays_ms[i], &spec.initial[i]);

    let mut sub = Coupled::new("sub");
    let mut sub_outs = BTreeSet::new();
    let mut sub_ins = BTreeSet::new();
    // Boundary ports, created on first use.
    let mut out_port = |sub: &mut Coupled<Msg>, i: usize, p: u32| -> String {
        let name = format!("o{i}_{p}");
        if sub_outs.insert(name.clone()) {
            sub.add_output(name.clone());
            sub.connect(format!("n{i}.out{p}"), name.clone());
        }
        format!("sub.{name}")
    };
    let mut in_port = |sub: &mut Coupled<Msg>, j: usize, q: u32| -> String {
        let name = format!("i{j}_{q}");
        if sub_ins.insert(name.clone()) {
            sub.add_input(name.clone());
            sub.connect(name.clone(), format!("n{j}.in{q}"));
        }
        format!("sub.{name}")
    };

    for i in (0..n).filter(|&i| inside(i)) {
        sub.add_atomic(format!("n{i}"), node(i));
    }
    let mut top_edges: Vec<(String, String)> = Vec::new();
    for &(i, p, j, q) in &spec.couplings {
        let (src, dst) = (format!("n{i}.out{p}"), format!("n{j}.in{q}"));
        match (inside(i), inside(j)) {
            (true, true) => {
                sub.connect(src, dst);
            }
            (false, false) => top_edges.push((src, dst)),
            (true, false) => top_edges.push((out_port(&mut sub, i, p), dst)),
            (false, true) => top_edges.push((src, in_port(&mut sub, j, q))),
        }
    }
    for &(r, j, q) in &spec.root_in {
        let dst = if inside(j) {
            in_port(&mut sub, j, q)
        } else {
            format!("n{j}.in{q}")
        };
        top_edges.push((format!("in{r}"), dst));
    }
    for &(i, p, r) in &spec.root_out {
        let src = if inside(i) {
            out_port(&mut sub, i, p)
        } else {
            format!("n{i}.out{p}")
        };
        top_edges.push((src, format!("out{r}")));
    }

    let mut top = Coupled::new("top");
    top.add_input("in0")
        .add_input("in1")
        .add_output("out0")
        .add_output("out1");
    let mut sub = Some(sub);
    for i in 0..n {
        if inside(i) {
            if let Some(s) = sub.take() {
                top.add_coupled(s);
            }
        } else {
            top.add_atomic(format!("n{i}"), node(i));
        }
    }
    for (s, d) in top_edges {
        top.connect(s, d);
    }
    top
}

/// What one node logged: (sent `(seq, ttl)`, received `(port, msg)`).
type NodeLog = (Vec<(u32, u8)>, Vec<(InPort, Msg)>);

/// Everything a run produced.
struct Outcome {
    events: Vec<Event<Msg>>,
    named: Vec<Named<Msg>>,
    /// Per node: (sent, received).
    logs: Vec<NodeLog>,
    /// Spec node index of each model index.
    node_of: Vec<usize>,
}

fn run(spec: &Spec, nest: bool) -> Outcome {
    let mut sim = Simulation::new(build(spec, nest)).expect("random topology builds");
    let obs = sim.add_observer(Recorder::default());
    for (k, &(ms, r, ttl)) in spec.injections.iter().enumerate() {
        let msg = Msg {
            origin: INJECTED,
            seq: k as u32,
            ttl,
        };
        sim.inject(
            Time::ZERO + Duration::from_millis(ms),
            evdevs::devs::RootInput(r),
            msg,
        )
        .unwrap();
    }
    sim.run().expect("random topology runs");
    let node_of: Vec<usize> = (0..sim.len() as u32)
        .map(|m| sim.model_name(ModelId(m))[1..].parse().unwrap())
        .collect();
    let mut logs: Vec<NodeLog> = vec![(Vec::new(), Vec::new()); node_of.len()];
    for (m, &i) in node_of.iter().enumerate() {
        let node = sim.model::<Node>(ModelId(m as u32)).unwrap();
        logs[i] = (node.sent.clone(), node.received.clone());
    }
    let rec = sim.observer::<Recorder<Msg>>(obs).unwrap();
    Outcome {
        named: named_trace(&sim, rec),
        events: rec.events.clone(),
        logs,
        node_of,
    }
}

/// A receiver in spec terms: `(Some(node), in port)` or `(None, root output)`.
type Rx = (Option<usize>, u32);

fn rx_of(o: &Outcome, to: Receiver) -> Rx {
    match to {
        Receiver::Model(m, p) => (Some(o.node_of[m.index()]), p.0),
        Receiver::RootOutput(r) => (None, r),
    }
}

/// Check that every sent message reached exactly its coupled receivers, and that every
/// delivery matches what the receiving model logged.
fn check_deliveries(spec: &Spec, o: &Outcome) -> Result<(), TestCaseError> {
    let mut expected: BTreeMap<(usize, u32), Vec<Rx>> = BTreeMap::new();
    for &(i, p, j, q) in &spec.couplings {
        expected.entry((i, p)).or_default().push((Some(j), q));
    }
    for &(i, p, r) in &spec.root_out {
        expected.entry((i, p)).or_default().push((None, r));
    }
    let mut expected_in: BTreeMap<u32, Vec<Rx>> = BTreeMap::new();
    for &(r, j, q) in &spec.root_in {
        expected_in.entry(r).or_default().push((Some(j), q));
    }

    // Observed receivers per sent message (sender node, port, seq) and per injection.
    let mut seen: BTreeMap<(usize, u32, u32), Vec<Rx>> = BTreeMap::new();
    let mut seen_in: BTreeMap<u32, Vec<Rx>> = BTreeMap::new();
    let mut per_receiver: Vec<Vec<(InPort, Msg)>> = vec![Vec::new(); o.logs.len()];
    for e in &o.events {
        let Event::Message { t, from, to, msg } = e else {
            continue;
        };
        let rx = rx_of(o, *to);
        if let (Some(j), Receiver::Model(_, p)) = (rx.0, to) {
            per_receiver[j].push((*p, msg.clone()));
        }
        match from {
            Sender::Model(m, p) => {
                let i = o.node_of[m.index()];
                prop_assert_eq!(msg.origin as usize, i, "a node only sends its own messages");
                seen.entry((i, p.0, msg.seq)).or_default().push(rx);
            }
            Sender::Injection(r) => {
                prop_assert_eq!(msg.origin, INJECTED);
                let (ms, port, _) = spec.injections[msg.seq as usize];
                prop_assert_eq!(*r, port);
                prop_assert_eq!(*t, Time::ZERO + Duration::from_millis(ms));
                seen_in.entry(msg.seq).or_default().push(rx);
            }
        }
    }

    let mut want: BTreeMap<(usize, u32, u32), Vec<Rx>> = BTreeMap::new();
    for (i, (sent, _)) in o.logs.iter().enumerate() {
        for &(seq, ttl) in sent {
            for &p in ports_for(ttl) {
                let mut rx = expected.get(&(i, p)).cloned().unwrap_or_default();
                if !rx.is_empty() {
                    rx.sort();
                    want.insert((i, p, seq), rx);
                }
            }
        }
    }
    for v in seen.values_mut() {
        v.sort();
    }
    prop_assert_eq!(&seen, &want);

    let mut want_in: BTreeMap<u32, Vec<Rx>> = BTreeMap::new();
    for (k, &(_, r, _)) in spec.injections.iter().enumerate() {
        let mut rx = expected_in.get(&r).cloned().unwrap_or_default();
        if !rx.is_empty() {
            rx.sort();
            want_in.insert(k as u32, rx);
        }
    }
    for v in seen_in.values_mut() {
        v.sort();
    }
    prop_assert_eq!(&seen_in, &want_in);

    // What each model found in its bags is exactly what the observer saw delivered to it.
    for (j, (_, received)) in o.logs.iter().enumerate() {
        prop_assert_eq!(received, &per_receiver[j], "node {}", j);
    }
    Ok(())
}

/// Step times never decrease, and every transition happens at the time of its step.
fn check_time(o: &Outcome) -> Result<(), TestCaseError> {
    let mut now: Option<Time> = None;
    for e in &o.events {
        match e {
            Event::Step { t, imminent } => {
                if let Some(prev) = now {
                    prop_assert!(*t >= prev, "step at {} after {}", t, prev);
                }
                prop_assert!(imminent.windows(2).all(|w| w[0] < w[1]));
                now = Some(*t);
            }
            Event::Message { t, .. } => prop_assert_eq!(Some(*t), now),
            Event::Transition { t, next, .. } => {
                prop_assert_eq!(Some(*t), now);
                prop_assert!(next > t, "positive delays: next {} after {}", next, t);
            }
        }
    }
    Ok(())
}

/// The trace grouped by instant, each group sorted (the order of events within an instant may
/// legitimately differ between a flat and a nested coupling structure).
fn by_instant(named: &[Named<Msg>]) -> BTreeMap<Time, Vec<String>> {
    let mut m: BTreeMap<Time, Vec<String>> = BTreeMap::new();
    for e in named {
        let t = match e {
            Named::Step(t, ..) | Named::Message(t, ..) | Named::Transition(t, ..) => *t,
        };
        m.entry(t).or_default().push(format!("{e:?}"));
    }
    for v in m.values_mut() {
        v.sort();
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn random_topologies_run_twice_give_identical_traces(spec in spec()) {
        let a = run(&spec, true);
        let b = run(&spec, true);
        prop_assert_eq!(&a.events, &b.events);
        prop_assert_eq!(&a.logs, &b.logs);
    }

    #[test]
    fn random_topologies_keep_time_monotone_and_deliver_exactly_along_couplings(spec in spec()) {
        for nest in [false, true] {
            let o = run(&spec, nest);
            check_time(&o)?;
            check_deliveries(&spec, &o)?;
        }
    }

    #[test]
    fn nesting_does_not_change_what_happens_at_each_instant(spec in spec()) {
        let flat = run(&spec, false);
        let nested = run(&spec, true);
        prop_assert_eq!(&flat.node_of, &nested.node_of, "same depth-first order");
        prop_assert_eq!(by_instant(&flat.named), by_instant(&nested.named));
        for (f, n) in flat.logs.iter().zip(&nested.logs) {
            prop_assert_eq!(&f.0, &n.0, "same messages sent");
            let (mut fr, mut nr) = (f.1.clone(), n.1.clone());
            fr.sort();
            nr.sort();
            prop_assert_eq!(fr, nr, "same messages received");
        }
    }
}
