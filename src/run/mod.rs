//! Running a loaded powertrain model: injecting scripted events, recording a time series at a
//! fixed period, and closing the energy ledger into a [`Summary`].
//!
//! The run loop reads blocks through the [block contract](crate::powertrain::block) only: each
//! block's [`probe`](crate::powertrain::Block::probe) gives its series columns and the standard
//! [`Quantity`]s it knows, which fill the standard columns and the summary. It never looks at a
//! block's type or at the names of its columns.
//!
//! A run whose energy ledger does not close within [`BALANCE_TOL`] fails with
//! [`RunError::Unbalanced`], unless [`RunOptions::allow_unbalanced`]: a wrong answer is not
//! returned silently. The error's [`Imbalance`] lists each component's own booking (every
//! block's [`ledger`](crate::powertrain::Block::ledger) into a fresh [`Ledger`]; their sum is
//! the run's ledger), largest first, so that the component that lost or created energy can be
//! found.
//!
//! The series goes to a [`SeriesSink`] as it is produced ([`run_with_sink`]): the run itself
//! keeps only what the summary needs, so its memory does not grow with its length. [`run`]
//! and [`run_with_progress`] collect it in memory ([`RunResult::series`]).
//!
//! [`run_charge_sustaining`] repeats the cycle from the last final SOC until the battery is
//! charge-sustaining (FASTSim's rule, [`SOC_BALANCE_TOL`]; module [`sustain`]).

use std::fmt;
use std::time::Instant;

use crate::devs::{Duration, SimulationError, Time, TimeError};
use crate::powertrain::block::{Probe, Quantities, Quantity};
use crate::powertrain::ledger::Side;
use crate::powertrain::Ledger;
use crate::report::summary::{PackSummary, J_PER_KWH};
use crate::report::{PlotSpec, ReportError, Rescale, Series, SeriesSink, Summary, SummaryInputs};
use crate::topology::Model;

pub mod sustain;
pub use sustain::{
    run_charge_sustaining, Repetition, Start, SustainError, SustainRule, Sustained,
    NOT_CHARGE_SUSTAINING, SOC_BALANCE_MAX_REPETITIONS, SOC_BALANCE_TOL,
};

/// How to run a model.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Stop time \[s\] (default: the drive cycle's duration).
    pub until_s: Option<f64>,
    /// Time-series period \[s\] (default 1 s).
    pub sample_s: f64,
    /// Return the result even when the energy ledger does not close within [`BALANCE_TOL`]
    /// (default `false`: the run fails with [`RunError::Unbalanced`]);
    /// [`RunResult::imbalance`] then says where the energy went. For
    /// [`run_charge_sustaining`], also return a run whose battery did not become
    /// charge-sustaining (default: [`SustainError::NotConverged`]), with a warning.
    pub allow_unbalanced: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            until_s: None,
            sample_s: 1.0,
            allow_unbalanced: false,
        }
    }
}

/// Warning code: a battery reached its SOC floor.
pub const BATTERY_DEPLETED: &str = "battery_depleted";
/// Warning code: some demand could not be delivered (ledger `unserved`).
pub const UNSERVED_ENERGY: &str = "unserved_energy";
/// Warning code: the fuel tank ran empty.
pub const FUEL_EXHAUSTED: &str = "fuel_exhausted";
/// Warning code: the vehicle missed the drive cycle's speed by more than 1 m/s.
pub const TRACE_MISSED: &str = "trace_missed";

/// The latest stop time a run accepts \[s\] (about 208 days, inside the scheduler's horizon
/// of 2⁶⁴ ps ≈ 213 days); `--until inf` is refused.
pub const MAX_UNTIL_S: f64 = 1.8e7;

/// The most samples (rows of the series) a run records: beyond it the series would exhaust
/// memory (`--until` far beyond the cycle with a fine `--sample`).
pub const MAX_SAMPLES: u64 = 10_000_000;

/// The largest relative ledger balance error [-] ([`Ledger::balance_rel_error`]) of a run
/// that succeeds; the bundled models close to 1e-8 or better on the standard cycles.
pub const BALANCE_TOL: f64 = 1e-6;

