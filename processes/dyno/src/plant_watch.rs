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
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

/// Longest time between two checks while the plant stays silent, ns.
pub(crate) const CHECK_EVERY_NS: u64 = 20_000_000;

/// The plant a lockstep unit watches.
#[derive(Debug)]
pub(crate) struct PlantWatch {
    /// The plant's process id, from its rig description.
    pub(crate) pid: u32,
    /// A pidfd on the plant's process (`None`: it could not be opened; the plant then reads
    /// alive and the lockstep budget applies).
    process: Option<OwnedFd>,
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
            pid,
            process: open_pidfd(pid),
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
        self.alive = self.process.as_ref().is_none_or(|fd| !exited(fd));
        self.next_check_ns = clock::now_ns() + CHECK_EVERY_NS;
        self.alive
    }

    /// When the unit must look again, ns on its clock.
    pub(crate) fn next_check_ns(&self) -> u64 {
        self.next_check_ns
    }
}

/// A pidfd on process `pid`, if it runs and may be watched.
fn open_pidfd(pid: u32) -> Option<OwnedFd> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    // SAFETY: pidfd_open takes a pid and flags and returns a new descriptor or -1.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid, 0) };
    let fd = i32::try_from(fd).ok().filter(|fd| *fd >= 0)?;
    // SAFETY: fd is a descriptor we own from here on.
    Some(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Whether the process of pidfd `fd` has exited (the pidfd polls readable).
fn exited(fd: &OwnedFd) -> bool {
    let mut poll = libc::pollfd {
        fd: fd.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd, no timeout.
    let ready = unsafe { libc::poll(&mut poll, 1, 0) };
    ready > 0 && poll.revents & libc::POLLIN != 0
}
