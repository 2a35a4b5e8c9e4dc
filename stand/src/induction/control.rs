//! Rotor-flux-oriented (field-oriented) control: current-model flux observer, flux and field
//! weakening, torque → `i_sq*`, synchronous-frame current PI controllers with decoupling, and
//! the inverter's voltage limit.
//!
//! Everything here uses the controller's *estimates* of the machine parameters
//! ([`super::InductionParams::estimated_machine`]), never the plant's, so parameter errors act
//! as they would on a real drive.
//!
//! Rotor-flux frame (d along ψr, rotating at ω_e = ω_r + ω_slip), from the stator equation of
//! [`super::machine`] with `ψr = ψd` real:
//!
//! ```text
//! σLs·di_d/dt = u_d − Rs_eq·i_d + (Lm/(Lr·τr))·ψd + ω_e·σLs·i_q
//! σLs·di_q/dt = u_q − Rs_eq·i_q − (Lm/Lr)·ω_r·ψd − ω_e·σLs·i_d
//! τr·dψd/dt + ψd = Lm·i_d,   ω_slip = Lm·i_q/(τr·ψd),   Te = 1.5·p·(Lm/Lr)·ψd·i_q
//! ```
//!
//! The feed-forward `u_d,ff = Rs_eq·i_d* − (Lm/(Lr·τr))·ψd − ω_e·σLs·i_q`,
//! `u_q,ff = Rs_eq·i_q* + (Lm/Lr)·ω_r·ψd + ω_e·σLs·i_d` leaves `σLs·di/dt = Kp·e + Ki·∫e −
//! Rs_eq·e` per axis. With `Kp = ω_c·σLs` the loop is first order at `≈ ω_c` and, for an exact
//! model, already has no steady error; the integrator only removes model errors, with integral
//! time [`CURRENT_INTEGRAL_TIME_S`]. Its zero `−Ki/(Kp + Rs_eq)` then sits almost on the slow
//! closed-loop pole, so the slow residue of a reference step is ≈ 0.2 %.
//!
//! Why not the textbook internal-model PI (`Ki = ω_c·Rs_eq`, no resistive feed-forward)? A
//! torque step at speed saturates the voltage for a few steps; the integrator then misses the
//! resistive drop it should have accumulated and recovers it only with the cancelled plant pole
//! `σLs/Rs_eq` ≈ 22 ms — a 1–3 % torque tail for tens of ms (measured).

use super::complex::Complex;
use super::params::InductionParams;

/// Integral time of the current PI controllers, s: `Ki = (Kp + Rs_eq)/T_i`. Slow on purpose
/// (see the module documentation): the feed-forward carries the model, the integrator only its
/// errors (a wrong `Rs` estimate is corrected in ≈ 3·T_i).
pub const CURRENT_INTEGRAL_TIME_S: f64 = 0.2;

/// Controller state.
#[derive(Clone, Debug)]
pub(crate) struct Controller {
    pole_pairs_f: f64,
    lm_h: f64,
    lr_h: f64,
    sigma_ls_h: f64,
    inv_tau_r_per_s: f64,
    torque_constant: f64,
    kp_v_per_a: f64,
    ki_v_per_as: f64,
    rs_eq_ohm: f64,
    voltage_limit_v: f64,
    current_limit_a: f64,
    rated_flux_wb: f64,
    min_flux_wb: f64,
    fw_speed_radps: f64,
    voltage_margin: f64,
    fw_gain_wb_per_s: f64,
    flux_time_constant_s: f64,

    /// Current-model rotor flux estimate in αβ, Wb: the field orientation.
    pub(crate) psi_hat_wb: Complex,
    orientation: Complex,
    is_prev_a: Complex,
    /// False until the first sample: the flux model integrates the interval *between* two
    /// samples, and before the first one there is none (integrating it would put the estimate
    /// one step of rotation ahead of the plant).
    has_previous_sample: bool,
    integral_d_v: f64,
    integral_q_v: f64,
    /// Flux reduction demanded by the voltage feedback, Wb (≥ 0).
    fw_reduction_wb: f64,

    // Last values, for diagnostics.
    pub(crate) i_dq_a: Complex,
    pub(crate) i_dq_ref_a: Complex,
    pub(crate) flux_ref_wb: f64,
    pub(crate) u_demand_v: f64,
}

