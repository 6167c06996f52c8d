//! Charge-sustaining runs: FASTSim's repetition rule for a hybrid, on any cycle.
//!
//! A hybrid's fuel figure means something only if its battery ends where it started: a run
//! that leaves the battery fuller has put fuel into it, one that leaves it emptier has driven
//! on the battery. FASTSim therefore repeats the cycle, each time from the previous final SOC,
//! until the net battery chemical energy of a repetition is under 0.5 % of its fuel energy
//! ([`SOC_BALANCE_TOL`]), at most [`SOC_BALANCE_MAX_REPETITIONS`] times, and reports the last
//! repetition. [`run_charge_sustaining`] does the same for any topology:
//!
//! ```text
//!   file ──build──► run ──► |battery chemical / fuel| < tolerance ? ──yes──► last repetition
//!    ▲                                 │ no (and repetitions left)
//!    └── every pack's initial_soc = its final SOC (overrides "<pack path>.initial_soc"),
//!        or the bisection of two earlier starts once that iteration stops contracting
//! ```
//!
//! Each repetition rebuilds the model from the parsed file with the overrides
//! ([`topology::build_with_overrides`]) `<pack path without the root>.initial_soc = <SOC>`,
//! one per pack the summary lists ([`Summary::packs`](crate::report::Summary::packs)), so a
//! pack inside a sub-topology (inline or in another file) and several packs are carried over
//! alike; the value is written with Rust's shortest round-trip form of the `f64`, so the next
//! repetition starts from exactly the SOC the last one ended at. A block that reports a SOC must
//! have an `initial_soc` parameter for this (the Battery has).
//!
//! **When FASTSim's iteration does not settle.** Starting from the last final SOC is a
//! fixed-point iteration of "SOC after one cycle as a function of the SOC it started from".
//! With a strategy that charges in long stints (a thermostat) that function is steep, and the
//! iteration circles forever: the series hybrid on UDDS goes 0.55 → 0.64 → 0.51 → 0.63 →
//! 0.55 … So once a repetition's SOC change is no smaller than that of the repetition two
//! before ([`Start::LastFinal`] is not contracting), and two repetitions of opposite balance
//! exist, the next repetition starts halfway between the closest such pair (per pack:
//! [`Start::Bisection`]), and so on, halving the bracket. A run that FASTSim's iteration
//! balances never gets there (the Prius of `evdevs validate` takes the same 5 and 3
//! repetitions as FASTSim's rule). A strategy whose balance *jumps* across the tolerance — a
//! threshold reached or missed by a hair shifts a whole engine stint — has no balancing start;
//! the bisection then closes in on the jump and the run fails with
//! [`SustainError::NotConverged`], naming it.
//!
//! A model without a battery (no block reports a SOC) needs one repetition. A model with a
//! battery but no fuel (no block reports [`Quantity::FuelUsed`]: a battery-electric vehicle)
//! is refused before it runs: the criterion divides by the fuel energy.

use std::path::Path;

use super::{probe_all, run_with_sink, Progress, RunError, RunOptions, RunTotals};
use crate::devs::Time;
use crate::powertrain::block::{Quantities, Quantity};
use crate::powertrain::Ledger;
use crate::report::{ChargeSustaining, PackSummary, ReportError, Rescale, SeriesSink, Warning};
use crate::topology::{self, LoadOptions, Model, TopologyError, TopologyFile};

/// FASTSim's charge-sustaining criterion \[-\]: |net battery chemical energy| under 0.5 % of
/// the fuel energy of the repetition.
pub const SOC_BALANCE_TOL: f64 = 0.005;

/// The most repetitions of the cycle a charge-sustaining run makes (FASTSim converges in a
/// handful; 20 leaves room for a battery far from its balance and for the bisection).
pub const SOC_BALANCE_MAX_REPETITIONS: usize = 20;

/// The warning code of a charge-sustaining run let through unconverged
/// ([`RunOptions::allow_unbalanced`]).
pub const NOT_CHARGE_SUSTAINING: &str = "not_charge_sustaining";

/// When a charge-sustaining run stops repeating the cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct SustainRule {
    /// Largest |net battery chemical energy / fuel energy| of a converged repetition \[-\]
    /// (default [`SOC_BALANCE_TOL`]); positive and finite.
    pub tolerance: f64,
    /// Most repetitions, the first included (default [`SOC_BALANCE_MAX_REPETITIONS`]); ≥ 1.
    pub max_repetitions: usize,
}

