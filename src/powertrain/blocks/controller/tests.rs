//! Unit tests of the Controller: each strategy's decisions, the parameters, invariants over
//! random inputs, and the block in a simulation; the RGWDB strategy's tests in `tests/rgwdb.rs`,
//! the equivalent-consumption strategies' in `tests/ecms.rs`.

use super::decision::Inputs;
use super::*;
use crate::powertrain::physics::machine::{CombustionEngine, ElectricMachine};

use crate::devs::{Coupled, Simulation};
use crate::powertrain::map::EfficiencyMap;
use approx::assert_relative_eq;

const ETA_M: f64 = 0.9;
const ETA_R: f64 = 0.8;
const P_M: f64 = 50e3;
const ETA_I: f64 = 0.95;
const ETA_D: f64 = 0.98;
const ETA_G: f64 = 0.9;
const P_E: f64 = 60e3;
const REL: f64 = 1e-12;

fn ctx() -> ControllerContext {
    ControllerContext {
        driveline_eff: ETA_D,
        motor: Some(ElectricMachine {
            max_power_w: P_M,
            efficiency: EfficiencyMap::constant(ETA_M).unwrap(),
            regen_efficiency: Some(ETA_R),
            torque_limit: None,
        }),
        inverter_eff: Some(ETA_I),
        generator_eff: Some(ETA_G),
        engine: Some(CombustionEngine {
            max_power_w: P_E,
            efficiency: EfficiencyMap::constant(0.3).unwrap(),
            idle_fuel_w: 500.0,
            fuel_lhv_j_per_kg: 43e6,
            fuel_density_kg_per_l: 0.745,
        }),
        ..ControllerContext::default()
    }
}

fn ctl(s: Strategy) -> Controller {
    let mut c = Controller::new(ControllerParams::new(s)).unwrap();
    c.set_context(ctx()).unwrap();
    c
}

fn inp(d: f64, v: f64) -> Inputs {
    Inputs {
        demand_w: d,
        speed_mps: v,
        soc: 0.6,
        ..Inputs::default()
    }
}

/// One decision, keeping the state (as the block does).
fn step(c: &mut Controller, i: Inputs) -> Requests {
    let r = c.split(&i);
    c.state = r.state;
    c.last = r;
    r
}

/// Battery terminal power `load − source + aux` implied by `r`.
fn terminal(c: &Controller, r: &Requests, aux: f64, series: bool) -> f64 {
    let gen = if series {
        c.ctx.eta_gen() * r.engine_w
    } else {
        0.0
    };
    c.ctx.dc_for_shaft_w(r.motor_w) + aux - gen
}

/// Wheel power the Wheels block makes of the shaft powers.
fn wheel(r: &Requests, series: bool) -> f64 {
    let s = r.motor_w + if series { 0.0 } else { r.engine_w };
    if s >= 0.0 {
        s * ETA_D
    } else {
        s / ETA_D
    }
}

fn thermostat() -> Strategy {
    Strategy::SeriesThermostat {
        soc_low: 0.3,
        soc_high: 0.8,
        engine_power_w: 20e3,
    }
}

fn follower() -> Strategy {
    Strategy::PowerFollower {
        soc_target: 0.6,
        gain_w_per_soc: 1e5,
        min_power_w: 5e3,
        max_power_w: 40e3,
    }
}

fn parallel() -> Strategy {
    Strategy::ParallelSplit {
        engine_on_power_w: 15e3,
        soc_low: 0.4,
        soc_high: 0.6,
        charge_power_w: 5e3,
        engine_min_power_w: 8e3,
        engine_min_on_s: 5.0,
        engine_forced_on_speed_mps: Some(30.0),
    }
}

#[test]
fn bev_motoring_within_and_at_the_limits() {
    let c = ctl(Strategy::Bev);
    let r = c.split(&inp(10e3, 10.0));
    assert_relative_eq!(r.motor_w, 10e3 / ETA_D, max_relative = REL);
    assert_eq!((r.brake_w, r.engine_w, r.engine_on), (0.0, 0.0, false));
    assert_eq!((r.mode, r.shortfall_w), (Mode::Electric, 0.0));
    assert_relative_eq!(wheel(&r, false), 10e3, max_relative = REL);

    // Discharge limit binding, aux taken off first.
    let i = Inputs {
        max_discharge_w: 10e3,
        aux_w: 1e3,
        ..inp(10e3, 10.0)
    };
    let r = c.split(&i);
    let cap = 9e3 * ETA_I * ETA_M;
    assert_relative_eq!(r.motor_w, cap, max_relative = REL);
    assert_relative_eq!(terminal(&c, &r, 1e3, false), 10e3, max_relative = REL);
    assert_relative_eq!(r.shortfall_w, 10e3 - cap * ETA_D, max_relative = REL);

    // Motor maximum binding.
    let r = c.split(&inp(80e3, 10.0));
    assert_eq!(r.motor_w, P_M);
    assert_relative_eq!(r.shortfall_w, 80e3 - P_M * ETA_D, max_relative = REL);

    // Aux above the discharge limit: nothing left for traction.
    let i = Inputs {
        max_discharge_w: 500.0,
        aux_w: 1e3,
        ..inp(10e3, 10.0)
    };
    let r = c.split(&i);
    assert_eq!((r.motor_w, r.shortfall_w), (0.0, 10e3));
}

