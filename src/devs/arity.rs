//! The checks and numbering done on the flattened routes, once they are known: each atomic
//! input's sources get their lanes ([`Delivery::lane`](super::atomic::Delivery)), and every
//! port's [`Arity`] and kind are checked between the models at the two ends of a route —
//! through any number of coupled-model ports, which flattening has already looked through.

use super::atomic::{Atomic, Message};
use super::error::BuildError;
use super::flatten::{Dest, RouteTable, Tree};
use super::port::{Arity, PortDecl};

/// Numbers the sources of every atomic input (its lanes: injected root inputs first, then
/// model outputs in model order) and checks every port's [`Arity`]: an input taking one
/// source has at most one atomic source, an output taking one receiver at most one receiver.
pub(super) fn lanes_and_arity<M: Message>(
    models: &[Box<dyn Atomic<Msg = M>>],
    tree: &Tree,
    out_base: &[u32],
    routes: &mut RouteTable,
    root_in_routes: &mut RouteTable,
) -> Result<(), BuildError> {
    // One flat slot per atomic input: its arity, lanes so far and atomic sources so far.
    let mut in_base = Vec::with_capacity(models.len() + 1);
    let mut arity: Vec<Arity> = Vec::new();
    let mut kinds: Vec<&PortDecl> = Vec::new();
    for m in models {
        in_base.push(arity.len() as u32);
        arity.extend(m.input_ports().iter().map(|d| d.arity));
        kinds.extend(m.input_ports().iter());
    }
    let slot = |d: &Dest| (in_base[d.model as usize] + d.port) as usize;
    let mut lanes = vec![0u32; arity.len()];
    for p in 0..root_in_routes.len() {
        for d in root_in_routes.dests_mut(p) {
            let s = slot(d);
            d.lane = lanes[s];
            lanes[s] += 1;
        }
    }
    let mut atomic_sources = vec![0u32; arity.len()];
    for (m, model) in models.iter().enumerate() {
        for (q, decl) in model.output_ports().iter().enumerate() {
            let p = (out_base[m] + q as u32) as usize;
            // Root outputs observe a flow; only models act on it.
            if decl.arity == Arity::One && routes.dests(p).len() > 1 {
                return Err(fan_out(models, tree, routes, p, m, q));
            }
            for d in routes.dests_mut(p) {
                let s = slot(d);
                // Kinds are checked per coupling; through root ports of kind `any` the two
                // model ports at the ends of the route must still agree.
                if !decl.kind_compatible(kinds[s]) {
                    return Err(BuildError::RouteKindMismatch {
                        src: port_label(tree, m as u32, &decl.name),
                        dst: port_label(tree, d.model, &kinds[s].name),
                        src_kind: decl.kind.to_string(),
                        dst_kind: kinds[s].kind.to_string(),
                    });
                }
                d.lane = lanes[s];
                lanes[s] += 1;
                atomic_sources[s] += 1;
                if arity[s] == Arity::One && atomic_sources[s] > 1 {
                    let (dm, dp) = (d.model, d.port);
                    return Err(many_sources(models, tree, out_base, routes, dm, dp));
                }
            }
        }
    }
    Ok(())
}

/// `path.port` of an atomic port, relative to the root model (as couplings are written there).
fn port_label(tree: &Tree, model: u32, port: &str) -> String {
    let path = tree.atomic_path(model);
    let rel = path
        .split_once('.')
        .map_or(path.as_str(), |(_, rest)| rest)
        .to_string();
    format!("{rel}.{port}")
}

fn fan_out<M: Message>(
    models: &[Box<dyn Atomic<Msg = M>>],
    tree: &Tree,
    routes: &RouteTable,
    p: usize,
    m: usize,
    q: usize,
) -> BuildError {
    let receivers: Vec<String> = routes
        .dests(p)
        .iter()
        .map(|d| {
            let name = &models[d.model as usize].input_ports()[d.port as usize].name;
            port_label(tree, d.model, name)
        })
        .collect();
    BuildError::FanOut {
        port: port_label(tree, m as u32, &models[m].output_ports()[q].name),
        receivers,
    }
}

fn many_sources<M: Message>(
    models: &[Box<dyn Atomic<Msg = M>>],
    tree: &Tree,
    out_base: &[u32],
    routes: &RouteTable,
    dm: u32,
    dp: u32,
) -> BuildError {
    let mut sources = Vec::new();
    for (m, model) in models.iter().enumerate() {
        for (q, decl) in model.output_ports().iter().enumerate() {
            let p = (out_base[m] + q as u32) as usize;
            if routes
                .dests(p)
                .iter()
                .any(|d| d.model == dm && d.port == dp)
            {
                sources.push(port_label(tree, m as u32, &decl.name));
            }
        }
    }
    let name = &models[dm as usize].input_ports()[dp as usize].name;
    BuildError::ManySources {
        port: port_label(tree, dm, name),
        sources,
    }
}

#[cfg(test)]
mod tests {
    use super::super::atomic::{Bag, ModelError, Outbox};
    use super::super::port::{InPort, OutPort};
    use super::super::simulation::Simulation;
    use super::super::time::{Duration, Time};
    use super::super::Coupled;
    use super::*;

    /// Sends 1.0 on `out` at t = 0; records the `(port, lane, value)` it receives.
    struct Node {
        ins: Vec<PortDecl>,
        outs: Vec<PortDecl>,
        fired: bool,
        got: Vec<(u32, u32, f64)>,
    }

