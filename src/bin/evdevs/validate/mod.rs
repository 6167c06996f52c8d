//! Validation against NREL FASTSim 3.1.0 (`tests/data/fastsim_reference.json`) and the
//! per-second FASTSim Bolt UDDS series (`tests/data/fastsim_bolt_udds_series.csv`).
//!
//! [`validate`] runs `bev_bolt.ron`, `hev_prius.ron` and `conv_fusion.ron` from a models
//! directory on each given drive cycle and compares, where FASTSim has a run for that vehicle
//! and cycle (by cycle name: `udds`, `hwfet`):
//!
//! * BEV: battery DC energy per achieved km (FASTSim `battery_dc_Wh_per_km`: terminal energy,
//!   discharge minus charge, aux included; ours: the summary's `battery_wh_per_km`, which is
//!   `chemical out − battery loss − RC storage` = terminal energy, the aux load being drawn on
//!   the terminal), the final SOC, the distance, and on UDDS the RMS of the SOC trace against
//!   FASTSim's per-second series (ours sampled at 1 s, linearly interpolated at FASTSim's times);
//! * HEV: fuel L/100 km (fuel *energy* converted at 33.7 kWh per US gallon on both sides) after
//!   FASTSim's SOC balancing (see [`SOC_BALANCE_TOL`]), and the charge-sustaining criterion;
//! * conventional: fuel L/100 km and distance.
//!
//! A cycle without a FASTSim run (the synthetic [`aggressive_cycle`], say) is still run and
//! reported — trace miss, distance shortfall, traction-limited (slip) energy — without a
//! pass/fail verdict. No parameter depends on the cycle.
//!
//! [`ValidationReport::to_markdown`] renders `docs/VALIDATION.md`; [`write_docs`] writes it with
//! the SOC plot `img/bolt_soc_udds.svg`.

use std::path::{Path, PathBuf};

use serde::Deserialize;

mod docs;
mod fleet;
pub use docs::write_docs;
pub use fleet::{validate_fleet, FleetReport};

use evdevs::cycle::{CycleError, DriveCycle};
use evdevs::powertrain::Ledger;
use evdevs::report::{ReportError, Series, Summary};
use evdevs::run::{
    run, run_charge_sustaining, RunError, RunOptions, SustainError, SustainRule, Sustained,
};
use evdevs::table::Table1D;
use evdevs::topology::{self, LoadOptions, TopologyError};

/// FASTSim's charge-sustaining criterion: |net battery chemical energy| < 0.5 % of fuel energy
/// ([`evdevs::run::SOC_BALANCE_TOL`]).
pub use evdevs::run::SOC_BALANCE_TOL;
/// Most cycle repetitions of the SOC balancing ([`evdevs::run::SOC_BALANCE_MAX_REPETITIONS`]).
pub const SOC_BALANCE_MAX_ITER: usize = evdevs::run::SOC_BALANCE_MAX_REPETITIONS;
/// BEV battery DC Wh/km: relative tolerance.
pub const BEV_WH_PER_KM_REL_TOL: f64 = 0.02;
/// BEV final SOC: absolute tolerance.
pub const BEV_SOC_FINAL_ABS_TOL: f64 = 0.002;
/// BEV SOC trace RMS against FASTSim's per-second series: upper bound.
pub const BEV_SOC_RMS_MAX: f64 = 0.001;
/// HEV fuel L/100 km: relative tolerance.
pub const HEV_FUEL_REL_TOL: f64 = 0.10;
/// Conventional fuel L/100 km: relative tolerance.
pub const CONV_FUEL_REL_TOL: f64 = 0.05;
/// Achieved distance: relative tolerance (the trace is followed to a few cm/s).
pub const DISTANCE_REL_TOL: f64 = 0.005;
/// Largest relative difference of the 0–60 mph time (`net_accel`) to FASTSim's (issue 13).
pub const ACCEL_REL_TOL: f64 = 0.05;
/// Largest relative difference of a label figure to FASTSim's (issue 13).
pub const LABEL_REL_TOL: f64 = 0.02;

/// The three validated models, by file stem, with their FASTSim vehicle names.
pub const VEHICLES: [(&str, &str, Powertrain); 3] = [
    ("bev_bolt", "bev_2020_chevrolet_bolt", Powertrain::Bev),
    ("hev_prius", "hev_2016_toyota_prius_two", Powertrain::Hev),
    ("conv_fusion", "conv_2012_ford_fusion", Powertrain::Conv),
];

