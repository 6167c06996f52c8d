//! Tests of the DP optimum: brute force on an exact grid, interpolation, the grid, nested
//! control grids, errors, the Road's grade, `--allow-infeasible`.

use super::*;
use crate::topology::{self, LoadOptions};

/// A bucket battery of 1 Wh (3600 J), η = 1, window [0, 1]: a terminal power of 900 W
/// held 1 s moves the SOC by exactly 0.25, one node of a 5-point grid.
fn bucket() -> BatteryModel {
    ron::from_str("(capacity: EnergyWh(1.0), ocv: Constant(100.0), soc_min: 0.0, soc_max: 1.0)")
        .expect("a bucket battery")
}

/// A problem of 1 s steps, each with the given `(fuel_w, battery_w)` controls, on the
/// 5-point grid from SOC 0.5.
fn exact_problem(steps: &[Vec<(f64, f64)>]) -> Problem {
    let battery = bucket();
    let mut p = Problem {
        q_ah: battery.charge_capacity_ah(),
        battery,
        grid: Grid::new(0.5, 0.0, 1.0, 5, WINDOW_PENALTY * 3600.0),
        steps: Vec::new(),
        controls: Vec::new(),
        bucket_rates: None,
        relaxed: (0, None, 0.0),
    };
    for (k, cs) in steps.iter().enumerate() {
        let from = p.controls.len();
        for &(fuel_w, battery_w) in cs {
            p.controls.push(Control {
                engine_w: fuel_w / 3.0,
                motor_w: 0.0,
                brake_w: 0.0,
                battery_w,
                fuel_w,
            });
        }
        p.steps.push(Step {
            time_s: k as f64,
            dt_s: 1.0,
            speed_mps: 0.0,
            demand_w: 0.0,
            from,
            to: p.controls.len(),
        });
    }
    p
}

/// The least `Σ fuel·Δt + terminal penalty` over every control sequence, the SOC kept in
/// the window.
fn brute_force(p: &Problem) -> f64 {
    fn go(p: &Problem, k: usize, soc: f64, fuel: f64, best: &mut f64) {
        if !(0.0..=1.0).contains(&soc) {
            return;
        }
        if k == p.steps.len() {
            let pen = TERMINAL_PENALTY * p.battery.energy_capacity_j() * (0.5 - soc).max(0.0);
            *best = best.min(fuel + pen);
            return;
        }
        let s = &p.steps[k];
        for c in &p.controls[s.from..s.to] {
            let ds = -c.battery_w / p.battery.energy_capacity_j() * s.dt_s;
            go(p, k + 1, soc + ds, fuel + c.fuel_w * s.dt_s, best);
        }
    }
    let mut best = f64::INFINITY;
    go(p, 0, 0.5, 0.0, &mut best);
    best
}

#[test]
fn dp_equals_brute_force_on_an_exact_grid() {
    // A deterministic spread of fuel prices: charging (−900 W) costs fuel, holding costs a
    // little, discharging (+900 W) is free; 7 steps of 3 controls, 2187 sequences.
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) % 1000) as f64
    };
    let steps: Vec<Vec<(f64, f64)>> = (0..7)
        .map(|_| vec![(1000.0 + next(), -900.0), (next() * 0.3, 0.0), (0.0, 900.0)])
        .collect();
    let general = exact_problem(&steps);
    let want = brute_force(&general);
    let bucket = exact_problem(&steps).with_bucket_rates();
    assert!(bucket.bucket_rates.is_some());
    for (p, parallel) in [(&general, false), (&general, true), (&bucket, false)] {
        let tables = backward(p, parallel);
        let got = tables[0][p.grid.i0];
        assert_eq!(
            got, want,
            "DP cost-to-go vs brute force (parallel: {parallel})"
        );
        let (traj, soc_end, fuel_j) = forward(p, &tables, 0.5).expect("feasible");
        assert_eq!(traj.len(), 7);
        let pen = TERMINAL_PENALTY * 3600.0 * (0.5 - soc_end).max(0.0);
        assert_eq!(fuel_j + pen, want, "the forward pass realises the optimum");
    }
}

