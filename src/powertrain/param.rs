//! Parameter validation shared by the blocks: one error shape naming the field, and the
//! range checks every parameter set uses.

use crate::ode::Method;

/// An invalid parameter; `field` is its RON field path (`torque_limit.gear_ratio`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// A parameter violates its requirement.
    #[error("{field} = {value}: {requirement}")]
    Invalid {
        /// The parameter's field path.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
}

/// `Ok` when `value` is finite and `ok` holds, else [`ParamError::Invalid`].
pub(crate) fn require(
    field: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::Invalid {
            field,
            value,
            requirement,
        })
    }
}

/// Finite and > 0.
pub(crate) fn positive(field: &'static str, v: f64) -> Result<(), ParamError> {
    require(field, v, v > 0.0, "must be finite and > 0")
}

/// Finite and ≥ 0.
pub(crate) fn non_negative(field: &'static str, v: f64) -> Result<(), ParamError> {
    require(field, v, v >= 0.0, "must be finite and ≥ 0")
}

/// A fraction in [0, 1].
pub(crate) fn fraction(field: &'static str, v: f64) -> Result<(), ParamError> {
    require(field, v, (0.0..=1.0).contains(&v), "must be in [0, 1]")
}

/// An efficiency in (0, 1].
pub(crate) fn efficiency(field: &'static str, v: f64) -> Result<(), ParamError> {
    require(field, v, v > 0.0 && v <= 1.0, "must be in (0, 1]")
}

/// Smallest relative tolerance a block's RK45 accepts: 100 ε. Below it the error test asks for
/// less than f64 can resolve and the step size underflows (SciPy's `solve_ivp` draws the line
/// at the same place).
pub const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

/// RK45 tolerances of a block's `method` field: `rtol` in [[`MIN_RTOL`], 1) (a block's states
/// span many magnitudes, from metres to joules, so its step control must be relative),
/// `atol` finite and ≥ 0 (nothing to check for Euler and RK4). Errors name `method.rtol` /
/// `method.atol`.
pub(crate) fn method(m: &Method) -> Result<(), ParamError> {
    if let Method::Rk45 { rtol, atol } = *m {
        require(
            "method.rtol",
            rtol,
            (MIN_RTOL..1.0).contains(&rtol),
            "must be in [2.2e-14, 1): a relative tolerance f64 can resolve",
        )?;
        require("method.atol", atol, atol >= 0.0, "must be finite and ≥ 0")?;
    }
    Ok(())
}
