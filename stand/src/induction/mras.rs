//! MRAS speed observer (Schauder; thesis eq. 1.2–1.5).
//!
//! - Reference (voltage) model, stationary frame:
//!   `ψs = ∫(us − Rs·is)dt`, `ψr,v = (Lr/Lm)·(ψs − σLs·is)` — the thesis's
//!   `(Lr/Lm)·∫(us − Rs·is − σLs·dis/dt)dt`, with the derivative taken out of the integral so no
//!   current is differentiated. The pure integrator is replaced by a PI-stabilised one,
//!   `dψs/dt = e − k_p·ψs − x`, `dx/dt = k_i·ψs`, i.e. `ψs = s·e/(s² + k_p·s + k_i)`: no DC gain,
//!   so offsets and start-up errors do not drift.
//! - Adjustable (current) model: `dψ̂r/dt = (Lm/τr)·is − (1/τr − j·ω̂)·ψ̂r` (Tustin, as the
//!   controller's).
//! - Both fluxes pass through the *same* stabilising filter before they are compared: the
//!   reference model's integrator is `F(s)/s` with `F = s²/(s² + k_p·s + k_i)`, so the current
//!   model's flux is passed through `F` as well (as Schauder filtered both models). For a correct
//!   model the two filtered fluxes are then equal at every frequency, and the filter's phase
//!   error (≈ `k_p/ω_e`) and its slow start-up transients (double pole at `√k_i`) do not bias
//!   the speed estimate. Both filters are the same discrete stabilised integrator, fed with the
//!   increment of their signal each step (`h·(us − Rs·is) − σLs·Δis`, scaled by `Lr/Lm`, and
//!   `Δψ̂r`), so even the discretisation is identical.
//! - Error `ε = Im(ψr,v·conj(ψ̂r))` on the filtered fluxes, normalised by `|ψr,v|·|ψ̂r|` (the sine of the angle between
//!   them) so the adaptation gain does not change with the flux level in field weakening;
//!   `ω̂ = (Kp + Ki/s)·ε` (electrical), anti-windup by clamping to the speed limit.
//!
//! Only `Rs` and the inductances enter the voltage model; `Rr` enters only the current model,
//! through the slip. Hence (the thesis's findings): an `Rr` error shifts ω̂ by the slip error
//! `ω_slip·ΔRr/Rr` only, an `Rs` error corrupts the integrated flux by `ΔRs·is/ω_e` — large at low
//! stator frequency — and near zero speed the stabilised integrator's phase error `≈ k_p/ω_e`
//! and the vanishing back-EMF leave nothing to estimate from.

use super::complex::Complex;
use super::control::current_model_step;
use super::params::{InductionParams, MrasParams};

/// `y = F(s)/s · (increments)`: `dy/dt = e − k_p·y − x`, `dx/dt = k_i·y`, stepped with
/// semi-implicit Euler (y first, then x with the new y: the oscillator part neither gains nor
/// loses energy, so no numerical drift).
#[derive(Clone, Debug)]
struct StabilisedIntegrator {
    y: Complex,
    x: Complex,
}

impl StabilisedIntegrator {
    /// Steady state for a signal of value `y0` rotating at `omega_radps` (x = k_i·y/(jω)); with
    /// |ω| ≤ 1 rad/s there is no meaningful rotation and x starts at 0.
    fn steady(y0: Complex, omega_radps: f64, gains: &MrasParams) -> StabilisedIntegrator {
        let x = if omega_radps.abs() > 1.0 {
            y0.scale(gains.integrator_ki_radps2)
                .div(Complex::new(0.0, omega_radps))
        } else {
            Complex::ZERO
        };
        StabilisedIntegrator { y: y0, x }
    }

