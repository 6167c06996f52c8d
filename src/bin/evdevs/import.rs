//! `evdevs import fastsim VEHICLE.yaml [-o model.ron]`: another tool's vehicle file as an
//! evdevs topology (the library's `evdevs::import`).

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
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

/// Writes `text` to `path` unless a file appears there meanwhile: through a temporary file
/// next to it, linked into place without replacing anything (a device or FIFO is written to).
fn write_new(path: &std::path::Path, text: &str) -> Result<()> {
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
        return Ok(report::write_string_atomic(path, text)?);
    }
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => std::path::Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir).with_context(|| {
        format!(
            "{}: cannot create a file in {}",
            path.display(),
            dir.display()
        )
    })?;
    tmp.write_all(text.as_bytes())
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("{}: cannot write", path.display()))?;
    tmp.persist_noclobber(path).map_err(|e| {
        if e.error.kind() == std::io::ErrorKind::AlreadyExists {
            anyhow::anyhow!("{}: exists; give --force to replace it", path.display())
        } else {
            anyhow::anyhow!("{}: cannot write: {}", path.display(), e.error)
        }
    })?;
    Ok(())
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
            // A regular file is not replaced without --force (a device or FIFO is written to),
            // nor a read-only one with it.
            if let Ok(m) = std::fs::metadata(p) {
                if m.is_file() && !force {
                    bail!("{}: exists; give --force to replace it", p.display());
                }
                if m.is_file() && m.permissions().readonly() {
                    bail!("{}: is read-only; not replaced", p.display());
                }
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
        Some(p) if force => report::write_string_atomic(p, &imported.ron)?,
        Some(p) => write_new(p, &imported.ron)?,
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
