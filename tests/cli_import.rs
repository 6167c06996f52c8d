//! End-to-end tests of `evdevs import fastsim` on the real binary: a written file that
//! `evdevs run` takes, stdout, no silent overwrite, and clean failures.

use std::process::Output;

#[path = "regressions/support.rs"]
mod support;
use support::*;

fn assert_clean_failure(out: &Output, about: &str) {
    let err = stderr(out);
    assert!(!out.status.success(), "should fail: {err}");
    assert!(out.status.code().is_some(), "exited, not killed");
    assert!(!err.contains("panicked"), "no panic: {err}");
    assert!(err.contains(about), "stderr should name {about:?}: {err}");
}

const BOLT: &str = "tests/data/fastsim_fleet/2020_Chevrolet_Bolt_EV_thrml.yaml";

#[test]
fn an_imported_bolt_runs_as_the_bundled_one() {
    let dir = tempfile::tempdir().unwrap();
    let ron = dir.path().join("bolt.ron");
    let out = evdevs(&[
        "import",
        "fastsim",
        repo(BOLT).to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("not expressed: cabin thermal model"),
        "{}",
        stderr(&out)
    );
    let summary = |model: &std::path::Path, name: &str| {
        let json = dir.path().join(name);
        let o = evdevs(&[
            "run",
            model.to_str().unwrap(),
            "--cycle",
            "udds",
            "--summary",
            json.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
        v["battery_wh_per_km"].to_string()
    };
    assert_eq!(
        summary(&ron, "a.json"),
        summary(&repo("models/bev_bolt.ron"), "b.json")
    );
}

#[test]
fn without_out_the_topology_goes_to_stdout() {
    let out = evdevs(&["import", "fastsim", repo(BOLT).to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("// fastsim_2020_chevrolet_bolt_ev: "),
        "{text}"
    );
    assert!(evdevs::topology::parse_str(&text, std::path::Path::new("x.ron")).is_ok());
}

#[test]
fn an_existing_file_is_not_replaced_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let ron = file(dir.path(), "mine.ron", "my own model\n");
    let out = evdevs(&[
        "import",
        "fastsim",
        repo(BOLT).to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "--force");
    assert_eq!(std::fs::read_to_string(&ron).unwrap(), "my own model\n");
    let out = evdevs(&[
        "import",
        "fastsim",
        repo(BOLT).to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
        "--force",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(std::fs::read_to_string(&ron).unwrap().contains("Bolt"));
}

#[test]
fn the_output_is_never_the_input() {
    let dir = tempfile::tempdir().unwrap();
    let yaml = file(
        dir.path(),
        "v.yaml",
        &std::fs::read_to_string(repo(BOLT)).unwrap(),
    );
    let out = evdevs(&[
        "import",
        "fastsim",
        yaml.to_str().unwrap(),
        "-o",
        yaml.to_str().unwrap(),
        "--force",
    ]);
    assert_clean_failure(&out, "v.yaml");
    assert!(std::fs::read_to_string(&yaml).unwrap().contains("pt_type"));
}

#[test]
fn refused_vehicles_fail_cleanly_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let ron = dir.path().join("out.ron");
    let pacifica = repo("tests/data/fastsim_fleet/2026_Chrysler_Pacifica_Select.yaml");
    let out = evdevs(&[
        "import",
        "fastsim",
        pacifica.to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "2026_Chrysler_Pacifica_Select.yaml:");
    assert_clean_failure(&out, "an efficiency of 0");
    assert!(!ron.exists());
    let sonata = repo("tests/data/fastsim_fleet/2021_Hyundai_Sonata_Hybrid_Blue_thrml.yaml");
    let out = evdevs(&[
        "import",
        "fastsim",
        sonata.to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
    ]);
    assert_clean_failure(&out, "--drop-engine-thermal");
    let out = evdevs(&[
        "import",
        "fastsim",
        sonata.to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
        "--drop-engine-thermal",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(std::fs::read_to_string(&ron)
        .unwrap()
        .contains("engine thermal model"));
    let bad = file(dir.path(), "bad.yaml", "name: x\npt_type: [\n");
    assert_clean_failure(
        &evdevs(&["import", "fastsim", bad.to_str().unwrap()]),
        "bad.yaml:",
    );
    assert_clean_failure(
        &evdevs(&["import", "fastsim", "missing.yaml"]),
        "missing.yaml",
    );
}

#[test]
fn a_read_only_file_is_not_replaced_even_with_force() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let ron = file(dir.path(), "ro.ron", "keep me\n");
    std::fs::set_permissions(&ron, std::fs::Permissions::from_mode(0o444)).unwrap();
    let out = evdevs(&[
        "import",
        "fastsim",
        repo(BOLT).to_str().unwrap(),
        "-o",
        ron.to_str().unwrap(),
        "--force",
    ]);
    assert_clean_failure(&out, "read-only");
    assert_eq!(std::fs::read_to_string(&ron).unwrap(), "keep me\n");
}
