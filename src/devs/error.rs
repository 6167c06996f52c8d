//! Typed errors of the kernel: one enum for building a simulation, one for running it.

use super::time::Time;

/// Port direction, for error messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PortDirection {
    /// An input port.
    Input,
    /// An output port.
    Output,
}

impl std::fmt::Display for PortDirection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PortDirection::Input => "input",
            PortDirection::Output => "output",
        })
    }
}

fn hint(s: &Option<String>) -> String {
    match s {
        Some(s) => format!(" (did you mean \"{s}\"?)"),
        None => String::new(),
    }
}

/// Why a model tree could not be turned into a [`Simulation`](crate::devs::Simulation).
/// Every variant names the model path (`root.level2.A3`) and, where one is involved, the
/// coupling and port.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// A name is empty or contains a `.`.
    #[error("{model}: invalid name \"{name}\": names must be non-empty and contain no '.'")]
    InvalidName {
        /// Path of the model holding the name.
        model: String,
        /// The offending name.
        name: String,
    },
    /// Two children share a name.
    #[error("{model}: duplicate child name \"{name}\"")]
    DuplicateChild {
        /// Path of the coupled model.
        model: String,
        /// The repeated name.
        name: String,
    },
    /// Two ports of one direction share a name.
    #[error("{model}: duplicate {direction} port \"{port}\"")]
    DuplicatePort {
        /// Path of the model.
        model: String,
        /// The repeated port name.
        port: String,
        /// Input or output.
        direction: PortDirection,
    },
    /// A coupling names a child that does not exist.
    #[error(
        "{model}: coupling `{coupling}`: unknown child \"{child}\"{}",
        hint(suggestion)
    )]
    UnknownChild {
        /// Path of the coupled model holding the coupling.
        model: String,
        /// The coupling, as written.
        coupling: String,
        /// The unknown child name.
        child: String,
        /// Nearest existing name.
        suggestion: Option<String>,
    },
    /// A coupling names a port that does not exist.
    #[error(
        "{model}: coupling `{coupling}`: \"{owner}\" has no {direction} port \"{port}\"{}",
        hint(suggestion)
    )]
    UnknownPort {
        /// Path of the coupled model holding the coupling.
        model: String,
        /// The coupling, as written.
        coupling: String,
        /// Path of the model that should own the port.
        owner: String,
        /// The unknown port.
        port: String,
        /// The direction the coupling needs.
        direction: PortDirection,
        /// Nearest existing port name of that direction.
        suggestion: Option<String>,
    },
    /// A coupling uses a port against its direction (an input as a source, say).
    #[error("{model}: coupling `{coupling}`: port \"{owner}.{port}\" is an {actual} port but is used as {needed}")]
    WrongDirection {
        /// Path of the coupled model holding the coupling.
        model: String,
        /// The coupling, as written.
        coupling: String,
        /// Path of the port's owner.
        owner: String,
        /// The port.
        port: String,
        /// What the port is.
        actual: PortDirection,
        /// What the coupling needs it to be, in words.
        needed: &'static str,
    },
    /// The two ends carry different message kinds.
    #[error("{model}: coupling `{coupling}`: message kind mismatch: source carries \"{src_kind}\", destination expects \"{dst_kind}\"")]
    KindMismatch {
        /// Path of the coupled model holding the coupling.
        model: String,
        /// The coupling.
        coupling: String,
        /// Kind of the source port.
        src_kind: String,
        /// Kind of the destination port.
        dst_kind: String,
    },
    /// A child is coupled to itself (not allowed in DEVS: `i ≠ j` in the influencer sets).
    #[error("{model}: coupling `{coupling}`: a child cannot be coupled to itself")]
    SelfCoupling {
        /// Path of the coupled model.
        model: String,
        /// The coupling.
        coupling: String,
    },
    /// The same coupling appears twice.
    #[error("{model}: coupling `{coupling}` is declared twice")]
    DuplicateCoupling {
        /// Path of the coupled model.
        model: String,
        /// The coupling.
        coupling: String,
    },
    /// An input that takes one source ([`Arity::One`](crate::devs::Arity)) is fed by several
    /// model outputs: a held value would keep only the last one sent.
    #[error(
        "{port} takes one source, but {} couplings feed it: {}",
        sources.len(),
        couplings(sources, port, true)
    )]
    ManySources {
        /// The input, as `component.port` from the root model.
        port: String,
        /// Its sources, as `component.port`, in model order.
        sources: Vec<String>,
    },
    /// An output that takes one receiver ([`Arity::One`](crate::devs::Arity)) — a flow — is
    /// coupled to several: each would act on the whole flow.
    #[error(
        "{port} carries a flow and takes one receiver, but {} couplings take it: {}",
        receivers.len(),
        couplings(receivers, port, false)
    )]
    FanOut {
        /// The output, as `component.port` from the root model.
        port: String,
        /// Its receivers, as `component.port`.
        receivers: Vec<String>,
    },
    /// Couplings through coupled-model ports form a cycle with no atomic model on it.
    #[error("couplings form a loop with no atomic model on it: {}", ports.join(" -> "))]
    CouplingLoop {
        /// The ports on the loop, as `path.port`.
        ports: Vec<String>,
    },
}