/// Trapezoidal (Tustin) step of the current model `dψ/dt = (Lm/τr)·is − (1/τr − j·ωr)·ψ` with
/// `is_mean_a` and `omega_r_radps` held: `ψ₁ = ((1 + a·h/2)·ψ₀ + h·(Lm/τr)·is)/(1 − a·h/2)`,
/// `a = −1/τr + j·ωr`. |(1 + a·h/2)/(1 − a·h/2)| = |e^(a·h)| up to O(h³): no spurious growth.
pub(crate) fn current_model_step(
    psi_wb: Complex,
    is_mean_a: Complex,
    omega_r_radps: f64,
    h_s: f64,
    lm_h: f64,
    inv_tau_r_per_s: f64,
) -> Complex {
    let a_half = Complex::new(-inv_tau_r_per_s, omega_r_radps).scale(0.5 * h_s);
    let num = (Complex::ONE + a_half) * psi_wb + is_mean_a.scale(h_s * lm_h * inv_tau_r_per_s);
    num.div(Complex::ONE - a_half)
}

/// The realisable voltage closest to the demand `u_demand_v` inside the inverter's circle
/// `|u| ≤ u_max_v`: the demand itself, or `u_max·u*/|u*|` (its direction kept), V.
///
/// Why the direction and not "d axis first, q gets what is left": the plant is
/// `σLs·di/dt = u − (voltage that holds the present current)` with the same scalar gain on both
/// axes, so the voltage nearest to the demand gives the current change nearest to the one the
/// PI asked for. A d-first limiter can be far from it: the d demand holds the decoupling term
/// `−ω_e·σLs·i_q`, which grows with the *measured* `|i_q|`. Generating near the voltage limit
/// (`i_q < 0`, high speed), a larger `|i_q|` takes more of the voltage for d, leaves less for q,
/// and the back-EMF `(Lm/Lr)·ω_r·ψ` the q voltage must oppose then drives `|i_q|` further up:
/// the saturated q loop has a negative effective resistance `≈ Rs_eq − ω_e·σLs·u_d/u_q` and the
/// current runs away (measured: 1090 A against a 450 A limit, regen at 2.1× base speed).
pub(crate) fn limit_voltage(u_demand_v: Complex, u_max_v: f64) -> Complex {
    let magnitude_v = u_demand_v.abs();
    if magnitude_v > u_max_v {
        u_demand_v.scale(u_max_v / magnitude_v)
    } else {
        u_demand_v
    }
}

impl Controller {
    pub(crate) fn new(p: &InductionParams) -> Controller {
        let m = p.estimated_machine();
        let lm = m.magnetising_inductance_h;
        let lr = m.rotor_inductance_h();
        let k = lm / lr;
        let sigma_ls = m.leakage_factor() * m.stator_inductance_h();
        let rs_eq = m.stator_resistance_ohm + k * k * m.rotor_resistance_ohm;
        let c = &p.control;
        Controller {
            pole_pairs_f: m.pole_pairs as f64,
            lm_h: lm,
            lr_h: lr,
            sigma_ls_h: sigma_ls,
            inv_tau_r_per_s: m.rotor_resistance_ohm / lr,
            torque_constant: m.torque_constant_nm_per_a_wb(),
            kp_v_per_a: c.current_bandwidth_radps * sigma_ls,
            ki_v_per_as: (c.current_bandwidth_radps * sigma_ls + rs_eq) / CURRENT_INTEGRAL_TIME_S,
            rs_eq_ohm: rs_eq,
            voltage_limit_v: p.voltage_limit_v(),
            current_limit_a: c.current_limit_a,
            rated_flux_wb: c.rated_rotor_flux_wb,
            min_flux_wb: c.min_rotor_flux_wb,
            fw_speed_radps: c.field_weakening_speed_radps,
            voltage_margin: c.voltage_margin,
            fw_gain_wb_per_s: c.field_weakening_gain_wb_per_s,
            flux_time_constant_s: c.flux_time_constant_s,
            psi_hat_wb: Complex::ZERO,
            orientation: Complex::ONE,
            is_prev_a: Complex::ZERO,
            has_previous_sample: false,
            integral_d_v: 0.0,
            integral_q_v: 0.0,
            fw_reduction_wb: 0.0,
            i_dq_a: Complex::ZERO,
            i_dq_ref_a: Complex::ZERO,
            flux_ref_wb: 0.0,
            u_demand_v: 0.0,
        }
    }