/// Which comparisons apply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Powertrain {
    /// Battery-electric.
    Bev,
    /// Hybrid (SOC-balanced).
    Hev,
    /// Conventional.
    Conv,
}

/// Why validation could not run (a failed comparison is not an error: it is in the report).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ValidateError {
    /// A file could not be read.
    #[error("cannot read {}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why (quoted, so not also a `source()`).
        error: std::io::Error,
    },
    /// The FASTSim reference JSON is malformed.
    #[error("cannot parse {}: {error}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// Why (quoted, so not also a `source()`).
        error: serde_json::Error,
    },
    /// The FASTSim series CSV is malformed.
    #[error("{}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A model could not be loaded.
    #[error(transparent)]
    Topology(#[from] TopologyError),
    /// A model's label could not be computed.
    #[error("label: {0}")]
    Label(String),
    /// A run failed.
    #[error("{model} on {cycle}: {error}")]
    Run {
        /// The model.
        model: String,
        /// The cycle.
        cycle: String,
        /// Why (quoted, so not also a `source()`).
        error: RunError,
    },
    /// A charge-sustaining run failed (other than by not converging, which is reported).
    #[error("{model} on {cycle}: {error}")]
    Sustain {
        /// The model.
        model: String,
        /// The cycle.
        cycle: String,
        /// Why (quoted, so not also a `source()`).
        error: Box<SustainError>,
    },
    /// A drive cycle could not be built.
    #[error(transparent)]
    Cycle(#[from] CycleError),
    /// An output could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
}

#[derive(Deserialize)]
struct ReferenceFile {
    meta: ReferenceMeta,
    runs: Vec<ReferenceRun>,
}

#[derive(Deserialize)]
struct ReferenceMeta {
    source: String,
    #[serde(default)]
    conventions: std::collections::BTreeMap<String, String>,
}

/// One FASTSim run (the fields used here).
#[derive(Clone, Debug, Deserialize)]
pub struct ReferenceRun {
    /// FASTSim vehicle name.
    pub vehicle: String,
    /// Cycle name.
    pub cycle: String,
    /// Achieved distance \[km\].
    pub distance_km: f64,
    /// Initial SOC (HEV: the balanced start).
    #[serde(default)]
    pub soc_initial: Option<f64>,
    /// Final SOC.
    #[serde(default)]
    pub soc_final: Option<f64>,
    /// Battery terminal energy per achieved km \[Wh/km\].
    #[serde(default, rename = "battery_dc_Wh_per_km")]
    pub battery_dc_wh_per_km: Option<f64>,
    /// Fuel at 33.7 kWh/gal \[L/100 km\].
    #[serde(default, rename = "fuel_L_per_100km_at_33p7kWh_per_gal")]
    pub fuel_l_per_100km: Option<f64>,
}

/// How a comparison is judged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// |ours − ref| ≤ tol·|ref|.
    Rel(f64),
    /// |ours − ref| ≤ tol.
    Abs(f64),
    /// ours ≤ tol (no reference value: an RMS, a ratio).
    Max(f64),
    /// Reported only.
    Info,
}

/// One row of a vehicle × cycle table.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// What is compared.
    pub quantity: String,
    /// Unit (may be empty).
    pub unit: String,
    /// Our value.
    pub ours: f64,
    /// FASTSim's value, if any.
    pub reference: Option<f64>,
    /// The tolerance.
    pub tolerance: Tolerance,
}

impl Check {
    fn new(quantity: &str, unit: &str, ours: f64, reference: Option<f64>, tol: Tolerance) -> Self {
        Check {
            quantity: quantity.to_string(),
            unit: unit.to_string(),
            ours,
            reference,
            tolerance: tol,
        }
    }
    /// ours − reference.
    pub fn difference(&self) -> Option<f64> {
        self.reference.map(|r| self.ours - r)
    }
    /// (ours − reference)/|reference|.
    pub fn rel_difference(&self) -> Option<f64> {
        self.reference
            .filter(|r| *r != 0.0)
            .map(|r| (self.ours - r) / r.abs())
    }
    /// The verdict; `None` for [`Tolerance::Info`] or a missing reference.
    pub fn pass(&self) -> Option<bool> {
        let ok = |b: bool| Some(b && self.ours.is_finite());
        match (self.tolerance, self.reference) {
            (Tolerance::Info, _) => None,
            (Tolerance::Max(m), _) => ok(self.ours <= m),
            (Tolerance::Rel(t), Some(r)) => ok((self.ours - r).abs() <= t * r.abs()),
            (Tolerance::Abs(t), Some(r)) => ok((self.ours - r).abs() <= t),
            (_, None) => None,
        }
    }
}

