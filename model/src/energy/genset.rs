//! The diesel engine + generator set: the DC link's primary source.
//!
//! Why so simple: what the DC link and its power-flow controller need from the set is how much
//! electrical power it can deliver, how fast it follows a command, and what fuel that costs. A
//! turbocharged diesel takes about a second to take up load (turbo lag, governor), the generator
//! and rectifier follow within milliseconds, so the set is one first-order lag on the delivered
//! electrical power, `τ·dP/dt + P = P*`, with `0 ≤ P* ≤ P_max` (a diesel cannot take power back).
//! Fuel: a constant brake-specific fuel consumption `b` (g/kWh, at the engine shaft) and a
//! constant generator efficiency `η_g` (shaft → DC link, rectifier included):
//!
//! `P_fuel = P/(η_e·η_g)`, `η_e = 1/(b·LHV)` (b in kg/J), `ṁ_fuel = P_fuel/LHV`,
//!
//! with the lower heating value of diesel [`DIESEL_LOWER_HEATING_VALUE_J_PER_KG`]. A constant
//! `b` is the datasheet's figure at rated power; at part load a real engine burns relatively more
//! (its efficiency falls towards idle), so fuel at light load is underestimated — say so when a
//! cycle spends long at idle.
//!
//! Integration: the command is held over a step of length `h`; the lag's exact solution gives
//! the power at the end, `P₁ = P* + (P₀ − P*)·e^(−h/τ)`, and its exact mean over the step,
//! `P̄ = P* + (P₀ − P*)·(τ/h)·(1 − e^(−h/τ))`. `P̄·h` is then exactly the energy the
//! continuous lag delivers, and it is the power the DC link receives over the step, so the
//! energy books hold for any step length.

use crate::energy::is_step;
use crate::error::check;
use crate::{ModelError, Parameter};

/// Lower heating value of diesel fuel, J/kg (42.6 MJ/kg: EN 590 / ASTM D975 road diesel, the
/// usual figure for engine efficiency from a brake-specific fuel consumption).
pub const DIESEL_LOWER_HEATING_VALUE_J_PER_KG: f64 = 42.6e6;

/// Joules in one kilowatt-hour.
const J_PER_KWH: f64 = 3.6e6;

/// A diesel-generator set as seen from the DC link.
#[derive(Clone, Debug, PartialEq)]
pub struct GensetParams {
    /// Largest electrical power delivered to the DC link, W (> 0): the engine's rating ×
    /// `generator_efficiency`.
    pub max_power_w: f64,
    /// First-order time constant of the delivered power behind its command, s (≥ 0; 0 = none).
    pub time_constant_s: f64,
    /// Brake-specific fuel consumption of the engine, g/kWh (> 0), taken as constant.
    pub bsfc_g_per_kwh: f64,
    /// Generator + rectifier efficiency, engine shaft → DC link (0 < η ≤ 1).
    pub generator_efficiency: f64,
}

impl GensetParams {
    /// Engine efficiency from the fuel consumption, `η_e = 1/(b·LHV)` (-): 200 g/kWh → 0.4225.
    pub fn engine_efficiency(&self) -> f64 {
        let bsfc_kg_per_j = self.bsfc_g_per_kwh * 1e-3 / J_PER_KWH;
        1.0 / (bsfc_kg_per_j * DIESEL_LOWER_HEATING_VALUE_J_PER_KG)
    }

    /// Fuel → DC link efficiency `η_e·η_g` (-).
    pub fn efficiency(&self) -> f64 {
        self.engine_efficiency() * self.generator_efficiency
    }

    /// Fuel power (chemical, at the lower heating value) for an electrical output, W.
    pub fn fuel_power_w(&self, electrical_power_w: f64) -> f64 {
        electrical_power_w / self.efficiency()
    }

    pub(crate) fn validate(&self, path: &str) -> Result<(), ModelError> {
        let p = |f: &str| Parameter::top(format!("{path}.{f}"));
        check(
            &|| p("max_power_w"),
            self.max_power_w,
            "W",
            self.max_power_w > 0.0,
            "must be > 0",
        )?;
        check(
            &|| p("time_constant_s"),
            self.time_constant_s,
            "s",
            (0.0..=1e3).contains(&self.time_constant_s),
            "must be in [0, 1000]",
        )?;
        check(
            &|| p("bsfc_g_per_kwh"),
            self.bsfc_g_per_kwh,
            "g/kWh",
            // 84.5 g/kWh would be an engine of efficiency 1 at this heating value.
            self.bsfc_g_per_kwh > 100.0 && self.bsfc_g_per_kwh <= 1000.0,
            "must be in (100, 1000]: below ≈ 85 g/kWh the engine would exceed efficiency 1",
        )?;
        check(
            &|| p("generator_efficiency"),
            self.generator_efficiency,
            "-",
            self.generator_efficiency > 0.0 && self.generator_efficiency <= 1.0,
            "must be in (0, 1]",
        )
    }
}