impl Default for SustainRule {
    fn default() -> Self {
        SustainRule {
            tolerance: SOC_BALANCE_TOL,
            max_repetitions: SOC_BALANCE_MAX_REPETITIONS,
        }
    }
}

/// Where a repetition's packs started.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// At the file's `initial_soc` (the first repetition).
    File,
    /// At the previous repetition's final SOC (FASTSim's rule).
    LastFinal,
    /// Halfway between the starts of the two closest repetitions of opposite balance (see
    /// the [module documentation](self)).
    Bisection,
}

/// One repetition of the cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Repetition {
    /// Where its packs started.
    pub start: Start,
    /// SOC at its start \[-\]: the summary's `soc_initial` (several packs: their mean weighted
    /// by capacity, [`Quantity::Soc`]); `None` without a battery.
    pub soc_initial: Option<f64>,
    /// SOC at its end \[-\], as [`Repetition::soc_initial`].
    pub soc_final: Option<f64>,
    /// Net battery chemical energy over fuel energy \[-\] (positive: the battery gave
    /// energy; 0 when neither moved; ±∞ when it burnt no fuel but the battery moved).
    pub battery_to_fuel: f64,
    /// Its fuel consumption \[L/100 km\].
    pub fuel_l_per_100km: f64,
    /// The overrides it was built with, `(key, RON value)`, one per pack (none for the first
    /// repetition): applying them to the file reproduces it.
    pub overrides: Vec<(String, String)>,
}

/// What a charge-sustaining run returns.
#[derive(Clone, Debug)]
pub struct Sustained {
    /// The last repetition's totals. Its summary carries
    /// [`charge_sustaining`](crate::report::Summary::charge_sustaining), and its `wall_s` is
    /// the sum over the repetitions.
    pub totals: RunTotals,
    /// Every repetition, in order.
    pub repetitions: Vec<Repetition>,
    /// Whether the last repetition met the rule's tolerance.
    pub converged: bool,
}

/// Why a charge-sustaining run failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SustainError {
    /// The rule cannot be met or cannot stop (a tolerance that is not a positive number, no
    /// repetition allowed).
    #[error("charge-sustaining rule: {0}")]
    Rule(String),
    /// A repetition's model could not be built (for a later one: its SOC overrides).
    #[error("{}", in_repetition(*.repetition, .error))]
    Build {
        /// The repetition, from 1.
        repetition: usize,
        /// Why (quoted, so not also a `source()`).
        error: Box<TopologyError>,
    },
    /// The model has a battery but burns no fuel.
    #[error(
        "{model} on {cycle}: a charge-sustaining run needs a fuel converter: the model has a \
         battery but nothing in it burns fuel (a battery-electric vehicle?), so its battery \
         energy cannot be balanced against fuel"
    )]
    NoFuel {
        /// The model's name.
        model: String,
        /// The cycle's name.
        cycle: String,
    },
    /// A repetition failed.
    #[error("{}", in_repetition(*.repetition, .error))]
    Run {
        /// The repetition, from 1.
        repetition: usize,
        /// Why (quoted, so not also a `source()`).
        error: RunError,
    },
    /// The last allowed repetition still does not meet the tolerance.
    #[error(
        "{model} on {cycle} is not charge-sustaining after {repetitions} repetitions of the \
         cycle: the last one's net battery chemical energy is {:+.3} % of its fuel energy, not \
         under {} %{jump} (RunOptions::allow_unbalanced, `evdevs run --allow-unbalanced`, \
         returns the last repetition anyway)",
        .battery_to_fuel * 100.0,
        .tolerance * 100.0
    )]
    NotConverged {
        /// The model's name.
        model: String,
        /// The cycle's name.
        cycle: String,
        /// Repetitions made.
        repetitions: usize,
        /// The last repetition's net battery chemical energy over fuel energy \[-\].
        battery_to_fuel: f64,
        /// The tolerance it misses \[-\].
        tolerance: f64,
        /// `; …` naming the closest starts of opposite balance when they are close enough to
        /// show a jump, or nothing.
        jump: String,
        /// The run as it stands (with the `not_charge_sustaining` warning), for a caller
        /// that reports rather than fails.
        sustained: Box<Sustained>,
    },
}

