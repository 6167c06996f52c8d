//! `evdevs import fastsim VEHICLE.yaml [-o model.ron]`: another tool's vehicle file as an
//! evdevs topology (the library's `evdevs::import`).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use evdevs::import::fastsim::{self, ImportOptions};
use evdevs::report;

/// `evdevs import …`.
#[derive(Args)]
pub struct ImportArgs {
    #[command(subcommand)]
    pub tool: Tool,
}

/// The tools whose files can be imported.
#[derive(Subcommand)]
pub enum Tool {
    /// A FASTSim 3.1 vehicle (YAML: a BEV, HEV or Conv, as FASTSim's resources and
    /// `Vehicle.to_yaml()` write it) as a commented topology (RON), checked to load.
    Fastsim {
        /// The FASTSim vehicle file (YAML).
        vehicle: PathBuf,
        /// Write the topology here (refused if the file exists, unless --force); default
        /// stdout.
        #[arg(short = 'o', long = "out")]
        out: Option<PathBuf>,
        /// Replace an existing --out file.
        #[arg(long)]
        force: bool,
        /// Import an engine with FASTSim's thermal model as always warm (otherwise refused:
        /// a cold start changes FASTSim's fuel by tens of per cent).
        #[arg(long)]
        drop_engine_thermal: bool,
    },
}

pub fn import_cmd(args: ImportArgs) -> Result<()> {
    let Tool::Fastsim {
        vehicle,
        out,
        force,
        drop_engine_thermal,
    } = args.tool;
    let target = match &out {
        Some(p) => {
            let t = report::OutputTarget::resolve(p)?;
            report::check_distinct(
                &[("the FASTSim vehicle file", vehicle.as_path())],
                &[("--out", &t)],
            )?;
            // A regular file is not replaced without --force (a device or FIFO is written to).
            if std::fs::metadata(p).is_ok_and(|m| m.is_file()) && !force {
                bail!("{}: exists; give --force to replace it", p.display());
            }
            t.check_writable()?;
            Some(p)
        }
        None => None,
    };
    let opts = ImportOptions {
        drop_engine_thermal,
    };
    let imported = fastsim::import_file(&vehicle, &opts)?;
    match target {
        Some(p) => report::write_string_atomic(p, &imported.ron)?,
        None => crate::emit(format_args!("{}", imported.ron))?,
    }
    let mut stderr = std::io::stderr().lock();
    let _ = writeln!(
        stderr,
        "imported {:?} ({}) as topology `{}`{}",
        imported.fastsim_name,
        imported.powertrain.fastsim_name(),
        imported.name,
        out.as_ref()
            .map_or(String::new(), |p| format!(" into {}", p.display()))
    );
    for l in &imported.left_out {
        let _ = writeln!(stderr, "  not expressed: {l}");
    }
    Ok(())
}