#[test]
fn the_window_is_a_hard_limit_and_the_end_a_priced_one() {
    // Discharging is free and charging dear: the optimum discharges to the floor and
    // charges back exactly to 0.5 at the end; it never leaves [0, 1].
    let steps: Vec<Vec<(f64, f64)>> = (0..6)
        .map(|_| vec![(2000.0, -900.0), (0.0, 900.0)])
        .collect();
    let p = exact_problem(&steps);
    let tables = backward(&p, false);
    let (traj, soc_end, fuel_j) = forward(&p, &tables, 0.5).expect("feasible");
    assert!(traj.iter().all(|s| (0.0..=1.0).contains(&s.soc)));
    assert_eq!(soc_end, 0.5);
    assert_eq!(
        fuel_j,
        3.0 * 2000.0,
        "three charging steps pay back three discharging ones"
    );
    assert_eq!(brute_force(&p), fuel_j);
}

#[test]
fn interpolation_is_linear_and_infinite_next_to_an_infinite_node() {
    let g = Grid::new(0.5, 0.0, 1.0, 5, 1000.0);
    let j = [f64::INFINITY, 4.0, 2.0, 0.0, 0.0];
    assert_eq!(g.interpolate(&j, 0.375), 3.0);
    assert_eq!(g.interpolate(&j, 0.25), 4.0);
    assert_eq!(g.interpolate(&j, 0.1), f64::INFINITY);
    assert_eq!(g.interpolate(&j, f64::NAN), f64::INFINITY);
    // Outside: the edge node's cost plus the slope beyond it.
    assert!((g.interpolate(&j, 1.01) - 10.0).abs() < 1e-9);
    let j = [8.0, 4.0, 2.0, 0.0, 0.0];
    assert!((g.interpolate(&j, -0.02) - 28.0).abs() < 1e-9);
}

#[test]
fn the_grid_has_the_initial_soc_as_a_node_within_the_window() {
    for (soc0, lo, hi, n) in [
        (0.6, 0.25, 0.95, 301),
        (0.55, 0.2, 0.9, 101),
        (0.2, 0.2, 0.9, 11),
    ] {
        let g = Grid::new(soc0, lo, hi, n, 0.0);
        assert!((g.soc(g.i0) - soc0).abs() < 1e-12);
        assert!(g.lo >= lo - 1e-12 && g.soc(g.n - 1) <= hi + 1e-12);
        assert!(g.n == n || g.n == n - 1, "{} points of {n}", g.n);
    }
}

fn prius() -> (Model, DriveCycle) {
    let cycle = DriveCycle::bundled("udds").expect("udds");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/hev_prius.ron");
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    (
        topology::load(&path, &load).expect("hev_prius loads"),
        cycle,
    )
}

#[test]
fn more_controls_never_cost_more() {
    // Nested control grids (11 ⊂ 21 ⊂ 41 powers): each DP minimises over a superset, and
    // linear interpolation keeps the order, so the tabulated optimum cannot rise.
    let (model, cycle) = prius();
    let costs: Vec<f64> = [11, 21, 41]
        .iter()
        .map(|&controls| {
            let opts = OptimumOptions {
                soc_points: 41,
                controls,
                parallel: false,
                allow_infeasible: false,
            };
            optimum(&model, &cycle, &opts).expect("optimum").cost_j
        })
        .collect();
    assert!(costs[1] <= costs[0] && costs[2] <= costs[1], "{costs:?}");
    assert!(costs[2] < costs[0], "refining does something: {costs:?}");
}

#[test]
fn an_infeasible_cycle_is_reported_with_its_time() {
    let (model, _) = prius();
    // 0 to 40 m/s in one second at t = 2 s: far beyond 71 kW + 53 kW.
    let cycle = DriveCycle::from_points(
        "launch",
        &[(0.0, 0.0), (2.0, 0.0), (3.0, 40.0), (4.0, 40.0)],
    )
    .expect("a cycle");
    let e = optimum(&model, &cycle, &OptimumOptions::default()).expect_err("infeasible");
    assert!(
        matches!(e, OptimumError::Infeasible { time_s, .. } if time_s == 2.0),
        "{e}"
    );
    assert!(
        e.to_string().contains("hev_prius.ron") && e.to_string().contains("t = 2 s"),
        "{e}"
    );
}

