//! Exit codes of every hilrig command (the README has the table) and the outcome of a run that
//! they report: part of the contract with scripts and CI, like the files.

/// The run completed, or the command did what it was asked.
pub const OK: i32 = 0;
/// The rig faulted (a unit failed, a limit tripped, a handshake was refused).
pub const FAULT: i32 = 1;
/// Bad usage or a bad config: nothing was started.
pub const CONFIG: i32 = 2;
/// Stopped by a signal or a stop request before completing.
pub const ABORTED: i32 = 3;
/// An internal error (I/O, IPC set-up): see the message.
pub const INTERNAL: i32 = 4;

/// How a run ended: the `outcome` word of the plant's report and of `summary.json`, and the
/// exit code of `hilrig plant` and `hilrig run`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Outcome {
    /// The run did what it was asked (a run is this until something faults or stops it).
    #[default]
    Completed,
    /// The rig faulted (a unit failed, a limit tripped, a process exited on its own).
    Fault,
    /// A signal or a stop request ended the run before it completed.
    Aborted,
}

impl Outcome {
    /// Every outcome.
    pub const ALL: [Outcome; 3] = [Outcome::Completed, Outcome::Fault, Outcome::Aborted];

    /// The word, as in the result files and on the terminal.
    pub const fn word(self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Fault => "fault",
            Outcome::Aborted => "aborted",
        }
    }

    /// The exit code that reports this outcome.
    pub const fn exit_code(self) -> i32 {
        match self {
            Outcome::Completed => OK,
            Outcome::Fault => FAULT,
            Outcome::Aborted => ABORTED,
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.word())
    }
}

impl serde::Serialize for Outcome {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.word())
    }
}

impl<'de> serde::Deserialize<'de> for Outcome {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let word = String::deserialize(deserializer)?;
        Outcome::ALL
            .into_iter()
            .find(|o| o.word() == word)
            .ok_or_else(|| {
                serde::de::Error::custom(format!(
                    "'{word}' is not an outcome: use completed, fault or aborted"
                ))
            })
    }
}
