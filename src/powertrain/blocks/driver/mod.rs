//! The Driver block: follows the drive cycle by demanding wheel power (DESIGN §4,
//! docs/POWERTRAIN.md).
//!
//! ```text
//!   speed_mps ─► v ─┐   v_tgt(t + Δ) (cycle, 0 after its end)
//!   grade ──► θ ────┤   a = a_ff + k_p·e + k_i·I          (capped per style / parameters)
//!   pedal, brake ─┐ │   F = m_eff·a + F_aero(v̄) + F_roll(θ) + F_grade(θ)
//!   style ──────┐ │ └─► demand_w = min(F·max(v̄, v_min), F_grip·max(v, v_min)) ──► demand_w
//!               │ └───► override: pedal f → f·P_drive,max; brake f → −f·P_brake,max
//!               └─────► Eco / Normal / Aggressive
//! ```
//!
//! # Control law
//!
//! On every `speed_mps` message `v` at absolute time `t` (the block keeps the exact [`Time`] of
//! its last transition and adds the elapsed `e`, starting at [`Time::ZERO`]):
//!
//! * `v_next = v_tgt(t + h)` with `v_tgt` the cycle's speed, 0 after the cycle end, and `h`
//!   the time to the next point of the grid `k·Δ` after `t`, `Δ = lookahead_s` (default 0.1 s,
//!   the Wheels' sample period, so the grid is their sample instants). A speed message on the
//!   grid plans `h = Δ` ahead; an off-grid one (a state event: a stop, a launch past `v_min`,
//!   a road alarm) plans to the same grid point as the sample before it, so the demand still
//!   aims at the speed the cycle asks for at the next re-plan instead of `Δ` past it (which
//!   would, for example, pull away early from a stop reached between samples). An off-grid
//!   message within 1 % of `Δ` before a grid point plans to the point after it;
//! * feed-forward `a_ff = (v_next − v)/h`, PI on the error `e = v_tgt(t) − v` with `I` its
//!   trapezoidal integral over the time between speed messages;
//! * the commanded acceleration `a = a_ff + k_p·e + k_i·I` is clamped to the style's and the
//!   parameters' caps (`max_accel_mps2`, `max_decel_mps2`; Eco at most 1.5 m/s² either way);
//! * `v̄ = (v + v_next)/2`, `F = m_eff·a + F_aero(v̄) + F_roll(θ) + F_grade(θ)` with the road
//!   load of the vehicle model and the held grade (all three only when `v̄ > 0`, i.e. moving or
//!   about to move);
//! * `demand_w = F·max(v̄, v_min)`, within the traction bound (below), and at most 0 when the
//!   plan ends at rest (`v_next = 0`): a crawling vehicle whose road load stops it sooner than
//!   planned coasts to the stop. Driving it instead (`F > 0` once `v < F_road/(m_eff·(1/h +
//!   k_p))`, a few mm/s) held it crawling below `v_min`, where `P/v_min` balances the rolling
//!   resistance and the whole power is slip (about 13 W for the Fusion until the next launch).
//!
//! Holding the power `F·v̄` for `h` changes the kinetic energy by exactly `m_eff·a·v̄·h =
//! ½·m_eff·(v_next² − v²)` when `a = a_ff`, so the feed-forward alone tracks a smooth trace
//! closely; the PI terms only remove the drift left by the road-load approximation at `v̄` and
//! by `v_min` at launch.
//!
//! Anti-windup: the integral is frozen while the command is saturated in the direction the
//! error pushes, and clamped to `|k_i·I| ≤ max_integral_accel_mps2`. A vehicle at rest with a
//! zero target gets demand 0 and its integral is reset.
//!
//! # Vehicle model
//!
//! [`Driver::set_vehicle`] sets the feed-forward road load (normally the Wheels' own
//! [`RoadLoad`]; [`Driver::set_wheels`] also takes their `v_min`). Until it is called the
//! Driver assumes a nominal 1500 kg vehicle without rotating mass, aerodynamic drag or rolling
//! resistance (grade force only); the PI terms then have to make up the difference.
//!
//! # Traction bound
//!
//! A power held over a control period drives the wheels with the force `P/max(v, v_min)`
//! (the Wheels' force law), which is largest at the start of an acceleration: a launch from
//! rest planned as the constant `F·v̄` asks, at `v → 0`, for many times the grip (at 3.5 m/s²
//! over 1 s, `v̄/v_min = 17` times the planned force). The tyres cannot pass that on; the
//! Wheels booked the excess as slip and the vehicle fell behind the trace. When the Wheels
//! describe their traction, the Driver therefore never plans a drive force beyond what the
//! tyres pass on: with `F_grip` the tyres' limit at the hubs on the held grade
//! ([`RoadLoad::drive_hub_limit_n`], the Wheels' own traction limit; per axle for a
//! Splitter's fixed share, [`Driver::set_drive_front_share`]), the demand is at most
//! `P_max = GRIP_PLAN_FRACTION·F_grip·max(v, v_min)` (`v_min` the Wheels'). Since the force
//! of a held power falls as the speed rises, it then stays within the grip until the next
//! plan. When the bound binds, the Driver plans the rest of the period as a **staircase**: the
//! next step comes at the time the speed is predicted to reach `u = v' + max(δ, r·v')` (`v' =
//! max(v, v_min)`, `δ` = [`STAIR_MIN_STEP_MPS`], `r` = [`STAIR_STEP_FRACTION`]) under the held
//! power ([`RoadLoad::time_to_speed_s`]: the Wheels' dynamics with the drag at `u`, an upper
//! bound of the time, so the speed is at least `u` then), and there the Driver plans again
//! from `u` to the same grid point, with the PI terms of the last speed message, within the
//! bound at `u`. A plan whose force `F` is below the grip may take a longer step, up to the
//! speed where its power fits (`P/P_max·v'`) but at most `ρ·v'`, `ρ = 2·F_grip/F − 1`: over
//! such a step the held `P_max` still gives on average the plan's acceleration, so a gentle
//! launch takes a few steps and a launch at the grip fine ones. A speed message cancels the staircase and plans from the measured speed.
//! So a launch the tyres allow follows the trace (the steps at the grip take the vehicle
//! ahead of the linear trace early, the constant plan then re-aims at the grid point), and one
//! they do not allow accelerates at the grip — `2/(2 + Δu/u)` of it on average over a step,
//! 99.5 % above 2 m/s — without slip. The motor is never asked for power the tyres cannot
//! use; overrides (a full pedal) are not bounded, so there the traction limit still binds in
//! the Wheels and the excess is slip. The anti-windup treats a plan beyond what a constant
//! force at the grip allows, `(F_grip − F_road)/m_eff`, as saturated. Below `v_min` the
//! Wheels' force `P/v_min` still books `½·m_eff·v_min²` of slip per launch from rest (at
//! `v < v_min`, `∫P dt = v_min·∫F dt = m_eff·v_min²` whatever the profile of `P`), 8 J for
//! the Bolt at the default 0.1 m/s.
//!
//! # Braking bound
//!
//! The commanded deceleration is also bounded by `a_max`, the smaller of the style's comfort
//! deceleration ([`DriverParams::comfort_decel_mps2`], default Eco 2.5, Normal 3.5,
//! Aggressive 5.0 m/s²) and, when the Wheels describe their traction, the tyres' adhesion
//! limit `(μ·m·g·cos θ + F_road)/m_eff` (every wheel brakes; regeneration acts through the
//! same tyres and does not add to it): `demand_w ≥ (−m_eff·a_max + F_road)·max(v̄, v_min)`.
//! The bound is per control period: the speed planned for the next grid point is at least the
//! speed at the last grid point minus `a_max` × the time between them. A plan on the grid is
//! held to `a_max` itself; a re-plan between grid points (a state event just before a stop)
//! may spend what the period's plan left unspent, in a brief harder pulse, and is never held
//! to less than `a_max`. The bound takes part in the anti-windup like the caps. Overrides are
//! not bounded (their bound is `max_brake_power_w`).
//!
//! # Overrides, style and events
//!
//! * `pedal` `Value(f)` (f clamped to 0..1) sets `demand_w = f·max_drive_power_w`, `brake`
//!   `Value(f)` sets `demand_w = −f·max_brake_power_w`, at once, until `Release` arrives on the
//!   port of the active override (a `Release` on the other port is ignored; the latest value
//!   on either port wins). While overridden the cycle is ignored: no PI integration and no
//!   trace-miss tracking. On `Release` the demand is recomputed from the cycle at once, with the
//!   held speed and a fresh integral.
//! * `style` `Style(s)` switches the style from the next speed message on (Eco: gains halved,
//!   |a| ≤ 1.5 m/s²; Aggressive: gains doubled).
//! * `grade` `Value(g)` is held and used from the next speed message on.
//! * `demand_w` is emitted only when it changes: δext sets σ = 0, λ emits, δint goes passive.
//! * An internal event at the cycle end commands 0 (unless overridden); stopping is then left
//!   to the target 0 on the following speed messages.
//! * The steps of the traction bound's staircase are internal events (δint plans the step and
//!   sets σ = 0, λ emits it).
//!
//! The trace miss is `max |v_tgt(t) − v|` over the speed messages at `t ≤` the cycle end while
//! not overridden ([`Driver::max_trace_miss_mps`], probe `trace_miss_mps`).

