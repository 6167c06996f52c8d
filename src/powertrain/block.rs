//! The block contract: what every powertrain block is, beyond a DEVS [`Atomic`] model on
//! [`Msg`].
//!
//! * **Ports**, declared once with [`block_ports!`](crate::block_ports): one list gives the
//!   port-index constants, the [`PortDecl`]s the kernel checks couplings against, and the
//!   [`Need`] of each input (which must be coupled), as the block's [`Ports`].
//! * **Energy and observation** ([`Block`]): the block books its energy flows into the
//!   [`Ledger`], and its [`probe`](Block::probe) writes its series columns and the standard
//!   [`Quantity`]s (speed, position, SOC, …) the run loop reads. Nobody reads a block through
//!   its name, its kind or its column names.
//! * **Construction from RON** ([`BlockType`]): a parameter type (serde), a name for RON, the
//!   facts the block offers the other blocks of its topology ([`Vehicle`]) and a `build`
//!   function. The topology loader's registry holds the built-in blocks and a user's own alike.
//!
//! ```
//! use evdevs::block_ports;
//! use evdevs::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
//! use evdevs::powertrain::block::{Block, Need, Probe, Quantity};
//! use evdevs::powertrain::signal::POWER_W;
//! use evdevs::powertrain::{Ledger, Msg};
//!
//! /// A constant aux load \[W\] drawn whenever `on` is true (a cabin heater, say).
//! struct Heater { on_w: f64, on: bool }
//!
//! block_ports!(Heater {
//!     inputs: [
//!         /// Switch: 1 on, 0 off.
//!         SWITCH: "switch", POWER_W, Need::Required;
//!     ]
//!     outputs: [
//!         /// The load \[W\].
//!         LOAD_W: "load_w", POWER_W;
//!     ]
//! });
//!
//! impl Atomic for Heater {
//!     type Msg = Msg;
//!     fn input_ports(&self) -> &[PortDecl] { Self::PORTS.inputs }
//!     fn output_ports(&self) -> &[PortDecl] { Self::PORTS.outputs }
//!     fn ta(&self) -> Duration { Duration::INFINITY }
//!     fn delta_int(&mut self) -> Result<(), ModelError> { Ok(()) }
//!     fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
//!         if let Some(v) = bag.last_on(Self::SWITCH).and_then(Msg::value) {
//!             self.on = v > 0.5;
//!         }
//!         Ok(())
//!     }
//!     fn lambda(&self, out: &mut Outbox<'_, Msg>) {
//!         out.send(Self::LOAD_W, Msg::Value(if self.on { self.on_w } else { 0.0 }));
//!     }
//! }
//!
//! impl Block for Heater {
//!     fn input_needs(&self) -> &[Need] { Self::PORTS.needs }
//!     fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}
//!     fn probe(&self, _t: Time, out: &mut Probe<'_>) {
//!         out.column("on", if self.on { 1.0 } else { 0.0 });
//!     }
//! }
//!
//! assert_eq!(Heater::SWITCH.index(), 0);
//! assert_eq!(Heater::PORTS.outputs[0].name, "load_w");
//! assert_eq!(Heater::PORTS.needs, &[Need::Required]);
//! ```

use std::any::{Any, TypeId};
use std::fmt::Debug;

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::cycle::DriveCycle;
use crate::devs::{Atomic, PortDecl, Time};

use super::ledger::Ledger;
use super::signal::Msg;
use super::vehicle::Vehicle;

/// Whether an input port must be coupled for the block to make sense; checked when a topology
/// is built (an unconnected required input is an error naming the component and the port).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Need {
    /// May be left unconnected (it then holds its default).
    Optional,
    /// Must be coupled.
    Required,
    /// At least one of the inputs labelled with this group name must be coupled (the Wheels
    /// need a motor or an engine).
    OneOf(&'static str),
}

/// A block's ports, as [`block_ports!`](crate::block_ports) declares them: `needs[i]` is the
/// need of `inputs[i]`.
#[derive(Clone, Copy, Debug)]
pub struct Ports {
    /// Input declarations, in index order.
    pub inputs: &'static [PortDecl],
    /// The need of each input, in index order.
    pub needs: &'static [Need],
    /// Output declarations, in index order.
    pub outputs: &'static [PortDecl],
}

