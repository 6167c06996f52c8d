//! Powertrain topologies in RON: components with a block type and parameters, couplings
//! between `component.port` names, root ports, and nested sub-topologies (inline or in other
//! files). See `docs/MODELS.md` for the format with a complete example.
//!
//! Loading parses the file with the block types of a [`Registry`] (syntax errors carry
//! `file:line:column`; unknown block types and fields a did-you-mean), validates every
//! component's parameters (errors name the component and the field), builds the DEVS model tree
//! (the kernel reports unknown ports, wrong directions and kind mismatches with the model path
//! and a did-you-mean), and checks that each block's required inputs are connected.
//!
//! A topology can also be written in code ([`TopologyFile::new`], [`TopologyFile::block`],
//! [`TopologyFile::couple`]) and built with [`build`]; see the crate documentation.

mod build;
mod error;
pub mod events;
pub mod overrides;
mod parse;
mod registry;
mod wiring;
pub mod write;

use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use error::TopologyError;
pub use events::{DistanceScript, EventScript, EventTrigger, ScriptedEvent};
pub use overrides::{apply_all, apply_overrides, Origin, Override, OverrideError};
pub use registry::{BlockSpec, Registry, RegistryError};

use crate::cycle::DriveCycle;
use crate::devs::{ModelId, Simulation};
use crate::powertrain::{BlockKind, BlockType, BlockVtable, Msg, Vehicle};

/// A topology file.
#[derive(Debug, Clone)]
pub struct TopologyFile {
    /// Name of the model (the root of every model path).
    pub name: String,
    /// Free text.
    pub description: String,
    /// The vehicle's model year, if the file says (`model_year: Some(2016)`): the EPA label's
    /// adjustment coefficients depend on it (`evdevs label`).
    pub model_year: Option<u32>,
    /// Root input ports (for event scripts and nesting), `(name: "pedal", kind: "fraction")`.
    pub inputs: Vec<PortSpec>,
    /// Root output ports.
    pub outputs: Vec<PortSpec>,
    /// Components in order: `("battery", Battery((…)))`.
    pub components: Vec<(String, ComponentSpec)>,
    /// Couplings `("from.port", "to.port")`; a name without a dot is a root port.
    pub couplings: Vec<(String, String)>,
    /// The distance-event block an event script adds (not part of the file format).
    pub(crate) pending_script: Option<events::DistanceScript>,
    /// The ways in for scripted events (not part of the file format).
    pub(crate) event_routes: Vec<events::EventRoute>,
}

impl TopologyFile {
    /// An empty topology named `name`.
    pub fn new(name: impl Into<String>) -> TopologyFile {
        TopologyFile {
            name: name.into(),
            description: String::new(),
            model_year: None,
            inputs: Vec::new(),
            outputs: Vec::new(),
            components: Vec::new(),
            couplings: Vec::new(),
            pending_script: None,
            event_routes: Vec::new(),
        }
    }
    /// Adds component `name`, a block of type `B` with `params`.
    pub fn block<B: BlockType>(mut self, name: impl Into<String>, params: B::Params) -> Self {
        self.components.push((
            name.into(),
            ComponentSpec::Block(BlockSpec::new::<B>(params)),
        ));
        self
    }
    /// Adds component `name`, a nested topology.
    pub fn sub(mut self, name: impl Into<String>, sub: SubSpec) -> Self {
        self.components.push((name.into(), ComponentSpec::Sub(sub)));
        self
    }
    /// Adds the coupling `from → to` (`"component.port"`, or a root port name).
    pub fn couple(mut self, from: impl Into<String>, to: impl Into<String>) -> Self {
        self.couplings.push((from.into(), to.into()));
        self
    }
    /// The component named `name`, if any.
    pub fn component(&self, name: &str) -> Option<&ComponentSpec> {
        self.components
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s)
    }
    /// The component named `name`, mutable.
    pub fn component_mut(&mut self, name: &str) -> Option<&mut ComponentSpec> {
        self.components
            .iter_mut()
            .find(|(n, _)| n == name)
            .map(|(_, s)| s)
    }
}

