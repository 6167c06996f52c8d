//! `--set` on every kind of value against the edited file; its errors.

use super::*;

/// A `--set` and the edit of a file that must give the same run.
struct SetCase {
    /// The topology run, and the cycle.
    model: &'static str,
    cycle: &'static str,
    set: &'static str,
    /// The file edited, the text replaced (it occurs once) and its replacement.
    file: &'static str,
    from: &'static str,
    to: &'static str,
}

const SET_CASES: &[SetCase] = &[
    // A number.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "wheels.road_load.mass_kg=1800.0",
        file: BOLT,
        from: "mass_kg: 1626.129",
        to: "mass_kg: 1800.0",
    },
    // A unit variant.
    SetCase {
        model: BOLT,
        cycle: "hill.csv",
        set: "road.profile=Flat",
        file: BOLT,
        from: "profile: FromCycle",
        to: "profile: Flat",
    },
    // A variant with data in place of another.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "battery.battery.ocv=Table((x: [0.0, 1.0], y: [330.0, 370.0]))",
        file: BOLT,
        from: "ocv: Constant(350.0)",
        to: "ocv: Table((x: [0.0, 1.0], y: [330.0, 370.0]))",
    },
    // A newtype variant.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "battery.battery.capacity=EnergyWh(30000.0)",
        file: BOLT,
        from: "capacity: EnergyWh(66000.0)",
        to: "capacity: EnergyWh(30000.0)",
    },
    // Nested, through an option.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "wheels.road_load.traction.friction_coef=0.2",
        file: BOLT,
        from: "friction_coef: 0.7",
        to: "friction_coef: 0.2",
    },
    // An option's value.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "battery.battery.max_charge_power_w=Some(20000.0)",
        file: BOLT,
        from: "max_charge_power_w: Some(165000.0)",
        to: "max_charge_power_w: Some(20000.0)",
    },
    // An element of a list.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set: "motor.efficiency.eff.0=0.8",
        file: BOLT,
        from: "eff: [0.8736113907685258,",
        to: "eff: [0.8,",
    },
    // A whole struct variant.
    SetCase {
        model: BOLT,
        cycle: "udds",
        set:
            "wheels.road_load.rotating_mass=Wheels(inertia_kg_m2: 2.0, count: 4, radius_m: 0.3234)",
        file: BOLT,
        from: "inertia_kg_m2: 0.815",
        to: "inertia_kg_m2: 2.0",
    },
    // A field of a strategy variant.
    SetCase {
        model: SERIES,
        cycle: "udds",
        set: "controller.strategy.soc_low=0.53",
        file: SERIES,
        from: "soc_low: 0.5,",
        to: "soc_low: 0.53,",
    },
    // Inside a sub-topology file, a key its inclusion's `set:` also sets: the flag wins.
    SetCase {
        model: SERIES,
        cycle: "udds",
        set: "genset.engine.max_power_w=40000.0",
        file: SERIES,
        from: "\"engine.max_power_w\": \"60000.0\"",
        to: "\"engine.max_power_w\": \"40000.0\"",
    },
    // Inside a sub-topology file, a field of the part.
    SetCase {
        model: SERIES,
        cycle: "udds",
        set: "genset.generator.efficiency=0.85",
        file: "genset.ron",
        from: "Generator((efficiency: 0.93))",
        to: "Generator((efficiency: 0.85))",
    },
    // Inside a sub-topology file, a boolean the part leaves at its default.
    SetCase {
        model: SERIES,
        cycle: "udds",
        set: "genset.engine.on_at_start=true",
        file: "genset.ron",
        from: "idle_fuel_w: 1500.0,",
        to: "idle_fuel_w: 1500.0, on_at_start: true,",
    },
];

