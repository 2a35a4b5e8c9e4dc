//! A unit's stand behind one small interface, whatever the backend, so that the dyno's main
//! loop only ever calls [`StandBackend::step`], [`StandBackend::safe_state`] and
//! [`StandBackend::report`]:
//!
//! - `sim`: a [`hilrig_stand::Stand`] stepped in the dyno process; its safe-state ramp runs in
//!   simulated time, as fast as the CPU allows.
//! - `can`: the stand over CAN ([`crate::can_unit`]): commands encoded from the unit's DBC,
//!   readings checked and decoded, stale readings and fault bits fault the unit, and the safe
//!   state is commanded over CAN in real time.
//!
//! Opening the backend ([`StandBackend::open`]) happens before the dyno creates any shared
//! memory, so a unit that cannot reach its stand on this machine is refused without leaving
//! anything behind.

use hilrig_config::{Backend, Mode, Rig, Unit};
use hilrig_results::{CanReport, SafeState};
use hilrig_stand::{Stand, StandCommand, StandMeasurement, StandParams};

use crate::can_unit::CanBackend;

/// One tick's answer from the stand.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Answer {
    /// What the stand measured (for the CAN backend, fields it does not measure are NaN).
    pub measurement: StandMeasurement,
    /// Shaft acceleration over the tick, rad/s², forward positive: from the stand's own step
    /// (`sim`) or from successive speed readings (`can`).
    pub shaft_accel_radps2: f64,
    /// Electrical power the power unit drew over the tick, W (positive drawn): the simulated
    /// unit's model; NaN for a CAN stand, which reports no DC power (the plant estimates it).
    pub pu_electrical_power_w: f64,
}

/// The unit faulted on its own: its stand cannot be trusted (stale readings, fault bits, a
/// bus that takes no frames). The loop brings the stand to its safe state and exits with
/// [`hilrig_runtime::exit::FAULT`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnitFault {
    /// What happened, for people (one line).
    pub reason: String,
}

/// The unit cannot run here at all; nothing was sent to the stand.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// Exit code for the process ([`hilrig_runtime::exit`]).
    pub exit_code: i32,
    /// What is wrong and what to do, for people (one line: the launcher quotes the last line
    /// of a unit's log in `summary.json`).
    pub message: String,
}

/// Speed below which the stand counts as stopped in its safe state, rad/s.
pub(crate) const SAFE_SPEED_RADPS: f64 = 0.5;
/// Longest safe-state ramp before giving up, s.
pub(crate) const SAFE_RAMP_MAX_S: f64 = 600.0;
/// Step of the simulated safe-state ramp, s.
const SAFE_RAMP_STEP_S: f64 = 1e-3;

/// The stand of one unit.
// One per process, built once: the size difference between the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum StandBackend {
    /// `backend = "sim"`.
    Sim(SimBackend),
    /// `backend = "can"`.
    Can(CanBackend),
}

impl StandBackend {
    /// Sets up the unit's backend: for CAN, parses the DBC, opens the interface (or builds
    /// the simulated stand behind a loopback) and pre-allocates everything the ticks use.
    /// Refuses a unit whose interface this machine cannot open, naming the unit, the
    /// interface and the fix.
    pub fn open(rig: &Rig, unit: &Unit) -> Result<StandBackend, Refusal> {
        match &unit.backend {
            Backend::Sim(params) => Ok(StandBackend::Sim(SimBackend::new(params.clone()))),
            Backend::Can(can) => Ok(StandBackend::Can(CanBackend::open(rig, can)?)),
            Backend::Virtual(_) => Err(Refusal {
                exit_code: hilrig_runtime::exit::CONFIG,
                message: format!(
                    "{}: unit '{}' is virtual (backend = \"virtual\"): the plant runs it, no dyno \
                     process does",
                    rig.source.label, unit.id
                ),
            }),
        }
    }

    /// Checks the plant's pacing once it is known (the plant may override the config's mode):
    /// a stand on a real CAN interface runs in real time and refuses lockstep.
    pub fn check_mode(&self, mode: Mode) -> Result<(), Refusal> {
        match self {
            StandBackend::Sim(_) => Ok(()),
            StandBackend::Can(can) => can.check_mode(mode),
        }
    }

    /// Advances the stand by one plant period holding `cmd`, the power unit's torque capped at
    /// `±pu_torque_limit_nm` (the DC link's limit, N·m; +∞ = none), and returns what it
    /// measured. Allocates nothing, takes no lock, does no I/O besides the CAN frames.
    pub fn step(
        &mut self,
        period_s: f64,
        cmd: &StandCommand,
        pu_torque_limit_nm: f64,
    ) -> Result<Answer, UnitFault> {
        match self {
            StandBackend::Sim(sim) => sim.step(period_s, cmd, pu_torque_limit_nm),
            StandBackend::Can(can) => can.step(period_s, cmd, pu_torque_limit_nm),
        }
    }

    /// Brings the stand to its safe state: torque request 0, dyno speed setpoint ramped to 0
    /// at `ramp_radps2` (CAN: a command every period in real time, then standby if mapped).
    pub fn safe_state(&mut self, ramp_radps2: f64) -> SafeState {
        match self {
            StandBackend::Sim(sim) => sim.safe_state(ramp_radps2),
            StandBackend::Can(can) => can.safe_state(ramp_radps2),
        }
    }

    /// The latest measurement (zero before the first step).
    pub fn measurement(&self) -> StandMeasurement {
        match self {
            StandBackend::Sim(sim) => sim.stand.as_ref().map(Stand::measurement),
            StandBackend::Can(can) => Some(can.measurement()),
        }
        .unwrap_or_default()
    }

