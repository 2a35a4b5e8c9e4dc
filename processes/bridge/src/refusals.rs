//! Peers refused at the transport: counted and logged from Zenoh's own reports.
//!
//! A peer without a certificate of the rig's CA never gets past the TLS handshake of the
//! bridge's listener (mutual TLS: `enable_mtls`), so it has no Zenoh session, receives no sample
//! and can publish nothing. Zenoh 1.10 does not tell its user about such a refusal: its TLS
//! listener (`zenoh-link-tls`) emits a `tracing` warning per failed handshake (the reason, e.g.
//! "peer sent no certificates", followed by a hint about open files) and accepts the next
//! connection. So the bridge installs a `tracing` subscriber of its own that counts these
//! events, and nothing else: every other Zenoh event is disabled at its call site.
//!
//! The event carries the reason but not the peer's address (the listener knows it but drops it
//! from the message). For the address the bridge looks in the kernel's TCP tables
//! (`/proc/net/tcp`, `/proc/net/tcp6`) for the connection on its listen port that was just
//! closed: the listener closes a refused connection before it reports it. That lookup is best
//! effort; a connection the kernel no longer lists is logged as such.

use std::collections::HashSet;
use std::net::{IpAddr, Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};
use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id, Record};
use tracing::subscriber::Interest;
use tracing::{Event, Level, Metadata};

/// Connections refused since the process started.
static REFUSED: AtomicU64 = AtomicU64::new(0);

/// The end of the message `zenoh-link-tls` logs for a connection whose handshake failed.
const ACCEPT_ERROR: &str = "Hint: increase the system open file limit.";

/// Connections refused at the transport so far.
pub(crate) fn count() -> u64 {
    REFUSED.load(Ordering::Relaxed)
}

/// The addresses the bridge listens on (set once, by [`install`]).
static LISTEN: OnceLock<Vec<SocketAddr>> = OnceLock::new();

/// Closed connections already reported, or known not to be refusals.
static SEEN: Mutex<Option<HashSet<SocketAddr>>> = Mutex::new(None);

/// Installs the counting subscriber for the bridge listening on `listen`; an error when the
/// process has a global subscriber already.
pub(crate) fn install(listen: Vec<SocketAddr>) -> anyhow::Result<()> {
    let _ = LISTEN.set(listen);
    tracing::subscriber::set_global_default(RefusalCounter).map_err(|e| {
        anyhow::anyhow!(
            "cannot watch the link for refused peers (a tracing subscriber exists): {e}"
        )
    })
}

/// Marks the closed connections the kernel lists now as no refusals (called when a link comes
/// up: two peers that connected to each other keep one link and close the other).
pub(crate) fn forget_closed() {
    let closed = closed_connections(listen());
    seen(|s| s.extend(closed));
}

fn listen() -> &'static [SocketAddr] {
    LISTEN.get().map_or(&[], Vec::as_slice)
}

fn seen<T>(f: impl FnOnce(&mut HashSet<SocketAddr>) -> T) -> T {
    let mut guard = SEEN.lock().unwrap_or_else(|e| e.into_inner());
    f(guard.get_or_insert_with(HashSet::new))
}

/// Counts and logs the listener's handshake failures.
struct RefusalCounter;

impl RefusalCounter {
    fn refused(&self, reason: &str) {
        REFUSED.fetch_add(1, Ordering::Relaxed);
        let closed = closed_connections(listen());
        let new: Vec<SocketAddr> = seen(|s| closed.into_iter().filter(|a| s.insert(*a)).collect());
        let from = match new.as_slice() {
            [] => "an address the kernel no longer lists".to_string(),
            addrs => addrs
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(" or "),
        };
        eprintln!(
            "bridge: refused a connection from {from}: no valid certificate of the rig's CA \
             ({reason})"
        );
    }
}

/// The `message` field of an event.
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl tracing::Subscriber for RefusalCounter {
    fn register_callsite(&self, metadata: &'static Metadata<'static>) -> Interest {
        if self.enabled(metadata) {
            Interest::always()
        } else {
            Interest::never()
        }
    }

    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        metadata.is_event()
            && metadata.target().starts_with("zenoh_link_tls")
            && *metadata.level() <= Level::WARN
    }

    fn event(&self, event: &Event<'_>) {
        let mut message = Message(String::new());
        event.record(&mut message);
        if let Some(reason) = message.0.strip_suffix(ACCEPT_ERROR) {
            let reason = reason.trim_end().trim_end_matches('.');
            // An accept() that failed for lack of descriptors is no peer's doing.
            if !reason.contains("(os error") {
                self.refused(reason);
            }
        }
    }

    fn new_span(&self, _: &Attributes<'_>) -> Id {
        Id::from_u64(1)
    }
    fn record(&self, _: &Id, _: &Record<'_>) {}
    fn record_follows_from(&self, _: &Id, _: &Id) {}
    fn enter(&self, _: &Id) {}
    fn exit(&self, _: &Id) {}
}

/// Remote ends of the TCP connections on `listen` that are closing or closed (any state but
/// established, listening or opening), from the kernel's tables.
fn closed_connections(listen: &[SocketAddr]) -> Vec<SocketAddr> {
    let mut out = Vec::new();
    for table in ["/proc/net/tcp", "/proc/net/tcp6"] {
        let Ok(text) = std::fs::read_to_string(table) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let mut fields = line.split_whitespace().skip(1);
            let (Some(local), Some(remote), Some(state)) =
                (fields.next(), fields.next(), fields.next())
            else {
                continue;
            };
            // 01 established, 02/03 opening, 0A listening.
            if matches!(state, "01" | "02" | "03" | "0A") {
                continue;
            }
            let (Some(local), Some(remote)) = (proc_addr(local), proc_addr(remote)) else {
                continue;
            };
            let ours = listen.iter().any(|l| {
                l.port() == local.port() && (l.ip().is_unspecified() || l.ip() == local.ip())
            });
            if ours {
                out.push(remote);
            }
        }
    }
    out
}

/// An address of `/proc/net/tcp{,6}`: hex address words in host byte order, `:`, hex port.
fn proc_addr(text: &str) -> Option<SocketAddr> {
    let (addr, port) = text.split_once(':')?;
    let port = u16::from_str_radix(port, 16).ok()?;
    let word = |i: usize| {
        u32::from_str_radix(addr.get(8 * i..8 * i + 8)?, 16)
            .ok()
            .map(u32::to_ne_bytes)
    };
    let ip = match addr.len() {
        8 => IpAddr::V4(Ipv4Addr::from(word(0)?)),
        32 => {
            let mut bytes = [0u8; 16];
            for i in 0..4 {
                bytes[4 * i..4 * i + 4].copy_from_slice(&word(i)?);
            }
            let v6 = Ipv6Addr::from(bytes);
            v6.to_ipv4_mapped().map_or(IpAddr::V6(v6), IpAddr::V4)
        }
        _ => return None,
    };
    Some(SocketAddr::new(ip, port))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg(target_endian = "little")]
    fn kernel_table_addresses_read_in_host_byte_order() {
        // As the kernel prints them on a little-endian machine.
        let v4: SocketAddr = "10.77.0.2:7447".parse().unwrap();
        assert_eq!(proc_addr("02004D0A:1D17"), Some(v4));
        let mapped: SocketAddr = "127.0.0.1:80".parse().unwrap();
        assert_eq!(
            proc_addr("0000000000000000FFFF00000100007F:0050"),
            Some(mapped)
        );
        assert_eq!(proc_addr("zz:1"), None);
    }
}
