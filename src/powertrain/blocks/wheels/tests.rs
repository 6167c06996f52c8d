//! Unit tests of the Wheels: closed forms (coast-down, constant force), events, the ledger.

use super::*;
use crate::devs::{Coupled, Simulation};
use crate::powertrain::road_load::{grade_angle, DriveType, RotatingMass, Traction};
use approx::assert_relative_eq;

/// RK4 at h = 0.01 s against the closed-form coast-down (speed and distance), relative.
const COAST_REL_TOL: f64 = 1e-6;
/// Closure of the wheels' own ledger at h = 0.01 s, relative to the shaft energy.
const LEDGER_REL_TOL: f64 = 1e-9;
/// Closure when a constant brake or regeneration power is held into the stop (dv/dt ∝ 1/v
/// below a few m/s: fixed-step RK4 at 0.01 s is far less accurate there; module docs).
const STIFF_LEDGER_REL_TOL: f64 = 1e-5;
/// Closure after a launch from rest at a constant 20 kW (dv/dt = P/(m·v) from v_min: the
/// stiffest case for fixed-step RK4 at 0.01 s; measured 1.7e-3).
const LAUNCH_LEDGER_REL_TOL: f64 = 5e-3;
/// Grade work and distance are integrated as one linear invariant: rounding only.
const GRADE_REL_TOL: f64 = 1e-12;
/// Located event positions [m] (event tolerance 1e-9 s × 10 m/s, plus rounding).
const EVENT_POSITION_TOL_M: f64 = 1e-7;

const PORTS: [&str; 5] = ["motor_w", "engine_w", "brake_w", "grade", "alarm_m"];

fn car() -> RoadLoad {
    RoadLoad {
        mass_kg: 1500.0,
        rotating_mass: RotatingMass::Equivalent(40.0),
        drag_coef: 0.3,
        frontal_area_m2: 2.2,
        air_density_kg_m3: 1.2,
        rolling_coef: 0.009,
        g_mps2: 9.81,
        traction: None,
    }
}

fn params(v0: f64) -> WheelsParams {
    WheelsParams {
        initial_speed_mps: v0,
        ..WheelsParams::new(car())
    }
}

/// The block alone, every input a root input of the same name, outputs `speed_mps` and
/// `position_m` recorded.
fn rig(p: &WheelsParams) -> Simulation<Msg> {
    let mut top = Coupled::new("top");
    for name in PORTS {
        top.add_input(name);
        top.connect(name, format!("w.{name}"));
    }
    top.add_output("speed_mps").add_output("position_m");
    top.add_atomic("w", Wheels::new(p).unwrap());
    top.connect("w.speed_mps", "speed_mps")
        .connect("w.position_m", "position_m");
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim
}

fn at(t: f64) -> Time {
    Time::from_secs(t).unwrap()
}

fn inject(sim: &mut Simulation<Msg>, t: f64, port: &str, v: f64) {
    sim.inject_named(at(t), port, Msg::Value(v)).unwrap();
}

fn wheels(sim: &Simulation<Msg>) -> &Wheels {
    sim.model::<Wheels>(sim.find_model("top.w").unwrap())
        .unwrap()
}

/// `(time, speed, position)` per output instant (speed and position are sent together).
fn trace(sim: &mut Simulation<Msg>) -> Vec<(Time, f64, f64)> {
    let out = sim.take_outputs();
    out.chunks(2)
        .map(|c| {
            assert_eq!((c[0].port, c[1].port, c[0].time), (0, 1, c[1].time));
            (
                c[0].time,
                c[0].value.value().unwrap(),
                c[1].value.value().unwrap(),
            )
        })
        .collect()
}

fn ledger(sim: &Simulation<Msg>, t: f64) -> Ledger {
    let mut l = Ledger::default();
    wheels(sim).ledger(at(t), &mut l);
    l
}