use std::cell::Cell;

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::cycle::DriveCycle;
use crate::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::road_load::{
    grade_angle, RoadLoad, DEFAULT_AIR_DENSITY_KG_M3, STANDARD_GRAVITY_MPS2,
};
use crate::powertrain::signal::{DriverStyle, Msg, FRACTION, GRADE, POWER_W, SPEED_MPS, STYLE};
use crate::powertrain::vehicle::WheelFacts;

block_ports!(Driver {
    inputs: [
        /// Input `speed_mps`: vehicle speed \[m/s\].
        SPEED_IN: "speed_mps", SPEED_MPS, Need::Required;
        /// Input `grade`: road grade [-].
        GRADE_IN: "grade", GRADE;
        /// Input `pedal`: accelerator-pedal override, fraction [-] or `Release`.
        PEDAL_IN: "pedal", FRACTION;
        /// Input `brake`: brake override, fraction [-] or `Release`.
        BRAKE_IN: "brake", FRACTION;
        /// Input `style`: driving style (`Style(..)`).
        STYLE_IN: "style", STYLE;
    ]
    outputs: [
        /// Output `demand_w`: wheel-power demand \[W\].
        DEMAND_OUT: "demand_w", POWER_W;
    ]
});

/// Eco style: cap on |commanded acceleration| [m/s²].
pub const ECO_ACCEL_CAP_MPS2: f64 = 1.5;
/// Mass of the nominal vehicle used until [`Driver::set_vehicle`] \[kg\].
pub const NOMINAL_MASS_KG: f64 = 1500.0;
/// Fraction of the tyres' drive-force limit the traction bound plans up to [-] (module docs,
/// "Traction bound"): just below 1, so that rounding and the integrator's error in the speed
/// cannot put the planned force past the limit.
pub const GRIP_PLAN_FRACTION: f64 = 1.0 - 1e-6;
/// Smallest speed step of the traction bound's staircase [m/s]: each step of the held power
/// is planned to last until the speed has grown by the larger of this and
/// [`STAIR_STEP_FRACTION`] of the speed.
pub const STAIR_MIN_STEP_MPS: f64 = 0.02;
/// Relative speed step of the traction bound's staircase [-] (see [`STAIR_MIN_STEP_MPS`]): at
/// the grip limit a step from `u` to `(1 + r)·u` uses on average `2/(2 + r)` of the grip
/// (99.5 % at 1 %).
pub const STAIR_STEP_FRACTION: f64 = 0.01;

