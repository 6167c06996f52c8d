//! The DP optimum of a hybrid's fuel (`studies::optimum`) and the energy-management studies
//! around it (`studies::ems`), at library level: the optimum is a lower bound of the bundled
//! strategies, its replay through the forward model reproduces it, its trajectory is
//! self-consistent, the parallel and sequential passes agree bit for bit, the grid converges,
//! the ECMS tuning and the A-ECMS models come close to it, and the refusals name their cause.
//!
//! The DP runs on 101 SOC points x 21 engine powers ([`dp`]), except where it serves as the
//! bound other strategies are measured against ([`dp_default`]): there the coarser grid's
//! optimum lies up to ~2 % above the default grid's (series_hybrid, UDDS: 3.59 vs 3.53
//! L/100km), as much as the tolerances themselves. Each optimum is computed once per test
//! binary and shared; the forward runs (~1.5 s each in a debug build), not the DP, dominate
//! the time.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use evdevs::cycle::DriveCycle;
use evdevs::powertrain::controller::Strategy;
use evdevs::report::Summary;
use evdevs::studies::ems;
use evdevs::studies::optimum::{
    optimum, Optimum, OptimumError, OptimumOptions, DEFAULT_CONTROLS, DEFAULT_SOC_POINTS,
};
use evdevs::topology::{self, LoadOptions, Model, TopologyFile};

/// SOC grid points of the shared optima.
const SOC_POINTS: usize = 101;
/// Engine powers per step of the shared optima.
const CONTROLS: usize = 21;
/// How far a forward replay of the DP schedule may be from the DP's own figure (relative),
/// and so how far below the optimum another strategy may come.
const REPLAY_TOL: f64 = 0.02;
/// The synthetic cycle of the A-ECMS test: UDDS with every speed scaled by this.
const SCALE: f64 = 1.3;
const SCALED: &str = "udds_x1.3";

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn model_path(name: &str) -> PathBuf {
    repo(&format!("models/{name}.ron"))
}

/// A bundled cycle, or [`SCALED`].
fn cycle(name: &str) -> DriveCycle {
    if name == SCALED {
        let udds = DriveCycle::bundled("udds").unwrap();
        let points: Vec<(f64, f64)> = udds
            .time_s()
            .iter()
            .zip(udds.speed_mps())
            .map(|(&t, &v)| (t, v * SCALE))
            .collect();
        DriveCycle::from_points(SCALED, &points).unwrap()
    } else {
        DriveCycle::bundled(name).unwrap()
    }
}

fn load_opts(cycle: &DriveCycle) -> LoadOptions {
    LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    }
}

fn load(name: &str, cycle: &DriveCycle) -> Model {
    topology::load(&model_path(name), &load_opts(cycle))
        .unwrap_or_else(|e| panic!("{name} loads: {e}"))
}

fn file(name: &str) -> TopologyFile {
    topology::parse_file(&model_path(name)).unwrap_or_else(|e| panic!("{name} parses: {e}"))
}

fn grid(soc_points: usize, controls: usize) -> OptimumOptions {
    OptimumOptions {
        soc_points,
        controls,
        ..OptimumOptions::default()
    }
}

type Key = (String, String, usize, usize);
/// One DP per key, computed by the first test that asks.
type Cache = Mutex<HashMap<Key, Arc<OnceLock<Arc<Optimum>>>>>;

/// The (sequential) DP optimum of `model` on `cycle_name`, computed once per test binary.
fn dp_with(model: &str, cycle_name: &str, soc_points: usize, controls: usize) -> Arc<Optimum> {
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = (
        model.to_string(),
        cycle_name.to_string(),
        soc_points,
        controls,
    );
    let cell = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap()
        .entry(key)
        .or_default()
        .clone();
    cell.get_or_init(|| {
        let c = cycle(cycle_name);
        let m = load(model, &c);
        let o = optimum(&m, &c, &grid(soc_points, controls))
            .unwrap_or_else(|e| panic!("DP of {model} on {cycle_name}: {e}"));
        Arc::new(o)
    })
    .clone()
}