#[test]
fn bev_braking_regen_friction_and_limits() {
    let c = ctl(Strategy::Bev);
    // Full regen: exact, no friction.
    let r = c.split(&inp(-5e3, 10.0));
    assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
    assert_eq!(r.brake_w, 0.0);
    // Charge limit binding (aux adds to what the inverter may feed back).
    let i = Inputs {
        max_charge_w: 2e3,
        aux_w: 1e3,
        ..inp(-5e3, 10.0)
    };
    let r = c.split(&i);
    let shaft = 3e3 / ETA_I / ETA_R;
    assert_relative_eq!(r.motor_w, -shaft, max_relative = REL);
    assert_relative_eq!(r.brake_w, 5e3 - shaft / ETA_D, max_relative = REL);
    assert_relative_eq!(terminal(&c, &r, 1e3, false), -2e3, max_relative = REL);
    assert_relative_eq!(wheel(&r, false) - r.brake_w, -5e3, max_relative = REL);
    // Motor maximum binding.
    let r = c.split(&inp(-100e3, 20.0));
    assert_eq!(r.motor_w, -P_M);
    assert_relative_eq!(r.brake_w, 100e3 - P_M / ETA_D, max_relative = REL);
    // Battery full: all friction.
    let i = Inputs {
        max_charge_w: 0.0,
        ..inp(-5e3, 10.0)
    };
    assert_eq!(c.split(&i).brake_w, 5e3);
    assert_eq!(c.split(&i).motor_w, 0.0);
    // At or below the regen speed: all friction; just above: regen.
    let r = c.split(&inp(-5e3, 0.5));
    assert_eq!((r.motor_w, r.brake_w), (0.0, 5e3));
    assert!(c.split(&inp(-5e3, 0.51)).motor_w < 0.0);
    let mut p = ControllerParams::new(Strategy::Bev);
    p.regen_min_speed_mps = 2.0;
    let c2 = Controller::new(p).unwrap();
    assert_eq!(c2.split(&inp(-5e3, 1.5)).brake_w, 5e3);
    assert_eq!(c2.split(&inp(-5e3, 2.5)).motor_w, -5e3);
}

#[test]
fn ideal_context_and_map_motor() {
    // No context: lossless, unlimited.
    let c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
    assert_eq!(c.split(&inp(1e3, 5.0)).motor_w, 1e3);
    assert_eq!(c.split(&inp(-1e3, 5.0)).motor_w, -1e3);
    let i = Inputs {
        max_discharge_w: 700.0,
        aux_w: 200.0,
        ..inp(1e3, 5.0)
    };
    assert_eq!(c.split(&i).motor_w, 500.0);
    // A map motor (Prius-like): the discharge-limited request lands on the limit.
    let mut cx = ctx();
    cx.motor = Some(ElectricMachine {
        max_power_w: 53e3,
        efficiency: EfficiencyMap::map(vec![0.0, 0.4, 1.0], vec![0.85, 0.94, 0.92]).unwrap(),
        regen_efficiency: None,
        torque_limit: None,
    });
    let mut c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
    c.set_context(cx).unwrap();
    for lim in [2e3, 7e3, 20e3, 40e3] {
        let i = Inputs {
            max_discharge_w: lim,
            aux_w: 1050.0,
            max_charge_w: lim,
            ..inp(60e3, 10.0)
        };
        let r = c.split(&i);
        assert_relative_eq!(terminal(&c, &r, 1050.0, false), lim, max_relative = 1e-9);
        let r = c.split(&Inputs {
            demand_w: -60e3,
            ..i
        });
        assert_relative_eq!(terminal(&c, &r, 1050.0, false), -lim, max_relative = 1e-9);
    }
}

#[test]
fn conventional_engine_only() {
    let c = ctl(Strategy::Conventional);
    let r = c.split(&inp(10e3, 10.0));
    assert_relative_eq!(r.engine_w, 10e3 / ETA_D, max_relative = REL);
    assert_eq!((r.motor_w, r.brake_w, r.engine_on), (0.0, 0.0, true));
    assert_eq!(r.mode, Mode::Engine);
    let r = c.split(&inp(100e3, 10.0));
    assert_eq!(r.engine_w, P_E);
    assert_relative_eq!(r.shortfall_w, 100e3 - P_E * ETA_D, max_relative = REL);
    let r = c.split(&inp(-5e3, 10.0));
    assert_eq!(
        (r.engine_w, r.brake_w, r.motor_w, r.engine_on),
        (0.0, 5e3, 0.0, true)
    );
    let r = c.split(&Inputs {
        inhibit: true,
        ..inp(10e3, 10.0)
    });
    assert_eq!(
        (r.engine_w, r.engine_on, r.mode),
        (0.0, false, Mode::Inhibited)
    );
    assert_eq!(r.shortfall_w, 10e3);
    // At standstill with no demand the engine idles (on).
    assert!(c.split(&inp(0.0, 0.0)).engine_on);
}

