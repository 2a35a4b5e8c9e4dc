//! The stand interface: which DBC signals carry a unit's commands and readings, and the
//! per-tick encode/decode between SI values and frames.
//!
//! A unit's config names its DBC and, by message and signal name, the signal for each role
//! ([`CanMapping`]). [`StandInterface::load`] resolves the names once, checks units and
//! ranges, and precomputes everything; after that [`StandInterface::encode_commands`] and
//! [`StandInterface::on_frame`] never allocate.
//!
//! Signs: speeds are positive in the shaft's forward direction; the power-unit torque request
//! and the torque sensor are positive when the power unit drives the dyno (motoring); the dyno
//! torque is positive when the dyno drives the shaft forward. A DBC whose device uses the other
//! sign is handled with `negate = true` on that signal.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use hilrig_stand::DynoMode;
use serde::Deserialize;

use crate::codec::{Database, MAX_SIGNALS_PER_MESSAGE, MessageIndex, SignalCodec};
use crate::error::{BadFrameCounts, FrameError, SetupError};
use crate::frame::{CAN_MAX_DATA_BYTES, CanFrame, CanId};

/// Most distinct messages the commands may be spread over.
pub const MAX_COMMAND_MESSAGES: usize = 8;

/// A signal named by its message and signal name in the DBC.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalName {
    /// Message name (`BO_ <id> <name>:`).
    pub message: String,
    /// Signal name (`SG_ <name> :`).
    pub signal: String,
    /// The device counts this quantity with the opposite sign to hilrig's convention
    /// (see the module docs); the interface flips it both ways. Only for speeds and torques.
    #[serde(default)]
    pub negate: bool,
}

/// A signal sent with a fixed physical value in a command message (e.g. an inverter's enable
/// bit), in the signal's DBC unit.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignalConstant {
    /// Message name.
    pub message: String,
    /// Signal name.
    pub signal: String,
    /// Value to send, in the signal's DBC unit.
    pub value: f64,
}

/// For one unit: the DBC file and which of its signals carry each command and reading.
///
/// Deserialisable from a config (unknown keys rejected), e.g. in TOML:
///
/// ```toml
/// dbc = "stand.dbc"
/// dyno_speed_setpoint = { message = "DYNO_CMD", signal = "DynoSpeedSetpoint" }
/// dyno_mode = { message = "DYNO_CMD", signal = "DynoMode" }
/// dyno_mode_speed_value = 1
/// dyno_mode_torque_value = 2
/// pu_torque_request = { message = "INV_CMD", signal = "InvTorqueRequest" }
/// torque_sensor = { message = "FLANGE_DATA", signal = "FlangeTorque" }
/// shaft_speed = { message = "FLANGE_DATA", signal = "FlangeSpeed" }
/// ```
///
/// Speed signals must have unit rad/s or rpm, torque signals N·m (or kN·m); the interface
/// converts to and from SI with the DBC's factor, offset and unit.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanMapping {
    /// The DBC file; relative paths resolve from the config file's folder.
    pub dbc: PathBuf,
    /// Dyno drive speed setpoint (sent; rad/s or rpm in the DBC).
    pub dyno_speed_setpoint: SignalName,
    /// Derivative of the speed setpoint (sent; rad/s² or rpm/s), for drives that extrapolate
    /// the setpoint between frames or feed the acceleration forward. Optional: without it the
    /// drive sees a setpoint staircase at the tick rate.
    #[serde(default)]
    pub dyno_accel_setpoint: Option<SignalName>,
    /// Dyno drive control-mode selector (sent).
    pub dyno_mode: SignalName,
    /// Value of `dyno_mode` that selects speed control, in the signal's DBC unit.
    pub dyno_mode_speed_value: f64,
    /// Value of `dyno_mode` that selects torque control.
    pub dyno_mode_torque_value: f64,
    /// Value of `dyno_mode` that puts the drive in standby, if it has one.
    #[serde(default)]
    pub dyno_mode_standby_value: Option<f64>,
    /// Dyno drive torque setpoint for torque mode (sent; N·m). Without it torque mode is
    /// refused at encode time.
    #[serde(default)]
    pub dyno_torque_setpoint: Option<SignalName>,
    /// Power-unit torque request (sent; N·m).
    pub pu_torque_request: SignalName,
    /// Alive counters in command messages, incremented once per
    /// [`StandInterface::encode_commands`] and wrapping within their DBC range.
    #[serde(default)]
    pub alive_counters: Vec<SignalName>,
    /// Signals of command messages sent with a fixed value (enable bits and the like).
    /// Other unmapped signals of command messages are sent at the in-range value nearest 0.
    #[serde(default)]
    pub command_constants: Vec<SignalConstant>,
    /// Shaft torque sensor (received; N·m).
    pub torque_sensor: SignalName,
    /// Shaft speed (received; rad/s or rpm).
    pub shaft_speed: SignalName,
    /// Dyno torque as the drive reports it (received; N·m).
    #[serde(default)]
    pub dyno_torque: Option<SignalName>,
    /// Dyno drive status bits (received; unsigned raw, factor 1, offset 0).
    #[serde(default)]
    pub dyno_status: Option<SignalName>,
    /// Dyno drive fault bits (received; non-zero = fault).
    #[serde(default)]
    pub dyno_fault: Option<SignalName>,
    /// Power-unit (inverter) fault bits (received; non-zero = fault).
    #[serde(default)]
    pub pu_fault: Option<SignalName>,
}

