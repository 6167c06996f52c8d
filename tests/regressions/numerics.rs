//! Regressions: numerics (issue 11, reproductions 5, 6, 7, 10 and 11). Each test feeds the
//! input of the report to the binary (or the library) and asserts a clear, typed refusal: no
//! panic, no stack overflow, no run that never ends, no NaN written with exit 0.

use std::path::{Path, PathBuf};

use super::support::*;
use evdevs::devs::{Coupled, Simulation};
use evdevs::devstone::{self, DevstoneError, Kind};

/// `evdevs args…` fails cleanly (exit 1, not a signal or a panic) with an error containing
/// every one of `needles`; returns stderr.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let o = evdevs(args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: expected {n:?} in: {err}");
    }
    err
}

/// A copy of the bundled model `name` with `from` replaced by `to` (which must occur), in `dir`.
fn patched(dir: &Path, name: &str, from: &str, to: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo(&format!("models/{name}"))).unwrap();
    assert!(text.contains(from), "{name} has no {from:?}");
    let p = dir.join(name);
    std::fs::write(&p, text.replacen(from, to, 1)).unwrap();
    p
}

fn run_udds(model: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = ["run", model.to_str().unwrap(), "--cycle", "udds"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn refused_run(model: &Path, extra: &[&str], needles: &[&str]) -> String {
    let args = run_udds(model, extra);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(&args, needles)
}

// ---- 5. Panics ---------------------------------------------------------------------------

/// Repro 5: `Rk45(rtol: 1e-6, atol: 0.0)` (and `atol: 1e-300`) in `bev_bolt`'s Wheels panicked
/// with a step-size underflow at t = 0.
#[test]
fn wheels_atol_0_and_1e_300_are_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    for atol in ["0.0", "1e-300"] {
        let m = patched(
            dir.path(),
            "bev_bolt.ron",
            "method: Rk4,",
            &format!("method: Rk45(rtol: 1e-6, atol: {atol}),"),
        );
        refused_run(&m, &[], &["bev_bolt.wheels", "method.atol", "≥ 1e-15"]);
    }
}

/// Repro 5: `initial_speed_mps: 1e6` in the Wheels was accepted.
#[test]
fn wheels_initial_speed_1e6_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = patched(
        dir.path(),
        "bev_bolt.ron",
        "(\"wheels\", Wheels((",
        "(\"wheels\", Wheels((initial_speed_mps: 1e6,",
    );
    refused_run(&m, &[], &["initial_speed_mps = 1000000", "[0, 150] m/s"]);
}

/// Repro 5: a chain of 900 nested sub-topology files overflowed the stack (SIGABRT).
#[test]
fn a_900_deep_include_chain_is_refused_with_the_chain() {
    let dir = tempfile::tempdir().unwrap();
    for i in 0..900 {
        let body = if i < 899 {
            format!(
                "(name: \"c{i}\", components: [(\"n\", Sub(File(\"c{}.ron\")))])",
                i + 1
            )
        } else {
            format!("(name: \"c{i}\", components: [])")
        };
        std::fs::write(dir.path().join(format!("c{i}.ron")), body).unwrap();
    }
    let top = dir.path().join("c0.ron");
    let err = refused(
        &["run", top.to_str().unwrap(), "--until", "1"],
        &[
            "nest deeper than 64 levels",
            "c0.ron -> ",
            "c63.ron -> ",
            "c64.ron",
        ],
    );
    assert!(!err.contains("c65.ron"), "{err}");
}

