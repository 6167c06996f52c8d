//! Running a loaded powertrain model: injecting scripted events, recording a time series at a
//! fixed period, and closing the energy ledger into a [`Summary`].

use std::time::Instant;

use crate::devs::{SimulationError, Time, TimeError};
use crate::powertrain::Ledger;
use crate::report::{Series, Summary, SummaryInputs};
use crate::topology::Model;

/// How to run a model.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Stop time \[s\] (default: the drive cycle's duration).
    pub until_s: Option<f64>,
    /// Time-series period \[s\] (default 1 s).
    pub sample_s: f64,
    /// Show a progress bar on stderr (only drawn when stderr is a terminal).
    pub progress: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            until_s: None,
            sample_s: 1.0,
            progress: false,
        }
    }
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// No stop time: no drive cycle and no `--until`.
    #[error("nothing says when to stop: give a drive cycle (--cycle) or --until SECONDS")]
    NoEnd,
    /// A bad time (negative, NaN, beyond the horizon).
    #[error("{what}: {error}")]
    Time {
        /// Which option.
        what: &'static str,
        /// Why.
        error: TimeError,
    },
    /// The sample period is not a positive number of seconds of at least 1 ps.
    #[error("--sample: {0} s is not a positive number of seconds (at least 1e-12)")]
    Sample(f64),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimulationError),
    /// Recording the series failed (a block changed its probe columns during the run).
    #[error("recording the time series: {0}")]
    Record(#[from] crate::report::ReportError),
}

/// The result of a run.
pub struct RunResult {
    /// The summary (DESIGN §6 keys and more).
    pub summary: Summary,
    /// The time series at the sample period.
    pub series: Series,
    /// The energy ledger.
    pub ledger: Ledger,
}

/// Columns every series starts with (0 where the model has no such block).
pub const STANDARD_COLUMNS: [&str; 9] = [
    "time_s",
    "target_mps",
    "speed_mps",
    "position_m",
    "soc",
    "battery_power_w",
    "motor_power_w",
    "engine_power_w",
    "fuel_l",
];