/// An invalid Driver parameter (the field is its RON path).
pub type DriverError = crate::powertrain::param::ParamError;

use crate::powertrain::param::require;

fn default_kp() -> f64 {
    1.0
}
fn default_ki() -> f64 {
    0.1
}
fn default_lookahead() -> f64 {
    0.1
}
fn default_v_min() -> f64 {
    0.1
}
fn default_power() -> f64 {
    100_000.0
}
fn default_integral_accel() -> f64 {
    1.0
}
fn default_comfort_eco() -> f64 {
    ComfortDecel::ECO_MPS2
}
fn default_comfort_normal() -> f64 {
    ComfortDecel::NORMAL_MPS2
}
fn default_comfort_aggressive() -> f64 {
    ComfortDecel::AGGRESSIVE_MPS2
}

/// The comfort deceleration of each driving style [m/s², each > 0]: the most the Driver plans
/// to brake (module docs, "Braking bound"). RON: `(eco: 2.5, normal: 3.5, aggressive: 5.0)`,
/// every field optional.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComfortDecel {
    /// Eco style [m/s²] (default [`ComfortDecel::ECO_MPS2`]); Eco's 1.5 m/s² cap on the
    /// commanded acceleration is tighter still.
    #[serde(default = "default_comfort_eco")]
    pub eco: f64,
    /// Normal style [m/s²] (default [`ComfortDecel::NORMAL_MPS2`]).
    #[serde(default = "default_comfort_normal")]
    pub normal: f64,
    /// Aggressive style [m/s²] (default [`ComfortDecel::AGGRESSIVE_MPS2`]).
    #[serde(default = "default_comfort_aggressive")]
    pub aggressive: f64,
}

impl ComfortDecel {
    /// Default Eco comfort deceleration [m/s²].
    pub const ECO_MPS2: f64 = 2.5;
    /// Default Normal comfort deceleration [m/s²] (about what guidelines call a comfortable
    /// stop; the hardest standard cycle, US06, asks for about 3.1).
    pub const NORMAL_MPS2: f64 = 3.5;
    /// Default Aggressive comfort deceleration [m/s²] (hard braking, still short of the
    /// ~7 m/s² of an emergency stop on dry asphalt).
    pub const AGGRESSIVE_MPS2: f64 = 5.0;

    /// The comfort deceleration of `style` [m/s²].
    pub fn of(&self, style: DriverStyle) -> f64 {
        match style {
            DriverStyle::Eco => self.eco,
            DriverStyle::Normal => self.normal,
            DriverStyle::Aggressive => self.aggressive,
        }
    }
}

impl Default for ComfortDecel {
    fn default() -> Self {
        ComfortDecel {
            eco: Self::ECO_MPS2,
            normal: Self::NORMAL_MPS2,
            aggressive: Self::AGGRESSIVE_MPS2,
        }
    }
}

/// Parameters of the [`Driver`] block (RON, `deny_unknown_fields`).
///
/// ```
/// use evdevs::powertrain::driver::DriverParams;
/// use evdevs::powertrain::DriverStyle;
/// let p: DriverParams = ron::from_str("(kp: 2.0, style: Eco, max_accel_mps2: Some(2.5))")?;
/// p.validate()?;
/// assert_eq!((p.ki, p.lookahead_s, p.style), (0.1, 0.1, DriverStyle::Eco));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriverParams {
    /// Proportional gain k_p \[1/s\] (acceleration per m/s of speed error, multiplied by the
    /// vehicle's effective mass), ≥ 0 (default 1).
    #[serde(default = "default_kp")]
    pub kp: f64,
    /// Integral gain k_i \[1/s²\] (acceleration per metre of integrated speed error), ≥ 0
    /// (default 0.1).
    #[serde(default = "default_ki")]
    pub ki: f64,
    /// Feed-forward lookahead Δ \[s\], ≥ 1 ps (default 0.1, the Wheels' sample period).
    #[serde(default = "default_lookahead")]
    pub lookahead_s: f64,
    /// Speed [m/s] below which the demand is computed at `v_min` (`F·max(v̄, v_min)`), > 0
    /// (default 0.1, as the Wheels).
    #[serde(default = "default_v_min")]
    pub v_min_mps: f64,
    /// Initial driving style (default `Normal`).
    #[serde(default)]
    pub style: DriverStyle,
    /// Wheel power of a fully pressed pedal override \[W\], ≥ 0 (default 100 kW).
    #[serde(default = "default_power")]
    pub max_drive_power_w: f64,
    /// Braking wheel power of a fully pressed brake override \[W\], ≥ 0 (default 100 kW).
    #[serde(default = "default_power")]
    pub max_brake_power_w: f64,
    /// Optional cap on the commanded acceleration [m/s²], > 0 (default none).
    #[serde(default)]
    pub max_accel_mps2: Option<f64>,
    /// Optional cap on the commanded deceleration [m/s²], > 0 (default none).
    #[serde(default)]
    pub max_decel_mps2: Option<f64>,
    /// Anti-windup: cap on `|k_i·I|` [m/s²], ≥ 0 (default 1).
    #[serde(default = "default_integral_accel")]
    pub max_integral_accel_mps2: f64,
    /// Comfort deceleration per style [m/s²], each > 0 (default Eco 2.5, Normal 3.5,
    /// Aggressive 5.0): the braking bound of the module docs, together with the tyres'
    /// adhesion limit when the Wheels describe their traction.
    #[serde(default)]
    pub comfort_decel_mps2: ComfortDecel,
}

