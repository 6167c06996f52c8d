//! Energy-management studies around the DP optimum ([`super::optimum`]): the optimal
//! trajectory as a CSV schedule, its replay through the forward model
//! ([`Strategy::Replay`]), charge-sustaining runs of other strategies to compare with it, and
//! the tuning of an ECMS equivalence factor for a cycle ([`tune_ecms`]).

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use super::optimum::Optimum;
use crate::cycle::DriveCycle;
use crate::powertrain::controller::{Controller, Strategy};
use crate::report::{NullSink, Summary};
use crate::run::{self, run_charge_sustaining, RunError, RunOptions, SustainError, SustainRule};
use crate::topology::{self, LoadOptions, TopologyError, TopologyFile};

/// Columns of the trajectory CSV ([`trajectory_csv`]), powers in W.
pub const TRAJECTORY_COLUMNS: [&str; 9] = [
    "time_s",
    "speed_mps",
    "demand_w",
    "soc",
    "engine_w",
    "motor_w",
    "brake_w",
    "battery_w",
    "fuel_w",
];

/// Upper end of the bracket of the equivalence factor [`tune_ecms`] searches.
pub const TUNE_S_MAX: f64 = 20.0;
/// Bisection steps of [`tune_ecms`] (the bracket [0, 20] to 2e-5).
pub const TUNE_STEPS: usize = 20;

/// Why a replay, a comparison or a tuning cannot run. Each message names the topology.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EmsError {
    /// The topology cannot be read or built.
    #[error(transparent)]
    Topology(Box<TopologyError>),
    /// A run failed.
    #[error("{}: {error}", path.display())]
    Run {
        /// The topology file.
        path: PathBuf,
        /// Why.
        error: Box<RunError>,
    },
    /// A charge-sustaining run failed or did not converge.
    #[error("{}: {error}", path.display())]
    Sustain {
        /// The topology file.
        path: PathBuf,
        /// Why.
        error: Box<SustainError>,
    },
    /// The topology has no top-level Controller whose strategy can be replaced.
    #[error("{}: no top-level Controller component (the strategy to replace)", path.display())]
    NoController {
        /// The topology file.
        path: PathBuf,
    },
    /// The optimum's schedule cannot be written for its replay.
    #[error("cannot write the optimum's schedule for its replay: {message}")]
    Schedule {
        /// Why.
        message: String,
    },
    /// The run used no fuel or has no battery: nothing to balance.
    #[error("{}: {message}", path.display())]
    Tune {
        /// The topology file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl From<TopologyError> for EmsError {
    fn from(e: TopologyError) -> Self {
        EmsError::Topology(Box::new(e))
    }
}

