//! Unit tests of `battery.rs`.
use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
use super::*;
use crate::powertrain::physics::battery::{Capacity, ChargeEfficiency, Ocv, RcBranch};
use crate::powertrain::physics::map::Table1D;

/// Located state events: the locator's bracket (1e-9 s) plus the picosecond rounding.
const EVENT_TOL_S: f64 = 1e-6;
/// Linear dynamics (bucket, constant OCV): RK4 is exact to rounding.
const LINEAR_TOL: f64 = 1e-12;
/// RK4 with 0.1 s steps against closed forms with time constants ≥ 10 s.
const RK4_TOL: f64 = 1e-7;

fn bucket(e_wh: f64, eta: f64, soc_min: f64) -> BatteryModel {
    BatteryModel {
        capacity: Capacity::EnergyWh(e_wh),
        ocv: Some(Ocv::Constant(350.0)),
        r0_ohm: 0.0,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::Constant(eta),
        soc_min,
        soc_max: 0.95,
        max_discharge_power_w: None,
        max_charge_power_w: None,
    }
}

fn block(battery: BatteryModel, soc0: f64) -> BatteryParams {
    BatteryParams {
        battery,
        initial_soc: soc0,
        aux_w: 0.0,
        sample_period_s: 1.0,
        method: Method::Rk4,
        h_max_s: 0.1,
    }
}

fn ledger_closes(r: &Rig, secs: f64) -> Ledger {
    let l = r.ledger::<Battery>(secs);
    let x = r.block::<Battery>().state_at(t(secs));
    let rhs = x[X_TERM] + l.battery_loss + l.rc_storage_change;
    assert!(
        rel(l.battery_chemical_out, rhs) < LEDGER_TOL,
        "{} vs {rhs}",
        l.battery_chemical_out
    );
    l
}

#[test]
fn bucket_constant_power_discharge_is_linear_and_closes() {
    let (e_wh, eta, soc0) = (10_000.0, 0.95, 0.9);
    let mut p = block(bucket(e_wh, eta, 0.1), soc0);
    p.aux_w = 500.0;
    let b = Battery::new(p).unwrap();
    assert!(b.is_bucket());
    let mut r = Rig::new(b);
    r.value(0.0, "load_w", 9_500.0).run_until(600.5);
    let p_w = 10_000.0;
    let e_j = e_wh * 3600.0;
    let outs = r.outputs();
    let soc = on(&outs, "soc");
    assert_eq!(soc.len(), 601); // samples at 0, 1, …, 600 s
    for &(ts, s) in &soc {
        assert!(
            rel(s, soc0 - p_w * ts / (eta * e_j)) < LINEAR_TOL,
            "{ts}: {s}"
        );
    }
    // The sample at 0 is of the initial state, before the input (same instant, bag order).
    assert!(on(&outs, "current_a")
        .iter()
        .skip(1)
        .all(|&(_, i)| rel(i, p_w / 350.0) < LINEAR_TOL));
    let l = ledger_closes(&r, 600.5);
    assert!(rel(l.battery_chemical_out, p_w * 600.5 / eta) < LINEAR_TOL);
    assert!(rel(l.battery_loss, p_w * 600.5 * (1.0 / eta - 1.0)) < 1e-9);
    assert!(rel(l.aux, 500.0 * 600.5) < LINEAR_TOL);
    assert_eq!(l.rc_storage_change, 0.0);
    assert!(r.block::<Battery>().unserved_j(t(600.5)).abs() < 1e-6);
    // Charging: P·η goes in.
    let mut r = Rig::new(Battery::new(block(bucket(e_wh, eta, 0.1), 0.5)).unwrap());
    r.value(0.0, "source_w", 20_000.0).run_until(100.0);
    let s = r.probe::<Battery>(100.0, "soc");
    assert!(rel(s, 0.5 + 20e3 * 100.0 * eta / e_j) < LINEAR_TOL);
    let l = ledger_closes(&r, 100.0);
    assert!(rel(l.battery_chemical_out, -20e3 * 100.0 * eta) < LINEAR_TOL);
}

