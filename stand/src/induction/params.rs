//! Parameters of the induction power unit: the machine, its field-oriented controller, the
//! optional MRAS speed observer, and the controller's parameter errors.
//!
//! The machine data are those of the thesis (Table 3.3). Everything the thesis does not give
//! (magnetising inductance, DC link, current limit, controller tuning) is a parameter with a
//! default whose reasoning is written next to it.

use crate::error::StandError;

/// Largest electrical integration step accepted, s (the brief and the stator transient need
/// ≥ 10 kHz).
pub const MAX_ELECTRICAL_STEP_S: f64 = 1e-4;

/// The induction machine itself (the "true" plant). Equivalent circuit in the Γ-free (T) form:
/// `Ls = Lm + Lσs`, `Lr = Lm + Lσr`; all quantities per phase, space vectors
/// amplitude-invariant (peak phase values).
#[derive(Clone, Debug, PartialEq)]
pub struct InductionMachineParams {
    /// Pole pairs `p` (-); electrical speed = `p` × mechanical speed.
    pub pole_pairs: u32,
    /// Stator resistance per phase `Rs`, Ω (> 0).
    pub stator_resistance_ohm: f64,
    /// Rotor resistance per phase referred to the stator `Rr`, Ω (> 0).
    pub rotor_resistance_ohm: f64,
    /// Stator leakage inductance `Lσs`, H (> 0).
    pub stator_leakage_inductance_h: f64,
    /// Rotor leakage inductance `Lσr` referred to the stator, H (> 0).
    pub rotor_leakage_inductance_h: f64,
    /// Magnetising inductance `Lm`, H (> 0). Not given by the thesis; see
    /// [`InductionParams::thesis_170kw`].
    pub magnetising_inductance_h: f64,
    /// Rated (nameplate) mechanical power, W (> 0). Informative; the torque envelope lives in
    /// [`crate::PowerUnitParams`].
    pub rated_power_w: f64,
    /// Rated line-to-line RMS voltage, V (> 0). Informative (the DC link limits the voltage).
    pub rated_line_voltage_v: f64,
    /// Rated stator frequency, Hz (> 0). Informative.
    pub rated_frequency_hz: f64,
}

impl InductionMachineParams {
    /// Stator self-inductance `Ls = Lm + Lσs`, H.
    pub fn stator_inductance_h(&self) -> f64 {
        self.magnetising_inductance_h + self.stator_leakage_inductance_h
    }

    /// Rotor self-inductance `Lr = Lm + Lσr`, H.
    pub fn rotor_inductance_h(&self) -> f64 {
        self.magnetising_inductance_h + self.rotor_leakage_inductance_h
    }

    /// Total leakage factor `σ = 1 − Lm²/(Ls·Lr)` (-).
    pub fn leakage_factor(&self) -> f64 {
        let lm = self.magnetising_inductance_h;
        1.0 - lm * lm / (self.stator_inductance_h() * self.rotor_inductance_h())
    }

    /// Rotor time constant `τr = Lr/Rr`, s.
    pub fn rotor_time_constant_s(&self) -> f64 {
        self.rotor_inductance_h() / self.rotor_resistance_ohm
    }

    /// Synchronous mechanical speed at the rated frequency, `2π·f/p`, rad/s.
    pub fn synchronous_speed_radps(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.rated_frequency_hz / self.pole_pairs as f64
    }

    /// Torque per ampere of `i_sq` and weber of rotor flux, `1.5·p·Lm/Lr`, N·m/(A·Wb)
    /// (`Te = 1.5·p·(Lm/Lr)·ψr·i_sq`; docs/physics.md, "Induction machine").
    pub fn torque_constant_nm_per_a_wb(&self) -> f64 {
        1.5 * self.pole_pairs as f64 * self.magnetising_inductance_h / self.rotor_inductance_h()
    }
}

