//! Unit tests of `integrator.rs`.
use super::*;
use approx::assert_abs_diff_eq;
use nalgebra::{Vector1, Vector2};
use std::f64::consts::PI;

/// Observed-order bounds from the brief.
const EULER_ORDER: (f64, f64) = (0.9, 1.1);
const RK4_ORDER: (f64, f64) = (3.8, 4.2);
/// Step sizes of the convergence study.
const STEPS: [f64; 5] = [0.2, 0.1, 0.05, 0.025, 0.0125];
/// Relative RK4 energy drift allowed per oscillator period at h = 0.01 (theory: ≈ 2πh⁵/72 ≈ 9e-12).
const RK4_ENERGY_DRIFT_PER_PERIOD: f64 = 1e-10;
/// Global error allowed for RK45 at rtol = 1e-10 on the oscillator over [0, 10].
const RK45_TIGHT_ERROR: f64 = 1e-8;
/// Error allowed for RK4 with h = 0.1 on the RC charging equation (τ = 10 s; theory ≈ 3e-9 C).
const RC_RK4_ERROR_C: f64 = 5e-9;
/// Relative error allowed for RK45 dense output inside one step of ẋ = −x.
const DENSE_OUTPUT_ERROR: f64 = 1e-6;

fn decay(_t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) {
    dx[0] = -x[0];
}

fn oscillator(_t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>) {
    dx[0] = x[1];
    dx[1] = -x[0];
}

/// Least-squares slope of log(err) against log(h).
fn observed_order(h: &[f64], err: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = h.iter().zip(err).map(|(h, e)| (h.ln(), e.ln())).collect();
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    sxy / sxx
}

/// Max |x(tᵢ) − e^(−tᵢ)| over the fixed-step grid on [0, 5].
fn decay_max_error(method: Method, h: f64) -> f64 {
    let mut integ = Integrator::new(method);
    let mut x = Vector1::new(1.0);
    let n = (5.0 / h).round() as usize;
    (0..n)
        .map(|i| {
            integ.step(&decay, i as f64 * h, &mut x, h);
            (x[0] - (-((i + 1) as f64 * h)).exp()).abs()
        })
        .fold(0.0, f64::max)
}

fn assert_order(method: Method, (lo, hi): (f64, f64)) {
    let errors: Vec<f64> = STEPS.iter().map(|&h| decay_max_error(method, h)).collect();
    let p = observed_order(&STEPS, &errors);
    assert!(
        (lo..=hi).contains(&p),
        "{method:?}: observed order {p} outside [{lo}, {hi}]"
    );
}

#[test]
fn euler_observed_order_is_one() {
    assert_order(Method::Euler, EULER_ORDER);
}

#[test]
fn rk4_observed_order_is_four() {
    assert_order(Method::Rk4, RK4_ORDER);
}

#[test]
fn errors_shrink_with_step_size() {
    for method in [Method::Euler, Method::Rk4] {
        let errors: Vec<f64> = STEPS.iter().map(|&h| decay_max_error(method, h)).collect();
        assert!(
            errors.windows(2).all(|w| w[1] < w[0]),
            "{method:?}: {errors:?}"
        );
    }
}

fn energy(x: &Vector2<f64>) -> f64 {
    0.5 * (x[0] * x[0] + x[1] * x[1])
}

#[test]
fn rk4_oscillator_energy_drift_per_period_is_bounded() {
    const PERIODS: f64 = 10.0;
    let mut integ = Integrator::new(Method::Rk4);
    let mut x = Vector2::new(1.0, 0.0);
    let e0 = energy(&x);
    integ
        .advance(&oscillator, 0.0, &mut x, PERIODS * 2.0 * PI, 0.01)
        .unwrap();
    let drift = ((energy(&x) - e0) / e0).abs() / PERIODS;
    assert!(
        drift < RK4_ENERGY_DRIFT_PER_PERIOD,
        "drift per period {drift:e}"
    );
}

