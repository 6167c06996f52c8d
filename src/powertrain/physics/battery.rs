//! Battery physics: the energy bucket (paper eqs. 4–5), the internal-resistance model with an
//! optional Thevenin 1-RC branch and an optional lumped thermal model (DESIGN §4).
//!
//! Pure, allocation-free functions over [`BatteryModel`] and the state [`BatteryState`]
//! `x = [SOC, V₁, T]`; the Battery block calls them.
//!
//! **Sign convention.** Terminal power `P` \[W\] and current `I` \[A\] are positive when the
//! battery *discharges* (power flows towards the wheels), negative when it charges.
//!
//! **Efficiency convention** (FASTSim's one-way efficiency η ∈ (0, 1], see [`ChargeEfficiency`]):
//! the chemical power drawn from (or stored into) the cell is
//! `P_chem = P/η` when discharging and `P_chem = P·η` when charging, so both directions lose
//! energy. In the current-based model the same factor multiplies the current:
//! `dSOC/dt = −I·f/(3600·Q_Ah)` with `f = 1/η` for `I > 0` and `f = η` for `I < 0`
//! (so `η = 1` is pure coulomb counting). Note that with `R₀ > 0` the ohmic losses are already
//! explicit; a FASTSim-derived η (which lumps the ohmic losses) would count them twice there.
//!
//! ```
//! use evdevs::powertrain::battery_model::{BatteryModel, CurrentSolve};
//!
//! let b: BatteryModel = ron::from_str(
//!     "(capacity: ChargeAh(charge_ah: 50.0, nominal_voltage_v: 360.0),
//!       ocv: Constant(360.0), r0_ohm: 0.1)",
//! )?;
//! b.validate()?;
//! let x = b.initial_state(0.8);
//! let sol = b.terminal_current(&x, 20_000.0); // 20 kW discharge
//! let i = sol.current_a();
//! assert!((b.terminal_voltage(&x, i) * i - 20_000.0).abs() < 1e-6);
//! // 360²/(4·0.1) = 324 kW is the most the cell can deliver:
//! assert!(matches!(b.terminal_current(&x, 400_000.0), CurrentSolve::Limited { .. }));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

use super::map::{MapError, Table1D, Table2D};
use crate::powertrain::param::{covered, positive, require, ParamError};

/// Seconds per hour [s/h]: converts A·h to coulombs and W·h to joules.
pub const SECONDS_PER_HOUR: f64 = 3600.0;

/// Cell temperature \[°C\] assumed when there is no thermal model (FASTSim's reference 22 °C,
/// the temperature of its `eff_vs_crate_at_22C` slice).
pub const DEFAULT_TEMPERATURE_C: f64 = 22.0;

/// An invalid battery parameter; `field` is the RON field path (`thermal.ambient_c`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BatteryModelError {
    /// A scalar parameter violates its requirement.
    #[error(transparent)]
    Invalid(#[from] ParamError),
    /// No `ocv`, although the battery is not an energy bucket.
    #[error(
        "ocv: missing; only an energy bucket (r0_ohm: 0, no rc, capacity: EnergyWh(...)) may \
         leave it out"
    )]
    MissingOcv,
    /// A table parameter is invalid.
    #[error("{field}: {error}")]
    Table {
        /// The parameter's field path.
        field: &'static str,
        /// What is wrong with the table (quoted in the message, so not also a `source()`:
        /// each message once).
        error: MapError,
    },
}

/// The battery's capacity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Capacity {
    /// Energy capacity `E_max` \[Wh\], > 0. RON: `EnergyWh(66000.0)`. The charge capacity is
    /// `Q = E_max/V_nom` with `V_nom` the mean OCV over SOC ∈ [0, 1] (so the current-based
    /// model stores the same energy `∫OCV dQ` as the bucket).
    EnergyWh(f64),
    /// Charge capacity. RON: `ChargeAh(charge_ah: 50.0, nominal_voltage_v: 360.0)`;
    /// `E_max = Q·V_nom`.
    ChargeAh {
        /// Charge capacity `Q` \[Ah\], > 0.
        charge_ah: f64,
        /// Nominal voltage `V_nom` \[V\], > 0.
        nominal_voltage_v: f64,
    },
}

/// Open-circuit voltage as a function of SOC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Ocv {
    /// A constant OCV \[V\], > 0. RON: `Constant(360.0)`.
    Constant(f64),
    /// OCV(SOC): `x` = SOC [-], `y` = OCV \[V\] (each > 0), linear or a step function
    /// (`strategy:`), clamped outside the grid or, with `extrapolate: Error`, checked to cover
    /// the SOC the battery reaches (see [`BatteryModel::validate`]).
    /// RON: `Table((x: [0.0, 1.0], y: [320.0, 400.0]))`.
    Table(Table1D),
}

