//! Electric machines, the engine and fixed-efficiency converters (FASTSim 3.1.0 conventions).
//!
//! * [`ElectricMachine`] — paper eqs. 2 and 9: `P_mech = η_EM(P_mech/P_max)·P_elec` when
//!   motoring, `P_elec = η_regen·P_mech` when regenerating (`P_mech < 0`).
//! * [`CombustionEngine`] — paper eqs. 1 and 8: `P_shaft = η_ICE(P_shaft/P_max)·P_fuel`, `P_fuel ≥` idle.
//! * [`Converter`] — inverter, generator, transmission: `P_out = η·P_in` in either direction.
//!
//! Powers are in \[W\], positive towards the wheels. Efficiency maps are over the **output**
//! power fraction `P_out/P_max` (FASTSim), so the forward direction (output → input) is an
//! explicit division and the inverse is solved (see [`ElectricMachine::mech_power_for_electrical`]).
//!
//! ```
//! use evdevs::powertrain::machine::ElectricMachine;
//!
//! let m: ElectricMachine = ron::from_str(
//!     "(max_power_w: 53000.0, efficiency: Map(x: [0.0, 0.4, 1.0], eff: [0.85, 0.94, 0.92]))",
//! )?;
//! m.validate()?;
//! let p_elec = m.electrical_power_for_mech(21_200.0); // at 40 % load, η = 0.94
//! assert!((p_elec - 21_200.0 / 0.94).abs() < 1e-9);
//! assert!((m.mech_power_for_electrical(p_elec) - 21_200.0).abs() < 1e-9);
//! assert!((m.electrical_power_for_mech(-1000.0) + 850.0).abs() < 1e-9); // regen at η(0)
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use super::map::{EfficiencyMap, Table1D};

/// An invalid machine parameter (field path as in `torque_limit.gear_ratio`).
pub type MachineError = crate::powertrain::param::ParamError;

use crate::powertrain::param::{covered, efficiency, positive, require};

/// A power after clamping to a limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clamped {
    /// The clamped power \[W\].
    pub power_w: f64,
    /// Whether the request exceeded the limit (and was clamped).
    pub limited: bool,
}

fn clamp_sym(p: f64, max: f64) -> Clamped {
    let c = p.clamp(-max, max);
    Clamped {
        power_w: c,
        limited: c != p,
    }
}

/// Solves `P_out/η(P_out/P_max) = p_in` for the smallest `P_out ≥ 0`, given `p_in ≥ 0` \[W\].
///
/// With `x = P_out/P_max` and `y = p_in/P_max`, `g(x) = x − y·η(x)` is piecewise linear
/// between the breakpoints `0, x_i > 0` of the (clamped) map, with `g(0) = −y·η(0) ≤ 0`; beyond
/// the last breakpoint η is constant, so `g → ∞` and a root always exists. We scan the
/// intervals in order and solve the first one with a sign change exactly (linear), so the
/// result is exact to rounding, allocation-free, and well defined even where `P/η(P)` is not
/// monotonic (the lowest-output solution is taken). A step map is inverted by
/// [`invert_step_map`].
fn invert_output_map(map: &EfficiencyMap, p_max: f64, p_in: f64) -> f64 {
    if p_in <= 0.0 {
        return 0.0;
    }
    if let Some(t) = map.as_table().filter(|t| t.strategy().is_step()) {
        return invert_step_map(t, p_max, p_in);
    }
    let y = p_in / p_max;
    let g = |x: f64| x - y * map.eval(x);
    let mut a = 0.0;
    let mut ga = g(a);
    if let Some(t) = map.as_table() {
        for &b in t.x().iter().filter(|&&b| b > 0.0) {
            let gb = g(b);
            if gb >= 0.0 {
                // ga < 0 ≤ gb: linear root in [a, b].
                return p_max * (a + (b - a) * (-ga) / (gb - ga));
            }
            a = b;
            ga = gb;
        }
    }
    // Constant map, or beyond the last breakpoint, where η is constant: x = y·η.
    p_in * map.last_value()
}

/// Most one-ulp steps down [`invert_step_map`] takes to bring its result within the budget
/// (it needs one or two: the result is a breakpoint or an exact root, rounded).
const STEP_INVERSE_ULPS: usize = 64;

