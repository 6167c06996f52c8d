//! The FASTSim 3.1 vehicle file (YAML), as far as the importer reads it. Every struct denies
//! unknown fields, so a field this importer does not know is an error at its line, never
//! silently dropped. Run-time state (`state`, `history`, `save_interval`) and the parts FASTSim
//! derives itself (`eff_interp_at_max_input`) are read and ignored.

// Fields are declared to be accepted (every struct denies unknown fields) even where the
// importer does not use their values.
#![allow(dead_code)]

use serde::de::IgnoredAny;
use serde::Deserialize;

/// A whole vehicle file (`Vehicle.to_yaml()`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Vehicle {
    pub name: String,
    #[serde(default)]
    pub min_fastsim_version: Option<String>,
    #[serde(default)]
    pub doc: Option<String>,
    #[serde(default)]
    pub year: Option<Year>,
    #[serde(default)]
    pub make: Option<String>,
    #[serde(default)]
    pub model: Option<String>,
    #[serde(default)]
    pub trim: Option<String>,
    pub pt_type: PowertrainType,
    pub chassis: Chassis,
    #[serde(default)]
    pub cabin: Option<Cabin>,
    #[serde(default)]
    pub hvac: Option<Hvac>,
    /// Required, possibly `~`.
    #[serde(deserialize_with = "required")]
    pub mass_kilograms: Option<f64>,
    pub pwr_aux_base_watts: f64,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

/// `year: "2020"` (FASTSim writes a string) or `year: 2020`.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum Year {
    Number(u32),
    Text(String),
}

/// `pt_type:` — one key naming the powertrain.
#[derive(Debug, Deserialize)]
pub(super) enum PowertrainType {
    #[serde(rename = "BEV")]
    Bev(Box<Bev>),
    #[serde(rename = "HEV")]
    Hev(Box<Hev>),
    #[serde(rename = "Conv")]
    Conv(Box<Conv>),
    /// Named so that the error says what it is rather than "unknown variant".
    #[serde(rename = "PHEV")]
    Phev(IgnoredAny),
    #[serde(rename = "FuelCell", alias = "FCEV", alias = "FuelCellVehicle")]
    FuelCell(IgnoredAny),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Bev {
    pub res: Res,
    pub em: Em,
    pub transmission: Transmission,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Hev {
    pub res: Res,
    pub fs: Fs,
    pub fc: Fc,
    pub em: Em,
    pub transmission: Transmission,
    pub pt_cntrl: HevControl,
    #[serde(default)]
    pub aux_cntrl: Option<AuxControl>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default)]
    pub sim_params: Option<HevSimParams>,
    #[serde(default)]
    pub soc_bal_iter_history: IgnoredAny,
    #[serde(default)]
    pub soc_bal_iters: IgnoredAny,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Conv {
    pub fs: Fs,
    pub fc: Fc,
    pub transmission: Transmission,
    #[serde(default)]
    pub pt_cntrl: Option<ConvControl>,
    #[serde(default)]
    pub dfco_cntrl: Option<Dfco>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default = "one")]
    pub alt_eff: f64,
}

fn one() -> f64 {
    1.0
}

/// A field that must be present, though it may be `~`.
fn required<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    Option::<f64>::deserialize(d)
}

/// Rechargeable energy storage (the battery).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Res {
    #[serde(default)]
    pub thrml: Option<ResThermal>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default)]
    pub specific_energy_joules_per_kilogram: Option<f64>,
    pub pwr_out_max_watts: f64,
    pub energy_capacity_joules: f64,
    pub eff_interp: ResEff,
    pub min_soc: f64,
    pub max_soc: f64,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

#[derive(Debug, Deserialize)]
pub(super) enum ResThermal {
    None,
    #[serde(rename = "RESLumpedThermal")]
    Lumped(serde_norway::Value),
}

#[derive(Debug, Deserialize)]
pub(super) enum ResEff {
    Constant(f64),
    #[serde(rename = "CRateTemperature")]
    CRateTemperature(Interp2),
    #[serde(rename = "CRate")]
    CRate(IgnoredAny),
}

/// Electric machine.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Em {
    pub eff_interp_achieved: Interp1,
    /// Derived by FASTSim from `eff_interp_achieved`.
    #[serde(default)]
    pub eff_interp_at_max_input: IgnoredAny,
    pub pwr_out_max_watts: f64,
    #[serde(default)]
    pub specific_pwr_watts_per_kilogram: Option<f64>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

/// Fuel converter (the engine).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Fc {
    #[serde(default)]
    pub thrml: Option<FcThermal>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default)]
    pub specific_pwr_watts_per_kilogram: Option<f64>,
    pub pwr_out_max_watts: f64,
    pub pwr_out_max_init_watts: f64,
    pub pwr_ramp_lag_seconds: f64,
    pub eff_interp_from_pwr_out: Interp1,
    #[serde(default)]
    pub pwr_idle_fuel_watts: f64,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

#[derive(Debug, Deserialize)]
pub(super) enum FcThermal {
    None,
    #[serde(rename = "FuelConverterThermal")]
    Lumped(IgnoredAny),
}

