//! `evdevs sweep STUDY.ron …` and `evdevs sweep merge PARTS… --out FILE`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use evdevs::report;
use evdevs::studies::{self, Format, Progress, Shard, Study, Sweep, SweepOptions};

use crate::progress::Bar;
use crate::signals;

/// Run a study (`docs/STUDIES.md`): every point on every cycle, on every core.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    action: Option<SweepAction>,
    /// Study file (RON): topology, cycles, parameters, sampling.
    #[arg(required = true)]
    study: Option<PathBuf>,
    /// The table: one row per (point, cycle).
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only the points whose index is ≡ I−1 (mod N), 1 ≤ I ≤ N (one part of a cluster run).
    #[arg(long, value_name = "I/N", value_parser = Shard::parse)]
    shard: Option<Shard>,
    /// Continue an interrupted sweep from `<out>.partial`.
    #[arg(long)]
    resume: bool,
    /// csv or parquet (default: parquet when --out ends in .parquet, csv otherwise).
    #[arg(long, value_parser = parse_format)]
    format: Option<Format>,
    /// SVG of a metric against the parameters (one: a line per cycle; two: a heat map).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// The metric plotted (default: fuel_l_per_100km if the runs burn fuel, else
    /// battery_wh_per_km).
    #[arg(long, requires = "plot")]
    metric: Option<String>,
    /// The parameters plotted against, 1 or 2 comma-separated paths (default: the study's, if
    /// it has 1 or 2); the others are averaged over.
    #[arg(
        long,
        requires = "plot",
        value_delimiter = ',',
        value_name = "PATH[,PATH]"
    )]
    plot_over: Vec<String>,
}

#[derive(clap::Subcommand)]
enum SweepAction {
    /// Merge the parts of a sharded sweep into the table an unsharded sweep writes.
    Merge {
        /// The parts (CSV or Parquet), in any order.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The merged table.
        #[arg(long)]
        out: PathBuf,
        /// The study: check that its every point is there, with its values.
        #[arg(long)]
        study: Option<PathBuf>,
        /// csv or parquet (default: from the --out extension).
        #[arg(long, value_parser = parse_format)]
        format: Option<Format>,
    },
}

fn parse_format(s: &str) -> Result<Format, String> {
    s.parse()
}

/// `--format`, or the extension of `out`.
fn format_of(format: Option<Format>, out: &Path) -> Format {
    format.unwrap_or_else(|| {
        match out
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
        {
            Some(e) if e == "parquet" || e == "pq" => Format::Parquet,
            _ => Format::Csv,
        }
    })
}

pub fn sweep_cmd(a: SweepArgs) -> Result<()> {
    if let Some(SweepAction::Merge {
        parts,
        out,
        study,
        format,
    }) = a.action
    {
        return merge_cmd(&parts, &out, study.as_deref(), format);
    }
    let (Some(study_path), Some(out)) = (a.study, a.out) else {
        bail!("evdevs sweep STUDY.ron --out FILE: both are needed");
    };
    signals::install();
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: give at least 1 worker thread"),
        Some(j) => j,
        None => SweepOptions::default().jobs,
    };
    let sweep = Sweep::prepare(Study::load(&study_path)?)
        .with_context(|| format!("study {}", study_path.display()))?;
    let over = if a.plot_over.is_empty() {
        sweep.parameters.clone()
    } else {
        a.plot_over.clone()
    };
    let metric = check_plot(&sweep, a.plot.as_deref(), a.metric.as_deref(), &over, &out)?;
    let opts = SweepOptions {
        jobs,
        shard: a.shard.unwrap_or(Shard::ALL),
        resume: a.resume,
        format: format_of(a.format, &out),
    };
    let wall = Instant::now();
    let bar = Bar::new("sweep", "points", opts.shard.len(sweep.study.len()));
    let res = studies::sweep_to_file(
        &sweep,
        &out,
        &opts,
        &|p: Progress| bar.update(p.done, None),
        &|| signals::caught().is_some(),
    );
    bar.finish();
    let outcome = res.with_context(|| format!("sweeping {}", study_path.display()))?;
    if outcome.points > 0 && outcome.resumed == outcome.points {
        crate::outln!(
            "{}: already complete ({} points, {} rows); nothing to run",
            out.display(),
            outcome.points,
            outcome.rows
        )?;
        if let (Some(plot), Some(metric)) = (&a.plot, metric) {
            write_plot(&sweep, &out, opts.format, plot, &metric, &over)?;
        }
        return Ok(());
    }
    let secs = wall.elapsed().as_secs_f64();
    let runs = (outcome.points - outcome.resumed) * sweep.cycle_names().len() as u64;
    crate::outln!(
        "{}: {} points x {} cycles = {} rows ({} not ok){} in {secs:.2} s ({:.0} runs/s) -> {}",
        study_path.display(),
        outcome.points,
        sweep.cycle_names().len(),
        outcome.rows,
        outcome.not_ok,
        if outcome.resumed > 0 {
            format!(", {} points resumed", outcome.resumed)
        } else {
            String::new()
        },
        runs as f64 / secs.max(1e-9),
        out.display()
    )?;
    if let (Some(plot), Some(metric)) = (&a.plot, metric) {
        write_plot(&sweep, &out, opts.format, plot, &metric, &over)?;
    }
    Ok(())
}

