//! This example demonstrates the convergence orders of the `evdevs::ode` integrators.
//!
//! It integrates ẋ = −x (exact solution e^(−t)) and the harmonic oscillator ẍ = −x
//! (exact solution cos t) over [0, 5] with fixed step sizes h = 0.2 … 0.0125, and prints the
//! observed order of Euler and RK4: the least-squares slope of log(max error) against log(h).
//! It then runs adaptive RK45 on ẋ = −x at several tolerances and prints the maximum error and
//! the number of accepted steps. The process exits with status 1 if the observed orders on
//! ẋ = −x fall outside Euler ∈ [0.9, 1.1] or RK4 ∈ [3.8, 4.2].
//!
//! Run with `cargo run --release --example convergence`.

use evdevs::ode::{Integrator, Method, OdeSystem};
use nalgebra::{SVector, Vector1, Vector2};
use std::process::ExitCode;

/// Fixed step sizes of the study.
const STEPS: [f64; 5] = [0.2, 0.1, 0.05, 0.025, 0.0125];
/// End of the integration interval.
const T_END: f64 = 5.0;
/// Accepted observed-order ranges on ẋ = −x.
const EULER_ORDER: (f64, f64) = (0.9, 1.1);
const RK4_ORDER: (f64, f64) = (3.8, 4.2);
/// RK45 relative tolerances (the absolute tolerance is 1e-3 × rtol).
const RK45_RTOLS: [f64; 4] = [1e-4, 1e-6, 1e-8, 1e-10];

fn decay(_t: f64, x: &Vector1<f64>, dx: &mut Vector1<f64>) {
    dx[0] = -x[0];
}

fn oscillator(_t: f64, x: &Vector2<f64>, dx: &mut Vector2<f64>) {
    dx[0] = x[1];
    dx[1] = -x[0];
}

/// Max over the grid of |x₀(tᵢ) − exact(tᵢ)| for fixed step `h` on [0, T_END].
fn max_error<const N: usize>(
    method: Method,
    sys: &impl OdeSystem<N>,
    x0: SVector<f64, N>,
    exact: impl Fn(f64) -> f64,
    h: f64,
) -> f64 {
    let mut integ = Integrator::new(method);
    let mut x = x0;
    let n = (T_END / h).round() as usize;
    (0..n)
        .map(|i| {
            integ.step(sys, i as f64 * h, &mut x, h);
            (x[0] - exact((i + 1) as f64 * h)).abs()
        })
        .fold(0.0, f64::max)
}

/// Least-squares slope of log(err) against log(h).
fn observed_order(errors: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = STEPS
        .iter()
        .zip(errors)
        .map(|(h, e)| (h.ln(), e.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn main() -> ExitCode {
    let mut ok = true;
    let fixed = [
        ("euler", Method::Euler, EULER_ORDER),
        ("rk4", Method::Rk4, RK4_ORDER),
    ];
    for (name, method, (lo, hi)) in fixed {
        let errors: Vec<f64> = STEPS
            .iter()
            .map(|&h| max_error(method, &decay, Vector1::new(1.0), |t| (-t).exp(), h))
            .collect();
        let order = observed_order(&errors);
        println!("integrator={name} observed_order={order:.3}");
        if !(lo..=hi).contains(&order) {
            eprintln!("error: {name} observed order {order:.3} outside [{lo}, {hi}]");
            ok = false;
        }
    }
    for (name, method, _) in fixed {
        let errors: Vec<f64> = STEPS
            .iter()
            .map(|&h| max_error(method, &oscillator, Vector2::new(1.0, 0.0), f64::cos, h))
            .collect();
        println!(
            "problem=oscillator integrator={name} observed_order={:.3}",
            observed_order(&errors)
        );
    }
    for rtol in RK45_RTOLS {
        let mut integ = Integrator::new(Method::Rk45 {
            rtol,
            atol: 1e-3 * rtol,
        });
        let (mut t, mut x, mut max_error) = (0.0, Vector1::new(1.0), 0.0f64);
        while t < T_END {
            match integ.attempt_step(&decay, t, &mut x, f64::INFINITY, T_END) {
                Ok(t_new) => t = t_new,
                Err(e) => {
                    eprintln!("error: rk45 rtol={rtol:e}: {e}");
                    return ExitCode::FAILURE;
                }
            }
            max_error = max_error.max((x[0] - (-t).exp()).abs());
        }
        let stats = integ.stats();
        println!(
            "integrator=rk45 rtol={rtol:e} max_error={max_error:.3e} steps={} rejected={}",
            stats.accepted, stats.rejected
        );
    }
    if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
