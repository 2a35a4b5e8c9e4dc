//! The power unit on its own: the models a stand holds, without a dyno or a shaft, for axles
//! whose unit runs inside the plant ("virtual" units).
//!
//! # Why
//!
//! A laboratory rarely has a stand for every axle: the plant then runs the missing axle's
//! traction motor itself (thesis §2.3: the virtual part holds the "power units … that are not
//! in the physical part"). Its results must be those of a simulated stand with the same unit,
//! so [`VirtualPowerUnit`] and [`crate::Stand`] run the *same* code (the crate's private
//! `PowerUnitCore`): the pedal → torque request through the speed characteristic, then either
//! the envelope (first-order lag, clamped to the envelope) or the induction machine under
//! rotor-flux-oriented control stepped at its own electrical rate, and the same energy books.
//! What differs is only who decides the speed: on a stand the shaft's mechanics under the dyno's
//! control, here the plant's virtual wheel, which imposes it.
//!
//! # One tick
//!
//! [`VirtualPowerUnit::step`] advances the plant's tick `dt` in `ceil(dt/sub_step_s)` equal
//! sub-steps (the stand's sub-step, 10 kHz by default; the induction model runs its own
//! electrical steps inside each). The imposed speed is extrapolated through the tick with its
//! derivative, `ω(t) = ω₀ + α·t`, as a stand extrapolates its setpoint; each sub-step of length
//! `h` uses its midpoint speed `ω_m` for the request, for the model and for the books, with the
//! torque held over the sub-step:
//!
//! - mechanical work `W = T·ω_m·h` (positive = the unit drives the shaft);
//! - envelope electrical energy `P_el·h` with `P_el = P_m/η` motoring, `P_m·η` generating
//!   ([`PowerUnitParams::electrical_power_w`]), and its loss booked on its own,
//!   `|P_m|·(1/η − 1)·h` motoring, `|P_m|·(1 − η)·h` generating, so that
//!   `E_el,net − W_net = E_loss` is a check of the books and not their definition;
//! - induction electrical energy `∫ 1.5·Re(us·conj(is)) dt` from the machine equations (a
//!   lossless inverter: AC terminal power = DC-link power), losses = copper losses, and the
//!   magnetic energy in the machine is stored, not lost: `E_el,net = W_net + E_cu + ΔW_mag`
//!   (to the machine integration's accuracy, ≈ 1e-4 of `E_el`).
//!
//! The torque returned is the air-gap torque. The rotor inertia is not integrated here: it is
//! the plant's, in the axle's effective inertia (`J + G²·J_pu`, `unit_inertia_kgm2`), exactly
//! as for a stand, where the plant adds `J_pu·α` back to the sensor torque to get the same
//! air-gap torque.
//!
//! # Torque limit
//!
//! The DC link's power-flow controller may limit a unit when the source cannot supply it
//! ([`VirtualUnitCommand::torque_limit_nm`], N·m, symmetric: it caps motoring and braking
//! alike). The envelope clamps its request *and* its delivered torque to it, so the limit holds
//! from the sub-step it arrives; the induction model caps its torque request, which the machine
//! follows within its current-loop response (a few ms).
//!
//! Signs (as for the stand, [`crate::params`]): speed and torque positive forward; mechanical
//! power `T·ω` positive when the unit drives; electrical power positive when drawn from the DC
//! link, negative when returned to it. All SI, the unit in every name. No allocation, no I/O;
//! identical inputs give bit-identical outputs.

use crate::error::StandError;
use crate::induction::{InductionDiagnostics, InductionDrive, InductionParams};
use crate::params::{PowerUnitModel, PowerUnitParams, StandParams, clamp_unit, positive};
use crate::stand::{lag_factor, substep_count};

/// Largest imposed speed magnitude accepted, rad/s (sanitation only, as the stand's setpoint).
const SPEED_SANITY_LIMIT_RADPS: f64 = 1e9;
/// Largest imposed acceleration magnitude accepted, rad/s² (sanitation only).
const ACCEL_SANITY_LIMIT_RADPS2: f64 = 1e12;

/// The power unit's state and energy books: what a [`crate::Stand`] and a [`VirtualPowerUnit`]
/// both step, so that the two cannot drift apart.
#[derive(Clone, Debug)]
pub(crate) struct PowerUnitCore {
    /// Induction drive (None for the envelope model).
    induction: Option<InductionDrive>,
    /// Delivered (air-gap) torque of the last sub-step, N·m.
    torque_nm: f64,
    /// Torque requested by pedal/regen through the speed characteristic, before any limit, N·m.
    torque_request_nm: f64,
    /// `∫ max(0, T·ω) dt`, J.
    energy_motoring_j: f64,
    /// `∫ max(0, −T·ω) dt`, J.
    energy_generating_j: f64,
    /// Envelope: `∫ max(0, P_m)/η dt`, J.
    electrical_drawn_j: f64,
    /// Envelope: `∫ max(0, −P_m)·η dt`, J.
    electrical_returned_j: f64,
    /// Envelope: conversion losses, booked from their own formula, J.
    loss_j: f64,
}