    /// Flux schedule: rated below the field-weakening speed, `∝ 1/|ω|` above, Wb.
    pub(crate) fn scheduled_flux_wb(&self, speed_radps: f64) -> f64 {
        let w = speed_radps.abs();
        if w <= self.fw_speed_radps {
            self.rated_flux_wb
        } else {
            (self.rated_flux_wb * self.fw_speed_radps / w).max(self.min_flux_wb)
        }
    }

    /// Start in the steady no-load state the machine was put in: flux estimate equal to the
    /// true flux (along α), stator current `is`, d integrator holding the resistive drop.
    pub(crate) fn initialise(&mut self, psi_wb: Complex, is_a: Complex) {
        self.psi_hat_wb = psi_wb;
        self.orientation = psi_wb.unit_or(Complex::ONE);
        self.is_prev_a = is_a;
        let i_dq = is_a * self.orientation.conj();
        // The feed-forward is the whole steady model: nothing for the integrators to hold.
        self.integral_d_v = 0.0;
        self.integral_q_v = 0.0;
        self.i_dq_a = i_dq;
        self.i_dq_ref_a = i_dq;
        self.flux_ref_wb = psi_wb.abs();
    }

    /// Current-model flux over the period that ended with the sample `is_a` (trapezoidal mean
    /// of the current), and the field orientation from it.
    fn update_flux_model(&mut self, h_s: f64, is_a: Complex, omega_r_radps: f64) {
        if self.has_previous_sample {
            let is_mean = (self.is_prev_a + is_a).scale(0.5);
            self.psi_hat_wb = current_model_step(
                self.psi_hat_wb,
                is_mean,
                omega_r_radps,
                h_s,
                self.lm_h,
                self.inv_tau_r_per_s,
            );
        }
        self.has_previous_sample = true;
        self.is_prev_a = is_a;
        self.orientation = self.psi_hat_wb.unit_or(self.orientation);
    }

    /// One period of `h_s` with the pulses off (after an overcurrent trip): the flux model keeps
    /// following the sampled current `is_a` and the speed `speed_radps` (mechanical), so the
    /// drive knows its flux when the pulses come back; the current loops and the field
    /// weakening are reset, so nothing winds up while the inverter applies nothing.
    pub(crate) fn coast(&mut self, h_s: f64, is_a: Complex, speed_radps: f64) {
        self.update_flux_model(h_s, is_a, self.pole_pairs_f * speed_radps);
        self.integral_d_v = 0.0;
        self.integral_q_v = 0.0;
        self.fw_reduction_wb = 0.0;
        self.i_dq_a = is_a * self.orientation.conj();
        self.i_dq_ref_a = Complex::ZERO;
        self.flux_ref_wb = 0.0;
        self.u_demand_v = 0.0;
    }

