//! The stand's side of a [`crate::CanMapping`]: what a device on the far end of the bus does
//! with the same DBC and mapping — decode the unit's command frames, encode reading frames.
//!
//! A simulated stand (hilrig's `interface = "sim"`, or a test peer on a vcan interface) uses
//! this to speak exactly the frames a real dyno drive, inverter and torque flange would, so the
//! unit's whole CAN path (encode, transport, decode, range checks, staleness) runs unchanged.
//! Built once by [`crate::StandInterface::device`]; [`StandDevice::on_frame`] and
//! [`StandDevice::encode_readings`] never allocate.
//!
//! Signs and units are those of [`crate::StandInterface`] (module docs of the mapping): speeds
//! forward positive, torque sensor and power-unit torque positive when the power unit drives,
//! dyno torque positive when the dyno drives the shaft forward.

use std::time::Instant;

use crate::codec::{Database, MAX_SIGNALS_PER_MESSAGE, MessageIndex, SignalCodec};
use crate::error::{BadFrameCounts, BadFrameKind, FrameError, SetupError};
use crate::frame::{CAN_MAX_DATA_BYTES, CanFrame, CanId};
use crate::mapping::{
    CmdField, CmdMessage, CommandFrames, DriveMode, MAX_COMMAND_MESSAGES, ReadField, StandCommand,
    StandInterface,
};
use hilrig_stand::DynoMode;

/// The reading frames of one device cycle: a fixed-capacity list (at most
/// [`MAX_COMMAND_MESSAGES`] messages), reused every cycle.
pub type ReadingFrames = CommandFrames;

/// What a device puts into its reading frames, in SI units (signs: see the module docs).
/// Fields the mapping does not name are ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeviceReadings {
    /// Shaft torque sensor, N·m, positive = power unit drives the dyno.
    pub torque_sensor_nm: f64,
    /// Shaft speed, rad/s, forward positive.
    pub shaft_speed_radps: f64,
    /// Dyno torque as the drive reports it, N·m, positive = the dyno drives the shaft forward.
    pub dyno_torque_nm: f64,
    /// Dyno drive status bits, raw.
    pub dyno_status_bits: u64,
    /// Dyno drive fault bits, raw; non-zero = fault.
    pub dyno_fault_bits: u64,
    /// Power-unit fault bits, raw; non-zero = fault.
    pub pu_fault_bits: u64,
}

#[derive(Clone, Debug)]
struct DevCmd {
    message: MessageIndex,
    signal: usize,
    field: CmdField,
    si_per_unit: f64,
}

#[derive(Clone, Copy, Debug)]
struct DevCounter {
    message: MessageIndex,
    signal: usize,
    min: f64,
    span: u64,
    last: Option<u64>,
}

#[derive(Clone, Debug)]
struct DevRead {
    slot: usize,
    signal: usize,
    field: ReadField,
    si_per_unit: f64,
}

/// For one reading message: a signal and raw bits that decode outside its DBC range, if the
/// signal's bit width can hold such a value (for [`StandDevice::malformed`]).
#[derive(Clone, Copy, Debug)]
struct OutOfRangeBits {
    signal: usize,
    bits: u64,
}

/// The device end of a stand interface: decodes command frames, encodes reading frames,
/// counts rejected frames and alive-counter gaps. See the module docs.
#[derive(Clone, Debug)]
pub struct StandDevice {
    db: Database,
    cmd: Vec<DevCmd>,
    counters: Vec<DevCounter>,
    read_messages: Vec<CmdMessage>,
    read_signals: Vec<DevRead>,
    out_of_range: Vec<Option<OutOfRangeBits>>,
    unknown_id: Option<CanId>,
    mode_speed: f64,
    mode_torque: f64,
    command: StandCommand,
    command_at: Option<Instant>,
    bad_frames: BadFrameCounts,
    alive_counter_errors: u64,
}

