//! The FuelTank block: integrates the fuel drawn, exactly, and signals when the tank runs dry.
//!
//! Ports (docs/POWERTRAIN.md): → `fuel_w` (power_w, fuel chemical power drawn by the engine);
//! ← `fuel_kg` (fuel_kg, fuel mass **used** since the start, `E_used/LHV`), `empty` (flag,
//! `Flag(true)` once, at the instant the tank runs dry).
//!
//! The fuel power is piecewise constant, so the energy used is booked exactly: `rate × e` at
//! every input. With a finite `initial_fuel_kg`, the instant the remaining energy reaches 0
//! under the current rate is a state event computed analytically, `t_empty = t_last +
//! E_remaining/P_fuel` (rounded to the picosecond), scheduled as the internal event; there the
//! block emits `fuel_kg` and `empty`. `fuel_kg` is also emitted at every input instant when
//! fuel was used since the last emission. The tank keeps booking whatever fuel the engine
//! draws after it is empty (so the ledger stays closed until the controller stops the engine,
//! normally at the same instant via its `inhibit` input); the remaining mass may then go
//! negative. Books `fuel = ∫P_fuel dt`.

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};

use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::MachineError;
use crate::powertrain::signal::{Msg, FLAG, FUEL_KG, POWER_W};
use crate::powertrain::vehicle::{Fuel, Vehicle};

/// Fuel tank parameters. RON: `(fuel_lhv_j_per_kg: 43.2e6, initial_fuel_kg: Some(30.0))`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuelTankParams {
    /// Fuel lower heating value \[J/kg\], > 0.
    pub fuel_lhv_j_per_kg: f64,
    /// Fuel in the tank at the start \[kg\], ≥ 0 (default none: unlimited, never empty).
    #[serde(default)]
    pub initial_fuel_kg: Option<f64>,
    /// Volumetric energy density used to report litres \[J/L\], > 0 (default
    /// [`DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L`], FASTSim's 33.7 kWh per US gallon).
    #[serde(default = "default_density")]
    pub fuel_energy_density_j_per_l: f64,
}

/// 33.7 kWh per US gallon (3.785411784 L) \[J/L\]: the gasoline-equivalent density FASTSim
/// reports fuel with.
pub const DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L: f64 = 33.7 * 3.6e6 / 3.785411784;

fn default_density() -> f64 {
    DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L
}

impl FuelTankParams {
    /// Checks `fuel_lhv_j_per_kg > 0` and `initial_fuel_kg ≥ 0`, naming the field.
    pub fn validate(&self) -> Result<(), MachineError> {
        let d = self.fuel_energy_density_j_per_l;
        if !(d.is_finite() && d > 0.0) {
            return Err(MachineError::Invalid {
                field: "fuel_energy_density_j_per_l",
                value: d,
                requirement: "a finite number > 0".into(),
            });
        }
        let lhv = self.fuel_lhv_j_per_kg;
        if !(lhv.is_finite() && lhv > 0.0) {
            return Err(MachineError::Invalid {
                field: "fuel_lhv_j_per_kg",
                value: lhv,
                requirement: "must be finite and > 0".into(),
            });
        }
        if let Some(m) = self.initial_fuel_kg {
            if !(m.is_finite() && m >= 0.0) {
                return Err(MachineError::Invalid {
                    field: "initial_fuel_kg",
                    value: m,
                    requirement: "must be finite and ≥ 0".into(),
                });
            }
        }
        Ok(())
    }
}

block_ports!(FuelTank {
    inputs: [
        /// Input `fuel_w`: fuel chemical power drawn by the engine \[W\].
        FUEL_W: "fuel_w", POWER_W, Need::Required;
    ]
    outputs: [
        /// Output `fuel_kg`: fuel mass used since the start \[kg\].
        FUEL_KG_OUT: "fuel_kg", FUEL_KG;
        /// Output `empty`: `Flag(true)` once, when the tank runs dry.
        EMPTY: "empty", FLAG;
    ]
});

/// The FuelTank block; see the module docs.
#[derive(Clone, Debug)]
pub struct FuelTank {
    lhv: f64,
    /// Usable energy at the start \[J\] (∞ when unlimited).
    capacity_j: f64,
    /// Held fuel power \[W\].
    rate_w: f64,
    /// Energy used up to `t_last` \[J\].
    used_j: f64,
    t_last: Time,
    /// The tank has run dry.
    empty: bool,
    /// Outputs are owed at the current instant (σ = 0).
    pending: bool,
    /// Used energy last emitted on `fuel_kg` \[J\].
    emitted_used_j: f64,
    empty_emitted: bool,
    /// Instant the tank ran dry.
    empty_at: Option<Time>,
}

