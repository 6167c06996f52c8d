//! Parameter validation shared by the blocks: one error shape naming the field, and the
//! range checks every parameter set uses.

/// An invalid parameter; `field` is its RON field path (`torque_limit.gear_ratio`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// A parameter violates its requirement.
    #[error("{field} = {}: {requirement}", show(*value))]
    Invalid {
        /// The parameter's field path.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must satisfy (with the bounds' values where they are other fields).
        requirement: std::borrow::Cow<'static, str>,
    },
    /// A table with `extrapolate: Error` whose grid does not cover the domain its block
    /// queries (see [`crate::table::Extrapolate::Error`]).
    #[error(
        "{field}: with `extrapolate: Error` the grid must cover the {quantity} the block \
         queries, but {uncovered}; extend the grid or use `extrapolate: Clamp`"
    )]
    Uncovered {
        /// The table's field path (`efficiency`, `ocv`).
        field: &'static str,
        /// What the table is queried at, with its unit (`output-power fraction P_out/P_max
        /// [-]`).
        quantity: std::borrow::Cow<'static, str>,
        /// The grid, the domain and so the part left uncovered.
        uncovered: crate::table::Uncovered,
    },
}

impl ParamError {
    /// The field path the error is about.
    pub fn field(&self) -> &'static str {
        match self {
            ParamError::Invalid { field, .. } | ParamError::Uncovered { field, .. } => field,
        }
    }
}

/// `Ok` when the table covers its block's domain (`uncovered` is `None`, as
/// [`crate::table::Table1D::uncovered`] gives it), else [`ParamError::Uncovered`].
pub(crate) fn covered(
    field: &'static str,
    quantity: impl Into<std::borrow::Cow<'static, str>>,
    uncovered: Option<crate::table::Uncovered>,
) -> Result<(), ParamError> {
    match uncovered {
        None => Ok(()),
        Some(uncovered) => Err(ParamError::Uncovered {
            field,
            quantity: quantity.into(),
            uncovered,
        }),
    }
}

/// `value` as written in RON, in scientific notation when plain digits would be unreadable
/// (`1e-20`, not `0.00000000000000000001`).
fn show(value: f64) -> String {
    let a = value.abs();
    if a != 0.0 && a.is_finite() && !(1e-4..1e9).contains(&a) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

/// `Ok` when `value` is finite and `ok` holds, else [`ParamError::Invalid`].
pub(crate) fn require(
    field: &'static str,
    value: f64,
    ok: bool,
    requirement: impl Into<std::borrow::Cow<'static, str>>,
) -> Result<(), ParamError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ParamError::Invalid {
            field,
            value,
            requirement: requirement.into(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_read_as_written() {
        let e = |v: f64| positive("x", v).unwrap_err().to_string();
        assert_eq!(e(-1626.129), "x = -1626.129: must be finite and > 0");
        assert_eq!(e(-1e-20), "x = -1e-20: must be finite and > 0");
        assert_eq!(e(-2.5e12), "x = -2.5e12: must be finite and > 0");
        assert_eq!(e(f64::NAN), "x = NaN: must be finite and > 0");
        assert_eq!(e(0.0), "x = 0: must be finite and > 0");
    }
}
