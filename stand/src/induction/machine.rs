//! The induction machine's electrical dynamics in the stationary (αβ) frame.
//!
//! States: stator current `i_s` and rotor flux `ψr` (complex space vectors). From the T-circuit
//! `ψs = Ls·is + Lm·ir`, `ψr = Lm·is + Lr·ir`, the stator equation `us = Rs·is + dψs/dt` and the
//! short-circuited rotor `0 = Rr·ir + dψr/dt − j·ωr·ψr` (ωr = p·ω_mech), eliminating `ir`:
//!
//! ```text
//! dψr/dt  = (Lm/τr)·is − (1/τr − j·ωr)·ψr                                  (rotor)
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
//!
//! # Pulses off
//!
//! After an overcurrent trip every transistor is off and only the freewheel diodes conduct
//! ([`Machine::step_pulses_off`]). A phase carrying current `i_x` then sits on the DC rail that
//! opposes it, `v_x = −(U_dc/2)·sign(i_x)`, so the stator sees `us = (2/3)·Σ v_x·a^x` (`a =
//! e^(j2π/3)`): the hexagon vertex opposite the current, `|us| = 2/3·U_dc`, or an edge midpoint,
//! `U_dc/√3`, while one phase carries none. Projected on the current, `σLs·d|is|/dt ≤ −U_dc/√3
//! + |e|` with the back-EMF `e = −(Lm/Lr)·(1/τr − j·ωr)·ψr`: the current decays to zero (the
//! magnetic energy of the leakage goes to the DC link) as long as `|e| < U_dc/√3`. At zero the
//! diodes block: `is = 0`, no torque, the terminals show `e`, and the rotor flux decays with τr.
//! They conduct again only if the back-EMF between two terminals exceeds `U_dc` (uncontrolled
//! rectification at high speed and flux); the bridge then clamps the terminals to the rails
//! and the current grows along `−e`, braking the rotor.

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

    /// Open-circuit stator voltage (back-EMF) at electrical rotor speed `omega_r_radps`,
    /// `e = −(Lm/Lr)·(1/τr − j·ωr)·ψr`, V: with `is = 0` held, `us = dψs/dt = e`.
    pub(crate) fn back_emf_v(&self, omega_r_radps: f64) -> Complex {
        -(Complex::new(self.inv_tau_r_per_s, -omega_r_radps) * self.psi_r_wb)
            .scale(self.lm_h / self.lr_h)
    }

    /// One step of `h_s` with every transistor off (see the module documentation, "Pulses
    /// off"), the DC link at `dc_link_v` and electrical rotor speed `omega_r_radps` held.
    /// Returns `(mean torque N·m, mean electrical power W, mean copper loss W, mean terminal
    /// voltage V)`; the power is what the diodes return to the DC link (≤ 0 while the current
    /// decays). The terminal voltage is what a voltage model must integrate.
    pub(crate) fn step_pulses_off(
        &mut self,
        h_s: f64,
        dc_link_v: f64,
        omega_r_radps: f64,
    ) -> (f64, f64, f64, Complex) {
        let is0 = self.is_a;
        let e_v = self.back_emf_v(omega_r_radps);
        let blocked = is0 == Complex::ZERO;
        if blocked && line_to_line_peak(e_v) <= dc_link_v {
            // Diodes blocked, stator open: dψr/dt = −(1/τr − j·ωr)·ψr (trapezoidal, as in
            // `step`); the terminals show ∫e dt = (Lm/Lr)·Δψr over the step.
            let loss0 = self.copper_loss_w();
            let psi0 = self.psi_r_wb;
            let a_half = Complex::new(-self.inv_tau_r_per_s, omega_r_radps).scale(0.5 * h_s);
            self.psi_r_wb = ((Complex::ONE + a_half) * psi0).div(Complex::ONE - a_half);
            let terminal_v = (self.psi_r_wb - psi0).scale(self.lm_h / (self.lr_h * h_s));
            return (0.0, 0.0, 0.5 * (loss0 + self.copper_loss_w()), terminal_v);
        }
        // Conducting: the diodes oppose the present current or, starting from zero in
        // uncontrolled rectification, the current the back-EMF drives (along −e).
        let direction = if blocked { -e_v } else { is0 };
        let us_v = diode_voltage_v(direction, dc_link_v);
        let t0 = self.torque_nm();
        let loss0 = self.copper_loss_w();
        let (torque_nm, p_el_w, loss_w) = self.step(h_s, us_v, omega_r_radps);
        // Held over a whole step, the diode voltage can carry the current through zero, which
        // the diodes do not allow: if the step reversed the current, or failed to reduce it
        // while the back-EMF stays inside the bridge, the current has reached zero within the
        // step and the diodes block. The step's means then take the current as falling
        // linearly to zero.
        let reversed = (self.is_a * is0.conj()).re <= 0.0;
        let not_decaying = self.is_a.abs() >= is0.abs();
        if !blocked && (reversed || (not_decaying && line_to_line_peak(e_v) <= dc_link_v)) {
            self.is_a = Complex::ZERO;
            let p_el_w = 1.5 * (us_v * is0.scale(0.5).conj()).re;
            return (0.5 * t0, p_el_w, 0.5 * (loss0 + self.copper_loss_w()), us_v);
        }
        (torque_nm, p_el_w, loss_w, us_v)
    }
}

