//! Optional storage on the DC link: a battery or a supercapacitor bank, behind an ideal
//! bidirectional DC/DC converter (its losses, if wanted, go into the series resistance).
//!
//! Why one model for both: each is an internal source `e(q)` that is *linear in its charge q*
//! behind a series resistance `R`:
//!
//! - battery (R_int model): open-circuit voltage linear in the state of charge,
//!   `e(q) = U_empty + (U_full − U_empty)·q/Q`, `Q` the capacity in coulombs;
//! - supercapacitor: `e(q) = q/C`.
//!
//! Discharge current `I` (positive = out of the storage into the link): `dq/dt = −I`, terminal
//! power `P = e·I − R·I²`, loss `R·I²`, stored energy `W(q) = ∫₀^q e dq = U₀·q + ½·k·q²`
//! (`U₀ = e(0)`, `k = de/dq`).
//!
//! Integration, with `I` held over a step `h`: the charge moves linearly, so the exact energy
//! leaving the source is `e(q_mid)·I·h` with `e(q_mid) = e₀ − k·I·h/2`. Asked for a terminal
//! power `P`, the storage therefore solves
//!
//! `P = e₀·I − (R + k·h/2)·I²`  →  `I = 2·P / (e₀ + √(e₀² − 4·R'·P))`,  `R' = R + k·h/2`
//!
//! (the root that tends to `P/e₀` for small `P`; the slope of `e` over half a step acts as an
//! extra resistance). Then `W(q₁) − W(q₀) = −e(q_mid)·I·h` holds exactly in real arithmetic, and
//! the books `P·h` (terminal) and `R·I²·h` (loss) balance the stored energy to round-off.
//!
//! Limits, per step: the current magnitude (`max_current_a`), the power ratings, the charge
//! window (`q_min ≤ q ≤ q_max`, i.e. SOC or voltage limits, reached within one step at most),
//! and the matched-load maximum `e₀²/(4·R')`.

use crate::energy::is_step;
use crate::error::check;
use crate::{ModelError, Parameter};

/// A battery (R_int model).
#[derive(Clone, Debug, PartialEq)]
pub struct BatteryParams {
    /// Capacity, A·h (> 0).
    pub capacity_ah: f64,
    /// Open-circuit voltage at SOC 0, V (> 0).
    pub ocv_empty_v: f64,
    /// Open-circuit voltage at SOC 1, V (≥ `ocv_empty_v`).
    pub ocv_full_v: f64,
    /// Internal resistance, Ω (> 0).
    pub internal_resistance_ohm: f64,
    /// Lowest allowed state of charge (0 ≤ min < max ≤ 1).
    pub soc_min: f64,
    /// Highest allowed state of charge.
    pub soc_max: f64,
    /// State of charge at construction (within the window).
    pub initial_soc: f64,
    /// State of charge the power-flow controller steers back to (within the window).
    pub target_soc: f64,
    /// Current limit, A (> 0), both directions.
    pub max_current_a: f64,
    /// Discharge power limit at the terminals, W (> 0).
    pub max_discharge_power_w: f64,
    /// Charge power limit at the terminals, W (> 0).
    pub max_charge_power_w: f64,
}

/// A supercapacitor bank.
#[derive(Clone, Debug, PartialEq)]
pub struct SupercapParams {
    /// Capacitance, F (> 0).
    pub capacitance_f: f64,
    /// Equivalent series resistance, Ω (> 0).
    pub esr_ohm: f64,
    /// Lowest allowed voltage, V (> 0; usually half the rated voltage: 75 % of the energy).
    pub min_voltage_v: f64,
    /// Rated (highest allowed) voltage, V.
    pub max_voltage_v: f64,
    /// Voltage at construction (within the window), V.
    pub initial_voltage_v: f64,
    /// Voltage the power-flow controller steers back to (within the window), V: the split of
    /// the window between what is kept for boosting and what is kept free for braking.
    pub target_voltage_v: f64,
    /// Current limit, A (> 0), both directions.
    pub max_current_a: f64,
    /// Power limit at the terminals, W (> 0), both directions.
    pub max_power_w: f64,
}

