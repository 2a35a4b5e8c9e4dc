//! `[[host]]`, `[rig] plant_host` and `[[unit]] host`: which computer each process of a rig runs
//! on, and where the bridges between them listen.
//!
//! Shared memory ends at a machine's edge. A unit on another host reaches the plant through two
//! bridges (`hilrig bridge CONFIG --host NAME`, one per host) that relay the unit's services over
//! Zenoh; local units keep zero-copy shared memory. Every host loads the same file, so every
//! bridge knows the whole topology, and the handshake's config hash still spans hosts.
//!
//! Only the endpoints written here are opened: a bridge listens on its own host's `listen`
//! endpoints and connects to its peers' (the plant's host to every host with units, each of
//! those to the plant's host); multicast and gossip scouting stay off.
//!
//! The link is QUIC, whose TLS 1.3 handshake authenticates both ends: each host holds a certificate and key signed by
//! the rig's own CA ([`Credentials`]), and a bridge lets in only a peer that shows one. A rig
//! says `[rig] insecure_link = true` to run plain TCP instead ([`crate::Rig::insecure_link`]).

use std::path::PathBuf;

/// One computer of the rig.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Host {
    /// Host name (`hilrig bridge --host NAME`).
    pub name: String,
    /// Zenoh endpoints its bridge listens on (`quic/ADDR:PORT`, or `tcp/ADDR:PORT` on an
    /// insecure link), in config order.
    pub listen: Vec<String>,
    /// The files its bridge authenticates with; `None` on a rig without a secured link.
    pub credentials: Option<Credentials>,
}

/// A host's TLS credentials, paths resolved from the config file's folder. Only the host itself
/// needs its private key; the CA certificate and the host certificates are not secret.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Credentials {
    /// The rig's CA certificate (PEM): the only issuer a peer's certificate is accepted from.
    pub ca_certificate: PathBuf,
    /// The host's certificate (PEM), shown to peers both when listening and when connecting.
    pub certificate: PathBuf,
    /// The host's private key (PEM), which must be readable by its owner only.
    pub private_key: PathBuf,
}