/// Rotor-flux-oriented controller and inverter.
#[derive(Clone, Debug, PartialEq)]
pub struct InductionControlParams {
    /// DC-link voltage, V (> 0). The inverter's largest stator voltage vector (linear space-
    /// vector modulation) is `U_dc/√3` (peak phase voltage).
    pub dc_link_voltage_v: f64,
    /// Stator current magnitude limit (peak phase current), A (> 0). `|i_s*| ≤ I_max`; the
    /// flux-producing `i_sd*` has priority, `i_sq*` gets `√(I_max² − i_sd*²)`.
    pub current_limit_a: f64,
    /// Hardware overcurrent trip level of the inverter, A (peak phase current `|i_s|`, >
    /// `current_limit_a`). The controller only limits the current *reference*; when the
    /// measured `|i_s|` exceeds this level the inverter switches every transistor off ("pulses
    /// off"; checked every electrical step, so at most one step late), the current decays
    /// through the freewheel diodes into the DC link, the torque falls to zero, and the fault
    /// is latched ([`crate::pu_fault::OVERCURRENT_TRIP`] in
    /// [`crate::StandMeasurement::pu_fault_bits`]) until [`crate::Stand::reset_pu_faults`].
    pub overcurrent_trip_a: f64,
    /// Rotor flux reference below the field-weakening speed, Wb (> 0, peak).
    pub rated_rotor_flux_wb: f64,
    /// Smallest rotor flux reference in deep field weakening, Wb (> 0, < rated). Keeps the
    /// torque-to-current division and the flux orientation well defined.
    pub min_rotor_flux_wb: f64,
    /// Mechanical speed above which the flux reference falls as `1/|ω|`, rad/s (> 0).
    pub field_weakening_speed_radps: f64,
    /// Share of `U_dc/√3` the voltage-feedback field weakening aims for (0 < m < 1): the rest
    /// is headroom for the current controllers' transients.
    pub voltage_margin: f64,
    /// Gain of the voltage-feedback field weakening, Wb/s per unit of excess voltage
    /// (`(|u*| − m·U_max)/U_max`), ≥ 0. Slower than the flux loop so the loops do not fight.
    pub field_weakening_gain_wb_per_s: f64,
    /// Closed-loop bandwidth of the d/q current PI controllers, rad/s (> 0). Internal-model
    /// tuning: `Kp = ω_c·σLs`, `Ki = ω_c·Rs_eq` with `Rs_eq = Rs + (Lm/Lr)²·Rr`, so that with
    /// the decoupling feed-forward each axis is the first-order `ω_c/(s + ω_c)`.
    pub current_bandwidth_radps: f64,
    /// Closed-loop time constant of the rotor flux, s (> 0). Without control the flux follows
    /// `i_sd` with `τr` (0.7 s for the thesis machine); the P flux regulator
    /// `i_sd* = ψ*/Lm + (τr/Lm)·(ψ* − ψ̂)/τ_ψ` makes it `(1/τr + 1/τ_ψ)⁻¹`.
    pub flux_time_constant_s: f64,
}

/// MRAS speed observer (Schauder): reference = voltage model, adjustable = current model.
#[derive(Clone, Debug, PartialEq)]
pub struct MrasParams {
    /// Proportional gain of the adaptation PI, electrical rad/s per unit of normalised error
    /// `ε/(|ψv|·|ψ̂i|)` (= sine of the angle between the two flux estimates), ≥ 0.
    pub adaptation_kp_radps: f64,
    /// Integral gain of the adaptation PI, electrical rad/s² per unit error (> 0).
    pub adaptation_ki_radps2: f64,
    /// Proportional gain of the stabilising feedback around the voltage model's integrator,
    /// rad/s (≥ 0). The integrator becomes `s/(s² + k_p·s + k_i)`: a pure `1/s` well above
    /// `k_p`, but zero gain at DC, so sensor offsets and the initial-condition error no longer
    /// drift. The adjustable model passes through the same filter, so its phase error ≈ `k_p/ω_e`
    /// cancels; near zero speed, though, little signal is left to compare.
    pub integrator_kp_radps: f64,
    /// Integral gain of the stabilising feedback, rad²/s² (≥ 0).
    pub integrator_ki_radps2: f64,
}

