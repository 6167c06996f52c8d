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
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    use crate::table::{Extrapolate, Interpolation};

    /// The quadratic solve is a few flops: `V·I` must reproduce `P` to rounding.
    const SOLVE_TOL: f64 = 1e-12;
    /// Closed-form checks of single expressions.
    const EXACT: f64 = 1e-12;
    /// RK4 with 1 s steps against closed forms with time constants ≥ 100 s.
    const RK4_TOL: f64 = 1e-8;

    fn cell() -> BatteryModel {
        BatteryModel {
            capacity: Capacity::ChargeAh {
                charge_ah: 50.0,
                nominal_voltage_v: 360.0,
            },
            ocv: Some(Ocv::Table(
                Table1D::new(vec![0.0, 1.0], vec![320.0, 400.0]).unwrap(),
            )),
            r0_ohm: 0.1,
            rc: None,
            thermal: None,
            efficiency: ChargeEfficiency::Constant(1.0),
            soc_min: 0.1,
            soc_max: 0.95,
            max_discharge_power_w: Some(150_000.0),
            max_charge_power_w: Some(50_000.0),
        }
    }

    fn rk4(b: &BatteryModel, x0: BatteryState, i: f64, dt: f64, n: usize) -> BatteryState {
        let add = |x: BatteryState, k: BatteryState, h: f64| {
            let (a, d) = (x.to_array(), k.to_array());
            BatteryState::from_array([a[0] + h * d[0], a[1] + h * d[1], a[2] + h * d[2]])
        };
        let mut x = x0;
        for _ in 0..n {
            let k1 = b.derivative(&x, i);
            let k2 = b.derivative(&add(x, k1, dt / 2.0), i);
            let k3 = b.derivative(&add(x, k2, dt / 2.0), i);
            let k4 = b.derivative(&add(x, k3, dt), i);
            let k = BatteryState::from_array(std::array::from_fn(|j| {
                (k1.to_array()[j]
                    + 2.0 * k2.to_array()[j]
                    + 2.0 * k3.to_array()[j]
                    + k4.to_array()[j])
                    / 6.0
            }));
            x = add(x, k, dt);
        }
        x
    }

    #[test]
    fn current_solve_satisfies_v_times_i() {
        let mut b = cell();
        b.rc = Some(RcBranch {
            r1_ohm: 0.05,
            c1_f: 2000.0,
        });
        let mut x = b.initial_state(0.6);
        x.v1_v = 3.0;
        for p in [-200e3, -50e3, -1.0, 1e-6, 1.0, 10e3, 100e3, 300e3] {
            let sol = b.terminal_current(&x, p);
            assert!(!sol.is_limited(), "{p}");
            let i = sol.current_a();
            assert_relative_eq!(b.terminal_voltage(&x, i) * i, p, max_relative = SOLVE_TOL);
            assert_eq!(i.signum(), p.signum());
        }
        assert_eq!(b.terminal_current(&x, 0.0).current_a(), 0.0);
        // R₀ = 0: I = P/V_oc.
        b.r0_ohm = 0.0;
        let i = b.terminal_current(&x, 10e3).current_a();
        assert_relative_eq!(i, 10e3 / b.effective_ocv_v(&x), max_relative = EXACT);
    }

    #[test]
    fn resistance_power_limit() {
        let b = cell();
        let x = b.initial_state(0.5); // OCV = 360 V
        let p_max = 360.0 * 360.0 / (4.0 * 0.1);
        assert_relative_eq!(b.resistance_power_limit_w(&x), p_max, max_relative = EXACT);
        match b.terminal_current(&x, 2.0 * p_max) {
            CurrentSolve::Limited { current_a, power_w } => {
                assert_relative_eq!(power_w, p_max, max_relative = EXACT);
                assert_relative_eq!(current_a, 1800.0, max_relative = EXACT);
                assert_relative_eq!(
                    b.terminal_voltage(&x, current_a) * current_a,
                    p_max,
                    max_relative = EXACT
                );
            }
            other => panic!("expected Limited, got {other:?}"),
        }
        // Just inside the limit the root is real and V·I = P.
        let sol = b.terminal_current(&x, p_max * (1.0 - 1e-9));
        assert!(!sol.is_limited());
        assert!(sol.current_a().is_finite());
        // Huge charge requests are always solvable.
        let i = b.terminal_current(&x, -1e9).current_a();
        assert_relative_eq!(
            b.terminal_voltage(&x, i) * i,
            -1e9,
            max_relative = SOLVE_TOL
        );
        // Available power: the 150 kW limit binds, then the SOC bound.
        assert_eq!(b.available_discharge_power_w(&x, None), 150e3);
        let mut b2 = b.clone();
        b2.max_discharge_power_w = None;
        assert_relative_eq!(
            b2.available_discharge_power_w(&x, None),
            p_max,
            max_relative = EXACT
        );
        assert_eq!(b.available_charge_power_w(&x, None), 50e3);
        let low = b.initial_state(0.1);
        assert_eq!(b.available_discharge_power_w(&low, None), 0.0);
        let high = b.initial_state(0.95);
        assert_eq!(b.available_charge_power_w(&high, None), 0.0);
        // SOC headroom over 1 s: (0.95 − 0.94)·E_max/1 s.
        let near = b.initial_state(0.94);
        assert_relative_eq!(
            b.available_charge_power_w(&near, Some(1.0)),
            50e3_f64.min(0.01 * b.energy_capacity_j()),
            max_relative = 1e-9
        );
    }

    #[test]
    fn soc_linear_discharge_over_one_hour() {
        let mut b = cell();
        b.efficiency = ChargeEfficiency::Constant(0.95);
        let i = 25.0; // C/2
        let x0 = b.initial_state(0.9);
        let x = rk4(&b, x0, i, 1.0, 3600);
        // Discharging: dSOC/dt = −I/(η·3600·Q) ⇒ ΔSOC = −I·1 h/(η·Q).
        assert_relative_eq!(x.soc, 0.9 - i / (0.95 * 50.0), max_relative = RK4_TOL);
        // Charging: dSOC/dt = −I·η/(3600·Q).
        let x = rk4(&b, b.initial_state(0.2), -i, 1.0, 3600);
        assert_relative_eq!(x.soc, 0.2 + i * 0.95 / 50.0, max_relative = RK4_TOL);
    }

    #[test]
    fn rc_step_response() {
        let mut b = cell();
        let (r1, c1) = (0.02, 10_000.0); // τ = 200 s
        b.rc = Some(RcBranch {
            r1_ohm: r1,
            c1_f: c1,
        });
        let i = 100.0;
        for t in [50usize, 200, 1000] {
            let x = rk4(&b, b.initial_state(0.8), i, 1.0, t);
            let exact = i * r1 * (1.0 - (-(t as f64) / (r1 * c1)).exp());
            assert_relative_eq!(x.v1_v, exact, max_relative = RK4_TOL);
        }
    }

    #[test]
    fn thermal_steady_state() {
        let mut b = cell();
        b.thermal = Some(ThermalParams {
            heat_capacity_j_per_k: 1000.0,
            thermal_resistance_k_per_w: 0.05,
            ambient_c: 25.0,
            initial_c: None,
        });
        let i = 40.0;
        let x = b.initial_state(0.8);
        assert_eq!(x.temp_c, 25.0);
        let t_ss = 25.0 + i * i * 0.1 * 0.05;
        let mut xs = x;
        xs.temp_c = t_ss;
        assert!(b.derivative(&xs, i).temp_c.abs() < 1e-12);
        // τ_th = 50 s: after 1000 s it has settled to e^−20.
        let x = rk4(&b, x, i, 1.0, 1000);
        assert_relative_eq!(x.temp_c, t_ss, max_relative = RK4_TOL);
        // With the RC branch at steady state (V₁ = I·R₁) it adds I²R₁.
        b.rc = Some(RcBranch {
            r1_ohm: 0.02,
            c1_f: 100.0,
        });
        let xs = BatteryState {
            soc: 0.8,
            v1_v: i * 0.02,
            temp_c: 25.0 + i * i * (0.1 + 0.02) * 0.05,
        };
        let d = b.derivative(&xs, i);
        assert!(d.temp_c.abs() < 1e-12 && d.v1_v.abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn conservation_chemical_minus_terminal_is_losses() {
        let mut b = cell();
        b.efficiency = ChargeEfficiency::Constant(0.97);
        b.rc = Some(RcBranch {
            r1_ohm: 0.03,
            c1_f: 500.0,
        });
        for (v1, p) in [(2.0, 40e3), (-1.0, -30e3), (0.5, 1e3), (3.0, -1e3)] {
            let mut x = b.initial_state(0.55);
            x.v1_v = v1;
            let i = b.terminal_current(&x, p).current_a();
            let pb = b.power_balance(&x, i);
            assert_relative_eq!(pb.terminal_w, p, max_relative = SOLVE_TOL);
            let losses = pb.efficiency_loss_w + pb.r0_loss_w + pb.rc_loss_w + pb.rc_storage_rate_w;
            assert_relative_eq!(pb.chemical_w - pb.terminal_w, losses, max_relative = 1e-10);
            assert!(pb.efficiency_loss_w >= 0.0 && pb.r0_loss_w >= 0.0);
            // Chemical power is consistent with the SOC derivative: −OCV·Q·3600·dSOC/dt.
            let d = b.derivative(&x, i);
            assert_relative_eq!(
                pb.chemical_w,
                -b.ocv_v(x.soc) * b.charge_capacity_ah() * SECONDS_PER_HOUR * d.soc,
                max_relative = 1e-10
            );
            // RC storage term is ½C₁·d(V₁²)/dt.
            assert_relative_eq!(
                pb.rc_storage_rate_w,
                500.0 * x.v1_v * d.v1_v,
                max_relative = 1e-10
            );
        }
    }

    #[test]
    fn energy_bucket_one_way_efficiency() {
        let b = BatteryModel {
            capacity: Capacity::EnergyWh(750.0),
            ocv: Some(Ocv::Constant(200.0)),
            r0_ohm: 0.0,
            rc: None,
            thermal: None,
            efficiency: ChargeEfficiency::Constant(0.9848857801796105),
            soc_min: 0.25,
            soc_max: 0.95,
            max_discharge_power_w: None,
            max_charge_power_w: None,
        };
        b.validate().unwrap();
        let eta = 0.9848857801796105;
        assert_relative_eq!(
            b.bucket_energy_rate_w(10e3, 22.0),
            -10e3 / eta,
            max_relative = EXACT
        );
        assert_relative_eq!(
            b.bucket_energy_rate_w(-10e3, 22.0),
            10e3 * eta,
            max_relative = EXACT
        );
        assert_eq!(b.energy_capacity_j(), 2.7e6);
        assert_relative_eq!(
            b.soc_from_energy(b.energy_from_soc(0.6)),
            0.6,
            max_relative = EXACT
        );
        assert_relative_eq!(b.charge_capacity_ah(), 750.0 / 200.0, max_relative = EXACT);
    }

    /// The Bolt's C-rate × temperature table: at 22 °C and 1C discharge, P_chem = P/η(1, 22).
    #[test]
    fn bolt_table_efficiency() {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/vehicles/bev_2020_chevrolet_bolt.json"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        let f = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let em = &v["battery"]["eff_model"];
        let g = em["grid"].as_array().unwrap();
        let vals = em["values_[crate][temp]"]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        let table = Table2D::new(f(&g[0]), f(&g[1]), vals).unwrap();
        let b = BatteryModel {
            capacity: Capacity::EnergyWh(66_000.0),
            ocv: Some(Ocv::Constant(350.0)),
            r0_ohm: 0.0,
            rc: None,
            thermal: None,
            efficiency: ChargeEfficiency::CRateTemperature(table),
            soc_min: 0.0,
            soc_max: 1.0,
            max_discharge_power_w: Some(165e3),
            max_charge_power_w: Some(165e3),
        };
        b.validate().unwrap();
        let slice = &em["eff_vs_crate_at_22C"];
        let (crates, effs) = (f(&slice["crate"]), f(&slice["eff"]));
        let k = crates.iter().position(|&c| c == 1.0).unwrap();
        assert_relative_eq!(
            b.bucket_chemical_power_w(66e3, DEFAULT_TEMPERATURE_C),
            66e3 / effs[k],
            max_relative = 1e-12
        );
        let k = crates.iter().position(|&c| c == -1.0).unwrap();
        assert_relative_eq!(
            b.bucket_chemical_power_w(-66e3, DEFAULT_TEMPERATURE_C),
            -66e3 * effs[k],
            max_relative = 1e-12
        );
    }

    #[test]
    fn validation_names_fields_and_ron_form() {
        let b: BatteryModel = ron::from_str(
            "(capacity: EnergyWh(750.0), ocv: Table((x: [0.0, 1.0], y: [200.0, 240.0])),
              r0_ohm: 0.05, rc: Some((r1_ohm: 0.01, c1_f: 3000.0)),
              thermal: Some((heat_capacity_j_per_k: 2000.0, thermal_resistance_k_per_w: 0.1,
                             ambient_c: 20.0, initial_c: Some(30.0))),
              efficiency: Constant(0.98), soc_min: 0.25, soc_max: 0.95,
              max_discharge_power_w: Some(25000.0))",
        )
        .unwrap();
        b.validate().unwrap();
        assert_eq!(b.initial_state(0.5).temp_c, 30.0);
        assert_relative_eq!(
            b.ocv.as_ref().unwrap().mean_v(),
            220.0,
            max_relative = EXACT
        );
        assert!(ron::from_str::<BatteryModel>(
            "(capacity: EnergyWh(1.0), ocv: Constant(3.0), r_ohm: 0.1)"
        )
        .is_err());
        let bad = |edit: fn(&mut BatteryModel)| {
            let mut b = cell();
            edit(&mut b);
            b.validate().unwrap_err()
        };
        let field = |e: BatteryModelError| match e {
            BatteryModelError::Invalid(e) => e.field(),
            BatteryModelError::Table { field, .. } => field,
            BatteryModelError::MissingOcv => "ocv",
        };
        assert_eq!(field(bad(|b| b.r0_ohm = -1.0)), "r0_ohm");
        assert_eq!(field(bad(|b| b.soc_max = 0.05)), "soc_max");
        assert_eq!(field(bad(|b| b.soc_min = f64::NAN)), "soc_min");
        assert_eq!(
            field(bad(|b| b.efficiency = ChargeEfficiency::Constant(1.2))),
            "efficiency"
        );
        assert_eq!(field(bad(|b| b.ocv = Some(Ocv::Constant(0.0)))), "ocv");
        // Without an OCV only the bucket is accepted (`cell()` has a resistance).
        assert!(matches!(
            bad(|b| b.ocv = None),
            BatteryModelError::MissingOcv
        ));
        assert_eq!(
            field(bad(|b| b.max_charge_power_w = Some(0.0))),
            "max_charge_power_w"
        );
        assert_eq!(
            field(bad(|b| b.rc = Some(RcBranch {
                r1_ohm: 0.1,
                c1_f: -1.0
            }))),
            "rc.c1_f"
        );
        let e = bad(|b| {
            b.efficiency = ChargeEfficiency::CRateTemperature(
                Table2D::new(
                    vec![0.0, 1.0],
                    vec![0.0, 1.0],
                    vec![vec![0.9; 2], vec![1.1, 0.9]],
                )
                .unwrap(),
            )
        });
        assert!(e.to_string().starts_with("efficiency: values[1][0]"), "{e}");
    }

    fn ocv_table(x: Vec<f64>, y: Vec<f64>, s: Interpolation, e: Extrapolate) -> Ocv {
        Ocv::Table(
            Table1D::new(x, y)
                .unwrap()
                .with_strategy(s)
                .with_extrapolate(e),
        )
    }

    /// The mean OCV of a step table is the exact integral of its steps over SOC ∈ [0, 1].
    #[test]
    fn mean_ocv_of_step_tables_against_hand_values() {
        let two = |s| ocv_table(vec![0.0, 0.5], vec![300.0, 400.0], s, Extrapolate::Clamp);
        // [0, 0.5): 300 V, [0.5, 1]: 400 V.
        assert_eq!(two(Interpolation::LeftNearest).mean_v(), 350.0);
        // (−∞, 0]: 300 V, (0, 1]: 400 V.
        assert_eq!(two(Interpolation::RightNearest).mean_v(), 400.0);
        // [0, 0.25): 300 V, [0.25, 1]: 400 V (the switch at the midpoint).
        assert_eq!(two(Interpolation::Nearest).mean_v(), 375.0);
        // Linear: 0.5·350 + 0.5·400.
        assert_eq!(two(Interpolation::Linear).mean_v(), 375.0);
        // A grid reaching beyond [0, 1]: [0, 0.2): 1, [0.2, 0.7): 2, [0.7, 1]: 3.
        let wide = ocv_table(
            vec![-0.5, 0.2, 0.7, 1.5],
            vec![1.0, 2.0, 3.0, 4.0],
            Interpolation::LeftNearest,
            Extrapolate::Clamp,
        );
        assert_relative_eq!(wide.mean_v(), 0.2 + 1.0 + 0.9, max_relative = EXACT);
        // And the charge capacity of an energy capacity follows it.
        let b = BatteryModel {
            capacity: Capacity::EnergyWh(700.0),
            ocv: Some(two(Interpolation::LeftNearest)),
            ..cell()
        };
        assert_relative_eq!(b.charge_capacity_ah(), 2.0, max_relative = EXACT);
    }

    /// `extrapolate: Error` on the OCV is a load-time promise: the table covers
    /// `[soc_min, soc_max]` = [0.1, 0.95] here (`[0, 1]` with an energy capacity).
    #[test]
    fn an_error_ocv_table_must_cover_the_soc_range() {
        let with = |ocv: Ocv, capacity: Option<Capacity>| BatteryModel {
            ocv: Some(ocv),
            capacity: capacity.unwrap_or(cell().capacity),
            ..cell()
        };
        let err_table = |lo: f64, hi: f64| {
            ocv_table(
                vec![lo, hi],
                vec![320.0, 400.0],
                Interpolation::Linear,
                Extrapolate::Error,
            )
        };
        let e = with(err_table(0.2, 0.9), None).validate().unwrap_err();
        let msg = e.to_string();
        assert!(
            matches!(&e, BatteryModelError::Invalid(p) if p.field() == "ocv"),
            "{e:?}"
        );
        assert!(
            msg.contains("SOC [soc_min, soc_max]")
                && msg.contains(
                    "does not cover [0.1, 0.2) and (0.9, 0.95] of the domain [0.1, 0.95]"
                ),
            "{msg}"
        );
        with(err_table(0.1, 0.95), None).validate().unwrap();
        with(err_table(0.0, 1.0), None).validate().unwrap();
        // Clamped, any grid is accepted.
        with(
            ocv_table(
                vec![0.2, 0.9],
                vec![320.0, 400.0],
                Interpolation::Linear,
                Extrapolate::Clamp,
            ),
            None,
        )
        .validate()
        .unwrap();
        // An energy capacity integrates the OCV over all SOC: [0, 1] must be covered.
        let msg = with(err_table(0.1, 0.95), Some(Capacity::EnergyWh(20_000.0)))
            .validate()
            .unwrap_err()
            .to_string();
        assert!(msg.contains("[0, 0.1) and (0.95, 1]"), "{msg}");
        with(err_table(0.0, 1.0), Some(Capacity::EnergyWh(20_000.0)))
            .validate()
            .unwrap();
    }

    /// The battery reads an `Error` table within `[soc_min, soc_max]` (an integrator stage past
    /// a bound reads the bound); a clamped table as before, bit for bit.
    #[test]
    fn the_ocv_is_read_within_the_soc_range_under_error() {
        let b = BatteryModel {
            ocv: Some(ocv_table(
                vec![0.1, 0.95],
                vec![320.0, 400.0],
                Interpolation::Linear,
                Extrapolate::Error,
            )),
            ..cell()
        };
        b.validate().unwrap();
        assert_eq!(b.ocv_v(0.1), 320.0);
        assert_eq!(b.ocv_v(0.0999), 320.0);
        assert_eq!(b.ocv_v(0.951), 400.0);
        let x = BatteryState {
            soc: 0.0999,
            v1_v: 0.0,
            temp_c: DEFAULT_TEMPERATURE_C,
        };
        assert_eq!(b.effective_ocv_v(&x), 320.0);
        let c = cell();
        for soc in [-0.1, 0.05, 0.5, 0.97, 1.2] {
            let table = c.ocv.as_ref().unwrap();
            assert_eq!(c.ocv_v(soc).to_bits(), table.eval(soc).to_bits());
        }
    }
}
