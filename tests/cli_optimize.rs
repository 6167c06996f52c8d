//! End-to-end tests of `evdevs optimize`: the real binary on a small Bolt study (runs, perf
//! tests, two cycles), its history, `best.ron` reproduced by `evdevs run` and `evdevs perf`,
//! the thread count, and bad studies.

use std::path::{Path, PathBuf};

#[path = "regressions/support.rs"]
mod support;
use support::*;

fn tmp(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("evdevs-cli-optimize-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A Bolt study of four evaluations: mass (with a linked drag area) and motor power.
fn bolt_study(dir: &Path, extra: &str) -> PathBuf {
    let topology = repo("models/bev_bolt.ron");
    file(
        dir,
        "bolt.ron",
        &format!(
            r#"(
    topology: {topology:?},
    cycles: [("udds", 0.55), ("hwfet", 0.45)],
    variables: [
        (path: "wheels.road_load.mass_kg", range: (min: 1500.0, max: 1900.0)),
        (path: "motor.max_power_w", range: (min: 90000.0, max: 160000.0)),
    ],
    objective: Minimize("battery_wh_per_km"),
    constraints: [("perf.t_0_60_mph_s", Le(9.0)){extra}],
    algorithm: ParticleSwarm(particles: 2, seed: 5),
    budget: (evaluations: 4),
)"#
        ),
    )
}

/// The number after `"key":` in JSON text, read exactly (serde_json's default float parser
/// may be one unit in the last place off).
fn json_number(text: &str, key: &str) -> f64 {
    let at = text
        .find(&format!("\"{key}\":"))
        .unwrap_or_else(|| panic!("no {key}"))
        + key.len()
        + 3;
    let rest = text[at..].trim_start();
    let end = rest.find([',', '\n', '}']).unwrap_or(rest.len());
    rest[..end].trim().parse().unwrap()
}

/// The history as a header and rows.
fn table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|r| r.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

fn col(h: &[String], name: &str) -> usize {
    h.iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}: {h:?}"))
}