/// Repro 5: `evdevs devstone --depth 30000 --width 2` overflowed the stack: DEVStone is now
/// built and flattened without a stack frame per level, so it runs.
#[test]
fn devstone_depth_30000_is_refused_or_runs_without_stack_overflow() {
    let o = evdevs(&[
        "devstone", "--kind", "li", "--depth", "30000", "--width", "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("depth=30000"));
    // And in the library, on a test thread's (2 MB) stack, with the closed-form counts.
    let r = devstone::run(Kind::Ho, 2, 30_000).expect("depth 30000 runs");
    assert_eq!(r.depth, 30_000);
    let expected = devstone::expected(Kind::Ho, 2, 30_000);
    assert_eq!(r.atomics, expected.atomics);
    assert_eq!(r.events, expected.events);
    // Beyond the documented maximum: refused, naming it.
    refused(
        &[
            "devstone", "--kind", "li", "--depth", "100001", "--width", "2",
        ],
        &["too large", "depth must be at most 100000"],
    );
}

/// Repro 5: `--depth 18446744073709551615` aborted with `capacity overflow`.
#[test]
fn devstone_huge_depth_is_refused() {
    refused(
        &[
            "devstone",
            "--kind",
            "ho",
            "--depth",
            "18446744073709551615",
            "--width",
            "3",
        ],
        &["too large"],
    );
    // Width × depth overflowing usize, and HOmod's width² × depth beyond the atomic limit.
    assert!(matches!(
        devstone::build(Kind::Li, usize::MAX, 2),
        Err(DevstoneError::TooLarge { .. })
    ));
    assert!(matches!(
        devstone::build(Kind::HoMod, 5_000, 10),
        Err(DevstoneError::TooLarge { .. })
    ));
    assert!(matches!(
        devstone::build(Kind::Li, 1, 1),
        Err(DevstoneError::BadShape { .. })
    ));
}

/// The kernel's flattening is iterative: a hand-built tree 20 000 levels deep builds on a test
/// thread's stack (it overflowed at a few thousand levels when flattening recursed per level).
#[test]
fn a_coupled_tree_20000_deep_builds_without_stack_overflow() {
    let mut c: Coupled<u64> = Coupled::new("L0");
    for i in 1..=20_000 {
        let mut outer = Coupled::new(format!("L{i}"));
        outer.add_coupled(c);
        c = outer;
    }
    let sim = Simulation::new(c).expect("a deep tree builds");
    let paths = sim.coupled_paths();
    assert_eq!(paths.len(), 20_001);
    assert!(paths[20_000].starts_with("L20000.L19999.") && paths[20_000].ends_with(".L1.L0"));
}

// ---- 6. Never ends -----------------------------------------------------------------------

/// Repro 6: `--until inf` was accepted and ran until memory was exhausted.
#[test]
fn until_inf_is_refused() {
    let bolt = repo("models/bev_bolt.ron");
    for until in ["inf", "1e300", "-1"] {
        let arg = format!("--until={until}");
        refused_run(&bolt, &[&arg], &["--until", "at most 1.8e7 s"]);
    }
    // Within the horizon but more samples than memory holds.
    refused_run(
        &bolt,
        &["--until", "1e7", "--sample", "0.01"],
        &["samples", "limit of 10000000"],
    );
}

/// Repro 6: Wheels `h_max_s: 1e-9` (132 s of wall time per simulated second) and Battery
/// `h_max_s: 1e-12` were accepted without a word; now refused unless `--allow-slow`.
#[test]
fn a_tiny_h_max_is_refused_or_warned() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    // The Battery's h_max_s comes first in the file, the Wheels' second.
    let (battery_at, wheels_at) = {
        let mut it = text.match_indices("h_max_s: 1.0,").map(|(i, _)| i);
        (it.next().unwrap(), it.next().unwrap())
    };
    for (at, value, component) in [
        (wheels_at, "1e-9", "bev_bolt.wheels"),
        (battery_at, "1e-12", "bev_bolt.battery"),
    ] {
        let mut t = text.clone();
        t.replace_range(
            at..at + "h_max_s: 1.0,".len(),
            &format!("h_max_s: {value},"),
        );
        let m = dir.path().join("bev_bolt.ron");
        std::fs::write(&m, t).unwrap();
        refused_run(
            &m,
            &[],
            &[
                component,
                &format!("h_max_s = {value} s"),
                "--allow-slow",
                "3.6e-5",
            ],
        );
    }
    // The sample period too.
    let m = patched(
        dir.path(),
        "bev_bolt.ron",
        "sample_period_s: 1.0,",
        "sample_period_s: 1e-6,",
    );
    refused_run(&m, &[], &["sample_period_s = 1e-6 s", "--allow-slow"]);
    // --allow-slow lets a slow-but-finite choice run (1e-5 s: 10× below the bound, 1 s).
    let m = patched(
        dir.path(),
        "bev_bolt.ron",
        "h_max_s: 1.0,",
        "h_max_s: 1e-5,",
    );
    let args = run_udds(&m, &["--until", "1", "--allow-slow"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = evdevs(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

// ---- 7. Silent NaN / impossible states -----------------------------------------------------

/// Repro 7: `c1_f: 1e-300` in series_hybrid ran to exit 0 with `"soc_final": null`.
#[test]
fn c1_1e_300_is_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    let m = patched(
        dir.path(),
        "series_hybrid.ron",
        "c1_f: 600.0",
        "c1_f: 1e-300",
    );
    refused_run(&m, &[], &["battery.rc.c1_f = 1e-300", "[1e-3, 1e9] F"]);
    // In range but a time constant an RK4 step of 0.1 s cannot follow.
    let m = patched(
        dir.path(),
        "series_hybrid.ron",
        "rc: Some((r1_ohm: 0.05, c1_f: 600.0))",
        "rc: Some((r1_ohm: 1.0, c1_f: 1e-2))",
    );
    refused_run(&m, &[], &["h_max_s = 0.1", "time constant"]);
}

/// Repro 7: `capacity: EnergyWh(1e-300)` gave `"soc_final": -4.03e+289`.
#[test]
fn capacity_1e_300_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = patched(
        dir.path(),
        "bev_bolt.ron",
        "EnergyWh(66000.0)",
        "EnergyWh(1e-300)",
    );
    refused_run(&m, &[], &["battery.capacity = 1e-300", "[0.1, 1e8] Wh"]);
}

/// Repro 7: a cycle speed of 1e300 m/s gave a NaN demand.
#[test]
fn cycle_speed_1e300_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("fast.csv");
    std::fs::write(&csv, "time_s,speed_mps\n0,0\n1,1e300\n2,0\n").unwrap();
    refused(
        &[
            "run",
            repo("models/bev_bolt.ron").to_str().unwrap(),
            "--cycle",
            csv.to_str().unwrap(),
        ],
        &["fast.csv:3", "1e300", "ceiling of 150 m/s"],
    );
}

/// Repro 7: `ocv: Constant(5e-324)` gave an infinite current.
#[test]
fn ocv_5e_324_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let m = patched(
        dir.path(),
        "bev_bolt.ron",
        "ocv: Constant(350.0)",
        "ocv: Constant(5e-324)",
    );
    refused_run(&m, &[], &["battery.ocv = 5e-324", "[1, 1e4] V"]);
}

// ---- 10. Includes, port kinds, encodings ---------------------------------------------------

/// Repro 10: `Sub(File("../t/self.ron"))` in `t/self.ron` recursed 817 levels.
#[test]
fn self_include_through_dotdot_is_a_loop() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("t")).unwrap();
    let me = dir.path().join("t/self.ron");
    std::fs::write(
        &me,
        "(name: \"self\", components: [(\"me\", Sub(File(\"../t/self.ron\")))])",
    )
    .unwrap();
    refused(
        &["run", me.to_str().unwrap(), "--until", "1"],
        &["include each other", "self.ron -> ", "../t/self.ron"],
    );
    // Also through a `set:` inclusion.
    std::fs::write(
        &me,
        "(name: \"self\", components: [(\"me\", Sub(File(path: \"../t/./self.ron\", set: {})))])",
    )
    .unwrap();
    refused(
        &["run", me.to_str().unwrap(), "--until", "1"],
        &["include each other"],
    );
}

