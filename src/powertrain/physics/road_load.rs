//! Longitudinal vehicle dynamics: road-load forces, the speed derivative, the traction limit
//! and the closed-form coast-down.
//!
//! Sign convention: forces are along the direction of travel, resistances positive when they
//! oppose motion; `θ` is the road angle \[rad\], positive uphill, `θ = atan(grade)` with grade
//! = rise/run. DESIGN §4 (replacing the paper's eq. 6):
//!
//! ```text
//! m_eff·dv/dt = F_trac − ½·ρ·C_d·A·v² − m·g·C_rr·cos θ − m·g·sin θ − F_brake,   m_eff = m + m_rot
//! ```
//!
//! ```
//! use evdevs::powertrain::road_load::{RoadLoad, grade_angle};
//!
//! let rl: RoadLoad = ron::from_str(
//!     "(mass_kg: 1500.0, drag_coef: 0.3, frontal_area_m2: 2.2, rolling_coef: 0.008,
//!       rotating_mass: Wheels(inertia_kg_m2: 0.8, count: 4, radius_m: 0.32))",
//! )?;
//! rl.validate()?;
//! let theta = grade_angle(0.02); // 2 % uphill
//! let a = rl.dv_dt(2000.0, 0.0, 20.0, theta); // [m/s²]
//! assert!(a > 0.0 && a < 2000.0 / 1500.0);
//! let coast = rl.coast_down(30.0)?;
//! assert!(coast.speed_at(coast.stop_time_s()).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

/// Standard gravity [m/s²], the default for [`RoadLoad::g_mps2`] (FASTSim uses 9.8).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;
/// Default air density [kg/m³] for [`RoadLoad::air_density_kg_m3`] (FASTSim's drag power uses
/// 1.1728, the density at 180 m and 22 °C).
pub const DEFAULT_AIR_DENSITY_KG_M3: f64 = 1.2;

/// An invalid road-load parameter (field path as in `traction.wheelbase_m`).
pub type RoadLoadError = crate::powertrain::param::ParamError;

use crate::powertrain::param::{non_negative, positive, require};

/// Which axle is driven; sets the sign `s` of the weight transfer in the traction limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DriveType {
    /// Front-wheel drive: acceleration unloads the driven axle (`s = +1`).
    #[serde(rename = "FWD")]
    Fwd,
    /// Rear-wheel drive: acceleration loads the driven axle (`s = −1`).
    #[serde(rename = "RWD")]
    Rwd,
    /// All-wheel drive: no net transfer (`s = 0`; use `drive_axle_weight_frac = 1`).
    #[serde(rename = "AWD")]
    Awd,
}

impl DriveType {
    /// The weight-transfer sign `s` [-]: +1 FWD, −1 RWD, 0 AWD.
    pub fn transfer_sign(self) -> f64 {
        match self {
            DriveType::Fwd => 1.0,
            DriveType::Rwd => -1.0,
            DriveType::Awd => 0.0,
        }
    }
}

/// Tyre–road traction limit parameters (FASTSim's chassis model).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Traction {
    /// Tyre–road friction coefficient μ [-], > 0.
    pub friction_coef: f64,
    /// Static fraction of the vehicle weight on the driven axle(s) [-], in (0, 1].
    pub drive_axle_weight_frac: f64,
    /// Height of the centre of gravity \[m\], ≥ 0.
    pub cg_height_m: f64,
    /// Wheelbase \[m\], > 0.
    pub wheelbase_m: f64,
    /// Driven axle(s): `FWD`, `RWD` or `AWD`.
    pub drive: DriveType,
    /// Static fraction of the weight on the front axle [-], in (0, 1): with it, the limit is
    /// per axle for the division of the force between the axles (two machines,
    /// [`RoadLoad::axle_traction_limit_n`]). Default: none (the single limit above).
    #[serde(default)]
    pub front_weight_frac: Option<f64>,
}

/// Rotating inertia of wheels and driveline, as an equivalent translating mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum RotatingMass {
    /// Equivalent mass directly \[kg\], ≥ 0. RON: `Equivalent(31.2)`.
    Equivalent(f64),
    /// From the wheels: `m_eq = count·J/r²`. RON: `Wheels(inertia_kg_m2: 0.815, count: 4,
    /// radius_m: 0.3234)`.
    Wheels {
        /// Polar moment of inertia per wheel J [kg·m²], ≥ 0.
        inertia_kg_m2: f64,
        /// Number of wheels [-].
        count: u32,
        /// Rolling radius r \[m\], > 0.
        radius_m: f64,
    },
}

impl Default for RotatingMass {
    fn default() -> Self {
        RotatingMass::Equivalent(0.0)
    }
}

impl RotatingMass {
    /// The equivalent translating mass \[kg\].
    pub fn equivalent_kg(&self) -> f64 {
        match *self {
            RotatingMass::Equivalent(m) => m,
            RotatingMass::Wheels {
                inertia_kg_m2,
                count,
                radius_m,
            } => f64::from(count) * inertia_kg_m2 / (radius_m * radius_m),
        }
    }
}

fn default_g() -> f64 {
    STANDARD_GRAVITY_MPS2
}

fn default_rho() -> f64 {
    DEFAULT_AIR_DENSITY_KG_M3
}