impl MrasParams {
    /// Default tuning.
    ///
    /// - Adaptation: the angle between the two fluxes obeys `δ̇ ≈ ω_r − ω̂_r` (the adjustable
    ///   model rotates at ω̂), so the loop is `s² + Kp·s + Ki` on the normalised error; a double
    ///   pole at 100 rad/s gives `Kp = 200 rad/s`, `Ki = 10⁴ rad/s²` — fast against the
    ///   mechanics (the dyno loop is 50 rad/s), slow against the 20 kHz sampling.
    /// - Stabilised integrator: `k_p = 10 rad/s`, `k_i = 25 rad²/s²` (double pole at 5 rad/s):
    ///   offsets and start-up transients decay in ≈ 1 s. Its phase error (0.07 rad at half rated
    ///   speed) does not bias the estimate because the adjustable model is filtered the same
    ///   way; but below ω_e ≈ 5 rad/s (≈ 2 % of rated speed) the filter removes most of the
    ///   signal both models are compared on.
    pub fn default_tuning() -> MrasParams {
        MrasParams {
            adaptation_kp_radps: 200.0,
            adaptation_ki_radps2: 1e4,
            integrator_kp_radps: 10.0,
            integrator_ki_radps2: 25.0,
        }
    }
}

/// Where the controller takes its rotor speed from.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedFeedback {
    /// An ideal encoder on the rotor.
    Encoder,
    /// Sensorless: the MRAS estimate replaces the encoder in the controller (thesis §1.5).
    Mras(MrasParams),
    /// The controller uses the encoder; an MRAS runs alongside for diagnostics only, so its
    /// estimation error can be studied without it acting back on the field orientation.
    EncoderWithMrasMonitor(MrasParams),
}

impl SpeedFeedback {
    /// The MRAS parameters if an observer runs.
    pub fn mras(&self) -> Option<&MrasParams> {
        match self {
            SpeedFeedback::Encoder => None,
            SpeedFeedback::Mras(m) | SpeedFeedback::EncoderWithMrasMonitor(m) => Some(m),
        }
    }
}

/// The controller's and observer's knowledge of the machine, as factors on the true values
/// (1 = exact). E.g. `rotor_resistance_factor = 0.5` means the controller believes `Rr` is half
/// the real one — a hot rotor at twice its cold resistance.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterEstimates {
    /// Controller's `Rs` / true `Rs` (> 0).
    pub stator_resistance_factor: f64,
    /// Controller's `Rr` / true `Rr` (> 0).
    pub rotor_resistance_factor: f64,
    /// Controller's `Lm` / true `Lm` (> 0).
    pub magnetising_inductance_factor: f64,
}

impl ParameterEstimates {
    /// The controller knows the machine exactly.
    pub fn exact() -> ParameterEstimates {
        ParameterEstimates {
            stator_resistance_factor: 1.0,
            rotor_resistance_factor: 1.0,
            magnetising_inductance_factor: 1.0,
        }
    }
}

/// Everything about the induction power unit.
#[derive(Clone, Debug, PartialEq)]
pub struct InductionParams {
    /// The true machine (the simulated plant).
    pub machine: InductionMachineParams,
    /// Controller and inverter.
    pub control: InductionControlParams,
    /// Speed source of the controller (encoder, or MRAS).
    pub speed_feedback: SpeedFeedback,
    /// What the controller and the observer believe the machine parameters are.
    pub estimates: ParameterEstimates,
    /// Largest electrical step, s (> 0, ≤ [`MAX_ELECTRICAL_STEP_S`]). Each stand sub-step is
    /// divided into `ceil(sub_step/electrical_step_max_s)` equal electrical steps; the
    /// controller samples and updates once per electrical step (one step of computation delay,
    /// as a real inverter applies the voltage computed from sample k during period k+1).
    pub electrical_step_max_s: f64,
}