/// `error`, prefixed with the repetition after the first.
fn in_repetition(repetition: usize, error: &dyn std::fmt::Display) -> String {
    if repetition <= 1 {
        error.to_string()
    } else {
        format!("charge-sustaining repetition {repetition}: {error}")
    }
}

impl SustainRule {
    /// The rule, if it can be met and stops.
    pub fn check(&self) -> Result<(), SustainError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(SustainError::Rule(format!(
                "the tolerance must be a positive number, not {}",
                self.tolerance
            )));
        }
        if self.max_repetitions == 0 {
            return Err(SustainError::Rule(
                "at least one repetition of the cycle is needed".into(),
            ));
        }
        Ok(())
    }
}

/// Net battery chemical energy over fuel energy \[-\]: 0 when neither moved, ±∞ when only the
/// battery did.
pub fn battery_to_fuel(ledger: &Ledger) -> f64 {
    let battery = ledger.battery_chemical_out;
    if ledger.fuel > 0.0 {
        battery / ledger.fuel
    } else if battery == 0.0 {
        0.0
    } else {
        f64::INFINITY.copysign(battery)
    }
}

/// The overrides that start each pack of `packs` at the SOC of `socs` (same order):
/// `<path without the root>.initial_soc`, the value in Rust's shortest round-trip form.
fn soc_overrides(packs: &[PackSummary], socs: &[f64]) -> Vec<(String, String)> {
    packs
        .iter()
        .zip(socs)
        .map(|(p, soc)| {
            // A model path is `root.component[.component…]`; names hold no dot.
            let within = p.name.split_once('.').map_or(p.name.as_str(), |(_, w)| w);
            (format!("{within}.initial_soc"), format!("{soc:?}"))
        })
        .collect()
}

/// Two starts of opposite balance closer than this \[-\] of SOC, neither within the
/// tolerance, are taken for a jump of the balance.
const JUMP_SOC: f64 = 1e-5;

/// The repetitions so far with each one's per-pack start SOCs, to choose the next start.
struct History {
    repetitions: Vec<Repetition>,
    /// Each repetition's packs' start SOCs, in the summary's pack order.
    starts: Vec<Vec<f64>>,
}

impl History {
    /// Where the next repetition starts, given the last one's per-pack final SOCs: there, or
    /// the bisection of the closest bracket once that iteration has stopped contracting (or
    /// the last start was a bisection already).
    fn next_start(&self, finals: Vec<f64>) -> (Vec<f64>, Start) {
        let r = &self.repetitions;
        let n = r.len();
        let change = |k: usize| match (r[k].soc_initial, r[k].soc_final) {
            (Some(a), Some(b)) => (b - a).abs(),
            _ => 0.0,
        };
        let stuck = n >= 3 && change(n - 1) >= change(n - 3);
        if stuck || r.last().is_some_and(|l| l.start == Start::Bisection) {
            if let Some((i, j)) = self.closest_bracket() {
                let mid = self.starts[i]
                    .iter()
                    .zip(&self.starts[j])
                    .map(|(a, b)| a + (b - a) / 2.0)
                    .collect();
                return (mid, Start::Bisection);
            }
        }
        (finals, Start::LastFinal)
    }

    /// The two repetitions of opposite balance (one charged the battery, one drew on it)
    /// whose start SOCs are closest, the charging one first.
    fn closest_bracket(&self) -> Option<(usize, usize)> {
        let r = &self.repetitions;
        let soc = |k: usize| r[k].soc_initial.unwrap_or(0.0);
        let mut best: Option<(f64, usize, usize)> = None;
        let charged = |&k: &usize| r[k].battery_to_fuel < 0.0 && r[k].soc_initial.is_some();
        let drew = |&k: &usize| r[k].battery_to_fuel > 0.0 && r[k].soc_initial.is_some();
        for i in (0..r.len()).filter(charged) {
            for j in (0..r.len()).filter(drew) {
                let gap = (soc(i) - soc(j)).abs();
                if best.map_or(true, |(g, _, _)| gap < g) {
                    best = Some((gap, i, j));
                }
            }
        }
        best.map(|(_, i, j)| (i, j))
    }