fn rk45_oscillator_error(rtol: f64) -> (f64, StepStats) {
    let mut integ = Integrator::new(Method::Rk45 { rtol, atol: rtol });
    let mut x = Vector2::new(1.0, 0.0);
    let stats = integ
        .advance(&oscillator, 0.0, &mut x, 10.0, f64::INFINITY)
        .unwrap();
    let exact = Vector2::new(10f64.cos(), -(10f64.sin()));
    ((x - exact).amax(), stats)
}

#[test]
fn rk45_oscillator_meets_tight_tolerance() {
    let (err, stats) = rk45_oscillator_error(1e-10);
    assert!(err < RK45_TIGHT_ERROR, "error {err:e}");
    assert!(stats.accepted > 0);
}

#[test]
fn rk45_error_decreases_and_steps_grow_with_tighter_tolerance() {
    let runs: Vec<(f64, StepStats)> = [1e-4, 1e-6, 1e-8, 1e-10]
        .iter()
        .map(|&r| rk45_oscillator_error(r))
        .collect();
    for w in runs.windows(2) {
        assert!(w[1].0 < w[0].0, "errors {runs:?}");
        assert!(w[1].1.accepted > w[0].1.accepted, "steps {runs:?}");
    }
}

#[test]
fn rc_charging_matches_closed_form() {
    // dQ/dt = I/η − Q/(R·C) with constant current.
    const I: f64 = 10.0; // A
    const ETA: f64 = 0.95;
    const R: f64 = 2.0; // Ω
    const C: f64 = 5.0; // F
    const Q0: f64 = 3.0; // C
    const H: f64 = 0.1; // s
    let rc =
        move |_t: f64, q: &Vector1<f64>, dq: &mut Vector1<f64>| dq[0] = I / ETA - q[0] / (R * C);
    let exact =
        |t: f64| (I * R * C / ETA) * (1.0 - (-t / (R * C)).exp()) + Q0 * (-t / (R * C)).exp();
    let mut integ = Integrator::new(Method::Rk4);
    let mut q = Vector1::new(Q0);
    for i in 0..500 {
        integ.step(&rc, i as f64 * H, &mut q, H);
        assert_abs_diff_eq!(q[0], exact((i + 1) as f64 * H), epsilon = RC_RK4_ERROR_C);
    }
}

#[test]
fn advance_lands_exactly_on_end_time() {
    for method in [
        Method::Euler,
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-8,
            atol: 1e-8,
        },
    ] {
        let mut integ = Integrator::new(method);
        let mut x = Vector1::new(1.0);
        let stats = integ.advance(&decay, 0.0, &mut x, 1.05, 0.1).unwrap();
        assert_eq!(integ.last_step().1, 1.05, "{method:?}");
        assert!(integ.last_step().1 - integ.last_step().0 <= 0.1 * (1.0 + SNAP_FRACTION));
        if method != Method::Euler {
            assert_abs_diff_eq!(x[0], (-1.05f64).exp(), epsilon = 1e-6);
        }
        if matches!(method, Method::Euler | Method::Rk4) {
            assert_eq!(stats.accepted, 11);
        }
    }
}

#[test]
fn rk45_keeps_step_size_across_calls_and_respects_h_max() {
    let mut integ = Integrator::new(Method::Rk45 {
        rtol: 1e-6,
        atol: 1e-9,
    });
    let mut x = Vector2::new(1.0, 0.0);
    let first = integ.advance(&oscillator, 0.0, &mut x, 5.0, 0.05).unwrap();
    assert!(
        first.accepted >= 100,
        "h_max = 0.05 over 5 needs ≥ 100 steps"
    );
    let h = integ.suggested_step().unwrap();
    let second = integ
        .advance(&oscillator, 5.0, &mut x, 10.0, f64::INFINITY)
        .unwrap();
    assert!(
        h > 0.05 && second.accepted < first.accepted,
        "{first:?} {second:?}"
    );
}