impl Default for DriverParams {
    fn default() -> Self {
        DriverParams {
            kp: default_kp(),
            ki: default_ki(),
            lookahead_s: default_lookahead(),
            v_min_mps: default_v_min(),
            style: DriverStyle::Normal,
            max_drive_power_w: default_power(),
            max_brake_power_w: default_power(),
            max_accel_mps2: None,
            max_decel_mps2: None,
            max_integral_accel_mps2: default_integral_accel(),
            comfort_decel_mps2: ComfortDecel::default(),
        }
    }
}

impl DriverParams {
    /// Checks every parameter, naming the offending field.
    pub fn validate(&self) -> Result<(), DriverError> {
        require("kp", self.kp, self.kp >= 0.0, "must be finite and ≥ 0")?;
        require("ki", self.ki, self.ki >= 0.0, "must be finite and ≥ 0")?;
        let l = self.lookahead_s;
        require("lookahead_s", l, l >= 1e-12, "must be finite and ≥ 1 ps")?;
        let v = self.v_min_mps;
        require("v_min_mps", v, v > 0.0, "must be finite and > 0")?;
        let p = self.max_drive_power_w;
        require("max_drive_power_w", p, p >= 0.0, "must be finite and ≥ 0")?;
        let p = self.max_brake_power_w;
        require("max_brake_power_w", p, p >= 0.0, "must be finite and ≥ 0")?;
        if let Some(a) = self.max_accel_mps2 {
            require("max_accel_mps2", a, a > 0.0, "must be finite and > 0")?;
        }
        if let Some(a) = self.max_decel_mps2 {
            require("max_decel_mps2", a, a > 0.0, "must be finite and > 0")?;
        }
        let a = self.max_integral_accel_mps2;
        require(
            "max_integral_accel_mps2",
            a,
            a >= 0.0,
            "must be finite and ≥ 0",
        )?;
        let c = &self.comfort_decel_mps2;
        for (field, a) in [
            ("comfort_decel_mps2.eco", c.eco),
            ("comfort_decel_mps2.normal", c.normal),
            ("comfort_decel_mps2.aggressive", c.aggressive),
        ] {
            require(field, a, a > 0.0, "must be finite and > 0")?;
        }
        Ok(())
    }
}

/// An active manual override.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Override {
    /// Pedal fraction [-].
    Pedal(f64),
    /// Brake fraction [-].
    Brake(f64),
}

/// The nominal vehicle used until [`Driver::set_vehicle`]: 1500 kg, no rotating mass, no
/// aerodynamic drag, no rolling resistance.
fn nominal_vehicle() -> RoadLoad {
    RoadLoad {
        mass_kg: NOMINAL_MASS_KG,
        rotating_mass: Default::default(),
        drag_coef: 0.0,
        frontal_area_m2: 0.0,
        air_density_kg_m3: DEFAULT_AIR_DENSITY_KG_M3,
        rolling_coef: 0.0,
        g_mps2: STANDARD_GRAVITY_MPS2,
        traction: None,
    }
}

/// The parts of a plan besides its PI terms ([`Driver::plan`]).
struct Plan {
    /// Target speed at the grid point aimed at [m/s].
    v_next: f64,
    /// Mean speed of the plan [m/s].
    v_bar: f64,
    /// Road load at `v_bar` \[N\] (0 at rest).
    road: f64,
    /// Caps on the acceleration and the deceleration [m/s², ≥ 0].
    up: f64,
    down: f64,
    /// Feed-forward acceleration [m/s²].
    a_ff: f64,
}

/// The Driver's next internal event.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Internal {
    /// The step of the traction bound's staircase at this time.
    Stair(Time),
    /// The cycle end.
    End(Time),
}

