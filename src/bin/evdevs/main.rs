//! The `evdevs` command-line tool: thin glue over the library.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};

mod bench;
mod import;
mod optimize;
mod optimum;
mod pareto;
mod progress;
mod rating;
mod signals;
mod sweep;
mod validate;

use evdevs::cycle::DriveCycle;
use evdevs::devstone;
use evdevs::report;
use evdevs::run::{self as runner, RunOptions};
use evdevs::topology::{self, EventScript, LoadOptions};

/// Parallel-DEVS simulation of electric and hybrid vehicle powertrains.
#[derive(Parser)]
#[command(name = "evdevs", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a powertrain topology over a drive cycle.
    Run(RunArgs),
    /// Validate a topology and print its flattened model tree.
    Check {
        /// Topology file (RON).
        topology: PathBuf,
        /// Drive cycle used to build Driver blocks (default: udds).
        #[arg(long)]
        cycle: Option<String>,
        /// Event script (RON) to check against the topology: targets, value types, ranges.
        #[arg(long)]
        events: Option<PathBuf>,
    },
    /// Import another tool's vehicle file as a topology: `evdevs import fastsim VEHICLE.yaml`.
    Import(import::ImportArgs),
    /// Run the bundled FASTSim vehicles and regenerate docs/VALIDATION.md (exit 1 if a check fails).
    Validate {
        /// Directory with bev_bolt.ron, hev_prius.ron and conv_fusion.ron.
        #[arg(long, default_value = "models")]
        models: PathBuf,
        /// Directory with fastsim_reference.json and fastsim_bolt_udds_series.csv.
        #[arg(long, default_value = "tests/data")]
        data: PathBuf,
        /// Where VALIDATION.md and img/ are written.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
    },
    /// Time whole runs of a topology on a cycle (build + simulate, 1 s series), N times in one process.
    Bench {
        /// Topology file (RON).
        topology: PathBuf,
        /// Drive cycle: bundled name or CSV path.
        #[arg(long, default_value = "udds")]
        cycle: String,
        /// Number of runs.
        #[arg(long, default_value_t = 20)]
        runs: usize,
        /// Time-series period recorded in each run [s].
        #[arg(long, default_value_t = 1.0)]
        sample: f64,
    },
    /// Print the flattened model as a Graphviz DOT graph (edges labelled with ports).
    Graph {
        /// Topology file (RON).
        topology: PathBuf,
        /// Write the DOT text here instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a study: a topology over a grid or Latin hypercube of parameter values, every point
    /// on every cycle, on every core (`evdevs sweep merge` joins the parts of a sharded run).
    Sweep(sweep::SweepArgs),
    /// Performance tests at full pedal: 0-60 mph and other times, top speed, gradeability,
    /// launch grade (null where not reached).
    Perf(rating::PerfArgs),
    /// The EPA window-sticker label as FASTSim 3.1 computes it (UDDS and HWFET, adjusted,
    /// combined, range, 0-60 mph).
    Label(rating::LabelArgs),
    /// The dynamic-programming optimum of a hybrid's fuel on a cycle (charge-sustaining), its
    /// replay through the forward model, and other topologies compared with it.
    Optimum(optimum::OptimumArgs),
    /// Find the ECMS equivalence factor that makes a run on a cycle charge-sustaining.
    TuneEcms(optimum::TuneArgs),
    /// The non-dominated (Pareto) rows of a sweep's table for the objectives given.
    Pareto(pareto::ParetoArgs),
    /// Design optimisation: a topology's variables searched for the best objective under
    /// constraints (particle swarm, Nelder-Mead, simulated annealing or a Latin hypercube).
    Optimize(optimize::OptimizeArgs),
    /// Run the DEVStone kernel benchmark (zero transition delays).
    Devstone {
        /// Variant: li, hi, ho or homod.
        #[arg(long, value_parser = parse_kind)]
        kind: devstone::Kind,
        /// Depth d >= 1 (levels of nesting).
        #[arg(long)]
        depth: usize,
        /// Width w >= 2.
        #[arg(long)]
        width: usize,
        /// Print one JSON object as the last line of stdout.
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::Args)]
struct RunArgs {
    /// Topology file (RON), e.g. models/bev_bolt.ron.
    topology: PathBuf,
    /// Drive cycle: a bundled name (udds, hwfet) or a CSV path `time_s,speed_mps[,grade]`.
    #[arg(long)]
    cycle: Option<String>,
    /// Event script (RON): timed and distance-triggered events.
    #[arg(long)]
    events: Option<PathBuf>,
    /// Stop time [s] (default: the end of the cycle).
    #[arg(long)]
    until: Option<f64>,
    /// Time-series CSV output.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Time-series period [s].
    #[arg(long, default_value_t = 1.0)]
    sample: f64,
    /// Summary JSON output (without it, a human summary is printed).
    #[arg(long)]
    summary: Option<PathBuf>,
    /// SVG plot: speed vs target, SOC, power by source, fuel.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write every kernel message and transition as JSON lines.
    #[arg(long)]
    trace_json: Option<PathBuf>,
    /// Run and write the outputs even if the energy ledger does not close within 1e-6
    /// (relative), or a --charge-sustaining run does not converge; either is then a warning
    /// on stderr instead of an error.
    #[arg(long)]
    allow_unbalanced: bool,
    /// Repeat the cycle from the last final SOC until the battery is charge-sustaining
    /// (FASTSim's rule: |net battery chemical energy| < 0.5 % of the fuel energy, at most 20
    /// repetitions); the figures and outputs are the last repetition's. A run that does not
    /// converge is an error unless --allow-unbalanced; a battery without fuel is refused.
    #[arg(long)]
    charge_sustaining: bool,
    /// Override a parameter: `component[.sub…].field[.field…]=VALUE`, VALUE a RON expression
    /// (`--set wheels.road_load.mass_kg=1800.0`); repeatable, applied in order.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Make any warning (a battery at its SOC floor, demand left unserved, an empty fuel tank,
    /// an energy imbalance allowed by --allow-unbalanced) an error: exit 1, no outputs written.
    #[arg(long)]
    strict: bool,
    /// Accept a block's `h_max_s` or `sample_period_s` below 3.6e-5 s (more than 1e8 steps
    /// per simulated hour), which is otherwise refused at load.
    #[arg(long)]
    allow_slow: bool,
}

