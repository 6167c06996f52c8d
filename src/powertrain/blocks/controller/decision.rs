//! One decision of the Controller: the held [`Inputs`], the [`Requests`] it makes, and the
//! [`Situation`] every strategy starts from, with the parts the strategies share (the motor
//! path of [`Situation::electric`], the electric-only decision of [`Situation::bev`], the SOC
//! hysteresis and the engine on/off bookkeeping).

use super::{Controller, ControllerContext};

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
    /// Aux load drawn from the battery \[W\]; NaN (the default) until received: 0 for the
    /// rule-based strategies, the battery's own aux load for the equivalent-consumption ones.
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
            aux_w: f64::NAN,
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
    /// A-ECMS: `∫(soc_target − soc) dt` \[s\] up to `soc_time_s`.
    pub soc_error_integral_s: f64,
    /// A-ECMS: time of the last SOC error integrated \[s\] (none before a SOC).
    pub soc_time_s: Option<f64>,
    /// Start-stop: since when the vehicle has been at rest \[s\] (none while moving).
    pub stopped_since_s: Option<f64>,
    /// Fuel cut-off: the last speed told \[m/s\] and since when \[s\].
    pub speed_sample: Option<(f64, f64)>,
    /// Fuel cut-off: the acceleration between the last two speeds told \[m/s²\].
    pub accel_mps2: f64,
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
pub(super) struct Electric {
    pub motor_w: f64,
    pub brake_w: f64,
    pub shortfall_w: f64,
}

/// `v` if > 0, else 0 (NaN included).
pub(super) fn nonneg_or_zero(v: f64) -> f64 {
    if v > 0.0 {
        v
    } else {
        0.0
    }
}

/// `v` if finite, else 0.
pub(super) fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// One decision's inputs, cleaned up, and what every strategy derives from them: the wheel
/// demand `d` \[W\], speed `v` \[m/s\], the battery's limits net of nothing yet, and whether (and
/// how much) the motor may regenerate.
#[derive(Clone)]
pub(super) struct Situation<'a> {
    ctl: &'a Controller,
    /// Wheel power demand \[W\] (0 if not finite; negative: braking).
    pub d: f64,
    /// Vehicle speed \[m/s\] (0 if not finite).
    pub v: f64,
    /// Battery SOC [-] (NaN until received).
    pub soc: f64,
    /// Aux load on the battery \[W\] (0 if not finite).
    pub aux: f64,
    /// An aux load has been received (`aux_w` is coupled).
    pub aux_told: bool,
    /// Battery terminal discharge limit \[W\], ≥ 0.
    pub max_dis: f64,
    /// Battery terminal charge limit \[W\], ≥ 0.
    pub max_chg: f64,
    /// Time of the decision \[s\].
    pub t: f64,
    /// Engine inhibit.
    pub inhibit: bool,
    /// Regeneration allowed: above both minimum speeds.
    pub regen_ok: bool,
    /// Largest regenerating shaft power within the tyre force at `v` \[W\] (0: none).
    pub regen_cap: f64,
    /// The state after the previous decision.
    pub prev: ControlState,
}

