//! The FASTSim fleet: every FASTSim 3.1 resource vehicle in `tests/data/fastsim_fleet/`,
//! imported (`evdevs import fastsim`) and run on each cycle FASTSim was run on
//! (`tests/data/fastsim_fleet_reference.json`, from `scripts/fastsim-fleet-reference`), its
//! headline figure compared with FASTSim's: battery DC Wh/km (BEV, from FASTSim's start at
//! `max_soc`), charge-sustaining fuel L/100 km (HEV, FASTSim's SOC balancing) and fuel
//! L/100 km (Conv).
//!
//! A vehicle the importer refuses is listed with the reason. One imported with
//! `--drop-engine-thermal` is compared with FASTSim run without its thermal models
//! (`runs_no_thermal`); FASTSim's figure with them is shown beside it. A cycle FASTSim fails
//! on, or does not follow (a speed deficit above [`TRACE_FOLLOWED_MPS`]), gets no verdict: the
//! two tools then drive different speed traces.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use evdevs::cycle::DriveCycle;
use evdevs::import::fastsim::{self, ImportError, ImportOptions, Imported, Powertrain};
use evdevs::topology;

use super::{read, run_balanced, run_once, ValidateError};

/// Relative tolerance of an imported BEV's Wh/km against FASTSim.
pub const FLEET_BEV_REL_TOL: f64 = 0.01;
/// … of an imported HEV's charge-sustaining fuel.
pub const FLEET_HEV_REL_TOL: f64 = 0.03;
/// … of an imported conventional car's fuel.
pub const FLEET_CONV_REL_TOL: f64 = 0.02;
/// FASTSim followed the cycle when its largest speed deficit is at most this \[m/s\].
pub const TRACE_FOLLOWED_MPS: f64 = 0.1;

#[derive(Deserialize)]
struct FleetFile {
    runs: Vec<FleetRun>,
    runs_no_thermal: Vec<FleetRun>,
}

/// One FASTSim run of the fleet reference (the fields read here).
#[derive(Clone, Debug, Deserialize)]
pub struct FleetRun {
    vehicle: String,
    cycle: String,
    #[serde(default)]
    error: Option<String>,
    #[serde(default, rename = "battery_dc_Wh_per_km")]
    battery_dc_wh_per_km: Option<f64>,
    #[serde(default, rename = "fuel_L_per_100km_at_33p7kWh_per_gal")]
    fuel_l_per_100km: Option<f64>,
    #[serde(default)]
    trace_miss_max_speed_deficit_mps: Option<f64>,
}

impl FleetRun {
    fn headline(&self, pt: Powertrain) -> Option<f64> {
        match pt {
            Powertrain::Bev => self.battery_dc_wh_per_km,
            Powertrain::Hev | Powertrain::Conv => self.fuel_l_per_100km,
        }
    }
}

/// One vehicle × cycle.
#[derive(Clone, Debug)]
pub struct FleetCheck {
    /// The cycle.
    pub cycle: String,
    /// Ours.
    pub ours: f64,
    /// Our largest trace miss \[m/s\].
    pub ours_trace_miss_mps: f64,
    /// FASTSim's figure compared with (without thermal models when the engine's was dropped).
    pub fastsim: Option<f64>,
    /// FASTSim's figure with the vehicle as shipped, when it differs from `fastsim`.
    pub fastsim_as_shipped: Option<f64>,
    /// Why there is no verdict, if there is none.
    pub note: Option<String>,
    /// The tolerance.
    pub tol: f64,
    /// `Some(pass)` where graded.
    pub pass: Option<bool>,
}

/// One vehicle of the fleet.
#[derive(Clone, Debug)]
pub struct FleetVehicle {
    /// The YAML file name.
    pub file: String,
    /// FASTSim's name, once imported.
    pub name: String,
    /// The powertrain, once imported.
    pub powertrain: Option<Powertrain>,
    /// Whether the engine thermal model was dropped to import it.
    pub dropped_engine_thermal: bool,
    /// The importer's refusal, if it refused.
    pub refused: Option<String>,
    /// What the import leaves out.
    pub left_out: Vec<String>,
    /// The checks.
    pub checks: Vec<FleetCheck>,
}

/// The whole fleet.
#[derive(Clone, Debug, Default)]
pub struct FleetReport {
    /// The vehicles, by file name.
    pub vehicles: Vec<FleetVehicle>,
}