/// The Driver block; see the [module docs](self).
pub struct Driver {
    params: DriverParams,
    cycle: DriveCycle,
    cycle_end_s: f64,
    cycle_end: Time,
    vehicle: RoadLoad,
    m_eff: f64,
    style: DriverStyle,
    /// Absolute time of the last transition.
    t_last: Time,
    /// The lookahead Δ \[ps\], ≥ 1.
    look_ticks: u64,
    /// Segment cursor into the cycle for [`DriveCycle::speed_at_hinted`] (a lookup cache:
    /// it never changes a result).
    cursor: Cell<usize>,
    /// Whether the cycle-end internal event has happened.
    end_done: bool,
    /// Held inputs.
    v: f64,
    theta: f64,
    over: Option<Override>,
    /// PI state: integral of the error [m] and the last (time [s], error [m/s]) sample.
    integral: f64,
    last_err: Option<(f64, f64)>,
    /// The start of the current control period: the last speed message on the lookahead grid
    /// (time, speed [m/s]), for the braking bound.
    period_start: Option<(Time, f64)>,
    /// The Wheels' `v_min` [m/s] (their force law `F = P/max(v, v_min)`), for the traction
    /// bound; the Driver's own `v_min_mps` until [`Driver::set_wheels`].
    wheels_v_min: f64,
    /// Front share [-] of the drive force on a two-machine drive with per-axle traction (NaN:
    /// the static front weight), for the traction bound.
    front_share: f64,
    /// The PI terms `(k_p·e, k_i·I)` [m/s²] of the last plan from a speed message, held by
    /// the steps of the traction bound's staircase.
    held_pi: (f64, f64),
    /// The next step of the traction bound's staircase: its time and the speed [m/s]
    /// predicted there.
    stair: Option<(Time, f64)>,
    /// Current demand, last emitted demand [W], and whether an emission is due now.
    demand: f64,
    emitted: f64,
    pending: bool,
    trace_miss: f64,
}

impl Driver {
    /// Validates `params` and builds the block at t = 0 (speed 0, flat road, demand 0, nothing
    /// emitted until the first speed message).
    pub fn new(params: DriverParams, cycle: DriveCycle) -> Result<Driver, DriverError> {
        params.validate()?;
        let cycle_end_s = cycle.duration_s();
        let cycle_end = Time::from_secs(cycle_end_s).map_err(|_| DriverError::Invalid {
            field: "cycle.duration_s",
            value: cycle_end_s,
            requirement: "must be within the scheduler horizon".into(),
        })?;
        let look_ticks = Duration::from_secs(params.lookahead_s)
            .ok()
            .map(Duration::ticks)
            .filter(|&t| t > 0)
            .ok_or(DriverError::Invalid {
                field: "lookahead_s",
                value: params.lookahead_s,
                requirement: "must be within the scheduler horizon and ≥ 1 ps".into(),
            })?;
        let vehicle = nominal_vehicle();
        let wheels_v_min = params.v_min_mps;
        Ok(Driver {
            look_ticks,
            cursor: Cell::new(0),
            style: params.style,
            params,
            cycle,
            cycle_end_s,
            cycle_end,
            m_eff: vehicle.effective_mass_kg(),
            vehicle,
            t_last: Time::ZERO,
            end_done: false,
            v: 0.0,
            theta: 0.0,
            over: None,
            integral: 0.0,
            last_err: None,
            period_start: None,
            wheels_v_min,
            front_share: f64::NAN,
            held_pi: (0.0, 0.0),
            stair: None,
            demand: 0.0,
            emitted: 0.0,
            pending: false,
            trace_miss: 0.0,
        })
    }

    /// Sets the feed-forward vehicle model (normally the Wheels' [`RoadLoad`], already
    /// validated there). Until called, a nominal 1500 kg vehicle without drag or rolling
    /// resistance is assumed.
    pub fn set_vehicle(&mut self, road_load: RoadLoad) {
        self.m_eff = road_load.effective_mass_kg();
        self.vehicle = road_load;
    }

    /// Sets the feed-forward vehicle model and the force law of the traction bound from the
    /// Wheels' facts: their road load ([`Driver::set_vehicle`]) and their `v_min` [m/s] (the
    /// drive force is `P/max(v, v_min)`; until called, the Driver's own `v_min_mps`).
    pub fn set_wheels(&mut self, wheels: &WheelFacts) {
        self.set_vehicle(wheels.road_load.clone());
        self.wheels_v_min = wheels.v_min_mps;
    }

    /// Sets the front share [-] of the drive force that the traction bound assumes with
    /// per-axle traction (`traction.front_weight_frac`, two machines): a Splitter's fixed
    /// share; `None` (the default) plans with the static front weight.
    pub fn set_drive_front_share(&mut self, share: Option<f64>) {
        self.front_share = share.unwrap_or(f64::NAN);
    }

    /// The feed-forward vehicle model.
    pub fn vehicle(&self) -> &RoadLoad {
        &self.vehicle
    }

    /// Largest `|v_tgt(t) − v|` [m/s] over the speed messages so far at `t ≤` the cycle end,
    /// overrides excluded.
    pub fn max_trace_miss_mps(&self) -> f64 {
        self.trace_miss
    }

    /// The drive cycle followed.
    pub fn cycle(&self) -> &DriveCycle {
        &self.cycle
    }

    /// The parameters.
    pub fn params(&self) -> &DriverParams {
        &self.params
    }

    /// The current driving style.
    pub fn style(&self) -> DriverStyle {
        self.style
    }

    /// The current demand \[W\].
    pub fn demand_w(&self) -> f64 {
        self.demand
    }

    /// Whether a pedal or brake override is active.
    pub fn is_overridden(&self) -> bool {
        self.over.is_some()
    }