#[test]
fn allow_infeasible_plans_the_most_the_powertrain_gives() {
    let (model, _) = prius();
    let cycle = DriveCycle::from_points(
        "launch",
        &[
            (0.0, 0.0),
            (2.0, 0.0),
            (3.0, 40.0),
            (4.0, 40.0),
            (60.0, 40.0),
            (90.0, 0.0),
        ],
    )
    .expect("a cycle");
    let opts = OptimumOptions {
        soc_points: 41,
        controls: 11,
        allow_infeasible: true,
        ..OptimumOptions::default()
    };
    let o = optimum(&model, &cycle, &opts).expect("planned");
    assert_eq!(o.infeasible_steps, 1);
    // 0 → 40 m/s in 1 s asks ~1.3 MW; the Prius gives ~120 kW of it.
    let asked = o.trajectory[1].demand_w;
    assert!(
        o.shortfall_j > 0.8 * asked && o.shortfall_j < asked,
        "{} of {asked}",
        o.shortfall_j
    );
    assert!(
        o.warnings.iter().any(|w| w.contains("t = 2 s")),
        "{:?}",
        o.warnings
    );
    assert!(o.fuel_kg.is_finite() && o.fuel_kg > 0.0);
}

#[test]
fn grid_sizes_out_of_range_are_refused() {
    let (model, cycle) = prius();
    for (soc_points, controls, field) in [
        (2, 41, "soc_points"),
        (301, 1, "controls"),
        (301, 10_001, "controls"),
    ] {
        let opts = OptimumOptions {
            soc_points,
            controls,
            ..OptimumOptions::default()
        };
        let e = optimum(&model, &cycle, &opts).expect_err("refused");
        assert!(e.to_string().starts_with(field), "{e}");
    }
}

fn model(name: &str, cycle: &DriveCycle) -> Model {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name);
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    topology::load(&path, &load).expect("the model loads")
}

/// Regression (review of issue 14): the DP took the cycle's grade whatever the Road said,
/// so a `Flat` road was planned uphill.
#[test]
fn the_dp_follows_the_roads_grade_profile() {
    let flat = DriveCycle::bundled("udds").expect("udds");
    let pts: Vec<(f64, f64, f64)> = flat
        .time_s()
        .iter()
        .zip(flat.speed_mps())
        .map(|(&t, &v)| (t, v, 0.02))
        .collect();
    let csv: String = std::iter::once("time_s,speed_mps,grade\n".to_string())
        .chain(pts.iter().map(|(t, v, g)| format!("{t},{v},{g}\n")))
        .collect();
    let uphill = DriveCycle::from_csv_str("udds_2pct", &csv).expect("a graded cycle");
    let opts = OptimumOptions {
        soc_points: 41,
        controls: 11,
        ..OptimumOptions::default()
    };
    let run = |name: &str, c: &DriveCycle| optimum(&model(name, c), c, &opts).expect("optimum");
    // parallel_hybrid's Road is Flat: the grade column changes nothing.
    let (a, b) = (
        run("parallel_hybrid.ron", &flat),
        run("parallel_hybrid.ron", &uphill),
    );
    assert_eq!(a.fuel_kg, b.fuel_kg);
    // hev_prius's Road follows the cycle: 2 % uphill costs fuel.
    let (a, b) = (run("hev_prius.ron", &flat), run("hev_prius.ron", &uphill));
    assert!(
        b.fuel_kg > 1.2 * a.fuel_kg,
        "{} vs {}",
        b.fuel_kg,
        a.fuel_kg
    );
}

/// Regression (review of issue 14): a conventional car with an ECMS strategy did not move
/// (no motor to plan); it is now refused when the model loads.
#[test]
fn ecms_without_a_motor_is_refused_at_load() {
    let cycle = DriveCycle::bundled("udds").expect("udds");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/conv_fusion.ron");
    let file = topology::parse_file(&path).expect("parses");
    let ecms = crate::powertrain::controller::Strategy::Ecms {
        equivalence: 2.5,
        candidates: 41,
    };
    let file = crate::studies::ems::with_strategy(&file, &path, ecms).expect("a controller");
    let load = LoadOptions {
        cycle: Some(cycle),
        ..LoadOptions::default()
    };
    let e = topology::build(file, &path, &load).err().expect("refused");
    assert!(
        e.to_string().contains("Engine and a Motor")
            || e.to_string().contains("engine and a motor"),
        "{e}"
    );
}

#[test]
fn a_vehicle_without_an_engine_is_not_a_hybrid() {
    let cycle = DriveCycle::bundled("udds").expect("udds");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bev_bolt.ron");
    let load = LoadOptions {
        cycle: Some(cycle.clone()),
        ..LoadOptions::default()
    };
    let model = topology::load(&path, &load).expect("bev_bolt loads");
    let e = optimum(&model, &cycle, &OptimumOptions::default()).expect_err("not a hybrid");
    assert!(
        matches!(
            e,
            OptimumError::NotHybrid {
                missing: "no Engine",
                ..
            }
        ),
        "{e}"
    );
}
