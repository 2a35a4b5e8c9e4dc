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
/// `hilrig test`: the plan ran on a healthy rig and a `fail` check failed (or a step timed out).
pub const TEST_FAILED: i32 = 5;

/// What exit code `code` means, in a few words (the README's table).
pub const fn word(code: i32) -> &'static str {
    match code {
        OK => "completed",
        FAULT => "fault",
        CONFIG => "bad usage or config",
        ABORTED => "stopped by a signal or a request",
        INTERNAL => "internal error",
        TEST_FAILED => "test plan failed",
        _ => "not a hilrig exit code",
    }
}

/// An error that ends a command with `code` rather than [`INTERNAL`]: a refusal the command
/// could not run past (a second plant for the rig, a second process for a unit: [`FAULT`]), or
/// a signal before it could start (`hilrig log` waiting for its rig: [`ABORTED`]). `main`
/// prints its message and exits with its code.
#[derive(Debug)]
pub struct Failure {
    /// The exit code it ends with.
    pub code: i32,
    /// What was refused and why, for people.
    pub message: String,
}

impl Failure {
    /// A refusal that is a fault ([`FAULT`]): the rig's processes disagree.
    pub fn fault(message: String) -> Failure {
        Failure {
            code: FAULT,
            message,
        }
    }

    /// Stopped by a signal before the command could do anything ([`ABORTED`]).
    pub fn aborted(message: String) -> Failure {
        Failure {
            code: ABORTED,
            message,
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Failure {}

/// The exit code for a command that failed with `error`: a [`Failure`]'s own code anywhere in
/// its chain, else [`INTERNAL`].
pub fn code_of(error: &(dyn std::error::Error + 'static)) -> i32 {
    let mut cause = Some(error);
    while let Some(e) = cause {
        if let Some(r) = e.downcast_ref::<Failure>() {
            return r.code;
        }
        cause = e.source();
    }
    INTERNAL
}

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
