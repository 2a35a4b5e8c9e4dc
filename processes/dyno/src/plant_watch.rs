//! Whether the plant is still there, for a lockstep unit that has heard nothing for its
//! `watchdog_s`.
//!
//! In lockstep a healthy plant may be silent for longer than a unit's watchdog: it waits (up to
//! `lockstep_timeout_s`) for another unit's answer or for its logger. Silence alone then cannot
//! tell a waiting plant from a dead one, so a unit whose plant is on this host watches the
//! plant's process (the pid of the rig description) through a pidfd opened at the first
//! command: it reads ready the moment the process dies, even before it is reaped. A dead plant
//! fires the watchdog at `watchdog_s`, as in realtime; a live one is waited for up to
//! `lockstep_timeout_s + 1`.
//!
//! A check is one `poll` with no timeout: no allocation, no file system. It still runs only
//! while the plant is silent past the unit's own budget, at most every [`CHECK_EVERY_NS`].

use hilrig_runtime::clock;
use hilrig_runtime::process_watch::ProcessWatch;

/// Longest time between two checks while the plant stays silent, ns.
pub(crate) const CHECK_EVERY_NS: u64 = 20_000_000;

/// The plant a lockstep unit watches.
#[derive(Debug)]
pub(crate) struct PlantWatch {
    /// The plant's process (the pid of its rig description); one that cannot be watched reads
    /// alive and the lockstep budget applies.
    pub(crate) process: ProcessWatch,
    /// How long a live plant may stay silent, ns (`lockstep_timeout_s + 1`, at least the
    /// unit's watchdog).
    pub(crate) may_wait_ns: u64,
    /// When to look again (0: at once), on the unit's clock, ns.
    next_check_ns: u64,
    /// The last check's answer.
    alive: bool,
}

impl PlantWatch {
    /// Watches the plant with process id `pid`, which may stay silent `may_wait_ns` while alive.
    pub(crate) fn new(pid: u32, may_wait_ns: u64) -> PlantWatch {
        PlantWatch {
            process: ProcessWatch::open(pid),
            may_wait_ns,
            next_check_ns: 0,
            alive: true,
        }
    }

    /// Whether the plant's process is alive at `now` (ns), checked at most every
    /// [`CHECK_EVERY_NS`]; an unanswerable check reads alive (the lockstep budget still
    /// applies).
    pub(crate) fn alive(&mut self, now: u64) -> bool {
        if now < self.next_check_ns {
            return self.alive;
        }
        self.alive = self.process.alive();
        self.next_check_ns = clock::now_ns() + CHECK_EVERY_NS;
        self.alive
    }

    /// When the unit must look again, ns on its clock.
    pub(crate) fn next_check_ns(&self) -> u64 {
        self.next_check_ns
    }
}
