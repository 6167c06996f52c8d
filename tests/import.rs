//! `evdevs::import::fastsim`: every FASTSim 3.1 resource vehicle imported, loaded and run
//! (round trip), the Bolt, Prius and Fusion equal to the bundled models, and a clear error for
//! each unsupported or malformed case, naming the file and line:column.

use std::path::{Path, PathBuf};

use evdevs::cycle::DriveCycle;
use evdevs::import::fastsim::{import_file, import_str, ImportError, ImportOptions, Powertrain};
use evdevs::run::{run, RunOptions};
use evdevs::topology::{self, LoadOptions};

fn fleet_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fastsim_fleet")
}

fn fleet(file: &str) -> PathBuf {
    fleet_dir().join(file)
}

fn text(file: &str) -> String {
    std::fs::read_to_string(fleet(file)).unwrap()
}

const BOLT: &str = "2020_Chevrolet_Bolt_EV_thrml.yaml";
const PRIUS: &str = "2016_TOYOTA_Prius_Two.yaml";
const FUSION: &str = "2012_Ford_Fusion.yaml";

/// The relative difference the bundled Prius's rounded controller powers make.
const PRIUS_ROUNDING: f64 = 1e-8;

fn run_ron(ron: &str, path: &Path, cycle: &str) -> evdevs::report::Summary {
    let file = topology::parse_str(ron, path).unwrap();
    let opts = LoadOptions {
        cycle: Some(DriveCycle::bundled(cycle).unwrap()),
        ..LoadOptions::default()
    };
    let mut m = topology::build(file, path, &opts).unwrap();
    run(&mut m, &RunOptions::default()).unwrap().summary
}

fn run_file(path: &Path, cycle: &str) -> evdevs::report::Summary {
    run_ron(&std::fs::read_to_string(path).unwrap(), path, cycle)
}

fn models(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name)
}

/// Every resource vehicle: imported (or refused for a stated reason), loaded and run on UDDS
/// and HWFET with finite results and a closed ledger.
#[test]
fn every_resource_vehicle_imports_loads_and_runs() {
    let mut imported = 0;
    for e in std::fs::read_dir(fleet_dir()).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let opts = ImportOptions {
            drop_engine_thermal: true,
        };
        let r = import_file(&path, &opts);
        if name.starts_with("2026_Chrysler_Pacifica") {
            // An engine efficiency of 0 at zero output: refused, not approximated.
            let err = r.unwrap_err().to_string();
            assert!(err.contains("an efficiency of 0"), "{err}");
            continue;
        }
        let i = r.unwrap_or_else(|e| panic!("{name}: {e}"));
        imported += 1;
        assert!(i.ron.contains(&format!("name: {:?}", i.name)));
        let ron_path = path.with_extension("ron");
        for cycle in ["udds", "hwfet"] {
            let s = run_ron(&i.ron, &ron_path, cycle);
            let headline = match i.powertrain {
                Powertrain::Bev => s.battery_wh_per_km,
                _ => s.fuel_l_per_100km,
            };
            assert!(
                headline.is_finite() && headline > 0.0,
                "{name} {cycle}: {headline}"
            );
            assert!(s.energy_balance_rel_error.abs() < 1e-5, "{name} {cycle}");
            assert!(
                s.max_trace_miss_mps < 0.5,
                "{name} {cycle}: {}",
                s.max_trace_miss_mps
            );
        }
    }
    assert_eq!(imported, 7);
}

