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
//!   `P_ac = η_inv·P_dc`, shaft via [`ElectricMachine::mech_power_for_electrical`];
//! * generating (regen or parallel charging): `|P_dc,motor| ≤ max_charge + aux − P_gen`;
//!   `|P_ac| = |P_dc|/η_inv`, `|P_shaft| = |P_ac|/η_regen`;
//! * both clamped to the motor's `max_power_w`; wheel ↔ shaft through the driveline:
//!   `P_shaft = P_wheel/η_d` motoring, `P_shaft = P_wheel·η_d` regenerating.
//!
//! A traction demand that cannot be met is simply not requested (the vehicle gets less; the
//! missing wheel power is reported as `shortfall_w`); a braking demand not covered by regen goes
//! to `brake_w`. Regeneration (any negative motor power) only happens at speeds strictly above
//! `regen_min_speed_mps` and the Wheels' `v_min_mps` ([`ControllerContext::wheels_v_min_mps`]),
//! and is capped at [`REGEN_TRACTION_MARGIN`] × the tyre force limit × the speed
//! ([`ControllerContext::traction_limit_n`]): beyond either the Wheels cannot give up the power
//! (the ledger's `regen_shortfall`). The Wheels emit a state event at `v_min`, at the stop and
//! when a regenerating power reaches the traction limit, so the block re-plans at once.
//!
//! # Strategies
//!
//! See [`Strategy`] for each rule set.

use serde::{Deserialize, Serialize};

use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};

use crate::powertrain::block::Block;
use crate::powertrain::blocks::memo::Memo;
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::{CombustionEngine, ElectricMachine};
use crate::powertrain::signal::{port, Msg, FLAG, POWER_W, SOC, SPEED_MPS};

/// An invalid controller parameter; `field` is the RON field path (`strategy.soc_low`).
pub type ControllerError = crate::powertrain::param::ParamError;

use crate::powertrain::param::{efficiency, fraction, non_negative, require};

fn default_regen_min_speed() -> f64 {
    0.5
}

/// The energy-management strategy. Powers in \[W\], SOC as a fraction [-] in 0..1.
///
/// In every strategy, braking (`demand_w < 0`) regenerates through the motor as far as the
/// motor, inverter and battery charge limits allow (above `regen_min_speed_mps`), the rest goes
/// to the friction brakes; the engine request is 0 while braking.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Strategy {
    /// Battery only: the motor takes the demand within the discharge and motor limits; the
    /// engine is never on.
    Bev,
    /// Engine only, always on (unless inhibited): `engine_w = demand/η_d` up to the engine's
    /// maximum; braking is all friction; the motor request is 0.
    Conventional,
    /// Series hybrid, the paper's schematic (engine → generator → bus; the motor drives the
    /// wheels as in [`Strategy::Bev`]). Thermostat: the engine turns on when `soc < soc_low` and
    /// runs at `engine_power_w` (clamped to its maximum) until `soc ≥ soc_high`. The generator
    /// output adds to the power available to the motor; it is cut back when the battery could
    /// not absorb it (charge limit), regen taking priority.
    SeriesThermostat {
        /// SOC [-] below which the engine turns on.
        soc_low: f64,
        /// SOC [-] at or above which it turns off (> `soc_low`).
        soc_high: f64,
        /// Engine shaft power while on \[W\], ≥ 0 (its chosen operating point).
        engine_power_w: f64,
    },
    /// Series hybrid, power follower: the engine is always on (unless inhibited) and supplies
    /// the bus — the DC power the motor needs for the traction demand (clamped to the motor
    /// maximum) plus aux — corrected by `gain_w_per_soc·(soc_target − soc)`, converted to shaft
    /// power through the generator and clamped to `[min_power_w, max_power_w]` (and the engine
    /// maximum). The correction is 0 until a SOC has been received. As in the thermostat, the
    /// generator output is cut back to respect the battery charge limit.
    PowerFollower {
        /// SOC [-] the correction steers to.
        soc_target: f64,
        /// Correction gain \[W per unit SOC\], ≥ 0 (e.g. 1e5: 1 kW per 1 % SOC).
        gain_w_per_soc: f64,
        /// Minimum engine shaft power while on \[W\], ≥ 0.
        min_power_w: f64,
        /// Maximum engine shaft power \[W\], ≥ `min_power_w`.
        max_power_w: f64,
    },
    /// Parallel hybrid (eq. 3, `P_total = P_ICE + P_EM`, both to the wheels), a rule set inspired
    /// by FASTSim's RGWDB control. With `S = demand/η_d` the shaft demand:
    ///
    /// * **Engine on** (unless inhibited) when any of: `demand > engine_on_power_w`; the motor
    ///   cannot meet `S` alone (discharge or motor limit); charge mode (`soc < soc_low`, kept until
    ///   `soc ≥ soc_high`); `speed ≥ engine_forced_on_speed_mps`; or it turned on less than
    ///   `engine_min_on_s` ago.
    /// * **Engine on, traction**: the engine targets `max(S + charge, engine_min_power_w)`
    ///   (clamped to its maximum), with `charge = charge_power_w` in charge mode, else 0; the
    ///   motor takes `S − target`: positive = assist (within the discharge and motor limits),
    ///   negative = generating (within the charge and motor limits, above
    ///   `regen_min_speed_mps`). When the motor cannot absorb the surplus the engine is turned
    ///   down, so the wheels get exactly the demand; when the motor cannot assist enough the
    ///   vehicle gets less.
    /// * **Engine on, braking**: engine at 0 (idling), motor regenerates, rest friction.
    /// * **Engine off**: as [`Strategy::Bev`].
    ParallelSplit {
        /// Wheel demand \[W\] above which the engine turns on, ≥ 0.
        engine_on_power_w: f64,
        /// SOC [-] below which the charge mode starts.
        soc_low: f64,
        /// SOC [-] at or above which the charge mode ends (> `soc_low`).
        soc_high: f64,
        /// Extra engine shaft power \[W\] sent through the motor as generator in charge mode, ≥ 0.
        charge_power_w: f64,
        /// Minimum engine shaft power while on \[W\], ≥ 0 (FASTSim runs at ≥ its most efficient
        /// power, the excess charging the battery); default 0.
        #[serde(default)]
        engine_min_power_w: f64,
        /// Minimum engine on-time \[s\], ≥ 0 (Prius RGWDB: 5 s); default 0.
        #[serde(default)]
        engine_min_on_s: f64,
        /// Speed \[m/s\] at or above which the engine is forced on (Prius RGWDB: 37.998);
        /// default none.
        #[serde(default)]
        engine_forced_on_speed_mps: Option<f64>,
    },
}

/// Controller parameters.
///
/// ```
/// use evdevs::powertrain::controller::{ControllerParams, Strategy};
/// let p: ControllerParams = ron::from_str(
///     "(strategy: SeriesThermostat(soc_low: 0.3, soc_high: 0.8, engine_power_w: 30000.0))",
/// )?;
/// p.validate()?;
/// assert_eq!(p.regen_min_speed_mps, 0.5);
/// assert!(matches!(p.strategy, Strategy::SeriesThermostat { .. }));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// The energy-management strategy.
    pub strategy: Strategy,
    /// Speed \[m/s\] at or below which the motor does not generate (all braking is friction),
    /// ≥ 0; default 0.5.
    #[serde(default = "default_regen_min_speed")]
    pub regen_min_speed_mps: f64,
}

impl ControllerParams {
    /// Parameters with the default `regen_min_speed_mps`.
    pub fn new(strategy: Strategy) -> Self {
        ControllerParams {
            strategy,
            regen_min_speed_mps: default_regen_min_speed(),
        }
    }

