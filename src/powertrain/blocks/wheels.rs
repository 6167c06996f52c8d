//! The Wheels block: longitudinal vehicle dynamics on the hybrid layer (DESIGN §4).
//!
//! ```text
//!   motor_w, engine_w ─► P_shaft ─► driveline η ─► P_wheel ─► F_trac = P_wheel / max(v, v_min)
//!   brake_w ──────────────────────────────────────────────► F_brake = brake_w / max(v, v_min)
//!   grade, alarm_m                                            │ |F_trac| ≤ traction limit
//!                                                             ▼
//!   m_eff·dv/dt = F_trac − ½ρC_dA·v|v| − m g C_rr cos θ − m g sin θ − F_brake,   dx/dt = v
//!                                                             │
//!                         speed_mps, position_m ◄─────────────┘ (samples and state events)
//! ```
//!
//! # State and energy flows
//!
//! The ODE state is `x = [s, x, E_aero, E_roll, E_grade, E_brake, E_slip, E_driveline,
//! E_shaft, E_shortfall]`, with `s` the speed `v` or the kinetic energy `K = ½·m_eff·v²`
//! (below, "Kinetic-energy form"): the ledger flows are integrated by the same steps as the
//! motion, so they agree with it to the integrator's accuracy. Per unit time:
//!
//! * `P_shaft = motor_w + engine_w` (held inputs, W).
//! * `P_wheel = η·P_shaft` when `P_shaft ≥ 0`, `P_shaft/η` when regenerating: the driveline
//!   loss `P_shaft − P_wheel` is ≥ 0 both ways.
//! * `F_trac = P_wheel / max(v, v_min)`, clamped to `±` the traction force limit
//!   ([`RoadLoad::traction_force_limit_n`]); the tyres deliver `F_trac·v`.
//! * The residual `P_wheel − F_trac·v` is **slip** when positive: power the tyres cannot pass
//!   on (launch below `v_min`, traction limit, a stalled vehicle pushing against a hill).
//! * When the residual is negative the shaft takes more regenerative power than the wheels
//!   give up: that happens only when regenerating below `v_min` (`F = P/v_min` would need
//!   `F·v = P`, but `v < v_min`), at the traction limit, or at standstill. No bounded force can
//!   make that conservative, so the Wheels do not pretend: the excess is integrated as the
//!   *regeneration shortfall* ([`Wheels::regen_shortfall_j`], probe `regen_shortfall_j`), it is
//!   **not** booked as negative slip (slip is never negative); it is booked by name as the
//!   ledger's `regen_shortfall`, a *source* (energy the model created), so the balance closes
//!   and the summary shows it. The Wheels emit a state event when `v` falls through `v_min`,
//!   when the vehicle stops, and when a regenerating shaft power reaches the traction limit,
//!   precisely so that the Controller re-plans at that instant: it regenerates only above
//!   `max(regen_min_speed_mps, v_min)` and within a margin below the traction limit at the
//!   speed it was told (see `powertrain::controller`). A compliant controller keeps the
//!   shortfall at 0 (or at the event-location level, ~1e-9 s of the excess power).
//! * Aero, rolling, grade and brake powers are each force × `v`.
//!
//! Hence, exactly per derivative evaluation,
//! `P_shaft + P_shortfall = P_driveline + P_slip + P_aero + P_roll + P_grade + P_brake + m_eff·v·dv/dt`
//! and the Wheels' ledger closes against `∫P_shaft` to the integrator's accuracy (the kinetic
//! change is booked as `½·m_eff·(v² − v0²)`), and exactly (to rounding) in the kinetic-energy
//! form.
//!
//! # Kinetic-energy form
//!
//! While the tyres pass the wheel power on (`v ≥ v_min`, below the traction limit: the
//! *power-driven* regime, nearly all of a drive cycle) the motion state is `K = ½·m_eff·v²`:
//!
//! `dK/dt = P_wheel − P_aero − P_roll − P_grade − brake_w`, `v = √(2K/m_eff)`.
//!
//! This is the same physics as `m_eff·dv/dt = P/v − …` but without its `1/v` stiffness (a
//! held power gives a nearly linear `K(t)`), and `dK/dt` is *literally* the sum of the booked
//! flows, so every Runge–Kutta step (a linear combination of stage derivatives) changes `K` by
//! exactly the booked energies: the balance no longer depends on the step size or tolerance.
//! The regime is held between its boundaries — `v_min` and the traction limit, both located
//! state events — so no step sees the other regime's force law in its stages. Below `v_min`
//! or at the traction limit (a constant force: linear `v(t)`) the state is the speed `v`, and
//! `K` would stall at 0 from rest. The form switches at those events, at inputs and at stops;
//! the converted value is kept on its side of `v_min` so that rounding cannot fire the crossing
//! again. Outputs, probes and the ledger read `v` and `K` whatever the form.
//!
//! # Stopping and moving off
//!
//! `v` is located falling through 0 (a state event; the speed is reset to exactly 0). The block
//! then is *stopped*: `dv/dt = dx/dt = 0` and no brake or road work, until an input makes the
//! net force at rest `F_trac(0) − F_roll − F_grade − brake_w/v_min` positive (traction with
//! `v = 0`, the brake holding with its force at `v_min`), when it moves off. So the speed is
//! never negative and a stopped vehicle produces no events besides its samples.
//!
//! # Events and outputs
//!
//! Zero crossings: `v − v_min` (either way: falling lets the controller cut regeneration,
//! rising is the kink of the force law at launch), `v` (falling: stop), `x − alarm_m` (rising; the alarm
//! fires once and is then cleared; an alarm at or behind the current position never fires).
//! `speed_mps` and `position_m` are emitted at every sample `k·sample_period_s` and at every
//! such state event (the stop reports exactly 0). A fourth crossing locates entering
//! and leaving the traction limit, a kink in the force law, so that no RK4 step straddles it
//! (as `v_min` and `v = 0` are step boundaries too); it is silent while the shaft power is
//! ≥ 0 and emitted while regenerating (the Controller must cut back to the tyre force).
//!
//! # Accuracy
//!
//! The kinetic-energy form removes the `1/v` stiffness of a held power above `v_min`; what is
//! left to the integrator is the speed-form phases (launch below `v_min`, the traction limit)
//! and, for the speed trace itself, the step size. The ledger closes exactly in the
//! power-driven regime and to the integration error of the speed-form phases (short, with
//! nearly linear `v(t)`). Use `method: Rk45(..)` or a smaller `h_max_s` for accurate traces.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Bag, InPort, Outbox, PortDecl, Time};
use crate::ode::{
    ContinuousSystem, CrossingDirection, Hybrid, HybridConfig, HybridError, HybridStats, Method,
    OutputReason,
};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::param::{self, ParamError};
use crate::powertrain::physics::road_load::{grade_angle, RoadLoad, RoadLoadError};
use crate::powertrain::signal::{Msg, GRADE, POSITION_M, POWER_W, SPEED_MPS};
use crate::powertrain::vehicle::{Vehicle, WheelFacts};