/// Sinks of the wheels' own balance: driveline + slip + road work + brakes + ΔKE.
fn wheel_sinks(l: &Ledger) -> f64 {
    l.driveline_loss + l.slip + l.aero + l.rolling + l.grade + l.brakes + l.kinetic_change
}

#[test]
fn params_parse_validate_and_name_fields() {
    let p: WheelsParams = ron::from_str(
        "(road_load: (mass_kg: 1500.0, drag_coef: 0.3, frontal_area_m2: 2.2, \
         rolling_coef: 0.008), driveline_eff: 0.95, initial_speed_mps: 3.0)",
    )
    .unwrap();
    p.validate().unwrap();
    assert_eq!(p.sample_period_s, 0.1);
    assert!(ron::from_str::<WheelsParams>(
        "(road_load: (mass_kg: 1.0, drag_coef: 0.3, \
         frontal_area_m2: 2.2, rolling_coef: 0.008), drivline_eff: 0.9)"
    )
    .is_err());
    let bad = |f: fn(&mut WheelsParams)| {
        let mut p = params(0.0);
        f(&mut p);
        p.validate().unwrap_err().to_string()
    };
    assert!(bad(|p| p.driveline_eff = 1.1).starts_with("driveline_eff"));
    assert!(bad(|p| p.v_min_mps = 0.0).starts_with("v_min_mps"));
    assert!(bad(|p| p.initial_speed_mps = -1.0).starts_with("initial_speed_mps"));
    assert!(bad(|p| p.h_max_s = f64::NAN).starts_with("h_max_s"));
    assert!(bad(|p| p.sample_period_s = 0.0).starts_with("sample_period_s"));
    assert!(bad(|p| p.road_load.mass_kg = 0.0).starts_with("road_load.mass_kg"));
    assert!(Wheels::new(&{
        let mut p = params(0.0);
        p.driveline_eff = 0.0;
        p
    })
    .is_err());
}

#[test]
fn coast_down_matches_closed_form() {
    let v0 = 30.0;
    let p = params(v0);
    let cd = p.road_load.coast_down(v0).unwrap();
    let mut sim = rig(&p);
    let t_end = 60.0;
    sim.run_until(at(t_end)).unwrap();
    let tr = trace(&mut sim);
    let mut checked = 0;
    for &(t, v, x) in &tr {
        let t = t.as_secs();
        if t % 0.1 > 1e-9 && 0.1 - t % 0.1 > 1e-9 {
            continue; // the v_min event
        }
        assert_relative_eq!(v, cd.speed_at(t), max_relative = COAST_REL_TOL);
        assert_relative_eq!(x, cd.distance_at(t), max_relative = COAST_REL_TOL);
        checked += 1;
    }
    assert_eq!(checked, 601);
    // Extrapolation between transitions (ledger/probe path) at a non-sample time.
    let mut sim = rig(&p);
    sim.run_until(at(12.345)).unwrap();
    let w = wheels(&sim);
    assert!(w.hybrid().last_time() < at(12.345));
    assert_relative_eq!(
        w.speed_mps(at(12.345)),
        cd.speed_at(12.345),
        max_relative = COAST_REL_TOL
    );
    assert_relative_eq!(
        w.position_m(at(12.345)),
        cd.distance_at(12.345),
        max_relative = COAST_REL_TOL
    );
    let (mut probe, mut q) = (Vec::new(), crate::powertrain::block::Quantities::default());
    w.probe(
        at(12.345),
        &mut crate::powertrain::block::Probe::new(&mut probe, &mut q),
    );
    assert_eq!(probe[0].0, "speed_mps");
    assert_relative_eq!(
        probe[0].1,
        cd.speed_at(12.345),
        max_relative = COAST_REL_TOL
    );
    // The coast-down's energy: ΔKE = −(aero + rolling), nothing else.
    let l = ledger(&sim, 12.345);
    assert_eq!(
        (l.slip, l.brakes, l.grade, l.driveline_loss),
        (0.0, 0.0, 0.0, 0.0)
    );
    assert!(l.aero > 0.0 && l.rolling > 0.0 && l.kinetic_change < 0.0);
    assert!(wheel_sinks(&l).abs() <= LEDGER_REL_TOL * l.kinetic_change.abs());
}