/// Start-stop: the engine stops after the delay at rest with no demand (after its minimum
/// on-time) and starts at the first demand; fuel cut-off: off while decelerating hard at speed.
#[test]
fn conventional_start_stop_and_fuel_cut_off() {
    let mut c = ctl(Strategy::ConventionalStartStop {
        start_stop: Some(StartStop {
            engine_min_on_s: 5.0,
            stop_delay_s: 1.0,
            stopped_speed_mps: 0.05,
        }),
        fuel_cut_off: Some(FuelCutOff {
            min_speed_mps: 10.0,
            max_accel_mps2: -0.3,
        }),
    });
    let at = |t: f64, d: f64, v: f64| Inputs {
        time_s: t,
        ..inp(d, v)
    };
    // On since t = 0 (minimum on-time 5 s); at rest from t = 10.
    assert!(step(&mut c, at(0.0, 10e3, 5.0)).engine_on);
    let r = step(&mut c, at(10.0, 0.0, 0.0));
    assert!(r.engine_on, "the delay at rest has not passed");
    assert_eq!(r.wake_at_s, Some(11.0));
    let r = step(&mut c, at(11.0, 0.0, 0.0));
    assert_eq!((r.engine_on, r.engine_w), (false, 0.0));
    assert!(!step(&mut c, at(15.0, 0.0, 0.0)).engine_on);
    assert!(
        step(&mut c, at(16.0, 2e3, 0.0)).engine_on,
        "a demand starts it"
    );
    // Fuel cut-off: 20 → 19 m/s in 1 s (−1 m/s²) braking cuts; −0.1 m/s² does not.
    let mut c2 = ctl(Strategy::ConventionalStartStop {
        start_stop: None,
        fuel_cut_off: Some(FuelCutOff {
            min_speed_mps: 10.0,
            max_accel_mps2: -0.3,
        }),
    });
    assert!(step(&mut c2, at(0.0, 5e3, 20.0)).engine_on);
    assert!(!step(&mut c2, at(1.0, -5e3, 19.0)).engine_on);
    assert!(
        step(&mut c2, at(2.0, -1e3, 18.9)).engine_on,
        "gentle deceleration"
    );
    assert!(
        step(&mut c2, at(3.0, -5e3, 8.0)).engine_on,
        "below the speed"
    );
    // Without either part it is the Conventional strategy.
    let mut plain = ctl(Strategy::ConventionalStartStop {
        start_stop: None,
        fuel_cut_off: None,
    });
    assert!(step(&mut plain, at(100.0, 0.0, 0.0)).engine_on);
}

#[test]
fn thermostat_hysteresis_and_inhibit() {
    let mut c = ctl(thermostat());
    let at = |soc: f64| Inputs {
        soc,
        ..inp(0.0, 0.0)
    };
    let on = |c: &mut Controller, soc: f64| step(c, at(soc)).engine_on;
    assert!(!on(&mut c, 0.5));
    assert!(on(&mut c, 0.29));
    assert_eq!(c.last.mode, Mode::Charging);
    assert_eq!(c.last.engine_w, 20e3);
    assert!(on(&mut c, 0.5));
    assert!(on(&mut c, 0.79));
    assert!(!on(&mut c, 0.8));
    assert_eq!(c.last.mode, Mode::Electric);
    assert_eq!(c.last.engine_w, 0.0);
    assert!(!on(&mut c, 0.5));
    assert!(!on(&mut c, 0.3));
    assert!(on(&mut c, 0.29));
    // Unknown SOC changes nothing.
    assert!(on(&mut c, f64::NAN));
    // Inhibit: off, but the thermostat still wants it; back on when released.
    let r = step(
        &mut c,
        Inputs {
            inhibit: true,
            ..at(0.5)
        },
    );
    assert_eq!(
        (r.engine_on, r.engine_w, r.mode),
        (false, 0.0, Mode::Inhibited)
    );
    assert!(r.state.charging);
    assert!(on(&mut c, 0.5));
    // Operating point clamped to the engine maximum.
    let mut c = ctl(Strategy::SeriesThermostat {
        soc_low: 0.3,
        soc_high: 0.8,
        engine_power_w: 100e3,
    });
    assert_eq!(step(&mut c, at(0.1)).engine_w, P_E);
}

#[test]
fn thermostat_generator_extends_discharge_and_respects_charge_limit() {
    let mut c = ctl(thermostat());
    step(
        &mut c,
        Inputs {
            soc: 0.2,
            ..inp(0.0, 0.0)
        },
    );
    // Generator output adds to the motor's budget.
    let i = Inputs {
        soc: 0.5,
        max_discharge_w: 5e3,
        aux_w: 1e3,
        ..inp(20e3, 10.0)
    };
    let r = step(&mut c, i);
    let dc = 5e3 - 1e3 + ETA_G * 20e3;
    assert_relative_eq!(r.motor_w, dc * ETA_I * ETA_M, max_relative = REL);
    assert_eq!((r.engine_w, r.engine_on), (20e3, true));
    assert_relative_eq!(terminal(&c, &r, 1e3, true), 5e3, max_relative = REL);
    // Standing still with a charge limit: the engine is turned down.
    let i = Inputs {
        soc: 0.5,
        max_charge_w: 5e3,
        aux_w: 1e3,
        ..inp(0.0, 0.0)
    };
    let r = step(&mut c, i);
    assert_relative_eq!(r.engine_w, 6e3 / ETA_G, max_relative = REL);
    assert_relative_eq!(terminal(&c, &r, 1e3, true), -5e3, max_relative = REL);
    // Braking: regen first, the engine gets what is left of the charge limit (nothing).
    let i = Inputs {
        soc: 0.5,
        max_charge_w: 5e3,
        aux_w: 1e3,
        ..inp(-10e3, 10.0)
    };
    let r = step(&mut c, i);
    let shaft = 6e3 / ETA_I / ETA_R;
    assert_relative_eq!(r.motor_w, -shaft, max_relative = REL);
    assert_relative_eq!(r.brake_w, 10e3 - shaft / ETA_D, max_relative = REL);
    assert!(r.engine_on);
    assert!(r.engine_w.abs() < 1e-9);
    assert_relative_eq!(terminal(&c, &r, 1e3, true), -5e3, max_relative = 1e-12);
    // Mild braking: regen fits, the engine gets the remainder.
    let i = Inputs {
        soc: 0.5,
        max_charge_w: 5e3,
        aux_w: 1e3,
        ..inp(-2e3, 10.0)
    };
    let r = step(&mut c, i);
    assert_relative_eq!(r.motor_w, -2e3 * ETA_D, max_relative = REL);
    assert_eq!(r.brake_w, 0.0);
    let gen = 6e3 - 2e3 * ETA_D * ETA_R * ETA_I;
    assert_relative_eq!(r.engine_w, gen / ETA_G, max_relative = 1e-12);
}

