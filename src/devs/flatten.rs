//! Flattening a model tree into index tables: done once, when a simulation is built.
//!
//! Every port of every model (atomic or coupled) becomes a node; every coupling an edge. A route
//! is what a depth-first walk from an atomic output port (or a root input port) reaches through
//! coupled-model ports: atomic input ports and root output ports. Routes are stored in one flat
//! array indexed by global output-port number, so the event loop never looks up a name.

use super::atomic::{Atomic, Message};
use std::borrow::Cow;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use super::coupled::{Component, Coupled, Names, RawCoupling, RawEnd, NAMED, OWN};
use super::error::{did_you_mean, BuildError, PortDirection};
use super::port::{same_str, PortDecl};

/// Receiver model index meaning "a root output port".
pub(crate) const ROOT: u32 = u32::MAX;

/// One receiver of a route: an atomic model's input port, or (model = [`ROOT`]) a root output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Dest {
    pub model: u32,
    pub port: u32,
    /// The source's lane on that input ([`Delivery::lane`](super::atomic::Delivery)).
    pub lane: u32,
}

/// Names and parents of every model, from which paths are built on demand (storing every full
/// path would cost O(depth) bytes per model: 67 MB for DEVStone HO 300×300).
#[derive(Default)]
pub(crate) struct Tree {
    pub atomic_name: Names,
    pub atomic_parent: Vec<u32>,
    pub coupled_name: Vec<String>,
    /// Parent of each coupled model (`u32::MAX` for the root, index 0).
    pub coupled_parent: Vec<u32>,
}

impl Tree {
    /// `root.child.grandchild` of a coupled model.
    pub fn coupled_path(&self, c: u32) -> String {
        let mut chain = Vec::new();
        let mut k = c;
        while k != u32::MAX {
            chain.push(self.coupled_name[k as usize].as_str());
            k = self.coupled_parent[k as usize];
        }
        chain.reverse();
        chain.join(".")
    }
    /// Full path of an atomic model.
    pub fn atomic_path(&self, m: u32) -> String {
        let mut p = self.coupled_path(self.atomic_parent[m as usize]);
        p.push('.');
        p.push_str(self.atomic_name.get(m as usize));
        p
    }
}

/// Receivers per source port in compressed-row form, atomic receivers apart from root outputs
/// so the event loop's delivery path has no branch for the rare root case.
#[derive(Default)]
pub(crate) struct RouteTable {
    start: Vec<u32>,
    dests: Vec<Dest>,
    root_start: Vec<u32>,
    root_ports: Vec<u32>,
}

impl RouteTable {
    /// Room for `ports` source ports and `dests` receivers.
    fn with_capacity(ports: usize, dests: usize) -> Self {
        RouteTable {
            start: Vec::with_capacity(ports + 1),
            dests: Vec::with_capacity(dests),
            root_start: Vec::with_capacity(ports + 1),
            root_ports: Vec::new(),
        }
    }
    /// Gives back the room the tables did not use.
    fn shrink_to_fit(&mut self) {
        self.start.shrink_to_fit();
        self.dests.shrink_to_fit();
        self.root_start.shrink_to_fit();
        self.root_ports.shrink_to_fit();
    }
    fn push_port(&mut self, found: &[Dest]) {
        if self.start.is_empty() {
            self.start.push(0);
            self.root_start.push(0);
        }
        for d in found {
            if d.model == ROOT {
                self.root_ports.push(d.port);
            } else {
                self.dests.push(*d);
            }
        }
        self.start.push(self.dests.len() as u32);
        self.root_start.push(self.root_ports.len() as u32);
    }
    /// Atomic receivers of source port `p`.
    #[inline]
    pub fn dests(&self, p: usize) -> &[Dest] {
        &self.dests[self.start[p] as usize..self.start[p + 1] as usize]
    }
    /// Number of source ports.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
    /// Atomic receivers of source port `p`, to set their lanes.
    pub(crate) fn dests_mut(&mut self, p: usize) -> &mut [Dest] {
        &mut self.dests[self.start[p] as usize..self.start[p + 1] as usize]
    }
    /// True when source port `p` feeds a root output port.
    #[inline]
    pub fn has_root_ports(&self, p: usize) -> bool {
        self.root_start[p] != self.root_start[p + 1]
    }
    /// Root output ports fed by source port `p`.
    #[inline]
    pub fn root_ports(&self, p: usize) -> &[u32] {
        &self.root_ports[self.root_start[p] as usize..self.root_start[p + 1] as usize]
    }
}