    /// Checks the parameters, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        non_negative("regen_min_speed_mps", self.regen_min_speed_mps)?;
        match &self.strategy {
            Strategy::Bev | Strategy::Conventional => {}
            Strategy::SeriesThermostat {
                soc_low,
                soc_high,
                engine_power_w,
            } => {
                fraction("strategy.soc_low", *soc_low)?;
                fraction("strategy.soc_high", *soc_high)?;
                require(
                    "strategy.soc_high",
                    *soc_high,
                    soc_high > soc_low,
                    "must be > soc_low",
                )?;
                non_negative("strategy.engine_power_w", *engine_power_w)?;
            }
            Strategy::PowerFollower {
                soc_target,
                gain_w_per_soc,
                min_power_w,
                max_power_w,
            } => {
                fraction("strategy.soc_target", *soc_target)?;
                non_negative("strategy.gain_w_per_soc", *gain_w_per_soc)?;
                non_negative("strategy.min_power_w", *min_power_w)?;
                non_negative("strategy.max_power_w", *max_power_w)?;
                require(
                    "strategy.max_power_w",
                    *max_power_w,
                    max_power_w >= min_power_w,
                    "must be ≥ min_power_w",
                )?;
            }
            Strategy::ParallelSplit {
                engine_on_power_w,
                soc_low,
                soc_high,
                charge_power_w,
                engine_min_power_w,
                engine_min_on_s,
                engine_forced_on_speed_mps,
            } => {
                non_negative("strategy.engine_on_power_w", *engine_on_power_w)?;
                fraction("strategy.soc_low", *soc_low)?;
                fraction("strategy.soc_high", *soc_high)?;
                require(
                    "strategy.soc_high",
                    *soc_high,
                    soc_high > soc_low,
                    "must be > soc_low",
                )?;
                non_negative("strategy.charge_power_w", *charge_power_w)?;
                non_negative("strategy.engine_min_power_w", *engine_min_power_w)?;
                non_negative("strategy.engine_min_on_s", *engine_min_on_s)?;
                if let Some(v) = engine_forced_on_speed_mps {
                    non_negative("strategy.engine_forced_on_speed_mps", *v)?;
                }
            }
        }
        Ok(())
    }
}

/// What the controller knows about the rest of the powertrain, set by the topology loader with
/// [`Controller::set_context`]. Missing parts are ideal: no motor = lossless and unlimited, no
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
        }
    }
}

impl ControllerContext {
    /// Checks the efficiencies and machines, naming the field.
    pub fn validate(&self) -> Result<(), ControllerError> {
        efficiency("driveline_eff", self.driveline_eff)?;
        let f = self.traction_limit_n;
        if f.is_nan() || f <= 0.0 {
            return Err(ControllerError::Invalid {
                field: "traction_limit_n",
                value: f,
                requirement: "must be > 0 (∞: none)",
            });
        }
        non_negative("wheels_v_min_mps", self.wheels_v_min_mps)?;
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
                requirement: "must be a valid ElectricMachine",
            })?;
        }
        if let Some(e) = &self.engine {
            e.validate().map_err(|_| ControllerError::Invalid {
                field: "engine",
                value: e.max_power_w,
                requirement: "must be a valid CombustionEngine",
            })?;
        }
        Ok(())
    }

    fn eta_inv(&self) -> f64 {
        self.inverter_eff.unwrap_or(1.0)
    }

    fn eta_gen(&self) -> f64 {
        self.generator_eff.unwrap_or(1.0)
    }

    fn motor_max_w(&self) -> f64 {
        self.motor.as_ref().map_or(f64::INFINITY, |m| m.max_power_w)
    }

    fn engine_max_w(&self) -> f64 {
        self.engine
            .as_ref()
            .map_or(f64::INFINITY, |e| e.max_power_w)
    }

    /// Largest motoring shaft power \[W\] for a DC budget `dc_w` ≥ 0 at the inverter.
    fn motoring_cap_w(&self, dc_w: f64) -> f64 {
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
    fn generating_cap_w(&self, dc_w: f64) -> f64 {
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
    fn dc_for_shaft_w(&self, shaft_w: f64) -> f64 {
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
}

/// The held inputs, plus the time of the decision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// Wheel power demand \[W\] (negative: braking); default 0.
    pub demand_w: f64,
    /// Vehicle speed \[m/s\]; default 0.
    pub speed_mps: f64,
    /// Battery SOC [-]; NaN (the default) until received: no SOC-based decision changes.
    pub soc: f64,
    /// Battery terminal discharge limit \[W\]; default +∞ (none known).
    pub max_discharge_w: f64,
    /// Battery terminal charge limit \[W\] (magnitude); default +∞.
    pub max_charge_w: f64,
    /// Aux load drawn from the battery \[W\]; default 0.
    pub aux_w: f64,
    /// Engine inhibit; default false.
    pub inhibit: bool,
    /// Time of the decision \[s\] (the block sets it; used for the engine's minimum on-time).
    pub time_s: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            demand_w: 0.0,
            speed_mps: 0.0,
            soc: f64::NAN,
            max_discharge_w: f64::INFINITY,
            max_charge_w: f64::INFINITY,
            aux_w: 0.0,
            inhibit: false,
            time_s: 0.0,
        }
    }
}

/// The controller's memory between decisions.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ControlState {
    /// The engine is on.
    pub engine_on: bool,
    /// When it last turned on \[s\].
    pub engine_on_since_s: f64,
    /// SOC hysteresis: thermostat on / parallel charge mode.
    pub charging: bool,
}

/// The operating mode (probe column `mode`: its [`Mode::code`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Mode {
    /// Engine off, battery only (0).
    #[default]
    Electric,
    /// Engine on (1).
    Engine,
    /// Engine on because the SOC is low: thermostat on, parallel charge mode (2).
    Charging,
    /// The strategy wants the engine but it is inhibited (3).
    Inhibited,
}

impl Mode {
    /// Numeric code for the recorder.
    pub fn code(self) -> f64 {
        match self {
            Mode::Electric => 0.0,
            Mode::Engine => 1.0,
            Mode::Charging => 2.0,
            Mode::Inhibited => 3.0,
        }
    }
}

/// The result of a decision.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Requests {
    /// Motor shaft power request \[W\] (negative: generating).
    pub motor_w: f64,
    /// Friction brake power at the wheel \[W\], ≥ 0.
    pub brake_w: f64,
    /// Engine shaft power request \[W\], ≥ 0.
    pub engine_w: f64,
    /// Engine on.
    pub engine_on: bool,
    /// Operating mode.
    pub mode: Mode,
    /// Traction demand at the wheel that cannot be met within the limits \[W\], ≥ 0.
    pub shortfall_w: f64,
    /// The state after this decision.
    pub state: ControlState,
    /// When to decide again with unchanged inputs \[s\] (end of the minimum on-time).
    pub wake_at_s: Option<f64>,
}

/// The motor path's answer to a wheel demand.
struct Electric {
    motor_w: f64,
    brake_w: f64,
    shortfall_w: f64,
}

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
}

static INPUTS: [PortDecl; 7] = [
    port("demand_w", POWER_W),
    port("speed_mps", SPEED_MPS),
    port("soc", SOC),
    port("max_discharge_w", POWER_W),
    port("max_charge_w", POWER_W),
    port("aux_w", POWER_W),
    port("inhibit", FLAG),
];

static OUTPUTS: [PortDecl; 4] = [
    port("motor_w", POWER_W),
    port("brake_w", POWER_W),
    port("engine_w", POWER_W),
    port("engine_on", FLAG),
];

/// Time slack of the minimum on-time check \[s\].
const HOLD_SLACK_S: f64 = 1e-9;

