//! Atomic models: the leaves of a model tree, with the Parallel-DEVS transition functions.

use std::any::Any;
use std::fmt::Debug;

use super::port::{InPort, OutPort, PortDecl};
use super::time::Duration;

/// A message value exchanged between models. Messages are typed: a simulation carries one
/// message type `M` (an enum of physical quantities, say), never `dyn Any`.
pub trait Message: Clone + Debug + 'static {}
impl<T: Clone + Debug + 'static> Message for T {}

/// Lets the simulation hand back a model as its concrete type after a run (never in the event loop).
pub trait AsAny: Any {
    /// `self` as `&dyn Any`.
    fn as_any(&self) -> &dyn Any;
    /// `self` as `&mut dyn Any`.
    fn as_any_mut(&mut self) -> &mut dyn Any;
}
impl<T: Any> AsAny for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// One message delivered to a model: the input port it arrived on, its lane and the message.
///
/// The lane tells the sources of an input apart: the sources of each input port are numbered
/// 0, 1, … when the simulation is built (injected root inputs first, then model outputs in
/// model order), so a model whose input sums its sources ([`Arity::Sum`](crate::devs::Arity))
/// keeps the last value of each lane. An input with one source only sees lane 0.
#[derive(Clone, Debug, PartialEq)]
pub struct Delivery<M> {
    /// The input port.
    pub port: InPort,
    /// The source's lane on that port.
    pub lane: u32,
    /// The message.
    pub msg: M,
}

impl<M> Delivery<M> {
    /// A message on `port`, lane 0.
    pub fn new(port: InPort, msg: M) -> Self {
        Delivery { port, lane: 0, msg }
    }
}

/// The messages that reached a model at one step, in a deterministic order: injected
/// messages first (in injection order), then model outputs by ascending sender index (the
/// depth-first order of the flattened tree), then the outputs of
/// [combinational](Atomic::combinational) models in their evaluation order, each sender's
/// messages in the order it sent them, and for one sent message its receivers in coupling order.
#[derive(Clone, Copy, Debug)]
pub struct Bag<'a, M> {
    msgs: &'a [Delivery<M>],
}

impl<'a, M> Bag<'a, M> {
    /// A bag over a slice of deliveries.
    pub fn new(msgs: &'a [Delivery<M>]) -> Self {
        Bag { msgs }
    }
    /// Number of messages.
    pub fn len(&self) -> usize {
        self.msgs.len()
    }
    /// True when no message arrived.
    pub fn is_empty(&self) -> bool {
        self.msgs.is_empty()
    }
    /// Every `(port, message)` in bag order.
    pub fn iter(&self) -> impl Iterator<Item = (InPort, &'a M)> + 'a {
        self.msgs.iter().map(|d| (d.port, &d.msg))
    }
    /// Every `(port, lane, message)` in bag order (see [`Delivery::lane`]).
    pub fn iter_lanes(&self) -> impl Iterator<Item = (InPort, u32, &'a M)> + 'a {
        self.msgs.iter().map(|d| (d.port, d.lane, &d.msg))
    }
    /// The messages that arrived on `port`, in bag order.
    pub fn on(&self, port: InPort) -> impl Iterator<Item = &'a M> + 'a {
        self.msgs
            .iter()
            .filter(move |d| d.port == port)
            .map(|d| &d.msg)
    }
    /// The last message that arrived on `port`, if any.
    pub fn last_on(&self, port: InPort) -> Option<&'a M> {
        self.msgs
            .iter()
            .rev()
            .find(|d| d.port == port)
            .map(|d| &d.msg)
    }
}

/// Where `λ` writes its outputs. Sending does not allocate once the buffer has grown.
pub struct Outbox<'a, M> {
    buf: &'a mut Vec<(OutPort, M)>,
}

impl<'a, M> Outbox<'a, M> {
    pub(crate) fn new(buf: &'a mut Vec<(OutPort, M)>) -> Self {
        Outbox { buf }
    }
    /// Emit `msg` on output `port`.
    #[inline]
    pub fn send(&mut self, port: OutPort, msg: M) {
        self.buf.push((port, msg));
    }
}

