//! What the Controller knows about the rest of the powertrain ([`ControllerContext`]), assembled
//! from the [`Vehicle`] facts of its topology, and the limits it derives from it.

use crate::powertrain::param::{efficiency, non_negative};
use crate::powertrain::physics::machine::{CombustionEngine, ElectricMachine};
use crate::powertrain::vehicle::{BatteryFacts, PackFacts, Vehicle};

use super::params::ControllerError;

/// What the controller knows about the rest of the powertrain: assembled from its topology's
/// [`Vehicle`] facts when the block is built ([`ControllerContext::for_vehicle`]), or set with
/// [`Controller::set_context`](super::Controller::set_context). Missing parts are ideal: no motor = lossless and unlimited, no
/// inverter or generator efficiency = 1, no engine = unlimited power.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerContext {
    /// Driveline (transmission) efficiency [-] in (0, 1] (from Wheels); default 1.
    pub driveline_eff: f64,
    /// The traction motor (or motor-generator).
    pub motor: Option<ElectricMachine>,
    /// Inverter efficiency [-] in (0, 1].
    pub inverter_eff: Option<f64>,
    /// Generator efficiency [-] in (0, 1] (series hybrids).
    pub generator_eff: Option<f64>,
    /// The engine.
    pub engine: Option<CombustionEngine>,
    /// Tyre force limit at the driven wheels \[N\] (from Wheels; ∞ = none, the default).
    /// Regeneration is capped at [`REGEN_TRACTION_MARGIN`] × this force × the speed: a
    /// regenerating shaft power beyond the tyre force cannot be given up by the vehicle.
    pub traction_limit_n: f64,
    /// The Wheels' `v_min_mps` \[m/s\] (default 0): below it `F = P/v_min` cannot give up
    /// a regeneration power, so regeneration needs `v > max(regen_min_speed_mps, this)`.
    pub wheels_v_min_mps: f64,
    /// Vehicle mass \[kg\] (from Wheels, without the rotating mass; default 0): the kinetic
    /// energy of [`Strategy::GreedyBuffers`](super::Strategy::GreedyBuffers)'s SOC buffer.
    pub mass_kg: f64,
    /// The (first) battery pack's capacity and SOC window; default none.
    pub pack: Option<PackFacts>,
    /// The first battery pack's model (the equivalent-consumption strategies price its
    /// chemical power); default none: the terminal power is the chemical power.
    pub battery: Option<BatteryFacts>,
}

/// Fraction of the traction force limit regeneration may use, at the speed the controller was
/// last told. A held power at falling speed needs a growing force: the Wheels emit a state
/// event when it reaches the limit and the controller re-plans there, so each re-plan covers a
/// speed drop by this factor (about 30 re-plans from 10 m/s to 0.5 m/s at 0.9).
pub const REGEN_TRACTION_MARGIN: f64 = 0.9;

impl Default for ControllerContext {
    fn default() -> Self {
        ControllerContext {
            driveline_eff: 1.0,
            motor: None,
            inverter_eff: None,
            generator_eff: None,
            engine: None,
            traction_limit_n: f64::INFINITY,
            wheels_v_min_mps: 0.0,
            mass_kg: 0.0,
            pack: None,
            battery: None,
        }
    }
}

impl ControllerContext {
    /// The context of a vehicle: the driveline, traction limit and `v_min` of its wheels, its
    /// motor, inverter and generator efficiency, and its engine with the fuel's heating value.
    /// Missing parts are ideal ([`ControllerContext::default`]).
    pub fn for_vehicle(v: &Vehicle) -> ControllerContext {
        let wheels = v.wheels.as_ref();
        ControllerContext {
            driveline_eff: wheels.map_or(1.0, |w| w.driveline_eff),
            motor: v.traction_machine(),
            inverter_eff: v.inverter.as_ref().map(|c| c.efficiency),
            generator_eff: v.generator.as_ref().map(|c| c.efficiency),
            engine: v.engine.clone().map(|mut e| {
                if let Some(f) = &v.fuel {
                    e.fuel_lhv_j_per_kg = f.lhv_j_per_kg;
                }
                e
            }),
            // Two machines on per-axle traction: the limit for their braking division.
            traction_limit_n: wheels
                .and_then(|w| {
                    v.split
                        .as_ref()
                        .and_then(|s| w.road_load.axle_traction_limit_n(s.regen_front_share, true))
                        .map(|f| w.road_load.hub_force_limit_n(f, 0.0))
                        .or_else(|| w.road_load.hub_traction_limit_n())
                })
                .unwrap_or(f64::INFINITY),
            wheels_v_min_mps: wheels.map_or(0.0, |w| w.v_min_mps),
            mass_kg: wheels.map_or(0.0, |w| w.road_load.mass_kg),
            pack: v.packs.first().map(|p| p.fact),
            battery: v.battery.clone(),
        }
    }

