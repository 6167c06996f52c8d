//! The Driver's tests: cycle following, overrides, styles and the braking bound.

use super::*;
use crate::devs::{Coupled, Simulation};
use crate::powertrain::wheels::{Wheels, WheelsParams};
use approx::assert_relative_eq;

/// Trapezoid (1.5 m/s² ramps, 15 m/s hold) with the Bolt-like road load: max trace miss.
const TRAPEZOID_MISS_TOL_MPS: f64 = 0.1;
/// Bundled UDDS: max trace miss.
const UDDS_MISS_TOL_MPS: f64 = 0.3;
/// Back on the trace after an override has been released [m/s].
const RECOVERED_TOL_MPS: f64 = 0.1;

fn bolt() -> RoadLoad {
    RoadLoad {
        mass_kg: 1626.0,
        rotating_mass: Default::default(),
        drag_coef: 0.309,
        frontal_area_m2: 2.397,
        air_density_kg_m3: DEFAULT_AIR_DENSITY_KG_M3,
        rolling_coef: 0.0078,
        g_mps2: STANDARD_GRAVITY_MPS2,
        traction: None,
    }
}

fn trapezoid() -> DriveCycle {
    DriveCycle::from_points(
        "trapezoid",
        &[(0.0, 0.0), (10.0, 15.0), (30.0, 15.0), (40.0, 0.0)],
    )
    .unwrap()
}

fn at(t: f64) -> Time {
    Time::from_secs(t).unwrap()
}