/// Importing the three vehicles the bundled models were written from gives their results:
/// exactly for the Bolt and the Fusion (the same blocks, parameters and numerics); for the
/// Prius to [`PRIUS_ROUNDING`], because `hev_prius.ron` rounds RGWDB's derived powers
/// (`engine_on_power_w: 36490.0` for 0.5645… × 64.639 kW = 36489.95 W, `engine_power_w:
/// 9940.0` for 0.14 × 71 kW = 9940.000000000002 W).
#[test]
fn the_bolt_prius_and_fusion_import_as_the_bundled_models() {
    for (yaml, bundled, bev, tol) in [
        (BOLT, "bev_bolt.ron", true, 0.0),
        (PRIUS, "hev_prius.ron", false, PRIUS_ROUNDING),
        (FUSION, "conv_fusion.ron", false, 0.0),
    ] {
        let i = import_file(&fleet(yaml), &ImportOptions::default()).unwrap();
        for cycle in ["udds", "hwfet"] {
            let ours = run_ron(&i.ron, &fleet(yaml).with_extension("ron"), cycle);
            let theirs = run_file(&models(bundled), cycle);
            let (a, b) = if bev {
                (ours.battery_wh_per_km, theirs.battery_wh_per_km)
            } else {
                (ours.fuel_l_per_100km, theirs.fuel_l_per_100km)
            };
            if tol == 0.0 {
                assert_eq!(a.to_bits(), b.to_bits(), "{yaml} {cycle}: {a} vs {b}");
                assert_eq!(ours.distance_km.to_bits(), theirs.distance_km.to_bits());
                let soc = |s: &evdevs::report::Summary| s.soc_final.map(f64::to_bits);
                assert_eq!(soc(&ours), soc(&theirs));
            } else {
                assert!(((a - b) / b).abs() < tol, "{yaml} {cycle}: {a} vs {b}");
                assert!(
                    a != b,
                    "{yaml} {cycle}: the rounding shows; else make this exact"
                );
            }
        }
    }
}

