//! The bundled topologies in `models/` and the example event script load and build.

use std::path::{Path, PathBuf};

use evdevs::cycle::DriveCycle;
use evdevs::topology::{self, EventScript, LoadOptions};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

fn udds() -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled("udds").expect("bundled udds")),
        events: None,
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
    assert!(!script.0.is_empty());
    let opts = LoadOptions {
        events: Some(script),
        ..udds()
    };
    let model = topology::load(&dir.join("series_hybrid.ron"), &opts)
        .unwrap_or_else(|e| panic!("series_hybrid with the example events: {e}"));
    assert_eq!(model.name, "series_hybrid");
    // Distance-triggered events add the EventScript block.
    assert!(
        model.blocks.iter().any(|b| b.kind == "EventScript"),
        "the distance-event block is added"
    );
}
