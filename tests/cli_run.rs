//! End-to-end tests of `evdevs run`, `check` and `graph`, and a table of malformed inputs, each
//! with the error it must produce: a clear message, a non-zero exit, no panic, no output file.

use std::path::{Path, PathBuf};

#[path = "regressions/support.rs"]
mod support;
use support::*;

/// The ledger must close to this relative error on a bundled model.
const BALANCE_TOL: f64 = 1e-6;

#[test]
fn run_writes_summary_series_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (s, c, p) = (
        dir.path().join("s.json"),
        dir.path().join("s.csv"),
        dir.path().join("p.svg"),
    );
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--until",
        "200",
        "--summary",
        s.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
        "--plot",
        p.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
    for key in [
        "duration_s",
        "distance_km",
        "battery_dc_energy_kwh",
        "battery_wh_per_km",
        "fuel_l",
        "fuel_l_per_100km",
        "soc_initial",
        "soc_final",
        "max_trace_miss_mps",
        "energy_balance_rel_error",
        "events",
        "wall_s",
    ] {
        assert!(v.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(v["duration_s"].as_f64(), Some(200.0));
    assert!(v["energy_balance_rel_error"].as_f64().unwrap() <= BALANCE_TOL);
    assert!(v["distance_km"].as_f64().unwrap() > 0.5);
    let csv = std::fs::read_to_string(&c).unwrap();
    let mut lines = csv.lines();
    assert!(lines
        .next()
        .unwrap()
        .starts_with("time_s,target_mps,speed_mps"));
    assert_eq!(lines.count(), 201, "one row per second, 0..=200");
    let svg = std::fs::read_to_string(&p).unwrap();
    assert!(svg.contains("<svg") && svg.contains("Speed vs target"));
}

#[test]
fn run_without_summary_prints_the_human_table() {
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "hwfet",
        "--until",
        "60",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("distance") && out.contains("energy balance"),
        "{out}"
    );
}

#[test]
fn check_prints_the_flattened_tree_and_graph_prints_dot() {
    let o = evdevs(&["check", repo("models/bev_bolt.ron").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("bev_bolt.battery [Battery]") && out.contains("-> bev_bolt.controller.soc"),
        "{out}"
    );
    let o = evdevs(&["graph", repo("models/bev_bolt.ron").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dot = String::from_utf8_lossy(&o.stdout);
    assert!(
        dot.starts_with("digraph") && dot.contains("\"bev_bolt.motor\" -> \"bev_bolt.wheels\""),
        "{dot}"
    );
}

#[test]
fn trace_json_writes_one_json_object_per_line() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.jsonl");
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--until",
        "2",
        "--trace-json",
        t.to_str().unwrap(),
        "--summary",
        dir.path().join("s.json").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&t).unwrap();
    assert!(text.lines().count() > 10);
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("each line is JSON");
        assert_eq!(v["target"], "evdevs::devs");
    }
    assert!(text.contains("\"sender\":\"bev_bolt.wheels\""));
}

