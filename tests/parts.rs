//! Reusable parts: sub-topology files included with parameter overrides
//! (`Sub(File(path: …, set: {…}))`), event targets inside sub-topologies, and nesting that
//! changes nothing (a flat model and the same model nested give identical runs).

use std::path::{Path, PathBuf};

use evdevs::cycle::DriveCycle;
use evdevs::run::{self, RunOptions, RunResult};
use evdevs::topology::{self, EventScript, LoadOptions, TopologyError};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn udds(events: Option<EventScript>) -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled("udds").expect("bundled udds")),
        events,
        ..LoadOptions::default()
    }
}

fn run_file(path: &Path, events: Option<EventScript>, until_s: f64) -> RunResult {
    let mut model = topology::load(path, &udds(events)).unwrap_or_else(|e| panic!("{e}"));
    run::run(
        &mut model,
        &RunOptions {
            until_s: Some(until_s),
            sample_s: 1.0,
            ..RunOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn rows(r: &RunResult) -> Vec<Vec<u64>> {
    r.series
        .iter_rows()
        .map(|row| row.iter().map(|x| x.to_bits()).collect())
        .collect()
}

/// Writes `text` as `name` in a fresh directory next to a copy of the genset part.
fn with_genset(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        root().join("tests/data/parts/genset.ron"),
        dir.path().join("genset.ron"),
    )
    .unwrap();
    let p = dir.path().join(name);
    std::fs::write(&p, text).unwrap();
    (dir, p)
}

fn genset_top() -> String {
    std::fs::read_to_string(root().join("tests/data/parts/series_genset.ron")).unwrap()
}

/// The part's engine is 50 kW; the including file sets 60 kW: the run is the flat series
/// hybrid's, bit for bit (the Controller plans with the overridden engine too).
#[test]
fn a_part_with_set_runs_like_the_flat_model() {
    let flat = run_file(&root().join("models/series_hybrid.ron"), None, 700.0);
    let part = run_file(
        &root().join("tests/data/parts/series_genset.ron"),
        None,
        700.0,
    );
    assert!(part.summary.fuel_kg > 0.0, "the engine ran");
    assert_eq!(rows(&flat), rows(&part));
    // Without the override the part's own 50 kW engine is used, and the run differs.
    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace("set: {\"engine.max_power_w\": \"60000.0\"},", "set: {},"),
    );
    let model = topology::load(&p, &udds(None)).unwrap();
    assert!(model
        .blocks
        .iter()
        .any(|b| b.path.ends_with("genset.engine")));
    let plain = run_file(&p, None, 700.0);
    assert_ne!(rows(&flat), rows(&plain));
}

/// The old form `Sub(File("x.ron"))` still works.
#[test]
fn the_old_file_form_still_loads() {
    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace(
            "Sub(File(\n            path: \"genset.ron\",\n            set: {\"engine.max_power_w\": \"60000.0\"},\n        ))",
            "Sub(File(\"genset.ron\"))",
        ),
    );
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("Sub(File(\"genset.ron\"))"), "{text}");
    topology::load(&p, &udds(None)).unwrap_or_else(|e| panic!("{e}"));
}

fn load_err(p: &Path, events: Option<EventScript>) -> String {
    match topology::load(p, &udds(events)) {
        Ok(_) => panic!("{} loaded", p.display()),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_bad_set_key_names_the_including_file_line_and_what_exists() {
    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace("engine.max_power_w", "engine.max_pwr_w"),
    );
    let m = load_err(&p, None);
    let line = genset_top()
        .lines()
        .position(|l| l.contains("engine.max_power_w"))
        .unwrap()
        + 1;
    assert!(m.starts_with(&format!("{}:{line}:", p.display())), "{m}");
    assert!(m.contains("set \"engine.max_pwr_w\""), "{m}");
    assert!(m.contains("did you mean \"max_power_w\""), "{m}");
    assert!(m.contains("\"idle_fuel_w\""), "{m}");

    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace("engine.max_power_w", "engien.max_power_w"),
    );
    let m = load_err(&p, None);
    assert!(m.contains("no component \"engien\" in \"genset\""), "{m}");
    assert!(m.contains("did you mean \"engine\""), "{m}");
    assert!(m.contains("\"generator\""), "{m}");

    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace("\"60000.0\"", "\"Some(60000.0)\""),
    );
    let m = load_err(&p, None);
    assert!(m.contains("engine.max_power_w"), "{m}");
    assert!(m.contains("float"), "{m}");

    // An unknown field of the inclusion itself is refused with the fields that exist.
    let (_dir, p) = with_genset("t.ron", &genset_top().replace("set: {", "sett: {"));
    let m = load_err(&p, None);
    assert!(m.contains("sett") && m.contains("set"), "{m}");
}

