//! Ports: named, typed by a message *kind*, resolved to indices when a simulation is built.

use std::borrow::Cow;
use std::fmt;

/// A port declaration: its name, the kind of message it carries and how many couplings it
/// takes.
///
/// The kind is a short label (`"power_w"`, `"speed_mps"`, …) checked when couplings are resolved:
/// coupling ports of different kinds is a build error. [`ANY_KIND`] matches every kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortDecl {
    /// Port name, unique among the model's inputs (or outputs).
    pub name: Cow<'static, str>,
    /// Message kind carried by the port.
    pub kind: Cow<'static, str>,
    /// How many couplings the port takes, checked on the flattened model ([`Arity`]).
    pub arity: Arity,
}

/// How many couplings a port takes, checked when a simulation is built (through any number of
/// coupled-model ports: what counts is the atomic ports at the two ends of a route).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Arity {
    /// Any number (the kernel's default): an input's bag holds every message sent to it; an
    /// output fans out to every receiver.
    #[default]
    Any,
    /// Input: at most one atomic source (messages injected at root inputs, such as scripted
    /// events, do not count). Output: at most one atomic receiver — a flow (a power request,
    /// a delivered power) that fanned out would be counted twice; root outputs, which only
    /// observe, do not count.
    One,
    /// Input only: any number of sources, each on its own [lane](crate::devs::Bag::iter_lanes),
    /// which the model combines (a bus summing its loads). On an output it means [`Arity::Any`].
    Sum,
}

impl Arity {
    /// Short name for messages and graphs: `any`, `one`, `sum`.
    pub fn label(self) -> &'static str {
        match self {
            Arity::Any => "any",
            Arity::One => "one",
            Arity::Sum => "sum",
        }
    }
}

/// The kind that is compatible with every other kind.
pub const ANY_KIND: &str = "any";

impl PortDecl {
    /// A port of the [`ANY_KIND`] kind.
    pub const fn any(name: &'static str) -> PortDecl {
        PortDecl::new(name, ANY_KIND)
    }
    /// A port carrying messages of `kind`, taking any number of couplings ([`Arity::Any`]).
    pub const fn new(name: &'static str, kind: &'static str) -> PortDecl {
        PortDecl::with_arity(name, kind, Arity::Any)
    }
    /// A port carrying messages of `kind` and taking couplings as `arity` says.
    pub const fn with_arity(name: &'static str, kind: &'static str, arity: Arity) -> PortDecl {
        PortDecl {
            name: Cow::Borrowed(name),
            kind: Cow::Borrowed(kind),
            arity,
        }
    }
    /// A port with owned name and kind (for models whose ports come from a file), taking any
    /// number of couplings.
    pub fn owned(name: impl Into<String>, kind: impl Into<String>) -> PortDecl {
        PortDecl {
            name: Cow::Owned(name.into()),
            kind: Cow::Owned(kind.into()),
            arity: Arity::Any,
        }
    }
    /// The same port taking couplings as `arity` says.
    pub fn arity(mut self, arity: Arity) -> PortDecl {
        self.arity = arity;
        self
    }
    /// True when messages may flow from a port of kind `self.kind` into one of kind `other.kind`.
    pub fn kind_compatible(&self, other: &PortDecl) -> bool {
        same_str(&self.kind, &other.kind) || self.kind == ANY_KIND || other.kind == ANY_KIND
    }
}

/// Index of an input port in its model's [`crate::devs::Atomic::input_ports`] list.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct InPort(pub u32);

/// Index of an output port in its model's [`crate::devs::Atomic::output_ports`] list.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Debug)]
pub struct OutPort(pub u32);

impl InPort {
    /// The index as `usize`.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}
impl OutPort {
    /// The index as `usize`.
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

impl fmt::Display for PortDecl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name, self.kind)
    }
}

/// String equality with a pointer fast path: port names and kinds are mostly the same `'static`
/// literals, and building a large model compares them hundreds of thousands of times.
#[inline]
pub(crate) fn same_str(a: &str, b: &str) -> bool {
    (a.as_ptr() == b.as_ptr() && a.len() == b.len()) || a == b
}