/// Which storage sits on the DC link.
#[derive(Clone, Debug, PartialEq)]
pub enum StorageParams {
    /// A battery.
    Battery(BatteryParams),
    /// A supercapacitor bank.
    Supercap(SupercapParams),
}

impl StorageParams {
    pub(crate) fn validate(&self, path: &str) -> Result<(), ModelError> {
        let p = |f: &str| Parameter::top(format!("{path}.{f}"));
        let positive = |name: &str, v: f64, unit: &'static str| {
            check(&|| p(name), v, unit, v > 0.0, "must be > 0")
        };
        match self {
            StorageParams::Battery(b) => {
                positive("capacity_ah", b.capacity_ah, "A·h")?;
                positive("ocv_empty_v", b.ocv_empty_v, "V")?;
                check(
                    &|| p("ocv_full_v"),
                    b.ocv_full_v,
                    "V",
                    b.ocv_full_v >= b.ocv_empty_v,
                    "must be ≥ ocv_empty_v",
                )?;
                positive("internal_resistance_ohm", b.internal_resistance_ohm, "Ω")?;
                check(
                    &|| p("soc_min"),
                    b.soc_min,
                    "-",
                    (0.0..1.0).contains(&b.soc_min),
                    "must be in [0, 1)",
                )?;
                check(
                    &|| p("soc_max"),
                    b.soc_max,
                    "-",
                    b.soc_max > b.soc_min && b.soc_max <= 1.0,
                    "must be in (soc_min, 1]",
                )?;
                let window = b.soc_min..=b.soc_max;
                check(
                    &|| p("initial_soc"),
                    b.initial_soc,
                    "-",
                    window.contains(&b.initial_soc),
                    "must be in [soc_min, soc_max]",
                )?;
                check(
                    &|| p("target_soc"),
                    b.target_soc,
                    "-",
                    window.contains(&b.target_soc),
                    "must be in [soc_min, soc_max]",
                )?;
                positive("max_current_a", b.max_current_a, "A")?;
                positive("max_discharge_power_w", b.max_discharge_power_w, "W")?;
                positive("max_charge_power_w", b.max_charge_power_w, "W")
            }
            StorageParams::Supercap(s) => {
                positive("capacitance_f", s.capacitance_f, "F")?;
                positive("esr_ohm", s.esr_ohm, "Ω")?;
                positive("min_voltage_v", s.min_voltage_v, "V")?;
                check(
                    &|| p("max_voltage_v"),
                    s.max_voltage_v,
                    "V",
                    s.max_voltage_v > s.min_voltage_v,
                    "must be above min_voltage_v",
                )?;
                let window = s.min_voltage_v..=s.max_voltage_v;
                check(
                    &|| p("initial_voltage_v"),
                    s.initial_voltage_v,
                    "V",
                    window.contains(&s.initial_voltage_v),
                    "must be in [min_voltage_v, max_voltage_v]",
                )?;
                check(
                    &|| p("target_voltage_v"),
                    s.target_voltage_v,
                    "V",
                    window.contains(&s.target_voltage_v),
                    "must be in [min_voltage_v, max_voltage_v]",
                )?;
                positive("max_current_a", s.max_current_a, "A")?;
                positive("max_power_w", s.max_power_w, "W")
            }
        }
    }
}

/// What the storage did over one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StorageStep {
    /// Power delivered to the DC link at the terminals, W (positive = discharging into the
    /// link, negative = charging from it).
    pub power_w: f64,
    /// Current, A (positive = discharging).
    pub current_a: f64,
    /// Loss in the series resistance, `R·I²`, W.
    pub loss_w: f64,
}