#[test]
fn internal_resistance_matches_closed_forms() {
    // OCV 360 V, R₀ = 0.1 Ω, 35 kW: I = 100 A, V = 350 V.
    let bp = BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 50.0,
            nominal_voltage_v: 360.0,
        },
        ocv: Some(Ocv::Constant(360.0)),
        r0_ohm: 0.1,
        ..bucket(1.0, 1.0, 0.0)
    };
    let b = Battery::new(block(bp, 0.8)).unwrap();
    assert!(!b.is_bucket());
    let mut r = Rig::new(b);
    r.value(0.0, "load_w", 35_000.0).run_until(600.0);
    let outs = r.outputs();
    let cur = on(&outs, "current_a");
    let volt = on(&outs, "voltage_v");
    let (_, i_end) = *cur.last().unwrap();
    assert!(rel(i_end, 100.0) < 1e-12);
    assert!(rel(volt.last().unwrap().1, 350.0) < 1e-12);
    let soc = on(&outs, "soc");
    let &(ts, s) = soc.last().unwrap();
    assert_eq!(ts, 600.0);
    assert!(rel(s, 0.8 - 100.0 * 600.0 / (3600.0 * 50.0)) < LINEAR_TOL);
    let l = ledger_closes(&r, 600.0);
    assert!(rel(l.battery_loss, 100.0 * 100.0 * 0.1 * 600.0) < 1e-9);
    assert!(rel(l.battery_chemical_out, 360.0 * 100.0 * 600.0) < 1e-9);
    // 324 kW resistance limit reported.
    let md = on(&outs, "max_discharge_w");
    assert!(rel(md.last().unwrap().1, 360.0 * 360.0 / 0.4) < 1e-12);
}

#[test]
fn rc_branch_ledger_closes_and_stores_half_c_v_squared() {
    let (r1, c1) = (0.02, 1000.0); // τ = 20 s
    let bp = BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 50.0,
            nominal_voltage_v: 360.0,
        },
        ocv: Some(Ocv::Table(
            Table1D::new(vec![0.0, 1.0], vec![320.0, 400.0]).unwrap(),
        )),
        r0_ohm: 0.05,
        rc: Some(RcBranch {
            r1_ohm: r1,
            c1_f: c1,
        }),
        efficiency: ChargeEfficiency::Constant(0.98),
        ..bucket(1.0, 1.0, 0.0)
    };
    let mut r = Rig::new(Battery::new(block(bp, 0.7)).unwrap());
    r.value(0.0, "load_w", 30_000.0)
        .value(50.0, "load_w", -20_000.0)
        .value(80.3, "aux_w", 1_000.0)
        .run_until(120.25);
    let l = ledger_closes(&r, 120.25);
    let x = r.block::<Battery>().state_at(t(120.25));
    let half_cv2 = 0.5 * c1 * x[X_V1] * x[X_V1];
    assert!(rel(l.rc_storage_change, half_cv2) < RK4_TOL, "{half_cv2}");
    assert!(rel(l.aux, 1000.0 * (120.25 - 80.3)) < 1e-9);
    assert!(r.block::<Battery>().unserved_j(t(120.25)).abs() < 1e-6);
}

#[test]
fn soc_min_event_at_the_analytic_time_then_recharge() {
    // 1 kWh, 10 kW from SOC 0.5 to 0.2: 108 s.
    let mut r = Rig::new(Battery::new(block(bucket(1000.0, 1.0, 0.2), 0.5)).unwrap());
    r.value(0.0, "load_w", 10_000.0).run_until(150.0);
    let outs = r.outputs();
    let md = on(&outs, "max_discharge_w");
    let (t0, _) = *md.iter().find(|&&(_, p)| p == 0.0).unwrap();
    assert!((t0 - 108.0).abs() < EVENT_TOL_S, "{t0}");
    assert!(md.iter().all(|&(ts, p)| (ts < t0) == (p > 0.0)));
    let soc_ev = on(&outs, "soc");
    let ev = soc_ev.iter().find(|&&(ts, _)| ts == t0).unwrap();
    assert!((ev.1 - 0.2).abs() < 1e-8);
    // The current drops to 0 at the event; the SOC stays at the bound.
    let cur = on(&outs, "current_a");
    assert!(cur
        .iter()
        .filter(|&&(ts, _)| ts >= t0)
        .all(|&(_, i)| i == 0.0));
    let s150 = r.probe::<Battery>(150.0, "soc");
    assert!((s150 - 0.2).abs() < 1e-8);
    // The request beyond the bound is not delivered.
    let unserved = r.block::<Battery>().unserved_j(t(150.0));
    assert!(rel(unserved, 10e3 * (150.0 - 108.0)) < 1e-6, "{unserved}");
    ledger_closes(&r, 150.0);
    // Charging moves the SOC back inside: the samples report discharge available again
    // (the dynamics release the bound at the next input).
    r.value(150.0, "load_w", -5_000.0)
        .value(160.0, "load_w", 1_000.0)
        .run_until(170.0);
    let outs = r.outputs();
    let md = on(&outs, "max_discharge_w");
    assert!(
        md.iter().all(|&(ts, p)| (ts > 150.0) == (p > 0.0)),
        "{md:?}"
    );
    let s = r.probe::<Battery>(170.0, "soc");
    let expect = 0.2 + (5e3 * 10.0 - 1e3 * 10.0) / 3.6e6;
    assert!((s - expect).abs() < 1e-8, "{s} vs {expect}");
    ledger_closes(&r, 170.0);
}

