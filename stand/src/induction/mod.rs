//! The `induction` power-unit model: a dq induction machine under rotor-flux-oriented control,
//! with an optional MRAS speed observer, stepping at its own electrical rate inside each stand
//! sub-step.
//!
//! How the pieces fit (per electrical step `h_e`, 20 kHz by default):
//! 1. the observer (if any) samples the stator current and the voltage applied over the last
//!    step and updates its speed estimate ([`mras`]);
//! 2. the controller samples the current and the speed (encoder or estimate), maps the torque
//!    request to `i_sq*`, sets `i_sd*` from the flux schedule and field weakening, and computes
//!    the voltage for the *next* step ([`control`]);
//! 3. the machine integrates its currents and fluxes over the step with the voltage computed one
//!    step earlier ([`machine`]);
//! 4. the inverter's overcurrent protection compares `|is|` with
//!    [`InductionControlParams::overcurrent_trip_a`]: above it, the pulses are off from the next
//!    step on — the controller only coasts (its flux model follows the measured current), the
//!    machine sees the freewheel diodes, whose terminal voltage the observer integrates — until
//!    the fault is reset.
//!
//! The mechanical speed is held over a stand sub-step (the mechanics are integrated by
//! [`crate::Stand`] with the sub-step's mean air-gap torque). Electrical energy, copper losses and
//! the magnetic energy are booked so the power balance can be checked.

mod complex;
mod control;
mod machine;
mod mras;
pub mod params;

use complex::Complex;
use control::Controller;
use machine::Machine;
use mras::Mras;
pub use params::{
    InductionControlParams, InductionMachineParams, InductionParams, MrasParams,
    ParameterEstimates, SpeedFeedback,
};

/// A snapshot of the induction unit's internals, for tests, logging and diagnosis.
///
/// Currents and voltages are peak phase values (amplitude-invariant space vectors); `d`/`q` are
/// in the controller's (estimated) rotor-flux frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InductionDiagnostics {
    /// Measured stator current, d axis (flux-producing), A.
    pub stator_current_d_a: f64,
    /// Measured stator current, q axis (torque-producing), A.
    pub stator_current_q_a: f64,
    /// d-axis current reference, A.
    pub stator_current_d_ref_a: f64,
    /// q-axis current reference, A.
    pub stator_current_q_ref_a: f64,
    /// Stator current magnitude `|is|`, A.
    pub stator_current_a: f64,
    /// Largest `|is|` at the end of any electrical step since construction, A (what the
    /// overcurrent comparator has seen at its worst).
    pub stator_current_peak_a: f64,
    /// Magnitude of the voltage applied in the last step, V.
    pub stator_voltage_v: f64,
    /// Magnitude of the controllers' unsaturated voltage demand, V (above
    /// [`Self::voltage_limit_v`] when the inverter saturates).
    pub voltage_demand_v: f64,
    /// The inverter's voltage limit `U_dc/√3`, V.
    pub voltage_limit_v: f64,
    /// True rotor flux magnitude in the plant, Wb.
    pub rotor_flux_wb: f64,
    /// The controller's rotor flux estimate (current model), Wb.
    pub rotor_flux_estimate_wb: f64,
    /// Rotor flux reference after field weakening, Wb.
    pub rotor_flux_ref_wb: f64,
    /// Angle by which the true rotor flux leads the controller's estimate, rad (0 = perfect
    /// field orientation).
    pub orientation_error_rad: f64,
    /// The speed the controller uses, rad/s (mechanical): the encoder, or the MRAS estimate.
    pub controller_speed_radps: f64,
    /// The MRAS speed estimate, rad/s (mechanical), if an observer runs.
    pub speed_estimate_radps: Option<f64>,
    /// Angle between the MRAS voltage-model and current-model rotor fluxes, rad.
    pub mras_flux_angle_rad: Option<f64>,
    /// Air-gap torque at the end of the last step, N·m.
    pub air_gap_torque_nm: f64,
    /// `∫ 1.5·Re(us·conj(is)) dt`, J: net electrical energy into the machine (signed).
    pub electrical_energy_j: f64,
    /// `∫ Te·ω dt`, J: net mechanical energy out of the machine (signed, speed held per step).
    pub mechanical_energy_j: f64,
    /// `∫ 1.5·(Rs·|is|² + Rr·|ir|²) dt`, J: copper losses.
    pub copper_loss_j: f64,
    /// Magnetic energy stored in the machine now, J.
    pub magnetic_energy_j: f64,
    /// Electrical steps taken since construction.
    pub electrical_steps: u64,
    /// False while the inverter's pulses are off after an overcurrent trip (the stator sees
    /// only the freewheel diodes; see [`InductionControlParams::overcurrent_trip_a`]).
    pub pulses_enabled: bool,
    /// Overcurrent trips since construction.
    pub overcurrent_trips: u64,
}