impl CanMapping {
    /// The DBC path, resolved against `base_dir` (the config file's folder) when relative.
    pub fn dbc_path(&self, base_dir: &Path) -> PathBuf {
        if self.dbc.is_absolute() {
            self.dbc.clone()
        } else {
            base_dir.join(&self.dbc)
        }
    }
}

/// What the dyno drive is told to do: control the shaft in a [`DynoMode`] (the stand's own
/// notion of speed or torque control), or stand by. Sent as the `dyno_mode` signal's value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveMode {
    /// Track the speed setpoint ([`DynoMode::Speed`], the method's default) or apply the torque
    /// setpoint ([`DynoMode::Torque`]).
    Control(DynoMode),
    /// Drive in standby (needs `dyno_mode_standby_value`; otherwise encoded as speed mode).
    Standby,
}

impl Default for DriveMode {
    /// Speed control.
    fn default() -> Self {
        DriveMode::Control(DynoMode::Speed)
    }
}

/// What the unit commands on one tick, in SI units.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StandCommand {
    /// Dyno control mode, or standby (the mapping's `dyno_mode` signal).
    pub dyno_mode: DriveMode,
    /// Shaft speed setpoint, rad/s, forward positive (sent in every mode).
    pub dyno_speed_setpoint_radps: f64,
    /// Derivative of the speed setpoint, rad/s², forward positive (sent when mapped).
    pub dyno_accel_setpoint_radps2: f64,
    /// Dyno torque setpoint for torque mode, N·m (sent when mapped).
    pub dyno_torque_setpoint_nm: f64,
    /// Power-unit torque request, N·m, positive = motoring.
    pub pu_torque_request_nm: f64,
}

/// The range each command can carry, in SI units (see [`StandInterface::command_limits`]).
/// Each pair is `(min, max)`; `None` when the mapping has no such signal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandLimits {
    /// Speed setpoint range, rad/s.
    pub dyno_speed_setpoint_radps: (f64, f64),
    /// Speed-setpoint derivative range, rad/s², if mapped.
    pub dyno_accel_setpoint_radps2: Option<(f64, f64)>,
    /// Dyno torque setpoint range (torque mode), N·m, if mapped.
    pub dyno_torque_setpoint_nm: Option<(f64, f64)>,
    /// Power-unit torque request range, N·m.
    pub pu_torque_request_nm: (f64, f64),
}

impl CommandLimits {
    /// `value` limited to `range` (NaN passes through, for the encoder to refuse).
    pub fn clamp(value: f64, range: (f64, f64)) -> f64 {
        if value < range.0 {
            range.0
        } else if value > range.1 {
            range.1
        } else {
            value
        }
    }
}