    /// Target speed [m/s] at `t` \[s\]: the cycle, 0 after its end.
    pub fn target_at(&self, t: f64) -> f64 {
        if t > self.cycle_end_s {
            0.0
        } else {
            let mut hint = self.cursor.get();
            let v = self.cycle.speed_at_hinted(t, &mut hint);
            self.cursor.set(hint);
            v
        }
    }

    /// `(k_p, k_i)` of the current style.
    fn gains(&self) -> (f64, f64) {
        let f = match self.style {
            DriverStyle::Eco => 0.5,
            DriverStyle::Normal => 1.0,
            DriverStyle::Aggressive => 2.0,
        };
        (f * self.params.kp, f * self.params.ki)
    }

    /// `(max acceleration, max deceleration)` [m/s², both ≥ 0] of the current style and
    /// parameters.
    fn accel_caps(&self) -> (f64, f64) {
        let style = if self.style == DriverStyle::Eco {
            ECO_ACCEL_CAP_MPS2
        } else {
            f64::INFINITY
        };
        let up = self.params.max_accel_mps2.unwrap_or(f64::INFINITY);
        let down = self.params.max_decel_mps2.unwrap_or(f64::INFINITY);
        (up.min(style), down.min(style))
    }

    fn override_demand(&self, o: Override) -> f64 {
        match o {
            Override::Pedal(f) => f * self.params.max_drive_power_w,
            Override::Brake(f) => -f * self.params.max_brake_power_w,
        }
    }

    /// The parts of a plan made at `now` with the speed `v` [m/s] (module docs, "Control
    /// law"): everything but the PI terms.
    fn plan(&self, now: Time, v: f64) -> Plan {
        let t = now.as_secs();
        let look = self.horizon_s(now);
        let v_next = self.target_at(t + look);
        let v_bar = 0.5 * (v + v_next);
        let rl = &self.vehicle;
        let road = if v_bar > 0.0 {
            rl.aero_force_n(v_bar) + rl.rolling_force_n(self.theta) + rl.grade_force_n(self.theta)
        } else {
            0.0
        };
        let (up, down) = self.accel_caps();
        let brake = self.brake_decel_mps2(road);
        let down = down.min(self.period_decel_mps2(now, v, look, brake));
        let a_ff = (v_next - v) / look;
        Plan {
            v_next,
            v_bar,
            road,
            up,
            down,
            a_ff,
        }
    }

    /// The force \[N\] and the wheel power \[W\] of plan `p` with the PI terms `(k_p·e, k_i·I)`
    /// [m/s²], within the caps: `F = m_eff·a + F_road(v̄)`, `F·max(v̄, v_min)`; at most 0 when
    /// the plan ends at rest (module docs, "Control law").
    fn plan_power_w(&self, p: &Plan, (p_term, i_term): (f64, f64)) -> (f64, f64) {
        let a = (p.a_ff + p_term + i_term).clamp(-p.down, p.up);
        let f = self.m_eff * a + p.road;
        let power = f * p.v_bar.max(self.params.v_min_mps);
        if p.v_next <= 0.0 && power > 0.0 {
            (f, 0.0)
        } else {
            (f, power)
        }
    }

    /// The cycle-following demand \[W\] at `t` \[s\] with the held speed; `sample` updates the
    /// PI integral and the trace miss (a speed message), otherwise (release of an override)
    /// only the demand is computed. Within the traction bound ([`Driver::traction_bound`]).
    fn cycle_demand(&mut self, now: Time, sample: bool) -> f64 {
        self.stair = None;
        let t = now.as_secs();
        let v = self.v;
        let v_now = self.target_at(t);
        let err = v_now - v;
        if sample && t <= self.cycle_end_s {
            self.trace_miss = self.trace_miss.max(err.abs());
        }
        let plan = self.plan(now, v);
        if v <= 0.0 && plan.v_next <= 0.0 {
            // At rest and staying there: nothing to track.
            self.integral = 0.0;
            self.last_err = sample.then_some((t, err));
            return 0.0;
        }
        let (kp, ki) = self.gains();
        let f_grip = self.grip_force_n();
        let grip = f_grip.map_or(f64::INFINITY, |f| {
            (GRIP_PLAN_FRACTION * f - plan.road) / self.m_eff
        });
        let mut integral = self.integral;
        if sample {
            if let Some((t0, e0)) = self.last_err {
                integral += 0.5 * (err + e0) * (t - t0).max(0.0);
            }
            let raw = plan.a_ff + kp * err + ki * integral;
            // Conditional integration: freeze while saturated in the error's direction (the
            // caps, and the acceleration the tyres' grip allows).
            if ((raw > plan.up || raw > grip) && err > 0.0) || (raw < -plan.down && err < 0.0) {
                integral = self.integral;
            }
            if ki > 0.0 {
                let lim = self.params.max_integral_accel_mps2 / ki;
                integral = integral.clamp(-lim, lim);
            }
            self.integral = integral;
            self.last_err = Some((t, err));
        }
        self.held_pi = (kp * err, ki * integral);
        let (f, p) = self.plan_power_w(&plan, self.held_pi);
        self.traction_bound(now, v, (f, p), f_grip)
    }

    /// A step of the traction bound's staircase at `now`, at the predicted held speed: the
    /// plan to the same grid point with the PI terms of the last speed message.
    fn stair_demand(&mut self, now: Time) -> f64 {
        let v = self.v;
        let plan = self.plan(now, v);
        if v <= 0.0 && plan.v_next <= 0.0 {
            return 0.0;
        }
        let fp = self.plan_power_w(&plan, self.held_pi);
        self.traction_bound(now, v, fp, self.grip_force_n())
    }

