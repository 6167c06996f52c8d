//! `Atomic::settle`: the end-of-instant hook (docs/ARCHITECTURE.md, "Settling models").

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, ModelError, ModelId, Observer, OutPort, Outbox, PortDecl,
    Simulation, Time, Transition,
};

use crate::support::{dur, model_at, secs, Scripted, Server};

/// Counts the messages it gets at each instant; its real time advance is known only once it
/// has settled (before that it claims a provisional 1000 s the kernel must not use).
struct Lazy {
    stale: bool,
    sigma: Duration,
    /// Time advance chosen at each settle, taken from the front (then `after`).
    plan: Vec<Duration>,
    after: Duration,
    seen: u32,
    /// Messages seen at each settle, and its time.
    settles: Vec<(Time, u32)>,
    now: Time,
}

impl Lazy {
    fn new(plan: Vec<Duration>, after: Duration) -> Self {
        Lazy {
            stale: false,
            sigma: Duration::INFINITY,
            plan,
            after,
            seen: 0,
            settles: Vec::new(),
            now: Time::ZERO,
        }
    }
}

static IN: [PortDecl; 1] = [PortDecl::any("in")];
static OUT: [PortDecl; 1] = [PortDecl::any("out")];

impl Atomic for Lazy {
    type Msg = u32;
    fn input_ports(&self) -> &[PortDecl] {
        &IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn ta(&self) -> Duration {
        if self.stale {
            dur(1000.0)
        } else {
            self.sigma
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.now = self.now + self.sigma;
        self.stale = true;
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, u32>) -> Result<(), ModelError> {
        self.now = self.now + e;
        self.seen += bag.len() as u32;
        self.stale = true;
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, u32>) {
        out.send(OutPort(0), self.settles.len() as u32);
    }
    fn settles(&self) -> bool {
        true
    }
    fn settle(&mut self) -> Result<(), ModelError> {
        assert!(self.stale, "settle only after a transition");
        self.settles.push((self.now, self.seen));
        self.seen = 0;
        self.stale = false;
        self.sigma = if self.plan.is_empty() {
            self.after
        } else {
            self.plan.remove(0)
        };
        Ok(())
    }
}

/// `gen` fires at 1 s and 2 s; its message reaches `lazy` directly and through two zero-delay
/// relays, so `lazy` gets input at the first and the third step of each instant.
fn rig(lazy: Lazy) -> Simulation<u32> {
    let mut top = Coupled::new("top");
    top.add_atomic(
        "gen",
        Scripted::new()
            .output("out")
            .fire(dur(1.0), vec![(0, 7)])
            .fire(dur(1.0), vec![(0, 8)]),
    );
    top.add_atomic("r1", Server::<u32>::new(Duration::ZERO));
    top.add_atomic("r2", Server::<u32>::new(Duration::ZERO));
    top.add_atomic("lazy", lazy);
    top.add_output("out");
    top.connect("gen.out", "lazy.in")
        .connect("gen.out", "r1.in")
        .connect("r1.out", "r2.in")
        .connect("r2.out", "lazy.in")
        .connect("lazy.out", "out");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim
}

#[test]
fn settles_once_per_instant_after_every_zero_time_reply() {
    let mut sim = rig(Lazy::new(vec![], dur(0.25)));
    sim.run_until(secs(1.9)).unwrap();
    let lazy = model_at::<Lazy, _>(&sim, "top.lazy");
    // t = 1: both messages (direct and relayed) before the one settle; t = 1.25: its own
    // internal event, settled with nothing received; then every 0.25 s.
    assert_eq!(lazy.settles[0], (secs(1.0), 2));
    let times: Vec<Time> = lazy.settles.iter().map(|s| s.0).collect();
    assert_eq!(
        times,
        [1.0, 1.25, 1.5, 1.75].map(secs).to_vec(),
        "the settled ta (0.25 s) is used, never the provisional 1000 s"
    );
    assert!(lazy.settles[1..].iter().all(|s| s.1 == 0));
    let outs: Vec<Time> = sim.take_outputs().iter().map(|o| o.time).collect();
    assert_eq!(outs, [1.25, 1.5, 1.75].map(secs).to_vec());
}

#[test]
fn a_zero_settled_ta_fires_at_the_same_instant_and_settles_again() {
    // First settle asks for an immediate internal event, then the model goes passive.
    let mut sim = rig(Lazy::new(vec![Duration::ZERO], Duration::INFINITY));
    sim.run_until(secs(1.5)).unwrap();
    let lazy = model_at::<Lazy, _>(&sim, "top.lazy");
    assert_eq!(lazy.settles, vec![(secs(1.0), 2), (secs(1.0), 0)]);
    let outs = sim.take_outputs();
    assert_eq!(outs.len(), 1);
    assert_eq!((outs[0].time, outs[0].value), (secs(1.0), 1));
    // Passive after its second settle: the provisional 1000 s never became an event.
    assert!(sim
        .next_event_time(crate::support::id_of(&sim, "top.lazy"))
        .is_infinite());
    sim.run_until(secs(5000.0)).unwrap();
    let lazy = model_at::<Lazy, _>(&sim, "top.lazy");
    assert_eq!(lazy.settles.len(), 3, "one more settle, at t = 2 only");
    assert_eq!(lazy.settles[2], (secs(2.0), 2));
}

/// `gen` fires at 1 s into `a` and `b`; `a` (lower index) settles to an immediate internal
/// event whose output goes to `b`.
fn chained() -> Simulation<u32> {
    let mut top = Coupled::new("top");
    top.add_atomic(
        "gen",
        Scripted::new().output("out").fire(dur(1.0), vec![(0, 7)]),
    );
    top.add_atomic("a", Lazy::new(vec![Duration::ZERO], Duration::INFINITY));
    top.add_atomic("b", Lazy::new(vec![], Duration::INFINITY));
    top.connect("gen.out", "a.in")
        .connect("gen.out", "b.in")
        .connect("a.out", "b.in");
    Simulation::new(top).unwrap()
}

#[test]
fn a_model_restarting_the_instant_defers_the_others_settle() {
    let mut sim = chained();
    sim.run_until(secs(2.0)).unwrap();
    let a = model_at::<Lazy, _>(&sim, "top.a");
    assert_eq!(a.settles, vec![(secs(1.0), 1), (secs(1.0), 0)]);
    // `b` settles once, after `a`'s reply: both its messages seen.
    let b = model_at::<Lazy, _>(&sim, "top.b");
    assert_eq!(b.settles, vec![(secs(1.0), 2)]);
}

/// Records `on_settle` and the `next` of `on_transition`.
#[derive(Default)]
struct Settles {
    settled: Vec<(Time, ModelId, Time)>,
    transitions: Vec<(Time, ModelId, Time)>,
}

impl Observer<u32> for Settles {
    fn on_transition(&mut self, t: Time, m: ModelId, _k: Transition, next: Time) {
        self.transitions.push((t, m, next));
    }
    fn on_settle(&mut self, t: Time, m: ModelId, next: Time) {
        self.settled.push((t, m, next));
    }
}

#[test]
fn observers_hear_the_settled_next_event_time() {
    let mut sim = rig(Lazy::new(vec![], dur(0.25)));
    let id = sim.add_observer(Settles::default());
    sim.run_until(secs(1.6)).unwrap();
    let lazy = crate::support::id_of(&sim, "top.lazy");
    let obs = sim.observer::<Settles>(id).unwrap();
    let settled: Vec<(Time, Time)> = obs
        .settled
        .iter()
        .filter(|s| s.1 == lazy)
        .map(|s| (s.0, s.2))
        .collect();
    assert_eq!(
        settled,
        vec![
            (secs(1.0), secs(1.25)),
            (secs(1.25), secs(1.5)),
            (secs(1.5), secs(1.75))
        ]
    );
    // The transition hook saw the provisional 1000 s; the settled time is what fired.
    assert!(obs
        .transitions
        .iter()
        .any(|&(t, m, next)| m == lazy && t == secs(1.0) && next == secs(1001.0)));
}