impl FleetReport {
    /// `(graded, passed)`.
    pub fn counts(&self) -> (usize, usize) {
        let graded: Vec<bool> = self
            .vehicles
            .iter()
            .flat_map(|v| v.checks.iter().filter_map(|c| c.pass))
            .collect();
        (graded.len(), graded.iter().filter(|p| **p).count())
    }
}

/// Imports every `*.yaml` of `fleet_dir` and compares it with `reference` on `cycles`.
pub fn validate_fleet(
    fleet_dir: &Path,
    reference: &Path,
    cycles: &[DriveCycle],
) -> Result<FleetReport, ValidateError> {
    let refs: FleetFile =
        serde_json::from_str(&read(reference)?).map_err(|error| ValidateError::Json {
            path: reference.to_path_buf(),
            error,
        })?;
    let index = |runs: &[FleetRun]| -> BTreeMap<(String, String), FleetRun> {
        runs.iter()
            .map(|r| ((r.vehicle.clone(), r.cycle.clone()), r.clone()))
            .collect()
    };
    let (shipped, no_thermal) = (index(&refs.runs), index(&refs.runs_no_thermal));
    let mut files: Vec<PathBuf> = std::fs::read_dir(fleet_dir)
        .map_err(|error| ValidateError::Io {
            path: fleet_dir.to_path_buf(),
            error,
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    files.sort();
    let mut report = FleetReport::default();
    for f in files {
        report
            .vehicles
            .push(one_vehicle(&f, &shipped, &no_thermal, cycles)?);
    }
    Ok(report)
}

type Index = BTreeMap<(String, String), FleetRun>;

fn one_vehicle(
    file: &Path,
    shipped: &Index,
    no_thermal: &Index,
    cycles: &[DriveCycle],
) -> Result<FleetVehicle, ValidateError> {
    let stem = file
        .file_stem()
        .map_or(String::new(), |s| s.to_string_lossy().into_owned());
    let mut v = FleetVehicle {
        file: file
            .file_name()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
        name: stem.clone(),
        powertrain: None,
        dropped_engine_thermal: false,
        refused: None,
        left_out: Vec::new(),
        checks: Vec::new(),
    };
    let imported = match fastsim::import_file(file, &ImportOptions::default()) {
        Ok(i) => i,
        Err(ImportError::Unsupported { field, .. }) if field.ends_with("fc.thrml") => {
            v.dropped_engine_thermal = true;
            let opts = ImportOptions {
                drop_engine_thermal: true,
            };
            match fastsim::import_file(file, &opts) {
                Ok(i) => i,
                Err(e) => {
                    v.refused = Some(e.to_string());
                    return Ok(v);
                }
            }
        }
        Err(e) => {
            v.refused = Some(e.to_string());
            return Ok(v);
        }
    };
    v.name = imported.fastsim_name.clone();
    v.powertrain = Some(imported.powertrain);
    v.left_out = imported.left_out.clone();
    let compared = if v.dropped_engine_thermal {
        no_thermal
    } else {
        shipped
    };
    for cycle in cycles {
        let key = (stem.clone(), cycle.name().to_string());
        let Some(r) = compared.get(&key) else {
            continue;
        };
        let as_shipped = if v.dropped_engine_thermal {
            shipped
                .get(&key)
                .and_then(|s| s.headline(imported.powertrain))
        } else {
            None
        };
        v.checks.push(check(file, &imported, cycle, r, as_shipped)?);
    }
    Ok(v)
}

fn check(
    file: &Path,
    imported: &Imported,
    cycle: &DriveCycle,
    r: &FleetRun,
    as_shipped: Option<f64>,
) -> Result<FleetCheck, ValidateError> {
    let ron_path = file.with_extension("ron");
    let topo = topology::parse_str(&imported.ron, &ron_path)?;
    let pt = imported.powertrain;
    let outcome = match pt {
        Powertrain::Hev => run_balanced(&topo, &ron_path, cycle, &imported.name)?.0,
        Powertrain::Bev | Powertrain::Conv => run_once(&topo, &ron_path, cycle, &imported.name)?,
    };
    let s = &outcome.summary;
    let ours = match pt {
        Powertrain::Bev => s.battery_wh_per_km,
        Powertrain::Hev | Powertrain::Conv => s.fuel_l_per_100km,
    };
    let tol = match pt {
        Powertrain::Bev => FLEET_BEV_REL_TOL,
        Powertrain::Hev => FLEET_HEV_REL_TOL,
        Powertrain::Conv => FLEET_CONV_REL_TOL,
    };
    let fastsim = r.headline(pt);
    let note = match (&r.error, r.trace_miss_max_speed_deficit_mps) {
        (Some(e), _) => Some(format!("FASTSim fails: {}", first_line(e))),
        (None, Some(d)) if d > TRACE_FOLLOWED_MPS => {
            Some(format!("FASTSim misses the trace by {d:.2} m/s"))
        }
        _ => None,
    };
    let pass = match (fastsim, &note) {
        (Some(f), None) => Some(((ours - f) / f).abs() <= tol),
        _ => None,
    };
    Ok(FleetCheck {
        cycle: cycle.name().to_string(),
        ours,
        ours_trace_miss_mps: s.max_trace_miss_mps,
        fastsim,
        fastsim_as_shipped: as_shipped,
        note,
        tol,
        pass,
    })
}

fn first_line(s: &str) -> String {
    let l = s.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
    let mut out: String = l.trim().chars().take(120).collect();
    if l.trim().chars().count() > 120 {
        out.push('…');
    }
    out
}

/// The fleet's section of `docs/VALIDATION.md`.
pub fn fleet_markdown(r: &FleetReport) -> String {
    let (graded, passed) = r.counts();
    let mut md = String::new();
    md.push_str("\n## The FASTSim fleet, imported\n\n");
    md.push_str(
        "Every FASTSim 3.1.0 resource vehicle (`tests/data/fastsim_fleet/`, written by \
         `Vehicle.to_yaml()`) imported with `evdevs import fastsim` and run as FASTSim runs it \
         (a BEV from `max_soc`; an HEV repeated until charge-sustaining), against FASTSim's own \
         results (`tests/data/fastsim_fleet_reference.json`, from \
         `scripts/fastsim-fleet-reference`). Tolerances: BEV ±1 %, HEV ±3 %, Conv ±2 %. A cycle \
         FASTSim fails on or does not follow (deficit above 0.1 m/s) gets no verdict. \
         `launches` (six launches from rest at 3.5–3.8 m/s²) and `aggressive` are \
         `tests/data/cycles/`.\n\n",
    );
    md.push_str(&format!(
        "**{passed} of {graded} graded fleet checks pass.**\n\n"
    ));
    md.push_str("| vehicle | powertrain | cycle | ours | FASTSim | difference | tolerance | our trace miss | result |\n");
    md.push_str("|---|---|---|---:|---:|---:|---:|---:|---|\n");
    for v in &r.vehicles {
        let pt = v.powertrain.map_or("—", |p| p.fastsim_name());
        if let Some(why) = &v.refused {
            md.push_str(&format!(
                "| {} | — | — | — | — | — | — | — | not imported: {} |\n",
                v.file,
                why.replace('|', "\\|")
            ));
            continue;
        }
        for c in &v.checks {
            let unit = if v.powertrain == Some(Powertrain::Bev) {
                "Wh/km"
            } else {
                "L/100 km"
            };
            let fastsim = c.fastsim.map_or("—".into(), |f| format!("{f:.4}"));
            let diff = c.fastsim.map_or("—".into(), |f| {
                format!("{:+.2}%", 100.0 * (c.ours - f) / f)
            });
            let mut result = match c.pass {
                Some(true) => "pass".to_string(),
                Some(false) => "FAIL".to_string(),
                None => format!("info: {}", c.note.clone().unwrap_or_default()),
            };
            if let Some(s) = c.fastsim_as_shipped {
                result.push_str(&format!(" (FASTSim with its engine thermal model: {s:.4})"));
            }
            md.push_str(&format!(
                "| {} | {pt} | {} | {:.4} {unit} | {fastsim} | {diff} | ±{}% | {:.2} m/s | {} |\n",
                v.file,
                c.cycle,
                c.ours,
                100.0 * c.tol,
                c.ours_trace_miss_mps,
                result.replace('|', "\\|")
            ));
        }
    }
    md.push_str("\nWhat each import leaves out (also in the header of the RON it writes):\n\n");
    for v in r.vehicles.iter().filter(|v| v.refused.is_none()) {
        let thermal = if v.dropped_engine_thermal {
            " (imported with `--drop-engine-thermal`, compared with FASTSim without thermal models)"
        } else {
            ""
        };
        md.push_str(&format!("- **{}**{thermal}:", v.file));
        if v.left_out.is_empty() {
            md.push_str(" nothing.\n");
        } else {
            md.push('\n');
            for l in &v.left_out {
                md.push_str(&format!("  - {l}\n"));
            }
        }
    }
    md
}
