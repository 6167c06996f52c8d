//! Shared test models and an observer that records every kernel callback.

use std::collections::VecDeque;

use evdevs::devs::{
    Atomic, Bag, Duration, InPort, Message, ModelError, ModelId, Observer, OutPort, Outbox,
    PortDecl, Receiver, Sender, Simulation, Time, Transition,
};

/// Seconds as an exact [`Time`] (panics on a bad literal, which is a bug in the test).
pub fn secs(s: f64) -> Time {
    Time::from_secs(s).expect("valid time literal")
}

/// Seconds as an exact [`Duration`].
pub fn dur(s: f64) -> Duration {
    Duration::from_secs(s).expect("valid duration literal")
}

// ---- observer --------------------------------------------------------------------------------

/// One kernel callback, as delivered to an [`Observer`].
#[derive(Clone, Debug, PartialEq)]
pub enum Event<M> {
    /// `on_step`.
    Step { t: Time, imminent: Vec<u32> },
    /// `on_message`.
    Message {
        t: Time,
        from: Sender,
        to: Receiver,
        msg: M,
    },
    /// `on_transition`.
    Transition {
        t: Time,
        model: ModelId,
        kind: Transition,
        next: Time,
    },
}

/// Records every callback in call order.
pub struct Recorder<M> {
    pub events: Vec<Event<M>>,
}

impl<M> Default for Recorder<M> {
    fn default() -> Self {
        Recorder { events: Vec::new() }
    }
}

impl<M: Message> Observer<M> for Recorder<M> {
    fn on_step(&mut self, t: Time, imminent: &[u32]) {
        self.events.push(Event::Step {
            t,
            imminent: imminent.to_vec(),
        });
    }
    fn on_message(&mut self, t: Time, from: Sender, to: Receiver, msg: &M) {
        self.events.push(Event::Message {
            t,
            from,
            to,
            msg: msg.clone(),
        });
    }
    fn on_transition(&mut self, t: Time, model: ModelId, kind: Transition, next: Time) {
        self.events.push(Event::Transition {
            t,
            model,
            kind,
            next,
        });
    }
}

impl<M: Message> Recorder<M> {
    /// Every `(t, model, kind, next)` transition in call order.
    pub fn transitions(&self) -> Vec<(Time, ModelId, Transition, Time)> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::Transition {
                    t,
                    model,
                    kind,
                    next,
                } => Some((*t, *model, *kind, *next)),
                _ => None,
            })
            .collect()
    }
    /// Every `(t, imminent)` step in call order.
    pub fn steps(&self) -> Vec<(Time, Vec<u32>)> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::Step { t, imminent } => Some((*t, imminent.clone())),
                _ => None,
            })
            .collect()
    }
    /// Every `(t, from, to, msg)` delivery in call order.
    pub fn messages(&self) -> Vec<(Time, Sender, Receiver, M)> {
        self.events
            .iter()
            .filter_map(|e| match e {
                Event::Message { t, from, to, msg } => Some((*t, *from, *to, msg.clone())),
                _ => None,
            })
            .collect()
    }
}

