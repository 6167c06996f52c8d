//! The EPA window-sticker label (`evdevs label`), computed the way FASTSim 3.1.0's
//! `get_label_fe` does (docs/STUDIES.md, "Label").
//!
//! * **Runs**: UDDS (city) and HWFET (highway), bundled. A vehicle with fuel and a battery
//!   runs charge-sustaining ([`run_charge_sustaining`], FASTSim's SOC iteration); a fuel-only
//!   or battery-only vehicle runs once from its initial SOC.
//! * **Unadjusted** ("lab"): fuel economy `mpgge = miles / (fuel energy / 33.7 kWh)`; a BEV's
//!   consumption is the battery's net *chemical* energy per mile (FASTSim's
//!   `energy_out_chemical`: terminal energy plus the battery's losses).
//! * **Combined**: 55 % city, 45 % highway — harmonic for mpgge, arithmetic for kWh/mi.
//! * **Adjusted** (EPA's 5-cycle approximation): `1/adj = intercept + slope/lab` (mpgge), with
//!   the 2008 coefficients for model years before 2017, else 2017's ([`AdjCoef`]). A BEV's
//!   adjusted consumption is capped at `lab/(1 − 0.3)` (FASTSim's `max_epa_adj`) and divided by
//!   the charger efficiency 0.86 (wall energy).
//! * **Range**: a BEV's pack capacity (SOC 0 to 1, FASTSim's `energy_capacity`, not the SOC
//!   window) over the adjusted combined battery consumption (`adj_comb × 0.86`); a fuelled
//!   vehicle's tank energy in gallons of gasoline equivalent (FASTSim's 33.7 kWh × 3.79/3.785)
//!   times the adjusted combined mpgge.
//! * **Acceleration**: `net_accel_s` is [`super::perf`]'s 0–60 mph time.
//!
//! Keys that do not apply (mpgge of a BEV, kWh/mi of a fuelled vehicle) are `null` (FASTSim
//! writes 0).

use std::path::Path;

use serde_json::{Map, Value};

pub use super::perf::METRES_PER_MILE;
use super::perf::{self, PerfOptions};
use super::{test_error, StudyError};
use crate::cycle::DriveCycle;
use crate::powertrain::Ledger;
use crate::report::NullSink;
use crate::run::{
    run_charge_sustaining, run_with_sink, RunOptions, SustainRule, BATTERY_DEPLETED,
    FUEL_EXHAUSTED, TRACE_MISSED, UNSERVED_ENERGY,
};
use crate::topology::{self, LoadOptions, TopologyFile};

/// FASTSim's gasoline energy per US gallon \[kWh\] (its fuel economy unit).
pub const KWH_PER_GALLON: f64 = 33.7;
/// FASTSim's kWh per gallon of gasoline equivalent for ranges and BEV adjustments: 33.7 kWh
/// per (3.785 L) × 3.79 L (`FuelProperties::kwh_per_gge`).
pub const KWH_PER_GGE: f64 = 33.7 * 3.79 / 3.785;
/// One US gallon \[L\].
pub const LITRES_PER_GALLON: f64 = 3.785411784;
/// City share of the combined figure [-].
pub const CITY_SHARE: f64 = 0.55;
/// The largest EPA adjustment of a BEV [-] (FASTSim's `max_epa_adj`).
pub const MAX_EPA_ADJ: f64 = 0.3;
/// Charger efficiency [-] (FASTSim's `DEFAULT_CHG_EFF`).
pub const CHARGER_EFF: f64 = 0.86;
/// The model year assumed when neither the topology nor the options give one (FASTSim's).
pub const DEFAULT_MODEL_YEAR: u32 = 2017;