    /// `; …` naming the closest bracket when it is under 1e-5 of SOC wide with both ends
    /// outside the tolerance (a jump in the balance rather than a slow approach), or nothing.
    fn jump(&self) -> String {
        let Some((i, j)) = self.closest_bracket() else {
            return String::new();
        };
        let (a, b) = (&self.repetitions[i], &self.repetitions[j]);
        match (a.soc_initial, b.soc_initial) {
            (Some(sa), Some(sb)) if (sa - sb).abs() < JUMP_SOC => format!(
                "; starting at SOC {sa:.6} gives {:+.3} %, at {sb:.6} {:+.3} %: the balance \
                 jumps between them (a strategy threshold reached or missed), so no start SOC \
                 meets the tolerance",
                a.battery_to_fuel * 100.0,
                b.battery_to_fuel * 100.0
            ),
            _ => String::new(),
        }
    }
}

/// Runs the model of `file` (parsed from `path`, possibly with overrides already applied)
/// with `load` and `opts`, repeating the cycle as `rule` says, each time from the last final
/// SOC (see the [module documentation](self)).
///
/// `sink` gets the series of every repetition, each one begun anew
/// ([`SeriesSink::begin`] discards the previous rows), and is finished once, when the run
/// succeeds: it holds the last repetition's series. `progress` gets every repetition's
/// samples in turn (each repetition starts again at `simulated_s = 0`).
///
/// A repetition that fails is the run's error. When the last allowed repetition misses the
/// tolerance, the run fails with [`SustainError::NotConverged`] unless
/// [`RunOptions::allow_unbalanced`]: it then returns `converged: false` with a
/// [`NOT_CHARGE_SUSTAINING`] warning in the summary.
pub fn run_charge_sustaining(
    file: &TopologyFile,
    path: &Path,
    load: &LoadOptions,
    opts: &RunOptions,
    rule: &SustainRule,
    sink: &mut dyn SeriesSink,
    mut progress: impl FnMut(Progress),
) -> Result<Sustained, SustainError> {
    rule.check()?;
    let mut sink = LastSeries {
        sink,
        rescale: None,
    };
    let mut history = History {
        repetitions: Vec::new(),
        starts: Vec::new(),
    };
    let (mut overrides, mut start) = (Vec::new(), Start::File);
    let mut wall_s = 0.0;
    loop {
        let repetition = history.repetitions.len() + 1;
        let mut model =
            topology::build_with_overrides(file, path, load, &overrides).map_err(|error| {
                SustainError::Build {
                    repetition,
                    error: Box::new(error),
                }
            })?;
        if repetition == 1 {
            refuse_without_fuel(&model)?;
        }
        let mut totals = run_with_sink(&mut model, opts, &mut sink, &mut progress)
            .map_err(|error| SustainError::Run { repetition, error })?;
        wall_s += totals.summary.wall_s;
        let s = &totals.summary;
        let ratio = battery_to_fuel(&totals.ledger);
        history.repetitions.push(Repetition {
            start,
            soc_initial: s.soc_initial,
            soc_final: s.soc_final,
            battery_to_fuel: ratio,
            fuel_l_per_100km: s.fuel_l_per_100km,
            overrides: std::mem::take(&mut overrides),
        });
        history
            .starts
            .push(s.packs.iter().map(|p| p.soc_initial).collect());
        let converged = s.packs.is_empty() || ratio.abs() < rule.tolerance;
        if converged || repetition >= rule.max_repetitions {
            totals.summary.wall_s = wall_s;
            return conclude(totals, history, converged, rule, opts, sink);
        }
        let (next, how) = history.next_start(s.packs.iter().map(|p| p.soc_final).collect());
        overrides = soc_overrides(&s.packs, &next);
        start = how;
    }
}

/// A model with a pack (a block reporting a SOC) and nothing reporting fuel is refused.
fn refuse_without_fuel(model: &Model) -> Result<(), SustainError> {
    let (mut cols, mut q) = (Vec::new(), Quantities::default());
    probe_all(model, Time::ZERO, &mut cols, &mut q);
    if q.has(Quantity::Soc) && !q.has(Quantity::FuelUsed) {
        return Err(SustainError::NoFuel {
            model: model.name.clone(),
            cycle: cycle_name(model.cycle.as_ref().map(|c| c.name())),
        });
    }
    Ok(())
}

