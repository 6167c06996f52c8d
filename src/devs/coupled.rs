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
    #[inline]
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
    #[inline]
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

/// A coupling as stored: 16 bytes, names interned in [`Coupled`]'s string table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RawCoupling {
    pub src: RawEnd,
    pub dst: RawEnd,
}

/// One end of a stored coupling: `child` is [`OWN`], a child index, or [`NAMED`] | a string
/// index; `port` is a string index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RawEnd {
    pub child: u32,
    pub port: u32,
}

/// `RawEnd::child` of the coupled model's own port.
pub(crate) const OWN: u32 = u32::MAX;
/// Flag bit of `RawEnd::child` for a child named by a string.
pub(crate) const NAMED: u32 = 1 << 31;

/// Names stored end to end in one string, `get(i)` the `i`-th pushed: one allocation for all
/// the names of a coupled model's children (or of a simulation's atomics) instead of one a
/// name (DEVStone HO 300×300 has 89,402 atomics).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct Names {
    text: String,
    /// End of each name in `text` [bytes].
    ends: Vec<usize>,
}

impl Names {
    /// Room for `n` names.
    pub fn with_capacity(n: usize) -> Self {
        Names {
            text: String::new(),
            ends: Vec::with_capacity(n),
        }
    }
    /// Appends `name`.
    pub fn push(&mut self, name: &str) {
        self.text.push_str(name);
        self.ends.push(self.text.len());
    }
    /// Number of names.
    pub fn len(&self) -> usize {
        self.ends.len()
    }
    /// The `i`-th name (panics when `i >= len()`, as indexing does).
    pub fn get(&self, i: usize) -> &str {
        let start = if i == 0 { 0 } else { self.ends[i - 1] };
        &self.text[start..self.ends[i]]
    }
    /// The `i`-th name, if any.
    pub fn try_get(&self, i: usize) -> Option<&str> {
        (i < self.len()).then(|| self.get(i))
    }
    /// Every name in order.
    pub fn iter(&self) -> impl Iterator<Item = &str> + '_ {
        (0..self.len()).map(|i| self.get(i))
    }
}

/// A coupled model under construction; see the module docs.
pub struct Coupled<M> {
    pub(crate) name: String,
    pub(crate) inputs: Vec<PortDecl>,
    pub(crate) outputs: Vec<PortDecl>,
    /// The children's names, by child index.
    pub(crate) child_names: Names,
    pub(crate) children: Vec<Component<M>>,
    pub(crate) couplings: Vec<RawCoupling>,
    /// Interned child and port names used by `couplings`.
    pub(crate) strings: Vec<Cow<'static, str>>,
}