/// `a = e^(j2π/3)`: phase b's axis (phase c's is `a² = conj(a)`).
const PHASE_B_AXIS: Complex = Complex::new(-0.5, 0.866_025_403_784_438_6);

/// Phase values `(x_a, x_b, x_c)` of an amplitude-invariant space vector `x`:
/// `x_k = Re(x·conj(a^k))`.
fn phase_values(x: Complex) -> [f64; 3] {
    [x.re, (x * PHASE_B_AXIS.conj()).re, (x * PHASE_B_AXIS).re]
}

/// Stator voltage of the bare diode bridge for phase currents along `is_a`, V:
/// `v_x = −(U_dc/2)·sign(i_x)` (0 for a phase with no current), `us = (2/3)·Σ v_x·a^x`.
pub(crate) fn diode_voltage_v(is_a: Complex, dc_link_v: f64) -> Complex {
    let sign = |x: f64| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    let [ia, ib, ic] = phase_values(is_a);
    let (va, vb, vc) = (
        -0.5 * dc_link_v * sign(ia),
        -0.5 * dc_link_v * sign(ib),
        -0.5 * dc_link_v * sign(ic),
    );
    (Complex::new(va, 0.0) + PHASE_B_AXIS.scale(vb) + PHASE_B_AXIS.conj().scale(vc))
        .scale(2.0 / 3.0)
}

/// Largest line-to-line value of the space vector `x` right now, `max_k x_k − min_k x_k`
/// (V for a voltage): the diode bridge conducts once that of the open-circuit voltage exceeds
/// `U_dc`.
fn line_to_line_peak(x: Complex) -> f64 {
    let [a, b, c] = phase_values(x);
    a.max(b).max(c) - a.min(b).min(c)
}

