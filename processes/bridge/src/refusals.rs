//! Peers refused at the transport: counted and logged from Zenoh's own reports.
//!
//! A peer without a certificate of the rig's CA never gets past the TLS 1.3 handshake of the
//! bridge's QUIC listener (mutual authentication: `enable_mtls`), so it has no Zenoh session,
//! receives no sample and can publish nothing. Zenoh 1.10 does not tell its user about such a
//! refusal: its QUIC listener (`zenoh-link-commons`) emits a `tracing` warning per failed
//! handshake ("QUIC acceptor failed: …" with the reason, e.g. "peer sent no certificates",
//! followed by a hint about open files) and accepts the next connection. So the bridge installs
//! a `tracing` subscriber of its own that counts these events, and nothing else: every other
//! Zenoh event is disabled at its call site.
//!
//! The event carries the reason but not the peer's address, and a UDP listener leaves no
//! per-peer entry in the kernel's tables to look it up in; the log says so rather than guess.

use std::sync::atomic::{AtomicU64, Ordering};
use tracing::field::{Field, Visit};
use tracing::span::{Attributes, Id, Record};
use tracing::subscriber::Interest;
use tracing::{Event, Level, Metadata};

/// Connections refused since the process started.
static REFUSED: AtomicU64 = AtomicU64::new(0);

/// The module whose events report a failed accept on a QUIC listener.
const QUIC_LISTENER: &str = "zenoh_link_commons::quic";

/// How that module's message for a handshake that failed begins.
const HANDSHAKE_FAILED: &str = "QUIC acceptor failed: ";

/// How it ends.
const ACCEPT_ERROR: &str = "Hint: increase the system open file limit.";

/// Connections refused at the transport so far.
pub(crate) fn count() -> u64 {
    REFUSED.load(Ordering::Relaxed)
}

/// Installs the counting subscriber; an error when the process has a global subscriber already.
pub(crate) fn install() -> anyhow::Result<()> {
    tracing::subscriber::set_global_default(RefusalCounter).map_err(|e| {
        anyhow::anyhow!(
            "cannot watch the link for refused peers (a tracing subscriber exists): {e}"
        )
    })
}

/// The reason of a refused handshake in a message of the QUIC listener, if it is one.
fn refusal_reason(message: &str) -> Option<&str> {
    let reason = message
        .strip_prefix(HANDSHAKE_FAILED)?
        .strip_suffix(ACCEPT_ERROR)?
        .trim_end();
    // An accept that failed for lack of descriptors is no peer's doing.
    (!reason.contains("(os error")).then_some(reason)
}

/// Counts and logs the listener's handshake failures.
struct RefusalCounter;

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
            && metadata.target().starts_with(QUIC_LISTENER)
            && *metadata.level() <= Level::WARN
    }

    fn event(&self, event: &Event<'_>) {
        let mut message = Message(String::new());
        event.record(&mut message);
        if let Some(reason) = refusal_reason(&message.0) {
            REFUSED.fetch_add(1, Ordering::Relaxed);
            eprintln!(
                "bridge: refused a connection (address not reported by Zenoh's QUIC listener): \
                 no valid certificate of the rig's CA ({reason})"
            );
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_failed_handshakes_count_as_refusals() {
        let refused = format!(
            "{HANDSHAKE_FAILED}ConnectionLost(TransportError(Error {{ code: Code::crypto(74), \
             frame: None, reason: \"peer sent no certificates\" }})) {ACCEPT_ERROR}"
        );
        assert!(
            refusal_reason(&refused)
                .unwrap()
                .contains("peer sent no certificates")
        );
        let descriptors =
            format!("{HANDSHAKE_FAILED}Too many open files (os error 24) {ACCEPT_ERROR}");
        assert_eq!(refusal_reason(&descriptors), None);
        assert_eq!(refusal_reason("Cannot accept QUIC connection: x"), None);
    }
}