/// Write `text` to a file in `dir` and return its path.
#[test]
fn malformed_inputs_fail_cleanly_with_a_precise_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bolt = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let truncated = &bolt[..bolt.len() / 2];
    let typo_block = bolt.replacen("Motor(", "Motr(", 1);
    let typo_port = bolt.replacen("\"motor.shaft_w\"", "\"motor.shaft\"", 1);
    let negative_mass = bolt.replacen("mass_kg: 1626.129", "mass_kg: -1626.129", 1);
    let nan_mass = bolt.replacen("mass_kg: 1626.129", "mass_kg: NaN", 1);
    let unknown_field = bolt.replacen("mass_kg: 1626.129", "mass_kg: 1626.129, colour: 3.0", 1);
    let bolt_path = repo("models/bev_bolt.ron").display().to_string();
    let cases: Vec<(&str, Vec<String>, &[&str])> = vec![
        (
            // Rounds to 0 ps: used to loop forever.
            "sample period below 1 ps",
            [
                "run", &bolt_path, "--cycle", "udds", "--until", "1", "--sample", "1e-13",
            ]
            .map(String::from)
            .to_vec(),
            &["--sample", "0.0000000000001", "positive"],
        ),
        (
            "missing topology",
            vec!["run".into(), d.join("nope.ron").display().to_string()],
            &["nope.ron", "cannot read"],
        ),
        (
            "truncated RON",
            vec![
                "run".into(),
                file(d, "t.ron", truncated).display().to_string(),
                "--cycle".into(),
                "udds".into(),
            ],
            &["t.ron:"],
        ),
        (
            "unknown block",
            vec![
                "check".into(),
                file(d, "b.ron", &typo_block).display().to_string(),
            ],
            &["b.ron:", "Motr", "did you mean `Motor`"],
        ),
        (
            "unknown port",
            vec![
                "check".into(),
                file(d, "p.ron", &typo_port).display().to_string(),
            ],
            &["p.ron", "shaft", "did you mean \"shaft_w\""],
        ),
        (
            "negative mass",
            vec![
                "check".into(),
                file(d, "m.ron", &negative_mass).display().to_string(),
            ],
            &["m.ron", "wheels", "mass_kg"],
        ),
        (
            "NaN mass",
            vec![
                "check".into(),
                file(d, "n.ron", &nan_mass).display().to_string(),
            ],
            &["n.ron", "mass_kg"],
        ),
        (
            "unknown field",
            vec![
                "check".into(),
                file(d, "f.ron", &unknown_field).display().to_string(),
            ],
            &["f.ron:", "colour"],
        ),
        (
            "missing cycle file",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
                "--cycle".into(),
                d.join("none.csv").display().to_string(),
            ],
            &["none.csv"],
        ),
        (
            "unknown cycle name",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
                "--cycle".into(),
                "udsd".into(),
            ],
            &["udsd", "udds"],
        ),
        (
            "empty cycle",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
                "--cycle".into(),
                file(d, "e.csv", "time_s,speed_mps\n").display().to_string(),
            ],
            &["e.csv"],
        ),
        (
            "non-monotonic cycle",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
                "--cycle".into(),
                file(d, "nm.csv", "time_s,speed_mps\n0,0\n2,1\n1,2\n")
                    .display()
                    .to_string(),
            ],
            &["nm.csv:4"],
        ),
        (
            "no cycle for a driver",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
            ],
            &["cycle"],
        ),
        (
            "bad event script",
            vec![
                "run".into(),
                repo("models/bev_bolt.ron").display().to_string(),
                "--cycle".into(),
                "udds".into(),
                "--events".into(),
                file(
                    d,
                    "ev.ron",
                    "Events([(at: Time(1.0), target: \"drivr.pedal\", value: Value(0.5))])",
                )
                .display()
                .to_string(),
            ],
            &["drivr", "did you mean \"driver\""],
        ),
    ];
    for (what, args, needles) in cases {
        let out_json = d.join(format!("{}.json", what.replace(' ', "_")));
        let mut args: Vec<String> = args;
        if args[0] == "run" {
            args.push("--summary".into());
            args.push(out_json.display().to_string());
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = evdevs(&refs);
        let err = stderr(&o);
        assert!(!o.status.success(), "{what}: expected failure, got success");
        assert!(!err.contains("panicked"), "{what}: panicked: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: stderr lacks {n:?}: {err}");
        }
        assert!(!out_json.exists(), "{what}: an output file was written");
    }
}

/// Regression: `Rk45(rtol: 0.0, atol: 1e-300)` passed validation and panicked at run time in
/// the hybrid layer; a model whose integration fails at run time panicked too. Now the first is
/// rejected at load naming the component and the field; the second (a thermal time constant
/// far below the RK4 step, which blew up) stopped with the model path and the time, and since
/// issue 11 is refused at load, naming the step and the time constant (the run-time failure
/// path is tested in `tests/ode_hybrid.rs`); neither panics, and no message is printed twice.
#[test]
fn impossible_tolerances_are_refused_at_load_and_integration_failures_name_model_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bolt = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let zero_rtol = bolt.replacen("method: Rk4,", "method: Rk45(rtol: 0.0, atol: 1e-300),", 1);
    assert_ne!(zero_rtol, bolt);
    let series = std::fs::read_to_string(repo("models/series_hybrid.ron")).unwrap();
    // A thermal time constant of 0.1 ms under 0.1 s RK4 steps: the temperature blows up.
    let stiff = series
        .replacen(
            "heat_capacity_j_per_k: 80000.0",
            "heat_capacity_j_per_k: 1.0",
            1,
        )
        .replacen(
            "thermal_resistance_k_per_w: 0.05",
            "thermal_resistance_k_per_w: 0.0001",
            1,
        );
    assert_ne!(stiff, series);
    let cases: [(&str, String, &[&str]); 2] = [
        (
            "rtol 0",
            file(d, "r.ron", &zero_rtol).display().to_string(),
            &["r.ron", "bev_bolt.wheels", "method.rtol"],
        ),
        (
            "stiff battery",
            file(d, "s.ron", &stiff).display().to_string(),
            &["series_hybrid.battery", "h_max_s = 0.1", "time constant"],
        ),
    ];
    for (what, path, needles) in cases {
        let summary = d.join("summary.json");
        let o = evdevs(&[
            "run",
            &path,
            "--cycle",
            "udds",
            "--summary",
            summary.to_str().unwrap(),
        ]);
        let err = stderr(&o);
        assert!(!o.status.success(), "{what}: succeeded");
        assert!(!err.contains("panicked"), "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: stderr lacks {n:?}: {err}");
        }
        assert!(!summary.exists(), "{what}: wrote a summary");
        // Each cause once (the chain used to repeat messages quoted by their wrapper).
        let first_line = err.lines().next().unwrap_or_default();
        let cause = first_line.rsplit(": ").next().unwrap_or_default();
        assert_eq!(first_line.matches(cause).count(), 1, "{what}: {first_line}");
    }
}