/// [`invert_output_map`] for a step map (`p_in > 0`): the largest output `P_out` \[W\] reached
/// from 0 without the input `h(P) = P/η(P/P_max)` ever exceeding `p_in` \[W\].
///
/// On each step of the map η is a constant `η_k`, so `h` is linear and increasing there and
/// jumps at the steps' ends. In increasing order, the first step whose end the budget does not
/// pass holds the answer: the root `P = p_in·η_k` if it lies on the step, else the step's start
/// — the budget falls in a jump of `h` (η steps *down* there, so `P/η` jumps up): no output
/// draws exactly `p_in`, and the answer is the last output before the jump, which draws less.
/// The result is then lowered by ulps until the forward map, evaluated exactly as
/// [`ElectricMachine::electrical_power_for_mech`] evaluates it, draws at most `p_in`: a step's
/// end belongs to one side only, and `(P_max·x)/P_max` need not round back to `x`.
fn invert_step_map(t: &Table1D, p_max: f64, p_in: f64) -> f64 {
    let y = p_in / p_max;
    let mut p = p_in * t.last_value();
    for s in t.steps().filter(|s| s.hi > 0.0) {
        let r = y * s.value;
        if r < s.lo {
            // A jump at s.lo > 0 (the first step kept contains 0 < r): its start.
            p = p_max * s.lo;
            break;
        }
        if r < s.hi {
            p = p_in * s.value;
            break;
        }
    }
    let draws = |p: f64| p / t.eval_clamped(p / p_max);
    for _ in 0..STEP_INVERSE_ULPS {
        if !(p > 0.0 && draws(p) > p_in) {
            break;
        }
        // The next float below a positive p.
        p = f64::from_bits(p.to_bits() - 1);
    }
    p
}

/// Speed-dependent force limit of a machine with a maximum torque, through a fixed gear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueLimit {
    /// Maximum machine torque \[N·m\], > 0.
    pub max_torque_nm: f64,
    /// Wheel rolling radius \[m\], > 0.
    pub wheel_radius_m: f64,
    /// Machine-to-wheel speed ratio (machine speed / wheel speed) [-], > 0.
    pub gear_ratio: f64,
}

impl TorqueLimit {
    /// Maximum tractive force at the wheel, `F = T_max·G/r` \[N\].
    pub fn max_wheel_force_n(&self) -> f64 {
        self.max_torque_nm * self.gear_ratio / self.wheel_radius_m
    }
}

/// An electric machine (traction motor or motor-generator), FASTSim style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElectricMachine {
    /// Rated mechanical output power `P_max` \[W\], > 0 (limit in both directions).
    pub max_power_w: f64,
    /// Efficiency over the mechanical output power fraction `P_mech/P_max` [-] (paper eq. 9).
    pub efficiency: EfficiencyMap,
    /// Regeneration efficiency [-] in (0, 1] (default: the map at zero load, FASTSim 3.1.0).
    #[serde(default)]
    pub regen_efficiency: Option<f64>,
    /// Optional torque limit, giving a speed-dependent force/power limit (default none).
    #[serde(default)]
    pub torque_limit: Option<TorqueLimit>,
}

impl ElectricMachine {
    /// Checks the parameters (power > 0, regen η in (0, 1], torque-limit values > 0, a map
    /// with `extrapolate: Error` covering the output-power fraction [0, 1]), naming the
    /// field. The map is validated when built.
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)?;
        covered(
            "efficiency",
            "output-power fraction P_mech/P_max [-]",
            self.efficiency.uncovered(0.0, 1.0),
        )?;
        if let Some(e) = self.regen_efficiency {
            efficiency("regen_efficiency", e)?;
        }
        if let Some(t) = &self.torque_limit {
            positive("torque_limit.max_torque_nm", t.max_torque_nm)?;
            positive("torque_limit.wheel_radius_m", t.wheel_radius_m)?;
            positive("torque_limit.gear_ratio", t.gear_ratio)?;
        }
        Ok(())
    }

    /// Motoring efficiency [-] at mechanical output `p_mech_w` \[W\] (≥ 0), `η(P/P_max)`.
    pub fn motoring_efficiency(&self, p_mech_w: f64) -> f64 {
        self.efficiency.eval(p_mech_w / self.max_power_w)
    }

    /// Regeneration efficiency [-]: `regen_efficiency`, else the map at zero load.
    pub fn regen_eff(&self) -> f64 {
        self.regen_efficiency
            .unwrap_or_else(|| self.efficiency.eval(0.0))
    }

    /// Electrical power \[W\] for mechanical output `p_mech_w` \[W\] (paper eqs. 2, 9):
    /// motoring `P_elec = P_mech/η(P_mech/P_max)`, regen (`P_mech < 0`) `P_elec = P_mech·η_regen`.
    /// Not clamped: see [`ElectricMachine::clamp_mech_power`].
    pub fn electrical_power_for_mech(&self, p_mech_w: f64) -> f64 {
        if p_mech_w >= 0.0 {
            p_mech_w / self.motoring_efficiency(p_mech_w)
        } else {
            p_mech_w * self.regen_eff()
        }
    }

    /// Mechanical output \[W\] for electrical input `p_elec_w` \[W\], the inverse of
    /// [`ElectricMachine::electrical_power_for_mech`]: regen `P_mech = P_elec/η_regen`;
    /// motoring solves `P_mech/η(P_mech/P_max) = P_elec` exactly per linear segment of the map
    /// (smallest root; see the module doc); for a step map, the largest output reached from 0
    /// without drawing more than `P_elec` (where η steps down, no output draws exactly
    /// `P_elec`: the output just before the step).
    pub fn mech_power_for_electrical(&self, p_elec_w: f64) -> f64 {
        if p_elec_w >= 0.0 {
            invert_output_map(&self.efficiency, self.max_power_w, p_elec_w)
        } else {
            p_elec_w / self.regen_eff()
        }
    }

    /// Machine loss `P_elec − P_mech` \[W\] (≥ 0) at mechanical output `p_mech_w` \[W\].
    pub fn loss_w(&self, p_mech_w: f64) -> f64 {
        let p_elec = self.electrical_power_for_mech(p_mech_w);
        p_elec - p_mech_w
    }

    /// Mechanical power limit \[W\] at vehicle speed `v_mps` \[m/s\]: `P_max`, and with a
    /// torque limit also `F_max·|v|` (the constant-torque region).
    pub fn max_mech_power_at_w(&self, v_mps: f64) -> f64 {
        self.torque_limit.as_ref().map_or(self.max_power_w, |t| {
            self.max_power_w.min(t.max_wheel_force_n() * v_mps.abs())
        })
    }

    /// Clamps a mechanical power request `p_mech_w` \[W\] to `±P_max` (and the torque limit
    /// at `v_mps` \[m/s\] if given), flagging whether it was limited.
    pub fn clamp_mech_power(&self, p_mech_w: f64, v_mps: Option<f64>) -> Clamped {
        let max = v_mps.map_or(self.max_power_w, |v| self.max_mech_power_at_w(v));
        clamp_sym(p_mech_w, max)
    }
}