#[test]
fn power_follower_follows_bus_with_soc_correction() {
    let c = ctl(follower());
    let d = 10e3;
    let s = d / ETA_D;
    let bus = s / ETA_M / ETA_I + 1e3;
    let at = |soc: f64, d: f64| Inputs {
        soc,
        aux_w: 1e3,
        ..inp(d, 10.0)
    };
    let r = c.split(&at(0.6, d));
    assert_relative_eq!(r.engine_w, bus / ETA_G, max_relative = REL);
    assert_relative_eq!(r.motor_w, s, max_relative = REL);
    assert_eq!((r.engine_on, r.mode), (true, Mode::Engine));
    // The bus is exactly balanced: the battery supplies nothing.
    assert!(terminal(&c, &r, 1e3, true).abs() < 1e-9);
    // Low SOC: more; high SOC: less, floored at min_power_w.
    let r = c.split(&at(0.5, d));
    assert_relative_eq!(r.engine_w, (bus + 1e4) / ETA_G, max_relative = REL);
    assert_eq!(c.split(&at(0.9, d)).engine_w, 5e3);
    // Capped at max_power_w.
    assert_eq!(c.split(&at(0.6, 45e3)).engine_w, 40e3);
    // Unknown SOC: no correction.
    let r = c.split(&at(f64::NAN, d));
    assert_relative_eq!(r.engine_w, bus / ETA_G, max_relative = REL);
    // Inhibited: the battery alone.
    let r = c.split(&Inputs {
        inhibit: true,
        ..at(0.6, d)
    });
    assert_eq!(
        (r.engine_on, r.engine_w, r.mode),
        (false, 0.0, Mode::Inhibited)
    );
    assert_relative_eq!(r.motor_w, s, max_relative = REL);
    // Braking: full regen, engine at its minimum; with a charge limit it is cut back.
    let r = c.split(&at(0.6, -5e3));
    assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
    assert_eq!(r.engine_w, 5e3);
    let r = c.split(&Inputs {
        max_charge_w: 4e3,
        ..at(0.6, -5e3)
    });
    let regen_dc = 5e3 * ETA_D * ETA_R * ETA_I;
    assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
    assert_relative_eq!(r.engine_w, (5e3 - regen_dc) / ETA_G, max_relative = 1e-12);
    assert_relative_eq!(terminal(&c, &r, 1e3, true), -4e3, max_relative = 1e-12);
}

#[test]
fn parallel_ev_engine_assist_and_limits() {
    let mut c = ctl(parallel());
    let at = |d: f64, t: f64| Inputs {
        soc: 0.5,
        time_s: t,
        ..inp(d, 10.0)
    };
    // Below the threshold: EV.
    let r = step(&mut c, at(10e3, 0.0));
    assert_eq!(
        (r.engine_on, r.engine_w, r.mode),
        (false, 0.0, Mode::Electric)
    );
    assert_relative_eq!(r.motor_w, 10e3 / ETA_D, max_relative = REL);
    // Above: the engine takes the demand.
    let r = step(&mut c, at(20e3, 100.0));
    assert_eq!((r.engine_on, r.mode, r.motor_w), (true, Mode::Engine, 0.0));
    assert_relative_eq!(r.engine_w, 20e3 / ETA_D, max_relative = REL);
    assert_eq!(r.wake_at_s, None);
    assert_eq!(r.state.engine_on_since_s, 100.0);
    // Beyond the engine maximum: motor assist.
    let r = step(&mut c, at(70e3, 101.0));
    assert_eq!(r.engine_w, P_E);
    assert_relative_eq!(r.motor_w, 70e3 / ETA_D - P_E, max_relative = REL);
    assert_relative_eq!(wheel(&r, false), 70e3, max_relative = REL);
    // Beyond both: the vehicle gets less.
    let r = step(&mut c, at(110e3, 102.0));
    assert_eq!((r.engine_w, r.motor_w), (P_E, P_M));
    assert_relative_eq!(
        r.shortfall_w,
        110e3 - (P_E + P_M) * ETA_D,
        max_relative = REL
    );
    assert_eq!(r.state.engine_on_since_s, 100.0);
    // Discharge limit binds the assist.
    let r = step(
        &mut c,
        Inputs {
            max_discharge_w: 3e3,
            aux_w: 1e3,
            ..at(70e3, 103.0)
        },
    );
    assert_eq!(r.engine_w, P_E);
    assert_relative_eq!(r.motor_w, 2e3 * ETA_I * ETA_M, max_relative = REL);
    assert_relative_eq!(terminal(&c, &r, 1e3, false), 3e3, max_relative = REL);
}