impl PowerUnitCore {
    /// A unit at rest in torque (request and torque 0) at `speed_radps`; the induction machine
    /// (if `induction` is given) magnetised in its no-load steady state at that speed. The
    /// observer's estimate (if any) is bounded by twice the larger of the unit's maximum speed
    /// and `|speed_radps|`: far outside any real operating point, but finite.
    pub(crate) fn new(
        pu: &PowerUnitParams,
        induction: Option<&InductionParams>,
        speed_radps: f64,
    ) -> PowerUnitCore {
        PowerUnitCore {
            induction: induction.map(|ind| {
                InductionDrive::new(
                    ind,
                    speed_radps,
                    2.0 * pu.max_speed_radps.max(speed_radps.abs()),
                )
            }),
            torque_nm: 0.0,
            torque_request_nm: 0.0,
            energy_motoring_j: 0.0,
            energy_generating_j: 0.0,
            electrical_drawn_j: 0.0,
            electrical_returned_j: 0.0,
            loss_j: 0.0,
        }
    }

    /// One sub-step of length `h` at speed `speed_radps` (held): the request from pedal and
    /// regen through the characteristic, capped at `±torque_limit_nm` (≥ 0; +∞ = no limit), then
    /// the envelope's lag (factor `lag` = `1 − e^(−h/τ)`) clamped to the envelope and the limit,
    /// or the induction machine's electrical steps. Returns the torque delivered over the
    /// sub-step (the induction model's mean air-gap torque), N·m.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn step_torque(
        &mut self,
        pu: &PowerUnitParams,
        h: f64,
        pedal: f64,
        regen: f64,
        torque_limit_nm: f64,
        speed_radps: f64,
        lag: f64,
    ) -> f64 {
        if let Some(drive) = self.induction.as_mut() {
            // The inverter maps the pedal through the characteristic at the speed it knows.
            let speed_known_radps = drive.controller_speed_radps(speed_radps);
            self.torque_request_nm = pu.torque_request_nm(pedal, regen, speed_known_radps);
            let target_nm = self
                .torque_request_nm
                .clamp(-torque_limit_nm, torque_limit_nm);
            self.torque_nm = drive.step(h, target_nm, speed_radps);
        } else {
            self.torque_request_nm = pu.torque_request_nm(pedal, regen, speed_radps);
            let target_nm = self
                .torque_request_nm
                .clamp(-torque_limit_nm, torque_limit_nm);
            self.torque_nm += lag * (target_nm - self.torque_nm);
            let limit_nm = pu
                .delivered_torque_limit_nm(speed_radps)
                .min(torque_limit_nm);
            self.torque_nm = self.torque_nm.clamp(-limit_nm, limit_nm);
        }
        self.torque_nm
    }

    /// Energy books of a sub-step of length `h` with `torque_nm` held at the midpoint speed
    /// `speed_mid_radps`. Returns the sub-step's net electrical energy, J (positive = drawn).
    pub(crate) fn book(
        &mut self,
        pu: &PowerUnitParams,
        h: f64,
        torque_nm: f64,
        speed_mid_radps: f64,
    ) -> f64 {
        let power_w = torque_nm * speed_mid_radps;
        let eta = pu.efficiency_at(torque_nm, speed_mid_radps);
        self.energy_motoring_j += power_w.max(0.0) * h;
        self.energy_generating_j += (-power_w).max(0.0) * h;
        self.electrical_drawn_j += power_w.max(0.0) / eta * h;
        self.electrical_returned_j += (-power_w).max(0.0) * eta * h;
        match &self.induction {
            Some(drive) => drive.last_step_electrical_j(),
            None => {
                // Motoring: P_el − P_m = P_m·(1/η − 1); generating: |P_m| − |P_el| = |P_m|·(1 − η).
                self.loss_j += if power_w >= 0.0 {
                    power_w * (1.0 / eta - 1.0) * h
                } else {
                    -power_w * (1.0 - eta) * h
                };
                pu.electrical_power_w(torque_nm, speed_mid_radps) * h
            }
        }
    }

    /// Delivered torque of the last sub-step, N·m.
    pub(crate) fn torque_nm(&self) -> f64 {
        self.torque_nm
    }

    /// Torque request of the last sub-step (pedal/regen, before any limit), N·m.
    pub(crate) fn torque_request_nm(&self) -> f64 {
        self.torque_request_nm
    }

    /// Air-gap torque right now, N·m: the induction machine's at the end of its last
    /// electrical step, else the last sub-step's.
    pub(crate) fn torque_now_nm(&self) -> f64 {
        match &self.induction {
            Some(d) => d.torque_nm(),
            None => self.torque_nm,
        }
    }

    pub(crate) fn energy_motoring_j(&self) -> f64 {
        self.energy_motoring_j
    }

    pub(crate) fn energy_generating_j(&self) -> f64 {
        self.energy_generating_j
    }

    /// Electrical energy drawn while motoring, J
    /// (see [`crate::Stand::pu_electrical_energy_drawn_j`]).
    pub(crate) fn electrical_drawn_j(&self) -> f64 {
        match &self.induction {
            Some(d) => d.electrical_drawn_j(),
            None => self.electrical_drawn_j,
        }
    }

    /// Electrical energy returned while generating, J.
    pub(crate) fn electrical_returned_j(&self) -> f64 {
        match &self.induction {
            Some(d) => d.electrical_returned_j(),
            None => self.electrical_returned_j,
        }
    }

    /// Losses, J: the envelope's conversion losses, or the induction machine's copper losses.
    pub(crate) fn loss_j(&self) -> f64 {
        match &self.induction {
            Some(d) => d.copper_loss_j(),
            None => self.loss_j,
        }
    }

    /// Magnetic energy stored in the induction machine now, J (0 for the envelope).
    pub(crate) fn magnetic_energy_j(&self) -> f64 {
        self.induction
            .as_ref()
            .map_or(0.0, |d| d.magnetic_energy_j())
    }

    pub(crate) fn fault_bits(&self) -> u64 {
        self.induction.as_ref().map_or(0, |d| d.fault_bits())
    }

    pub(crate) fn reset_faults(&mut self) {
        if let Some(d) = self.induction.as_mut() {
            d.reset_faults();
        }
    }

    pub(crate) fn induction_diagnostics(&self) -> Option<InductionDiagnostics> {
        self.induction.as_ref().map(|d| d.diagnostics())
    }
}