impl<M: Message> Coupled<M> {
    /// An empty coupled model called `name`.
    pub fn new(name: impl Into<String>) -> Self {
        Coupled {
            name: name.into(),
            inputs: Vec::new(),
            outputs: Vec::new(),
            child_names: Names::default(),
            children: Vec::new(),
            couplings: Vec::new(),
            strings: Vec::new(),
        }
    }
    /// An empty coupled model with room for `children` children and `couplings` couplings
    /// (saves reallocations when building large models).
    pub fn with_capacity(name: impl Into<String>, children: usize, couplings: usize) -> Self {
        let mut c = Coupled::new(name);
        c.children.reserve_exact(children);
        c.child_names.ends.reserve_exact(children);
        c.couplings.reserve_exact(couplings);
        c
    }
    /// Give the model another name (a sub-topology takes its component's name, say).
    pub fn rename(&mut self, name: impl Into<String>) {
        self.name = name.into();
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
            arity: super::port::Arity::Any,
        });
        self
    }
    /// Add an output port of any kind.
    pub fn add_output(&mut self, name: impl Into<Cow<'static, str>>) -> &mut Self {
        self.outputs.push(PortDecl {
            name: name.into(),
            kind: Cow::Borrowed(super::port::ANY_KIND),
            arity: super::port::Arity::Any,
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
    /// Add an atomic child called `name` (copied: a borrowed name needs no allocation).
    pub fn add_atomic(&mut self, name: impl AsRef<str>, model: impl Atomic<Msg = M>) -> ChildId {
        self.add_component(name, Component::Atomic(Box::new(model)))
    }
    /// Add a nested coupled child; its name is its own [`Coupled::name`].
    pub fn add_coupled(&mut self, model: Coupled<M>) -> ChildId {
        self.child_names.push(&model.name);
        self.children.push(Component::Coupled(Box::new(model)));
        ChildId(self.children.len() as u32 - 1)
    }
    /// Add a child of either kind (its name copied).
    pub fn add_component(&mut self, name: impl AsRef<str>, c: Component<M>) -> ChildId {
        self.child_names.push(name.as_ref());
        self.children.push(c);
        ChildId(self.children.len() as u32 - 1)
    }
    /// Couple `src` to `dst` (an own input or a child output, to an own output or a child input).
    pub fn connect(&mut self, src: impl Into<Endpoint>, dst: impl Into<Endpoint>) -> &mut Self {
        let src = self.raw_end(src.into());
        let dst = self.raw_end(dst.into());
        self.couplings.push(RawCoupling { src, dst });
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
    pub fn couplings(&self) -> impl Iterator<Item = Coupling> + '_ {
        self.couplings.iter().map(|c| Coupling {
            src: self.endpoint(c.src),
            dst: self.endpoint(c.dst),
        })
    }

    #[inline]
    fn intern(&mut self, s: Cow<'static, str>) -> u32 {
        // Couplings reuse a handful of port names: look back a few entries before adding one,
        // for the same literal first (one pointer comparison each), then for equal text. Two
        // equal entries are more than 8 apart, so both searches find the same entry.
        let n = self.strings.len();
        let recent = n.saturating_sub(8)..n;
        for k in recent.clone().rev() {
            let e: &str = &self.strings[k];
            if e.as_ptr() == s.as_ptr() && e.len() == s.len() {
                return k as u32;
            }
        }
        for k in recent.rev() {
            if *self.strings[k] == *s {
                return k as u32;
            }
        }
        self.strings.push(s);
        n as u32
    }

    #[inline]
    fn raw_end(&mut self, e: Endpoint) -> RawEnd {
        match e {
            Endpoint::Own(p) => RawEnd {
                child: OWN,
                port: self.intern(p),
            },
            Endpoint::Child(ChildRef::Id(id), p) => {
                // An id beyond the named range cannot be valid; keep it out of the flag bits.
                let child = id.0.min(NAMED - 1);
                RawEnd {
                    child,
                    port: self.intern(p),
                }
            }
            Endpoint::Child(ChildRef::Name(n), p) => {
                let child = NAMED | self.intern(n);
                RawEnd {
                    child,
                    port: self.intern(p),
                }
            }
        }
    }

    pub(crate) fn endpoint(&self, e: RawEnd) -> Endpoint {
        let port = self.strings[e.port as usize].clone();
        match e.child {
            OWN => Endpoint::Own(port),
            c if c & NAMED != 0 => Endpoint::Child(
                ChildRef::Name(self.strings[(c & !NAMED) as usize].clone()),
                port,
            ),
            c => Endpoint::Child(ChildRef::Id(ChildId(c)), port),
        }
    }
    /// Counts of (external input, internal, external output) couplings in this model and all
    /// nested coupled models (own-input to own-output feed-throughs count as external input).
    pub fn coupling_counts(&self) -> (usize, usize, usize) {
        let (mut eic, mut ic, mut eoc) = (0, 0, 0);
        for c in &self.couplings {
            match (c.src.child, c.dst.child) {
                (OWN, _) => eic += 1,
                (_, OWN) => eoc += 1,
                _ => ic += 1,
            }
        }
        for ch in &self.children {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_keep_each_name_apart() {
        let mut n = Names::with_capacity(2);
        assert_eq!(n.len(), 0);
        assert_eq!(n.try_get(0), None);
        for name in ["A1", "", "L300", "ü_2", "A1"] {
            n.push(name);
        }
        assert_eq!(n.len(), 5);
        assert_eq!(n.get(0), "A1");
        assert_eq!(n.get(1), "");
        assert_eq!(n.get(3), "ü_2");
        assert_eq!(n.try_get(4), Some("A1"));
        assert_eq!(n.try_get(5), None);
        let all: Vec<&str> = n.iter().collect();
        assert_eq!(all, ["A1", "", "L300", "ü_2", "A1"]);
    }
}
