//! Programmatic observation of a running simulation (recorders, tests, custom tracing).

use super::atomic::AsAny;
use super::port::{InPort, OutPort};
use super::time::Time;

/// Index of an atomic model in a [`Simulation`](crate::devs::Simulation) (depth-first order of
/// the model tree).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ModelId(pub u32);

impl ModelId {
    /// The index as `usize`.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// Which transition function ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Transition {
    /// `δint`.
    Internal,
    /// `δext`.
    External,
    /// `δcon`.
    Confluent,
}

impl Transition {
    /// `"int"`, `"ext"` or `"con"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Transition::Internal => "int",
            Transition::External => "ext",
            Transition::Confluent => "con",
        }
    }
}

/// Where a message came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sender {
    /// An atomic model's output port.
    Model(ModelId, OutPort),
    /// An injection into a root input port (its index).
    Injection(u32),
}

/// Where a message went.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Receiver {
    /// An atomic model's input port.
    Model(ModelId, InPort),
    /// A root output port (its index).
    RootOutput(u32),
}

/// Receives a callback for every step, transition and message. All methods default to doing
/// nothing. With no observer registered the kernel skips the calls entirely.
pub trait Observer<M>: AsAny {
    /// A step at `t` begins with these imminent models (ascending index).
    fn on_step(&mut self, _t: Time, _imminent: &[u32]) {}
    /// A message was delivered (called before the receiving transition runs).
    fn on_message(&mut self, _t: Time, _from: Sender, _to: Receiver, _msg: &M) {}
    /// `model` ran `kind` at `t`; its next internal event is at `next` (for a model that
    /// [`settles`](crate::devs::Atomic::settles), provisional until
    /// [`on_settle`](Self::on_settle)).
    fn on_transition(&mut self, _t: Time, _model: ModelId, _kind: Transition, _next: Time) {}
    /// A settling `model` settled at the end of instant `t`; its next internal event is at
    /// `next`.
    fn on_settle(&mut self, _t: Time, _model: ModelId, _next: Time) {}
}

/// Handle of a registered observer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObserverId(pub(crate) usize);