/// The induction power unit: plant, controller and optional observer. Fixed-size state; no
/// allocation after construction.
#[derive(Clone, Debug)]
pub(crate) struct InductionDrive {
    machine: Machine,
    controller: Controller,
    mras: Option<Mras>,
    sensorless: bool,
    pole_pairs_f: f64,
    electrical_step_max_s: f64,
    voltage_limit_v: f64,
    dc_link_voltage_v: f64,
    overcurrent_trip_a: f64,
    /// False from the step after an overcurrent trip until [`Self::reset_faults`].
    pulses_enabled: bool,
    /// Latched [`crate::pu_fault`] bits.
    fault_bits: u64,
    overcurrent_trips: u64,
    stator_current_peak_a: f64,
    /// Stator voltage over the last step, V: the inverter's, or the diodes' with pulses off.
    us_applied_v: Complex,
    /// True rotor flux at the controller's last sample (its estimate refers to that instant).
    psi_at_sample_wb: Complex,
    controller_speed_radps: f64,
    electrical_energy_j: f64,
    mechanical_energy_j: f64,
    copper_loss_j: f64,
    electrical_drawn_j: f64,
    electrical_returned_j: f64,
    /// Net electrical energy of the last [`Self::step`], J (`∫ P_el dt` over that sub-step).
    last_step_electrical_j: f64,
    electrical_steps: u64,
}

impl InductionDrive {
    /// A drive in steady no-load state at `speed_radps` (mechanical), magnetised to the flux
    /// the schedule asks for at that speed. `speed_limit_radps` bounds the observer's estimate.
    pub(crate) fn new(
        p: &InductionParams,
        speed_radps: f64,
        speed_limit_radps: f64,
    ) -> InductionDrive {
        let mut machine = Machine::new(&p.machine);
        let mut controller = Controller::new(p);
        let psi0_wb = controller.scheduled_flux_wb(speed_radps);
        machine.magnetise(psi0_wb);
        controller.initialise(machine.psi_r_wb, machine.is_a);
        let mras = p.speed_feedback.mras().map(|g| {
            let mut o = Mras::new(p, g, speed_limit_radps);
            o.initialise(machine.psi_r_wb, machine.is_a, speed_radps);
            o
        });
        let pole_pairs_f = p.machine.pole_pairs as f64;
        let omega_r = pole_pairs_f * speed_radps;
        let us_applied_v = machine.steady_voltage_v(omega_r, omega_r);
        let stator_current_peak_a = machine.is_a.abs();
        InductionDrive {
            machine,
            controller,
            mras,
            sensorless: matches!(p.speed_feedback, SpeedFeedback::Mras(_)),
            pole_pairs_f,
            electrical_step_max_s: p.electrical_step_max_s,
            voltage_limit_v: p.voltage_limit_v(),
            dc_link_voltage_v: p.control.dc_link_voltage_v,
            overcurrent_trip_a: p.control.overcurrent_trip_a,
            pulses_enabled: true,
            fault_bits: 0,
            overcurrent_trips: 0,
            stator_current_peak_a,
            us_applied_v,
            psi_at_sample_wb: Complex::ZERO,
            controller_speed_radps: speed_radps,
            electrical_energy_j: 0.0,
            mechanical_energy_j: 0.0,
            copper_loss_j: 0.0,
            electrical_drawn_j: 0.0,
            electrical_returned_j: 0.0,
            last_step_electrical_j: 0.0,
            electrical_steps: 0,
        }
    }