/// [`dp_with`] on the shared grid.
fn dp(model: &str, cycle_name: &str) -> Arc<Optimum> {
    dp_with(model, cycle_name, SOC_POINTS, CONTROLS)
}

/// [`dp_with`] on the default grids (`evdevs optimum`'s).
fn dp_default(model: &str, cycle_name: &str) -> Arc<Optimum> {
    dp_with(model, cycle_name, DEFAULT_SOC_POINTS, DEFAULT_CONTROLS)
}

fn sustained(model: &str, c: &DriveCycle) -> Summary {
    ems::run_sustained(&file(model), &model_path(model), c)
        .unwrap_or_else(|e| panic!("{model} charge-sustaining on {}: {e}", c.name()))
}

/// `(a / b − 1)`.
fn rel(a: f64, b: f64) -> f64 {
    a / b - 1.0
}

/// The DP trajectory of `o` written as the replay schedule in `dir`.
fn schedule(o: &Optimum, c: &DriveCycle, dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, ems::trajectory_csv(o, c.duration_s())).unwrap();
    p
}

// 1. ----------------------------------------------------------------------------------------

/// The DP optimum (default grids) of `model` is not above, by more than [`REPLAY_TOL`], the
/// charge-sustaining fuel of the bundled `model` and of `{model}_ecms`, on UDDS and HWFET.
fn assert_lower_bound(model: &str) {
    let mut report = Vec::new();
    let mut failures = Vec::new();
    for cycle_name in ["udds", "hwfet"] {
        let o = dp_default(model, cycle_name);
        let c = cycle(cycle_name);
        assert!(o.fuel_l_per_100km > 0.0 && o.fuel_l_per_100km.is_finite());
        for strategy in [model.to_string(), format!("{model}_ecms")] {
            let s = sustained(&strategy, &c);
            let excess = rel(s.fuel_l_per_100km, o.fuel_l_per_100km);
            report.push(format!(
                "{strategy} on {cycle_name}: {:.4} vs DP {:.4} L/100km ({:+.2} %)",
                s.fuel_l_per_100km,
                o.fuel_l_per_100km,
                excess * 100.0
            ));
            if excess < -REPLAY_TOL {
                failures.push(report.last().unwrap().clone());
            }
        }
    }
    assert!(
        failures.is_empty(),
        "a strategy beats the DP optimum by more than {} %: {failures:#?}\nall: {report:#?}",
        REPLAY_TOL * 100.0
    );
}

// libtest starts the tests in name order: the slowest ones, the ECMS tunings (`balanced_…`)
// and these (`bound_…`), are named to sort early, so that two test threads finish together.
#[test]
fn bound_of_the_prius_strategies_is_the_optimum() {
    assert_lower_bound("hev_prius");
}

#[test]
fn bound_of_the_series_hybrid_strategies_is_the_optimum() {
    assert_lower_bound("series_hybrid");
}

// 2. ----------------------------------------------------------------------------------------

#[test]
fn the_replayed_trajectory_reproduces_the_optimum() {
    let dir = tempfile::tempdir().unwrap();
    let c = cycle("udds");
    for model in ["hev_prius", "parallel_hybrid", "series_hybrid"] {
        let o = dp(model, "udds");
        let csv = schedule(&o, &c, dir.path(), &format!("{model}.csv"));
        let r = ems::replay(&file(model), &model_path(model), &c, &csv)
            .unwrap_or_else(|e| panic!("replay of {model}: {e}"));
        let s = &r.summary;
        let d = rel(s.fuel_kg, o.fuel_kg);
        assert!(
            d.abs() <= REPLAY_TOL,
            "{model}: replay burns {} kg, the DP {} kg ({:+.3} %)",
            s.fuel_kg,
            o.fuel_kg,
            d * 100.0
        );
        let soc = s.soc_final.expect("the replay reports a SOC");
        assert!(
            (soc - o.soc_final).abs() <= 0.01,
            "{model}: replay ends at SOC {soc}, the DP at {}",
            o.soc_final
        );
        assert_eq!(s.soc_initial, Some(o.soc_initial), "{model}: same start");
    }
}

