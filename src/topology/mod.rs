//! Powertrain topologies in RON: components with a block type and parameters, couplings
//! between `component.port` names, root ports, and nested sub-topologies (inline or in other
//! files). See `docs/MODELS.md` for the format with a complete example.
//!
//! Loading parses the file (syntax errors carry `file:line:column`; unknown blocks and fields a
//! did-you-mean), validates every component's parameters (errors name the component and the
//! field), builds the DEVS model tree (the kernel reports unknown ports, wrong directions and
//! kind mismatches with the model path and a did-you-mean), and checks that each block's required
//! inputs are connected.

mod error;
pub mod events;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

pub use error::TopologyError;
pub use events::{DistanceScript, EventScript, EventTrigger, ScriptedEvent};

use crate::cycle::DriveCycle;
use crate::devs::{Coupled, Endpoint, ModelId, PortDecl, Simulation};
use crate::powertrain::{
    Battery, BatteryParams, BlockVtable, Controller, ControllerContext, ControllerParams, Driver,
    DriverParams, Engine, EngineParams, FuelTank, FuelTankParams, Generator, GeneratorParams,
    Inverter, InverterParams, Motor, MotorParams, Msg, Road, RoadParams, Wheels, WheelsParams,
};

/// A topology file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TopologyFile {
    /// Name of the model (the root of every model path).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Root input ports (for event scripts and nesting), `(name: "pedal", kind: "fraction")`.
    #[serde(default)]
    pub inputs: Vec<PortSpec>,
    /// Root output ports.
    #[serde(default)]
    pub outputs: Vec<PortSpec>,
    /// Components in order: `("battery", Battery((…)))`.
    pub components: Vec<(String, ComponentSpec)>,
    /// Couplings `("from.port", "to.port")`; a name without a dot is a root port.
    #[serde(default)]
    pub couplings: Vec<(String, String)>,
    /// The distance-event block an event script adds (not part of the file format).
    #[serde(skip)]
    pub(crate) pending_script: Option<events::DistanceScript>,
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

/// A component: one block type with its parameters, or a nested topology.
#[derive(Debug, Clone, Deserialize)]
#[allow(clippy::large_enum_variant)]
pub enum ComponentSpec {
    /// Follows the drive cycle.
    Driver(DriverParams),
    /// Road grade.
    Road(RoadParams),
    /// Energy management.
    Controller(ControllerParams),
    /// Fuel store.
    FuelTank(FuelTankParams),
    /// Internal combustion engine.
    Engine(EngineParams),
    /// Engine-driven generator.
    Generator(GeneratorParams),
    /// DC/AC converter.
    Inverter(InverterParams),
    /// Traction battery.
    Battery(BatteryParams),
    /// Electric machine.
    Motor(MotorParams),
    /// Vehicle longitudinal dynamics.
    Wheels(WheelsParams),
    /// A nested topology: `Sub(File("other.ron"))` or `Sub(Inline((name: …, …)))`.
    Sub(SubSpec),
}

/// Where a nested topology comes from.
#[derive(Debug, Clone, Deserialize)]
pub enum SubSpec {
    /// A file, relative to the including file.
    File(String),
    /// Written in place.
    Inline(Box<TopologyFile>),
}