impl From<ReportError> for RunError {
    fn from(e: ReportError) -> Self {
        match e {
            ReportError::Interrupted => RunError::Interrupted,
            e => RunError::Record(e),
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
    /// `--until` is not a finite time within the scheduler's horizon.
    #[error("--until {0} s: the stop time must be finite, ≥ 0 and at most {max:e} s (about 208 days, within the scheduler's horizon)", max = MAX_UNTIL_S)]
    Until(f64),
    /// The run would record more than [`MAX_SAMPLES`] samples.
    #[error("the run would record {samples} samples (duration {end_s} s / --sample {sample_s} s), more than the limit of {max}; give a shorter --until or a longer --sample", max = MAX_SAMPLES)]
    TooManySamples {
        /// Samples the run would record.
        samples: f64,
        /// Stop time \[s\].
        end_s: f64,
        /// Sample period \[s\].
        sample_s: f64,
    },
    /// A recorded value (a series column or a component's ledger term) is NaN or infinite:
    /// the model's physics degenerated, and the run stops rather than write it to the CSV and
    /// the summary. (A block's probe column that is already infinite at t = 0 reports an
    /// unbounded quantity, such as an unlimited tank's remaining fuel, and may stay so.)
    #[error("{column} is {value} at t = {time_s} s: a non-finite value (the model's physics degenerated)")]
    NonFinite {
        /// What: `column soc`, `column battery.current_a` (component.column) or
        /// `bev_bolt.battery ledger battery_loss` (component path, ledger term).
        column: String,
        /// The value.
        value: f64,
        /// The sample time \[s\].
        time_s: f64,
    },
    /// The sample period is not a positive number of seconds of at least 1 ps.
    #[error("--sample: {0} s is not a positive number of seconds (at least 1e-12)")]
    Sample(f64),
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimulationError),
    /// Recording the series failed (a block changed its probe columns during the run, or
    /// the sink could not write; quoted in the message, so not also a `source()`).
    #[error("recording the time series: {0}")]
    Record(ReportError),
    /// The series sink stopped the run ([`ReportError::Interrupted`]: a signal, in the CLI).
    #[error("interrupted")]
    Interrupted,
    /// The energy ledger does not close within [`BALANCE_TOL`]: some component lost or
    /// created energy, and the figures of the run cannot be trusted.
    #[error(
        "{report}\n(RunOptions::allow_unbalanced, `evdevs run --allow-unbalanced`, returns the \
         result anyway)"
    )]
    Unbalanced {
        /// The relative balance error [-].
        rel_error: f64,
        /// Where the energy went: the bookings by component.
        report: Box<Imbalance>,
    },
}

/// One component's own booking in the run's ledger (its [`Block::ledger`] into a fresh
/// [`Ledger`]).
///
/// [`Block::ledger`]: crate::powertrain::Block::ledger
#[derive(Clone, Debug, PartialEq)]
pub struct ComponentLedger {
    /// The component's path (`bev_bolt.battery`).
    pub component: String,
    /// Its block type, as written in RON (`Battery`).
    pub kind: &'static str,
    /// What it booked \[J\].
    pub ledger: Ledger,
}

impl ComponentLedger {
    /// Sources it booked minus sinks it booked \[J\]: positive for a component through which
    /// energy enters (a battery, a fuel tank), negative for one where it is spent (the Wheels,
    /// a motor's loss). The nets of a closed ledger sum to 0.
    pub fn net_j(&self) -> f64 {
        self.ledger.sources() - self.ledger.sinks()
    }
}