/// The storage's state and books.
#[derive(Clone, Debug)]
pub struct Storage {
    params: StorageParams,
    /// e(0), V.
    emf_at_zero_v: f64,
    /// de/dq, V/C.
    emf_slope_v_per_c: f64,
    resistance_ohm: f64,
    charge_c: f64,
    charge_min_c: f64,
    charge_max_c: f64,
    /// Charge at SOC 1 (battery capacity; supercap: C·U_max), C.
    charge_rated_c: f64,
    charge_target_c: f64,
    max_current_a: f64,
    max_discharge_w: f64,
    max_charge_w: f64,
    initial_energy_j: f64,
    discharged_j: f64,
    charged_j: f64,
    loss_j: f64,
}

impl Storage {
    /// The storage at its initial state.
    pub fn new(params: StorageParams) -> Result<Storage, ModelError> {
        params.validate("storage")?;
        let mut s = match &params {
            StorageParams::Battery(b) => {
                let q_rated = b.capacity_ah * 3600.0;
                Storage {
                    emf_at_zero_v: b.ocv_empty_v,
                    emf_slope_v_per_c: (b.ocv_full_v - b.ocv_empty_v) / q_rated,
                    resistance_ohm: b.internal_resistance_ohm,
                    charge_c: b.initial_soc * q_rated,
                    charge_min_c: b.soc_min * q_rated,
                    charge_max_c: b.soc_max * q_rated,
                    charge_rated_c: q_rated,
                    charge_target_c: b.target_soc * q_rated,
                    max_current_a: b.max_current_a,
                    max_discharge_w: b.max_discharge_power_w,
                    max_charge_w: b.max_charge_power_w,
                    initial_energy_j: 0.0,
                    discharged_j: 0.0,
                    charged_j: 0.0,
                    loss_j: 0.0,
                    params: params.clone(),
                }
            }
            StorageParams::Supercap(c) => Storage {
                emf_at_zero_v: 0.0,
                emf_slope_v_per_c: 1.0 / c.capacitance_f,
                resistance_ohm: c.esr_ohm,
                charge_c: c.capacitance_f * c.initial_voltage_v,
                charge_min_c: c.capacitance_f * c.min_voltage_v,
                charge_max_c: c.capacitance_f * c.max_voltage_v,
                charge_rated_c: c.capacitance_f * c.max_voltage_v,
                charge_target_c: c.capacitance_f * c.target_voltage_v,
                max_current_a: c.max_current_a,
                max_discharge_w: c.max_power_w,
                max_charge_w: c.max_power_w,
                initial_energy_j: 0.0,
                discharged_j: 0.0,
                charged_j: 0.0,
                loss_j: 0.0,
                params: params.clone(),
            },
        };
        s.initial_energy_j = s.stored_energy_j();
        Ok(s)
    }

    /// Internal source voltage now, V: the battery's open-circuit voltage, or the capacitor's.
    pub fn emf_v(&self) -> f64 {
        self.emf_at(self.charge_c)
    }

    fn emf_at(&self, charge_c: f64) -> f64 {
        self.emf_at_zero_v + self.emf_slope_v_per_c * charge_c
    }

    /// State of charge, `q/q_rated` (-): the battery's SOC; for a supercapacitor `U/U_max`.
    pub fn soc(&self) -> f64 {
        self.charge_c / self.charge_rated_c
    }

    /// Charge now, C.
    pub fn charge_c(&self) -> f64 {
        self.charge_c
    }

    /// Energy stored now, `W(q) = U₀·q + ½·k·q²`, J (relative to q = 0).
    pub fn stored_energy_j(&self) -> f64 {
        let q = self.charge_c;
        self.emf_at_zero_v * q + 0.5 * self.emf_slope_v_per_c * q * q
    }

    /// Energy stored at construction, J.
    pub fn initial_energy_j(&self) -> f64 {
        self.initial_energy_j
    }

    /// `R' = R + k·h/2`, Ω: the resistance the terminal power sees over a step of `h`.
    fn effective_resistance_ohm(&self, h: f64) -> f64 {
        self.resistance_ohm + 0.5 * self.emf_slope_v_per_c * h
    }

