//! The induction machine's electrical dynamics in the stationary (αβ) frame.
//!
//! States: stator current `i_s` and rotor flux `ψr` (complex space vectors). From the T-circuit
//! `ψs = Ls·is + Lm·ir`, `ψr = Lm·is + Lr·ir`, the stator equation `us = Rs·is + dψs/dt` and the
//! short-circuited rotor `0 = Rr·ir + dψr/dt − j·ωr·ψr` (ωr = p·ω_mech), eliminating `ir`:
//!
//! ```text
//! dψr/dt  = (Lm/τr)·is − (1/τr − j·ωr)·ψr                                  (rotor, PHYSICS §6)
//! σLs·dis/dt = us − Rs_eq·is + (Lm/Lr)·(1/τr − j·ωr)·ψr,  Rs_eq = Rs + (Lm/Lr)²·Rr
//! Te = 1.5·p·(Lm/Lr)·Im(conj(ψr)·is)       (= 1.5·p·(Lm/Lr)·ψr·i_sq in rotor-flux axes)
//! ```
//!
//! This is linear in the state for a speed held over the step: `ẋ = M(ωr)·x + b·us`. It is
//! integrated with the trapezoidal rule (`(I − h·M/2)·x₁ = (I + h·M/2)·x₀ + h·b·us`), a 2×2
//! complex solve: A-stable, second order, and it maps a pure rotation onto a pure rotation
//! (|e^(jωh)| = 1 is kept exactly), so no artificial flux growth or decay appears at high
//! stator frequency. The eigenvalues here are not stiff at 20 kHz (stator transient
//! `σLs/Rs_eq` ≈ 22 ms, rotor 0.7 s), but the rule costs nothing more than forward Euler.

use super::complex::Complex;
use super::params::InductionMachineParams;

/// Electrical state of the machine.
#[derive(Clone, Debug)]
pub(crate) struct Machine {
    pole_pairs_f: f64,
    rs_ohm: f64,
    rr_ohm: f64,
    lm_h: f64,
    lr_h: f64,
    ls_h: f64,
    sigma_ls_h: f64,
    rs_eq_ohm: f64,
    inv_tau_r_per_s: f64,
    pub(crate) is_a: Complex,
    pub(crate) psi_r_wb: Complex,
}

impl Machine {
    pub(crate) fn new(p: &InductionMachineParams) -> Machine {
        let lm = p.magnetising_inductance_h;
        let lr = p.rotor_inductance_h();
        let ls = p.stator_inductance_h();
        let sigma_ls = p.leakage_factor() * ls;
        let k = lm / lr;
        Machine {
            pole_pairs_f: p.pole_pairs as f64,
            rs_ohm: p.stator_resistance_ohm,
            rr_ohm: p.rotor_resistance_ohm,
            lm_h: lm,
            lr_h: lr,
            ls_h: ls,
            sigma_ls_h: sigma_ls,
            rs_eq_ohm: p.stator_resistance_ohm + k * k * p.rotor_resistance_ohm,
            inv_tau_r_per_s: p.rotor_resistance_ohm / lr,
            is_a: Complex::ZERO,
            psi_r_wb: Complex::ZERO,
        }
    }

    /// Steady no-load state (zero slip) with rotor flux `psi_wb` along α: `is = ψr/Lm`.
    pub(crate) fn magnetise(&mut self, psi_wb: f64) {
        self.psi_r_wb = Complex::new(psi_wb, 0.0);
        self.is_a = Complex::new(psi_wb / self.lm_h, 0.0);
    }

    /// Steady stator voltage for the present state at electrical rotor speed `omega_r_radps`
    /// and stator frequency `omega_e_radps` (used to initialise the inverter): with
    /// `dis/dt = jω_e·is` in the stator equation.
    pub(crate) fn steady_voltage_v(&self, omega_r_radps: f64, omega_e_radps: f64) -> Complex {
        let coupling =
            Complex::new(self.inv_tau_r_per_s, -omega_r_radps).scale(self.lm_h / self.lr_h);
        Complex::new(0.0, omega_e_radps).scale(self.sigma_ls_h) * self.is_a
            + self.is_a.scale(self.rs_eq_ohm)
            - coupling * self.psi_r_wb
    }