/// One iteration of the HEV SOC balancing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SocIteration {
    /// SOC at the start of this repetition.
    pub soc_initial: f64,
    /// SOC at its end.
    pub soc_final: f64,
    /// Net battery chemical energy / fuel energy.
    pub battery_to_fuel: f64,
    /// Fuel L/100 km of this repetition.
    pub fuel_l_per_100km: f64,
}

/// A model on a cycle.
#[derive(Clone)]
pub struct VehicleRun {
    /// Model file stem (`bev_bolt`).
    pub model: String,
    /// FASTSim vehicle name.
    pub vehicle: String,
    /// Which comparisons apply.
    pub powertrain: Powertrain,
    /// Cycle name.
    pub cycle: String,
    /// Cycle distance (the target trace) \[km\].
    pub cycle_distance_km: f64,
    /// The (final, for the HEV: balanced) run's summary.
    pub summary: Summary,
    /// Energy the tyres could not pass on (traction limit, launch) \[kWh\].
    pub slip_kwh: f64,
    /// Time with the speed more than 0.5 m/s below the target \[s\].
    pub time_behind_s: f64,
    /// Largest traction (motor + engine) shaft power in the run \[kW\].
    pub max_shaft_kw: f64,
    /// HEV SOC balancing, one entry per repetition (empty otherwise).
    pub soc_iterations: Vec<SocIteration>,
    /// Whether the SOC balancing met [`SOC_BALANCE_TOL`].
    pub soc_balanced: Option<bool>,
    /// Whether FASTSim has this vehicle on this cycle.
    pub has_reference: bool,
    /// The comparisons.
    pub checks: Vec<Check>,
}

/// The EPA label of one model against FASTSim's `get_label_fe`.
#[derive(Clone, Debug)]
pub struct LabelComparison {
    /// Model file stem.
    pub model: String,
    /// One check per FASTSim figure (label keys; `net_accel` is our `net_accel_s`).
    pub checks: Vec<Check>,
}

#[derive(Deserialize)]
struct LabelReferenceFile {
    meta: LabelReferenceMeta,
    vehicles:
        std::collections::BTreeMap<String, std::collections::BTreeMap<String, serde_json::Value>>,
}

#[derive(Deserialize)]
struct LabelReferenceMeta {
    source: String,
}

/// The label of each model of [`VEHICLES`] against `reference_json` (FASTSim's figures): the
/// 0–60 mph time within [`ACCEL_REL_TOL`], the label figures within [`LABEL_REL_TOL`].
fn compare_labels(
    models_dir: &Path,
    reference_json: &Path,
) -> Result<(String, Vec<LabelComparison>), ValidateError> {
    let reference: LabelReferenceFile =
        serde_json::from_str(&read(reference_json)?).map_err(|error| ValidateError::Json {
            path: reference_json.to_path_buf(),
            error,
        })?;
    let mut out = Vec::new();
    for (model, _, _) in VEHICLES {
        let path = models_dir.join(format!("{model}.ron"));
        let label = evdevs::studies::label::label_file(&path, &Default::default())
            .map_err(|e| ValidateError::Label(e.to_string()))?;
        let Some(fs) = reference.vehicles.get(model) else {
            continue;
        };
        let mut checks = Vec::new();
        for (key, value) in fs {
            let Some(r) = value.as_f64() else { continue };
            let (ours, unit, tol) = if key == "net_accel" {
                (label.get("net_accel_s"), "s", ACCEL_REL_TOL)
            } else {
                let unit = if key.ends_with("mpgge") {
                    "mpgge"
                } else if key.ends_with("kwh_per_mi") {
                    "kWh/mi"
                } else {
                    "mi"
                };
                (label.get(key), unit, LABEL_REL_TOL)
            };
            checks.push(Check::new(
                key,
                unit,
                ours.unwrap_or(f64::NAN),
                Some(r),
                Tolerance::Rel(tol),
            ));
        }
        out.push(LabelComparison {
            model: model.to_string(),
            checks,
        });
    }
    Ok((reference.meta.source, out))
}

