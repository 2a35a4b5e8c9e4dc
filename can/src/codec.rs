//! The DBC signal codec: a parsed DBC turned into fixed bit layouts, and frame encode/decode.
//!
//! Set-up ([`Database::from_dbc_text`]) allocates; [`Database::decode`],
//! [`Database::encode`] and the [`SignalCodec`] calls never do. A received frame is checked
//! against the DBC — id known, length equal to the message size, not a remote frame, every
//! signal within `[min|max]` — before any value of it is handed out.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use can_dbc::{
    ByteOrder, Dbc, MultiplexIndicator, NumericValue, SignalExtendedValueType, ValueType,
};

use crate::error::{BadFrameCounts, FrameError, SetupError};
use crate::frame::{CAN_MAX_DATA_BYTES, CanFrame, CanId};

/// Most signals a classic (8-byte) frame can hold: 64 one-bit signals.
pub const MAX_SIGNALS_PER_MESSAGE: usize = 64;

/// Bit order of a signal in the payload, as the DBC's `@1` / `@0` says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BitOrder {
    /// `@1`: little endian. The DBC start bit is the least significant bit.
    Intel,
    /// `@0`: big endian. The DBC start bit is the most significant bit, in the DBC's
    /// byte-wise "sawtooth" bit numbering.
    Motorola,
}

/// One signal's layout and scaling, ready to encode and decode.
///
/// `physical = raw · factor + offset`, in the DBC's `unit`.
#[derive(Clone, Debug)]
pub struct SignalCodec {
    name: Arc<str>,
    message: Arc<str>,
    unit: Arc<str>,
    order: BitOrder,
    /// Position of the signal's least significant bit in the payload read as one 64-bit
    /// integer (little endian for Intel, big endian for Motorola).
    shift: u8,
    size: u8,
    signed: bool,
    factor: f64,
    offset: f64,
    /// Physical range `[min, max]`; the whole raw range when the DBC gives `[0|0]`.
    min: f64,
    max: f64,
    /// Range check tolerance: a millionth of one raw step, for floating-point rounding.
    tolerance: f64,
    dbc_start_bit: u16,
    multiplexed: bool,
}