/// A received value and when the frame carrying it arrived (the caller's clock).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample<T> {
    /// The value, in the unit its field name says.
    pub value: T,
    /// When the frame was passed to [`StandInterface::on_frame`].
    pub received_at: Instant,
}

impl<T> Sample<T> {
    /// Age of the sample at `now` (zero if `now` is earlier).
    pub fn age(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.received_at)
    }
}

/// The latest valid readings, in SI units; `None` until a first valid frame arrives. Values
/// from rejected frames never get here.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StandReadings {
    /// Shaft torque sensor, N·m, positive = power unit drives the dyno.
    pub torque_sensor_nm: Option<Sample<f64>>,
    /// Shaft speed, rad/s, forward positive.
    pub shaft_speed_radps: Option<Sample<f64>>,
    /// Dyno torque reported by the drive, N·m.
    pub dyno_torque_nm: Option<Sample<f64>>,
    /// Dyno drive status bits, raw.
    pub dyno_status_bits: Option<Sample<u64>>,
    /// Dyno drive fault bits, raw; non-zero = fault.
    pub dyno_fault_bits: Option<Sample<u64>>,
    /// Power-unit fault bits, raw; non-zero = fault.
    pub pu_fault_bits: Option<Sample<u64>>,
}

impl StandReadings {
    /// Whether torque sensor and shaft speed (the two the loop needs) are both present and
    /// no older than `max_age` at `now`. A unit whose readings go stale must not feed them back.
    pub fn is_fresh(&self, now: Instant, max_age: Duration) -> bool {
        let fresh = |s: &Option<Sample<f64>>| s.is_some_and(|s| s.age(now) <= max_age);
        fresh(&self.torque_sensor_nm) && fresh(&self.shaft_speed_radps)
    }

    /// Whether any mapped fault word is non-zero.
    pub fn any_fault(&self) -> bool {
        let set = |s: &Option<Sample<u64>>| s.is_some_and(|s| s.value != 0);
        set(&self.dyno_fault_bits) || set(&self.pu_fault_bits)
    }
}

/// The command frames of one tick: a fixed-capacity list, reused every tick.
#[derive(Clone, Copy, Debug)]
pub struct CommandFrames {
    pub(crate) frames: [CanFrame; MAX_COMMAND_MESSAGES],
    pub(crate) len: usize,
}

impl Default for CommandFrames {
    fn default() -> Self {
        Self {
            frames: [CanFrame::from_padded(CanId::Standard(0), 0, [0; 8]); MAX_COMMAND_MESSAGES],
            len: 0,
        }
    }
}

impl CommandFrames {
    /// The frames to send, in mapping order (speed-setpoint message first).
    pub fn as_slice(&self) -> &[CanFrame] {
        &self.frames[..self.len]
    }
}