/// Our Bolt SOC trace against FASTSim's at FASTSim's times.
#[derive(Clone, Debug, PartialEq)]
pub struct SocTrace {
    /// Times \[s\].
    pub time_s: Vec<f64>,
    /// Ours, interpolated.
    pub ours: Vec<f64>,
    /// FASTSim's.
    pub fastsim: Vec<f64>,
    /// RMS of the difference.
    pub rms: f64,
    /// Largest |difference|.
    pub max_abs: f64,
}

/// Everything [`validate`] found.
#[derive(Clone)]
pub struct ValidationReport {
    /// FASTSim's `meta.source`.
    pub reference_source: String,
    /// FASTSim's `meta.conventions`.
    pub conventions: Vec<(String, String)>,
    /// One entry per model × cycle, in cycle order then model order.
    pub runs: Vec<VehicleRun>,
    /// Where the label reference comes from.
    pub label_source: String,
    /// The EPA label of each model against FASTSim's.
    pub labels: Vec<LabelComparison>,
    /// The Bolt's UDDS SOC trace comparison (when UDDS was among the cycles).
    pub bolt_soc_udds: Option<SocTrace>,
}

impl ValidationReport {
    /// Every check that has a verdict, with its run.
    pub fn verdicts(&self) -> impl Iterator<Item = (&VehicleRun, &Check, bool)> {
        self.runs
            .iter()
            .flat_map(|r| r.checks.iter().map(move |c| (r, c)))
            .filter_map(|(r, c)| c.pass().map(|p| (r, c, p)))
    }
    /// Every label check with its verdict: (model, check, pass).
    pub fn label_verdicts(&self) -> impl Iterator<Item = (&str, &Check, bool)> {
        self.labels
            .iter()
            .flat_map(|l| l.checks.iter().map(move |c| (l.model.as_str(), c)))
            .filter_map(|(m, c)| c.pass().map(|p| (m, c, p)))
    }
    /// True when every check with a verdict passes.
    pub fn all_pass(&self) -> bool {
        self.verdicts().all(|(_, _, p)| p) && self.label_verdicts().all(|(_, _, p)| p)
    }
    /// The run of `model` on `cycle` (for `tests/validation.rs`, which includes this module).
    #[allow(dead_code)]
    pub fn run(&self, model: &str, cycle: &str) -> Option<&VehicleRun> {
        self.runs
            .iter()
            .find(|r| r.model == model && r.cycle.eq_ignore_ascii_case(cycle))
    }
}

impl VehicleRun {
    /// The check named `quantity`.
    pub fn check(&self, quantity: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.quantity == quantity)
    }
}

/// Check names.
pub const Q_WH_PER_KM: &str = "battery DC energy";
/// See [`Q_WH_PER_KM`].
pub const Q_SOC_FINAL: &str = "final SOC";
/// See [`Q_WH_PER_KM`].
pub const Q_SOC_INITIAL: &str = "initial SOC (balanced)";
/// See [`Q_WH_PER_KM`].
pub const Q_SOC_RMS: &str = "SOC trace RMS vs per-second series";
/// See [`Q_WH_PER_KM`].
pub const Q_DISTANCE: &str = "distance";
/// See [`Q_WH_PER_KM`].
pub const Q_FUEL: &str = "fuel";
/// See [`Q_WH_PER_KM`].
pub const Q_CHARGE_SUSTAINING: &str = "abs(net battery chemical energy) / fuel energy";
/// See [`Q_WH_PER_KM`].
pub const Q_TRACE_MISS: &str = "max trace miss";

