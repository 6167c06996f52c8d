//! Engine block tests.

use super::super::rig::{on, rel, t, Rig, LEDGER_TOL};
use super::*;

fn params() -> EngineParams {
    ron::from_str(
        "(max_power_w: 50000.0, efficiency: Map(x: [0.0, 0.2, 1.0], eff: [0.1, 0.35, 0.3]),
          idle_fuel_w: 3000.0)",
    )
    .unwrap()
}

#[test]
fn on_off_request_clamp_idle_and_ledger() {
    let e = Engine::new(params()).unwrap();
    let m = params().machine();
    let mut r = Rig::new(e);
    r.value(0.0, "request_w", 10_000.0) // off: nothing
        .inject(1.0, "on", Msg::Flag(true)) // 10 kW at η(0.2) = 0.35
        .value(3.0, "request_w", 80_000.0) // clamped to 50 kW
        .value(4.0, "request_w", 0.0) // idle fuel
        .value(6.0, "request_w", -5.0) // still idle: unchanged, no output
        .inject(7.0, "on", Msg::Flag(false))
        .run_until(10.0);
    let outs = r.outputs();
    assert_eq!(
        on(&outs, "shaft_w"),
        vec![(1.0, 10e3), (3.0, 50e3), (4.0, 0.0)]
    );
    let fuel = on(&outs, "fuel_w");
    assert_eq!(fuel.len(), 4, "{fuel:?}");
    assert!(rel(fuel[0].1, 10e3 / 0.35) < 1e-12);
    assert!(rel(fuel[1].1, 50e3 / 0.3) < 1e-12);
    assert_eq!(fuel[2], (4.0, 3000.0));
    assert_eq!(fuel[3], (7.0, 0.0));
    let l = r.ledger::<Engine>(10.0);
    let [s, f, a] = r.block::<Engine>().energies_j(t(10.0));
    assert_eq!(a, 0.0);
    assert!(rel(f - s - a, l.engine_loss) < LEDGER_TOL);
    let fuel_j = 2.0 * m.fuel_power_for_shaft(10e3) + 50e3 / 0.3 + 3.0 * 3000.0;
    assert!(rel(f, fuel_j) < LEDGER_TOL);
    assert!(rel(s, 2.0 * 10e3 + 50e3) < LEDGER_TOL);
}

#[test]
fn conventional_engine_serves_aux_from_the_start() {
    let mut p = params();
    p.aux_w = 1000.0;
    p.on_at_start = true;
    let m = p.machine();
    let mut r = Rig::new(Engine::new(p).unwrap());
    r.value(2.0, "request_w", 9_000.0)
        .value(4.0, "aux_w", 2000.0)
        .value(5.0, "request_w", 60_000.0) // 48 kW left after the aux
        .run_until(6.0);
    let outs = r.outputs();
    // At t = 0 the engine idles with 1 kW of aux: fuel at 2 % load, above idle.
    let fuel = on(&outs, "fuel_w");
    assert_eq!(fuel[0].0, 0.0);
    assert!(rel(fuel[0].1, m.fuel_power_for_shaft(1000.0)) < 1e-12);
    assert!(on(&outs, "shaft_w").contains(&(5.0, 48e3)));
    // Load fraction (shaft + aux)/P_max = 0.2 at t = 2.
    assert!(rel(fuel[1].1, 10e3 / 0.35) < 1e-12);
    let l = r.ledger::<Engine>(6.0);
    assert!(rel(l.aux, 1000.0 * 4.0 + 2000.0 * 2.0) < LEDGER_TOL);
    let [s, f, a] = r.block::<Engine>().energies_j(t(6.0));
    assert!(rel(f - s - a, l.engine_loss) < LEDGER_TOL);
    assert!(rel(f, l.engine_loss + s + l.aux) < LEDGER_TOL);
    assert!(l.engine_loss > 0.0);
}

#[test]
fn bad_params_name_the_field() {
    let bad = |f: fn(&mut EngineParams)| {
        let mut p = params();
        f(&mut p);
        Engine::new(p).unwrap_err().field()
    };
    assert_eq!(bad(|p| p.max_power_w = -1.0), "max_power_w");
    assert_eq!(bad(|p| p.idle_fuel_w = f64::NAN), "idle_fuel_w");
    assert_eq!(bad(|p| p.aux_w = -1.0), "aux_w");
    assert!(ron::from_str::<EngineParams>(
        "(max_power_w: 1.0, efficiency: Constant(0.3), ramp: 2.0)"
    )
    .is_err());
}