impl Ocv {
    /// OCV \[V\] at `soc` [-] (the table's own reading; the battery reads it through
    /// [`BatteryModel::ocv_v`], which keeps an `extrapolate: Error` table within its domain).
    pub fn eval(&self, soc: f64) -> f64 {
        match self {
            Ocv::Constant(v) => *v,
            Ocv::Table(t) => t.eval(soc),
        }
    }

    /// Mean OCV over SOC ∈ [0, 1] \[V\]: the exact integral of the clamped table, by the
    /// trapezoidal rule between the breakpoints of a linear table, and as the sum of
    /// value × width over the steps of a step table.
    pub fn mean_v(&self) -> f64 {
        match self {
            Ocv::Constant(v) => *v,
            Ocv::Table(t) if t.strategy().is_step() => t
                .steps()
                .map(|s| {
                    let width = s.hi.min(1.0) - s.lo.max(0.0);
                    if width > 0.0 {
                        s.value * width
                    } else {
                        0.0
                    }
                })
                .sum(),
            Ocv::Table(t) => {
                // Breakpoints: 0, the grid points inside (0, 1), 1; OCV is linear between them.
                let mut acc = 0.0;
                let mut prev = 0.0;
                let mut prev_v = t.eval_clamped(0.0);
                for s in t
                    .x()
                    .iter()
                    .copied()
                    .filter(|&s| s > 0.0 && s < 1.0)
                    .chain([1.0])
                {
                    let v = t.eval_clamped(s);
                    acc += 0.5 * (prev_v + v) * (s - prev);
                    prev = s;
                    prev_v = v;
                }
                acc
            }
        }
    }
}

/// One-way charge/discharge efficiency η ∈ (0, 1] (FASTSim convention, see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ChargeEfficiency {
    /// A constant η [-]. RON: `Constant(0.985)`.
    Constant(f64),
    /// η over C-rate \[1/h\] × temperature \[°C\] (the Bolt's table): `x` = C-rate
    /// `P/E_max[Wh]`, negative when charging, `y` = cell temperature \[°C\]; bilinear, clamped.
    CRateTemperature(Table2D),
}

impl Default for ChargeEfficiency {
    fn default() -> Self {
        ChargeEfficiency::Constant(1.0)
    }
}

impl ChargeEfficiency {
    /// η [-] at C-rate `c_rate` \[1/h\] and temperature `temp_c` \[°C\].
    pub fn eval(&self, c_rate: f64, temp_c: f64) -> f64 {
        match self {
            ChargeEfficiency::Constant(e) => *e,
            ChargeEfficiency::CRateTemperature(t) => t.eval(c_rate, temp_c),
        }
    }
}

/// Thevenin 1-RC branch (in series with `R₀`): `dV₁/dt = −V₁/(R₁C₁) + I/C₁`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RcBranch {
    /// Polarisation resistance `R₁` \[Ω\], > 0.
    pub r1_ohm: f64,
    /// Polarisation capacitance `C₁` \[F\], > 0.
    pub c1_f: f64,
}

impl RcBranch {
    /// Time constant `τ = R₁·C₁` \[s\].
    pub fn tau_s(&self) -> f64 {
        self.r1_ohm * self.c1_f
    }
}

/// Lumped thermal model: `C_th·dT/dt = I²R₀ + V₁²/R₁ − (T − T_amb)/R_th`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThermalParams {
    /// Heat capacity `C_th` \[J/K\], > 0.
    pub heat_capacity_j_per_k: f64,
    /// Thermal resistance to ambient `R_th` \[K/W\], > 0.
    pub thermal_resistance_k_per_w: f64,
    /// Ambient temperature `T_amb` \[°C\].
    pub ambient_c: f64,
    /// Initial cell temperature \[°C\] (default: `ambient_c`).
    #[serde(default)]
    pub initial_c: Option<f64>,
}

fn default_soc_max() -> f64 {
    1.0
}

