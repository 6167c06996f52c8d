//! The Engine block: a zero-delay combustion engine (FASTSim conventions, paper eqs. 1, 8).
//!
//! Ports (docs/POWERTRAIN.md): → `request_w` (power_w, requested shaft power to the
//! drivetrain or generator), `on` (flag), `aux_w` (power_w, auxiliary load the engine serves,
//! for conventional vehicles); ← `shaft_w` (power_w, shaft power delivered, excluding aux),
//! `fuel_w` (power_w, fuel chemical power).
//!
//! While on, the engine serves the aux load first (`P_aux,served = min(aux_w, P_max)`), then
//! `P_shaft = clamp(request, 0, P_max − P_aux,served)`; the fuel power is
//! `P_fuel = max((P_shaft + P_aux)/η((P_shaft + P_aux)/P_max), idle_fuel_w)`. While off every
//! output is 0 and the aux load is not served (nor booked). Books
//! `engine_loss = ∫(P_fuel − P_shaft − P_aux) dt` and `aux = ∫P_aux dt`. The fuel itself is
//! booked by the [`FuelTank`](super::fuel_tank) that `fuel_w` feeds.
//!
//! No transient (ramp-lag) power limit is modelled: the shaft power follows the request at
//! once. Timing as the [`Inverter`](super::converter).

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};

use super::held::{Emitted, HeldFlows};
use crate::powertrain::block::{
    Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity, Wiring,
};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{self, MachineError};
use crate::powertrain::physics::map::EfficiencyMap;
use crate::powertrain::signal::{Msg, FLAG, POWER_W};
use crate::powertrain::vehicle::Vehicle;

/// Engine parameters. RON:
/// `(max_power_w: 71000.0, efficiency: Map(x: [0.0, 0.14, 1.0], eff: [0.1, 0.38, 0.3]),
///   idle_fuel_w: 2000.0, aux_w: 700.0, on_at_start: true)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineParams {
    /// Rated shaft power `P_max` \[W\], > 0 (shaft plus aux).
    pub max_power_w: f64,
    /// Efficiency over the output fraction `(P_shaft + P_aux)/P_max` [-].
    pub efficiency: EfficiencyMap,
    /// Fuel power while running at no load (the minimum while on) \[W\], ≥ 0 (default 0).
    #[serde(default)]
    pub idle_fuel_w: f64,
    /// Aux load served before any `aux_w` input arrives \[W\], ≥ 0 (default 0).
    #[serde(default)]
    pub aux_w: f64,
    /// Whether the engine runs before any `on` input arrives (default false; a conventional
    /// vehicle sets it true).
    #[serde(default)]
    pub on_at_start: bool,
}

impl EngineParams {
    /// Checks `max_power_w > 0`, `idle_fuel_w ≥ 0`, `aux_w ≥ 0`, naming the field.
    pub fn validate(&self) -> Result<(), MachineError> {
        self.machine().validate()?;
        if !(self.aux_w.is_finite() && self.aux_w >= 0.0) {
            return Err(MachineError::Invalid {
                field: "aux_w",
                value: self.aux_w,
                requirement: "must be finite and ≥ 0",
            });
        }
        Ok(())
    }

    /// The engine model (its fuel LHV and density are unused here: the FuelTank converts
    /// fuel energy to mass, so they are set to 1).
    pub fn machine(&self) -> machine::CombustionEngine {
        machine::CombustionEngine {
            max_power_w: self.max_power_w,
            efficiency: self.efficiency.clone(),
            idle_fuel_w: self.idle_fuel_w,
            fuel_lhv_j_per_kg: 1.0,
            fuel_density_kg_per_l: 1.0,
        }
    }
}

block_ports!(Engine {
    inputs: [
        /// Input `request_w`: requested shaft power \[W\], to the drivetrain or generator.
        REQUEST_W: "request_w", POWER_W, Need::Required;
        /// Input `on`: engine running.
        ON: "on", FLAG;
        /// Input `aux_w`: auxiliary load the engine serves \[W\].
        AUX_W: "aux_w", POWER_W;
    ]
    outputs: [
        /// Output `shaft_w`: shaft power delivered \[W\], excluding aux.
        SHAFT_W: "shaft_w", POWER_W, crate::devs::Arity::One;
        /// Output `fuel_w`: fuel chemical power \[W\].
        FUEL_W: "fuel_w", POWER_W, crate::devs::Arity::One;
    ]
});