/// `limit` as the symmetric torque cap the core applies, N·m: `None` → +∞; negative or NaN
/// → 0 (a lost limit signal must not release torque); +∞ stays +∞.
pub(crate) fn sanitise_torque_limit_nm(limit: Option<f64>) -> f64 {
    match limit {
        None => f64::INFINITY,
        Some(l) if l.is_nan() => 0.0,
        Some(l) => l.max(0.0),
    }
}

/// What defines a virtual power unit: the same unit description a stand holds, without the
/// dyno, shaft and sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct VirtualUnitParams {
    /// Speed characteristic (pedal → torque request), limits, envelope lag and efficiency, for
    /// every model (the induction model uses only the characteristic and the limits).
    pub power_unit: PowerUnitParams,
    /// Envelope (default) or induction machine.
    pub power_unit_model: PowerUnitModel,
    /// Internal step, s (> 0, ≤ 0.01): the tick is divided into `ceil(dt/sub_step_s)` equal
    /// sub-steps. Take the stand's (1e-4 s by default) for the same results as a stand.
    pub sub_step_s: f64,
}

impl VirtualUnitParams {
    /// The unit a stand with these parameters holds (its dyno, shaft and sensor dropped), with
    /// the stand's sub-step.
    pub fn from_stand(stand: &StandParams) -> VirtualUnitParams {
        VirtualUnitParams {
            power_unit: stand.power_unit.clone(),
            power_unit_model: stand.power_unit_model.clone(),
            sub_step_s: stand.sub_step_s,
        }
    }

    /// The induction parameters if that model is selected.
    pub fn induction(&self) -> Option<&InductionParams> {
        match &self.power_unit_model {
            PowerUnitModel::Envelope => None,
            PowerUnitModel::Induction(p) => Some(p),
        }
    }

    /// Check every parameter; names as in [`StandParams`] (`power_unit.…`,
    /// `power_unit_model.induction.…`, `sub_step_s`).
    pub fn validate(&self) -> Result<(), StandError> {
        self.power_unit.validate()?;
        if let Some(ind) = self.induction() {
            ind.validate()?;
        }
        positive("sub_step_s", self.sub_step_s, "s")?;
        if self.sub_step_s > 1e-2 {
            return Err(StandError::invalid(
                "sub_step_s",
                self.sub_step_s,
                "s",
                "must be ≤ 0.01 s: the unit's torque lags of ms need a fine step",
            ));
        }
        Ok(())
    }
}