/// Battery parameters. Deserialise (`deny_unknown_fields`), then call
/// [`BatteryModel::validate`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BatteryModel {
    /// Capacity, as energy \[Wh\] or charge \[Ah\] with a nominal voltage.
    pub capacity: Capacity,
    /// Open-circuit voltage OCV(SOC) \[V\]; optional for the energy bucket (`r0_ohm: 0`, no
    /// `rc`, capacity in Wh), which works in power alone: without it the battery reports no
    /// voltage and no current. RON: `ocv: Constant(350.0)`, or no `ocv` field.
    #[serde(
        default,
        deserialize_with = "present_ocv",
        serialize_with = "write_ocv",
        skip_serializing_if = "Option::is_none"
    )]
    pub ocv: Option<Ocv>,
    /// Series (ohmic) resistance `R₀` \[Ω\], ≥ 0 (0 = no resistance limit, e.g. the bucket).
    #[serde(default)]
    pub r0_ohm: f64,
    /// Optional Thevenin 1-RC branch (default none: `V₁ ≡ 0`).
    #[serde(default)]
    pub rc: Option<RcBranch>,
    /// Optional lumped thermal model (default none: `T ≡` [`DEFAULT_TEMPERATURE_C`]).
    #[serde(default)]
    pub thermal: Option<ThermalParams>,
    /// One-way efficiency η (default `Constant(1.0)`).
    #[serde(default)]
    pub efficiency: ChargeEfficiency,
    /// Lowest usable SOC [-] (default 0), in [0, `soc_max`).
    #[serde(default)]
    pub soc_min: f64,
    /// Highest usable SOC [-] (default 1), in (`soc_min`, 1].
    #[serde(default = "default_soc_max")]
    pub soc_max: f64,
    /// Terminal discharge power limit \[W\], > 0 (default none: unlimited).
    #[serde(default)]
    pub max_discharge_power_w: Option<f64>,
    /// Terminal charge power limit (a magnitude) \[W\], > 0 (default none: unlimited).
    #[serde(default)]
    pub max_charge_power_w: Option<f64>,
}

/// `ocv: Constant(350.0)` reads as `Some(…)`; an absent field is `None` (serde's default).
fn present_ocv<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Ocv>, D::Error> {
    Ocv::deserialize(d).map(Some)
}

/// The inverse of [`present_ocv`] (a `None` is skipped).
fn write_ocv<S: serde::Serializer>(ocv: &Option<Ocv>, s: S) -> Result<S::Ok, S::Error> {
    match ocv {
        Some(o) => o.serialize(s),
        None => s.serialize_none(),
    }
}

/// The OCV \[V\] a battery without one computes with: a unit voltage, which cancels out of
/// the bucket's power balance (`I = P/V`, `P_terminal = V·I`) and is never reported.
const UNIT_OCV_V: f64 = 1.0;

/// The battery state `x = [SOC, V₁, T]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatteryState {
    /// State of charge [-].
    pub soc: f64,
    /// RC-branch voltage `V₁` \[V\] (positive while discharging; 0 without an RC branch).
    pub v1_v: f64,
    /// Cell temperature `T` \[°C\].
    pub temp_c: f64,
}

impl BatteryState {
    /// As the array `[SOC [-], V₁ [V], T [°C]]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.soc, self.v1_v, self.temp_c]
    }

    /// From the array `[SOC [-], V₁ [V], T [°C]]`.
    pub fn from_array(a: [f64; 3]) -> Self {
        BatteryState {
            soc: a[0],
            v1_v: a[1],
            temp_c: a[2],
        }
    }
}

/// Result of solving for the terminal current of a terminal power request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CurrentSolve {
    /// The request is achievable: `V·I = P` exactly (to rounding).
    Exact {
        /// Terminal current \[A\] (positive discharging).
        current_a: f64,
    },
    /// The request exceeds what the cell can deliver (`P > V_oc²/(4R₀)`, or `V_oc ≤ 0`);
    /// the current is the one at the maximum deliverable power.
    Limited {
        /// Current at the maximum \[A\] (`V_oc/(2R₀)`).
        current_a: f64,
        /// The achievable terminal power \[W\] (`V_oc²/(4R₀)`).
        power_w: f64,
    },
}

impl CurrentSolve {
    /// The terminal current \[A\].
    pub fn current_a(&self) -> f64 {
        match *self {
            CurrentSolve::Exact { current_a } | CurrentSolve::Limited { current_a, .. } => {
                current_a
            }
        }
    }

    /// Whether the request was limited.
    pub fn is_limited(&self) -> bool {
        matches!(self, CurrentSolve::Limited { .. })
    }
}

