//! The continuous system inside the [`Wheels`](super::Wheels): the state (speed or kinetic
//! energy, position, the ledger's energies), the force laws, the state events and the outputs.

use nalgebra::SVector;

use crate::devs::{Bag, InPort, Outbox, PortDecl};
use crate::ode::{ContinuousSystem, CrossingDirection, OutputReason};
use crate::powertrain::physics::road_load::{grade_angle, DriveType, RoadLoad};
use crate::powertrain::signal::Msg;

use super::{Wheels, WheelsParams};

/// Number of ODE states.
pub(super) const N: usize = 10;
/// Number of zero-crossing functions.
pub(super) const G: usize = 4;

/// Index of the motion state: the speed [m/s] at low speed, the kinetic energy
/// `½·m_eff·v²` \[J\] above `v_min` (module docs, "Kinetic-energy form").
pub(super) const V: usize = 0;
/// Position \[m\].
pub(super) const X: usize = 1;
/// Aerodynamic work \[J\].
pub(super) const E_AERO: usize = 2;
/// Rolling-resistance work \[J\].
pub(super) const E_ROLL: usize = 3;
/// Grade work (potential energy gained) \[J\].
pub(super) const E_GRADE: usize = 4;
/// Friction-brake work \[J\].
pub(super) const E_BRAKE: usize = 5;
/// Slip \[J\].
pub(super) const E_SLIP: usize = 6;
/// Driveline loss \[J\].
pub(super) const E_DRIVELINE: usize = 7;
/// Shaft energy received \[J\].
pub(super) const E_SHAFT: usize = 8;
/// Regeneration shortfall \[J\] (see the module docs).
pub(super) const E_SHORTFALL: usize = 9;

/// Zero-crossing index: `v − v_min`.
pub(super) const G_VMIN: usize = 0;
/// Zero-crossing index: `v` (stop).
pub(super) const G_STOP: usize = 1;
/// Zero-crossing index: `x − alarm`.
pub(super) const G_ALARM: usize = 2;
/// Zero-crossing index: `|P_wheel|/max(v, v_min) − F_limit` (entering or leaving the traction
/// limit: a kink in the force law, located so that no RK4 step straddles it; silent).
pub(super) const G_TRACTION: usize = 3;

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
    pub(super) mass: f64,
    pub(super) m_eff: f64,
    pub(super) drag: f64,
    pub(super) mg: f64,
    pub(super) crr: f64,
    /// The tyres' traction limit on the level \[N\] (single limit; per-axle limits are
    /// recomputed from `axles`), ∞ without one.
    pub(super) level_tyre_n: f64,
    /// The road load with the traction limit \[N\] (the Wheels', for the hub conversion).
    pub(super) road_load: RoadLoad,
    /// The traction limit at the hubs now \[N\] (`update_traction_limit`).
    pub(super) traction_limit_n: f64,
    pub(super) eta: f64,
    pub(super) v_min: f64,
    pub(super) v0: f64,
    // held inputs
    pub(super) motor_w: f64,
    pub(super) engine_w: f64,
    /// Front- and rear-axle shaft powers \[W\] (two machines).
    pub(super) front_w: f64,
    pub(super) rear_w: f64,
    /// Whether `front_w` or `rear_w` has been received (they join the shaft power from then
    /// on; before, the shaft power is `motor_w + engine_w` exactly as without them).
    pub(super) axle_inputs: bool,
    /// Per-axle traction (`traction.front_weight_frac` set): the road load for the limit, and
    /// the front share of `motor_w + engine_w` (1 FWD, 0 RWD, the static front weight AWD).
    pub(super) axles: Option<(RoadLoad, f64)>,
    pub(super) brake_w: f64,
    pub(super) grade: f64,
    pub(super) cos_theta: f64,
    pub(super) sin_theta: f64,
    pub(super) alarm_m: f64,
    pub(super) stopped: bool,
    /// Kinetic-energy form: `x[V]` is `½·m_eff·v²` (else the speed).
    pub(super) kinetic: bool,
    /// `½·m_eff·v_min²` \[J\].
    pub(super) k_min: f64,
    /// The last input left a motoring power beyond the traction limit at the speed of the
    /// instant: the block answers it with its speed at once (module docs, "Events and
    /// outputs").
    pub(super) beyond_grip: bool,
}

