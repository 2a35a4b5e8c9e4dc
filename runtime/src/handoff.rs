//! Lockstep hand-offs: poll, yielding the CPU between polls, before sleeping on an event.
//!
//! A lockstep tick is two hand-offs: the plant writes the setpoints and the units compute, the
//! units write their answers and the plant steps. Each side has nothing to do while the other
//! works. Sleeping on an iceoryx2 event and being woken costs a process wake-up: on the 2-core
//! development VM about 25–60 µs per round trip, three times the tick's own work. A waiter
//! that instead polls its blackboard and calls `sched_yield` between polls sees the peer's
//! write within a microsecond or two, and still gives the CPU to every other runnable process
//! (a logger, the peer itself on a machine with fewer cores than processes) at each poll.
//!
//! The poll is bounded: after [`YieldPoll`]'s budget the waiter sleeps on its event as before,
//! so a slow peer (a logger catching up, a stalled process) costs sleeping, not a spinning
//! core. No wake-up is lost by polling: an iceoryx2 0.10 notifier only writes to its socket
//! when the listener has consumed the previous notification, so a listener that polls and
//! later sleeps finds the notification pending and re-checks.
//!
//! Realtime runs never poll: their units answer within the period and their waits are the
//! period's sleep. A thread under SCHED_FIFO or SCHED_RR never polls either: there
//! `sched_yield` gives way only to its own priority, and a logger at normal priority would
//! starve on a machine with no core to spare.

use crate::clock;

/// How long a lockstep waiter polls before it sleeps on its event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct YieldPoll {
    budget_ns: u64,
    off: Option<NoPolling>,
}

/// Why a [`YieldPoll`] never polls, for the process's start-up line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoPolling {
    /// The config asked for none (`[timing] lockstep_yield_us = 0`).
    Configured,
    /// The calling thread runs under a real-time scheduling class.
    RealtimeScheduler,
    /// A realtime run: waits are the period's.
    Realtime,
}

impl YieldPoll {
    /// Polls for up to `budget_us` per wait, unless the calling thread is under SCHED_FIFO or
    /// SCHED_RR (then never). Call it on the thread that will wait, after its scheduling class
    /// is set.
    pub fn for_this_thread(budget_us: u64) -> YieldPoll {
        if budget_us == 0 {
            return YieldPoll::never(NoPolling::Configured);
        }
        // SAFETY: sched_getscheduler(0) reads the calling thread's policy; no memory effects.
        let policy = unsafe { libc::sched_getscheduler(0) };
        if policy == libc::SCHED_FIFO || policy == libc::SCHED_RR {
            return YieldPoll::never(NoPolling::RealtimeScheduler);
        }
        YieldPoll {
            budget_ns: budget_us.saturating_mul(1000),
            off: None,
        }
    }

    /// Never polls, for the reason given: every wait sleeps on its event at once.
    pub const fn never(why: NoPolling) -> YieldPoll {
        YieldPoll {
            budget_ns: 0,
            off: Some(why),
        }
    }

    /// The budget per wait, ns (0: never polls).
    pub fn budget_ns(&self) -> u64 {
        self.budget_ns
    }

    /// For a wait that began at `started_ns` (on [`clock::now_ns`]) and whose condition does
    /// not hold yet: within the budget, yields the CPU once and returns true (poll again);
    /// past it, returns false (sleep on the event). No allocation, no lock.
    pub fn again(&self, started_ns: u64) -> bool {
        if self.budget_ns == 0 || clock::now_ns().saturating_sub(started_ns) >= self.budget_ns {
            return false;
        }
        std::thread::yield_now();
        true
    }

    /// One line for a process's log: what its lockstep waits do.
    pub fn describe(&self) -> String {
        match self.off {
            None => format!(
                "lockstep waits poll (yielding the CPU) for up to {} µs, then sleep on their event",
                self.budget_ns / 1000
            ),
            Some(NoPolling::Configured) => {
                "lockstep waits sleep on their event ([timing] lockstep_yield_us = 0)".to_string()
            }
            Some(NoPolling::RealtimeScheduler) => {
                "lockstep waits sleep on their event (a SCHED_FIFO/RR thread does not \
                 yield-poll: normal-priority processes would starve)"
                    .to_string()
            }
            Some(NoPolling::Realtime) => "realtime: waits are the period's".to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_budget_never_polls() {
        let p = YieldPoll::for_this_thread(0);
        assert_eq!(p, YieldPoll::never(NoPolling::Configured));
        assert!(!p.again(clock::now_ns()));
        assert!(
            p.describe().contains("lockstep_yield_us = 0"),
            "{}",
            p.describe()
        );
    }

    #[test]
    fn polling_stops_at_the_budget() {
        // A test thread runs under the normal scheduler.
        let p = YieldPoll::for_this_thread(2_000);
        assert_eq!(p.budget_ns(), 2_000_000);
        let start = clock::now_ns();
        let mut polls = 0u64;
        while p.again(start) {
            polls += 1;
        }
        let spent_ns = clock::now_ns() - start;
        assert!(polls >= 1, "it polled at least once");
        assert!(
            spent_ns >= 2_000_000,
            "it polled for its whole budget: {spent_ns} ns"
        );
        // A wait that began long ago sleeps at once.
        assert!(!p.again(start.saturating_sub(10_000_000)));
    }

    #[test]
    fn a_fifo_thread_never_polls() {
        let p = std::thread::spawn(|| {
            let param = libc::sched_param { sched_priority: 1 };
            // SAFETY: pid 0 = this thread; param is a valid sched_param.
            if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
                return None; // not permitted here: nothing to check
            }
            Some(YieldPoll::for_this_thread(1_000))
        })
        .join()
        .expect("thread");
        match p {
            Some(p) => assert_eq!(p, YieldPoll::never(NoPolling::RealtimeScheduler)),
            None => eprintln!("SCHED_FIFO not permitted here; the FIFO case is not checked"),
        }
    }
}
