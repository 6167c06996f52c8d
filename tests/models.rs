//! The bundled topologies in `models/` and the example event script load and build.

use std::path::{Path, PathBuf};

use evdevs::cycle::DriveCycle;
use evdevs::powertrain::Controller;
use evdevs::topology::{self, DistanceScript, EventScript, LoadOptions};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

fn udds() -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled("udds").expect("bundled udds")),
        ..LoadOptions::default()
    }
}

#[test]
fn every_bundled_topology_builds() {
    let mut files: Vec<PathBuf> = std::fs::read_dir(models_dir())
        .expect("models/ is readable")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "expected the five bundled topologies, found {files:?}"
    );
    let opts = udds();
    let mut failures = Vec::new();
    for f in &files {
        match topology::load(f, &opts) {
            Ok(model) => {
                let stem = f.file_stem().unwrap().to_string_lossy();
                assert_eq!(model.name, stem, "{}: root name = file stem", f.display());
                assert!(!model.blocks.is_empty(), "{}: no blocks", f.display());
            }
            Err(e) => failures.push(format!("{e}")),
        }
    }
    assert!(
        failures.is_empty(),
        "topologies failed to load:\n{}",
        failures.join("\n")
    );
}

#[test]
fn example_event_script_builds_with_the_series_hybrid() {
    let dir = models_dir();
    let script = EventScript::load(&dir.join("events/example.ron")).expect("example.ron parses");
    assert!(!script.events.is_empty());
    let opts = LoadOptions {
        events: Some(script),
        ..udds()
    };
    let model = topology::load(&dir.join("series_hybrid.ron"), &opts)
        .unwrap_or_else(|e| panic!("series_hybrid with the example events: {e}"));
    assert_eq!(model.name, "series_hybrid");
    // Distance-triggered events add the EventScript block.
    assert!(
        model.blocks.iter().any(|b| b.kind.is::<DistanceScript>()),
        "the distance-event block is added"
    );
}

// ---------------------------------------------------------------------------------------------
// Energy-ledger closure over whole runs.

/// Largest accepted `energy_balance_rel_error` of a run (measured: ≤ 4e-10 on the plain
/// cycles, ≤ 1e-7 with the override scripts below).
const BALANCE_REL_TOL: f64 = 1e-6;

fn bundled_topologies() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(models_dir())
        .expect("models/ is readable")
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    files.sort();
    files
}

/// Runs `file` over `cycle` to its end with `events`; returns the balance error and the
/// ledger's regeneration shortfall \[J\].
fn balance(file: &Path, cycle: &str, events: Option<EventScript>) -> (f64, f64) {
    let opts = LoadOptions {
        cycle: Some(DriveCycle::bundled(cycle).expect("bundled cycle")),
        events,
        ..LoadOptions::default()
    };
    let mut model =
        topology::load(file, &opts).unwrap_or_else(|e| panic!("{} loads: {e}", file.display()));
    let r = evdevs::run::run(&mut model, &evdevs::run::RunOptions::default())
        .unwrap_or_else(|e| panic!("{} runs {cycle}: {e}", file.display()));
    (r.summary.energy_balance_rel_error, r.ledger.regen_shortfall)
}

fn script(text: &str) -> EventScript {
    let path = std::env::temp_dir().join(format!(
        "evdevs-models-test-{}-{:x}.ron",
        std::process::id(),
        text.len() * 31 + text.bytes().map(usize::from).sum::<usize>()
    ));
    std::fs::write(&path, text).expect("temp script written");
    let s = EventScript::load(&path).expect("script parses");
    let _ = std::fs::remove_file(&path);
    s
}