#[test]
fn the_import_carries_fastsim_fields_and_conventions_in_comments() {
    let i = import_file(&fleet(BOLT), &ImportOptions::default()).unwrap();
    for s in [
        "max_power_w: 149139.974,",
        "// em.pwr_out_max_watts",
        "capacity: EnergyWh(66000.0),",
        "res.energy_capacity_joules",
        "CRateTemperature(",
        "cabin thermal model",
        "drive: FWD,",
        "initial_soc: 1.0,",
    ] {
        assert!(i.ron.contains(s), "missing {s:?} in\n{}", i.ron);
    }
    assert!(!i.ron.contains("ocv"), "the bucket needs no OCV");
    assert_eq!(i.initial_soc, Some(1.0));
    // The Leaf's motor map is a step function in FASTSim (`Step: Lower`).
    let leaf = import_file(
        &fleet("2016_Nissan_Leaf_30_kWh_thrml.yaml"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert!(leaf.ron.contains("strategy: LeftNearest"), "{}", leaf.ron);
    // FASTSim's negative cg height of a rear-driven car.
    let m3 = import_file(
        &fleet("2022_Tesla_Model_3_RWD_thrml.yaml"),
        &ImportOptions::default(),
    )
    .unwrap();
    assert!(
        m3.ron.contains("cg_height_m: 0.53,") && m3.ron.contains("drive: RWD,"),
        "{}",
        m3.ron
    );
    // The Prius's RGWDB parameters become GreedyBuffers: 0.5645 x (53 kW + 11.639 kW).
    let prius = import_file(&fleet(PRIUS), &ImportOptions::default()).unwrap();
    assert!(prius.ron.contains("GreedyBuffers("));
    assert_eq!(prius.initial_soc, Some(0.6));
}

/// The error of importing `yaml` (the file named `bad.yaml`).
fn err(yaml: &str) -> ImportError {
    import_str(yaml, Path::new("bad.yaml"), &ImportOptions::default()).unwrap_err()
}

/// `(line, col)` of an error that has them.
fn line_col(e: &ImportError) -> (usize, usize) {
    match e {
        ImportError::Syntax { line, col, .. }
        | ImportError::Unsupported { line, col, .. }
        | ImportError::Invalid { line, col, .. } => (*line, *col),
        other => panic!("no position: {other}"),
    }
}

/// The line (1-based) of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn unsupported_powertrains_and_features_are_refused_at_their_line() {
    let fusion = text(FUSION);
    let prius = text(PRIUS);
    let bolt = text(BOLT);
    let cases: Vec<(String, &str, &str)> = vec![
        (
            fusion.replacen("  Conv:", "  PHEV:", 1),
            "  PHEV:",
            "plug-in hybrid",
        ),
        // FASTSim's Pacifica: an engine efficiency of 0 at zero output.
        (
            fusion.replacen(
                "          values:\n            - 0.1\n",
                "          values:\n            - 0.0\n",
                1,
            ),
            "          values:",
            "an efficiency of 0",
        ),
        (
            fusion.replacen(
                "      thrml: None",
                "      thrml:\n        FuelConverterThermal: {}",
                1,
            ),
            "      thrml:",
            "engine thermal model",
        ),
        (
            prius.replacen(
                "aux_cntrl: AuxOnResPriority",
                "aux_cntrl: AuxOnFcPriority",
                1,
            ),
            "aux_cntrl",
            "AuxOnFcPriority",
        ),
        (
            fusion.replacen("wheel_radius_meters: 0.326", "wheel_radius_meters: ~", 1),
            "wheel_radius_meters",
            "tire_code",
        ),
        (
            fusion.replacen(
                "mass_kilograms: 1644.2724500334996",
                "mass_kilograms: ~ # derived",
                1,
            ),
            "# derived",
            "derive",
        ),
        (
            fusion.replacen("extrapolate: Error", "extrapolate: Enable", 1),
            "extrapolate: Enable",
            "Enable",
        ),
        // FASTSim's traction limit has one driven axle; evdevs's AWD splits the force.
        (
            fusion.replacen("drive_type: FWD", "drive_type: AWD", 1),
            "drive_type: AWD",
            "all-wheel",
        ),
        // A thermal model away from 22 degC would change FASTSim's result.
        (
            bolt.replacen(
                "            temperature_kelvin: 295.15",
                "            temperature_kelvin: 263.15",
                1,
            ),
            "      thrml:",
            "263.15 K",
        ),
        (
            bolt.replacen("te_set_cab_kelvin: 295.15", "te_set_cab_kelvin: 285.15", 1),
            "hvac:",
            "285.15 K",
        ),
        (
            prius.replacen("balance_soc: true", "balance_soc: false", 1),
            "balance_soc",
            "balance_soc",
        ),
        (
            prius.replacen("res_per_fuel_lim: 0.005", "res_per_fuel_lim: 0.5", 1),
            "res_per_fuel_lim",
            "res_per_fuel_lim",
        ),
        // A motor map with a regeneration half.
        (
            fusion.replacen(
                "            - - 0.0\n              - 0.005",
                "            - - -1.0\n              - 0.005",
                1,
            ),
            "eff_interp_from_pwr_out",
            "[-1, 1]",
        ),
    ];
    for (yaml, at, says) in cases {
        let e = err(&yaml);
        let msg = e.to_string();
        assert!(matches!(e, ImportError::Unsupported { .. }), "{msg}");
        assert!(msg.starts_with("bad.yaml:"), "{msg}");
        assert!(msg.contains(says), "{says}: {msg}");
        assert_eq!(line_col(&e).0, line_of(&yaml, at), "{msg}");
    }
}

#[test]
fn malformed_files_name_the_line_and_column() {
    let fusion = text(FUSION);
    // A misspelt field, a missing one, a wrong type, broken YAML, an unknown powertrain.
    let cases: Vec<(String, &str, &str)> = vec![
        (
            fusion.replacen("drag_coef:", "drag_coeff:", 1),
            "drag_coeff",
            "unknown field `drag_coeff`",
        ),
        (
            fusion.replacen("  frontal_area_square_meters: 2.12\n", "", 1),
            "chassis:",
            "frontal_area_square_meters",
        ),
        (
            fusion.replacen("drag_coef: 0.393", "drag_coef: low", 1),
            "drag_coef: low",
            "drag_coef",
        ),
        (fusion.replacen("chassis:", "chassis: [", 1), "chassis:", ""),
        (
            fusion.replacen("  Conv:", "  Steam:", 1),
            "Steam",
            "unknown variant `Steam`",
        ),
    ];
    for (yaml, at, says) in cases {
        let e = err(&yaml);
        let msg = e.to_string();
        assert!(matches!(e, ImportError::Syntax { .. }), "{msg}");
        assert!(msg.contains(says), "{says}: {msg}");
        let (line, _) = line_col(&e);
        // serde reports a missing field at its struct; the rest at the value.
        assert!(
            line >= line_of(&yaml, at) && line <= line_of(&yaml, at) + 1,
            "{at}: {msg}"
        );
    }
}

#[test]
fn values_that_mean_nothing_are_refused() {
    let fusion = text(FUSION);
    // A map over other than [0, 1], as FASTSim refuses it, at the grid.
    let e = err(&fusion.replacen(
        "              - 1.0\n          values:",
        "              - 2.0\n          values:",
        1,
    ));
    assert!(matches!(e, ImportError::Invalid { .. }), "{e}");
    assert!(e.to_string().contains("must range over [0, 1]"), "{e}");
    // A missing interpolation strategy is not defaulted.
    let e = err(&fusion.replacen("        strategy: Linear\n", "", 1));
    assert!(e.to_string().contains("missing field `strategy`"), "{e}");
    let e = err(&fusion.replacen(
        "mass_kilograms: 1644.2724500334996",
        "mass_kilograms: -5.0",
        1,
    ));
    assert!(matches!(e, ImportError::Invalid { .. }), "{e}");
    assert!(e.to_string().contains("mass_kilograms = -5"), "{e}");
    let e = err(&fusion.replacen("drag_coef: 0.393", "drag_coef: .nan", 1));
    assert!(e.to_string().contains("drag_coef"), "{e}");
    // An efficiency above 1 passes the YAML checks; the loader's error names the block field.
    let e = err(&fusion.replacen("            - 0.36\n", "            - 1.36\n", 1));
    assert!(matches!(e, ImportError::Rejected { .. }), "{e}");
    // Reported against the FASTSim field and the block parameter it became.
    assert_eq!(
        e.to_string(),
        "bad.yaml: fc.eff_interp_from_pwr_out (engine.efficiency): eff[7] = 1.36: an \
         efficiency must be in (0, 1]"
    );
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let e = import_file(Path::new("no/such/vehicle.yaml"), &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, ImportError::Io { .. }));
    assert!(e.to_string().contains("no/such/vehicle.yaml"));
}

