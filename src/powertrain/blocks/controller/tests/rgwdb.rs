//! Tests of FASTSim's RGWDB strategy (`Strategy::Greedy`): the kinetic-energy buffer, the
//! engine's efficient power, its on-time causes, braking with the engine on, and the
//! discharge and regen buffers that derate the battery's limits.

use super::*;

/// Vehicle mass \[kg\] and pack of the greedy-buffer tests.
const MASS: f64 = 1500.0;
const CAP_J: f64 = 3.0e6;
const SOC_MIN: f64 = 0.2;
const SOC_MAX: f64 = 0.8;
const V_BUF: f64 = 25.0;
const P_ON: f64 = 30e3;
const P_EFF: f64 = 10e3;

pub(super) fn greedy() -> Strategy {
    Strategy::GreedyBuffers {
        engine_on_power_w: P_ON,
        engine_power_w: P_EFF,
        engine_min_on_s: 5.0,
        engine_forced_on_speed_mps: Some(35.0),
        soc_fc_on_buffer_speed_mps: V_BUF,
        soc_fc_on_buffer_coeff: 1.0,
        soc_disch_buffer: None,
        soc_regen_buffer: None,
    }
}

fn greedy_ctl() -> Controller {
    let mut c = Controller::new(ControllerParams::new(greedy())).unwrap();
    c.set_context(ControllerContext {
        mass_kg: MASS,
        pack: Some(crate::powertrain::vehicle::PackFacts {
            capacity_j: CAP_J,
            soc_min: SOC_MIN,
            soc_max: SOC_MAX,
        }),
        ..ctx()
    })
    .unwrap();
    c
}

/// The buffer SOC at `v`: soc_min + ½·m·(v_b² − v²)⁺ / (capacity·(soc_max − soc_min)).
fn buffer_soc(v: f64) -> f64 {
    SOC_MIN + 0.5 * MASS * (V_BUF * V_BUF - v * v).max(0.0) / (CAP_J * (SOC_MAX - SOC_MIN))
}

#[test]
fn greedy_engine_forced_on_below_the_kinetic_energy_buffer() {
    let c = greedy_ctl();
    for v in [0.0, 10.0, 20.0] {
        let b = buffer_soc(v);
        let below = c.split(&Inputs {
            soc: b - 1e-6,
            ..inp(2e3, v)
        });
        let above = c.split(&Inputs {
            soc: b + 1e-6,
            ..inp(2e3, v)
        });
        assert!(below.engine_on && below.mode == Mode::Charging, "v {v}");
        assert!(!above.engine_on && above.mode == Mode::Electric, "v {v}");
    }
    // Above the buffer speed there is no buffer: the engine stays off down to soc_min.
    let r = c.split(&Inputs {
        soc: SOC_MIN + 1e-6,
        ..inp(2e3, V_BUF + 1.0)
    });
    assert!(!r.engine_on);
}

#[test]
fn greedy_engine_runs_at_its_efficient_power_the_motor_takes_the_rest() {
    let c = greedy_ctl();
    let low = buffer_soc(10.0) - 0.01;
    // Small demand: the engine at P_EFF, the motor absorbs the surplus.
    let r = c.split(&Inputs {
        soc: low,
        ..inp(4e3, 10.0)
    });
    assert_eq!(r.engine_w, P_EFF);
    assert_relative_eq!(r.motor_w, 4e3 / ETA_D - P_EFF, max_relative = REL);
    assert_relative_eq!(wheel(&r, false), 4e3, max_relative = REL);
    // Demand above P_EFF, within the motor: still P_EFF, the motor assists.
    let r = c.split(&Inputs {
        soc: low,
        ..inp(25e3, 10.0)
    });
    assert_eq!(r.engine_w, P_EFF);
    assert_relative_eq!(r.motor_w, 25e3 / ETA_D - P_EFF, max_relative = REL);
    // Beyond the motor maximum by more than P_EFF: the engine takes the rest.
    let d = (P_M + 2.0 * P_EFF) * ETA_D;
    let r = c.split(&inp(d, 10.0));
    assert!(r.engine_on);
    assert_relative_eq!(r.motor_w, P_M, max_relative = REL);
    assert_relative_eq!(r.engine_w, 2.0 * P_EFF, max_relative = REL);
    assert_eq!(r.shortfall_w, 0.0);
    // At standstill the engine charges through the motor, the wheels get nothing.
    let r = c.split(&Inputs {
        soc: buffer_soc(0.0) - 0.01,
        ..inp(0.0, 0.0)
    });
    assert_eq!((r.engine_w, r.motor_w), (P_EFF, -P_EFF));
}