/// Where the energy of a run whose ledger does not close went: the overall sources and sinks
/// and every component's own booking, the largest `|net|` first. Its `Display` is the
/// [`RunError::Unbalanced`] message: the error, then the six largest components, each with
/// its largest terms.
///
/// Reading it: every source is booked by one component (the battery's chemical energy by
/// the Battery) and spent as sinks booked by others (losses by each machine, road work by the
/// Wheels), so the nets sum to `sources − sinks`, which a closed run has at 0. A component
/// whose net or terms do not fit its role (a converter with a positive net, a block that books
/// nothing although energy passes through it, a term of the size of the gap) is where the
/// energy went missing.
#[derive(Clone, Debug, PartialEq)]
pub struct Imbalance {
    /// The relative balance error [-] ([`Ledger::balance_rel_error`]).
    pub rel_error: f64,
    /// The tolerance it exceeds [-].
    pub tolerance: f64,
    /// The run's sources \[J\].
    pub sources_j: f64,
    /// The run's sinks and store changes \[J\].
    pub sinks_j: f64,
    /// The components that booked anything, the largest `|net|` first (ties in model order).
    pub components: Vec<ComponentLedger>,
    /// The components that booked nothing (paths, in model order).
    pub silent: Vec<String>,
}

/// Components shown by [`Imbalance`]'s `Display`.
const SHOWN_COMPONENTS: usize = 6;
/// Terms shown per component by [`Imbalance`]'s `Display`.
const SHOWN_TERMS: usize = 3;

impl Imbalance {
    /// The report for the run ledger `total` and the bookings `components` (in model order).
    pub fn new(total: &Ledger, components: &[ComponentLedger], tolerance: f64) -> Imbalance {
        let (booked, silent): (Vec<_>, Vec<_>) = components
            .iter()
            .cloned()
            .partition(|c| c.ledger != Ledger::default());
        let mut booked = booked;
        booked.sort_by(|a, b| b.net_j().abs().total_cmp(&a.net_j().abs()));
        Imbalance {
            rel_error: total.balance_rel_error(),
            tolerance,
            sources_j: total.sources(),
            sinks_j: total.sinks(),
            components: booked,
            silent: silent.into_iter().map(|c| c.component).collect(),
        }
    }

    /// `sources − sinks` \[J\]: energy created (positive) or lost (negative) by the model.
    pub fn gap_j(&self) -> f64 {
        self.sources_j - self.sinks_j
    }
}

/// An energy in J with an SI prefix and 4 significant digits (`3.812 MJ`, `-148.2 J`).
fn energy(j: f64) -> String {
    let a = j.abs();
    if a == 0.0 {
        return "0 J".to_string();
    }
    if a >= 1e12 || !a.is_finite() {
        return format!("{j:.3e} J");
    }
    let (scale, unit) = if a >= 1e9 {
        (1e9, "GJ")
    } else if a >= 1e6 {
        (1e6, "MJ")
    } else if a >= 1e3 {
        (1e3, "kJ")
    } else if a >= 1.0 {
        (1.0, "J")
    } else {
        return format!("{j:.3e} J");
    };
    let x = j / scale;
    let decimals = 3usize.saturating_sub(x.abs().log10().floor().max(0.0) as usize);
    format!("{x:.decimals$} {unit}")
}

impl fmt::Display for Imbalance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "the energy ledger does not close: relative error {:.3e} > {:e} (sources {}, sinks \
             and store changes {}: {} {})",
            self.rel_error,
            self.tolerance,
            energy(self.sources_j),
            energy(self.sinks_j),
            energy(self.gap_j().abs()),
            if self.gap_j() > 0.0 {
                "created"
            } else {
                "lost"
            },
        )?;
        write!(
            f,
            "bookings by component, largest net first (net = the sources minus the sinks it \
             booked; the nets sum to sources − sinks):"
        )?;
        for c in self.components.iter().take(SHOWN_COMPONENTS) {
            let mut terms: Vec<_> = c
                .ledger
                .terms()
                .into_iter()
                .filter(|t| t.2 != 0.0)
                .collect();
            terms.sort_by(|a, b| b.2.abs().total_cmp(&a.2.abs()));
            let terms: Vec<String> = terms
                .iter()
                .take(SHOWN_TERMS)
                .map(|(name, side, j)| {
                    let side = match side {
                        Side::Source => "source",
                        Side::Sink => "sink",
                    };
                    format!("{name} {} ({side})", energy(*j))
                })
                .collect();
            write!(
                f,
                "\n  {} [{}]: net {} = sources {} − sinks {}; {}",
                c.component,
                c.kind,
                energy(c.net_j()),
                energy(c.ledger.sources()),
                energy(c.ledger.sinks()),
                terms.join(", ")
            )?;
        }
        if self.components.len() > SHOWN_COMPONENTS {
            write!(
                f,
                "\n  … and {} more",
                self.components.len() - SHOWN_COMPONENTS
            )?;
        }
        if !self.silent.is_empty() {
            write!(f, "\n  booked nothing: {}", self.silent.join(", "))?;
        }
        Ok(())
    }
}

