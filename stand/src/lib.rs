//! Simulated test stand for hilrig: power unit, shaft, torque sensor, dynamometer and the dyno's
//! speed controller.
//!
//! On a real rig each axle's power unit (traction motor + controller) is coupled by a shaft with
//! a torque sensor to a dynamometer. The plant sends the shaft-speed setpoint (virtual wheel
//! speed × gear ratio) and its derivative; the dyno is speed-controlled to impose it, and the
//! stand reports the measured shaft torque back. In CI there is no hardware, so this crate stands
//! in for it. It is a pure library — no I/O, no allocation in [`Stand::step`], bit-identical
//! results for identical inputs — so the dyno process can run it inside its hard-timed loop and
//! tests can compare runs exactly.
//!
//! Physics (docs/physics.md, "The stand" and "Power units"):
//! - rigid coupling (thesis assumption): `(J_pu + J_dyno)·dω/dt = T_pu − T_dyno − T_friction`,
//!   sensor `T_s = T_pu − T_f,pu − J_pu·dω/dt`; optionally a torsional spring-damper between
//!   two inertias, in which case the sensor reads the spring + damper torque;
//! - power unit ([`PowerUnitModel`]): by default the envelope — speed characteristic `T_max(ω) = min(T_peak, P_max/|ω|)` with a fade to
//!   `max_speed`, pedal → `p·T_max(ω)`, regen opposing rotation, first-order torque lag; or
//!   [`induction`]: the thesis's 170 kW induction machine in dq form under rotor-flux-oriented
//!   control at 20 kHz, optionally sensorless with an MRAS speed observer
//!   ([`StandParams::thesis_induction`]), with the inverter's hardware overcurrent trip
//!   (latched, reported in [`StandMeasurement::pu_fault_bits`]);
//! - dyno: speed PI + inertia feed-forward (the controller accelerates the stand's own inertia
//!   rather than relying on a flywheel), torque/power limits, torque-loop lag, anti-windup; or,
//!   in [`DynoMode::Torque`] (the thesis's alternative coupling), a torque setpoint from the
//!   plant through the same limits and lag, the shaft speed resulting from the stand's own
//!   mechanics (see [`stand`], "Torque mode");
//! - sensor: delay line, noise from a seeded xorshift, quantisation.
//!
//! The power unit also runs without a stand: [`VirtualPowerUnit`] ([`power_unit`]) is the same
//! unit code stepped by the plant at the shaft speed its virtual wheel imposes, for axles that
//! have no stand, reporting its torque and its electrical power at the DC link. Both take a
//! symmetric torque limit from the DC link's power-flow controller
//! ([`VirtualUnitCommand::torque_limit_nm`], [`Stand::set_pu_torque_limit_nm`]).
//!
//! Sign conventions are listed in [`params`]. All quantities are SI and carry their unit in the
//! name.
//!
//! ```
//! use hilrig_stand::{Stand, StandCommand, StandParams};
//!
//! let mut stand = Stand::new(StandParams::car_default(), 0.0).unwrap();
//! // One plant tick of 1 ms: accelerate the shaft at 100 rad/s² with half pedal.
//! let m = stand.step(
//!     1e-3,
//!     &StandCommand {
//!         shaft_speed_setpoint_radps: 0.0,
//!         shaft_accel_setpoint_radps2: 100.0,
//!         pedal: 0.5,
//!         regen: 0.0,
//!         ..Default::default()
//!     },
//! );
//! assert!(m.shaft_speed_radps.is_finite() && m.shaft_torque_nm.is_finite());
//! ```

#![warn(missing_docs)]

pub mod efficiency;
pub mod error;
pub mod induction;
pub mod params;
pub mod power_unit;
mod sensor;
pub mod stand;

pub use efficiency::EfficiencyMap;
pub use error::StandError;
pub use induction::{InductionDiagnostics, InductionParams, SpeedFeedback};
pub use params::{
    DynoParams, PowerUnitModel, PowerUnitParams, SensorParams, ShaftParams, StandParams,
};
pub use power_unit::{VirtualPowerUnit, VirtualUnitCommand, VirtualUnitOutput, VirtualUnitParams};
pub use stand::{DynoMode, Stand, StandCommand, StandMeasurement, pu_fault};