#[test]
fn parallel_min_on_time_min_power_and_charging_through_the_motor() {
    let mut c = ctl(parallel());
    let at = |d: f64, v: f64, t: f64| Inputs {
        soc: 0.5,
        time_s: t,
        ..inp(d, v)
    };
    assert!(step(&mut c, at(20e3, 10.0, 0.0)).engine_on);
    // Demand drops: held on for the minimum on-time at its minimum power, the excess
    // generating through the motor; a wake-up is due at the end of the on-time.
    let s = 5e3 / ETA_D;
    let r = step(&mut c, at(5e3, 10.0, 1.0));
    assert!(r.engine_on);
    assert_eq!(r.engine_w, 8e3);
    assert_relative_eq!(r.motor_w, s - 8e3, max_relative = REL);
    assert_relative_eq!(wheel(&r, false), 5e3, max_relative = REL);
    assert_eq!(r.wake_at_s, Some(5.0));
    // The charge limit restricts the surplus: the engine is turned down.
    let r = step(
        &mut c,
        Inputs {
            max_charge_w: 1e3,
            ..at(5e3, 10.0, 2.0)
        },
    );
    let gen = 1e3 / ETA_I / ETA_R;
    assert_relative_eq!(r.motor_w, -gen, max_relative = REL);
    assert_relative_eq!(r.engine_w, s + gen, max_relative = REL);
    assert_relative_eq!(terminal(&c, &r, 0.0, false), -1e3, max_relative = REL);
    // Below the regen speed the motor does not generate: the engine gives just the demand.
    let r = step(&mut c, at(5e3, 0.3, 3.0));
    assert_eq!(r.motor_w, 0.0);
    assert_relative_eq!(r.engine_w, s, max_relative = REL);
    // Braking while held: engine idles, motor regenerates.
    let r = step(&mut c, at(-5e3, 10.0, 4.0));
    assert!(r.engine_on);
    assert_eq!(r.engine_w, 0.0);
    assert_relative_eq!(r.motor_w, -5e3 * ETA_D, max_relative = REL);
    // On-time over: off.
    let r = step(&mut c, at(5e3, 10.0, 5.0));
    assert_eq!((r.engine_on, r.engine_w, r.wake_at_s), (false, 0.0, None));
    assert_relative_eq!(r.motor_w, s, max_relative = REL);
    // Inhibit drops the hold at once.
    step(&mut c, at(20e3, 10.0, 10.0));
    let r = step(
        &mut c,
        Inputs {
            inhibit: true,
            ..at(5e3, 10.0, 11.0)
        },
    );
    assert_eq!((r.engine_on, r.mode), (false, Mode::Inhibited));
    assert!(!step(&mut c, at(5e3, 10.0, 12.0)).engine_on);
    // Inhibited while the demand calls for the engine: the battery alone.
    let r = step(
        &mut c,
        Inputs {
            inhibit: true,
            ..at(20e3, 10.0, 13.0)
        },
    );
    assert_eq!((r.engine_on, r.mode), (false, Mode::Inhibited));
    assert_relative_eq!(r.motor_w, 20e3 / ETA_D, max_relative = REL);
}

#[test]
fn parallel_soc_hysteresis_forced_speed_and_ev_capacity() {
    let mut c = ctl(parallel());
    let at = |soc: f64, t: f64| Inputs {
        soc,
        time_s: t,
        ..inp(10e3, 10.0)
    };
    let s = 10e3 / ETA_D;
    assert!(!step(&mut c, at(0.45, 0.0)).engine_on);
    let r = step(&mut c, at(0.39, 10.0));
    assert_eq!((r.engine_on, r.mode), (true, Mode::Charging));
    assert_relative_eq!(r.engine_w, s + 5e3, max_relative = REL);
    assert_relative_eq!(r.motor_w, -5e3, max_relative = 1e-9);
    assert_relative_eq!(wheel(&r, false), 10e3, max_relative = REL);
    assert_eq!(step(&mut c, at(0.55, 20.0)).mode, Mode::Charging);
    let r = step(&mut c, at(0.6, 30.0));
    assert_eq!((r.engine_on, r.mode), (false, Mode::Electric));
    assert!(!step(&mut c, at(0.45, 40.0)).engine_on);
    // Forced on at high speed, even with a small demand (min power, excess charging).
    let r = step(
        &mut c,
        Inputs {
            speed_mps: 30.0,
            demand_w: 1e3,
            ..at(0.5, 50.0)
        },
    );
    assert!(r.engine_on);
    assert_eq!(r.engine_w, 8e3);
    // EV capacity exceeded (battery limit): engine on below the threshold.
    let mut c = ctl(parallel());
    let r = step(
        &mut c,
        Inputs {
            max_discharge_w: 5e3,
            aux_w: 1e3,
            ..at(0.5, 0.0)
        },
    );
    assert!(r.engine_on);
    assert_relative_eq!(r.engine_w, s, max_relative = REL);
    assert_eq!(r.motor_w, 0.0);
}

