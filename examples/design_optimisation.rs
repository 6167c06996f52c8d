//! This example sizes the Bolt's pack and motor with the library's design optimiser
//! (`evdevs::studies::optimize`): the bundled study `models/studies/bolt_battery_motor.ron`
//! (least Wh/km under a 0–60 mph time and an EPA range), its Nelder–Mead search run in
//! memory, then the best point written into the topology and run again to check that the run
//! gives the figures the search reported.
//!
//! It prints the best point and exits with status 1 unless the best point is feasible, both
//! constraints are within 1 % of their bounds (the optimum sits on both), and the rerun of the
//! best topology gives exactly the history's figure on each cycle.
//!
//! Run with `cargo run --release --example design_optimisation`.

use std::path::Path;
use std::process::ExitCode;

use evdevs::cycle::DriveCycle;
use evdevs::report::NullSink;
use evdevs::run::{run_with_sink, RunOptions};
use evdevs::studies::optimize::{best_topology, Evaluation, OptimizeStudy, Optimizer};
use evdevs::topology::{self, LoadOptions};

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let study = OptimizeStudy::load(&root.join("models/studies/bolt_battery_motor.ron"))?;
    let opt = Optimizer::prepare(study)?;
    let mut discard = |_: &[Evaluation]| Ok(());
    let (outcome, _) = opt.run(2, Vec::new(), &mut discard, &|_| {}, &|| false)?;
    let best = outcome.best().ok_or("no point ran")?;
    for (v, x) in opt.study.variables.iter().zip(&best.values) {
        println!("{} = {x:.1}", v.path);
    }
    println!(
        "{} = {} ({} evaluations)",
        opt.study.objective.key(),
        best.objective
            .map_or_else(|| "-".to_string(), |v| format!("{v:.3}")),
        outcome.history.len()
    );
    let mut ok = outcome.feasible;
    for (c, g) in opt.study.constraints.iter().zip(&best.constraints) {
        let Some(g) = *g else {
            println!("{}: no value", c.key);
            ok = false;
            continue;
        };
        let bound = match c.bound {
            evdevs::studies::optimize::Bound::Le(b) | evdevs::studies::optimize::Bound::Ge(b) => b,
        };
        let active = ((g - bound) / bound).abs() < 0.01;
        println!(
            "{} = {g:.3} ({}, {})",
            c.key,
            c.bound.text(),
            if active { "active" } else { "NOT active" }
        );
        ok &= active;
    }

    // The best point written into the topology, read back and run on each cycle.
    let dir = tempfile::tempdir()?;
    let dest = dir.path().join("best.ron");
    let text = best_topology(&opt, &outcome, best, &dest)?;
    let file = topology::parse_str(&text, &dest)?;
    for ((name, _), value) in opt.study.cycles.iter().zip(&best.per_cycle) {
        let load = LoadOptions {
            cycle: Some(DriveCycle::bundled(name)?),
            ..LoadOptions::default()
        };
        let mut model = topology::build(file.clone(), &dest, &load)?;
        let s = run_with_sink(&mut model, &RunOptions::default(), &mut NullSink, |_| {})?.summary;
        let same = Some(s.battery_wh_per_km) == *value;
        println!(
            "rerun on {name}: {} Wh/km ({})",
            s.battery_wh_per_km,
            if same { "same" } else { "DIFFERENT" }
        );
        ok &= same;
    }
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
