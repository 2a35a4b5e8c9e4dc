//! The bytes of the messages that cross hosts.
//!
//! Within a machine the messages are shared memory, laid out by `#[repr(C)]`. Between machines
//! (`hilrig bridge`, over Zenoh) they are encoded field by field, little-endian, behind a small
//! header that carries the schema version: a bridge built from another hilrig version is refused
//! with both versions named, never misread. Padding never goes on the wire, and a field list that
//! forgets a field does not compile (decoding builds each message with a struct literal).
//!
//! ```text
//! "HLRG"  schema: u32  kind: u16  reserved: u16  body (fields in declaration order)
//! ```
//!
//! ```
//! use hilrig_ipc_schema::{AxleCommand, wire};
//!
//! let command = AxleCommand { tick: 7, shaft_speed_setpoint_radps: 12.5, ..Default::default() };
//! let mut bytes = Vec::new();
//! wire::encode(&wire::Message::Command(command), &mut bytes);
//! assert_eq!(wire::decode(&bytes), Ok(wire::Message::Command(command)));
//! ```

use crate::{
    AxleCommand, AxleFeedback, AxleInfo, FixedStr, RigDescription, SCHEMA_VERSION, UnitHello,
};
use std::fmt;

/// First bytes of every message.
pub const MAGIC: [u8; 4] = *b"HLRG";
/// Header length, bytes.
pub const HEADER_LEN: usize = 12;

/// A message a bridge relays.
///
/// Held by value: a bridge decodes one at a time and copies it into shared memory; the rig
/// description's size (≈ 1 KiB) costs nothing there, a box would cost an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    /// Plant → unit: the axle's newest setpoint.
    Command(AxleCommand),
    /// Unit → plant: its newest answer.
    Feedback(AxleFeedback),
    /// Unit → plant: the handshake.
    Hello(UnitHello),
    /// Plant → unit: the rig description (mode, rate, axles).
    Rig(RigDescription),
}

impl Message {
    fn kind(&self) -> u16 {
        match self {
            Message::Command(_) => 1,
            Message::Feedback(_) => 2,
            Message::Hello(_) => 3,
            Message::Rig(_) => 4,
        }
    }
}

/// Why bytes are not a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WireError {
    /// Fewer bytes than the header or the message needs.
    Short,
    /// Not a hilrig message.
    Magic,
    /// Another schema version: the other side runs another hilrig version.
    Schema {
        /// The version in the message.
        theirs: u32,
    },
    /// A kind this version does not know.
    Kind(u16),
    /// Bytes left after the message.
    Trailing,
    /// A text field that is not valid UTF-8 or longer than its capacity.
    Text,
}

impl fmt::Display for WireError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WireError::Short => write!(f, "the message is cut short"),
            WireError::Magic => write!(f, "not a hilrig message"),
            WireError::Schema { theirs } => write!(
                f,
                "the other host speaks hilrig schema v{theirs}, this one v{SCHEMA_VERSION}: run \
                 the same hilrig version on every host"
            ),
            WireError::Kind(k) => write!(f, "unknown message kind {k}"),
            WireError::Trailing => write!(f, "bytes left after the message"),
            WireError::Text => write!(f, "a text field is not valid UTF-8 within its length"),
        }
    }
}

impl std::error::Error for WireError {}

/// Encodes `message` into `out` (cleared first; its capacity is reused).
pub fn encode(message: &Message, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&MAGIC);
    SCHEMA_VERSION.put(out);
    out.extend_from_slice(&message.kind().to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    match message {
        Message::Command(m) => m.put(out),
        Message::Feedback(m) => m.put(out),
        Message::Hello(m) => m.put(out),
        Message::Rig(m) => m.put(out),
    }
}