/// Repro 10: a root port of kind `"bananas"` was accepted.
#[test]
fn root_port_kind_bananas_is_refused_with_did_you_mean() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("k.ron");
    std::fs::write(
        &p,
        "(name: \"k\", inputs: [(name: \"x\", kind: \"bananas\")], components: [])",
    )
    .unwrap();
    refused(
        &["check", p.to_str().unwrap()],
        &[
            "port \"x\": kind \"bananas\" is not a signal kind",
            "power_w",
            "any",
        ],
    );
    std::fs::write(
        &p,
        "(name: \"k\", outputs: [(name: \"y\", kind: \"speed\")], components: [])",
    )
    .unwrap();
    refused(
        &["check", p.to_str().unwrap()],
        &["kind \"speed\"", "did you mean \"speed_mps\"?"],
    );
}

/// Repro 10: invalid UTF-8 in a topology, event or cycle file was reported without a
/// position.
#[test]
fn invalid_utf8_reports_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let topo = dir.path().join("u.ron");
    std::fs::write(
        &topo,
        b"(\n    name: \"u\",\n    description: \"caf\xe9\",\n)\n",
    )
    .unwrap();
    refused(
        &["check", topo.to_str().unwrap()],
        &["u.ron:3:22: invalid UTF-8 (byte offset 38)"],
    );
    let csv = dir.path().join("u.csv");
    std::fs::write(&csv, b"time_s,speed_mps\n0,0\n1,\xff\n").unwrap();
    let bolt = repo("models/bev_bolt.ron");
    refused(
        &[
            "run",
            bolt.to_str().unwrap(),
            "--cycle",
            csv.to_str().unwrap(),
        ],
        &["u.csv:3:3: invalid UTF-8 (byte offset 23)"],
    );
    let ev = dir.path().join("ev.ron");
    std::fs::write(&ev, b"(events: [\n  (at_s: 1.0, target: \"x\xc3\"),\n])").unwrap();
    refused(
        &[
            "run",
            bolt.to_str().unwrap(),
            "--cycle",
            "udds",
            "--events",
            ev.to_str().unwrap(),
        ],
        &["ev.ron:2:25: invalid UTF-8 (byte offset 35)"],
    );
}