/// `1.5·p·(Lm/Lr)·Im(conj(ψ)·i)`, N·m.
pub(crate) fn torque_of(pole_pairs_f: f64, lm_over_lr: f64, is_a: Complex, psi_wb: Complex) -> f64 {
    1.5 * pole_pairs_f * lm_over_lr * (psi_wb.re * is_a.im - psi_wb.im * is_a.re)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::induction::InductionParams;

    const DC_LINK_V: f64 = 750.0;

    #[test]
    fn diode_voltage_opposes_the_current() {
        // Along phase a: a ≥ 0, b, c < 0 → the hexagon vertex −2/3·U_dc.
        let u = diode_voltage_v(Complex::new(100.0, 0.0), DC_LINK_V);
        assert!((u.re + 2.0 / 3.0 * DC_LINK_V).abs() < 1e-9 && u.im.abs() < 1e-9);
        // Perpendicular to phase a: phase a carries nothing, b and c conduct → −j·U_dc/√3.
        let u = diode_voltage_v(Complex::new(0.0, 100.0), DC_LINK_V);
        assert!(u.re.abs() < 1e-9 && (u.im + DC_LINK_V / 3f64.sqrt()).abs() < 1e-9);
        // Any direction: opposed within the sector's ±30°, i.e. Re(u·conj(î)) ≤ −U_dc/√3.
        for k in 0..360 {
            let i = Complex::new((k as f64).to_radians().cos(), (k as f64).to_radians().sin());
            let u = diode_voltage_v(i, DC_LINK_V);
            assert!((u * i.conj()).re <= -DC_LINK_V / 3f64.sqrt() + 1e-9, "{k}°");
        }
    }

    #[test]
    fn pulses_off_current_decays_to_zero_and_the_diodes_block() {
        // Standstill, no flux, 300 A: σLs·d|is|/dt ≤ −U_dc/√3, so it is gone within
        // σLs·300 A/(U_dc/√3) = 0.78 ms, plus one step.
        let p = InductionParams::thesis_170kw();
        let mut m = Machine::new(&p.machine);
        m.is_a = Complex::new(300.0, 120.0);
        let bound_s = m.sigma_ls_h * m.is_a.abs() / (DC_LINK_V / 3f64.sqrt());
        let h_s = 5e-5;
        let mut returned_j = 0.0;
        let mut t_zero_s = f64::INFINITY;
        for k in 0..200 {
            let before_a = m.is_a.abs();
            let (torque_nm, p_el_w, _, _) = m.step_pulses_off(h_s, DC_LINK_V, 0.0);
            returned_j -= p_el_w * h_s;
            assert!(
                m.is_a.abs() <= before_a,
                "the diodes only let the current fall"
            );
            if t_zero_s.is_finite() {
                assert_eq!(m.is_a, Complex::ZERO);
                assert_eq!(torque_nm, 0.0);
            } else if m.is_a == Complex::ZERO {
                t_zero_s = (k + 1) as f64 * h_s;
            }
        }
        assert!(t_zero_s <= bound_s + h_s, "{t_zero_s} s > {bound_s} s");
        // The leakage's magnetic energy went back to the DC link (less the copper losses).
        assert!(returned_j > 0.0);
    }

    #[test]
    fn uncontrolled_rectification_when_the_back_emf_exceeds_the_dc_link() {
        // Rated flux at 200 rad/s (2.2× base): |e| = (Lm/Lr)·ωr·ψr = 754 V, above the bridge's
        // 2/3·U_dc = 500 V in every direction: the diodes conduct with the pulses off, the
        // machine brakes and feeds the DC link.
        let p = InductionParams::thesis_170kw();
        let mut m = Machine::new(&p.machine);
        m.magnetise(1.3);
        m.is_a = Complex::ZERO;
        let omega_r_radps = 3.0 * 200.0;
        let mut energy_j = 0.0;
        for _ in 0..40 {
            let (torque_nm, p_el_w, _, _) = m.step_pulses_off(5e-5, DC_LINK_V, omega_r_radps);
            energy_j += p_el_w * 5e-5;
            assert!(torque_nm <= 0.0);
        }
        assert!(m.is_a.abs() > 10.0, "{}", m.is_a.abs());
        assert!(m.torque_nm() < 0.0 && energy_j < 0.0);
        // Below the DC link (half the flux) the stator stays open.
        let mut m = Machine::new(&p.machine);
        m.magnetise(0.65);
        m.is_a = Complex::ZERO;
        for _ in 0..40 {
            m.step_pulses_off(5e-5, DC_LINK_V, omega_r_radps);
            assert_eq!(m.is_a, Complex::ZERO);
        }
    }
}