/// Road-load parameters of a vehicle. Deserialise with `deny_unknown_fields`, then call
/// [`RoadLoad::validate`] (the block constructors do).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadLoad {
    /// Vehicle (test) mass m \[kg\], > 0: used for rolling resistance, grade and inertia.
    pub mass_kg: f64,
    /// Rotating inertia, added to the inertia only (default none).
    #[serde(default)]
    pub rotating_mass: RotatingMass,
    /// Aerodynamic drag coefficient C_d [-], ≥ 0.
    pub drag_coef: f64,
    /// Frontal area A \[m²\], ≥ 0.
    pub frontal_area_m2: f64,
    /// Air density ρ [kg/m³], ≥ 0 (default [`DEFAULT_AIR_DENSITY_KG_M3`]).
    #[serde(default = "default_rho")]
    pub air_density_kg_m3: f64,
    /// Rolling-resistance coefficient C_rr [-], ≥ 0.
    pub rolling_coef: f64,
    /// Gravitational acceleration g [m/s²], > 0 (default [`STANDARD_GRAVITY_MPS2`]).
    #[serde(default = "default_g")]
    pub g_mps2: f64,
    /// Traction limit; `None` (the default) means unlimited.
    #[serde(default)]
    pub traction: Option<Traction>,
}

/// Road angle θ \[rad\] from grade = rise/run [-]: `θ = atan(grade)`.
pub fn grade_angle(grade: f64) -> f64 {
    grade.atan()
}

/// Aerodynamic drag \[N\] `½·ρ·C_d·A·v·|v|` (opposes the motion for either sign of `v`), with
/// `rho` [kg/m³], `cd` [-], `area` \[m²\], `v` [m/s].
pub fn aero_force(rho: f64, cd: f64, area: f64, v: f64) -> f64 {
    0.5 * rho * cd * area * v * v.abs()
}

/// Rolling resistance \[N\] `m·g·C_rr·cos θ`, with `m` \[kg\], `g` [m/s²], `crr` [-], `theta` \[rad\].
pub fn rolling_force(m: f64, g: f64, crr: f64, theta: f64) -> f64 {
    m * g * crr * theta.cos()
}

/// Grade resistance \[N\] `m·g·sin θ` (negative downhill), with `m` \[kg\], `g` [m/s²],
/// `theta` \[rad\].
pub fn grade_force(m: f64, g: f64, theta: f64) -> f64 {
    m * g * theta.sin()
}

/// Maximum acceleration the tyres can transmit [m/s²]:
/// `a_trac = μ·f_drive·g / (1 + s·h·μ/L)` with `s` from [`DriveType::transfer_sign`]
/// (FASTSim 3.1 chassis model). `mu` [-], `f_drive` [-], `g` [m/s²], `h` \[m\], `l` \[m\].
pub fn traction_accel_limit(
    mu: f64,
    f_drive: f64,
    g: f64,
    h: f64,
    l: f64,
    drive: DriveType,
) -> f64 {
    mu * f_drive * g / (1.0 + drive.transfer_sign() * h * mu / l)
}

impl RoadLoad {
    /// Checks every parameter (finite; mass, g, wheel radius, wheelbase and μ > 0; the rest
    /// ≥ 0; drive-axle fraction ≤ 1; RWD weight-transfer denominator > 0), naming the field.
    pub fn validate(&self) -> Result<(), RoadLoadError> {
        positive("mass_kg", self.mass_kg)?;
        match self.rotating_mass {
            RotatingMass::Equivalent(m) => non_negative("rotating_mass", m)?,
            RotatingMass::Wheels {
                inertia_kg_m2,
                radius_m,
                ..
            } => {
                non_negative("rotating_mass.inertia_kg_m2", inertia_kg_m2)?;
                positive("rotating_mass.radius_m", radius_m)?;
            }
        }
        non_negative("drag_coef", self.drag_coef)?;
        non_negative("frontal_area_m2", self.frontal_area_m2)?;
        non_negative("air_density_kg_m3", self.air_density_kg_m3)?;
        non_negative("rolling_coef", self.rolling_coef)?;
        positive("g_mps2", self.g_mps2)?;
        if let Some(t) = &self.traction {
            positive("traction.friction_coef", t.friction_coef)?;
            let f = t.drive_axle_weight_frac;
            require(
                "traction.drive_axle_weight_frac",
                f,
                f > 0.0 && f <= 1.0,
                "must be in (0, 1]",
            )?;
            require(
                "traction.cg_height_m",
                t.cg_height_m,
                t.cg_height_m >= 0.0,
                "must be finite and ≥ 0 (the height of the centre of gravity; FASTSim writes a \
                 rear-wheel-drive car's as negative: give its magnitude and `drive: RWD`)",
            )?;
            if let Some(f) = t.front_weight_frac {
                require(
                    "traction.front_weight_frac",
                    f,
                    f > 0.0 && f < 1.0,
                    "must be in (0, 1)",
                )?;
            }
            positive("traction.wheelbase_m", t.wheelbase_m)?;
            let d = 1.0 + t.drive.transfer_sign() * t.cg_height_m * t.friction_coef / t.wheelbase_m;
            require(
                "traction.cg_height_m",
                t.cg_height_m,
                d > 0.0,
                "weight transfer 1 − h·μ/L must stay > 0 (RWD)",
            )?;
        }
        Ok(())
    }

    /// Equivalent mass of the rotating parts \[kg\].
    pub fn rotating_mass_kg(&self) -> f64 {
        self.rotating_mass.equivalent_kg()
    }

    /// Inertial mass `m_eff = m + m_rot` \[kg\].
    pub fn effective_mass_kg(&self) -> f64 {
        self.mass_kg + self.rotating_mass_kg()
    }

    /// Coefficient `b = ½·ρ·C_d·A` [kg/m] of the drag `b·v²`.
    pub fn drag_factor(&self) -> f64 {
        0.5 * self.air_density_kg_m3 * self.drag_coef * self.frontal_area_m2
    }

    /// Aerodynamic drag \[N\] at speed `v` [m/s].
    pub fn aero_force_n(&self, v: f64) -> f64 {
        aero_force(
            self.air_density_kg_m3,
            self.drag_coef,
            self.frontal_area_m2,
            v,
        )
    }

    /// Rolling resistance \[N\] at road angle `theta` \[rad\].
    pub fn rolling_force_n(&self, theta: f64) -> f64 {
        rolling_force(self.mass_kg, self.g_mps2, self.rolling_coef, theta)
    }

