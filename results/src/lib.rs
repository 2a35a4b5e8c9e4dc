//! The files a run leaves in its output folder, one typed definition each.
//!
//! Why a crate of its own: every process of a run writes what it did to a JSON file when it
//! exits (`hilrig plant --result plant.json`, `hilrig dyno --result dyno-<id>.json`, `hilrig log
//! --result logger.json`, `hilrig bridge --result bridge.json`), and `hilrig run` reads them to
//! write `summary.json`, which CI and other tools read in turn. Those files are contracts between
//! separate programs, just as the shared-memory messages are (those live in `hilrig-ipc-schema`).
//! Keeping each file's type here — imported by the process that writes it and by every reader —
//! means a renamed or retyped field fails to compile instead of silently reading as missing, and
//! the launcher need not link the processes whose files it reads. Outside readers of
//! `summary.json` can depend on this crate alone: it needs nothing but serde and serde_json.
//!
//! | file             | type             | written by              | read by                  |
//! |------------------|------------------|-------------------------|--------------------------|
//! | `plant.json`     | [`PlantReport`]  | the plant               | the launcher             |
//! | `dyno-<id>.json` | [`DynoReport`]   | each unit's dyno        | the launcher             |
//! | `logger.json`    | [`LoggerReport`] | the logger              | the launcher             |
//! | `bridge.json`    | [`BridgeReport`] | the plant host's bridge | people                   |
//! | `summary.json`   | [`Summary`]      | the launcher            | CI, tests, outside tools |
//!
//! Every file is pretty-printed JSON with a final newline ([`ResultFile::to_json_text`]). Key
//! names, nesting and value formats are the contract: fields may be added, never removed or
//! renamed. Units are in the names (`_s`, `_kwh`, `_us`, …); energies follow the sign stated
//! on each field. A number that is not finite is written as `null`, so a quantity that may be
//! unknown is an `Option`.

#![warn(missing_docs)]

mod bridge;
mod dyno;
pub mod exit;
mod logger;
mod plant;
mod summary;
mod test;
#[cfg(test)]
mod tests;

pub use bridge::BridgeReport;
pub use dyno::{BadFrames, CanReport, DynoReport, InjectedFrames, SafeState, SimStandReport};
pub use exit::Outcome;
pub use logger::LoggerReport;
pub use plant::{
    ENERGY_BALANCE_TOLERANCE, EnergyReport, LimitReport, Percentiles, PlantReport, ReactionRecord,
    Rejected, SpeedError, TimingReport, TransitionRecord, UnitElectrical, UnitEnergy,
};
pub use summary::{
    LoggerSummary, MutualLoad, ProcessRecord, RigMutualLoad, Summary, Timing, UnitSummary,
};
pub use test::{CheckReport, ExcursionReport, StepReport, TestReport};

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// A file a run leaves behind: how it is read and written, the same for every one.
pub trait ResultFile: Serialize + DeserializeOwned {
    /// Reads and parses the file at `path`.
    fn read(path: &Path) -> Result<Self, ResultFileError> {
        let text = std::fs::read_to_string(path).map_err(|e| ResultFileError {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        serde_json::from_str(&text).map_err(|e| ResultFileError {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    }

    /// The file's text: pretty JSON and a final newline.
    fn to_json_text(&self) -> String {
        // Serialising these plain structs cannot fail (string keys, no custom serialisers).
        serde_json::to_string_pretty(self).expect("a result file serialises") + "\n"
    }

    /// Writes the file's text to `path`.
    fn write(&self, path: &Path) -> Result<(), ResultFileError> {
        std::fs::write(path, self.to_json_text()).map_err(|e| ResultFileError {
            path: path.to_path_buf(),
            reason: format!("cannot write it: {e}"),
        })
    }
}

impl ResultFile for PlantReport {}
impl ResultFile for DynoReport {}
impl ResultFile for LoggerReport {}
impl ResultFile for BridgeReport {}
impl ResultFile for Summary {}

/// A result file that could not be read, parsed or written: which file, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResultFileError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong, for people.
    pub reason: String,
}

impl std::fmt::Display for ResultFileError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "'{}': {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for ResultFileError {}