/// Decodes one message; anything but exactly one well-formed message of this schema is an error.
pub fn decode(bytes: &[u8]) -> Result<Message, WireError> {
    if bytes.len() < HEADER_LEN {
        return Err(if bytes.len() >= 4 && bytes[..4] != MAGIC {
            WireError::Magic
        } else {
            WireError::Short
        });
    }
    if bytes[..4] != MAGIC {
        return Err(WireError::Magic);
    }
    let mut r = Reader { bytes: &bytes[4..] };
    let schema = u32::get(&mut r)?;
    if schema != SCHEMA_VERSION {
        return Err(WireError::Schema { theirs: schema });
    }
    let kind = u16::from_le_bytes(r.take::<2>()?);
    let _reserved = r.take::<2>()?;
    let message = match kind {
        1 => Message::Command(Field::get(&mut r)?),
        2 => Message::Feedback(Field::get(&mut r)?),
        3 => Message::Hello(Field::get(&mut r)?),
        4 => Message::Rig(Field::get(&mut r)?),
        other => return Err(WireError::Kind(other)),
    };
    if !r.bytes.is_empty() {
        return Err(WireError::Trailing);
    }
    Ok(message)
}

/// The unread rest of a message.
struct Reader<'a> {
    bytes: &'a [u8],
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        let (head, rest) = self.bytes.split_at_checked(N).ok_or(WireError::Short)?;
        self.bytes = rest;
        Ok(head.try_into().expect("split at N"))
    }
}

/// A value with a wire form.
trait Field: Sized {
    fn put(&self, out: &mut Vec<u8>);
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError>;
}

impl Field for u32 {
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(u32::from_le_bytes(r.take()?))
    }
}

impl Field for u64 {
    fn put(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.to_le_bytes());
    }
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(u64::from_le_bytes(r.take()?))
    }
}

/// Bit for bit (NaN payloads included): a relayed answer is the answer.
impl Field for f64 {
    fn put(&self, out: &mut Vec<u8>) {
        self.to_bits().put(out);
    }
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
        Ok(f64::from_bits(u64::get(r)?))
    }
}

/// Length, then the full capacity (zero-padded), so every message of a kind has one length.
impl<const N: usize> Field for FixedStr<N> {
    fn put(&self, out: &mut Vec<u8>) {
        let text = self.as_str().as_bytes();
        (text.len() as u32).put(out);
        out.extend_from_slice(text);
        out.resize(out.len() + (N - text.len()), 0);
    }
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let len = u32::get(r)? as usize;
        let bytes = r.take::<N>()?;
        let text = bytes
            .get(..len)
            .and_then(|b| std::str::from_utf8(b).ok())
            .ok_or(WireError::Text)?;
        FixedStr::new(text).ok_or(WireError::Text)
    }
}

impl<T: Field + Copy + Default, const N: usize> Field for [T; N] {
    fn put(&self, out: &mut Vec<u8>) {
        for item in self {
            item.put(out);
        }
    }
    fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
        let mut items = [T::default(); N];
        for item in &mut items {
            *item = T::get(r)?;
        }
        Ok(items)
    }
}

/// Each field once, in declaration order; decoding is a struct literal, so a field missing here
/// is a compile error.
macro_rules! fields {
    ($ty:ident { $($field:ident),* $(,)? }) => {
        impl Field for $ty {
            fn put(&self, out: &mut Vec<u8>) {
                $( self.$field.put(out); )*
            }
            fn get(r: &mut Reader<'_>) -> Result<Self, WireError> {
                Ok($ty { $( $field: Field::get(r)?, )* })
            }
        }
    };
}

fields!(AxleCommand {
    tick,
    time_s,
    rig_state,
    axle_index,
    shaft_speed_setpoint_radps,
    shaft_accel_setpoint_radps2,
    pedal,
    regen,
    brake,
    omega_radps,
    slip,
    fx_n,
    fz_n,
    brake_torque_nm,
    shaft_torque_used_nm,
    dyno_torque_setpoint_nm,
    dyno_mode,
    reserved,
    pu_torque_limit_nm,
    session_id,
});

fields!(AxleFeedback {
    tick_echo,
    status,
    unit_index,
    shaft_speed_radps,
    shaft_torque_nm,
    shaft_accel_radps2,
    shaft_speed_setpoint_radps,
    pu_torque_request_nm,
    pu_torque_nm,
    dyno_torque_nm,
    dyno_energy_absorbed_j,
    dyno_energy_motoring_j,
    pu_electrical_power_w,
    answered_ns,
    consumed_tick,
    session_id,
});

fields!(UnitHello {
    unit_id,
    schema_version,
    pid,
    config_hash,
});

fields!(AxleInfo {
    axle_id,
    unit_id,
    gear_ratio,
    wheel_radius_m,
});