impl InductionParams {
    /// The thesis's traction induction motor (Table 3.3) under rotor-flux-oriented control with
    /// an encoder.
    ///
    /// Machine: 170 kW, 530 V, 3 pole pairs, 43 Hz (860 rpm synchronous), Rs = 0.030854 Ω,
    /// Rr = 0.0222 Ω, Lσs = 0.000616 H, Lσr = 0.000527 H (leakages). Derived with the default
    /// Lm: Ls = 15.616 mH, Lr = 15.527 mH, σ = 0.072, σLs = 1.125 mH, τr = 0.699 s.
    ///
    /// Choices (not in the thesis):
    /// - `Lm = 15 mH` (11–20 mH is plausible for 530 V line-to-line). With the rated flux below,
    ///   the no-load current is 87 A peak (62 A rms), ≈ 27 % of the rated current — typical of
    ///   a 6-pole machine of this size.
    /// - `U_dc = 750 V` (≈ √2·530 V, a rectified 530 V supply): `U_max = U_dc/√3 = 433 V` peak
    ///   phase = exactly the rated 530 V line-to-line. The rated point then has to fit inside it.
    /// - `ψr,rated = 1.30 Wb`: at base speed (90.06 rad/s) and rated torque (1888 N·m) the
    ///   steady stator voltage is 396 V = 0.915·U_max and the current 345 A peak (244 A rms;
    ///   170 kW/(√3·530 V) at cos φ·η ≈ 0.78 would be 238 A rms). 1.36 Wb would use the whole
    ///   0.95·U_max margin at the rated point.
    /// - `I_max = 450 A` peak (1.3× rated): covers the rated point and constant power up to
    ///   twice base speed (400 A needed at 180 rad/s, see the field-weakening test).
    /// - Overcurrent trip at 675 A peak = 1.5·I_max (≈ 2× the rated current): above the current
    ///   loop's excursions in normal operation and under moderate parameter errors (measured up
    ///   to 1.36·I_max over 60 000 random runs with the Rs and Rr estimates off by ×0.5…×2: the
    ///   feed-forward's error, which the slow integrators remove only in ≈ 3·T_i), while a
    ///   controller that has lost its field orientation — generating with an Rr estimate at half
    ///   the hot rotor's — trips it within a quarter of a second.
    /// - Field weakening from 90.06 rad/s (the envelope's base speed) with `1/ω` plus
    ///   voltage feedback at 0.95·U_max, 2 Wb/s per unit excess.
    /// - Current loops 1500 rad/s (≈ 240 Hz, 0.67 ms): torque settles in a few ms, still 13×
    ///   below the 20 kHz sampling. Flux loop 50 ms.
    /// - 20 kHz electrical step: two per 10 kHz stand sub-step; ω_e·h ≤ 0.03 rad at the
    ///   maximum speed.
    pub fn thesis_170kw() -> InductionParams {
        InductionParams {
            machine: InductionMachineParams {
                pole_pairs: 3,
                stator_resistance_ohm: 0.030854,
                rotor_resistance_ohm: 0.0222,
                stator_leakage_inductance_h: 0.000616,
                rotor_leakage_inductance_h: 0.000527,
                magnetising_inductance_h: 0.015,
                rated_power_w: 170e3,
                rated_line_voltage_v: 530.0,
                rated_frequency_hz: 43.0,
            },
            control: InductionControlParams {
                dc_link_voltage_v: 750.0,
                current_limit_a: 450.0,
                overcurrent_trip_a: 675.0,
                rated_rotor_flux_wb: 1.30,
                min_rotor_flux_wb: 0.2,
                field_weakening_speed_radps: 2.0 * std::f64::consts::PI * 43.0 / 3.0,
                voltage_margin: 0.95,
                field_weakening_gain_wb_per_s: 2.0,
                current_bandwidth_radps: 1500.0,
                flux_time_constant_s: 0.05,
            },
            speed_feedback: SpeedFeedback::Encoder,
            estimates: ParameterEstimates::exact(),
            electrical_step_max_s: 5e-5,
        }
    }

    /// [`Self::thesis_170kw`] with the MRAS observer replacing the encoder (thesis §1.5).
    pub fn thesis_170kw_sensorless() -> InductionParams {
        InductionParams {
            speed_feedback: SpeedFeedback::Mras(MrasParams::default_tuning()),
            ..InductionParams::thesis_170kw()
        }
    }