/// What a transition (or [`settle`](Atomic::settle)) fails with: any error, boxed, so that a
/// model can `?` its own error types. The kernel stops the run with
/// [`SimulationError::ModelFailed`](crate::devs::SimulationError::ModelFailed), naming the model
/// path, the phase and the time.
pub type ModelError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A Parallel-DEVS atomic model (Chow & Zeigler).
///
/// The kernel calls, at each instant the model takes part in:
/// - [`lambda`](Atomic::lambda) (output) just before an internal event, through `&self`: the
///   type system guarantees that output cannot change the state;
/// - then [`delta_int`](Atomic::delta_int) if no input arrived, [`delta_ext`](Atomic::delta_ext)
///   if input arrived before the internal event was due, or [`delta_con`](Atomic::delta_con) if
///   both coincide;
/// - then [`ta`](Atomic::ta) to reschedule.
///
/// `ta` is read right after every transition (and once when the simulation is built); it must
/// depend on the state only. A model that [`settles`](Atomic::settles) has its non-zero `ta`
/// read again after [`settle`](Atomic::settle), at the end of the instant.
pub trait Atomic: AsAny {
    /// The message type of the simulation this model lives in.
    type Msg: Message;

    /// Input ports, in index order ([`InPort`]`(i)` is `input_ports()[i]`). Must not change
    /// after the model is added to a coupled model.
    fn input_ports(&self) -> &[PortDecl];
    /// Output ports, in index order ([`OutPort`]`(i)` is `output_ports()[i]`).
    fn output_ports(&self) -> &[PortDecl];

    /// Time advance: time until the next internal event from the last transition
    /// ([`Duration::INFINITY`] when passive).
    fn ta(&self) -> Duration;
    /// Internal transition, at the end of `ta`. An error stops the run
    /// ([`ModelError`]).
    fn delta_int(&mut self) -> Result<(), ModelError>;
    /// External transition: `bag` arrived `e` after the last transition (`e < ta`).
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Self::Msg>) -> Result<(), ModelError>;
    /// Confluent transition: `bag` arrived exactly when the internal event was due.
    /// Default: `δint` then `δext(0, bag)`.
    fn delta_con(&mut self, bag: Bag<'_, Self::Msg>) -> Result<(), ModelError> {
        self.delta_int()?;
        self.delta_ext(Duration::ZERO, bag)
    }
    /// Output function, called just before `δint`/`δcon`; cannot change the state.
    fn lambda(&self, out: &mut Outbox<'_, Self::Msg>);

    /// Whether the model is *combinational*: a zero-delay responder, whose answer to an input
    /// the kernel may compute in the step the input arrives in. Read once, when the simulation
    /// is built. Default false.
    ///
    /// For such a model, on input at `t` (when it is not itself due at `t`), the kernel runs
    /// `δext` right after the outputs of the step's imminent models (and of combinational
    /// models upstream of it) have been delivered; if `ta` is then 0 it runs `λ`, delivering
    /// the messages within the same step, and `δint`, and schedules the `ta` read after that.
    /// These are the transitions the model makes over zero-time steps in an ordinary kernel,
    /// fused into one step; its receivers get its messages at the same instant, in the bag of
    /// the step that caused them (ARCHITECTURE.md §5, "Combinational models"). Declare it for
    /// a model whose response to messages does not depend on whether they arrive in one bag or
    /// in several bags at one instant (a converter holding the last value, say). A model on a
    /// loop of combinational models is simulated as an ordinary one; a model that
    /// [`settles`](Atomic::settles) is never combinational.
    fn combinational(&self) -> bool {
        false
    }

    /// Whether the model asks for [`settle`](Atomic::settle) calls. Read once, when the
    /// simulation is built. Default false.
    fn settles(&self) -> bool {
        false
    }
    /// End of an instant: for a model whose [`settles`](Atomic::settles) is true, called once
    /// at each instant at which it made a transition, after the last transition of anyone at
    /// that instant (every zero-time reply has been delivered), and followed by a fresh
    /// [`ta`](Atomic::ta). Until then a non-zero `ta` read after a transition is provisional
    /// and not scheduled (a zero `ta` is honoured at once). This lets a model put off costly
    /// work that an input at the same instant would discard: [`Hybrid`](crate::ode::Hybrid)
    /// integrates its look-ahead here. `settle` must not change what `λ` would emit at the
    /// instant just settled. Default: nothing.
    fn settle(&mut self) -> Result<(), ModelError> {
        Ok(())
    }
}
