//! Wall-clock benchmark of a topology on a drive cycle (`evdevs bench`).
//!
//! The topology file is read and parsed once; then each of `runs` runs builds the model from
//! the parsed file ([`topology::build`]: block validation, DEVS tree, flattening) and simulates
//! it with [`run::run`], recording the time series at `sample_s` and closing the ledger, exactly
//! as `evdevs run` does. Build and simulation are timed separately; the headline `median_ms` /
//! `min_ms` are of the **whole run, build included** (the figure comparable with FASTSim's
//! `SimDrive(veh, cyc).run()`, which also constructs its simulation object each time).

use std::fmt;
use std::path::Path;
use std::time::Instant;

use evdevs::cycle::DriveCycle;
use evdevs::run::{self, RunError, RunOptions};
use evdevs::topology::{self, LoadOptions, TopologyError};

/// Why a benchmark failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// `runs` was 0.
    #[error("runs must be at least 1")]
    NoRuns,
    /// The topology could not be read, parsed or built.
    #[error(transparent)]
    Topology(#[from] TopologyError),
    /// A run failed.
    #[error(transparent)]
    Run(#[from] RunError),
}

/// Result of [`bench`]: wall times per run \[ms\].
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// Number of runs.
    pub runs: usize,
    /// Median of build + simulate \[ms\].
    pub median_ms: f64,
    /// Minimum of build + simulate \[ms\].
    pub min_ms: f64,
    /// Median of the build alone \[ms\].
    pub build_median_ms: f64,
    /// Median of the simulation alone (run loop, series, ledger) \[ms\].
    pub sim_median_ms: f64,
    /// Messages delivered per run (the kernel's `messages` counter; the same every run).
    pub events_per_run: u64,
    /// Kernel steps (distinct event instants) per run.
    pub steps_per_run: u64,
    /// Build + simulate of each run \[ms\], in run order.
    pub total_ms: Vec<f64>,
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "median_ms={:.3} min_ms={:.3} build_median_ms={:.3} sim_median_ms={:.3} events={} steps={} runs={}",
            self.median_ms,
            self.min_ms,
            self.build_median_ms,
            self.sim_median_ms,
            self.events_per_run,
            self.steps_per_run,
            self.runs
        )
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// Parses `topology` once, then builds and runs it `runs` times on `cycle` in this process,
/// recording the series every `sample_s` seconds (see the module docs for what is timed).
pub fn bench(
    topology: &Path,
    cycle: &DriveCycle,
    runs: usize,
    sample_s: f64,
) -> Result<BenchReport, BenchError> {
    if runs == 0 {
        return Err(BenchError::NoRuns);
    }
    let file = topology::parse_file(topology)?;
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let opts = RunOptions {
        sample_s,
        ..RunOptions::default()
    };
    let (mut total, mut build, mut sim) = (Vec::new(), Vec::new(), Vec::new());
    let (mut events, mut steps) = (0, 0);
    for _ in 0..runs {
        let parsed = file.clone();
        let t0 = Instant::now();
        let mut model = topology::build(parsed, topology, &load)?;
        let t1 = Instant::now();
        let result = run::run(&mut model, &opts)?;
        let t2 = Instant::now();
        std::hint::black_box(&result);
        events = result.summary.events;
        steps = result.summary.steps;
        build.push((t1 - t0).as_secs_f64() * 1e3);
        sim.push((t2 - t1).as_secs_f64() * 1e3);
        total.push((t2 - t0).as_secs_f64() * 1e3);
        drop(result);
        drop(model);
    }
    Ok(BenchReport {
        runs,
        median_ms: median(&total),
        min_ms: total.iter().copied().fold(f64::INFINITY, f64::min),
        build_median_ms: median(&build),
        sim_median_ms: median(&sim),
        events_per_run: events,
        steps_per_run: steps,
        total_ms: total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn zero_runs_is_an_error() {
        let c = DriveCycle::bundled("udds").unwrap();
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bev_bolt.ron");
        assert!(matches!(bench(&p, &c, 0, 1.0), Err(BenchError::NoRuns)));
    }
}