fn numeric(v: NumericValue) -> f64 {
    match v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

impl SignalCodec {
    fn from_dbc(
        dbc_path: &Path,
        message: &Arc<str>,
        message_bytes: u8,
        s: &can_dbc::Signal,
        float: bool,
    ) -> Result<Self, SetupError> {
        let what = format!("{message}.{}", s.name);
        let unsupported = |reason: String| SetupError::Unsupported {
            dbc: dbc_path.to_path_buf(),
            what: what.clone(),
            reason,
        };
        if float {
            return Err(unsupported(
                "IEEE float signals (SIG_VALTYPE_) are not supported".into(),
            ));
        }
        if s.size == 0 || s.size > 64 {
            return Err(unsupported(format!("size {} bits, must be 1..=64", s.size)));
        }
        if !(s.factor.is_finite() && s.factor != 0.0 && s.offset.is_finite()) {
            return Err(unsupported(format!(
                "factor {} / offset {} (factor must be finite and non-zero)",
                s.factor, s.offset
            )));
        }
        let size = s.size as u32;
        let message_bits = u64::from(message_bytes) * 8;
        let (order, shift) = match s.byte_order {
            ByteOrder::LittleEndian => {
                if s.start_bit + u64::from(size) > message_bits {
                    return Err(unsupported(format!(
                        "bits {}..{} lie outside the {message_bytes}-byte message",
                        s.start_bit,
                        s.start_bit + u64::from(size)
                    )));
                }
                (BitOrder::Intel, s.start_bit as u8)
            }
            ByteOrder::BigEndian => {
                // Sawtooth numbering → linear big-endian index (0 = MSB of byte 0).
                let msb_linear = (s.start_bit / 8) * 8 + (7 - s.start_bit % 8);
                let lsb_linear = msb_linear + u64::from(size) - 1;
                if s.start_bit >= message_bits || lsb_linear >= message_bits {
                    return Err(unsupported(format!(
                        "Motorola start bit {} with {size} bits runs past the {message_bytes}-byte message",
                        s.start_bit
                    )));
                }
                (BitOrder::Motorola, (63 - lsb_linear) as u8)
            }
        };
        let signed = s.value_type == ValueType::Signed;
        let (raw_min, raw_max) = raw_limits(size as u8, signed);
        let (mut min, mut max) = (numeric(s.min), numeric(s.max));
        if min == 0.0 && max == 0.0 {
            // DBC convention: [0|0] means "no range given": the raw range is the range.
            let a = raw_min * s.factor + s.offset;
            let b = raw_max * s.factor + s.offset;
            (min, max) = (a.min(b), a.max(b));
        }
        if !(min.is_finite() && max.is_finite()) || min > max {
            return Err(unsupported(format!(
                "range [{min}|{max}] is empty or not finite"
            )));
        }
        Ok(Self {
            name: Arc::from(s.name.as_str()),
            message: message.clone(),
            unit: Arc::from(s.unit.as_str()),
            order,
            shift,
            size: size as u8,
            signed,
            factor: s.factor,
            offset: s.offset,
            min,
            max,
            tolerance: s.factor.abs() * 1e-6,
            dbc_start_bit: s.start_bit as u16,
            multiplexed: !matches!(s.multiplexer_indicator, MultiplexIndicator::Plain),
        })
    }

    /// The signal's name in the DBC.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The name of the message that carries it.
    pub fn message_name(&self) -> &str {
        &self.message
    }
    /// The physical unit as written in the DBC (e.g. `"rpm"`, `"Nm"`; may be empty).
    pub fn unit(&self) -> &str {
        &self.unit
    }
    /// Intel or Motorola.
    pub fn bit_order(&self) -> BitOrder {
        self.order
    }
    /// The start bit as the DBC writes it.
    pub fn dbc_start_bit(&self) -> u16 {
        self.dbc_start_bit
    }
    /// Width in bits, 1..=64.
    pub fn size_bits(&self) -> u8 {
        self.size
    }
    /// Whether the raw value is two's-complement signed.
    pub fn is_signed(&self) -> bool {
        self.signed
    }
    /// Scale: physical units per raw step.
    pub fn factor(&self) -> f64 {
        self.factor
    }
    /// Physical value at raw 0.
    pub fn offset(&self) -> f64 {
        self.offset
    }
    /// Smallest accepted physical value, in [`Self::unit`].
    pub fn min(&self) -> f64 {
        self.min
    }
    /// Largest accepted physical value, in [`Self::unit`].
    pub fn max(&self) -> f64 {
        self.max
    }
    /// Whether this is a multiplexed signal (present only for some multiplexor values); the
    /// codec leaves those out of range checks and encodes them as raw 0.
    pub fn is_multiplexed(&self) -> bool {
        self.multiplexed
    }
    /// Smallest and largest raw value the bit width holds.
    pub fn raw_limits(&self) -> (f64, f64) {
        raw_limits(self.size, self.signed)
    }

    fn mask(&self) -> u64 {
        if self.size == 64 {
            u64::MAX
        } else {
            (1u64 << self.size) - 1
        }
    }

    /// The signal's raw bits from an 8-byte (zero-padded) payload, unsigned, not sign-extended.
    pub fn extract_bits(&self, data: &[u8; CAN_MAX_DATA_BYTES]) -> u64 {
        let word = match self.order {
            BitOrder::Intel => u64::from_le_bytes(*data),
            BitOrder::Motorola => u64::from_be_bytes(*data),
        };
        (word >> self.shift) & self.mask()
    }

    /// Writes the raw bits `bits` (low `size` bits used) into the payload, leaving other bits.
    pub fn insert_bits(&self, data: &mut [u8; CAN_MAX_DATA_BYTES], bits: u64) {
        let mask = self.mask() << self.shift;
        let value = (bits << self.shift) & mask;
        match self.order {
            BitOrder::Intel => {
                let word = (u64::from_le_bytes(*data) & !mask) | value;
                *data = word.to_le_bytes();
            }
            BitOrder::Motorola => {
                let word = (u64::from_be_bytes(*data) & !mask) | value;
                *data = word.to_be_bytes();
            }
        }
    }

    /// The raw value as a number: sign-extended when the signal is signed.
    pub fn raw_value(&self, data: &[u8; CAN_MAX_DATA_BYTES]) -> f64 {
        let bits = self.extract_bits(data);
        if self.signed {
            let unused = 64 - u32::from(self.size);
            (((bits << unused) as i64) >> unused) as f64
        } else {
            bits as f64
        }
    }

    /// The physical value (`raw · factor + offset`), without a range check.
    pub fn decode_unchecked(&self, data: &[u8; CAN_MAX_DATA_BYTES]) -> f64 {
        self.raw_value(data) * self.factor + self.offset
    }

    /// Whether `value` (physical, in [`Self::unit`]) lies within `[min, max]`.
    pub fn in_range(&self, value: f64) -> bool {
        value >= self.min - self.tolerance && value <= self.max + self.tolerance
    }

    /// The physical value, checked against the DBC range.
    pub fn decode(&self, data: &[u8; CAN_MAX_DATA_BYTES]) -> Result<f64, FrameError> {
        let value = self.decode_unchecked(data);
        if self.in_range(value) {
            Ok(value)
        } else {
            Err(self.out_of_range(value))
        }
    }

    fn out_of_range(&self, value: f64) -> FrameError {
        FrameError::OutOfRange {
            message: self.message.clone(),
            signal: self.name.clone(),
            value,
            min: self.min,
            max: self.max,
            unit: self.unit.clone(),
        }
    }

    /// Encodes `value` (physical, in [`Self::unit`]) into the payload, rounding to the nearest
    /// raw step. Values outside `[min, max]` are refused, not clamped: limiting a setpoint is
    /// the caller's decision.
    pub fn encode(
        &self,
        data: &mut [u8; CAN_MAX_DATA_BYTES],
        value: f64,
    ) -> Result<(), FrameError> {
        if !value.is_finite() {
            return Err(FrameError::NotFinite {
                message: self.message.clone(),
                signal: self.name.clone(),
                value,
            });
        }
        if !self.in_range(value) {
            return Err(self.out_of_range(value));
        }
        let raw = ((value - self.offset) / self.factor).round();
        let (raw_min, raw_max) = self.raw_limits();
        if raw < raw_min || raw > raw_max {
            return Err(FrameError::RawOverflow {
                message: self.message.clone(),
                signal: self.name.clone(),
                raw,
                bits: self.size,
            });
        }
        let bits = if self.signed {
            (raw as i64) as u64
        } else {
            raw as u64
        };
        self.insert_bits(data, bits);
        Ok(())
    }
}

fn raw_limits(size: u8, signed: bool) -> (f64, f64) {
    let size = u32::from(size);
    if signed {
        let half = 2f64.powi(size as i32 - 1);
        (-half, half - 1.0)
    } else {
        (0.0, 2f64.powi(size as i32) - 1.0)
    }
}

/// One DBC message: id, size and signals.
#[derive(Clone, Debug)]
pub struct MessageCodec {
    id: CanId,
    name: Arc<str>,
    size: u8,
    transmitter: Option<String>,
    signals: Vec<SignalCodec>,
}

impl MessageCodec {
    /// The CAN identifier.
    pub fn id(&self) -> CanId {
        self.id
    }
    /// The message name in the DBC.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Payload size in bytes (the DLC every frame of it must have).
    pub fn size_bytes(&self) -> u8 {
        self.size
    }
    /// The transmitting node, if the DBC names one.
    pub fn transmitter(&self) -> Option<&str> {
        self.transmitter.as_deref()
    }
    /// The signals, in DBC order (the order of `values` in encode/decode).
    pub fn signals(&self) -> &[SignalCodec] {
        &self.signals
    }
    /// Index of the signal called `name`.
    pub fn signal_index(&self, name: &str) -> Option<usize> {
        self.signals.iter().position(|s| &*s.name == name)
    }
}

/// Index of a message in a [`Database`] (stable for the database's life).
pub type MessageIndex = usize;

/// All messages of one DBC file, with lookup by id and name.
#[derive(Clone, Debug)]
pub struct Database {
    path: PathBuf,
    messages: Vec<MessageCodec>,
    /// `(CanId, index)` sorted by id, for binary search on receive.
    by_id: Vec<(CanId, MessageIndex)>,
}

impl Database {
    /// Reads and parses a DBC file: UTF-8, or else cp1252 (what most DBC editors write).
    pub fn load(path: &Path) -> Result<Self, SetupError> {
        let text = read_dbc_text(path)?;
        Self::from_dbc_text(&text, path)
    }

    /// Parses DBC text; `path` only names the source in errors.
    ///
    /// Every message must fit classic CAN (≤ 8 bytes) and every signal must lie inside its
    /// message, be an integer signal and have a usable factor and range; otherwise the whole
    /// file is refused, naming the message or signal.
    pub fn from_dbc_text(text: &str, path: &Path) -> Result<Self, SetupError> {
        let dbc = Dbc::try_from(text).map_err(|e| SetupError::ParseDbc {
            dbc: path.to_path_buf(),
            reason: parse_error_without_source(&e.to_string()),
        })?;
        let mut messages = Vec::with_capacity(dbc.messages.len());
        for m in &dbc.messages {
            let name: Arc<str> = Arc::from(m.name.as_str());
            let unsupported = |reason: String| SetupError::Unsupported {
                dbc: path.to_path_buf(),
                what: m.name.clone(),
                reason,
            };
            let raw = m.id.raw();
            let id = if raw & CanId::EXTENDED_FLAG != 0 {
                CanId::extended(raw & !CanId::EXTENDED_FLAG)
            } else {
                CanId::standard(raw as u16).filter(|_| raw <= u32::from(CanId::STANDARD_MAX))
            }
            .ok_or_else(|| unsupported(format!("id {raw} is not a valid CAN id")))?;
            if m.size > CAN_MAX_DATA_BYTES as u64 {
                return Err(unsupported(format!(
                    "{} bytes; only classic CAN (at most 8) is supported",
                    m.size
                )));
            }
            if m.signals.len() > MAX_SIGNALS_PER_MESSAGE {
                return Err(unsupported(format!(
                    "{} signals, at most 64",
                    m.signals.len()
                )));
            }
            let mut signals = Vec::with_capacity(m.signals.len());
            for s in &m.signals {
                let float = matches!(
                    dbc.extended_value_type_for_signal(m.id, &s.name),
                    Some(
                        SignalExtendedValueType::IEEEfloat32Bit
                            | SignalExtendedValueType::IEEEdouble64bit
                    )
                );
                signals.push(SignalCodec::from_dbc(path, &name, m.size as u8, s, float)?);
            }
            messages.push(MessageCodec {
                id,
                name,
                size: m.size as u8,
                transmitter: m.transmitter.clone(),
                signals,
            });
        }
        let mut by_id: Vec<(CanId, MessageIndex)> = messages
            .iter()
            .enumerate()
            .map(|(i, m)| (m.id, i))
            .collect();
        by_id.sort_unstable();
        if let Some(w) = by_id.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(SetupError::Unsupported {
                dbc: path.to_path_buf(),
                what: messages[w[1].1].name.to_string(),
                reason: format!("id {} is also used by {}", w[0].0, messages[w[0].1].name),
            });
        }
        let mut seen = std::collections::HashSet::new();
        for m in &messages {
            if !seen.insert(&*m.name) {
                return Err(SetupError::Unsupported {
                    dbc: path.to_path_buf(),
                    what: m.name.to_string(),
                    reason: "message name defined twice".into(),
                });
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            messages,
            by_id,
        })
    }

    /// The DBC file this came from.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// All messages, in DBC order.
    pub fn messages(&self) -> &[MessageCodec] {
        &self.messages
    }
    /// The message at `index`.
    pub fn message(&self, index: MessageIndex) -> Option<&MessageCodec> {
        self.messages.get(index)
    }
    /// Index of the message called `name`.
    pub fn message_index(&self, name: &str) -> Option<MessageIndex> {
        self.messages.iter().position(|m| &*m.name == name)
    }
    /// Index of the message with identifier `id` (binary search, no allocation).
    pub fn message_index_by_id(&self, id: CanId) -> Option<MessageIndex> {
        self.by_id
            .binary_search_by(|(k, _)| k.cmp(&id))
            .ok()
            .map(|pos| self.by_id[pos].1)
    }

    /// Checks a received frame against the DBC without decoding values: known id, data frame,
    /// length equal to the message size. Returns the message index.
    pub fn check_frame(&self, frame: &CanFrame) -> Result<MessageIndex, FrameError> {
        let index = self
            .message_index_by_id(frame.id())
            .ok_or(FrameError::UnknownId { id: frame.id() })?;
        let m = &self.messages[index];
        if frame.is_remote() {
            return Err(FrameError::RemoteFrame {
                id: frame.id(),
                message: m.name.clone(),
            });
        }
        if frame.len() != m.size {
            return Err(FrameError::WrongDlc {
                id: frame.id(),
                message: m.name.clone(),
                expected: m.size,
                actual: frame.len(),
            });
        }
        Ok(index)
    }

    /// [`Self::decode`], counting a rejected frame in `bad_frames` (both ends of a stand
    /// interface keep such counts). Never allocates.
    pub fn decode_counted(
        &self,
        frame: &CanFrame,
        values: &mut [f64],
        bad_frames: &mut BadFrameCounts,
    ) -> Result<MessageIndex, FrameError> {
        self.decode(frame, values)
            .inspect_err(|e| bad_frames.record(e))
    }

    /// Decodes a received frame: checks it ([`Self::check_frame`]), then every plain signal's
    /// range, and only then writes the physical values (DBC order, DBC units) into
    /// `values[..n]` where `n` is the message's signal count. Multiplexed signals are written
    /// unchecked. `values` must hold at least `n` entries ([`MAX_SIGNALS_PER_MESSAGE`] always
    /// does); a shorter slice is a [`FrameError::ValueCount`].
    ///
    /// On error `values` is left untouched. Never allocates.
    pub fn decode(&self, frame: &CanFrame, values: &mut [f64]) -> Result<MessageIndex, FrameError> {
        let index = self.check_frame(frame)?;
        let m = &self.messages[index];
        if values.len() < m.signals.len() {
            return Err(FrameError::ValueCount {
                message: m.name.clone(),
                expected: m.signals.len(),
                actual: values.len(),
            });
        }
        let data = frame.data_padded();
        for s in m.signals.iter().filter(|s| !s.multiplexed) {
            s.decode(data)?;
        }
        for (slot, s) in values.iter_mut().zip(&m.signals) {
            *slot = s.decode_unchecked(data);
        }
        Ok(index)
    }

    /// Encodes one message from physical values (DBC order, DBC units; exactly one per
    /// signal). Multiplexed signals are encoded like plain ones. Never allocates.
    pub fn encode(&self, index: MessageIndex, values: &[f64]) -> Result<CanFrame, FrameError> {
        let m = self
            .messages
            .get(index)
            .ok_or(FrameError::NoSuchMessage { index })?;
        if values.len() != m.signals.len() {
            return Err(FrameError::ValueCount {
                message: m.name.clone(),
                expected: m.signals.len(),
                actual: values.len(),
            });
        }
        let mut data = [0u8; CAN_MAX_DATA_BYTES];
        for (s, &v) in m.signals.iter().zip(values) {
            s.encode(&mut data, v)?;
        }
        Ok(frame_from(m, &data))
    }
}