fn default_zero() -> f64 {
    0.0
}

/// A combustion engine (fuel converter), FASTSim style.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CombustionEngine {
    /// Rated shaft power `P_max` \[W\], > 0.
    pub max_power_w: f64,
    /// Efficiency over the shaft output power fraction `P/P_max` [-] (paper eq. 8).
    pub efficiency: EfficiencyMap,
    /// Fuel power while idling (the minimum while on) \[W\], ≥ 0 (default 0).
    #[serde(default = "default_zero")]
    pub idle_fuel_w: f64,
    /// Fuel lower heating value \[J/kg\], > 0.
    pub fuel_lhv_j_per_kg: f64,
    /// Fuel density \[kg/L\], > 0.
    pub fuel_density_kg_per_l: f64,
}

impl CombustionEngine {
    /// Checks the parameters (a map with `extrapolate: Error` must cover the output-power
    /// fraction [0, 1]), naming the field.
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)?;
        covered(
            "efficiency",
            "output-power fraction P_shaft/P_max [-]",
            self.efficiency.uncovered(0.0, 1.0),
        )?;
        require(
            "idle_fuel_w",
            self.idle_fuel_w,
            self.idle_fuel_w >= 0.0,
            "must be finite and ≥ 0",
        )?;
        positive("fuel_lhv_j_per_kg", self.fuel_lhv_j_per_kg)?;
        positive("fuel_density_kg_per_l", self.fuel_density_kg_per_l)?;
        Ok(())
    }

    /// Efficiency [-] at shaft output `p_shaft_w` \[W\], `η(P/P_max)` (clamped map).
    pub fn efficiency_at(&self, p_shaft_w: f64) -> f64 {
        self.efficiency.eval(p_shaft_w / self.max_power_w)
    }

    /// Fuel power \[W\] of a running engine at shaft output `p_shaft_w` \[W\] (paper eqs. 1, 8):
    /// `P_fuel = max(P/η(P/P_max), idle_fuel_w)`; a non-positive output gives the idle fuel.
    pub fn fuel_power_for_shaft(&self, p_shaft_w: f64) -> f64 {
        if p_shaft_w <= 0.0 {
            self.idle_fuel_w
        } else {
            (p_shaft_w / self.efficiency_at(p_shaft_w)).max(self.idle_fuel_w)
        }
    }

    /// Shaft power \[W\] a fuel power `p_fuel_w` \[W\] yields (inverse of
    /// [`CombustionEngine::fuel_power_for_shaft`], exact per map segment; 0 at or below idle fuel).
    pub fn shaft_power_for_fuel(&self, p_fuel_w: f64) -> f64 {
        if p_fuel_w <= self.idle_fuel_w {
            return 0.0;
        }
        invert_output_map(&self.efficiency, self.max_power_w, p_fuel_w)
    }

    /// Clamps a shaft power request `p_shaft_w` \[W\] to `[0, P_max]`, flagging a clamp.
    pub fn clamp_shaft_power(&self, p_shaft_w: f64) -> Clamped {
        let c = p_shaft_w.clamp(0.0, self.max_power_w);
        Clamped {
            power_w: c,
            limited: c != p_shaft_w,
        }
    }

    /// Fuel mass rate \[kg/s\] for fuel power `p_fuel_w` \[W\]: `P_fuel/LHV`.
    pub fn fuel_mass_rate_kg_per_s(&self, p_fuel_w: f64) -> f64 {
        p_fuel_w / self.fuel_lhv_j_per_kg
    }

    /// Fuel volume \[L\] of fuel energy `energy_j` \[J\]: `E/(LHV·ρ)`.
    pub fn fuel_litres_for_energy(&self, energy_j: f64) -> f64 {
        energy_j / (self.fuel_lhv_j_per_kg * self.fuel_density_kg_per_l)
    }

    /// Fuel volume \[L\] of fuel mass `mass_kg` \[kg\]: `m/ρ`.
    pub fn fuel_litres_for_mass(&self, mass_kg: f64) -> f64 {
        mass_kg / self.fuel_density_kg_per_l
    }
}

