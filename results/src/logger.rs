//! `logger.json`: what the run's logger recorded and lost (`hilrig log --result`).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a logger recorded: the whole of `logger.json`. Topics are the recording's topic names
/// (`/plant/state`, …); counts are messages. Fields are in alphabetical order, as in the file.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoggerReport {
    /// Samples lost per topic: ticks missing between the samples received.
    pub dropped: BTreeMap<String, u64>,
    /// Why recording ended.
    pub end_reason: String,
    /// Messages written per topic.
    pub written: BTreeMap<String, u64>,
}

impl LoggerReport {
    /// The file's name in a run's output folder.
    pub const FILE_NAME: &str = "logger.json";
}