/// Number of ODE states.
const N: usize = 10;
/// Number of zero-crossing functions.
const G: usize = 4;

/// Index of the motion state: the speed [m/s] at low speed, the kinetic energy
/// `½·m_eff·v²` \[J\] above `v_min` (module docs, "Kinetic-energy form").
const V: usize = 0;
/// Position \[m\].
const X: usize = 1;
/// Aerodynamic work \[J\].
const E_AERO: usize = 2;
/// Rolling-resistance work \[J\].
const E_ROLL: usize = 3;
/// Grade work (potential energy gained) \[J\].
const E_GRADE: usize = 4;
/// Friction-brake work \[J\].
const E_BRAKE: usize = 5;
/// Slip \[J\].
const E_SLIP: usize = 6;
/// Driveline loss \[J\].
const E_DRIVELINE: usize = 7;
/// Shaft energy received \[J\].
const E_SHAFT: usize = 8;
/// Regeneration shortfall \[J\] (see the module docs).
const E_SHORTFALL: usize = 9;

/// Zero-crossing index: `v − v_min`.
const G_VMIN: usize = 0;
/// Zero-crossing index: `v` (stop).
const G_STOP: usize = 1;
/// Zero-crossing index: `x − alarm`.
const G_ALARM: usize = 2;
/// Zero-crossing index: `|P_wheel|/max(v, v_min) − F_limit` (entering or leaving the traction
/// limit: a kink in the force law, located so that no RK4 step straddles it; silent).
const G_TRACTION: usize = 3;

block_ports!(Wheels {
    inputs: [
        /// Input `motor_w`: motor shaft power \[W\].
        MOTOR_W: "motor_w", POWER_W, Need::OneOf(TRACTION);
        /// Input `engine_w`: engine shaft power \[W\].
        ENGINE_W: "engine_w", POWER_W, Need::OneOf(TRACTION);
        /// Input `brake_w`: friction-brake power request at the wheel \[W\], ≥ 0.
        BRAKE_W: "brake_w", POWER_W;
        /// Input `grade`: road grade [-].
        GRADE_IN: "grade", GRADE;
        /// Input `alarm_m`: position alarm \[m\].
        ALARM_M: "alarm_m", POSITION_M;
    ]
    outputs: [
        /// Output `speed_mps`: speed \[m/s\].
        SPEED_OUT: "speed_mps", SPEED_MPS;
        /// Output `position_m`: position \[m\].
        POSITION_OUT: "position_m", POSITION_M;
    ]
});

/// The need group of the traction inputs: a motor, an engine or both must drive the wheels.
const TRACTION: &str = "traction";

/// An invalid Wheels parameter, or a failure to build the hybrid model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WheelsError {
    /// A parameter violates its requirement; `field` is the RON field path.
    #[error(transparent)]
    Invalid(ParamError),
    /// An invalid `road_load` parameter.
    #[error("road_load.{0}")]
    RoadLoad(#[from] RoadLoadError),
    /// The hybrid layer refused the configuration.
    #[error("wheels integration: {0}")]
    Hybrid(#[from] HybridError),
}

/// [`param::require`] for the Wheels' own fields.
fn require(
    field: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), WheelsError> {
    param::require(field, value, ok, requirement).map_err(WheelsError::Invalid)
}

fn default_one() -> f64 {
    1.0
}
fn default_v_min() -> f64 {
    0.1
}
fn default_h_max() -> f64 {
    0.01
}
fn default_sample_period() -> f64 {
    0.1
}

/// Parameters of the [`Wheels`] block (RON, `deny_unknown_fields`).
///
/// ```
/// use evdevs::powertrain::wheels::WheelsParams;
/// let p: WheelsParams = ron::from_str(
///     "(road_load: (mass_kg: 1500.0, drag_coef: 0.3, frontal_area_m2: 2.2, rolling_coef: 0.008),
///       driveline_eff: 0.97)",
/// )?;
/// p.validate()?;
/// assert_eq!((p.v_min_mps, p.h_max_s, p.sample_period_s), (0.1, 0.01, 0.1));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelsParams {
    /// Vehicle road load: mass, rotating mass, C_d, A, ρ, C_rr, g, traction limit.
    pub road_load: RoadLoad,
    /// Driveline (transmission, final drive) efficiency [-], in (0, 1] (default 1).
    #[serde(default = "default_one")]
    pub driveline_eff: f64,
    /// Speed [m/s] below which forces are computed at `v_min` (`F = P/max(v, v_min)`), > 0
    /// (default 0.1); also a falling state event.
    #[serde(default = "default_v_min")]
    pub v_min_mps: f64,
    /// Initial speed [m/s], ≥ 0 (default 0).
    #[serde(default)]
    pub initial_speed_mps: f64,
    /// Integration method (default `Rk4`).
    #[serde(default)]
    pub method: Method,
    /// Maximum (RK4: fixed) integration step \[s\], > 0 (default 0.01).
    #[serde(default = "default_h_max")]
    pub h_max_s: f64,
    /// Output sample period \[s\], > 0 (default 0.1).
    #[serde(default = "default_sample_period")]
    pub sample_period_s: f64,
}

impl WheelsParams {
    /// Default parameters around a road load.
    pub fn new(road_load: RoadLoad) -> Self {
        WheelsParams {
            road_load,
            driveline_eff: 1.0,
            v_min_mps: default_v_min(),
            initial_speed_mps: 0.0,
            method: Method::Rk4,
            h_max_s: default_h_max(),
            sample_period_s: default_sample_period(),
        }
    }