fn nonneg_or_zero(v: f64) -> f64 {
    if v > 0.0 {
        v
    } else {
        0.0
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

impl Controller {
    /// Input `demand_w`.
    pub const DEMAND_W: InPort = InPort(0);
    /// Input `speed_mps`.
    pub const SPEED_MPS: InPort = InPort(1);
    /// Input `soc`.
    pub const SOC: InPort = InPort(2);
    /// Input `max_discharge_w`.
    pub const MAX_DISCHARGE_W: InPort = InPort(3);
    /// Input `max_charge_w`.
    pub const MAX_CHARGE_W: InPort = InPort(4);
    /// Input `aux_w`.
    pub const AUX_W: InPort = InPort(5);
    /// Input `inhibit`.
    pub const INHIBIT: InPort = InPort(6);
    /// Output `motor_w`.
    pub const MOTOR_W: OutPort = OutPort(0);
    /// Output `brake_w`.
    pub const BRAKE_W: OutPort = OutPort(1);
    /// Output `engine_w`.
    pub const ENGINE_W: OutPort = OutPort(2);
    /// Output `engine_on`.
    pub const ENGINE_ON: OutPort = OutPort(3);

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

    /// The motor path for wheel demand `d`: motoring with DC budget `dc_motoring_w`,
    /// regenerating with DC charge budget `dc_charging_w` (both already ≥ 0) and at most
    /// `regen_shaft_cap_w` ≥ 0 of regenerating shaft power (0: no regeneration; the tyre
    /// force and minimum-speed rules, [`Controller::split`]).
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

    fn electric(
        &self,
        d: f64,
        regen_shaft_cap_w: f64,
        dc_motoring_w: f64,
        dc_charging_w: f64,
    ) -> Electric {
        let eta_d = self.ctx.driveline_eff;
        if d >= 0.0 {
            let s = d / eta_d;
            let cap = self.motoring_cap_w(dc_motoring_w);
            let m = s.min(cap);
            Electric {
                motor_w: m,
                brake_w: 0.0,
                shortfall_w: nonneg_or_zero((s - m) * eta_d),
            }
        } else {
            let b = -d;
            if regen_shaft_cap_w.is_nan() || regen_shaft_cap_w <= 0.0 {
                return Electric {
                    motor_w: 0.0,
                    brake_w: b,
                    shortfall_w: 0.0,
                };
            }
            let cap = self.generating_cap_w(dc_charging_w).min(regen_shaft_cap_w);
            let want = b * eta_d;
            if want <= cap {
                Electric {
                    motor_w: -want,
                    brake_w: 0.0,
                    shortfall_w: 0.0,
                }
            } else {
                Electric {
                    motor_w: -cap,
                    brake_w: nonneg_or_zero(b - cap / eta_d),
                    shortfall_w: 0.0,
                }
            }
        }
    }

    /// Splits the demand for `inputs`, given the state of the last decision: the motor, brake
    /// and engine requests, the mode and the next state (see the module docs and [`Strategy`]).
    pub fn split(&self, inputs: &Inputs) -> Requests {
        let ctx = &self.ctx;
        let eta_d = ctx.driveline_eff;
        let d = finite_or_zero(inputs.demand_w);
        let v = finite_or_zero(inputs.speed_mps);
        let soc = inputs.soc;
        // Regeneration only above both minimum speeds, and within the tyre force at `v`
        // (P_shaft = η_d·P_wheel, |P_wheel| ≤ margin·F_limit·v).
        let regen_ok = v > self.params.regen_min_speed_mps.max(ctx.wheels_v_min_mps);
        let regen_cap = if regen_ok {
            eta_d * REGEN_TRACTION_MARGIN * ctx.traction_limit_n * v
        } else {
            0.0
        };
        let aux = finite_or_zero(inputs.aux_w);
        let max_dis = nonneg_or_zero(inputs.max_discharge_w);
        let max_chg = nonneg_or_zero(inputs.max_charge_w);
        let t = inputs.time_s;
        let prev = self.state;
        let hysteresis = |low: f64, high: f64| {
            if soc < low {
                true
            } else if soc >= high {
                false
            } else {
                prev.charging
            }
        };
        let turned = |on: bool| ControlState {
            engine_on: on,
            engine_on_since_s: if on && !prev.engine_on {
                t
            } else {
                prev.engine_on_since_s
            },
            charging: prev.charging,
        };
        let bev = |charging: bool, mode: Mode| {
            let e = self.electric(d, regen_cap, nonneg_or_zero(max_dis - aux), max_chg + aux);
            Requests {
                motor_w: e.motor_w,
                brake_w: e.brake_w,
                engine_w: 0.0,
                engine_on: false,
                mode,
                shortfall_w: e.shortfall_w,
                state: ControlState {
                    charging,
                    ..turned(false)
                },
                wake_at_s: None,
            }
        };
        // Series: motor path with the generator fed by `p_engine`, engine cut back to keep
        // the battery within its charge limit (regen first).
        let series = |on: bool, p_engine: f64, charging: bool, mode: Mode| {
            if !on {
                return bev(charging, mode);
            }
            let eta_g = ctx.eta_gen();
            let p_engine = p_engine.clamp(0.0, ctx.engine_max_w());
            let gen_wanted = eta_g * p_engine;
            let e = if d >= 0.0 {
                self.electric(
                    d,
                    regen_cap,
                    nonneg_or_zero(max_dis - aux + gen_wanted),
                    0.0,
                )
            } else {
                self.electric(d, regen_cap, 0.0, max_chg + aux)
            };
            let dc = ctx.dc_for_shaft_w(e.motor_w);
            let gen = gen_wanted.min(nonneg_or_zero(max_chg + aux + dc));
            let engine_w = if gen < gen_wanted {
                gen / eta_g
            } else {
                p_engine
            };
            Requests {
                motor_w: e.motor_w,
                brake_w: e.brake_w,
                engine_w,
                engine_on: true,
                mode,
                shortfall_w: e.shortfall_w,
                state: ControlState {
                    charging,
                    ..turned(true)
                },
                wake_at_s: None,
            }
        };
        match &self.params.strategy {
            Strategy::Bev => bev(false, Mode::Electric),
            Strategy::Conventional => {
                let on = !inputs.inhibit;
                let (engine_w, brake_w, shortfall_w) = if d >= 0.0 {
                    let s = d / eta_d;
                    let p = if on { s.min(ctx.engine_max_w()) } else { 0.0 };
                    (p, 0.0, nonneg_or_zero((s - p) * eta_d))
                } else {
                    (0.0, -d, 0.0)
                };
                Requests {
                    motor_w: 0.0,
                    brake_w,
                    engine_w,
                    engine_on: on,
                    mode: if on { Mode::Engine } else { Mode::Inhibited },
                    shortfall_w,
                    state: turned(on),
                    wake_at_s: None,
                }
            }
            Strategy::SeriesThermostat {
                soc_low,
                soc_high,
                engine_power_w,
            } => {
                let charging = hysteresis(*soc_low, *soc_high);
                let on = charging && !inputs.inhibit;
                let mode = match (charging, on) {
                    (_, true) => Mode::Charging,
                    (true, false) => Mode::Inhibited,
                    _ => Mode::Electric,
                };
                series(on, *engine_power_w, charging, mode)
            }
            Strategy::PowerFollower {
                soc_target,
                gain_w_per_soc,
                min_power_w,
                max_power_w,
            } => {
                let on = !inputs.inhibit;
                let s = (nonneg_or_zero(d) / eta_d).min(ctx.motor_max_w());
                let bus = nonneg_or_zero(ctx.dc_for_shaft_w(s)) + aux;
                let correction = if soc.is_finite() {
                    gain_w_per_soc * (soc_target - soc)
                } else {
                    0.0
                };
                let p = ((bus + correction) / ctx.eta_gen()).clamp(*min_power_w, *max_power_w);
                let mode = if on { Mode::Engine } else { Mode::Inhibited };
                series(on, p, false, mode)
            }
            Strategy::ParallelSplit {
                engine_on_power_w,
                soc_low,
                soc_high,
                charge_power_w,
                engine_min_power_w,
                engine_min_on_s,
                engine_forced_on_speed_mps,
            } => {
                let charging = hysteresis(*soc_low, *soc_high);
                let s = nonneg_or_zero(d) / eta_d;
                let assist_cap = self.motoring_cap_w(nonneg_or_zero(max_dis - aux));
                let want_on = d > *engine_on_power_w
                    || s > assist_cap
                    || charging
                    || engine_forced_on_speed_mps.is_some_and(|vf| v >= vf);
                // 1 ns slack: the block wakes at the end of the on-time rounded to the kernel's
                // picosecond ticks, and must then see the hold as over.
                let held =
                    prev.engine_on && t < prev.engine_on_since_s + engine_min_on_s - HOLD_SLACK_S;
                let on = !inputs.inhibit && (want_on || held);
                if !on {
                    let mode = if want_on || held {
                        Mode::Inhibited
                    } else {
                        Mode::Electric
                    };
                    return bev(charging, mode);
                }
                let state = ControlState {
                    charging,
                    ..turned(true)
                };
                let wake_at_s = (!want_on).then(|| state.engine_on_since_s + engine_min_on_s);
                let mode = if charging {
                    Mode::Charging
                } else {
                    Mode::Engine
                };
                if d < 0.0 {
                    let e = self.electric(d, regen_cap, 0.0, max_chg + aux);
                    return Requests {
                        motor_w: e.motor_w,
                        brake_w: e.brake_w,
                        engine_w: 0.0,
                        engine_on: true,
                        mode,
                        shortfall_w: 0.0,
                        state,
                        wake_at_s,
                    };
                }
                let gen_cap = if regen_ok {
                    self.generating_cap_w(max_chg + aux)
                } else {
                    0.0
                };
                let charge = if charging { *charge_power_w } else { 0.0 };
                let target = (s + charge)
                    .max(*engine_min_power_w)
                    .min(ctx.engine_max_w());
                let motor_w = (s - target).clamp(-gen_cap, assist_cap);
                let engine_w = target.min(s - motor_w).max(0.0);
                Requests {
                    motor_w,
                    brake_w: 0.0,
                    engine_w,
                    engine_on: true,
                    mode,
                    shortfall_w: nonneg_or_zero((s - motor_w - engine_w) * eta_d),
                    state,
                    wake_at_s,
                }
            }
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

    fn input_ports(&self) -> &[PortDecl] {
        &INPUTS
    }

    fn output_ports(&self) -> &[PortDecl] {
        &OUTPUTS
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
    /// The controller converts no energy: nothing to book.
    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}

    fn probe(&self, _t: Time, out: &mut Vec<(&'static str, f64)>) {
        let r = &self.last;
        out.push(("mode", r.mode.code()));
        out.push(("motor_w", r.motor_w));
        out.push(("brake_w", r.brake_w));
        out.push(("engine_w", r.engine_w));
        out.push(("engine_on", if r.engine_on { 1.0 } else { 0.0 }));
        out.push(("shortfall_w", r.shortfall_w));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devs::{Coupled, Simulation};
    use crate::powertrain::map::EfficiencyMap;
    use approx::assert_relative_eq;

    const ETA_M: f64 = 0.9;
    const ETA_R: f64 = 0.8;
    const P_M: f64 = 50e3;
    const ETA_I: f64 = 0.95;
    const ETA_D: f64 = 0.98;
    const ETA_G: f64 = 0.9;
    const P_E: f64 = 60e3;
    const REL: f64 = 1e-12;

    fn ctx() -> ControllerContext {
        ControllerContext {
            driveline_eff: ETA_D,
            motor: Some(ElectricMachine {
                max_power_w: P_M,
                efficiency: EfficiencyMap::constant(ETA_M).unwrap(),
                regen_efficiency: Some(ETA_R),
                torque_limit: None,
            }),
            inverter_eff: Some(ETA_I),
            generator_eff: Some(ETA_G),
            engine: Some(CombustionEngine {
                max_power_w: P_E,
                efficiency: EfficiencyMap::constant(0.3).unwrap(),
                idle_fuel_w: 500.0,
                fuel_lhv_j_per_kg: 43e6,
                fuel_density_kg_per_l: 0.745,
            }),
            ..ControllerContext::default()
        }
    }

    fn ctl(s: Strategy) -> Controller {
        let mut c = Controller::new(ControllerParams::new(s)).unwrap();
        c.set_context(ctx()).unwrap();
        c
    }

    fn inp(d: f64, v: f64) -> Inputs {
        Inputs {
            demand_w: d,
            speed_mps: v,
            soc: 0.6,
            ..Inputs::default()
        }
    }

    /// One decision, keeping the state (as the block does).
    fn step(c: &mut Controller, i: Inputs) -> Requests {
        let r = c.split(&i);
        c.state = r.state;
        c.last = r;
        r
    }

    /// Battery terminal power `load − source + aux` implied by `r`.
    fn terminal(c: &Controller, r: &Requests, aux: f64, series: bool) -> f64 {
        let gen = if series { ETA_G * r.engine_w } else { 0.0 };
        c.ctx.dc_for_shaft_w(r.motor_w) + aux - gen
    }

    /// Wheel power the Wheels block makes of the shaft powers.
    fn wheel(r: &Requests, series: bool) -> f64 {
        let s = r.motor_w + if series { 0.0 } else { r.engine_w };
        if s >= 0.0 {
            s * ETA_D
        } else {
            s / ETA_D
        }
    }

    fn thermostat() -> Strategy {
        Strategy::SeriesThermostat {
            soc_low: 0.3,
            soc_high: 0.8,
            engine_power_w: 20e3,
        }
    }

    fn follower() -> Strategy {
        Strategy::PowerFollower {
            soc_target: 0.6,
            gain_w_per_soc: 1e5,
            min_power_w: 5e3,
            max_power_w: 40e3,
        }
    }

    fn parallel() -> Strategy {
        Strategy::ParallelSplit {
            engine_on_power_w: 15e3,
            soc_low: 0.4,
            soc_high: 0.6,
            charge_power_w: 5e3,
            engine_min_power_w: 8e3,
            engine_min_on_s: 5.0,
            engine_forced_on_speed_mps: Some(30.0),
        }
    }

    #[test]
    fn bev_motoring_within_and_at_the_limits() {
        let c = ctl(Strategy::Bev);
        let r = c.split(&inp(10e3, 10.0));
        assert_relative_eq!(r.motor_w, 10e3 / ETA_D, max_relative = REL);
        assert_eq!((r.brake_w, r.engine_w, r.engine_on), (0.0, 0.0, false));
        assert_eq!((r.mode, r.shortfall_w), (Mode::Electric, 0.0));
        assert_relative_eq!(wheel(&r, false), 10e3, max_relative = REL);

        // Discharge limit binding, aux taken off first.
        let i = Inputs {
            max_discharge_w: 10e3,
            aux_w: 1e3,
            ..inp(10e3, 10.0)
        };
        let r = c.split(&i);
        let cap = 9e3 * ETA_I * ETA_M;
        assert_relative_eq!(r.motor_w, cap, max_relative = REL);
        assert_relative_eq!(terminal(&c, &r, 1e3, false), 10e3, max_relative = REL);
        assert_relative_eq!(r.shortfall_w, 10e3 - cap * ETA_D, max_relative = REL);

        // Motor maximum binding.
        let r = c.split(&inp(80e3, 10.0));
        assert_eq!(r.motor_w, P_M);
        assert_relative_eq!(r.shortfall_w, 80e3 - P_M * ETA_D, max_relative = REL);

        // Aux above the discharge limit: nothing left for traction.
        let i = Inputs {
            max_discharge_w: 500.0,
            aux_w: 1e3,
            ..inp(10e3, 10.0)
        };
        let r = c.split(&i);
        assert_eq!((r.motor_w, r.shortfall_w), (0.0, 10e3));
    }

    #[test]
    fn bev_braking_regen_friction_and_limits() {
        let c = ctl(Strategy::Bev);
        // Full regen: exact, no friction.
        let r = c.split(&inp(-5e3, 10.0));
        assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
        assert_eq!(r.brake_w, 0.0);
        // Charge limit binding (aux adds to what the inverter may feed back).
        let i = Inputs {
            max_charge_w: 2e3,
            aux_w: 1e3,
            ..inp(-5e3, 10.0)
        };
        let r = c.split(&i);
        let shaft = 3e3 / ETA_I / ETA_R;
        assert_relative_eq!(r.motor_w, -shaft, max_relative = REL);
        assert_relative_eq!(r.brake_w, 5e3 - shaft / ETA_D, max_relative = REL);
        assert_relative_eq!(terminal(&c, &r, 1e3, false), -2e3, max_relative = REL);
        assert_relative_eq!(wheel(&r, false) - r.brake_w, -5e3, max_relative = REL);
        // Motor maximum binding.
        let r = c.split(&inp(-100e3, 20.0));
        assert_eq!(r.motor_w, -P_M);
        assert_relative_eq!(r.brake_w, 100e3 - P_M / ETA_D, max_relative = REL);
        // Battery full: all friction.
        let i = Inputs {
            max_charge_w: 0.0,
            ..inp(-5e3, 10.0)
        };
        assert_eq!(c.split(&i).brake_w, 5e3);
        assert_eq!(c.split(&i).motor_w, 0.0);
        // At or below the regen speed: all friction; just above: regen.
        let r = c.split(&inp(-5e3, 0.5));
        assert_eq!((r.motor_w, r.brake_w), (0.0, 5e3));
        assert!(c.split(&inp(-5e3, 0.51)).motor_w < 0.0);
        let mut p = ControllerParams::new(Strategy::Bev);
        p.regen_min_speed_mps = 2.0;
        let c2 = Controller::new(p).unwrap();
        assert_eq!(c2.split(&inp(-5e3, 1.5)).brake_w, 5e3);
        assert_eq!(c2.split(&inp(-5e3, 2.5)).motor_w, -5e3);
    }

    #[test]
    fn ideal_context_and_map_motor() {
        // No context: lossless, unlimited.
        let c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
        assert_eq!(c.split(&inp(1e3, 5.0)).motor_w, 1e3);
        assert_eq!(c.split(&inp(-1e3, 5.0)).motor_w, -1e3);
        let i = Inputs {
            max_discharge_w: 700.0,
            aux_w: 200.0,
            ..inp(1e3, 5.0)
        };
        assert_eq!(c.split(&i).motor_w, 500.0);
        // A map motor (Prius-like): the discharge-limited request lands on the limit.
        let mut cx = ctx();
        cx.motor = Some(ElectricMachine {
            max_power_w: 53e3,
            efficiency: EfficiencyMap::map(vec![0.0, 0.4, 1.0], vec![0.85, 0.94, 0.92]).unwrap(),
            regen_efficiency: None,
            torque_limit: None,
        });
        let mut c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
        c.set_context(cx).unwrap();
        for lim in [2e3, 7e3, 20e3, 40e3] {
            let i = Inputs {
                max_discharge_w: lim,
                aux_w: 1050.0,
                max_charge_w: lim,
                ..inp(60e3, 10.0)
            };
            let r = c.split(&i);
            assert_relative_eq!(terminal(&c, &r, 1050.0, false), lim, max_relative = 1e-9);
            let r = c.split(&Inputs {
                demand_w: -60e3,
                ..i
            });
            assert_relative_eq!(terminal(&c, &r, 1050.0, false), -lim, max_relative = 1e-9);
        }
    }

    #[test]
    fn conventional_engine_only() {
        let c = ctl(Strategy::Conventional);
        let r = c.split(&inp(10e3, 10.0));
        assert_relative_eq!(r.engine_w, 10e3 / ETA_D, max_relative = REL);
        assert_eq!((r.motor_w, r.brake_w, r.engine_on), (0.0, 0.0, true));
        assert_eq!(r.mode, Mode::Engine);
        let r = c.split(&inp(100e3, 10.0));
        assert_eq!(r.engine_w, P_E);
        assert_relative_eq!(r.shortfall_w, 100e3 - P_E * ETA_D, max_relative = REL);
        let r = c.split(&inp(-5e3, 10.0));
        assert_eq!(
            (r.engine_w, r.brake_w, r.motor_w, r.engine_on),
            (0.0, 5e3, 0.0, true)
        );
        let r = c.split(&Inputs {
            inhibit: true,
            ..inp(10e3, 10.0)
        });
        assert_eq!(
            (r.engine_w, r.engine_on, r.mode),
            (0.0, false, Mode::Inhibited)
        );
        assert_eq!(r.shortfall_w, 10e3);
        // At standstill with no demand the engine idles (on).
        assert!(c.split(&inp(0.0, 0.0)).engine_on);
    }

    #[test]
    fn thermostat_hysteresis_and_inhibit() {
        let mut c = ctl(thermostat());
        let at = |soc: f64| Inputs {
            soc,
            ..inp(0.0, 0.0)
        };
        let on = |c: &mut Controller, soc: f64| step(c, at(soc)).engine_on;
        assert!(!on(&mut c, 0.5));
        assert!(on(&mut c, 0.29));
        assert_eq!(c.last.mode, Mode::Charging);
        assert_eq!(c.last.engine_w, 20e3);
        assert!(on(&mut c, 0.5));
        assert!(on(&mut c, 0.79));
        assert!(!on(&mut c, 0.8));
        assert_eq!(c.last.mode, Mode::Electric);
        assert_eq!(c.last.engine_w, 0.0);
        assert!(!on(&mut c, 0.5));
        assert!(!on(&mut c, 0.3));
        assert!(on(&mut c, 0.29));
        // Unknown SOC changes nothing.
        assert!(on(&mut c, f64::NAN));
        // Inhibit: off, but the thermostat still wants it; back on when released.
        let r = step(
            &mut c,
            Inputs {
                inhibit: true,
                ..at(0.5)
            },
        );
        assert_eq!(
            (r.engine_on, r.engine_w, r.mode),
            (false, 0.0, Mode::Inhibited)
        );
        assert!(r.state.charging);
        assert!(on(&mut c, 0.5));
        // Operating point clamped to the engine maximum.
        let mut c = ctl(Strategy::SeriesThermostat {
            soc_low: 0.3,
            soc_high: 0.8,
            engine_power_w: 100e3,
        });
        assert_eq!(step(&mut c, at(0.1)).engine_w, P_E);
    }

    #[test]
    fn thermostat_generator_extends_discharge_and_respects_charge_limit() {
        let mut c = ctl(thermostat());
        step(
            &mut c,
            Inputs {
                soc: 0.2,
                ..inp(0.0, 0.0)
            },
        );
        // Generator output adds to the motor's budget.
        let i = Inputs {
            soc: 0.5,
            max_discharge_w: 5e3,
            aux_w: 1e3,
            ..inp(20e3, 10.0)
        };
        let r = step(&mut c, i);
        let dc = 5e3 - 1e3 + ETA_G * 20e3;
        assert_relative_eq!(r.motor_w, dc * ETA_I * ETA_M, max_relative = REL);
        assert_eq!((r.engine_w, r.engine_on), (20e3, true));
        assert_relative_eq!(terminal(&c, &r, 1e3, true), 5e3, max_relative = REL);
        // Standing still with a charge limit: the engine is turned down.
        let i = Inputs {
            soc: 0.5,
            max_charge_w: 5e3,
            aux_w: 1e3,
            ..inp(0.0, 0.0)
        };
        let r = step(&mut c, i);
        assert_relative_eq!(r.engine_w, 6e3 / ETA_G, max_relative = REL);
        assert_relative_eq!(terminal(&c, &r, 1e3, true), -5e3, max_relative = REL);
        // Braking: regen first, the engine gets what is left of the charge limit (nothing).
        let i = Inputs {
            soc: 0.5,
            max_charge_w: 5e3,
            aux_w: 1e3,
            ..inp(-10e3, 10.0)
        };
        let r = step(&mut c, i);
        let shaft = 6e3 / ETA_I / ETA_R;
        assert_relative_eq!(r.motor_w, -shaft, max_relative = REL);
        assert_relative_eq!(r.brake_w, 10e3 - shaft / ETA_D, max_relative = REL);
        assert!(r.engine_on);
        assert!(r.engine_w.abs() < 1e-9);
        assert_relative_eq!(terminal(&c, &r, 1e3, true), -5e3, max_relative = 1e-12);
        // Mild braking: regen fits, the engine gets the remainder.
        let i = Inputs {
            soc: 0.5,
            max_charge_w: 5e3,
            aux_w: 1e3,
            ..inp(-2e3, 10.0)
        };
        let r = step(&mut c, i);
        assert_relative_eq!(r.motor_w, -2e3 * ETA_D, max_relative = REL);
        assert_eq!(r.brake_w, 0.0);
        let gen = 6e3 - 2e3 * ETA_D * ETA_R * ETA_I;
        assert_relative_eq!(r.engine_w, gen / ETA_G, max_relative = 1e-12);
    }

    #[test]
    fn power_follower_follows_bus_with_soc_correction() {
        let c = ctl(follower());
        let d = 10e3;
        let s = d / ETA_D;
        let bus = s / ETA_M / ETA_I + 1e3;
        let at = |soc: f64, d: f64| Inputs {
            soc,
            aux_w: 1e3,
            ..inp(d, 10.0)
        };
        let r = c.split(&at(0.6, d));
        assert_relative_eq!(r.engine_w, bus / ETA_G, max_relative = REL);
        assert_relative_eq!(r.motor_w, s, max_relative = REL);
        assert_eq!((r.engine_on, r.mode), (true, Mode::Engine));
        // The bus is exactly balanced: the battery supplies nothing.
        assert!(terminal(&c, &r, 1e3, true).abs() < 1e-9);
        // Low SOC: more; high SOC: less, floored at min_power_w.
        let r = c.split(&at(0.5, d));
        assert_relative_eq!(r.engine_w, (bus + 1e4) / ETA_G, max_relative = REL);
        assert_eq!(c.split(&at(0.9, d)).engine_w, 5e3);
        // Capped at max_power_w.
        assert_eq!(c.split(&at(0.6, 45e3)).engine_w, 40e3);
        // Unknown SOC: no correction.
        let r = c.split(&at(f64::NAN, d));
        assert_relative_eq!(r.engine_w, bus / ETA_G, max_relative = REL);
        // Inhibited: the battery alone.
        let r = c.split(&Inputs {
            inhibit: true,
            ..at(0.6, d)
        });
        assert_eq!(
            (r.engine_on, r.engine_w, r.mode),
            (false, 0.0, Mode::Inhibited)
        );
        assert_relative_eq!(r.motor_w, s, max_relative = REL);
        // Braking: full regen, engine at its minimum; with a charge limit it is cut back.
        let r = c.split(&at(0.6, -5e3));
        assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
        assert_eq!(r.engine_w, 5e3);
        let r = c.split(&Inputs {
            max_charge_w: 4e3,
            ..at(0.6, -5e3)
        });
        let regen_dc = 5e3 * ETA_D * ETA_R * ETA_I;
        assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
        assert_relative_eq!(r.engine_w, (5e3 - regen_dc) / ETA_G, max_relative = 1e-12);
        assert_relative_eq!(terminal(&c, &r, 1e3, true), -4e3, max_relative = 1e-12);
    }

    #[test]
    fn parallel_ev_engine_assist_and_limits() {
        let mut c = ctl(parallel());
        let at = |d: f64, t: f64| Inputs {
            soc: 0.5,
            time_s: t,
            ..inp(d, 10.0)
        };
        // Below the threshold: EV.
        let r = step(&mut c, at(10e3, 0.0));
        assert_eq!(
            (r.engine_on, r.engine_w, r.mode),
            (false, 0.0, Mode::Electric)
        );
        assert_relative_eq!(r.motor_w, 10e3 / ETA_D, max_relative = REL);
        // Above: the engine takes the demand.
        let r = step(&mut c, at(20e3, 100.0));
        assert_eq!((r.engine_on, r.mode, r.motor_w), (true, Mode::Engine, 0.0));
        assert_relative_eq!(r.engine_w, 20e3 / ETA_D, max_relative = REL);
        assert_eq!(r.wake_at_s, None);
        assert_eq!(r.state.engine_on_since_s, 100.0);
        // Beyond the engine maximum: motor assist.
        let r = step(&mut c, at(70e3, 101.0));
        assert_eq!(r.engine_w, P_E);
        assert_relative_eq!(r.motor_w, 70e3 / ETA_D - P_E, max_relative = REL);
        assert_relative_eq!(wheel(&r, false), 70e3, max_relative = REL);
        // Beyond both: the vehicle gets less.
        let r = step(&mut c, at(110e3, 102.0));
        assert_eq!((r.engine_w, r.motor_w), (P_E, P_M));
        assert_relative_eq!(
            r.shortfall_w,
            110e3 - (P_E + P_M) * ETA_D,
            max_relative = REL
        );
        assert_eq!(r.state.engine_on_since_s, 100.0);
        // Discharge limit binds the assist.
        let r = step(
            &mut c,
            Inputs {
                max_discharge_w: 3e3,
                aux_w: 1e3,
                ..at(70e3, 103.0)
            },
        );
        assert_eq!(r.engine_w, P_E);
        assert_relative_eq!(r.motor_w, 2e3 * ETA_I * ETA_M, max_relative = REL);
        assert_relative_eq!(terminal(&c, &r, 1e3, false), 3e3, max_relative = REL);
    }

    #[test]
    fn parallel_min_on_time_min_power_and_charging_through_the_motor() {
        let mut c = ctl(parallel());
        let at = |d: f64, v: f64, t: f64| Inputs {
            soc: 0.5,
            time_s: t,
            ..inp(d, v)
        };
        assert!(step(&mut c, at(20e3, 10.0, 0.0)).engine_on);
        // Demand drops: held on for the minimum on-time at its minimum power, the excess
        // generating through the motor; a wake-up is due at the end of the on-time.
        let s = 5e3 / ETA_D;
        let r = step(&mut c, at(5e3, 10.0, 1.0));
        assert!(r.engine_on);
        assert_eq!(r.engine_w, 8e3);
        assert_relative_eq!(r.motor_w, s - 8e3, max_relative = REL);
        assert_relative_eq!(wheel(&r, false), 5e3, max_relative = REL);
        assert_eq!(r.wake_at_s, Some(5.0));
        // The charge limit restricts the surplus: the engine is turned down.
        let r = step(
            &mut c,
            Inputs {
                max_charge_w: 1e3,
                ..at(5e3, 10.0, 2.0)
            },
        );
        let gen = 1e3 / ETA_I / ETA_R;
        assert_relative_eq!(r.motor_w, -gen, max_relative = REL);
        assert_relative_eq!(r.engine_w, s + gen, max_relative = REL);
        assert_relative_eq!(terminal(&c, &r, 0.0, false), -1e3, max_relative = REL);
        // Below the regen speed the motor does not generate: the engine gives just the demand.
        let r = step(&mut c, at(5e3, 0.3, 3.0));
        assert_eq!(r.motor_w, 0.0);
        assert_relative_eq!(r.engine_w, s, max_relative = REL);
        // Braking while held: engine idles, motor regenerates.
        let r = step(&mut c, at(-5e3, 10.0, 4.0));
        assert!(r.engine_on);
        assert_eq!(r.engine_w, 0.0);
        assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
        // On-time over: off.
        let r = step(&mut c, at(5e3, 10.0, 5.0));
        assert_eq!((r.engine_on, r.engine_w, r.wake_at_s), (false, 0.0, None));
        assert_relative_eq!(r.motor_w, s, max_relative = REL);
        // Inhibit drops the hold at once.
        step(&mut c, at(20e3, 10.0, 10.0));
        let r = step(
            &mut c,
            Inputs {
                inhibit: true,
                ..at(5e3, 10.0, 11.0)
            },
        );
        assert_eq!((r.engine_on, r.mode), (false, Mode::Inhibited));
        assert!(!step(&mut c, at(5e3, 10.0, 12.0)).engine_on);
        // Inhibited while the demand calls for the engine: the battery alone.
        let r = step(
            &mut c,
            Inputs {
                inhibit: true,
                ..at(20e3, 10.0, 13.0)
            },
        );
        assert_eq!((r.engine_on, r.mode), (false, Mode::Inhibited));
        assert_relative_eq!(r.motor_w, 20e3 / ETA_D, max_relative = REL);
    }

    #[test]
    fn parallel_soc_hysteresis_forced_speed_and_ev_capacity() {
        let mut c = ctl(parallel());
        let at = |soc: f64, t: f64| Inputs {
            soc,
            time_s: t,
            ..inp(10e3, 10.0)
        };
        let s = 10e3 / ETA_D;
        assert!(!step(&mut c, at(0.45, 0.0)).engine_on);
        let r = step(&mut c, at(0.39, 10.0));
        assert_eq!((r.engine_on, r.mode), (true, Mode::Charging));
        assert_relative_eq!(r.engine_w, s + 5e3, max_relative = REL);
        assert_relative_eq!(r.motor_w, -5e3, max_relative = 1e-9);
        assert_relative_eq!(wheel(&r, false), 10e3, max_relative = REL);
        assert_eq!(step(&mut c, at(0.55, 20.0)).mode, Mode::Charging);
        let r = step(&mut c, at(0.6, 30.0));
        assert_eq!((r.engine_on, r.mode), (false, Mode::Electric));
        assert!(!step(&mut c, at(0.45, 40.0)).engine_on);
        // Forced on at high speed, even with a small demand (min power, excess charging).
        let r = step(
            &mut c,
            Inputs {
                speed_mps: 30.0,
                demand_w: 1e3,
                ..at(0.5, 50.0)
            },
        );
        assert!(r.engine_on);
        assert_eq!(r.engine_w, 8e3);
        // EV capacity exceeded (battery limit): engine on below the threshold.
        let mut c = ctl(parallel());
        let r = step(
            &mut c,
            Inputs {
                max_discharge_w: 5e3,
                aux_w: 1e3,
                ..at(0.5, 0.0)
            },
        );
        assert!(r.engine_on);
        assert_relative_eq!(r.engine_w, s, max_relative = REL);
        assert_eq!(r.motor_w, 0.0);
    }

    #[test]
    fn params_serde_and_validation() {
        let p: ControllerParams = ron::from_str("(strategy: Bev)").unwrap();
        assert_eq!(p, ControllerParams::new(Strategy::Bev));
        let p: ControllerParams = ron::from_str(
            "(strategy: ParallelSplit(engine_on_power_w: 15000.0, soc_low: 0.4, soc_high: 0.6, \
             charge_power_w: 5000.0, engine_min_on_s: 5.0, engine_forced_on_speed_mps: Some(38.0)), \
             regen_min_speed_mps: 1.0)",
        )
        .unwrap();
        p.validate().unwrap();
        assert!(matches!(
            p.strategy,
            Strategy::ParallelSplit {
                engine_min_power_w,
                engine_min_on_s,
                ..
            } if engine_min_power_w == 0.0 && engine_min_on_s == 5.0
        ));
        let j: ControllerParams = serde_json::from_str(
            r#"{"strategy": {"PowerFollower": {"soc_target": 0.6, "gain_w_per_soc": 1e5,
                "min_power_w": 0, "max_power_w": 5e4}}}"#,
        )
        .unwrap();
        j.validate().unwrap();
        let back: ControllerParams =
            serde_json::from_str(&serde_json::to_string(&j).unwrap()).unwrap();
        assert_eq!(back, j);
        let j: ControllerParams = serde_json::from_str(r#"{"strategy": "Conventional"}"#).unwrap();
        assert_eq!(j.strategy, Strategy::Conventional);
        // Unknown fields, at the top and inside a variant.
        assert!(ron::from_str::<ControllerParams>("(strategy: Bev, regen: 1.0)").is_err());
        assert!(ron::from_str::<ControllerParams>(
            "(strategy: SeriesThermostat(soc_low: 0.3, soc_high: 0.8, engine_power_w: 1.0, x: 1))"
        )
        .is_err());
        let field = |s: Strategy| match ControllerParams::new(s).validate() {
            Err(ControllerError::Invalid { field, .. }) => field,
            Ok(()) => "ok",
        };
        assert_eq!(field(thermostat()), "ok");
        assert_eq!(field(follower()), "ok");
        assert_eq!(field(parallel()), "ok");
        assert_eq!(
            field(Strategy::SeriesThermostat {
                soc_low: 0.8,
                soc_high: 0.8,
                engine_power_w: 1.0
            }),
            "strategy.soc_high"
        );
        assert_eq!(
            field(Strategy::SeriesThermostat {
                soc_low: -0.1,
                soc_high: 0.8,
                engine_power_w: 1.0
            }),
            "strategy.soc_low"
        );
        assert_eq!(
            field(Strategy::PowerFollower {
                soc_target: 0.5,
                gain_w_per_soc: 1.0,
                min_power_w: 2.0,
                max_power_w: 1.0
            }),
            "strategy.max_power_w"
        );
        assert_eq!(
            field(Strategy::ParallelSplit {
                engine_on_power_w: 1.0,
                soc_low: 0.4,
                soc_high: 0.6,
                charge_power_w: f64::NAN,
                engine_min_power_w: 0.0,
                engine_min_on_s: 0.0,
                engine_forced_on_speed_mps: None,
            }),
            "strategy.charge_power_w"
        );
        let mut p = ControllerParams::new(Strategy::Bev);
        p.regen_min_speed_mps = -1.0;
        assert!(Controller::new(p).is_err());
        let mut c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
        let bad = ControllerContext {
            driveline_eff: 0.0,
            ..ControllerContext::default()
        };
        assert!(matches!(
            c.set_context(bad),
            Err(ControllerError::Invalid {
                field: "driveline_eff",
                ..
            })
        ));
        let bad = ControllerContext {
            inverter_eff: Some(1.2),
            ..ControllerContext::default()
        };
        assert!(c.set_context(bad).is_err());
    }

    mod invariants {
        use super::*;
        use crate::powertrain::controller::Strategy;
        use proptest::prelude::*;

        fn strategy(k: u8) -> Strategy {
            match k % 5 {
                0 => Strategy::Bev,
                1 => Strategy::Conventional,
                2 => thermostat(),
                3 => follower(),
                _ => parallel(),
            }
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(2000))]
            #[test]
            fn requests_respect_limits_and_balance_the_wheel(
                k in 0u8..5,
                d in -120e3f64..120e3,
                v in 0.0f64..40.0,
                soc in 0.0f64..1.0,
                max_dis in prop_oneof![Just(f64::INFINITY), 0.0f64..100e3],
                max_chg in prop_oneof![Just(f64::INFINITY), 0.0f64..100e3],
                aux in 0.0f64..3e3,
                inhibit in any::<bool>(),
                prev_on in any::<bool>(),
                prev_charging in any::<bool>(),
                since in 0.0f64..10.0,
            ) {
                let s = strategy(k);
                let series = matches!(s, Strategy::SeriesThermostat { .. } | Strategy::PowerFollower { .. });
                let mut c = ctl(s);
                c.state = ControlState { engine_on: prev_on, engine_on_since_s: since, charging: prev_charging };
                let i = Inputs { demand_w: d, speed_mps: v, soc, max_discharge_w: max_dis,
                    max_charge_w: max_chg, aux_w: aux, inhibit, time_s: 10.0 };
                let r = c.split(&i);
                let tol = 1e-9 * (1.0 + d.abs());
                for x in [r.motor_w, r.brake_w, r.engine_w, r.shortfall_w] {
                    prop_assert!(x.is_finite());
                }
                prop_assert!(r.brake_w >= 0.0 && r.engine_w >= 0.0 && r.shortfall_w >= 0.0);
                prop_assert!(r.motor_w.abs() <= P_M && r.engine_w <= P_E);
                prop_assert!(r.engine_on || r.engine_w == 0.0);
                prop_assert!(!inhibit || !r.engine_on);
                if v <= 0.5 { prop_assert!(r.motor_w >= 0.0); }
                let w = wheel(&r, series);
                if d >= 0.0 {
                    prop_assert_eq!(r.brake_w, 0.0);
                    prop_assert!((w + r.shortfall_w - d).abs() <= tol, "{w} + {} vs {d}", r.shortfall_w);
                } else {
                    prop_assert_eq!(r.shortfall_w, 0.0);
                    prop_assert!((w - r.brake_w - d).abs() <= tol, "{w} - {} vs {d}", r.brake_w);
                }
                if !matches!(c.params.strategy, Strategy::Conventional) {
                    let p_bat = terminal(&c, &r, aux, series);
                    let tol_p = 1e-9 * (1.0 + p_bat.abs());
                    if r.motor_w > 0.0 {
                        prop_assert!(p_bat <= max_dis + tol_p, "{p_bat} > {max_dis}");
                    }
                    if r.motor_w < 0.0 || (series && r.engine_w > 0.0) {
                        prop_assert!(p_bat >= -max_chg - tol_p, "{p_bat} < -{max_chg}");
                    }
                }
            }
        }
    }

    // ---- the block in a simulation ------------------------------------------------------------

    const IN: [&str; 7] = [
        "demand_w",
        "speed_mps",
        "soc",
        "max_discharge_w",
        "max_charge_w",
        "aux_w",
        "inhibit",
    ];
    const OUT: [&str; 4] = ["motor_w", "brake_w", "engine_w", "engine_on"];

    fn sim(s: Strategy) -> Simulation<Msg> {
        let mut top = Coupled::new("top");
        for p in IN {
            top.add_input(p);
        }
        for p in OUT {
            top.add_output(p);
        }
        top.add_atomic("ctl", ctl(s));
        for p in IN {
            top.connect(p, format!("ctl.{p}"));
        }
        for p in OUT {
            top.connect(format!("ctl.{p}"), p);
        }
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        sim
    }

    fn t(s: f64) -> Time {
        Time::from_secs(s).unwrap()
    }

    fn outputs(sim: &mut Simulation<Msg>) -> Vec<(f64, &'static str, Msg)> {
        sim.take_outputs()
            .into_iter()
            .map(|e| (e.time.as_secs(), OUT[e.port as usize], e.value))
            .collect()
    }

    fn val(x: f64) -> Msg {
        Msg::Value(x)
    }

    #[test]
    fn block_emits_only_changed_outputs() {
        let mut s = sim(Strategy::Bev);
        s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
        s.inject_named(t(0.0), "demand_w", val(10e3)).unwrap();
        s.inject_named(t(1.0), "speed_mps", val(10.5)).unwrap();
        s.inject_named(t(2.0), "soc", val(0.5)).unwrap();
        s.inject_named(t(3.0), "demand_w", val(-5e3)).unwrap();
        s.inject_named(t(4.0), "max_charge_w", val(2e3)).unwrap();
        s.inject_named(t(5.0), "speed_mps", val(0.4)).unwrap();
        s.inject_named(t(6.0), "inhibit", Msg::Flag(true)).unwrap();
        s.inject_named(t(7.0), "demand_w", val(-5e3)).unwrap();
        s.run().unwrap();
        let shaft = 2e3 / ETA_I / ETA_R;
        let expect = [
            (0.0, "motor_w", 10e3 / ETA_D),
            (3.0, "motor_w", -5e3 * ETA_D),
            (4.0, "motor_w", -shaft),
            (4.0, "brake_w", 5e3 - shaft / ETA_D),
            (5.0, "motor_w", 0.0),
            (5.0, "brake_w", 5e3),
        ];
        let got = outputs(&mut s);
        assert_eq!(got.len(), expect.len(), "{got:?}");
        for ((tg, pg, mg), (te, pe, ve)) in got.iter().zip(expect) {
            assert_eq!((*tg, *pg), (te, pe));
            assert_relative_eq!(mg.value().unwrap(), ve, max_relative = REL);
        }
        let id = s.find_model("top.ctl").unwrap();
        let c = s.model::<Controller>(id).unwrap();
        assert_eq!(c.inputs().speed_mps, 0.4);
        assert!(c.inputs().inhibit);
        let mut probe = Vec::new();
        c.probe(t(7.0), &mut probe);
        assert_eq!(probe[0], ("mode", 0.0));
        assert_eq!(probe[2], ("brake_w", 5e3));
        let mut l = Ledger::default();
        c.ledger(t(7.0), &mut l);
        assert_eq!(l, Ledger::default());
        assert_eq!(s.stats().outputs, 6);
    }

    #[test]
    fn block_wakes_at_the_end_of_the_min_on_time() {
        let mut s = sim(parallel());
        s.inject_named(t(0.0), "soc", val(0.5)).unwrap();
        s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
        s.inject_named(t(0.0), "demand_w", val(20e3)).unwrap();
        s.inject_named(t(1.0), "demand_w", val(5e3)).unwrap();
        s.inject_named(t(2.5), "speed_mps", val(11.0)).unwrap();
        s.run().unwrap();
        let got = outputs(&mut s);
        let sd = 5e3 / ETA_D;
        let expect: Vec<(f64, &str, Msg)> = vec![
            (0.0, "engine_w", val(20e3 / ETA_D)),
            (0.0, "engine_on", Msg::Flag(true)),
            (1.0, "motor_w", val(sd - 8e3)),
            (1.0, "engine_w", val(8e3)),
            (5.0, "motor_w", val(sd)),
            (5.0, "engine_w", val(0.0)),
            (5.0, "engine_on", Msg::Flag(false)),
        ];
        assert_eq!(got.len(), expect.len(), "{got:?}");
        for (g, e) in got.iter().zip(&expect) {
            assert_eq!((g.0, g.1), (e.0, e.1));
            match (&g.2, &e.2) {
                (Msg::Value(a), Msg::Value(b)) => assert_relative_eq!(*a, *b, max_relative = REL),
                (a, b) => assert_eq!(a, b),
            }
        }
        // Nothing more is scheduled.
        assert!(s.next_time().is_infinite());
    }

    #[test]
    fn wake_time_survives_rounding() {
        // 0.1 + 0.7 = 0.7999999999999999 in f64; the wake-up must still turn the engine off.
        let mut s = sim(Strategy::ParallelSplit {
            engine_on_power_w: 15e3,
            soc_low: 0.4,
            soc_high: 0.6,
            charge_power_w: 5e3,
            engine_min_power_w: 0.0,
            engine_min_on_s: 0.7,
            engine_forced_on_speed_mps: None,
        });
        s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
        s.inject_named(t(0.1), "demand_w", val(20e3)).unwrap();
        s.inject_named(t(0.3), "demand_w", val(5e3)).unwrap();
        s.run().unwrap();
        let off: Vec<_> = outputs(&mut s)
            .into_iter()
            .filter(|e| e.1 == "engine_on")
            .collect();
        assert_eq!(off.len(), 2, "{off:?}");
        assert_eq!(off[1].2, Msg::Flag(false));
        assert!((off[1].0 - 0.8).abs() < 1e-9, "{off:?}");
        assert!(s.next_time().is_infinite());
    }

    #[test]
    fn conventional_announces_the_running_engine_at_start() {
        let mut s = sim(Strategy::Conventional);
        s.run().unwrap();
        assert_eq!(outputs(&mut s), vec![(0.0, "engine_on", Msg::Flag(true))]);
        let mut s = sim(Strategy::Bev);
        s.run().unwrap();
        assert!(outputs(&mut s).is_empty());
        // Confluent: an input at the same instant as the initial emission.
        let mut s = sim(Strategy::Conventional);
        s.inject_named(t(0.0), "demand_w", val(9.8e3)).unwrap();
        s.run().unwrap();
        let got = outputs(&mut s);
        assert_eq!(got.len(), 2, "{got:?}");
        assert!(got.contains(&(0.0, "engine_on", Msg::Flag(true))));
        assert!(got.contains(&(0.0, "engine_w", val(9.8e3 / ETA_D))));
    }
}