#[test]
fn params_serde_and_validation() {
    let p: ControllerParams = ron::from_str("(strategy: Bev)").unwrap();
    assert_eq!(p, ControllerParams::new(Strategy::Bev));
    let p: ControllerParams = ron::from_str(
        "(strategy: ParallelSplit(engine_on_power_w: 15000.0, soc_low: 0.4, soc_high: 0.6, \
         charge_power_w: 5000.0, engine_min_on_s: 5.0, engine_forced_on_speed_mps: Some(38.0)), \
         regen_min_speed_mps: 1.0)",
    )
    .unwrap();
    p.validate().unwrap();
    assert!(matches!(
        p.strategy,
        Strategy::ParallelSplit {
            engine_min_power_w,
            engine_min_on_s,
            ..
        } if engine_min_power_w == 0.0 && engine_min_on_s == 5.0
    ));
    let j: ControllerParams = serde_json::from_str(
        r#"{"strategy": {"PowerFollower": {"soc_target": 0.6, "gain_w_per_soc": 1e5,
            "min_power_w": 0, "max_power_w": 5e4}}}"#,
    )
    .unwrap();
    j.validate().unwrap();
    let back: ControllerParams = serde_json::from_str(&serde_json::to_string(&j).unwrap()).unwrap();
    assert_eq!(back, j);
    let j: ControllerParams = serde_json::from_str(r#"{"strategy": "Conventional"}"#).unwrap();
    assert_eq!(j.strategy, Strategy::Conventional);
    // Unknown fields, at the top and inside a variant.
    assert!(ron::from_str::<ControllerParams>("(strategy: Bev, regen: 1.0)").is_err());
    assert!(ron::from_str::<ControllerParams>(
        "(strategy: SeriesThermostat(soc_low: 0.3, soc_high: 0.8, engine_power_w: 1.0, x: 1))"
    )
    .is_err());
    let field = |s: Strategy| match ControllerParams::new(s).validate() {
        Err(e) => e.field(),
        Ok(()) => "ok",
    };
    assert_eq!(field(thermostat()), "ok");
    assert_eq!(field(follower()), "ok");
    assert_eq!(field(parallel()), "ok");
    assert_eq!(
        field(Strategy::SeriesThermostat {
            soc_low: 0.8,
            soc_high: 0.8,
            engine_power_w: 1.0
        }),
        "strategy.soc_high"
    );
    assert_eq!(
        field(Strategy::SeriesThermostat {
            soc_low: -0.1,
            soc_high: 0.8,
            engine_power_w: 1.0
        }),
        "strategy.soc_low"
    );
    assert_eq!(
        field(Strategy::PowerFollower {
            soc_target: 0.5,
            gain_w_per_soc: 1.0,
            min_power_w: 2.0,
            max_power_w: 1.0
        }),
        "strategy.max_power_w"
    );
    assert_eq!(
        field(Strategy::ParallelSplit {
            engine_on_power_w: 1.0,
            soc_low: 0.4,
            soc_high: 0.6,
            charge_power_w: f64::NAN,
            engine_min_power_w: 0.0,
            engine_min_on_s: 0.0,
            engine_forced_on_speed_mps: None,
        }),
        "strategy.charge_power_w"
    );
    let mut p = ControllerParams::new(Strategy::Bev);
    p.regen_min_speed_mps = -1.0;
    assert!(Controller::new(p).is_err());
    let mut c = Controller::new(ControllerParams::new(Strategy::Bev)).unwrap();
    let bad = ControllerContext {
        driveline_eff: 0.0,
        ..ControllerContext::default()
    };
    assert!(matches!(
        c.set_context(bad),
        Err(ControllerError::Invalid {
            field: "driveline_eff",
            ..
        })
    ));
    let bad = ControllerContext {
        inverter_eff: Some(1.2),
        ..ControllerContext::default()
    };
    assert!(c.set_context(bad).is_err());
}

mod invariants {
    use super::*;
    use crate::powertrain::controller::Strategy;
    use proptest::prelude::*;

    /// The strategy of case `k` (mod 9).
    fn strategy(k: u8) -> Strategy {
        match k % 9 {
            0 => Strategy::Bev,
            1 => Strategy::Conventional,
            2 => thermostat(),
            3 => follower(),
            4 => rgwdb::greedy(),
            5 => parallel(),
            6 => ecms::ecms(2.5),
            7 => ecms::adaptive(),
            _ => ecms::replay(),
        }
    }

