//! Parameter errors. Why a dedicated type: the plant reads vehicle parameters from a user's
//! configuration file, and a rejected file must say *which* parameter is wrong, its value (with
//! unit) and why, so the user can fix it without reading this crate.

use std::fmt;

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
        /// which parameter, e.g. `axles[1].wheel_radius_m`
        parameter: Parameter,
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
        parameter: Parameter,
        value: f64,
        unit: &'static str,
        reason: &'static str,
    ) -> ModelError {
        ModelError::InvalidParameter {
            parameter,
            value,
            unit,
            reason,
        }
    }
}

/// Which parameter a [`ModelError::InvalidParameter`] is about, as data: a caller that names
/// parameters its own way (the rig config names TOML keys) maps it through a table instead of
/// reading it back from text. Shown as its path in the parameter structs:
/// `axles[1].wheel_radius_m`, `axles[*].x_m`, `bogies`, `dc_link.capacitance_f`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Parameter {
    /// The list the parameter is in and which of its items, e.g. `("axles", ParameterItem::At(1))`;
    /// `None` for a parameter outside the lists.
    pub item: Option<(&'static str, ParameterItem)>,
    /// The field's dotted path inside the item, or from the top without an item
    /// (`wheel_radius_m`, `tyre.curve.c3`, `road_load.cd_a_m2`); empty when the item as a whole
    /// is rejected.
    pub field: String,
}

/// Which item of a list a [`Parameter`] belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParameterItem {
    /// The item at this index, in the order given.
    At(usize),
    /// All items together: a rule on every one of them (the axles' spread), shown as `[*]`.
    Every,
}

impl Parameter {
    /// A parameter outside the lists (`mass_kg`, `dc_link.capacitance_f`).
    pub fn top(field: impl Into<String>) -> Parameter {
        Parameter {
            item: None,
            field: field.into(),
        }
    }

    /// Field `field` of item `index` of list `list` (`axles[1].wheel_radius_m`).
    pub fn at(list: &'static str, index: usize, field: impl Into<String>) -> Parameter {
        Parameter {
            item: Some((list, ParameterItem::At(index))),
            field: field.into(),
        }
    }

    /// Field `field` of every item of list `list` (`axles[*].x_m`).
    pub fn every(list: &'static str, field: impl Into<String>) -> Parameter {
        Parameter {
            item: Some((list, ParameterItem::Every)),
            field: field.into(),
        }
    }

    /// The parameter `field` inside this one: `axles[1].tyre` → `axles[1].tyre.curve`.
    pub fn join(&self, field: &str) -> Parameter {
        Parameter {
            item: self.item,
            field: if self.field.is_empty() {
                field.to_string()
            } else {
                format!("{}.{field}", self.field)
            },
        }
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.item {
            None => return f.write_str(&self.field),
            Some((list, ParameterItem::At(i))) => write!(f, "{list}[{i}]")?,
            Some((list, ParameterItem::Every)) => write!(f, "{list}[*]")?,
        }
        if self.field.is_empty() {
            Ok(())
        } else {
            write!(f, ".{}", self.field)
        }
    }
}

/// Check helper: `value` must be finite and satisfy `ok`, else an [`ModelError::InvalidParameter`].
pub(crate) fn check(
    parameter: &dyn Fn() -> Parameter,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_show_as_their_path() {
        assert_eq!(Parameter::top("mass_kg").to_string(), "mass_kg");
        let tyre = Parameter::at("axles", 1, "tyre");
        assert_eq!(tyre.to_string(), "axles[1].tyre");
        assert_eq!(
            tyre.join("curve").join("c3").to_string(),
            "axles[1].tyre.curve.c3"
        );
        assert_eq!(Parameter::every("axles", "x_m").to_string(), "axles[*].x_m");
        assert_eq!(Parameter::at("bogies", 0, "").to_string(), "bogies[0]");
        assert_eq!(
            Parameter::at("bogies", 0, "").join("axles").to_string(),
            "bogies[0].axles"
        );
    }
}