/// Driver and Wheels in a loop (demand_w → motor_w directly, driveline η = 1); root inputs
/// `pedal`, `brake`, `style`, `grade` go to the driver, root output `demand_w` records the
/// driver's demand.
fn rig(params: DriverParams, cycle: DriveCycle, rl: RoadLoad) -> Simulation<Msg> {
    let mut top = Coupled::new("top");
    for name in ["pedal", "brake", "style", "grade"] {
        top.add_input(name);
        top.connect(name, format!("d.{name}"));
    }
    top.add_output("demand_w");
    let mut d = Driver::new(params, cycle).unwrap();
    d.set_vehicle(rl.clone());
    top.add_atomic("d", d);
    top.add_atomic("w", Wheels::new(&WheelsParams::new(rl)).unwrap());
    top.connect("d.demand_w", "w.motor_w")
        .connect("w.speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim
}

fn driver(sim: &Simulation<Msg>) -> &Driver {
    sim.model::<Driver>(sim.find_model("top.d").unwrap())
        .unwrap()
}

fn wheels(sim: &Simulation<Msg>) -> &Wheels {
    sim.model::<Wheels>(sim.find_model("top.w").unwrap())
        .unwrap()
}

/// `(time, demand)` of every emitted demand.
fn demands(sim: &mut Simulation<Msg>) -> Vec<(Time, f64)> {
    sim.take_outputs()
        .into_iter()
        .map(|o| (o.time, o.value.value().unwrap()))
        .collect()
}

#[test]
fn follows_a_trapezoid_within_tolerance_and_stops() {
    let mut sim = rig(DriverParams::default(), trapezoid(), bolt());
    sim.run_until(at(45.0)).unwrap();
    let miss = driver(&sim).max_trace_miss_mps();
    eprintln!("trapezoid max trace miss {miss:.4} m/s");
    assert!(miss < TRAPEZOID_MISS_TOL_MPS, "trace miss {miss}");
    assert!(wheels(&sim).speed_mps(at(45.0)) < 1e-9);
    let d = demands(&mut sim);
    // Emitted at t = 0 (first sample), only on change, and 0 at the end.
    assert_eq!(d[0].0, Time::ZERO);
    assert!(d.windows(2).all(|w| w[0].1 != w[1].1 || w[0].0 != w[1].0));
    assert_eq!(d.last().unwrap().1, 0.0);
    assert!(d.iter().any(|&(_, p)| p < 0.0), "braking demand");
    let (mut probe, mut q) = (Vec::new(), crate::powertrain::block::Quantities::default());
    driver(&sim).probe(
        at(20.0),
        &mut crate::powertrain::block::Probe::new(&mut probe, &mut q),
    );
    assert_eq!(
        probe.iter().map(|p| p.0).collect::<Vec<_>>(),
        ["target_mps", "demand_w", "trace_miss_mps"]
    );
    assert_eq!(probe[0].1, 15.0);
    let mut l = Ledger::default();
    driver(&sim).ledger(at(45.0), &mut l);
    assert_eq!(l, Ledger::default());
}

#[test]
fn follows_the_bundled_udds() {
    let cycle = DriveCycle::bundled("udds").unwrap();
    let end = cycle.duration_s();
    let mut sim = rig(DriverParams::default(), cycle, bolt());
    sim.run_until(at(end + 2.0)).unwrap();
    let miss = driver(&sim).max_trace_miss_mps();
    eprintln!("UDDS max trace miss {miss:.4} m/s");
    assert!(miss < UDDS_MISS_TOL_MPS, "trace miss {miss}");
    // Distance within 0.5 % of the trace's.
    let x = wheels(&sim).position_m(at(end + 2.0));
    let x_cycle = driver(&sim).cycle().distance_m();
    assert!((x - x_cycle).abs() < 5e-3 * x_cycle, "{x} vs {x_cycle}");
}

#[test]
fn without_a_vehicle_model_the_pi_still_follows() {
    // Nominal 1500 kg, no road load, against the Bolt: PI makes up the difference.
    let mut d = Driver::new(DriverParams::default(), trapezoid()).unwrap();
    assert_eq!(d.vehicle().mass_kg, NOMINAL_MASS_KG);
    d.set_vehicle(bolt());
    assert_eq!(d.vehicle().mass_kg, 1626.0);
    let mut top = Coupled::new("top");
    top.add_atomic(
        "d",
        Driver::new(DriverParams::default(), trapezoid()).unwrap(),
    );
    top.add_atomic("w", Wheels::new(&WheelsParams::new(bolt())).unwrap());
    top.connect("d.demand_w", "w.motor_w")
        .connect("w.speed_mps", "d.speed_mps");
    let mut sim = Simulation::new(top).unwrap();
    sim.run_until(at(45.0)).unwrap();
    let miss = driver(&sim).max_trace_miss_mps();
    eprintln!("trapezoid, nominal vehicle: max trace miss {miss:.4} m/s");
    assert!(miss < 1.0, "trace miss {miss}");
}

#[test]
fn pedal_and_brake_override_then_release_returns_to_the_cycle() {
    let p = DriverParams::default();
    let mut sim = rig(p.clone(), trapezoid(), bolt());
    sim.run_until(at(5.0)).unwrap();
    let miss_before = driver(&sim).max_trace_miss_mps();
    sim.take_outputs();
    sim.inject_named(at(5.05), "pedal", Msg::Value(0.3))
        .unwrap();
    sim.inject_named(at(7.05), "brake", Msg::Release).unwrap(); // not the active one
    sim.inject_named(at(8.05), "pedal", Msg::Release).unwrap();
    sim.run_until(at(8.0)).unwrap();
    // Trace miss not tracked while overridden, although the vehicle is off the trace.
    let off = (wheels(&sim).speed_mps(at(8.0)) - 12.0).abs();
    assert!(off > 10.0 * miss_before, "off the trace by {off}");
    assert_eq!(driver(&sim).max_trace_miss_mps(), miss_before);
    assert!(driver(&sim).is_overridden());
    sim.run_until(at(9.0)).unwrap();
    let d = demands(&mut sim);
    // The pedal demand at once, nothing else while overridden, the cycle again on release.
    assert_eq!(d[0], (at(5.05), 0.3 * p.max_drive_power_w));
    let during: Vec<_> = d.iter().filter(|(t, _)| *t < at(8.05)).collect();
    assert_eq!(during.len(), 1, "{during:?}");
    let after: Vec<_> = d.iter().filter(|(t, _)| *t >= at(8.05)).collect();
    assert_eq!(after[0].0, at(8.05));
    assert_ne!(after[0].1, 0.3 * p.max_drive_power_w);
    assert!(after.len() >= 9, "follows the samples again");
    assert!(!driver(&sim).is_overridden());
    // Back on the trace during the hold.
    sim.run_until(at(25.0)).unwrap();
    let v = wheels(&sim).speed_mps(at(25.0));
    assert!((v - 15.0).abs() < RECOVERED_TOL_MPS, "v = {v}");
    // Brake override: negative demand, a Release on `pedal` is ignored.
    sim.take_outputs();
    sim.inject_named(at(25.05), "brake", Msg::Value(0.5))
        .unwrap();
    sim.inject_named(at(25.55), "pedal", Msg::Release).unwrap();
    sim.run_until(at(26.0)).unwrap();
    let d = demands(&mut sim);
    assert_eq!(d, vec![(at(25.05), -0.5 * p.max_brake_power_w)]);
    assert!(driver(&sim).is_overridden());
    sim.inject_named(at(26.05), "brake", Msg::Release).unwrap();
    sim.run_until(at(29.0)).unwrap();
    let d = demands(&mut sim);
    assert_eq!(d[0].0, at(26.05));
    assert!(d[0].1 > 0.0, "accelerates back to the trace");
    assert!(!driver(&sim).is_overridden());
}

#[test]
fn eco_style_reduces_peak_demand_on_an_aggressive_ramp() {
    let ramp = DriveCycle::from_points("ramp", &[(0.0, 0.0), (5.0, 20.0), (30.0, 20.0)]).unwrap();
    let peak = |style: Option<DriverStyle>| {
        let mut sim = rig(DriverParams::default(), ramp.clone(), bolt());
        if let Some(s) = style {
            sim.inject_named(Time::ZERO, "style", Msg::Style(s))
                .unwrap();
        }
        sim.run_until(at(30.0)).unwrap();
        let p = demands(&mut sim)
            .iter()
            .map(|d| d.1)
            .fold(f64::NEG_INFINITY, f64::max);
        (p, driver(&sim).style(), wheels(&sim).speed_mps(at(30.0)))
    };
    let (normal, s_n, _) = peak(None);
    let (eco, s_e, v_e) = peak(Some(DriverStyle::Eco));
    let (aggr, s_a, _) = peak(Some(DriverStyle::Aggressive));
    eprintln!("peak demand: normal {normal:.0} W, eco {eco:.0} W, aggressive {aggr:.0} W");
    assert_eq!(
        (s_n, s_e, s_a),
        (
            DriverStyle::Normal,
            DriverStyle::Eco,
            DriverStyle::Aggressive
        )
    );
    assert!(eco < 0.5 * normal, "eco {eco} vs normal {normal}");
    // Eco: m_eff·1.5 m/s² plus the road load at 20 m/s, bounds the peak.
    let rl = bolt();
    let cap = (rl.effective_mass_kg() * ECO_ACCEL_CAP_MPS2 + rl.road_load_n(20.0, 0.0)) * 20.0;
    assert!(eco <= cap * 1.01, "eco {eco} vs cap {cap}");
    assert!(aggr >= normal * 0.99);
    assert!(
        (v_e - 20.0).abs() < 0.5,
        "eco reaches the hold speed: {v_e}"
    );
    // The style parameter has the same effect as the event.
    let mut sim = rig(
        DriverParams {
            style: DriverStyle::Eco,
            ..DriverParams::default()
        },
        ramp,
        bolt(),
    );
    sim.run_until(at(30.0)).unwrap();
    let p = demands(&mut sim).iter().map(|d| d.1).fold(0.0, f64::max);
    assert_eq!(p, eco);
}

/// The Bolt-like road load with FASTSim's tyre friction 0.7 (front-wheel drive).
fn bolt_with_traction(friction_coef: f64) -> RoadLoad {
    use crate::powertrain::physics::road_load::{DriveType, Traction};
    RoadLoad {
        traction: Some(Traction {
            friction_coef,
            drive_axle_weight_frac: 0.59,
            cg_height_m: 0.53,
            wheelbase_m: 2.6,
            drive: DriveType::Fwd,
            front_weight_frac: None,
        }),
        ..bolt()
    }
}

/// The demand of a Driver (lookahead 0.1 s, vehicle `rl`, style `style`) fed the speeds
/// `speeds` (time, speed) by hand on a standstill trace: the last emitted demand.
fn braking_demand(rl: &RoadLoad, style: DriverStyle, speeds: &[(f64, f64)]) -> f64 {
    let still = DriveCycle::from_points("still", &[(0.0, 0.0), (100.0, 0.0)]).unwrap();
    let mut top = Coupled::new("top");
    top.add_input("speed_mps");
    top.add_output("demand_w");
    let params = DriverParams {
        style,
        ..DriverParams::default()
    };
    let mut d = Driver::new(params, still).unwrap();
    d.set_vehicle(rl.clone());
    top.add_atomic("d", d);
    top.connect("speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    for &(t, v) in speeds {
        sim.inject_named(at(t), "speed_mps", Msg::Value(v)).unwrap();
    }
    sim.run_until(at(50.0)).unwrap();
    demands(&mut sim).last().unwrap().1
}

#[test]
fn braking_demand_is_bounded_by_the_comfort_deceleration_and_the_tyres() {
    // 20 m/s on a trace at standstill, planned on the grid: v_next = 0, v̄ = 10 m/s. The
    // unbounded command would be −(20/0.1 + k_p·20) m/s² ≈ −220 m/s² (−3.6 MW).
    let rl = bolt_with_traction(0.7);
    let (m_eff, v_bar) = (rl.effective_mass_kg(), 10.0);
    let road = rl.road_load_n(v_bar, 0.0);
    for (style, a_c) in [
        (DriverStyle::Normal, ComfortDecel::NORMAL_MPS2),
        (DriverStyle::Aggressive, ComfortDecel::AGGRESSIVE_MPS2),
    ] {
        let d = braking_demand(&rl, style, &[(10.0, 20.0)]);
        let bound = (-m_eff * a_c + road) * v_bar;
        assert!(
            (d - bound).abs() <= 1e-9 * bound.abs(),
            "{style:?}: {d} vs {bound}"
        );
    }
    // Eco's 1.5 m/s² cap is tighter than its comfort deceleration.
    let d = braking_demand(&rl, DriverStyle::Eco, &[(10.0, 20.0)]);
    let bound = (-m_eff * ECO_ACCEL_CAP_MPS2 + road) * v_bar;
    assert!(
        (d - bound).abs() <= 1e-9 * bound.abs(),
        "Eco: {d} vs {bound}"
    );
    // On ice (μ = 0.2) the tyres' adhesion limit binds before the comfort deceleration:
    // the tyre force F = demand / v̄ is −μ·m·g.
    let ice = bolt_with_traction(0.2);
    let d = braking_demand(&ice, DriverStyle::Aggressive, &[(10.0, 20.0)]);
    let f_adh = 0.2 * ice.mass_kg * ice.g_mps2;
    assert!(f_adh / m_eff < ComfortDecel::AGGRESSIVE_MPS2);
    assert!((d / v_bar + f_adh).abs() <= 1e-9 * f_adh, "ice: {d}");
    // Without traction facts only the comfort deceleration bounds it.
    let d = braking_demand(&bolt(), DriverStyle::Aggressive, &[(10.0, 20.0)]);
    let bound = (-m_eff * ComfortDecel::AGGRESSIVE_MPS2 + road) * v_bar;
    assert!(
        (d - bound).abs() <= 1e-9 * bound.abs(),
        "no traction: {d} vs {bound}"
    );
    // A re-plan between grid points (a state event just before a stop) may spend what the
    // period's plan left: 1 m/s at 10.0 s, 0.2 m/s at 10.095 s, h = 5 ms. The speed drop
    // allowed by the grid point 10.1 s is 3.5·0.1 − 0.8 < 0, so the bound is 3.5 m/s²…
    let d = braking_demand(&rl, DriverStyle::Normal, &[(10.0, 1.0), (10.095, 0.2)]);
    let floor = (-m_eff * ComfortDecel::NORMAL_MPS2) * 0.1;
    assert!(d >= floor * (1.0 + 1e-9), "{d} vs {floor}");
    // …while after a gentle period (1 m/s at 10.0 s, 0.95 at 10.095 s) it may stop the
    // last 0.95 m/s in 5 ms: 3.5·0.1 − 0.05 = 0.3 m/s of allowance over 5 ms = 60 m/s².
    let d = braking_demand(&rl, DriverStyle::Normal, &[(10.0, 1.0), (10.095, 0.95)]);
    let instantaneous = (-m_eff * ComfortDecel::NORMAL_MPS2 + rl.road_load_n(0.475, 0.0)) * 0.475;
    assert!(d < 10.0 * instantaneous, "{d} vs {instantaneous}");
    let limit = (-m_eff * 60.0 + rl.road_load_n(0.475, 0.0)) * 0.475;
    assert!(d >= limit * (1.0 + 1e-9), "{d} vs {limit}");
    // Bad values name the field.
    let mut p = DriverParams::default();
    p.comfort_decel_mps2.aggressive = 0.0;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .starts_with("comfort_decel_mps2.aggressive"));
    let p: DriverParams = ron::from_str("(comfort_decel_mps2: (normal: 4.0))").unwrap();
    assert_eq!(
        p.comfort_decel_mps2,
        ComfortDecel {
            normal: 4.0,
            ..ComfortDecel::default()
        }
    );
}

