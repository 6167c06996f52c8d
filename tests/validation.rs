//! Validation against FASTSim 3.1.0 (the targets). One shared run of
//! `validate::validate` (the harness of `evdevs validate`) over UDDS, HWFET and the synthetic aggressive cycle.
//!
//! Set `EVDEVS_WRITE_VALIDATION_DOCS=1` to regenerate `docs/VALIDATION.md` and
//! `docs/img/bolt_soc_udds.svg` from the same run.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use evdevs::cycle::DriveCycle;

/// The harness of `evdevs validate`, which lives in the binary.
#[path = "../src/bin/evdevs/validate/mod.rs"]
#[allow(dead_code)]
mod validate;

use validate::ValidationReport;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn report() -> &'static ValidationReport {
    static R: OnceLock<ValidationReport> = OnceLock::new();
    R.get_or_init(|| {
        let r = root();
        let cycles = [
            DriveCycle::bundled("udds").expect("udds"),
            DriveCycle::bundled("hwfet").expect("hwfet"),
            validate::aggressive_cycle().expect("the synthetic cycle"),
        ];
        let rep = validate::validate(
            &r.join("models"),
            &r.join("tests/data/fastsim_reference.json"),
            &r.join("tests/data/fastsim_bolt_udds_series.csv"),
            &r.join("tests/data/fastsim_label_reference.json"),
            &cycles,
        )
        .expect("validation runs");
        if std::env::var_os("EVDEVS_WRITE_VALIDATION_DOCS").is_some() {
            validate::write_docs(&rep, fleet(), &r.join("docs")).expect("docs written");
        }
        rep
    })
}

/// The imported FASTSim fleet, as `evdevs validate` runs it.
fn fleet() -> &'static validate::FleetReport {
    static F: OnceLock<validate::FleetReport> = OnceLock::new();
    F.get_or_init(|| {
        let d = root().join("tests/data");
        let cycles = [
            DriveCycle::bundled("udds").expect("udds"),
            DriveCycle::bundled("hwfet").expect("hwfet"),
            DriveCycle::from_path(d.join("cycles/launches.csv")).expect("launches"),
            DriveCycle::from_path(d.join("cycles/aggressive.csv")).expect("aggressive"),
        ];
        validate::validate_fleet(
            &d.join("fastsim_fleet"),
            &d.join("fastsim_fleet_reference.json"),
            &cycles,
        )
        .expect("the fleet runs")
    })
}

/// Every imported vehicle within its tolerance (BEV 1 %, HEV 3 %, Conv 2 %) on UDDS and HWFET,
/// and on the other cycles wherever FASTSim follows them.
#[test]
fn the_imported_fastsim_fleet_matches_fastsim() {
    let f = fleet();
    let mut graded = 0;
    for v in &f.vehicles {
        if v.refused.is_some() {
            continue;
        }
        for c in &v.checks {
            if ["udds", "hwfet"].contains(&c.cycle.as_str()) {
                assert!(c.pass.is_some(), "{} {}: graded", v.file, c.cycle);
            }
            if let Some(p) = c.pass {
                graded += 1;
                assert!(
                    p,
                    "{} on {}: {} vs FASTSim {:?} (±{})",
                    v.file, c.cycle, c.ours, c.fastsim, c.tol
                );
            }
        }
    }
    assert!(graded >= 14, "{graded} graded checks");
    // Only start-stop and fuel cut-off are refused; the engine thermal model is dropped.
    let refused: Vec<&str> = f
        .vehicles
        .iter()
        .filter(|v| v.refused.is_some())
        .map(|v| v.file.as_str())
        .collect();
    assert_eq!(
        refused,
        [
            "2026_Chrysler_Pacifica_Select.yaml",
            "2026_Chrysler_Pacifica_Select_thrml.yaml"
        ]
    );
    assert!(f.vehicles.iter().any(|v| v.dropped_engine_thermal));
}

fn check(model: &str, cycle: &str, quantity: &str) -> validate::Check {
    let run = report()
        .run(model, cycle)
        .unwrap_or_else(|| panic!("no run of {model} on {cycle}"));
    run.check(quantity)
        .unwrap_or_else(|| panic!("{model} on {cycle}: no check {quantity:?}"))
        .clone()
}

fn assert_pass(model: &str, cycle: &str, quantity: &str) {
    let c = check(model, cycle, quantity);
    assert_eq!(
        c.pass(),
        Some(true),
        "{model} on {cycle}: {quantity}: ours {} vs FASTSim {:?} (tolerance {:?})",
        c.ours,
        c.reference,
        c.tolerance
    );
}

#[test]
fn bev_bolt_battery_dc_wh_per_km_within_2_percent() {
    for cycle in ["udds", "hwfet"] {
        let c = check("bev_bolt", cycle, validate::Q_WH_PER_KM);
        let r = c.reference.expect("FASTSim has the Bolt on udds and hwfet");
        assert!(
            (c.ours - r).abs() <= 0.02 * r,
            "{cycle}: {} vs {r} Wh/km",
            c.ours
        );
    }
}

#[test]
fn bev_bolt_final_soc_within_0_002() {
    for cycle in ["udds", "hwfet"] {
        let c = check("bev_bolt", cycle, validate::Q_SOC_FINAL);
        let r = c.reference.expect("reference final SOC");
        assert!((c.ours - r).abs() <= 0.002, "{cycle}: {} vs {r}", c.ours);
    }
}

#[test]
fn bev_bolt_udds_soc_trace_rms_at_most_0_001() {
    let t = report()
        .bolt_soc_udds
        .as_ref()
        .expect("UDDS SOC trace compared");
    assert!(t.time_s.len() > 1000, "{} samples", t.time_s.len());
    assert!(t.rms <= 0.001, "SOC RMS {}", t.rms);
    assert_pass("bev_bolt", "udds", validate::Q_SOC_RMS);
}