/// How far a run has got, for a progress display.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Simulated time reached \[s\].
    pub simulated_s: f64,
    /// Stop time \[s\].
    pub end_s: f64,
}

/// What a run leaves besides its series ([`run_with_sink`]).
#[derive(Clone, Debug)]
pub struct RunTotals {
    /// The summary (DESIGN §6 keys and more).
    pub summary: Summary,
    /// The energy ledger.
    pub ledger: Ledger,
    /// Each component's own booking, in model order; they sum to [`RunTotals::ledger`] (to
    /// rounding).
    pub components: Vec<ComponentLedger>,
    /// The standard quantities at the end of the run, and which the model reports.
    pub quantities: Quantities,
}

/// The result of a run.
pub struct RunResult {
    /// The summary (DESIGN §6 keys and more).
    pub summary: Summary,
    /// The time series at the sample period.
    pub series: Series,
    /// The energy ledger.
    pub ledger: Ledger,
    /// Each component's own booking, in model order; they sum to [`RunResult::ledger`] (to
    /// rounding).
    pub components: Vec<ComponentLedger>,
    /// The standard quantities at the end of the run, and which the model reports.
    pub quantities: Quantities,
}

/// The standard columns every series starts with, after `time_s`, and the quantity each
/// records (0 where no block reports it). `fuel_l` holds litres: the fuel used (kg) over the
/// fuel density of the run.
pub const STANDARD: [(&str, Quantity); 8] = [
    ("target_mps", Quantity::TargetSpeed),
    ("speed_mps", Quantity::Speed),
    ("position_m", Quantity::Position),
    ("soc", Quantity::Soc),
    ("battery_power_w", Quantity::BatteryPower),
    ("motor_power_w", Quantity::MotorPower),
    ("engine_power_w", Quantity::EnginePower),
    ("fuel_l", Quantity::FuelUsed),
];

/// The names of the standard columns, `time_s` first.
pub const STANDARD_COLUMNS: [&str; 9] = [
    "time_s",
    STANDARD[0].0,
    STANDARD[1].0,
    STANDARD[2].0,
    STANDARD[3].0,
    STANDARD[4].0,
    STANDARD[5].0,
    STANDARD[6].0,
    STANDARD[7].0,
];

