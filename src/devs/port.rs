//! Ports: named, typed by a message *kind*, resolved to indices when a simulation is built.

use std::borrow::Cow;
use std::fmt;

/// A port declaration: its name and the kind of message it carries.
///
/// The kind is a short label (`"power_w"`, `"speed_mps"`, …) checked when couplings are resolved:
/// coupling ports of different kinds is a build error. [`ANY_KIND`] matches every kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortDecl {
    /// Port name, unique among the model's inputs (or outputs).
    pub name: Cow<'static, str>,
    /// Message kind carried by the port.
    pub kind: Cow<'static, str>,
}

/// The kind that is compatible with every other kind.
pub const ANY_KIND: &str = "any";

impl PortDecl {
    /// A port of the [`ANY_KIND`] kind.
    pub const fn any(name: &'static str) -> PortDecl {
        PortDecl {
            name: Cow::Borrowed(name),
            kind: Cow::Borrowed(ANY_KIND),
        }
    }
    /// A port carrying messages of `kind`.
    pub const fn new(name: &'static str, kind: &'static str) -> PortDecl {
        PortDecl {
            name: Cow::Borrowed(name),
            kind: Cow::Borrowed(kind),
        }
    }
    /// A port with owned name and kind (for models whose ports come from a file).
    pub fn owned(name: impl Into<String>, kind: impl Into<String>) -> PortDecl {
        PortDecl {
            name: Cow::Owned(name.into()),
            kind: Cow::Owned(kind.into()),
        }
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