#[test]
fn greedy_power_speed_and_on_time_causes() {
    let mut c = greedy_ctl();
    let high = buffer_soc(0.0) + 0.05;
    let at = |d: f64, v: f64, t: f64| Inputs {
        soc: high,
        time_s: t,
        ..inp(d, v)
    };
    assert!(!step(&mut c, at(P_ON * ETA_D * 0.99, 10.0, 0.0)).engine_on);
    let r = step(&mut c, at(P_ON * ETA_D * 1.01, 10.0, 1.0));
    assert!(r.engine_on && r.mode == Mode::Engine);
    // Demand drops: held on until 5 s after it turned on, with a wake-up then.
    let r = step(&mut c, at(1e3, 10.0, 3.0));
    assert!(r.engine_on);
    assert_eq!(r.wake_at_s, Some(6.0));
    assert!(!step(&mut c, at(1e3, 10.0, 6.0)).engine_on);
    // Above the forced-on speed (strictly).
    assert!(!step(&mut c, at(1e3, 35.0, 20.0)).engine_on);
    assert!(step(&mut c, at(1e3, 35.1, 21.0)).engine_on);
    // Inhibited: battery only.
    let r = c.split(&Inputs {
        inhibit: true,
        ..at(P_ON * 2.0, 10.0, 40.0)
    });
    assert!(!r.engine_on && r.mode == Mode::Inhibited && r.engine_w == 0.0);
}

#[test]
fn greedy_braking_with_the_engine_on_charges_within_the_charge_limit() {
    let c = greedy_ctl();
    let low = buffer_soc(10.0) - 0.01;
    // Light braking: the motor regenerates it all and the engine adds P_EFF.
    let r = c.split(&Inputs {
        soc: low,
        ..inp(-2e3, 10.0)
    });
    assert_eq!(r.engine_w, P_EFF);
    assert_eq!(r.brake_w, 0.0);
    assert_relative_eq!(r.motor_w, -2e3 * ETA_D - P_EFF, max_relative = REL);
    // A charge limit leaves only part of P_EFF for the engine.
    let chg = 8e3;
    let r = c.split(&Inputs {
        soc: low,
        max_charge_w: chg,
        ..inp(-2e3, 10.0)
    });
    let gen_cap = c.ctx.generating_cap_w(chg);
    assert_relative_eq!(r.engine_w, gen_cap - 2e3 * ETA_D, max_relative = 1e-9);
    assert_relative_eq!(-r.motor_w, gen_cap, max_relative = 1e-9);
    assert!(terminal(&c, &r, 0.0, false) >= -chg * (1.0 + 1e-9));
}

#[test]
fn greedy_without_a_pack_has_no_buffer_and_rejects_bad_settings() {
    let c = ctl(greedy());
    assert!(
        !c.split(&Inputs {
            soc: 0.0,
            ..inp(1e3, 0.0)
        })
        .engine_on
    );
    let bad = ControllerParams::new(Strategy::GreedyBuffers {
        engine_on_power_w: P_ON,
        engine_power_w: P_EFF,
        engine_min_on_s: 5.0,
        engine_forced_on_speed_mps: None,
        soc_fc_on_buffer_speed_mps: -1.0,
        soc_fc_on_buffer_coeff: 1.0,
        soc_disch_buffer: None,
        soc_regen_buffer: None,
    });
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("strategy.soc_fc_on_buffer_speed_mps"), "{e}");
    let p: ControllerParams = ron::from_str(
        "(strategy: GreedyBuffers(engine_on_power_w: 3e4, engine_power_w: 1e4, \
         soc_fc_on_buffer_speed_mps: 26.8))",
    )
    .unwrap();
    assert!(matches!(
        p.strategy,
        Strategy::GreedyBuffers { soc_fc_on_buffer_coeff, engine_min_on_s, .. }
            if soc_fc_on_buffer_coeff == 1.0 && engine_min_on_s == 0.0
    ));
}

/// RGWDB's discharge and regen buffers against hand values: the pack (3 MJ, SOC 0.2–0.8, so
/// 1.8 MJ usable) and 1500 kg; at rest a 20 m/s discharge buffer reserves ½·1500·400 = 300 kJ,
/// a SOC width of 1/6 above 0.2.
#[test]
fn rgwdb_buffers_derate_the_battery_limits_linearly() {
    let c = greedy_ctl();
    let ctx = &c.ctx;
    let b = SpeedBuffer {
        speed_mps: 20.0,
        coeff: 1.0,
    };
    let width = 300e3 / 1.8e6;
    assert_eq!(greedy::disch_factor(ctx, &b, 0.9, 0.0), 1.0);
    assert!((greedy::disch_factor(ctx, &b, 0.2 + width / 2.0, 0.0) - 0.5).abs() < 1e-12);
    assert_eq!(greedy::disch_factor(ctx, &b, 0.2, 0.0), 0.0);
    // At the buffer's speed there is no buffer; a coefficient scales it.
    assert_eq!(greedy::disch_factor(ctx, &b, 0.21, 20.0), 1.0);
    let b2 = SpeedBuffer { coeff: 2.0, ..b };
    assert!((greedy::disch_factor(ctx, &b2, 0.2 + width, 0.0) - 0.5).abs() < 1e-12);
    // The regen buffer grows with speed above its own: at 30 m/s, ½·1500·(900 − 400) = 375 kJ.
    let r = SpeedBuffer {
        speed_mps: 20.0,
        coeff: 1.0,
    };
    let w = 375e3 / 1.8e6;
    assert_eq!(greedy::regen_factor(ctx, &r, 0.5, 30.0), 1.0);
    assert!((greedy::regen_factor(ctx, &r, 0.8 - w / 4.0, 30.0) - 0.25).abs() < 1e-12);
    assert_eq!(greedy::regen_factor(ctx, &r, 0.8, 30.0), 0.0);
    assert_eq!(greedy::regen_factor(ctx, &r, 0.79, 10.0), 1.0);
}
