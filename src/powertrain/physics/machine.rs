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

use super::map::EfficiencyMap;

/// An invalid machine parameter (field path as in `torque_limit.gear_ratio`).
pub type MachineError = crate::powertrain::param::ParamError;

use crate::powertrain::param::{efficiency, positive, require};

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
/// monotonic (the lowest-output solution is taken).
fn invert_output_map(map: &EfficiencyMap, p_max: f64, p_in: f64) -> f64 {
    if p_in <= 0.0 {
        return 0.0;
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
    p_in * map.eval(f64::INFINITY)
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
    /// Checks the parameters (power > 0, regen η in (0, 1], torque-limit values > 0), naming
    /// the field. The map is validated when built.
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)?;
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
    /// (smallest root; see the module doc).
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
    /// Checks the parameters, naming the field.
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)?;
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
    /// Checks `max_power_w > 0` (the map is checked when deserialised).
    pub fn validate(&self) -> Result<(), MachineError> {
        positive("max_power_w", self.max_power_w)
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
}
