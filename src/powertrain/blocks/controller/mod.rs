//! The Controller block: splits the driver's wheel-power demand into motor, engine and friction
//! brake requests, within the latest battery and machine limits (docs/POWERTRAIN.md).
//!
//! Ports (in index order; kinds from [`signal`](crate::powertrain::signal)):
//!
//! | dir | port | kind | meaning |
//! |---|---|---|---|
//! | → | `demand_w` | power_w | wheel power demand \[W\] (negative: braking) |
//! | → | `speed_mps` | speed_mps | vehicle speed \[m/s\] |
//! | → | `soc` | soc | battery state of charge [-] |
//! | → | `max_discharge_w` | power_w | battery terminal discharge limit \[W\], ≥ 0 |
//! | → | `max_charge_w` | power_w | battery terminal charge limit \[W\], ≥ 0 (a magnitude) |
//! | → | `aux_w` | power_w | aux load drawn from the battery \[W\] |
//! | → | `inhibit` | flag | engine inhibit |
//! | ← | `motor_w` | power_w | motor shaft power request \[W\] (negative: generating) |
//! | ← | `brake_w` | power_w | friction brake power at the wheel \[W\], ≥ 0 |
//! | ← | `engine_w` | power_w | engine shaft power request \[W\], ≥ 0 |
//! | ← | `engine_on` | flag | engine running |
//!
//! Inputs are held. On any input the block recomputes [`Controller::split`] at once and emits
//! the outputs whose value changed (σ = 0, then passive). Receivers are assumed to start from
//! `0 W` / `false`, so at t = 0 only outputs that differ from that are emitted (the engine-on
//! flag of [`Strategy::Conventional`]). The only internal event besides these zero-delay
//! emissions is the end of the engine's minimum on-time ([`Strategy::ParallelSplit`]) when that
//! alone kept the engine running: the block wakes up then and recomputes.
//!
//! # Limits
//!
//! The battery reports *terminal* limits; the battery's terminal power is
//! `P_bat = P_dc,motor − P_gen + P_aux` (Battery: `load − source + aux`). So
//!
//! * motoring: `P_dc,motor ≤ max_discharge − aux + P_gen` (P_gen: generator output, series only);
//!   `P_ac = η_inv·P_dc`, shaft via [`ElectricMachine::mech_power_for_electrical`](crate::powertrain::physics::machine::ElectricMachine::mech_power_for_electrical);
//! * generating (regen or parallel charging): `|P_dc,motor| ≤ max_charge + aux − P_gen`;
//!   `|P_ac| = |P_dc|/η_inv`, `|P_shaft| = |P_ac|/η_regen`;
//! * both clamped to the motor's `max_power_w`; wheel ↔ shaft through the driveline:
//!   `P_shaft = P_wheel/η_d` motoring, `P_shaft = P_wheel·η_d` regenerating.
//!
//! A traction demand that cannot be met is simply not requested (the vehicle gets less; the
//! missing wheel power is reported as `shortfall_w`); a braking demand not covered by regen goes
//! to `brake_w`. Regeneration (negative motor power from braking) only happens at speeds
//! strictly above `regen_min_speed_mps` and the Wheels' `v_min_mps`
//! ([`ControllerContext::wheels_v_min_mps`]) — so does engine-driven generating, except in
//! [`Strategy::GreedyBuffers`], whose running engine charges through the motor at standstill too —
//! and is capped at [`REGEN_TRACTION_MARGIN`] × the tyre force limit × the speed
//! ([`ControllerContext::traction_limit_n`]): beyond either the Wheels cannot give up the power
//! (the ledger's `regen_shortfall`). The Wheels emit a state event at `v_min`, at the stop and
//! when a regenerating power reaches the traction limit, so the block re-plans at once.
//!
//! # Strategies
//!
//! See [`Strategy`] for each rule set.

mod bev;
mod candidate;
mod context;
mod conventional;
mod decision;
mod ecms;
mod greedy;
mod parallel;
mod params;
mod replay;
mod series;
#[cfg(test)]
mod tests;

use crate::block_ports;
use crate::devs::{Atomic, Bag, Duration, ModelError, OutPort, Outbox, PortDecl, Time};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::signal::{Msg, FLAG, POWER_W, SOC, SPEED_MPS};
use crate::powertrain::vehicle::Vehicle;

use super::memo::Memo;