#[test]
fn rk45_dense_output_inside_last_step() {
    let mut integ = Integrator::new(Method::Rk45 {
        rtol: 1e-8,
        atol: 1e-10,
    });
    let mut x = Vector1::new(1.0);
    let t1 = integ.attempt_step(&decay, 0.0, &mut x, 0.5, 10.0).unwrap();
    assert!(t1 > 0.0 && t1 <= 0.5);
    let mut xm = Vector1::zeros();
    for k in 1..10 {
        let t = t1 * k as f64 / 10.0;
        integ.state_at(&decay, t, &mut xm);
        assert_abs_diff_eq!(xm[0], (-t).exp(), epsilon = DENSE_OUTPUT_ERROR);
    }
    integ.state_at(&decay, t1, &mut xm);
    assert_eq!(xm, x, "end point is exact");
    integ.state_at(&decay, 0.0, &mut xm);
    assert_eq!(xm[0], 1.0, "start point is exact");
}

/// After several FSAL steps the lazily formed dense output of the last step (its first
/// stage kept aside by the FSAL swap) still interpolates the solution.
#[test]
fn rk45_dense_output_of_the_last_of_several_steps() {
    let mut integ = Integrator::new(Method::Rk45 {
        rtol: 1e-8,
        atol: 1e-10,
    });
    let mut x = Vector1::new(1.0);
    let stats = integ.advance(&decay, 0.0, &mut x, 3.0, 0.5).unwrap();
    assert!(stats.accepted >= 6, "{stats:?}");
    let (t0, t1) = integ.last_step();
    let mut xm = Vector1::zeros();
    for k in 1..10 {
        let t = t0 + (t1 - t0) * k as f64 / 10.0;
        integ.state_at(&decay, t, &mut xm);
        assert_abs_diff_eq!(xm[0], (-t).exp(), epsilon = DENSE_OUTPUT_ERROR);
    }
}

/// With `set_quadratures_from(1)`, `[v, q]` with `v' = −v`, `q' = v²` takes exactly the
/// steps, and reaches exactly the state, of the same system without quadratures (only the
/// unread stage values of `q` are skipped), and `q` is the integral `(1 − e^(−2t))/2`.
#[test]
fn quadratures_are_bit_identical_and_integrate_to_the_closed_form() {
    /// Error allowed on the quadrature at rtol = atol = 1e-8 over [0, 5].
    const QUADRATURE_ERROR: f64 = 1e-7;
    let method = Method::Rk45 {
        rtol: 1e-8,
        atol: 1e-8,
    };
    let with_q = |_t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>| {
        dx[0] = -x[0];
        dx[1] = x[0] * x[0];
    };
    let mut plain = Integrator::new(method);
    let mut y = Vector2::new(1.0, 0.0);
    let s1 = plain.advance(&with_q, 0.0, &mut y, 5.0, 1.0).unwrap();
    let mut integ = Integrator::new(method);
    integ.set_quadratures_from(1);
    assert_eq!(integ.quadratures_from(), 1);
    let mut x = Vector2::new(1.0, 0.0);
    let s2 = integ.advance(&with_q, 0.0, &mut x, 5.0, 1.0).unwrap();
    assert_eq!(s1, s2);
    assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
    let exact = 0.5 * (1.0 - (-10f64).exp());
    assert_abs_diff_eq!(x[1], exact, epsilon = QUADRATURE_ERROR);
    // Clamped to 1..=N.
    integ.set_quadratures_from(0);
    assert_eq!(integ.quadratures_from(), 1);
    integ.set_quadratures_from(7);
    assert_eq!(integ.quadratures_from(), 2);
}

#[test]
fn fixed_step_state_at_restarts_from_step_start() {
    for method in [Method::Euler, Method::Rk4] {
        let mut integ = Integrator::new(method);
        let mut x = Vector1::new(1.0);
        assert_eq!(
            integ.attempt_step(&decay, 1.0, &mut x, 0.2, 2.0).unwrap(),
            1.2
        );
        let mut inner = Vector1::zeros();
        integ.state_at(&decay, 1.05, &mut inner);
        let mut reference = Vector1::new(1.0);
        Integrator::new(method).step(&decay, 1.0, &mut reference, 1.05 - 1.0);
        assert_eq!(inner, reference, "{method:?}");
        integ.state_at(&decay, 1.2, &mut inner);
        assert_eq!(inner, x);
    }
}

