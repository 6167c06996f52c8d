//! Regressions: events, load-error messages and depletion warnings (issue 11, reproductions
//! 8, 9 and 13).

use super::support::*;
use std::path::{Path, PathBuf};
use std::process::Output;

/// Runs `model` on UDDS for 20 s with the event script `events`; returns the output and the
/// script's path.
fn run_with_events(model: &str, events: &str) -> (Output, String) {
    let dir = tempfile::tempdir().unwrap();
    let ev = file(dir.path(), "ev.ron", events);
    let out = dir.path().join("s.csv");
    let o = evdevs(&[
        "run",
        repo(model).to_str().unwrap(),
        "--cycle",
        "udds",
        "--until",
        "20",
        "--events",
        ev.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    if !o.status.success() {
        assert!(!out.exists(), "a refused script wrote outputs");
    }
    (o, ev.display().to_string())
}

/// Asserts that `o` failed with one error line naming `script` at `line:col` and saying all
/// of `words`.
fn refused_at(o: &Output, script: &str, line_col: &str, words: &[&str]) {
    let err = stderr(o);
    assert!(!o.status.success(), "accepted: {err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with(&format!("error: {script}:{line_col}: events[")),
        "not against the events file at {line_col}: {err}"
    );
    for w in words {
        assert!(err.contains(w), "missing {w:?}: {err}");
    }
    assert_no_repeated_clause(&err);
}

#[test]
fn flag_on_a_power_port_is_refused_naming_the_event_line() {
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([\n    (at: Time(10.0), target: \"battery.aux_w\", value: Value(100.0)),\n    (at: Time(12.0), target: \"battery.aux_w\", value: Flag(true)),\n])",
    );
    refused_at(&o, &ev, "3:5", &["events[1]", "power_w", "Flag(true)"]);
}

#[test]
fn style_on_the_pedal_is_refused() {
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([(at: Time(10.0), target: \"driver.pedal\", value: Style(Eco))])",
    );
    refused_at(&o, &ev, "1:9", &["fraction", "Style(Eco)", "Release"]);
    // And the right types on the same ports are accepted.
    let (o, _) = run_with_events(
        "models/bev_bolt.ron",
        "Events([(at: Time(10.0), target: \"driver.style\", value: Style(Eco)),\n (at: Time(11.0), target: \"driver.pedal\", value: Value(0.3)),\n (at: Time(12.0), target: \"driver.pedal\", value: Release)])",
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn grade_1e6_by_event_is_refused() {
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([\n  (at: Distance(10.0), target: \"road.grade\", value: Value(1e6)),\n])",
    );
    refused_at(&o, &ev, "2:3", &["grade", "[-1, 1]", "1000000"]);
}

#[test]
fn pedal_5_by_event_is_refused() {
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([(at: Time(10.0), target: \"driver.pedal\", value: Value(5.0))])",
    );
    refused_at(&o, &ev, "1:9", &["[0, 1]", "got 5"]);
    // Release is for the pedal and brake overrides only.
    let (o, ev) = run_with_events(
        "models/series_hybrid.ron",
        "Events([(at: Time(10.0), target: \"controller.inhibit\", value: Release)])",
    );
    refused_at(&o, &ev, "1:9", &["flag", "Release"]);
}

#[test]
fn event_time_beyond_the_limit_is_refused() {
    for (at, what) in [
        ("Time(1e12)", "horizon"),
        ("Time(-1.0)", "non-negative"),
        ("Distance(-5.0)", "non-negative"),
    ] {
        let (o, ev) = run_with_events(
            "models/bev_bolt.ron",
            &format!("Events([\n\n  (at: {at}, target: \"driver.pedal\", value: Value(0.5))])"),
        );
        refused_at(&o, &ev, "3:3", &[what]);
    }
}

#[test]
fn a_bad_event_port_is_reported_against_the_events_file_once() {
    // A port that does not exist.
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([\n (at: Distance(10.0), target: \"battery.aux\", value: Value(1.0))])",
    );
    refused_at(&o, &ev, "2:2", &["no input port \"aux\"", "aux_w"]);
    // A distance event on an input that takes one source, already coupled: said against the
    // event, not as the kernel's error about an internal port (`event_script.motor:request_w`).
    let (o, ev) = run_with_events(
        "models/bev_bolt.ron",
        "Events([\n (at: Distance(10.0), target: \"motor.request_w\", value: Value(1.0))])",
    );
    refused_at(&o, &ev, "2:2", &["controller.motor_w", "one source"]);
    assert!(!stderr(&o).contains("event_script"), "{}", stderr(&o));
    // Inside a sub-topology.
    let (o, ev) = run_with_events(
        "models/parallel_hybrid.ron",
        "Events([(at: Time(1.0), target: \"edrive.motor.aux\", value: Value(1.0))])",
    );
    refused_at(&o, &ev, "1:9", &["\"motor\" has no input port \"aux\""]);
}

/// The clauses of an error line (`a: b: c`), each of which must appear once.
fn assert_no_repeated_clause(err: &str) {
    for line in err.lines() {
        let line = line.strip_prefix("error: ").unwrap_or(line);
        let clauses: Vec<&str> = line.split(": ").map(str::trim).collect();
        for (i, c) in clauses.iter().enumerate() {
            // Short clauses (a field name, "time") may legitimately recur.
            if c.len() < 12 {
                continue;
            }
            assert!(
                !clauses[i + 1..].contains(c),
                "clause {c:?} appears twice in {line:?}"
            );
            // Nor is a whole clause quoted again inside a later one.
            for later in &clauses[i + 1..] {
                assert!(
                    !(later.len() > c.len() && later.contains(c) && c.len() >= 24),
                    "clause {c:?} repeated inside {later:?} in {line:?}"
                );
            }
        }
    }
}

/// `text` with the first `from` replaced by `to` (the mutation must apply).
fn mutate(text: &str, from: &str, to: &str) -> Option<String> {
    text.contains(from).then(|| text.replacen(from, to, 1))
}

/// Every bundled model, mutated in many ways (duplicate names, unknown blocks and ports, wrong
/// kinds, bad parameters, broken syntax, bad cycles and event scripts, bad run options): each
/// load error on the CLI's stderr says every clause once.
#[test]
fn no_load_error_repeats_a_clause() {
    let dir = tempfile::tempdir().unwrap();
    let mut cases = 0;
    let mut failures = 0;
    let bad_csv = file(dir.path(), "bad.csv", "time_s,speed_mps\n0,0\n1,-3\n");
    let bad_grade = file(
        dir.path(),
        "grade.csv",
        "time_s,speed_mps,grade\n0,0,0\n1,1,5\n",
    );
    let bad_events = [
        "Events([(at: Time(1.0), target: \"drivr.pedal\", value: Value(0.5))])",
        "Events([(at: Time(1.0), target: \"driver.pedl\", value: Value(0.5))])",
        "Events([(at: Time(1.0), target: \"driver.pedal\", value: Flag(true))])",
        "Events([(at: Tme(1.0), target: \"driver.pedal\", value: Value(0.5))])",
        "Events([(at: Time(1.0), target: \"driver\", value: Value(0.5))])",
        "Events([(at: Distance(1.0), target: \"motor.request_w\", value: Value(0.5))])",
        "Events([(at: Time(1.0), target: \"edrive.motor.x\", value: Value(0.5))])",
    ];
    let bad_event_files: Vec<PathBuf> = bad_events
        .iter()
        .enumerate()
        .map(|(i, t)| file(dir.path(), &format!("ev{i}.ron"), t))
        .collect();
    for entry in std::fs::read_dir(repo("models")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "ron") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let stem = path.file_stem().unwrap().to_string_lossy().to_string();
        // The component names, in order.
        let names: Vec<&str> = text
            .match_indices("(\"")
            .filter_map(|(i, _)| {
                let rest = &text[i + 2..];
                let end = rest.find('"')?;
                rest[end..]
                    .starts_with("\", ")
                    .then(|| &rest[..end])
                    .filter(|n| !n.contains('.'))
            })
            .collect();
        let mut mutants: Vec<String> = Vec::new();
        if names.len() >= 2 {
            mutants.extend(mutate(
                &text,
                &format!("(\"{}\",", names[1]),
                &format!("(\"{}\",", names[0]),
            ));
        }
        for (from, to) in [
            ("Inverter(", "Invertor("),
            ("Motor(", "Motr("),
            ("Battery((", "Battery((bogus: 1.0, "),
            ("efficiency: ", "efficiency: -3.0, x: "),
            ("max_power_w: ", "max_power_w: -1.0 + "),
            ("initial_soc: ", "initial_soc: 1.5, z: "),
            (".dc_w\"", ".dc_x\""),
            (".speed_mps\"", ".soc\""),
            ("\"wheels.", "\"wheelz."),
            ("couplings: [", "couplings: [(\"a.b.c\", \"d\"), "),
            (
                "couplings: [",
                "couplings: [(\"battery.soc\", \"controller.demand_w\"), ",
            ),
            ("),", ")"),
            ("name:", "nam:"),
            (
                "components: [",
                "components: [(\"x\", Sub(File(\"missing.ron\"))), ",
            ),
            (
                "components: [",
                "components: [(\"x.y\", Inverter((efficiency: 0.9))), ",
            ),
        ] {
            mutants.extend(mutate(&text, from, to));
        }
        // A coupling removed: a required input left open.
        if let Some(i) = text.find("couplings: [") {
            if let Some(end) = text[i..].find("),") {
                let start = text[i..].find("(\"").map_or(i, |s| i + s);
                let mut m = text.clone();
                m.replace_range(start..i + end + 2, "");
                mutants.push(m);
            }
        }
        for (k, m) in mutants.iter().enumerate() {
            let p = file(dir.path(), &format!("{stem}_{k}.ron"), m);
            for args in [
                vec!["check", p.to_str().unwrap()],
                vec![
                    "run",
                    p.to_str().unwrap(),
                    "--cycle",
                    "udds",
                    "--until",
                    "2",
                ],
            ] {
                let o = evdevs(&args);
                cases += 1;
                if !o.status.success() {
                    failures += 1;
                    assert_no_repeated_clause(&stderr(&o));
                }
            }
        }
        // The model itself with bad cycles, event scripts and options.
        let model = path.to_str().unwrap();
        let mut runs: Vec<Vec<&str>> = vec![
            vec!["run", model, "--cycle", bad_csv.to_str().unwrap()],
            vec!["run", model, "--cycle", bad_grade.to_str().unwrap()],
            vec!["run", model, "--cycle", "uds"],
            vec!["run", model, "--cycle", "udds", "--until", "-1"],
            vec![
                "run", model, "--cycle", "udds", "--until", "1", "--sample", "0",
            ],
        ];
        for e in &bad_event_files {
            runs.push(vec![
                "run",
                model,
                "--cycle",
                "udds",
                "--until",
                "1",
                "--events",
                e.to_str().unwrap(),
            ]);
        }
        for args in runs {
            let o = evdevs(&args);
            cases += 1;
            if !o.status.success() {
                failures += 1;
                assert_no_repeated_clause(&stderr(&o));
            }
        }
    }
    // The mutations do break the models (else this test checks nothing).
    assert!(
        cases > 200 && failures * 10 > cases * 8,
        "{failures}/{cases}"
    );
}

/// A Bolt with a 200 Wh pack empties on UDDS.
fn tiny_bolt(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let m = mutate(
        &text,
        "capacity: EnergyWh(66000.0)",
        "capacity: EnergyWh(200.0)",
    )
    .expect("the Bolt's capacity");
    file(dir, "bolt_tiny.ron", &m)
}

#[test]
fn battery_depletion_warns_and_strict_fails() {
    let dir = tempfile::tempdir().unwrap();
    let model = tiny_bolt(dir.path());
    let summary = dir.path().join("s.json");
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: ") && err.contains("SOC floor"),
        "{err}"
    );
    assert!(err.contains("could not be delivered"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let w = s["warnings"].as_array().expect("warnings");
    let codes: Vec<&str> = w.iter().filter_map(|w| w["code"].as_str()).collect();
    assert!(codes.contains(&"battery_depleted"), "{w:?}");
    assert!(codes.contains(&"unserved_energy"), "{w:?}");
    let t = w[0]["time_s"].as_f64().expect("the time of the floor");
    assert!(t > 0.0 && t < 1369.0, "{t}");
    // The human table says it too.
    let o = evdevs(&["run", model.to_str().unwrap(), "--cycle", "udds"]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("warning: a battery reached its SOC floor"),
        "{table}"
    );
    // --strict: an error, no outputs.
    let out = dir.path().join("strict.csv");
    let strict_summary = dir.path().join("strict.json");
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--strict",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        strict_summary.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--strict"), "{}", stderr(&o));
    assert!(!out.exists() && !strict_summary.exists());
    // The bundled Bolt warns about nothing, and --strict lets it through.
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--strict",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["warnings"], serde_json::json!([]));
}

#[test]
fn fuel_exhaustion_warns() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("models/series_hybrid.ron")).unwrap();
    let m = mutate(
        &text,
        "initial_fuel_kg: Some(30.0)",
        "initial_fuel_kg: Some(0.05)",
    )
    .expect("the tank");
    let model = file(dir.path(), "sh.ron", &m);
    let summary = dir.path().join("s.json");
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("fuel tank ran empty"), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let w = &s["warnings"][0];
    assert_eq!(w["code"], "fuel_exhausted", "{s}");
    assert!(w["time_s"].as_f64().is_some_and(|t| t > 0.0), "{w}");
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--strict",
    ]);
    assert!(!o.status.success());
}

/// Walks `e`'s `source()` chain: no error's message contains its source's (the report would
/// print it twice).
fn assert_chain_says_each_once(e: &(dyn std::error::Error + 'static)) {
    let mut cur = e;
    while let Some(inner) = cur.source() {
        assert!(
            !cur.to_string().contains(&inner.to_string()),
            "{cur} quotes and returns its source {inner}"
        );
        cur = inner;
    }
}

/// The library's errors that quote the error they wrap do not also return it from `source()`
/// (the remaining cases of reproduction 9: a battery's `battery.…` and `method: …`, the
/// Wheels' `road_load.…` and `wheels integration: …`, a run's `recording the time series: …`,
/// a battery table's `efficiency: …`).
#[test]
fn library_errors_quote_their_cause_once() {
    use evdevs::ode::HybridError;
    use evdevs::powertrain::{BatteryError, BatteryParams, WheelsError};
    let errors: Vec<Box<dyn std::error::Error>> = vec![
        Box::new(BatteryError::from(HybridError::Step(0.0))),
        Box::new(WheelsError::from(HybridError::Horizon)),
        Box::new(evdevs::run::RunError::from(
            evdevs::report::ReportError::Csv("bad".into()),
        )),
    ];
    for e in &errors {
        assert!(e.source().is_none(), "{e} returns its source");
        assert_chain_says_each_once(e.as_ref());
    }
    // Parameter errors of every bundled model's battery and wheels, mutated.
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let mut seen = 0;
    for (from, to) in [
        ("soc_min: 0.", "soc_min: -1."),
        (
            "efficiency: ",
            "efficiency: Map(x: [0.0, 0.0], eff: [0.5, 0.5]), e: ",
        ),
        ("mass_kg: ", "mass_kg: -1.0, m: "),
    ] {
        let Some(m) = mutate(&text, from, to) else {
            continue;
        };
        let dir = tempfile::tempdir().unwrap();
        let p = file(dir.path(), "m.ron", &m);
        let opts = evdevs::topology::LoadOptions {
            cycle: Some(evdevs::cycle::DriveCycle::bundled("udds").unwrap()),
            ..Default::default()
        };
        if let Err(e) = evdevs::topology::load(&p, &opts) {
            seen += 1;
            assert_chain_says_each_once(&e);
        }
    }
    assert!(seen > 0);
    let p: BatteryParams = ron::from_str(
        "(initial_soc: 0.5, battery: (capacity: EnergyWh(1000.0), ocv: Constant(300.0), efficiency: Map(x: [0.0, 0.0], eff: [0.5, 0.5])))",
    )
    .or_else(|_| {
        ron::from_str::<BatteryParams>(
            "(initial_soc: 0.5, battery: (capacity: EnergyWh(1000.0), ocv: Constant(300.0), soc_min: -1.0))",
        )
    })
    .expect("battery params");
    let e = p.validate().expect_err("invalid battery");
    assert_chain_says_each_once(&e);
    assert!(std::error::Error::source(&e).is_none(), "{e}");
}

/// Regression (issue 10's adversarial test): a car stuck in wheelspin (grip set absurdly
/// low) reported 0 Wh/km over 0 km with no word; it now warns that it missed the trace and
/// hardly moved, and `--strict` fails it.
#[test]
fn a_car_that_misses_its_trace_warns_and_strict_fails() {
    let dir = tempfile::tempdir().unwrap();
    let bolt = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bev_bolt.ron"),
    )
    .unwrap();
    assert_eq!(bolt.matches("friction_coef: 0.7,").count(), 1);
    let stuck = dir.path().join("stuck.ron");
    std::fs::write(
        &stuck,
        bolt.replace("friction_coef: 0.7,", "friction_coef: 0.001,"),
    )
    .unwrap();
    let summary = dir.path().join("s.json");
    let bin = env!("CARGO_BIN_EXE_evdevs");
    let args = |strict: bool| {
        let mut a = vec![
            "run".to_string(),
            stuck.display().to_string(),
            "--cycle".into(),
            "udds".into(),
            "--until".into(),
            "200".into(),
            "--summary".into(),
            summary.display().to_string(),
        ];
        if strict {
            a.push("--strict".into());
        }
        a
    };
    let o = std::process::Command::new(bin)
        .args(args(false))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("missed"), "{err}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let codes: Vec<&str> = json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|w| w["code"].as_str())
        .collect();
    assert!(!codes.is_empty(), "{json}");
    std::fs::remove_file(&summary).unwrap();
    let o = std::process::Command::new(bin)
        .args(args(true))
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(!summary.exists(), "--strict writes nothing");
}

/// Regression (issue 11's adversarial test): a negative aux load by event was accepted (only
/// "finite" was checked for power ports) and booked negative sources; the block's own range
/// (`aux_w ≥ 0`, as the parameter) applies to events too.
#[test]
fn a_negative_aux_load_by_event_is_refused() {
    let (o, ev) = run_with_events(
        "models/series_hybrid.ron",
        "Events([(at: Time(10.0), target: \"battery.aux_w\", value: Value(-1e6))])\n",
    );
    refused_at(&o, &ev, "1:9", &["battery.aux_w", "[0, inf]", "-1000000"]);
}

/// Regression (issue 11's adversarial test): a pedal held at 0 by an event kept the car
/// still while the summary said `max_trace_miss_mps: 0` (the Driver measures only while it
/// follows the cycle); the trace miss now also comes from the samples, and the run warns.
#[test]
fn a_pedal_held_at_zero_shows_in_the_trace_miss_and_warns() {
    let dir = tempfile::tempdir().unwrap();
    let ev = file(
        dir.path(),
        "ev.ron",
        "Events([(at: Time(10.0), target: \"driver.pedal\", value: Value(0.0))])\n",
    );
    let summary = dir.path().join("s.json");
    let o = evdevs(&[
        "run",
        repo("models/series_hybrid.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--until",
        "300",
        "--events",
        ev.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    let miss = json["max_trace_miss_mps"].as_f64().unwrap();
    assert!(miss > 10.0, "{miss}");
    assert!(stderr(&o).contains("missed"), "{}", stderr(&o));
}