fields!(RigDescription {
    rig_name,
    schema_version,
    mode,
    config_hash,
    session_id,
    rate_hz,
    plant_pid,
    axle_count,
    axles,
});

#[cfg(test)]
mod tests {
    use super::*;

    fn samples() -> Vec<Message> {
        let mut rig = RigDescription {
            rig_name: FixedStr::new_truncated("awd-µcar"),
            schema_version: SCHEMA_VERSION,
            mode: 1,
            config_hash: 0xdead_beef_0123_4567,
            session_id: 0x0123_4567_89ab_cdef,
            rate_hz: 1000.0,
            plant_pid: 42,
            axle_count: 2,
            ..Default::default()
        };
        rig.axles[1] = AxleInfo {
            axle_id: FixedStr::new_truncated("rear"),
            unit_id: FixedStr::new_truncated("rear-unit"),
            gear_ratio: 9.7,
            wheel_radius_m: 0.334,
        };
        vec![
            Message::Command(AxleCommand {
                tick: u64::MAX,
                time_s: 1.5,
                shaft_speed_setpoint_radps: -0.0,
                pedal: f64::NAN,
                fz_n: f64::INFINITY,
                dyno_mode: 1,
                session_id: u64::MAX - 1,
                ..Default::default()
            }),
            Message::Feedback(AxleFeedback {
                tick_echo: 3,
                status: 5,
                shaft_torque_nm: 123.456,
                answered_ns: 99,
                session_id: 0xfeed_f00d_0000_0001,
                ..Default::default()
            }),
            Message::Hello(UnitHello {
                unit_id: FixedStr::new_truncated("front"),
                schema_version: SCHEMA_VERSION,
                pid: 7,
                config_hash: 1,
            }),
            Message::Rig(rig),
        ]
    }

    fn bits_equal(a: &Message, b: &Message) -> bool {
        // NaN != NaN: compare the encodings, which are the bits.
        let (mut x, mut y) = (Vec::new(), Vec::new());
        encode(a, &mut x);
        encode(b, &mut y);
        x == y
    }

    #[test]
    fn every_message_round_trips_bit_for_bit() {
        let mut bytes = Vec::new();
        for m in samples() {
            encode(&m, &mut bytes);
            let back = decode(&bytes).unwrap();
            assert!(bits_equal(&m, &back), "{m:?} came back as {back:?}");
        }
        let Message::Command(c) = decode(&{
            encode(&samples()[0], &mut bytes);
            bytes.clone()
        })
        .unwrap() else {
            panic!("kind changed");
        };
        assert!(c.pedal.is_nan() && c.shaft_speed_setpoint_radps.is_sign_negative());
    }

    #[test]
    fn another_schema_is_refused_with_both_versions_named() {
        let mut bytes = Vec::new();
        encode(&samples()[2], &mut bytes);
        bytes[4..8].copy_from_slice(&(SCHEMA_VERSION + 1).to_le_bytes());
        let e = decode(&bytes).unwrap_err();
        assert_eq!(
            e,
            WireError::Schema {
                theirs: SCHEMA_VERSION + 1
            }
        );
        let text = e.to_string();
        assert!(text.contains(&format!("v{}", SCHEMA_VERSION + 1)), "{text}");
        assert!(text.contains(&format!("v{SCHEMA_VERSION}")), "{text}");
    }

    #[test]
    fn damaged_bytes_are_errors_not_panics() {
        let mut bytes = Vec::new();
        for m in samples() {
            encode(&m, &mut bytes);
            for cut in 0..bytes.len() {
                assert!(
                    decode(&bytes[..cut]).is_err(),
                    "accepted {cut} bytes of {m:?}"
                );
            }
            let mut longer = bytes.clone();
            longer.push(0);
            assert_eq!(decode(&longer), Err(WireError::Trailing));
        }
        assert_eq!(decode(b"GET / HTTP/1.1\r\n"), Err(WireError::Magic));
        encode(&samples()[2], &mut bytes);
        bytes[8] = 99;
        assert_eq!(decode(&bytes), Err(WireError::Kind(99)));
        // A text length beyond its capacity.
        encode(&samples()[2], &mut bytes);
        bytes[HEADER_LEN..HEADER_LEN + 4].copy_from_slice(&1000u32.to_le_bytes());
        assert_eq!(decode(&bytes), Err(WireError::Text));
    }
}