/// A synthetic US06-like aggressive cycle (no US06 is bundled): launches at 4 m/s² and
/// 3.5 m/s² to 20–35 m/s, cruising up to 35 m/s, braking at 3–3.5 m/s², 10 s idles; 1 s points,
/// about 8 km in 600 s. It is meant to make the power and traction limits bite.
pub fn aggressive_cycle() -> Result<DriveCycle, CycleError> {
    // (acceleration, top speed, cruise seconds, deceleration, idle seconds after)
    let legs: [(f64, f64, f64, f64, f64); 7] = [
        (4.0, 20.0, 15.0, 3.0, 10.0),
        (3.5, 35.0, 60.0, 3.5, 10.0),
        (4.0, 15.0, 5.0, 3.0, 5.0),
        (3.0, 30.0, 40.0, 3.0, 10.0),
        (3.5, 35.0, 90.0, 3.5, 10.0),
        (4.0, 25.0, 20.0, 3.0, 10.0),
        (3.5, 33.0, 60.0, 3.5, 0.0),
    ];
    let mut pts = vec![(0.0, 0.0)];
    let mut t = 0.0;
    let mut push = |t: &mut f64, v: f64| {
        *t += 1.0;
        pts.push((*t, v));
    };
    for _ in 0..10 {
        push(&mut t, 0.0);
    }
    for (a, top, cruise, d, idle) in legs {
        let mut v = 0.0;
        while v < top {
            v = (v + a).min(top);
            push(&mut t, v);
        }
        for _ in 0..cruise as usize {
            push(&mut t, top);
        }
        while v > 0.0 {
            v = (v - d).max(0.0);
            push(&mut t, v);
        }
        for _ in 0..idle as usize {
            push(&mut t, 0.0);
        }
    }
    // Pad to 600 s standing still.
    while t < 600.0 {
        push(&mut t, 0.0);
    }
    DriveCycle::from_points("aggressive_synthetic", &pts)
}

fn read(path: &Path) -> Result<String, ValidateError> {
    std::fs::read_to_string(path).map_err(|error| ValidateError::Io {
        path: path.to_path_buf(),
        error,
    })
}

/// FASTSim's per-second series: `(time_s, soc)` columns.
fn read_soc_series(path: &Path) -> Result<(Vec<f64>, Vec<f64>), ValidateError> {
    let text = read(path)?;
    let csv_err = |message: String| ValidateError::Csv {
        path: path.to_path_buf(),
        message,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| csv_err("empty file".into()))?
        .split(',')
        .map(str::trim)
        .collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| csv_err(format!("no column {name:?}")))
    };
    let (it, is) = (col("time_s")?, col("soc")?);
    let (mut t, mut s) = (Vec::new(), Vec::new());
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let num = |i: usize| -> Result<f64, ValidateError> {
            f.get(i)
                .and_then(|x| x.trim().parse::<f64>().ok())
                .ok_or_else(|| csv_err(format!("line {}: bad number in column {}", k + 2, i + 1)))
        };
        t.push(num(it)?);
        s.push(num(is)?);
    }
    Ok((t, s))
}

fn soc_trace(series: &Series, ref_t: &[f64], ref_soc: &[f64]) -> SocTrace {
    // Our SOC at FASTSim's times, interpolated on our samples (NaN without a SOC series).
    let ours_at = series
        .column("soc")
        .and_then(|soc| Table1D::new(series.time(), soc).ok());
    let ours: Vec<f64> = ref_t
        .iter()
        .map(|&x| ours_at.as_ref().map_or(f64::NAN, |t| t.eval(x)))
        .collect();
    let n = ours.len().max(1) as f64;
    let sq: f64 = ours.iter().zip(ref_soc).map(|(a, b)| (a - b).powi(2)).sum();
    let max_abs = ours
        .iter()
        .zip(ref_soc)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    SocTrace {
        time_s: ref_t.to_vec(),
        ours,
        fastsim: ref_soc.to_vec(),
        rms: (sq / n).sqrt(),
        max_abs,
    }
}

/// What `validate` reads of a run: its summary, ledger and series.
struct Outcome {
    summary: Summary,
    ledger: Ledger,
    series: Series,
}

fn load_options(cycle: &DriveCycle) -> LoadOptions {
    LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    }
}

fn run_once(
    file: &topology::TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    model: &str,
) -> Result<Outcome, ValidateError> {
    let mut m = topology::build(file.clone(), path, &load_options(cycle))?;
    let r = run(&mut m, &RunOptions::default()).map_err(|error| ValidateError::Run {
        model: model.to_string(),
        cycle: cycle.name().to_string(),
        error,
    })?;
    Ok(Outcome {
        summary: r.summary,
        ledger: r.ledger,
        series: r.series,
    })
}

