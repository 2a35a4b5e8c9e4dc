//! Moving frames: the [`Transport`] trait, a SocketCAN implementation for a named interface,
//! and an in-memory loopback for tests and simulated devices.
//!
//! Neither implementation allocates per frame: SocketCAN reads and writes one fixed-size
//! `can_frame`, the loopback uses bounded pre-allocated channels.

use std::io;
use std::sync::Arc;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::time::Duration;

use socketcan::{
    CanAddr, CanFilter, EmbeddedFrame, ExtendedId, Id, Socket, SocketOptions, StandardId,
};

use crate::frame::{CanFrame, CanId};

/// Why a frame could not be sent or received.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// No frame arrived within the receive timeout. Normal when draining a queue; a unit that
    /// gets only this for longer than its budget must treat the stand as silent.
    #[error("no CAN frame within {waited:?}")]
    Timeout {
        /// The timeout that expired.
        waited: Duration,
    },
    /// The kernel has no SocketCAN support: `socket(PF_CAN)` failed with EAFNOSUPPORT. Load the
    /// `can`/`can_raw` (and for tests `vcan`) modules, or run the `sim` backend.
    #[error(
        "CAN interface {interface}: this kernel has no SocketCAN (socket(PF_CAN) failed: EAFNOSUPPORT); load the can/can_raw modules or use the sim backend"
    )]
    NoKernelSupport {
        /// The interface that was asked for.
        interface: Arc<str>,
    },
    /// The kernel has SocketCAN but no interface of that name (e.g. `vcan0` not created, or
    /// `can0` down/unplugged).
    #[error("CAN interface {interface} does not exist")]
    NoSuchInterface {
        /// The interface that was asked for.
        interface: Arc<str>,
    },
    /// The bus delivered an error frame (bus-off, error passive, lost arbitration, …).
    #[error("CAN interface {interface}: bus error frame, class bits 0x{class:08X}")]
    BusError {
        /// The interface.
        interface: Arc<str>,
        /// The error class bits of the error frame's id (`CAN_ERR_*` in linux/can/error.h).
        class: u32,
    },
    /// The loopback peer has been dropped.
    #[error("loopback peer closed")]
    Closed,
    /// The loopback peer's receive queue is full (it is not reading).
    #[error("loopback peer's queue is full ({capacity} frames)")]
    QueueFull {
        /// The queue's capacity, in frames.
        capacity: usize,
    },
    /// Any other operating-system error.
    #[error("CAN interface {interface}: {op}: {source}")]
    Io {
        /// The interface.
        interface: Arc<str>,
        /// What was being done (`"open"`, `"send"`, `"receive"`, …).
        op: &'static str,
        /// The OS error.
        source: io::Error,
    },
}

impl TransportError {
    /// Whether this is a receive timeout.
    pub fn is_timeout(&self) -> bool {
        matches!(self, Self::Timeout { .. })
    }
}

/// Sends and receives classic CAN frames.
pub trait Transport {
    /// Queues one frame for sending. Does not wait for the bus acknowledgement.
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError>;

    /// Waits at most `timeout` for one frame (`Duration::ZERO` = poll). Returns
    /// [`TransportError::Timeout`] when none arrived.
    fn recv_timeout(&mut self, timeout: Duration) -> Result<CanFrame, TransportError>;
}

/// One end of an in-memory CAN link: what one end sends, the other receives, in order.
///
/// For tests and for simulated devices run in-process. Bounded: a send to a peer whose queue
/// is full fails with [`TransportError::QueueFull`] instead of blocking.
#[derive(Debug)]
pub struct Loopback {
    tx: SyncSender<CanFrame>,
    rx: Receiver<CanFrame>,
    capacity: usize,
}

impl Loopback {
    /// Two connected ends, each able to hold `capacity` unread frames (at least 1).
    pub fn pair(capacity: usize) -> (Self, Self) {
        let capacity = capacity.max(1);
        let (tx_a, rx_b) = mpsc::sync_channel(capacity);
        let (tx_b, rx_a) = mpsc::sync_channel(capacity);
        (
            Self {
                tx: tx_a,
                rx: rx_a,
                capacity,
            },
            Self {
                tx: tx_b,
                rx: rx_b,
                capacity,
            },
        )
    }
}

impl Transport for Loopback {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        self.tx.try_send(*frame).map_err(|e| match e {
            TrySendError::Full(_) => TransportError::QueueFull {
                capacity: self.capacity,
            },
            TrySendError::Disconnected(_) => TransportError::Closed,
        })
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<CanFrame, TransportError> {
        let got = if timeout.is_zero() {
            self.rx.try_recv().map_err(|e| match e {
                mpsc::TryRecvError::Empty => RecvTimeoutError::Timeout,
                mpsc::TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
            })
        } else {
            self.rx.recv_timeout(timeout)
        };
        got.map_err(|e| match e {
            RecvTimeoutError::Timeout => TransportError::Timeout { waited: timeout },
            RecvTimeoutError::Disconnected => TransportError::Closed,
        })
    }
}

/// Whether this kernel supports SocketCAN: opens (and closes) a raw CAN socket bound to all
/// interfaces. `Err(NoKernelSupport)` on kernels without AF_CAN, such as these machines'.
pub fn probe_kernel_support() -> Result<(), TransportError> {
    match socketcan::CanSocket::open_addr(&CanAddr::new(0)) {
        Ok(_) => Ok(()),
        Err(e) => Err(classify(e, &Arc::from("*"), "probe")),
    }
}