    /// Checks every parameter, naming the offending field.
    pub fn validate(&self) -> Result<(), WheelsError> {
        self.road_load.validate()?;
        let e = self.driveline_eff;
        require("driveline_eff", e, e > 0.0 && e <= 1.0, "must be in (0, 1]")?;
        let v = self.v_min_mps;
        require("v_min_mps", v, v > 0.0, "must be finite and > 0")?;
        let v0 = self.initial_speed_mps;
        require("initial_speed_mps", v0, v0 >= 0.0, "must be finite and ≥ 0")?;
        let h = self.h_max_s;
        require("h_max_s", h, h >= 1e-12, "must be finite and ≥ 1 ps")?;
        let p = self.sample_period_s;
        require(
            "sample_period_s",
            p,
            p >= 1e-12,
            "must be finite and ≥ 1 ps",
        )?;
        super::check_method(&self.method).map_err(WheelsError::Invalid)?;
        Ok(())
    }
}

/// Instantaneous powers \[W\] and acceleration of the wheels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Flows {
    dv: f64,
    aero: f64,
    roll: f64,
    grade: f64,
    brake: f64,
    slip: f64,
    driveline: f64,
    shaft: f64,
    shortfall: f64,
}

/// The continuous system inside [`Wheels`].
#[derive(Clone, Debug)]
pub struct WheelsSystem {
    mass: f64,
    m_eff: f64,
    drag: f64,
    mg: f64,
    crr: f64,
    traction_limit_n: f64,
    eta: f64,
    v_min: f64,
    v0: f64,
    // held inputs
    motor_w: f64,
    engine_w: f64,
    brake_w: f64,
    grade: f64,
    cos_theta: f64,
    sin_theta: f64,
    alarm_m: f64,
    stopped: bool,
    /// Kinetic-energy form: `x[V]` is `½·m_eff·v²` (else the speed).
    kinetic: bool,
    /// `½·m_eff·v_min²` \[J\].
    k_min: f64,
}

impl WheelsSystem {
    fn new(p: &WheelsParams) -> Self {
        let rl = &p.road_load;
        WheelsSystem {
            mass: rl.mass_kg,
            m_eff: rl.effective_mass_kg(),
            drag: rl.drag_factor(),
            mg: rl.mass_kg * rl.g_mps2,
            crr: rl.rolling_coef,
            traction_limit_n: rl.traction_force_limit_n().unwrap_or(f64::INFINITY),
            eta: p.driveline_eff,
            v_min: p.v_min_mps,
            v0: p.initial_speed_mps,
            motor_w: 0.0,
            engine_w: 0.0,
            brake_w: 0.0,
            grade: 0.0,
            cos_theta: 1.0,
            sin_theta: 0.0,
            alarm_m: f64::INFINITY,
            stopped: false,
            kinetic: false,
            k_min: 0.5 * rl.effective_mass_kg() * p.v_min_mps * p.v_min_mps,
        }
    }

    /// Speed [m/s] in state `x`.
    #[inline]
    fn speed(&self, x: &SVector<f64, N>) -> f64 {
        if self.kinetic {
            (2.0 * x[V].max(0.0) / self.m_eff).sqrt()
        } else {
            x[V]
        }
    }

    /// Kinetic energy `½·m_eff·v²` \[J\] in state `x`.
    fn kinetic_j(&self, x: &SVector<f64, N>) -> f64 {
        if self.kinetic {
            x[V]
        } else {
            0.5 * self.m_eff * x[V] * x[V]
        }
    }

    /// Whether the tyres pass the wheel power on exactly (`F_trac·v = P_wheel`: at or above
    /// `v_min`, below the traction limit), the regime of the kinetic-energy form.
    fn power_driven(&self, v: f64) -> bool {
        v >= self.v_min && self.wheel_w().abs() / v.max(self.v_min) < self.traction_limit_n
    }

    /// Picks the form of the motion state for the current regime (module docs): kinetic
    /// energy while power-driven, the speed otherwise; `falling_vmin` forces the speed form
    /// (a located fall through `v_min`, whose state may round back onto the upper side).
    fn choose_form(&mut self, x: &mut SVector<f64, N>, falling_vmin: bool) {
        let v = self.speed(x);
        let kinetic = !self.stopped && !falling_vmin && self.power_driven(v);
        self.set_form(x, kinetic);
    }

    /// Switches the motion state to the kinetic-energy form (`kinetic`) or to the speed,
    /// converting `x[V]`. The converted value stays on its side of `v_min` (rounding could
    /// otherwise put it back across and fire the crossing again).
    fn set_form(&mut self, x: &mut SVector<f64, N>, kinetic: bool) {
        if kinetic == self.kinetic {
            return;
        }
        let v = self.speed(x).max(0.0);
        let above = if self.kinetic {
            x[V] > self.k_min
        } else {
            v >= self.v_min
        };
        self.kinetic = kinetic;
        x[V] = if kinetic {
            let k = 0.5 * self.m_eff * v * v;
            if above {
                k.max(self.k_min)
            } else {
                k.min(self.k_min)
            }
        } else if above {
            v.max(self.v_min)
        } else {
            v.min(self.v_min)
        };
    }

    fn shaft_w(&self) -> f64 {
        self.motor_w + self.engine_w
    }

    /// Wheel power [W] after the driveline.
    fn wheel_w(&self) -> f64 {
        let p = self.shaft_w();
        if p >= 0.0 {
            self.eta * p
        } else {
            p / self.eta
        }
    }

    fn traction_force(&self, p_wheel: f64, v: f64) -> f64 {
        let lim = self.traction_limit_n;
        (p_wheel / v.max(self.v_min)).clamp(-lim, lim)
    }

    fn rolling_n(&self) -> f64 {
        self.mg * self.crr * self.cos_theta
    }

    fn grade_n(&self) -> f64 {
        self.mg * self.sin_theta
    }

    /// Net force at rest \[N\]: traction at `v = 0` minus rolling, grade and the brake holding
    /// with its force at `v_min`. The vehicle moves off when it is positive.
    fn net_force_at_rest(&self) -> f64 {
        self.traction_force(self.wheel_w(), 0.0)
            - self.rolling_n()
            - self.grade_n()
            - self.brake_w / self.v_min
    }

