//! This example compares energy-management strategies of the Prius with the best possible:
//! the dynamic-programming optimum of its fuel on UDDS (charge-sustaining), the optimum's
//! trajectory replayed through the forward model, ECMS with the equivalence factor tuned for
//! the cycle, and the bundled rule-based strategy — all through the library
//! (`evdevs::studies::optimum`, `evdevs::studies::ems`).
//!
//! It prints one line per strategy, `name fuel_l_per_100km excess_pct`, and exits with status 1
//! unless the replay is within 2 % of the optimum, the tuned ECMS within 3 %, and no strategy
//! is more than 2 % below it (the optimum is a lower bound, to the replay tolerance).
//!
//! Run with `cargo run --release --example optimum`.

use std::path::Path;
use std::process::ExitCode;

use evdevs::cycle::DriveCycle;
use evdevs::studies::ems;
use evdevs::studies::optimum::{optimum, OptimumOptions};
use evdevs::topology::{self, LoadOptions};

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hev_prius.ron");
    let cycle = DriveCycle::bundled("udds")?;
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let model = topology::load(&path, &load)?;
    let best = optimum(&model, &cycle, &OptimumOptions::default())?;

    let dir = tempfile::tempdir()?;
    let schedule = dir.path().join("optimum.csv");
    std::fs::write(&schedule, ems::trajectory_csv(&best, cycle.duration_s()))?;
    let file = topology::parse_file(&path)?;
    let replayed = ems::replay(&file, &path, &cycle, &schedule)?.summary;
    let tuned = ems::tune_ecms(&file, &path, &cycle, 41)?;
    let rule_based = ems::run_sustained(&file, &path, &cycle)?;

    let dp = best.fuel_l_per_100km;
    let excess = |f: f64| (f / dp - 1.0) * 100.0;
    println!("dp_optimum {dp:.4} 0.00 (in {:.3} s)", best.seconds);
    let rows = [
        ("replay", replayed.fuel_l_per_100km),
        ("ecms_tuned", tuned.summary.fuel_l_per_100km),
        ("rule_based", rule_based.fuel_l_per_100km),
    ];
    for (name, f) in rows {
        println!("{name} {f:.4} {:+.2}", excess(f));
    }
    println!("ecms_equivalence {:.4}", tuned.equivalence);
    let ok = excess(rows[0].1).abs() <= 2.0
        && excess(rows[1].1).abs() <= 3.0
        && tuned.balanced
        && rows.iter().all(|(_, f)| excess(*f) >= -2.0);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