/// Standard output was closed by its reader (`evdevs check x.ron | head -1`): not an error,
/// the command stops quietly.
#[derive(Debug, thiserror::Error)]
#[error("standard output closed")]
struct StdoutClosed;

/// Writes to standard output. A closed pipe is [`StdoutClosed`] (never a panic, as `println!`
/// would); other write errors are errors.
pub(crate) fn emit(args: std::fmt::Arguments<'_>) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        r => r.context("cannot write to standard output"),
    }
}

/// `println!` through [`emit`].
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::emit(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// Whether log output on stderr may use colours: stderr is a terminal and `NO_COLOR` is
/// unset or empty (<https://no-color.org>).
fn stderr_colours() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").map_or(true, |v| v.is_empty())
}

fn parse_kind(s: &str) -> Result<devstone::Kind, String> {
    s.parse()
        .map_err(|e: devstone::DevstoneError| e.to_string())
}

/// Logs to stderr filtered by `RUST_LOG`; with `trace_json`, also every kernel event as JSON
/// lines into that file.
fn init_tracing(trace_json: Option<std::fs::File>) {
    use tracing_subscriber::prelude::*;
    use tracing_subscriber::{filter::Targets, EnvFilter};
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(stderr_colours())
        .with_target(true)
        .with_filter(filter);
    let json = trace_json.map(|f| {
        tracing_subscriber::fmt::layer()
            .json()
            .with_ansi(false)
            .with_writer(std::sync::Mutex::new(f))
            .with_filter(Targets::new().with_target("evdevs::devs", tracing::Level::TRACE))
    });
    tracing_subscriber::registry()
        .with(stderr)
        .with(json)
        .init();
}

pub(crate) use evdevs::cycle::models_dir;