#[test]
fn every_bundled_topology_closes_its_ledger_over_udds_and_hwfet() {
    let mut failures = Vec::new();
    for f in bundled_topologies() {
        for cycle in ["udds", "hwfet"] {
            let (err, _) = balance(&f, cycle, None);
            if err.is_nan() || err > BALANCE_REL_TOL {
                failures.push(format!("{} {cycle}: {err:e}", f.display()));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "ledger does not close:\n{}",
        failures.join("\n")
    );
}

#[test]
fn series_hybrid_with_the_example_events_closes_its_ledger() {
    let dir = models_dir();
    let s = EventScript::load(&dir.join("events/example.ron")).expect("example.ron parses");
    let (err, _) = balance(&dir.join("series_hybrid.ron"), "udds", Some(s));
    assert!(err <= BALANCE_REL_TOL, "{err:e}");
}

#[test]
fn bev_bolt_closes_its_ledger_under_brake_and_pedal_overrides() {
    let bolt = models_dir().join("bev_bolt.ron");
    // Brake at 60 % held into standstill (regeneration at the traction limit and below
    // v_min: the Wheels' state events make the Controller cut it), then released.
    let brake = script(
        r#"Events([(at: Time(200.0), target: "driver.brake", value: Value(0.6)),
                   (at: Time(205.0), target: "driver.brake", value: Release)])"#,
    );
    // Pedal at 40 % for 15 s, released far above the trace (a hard braking to a stop).
    let pedal = script(
        r#"Events([(at: Time(120.0), target: "driver.pedal", value: Value(0.4)),
                   (at: Time(135.0), target: "driver.pedal", value: Release)])"#,
    );
    // Full pedal from standstill (constant-power launch through v_min and the traction limit).
    let launch = script(
        r#"Events([(at: Time(0.0), target: "driver.pedal", value: Value(1.0)),
                   (at: Time(10.0), target: "driver.pedal", value: Release)])"#,
    );
    for (what, s) in [("brake", brake), ("pedal", pedal), ("launch", launch)] {
        let (err, short) = balance(&bolt, "udds", Some(s));
        assert!(err <= BALANCE_REL_TOL, "{what}: balance {err:e}");
        // The shortfall is booked (so the balance closes) but must stay at event-location
        // level: the Controller re-plans at the Wheels' events.
        assert!(short.abs() <= 1e-3, "{what}: regen shortfall {short} J");
    }
}

// ---------------------------------------------------------------------------------------------
// The engine's transient power ramp at full pedal.

/// Rated power the ramp test gives `conv_fusion`'s engine \[W\].
const RAMP_P_MAX_W: f64 = 100_000.0;
/// Its ramp: time to peak \[s\], initial power \[W\], staircase period \[s\].
const RAMP: (f64, f64, f64) = (4.0, 20_000.0, 0.2);

/// `conv_fusion` at full pedal from rest (a wheel demand far above the engine's) on a flat,
/// standing cycle, with the engine and ramp above and `extra` overrides, run for `until_s`.
fn fusion_launch(extra: &[(&str, String)], until_s: f64) -> Result<evdevs::run::RunResult, String> {
    let path = models_dir().join("conv_fusion.ron");
    let file = topology::parse_file(&path).map_err(|e| e.to_string())?;
    let (lag, init, step) = RAMP;
    let mut overrides = vec![
        ("driver.max_drive_power_w", "10000000.0".to_string()),
        ("engine.max_power_w", format!("{RAMP_P_MAX_W:?}")),
        (
            "engine.power_ramp",
            format!("Some((time_to_peak_s: {lag:?}, initial_power_w: Some({init:?}), step_s: {step:?}))"),
        ),
    ];
    overrides.extend(extra.iter().cloned());
    let pedal = r#"Events([(at: Time(0.0), target: "driver.pedal", value: Value(1.0))])"#;
    let opts = LoadOptions {
        cycle: Some(DriveCycle::from_points("standing", &[(0.0, 0.0), (20.0, 0.0)]).unwrap()),
        events: Some(EventScript::parse(pedal, Path::new("pedal.ron")).map_err(|e| e.to_string())?),
        ..LoadOptions::default()
    };
    let mut model = topology::build_with_overrides(&file, &path, &opts, &overrides)
        .map_err(|e| e.to_string())?;
    let run = evdevs::run::RunOptions {
        until_s: Some(until_s),
        ..evdevs::run::RunOptions::default()
    };
    evdevs::run::run(&mut model, &run).map_err(|e| e.to_string())
}

#[test]
fn a_full_pedal_launch_delivers_the_ramps_energy() {
    let until_s = 6.0;
    let r = fusion_launch(&[], until_s).unwrap();
    // The engine output (shaft + aux) is the fuel less the engine's loss.
    let delivered = r.ledger.fuel - r.ledger.engine_loss;
    // The request is P_max from t = 0: min(P_init + rate·t, P_max), integrated.
    let (lag, init, _) = RAMP;
    let rate = RAMP_P_MAX_W / lag;
    let t_peak = (RAMP_P_MAX_W - init) / rate;
    assert!(t_peak < until_s);
    let want = 0.5 * (init + RAMP_P_MAX_W) * t_peak + RAMP_P_MAX_W * (until_s - t_peak);
    assert!(
        (delivered - want).abs() <= 1e-9 * want,
        "{delivered} J vs {want} J"
    );
    assert!(r.summary.energy_balance_rel_error <= BALANCE_REL_TOL);
    // The probe column: the engine may deliver P_max once the ramp is over.
    let available = r
        .series
        .column("engine.available_w")
        .expect("available_w column");
    assert_eq!(available.last().copied(), Some(RAMP_P_MAX_W));
    assert!(available.iter().any(|&a| a < RAMP_P_MAX_W));
    // Without the ramp the same launch delivers P_max from the start.
    let plain = fusion_launch(&[("engine.power_ramp", "None".into())], until_s).unwrap();
    let plain_j = plain.ledger.fuel - plain.ledger.engine_loss;
    assert!((plain_j - RAMP_P_MAX_W * until_s).abs() <= 1e-9 * plain_j);
    assert!(plain.series.column("engine.available_w").is_none());
}