/// What the plant tells a virtual unit each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VirtualUnitCommand {
    /// Shaft speed the virtual wheel imposes at the start of the tick, rad/s (wheel speed × gear
    /// ratio). Non-finite: the speed at the end of the last tick is held.
    pub shaft_speed_radps: f64,
    /// Its derivative, rad/s²: the speed is extrapolated linearly through the tick. Non-finite
    /// counts as 0.
    pub shaft_accel_radps2: f64,
    /// Accelerator 0..1 → torque via the speed characteristic (NaN → 0).
    pub pedal: f64,
    /// Regenerative braking request 0..1 (ignored while `pedal > 0`; NaN → 0).
    pub regen: f64,
    /// Symmetric torque limit from the DC link's power-flow controller, N·m (≥ 0; caps motoring
    /// and braking alike). `None` = no limit; negative or NaN = 0.
    pub torque_limit_nm: Option<f64>,
}

/// What a virtual unit delivered over a tick, and its books since construction. Signs: see the
/// module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VirtualUnitOutput {
    /// Air-gap torque of the last sub-step, N·m (what a stand reports as `pu_torque_nm`).
    pub torque_nm: f64,
    /// Mean torque over the tick, `∫T dt / dt`, N·m: the impulse the unit gave the shaft.
    pub mean_torque_nm: f64,
    /// Torque requested by pedal/regen through the speed characteristic (last sub-step, before
    /// the limit), N·m.
    pub torque_request_nm: f64,
    /// Imposed shaft speed at the end of the tick, rad/s.
    pub shaft_speed_radps: f64,
    /// Mean mechanical power over the tick, W (positive = the unit drives the shaft).
    pub mechanical_power_w: f64,
    /// Mean electrical power at the DC terminals over the tick, W (positive = drawn from the DC
    /// link, negative = returned): the tick's electrical energy / dt — what the books below
    /// gained over the tick, to round-off. This is what the DC link's ledger books.
    pub electrical_power_w: f64,
    /// `∫ max(0, P_el) dt`, J: electrical energy drawn from the DC link.
    pub electrical_energy_drawn_j: f64,
    /// `∫ max(0, −P_el) dt`, J: electrical energy returned to the DC link.
    pub electrical_energy_returned_j: f64,
    /// `∫ max(0, T·ω) dt`, J: mechanical energy unit → shaft.
    pub mechanical_energy_motoring_j: f64,
    /// `∫ max(0, −T·ω) dt`, J: mechanical energy shaft → unit.
    pub mechanical_energy_generating_j: f64,
    /// Losses, J: envelope conversion losses; induction copper losses.
    pub loss_energy_j: f64,
    /// Magnetic energy stored in the machine now, J (induction; 0 for the envelope).
    pub magnetic_energy_j: f64,
    /// The inverter's latched [`crate::pu_fault`] bits (0 = none).
    pub fault_bits: u64,
}

/// A power unit stepped by the plant at a speed the virtual wheel imposes. Create with
/// [`VirtualPowerUnit::new`], advance with [`VirtualPowerUnit::step`].
#[derive(Clone, Debug)]
pub struct VirtualPowerUnit {
    params: VirtualUnitParams,
    core: PowerUnitCore,
    speed_radps: f64,
    time_s: f64,
    last: VirtualUnitOutput,
}

impl VirtualPowerUnit {
    /// A unit at `initial_speed_radps` (rad/s) delivering no torque (an induction machine
    /// magnetised at that speed). Fails if the parameters do not validate or the speed is not
    /// finite.
    pub fn new(
        params: VirtualUnitParams,
        initial_speed_radps: f64,
    ) -> Result<VirtualPowerUnit, StandError> {
        params.validate()?;
        if !initial_speed_radps.is_finite() {
            return Err(StandError::invalid(
                "initial_speed_radps",
                initial_speed_radps,
                "rad/s",
                "must be finite",
            ));
        }
        let core = PowerUnitCore::new(&params.power_unit, params.induction(), initial_speed_radps);
        let mut unit = VirtualPowerUnit {
            params,
            core,
            speed_radps: initial_speed_radps,
            time_s: 0.0,
            last: VirtualUnitOutput::default(),
        };
        unit.last = unit.output(0.0, 0.0, 0.0);
        Ok(unit)
    }