#[test]
fn coast_down_stops_at_the_closed_form_stop_time() {
    let v0 = 12.0;
    let p = params(v0);
    let cd = p.road_load.coast_down(v0).unwrap();
    let mut sim = rig(&p);
    sim.run_until(at(cd.stop_time_s() + 5.0)).unwrap();
    let tr = trace(&mut sim);
    let stop = tr.iter().position(|&(_, v, _)| v == 0.0).unwrap();
    let (t_stop, _, x_stop) = tr[stop];
    assert_relative_eq!(
        t_stop.as_secs(),
        cd.stop_time_s(),
        max_relative = COAST_REL_TOL
    );
    assert_relative_eq!(x_stop, cd.stop_distance_m(), max_relative = COAST_REL_TOL);
    assert!(wheels(&sim).is_stopped());
}

#[test]
fn constant_grade_work_is_m_g_sin_theta_times_distance() {
    let grade = 0.06;
    let mut sim = rig(&params(20.0));
    inject(&mut sim, 0.0, "grade", grade);
    inject(&mut sim, 0.0, "motor_w", 40_000.0);
    sim.run_until(at(30.0)).unwrap();
    let l = ledger(&sim, 30.0);
    let x = wheels(&sim).position_m(at(30.0));
    let rl = car();
    let expected = rl.mass_kg * rl.g_mps2 * grade_angle(grade).sin() * x;
    assert!(x > 500.0);
    assert_relative_eq!(l.grade, expected, max_relative = GRADE_REL_TOL);
    // Downhill: negative grade work (potential energy released).
    let mut sim = rig(&params(20.0));
    inject(&mut sim, 0.0, "grade", -grade);
    sim.run_until(at(10.0)).unwrap();
    let l = ledger(&sim, 10.0);
    let x = wheels(&sim).position_m(at(10.0));
    assert_relative_eq!(
        l.grade,
        -rl.mass_kg * rl.g_mps2 * grade_angle(grade).sin() * x,
        max_relative = GRADE_REL_TOL
    );
}

fn ke0_of(v: f64) -> f64 {
    0.5 * car().effective_mass_kg() * v * v
}