/// Start-stop and deceleration fuel cut-off (the Fusion with the 2026 Pacifica's controls,
/// `tests/data/fastsim_variants/`) within 2 % of FASTSim's fuel on UDDS and HWFET.
#[test]
fn start_stop_and_fuel_cut_off_import_within_2_percent_of_fastsim() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fastsim_variants");
    let refs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reference.json")).unwrap())
            .unwrap();
    let refs = refs["fuel_l_per_100km"].as_object().unwrap();
    assert_eq!(refs.len(), 3);
    for (file, by_cycle) in refs {
        let path = dir.join(file);
        let i = import_file(&path, &ImportOptions::default()).unwrap();
        assert!(i.ron.contains("ConventionalStartStop("), "{file}");
        let plain = run_ron(
            &import_file(&fleet(FUSION), &ImportOptions::default())
                .unwrap()
                .ron,
            &fleet(FUSION).with_extension("ron"),
            "udds",
        );
        for cycle in ["udds", "hwfet"] {
            let fastsim = by_cycle[cycle].as_f64().unwrap();
            let ours = run_ron(&i.ron, &path.with_extension("ron"), cycle).fuel_l_per_100km;
            let rel = (ours - fastsim) / fastsim;
            assert!(
                rel.abs() < 0.02,
                "{file} {cycle}: {ours} vs FASTSim {fastsim}"
            );
            if cycle == "udds" {
                // The controls save fuel, as in FASTSim (2–7 % on UDDS).
                assert!(ours < 0.99 * plain.fuel_l_per_100km, "{file}: {ours}");
            }
        }
    }
}

/// The importer refuses an HEV whose charge-sustaining criterion is not FASTSim's default, the
/// one `evdevs run --charge-sustaining` applies: the two constants must agree.
#[test]
fn the_importers_charge_sustaining_criterion_is_the_run_loops() {
    assert_eq!(
        evdevs::import::fastsim::FASTSIM_RES_PER_FUEL_LIM,
        evdevs::run::SOC_BALANCE_TOL
    );
}
