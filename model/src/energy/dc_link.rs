//! The DC link: the capacitor bank every converter of the transmission hangs on.
//!
//! Why the state is the energy and not the voltage: every device on the link exchanges power
//! with it, and `d(½·C·V²)/dt = Σ P` is linear in the energy. With each device's power held over
//! a step, `E₁ = E₀ + Σ P·h` is *exact*, so the link's stored energy and the energies booked for
//! the devices agree to round-off, whatever the step; the voltage is `V = √(2·E/C)`. (For a
//! constant current `I`, `P(t) = I·V(t)` is not held; its mean over a step is
//! `I·(V₀ + I·h/(2·C))`, with which `V₁ = V₀ + I·h/C` exactly.)
//!
//! The voltage limits are the inverters' protection thresholds: below `min_voltage_v` the
//! traction inverters trip on undervoltage, above `max_voltage_v` on overvoltage. The link does
//! not enforce them — keeping inside is the power-flow controller's job — but records the
//! extremes and the time spent outside ([`LinkStats`]), so a test can tell. A capacitor cannot
//! go below 0 V: energy the devices took from an empty link is booked as *unserved* (on a real
//! rig the inverters would have tripped long before).

use crate::energy::is_step;
use crate::error::check;
use crate::{ModelError, Parameter};

/// The capacitor bank and its voltage window.
#[derive(Clone, Debug, PartialEq)]
pub struct DcLinkParams {
    /// Capacitance, F (> 0).
    pub capacitance_f: f64,
    /// Nominal voltage, V: what the power-flow controller holds.
    pub nominal_voltage_v: f64,
    /// Undervoltage limit, V (0 < min < nominal).
    pub min_voltage_v: f64,
    /// Overvoltage limit, V (> nominal).
    pub max_voltage_v: f64,
}

impl DcLinkParams {
    /// Energy stored at `voltage_v`, `½·C·V²`, J.
    pub fn energy_at_j(&self, voltage_v: f64) -> f64 {
        0.5 * self.capacitance_f * voltage_v * voltage_v
    }

    /// Voltage at a stored energy, `√(2·E/C)`, V.
    pub fn voltage_at_v(&self, energy_j: f64) -> f64 {
        (2.0 * energy_j.max(0.0) / self.capacitance_f).sqrt()
    }

    pub(crate) fn validate(&self, path: &str) -> Result<(), ModelError> {
        let p = |f: &str| Parameter::top(format!("{path}.{f}"));
        check(
            &|| p("capacitance_f"),
            self.capacitance_f,
            "F",
            self.capacitance_f > 0.0 && self.capacitance_f <= 1e3,
            "must be in (0, 1000]",
        )?;
        check(
            &|| p("min_voltage_v"),
            self.min_voltage_v,
            "V",
            self.min_voltage_v > 0.0,
            "must be > 0",
        )?;
        check(
            &|| p("nominal_voltage_v"),
            self.nominal_voltage_v,
            "V",
            self.nominal_voltage_v > self.min_voltage_v,
            "must be above min_voltage_v",
        )?;
        check(
            &|| p("max_voltage_v"),
            self.max_voltage_v,
            "V",
            self.max_voltage_v > self.nominal_voltage_v && self.max_voltage_v <= 1e5,
            "must be above nominal_voltage_v (and ≤ 100 kV)",
        )
    }
}

/// Voltage extremes and time outside the limits since construction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkStats {
    /// Lowest voltage at any step boundary, V (the voltage is monotonic within a step).
    pub min_voltage_v: f64,
    /// Highest voltage at any step boundary, V.
    pub max_voltage_v: f64,
    /// Time below `min_voltage_v`, s (exact for the linear energy within each step).
    pub time_below_min_s: f64,
    /// Time above `max_voltage_v`, s.
    pub time_above_max_s: f64,
}

