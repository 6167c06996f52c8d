//! Tests of the equivalent-consumption strategies, the replayed schedule and their
//! parameters.

use super::*;
use std::io::Write;
use std::sync::Arc;

pub(super) fn ecms(equivalence: f64) -> Strategy {
    Strategy::Ecms {
        equivalence,
        candidates: 21,
    }
}

pub(super) fn adaptive() -> Strategy {
    Strategy::AdaptiveEcms {
        equivalence: 2.5,
        soc_target: 0.6,
        gain_p: 10.0,
        gain_i: 0.01,
        candidates: 21,
    }
}

pub(super) fn replay() -> Strategy {
    Strategy::Replay {
        file: "schedule.csv".into(),
    }
}

pub(super) fn schedule() -> Arc<EngineSchedule> {
    Arc::new(EngineSchedule::new(vec![0.0, 5.0, 20.0], vec![0.0, 20e3, 60e3]).unwrap())
}

/// [`ctl`] in the test context, with its generator (series) or without (parallel).
pub(super) fn ctl_in(s: Strategy, series: bool) -> Controller {
    let mut c = ctl(s);
    if !series {
        c.set_context(ControllerContext {
            generator_eff: None,
            ..ctx()
        })
        .unwrap();
    }
    c
}

/// Told battery limits and aux at `(d, v)`, SOC 0.6.
fn at(d: f64, v: f64, max_dis: f64, max_chg: f64) -> Inputs {
    Inputs {
        max_discharge_w: max_dis,
        max_charge_w: max_chg,
        aux_w: 500.0,
        ..inp(d, v)
    }
}

/// The wheel gets the traction demand (no shortfall).
fn meets(r: &Requests, d: f64, series: bool) {
    assert_eq!(r.shortfall_w, 0.0, "{r:?}");
    assert_relative_eq!(wheel(r, series), d, max_relative = 1e-9);
}

#[test]
fn free_battery_runs_the_engine_only_when_the_battery_cannot_serve() {
    for series in [false, true] {
        let c = ctl_in(ecms(0.0), series);
        // Within the motor and the battery: electric.
        let r = c.split(&at(10e3, 10.0, 1e6, 1e6));
        assert!(!r.engine_on && r.engine_w == 0.0, "series {series}: {r:?}");
        assert_eq!(r.mode, Mode::Electric);
        meets(&r, 10e3, series);
        // The battery cannot deliver the motor's DC power: the engine helps.
        let r = c.split(&at(10e3, 10.0, 3e3, 1e6));
        assert!(r.engine_on && r.engine_w > 0.0, "series {series}: {r:?}");
        meets(&r, 10e3, series);
        assert!(terminal(&c, &r, 500.0, series) <= 3e3 * (1.0 + 1e-12));
    }
    // Parallel, beyond the motor's maximum: the engine takes at least the rest.
    let c = ctl_in(ecms(0.0), false);
    let d = 70e3;
    let r = c.split(&at(d, 10.0, 1e6, 1e6));
    assert!(r.engine_on && r.engine_w >= d / ETA_D - P_M - 1e-9, "{r:?}");
    assert!(r.motor_w <= P_M);
    meets(&r, d, false);
    // Series, beyond the motor's maximum: nothing can meet it, the motor gives its all.
    let c = ctl_in(ecms(0.0), true);
    let r = c.split(&at(d, 10.0, 1e6, 1e6));
    assert_eq!(r.motor_w, P_M);
    assert_relative_eq!(wheel(&r, true) + r.shortfall_w, d, max_relative = 1e-12);
}

#[test]
fn dear_battery_charges_from_the_engine() {
    for series in [true, false] {
        let c = ctl_in(ecms(100.0), series);
        let r = c.split(&at(10e3, 10.0, 1e6, 20e3));
        assert!(r.engine_on, "series {series}: {r:?}");
        meets(&r, 10e3, series);
        let p_bat = terminal(&c, &r, 500.0, series);
        assert!((-20e3 * (1.0 + 1e-12)..0.0).contains(&p_bat), "{p_bat}");
    }
}

/// An engine whose efficiency peaks inside its range, for an interior optimum.
fn map_engine_ctl(s: Strategy, series: bool) -> Controller {
    let mut c = ctl_in(s, series);
    let mut cx = c.ctx.clone();
    cx.engine.as_mut().unwrap().efficiency =
        EfficiencyMap::map(vec![0.0, 0.4, 1.0], vec![0.2, 0.36, 0.3]).unwrap();
    c.set_context(cx).unwrap();
    c
}