    /// Grade resistance \[N\] at road angle `theta` \[rad\] (negative downhill).
    pub fn grade_force_n(&self, theta: f64) -> f64 {
        grade_force(self.mass_kg, self.g_mps2, theta)
    }

    /// Net road load \[N\] = aero + rolling + grade at speed `v` [m/s] and angle `theta` \[rad\].
    pub fn road_load_n(&self, v: f64, theta: f64) -> f64 {
        self.aero_force_n(v) + self.rolling_force_n(theta) + self.grade_force_n(theta)
    }

    /// Acceleration dv/dt [m/s²] = `(F_trac − F_aero − F_roll − F_grade − F_brake)/m_eff` for
    /// tractive force `f_trac` \[N\], brake force `f_brake` [N, ≥ 0], speed `v` [m/s] and road
    /// angle `theta` \[rad\]. Since v ≥ 0 (DESIGN §4), a vehicle at rest (`v ≤ 0`) whose net
    /// force is negative is held: the result is then 0 instead of negative. The Wheels block
    /// should still locate `v = 0` as a state event when decelerating.
    pub fn dv_dt(&self, f_trac: f64, f_brake: f64, v: f64, theta: f64) -> f64 {
        let a = (f_trac - self.road_load_n(v, theta) - f_brake) / self.effective_mass_kg();
        if v <= 0.0 && a < 0.0 {
            0.0
        } else {
            a
        }
    }

    /// Traction-limited acceleration [m/s²] (FASTSim: `v(t) ≤ v(t−1) + a_trac·dt`), `None` if
    /// [`RoadLoad::traction`] is unset.
    pub fn traction_accel_limit_mps2(&self) -> Option<f64> {
        self.traction.as_ref().map(|t| {
            traction_accel_limit(
                t.friction_coef,
                t.drive_axle_weight_frac,
                self.g_mps2,
                t.cg_height_m,
                t.wheelbase_m,
                t.drive,
            )
        })
    }

    /// Largest total tyre force \[N\] when a share `front_share` ∈ [0, 1] of it acts on the
    /// front axle, each axle limited to `μ·N` with the static load transfer `m·a·h/L`
    /// (`a ≈ F/m`) onto the rear when accelerating and onto the front when braking
    /// (`braking`). `None` without [`Traction::front_weight_frac`]. With `front_share` = 1
    /// (0) accelerating it is the FWD (RWD) limit of [`traction_accel_limit`] × m.
    pub fn axle_traction_limit_n(&self, front_share: f64, braking: bool) -> Option<f64> {
        let t = self.traction.as_ref()?;
        let phi = t.front_weight_frac?;
        let r = if front_share.is_nan() {
            phi
        } else {
            front_share.clamp(0.0, 1.0)
        };
        let mg = self.mass_kg * self.g_mps2;
        let k = t.friction_coef * t.cg_height_m / t.wheelbase_m;
        let mu = t.friction_coef;
        // Axle limit from `share·F ≤ μ(static ∓ F·h/L)`: F ≤ μ·static/(share ± k).
        let axle = |share: f64, stat: f64, transfer: f64| {
            let den = share + transfer * k;
            if den > 0.0 {
                mu * stat / den
            } else {
                f64::INFINITY
            }
        };
        // Accelerating unloads the front (+k) and loads the rear (−k); braking the reverse.
        let s = if braking { -1.0 } else { 1.0 };
        let front = axle(r, mg * phi, s);
        let rear = axle(1.0 - r, mg * (1.0 - phi), -s);
        Some(front.min(rear))
    }

    /// Maximum tractive force at the tyres \[N\] = `m·a_trac`, `None` if unlimited.
    pub fn traction_force_limit_n(&self) -> Option<f64> {
        self.traction_accel_limit_mps2().map(|a| a * self.mass_kg)
    }

    /// The largest drive force at the hubs \[N\] (as a force on the vehicle, `|P_wheel|/v`)
    /// that keeps the tyre force within `tyre_limit_n` \[N\] against the road load `road_n`
    /// \[N\] (rolling + grade, positive uphill): `(m_eff·F_t − m_rot·F_road)/m` (≥ 0). The
    /// tyres carry the translating mass's `m·a` plus the road load; the drive torque also turns
    /// the rotating inertia (`m_rot = m_eff − m`), which the tyres' grip does not carry: at the
    /// tyre limit `a = (F_t − F_road)/m`. A traction-limited launch on the level accelerates at
    /// `a_trac − F_road/m`, and at the steepest grade a vehicle can start on the hubs give
    /// exactly the tyre limit. Braking, the exact limit is `(m_eff·F_t + m_rot·F_road)/m`; the
    /// same expression as driving is used both ways (conservative by `2·m_rot·F_road/m`, a few
    /// newtons on the level), so that the limit does not jump when the power changes sign.
    pub fn hub_force_limit_n(&self, tyre_limit_n: f64, road_n: f64) -> f64 {
        let m = self.mass_kg;
        let m_rot = self.effective_mass_kg() - m;
        ((self.effective_mass_kg() * tyre_limit_n - m_rot * road_n) / m).max(0.0)
    }

    /// [`RoadLoad::traction_force_limit_n`] at the hubs without road load
    /// ([`RoadLoad::hub_force_limit_n`]: `m·a_trac·m_eff/m`), `None` if unlimited.
    pub fn hub_traction_limit_n(&self) -> Option<f64> {
        self.traction_force_limit_n()
            .map(|f| self.hub_force_limit_n(f, 0.0))
    }

