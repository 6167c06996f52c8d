//! Regressions: launches against the traction limit (issue 16, "Launch against the traction
//! limit"). At a hard launch from rest the Driver held one power over its 1 s control period,
//! `F·v̄`, whose force `P/v` at low speed was many times the grip: on
//! `tests/data/cycles/launches.csv` (six launches at 3.5–3.8 m/s²) the Bolt booked 0.2005 kWh
//! of its 0.505 kWh of chemical energy as slip and missed the trace by 1.67 m/s. The Driver now
//! plans within the grip (its traction bound) and the Wheels answer a power beyond it.

use std::path::Path;

use super::support::*;
use evdevs::cycle::DriveCycle;
use evdevs::run::{run, RunOptions, RunResult};
use evdevs::topology::{self, LoadOptions};

/// Launches from rest in `tests/data/cycles/launches.csv`.
const LAUNCHES: f64 = 6.0;
/// kWh per J.
const KWH_PER_J: f64 = 1.0 / 3.6e6;
/// The bundled models' Wheels `v_min_mps` (the default) \[m/s\].
const V_MIN_MPS: f64 = 0.1;
/// The launch cycle's samples are 1 s apart: the trace miss at the samples [m/s].
const LAUNCH_MISS_TOL_MPS: f64 = 0.1;
/// The slip left over the floor of [`floor_j`]: the work against rolling resistance while
/// below `v_min` (2 % of the floor for the Bolt).
const FLOOR_TOL: f64 = 1.05;

/// The launch cycle, its speeds scaled by `scale`.
fn launches(scale: f64) -> DriveCycle {
    let path = repo("tests/data/cycles/launches.csv");
    let text = std::fs::read_to_string(&path).expect("launches.csv is readable");
    let c = DriveCycle::from_csv_str("launches", &text).expect("launches.csv parses");
    let pts: Vec<(f64, f64)> = c
        .time_s()
        .iter()
        .zip(c.speed_mps())
        .map(|(&t, &v)| (t, scale * v))
        .collect();
    DriveCycle::from_points("launches", &pts).expect("scaled launches")
}

/// Runs `models/<name>.ron` over `cycle` with `overrides`.
fn run_model(name: &str, cycle: DriveCycle, overrides: &[(&str, &str)]) -> RunResult {
    let path = repo(&format!("models/{name}.ron"));
    let file = topology::parse_file(&path).expect("the model parses");
    let opts = LoadOptions {
        cycle: Some(cycle),
        ..LoadOptions::default()
    };
    let mut model = topology::build_with_overrides(&file, Path::new(&path), &opts, overrides)
        .unwrap_or_else(|e| panic!("{name} builds: {e}"));
    run(&mut model, &RunOptions::default()).unwrap_or_else(|e| panic!("{name} runs: {e}"))
}

/// The slip the Wheels' regularisation below `v_min` books per launch from rest, whatever the
/// demand: `½·m_eff·v_min²` \[J\] (docs/MODELS.md, Wheels, "Launching against the limit").
fn floor_j(m_eff: f64, v_min: f64) -> f64 {
    0.5 * m_eff * v_min * v_min
}

/// The Bolt's effective mass \[kg\] (models/bev_bolt.ron: 1626.129 kg + 4·0.815/0.3234²).
fn bolt_m_eff() -> f64 {
    1626.129 + 4.0 * 0.815 / (0.3234 * 0.3234)
}

/// `(t, target, speed)` at each sample while the target is not falling (launches, holds and
/// standstill: the braking into each stop is left out).
fn accelerating_samples(r: &RunResult) -> Vec<(f64, f64, f64)> {
    let t = r.series.time();
    let target = r.series.column("target_mps").expect("target column");
    let speed = r.series.column("speed_mps").expect("speed column");
    (1..t.len())
        .filter(|&i| target[i] >= target[i - 1])
        .map(|i| (t[i], target[i], speed[i]))
        .collect()
}