    fn step(&mut self, increment: Complex, h_s: f64, gains: &MrasParams) {
        self.y += increment - (self.y.scale(gains.integrator_kp_radps) + self.x).scale(h_s);
        self.x += self.y.scale(h_s * gains.integrator_ki_radps2);
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Mras {
    gains: MrasParams,
    pole_pairs_f: f64,
    rs_ohm: f64,
    lm_h: f64,
    lr_h: f64,
    sigma_ls_h: f64,
    inv_tau_r_per_s: f64,
    omega_limit_radps: f64,

    /// Reference model output, filtered: `F·ψr,v`, Wb.
    reference: StabilisedIntegrator,
    /// Adjustable model, unfiltered (it is a stable model), Wb.
    pub(crate) psi_r_current_wb: Complex,
    /// Adjustable model output, filtered: `F·ψ̂r`, Wb.
    adjustable: StabilisedIntegrator,
    is_prev_a: Complex,
    /// False until the first sample (see the controller's flag of the same name).
    has_previous_sample: bool,
    integral_radps: f64,
    /// Estimated electrical rotor speed, rad/s.
    pub(crate) omega_hat_radps: f64,
}

impl Mras {
    /// `speed_limit_radps`: mechanical speed the estimate is clamped to (both signs).
    pub(crate) fn new(p: &InductionParams, gains: &MrasParams, speed_limit_radps: f64) -> Mras {
        let m = p.estimated_machine();
        Mras {
            gains: gains.clone(),
            pole_pairs_f: m.pole_pairs as f64,
            rs_ohm: m.stator_resistance_ohm,
            lm_h: m.magnetising_inductance_h,
            lr_h: m.rotor_inductance_h(),
            sigma_ls_h: m.leakage_factor() * m.stator_inductance_h(),
            inv_tau_r_per_s: m.rotor_resistance_ohm / m.rotor_inductance_h(),
            omega_limit_radps: m.pole_pairs as f64 * speed_limit_radps,
            reference: StabilisedIntegrator {
                y: Complex::ZERO,
                x: Complex::ZERO,
            },
            psi_r_current_wb: Complex::ZERO,
            adjustable: StabilisedIntegrator {
                y: Complex::ZERO,
                x: Complex::ZERO,
            },
            is_prev_a: Complex::ZERO,
            has_previous_sample: false,
            integral_radps: 0.0,
            omega_hat_radps: 0.0,
        }
    }

    /// Steady no-load start at mechanical speed `speed_radps` with rotor flux `psi_r_wb` and
    /// stator current `is_a` (zero slip, so `ψs = Ls·is` and ω_e = ω_r).
    pub(crate) fn initialise(&mut self, psi_r_wb: Complex, is_a: Complex, speed_radps: f64) {
        let omega_r = (self.pole_pairs_f * speed_radps)
            .clamp(-self.omega_limit_radps, self.omega_limit_radps);
        self.reference = StabilisedIntegrator::steady(psi_r_wb, omega_r, &self.gains);
        self.adjustable = self.reference.clone();
        self.psi_r_current_wb = psi_r_wb;
        self.is_prev_a = is_a;
        self.integral_radps = omega_r;
        self.omega_hat_radps = omega_r;
    }

    /// The two filtered fluxes being compared (reference, adjustable), Wb.
    pub(crate) fn compared_fluxes_wb(&self) -> (Complex, Complex) {
        (self.reference.y, self.adjustable.y)
    }

    /// Estimated mechanical speed, rad/s.
    pub(crate) fn speed_estimate_radps(&self) -> f64 {
        self.omega_hat_radps / self.pole_pairs_f
    }

    /// One sample: `is_a` now, `us_v` the voltage applied over the period that just ended.
    pub(crate) fn step(&mut self, h_s: f64, is_a: Complex, us_v: Complex) {
        if !self.has_previous_sample {
            self.has_previous_sample = true;
            self.is_prev_a = is_a;
            return;
        }
        let is_mean = (self.is_prev_a + is_a).scale(0.5);
        // Reference model increment: (Lr/Lm)·(h·(us − Rs·is) − σLs·Δis).
        let reference_increment = ((us_v - is_mean.scale(self.rs_ohm)).scale(h_s)
            - (is_a - self.is_prev_a).scale(self.sigma_ls_h))
        .scale(self.lr_h / self.lm_h);
        self.reference.step(reference_increment, h_s, &self.gains);
        // Adjustable model with the present estimate, and its filtered copy.
        let previous = self.psi_r_current_wb;
        self.psi_r_current_wb = current_model_step(
            self.psi_r_current_wb,
            is_mean,
            self.omega_hat_radps,
            h_s,
            self.lm_h,
            self.inv_tau_r_per_s,
        );
        self.adjustable
            .step(self.psi_r_current_wb - previous, h_s, &self.gains);
        self.is_prev_a = is_a;
        // Normalised error: sine of the angle by which the voltage-model flux leads.
        let v = self.reference.y;
        let c = self.adjustable.y;
        let cross = v.im * c.re - v.re * c.im; // Im(v·conj(c))
        let norm = v.abs() * c.abs();
        let epsilon = if norm > 1e-9 { cross / norm } else { 0.0 };
        let lim = self.omega_limit_radps;
        self.integral_radps = (self.integral_radps
            + h_s * self.gains.adaptation_ki_radps2 * epsilon)
            .clamp(-lim, lim);
        self.omega_hat_radps =
            (self.gains.adaptation_kp_radps * epsilon + self.integral_radps).clamp(-lim, lim);
    }
}