pub(crate) fn resolve_cycle(name: &str, topology: &Path) -> Result<DriveCycle> {
    Ok(DriveCycle::resolve(name, Some(&models_dir(topology)))?)
}

/// The series sink of `evdevs run`: the CSV streamed into a spool file (with `--out`), the
/// columns the plot reads kept in memory (with `--plot`; 8 bytes per kept column per sample),
/// and a check of the signal flag at every sample, which stops the run when one arrived.
struct CliSink {
    csv: Option<report::CsvSink>,
    plot: Option<PlotKeep>,
}

/// The plot's columns of the series: their indices in the run's row, and the copy.
struct PlotKeep {
    keep: Vec<usize>,
    series: report::Series,
    row: Vec<f64>,
}

impl report::SeriesSink for CliSink {
    fn begin(&mut self, columns: &[String]) -> Result<(), report::ReportError> {
        if let Some(csv) = &mut self.csv {
            csv.begin(columns)?;
        }
        if let Some(p) = &mut self.plot {
            p.keep = (0..columns.len())
                .filter(|&i| i == 0 || report::PlotSpec::uses_column(&columns[i]))
                .collect();
            let names: Vec<String> = p.keep.iter().map(|&i| columns[i].clone()).collect();
            p.series.begin(&names)?;
        }
        Ok(())
    }

    fn push_row(&mut self, row: &[f64]) -> Result<(), report::ReportError> {
        if signals::caught().is_some() {
            return Err(report::ReportError::Interrupted);
        }
        if let Some(csv) = &mut self.csv {
            csv.push_row(row)?;
        }
        if let Some(p) = &mut self.plot {
            p.row.clear();
            p.row.extend(
                p.keep
                    .iter()
                    .map(|&i| row.get(i).copied().unwrap_or(f64::NAN)),
            );
            p.series.push_row(&p.row)?;
        }
        Ok(())
    }

    fn finish(&mut self, rescale: Option<report::Rescale>) -> Result<(), report::ReportError> {
        if let Some(csv) = &mut self.csv {
            csv.finish(rescale)?;
        }
        if let Some(p) = &mut self.plot {
            let kept = rescale.and_then(|r| {
                p.keep
                    .iter()
                    .position(|&i| i == r.column)
                    .map(|column| report::Rescale { column, ..r })
            });
            p.series.finish(kept)?;
        }
        Ok(())
    }
}

/// A writer that fails once a signal has arrived, so that staging a large output stops too.
struct Cancellable<'a>(&'a mut dyn std::io::Write);

impl std::io::Write for Cancellable<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if signals::caught().is_some() {
            // Not ErrorKind::Interrupted: write_all would retry it.
            return Err(std::io::Error::other("interrupted"));
        }
        self.0.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.0.flush()
    }
}

/// The trace of `--trace-json`: its resolved destination and the unlinked spool the tracing
/// layer writes into while the run goes on.
struct TraceSpool {
    target: report::OutputTarget,
    spool: std::fs::File,
}

/// The `--out`, `--summary`, `--plot` and `--trace-json` targets, resolved (symlinks
/// followed) and checked writable before simulating, so a bad path fails fast.
fn resolve_outputs(
    a: &RunArgs,
    trace: &Option<TraceSpool>,
) -> Result<Vec<(&'static str, report::OutputTarget)>> {
    let mut outputs = Vec::new();
    for (option, p) in [
        ("--out", &a.out),
        ("--summary", &a.summary),
        ("--plot", &a.plot),
    ] {
        if let Some(p) = p {
            let t = report::OutputTarget::resolve(p)?;
            t.check_writable()?;
            outputs.push((option, t));
        }
    }
    if let Some(t) = trace {
        t.target.check_writable()?;
        outputs.push(("--trace-json", t.target.clone()));
    }
    Ok(outputs)
}