/// A port node (8 bytes).
#[derive(Clone, Copy)]
enum Node {
    /// An input of the atomic model with this index (the port is the node's offset from the
    /// model's first input node).
    AtomicIn(u32),
    AtomicOut,
    CoupledIn,
    /// An output of a coupled model other than the root.
    CoupledOut,
    /// An output of the root, with its port index.
    RootOut(u32),
}

/// Port nodes of one child, for coupling resolution.
#[derive(Clone, Copy)]
struct ChildPorts {
    in_base: u32,
    out_base: u32,
    /// Atomic model index or coupled node index.
    which: Which,
}

/// Child names of one coupled model → child index. FNV-1a: names are short, and SipHash would
/// cost more than the rest of the lookup.
type NameIndex<'a> = HashMap<&'a str, u32, BuildHasherDefault<NameHasher>>;

#[derive(Default)]
struct NameHasher(u64);

impl Hasher for NameHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        let mut h = if self.0 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        self.0 = h;
    }
}

/// What coupling resolution needs to know about the coupled model being visited.
struct Scope<'a> {
    cidx: u32,
    names: &'a Names,
    index: &'a NameIndex<'a>,
    children: &'a [ChildPorts],
    strings: &'a [Cow<'static, str>],
}

impl Scope<'_> {
    /// The coupling as written (`a.out -> b.in`), with real names for children given by handle.
    fn describe(&self, c: RawCoupling) -> String {
        let end = |e: RawEnd| {
            let port = &self.strings[e.port as usize];
            match e.child {
                OWN => port.to_string(),
                c if c & NAMED != 0 => format!("{}.{port}", self.strings[(c & !NAMED) as usize]),
                c => match self.names.try_get(c as usize) {
                    Some(n) => format!("{n}.{port}"),
                    None => format!("#{c}.{port}"),
                },
            }
        };
        format!("{} -> {}", end(c.src), end(c.dst))
    }
}

#[derive(Clone, Copy)]
enum Which {
    Atomic(u32),
    Coupled(u32),
}

struct CoupledInfo {
    inputs: Vec<PortDecl>,
    outputs: Vec<PortDecl>,
    in_base: u32,
    out_base: u32,
}

/// The flattened model.
pub(crate) struct Flat<M> {
    pub models: Vec<Box<dyn Atomic<Msg = M>>>,
    pub tree: Tree,
    /// Per model, the global number of its output port 0 (length models + 1).
    pub out_base: Vec<u32>,
    /// Receivers of every atomic output port, by global port number.
    pub routes: RouteTable,
    pub root_inputs: Vec<PortDecl>,
    pub root_outputs: Vec<PortDecl>,
    /// Receivers of every root input port.
    pub root_in_routes: RouteTable,
}

struct Flattener<M> {
    models: Vec<Box<dyn Atomic<Msg = M>>>,
    tree: Tree,
    atomic_in_base: Vec<u32>,
    atomic_out_base: Vec<u32>,
    nodes: Vec<Node>,
    coupled: Vec<CoupledInfo>,
    edges: Vec<(u32, u32)>,
    /// The input and output port lists (address, length) of the last atomic model whose port
    /// names were checked: models of one type share one static list, checked once.
    checked_ports: Option<(usize, usize, usize, usize)>,
}

/// Sizes of a model tree, counted before it is flattened so that every table is allocated
/// once, at its final size (no regrowth copies, no slack: HO 300×300 has 89,402 atomics).
#[derive(Default)]
struct Sizes {
    atomics: usize,
    coupled: usize,
    nodes: usize,
    couplings: usize,
    atomic_outputs: usize,
}

