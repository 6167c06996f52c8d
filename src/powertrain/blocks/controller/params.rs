//! The Controller's parameters: the energy-management [`Strategy`] and its settings.

use serde::{Deserialize, Serialize};

use crate::powertrain::param::{fraction, non_negative, require};

/// An invalid controller parameter; `field` is the RON field path (`strategy.soc_low`).
pub type ControllerError = crate::powertrain::param::ParamError;

fn default_regen_min_speed() -> f64 {
    0.5
}

fn one() -> f64 {
    1.0
}

fn default_candidates() -> usize {
    41
}

/// Fewest engine powers an equivalent-consumption strategy may compare.
pub const MIN_CANDIDATES: usize = 2;
/// Most engine powers an equivalent-consumption strategy may compare per decision.
pub const MAX_CANDIDATES: usize = 10_000;

/// A speed-dependent SOC buffer of [`Strategy::GreedyBuffers`] (FASTSim's RGWDB): a speed
/// `speed_mps` \[m/s\] and a scale `coeff` [-] (default 1) of the kinetic energy it reserves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedBuffer {
    /// The buffer's speed \[m/s\], ≥ 0.
    pub speed_mps: f64,
    /// Its scale [-], ≥ 0.
    #[serde(default = "one")]
    pub coeff: f64,
}

/// Start-stop of [`Strategy::ConventionalStartStop`] (FASTSim's `StartStop`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartStop {
    /// Least time on before the engine may stop \[s\], ≥ 0 (`fc_min_time_on`); default 5.
    #[serde(default = "five")]
    pub engine_min_on_s: f64,
    /// Time at rest before the engine stops \[s\], ≥ 0
    /// (`time_delay_after_stop_until_fc_can_turn_off`); default 1.
    #[serde(default = "one")]
    pub stop_delay_s: f64,
    /// Speed at or below which the vehicle is at rest \[m/s\], ≥ 0
    /// (`stopped_speed_threshold`); default 0.05.
    #[serde(default = "stopped_speed")]
    pub stopped_speed_mps: f64,
}

/// Deceleration fuel cut-off of [`Strategy::ConventionalStartStop`] (FASTSim's DFCO).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuelCutOff {
    /// Speed at or above which the fuel may be cut \[m/s\], ≥ 0 (`minimum_dfco_speed`).
    pub min_speed_mps: f64,
    /// Acceleration at or below which it is cut \[m/s²\], ≤ 0
    /// (`minimum_dfco_deceleration`); default 0.
    #[serde(default)]
    pub max_accel_mps2: f64,
}

fn five() -> f64 {
    5.0
}