/// Fuel storage.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Fs {
    pub pwr_out_max_watts: f64,
    #[serde(default)]
    pub pwr_ramp_lag_seconds: f64,
    #[serde(default)]
    pub fuel_type: Option<String>,
    pub energy_capacity_joules: f64,
    #[serde(default)]
    pub specific_energy_joules_per_kilogram: Option<f64>,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Transmission {
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    pub eff_interp: f64,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

#[derive(Debug, Deserialize)]
pub(super) enum HevControl {
    #[serde(rename = "RGWDB")]
    Rgwdb(Box<Rgwdb>),
    /// FASTSim's placeholder for a controller to come.
    Placeholder,
}

/// `RESGreedyWithDynamicBuffers`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Rgwdb {
    pub speed_soc_disch_buffer_meters_per_second: Option<f64>,
    pub speed_soc_disch_buffer_coeff: Option<f64>,
    pub speed_soc_fc_on_buffer_meters_per_second: Option<f64>,
    pub speed_soc_fc_on_buffer_coeff: Option<f64>,
    pub speed_soc_regen_buffer_meters_per_second: Option<f64>,
    pub speed_soc_regen_buffer_coeff: Option<f64>,
    pub fc_min_time_on_seconds: Option<f64>,
    pub speed_fc_forced_on_meters_per_second: Option<f64>,
    pub frac_pwr_demand_fc_forced_on: Option<f64>,
    pub frac_of_most_eff_pwr_to_run_fc: Option<f64>,
    #[serde(default)]
    pub temp_fc_forced_on_kelvin: Option<f64>,
    #[serde(default)]
    pub temp_fc_allowed_off_kelvin: Option<f64>,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

#[derive(Debug, Deserialize)]
pub(super) enum AuxControl {
    AuxOnResPriority,
    AuxOnFcPriority,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HevSimParams {
    #[serde(default)]
    pub res_per_fuel_lim: Option<f64>,
    #[serde(default)]
    pub soc_balance_iter_err: Option<u32>,
    #[serde(default)]
    pub balance_soc: Option<bool>,
    #[serde(default)]
    pub save_soc_bal_iters: Option<bool>,
}

#[derive(Debug, Deserialize)]
pub(super) enum ConvControl {
    Normal,
    StartStop(Box<ConvStartStop>),
}

/// `ConvStartStopControl`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ConvStartStop {
    #[serde(default)]
    pub fc_min_time_on_seconds: Option<f64>,
    #[serde(default)]
    pub temp_fc_forced_on_kelvin: Option<f64>,
    #[serde(default)]
    pub temp_fc_allowed_off_kelvin: Option<f64>,
    #[serde(default)]
    pub time_delay_after_stop_until_fc_can_turn_off_seconds: Option<f64>,
    #[serde(default)]
    pub stopped_speed_threshold_meters_per_second: Option<f64>,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

/// Deceleration fuel cut-off.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Dfco {
    pub dfco_enabled: bool,
    #[serde(default)]
    pub minimum_dfco_speed_meters_per_second: f64,
    #[serde(default)]
    pub minimum_dfco_deceleration_meters_per_second_squared: f64,
    #[serde(default)]
    pub stopped_speed_threshold_meters_per_second: f64,
    #[serde(default)]
    pub save_interval: IgnoredAny,
    #[serde(default)]
    pub state: IgnoredAny,
    #[serde(default)]
    pub history: IgnoredAny,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Chassis {
    pub drag_coef: f64,
    pub frontal_area_square_meters: f64,
    pub wheel_rr_coef: f64,
    pub wheel_inertia_kilogram_square_meters: f64,
    pub num_wheels: u32,
    #[serde(default)]
    pub wheel_radius_meters: Option<f64>,
    #[serde(default)]
    pub tire_code: Option<String>,
    pub cg_height_meters: f64,
    pub wheel_fric_coef: f64,
    pub drive_type: DriveType,
    pub drive_axle_weight_frac: f64,
    pub wheel_base_meters: f64,
    #[serde(default)]
    pub mass_kilograms: Option<f64>,
    #[serde(default)]
    pub glider_mass_kilograms: Option<f64>,
    #[serde(default)]
    pub cargo_mass_kilograms: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub(super) enum DriveType {
    #[serde(rename = "FWD")]
    Fwd,
    #[serde(rename = "RWD")]
    Rwd,
    #[serde(rename = "AWD")]
    Awd,
    #[serde(rename = "FourWD", alias = "4WD")]
    FourWd,
}

#[derive(Debug, Deserialize)]
pub(super) enum Cabin {
    None,
    LumpedCabin(serde_norway::Value),
}

#[derive(Debug, Deserialize)]
pub(super) enum Hvac {
    None,
    LumpedCabin(serde_norway::Value),
    #[serde(rename = "LumpedCabinAndRES")]
    LumpedCabinAndRes(serde_norway::Value),
}

/// A 1-D interpolator (`ninterp`'s `Interp1D`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Interp1 {
    pub data: Data1,
    pub strategy: Strategy1,
    pub extrapolate: Extrapolate,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Data1 {
    pub grid: Vec<Vec<f64>>,
    pub values: Vec<f64>,
}

/// A 1-D strategy: `Linear`, `Nearest`, `LeftNearest`, `RightNearest`, or FASTSim 3.1's
/// `Step: Lower | Upper`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub(super) enum Strategy1 {
    Linear,
    Nearest,
    LeftNearest,
    RightNearest,
    Step(StepSide),
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub(super) enum StepSide {
    Lower,
    Upper,
    Nearest,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub(super) enum Extrapolate {
    Clamp,
    Error,
    Enable,
    Fill(f64),
    Wrap,
}

/// A 2-D interpolator (`Interp2D`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Interp2 {
    pub data: Data2,
    pub strategy: Strategy2,
    pub extrapolate: Extrapolate,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Data2 {
    pub grid: Vec<Vec<f64>>,
    pub values: Vec<Vec<f64>>,
}

#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub(super) enum Strategy2 {
    Linear,
    Nearest,
}