/// Index of `name` in `names`, at compile time (used by [`block_ports!`](crate::block_ports)).
/// Panics — a compile error in a `const` — when `name` is missing, which the macro rules out.
#[doc(hidden)]
pub const fn port_index(names: &[&str], name: &str) -> u32 {
    let mut i = 0;
    while i < names.len() {
        let (a, b) = (names[i].as_bytes(), name.as_bytes());
        if a.len() == b.len() {
            let mut j = 0;
            while j < a.len() && a[j] == b[j] {
                j += 1;
            }
            if j == a.len() {
                return i as u32;
            }
        }
        i += 1;
    }
    panic!("port name not in the list")
}

/// Declares a block's ports once: an index constant per port (`Self::DEMAND_W`, an
/// [`InPort`](crate::devs::InPort) or [`OutPort`](crate::devs::OutPort)), and `Self::PORTS`
/// ([`Ports`]) with the declarations and the [`Need`] of each input (default
/// [`Need::Optional`]). Doc comments on the entries document the constants.
///
/// After the need, an input may give its [`Arity`](crate::devs::Arity): by default
/// `Arity::One` (a held value has one source: two couplings into it are a load error), or
/// `Arity::Sum` (any number of sources, told apart by their lane, which the block sums). An
/// output may give `Arity::One` after its kind: a flow (a power request, a delivered power)
/// that must reach exactly one receiver; by default `Arity::Any` (a signal: speed, SOC,
/// limits), which fans out freely.
///
/// ```text
/// block_ports!(Motor {
///     inputs: [
///         /// Requested shaft power [W].
///         REQUEST_W: "request_w", POWER_W, Need::Required;
///         SPEED_IN: "speed_mps", SPEED_MPS;
///     ]
///     outputs: [
///         SHAFT_W: "shaft_w", POWER_W;
///     ]
/// });
/// ```
#[macro_export]
macro_rules! block_ports {
    ($ty:ty {
        inputs: [$($(#[$im:meta])* $ic:ident: $iname:literal, $ikind:expr $(, $need:expr $(, $iarity:expr)?)?;)*]
        outputs: [$($(#[$om:meta])* $oc:ident: $oname:literal, $okind:expr $(, $oarity:expr)?;)*]
    }) => {
        impl $ty {
            const __INPUT_NAMES: &'static [&'static str] = &[$($iname),*];
            const __OUTPUT_NAMES: &'static [&'static str] = &[$($oname),*];
            $(
                $(#[$im])*
                pub const $ic: $crate::devs::InPort = $crate::devs::InPort(
                    $crate::powertrain::block::port_index(Self::__INPUT_NAMES, $iname),
                );
            )*
            $(
                $(#[$om])*
                pub const $oc: $crate::devs::OutPort = $crate::devs::OutPort(
                    $crate::powertrain::block::port_index(Self::__OUTPUT_NAMES, $oname),
                );
            )*
            /// The block's ports: declarations and input needs, in index order.
            pub const PORTS: $crate::powertrain::block::Ports = $crate::powertrain::block::Ports {
                inputs: &[$($crate::devs::PortDecl::with_arity(
                    $iname,
                    $ikind,
                    $crate::block_ports!(@in_arity $($($iarity)?)?),
                )),*],
                needs: &[$($crate::block_ports!(@need $($need)?)),*],
                outputs: &[$($crate::devs::PortDecl::with_arity(
                    $oname,
                    $okind,
                    $crate::block_ports!(@out_arity $($oarity)?),
                )),*],
            };
        }
    };
    (@need) => {
        $crate::powertrain::block::Need::Optional
    };
    (@need $need:expr) => {
        $need
    };
    (@in_arity) => {
        $crate::devs::Arity::One
    };
    (@in_arity $a:expr) => {
        $a
    };
    (@out_arity) => {
        $crate::devs::Arity::Any
    };
    (@out_arity $a:expr) => {
        $a
    };
}

/// A quantity the run loop reads from whichever blocks report it in their
/// [`probe`](Block::probe): the standard columns of every series and the summary. Values of
/// several blocks combine as [`Quantity::combine`] says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Quantity {
    /// The drive cycle's target speed \[m/s\] (series column `target_mps`).
    TargetSpeed,
    /// Vehicle speed \[m/s\] (`speed_mps`).
    Speed,
    /// Distance travelled \[m\] (`position_m`; the summary's `distance_km`).
    Position,
    /// Battery state of charge [-] (`soc`; the summary's `soc_initial`, `soc_final`); several
    /// packs: weighted by their capacities.
    Soc,
    /// Battery terminal power \[W\], positive discharging (`battery_power_w`); several packs:
    /// the sum.
    BatteryPower,
    /// Traction motor shaft power \[W\] (`motor_power_w`).
    MotorPower,
    /// Engine shaft power \[W\] (`engine_power_w`).
    EnginePower,
    /// Fuel used so far \[kg\] (`fuel_l`, converted; the summary's `fuel_kg`).
    FuelUsed,
    /// Largest trace miss so far \[m/s\] (the summary's `max_trace_miss_mps`).
    TraceMiss,
    /// 1 while an energy store is at its floor (a pack blocked from discharging at its
    /// `soc_min`), else 0; several blocks: the largest. Not a series column: the run's
    /// depletion warnings read it.
    AtFloor,
    /// 1 once a fuel store is empty, else 0; several blocks: the largest. Not a series
    /// column: the run's fuel-exhaustion warning reads it.
    FuelEmpty,
}

/// How the values of several blocks reporting one [`Quantity`] combine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Combine {
    /// The last block's value (in model order).
    Last,
    /// The sum over blocks (flows: machine powers, fuel).
    Sum,
    /// The largest value, and at least 0.
    Max,
    /// The sum over blocks, starting from the first value (one block's value as it is).
    Total,
    /// The average weighted by what each block gives with its value
    /// ([`Probe::weighted`]: packs' SOC by their capacities); one block's value as it is.
    Weighted,
}

impl Quantity {
    /// Every quantity, in the order of the standard series columns (then those that are no
    /// column).
    pub const ALL: [Quantity; 11] = [
        Quantity::TargetSpeed,
        Quantity::Speed,
        Quantity::Position,
        Quantity::Soc,
        Quantity::BatteryPower,
        Quantity::MotorPower,
        Quantity::EnginePower,
        Quantity::FuelUsed,
        Quantity::TraceMiss,
        Quantity::AtFloor,
        Quantity::FuelEmpty,
    ];

    /// How values of several blocks combine.
    pub fn combine(self) -> Combine {
        match self {
            Quantity::MotorPower | Quantity::EnginePower | Quantity::FuelUsed => Combine::Sum,
            Quantity::TraceMiss | Quantity::AtFloor | Quantity::FuelEmpty => Combine::Max,
            Quantity::BatteryPower => Combine::Total,
            Quantity::Soc => Combine::Weighted,
            _ => Combine::Last,
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The standard quantities reported at one instant, combined over blocks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Quantities {
    value: [f64; Quantity::ALL.len()],
    seen: [bool; Quantity::ALL.len()],
    /// Sum of the weights so far ([`Combine::Weighted`]).
    weight: [f64; Quantity::ALL.len()],
}

impl Quantities {
    /// The combined value of `q`, if any block reported it.
    pub fn get(&self, q: Quantity) -> Option<f64> {
        self.seen[q.index()].then(|| self.value[q.index()])
    }
    /// Whether any block reported `q`.
    pub fn has(&self, q: Quantity) -> bool {
        self.seen[q.index()]
    }
    /// Adds one block's value of `q` (weight 1 where `q` is [`Combine::Weighted`]).
    pub fn record(&mut self, q: Quantity, v: f64) {
        self.record_weighted(q, v, 1.0);
    }
    /// Adds one block's value of `q` with a weight (used by [`Combine::Weighted`] only).
    pub fn record_weighted(&mut self, q: Quantity, v: f64, w: f64) {
        let i = q.index();
        let seen = self.seen[i];
        let acc = &mut self.value[i];
        match q.combine() {
            Combine::Last => *acc = v,
            // The accumulators start at 0.
            Combine::Sum => *acc += v,
            Combine::Max => *acc = acc.max(v),
            Combine::Total if seen => *acc += v,
            Combine::Weighted if seen => {
                let total = self.weight[i] + w;
                if total > 0.0 {
                    *acc = (*acc * self.weight[i] + v * w) / total;
                }
                self.weight[i] = total;
            }
            Combine::Total | Combine::Weighted => {
                *acc = v;
                self.weight[i] = w;
            }
        }
        self.seen[i] = true;
    }
    /// Forgets every value.
    pub fn clear(&mut self) {
        *self = Quantities::default();
    }
}

/// Where a block's [`probe`](Block::probe) writes: its series columns and the standard
/// quantities it knows.
pub struct Probe<'a> {
    columns: &'a mut Vec<(&'static str, f64)>,
    quantities: &'a mut Quantities,
}

impl<'a> Probe<'a> {
    /// A probe writing columns to `columns` and quantities to `quantities`.
    pub fn new(columns: &'a mut Vec<(&'static str, f64)>, quantities: &'a mut Quantities) -> Self {
        Probe {
            columns,
            quantities,
        }
    }
    /// A column of the block's series (`snake_case` with the unit as suffix, e.g. `soc`,
    /// `speed_mps`, `power_w`; the recorder prefixes it with the component name). A block
    /// writes the same columns, in the same order, at every call.
    pub fn column(&mut self, name: &'static str, value: f64) {
        self.columns.push((name, value));
    }
    /// A standard quantity, for the run loop.
    pub fn quantity(&mut self, q: Quantity, value: f64) {
        self.quantities.record(q, value);
    }
    /// A standard quantity with the weight it has among several blocks' values (a pack's SOC
    /// with its capacity \[J\]; see [`Combine::Weighted`]).
    pub fn weighted(&mut self, q: Quantity, value: f64, weight: f64) {
        self.quantities.record_weighted(q, value, weight);
    }
}

/// A powertrain block: an atomic model on [`Msg`] that books its energy flows and reports what
/// it observes.
///
/// `t` arguments are absolute simulation times at or after the block's last transition
/// ([`Simulation::last_time`](crate::devs::Simulation::last_time)); a block extrapolates its
/// state from that transition to `t` without changing itself (piecewise-constant powers: rate ×
/// elapsed time; continuous blocks: integrate a copy of their state).
pub trait Block: Atomic<Msg = Msg> {
    /// The [`Need`] of each input port, in port order (shorter than the inputs: the rest are
    /// optional). Blocks declared with [`block_ports!`](crate::block_ports) return
    /// `Self::PORTS.needs`. No default: a block that forgets it would silently lose its
    /// required-input checks.
    fn input_needs(&self) -> &[Need];
    /// Add this block's energy flows from the start of the run up to `t` to `ledger`.
    fn ledger(&self, t: Time, ledger: &mut Ledger);
    /// Write the block's series columns and standard quantities at `t`.
    fn probe(&self, _t: Time, _out: &mut Probe<'_>) {}
    /// The ranges its inputs accept, beyond their kind, as `(port, min, max)` (e.g. an aux
    /// load ≥ 0 W): scripted events into those ports are checked against them when the
    /// topology is built. Default: none.
    fn input_bounds(&self) -> &[(&'static str, f64, f64)] {
        &[]
    }
    /// Checks how the built model couples this block, beyond kinds and arities: a power flow
    /// that must reach a receiver, a Splitter's outputs reaching the machines it names, a bus
    /// terminal reaching its pack. The error says what is wrong (the loader adds the file and
    /// the component). Default: nothing to check.
    fn check_wiring(&self, _wiring: &Wiring<'_>) -> Result<(), String> {
        Ok(())
    }
}

/// A port of the built model: `(component, port)`.
pub type PortRef = (String, String);

/// Looks up the ports coupled to `(component, port)`.
pub type PortLookup<'a> = &'a dyn Fn(&str, &str) -> Vec<PortRef>;

/// How a built model couples one block, for [`Block::check_wiring`]: the receivers and
/// sources of any block's ports, through any number of coupled-model boundaries. Components
/// are named relative to the coupled model the block is in (`motor_front`, or `edrive.motor`
/// inside a sub-topology of it); one outside it is named by its full path.
pub struct Wiring<'a> {
    /// The block's own component name.
    pub component: &'a str,
    /// `(component, port) → its receivers as (component, port)`.
    pub receivers: PortLookup<'a>,
    /// `(component, port) → its sources as (component, port)` (models only, not injected
    /// events).
    pub sources: PortLookup<'a>,
    /// `component → the receivers of all its outputs` as (component, port).
    pub downstream: &'a dyn Fn(&str) -> Vec<PortRef>,
}

impl Wiring<'_> {
    /// Receivers of this block's output `port`.
    pub fn my_receivers(&self, port: &str) -> Vec<(String, String)> {
        (self.receivers)(self.component, port)
    }
    /// Sources of this block's input `port`.
    pub fn my_sources(&self, port: &str) -> Vec<(String, String)> {
        (self.sources)(self.component, port)
    }
    /// An error unless output `port` — a power flow — reaches a receiver (`what` names the
    /// flow: "the motor's electrical power").
    pub fn require_receiver(&self, port: &str, what: &str) -> Result<(), String> {
        if self.my_receivers(port).is_empty() {
            return Err(format!(
                "output {port} ({what}) is coupled to nothing: the energy would vanish from the \
                 ledger; couple it"
            ));
        }
        Ok(())
    }
}

/// What a block is, for display and type tests: its RON name and its Rust type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlockKind {
    name: &'static str,
    type_id: TypeId,
}

impl BlockKind {
    /// The kind of block type `B`, displayed as `name`.
    pub fn of<B: Block>(name: &'static str) -> BlockKind {
        BlockKind {
            name,
            type_id: TypeId::of::<B>(),
        }
    }
    /// The name it is written with in RON (`Battery`).
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Whether the block is a `B`.
    pub fn is<B: Block>(&self) -> bool {
        self.type_id == TypeId::of::<B>()
    }
}

impl std::fmt::Display for BlockKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

/// Type-erased access to a [`Block`] stored as `dyn Atomic` in a simulation.
#[derive(Clone, Copy)]
pub struct BlockVtable {
    /// Calls [`Block::ledger`].
    pub ledger: fn(&dyn Any, Time, &mut Ledger),
    /// Calls [`Block::probe`].
    pub probe: fn(&dyn Any, Time, &mut Probe<'_>),
    /// Calls [`Block::check_wiring`].
    pub check_wiring: fn(&dyn Any, &Wiring<'_>) -> Result<(), String>,
}

impl BlockVtable {
    /// The vtable of block type `B`.
    pub fn of<B: Block>() -> BlockVtable {
        BlockVtable {
            ledger: |a, t, l| {
                if let Some(b) = a.downcast_ref::<B>() {
                    b.ledger(t, l)
                }
            },
            probe: |a, t, o| {
                if let Some(b) = a.downcast_ref::<B>() {
                    b.probe(t, o)
                }
            },
            check_wiring: |a, w| match a.downcast_ref::<B>() {
                Some(b) => b.check_wiring(w),
                None => Ok(()),
            },
        }
    }
}

/// Why a block could not be built from its parameters.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BlockError {
    /// The block follows a drive cycle and none was given.
    #[error("needs a drive cycle")]
    NeedsCycle,
    /// A parameter is invalid; the message names the field.
    #[error(transparent)]
    Invalid(Box<dyn std::error::Error + Send + Sync + 'static>),
}

impl BlockError {
    /// An invalid-parameter error (its message should name the field).
    pub fn invalid(e: impl std::error::Error + Send + Sync + 'static) -> BlockError {
        BlockError::Invalid(Box::new(e))
    }
}

/// What a block is built with besides its parameters.
#[derive(Clone, Copy)]
pub struct BuildContext<'a> {
    /// The drive cycle of the run, if any.
    pub cycle: Option<&'a DriveCycle>,
    /// What the other components of the block's topology told each other
    /// ([`BlockType::describe`]).
    pub vehicle: &'a Vehicle,
    /// The folder of the topology file the block is written in (files its parameters name are
    /// relative to it); none: the working directory.
    pub dir: Option<&'a std::path::Path>,
}

impl BuildContext<'_> {
    /// `file` relative to the topology's folder (as written if absolute).
    pub fn resolve(&self, file: &str) -> std::path::PathBuf {
        match self.dir {
            Some(d) => d.join(file),
            None => std::path::PathBuf::from(file),
        }
    }
}

/// A block that can be named in a RON topology: `("motor", Motor((max_power_w: …)))`.
///
/// The topology loader, for each coupled model it builds, first [validates](Self::validate)
/// every component of its tree and lets each [describe](Self::describe) itself into a
/// [`Vehicle`] (this file's components in order, then each sub-topology's, depth first; the
/// first offer of each fact wins), then [builds](Self::build) each block with that
/// [`Vehicle`]. Register a type with the topology's `Registry` to name it in RON.
pub trait BlockType: Block + Sized {
    /// Its name in RON (`Battery`), unique in a registry.
    const NAME: &'static str;
    /// Its parameters, deserialised from the RON after the name (`Motor((…))`); serialisable
    /// so that a topology can be written back.
    type Params: Serialize + DeserializeOwned + Clone + Debug + Send + Sync + 'static;
    /// Checks the parameters (the error names the field). Default: nothing to check.
    fn validate(_params: &Self::Params) -> Result<(), BlockError> {
        Ok(())
    }
    /// Offers facts about the vehicle to the other blocks of the topology. Default: none.
    fn describe(_params: &Self::Params, _vehicle: &mut Vehicle) {}
    /// The block's time-step parameters \[s\] by field name (`h_max_s`, `sample_period_s`):
    /// the loader refuses one below 3.6e-5 s (more than 10⁸ steps per simulated hour) unless
    /// told to allow slow runs. Default: none.
    fn time_steps(_params: &Self::Params) -> Vec<(&'static str, f64)> {
        Vec::new()
    }
    /// Builds the block at t = 0.
    fn build(params: &Self::Params, ctx: &BuildContext<'_>) -> Result<Self, BlockError>;
}
