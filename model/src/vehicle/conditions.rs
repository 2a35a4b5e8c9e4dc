//! What may change while a vehicle runs ([`Conditions`]), and why a change is refused.

use crate::RoadLoad;

/// What may change while a vehicle runs, at a tick boundary, without rebuilding anything
/// (a test plan's `set`): each is a number the step reads, so changing one allocates nothing
/// and the defaults leave every result bit for bit as without them (×1.0 is exact).
///
/// What is not here and why: the mass (payload) sizes the axle-load solve and the sub-step,
/// the tyre and axle parameters size the sub-step too; changing them means a new vehicle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Conditions {
    /// Multiplies every tyre's adhesion (after the route's zones), dimensionless, 0..=1
    /// (1: as configured). Capped at 1 because the sub-step is sized for the route's zones.
    pub friction_scale: f64,
    /// Multiplies the road load (aero and rolling, or A + B·v + C·v²), dimensionless, 0..=2
    /// (1: as configured). Capped at 2: the explicit road-load step is sized with a factor 2
    /// of margin.
    pub road_load_scale: f64,
    /// Wind over ground along the vehicle's forward axis, m/s, positive a tail wind
    /// (`RoadLoad::Physical` only; a coastdown road load has its wind in its coefficients).
    pub wind_mps: f64,
}

impl Conditions {
    /// The conditions a vehicle with `road_load` starts with: its configuration's (friction
    /// and road load as configured, the configured wind; 0 for a coastdown road load, whose
    /// wind is in its coefficients).
    pub fn configured(road_load: &RoadLoad) -> Conditions {
        Conditions {
            friction_scale: 1.0,
            road_load_scale: 1.0,
            wind_mps: match road_load {
                RoadLoad::Physical { wind_mps, .. } => *wind_mps,
                RoadLoad::Coastdown { .. } => 0.0,
            },
        }
    }

    /// Whether these conditions may be set on a vehicle with `road_load` (the ranges above).
    pub fn check(&self, road_load: &RoadLoad) -> Result<(), ConditionsError> {
        if !(0.0..=1.0).contains(&self.friction_scale) {
            return Err(ConditionsError::FrictionScale(self.friction_scale));
        }
        if !(0.0..=2.0).contains(&self.road_load_scale) {
            return Err(ConditionsError::RoadLoadScale(self.road_load_scale));
        }
        if !(-60.0..=60.0).contains(&self.wind_mps) {
            return Err(ConditionsError::Wind(self.wind_mps));
        }
        if matches!(road_load, RoadLoad::Coastdown { .. }) && self.wind_mps != 0.0 {
            return Err(ConditionsError::WindWithoutDragArea);
        }
        Ok(())
    }
}

/// Why [`crate::Vehicle::set_conditions`] refused a change.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConditionsError {
    /// A friction scale outside 0..=1 (or not a number).
    FrictionScale(f64),
    /// A road-load scale outside 0..=2 (or not a number).
    RoadLoadScale(f64),
    /// A wind beyond ±60 m/s (or not a number).
    Wind(f64),
    /// A wind other than the configured one on a vehicle whose road load has no wind term.
    WindWithoutDragArea,
}

impl std::fmt::Display for ConditionsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConditionsError::FrictionScale(v) => write!(f, "friction scale {v} is outside 0..=1"),
            ConditionsError::RoadLoadScale(v) => {
                write!(f, "road-load scale {v} is outside 0..=2")
            }
            ConditionsError::Wind(v) => write!(f, "wind {v} m/s is beyond ±60 m/s"),
            ConditionsError::WindWithoutDragArea => write!(
                f,
                "the road load is given as coastdown coefficients, which hold their wind: \
                 wind needs cd_a_m2 and rolling_coeff"
            ),
        }
    }
}

impl std::error::Error for ConditionsError {}