/// The figures of a [`Label`], in output order: FASTSim's keys, then the SI equivalents.
pub const LABEL_KEYS: [&str; 27] = [
    "lab_udds_kwh_per_mi",
    "lab_hwy_kwh_per_mi",
    "lab_comb_kwh_per_mi",
    "adj_udds_kwh_per_mi",
    "adj_hwy_kwh_per_mi",
    "adj_comb_kwh_per_mi",
    "lab_udds_mpgge",
    "lab_hwy_mpgge",
    "lab_comb_mpgge",
    "adj_udds_mpgge",
    "adj_hwy_mpgge",
    "adj_comb_mpgge",
    "net_range_miles",
    "net_accel_s",
    "lab_udds_wh_per_km",
    "lab_hwy_wh_per_km",
    "lab_comb_wh_per_km",
    "adj_udds_wh_per_km",
    "adj_hwy_wh_per_km",
    "adj_comb_wh_per_km",
    "lab_udds_l_per_100km",
    "lab_hwy_l_per_100km",
    "lab_comb_l_per_100km",
    "adj_udds_l_per_100km",
    "adj_hwy_l_per_100km",
    "adj_comb_l_per_100km",
    "net_range_km",
];

/// EPA 5-cycle adjustment coefficients: `1/adjusted = intercept + slope/unadjusted` (mpgge).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdjCoef {
    /// City intercept \[gal/mi\].
    pub city_intercept: f64,
    /// City slope [-].
    pub city_slope: f64,
    /// Highway intercept \[gal/mi\].
    pub hwy_intercept: f64,
    /// Highway slope [-].
    pub hwy_slope: f64,
}

impl AdjCoef {
    /// The 2008 coefficients (model years before 2017).
    pub const EPA_2008: AdjCoef = AdjCoef {
        city_intercept: 0.003259,
        city_slope: 1.1805,
        hwy_intercept: 0.001376,
        hwy_slope: 1.3466,
    };
    /// The 2017 coefficients.
    pub const EPA_2017: AdjCoef = AdjCoef {
        city_intercept: 0.004091,
        city_slope: 1.1601,
        hwy_intercept: 0.003191,
        hwy_slope: 1.2945,
    };
    /// The coefficients of model year `year` (FASTSim: 2008's before 2017).
    pub fn for_year(year: u32) -> AdjCoef {
        if year < 2017 {
            AdjCoef::EPA_2008
        } else {
            AdjCoef::EPA_2017
        }
    }
}

/// How the label is computed.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LabelOptions {
    /// Model year (default: the topology's `model_year`, else [`DEFAULT_MODEL_YEAR`]).
    pub model_year: Option<u32>,
    /// The acceleration test's options.
    pub perf: PerfOptions,
    /// The 0–60 mph figure when already measured (`perf`'s `t_0_60_mph_s`): the label then
    /// does not run the acceleration test again.
    pub net_accel: Option<perf::Figure>,
}

/// What moves the vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Energy {
    /// Battery only.
    Battery,
    /// Fuel only.
    Fuel,
    /// Fuel and a battery: charge-sustaining runs.
    Hybrid,
}

/// One cycle's run for the label.
#[derive(Clone, Debug, PartialEq)]
pub struct LabelRun {
    /// Distance \[mi\].
    pub miles: f64,
    /// Fuel chemical energy \[kWh\].
    pub fuel_kwh: f64,
    /// Net battery chemical energy out \[kWh\].
    pub battery_kwh: f64,
    /// Cycle repetitions (charge-sustaining; 1 otherwise).
    pub repetitions: usize,
    /// The run's warnings that still allow a label (a hybrid touching its SOC floor).
    pub notes: Vec<String>,
}