    /// Advance `dt_s` seconds at the imposed speed with `cmd` held; return what the unit
    /// delivered. `ceil(dt_s/sub_step_s)` sub-steps; `dt_s ≤ 0` or NaN leaves the state
    /// unchanged and returns the last output. Cost linear in `dt_s`; no allocation.
    pub fn step(&mut self, dt_s: f64, cmd: &VirtualUnitCommand) -> VirtualUnitOutput {
        let substeps = substep_count(dt_s, self.params.sub_step_s);
        if substeps == 0 {
            return self.last;
        }
        let h = dt_s / substeps as f64;
        let speed0_radps = if cmd.shaft_speed_radps.is_finite() {
            cmd.shaft_speed_radps
                .clamp(-SPEED_SANITY_LIMIT_RADPS, SPEED_SANITY_LIMIT_RADPS)
        } else {
            self.speed_radps
        };
        let accel_radps2 = if cmd.shaft_accel_radps2.is_finite() {
            cmd.shaft_accel_radps2
                .clamp(-ACCEL_SANITY_LIMIT_RADPS2, ACCEL_SANITY_LIMIT_RADPS2)
        } else {
            0.0
        };
        let pedal = clamp_unit(cmd.pedal);
        let regen = clamp_unit(cmd.regen);
        let limit_nm = sanitise_torque_limit_nm(cmd.torque_limit_nm);
        let pu = &self.params.power_unit;
        let lag = lag_factor(h, pu.torque_time_constant_s);

        let mut impulse_nms = 0.0;
        let mut work_j = 0.0;
        let mut electrical_j = 0.0;
        for k in 0..substeps {
            // Midpoint of sub-step k: ω_m = ω₀ + α·(k + ½)·h.
            let speed_mid_radps = speed0_radps + accel_radps2 * ((k as f64 + 0.5) * h);
            let torque_nm =
                self.core
                    .step_torque(pu, h, pedal, regen, limit_nm, speed_mid_radps, lag);
            electrical_j += self.core.book(pu, h, torque_nm, speed_mid_radps);
            impulse_nms += torque_nm * h;
            work_j += torque_nm * speed_mid_radps * h;
        }
        self.speed_radps = speed0_radps + accel_radps2 * dt_s;
        self.time_s += dt_s;
        self.last = self.output(impulse_nms / dt_s, work_j / dt_s, electrical_j / dt_s);
        self.last
    }

    /// Electrical power the unit would draw at its request for `pedal`, `regen` at
    /// `speed_radps`, W (positive = drawn): the demand the DC link's power-flow controller
    /// plans with, before any limit. By the envelope's efficiency
    /// ([`PowerUnitParams::electrical_power_w`]) for both models — for the induction model an
    /// estimate (its losses depend on the operating point), which is all a plan needs.
    pub fn electrical_demand_w(&self, pedal: f64, regen: f64, speed_radps: f64) -> f64 {
        let pu = &self.params.power_unit;
        pu.electrical_power_w(pu.torque_request_nm(pedal, regen, speed_radps), speed_radps)
    }

    /// The output of the last step (or the initial state), without advancing.
    pub fn last_output(&self) -> VirtualUnitOutput {
        self.last
    }

    /// The parameters the unit was built with.
    pub fn params(&self) -> &VirtualUnitParams {
        &self.params
    }

    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Air-gap torque right now, N·m (induction: at the end of the last electrical step).
    pub fn torque_now_nm(&self) -> f64 {
        self.core.torque_now_nm()
    }

    /// Fault reset of the inverter (see [`crate::Stand::reset_pu_faults`]).
    pub fn reset_faults(&mut self) {
        self.core.reset_faults();
    }

    /// Internals of the induction unit; `None` for the envelope model.
    pub fn induction_diagnostics(&self) -> Option<InductionDiagnostics> {
        self.core.induction_diagnostics()
    }

    fn output(
        &self,
        mean_torque_nm: f64,
        mechanical_power_w: f64,
        electrical_power_w: f64,
    ) -> VirtualUnitOutput {
        VirtualUnitOutput {
            torque_nm: self.core.torque_nm(),
            mean_torque_nm,
            torque_request_nm: self.core.torque_request_nm(),
            shaft_speed_radps: self.speed_radps,
            mechanical_power_w,
            electrical_power_w,
            electrical_energy_drawn_j: self.core.electrical_drawn_j(),
            electrical_energy_returned_j: self.core.electrical_returned_j(),
            mechanical_energy_motoring_j: self.core.energy_motoring_j(),
            mechanical_energy_generating_j: self.core.energy_generating_j(),
            loss_energy_j: self.core.loss_j(),
            magnetic_energy_j: self.core.magnetic_energy_j(),
            fault_bits: self.core.fault_bits(),
        }
    }
}
