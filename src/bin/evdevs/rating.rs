//! `evdevs perf` and `evdevs label`: the performance tests and the window-sticker label.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use evdevs::report::output::{check_distinct, check_writable, write_string_atomic, OutputTarget};
use evdevs::studies::label::{self, LabelOptions};
use evdevs::studies::perf::{self, Perf, PerfOptions};

/// `evdevs perf` arguments.
#[derive(Args, Debug)]
pub struct PerfArgs {
    /// Topology file (RON).
    pub topology: PathBuf,
    /// Print one JSON object (null where a figure is not reached, with `reasons`).
    #[arg(long)]
    pub json: bool,
    /// Write an SVG of speed against time at full pedal, the milestones marked.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Duration of each held-speed test (top speed, gradeability) [s], 10 to 300.
    #[arg(long, default_value_t = perf::HOLD_S, allow_hyphen_values = true)]
    pub hold: f64,
}

/// `evdevs label` arguments.
#[derive(Args, Debug)]
pub struct LabelArgs {
    /// Topology file (RON).
    pub topology: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Model year, for the EPA adjustment coefficients (2008 before 2017, else 2017); default:
    /// the topology's `model_year`, else 2017 (as FASTSim when the year is unknown).
    #[arg(long)]
    pub model_year: Option<u32>,
}

/// The unit of a perf key, for the human table.
fn unit(key: &str) -> &'static str {
    if key.ends_with("_pct") || key.contains("_pct_") {
        "%"
    } else if key.ends_with("_mps2") {
        "m/s²"
    } else if key.ends_with("_kmh") {
        "km/h"
    } else if key.ends_with("_m") {
        "m"
    } else {
        "s"
    }
}

fn print_perf(p: &Perf) -> Result<()> {
    crate::outln!("performance of {} (level road, initial SOC)", p.topology)?;
    for f in &p.figures {
        match (f.value, &f.reason) {
            (Some(v), None) => crate::outln!("  {:<28} {:>10.3} {}", f.key, v, unit(f.key))?,
            (Some(v), Some(r)) => {
                crate::outln!("  {:<28} {:>10.3} {}  ({r})", f.key, v, unit(f.key))?
            }
            (None, r) => crate::outln!(
                "  {:<28} {:>10}    not reached: {}",
                f.key,
                "-",
                r.as_deref().unwrap_or("")
            )?,
        }
    }
    crate::outln!("  ({} simulated runs)", p.runs)?;
    Ok(())
}

pub fn perf_cmd(a: &PerfArgs) -> Result<()> {
    let (lo, hi) = (perf::HOLD_RATE_WINDOW_S, perf::ACCEL_MAX_S);
    if !(a.hold.is_finite() && (lo..=hi).contains(&a.hold)) {
        anyhow::bail!("--hold {}: must be between {lo} and {hi} s", a.hold);
    }
    if let Some(plot) = &a.plot {
        let target = OutputTarget::resolve(plot)?;
        check_distinct(
            &[("the topology", a.topology.as_path())],
            &[("--plot", &target)],
        )?;
        check_writable(plot)?;
    }
    let opts = PerfOptions { hold_s: a.hold };
    let p = perf::perf_file(&a.topology, &opts)?;
    if let Some(plot) = &a.plot {
        let svg = perf::render_accel_svg(&p)?;
        write_string_atomic(plot, &svg).with_context(|| format!("writing {}", plot.display()))?;
    }
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&p.to_json())?)?;
    } else {
        print_perf(&p)?;
    }
    Ok(())
}

pub fn label_cmd(a: &LabelArgs) -> Result<()> {
    let opts = LabelOptions {
        model_year: a.model_year,
        ..LabelOptions::default()
    };
    let l = label::label_file(&a.topology, &opts)?;
    if a.json {
        crate::outln!("{}", serde_json::to_string_pretty(&l.to_json())?)?;
    } else {
        crate::outln!("{}", l.to_text())?;
    }
    Ok(())
}
