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

/// One computer of the rig.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Host {
    /// Host name (`hilrig bridge --host NAME`).
    pub name: String,
    /// Zenoh endpoints its bridge listens on (`tcp/ADDR:PORT`), in config order.
    pub listen: Vec<String>,
}