/// `` `a -> port` and `b -> port` `` (or `port -> a` when `into` is false).
fn couplings(ends: &[String], port: &str, into: bool) -> String {
    let each: Vec<String> = ends
        .iter()
        .map(|e| {
            if into {
                format!("`{e} -> {port}`")
            } else {
                format!("`{port} -> {e}`")
            }
        })
        .collect();
    each.join(" and ")
}

/// Why a running simulation stopped with an error.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimulationError {
    /// More than the configured number of steps happened at one instant.
    #[error("zero-time loop at t = {time}: more than {limit} steps at the same instant; models still firing: {}", models.join(", "))]
    ZeroTimeLoop {
        /// The instant that never ends.
        time: Time,
        /// The configured bound.
        limit: u64,
        /// Paths of the models imminent in the last step (at most 16).
        models: Vec<String>,
    },
    /// A time advance took the next event beyond the scheduler horizon.
    #[error("{model}: next event time overflows the scheduler horizon (t = {time})")]
    TimeOverflow {
        /// Path of the model.
        model: String,
        /// Time of the transition.
        time: Time,
    },
    /// A model sent on an output port it does not declare.
    #[error(
        "{model}: sent on output port index {port}, but it declares only {declared} output ports"
    )]
    BadOutputPort {
        /// Path of the model.
        model: String,
        /// The port index.
        port: u32,
        /// Number of declared outputs.
        declared: usize,
    },
    /// An injection names a root input port that does not exist.
    #[error("the root model has no input port \"{port}\"{}", hint(suggestion))]
    UnknownInput {
        /// The port name.
        port: String,
        /// Nearest existing name.
        suggestion: Option<String>,
    },
    /// An injection is in the past.
    #[error("cannot inject at t = {at}: the simulation is already at t = {now}")]
    InjectInPast {
        /// The requested time.
        at: Time,
        /// The current time.
        now: Time,
    },
    /// An injection at `Time::INFINITY` would never be delivered.
    #[error("cannot inject at t = inf: the message would never be delivered")]
    InjectAtInfinity,
    /// A model panicked during a transition; the simulation cannot continue.
    #[error("{model}: model panicked in {phase} at t = {time}: {message}")]
    ModelPanicked {
        /// Path of the model.
        model: String,
        /// `lambda`, `delta_int`, `delta_ext`, `delta_con`, `ta` or `settle`.
        phase: &'static str,
        /// Time of the step.
        time: Time,
        /// The panic payload, if it was a string.
        message: String,
    },
    /// A model's transition returned an error ([`ModelError`](crate::devs::ModelError)): an
    /// integration that could not proceed, say. The simulation cannot continue.
    #[error("{model} failed at t = {time} (in {phase}): {error}")]
    ModelFailed {
        /// Path of the model.
        model: String,
        /// `delta_int`, `delta_ext`, `delta_con` or `settle`.
        phase: &'static str,
        /// Time of the step.
        time: Time,
        /// The model's error (quoted in the message, so not also a `source()`).
        error: Fault,
    },
    /// A previous error left the simulation in an inconsistent state.
    #[error("the simulation stopped after an earlier error and cannot continue")]
    Poisoned,
}

/// A model's error, shared so that [`SimulationError`] stays `Clone`. Two faults are equal when
/// their messages are.
#[derive(Clone)]
pub struct Fault(std::sync::Arc<dyn std::error::Error + Send + Sync + 'static>);

impl Fault {
    /// The model's error.
    pub fn get(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        &*self.0
    }
    /// The model's error as `T`, if it is one.
    pub fn downcast_ref<T: std::error::Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl From<crate::devs::ModelError> for Fault {
    fn from(e: crate::devs::ModelError) -> Self {
        Fault(std::sync::Arc::from(e))
    }
}

impl PartialEq for Fault {
    fn eq(&self, other: &Self) -> bool {
        std::sync::Arc::ptr_eq(&self.0, &other.0) || self.0.to_string() == other.0.to_string()
    }
}

impl std::fmt::Debug for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Debug::fmt(&*self.0, f)
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(&*self.0, f)
    }
}

impl std::error::Error for Fault {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// Nearest candidate by Jaro–Winkler similarity, if it is close enough to be a plausible typo.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    let mut best: Option<(f64, &str)> = None;
    for c in candidates {
        let s = strsim::jaro_winkler(name, c);
        if s > best.map_or(0.0, |b| b.0) {
            best = Some((s, c));
        }
    }
    best.filter(|(s, _)| *s >= 0.7).map(|(_, c)| c.to_string())
}