/// Regression: an Aggressive driver releasing a pedal override far above a trace that has
/// stopped demanded −1.97 MW (−6.7 MW with a 0.1 s lookahead) for one control period to
/// rejoin it at once.
#[test]
fn aggressive_driver_releasing_a_pedal_override_brakes_within_the_bound() {
    let cycle = DriveCycle::from_points(
        "stop",
        &[
            (0.0, 0.0),
            (10.0, 15.0),
            (20.0, 15.0),
            (30.0, 0.0),
            (80.0, 0.0),
        ],
    )
    .unwrap();
    let rl = bolt_with_traction(0.7);
    let params = DriverParams {
        style: DriverStyle::Aggressive,
        ..DriverParams::default()
    };
    let mut sim = rig(params, cycle, rl.clone());
    sim.inject_named(at(5.0), "pedal", Msg::Value(0.5)).unwrap();
    sim.inject_named(at(35.0), "pedal", Msg::Release).unwrap();
    sim.run_until(at(34.95)).unwrap();
    let v_release = wheels(&sim).speed_mps(at(35.0));
    assert!(
        v_release > 20.0,
        "far above the stopped trace: {v_release} m/s"
    );
    sim.take_outputs();
    sim.run_until(at(80.0)).unwrap();
    let after = demands(&mut sim);
    let bound = -rl.effective_mass_kg() * ComfortDecel::AGGRESSIVE_MPS2 * v_release;
    let lowest = after.iter().map(|d| d.1).fold(f64::INFINITY, f64::min);
    eprintln!(
        "after release at {v_release:.2} m/s: lowest demand {lowest:.0} W, bound {bound:.0} W"
    );
    assert!(after.iter().all(|&(_, d)| d >= bound), "{lowest} < {bound}");
    // At the release the plan aims at the stopped trace (v̄ = v/2) and is held to the
    // comfort deceleration exactly (the unbounded plan: about −2·v/0.1 m/s², −6 MW).
    let v_bar = 0.5 * v_release;
    let at_release = (-rl.effective_mass_kg() * ComfortDecel::AGGRESSIVE_MPS2
        + rl.road_load_n(v_bar, 0.0))
        * v_bar;
    assert_eq!(after[0].0, at(35.0));
    assert!(
        (after[0].1 - at_release).abs() <= 1e-6 * at_release.abs(),
        "{} vs {at_release}",
        after[0].1
    );
    // And it does stop.
    assert!(wheels(&sim).speed_mps(at(80.0)) < 1e-6);
}