/// Instantaneous power balance of the current-based model \[W\]:
/// `chemical_w − terminal_w = efficiency_loss_w + r0_loss_w + rc_loss_w + rc_storage_rate_w`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerBalance {
    /// Chemical power `−dE/dt = OCV·I·f` \[W\] (`f` as in the module doc).
    pub chemical_w: f64,
    /// Terminal power `V·I` \[W\].
    pub terminal_w: f64,
    /// Efficiency loss `OCV·I·(f − 1)` \[W\] (≥ 0).
    pub efficiency_loss_w: f64,
    /// Ohmic loss `I²R₀` \[W\].
    pub r0_loss_w: f64,
    /// RC-branch dissipation `V₁²/R₁` \[W\].
    pub rc_loss_w: f64,
    /// Rate of change of the energy in `C₁`, `d(½C₁V₁²)/dt = V₁·I − V₁²/R₁` \[W\].
    pub rc_storage_rate_w: f64,
}

/// Smallest accepted capacity \[Wh\]: below it a second of driving empties the pack many
/// times over and the SOC leaves any meaningful range.
pub const MIN_CAPACITY_WH: f64 = 0.1;
/// Largest accepted capacity \[Wh\] (100 MWh).
pub const MAX_CAPACITY_WH: f64 = 1e8;
/// Smallest accepted open-circuit voltage \[V\] (an OCV of 5e-324 V made the current
/// infinite).
pub const MIN_OCV_V: f64 = 1.0;
/// Largest accepted open-circuit voltage \[V\].
pub const MAX_OCV_V: f64 = 1e4;
/// Largest accepted `r0_ohm` and `rc.r1_ohm` \[Ω\].
pub const MAX_RESISTANCE_OHM: f64 = 100.0;
/// Smallest accepted RC time constant `r1_ohm · c1_f` \[s\] (`c1_f: 1e-300` made the RC
/// branch infinitely stiff: NaN states).
pub const MIN_RC_TAU_S: f64 = 1e-3;

impl BatteryModel {
    /// Checks every parameter, naming the field: capacity, OCV values and RC/thermal
    /// constants > 0; `R₀ ≥ 0`; efficiencies in (0, 1]; `0 ≤ soc_min < soc_max ≤ 1`; power
    /// limits > 0; all finite; an OCV table with `extrapolate: Error` covering
    /// `[soc_min, soc_max]` (`[0, 1]` with an `EnergyWh` capacity, see [`Capacity::EnergyWh`]).
    pub fn validate(&self) -> Result<(), BatteryModelError> {
        match self.capacity {
            Capacity::EnergyWh(e) => require(
                "capacity",
                e,
                (MIN_CAPACITY_WH..=MAX_CAPACITY_WH).contains(&e),
                "must be in [0.1, 1e8] Wh",
            )?,
            Capacity::ChargeAh {
                charge_ah,
                nominal_voltage_v,
            } => {
                require(
                    "capacity.charge_ah",
                    charge_ah,
                    (1e-3..=1e6).contains(&charge_ah),
                    "must be in [1e-3, 1e6] Ah",
                )?;
                require(
                    "capacity.nominal_voltage_v",
                    nominal_voltage_v,
                    (MIN_OCV_V..=MAX_OCV_V).contains(&nominal_voltage_v),
                    "must be in [1, 1e4] V",
                )?;
            }
        }
        let ocv_ok = |v: f64| (MIN_OCV_V..=MAX_OCV_V).contains(&v);
        match &self.ocv {
            Some(Ocv::Constant(v)) => require("ocv", *v, ocv_ok(*v), "must be in [1, 1e4] V")?,
            Some(Ocv::Table(t)) => {
                for &v in t.y() {
                    require("ocv.y", v, ocv_ok(v), "must be in [1, 1e4] V")?;
                }
            }
            None => {
                let bucket = self.r0_ohm == 0.0
                    && self.rc.is_none()
                    && matches!(self.capacity, Capacity::EnergyWh(_));
                if !bucket {
                    return Err(BatteryModelError::MissingOcv);
                }
            }
        }
        require(
            "r0_ohm",
            self.r0_ohm,
            (0.0..=MAX_RESISTANCE_OHM).contains(&self.r0_ohm),
            "must be in [0, 100] Ω",
        )?;
        if let Some(rc) = &self.rc {
            require(
                "rc.r1_ohm",
                rc.r1_ohm,
                (1e-6..=MAX_RESISTANCE_OHM).contains(&rc.r1_ohm),
                "must be in [1e-6, 100] Ω",
            )?;
            require(
                "rc.c1_f",
                rc.c1_f,
                (1e-3..=1e9).contains(&rc.c1_f),
                "must be in [1e-3, 1e9] F",
            )?;
            let tau = rc.r1_ohm * rc.c1_f;
            require(
                "rc",
                tau,
                tau >= MIN_RC_TAU_S,
                "r1_ohm·c1_f, the RC time constant [s], must be ≥ 1e-3 s",
            )?;
        }
        if let Some(th) = &self.thermal {
            positive("thermal.heat_capacity_j_per_k", th.heat_capacity_j_per_k)?;
            positive(
                "thermal.thermal_resistance_k_per_w",
                th.thermal_resistance_k_per_w,
            )?;
            require("thermal.ambient_c", th.ambient_c, true, "must be finite")?;
            if let Some(t0) = th.initial_c {
                require("thermal.initial_c", t0, true, "must be finite")?;
            }
        }
        match &self.efficiency {
            ChargeEfficiency::Constant(e) => {
                require("efficiency", *e, *e > 0.0 && *e <= 1.0, "must be in (0, 1]")?
            }
            ChargeEfficiency::CRateTemperature(t) => {
                t.check_efficiency()
                    .map_err(|error| BatteryModelError::Table {
                        field: "efficiency",
                        error,
                    })?
            }
        }
        require(
            "soc_min",
            self.soc_min,
            (0.0..1.0).contains(&self.soc_min),
            "must be in [0, 1)",
        )?;
        require(
            "soc_max",
            self.soc_max,
            self.soc_max > self.soc_min && self.soc_max <= 1.0,
            format!("must be in (soc_min, 1] = ({}, 1]", self.soc_min),
        )?;
        if let Some(Ocv::Table(t)) = &self.ocv {
            let (lo, hi, quantity) = self.ocv_domain();
            covered("ocv", quantity, t.uncovered(lo, hi))?;
        }
        if let Some(p) = self.max_discharge_power_w {
            positive("max_discharge_power_w", p)?;
        }
        if let Some(p) = self.max_charge_power_w {
            positive("max_charge_power_w", p)?;
        }
        Ok(())
    }

