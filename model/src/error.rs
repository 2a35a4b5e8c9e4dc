//! Parameter errors. Why a dedicated type: the plant reads vehicle parameters from a user's
//! configuration file, and a rejected file must say *which* parameter is wrong, its value (with
//! unit) and why, so the user can fix it without reading this crate.

/// A vehicle, tyre or driver parameter that cannot be simulated.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ModelError {
    /// The vehicle has no axle or more than [`crate::MAX_AXLES`].
    #[error("axles: {count} axles given, need 1..={max}")]
    AxleCount {
        /// number of axles given
        count: usize,
        /// the largest supported number ([`crate::MAX_AXLES`])
        max: usize,
    },
    /// A scalar parameter is out of its physical range.
    #[error("{parameter} = {value} {unit}: {reason}")]
    InvalidParameter {
        /// path of the parameter, e.g. `axles[1].wheel_radius_m`
        parameter: String,
        /// the offending value
        value: f64,
        /// its unit (`"-"` when dimensionless)
        unit: &'static str,
        /// why it is rejected
        reason: &'static str,
    },
}

impl ModelError {
    pub(crate) fn invalid(
        parameter: impl Into<String>,
        value: f64,
        unit: &'static str,
        reason: &'static str,
    ) -> ModelError {
        ModelError::InvalidParameter {
            parameter: parameter.into(),
            value,
            unit,
            reason,
        }
    }
}

/// Check helper: `value` must be finite and satisfy `ok`, else an [`ModelError::InvalidParameter`].
pub(crate) fn check(
    parameter: &dyn Fn() -> String,
    value: f64,
    unit: &'static str,
    ok: bool,
    reason: &'static str,
) -> Result<(), ModelError> {
    if value.is_finite() && ok {
        Ok(())
    } else if !value.is_finite() {
        Err(ModelError::invalid(
            parameter(),
            value,
            unit,
            "must be finite",
        ))
    } else {
        Err(ModelError::invalid(parameter(), value, unit, reason))
    }
}