    fn flows(&self, x: &SVector<f64, N>) -> Flows {
        let shaft = self.shaft_w();
        let p_wheel = self.wheel_w();
        let driveline = shaft - p_wheel;
        if self.stopped {
            return Flows {
                slip: p_wheel.max(0.0),
                shortfall: (-p_wheel).max(0.0),
                driveline,
                shaft,
                ..Flows::default()
            };
        }
        let v = self.speed(x);
        let f_aero = self.drag * v * v.abs();
        let f_roll = self.rolling_n();
        let f_grade = self.grade_n();
        if self.kinetic {
            // The power-driven regime, held until its boundaries (v_min, the traction limit:
            // both located state events) end it, so that stage states of a step near a
            // boundary do not see the other regime's force law (a kink inside the step):
            // the tyres pass P_wheel on and the brake absorbs brake_w. dK/dt is the same sum
            // of flows the ledger integrates, so ΔK equals the booked energies.
            let (aero, roll, grade) = (f_aero * v, f_roll * v, f_grade * v);
            return Flows {
                dv: p_wheel - aero - roll - grade - self.brake_w,
                aero,
                roll,
                grade,
                brake: self.brake_w,
                driveline,
                shaft,
                ..Flows::default()
            };
        }
        let vd = v.max(self.v_min);
        let f_trac = self.traction_force(p_wheel, v);
        // Exactly 0 when F·v = P_wheel holds mathematically (no rounding noise in slip and
        // shortfall).
        let exact = v >= self.v_min && f_trac.abs() < self.traction_limit_n;
        let residual = if exact { 0.0 } else { p_wheel - f_trac * v };
        let f_brake = self.brake_w / vd;
        Flows {
            dv: (f_trac - f_aero - f_roll - f_grade - f_brake) / self.m_eff,
            aero: f_aero * v,
            roll: f_roll * v,
            grade: f_grade * v,
            brake: f_brake * v,
            slip: residual.max(0.0),
            driveline,
            shaft,
            shortfall: (-residual).max(0.0),
        }
    }

    /// Settles the mode after an input or a stop: a vehicle at `v ≤ 0` is stopped (speed exactly
    /// 0) unless the net force at rest is positive. Then picks the form of the motion state ([`choose_form`](Self::choose_form)).
    fn settle(&mut self, x: &mut SVector<f64, N>) {
        if self.stopped || self.speed(x) <= 0.0 {
            self.kinetic = false;
            x[V] = 0.0;
            self.stopped = self.net_force_at_rest() <= 0.0;
        }
        self.choose_form(x, false);
    }

    /// Whether the vehicle is stopped.
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }
    /// Current road grade [-].
    pub fn grade(&self) -> f64 {
        self.grade
    }
    /// Pending position alarm \[m\] (∞ when none).
    pub fn alarm_m(&self) -> f64 {
        self.alarm_m
    }
    /// Vehicle mass \[kg\].
    pub fn mass_kg(&self) -> f64 {
        self.mass
    }
}

impl ContinuousSystem<N, G> for WheelsSystem {
    type Msg = Msg;

    fn input_ports(&self) -> &[PortDecl] {
        Wheels::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Wheels::PORTS.outputs
    }

    fn derivative(&self, _t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        let f = self.flows(x);
        dx[V] = f.dv;
        dx[X] = if self.stopped { 0.0 } else { self.speed(x) };
        dx[E_AERO] = f.aero;
        dx[E_ROLL] = f.roll;
        dx[E_GRADE] = f.grade;
        dx[E_BRAKE] = f.brake;
        dx[E_SLIP] = f.slip;
        dx[E_DRIVELINE] = f.driveline;
        dx[E_SHAFT] = f.shaft;
        dx[E_SHORTFALL] = f.shortfall;
    }

    fn zero_crossings(&self, _t: f64, x: &SVector<f64, N>, g: &mut SVector<f64, G>) {
        let v = self.speed(x);
        // Same sign as v − v_min in either form (and monotone with the conversion).
        g[G_VMIN] = if self.kinetic {
            x[V] - self.k_min
        } else {
            v - self.v_min
        };
        g[G_STOP] = v;
        g[G_ALARM] = x[X] - self.alarm_m;
        g[G_TRACTION] = self.wheel_w().abs() / v.max(self.v_min) - self.traction_limit_n;
    }

    fn directions(&self) -> [CrossingDirection; G] {
        [
            CrossingDirection::Either,
            CrossingDirection::Falling,
            CrossingDirection::Rising,
            CrossingDirection::Either,
        ]
    }

    fn on_input(&mut self, _t: f64, x: &mut SVector<f64, N>, bag: Bag<'_, Msg>) {
        let value = |p: InPort| bag.last_on(p).and_then(Msg::value);
        let finite = |p: InPort| value(p).filter(|v| v.is_finite());
        if let Some(p) = finite(Wheels::MOTOR_W) {
            self.motor_w = p;
        }
        if let Some(p) = finite(Wheels::ENGINE_W) {
            self.engine_w = p;
        }
        if let Some(p) = finite(Wheels::BRAKE_W) {
            self.brake_w = p.max(0.0);
        }
        if let Some(g) = finite(Wheels::GRADE_IN) {
            let theta = grade_angle(g);
            self.grade = g;
            (self.sin_theta, self.cos_theta) = theta.sin_cos();
        }
        if let Some(a) = value(Wheels::ALARM_M).filter(|a| !a.is_nan()) {
            self.alarm_m = a;
        }
        self.settle(x);
    }

    fn on_state_event(&mut self, _t: f64, x: &mut SVector<f64, N>, fired: &[bool; G]) {
        if fired[G_ALARM] {
            self.alarm_m = f64::INFINITY;
        }
        if fired[G_STOP] {
            self.kinetic = false;
            x[V] = 0.0;
            self.settle(x);
        } else if fired[G_VMIN] || fired[G_TRACTION] {
            // A regime boundary; the located state is past the surface.
            let falling = fired[G_VMIN] && self.kinetic;
            self.choose_form(x, falling);
        }
    }