/// What the set did over one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GensetStep {
    /// The command after clamping to `[0, P_max]`, W.
    pub command_w: f64,
    /// Mean electrical power delivered to the DC link over the step, W (≥ 0).
    pub mean_power_w: f64,
    /// Delivered power at the end of the step, W.
    pub power_w: f64,
    /// Mean fuel power over the step, W.
    pub fuel_power_w: f64,
}

/// The diesel-generator set's state and books.
#[derive(Clone, Debug)]
pub struct Genset {
    params: GensetParams,
    power_w: f64,
    output_energy_j: f64,
    fuel_energy_j: f64,
    fuel_mass_kg: f64,
}

impl Genset {
    /// A set delivering `initial_power_w` (clamped to `[0, P_max]`; NaN → 0).
    pub fn new(params: GensetParams, initial_power_w: f64) -> Result<Genset, ModelError> {
        params.validate("genset")?;
        let power_w = clamp_command(initial_power_w, params.max_power_w);
        Ok(Genset {
            params,
            power_w,
            output_energy_j: 0.0,
            fuel_energy_j: 0.0,
            fuel_mass_kg: 0.0,
        })
    }

    /// The mean power the set would deliver over a step of `dt_s` under `command_w` (held),
    /// W, without stepping: what a plan can count on.
    pub fn mean_power_w(&self, dt_s: f64, command_w: f64) -> f64 {
        let c = clamp_command(command_w, self.params.max_power_w);
        self.lag(dt_s, c).0
    }

    /// Advance `dt_s` (finite, > 0; otherwise nothing happens and the step reports zero power)
    /// holding `command_w` (clamped to `[0, P_max]`, NaN → 0).
    pub fn step(&mut self, dt_s: f64, command_w: f64) -> GensetStep {
        let c = clamp_command(command_w, self.params.max_power_w);
        if !is_step(dt_s) {
            return GensetStep {
                command_w: c,
                power_w: self.power_w,
                ..Default::default()
            };
        }
        let (mean_w, end_w) = self.lag(dt_s, c);
        let fuel_w = self.params.fuel_power_w(mean_w);
        self.power_w = end_w;
        self.output_energy_j += mean_w * dt_s;
        self.fuel_energy_j += fuel_w * dt_s;
        self.fuel_mass_kg += fuel_w * dt_s / DIESEL_LOWER_HEATING_VALUE_J_PER_KG;
        GensetStep {
            command_w: c,
            mean_power_w: mean_w,
            power_w: end_w,
            fuel_power_w: fuel_w,
        }
    }

    /// `(mean, end)` of the lag from the present power towards `c` over `h`.
    fn lag(&self, h: f64, c: f64) -> (f64, f64) {
        let tau = self.params.time_constant_s;
        if !is_step(h) {
            return (self.power_w, self.power_w);
        }
        if tau > 0.0 {
            // a = 1 − e^(−h/τ); P₁ = P₀ + a·(P* − P₀); P̄ = P* + (P₀ − P*)·a·τ/h.
            let a = -(-h / tau).exp_m1();
            let p0 = self.power_w;
            (c + (p0 - c) * a * tau / h, p0 + a * (c - p0))
        } else {
            (c, c)
        }
    }

    /// Electrical power delivered at the end of the last step, W.
    pub fn power_w(&self) -> f64 {
        self.power_w
    }

    /// Electrical energy delivered to the DC link since construction, J.
    pub fn output_energy_j(&self) -> f64 {
        self.output_energy_j
    }

    /// Fuel energy burnt since construction (at the lower heating value), J.
    pub fn fuel_energy_j(&self) -> f64 {
        self.fuel_energy_j
    }

    /// Fuel burnt since construction, kg.
    pub fn fuel_mass_kg(&self) -> f64 {
        self.fuel_mass_kg
    }

    /// The parameters.
    pub fn params(&self) -> &GensetParams {
        &self.params
    }
}

/// A power command clamped to `[0, max]`, NaN → 0.
fn clamp_command(command_w: f64, max_w: f64) -> f64 {
    if command_w.is_nan() {
        0.0
    } else {
        command_w.clamp(0.0, max_w)
    }
}