/// `evdevs run MODEL --cycle CYCLE extra…`: the summary without `wall_s`, and the series.
fn run_outputs(d: &Dir, model: &Path, cycle: &str, extra: &[&str]) -> (Value, Vec<u8>) {
    let (s, o) = (d.path("run.json"), d.path("run.csv"));
    let mut args = vec![
        "run",
        model.to_str().unwrap(),
        "--cycle",
        cycle,
        "--summary",
        s.to_str().unwrap(),
        "--out",
        o.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    d.ok(&args);
    let mut summary: Value = serde_json::from_slice(&std::fs::read(&s).unwrap()).unwrap();
    let wall = summary.as_object_mut().unwrap().remove("wall_s");
    assert!(wall.is_some(), "no wall_s in {summary}");
    (summary, std::fs::read(&o).unwrap())
}

/// `--set` on every kind of value (number, enum variants, nested through options, a list
/// element, a struct, inside a sub-topology file) gives byte for byte the run of the file
/// edited by hand, and a run that differs from the unmodified one.
#[test]
fn set_gives_the_run_of_the_edited_file() {
    let d = Dir::new();
    copy_models(&d.path("base"));
    for c in SET_CASES {
        let edited = d.path("edited");
        copy_models(&edited);
        let target = edited.join(c.file);
        let text = std::fs::read_to_string(&target).unwrap();
        assert_eq!(
            text.matches(c.from).count(),
            1,
            "{:?} in {}",
            c.from,
            c.file
        );
        std::fs::write(&target, text.replace(c.from, c.to)).unwrap();
        let base = d.path("base").join(c.model);
        let set = run_outputs(&d, &base, c.cycle, &["--set", c.set]);
        let base = run_outputs(&d, &base, c.cycle, &[]);
        let edit = run_outputs(&d, &edited.join(c.model), c.cycle, &[]);
        assert!(set.1 != base.1, "--set {} changes nothing", c.set);
        assert_eq!(set.0, edit.0, "--set {}: the summaries differ", c.set);
        assert!(set.1 == edit.1, "--set {}: the series differ", c.set);
    }
}

/// `--set`s refused, on which model, and what the error must say.
const SET_ERRORS: &[(&str, &str, &[&str])] = &[
    (
        BOLT,
        "wheels.road_load.mas=1.0",
        &[
            "set \"wheels.road_load.mas\"",
            "did you mean \"mass_kg\"",
            "its fields are \"mass_kg\", \"rotating_mass\", \"drag_coef\"",
        ],
    ),
    (
        BOLT,
        "motr.max_power_w=1.0",
        &[
            "no component \"motr\"",
            "did you mean \"motor\"",
            "its components are \"driver\", \"road\"",
        ],
    ),
    (
        SERIES,
        "genset.engine.max_pwr_w=1.0",
        &[
            "set \"genset.engine.max_pwr_w\"",
            "did you mean \"max_power_w\"",
            "\"idle_fuel_w\"",
        ],
    ),
    (
        SERIES,
        "genset.engien.max_power_w=1.0",
        &[
            "no component \"engien\" in \"genset\"",
            "did you mean \"engine\"",
            "its components are \"engine\", \"generator\"",
        ],
    ),
    (
        BOLT,
        "wheels.road_load.mass_kg=\"heavy\"",
        &["set \"wheels.road_load.mass_kg\"", "Expected float"],
    ),
    (
        BOLT,
        "battery.battery.rc=3.0",
        &["set \"battery.battery.rc\"", "Expected option"],
    ),
    (
        BOLT,
        "wheels.road_load.traction.drive=XWD",
        &[
            "set \"wheels.road_load.traction.drive\"",
            "`FWD`, `RWD`, or `AWD`",
        ],
    ),
    (
        SERIES,
        "genset.generator.efficiency=Some(0.9)",
        &["set \"genset.generator.efficiency\"", "Expected float"],
    ),
];

/// An unknown path gets a did-you-mean and the list of what exists (also inside a
/// sub-topology file); a value of the wrong type names the path and what was expected. No
/// output is written.
#[test]
fn set_errors_name_the_path_and_what_it_may_be() {
    let d = Dir::new();
    copy_models(&d.path("m"));
    for (m, set, words) in SET_ERRORS {
        let model = d.path("m").join(m);
        let model = model.to_str().unwrap();
        let err = d.fails(&[
            "run",
            model,
            "--cycle",
            "a60.csv",
            "--summary",
            "s.json",
            "--set",
            set,
        ]);
        for w in *words {
            assert!(err.contains(w), "--set {set}: no {w:?} in {err}");
        }
        assert!(!d.exists("s.json"), "--set {set}: wrote the summary");
    }
}

/// The wrong type for an enum field (a number where `EnergyWh(…)` is needed) should say what
/// is expected, as the other wrong types do.
#[test]
#[ignore = "BUG: --set battery.battery.capacity=5.0 says \"invalid std identifier\", not that EnergyWh(…) or ChargeAh(…) is expected"]
fn a_number_for_an_enum_field_says_which_variants_are_expected() {
    let d = Dir::new();
    let err = d.fails(&[
        "run",
        &model("bev_bolt"),
        "--cycle",
        "a60.csv",
        "--set",
        "battery.battery.capacity=5.0",
    ]);
    assert!(err.contains("set \"battery.battery.capacity\""), "{err}");
    assert!(
        err.contains("EnergyWh") && err.contains("ChargeAh"),
        "{err}"
    );
}
