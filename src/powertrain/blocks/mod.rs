//! The powertrain blocks (DESIGN §4): each an atomic DEVS model on [`Msg`](super::Msg)
//! implementing the [block contract](super::block), one module per block.
//!
//! | block | module | RON name |
//! |---|---|---|
//! | [`Driver`](driver::Driver) | [`driver`] | `Driver` |
//! | [`Road`](road::Road) | [`road`] | `Road` |
//! | [`Controller`](controller::Controller) | [`controller`] | `Controller` |
//! | [`FuelTank`](fuel_tank::FuelTank) | [`fuel_tank`] | `FuelTank` |
//! | [`Engine`](engine::Engine) | [`engine`] | `Engine` |
//! | [`Generator`](converter::Generator), [`Inverter`](converter::Inverter) | [`converter`] | `Generator`, `Inverter` |
//! | [`Battery`](battery::Battery) | [`battery`] | `Battery` |
//! | [`Motor`](motor::Motor) | [`motor`] | `Motor` |
//! | [`Wheels`](wheels::Wheels) | [`wheels`] | `Wheels` |
//! | [`DcBus`](bus::DcBus) | [`bus`] | `DcBus` |
//! | [`DcDc`](dcdc::DcDc) | [`dcdc`] | `DcDc` |
//! | [`Splitter`](splitter::Splitter) | [`splitter`] | `Splitter` |
//!
//! Architecture invariant: blocks depend on the protocol ([`signal`](super::signal),
//! [`ledger`](super::ledger), [`block`](super::block)), on [`physics`](super::physics) and on
//! the kernel and hybrid layers; never on the topology loader, the run loop or each other.

pub mod battery;
pub mod bus;
pub mod controller;
pub mod converter;
pub mod dcdc;
pub mod driver;
pub mod engine;
pub mod fuel_tank;
pub mod held;
pub mod memo;
pub mod motor;
#[cfg(test)]
pub(crate) mod rig;
pub mod road;
pub mod splitter;
pub mod wheels;

use crate::ode::Method;
use crate::powertrain::param::{require, ParamError};

/// The integration settings of a continuous block (Battery, Wheels): `h_max_s` and
/// `sample_period_s` finite and at least 1 ps, and the RK45 tolerances of [`check_method`].
pub(crate) fn check_numerics(
    method: &Method,
    h_max_s: f64,
    sample_period_s: f64,
) -> Result<(), ParamError> {
    let ps = "must be finite and ≥ 1 ps";
    require(
        "h_max_s",
        h_max_s,
        h_max_s >= 1e-12 && h_max_s.is_finite(),
        ps,
    )?;
    require(
        "sample_period_s",
        sample_period_s,
        (1e-12..=MAX_SAMPLE_PERIOD_S).contains(&sample_period_s),
        "must be ≥ 1 ps and at most 60 s (the Driver and the Controller see the block's \
         speed, SOC and limits only at its samples and events)",
    )?;
    check_method(method)
}

/// Longest sample period of a continuous block \[s\]: its outputs (speed, SOC, limits) reach
/// the Driver and the Controller only at samples and state events, so a longer period would
/// leave them planning on stale values (a vehicle that never moves off, regeneration refused on
/// a stale charge limit).
pub const MAX_SAMPLE_PERIOD_S: f64 = 60.0;

/// Smallest relative tolerance a block's RK45 accepts: 100 ε. Below it the error test asks for
/// less than f64 can resolve and the step size underflows (SciPy's `solve_ivp` draws the line
/// at the same place).
pub const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

/// Smallest absolute tolerance a block's RK45 accepts (in the units of each state: J, m, m/s).
pub const MIN_ATOL: f64 = 1e-15;

/// RK45 tolerances of a block's `method` field: `rtol` in [[`MIN_RTOL`], 1) (a block's states
/// span many magnitudes, from metres to joules, so its step control must be relative), `atol`
/// finite and ≥ [`MIN_ATOL`] (its ledger states start at 0 J) — nothing to check for Euler and RK4.
/// Errors name `method.rtol` / `method.atol`.
fn check_method(m: &Method) -> Result<(), ParamError> {
    if let Method::Rk45 { rtol, atol } = *m {
        require(
            "method.rtol",
            rtol,
            (MIN_RTOL..1.0).contains(&rtol),
            "must be in [2.2e-14, 1): a relative tolerance f64 can resolve",
        )?;
        require(
            "method.atol",
            atol,
            atol >= MIN_ATOL,
            "must be finite and ≥ 1e-15: a block's energy states start at 0, where a \
             relative tolerance alone accepts no error, and a smaller one asks for steps \
             below what f64 can resolve",
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: `Rk45(rtol: 0.0, atol: 1e-300)` passed and the run panicked; `atol: 0.0`
    /// passed and failed at t = 0 (the energy states start at 0).
    #[test]
    fn block_tolerances_must_be_resolvable() {
        let field = |rtol: f64, atol: f64| match check_method(&Method::Rk45 { rtol, atol }) {
            Ok(()) => "ok",
            Err(e) => e.field(),
        };
        assert_eq!(field(1e-6, 1e-6), "ok");
        assert_eq!(field(MIN_RTOL, MIN_ATOL), "ok");
        assert_eq!(field(MIN_RTOL, 1e-300), "method.atol");
        for rtol in [0.0, -1e-6, 1e-20, 1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(field(rtol, 1e-6), "method.rtol", "rtol {rtol}");
        }
        for atol in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(field(1e-6, atol), "method.atol", "atol {atol}");
        }
        assert!(check_method(&Method::Euler).is_ok() && check_method(&Method::Rk4).is_ok());
    }
}
