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

/// RK45 tolerances of a `method` field: each finite and ≥ 0, not both 0 (nothing to check for
/// Euler and RK4). Errors name `method.rtol` / `method.atol`.
pub(crate) fn method(m: &Method) -> Result<(), ParamError> {
    if let Method::Rk45 { rtol, atol } = *m {
        require("method.rtol", rtol, rtol >= 0.0, "must be finite and ≥ 0")?;
        require("method.atol", atol, atol >= 0.0, "must be finite and ≥ 0")?;
        require(
            "method.atol",
            atol,
            rtol > 0.0 || atol > 0.0,
            "rtol and atol both 0",
        )?;
    }
    Ok(())
}