    /// The largest drive force at the hubs \[N\] (as a force on the vehicle, `P_wheel/v`) the
    /// tyres pass on at road angle `theta` \[rad\]: the tyres' limit — the single limit
    /// [`RoadLoad::traction_force_limit_n`], or with [`Traction::front_weight_frac`] the
    /// per-axle limit for the front share `front_share` [-] of the drive force
    /// ([`RoadLoad::axle_traction_limit_n`]; NaN: the static front weight) — times `cos θ`,
    /// converted to the hubs against the rolling and grade load
    /// ([`RoadLoad::hub_force_limit_n`]). This is the Wheels' traction limit while motoring
    /// (the Driver plans with it). `None` without a traction limit.
    pub fn drive_hub_limit_n(&self, theta: f64, front_share: f64) -> Option<f64> {
        let t = self.traction.as_ref()?;
        let tyre = if t.front_weight_frac.is_some() {
            self.axle_traction_limit_n(front_share, false)?
        } else {
            self.traction_force_limit_n()?
        };
        let road = self.rolling_force_n(theta) + self.grade_force_n(theta);
        Some(self.hub_force_limit_n(tyre * theta.cos(), road))
    }

    /// Time \[s\] for the speed to rise from `v0` to `v1` [m/s] under a held wheel power
    /// `p_wheel_w` \[W\] > 0 with the Wheels' force law `F = P/max(v, v_min)` (`v_min` > 0
    /// [m/s]; no traction limit: the caller keeps `F` within it), against rolling and grade at
    /// `theta` \[rad\] and the aerodynamic drag at `v1`. The drag is largest there on the way
    /// up, so the time is an upper bound of the true one. Closed form: below `v_min` a
    /// constant force, `m_eff·Δv/(P/v_min − F_r)`; above, `m_eff·∫ v/(P − F_r·v) dv` (module
    /// docs' dynamics with a constant resistance `F_r`). `None` when `v1 ≤ v0`, `P ≤ 0`, or
    /// `v1` is not reached (`P ≤ F_r·v1`, or a force below `v_min` not above `F_r`).
    ///
    /// ```
    /// use evdevs::powertrain::road_load::RoadLoad;
    /// let rl: RoadLoad = ron::from_str(
    ///     "(mass_kg: 1000.0, drag_coef: 0.0, frontal_area_m2: 0.0, rolling_coef: 0.0)",
    /// )?;
    /// // No resistance: ½·m·(v1² − v0²)/P = ½·1000·(4 − 1)/1500 = 1 s.
    /// let t = rl.time_to_speed_s(1500.0, 1.0, 2.0, 0.0, 0.1).unwrap();
    /// assert!((t - 1.0).abs() < 1e-12);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn time_to_speed_s(
        &self,
        p_wheel_w: f64,
        v0: f64,
        v1: f64,
        theta: f64,
        v_min: f64,
    ) -> Option<f64> {
        if !(p_wheel_w > 0.0 && p_wheel_w.is_finite() && v1 > v0 && v_min > 0.0) {
            return None;
        }
        let m = self.effective_mass_kg();
        let f_r = self.rolling_force_n(theta) + self.grade_force_n(theta) + self.aero_force_n(v1);
        let mut v = v0.max(0.0);
        let mut t = 0.0;
        if v < v_min {
            let f = p_wheel_w / v_min;
            if f <= f_r {
                return None;
            }
            let end = v1.min(v_min);
            t += m * (end - v) / (f - f_r);
            v = end;
            if v1 <= v_min {
                return Some(t);
            }
        }
        // m·v·dv/dt = P − F_r·v: t = (m/P)·[G(v1) − G(v)], G(u) = H(x·u)/x², x = F_r/P,
        // H(y) = −y − ln(1 − y) (G(u) = u²/2 at x = 0).
        let x = f_r / p_wheel_w;
        if x * v1 >= 1.0 {
            return None;
        }
        let g = |u: f64| {
            let y = x * u;
            if y.abs() < 1e-3 {
                // H(y)/x² = u²·(1/2 + y/3 + y²/4 + y³/5 + y⁴/6 …), to rounding here.
                u * u * (0.5 + y * (1.0 / 3.0 + y * (0.25 + y * (0.2 + y / 6.0))))
            } else {
                (-y - (-y).ln_1p()) / (x * x)
            }
        };
        t += m / p_wheel_w * (g(v1) - g(v));
        t.is_finite().then_some(t)
    }

    /// Closed-form coast-down on a flat road from `v0` [m/s] (no traction, no brakes).
    pub fn coast_down(&self, v0: f64) -> Result<CoastDown, RoadLoadError> {
        CoastDown::new(
            self.effective_mass_kg(),
            self.mass_kg * self.g_mps2 * self.rolling_coef,
            self.drag_factor(),
            v0,
        )
    }
}

/// Closed-form coast-down on a flat road: `m_eff·dv/dt = −(a + b·v²)`, `v(0) = v0`.
/// With `a, b > 0`, `φ₀ = atan(v0·√(b/a))` and `k = √(ab)/m_eff`:
/// `v(t) = √(a/b)·tan(φ₀ − k·t)` and `x(t) = (m_eff/b)·ln(cos(φ₀ − k·t)/cos φ₀)` until
/// `t_stop = φ₀/k`; afterwards the vehicle stays at rest. The limits `a = 0` (drag only, never
/// stops) and `b = 0` (constant deceleration) are handled too.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoastDown {
    m_eff: f64,
    a: f64,
    b: f64,
    v0: f64,
}

impl CoastDown {
    /// `m_eff` \[kg\] > 0, constant resistance `a` \[N\] ≥ 0, drag factor `b` [kg/m] ≥ 0, initial
    /// speed `v0` [m/s] ≥ 0.
    pub fn new(m_eff: f64, a: f64, b: f64, v0: f64) -> Result<Self, RoadLoadError> {
        positive("m_eff", m_eff)?;
        non_negative("a", a)?;
        non_negative("b", b)?;
        non_negative("v0", v0)?;
        Ok(CoastDown { m_eff, a, b, v0 })
    }

