//! Unit tests of `battery.rs`.
use super::*;
use approx::assert_relative_eq;

use crate::table::{Extrapolate, Interpolation};

/// The quadratic solve is a few flops: `V·I` must reproduce `P` to rounding.
const SOLVE_TOL: f64 = 1e-12;
/// Closed-form checks of single expressions.
const EXACT: f64 = 1e-12;
/// RK4 with 1 s steps against closed forms with time constants ≥ 100 s.
const RK4_TOL: f64 = 1e-8;

fn cell() -> BatteryModel {
    BatteryModel {
        capacity: Capacity::ChargeAh {
            charge_ah: 50.0,
            nominal_voltage_v: 360.0,
        },
        ocv: Some(Ocv::Table(
            Table1D::new(vec![0.0, 1.0], vec![320.0, 400.0]).unwrap(),
        )),
        r0_ohm: 0.1,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::Constant(1.0),
        soc_min: 0.1,
        soc_max: 0.95,
        max_discharge_power_w: Some(150_000.0),
        max_charge_power_w: Some(50_000.0),
    }
}

fn rk4(b: &BatteryModel, x0: BatteryState, i: f64, dt: f64, n: usize) -> BatteryState {
    let add = |x: BatteryState, k: BatteryState, h: f64| {
        let (a, d) = (x.to_array(), k.to_array());
        BatteryState::from_array([a[0] + h * d[0], a[1] + h * d[1], a[2] + h * d[2]])
    };
    let mut x = x0;
    for _ in 0..n {
        let k1 = b.derivative(&x, i);
        let k2 = b.derivative(&add(x, k1, dt / 2.0), i);
        let k3 = b.derivative(&add(x, k2, dt / 2.0), i);
        let k4 = b.derivative(&add(x, k3, dt), i);
        let k = BatteryState::from_array(std::array::from_fn(|j| {
            (k1.to_array()[j] + 2.0 * k2.to_array()[j] + 2.0 * k3.to_array()[j] + k4.to_array()[j])
                / 6.0
        }));
        x = add(x, k, dt);
    }
    x
}

#[test]
fn current_solve_satisfies_v_times_i() {
    let mut b = cell();
    b.rc = Some(RcBranch {
        r1_ohm: 0.05,
        c1_f: 2000.0,
    });
    let mut x = b.initial_state(0.6);
    x.v1_v = 3.0;
    for p in [-200e3, -50e3, -1.0, 1e-6, 1.0, 10e3, 100e3, 300e3] {
        let sol = b.terminal_current(&x, p);
        assert!(!sol.is_limited(), "{p}");
        let i = sol.current_a();
        assert_relative_eq!(b.terminal_voltage(&x, i) * i, p, max_relative = SOLVE_TOL);
        assert_eq!(i.signum(), p.signum());
    }
    assert_eq!(b.terminal_current(&x, 0.0).current_a(), 0.0);
    // R₀ = 0: I = P/V_oc.
    b.r0_ohm = 0.0;
    let i = b.terminal_current(&x, 10e3).current_a();
    assert_relative_eq!(i, 10e3 / b.effective_ocv_v(&x), max_relative = EXACT);
}