    fn node(ins: &[(&'static str, Arity)], outs: &[(&'static str, Arity)]) -> Node {
        let decl = |(n, a): &(&'static str, Arity)| PortDecl::with_arity(n, "x", *a);
        Node {
            ins: ins.iter().map(decl).collect(),
            outs: outs.iter().map(decl).collect(),
            fired: false,
            got: Vec::new(),
        }
    }

    impl Atomic for Node {
        type Msg = f64;
        fn input_ports(&self) -> &[PortDecl] {
            &self.ins
        }
        fn output_ports(&self) -> &[PortDecl] {
            &self.outs
        }
        fn ta(&self) -> Duration {
            if self.fired || self.outs.is_empty() {
                Duration::INFINITY
            } else {
                Duration::ZERO
            }
        }
        fn delta_int(&mut self) -> Result<(), ModelError> {
            self.fired = true;
            Ok(())
        }
        fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, f64>) -> Result<(), ModelError> {
            for (InPort(p), lane, v) in bag.iter_lanes() {
                self.got.push((p, lane, *v));
            }
            Ok(())
        }
        fn lambda(&self, out: &mut Outbox<'_, f64>) {
            out.send(OutPort(0), 1.0);
        }
    }

    fn two_sources_into(arity: Arity) -> Coupled<f64> {
        let mut top = Coupled::new("top");
        top.add_input("ev");
        top.add_atomic("a", node(&[], &[("out", Arity::Any)]));
        top.add_atomic("b", node(&[], &[("out", Arity::Any)]));
        top.add_atomic("sink", node(&[("in", arity)], &[]));
        top.connect("a.out", "sink.in")
            .connect("b.out", "sink.in")
            .connect("ev", "sink.in");
        top
    }

    /// Regression (issue 10's adversarial test): a pass-through coupled model with ports of
    /// kind `any` joined a SOC output to a power input.
    #[test]
    fn kinds_are_checked_between_the_models_at_the_two_ends_of_a_route() {
        let typed = |n: &'static str, kind: &'static str, input: bool| Node {
            ins: if input {
                vec![PortDecl::new(n, kind)]
            } else {
                vec![]
            },
            outs: if input {
                vec![]
            } else {
                vec![PortDecl::new(n, kind)]
            },
            fired: false,
            got: Vec::new(),
        };
        let mut pt = Coupled::new("pt");
        pt.add_input("i").add_output("o");
        pt.connect("i", "o");
        let mut top = Coupled::new("top");
        top.add_atomic("soc", typed("out", "soc", false));
        top.add_atomic("aux", typed("in", "power_w", true));
        top.add_coupled(pt);
        top.connect("soc.out", "pt.i").connect("pt.o", "aux.in");
        let e = Simulation::new(top).err().unwrap();
        assert!(
            matches!(&e, BuildError::RouteKindMismatch { src, dst, .. }
                if src == "soc.out" && dst == "aux.in"),
            "{e}"
        );
    }

    #[test]
    fn a_one_source_input_fed_twice_is_refused_naming_both_sources() {
        let e = Simulation::new(two_sources_into(Arity::One)).err().unwrap();
        assert_eq!(
            e,
            BuildError::ManySources {
                port: "sink.in".into(),
                sources: vec!["a.out".into(), "b.out".into()],
            }
        );
        assert!(
            e.to_string()
                .contains("`a.out -> sink.in` and `b.out -> sink.in`"),
            "{e}"
        );
        // Any (the kernel's default) takes them.
        assert!(Simulation::new(two_sources_into(Arity::Any)).is_ok());
    }

    #[test]
    fn a_summing_input_gets_one_lane_per_source_root_inputs_first() {
        let mut sim = Simulation::new(two_sources_into(Arity::Sum)).unwrap();
        sim.inject_named(Time::ZERO, "ev", 5.0).unwrap();
        sim.run_until(Time::ZERO).unwrap();
        let id = sim.find_model("top.sink").unwrap();
        let mut got = sim.model::<Node>(id).unwrap().got.clone();
        got.sort_by_key(|x| x.1);
        assert_eq!(got, [(0, 0, 5.0), (0, 1, 1.0), (0, 2, 1.0)]);
    }

    #[test]
    fn a_flow_fanned_out_through_a_coupled_port_is_refused_and_root_outputs_do_not_count() {
        let mut inner = Coupled::new("inner");
        inner.add_input("in");
        inner.add_atomic("x", node(&[("in", Arity::One)], &[]));
        inner.add_atomic("y", node(&[("in", Arity::One)], &[]));
        inner.connect("in", "x.in").connect("in", "y.in");
        let mut top = Coupled::new("top");
        top.add_output("seen");
        top.add_atomic("src", node(&[], &[("flow", Arity::One)]));
        top.add_coupled(inner);
        top.connect("src.flow", "inner.in");
        let e = Simulation::new(top).err().unwrap();
        assert!(
            matches!(&e, BuildError::FanOut { port, receivers }
                if port == "src.flow" && receivers == &["inner.x.in", "inner.y.in"]),
            "{e}"
        );
        let mut top = Coupled::new("top");
        top.add_output("seen");
        top.add_atomic("src", node(&[], &[("flow", Arity::One)]));
        top.add_atomic("x", node(&[("in", Arity::One)], &[]));
        top.connect("src.flow", "x.in").connect("src.flow", "seen");
        assert!(Simulation::new(top).is_ok());
    }
}