    /// Time to standstill \[s\] (∞ when `a = 0` and `v0 > 0`).
    pub fn stop_time_s(&self) -> f64 {
        let Self { m_eff, a, b, v0 } = *self;
        if v0 == 0.0 {
            0.0
        } else if a == 0.0 {
            f64::INFINITY
        } else if b == 0.0 {
            m_eff * v0 / a
        } else {
            m_eff * (v0 * (b / a).sqrt()).atan() / (a * b).sqrt()
        }
    }

    /// Speed [m/s] at time `t` \[s\] ≥ 0 (0 after the stop).
    pub fn speed_at(&self, t: f64) -> f64 {
        let Self { m_eff, a, b, v0 } = *self;
        let t = t.clamp(0.0, self.stop_time_s());
        if a == 0.0 {
            v0 / (1.0 + b * v0 * t / m_eff)
        } else if b == 0.0 {
            (v0 - a * t / m_eff).max(0.0)
        } else {
            let phi = (v0 * (b / a).sqrt()).atan() - t * (a * b).sqrt() / m_eff;
            ((a / b).sqrt() * phi.tan()).max(0.0)
        }
    }

    /// Distance covered \[m\] by time `t` \[s\] ≥ 0 (constant after the stop).
    pub fn distance_at(&self, t: f64) -> f64 {
        let Self { m_eff, a, b, v0 } = *self;
        let t = t.clamp(0.0, self.stop_time_s());
        if a == 0.0 && b == 0.0 {
            v0 * t
        } else if a == 0.0 {
            (m_eff / b) * (b * v0 * t / m_eff).ln_1p()
        } else if b == 0.0 {
            v0 * t - 0.5 * a * t * t / m_eff
        } else {
            let phi0 = (v0 * (b / a).sqrt()).atan();
            let phi = phi0 - t * (a * b).sqrt() / m_eff;
            (m_eff / b) * (phi.cos() / phi0.cos()).ln()
        }
    }