/// The optimal trajectory as CSV, one row per cycle step ([`TRAJECTORY_COLUMNS`]) and a last
/// row at the end of the cycle with the final SOC and the powers 0. `Strategy::Replay` reads
/// its `time_s` and `engine_w`.
pub fn trajectory_csv(o: &Optimum, end_time_s: f64) -> String {
    let mut s = TRAJECTORY_COLUMNS.join(",");
    s.push('\n');
    for t in &o.trajectory {
        let cells: Vec<String> = t.values().iter().map(|v| format!("{}", v + 0.0)).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    let last = [end_time_s, 0.0, 0.0, o.soc_final, 0.0, 0.0, 0.0, 0.0, 0.0];
    let cells: Vec<String> = last.iter().map(|v| format!("{v}")).collect();
    s.push_str(&cells.join(","));
    s.push('\n');
    s
}

/// `file` with the strategy of its (first) top-level Controller replaced by `strategy`.
pub fn with_strategy(
    file: &TopologyFile,
    path: &Path,
    strategy: Strategy,
) -> Result<TopologyFile, EmsError> {
    let mut f = file.clone();
    let ctl = f
        .components
        .iter_mut()
        .find_map(|(_, spec)| spec.params_mut::<Controller>())
        .ok_or_else(|| EmsError::NoController {
            path: path.to_path_buf(),
        })?;
    ctl.strategy = strategy;
    Ok(f)
}

/// One run of `file` (from `path`) on `cycle` from its own initial SOC.
pub fn run_once(file: &TopologyFile, path: &Path, cycle: &DriveCycle) -> Result<Summary, EmsError> {
    run_full(file, path, cycle).map(|r| r.summary)
}

/// [`run_once`], with the series.
pub fn run_full(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
) -> Result<run::RunResult, EmsError> {
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let mut model = topology::build(file.clone(), path, &load)?;
    let opts = RunOptions {
        allow_unbalanced: false,
        ..RunOptions::default()
    };
    run::run(&mut model, &opts).map_err(|error| EmsError::Run {
        path: path.to_path_buf(),
        error: Box::new(error),
    })
}

/// The DP's schedule `schedule_csv` played back through `file`'s forward model on `cycle`
/// (its Controller's strategy replaced by [`Strategy::Replay`]), from the initial SOC.
pub fn replay(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    schedule_csv: &Path,
) -> Result<run::RunResult, EmsError> {
    let abs = std::path::absolute(schedule_csv).unwrap_or_else(|_| schedule_csv.to_path_buf());
    let f = with_strategy(
        file,
        path,
        Strategy::Replay {
            file: abs.display().to_string(),
        },
    )?;
    run_full(&f, path, cycle)
}

/// The optimum `o` of `cycle` replayed through `file`'s forward model ([`replay`]), its
/// schedule ([`trajectory_csv`]) held in a temporary file for the Controller's `Replay`
/// strategy to read.
pub fn replay_optimum(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    o: &Optimum,
) -> Result<run::RunResult, EmsError> {
    let csv = trajectory_csv(o, cycle.duration_s());
    let io = |e: std::io::Error| EmsError::Schedule {
        message: e.to_string(),
    };
    let tmp = tempfile::Builder::new()
        .prefix("evdevs-optimum-")
        .suffix(".csv")
        .tempfile()
        .map_err(io)?;
    std::fs::write(tmp.path(), &csv).map_err(io)?;
    replay(file, path, cycle, tmp.path())
}

/// Excess of `fuel` over the optimum `opt` in % (0 when the optimum burns none).
pub fn excess_pct(fuel: f64, opt: f64) -> f64 {
    if opt > 0.0 {
        (fuel / opt - 1.0) * 100.0
    } else {
        0.0
    }
}

/// The optimum, its replay's figures (null without a replay) and the compared topologies'
/// charge-sustaining runs as one JSON object (`evdevs optimum --json`): fuel \[L/100 km\],
/// \[kg\], SOC \[-\], the grid, the DP's wall time \[s\], distance \[km\], shortfall
/// \[kWh\], warnings.
pub fn optimum_json(
    o: &Optimum,
    replayed: Option<&Summary>,
    compared: &[(String, Summary)],
) -> Value {
    let cmp: Vec<Value> = compared
        .iter()
        .map(|(p, s)| {
            json!({
                "topology": p,
                "fuel_l_per_100km": s.fuel_l_per_100km,
                "excess_pct": excess_pct(s.fuel_l_per_100km, o.fuel_l_per_100km),
                "battery_to_fuel": s.charge_sustaining.as_ref().map(|c| c.battery_to_fuel),
                "soc_initial": s.soc_initial,
                "soc_final": s.soc_final,
            })
        })
        .collect();
    json!({
        "topology": o.topology,
        "cycle": o.cycle,
        "fuel_l_per_100km": o.fuel_l_per_100km,
        "fuel_kg": o.fuel_kg,
        "soc_initial": o.soc_initial,
        "soc_final": o.soc_final,
        "soc_points": o.soc_points,
        "controls": o.controls,
        "seconds": o.seconds,
        "distance_km": o.distance_m / 1000.0,
        "infeasible_steps": o.infeasible_steps,
        "shortfall_kwh": o.shortfall_j / 3.6e6,
        "replayed_fuel_l_per_100km": replayed.map(|r| r.fuel_l_per_100km),
        "replayed_soc_final": replayed.map(|r| r.soc_final),
        "replay_excess_pct": replayed.map(|r| excess_pct(r.fuel_l_per_100km, o.fuel_l_per_100km)),
        "replay_warnings": replayed.map(|r| r.warnings.iter().map(|w| w.code).collect::<Vec<_>>()),
        "warnings": o.warnings,
        "compare": cmp,
    })
}

/// The finite SOC range of the optimum and the other series.
fn soc_range(o: &Optimum, others: &[(String, Vec<f64>, Vec<f64>)]) -> (f64, f64) {
    let (mut lo, mut hi) = (
        o.soc_final.min(o.soc_initial),
        o.soc_final.max(o.soc_initial),
    );
    let socs = o.trajectory.iter().map(|s| s.soc);
    for x in socs.chain(others.iter().flat_map(|(_, _, s)| s.iter().copied())) {
        if x.is_finite() {
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    (lo, hi)
}

/// An SVG of the SOC against time: the DP optimum and each `(label, time_s, soc)` series
/// given (the replay, other strategies).
pub fn render_soc_svg(
    o: &Optimum,
    others: &[(String, Vec<f64>, Vec<f64>)],
) -> Result<String, EmsError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| EmsError::Tune {
        path: PathBuf::from(format!("{} (plot)", o.topology)),
        message: e.to_string(),
    };
    let t_end = o.trajectory.last().map_or(1.0, |s| s.time_s).max(1.0);
    let (lo, hi) = soc_range(o, others);
    let pad = ((hi - lo) * 0.05).max(0.005);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} on {}: SOC, DP optimum and strategies",
                    o.topology, o.cycle
                ),
                ("sans-serif", 20),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc("SOC [-]")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        let dp = o.trajectory.iter().map(|s| (s.time_s, s.soc));
        chart
            .draw_series(LineSeries::new(dp, BLACK.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(format!("DP optimum ({:.3} L/100 km)", o.fuel_l_per_100km))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        for (i, (label, t, soc)) in others.iter().enumerate() {
            let colour = Palette99::pick(i + 1).to_rgba();
            let line = t.iter().copied().zip(soc.iter().copied());
            chart
                .draw_series(LineSeries::new(line, colour.stroke_width(1)))
                .map_err(|e| err(&e))?
                .label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}

/// `file` run charge-sustaining on `cycle` (FASTSim's SOC iteration): the last repetition's
/// summary.
pub fn run_sustained(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
) -> Result<Summary, EmsError> {
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let s = run_charge_sustaining(
        file,
        path,
        &load,
        &RunOptions::default(),
        &SustainRule::default(),
        &mut NullSink,
        |_| {},
    )
    .map_err(|error| EmsError::Sustain {
        path: path.to_path_buf(),
        error: Box::new(error),
    })?;
    Ok(s.totals.summary)
}

/// The result of [`tune_ecms`].
#[derive(Clone, Debug, PartialEq)]
pub struct Tuned {
    /// The equivalence factor found [-].
    pub equivalence: f64,
    /// The run with it, from the initial SOC.
    pub summary: Summary,
    /// Its net battery chemical energy over its fuel energy [-] (FASTSim's charge-sustaining
    /// measure; positive: the battery gave energy).
    pub battery_to_fuel: f64,
    /// `|battery_to_fuel|` is within the charge-sustaining tolerance
    /// ([`SOC_BALANCE_TOL`](crate::run::SOC_BALANCE_TOL)).
    pub balanced: bool,
    /// Runs made.
    pub runs: usize,
    /// The last bracket of the bisection, `(s, battery_to_fuel)` at each end (none when a
    /// bound itself balanced): two close `s` with balances of opposite sign far from 0 mean
    /// the balance jumps — a fixed equivalence drains or charges the battery on this cycle.
    pub bracket: Option<((f64, f64), (f64, f64))>,
}

/// The ECMS equivalence factor that makes one run of `file` on `cycle` from its initial SOC
/// charge-sustaining (net battery energy within [`SOC_BALANCE_TOL`](crate::run::SOC_BALANCE_TOL)
/// of the fuel energy), by bisection on `[0, TUNE_S_MAX]` (the battery gives less as `s`
/// grows), [`TUNE_STEPS`] steps, returning the balanced run closest to zero. The topology's
/// strategy is replaced by `Ecms(equivalence, candidates)`. The balance may jump with `s` (at a
/// steady load every decision flips at once): when no run balances, the end of the last
/// bracket closest to balance is returned, `balanced: false`, with the bracket.
pub fn tune_ecms(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    candidates: usize,
) -> Result<Tuned, EmsError> {
    let tol = crate::run::SOC_BALANCE_TOL;
    let at = |s: f64| ecms_run(file, path, cycle, s, candidates);
    let lo_run = at(0.0)?;
    if lo_run.battery_to_fuel <= tol {
        return Ok(lo_run.tuned(1));
    }
    let hi_run = at(TUNE_S_MAX)?;
    if hi_run.ledger_fuel_j <= 0.0 {
        return Err(EmsError::Tune {
            path: path.to_path_buf(),
            message: format!("burns no fuel even at s = {TUNE_S_MAX}: no equivalence to tune"),
        });
    }
    if hi_run.battery_to_fuel >= -tol {
        return Ok(hi_run.tuned(2));
    }
    // The bracket's ends (the battery gives at `lo`, takes at `hi`) and the run closest to
    // balance so far (the bisection goes on to refine it).
    let (mut lo, mut hi) = (lo_run, hi_run);
    let mut best: Option<EcmsRun> = None;
    for _ in 0..TUNE_STEPS {
        let t = at(0.5 * (lo.equivalence + hi.equivalence))?;
        if t.battery_to_fuel.abs() <= tol
            && best
                .as_ref()
                .map_or(true, |b| t.battery_to_fuel.abs() < b.battery_to_fuel.abs())
        {
            best = Some(t.clone());
        }
        if t.battery_to_fuel > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
    }
    if let Some(b) = best {
        return Ok(b.tuned(2 + TUNE_STEPS));
    }
    let bracket = Some((
        (lo.equivalence, lo.battery_to_fuel),
        (hi.equivalence, hi.battery_to_fuel),
    ));
    let closest = if lo.battery_to_fuel.abs() < hi.battery_to_fuel.abs() {
        lo
    } else {
        hi
    };
    Ok(Tuned {
        bracket,
        ..closest.tuned(2 + TUNE_STEPS)
    })
}

/// One run of [`tune_ecms`].
#[derive(Clone)]
struct EcmsRun {
    equivalence: f64,
    summary: Summary,
    battery_to_fuel: f64,
    ledger_fuel_j: f64,
}

impl EcmsRun {
    fn tuned(self, runs: usize) -> Tuned {
        Tuned {
            equivalence: self.equivalence,
            battery_to_fuel: self.battery_to_fuel,
            balanced: self.battery_to_fuel.abs() <= crate::run::SOC_BALANCE_TOL,
            summary: self.summary,
            runs,
            bracket: None,
        }
    }
}

/// `file` run once with `Ecms(equivalence, candidates)`; an error without a battery SOC.
fn ecms_run(
    file: &TopologyFile,
    path: &Path,
    cycle: &DriveCycle,
    equivalence: f64,
    candidates: usize,
) -> Result<EcmsRun, EmsError> {
    let strategy = Strategy::Ecms {
        equivalence,
        candidates,
    };
    let r = run_full(&with_strategy(file, path, strategy)?, path, cycle)?;
    if r.summary.soc_initial.is_none() {
        return Err(EmsError::Tune {
            path: path.to_path_buf(),
            message: "the run reports no battery SOC: no equivalence to tune".into(),
        });
    }
    Ok(EcmsRun {
        equivalence,
        battery_to_fuel: crate::run::sustain::battery_to_fuel(&r.ledger),
        ledger_fuel_j: r.ledger.fuel,
        summary: r.summary,
    })
}