#[test]
fn resistance_power_limit() {
    let b = cell();
    let x = b.initial_state(0.5); // OCV = 360 V
    let p_max = 360.0 * 360.0 / (4.0 * 0.1);
    assert_relative_eq!(b.resistance_power_limit_w(&x), p_max, max_relative = EXACT);
    match b.terminal_current(&x, 2.0 * p_max) {
        CurrentSolve::Limited { current_a, power_w } => {
            assert_relative_eq!(power_w, p_max, max_relative = EXACT);
            assert_relative_eq!(current_a, 1800.0, max_relative = EXACT);
            assert_relative_eq!(
                b.terminal_voltage(&x, current_a) * current_a,
                p_max,
                max_relative = EXACT
            );
        }
        other => panic!("expected Limited, got {other:?}"),
    }
    // Just inside the limit the root is real and V·I = P.
    let sol = b.terminal_current(&x, p_max * (1.0 - 1e-9));
    assert!(!sol.is_limited());
    assert!(sol.current_a().is_finite());
    // Huge charge requests are always solvable.
    let i = b.terminal_current(&x, -1e9).current_a();
    assert_relative_eq!(
        b.terminal_voltage(&x, i) * i,
        -1e9,
        max_relative = SOLVE_TOL
    );
    // Available power: the 150 kW limit binds, then the SOC bound.
    assert_eq!(b.available_discharge_power_w(&x, None), 150e3);
    let mut b2 = b.clone();
    b2.max_discharge_power_w = None;
    assert_relative_eq!(
        b2.available_discharge_power_w(&x, None),
        p_max,
        max_relative = EXACT
    );
    assert_eq!(b.available_charge_power_w(&x, None), 50e3);
    let low = b.initial_state(0.1);
    assert_eq!(b.available_discharge_power_w(&low, None), 0.0);
    let high = b.initial_state(0.95);
    assert_eq!(b.available_charge_power_w(&high, None), 0.0);
    // SOC headroom over 1 s: (0.95 − 0.94)·E_max/1 s.
    let near = b.initial_state(0.94);
    assert_relative_eq!(
        b.available_charge_power_w(&near, Some(1.0)),
        50e3_f64.min(0.01 * b.energy_capacity_j()),
        max_relative = 1e-9
    );
}

#[test]
fn soc_linear_discharge_over_one_hour() {
    let mut b = cell();
    b.efficiency = ChargeEfficiency::Constant(0.95);
    let i = 25.0; // C/2
    let x0 = b.initial_state(0.9);
    let x = rk4(&b, x0, i, 1.0, 3600);
    // Discharging: dSOC/dt = −I/(η·3600·Q) ⇒ ΔSOC = −I·1 h/(η·Q).
    assert_relative_eq!(x.soc, 0.9 - i / (0.95 * 50.0), max_relative = RK4_TOL);
    // Charging: dSOC/dt = −I·η/(3600·Q).
    let x = rk4(&b, b.initial_state(0.2), -i, 1.0, 3600);
    assert_relative_eq!(x.soc, 0.2 + i * 0.95 / 50.0, max_relative = RK4_TOL);
}

#[test]
fn rc_step_response() {
    let mut b = cell();
    let (r1, c1) = (0.02, 10_000.0); // τ = 200 s
    b.rc = Some(RcBranch {
        r1_ohm: r1,
        c1_f: c1,
    });
    let i = 100.0;
    for t in [50usize, 200, 1000] {
        let x = rk4(&b, b.initial_state(0.8), i, 1.0, t);
        let exact = i * r1 * (1.0 - (-(t as f64) / (r1 * c1)).exp());
        assert_relative_eq!(x.v1_v, exact, max_relative = RK4_TOL);
    }
}

#[test]
fn thermal_steady_state() {
    let mut b = cell();
    b.thermal = Some(ThermalParams {
        heat_capacity_j_per_k: 1000.0,
        thermal_resistance_k_per_w: 0.05,
        ambient_c: 25.0,
        initial_c: None,
    });
    let i = 40.0;
    let x = b.initial_state(0.8);
    assert_eq!(x.temp_c, 25.0);
    let t_ss = 25.0 + i * i * 0.1 * 0.05;
    let mut xs = x;
    xs.temp_c = t_ss;
    assert!(b.derivative(&xs, i).temp_c.abs() < 1e-12);
    // τ_th = 50 s: after 1000 s it has settled to e^−20.
    let x = rk4(&b, x, i, 1.0, 1000);
    assert_relative_eq!(x.temp_c, t_ss, max_relative = RK4_TOL);
    // With the RC branch at steady state (V₁ = I·R₁) it adds I²R₁.
    b.rc = Some(RcBranch {
        r1_ohm: 0.02,
        c1_f: 100.0,
    });
    let xs = BatteryState {
        soc: 0.8,
        v1_v: i * 0.02,
        temp_c: 25.0 + i * i * (0.1 + 0.02) * 0.05,
    };
    let d = b.derivative(&xs, i);
    assert!(d.temp_c.abs() < 1e-12 && d.v1_v.abs() < 1e-12, "{d:?}");
}