    /// The tyres' drive-force limit at the hubs \[N\] on the held grade (the Wheels' traction
    /// limit while motoring, [`RoadLoad::drive_hub_limit_n`]); `None` without traction facts.
    fn grip_force_n(&self) -> Option<f64> {
        self.vehicle.drive_hub_limit_n(self.theta, self.front_share)
    }

    /// The traction bound (module docs): the planned wheel power `p` \[W\] (of the planned
    /// force `f` \[N\]) at `now` with the speed `v` [m/s], limited to `P_max =
    /// GRIP_PLAN_FRACTION·F_grip·v'`, `v' = max(v, v_min)` (`f_grip` \[N\], none without
    /// traction facts) so that the drive force `P/max(v, v_min)` stays within the grip as the
    /// speed rises. When that limit binds, the next step of the staircase is scheduled at the
    /// predicted time ([`RoadLoad::time_to_speed_s`], an upper bound) the speed reaches the
    /// larger of `v' + max(STAIR_MIN_STEP_MPS, STAIR_STEP_FRACTION·v')` and, when the plan's
    /// force is below the grip, `min(u_p, ρ·v')`: `u_p = p/(P_max/v')` the speed at which `p`
    /// is within the grip, `ρ = 2·P_max/(v'·f) − 1` the largest step over which the held `P_max`
    /// still gives on average the plan's acceleration (a gentle launch then takes one step, a
    /// launch at the grip fine ones) — if that time is before the next grid point (and the
    /// cycle end).
    fn traction_bound(
        &mut self,
        now: Time,
        v: f64,
        (f, p): (f64, f64),
        f_grip: Option<f64>,
    ) -> f64 {
        self.stair = None;
        let Some(f_grip) = f_grip else {
            return p;
        };
        let v_eff = v.max(self.wheels_v_min);
        let cap = GRIP_PLAN_FRACTION * f_grip * v_eff;
        if p <= cap || p.is_nan() {
            return p;
        }
        let fine = v_eff + (STAIR_STEP_FRACTION * v_eff).max(STAIR_MIN_STEP_MPS);
        let grip = GRIP_PLAN_FRACTION * f_grip;
        let u = if f > 0.0 && f < grip {
            let (fits_at, rho) = (p / grip, 2.0 * grip / f - 1.0);
            fine.max(fits_at.min(rho * v_eff))
        } else {
            fine
        };
        let l = self.look_ticks;
        let grid = (now.ticks() / l)
            .checked_add(1)
            .and_then(|k| k.checked_mul(l))
            .map(Time::from_ticks);
        let at = self
            .vehicle
            .time_to_speed_s(cap, v, u, self.theta, self.wheels_v_min)
            .and_then(|dt| Duration::from_secs(dt).ok())
            .filter(|d| *d > Duration::ZERO)
            .and_then(|d| now.checked_add(d));
        if let (Some(at), Some(grid)) = (at, grid) {
            if at < grid && (self.end_done || at < self.cycle_end) {
                self.stair = Some((at, u));
            }
        }
        cap.max(0.0)
    }

    /// The hardest deceleration [m/s², ≥ 0] the Driver plans at once (module docs, "Braking
    /// bound"): the style's comfort deceleration and, when the Wheels describe their traction,
    /// the tyres' adhesion limit `(μ·m·g·cos θ + F_road)/m_eff` (every wheel brakes;
    /// regeneration acts through the same tyres, so it does not add to it). `road` is the road
    /// load \[N\] at the plan's mean speed.
    fn brake_decel_mps2(&self, road: f64) -> f64 {
        let comfort = self.params.comfort_decel_mps2.of(self.style);
        let rl = &self.vehicle;
        let adhesion = rl.traction.as_ref().map_or(f64::INFINITY, |tr| {
            let f_adh = tr.friction_coef * rl.mass_kg * rl.g_mps2 * self.theta.cos();
            ((f_adh + road) / self.m_eff).max(0.0)
        });
        comfort.min(adhesion)
    }

    /// The braking bound [m/s², ≥ `brake`] of a plan made at `now` for `h` s with the held
    /// speed `v`: the speed planned for the grid point at `now + h` is at least the speed at
    /// the start of the control period minus `brake` × the time between them. A plan on the
    /// grid gets `brake` itself; a re-plan between grid points (a state event) may use what the
    /// period's plan left unspent, and never less than `brake`.
    fn period_decel_mps2(&self, now: Time, v: f64, h: f64, brake: f64) -> f64 {
        let grid = Time::from_ticks(now.ticks() - now.ticks() % self.look_ticks);
        match self.period_start {
            Some((t_k, v_k)) if t_k == grid => {
                let allowed_drop = brake * (now.since(t_k).as_secs() + h) - (v_k - v);
                (allowed_drop / h).max(brake)
            }
            _ => brake,
        }
    }

    /// Time from `now` to the next point of the lookahead grid `k·Δ` \[s\] (module docs): `Δ`
    /// on the grid, less off it, and `Δ` more when that would be under 1 % of `Δ`.
    fn horizon_s(&self, now: Time) -> f64 {
        let (l, t) = (self.look_ticks, now.ticks());
        let mut h = l - t % l;
        if h < l / 100 {
            h += l;
        }
        Duration::from_ticks(h).as_secs()
    }

