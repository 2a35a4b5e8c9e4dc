//! The brake resistor and its chopper: where the braking energy goes that nothing can store.
//!
//! Why it is autonomous: on a real transmission the chopper is a hardware voltage regulator, not
//! a controller output. It switches the resistor `R` across the link with a duty cycle `d` when
//! the link voltage exceeds its threshold `U_th`, dissipating `d·U²/R`; its most is
//! `min(P_rated, U_th²/R)` (the resistor's rating, or full duty at the threshold). Modelled as
//! the ideal duty-cycle regulator: over each step it burns exactly the energy that would take the
//! link above `½·C·U_th²`, up to that most. The link then sits at `U_th` while braking exceeds what
//! the storage takes, and rises above it only if the resistor is saturated too — which the
//! power-flow controller prevents by limiting the units' regeneration.

use crate::energy::is_step;
use crate::error::check;
use crate::{ModelError, Parameter};

/// The resistor and its chopper.
#[derive(Clone, Debug, PartialEq)]
pub struct BrakeResistorParams {
    /// Resistance, Ω (> 0).
    pub resistance_ohm: f64,
    /// Power rating of the resistor (continuous, for a descent), W (> 0).
    pub max_power_w: f64,
    /// Link voltage above which the chopper conducts, V (between the link's nominal and maximum
    /// voltage).
    pub threshold_voltage_v: f64,
}

impl BrakeResistorParams {
    /// The most the chopper can dissipate, `min(P_rated, U_th²/R)`, W.
    pub fn max_dissipation_w(&self) -> f64 {
        let full_duty_w = self.threshold_voltage_v * self.threshold_voltage_v / self.resistance_ohm;
        self.max_power_w.min(full_duty_w)
    }

    pub(crate) fn validate(
        &self,
        path: &str,
        nominal_voltage_v: f64,
        max_voltage_v: f64,
    ) -> Result<(), ModelError> {
        let p = |f: &str| Parameter::top(format!("{path}.{f}"));
        check(
            &|| p("resistance_ohm"),
            self.resistance_ohm,
            "Ω",
            self.resistance_ohm > 0.0,
            "must be > 0",
        )?;
        check(
            &|| p("max_power_w"),
            self.max_power_w,
            "W",
            self.max_power_w > 0.0,
            "must be > 0",
        )?;
        check(
            &|| p("threshold_voltage_v"),
            self.threshold_voltage_v,
            "V",
            self.threshold_voltage_v > nominal_voltage_v
                && self.threshold_voltage_v < max_voltage_v,
            "must lie between the DC link's nominal and maximum voltage",
        )
    }
}

/// The chopper's books.
#[derive(Clone, Debug)]
pub struct BrakeResistor {
    params: BrakeResistorParams,
    energy_j: f64,
}

impl BrakeResistor {
    /// A cold resistor (no energy dissipated yet). Parameters are validated by the system that
    /// holds it, against the link's voltages.
    pub fn new(params: BrakeResistorParams) -> BrakeResistor {
        BrakeResistor {
            params,
            energy_j: 0.0,
        }
    }

    /// Dissipate over `dt_s` (> 0) what would take the link above its threshold:
    /// `excess_energy_j` = the link's energy at the end of the step without the chopper minus
    /// `½·C·U_th²`. Returns the power burnt, `clamp(excess/dt, 0, P_max)`, W.
    pub fn step(&mut self, dt_s: f64, excess_energy_j: f64) -> f64 {
        if !is_step(dt_s) || !is_step(excess_energy_j) {
            return 0.0;
        }
        let power_w = (excess_energy_j / dt_s).min(self.params.max_dissipation_w());
        self.energy_j += power_w * dt_s;
        power_w
    }

    /// Energy dissipated since construction, J.
    pub fn energy_j(&self) -> f64 {
        self.energy_j
    }

    /// The parameters.
    pub fn params(&self) -> &BrakeResistorParams {
        &self.params
    }
}