#[test]
fn conservation_chemical_minus_terminal_is_losses() {
    let mut b = cell();
    b.efficiency = ChargeEfficiency::Constant(0.97);
    b.rc = Some(RcBranch {
        r1_ohm: 0.03,
        c1_f: 500.0,
    });
    for (v1, p) in [(2.0, 40e3), (-1.0, -30e3), (0.5, 1e3), (3.0, -1e3)] {
        let mut x = b.initial_state(0.55);
        x.v1_v = v1;
        let i = b.terminal_current(&x, p).current_a();
        let pb = b.power_balance(&x, i);
        assert_relative_eq!(pb.terminal_w, p, max_relative = SOLVE_TOL);
        let losses = pb.efficiency_loss_w + pb.r0_loss_w + pb.rc_loss_w + pb.rc_storage_rate_w;
        assert_relative_eq!(pb.chemical_w - pb.terminal_w, losses, max_relative = 1e-10);
        assert!(pb.efficiency_loss_w >= 0.0 && pb.r0_loss_w >= 0.0);
        // Chemical power is consistent with the SOC derivative: −OCV·Q·3600·dSOC/dt.
        let d = b.derivative(&x, i);
        assert_relative_eq!(
            pb.chemical_w,
            -b.ocv_v(x.soc) * b.charge_capacity_ah() * SECONDS_PER_HOUR * d.soc,
            max_relative = 1e-10
        );
        // RC storage term is ½C₁·d(V₁²)/dt.
        assert_relative_eq!(
            pb.rc_storage_rate_w,
            500.0 * x.v1_v * d.v1_v,
            max_relative = 1e-10
        );
    }
}

#[test]
fn energy_bucket_one_way_efficiency() {
    let b = BatteryModel {
        capacity: Capacity::EnergyWh(750.0),
        ocv: Some(Ocv::Constant(200.0)),
        r0_ohm: 0.0,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::Constant(0.9848857801796105),
        soc_min: 0.25,
        soc_max: 0.95,
        max_discharge_power_w: None,
        max_charge_power_w: None,
    };
    b.validate().unwrap();
    let eta = 0.9848857801796105;
    assert_relative_eq!(
        b.bucket_energy_rate_w(10e3, 22.0),
        -10e3 / eta,
        max_relative = EXACT
    );
    assert_relative_eq!(
        b.bucket_energy_rate_w(-10e3, 22.0),
        10e3 * eta,
        max_relative = EXACT
    );
    assert_eq!(b.energy_capacity_j(), 2.7e6);
    assert_relative_eq!(
        b.soc_from_energy(b.energy_from_soc(0.6)),
        0.6,
        max_relative = EXACT
    );
    assert_relative_eq!(b.charge_capacity_ah(), 750.0 / 200.0, max_relative = EXACT);
}

/// The Bolt's C-rate × temperature table: at 22 °C and 1C discharge, P_chem = P/η(1, 22).
#[test]
fn bolt_table_efficiency() {
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/vehicles/bev_2020_chevrolet_bolt.json"
    );
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    let f = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let em = &v["battery"]["eff_model"];
    let g = em["grid"].as_array().unwrap();
    let vals = em["values_[crate][temp]"]
        .as_array()
        .unwrap()
        .iter()
        .map(f)
        .collect();
    let table = Table2D::new(f(&g[0]), f(&g[1]), vals).unwrap();
    let b = BatteryModel {
        capacity: Capacity::EnergyWh(66_000.0),
        ocv: Some(Ocv::Constant(350.0)),
        r0_ohm: 0.0,
        rc: None,
        thermal: None,
        efficiency: ChargeEfficiency::CRateTemperature(table),
        soc_min: 0.0,
        soc_max: 1.0,
        max_discharge_power_w: Some(165e3),
        max_charge_power_w: Some(165e3),
    };
    b.validate().unwrap();
    let slice = &em["eff_vs_crate_at_22C"];
    let (crates, effs) = (f(&slice["crate"]), f(&slice["eff"]));
    let k = crates.iter().position(|&c| c == 1.0).unwrap();
    assert_relative_eq!(
        b.bucket_chemical_power_w(66e3, DEFAULT_TEMPERATURE_C),
        66e3 / effs[k],
        max_relative = 1e-12
    );
    let k = crates.iter().position(|&c| c == -1.0).unwrap();
    assert_relative_eq!(
        b.bucket_chemical_power_w(-66e3, DEFAULT_TEMPERATURE_C),
        -66e3 * effs[k],
        max_relative = 1e-12
    );
}

