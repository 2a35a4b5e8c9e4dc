//! A classic CAN 2.0 frame as a plain `Copy` value.
//!
//! The codec and the transports exchange this type instead of `socketcan`'s so that the codec
//! (and its tests) work on any machine, including ones whose kernel has no SocketCAN, and so that
//! a frame never owns heap memory.

use std::fmt;

/// Largest payload of a classic CAN frame, in bytes.
pub const CAN_MAX_DATA_BYTES: usize = 8;

/// A CAN identifier: 11-bit standard or 29-bit extended.
///
/// Standard and extended identifiers with the same number are different frames on the bus, so
/// the kind is part of the identifier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CanId {
    /// An 11-bit identifier (0..=0x7FF).
    Standard(u16),
    /// A 29-bit identifier (0..=0x1FFF_FFFF).
    Extended(u32),
}

impl CanId {
    /// Largest standard (11-bit) identifier.
    pub const STANDARD_MAX: u16 = 0x7FF;
    /// Largest extended (29-bit) identifier.
    pub const EXTENDED_MAX: u32 = 0x1FFF_FFFF;
    /// Bit 31, the "extended" flag in DBC message ids and Linux `can_id`.
    pub const EXTENDED_FLAG: u32 = 1 << 31;

    /// A standard id, or `None` if `id` does not fit in 11 bits.
    pub fn standard(id: u16) -> Option<Self> {
        (id <= Self::STANDARD_MAX).then_some(Self::Standard(id))
    }

    /// An extended id, or `None` if `id` does not fit in 29 bits.
    pub fn extended(id: u32) -> Option<Self> {
        (id <= Self::EXTENDED_MAX).then_some(Self::Extended(id))
    }

    /// The identifier number without the extended flag.
    pub fn number(self) -> u32 {
        match self {
            Self::Standard(id) => u32::from(id),
            Self::Extended(id) => id,
        }
    }

    /// Whether this is a 29-bit identifier.
    pub fn is_extended(self) -> bool {
        matches!(self, Self::Extended(_))
    }

    /// The identifier as DBC files write it: the number, with bit 31 set for extended ids.
    pub fn dbc_raw(self) -> u32 {
        match self {
            Self::Standard(id) => u32::from(id),
            Self::Extended(id) => id | Self::EXTENDED_FLAG,
        }
    }
}

impl fmt::Display for CanId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Standard(id) => write!(f, "0x{id:03X}"),
            Self::Extended(id) => write!(f, "0x{id:08X}x"),
        }
    }
}

/// A classic CAN data or remote frame: identifier, length (DLC, 0..=8 bytes) and payload.
///
/// Bytes past `len` are always zero, so two frames with the same visible content compare equal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CanFrame {
    id: CanId,
    len: u8,
    data: [u8; CAN_MAX_DATA_BYTES],
    remote: bool,
}

impl CanFrame {
    /// A data frame with `data` as payload, or `None` if `data` is longer than 8 bytes.
    pub fn new(id: CanId, data: &[u8]) -> Option<Self> {
        if data.len() > CAN_MAX_DATA_BYTES {
            return None;
        }
        let mut buf = [0u8; CAN_MAX_DATA_BYTES];
        buf[..data.len()].copy_from_slice(data);
        Some(Self {
            id,
            len: data.len() as u8,
            data: buf,
            remote: false,
        })
    }

    /// A data frame from a padded buffer; bytes past `len` are cleared, `len` capped at 8.
    pub(crate) fn from_padded(id: CanId, len: u8, mut data: [u8; CAN_MAX_DATA_BYTES]) -> Self {
        let len = len.min(CAN_MAX_DATA_BYTES as u8);
        data[usize::from(len)..].fill(0);
        Self {
            id,
            len,
            data,
            remote: false,
        }
    }

    /// A remote (RTR) frame requesting `len` bytes; `None` if `len > 8`.
    ///
    /// Remote frames carry no data; the decoder rejects them where data is expected.
    pub fn new_remote(id: CanId, len: u8) -> Option<Self> {
        (usize::from(len) <= CAN_MAX_DATA_BYTES).then_some(Self {
            id,
            len,
            data: [0; CAN_MAX_DATA_BYTES],
            remote: true,
        })
    }

    /// The identifier.
    pub fn id(&self) -> CanId {
        self.id
    }

    /// The data length code: number of payload bytes, 0..=8.
    pub fn len(&self) -> u8 {
        self.len
    }

    /// Whether the frame has no payload bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The payload (`len` bytes; empty for remote frames).
    pub fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            &self.data[..usize::from(self.len)]
        }
    }

    /// The payload padded with zeros to 8 bytes (what the bit-level codec reads).
    pub fn data_padded(&self) -> &[u8; CAN_MAX_DATA_BYTES] {
        &self.data
    }

    /// Whether this is a remote (RTR) frame.
    pub fn is_remote(&self) -> bool {
        self.remote
    }
}

impl fmt::Display for CanFrame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]", self.id, self.len)?;
        if self.remote {
            return write!(f, " remote");
        }
        for b in self.data() {
            write!(f, " {b:02X}")?;
        }
        Ok(())
    }
}