    /// The controller of case `k` and whether the engine feeds the bus (series): cases 9..
    /// run without a generator, where the ECMS and replayed layouts are parallel.
    fn controller(k: u8) -> (Controller, bool) {
        let mut c = ecms::ctl_in(strategy(k), k < 9);
        let series = match c.params.strategy {
            Strategy::SeriesThermostat { .. } | Strategy::PowerFollower { .. } => true,
            Strategy::Ecms { .. } | Strategy::AdaptiveEcms { .. } | Strategy::Replay { .. } => {
                c.ctx.layout() == Layout::Series
            }
            _ => false,
        };
        if matches!(c.params.strategy, Strategy::Replay { .. }) {
            c.set_schedule(ecms::schedule());
        }
        (c, series)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn requests_respect_limits_and_balance_the_wheel(
            k in 0u8..18,
            d in -120e3f64..120e3,
            v in 0.0f64..40.0,
            soc in 0.0f64..1.0,
            max_dis in prop_oneof![Just(f64::INFINITY), 0.0f64..100e3],
            max_chg in prop_oneof![Just(f64::INFINITY), 0.0f64..100e3],
            aux in 0.0f64..3e3,
            inhibit in any::<bool>(),
            prev_on in any::<bool>(),
            prev_charging in any::<bool>(),
            since_frac in 0.0f64..1.0,
            t in prop_oneof![Just(10.0), 0.0f64..30.0],
            integral in -10.0f64..10.0,
        ) {
            let (mut c, series) = controller(k);
            let since = since_frac * t;
            c.state = ControlState { engine_on: prev_on, engine_on_since_s: since, charging: prev_charging,
                soc_error_integral_s: integral, soc_time_s: Some(since), ..ControlState::default() };
            let i = Inputs { demand_w: d, speed_mps: v, soc, max_discharge_w: max_dis,
                max_charge_w: max_chg, aux_w: aux, inhibit, time_s: t };
            let r = c.split(&i);
            let tol = 1e-9 * (1.0 + d.abs());
            for x in [r.motor_w, r.brake_w, r.engine_w, r.shortfall_w] {
                prop_assert!(x.is_finite());
            }
            prop_assert!(r.brake_w >= 0.0 && r.engine_w >= 0.0 && r.shortfall_w >= 0.0);
            prop_assert!(r.motor_w.abs() <= P_M && r.engine_w <= P_E);
            prop_assert!(r.engine_on || r.engine_w == 0.0);
            prop_assert!(!inhibit || !r.engine_on);
            // GreedyBuffers charges through the motor also at standstill (by design).
            if v <= 0.5 && !matches!(c.params.strategy, Strategy::GreedyBuffers { .. }) {
                prop_assert!(r.motor_w >= 0.0);
            }
            let w = wheel(&r, series);
            if d >= 0.0 {
                prop_assert_eq!(r.brake_w, 0.0);
                prop_assert!((w + r.shortfall_w - d).abs() <= tol, "{w} + {} vs {d}", r.shortfall_w);
            } else {
                prop_assert_eq!(r.shortfall_w, 0.0);
                prop_assert!((w - r.brake_w - d).abs() <= tol, "{w} - {} vs {d}", r.brake_w);
            }
            if !matches!(c.params.strategy, Strategy::Conventional) {
                let p_bat = terminal(&c, &r, aux, series);
                let tol_p = 1e-9 * (1.0 + p_bat.abs());
                if r.motor_w > 0.0 {
                    prop_assert!(p_bat <= max_dis + tol_p, "{p_bat} > {max_dis}");
                }
                if r.motor_w < 0.0 || (series && r.engine_w > 0.0) {
                    prop_assert!(p_bat >= -max_chg - tol_p, "{p_bat} < -{max_chg}");
                }
            }
        }
    }
}

// ---- the block in a simulation ------------------------------------------------------------

const IN: [&str; 7] = [
    "demand_w",
    "speed_mps",
    "soc",
    "max_discharge_w",
    "max_charge_w",
    "aux_w",
    "inhibit",
];
const OUT: [&str; 4] = ["motor_w", "brake_w", "engine_w", "engine_on"];

fn sim(s: Strategy) -> Simulation<Msg> {
    let mut top = Coupled::new("top");
    for p in IN {
        top.add_input(p);
    }
    for p in OUT {
        top.add_output(p);
    }
    top.add_atomic("ctl", ctl(s));
    for p in IN {
        top.connect(p, format!("ctl.{p}"));
    }
    for p in OUT {
        top.connect(format!("ctl.{p}"), p);
    }
    let mut sim = Simulation::new(top).unwrap();
    sim.record_outputs(true);
    sim
}

fn t(s: f64) -> Time {
    Time::from_secs(s).unwrap()
}

fn outputs(sim: &mut Simulation<Msg>) -> Vec<(f64, &'static str, Msg)> {
    sim.take_outputs()
        .into_iter()
        .map(|e| (e.time.as_secs(), OUT[e.port as usize], e.value))
        .collect()
}

fn val(x: f64) -> Msg {
    Msg::Value(x)
}