impl ComponentSpec {
    /// The block type name as written in RON.
    pub fn type_name(&self) -> &'static str {
        match self {
            ComponentSpec::Driver(_) => "Driver",
            ComponentSpec::Road(_) => "Road",
            ComponentSpec::Controller(_) => "Controller",
            ComponentSpec::FuelTank(_) => "FuelTank",
            ComponentSpec::Engine(_) => "Engine",
            ComponentSpec::Generator(_) => "Generator",
            ComponentSpec::Inverter(_) => "Inverter",
            ComponentSpec::Battery(_) => "Battery",
            ComponentSpec::Motor(_) => "Motor",
            ComponentSpec::Wheels(_) => "Wheels",
            ComponentSpec::Sub(_) => "Sub",
        }
    }
    /// Input ports that must be coupled.
    fn required_inputs(&self) -> &'static [&'static str] {
        match self {
            ComponentSpec::Driver(_) => &["speed_mps"],
            ComponentSpec::Controller(_) => &["demand_w"],
            ComponentSpec::Motor(_) => &["request_w"],
            ComponentSpec::Inverter(_) => &["ac_w"],
            ComponentSpec::Generator(_) => &["shaft_w"],
            ComponentSpec::Engine(_) => &["request_w"],
            ComponentSpec::FuelTank(_) => &["fuel_w"],
            ComponentSpec::Road(p)
                if matches!(p.profile, crate::powertrain::GradeProfile::ByDistance(_)) =>
            {
                &["position_m"]
            }
            _ => &[],
        }
    }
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
    /// Block type (`Battery`, …).
    pub kind: &'static str,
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
    /// The topology's name.
    pub name: String,
    /// The drive cycle given to the Driver, if any.
    pub cycle: Option<DriveCycle>,
    /// The event script the model was built for ([`LoadOptions::events`]): its timed events are
    /// injected by [`run::run`](crate::run::run), its distance events live in the model.
    pub events: Option<EventScript>,
    /// Fuel volumetric energy density used for litres \[J/L\].
    pub fuel_energy_density_j_per_l: f64,
}

/// What a topology needs from outside the file.
#[derive(Clone, Default)]
pub struct LoadOptions {
    /// The drive cycle for Driver blocks (and Road `FromCycle`).
    pub cycle: Option<DriveCycle>,
    /// An event script: its targets get root input ports.
    pub events: Option<EventScript>,
}