/// The DC link's state.
#[derive(Clone, Debug)]
pub struct DcLink {
    params: DcLinkParams,
    energy_j: f64,
    initial_energy_j: f64,
    min_energy_j: f64,
    max_energy_j: f64,
    stats: LinkStats,
    unserved_energy_j: f64,
}

impl DcLink {
    /// A link charged to `initial_voltage_v` (≥ 0, finite).
    pub fn new(params: DcLinkParams, initial_voltage_v: f64) -> Result<DcLink, ModelError> {
        params.validate("dc_link")?;
        check(
            &|| Parameter::top("dc_link.initial_voltage_v"),
            initial_voltage_v,
            "V",
            initial_voltage_v >= 0.0,
            "must be ≥ 0",
        )?;
        let energy_j = params.energy_at_j(initial_voltage_v);
        Ok(DcLink {
            min_energy_j: params.energy_at_j(params.min_voltage_v),
            max_energy_j: params.energy_at_j(params.max_voltage_v),
            stats: LinkStats {
                min_voltage_v: initial_voltage_v,
                max_voltage_v: initial_voltage_v,
                time_below_min_s: 0.0,
                time_above_max_s: 0.0,
            },
            params,
            energy_j,
            initial_energy_j: energy_j,
            unserved_energy_j: 0.0,
        })
    }

    /// Integrate the net power into the capacitor, `net_power_w` (W, positive = charging), held
    /// over `dt_s` (finite, > 0; otherwise nothing happens): `E₁ = E₀ + P·dt`. If that would
    /// empty the capacitor, it stops at 0 V and the missing energy is booked as unserved.
    /// Returns the unserved power, W (≥ 0; 0 unless the link ran empty).
    pub fn step(&mut self, dt_s: f64, net_power_w: f64) -> f64 {
        if !is_step(dt_s) {
            return 0.0;
        }
        let e0 = self.energy_j;
        let e1_free = e0 + net_power_w * dt_s;
        let e1 = e1_free.max(0.0);
        let unserved_w = (e1 - e1_free) / dt_s;
        self.unserved_energy_j += e1 - e1_free;
        self.energy_j = e1;
        let v1 = self.voltage_v();
        let s = &mut self.stats;
        s.min_voltage_v = s.min_voltage_v.min(v1);
        s.max_voltage_v = s.max_voltage_v.max(v1);
        s.time_below_min_s += time_beyond(e0, e1, self.min_energy_j, dt_s, Beyond::Below);
        s.time_above_max_s += time_beyond(e0, e1, self.max_energy_j, dt_s, Beyond::Above);
        unserved_w
    }

    /// Voltage now, V.
    pub fn voltage_v(&self) -> f64 {
        self.params.voltage_at_v(self.energy_j)
    }

    /// Energy stored now, `½·C·V²`, J.
    pub fn energy_j(&self) -> f64 {
        self.energy_j
    }

    /// Energy stored at construction, J.
    pub fn initial_energy_j(&self) -> f64 {
        self.initial_energy_j
    }

    /// Energy the devices drew from an empty link since construction, J (0 unless it ran empty).
    pub fn unserved_energy_j(&self) -> f64 {
        self.unserved_energy_j
    }

    /// Voltage extremes and time outside the limits.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The parameters.
    pub fn params(&self) -> &DcLinkParams {
        &self.params
    }
}

enum Beyond {
    Below,
    Above,
}

/// Time within a step of `h` during which the energy, linear from `e0` to `e1`, is below (or
/// above) `level`.
fn time_beyond(e0: f64, e1: f64, level: f64, h: f64, side: Beyond) -> f64 {
    // Measure "beyond" as a positive excursion d(t) = ±(level − e) for below/above.
    let (d0, d1) = match side {
        Beyond::Below => (level - e0, level - e1),
        Beyond::Above => (e0 - level, e1 - level),
    };
    if d0 > 0.0 && d1 > 0.0 {
        h
    } else if d0 > 0.0 {
        h * d0 / (d0 - d1)
    } else if d1 > 0.0 {
        h * d1 / (d1 - d0)
    } else {
        0.0
    }
}