    /// The speed the controller will use, given the encoder reading, rad/s: the encoder, or the
    /// MRAS estimate when sensorless. The torque request is taken through the speed
    /// characteristic at this speed (the inverter knows no other).
    pub(crate) fn controller_speed_radps(&self, encoder_radps: f64) -> f64 {
        match (&self.mras, self.sensorless) {
            (Some(o), true) => o.speed_estimate_radps(),
            _ => encoder_radps,
        }
    }

    /// Advance `h_s` (one stand sub-step) at mechanical speed `speed_radps` (held), tracking
    /// `torque_request_nm`. Returns the mean air-gap torque over the sub-step, N·m.
    pub(crate) fn step(&mut self, h_s: f64, torque_request_nm: f64, speed_radps: f64) -> f64 {
        let n = ((h_s / self.electrical_step_max_s) * (1.0 - 1e-9))
            .ceil()
            .max(1.0) as u64;
        let he = h_s / n as f64;
        let omega_r_radps = self.pole_pairs_f * speed_radps;
        let mut torque_sum_nm = 0.0;
        let mut electrical_j = 0.0;
        for _ in 0..n {
            let is_a = self.machine.is_a;
            self.psi_at_sample_wb = self.machine.psi_r_wb;
            if let Some(o) = self.mras.as_mut() {
                o.step(he, is_a, self.us_applied_v);
            }
            self.controller_speed_radps = self.controller_speed_radps(speed_radps);
            let (torque_nm, p_el_w, loss_w) = if self.pulses_enabled {
                let us_next =
                    self.controller
                        .step(he, is_a, self.controller_speed_radps, torque_request_nm);
                let out = self.machine.step(he, self.us_applied_v, omega_r_radps);
                self.us_applied_v = us_next;
                let current_a = self.machine.is_a.abs();
                self.stator_current_peak_a = self.stator_current_peak_a.max(current_a);
                if current_a > self.overcurrent_trip_a {
                    self.trip_overcurrent();
                }
                out
            } else {
                self.controller.coast(he, is_a, self.controller_speed_radps);
                let (torque_nm, p_el_w, loss_w, terminal_v) =
                    self.machine
                        .step_pulses_off(he, self.dc_link_voltage_v, omega_r_radps);
                self.us_applied_v = terminal_v;
                self.stator_current_peak_a =
                    self.stator_current_peak_a.max(self.machine.is_a.abs());
                (torque_nm, p_el_w, loss_w)
            };
            torque_sum_nm += torque_nm;
            self.electrical_energy_j += p_el_w * he;
            electrical_j += p_el_w * he;
            self.electrical_drawn_j += p_el_w.max(0.0) * he;
            self.electrical_returned_j += (-p_el_w).max(0.0) * he;
            self.mechanical_energy_j += torque_nm * speed_radps * he;
            self.copper_loss_j += loss_w * he;
        }
        self.electrical_steps += n;
        self.last_step_electrical_j = electrical_j;
        torque_sum_nm / n as f64
    }

    /// The overcurrent comparator fired: pulses off from the next step on (the voltage the
    /// controller computed for it is never applied), fault latched.
    fn trip_overcurrent(&mut self) {
        self.pulses_enabled = false;
        self.fault_bits |= crate::pu_fault::OVERCURRENT_TRIP;
        self.overcurrent_trips += 1;
    }

    /// Latched [`crate::pu_fault`] bits (0 = no fault).
    pub(crate) fn fault_bits(&self) -> u64 {
        self.fault_bits
    }