#[test]
fn integration_is_bit_identical_when_repeated() {
    for method in [
        Method::Euler,
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-7,
            atol: 1e-9,
        },
    ] {
        let run = || {
            let mut integ = Integrator::new(method);
            let mut x = Vector2::new(1.0, 0.5);
            integ.advance(&oscillator, 0.0, &mut x, 3.0, 0.1).unwrap();
            integ.advance(&oscillator, 3.0, &mut x, 7.3, 0.1).unwrap();
            (x.map(f64::to_bits), integ.stats())
        };
        assert_eq!(run(), run(), "{method:?}");
    }
}

#[test]
fn non_finite_input_propagates_or_is_reported() {
    let mut x = Vector1::new(f64::NAN);
    Integrator::new(Method::Rk4)
        .advance(&decay, 0.0, &mut x, 1.0, 0.1)
        .unwrap();
    assert!(x[0].is_nan());
    let mut x = Vector1::new(f64::NAN);
    let err = Integrator::new(Method::Rk45 {
        rtol: 1e-6,
        atol: 1e-6,
    })
    .advance(&decay, 0.0, &mut x, 1.0, 0.1);
    assert_eq!(err, Err(OdeError::NonFinite { t: 0.0 }));
    // A derivative that overflows for any step ends in a reported underflow, not a hang.
    let blow_up =
        |_t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>| dx[0] = x[0] * 1e300 * 1e300 + 1.0;
    let mut x = Vector1::new(1e-300);
    let err = Integrator::new(Method::Rk45 {
        rtol: 1e-6,
        atol: 1e-6,
    })
    .advance(&blow_up, 0.0, &mut x, 1.0, 1.0);
    assert!(err.is_err());
}

#[test]
fn invalid_arguments_are_rejected() {
    let mut integ = Integrator::new(Method::Rk4);
    let mut x = Vector1::new(1.0);
    assert_eq!(
        integ.advance(&decay, 1.0, &mut x, 0.0, 0.1),
        Err(OdeError::InvalidInterval { t0: 1.0, t1: 0.0 })
    );
    assert!(matches!(
        integ.advance(&decay, f64::NAN, &mut x, 1.0, 0.1),
        Err(OdeError::InvalidInterval { .. })
    ));
    assert!(matches!(
        integ.advance(&decay, 0.0, &mut x, 1.0, 0.0),
        Err(OdeError::InvalidStepSize { .. })
    ));
    assert!(matches!(
        integ.advance(&decay, 0.0, &mut x, 1.0, f64::NAN),
        Err(OdeError::InvalidStepSize { .. })
    ));
    assert!(matches!(
        integ.advance(&decay, 1e6, &mut x, 2e6, 1e-12),
        Err(OdeError::StepSizeUnderflow { .. })
    ));
    let mut rk45 = Integrator::new(Method::Rk45 {
        rtol: 0.0,
        atol: 0.0,
    });
    assert!(matches!(
        rk45.advance(&decay, 0.0, &mut x, 1.0, 0.1),
        Err(OdeError::InvalidTolerance { .. })
    ));
    assert_eq!(
        integ.advance(&decay, 2.0, &mut x, 2.0, 0.1),
        Ok(StepStats::default())
    );
}

#[test]
fn method_default_and_serde_round_trip() {
    assert_eq!(Method::default(), Method::Rk4);
    for method in [
        Method::Euler,
        Method::Rk4,
        Method::Rk45 {
            rtol: 1e-6,
            atol: 1e-9,
        },
    ] {
        let json = serde_json::to_string(&method).unwrap();
        assert_eq!(serde_json::from_str::<Method>(&json).unwrap(), method);
    }
}
