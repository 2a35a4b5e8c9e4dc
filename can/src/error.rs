//! Errors: [`FrameError`] for encoding and decoding frames (the per-tick path, never allocates),
//! [`SetupError`] for loading a DBC and resolving a mapping (start-up only), and
//! [`BadFrameCounts`], the per-kind tally of rejected frames a unit reports.

use std::path::PathBuf;
use std::sync::Arc;

use crate::frame::CanId;

/// Why a frame could not be encoded or a received frame was rejected.
///
/// Constructing one never allocates (names are shared `Arc<str>` from set-up), so it is safe to
/// build on every tick. A rejected frame is never partly applied: either every signal of the
/// frame is in range and used, or none is.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FrameError {
    /// The received frame's identifier is not a message of the DBC.
    #[error("unknown CAN id {id}")]
    UnknownId {
        /// The identifier received.
        id: CanId,
    },
    /// The received frame's length differs from the DBC's message size.
    #[error("message {message} ({id}): DLC {actual}, the DBC says {expected}")]
    WrongDlc {
        /// The identifier received.
        id: CanId,
        /// The message name in the DBC.
        message: Arc<str>,
        /// Payload length the DBC defines, in bytes.
        expected: u8,
        /// Payload length received, in bytes.
        actual: u8,
    },
    /// A remote (RTR) frame arrived where the DBC defines a data frame; it carries no values.
    #[error("message {message} ({id}): remote frame where data was expected")]
    RemoteFrame {
        /// The identifier received.
        id: CanId,
        /// The message name in the DBC.
        message: Arc<str>,
    },
    /// A signal's physical value (decoded, or requested for encoding) lies outside the DBC's
    /// `[min|max]`. Value and limits are in the signal's DBC unit (e.g. rpm, not rad/s).
    #[error("signal {message}.{signal}: {value} {unit} outside [{min}, {max}]")]
    OutOfRange {
        /// The message name in the DBC.
        message: Arc<str>,
        /// The signal name in the DBC.
        signal: Arc<str>,
        /// The offending physical value, in the signal's DBC unit.
        value: f64,
        /// The DBC's minimum, in the signal's DBC unit.
        min: f64,
        /// The DBC's maximum, in the signal's DBC unit.
        max: f64,
        /// The signal's unit as written in the DBC.
        unit: Arc<str>,
    },
    /// A value to encode is NaN or infinite.
    #[error("signal {message}.{signal}: value to encode is not finite ({value})")]
    NotFinite {
        /// The message name in the DBC.
        message: Arc<str>,
        /// The signal name in the DBC.
        signal: Arc<str>,
        /// The value that was passed.
        value: f64,
    },
    /// A value is within the DBC's `[min|max]` (or the DBC gives none) but its raw value does
    /// not fit the signal's bit width: the DBC's range and layout disagree.
    #[error("signal {message}.{signal}: raw value {raw} does not fit {bits} bits")]
    RawOverflow {
        /// The message name in the DBC.
        message: Arc<str>,
        /// The signal name in the DBC.
        signal: Arc<str>,
        /// The raw value `round((value - offset) / factor)` that did not fit.
        raw: f64,
        /// The signal's width in bits.
        bits: u8,
    },
    /// `encode` was given a different number of values than the message has signals.
    #[error("message {message}: {actual} values given for {expected} signals")]
    ValueCount {
        /// The message name in the DBC.
        message: Arc<str>,
        /// Number of signals in the message.
        expected: usize,
        /// Number of values passed.
        actual: usize,
    },
    /// `encode` was given a message index the database does not have.
    #[error("no message with index {index} in the DBC")]
    NoSuchMessage {
        /// The index passed.
        index: usize,
    },
    /// The command asks for torque mode but the mapping names no dyno torque setpoint signal.
    #[error("torque mode requested, but the CAN mapping names no dyno torque setpoint signal")]
    TorqueModeUnmapped,
}

impl FrameError {
    /// The kind of the error, for counting.
    pub fn kind(&self) -> BadFrameKind {
        match self {
            Self::UnknownId { .. } => BadFrameKind::UnknownId,
            Self::WrongDlc { .. } => BadFrameKind::WrongDlc,
            Self::RemoteFrame { .. } => BadFrameKind::Remote,
            Self::OutOfRange { .. } => BadFrameKind::OutOfRange,
            Self::NotFinite { .. }
            | Self::RawOverflow { .. }
            | Self::ValueCount { .. }
            | Self::NoSuchMessage { .. }
            | Self::TorqueModeUnmapped => BadFrameKind::Other,
        }
    }
}