    /// The SOC range `[lo, hi]` [-] the battery reads its OCV table over, and its name for
    /// errors: `[soc_min, soc_max]`, where the state stays; with an `EnergyWh` capacity
    /// `[0, 1]`, because the charge capacity divides by the mean OCV over all of it
    /// ([`Capacity::EnergyWh`]).
    fn ocv_domain(&self) -> (f64, f64, &'static str) {
        match self.capacity {
            Capacity::EnergyWh(_) => (
                0.0,
                1.0,
                "SOC [-] (all of it: an EnergyWh capacity divides by the mean OCV over [0, 1])",
            ),
            Capacity::ChargeAh { .. } => (self.soc_min, self.soc_max, "SOC [soc_min, soc_max] [-]"),
        }
    }

    /// OCV \[V\] at `soc` [-] as the battery reads it: [`Ocv::eval`], except that a table with
    /// `extrapolate: Error` is read within `[soc_min, soc_max]` (the domain it was checked to
    /// cover), so that an integrator stage a hair past a SOC bound, before the bound's state
    /// event is located, reads the value at the bound.
    /// Without an OCV (the bucket in power alone) a unit voltage, which cancels out of its
    /// power balance and is never reported.
    pub fn ocv_v(&self, soc: f64) -> f64 {
        match &self.ocv {
            Some(Ocv::Constant(v)) => *v,
            Some(Ocv::Table(t)) => t.eval_within(soc, self.soc_min, self.soc_max),
            None => UNIT_OCV_V,
        }
    }

    /// Energy capacity `E_max` \[Wh\].
    pub fn energy_capacity_wh(&self) -> f64 {
        match self.capacity {
            Capacity::EnergyWh(e) => e,
            Capacity::ChargeAh {
                charge_ah,
                nominal_voltage_v,
            } => charge_ah * nominal_voltage_v,
        }
    }

    /// Energy capacity `E_max` \[J\].
    pub fn energy_capacity_j(&self) -> f64 {
        self.energy_capacity_wh() * SECONDS_PER_HOUR
    }

    /// Charge capacity `Q` \[Ah\] (see [`Capacity`] for the energy form).
    pub fn charge_capacity_ah(&self) -> f64 {
        match self.capacity {
            Capacity::EnergyWh(e) => e / self.ocv.as_ref().map_or(UNIT_OCV_V, Ocv::mean_v),
            Capacity::ChargeAh { charge_ah, .. } => charge_ah,
        }
    }

    /// The state at `soc` [-] with a relaxed RC branch (`V₁ = 0`) and the initial
    /// temperature (thermal `initial_c`, else `ambient_c`, else [`DEFAULT_TEMPERATURE_C`]).
    pub fn initial_state(&self, soc: f64) -> BatteryState {
        let temp_c = self.thermal.as_ref().map_or(DEFAULT_TEMPERATURE_C, |t| {
            t.initial_c.unwrap_or(t.ambient_c)
        });
        BatteryState {
            soc,
            v1_v: 0.0,
            temp_c,
        }
    }