// 3. ----------------------------------------------------------------------------------------

#[test]
fn the_trajectory_is_consistent_with_the_cycle_and_the_battery() {
    for model in ["hev_prius", "series_hybrid"] {
        let c = cycle("udds");
        let m = load(model, &c);
        let o = dp(model, "udds");
        let facts = m.vehicle.battery.as_ref().expect("a battery");
        let (lo, hi) = (facts.model.soc_min, facts.model.soc_max);
        let lhv = m.vehicle.fuel.as_ref().expect("a fuel").lhv_j_per_kg;
        let ts = c.time_s();
        let vs = c.speed_mps();
        let traj = &o.trajectory;
        assert_eq!(
            traj.len(),
            c.num_points() - 1,
            "{model}: one entry per step"
        );
        assert_eq!(o.soc_initial, facts.initial_soc, "{model}");
        assert_eq!(
            traj[0].soc, o.soc_initial,
            "{model}: starts at the initial SOC"
        );
        let mut fuel_j = 0.0;
        for (k, s) in traj.iter().enumerate() {
            let at = format!("{model}, step {k} (t = {} s): {s:?}", s.time_s);
            assert_eq!(s.time_s, ts[k], "{at}");
            let values = s.values();
            assert!(values.iter().all(|v| v.is_finite()), "{at}");
            assert!(
                (s.speed_mps - 0.5 * (vs[k] + vs[k + 1])).abs() <= 1e-9,
                "{at}: the mean speed"
            );
            assert!(
                s.soc >= lo - 1e-9 && s.soc <= hi + 1e-9,
                "{at}: SOC out of [{lo}, {hi}]"
            );
            assert!(s.engine_w >= 0.0, "{at}");
            assert!(s.brake_w >= 0.0, "{at}");
            assert_eq!(s.fuel_w == 0.0, s.engine_w == 0.0, "{at}: fuel iff engine");
            assert!(s.fuel_w >= 0.0, "{at}");
            // The SOC moves against the battery's terminal power.
            let next = traj.get(k + 1).map_or(o.soc_final, |n| n.soc);
            if s.battery_w > 0.0 {
                assert!(next < s.soc, "{at}: discharging, SOC {} -> {next}", s.soc);
            } else if s.battery_w < 0.0 {
                assert!(next > s.soc, "{at}: charging, SOC {} -> {next}", s.soc);
            }
            fuel_j += s.fuel_w * (ts[k + 1] - ts[k]);
        }
        assert!(o.soc_final >= lo - 1e-9 && o.soc_final <= hi + 1e-9);
        let h = (hi - lo) / (SOC_POINTS - 1) as f64;
        assert!(
            o.soc_final >= o.soc_initial - h,
            "{model}: ends at {} below {} - {h}",
            o.soc_final,
            o.soc_initial
        );
        assert!(o.fuel_kg > 0.0, "{model}");
        assert!(
            rel(fuel_j / lhv, o.fuel_kg).abs() <= 1e-9,
            "{model}: sum of fuel_w dt / LHV = {} kg, reported {} kg",
            fuel_j / lhv,
            o.fuel_kg
        );
        assert!(
            rel(o.distance_m, c.distance_m()).abs() <= 1e-12,
            "{model}: the cycle's distance"
        );
        let litres = fuel_j / m.fuel_energy_density_j_per_l;
        let per_100km = litres * 100.0 / (c.distance_m() / 1000.0);
        assert!(rel(per_100km, o.fuel_l_per_100km).abs() <= 1e-9, "{model}");
        // The cost-to-go is the fuel energy as the grid sees it: close to the trajectory's
        // when the trajectory ends at or above the initial SOC (no terminal penalty).
        if o.soc_final >= o.soc_initial {
            assert!(
                rel(o.cost_j, fuel_j).abs() <= 0.05,
                "{model}: cost {} J vs the trajectory's fuel {fuel_j} J",
                o.cost_j
            );
        }
        assert!(o.soc_points == SOC_POINTS || o.soc_points == SOC_POINTS - 1);
        assert_eq!(o.controls, CONTROLS);
        assert_eq!(o.cycle, "udds");
    }
}

