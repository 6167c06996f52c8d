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
//! Without a [`PowerRamp`] the shaft power follows the request at once (timing as the
//! [`Inverter`](super::converter): zero delay, passive between inputs).
//!
//! **Transient power ramp** (`power_ramp`, FASTSim's `pwr_ramp_lag`): the total output
//! `P_shaft + P_aux,served` may drop at once and may rise at once up to `max(P_init, current)`;
//! above that the [`ramp`] limits it to a linear rise at `P_max/time_to_peak_s` from where it
//! started. The engine realises the ramp as a staircase: while the request is above what the
//! ramp allows, it schedules an internal event every `step_s` (on a grid from the instant the
//! ramp started) and holds, over the rest of each step, the mean of the linear ramp clipped at
//! the request, so the energy delivered is the linear ramp's and the held value is never above
//! the request or `P_max`. An input during a step re-plans the rest of that step on the same
//! grid (the mean over the rest); the part already held keeps its value, so a step cut short
//! delivers up to `rate·step_s²/8` more than the linear ramp (27 J for the Fusion's 21.75 kW/s
//! at 0.1 s). A request at or below the ramp's current value ends the staircase. When the ramp
//! limits the total below the aux load, the aux is served first and the shaft gets the rest.
//! Turning the engine off resets the ramp: the next start ramps from `P_init`. The ledger is
//! unchanged: the held powers are booked over each step as before. No other block is told of
//! the ramp: what it cuts from a request is not delivered (the Wheels get less and the
//! Driver's speed loop sees it). With a ramp the probe adds `available_w`
//! ([`Engine::available_w`]).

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

pub mod ramp;
pub use ramp::PowerRamp;
use ramp::Ramp;

/// Engine parameters. RON:
/// `(max_power_w: 71000.0, efficiency: Map(x: [0.0, 0.14, 1.0], eff: [0.1, 0.38, 0.3]),
///   idle_fuel_w: 2000.0, aux_w: 700.0, on_at_start: true,
///   power_ramp: Some((time_to_peak_s: 6.1, initial_power_w: Some(11639.3))))`.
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
    /// Transient power ramp (default none: the output follows the request at once).
    #[serde(default)]
    pub power_ramp: Option<PowerRamp>,
}

impl EngineParams {
    /// Checks `max_power_w > 0`, `idle_fuel_w ≥ 0`, `aux_w ≥ 0` and the ramp
    /// ([`PowerRamp::validate`]), naming the field.
    pub fn validate(&self) -> Result<(), MachineError> {
        self.machine().validate()?;
        if !(self.aux_w.is_finite() && self.aux_w >= 0.0) {
            return Err(MachineError::Invalid {
                field: "aux_w",
                value: self.aux_w,
                requirement: "must be finite and ≥ 0".into(),
            });
        }
        match &self.power_ramp {
            Some(r) => r.validate(self.max_power_w),
            None => Ok(()),
        }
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
    /// The transient power ramp, if any.
    ramp: Option<Ramp>,
}

impl Engine {
    /// A validated engine, on or off per `on_at_start`, with no request.
    pub fn new(params: EngineParams) -> Result<Engine, MachineError> {
        params.validate()?;
        let ramp = match &params.power_ramp {
            Some(r) => Some(Ramp::new(r, params.max_power_w)?),
            None => None,
        };
        let mut e = Engine {
            engine: params.machine(),
            on: params.on_at_start,
            request_w: 0.0,
            aux_in_w: params.aux_w,
            flows: HeldFlows::default(),
            emitted: Emitted::default(),
            ramp,
        };
        e.update();
        Ok(e)
    }

    /// Holds the powers for the current inputs from the flows' time on.
    fn update(&mut self) {
        if !self.on {
            if let Some(r) = &mut self.ramp {
                r.reset();
            }
            self.flows.set([0.0; 3]);
            return;
        }
        let p_max = self.engine.max_power_w;
        let aux = self.aux_in_w.clamp(0.0, p_max);
        let shaft = self.request_w.clamp(0.0, p_max - aux);
        let [shaft, aux] = self.ramped(shaft, aux);
        self.flows
            .set([shaft, self.engine.fuel_power_for_shaft(shaft + aux), aux]);
    }

    /// `[shaft, aux]` \[W\] within the ramp: unchanged when it allows their sum, else the
    /// ramp's total with the aux served first.
    fn ramped(&mut self, shaft: f64, aux: f64) -> [f64; 2] {
        let Some(ramp) = &mut self.ramp else {
            return [shaft, aux];
        };
        let [held_shaft, _, held_aux] = self.flows.power_w();
        let wanted = shaft + aux;
        let total = ramp.limit(self.flows.time(), wanted, held_shaft + held_aux);
        if total >= wanted {
            [shaft, aux]
        } else {
            let aux = aux.min(total);
            [total - aux, aux]
        }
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
    /// The most total output (shaft + aux) \[W\] the engine may deliver at once: 0 when off;
    /// `P_max` without a ramp; with one, the staircase value while the ramp limits, else
    /// `max(P_init, current total)`.
    pub fn available_w(&self) -> f64 {
        let total = self.shaft_w() + self.aux_served_w();
        match (&self.ramp, self.on) {
            (_, false) => 0.0,
            (None, true) => self.engine.max_power_w,
            (Some(r), true) => r.available_w(total),
        }
    }
    /// Whether the power ramp limits the output (its staircase runs).
    pub fn ramp_limiting(&self) -> bool {
        self.ramp.as_ref().is_some_and(Ramp::is_limiting)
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
    /// 0 while an output is owed, else the next step of the ramp's staircase (∞ without one).
    fn ta(&self) -> Duration {
        let owed = self.emitted.ta(self.outputs_w());
        match self.ramp.as_ref().and_then(Ramp::next_step) {
            Some(next) if owed != Duration::ZERO => next.since(self.flows.time()),
            _ => owed,
        }
    }
    /// Records the outputs `λ` sent, or, at a step boundary of the staircase, moves to the next
    /// step.
    fn delta_int(&mut self) -> Result<(), ModelError> {
        let e = self.ta();
        if e == Duration::ZERO {
            self.emitted.record(self.outputs_w());
            return Ok(());
        }
        self.flows.elapse(e);
        if let Some(r) = &mut self.ramp {
            r.advance();
        }
        self.update();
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
        if self.ramp.is_some() {
            out.column("available_w", self.available_w());
        }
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
    /// The ramp's staircase period, if any.
    fn time_steps(params: &EngineParams) -> Vec<(&'static str, f64)> {
        params
            .power_ramp
            .iter()
            .map(|r| ("power_ramp.step_s", r.step_s))
            .collect()
    }
    fn build(params: &EngineParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Engine::new(params.clone()).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests;