/// The Engine block, around the [`machine::CombustionEngine`] model; see the module docs.
#[derive(Clone, Debug)]
pub struct Engine {
    engine: machine::CombustionEngine,
    on: bool,
    request_w: f64,
    aux_in_w: f64,
    /// `[shaft, fuel, aux served]` powers held and energies booked.
    flows: HeldFlows<3>,
    /// Last `[shaft, fuel]` emitted \[W\] (receivers start from 0).
    emitted: Emitted<2>,
}

impl Engine {
    /// A validated engine, on or off per `on_at_start`, with no request.
    pub fn new(params: EngineParams) -> Result<Engine, MachineError> {
        params.validate()?;
        let mut e = Engine {
            engine: params.machine(),
            on: params.on_at_start,
            request_w: 0.0,
            aux_in_w: params.aux_w,
            flows: HeldFlows::default(),
            emitted: Emitted::default(),
        };
        e.update();
        Ok(e)
    }

    fn update(&mut self) {
        self.flows.set(if self.on {
            let p_max = self.engine.max_power_w;
            let aux = self.aux_in_w.clamp(0.0, p_max);
            let shaft = self.request_w.clamp(0.0, p_max - aux);
            [shaft, self.engine.fuel_power_for_shaft(shaft + aux), aux]
        } else {
            [0.0; 3]
        });
    }

    /// Whether the engine runs.
    pub fn is_on(&self) -> bool {
        self.on
    }
    /// Shaft power delivered \[W\].
    pub fn shaft_w(&self) -> f64 {
        self.flows.power_w()[0]
    }
    /// Fuel power \[W\].
    pub fn fuel_w(&self) -> f64 {
        self.flows.power_w()[1]
    }
    /// Aux power served \[W\].
    pub fn aux_served_w(&self) -> f64 {
        self.flows.power_w()[2]
    }
    /// The emitted outputs `[shaft, fuel]` \[W\].
    fn outputs_w(&self) -> [f64; 2] {
        let [shaft, fuel, _] = self.flows.power_w();
        [shaft, fuel]
    }
    /// `[shaft, fuel, aux]` energies up to `t` \[J\].
    pub fn energies_j(&self, t: Time) -> [f64; 3] {
        self.flows.energy_at(t)
    }
}

impl Atomic for Engine {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        self.emitted.ta(self.outputs_w())
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.record(self.outputs_w());
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.flows.elapse(e);
        if let Some(v) = bag.on(Self::REQUEST_W).filter_map(Msg::value).last() {
            self.request_w = v;
        }
        if let Some(v) = bag.on(Self::AUX_W).filter_map(Msg::value).last() {
            self.aux_in_w = v;
        }
        if let Some(on) = bag.on(Self::ON).filter_map(Msg::flag).last() {
            self.on = on;
        }
        self.update();
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        self.emitted
            .send_changed(self.outputs_w(), [Self::SHAFT_W, Self::FUEL_W], out);
    }
}

impl Block for Engine {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let [shaft, fuel, aux] = self.energies_j(t);
        ledger.engine_loss += fuel - shaft - aux;
        ledger.aux += aux;
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column("on", if self.on { 1.0 } else { 0.0 });
        out.column("request_w", self.request_w);
        out.column("shaft_w", self.shaft_w());
        out.quantity(Quantity::EnginePower, self.shaft_w());
        out.column("fuel_w", self.fuel_w());
        out.column("aux_w", self.aux_served_w());
    }
    /// The shaft power must drive something and the fuel power reach a tank.
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        w.require_receiver("shaft_w", "the shaft power")?;
        w.require_receiver("fuel_w", "the fuel power burnt")
    }
    /// The aux load is a load: ≥ 0 W (as the `aux_w` parameter).
    fn input_bounds(&self) -> &[(&'static str, f64, f64)] {
        &[("aux_w", 0.0, f64::INFINITY)]
    }
}