/// Maps an OS error to a variant; `interface` is shared, so this allocates nothing.
fn classify(e: io::Error, interface: &Arc<str>, op: &'static str) -> TransportError {
    let interface = interface.clone();
    match e.raw_os_error() {
        Some(libc_eafnosupport) if libc_eafnosupport == EAFNOSUPPORT => {
            TransportError::NoKernelSupport { interface }
        }
        Some(code) if code == ENODEV || code == ENXIO => {
            TransportError::NoSuchInterface { interface }
        }
        _ => TransportError::Io {
            interface,
            op,
            source: e,
        },
    }
}

// Linux errno values (stable ABI), to avoid a libc dependency for three numbers.
const EAFNOSUPPORT: i32 = 97;
const ENODEV: i32 = 19;
const ENXIO: i32 = 6;

/// A raw SocketCAN socket on a named interface (`can0`, `vcan0`, …), classic frames only.
/// Non-blocking: [`Transport::send`] never waits for the bus; it fails when the kernel's
/// transmit queue is full.
#[derive(Debug)]
pub struct SocketCanTransport {
    socket: socketcan::CanSocket,
    interface: Arc<str>,
}

impl SocketCanTransport {
    /// Opens `interface`. Kernel support is checked first, so a kernel without AF_CAN gives
    /// [`TransportError::NoKernelSupport`] rather than "no such interface".
    pub fn open(interface: &str) -> Result<Self, TransportError> {
        probe_kernel_support().map_err(|e| match e {
            TransportError::NoKernelSupport { .. } => TransportError::NoKernelSupport {
                interface: Arc::from(interface),
            },
            other => other,
        })?;
        let name: Arc<str> = Arc::from(interface);
        let socket =
            socketcan::CanSocket::open(interface).map_err(|e| classify(e, &name, "open"))?;
        // Receive error frames so bus problems are reported, not silent.
        socket
            .set_error_filter_accept_all()
            .map_err(|e| classify(e, &name, "set error filter"))?;
        // A hard-timed loop must never block in a write: a full transmit queue is reported
        // (as an `Io` error, `WouldBlock`) instead. Receives wait in `poll`, as before.
        socket
            .set_nonblocking(true)
            .map_err(|e| classify(e, &name, "set non-blocking"))?;
        Ok(Self {
            socket,
            interface: name,
        })
    }

    /// The interface name.
    pub fn interface(&self) -> &str {
        &self.interface
    }

    /// Lets only frames with these ids through (plus error frames); e.g.
    /// [`crate::StandInterface::reading_ids`]. Cuts unknown-id counts from other bus traffic.
    pub fn set_receive_filter(&mut self, ids: &[CanId]) -> Result<(), TransportError> {
        let filters: Vec<CanFilter> = ids
            .iter()
            .map(|id| match id {
                CanId::Standard(n) => CanFilter::new(u32::from(*n), 0x7FF | EFF_FLAG),
                CanId::Extended(n) => CanFilter::new(n | EFF_FLAG, 0x1FFF_FFFF | EFF_FLAG),
            })
            .collect();
        self.socket
            .set_filters(&filters)
            .map_err(|e| classify(e, &self.interface, "set filters"))
    }

    /// Whether frames this socket sends are also received by other sockets on this host
    /// (kernel default: on). Turning it off keeps a test peer from seeing its own frames.
    pub fn set_loopback(&mut self, on: bool) -> Result<(), TransportError> {
        self.socket
            .set_loopback(on)
            .map_err(|e| classify(e, &self.interface, "set loopback"))
    }
}

const EFF_FLAG: u32 = 0x8000_0000;

impl Transport for SocketCanTransport {
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let id: Id = match frame.id() {
            CanId::Standard(n) => StandardId::new(n).map(Id::Standard),
            CanId::Extended(n) => ExtendedId::new(n).map(Id::Extended),
        }
        .ok_or_else(|| TransportError::Io {
            interface: self.interface.clone(),
            op: "send",
            source: io::Error::from(io::ErrorKind::InvalidInput),
        })?;
        let out = if frame.is_remote() {
            socketcan::CanFrame::new_remote(id, usize::from(frame.len()))
        } else {
            socketcan::CanFrame::new(id, frame.data())
        }
        .ok_or_else(|| TransportError::Io {
            interface: self.interface.clone(),
            op: "send",
            source: io::Error::from(io::ErrorKind::InvalidInput),
        })?;
        socketcan::Socket::write_frame(&self.socket, &out)
            .map_err(|e| classify(e, &self.interface, "send"))
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Result<CanFrame, TransportError> {
        let got = self.socket.read_frame_timeout(timeout);
        let frame = match got {
            Ok(f) => f,
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
                ) =>
            {
                return Err(TransportError::Timeout { waited: timeout });
            }
            Err(e) => return Err(classify(e, &self.interface, "receive")),
        };
        let id = match frame.id() {
            Id::Standard(s) => CanId::Standard(s.as_raw()),
            Id::Extended(e) => CanId::Extended(e.as_raw()),
        };
        match frame {
            socketcan::CanFrame::Data(d) => {
                CanFrame::new(id, d.data()).ok_or_else(|| TransportError::Io {
                    interface: self.interface.clone(),
                    op: "receive",
                    source: io::Error::from(io::ErrorKind::InvalidData),
                })
            }
            socketcan::CanFrame::Remote(r) => {
                CanFrame::new_remote(id, r.dlc() as u8).ok_or_else(|| TransportError::Io {
                    interface: self.interface.clone(),
                    op: "receive",
                    source: io::Error::from(io::ErrorKind::InvalidData),
                })
            }
            socketcan::CanFrame::Error(e) => Err(TransportError::BusError {
                interface: self.interface.clone(),
                class: e.error_bits(),
            }),
        }
    }
}
