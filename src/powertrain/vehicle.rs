//! What the components of one topology tell each other when it is built: the facts a block's
//! parameters offer ([`BlockType::describe`](super::block::BlockType::describe)) and other
//! blocks read ([`BuildContext::vehicle`](super::block::BuildContext::vehicle)). The Driver
//! plans with the Wheels' road load; the Controller plans its limits with the motor, inverter,
//! generator and engine maps and the fuel's heating value.
//!
//! Each fact is the first one offered, in the loader's search order (the topology's own
//! components in order, then each sub-topology's, depth first): [`Vehicle::offer`].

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
}

/// The vehicle facts of one topology; every field is the first offer, or `None`.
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
}

impl Vehicle {
    /// Sets `slot` to `fact` unless an earlier component offered it already.
    pub fn offer<T>(slot: &mut Option<T>, fact: impl FnOnce() -> T) {
        if slot.is_none() {
            *slot = Some(fact());
        }
    }
}