    fn set_demand(&mut self, d: f64) {
        self.demand = d;
        self.pending = d.to_bits() != self.emitted.to_bits();
    }

    /// The next internal event besides a pending emission: a staircase step (always
    /// scheduled before the cycle end while that is due) or the cycle end.
    fn internal(&self) -> Option<Internal> {
        match (self.stair, self.end_done) {
            (Some((t, _)), true) => Some(Internal::Stair(t)),
            (Some((t, _)), false) if t < self.cycle_end => Some(Internal::Stair(t)),
            (_, false) => Some(Internal::End(self.cycle_end)),
            (None, true) => None,
        }
    }

    /// Whether the cycle-end event is the next internal event (nothing pending).
    fn end_due(&self) -> bool {
        !self.pending && matches!(self.internal(), Some(Internal::End(_)))
    }
}

impl Atomic for Driver {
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
        if self.pending {
            return Duration::ZERO;
        }
        match self.internal() {
            Some(Internal::Stair(t) | Internal::End(t)) => t.since(self.t_last),
            None => Duration::INFINITY,
        }
    }

    fn delta_int(&mut self) -> Result<(), ModelError> {
        let now = self.t_last + self.ta();
        self.t_last = now;
        if self.pending {
            self.emitted = self.demand;
            self.pending = false;
            return Ok(());
        }
        match self.internal() {
            Some(Internal::Stair(_)) => {
                // The next step of the staircase, at the speed predicted for it.
                if let Some((_, u)) = self.stair.take() {
                    self.v = u;
                }
                let d = self.stair_demand(now);
                self.set_demand(d);
            }
            Some(Internal::End(_)) => {
                self.end_done = true;
                self.stair = None;
                if self.over.is_none() {
                    self.demand = 0.0;
                    self.emitted = 0.0;
                }
            }
            None => {}
        }
        Ok(())
    }

    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        let now = self.t_last + e;
        self.t_last = now;
        let mut released = false;
        for (p, m) in bag.iter() {
            match (p, m) {
                (Self::GRADE_IN, Msg::Value(g)) if g.is_finite() => self.theta = grade_angle(*g),
                (Self::STYLE_IN, Msg::Style(s)) => self.style = *s,
                (Self::PEDAL_IN, Msg::Value(f)) if !f.is_nan() => {
                    self.over = Some(Override::Pedal(f.clamp(0.0, 1.0)))
                }
                (Self::BRAKE_IN, Msg::Value(f)) if !f.is_nan() => {
                    self.over = Some(Override::Brake(f.clamp(0.0, 1.0)))
                }
                (Self::PEDAL_IN, Msg::Release) if matches!(self.over, Some(Override::Pedal(_))) => {
                    self.over = None;
                    released = true;
                }
                (Self::BRAKE_IN, Msg::Release) if matches!(self.over, Some(Override::Brake(_))) => {
                    self.over = None;
                    released = true;
                }
                _ => {}
            }
        }
        let speed = bag
            .last_on(Self::SPEED_IN)
            .and_then(Msg::value)
            .filter(|v| v.is_finite());
        if let Some(v) = speed {
            self.v = v.max(0.0);
            if now.ticks() % self.look_ticks == 0 {
                self.period_start = Some((now, self.v));
            }
        }
        if let Some(o) = self.over {
            // The cycle is ignored: the PI restarts from scratch on release.
            self.stair = None;
            self.integral = 0.0;
            self.last_err = None;
            let d = self.override_demand(o);
            self.set_demand(d);
        } else if speed.is_some() {
            let d = self.cycle_demand(now, true);
            self.set_demand(d);
        } else if released {
            let d = self.cycle_demand(now, false);
            self.set_demand(d);
        }
        Ok(())
    }

    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        if self.pending {
            out.send(Self::DEMAND_OUT, Msg::Value(self.demand));
        } else if self.end_due() && self.over.is_none() && self.emitted != 0.0 {
            out.send(Self::DEMAND_OUT, Msg::Value(0.0));
        }
    }
}

impl Block for Driver {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }

    /// The Driver books no energy.
    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}

    fn probe(&self, t: Time, out: &mut Probe<'_>) {
        let target = self.target_at(t.as_secs());
        out.column("target_mps", target);
        out.quantity(Quantity::TargetSpeed, target);
        out.column("demand_w", self.demand);
        out.column("trace_miss_mps", self.trace_miss);
        out.quantity(Quantity::TraceMiss, self.trace_miss);
    }
}

impl BlockType for Driver {
    const NAME: &'static str = "Driver";
    type Params = DriverParams;
    fn validate(params: &DriverParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Follows the run's drive cycle, with the Wheels' road load as its feed-forward model and
    /// their traction limit, `v_min` and a Splitter's fixed share for its traction bound.
    fn build(params: &DriverParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        let cycle = ctx.cycle.ok_or(BlockError::NeedsCycle)?;
        let mut d = Driver::new(params.clone(), cycle.clone()).map_err(BlockError::invalid)?;
        if let Some(w) = &ctx.vehicle.wheels {
            d.set_wheels(w);
        }
        d.set_drive_front_share(ctx.vehicle.split.as_ref().and_then(|s| s.front_share));
        Ok(d)
    }
}

#[cfg(test)]
mod tests;