pub use candidate::{Budget, Candidate, Layout};
pub use context::{ControllerContext, REGEN_TRACTION_MARGIN};
pub use decision::{ControlState, Inputs, Mode, Requests};
pub use params::{
    ControllerError, ControllerParams, FuelCutOff, SpeedBuffer, StartStop, Strategy,
    MAX_CANDIDATES, MIN_CANDIDATES,
};
pub use replay::{EngineSchedule, ScheduleError};

use decision::Situation;

/// An engine-planning strategy (`Ecms`, `AdaptiveEcms`, `Replay`) in a topology without an
/// Engine or a Motor.
#[derive(Debug, thiserror::Error)]
#[error(
    "strategy: Ecms, AdaptiveEcms and Replay plan an engine and a motor; this topology lacks one"
)]
pub struct NeedsEngineAndMotor;

/// The Controller block.
#[derive(Clone, Debug)]
pub struct Controller {
    params: ControllerParams,
    ctx: ControllerContext,
    inputs: Inputs,
    state: ControlState,
    last: Requests,
    /// Values receivers hold once `pending` is sent: motor, brake, engine, engine on.
    emitted: (f64, f64, f64, bool),
    pending: Vec<(OutPort, Msg)>,
    now: Time,
    wake_at: Option<Time>,
    /// [`ControllerContext::motoring_cap_w`] and `generating_cap_w` for the last DC budget:
    /// the motor-map inversion runs once per battery-limit change, not per recompute.
    motoring_cap: Memo<1>,
    generating_cap: Memo<1>,
    /// [`Strategy::Replay`]'s schedule (none: engine off).
    schedule: Option<std::sync::Arc<EngineSchedule>>,
}

block_ports!(Controller {
    inputs: [
        /// Input `demand_w`: wheel power demand \[W\] (negative: braking).
        DEMAND_W: "demand_w", POWER_W, Need::Required;
        /// Input `speed_mps`: vehicle speed \[m/s\].
        SPEED_MPS: "speed_mps", SPEED_MPS;
        /// Input `soc`: battery state of charge [-].
        SOC: "soc", SOC;
        /// Input `max_discharge_w`: battery terminal discharge limit \[W\], ≥ 0.
        MAX_DISCHARGE_W: "max_discharge_w", POWER_W;
        /// Input `max_charge_w`: battery terminal charge limit \[W\], ≥ 0 (a magnitude).
        MAX_CHARGE_W: "max_charge_w", POWER_W;
        /// Input `aux_w`: aux load drawn from the battery \[W\].
        AUX_W: "aux_w", POWER_W;
        /// Input `inhibit`: engine inhibit.
        INHIBIT: "inhibit", FLAG;
    ]
    outputs: [
        /// Output `motor_w`: motor shaft power request \[W\] (negative: generating).
        MOTOR_W: "motor_w", POWER_W, crate::devs::Arity::One;
        /// Output `brake_w`: friction brake power at the wheel \[W\], ≥ 0.
        BRAKE_W: "brake_w", POWER_W, crate::devs::Arity::One;
        /// Output `engine_w`: engine shaft power request \[W\], ≥ 0.
        ENGINE_W: "engine_w", POWER_W, crate::devs::Arity::One;
        /// Output `engine_on`: engine running.
        ENGINE_ON: "engine_on", FLAG;
    ]
});

impl Controller {
    /// A controller with a default (ideal) context; validates `params`.
    pub fn new(params: ControllerParams) -> Result<Self, ControllerError> {
        params.validate()?;
        let mut c = Controller {
            params,
            ctx: ControllerContext::default(),
            inputs: Inputs::default(),
            state: ControlState::default(),
            last: Requests::default(),
            emitted: (0.0, 0.0, 0.0, false),
            pending: Vec::with_capacity(4),
            now: Time::ZERO,
            wake_at: None,
            motoring_cap: Memo::new(),
            generating_cap: Memo::new(),
            schedule: None,
        };
        c.recompute();
        Ok(c)
    }

    /// Sets the powertrain context (before the simulation is built); validates it.
    pub fn set_context(&mut self, ctx: ControllerContext) -> Result<(), ControllerError> {
        ctx.validate()?;
        self.ctx = ctx;
        self.motoring_cap = Memo::new();
        self.generating_cap = Memo::new();
        self.recompute();
        Ok(())
    }