    fn output(
        &self,
        _t: f64,
        x: &SVector<f64, N>,
        reason: OutputReason<G>,
        out: &mut Outbox<'_, Msg>,
    ) {
        if let OutputReason::StateEvent(f) = reason {
            if !(f[G_VMIN] || f[G_STOP] || f[G_ALARM]) && self.shaft_w() >= 0.0 {
                // The traction-limit event is silent while motoring; while regenerating it is
                // emitted so that the Controller re-plans before the regeneration outgrows
                // the tyre force (the shortfall, module docs).
                return;
            }
        }
        let stop = matches!(reason, OutputReason::StateEvent(f) if f[G_STOP]);
        let v = if stop { 0.0 } else { self.speed(x).max(0.0) };
        out.send(Wheels::SPEED_OUT, Msg::Value(v));
        out.send(Wheels::POSITION_OUT, Msg::Value(x[X]));
    }
}

/// The Wheels block: a [`Hybrid`] model of [`WheelsSystem`]; see the [module docs](self).
pub struct Wheels {
    inner: Hybrid<WheelsSystem, N, G>,
}

impl Wheels {
    /// Validates `params` and builds the block at t = 0, in state `v = initial_speed_mps`,
    /// `x = 0`, all inputs 0 (flat road, no alarm).
    pub fn new(params: &WheelsParams) -> Result<Self, WheelsError> {
        params.validate()?;
        let mut sys = WheelsSystem::new(params);
        let mut x0 = SVector::<f64, N>::zeros();
        x0[V] = params.initial_speed_mps;
        sys.settle(&mut x0);
        let config = HybridConfig {
            method: params.method,
            h_max_s: params.h_max_s,
            sample_period_s: Some(params.sample_period_s),
            ..HybridConfig::default()
        };
        Ok(Wheels {
            inner: Hybrid::new(sys, x0, config)?,
        })
    }

    /// The wrapped hybrid model (statistics, configuration).
    pub fn hybrid(&self) -> &Hybrid<WheelsSystem, N, G> {
        &self.inner
    }

    /// Counters of the hybrid layer.
    pub fn stats(&self) -> HybridStats {
        self.inner.stats()
    }

    /// Whether the vehicle is stopped (at the last transition).
    pub fn is_stopped(&self) -> bool {
        self.inner.system().is_stopped()
    }

    /// The state at `t` (≥ the last transition, not past the next internal event): a copy of
    /// the state integrated from the last transition with the block's own method and step.
    fn state_at(&self, t: Time) -> SVector<f64, N> {
        // Valid by construction (h_max > 0, finite times); on the impossible failure the state
        // of the last transition is the best answer.
        self.inner.state_at(t).unwrap_or(*self.inner.state())
    }

    /// Speed [m/s] at `t`.
    pub fn speed_mps(&self, t: Time) -> f64 {
        self.inner.system().speed(&self.state_at(t)).max(0.0)
    }
    /// Position \[m\] at `t`.
    pub fn position_m(&self, t: Time) -> f64 {
        self.state_at(t)[X]
    }
    /// Shaft energy received (motor + engine) \[J\] up to `t`.
    pub fn shaft_energy_j(&self, t: Time) -> f64 {
        self.state_at(t)[E_SHAFT]
    }
    /// Regenerative energy the shaft took beyond what the wheels gave up \[J\] up to `t` (0
    /// when the controller cuts regeneration at the `v_min` event; see the module docs).
    pub fn regen_shortfall_j(&self, t: Time) -> f64 {
        self.state_at(t)[E_SHORTFALL]
    }

    fn ledger_of(&self, x: &SVector<f64, N>, l: &mut Ledger) {
        let sys = self.inner.system();
        l.aero += x[E_AERO];
        l.rolling += x[E_ROLL];
        l.grade += x[E_GRADE];
        l.brakes += x[E_BRAKE];
        l.slip += x[E_SLIP];
        l.driveline_loss += x[E_DRIVELINE];
        l.regen_shortfall += x[E_SHORTFALL];
        l.kinetic_change += sys.kinetic_j(x) - 0.5 * sys.m_eff * sys.v0 * sys.v0;
    }
}

crate::forward_atomic!(Wheels, inner, Msg);

impl Block for Wheels {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }

    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        let x = self.state_at(t);
        self.ledger_of(&x, ledger);
    }

    fn probe(&self, t: Time, out: &mut Probe<'_>) {
        let x = self.state_at(t);
        let sys = self.inner.system();
        let v = sys.speed(&x).max(0.0);
        out.column("speed_mps", v);
        out.quantity(Quantity::Speed, v);
        out.column("position_m", x[X]);
        out.quantity(Quantity::Position, x[X]);
        out.column("grade", sys.grade);
        out.column("shaft_w", sys.shaft_w());
        out.column("brake_w", sys.brake_w);
        out.column("stopped", if sys.stopped { 1.0 } else { 0.0 });
        out.column("regen_shortfall_j", x[E_SHORTFALL]);
    }
}