/// Checks `--plot` before anything runs: 1 or 2 parameters, a known metric, a writable file
/// that is no input and not the table. Returns the metric (`None` without `--plot`).
fn check_plot(
    sweep: &Sweep,
    plot: Option<&Path>,
    metric: Option<&str>,
    over: &[String],
    out: &Path,
) -> Result<Option<String>> {
    let Some(plot) = plot else { return Ok(None) };
    let n = over.len();
    if !(1..=2).contains(&n) {
        bail!(
            "--plot draws a metric against 1 or 2 parameters; this study has {n}: choose with \
             --plot-over PATH[,PATH] (the others are averaged over)"
        );
    }
    for p in over {
        if !sweep.parameters.contains(p) {
            bail!(
                "--plot-over {p:?}: not a parameter of this study; its parameters are {}",
                sweep.parameters.join(", ")
            );
        }
    }
    let metric = match metric {
        Some(m) => m.to_string(),
        None if sweep.study.charge_sustaining => "fuel_l_per_100km".to_string(),
        None => String::new(),
    };
    if !metric.is_empty() && !sweep.metrics.contains(&metric) {
        let hint = evdevs::devs::did_you_mean(&metric, sweep.metrics.iter().map(String::as_str))
            .map(|h| format!(" (did you mean \"{h}\"?)"))
            .unwrap_or_default();
        bail!("--metric {metric:?}: not a column of this sweep{hint}; the metrics are the summary's numeric keys, e.g. battery_wh_per_km, fuel_l_per_100km, energy_kwh.aero");
    }
    let target = report::OutputTarget::resolve(plot)?;
    target.check_writable()?;
    let out_t = report::OutputTarget::resolve(out)?;
    let inputs = sweep.inputs();
    let named: Vec<(&'static str, &Path)> =
        inputs.iter().map(|p| ("an input", p.as_path())).collect();
    report::check_distinct(&named, &[("--out", &out_t), ("--plot", &target)])?;
    Ok(Some(metric))
}

/// Renders the finished table's plot into `plot`.
fn write_plot(
    sweep: &Sweep,
    out: &Path,
    format: Format,
    plot: &Path,
    metric: &str,
    over: &[String],
) -> Result<()> {
    let mut csv = Vec::new();
    match format {
        Format::Csv => {
            csv = std::fs::read(out).with_context(|| format!("reading {}", out.display()))?;
        }
        Format::Parquet => {
            let f =
                std::fs::File::open(out).with_context(|| format!("reading {}", out.display()))?;
            studies::parquet::parquet_to_csv(f, &mut csv)?;
        }
    }
    let metric = if metric.is_empty() {
        default_metric(&csv)
    } else {
        metric.to_string()
    };
    let title = format!(
        "{}: {metric}",
        sweep
            .study
            .path
            .file_stem()
            .unwrap_or_default()
            .to_string_lossy()
    );
    let svg = studies::plot::render_sweep_svg(&mut csv.as_slice(), over, &metric, &title)
        .with_context(|| format!("plotting {}", plot.display()))?;
    report::write_string_atomic(plot, &svg)?;
    Ok(())
}

/// `fuel_l_per_100km` when an ok row burnt fuel, `battery_wh_per_km` otherwise.
fn default_metric(csv: &[u8]) -> String {
    let mut rd = csv::Reader::from_reader(csv);
    let headers = rd.headers().cloned().unwrap_or_default();
    let col = |n: &str| headers.iter().position(|h| h == n);
    if let (Some(status), Some(fuel)) = (col("status"), col("fuel_l_per_100km")) {
        for r in rd.records().map_while(Result::ok) {
            if r.get(status) == Some("ok")
                && r.get(fuel)
                    .and_then(|f| f.parse::<f64>().ok())
                    .is_some_and(|f| f > 0.0)
            {
                return "fuel_l_per_100km".into();
            }
        }
    }
    "battery_wh_per_km".into()
}

fn merge_cmd(
    parts: &[PathBuf],
    out: &Path,
    study: Option<&Path>,
    format: Option<Format>,
) -> Result<()> {
    let sweep = study
        .map(|s| {
            Study::load(s)
                .map_err(anyhow::Error::from)
                .and_then(|st| Ok(Sweep::prepare(st)?))
        })
        .transpose()?;
    let m = studies::merge(parts, out, format_of(format, out), sweep.as_ref())?;
    crate::outln!(
        "merged {} parts: {} points, {} rows -> {}",
        parts.len(),
        m.points,
        m.rows,
        out.display()
    )?;
    Ok(())
}