/// A fixed-efficiency power converter (inverter, generator, transmission): `P_out = η·P_in`
/// for power flowing forward (`P_in ≥ 0`, towards the wheels); for power flowing backwards
/// (regen, negative powers) the output side supplies `|P_out|` and the input side receives
/// `η·|P_out|`, i.e. `P_in = η·P_out`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Converter {
    /// Efficiency η [-] in (0, 1].
    pub efficiency: f64,
}

impl Converter {
    /// Checks `efficiency ∈ (0, 1]`.
    pub fn validate(&self) -> Result<(), MachineError> {
        efficiency("efficiency", self.efficiency)
    }

    /// Output power \[W\] for input power `p_in_w` \[W\]: `η·P_in` forward, `P_in/η` backward.
    pub fn output_for_input(&self, p_in_w: f64) -> f64 {
        if p_in_w >= 0.0 {
            self.efficiency * p_in_w
        } else {
            p_in_w / self.efficiency
        }
    }

    /// Input power \[W\] for output power `p_out_w` \[W\]: `P_out/η` forward, `η·P_out`
    /// backward (the inverse of [`Converter::output_for_input`]).
    pub fn input_for_output(&self, p_out_w: f64) -> f64 {
        if p_out_w >= 0.0 {
            p_out_w / self.efficiency
        } else {
            p_out_w * self.efficiency
        }
    }

    /// Loss `|P_in| − |P_out|` \[W\] (≥ 0) at input power `p_in_w` \[W\].
    pub fn loss_w(&self, p_in_w: f64) -> f64 {
        p_in_w - self.output_for_input(p_in_w)
    }
}

/// A DC/DC converter between a bus and a pack: rated power and an efficiency over the
/// bus-side load fraction `|P_bus|/P_max`. Bus-side power `P_bus` is positive when the pack
/// discharges into the bus: the pack then delivers `P_bus/η`; charging (`P_bus < 0`) the pack
/// receives `|P_bus|·η`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DcDcConverter {
    /// Rated power `P_max` \[W\], > 0, on the bus side, both ways.
    pub max_power_w: f64,
    /// Efficiency over `|P_bus|/P_max` [-].
    pub efficiency: EfficiencyMap,
}

/// Bisection steps of the DC/DC limit inversions (the interval shrinks to `P_max·2⁻⁶⁰`).
const DCDC_BISECTIONS: usize = 60;

