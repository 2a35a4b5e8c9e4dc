//! The Zenoh session of a bridge: what it listens on, whom it connects to, how it proves who it
//! is, and who is there.
//!
//! With credentials (the default for a rig with remote units) every link is QUIC, whose TLS 1.3
//! handshake authenticates both ends: the bridge shows its host's certificate both when it
//! listens and when it connects, accepts only peers whose certificate the rig's CA signed
//! (`enable_mtls`), and when connecting checks that the other host's certificate names the
//! address it dialled (`verify_name_on_connect`). Zenoh's QUIC is quinn with rustls on ring; the
//! TLS settings are Zenoh's `transport/link/tls/*` keys, which its QUIC link reads too.

use crate::{Role, Shared};
use anyhow::{Result, anyhow};
use hilrig_config::Rig;
use std::time::Duration;
use zenoh::Wait;
use zenoh::sample::SampleKind;

/// Link lease, ms: a peer that sends nothing (not even keep-alives, four per lease) for this
/// long is gone. The plant's own budgets decide about the rig much sooner; this only says which
/// link went.
const LEASE_MS: u64 = 1000;

/// How long the bridge waits for its Zenoh session to close when it ends.
const CLOSE_WAIT: Duration = Duration::from_millis(500);

/// The hosts this host's bridge talks to: the plant's host to every host with remote units,
/// each of those to the plant's host.
fn peer_hosts<'r>(rig: &'r Rig, host: &str) -> impl Iterator<Item = &'r hilrig_config::Host> {
    let plant_host = rig.plant_host.as_deref();
    let on_plant_host = plant_host == Some(host);
    rig.hosts.iter().filter(move |h| {
        if on_plant_host {
            h.name != host
                && rig
                    .units
                    .iter()
                    .any(|u| u.host.as_deref() == Some(h.name.as_str()))
        } else {
            Some(h.name.as_str()) == plant_host
        }
    })
}

/// Endpoints this host connects to: its peers' `listen` endpoints. Both sides also listen, so
/// either may start first.
fn peers_of(rig: &Rig, host: &str) -> Vec<String> {
    peer_hosts(rig, host)
        .flat_map(|h| h.listen.iter().cloned())
        .collect()
}

/// The Zenoh configuration of host `host`'s bridge: peer mode, listening only on the host's
/// `listen` endpoints, connecting only to its peers', no scouting, a short lease.
pub fn zenoh_config(rig: &Rig, host: &str) -> Result<zenoh::Config> {
    let me = rig
        .host(host)
        .ok_or_else(|| anyhow!("no [[host]] named '{host}'"))?;
    let json = |v: &[String]| {
        let items: Vec<String> = v.iter().map(|e| format!("\"{e}\"")).collect();
        format!("[{}]", items.join(","))
    };
    // Retry connecting quickly: the other host's bridge may start a little later.
    let connect: Vec<String> = peers_of(rig, host)
        .into_iter()
        .map(|e| format!("{e}#retry_period_init_ms=100;retry_period_max_ms=500"))
        .collect();
    let mut settings = vec![
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", json(&me.listen)),
        ("connect/endpoints", json(&connect)),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
        ("transport/link/tx/lease", LEASE_MS.to_string()),
    ];
    if let Some(c) = &me.credentials {
        settings.extend(tls_settings(c));
        settings.push(("access_control", access_control(rig, host)));
    }
    let mut config = zenoh::Config::default();
    for (key, value) in settings {
        config
            .insert_json5(key, &value)
            .map_err(|e| anyhow!("Zenoh config {key} = {value}: {e}"))?;
    }
    Ok(config)
}

/// Zenoh's access control for a secured link: only this host's peers, known by the common name
/// of the certificate they showed (`hilrig credentials` writes the host's name there), may
/// declare, publish or receive anything, and only on the rig's own keys; everything else is
/// denied. The handshake already refuses a certificate the rig's CA did not sign; this also
/// refuses a certificate of the rig's CA for a host that is not this one's peer, and a server
/// this bridge dialled that showed a certificate of a public CA (Zenoh's QUIC client trusts the
/// web's roots beside the rig's CA when it checks the host it dialled).
fn access_control(rig: &Rig, host: &str) -> String {
    let names: Vec<String> = peer_hosts(rig, host)
        .map(|h| serde_json::to_string(&h.name).unwrap_or_default())
        .collect();
    let keys = serde_json::to_string(&format!("hilrig/{}/**", rig.name)).unwrap_or_default();
    format!(
        r#"{{
            enabled: true,
            default_permission: "deny",
            rules: [{{
                id: "rig",
                messages: ["put", "delete", "declare_subscriber", "query", "declare_queryable",
                           "reply", "liveliness_token", "declare_liveliness_subscriber",
                           "liveliness_query"],
                flows: ["ingress", "egress"],
                permission: "allow",
                key_exprs: [{keys}],
            }}],
            subjects: [{{ id: "peers", cert_common_names: [{}] }}],
            policies: [{{ rules: ["rig"], subjects: ["peers"] }}],
        }}"#,
        names.join(",")
    )
}

