//! End-to-end tests of `evdevs perf` and `evdevs label` on the real binary: JSON with every
//! key, the SVG plot, a figure not reached, the label's model year, bad input, and the
//! `perf.…` columns of a sweep.

use std::path::Path;
use std::process::Output;

use evdevs::studies::perf::PERF_KEYS;
use serde_json::Value;

#[path = "regressions/support.rs"]
mod support;
use support::*;

fn ok(out: &Output) -> String {
    assert!(out.status.success(), "stderr: {}", stderr(out));
    String::from_utf8(out.stdout.clone()).expect("utf-8 stdout")
}

fn json(out: &Output) -> Value {
    serde_json::from_str(&ok(out)).expect("stdout is one JSON object")
}

/// Failed cleanly: non-zero exit (not a signal), no panic, stderr naming `about`.
fn assert_clean_failure(out: &Output, about: &str) {
    let err = stderr(out);
    assert!(!out.status.success(), "should fail: {err}");
    assert!(out.status.code().is_some(), "exited, not killed");
    assert!(!err.contains("panicked"), "no panic: {err}");
    assert!(err.contains(about), "stderr should name {about:?}: {err}");
}

/// The Bolt with its motor cut to 5 kW (its top speed is far below 60 mph).
fn slow_bolt(dir: &Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let slow = text.replace("max_power_w: 149139.974", "max_power_w: 5000.0");
    assert_ne!(slow, text, "the Bolt's motor power is in the file");
    file(dir, "slow_bolt.ron", &slow)
}

#[test]
fn perf_json_has_every_key_and_the_plot_is_an_svg() {
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("accel.svg");
    let bolt = repo("models/bev_bolt.ron");
    let out = evdevs(&[
        "perf",
        bolt.to_str().unwrap(),
        "--json",
        "--hold",
        "20",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let j = json(&out);
    assert_eq!(j["topology"], "bev_bolt");
    for k in PERF_KEYS {
        let v = j[k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} is a number in {j}"));
        assert!(v.is_finite() && v > 0.0, "{k} = {v}");
    }
    assert!(j["reasons"].is_object());
    // Ordered milestones: 0-30 before 0-60 before 0-85 mph.
    assert!(j["t_0_30_mph_s"].as_f64() < j["t_0_60_mph_s"].as_f64());
    assert!(j["t_0_60_mph_s"].as_f64() < j["t_0_85_mph_s"].as_f64());
    let text = std::fs::read_to_string(&svg).expect("the plot is written");
    assert!(
        text.trim_start().starts_with("<svg"),
        "{}",
        &text[..80.min(text.len())]
    );
}

#[test]
fn a_model_that_cannot_reach_60_mph_reports_null_and_why() {
    let dir = tempfile::tempdir().unwrap();
    let slow = slow_bolt(dir.path());
    let slow = slow.to_str().unwrap();
    let j = json(&evdevs(&["perf", slow, "--json", "--hold", "20"]));
    assert!(j["t_0_60_mph_s"].is_null(), "{j}");
    let why = j["reasons"]["t_0_60_mph_s"].as_str().expect("a reason");
    assert!(why.contains("tops out"), "{why}");
    let human = ok(&evdevs(&["perf", slow, "--hold", "20"]));
    let line = human
        .lines()
        .find(|l| l.contains("t_0_60_mph_s"))
        .expect("a 0-60 line");
    assert!(line.contains("not reached"), "{line}");
}

#[test]
fn label_json_of_the_fusion_has_mpgge_and_its_model_year() {
    let fusion = repo("models/conv_fusion.ron");
    let j = json(&evdevs(&["label", fusion.to_str().unwrap(), "--json"]));
    assert_eq!(j["model_year"], 2012);
    assert_eq!(j["model_year_assumed"], false);
    let mpg = j["lab_udds_mpgge"].as_f64().expect("lab_udds_mpgge");
    assert!(mpg > 10.0 && mpg < 100.0, "{mpg}");
    assert!(j["lab_udds_kwh_per_mi"].is_null());
    // --model-year overrides the file's.
    let j = json(&evdevs(&[
        "label",
        fusion.to_str().unwrap(),
        "--json",
        "--model-year",
        "2020",
    ]));
    assert_eq!(j["model_year"], 2020);
    assert!(j["adj_udds_mpgge"].as_f64() != Some(mpg));
}

#[test]
fn a_missing_file_fails_cleanly_naming_it() {
    for cmd in ["perf", "label"] {
        let out = evdevs(&[cmd, "no/such/model.ron"]);
        assert_clean_failure(&out, "no/such/model.ron");
    }
}

#[test]
fn a_topology_without_a_driver_fails_cleanly_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let no_driver: String = text
        .lines()
        .filter(|l| !l.contains("(\"driver\"") && !l.contains("\"driver."))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(!no_driver.contains("Driver("));
    let p = file(dir.path(), "no_driver.ron", &no_driver);
    for cmd in ["perf", "label"] {
        let out = evdevs(&[cmd, p.to_str().unwrap()]);
        assert_clean_failure(&out, "no_driver.ron");
    }
}

#[test]
fn a_sweep_with_perf_metrics_has_perf_columns() {
    let dir = tempfile::tempdir().unwrap();
    let study = format!(
        "(\n    topology: {:?},\n    cycles: [\"udds\"],\n    parameters: [\n        \
         (path: \"wheels.road_load.mass_kg\", values: List([1626.129, 1900.0])),\n    ],\n    \
         sampling: Grid,\n    metrics: [Summary, Perf],\n)\n",
        repo("models/bev_bolt.ron").display().to_string()
    );
    let s = file(dir.path(), "study.ron", &study);
    let out = evdevs_in(
        dir.path(),
        &["sweep", s.to_str().unwrap(), "--out", "table.csv"],
    );
    ok(&out);
    let text = std::fs::read_to_string(dir.path().join("table.csv")).expect("the table");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "perf.t_0_60_mph_s")
        .unwrap_or_else(|| panic!("perf.t_0_60_mph_s in {header:?}"));
    for k in PERF_KEYS {
        assert!(header.contains(&format!("perf.{k}").as_str()), "perf.{k}");
    }
    let t: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().expect("a time"))
        .collect();
    assert_eq!(t.len(), 2);
    // The heavier Bolt is slower to 60 mph.
    assert!(t[1] > t[0], "{t:?}");
}