/// Parse a topology file (with its sub-topology files resolved later, when building).
pub fn parse_file(path: &Path) -> Result<TopologyFile, TopologyError> {
    let text = std::fs::read_to_string(path).map_err(|source| TopologyError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_str(&text, path)
}

/// Parse topology text; `path` is used in error messages.
pub fn parse_str(text: &str, path: &Path) -> Result<TopologyFile, TopologyError> {
    ron::Options::default()
        .from_str::<TopologyFile>(text)
        .map_err(|e| error::syntax(path, e))
}

/// Load, validate and build a topology file.
pub fn load(path: &Path, opts: &LoadOptions) -> Result<Model, TopologyError> {
    let file = parse_file(path)?;
    build(file, path, opts)
}

/// Build a parsed topology. `path` is the file it came from (for errors and relative includes).
pub fn build(
    mut file: TopologyFile,
    path: &Path,
    opts: &LoadOptions,
) -> Result<Model, TopologyError> {
    let name = file.name.clone();
    if let Some(script) = &opts.events {
        script.attach(&mut file, path)?;
    }
    let mut b = Builder {
        opts,
        blocks: Vec::new(),
        chain: vec![path.to_path_buf()],
        fuel_density: None,
        unconnected: None,
    };
    let root = b.coupled(&file, path, &name)?;
    let sim = Simulation::new(root).map_err(|e| TopologyError::Build {
        path: path.to_path_buf(),
        source: Box::new(e),
    })?;
    if let Some(e) = b.unconnected.take() {
        return Err(e);
    }
    let mut blocks = Vec::with_capacity(b.blocks.len());
    for (cpath, kind, vtable) in b.blocks {
        let id = sim
            .find_model(&cpath)
            .ok_or_else(|| TopologyError::Missing {
                path: path.to_path_buf(),
                message: format!("internal: block {cpath} not found after build"),
            })?;
        let name = cpath.rsplit('.').next().unwrap_or_default().to_string();
        blocks.push(BuiltBlock {
            id,
            path: cpath,
            name,
            kind,
            vtable,
        });
    }
    Ok(Model {
        sim,
        blocks,
        path: path.to_path_buf(),
        name,
        cycle: opts.cycle.clone(),
        events: opts.events.clone(),
        fuel_energy_density_j_per_l: b
            .fuel_density
            .unwrap_or(crate::powertrain::fuel_tank::DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L),
    })
}

struct Builder<'a> {
    opts: &'a LoadOptions,
    blocks: Vec<(String, &'static str, BlockVtable)>,
    chain: Vec<PathBuf>,
    fuel_density: Option<f64>,
    unconnected: Option<TopologyError>,
}

fn invalid(path: &Path, component: &str, message: impl std::fmt::Display) -> TopologyError {
    TopologyError::Invalid {
        path: path.to_path_buf(),
        component: component.to_string(),
        message: message.to_string(),
    }
}

/// A component of a topology tree, for the parameters other blocks read.
struct Found {
    /// Model path (`parallel_hybrid.edrive.motor`).
    cpath: String,
    /// The file it is written in (for errors).
    file: PathBuf,
    spec: ComponentSpec,
}

impl Builder<'_> {
    /// Every component of `file`'s tree, in the documented search order: `file`'s own
    /// components in order, then each sub-topology's tree (the same rule, recursively) in
    /// component order. Sub-topology files that cannot be read or parsed, or that would loop,
    /// are skipped here: building them reports the error.
    fn tree(&self, file: &TopologyFile, path: &Path, model_path: &str, out: &mut Vec<Found>) {
        for (name, spec) in &file.components {
            if !matches!(spec, ComponentSpec::Sub(_)) {
                out.push(Found {
                    cpath: format!("{model_path}.{name}"),
                    file: path.to_path_buf(),
                    spec: spec.clone(),
                });
            }
        }
        for (name, spec) in &file.components {
            let ComponentSpec::Sub(sub) = spec else {
                continue;
            };
            let cpath = format!("{model_path}.{name}");
            match sub {
                SubSpec::Inline(f) => self.tree(f, path, &cpath, out),
                SubSpec::File(rel) => {
                    let p = path.parent().unwrap_or(Path::new(".")).join(rel);
                    if self.chain.contains(&p) || self.chain.len() > 64 {
                        continue;
                    }
                    if let Ok(f) = parse_file(&p) {
                        let mut b = Builder {
                            opts: self.opts,
                            blocks: Vec::new(),
                            chain: self.chain.clone(),
                            fuel_density: None,
                            unconnected: None,
                        };
                        b.chain.push(p.clone());
                        b.tree(&f, &p, &cpath, out);
                    }
                }
            }
        }
    }

    fn coupled(
        &mut self,
        file: &TopologyFile,
        path: &Path,
        model_path: &str,
    ) -> Result<Coupled<Msg>, TopologyError> {
        let mut c = Coupled::<Msg>::with_capacity(
            file.name.clone(),
            file.components.len(),
            file.couplings.len(),
        );
        for p in &file.inputs {
            c.add_input_port(PortDecl::owned(p.name.clone(), p.kind.clone()));
        }
        for p in &file.outputs {
            c.add_output_port(PortDecl::owned(p.name.clone(), p.kind.clone()));
        }
        // Parameters other blocks read (Driver feed-forward, Controller context): the first
        // of each type in this topology's tree, in the order of [`Builder::tree`] (this file's
        // components first, then its sub-topologies depth-first in component order).
        let tree = if file
            .components
            .iter()
            .any(|(_, s)| matches!(s, ComponentSpec::Driver(_) | ComponentSpec::Controller(_)))
        {
            let mut t = Vec::new();
            self.tree(file, path, model_path, &mut t);
            t
        } else {
            Vec::new()
        };
        let wheels = tree.iter().find_map(|f| match &f.spec {
            ComponentSpec::Wheels(w) => Some(w),
            _ => None,
        });
        let tank = tree.iter().find_map(|f| match &f.spec {
            ComponentSpec::FuelTank(t) => Some(t),
            _ => None,
        });
        for (name, spec) in &file.components {
            let cpath = format!("{model_path}.{name}");
            let e = |m: &dyn std::fmt::Display| invalid(path, &cpath, m);
            macro_rules! add {
                ($block:expr, $ty:ty) => {{
                    let block: $ty = $block;
                    self.blocks
                        .push((cpath.clone(), spec.type_name(), BlockVtable::of::<$ty>()));
                    c.add_atomic(name.clone(), block);
                }};
            }
            match spec {
                ComponentSpec::Driver(p) => {
                    let cycle = self.opts.cycle.clone().ok_or_else(|| TopologyError::Missing {
                        path: path.to_path_buf(),
                        message: format!("component \"{cpath}\" is a Driver: give a drive cycle (--cycle udds, hwfet or a CSV path)"),
                    })?;
                    let mut d = Driver::new(p.clone(), cycle).map_err(|x| e(&x))?;
                    if let Some(w) = wheels {
                        d.set_vehicle(w.road_load.clone());
                    }
                    add!(d, Driver)
                }
                ComponentSpec::Road(p) => add!(
                    Road::new(p, self.opts.cycle.as_ref()).map_err(|x| e(&x))?,
                    Road
                ),
                ComponentSpec::Controller(p) => {
                    let mut ctl = Controller::new(p.clone()).map_err(|x| e(&x))?;
                    // The context's sources are validated first, so that their own invalid
                    // parameters are reported against them, not against the Controller.
                    for f in &tree {
                        let own = |m: &dyn std::fmt::Display| invalid(&f.file, &f.cpath, m);
                        match &f.spec {
                            ComponentSpec::Motor(m) => m.validate().map_err(|x| own(&x))?,
                            ComponentSpec::Inverter(i) => i.validate().map_err(|x| own(&x))?,
                            ComponentSpec::Generator(g) => g.validate().map_err(|x| own(&x))?,
                            ComponentSpec::Engine(en) => en.validate().map_err(|x| own(&x))?,
                            ComponentSpec::Wheels(w) => w.validate().map_err(|x| own(&x))?,
                            ComponentSpec::FuelTank(t) => t.validate().map_err(|x| own(&x))?,
                            _ => {}
                        }
                    }
                    let mut ctx = ControllerContext {
                        driveline_eff: wheels.map_or(1.0, |w| w.driveline_eff),
                        traction_limit_n: wheels
                            .and_then(|w| w.road_load.traction_force_limit_n())
                            .unwrap_or(f64::INFINITY),
                        wheels_v_min_mps: wheels.map_or(0.0, |w| w.v_min_mps),
                        ..ControllerContext::default()
                    };
                    for s in tree.iter().map(|f| &f.spec) {
                        match s {
                            ComponentSpec::Motor(m) if ctx.motor.is_none() => {
                                ctx.motor = Some(m.machine())
                            }
                            ComponentSpec::Inverter(i) if ctx.inverter_eff.is_none() => {
                                ctx.inverter_eff = Some(i.efficiency)
                            }
                            ComponentSpec::Generator(g) if ctx.generator_eff.is_none() => {
                                ctx.generator_eff = Some(g.efficiency)
                            }
                            ComponentSpec::Engine(en) if ctx.engine.is_none() => {
                                let mut m = en.machine();
                                if let Some(t) = tank {
                                    m.fuel_lhv_j_per_kg = t.fuel_lhv_j_per_kg;
                                }
                                ctx.engine = Some(m);
                            }
                            _ => {}
                        }
                    }
                    ctl.set_context(ctx).map_err(|x| e(&x))?;
                    add!(ctl, Controller)
                }
                ComponentSpec::FuelTank(p) => {
                    self.fuel_density
                        .get_or_insert(p.fuel_energy_density_j_per_l);
                    add!(FuelTank::new(p.clone()).map_err(|x| e(&x))?, FuelTank)
                }
                ComponentSpec::Engine(p) => {
                    add!(Engine::new(p.clone()).map_err(|x| e(&x))?, Engine)
                }
                ComponentSpec::Generator(p) => {
                    add!(Generator::new(p.clone()).map_err(|x| e(&x))?, Generator)
                }
                ComponentSpec::Inverter(p) => {
                    add!(Inverter::new(p.clone()).map_err(|x| e(&x))?, Inverter)
                }
                ComponentSpec::Battery(p) => {
                    add!(Battery::new(p.clone()).map_err(|x| e(&x))?, Battery)
                }
                ComponentSpec::Motor(p) => add!(Motor::new(p.clone()).map_err(|x| e(&x))?, Motor),
                ComponentSpec::Wheels(p) => add!(Wheels::new(p).map_err(|x| e(&x))?, Wheels),
                ComponentSpec::Sub(sub) => {
                    let (sub_file, sub_path) = match sub {
                        SubSpec::Inline(f) => ((**f).clone(), path.to_path_buf()),
                        SubSpec::File(rel) => {
                            let p = path.parent().unwrap_or(Path::new(".")).join(rel);
                            if self.chain.contains(&p) {
                                let mut chain = self.chain.clone();
                                chain.push(p);
                                return Err(TopologyError::IncludeLoop { chain });
                            }
                            (parse_file(&p)?, p)
                        }
                    };
                    if sub_file.name != *name {
                        // The component's name wins: it is what couplings in this file use.
                    }
                    self.chain.push(sub_path.clone());
                    let mut sub_c = self.coupled(&sub_file, &sub_path, &cpath)?;
                    self.chain.pop();
                    sub_c.rename(name.clone());
                    c.add_coupled(sub_c);
                }
            }
        }
        if let Some(script) = &file.pending_script {
            self.blocks.push((
                format!("{model_path}.{}", events::SCRIPT_COMPONENT),
                "EventScript",
                BlockVtable::of::<events::DistanceScript>(),
            ));
            c.add_atomic(events::SCRIPT_COMPONENT, script.clone());
        }
        // Couplings, and required inputs.
        let mut fed: BTreeMap<(&str, &str), ()> = BTreeMap::new();
        for (i, (src, dst)) in file.couplings.iter().enumerate() {
            for (end, what) in [(src, "source"), (dst, "destination")] {
                if end.is_empty()
                    || end.starts_with('.')
                    || end.ends_with('.')
                    || end.matches('.').count() > 1
                {
                    return Err(TopologyError::Coupling {
                        path: path.to_path_buf(),
                        index: i,
                        message: format!(
                            "{what} \"{end}\" must be \"component.port\" or a root port name"
                        ),
                    });
                }
            }
            if let Some((comp, port)) = dst.split_once('.') {
                fed.insert((comp, port), ());
            }
            c.connect(Endpoint::from(src.clone()), Endpoint::from(dst.clone()));
        }
        for (name, spec) in &file.components {
            for &port in spec.required_inputs() {
                if !fed.contains_key(&(name.as_str(), port)) {
                    // Reported after the kernel's own checks, which explain a miswired coupling
                    // (a wrong direction, say) better than "not connected".
                    self.unconnected.get_or_insert(TopologyError::Unconnected {
                        path: path.to_path_buf(),
                        component: format!("{model_path}.{name}"),
                        port: port.to_string(),
                    });
                }
            }
            if let ComponentSpec::Wheels(_) = spec {
                if !fed.contains_key(&(name.as_str(), "motor_w"))
                    && !fed.contains_key(&(name.as_str(), "engine_w"))
                {
                    return Err(TopologyError::Unconnected {
                        path: path.to_path_buf(),
                        component: format!("{model_path}.{name}"),
                        port: "motor_w (or engine_w)".to_string(),
                    });
                }
            }
        }
        Ok(c)
    }
}