/// Zenoh's TLS settings (QUIC's handshake) for a host with credentials `c`: its certificate and key for listening
/// and connecting, the rig's CA as the only trust anchor, client certificates required.
fn tls_settings(c: &hilrig_config::Credentials) -> Vec<(&'static str, String)> {
    let path = |p: &std::path::Path| {
        serde_json::to_string(&p.display().to_string()).unwrap_or_else(|_| "\"\"".to_string())
    };
    vec![
        (
            "transport/link/tls/root_ca_certificate",
            path(&c.ca_certificate),
        ),
        (
            "transport/link/tls/listen_certificate",
            path(&c.certificate),
        ),
        (
            "transport/link/tls/listen_private_key",
            path(&c.private_key),
        ),
        (
            "transport/link/tls/connect_certificate",
            path(&c.certificate),
        ),
        (
            "transport/link/tls/connect_private_key",
            path(&c.private_key),
        ),
        ("transport/link/tls/enable_mtls", "true".to_string()),
        (
            "transport/link/tls/verify_name_on_connect",
            "true".to_string(),
        ),
    ]
}

/// Opens the session; a listen endpoint this host does not have is named in the error.
pub(crate) fn open(config: zenoh::Config, rig: &Rig, host: &str) -> Result<zenoh::Session> {
    zenoh::open(config).wait().map_err(|e| {
        let listen = rig
            .host(host)
            .map(|h| h.listen.join(", "))
            .unwrap_or_default();
        anyhow!(
            "cannot open the Zenoh session of host '{host}' (listening on {listen}): {e} — is \
             that address one of this machine's, and the port free?"
        )
    })
}

/// Closes the session, waiting at most [`CLOSE_WAIT`]. A QUIC session whose peer has already
/// gone may take Zenoh up to its own 10 s timeout to close; the bridge has nothing left to
/// relay by then, and the peer learns of the end from the liveliness token or the lease anyway.
pub(crate) fn close(session: zenoh::Session) {
    let (done, closed) = std::sync::mpsc::channel();
    let closer = std::thread::spawn(move || {
        let _ = session.close().wait();
        let _ = done.send(());
    });
    if closed.recv_timeout(CLOSE_WAIT).is_ok() {
        let _ = closer.join();
    }
}

/// This bridge's liveliness token and the other bridges' tokens.
pub(crate) struct Peers {
    _token: zenoh::liveliness::LivelinessToken,
    subscriber:
        zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
    prefix: String,
    /// This bridge's own host (its own token is not a peer).
    host: String,
    endpoints: Vec<String>,
}

impl Peers {
    pub(crate) fn watch(session: &zenoh::Session, rig: &Rig, host: &str) -> Result<Peers> {
        let prefix = format!("hilrig/{}/bridge/", rig.name);
        let token = session
            .liveliness()
            .declare_token(format!("{prefix}{host}"))
            .wait()
            .map_err(|e| anyhow!("cannot declare this bridge's liveliness: {e}"))?;
        let subscriber = session
            .liveliness()
            .declare_subscriber(format!("{prefix}*"))
            .history(true)
            .wait()
            .map_err(|e| anyhow!("cannot watch the other bridges: {e}"))?;
        Ok(Peers {
            _token: token,
            subscriber,
            prefix,
            host: host.to_string(),
            endpoints: peers_of(rig, host),
        })
    }

    /// Waits up to `timeout` for a peer to come or go, and says so. A peer that goes while the
    /// bridge relays is logged; the plant's budgets and the units' watchdogs act on it.
    pub(crate) fn poll(&mut self, timeout: Duration, shared: &Shared, role: &Role) {
        let Ok(Some(sample)) = self.subscriber.recv_timeout(timeout) else {
            return;
        };
        let key = sample.key_expr().as_str();
        let Some(host) = key.strip_prefix(&self.prefix) else {
            return;
        };
        if host == self.host {
            return;
        }
        match sample.kind() {
            SampleKind::Put => {
                eprintln!("bridge: link to host '{host}' is up");
            }
            SampleKind::Delete => {
                let side = match role {
                    Role::Plant(_) => "the plant stops the rig within the unit's budget",
                    Role::Units(_) => "each unit's watchdog brings its stand to its safe state",
                };
                eprintln!("bridge: link to host '{host}' is down ({side})");
                if !shared.stopping() {
                    shared.fail(format!("the link to host '{host}' was lost during the run"));
                }
            }
        }
    }

    /// The endpoints this bridge connects to, for messages.
    pub(crate) fn describe_endpoints(&self) -> String {
        if self.endpoints.is_empty() {
            "its peers (they connect to this host)".to_string()
        } else {
            self.endpoints.join(", ")
        }
    }
}