fn probe_value(probes: &[(&'static str, f64)], name: &str) -> Option<f64> {
    probes.iter().find(|(n, _)| *n == name).map(|(_, v)| *v)
}

/// A block's probe that feeds a standard column: `row[column] = value` (or `+=` for flows
/// summed over several blocks).
struct Feed {
    probe: usize,
    column: usize,
    add: bool,
}

/// The standard columns a block of `kind` feeds, resolved once against its probe names.
fn standard_feeds(kind: &str, probes: &[(&'static str, f64)]) -> Vec<Feed> {
    let spec: &[(&str, usize, bool)] = match kind {
        "Driver" => &[("target_mps", 1, false)],
        "Wheels" => &[("speed_mps", 2, false), ("position_m", 3, false)],
        "Battery" => &[("soc", 4, false), ("power_w", 5, false)],
        "Motor" => &[("shaft_w", 6, true)],
        "Engine" => &[("shaft_w", 7, true)],
        // kg while running; turned into litres after the run.
        "FuelTank" => &[("fuel_used_kg", 8, true)],
        _ => &[],
    };
    spec.iter()
        .filter_map(|&(name, column, add)| {
            let probe = probes.iter().position(|(n, _)| *n == name)?;
            Some(Feed { probe, column, add })
        })
        .collect()
}

/// Run `model` to the end of its cycle (or `opts.until_s`), with the timed events of the
/// script it was built with ([`Model::events`]) injected.
pub fn run(model: &mut Model, opts: &RunOptions) -> Result<RunResult, RunError> {
    let wall = Instant::now();
    let end_s = match (opts.until_s, &model.cycle) {
        (Some(u), _) => u,
        (None, Some(c)) => c.duration_s(),
        (None, None) => return Err(RunError::NoEnd),
    };
    let t_end = Time::from_secs(end_s).map_err(|error| RunError::Time {
        what: "--until",
        error,
    })?;
    // A period that rounds to 0 ps would never advance the clock.
    let dt = crate::devs::Duration::from_secs(opts.sample_s)
        .ok()
        .filter(|d| d.ticks() > 0)
        .ok_or(RunError::Sample(opts.sample_s))?;
    if let Some(script) = &model.events {
        for (t, port, msg) in script.timed() {
            model.sim.inject_named(t, &port, msg)?;
        }
    }

    // Columns: the standard ones, then every block's probes as `component.column`.
    let mut scratch: Vec<(&'static str, f64)> = Vec::new();
    let mut columns: Vec<String> = STANDARD_COLUMNS.iter().map(|s| s.to_string()).collect();
    let mut feeds = Vec::with_capacity(model.blocks.len());
    for b in &model.blocks {
        scratch.clear();
        (b.vtable.probe)(model.sim.model_dyn(b.id).as_any(), Time::ZERO, &mut scratch);
        columns.extend(scratch.iter().map(|(n, _)| format!("{}.{n}", b.name)));
        feeds.push(standard_feeds(b.kind, &scratch));
    }
    let mut series = Series::new(columns);
    let bar = progress_bar(opts.progress, end_s);

    let mut soc_initial = None;
    let mut row = Vec::new();
    let mut k: u64 = 0;
    loop {
        let t = match Time::ZERO.checked_add(crate::devs::Duration::from_ticks(
            dt.ticks().saturating_mul(k),
        )) {
            Some(t) if t < t_end => t,
            _ => t_end,
        };
        model.sim.run_until(t)?;
        row.clear();
        row.resize(STANDARD_COLUMNS.len(), 0.0);
        row[0] = t.as_secs();
        for (b, feeds) in model.blocks.iter().zip(&feeds) {
            scratch.clear();
            (b.vtable.probe)(model.sim.model_dyn(b.id).as_any(), t, &mut scratch);
            for f in feeds {
                let v = scratch.get(f.probe).map_or(0.0, |p| p.1);
                if f.add {
                    row[f.column] += v;
                } else {
                    row[f.column] = v;
                }
            }
            row.extend(scratch.iter().map(|(_, v)| *v));
        }
        if k == 0 && model.blocks.iter().any(|b| b.kind == "Battery") {
            soc_initial = Some(row[4]);
        }
        series.push_row(&row)?;
        if let Some(b) = &bar {
            b.set_position((t.as_secs() * 10.0) as u64);
        }
        if t >= t_end {
            break;
        }
        k += 1;
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    model.sim.log_counters();

    let mut ledger = Ledger::default();
    let mut distance_m = 0.0;
    let mut soc_final = None;
    let mut trace_miss = 0.0f64;
    let mut fuel_kg = 0.0;
    for b in &model.blocks {
        let m = model.sim.model_dyn(b.id);
        (b.vtable.ledger)(m.as_any(), t_end, &mut ledger);
        scratch.clear();
        (b.vtable.probe)(m.as_any(), t_end, &mut scratch);
        match b.kind {
            "Wheels" => distance_m += probe_value(&scratch, "position_m").unwrap_or(0.0),
            "Battery" => soc_final = probe_value(&scratch, "soc"),
            "Driver" => {
                trace_miss = trace_miss.max(probe_value(&scratch, "trace_miss_mps").unwrap_or(0.0))
            }
            "FuelTank" => fuel_kg += probe_value(&scratch, "fuel_used_kg").unwrap_or(0.0),
            _ => {}
        }
    }
    // Fuel litres by energy (FASTSim's convention), so the density is what makes kg ↔ L agree.
    let fuel_l = ledger.fuel / model.fuel_energy_density_j_per_l;
    let fuel_density = if fuel_l > 0.0 && fuel_kg > 0.0 {
        fuel_kg / fuel_l
    } else {
        0.0
    };
    // The standard fuel column holds kg so far; turn it into litres with the same density.
    if fuel_density > 0.0 {
        series.map_column(8, |kg| kg / fuel_density);
    }
    let stats = model.sim.stats();
    let summary = Summary::new(SummaryInputs {
        topology: model.name.clone(),
        cycle: model
            .cycle
            .as_ref()
            .map(|c| c.name().to_string())
            .unwrap_or_default(),
        duration_s: t_end.as_secs(),
        distance_m,
        battery_dc_energy_j: ledger.battery_chemical_out
            - ledger.battery_loss
            - ledger.rc_storage_change,
        fuel_kg,
        fuel_density_kg_per_l: fuel_density,
        soc_initial,
        soc_final,
        max_trace_miss_mps: trace_miss,
        events: stats.messages,
        steps: stats.steps,
        wall_s: wall.elapsed().as_secs_f64(),
        ledger,
    });
    Ok(RunResult {
        summary,
        series,
        ledger,
    })
}

fn progress_bar(enabled: bool, end_s: f64) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new((end_s * 10.0) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} simulated {msg} [{bar:40}] {percent}% ({eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Some(bar)
}