/// FASTSim's SOC balancing ([`run_charge_sustaining`]): the last repetition, each
/// repetition, and whether it converged (a run that does not is reported, not an error; its
/// series is then not finished, which leaves only the fuel column in kg: not read here).
fn run_balanced(
    file: &topology::TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    model: &str,
) -> Result<(Outcome, Vec<SocIteration>, bool), ValidateError> {
    let mut series = Series::default();
    let sustained = match run_charge_sustaining(
        file,
        path,
        &load_options(cycle),
        &RunOptions::default(),
        &SustainRule::default(),
        &mut series,
        |_| {},
    ) {
        Ok(s) => s,
        Err(SustainError::NotConverged { sustained, .. }) => *sustained,
        Err(error) => {
            return Err(ValidateError::Sustain {
                model: model.to_string(),
                cycle: cycle.name().to_string(),
                error: Box::new(error),
            })
        }
    };
    let Sustained {
        totals,
        repetitions,
        converged,
    } = sustained;
    let iterations = repetitions
        .iter()
        .map(|r| SocIteration {
            soc_initial: r.soc_initial.unwrap_or(f64::NAN),
            soc_final: r.soc_final.unwrap_or(f64::NAN),
            battery_to_fuel: r.battery_to_fuel,
            fuel_l_per_100km: r.fuel_l_per_100km,
        })
        .collect();
    let outcome = Outcome {
        summary: totals.summary,
        ledger: totals.ledger,
        series,
    };
    Ok((outcome, iterations, converged))
}

/// Net battery chemical energy over fuel energy (0 without fuel).
fn battery_to_fuel(s: &Summary) -> f64 {
    if s.ledger.fuel > 0.0 {
        s.ledger.battery_chemical_out / s.ledger.fuel
    } else {
        0.0
    }
}