#[test]
fn bad_params_name_the_field() {
    let p: DriverParams =
        ron::from_str("(ki: 0.2, style: Aggressive, max_decel_mps2: Some(3.0))").unwrap();
    p.validate().unwrap();
    assert_eq!((p.kp, p.lookahead_s, p.v_min_mps), (1.0, 0.1, 0.1));
    assert_eq!(p.max_drive_power_w, 100_000.0);
    assert!(ron::from_str::<DriverParams>("(kp: 1.0, lookahead: 0.1)").is_err());
    let bad = |f: fn(&mut DriverParams)| {
        let mut p = DriverParams::default();
        f(&mut p);
        let e = p.validate().unwrap_err();
        assert!(Driver::new(p, trapezoid()).is_err());
        e.to_string()
    };
    assert!(bad(|p| p.kp = -1.0).starts_with("kp"));
    assert!(bad(|p| p.ki = f64::NAN).starts_with("ki"));
    assert!(bad(|p| p.lookahead_s = 0.0).starts_with("lookahead_s"));
    assert!(bad(|p| p.v_min_mps = 0.0).starts_with("v_min_mps"));
    assert!(bad(|p| p.max_drive_power_w = f64::INFINITY).starts_with("max_drive_power_w"));
    assert!(bad(|p| p.max_brake_power_w = -1.0).starts_with("max_brake_power_w"));
    assert!(bad(|p| p.max_accel_mps2 = Some(0.0)).starts_with("max_accel_mps2"));
    assert!(bad(|p| p.max_decel_mps2 = Some(-2.0)).starts_with("max_decel_mps2"));
    assert!(bad(|p| p.max_integral_accel_mps2 = -0.1).starts_with("max_integral_accel_mps2"));
    let e = DriverParams {
        kp: -2.0,
        ..DriverParams::default()
    }
    .validate()
    .unwrap_err();
    assert!(matches!(e, DriverError::Invalid { field: "kp", value, .. } if value == -2.0));
}