// ---------------------------------------------------------------------------------------------
// The transient power ramp.

/// Rated power of the ramp tests \[W\].
const P_MAX: f64 = 50_000.0;
/// Their time to peak \[s\]: a rate of 10 kW/s.
const TIME_TO_PEAK_S: f64 = 5.0;
/// Their staircase period \[s\].
const STEP_S: f64 = 0.5;
/// Relative tolerance of a held staircase value against its closed form: rounding only.
const VALUE_TOL: f64 = 1e-12;

fn rate() -> f64 {
    P_MAX / TIME_TO_PEAK_S
}
/// FASTSim's default initial power, `P_max/10` \[W\].
fn p_init() -> f64 {
    P_MAX / 10.0
}

fn ramped(aux_w: f64) -> EngineParams {
    let mut p = params();
    p.max_power_w = P_MAX;
    p.aux_w = aux_w;
    p.on_at_start = true;
    p.power_ramp = Some(
        ron::from_str(&format!(
            "(time_to_peak_s: {TIME_TO_PEAK_S:?}, step_s: {STEP_S:?})"
        ))
        .unwrap(),
    );
    p
}

/// `∫ min(level + rate·(τ − t0), cap) dτ` over `[t0, t1]` \[J\]: the linear ramp clipped at the
/// request, computed by its own formula (the crossing time), not the block's.
fn clipped_ramp_energy(level: f64, cap: f64, t0: f64, t1: f64) -> f64 {
    let t_cross = (t0 + (cap - level) / rate()).min(t1);
    let ramp = (t_cross - t0) * (level + 0.5 * rate() * (t_cross - t0));
    ramp + cap * (t1 - t_cross)
}

/// The staircase a ramp from `level` at `t0` towards `cap` holds: `(t, value)` at each step
/// start, the mean of the clipped ramp over the step, then `cap` at the first boundary where
/// the ramp is at or above it.
fn staircase(level: f64, cap: f64, t0: f64) -> Vec<(f64, f64)> {
    let mut steps = Vec::new();
    for k in 0.. {
        let t = t0 + k as f64 * STEP_S;
        let a = level + rate() * (t - t0);
        if a >= cap {
            steps.push((t, cap));
            break;
        }
        let mean = clipped_ramp_energy(level, cap, t0, t + STEP_S)
            - clipped_ramp_energy(level, cap, t0, t);
        steps.push((t, mean / STEP_S));
    }
    steps
}

fn assert_series(got: &[(f64, f64)], want: &[(f64, f64)]) {
    assert_eq!(got.len(), want.len(), "{got:?}\n{want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g.0 - w.0).abs() < 1e-9, "time {g:?} vs {w:?}");
        assert!(rel(g.1, w.1) < VALUE_TOL, "value {g:?} vs {w:?}");
    }
}

#[test]
fn ramp_staircase_holds_the_mean_of_the_clipped_ramp_and_books_its_energy() {
    let m = ramped(0.0).machine();
    let mut r = Rig::new(Engine::new(ramped(0.0)).unwrap());
    // 28 kW is not on a step boundary: the last ramp step is clipped at the request.
    let cap = 28_000.0;
    r.value(1.0, "request_w", cap).run_until(6.0);
    let shaft = on(&r.outputs(), "shaft_w");
    let want = staircase(p_init(), cap, 1.0);
    assert!(want.len() >= 5, "the ramp takes several steps: {want:?}");
    assert_series(&shaft, &want);
    // The held values rise, stay below the request and above the ramp's start value.
    assert!(shaft.windows(2).all(|w| w[0].1 < w[1].1));
    assert!(shaft.iter().all(|s| s.1 <= cap && s.1 > p_init()));
    // Energy: the linear ramp's, clipped at the request.
    let [s, f, a] = r.block::<Engine>().energies_j(t(6.0));
    let e = clipped_ramp_energy(p_init(), cap, 1.0, 6.0);
    assert!(rel(s, e) < LEDGER_TOL, "{s} J vs {e} J");
    assert_eq!(a, 0.0);
    // Fuel at each held value, plus idle fuel before the request.
    let mut fuel = 1.0 * m.fuel_power_for_shaft(0.0);
    for (i, &(t0, p)) in want.iter().enumerate() {
        let t1 = want.get(i + 1).map_or(6.0, |n| n.0);
        fuel += (t1 - t0) * m.fuel_power_for_shaft(p);
    }
    assert!(rel(f, fuel) < LEDGER_TOL, "{f} J vs {fuel} J");
    let l = r.ledger::<Engine>(6.0);
    assert!(rel(l.engine_loss, f - s - a) < LEDGER_TOL);
    assert!(!r.block::<Engine>().ramp_limiting());
}