    /// Distance to standstill \[m\] (∞ when `a = 0` and `v0 > 0`): `(m_eff/2b)·ln(1 + b·v0²/a)`.
    pub fn stop_distance_m(&self) -> f64 {
        let Self { m_eff, a, b, v0 } = *self;
        if v0 == 0.0 {
            0.0
        } else if a == 0.0 {
            f64::INFINITY
        } else if b == 0.0 {
            0.5 * m_eff * v0 * v0 / a
        } else {
            0.5 * (m_eff / b) * (b * v0 * v0 / a).ln_1p()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// RK4 with h = 0.01 s on a smooth ODE: global error far below this.
    const RK4_REL_TOL: f64 = 1e-9;
    /// Closed forms that are algebraically equal, evaluated two ways.
    const CLOSED_FORM_TOL: f64 = 1e-12;
    /// FASTSim prints its time series with 10 significant digits.
    const FASTSIM_SERIES_TOL: f64 = 1e-8;

    fn data(rel: &str) -> String {
        std::fs::read_to_string(format!("{}/tests/data/{rel}", env!("CARGO_MANIFEST_DIR"))).unwrap()
    }

    /// The Bolt's road load, from the FASTSim 3.1.0 parameters in the vehicle JSON.
    fn bolt() -> RoadLoad {
        let v: serde_json::Value =
            serde_json::from_str(&data("vehicles/bev_2020_chevrolet_bolt.json")).unwrap();
        let c = &v["chassis"];
        let f = |x: &serde_json::Value| x.as_f64().unwrap();
        let rl = RoadLoad {
            mass_kg: f(&v["mass_kg"]),
            rotating_mass: RotatingMass::Wheels {
                inertia_kg_m2: f(&c["wheel_inertia_kg_m2_per_wheel"]),
                count: c["num_wheels"].as_u64().unwrap() as u32,
                radius_m: f(&c["wheel_radius_m"]),
            },
            drag_coef: f(&c["drag_coef"]),
            frontal_area_m2: f(&c["frontal_area_m2"]),
            air_density_kg_m3: f(&v["road_load_constants"]["air_density_for_drag_kg_m3"]),
            rolling_coef: f(&c["wheel_rr_coef"]),
            g_mps2: f(&v["road_load_constants"]["g_mps2"]),
            traction: Some(Traction {
                friction_coef: f(&c["wheel_fric_coef"]),
                drive_axle_weight_frac: f(&c["drive_axle_weight_frac"]),
                cg_height_m: f(&c["cg_height_m"]),
                wheelbase_m: f(&c["wheel_base_m"]),
                drive: serde_json::from_value(c["drive_type"].clone()).unwrap(),
                front_weight_frac: None,
            }),
        };
        rl.validate().unwrap();
        assert_relative_eq!(
            rl.rotating_mass_kg(),
            f(&c["equiv_rotating_mass_kg"]),
            max_relative = CLOSED_FORM_TOL
        );
        rl
    }

    #[test]
    fn axle_limits_reduce_to_fwd_and_rwd_and_split_evenly_loaded_axles_best() {
        let mut rl = bolt();
        let t = rl.traction.as_mut().unwrap();
        let (mu, h, l) = (t.friction_coef, t.cg_height_m, t.wheelbase_m);
        t.front_weight_frac = Some(0.59);
        let mg = rl.mass_kg * rl.g_mps2;
        let fwd = rl.axle_traction_limit_n(1.0, false).unwrap();
        assert!((fwd - mu * 0.59 * mg / (1.0 + h * mu / l)).abs() < 1e-9 * fwd);
        let rwd = rl.axle_traction_limit_n(0.0, false).unwrap();
        assert!((rwd - mu * 0.41 * mg / (1.0 - h * mu / l)).abs() < 1e-9 * rwd);
        // The split that matches the dynamic axle loads uses the whole grip μ·m·g.
        let a = mu * rl.g_mps2;
        let share = 0.59 - a * h / (rl.g_mps2 * l);
        let best = rl.axle_traction_limit_n(share, false).unwrap();
        assert!(
            (best - mu * mg).abs() < 1e-9 * best,
            "{best} vs {}",
            mu * mg
        );
        for s in [0.0, 0.2, 0.5, 0.8, 1.0] {
            assert!(rl.axle_traction_limit_n(s, false).unwrap() <= best * (1.0 + 1e-12));
        }
        // Braking loads the front: a front-heavy brake split holds more than a rear one.
        assert!(
            rl.axle_traction_limit_n(0.7, true).unwrap()
                > rl.axle_traction_limit_n(0.3, true).unwrap()
        );
        rl.traction.as_mut().unwrap().front_weight_frac = Some(1.0);
        assert!(rl.validate().is_err());
    }

    /// Regression (issue 13): the traction limit was put on `P_wheel/v` as `m·a_trac`, so
    /// the tyres were made to accelerate the rotating inertia too (a launch at
    /// `(m·a_trac − F_road)/m_eff`, 1.9 % slow for the Bolt). The tyres carry `m·a + F_road`.
    #[test]
    fn the_tyres_accelerate_the_translating_mass_only() {
        let rl = bolt();
        let (m, m_eff) = (rl.mass_kg, rl.effective_mass_kg());
        let tyre = rl.traction_force_limit_n().unwrap();
        for road in [0.0, 150.0, 4000.0] {
            // Driving at the limit: the hubs' force gives a = (T − F_road)/m.
            let hub = rl.hub_force_limit_n(tyre, road);
            assert_relative_eq!(
                (hub - road) / m_eff,
                (tyre - road) / m,
                max_relative = 1e-12
            );
        }
        // Where the road load takes the whole grip (the steepest start) the hubs give exactly it.
        assert_relative_eq!(rl.hub_force_limit_n(tyre, tyre), tyre, max_relative = 1e-12);
        assert_relative_eq!(rl.hub_traction_limit_n().unwrap(), tyre * m_eff / m);
    }

    #[test]
    fn bolt_traction_limit() {
        let rl = bolt();
        // 0.7·0.59·9.8 / (1 + 0.53·0.7/2.60096) = 3.54216… m/s² (FWD).
        let expected = 0.7 * 0.59 * 9.8 / (1.0 + 0.53 * 0.7 / 2.60096);
        let a = rl.traction_accel_limit_mps2().unwrap();
        assert_relative_eq!(a, expected, max_relative = CLOSED_FORM_TOL);
        assert_relative_eq!(a, 3.542_16, max_relative = 1e-5);
        assert_relative_eq!(rl.traction_force_limit_n().unwrap(), a * 1626.129);
        // RWD gains from the weight transfer, AWD sits in between at equal axle fraction.
        let l = |d| traction_accel_limit(0.7, 0.59, 9.8, 0.53, 2.60096, d);
        assert!(l(DriveType::Fwd) < l(DriveType::Awd) && l(DriveType::Awd) < l(DriveType::Rwd));
        let mut free = rl.clone();
        free.traction = None;
        assert_eq!(free.traction_accel_limit_mps2(), None);
    }

    /// Regression (issue 16): FASTSim's negative `cg_height_m` (its rear-wheel-drive
    /// convention) was refused with no hint of `drive: RWD`.
    #[test]
    fn a_negative_cg_height_points_to_the_rwd_convention() {
        let mut rl = bolt();
        if let Some(t) = rl.traction.as_mut() {
            t.cg_height_m = -0.53;
        }
        let msg = rl.validate().unwrap_err().to_string();
        assert!(msg.contains("traction.cg_height_m = -0.53"), "{msg}");
        assert!(msg.contains("drive: RWD"), "{msg}");
    }

    /// Drag, rolling and wheel-inertia power per FASTSim step (step-average speed, see the
    /// vehicle JSON notes) over the whole Bolt UDDS series.
    #[test]
    fn forces_reproduce_fastsim_bolt_udds_series() {
        let rl = bolt();
        let text = data("fastsim_bolt_udds_series.csv");
        let mut rdr = csv::Reader::from_reader(text.as_bytes());
        let h = rdr.headers().unwrap().clone();
        let col = |name| h.iter().position(|c| c == name).unwrap();
        let (iv, idr, irr, iwi) = (
            col("speed_achieved_mps"),
            col("pwr_drag_W"),
            col("pwr_rr_W"),
            col("pwr_whl_inertia_W"),
        );
        let mut prev = 0.0;
        let mut rows = 0;
        for rec in rdr.records() {
            let rec = rec.unwrap();
            let g = |i: usize| rec[i].parse::<f64>().unwrap();
            let (v, vm) = (g(iv), 0.5 * (prev + g(iv)));
            let close = |ours: f64, theirs: f64| {
                (ours - theirs).abs() <= FASTSIM_SERIES_TOL * theirs.abs().max(1.0)
            };
            assert!(close(rl.aero_force_n(vm) * vm, g(idr)), "drag row {rows}");
            assert!(close(rl.rolling_force_n(0.0) * vm, g(irr)), "rr row {rows}");
            let p_whl = 0.5 * rl.rotating_mass_kg() * (v * v - prev * prev);
            assert!(close(p_whl, g(iwi)), "wheel inertia row {rows}");
            prev = v;
            rows += 1;
        }
        assert_eq!(rows, 1370);
    }

    #[test]
    fn forces_and_dv_dt() {
        let rl = bolt();
        let m = rl.mass_kg;
        let theta = grade_angle(0.05);
        assert_relative_eq!(theta, 0.05f64.atan());
        assert_relative_eq!(rl.grade_force_n(theta), m * 9.8 * theta.sin());
        assert!(rl.grade_force_n(-theta) < 0.0);
        assert_relative_eq!(
            rl.rolling_force_n(theta),
            m * 9.8 * rl.rolling_coef * theta.cos()
        );
        assert_relative_eq!(rl.aero_force_n(-10.0), -rl.aero_force_n(10.0));
        let v = 15.0;
        let expected = (3000.0 - rl.road_load_n(v, theta) - 500.0) / rl.effective_mass_kg();
        assert_relative_eq!(rl.dv_dt(3000.0, 500.0, v, theta), expected);
        // At rest, a net backward force holds the vehicle; a forward one moves it.
        assert_eq!(rl.dv_dt(0.0, 0.0, 0.0, theta), 0.0);
        assert!(rl.dv_dt(0.0, 0.0, 0.0, -theta) > 0.0);
    }

    #[test]
    fn validation_names_the_field() {
        let base = bolt();
        let field = |rl: RoadLoad| match rl.validate() {
            Err(e) => e.field(),
            Ok(()) => "ok",
        };
        let mut r = base.clone();
        r.mass_kg = 0.0;
        assert_eq!(field(r), "mass_kg");
        let mut r = base.clone();
        r.drag_coef = f64::NAN;
        assert_eq!(field(r), "drag_coef");
        let mut r = base.clone();
        r.rolling_coef = -0.01;
        assert_eq!(field(r), "rolling_coef");
        let mut r = base.clone();
        r.rotating_mass = RotatingMass::Wheels {
            inertia_kg_m2: 1.0,
            count: 4,
            radius_m: 0.0,
        };
        assert_eq!(field(r), "rotating_mass.radius_m");
        let mut r = base.clone();
        r.traction.as_mut().unwrap().drive_axle_weight_frac = 1.5;
        assert_eq!(field(r), "traction.drive_axle_weight_frac");
        let mut r = base.clone();
        let t = r.traction.as_mut().unwrap();
        (t.drive, t.cg_height_m, t.friction_coef) = (DriveType::Rwd, 3.0, 1.0);
        assert_eq!(field(r), "traction.cg_height_m");
        let err = RoadLoad {
            g_mps2: f64::INFINITY,
            ..base
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().starts_with("g_mps2 = inf"), "{err}");
    }

    #[test]
    fn ron_defaults_and_unknown_fields() {
        let rl: RoadLoad = ron::from_str(
            "(mass_kg: 1000.0, drag_coef: 0.3, frontal_area_m2: 2.0, rolling_coef: 0.01,
              traction: Some((friction_coef: 0.9, drive_axle_weight_frac: 1.0,
                              cg_height_m: 0.5, wheelbase_m: 2.7, drive: AWD)))",
        )
        .unwrap();
        rl.validate().unwrap();
        assert_eq!(rl.g_mps2, STANDARD_GRAVITY_MPS2);
        assert_eq!(rl.air_density_kg_m3, DEFAULT_AIR_DENSITY_KG_M3);
        assert_eq!(rl.rotating_mass_kg(), 0.0);
        assert_relative_eq!(
            rl.traction_accel_limit_mps2().unwrap(),
            0.9 * STANDARD_GRAVITY_MPS2
        );
        let err = ron::from_str::<RoadLoad>(
            "(mass_kg: 1000.0, drag_coef: 0.3, frontal_area_m2: 2.0, rolling_coef: 0.01,\n mas_kg: 3.0)",
        )
        .unwrap_err();
        assert!(err.to_string().contains("mas_kg"), "{err}");
        assert_eq!(err.span.start.line, 2, "{err}");
    }

    /// Classic RK4 on (x, v) from (0, v0) with step `h` \[s\]: (x, v) after `steps` steps.
    fn rk4_coast(rl: &RoadLoad, v0: f64, h: f64, steps: usize) -> (f64, f64) {
        let f = |v: f64| rl.dv_dt(0.0, 0.0, v, 0.0);
        let (mut x, mut v) = (0.0, v0);
        for _ in 0..steps {
            let (k1v, k1x) = (f(v), v);
            let (k2v, k2x) = (f(v + 0.5 * h * k1v), v + 0.5 * h * k1v);
            let (k3v, k3x) = (f(v + 0.5 * h * k2v), v + 0.5 * h * k2v);
            let (k4v, k4x) = (f(v + h * k3v), v + h * k3v);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        }
        (x, v)
    }

    #[test]
    fn coast_down_matches_rk4() {
        let rl = bolt();
        let v0 = 30.0;
        let cd = rl.coast_down(v0).unwrap();
        let t_stop = cd.stop_time_s();
        assert!(t_stop > 200.0 && t_stop < 300.0, "t_stop = {t_stop}");
        assert!(cd.speed_at(t_stop).abs() < 1e-9);
        assert_eq!(cd.speed_at(t_stop + 10.0), 0.0);
        assert_relative_eq!(
            cd.distance_at(t_stop),
            cd.stop_distance_m(),
            max_relative = CLOSED_FORM_TOL
        );
        assert_eq!(cd.distance_at(t_stop + 10.0), cd.distance_at(t_stop));
        let h = 0.01;
        for t in [1.0, 10.0, 60.0, 150.0, (t_stop - 2.0).floor()] {
            let (x, v) = rk4_coast(&rl, v0, h, (t / h).round() as usize);
            assert_relative_eq!(v, cd.speed_at(t), max_relative = RK4_REL_TOL);
            assert_relative_eq!(x, cd.distance_at(t), max_relative = RK4_REL_TOL);
        }
    }

    #[test]
    fn coast_down_limits() {
        // b = 0: constant deceleration a/m.
        let c = CoastDown::new(1000.0, 500.0, 0.0, 10.0).unwrap();
        assert_relative_eq!(c.stop_time_s(), 20.0);
        assert_relative_eq!(c.speed_at(4.0), 8.0);
        assert_relative_eq!(c.stop_distance_m(), 100.0);
        assert_relative_eq!(c.distance_at(20.0), 100.0);
        // a = 0: v = v0/(1 + b·v0·t/m), never stops.
        let c = CoastDown::new(1000.0, 0.0, 0.5, 20.0).unwrap();
        assert_eq!(c.stop_time_s(), f64::INFINITY);
        assert_relative_eq!(c.speed_at(100.0), 10.0);
        assert_relative_eq!(c.distance_at(100.0), 2000.0 * 2f64.ln());
        // Tiny drag approaches the b = 0 limit.
        let (c0, c1) = (
            CoastDown::new(1000.0, 500.0, 0.0, 10.0).unwrap(),
            CoastDown::new(1000.0, 500.0, 1e-9, 10.0).unwrap(),
        );
        assert_relative_eq!(
            c0.stop_distance_m(),
            c1.stop_distance_m(),
            max_relative = 1e-6
        );
        assert_eq!(
            CoastDown::new(1000.0, 1.0, 1.0, 0.0).unwrap().stop_time_s(),
            0.0
        );
        assert!(CoastDown::new(0.0, 1.0, 1.0, 1.0).is_err());
        assert!(CoastDown::new(1.0, -1.0, 1.0, 1.0).is_err());
    }

    /// Time for the speed to rise from `v0` to `v1` under a held power, by the midpoint rule
    /// on `dt = m_eff·v/(P − F(v)·v) dv` (`F = P/v_min` below `v_min`), with the full road load
    /// at each speed.
    fn time_to_speed_numeric(
        rl: &RoadLoad,
        p: f64,
        v0: f64,
        v1: f64,
        theta: f64,
        v_min: f64,
    ) -> f64 {
        let n = 200_000;
        let dv = (v1 - v0) / n as f64;
        let m = rl.effective_mass_kg();
        (0..n)
            .map(|i| {
                let v = v0 + (i as f64 + 0.5) * dv;
                let f = p / v.max(v_min) - rl.road_load_n(v, theta);
                m * dv / f
            })
            .sum()
    }

    #[test]
    fn time_to_speed_is_the_closed_form_and_an_upper_bound_with_drag() {
        let mut rl = bolt();
        let (p, v_min) = (20_000.0, 0.1);
        // Without drag the resistance is constant: the closed form is exact (midpoint rule
        // to ~1e-9 here), below and across v_min, uphill and downhill.
        rl.drag_coef = 0.0;
        for (v0, v1, grade) in [
            (0.0, 0.05, 0.0),
            (0.0, 3.0, 0.0),
            (2.0, 9.0, 0.05),
            (5.0, 12.0, -0.03),
        ] {
            let theta = grade_angle(grade);
            let t = rl.time_to_speed_s(p, v0, v1, theta, v_min).unwrap();
            let n = time_to_speed_numeric(&rl, p, v0, v1, theta, v_min);
            assert_relative_eq!(t, n, max_relative = 1e-8);
        }
        // The series branch (tiny resistance) agrees with the logarithm.
        let t_small = rl
            .time_to_speed_s(p, 1.0, 2.0, grade_angle(-0.00774), v_min)
            .unwrap();
        assert_relative_eq!(
            t_small,
            rl.effective_mass_kg() * 1.5 / p,
            max_relative = 1e-4
        );
        // With drag (taken at v1) the time is an upper bound, and close at low speed.
        let rl = bolt();
        for (v0, v1) in [(0.0, 0.3), (1.0, 1.2), (10.0, 10.5), (20.0, 21.0)] {
            let t = rl.time_to_speed_s(p, v0, v1, 0.0, v_min).unwrap();
            let n = time_to_speed_numeric(&rl, p, v0, v1, 0.0, v_min);
            assert!(t >= n && t <= 1.2 * n, "{v0} → {v1}: {t} vs {n}");
        }
        // Not reached: beyond the balance speed, a force below v_min under the resistance,
        // no power, no rise.
        assert_eq!(rl.time_to_speed_s(p, 10.0, 60.0, 0.0, v_min), None);
        assert_eq!(rl.time_to_speed_s(10.0, 0.0, 1.0, 0.0, v_min), None);
        assert_eq!(rl.time_to_speed_s(0.0, 0.0, 1.0, 0.0, v_min), None);
        assert_eq!(rl.time_to_speed_s(p, 2.0, 2.0, 0.0, v_min), None);
    }

    #[test]
    fn drive_hub_limit_is_the_tyre_limit_at_the_hubs_on_the_grade() {
        let rl = bolt();
        let theta = grade_angle(0.1);
        let tyre = rl.traction_force_limit_n().unwrap() * theta.cos();
        let road = rl.rolling_force_n(theta) + rl.grade_force_n(theta);
        assert_eq!(
            rl.drive_hub_limit_n(theta, f64::NAN),
            Some(rl.hub_force_limit_n(tyre, road))
        );
        // On the level: (m_eff·T − m_rot·F_roll)/m, the Bolt's 3.466 m/s² net at the grip.
        let f = rl.drive_hub_limit_n(0.0, 0.5).unwrap();
        let a = (f - rl.rolling_force_n(0.0)) / rl.effective_mass_kg();
        assert!((a - 3.466).abs() < 1e-3, "{a}");
        // Per axle: the limit for the given front share (NaN: the static front weight).
        let mut awd = bolt();
        let t = awd.traction.as_mut().unwrap();
        t.front_weight_frac = Some(0.59);
        t.drive_axle_weight_frac = 1.0;
        t.drive = DriveType::Awd;
        for share in [0.5, 0.59, 1.0] {
            let tyre = awd.axle_traction_limit_n(share, false).unwrap();
            let road = awd.rolling_force_n(0.0);
            assert_eq!(
                awd.drive_hub_limit_n(0.0, share),
                Some(awd.hub_force_limit_n(tyre, road))
            );
        }
        assert_eq!(
            awd.drive_hub_limit_n(0.0, f64::NAN),
            awd.drive_hub_limit_n(0.0, 0.59)
        );
        let mut none = bolt();
        none.traction = None;
        assert_eq!(none.drive_hub_limit_n(0.0, 0.5), None);
    }
}