#[test]
fn stops_at_zero_without_negative_speed_or_chatter_and_moves_off() {
    let p = params(8.0);
    let mut sim = rig(&p);
    inject(&mut sim, 0.0, "brake_w", 10_000.0);
    sim.run_until(at(10.0)).unwrap();
    let tr = trace(&mut sim);
    assert!(tr.iter().all(|&(_, v, _)| v >= 0.0));
    let stop = tr.iter().position(|&(_, v, _)| v == 0.0).unwrap();
    let (t_stop, _, x_stop) = tr[stop];
    assert!(t_stop < at(6.0), "stopped at {t_stop}");
    assert!(t_stop.ticks() % Time::from_secs(0.1).unwrap().ticks() != 0);
    // Events: v_min and the stop, nothing else.
    let w = wheels(&sim);
    assert_eq!(w.stats().state_events, 2);
    assert!(w.is_stopped());
    // While stopped (brake still held): only samples, speed 0, position frozen.
    let after: Vec<_> = tr[stop + 1..].to_vec();
    let period = Time::from_secs(0.1).unwrap().ticks();
    assert!(after
        .iter()
        .all(|&(t, v, x)| v == 0.0 && x == x_stop && t.ticks() % period == 0));
    let samples_after = (100 - t_stop.ticks() / period) as usize;
    assert_eq!(after.len(), samples_after);
    let samples_before = w.stats().samples;
    // All the kinetic energy went into brakes, aero and rolling.
    let l = ledger(&sim, 10.0);
    let ke0 = ke0_of(8.0);
    assert_relative_eq!(l.kinetic_change, -ke0, max_relative = 1e-12);
    assert!(wheel_sinks(&l).abs() <= STIFF_LEDGER_REL_TOL * ke0);
    assert!(l.brakes > 0.0);
    // Uphill with too little power and the brake released: still stopped, power into slip.
    inject(&mut sim, 10.0, "brake_w", 0.0);
    inject(&mut sim, 10.0, "grade", 0.1);
    inject(&mut sim, 10.0, "motor_w", 100.0);
    sim.run_until(at(12.0)).unwrap();
    let w = wheels(&sim);
    assert!(w.is_stopped());
    assert_eq!(w.stats().state_events, 2);
    assert_eq!(w.stats().samples, samples_before + 20);
    let l2 = ledger(&sim, 12.0);
    assert_relative_eq!(l2.slip - l.slip, 200.0, max_relative = 1e-12);
    // Enough power: moves off, forward only.
    inject(&mut sim, 12.0, "motor_w", 20_000.0);
    sim.run_until(at(15.0)).unwrap();
    let w = wheels(&sim);
    assert!(!w.is_stopped());
    assert!(w.speed_mps(at(15.0)) > 1.0 && w.position_m(at(15.0)) > x_stop + 1.0);
    let l3 = ledger(&sim, 15.0);
    let shaft = w.shaft_energy_j(at(15.0));
    assert_relative_eq!(shaft, 8.0 * 0.0 + 200.0 + 60_000.0, max_relative = 1e-12);
    let err = (shaft - wheel_sinks(&l3)).abs() / shaft.max(ke0);
    assert!(err <= LAUNCH_LEDGER_REL_TOL, "{err:e}");
}

/// In the power-driven regime `dK/dt` is the sum of the booked flows: every RK45 step
/// changes `K` by exactly the booked energies, so the ledger closes to rounding even at a
/// loose tolerance (which only costs trace accuracy).
#[test]
fn kinetic_form_closes_the_ledger_whatever_the_tolerance() {
    let run = |rtol: f64| {
        let p = WheelsParams {
            method: Method::Rk45 { rtol, atol: rtol },
            h_max_s: 1.0,
            sample_period_s: 1.0,
            driveline_eff: 0.95,
            ..params(10.0)
        };
        let mut sim = rig(&p);
        inject(&mut sim, 0.0, "motor_w", 30_000.0);
        inject(&mut sim, 10.0, "motor_w", -10_000.0);
        inject(&mut sim, 10.0, "brake_w", 5_000.0);
        inject(&mut sim, 12.0, "grade", 0.05);
        sim.run_until(at(15.0)).unwrap();
        let l = ledger(&sim, 15.0);
        let w = wheels(&sim);
        let shaft = w.shaft_energy_j(at(15.0));
        (shaft, l, w.speed_mps(at(15.0)), w.stats().steps.accepted)
    };
    let (shaft, l, v_loose, steps_loose) = run(1e-3);
    assert_relative_eq!(
        shaft,
        30_000.0 * 10.0 - 10_000.0 * 5.0,
        max_relative = 1e-12
    );
    let err = (shaft - wheel_sinks(&l)).abs() / shaft.abs();
    assert!(err <= GRADE_REL_TOL, "closure {err:e} at rtol 1e-3");
    assert_eq!((l.slip, l.regen_shortfall), (0.0, 0.0));
    assert!(l.brakes > 0.0 && l.grade > 0.0);
    let (_, _, v_tight, steps_tight) = run(1e-10);
    assert!(
        steps_loose < steps_tight,
        "{steps_loose} vs {steps_tight} steps"
    );
    assert_relative_eq!(v_loose, v_tight, max_relative = 1e-4);
}