impl StandInterface {
    /// The far end of this interface: a device that decodes this interface's command frames
    /// and encodes the reading frames it expects. Allocates; call once at start-up.
    ///
    /// Fails if the readings span more than [`MAX_COMMAND_MESSAGES`] messages.
    pub fn device(&self) -> Result<StandDevice, SetupError> {
        let db = self.db.clone();
        let cmd = self
            .cmd_signals
            .iter()
            .map(|c| DevCmd {
                message: self.cmd_messages[c.slot].index,
                signal: c.signal,
                field: c.field,
                si_per_unit: c.si_per_unit,
            })
            .collect();
        let counters = self
            .cmd_signals
            .iter()
            .filter_map(|c| match c.field {
                CmdField::Counter(i) => Some(DevCounter {
                    message: self.cmd_messages[c.slot].index,
                    signal: c.signal,
                    min: self.counters[i].min,
                    span: self.counters[i].span,
                    last: None,
                }),
                _ => None,
            })
            .collect();
        let mut read_messages: Vec<CmdMessage> = Vec::new();
        let mut read_signals = Vec::new();
        for r in &self.read_signals {
            let slot = match read_messages.iter().position(|m| m.index == r.message) {
                Some(p) => p,
                None => {
                    if read_messages.len() == MAX_COMMAND_MESSAGES {
                        let sig = &db.messages()[r.message].signals()[r.signal];
                        return Err(SetupError::BadMapping {
                            dbc: db.path().to_path_buf(),
                            signal: format!("{}.{}", sig.message_name(), sig.name()),
                            role: "readings",
                            reason: format!(
                                "readings span more than {MAX_COMMAND_MESSAGES} messages"
                            ),
                        });
                    }
                    let mut template = [0u8; CAN_MAX_DATA_BYTES];
                    for s in db.messages()[r.message].signals() {
                        // A failure leaves raw 0, as for command templates.
                        let _ = s.encode(&mut template, 0f64.clamp(s.min(), s.max()));
                    }
                    read_messages.push(CmdMessage {
                        index: r.message,
                        template,
                    });
                    read_messages.len() - 1
                }
            };
            read_signals.push(DevRead {
                slot,
                signal: r.signal,
                field: r.field,
                si_per_unit: r.si_per_unit,
            });
        }
        let out_of_range = read_messages
            .iter()
            .map(|m| {
                // Prefer the torque sensor (the value the unit trusts most), then any mapped
                // reading, then any signal of the message.
                let signals = db.messages()[m.index].signals();
                let mapped = |field: Option<ReadField>| {
                    self.read_signals
                        .iter()
                        .filter(|r| r.message == m.index && field.is_none_or(|f| r.field == f))
                        .map(|r| r.signal)
                        .collect::<Vec<_>>()
                };
                let mut order = mapped(Some(ReadField::TorqueSensor));
                order.extend(mapped(None));
                order.extend(0..signals.len());
                order.into_iter().find_map(|si| {
                    out_of_range_bits(&signals[si]).map(|bits| OutOfRangeBits { signal: si, bits })
                })
            })
            .collect();
        let unknown_id = (0..=CanId::STANDARD_MAX)
            .rev()
            .map(CanId::Standard)
            .find(|id| db.message_index_by_id(*id).is_none());
        Ok(StandDevice {
            db,
            cmd,
            counters,
            read_messages,
            read_signals,
            out_of_range,
            unknown_id,
            mode_speed: self.mode_speed,
            mode_torque: self.mode_torque,
            command: StandCommand::default(),
            command_at: None,
            bad_frames: BadFrameCounts::default(),
            alive_counter_errors: 0,
        })
    }
}

/// Raw bits of `s` whose physical value lies outside its DBC range, if its width allows one.
fn out_of_range_bits(s: &SignalCodec) -> Option<u64> {
    let (raw_min, raw_max) = s.raw_limits();
    [raw_max, raw_min]
        .into_iter()
        .find(|raw| !s.in_range(raw * s.factor() + s.offset()))
        .map(|raw| {
            let bits = if s.is_signed() {
                (raw as i64) as u64
            } else {
                raw as u64
            };
            let mask = if s.size_bits() == 64 {
                u64::MAX
            } else {
                (1u64 << s.size_bits()) - 1
            };
            bits & mask
        })
}

impl StandDevice {
    /// The DBC behind this device.
    pub fn database(&self) -> &Database {
        &self.db
    }

    /// Takes one frame from the bus: checks it against the DBC (id, DLC, data frame, ranges)
    /// and, if it is a command message of the mapping, updates [`Self::command`] and checks its
    /// alive counters. Returns whether the frame carried mapped commands. A rejected frame
    /// changes nothing and is counted in [`Self::bad_frames`]. A mode value that is none of
    /// the mapping's mode values is taken as standby. Never allocates.
    pub fn on_frame(&mut self, frame: &CanFrame, now: Instant) -> Result<bool, FrameError> {
        let mut values = [0f64; MAX_SIGNALS_PER_MESSAGE];
        let index = self
            .db
            .decode_counted(frame, &mut values, &mut self.bad_frames)?;
        let mut used = false;
        for c in self.cmd.iter().filter(|c| c.message == index) {
            used = true;
            let v = values[c.signal];
            match c.field {
                CmdField::SpeedSetpoint => {
                    self.command.dyno_speed_setpoint_radps = v * c.si_per_unit;
                }
                CmdField::AccelSetpoint => {
                    self.command.dyno_accel_setpoint_radps2 = v * c.si_per_unit;
                }
                CmdField::TorqueSetpoint => {
                    self.command.dyno_torque_setpoint_nm = v * c.si_per_unit;
                }
                CmdField::PuTorque => self.command.pu_torque_request_nm = v * c.si_per_unit,
                CmdField::Mode => {
                    self.command.dyno_mode = if v == self.mode_speed {
                        DriveMode::Control(DynoMode::Speed)
                    } else if v == self.mode_torque {
                        DriveMode::Control(DynoMode::Torque)
                    } else {
                        DriveMode::Standby
                    };
                }
                CmdField::Counter(_) => {}
            }
        }
        for k in self.counters.iter_mut().filter(|k| k.message == index) {
            let value = (values[k.signal] - k.min).round().max(0.0) as u64;
            if let Some(last) = k.last
                && value != (last + 1) % k.span
            {
                self.alive_counter_errors = self.alive_counter_errors.saturating_add(1);
            }
            k.last = Some(value);
        }
        if used {
            self.command_at = Some(now);
        }
        Ok(used)
    }

