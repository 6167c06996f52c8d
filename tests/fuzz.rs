//! Fuzzing the three parsers on stable Rust: the RON topology loader, the event-script parser
//! and the drive-cycle CSV parser, fed with the bundled files mutated by proptest (byte flips,
//! deletions, duplicated spans, numbers replaced with extreme values: 1e300, -0, NaN, 5e-324,
//! huge integers…).
//!
//! For every input: no panic (`catch_unwind`); a load either succeeds or fails with a typed
//! error whose message is non-empty and names the file. Some of the loads that succeed are run
//! for 5 s ([`RunOptions::until_s`]): the run either succeeds with finite outputs or fails with
//! a typed error.
//!
//! `EVDEVS_FUZZ_CASES` sets the total number of cases (default 10 000, split across the three
//! parsers); `EVDEVS_FUZZ_RUN_EVERY` runs one successful load in N (default 8). `scripts/fuzz`
//! runs it longer, in release mode.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use evdevs::cycle::DriveCycle;
use evdevs::run::{self, RunOptions};
use evdevs::topology::{self, EventScript, LoadOptions};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Cases for one parser: `share` of the total.
fn cases(share: f64) -> u32 {
    ((env_usize("EVDEVS_FUZZ_CASES", 10_000) as f64 * share).ceil() as u32).max(1)
}

/// The bundled topologies: (path, text).
fn models() -> &'static [(PathBuf, String)] {
    static M: OnceLock<Vec<(PathBuf, String)>> = OnceLock::new();
    M.get_or_init(|| {
        let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(repo("models"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .map(|p| {
                let t = std::fs::read_to_string(&p).unwrap();
                (p, t)
            })
            .collect();
        v.sort();
        v
    })
}

fn udds() -> &'static DriveCycle {
    static C: OnceLock<DriveCycle> = OnceLock::new();
    C.get_or_init(|| DriveCycle::bundled("udds").unwrap())
}

/// Values numbers are replaced with.
const EXTREMES: [&str; 14] = [
    "1e300",
    "-1e300",
    "-0",
    "-0.0",
    "NaN",
    "inf",
    "-inf",
    "5e-324",
    "18446744073709551616",
    "-9223372036854775809",
    "0",
    "1e-320",
    "340282366920938463463374607431768211457",
    "1.7976931348623157e308",
];

/// One edit of a file's bytes; positions are fractions of the length, so one strategy fits
/// every file.
#[derive(Clone, Debug)]
enum Mutation {
    /// XOR one byte with a mask.
    Flip(f64, u8),
    /// Delete a span.
    Delete(f64, usize),
    /// Copy a span to another place.
    Duplicate(f64, usize, f64),
    /// Replace the k-th number (k as a fraction of their count) with an extreme value.
    Number(f64, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), 1u8..=255).prop_map(|(a, m)| Mutation::Flip(a, m)),
        (at.clone(), 1usize..40).prop_map(|(a, n)| Mutation::Delete(a, n)),
        (at.clone(), 1usize..80, at.clone()).prop_map(|(a, n, b)| Mutation::Duplicate(a, n, b)),
        (at.clone(), 0..EXTREMES.len()).prop_map(|(a, k)| Mutation::Number(a, k)),
        (at, 0..EXTREMES.len()).prop_map(|(a, k)| Mutation::Number(a, k)),
    ]
}

fn index(at: f64, len: usize) -> usize {
    ((at * len as f64) as usize).min(len.saturating_sub(1))
}