/// A root port.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortSpec {
    /// Port name.
    pub name: String,
    /// Message kind (`power_w`, `speed_mps`, …; `any` matches all).
    #[serde(default = "any_kind")]
    pub kind: String,
}

fn any_kind() -> String {
    crate::devs::ANY_KIND.to_string()
}

/// A component: a block of a registered type with its parameters, or a nested topology.
#[derive(Debug, Clone)]
pub enum ComponentSpec {
    /// A block: `Battery((…))`.
    Block(BlockSpec),
    /// A nested topology: `Sub(File("other.ron"))`, `Sub(File(path: "other.ron", set: {…}))`
    /// or `Sub(Inline((name: …, …)))`.
    Sub(SubSpec),
}

impl ComponentSpec {
    /// The block type name as written in RON (`Sub` for a nested topology).
    pub fn type_name(&self) -> &'static str {
        match self {
            ComponentSpec::Block(b) => b.type_name(),
            ComponentSpec::Sub(_) => registry::SUB,
        }
    }
    /// The block's parameters, if this is a block of type `B`.
    pub fn params<B: BlockType>(&self) -> Option<&B::Params> {
        match self {
            ComponentSpec::Block(b) => b.params::<B>(),
            ComponentSpec::Sub(_) => None,
        }
    }
    /// The block's parameters, mutable, if this is a block of type `B`.
    pub fn params_mut<B: BlockType>(&mut self) -> Option<&mut B::Params> {
        match self {
            ComponentSpec::Block(b) => b.params_mut::<B>(),
            ComponentSpec::Sub(_) => None,
        }
    }
}

/// Where a nested topology comes from.
#[derive(Debug, Clone)]
pub enum SubSpec {
    /// A file, relative to the including file, with parameter overrides applied to it when it
    /// is read (`set: {"engine.max_power_w": "80000.0"}`, see [`overrides`]).
    File {
        /// The file, relative to the including file.
        path: String,
        /// The overrides, in order.
        set: Vec<Override>,
    },
    /// Written in place.
    Inline(Box<TopologyFile>),
}

/// One block of a built model, for recorders and the energy ledger.
#[derive(Clone)]
pub struct BuiltBlock {
    /// The block's model in the simulation.
    pub id: ModelId,
    /// Its path (`bev_bolt.battery`).
    pub path: String,
    /// Component name (last element of the path).
    pub name: String,
    /// What block it is.
    pub kind: BlockKind,
    /// Type-erased ledger and probe.
    pub vtable: BlockVtable,
}

/// A loaded, validated, runnable model.
pub struct Model {
    /// The simulation.
    pub sim: Simulation<Msg>,
    /// Every block, in model order.
    pub blocks: Vec<BuiltBlock>,
    /// The top-level file.
    pub path: PathBuf,
    /// Every topology file read to build the model: the top-level file first, then each
    /// sub-topology file in the order it was first read (each path once).
    pub files: Vec<PathBuf>,
    /// The topology's name.
    pub name: String,
    /// The drive cycle given to the Driver, if any.
    pub cycle: Option<DriveCycle>,
    /// The event script the model was built for ([`LoadOptions::events`]): its timed events are
    /// injected by [`run::run`](crate::run::run), its distance events live in the model.
    pub events: Option<EventScript>,
    /// Fuel volumetric energy density used for litres \[J/L\]: the topology's fuel (its first
    /// fuel tank), or FASTSim's gasoline equivalent.
    pub fuel_energy_density_j_per_l: f64,
    /// The vehicle facts of the top-level topology (its blocks and sub-topologies, as each
    /// block describes itself): pack capacities, the fuel, the wheels' road load….
    pub vehicle: Vehicle,
}

