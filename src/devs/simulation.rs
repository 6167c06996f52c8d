//! The flattened simulation and its event loop.
//!
//! # One step
//! 1. `t` = the earliest of: the now list (models due at the instant just processed), the heap
//!    of future events, and the next injection.
//! 2. Imminent models = the now list ∪ heap entries at `t`, sorted by index.
//! 3. Injections at `t` are delivered, then `λ` of each imminent model (ascending index) and its
//!    messages are copied along the precomputed routes into receivers' bags.
//! 4. Combinational receivers ([`Atomic::combinational`]) are evaluated in rank order: `δext`,
//!    and when that leaves `ta = 0`, `λ` (delivered at once) and `δint` (ARCHITECTURE.md §5).
//! 5. Imminent models run `δcon` (input arrived) or `δint`; other receivers run `δext(e)`.
//! 6. Each model that ran is rescheduled: `ta = 0` goes to the now list, a finite `ta` to the
//!    heap (`change_priority`), `ta = ∞` leaves the heap.
//!
//! Cost per step: O((k + r) · log n) for k imminent models, r receivers and n scheduled models,
//! and O(k + r) (plus a sort of the k indices) when every rescheduled model stays at the same
//! instant, since the now list bypasses the heap. Nothing is allocated once the bags and scratch
//! buffers have grown to their working size.

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};

use tracing::{debug, trace, Level};

use super::atomic::{Atomic, Bag, Delivery, Message, ModelError, Outbox};
use super::combinational::Combinational;
use super::coupled::Coupled;
use super::error::{did_you_mean, BuildError, SimulationError};
use super::flatten::{flatten, Dest, RouteTable, Tree};
use super::observer::{ModelId, Observer, ObserverId, Receiver, Sender, Transition};
use super::port::{InPort, OutPort, PortDecl};
use super::scheduler::{IndexSorter, Scheduler};
use super::time::{Duration, Time};

/// Tracing target of the kernel.
pub const TRACE_TARGET: &str = "evdevs::devs";

/// Default bound on steps at one instant before a zero-time loop is reported.
pub const DEFAULT_MAX_STEPS_PER_INSTANT: u64 = 1_000_000;

/// Steps before the zero-time bound over which firing models are collected for the error.
const LOOP_WINDOW: u64 = 64;

/// Counters of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Steps executed (instants, counting each zero-time step separately).
    pub steps: u64,
    /// Internal transitions, counting each confluent transition as one.
    pub internal_transitions: u64,
    /// External transitions, counting each confluent transition as one.
    pub external_transitions: u64,
    /// Confluent transitions (included in both counts above).
    pub confluent_transitions: u64,
    /// Messages delivered to atomic models (injected ones included).
    pub messages: u64,
    /// Messages that reached root output ports.
    pub outputs: u64,
}

/// Handle of a root input port, for [`Simulation::inject`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RootInput(pub u32);

/// A message observed on a root output port.
#[derive(Clone, Debug, PartialEq)]
pub struct RootOutputEvent<M> {
    /// When it was emitted.
    pub time: Time,
    /// Index of the root output port.
    pub port: u32,
    /// The value.
    pub value: M,
}

/// What the kernel is calling, for the error when a model panics or fails (one byte, stored
/// before every model call).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    None,
    Lambda,
    DeltaInt,
    DeltaCon,
    DeltaExt,
    Settle,
    Ta,
}

impl Phase {
    fn as_str(self) -> &'static str {
        match self {
            Phase::None => "",
            Phase::Lambda => "lambda",
            Phase::DeltaInt => "delta_int",
            Phase::DeltaCon => "delta_con",
            Phase::DeltaExt => "delta_ext",
            Phase::Settle => "settle",
            Phase::Ta => "ta",
        }
    }
}

/// The first message of an instant for model `m`, about to be pushed on its empty `bag`: an
/// external receiver (`external`: not imminent) goes on the `touched` list. A bag's first room
/// is one message (not the four of a first push): most models of a large tree never hold more
/// at once (48 bytes less a bag, 4 MB for DEVStone HO 300×300's 89,402 bags); a bag that needs
/// more grows as usual. Out of line, so that the delivery loop keeps its values in registers.
#[cold]
#[inline(never)]
fn first_message<M>(
    bag: &mut Vec<Delivery<M>>,
    touched: &mut Vec<u32>,
    comb: &mut Combinational,
    m: u32,
    external: bool,
) {
    if external {
        if comb.is(m) {
            comb.push(m);
        } else {
            touched.push(m);
        }
    }
    if bag.capacity() == 0 {
        bag.reserve_exact(1);
    }
}

