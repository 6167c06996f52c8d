//! What the components of one topology tell each other when it is built: the facts a block's
//! parameters offer ([`BlockType::describe`](super::block::BlockType::describe)) and other
//! blocks read ([`BuildContext::vehicle`](super::block::BuildContext::vehicle)). The Driver
//! plans with the Wheels' road load; the Controller plans its limits with the motor, inverter,
//! generator and engine maps and the fuel's heating value.
//!
//! Each single fact is the first one offered, in the loader's search order (the topology's own
//! components in order, then each sub-topology's, depth first): [`Vehicle::offer`]. Facts
//! that several components offer — every machine, every pack — are lists of [`Named`] facts,
//! named by the loader after the component that offered them ([`Vehicle::offer_named`]).

use super::physics::battery::BatteryModel;
use super::physics::grade::GradeProfile;
use super::physics::machine::{CombustionEngine, Converter, ElectricMachine};
use super::physics::road_load::RoadLoad;

/// The driven wheels, as the Wheels block describes them.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelFacts {
    /// The road-load parameters (mass, drag, rolling resistance, traction).
    pub road_load: RoadLoad,
    /// Driveline (transmission) efficiency [-] in (0, 1].
    pub driveline_eff: f64,
    /// Speed \[m/s\] below which the tractive force is `P/v_min`.
    pub v_min_mps: f64,
}

/// The fuel, as the fuel tank describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fuel {
    /// Lower heating value \[J/kg\].
    pub lhv_j_per_kg: f64,
    /// Volumetric energy density \[J/L\] (litres are counted by energy).
    pub energy_density_j_per_l: f64,
    /// Fuel energy in the tank at the start \[J\]; `None` for an unlimited tank.
    pub capacity_j: Option<f64>,
}

/// A fact offered by one of several components: the component's path relative to the
/// topology being built (`motor_front`, or `axle.motor` inside a sub-topology) and the fact.
#[derive(Clone, Debug, PartialEq)]
pub struct Named<T> {
    /// The offering component, relative to the topology (empty until the loader names it).
    pub component: String,
    /// The fact.
    pub fact: T,
}

/// A battery pack, as the Battery block describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackFacts {
    /// Energy capacity \[J\] (the SOC's full scale).
    pub capacity_j: f64,
    /// Lowest usable SOC [-].
    pub soc_min: f64,
    /// Highest usable SOC [-].
    pub soc_max: f64,
}

/// The first battery pack in full, as the Battery block describes it: the Controller's
/// equivalent-consumption strategies and the DP optimum evaluate its chemical power and SOC
/// rate with the block's own model.
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryFacts {
    /// The cell/pack model.
    pub model: BatteryModel,
    /// SOC at the start [-].
    pub initial_soc: f64,
    /// Aux load on the terminal until an `aux_w` input arrives \[W\].
    pub aux_w: f64,
}

/// How a Splitter divides the traction request between two machines, as it describes itself.
#[derive(Clone, Debug, PartialEq)]
pub struct AxleSplit {
    /// The front machine's component (a key of [`Vehicle::machines`]).
    pub front: String,
    /// The rear machine's component.
    pub rear: String,
    /// Front share of a regenerating (braking) request [-], in [0, 1].
    pub regen_front_share: f64,
    /// Front share of a motoring request [-], in [0, 1], when it is fixed (`Fixed` rule; the
    /// Driver plans with the per-axle traction limit for it); `None` when it varies with the
    /// operating point (`Optimal`).
    pub front_share: Option<f64>,
}

/// The vehicle facts of one topology; every single field is the first offer, or `None`.
#[derive(Clone, Debug, Default, PartialEq)]
#[non_exhaustive]
pub struct Vehicle {
    /// The driven wheels.
    pub wheels: Option<WheelFacts>,
    /// The traction motor (or motor-generator).
    pub motor: Option<ElectricMachine>,
    /// The inverter between the DC bus and the motor.
    pub inverter: Option<Converter>,
    /// The generator of a series hybrid.
    pub generator: Option<Converter>,
    /// The engine (its fuel heating value is the tank's, see [`Vehicle::fuel`]).
    pub engine: Option<CombustionEngine>,
    /// The fuel.
    pub fuel: Option<Fuel>,
    /// Every electric machine, by component (the first is also [`Vehicle::motor`]).
    pub machines: Vec<Named<ElectricMachine>>,
    /// Every battery pack, by component.
    pub packs: Vec<Named<PackFacts>>,
    /// The division of the traction request between two machines (a Splitter).
    pub split: Option<AxleSplit>,
    /// The first battery pack's model.
    pub battery: Option<BatteryFacts>,
    /// The Controller's `regen_min_speed_mps` \[m/s\]: the speed at or below which the
    /// motor does not generate.
    pub regen_min_speed_mps: Option<f64>,
    /// The (first) Road's grade profile (none: no Road, grade 0).
    pub road: Option<GradeProfile>,
    /// The first DC network block (`DcBus`, `DcDc`) of the topology, if any: the DP optimum
    /// plans a single pack wired to the inverter and refuses others.
    pub dc_network: Option<&'static str>,
    /// How many `machines` and `packs` [`Vehicle::name_offers`] has named.
    named: (usize, usize),
}

impl Vehicle {
    /// Sets `slot` to `fact` unless an earlier component offered it already.
    pub fn offer<T>(slot: &mut Option<T>, fact: impl FnOnce() -> T) {
        if slot.is_none() {
            *slot = Some(fact());
        }
    }

    /// Appends `fact` to `list`; the loader names it after the offering component.
    pub fn offer_named<T>(list: &mut Vec<Named<T>>, fact: T) {
        list.push(Named {
            component: String::new(),
            fact,
        });
    }

    /// Names the facts offered since the last call after `component` (the loader calls it
    /// after each component's `describe`).
    pub fn name_offers(&mut self, component: &str) {
        for n in &mut self.machines[self.named.0..] {
            n.component = component.to_string();
        }
        for n in &mut self.packs[self.named.1..] {
            n.component = component.to_string();
        }
        self.named = (self.machines.len(), self.packs.len());
    }

    /// The components that offered the facts of `list`, for messages: `a, b`, or `none`.
    pub fn components<T>(list: &[Named<T>]) -> String {
        if list.is_empty() {
            return "none".into();
        }
        let names: Vec<&str> = list.iter().map(|n| n.component.as_str()).collect();
        names.join(", ")
    }

    /// The machine offered by `component`.
    pub fn machine(&self, component: &str) -> Option<&ElectricMachine> {
        find(&self.machines, component)
    }

    /// The pack offered by `component`.
    pub fn pack(&self, component: &str) -> Option<&PackFacts> {
        find(&self.packs, component)
    }

    /// The traction drive the Controller plans with: with a Splitter, the two machines as one
    /// (their ratings summed, the front machine's efficiency over the load fraction — exact
    /// for identical machines split in proportion to their ratings); else the first motor.
    pub fn traction_machine(&self) -> Option<ElectricMachine> {
        if let Some(s) = &self.split {
            if let (Some(f), Some(r)) = (self.machine(&s.front), self.machine(&s.rear)) {
                let mut m = f.clone();
                m.max_power_w = f.max_power_w + r.max_power_w;
                m.torque_limit = None;
                return Some(m);
            }
        }
        self.motor.clone()
    }
}

fn find<'a, T>(list: &'a [Named<T>], component: &str) -> Option<&'a T> {
    list.iter()
        .find(|n| n.component == component)
        .map(|n| &n.fact)
}