/// A trace event with model indices replaced by names, so that differently structured (flat
/// versus nested) models can be compared.
#[derive(Clone, Debug, PartialEq)]
pub enum Named<M> {
    Step(Time, Vec<String>),
    Message(Time, String, String, M),
    Transition(Time, String, &'static str, Time),
}

/// `model.port` of a sender (`inject:port` for a root input).
pub fn sender_label<M: Message>(sim: &Simulation<M>, from: Sender) -> String {
    match from {
        Sender::Model(m, p) => {
            let model = sim.models().nth(m.index()).expect("sender exists");
            format!(
                "{}.{}",
                sim.model_name(m),
                model.output_ports()[p.index()].name
            )
        }
        Sender::Injection(p) => format!("inject:{}", sim.root_inputs()[p as usize].name),
    }
}

/// `model.port` of a receiver (`root:port` for a root output).
pub fn receiver_label<M: Message>(sim: &Simulation<M>, to: Receiver) -> String {
    match to {
        Receiver::Model(m, p) => {
            let model = sim.models().nth(m.index()).expect("receiver exists");
            format!(
                "{}.{}",
                sim.model_name(m),
                model.input_ports()[p.index()].name
            )
        }
        Receiver::RootOutput(p) => format!("root:{}", sim.root_outputs()[p as usize].name),
    }
}

/// The recorded trace with names instead of indices.
pub fn named_trace<M: Message>(sim: &Simulation<M>, rec: &Recorder<M>) -> Vec<Named<M>> {
    rec.events
        .iter()
        .map(|e| match e {
            Event::Step { t, imminent } => Named::Step(
                *t,
                imminent
                    .iter()
                    .map(|&m| sim.model_name(ModelId(m)).to_string())
                    .collect(),
            ),
            Event::Message { t, from, to, msg } => Named::Message(
                *t,
                sender_label(sim, *from),
                receiver_label(sim, *to),
                msg.clone(),
            ),
            Event::Transition {
                t,
                model,
                kind,
                next,
            } => Named::Transition(*t, sim.model_name(*model).to_string(), kind.as_str(), *next),
        })
        .collect()
}

// ---- a scripted atomic model ------------------------------------------------------------------

/// A transition function call, as seen by the model itself.
#[derive(Clone, Debug, PartialEq)]
pub enum Call<M> {
    /// `δint`.
    Int,
    /// `δext(e, bag)`.
    Ext { e: Duration, bag: Vec<(InPort, M)> },
    /// A custom `δcon(bag)` (only with [`Scripted::custom_confluent`]).
    Con { bag: Vec<(InPort, M)> },
}

/// An atomic model that fires a fixed script of internal events and logs every transition call.
///
/// Each script entry is `(delay, outputs)`: the internal event happens `delay` after the previous
/// internal event (or after t = 0 for the first), and `λ` sends `outputs`. External events do not
/// move the schedule (σ is reduced by the elapsed time). After the script the model is passive.
pub struct Scripted<M> {
    inputs: Vec<PortDecl>,
    outputs: Vec<PortDecl>,
    script: VecDeque<(Duration, Vec<(OutPort, M)>)>,
    sigma: Duration,
    custom_con: bool,
    /// Every transition call, in order.
    pub log: Vec<Call<M>>,
}

impl<M: Message> Scripted<M> {
    /// A passive model with no ports.
    pub fn new() -> Self {
        Scripted {
            inputs: Vec::new(),
            outputs: Vec::new(),
            script: VecDeque::new(),
            sigma: Duration::INFINITY,
            custom_con: false,
            log: Vec::new(),
        }
    }
    /// Add an input port of any kind.
    pub fn input(mut self, name: &'static str) -> Self {
        self.inputs.push(PortDecl::any(name));
        self
    }
    /// Add an output port of any kind.
    pub fn output(mut self, name: &'static str) -> Self {
        self.outputs.push(PortDecl::any(name));
        self
    }
    /// Add an input port declaration.
    pub fn input_decl(mut self, decl: PortDecl) -> Self {
        self.inputs.push(decl);
        self
    }
    /// Add an output port declaration.
    pub fn output_decl(mut self, decl: PortDecl) -> Self {
        self.outputs.push(decl);
        self
    }
    /// Append an internal event `delay` after the previous one, sending `(port index, msg)`.
    pub fn fire(mut self, delay: Duration, sends: Vec<(u32, M)>) -> Self {
        if self.script.is_empty() {
            self.sigma = delay;
        }
        self.script.push_back((
            delay,
            sends.into_iter().map(|(p, m)| (OutPort(p), m)).collect(),
        ));
        self
    }
    /// Override `δcon` to log [`Call::Con`] and advance the script without calling `δext`.
    pub fn custom_confluent(mut self) -> Self {
        self.custom_con = true;
        self
    }
}

impl<M: Message> Default for Scripted<M> {
    fn default() -> Self {
        Scripted::new()
    }
}

impl<M: Message> Scripted<M> {
    fn advance(&mut self) {
        self.script.pop_front();
        self.sigma = self.script.front().map_or(Duration::INFINITY, |s| s.0);
    }
}

impl<M: Message> Atomic for Scripted<M> {
    type Msg = M;
    fn input_ports(&self) -> &[PortDecl] {
        &self.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        &self.outputs
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.log.push(Call::Int);
        self.advance();
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, M>) -> Result<(), ModelError> {
        self.log.push(Call::Ext {
            e,
            bag: bag.iter().map(|(p, m)| (p, m.clone())).collect(),
        });
        if !self.sigma.is_infinite() {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        Ok(())
    }
    fn delta_con(&mut self, bag: Bag<'_, M>) -> Result<(), ModelError> {
        if self.custom_con {
            self.log.push(Call::Con {
                bag: bag.iter().map(|(p, m)| (p, m.clone())).collect(),
            });
            self.advance();
        } else {
            self.delta_int()?;
            self.delta_ext(Duration::ZERO, bag)?;
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, M>) {
        if let Some((_, sends)) = self.script.front() {
            for (p, m) in sends {
                out.send(*p, m.clone());
            }
        }
    }
}

// ---- a FIFO server ------------------------------------------------------------------------------

/// A FIFO server with one input `in` and one output `out`: every message is served for
/// `service`, one at a time, in arrival (bag) order, then re-emitted unchanged.
pub struct Server<M> {
    service: Duration,
    queue: VecDeque<M>,
    sigma: Duration,
}

impl<M> Server<M> {
    /// An idle server.
    pub fn new(service: Duration) -> Self {
        Server {
            service,
            queue: VecDeque::new(),
            sigma: Duration::INFINITY,
        }
    }
}

static SERVER_IN: [PortDecl; 1] = [PortDecl::any("in")];
static SERVER_OUT: [PortDecl; 1] = [PortDecl::any("out")];

impl<M: Message> Atomic for Server<M> {
    type Msg = M;
    fn input_ports(&self) -> &[PortDecl] {
        &SERVER_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &SERVER_OUT
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.queue.pop_front();
        self.sigma = if self.queue.is_empty() {
            Duration::INFINITY
        } else {
            self.service
        };
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, M>) -> Result<(), ModelError> {
        let was_idle = self.queue.is_empty();
        self.queue.extend(bag.iter().map(|(_, m)| m.clone()));
        if was_idle {
            if !self.queue.is_empty() {
                self.sigma = self.service;
            }
        } else {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, M>) {
        if let Some(m) = self.queue.front() {
            out.send(OutPort(0), m.clone());
        }
    }
}

/// The concrete model at `path`.
pub fn model_at<'a, T: Atomic<Msg = M>, M: Message>(sim: &'a Simulation<M>, path: &str) -> &'a T {
    let id = sim
        .find_model(path)
        .unwrap_or_else(|| panic!("no model at {path}; have {:?}", sim.model_paths()));
    sim.model::<T>(id)
        .unwrap_or_else(|| panic!("model at {path} has another type"))
}

/// The model index at `path`.
pub fn id_of<M: Message>(sim: &Simulation<M>, path: &str) -> ModelId {
    sim.find_model(path)
        .unwrap_or_else(|| panic!("no model at {path}; have {:?}", sim.model_paths()))
}