fn sizes<M: Message>(root: &Coupled<M>) -> Sizes {
    let mut s = Sizes::default();
    let mut stack = vec![root];
    while let Some(c) = stack.pop() {
        s.coupled += 1;
        s.nodes += c.inputs.len() + c.outputs.len();
        s.couplings += c.couplings.len();
        for ch in &c.children {
            match ch {
                Component::Atomic(a) => {
                    let outs = a.output_ports().len();
                    s.atomics += 1;
                    s.atomic_outputs += outs;
                    s.nodes += a.input_ports().len() + outs;
                }
                Component::Coupled(sub) => stack.push(sub),
            }
        }
    }
    s
}

/// Names must be non-empty and free of `.` (the path separator); the error is the name.
fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.contains('.') {
        return Err(name.to_string());
    }
    Ok(())
}

/// Check port names; `model` builds the owner's path, only when there is an error to report.
fn check_ports(
    model: &dyn Fn() -> String,
    decls: &[PortDecl],
    direction: PortDirection,
) -> Result<(), BuildError> {
    for (i, d) in decls.iter().enumerate() {
        check_name(&d.name).map_err(|name| BuildError::InvalidName {
            model: model(),
            name,
        })?;
        if decls[..i].iter().any(|e| e.name == d.name) {
            return Err(BuildError::DuplicatePort {
                model: model(),
                port: d.name.to_string(),
                direction,
            });
        }
    }
    Ok(())
}

fn find(decls: &[PortDecl], name: &str) -> Option<usize> {
    decls.iter().position(|d| same_str(&d.name, name))
}

/// Drops a model tree without recursion (a deep tree's recursive drop would overflow the
/// stack).
fn dismantle<M>(root: Coupled<M>) {
    let mut stack = vec![root];
    while let Some(mut c) = stack.pop() {
        for comp in c.children.drain(..) {
            if let Component::Coupled(sub) = comp {
                stack.push(*sub);
            }
        }
    }
}

/// A coupled model being visited: its children still to visit, the port nodes of those
/// visited, and what resolving its couplings needs once they all are.
struct Frame<M> {
    cidx: u32,
    names: Names,
    comps: std::vec::IntoIter<Component<M>>,
    child_ports: Vec<ChildPorts>,
    couplings: Vec<RawCoupling>,
    strings: Vec<Cow<'static, str>>,
}

impl<M: Message> Flattener<M> {
    /// Visits the tree under `root` depth first, with an explicit stack rather than one call
    /// per level (DEVStone's depth, and so the tree's, is the user's choice): coupled and
    /// atomic models are numbered in pre-order, each coupled model's couplings are resolved
    /// once all its children are visited. A tree left unvisited by an error is dropped without
    /// recursion.
    fn visit(&mut self, root: Coupled<M>) -> Result<(), BuildError> {
        let mut stack: Vec<Frame<M>> = Vec::new();
        let result = self.walk(root, &mut stack);
        if result.is_err() {
            for f in stack.drain(..) {
                for comp in f.comps {
                    if let Component::Coupled(sub) = comp {
                        dismantle(*sub);
                    }
                }
            }
        }
        result
    }