/// No output may be an input of the run (the topology and every file it includes, the event
/// script, the cycle file) or another output.
fn check_outputs_spare_inputs(
    a: &RunArgs,
    model: &topology::Model,
    outputs: &[(&'static str, report::OutputTarget)],
) -> Result<()> {
    let mut inputs: Vec<(&'static str, PathBuf)> = vec![("the topology file", a.topology.clone())];
    inputs.extend(
        model
            .files
            .iter()
            .skip(1)
            .map(|f| ("a sub-topology file it includes", f.clone())),
    );
    if let Some(e) = &a.events {
        inputs.push(("the event script", e.clone()));
    }
    if let Some(p) = a
        .cycle
        .as_deref()
        .and_then(|c| DriveCycle::resolve_path(c, Some(&models_dir(&a.topology))))
    {
        inputs.push(("the drive cycle file", p));
    }
    let inputs: Vec<(&'static str, &Path)> =
        inputs.iter().map(|(w, p)| (*w, p.as_path())).collect();
    let targets: Vec<(&'static str, &report::OutputTarget)> =
        outputs.iter().map(|(o, t)| (*o, t)).collect();
    report::check_distinct(&inputs, &targets)?;
    Ok(())
}

/// Prints the run's warnings (and an imbalance let through) on stderr; with `--strict` any of
/// them is an error, before an output is written.
fn report_warnings(a: &RunArgs, res: &runner::RunTotals) -> Result<()> {
    let warnings = res.warning_messages();
    for w in &warnings {
        let _ = writeln!(std::io::stderr(), "warning: {}: {w}", a.topology.display());
    }
    if a.strict && !warnings.is_empty() {
        bail!(
            "{}: --strict: the run has {} warning{} (see above); no outputs written",
            a.topology.display(),
            warnings.len(),
            if warnings.len() == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

/// Stages every output, then commits them together. A second signal meanwhile lets the first
/// one's unwinding remove the staged files.
fn commit_outputs(
    outputs: &[(&'static str, report::OutputTarget)],
    sink: &mut CliSink,
    trace: Option<TraceSpool>,
    res: &runner::RunTotals,
) -> Result<()> {
    let target_of = |option: &str| outputs.iter().find(|(o, _)| *o == option).map(|(_, t)| t);
    let _staging = signals::Staging::enter();
    let mut batch = report::OutputBatch::new();
    if let (Some(t), Some(csv)) = (target_of("--out"), sink.csv.take()) {
        batch.stage(t, |w| csv.write_to(&mut Cancellable(w)))?;
    }
    if let (Some(t), Some(p)) = (target_of("--plot"), &sink.plot) {
        let title = format!("{} on {}", res.summary.topology, res.summary.cycle);
        let svg = report::render_svg_string(&runner::plot_spec(&p.series, &res.quantities, &title))
            .map_err(|e| match e {
                report::ReportError::Plot { msg, .. } => report::ReportError::Plot {
                    path: Some(t.given.clone()),
                    msg,
                },
                e => e,
            })?;
        batch.stage(t, |w| Cancellable(w).write_all(svg.as_bytes()))?;
    }
    if let Some(mut t) = trace {
        batch.stage(&t.target, |w| {
            report::copy_spool(&mut t.spool, &mut Cancellable(w))
        })?;
    }
    if let Some(t) = target_of("--summary") {
        let mut json = res.summary.to_json_pretty()?;
        json.push('\n');
        batch.stage(t, |w| Cancellable(w).write_all(json.as_bytes()))?;
    }
    if signals::caught().is_some() {
        return Err(report::ReportError::Interrupted.into());
    }
    batch.commit()?;
    Ok(())
}

fn run_cmd(a: RunArgs, trace: Option<TraceSpool>) -> Result<()> {
    signals::install();
    let outputs = resolve_outputs(&a, &trace)?;
    let cycle = a
        .cycle
        .as_deref()
        .map(|c| resolve_cycle(c, &a.topology))
        .transpose()?;
    let events = a.events.as_deref().map(EventScript::load).transpose()?;
    let opts = LoadOptions {
        cycle,
        events,
        allow_slow: a.allow_slow,
        ..LoadOptions::default()
    };
    let file = parse_with_sets(&a.topology, &opts, &a.set)?;
    // A charge-sustaining run builds each repetition from the file; this first build only
    // checks the outputs against the files it reads.
    let kept = a.charge_sustaining.then(|| file.clone());
    let model = topology::build(file, &a.topology, &opts)?;
    check_outputs_spare_inputs(&a, &model, &outputs)?;
    let job = match kept {
        Some(file) => {
            drop(model);
            Job::Sustain(Box::new(file), Box::new(opts))
        }
        None => {
            // The model holds its own copy of the cycle and the script.
            drop(opts);
            Job::Once(Box::new(model))
        }
    };
    let mut sink = CliSink {
        csv: match outputs.iter().find(|(o, _)| *o == "--out") {
            Some((_, t)) => Some(report::CsvSink::new(t.spool()?)),
            None => None,
        },
        plot: a.plot.as_ref().map(|_| PlotKeep {
            keep: Vec::new(),
            series: report::Series::default(),
            row: Vec::new(),
        }),
    };
    let res = simulate(&a, job, &mut sink)
        .with_context(|| format!("running {}", a.topology.display()))?;
    report_warnings(&a, &res)?;
    commit_outputs(&outputs, &mut sink, trace, &res)?;
    if a.summary.is_none() {
        emit(format_args!("{}", res.summary.human_table()))?;
    }
    Ok(())
}

/// What `evdevs run` simulates: a built model once, or a parsed file charge-sustaining (each
/// repetition built from it with these load options).
enum Job {
    Once(Box<topology::Model>),
    Sustain(Box<topology::TopologyFile>, Box<LoadOptions>),
}

/// Runs `job` into `sink`, with a progress bar when stderr is a terminal (showing the
/// repetition of a charge-sustaining run, each of which starts again at 0 s).
fn simulate(a: &RunArgs, job: Job, sink: &mut CliSink) -> Result<runner::RunTotals> {
    let run_opts = RunOptions {
        until_s: a.until,
        sample_s: a.sample,
        allow_unbalanced: a.allow_unbalanced,
    };
    let bar = progress_bar();
    let mut repetition = 0;
    let sustaining = matches!(job, Job::Sustain(..));
    let progress = |p: runner::Progress| {
        if let Some(b) = &bar {
            if sustaining && p.simulated_s == 0.0 {
                repetition += 1;
                b.set_message(format!("(repetition {repetition})"));
            }
            b.set_length((p.end_s * 10.0) as u64);
            b.set_position((p.simulated_s * 10.0) as u64);
        }
    };
    let res = match job {
        Job::Once(mut model) => runner::run_with_sink(&mut model, &run_opts, sink, progress)
            .map_err(anyhow::Error::from),
        Job::Sustain(file, opts) => runner::run_charge_sustaining(
            &file,
            &a.topology,
            &opts,
            &run_opts,
            &runner::SustainRule::default(),
            sink,
            progress,
        )
        .map(|s| s.totals)
        .map_err(anyhow::Error::from),
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    res
}

/// A progress bar on stderr, when it is a terminal.
fn progress_bar() -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} simulated {msg} [{bar:40}] {percent}% ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}

fn validate_cmd(models: &Path, data: &Path, out: &Path) -> Result<()> {
    let cycles = [
        DriveCycle::bundled("udds")?,
        DriveCycle::bundled("hwfet")?,
        validate::aggressive_cycle()?,
    ];
    let r = validate::validate(
        models,
        &data.join("fastsim_reference.json"),
        &data.join("fastsim_bolt_udds_series.csv"),
        &data.join("fastsim_label_reference.json"),
        &cycles,
    )?;
    let fleet_cycles = [
        DriveCycle::bundled("udds")?,
        DriveCycle::bundled("hwfet")?,
        DriveCycle::from_path(data.join("cycles/launches.csv"))?,
        DriveCycle::from_path(data.join("cycles/aggressive.csv"))?,
    ];
    let fleet = validate::validate_fleet(
        &data.join("fastsim_fleet"),
        &data.join("fastsim_fleet_reference.json"),
        &fleet_cycles,
    )?;
    validate::write_docs(&r, &fleet, out)?;
    for (run, check, pass) in r.verdicts() {
        let reference = check
            .reference
            .map_or("-".to_string(), |x| format!("{x:.6}"));
        outln!(
            "model={} cycle={} quantity={} ours={:.6} fastsim={reference} unit={} result={}",
            run.model,
            run.cycle,
            check.quantity.replace(' ', "_"),
            check.ours,
            check.unit,
            if pass { "pass" } else { "FAIL" }
        )?;
    }
    for (model, check, pass) in r.label_verdicts() {
        outln!(
            "model={model} label={} ours={:.6} fastsim={:.6} unit={} result={}",
            check.quantity,
            check.ours,
            check.reference.unwrap_or(f64::NAN),
            check.unit,
            if pass { "pass" } else { "FAIL" }
        )?;
    }
    for v in &fleet.vehicles {
        if let Some(why) = &v.refused {
            outln!("fleet={} result=not_imported reason={why:?}", v.file)?;
        }
        for c in &v.checks {
            outln!(
                "fleet={} cycle={} ours={:.6} fastsim={} result={}",
                v.file,
                c.cycle,
                c.ours,
                c.fastsim.map_or("-".to_string(), |x| format!("{x:.6}")),
                c.pass.map_or("info", |p| if p { "pass" } else { "FAIL" })
            )?;
        }
    }
    outln!("wrote {}", out.join("VALIDATION.md").display())?;
    let (graded, passed) = fleet.counts();
    if !r.all_pass() || passed < graded {
        bail!(
            "validation: some checks failed (see {})",
            out.join("VALIDATION.md").display()
        );
    }
    Ok(())
}

fn bench_cmd(topology: &Path, cycle: &str, runs: usize, sample: f64) -> Result<()> {
    let cycle = resolve_cycle(cycle, topology)?;
    let r = bench::bench(topology, &cycle, runs, sample)
        .with_context(|| format!("benchmarking {}", topology.display()))?;
    outln!("topology={} cycle={} {r}", topology.display(), cycle.name())?;
    Ok(())
}

/// Parses `path` and applies the `--set PATH=VALUE` overrides to the parsed file (each
/// checked against the block's parameters: an unknown field gets a did-you-mean, a value out
/// of range names the key; [`topology::apply_all`]).
fn parse_with_sets(
    path: &Path,
    opts: &LoadOptions,
    sets: &[String],
) -> Result<topology::TopologyFile> {
    let mut file = topology::parse_file_with(path, &opts.registry)?;
    let mut set = Vec::with_capacity(sets.len());
    for s in sets {
        let Some((key, value)) = s.split_once('=') else {
            bail!("--set {s:?}: expected PATH=VALUE, e.g. --set battery.initial_soc=0.8");
        };
        set.push(topology::Override::new(key.trim(), value.trim()));
    }
    topology::apply_all(&mut file, &set)
        .map_err(|(i, e)| anyhow::anyhow!("{}: --set {}: {e}", path.display(), sets[i]))?;
    Ok(file)
}

/// A topology loaded to be inspected (`check`, `graph`): its Driver needs a cycle, `udds`
/// unless another is given.
fn load_for_inspection(
    path: &Path,
    cycle: Option<&str>,
    events: Option<&Path>,
) -> Result<topology::Model> {
    let cycle = match cycle {
        Some(c) => resolve_cycle(c, path)?,
        None => DriveCycle::bundled("udds")?,
    };
    let events = events.map(EventScript::load).transpose()?;
    let opts = LoadOptions {
        cycle: Some(cycle),
        events,
        ..LoadOptions::default()
    };
    Ok(topology::load(path, &opts)?)
}

fn check_cmd(path: &Path, cycle: Option<&str>, events: Option<&Path>) -> Result<()> {
    let model = load_for_inspection(path, cycle, events)?;
    let sim = &model.sim;
    outln!("{}: ok, {} blocks", path.display(), model.blocks.len())?;
    for c in sim.coupled_paths() {
        outln!("coupled {c}")?;
    }
    for b in &model.blocks {
        outln!("  {} [{}]", b.path, b.kind)?;
        for (port, to) in sim.routes_of(b.id) {
            if to.is_empty() {
                outln!("    {port} -> (unconnected)")?;
            } else {
                outln!("    {port} -> {}", to.join(", "))?;
            }
        }
    }
    Ok(())
}

fn graph_cmd(path: &Path, out: Option<&Path>) -> Result<()> {
    let model = load_for_inspection(path, None, None)?;
    let dot = dot_graph(&model);
    match out {
        Some(p) => {
            // Never over the topology or a file it includes.
            let target = report::OutputTarget::resolve(p)?;
            let inputs: Vec<(&'static str, &Path)> = model
                .files
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let what = if i == 0 {
                        "the topology file"
                    } else {
                        "a sub-topology file it includes"
                    };
                    (what, f.as_path())
                })
                .collect();
            report::check_distinct(&inputs, &[("--out", &target)])?;
            report::write_string_atomic(p, &dot)?
        }
        None => emit(format_args!("{dot}"))?,
    }
    Ok(())
}

/// `s` as a DOT string, quoted: `"` and `\` escaped (a name may hold either).
fn dot_quote(s: &str) -> String {
    let mut q = String::with_capacity(s.len() + 2);
    q.push('"');
    for c in s.chars() {
        match c {
            '"' | '\\' => {
                q.push('\\');
                q.push(c);
            }
            '\n' => q.push_str("\\n"),
            c => q.push(c),
        }
    }
    q.push('"');
    q
}

/// The model as a Graphviz DOT graph: one node per block, one `subgraph cluster_…` per
/// sub-topology (nested as the sub-topologies are, labelled with the component name), one
/// edge per route, labelled with the ports.
fn dot_graph(model: &topology::Model) -> String {
    use std::fmt::Write as _;
    let sim = &model.sim;
    let coupled = sim.coupled_paths();
    let parent = |p: &str| p.rsplit_once('.').map(|(a, _)| a.to_string());
    let mut dot = String::from("digraph evdevs {\n  rankdir=LR;\n  node [shape=box];\n");
    // Depth first from the root: the clusters of each coupled model, then its blocks.
    fn cluster(
        dot: &mut String,
        at: &str,
        depth: usize,
        coupled: &[String],
        model: &topology::Model,
        parent: &dyn Fn(&str) -> Option<String>,
    ) {
        let pad = "  ".repeat(depth + 1);
        for c in coupled.iter().filter(|c| parent(c).as_deref() == Some(at)) {
            let name = c.rsplit('.').next().unwrap_or(c);
            let _ = writeln!(
                dot,
                "{pad}subgraph {} {{\n{pad}  label={};",
                dot_quote(&format!("cluster_{c}")),
                dot_quote(name)
            );
            cluster(dot, c, depth + 1, coupled, model, parent);
            let _ = writeln!(dot, "{pad}}}");
        }
        for b in model
            .blocks
            .iter()
            .filter(|b| parent(&b.path).as_deref() == Some(at))
        {
            let label = dot_quote(&format!("{}\n{}", b.name, b.kind));
            let _ = writeln!(dot, "{pad}{} [label={label}];", dot_quote(&b.path));
        }
    }
    if let Some(root) = coupled.first() {
        cluster(&mut dot, root, 0, &coupled, model, &parent);
    }
    // A summing input (it adds its sources, a DcBus's load_w) is marked Σ and drawn bold.
    let summing = |node: &str, in_port: &str| {
        model
            .blocks
            .iter()
            .find(|b| b.path == node)
            .and_then(|b| {
                sim.model_dyn(b.id)
                    .input_ports()
                    .iter()
                    .find(|d| d.name == in_port)
                    .map(|d| d.arity == evdevs::devs::Arity::Sum)
            })
            .unwrap_or(false)
    };
    for b in &model.blocks {
        for (port, to) in sim.routes_of(b.id) {
            for dest in to {
                let (node, in_port) = dest.rsplit_once('.').unwrap_or((dest.as_str(), ""));
                let (mark, style) = if summing(node, in_port) {
                    ("Σ ", ", style=bold")
                } else {
                    ("", "")
                };
                let _ = writeln!(
                    dot,
                    "  {} -> {} [label={}{style}];",
                    dot_quote(&b.path),
                    dot_quote(node),
                    dot_quote(&format!("{port} -> {mark}{in_port}"))
                );
            }
        }
    }
    dot.push_str("}\n");
    dot
}

fn devstone_cmd(kind: devstone::Kind, width: usize, depth: usize, json: bool) -> Result<()> {
    let r = devstone::run(kind, width, depth)
        .with_context(|| format!("DEVStone {kind} {width}x{depth}"))?;
    outln!("model={} width={} depth={}", r.kind, r.width, r.depth)?;
    outln!("atomics={}", r.atomics)?;
    outln!("internal_transitions={}", r.internal_transitions)?;
    outln!("external_transitions={}", r.external_transitions)?;
    outln!("events={}", r.events)?;
    outln!("steps={}", r.steps)?;
    outln!("build_seconds={:.6}", r.build_seconds)?;
    outln!("seconds={:.6}", r.seconds)?;
    if json {
        outln!("{}", serde_json::to_string(&r)?)?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The JSON trace goes to an unlinked spool file while the run goes on, copied into its
    // destination with the other outputs when the run succeeded.
    let mut trace = None;
    if let Command::Run(a) = &cli.command {
        if let Some(p) = &a.trace_json {
            let spool = report::OutputTarget::resolve(p).and_then(|target| {
                let spool = target.spool()?;
                Ok(TraceSpool { target, spool })
            });
            match spool {
                Ok(t) => trace = Some(t),
                Err(e) => {
                    let _ = writeln!(std::io::stderr(), "error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    }
    init_tracing(trace.as_ref().and_then(|t| t.spool.try_clone().ok()));
    let res = match cli.command {
        Command::Run(a) => run_cmd(a, trace),
        Command::Check {
            topology,
            cycle,
            events,
        } => check_cmd(&topology, cycle.as_deref(), events.as_deref()),
        Command::Validate { models, data, out } => validate_cmd(&models, &data, &out),
        Command::Bench {
            topology,
            cycle,
            runs,
            sample,
        } => bench_cmd(&topology, &cycle, runs, sample),
        Command::Graph { topology, out } => graph_cmd(&topology, out.as_deref()),
        Command::Import(a) => import::import_cmd(a),
        Command::Sweep(a) => sweep::sweep_cmd(a),
        Command::Perf(a) => rating::perf_cmd(&a),
        Command::Label(a) => rating::label_cmd(&a),
        Command::Optimum(a) => optimum::optimum_cmd(&a),
        Command::TuneEcms(a) => optimum::tune_cmd(&a),
        Command::Pareto(a) => pareto::pareto_cmd(&a),
        Command::Optimize(a) => optimize::optimize_cmd(&a),
        Command::Devstone {
            kind,
            depth,
            width,
            json,
        } => devstone_cmd(kind, width, depth, json),
    };
    match res {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<StdoutClosed>() => ExitCode::SUCCESS,
        Err(e) if signals::caught().is_some() => {
            let sig = signals::caught().unwrap_or(0);
            // A sweep keeps what it did for --resume; a run writes nothing.
            let kept = e.chain().find_map(|c| match c.downcast_ref() {
                Some(i @ evdevs::studies::StudyError::Interrupted { .. }) => Some(i.to_string()),
                _ => None,
            });
            let _ = writeln!(
                std::io::stderr(),
                "error: interrupted by {}: {}",
                signals::name(sig),
                kept.as_deref().unwrap_or("no output written")
            );
            ExitCode::from(u8::try_from(128 + sig).unwrap_or(1))
        }
        Err(e) => {
            // Not eprintln!: a closed stderr must not turn an error into a panic.
            let _ = writeln!(
                std::io::stderr(),
                "error: {}",
                report::error_chain(e.chain())
            );
            ExitCode::FAILURE
        }
    }
}