#[test]
fn a_ramp_step_below_the_minimum_time_step_is_refused() {
    let err = fusion_launch(
        &[(
            "engine.power_ramp",
            "Some((time_to_peak_s: 6.0, step_s: 1e-6))".into(),
        )],
        1.0,
    )
    .err()
    .expect("a 1 µs step is refused");
    assert!(
        err.contains("power_ramp.step_s") && err.contains("--allow-slow"),
        "{err}"
    );
}

#[test]
fn every_bundled_topology_closes_its_ledger_under_overrides() {
    // Full pedal (held high power through v_min and the grip limit), released far above the
    // trace, then a hard brake into the following stop.
    let overrides = r#"Events([(at: Time(120.0), target: "driver.pedal", value: Value(1.0)),
                               (at: Time(135.0), target: "driver.pedal", value: Release),
                               (at: Time(200.0), target: "driver.brake", value: Value(0.6)),
                               (at: Time(205.0), target: "driver.brake", value: Release)])"#;
    let mut failures = Vec::new();
    for f in bundled_topologies() {
        let (err, _) = balance(&f, "udds", Some(script(overrides)));
        if err.is_nan() || err > BALANCE_REL_TOL {
            failures.push(format!("{}: {err:e}", f.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "ledger does not close:\n{}",
        failures.join("\n")
    );
}

#[test]
fn controller_context_is_found_in_nested_sub_topologies() {
    let model = topology::load(&models_dir().join("parallel_hybrid.ron"), &udds()).unwrap();
    let b = model
        .blocks
        .iter()
        .find(|b| b.kind.is::<Controller>())
        .unwrap();
    let ctl = model
        .sim
        .model::<evdevs::powertrain::Controller>(b.id)
        .expect("the controller block");
    let ctx = ctl.context();
    // The motor and inverter live in `edrive`.
    assert_eq!(ctx.motor.as_ref().map(|m| m.max_power_w), Some(30_000.0));
    assert_eq!(ctx.inverter_eff, Some(0.97));
    assert!(ctx.engine.is_some());
    assert_eq!(ctx.driveline_eff, 0.95);
}

#[test]
fn a_context_source_with_invalid_parameters_is_reported_against_itself() {
    let path = models_dir().join("bev_bolt.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replacen("max_power_w: 149139.974", "max_power_w: -1.0", 1);
    assert_ne!(bad, text);
    let file = topology::parse_str(&bad, &path).unwrap();
    let err = topology::build(file, &path, &udds())
        .err()
        .expect("invalid motor");
    match &err {
        topology::TopologyError::Invalid { component, .. } => {
            assert_eq!(component, "bev_bolt.motor", "{err}")
        }
        other => panic!("expected Invalid, got {other}"),
    }
}

#[test]
fn an_event_script_given_to_load_alone_drives_the_run() {
    // The script is given once, when loading: its timed pedal events must act in the run.
    let bolt = models_dir().join("bev_bolt.ron");
    let pedal = script(
        r#"Events([(at: Time(10.0), target: "driver.pedal", value: Value(1.0)),
                   (at: Time(30.0), target: "driver.pedal", value: Release)])"#,
    );
    let distance = |events: Option<EventScript>| {
        let opts = LoadOptions {
            cycle: Some(DriveCycle::bundled("udds").expect("bundled cycle")),
            events,
            ..LoadOptions::default()
        };
        let mut model = topology::load(&bolt, &opts).expect("loads");
        let o = evdevs::run::RunOptions {
            until_s: Some(30.0),
            ..Default::default()
        };
        evdevs::run::run(&mut model, &o)
            .expect("runs")
            .summary
            .distance_km
    };
    let (with, without) = (distance(Some(pedal)), distance(None));
    // 20 s of full pedal covers far more than the cycle's first 30 s.
    assert!(with > 2.0 * without, "{with} km vs {without} km");
}

/// Regression: an include loop written with `..` (`loop/../loop/x.ron`) was not recognised; with
/// two such includes the loader re-read the files exponentially (it hung). A missing
/// sub-topology file names the including component.
#[test]
fn include_loops_through_dotdot_are_detected_and_missing_subs_name_their_component() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("loop");
    std::fs::create_dir(&sub).unwrap();
    let f = sub.join("twice.ron");
    std::fs::write(
        &f,
        r#"(name: "t", components: [("p", Sub(File("../loop/twice.ron"))), ("q", Sub(File("../loop/twice.ron")))])"#,
    )
    .unwrap();
    let e = topology::load(&f, &udds()).err().expect("a loop");
    assert!(
        matches!(e, topology::TopologyError::IncludeLoop { .. }),
        "{e}"
    );
    let g = dir.path().join("missing.ron");
    std::fs::write(
        &g,
        r#"(name: "m", components: [("drive", Sub(File("nowhere.ron")))])"#,
    )
    .unwrap();
    let e = topology::load(&g, &udds())
        .err()
        .expect("missing file")
        .to_string();
    assert!(
        e.contains("missing.ron") && e.contains("m.drive") && e.contains("nowhere.ron"),
        "{e}"
    );
}