#[test]
fn the_bolt_launches_at_the_grip_without_slip() {
    let r = run_model("bev_bolt", launches(1.0), &[]);
    let s = &r.summary;
    let slip = r.ledger.slip;
    let floor = LAUNCHES * floor_j(bolt_m_eff(), V_MIN_MPS);
    eprintln!(
        "bev_bolt on launches.csv: slip {:.3} J ({:.3e} kWh; floor {floor:.3} J), miss {:.3} m/s, \
         {:.2} Wh/km, balance {:.1e}",
        slip,
        slip * KWH_PER_J,
        s.max_trace_miss_mps,
        s.battery_wh_per_km,
        s.energy_balance_rel_error
    );
    // Only the regularisation below v_min is left (it was 0.2005 kWh = 722 kJ).
    assert!(slip <= FLOOR_TOL * floor, "slip {slip} J vs {floor} J");
    assert!(
        s.energy_balance_rel_error.abs() < 1e-8,
        "{}",
        s.energy_balance_rel_error
    );
    // The cycle asks 3.5–3.8 m/s², the FWD Bolt's tyres allow 3.466 m/s² net of rolling
    // resistance (its `peak_acceleration_mps2` at full pedal): it accelerates at the grip. Four
    // seconds after each launch it is within 3 % of the grip's speed, and never ahead of it.
    let a_grip = 3.466;
    for (t, target, v) in accelerating_samples(&r) {
        let t0 = [4.0, 32.0, 62.0, 93.0, 121.0, 151.0]
            .into_iter()
            .find(|&t0| t0 < t && t <= t0 + 4.0);
        if let Some(t0) = t0 {
            let grip = a_grip * (t - t0);
            if grip < target {
                assert!(
                    v >= 0.97 * grip && v <= grip,
                    "t = {t}: {v} m/s vs {grip} at the grip"
                );
            }
        }
    }
}

#[test]
fn launches_the_tyres_allow_are_followed_within_0_1_m_per_s() {
    // The same cycle at 85 % (3.0–3.2 m/s², within the Bolt's grip), and as it is for the AWD
    // variant (per-axle limits with the Splitter's fixed 50/50: 6.3 m/s²).
    for (name, scale) in [("bev_bolt", 0.85), ("bev_two_pack", 0.85), ("bev_awd", 1.0)] {
        let r = run_model(name, launches(scale), &[]);
        let miss = accelerating_samples(&r)
            .iter()
            .map(|&(_, target, v)| (v - target).abs())
            .fold(0.0, f64::max);
        let slip = r.ledger.slip;
        eprintln!("{name} at {scale}: launch miss {miss:.4} m/s, slip {slip:.3} J");
        assert!(miss <= LAUNCH_MISS_TOL_MPS, "{name}: {miss} m/s");
        // The two BEVs on the Bolt's body; bev_awd has the same mass and rotating inertia.
        assert!(
            slip <= FLOOR_TOL * LAUNCHES * floor_j(bolt_m_eff(), V_MIN_MPS),
            "{name}: {slip} J"
        );
        assert!(r.summary.energy_balance_rel_error.abs() < 1e-8);
    }
}

#[test]
fn with_a_smaller_v_min_the_launches_book_no_slip() {
    // The slip left is the regularisation below the Wheels' v_min, ½·m_eff·v_min² per launch:
    // at 0.01 m/s it is 0.08 J, below 1e-6 kWh for the six launches.
    let r = run_model("bev_bolt", launches(1.0), &[("wheels.v_min_mps", "0.01")]);
    let slip_kwh = r.ledger.slip * KWH_PER_J;
    eprintln!("bev_bolt, v_min 0.01 m/s: slip {slip_kwh:.3e} kWh");
    assert!(slip_kwh < 1e-6, "{slip_kwh} kWh");
    assert!(r.summary.energy_balance_rel_error.abs() < 1e-8);
}

/// The hybrids and the conventional car (Driver re-planning every 0.1 s) book the same floor:
/// besides the launches, a vehicle left crawling at a few mm/s after a stop used to be driven
/// against its rolling resistance below `v_min`, all of it slip (about 13 W until the next
/// launch; 6.6e-5 kWh of the Fusion's 8.9e-5 kWh here before that was fixed).
#[test]
fn hybrids_and_the_conventional_car_launch_without_slip() {
    // (model, m_eff [kg] from its Wheels: mass + count·J/r²)
    for (name, m_eff) in [
        ("hev_prius", 1635.0 + 4.0 * 0.815 / (0.3175 * 0.3175)),
        (
            "conv_fusion",
            1644.2724500334996 + 4.0 * 0.82 / (0.326 * 0.326),
        ),
        ("series_hybrid", 1700.0 + 4.0 * 0.9 / (0.32 * 0.32)),
    ] {
        let r = run_model(name, launches(1.0), &[]);
        let slip = r.ledger.slip;
        let floor = LAUNCHES * floor_j(m_eff, V_MIN_MPS);
        eprintln!("{name} on launches.csv: slip {slip:.3} J (floor {floor:.3} J)");
        assert!(slip <= FLOOR_TOL * floor, "{name}: {slip} J vs {floor} J");
        assert!(r.summary.energy_balance_rel_error.abs() < 1e-8);
    }
}