/// Regression: `evdevs check models/bev_bolt.ron | head -1` panicked in `println!` when the
/// reader closed the pipe. Every subcommand writing to stdout now stops quietly.
#[test]
fn a_closed_stdout_ends_quietly() {
    use std::process::{Command, Stdio};
    let bolt = repo("models/bev_bolt.ron");
    let bolt = bolt.to_str().unwrap();
    let cases: [&[&str]; 4] = [
        &["check", bolt],
        &["graph", bolt],
        &["run", bolt, "--cycle", "udds", "--until", "5"],
        &["devstone", "--kind", "li", "--depth", "3", "--width", "3"],
    ];
    for args in cases {
        let mut child = Command::new(env!("CARGO_BIN_EXE_evdevs"))
            .args(args)
            .env_remove("RUST_LOG")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Close the reading end before the command writes anything.
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(o.status.success(), "{args:?}: {:?} {err}", o.status);
        assert!(err.is_empty(), "{args:?}: quiet, got {err}");
    }
}

/// Regression: log lines on a stderr that is not a terminal carried ANSI colour codes.
#[test]
fn trace_output_has_no_colour_codes_off_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_evdevs"))
        .args([
            "run",
            repo("models/bev_bolt.ron").to_str().unwrap(),
            "--cycle",
            "udds",
            "--until",
            "1",
            "--summary",
            dir.path().join("s.json").to_str().unwrap(),
        ])
        .env("RUST_LOG", "evdevs::devs=trace")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("transition"), "the trace is on: {err:.300}");
    assert!(!err.contains('\u{1b}'), "no escape codes: {err:.300}");
}