impl FuelTank {
    /// A validated tank with no fuel drawn (an initially empty tank signals `empty` at t = 0).
    pub fn new(params: FuelTankParams) -> Result<FuelTank, MachineError> {
        params.validate()?;
        let capacity_j = params
            .initial_fuel_kg
            .map_or(f64::INFINITY, |m| m * params.fuel_lhv_j_per_kg);
        Ok(FuelTank {
            lhv: params.fuel_lhv_j_per_kg,
            capacity_j,
            rate_w: 0.0,
            used_j: 0.0,
            t_last: Time::ZERO,
            empty: capacity_j == 0.0,
            pending: capacity_j == 0.0,
            emitted_used_j: 0.0,
            empty_emitted: false,
            empty_at: (capacity_j == 0.0).then_some(Time::ZERO),
        })
    }

    /// Fuel energy used up to `t` \[J\].
    pub fn used_j(&self, t: Time) -> f64 {
        self.used_j + self.rate_w * t.since(self.t_last).as_secs()
    }
    /// Fuel mass used up to `t` \[kg\].
    pub fn used_kg(&self, t: Time) -> f64 {
        self.used_j(t) / self.lhv
    }
    /// Fuel mass left at `t` \[kg\] (∞ for an unlimited tank; negative if drawn after empty).
    pub fn remaining_kg(&self, t: Time) -> f64 {
        (self.capacity_j - self.used_j(t)) / self.lhv
    }
    /// Whether the tank has run dry.
    pub fn is_empty(&self) -> bool {
        self.empty
    }
    /// The instant the tank ran dry.
    pub fn empty_at(&self) -> Option<Time> {
        self.empty_at
    }

    /// Time from `t_last` to the tank running dry under the held rate.
    fn time_to_empty(&self) -> Duration {
        if self.empty || self.rate_w <= 0.0 || self.capacity_j.is_infinite() {
            return Duration::INFINITY;
        }
        let rem = (self.capacity_j - self.used_j).max(0.0);
        Duration::from_secs(rem / self.rate_w).unwrap_or(Duration::INFINITY)
    }
}

impl Atomic for FuelTank {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        if self.pending {
            Duration::ZERO
        } else {
            self.time_to_empty()
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        if !self.pending {
            // The tank runs dry now.
            let d = self.time_to_empty();
            self.used_j += self.rate_w * d.as_secs();
            self.t_last = self.t_last + d;
            self.empty = true;
            self.empty_at = Some(self.t_last);
        }
        self.pending = false;
        self.emitted_used_j = self.used_j;
        self.empty_emitted = self.empty;
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.used_j += self.rate_w * e.as_secs();
        self.t_last = self.t_last + e;
        if let Some(v) = bag.on(Self::FUEL_W).filter_map(Msg::value).last() {
            self.rate_w = v;
        }
        self.pending = self.used_j != self.emitted_used_j || self.empty != self.empty_emitted;
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        let (used_j, empty) = if self.pending {
            (self.used_j, self.empty)
        } else {
            (
                self.used_j + self.rate_w * self.time_to_empty().as_secs(),
                true,
            )
        };
        if used_j != self.emitted_used_j {
            out.send(Self::FUEL_KG_OUT, Msg::Value(used_j / self.lhv));
        }
        if empty && !self.empty_emitted {
            out.send(Self::EMPTY, Msg::Flag(true));
        }
    }
}

impl Block for FuelTank {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        ledger.fuel += self.used_j(t);
    }
    fn probe(&self, t: Time, out: &mut Probe<'_>) {
        out.column("fuel_w", self.rate_w);
        let used_kg = self.used_kg(t);
        out.column("fuel_used_kg", used_kg);
        out.quantity(Quantity::FuelUsed, used_kg);
        out.column("fuel_remaining_kg", self.remaining_kg(t));
        out.column("empty", if self.empty { 1.0 } else { 0.0 });
        out.quantity(Quantity::FuelEmpty, if self.empty { 1.0 } else { 0.0 });
    }
}

