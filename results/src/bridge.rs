//! `bridge.json`: how the bridge on the plant's host ended (`hilrig bridge --result`).

use serde::{Deserialize, Serialize};

/// How a bridge ended: the whole of its result file.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BridgeReport {
    /// Exit code of the process (`hilrig_runtime::exit`).
    pub exit_code: i32,
    /// What happened, for people (one line).
    pub message: String,
    /// Messages relayed toward the units (commands and rig descriptions).
    pub down: u64,
    /// Messages relayed toward the plant (answers and hellos).
    pub up: u64,
    /// Messages refused (not hilrig, another schema, wrong direction or unit).
    pub refused: u64,
    /// Connections refused at the transport: QUIC (TLS 1.3) handshakes that failed on this
    /// bridge's listen endpoints (no certificate, or one the rig's CA did not sign). Such a peer
    /// never had a Zenoh session; one that tries plain TCP or TLS over TCP finds no listener.
    /// Always 0 on an insecure link, which refuses no one.
    #[serde(default)]
    pub refused_peers: u64,
}

impl BridgeReport {
    /// The file's name in a run's output folder (`hilrig run` starts one bridge, on the
    /// plant's host).
    pub const FILE_NAME: &str = "bridge.json";
}