// 4. ----------------------------------------------------------------------------------------

#[test]
fn the_parallel_pass_is_bit_identical_to_the_sequential_one() {
    for model in ["hev_prius", "series_hybrid"] {
        let c = cycle("udds");
        let m = load(model, &c);
        let seq = dp(model, "udds");
        let par = optimum(
            &m,
            &c,
            &OptimumOptions {
                parallel: true,
                ..grid(SOC_POINTS, CONTROLS)
            },
        )
        .unwrap();
        assert_eq!(par.fuel_kg.to_bits(), seq.fuel_kg.to_bits(), "{model}");
        assert_eq!(par.cost_j.to_bits(), seq.cost_j.to_bits(), "{model}");
        assert_eq!(par.soc_final.to_bits(), seq.soc_final.to_bits(), "{model}");
        assert_eq!(
            par.fuel_l_per_100km.to_bits(),
            seq.fuel_l_per_100km.to_bits()
        );
        assert_eq!(par.trajectory.len(), seq.trajectory.len());
        let bits = |s: &evdevs::studies::optimum::OptimumStep| s.values().map(f64::to_bits);
        for (k, (a, b)) in par.trajectory.iter().zip(&seq.trajectory).enumerate() {
            assert_eq!(bits(a), bits(b), "{model}, step {k}: {a:?} vs {b:?}");
        }
    }
}

// 5. ----------------------------------------------------------------------------------------

#[test]
fn refining_the_soc_grid_converges() {
    let f: Vec<f64> = [51, 101, 201, 401]
        .iter()
        .map(|&n| dp_with("hev_prius", "udds", n, CONTROLS).fuel_l_per_100km)
        .collect();
    let diffs: Vec<f64> = f.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    println!("SOC grids 51/101/201/401: {f:?} L/100km, differences {diffs:?}");
    assert!(
        diffs[2] < diffs[0],
        "hev_prius UDDS, SOC grids 51/101/201/401 x {CONTROLS}: {f:?} L/100km, successive differences {diffs:?}"
    );
}

// 6. ----------------------------------------------------------------------------------------

/// Engine powers the tuned ECMS compares per decision: fewer than the Controller's default
/// (41, what `evdevs tune-ecms` uses and tests/cli_optimum.rs runs) for time, as many as the
/// DP's [`CONTROLS`].
const ECMS_CANDIDATES: usize = 21;

/// [`ems::tune_ecms`] on UDDS: balanced, and within 3 % of the DP optimum.
fn tuned(model: &str) -> ems::Tuned {
    let c = cycle("udds");
    let o = dp_default(model, "udds");
    let t = ems::tune_ecms(&file(model), &model_path(model), &c, ECMS_CANDIDATES)
        .unwrap_or_else(|e| panic!("tuning {model}: {e}"));
    assert!(
        t.balanced,
        "{model}: s = {}, battery/fuel {}",
        t.equivalence, t.battery_to_fuel
    );
    assert!(
        t.battery_to_fuel.abs() <= evdevs::run::SOC_BALANCE_TOL,
        "{model}: {}",
        t.battery_to_fuel
    );
    assert!(
        t.equivalence > 0.0 && t.equivalence < ems::TUNE_S_MAX,
        "{model}: s = {}",
        t.equivalence
    );
    assert!(t.runs >= 2, "{model}: {} runs", t.runs);
    let d = rel(t.summary.fuel_l_per_100km, o.fuel_l_per_100km);
    assert!(
        d.abs() <= 0.03,
        "{model}: tuned ECMS (s = {}) {:.4} L/100km vs DP {:.4} ({:+.2} %)",
        t.equivalence,
        t.summary.fuel_l_per_100km,
        o.fuel_l_per_100km,
        d * 100.0
    );
    t
}