    /// Sets [`Strategy::Replay`]'s engine schedule (the block built from a topology reads its
    /// `file`; without one the replayed engine stays off).
    pub fn set_schedule(&mut self, schedule: std::sync::Arc<EngineSchedule>) {
        self.schedule = Some(schedule);
        self.recompute();
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The context.
    pub fn context(&self) -> &ControllerContext {
        &self.ctx
    }

    /// The held inputs.
    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// The latest decision.
    pub fn requests(&self) -> &Requests {
        &self.last
    }

    /// [`ControllerContext::motoring_cap_w`], memoised.
    fn motoring_cap_w(&self, dc_w: f64) -> f64 {
        self.motoring_cap
            .get([dc_w], || self.ctx.motoring_cap_w(dc_w))
    }

    /// [`ControllerContext::generating_cap_w`], memoised.
    fn generating_cap_w(&self, dc_w: f64) -> f64 {
        self.generating_cap
            .get([dc_w], || self.ctx.generating_cap_w(dc_w))
    }

    /// Splits the demand for `inputs`, given the state of the last decision: the motor, brake
    /// and engine requests, the mode and the next state (see the module docs and [`Strategy`]).
    pub fn split(&self, inputs: &Inputs) -> Requests {
        let s = Situation::new(self, inputs);
        match &self.params.strategy {
            Strategy::Bev => bev::bev(&s),
            Strategy::Conventional => conventional::conventional(&s),
            Strategy::ConventionalStartStop {
                start_stop,
                fuel_cut_off,
            } => conventional::start_stop(&s, start_stop.as_ref(), fuel_cut_off.as_ref()),
            &Strategy::SeriesThermostat {
                soc_low,
                soc_high,
                engine_power_w,
            } => series::thermostat(&s, soc_low, soc_high, engine_power_w),
            &Strategy::PowerFollower {
                soc_target,
                gain_w_per_soc,
                min_power_w,
                max_power_w,
            } => series::power_follower(&s, soc_target, gain_w_per_soc, min_power_w, max_power_w),
            &Strategy::ParallelSplit {
                engine_on_power_w,
                soc_low,
                soc_high,
                charge_power_w,
                engine_min_power_w,
                engine_min_on_s,
                engine_forced_on_speed_mps,
            } => parallel::parallel_split(
                &s,
                &parallel::Split {
                    engine_on_power_w,
                    soc_low,
                    soc_high,
                    charge_power_w,
                    engine_min_power_w,
                    engine_min_on_s,
                    engine_forced_on_speed_mps,
                },
            ),
            &Strategy::GreedyBuffers {
                engine_on_power_w,
                engine_power_w,
                engine_min_on_s,
                engine_forced_on_speed_mps,
                soc_fc_on_buffer_speed_mps,
                soc_fc_on_buffer_coeff,
                soc_disch_buffer,
                soc_regen_buffer,
            } => greedy::greedy_buffers(
                &s,
                &greedy::Greedy {
                    engine_on_power_w,
                    engine_power_w,
                    engine_min_on_s,
                    engine_forced_on_speed_mps,
                    buffer_speed_mps: soc_fc_on_buffer_speed_mps,
                    buffer_coeff: soc_fc_on_buffer_coeff,
                    disch_buffer: soc_disch_buffer,
                    regen_buffer: soc_regen_buffer,
                },
            ),
            &Strategy::Ecms {
                equivalence,
                candidates,
            } => ecms::ecms(&s, equivalence, candidates),
            &Strategy::AdaptiveEcms {
                equivalence,
                soc_target,
                gain_p,
                gain_i,
                candidates,
            } => ecms::adaptive_ecms(
                &s,
                &ecms::Adaptive {
                    equivalence,
                    soc_target,
                    gain_p,
                    gain_i,
                    candidates,
                },
            ),
            Strategy::Replay { .. } => replay::replay(&s, self.schedule.as_deref()),
        }
    }

    /// Decides for the held inputs at `now`, queueing the outputs that changed.
    fn recompute(&mut self) {
        self.inputs.time_s = self.now.as_secs();
        let r = self.split(&self.inputs);
        // Normalise −0.0 so that a sign of zero never counts as a change.
        let (m, b, e) = (r.motor_w + 0.0, r.brake_w + 0.0, r.engine_w + 0.0);
        let queue = |p: OutPort, msg: Msg, pending: &mut Vec<(OutPort, Msg)>| {
            pending.retain(|(q, _)| *q != p);
            pending.push((p, msg));
        };
        if m != self.emitted.0 {
            queue(Self::MOTOR_W, Msg::Value(m), &mut self.pending);
        }
        if b != self.emitted.1 {
            queue(Self::BRAKE_W, Msg::Value(b), &mut self.pending);
        }
        if e != self.emitted.2 {
            queue(Self::ENGINE_W, Msg::Value(e), &mut self.pending);
        }
        if r.engine_on != self.emitted.3 {
            queue(Self::ENGINE_ON, Msg::Flag(r.engine_on), &mut self.pending);
        }
        self.pending.sort_by_key(|(p, _)| *p);
        self.emitted = (m, b, e, r.engine_on);
        self.wake_at = r
            .wake_at_s
            .and_then(|w| Time::from_secs(w).ok())
            .filter(|&w| w > self.now);
        self.state = r.state;
        self.last = r;
    }
}

impl Atomic for Controller {
    type Msg = Msg;
    /// A zero-delay responder: answered within the step of its input.
    fn combinational(&self) -> bool {
        true
    }

    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }

    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }

    fn ta(&self) -> Duration {
        if !self.pending.is_empty() {
            Duration::ZERO
        } else if let Some(w) = self.wake_at {
            w - self.now
        } else {
            Duration::INFINITY
        }
    }

    fn delta_int(&mut self) -> Result<(), ModelError> {
        if !self.pending.is_empty() {
            self.pending.clear();
        } else if let Some(w) = self.wake_at.take() {
            self.now = w;
            self.recompute();
        }
        Ok(())
    }

    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.now = self.now + e;
        for (p, msg) in bag.iter() {
            let i = &mut self.inputs;
            match (p, msg) {
                (Self::DEMAND_W, Msg::Value(x)) => i.demand_w = *x,
                (Self::SPEED_MPS, Msg::Value(x)) => i.speed_mps = *x,
                (Self::SOC, Msg::Value(x)) => i.soc = *x,
                (Self::MAX_DISCHARGE_W, Msg::Value(x)) => i.max_discharge_w = *x,
                (Self::MAX_CHARGE_W, Msg::Value(x)) => i.max_charge_w = *x,
                (Self::AUX_W, Msg::Value(x)) => i.aux_w = *x,
                (Self::INHIBIT, Msg::Flag(f)) => i.inhibit = *f,
                _ => {}
            }
        }
        self.recompute();
        Ok(())
    }

    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        for (p, m) in &self.pending {
            out.send(*p, m.clone());
        }
    }
}