#[test]
fn block_emits_only_changed_outputs() {
    let mut s = sim(Strategy::Bev);
    s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
    s.inject_named(t(0.0), "demand_w", val(10e3)).unwrap();
    s.inject_named(t(1.0), "speed_mps", val(10.5)).unwrap();
    s.inject_named(t(2.0), "soc", val(0.5)).unwrap();
    s.inject_named(t(3.0), "demand_w", val(-5e3)).unwrap();
    s.inject_named(t(4.0), "max_charge_w", val(2e3)).unwrap();
    s.inject_named(t(5.0), "speed_mps", val(0.4)).unwrap();
    s.inject_named(t(6.0), "inhibit", Msg::Flag(true)).unwrap();
    s.inject_named(t(7.0), "demand_w", val(-5e3)).unwrap();
    s.run().unwrap();
    let shaft = 2e3 / ETA_I / ETA_R;
    let expect = [
        (0.0, "motor_w", 10e3 / ETA_D),
        (3.0, "motor_w", -5e3 * ETA_D),
        (4.0, "motor_w", -shaft),
        (4.0, "brake_w", 5e3 - shaft / ETA_D),
        (5.0, "motor_w", 0.0),
        (5.0, "brake_w", 5e3),
    ];
    let got = outputs(&mut s);
    assert_eq!(got.len(), expect.len(), "{got:?}");
    for ((tg, pg, mg), (te, pe, ve)) in got.iter().zip(expect) {
        assert_eq!((*tg, *pg), (te, pe));
        assert_relative_eq!(mg.value().unwrap(), ve, max_relative = REL);
    }
    let id = s.find_model("top.ctl").unwrap();
    let c = s.model::<Controller>(id).unwrap();
    assert_eq!(c.inputs().speed_mps, 0.4);
    assert!(c.inputs().inhibit);
    let (mut probe, mut q) = (Vec::new(), crate::powertrain::block::Quantities::default());
    c.probe(
        t(7.0),
        &mut crate::powertrain::block::Probe::new(&mut probe, &mut q),
    );
    assert_eq!(probe[0], ("mode", 0.0));
    assert_eq!(probe[2], ("brake_w", 5e3));
    let mut l = Ledger::default();
    c.ledger(t(7.0), &mut l);
    assert_eq!(l, Ledger::default());
    assert_eq!(s.stats().outputs, 6);
}

#[test]
fn block_wakes_at_the_end_of_the_min_on_time() {
    let mut s = sim(parallel());
    s.inject_named(t(0.0), "soc", val(0.5)).unwrap();
    s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
    s.inject_named(t(0.0), "demand_w", val(20e3)).unwrap();
    s.inject_named(t(1.0), "demand_w", val(5e3)).unwrap();
    s.inject_named(t(2.5), "speed_mps", val(11.0)).unwrap();
    s.run().unwrap();
    let got = outputs(&mut s);
    let sd = 5e3 / ETA_D;
    let expect: Vec<(f64, &str, Msg)> = vec![
        (0.0, "engine_w", val(20e3 / ETA_D)),
        (0.0, "engine_on", Msg::Flag(true)),
        (1.0, "motor_w", val(sd - 8e3)),
        (1.0, "engine_w", val(8e3)),
        (5.0, "motor_w", val(sd)),
        (5.0, "engine_w", val(0.0)),
        (5.0, "engine_on", Msg::Flag(false)),
    ];
    assert_eq!(got.len(), expect.len(), "{got:?}");
    for (g, e) in got.iter().zip(&expect) {
        assert_eq!((g.0, g.1), (e.0, e.1));
        match (&g.2, &e.2) {
            (Msg::Value(a), Msg::Value(b)) => assert_relative_eq!(*a, *b, max_relative = REL),
            (a, b) => assert_eq!(a, b),
        }
    }
    // Nothing more is scheduled.
    assert!(s.next_time().is_infinite());
}

#[test]
fn wake_time_survives_rounding() {
    // 0.1 + 0.7 = 0.7999999999999999 in f64; the wake-up must still turn the engine off.
    let mut s = sim(Strategy::ParallelSplit {
        engine_on_power_w: 15e3,
        soc_low: 0.4,
        soc_high: 0.6,
        charge_power_w: 5e3,
        engine_min_power_w: 0.0,
        engine_min_on_s: 0.7,
        engine_forced_on_speed_mps: None,
    });
    s.inject_named(t(0.0), "speed_mps", val(10.0)).unwrap();
    s.inject_named(t(0.1), "demand_w", val(20e3)).unwrap();
    s.inject_named(t(0.3), "demand_w", val(5e3)).unwrap();
    s.run().unwrap();
    let off: Vec<_> = outputs(&mut s)
        .into_iter()
        .filter(|e| e.1 == "engine_on")
        .collect();
    assert_eq!(off.len(), 2, "{off:?}");
    assert_eq!(off[1].2, Msg::Flag(false));
    assert!((off[1].0 - 0.8).abs() < 1e-9, "{off:?}");
    assert!(s.next_time().is_infinite());
}

#[test]
fn conventional_announces_the_running_engine_at_start() {
    let mut s = sim(Strategy::Conventional);
    s.run().unwrap();
    assert_eq!(outputs(&mut s), vec![(0.0, "engine_on", Msg::Flag(true))]);
    let mut s = sim(Strategy::Bev);
    s.run().unwrap();
    assert!(outputs(&mut s).is_empty());
    // Confluent: an input at the same instant as the initial emission.
    let mut s = sim(Strategy::Conventional);
    s.inject_named(t(0.0), "demand_w", val(9.8e3)).unwrap();
    s.run().unwrap();
    let got = outputs(&mut s);
    assert_eq!(got.len(), 2, "{got:?}");
    assert!(got.contains(&(0.0, "engine_on", Msg::Flag(true))));
    assert!(got.contains(&(0.0, "engine_w", val(9.8e3 / ETA_D))));
}

// ---- FASTSim's RGWDB (greedy) strategy ---------------------------------------------------

mod rgwdb;

// ---- equivalent consumption and replay ----------------------------------------------------

mod ecms;