impl<'a> Situation<'a> {
    /// The controller's context.
    pub fn ctx(&self) -> &'a ControllerContext {
        &self.ctl.ctx
    }

    /// Speed \[m/s\] at or below which the motor does not generate.
    pub fn regen_min_speed_mps(&self) -> f64 {
        self.ctl.params.regen_min_speed_mps
    }

    /// Driveline efficiency η_d [-].
    pub fn eta_d(&self) -> f64 {
        self.ctl.ctx.driveline_eff
    }

    /// The situation of `ctl` for `inputs`.
    pub fn new(ctl: &'a Controller, inputs: &Inputs) -> Self {
        let v = finite_or_zero(inputs.speed_mps);
        // Regeneration only above both minimum speeds, and within the tyre force at `v`
        // (P_shaft = η_d·P_wheel, |P_wheel| ≤ margin·F_limit·v).
        let b = ctl
            .ctx
            .budget(ctl.params.regen_min_speed_mps, v, 0.0, 0.0, 0.0);
        let (regen_ok, regen_cap) = (b.regen_ok, b.regen_cap_w);
        Situation {
            ctl,
            d: finite_or_zero(inputs.demand_w),
            v,
            soc: inputs.soc,
            aux: finite_or_zero(inputs.aux_w),
            aux_told: inputs.aux_w.is_finite(),
            max_dis: nonneg_or_zero(inputs.max_discharge_w),
            max_chg: nonneg_or_zero(inputs.max_charge_w),
            t: inputs.time_s,
            inhibit: inputs.inhibit,
            regen_ok,
            regen_cap,
            prev: ctl.state,
        }
    }

    /// SOC hysteresis: on below `low`, off at or above `high`, else as before.
    pub fn hysteresis(&self, low: f64, high: f64) -> bool {
        if self.soc < low {
            true
        } else if self.soc >= high {
            false
        } else {
            self.prev.charging
        }
    }

    /// The state with the engine `on`, remembering when it turned on.
    pub fn turned(&self, on: bool) -> ControlState {
        ControlState {
            engine_on: on,
            engine_on_since_s: if on && !self.prev.engine_on {
                self.t
            } else {
                self.prev.engine_on_since_s
            },
            ..self.prev
        }
    }

    /// [`ControllerContext::motoring_cap_w`], memoised by the block.
    pub fn motoring_cap_w(&self, dc_w: f64) -> f64 {
        self.ctl.motoring_cap_w(dc_w)
    }

    /// [`ControllerContext::generating_cap_w`], memoised by the block.
    pub fn generating_cap_w(&self, dc_w: f64) -> f64 {
        self.ctl.generating_cap_w(dc_w)
    }

    /// The motor path for wheel demand `d`: motoring with DC budget `dc_motoring_w`,
    /// regenerating with DC charge budget `dc_charging_w` (both already ≥ 0) and at most
    /// `regen_shaft_cap_w` ≥ 0 of regenerating shaft power (0: no regeneration).
    pub fn electric(
        &self,
        d: f64,
        regen_shaft_cap_w: f64,
        dc_motoring_w: f64,
        dc_charging_w: f64,
    ) -> Electric {
        let eta_d = self.eta_d();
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

    /// Parallel, engine on, traction: the engine aims at `target_w` \[W\] (shaft); the motor
    /// takes `S − target` within its assist limit (discharge net of aux) and, generating, the
    /// charge limit (only above the regeneration speed); the engine is turned down when the
    /// motor cannot absorb its surplus. Returns `(motor_w, engine_w, shortfall_w)`.
    pub fn parallel_traction(&self, target_w: f64) -> (f64, f64, f64) {
        let shaft = nonneg_or_zero(self.d) / self.eta_d();
        let assist_cap = self.motoring_cap_w(nonneg_or_zero(self.max_dis - self.aux));
        let gen_cap = if self.regen_ok {
            self.generating_cap_w(self.max_chg + self.aux)
        } else {
            0.0
        };
        let motor_w = (shaft - target_w).clamp(-gen_cap, assist_cap);
        let engine_w = target_w.min(shaft - motor_w).max(0.0);
        let shortfall_w = nonneg_or_zero((shaft - motor_w - engine_w) * self.eta_d());
        (motor_w, engine_w, shortfall_w)
    }

    /// Battery only: the motor takes the demand within the discharge (net of aux) and motor
    /// limits, regeneration within the charge limit (plus aux); the engine off.
    pub fn bev(&self, charging: bool, mode: Mode) -> Requests {
        let e = self.electric(
            self.d,
            self.regen_cap,
            nonneg_or_zero(self.max_dis - self.aux),
            self.max_chg + self.aux,
        );
        Requests {
            motor_w: e.motor_w,
            brake_w: e.brake_w,
            engine_w: 0.0,
            engine_on: false,
            mode,
            shortfall_w: e.shortfall_w,
            state: ControlState {
                charging,
                ..self.turned(false)
            },
            wake_at_s: None,
        }
    }
}