    /// One control period of `h_s`: sample `is_a`, speed `speed_radps` (mechanical, from the
    /// encoder or the observer), torque request `torque_request_nm`; return the stator voltage
    /// (αβ) to apply during the *next* period, already rotated by the stator-frequency advance
    /// of 1.5 periods (mean position of that period) to compensate the computation delay.
    pub(crate) fn step(
        &mut self,
        h_s: f64,
        is_a: Complex,
        speed_radps: f64,
        torque_request_nm: f64,
    ) -> Complex {
        let omega_r_radps = self.pole_pairs_f * speed_radps;
        // 1. Current-model flux over the last period.
        self.update_flux_model(h_s, is_a, omega_r_radps);
        let psi_d_wb = self.psi_hat_wb.abs().max(self.min_flux_wb);
        let i_dq = is_a * self.orientation.conj();

        // 2. Flux reference: schedule minus the voltage-feedback reduction.
        let scheduled_wb = self.scheduled_flux_wb(speed_radps);
        let flux_ref_wb = (scheduled_wb - self.fw_reduction_wb).max(self.min_flux_wb);

        // 3. Current references. P flux regulator: τr·dψ/dt + ψ = Lm·i_d with
        //    i_d* = ψ*/Lm + (τr/Lm)·(ψ* − ψ̂)/τ_ψ gives dψ/dt = (ψ* − ψ)·(1/τr + 1/τ_ψ).
        let tau_r_s = 1.0 / self.inv_tau_r_per_s;
        let id_ref_a = (flux_ref_wb / self.lm_h
            + tau_r_s / self.lm_h * (flux_ref_wb - psi_d_wb) / self.flux_time_constant_s)
            .clamp(0.0, 0.95 * self.current_limit_a);
        let iq_max_a = (self.current_limit_a * self.current_limit_a - id_ref_a * id_ref_a).sqrt();
        let iq_ref_a = if torque_request_nm.is_finite() {
            (torque_request_nm / (self.torque_constant * psi_d_wb)).clamp(-iq_max_a, iq_max_a)
        } else {
            0.0
        };

        // 4. Current PI with decoupling feed-forward in the rotor-flux frame.
        let omega_slip_radps = self.lm_h * i_dq.im * self.inv_tau_r_per_s / psi_d_wb;
        let omega_e_radps = omega_r_radps + omega_slip_radps;
        let k = self.lm_h / self.lr_h;
        let ud_ff = self.rs_eq_ohm * id_ref_a
            - k * self.inv_tau_r_per_s * psi_d_wb
            - omega_e_radps * self.sigma_ls_h * i_dq.im;
        let uq_ff = self.rs_eq_ohm * iq_ref_a
            + k * omega_r_radps * psi_d_wb
            + omega_e_radps * self.sigma_ls_h * i_dq.re;
        let ed_a = id_ref_a - i_dq.re;
        let eq_a = iq_ref_a - i_dq.im;
        let ud_v = ud_ff + self.kp_v_per_a * ed_a + self.integral_d_v;
        let uq_v = uq_ff + self.kp_v_per_a * eq_a + self.integral_q_v;

        // 5. Voltage limit U_dc/√3: the demand is scaled back onto the circle, keeping its
        //    direction (see `limit_voltage`).
        let u_max = self.voltage_limit_v;
        let u_sat = limit_voltage(Complex::new(ud_v, uq_v), u_max);
        let (ud_sat, uq_sat) = (u_sat.re, u_sat.im);
        // Anti-windup by conditional integration: while an axis is saturated, its integrator
        // does not integrate an error that pushes further into the limit. (Back-calculation
        // would drive the integrator *against* the error whenever the proportional part alone
        // exceeds the limit — a large torque step at speed — and the integrator then needs
        // ≈ σLs/Rs_eq = 22 ms to recover: a slow torque tail.)
        if ud_sat == ud_v || ed_a * (ud_v - ud_sat) < 0.0 {
            self.integral_d_v += h_s * self.ki_v_per_as * ed_a;
        }
        if uq_sat == uq_v || eq_a * (uq_v - uq_sat) < 0.0 {
            self.integral_q_v += h_s * self.ki_v_per_as * eq_a;
        }
        self.integral_d_v = self.integral_d_v.clamp(-u_max, u_max);
        self.integral_q_v = self.integral_q_v.clamp(-u_max, u_max);

        // 6. Voltage-feedback field weakening on the unsaturated demand: raise the flux
        //    reduction while |u*| > m·U_max, lower it (to 0) when there is headroom.
        let u_demand_v = (ud_v * ud_v + uq_v * uq_v).sqrt();
        let excess = (u_demand_v - self.voltage_margin * u_max) / u_max;
        let max_reduction_wb = (scheduled_wb - self.min_flux_wb).max(0.0);
        self.fw_reduction_wb = (self.fw_reduction_wb + h_s * self.fw_gain_wb_per_s * excess)
            .clamp(0.0, max_reduction_wb);

        self.i_dq_a = i_dq;
        self.i_dq_ref_a = Complex::new(id_ref_a, iq_ref_a);
        self.flux_ref_wb = flux_ref_wb;
        self.u_demand_v = u_demand_v;

        // 7. Back to αβ, advanced by ω_e·1.5·h (Cayley rotation: unit modulus, angle
        //    2·atan(x/2) = x − x³/12, ≤ 1e-5 rad off at the maximum speed).
        let x = 1.5 * h_s * omega_e_radps;
        let advance = Complex::new(1.0, 0.5 * x).div(Complex::new(1.0, -0.5 * x));
        Complex::new(ud_sat, uq_sat) * self.orientation * advance
    }
}