/// The label.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// The topology's name.
    pub topology: String,
    /// What moves the vehicle.
    pub energy: Energy,
    /// The model year used for the coefficients, and whether it was assumed.
    pub model_year: u32,
    /// Whether the model year was assumed ([`DEFAULT_MODEL_YEAR`]).
    pub model_year_assumed: bool,
    /// The coefficients used.
    pub coefficients: AdjCoef,
    /// The UDDS run.
    pub udds: LabelRun,
    /// The HWFET run.
    pub hwy: LabelRun,
    /// `(key, value)` in output order, FASTSim's keys then the SI ones; `None` = null.
    pub figures: Vec<(&'static str, Option<f64>)>,
    /// Why a figure is null, by key.
    pub reasons: Vec<(&'static str, String)>,
}

/// Fuel, battery and distance of one run's ledger.
fn label_run(ledger: &Ledger, distance_m: f64, repetitions: usize, notes: Vec<String>) -> LabelRun {
    LabelRun {
        miles: distance_m / METRES_PER_MILE,
        fuel_kwh: ledger.fuel / 3.6e6,
        battery_kwh: ledger.battery_chemical_out / 3.6e6,
        repetitions,
        notes,
    }
}

/// Runs `file` on the bundled cycle `name` as the label does for `energy`.
fn run_cycle(
    file: &TopologyFile,
    path: &Path,
    name: &str,
    energy: Energy,
) -> Result<LabelRun, StudyError> {
    let cycle = DriveCycle::bundled(name).map_err(|e| test_error(path, e))?;
    let load = LoadOptions {
        cycle: Some(cycle),
        ..LoadOptions::default()
    };
    let opts = RunOptions::default();
    let what = |e: &dyn std::fmt::Display| test_error(path, format!("the {name} run: {e}"));
    if energy == Energy::Hybrid {
        let rule = SustainRule::default();
        let s = run_charge_sustaining(file, path, &load, &opts, &rule, &mut NullSink, |_| {})
            .map_err(|e| what(&e))?;
        let notes = complete(&s.totals.summary, path, name, energy)?;
        let d = s.totals.summary.distance_km * 1000.0;
        return Ok(label_run(&s.totals.ledger, d, s.repetitions.len(), notes));
    }
    let mut model = topology::build(file.clone(), path, &load)?;
    let t = run_with_sink(&mut model, &opts, &mut NullSink, |_| {}).map_err(|e| what(&e))?;
    let notes = complete(&t.summary, path, name, energy)?;
    Ok(label_run(
        &t.ledger,
        t.summary.distance_km * 1000.0,
        1,
        notes,
    ))
}

/// A label run must drive its cycle as written: a run that missed the trace by more than
/// 1 m/s or ran out of fuel — a BEV also one whose battery hit its floor or left demand
/// unserved — gives no label figure. A hybrid touching its SOC floor (briefly short of power,
/// as FASTSim's would be) is a note. Returns the notes.
fn complete(
    s: &crate::report::Summary,
    path: &Path,
    name: &str,
    energy: Energy,
) -> Result<Vec<String>, StudyError> {
    let fatal = |code: &str| {
        code == TRACE_MISSED
            || code == FUEL_EXHAUSTED
            || (energy == Energy::Battery && (code == BATTERY_DEPLETED || code == UNSERVED_ENERGY))
    };
    let (bad, notes): (Vec<_>, Vec<_>) = s.warnings.iter().partition(|w| fatal(w.code));
    if bad.is_empty() {
        return Ok(notes
            .iter()
            .map(|w| format!("{name}: {}", w.message))
            .collect());
    }
    let w: Vec<&str> = s.warnings.iter().map(|w| w.message.as_str()).collect();
    Err(test_error(
        path,
        format!("the {name} run is no label run: {}", w.join("; ")),
    ))
}

/// What moves the vehicle of `file`, with its pack capacity \[kWh\] and tank energy \[kWh\]
/// (`None`: unlimited).
fn energy_of(file: &TopologyFile, path: &Path) -> Result<(Energy, f64, Option<f64>), StudyError> {
    let load = LoadOptions {
        cycle: Some(DriveCycle::bundled("udds").map_err(|e| test_error(path, e))?),
        ..LoadOptions::default()
    };
    let model = topology::build(file.clone(), path, &load)?;
    let v = &model.vehicle;
    let capacity_kwh: f64 = v.packs.iter().map(|p| p.fact.capacity_j).sum::<f64>() / 3.6e6;
    let energy = match (v.fuel.is_some(), !v.packs.is_empty()) {
        (true, true) => Energy::Hybrid,
        (true, false) => Energy::Fuel,
        (false, true) => Energy::Battery,
        (false, false) => {
            return Err(test_error(
                path,
                "the label needs a fuel tank or a battery: the topology has neither",
            ))
        }
    };
    let tank_kwh = v.fuel.and_then(|f| f.capacity_j).map(|j| j / 3.6e6);
    Ok((energy, capacity_kwh, tank_kwh))
}

/// Combined figure: harmonic (mpgge) or arithmetic (kWh/mi) 55/45 mean.
fn combined_mpg(city: f64, hwy: f64) -> f64 {
    1.0 / (CITY_SHARE / city + (1.0 - CITY_SHARE) / hwy)
}
fn combined_kwh(city: f64, hwy: f64) -> f64 {
    CITY_SHARE * city + (1.0 - CITY_SHARE) * hwy
}

/// Adjusted mpgge from unadjusted `lab` with `intercept` and `slope`.
pub fn adjust_mpg(lab: f64, intercept: f64, slope: f64) -> f64 {
    1.0 / (intercept + slope / lab)
}

/// Adjusted (wall) kWh/mi of a BEV from unadjusted battery kWh/mi `lab` (FASTSim).
pub fn adjust_kwh_per_mi(lab: f64, intercept: f64, slope: f64) -> f64 {
    let mpgge = KWH_PER_GGE / lab;
    let adj = adjust_mpg(mpgge, intercept, slope).max(mpgge * (1.0 - MAX_EPA_ADJ));
    KWH_PER_GGE / adj / CHARGER_EFF
}

/// kWh/mi → Wh/km.
fn wh_per_km(kwh_per_mi: f64) -> f64 {
    kwh_per_mi * 1000.0 / (METRES_PER_MILE / 1000.0)
}
/// mpgge → L/100 km (litres of gasoline equivalent).
fn l_per_100km(mpgge: f64) -> f64 {
    100.0 * LITRES_PER_GALLON / (mpgge * METRES_PER_MILE / 1000.0)
}

/// Computes the label of topology `file` (parsed from `path`).
pub fn label(file: &TopologyFile, path: &Path, opts: &LabelOptions) -> Result<Label, StudyError> {
    let (energy, capacity_kwh, tank_kwh) = energy_of(file, path)?;
    let year = opts.model_year.or(file.model_year);
    let model_year = year.unwrap_or(DEFAULT_MODEL_YEAR);
    let c = AdjCoef::for_year(model_year);
    let udds = run_cycle(file, path, "udds", energy)?;
    let hwy = run_cycle(file, path, "hwfet", energy)?;
    let net_accel = match &opts.net_accel {
        Some(f) => Some(f.clone()),
        None => match perf::acceleration(file, path, &opts.perf) {
            Ok(figs) => figs.into_iter().find(|f| f.key == "t_0_60_mph_s"),
            Err(e) => Some(perf::Figure {
                key: "t_0_60_mph_s",
                value: None,
                reason: Some(format!("the acceleration test cannot run: {e}")),
            }),
        },
    };
    let mut figures: Vec<(&'static str, Option<f64>)> = Vec::new();
    let mut reasons = Vec::new();
    let battery = energy == Energy::Battery;
    let (kwh, mpg) = if battery {
        let (u, h) = (udds.battery_kwh / udds.miles, hwy.battery_kwh / hwy.miles);
        let (au, ah) = (
            adjust_kwh_per_mi(u, c.city_intercept, c.city_slope),
            adjust_kwh_per_mi(h, c.hwy_intercept, c.hwy_slope),
        );
        (
            Some([u, h, combined_kwh(u, h), au, ah, combined_kwh(au, ah)]),
            None,
        )
    } else {
        let (u, h) = (
            udds.miles / (udds.fuel_kwh / KWH_PER_GALLON),
            hwy.miles / (hwy.fuel_kwh / KWH_PER_GALLON),
        );
        let (au, ah) = (
            adjust_mpg(u, c.city_intercept, c.city_slope),
            adjust_mpg(h, c.hwy_intercept, c.hwy_slope),
        );
        (
            None,
            Some([u, h, combined_mpg(u, h), au, ah, combined_mpg(au, ah)]),
        )
    };
    // LABEL_KEYS: 6 kWh/mi, 6 mpgge, range, 0–60, 6 Wh/km, 6 L/100 km, range in km.
    for (i, k) in LABEL_KEYS[..6].iter().enumerate() {
        figures.push((k, kwh.map(|v| v[i])));
    }
    for (i, k) in LABEL_KEYS[6..12].iter().enumerate() {
        figures.push((k, mpg.map(|v| v[i])));
    }
    let range_mi = match (kwh, mpg) {
        (Some(k), _) => Some(capacity_kwh / (k[5] * CHARGER_EFF)),
        (None, Some(m)) => match tank_kwh {
            Some(t) => Some(t / KWH_PER_GGE * m[5]),
            None => {
                reasons.push((
                    "net_range_miles",
                    "the fuel tank is unlimited (no initial_fuel_kg)".to_string(),
                ));
                None
            }
        },
        (None, None) => None,
    };
    figures.push(("net_range_miles", range_mi));
    let accel_s = net_accel.as_ref().and_then(|f| f.value);
    if accel_s.is_none() {
        let why = net_accel.and_then(|f| f.reason).unwrap_or_default();
        reasons.push(("net_accel_s", why));
    }
    figures.push(("net_accel_s", accel_s));
    for (i, k) in LABEL_KEYS[14..20].iter().enumerate() {
        figures.push((k, kwh.map(|v| wh_per_km(v[i]))));
    }
    for (i, k) in LABEL_KEYS[20..26].iter().enumerate() {
        figures.push((k, mpg.map(|v| l_per_100km(v[i]))));
    }
    figures.push((
        "net_range_km",
        range_mi.map(|m| m * METRES_PER_MILE / 1000.0),
    ));
    debug_assert!(figures.iter().map(|(k, _)| *k).eq(LABEL_KEYS));
    for (k, v) in figures.iter_mut() {
        if v.is_some_and(|x| !x.is_finite()) {
            *v = None;
            reasons.push((
                k,
                "not a finite number: the vehicle used no energy or covered no distance"
                    .to_string(),
            ));
        }
    }
    Ok(Label {
        topology: file.name.clone(),
        energy,
        model_year,
        model_year_assumed: year.is_none(),
        coefficients: c,
        udds,
        hwy,
        figures,
        reasons,
    })
}

/// [`label`] of the topology file at `path`.
pub fn label_file(path: &Path, opts: &LabelOptions) -> Result<Label, StudyError> {
    let file = topology::parse_file(path)?;
    label(&file, path, opts)
}

impl Label {
    /// The value of `key`, `None` if null or unknown.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.figures
            .iter()
            .find(|(k, _)| *k == key)
            .and_then(|(_, v)| *v)
    }

    /// The JSON object of `evdevs label --json`.
    pub fn to_json(&self) -> Value {
        let mut m = Map::new();
        m.insert("topology".into(), Value::from(self.topology.clone()));
        m.insert("model_year".into(), Value::from(self.model_year));
        m.insert(
            "model_year_assumed".into(),
            Value::from(self.model_year_assumed),
        );
        m.insert(
            "charge_sustaining".into(),
            Value::from(self.energy == Energy::Hybrid),
        );
        for (k, v) in &self.figures {
            m.insert((*k).into(), v.map_or(Value::Null, Value::from));
        }
        let reasons: Map<String, Value> = self
            .reasons
            .iter()
            .map(|(k, r)| (k.to_string(), Value::from(r.clone())))
            .collect();
        m.insert("reasons".into(), Value::Object(reasons));
        let notes = self.udds.notes.iter().chain(&self.hwy.notes).cloned();
        m.insert("notes".into(), Value::from(notes.collect::<Vec<_>>()));
        Value::Object(m)
    }

    /// The human table.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "EPA label of {} (FASTSim 3.1 conventions; model year {}{})\n",
            self.topology,
            self.model_year,
            if self.model_year_assumed {
                ", assumed: set model_year in the topology or --model-year"
            } else {
                ""
            }
        );
        if self.energy == Energy::Hybrid {
            s += &format!(
                "  charge-sustaining: UDDS {} repetitions, HWFET {}\n",
                self.udds.repetitions, self.hwy.repetitions
            );
        }
        for (k, v) in &self.figures {
            if let Some(v) = v {
                s += &format!("  {k:<24} {v:>12.4}\n");
            }
        }
        for (k, r) in &self.reasons {
            s += &format!("  {k:<24} {:>12}  {r}\n", "-");
        }
        for n in self.udds.notes.iter().chain(&self.hwy.notes) {
            s += &format!("  note: {n}\n");
        }
        s.trim_end().to_string()
    }
}
