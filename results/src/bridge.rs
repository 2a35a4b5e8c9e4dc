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
}

impl BridgeReport {
    /// The file's name in a run's output folder (`hilrig run` starts one bridge, on the
    /// plant's host).
    pub const FILE_NAME: &str = "bridge.json";
}