    /// Air-gap torque, N·m, positive forward.
    pub(crate) fn torque_nm(&self) -> f64 {
        torque_of(
            self.pole_pairs_f,
            self.lm_h / self.lr_h,
            self.is_a,
            self.psi_r_wb,
        )
    }

    /// Rotor current `ir = (ψr − Lm·is)/Lr`, A.
    fn rotor_current_a(&self) -> Complex {
        (self.psi_r_wb - self.is_a.scale(self.lm_h)).scale(1.0 / self.lr_h)
    }

    /// Copper losses `1.5·(Rs·|is|² + Rr·|ir|²)`, W.
    pub(crate) fn copper_loss_w(&self) -> f64 {
        1.5 * (self.rs_ohm * self.is_a.norm_sqr() + self.rr_ohm * self.rotor_current_a().norm_sqr())
    }

    /// Magnetic energy `1.5·½·Re(ψs·conj(is) + ψr·conj(ir))`, J.
    pub(crate) fn magnetic_energy_j(&self) -> f64 {
        let ir = self.rotor_current_a();
        let psi_s = self.is_a.scale(self.ls_h) + ir.scale(self.lm_h);
        0.75 * ((psi_s * self.is_a.conj()).re + (self.psi_r_wb * ir.conj()).re)
    }

    /// One trapezoidal step of length `h_s` with stator voltage `us_v` held and electrical rotor
    /// speed `omega_r_radps` held. Returns `(mean torque N·m, mean electrical power W, mean
    /// copper loss W)` over the step (trapezoidal averages of the end points, consistent with
    /// the integration rule).
    pub(crate) fn step(&mut self, h_s: f64, us_v: Complex, omega_r_radps: f64) -> (f64, f64, f64) {
        let t0 = self.torque_nm();
        let is0 = self.is_a;
        let loss0 = self.copper_loss_w();
        // M = [[m11, m12], [m21, m22]].
        let rot = Complex::new(self.inv_tau_r_per_s, -omega_r_radps); // 1/τr − j·ωr
        let m11 = -self.rs_eq_ohm / self.sigma_ls_h;
        let m12 = rot.scale(self.lm_h / (self.lr_h * self.sigma_ls_h));
        let m21 = self.lm_h * self.inv_tau_r_per_s;
        let m22 = -rot;
        let hh = 0.5 * h_s;
        // Right-hand side (I + h·M/2)·x₀ + h·b.
        let r1 = is0
            + (is0.scale(m11) + m12 * self.psi_r_wb).scale(hh)
            + us_v.scale(h_s / self.sigma_ls_h);
        let r2 = self.psi_r_wb + (is0.scale(m21) + m22 * self.psi_r_wb).scale(hh);
        // (I − h·M/2) = [[a11, a12], [a21, a22]]; Cramer's rule.
        let a11 = Complex::new(1.0 - hh * m11, 0.0);
        let a12 = -m12.scale(hh);
        let a21 = Complex::new(-hh * m21, 0.0);
        let a22 = Complex::ONE - m22.scale(hh);
        let det = a11 * a22 - a12 * a21;
        self.is_a = (r1 * a22 - a12 * r2).div(det);
        self.psi_r_wb = (a11 * r2 - a21 * r1).div(det);
        let t1 = self.torque_nm();
        let is_mean = (is0 + self.is_a).scale(0.5);
        let p_el = 1.5 * (us_v * is_mean.conj()).re;
        (0.5 * (t0 + t1), p_el, 0.5 * (loss0 + self.copper_loss_w()))
    }
}

/// `1.5·p·(Lm/Lr)·Im(conj(ψ)·i)`, N·m.
pub(crate) fn torque_of(pole_pairs_f: f64, lm_over_lr: f64, is_a: Complex, psi_wb: Complex) -> f64 {
    1.5 * pole_pairs_f * lm_over_lr * (psi_wb.re * is_a.im - psi_wb.im * is_a.re)
}