#[test]
fn validation_names_fields_and_ron_form() {
    let b: BatteryModel = ron::from_str(
        "(capacity: EnergyWh(750.0), ocv: Table((x: [0.0, 1.0], y: [200.0, 240.0])),
          r0_ohm: 0.05, rc: Some((r1_ohm: 0.01, c1_f: 3000.0)),
          thermal: Some((heat_capacity_j_per_k: 2000.0, thermal_resistance_k_per_w: 0.1,
                         ambient_c: 20.0, initial_c: Some(30.0))),
          efficiency: Constant(0.98), soc_min: 0.25, soc_max: 0.95,
          max_discharge_power_w: Some(25000.0))",
    )
    .unwrap();
    b.validate().unwrap();
    assert_eq!(b.initial_state(0.5).temp_c, 30.0);
    assert_relative_eq!(
        b.ocv.as_ref().unwrap().mean_v(),
        220.0,
        max_relative = EXACT
    );
    assert!(ron::from_str::<BatteryModel>(
        "(capacity: EnergyWh(1.0), ocv: Constant(3.0), r_ohm: 0.1)"
    )
    .is_err());
    let bad = |edit: fn(&mut BatteryModel)| {
        let mut b = cell();
        edit(&mut b);
        b.validate().unwrap_err()
    };
    let field = |e: BatteryModelError| match e {
        BatteryModelError::Invalid(e) => e.field(),
        BatteryModelError::Table { field, .. } => field,
        BatteryModelError::MissingOcv => "ocv",
    };
    assert_eq!(field(bad(|b| b.r0_ohm = -1.0)), "r0_ohm");
    assert_eq!(field(bad(|b| b.soc_max = 0.05)), "soc_max");
    assert_eq!(field(bad(|b| b.soc_min = f64::NAN)), "soc_min");
    assert_eq!(
        field(bad(|b| b.efficiency = ChargeEfficiency::Constant(1.2))),
        "efficiency"
    );
    assert_eq!(field(bad(|b| b.ocv = Some(Ocv::Constant(0.0)))), "ocv");
    // Without an OCV only the bucket is accepted (`cell()` has a resistance).
    assert!(matches!(
        bad(|b| b.ocv = None),
        BatteryModelError::MissingOcv
    ));
    assert_eq!(
        field(bad(|b| b.max_charge_power_w = Some(0.0))),
        "max_charge_power_w"
    );
    assert_eq!(
        field(bad(|b| b.rc = Some(RcBranch {
            r1_ohm: 0.1,
            c1_f: -1.0
        }))),
        "rc.c1_f"
    );
    let e = bad(|b| {
        b.efficiency = ChargeEfficiency::CRateTemperature(
            Table2D::new(
                vec![0.0, 1.0],
                vec![0.0, 1.0],
                vec![vec![0.9; 2], vec![1.1, 0.9]],
            )
            .unwrap(),
        )
    });
    assert!(e.to_string().starts_with("efficiency: values[1][0]"), "{e}");
}

fn ocv_table(x: Vec<f64>, y: Vec<f64>, s: Interpolation, e: Extrapolate) -> Ocv {
    Ocv::Table(
        Table1D::new(x, y)
            .unwrap()
            .with_strategy(s)
            .with_extrapolate(e),
    )
}