    /// Fault reset (acknowledge): clear the latched faults and enable the pulses again. The
    /// controller restarts from its coasted flux estimate with empty integrators; for one step
    /// the machine still sees the voltage of the last pulses-off step (the diodes', or the
    /// back-EMF once the current is zero), so a restart from zero current is bumpless.
    pub(crate) fn reset_faults(&mut self) {
        self.fault_bits = 0;
        self.pulses_enabled = true;
    }

    /// Electrical energy drawn from the DC link while motoring, `∫ max(0, P_el) dt`, J.
    pub(crate) fn electrical_drawn_j(&self) -> f64 {
        self.electrical_drawn_j
    }

    /// Electrical energy returned to the DC link, `∫ max(0, −P_el) dt`, J.
    pub(crate) fn electrical_returned_j(&self) -> f64 {
        self.electrical_returned_j
    }

    /// Net electrical energy into the machine over the last [`Self::step`], J (negative when
    /// it generated).
    pub(crate) fn last_step_electrical_j(&self) -> f64 {
        self.last_step_electrical_j
    }

    /// Copper losses since construction, `∫ 1.5·(Rs·|is|² + Rr·|ir|²) dt`, J.
    pub(crate) fn copper_loss_j(&self) -> f64 {
        self.copper_loss_j
    }

    /// Magnetic energy stored in the machine now, J.
    pub(crate) fn magnetic_energy_j(&self) -> f64 {
        self.machine.magnetic_energy_j()
    }

    /// Present air-gap torque, N·m.
    pub(crate) fn torque_nm(&self) -> f64 {
        self.machine.torque_nm()
    }

    pub(crate) fn diagnostics(&self) -> InductionDiagnostics {
        let c = &self.controller;
        let psi = self.machine.psi_r_wb;
        let rel = self.psi_at_sample_wb * c.psi_hat_wb.conj();
        InductionDiagnostics {
            stator_current_d_a: c.i_dq_a.re,
            stator_current_q_a: c.i_dq_a.im,
            stator_current_d_ref_a: c.i_dq_ref_a.re,
            stator_current_q_ref_a: c.i_dq_ref_a.im,
            stator_current_a: self.machine.is_a.abs(),
            stator_current_peak_a: self.stator_current_peak_a,
            stator_voltage_v: self.us_applied_v.abs(),
            voltage_demand_v: c.u_demand_v,
            voltage_limit_v: self.voltage_limit_v,
            rotor_flux_wb: psi.abs(),
            rotor_flux_estimate_wb: c.psi_hat_wb.abs(),
            rotor_flux_ref_wb: c.flux_ref_wb,
            orientation_error_rad: rel.im.atan2(rel.re),
            controller_speed_radps: self.controller_speed_radps,
            speed_estimate_radps: self.mras.as_ref().map(|o| o.speed_estimate_radps()),
            mras_flux_angle_rad: self.mras.as_ref().map(|o| {
                let (v, c) = o.compared_fluxes_wb();
                let r = v * c.conj();
                r.im.atan2(r.re)
            }),
            air_gap_torque_nm: self.machine.torque_nm(),
            electrical_energy_j: self.electrical_energy_j,
            mechanical_energy_j: self.mechanical_energy_j,
            copper_loss_j: self.copper_loss_j,
            magnetic_energy_j: self.machine.magnetic_energy_j(),
            electrical_steps: self.electrical_steps,
            pulses_enabled: self.pulses_enabled,
            overcurrent_trips: self.overcurrent_trips,
        }
    }

    /// Whether every state is finite (checked by tests; the arithmetic is bounded by the
    /// controller's clamps).
    #[allow(dead_code)]
    pub(crate) fn is_finite(&self) -> bool {
        self.machine.is_a.is_finite()
            && self.machine.psi_r_wb.is_finite()
            && self.us_applied_v.is_finite()
    }
}