impl WheelsSystem {
    pub(super) fn new(p: &WheelsParams) -> Self {
        let rl = &p.road_load;
        let mut w = WheelsSystem {
            mass: rl.mass_kg,
            m_eff: rl.effective_mass_kg(),
            drag: rl.drag_factor(),
            mg: rl.mass_kg * rl.g_mps2,
            crr: rl.rolling_coef,
            level_tyre_n: rl.traction_force_limit_n().unwrap_or(f64::INFINITY),
            road_load: rl.clone(),
            traction_limit_n: f64::INFINITY,
            eta: p.driveline_eff,
            v_min: p.v_min_mps,
            v0: p.initial_speed_mps,
            motor_w: 0.0,
            engine_w: 0.0,
            front_w: 0.0,
            rear_w: 0.0,
            axle_inputs: false,
            axles: rl
                .traction
                .as_ref()
                .and_then(|t| t.front_weight_frac.map(|phi| (t.drive, phi)))
                .map(|(drive, phi)| {
                    let share = match drive {
                        DriveType::Fwd => 1.0,
                        DriveType::Rwd => 0.0,
                        DriveType::Awd => phi,
                    };
                    (rl.clone(), share)
                }),
            brake_w: 0.0,
            grade: 0.0,
            cos_theta: 1.0,
            sin_theta: 0.0,
            alarm_m: f64::INFINITY,
            stopped: false,
            kinetic: false,
            k_min: 0.5 * rl.effective_mass_kg() * p.v_min_mps * p.v_min_mps,
            beyond_grip: false,
        };
        w.update_traction_limit();
        w
    }

    /// Speed [m/s] in state `x`.
    #[inline]
    pub(super) fn speed(&self, x: &SVector<f64, N>) -> f64 {
        if self.kinetic {
            (2.0 * x[V].max(0.0) / self.m_eff).sqrt()
        } else {
            x[V]
        }
    }

    /// Kinetic energy `½·m_eff·v²` \[J\] in state `x`.
    pub(super) fn kinetic_j(&self, x: &SVector<f64, N>) -> f64 {
        if self.kinetic {
            x[V]
        } else {
            0.5 * self.m_eff * x[V] * x[V]
        }
    }

    /// Whether the tyres pass the wheel power on exactly (`F_trac·v = P_wheel`: at or above
    /// `v_min`, below the traction limit), the regime of the kinetic-energy form.
    pub(super) fn power_driven(&self, v: f64) -> bool {
        v >= self.v_min && self.wheel_w().abs() / v.max(self.v_min) < self.traction_limit_n
    }

    /// Picks the form of the motion state for the current regime (module docs): kinetic
    /// energy while power-driven, the speed otherwise; `falling_vmin` forces the speed form
    /// (a located fall through `v_min`, whose state may round back onto the upper side).
    pub(super) fn choose_form(&mut self, x: &mut SVector<f64, N>, falling_vmin: bool) {
        let v = self.speed(x);
        let kinetic = !self.stopped && !falling_vmin && self.power_driven(v);
        self.set_form(x, kinetic);
    }