    fn walk(&mut self, root: Coupled<M>, stack: &mut Vec<Frame<M>>) -> Result<(), BuildError> {
        let frame = self.enter(root, u32::MAX)?;
        stack.push(frame);
        while let Some(top) = stack.last_mut() {
            match top.comps.next() {
                Some(Component::Atomic(model)) => {
                    let i = top.child_ports.len();
                    let ports = self.atomic(top.cidx, top.names.get(i), model)?;
                    top.child_ports.push(ports);
                }
                Some(Component::Coupled(sub)) => {
                    let parent = top.cidx;
                    let frame = self.enter(*sub, parent)?;
                    stack.push(frame);
                }
                None => {
                    let Some(frame) = stack.pop() else { break };
                    let cidx = frame.cidx;
                    self.leave(frame)?;
                    if let Some(parent) = stack.last_mut() {
                        let info = &self.coupled[cidx as usize];
                        parent.child_ports.push(ChildPorts {
                            in_base: info.in_base,
                            out_base: info.out_base,
                            which: Which::Coupled(cidx),
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Numbers coupled model `c` (child of `parent`) and its ports, checks its port and child
    /// names; returns its frame. On error `c`'s children are dropped without recursion.
    fn enter(&mut self, c: Coupled<M>, parent: u32) -> Result<Frame<M>, BuildError> {
        let Coupled {
            name,
            inputs,
            outputs,
            child_names: names,
            children: comps,
            couplings,
            strings,
        } = c;
        let drop_children = |comps: Vec<Component<M>>| {
            for comp in comps {
                if let Component::Coupled(sub) = comp {
                    dismantle(*sub);
                }
            }
        };
        let cidx = self.coupled.len() as u32;
        self.tree.coupled_name.push(name);
        self.tree.coupled_parent.push(parent);
        let path = || self.tree.coupled_path(cidx);
        if let Err(e) = check_ports(&path, &inputs, PortDirection::Input)
            .and_then(|()| check_ports(&path, &outputs, PortDirection::Output))
        {
            drop_children(comps);
            return Err(e);
        }
        let in_base = self.nodes.len() as u32;
        self.nodes
            .extend((0..inputs.len() as u32).map(|_| Node::CoupledIn));
        let out_base = self.nodes.len() as u32;
        self.nodes.extend((0..outputs.len() as u32).map(|p| {
            if cidx == 0 {
                Node::RootOut(p)
            } else {
                Node::CoupledOut
            }
        }));
        self.coupled.push(CoupledInfo {
            inputs,
            outputs,
            in_base,
            out_base,
        });
        if let Err(e) = self.check_children(cidx, &names) {
            drop_children(comps);
            return Err(e);
        }
        Ok(Frame {
            cidx,
            child_ports: Vec::with_capacity(comps.len()),
            names,
            comps: comps.into_iter(),
            couplings,
            strings,
        })
    }

    /// Child names of coupled model `cidx` are valid (no two alike is checked when its
    /// couplings are resolved, [`Flattener::leave`]).
    fn check_children(&self, cidx: u32, names: &Names) -> Result<(), BuildError> {
        for n in names.iter() {
            check_name(n).map_err(|name| BuildError::InvalidName {
                model: self.tree.coupled_path(cidx),
                name,
            })?;
        }
        Ok(())
    }

    /// Numbers atomic child `name` of coupled model `cidx` and its ports.
    fn atomic(
        &mut self,
        cidx: u32,
        name: &str,
        model: Box<dyn Atomic<Msg = M>>,
    ) -> Result<ChildPorts, BuildError> {
        let (ins, outs) = (model.input_ports(), model.output_ports());
        let key = (
            ins.as_ptr() as usize,
            ins.len(),
            outs.as_ptr() as usize,
            outs.len(),
        );
        // The same lists (same address and length, alive in `self.models`) were checked.
        if self.checked_ports != Some(key) {
            let child_path = || format!("{}.{}", self.tree.coupled_path(cidx), name);
            check_ports(&child_path, ins, PortDirection::Input)?;
            check_ports(&child_path, outs, PortDirection::Output)?;
            self.checked_ports = Some(key);
        }
        let idx = self.models.len() as u32;
        let in_base = self.nodes.len() as u32;
        // Input nodes carry their port index; the model is found through `atomic_in_base`.
        self.nodes
            .extend((0..model.input_ports().len()).map(|_| Node::AtomicIn(idx)));
        let out_base = self.nodes.len() as u32;
        self.nodes
            .extend((0..model.output_ports().len()).map(|_| Node::AtomicOut));
        self.atomic_in_base.push(in_base);
        self.atomic_out_base.push(out_base);
        self.models.push(model);
        self.tree.atomic_name.push(name);
        self.tree.atomic_parent.push(cidx);
        Ok(ChildPorts {
            in_base,
            out_base,
            which: Which::Atomic(idx),
        })
    }

    /// Resolves the couplings of a coupled model whose children are all visited, and names
    /// its atomic children.
    fn leave(&mut self, frame: Frame<M>) -> Result<(), BuildError> {
        let Frame {
            cidx,
            names,
            child_ports,
            couplings,
            strings,
            ..
        } = frame;
        // Children by name, for duplicates and for couplings that name them (built once, when
        // the children are visited: a second index per coupled model cost HO 300×300 ~15 %).
        let mut index: NameIndex<'_> =
            HashMap::with_capacity_and_hasher(names.len(), Default::default());
        for (i, n) in names.iter().enumerate() {
            if index.insert(n, i as u32).is_some() {
                return Err(BuildError::DuplicateChild {
                    model: self.tree.coupled_path(cidx),
                    name: n.to_string(),
                });
            }
        }
        let scope = Scope {
            cidx,
            names: &names,
            index: &index,
            children: &child_ports,
            strings: &strings,
        };
        for cp in &couplings {
            let text = || scope.describe(*cp);
            let src = self.resolve(&scope, cp.src, true, &text)?;
            let dst = self.resolve(&scope, cp.dst, false, &text)?;
            if cp.src.child != OWN && cp.dst.child != OWN && src.2 == dst.2 {
                return Err(BuildError::SelfCoupling {
                    model: self.tree.coupled_path(cidx),
                    coupling: text(),
                });
            }
            if !src.1.kind_compatible(dst.1) {
                return Err(BuildError::KindMismatch {
                    model: self.tree.coupled_path(cidx),
                    coupling: text(),
                    src_kind: src.1.kind.to_string(),
                    dst_kind: dst.1.kind.to_string(),
                });
            }
            self.edges.push((src.0, dst.0));
        }
        Ok(())
    }

    /// Resolve an endpoint to (node, port declaration, child index or `u32::MAX` for own ports).
    fn resolve<'a>(
        &'a self,
        scope: &Scope<'_>,
        ep: RawEnd,
        is_src: bool,
        text: &dyn Fn() -> String,
    ) -> Result<(u32, &'a PortDecl, u32), BuildError> {
        // The common case first: a child given by handle, with the port where it is looked for
        // (the same result as below, without the error paths).
        if ep.child & NAMED == 0 {
            if let Some(ch) = scope.children.get(ep.child as usize) {
                let want: &[PortDecl] = match (ch.which, is_src) {
                    (Which::Atomic(m), true) => self.models[m as usize].output_ports(),
                    (Which::Atomic(m), false) => self.models[m as usize].input_ports(),
                    (Which::Coupled(c), true) => &self.coupled[c as usize].outputs,
                    (Which::Coupled(c), false) => &self.coupled[c as usize].inputs,
                };
                if let Some(i) = find(want, &scope.strings[ep.port as usize]) {
                    let base = if is_src { ch.out_base } else { ch.in_base };
                    return Ok((base + i as u32, &want[i], ep.child));
                }
            }
        }
        let (cidx, names, children) = (scope.cidx, scope.names, scope.children);
        let p: &str = &scope.strings[ep.port as usize];
        let me = &self.coupled[cidx as usize];
        let here = || self.tree.coupled_path(cidx);
        let err_port = |owner: String, port: &str, direction: PortDirection, cands: &[PortDecl]| {
            BuildError::UnknownPort {
                model: here(),
                coupling: text(),
                owner,
                port: port.to_string(),
                direction,
                suggestion: did_you_mean(port, cands.iter().map(|d| d.name.as_ref())),
            }
        };
        let wrong = |owner: String, port: &str, actual: PortDirection, needed: &'static str| {
            BuildError::WrongDirection {
                model: here(),
                coupling: text(),
                owner,
                port: port.to_string(),
                actual,
                needed,
            }
        };
        match ep.child {
            OWN => {
                // A source on the model itself must be one of its inputs; a destination an output.
                let (want, other, dir, base) = if is_src {
                    (&me.inputs, &me.outputs, PortDirection::Input, me.in_base)
                } else {
                    (&me.outputs, &me.inputs, PortDirection::Output, me.out_base)
                };
                match find(want, p) {
                    Some(i) => Ok((base + i as u32, &want[i], u32::MAX)),
                    None if find(other, p).is_some() => Err(if is_src {
                        wrong(
                            here(),
                            p,
                            PortDirection::Output,
                            "a source (only an own input can feed children)",
                        )
                    } else {
                        wrong(
                            here(),
                            p,
                            PortDirection::Input,
                            "a destination (only an own output can receive from children)",
                        )
                    }),
                    None => Err(err_port(here(), p, dir, want)),
                }
            }
            child => {
                let ci = match child {
                    c if c & NAMED == 0 && (c as usize) < children.len() => c,
                    c if c & NAMED == 0 => {
                        return Err(BuildError::UnknownChild {
                            model: here(),
                            coupling: text(),
                            child: format!("#{c}"),
                            suggestion: None,
                        })
                    }
                    c => {
                        let n: &str = &scope.strings[(c & !NAMED) as usize];
                        match scope.index.get(n) {
                            Some(&i) => i,
                            None => {
                                return Err(BuildError::UnknownChild {
                                    model: here(),
                                    coupling: text(),
                                    child: n.to_string(),
                                    suggestion: did_you_mean(n, names.iter()),
                                })
                            }
                        }
                    }
                };
                let ch = children[ci as usize];
                let owner = || format!("{}.{}", here(), names.get(ci as usize));
                // A child source must be one of its outputs; a child destination an input (the
                // other list is only read for an error).
                let ports = |src: bool| -> &'a [PortDecl] {
                    match (ch.which, src) {
                        (Which::Atomic(m), true) => self.models[m as usize].output_ports(),
                        (Which::Atomic(m), false) => self.models[m as usize].input_ports(),
                        (Which::Coupled(c), true) => &self.coupled[c as usize].outputs,
                        (Which::Coupled(c), false) => &self.coupled[c as usize].inputs,
                    }
                };
                let want = ports(is_src);
                let (dir, base) = if is_src {
                    (PortDirection::Output, ch.out_base)
                } else {
                    (PortDirection::Input, ch.in_base)
                };
                match find(want, p) {
                    Some(i) => Ok((base + i as u32, &want[i], ci)),
                    None if find(ports(!is_src), p).is_some() => Err(if is_src {
                        wrong(
                            owner(),
                            p,
                            PortDirection::Input,
                            "a source (only a child's output can send)",
                        )
                    } else {
                        wrong(
                            owner(),
                            p,
                            PortDirection::Output,
                            "a destination (only a child's input can receive)",
                        )
                    }),
                    None => Err(err_port(owner(), p, dir, want)),
                }
            }
        }
    }

    /// The coupled model whose coupling has source node `s` (for an error message): a
    /// coupled model's own input feeds its couplings, a child's output its parent's.
    fn edge_owner(&self, s: u32) -> u32 {
        for (ci, c) in self.coupled.iter().enumerate() {
            if s >= c.in_base && s < c.in_base + c.inputs.len() as u32 {
                return ci as u32;
            }
            if s >= c.out_base && s < c.out_base + c.outputs.len() as u32 {
                return self.tree.coupled_parent[ci];
            }
        }
        for (m, &ob) in self.atomic_out_base.iter().enumerate() {
            if s >= ob && s < ob + self.models[m].output_ports().len() as u32 {
                return self.tree.atomic_parent[m];
            }
        }
        0
    }

    fn node_label(&self, node: u32) -> String {
        // Find the owner by searching the bases (only used for error messages).
        for (m, (&ib, &ob)) in self
            .atomic_in_base
            .iter()
            .zip(&self.atomic_out_base)
            .enumerate()
        {
            let model = &self.models[m];
            let ni = model.input_ports().len() as u32;
            let no = model.output_ports().len() as u32;
            if node >= ib && node < ib + ni {
                return format!(
                    "{}.{}",
                    self.tree.atomic_path(m as u32),
                    model.input_ports()[(node - ib) as usize].name
                );
            }
            if node >= ob && node < ob + no {
                return format!(
                    "{}.{}",
                    self.tree.atomic_path(m as u32),
                    model.output_ports()[(node - ob) as usize].name
                );
            }
        }
        for (ci, c) in self.coupled.iter().enumerate() {
            let ni = c.inputs.len() as u32;
            let no = c.outputs.len() as u32;
            if node >= c.in_base && node < c.in_base + ni {
                return format!(
                    "{}.{}",
                    self.tree.coupled_path(ci as u32),
                    c.inputs[(node - c.in_base) as usize].name
                );
            }
            if node >= c.out_base && node < c.out_base + no {
                return format!(
                    "{}.{}",
                    self.tree.coupled_path(ci as u32),
                    c.outputs[(node - c.out_base) as usize].name
                );
            }
        }
        format!("#{node}")
    }
}

/// Flatten `root` into index tables, checking every name and coupling.
pub(crate) fn flatten<M: Message>(root: Coupled<M>) -> Result<Flat<M>, BuildError> {
    check_name(&root.name).map_err(|name| BuildError::InvalidName {
        model: "<root>".into(),
        name,
    })?;
    let n = sizes(&root);
    let mut f = Flattener {
        models: Vec::with_capacity(n.atomics),
        tree: Tree {
            atomic_name: Names::with_capacity(n.atomics),
            atomic_parent: Vec::with_capacity(n.atomics),
            coupled_name: Vec::with_capacity(n.coupled),
            coupled_parent: Vec::with_capacity(n.coupled),
        },
        atomic_in_base: Vec::with_capacity(n.atomics),
        atomic_out_base: Vec::with_capacity(n.atomics),
        nodes: Vec::with_capacity(n.nodes),
        coupled: Vec::with_capacity(n.coupled),
        edges: Vec::with_capacity(n.couplings),
        checked_ports: None,
    };
    f.visit(root)?;

    let n_nodes = f.nodes.len();

    // Edges in CSR form, by source, keeping declaration order: count, sum, then place each
    // edge at its source's cursor (which ends at the next source's start) and shift back.
    let mut edge_start = vec![0u32; n_nodes + 1];
    for &(s, _) in &f.edges {
        edge_start[s as usize + 1] += 1;
    }
    for i in 0..n_nodes {
        edge_start[i + 1] += edge_start[i];
    }
    let mut edge_dst = vec![0u32; f.edges.len()];
    for &(s, d) in &f.edges {
        let cursor = &mut edge_start[s as usize];
        edge_dst[*cursor as usize] = d;
        *cursor += 1;
    }
    for i in (1..=n_nodes).rev() {
        edge_start[i] = edge_start[i - 1];
    }
    edge_start[0] = 0;

    // Duplicate couplings: equal (src, dst) pairs share a source, so compare within each
    // source's (usually short) destination list.
    let mut scratch: Vec<u32> = Vec::new();
    for n in 0..n_nodes {
        let dsts = &edge_dst[edge_start[n] as usize..edge_start[n + 1] as usize];
        if dsts.len() < 2 {
            continue;
        }
        scratch.clear();
        scratch.extend_from_slice(dsts);
        scratch.sort_unstable();
        if let Some(w) = scratch.windows(2).find(|w| w[0] == w[1]) {
            let (s, d) = (n as u32, w[0]);
            let owner = &f.tree.coupled_path(f.edge_owner(s));
            let rel = |label: String| {
                label
                    .strip_prefix(&format!("{owner}."))
                    .map(str::to_string)
                    .unwrap_or(label)
            };
            return Err(BuildError::DuplicateCoupling {
                model: owner.clone(),
                coupling: format!("{} -> {}", rel(f.node_label(s)), rel(f.node_label(d))),
            });
        }
    }
    // The edge list is in CSR form now; free it before the routes are built.
    f.edges = Vec::new();

    // Loops of couplings through coupled ports are errors, even where no sender reaches them:
    // colour every coupled-port node (0 new, 1 on the DFS path, 2 done).
    let mut colour = vec![0u8; n_nodes];
    let mut lstack: Vec<(u32, u32)> = Vec::new();
    for s0 in 0..n_nodes {
        if colour[s0] != 0
            || !matches!(
                f.nodes[s0],
                Node::CoupledIn | Node::CoupledOut | Node::RootOut(_)
            )
        {
            continue;
        }
        lstack.push((s0 as u32, edge_start[s0]));
        colour[s0] = 1;
        while let Some(top) = lstack.last_mut() {
            let (n, k) = *top;
            if k < edge_start[n as usize + 1] {
                top.1 += 1;
                let d = edge_dst[k as usize] as usize;
                if !matches!(
                    f.nodes[d],
                    Node::CoupledIn | Node::CoupledOut | Node::RootOut(_)
                ) {
                    continue;
                }
                match colour[d] {
                    0 => {
                        colour[d] = 1;
                        lstack.push((d as u32, edge_start[d]));
                    }
                    1 => {
                        let pos = lstack
                            .iter()
                            .position(|&(x, _)| x as usize == d)
                            .unwrap_or(0);
                        let mut ports: Vec<String> = lstack[pos..]
                            .iter()
                            .map(|&(x, _)| f.node_label(x))
                            .collect();
                        ports.push(f.node_label(d as u32));
                        return Err(BuildError::CouplingLoop { ports });
                    }
                    _ => {}
                }
            } else {
                colour[n as usize] = 2;
                lstack.pop();
            }
        }
    }

    let mut on_stack = vec![false; n_nodes];
    let mut stack: Vec<(u32, u32)> = Vec::new();
    let mut walk = |start: u32, out: &mut Vec<Dest>| -> Result<(), BuildError> {
        stack.clear();
        stack.push((start, edge_start[start as usize]));
        on_stack[start as usize] = true;
        while let Some(top) = stack.last_mut() {
            let (n, k) = *top;
            if k < edge_start[n as usize + 1] {
                top.1 += 1;
                let d = edge_dst[k as usize];
                match f.nodes[d as usize] {
                    Node::AtomicIn(m) => out.push(Dest {
                        model: m,
                        port: d - f.atomic_in_base[m as usize],
                        lane: 0,
                    }),
                    Node::RootOut(p) => out.push(Dest {
                        model: ROOT,
                        port: p,
                        lane: 0,
                    }),
                    Node::CoupledIn | Node::CoupledOut => {
                        if on_stack[d as usize] {
                            let pos = stack.iter().position(|&(x, _)| x == d).unwrap_or(0);
                            let mut ports: Vec<String> =
                                stack[pos..].iter().map(|&(x, _)| f.node_label(x)).collect();
                            ports.push(f.node_label(d));
                            return Err(BuildError::CouplingLoop { ports });
                        }
                        on_stack[d as usize] = true;
                        stack.push((d, edge_start[d as usize]));
                    }
                    Node::AtomicOut => {}
                }
            } else {
                on_stack[n as usize] = false;
                stack.pop();
            }
        }
        Ok(())
    };

    drop(colour);
    let mut out_base = Vec::with_capacity(f.models.len() + 1);
    // One receiver per output is a guess; the table is shrunk to its size at the end.
    let mut routes = RouteTable::with_capacity(n.atomic_outputs, n.atomic_outputs);
    let mut found = Vec::new();
    let mut gport = 0u32;
    for (m, model) in f.models.iter().enumerate() {
        out_base.push(gport);
        for p in 0..model.output_ports().len() as u32 {
            found.clear();
            walk(f.atomic_out_base[m] + p, &mut found)?;
            routes.push_port(&found);
            gport += 1;
        }
    }
    out_base.push(gport);

    let root = &f.coupled[0];
    let mut root_in_routes = RouteTable::default();
    for p in 0..root.inputs.len() as u32 {
        found.clear();
        walk(root.in_base + p, &mut found)?;
        root_in_routes.push_port(&found);
    }

    super::arity::lanes_and_arity(
        &f.models,
        &f.tree,
        &out_base,
        &mut routes,
        &mut root_in_routes,
    )?;

    routes.shrink_to_fit();
    root_in_routes.shrink_to_fit();
    let mut coupled = std::mem::take(&mut f.coupled);
    let root_inputs = std::mem::take(&mut coupled[0].inputs);
    let root_outputs = std::mem::take(&mut coupled[0].outputs);
    Ok(Flat {
        models: f.models,
        tree: f.tree,
        out_base,
        routes,
        root_inputs,
        root_outputs,
        root_in_routes,
    })
}