impl BlockType for Wheels {
    const NAME: &'static str = "Wheels";
    type Params = WheelsParams;
    fn validate(params: &WheelsParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers the road load, the driveline efficiency and `v_min` (the Driver's feed-forward,
    /// the Controller's driveline and traction limits).
    fn describe(params: &WheelsParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.wheels, || WheelFacts {
            road_load: params.road_load.clone(),
            driveline_eff: params.driveline_eff,
            v_min_mps: params.v_min_mps,
        });
    }
    fn build(params: &WheelsParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Wheels::new(params).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devs::{Coupled, Simulation};
    use crate::powertrain::road_load::{DriveType, RotatingMass, Traction};
    use approx::assert_relative_eq;

    /// RK4 at h = 0.01 s against the closed-form coast-down (speed and distance), relative.
    const COAST_REL_TOL: f64 = 1e-6;
    /// Closure of the wheels' own ledger at h = 0.01 s, relative to the shaft energy.
    const LEDGER_REL_TOL: f64 = 1e-9;
    /// Closure when a constant brake or regeneration power is held into the stop (dv/dt ∝ 1/v
    /// below a few m/s: fixed-step RK4 at 0.01 s is far less accurate there; module docs).
    const STIFF_LEDGER_REL_TOL: f64 = 1e-5;
    /// Closure after a launch from rest at a constant 20 kW (dv/dt = P/(m·v) from v_min: the
    /// stiffest case for fixed-step RK4 at 0.01 s; measured 1.7e-3).
    const LAUNCH_LEDGER_REL_TOL: f64 = 5e-3;
    /// Grade work and distance are integrated as one linear invariant: rounding only.
    const GRADE_REL_TOL: f64 = 1e-12;
    /// Located event positions [m] (event tolerance 1e-9 s × 10 m/s, plus rounding).
    const EVENT_POSITION_TOL_M: f64 = 1e-7;

    const PORTS: [&str; 5] = ["motor_w", "engine_w", "brake_w", "grade", "alarm_m"];

    fn car() -> RoadLoad {
        RoadLoad {
            mass_kg: 1500.0,
            rotating_mass: RotatingMass::Equivalent(40.0),
            drag_coef: 0.3,
            frontal_area_m2: 2.2,
            air_density_kg_m3: 1.2,
            rolling_coef: 0.009,
            g_mps2: 9.81,
            traction: None,
        }
    }

    fn params(v0: f64) -> WheelsParams {
        WheelsParams {
            initial_speed_mps: v0,
            ..WheelsParams::new(car())
        }
    }

    /// The block alone, every input a root input of the same name, outputs `speed_mps` and
    /// `position_m` recorded.
    fn rig(p: &WheelsParams) -> Simulation<Msg> {
        let mut top = Coupled::new("top");
        for name in PORTS {
            top.add_input(name);
            top.connect(name, format!("w.{name}"));
        }
        top.add_output("speed_mps").add_output("position_m");
        top.add_atomic("w", Wheels::new(p).unwrap());
        top.connect("w.speed_mps", "speed_mps")
            .connect("w.position_m", "position_m");
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        sim
    }

    fn at(t: f64) -> Time {
        Time::from_secs(t).unwrap()
    }

    fn inject(sim: &mut Simulation<Msg>, t: f64, port: &str, v: f64) {
        sim.inject_named(at(t), port, Msg::Value(v)).unwrap();
    }

    fn wheels(sim: &Simulation<Msg>) -> &Wheels {
        sim.model::<Wheels>(sim.find_model("top.w").unwrap())
            .unwrap()
    }

    /// `(time, speed, position)` per output instant (speed and position are sent together).
    fn trace(sim: &mut Simulation<Msg>) -> Vec<(Time, f64, f64)> {
        let out = sim.take_outputs();
        out.chunks(2)
            .map(|c| {
                assert_eq!((c[0].port, c[1].port, c[0].time), (0, 1, c[1].time));
                (
                    c[0].time,
                    c[0].value.value().unwrap(),
                    c[1].value.value().unwrap(),
                )
            })
            .collect()
    }

    fn ledger(sim: &Simulation<Msg>, t: f64) -> Ledger {
        let mut l = Ledger::default();
        wheels(sim).ledger(at(t), &mut l);
        l
    }

    /// Sinks of the wheels' own balance: driveline + slip + road work + brakes + ΔKE.
    fn wheel_sinks(l: &Ledger) -> f64 {
        l.driveline_loss + l.slip + l.aero + l.rolling + l.grade + l.brakes + l.kinetic_change
    }

    #[test]
    fn params_parse_validate_and_name_fields() {
        let p: WheelsParams = ron::from_str(
            "(road_load: (mass_kg: 1500.0, drag_coef: 0.3, frontal_area_m2: 2.2, \
             rolling_coef: 0.008), driveline_eff: 0.95, initial_speed_mps: 3.0)",
        )
        .unwrap();
        p.validate().unwrap();
        assert_eq!(p.sample_period_s, 0.1);
        assert!(ron::from_str::<WheelsParams>(
            "(road_load: (mass_kg: 1.0, drag_coef: 0.3, \
             frontal_area_m2: 2.2, rolling_coef: 0.008), drivline_eff: 0.9)"
        )
        .is_err());
        let bad = |f: fn(&mut WheelsParams)| {
            let mut p = params(0.0);
            f(&mut p);
            p.validate().unwrap_err().to_string()
        };
        assert!(bad(|p| p.driveline_eff = 1.1).starts_with("driveline_eff"));
        assert!(bad(|p| p.v_min_mps = 0.0).starts_with("v_min_mps"));
        assert!(bad(|p| p.initial_speed_mps = -1.0).starts_with("initial_speed_mps"));
        assert!(bad(|p| p.h_max_s = f64::NAN).starts_with("h_max_s"));
        assert!(bad(|p| p.sample_period_s = 0.0).starts_with("sample_period_s"));
        assert!(bad(|p| p.road_load.mass_kg = 0.0).starts_with("road_load.mass_kg"));
        assert!(Wheels::new(&{
            let mut p = params(0.0);
            p.driveline_eff = 0.0;
            p
        })
        .is_err());
    }

    #[test]
    fn coast_down_matches_closed_form() {
        let v0 = 30.0;
        let p = params(v0);
        let cd = p.road_load.coast_down(v0).unwrap();
        let mut sim = rig(&p);
        let t_end = 60.0;
        sim.run_until(at(t_end)).unwrap();
        let tr = trace(&mut sim);
        let mut checked = 0;
        for &(t, v, x) in &tr {
            let t = t.as_secs();
            if t % 0.1 > 1e-9 && 0.1 - t % 0.1 > 1e-9 {
                continue; // the v_min event
            }
            assert_relative_eq!(v, cd.speed_at(t), max_relative = COAST_REL_TOL);
            assert_relative_eq!(x, cd.distance_at(t), max_relative = COAST_REL_TOL);
            checked += 1;
        }
        assert_eq!(checked, 601);
        // Extrapolation between transitions (ledger/probe path) at a non-sample time.
        let mut sim = rig(&p);
        sim.run_until(at(12.345)).unwrap();
        let w = wheels(&sim);
        assert!(w.hybrid().last_time() < at(12.345));
        assert_relative_eq!(
            w.speed_mps(at(12.345)),
            cd.speed_at(12.345),
            max_relative = COAST_REL_TOL
        );
        assert_relative_eq!(
            w.position_m(at(12.345)),
            cd.distance_at(12.345),
            max_relative = COAST_REL_TOL
        );
        let (mut probe, mut q) = (Vec::new(), crate::powertrain::block::Quantities::default());
        w.probe(
            at(12.345),
            &mut crate::powertrain::block::Probe::new(&mut probe, &mut q),
        );
        assert_eq!(probe[0].0, "speed_mps");
        assert_relative_eq!(
            probe[0].1,
            cd.speed_at(12.345),
            max_relative = COAST_REL_TOL
        );
        // The coast-down's energy: ΔKE = −(aero + rolling), nothing else.
        let l = ledger(&sim, 12.345);
        assert_eq!(
            (l.slip, l.brakes, l.grade, l.driveline_loss),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert!(l.aero > 0.0 && l.rolling > 0.0 && l.kinetic_change < 0.0);
        assert!(wheel_sinks(&l).abs() <= LEDGER_REL_TOL * l.kinetic_change.abs());
    }

    #[test]
    fn coast_down_stops_at_the_closed_form_stop_time() {
        let v0 = 12.0;
        let p = params(v0);
        let cd = p.road_load.coast_down(v0).unwrap();
        let mut sim = rig(&p);
        sim.run_until(at(cd.stop_time_s() + 5.0)).unwrap();
        let tr = trace(&mut sim);
        let stop = tr.iter().position(|&(_, v, _)| v == 0.0).unwrap();
        let (t_stop, _, x_stop) = tr[stop];
        assert_relative_eq!(
            t_stop.as_secs(),
            cd.stop_time_s(),
            max_relative = COAST_REL_TOL
        );
        assert_relative_eq!(x_stop, cd.stop_distance_m(), max_relative = COAST_REL_TOL);
        assert!(wheels(&sim).is_stopped());
    }

    #[test]
    fn constant_grade_work_is_m_g_sin_theta_times_distance() {
        let grade = 0.06;
        let mut sim = rig(&params(20.0));
        inject(&mut sim, 0.0, "grade", grade);
        inject(&mut sim, 0.0, "motor_w", 40_000.0);
        sim.run_until(at(30.0)).unwrap();
        let l = ledger(&sim, 30.0);
        let x = wheels(&sim).position_m(at(30.0));
        let rl = car();
        let expected = rl.mass_kg * rl.g_mps2 * grade_angle(grade).sin() * x;
        assert!(x > 500.0);
        assert_relative_eq!(l.grade, expected, max_relative = GRADE_REL_TOL);
        // Downhill: negative grade work (potential energy released).
        let mut sim = rig(&params(20.0));
        inject(&mut sim, 0.0, "grade", -grade);
        sim.run_until(at(10.0)).unwrap();
        let l = ledger(&sim, 10.0);
        let x = wheels(&sim).position_m(at(10.0));
        assert_relative_eq!(
            l.grade,
            -rl.mass_kg * rl.g_mps2 * grade_angle(grade).sin() * x,
            max_relative = GRADE_REL_TOL
        );
    }

    fn ke0_of(v: f64) -> f64 {
        0.5 * car().effective_mass_kg() * v * v
    }

    #[test]
    fn stops_at_zero_without_negative_speed_or_chatter_and_moves_off() {
        let p = params(8.0);
        let mut sim = rig(&p);
        inject(&mut sim, 0.0, "brake_w", 10_000.0);
        sim.run_until(at(10.0)).unwrap();
        let tr = trace(&mut sim);
        assert!(tr.iter().all(|&(_, v, _)| v >= 0.0));
        let stop = tr.iter().position(|&(_, v, _)| v == 0.0).unwrap();
        let (t_stop, _, x_stop) = tr[stop];
        assert!(t_stop < at(6.0), "stopped at {t_stop}");
        assert!(t_stop.ticks() % Time::from_secs(0.1).unwrap().ticks() != 0);
        // Events: v_min and the stop, nothing else.
        let w = wheels(&sim);
        assert_eq!(w.stats().state_events, 2);
        assert!(w.is_stopped());
        // While stopped (brake still held): only samples, speed 0, position frozen.
        let after: Vec<_> = tr[stop + 1..].to_vec();
        let period = Time::from_secs(0.1).unwrap().ticks();
        assert!(after
            .iter()
            .all(|&(t, v, x)| v == 0.0 && x == x_stop && t.ticks() % period == 0));
        let samples_after = (100 - t_stop.ticks() / period) as usize;
        assert_eq!(after.len(), samples_after);
        let samples_before = w.stats().samples;
        // All the kinetic energy went into brakes, aero and rolling.
        let l = ledger(&sim, 10.0);
        let ke0 = ke0_of(8.0);
        assert_relative_eq!(l.kinetic_change, -ke0, max_relative = 1e-12);
        assert!(wheel_sinks(&l).abs() <= STIFF_LEDGER_REL_TOL * ke0);
        assert!(l.brakes > 0.0);
        // Uphill with too little power and the brake released: still stopped, power into slip.
        inject(&mut sim, 10.0, "brake_w", 0.0);
        inject(&mut sim, 10.0, "grade", 0.1);
        inject(&mut sim, 10.0, "motor_w", 100.0);
        sim.run_until(at(12.0)).unwrap();
        let w = wheels(&sim);
        assert!(w.is_stopped());
        assert_eq!(w.stats().state_events, 2);
        assert_eq!(w.stats().samples, samples_before + 20);
        let l2 = ledger(&sim, 12.0);
        assert_relative_eq!(l2.slip - l.slip, 200.0, max_relative = 1e-12);
        // Enough power: moves off, forward only.
        inject(&mut sim, 12.0, "motor_w", 20_000.0);
        sim.run_until(at(15.0)).unwrap();
        let w = wheels(&sim);
        assert!(!w.is_stopped());
        assert!(w.speed_mps(at(15.0)) > 1.0 && w.position_m(at(15.0)) > x_stop + 1.0);
        let l3 = ledger(&sim, 15.0);
        let shaft = w.shaft_energy_j(at(15.0));
        assert_relative_eq!(shaft, 8.0 * 0.0 + 200.0 + 60_000.0, max_relative = 1e-12);
        let err = (shaft - wheel_sinks(&l3)).abs() / shaft.max(ke0);
        assert!(err <= LAUNCH_LEDGER_REL_TOL, "{err:e}");
    }

    /// In the power-driven regime `dK/dt` is the sum of the booked flows: every RK45 step
    /// changes `K` by exactly the booked energies, so the ledger closes to rounding even at a
    /// loose tolerance (which only costs trace accuracy).
    #[test]
    fn kinetic_form_closes_the_ledger_whatever_the_tolerance() {
        let run = |rtol: f64| {
            let p = WheelsParams {
                method: Method::Rk45 { rtol, atol: rtol },
                h_max_s: 1.0,
                sample_period_s: 1.0,
                driveline_eff: 0.95,
                ..params(10.0)
            };
            let mut sim = rig(&p);
            inject(&mut sim, 0.0, "motor_w", 30_000.0);
            inject(&mut sim, 10.0, "motor_w", -10_000.0);
            inject(&mut sim, 10.0, "brake_w", 5_000.0);
            inject(&mut sim, 12.0, "grade", 0.05);
            sim.run_until(at(15.0)).unwrap();
            let l = ledger(&sim, 15.0);
            let w = wheels(&sim);
            let shaft = w.shaft_energy_j(at(15.0));
            (shaft, l, w.speed_mps(at(15.0)), w.stats().steps.accepted)
        };
        let (shaft, l, v_loose, steps_loose) = run(1e-3);
        assert_relative_eq!(
            shaft,
            30_000.0 * 10.0 - 10_000.0 * 5.0,
            max_relative = 1e-12
        );
        let err = (shaft - wheel_sinks(&l)).abs() / shaft.abs();
        assert!(err <= GRADE_REL_TOL, "closure {err:e} at rtol 1e-3");
        assert_eq!((l.slip, l.regen_shortfall), (0.0, 0.0));
        assert!(l.brakes > 0.0 && l.grade > 0.0);
        let (_, _, v_tight, steps_tight) = run(1e-10);
        assert!(
            steps_loose < steps_tight,
            "{steps_loose} vs {steps_tight} steps"
        );
        assert_relative_eq!(v_loose, v_tight, max_relative = 1e-4);
    }

    #[test]
    fn ledger_closes_with_driveline_traction_limit_regen_and_grades() {
        let mut p = params(0.0);
        p.driveline_eff = 0.92;
        p.road_load.traction = Some(Traction {
            friction_coef: 0.3,
            drive_axle_weight_frac: 0.6,
            cg_height_m: 0.5,
            wheelbase_m: 2.6,
            drive: DriveType::Fwd,
        });
        let mut sim = rig(&p);
        // Launch: slip below v_min and at the traction limit.
        inject(&mut sim, 0.0, "motor_w", 60_000.0);
        inject(&mut sim, 3.0, "engine_w", 20_000.0);
        inject(&mut sim, 7.5, "grade", 0.04);
        inject(&mut sim, 12.0, "engine_w", 0.0);
        inject(&mut sim, 12.0, "motor_w", -15_000.0); // regen at speed
        inject(&mut sim, 14.25, "grade", -0.03);
        inject(&mut sim, 16.0, "motor_w", 0.0);
        inject(&mut sim, 16.0, "brake_w", 25_000.0);
        inject(&mut sim, 19.0, "brake_w", 0.0);
        sim.run_until(at(30.0)).unwrap();
        let w = wheels(&sim);
        assert!(w.speed_mps(at(30.0)) > 5.0);
        let l = ledger(&sim, 30.0);
        let shaft = w.shaft_energy_j(at(30.0));
        let expected = 60_000.0 * 12.0 + 20_000.0 * 9.0 - 15_000.0 * 4.0;
        assert_relative_eq!(shaft, expected, max_relative = 1e-12);
        assert!(l.slip > 0.0 && l.driveline_loss > 0.0 && l.brakes > 0.0);
        assert!(l.slip >= 0.0);
        assert_eq!(w.regen_shortfall_j(at(30.0)), 0.0);
        let err = (shaft - wheel_sinks(&l)).abs() / shaft.abs();
        assert!(err <= LEDGER_REL_TOL, "wheels ledger error {err:e}");
        // Driveline loss: (1 − η) motoring, (1/η − 1) regenerating.
        let dl = (1.0 - 0.92) * (60_000.0 * 12.0 + 20_000.0 * 9.0) + (1.0 / 0.92 - 1.0) * 60_000.0;
        assert_relative_eq!(l.driveline_loss, dl, max_relative = 1e-12);
    }

    #[test]
    fn regen_below_v_min_is_reported_as_shortfall_not_negative_slip() {
        let mut sim = rig(&params(3.0));
        inject(&mut sim, 0.0, "motor_w", -5_000.0); // never cut: regen into standstill
        sim.run_until(at(5.0)).unwrap();
        let tr = trace(&mut sim);
        // The v_min event is emitted (speed ≈ v_min, off the sample grid).
        let period = Time::from_secs(0.1).unwrap().ticks();
        assert!(tr
            .iter()
            .any(|&(t, v, _)| t.ticks() % period != 0 && (v - 0.1).abs() < 1e-6));
        let w = wheels(&sim);
        assert!(w.is_stopped());
        let l = ledger(&sim, 5.0);
        let short = w.regen_shortfall_j(at(5.0));
        let shaft = w.shaft_energy_j(at(5.0));
        assert!(short > 0.0 && l.slip.abs() < 1e-6);
        let err = (shaft + short - wheel_sinks(&l)).abs() / shaft.abs();
        assert!(err <= STIFF_LEDGER_REL_TOL, "{err:e}");
    }

    #[test]
    fn alarm_fires_once_at_the_position() {
        let mut p = params(10.0);
        p.road_load.drag_coef = 0.0;
        p.road_load.rolling_coef = 0.0;
        let mut sim = rig(&p);
        inject(&mut sim, 0.0, "alarm_m", 53.3);
        inject(&mut sim, 7.0, "alarm_m", 5.0); // behind: never fires
        sim.run_until(at(10.0)).unwrap();
        let tr = trace(&mut sim);
        let period = Time::from_secs(0.1).unwrap().ticks();
        let events: Vec<_> = tr
            .iter()
            .filter(|(t, _, _)| t.ticks() % period != 0)
            .collect();
        assert_eq!(events.len(), 1);
        let (t, v, x) = *events[0];
        assert!((x - 53.3).abs() < EVENT_POSITION_TOL_M);
        assert!((t.as_secs() - 5.33).abs() < 1e-9 && v == 10.0);
        assert_eq!(wheels(&sim).hybrid().system().alarm_m(), 5.0);
    }
}