/// Byte ranges of the numbers in `b`.
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if starts {
            let s = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
            let mut j = i;
            while j < b.len()
                && (b[j].is_ascii_digit()
                    || b[j] == b'.'
                    || b[j] == b'e'
                    || ((b[j] == b'-' || b[j] == b'+') && b[j - 1] == b'e'))
            {
                j += 1;
            }
            out.push((s, j));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn apply(text: &str, ms: &[Mutation]) -> String {
    let mut b = text.as_bytes().to_vec();
    for m in ms {
        if b.is_empty() {
            break;
        }
        match *m {
            Mutation::Flip(a, mask) => {
                let i = index(a, b.len());
                b[i] ^= mask;
            }
            Mutation::Delete(a, n) => {
                let i = index(a, b.len());
                let j = (i + n).min(b.len());
                b.drain(i..j);
            }
            Mutation::Duplicate(a, n, to) => {
                let i = index(a, b.len());
                let j = (i + n).min(b.len());
                let span = b[i..j].to_vec();
                let k = index(to, b.len());
                b.splice(k..k, span);
            }
            Mutation::Number(a, k) => {
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (s, e) = nums[index(a, nums.len())];
                    b.splice(s..e, EXTREMES[k].bytes());
                }
            }
        }
    }
    String::from_utf8_lossy(&b).into_owned()
}

/// `f` without a panic, else the panic as a test failure.
fn no_panic<T>(what: &str, input: &str, f: impl FnOnce() -> T) -> Result<T, TestCaseError> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        TestCaseError::fail(format!("{what} panicked: {msg}\n--- input ---\n{input}"))
    })
}

/// A load error: non-empty, naming one of `files`.
fn check_error(
    e: &dyn std::error::Error,
    files: &[&Path],
    input: &str,
) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    let names = files.iter().any(|f| {
        msg.contains(&f.display().to_string())
            || f.file_name()
                .is_some_and(|n| msg.contains(&*n.to_string_lossy()))
    });
    if msg.trim().is_empty() || !names {
        return Err(TestCaseError::fail(format!(
            "error does not name the file ({files:?}): {msg:?}\n--- input ---\n{input}"
        )));
    }
    Ok(())
}

/// Runs one load in `EVDEVS_FUZZ_RUN_EVERY` for 5 s: success with finite outputs, or a
/// typed error.
static LOADS: AtomicUsize = AtomicUsize::new(0);
static RUNS: AtomicUsize = AtomicUsize::new(0);
static RUN_ERRORS: AtomicUsize = AtomicUsize::new(0);

/// "N loads, N runs (N failed)" so far (all tests of this binary together).
fn stats() -> String {
    format!(
        "{} successful loads so far, {} of them run ({} runs failed with an error)",
        LOADS.load(Ordering::Relaxed),
        RUNS.load(Ordering::Relaxed),
        RUN_ERRORS.load(Ordering::Relaxed)
    )
}

fn maybe_run(model: &mut topology::Model, input: &str) -> Result<(), TestCaseError> {
    let every = env_usize("EVDEVS_FUZZ_RUN_EVERY", 8).max(1);
    if LOADS.fetch_add(1, Ordering::Relaxed) % every != 0 {
        return Ok(());
    }
    RUNS.fetch_add(1, Ordering::Relaxed);
    let opts = RunOptions {
        until_s: Some(5.0),
        ..RunOptions::default()
    };
    match no_panic("run", input, || run::run(model, &opts))? {
        Ok(r) => {
            let s = &r.summary;
            let figures = [
                s.duration_s,
                s.distance_km,
                s.battery_dc_energy_kwh,
                s.fuel_l,
                s.max_trace_miss_mps,
                s.energy_balance_rel_error,
            ];
            // The standard columns finite, no NaN anywhere (an unlimited fuel tank's
            // `fuel_remaining_kg` is +inf by design).
            let finite_series = r.series.iter_rows().all(|row| {
                row.iter()
                    .take(run::STANDARD_COLUMNS.len())
                    .all(|x| x.is_finite())
                    && row.iter().all(|x| !x.is_nan())
            });
            if !figures.iter().all(|x| x.is_finite()) || !finite_series {
                return Err(TestCaseError::fail(format!(
                    "a run succeeded with non-finite outputs: {figures:?}\n--- input ---\n{input}"
                )));
            }
        }
        Err(e) => {
            RUN_ERRORS.fetch_add(1, Ordering::Relaxed);
            if e.to_string().trim().is_empty() {
                return Err(TestCaseError::fail(format!("empty run error\n{input}")));
            }
        }
    }
    Ok(())
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 200,
        ..Config::default()
    }
}