impl BlockType for Engine {
    const NAME: &'static str = "Engine";
    type Params = EngineParams;
    fn validate(params: &EngineParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers the engine map (its fuel heating value is the tank's: see [`Vehicle::fuel`]).
    fn describe(params: &EngineParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.engine, || params.machine());
    }
    fn build(params: &EngineParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Engine::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
    use super::*;

    fn params() -> EngineParams {
        ron::from_str(
            "(max_power_w: 50000.0, efficiency: Map(x: [0.0, 0.2, 1.0], eff: [0.1, 0.35, 0.3]),
              idle_fuel_w: 3000.0)",
        )
        .unwrap()
    }

    #[test]
    fn on_off_request_clamp_idle_and_ledger() {
        let e = Engine::new(params()).unwrap();
        let m = params().machine();
        let mut r = Rig::new(e);
        r.value(0.0, "request_w", 10_000.0) // off: nothing
            .inject(1.0, "on", Msg::Flag(true)) // 10 kW at η(0.2) = 0.35
            .value(3.0, "request_w", 80_000.0) // clamped to 50 kW
            .value(4.0, "request_w", 0.0) // idle fuel
            .value(6.0, "request_w", -5.0) // still idle: unchanged, no output
            .inject(7.0, "on", Msg::Flag(false))
            .run_until(10.0);
        let outs = r.outputs();
        assert_eq!(
            on(&outs, "shaft_w"),
            vec![(1.0, 10e3), (3.0, 50e3), (4.0, 0.0)]
        );
        let fuel = on(&outs, "fuel_w");
        assert_eq!(fuel.len(), 4, "{fuel:?}");
        assert!(rel(fuel[0].1, 10e3 / 0.35) < 1e-12);
        assert!(rel(fuel[1].1, 50e3 / 0.3) < 1e-12);
        assert_eq!(fuel[2], (4.0, 3000.0));
        assert_eq!(fuel[3], (7.0, 0.0));
        let l = r.ledger::<Engine>(10.0);
        let [s, f, a] = r.block::<Engine>().energies_j(t(10.0));
        assert_eq!(a, 0.0);
        assert!(rel(f - s - a, l.engine_loss) < LEDGER_TOL);
        let fuel_j = 2.0 * m.fuel_power_for_shaft(10e3) + 50e3 / 0.3 + 3.0 * 3000.0;
        assert!(rel(f, fuel_j) < LEDGER_TOL);
        assert!(rel(s, 2.0 * 10e3 + 50e3) < LEDGER_TOL);
    }

    #[test]
    fn conventional_engine_serves_aux_from_the_start() {
        let mut p = params();
        p.aux_w = 1000.0;
        p.on_at_start = true;
        let m = p.machine();
        let mut r = Rig::new(Engine::new(p).unwrap());
        r.value(2.0, "request_w", 9_000.0)
            .value(4.0, "aux_w", 2000.0)
            .value(5.0, "request_w", 60_000.0) // 48 kW left after the aux
            .run_until(6.0);
        let outs = r.outputs();
        // At t = 0 the engine idles with 1 kW of aux: fuel at 2 % load, above idle.
        let fuel = on(&outs, "fuel_w");
        assert_eq!(fuel[0].0, 0.0);
        assert!(rel(fuel[0].1, m.fuel_power_for_shaft(1000.0)) < 1e-12);
        assert!(on(&outs, "shaft_w").contains(&(5.0, 48e3)));
        // Load fraction (shaft + aux)/P_max = 0.2 at t = 2.
        assert!(rel(fuel[1].1, 10e3 / 0.35) < 1e-12);
        let l = r.ledger::<Engine>(6.0);
        assert!(rel(l.aux, 1000.0 * 4.0 + 2000.0 * 2.0) < LEDGER_TOL);
        let [s, f, a] = r.block::<Engine>().energies_j(t(6.0));
        assert!(rel(f - s - a, l.engine_loss) < LEDGER_TOL);
        assert!(rel(f, l.engine_loss + s + l.aux) < LEDGER_TOL);
        assert!(l.engine_loss > 0.0);
    }

    #[test]
    fn bad_params_name_the_field() {
        let bad = |f: fn(&mut EngineParams)| {
            let mut p = params();
            f(&mut p);
            match Engine::new(p).unwrap_err() {
                MachineError::Invalid { field, .. } => field,
            }
        };
        assert_eq!(bad(|p| p.max_power_w = -1.0), "max_power_w");
        assert_eq!(bad(|p| p.idle_fuel_w = f64::NAN), "idle_fuel_w");
        assert_eq!(bad(|p| p.aux_w = -1.0), "aux_w");
        assert!(ron::from_str::<EngineParams>(
            "(max_power_w: 1.0, efficiency: Constant(0.3), ramp: 2.0)"
        )
        .is_err());
    }
}
