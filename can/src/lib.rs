//! CAN building blocks for hilrig's `can` stand backend.
//!
//! On a real rig a unit's dyno process talks to the dynamometer drive, the power unit's
//! controller (e.g. an inverter) and the torque flange over CAN. Every frame and signal is
//! described by a DBC file that the unit's config names; this crate turns that file plus a
//! [`CanMapping`] (which signal carries which quantity) into a [`StandInterface`] that
//!
//! - encodes the tick's command (dyno speed or torque setpoint and mode, power-unit torque
//!   request) from SI units into frames ([`StandInterface::encode_commands`]),
//! - checks every received frame against the DBC — known id, right length, data frame, every
//!   signal inside `[min|max]` — before using any of its values, counts rejected frames per kind,
//!   and keeps the latest valid readings with their arrival time ([`StandInterface::on_frame`]).
//!
//! Frames move through a [`Transport`]: [`SocketCanTransport`] on a named interface, or
//! [`Loopback`] in memory. Nothing on the per-tick path allocates; see each call's docs.
//!
//! The far end — a simulated stand, or a test peer — uses [`StandInterface::device`]: a
//! [`StandDevice`] decodes the command frames and encodes reading frames from the same DBC and
//! mapping.
//!
//! Layers, usable on their own: [`CanFrame`] (a `Copy` frame) → [`SignalCodec`] and
//! [`Database`] (DBC bit layouts, Intel and Motorola, signed and unsigned, factor/offset,
//! range) → [`StandInterface`] (roles, SI units, readings, counters).
//!
//! # Per tick
//!
//! Set-up (allocates, once): [`StandInterface::load`], [`SocketCanTransport::open`] (or
//! [`Loopback::pair`]), [`SocketCanTransport::set_receive_filter`], one [`CommandFrames`].
//! Each tick (allocates nothing): drain received frames into [`StandInterface::on_frame`],
//! check [`StandReadings::is_fresh`] and faults, then [`StandInterface::encode_commands`] and
//! send its frames.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use hilrig_can::*;
//!
//! let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
//! let mapping: CanMapping = toml::from_str(r#"
//!     dbc = "stand.dbc"
//!     dyno_speed_setpoint = { message = "DYNO_CMD", signal = "DynoSpeedSetpoint" }
//!     dyno_mode = { message = "DYNO_CMD", signal = "DynoMode" }
//!     dyno_mode_speed_value = 1
//!     dyno_mode_torque_value = 2
//!     pu_torque_request = { message = "INV_CMD", signal = "InvTorqueRequest" }
//!     torque_sensor = { message = "FLANGE_DATA", signal = "FlangeTorque" }
//!     shaft_speed = { message = "FLANGE_DATA", signal = "FlangeSpeed" }
//! "#).unwrap();
//! let mut stand = StandInterface::load(&mapping, &dir)?;       // set-up: allocates
//! let (mut bus, _device) = Loopback::pair(64);                  // or SocketCanTransport::open("can0")?
//! let mut frames = CommandFrames::default();
//!
//! // --- one tick ---
//! let now = Instant::now();
//! loop {
//!     match bus.recv_timeout(Duration::ZERO) {
//!         Ok(frame) => {
//!             // Rejected frames are counted in stand.bad_frames() and change nothing.
//!             let _ = stand.on_frame(&frame, now);
//!         }
//!         Err(e) if e.is_timeout() => break,                    // queue drained
//!         Err(e) => return Err(e.into()),
//!     }
//! }
//! let readings = stand.readings();
//! let fresh = readings.is_fresh(now, Duration::from_millis(10));
//! assert!(!fresh); // nothing received yet: do not feed back, count towards the watchdog
//! stand.encode_commands(
//!     &StandCommand {
//!         dyno_mode: DriveMode::Control(DynoMode::Speed),
//!         dyno_speed_setpoint_radps: 104.7,
//!         dyno_accel_setpoint_radps2: 0.0,
//!         dyno_torque_setpoint_nm: 0.0,
//!         pu_torque_request_nm: 120.0,
//!     },
//!     &mut frames,
//! )?;
//! for frame in frames.as_slice() {
//!     bus.send(frame)?;
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]

mod codec;
mod device;
mod error;
mod frame;
mod mapping;
mod transport;

pub use codec::{
    BitOrder, Database, MAX_SIGNALS_PER_MESSAGE, MessageCodec, MessageIndex, SignalCodec,
    read_dbc_text,
};
pub use device::{DeviceReadings, ReadingFrames, StandDevice};
pub use error::{BadFrameCounts, BadFrameKind, FrameError, SetupError};
pub use frame::{CAN_MAX_DATA_BYTES, CanFrame, CanId};
/// How a stand's dyno controls the shaft; [`DriveMode::Control`] carries it.
pub use hilrig_stand::DynoMode;
pub use mapping::{
    CanMapping, CommandFrames, CommandLimits, DriveMode, FrameUse, MAX_COMMAND_MESSAGES, Sample,
    SignalConstant, SignalName, StandCommand, StandInterface, StandReadings,
};
pub use transport::{
    Loopback, SocketCanTransport, Transport, TransportError, probe_kernel_support,
};
