//! Coupled models: hierarchical containers of atomic and coupled children, with external-input,
//! internal and external-output couplings between named ports.
//!
//! A coupled model is only a description. Nothing is checked while it is put together; every
//! mistake (an unknown child or port, a wrong direction, a kind mismatch, a duplicate) is reported
//! by [`crate::devs::Simulation::new`] as a [`BuildError`](crate::devs::BuildError) naming the
//! model path and the port.

use std::borrow::Cow;
use std::fmt;

use super::atomic::{Atomic, Message};
use super::port::PortDecl;

/// A child of a coupled model.
pub enum Component<M> {
    /// A leaf model.
    Atomic(Box<dyn Atomic<Msg = M>>),
    /// A nested coupled model.
    Coupled(Box<Coupled<M>>),
}

/// Handle of a child returned by [`Coupled::add_atomic`] / [`Coupled::add_coupled`], for
/// name-free couplings.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ChildId(pub(crate) u32);

/// How a coupling names a child.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ChildRef {
    /// By handle.
    Id(ChildId),
    /// By name.
    Name(Cow<'static, str>),
}

/// One end of a coupling.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Endpoint {
    /// A port of the coupled model itself (`"in"`).
    Own(Cow<'static, str>),
    /// A port of a child (`"child.port"`).
    Child(ChildRef, Cow<'static, str>),
}

impl Endpoint {
    /// A port of the coupled model itself.
    pub fn own(port: impl Into<Cow<'static, str>>) -> Endpoint {
        Endpoint::Own(port.into())
    }
    /// A port of a child, by handle.
    pub fn child(id: ChildId, port: impl Into<Cow<'static, str>>) -> Endpoint {
        Endpoint::Child(ChildRef::Id(id), port.into())
    }
    /// A port of a child, by name.
    pub fn named(
        child: impl Into<Cow<'static, str>>,
        port: impl Into<Cow<'static, str>>,
    ) -> Endpoint {
        Endpoint::Child(ChildRef::Name(child.into()), port.into())
    }
}

/// `"port"` is the coupled model's own port, `"child.port"` a child's.
impl From<&'static str> for Endpoint {
    fn from(s: &'static str) -> Endpoint {
        match s.split_once('.') {
            Some((c, p)) => Endpoint::named(c, p),
            None => Endpoint::own(s),
        }
    }
}

/// `"port"` is the coupled model's own port, `"child.port"` a child's.
impl From<String> for Endpoint {
    fn from(s: String) -> Endpoint {
        match s.split_once('.') {
            Some((c, p)) => Endpoint::named(c.to_string(), p.to_string()),
            None => Endpoint::own(s),
        }
    }
}

impl From<(ChildId, &'static str)> for Endpoint {
    fn from((id, port): (ChildId, &'static str)) -> Endpoint {
        Endpoint::child(id, port)
    }
}

/// A coupling from `src` to `dst`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Coupling {
    /// Where messages come from: an own input or a child output.
    pub src: Endpoint,
    /// Where they go: an own output or a child input.
    pub dst: Endpoint,
}

/// A coupled model under construction; see the module docs.
pub struct Coupled<M> {
    pub(crate) name: String,
    pub(crate) inputs: Vec<PortDecl>,
    pub(crate) outputs: Vec<PortDecl>,
    pub(crate) children: Vec<(String, Component<M>)>,
    pub(crate) couplings: Vec<Coupling>,
}