    /// Largest stator voltage vector magnitude, `U_dc/√3`, V (peak phase).
    pub fn voltage_limit_v(&self) -> f64 {
        self.control.dc_link_voltage_v / 3f64.sqrt()
    }

    /// The machine as the controller and observer believe it to be (true values × factors).
    pub fn estimated_machine(&self) -> InductionMachineParams {
        let e = &self.estimates;
        InductionMachineParams {
            stator_resistance_ohm: self.machine.stator_resistance_ohm * e.stator_resistance_factor,
            rotor_resistance_ohm: self.machine.rotor_resistance_ohm * e.rotor_resistance_factor,
            magnetising_inductance_h: self.machine.magnetising_inductance_h
                * e.magnetising_inductance_factor,
            ..self.machine.clone()
        }
    }

    /// Check every parameter. Names are paths inside [`crate::StandParams`].
    pub fn validate(&self) -> Result<(), StandError> {
        let m = &self.machine;
        let c = &self.control;
        if m.pole_pairs == 0 || m.pole_pairs > 64 {
            return Err(StandError::invalid(
                "power_unit_model.induction.machine.pole_pairs",
                m.pole_pairs as f64,
                "-",
                "must be between 1 and 64",
            ));
        }
        use crate::params::positive as pos;
        pos(
            "power_unit_model.induction.machine.stator_resistance_ohm",
            m.stator_resistance_ohm,
            "Ω",
        )?;
        pos(
            "power_unit_model.induction.machine.rotor_resistance_ohm",
            m.rotor_resistance_ohm,
            "Ω",
        )?;
        pos(
            "power_unit_model.induction.machine.stator_leakage_inductance_h",
            m.stator_leakage_inductance_h,
            "H",
        )?;
        pos(
            "power_unit_model.induction.machine.rotor_leakage_inductance_h",
            m.rotor_leakage_inductance_h,
            "H",
        )?;
        pos(
            "power_unit_model.induction.machine.magnetising_inductance_h",
            m.magnetising_inductance_h,
            "H",
        )?;
        pos(
            "power_unit_model.induction.machine.rated_power_w",
            m.rated_power_w,
            "W",
        )?;
        pos(
            "power_unit_model.induction.machine.rated_line_voltage_v",
            m.rated_line_voltage_v,
            "V",
        )?;
        pos(
            "power_unit_model.induction.machine.rated_frequency_hz",
            m.rated_frequency_hz,
            "Hz",
        )?;
        pos(
            "power_unit_model.induction.control.dc_link_voltage_v",
            c.dc_link_voltage_v,
            "V",
        )?;
        pos(
            "power_unit_model.induction.control.current_limit_a",
            c.current_limit_a,
            "A",
        )?;
        if !(c.overcurrent_trip_a.is_finite() && c.overcurrent_trip_a > c.current_limit_a) {
            return Err(StandError::invalid(
                "power_unit_model.induction.control.overcurrent_trip_a",
                c.overcurrent_trip_a,
                "A",
                "must be finite and above current_limit_a: the trip protects the inverter from \
                 currents the controller failed to limit",
            ));
        }
        pos(
            "power_unit_model.induction.control.rated_rotor_flux_wb",
            c.rated_rotor_flux_wb,
            "Wb",
        )?;
        pos(
            "power_unit_model.induction.control.min_rotor_flux_wb",
            c.min_rotor_flux_wb,
            "Wb",
        )?;
        if c.min_rotor_flux_wb >= c.rated_rotor_flux_wb {
            return Err(StandError::invalid(
                "power_unit_model.induction.control.min_rotor_flux_wb",
                c.min_rotor_flux_wb,
                "Wb",
                "must be below rated_rotor_flux_wb",
            ));
        }
        let id_rated_a = c.rated_rotor_flux_wb / m.magnetising_inductance_h;
        if id_rated_a >= 0.95 * c.current_limit_a {
            return Err(StandError::invalid(
                "power_unit_model.induction.control.current_limit_a",
                c.current_limit_a,
                "A",
                format!(
                    "must exceed the magnetising current ψr/Lm = {id_rated_a:.1} A by > 5 %, \
                     or no current is left for torque"
                ),
            ));
        }
        pos(
            "power_unit_model.induction.control.field_weakening_speed_radps",
            c.field_weakening_speed_radps,
            "rad/s",
        )?;
        if !(c.voltage_margin > 0.0 && c.voltage_margin < 1.0) {
            return Err(StandError::invalid(
                "power_unit_model.induction.control.voltage_margin",
                c.voltage_margin,
                "-",
                "must be in (0, 1): the current loops need voltage headroom",
            ));
        }
        crate::params::non_negative(
            "power_unit_model.induction.control.field_weakening_gain_wb_per_s",
            c.field_weakening_gain_wb_per_s,
            "Wb/s",
        )?;
        pos(
            "power_unit_model.induction.control.current_bandwidth_radps",
            c.current_bandwidth_radps,
            "rad/s",
        )?;
        pos(
            "power_unit_model.induction.control.flux_time_constant_s",
            c.flux_time_constant_s,
            "s",
        )?;
        let h = self.electrical_step_max_s;
        if !(h.is_finite() && h > 0.0 && h <= MAX_ELECTRICAL_STEP_S) {
            return Err(StandError::invalid(
                "power_unit_model.induction.electrical_step_max_s",
                h,
                "s",
                format!("must be in (0, {MAX_ELECTRICAL_STEP_S}] s (≥ 10 kHz)"),
            ));
        }
        // Discrete current loop: with one step of delay the IMC loop stays well damped for
        // ω_c·h ≤ 0.2 (phase lost to the delay ω_c·h rad at crossover ≤ 11°).
        if c.current_bandwidth_radps * h > 0.2 {
            return Err(StandError::invalid(
                "power_unit_model.induction.control.current_bandwidth_radps",
                c.current_bandwidth_radps,
                "rad/s",
                format!(
                    "current_bandwidth · electrical_step = {:.3} > 0.2: the sampled current loop \
                     with its one-step delay would ring; reduce the bandwidth or the step",
                    c.current_bandwidth_radps * h
                ),
            ));
        }
        let e = &self.estimates;
        for (name, v) in [
            (
                "power_unit_model.induction.estimates.stator_resistance_factor",
                e.stator_resistance_factor,
            ),
            (
                "power_unit_model.induction.estimates.rotor_resistance_factor",
                e.rotor_resistance_factor,
            ),
            (
                "power_unit_model.induction.estimates.magnetising_inductance_factor",
                e.magnetising_inductance_factor,
            ),
        ] {
            if !(v.is_finite() && (0.1..=10.0).contains(&v)) {
                return Err(StandError::invalid(
                    name,
                    v,
                    "-",
                    "must be in [0.1, 10]: a factor on the true machine parameter",
                ));
            }
        }
        if let Some(o) = self.speed_feedback.mras() {
            crate::params::non_negative(
                "power_unit_model.induction.speed_feedback.adaptation_kp_radps",
                o.adaptation_kp_radps,
                "rad/s",
            )?;
            pos(
                "power_unit_model.induction.speed_feedback.adaptation_ki_radps2",
                o.adaptation_ki_radps2,
                "rad/s²",
            )?;
            crate::params::non_negative(
                "power_unit_model.induction.speed_feedback.integrator_kp_radps",
                o.integrator_kp_radps,
                "rad/s",
            )?;
            crate::params::non_negative(
                "power_unit_model.induction.speed_feedback.integrator_ki_radps2",
                o.integrator_ki_radps2,
                "rad²/s²",
            )?;
            if o.adaptation_kp_radps * h > 0.5 {
                return Err(StandError::invalid(
                    "power_unit_model.induction.speed_feedback.adaptation_kp_radps",
                    o.adaptation_kp_radps,
                    "rad/s",
                    "adaptation_kp · electrical_step must be ≤ 0.5 for the sampled loop",
                ));
            }
        }
        Ok(())
    }
}
