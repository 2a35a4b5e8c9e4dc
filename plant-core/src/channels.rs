//! The value of a recorded channel (named as in `[[limit]]`) at a tick, from the vehicle state
//! and the units' answers as the plant accepted them: what limits watch and what test plans
//! measure, in the plant and in replay alike. No allocation.

use hilrig_config::{AxleChannel, Channel, UnitChannel, VehicleChannel};
use hilrig_ipc_schema::AxleFeedback;
use hilrig_model::VehicleState;

/// The value of `channel` this tick: the vehicle state after the step, and each unit's answer
/// as accepted. `None` before a unit has answered.
pub fn channel_value(
    channel: Channel,
    state: &VehicleState,
    answer: impl Fn(usize) -> Option<AxleFeedback>,
) -> Option<f64> {
    Some(match channel {
        Channel::Vehicle(VehicleChannel::SpeedMps) => state.speed_mps,
        Channel::Vehicle(VehicleChannel::AccelMps2) => state.accel_mps2,
        Channel::Axle { axle, field } => {
            let a = state.axles.get(axle)?;
            match field {
                AxleChannel::Slip => a.slip,
                AxleChannel::FzN => a.fz_n,
                AxleChannel::OmegaRadps => a.omega_radps,
                AxleChannel::ShaftSpeedSetpointRadps => a.shaft_speed_radps,
            }
        }
        Channel::Unit { unit, field } => {
            let f = answer(unit)?;
            match field {
                UnitChannel::ShaftTorqueNm => f.shaft_torque_nm,
                UnitChannel::ShaftSpeedRadps => f.shaft_speed_radps,
                UnitChannel::ShaftAccelRadps2 => f.shaft_accel_radps2,
                UnitChannel::DynoTorqueNm => f.dyno_torque_nm,
                UnitChannel::PuTorqueNm => f.pu_torque_nm,
                UnitChannel::SpeedErrorRadps => f.shaft_speed_radps - f.shaft_speed_setpoint_radps,
                UnitChannel::ElectricalPowerW => f.pu_electrical_power_w,
                UnitChannel::ShaftPowerW => f.shaft_torque_nm * f.shaft_speed_radps,
                UnitChannel::Efficiency => efficiency(
                    f.pu_torque_nm * f.shaft_speed_radps,
                    f.pu_electrical_power_w,
                ),
            }
        }
    })
}

/// A unit's efficiency from its mechanical power `mechanical_w` and its DC power
/// `electrical_w` (W, both positive motoring): P_m/P_el motoring, P_el/P_m generating; NaN
/// below 1 W or without a DC power.
fn efficiency(mechanical_w: f64, electrical_w: f64) -> f64 {
    if mechanical_w.abs() < 1.0 || !electrical_w.is_finite() || electrical_w.abs() < 1.0 {
        f64::NAN
    } else if mechanical_w > 0.0 {
        mechanical_w / electrical_w
    } else {
        electrical_w / mechanical_w
    }
}