// ---- 11. Loading is linear ---------------------------------------------------------------

/// Repro 11 (a correctness check, not a timing: `scripts/load-scaling` prints the timings):
/// blocks under repeated names in repeated sub-topologies each get their own model.
#[test]
fn repeated_sub_topology_names_resolve_to_distinct_models() {
    let dir = tempfile::tempdir().unwrap();
    // A block with no flow to deliver (a fuel tank), so the part needs no outputs.
    let block = "FuelTank((fuel_lhv_j_per_kg: 43200000.0))";
    std::fs::write(
        dir.path().join("part.ron"),
        format!(
            "(name: \"part\", inputs: [(name: \"x\", kind: \"power_w\")], components: \
             [(\"a\", {block}), (\"b\", {block})], couplings: [(\"x\", \"a.fuel_w\"), \
             (\"x\", \"b.fuel_w\")])"
        ),
    )
    .unwrap();
    let n = 64;
    let comps: Vec<String> = (0..n)
        .map(|i| format!("(\"p{i}\", Sub(File(\"part.ron\")))"))
        .collect();
    let coups: Vec<String> = (0..n).map(|i| format!("(\"x\", \"p{i}.x\")")).collect();
    let top = dir.path().join("top.ron");
    std::fs::write(
        &top,
        format!(
            "(name: \"top\", inputs: [(name: \"x\", kind: \"power_w\")], components: [{}], \
             couplings: [{}])",
            comps.join(", "),
            coups.join(", ")
        ),
    )
    .unwrap();
    let model = evdevs::topology::load(&top, &Default::default()).expect("loads");
    assert_eq!(model.blocks.len(), 2 * n);
    let mut ids: Vec<usize> = model.blocks.iter().map(|b| b.id.index()).collect();
    ids.sort_unstable();
    ids.dedup();
    assert_eq!(ids.len(), 2 * n, "two blocks share a model");
    for b in &model.blocks {
        assert_eq!(model.sim.model_path(b.id), b.path);
    }
}

// ---- 7. The run loop's last line of defence ----------------------------------------------

mod glitch {
    use evdevs::block_ports;
    use evdevs::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
    use evdevs::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
    use evdevs::powertrain::signal::POWER_W;
    use evdevs::powertrain::{Ledger, Msg};
    use serde::{Deserialize, Serialize};

    /// `value` is what the probe reports from `after_s` on (1.0 before).
    #[derive(Clone, Debug, Serialize, Deserialize)]
    pub struct GlitchParams {
        pub value: f64,
        pub after_s: f64,
    }

    /// A passive block whose probe column `x` turns into `value` after `after_s` [s].
    pub struct Glitch(GlitchParams);

    block_ports!(Glitch {
        inputs: [
            /// Unused.
            IN: "in", POWER_W, Need::Optional;
        ]
        outputs: []
    });

    impl Atomic for Glitch {
        type Msg = Msg;
        fn input_ports(&self) -> &[PortDecl] {
            Self::PORTS.inputs
        }
        fn output_ports(&self) -> &[PortDecl] {
            Self::PORTS.outputs
        }
        fn ta(&self) -> Duration {
            Duration::INFINITY
        }
        fn delta_int(&mut self) -> Result<(), ModelError> {
            Ok(())
        }
        fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, Msg>) -> Result<(), ModelError> {
            Ok(())
        }
        fn lambda(&self, _out: &mut Outbox<'_, Msg>) {}
    }

    impl Block for Glitch {
        fn input_needs(&self) -> &[Need] {
            Self::PORTS.needs
        }
        fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}
        fn probe(&self, t: Time, out: &mut Probe<'_>) {
            let v = if t.as_secs() >= self.0.after_s {
                self.0.value
            } else {
                1.0
            };
            out.column("x", v);
        }
    }

    impl BlockType for Glitch {
        const NAME: &'static str = "Glitch";
        type Params = GlitchParams;
        fn build(p: &GlitchParams, _ctx: &BuildContext<'_>) -> Result<Glitch, BlockError> {
            Ok(Glitch(p.clone()))
        }
    }
}