/// A cycle's name for a message.
fn cycle_name(cycle: Option<&str>) -> String {
    match cycle {
        Some(c) if !c.is_empty() => c.to_string(),
        _ => "no cycle".to_string(),
    }
}

/// The run's summary entry and warning, then its verdict: the sink finished, or the
/// [`SustainError::NotConverged`] error.
fn conclude(
    mut totals: RunTotals,
    history: History,
    converged: bool,
    rule: &SustainRule,
    opts: &RunOptions,
    sink: LastSeries<'_>,
) -> Result<Sustained, SustainError> {
    let repetitions = history.repetitions.len();
    let ratio = history
        .repetitions
        .last()
        .map_or(0.0, |r| r.battery_to_fuel);
    let summary = &mut totals.summary;
    summary.charge_sustaining = Some(ChargeSustaining {
        repetitions,
        converged,
        battery_to_fuel: ratio,
        tolerance: rule.tolerance,
        soc_start: history.repetitions.first().and_then(|r| r.soc_initial),
    });
    let jump = history.jump();
    if !converged {
        summary.warnings.push(Warning {
            code: NOT_CHARGE_SUSTAINING,
            message: format!(
                "the battery is not charge-sustaining after {repetitions} repetitions of the \
                 cycle: the last one's net battery chemical energy is {:+.3} % of its fuel \
                 energy, not under {} %{jump}; the fuel figure is not a charge-sustaining one",
                ratio * 100.0,
                rule.tolerance * 100.0
            ),
            time_s: None,
        });
    }
    let model = summary.topology.clone();
    let cycle = cycle_name(Some(&summary.cycle));
    let sustained = Sustained {
        totals,
        repetitions: history.repetitions,
        converged,
    };
    if !converged && !opts.allow_unbalanced {
        return Err(SustainError::NotConverged {
            model,
            cycle,
            repetitions,
            battery_to_fuel: ratio,
            tolerance: rule.tolerance,
            jump,
            sustained: Box::new(sustained),
        });
    }
    sink.finish().map_err(|error| SustainError::Run {
        repetition: repetitions,
        error,
    })?;
    Ok(sustained)
}

/// The caller's sink, finished only once the last repetition is known: every repetition
/// begins it anew, and the rescale of the last one's `finish` is kept for
/// [`LastSeries::finish`].
struct LastSeries<'s> {
    sink: &'s mut dyn SeriesSink,
    rescale: Option<Rescale>,
}

impl LastSeries<'_> {
    /// Finishes the caller's sink with the last repetition's rescale.
    fn finish(self) -> Result<(), RunError> {
        self.sink.finish(self.rescale).map_err(RunError::from)
    }
}