/// The kinds of rejected received frames that are counted separately.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BadFrameKind {
    /// Identifier not in the DBC.
    UnknownId,
    /// Length differs from the DBC.
    WrongDlc,
    /// A remote frame where data was expected.
    Remote,
    /// A signal outside its DBC range.
    OutOfRange,
    /// Anything else (cannot come from decoding a received frame; kept for completeness).
    Other,
}

/// How many received frames were rejected, per kind, since set-up.
///
/// Plain counters (no allocation); a unit reports them, e.g. in its status or at the end of a
/// run. Saturating, so they never wrap.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadFrameCounts {
    /// Frames whose id is not in the DBC.
    pub unknown_id: u64,
    /// Frames whose length differs from the DBC.
    pub wrong_dlc: u64,
    /// Remote frames where data was expected.
    pub remote: u64,
    /// Frames with at least one signal outside its DBC range.
    pub out_of_range: u64,
    /// Other rejections.
    pub other: u64,
}

impl BadFrameCounts {
    /// Counts one rejected frame.
    pub fn record(&mut self, error: &FrameError) {
        let slot = match error.kind() {
            BadFrameKind::UnknownId => &mut self.unknown_id,
            BadFrameKind::WrongDlc => &mut self.wrong_dlc,
            BadFrameKind::Remote => &mut self.remote,
            BadFrameKind::OutOfRange => &mut self.out_of_range,
            BadFrameKind::Other => &mut self.other,
        };
        *slot = slot.saturating_add(1);
    }

    /// All rejected frames.
    pub fn total(&self) -> u64 {
        self.unknown_id
            .saturating_add(self.wrong_dlc)
            .saturating_add(self.remote)
            .saturating_add(self.out_of_range)
            .saturating_add(self.other)
    }
}

/// Why a DBC could not be loaded or a [`crate::CanMapping`] does not fit it.
///
/// Every variant names the DBC file, so a config error points at the file to fix.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The DBC file could not be read.
    #[error("cannot read DBC file '{}': {source}", dbc.display())]
    ReadDbc {
        /// The DBC file.
        dbc: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The DBC text is not valid DBC syntax (the parser's message says where).
    #[error("DBC file '{}' does not parse: {reason}", dbc.display())]
    ParseDbc {
        /// The DBC file.
        dbc: PathBuf,
        /// The parser's message.
        reason: String,
    },
    /// The DBC defines something this codec does not handle (CAN FD sizes, float signals,
    /// signals outside their message, duplicate ids, …).
    #[error("DBC file '{}': {what}: {reason}", dbc.display())]
    Unsupported {
        /// The DBC file.
        dbc: PathBuf,
        /// The message or `message.signal` concerned.
        what: String,
        /// Why it is not supported.
        reason: String,
    },
    /// The mapping names a message that the DBC does not define.
    #[error("DBC file '{}': no message named {message:?} (needed for {role})", dbc.display())]
    MissingMessage {
        /// The DBC file.
        dbc: PathBuf,
        /// The message name the mapping gives.
        message: String,
        /// Which mapping entry names it (e.g. `dyno_speed_setpoint`).
        role: &'static str,
    },
    /// The mapping names a signal that the message does not have.
    #[error("DBC file '{}': message {message:?} has no signal {signal:?} (needed for {role})", dbc.display())]
    MissingSignal {
        /// The DBC file.
        dbc: PathBuf,
        /// The message name.
        message: String,
        /// The signal name the mapping gives.
        signal: String,
        /// Which mapping entry names it.
        role: &'static str,
    },
    /// A mapped signal's unit is not one this role accepts (e.g. a speed in `%`).
    #[error("DBC file '{}': signal {signal} has unit {unit:?}; {role} needs {expected}", dbc.display())]
    WrongUnit {
        /// The DBC file.
        dbc: PathBuf,
        /// The signal, as `MESSAGE.Signal`.
        signal: String,
        /// The unit the DBC gives.
        unit: String,
        /// Which mapping entry names it.
        role: &'static str,
        /// Units accepted for this role.
        expected: &'static str,
    },
    /// A mapped signal cannot serve its role (status bits with a factor, mode values outside
    /// the signal's range, a command signal in a received message, …).
    #[error("DBC file '{}': signal {signal} cannot be used for {role}: {reason}", dbc.display())]
    BadMapping {
        /// The DBC file.
        dbc: PathBuf,
        /// The signal, as `MESSAGE.Signal`.
        signal: String,
        /// Which mapping entry names it.
        role: &'static str,
        /// Why.
        reason: String,
    },
}