impl<M: Message> Coupled<M> {
    /// An empty coupled model called `name`.
    pub fn new(name: impl Into<String>) -> Self {
        Coupled {
            name: name.into(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            children: Vec::new(),
            couplings: Vec::new(),
        }
    }
    /// An empty coupled model with room for `children` children and `couplings` couplings
    /// (saves reallocations when building large models).
    pub fn with_capacity(name: impl Into<String>, children: usize, couplings: usize) -> Self {
        let mut c = Coupled::new(name);
        c.children.reserve_exact(children);
        c.couplings.reserve_exact(couplings);
        c
    }
    /// The model's name (the last element of its path).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Add an input port of any kind.
    pub fn add_input(&mut self, name: impl Into<Cow<'static, str>>) -> &mut Self {
        self.inputs.push(PortDecl {
            name: name.into(),
            kind: Cow::Borrowed(super::port::ANY_KIND),
        });
        self
    }
    /// Add an output port of any kind.
    pub fn add_output(&mut self, name: impl Into<Cow<'static, str>>) -> &mut Self {
        self.outputs.push(PortDecl {
            name: name.into(),
            kind: Cow::Borrowed(super::port::ANY_KIND),
        });
        self
    }
    /// Add an input port carrying `kind`.
    pub fn add_input_port(&mut self, decl: PortDecl) -> &mut Self {
        self.inputs.push(decl);
        self
    }
    /// Add an output port carrying `kind`.
    pub fn add_output_port(&mut self, decl: PortDecl) -> &mut Self {
        self.outputs.push(decl);
        self
    }
    /// Add an atomic child called `name`.
    pub fn add_atomic(&mut self, name: impl Into<String>, model: impl Atomic<Msg = M>) -> ChildId {
        self.add_component(name, Component::Atomic(Box::new(model)))
    }
    /// Add a boxed atomic child called `name`.
    pub fn add_boxed(
        &mut self,
        name: impl Into<String>,
        model: Box<dyn Atomic<Msg = M>>,
    ) -> ChildId {
        self.add_component(name, Component::Atomic(model))
    }
    /// Add a nested coupled child; its name is its own [`Coupled::name`].
    pub fn add_coupled(&mut self, model: Coupled<M>) -> ChildId {
        let name = model.name.clone();
        self.add_component(name, Component::Coupled(Box::new(model)))
    }
    /// Add a child of either kind.
    pub fn add_component(&mut self, name: impl Into<String>, c: Component<M>) -> ChildId {
        self.children.push((name.into(), c));
        ChildId(self.children.len() as u32 - 1)
    }
    /// Couple `src` to `dst` (an own input or a child output, to an own output or a child input).
    pub fn connect(&mut self, src: impl Into<Endpoint>, dst: impl Into<Endpoint>) -> &mut Self {
        self.couplings.push(Coupling {
            src: src.into(),
            dst: dst.into(),
        });
        self
    }
    /// Input port declarations.
    pub fn inputs(&self) -> &[PortDecl] {
        &self.inputs
    }
    /// Output port declarations.
    pub fn outputs(&self) -> &[PortDecl] {
        &self.outputs
    }
    /// Number of children.
    pub fn len(&self) -> usize {
        self.children.len()
    }
    /// True when the model has no children.
    pub fn is_empty(&self) -> bool {
        self.children.is_empty()
    }
    /// Couplings in declaration order.
    pub fn couplings(&self) -> &[Coupling] {
        &self.couplings
    }
    /// Counts of (external input, internal, external output) couplings in this model and all
    /// nested coupled models (own-input to own-output feed-throughs count as external input).
    pub fn coupling_counts(&self) -> (usize, usize, usize) {
        let (mut eic, mut ic, mut eoc) = (0, 0, 0);
        for c in &self.couplings {
            match (&c.src, &c.dst) {
                (Endpoint::Own(_), _) => eic += 1,
                (Endpoint::Child(..), Endpoint::Child(..)) => ic += 1,
                (Endpoint::Child(..), Endpoint::Own(_)) => eoc += 1,
            }
        }
        for (_, ch) in &self.children {
            if let Component::Coupled(sub) = ch {
                let (a, b, c) = sub.coupling_counts();
                eic += a;
                ic += b;
                eoc += c;
            }
        }
        (eic, ic, eoc)
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Endpoint::Own(p) => write!(f, "{p}"),
            Endpoint::Child(ChildRef::Name(c), p) => write!(f, "{c}.{p}"),
            Endpoint::Child(ChildRef::Id(id), p) => write!(f, "#{}.{p}", id.0),
        }
    }
}

impl fmt::Display for Coupling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} -> {}", self.src, self.dst)
    }
}
