//! Errors of the stand simulation.
//!
//! Parameters come from configuration files written by people, so every rejection names the
//! parameter (by its path in [`crate::StandParams`]), the offending value, its unit and the
//! requirement it broke — enough to fix the file without reading this crate.

/// Why a [`crate::StandParams`] (or an initial condition) was rejected.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StandError {
    /// A parameter is outside the range the model is defined or numerically stable for.
    #[error("stand parameter `{parameter}` = {value} {unit} is invalid: {requirement}")]
    InvalidParameter {
        /// Path of the parameter inside `StandParams`, e.g. `dyno.inertia_kgm2`.
        parameter: &'static str,
        /// The rejected value (integers are shown as f64).
        value: f64,
        /// Unit of `value` (`"-"` for dimensionless).
        unit: &'static str,
        /// What the value must satisfy, and why.
        requirement: String,
    },
}

impl StandError {
    pub(crate) fn invalid(
        parameter: &'static str,
        value: f64,
        unit: &'static str,
        requirement: impl Into<String>,
    ) -> StandError {
        StandError::InvalidParameter {
            parameter,
            value,
            unit,
            requirement: requirement.into(),
        }
    }
}