/// An OCV table with `extrapolate: Error` whose grid is exactly `[soc_min, soc_max]`: the
/// battery runs into both bounds (RK4 stages past them before the events are located)
/// without an out-of-grid query, and a grid short of the range is refused, naming the
/// field.
#[test]
fn an_error_ocv_table_covering_exactly_the_soc_range_runs_into_both_bounds() {
    use crate::table::Extrapolate;
    let table = |lo: f64, hi: f64| {
        Ocv::Table(
            Table1D::new(vec![lo, hi], vec![330.0, 390.0])
                .unwrap()
                .with_extrapolate(Extrapolate::Error),
        )
    };
    let cell = |ocv: Ocv| BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 3.0,
            nominal_voltage_v: 360.0,
        },
        ocv: Some(ocv),
        r0_ohm: 0.05,
        ..bucket(1.0, 1.0, 0.2)
    };
    let mut r = Rig::new(Battery::new(block(cell(table(0.2, 0.95)), 0.3)).unwrap());
    r.value(0.0, "load_w", 20_000.0)
        .value(40.0, "load_w", -30_000.0)
        .run_until(200.0);
    let outs = r.outputs();
    assert!(on(&outs, "max_discharge_w").iter().any(|&(_, p)| p == 0.0));
    assert!(on(&outs, "max_charge_w").iter().any(|&(_, p)| p == 0.0));
    let soc = r.probe::<Battery>(200.0, "soc");
    assert!((soc - 0.95).abs() < 1e-8, "{soc}");
    ledger_closes(&r, 200.0);
    let err = Battery::new(block(cell(table(0.25, 0.95)), 0.3))
        .err()
        .unwrap();
    assert_eq!(err.field(), "battery.ocv");
    assert!(err.to_string().contains("[0.2, 0.25)"), "{err}");
}

#[test]
fn soc_max_event_blocks_charging() {
    // 1 kWh from 0.9 to 0.95 at 18 kW charge: 10 s.
    let mut r = Rig::new(Battery::new(block(bucket(1000.0, 1.0, 0.1), 0.9)).unwrap());
    r.value(0.0, "source_w", 18_000.0).run_until(20.0);
    let outs = r.outputs();
    let mc = on(&outs, "max_charge_w");
    let (t1, _) = *mc.iter().find(|&&(_, p)| p == 0.0).unwrap();
    assert!((t1 - 10.0).abs() < EVENT_TOL_S, "{t1}");
    assert!((r.probe::<Battery>(20.0, "soc") - 0.95).abs() < 1e-8);
}

#[test]
fn limited_request_is_delivered_limited_and_signalled_at_once() {
    let mut bp = bucket(10_000.0, 1.0, 0.1);
    bp.max_discharge_power_w = Some(20_000.0);
    let mut r = Rig::new(Battery::new(block(bp, 0.8)).unwrap());
    r.value(0.5, "load_w", 30_000.0)
        .value(0.5, "aux_w", 1_000.0)
        .value(2.25, "load_w", 10_000.0)
        .run_until(5.0);
    let outs = r.outputs();
    let md = on(&outs, "max_discharge_w");
    // Emitted at the input instant (not only at the samples).
    assert!(md.contains(&(0.5, 20_000.0)), "{md:?}");
    assert!(!md.iter().any(|&(ts, _)| ts == 2.25));
    let cur = on(&outs, "current_a");
    assert!(cur.contains(&(0.5, 20_000.0 / 350.0)));
    let unserved = r.block::<Battery>().unserved_j(t(5.0));
    assert!(rel(unserved, 11_000.0 * 1.75) < 1e-9);
    ledger_closes(&r, 5.0);
    // One zero-time answer (at 0.5 s, limited); the ordinary input at 2.25 s costs none:
    // internal transitions = samples at 0..=5 s (1 s period) + 1.
    let samples = r.block::<Battery>().hybrid().stats().samples;
    assert_eq!(samples, 6);
    assert_eq!(r.sim.stats().internal_transitions, samples + 1);
}

#[test]
fn resistance_limit_crossing_is_an_event() {
    // OCV 100..200 V over SOC, R₀ = 1 Ω: V_oc²/4 = 5 kW at OCV = 141.42 V (SOC 0.4142).
    let bp = BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 1.0,
            nominal_voltage_v: 150.0,
        },
        ocv: Some(Ocv::Table(
            Table1D::new(vec![0.0, 1.0], vec![100.0, 200.0]).unwrap(),
        )),
        r0_ohm: 1.0,
        ..bucket(1.0, 1.0, 0.0)
    };
    let mut r = Rig::new(Battery::new(block(bp, 0.5)).unwrap());
    r.value(0.0, "load_w", 5_000.0).run_until(100.0);
    let outs = r.outputs();
    let md = on(&outs, "max_discharge_w");
    let ev = md
        .iter()
        .find(|&&(ts, _)| ts.fract() != 0.0)
        .expect("an event between samples");
    assert!(rel(ev.1, 5_000.0) < 1e-6, "{ev:?}");
    let soc = on(&outs, "soc");
    let s = soc.iter().find(|&&(ts, _)| ts == ev.0).unwrap().1;
    assert!((s - (2f64.sqrt() - 1.0)).abs() < 1e-6, "{s}");
    ledger_closes(&r, 100.0);
    assert!(r.block::<Battery>().unserved_j(t(100.0)) > 0.0);
}

