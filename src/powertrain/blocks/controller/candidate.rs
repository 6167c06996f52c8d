//! One candidate operating point of a hybrid: for a wheel demand and an engine shaft power,
//! what the motor, the friction brakes, the generator and the battery do, and the engine's fuel
//! power — with the components' own maps. The equivalent-consumption strategies minimise over
//! these candidates, the replayed strategy applies one, and the DP optimum
//! (`studies::optimum`) tabulates them per cycle step.

use super::context::{ControllerContext, REGEN_TRACTION_MARGIN};

/// How the engine reaches the wheels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Engine → generator → DC bus (the context has a generator); the motor alone drives the
    /// wheels.
    Series,
    /// Engine and motor both on the driveline (eq. 3, `P_total = P_ICE + P_EM`).
    Parallel,
}

/// What one decision may draw on: the battery's terminal limits and aux load, and the
/// regeneration the speed and the tyres allow.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Vehicle speed \[m/s\] (the motor's torque limit, if any, applies at it).
    pub speed_mps: f64,
    /// Battery terminal discharge limit \[W\], ≥ 0.
    pub max_discharge_w: f64,
    /// Battery terminal charge limit \[W\], ≥ 0 (a magnitude).
    pub max_charge_w: f64,
    /// Aux load on the battery terminal \[W\], ≥ 0.
    pub aux_w: f64,
    /// The motor may generate: the speed is above the regeneration and `v_min` speeds.
    pub regen_ok: bool,
    /// Largest regenerating shaft power the tyres can give up while braking \[W\], ≥ 0.
    pub regen_cap_w: f64,
}

/// One operating point. Powers in \[W\].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Motor shaft power (negative: generating).
    pub motor_w: f64,
    /// Friction brake power at the wheel, ≥ 0.
    pub brake_w: f64,
    /// Engine shaft power, ≥ 0.
    pub engine_w: f64,
    /// Engine running (`engine_w > 0`).
    pub engine_on: bool,
    /// Generator DC output (series), ≥ 0.
    pub generator_w: f64,
    /// Battery terminal power, aux included (positive: discharging).
    pub battery_w: f64,
    /// Engine fuel power (0 when off).
    pub fuel_w: f64,
}

impl ControllerContext {
    /// The hybrid layout: series when the vehicle has a generator.
    pub fn layout(&self) -> Layout {
        if self.generator_eff.is_some() {
            Layout::Series
        } else {
            Layout::Parallel
        }
    }

    /// The budget of a decision at speed `speed_mps` \[m/s\] with the battery's terminal
    /// limits and aux load \[W\]: regeneration above `regen_min_speed_mps` and the Wheels'
    /// `v_min`, within [`REGEN_TRACTION_MARGIN`] × the tyre force × the speed.
    pub fn budget(
        &self,
        regen_min_speed_mps: f64,
        speed_mps: f64,
        max_discharge_w: f64,
        max_charge_w: f64,
        aux_w: f64,
    ) -> Budget {
        let regen_ok = speed_mps > regen_min_speed_mps.max(self.wheels_v_min_mps);
        let regen_cap_w = if regen_ok {
            self.driveline_eff * REGEN_TRACTION_MARGIN * self.traction_limit_n * speed_mps
        } else {
            0.0
        };
        Budget {
            speed_mps,
            max_discharge_w,
            max_charge_w,
            aux_w,
            regen_ok,
            regen_cap_w,
        }
    }

    /// Motor shaft power limit \[W\] at `v_mps` (its rating and torque limit; ∞ without a
    /// motor).
    pub fn motor_limit_w(&self, v_mps: f64) -> f64 {
        self.motor
            .as_ref()
            .map_or(f64::INFINITY, |m| m.max_mech_power_at_w(v_mps))
    }

    /// The range `(lo, hi)` \[W\] of engine shaft powers worth trying for wheel demand
    /// `demand_w` (outside it a candidate is infeasible or wastes fuel into the brakes):
    /// series `[0, P_max]`; parallel, traction: from what the motor cannot cover to the demand
    /// plus what the motor can absorb as generator; parallel, braking: up to what the motor can
    /// absorb beyond the regeneration. `lo > 0` means the engine must run.
    pub fn engine_range_w(&self, demand_w: f64, b: &Budget) -> (f64, f64) {
        let p_max = self.engine.as_ref().map_or(0.0, |e| e.max_power_w);
        if self.layout() == Layout::Series {
            return (0.0, p_max);
        }
        let motor_max = self.motor_limit_w(b.speed_mps);
        let gen_max = if b.regen_ok {
            motor_max.min(self.generating_cap_w(b.max_charge_w + b.aux_w))
        } else {
            0.0
        };
        let eta_d = self.driveline_eff;
        if demand_w >= 0.0 {
            let s = demand_w / eta_d;
            let lo = (s - motor_max).max(0.0);
            (lo.min(p_max), (s + gen_max).min(p_max))
        } else {
            let regen = (-demand_w * eta_d).min(b.regen_cap_w);
            (0.0, (gen_max - regen).clamp(0.0, p_max))
        }
    }

    /// The operating point for wheel demand `demand_w` \[W\] (negative: braking) with the engine
    /// at `engine_w` \[W\] (0: off), or `None` when it breaks a limit (the engine's rating, the
    /// motor's, the battery's terminal limits, generating below the regeneration speed) or does
    /// not meet a traction demand. Traction: parallel, the motor takes `S − engine_w` with
    /// `S = demand/η_d`; series, the motor takes `S` and the generator `η_g·engine_w` feeds
    /// the bus. Braking: the motor regenerates as far as the tyres, the motor and the battery
    /// allow, the rest is friction; a running engine charges through the motor (parallel, on
    /// top of the regeneration) or the generator (series).
    pub fn candidate(&self, demand_w: f64, engine_w: f64, b: &Budget) -> Option<Candidate> {
        let on = engine_w > 0.0;
        let fuel_w = if on {
            let e = self.engine.as_ref()?;
            if engine_w > e.max_power_w {
                return None;
            }
            e.fuel_power_for_shaft(engine_w)
        } else if engine_w == 0.0 {
            0.0
        } else {
            return None;
        };
        let eta_d = self.driveline_eff;
        let motor_max = self.motor_limit_w(b.speed_mps);
        let series = self.layout() == Layout::Series;
        let generator_w = if series {
            self.eta_gen() * engine_w
        } else {
            0.0
        };
        let (motor_w, brake_w) = if demand_w >= 0.0 {
            let s = demand_w / eta_d;
            let m = if series { s } else { s - engine_w };
            if m < 0.0 && !b.regen_ok {
                return None;
            }
            (m, 0.0)
        } else {
            let want = -demand_w * eta_d;
            let regen_cap = if b.regen_ok { b.regen_cap_w } else { 0.0 };
            if !series && on {
                // All the braking through the motor, plus the engine's power.
                if want > regen_cap || !b.regen_ok {
                    return None;
                }
                (-(want + engine_w), 0.0)
            } else {
                let cap = regen_cap
                    .min(motor_max)
                    .min(self.generating_cap_w(b.max_charge_w + b.aux_w));
                let r = want.min(cap).max(0.0);
                (-r, (want - r) / eta_d)
            }
        };
        if motor_w.abs() > motor_max {
            return None;
        }
        let battery_w = self.dc_for_shaft_w(motor_w) + b.aux_w - generator_w;
        if battery_w > b.max_discharge_w || -battery_w > b.max_charge_w {
            return None;
        }
        Some(Candidate {
            motor_w,
            brake_w,
            engine_w,
            engine_on: on,
            generator_w,
            battery_w,
            fuel_w,
        })
    }
}