#[test]
fn ledger_closes_with_driveline_traction_limit_regen_and_grades() {
    let mut p = params(0.0);
    p.driveline_eff = 0.92;
    p.road_load.traction = Some(Traction {
        friction_coef: 0.3,
        drive_axle_weight_frac: 0.6,
        cg_height_m: 0.5,
        wheelbase_m: 2.6,
        drive: DriveType::Fwd,
        front_weight_frac: None,
    });
    let mut sim = rig(&p);
    // Launch: slip below v_min and at the traction limit.
    inject(&mut sim, 0.0, "motor_w", 60_000.0);
    inject(&mut sim, 3.0, "engine_w", 20_000.0);
    inject(&mut sim, 7.5, "grade", 0.04);
    inject(&mut sim, 12.0, "engine_w", 0.0);
    inject(&mut sim, 12.0, "motor_w", -15_000.0); // regen at speed
    inject(&mut sim, 14.25, "grade", -0.03);
    inject(&mut sim, 16.0, "motor_w", 0.0);
    inject(&mut sim, 16.0, "brake_w", 25_000.0);
    inject(&mut sim, 19.0, "brake_w", 0.0);
    sim.run_until(at(30.0)).unwrap();
    let w = wheels(&sim);
    assert!(w.speed_mps(at(30.0)) > 5.0);
    let l = ledger(&sim, 30.0);
    let shaft = w.shaft_energy_j(at(30.0));
    let expected = 60_000.0 * 12.0 + 20_000.0 * 9.0 - 15_000.0 * 4.0;
    assert_relative_eq!(shaft, expected, max_relative = 1e-12);
    assert!(l.slip > 0.0 && l.driveline_loss > 0.0 && l.brakes > 0.0);
    assert!(l.slip >= 0.0);
    assert_eq!(w.regen_shortfall_j(at(30.0)), 0.0);
    let err = (shaft - wheel_sinks(&l)).abs() / shaft.abs();
    assert!(err <= LEDGER_REL_TOL, "wheels ledger error {err:e}");
    // Driveline loss: (1 − η) motoring, (1/η − 1) regenerating.
    let dl = (1.0 - 0.92) * (60_000.0 * 12.0 + 20_000.0 * 9.0) + (1.0 / 0.92 - 1.0) * 60_000.0;
    assert_relative_eq!(l.driveline_loss, dl, max_relative = 1e-12);
}

#[test]
fn regen_below_v_min_is_reported_as_shortfall_not_negative_slip() {
    let mut sim = rig(&params(3.0));
    inject(&mut sim, 0.0, "motor_w", -5_000.0); // never cut: regen into standstill
    sim.run_until(at(5.0)).unwrap();
    let tr = trace(&mut sim);
    // The v_min event is emitted (speed ≈ v_min, off the sample grid).
    let period = Time::from_secs(0.1).unwrap().ticks();
    assert!(tr
        .iter()
        .any(|&(t, v, _)| t.ticks() % period != 0 && (v - 0.1).abs() < 1e-6));
    let w = wheels(&sim);
    assert!(w.is_stopped());
    let l = ledger(&sim, 5.0);
    let short = w.regen_shortfall_j(at(5.0));
    let shaft = w.shaft_energy_j(at(5.0));
    assert!(short > 0.0 && l.slip.abs() < 1e-6);
    let err = (shaft + short - wheel_sinks(&l)).abs() / shaft.abs();
    assert!(err <= STIFF_LEDGER_REL_TOL, "{err:e}");
}