#[test]
fn ecms_choice_is_the_least_equivalent_fuel_power() {
    let n = 21;
    let mut interior = 0;
    for series in [false, true] {
        for eq in [0.5, 2.5, 4.0] {
            let c = map_engine_ctl(
                Strategy::Ecms {
                    equivalence: eq,
                    candidates: n,
                },
                series,
            );
            let cx = &c.ctx;
            let e = cx.engine.as_ref().unwrap();
            // Largest fuel slope of the engine, for the fine-grid tolerance.
            let fine: Vec<f64> = (0..=2000).map(|j| P_E * j as f64 / 2000.0).collect();
            let fuel_slope = fine
                .windows(2)
                .map(|w| {
                    (e.fuel_power_for_shaft(w[1]) - e.fuel_power_for_shaft(w[0])).abs()
                        / (w[1] - w[0])
                })
                .fold(0.0, f64::max);
            let slope = fuel_slope + eq / (ETA_M * ETA_I);
            for d in [-20e3, -2e3, 0.0, 5e3, 20e3, 45e3, 70e3] {
                for v in [0.3, 10.0, 25.0] {
                    for (dis, chg) in [(1e6, 1e6), (10e3, 5e3)] {
                        let i = at(d, v, dis, chg);
                        let b = cx.budget(c.params.regen_min_speed_mps, v, dis, chg, 500.0);
                        let cost = |p: f64| {
                            let k = cx.candidate(d, p, &b)?;
                            Some(k.fuel_w + eq * cx.chemical_power_w(0.6, k.battery_w)?)
                        };
                        let (lo, hi) = cx.engine_range_w(d, &b);
                        let grid: Vec<f64> = std::iter::once(0.0)
                            .chain((0..n).map(|j| lo + (hi - lo) * j as f64 / (n - 1) as f64))
                            .collect();
                        let r = c.split(&i);
                        let case = format!("series {series} s {eq} d {d} v {v} lim {dis}");
                        let Some(best) = cost(r.engine_w) else {
                            // The fallback: no candidate at all was feasible.
                            assert!(grid.iter().all(|&p| cost(p).is_none()), "{case}");
                            continue;
                        };
                        let k = cx.candidate(d, r.engine_w, &b).unwrap();
                        assert_eq!((k.motor_w, k.brake_w), (r.motor_w, r.brake_w), "{case}");
                        for &p in &grid {
                            if let Some(x) = cost(p) {
                                assert!(best <= x + 1e-9 * x.abs(), "{case}: p {p}: {x} < {best}");
                            }
                        }
                        let step = (hi - lo) / (n - 1) as f64;
                        for &p in fine.iter().filter(|&&p| p >= lo && p <= hi) {
                            if let Some(x) = cost(p) {
                                assert!(best <= x + slope * step + 1e-6, "{case}: p {p}");
                            }
                        }
                        if r.engine_w > lo && r.engine_w < hi {
                            interior += 1;
                        }
                    }
                }
            }
        }
    }
    assert!(interior > 0, "no interior optimum exercised");
}

#[test]
fn adaptive_equivalence_rises_below_the_target() {
    let c = ctl(adaptive());
    let mut strict = false;
    for d in [0.0, 5e3, 20e3, 40e3] {
        let engine = |soc: f64| {
            c.split(&Inputs {
                soc,
                ..inp(d, 10.0)
            })
            .engine_w
        };
        for (low, high) in [(0.2, 0.4), (0.4, 0.6), (0.55, 0.65), (0.6, 0.9), (0.2, 0.9)] {
            assert!(engine(low) >= engine(high), "d {d}: soc {low} vs {high}");
            strict |= engine(low) > engine(high);
        }
    }
    assert!(strict, "the SOC never changed the decision");
    // Before any SOC: the plain ECMS at s0.
    let plain = ctl(Strategy::Ecms {
        equivalence: 2.5,
        candidates: 21,
    });
    let i = Inputs {
        soc: f64::NAN,
        ..inp(20e3, 10.0)
    };
    assert_eq!(c.split(&i).engine_w, plain.split(&i).engine_w);
}

