//! Plumbing every hilrig process shares: the iceoryx2 node of a rig, the clock, signals.
//!
//! Kept apart from the roles so the plant, the dyno and the logger start up, isolate
//! themselves and shut down the same way:
//! - [`node`]: one iceoryx2 node per process under the rig's prefix (`HILRIG_IPC_PREFIX`), with
//!   an explicit iceoryx2 config so no stray `config/iceoryx2.toml` changes behaviour, and
//!   dead-node cleanup at start so a run after a crash needs no manual cleanup.
//! - [`rundir`], [`domain`]: every file of a rig its user's alone — iceoryx2's root path in a
//!   per-user 0700 directory, and `/dev/shm` names with a fresh random token per prefix, so
//!   another user can neither read, change nor take them.
//! - [`pid_record`]: the running plant's pid and start time, for the e-stop that needs no
//!   shared memory (a signal).
//! - [`clock`]: the monotonic clock and an absolute-deadline sleep (`clock_nanosleep
//!   TIMER_ABSTIME`) — iceoryx2's own waits round up to whole milliseconds.
//! - [`shutdown`]: SIGINT/SIGTERM/SIGHUP set one atomic flag that the hard-timed loops poll for
//!   free; installed after iceoryx2 has put its own capture-only handlers in place.
//! - [`exit`]: the exit codes every hilrig command uses.
//! - [`alloc`]: a counting global allocator, the evidence that hard-timed loops allocate nothing.
//! - [`histogram`]: latency histograms that record without allocating.
//! - [`realtime`]: CPU pinning, SCHED_FIFO and mlockall, requested and reported.
//! - [`handoff`]: lockstep waits that poll, yielding the CPU, before they sleep on an event.

#![warn(missing_docs)]

pub mod alloc;
pub mod clock;
pub mod domain;
pub mod exit;
pub mod handoff;
pub mod histogram;
pub mod node;
pub mod pid_record;
pub mod process_watch;
pub mod realtime;
pub mod rundir;
pub mod shutdown;
pub mod tick_span;

/// Whether process `pid` of this machine still runs (exists and is not a zombie waiting for its
/// parent). For a process that is not our child, where its iceoryx2 node may not be listed yet.
pub fn process_runs(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    // /proc/<pid>/stat: "pid (comm) S …"; the state letter follows the last ')'.
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat
            .rsplit_once(") ")
            .is_some_and(|(_, rest)| !rest.starts_with('Z') && !rest.starts_with('X')),
        Err(_) => false,
    }
}