// ---------------------------------------------------------------------------------------------
// Interpolation strategies on a whole model.

/// `models/bev_bolt.ron` with `fields` added to the motor's efficiency map.
fn bolt_with_motor_map(fields: &str) -> (PathBuf, String) {
    let path = models_dir().join("bev_bolt.ron");
    let text = std::fs::read_to_string(&path).expect("bev_bolt.ron is readable");
    let end = "0.9772379861203567, 0.9668753265851735],\n            ),";
    assert!(text.contains(end), "the Bolt's motor map ends as expected");
    let edited = text.replacen(
        end,
        &format!(
            "0.9772379861203567, 0.9668753265851735],\n                {fields}\n            ),"
        ),
        1,
    );
    (path, edited)
}

fn bolt_wh_per_km(text: &str, path: &Path, overrides: &[(&str, &str)]) -> f64 {
    let file = topology::parse_str(text, path).expect("the edited Bolt parses");
    let mut model = topology::build_with_overrides(&file, path, &udds(), overrides)
        .unwrap_or_else(|e| panic!("the edited Bolt builds: {e}"));
    let r = evdevs::run::run(&mut model, &evdevs::run::RunOptions::default())
        .unwrap_or_else(|e| panic!("the edited Bolt runs udds: {e}"));
    assert!(
        r.summary.energy_balance_rel_error.abs() < BALANCE_REL_TOL,
        "ledger: {}",
        r.summary.energy_balance_rel_error
    );
    r.summary.battery_wh_per_km
}

/// The Bolt's motor map read as a step function (FASTSim `Step: Lower`) runs on UDDS through
/// the library and gives a different, finite consumption; with `extrapolate: Error` (its grid
/// covers [0, 1]) the same, bit for bit, and no out-of-grid query (a debug assertion) on the
/// way; `--set motor.efficiency.strategy=…` reaches the field although it is left out.
#[test]
fn the_bolt_with_a_left_nearest_motor_map_runs_udds() {
    let (path, linear_text) = bolt_with_motor_map("");
    let linear = bolt_wh_per_km(&linear_text, &path, &[]);
    let (_, step_text) = bolt_with_motor_map("strategy: LeftNearest,");
    let step = bolt_wh_per_km(&step_text, &path, &[]);
    assert!(step.is_finite() && step > 0.0, "{step}");
    assert!(linear.is_finite(), "{linear}");
    // A left-nearest reading of an efficiency that rises from 0.874 to 0.988 over the first
    // 40 % of the load takes the lower efficiency of each step: more energy.
    assert!(
        step > linear * 1.001,
        "step {step} Wh/km vs linear {linear} Wh/km"
    );
    let (_, error_text) = bolt_with_motor_map("strategy: LeftNearest, extrapolate: Error,");
    assert_eq!(
        bolt_wh_per_km(&error_text, &path, &[]).to_bits(),
        step.to_bits()
    );
    let set = bolt_wh_per_km(
        &linear_text,
        &path,
        &[("motor.efficiency.strategy", "LeftNearest")],
    );
    assert_eq!(set.to_bits(), step.to_bits());
}

/// `extrapolate: Error` on a grid that does not reach zero load is refused at load time,
/// naming the component, the field and the uncovered range.
#[test]
fn an_error_motor_map_that_does_not_cover_the_load_is_refused_at_load() {
    let path = models_dir().join("bev_bolt.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replacen(
        "x:   [0.0, 0.02,",
        "extrapolate: Error,\n                x:   [0.01, 0.02,",
        1,
    );
    assert_ne!(bad, text);
    let file = topology::parse_str(&bad, &path).unwrap();
    let err = topology::build(file, &path, &udds())
        .err()
        .expect("an uncovered Error map");
    match &err {
        topology::TopologyError::Invalid {
            component, message, ..
        } => {
            assert_eq!(component, "bev_bolt.motor", "{err}");
            assert!(
                message.contains("efficiency")
                    && message.contains("extrapolate: Error")
                    && message.contains("[0, 0.01)"),
                "{err}"
            );
        }
        other => panic!("expected Invalid, got {other}"),
    }
}