/// `t + ta` left the finite time range (the caller names the model).
#[derive(Clone, Copy, Debug)]
struct Overflow;

/// Which route table a delivery uses.
#[derive(Clone, Copy)]
enum Table {
    Models,
    RootInputs,
}

/// A flattened, runnable model; see the module docs for the step semantics.
pub struct Simulation<M: Message> {
    models: Vec<Box<dyn Atomic<Msg = M>>>,
    tree: Tree,
    out_base: Vec<u32>,
    routes: RouteTable,
    root_inputs: Vec<PortDecl>,
    root_outputs: Vec<PortDecl>,
    root_in_routes: RouteTable,

    tl: Vec<Time>,
    tn: Vec<Time>,
    bags: Vec<Vec<Delivery<M>>>,
    heap: Scheduler,
    now_list: Vec<u32>,
    now_time: Time,
    injections: BTreeMap<(Time, u64), (u32, M)>,
    injection_seq: u64,
    time: Time,

    imminent: Vec<u32>,
    /// Orders the imminent models (a bitmap over model indices).
    sorter: IndexSorter,
    touched: Vec<u32>,
    /// Per model: does it [`settle`](Atomic::settle)?
    settles: Vec<bool>,
    /// Per model: has it transitioned at this instant and not settled yet?
    unsettled: Vec<bool>,
    /// The models with `unsettled` set, in the order of their first transition.
    settle_list: Vec<u32>,
    /// The combinational models' evaluation order and the ones pending in this step.
    comb: Combinational,
    outbuf: Vec<(OutPort, M)>,

    max_steps_per_instant: u64,
    instant_steps: u64,
    loop_suspects: Vec<u32>,
    last_step: Time,
    stats: Stats,
    observers: Vec<Box<dyn Observer<M>>>,
    record_outputs: bool,
    outputs: Vec<RootOutputEvent<M>>,
    poisoned: bool,
    trace_on: bool,
    current: (u32, Phase),
}

impl<M: Message> Simulation<M> {
    /// Validate and flatten `root`, then initialise every model at t = 0 (`tn = ta()`).
    pub fn new(root: Coupled<M>) -> Result<Self, BuildError> {
        let f = flatten(root)?;
        let n = f.models.len();
        let mut sim = Simulation {
            tl: vec![Time::ZERO; n],
            tn: vec![Time::INFINITY; n],
            bags: (0..n).map(|_| Vec::new()).collect(),
            // Sized below, to the models scheduled at t = 0.
            heap: Scheduler::with_capacity(0),
            models: f.models,
            tree: f.tree,
            out_base: f.out_base,
            routes: f.routes,
            root_inputs: f.root_inputs,
            root_outputs: f.root_outputs,
            root_in_routes: f.root_in_routes,
            now_list: Vec::new(),
            now_time: Time::ZERO,
            injections: BTreeMap::new(),
            injection_seq: 0,
            time: Time::ZERO,
            imminent: Vec::new(),
            sorter: IndexSorter::new(n),
            touched: Vec::new(),
            settles: Vec::new(),
            unsettled: vec![false; n],
            settle_list: Vec::new(),
            comb: Combinational::default(),
            outbuf: Vec::new(),
            max_steps_per_instant: DEFAULT_MAX_STEPS_PER_INSTANT,
            instant_steps: 0,
            loop_suspects: Vec::new(),
            last_step: Time::INFINITY,
            stats: Stats::default(),
            observers: Vec::new(),
            record_outputs: false,
            outputs: Vec::new(),
            poisoned: false,
            trace_on: false,
            current: (0, Phase::None),
        };
        sim.settles = sim.models.iter().map(|m| m.settles()).collect();
        let comb: Vec<bool> = sim
            .models
            .iter()
            .map(|m| m.combinational() && !m.settles())
            .collect();
        sim.comb = Combinational::new(&comb, &sim.out_base, &sim.routes);
        if !sim.comb.demoted().is_empty() {
            let paths: Vec<String> = sim
                .comb
                .demoted()
                .iter()
                .map(|&m| sim.tree.atomic_path(m))
                .collect();
            debug!(target: TRACE_TARGET, models = ?paths,
                "on or below a loop of combinational models: simulated as ordinary models");
        }
        for i in 0..n {
            sim.tn[i] = Time::ZERO + sim.models[i].ta();
        }
        // The queue grows (once, amortised) if more models are ever scheduled at one time than at
        // t = 0; a model tree that starts passive, as DEVStone, reserves nothing.
        let scheduled = sim.tn.iter().filter(|t| !t.is_infinite()).count();
        sim.heap = Scheduler::with_capacity(scheduled);
        for i in 0..n {
            let t = sim.tn[i];
            if !t.is_infinite() {
                sim.heap.set(i as u32, t);
            }
        }
        Ok(sim)
    }