impl DcDcConverter {
    /// Checks `max_power_w > 0` and that a map with `extrapolate: Error` covers the load
    /// fraction [0, 1] (the map itself is checked when deserialised).
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)?;
        covered(
            "efficiency",
            "bus-side load fraction |P_bus|/P_max [-]",
            self.efficiency.uncovered(0.0, 1.0),
        )
    }

    /// Efficiency [-] at bus-side power `p_bus_w` \[W\].
    pub fn efficiency_at(&self, p_bus_w: f64) -> f64 {
        self.efficiency.eval(p_bus_w.abs() / self.max_power_w)
    }

    /// Pack-side power \[W\] for bus-side power `p_bus_w` \[W\] (not clamped).
    pub fn pack_power_for_bus(&self, p_bus_w: f64) -> f64 {
        let eta = self.efficiency_at(p_bus_w);
        if p_bus_w >= 0.0 {
            p_bus_w / eta
        } else {
            p_bus_w * eta
        }
    }

    /// Largest bus-side discharge power \[W\] (≤ `P_max`) for which the pack delivers at most
    /// `pack_max_w` \[W\] (≥ 0; ∞ = unlimited).
    pub fn bus_discharge_limit_w(&self, pack_max_w: f64) -> f64 {
        self.largest(|p| self.pack_power_for_bus(p) <= pack_max_w)
    }

    /// Largest bus-side charge power magnitude \[W\] (≤ `P_max`) for which the pack takes at
    /// most `pack_max_w` \[W\] (a magnitude ≥ 0; ∞ = unlimited).
    pub fn bus_charge_limit_w(&self, pack_max_w: f64) -> f64 {
        self.largest(|p| -self.pack_power_for_bus(-p) <= pack_max_w)
    }

    /// The largest `p` in `[0, P_max]` with `ok(p)`, by bisection: exact where the pack power
    /// grows with the bus power (`P/η(P)` increasing — every map whose efficiency does not
    /// jump up faster than the load), conservative otherwise (a smaller feasible limit).
    fn largest(&self, ok: impl Fn(f64) -> bool) -> f64 {
        let max = self.max_power_w;
        if ok(max) {
            return max;
        }
        let (mut lo, mut hi) = (0.0, max);
        if !ok(lo) {
            return 0.0;
        }
        for _ in 0..DCDC_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if ok(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::table::{Extrapolate, Interpolation};
    use approx::assert_relative_eq;

    #[test]
    fn dcdc_converts_both_ways_and_inverts_its_limits() {
        let c = DcDcConverter {
            max_power_w: 50_000.0,
            efficiency: EfficiencyMap::map(vec![0.0, 0.5, 1.0], vec![0.9, 0.98, 0.96]).unwrap(),
        };
        c.validate().unwrap();
        assert_relative_eq!(c.pack_power_for_bus(25_000.0), 25_000.0 / 0.98);
        assert_relative_eq!(c.pack_power_for_bus(-25_000.0), -25_000.0 * 0.98);
        // The pack can deliver 20 kW: the bus gets p with p/η(p) = 20 kW.
        let p = c.bus_discharge_limit_w(20_000.0);
        assert_relative_eq!(c.pack_power_for_bus(p), 20_000.0, max_relative = 1e-12);
        let q = c.bus_charge_limit_w(10_000.0);
        assert_relative_eq!(-c.pack_power_for_bus(-q), 10_000.0, max_relative = 1e-12);
        // The rating binds first; a blocked pack gives nothing.
        assert_eq!(c.bus_discharge_limit_w(f64::INFINITY), 50_000.0);
        assert_eq!(c.bus_charge_limit_w(0.0), 0.0);
        assert!(DcDcConverter {
            max_power_w: 0.0,
            ..c
        }
        .validate()
        .is_err());
    }

    /// Exact expressions and per-segment linear solves: rounding only.
    const EXACT: f64 = 1e-12;

    fn vehicle(name: &str) -> serde_json::Value {
        let p = format!(
            "{}/tests/data/vehicles/{name}.json",
            env!("CARGO_MANIFEST_DIR")
        );
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    }

    fn floats(v: &serde_json::Value) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    }

    fn motor(name: &str) -> ElectricMachine {
        let m = &vehicle(name)["motor"];
        let map = &m["eff_vs_mech_output_power_fraction"];
        ElectricMachine {
            max_power_w: m["pwr_out_max_W"].as_f64().unwrap(),
            efficiency: EfficiencyMap::map(floats(&map["power_fraction"]), floats(&map["eff"]))
                .unwrap(),
            regen_efficiency: None,
            torque_limit: None,
        }
    }

    fn prius_engine() -> CombustionEngine {
        let e = &vehicle("hev_2016_toyota_prius_two")["engine"];
        let map = &e["eff_vs_output_power_fraction"];
        CombustionEngine {
            max_power_w: e["pwr_out_max_W"].as_f64().unwrap(),
            efficiency: EfficiencyMap::map(
                floats(&map["power_fraction_of_pwr_out_max"]),
                floats(&map["eff"]),
            )
            .unwrap(),
            idle_fuel_w: 0.0,
            fuel_lhv_j_per_kg: 43.2e6,
            fuel_density_kg_per_l: 0.745,
        }
    }

    #[test]
    fn motor_round_trip() {
        for name in ["hev_2016_toyota_prius_two", "bev_2020_chevrolet_bolt"] {
            let m = motor(name);
            m.validate().unwrap();
            let pmax = m.max_power_w;
            // Grid points, interior points, beyond P_max, and regen.
            for frac in [
                0.0, 1e-6, 0.01, 0.02, 0.05, 0.1, 0.33, 0.4, 0.77, 1.0, 1.3, -0.2, -1.0,
            ] {
                let p_mech = frac * pmax;
                let p_elec = m.electrical_power_for_mech(p_mech);
                let back = m.mech_power_for_electrical(p_elec);
                assert!(
                    (back - p_mech).abs() <= EXACT * pmax,
                    "{name} {frac}: {back} vs {p_mech}"
                );
                assert!(m.loss_w(p_mech) >= 0.0);
                // Direct check of the forward relation.
                if p_mech > 0.0 {
                    assert_relative_eq!(
                        p_elec * m.motoring_efficiency(p_mech),
                        p_mech,
                        max_relative = EXACT
                    );
                }
            }
        }
        // Constant map.
        let c = ElectricMachine {
            max_power_w: 1e5,
            efficiency: EfficiencyMap::constant(0.9).unwrap(),
            regen_efficiency: Some(0.8),
            torque_limit: None,
        };
        assert_relative_eq!(
            c.mech_power_for_electrical(1000.0),
            900.0,
            max_relative = EXACT
        );
        assert_relative_eq!(
            c.mech_power_for_electrical(-800.0),
            -1000.0,
            max_relative = EXACT
        );
    }

    #[test]
    fn regen_uses_zero_load_efficiency_by_default() {
        let m = motor("bev_2020_chevrolet_bolt");
        let eta0 = vehicle("bev_2020_chevrolet_bolt")["motor"]["eff_at_zero_power"]
            .as_f64()
            .unwrap();
        assert_eq!(m.regen_eff(), eta0);
        for p in [-1.0, -10e3, -149e3] {
            assert_relative_eq!(
                m.electrical_power_for_mech(p),
                p * eta0,
                max_relative = EXACT
            );
        }
        let mut m2 = m.clone();
        m2.regen_efficiency = Some(0.9);
        assert_relative_eq!(
            m2.electrical_power_for_mech(-1e3),
            -900.0,
            max_relative = EXACT
        );
        m2.regen_efficiency = Some(1.5);
        assert!(matches!(
            m2.validate(),
            Err(MachineError::Invalid {
                field: "regen_efficiency",
                ..
            })
        ));
    }

    #[test]
    fn clamping_and_torque_limit() {
        let mut m = motor("hev_2016_toyota_prius_two");
        let c = m.clamp_mech_power(60e3, None);
        assert_eq!(
            c,
            Clamped {
                power_w: 53e3,
                limited: true
            }
        );
        let c = m.clamp_mech_power(-60e3, None);
        assert_eq!(
            c,
            Clamped {
                power_w: -53e3,
                limited: true
            }
        );
        assert!(!m.clamp_mech_power(10e3, None).limited);
        m.torque_limit = Some(TorqueLimit {
            max_torque_nm: 163.0,
            wheel_radius_m: 0.3175,
            gear_ratio: 3.0,
        });
        m.validate().unwrap();
        let f = 163.0 * 3.0 / 0.3175;
        let t = m.torque_limit.as_ref().unwrap();
        assert_relative_eq!(t.max_wheel_force_n(), f, max_relative = EXACT);
        assert_relative_eq!(m.max_mech_power_at_w(10.0), f * 10.0, max_relative = EXACT);
        assert_eq!(m.max_mech_power_at_w(100.0), 53e3);
        let c = m.clamp_mech_power(20e3, Some(10.0));
        assert!(c.limited);
        assert_relative_eq!(c.power_w, f * 10.0, max_relative = EXACT);
        m.torque_limit.as_mut().unwrap().gear_ratio = 0.0;
        assert!(matches!(
            m.validate(),
            Err(MachineError::Invalid {
                field: "torque_limit.gear_ratio",
                ..
            })
        ));
    }

    /// Prius peak efficiency: 0.14·71 kW at η = 0.38.
    #[test]
    fn engine_fuel_power_at_prius_peak() {
        let e = prius_engine();
        e.validate().unwrap();
        let p = 0.14 * 71_000.0;
        assert_relative_eq!(e.efficiency_at(p), 0.38, max_relative = EXACT);
        let p_fuel = e.fuel_power_for_shaft(p);
        assert_relative_eq!(p_fuel, p / 0.38, max_relative = EXACT);
        assert_relative_eq!(e.shaft_power_for_fuel(p_fuel), p, max_relative = EXACT);
        assert_eq!(e.fuel_power_for_shaft(0.0), 0.0);
        // Mass and volume.
        let mdot = e.fuel_mass_rate_kg_per_s(p_fuel);
        assert_relative_eq!(mdot, p / 0.38 / 43.2e6, max_relative = EXACT);
        assert_relative_eq!(
            e.fuel_litres_for_energy(p_fuel * 3600.0),
            e.fuel_litres_for_mass(mdot * 3600.0),
            max_relative = EXACT
        );
        // Idle floor.
        let mut e2 = e.clone();
        e2.idle_fuel_w = 5000.0;
        assert_eq!(e2.fuel_power_for_shaft(0.0), 5000.0);
        assert_eq!(e2.fuel_power_for_shaft(10.0), 5000.0);
        assert_relative_eq!(e2.fuel_power_for_shaft(p), p / 0.38, max_relative = EXACT);
        assert_eq!(e2.shaft_power_for_fuel(4000.0), 0.0);
        assert_eq!(
            e.clamp_shaft_power(80e3),
            Clamped {
                power_w: 71e3,
                limited: true
            }
        );
        // Round trip across the steep low-load segments too.
        for frac in [0.001, 0.005, 0.01, 0.05, 0.3, 0.9, 1.0] {
            let p = frac * e.max_power_w;
            assert_relative_eq!(
                e.shaft_power_for_fuel(e.fuel_power_for_shaft(p)),
                p,
                max_relative = 1e-10
            );
        }
    }

    #[test]
    fn converter_both_directions() {
        let c = Converter { efficiency: 0.95 };
        c.validate().unwrap();
        assert_relative_eq!(c.output_for_input(1000.0), 950.0, max_relative = EXACT);
        assert_relative_eq!(c.input_for_output(950.0), 1000.0, max_relative = EXACT);
        // Regen: the wheels push 1000 W back, 950 W reach the input side.
        assert_relative_eq!(c.input_for_output(-1000.0), -950.0, max_relative = EXACT);
        assert_relative_eq!(c.output_for_input(-950.0), -1000.0, max_relative = EXACT);
        assert_relative_eq!(c.loss_w(1000.0), 50.0, max_relative = 1e-9);
        assert_relative_eq!(c.loss_w(-950.0), 50.0, max_relative = 1e-9);
        assert!(Converter { efficiency: 0.0 }.validate().is_err());
        let r: Converter = ron::from_str("(efficiency: 0.98)").unwrap();
        assert_eq!(r.efficiency, 0.98);
        assert!(ron::from_str::<Converter>("(eta: 0.98)").is_err());
    }

    /// A 100 kW machine over `x = [0, 0.5, 1]`, `η = [0.8, 0.95, 0.9]` read as `strategy`:
    /// η rises (the input `P/η` falls at the step) then falls (the input jumps up).
    fn stepped(strategy: Interpolation) -> ElectricMachine {
        ElectricMachine {
            max_power_w: 100_000.0,
            efficiency: EfficiencyMap::map(vec![0.0, 0.5, 1.0], vec![0.8, 0.95, 0.9])
                .unwrap()
                .with_strategy(strategy),
            regen_efficiency: None,
            torque_limit: None,
        }
    }

    /// The inverse of a step map against hand values: the root `p_in·η` on its step, the
    /// smallest where there are two, and where the input jumps over the budget the output just
    /// before the jump.
    #[test]
    fn step_maps_invert_exactly_and_stay_within_the_budget() {
        let left = stepped(Interpolation::LeftNearest);
        left.validate().unwrap();
        // Steps [0, 50k): η 0.8, inputs up to 62.5 kW; [50k, 100k): 0.95, 52.6…105.3 kW;
        // [100 kW, ∞): 0.9, from 111.1 kW.
        assert_eq!(left.mech_power_for_electrical(40_000.0), 32_000.0);
        // 55 kW is drawn both at 44 kW (η 0.8) and at 52.25 kW (η 0.95): the smaller.
        assert_eq!(left.mech_power_for_electrical(55_000.0), 44_000.0);
        // 70 kW is beyond the first step: on the second.
        assert_relative_eq!(
            left.mech_power_for_electrical(70_000.0),
            66_500.0,
            max_relative = EXACT
        );
        // 108 kW falls in the jump at 100 kW (105.3 → 111.1 kW): the output just below it.
        let p = left.mech_power_for_electrical(108_000.0);
        assert!(p < 100_000.0 && p > 100_000.0 * (1.0 - 1e-14), "{p}");
        assert_eq!(left.motoring_efficiency(p), 0.95);
        assert!(left.electrical_power_for_mech(p) <= 108_000.0);
        assert!(left.electrical_power_for_mech(100_000.0) > 108_000.0);
        assert_relative_eq!(
            left.mech_power_for_electrical(120_000.0),
            108_000.0,
            max_relative = EXACT
        );

        // RightNearest: (−∞, 0]: 0.8, (0, 50k]: 0.95, (50 kW, ∞): 0.9. The output at a step's
        // end belongs to the step before: 54 kW falls in the jump at 50 kW, which is reached.
        let right = stepped(Interpolation::RightNearest);
        assert_relative_eq!(
            right.mech_power_for_electrical(38_000.0),
            36_100.0,
            max_relative = EXACT
        );
        assert_eq!(right.mech_power_for_electrical(54_000.0), 50_000.0);
        assert_relative_eq!(
            right.mech_power_for_electrical(60_000.0),
            54_000.0,
            max_relative = EXACT
        );

        // Nearest: [0, 25k): 0.8, [25k, 75k): 0.95, [75 kW, ∞): 0.9 (ties upward). 80 kW falls
        // in the jump at 75 kW (78.9 → 83.3 kW).
        let near = stepped(Interpolation::Nearest);
        assert_relative_eq!(
            near.mech_power_for_electrical(30_000.0),
            24_000.0,
            max_relative = EXACT
        );
        let p = near.mech_power_for_electrical(80_000.0);
        assert!(p < 75_000.0 && p > 75_000.0 * (1.0 - 1e-14), "{p}");
        assert!(near.electrical_power_for_mech(p) <= 80_000.0);

        // Everywhere: within the budget, and nothing larger reachable without exceeding it.
        for m in [&left, &right, &near] {
            for k in 1..=300 {
                let p_in = 500.0 * k as f64;
                let p = m.mech_power_for_electrical(p_in);
                assert!(m.electrical_power_for_mech(p) <= p_in, "{p_in}: {p}");
                // Every output up to p draws at most p_in (sampled), and a bit more does not.
                for j in 0..=50 {
                    let q = p * j as f64 / 50.0;
                    assert!(m.electrical_power_for_mech(q) <= p_in * (1.0 + 1e-12));
                }
                assert!(m.electrical_power_for_mech(p * (1.0 + 1e-9) + 1e-6) > p_in);
            }
            assert_eq!(m.mech_power_for_electrical(0.0), 0.0);
            assert_eq!(m.mech_power_for_electrical(-1.0), -1.0 / 0.8);
        }
    }

    #[test]
    fn an_engine_step_map_inverts_too() {
        let e = CombustionEngine {
            max_power_w: 50_000.0,
            efficiency: EfficiencyMap::map(vec![0.0, 0.4, 1.0], vec![0.2, 0.36, 0.3])
                .unwrap()
                .with_strategy(Interpolation::LeftNearest),
            idle_fuel_w: 1000.0,
            fuel_lhv_j_per_kg: 42.6e6,
            fuel_density_kg_per_l: 0.75,
        };
        e.validate().unwrap();
        // [0, 20 kW): η 0.2, fuel up to 100 kW; then 0.36 from 55.6 kW: 50 kW of fuel is 10 kW.
        assert_relative_eq!(
            e.shaft_power_for_fuel(50_000.0),
            10_000.0,
            max_relative = EXACT
        );
        assert_relative_eq!(
            e.fuel_power_for_shaft(10_000.0),
            50_000.0,
            max_relative = EXACT
        );
        assert_eq!(e.efficiency_at(30_000.0), 0.36);
    }

    /// `extrapolate: Error` is a load-time promise: the map must cover the output fraction
    /// [0, 1] the machine queries.
    #[test]
    fn an_error_map_must_cover_the_output_fraction() {
        let narrow = |lo: f64, hi: f64| {
            EfficiencyMap::map(vec![lo, hi], vec![0.9, 0.95])
                .unwrap()
                .with_extrapolate(Extrapolate::Error)
        };
        let motor = |eff: EfficiencyMap| ElectricMachine {
            max_power_w: 100_000.0,
            efficiency: eff,
            regen_efficiency: None,
            torque_limit: None,
        };
        let err = motor(narrow(0.1, 1.0)).validate().unwrap_err();
        assert_eq!(err.field(), "efficiency");
        let msg = err.to_string();
        assert!(
            msg.contains("efficiency: with `extrapolate: Error`")
                && msg.contains("output-power fraction P_mech/P_max")
                && msg.contains("does not cover [0, 0.1) of the domain [0, 1]"),
            "{msg}"
        );
        let err = motor(narrow(0.0, 0.8)).validate().unwrap_err();
        assert!(err.to_string().contains("(0.8, 1]"), "{err}");
        motor(narrow(0.0, 1.0)).validate().unwrap();
        motor(narrow(-0.5, 1.5)).validate().unwrap();
        // The same map clamped is accepted.
        motor(narrow(0.1, 0.8).with_extrapolate(Extrapolate::Clamp))
            .validate()
            .unwrap();
        // The engine and the DC/DC converter check the same domain.
        let engine = CombustionEngine {
            max_power_w: 50_000.0,
            efficiency: narrow(0.05, 1.0),
            idle_fuel_w: 0.0,
            fuel_lhv_j_per_kg: 42.6e6,
            fuel_density_kg_per_l: 0.75,
        };
        let msg = engine.validate().unwrap_err().to_string();
        assert!(
            msg.contains("P_shaft/P_max") && msg.contains("[0, 0.05)"),
            "{msg}"
        );
        let dcdc = DcDcConverter {
            max_power_w: 50_000.0,
            efficiency: narrow(0.0, 0.9),
        };
        let msg = dcdc.validate().unwrap_err().to_string();
        assert!(
            msg.contains("|P_bus|/P_max") && msg.contains("(0.9, 1]"),
            "{msg}"
        );
    }

    /// A covering `Error` map behaves as the clamped one, bit for bit, including the inverse
    /// that reads past its grid (no debug assertion fails).
    #[test]
    fn a_covering_error_map_runs_as_the_clamped_one() {
        for s in [
            Interpolation::Linear,
            Interpolation::LeftNearest,
            Interpolation::Nearest,
        ] {
            let clamp = stepped(s);
            let err = ElectricMachine {
                efficiency: clamp
                    .efficiency
                    .clone()
                    .with_extrapolate(Extrapolate::Error),
                ..clamp.clone()
            };
            err.validate().unwrap();
            for p in [
                0.0, 1.0, 30_000.0, 99_999.0, 100_000.0, 150_000.0, 400_000.0,
            ] {
                assert_eq!(
                    clamp.mech_power_for_electrical(p).to_bits(),
                    err.mech_power_for_electrical(p).to_bits(),
                    "{s:?} {p}"
                );
            }
            for p in [-5_000.0, 0.0, 20_000.0, 100_000.0] {
                assert_eq!(
                    clamp.electrical_power_for_mech(p).to_bits(),
                    err.electrical_power_for_mech(p).to_bits()
                );
            }
        }
    }
}