    /// One-way efficiency η [-] for terminal power `p_term_w` \[W\] at `temp_c` \[°C\]
    /// (C-rate = `p_term_w / E_max[Wh]`).
    pub fn efficiency(&self, p_term_w: f64, temp_c: f64) -> f64 {
        self.efficiency
            .eval(p_term_w / self.energy_capacity_wh(), temp_c)
    }

    /// The one-way factor `f` [-] for a flow of sign `flow` (power or current, positive
    /// discharging): `1/η` discharging, `η` charging, 1 at zero.
    fn one_way_factor(eta: f64, flow: f64) -> f64 {
        if flow > 0.0 {
            1.0 / eta
        } else if flow < 0.0 {
            eta
        } else {
            1.0
        }
    }

    // ----- energy bucket (paper eqs. 4–5) -----

    /// Chemical power of the energy bucket \[W\] for terminal power `p_term_w` \[W\] at `temp_c`
    /// \[°C\]: `P_chem = P/η` discharging, `P·η` charging (FASTSim one-way convention).
    pub fn bucket_chemical_power_w(&self, p_term_w: f64, temp_c: f64) -> f64 {
        p_term_w * Self::one_way_factor(self.efficiency(p_term_w, temp_c), p_term_w)
    }

    /// Energy-bucket derivative `dE/dt = −P_chem` \[W\] (paper eq. 5, with `P_bat = P_chem`).
    pub fn bucket_energy_rate_w(&self, p_term_w: f64, temp_c: f64) -> f64 {
        -self.bucket_chemical_power_w(p_term_w, temp_c)
    }

    /// Paper eq. 4: `SOC = E/E_max` [-] for stored energy `energy_j` \[J\].
    pub fn soc_from_energy(&self, energy_j: f64) -> f64 {
        energy_j / self.energy_capacity_j()
    }

    /// Stored energy `E = SOC·E_max` \[J\] at `soc` [-].
    pub fn energy_from_soc(&self, soc: f64) -> f64 {
        soc * self.energy_capacity_j()
    }

    /// Whether this is the energy bucket (paper eqs. 4–5): `R₀ = 0` and no RC branch. The
    /// Battery block integrates `dSOC/dt = −P_chem/E_max` then, else the current-based model.
    pub fn is_bucket(&self) -> bool {
        self.r0_ohm == 0.0 && self.rc.is_none()
    }

    /// `(dSOC/dt [1/s], chemical power [W])` for a terminal power `p_term_w` \[W\] (positive
    /// discharging) held at state `x`, as the Battery block integrates them: the bucket's
    /// `−P_chem/E_max` with `P_chem = P/η` or `P·η`, else the current of the quadratic and
    /// `dSOC/dt = −I·f/(3600·Q)` with `q_ah` the charge capacity ([`Self::charge_capacity_ah`],
    /// computed once by the caller). `None` beyond the resistance limit `V_oc²/(4R₀)`.
    pub fn held_power_rates(
        &self,
        x: &BatteryState,
        p_term_w: f64,
        q_ah: f64,
    ) -> Option<(f64, f64)> {
        if self.is_bucket() {
            let chem = self.bucket_chemical_power_w(p_term_w, x.temp_c);
            return Some((-chem / self.energy_capacity_j(), chem));
        }
        match self.terminal_current(x, p_term_w) {
            CurrentSolve::Exact { current_a } => {
                let (pb, rates) = self.balance_and_rates(x, current_a, q_ah);
                Some((rates.soc, pb.chemical_w))
            }
            CurrentSolve::Limited { .. } => None,
        }
    }

    /// Chemical power \[W\] for a terminal power `p_term_w` \[W\] held at state `x`: the
    /// chemical part of [`Self::held_power_rates`], without the charge capacity. `None`
    /// beyond the resistance limit.
    pub fn held_chemical_power_w(&self, x: &BatteryState, p_term_w: f64) -> Option<f64> {
        if self.is_bucket() {
            return Some(self.bucket_chemical_power_w(p_term_w, x.temp_c));
        }
        match self.terminal_current(x, p_term_w) {
            CurrentSolve::Exact { current_a } => Some(self.power_balance(x, current_a).chemical_w),
            CurrentSolve::Limited { .. } => None,
        }
    }

    // ----- internal-resistance model -----

    /// Effective open-circuit voltage `V_oc = OCV(SOC) − V₁` \[V\].
    pub fn effective_ocv_v(&self, x: &BatteryState) -> f64 {
        self.ocv_v(x.soc) - x.v1_v
    }