#[test]
fn ramp_drops_at_once_and_restarts_from_the_current_output() {
    let mut r = Rig::new(Engine::new(ramped(0.0)).unwrap());
    r.value(1.0, "request_w", 40_000.0)
        .value(2.2, "request_w", 10_000.0) // below the ramp (17 kW at 2.2 s): at once
        .value(3.0, "request_w", 30_000.0) // ramps again from 10 kW, not from P_init
        .run_until(8.0);
    let shaft = on(&r.outputs(), "shaft_w");
    let mut want: Vec<_> = staircase(p_init(), 40_000.0, 1.0)
        .into_iter()
        .filter(|s| s.0 < 2.2)
        .collect();
    want.push((2.2, 10_000.0));
    want.extend(staircase(10_000.0, 30_000.0, 3.0));
    assert_series(&shaft, &want);
    let [s, _, _] = r.block::<Engine>().energies_j(t(8.0));
    let e = clipped_ramp_energy(p_init(), 40_000.0, 1.0, 2.2)
        + 10_000.0 * 0.8
        + clipped_ramp_energy(10_000.0, 30_000.0, 3.0, 8.0);
    // The step cut short at 2.2 s held its full-step mean for 0.2 s of it.
    let excess = interrupted_step_excess(2.2 - 2.0);
    assert!(
        rel(s, e + excess) < LEDGER_TOL,
        "{s} J vs {e} J + {excess} J"
    );
}

/// Energy \[J\] a step interrupted `e` \[s\] after it began delivered beyond the linear ramp
/// (unclipped): it held the step's mean, `rate·STEP_S/2` above the start, where the ramp
/// averaged `rate·e/2`: `rate·e·(STEP_S − e)/2`, at most `rate·STEP_S²/8`.
fn interrupted_step_excess(e: f64) -> f64 {
    0.5 * rate() * e * (STEP_S - e)
}

#[test]
fn ramp_replans_the_rest_of_a_step_on_the_same_grid() {
    let mut r = Rig::new(Engine::new(ramped(0.0)).unwrap());
    r.value(1.0, "request_w", 20_000.0)
        .value(2.2, "request_w", 45_000.0) // mid-step, above the ramp: the grid is kept
        .run_until(8.0);
    let shaft = on(&r.outputs(), "shaft_w");
    let full = staircase(p_init(), 45_000.0, 1.0);
    let mut want: Vec<_> = full.iter().copied().filter(|s| s.0 < 2.2).collect();
    // Over 2.2–2.5 s: the mean of the ramp over the rest of the step.
    let a = p_init() + rate() * 1.2;
    want.push((2.2, a + 0.5 * rate() * 0.3));
    want.extend(full.iter().copied().filter(|s| s.0 > 2.2));
    assert_series(&shaft, &want);
    let [s, _, _] = r.block::<Engine>().energies_j(t(8.0));
    let e = clipped_ramp_energy(p_init(), 45_000.0, 1.0, 8.0);
    let excess = interrupted_step_excess(2.2 - 2.0);
    assert!(excess <= rate() * STEP_S * STEP_S / 8.0);
    assert!(
        rel(s, e + excess) < LEDGER_TOL,
        "{s} J vs {e} J + {excess} J"
    );
}

#[test]
fn turning_off_resets_the_ramp() {
    let mut r = Rig::new(Engine::new(ramped(0.0)).unwrap());
    r.value(0.0, "request_w", 30_000.0)
        .inject(2.2, "on", Msg::Flag(false)) // mid-ramp
        .inject(4.0, "on", Msg::Flag(true))
        .run_until(10.0);
    let shaft = on(&r.outputs(), "shaft_w");
    let mut want: Vec<_> = staircase(p_init(), 30_000.0, 0.0)
        .into_iter()
        .filter(|s| s.0 < 2.2)
        .collect();
    want.push((2.2, 0.0)); // no step events while off
    want.extend(staircase(p_init(), 30_000.0, 4.0));
    assert_series(&shaft, &want);
    // Off after the ramp has finished: the next start still ramps from P_init.
    r.inject(11.0, "on", Msg::Flag(false))
        .inject(12.0, "on", Msg::Flag(true))
        .run_until(20.0);
    let mut again = vec![(11.0, 0.0)];
    again.extend(staircase(p_init(), 30_000.0, 12.0));
    assert_series(&on(&r.outputs(), "shaft_w"), &again);
}