    /// Terminal power at a held current over a step of `h`, `P = e₀·I − R'·I²`, W.
    fn power_at_current_w(&self, h: f64, current_a: f64) -> f64 {
        let e0 = self.emf_v();
        e0 * current_a - self.effective_resistance_ohm(h) * current_a * current_a
    }

    /// Largest power the storage can deliver to the link over a step of `dt_s`, W (≥ 0).
    pub fn max_discharge_power_w(&self, dt_s: f64) -> f64 {
        if !is_step(dt_s) {
            return 0.0;
        }
        let e0 = self.emf_v();
        let matched_a = e0 / (2.0 * self.effective_resistance_ohm(dt_s));
        let window_a = ((self.charge_c - self.charge_min_c) / dt_s).max(0.0);
        let current_a = self.max_current_a.min(window_a).min(matched_a).max(0.0);
        self.power_at_current_w(dt_s, current_a)
            .min(self.max_discharge_w)
            .max(0.0)
    }

    /// Largest power the storage can take from the link over a step of `dt_s`, W (≥ 0).
    pub fn max_charge_power_w(&self, dt_s: f64) -> f64 {
        if !is_step(dt_s) {
            return 0.0;
        }
        let window_a = ((self.charge_max_c - self.charge_c) / dt_s).max(0.0);
        let current_a = self.max_current_a.min(window_a);
        (-self.power_at_current_w(dt_s, -current_a))
            .min(self.max_charge_w)
            .max(0.0)
    }

    /// Power the storage would like to take to return to its target charge within
    /// `time_constant_s`, `e·(q* − q)/τ`, W (positive = wants charging, negative = has energy
    /// to spare).
    pub fn recharge_power_w(&self, time_constant_s: f64) -> f64 {
        self.emf_v() * (self.charge_target_c - self.charge_c) / time_constant_s
    }

    /// Advance `dt_s` (finite, > 0; otherwise nothing happens) delivering `power_w` to the link (W,
    /// positive = discharge; clamped to the step's limits, NaN → 0).
    pub fn step(&mut self, dt_s: f64, power_w: f64) -> StorageStep {
        if !is_step(dt_s) {
            return StorageStep::default();
        }
        let p_w = if power_w.is_nan() { 0.0 } else { power_w }.clamp(
            -self.max_charge_power_w(dt_s),
            self.max_discharge_power_w(dt_s),
        );
        let h = dt_s;
        let e0 = self.emf_v();
        let r_eff = self.effective_resistance_ohm(h);
        // I = 2P/(e₀ + √(e₀² − 4R'P)); the clamp keeps P ≤ e₀²/(4R').
        let disc = (e0 * e0 - 4.0 * r_eff * p_w).max(0.0);
        let i_a = 2.0 * p_w / (e0 + disc.sqrt());
        // The source's mean EMF over the step and the terminal power it gives, booked as is.
        let e_mid = e0 - 0.5 * self.emf_slope_v_per_c * i_a * h;
        let loss_w = self.resistance_ohm * i_a * i_a;
        let terminal_w = e_mid * i_a - loss_w;
        self.charge_c -= i_a * h;
        self.loss_j += loss_w * h;
        if terminal_w >= 0.0 {
            self.discharged_j += terminal_w * h;
        } else {
            self.charged_j += -terminal_w * h;
        }
        StorageStep {
            power_w: terminal_w,
            current_a: i_a,
            loss_w,
        }
    }

    /// Energy delivered to the link since construction, J.
    pub fn discharged_energy_j(&self) -> f64 {
        self.discharged_j
    }

    /// Energy taken from the link since construction, J.
    pub fn charged_energy_j(&self) -> f64 {
        self.charged_j
    }

    /// Resistive losses since construction, J.
    pub fn loss_energy_j(&self) -> f64 {
        self.loss_j
    }

    /// The parameters.
    pub fn params(&self) -> &StorageParams {
        &self.params
    }
}