#[test]
fn alarm_fires_once_at_the_position() {
    let mut p = params(10.0);
    p.road_load.drag_coef = 0.0;
    p.road_load.rolling_coef = 0.0;
    let mut sim = rig(&p);
    inject(&mut sim, 0.0, "alarm_m", 53.3);
    inject(&mut sim, 7.0, "alarm_m", 5.0); // behind: never fires
    sim.run_until(at(10.0)).unwrap();
    let tr = trace(&mut sim);
    let period = Time::from_secs(0.1).unwrap().ticks();
    let events: Vec<_> = tr
        .iter()
        .filter(|(t, _, _)| t.ticks() % period != 0)
        .collect();
    assert_eq!(events.len(), 1);
    let (t, v, x) = *events[0];
    assert!((x - 53.3).abs() < EVENT_POSITION_TOL_M);
    assert!((t.as_secs() - 5.33).abs() < 1e-9 && v == 10.0);
    assert_eq!(wheels(&sim).hybrid().system().alarm_m(), 5.0);
}

/// A motoring input beyond the traction limit is answered with the speed at the input
/// instant (the Driver re-plans from it); one within the limit, and regeneration, are not.
#[test]
fn a_motoring_power_beyond_the_traction_limit_is_answered_with_the_speed() {
    let mut p = params(10.0);
    p.sample_period_s = 1.0;
    p.road_load.traction = Some(Traction {
        friction_coef: 0.7,
        drive_axle_weight_frac: 0.6,
        cg_height_m: 0.5,
        wheelbase_m: 2.6,
        drive: DriveType::Fwd,
        front_weight_frac: None,
    });
    let limit = p.road_load.drive_hub_limit_n(0.0, f64::NAN).unwrap();
    let mut sim = rig(&p);
    // Within the limit at 10 m/s (0.9·F·v): no answer.
    inject(&mut sim, 0.25, "motor_w", 0.9 * limit * 10.0);
    // Beyond it (2·F·v): answered at once.
    inject(&mut sim, 0.5, "motor_w", 2.0 * limit * 10.0);
    // Regenerating beyond it: not this answer (the traction-limit state event covers it).
    inject(&mut sim, 0.75, "motor_w", -2.0 * limit * 10.0);
    sim.run_until(at(0.9)).unwrap();
    let tr = trace(&mut sim);
    let times: Vec<Time> = tr.iter().map(|o| o.0).collect();
    assert_eq!(times, [Time::ZERO, at(0.5)], "{tr:?}");
    assert!(tr[1].1 > 10.0 && tr[1].1 < 11.0, "{tr:?}");
}

/// Regression (issue 17): with RK45, a launch after a stop used to start with the step
/// proposal kept through the stop (the whole `h_max`), reach far across `v_min` (the kink of
/// `F = P/max(v, v_min)`) and be rejected several times in a row; the step now ends just past
/// the predicted `v_min` crossing and is accepted at once.
#[test]
fn rk45_launch_after_a_stop_takes_no_rejected_step() {
    let p = WheelsParams {
        method: Method::Rk45 {
            rtol: 1e-6,
            atol: 1e-6,
        },
        h_max_s: 1.0,
        sample_period_s: 1.0,
        ..params(0.0)
    };
    let mut sim = rig(&p);
    sim.run_until(at(5.0)).unwrap();
    let before = wheels(&sim).stats();
    assert!(wheels(&sim).is_stopped());
    // 5 kW from rest: F = η·P/v_min ≈ 50 kN, v_min is reached after ≈ 3 ms.
    inject(&mut sim, 5.0, "motor_w", 5_000.0);
    sim.run_until(at(5.001)).unwrap();
    let launch = wheels(&sim).stats();
    assert_eq!(launch.look_aheads, before.look_aheads + 1);
    assert_eq!(launch.steps.rejected, before.steps.rejected, "{launch:?}");
    assert_eq!(
        launch.steps.accepted,
        before.steps.accepted + 1,
        "{launch:?}"
    );
    // The step's end is the v_min event, which follows.
    sim.run_until(at(5.01)).unwrap();
    let w = wheels(&sim);
    assert_eq!(w.stats().state_events, before.state_events + 1);
    assert!(!w.is_stopped() && w.speed_mps(at(5.01)) > p.v_min_mps);
}