impl SeriesSink for LastSeries<'_> {
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError> {
        self.rescale = None;
        self.sink.begin(columns)
    }
    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        self.sink.push_row(row)
    }
    fn finish(&mut self, rescale: Option<Rescale>) -> Result<(), ReportError> {
        self.rescale = rescale;
        Ok(())
    }
    fn expect_rows(&mut self, rows: usize) {
        self.sink.expect_rows(rows)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::Series;
    use std::path::PathBuf;

    fn model(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("models")
            .join(name)
    }

    fn udds() -> LoadOptions {
        LoadOptions {
            cycle: Some(crate::cycle::DriveCycle::bundled("udds").unwrap()),
            ..LoadOptions::default()
        }
    }

    #[test]
    fn the_default_rule_is_fastsims_and_bad_rules_are_refused() {
        let r = SustainRule::default();
        assert_eq!((r.tolerance, r.max_repetitions), (0.005, 20));
        assert!(r.check().is_ok());
        for tolerance in [0.0, -0.01, f64::NAN, f64::INFINITY] {
            let bad = SustainRule {
                tolerance,
                ..SustainRule::default()
            };
            assert!(
                matches!(bad.check(), Err(SustainError::Rule(_))),
                "{tolerance}"
            );
        }
        let none = SustainRule {
            max_repetitions: 0,
            ..SustainRule::default()
        };
        let e = none.check().unwrap_err();
        assert!(e.to_string().contains("at least one repetition"), "{e}");
    }

    #[test]
    fn the_ratio_is_battery_over_fuel_and_never_nan() {
        let l = |battery_chemical_out: f64, fuel: f64| Ledger {
            battery_chemical_out,
            fuel,
            ..Ledger::default()
        };
        assert_eq!(battery_to_fuel(&l(-1.0, 400.0)), -0.0025);
        assert_eq!(battery_to_fuel(&l(0.0, 0.0)), 0.0);
        assert_eq!(battery_to_fuel(&l(2.0, 0.0)), f64::INFINITY);
        assert_eq!(battery_to_fuel(&l(-2.0, 0.0)), f64::NEG_INFINITY);
    }

    #[test]
    fn overrides_name_each_pack_below_the_root_and_round_trip_its_soc() {
        let pack = |name: &str, soc_final: f64| PackSummary {
            name: name.into(),
            soc_final,
            ..PackSummary::default()
        };
        let soc = 0.1 + 0.2; // 0.30000000000000004: every digit matters
        let packs = [pack("hybrid.battery", 0.5), pack("hybrid.edrive.pack", 0.6)];
        let o = soc_overrides(&packs, &[soc, 5e-5]);
        assert_eq!(o[0].0, "battery.initial_soc");
        assert_eq!(o[1].0, "edrive.pack.initial_soc");
        assert_eq!(o[0].1.parse::<f64>().unwrap(), soc);
        assert_eq!(ron::from_str::<f64>(&o[0].1).unwrap(), soc);
        assert_eq!(ron::from_str::<f64>(&o[1].1).unwrap(), 5e-5);
    }

    #[test]
    fn a_battery_without_fuel_is_refused_before_it_runs() {
        let path = model("bev_bolt.ron");
        let file = topology::parse_file(&path).unwrap();
        let mut rows = Series::default();
        let mut samples = 0;
        let e = run_charge_sustaining(
            &file,
            &path,
            &udds(),
            &RunOptions::default(),
            &SustainRule::default(),
            &mut rows,
            |_| samples += 1,
        )
        .unwrap_err();
        assert!(matches!(e, SustainError::NoFuel { .. }), "{e}");
        assert!(e.to_string().contains("bev_bolt on udds"), "{e}");
        assert!(e.to_string().contains("fuel converter"), "{e}");
        assert_eq!(samples, 0, "refused before running");
    }

    /// A repetition from `soc_initial` to `soc_final` whose battery gave `battery_to_fuel`.
    fn rep(start: Start, soc_initial: f64, soc_final: f64, battery_to_fuel: f64) -> Repetition {
        Repetition {
            start,
            soc_initial: Some(soc_initial),
            soc_final: Some(soc_final),
            battery_to_fuel,
            fuel_l_per_100km: 4.0,
            overrides: Vec::new(),
        }
    }

    fn history(reps: Vec<Repetition>) -> History {
        // Two packs: the second starts 0.1 above the first.
        let starts = reps
            .iter()
            .map(|r| vec![r.soc_initial.unwrap(), r.soc_initial.unwrap() + 0.1])
            .collect();
        History {
            repetitions: reps,
            starts,
        }
    }

    #[test]
    fn fastsims_iteration_goes_on_while_it_contracts_then_bisects() {
        // Contracting, with the sign of the balance swinging: FASTSim's rule throughout.
        let h = history(vec![
            rep(Start::File, 0.60, 0.56, 0.008),
            rep(Start::LastFinal, 0.56, 0.65, -0.017),
            rep(Start::LastFinal, 0.65, 0.685, -0.007),
        ]);
        let finals = vec![0.685, 0.785];
        assert_eq!(h.next_start(finals.clone()), (finals, Start::LastFinal));
        // Circling: the third change (0.12) is no smaller than the first (0.09); the closest
        // starts of opposite balance are 0.55 (charged) and 0.64 (drew): halfway, per pack.
        let h = history(vec![
            rep(Start::File, 0.55, 0.64, -0.14),
            rep(Start::LastFinal, 0.64, 0.51, f64::INFINITY),
            rep(Start::LastFinal, 0.51, 0.63, -0.16),
        ]);
        let (next, how) = h.next_start(vec![0.63, 0.73]);
        assert_eq!(how, Start::Bisection);
        assert_eq!(
            next,
            vec![0.55 + (0.64 - 0.55) / 2.0, 0.65 + (0.74 - 0.65) / 2.0]
        );
        assert_eq!(h.jump(), "", "a wide bracket is no jump");
        // Once bisecting, it goes on bisecting the closest bracket.
        let mut h = h;
        h.repetitions
            .push(rep(Start::Bisection, 0.595, 0.68, -0.13));
        h.starts.push(vec![0.595, 0.695]);
        let (next, how) = h.next_start(vec![0.68, 0.78]);
        assert_eq!(how, Start::Bisection);
        assert!((next[0] - (0.595 + 0.64) / 2.0).abs() < 1e-15, "{next:?}");
    }

    #[test]
    fn a_drift_of_one_sign_is_never_bisected() {
        // Not contracting, but no repetition of opposite balance: nothing to bisect.
        let h = history(vec![
            rep(Start::File, 0.30, 0.35, -0.1),
            rep(Start::LastFinal, 0.35, 0.45, -0.2),
            rep(Start::LastFinal, 0.45, 0.60, -0.3),
        ]);
        assert_eq!(h.next_start(vec![0.6, 0.7]).1, Start::LastFinal);
        assert_eq!(h.closest_bracket(), None);
    }

    #[test]
    fn a_jump_in_the_balance_is_named() {
        let h = history(vec![
            rep(Start::Bisection, 0.623337, 0.635, -0.0278),
            rep(Start::Bisection, 0.623338, 0.6106, 0.0366),
        ]);
        let j = h.jump();
        assert!(j.contains("0.623337 gives -2.780 %"), "{j}");
        assert!(j.contains("at 0.623338 +3.660 %"), "{j}");
        assert!(j.contains("no start SOC meets the tolerance"), "{j}");
    }

    #[test]
    fn each_repetition_starts_where_the_last_ended_and_the_sink_keeps_the_last() {
        // The Prius on UDDS: FASTSim's iteration converges in a few repetitions.
        let path = model("hev_prius.ron");
        let file = topology::parse_file(&path).unwrap();
        let mut rows = Series::default();
        let mut starts = 0;
        let s = run_charge_sustaining(
            &file,
            &path,
            &udds(),
            &RunOptions::default(),
            &SustainRule::default(),
            &mut rows,
            |p| starts += usize::from(p.simulated_s == 0.0),
        )
        .unwrap();
        assert!(s.converged);
        assert!(s.repetitions.len() > 1, "{:?}", s.repetitions);
        assert_eq!(starts, s.repetitions.len());
        assert_eq!(s.repetitions[0].start, Start::File);
        assert!(s.repetitions[0].overrides.is_empty());
        for w in s.repetitions.windows(2) {
            assert_eq!(w[1].start, Start::LastFinal);
            assert_eq!(w[1].soc_initial, w[0].soc_final);
            let soc = w[0].soc_final.unwrap();
            assert_eq!(
                w[1].overrides,
                vec![("battery.initial_soc".into(), format!("{soc:?}"))]
            );
        }
        let last = s.repetitions.last().unwrap();
        assert!(last.battery_to_fuel.abs() < SOC_BALANCE_TOL);
        assert!(s.repetitions[..s.repetitions.len() - 1]
            .iter()
            .all(|r| r.battery_to_fuel.abs() >= SOC_BALANCE_TOL));
        let cs = s.totals.summary.charge_sustaining.as_ref().unwrap();
        assert_eq!(cs.repetitions, s.repetitions.len());
        assert_eq!(cs.soc_start, file_soc(&file));
        assert_eq!(cs.battery_to_fuel, last.battery_to_fuel);
        assert!(s.totals.summary.warnings.is_empty());
        // The sink holds one cycle's samples, those of the last repetition, finished (fuel in
        // litres).
        assert_eq!(rows.len(), 1370);
        assert_eq!(rows.column("soc").unwrap()[0], last.soc_initial.unwrap());
        let fuel = *rows.column("fuel_l").unwrap().last().unwrap();
        let want = s.totals.summary.fuel_l;
        assert!((fuel - want).abs() <= 1e-12 * want, "{fuel} L vs {want} L");
    }

    /// The `initial_soc` of the file's top-level `battery` component.
    fn file_soc(file: &TopologyFile) -> Option<f64> {
        file.component("battery")?
            .params::<crate::powertrain::Battery>()
            .map(|p| p.initial_soc)
    }
}