#[test]
fn cycle_end_event_commands_zero_without_speed_messages() {
    // No Wheels: inject speeds by hand, check timing and the end event.
    let mut top = Coupled::new("top");
    top.add_input("speed_mps");
    top.add_output("demand_w");
    top.add_atomic(
        "d",
        Driver::new(DriverParams::default(), trapezoid()).unwrap(),
    );
    top.connect("speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim.inject_named(at(20.0), "speed_mps", Msg::Value(15.0))
        .unwrap();
    sim.inject_named(at(20.1), "speed_mps", Msg::Value(15.0))
        .unwrap();
    sim.run_until(at(50.0)).unwrap();
    let d = demands(&mut sim);
    // Nominal vehicle without road load at the target speed: PI zero, demand 0 → at 20 s
    // nothing changes, so nothing is emitted; then the hold needs nothing either.
    assert!(d
        .iter()
        .all(|&(t, _)| t == at(20.0) || t == at(20.1) || t == at(40.0)));
    assert!(driver(&sim).max_trace_miss_mps() == 0.0);
    // A speed error at 35 s (target 7.5 m/s): positive demand, then 0 at the cycle end.
    let mut top = Coupled::new("top");
    top.add_input("speed_mps");
    top.add_output("demand_w");
    top.add_atomic(
        "d",
        Driver::new(DriverParams::default(), trapezoid()).unwrap(),
    );
    top.connect("speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim.inject_named(at(35.0), "speed_mps", Msg::Value(9.0))
        .unwrap();
    sim.run_until(at(50.0)).unwrap();
    let d = demands(&mut sim);
    assert_eq!(d.len(), 2, "{d:?}");
    assert_eq!(d[0].0, at(35.0));
    assert!(d[0].1 < 0.0, "too fast: brakes");
    assert_eq!(d[1], (at(40.0), 0.0));
    assert!((driver(&sim).max_trace_miss_mps() - 1.5).abs() < 1e-12);
}

/// The Driver and Wheels `wp` in a loop as [`rig`], the driver's traction facts from the
/// Wheels' (`set_wheels`).
fn rig_wheels(params: DriverParams, cycle: DriveCycle, wp: WheelsParams) -> Simulation<Msg> {
    let mut top = Coupled::new("top");
    top.add_output("demand_w");
    let mut d = Driver::new(params, cycle).unwrap();
    d.set_wheels(&crate::powertrain::vehicle::WheelFacts {
        road_load: wp.road_load.clone(),
        driveline_eff: wp.driveline_eff,
        v_min_mps: wp.v_min_mps,
    });
    top.add_atomic("d", d);
    top.add_atomic("w", Wheels::new(&wp).unwrap());
    top.connect("d.demand_w", "w.motor_w")
        .connect("w.speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim
}

/// The Bolt's body with traction (μ, FWD, FASTSim's geometry), wheels sampled every 1 s and
/// integrated by RK45, a Driver re-planning every 1 s: the bundled `bev_bolt` numerics.
fn bolt_wheels(friction_coef: f64) -> (DriverParams, WheelsParams) {
    let d = DriverParams {
        lookahead_s: 1.0,
        ..DriverParams::default()
    };
    let w = WheelsParams {
        sample_period_s: 1.0,
        h_max_s: 1.0,
        method: crate::ode::Method::Rk45 {
            rtol: 1e-6,
            atol: 1e-6,
        },
        ..WheelsParams::new(bolt_with_traction(friction_coef))
    };
    (d, w)
}

/// Launches from rest at `a` m/s² to `top` m/s, held 5 s, stopped, twice.
fn launches(a: f64, top: f64) -> DriveCycle {
    let ramp = top / a;
    let mut pts = vec![(0.0, 0.0)];
    let mut t = 2.0;
    for _ in 0..2 {
        pts.extend([(t, 0.0), (t + ramp, top), (t + ramp + 5.0, top)]);
        t += ramp + 5.0 + top / 2.0;
        pts.push((t, 0.0));
        t += 3.0;
    }
    pts.push((t, 0.0));
    DriveCycle::from_points("launches", &pts).unwrap()
}

/// Regression (issue 16): a hard launch from rest planned as a constant power over the 1 s
/// control period demanded F = P/v far beyond the grip at low speed; the excess was booked as
/// slip and the vehicle fell behind. With the traction bound a launch the tyres allow is
/// followed within 0.1 m/s, and the only slip left is the Wheels' regularisation below
/// `v_min` (½·m_eff·v_min² per launch from rest, whatever the Driver does).
#[test]
fn a_launch_within_grip_is_followed_without_slip() {
    // μ = 1: the tyres allow 4.9 m/s² (net of rolling resistance), the cycle asks 3.8.
    let (dp, wp) = bolt_wheels(1.0);
    let rl = wp.road_load.clone();
    let grip = rl.drive_hub_limit_n(0.0, f64::NAN).unwrap();
    assert!((grip - rl.rolling_force_n(0.0)) / rl.effective_mass_kg() > 4.5);
    let cycle = launches(3.8, 15.2);
    let end = cycle.duration_s();
    let mut sim = rig_wheels(dp.clone(), cycle.clone(), wp.clone());
    // The first launch and hold, up to the braking (the Driver's own trace miss, at every
    // speed message: samples and the v_min event).
    sim.run_until(at(11.0)).unwrap();
    let miss = driver(&sim).max_trace_miss_mps();
    // The second launch and hold, at the samples (the stop in between is another story:
    // a held braking power stops early, module docs of the Wheels).
    let mut miss_2 = 0.0_f64;
    for t in 22..=30 {
        let t = f64::from(t);
        sim.run_until(at(t)).unwrap();
        miss_2 = miss_2.max((wheels(&sim).speed_mps(at(t)) - driver(&sim).target_at(t)).abs());
    }
    sim.run_until(at(end)).unwrap();
    let mut l = Ledger::default();
    wheels(&sim).ledger(at(end), &mut l);
    let floor = 2.0 * 0.5 * rl.effective_mass_kg() * wp.v_min_mps.powi(2);
    eprintln!(
        "within grip: miss {miss:.4} / {miss_2:.4} m/s, slip {:.3} J (floor {floor:.3} J)",
        l.slip
    );
    assert!(miss <= 0.1 && miss_2 <= 0.1, "trace miss {miss}, {miss_2}");
    assert!(l.slip <= 1.05 * floor, "slip {} J vs {floor} J", l.slip);
    // The same run without the traction bound (the Driver not told about the grip): the
    // constant-power plan slips by kilojoules per launch and misses the trace.
    let mut no_grip = rl.clone();
    no_grip.traction = None;
    let mut top = Coupled::new("top");
    let mut d = Driver::new(dp, cycle).unwrap();
    d.set_vehicle(no_grip);
    top.add_atomic("d", d);
    top.add_atomic("w", Wheels::new(&wp).unwrap());
    top.connect("d.demand_w", "w.motor_w")
        .connect("w.speed_mps", "d.speed_mps");
    let mut old = Simulation::new(top).unwrap();
    old.run_until(at(end)).unwrap();
    let mut l_old = Ledger::default();
    wheels(&old).ledger(at(end), &mut l_old);
    let miss_old = driver(&old).max_trace_miss_mps();
    eprintln!(
        "constant-power plan: miss {miss_old:.4} m/s, slip {:.0} J",
        l_old.slip
    );
    assert!(
        l_old.slip > 100.0 * floor && miss_old > 0.25,
        "{} J, {miss_old} m/s",
        l_old.slip
    );
}

/// Beyond the grip (the Bolt's μ = 0.7 allows 3.47 m/s² net; the cycle asks 5): the vehicle
/// accelerates at the grip without slip, and the integral does not wind up.
#[test]
fn a_launch_beyond_grip_accelerates_at_the_grip_without_slip() {
    // The Driver's default numerics (0.1 s): with a 1 s period its P term (k_p·Δ = 1) does not
    // damp the deficit the grip leaves (see the bundled bev_bolt).
    let (_, wp) = bolt_wheels(0.7);
    let wp = WheelsParams::new(wp.road_load);
    let dp = DriverParams::default();
    let rl = wp.road_load.clone();
    let grip = rl.drive_hub_limit_n(0.0, f64::NAN).unwrap();
    let a_grip = (grip - rl.rolling_force_n(0.0)) / rl.effective_mass_kg();
    let cycle =
        DriveCycle::from_points("hard", &[(0.0, 0.0), (1.0, 0.0), (4.0, 15.0), (30.0, 15.0)])
            .unwrap();
    let mut sim = rig_wheels(dp, cycle, wp.clone());
    sim.run_until(at(4.0)).unwrap();
    let v = wheels(&sim).speed_mps(at(4.0));
    let mut l = Ledger::default();
    wheels(&sim).ledger(at(4.0), &mut l);
    let floor = 0.5 * rl.effective_mass_kg() * wp.v_min_mps.powi(2);
    eprintln!(
        "beyond grip: v(4 s) = {v:.3} m/s vs {:.3} at the grip, slip {:.3} J",
        3.0 * a_grip,
        l.slip
    );
    assert!(l.slip <= 1.05 * floor, "slip {} J", l.slip);
    // The staircase uses at least 97 % of the grip (aero aside).
    assert!(v >= 0.97 * 3.0 * a_grip && v <= 3.0 * a_grip, "{v}");
    // Back on the trace during the hold, without a wound-up overshoot.
    let mut top = 0.0_f64;
    for t in 5..=30 {
        sim.run_until(at(f64::from(t))).unwrap();
        top = top.max(wheels(&sim).speed_mps(at(f64::from(t))));
    }
    let v = wheels(&sim).speed_mps(at(30.0));
    eprintln!("hold: top {top:.3} m/s, v(30 s) {v:.4} m/s");
    assert!((v - 15.0).abs() < 0.1 && top < 15.5, "{v}, top {top}");
}

/// The staircase by hand: at rest before a launch the demand is the grip at `v_min`; the
/// next step comes at the predicted time, at the grip for the predicted speed; a speed
/// message cancels the steps and re-plans from the measured speed.
#[test]
fn the_traction_bound_plans_a_staircase_within_the_grip() {
    let rl = bolt_with_traction(0.7);
    let cycle =
        DriveCycle::from_points("launch", &[(0.0, 0.0), (10.0, 0.0), (14.0, 14.0)]).unwrap();
    let mut top = Coupled::new("top");
    top.add_input("speed_mps");
    top.add_output("demand_w");
    let params = DriverParams {
        lookahead_s: 1.0,
        ..DriverParams::default()
    };
    let mut d = Driver::new(params, cycle).unwrap();
    d.set_vehicle(rl.clone());
    top.add_atomic("d", d);
    top.connect("speed_mps", "d.speed_mps")
        .connect("d.demand_w", "demand_w");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim.inject_named(at(10.0), "speed_mps", Msg::Value(0.0))
        .unwrap();
    sim.inject_named(at(10.5), "speed_mps", Msg::Value(1.0))
        .unwrap();
    sim.run_until(at(10.6)).unwrap();
    let d = demands(&mut sim);
    let grip = rl.drive_hub_limit_n(0.0, f64::NAN).unwrap() * GRIP_PLAN_FRACTION;
    let v_min = 0.1;
    // At rest: the grip at v_min (the plan, 3.5 m/s² to 3.5 m/s, wants ~10 kW).
    assert_eq!(d[0], (at(10.0), grip * v_min));
    // Then a step at the predicted time of each speed 0.2, 0.3, … m/s, at the grip there.
    let mut u = v_min;
    let mut t = at(10.0);
    for &(ti, p) in &d[1..] {
        if ti >= at(10.5) {
            break;
        }
        let next = u + (STAIR_STEP_FRACTION * u).max(STAIR_MIN_STEP_MPS);
        let dt = rl
            .time_to_speed_s(
                grip * u,
                if t == at(10.0) { 0.0 } else { u },
                next,
                0.0,
                v_min,
            )
            .unwrap();
        assert_eq!(ti, t + Duration::from_secs(dt).unwrap());
        assert_relative_eq!(p, grip * next, max_relative = 1e-12);
        (u, t) = (next, ti);
    }
    assert!(u > 1.0, "steps up to {u} m/s before 10.5 s");
    // The measured 1 m/s at 10.5 s re-plans: the grip at 1 m/s.
    let replan = d.iter().find(|x| x.0 == at(10.5)).unwrap();
    assert_relative_eq!(replan.1, grip * 1.0, max_relative = 1e-12);
}

/// A gentle launch (1.5 m/s², the UDDS's) only touches the grip near rest: its staircase
/// jumps to about the speed where the plan fits (the held grip power still gives the plan's
/// acceleration on average over the step), a few steps, not the fine steps (0.02 m/s here)
/// of a launch held at the grip.
#[test]
fn a_gentle_launch_takes_a_few_steps() {
    let (dp, wp) = bolt_wheels(0.7);
    let cycle = DriveCycle::from_points("gentle", &[(0.0, 0.0), (2.0, 0.0), (12.0, 15.0)]).unwrap();
    let mut sim = rig_wheels(dp, cycle, wp.clone());
    sim.run_until(at(3.0)).unwrap();
    let during: Vec<(Time, f64)> = demands(&mut sim)
        .into_iter()
        .filter(|&(t, _)| t > at(2.0) && t < at(3.0))
        .collect();
    let mut l = Ledger::default();
    wheels(&sim).ledger(at(3.0), &mut l);
    let floor = 0.5 * wp.road_load.effective_mass_kg() * wp.v_min_mps.powi(2);
    eprintln!("gentle launch: {during:?}, slip {:.3} J", l.slip);
    // The v_min event's re-plan (the grip at v_min again), the jump and a step or two.
    assert!(during.len() <= 4, "{during:?}");
    assert!(l.slip <= 1.05 * floor, "{}", l.slip);
    let v = wheels(&sim).speed_mps(at(3.0));
    assert!((v - 1.5).abs() < 0.05, "{v}");
}

/// Regression (issue 16, the launch measure's remaining slip): a vehicle brought almost to a
/// stop at a grid point (a few mm/s, the target 0) was driven with
/// `F = F_road − m_eff·v·(1/h + k_p) > 0` at `v_min`: the force `P/v_min` balanced the rolling
/// resistance, the vehicle crawled on below `v_min` and the whole power was slip until the
/// next launch. A plan that ends at rest now never drives: the vehicle coasts to the stop.
#[test]
fn a_crawling_vehicle_with_a_stopped_target_coasts_to_the_stop() {
    let stop = DriveCycle::from_points("stop", &[(0.0, 0.0), (20.0, 0.0)]).unwrap();
    let wp = WheelsParams {
        initial_speed_mps: 0.003,
        ..WheelsParams::new(bolt())
    };
    let mut sim = rig_wheels(DriverParams::default(), stop, wp);
    sim.run_until(at(10.0)).unwrap();
    assert!(demands(&mut sim).iter().all(|&(_, d)| d <= 0.0));
    assert!(wheels(&sim).is_stopped());
    let mut l = Ledger::default();
    wheels(&sim).ledger(at(10.0), &mut l);
    assert_eq!(l.slip, 0.0);
}