    /// Switches the motion state to the kinetic-energy form (`kinetic`) or to the speed,
    /// converting `x[V]`. The converted value stays on its side of `v_min` (rounding could
    /// otherwise put it back across and fire the crossing again).
    pub(super) fn set_form(&mut self, x: &mut SVector<f64, N>, kinetic: bool) {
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

    pub(super) fn shaft_w(&self) -> f64 {
        let p = self.motor_w + self.engine_w;
        if self.axle_inputs {
            p + self.front_w + self.rear_w
        } else {
            p
        }
    }

    /// The traction limit at the hubs for the held grade and powers: the tyres' limit × `cos θ`
    /// (the normal load on the grade) — with per-axle traction, for the current division of
    /// the shaft powers between the axles — converted to the hubs against the rolling and
    /// grade load ([`RoadLoad::hub_force_limit_n`]; the aerodynamic share, at most
    /// `(m_eff − m)/m·F_aero`, is left out).
    /// Held between inputs, like the powers.
    fn update_traction_limit(&mut self) {
        let braking = self.shaft_w() < 0.0;
        let tyre = match &self.axles {
            None => self.level_tyre_n,
            Some((rl, share)) => {
                let common = self.motor_w + self.engine_w;
                let front = (self.front_w + share * common).abs();
                let rear = (self.rear_w + (1.0 - share) * common).abs();
                let r = if front + rear > 0.0 && (front + rear).is_finite() {
                    front / (front + rear)
                } else {
                    *share
                };
                rl.axle_traction_limit_n(r, braking)
                    .unwrap_or(f64::INFINITY)
            }
        };
        let road = self.rolling_n() + self.grade_n();
        self.traction_limit_n = if tyre.is_finite() {
            self.road_load
                .hub_force_limit_n(tyre * self.cos_theta, road)
        } else {
            f64::INFINITY
        };
    }

    /// Wheel power [W] after the driveline.
    pub(super) fn wheel_w(&self) -> f64 {
        let p = self.shaft_w();
        if p >= 0.0 {
            self.eta * p
        } else {
            p / self.eta
        }
    }

    pub(super) fn traction_force(&self, p_wheel: f64, v: f64) -> f64 {
        let lim = self.traction_limit_n;
        (p_wheel / v.max(self.v_min)).clamp(-lim, lim)
    }

    pub(super) fn rolling_n(&self) -> f64 {
        self.mg * self.crr * self.cos_theta
    }

    pub(super) fn grade_n(&self) -> f64 {
        self.mg * self.sin_theta
    }

    /// Net force at rest \[N\]: traction at `v = 0` minus rolling, grade and the brake holding
    /// with its force at `v_min`. The vehicle moves off when it is positive.
    pub(super) fn net_force_at_rest(&self) -> f64 {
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
    pub(super) fn settle(&mut self, x: &mut SVector<f64, N>) {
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

/// Names of the states, by index (errors).
const STATE_NAMES: [&str; N] = [
    "speed_mps (or kinetic energy J)",
    "position_m",
    "aero_j",
    "rolling_j",
    "grade_j",
    "brake_j",
    "slip_j",
    "driveline_j",
    "shaft_j",
    "regen_shortfall_j",
];

impl ContinuousSystem<N, G> for WheelsSystem {
    type Msg = Msg;

    fn state_name(&self, i: usize) -> &'static str {
        STATE_NAMES.get(i).copied().unwrap_or("?")
    }

    fn input_ports(&self) -> &[PortDecl] {
        Wheels::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Wheels::PORTS.outputs
    }

    fn derivative(&self, _t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        // Reads the motion state `x[V]` only: the position and the ledger's energies are never
        // read here (the energies are declared quadratures, `HybridConfig::quadratures_from`,
        // whose stage values RK45 does not form).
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

    /// In the speed form the force law changes at `v_min` (`F = P/max(v, v_min)`) and at
    /// the traction limit (the clamp): steps end just past those crossings. The kinetic-energy
    /// form holds its flows across its boundaries (module docs), and the stop and the alarm
    /// change no force law.
    fn kinks(&self) -> [bool; G] {
        let speed_form = !self.kinetic && !self.stopped;
        let mut k = [false; G];
        k[G_VMIN] = speed_form;
        k[G_TRACTION] = speed_form;
        k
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
        if let Some(p) = finite(Wheels::FRONT_W) {
            self.front_w = p;
            self.axle_inputs = true;
        }
        if let Some(p) = finite(Wheels::REAR_W) {
            self.rear_w = p;
            self.axle_inputs = true;
        }
        if let Some(p) = finite(Wheels::BRAKE_W) {
            self.brake_w = p.max(0.0);
        }
        if let Some(g) = finite(Wheels::GRADE_IN) {
            let theta = grade_angle(g);
            self.grade = g;
            (self.sin_theta, self.cos_theta) = theta.sin_cos();
        }
        self.update_traction_limit();
        if let Some(a) = value(Wheels::ALARM_M).filter(|a| !a.is_nan()) {
            self.alarm_m = a;
        }
        self.settle(x);
        let p = self.wheel_w();
        self.beyond_grip = p > 0.0 && p / self.speed(x).max(self.v_min) > self.traction_limit_n;
    }

    /// A motoring power beyond the traction limit is answered with the speed at once, so
    /// that a Driver planning within the grip re-plans from the true speed.
    fn output_after_input(&self) -> bool {
        self.beyond_grip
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