/// Regression (issue 16): the bucket needs no OCV; without one it reports no voltage and
/// no current, and its energy is that of the same bucket with an OCV.
#[test]
fn a_bucket_without_ocv_works_in_power_alone() {
    let mut no_ocv = bucket(10_000.0, 0.95, 0.1);
    no_ocv.ocv = None;
    let mut with = Rig::new(Battery::new(block(bucket(10_000.0, 0.95, 0.1), 0.8)).unwrap());
    let mut without = Rig::new(Battery::new(block(no_ocv, 0.8)).unwrap());
    for r in [&mut with, &mut without] {
        r.value(0.0, "load_w", 3_600.0)
            .value(2.0, "load_w", -1_800.0)
            .run_until(4.0);
    }
    let (a, b) = (with.ledger::<Battery>(4.0), without.ledger::<Battery>(4.0));
    assert_eq!(
        a.battery_chemical_out.to_bits(),
        b.battery_chemical_out.to_bits()
    );
    assert_eq!(a.battery_loss.to_bits(), b.battery_loss.to_bits());
    let outs = without.outputs();
    assert!(on(&outs, "voltage_v").is_empty() && on(&outs, "current_a").is_empty());
    assert!(!on(&outs, "soc").is_empty());
    assert!(!on(&with.outputs(), "voltage_v").is_empty());
}

#[test]
fn ledger_extrapolates_between_transitions() {
    let mut r = Rig::new(Battery::new(block(bucket(10_000.0, 1.0, 0.1), 0.8)).unwrap());
    r.value(0.0, "load_w", 3_600.0).run_until(0.25);
    // Last transition at 0.0 (input); the copy is integrated to 0.75.
    let l = r.ledger::<Battery>(0.75);
    assert!(rel(l.battery_chemical_out, 3600.0 * 0.75) < LINEAR_TOL);
}

#[test]
fn params_from_ron_and_errors_name_the_field() {
    let p: BatteryParams = ron::from_str(
        "(battery: (capacity: EnergyWh(66000.0), ocv: Constant(350.0), soc_min: 0.05),
          initial_soc: 0.9, aux_w: 300.0)",
    )
    .unwrap();
    assert_eq!(p.sample_period_s, 1.0);
    assert_eq!(p.h_max_s, 0.1);
    assert_eq!(p.method, Method::Rk4);
    Battery::new(p.clone()).unwrap();
    assert!(ron::from_str::<BatteryParams>(
        "(battery: (capacity: EnergyWh(1.0), ocv: Constant(1.0)), initial_soc: 0.5, dt: 1.0)"
    )
    .is_err());
    let field = |f: fn(&mut BatteryParams)| {
        let mut q = p.clone();
        f(&mut q);
        Battery::new(q).err().unwrap().field()
    };
    assert_eq!(field(|q| q.initial_soc = 0.01), "initial_soc");
    assert_eq!(field(|q| q.initial_soc = 1.5), "initial_soc");
    // Regression (issue 16): the message gives the bounds' values, not only their names.
    let mut q = p.clone();
    q.initial_soc = 0.01;
    let msg = Battery::new(q).err().unwrap().to_string();
    assert!(
        msg.contains(
            "initial_soc = 0.01: must be in [battery.soc_min, battery.soc_max] = [0.05, 1]"
        ),
        "{msg}"
    );
    assert_eq!(field(|q| q.aux_w = -1.0), "aux_w");
    assert_eq!(field(|q| q.sample_period_s = 0.0), "sample_period_s");
    assert_eq!(field(|q| q.h_max_s = f64::NAN), "h_max_s");
    assert_eq!(field(|q| q.battery.soc_min = -0.1), "battery.soc_min");
    assert_eq!(
        field(|q| q.method = Method::Rk45 {
            rtol: -1.0,
            atol: 0.0
        }),
        "method.rtol"
    );
    // The offending tolerance is named (an infinite atol used to be reported as rtol).
    assert_eq!(
        field(|q| q.method = Method::Rk45 {
            rtol: 1e-6,
            atol: f64::INFINITY
        }),
        "method.atol"
    );
    let e = Battery::new(BatteryParams {
        initial_soc: 2.0,
        ..p
    })
    .err()
    .unwrap();
    assert!(e.to_string().starts_with("initial_soc = 2"), "{e}");
}