/// Runs a topology of one Glitch block for 10 s.
fn run_glitch(value: &str, after_s: f64) -> Result<evdevs::run::RunResult, evdevs::run::RunError> {
    let mut registry = evdevs::topology::Registry::builtin();
    registry.register::<glitch::Glitch>().expect("a new name");
    let text = format!(
        "(name: \"g\", components: [(\"glitch\", Glitch((value: {value}, after_s: {after_s})))])"
    );
    let path = Path::new("g.ron");
    let file = evdevs::topology::parse_str_with(&text, path, &registry).expect("parses");
    let opts = evdevs::topology::LoadOptions {
        registry,
        ..Default::default()
    };
    let mut model = evdevs::topology::build(file, path, &opts).expect("builds");
    let run_opts = evdevs::run::RunOptions {
        until_s: Some(10.0),
        ..Default::default()
    };
    evdevs::run::run(&mut model, &run_opts)
}

/// Repro 7's last line of defence: whatever a block's physics does, a NaN (or a value turning
/// infinite) never reaches the CSV or the summary: the run fails naming the column and time.
#[test]
fn a_probe_turning_nan_or_infinite_fails_the_run_naming_column_and_time() {
    for value in ["NaN", "inf", "-inf"] {
        match run_glitch(value, 3.0) {
            Err(evdevs::run::RunError::NonFinite { column, time_s, .. }) => {
                assert_eq!(column, "column glitch.x", "{value}");
                assert_eq!(time_s, 3.0, "{value}");
            }
            Err(e) => panic!("{value}: unexpected error {e}"),
            Ok(_) => panic!("{value}: a non-finite probe ran to the end"),
        }
    }
    // Infinite from t = 0 (an unlimited quantity, as a FuelTank without a capacity reports)
    // is allowed; a finite probe runs.
    let r = run_glitch("inf", 0.0).expect("infinite from the start is allowed");
    assert_eq!(r.series.len(), 11);
    assert!(run_glitch("2.0", 3.0).is_ok());
}

/// Repro 7, the hybrid layer: a state turning NaN stops the run with a typed error naming the
/// model path, the time and the state (by index and by the system's name for it).
#[test]
fn a_state_turning_nan_names_model_time_and_state() {
    use evdevs::devs::{Outbox, PortDecl, SimulationError, Time};
    use evdevs::ode::{ContinuousSystem, Hybrid, HybridConfig, Method, OutputReason};
    use nalgebra::SVector;

    struct Falls;
    impl ContinuousSystem<2, 0> for Falls {
        type Msg = f64;
        fn output_ports(&self) -> &[PortDecl] {
            &[]
        }
        fn derivative(&self, t: f64, _x: &SVector<f64, 2>, dx: &mut SVector<f64, 2>) {
            dx[0] = 1.0;
            dx[1] = if t > 0.55 { f64::NAN } else { -1.0 };
        }
        fn state_name(&self, i: usize) -> &'static str {
            ["time_s", "height_m"][i]
        }
        fn output(&self, _: f64, _: &SVector<f64, 2>, _: OutputReason<0>, _: &mut Outbox<'_, f64>) {
        }
    }
    let cfg = HybridConfig {
        method: Method::Rk4,
        h_max_s: 0.01,
        sample_period_s: Some(0.1),
        ..HybridConfig::default()
    };
    let model = Hybrid::new(Falls, SVector::from([0.0, 10.0]), cfg).expect("builds");
    let mut top = Coupled::new("top");
    top.add_atomic("ball", model);
    let mut sim = Simulation::new(top).expect("builds");
    let err = sim.run_until(Time::from_secs(2.0).unwrap()).unwrap_err();
    assert!(
        matches!(err, SimulationError::ModelFailed { .. }),
        "{err:?}"
    );
    let msg = format!("{err}");
    for n in ["top.ball", "0.5s", "(state 1, height_m)"] {
        assert!(msg.contains(n), "expected {n:?} in {msg}");
    }
}

/// Regression (issue 11's adversarial test): a device or FIFO as an input was read without
/// end (`--cycle /dev/zero` grew to 24 GB; a FIFO blocked forever); inputs must be regular
/// files.
#[test]
fn a_device_as_an_input_is_refused_before_reading() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "/dev/zero",
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    let o = evdevs(&["check", "/dev/zero"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
}

/// Regression (issue 11's adversarial test): a Wheels `sample_period_s` of 1370 s left the
/// Driver without speed updates; the car never moved and the run said nothing.
#[test]
fn a_sample_period_over_a_minute_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bolt = std::fs::read_to_string(repo("models/bev_bolt.ron")).unwrap();
    let needle = "            sample_period_s: 1.0,\n            method: Rk4";
    assert_eq!(bolt.matches(needle).count(), 1);
    let p = dir.path().join("slow.ron");
    std::fs::write(
        &p,
        bolt.replace(
            needle,
            "            sample_period_s: 1370.0,\n            method: Rk4",
        ),
    )
    .unwrap();
    let o = evdevs(&["check", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("sample_period_s") && err.contains("60 s"),
        "{err}"
    );
}
