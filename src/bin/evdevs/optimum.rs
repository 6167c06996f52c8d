//! `evdevs optimum` (the DP optimum, its replay and comparisons) and `evdevs tune-ecms`.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use serde_json::json;

use evdevs::cycle::DriveCycle;
use evdevs::report::output::{check_distinct, check_writable, write_string_atomic, OutputTarget};
use evdevs::report::Summary;
use evdevs::studies::ems::{self, Tuned};
use evdevs::studies::optimum::{self, Optimum, OptimumOptions};
use evdevs::topology::{self, LoadOptions};

/// `evdevs optimum` arguments.
#[derive(Args, Debug)]
pub struct OptimumArgs {
    /// Topology file (RON): a hybrid with wheels, engine, battery and fuel tank.
    pub topology: PathBuf,
    /// Drive cycle: a bundled name (udds, hwfet) or a CSV path.
    #[arg(long)]
    pub cycle: String,
    /// SOC grid points over the battery's window.
    #[arg(long, default_value_t = optimum::DEFAULT_SOC_POINTS)]
    pub soc_points: usize,
    /// Engine powers per step (plus engine off).
    #[arg(long, default_value_t = optimum::DEFAULT_CONTROLS)]
    pub controls: usize,
    /// Spread each step over every core (the same result).
    #[arg(long)]
    pub parallel: bool,
    /// Plan the steps that ask more than the powertrain gives at the most it gives (a
    /// warning, `infeasible_steps` and `shortfall_kwh`), instead of failing.
    #[arg(long)]
    pub allow_infeasible: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Write the optimal trajectory (CSV: time_s, speed_mps, demand_w, soc, engine_w, motor_w,
    /// brake_w, battery_w, fuel_w); `Replay(file: …)` plays it back.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write an SVG of the SOC: DP, its replay and each compared topology.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Topologies to run charge-sustaining on the same cycle and compare with the optimum.
    #[arg(long, num_args = 1..)]
    pub compare: Vec<PathBuf>,
}

/// `evdevs tune-ecms` arguments.
#[derive(Args, Debug)]
pub struct TuneArgs {
    /// Topology file (RON): a hybrid with a top-level Controller.
    pub topology: PathBuf,
    /// Drive cycle: a bundled name (udds, hwfet) or a CSV path.
    #[arg(long)]
    pub cycle: String,
    /// Engine powers ECMS compares per decision.
    #[arg(long, default_value_t = 41)]
    pub candidates: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn cycle_for(name: &str, topology: &Path) -> Result<DriveCycle> {
    crate::resolve_cycle(name, topology)
}

/// A net battery energy over fuel energy as a percentage, or what it means when not finite.
fn balance_text(b: f64) -> String {
    if b.is_finite() {
        format!("{:+.3} % of the fuel energy", b * 100.0)
    } else {
        "from the battery alone (no fuel burnt)".to_string()
    }
}

fn soc_series(r: &evdevs::run::RunResult) -> (Vec<f64>, Vec<f64>) {
    (
        r.series.column("time_s").unwrap_or_default(),
        r.series.column("soc").unwrap_or_default(),
    )
}

pub fn optimum_cmd(a: &OptimumArgs) -> Result<()> {
    check_grid_flags(a)?;
    check_outputs(a)?;
    let cycle = cycle_for(&a.cycle, &a.topology)?;
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let model = topology::load(&a.topology, &load)?;
    let opts = OptimumOptions {
        soc_points: a.soc_points,
        controls: a.controls,
        parallel: a.parallel,
        allow_infeasible: a.allow_infeasible,
    };
    let o = optimum::optimum(&model, &cycle, &opts)?;
    let csv = ems::trajectory_csv(&o, cycle.duration_s());
    let file = topology::parse_file(&a.topology)?;
    let replayed = ems::replay_optimum(&file, &a.topology, &cycle, &o)?;
    let mut compared = Vec::new();
    for p in &a.compare {
        let f = topology::parse_file(p)?;
        compared.push((p.clone(), ems::run_sustained(&f, p, &cycle)?));
    }
    let svg = match &a.plot {
        Some(_) => Some(soc_plot(&o, &replayed, &a.compare, &cycle)?),
        None => None,
    };
    // Everything computed: write the outputs, then report.
    if let Some(out) = &a.out {
        write_string_atomic(out, &csv).with_context(|| format!("writing {}", out.display()))?;
    }
    if let (Some(plot), Some(svg)) = (&a.plot, &svg) {
        write_string_atomic(plot, svg).with_context(|| format!("writing {}", plot.display()))?;
    }
    print_warnings(&a.topology, &o, &replayed.summary);
    if a.json {
        let compared: Vec<(String, Summary)> = compared
            .into_iter()
            .map(|(p, s)| (p.display().to_string(), s))
            .collect();
        let v = ems::optimum_json(&o, Some(&replayed.summary), &compared);
        crate::outln!("{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        print_optimum(&o, &replayed.summary, &compared)?;
    }
    Ok(())
}

/// `--soc-points` and `--controls` within their ranges.
fn check_grid_flags(a: &OptimumArgs) -> Result<()> {
    let (lo, hi) = (optimum::MIN_SOC_POINTS, optimum::MAX_SOC_POINTS);
    if !(lo..=hi).contains(&a.soc_points) {
        anyhow::bail!("--soc-points {}: must be in {lo}..={hi}", a.soc_points);
    }
    let (lo, hi) = (optimum::MIN_CONTROLS, optimum::MAX_CONTROLS);
    if !(lo..=hi).contains(&a.controls) {
        anyhow::bail!("--controls {}: must be in {lo}..={hi}", a.controls);
    }
    Ok(())
}

/// The optimum's and the replay's warnings on stderr.
fn print_warnings(topology: &Path, o: &Optimum, replayed: &Summary) {
    // Not eprintln!: a closed stderr must not turn a result into a panic.
    let mut err = std::io::stderr();
    for w in &o.warnings {
        let _ = writeln!(err, "warning: {}: {w}", topology.display());
    }
    for w in &replayed.warnings {
        let _ = writeln!(
            err,
            "warning: {}: the replay: {}",
            topology.display(),
            w.message
        );
    }
}

/// `--out` and `--plot` are writable and none of them is an input (the topology, a compared
/// topology, the cycle file) or the other.
fn check_outputs(a: &OptimumArgs) -> Result<()> {
    let mut outputs = Vec::new();
    for (flag, p) in [("--out", &a.out), ("--plot", &a.plot)] {
        if let Some(p) = p {
            outputs.push((flag, OutputTarget::resolve(p)?));
            check_writable(p)?;
        }
    }
    let cycle_path = DriveCycle::resolve_path(&a.cycle, Some(&crate::models_dir(&a.topology)));
    let mut inputs = vec![("the topology", a.topology.as_path())];
    inputs.extend(
        a.compare
            .iter()
            .map(|p| ("a --compare topology", p.as_path())),
    );
    if let Some(c) = &cycle_path {
        inputs.push(("the cycle", c.as_path()));
    }
    let outs: Vec<(&str, &OutputTarget)> = outputs.iter().map(|(f, t)| (*f, t)).collect();
    check_distinct(&inputs, &outs)?;
    Ok(())
}

/// The SOC plot: the DP, its replay and one run of each compared topology from its own SOC.
fn soc_plot(
    o: &Optimum,
    replayed: &evdevs::run::RunResult,
    compare: &[PathBuf],
    cycle: &DriveCycle,
) -> Result<String> {
    let mut lines = vec![("replay of the DP".to_string(), soc_series(replayed))];
    for p in compare {
        let f = topology::parse_file(p)?;
        let r = ems::run_full(&f, p, cycle)?;
        lines.push((format!("{} (one run)", p.display()), soc_series(&r)));
    }
    let others: Vec<_> = lines.into_iter().map(|(l, (t, s))| (l, t, s)).collect();
    Ok(ems::render_soc_svg(o, &others)?)
}

fn print_optimum(o: &Optimum, replayed: &Summary, compared: &[(PathBuf, Summary)]) -> Result<()> {
    crate::outln!(
        "DP optimum of {} on {} ({} SOC points x {} engine powers + off, {:.3} s)",
        o.topology,
        o.cycle,
        o.soc_points,
        o.controls,
        o.seconds
    )?;
    crate::outln!(
        "  fuel                      {:>10.4} L/100km",
        o.fuel_l_per_100km
    )?;
    crate::outln!("  fuel                      {:>10.5} kg", o.fuel_kg)?;
    crate::outln!(
        "  SOC initial -> final      {:.4} -> {:.4}",
        o.soc_initial,
        o.soc_final
    )?;
    crate::outln!(
        "  replayed (forward model)  {:>10.4} L/100km ({:+.2} %), final SOC {}",
        replayed.fuel_l_per_100km,
        ems::excess_pct(replayed.fuel_l_per_100km, o.fuel_l_per_100km),
        replayed
            .soc_final
            .map_or("-".to_string(), |s| format!("{s:.4}"))
    )?;
    for (p, s) in compared {
        let net = s.charge_sustaining.as_ref().map_or(String::new(), |c| {
            format!(
                ", net battery energy {:+.2} % of the fuel's",
                c.battery_to_fuel * 100.0
            )
        });
        crate::outln!(
            "  {:<25} {:>10.4} L/100km ({:+.2} % vs the optimum; charge-sustaining{net})",
            p.display(),
            s.fuel_l_per_100km,
            ems::excess_pct(s.fuel_l_per_100km, o.fuel_l_per_100km)
        )?;
    }
    Ok(())
}

pub fn tune_cmd(a: &TuneArgs) -> Result<()> {
    let cycle = cycle_for(&a.cycle, &a.topology)?;
    let file = topology::parse_file(&a.topology)?;
    let t: Tuned = ems::tune_ecms(&file, &a.topology, &cycle, a.candidates)?;
    let balanced = t.balanced;
    let delta_soc = match (t.summary.soc_initial, t.summary.soc_final) {
        (Some(a), Some(b)) => b - a,
        _ => f64::NAN,
    };
    if a.json {
        let v = json!({
            "topology": a.topology.display().to_string(),
            "cycle": cycle.name(),
            "equivalence": t.equivalence,
            "delta_soc": delta_soc,
            "battery_to_fuel": t.battery_to_fuel.is_finite().then_some(t.battery_to_fuel),
            "balanced": balanced,
            "fuel_l_per_100km": t.summary.fuel_l_per_100km,
            "runs": t.runs,
        });
        crate::outln!("{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        crate::outln!(
            "ECMS equivalence for {} on {}: s = {:.5} (final - initial SOC {:+.2e}, net battery energy {}, {:.4} L/100km, {} runs)",
            a.topology.display(),
            cycle.name(),
            t.equivalence,
            delta_soc,
            balance_text(t.battery_to_fuel),
            t.summary.fuel_l_per_100km,
            t.runs
        )?;
    }
    if !balanced {
        let jump = t.bracket.map_or(String::new(), |((a, ba), (b, bb))| {
            format!(
                "; the balance jumps between s = {a:.5} ({}) and s = {b:.5} ({}): at a steady \
                 load a fixed equivalence either drains or charges the battery — use \
                 AdaptiveEcms, whose SOC feedback balances it",
                balance_text(ba),
                balance_text(bb)
            )
        });
        anyhow::bail!(
            "{}: no equivalence in [0, {}] makes the run on {} charge-sustaining within {} % (closest: s = {}, net battery energy {}){jump}",
            a.topology.display(),
            ems::TUNE_S_MAX,
            cycle.name(),
            evdevs::run::SOC_BALANCE_TOL * 100.0,
            t.equivalence,
            balance_text(t.battery_to_fuel)
        );
    }
    Ok(())
}