    /// The largest terminal power the resistance allows, `V_oc²/(4R₀)` \[W\] (∞ for `R₀ = 0`,
    /// 0 for `V_oc ≤ 0`).
    pub fn resistance_power_limit_w(&self, x: &BatteryState) -> f64 {
        let v_oc = self.effective_ocv_v(x);
        if v_oc <= 0.0 {
            0.0
        } else if self.r0_ohm == 0.0 {
            f64::INFINITY
        } else {
            v_oc * v_oc / (4.0 * self.r0_ohm)
        }
    }

    /// Terminal current \[A\] for terminal power `p_term_w` \[W\] (positive discharging):
    /// the smaller root of `R₀I² − V_oc·I + P = 0`, `I = (V_oc − √(V_oc² − 4R₀P))/(2R₀)`,
    /// evaluated as `2P/(V_oc + √(V_oc² − 4R₀P))` (no cancellation at small `P`; exact for
    /// `R₀ = 0`). Beyond `V_oc²/(4R₀)` the root is complex and [`CurrentSolve::Limited`] is
    /// returned with the maximum power and its current `V_oc/(2R₀)`; charging always has a real
    /// root. Never NaN for finite inputs.
    pub fn terminal_current(&self, x: &BatteryState, p_term_w: f64) -> CurrentSolve {
        let v_oc = self.effective_ocv_v(x);
        let r = self.r0_ohm;
        if p_term_w == 0.0 {
            return CurrentSolve::Exact { current_a: 0.0 };
        }
        if r == 0.0 {
            return if v_oc > 0.0 {
                CurrentSolve::Exact {
                    current_a: p_term_w / v_oc,
                }
            } else {
                CurrentSolve::Limited {
                    current_a: 0.0,
                    power_w: 0.0,
                }
            };
        }
        if p_term_w > 0.0 && v_oc <= 0.0 {
            return CurrentSolve::Limited {
                current_a: 0.0,
                power_w: 0.0,
            };
        }
        let disc = v_oc * v_oc - 4.0 * r * p_term_w;
        if disc < 0.0 {
            return CurrentSolve::Limited {
                current_a: v_oc / (2.0 * r),
                power_w: v_oc * v_oc / (4.0 * r),
            };
        }
        // Charging: √disc > |V_oc| so the denominator is > 0 whatever the sign of V_oc.
        CurrentSolve::Exact {
            current_a: 2.0 * p_term_w / (v_oc + disc.sqrt()),
        }
    }

    /// Terminal voltage `V = V_oc − I·R₀ = OCV(SOC) − V₁ − I·R₀` \[V\] at current `current_a` \[A\].
    pub fn terminal_voltage(&self, x: &BatteryState, current_a: f64) -> f64 {
        self.effective_ocv_v(x) - current_a * self.r0_ohm
    }

    /// Time derivative of `x = [SOC, V₁, T]` at current `current_a` \[A\] (positive
    /// discharging), in \[1/s, V/s, K/s\]:
    /// * `dSOC/dt = −I·f/(3600·Q_Ah)`, `f = 1/η` for `I > 0`, `f = η` for `I < 0`, with η at
    ///   the C-rate of the terminal power `V·I` and the state's temperature;
    /// * `dV₁/dt = −V₁/(R₁C₁) + I/C₁` (0 without an RC branch);
    /// * `C_th·dT/dt = I²R₀ + V₁²/R₁ − (T − T_amb)/R_th` (0 without a thermal model).
    pub fn derivative(&self, x: &BatteryState, current_a: f64) -> BatteryState {
        self.balance_and_rates(x, current_a, self.charge_capacity_ah())
            .1
    }

    /// [`power_balance`](Self::power_balance) and [`derivative`](Self::derivative) at once,
    /// with the charge capacity `q_ah` \[Ah\] given (for an energy capacity it integrates the
    /// OCV table: compute it once, not per derivative evaluation). One OCV and one efficiency
    /// lookup for both; the same values, bit for bit.
    pub fn balance_and_rates(
        &self,
        x: &BatteryState,
        current_a: f64,
        q_ah: f64,
    ) -> (PowerBalance, BatteryState) {
        let (pb, f) = self.balance_and_factor(x, current_a);
        let soc = -current_a * f / (SECONDS_PER_HOUR * q_ah);
        let (v1_v, temp_c) = self.rc_and_thermal_rates(x, current_a);
        (pb, BatteryState { soc, v1_v, temp_c })
    }