#[test]
fn balanced_ecms_of_the_prius_is_near_the_optimum_and_a_free_battery_is_drained() {
    let tuned = tuned("hev_prius");
    // s = 0: the battery is free, so ECMS drains it and burns less than the balanced run.
    let path = model_path("hev_prius");
    let f = ems::with_strategy(
        &file("hev_prius"),
        &path,
        Strategy::Ecms {
            equivalence: 0.0,
            candidates: ECMS_CANDIDATES,
        },
    )
    .unwrap();
    let free = ems::run_once(&f, &path, &cycle("udds")).unwrap();
    assert!(
        free.fuel_kg < tuned.summary.fuel_kg,
        "s = 0 burns {} kg, tuned (s = {}) {} kg",
        free.fuel_kg,
        tuned.equivalence,
        tuned.summary.fuel_kg
    );
    let (soc_free, soc_tuned) = (free.soc_final.unwrap(), tuned.summary.soc_final.unwrap());
    assert!(
        soc_free < soc_tuned,
        "s = 0 ends at SOC {soc_free}, tuned at {soc_tuned}"
    );
}

#[test]
fn adaptive_ecms_sustains_a_synthetic_cycle_close_to_the_optimum() {
    let c = cycle(SCALED);
    assert!(c.speed_mps().iter().copied().fold(0.0, f64::max) > 30.0);
    for model in ["hev_prius_ecms", "series_hybrid_ecms"] {
        let s = sustained(model, &c);
        let o = dp_default(model, SCALED);
        let d = rel(s.fuel_l_per_100km, o.fuel_l_per_100km);
        assert!(
            d.abs() <= 0.06,
            "{model} on {SCALED}: A-ECMS {:.4} L/100km vs DP {:.4} ({:+.2} %)",
            s.fuel_l_per_100km,
            o.fuel_l_per_100km,
            d * 100.0
        );
        let (a, b) = (s.soc_initial.unwrap(), s.soc_final.unwrap());
        assert!((a - b).abs() < 0.05, "{model}: SOC {a} -> {b}");
    }
}

// 8. ----------------------------------------------------------------------------------------

#[test]
fn a_vehicle_without_an_engine_is_refused() {
    let c = cycle("udds");
    let m = load("bev_bolt", &c);
    let e = optimum(&m, &c, &grid(SOC_POINTS, CONTROLS)).expect_err("a BEV");
    assert!(matches!(e, OptimumError::NotHybrid { .. }), "{e:?}");
    assert!(e.to_string().contains("bev_bolt.ron"), "{e}");
}

#[test]
fn an_infeasible_step_is_reported_with_the_file_and_the_time() {
    // 0 to 40 m/s in one second at t = 5 s.
    let c = DriveCycle::from_points(
        "launch",
        &[(0.0, 0.0), (5.0, 0.0), (6.0, 40.0), (7.0, 40.0)],
    )
    .unwrap();
    for model in ["hev_prius", "series_hybrid"] {
        let m = load(model, &c);
        let e = optimum(&m, &c, &grid(SOC_POINTS, CONTROLS)).expect_err("infeasible");
        assert!(
            matches!(e, OptimumError::Infeasible { time_s, .. } if time_s == 5.0),
            "{model}: {e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("{model}.ron")) && msg.contains("t = 5 s"),
            "{model}: {msg}"
        );
    }
}