#[test]
fn best_ron_reproduces_the_reported_figures_and_jobs_do_not_matter() {
    let dir = tmp("bolt");
    let study = bolt_study(&dir, "");
    let h1 = dir.join("h1.csv");
    let best = dir.join("best.ron");
    let plot = dir.join("conv.svg");
    let out = evdevs(&[
        "optimize",
        s(&study),
        "--out",
        s(&h1),
        "--best",
        s(&best),
        "--plot",
        s(&plot),
        "--jobs",
        "1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        stdout.contains("best feasible point: evaluation"),
        "{stdout}"
    );
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));

    let h2 = dir.join("h2.csv");
    let out = evdevs(&["optimize", s(&study), "--out", s(&h2), "--jobs", "2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(std::fs::read(&h1).unwrap(), std::fs::read(&h2).unwrap());

    let (h, rows) = table(&h1);
    assert_eq!(rows.len(), 4);
    for c in [
        "evaluation",
        "wheels.road_load.mass_kg",
        "motor.max_power_w",
        "status",
        "feasible",
        "battery_wh_per_km",
        "battery_wh_per_km@udds",
        "battery_wh_per_km@hwfet",
        "perf.t_0_60_mph_s",
    ] {
        col(&h, c);
    }
    // The best feasible row: the least battery_wh_per_km among feasible rows.
    let f = |r: &Vec<String>, c: &str| r[col(&h, c)].parse::<f64>().unwrap();
    let best_row = rows
        .iter()
        .filter(|r| r[col(&h, "feasible")] == "true")
        .min_by(|a, b| f(a, "battery_wh_per_km").total_cmp(&f(b, "battery_wh_per_km")))
        .expect("a feasible row");

    let text = std::fs::read_to_string(&best).unwrap();
    assert!(text.starts_with("// "), "{text}");
    for cycle in ["udds", "hwfet"] {
        let summary = dir.join(format!("{cycle}.json"));
        let out = evdevs(&["run", s(&best), "--cycle", cycle, "--summary", s(&summary)]);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = std::fs::read_to_string(&summary).unwrap();
        assert_eq!(
            json_number(&text, "battery_wh_per_km"),
            f(best_row, &format!("battery_wh_per_km@{cycle}")),
            "{cycle}"
        );
    }
    let out = evdevs(&["perf", s(&best), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        json_number(&text, "t_0_60_mph_s"),
        f(best_row, "perf.t_0_60_mph_s")
    );
}

#[test]
fn an_infeasible_study_says_so_and_writes_the_least_violating_point() {
    let dir = tmp("infeasible");
    let study = bolt_study(&dir, r#", ("top_speed_kmh_not", Le(1.0))"#);
    let out = evdevs(&["optimize", s(&study)]);
    assert!(!out.status.success());
    let err = stderr(&out);
    assert!(err.contains("bolt.ron:9:"), "{err}");
    assert!(
        err.contains("\"top_speed_kmh_not\" is not a figure"),
        "{err}"
    );

    let study = bolt_study(&dir, "").to_path_buf();
    let text = std::fs::read_to_string(&study)
        .unwrap()
        .replace("Le(9.0)", "Le(1.0)");
    std::fs::write(&study, text).unwrap();
    let best = dir.join("best.ron");
    let out = evdevs(&["optimize", s(&study), "--best", s(&best)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("no evaluation meets the constraints"),
        "{}",
        stderr(&out)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("NO FEASIBLE POINT"));
    assert!(std::fs::read_to_string(&best)
        .unwrap()
        .contains("NO point met the constraints"));
}

#[test]
fn bad_studies_fail_cleanly_naming_the_place() {
    let dir = tmp("bad");
    let good = std::fs::read_to_string(bolt_study(&dir, "")).unwrap();
    let cases = [
        (
            "wheels.road_load.mass_kg\", range",
            "wheels.road_load.mas_kg\", range",
            "mas_kg",
        ),
        (
            "min: 1500.0, max: 1900.0",
            "min: 1900.0, max: 1500.0",
            "min <= max",
        ),
        ("particles: 2", "particles: 0", "particles must be"),
        ("evaluations: 4", "evaluations: 0", "budget evaluations"),
        ("Minimize(", "Minimise(", "bad.ron:"),
    ];
    for (from, to, want) in cases {
        let p = file(&dir, "bad.ron", &good.replace(from, to));
        let out = evdevs(&["optimize", s(&p)]);
        let err = stderr(&out);
        assert!(!out.status.success(), "{to}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(want), "{to}: {err}");
        assert!(err.contains("bad.ron"), "{to}: {err}");
    }
    // --resume without --out, an output over the study.
    let p = file(&dir, "ok.ron", &good);
    let out = evdevs(&["optimize", s(&p), "--resume"]);
    assert!(!out.status.success());
    let out = evdevs(&["optimize", s(&p), "--best", s(&p)]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("ok.ron"), "{}", stderr(&out));
}

/// Regression (adversarial review): with a `Sub(File(…))` include, `--best` elsewhere than the
/// topology failed ("reads back different"), a variable inside the included part was written
/// with the including file's prefix, and a key the inclusion already set was written twice.
#[test]
fn best_ron_of_a_topology_with_an_included_part_runs_anywhere() {
    let dir = tmp("included");
    let topology = repo("tests/data/parts/series_genset.ron");
    let study = file(
        &dir,
        "s.ron",
        &format!(
            r#"(
    topology: {topology:?},
    cycles: ["udds"],
    variables: [
        (path: "genset.engine.max_power_w", range: (min: 40000.0, max: 90000.0)),
        (path: "genset.generator.efficiency", range: (min: 0.85, max: 0.95)),
    ],
    objective: Minimize("fuel_l_per_100km"),
    algorithm: LatinHypercube(seed: 3),
    budget: (evaluations: 3),
)"#
        ),
    );
    let (h, best) = (dir.join("h.csv"), dir.join("best.ron"));
    let out = evdevs(&["optimize", s(&study), "--out", s(&h), "--best", s(&best)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (header, rows) = table(&h);
    let f = |r: &Vec<String>| r[col(&header, "fuel_l_per_100km")].parse::<f64>().unwrap();
    let best_row = rows.iter().min_by(|a, b| f(a).total_cmp(&f(b))).unwrap();
    let summary = dir.join("s.json");
    let out = evdevs(&["run", s(&best), "--cycle", "udds", "--summary", s(&summary)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(json_number(&text, "fuel_l_per_100km"), f(best_row));
    // The history's partial file may not be an input either.
    let partial_named = file(&dir, "x.csv.partial", "not a history");
    let out = evdevs(&[
        "optimize",
        s(&study),
        "--out",
        s(&dir.join("x.csv")),
        "--best",
        s(&partial_named),
    ]);
    assert!(!out.status.success());
}