    /// Checks the efficiencies and machines, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        efficiency("driveline_eff", self.driveline_eff)?;
        let f = self.traction_limit_n;
        if f.is_nan() || f <= 0.0 {
            return Err(ControllerError::Invalid {
                field: "traction_limit_n",
                value: f,
                requirement: "must be > 0 (∞: none)".into(),
            });
        }
        non_negative("wheels_v_min_mps", self.wheels_v_min_mps)?;
        non_negative("mass_kg", self.mass_kg)?;
        if let Some(e) = self.inverter_eff {
            efficiency("inverter_eff", e)?;
        }
        if let Some(e) = self.generator_eff {
            efficiency("generator_eff", e)?;
        }
        if let Some(m) = &self.motor {
            m.validate().map_err(|_| ControllerError::Invalid {
                field: "motor",
                value: m.max_power_w,
                requirement: "must be a valid ElectricMachine".into(),
            })?;
        }
        if let Some(e) = &self.engine {
            e.validate().map_err(|_| ControllerError::Invalid {
                field: "engine",
                value: e.max_power_w,
                requirement: "must be a valid CombustionEngine".into(),
            })?;
        }
        Ok(())
    }

    pub(super) fn eta_inv(&self) -> f64 {
        self.inverter_eff.unwrap_or(1.0)
    }

    pub(super) fn eta_gen(&self) -> f64 {
        self.generator_eff.unwrap_or(1.0)
    }

    pub(super) fn motor_max_w(&self) -> f64 {
        self.motor.as_ref().map_or(f64::INFINITY, |m| m.max_power_w)
    }

    pub(super) fn engine_max_w(&self) -> f64 {
        self.engine
            .as_ref()
            .map_or(f64::INFINITY, |e| e.max_power_w)
    }

    /// Largest motoring shaft power \[W\] for a DC budget `dc_w` ≥ 0 at the inverter.
    pub(super) fn motoring_cap_w(&self, dc_w: f64) -> f64 {
        let max = self.motor_max_w();
        let ac = dc_w * self.eta_inv();
        if !ac.is_finite() {
            return max;
        }
        let shaft = self
            .motor
            .as_ref()
            .map_or(ac, |m| m.mech_power_for_electrical(ac));
        shaft.min(max)
    }

    /// Largest generating shaft power magnitude \[W\] for a DC charge budget `dc_w` ≥ 0.
    pub(super) fn generating_cap_w(&self, dc_w: f64) -> f64 {
        let max = self.motor_max_w();
        let ac = dc_w / self.eta_inv();
        if !ac.is_finite() {
            return max;
        }
        let shaft = self
            .motor
            .as_ref()
            .map_or(ac, |m| -m.mech_power_for_electrical(-ac));
        shaft.min(max)
    }

    /// DC power \[W\] the inverter draws (negative: delivers) for motor shaft power `shaft_w`.
    pub(super) fn dc_for_shaft_w(&self, shaft_w: f64) -> f64 {
        let ac = self
            .motor
            .as_ref()
            .map_or(shaft_w, |m| m.electrical_power_for_mech(shaft_w));
        if ac >= 0.0 {
            ac / self.eta_inv()
        } else {
            ac * self.eta_inv()
        }
    }

    /// Chemical power \[W\] the battery gives for terminal power `battery_w` \[W\] at `soc`,
    /// with its model at the start temperature and a relaxed RC branch (the terminal power
    /// itself without a battery model); `None` beyond its resistance limit.
    pub fn chemical_power_w(&self, soc: f64, battery_w: f64) -> Option<f64> {
        let Some(b) = &self.battery else {
            return Some(battery_w);
        };
        b.model
            .held_chemical_power_w(&b.model.initial_state(soc), battery_w)
    }
}