#[test]
fn grid_sizes_out_of_range_are_refused() {
    let c = cycle("udds");
    let m = load("hev_prius", &c);
    for (soc_points, controls) in [(1, 21), (2, 21), (101, 0), (101, 1)] {
        let e = optimum(&m, &c, &grid(soc_points, controls)).expect_err("refused");
        assert!(matches!(e, OptimumError::Grid { .. }), "{e:?}");
    }
}

#[test]
fn a_replay_schedule_is_resolved_next_to_the_topology() {
    let dir = tempfile::tempdir().unwrap();
    let c = cycle("udds");
    let load_c = load_opts(&c);

    // A strategy replaced by a Replay naming a missing file: the build fails naming it.
    let path = model_path("hev_prius");
    let missing = dir.path().join("missing.csv");
    let f = ems::with_strategy(
        &file("hev_prius"),
        &path,
        Strategy::Replay {
            file: missing.display().to_string(),
        },
    )
    .unwrap();
    let e = topology::build(f, &path, &load_c)
        .err()
        .expect("a missing schedule");
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "names {}: {e}",
        missing.display()
    );
    // ... and the replay of it too.
    let e = ems::replay(&file("hev_prius"), &path, &c, &missing)
        .err()
        .expect("a missing schedule");
    assert!(e.to_string().contains("missing.csv"), "{e}");

    // A RON file in the temporary folder naming its schedule by a relative name.
    let text = std::fs::read_to_string(model_path("series_hybrid")).unwrap();
    let strategy =
        "strategy: SeriesThermostat(soc_low: 0.5, soc_high: 0.6, engine_power_w: 30000.0),";
    assert!(text.contains(strategy), "the series hybrid's strategy line");
    let with = |name: &str| text.replace(strategy, &format!("strategy: Replay(file: \"{name}\"),"));
    let topo = dir.path().join("series_replay.ron");
    std::fs::write(&topo, with("missing.csv")).unwrap();
    let e = topology::load(&topo, &load_c)
        .err()
        .expect("a missing schedule");
    let msg = e.to_string();
    assert!(
        msg.contains(&missing.display().to_string()),
        "the relative name is resolved in the topology's folder {}: {msg}",
        dir.path().display()
    );
    // The same name, once the schedule is there: found (the working directory is the
    // package's, not the topology's), and played back.
    let o = dp("series_hybrid", "udds");
    schedule(&o, &c, dir.path(), "dp.csv");
    std::fs::write(&topo, with("dp.csv")).unwrap();
    let mut m = topology::load(&topo, &load_c).unwrap_or_else(|e| panic!("{e}"));
    let r = evdevs::run::run(&mut m, &evdevs::run::RunOptions::default()).unwrap();
    let d = rel(r.summary.fuel_kg, o.fuel_kg);
    assert!(
        d.abs() <= REPLAY_TOL,
        "the schedule found by its relative name replays the DP: {} kg vs {} kg",
        r.summary.fuel_kg,
        o.fuel_kg
    );
}

/// At a steady load a fixed equivalence drains or charges the battery: the tuning says so, with
/// the bracket where the balance jumps, instead of returning an unbalanced `s` as if tuned.
#[test]
fn ecms_tuning_reports_the_jump_on_a_steady_cruise() {
    let points: Vec<(f64, f64)> = (0..=300)
        .map(|t| (t as f64, (t as f64 / 12.0).min(1.0) * 25.0))
        .collect();
    let c = DriveCycle::from_points("cruise", &points).unwrap();
    let t = ems::tune_ecms(&file("series_hybrid"), &model_path("series_hybrid"), &c, 11).unwrap();
    assert!(
        !t.balanced,
        "a steady cruise does not balance: {}",
        t.battery_to_fuel
    );
    let ((a, ba), (b, bb)) = t.bracket.expect("the bracket of the jump");
    assert!(
        ba > 0.0 && bb < 0.0 && b > a && b - a < 1e-3,
        "{a} {ba} {b} {bb}"
    );
}