#[test]
fn distances_match_fastsim() {
    for model in ["bev_bolt", "hev_prius", "conv_fusion"] {
        for cycle in ["udds", "hwfet"] {
            assert_pass(model, cycle, validate::Q_DISTANCE);
        }
    }
}

#[test]
fn hev_prius_is_charge_sustaining() {
    for cycle in ["udds", "hwfet"] {
        let run = report().run("hev_prius", cycle).expect("prius run");
        assert_eq!(
            run.soc_balanced,
            Some(true),
            "{cycle}: {:?}",
            run.soc_iterations
        );
        let s = &run.summary;
        assert!(
            s.ledger.battery_chemical_out.abs() < validate::SOC_BALANCE_TOL * s.ledger.fuel,
            "{cycle}: net battery {} J vs fuel {} J",
            s.ledger.battery_chemical_out,
            s.ledger.fuel
        );
        assert_pass("hev_prius", cycle, validate::Q_CHARGE_SUSTAINING);
    }
}

/// Relative fuel tolerance of the Prius against FASTSim [-]: `GreedyBuffers` follows RGWDB's
/// logic, so the charge-sustaining fuel is expected within 2 % (the report's row allows 10 %).
const PRIUS_FUEL_REL_TOL: f64 = 0.02;
/// Tolerance of the Prius's balanced start SOC against FASTSim's [-] (same logic, same balance).
const PRIUS_SOC_TOL: f64 = 0.01;

#[test]
fn hev_prius_fuel_and_balanced_soc_match_fastsim() {
    for cycle in ["udds", "hwfet"] {
        let c = check("hev_prius", cycle, validate::Q_FUEL);
        let r = c.reference.expect("reference fuel");
        assert!(
            (c.ours - r).abs() <= PRIUS_FUEL_REL_TOL * r,
            "{cycle}: {} vs {r} L/100 km",
            c.ours
        );
        let c = check("hev_prius", cycle, validate::Q_SOC_INITIAL);
        let r = c.reference.expect("reference SOC");
        assert!(
            (c.ours - r).abs() <= PRIUS_SOC_TOL,
            "{cycle}: balanced SOC {} vs {r}",
            c.ours
        );
    }
}

#[test]
fn conv_fusion_fuel_within_5_percent() {
    for cycle in ["udds", "hwfet"] {
        let c = check("conv_fusion", cycle, validate::Q_FUEL);
        let r = c.reference.expect("reference fuel");
        assert!(
            (c.ours - r).abs() <= 0.05 * r,
            "{cycle}: {} vs {r} L/100 km",
            c.ours
        );
    }
}

#[test]
fn aggressive_cycle_limits_bite_and_are_reported() {
    let rep = report();
    for model in ["bev_bolt", "hev_prius", "conv_fusion"] {
        let run = rep
            .run(model, "aggressive_synthetic")
            .expect("aggressive run");
        assert!(!run.has_reference);
        // The limits bite: the vehicle falls behind the 3.5-4 m/s² launches...
        assert!(
            run.summary.max_trace_miss_mps > 1.0,
            "{model}: trace miss {}",
            run.summary.max_trace_miss_mps
        );
        // ...and the distance missed is in the report, not hidden: short after the launches,
        // or (the Bolt) a few metres long after stops braked at the Normal driver's comfort
        // deceleration (3.5 m/s², the legs' own).
        assert!(
            (run.summary.distance_km - run.cycle_distance_km).abs() > 1e-3,
            "{model}: {} km vs {} km",
            run.summary.distance_km,
            run.cycle_distance_km
        );
        // No verdict on a cycle FASTSim has no figure for.
        assert!(run.checks.iter().all(|c| c.pass().is_none()));
    }
    let md = rep.to_markdown();
    assert!(md.contains("aggressive_synthetic"));
    assert!(md.contains("max trace miss"));
}

#[test]
fn markdown_has_tables_conventions_and_plot() {
    let rep = report();
    let md = rep.to_markdown();
    assert!(md.contains("## HEV SOC balance"));
    assert!(md.contains("## Conventions"));
    assert!(md.contains(validate::BOLT_SOC_SVG));
    assert!(md.contains("| bev_bolt | udds |"));
    let svg = rep.bolt_soc_svg().expect("svg renders").expect("udds run");
    assert!(svg.starts_with("<svg") || svg.contains("<svg"));
    let dir = std::env::temp_dir().join(format!("evdevs-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    validate::write_docs(rep, fleet(), &dir).expect("write_docs");
    let written = std::fs::read_to_string(dir.join("VALIDATION.md")).unwrap();
    assert!(
        written.contains("## The FASTSim fleet, imported"),
        "{written}"
    );
    assert!(written.contains("| 2022_Tesla_Model_3_RWD_thrml.yaml | BEV | udds |"));
    assert!(dir.join(validate::BOLT_SOC_SVG).is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 13: the EPA label of the three FASTSim vehicles within 2 % of FASTSim 3.1.0's
/// `get_label_fe`, and the 0–60 mph time within 5 % (`evdevs validate` judges the same).
#[test]
fn labels_and_0_60_match_fastsim() {
    let r = report();
    for model in ["bev_bolt", "hev_prius", "conv_fusion"] {
        let l = r
            .labels
            .iter()
            .find(|l| l.model == model)
            .unwrap_or_else(|| panic!("{model} has a label comparison"));
        assert!(l.checks.len() >= 8, "{model}: {} checks", l.checks.len());
        for c in &l.checks {
            assert_eq!(
                c.pass(),
                Some(true),
                "{model} {}: ours {} FASTSim {:?}",
                c.quantity,
                c.ours,
                c.reference
            );
        }
    }
}
