//! The Parallel-DEVS kernel: atomic and coupled models, ports, exact time, and a flattened
//! simulation with a priority-queue scheduler.
//!
//! ```
//! use evdevs::devs::*;
//!
//! /// Emits one message 1.5 s after it receives one (a delay line).
//! struct Delay { pending: Option<u32> }
//! const IN: InPort = InPort(0);
//! const OUT: OutPort = OutPort(0);
//! static INS: [PortDecl; 1] = [PortDecl::any("in")];
//! static OUTS: [PortDecl; 1] = [PortDecl::any("out")];
//!
//! impl Atomic for Delay {
//!     type Msg = u32;
//!     fn input_ports(&self) -> &[PortDecl] { &INS }
//!     fn output_ports(&self) -> &[PortDecl] { &OUTS }
//!     fn ta(&self) -> Duration {
//!         if self.pending.is_some() { Duration::from_millis(1500) } else { Duration::INFINITY }
//!     }
//!     fn delta_int(&mut self) -> Result<(), ModelError> { self.pending = None; Ok(()) }
//!     fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, u32>) -> Result<(), ModelError> {
//!         self.pending = bag.last_on(IN).copied();
//!         Ok(())
//!     }
//!     fn lambda(&self, out: &mut Outbox<'_, u32>) { out.send(OUT, self.pending.unwrap_or(0)); }
//! }
//!
//! let mut top = Coupled::new("top");
//! top.add_input("in").add_output("out");
//! top.add_atomic("a", Delay { pending: None });
//! top.add_atomic("b", Delay { pending: None });
//! top.connect("in", "a.in").connect("a.out", "b.in").connect("b.out", "out");
//!
//! let mut sim = Simulation::new(top)?;
//! sim.record_outputs(true);
//! sim.inject_named(Time::ZERO, "in", 7)?;
//! sim.run()?;
//! let out = sim.take_outputs();
//! assert_eq!(out.len(), 1);
//! assert_eq!(out[0].time, Time::from_secs(3.0)?);
//! assert_eq!(out[0].value, 7);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod arity;
mod atomic;
mod combinational;
mod coupled;
mod error;
mod flatten;
mod observer;
mod port;
mod scheduler;
mod simulation;
mod time;

pub use atomic::{AsAny, Atomic, Bag, Delivery, Message, ModelError, Outbox};
pub use coupled::{ChildId, ChildRef, Component, Coupled, Coupling, Endpoint};
pub use error::{did_you_mean, BuildError, Fault, PortDirection, SimulationError};
pub use observer::{ModelId, Observer, ObserverId, Receiver, Sender, Transition};
pub use port::{Arity, InPort, OutPort, PortDecl, ANY_KIND};
pub use scheduler::Scheduler;
pub use simulation::{
    RootInput, RootOutputEvent, Simulation, Stats, DEFAULT_MAX_STEPS_PER_INSTANT, TRACE_TARGET,
};
pub use time::{Duration, Time, TimeError, TICKS_PER_SECOND};
