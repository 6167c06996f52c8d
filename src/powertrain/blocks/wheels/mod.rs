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
//! * `P_shaft = motor_w + engine_w + front_w + rear_w` (held inputs, W; `front_w`/`rear_w`
//!   are the axles' machines of a two-machine drive).
//! * `P_wheel = η·P_shaft` when `P_shaft ≥ 0`, `P_shaft/η` when regenerating: the driveline
//!   loss `P_shaft − P_wheel` is ≥ 0 both ways.
//! * `F_trac = P_wheel / max(v, v_min)`, clamped to `±` the traction limit at the hubs
//!   ([`RoadLoad::hub_force_limit_n`]: `(m_eff·T − m_rot·F_road)/m` with `T` the tyres' limit
//!   `m·a_trac` × `cos θ` on a grade and `F_road` the rolling and grade load, since the
//!   rotating inertia is turned by the torque, not through the grip); the tyres deliver
//!   `F_trac·v`. With
//!   `traction.front_weight_frac` the limit is per axle instead: for the held division of the
//!   shaft powers between the axles (`front_w`, `rear_w`, and `motor_w + engine_w` on the
//!   `drive` axle), each axle at most `μ·N` with static load transfer
//!   ([`RoadLoad::axle_traction_limit_n`], at the hubs likewise), re-evaluated at every input. Without it,
//!   `front_w` and `rear_w` drive the wheels under the single limit of `traction`.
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
//! An input that leaves a motoring wheel power beyond the traction limit at the current speed
//! (`P_wheel/max(v, v_min)` above it) is answered at once with `speed_mps` and `position_m`
//! (an output right after the input, [`HybridConfig::output_on_input`]): the Driver plans its
//! drive power within the grip at the speed it knows (its traction bound), so a plan made
//! from a predicted speed that the vehicle has not reached is re-planned from the true one at
//! the same instant, before any slip. Inputs within the limit, and regeneration, get no
//! answer; a full-pedal override answered this way is unchanged (the Driver holds it).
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
use crate::devs::Time;
use crate::ode::{Hybrid, HybridConfig, HybridError, HybridStats, Method};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Quantity};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::param::{self, ParamError};
use crate::powertrain::physics::road_load::{RoadLoad, RoadLoadError};
use crate::powertrain::signal::{Msg, GRADE, POSITION_M, POWER_W, SPEED_MPS};
use crate::powertrain::vehicle::{Vehicle, WheelFacts};

mod system;
#[cfg(test)]
mod tests;

pub use system::WheelsSystem;
use system::{
    E_AERO, E_BRAKE, E_DRIVELINE, E_GRADE, E_ROLL, E_SHAFT, E_SHORTFALL, E_SLIP, G, N, V, X,
};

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
        /// Input `front_w`: front-axle machine shaft power \[W\] (two machines; per-axle
        /// traction with `traction.front_weight_frac`).
        FRONT_W: "front_w", POWER_W, Need::OneOf(TRACTION);
        /// Input `rear_w`: rear-axle machine shaft power \[W\].
        REAR_W: "rear_w", POWER_W, Need::OneOf(TRACTION);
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
    /// An invalid `road_load` parameter (quoted in the message, so not also a `source()`:
    /// each message once).
    #[error("road_load.{0}")]
    RoadLoad(RoadLoadError),
    /// The hybrid layer refused the configuration (quoted, so not also a `source()`).
    #[error("wheels integration: {0}")]
    Hybrid(HybridError),
}

impl From<RoadLoadError> for WheelsError {
    fn from(e: RoadLoadError) -> Self {
        WheelsError::RoadLoad(e)
    }
}

impl From<HybridError> for WheelsError {
    fn from(e: HybridError) -> Self {
        WheelsError::Hybrid(e)
    }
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

/// Largest accepted speed parameter \[m/s\] (`initial_speed_mps`, `v_min_mps`): 540 km/h,
/// the drive cycles' ceiling ([`MAX_SPEED_MPS`](crate::cycle::MAX_SPEED_MPS)).
pub const MAX_SPEED_MPS: f64 = crate::cycle::MAX_SPEED_MPS;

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
        require(
            "v_min_mps",
            v,
            v > 0.0 && v <= MAX_SPEED_MPS,
            "must be in (0, 150] m/s",
        )?;
        let v0 = self.initial_speed_mps;
        require(
            "initial_speed_mps",
            v0,
            (0.0..=MAX_SPEED_MPS).contains(&v0),
            "must be in [0, 150] m/s",
        )?;
        super::check_numerics(&self.method, self.h_max_s, self.sample_period_s)
            .map_err(WheelsError::Invalid)?;
        Ok(())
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
            output_on_input: true,
            // RK45: the ledger's energies are quadratures of flows that depend on the motion
            // state and the held inputs only (no stage states are formed for them).
            quadratures_from: Some(system::E_AERO),
            // RK45: steps end just past the predicted regime boundaries (v_min, the traction
            // limit, the stop) instead of reaching across them and being rejected.
            anticipate_crossings: true,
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
    fn time_steps(params: &WheelsParams) -> Vec<(&'static str, f64)> {
        vec![
            ("h_max_s", params.h_max_s),
            ("sample_period_s", params.sample_period_s),
        ]
    }
    fn build(params: &WheelsParams, _ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Wheels::new(params).map_err(BlockError::invalid)
    }
}