/// What a topology needs from outside the file.
#[derive(Clone, Default)]
pub struct LoadOptions {
    /// The drive cycle for Driver blocks (and Road `FromCycle`).
    pub cycle: Option<DriveCycle>,
    /// An event script: its targets get root input ports.
    pub events: Option<EventScript>,
    /// The block types the topology may name (default: the built-in ones).
    pub registry: Registry,
    /// Accept time-step parameters below [`MIN_TIME_STEP_S`] (default `false`: the load fails
    /// with [`TopologyError::TooSlow`]); the CLI's `--allow-slow`.
    pub allow_slow: bool,
}

/// Deepest nesting of sub-topologies (files or inline) a topology may have: deeper chains are
/// refused with [`TopologyError::IncludeTooDeep`], printing the chain.
pub const MAX_INCLUDE_DEPTH: usize = 64;

/// Smallest `h_max_s` / `sample_period_s` \[s\] a block may have without
/// [`LoadOptions::allow_slow`]: 3.6e-5 s is 10⁸ steps per simulated hour.
pub const MIN_TIME_STEP_S: f64 = 3.6e-5;

/// Parse a topology file with the built-in block types (its sub-topology files are read when
/// it is built).
pub fn parse_file(path: &Path) -> Result<TopologyFile, TopologyError> {
    parse_file_with(path, &Registry::builtin())
}

/// Parse a topology file with the block types of `registry`.
pub fn parse_file_with(path: &Path, registry: &Registry) -> Result<TopologyFile, TopologyError> {
    let text = read_text(path)?;
    parse_str_with(&text, path, registry)
}

/// The text of `path`; invalid UTF-8 is a [`TopologyError::Syntax`] at the line and column of
/// the first invalid byte, naming its byte offset.
pub(crate) fn read_text(path: &Path) -> Result<String, TopologyError> {
    let bytes = crate::text::read_input(path).map_err(|error| TopologyError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    match crate::text::utf8(&bytes) {
        Ok(_) => Ok(String::from_utf8(bytes).unwrap_or_default()),
        Err((offset, line, col)) => Err(TopologyError::Syntax {
            path: path.to_path_buf(),
            line,
            col,
            message: format!("invalid UTF-8 (byte offset {offset})"),
        }),
    }
}

/// Parse topology text with the built-in block types; `path` is used in error messages.
pub fn parse_str(text: &str, path: &Path) -> Result<TopologyFile, TopologyError> {
    parse_str_with(text, path, &Registry::builtin())
}

/// Parse topology text with the block types of `registry`; `path` is used in error messages.
pub fn parse_str_with(
    text: &str,
    path: &Path,
    registry: &Registry,
) -> Result<TopologyFile, TopologyError> {
    parse::parse(text, path, registry)
}

/// Load, validate and build a topology file.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Model, TopologyError> {
    let file = parse_file_with(path, &opts.registry)?;
    build(file, path, opts)
}

/// Build a parsed topology. `path` is the file it came from (for errors and relative includes).
pub fn build(file: TopologyFile, path: &Path, opts: &LoadOptions) -> Result<Model, TopologyError> {
    build::build(file, path, opts)
}

/// Build a parsed topology with `overrides` (`(path, RON value)` pairs, see [`overrides`])
/// applied to a copy of it: what `evdevs run --set` and every point of a sweep do. The file is
/// parsed once and built as often as there are override sets. An override that cannot be
/// applied is a [`TopologyError::Override`] naming `path` and the key.
pub fn build_with_overrides<K: AsRef<str>, V: AsRef<str>>(
    file: &TopologyFile,
    path: &Path,
    opts: &LoadOptions,
    overrides: &[(K, V)],
) -> Result<Model, TopologyError> {
    let mut file = file.clone();
    apply_overrides(&mut file, overrides).map_err(|error| TopologyError::Override {
        path: path.to_path_buf(),
        line_col: None,
        error: Box::new(error),
    })?;
    build(file, path, opts)
}