/// The mean OCV of a step table is the exact integral of its steps over SOC ∈ [0, 1].
#[test]
fn mean_ocv_of_step_tables_against_hand_values() {
    let two = |s| ocv_table(vec![0.0, 0.5], vec![300.0, 400.0], s, Extrapolate::Clamp);
    // [0, 0.5): 300 V, [0.5, 1]: 400 V.
    assert_eq!(two(Interpolation::LeftNearest).mean_v(), 350.0);
    // (−∞, 0]: 300 V, (0, 1]: 400 V.
    assert_eq!(two(Interpolation::RightNearest).mean_v(), 400.0);
    // [0, 0.25): 300 V, [0.25, 1]: 400 V (the switch at the midpoint).
    assert_eq!(two(Interpolation::Nearest).mean_v(), 375.0);
    // Linear: 0.5·350 + 0.5·400.
    assert_eq!(two(Interpolation::Linear).mean_v(), 375.0);
    // A grid reaching beyond [0, 1]: [0, 0.2): 1, [0.2, 0.7): 2, [0.7, 1]: 3.
    let wide = ocv_table(
        vec![-0.5, 0.2, 0.7, 1.5],
        vec![1.0, 2.0, 3.0, 4.0],
        Interpolation::LeftNearest,
        Extrapolate::Clamp,
    );
    assert_relative_eq!(wide.mean_v(), 0.2 + 1.0 + 0.9, max_relative = EXACT);
    // And the charge capacity of an energy capacity follows it.
    let b = BatteryModel {
        capacity: Capacity::EnergyWh(700.0),
        ocv: Some(two(Interpolation::LeftNearest)),
        ..cell()
    };
    assert_relative_eq!(b.charge_capacity_ah(), 2.0, max_relative = EXACT);
}

/// `extrapolate: Error` on the OCV is a load-time promise: the table covers
/// `[soc_min, soc_max]` = [0.1, 0.95] here (`[0, 1]` with an energy capacity).
#[test]
fn an_error_ocv_table_must_cover_the_soc_range() {
    let with = |ocv: Ocv, capacity: Option<Capacity>| BatteryModel {
        ocv: Some(ocv),
        capacity: capacity.unwrap_or(cell().capacity),
        ..cell()
    };
    let err_table = |lo: f64, hi: f64| {
        ocv_table(
            vec![lo, hi],
            vec![320.0, 400.0],
            Interpolation::Linear,
            Extrapolate::Error,
        )
    };
    let e = with(err_table(0.2, 0.9), None).validate().unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(&e, BatteryModelError::Invalid(p) if p.field() == "ocv"),
        "{e:?}"
    );
    assert!(
        msg.contains("SOC [soc_min, soc_max]")
            && msg.contains("does not cover [0.1, 0.2) and (0.9, 0.95] of the domain [0.1, 0.95]"),
        "{msg}"
    );
    with(err_table(0.1, 0.95), None).validate().unwrap();
    with(err_table(0.0, 1.0), None).validate().unwrap();
    // Clamped, any grid is accepted.
    with(
        ocv_table(
            vec![0.2, 0.9],
            vec![320.0, 400.0],
            Interpolation::Linear,
            Extrapolate::Clamp,
        ),
        None,
    )
    .validate()
    .unwrap();
    // An energy capacity integrates the OCV over all SOC: [0, 1] must be covered.
    let msg = with(err_table(0.1, 0.95), Some(Capacity::EnergyWh(20_000.0)))
        .validate()
        .unwrap_err()
        .to_string();
    assert!(msg.contains("[0, 0.1) and (0.95, 1]"), "{msg}");
    with(err_table(0.0, 1.0), Some(Capacity::EnergyWh(20_000.0)))
        .validate()
        .unwrap();
}

/// The battery reads an `Error` table within `[soc_min, soc_max]` (an integrator stage past
/// a bound reads the bound); a clamped table as before, bit for bit.
#[test]
fn the_ocv_is_read_within_the_soc_range_under_error() {
    let b = BatteryModel {
        ocv: Some(ocv_table(
            vec![0.1, 0.95],
            vec![320.0, 400.0],
            Interpolation::Linear,
            Extrapolate::Error,
        )),
        ..cell()
    };
    b.validate().unwrap();
    assert_eq!(b.ocv_v(0.1), 320.0);
    assert_eq!(b.ocv_v(0.0999), 320.0);
    assert_eq!(b.ocv_v(0.951), 400.0);
    let x = BatteryState {
        soc: 0.0999,
        v1_v: 0.0,
        temp_c: DEFAULT_TEMPERATURE_C,
    };
    assert_eq!(b.effective_ocv_v(&x), 320.0);
    let c = cell();
    for soc in [-0.1, 0.05, 0.5, 0.97, 1.2] {
        let table = c.ocv.as_ref().unwrap();
        assert_eq!(c.ocv_v(soc).to_bits(), table.eval(soc).to_bits());
    }
}