    // ---- configuration and inspection -------------------------------------------------------

    /// Bound on steps at one instant before [`SimulationError::ZeroTimeLoop`] (default
    /// [`DEFAULT_MAX_STEPS_PER_INSTANT`]).
    pub fn set_max_steps_per_instant(&mut self, limit: u64) {
        self.max_steps_per_instant = limit.max(1);
    }
    /// Keep every root output message for [`Simulation::take_outputs`] (off by default).
    pub fn record_outputs(&mut self, on: bool) {
        self.record_outputs = on;
    }
    /// Root output messages recorded since the last call.
    pub fn take_outputs(&mut self) -> Vec<RootOutputEvent<M>> {
        std::mem::take(&mut self.outputs)
    }
    /// Register an observer.
    pub fn add_observer(&mut self, obs: impl Observer<M>) -> ObserverId {
        self.observers.push(Box::new(obs));
        ObserverId(self.observers.len() - 1)
    }
    /// A registered observer, as its concrete type.
    pub fn observer<T: Observer<M>>(&self, id: ObserverId) -> Option<&T> {
        self.observers
            .get(id.0)
            .and_then(|o| o.as_any().downcast_ref())
    }
    /// A registered observer, mutably.
    pub fn observer_mut<T: Observer<M>>(&mut self, id: ObserverId) -> Option<&mut T> {
        self.observers
            .get_mut(id.0)
            .and_then(|o| o.as_any_mut().downcast_mut())
    }
    /// Current simulation time: the last step, or the bound of the last `run_until`.
    pub fn time(&self) -> Time {
        self.time
    }
    /// Time of the next step ([`Time::INFINITY`] when nothing is scheduled).
    pub fn next_time(&self) -> Time {
        let mut t = self.heap.peek_time();
        if !self.now_list.is_empty() && self.now_time < t {
            t = self.now_time;
        }
        if let Some(((ti, _), _)) = self.injections.first_key_value() {
            t = t.min(*ti);
        }
        t
    }
    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }
    /// Number of atomic models.
    pub fn len(&self) -> usize {
        self.models.len()
    }
    /// True when the model has no atomic model.
    pub fn is_empty(&self) -> bool {
        self.models.is_empty()
    }
    /// Path of an atomic model (`root.child.leaf`), built from the model tree.
    pub fn model_path(&self, id: ModelId) -> String {
        self.tree.atomic_path(id.0)
    }
    /// Name of an atomic model (the last element of its path).
    pub fn model_name(&self, id: ModelId) -> &str {
        self.tree.atomic_name.get(id.index())
    }
    /// Every atomic model path, by index.
    pub fn model_paths(&self) -> Vec<String> {
        (0..self.models.len() as u32)
            .map(|m| self.tree.atomic_path(m))
            .collect()
    }
    /// Paths of the coupled models, depth-first (the root first).
    pub fn coupled_paths(&self) -> Vec<String> {
        (0..self.tree.coupled_name.len() as u32)
            .map(|c| self.tree.coupled_path(c))
            .collect()
    }
    /// The model at `path`, if it is an atomic model.
    pub fn find_model(&self, path: &str) -> Option<ModelId> {
        let leaf = path.rsplit('.').next()?;
        (0..self.models.len() as u32)
            .filter(|&m| self.tree.atomic_name.get(m as usize) == leaf)
            .find(|&m| self.tree.atomic_path(m) == path)
            .map(ModelId)
    }
    /// An atomic model as its concrete type.
    pub fn model<T: Atomic<Msg = M>>(&self, id: ModelId) -> Option<&T> {
        self.models
            .get(id.index())
            .and_then(|m| m.as_any().downcast_ref())
    }
    /// An atomic model as a trait object.
    pub fn model_dyn(&self, id: ModelId) -> &dyn Atomic<Msg = M> {
        self.models[id.index()].as_ref()
    }
    /// Every atomic model, by index.
    pub fn models(&self) -> impl Iterator<Item = &dyn Atomic<Msg = M>> {
        self.models.iter().map(|m| m.as_ref())
    }
    /// Time of the last transition of a model.
    pub fn last_time(&self, id: ModelId) -> Time {
        self.tl[id.index()]
    }
    /// Scheduled next internal event of a model.
    pub fn next_event_time(&self, id: ModelId) -> Time {
        self.tn[id.index()]
    }
    /// Root input port declarations.
    pub fn root_inputs(&self) -> &[PortDecl] {
        &self.root_inputs
    }
    /// Root output port declarations.
    pub fn root_outputs(&self) -> &[PortDecl] {
        &self.root_outputs
    }
    /// The root input port called `name`.
    pub fn input(&self, name: &str) -> Result<RootInput, SimulationError> {
        match self.root_inputs.iter().position(|d| d.name == name) {
            Some(i) => Ok(RootInput(i as u32)),
            None => Err(SimulationError::UnknownInput {
                port: name.to_string(),
                suggestion: did_you_mean(name, self.root_inputs.iter().map(|d| d.name.as_ref())),
            }),
        }
    }
    /// Receivers of each output port of model `id`: `(port name, [receiver "path.port"])`.
    pub fn routes_of(&self, id: ModelId) -> Vec<(String, Vec<String>)> {
        let m = id.index();
        let mut v = Vec::new();
        for (p, decl) in self.models[m].output_ports().iter().enumerate() {
            let g = self.out_base[m] as usize + p;
            v.push((decl.name.to_string(), self.labels(&self.routes, g)));
        }
        v
    }
    /// Receivers of a root input port, as `"path.port"`.
    pub fn routes_of_input(&self, port: RootInput) -> Vec<String> {
        self.labels(&self.root_in_routes, port.0 as usize)
    }
    fn labels(&self, table: &RouteTable, p: usize) -> Vec<String> {
        let mut v: Vec<String> = table
            .dests(p)
            .iter()
            .map(|d| {
                let m = d.model as usize;
                format!(
                    "{}.{}",
                    self.tree.atomic_path(d.model),
                    self.models[m].input_ports()[d.port as usize].name
                )
            })
            .collect();
        let root = &self.tree.coupled_name[0];
        v.extend(
            table
                .root_ports(p)
                .iter()
                .map(|&q| format!("{root}.{}", self.root_outputs[q as usize].name)),
        );
        v
    }
    // ---- control ------------------------------------------------------------------------------

    /// Schedule `msg` to arrive on root input `port` at `t` (not before the current time).
    /// Messages injected for the same instant arrive in injection order, before model outputs.
    pub fn inject(&mut self, t: Time, port: RootInput, msg: M) -> Result<(), SimulationError> {
        if self.poisoned {
            return Err(SimulationError::Poisoned);
        }
        if t.is_infinite() {
            return Err(SimulationError::InjectAtInfinity);
        }
        if t < self.time {
            return Err(SimulationError::InjectInPast {
                at: t,
                now: self.time,
            });
        }
        if port.0 as usize >= self.root_inputs.len() {
            return Err(SimulationError::UnknownInput {
                port: format!("#{}", port.0),
                suggestion: None,
            });
        }
        self.injections
            .insert((t, self.injection_seq), (port.0, msg));
        self.injection_seq += 1;
        Ok(())
    }
    /// [`Simulation::inject`] by port name.
    pub fn inject_named(&mut self, t: Time, port: &str, msg: M) -> Result<(), SimulationError> {
        let p = self.input(port)?;
        self.inject(t, p, msg)
    }

    /// Run every step up to and including `t_end`, then set the clock to `t_end`.
    pub fn run_until(&mut self, t_end: Time) -> Result<(), SimulationError> {
        if self.poisoned {
            return Err(SimulationError::Poisoned);
        }
        loop {
            let t = self.next_time();
            if t > t_end || t.is_infinite() {
                break;
            }
            self.step_guarded(t)?;
        }
        if !t_end.is_infinite() && t_end > self.time {
            self.time = t_end;
        }
        Ok(())
    }
    /// Run until nothing is scheduled, then [`log_counters`](Self::log_counters).
    pub fn run(&mut self) -> Result<(), SimulationError> {
        self.run_until(Time::INFINITY)?;
        self.log_counters();
        Ok(())
    }
    /// Run steps while `pred` holds (checked before each step) and something is scheduled,
    /// then [`log_counters`](Self::log_counters).
    pub fn run_while(
        &mut self,
        mut pred: impl FnMut(&Self) -> bool,
    ) -> Result<(), SimulationError> {
        if self.poisoned {
            return Err(SimulationError::Poisoned);
        }
        while pred(self) {
            if self.step()?.is_none() {
                break;
            }
        }
        self.log_counters();
        Ok(())
    }

    /// Emits the run's counters ([`Stats`]) as one DEBUG event under [`TRACE_TARGET`]. `run` and
    /// `run_while` do it when they return; a caller stepping with `run_until` (a recorder
    /// advancing sample by sample) calls it once at the end.
    pub fn log_counters(&self) {
        let s = &self.stats;
        debug!(target: TRACE_TARGET, t = %self.time, steps = s.steps, internal = s.internal_transitions,
            external = s.external_transitions, confluent = s.confluent_transitions,
            messages = s.messages, outputs = s.outputs, "counters");
    }

    /// Execute one step. Returns its time, or `None` when nothing is scheduled.
    pub fn step(&mut self) -> Result<Option<Time>, SimulationError> {
        if self.poisoned {
            return Err(SimulationError::Poisoned);
        }
        let t = self.next_time();
        if t.is_infinite() {
            return Ok(None);
        }
        self.step_guarded(t).map(|()| Some(t))
    }

    /// Run the step at `t` (the next event time), turning a model panic into an error.
    fn step_guarded(&mut self, t: Time) -> Result<(), SimulationError> {
        match catch_unwind(AssertUnwindSafe(|| self.step_at(t))) {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => {
                self.poisoned = true;
                Err(e)
            }
            Err(payload) => {
                self.poisoned = true;
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "non-string panic payload".into());
                let (m, phase) = self.current;
                let phase = phase.as_str();
                Err(SimulationError::ModelPanicked {
                    model: if (m as usize) < self.models.len() {
                        self.tree.atomic_path(m)
                    } else {
                        String::new()
                    },
                    phase,
                    time: t,
                    message,
                })
            }
        }
    }

    /// Deliver `msg` from source port `p` of `table` to every receiver. The common case (no
    /// observer, no trace, no root output) is a tight loop over precomputed indices, inlined
    /// into the step: one bag push per receiver. Root outputs and the observer and trace calls
    /// are out of line ([`Self::deliver_to_roots`], [`Self::notify_messages`]). (Not inlined,
    /// the call costs HOmod 30×30 a quarter more instructions.)
    #[inline(always)]
    fn deliver(&mut self, t: Time, which: Table, p: usize, msg: M, hooks: bool, from: Sender) {
        let table = match which {
            Table::Models => &self.routes,
            Table::RootInputs => &self.root_in_routes,
        };
        if table.has_root_ports(p) {
            self.deliver_to_roots(t, which, p, &msg, hooks, from);
        }
        if hooks {
            self.notify_messages(t, which, p, &msg, from);
        }
        let table = match which {
            Table::Models => &self.routes,
            Table::RootInputs => &self.root_in_routes,
        };
        let dests = table.dests(p);
        let Some((last, rest)) = dests.split_last() else {
            return;
        };
        self.stats.messages += dests.len() as u64;
        let (bags, tn, touched, comb) =
            (&mut self.bags, &self.tn, &mut self.touched, &mut self.comb);
        let mut put = |d: &Dest, msg: M| {
            let m = d.model as usize;
            let bag = &mut bags[m];
            if bag.is_empty() {
                first_message(bag, touched, comb, d.model, tn[m] != t);
            }
            bag.push(Delivery {
                port: InPort(d.port),
                lane: d.lane,
                msg,
            });
        };
        for d in rest {
            put(d, msg.clone());
        }
        put(last, msg);
    }

    /// The root-output part of [`Self::deliver`]: counts, observer and trace calls, recording.
    #[cold]
    #[inline(never)]
    fn deliver_to_roots(
        &mut self,
        t: Time,
        which: Table,
        p: usize,
        msg: &M,
        hooks: bool,
        from: Sender,
    ) {
        let table = match which {
            Table::Models => &self.routes,
            Table::RootInputs => &self.root_in_routes,
        };
        let roots = table.root_ports(p);
        self.stats.outputs += roots.len() as u64;
        for &q in roots {
            if hooks {
                for o in &mut self.observers {
                    o.on_message(t, from, Receiver::RootOutput(q), msg);
                }
            }
            if self.record_outputs {
                self.outputs.push(RootOutputEvent {
                    time: t,
                    port: q,
                    value: msg.clone(),
                });
            }
        }
        if self.trace_on {
            for &q in roots {
                self.trace_message(t, from, Receiver::RootOutput(q), msg);
            }
        }
    }

    /// The observer and trace calls of [`Self::deliver`] for its atomic receivers (before any
    /// bag push, as always).
    #[cold]
    #[inline(never)]
    fn notify_messages(&mut self, t: Time, which: Table, p: usize, msg: &M, from: Sender) {
        let table = match which {
            Table::Models => &self.routes,
            Table::RootInputs => &self.root_in_routes,
        };
        let dests = table.dests(p);
        for d in dests {
            let to = Receiver::Model(ModelId(d.model), InPort(d.port));
            for o in &mut self.observers {
                o.on_message(t, from, to, msg);
            }
        }
        if self.trace_on {
            for d in dests {
                self.trace_message(
                    t,
                    from,
                    Receiver::Model(ModelId(d.model), InPort(d.port)),
                    msg,
                );
            }
        }
    }

    fn trace_message(&self, t: Time, from: Sender, to: Receiver, msg: &M) {
        {
            let (sender, port) = match from {
                Sender::Model(m, p) => (
                    self.tree.atomic_path(m.0),
                    self.models[m.index()].output_ports()[p.index()]
                        .name
                        .to_string(),
                ),
                Sender::Injection(p) => (
                    self.tree.coupled_name[0].clone(),
                    self.root_inputs[p as usize].name.to_string(),
                ),
            };
            let receiver = match to {
                Receiver::Model(m, p) => {
                    format!(
                        "{}.{}",
                        self.tree.atomic_path(m.0),
                        self.models[m.index()].input_ports()[p.index()].name
                    )
                }
                Receiver::RootOutput(p) => format!(
                    "{}.{}",
                    self.tree.coupled_name[0], self.root_outputs[p as usize].name
                ),
            };
            trace!(target: TRACE_TARGET, t = t.as_secs(), sender = %sender, port = %port, receiver = %receiver, value = ?msg, "message");
        }
    }

    fn hook_transition(&mut self, t: Time, m: u32, kind: Transition, next: Time) {
        if self.trace_on {
            trace!(target: TRACE_TARGET, t = t.as_secs(), model = %self.tree.atomic_path(m), kind = kind.as_str(), next = next.as_secs(), "transition");
        }
        for o in &mut self.observers {
            o.on_transition(t, ModelId(m), kind, next);
        }
    }

    fn step_at(&mut self, t: Time) -> Result<(), SimulationError> {
        // One check per step: is the kernel's TRACE output on? Observers alone need no span.
        self.trace_on = tracing::enabled!(target: TRACE_TARGET, Level::TRACE);
        let hooks = self.trace_on || !self.observers.is_empty();
        let _span = if self.trace_on {
            Some(tracing::trace_span!(target: TRACE_TARGET, "step", t = t.as_secs()).entered())
        } else {
            None
        };

        // Imminent models: the now list (if it is for this instant) and heap entries at t.
        let mut imminent = std::mem::take(&mut self.imminent);
        imminent.clear();
        if self.now_time == t {
            // `imminent` is empty: trade buffers rather than copy (both keep their capacity).
            std::mem::swap(&mut imminent, &mut self.now_list);
        }
        while let Some(m) = self.heap.pop_at(t) {
            imminent.push(m);
        }
        self.sorter.sort(&mut imminent);

        if t == self.last_step {
            self.instant_steps += 1;
            // Over the last LOOP_WINDOW steps before the bound, remember who fires: a loop of
            // models that take turns (ping, pong, ping, …) is then reported whole.
            if self.instant_steps + LOOP_WINDOW > self.max_steps_per_instant {
                self.loop_suspects.extend_from_slice(&imminent);
            }
            if self.instant_steps > self.max_steps_per_instant {
                let mut suspects = std::mem::take(&mut self.loop_suspects);
                suspects.sort_unstable();
                suspects.dedup();
                let models = suspects
                    .iter()
                    .take(16)
                    .map(|&m| self.tree.atomic_path(m))
                    .collect();
                self.imminent = imminent;
                return Err(SimulationError::ZeroTimeLoop {
                    time: t,
                    limit: self.max_steps_per_instant,
                    models,
                });
            }
        } else {
            self.instant_steps = 1;
            self.last_step = t;
            self.loop_suspects.clear();
        }
        self.time = t;
        self.stats.steps += 1;
        if hooks {
            for o in &mut self.observers {
                o.on_step(t, &imminent);
            }
        }

        // Injections due now, in injection order.
        while let Some(entry) = self.injections.first_entry() {
            if entry.key().0 != t {
                break;
            }
            let (port, msg) = entry.remove();
            self.deliver(
                t,
                Table::RootInputs,
                port as usize,
                msg,
                hooks,
                Sender::Injection(port),
            );
        }

        // Outputs of imminent models, routed to bags.
        for i in 0..imminent.len() {
            if let Err(e) = self.emit(t, imminent[i], hooks) {
                self.comb.clear_pending();
                self.imminent = imminent;
                return Err(e);
            }
        }

        // Combinational models that received input: evaluated now, in topological order.
        if let Err(e) = self.evaluate_combinational(t, hooks) {
            self.comb.clear_pending();
            self.imminent = imminent;
            return Err(e);
        }

        // Transitions of imminent models.
        for &m in &imminent {
            let mi = m as usize;
            let kind = if self.bags[mi].is_empty() {
                self.current = (m, Phase::DeltaInt);
                if let Err(e) = self.models[mi].delta_int() {
                    return Err(self.failed(m, t, e));
                }
                self.stats.internal_transitions += 1;
                Transition::Internal
            } else {
                self.current = (m, Phase::DeltaCon);
                let res = self.models[mi].delta_con(Bag::new(&self.bags[mi]));
                self.bags[mi].clear();
                if let Err(e) = res {
                    return Err(self.failed(m, t, e));
                }
                self.stats.internal_transitions += 1;
                self.stats.external_transitions += 1;
                self.stats.confluent_transitions += 1;
                Transition::Confluent
            };
            if self.reschedule(t, m, false).is_err() {
                self.imminent = imminent;
                return Err(self.overflow(m, t));
            }
            if hooks {
                self.hook_transition(t, m, kind, self.tn[mi]);
            }
        }

        // External transitions of the other receivers.
        let mut touched = std::mem::take(&mut self.touched);
        for &m in &touched {
            let mi = m as usize;
            self.current = (m, Phase::DeltaExt);
            let e = t - self.tl[mi];
            let res = self.models[mi].delta_ext(e, Bag::new(&self.bags[mi]));
            self.bags[mi].clear();
            if let Err(e) = res {
                touched.clear();
                self.touched = touched;
                return Err(self.failed(m, t, e));
            }
            self.stats.external_transitions += 1;
            if self.reschedule(t, m, true).is_err() {
                touched.clear();
                self.touched = touched;
                return Err(self.overflow(m, t));
            }
            if hooks {
                self.hook_transition(t, m, Transition::External, self.tn[mi]);
            }
        }
        touched.clear();
        self.touched = touched;
        self.imminent = imminent;

        // End of the instant: settle the models that asked for it, in index order, and schedule
        // them. A model that lands back at this instant (settled `ta` = 0) continues the instant:
        // the rest stay unsettled until it is over again, so that each settles after the last
        // transition of anyone at the instant.
        if !self.settle_list.is_empty() && self.next_time() != t {
            self.settle_list.sort_unstable();
            let mut done = 0;
            while done < self.settle_list.len() {
                let m = self.settle_list[done];
                let mi = m as usize;
                done += 1;
                self.unsettled[mi] = false;
                self.current = (m, Phase::Settle);
                if let Err(e) = self.models[mi].settle() {
                    return Err(self.failed(m, t, e));
                }
                self.current = (m, Phase::Ta);
                let ta = self.models[mi].ta();
                if self.place(t, m, ta, true).is_err() {
                    return Err(self.overflow(m, t));
                }
                if self.trace_on {
                    trace!(target: TRACE_TARGET, t = t.as_secs(), model = %self.tree.atomic_path(m), next = self.tn[mi].as_secs(), "settled");
                }
                for o in &mut self.observers {
                    o.on_settle(t, ModelId(m), self.tn[mi]);
                }
                if self.tn[mi] == t {
                    break;
                }
            }
            self.settle_list.drain(..done);
        }
        Ok(())
    }

    /// The error for model `m` failing in the current phase at `t`.
    /// `λ` of model `m`, its messages routed into their receivers' bags.
    #[inline]
    fn emit(&mut self, t: Time, m: u32, hooks: bool) -> Result<(), SimulationError> {
        let mut outbuf = std::mem::take(&mut self.outbuf);
        self.current = (m, Phase::Lambda);
        self.models[m as usize].lambda(&mut Outbox::new(&mut outbuf));
        let base = self.out_base[m as usize];
        let n_out = self.out_base[m as usize + 1] - base;
        let mut bad_port = None;
        for (port, msg) in outbuf.drain(..) {
            if port.0 >= n_out {
                bad_port = Some(port.0);
                break;
            }
            let g = (base + port.0) as usize;
            self.deliver(
                t,
                Table::Models,
                g,
                msg,
                hooks,
                Sender::Model(ModelId(m), port),
            );
        }
        outbuf.clear();
        self.outbuf = outbuf;
        match bad_port {
            None => Ok(()),
            Some(port) => Err(SimulationError::BadOutputPort {
                model: self.tree.atomic_path(m),
                port,
                declared: n_out as usize,
            }),
        }
    }

    /// Evaluates the combinational models that received input in this step, lowest rank first:
    /// `δext`, and when that leaves `ta = 0`, `λ` (delivered at once, possibly to further
    /// combinational models, which rank higher) and `δint`; then the model is rescheduled as
    /// usual. These are the transitions the model would make over the next zero-time steps.
    fn evaluate_combinational(&mut self, t: Time, hooks: bool) -> Result<(), SimulationError> {
        while let Some(m) = self.comb.pop() {
            let mi = m as usize;
            let in_heap = !self.tn[mi].is_infinite();
            self.current = (m, Phase::DeltaExt);
            let e = t - self.tl[mi];
            let res = self.models[mi].delta_ext(e, Bag::new(&self.bags[mi]));
            self.bags[mi].clear();
            if let Err(e) = res {
                return Err(self.failed(m, t, e));
            }
            self.stats.external_transitions += 1;
            self.tl[mi] = t;
            self.current = (m, Phase::Ta);
            let mut ta = self.models[mi].ta();
            if hooks {
                let next = t.checked_add(ta).unwrap_or(Time::INFINITY);
                self.hook_transition(t, m, Transition::External, next);
            }
            if ta == Duration::ZERO {
                self.emit(t, m, hooks)?;
                self.current = (m, Phase::DeltaInt);
                if let Err(e) = self.models[mi].delta_int() {
                    return Err(self.failed(m, t, e));
                }
                self.stats.internal_transitions += 1;
                self.current = (m, Phase::Ta);
                ta = self.models[mi].ta();
                if hooks {
                    let next = t.checked_add(ta).unwrap_or(Time::INFINITY);
                    self.hook_transition(t, m, Transition::Internal, next);
                }
            }
            // Still queued at the same time (a Driver's end-of-cycle event): no heap update.
            // (A combinational model never settles, so its `tn` is what the heap holds.)
            if in_heap && t.checked_add(ta) == Some(self.tn[mi]) {
                continue;
            }
            if self.place(t, m, ta, in_heap).is_err() {
                return Err(self.overflow(m, t));
            }
        }
        Ok(())
    }

    #[cold]
    fn failed(&self, m: u32, t: Time, e: ModelError) -> SimulationError {
        SimulationError::ModelFailed {
            model: self.tree.atomic_path(m),
            phase: self.current.1.as_str(),
            time: t,
            error: e.into(),
        }
    }

    /// The error for `t + ta` of model `m` leaving the finite time range.
    #[cold]
    fn overflow(&self, m: u32, t: Time) -> SimulationError {
        SimulationError::TimeOverflow {
            model: self.tree.atomic_path(m),
            time: t,
        }
    }

    /// Set `tl = t`, `tn = t + ta` and update the queues. `in_heap_before` is true when the model
    /// was not imminent (it may still sit in the heap at its old time).
    ///
    /// A model that [`settles`](Atomic::settles) with a non-zero `ta` is only marked: it is
    /// scheduled after [`settle`](Atomic::settle) at the end of the instant (its stale heap
    /// entry, if any, lies after `t` and is overwritten then).
    #[inline(always)]
    fn reschedule(&mut self, t: Time, m: u32, in_heap_before: bool) -> Result<(), Overflow> {
        let mi = m as usize;
        self.current = (m, Phase::Ta);
        let ta = self.models[mi].ta();
        if self.settles[mi] {
            return self.reschedule_settling(t, m, ta);
        }
        let in_heap = in_heap_before && !self.tn[mi].is_infinite();
        self.place(t, m, ta, in_heap)
    }

    /// [`Self::reschedule`] of a model that settles.
    #[inline(never)]
    fn reschedule_settling(&mut self, t: Time, m: u32, ta: Duration) -> Result<(), Overflow> {
        let mi = m as usize;
        self.tl[mi] = t;
        if !self.unsettled[mi] {
            self.unsettled[mi] = true;
            self.settle_list.push(m);
        }
        if ta != Duration::ZERO {
            // Provisional: reported to observers, scheduled only once settled.
            self.tn[mi] = t.checked_add(ta).unwrap_or(Time::INFINITY);
            return Ok(());
        }
        self.place(t, m, ta, true)
    }

    /// Sets `tl = t`, `tn = t + ta` and puts the model in the now list (`ta = 0`), the heap
    /// (finite) or neither (∞). `in_heap`: it may have a heap entry to remove (`remove` is a
    /// no-op when absent; `set` inserts or updates).
    #[inline(always)]
    fn place(&mut self, t: Time, m: u32, ta: Duration, in_heap: bool) -> Result<(), Overflow> {
        let mi = m as usize;
        // `t` is finite, so `t + 0 = t`: the now list.
        let next = if ta == Duration::ZERO {
            t
        } else {
            t.checked_add(ta).ok_or(Overflow)?
        };
        self.tl[mi] = t;
        self.tn[mi] = next;
        if next == t {
            if in_heap {
                self.heap.remove(m);
            }
            if self.now_time != t {
                self.now_list.clear();
                self.now_time = t;
            }
            self.now_list.push(m);
        } else if next.is_infinite() {
            if in_heap {
                self.heap.remove(m);
            }
        } else {
            self.heap.set(m, next);
        }
        Ok(())
    }
}