/// Regression: a coupling error printed its message twice (the error quoted its source and
/// also returned it from `source()`). Each message appears once on the command line, and
/// no error in a chain repeats the one it wraps.
#[test]
fn each_error_message_appears_once() {
    let dir = tempfile::tempdir().unwrap();
    let p = file(
        dir.path(),
        "t.ron",
        "(name: \"t\", components: [(\"a\", Inverter((efficiency: 0.9))), (\"b\", Inverter((efficiency: 0.9)))],\n couplings: [(\"a.dc_w\", \"b.acw\")])",
    );
    let o = evdevs(&["check", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert_eq!(err.matches("has no input port \"acw\"").count(), 1, "{err}");

    // The library's errors: a message never contains its source's.
    let errors: Vec<Box<dyn std::error::Error>> = vec![
        Box::new(
            evdevs::topology::load(&p, &Default::default())
                .err()
                .expect("a coupling error"),
        ),
        Box::new(evdevs::topology::parse_file(&dir.path().join("missing.ron")).unwrap_err()),
        Box::new(evdevs::cycle::DriveCycle::from_path(dir.path().join("missing.csv")).unwrap_err()),
    ];
    for e in errors {
        let mut cur: &dyn std::error::Error = e.as_ref();
        while let Some(inner) = cur.source() {
            assert!(
                !cur.to_string().contains(&inner.to_string()),
                "{cur} repeats its source {inner}"
            );
            cur = inner;
        }
    }
}

/// Regression: `evdevs graph` drew sub-topologies flat and did not escape names.
#[test]
fn graph_draws_one_cluster_per_sub_topology_and_escapes_names() {
    let dir = tempfile::tempdir().unwrap();
    let p = file(
        dir.path(),
        "nest.ron",
        r#"(name: "n", components: [
            ("outer", Sub(Inline((name: "o", inputs: [(name: "x", kind: "power_w")],
                outputs: [(name: "d", kind: "power_w")], components: [
                ("inner", Sub(Inline((name: "i", inputs: [(name: "x", kind: "power_w")],
                    outputs: [(name: "d", kind: "power_w")],
                    components: [("inv", Inverter((efficiency: 0.9)))],
                    couplings: [("x", "inv.ac_w"), ("inv.dc_w", "d")])))),
            ], couplings: [("x", "inner.x"), ("inner.d", "d")])))),
            ("q\"uo\\te", Inverter((efficiency: 0.9))),
        ], inputs: [(name: "y", kind: "power_w")], outputs: [(name: "d", kind: "power_w")],
        couplings: [("y", "q\"uo\\te.ac_w"), ("q\"uo\\te.dc_w", "outer.x"), ("outer.d", "d")])"#,
    );
    let o = evdevs(&["graph", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dot = String::from_utf8_lossy(&o.stdout);
    let outer = dot.find("subgraph \"cluster_n.outer\" {").expect(&dot);
    let inner = dot
        .find("subgraph \"cluster_n.outer.inner\" {")
        .expect(&dot);
    let node = dot.find("\"n.outer.inner.inv\" [label=").expect(&dot);
    assert!(outer < inner && inner < node, "{dot}");
    assert!(
        dot.contains("label=\"outer\";") && dot.contains("label=\"inner\";"),
        "{dot}"
    );
    // The node sits inside both clusters: both close after it.
    assert!(
        dot[node..].contains("[label=\"inv\\nInverter\"];\n    }\n  }\n"),
        "{dot}"
    );
    assert!(
        dot.contains(r#""n.q\"uo\\te" -> "n.outer.inner.inv""#),
        "{dot}"
    );
}

/// Regression: a distance-triggered event's trace said `port=out0`; both kinds of event now
/// name their target.
#[test]
fn traces_name_the_event_target() {
    let dir = tempfile::tempdir().unwrap();
    let ev = file(
        dir.path(),
        "ev.ron",
        "Events([(at: Time(20.0), target: \"genset.engine.aux_w\", value: Value(3000.0)),
                 (at: Distance(30.0), target: \"battery.aux_w\", value: Value(900.0))])",
    );
    let t = dir.path().join("t.jsonl");
    let o = evdevs(&[
        "run",
        repo("tests/data/parts/series_genset.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--until",
        "60",
        "--events",
        ev.to_str().unwrap(),
        "--trace-json",
        t.to_str().unwrap(),
        "--summary",
        dir.path().join("s.json").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&t).unwrap();
    let line = |port: &str| {
        text.lines()
            .find(|l| l.contains(&format!("\"port\":\"{port}\"")))
            .unwrap_or_else(|| panic!("no message on {port}"))
            .to_string()
    };
    let timed = line("genset:engine:aux_w");
    assert!(
        timed.contains("\"receiver\":\"series_hybrid.genset.engine.aux_w\""),
        "{timed}"
    );
    let distance = line("battery:aux_w");
    assert!(
        distance.contains("\"sender\":\"series_hybrid.event_script\""),
        "{distance}"
    );
    assert!(!text.contains("\"port\":\"out0\""));
}

/// The Bolt with its Wheels integrated by explicit Euler steps of 1 s: the kinetic energy no
/// longer follows the booked flows and the ledger misses by ~1e-4 on UDDS.
fn unbalanced_bolt(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let euler = text.replacen("method: Rk4,", "method: Euler,", 1);
    assert_ne!(euler, text);
    let p = dir.join("bolt_euler.ron");
    std::fs::write(&p, euler).unwrap();
    p
}

#[test]
fn an_unbalanced_run_fails_naming_the_components_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let model = unbalanced_bolt(dir.path());
    let (s, c) = (dir.path().join("s.json"), dir.path().join("s.csv"));
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--summary",
        s.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("the energy ledger does not close"), "{err}");
    assert!(err.contains("bev_bolt.wheels [Wheels]"), "{err}");
    assert!(err.contains("bev_bolt.battery [Battery]"), "{err}");
    assert!(err.contains("--allow-unbalanced"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!s.exists() && !c.exists(), "a failed run writes no output");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "no temporary files"
    );
}

#[test]
fn allow_unbalanced_runs_writes_the_outputs_and_warns() {
    let dir = tempfile::tempdir().unwrap();
    let model = unbalanced_bolt(dir.path());
    let (s, c) = (dir.path().join("s.json"), dir.path().join("s.csv"));
    let o = evdevs(&[
        "run",
        model.to_str().unwrap(),
        "--cycle",
        "udds",
        "--allow-unbalanced",
        "--summary",
        s.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
    ]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.starts_with("warning: "), "{err}");
    assert!(err.contains("bev_bolt.wheels [Wheels]"), "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
    assert!(v["energy_balance_rel_error"].as_f64().unwrap() > BALANCE_TOL);
    assert!(c.is_file());
    // A balanced run prints no warning with or without the flag.
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "hwfet",
        "--allow-unbalanced",
        "--summary",
        s.to_str().unwrap(),
    ]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
}

/// `evdevs graph` marks the summing inputs (a DcBus's `load_w` takes both inverters) and
/// draws no other input as summing.
#[test]
fn graph_marks_summing_inputs() {
    let o = evdevs(&["graph", repo("models/bev_awd.ron").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dot = String::from_utf8_lossy(&o.stdout);
    let summed: Vec<&str> = dot.lines().filter(|l| l.contains('Σ')).collect();
    assert_eq!(summed.len(), 2, "{dot}");
    for l in &summed {
        assert!(l.contains("-> Σ load_w") && l.contains("style=bold"), "{l}");
        assert!(
            l.contains("inverter_front") || l.contains("inverter_rear"),
            "{l}"
        );
    }
}

/// `evdevs check --events` checks an event script against the topology (it was run-only).
#[test]
fn check_takes_an_event_script_and_refuses_a_wrong_value_type() {
    let dir = tempfile::tempdir().unwrap();
    let ev = file(
        dir.path(),
        "ev.ron",
        "Events([(at: Time(10.0), target: \"battery.aux_w\", value: Flag(true))])\n",
    );
    let model = repo("models/series_hybrid.ron");
    let o = evdevs(&[
        "check",
        model.to_str().unwrap(),
        "--events",
        ev.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("ev.ron:1:") && err.contains("Flag(true)"),
        "{err}"
    );
    let good = repo("models/events/example.ron");
    let o = evdevs(&[
        "check",
        model.to_str().unwrap(),
        "--events",
        good.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `evdevs run --set PATH=VALUE` overrides a parameter as written in RON (issue 12, item 1):
/// a heavier Bolt uses more; an unknown field gets a did-you-mean; a value out of range and a
/// malformed override are refused naming the `--set`.
#[test]
fn set_overrides_a_parameter_and_refuses_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let bolt = repo("models/bev_bolt.ron");
    let wh = |extra: &[&str]| {
        let s = dir.path().join("s.json");
        let mut args = vec![
            "run",
            bolt.to_str().unwrap(),
            "--cycle",
            "udds",
            "--until",
            "300",
            "--summary",
            s.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = evdevs(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
        j["battery_wh_per_km"].as_f64().unwrap()
    };
    let (base, heavy) = (wh(&[]), wh(&["--set", "wheels.road_load.mass_kg=2500.0"]));
    assert!(heavy > base * 1.05, "{heavy} vs {base}");
    for (set, words) in [
        (
            "wheels.road_load.mass_kgg=1.0",
            &["did you mean \"mass_kg\""][..],
        ),
        (
            "battery.initial_soc=1.5",
            &["--set battery.initial_soc=1.5", "initial_soc = 1.5"][..],
        ),
        ("nope", &["expected PATH=VALUE"][..]),
        ("motor.max_power_w=true", &["motor.max_power_w"][..]),
    ] {
        let o = evdevs(&[
            "run",
            bolt.to_str().unwrap(),
            "--cycle",
            "udds",
            "--set",
            set,
        ]);
        assert!(!o.status.success(), "{set} accepted");
        let err = stderr(&o);
        for w in words {
            assert!(err.contains(w), "{set}: {err}");
        }
    }
}

/// Regression (review): each `--set` was validated on its own, so the order of the flags
/// decided whether a valid final setup was accepted; and two outputs to /dev/null were
/// refused as the same file.
#[test]
fn set_order_does_not_matter_and_outputs_may_all_go_to_dev_null() {
    let bolt = repo("models/bev_bolt.ron");
    let b = bolt.to_str().unwrap();
    for sets in [
        ["battery.battery.soc_max=0.5", "battery.initial_soc=0.4"],
        ["battery.initial_soc=0.4", "battery.battery.soc_max=0.5"],
    ] {
        let o = evdevs(&[
            "run", b, "--cycle", "udds", "--until", "10", "--set", sets[0], "--set", sets[1],
        ]);
        assert!(o.status.success(), "{sets:?}: {}", stderr(&o));
    }
    if std::path::Path::new("/dev/null").exists() {
        let o = evdevs(&[
            "run",
            b,
            "--cycle",
            "udds",
            "--until",
            "10",
            "--out",
            "/dev/null",
            "--summary",
            "/dev/null",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
}
