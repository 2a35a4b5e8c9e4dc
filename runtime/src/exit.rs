//! Exit codes of every hilrig command (written down in the README).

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