    /// Electrical energy the power unit drew from and returned to its supply so far, J:
    /// the simulated stand's books (0 before its first step); NaN for a CAN stand.
    pub fn pu_electrical_energy_j(&self) -> (f64, f64) {
        match self {
            StandBackend::Sim(sim) => sim.stand.as_ref().map_or((0.0, 0.0), |s| {
                (
                    s.pu_electrical_energy_drawn_j(),
                    s.pu_electrical_energy_returned_j(),
                )
            }),
            StandBackend::Can(_) => (f64::NAN, f64::NAN),
        }
    }

    /// The CAN backend, if this is one (tests reach its simulated stand through it).
    pub fn can_mut(&mut self) -> Option<&mut CanBackend> {
        match self {
            StandBackend::Sim(_) => None,
            StandBackend::Can(can) => Some(can),
        }
    }

    /// The CAN counters (frames, bad frames per kind, faults), for the unit's report.
    pub fn report(&self) -> Option<CanReport> {
        match self {
            StandBackend::Sim(_) => None,
            StandBackend::Can(can) => Some(can.report()),
        }
    }
}

/// The `sim` backend: the simulated stand, built at the first command's speed.
pub struct SimBackend {
    params: StandParams,
    stand: Option<Stand>,
}

impl SimBackend {
    fn new(params: StandParams) -> SimBackend {
        SimBackend {
            params,
            stand: None,
        }
    }

    fn step(
        &mut self,
        period_s: f64,
        cmd: &StandCommand,
        pu_torque_limit_nm: f64,
    ) -> Result<Answer, UnitFault> {
        let stand = match &mut self.stand {
            Some(s) => s,
            None => match Stand::new(self.params.clone(), cmd.shaft_speed_setpoint_radps) {
                Ok(s) => self.stand.insert(s),
                Err(e) => {
                    return Err(UnitFault {
                        reason: format!("cannot build the simulated stand: {e}"),
                    });
                }
            },
        };
        let speed_before_radps = stand.measurement().shaft_speed_radps;
        let electrical_before_j =
            stand.pu_electrical_energy_drawn_j() - stand.pu_electrical_energy_returned_j();
        stand.set_pu_torque_limit_nm(Some(pu_torque_limit_nm));
        let m = stand.step(period_s, cmd);
        let electrical_j = stand.pu_electrical_energy_drawn_j()
            - stand.pu_electrical_energy_returned_j()
            - electrical_before_j;
        if m.pu_fault_bits != 0 {
            // The inverter tripped (its pulses are off): the power unit cannot follow.
            return Err(UnitFault {
                reason: format!(
                    "power unit fault (fault bits {:#x}{}): the inverter switched its pulses off",
                    m.pu_fault_bits,
                    if m.pu_fault_bits & hilrig_stand::pu_fault::OVERCURRENT_TRIP != 0 {
                        ", overcurrent trip"
                    } else {
                        ""
                    }
                ),
            });
        }
        Ok(Answer {
            measurement: m,
            shaft_accel_radps2: (m.shaft_speed_radps - speed_before_radps) / period_s,
            pu_electrical_power_w: electrical_j / period_s,
        })
    }

    /// Pedal 0, setpoint ramped to 0 at `ramp_radps2`, in simulated time.
    fn safe_state(&mut self, ramp_radps2: f64) -> SafeState {
        let Some(stand) = self.stand.as_mut() else {
            return SafeState {
                simulated: true,
                reached: true,
                ..SafeState::default()
            };
        };
        let mut setpoint = stand.measurement().shaft_speed_radps;
        let mut t = 0.0;
        let mut steps = 0;
        let mut reached = false;
        while t < SAFE_RAMP_MAX_S {
            let (next, accel) = ramp_toward_zero(setpoint, ramp_radps2, SAFE_RAMP_STEP_S);
            setpoint = next;
            let m = stand.step(
                SAFE_RAMP_STEP_S,
                &StandCommand {
                    shaft_speed_setpoint_radps: setpoint,
                    shaft_accel_setpoint_radps2: accel,
                    pedal: 0.0,
                    regen: 0.0,
                    ..StandCommand::default()
                },
            );
            t += SAFE_RAMP_STEP_S;
            steps += 1;
            if setpoint == 0.0 && m.shaft_speed_radps.abs() < SAFE_SPEED_RADPS {
                reached = true;
                break;
            }
        }
        SafeState {
            duration_s: t,
            simulated: true,
            steps,
            reached,
            standby: false,
        }
    }
}

/// One step of the safe-state ramp: the setpoint moved towards 0 by `ramp_radps2·dt_s`
/// (landing on 0 exactly), and the setpoint's derivative for that step, rad/s².
pub(crate) fn ramp_toward_zero(setpoint_radps: f64, ramp_radps2: f64, dt_s: f64) -> (f64, f64) {
    let step_radps = ramp_radps2 * dt_s;
    if !setpoint_radps.is_finite() || setpoint_radps.abs() <= step_radps {
        (0.0, 0.0)
    } else {
        (
            setpoint_radps - step_radps.copysign(setpoint_radps),
            -ramp_radps2.copysign(setpoint_radps),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_lands_on_zero_from_either_side() {
        assert_eq!(ramp_toward_zero(1.0, 200.0, 1e-3), (0.8, -200.0));
        assert_eq!(ramp_toward_zero(-1.0, 200.0, 1e-3), (-0.8, 200.0));
        assert_eq!(ramp_toward_zero(0.1, 200.0, 1e-3), (0.0, 0.0));
        assert_eq!(ramp_toward_zero(f64::NAN, 200.0, 1e-3), (0.0, 0.0));
    }
}