    /// `(dV₁/dt [V/s], dT/dt [K/s])` of [`derivative`](Self::derivative): the RC and thermal
    /// parts, which need no efficiency lookup (0 without an RC branch / thermal model).
    pub fn rc_and_thermal_rates(&self, x: &BatteryState, current_a: f64) -> (f64, f64) {
        let v1_v = self
            .rc
            .as_ref()
            .map_or(0.0, |rc| -x.v1_v / rc.tau_s() + current_a / rc.c1_f);
        let temp_c = self.thermal.as_ref().map_or(0.0, |th| {
            let heat = self.r0_loss_w(current_a) + self.rc_loss_w(x.v1_v);
            (heat - (x.temp_c - th.ambient_c) / th.thermal_resistance_k_per_w)
                / th.heat_capacity_j_per_k
        });
        (v1_v, temp_c)
    }

    // ----- power limits -----

    /// Available terminal discharge power \[W\], ≥ 0: the minimum of the discharge limit, the
    /// resistance limit `V_oc²/(4R₀)` and, with `horizon_s = Some(dt)`, the SOC headroom
    /// `(SOC − soc_min)·E_max·η/dt` (FASTSim's per-step limit). 0 at or below `soc_min`.
    pub fn available_discharge_power_w(&self, x: &BatteryState, horizon_s: Option<f64>) -> f64 {
        if x.soc <= self.soc_min {
            return 0.0;
        }
        let mut p = self
            .max_discharge_power_w
            .unwrap_or(f64::INFINITY)
            .min(self.resistance_power_limit_w(x));
        if let Some(dt) = horizon_s {
            // η at the candidate power (one pass; exact for a constant η).
            let eta = self.efficiency(if p.is_finite() { p } else { 0.0 }, x.temp_c);
            p = p.min((x.soc - self.soc_min) * self.energy_capacity_j() * eta / dt);
        }
        p.max(0.0)
    }

    /// Available terminal charge power \[W\] as a magnitude ≥ 0: the minimum of the charge
    /// limit and, with `horizon_s = Some(dt)`, the SOC headroom `(soc_max − SOC)·E_max/(η·dt)`.
    /// 0 at or above `soc_max`. (Charging has no resistance limit: the root is always real.)
    pub fn available_charge_power_w(&self, x: &BatteryState, horizon_s: Option<f64>) -> f64 {
        if x.soc >= self.soc_max {
            return 0.0;
        }
        let mut p = self.max_charge_power_w.unwrap_or(f64::INFINITY);
        if let Some(dt) = horizon_s {
            let eta = self.efficiency(if p.is_finite() { -p } else { 0.0 }, x.temp_c);
            p = p.min((self.soc_max - x.soc) * self.energy_capacity_j() / (eta * dt));
        }
        p.max(0.0)
    }

    // ----- loss accounting -----

    /// Ohmic loss `I²R₀` \[W\] at current `current_a` \[A\].
    pub fn r0_loss_w(&self, current_a: f64) -> f64 {
        current_a * current_a * self.r0_ohm
    }

    /// RC-branch dissipation `V₁²/R₁` \[W\] at RC voltage `v1_v` \[V\] (0 without a branch).
    pub fn rc_loss_w(&self, v1_v: f64) -> f64 {
        self.rc.as_ref().map_or(0.0, |rc| v1_v * v1_v / rc.r1_ohm)
    }

    /// The instantaneous power balance at state `x` and current `current_a` \[A\]; its terms
    /// sum exactly (to rounding), so an energy ledger can integrate them.
    pub fn power_balance(&self, x: &BatteryState, current_a: f64) -> PowerBalance {
        self.balance_and_factor(x, current_a).0
    }

    /// The power balance and the one-way factor `f` it used.
    fn balance_and_factor(&self, x: &BatteryState, current_a: f64) -> (PowerBalance, f64) {
        let ocv = self.ocv_v(x.soc);
        // = terminal_voltage(x, I)·I, with the OCV looked up once.
        let terminal_w = (ocv - x.v1_v - current_a * self.r0_ohm) * current_a;
        let f = Self::one_way_factor(self.efficiency(terminal_w, x.temp_c), current_a);
        let rc_loss_w = self.rc_loss_w(x.v1_v);
        let rc_storage_rate_w = if self.rc.is_some() {
            x.v1_v * current_a - rc_loss_w
        } else {
            0.0
        };
        let pb = PowerBalance {
            chemical_w: ocv * current_a * f,
            terminal_w,
            efficiency_loss_w: ocv * current_a * (f - 1.0),
            r0_loss_w: self.r0_loss_w(current_a),
            rc_loss_w,
            rc_storage_rate_w,
        };
        (pb, f)
    }
}

#[cfg(test)]
#[path = "battery_tests.rs"]
mod tests;