#[test]
fn fuzz_topology_loader() {
    let mut runner = TestRunner::new(config(cases(0.4)));
    let n = models().len();
    let started = std::time::Instant::now();
    runner
        .run(
            &(0..n, prop::collection::vec(mutation(), 1..4)),
            |(k, ms)| {
                let (path, text) = &models()[k];
                let input = apply(text, &ms);
                let opts = LoadOptions {
                    cycle: Some(udds().clone()),
                    ..LoadOptions::default()
                };
                let loaded = no_panic("load", &input, || {
                    topology::parse_str(&input, path).and_then(|f| topology::build(f, path, &opts))
                })?;
                match loaded {
                    Ok(mut model) => maybe_run(&mut model, &input),
                    Err(e) => check_error(&e, &[path], &input),
                }
            },
        )
        .unwrap();
    eprintln!(
        "topology loader: {} cases in {:?}; {}",
        cases(0.4),
        started.elapsed(),
        stats()
    );
}

#[test]
fn fuzz_event_script_parser() {
    let script = std::fs::read_to_string(repo("models/events/example.ron")).unwrap();
    let events_path = repo("models/events/example.ron");
    let model_path = repo("models/series_hybrid.ron");
    let model = topology::parse_file(&model_path).unwrap();
    let mut runner = TestRunner::new(config(cases(0.3)));
    let started = std::time::Instant::now();
    runner
        .run(&prop::collection::vec(mutation(), 1..4), |ms| {
            let input = apply(&script, &ms);
            let parsed = no_panic("parse", &input, || EventScript::parse(&input, &events_path))?;
            let script = match parsed {
                Ok(s) => s,
                Err(e) => return check_error(&e, &[&events_path], &input),
            };
            let opts = LoadOptions {
                cycle: Some(udds().clone()),
                events: Some(script),
                ..LoadOptions::default()
            };
            let built = no_panic("build", &input, || {
                topology::build(model.clone(), &model_path, &opts)
            })?;
            match built {
                Ok(mut m) => maybe_run(&mut m, &input),
                Err(e) => check_error(&e, &[&events_path, &model_path], &input),
            }
        })
        .unwrap();
    eprintln!(
        "event scripts: {} cases in {:?}; {}",
        cases(0.3),
        started.elapsed(),
        stats()
    );
}

#[test]
fn fuzz_cycle_parser() {
    // The first 120 s of UDDS, with a grade column, and HWFET whole.
    let udds = std::fs::read_to_string(repo("models/cycles/udds.csv")).unwrap();
    let graded: String = udds
        .lines()
        .take(122)
        .enumerate()
        .map(|(i, l)| {
            if i == 0 && l.starts_with("time_s") {
                format!("{l},grade\n")
            } else if l.starts_with('#') || l.is_empty() {
                format!("{l}\n")
            } else {
                format!("{l},0.01\n")
            }
        })
        .collect();
    let hwfet = std::fs::read_to_string(repo("models/cycles/hwfet.csv")).unwrap();
    let texts = [graded, hwfet];
    let model_path = repo("models/bev_bolt.ron");
    let model = topology::parse_file(&model_path).unwrap();
    let mut runner = TestRunner::new(config(cases(0.3)));
    let started = std::time::Instant::now();
    runner
        .run(
            &(0..texts.len(), prop::collection::vec(mutation(), 1..4)),
            |(k, ms)| {
                let input = apply(&texts[k], &ms);
                let name = "fuzzed.csv";
                let parsed = no_panic("parse", &input, || DriveCycle::from_csv_str(name, &input))?;
                let cycle = match parsed {
                    Ok(c) => c,
                    Err(e) => return check_error(&e, &[Path::new(name)], &input),
                };
                let opts = LoadOptions {
                    cycle: Some(cycle),
                    ..LoadOptions::default()
                };
                let built = no_panic("build", &input, || {
                    topology::build(model.clone(), &model_path, &opts)
                })?;
                match built {
                    Ok(mut m) => maybe_run(&mut m, &input),
                    Err(e) => check_error(&e, &[&model_path], &input),
                }
            },
        )
        .unwrap();
    eprintln!(
        "drive cycles: {} cases in {:?}; {}",
        cases(0.3),
        started.elapsed(),
        stats()
    );
}