#[test]
fn adaptive_integrates_the_soc_error_over_time() {
    let mut c = ctl(adaptive());
    let at = |soc: f64, t: f64| Inputs {
        soc,
        time_s: t,
        ..inp(5e3, 10.0)
    };
    // The first SOC starts the clock, nothing to integrate yet.
    let r = step(&mut c, at(0.5, 1.0));
    assert_eq!(
        (r.state.soc_error_integral_s, r.state.soc_time_s),
        (0.0, Some(1.0))
    );
    let r = step(&mut c, at(0.4, 4.0));
    let i1 = (0.6 - 0.4) * (4.0 - 1.0);
    assert_relative_eq!(r.state.soc_error_integral_s, i1, max_relative = REL);
    assert_eq!(r.state.soc_time_s, Some(4.0));
    let r = step(&mut c, at(0.7, 6.0));
    let i2 = i1 + (0.6 - 0.7) * (6.0 - 4.0);
    assert_relative_eq!(r.state.soc_error_integral_s, i2, max_relative = REL);
    // Unknown SOC: the integral and its clock hold.
    let r = step(&mut c, at(f64::NAN, 9.0));
    assert_relative_eq!(r.state.soc_error_integral_s, i2, max_relative = REL);
    assert_eq!(r.state.soc_time_s, Some(6.0));
}

/// Regression (review of issue 14): the A-ECMS integral wound up while the SOC sat at a
/// window edge with the equivalence clamped at 0, then drained the battery for minutes.
#[test]
fn adaptive_integral_does_not_wind_up() {
    let mut c = ctl(adaptive());
    let at = |soc: f64, t: f64| Inputs {
        soc,
        time_s: t,
        ..inp(5e3, 10.0)
    };
    step(&mut c, at(0.6, 0.0));
    // SOC far above the target: 2.5 + 10·(−0.35) < 0, clamped; the integral is frozen.
    let mut r = step(&mut c, at(0.95, 100.0));
    for k in 2..50 {
        r = step(&mut c, at(0.95, 100.0 * k as f64));
    }
    assert_eq!(r.state.soc_error_integral_s, 0.0, "frozen while clamped");
    // Slightly above the target (not clamped): it integrates, but |gain_i·∫| ≤ s0.
    for k in 50..5000 {
        r = step(&mut c, at(0.65, 100.0 * k as f64));
    }
    let term = 0.01 * r.state.soc_error_integral_s;
    assert!(
        (-2.5 - 1e-12..0.0).contains(&term),
        "bounded integral term {term}"
    );
}

#[test]
fn schedule_holds_each_power_until_the_next_time() {
    let s = EngineSchedule::new(vec![1.0, 5.0, 20.0], vec![10.0, 20e3, 60e3]).unwrap();
    assert_eq!(s.len(), 3);
    assert_eq!(s.at(0.0), (0.0, Some(1.0)));
    assert_eq!(s.at(1.0), (10.0, Some(5.0)));
    assert_eq!(s.at(4.9), (10.0, Some(5.0)));
    assert_eq!(s.at(5.0), (20e3, Some(20.0)));
    assert_eq!(s.at(19.0), (20e3, Some(20.0)));
    assert_eq!(s.at(20.0), (60e3, None));
    assert_eq!(s.at(1e6), (60e3, None));
    let new = |t: Vec<f64>, p: Vec<f64>| EngineSchedule::new(t, p).is_some();
    assert!(new(vec![0.0], vec![0.0]));
    assert!(!new(vec![0.0, 0.0], vec![1.0, 2.0]), "equal times");
    assert!(!new(vec![1.0, 0.5], vec![1.0, 2.0]), "decreasing times");
    assert!(!new(vec![0.0, f64::NAN], vec![1.0, 2.0]), "NaN time");
    assert!(!new(vec![0.0, 1.0], vec![1.0, -2.0]), "negative power");
    assert!(!new(vec![0.0, 1.0], vec![f64::NAN, 2.0]), "NaN power");
    assert!(
        !new(vec![0.0, 1.0], vec![1.0, f64::INFINITY]),
        "infinite power"
    );
    assert!(!new(vec![0.0, 1.0], vec![1.0]), "lengths");
    assert!(!new(vec![], vec![]), "empty");
}

fn csv_file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".csv").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

/// The load error's message, checked to start with `path:line:`.
fn load_error(text: &str, line: u64) -> String {
    let f = csv_file(text);
    let e = EngineSchedule::load(f.path()).unwrap_err();
    assert!(
        matches!(e, ScheduleError::Invalid { line: l, .. } if l == line),
        "{e:?}"
    );
    let msg = e.to_string();
    let head = format!("{}:{line}:", f.path().display());
    assert!(msg.starts_with(&head), "{msg} (want {head})");
    msg
}