    /// The latest command, in SI units (all zero, speed mode, until a first frame arrives;
    /// each message's signals update when that message arrives).
    pub fn command(&self) -> &StandCommand {
        &self.command
    }

    /// When the latest valid command frame arrived (the caller's clock), if any.
    pub fn command_received_at(&self) -> Option<Instant> {
        self.command_at
    }

    /// Encodes the readings into `out`, one frame per reading message (in the order the
    /// mapping names its readings). Values are converted to the DBC's units and, like a
    /// sensor at full scale, limited to each signal's DBC range; unmapped signals of those
    /// messages carry their in-range value nearest 0. Fails only for a value that is not
    /// finite. Never allocates.
    pub fn encode_readings(
        &self,
        readings: &DeviceReadings,
        out: &mut ReadingFrames,
    ) -> Result<(), FrameError> {
        let mut data = [[0u8; CAN_MAX_DATA_BYTES]; MAX_COMMAND_MESSAGES];
        for (d, m) in data.iter_mut().zip(&self.read_messages) {
            *d = m.template;
        }
        for r in &self.read_signals {
            let value = match r.field {
                ReadField::TorqueSensor => readings.torque_sensor_nm / r.si_per_unit,
                ReadField::ShaftSpeed => readings.shaft_speed_radps / r.si_per_unit,
                ReadField::DynoTorque => readings.dyno_torque_nm / r.si_per_unit,
                ReadField::DynoStatus => readings.dyno_status_bits as f64,
                ReadField::DynoFault => readings.dyno_fault_bits as f64,
                ReadField::PuFault => readings.pu_fault_bits as f64,
            };
            let sig = &self.db.messages()[self.read_messages[r.slot].index].signals()[r.signal];
            let value = if value.is_nan() {
                value
            } else {
                value.clamp(sig.min(), sig.max())
            };
            sig.encode(&mut data[r.slot], value)?;
        }
        for (i, m) in self.read_messages.iter().enumerate() {
            out.frames[i] = crate::codec::frame_from(&self.db.messages()[m.index], &data[i]);
        }
        out.len = self.read_messages.len();
        Ok(())
    }

    /// A deliberately malformed variant of `good` (one of this device's reading frames), for
    /// fault-injection tests: [`BadFrameKind::WrongDlc`] (one byte short, or one long when
    /// empty), [`BadFrameKind::UnknownId`] (an 11-bit id the DBC does not define),
    /// [`BadFrameKind::OutOfRange`] (a signal — the torque sensor where possible — set to raw
    /// bits outside its DBC range) or [`BadFrameKind::Remote`]. `None` where the DBC makes that
    /// kind impossible (every raw value of the message in range, every id used) and for
    /// [`BadFrameKind::Other`]. Never allocates.
    pub fn malformed(&self, kind: BadFrameKind, good: &CanFrame) -> Option<CanFrame> {
        match kind {
            BadFrameKind::WrongDlc => {
                let len = usize::from(good.len());
                let wrong = if len == 0 { 1 } else { len - 1 };
                CanFrame::new(good.id(), &good.data_padded()[..wrong])
            }
            BadFrameKind::UnknownId => self
                .unknown_id
                .and_then(|id| CanFrame::new(id, good.data())),
            BadFrameKind::OutOfRange => {
                let index = self.db.message_index_by_id(good.id())?;
                let slot = self.read_messages.iter().position(|m| m.index == index)?;
                let oor = self.out_of_range[slot]?;
                let mut data = *good.data_padded();
                self.db.messages()[index].signals()[oor.signal].insert_bits(&mut data, oor.bits);
                Some(CanFrame::from_padded(good.id(), good.len(), data))
            }
            BadFrameKind::Remote => CanFrame::new_remote(good.id(), good.len()),
            BadFrameKind::Other => None,
        }
    }

    /// Identifiers of the command messages this device listens to (for receive filters).
    pub fn command_ids(&self) -> Vec<CanId> {
        let mut ids: Vec<CanId> = self
            .cmd
            .iter()
            .map(|c| self.db.messages()[c.message].id())
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// Rejected received frames since set-up, per kind.
    pub fn bad_frames(&self) -> &BadFrameCounts {
        &self.bad_frames
    }

    /// Command frames whose alive counter did not advance by exactly one (mod its range)
    /// since the previous frame of the same message: lost or repeated commands.
    pub fn alive_counter_errors(&self) -> u64 {
        self.alive_counter_errors
    }
}