fn stopped_speed() -> f64 {
    0.05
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
    /// Engine only, as [`Strategy::Conventional`], with FASTSim's start-stop and deceleration
    /// fuel cut-off (DFCO), each optional:
    /// * `start_stop`: the engine stops once the vehicle has been at rest (speed ≤
    ///   `stopped_speed_mps`) for `stop_delay_s` with no drive demand, after at least
    ///   `engine_min_on_s` on; it starts again at the first drive demand or speed
    ///   (FASTSim's `ConvStartStopControl`);
    /// * `fuel_cut_off`: the fuel is cut (the engine off) while the vehicle decelerates at
    ///   `max_accel_mps2` or harder at or above `min_speed_mps` with no drive demand
    ///   (FASTSim's `dfco_cntrl`; the acceleration is that between the last two speeds the
    ///   controller was told, where FASTSim takes the trace's over its step).
    ///
    /// While the engine is off it burns nothing and serves no aux load.
    ConventionalStartStop {
        /// Start-stop; default none (the engine stays on while stopped).
        #[serde(default)]
        start_stop: Option<StartStop>,
        /// Deceleration fuel cut-off; default none.
        #[serde(default)]
        fuel_cut_off: Option<FuelCutOff>,
    },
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
    /// Parallel hybrid (eq. 3) that uses the battery greedily, FASTSim's
    /// `RESGreedyWithDynamicBuffers` (RGWDB) logic. With `S = demand/η_d` the shaft demand and
    /// `C` the motor's motoring limit (discharge net of aux, motor maximum):
    ///
    /// * **Engine on** (unless inhibited) when any of: `S > engine_on_power_w`; `S ≥ C`;
    ///   `speed > engine_forced_on_speed_mps`; `soc` below the buffer `soc_min +
    ///   coeff·½·m·(v_b² − v²)⁺ / E_usable` (`v_b = soc_fc_on_buffer_speed_mps`, `m` the
    ///   vehicle mass, `E_usable = capacity·(soc_max − soc_min)` of the pack: the SOC that
    ///   would carry the vehicle's missing kinetic energy up to `v_b`; no hysteresis); or it
    ///   turned on less than `engine_min_on_s` ago.
    /// * **Engine on, traction**: the motor first takes what it can, `min(S, C)`; the engine
    ///   takes the rest if that exceeds `engine_power_w`, else runs at `engine_power_w` (at
    ///   most `S` plus what the motor can absorb as generator), clamped to its maximum; the
    ///   motor takes `S − engine` (negative: charging, within the charge and motor limits,
    ///   also at standstill).
    /// * **Engine on, braking**: the motor regenerates as in [`Strategy::Bev`]; the engine
    ///   charges with what the motor could still absorb, up to `engine_power_w`.
    /// * **Engine off**: as [`Strategy::Bev`].
    ///
    /// RGWDB's discharge and regen buffers derate the battery's limits near its SOC bounds
    /// when given (`soc_disch_buffer`, `soc_regen_buffer`; default none).
    GreedyBuffers {
        /// Shaft demand \[W\] above which the engine turns on, ≥ 0 (FASTSim:
        /// `frac_pwr_demand_fc_forced_on` × (motor + engine available power)).
        engine_on_power_w: f64,
        /// Engine shaft power while on \[W\], ≥ 0 (FASTSim: `frac_of_most_eff_pwr_to_run_fc` ×
        /// the engine's power of peak efficiency).
        engine_power_w: f64,
        /// Minimum engine on-time \[s\], ≥ 0 (`fc_min_time_on`); default 0.
        #[serde(default)]
        engine_min_on_s: f64,
        /// Speed \[m/s\] above which the engine is forced on (`speed_fc_forced_on`); default
        /// none.
        #[serde(default)]
        engine_forced_on_speed_mps: Option<f64>,
        /// Speed \[m/s\] of the SOC buffer that forces the engine on, ≥ 0
        /// (`speed_soc_fc_on_buffer`).
        soc_fc_on_buffer_speed_mps: f64,
        /// Scale of that buffer [-], ≥ 0 (`speed_soc_fc_on_buffer_coeff`); default 1.
        #[serde(default = "one")]
        soc_fc_on_buffer_coeff: f64,
        /// RGWDB's discharge buffer (`speed_soc_disch_buffer`, `…_coeff`): the SOC width
        /// `Δ = coeff·½·m·(v_b² − v²)⁺ / E_usable` above `soc_min` within which the discharge
        /// limit falls linearly to 0 at `soc_min` (FASTSim's `set_pwr_disch_max`); default
        /// none. RON: `Some((speed_mps: 22.352, coeff: 1.0))`.
        #[serde(default)]
        soc_disch_buffer: Option<SpeedBuffer>,
        /// RGWDB's regen buffer (`speed_soc_regen_buffer`, `…_coeff`): the SOC width
        /// `Δ = coeff·½·m·(v² − v_b²)⁺ / E_usable` below `soc_max` within which the charge
        /// limit falls linearly to 0 at `soc_max`; default none.
        #[serde(default)]
        soc_regen_buffer: Option<SpeedBuffer>,
    },
    /// Equivalent consumption minimisation (ECMS), series or parallel (the layout follows the
    /// vehicle: series when it has a generator). At each decision the engine power is chosen
    /// among `candidates` powers spread evenly over the useful range (plus engine off) to
    /// minimise `P_fuel + s·P_chem`, `P_chem` the battery's chemical power for its terminal
    /// power (its model at the decision's SOC; the terminal power without one), within every
    /// limit the controller knows (engine and motor ratings and torque, the battery's
    /// terminal limits, regeneration speed and tyre force). The motor takes the rest of the
    /// demand. When no candidate meets the demand, the engine runs at what the limits leave
    /// and the vehicle gets less. Inhibit: engine off.
    Ecms {
        /// Equivalence factor `s` [-], ≥ 0 (W of fuel per W of battery chemical power;
        /// 0: the battery is free, the engine runs only when the battery cannot serve).
        equivalence: f64,
        /// Engine powers compared per decision, in 2..=10000; default 41.
        #[serde(default = "default_candidates")]
        candidates: usize,
    },
    /// Adaptive ECMS (A-ECMS): as [`Strategy::Ecms`] with the equivalence corrected from the SOC
    /// error, `s = s0 + gain_p·(soc_target − soc) + gain_i·∫(soc_target − soc) dt`, clamped
    /// at 0 — no knowledge of the cycle. Before a SOC has been received, `s = s0`. Anti-windup:
    /// `|gain_i·∫| ≤ s0`, and the integral is frozen while `s` is clamped at 0.
    AdaptiveEcms {
        /// Equivalence factor `s0` [-] at the target, ≥ 0.
        equivalence: f64,
        /// SOC [-] the correction steers to.
        soc_target: f64,
        /// Proportional gain \[per unit SOC\], ≥ 0.
        gain_p: f64,
        /// Integral gain \[per unit SOC per s\], ≥ 0; default 0.
        #[serde(default)]
        gain_i: f64,
        /// Engine powers compared per decision, in 2..=10000; default 41.
        #[serde(default = "default_candidates")]
        candidates: usize,
    },
    /// Plays back an engine power schedule: a CSV file (path relative to the topology file)
    /// with columns `time_s` and `engine_w` (others ignored, e.g. the trajectory written by
    /// `evdevs optimum --out`), each power held from its time to the next. The motor takes
    /// the rest of the demand within its limits (parallel: `S − P_engine`; series: the
    /// generator feeds the bus), the engine being turned down when the battery cannot absorb
    /// its surplus. Before the first time and after the last the last value known holds
    /// (0 before the first). Inhibit: engine off.
    Replay {
        /// The schedule file (CSV).
        file: String,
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
            Strategy::ConventionalStartStop {
                start_stop,
                fuel_cut_off,
            } => {
                if let Some(ss) = start_stop {
                    non_negative("strategy.start_stop.engine_min_on_s", ss.engine_min_on_s)?;
                    non_negative("strategy.start_stop.stop_delay_s", ss.stop_delay_s)?;
                    non_negative(
                        "strategy.start_stop.stopped_speed_mps",
                        ss.stopped_speed_mps,
                    )?;
                }
                if let Some(f) = fuel_cut_off {
                    non_negative("strategy.fuel_cut_off.min_speed_mps", f.min_speed_mps)?;
                    non_negative("strategy.fuel_cut_off.max_accel_mps2", -f.max_accel_mps2)?;
                }
            }
            Strategy::SeriesThermostat {
                soc_low,
                soc_high,
                engine_power_w,
            } => {
                soc_band(*soc_low, *soc_high)?;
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
                    format!("must be ≥ min_power_w = {min_power_w}"),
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
                soc_band(*soc_low, *soc_high)?;
                non_negative("strategy.charge_power_w", *charge_power_w)?;
                non_negative("strategy.engine_min_power_w", *engine_min_power_w)?;
                non_negative("strategy.engine_min_on_s", *engine_min_on_s)?;
                if let Some(v) = engine_forced_on_speed_mps {
                    non_negative("strategy.engine_forced_on_speed_mps", *v)?;
                }
            }
            Strategy::GreedyBuffers {
                engine_on_power_w,
                engine_power_w,
                engine_min_on_s,
                engine_forced_on_speed_mps,
                soc_fc_on_buffer_speed_mps,
                soc_fc_on_buffer_coeff,
                soc_disch_buffer,
                soc_regen_buffer,
            } => {
                non_negative("strategy.engine_on_power_w", *engine_on_power_w)?;
                non_negative("strategy.engine_power_w", *engine_power_w)?;
                non_negative("strategy.engine_min_on_s", *engine_min_on_s)?;
                if let Some(v) = engine_forced_on_speed_mps {
                    non_negative("strategy.engine_forced_on_speed_mps", *v)?;
                }
                non_negative(
                    "strategy.soc_fc_on_buffer_speed_mps",
                    *soc_fc_on_buffer_speed_mps,
                )?;
                non_negative("strategy.soc_fc_on_buffer_coeff", *soc_fc_on_buffer_coeff)?;
                if let Some(b) = soc_disch_buffer {
                    non_negative("strategy.soc_disch_buffer.speed_mps", b.speed_mps)?;
                    non_negative("strategy.soc_disch_buffer.coeff", b.coeff)?;
                }
                if let Some(b) = soc_regen_buffer {
                    non_negative("strategy.soc_regen_buffer.speed_mps", b.speed_mps)?;
                    non_negative("strategy.soc_regen_buffer.coeff", b.coeff)?;
                }
            }
            Strategy::Ecms {
                equivalence,
                candidates,
            } => {
                non_negative("strategy.equivalence", *equivalence)?;
                candidate_count(*candidates)?;
            }
            Strategy::AdaptiveEcms {
                equivalence,
                soc_target,
                gain_p,
                gain_i,
                candidates,
            } => {
                non_negative("strategy.equivalence", *equivalence)?;
                fraction("strategy.soc_target", *soc_target)?;
                non_negative("strategy.gain_p", *gain_p)?;
                non_negative("strategy.gain_i", *gain_i)?;
                candidate_count(*candidates)?;
            }
            Strategy::Replay { .. } => {}
        }
        Ok(())
    }
}

/// The candidate count of an equivalent-consumption strategy: in
/// [`MIN_CANDIDATES`]..=[`MAX_CANDIDATES`].
fn candidate_count(n: usize) -> Result<(), ControllerError> {
    require(
        "strategy.candidates",
        n as f64,
        (MIN_CANDIDATES..=MAX_CANDIDATES).contains(&n),
        "must be in 2..=10000",
    )
}

/// The SOC hysteresis band of a strategy: `soc_low` and `soc_high` fractions, `soc_high > soc_low`.
fn soc_band(soc_low: f64, soc_high: f64) -> Result<(), ControllerError> {
    fraction("strategy.soc_low", soc_low)?;
    fraction("strategy.soc_high", soc_high)?;
    require(
        "strategy.soc_high",
        soc_high,
        soc_high > soc_low,
        format!("must be > soc_low = {soc_low}"),
    )
}