#[test]
fn ramp_limits_shaft_plus_aux_and_serves_the_aux_first() {
    let aux = 8_000.0; // above the first step's 7.5 kW
    let mut r = Rig::new(Engine::new(ramped(aux)).unwrap());
    r.inject(0.0, "on", Msg::Flag(false))
        .value(0.0, "request_w", 20_000.0)
        .inject(1.0, "on", Msg::Flag(true))
        .run_until(6.0);
    let steps = staircase(p_init(), 20_000.0 + aux, 1.0);
    let want: Vec<_> = steps
        .iter()
        .map(|&(t, p)| (t, (p - aux).max(0.0)))
        .collect();
    // The first step's 0 W is not emitted (receivers hold 0 already).
    assert_eq!(want[0].1, 0.0);
    assert_series(&on(&r.outputs(), "shaft_w"), &want[1..]);
    let l = r.ledger::<Engine>(6.0);
    let first = steps[0].1;
    assert!(first < aux);
    let aux_j = first * STEP_S + aux * (5.0 - STEP_S);
    assert!(rel(l.aux, aux_j) < LEDGER_TOL, "{} J vs {aux_j} J", l.aux);
    let [s, f, a] = r.block::<Engine>().energies_j(t(6.0));
    let total = clipped_ramp_energy(p_init(), 20_000.0 + aux, 1.0, 6.0);
    assert!(rel(s + a, total) < LEDGER_TOL, "{} J vs {total} J", s + a);
    assert!(rel(l.engine_loss, f - s - a) < LEDGER_TOL);
}

#[test]
fn a_ramp_that_never_limits_changes_nothing() {
    let run = |p: EngineParams| {
        let mut r = Rig::new(Engine::new(p).unwrap());
        r.value(1.0, "request_w", 0.8 * p_init())
            .value(2.0, "request_w", 0.2 * p_init())
            .value(3.0, "aux_w", 0.5 * p_init())
            .inject(4.0, "on", Msg::Flag(false))
            .run_until(5.0);
        let e = r.block::<Engine>().energies_j(t(5.0));
        (r.outputs(), e)
    };
    let mut plain = ramped(0.0);
    plain.power_ramp = None;
    assert_eq!(run(ramped(0.0)), run(plain));
}

#[test]
fn available_power_is_probed_with_a_ramp_only() {
    let mut r = Rig::new(Engine::new(ramped(1_000.0)).unwrap());
    assert_eq!(r.probe::<Engine>(0.0, "available_w"), p_init());
    r.value(1.0, "request_w", 40_000.0).run_until(1.2);
    let e = r.block::<Engine>();
    assert!(e.ramp_limiting());
    let total = e.shaft_w() + e.aux_served_w();
    assert_eq!(r.probe::<Engine>(1.2, "available_w"), total);
    r.run_until(10.0);
    assert!(!r.block::<Engine>().ramp_limiting());
    assert_eq!(r.probe::<Engine>(10.0, "available_w"), 41_000.0);
    r.inject(11.0, "on", Msg::Flag(false)).run_until(11.0);
    assert_eq!(r.probe::<Engine>(11.0, "available_w"), 0.0);
    let mut plain = ramped(0.0);
    plain.power_ramp = None;
    let (mut v, mut q) = (Vec::new(), crate::powertrain::block::Quantities::default());
    Engine::new(plain)
        .unwrap()
        .probe(t(0.0), &mut Probe::new(&mut v, &mut q));
    assert!(v.iter().all(|(n, _)| *n != "available_w"), "{v:?}");
}

#[test]
fn bad_ramp_params_name_the_field() {
    let mut p = ramped(0.0);
    p.power_ramp.as_mut().unwrap().initial_power_w = Some(2.0 * P_MAX);
    assert_eq!(
        Engine::new(p).unwrap_err().field(),
        "power_ramp.initial_power_w"
    );
    let mut p = ramped(0.0);
    p.power_ramp.as_mut().unwrap().time_to_peak_s = -6.0;
    let e = <Engine as BlockType>::validate(&p).unwrap_err().to_string();
    assert!(e.contains("power_ramp.time_to_peak_s"), "{e}");
    assert_eq!(
        <Engine as BlockType>::time_steps(&ramped(0.0)),
        vec![("power_ramp.step_s", STEP_S)]
    );
    assert!(ron::from_str::<EngineParams>(
        "(max_power_w: 1.0, efficiency: Constant(0.3), power_ramp: Some((time_to_peak_s: 1.0, lag: 2.0)))"
    )
    .is_err());
}