impl BlockType for FuelTank {
    const NAME: &'static str = "FuelTank";
    type Params = FuelTankParams;
    fn validate(params: &FuelTankParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers the fuel: its heating value and the energy density litres are counted with.
    fn describe(params: &FuelTankParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.fuel, || Fuel {
            lhv_j_per_kg: params.fuel_lhv_j_per_kg,
            energy_density_j_per_l: params.fuel_energy_density_j_per_l,
            capacity_j: params
                .initial_fuel_kg
                .map(|kg| kg * params.fuel_lhv_j_per_kg),
        });
    }
    fn build(params: &FuelTankParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        FuelTank::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
    use super::*;

    /// The empty instant is rounded to the picosecond.
    const EVENT_TOL_S: f64 = 1e-12;

    #[test]
    fn empties_at_the_analytic_time() {
        let lhv = 43.2e6;
        let p = FuelTankParams {
            fuel_lhv_j_per_kg: lhv,
            initial_fuel_kg: Some(1.0),
            fuel_energy_density_j_per_l: DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L,
        };
        let mut r = Rig::new(FuelTank::new(p).unwrap());
        // 100 kW for 100 s (10 MJ), 0 for 50 s, then 60 kW: the remaining 33.2 MJ last 553.3 s.
        r.value(10.0, "fuel_w", 100e3)
            .value(110.0, "fuel_w", 0.0)
            .value(160.0, "fuel_w", 60e3)
            .run_until(2000.0);
        let t_empty = 160.0 + (lhv - 10e6) / 60e3;
        let outs = r.outputs();
        let empties: Vec<_> = outs.iter().filter(|(_, p, _)| p == "empty").collect();
        assert_eq!(empties.len(), 1);
        assert!((empties[0].0 - t_empty).abs() < EVENT_TOL_S, "{empties:?}");
        assert_eq!(empties[0].2, Msg::Flag(true));
        let kg = on(&outs, "fuel_kg");
        // At 110 s (fuel used since 10 s), not at 160 s (none since 110 s), and at empty.
        assert_eq!(kg.len(), 2, "{kg:?}");
        assert_eq!(kg[0].0, 110.0);
        assert!(rel(kg[0].1, 10e6 / lhv) < 1e-12);
        assert!((kg[1].0 - t_empty).abs() < EVENT_TOL_S);
        assert!(rel(kg[1].1, 1.0) < 1e-12);
        let tank = r.block::<FuelTank>();
        assert!(tank.is_empty());
        assert!((tank.empty_at().unwrap().as_secs() - t_empty).abs() < EVENT_TOL_S);
        // Booking continues after empty (the engine still draws 60 kW here).
        let l = r.ledger::<FuelTank>(2000.0);
        assert!(rel(l.fuel, 10e6 + 60e3 * (2000.0 - 160.0)) < LEDGER_TOL);
        assert!(tank.remaining_kg(t(2000.0)) < 0.0);
    }

    #[test]
    fn unlimited_tank_books_fuel_and_never_empties() {
        let p: FuelTankParams = ron::from_str("(fuel_lhv_j_per_kg: 42.0e6)").unwrap();
        let mut r = Rig::new(FuelTank::new(p).unwrap());
        r.value(0.0, "fuel_w", 20e3)
            .value(5.0, "fuel_w", 30e3)
            .run_until(1e5);
        let outs = r.outputs();
        assert!(outs.iter().all(|(_, p, _)| p != "empty"));
        assert!(rel(r.ledger::<FuelTank>(10.0).fuel, 100e3 + 150e3) < LEDGER_TOL);
        assert!(rel(r.probe::<FuelTank>(10.0, "fuel_used_kg"), 250e3 / 42.0e6) < LEDGER_TOL);
    }

    #[test]
    fn initially_empty_tank_signals_at_zero() {
        let p = FuelTankParams {
            fuel_lhv_j_per_kg: 42e6,
            initial_fuel_kg: Some(0.0),
            fuel_energy_density_j_per_l: DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L,
        };
        let mut r = Rig::new(FuelTank::new(p).unwrap());
        r.run_until(1.0);
        let outs = r.outputs();
        assert_eq!(outs, vec![(0.0, "empty".to_string(), Msg::Flag(true))]);
    }

    #[test]
    fn bad_params_name_the_field() {
        let field = |p: FuelTankParams| FuelTank::new(p).unwrap_err().field();
        assert_eq!(
            field(FuelTankParams {
                fuel_lhv_j_per_kg: 0.0,
                initial_fuel_kg: None,
                fuel_energy_density_j_per_l: DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L,
            }),
            "fuel_lhv_j_per_kg"
        );
        assert_eq!(
            field(FuelTankParams {
                fuel_lhv_j_per_kg: 1.0,
                initial_fuel_kg: Some(-1.0),
                fuel_energy_density_j_per_l: DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L,
            }),
            "initial_fuel_kg"
        );
        assert!(ron::from_str::<FuelTankParams>("(lhv: 1.0)").is_err());
    }
}