fn script(text: &str) -> EventScript {
    EventScript::parse(text, Path::new("ev.ron")).unwrap_or_else(|e| panic!("{e}"))
}

/// Regression: a target inside a sub-topology was refused (`must be "component.port"`).
#[test]
fn events_reach_ports_inside_sub_topologies() {
    let top = root().join("tests/data/parts/series_genset.ron");
    let base = run_file(&top, None, 700.0);
    // The engine's aux load, from 100 s: more fuel. By time and by distance.
    for at in ["Time(100.0)", "Distance(300.0)"] {
        let ev = script(&format!(
            "Events([(at: {at}, target: \"genset.engine.aux_w\", value: Value(3000.0))])"
        ));
        let r = run_file(&top, Some(ev), 700.0);
        assert!(
            r.summary.fuel_kg > base.summary.fuel_kg,
            "{at}: {} vs {}",
            r.summary.fuel_kg,
            base.summary.fuel_kg
        );
    }
    // Both kinds at the same target, and a top-level target, together.
    let ev = script(
        "Events([(at: Time(100.0), target: \"genset.engine.aux_w\", value: Value(3000.0)),
                 (at: Distance(300.0), target: \"genset.engine.aux_w\", value: Value(0.0)),
                 (at: Time(50.0), target: \"battery.aux_w\", value: Value(900.0))])",
    );
    topology::load(&top, &udds(Some(ev))).unwrap_or_else(|e| panic!("{e}"));
}

/// Regression: inside an inline sub-topology too, and the flat model with the same event
/// gives the same run.
#[test]
fn an_event_inside_an_inline_sub_topology_equals_the_flat_one() {
    let nested = root().join("models/parallel_hybrid.ron");
    let flat = flat_parallel_hybrid();
    let ev = |target: &str| {
        Some(script(&format!(
            "Events([(at: Time(60.0), target: \"{target}\", value: Value(2500.0))])"
        )))
    };
    let a = run_file(&nested, ev("edrive.battery.aux_w"), 400.0);
    let b = run_file(flat.1.as_path(), ev("battery.aux_w"), 400.0);
    let none = run_file(&nested, None, 400.0);
    assert_eq!(rows(&a), rows(&b));
    assert_ne!(rows(&a), rows(&none));
}

#[test]
fn bad_event_targets_name_the_script_and_the_event() {
    let top = root().join("tests/data/parts/series_genset.ron");
    let cases = [
        ("genset.engien.aux_w", "no component \"engien\""),
        ("genset.engine.aux", "has no input port \"aux\""),
        ("genset.aux_w", "is a sub-topology"),
        ("battery.x.aux_w", "is a Battery block, not a sub-topology"),
        ("gneset.engine.aux_w", "did you mean \"genset\""),
        // A second port of a block another event reaches is checked too.
        ("driver.pedl", "did you mean \"pedal\""),
    ];
    for (target, want) in cases {
        let ev = script(&format!(
            "Events([(at: Time(1.0), target: \"driver.pedal\", value: Release),
                     (at: Time(5.0), target: \"{target}\", value: Value(1.0))])"
        ));
        let m = load_err(&top, Some(ev));
        assert!(
            // The event's line and column in the script (issue 11, reproduction 8).
            m.starts_with(&format!("ev.ron:2:22: events[1] (target \"{target}\"): ")),
            "{m}"
        );
        assert!(m.contains(want), "{target}: {m}");
    }
    match EventScript::parse(
        "Events([(at: Time(1.0), target: \"genset..aux_w\", value: Release)])",
        Path::new("ev.ron"),
    ) {
        Err(e @ TopologyError::Event { .. }) => {
            assert!(e.to_string().starts_with("ev.ron:1:9: events[0]"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

/// `models/parallel_hybrid.ron` with its inline `edrive` taken apart: the same components in
/// the same order, at the top level.
fn flat_parallel_hybrid() -> (tempfile::TempDir, PathBuf) {
    let text = std::fs::read_to_string(root().join("models/parallel_hybrid.ron")).unwrap();
    let start = text.find("        (\"edrive\", Sub(Inline((").unwrap();
    let comps = text[start..].find("            components: [").unwrap() + start;
    let comps_end = text[comps..]
        .find("            ],\n            couplings:")
        .unwrap()
        + comps;
    let end = text[start..].find(")))),\n").unwrap() + start + ")))),\n".len();
    let inner = &text[comps + "            components: [".len()..comps_end];
    let mut flat = format!("{}{}{}", &text[..start], inner, &text[end..]);
    for (a, b) in [
        ("\"edrive.request_w\"", "\"motor.request_w\""),
        ("\"edrive.shaft_w\"", "\"motor.shaft_w\""),
        ("\"edrive.soc\"", "\"battery.soc\""),
        ("\"edrive.max_discharge_w\"", "\"battery.max_discharge_w\""),
        ("\"edrive.max_charge_w\"", "\"battery.max_charge_w\""),
    ] {
        assert!(flat.contains(a), "{a}");
        flat = flat.replace(a, b);
    }
    flat = flat.replace(
        "    couplings: [\n",
        "    couplings: [\n        (\"motor.elec_w\", \"inverter.ac_w\"),\n        (\"inverter.dc_w\", \"battery.load_w\"),\n",
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("parallel_hybrid.ron");
    std::fs::write(&p, flat).unwrap();
    (dir, p)
}

/// MODELS.md once said the Controller cannot see components inside a sub-topology: it does
/// (the vehicle facts are searched depth first), so the nested and the flat parallel hybrid
/// give the same run, bit for bit.
#[test]
fn flat_and_nested_parallel_hybrid_are_identical() {
    let (_dir, flat) = flat_parallel_hybrid();
    let model = topology::load(&flat, &udds(None)).unwrap_or_else(|e| panic!("{e}"));
    assert!(model.sim.coupled_paths().len() == 1, "flat");
    let a = run_file(&root().join("models/parallel_hybrid.ron"), None, 1369.0);
    let b = run_file(&flat, None, 1369.0);
    assert!(a.summary.fuel_kg > 0.0);
    assert_eq!(rows(&a), rows(&b));
    assert_eq!(a.summary.soc_final, b.summary.soc_final);
}

/// The genset part one level deeper, inside an inline sub-topology `power`, without `set:`.
fn deep_genset_top() -> String {
    let top = genset_top()
        .replace("\"genset.request_w\"", "\"power.request_w\"")
        .replace("\"genset.on\"", "\"power.on\"")
        .replace("\"genset.elec_w\"", "\"power.elec_w\"")
        .replace("\"genset.fuel_w\"", "\"power.fuel_w\"");
    let a = "        (\"genset\", Sub(File(\n            path: \"genset.ron\",\n            set: {\"engine.max_power_w\": \"60000.0\"},\n        ))),\n";
    assert!(top.contains(a));
    top.replace(
        a,
        r#"        ("power", Sub(Inline((
            name: "power",
            inputs: [(name: "request_w", kind: "power_w"), (name: "on", kind: "flag")],
            outputs: [(name: "elec_w", kind: "power_w"), (name: "fuel_w", kind: "power_w")],
            components: [("genset", Sub(File("genset.ron")))],
            couplings: [
                ("request_w", "genset.request_w"),
                ("on", "genset.on"),
                ("genset.elec_w", "elec_w"),
                ("genset.fuel_w", "fuel_w"),
            ],
        )))),
"#,
    )
}

/// `apply_overrides` on a parsed file: a key through an inline sub-topology into a file one
/// (applied when that file is read), and an event three levels down.
#[test]
fn overrides_and_events_reach_any_depth() {
    let (_dir, p) = with_genset("deep.ron", &deep_genset_top());
    let flat = run_file(&root().join("models/series_hybrid.ron"), None, 700.0);
    let build = |key: &str, events: Option<EventScript>| {
        let mut f = topology::parse_file(&p).unwrap();
        topology::apply_overrides(&mut f, &[(key, "60000.0")])?;
        let mut model = topology::build(f, &p, &udds(events))?;
        Ok::<_, Box<dyn std::error::Error>>(
            run::run(
                &mut model,
                &RunOptions {
                    until_s: Some(700.0),
                    sample_s: 1.0,
                    ..RunOptions::default()
                },
            )
            .unwrap(),
        )
    };
    let deep = build("power.genset.engine.max_power_w", None).unwrap();
    assert_eq!(rows(&flat), rows(&deep));
    // Not applied: the part's own 50 kW.
    let e = build("power.genset.engine.idle_fuel_w", None).unwrap();
    assert_ne!(rows(&flat), rows(&e));
    // A bad key deep down is reported when the file is read, with the key as given.
    let e = build("power.genset.engien.max_power_w", None)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains(
            "set \"power.genset.engien.max_power_w\": no component \"engien\" in \"genset\""
        ),
        "{e}"
    );
    assert!(e.starts_with(&p.display().to_string()), "{e}");
    // Three levels down, by time.
    let ev = script(
        "Events([(at: Time(100.0), target: \"power.genset.engine.aux_w\", value: Value(3000.0))])",
    );
    let with = build("power.genset.engine.max_power_w", Some(ev)).unwrap();
    assert!(with.summary.fuel_kg > deep.summary.fuel_kg);
}

/// The bundled part `models/parts/genset.ron` included by two vehicles with different engine
/// powers: two different vehicles, each bit-identical to the flat series hybrid with that
/// engine power (the Controller plans with each one's own engine).
#[test]
fn one_genset_file_included_with_two_powers_gives_two_correct_vehicles() {
    let flat_text = std::fs::read_to_string(root().join("models/series_hybrid.ron")).unwrap();
    let mut runs = Vec::new();
    for power in ["40000.0", "90000.0"] {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("parts")).unwrap();
        std::fs::copy(
            root().join("models/parts/genset.ron"),
            dir.path().join("parts/genset.ron"),
        )
        .unwrap();
        let flat = dir.path().join("flat.ron");
        assert_eq!(flat_text.matches("max_power_w: 60000.0").count(), 1);
        std::fs::write(
            &flat,
            flat_text.replace("max_power_w: 60000.0", &format!("max_power_w: {power}")),
        )
        .unwrap();
        let part = dir.path().join("part.ron");
        let text = genset_top().replace(
            "path: \"genset.ron\",\n            set: {\"engine.max_power_w\": \"60000.0\"},",
            &format!(
                "path: \"parts/genset.ron\",\n            set: {{\"engine.max_power_w\": \"{power}\"}},"
            ),
        );
        assert!(text.contains("parts/genset.ron"), "the replacement took");
        std::fs::write(&part, text).unwrap();
        let (a, b) = (run_file(&flat, None, 1369.0), run_file(&part, None, 1369.0));
        assert!(b.summary.fuel_kg > 0.0, "the engine ran");
        assert_eq!(
            rows(&a),
            rows(&b),
            "{power} W: the part differs from the flat model"
        );
        runs.push(b);
    }
    assert_ne!(rows(&runs[0]), rows(&runs[1]));
    assert_ne!(runs[0].summary.fuel_kg, runs[1].summary.fuel_kg);
}

/// Regression (issue 10's adversarial test): a `set:` value of the right type but out of
/// range was reported against the part's file, which holds another value; it is reported
/// against the key, in the including file, with its line and column.
#[test]
fn an_out_of_range_set_value_is_reported_against_the_key() {
    let (_dir, p) = with_genset(
        "t.ron",
        &genset_top().replace(
            "set: {\"engine.max_power_w\": \"60000.0\"},",
            "set: {\"engine.max_power_w\": \"60000.0\", \"generator.efficiency\": \"1.5\"},",
        ),
    );
    let e = load_err(&p, None);
    assert!(e.contains("t.ron:"), "names the including file: {e}");
    assert!(
        e.contains("set \"generator.efficiency\" = \"1.5\"") && e.contains("(0, 1]"),
        "{e}"
    );
    assert!(!e.contains("genset.ron"), "not the part's file: {e}");
}
