//! Units the plant runs itself (`backend = "virtual"`): the power unit's model stepped inside
//! the plant's tick, at the speed the virtual wheel imposes, answering like a stand would.
//!
//! # Why answers, and why one tick late
//!
//! A virtual unit goes through exactly the path a stand's answer takes: the tick's command goes
//! to it, it steps one period holding that command ([`hilrig_stand::VirtualPowerUnit`], the same
//! code a simulated stand runs), and its [`AxleFeedback`] is consumed by the next tick — the
//! same one-sample transport delay a stand has in lockstep. Supervision, plausibility checks,
//! recording (`/axle/<id>/feedback`), replay and the energy books then need no special case,
//! and a rig whose stand is replaced by a virtual unit runs the same loop: only who computes
//! the torque differs.
//!
//! The answer is what a perfect stand would measure: the imposed speed (a stand's dyno tracks
//! it with an error; here it is exact), the shaft acceleration the plant commanded, and the
//! sensor torque `T_s = T_u − J_u·α` (the plant adds `J_u·α` back to get the air-gap torque,
//! see the vehicle model's inertia compensation), with the model's own DC power. Its
//! `answered_ns` is 0: it answers on no clock, so lockstep recordings stay repeatable.
//!
//! Stepping it is part of the plant's hard-timed path: no allocation, no lock, no I/O, a cost
//! linear in the period (one sub-step per 0.1 ms by default; the induction model runs its own
//! electrical steps inside).

use anyhow::{Result, anyhow};
use hilrig_config::{Backend, Rig};
use hilrig_ipc_schema::{AxleCommand, AxleFeedback, MAX_UNITS, NO_SESSION, RigState, unit_status};
use hilrig_model::VehicleState;
use hilrig_stand::{VirtualPowerUnit, VirtualUnitCommand};

/// The rig's virtual units, by unit index, and each one's answer not yet consumed.
pub struct VirtualUnits {
    /// `Some` for a virtual unit (with its rotor inertia, kg·m²), `None` for a stand.
    units: Vec<Option<(VirtualPowerUnit, f64)>>,
    /// The answer to the last command, until the next tick takes it.
    pending: [Option<AxleFeedback>; MAX_UNITS],
    period_s: f64,
}

impl VirtualUnits {
    /// Builds every `backend = "virtual"` unit of `rig` at the shaft speed its axle has in
    /// `vehicle` (the plant's state before its first tick).
    pub fn new(rig: &Rig, vehicle: &VehicleState) -> Result<VirtualUnits> {
        let units = rig
            .units
            .iter()
            .map(|unit| match &unit.backend {
                Backend::Virtual(params) => VirtualPowerUnit::new(
                    params.clone(),
                    vehicle.axles[unit.axle].shaft_speed_radps,
                )
                .map(|u| Some((u, params.power_unit.inertia_kgm2)))
                .map_err(|e| anyhow!("{}: unit '{}': {e}", rig.source.label, unit.id)),
                _ => Ok(None),
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(VirtualUnits {
            units,
            pending: [None; MAX_UNITS],
            period_s: rig.period_s(),
        })
    }

    /// Whether unit `ui` is virtual.
    pub fn is_virtual(&self, ui: usize) -> bool {
        self.units.get(ui).is_some_and(Option::is_some)
    }

    /// Unit `ui` (if virtual) steps one period holding `command` and keeps its answer for the
    /// next tick. Torque only while the rig runs, as a dyno gives its stand. No allocation.
    pub fn answer(&mut self, ui: usize, unit_index: u32, command: &AxleCommand) {
        let Some(Some((unit, rotor_inertia_kgm2))) = self.units.get_mut(ui) else {
            return;
        };
        let running = RigState::from_wire(command.rig_state) == RigState::Running;
        let accel_radps2 = command.shaft_accel_setpoint_radps2;
        let out = unit.step(
            self.period_s,
            &VirtualUnitCommand {
                shaft_speed_radps: command.shaft_speed_setpoint_radps,
                shaft_accel_radps2: accel_radps2,
                pedal: if running { command.pedal } else { 0.0 },
                regen: if running { command.regen } else { 0.0 },
                torque_limit_nm: Some(command.pu_torque_limit_nm),
            },
        );
        self.pending[ui] = Some(AxleFeedback {
            tick_echo: command.tick,
            status: unit_status::TRACKING,
            unit_index,
            shaft_speed_radps: out.shaft_speed_radps,
            shaft_torque_nm: out.mean_torque_nm - *rotor_inertia_kgm2 * accel_radps2,
            shaft_accel_radps2: accel_radps2,
            shaft_speed_setpoint_radps: command.shaft_speed_setpoint_radps,
            pu_torque_request_nm: out.torque_request_nm,
            pu_torque_nm: out.torque_nm,
            dyno_torque_nm: 0.0,
            dyno_energy_absorbed_j: 0.0,
            dyno_energy_motoring_j: 0.0,
            pu_electrical_power_w: out.electrical_power_w,
            answered_ns: 0,
            consumed_tick: 0,
            // In-process: never crosses shared memory, so no session to tell it apart.
            session_id: NO_SESSION,
        });
    }

    /// Takes unit `ui`'s answer into `out`; false if it has none since the last take.
    pub fn take(&mut self, ui: usize, out: &mut AxleFeedback) -> bool {
        match self.pending.get_mut(ui).and_then(Option::take) {
            Some(answer) => {
                *out = answer;
                true
            }
            None => false,
        }
    }
}
