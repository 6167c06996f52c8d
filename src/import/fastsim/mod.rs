//! `evdevs import fastsim`: a FASTSim 3.1 vehicle file (YAML, as FASTSim's resources and
//! `Vehicle.to_yaml()` write it) turned into a readable evdevs topology (RON).
//!
//! The RON is the same kind of file as the bundled `models/bev_bolt.ron`: every number is
//! commented with the FASTSim field it came from, each FASTSim convention is named where it
//! applies, and a header lists what FASTSim models but evdevs does not express (cabin and HVAC
//! thermal models, engine warm-up, …). A FASTSim feature that would change the result and has
//! no evdevs counterpart (a PHEV, a start-stop controller, deceleration fuel cut-off, …) is an
//! [`ImportError::Unsupported`] at its line, never a silent approximation. What the importer
//! writes is loaded and built before it is returned, so an import that succeeds runs.
//!
//! ```
//! use std::path::Path;
//!
//! let yaml = std::fs::read_to_string("tests/data/fastsim_fleet/2020_Chevrolet_Bolt_EV_thrml.yaml")?;
//! let opts = evdevs::import::fastsim::ImportOptions::default();
//! let imported = evdevs::import::fastsim::import_str(&yaml, Path::new("bolt.yaml"), &opts)?;
//! assert_eq!(imported.powertrain, evdevs::import::fastsim::Powertrain::Bev);
//! assert!(imported.ron.contains("max_power_w: 149139.974"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod convert;
mod error;
mod locate;
mod schema;
mod write;

use std::path::Path;

pub use error::ImportError;

/// FASTSim's default HEV charge-sustaining criterion (`sim_params.res_per_fuel_lim`): |net
/// battery energy| below this fraction of the fuel energy. It is the tolerance of `evdevs run
/// --charge-sustaining` (`run::SOC_BALANCE_TOL`, a layer above; `tests/import.rs` checks they
/// agree); an import with another value is refused.
pub const FASTSIM_RES_PER_FUEL_LIM: f64 = 0.005;

/// The powertrain of an imported vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Powertrain {
    /// Battery-electric (FASTSim `BEV`).
    Bev,
    /// Hybrid (FASTSim `HEV`), parallel through the wheels, FASTSim's RGWDB control.
    Hev,
    /// Engine only (FASTSim `Conv`).
    Conv,
}

impl Powertrain {
    /// FASTSim's name of the powertrain: `BEV`, `HEV` or `Conv`.
    pub fn fastsim_name(self) -> &'static str {
        match self {
            Powertrain::Bev => "BEV",
            Powertrain::Hev => "HEV",
            Powertrain::Conv => "Conv",
        }
    }
}

/// An imported vehicle.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The topology, as RON text with comments.
    pub ron: String,
    /// The topology's name (from FASTSim's `name`, lower case with `_`).
    pub name: String,
    /// FASTSim's `name`.
    pub fastsim_name: String,
    /// The powertrain.
    pub powertrain: Powertrain,
    /// The initial SOC FASTSim starts this vehicle at (`max_soc` for a BEV, the middle of the
    /// SOC window for an HEV), which the topology's battery also starts at; `None` without a
    /// battery.
    pub initial_soc: Option<f64>,
    /// What FASTSim models that the topology does not, one sentence each (also in the RON's
    /// header).
    pub left_out: Vec<String>,
}

/// How to import.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImportOptions {
    /// Import a vehicle whose engine has FASTSim's thermal model (`fc.thrml:
    /// FuelConverterThermal`) as if it had none: the engine at its warm efficiency from the
    /// start. Without this the import is refused, because a cold start changes FASTSim's fuel
    /// by tens of per cent (the 2021 Sonata Hybrid: +65 % on UDDS).
    pub drop_engine_thermal: bool,
}

/// Import the FASTSim vehicle file at `path`.
pub fn import_file(path: &Path, opts: &ImportOptions) -> Result<Imported, ImportError> {
    let bytes = crate::text::read_input(path).map_err(|error| ImportError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let text = match crate::text::utf8(&bytes) {
        Ok(t) => t,
        Err((offset, line, col)) => {
            return Err(ImportError::Syntax {
                path: path.to_path_buf(),
                line,
                col,
                message: format!("invalid UTF-8 (byte offset {offset})"),
            })
        }
    };
    import_str(text, path, opts)
}

/// Import FASTSim vehicle YAML `text`; `path` names it in errors and in the RON's header.
pub fn import_str(text: &str, path: &Path, opts: &ImportOptions) -> Result<Imported, ImportError> {
    // FASTSim writes an enum as a one-key map (`pt_type: {BEV: …}`), not as a YAML tag.
    let de = serde_norway::Deserializer::from_str(text);
    let vehicle: schema::Vehicle = serde_norway::with::singleton_map_recursive::deserialize(de)
        .map_err(|e| {
            let (line, col) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
            let mut message = e.to_string();
            // The location is given once, in front.
            if let Some(i) = message.rfind(" at line ") {
                message.truncate(i);
            }
            ImportError::Syntax {
                path: path.to_path_buf(),
                line,
                col,
                message,
            }
        })?;
    let imported = convert::convert(&vehicle, text, path, opts)?;
    check_loads(&imported.ron, path)?;
    Ok(imported)
}

/// Parse and build the written topology on UDDS, as `evdevs run` would. A refusal is
/// reported against the FASTSim field the value came from (the comment of the RON line).
fn check_loads(ron: &str, path: &Path) -> Result<(), ImportError> {
    use crate::topology::TopologyError;
    let rejected = |e: TopologyError| {
        let (field, message) = match &e {
            TopologyError::Syntax { line, message, .. } => (origin(ron, *line), message.clone()),
            other => ("the imported model".to_string(), other.to_string()),
        };
        ImportError::Rejected {
            path: path.to_path_buf(),
            field,
            message,
        }
    };
    let ron_path = path.with_extension("ron");
    let file = crate::topology::parse_str(ron, &ron_path).map_err(rejected)?;
    // The bundled UDDS always parses (tests/models.rs); the Drivers need a cycle to build.
    let cycle = crate::cycle::DriveCycle::bundled("udds").ok();
    let opts = crate::topology::LoadOptions {
        cycle,
        ..Default::default()
    };
    crate::topology::build(file, &ron_path, &opts).map_err(rejected)?;
    Ok(())
}

/// `fc.eff_interp_from_pwr_out (engine.efficiency)`: the FASTSim field in the comment of the
/// RON text's 1-based `line` and the component and parameter it is in.
fn origin(ron: &str, line: usize) -> String {
    let lines: Vec<&str> = ron.lines().collect();
    let Some(text) = line.checked_sub(1).and_then(|i| lines.get(i)) else {
        return "the imported model".into();
    };
    let param = text.trim_start().split(':').next().unwrap_or("").trim();
    let component = lines[..line - 1]
        .iter()
        .rev()
        .find_map(|l| l.trim_start().strip_prefix("(\"")?.split('"').next());
    let place = match component {
        Some(c) if !param.is_empty() => format!("{c}.{param}"),
        Some(c) => c.to_string(),
        None => "the imported model".into(),
    };
    match text.split_once("// ") {
        Some((_, fastsim)) => format!("{} ({place})", fastsim.trim()),
        None => place,
    }
}
