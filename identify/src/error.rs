//! The one error type of this crate. Why one enum with a variant per kind of place: a person
//! fixing a record or a setting must be told *where* (the file, the line and column, or the
//! signal) and *why*, without reading this crate.

use std::path::PathBuf;

/// Why a record could not be read or an identification not be done. Every message names the
/// file (or the record's origin), the line/column or the signal, and the reason.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// A file could not be read.
    #[error("cannot read '{path}': {error}")]
    Read {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// A file or folder could not be written.
    #[error("cannot write '{path}': {error}")]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        error: std::io::Error,
    },
    /// A CSV header cell is wrong (unknown unit, missing unit, a column given twice, …).
    #[error("{file}: line {line}, column {column} ({header:?}): {reason}")]
    Header {
        /// The file (or label of the text).
        file: String,
        /// Line of the header, 1-based.
        line: usize,
        /// Column, 1-based.
        column: usize,
        /// The header cell as written.
        header: String,
        /// Why it is refused, and what would be accepted.
        reason: String,
    },
    /// A line of a CSV is wrong (not a number, time not increasing, negative speed, a gap, …).
    #[error("{file}: line {line}: {reason}")]
    Line {
        /// The file (or label of the text).
        file: String,
        /// Line number, 1-based, header included.
        line: usize,
        /// Why it is refused.
        reason: String,
    },
    /// A signal of a record (or a topic/field of a recording) is missing or unusable.
    #[error("{file}: {signal}: {reason}")]
    Signal {
        /// The file or the record's origin.
        file: String,
        /// The signal: `speed_mps`, `/axle/front/feedback shaft_speed_radps`, `shaft_speed_front`.
        signal: String,
        /// Why it is refused.
        reason: String,
    },
    /// A recording could not be opened (its message names the file).
    #[error("{0}")]
    Recording(#[from] hilrig_report::recording::OpenError),
    /// The rig configuration (given, or recorded in the recording) is invalid.
    #[error("rig config {label}: {message}")]
    Config {
        /// The config's label (path, `builtin:NAME`, or the recording it came from).
        label: String,
        /// Every problem the config loader found, one per line.
        message: String,
    },
    /// The vehicle parameters cannot be simulated.
    #[error("vehicle parameters: {0}")]
    Model(#[from] hilrig_model::ModelError),
    /// An [`crate::IdentifyOptions`] field is out of range.
    #[error("identification option {field}: {reason}")]
    Option {
        /// The option's field name.
        field: String,
        /// Why it is refused.
        reason: String,
    },
    /// The virtual duplicate left the physical range (its speed became non-finite or absurd):
    /// the record and the rig do not fit together, or the gains are unstable.
    #[error("the model diverged at t = {time_s} s: {reason}")]
    Diverged {
        /// Record time of the step, s.
        time_s: f64,
        /// What went out of range.
        reason: String,
    },
}