/// The parser's multi-line message (position, excerpt, caret, expectation) on one line, so a
/// config error stays one line per problem.
fn one_line(message: &str) -> String {
    message
        .lines()
        .map(|l| l.trim().trim_start_matches('|').trim())
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Reads a DBC file as text: UTF-8, or else cp1252 (what most DBC editors write). For callers
/// that keep the text (e.g. to parse it again later without touching the file).
pub fn read_dbc_text(path: &Path) -> Result<String, SetupError> {
    let bytes = std::fs::read(path).map_err(|source| SetupError::ReadDbc {
        dbc: path.to_path_buf(),
        source,
    })?;
    Ok(match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let bytes = e.into_bytes();
            can_dbc::decode_cp1252(&bytes)
                .map(|c| c.into_owned())
                .unwrap_or_else(|| String::from_utf8_lossy(&bytes).into_owned())
        }
    })
}

/// The parser's message without the lines of the file it quotes: a DBC path that points at
/// another file (`/etc/shadow`) must not put that file's text into an error. The position
/// (`--> LINE:COL` becomes "at line LINE, column COL") and what the parser expected stay.
fn parse_error_without_source(message: &str) -> String {
    let mut parts = Vec::new();
    for line in message.lines().map(str::trim) {
        if let Some(position) = line.strip_prefix("-->") {
            let (l, c) = position
                .trim()
                .split_once(':')
                .unwrap_or((position.trim(), "?"));
            parts.push(format!("not DBC syntax at line {l}, column {c}"));
        } else if let Some(expected) = line.strip_prefix("= ") {
            parts.push(expected.to_string());
        }
    }
    if parts.is_empty() {
        // Not the parser's positioned message: its one line (the config cuts what it quotes).
        return one_line(message);
    }
    parts.join(": ")
}

pub(crate) fn frame_from(m: &MessageCodec, data: &[u8; CAN_MAX_DATA_BYTES]) -> CanFrame {
    // `size` ≤ 8 is checked at set-up and signals lie inside the message.
    CanFrame::from_padded(m.id, m.size, *data)
}