#[test]
fn schedule_files_load_or_name_the_faulty_line() {
    let f = csv_file("speed,time_s,x,engine_w\n3,0,a,0\n4,5,b,20000\n5,20,c,6e4\n");
    let s = EngineSchedule::load(f.path()).unwrap();
    assert_eq!(*schedule(), s);
    let m = load_error("time_s,power\n0,1\n", 1);
    assert!(m.contains("engine_w"), "{m}");
    let m = load_error("time_s,engine_w\n0,0\n5,abc\n", 3);
    assert!(m.contains("abc"), "{m}");
    load_error("time_s,engine_w\n0,0\n5,1\n4,2\n", 4);
    load_error("time_s,engine_w\n0,0\n5,-1\n", 3);
    load_error("time_s,engine_w\n", 1);
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("none.csv");
    let e = EngineSchedule::load(&missing).unwrap_err();
    assert!(matches!(e, ScheduleError::Io { .. }), "{e:?}");
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "{e}"
    );
}

#[test]
fn replay_requests_the_scheduled_power_and_wakes_at_its_changes() {
    let sch = schedule();
    for series in [true, false] {
        let mut c = ctl_in(replay(), series);
        // Without a schedule the engine stays off.
        assert!(!c.split(&inp(30e3, 10.0)).engine_on);
        c.set_schedule(sch.clone());
        for t in [0.0, 2.0, 5.0, 10.0, 20.0, 25.0] {
            let i = Inputs {
                time_s: t,
                ..inp(30e3, 10.0)
            };
            let r = c.split(&i);
            let (p, next) = sch.at(t);
            assert_eq!(
                (r.engine_w, r.wake_at_s),
                (p, next),
                "series {series} t {t}"
            );
            assert_eq!(r.engine_on, p > 0.0);
            meets(&r, 30e3, series);
            // Inhibited: off, whatever the schedule says.
            let r = c.split(&Inputs { inhibit: true, ..i });
            assert!(!r.engine_on && r.engine_w == 0.0);
        }
        // A charge limit turns the engine down (it would charge at 60 kW).
        let i = Inputs {
            time_s: 25.0,
            max_charge_w: 5e3,
            ..inp(5e3, 10.0)
        };
        let r = c.split(&i);
        assert!(r.engine_on && r.engine_w < 60e3, "series {series}: {r:?}");
        assert!(terminal(&c, &r, 0.0, series) >= -5e3 * (1.0 + 1e-12));
        meets(&r, 5e3, series);
    }
    assert_eq!(sch.at(5.0), (20e3, Some(20.0)));
}

#[test]
fn ecms_params_validation_and_defaults() {
    let field = |s: Strategy| match ControllerParams::new(s).validate() {
        Err(e) => e.field(),
        Ok(()) => "ok",
    };
    let e = |equivalence: f64, candidates: usize| Strategy::Ecms {
        equivalence,
        candidates,
    };
    let a = |soc_target: f64, gain_p: f64, gain_i: f64| Strategy::AdaptiveEcms {
        equivalence: 2.5,
        soc_target,
        gain_p,
        gain_i,
        candidates: 41,
    };
    assert_eq!(field(e(2.5, MIN_CANDIDATES)), "ok");
    assert_eq!(field(e(0.0, MAX_CANDIDATES)), "ok");
    assert_eq!(field(e(2.5, 1)), "strategy.candidates");
    assert_eq!(field(e(2.5, 20_000)), "strategy.candidates");
    assert_eq!(field(e(-1.0, 41)), "strategy.equivalence");
    assert_eq!(field(e(f64::NAN, 41)), "strategy.equivalence");
    assert_eq!(field(a(0.6, 10.0, 0.0)), "ok");
    assert_eq!(field(a(1.5, 10.0, 0.0)), "strategy.soc_target");
    assert_eq!(field(a(0.6, -1.0, 0.0)), "strategy.gain_p");
    assert_eq!(field(a(0.6, 10.0, -1.0)), "strategy.gain_i");
    assert!(Controller::new(ControllerParams::new(e(2.5, 1))).is_err());
    let p: ControllerParams = ron::from_str("(strategy: Ecms(equivalence: 2.5))").unwrap();
    assert_eq!(p.strategy, e(2.5, 41));
    let p: ControllerParams =
        ron::from_str("(strategy: AdaptiveEcms(equivalence: 2.5, soc_target: 0.6, gain_p: 10))")
            .unwrap();
    assert_eq!(p.strategy, a(0.6, 10.0, 0.0));
    let p: ControllerParams = ron::from_str("(strategy: Replay(file: \"s.csv\"))").unwrap();
    assert_eq!(
        p.strategy,
        Strategy::Replay {
            file: "s.csv".into()
        }
    );
    assert!(ron::from_str::<ControllerParams>("(strategy: Ecms(equivalence: 1, x: 2))").is_err());
}