/// Probes every block of `model` at `t`: their columns in `columns` (block after block), the
/// quantities they report combined in `quantities`.
fn probe_all(
    model: &Model,
    t: Time,
    columns: &mut Vec<(&'static str, f64)>,
    quantities: &mut Quantities,
) {
    columns.clear();
    quantities.clear();
    let mut probe = Probe::new(columns, quantities);
    for b in &model.blocks {
        (b.vtable.probe)(model.sim.model_dyn(b.id).as_any(), t, &mut probe);
    }
}

/// `(block index, SOC)` of every block reporting a SOC (the packs) at `t`.
fn pack_socs(model: &Model, t: Time) -> Vec<(usize, f64)> {
    let (mut cols, mut q) = (Vec::new(), Quantities::default());
    let mut out = Vec::new();
    for (i, b) in model.blocks.iter().enumerate() {
        cols.clear();
        q.clear();
        (b.vtable.probe)(
            model.sim.model_dyn(b.id).as_any(),
            t,
            &mut Probe::new(&mut cols, &mut q),
        );
        if let Some(soc) = q.get(Quantity::Soc) {
            out.push((i, soc));
        }
    }
    out
}

/// Run `model` to the end of its cycle (or `opts.until_s`), with the timed events of the
/// script it was built with ([`Model::events`]) injected.
pub fn run(model: &mut Model, opts: &RunOptions) -> Result<RunResult, RunError> {
    run_with_progress(model, opts, |_| {})
}

/// [`run`], calling `progress` after every sample.
pub fn run_with_progress(
    model: &mut Model,
    opts: &RunOptions,
    progress: impl FnMut(Progress),
) -> Result<RunResult, RunError> {
    let mut series = Series::default();
    let t = run_with_sink(model, opts, &mut series, progress)?;
    Ok(RunResult {
        summary: t.summary,
        series,
        ledger: t.ledger,
        components: t.components,
        quantities: t.quantities,
    })
}

/// [`run_with_progress`] with the series handed to `sink` row by row as it is produced
/// (see [`SeriesSink`]) instead of being kept: the memory of the run is flat in its length.
/// The fuel column (`fuel_l`) is pushed in kg and converted to litres by the
/// [`Rescale`] given to [`SeriesSink::finish`] (the density is known only at the end).
/// An error of the sink stops the run; [`ReportError::Interrupted`] is
/// [`RunError::Interrupted`].
pub fn run_with_sink(
    model: &mut Model,
    opts: &RunOptions,
    sink: &mut dyn SeriesSink,
    mut progress: impl FnMut(Progress),
) -> Result<RunTotals, RunError> {
    let wall = Instant::now();
    let end_s = match (opts.until_s, &model.cycle) {
        (Some(u), _) => u,
        (None, Some(c)) => c.duration_s(),
        (None, None) => return Err(RunError::NoEnd),
    };
    if !(end_s.is_finite() && (0.0..=MAX_UNTIL_S).contains(&end_s)) {
        return Err(RunError::Until(end_s));
    }
    let t_end = Time::from_secs(end_s).map_err(|error| RunError::Time {
        what: "--until",
        error,
    })?;
    // A period that rounds to 0 ps would never advance the clock.
    let dt = Duration::from_secs(opts.sample_s)
        .ok()
        .filter(|d| d.ticks() > 0)
        .ok_or(RunError::Sample(opts.sample_s))?;
    let samples = (end_s / dt.as_secs()).ceil() + 1.0;
    if samples > MAX_SAMPLES as f64 {
        return Err(RunError::TooManySamples {
            samples,
            end_s,
            sample_s: opts.sample_s,
        });
    }
    if let Some(script) = &model.events {
        for (t, port, msg) in script.timed() {
            model.sim.inject_named(t, &port, msg)?;
        }
    }

    // Columns: the standard ones, then every block's probes as `component.column`.
    let mut cols: Vec<(&'static str, f64)> = Vec::new();
    let mut quantities = Quantities::default();
    let mut columns: Vec<String> = STANDARD_COLUMNS.iter().map(|s| s.to_string()).collect();
    for b in &model.blocks {
        cols.clear();
        (b.vtable.probe)(
            model.sim.model_dyn(b.id).as_any(),
            Time::ZERO,
            &mut Probe::new(&mut cols, &mut quantities),
        );
        columns.extend(cols.iter().map(|(n, _)| format!("{}.{n}", b.name)));
    }
    let names = columns.clone();
    sink.begin(&columns)?;
    // `samples` is at most MAX_SAMPLES (checked above).
    sink.expect_rows(samples as usize);
    drop(columns);

    let mut soc_initial = None;
    let mut pack_soc_initial = Vec::new();
    // First sample at which a pack sat at its floor / a fuel store was empty.
    let mut floor_at: Option<f64> = None;
    let mut fuel_empty_at: Option<f64> = None;
    // The trace miss as the samples show it: the Driver measures its own only while it follows
    // the cycle (not under a pedal override) and at the speeds it is told.
    let mut sampled_miss: f64 = 0.0;
    let mut row = Vec::new();
    let mut unbounded: Vec<bool> = Vec::new();
    let mut k: u64 = 0;
    loop {
        let t = match Time::ZERO.checked_add(Duration::from_ticks(dt.ticks().saturating_mul(k))) {
            Some(t) if t < t_end => t,
            _ => t_end,
        };
        model.sim.run_until(t)?;
        probe_all(model, t, &mut cols, &mut quantities);
        row.clear();
        row.push(t.as_secs());
        row.extend(
            STANDARD
                .iter()
                .map(|&(_, q)| quantities.get(q).unwrap_or(0.0)),
        );
        row.extend(cols.iter().map(|(_, v)| *v));
        if floor_at.is_none() && quantities.get(Quantity::AtFloor).is_some_and(|x| x > 0.0) {
            floor_at = Some(t.as_secs());
        }
        if let (Some(target), Some(speed)) = (
            quantities.get(Quantity::TargetSpeed),
            quantities.get(Quantity::Speed),
        ) {
            sampled_miss = sampled_miss.max((target - speed).abs());
        }
        if fuel_empty_at.is_none() && quantities.get(Quantity::FuelEmpty).is_some_and(|x| x > 0.0) {
            fuel_empty_at = Some(t.as_secs());
        }
        if k == 0 {
            soc_initial = quantities.get(Quantity::Soc);
            pack_soc_initial = pack_socs(model, t);
        }
        if k == 0 {
            // A probe that starts infinite reports an unbounded quantity (an unlimited tank's
            // remaining fuel) and may stay so; the standard columns and every other value
            // must stay finite.
            unbounded = row
                .iter()
                .enumerate()
                .map(|(i, v)| i > STANDARD.len() && v.is_infinite())
                .collect();
        }
        // The common case, every value finite, in one branch-free pass; the exact rule (an
        // unbounded column may be infinite, never NaN) only when some value is not.
        let all_finite = row.iter().fold(true, |ok, v| ok & v.is_finite());
        let bad = if all_finite {
            None
        } else {
            row.iter()
                .zip(&unbounded)
                .position(|(v, &unbounded)| v.is_nan() || (v.is_infinite() && !unbounded))
        };
        if let Some(i) = bad {
            return Err(RunError::NonFinite {
                column: format!("column {}", names.get(i).map_or("?", String::as_str)),
                value: row[i],
                time_s: t.as_secs(),
            });
        }
        sink.push_row(&row)?;
        progress(Progress {
            simulated_s: t.as_secs(),
            end_s,
        });
        if t >= t_end {
            break;
        }
        k += 1;
    }
    model.sim.log_counters();

    let mut ledger = Ledger::default();
    let mut components = Vec::with_capacity(model.blocks.len());
    for b in &model.blocks {
        let block = model.sim.model_dyn(b.id).as_any();
        (b.vtable.ledger)(block, t_end, &mut ledger);
        let mut own = Ledger::default();
        (b.vtable.ledger)(block, t_end, &mut own);
        components.push(ComponentLedger {
            component: b.path.clone(),
            kind: b.kind.name(),
            ledger: own,
        });
    }
    // The ledger is the summary's energy figures: none may be NaN or infinite either.
    for b in &components {
        if let Some((term, _, value)) = b
            .ledger
            .terms()
            .into_iter()
            .find(|(_, _, v)| !v.is_finite())
        {
            return Err(RunError::NonFinite {
                column: format!("{} ledger {term}", b.component),
                value,
                time_s: t_end.as_secs(),
            });
        }
    }
    // Paired by block: a block that reports a SOC at only one end has no pack entry.
    let packs = pack_socs(model, t_end)
        .into_iter()
        .filter_map(|(i, soc_final)| {
            let (_, soc_initial) = *pack_soc_initial.iter().find(|(j, _)| *j == i)?;
            Some((i, soc_final, soc_initial))
        })
        .map(|(i, soc_final, soc_initial)| {
            let b = &model.blocks[i];
            let mut l = Ledger::default();
            (b.vtable.ledger)(model.sim.model_dyn(b.id).as_any(), t_end, &mut l);
            PackSummary {
                name: b.path.clone(),
                soc_initial,
                soc_final,
                chemical_kwh: l.battery_chemical_out / J_PER_KWH,
                loss_kwh: l.battery_loss / J_PER_KWH,
                dc_energy_kwh: (l.battery_chemical_out - l.battery_loss - l.rc_storage_change)
                    / J_PER_KWH,
            }
        })
        .collect();
    // The quantities of the last sample, at t_end.
    let fuel_kg = quantities.get(Quantity::FuelUsed).unwrap_or(0.0);
    // Fuel litres by energy (FASTSim's convention), so the density is what makes kg ↔ L agree.
    let fuel_l = ledger.fuel / model.fuel_energy_density_j_per_l;
    let fuel_density = if fuel_l > 0.0 && fuel_kg > 0.0 {
        fuel_kg / fuel_l
    } else {
        0.0
    };
    // The standard fuel column holds kg so far; turn it into litres with the same density.
    let fuel_column = STANDARD
        .iter()
        .position(|&(_, q)| q == Quantity::FuelUsed)
        .map(|i| i + 1);
    let rescale = match (fuel_column, fuel_density > 0.0) {
        (Some(column), true) => Some(Rescale {
            column,
            divisor: fuel_density,
        }),
        _ => None,
    };
    let stats = model.sim.stats();
    let mut summary = Summary::new(SummaryInputs {
        topology: model.name.clone(),
        cycle: model
            .cycle
            .as_ref()
            .map(|c| c.name().to_string())
            .unwrap_or_default(),
        duration_s: t_end.as_secs(),
        distance_m: quantities.get(Quantity::Position).unwrap_or(0.0),
        battery_dc_energy_j: ledger.battery_chemical_out
            - ledger.battery_loss
            - ledger.rc_storage_change,
        fuel_kg,
        fuel_density_kg_per_l: fuel_density,
        soc_initial,
        soc_final: quantities.get(Quantity::Soc),
        max_trace_miss_mps: quantities
            .get(Quantity::TraceMiss)
            .unwrap_or(0.0)
            .max(sampled_miss),
        events: stats.messages,
        steps: stats.steps,
        wall_s: wall.elapsed().as_secs_f64(),
        ledger,
        packs,
    });
    summary.warnings = warnings(&summary, floor_at, fuel_empty_at);
    let result = RunTotals {
        summary,
        ledger,
        components,
        quantities,
    };
    if let Some(report) = result.imbalance().filter(|_| !opts.allow_unbalanced) {
        return Err(RunError::Unbalanced {
            rel_error: report.rel_error,
            report: Box::new(report),
        });
    }
    // Only a run that succeeds finishes its sink (a sink may publish on `finish`).
    sink.finish(rescale)?;
    Ok(result)
}

/// Energy requested from a store but not delivered above which a run warns \[J\] (1 Wh):
/// the bundled models book none on the standard cycles.
pub const UNSERVED_WARN_J: f64 = 3600.0;

/// Trace miss above which a run warns that the vehicle did not follow its cycle \[m/s\]
/// (FASTSim's `trace_miss_speed_mps_tol`, 1 m/s): the bundled models stay under 0.25 m/s on
/// the standard cycles.
pub const TRACE_MISS_WARN_MPS: f64 = 1.0;

/// The warnings of a run, from what every model reports (never from block types): a pack at
/// its SOC floor (first seen at `floor_at`), energy requested but not delivered
/// ([`Ledger::unserved`] above [`UNSERVED_WARN_J`]), a fuel store empty (first seen at
/// `fuel_empty_at`); each says how far the vehicle then missed the trace; with none of these,
/// a trace miss above [`TRACE_MISS_WARN_MPS`] on its own (`trace_missed`).
fn warnings(
    s: &Summary,
    floor_at: Option<f64>,
    fuel_empty_at: Option<f64>,
) -> Vec<crate::report::Warning> {
    use crate::report::Warning;
    let mut out = Vec::new();
    let still = if s.distance_km < 1e-3 && s.duration_s > 0.0 {
        "; it hardly moved, so the per-distance figures mean nothing"
    } else {
        ""
    };
    let miss = if s.max_trace_miss_mps > 0.5 {
        format!(
            "; the vehicle missed the trace by up to {:.2} m/s{still}",
            s.max_trace_miss_mps
        )
    } else {
        String::new()
    };
    let unserved_kwh = s.ledger.unserved / J_PER_KWH;
    if let Some(t) = floor_at {
        out.push(Warning {
            code: BATTERY_DEPLETED,
            message: format!("a battery reached its SOC floor (soc_min) at t = {t} s"),
            time_s: Some(t),
        });
    }
    if s.ledger.unserved > UNSERVED_WARN_J {
        out.push(Warning {
            code: UNSERVED_ENERGY,
            message: format!(
                "{unserved_kwh:.4} kWh of demand could not be delivered (ledger `unserved`)"
            ),
            time_s: None,
        });
    }
    if let Some(t) = fuel_empty_at {
        out.push(Warning {
            code: FUEL_EXHAUSTED,
            message: format!("the fuel tank ran empty at t = {t} s"),
            time_s: Some(t),
        });
    }
    // How far the vehicle then fell behind, said once; with no cause above, on its own (a
    // car short of grip or power, a pedal override of a script).
    if let Some(first) = out.first_mut() {
        first.message.push_str(&miss);
    } else if s.max_trace_miss_mps > TRACE_MISS_WARN_MPS {
        out.push(Warning {
            code: TRACE_MISSED,
            message: format!(
                "the vehicle missed the drive cycle's speed by up to {:.2} m/s (over {} m/s){still}",
                s.max_trace_miss_mps, TRACE_MISS_WARN_MPS,
            ),
            time_s: None,
        });
    }
    out
}

/// Where the energy went, when `ledger` does not close within [`BALANCE_TOL`] (or its
/// error is not a number); `None` for a good run.
fn imbalance(ledger: &Ledger, components: &[ComponentLedger]) -> Option<Imbalance> {
    let closed = ledger.balance_rel_error() <= BALANCE_TOL;
    (!closed).then(|| Imbalance::new(ledger, components, BALANCE_TOL))
}

impl RunTotals {
    /// Where the energy went, when the ledger does not close within [`BALANCE_TOL`] (or its
    /// error is not a number); `None` for a good run.
    pub fn imbalance(&self) -> Option<Imbalance> {
        imbalance(&self.ledger, &self.components)
    }

    /// Every warning of the run as text: the summary's, then an imbalance let through by
    /// [`RunOptions::allow_unbalanced`] (what `evdevs run` prints, and `--strict` refuses).
    pub fn warning_messages(&self) -> Vec<String> {
        let mut w: Vec<String> = self
            .summary
            .warnings
            .iter()
            .map(|w| w.message.clone())
            .collect();
        w.extend(self.imbalance().map(|i| i.to_string()));
        w
    }
}

impl RunResult {
    /// Where the energy went, when the ledger does not close within [`BALANCE_TOL`] (or its
    /// error is not a number); `None` for a good run.
    pub fn imbalance(&self) -> Option<Imbalance> {
        imbalance(&self.ledger, &self.components)
    }

    /// The run plot titled `title`: speed vs target, SOC, power by source and fuel, without
    /// the panels and lines of quantities the model does not report (they would only show
    /// zeros).
    pub fn plot_spec(&self, title: &str) -> PlotSpec {
        plot_spec(&self.series, &self.quantities, title)
    }
}

/// The run plot titled `title` of `series` (all of a run's columns, or only those
/// [`PlotSpec::uses_column`] keeps), without the panels and lines of the quantities that
/// `quantities` (a run's [`RunTotals::quantities`]) says the model does not report.
pub fn plot_spec(series: &Series, quantities: &Quantities, title: &str) -> PlotSpec {
    let mut spec = PlotSpec::from_series(title, series);
    let q = quantities;
    if !q.has(Quantity::FuelUsed) {
        spec.fuel_l = None;
    }
    if !q.has(Quantity::Soc) {
        spec.soc = None;
    }
    // The power lines are the standard `*_power_w` columns, named by their prefix.
    let unreported: Vec<&str> = STANDARD
        .iter()
        .filter(|(_, quantity)| !q.has(*quantity))
        .filter_map(|(column, _)| column.strip_suffix("_power_w"))
        .collect();
    spec.powers_w
        .retain(|(name, _)| !unreported.contains(&name.as_str()));
    spec
}