/// What [`StandInterface::on_frame`] did with a valid frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameUse {
    /// The frame carried mapped readings; they were updated.
    Readings(MessageIndex),
    /// A valid frame of the DBC that carries no mapped reading (e.g. another device's).
    Ignored(MessageIndex),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CmdField {
    SpeedSetpoint,
    AccelSetpoint,
    TorqueSetpoint,
    Mode,
    PuTorque,
    Counter(usize),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ReadField {
    TorqueSensor,
    ShaftSpeed,
    DynoTorque,
    DynoStatus,
    DynoFault,
    PuFault,
}

#[derive(Clone, Debug)]
pub(crate) struct CmdSignal {
    pub(crate) slot: usize,
    pub(crate) signal: usize,
    pub(crate) field: CmdField,
    /// SI units per DBC unit, with the sign flip folded in.
    pub(crate) si_per_unit: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct CmdMessage {
    pub(crate) index: MessageIndex,
    /// Payload with constants and unmapped signals already in place.
    pub(crate) template: [u8; CAN_MAX_DATA_BYTES],
}

#[derive(Clone, Debug)]
pub(crate) struct ReadSignal {
    pub(crate) message: MessageIndex,
    pub(crate) signal: usize,
    pub(crate) field: ReadField,
    pub(crate) si_per_unit: f64,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Counter {
    pub(crate) min: f64,
    pub(crate) span: u64,
    next: u64,
}

/// A unit's CAN view of its stand: encodes commands, decodes and checks readings, counts bad
/// frames. Built once by [`Self::load`]; the per-tick calls never allocate.
#[derive(Clone, Debug)]
pub struct StandInterface {
    pub(crate) db: Database,
    pub(crate) cmd_messages: Vec<CmdMessage>,
    pub(crate) cmd_signals: Vec<CmdSignal>,
    pub(crate) read_signals: Vec<ReadSignal>,
    pub(crate) counters: Vec<Counter>,
    pub(crate) mode_speed: f64,
    pub(crate) mode_torque: f64,
    pub(crate) mode_standby: Option<f64>,
    readings: StandReadings,
    bad_frames: BadFrameCounts,
}

mod resolve;

use resolve::*;

impl StandInterface {
    /// Reads the mapping's DBC (relative to `base_dir`, the config file's folder) and resolves
    /// the mapping against it. Allocates; call once at start-up.
    pub fn load(mapping: &CanMapping, base_dir: &Path) -> Result<Self, SetupError> {
        let db = Database::load(&mapping.dbc_path(base_dir))?;
        Self::new(mapping, db)
    }

    /// Resolves `mapping` against an already parsed DBC.
    ///
    /// Checks: every named message and signal exists; speeds are in rad/s or rpm and torques
    /// in N·m; status, fault and counter signals are raw bits; mode values and constants are
    /// within their signal's range; no signal is mapped twice; no message carries both
    /// commands and readings; commands span at most [`MAX_COMMAND_MESSAGES`] messages.
    pub fn new(mapping: &CanMapping, db: Database) -> Result<Self, SetupError> {
        let mut r = Resolver {
            db: &db,
            used: Vec::new(),
        };
        let mut cmd_messages: Vec<CmdMessage> = Vec::new();
        let mut cmd_signals = Vec::new();
        let slot_of = |index: MessageIndex, cmd_messages: &mut Vec<CmdMessage>| {
            if let Some(p) = cmd_messages.iter().position(|c| c.index == index) {
                p
            } else {
                cmd_messages.push(CmdMessage {
                    index,
                    template: [0; CAN_MAX_DATA_BYTES],
                });
                cmd_messages.len() - 1
            }
        };

        let n = &mapping.dyno_speed_setpoint;
        let (m, s) = r.resolve(&n.message, &n.signal, "dyno_speed_setpoint")?;
        let k = r.scale(m, s, "dyno_speed_setpoint", n.negate, Quantity::Speed)?;
        cmd_signals.push(CmdSignal {
            slot: slot_of(m, &mut cmd_messages),
            signal: s,
            field: CmdField::SpeedSetpoint,
            si_per_unit: k,
        });

        if let Some(n) = &mapping.dyno_accel_setpoint {
            let (m, s) = r.resolve(&n.message, &n.signal, "dyno_accel_setpoint")?;
            let k = r.scale(m, s, "dyno_accel_setpoint", n.negate, Quantity::Accel)?;
            cmd_signals.push(CmdSignal {
                slot: slot_of(m, &mut cmd_messages),
                signal: s,
                field: CmdField::AccelSetpoint,
                si_per_unit: k,
            });
        }

        let n = &mapping.dyno_mode;
        let (m, s) = r.resolve(&n.message, &n.signal, "dyno_mode")?;
        if n.negate {
            return Err(r.bad(
                m,
                s,
                "dyno_mode",
                "negate applies only to speeds and torques".into(),
            ));
        }
        let values = [
            Some(mapping.dyno_mode_speed_value),
            Some(mapping.dyno_mode_torque_value),
            mapping.dyno_mode_standby_value,
        ];
        for v in values.into_iter().flatten() {
            let mut scratch = [0u8; CAN_MAX_DATA_BYTES];
            if let Err(e) = r.signal(m, s).encode(&mut scratch, v) {
                return Err(r.bad(m, s, "dyno_mode", format!("mode value {v}: {e}")));
            }
        }
        if mapping.dyno_mode_speed_value == mapping.dyno_mode_torque_value
            || mapping.dyno_mode_standby_value.is_some_and(|v| {
                v == mapping.dyno_mode_speed_value || v == mapping.dyno_mode_torque_value
            })
        {
            return Err(r.bad(m, s, "dyno_mode", "mode values must differ".into()));
        }
        cmd_signals.push(CmdSignal {
            slot: slot_of(m, &mut cmd_messages),
            signal: s,
            field: CmdField::Mode,
            si_per_unit: 1.0,
        });

        if let Some(n) = &mapping.dyno_torque_setpoint {
            let (m, s) = r.resolve(&n.message, &n.signal, "dyno_torque_setpoint")?;
            let k = r.scale(m, s, "dyno_torque_setpoint", n.negate, Quantity::Torque)?;
            cmd_signals.push(CmdSignal {
                slot: slot_of(m, &mut cmd_messages),
                signal: s,
                field: CmdField::TorqueSetpoint,
                si_per_unit: k,
            });
        }

        let n = &mapping.pu_torque_request;
        let (m, s) = r.resolve(&n.message, &n.signal, "pu_torque_request")?;
        let k = r.scale(m, s, "pu_torque_request", n.negate, Quantity::Torque)?;
        cmd_signals.push(CmdSignal {
            slot: slot_of(m, &mut cmd_messages),
            signal: s,
            field: CmdField::PuTorque,
            si_per_unit: k,
        });

        let mut counters = Vec::new();
        for n in &mapping.alive_counters {
            let (m, s) = r.resolve(&n.message, &n.signal, "alive_counters")?;
            r.raw_bits(m, s, "alive_counters", n.negate)?;
            let sig = r.signal(m, s);
            let span = (sig.max() - sig.min()).floor() + 1.0;
            if !(1.0..=1e15).contains(&span) {
                return Err(r.bad(
                    m,
                    s,
                    "alive_counters",
                    "range too wide for a counter".into(),
                ));
            }
            counters.push(Counter {
                min: sig.min().ceil(),
                span: span as u64,
                next: 0,
            });
            cmd_signals.push(CmdSignal {
                slot: slot_of(m, &mut cmd_messages),
                signal: s,
                field: CmdField::Counter(counters.len() - 1),
                si_per_unit: 1.0,
            });
        }

        let mut constants = Vec::new();
        for c in &mapping.command_constants {
            let (m, s) = r.resolve(&c.message, &c.signal, "command_constants")?;
            let mut scratch = [0u8; CAN_MAX_DATA_BYTES];
            if let Err(e) = r.signal(m, s).encode(&mut scratch, c.value) {
                return Err(r.bad(m, s, "command_constants", e.to_string()));
            }
            constants.push((m, s, c.value));
        }
        for &(m, s, _) in &constants {
            if !cmd_messages.iter().any(|c| c.index == m) {
                return Err(r.bad(
                    m,
                    s,
                    "command_constants",
                    "its message carries no mapped command".into(),
                ));
            }
        }
        if cmd_messages.len() > MAX_COMMAND_MESSAGES {
            let (m, s, role) = r.used[r.used.len() - 1];
            return Err(r.bad(
                m,
                s,
                role,
                format!("commands span more than {MAX_COMMAND_MESSAGES} messages"),
            ));
        }

        // Templates: constants, and every other unmapped signal at its in-range value nearest 0.
        for c in &mut cmd_messages {
            let msg = &db.messages()[c.index];
            for (si, sig) in msg.signals().iter().enumerate() {
                let value = constants
                    .iter()
                    .find(|&&(m, s, _)| m == c.index && s == si)
                    .map(|&(_, _, v)| v)
                    .unwrap_or_else(|| 0f64.clamp(sig.min(), sig.max()));
                // A failure leaves raw 0, the only choice left for a self-contradictory signal.
                let _ = sig.encode(&mut c.template, value);
            }
        }

        let mut read_signals = Vec::new();
        // (signal, role, field, Some(quantity) for SI quantities / None for raw bits)
        let reads: [(
            Option<&SignalName>,
            &'static str,
            ReadField,
            Option<Quantity>,
        ); 6] = [
            (
                Some(&mapping.torque_sensor),
                "torque_sensor",
                ReadField::TorqueSensor,
                Some(Quantity::Torque),
            ),
            (
                Some(&mapping.shaft_speed),
                "shaft_speed",
                ReadField::ShaftSpeed,
                Some(Quantity::Speed),
            ),
            (
                mapping.dyno_torque.as_ref(),
                "dyno_torque",
                ReadField::DynoTorque,
                Some(Quantity::Torque),
            ),
            (
                mapping.dyno_status.as_ref(),
                "dyno_status",
                ReadField::DynoStatus,
                None,
            ),
            (
                mapping.dyno_fault.as_ref(),
                "dyno_fault",
                ReadField::DynoFault,
                None,
            ),
            (
                mapping.pu_fault.as_ref(),
                "pu_fault",
                ReadField::PuFault,
                None,
            ),
        ];
        for (name, role, field, quantity) in reads {
            let Some(n) = name else { continue };
            let (m, s) = r.resolve(&n.message, &n.signal, role)?;
            if cmd_messages.iter().any(|c| c.index == m) {
                return Err(r.bad(m, s, role, "its message also carries commands".into()));
            }
            let si_per_unit = match quantity {
                Some(quantity) => r.scale(m, s, role, n.negate, quantity)?,
                None => {
                    r.raw_bits(m, s, role, n.negate)?;
                    1.0
                }
            };
            read_signals.push(ReadSignal {
                message: m,
                signal: s,
                field,
                si_per_unit,
            });
        }

        Ok(Self {
            cmd_messages,
            cmd_signals,
            read_signals,
            counters,
            mode_speed: mapping.dyno_mode_speed_value,
            mode_torque: mapping.dyno_mode_torque_value,
            mode_standby: mapping.dyno_mode_standby_value,
            readings: StandReadings::default(),
            bad_frames: BadFrameCounts::default(),
            db,
        })
    }

    /// The DBC behind this interface.
    pub fn database(&self) -> &Database {
        &self.db
    }

    /// Identifiers of the messages that carry mapped readings (for receive filters).
    pub fn reading_ids(&self) -> Vec<CanId> {
        let mut ids: Vec<CanId> = self
            .read_signals
            .iter()
            .map(|r| self.db.messages()[r.message].id())
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids
    }

    /// Identifiers of the messages [`Self::encode_commands`] produces, in its order.
    pub fn command_ids(&self) -> Vec<CanId> {
        self.cmd_messages
            .iter()
            .map(|c| self.db.messages()[c.index].id())
            .collect()
    }

    /// The range each command signal can carry, in SI units: the DBC's `[min|max]` converted
    /// with the signal's unit, sign flip applied. [`Self::encode_commands`] refuses values
    /// outside it, so a caller limits its setpoints to these first (and says so).
    pub fn command_limits(&self) -> CommandLimits {
        let range = |field: CmdField| {
            self.cmd_signals.iter().find(|c| c.field == field).map(|c| {
                let sig = &self.db.messages()[self.cmd_messages[c.slot].index].signals()[c.signal];
                let (a, b) = (sig.min() * c.si_per_unit, sig.max() * c.si_per_unit);
                (a.min(b), a.max(b))
            })
        };
        CommandLimits {
            // Both are mandatory in every mapping, so `new` always resolved them.
            dyno_speed_setpoint_radps: range(CmdField::SpeedSetpoint).unwrap_or((0.0, 0.0)),
            dyno_accel_setpoint_radps2: range(CmdField::AccelSetpoint),
            dyno_torque_setpoint_nm: range(CmdField::TorqueSetpoint),
            pu_torque_request_nm: range(CmdField::PuTorque).unwrap_or((0.0, 0.0)),
        }
    }

    /// Whether the mapping names a standby value for the dyno mode signal.
    pub fn has_standby(&self) -> bool {
        self.mode_standby.is_some()
    }

    /// Encodes one tick's command into `out` (one frame per command message). Values are
    /// converted from SI to the DBC units; a value outside its signal's DBC range is refused
    /// ([`FrameError::OutOfRange`], value in the DBC unit), never clamped — limit setpoints
    /// before. Alive counters advance only when encoding succeeds. Never allocates.
    pub fn encode_commands(
        &mut self,
        cmd: &StandCommand,
        out: &mut CommandFrames,
    ) -> Result<(), FrameError> {
        let mode_value = match cmd.dyno_mode {
            DriveMode::Control(DynoMode::Speed) => self.mode_speed,
            DriveMode::Control(DynoMode::Torque) => {
                if !self
                    .cmd_signals
                    .iter()
                    .any(|c| c.field == CmdField::TorqueSetpoint)
                {
                    return Err(FrameError::TorqueModeUnmapped);
                }
                self.mode_torque
            }
            DriveMode::Standby => self.mode_standby.unwrap_or(self.mode_speed),
        };
        let mut data = [[0u8; CAN_MAX_DATA_BYTES]; MAX_COMMAND_MESSAGES];
        for (d, c) in data.iter_mut().zip(&self.cmd_messages) {
            *d = c.template;
        }
        for c in &self.cmd_signals {
            let value = match c.field {
                CmdField::SpeedSetpoint => cmd.dyno_speed_setpoint_radps / c.si_per_unit,
                CmdField::AccelSetpoint => cmd.dyno_accel_setpoint_radps2 / c.si_per_unit,
                CmdField::TorqueSetpoint => cmd.dyno_torque_setpoint_nm / c.si_per_unit,
                CmdField::PuTorque => cmd.pu_torque_request_nm / c.si_per_unit,
                CmdField::Mode => mode_value,
                CmdField::Counter(i) => {
                    let k = self.counters[i];
                    k.min + (k.next % k.span) as f64
                }
            };
            let msg = &self.db.messages()[self.cmd_messages[c.slot].index];
            msg.signals()[c.signal].encode(&mut data[c.slot], value)?;
        }
        for k in &mut self.counters {
            k.next = (k.next + 1) % k.span;
        }
        for (i, c) in self.cmd_messages.iter().enumerate() {
            out.frames[i] = crate::codec::frame_from(&self.db.messages()[c.index], &data[i]);
        }
        out.len = self.cmd_messages.len();
        Ok(())
    }

    /// Takes one received frame: checks it against the DBC (id, DLC, data frame, every
    /// signal's range) and, if valid, updates the mapped readings with `now` as their time.
    /// A rejected frame changes no reading and is counted in [`Self::bad_frames`]; the error
    /// says why. Never allocates.
    pub fn on_frame(&mut self, frame: &CanFrame, now: Instant) -> Result<FrameUse, FrameError> {
        let mut values = [0f64; MAX_SIGNALS_PER_MESSAGE];
        let index = self
            .db
            .decode_counted(frame, &mut values, &mut self.bad_frames)?;
        let mut used = false;
        let signals = self.db.messages()[index].signals();
        for r in self.read_signals.iter().filter(|r| r.message == index) {
            used = true;
            let si = values[r.signal] * r.si_per_unit;
            let f = |value| {
                Some(Sample {
                    value,
                    received_at: now,
                })
            };
            let bits = || {
                Some(Sample {
                    value: signals[r.signal].extract_bits(frame.data_padded()),
                    received_at: now,
                })
            };
            match r.field {
                ReadField::TorqueSensor => self.readings.torque_sensor_nm = f(si),
                ReadField::ShaftSpeed => self.readings.shaft_speed_radps = f(si),
                ReadField::DynoTorque => self.readings.dyno_torque_nm = f(si),
                ReadField::DynoStatus => self.readings.dyno_status_bits = bits(),
                ReadField::DynoFault => self.readings.dyno_fault_bits = bits(),
                ReadField::PuFault => self.readings.pu_fault_bits = bits(),
            }
        }
        Ok(if used {
            FrameUse::Readings(index)
        } else {
            FrameUse::Ignored(index)
        })
    }

    /// The latest valid readings.
    pub fn readings(&self) -> &StandReadings {
        &self.readings
    }

    /// Rejected received frames since set-up, per kind.
    pub fn bad_frames(&self) -> &BadFrameCounts {
        &self.bad_frames
    }
}
