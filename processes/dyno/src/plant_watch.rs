//! Whether the plant is still there, for a lockstep unit that has heard nothing for its
//! `watchdog_s`.
//!
//! In lockstep a healthy plant may be silent for longer than a unit's watchdog: it waits (up to
//! `lockstep_timeout_s`) for another unit's answer or for its logger. Silence alone then cannot
//! tell a waiting plant from a dead one, so a unit whose plant is on this host asks iceoryx2:
//! the plant's node (`plant`, with the pid of the rig description) reads dead at once when its
//! process dies, even before it is reaped. A dead plant fires the watchdog at `watchdog_s`, as
//! in realtime; a live one is waited for up to `lockstep_timeout_s + 1`.
//!
//! The check lists the prefix's nodes (file-system reads, allocations), so it runs only while
//! the plant is silent past the unit's own budget, and at most every [`CHECK_EVERY_NS`]: never
//! while commands arrive. Its allocations are kept out of the hard-timed path's count (they are
//! the silence's, not the answer's).

use hilrig_runtime::{alloc, clock};

/// Longest time between two checks while the plant stays silent, ns.
pub(crate) const CHECK_EVERY_NS: u64 = 20_000_000;

/// The plant a lockstep unit watches.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlantWatch {
    /// The plant's process id, from its rig description.
    pub(crate) pid: u32,
    /// How long a live plant may stay silent, ns (`lockstep_timeout_s + 1`, at least the
    /// unit's watchdog).
    pub(crate) may_wait_ns: u64,
    /// When to look again (0: at once), on the unit's clock, ns.
    next_check_ns: u64,
    /// The last check's answer.
    alive: bool,
    /// Checks made so far.
    pub(crate) checks: u64,
}

impl PlantWatch {
    /// Watches the plant with process id `pid`, which may stay silent `may_wait_ns` while alive.
    pub(crate) fn new(pid: u32, may_wait_ns: u64) -> PlantWatch {
        PlantWatch {
            pid,
            may_wait_ns,
            next_check_ns: 0,
            alive: true,
            checks: 0,
        }
    }

    /// Whether the plant's node is alive at `now` (ns), checked at most every
    /// [`CHECK_EVERY_NS`]; an unanswerable check reads alive (the lockstep budget still
    /// applies). Returns the allocations the check made.
    pub(crate) fn alive(&mut self, now: u64) -> (bool, u64) {
        if now < self.next_check_ns {
            return (self.alive, 0);
        }
        let before = alloc::allocations();
        self.alive = hilrig_runtime::node::is_alive("plant", self.pid).unwrap_or(true);
        self.checks += 1;
        self.next_check_ns = clock::now_ns() + CHECK_EVERY_NS;
        (self.alive, alloc::allocations() - before)
    }

    /// When the unit must look again, ns on its clock.
    pub(crate) fn next_check_ns(&self) -> u64 {
        self.next_check_ns
    }
}