impl Block for Controller {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }

    /// The controller converts no energy: nothing to book.
    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}

    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        let r = &self.last;
        out.column("mode", r.mode.code());
        out.column("motor_w", r.motor_w);
        out.column("brake_w", r.brake_w);
        out.column("engine_w", r.engine_w);
        out.column("engine_on", if r.engine_on { 1.0 } else { 0.0 });
        out.column("shortfall_w", r.shortfall_w);
    }
}

impl BlockType for Controller {
    const NAME: &'static str = "Controller";
    type Params = ControllerParams;
    fn validate(params: &ControllerParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers its `regen_min_speed_mps` (the DP optimum plans regeneration with it).
    fn describe(params: &ControllerParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.regen_min_speed_mps, || {
            params.regen_min_speed_mps
        });
    }
    /// Plans with the context of its topology's vehicle ([`ControllerContext::for_vehicle`]).
    fn build(params: &ControllerParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        let mut c = Controller::new(params.clone()).map_err(BlockError::invalid)?;
        c.set_context(ControllerContext::for_vehicle(ctx.vehicle))
            .map_err(BlockError::invalid)?;
        let plans_engine = matches!(
            params.strategy,
            Strategy::Ecms { .. } | Strategy::AdaptiveEcms { .. } | Strategy::Replay { .. }
        );
        if plans_engine && (ctx.vehicle.engine.is_none() || c.ctx.motor.is_none()) {
            return Err(BlockError::invalid(NeedsEngineAndMotor));
        }
        if let Strategy::Replay { file } = &params.strategy {
            let path = ctx.resolve(file);
            let schedule = EngineSchedule::load(&path).map_err(BlockError::invalid)?;
            c.set_schedule(std::sync::Arc::new(schedule));
        }
        Ok(c)
    }
}