/// Runs the three FASTSim vehicles of `models_dir` on every cycle and compares them with the
/// FASTSim reference (see the [module docs](self)).
pub fn validate(
    models_dir: &Path,
    reference_json: &Path,
    bolt_series_csv: &Path,
    label_json: &Path,
    cycles: &[DriveCycle],
) -> Result<ValidationReport, ValidateError> {
    let reference: ReferenceFile =
        serde_json::from_str(&read(reference_json)?).map_err(|error| ValidateError::Json {
            path: reference_json.to_path_buf(),
            error,
        })?;
    let (ref_t, ref_soc) = read_soc_series(bolt_series_csv)?;
    let mut runs = Vec::new();
    let mut bolt_soc_udds = None;
    for cycle in cycles {
        for (model, vehicle, pt) in VEHICLES {
            let path = models_dir.join(format!("{model}.ron"));
            let file = topology::parse_file(&path)?;
            let fs = reference
                .runs
                .iter()
                .find(|r| r.vehicle == vehicle && r.cycle.eq_ignore_ascii_case(cycle.name()));
            // FASTSim: an HEV starts at mid SOC (the file's initial_soc) and repeats the cycle
            // from the previous final SOC until the battery is charge-sustaining.
            let (res, iterations, balanced) = if pt == Powertrain::Hev {
                let (res, iterations, converged) = run_balanced(&file, &path, cycle, model)?;
                (res, iterations, Some(converged))
            } else {
                (run_once(&file, &path, cycle, model)?, Vec::new(), None)
            };
            let s = &res.summary;
            let mut checks = Vec::new();
            let refv = |f: fn(&ReferenceRun) -> Option<f64>| fs.and_then(f);
            match pt {
                Powertrain::Bev => {
                    checks.push(Check::new(
                        Q_WH_PER_KM,
                        "Wh/km",
                        s.battery_wh_per_km,
                        refv(|r| r.battery_dc_wh_per_km),
                        Tolerance::Rel(BEV_WH_PER_KM_REL_TOL),
                    ));
                    checks.push(Check::new(
                        Q_SOC_FINAL,
                        "",
                        s.soc_final.unwrap_or(f64::NAN),
                        refv(|r| r.soc_final),
                        Tolerance::Abs(BEV_SOC_FINAL_ABS_TOL),
                    ));
                    if cycle.name().eq_ignore_ascii_case("udds") && fs.is_some() {
                        let tr = soc_trace(&res.series, &ref_t, &ref_soc);
                        checks.push(Check::new(
                            Q_SOC_RMS,
                            "",
                            tr.rms,
                            None,
                            Tolerance::Max(BEV_SOC_RMS_MAX),
                        ));
                        bolt_soc_udds = Some(tr);
                    }
                }
                Powertrain::Hev => {
                    checks.push(Check::new(
                        Q_FUEL,
                        "L/100 km",
                        s.fuel_l_per_100km,
                        refv(|r| r.fuel_l_per_100km),
                        Tolerance::Rel(HEV_FUEL_REL_TOL),
                    ));
                    checks.push(Check::new(
                        Q_CHARGE_SUSTAINING,
                        "",
                        battery_to_fuel(s).abs(),
                        None,
                        Tolerance::Max(SOC_BALANCE_TOL),
                    ));
                    checks.push(Check::new(
                        Q_SOC_INITIAL,
                        "",
                        s.soc_initial.unwrap_or(f64::NAN),
                        refv(|r| r.soc_initial),
                        Tolerance::Info,
                    ));
                    checks.push(Check::new(
                        Q_SOC_FINAL,
                        "",
                        s.soc_final.unwrap_or(f64::NAN),
                        refv(|r| r.soc_final),
                        Tolerance::Info,
                    ));
                }
                Powertrain::Conv => {
                    checks.push(Check::new(
                        Q_FUEL,
                        "L/100 km",
                        s.fuel_l_per_100km,
                        refv(|r| r.fuel_l_per_100km),
                        Tolerance::Rel(CONV_FUEL_REL_TOL),
                    ));
                }
            }
            checks.push(Check::new(
                Q_DISTANCE,
                "km",
                s.distance_km,
                refv(|r| Some(r.distance_km)),
                Tolerance::Rel(DISTANCE_REL_TOL),
            ));
            checks.push(Check::new(
                Q_TRACE_MISS,
                "m/s",
                s.max_trace_miss_mps,
                None,
                Tolerance::Info,
            ));
            if fs.is_none() {
                // No reference: report, do not judge.
                for c in &mut checks {
                    if c.reference.is_none() {
                        c.tolerance = Tolerance::Info;
                    }
                }
            }
            let speed = res.series.column("speed_mps").unwrap_or_default();
            let target = res.series.column("target_mps").unwrap_or_default();
            let time_behind_s = speed
                .iter()
                .zip(&target)
                .filter(|(v, t)| **t - **v > 0.5)
                .count() as f64
                * RunOptions::default().sample_s;
            let motor = res.series.column("motor_power_w").unwrap_or_default();
            let engine = res.series.column("engine_power_w").unwrap_or_default();
            let max_shaft_kw = motor
                .iter()
                .zip(&engine)
                .map(|(m, e)| m + e)
                .fold(0.0, f64::max)
                / 1000.0;
            runs.push(VehicleRun {
                model: model.to_string(),
                vehicle: vehicle.to_string(),
                powertrain: pt,
                cycle: cycle.name().to_string(),
                cycle_distance_km: cycle.distance_m() / 1000.0,
                slip_kwh: res.ledger.slip / 3.6e6,
                time_behind_s,
                max_shaft_kw,
                summary: res.summary,
                soc_iterations: iterations,
                soc_balanced: balanced,
                has_reference: fs.is_some(),
                checks,
            });
        }
    }
    let (label_source, labels) = compare_labels(models_dir, label_json)?;
    Ok(ValidationReport {
        reference_source: reference.meta.source,
        conventions: reference.meta.conventions.into_iter().collect(),
        runs,
        label_source,
        labels,
        bolt_soc_udds,
    })
}

/// Relative path of the SOC plot inside the docs directory.
pub const BOLT_SOC_SVG: &str = "img/bolt_soc_udds.svg";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_verdicts() {
        let c = Check::new("x", "", 1.01, Some(1.0), Tolerance::Rel(0.02));
        assert_eq!(c.pass(), Some(true));
        let c = Check::new("x", "", 1.03, Some(1.0), Tolerance::Rel(0.02));
        assert_eq!(c.pass(), Some(false));
        let c = Check::new("x", "", 0.5, None, Tolerance::Max(1.0));
        assert_eq!(c.pass(), Some(true));
        let c = Check::new("x", "", f64::NAN, Some(1.0), Tolerance::Abs(1.0));
        assert_eq!(c.pass(), Some(false));
        let c = Check::new("x", "", 1.0, Some(1.0), Tolerance::Info);
        assert_eq!(c.pass(), None);
    }

    #[test]
    fn aggressive_cycle_is_aggressive() {
        let c = aggressive_cycle().unwrap();
        assert!(c.duration_s() >= 600.0);
        let v = c.speed_mps();
        assert!(v.iter().cloned().fold(0.0, f64::max) >= 35.0);
        let max_accel = v.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(max_accel >= 3.9);
    }
}
