//! Pacing and timing evidence of the plant loop.
//!
//! Realtime pacing keeps an absolute grid `t0 + k·Δ`: sleep with `clock_nanosleep
//! (TIMER_ABSTIME)` until `spin_ns` before the deadline, then spin to it. Missed periods are
//! counted from the clock, not from wake-ups (ros2_control's "missed cycles"): a wake-up
//! `n·Δ` late has missed `n` periods, and the grid skips them rather than sliding.
//!
//! Every tick records, without allocating: wake lateness (realtime), compute time (wake to the
//! end of publishing) and the loop round trip (command published → every unit's answer).
//! An [`OverrunPolicy`] decides when misses become a fault. Messages about misses go through a
//! lock-free queue to a reporter thread that prints at most once per second, so the loop itself
//! never touches the terminal.

use crossbeam::queue::ArrayQueue;
use hilrig_results::TimingReport;
use hilrig_runtime::clock;
use hilrig_runtime::histogram::LatencyHistogram;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// When missed periods become a fault: the config's `[timing] overrun_policy`, or `hilrig plant
/// --overrun-policy`.
pub use hilrig_config::OverrunPolicy;

/// Timing options of the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TimingOptions {
    /// When misses become a fault.
    pub policy: OverrunPolicy,
    /// Busy-wait this long before each deadline instead of sleeping, ns (0 = sleep only).
    pub spin_ns: u64,
}

impl Default for TimingOptions {
    fn default() -> Self {
        Self {
            policy: OverrunPolicy::Count,
            spin_ns: 0,
        }
    }
}

/// What the reporter thread is told (fixed size, `Copy`).
#[derive(Clone, Copy, Debug)]
pub(crate) enum Notice {
    /// `missed` periods at tick `tick` (total so far `total`).
    Missed { tick: u64, missed: u64, total: u64 },
}

/// Prints notices at most once per second, off the hard-timed path.
pub(crate) struct Reporter {
    queue: Arc<ArrayQueue<Notice>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Reporter {
    pub(crate) fn start(rig_name: &str) -> Reporter {
        let queue = Arc::new(ArrayQueue::new(1024));
        let stop = Arc::new(AtomicBool::new(false));
        let (q, s, name) = (queue.clone(), stop.clone(), rig_name.to_string());
        let thread = std::thread::Builder::new()
            .name("plant-reporter".into())
            .spawn(move || {
                loop {
                    let done = s.load(Ordering::Relaxed);
                    let mut missed = 0;
                    let mut last = None;
                    while let Some(Notice::Missed { tick, missed: m, total }) = q.pop() {
                        missed += m;
                        last = Some((tick, total));
                    }
                    if let Some((tick, total)) = last {
                        eprintln!(
                            "plant[{name}]: missed {missed} period(s) in the last second (tick {tick}, {total} in all)"
                        );
                    }
                    if done {
                        break;
                    }
                    std::thread::park_timeout(Duration::from_secs(1));
                }
            })
            .ok();
        Reporter {
            queue,
            stop,
            thread,
        }
    }

    /// Queues a notice; drops it if the reporter is a full second behind (never blocks).
    pub(crate) fn notice(&self, notice: Notice) {
        let _ = self.queue.push(notice);
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}

/// Pacing and per-tick timing of the loop.
pub(crate) struct LoopTiming {
    options: TimingOptions,
    period_ns: u64,
    next_deadline_ns: u64,
    /// When the current tick's work began.
    tick_start_ns: u64,
    /// When the last tick's commands went out.
    pub(crate) commands_sent_ns: u64,
    pub(crate) deadline_misses: u64,
    /// This tick's period was overrun by the plant itself: the last tick's commands went out
    /// after this tick's deadline, so no unit had a period to answer them.
    pub(crate) overran: bool,
    consecutive_missing_ticks: u64,
    wake: LatencyHistogram,
    compute: LatencyHistogram,
    round_trip: LatencyHistogram,
}

impl LoopTiming {
    pub(crate) fn new(options: TimingOptions, rate_hz: f64) -> Self {
        let now = clock::now_ns();
        Self {
            options,
            period_ns: (1e9 / rate_hz).round() as u64,
            next_deadline_ns: now,
            tick_start_ns: now,
            commands_sent_ns: now,
            deadline_misses: 0,
            overran: false,
            consecutive_missing_ticks: 0,
            wake: LatencyHistogram::new(),
            compute: LatencyHistogram::new(),
            round_trip: LatencyHistogram::new(),
        }
    }

    /// Restarts the grid now (after the handshake).
    pub(crate) fn start(&mut self) {
        self.next_deadline_ns = clock::now_ns();
    }

    /// Realtime: waits for the next deadline and accounts for it. Returns the periods missed
    /// at this wake-up, or the fault the policy calls for.
    pub(crate) fn wait_deadline(&mut self) -> Result<u64, &'static str> {
        let deadline = self.next_deadline_ns;
        if self.options.spin_ns > 0 {
            clock::sleep_until_ns(deadline.saturating_sub(self.options.spin_ns));
            while clock::now_ns() < deadline {
                core::hint::spin_loop();
            }
        } else {
            clock::sleep_until_ns(deadline);
        }
        let now = clock::now_ns();
        self.tick_start_ns = now;
        self.overran = self.commands_sent_ns > deadline;
        let late_ns = now.saturating_sub(deadline);
        self.wake.record_ns(late_ns);
        let behind = late_ns / self.period_ns;
        self.next_deadline_ns = deadline + (behind + 1) * self.period_ns;
        if behind > 0 {
            self.deadline_misses += behind;
            self.consecutive_missing_ticks += 1;
        } else {
            self.consecutive_missing_ticks = 0;
        }
        match self.options.policy {
            OverrunPolicy::FaultAfterConsecutive(n) if self.consecutive_missing_ticks >= n => {
                Err("missed periods on too many consecutive ticks (overrun policy)")
            }
            OverrunPolicy::FaultAfterBudget(n) if self.deadline_misses > n => {
                Err("missed more periods than the overrun budget allows")
            }
            _ => Ok(behind),
        }
    }

    /// Lockstep: the tick's work starts now.
    pub(crate) fn tick_started(&mut self) {
        self.tick_start_ns = clock::now_ns();
    }

    /// Records a round trip ending at `answered_ns` for the commands of the last tick.
    pub(crate) fn round_trip_until(&mut self, answered_ns: u64) {
        self.round_trip
            .record_ns(answered_ns.saturating_sub(self.commands_sent_ns));
    }

    /// The tick's commands are out: records the compute time.
    pub(crate) fn commands_sent(&mut self) {
        let now = clock::now_ns();
        self.compute
            .record_ns(now.saturating_sub(self.tick_start_ns));
        self.commands_sent_ns = now;
    }

    /// The period, ns.
    pub(crate) fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Largest wake lateness and compute time so far, ns (for the live timing topic).
    pub(crate) fn maxima_ns(&self) -> (u64, u64, u64) {
        (
            self.wake.max_ns(),
            self.compute.max_ns(),
            self.round_trip.max_ns(),
        )
    }

    pub(crate) fn report(
        &self,
        realtime: String,
        hot_path_allocations: u64,
        ipc_loans: u64,
        ipc_allocations: u64,
        logger_items_dropped: u64,
    ) -> TimingReport {
        TimingReport {
            wake_lateness_us: self.wake.percentiles_us(),
            loop_round_trip_us: self.round_trip.percentiles_us(),
            compute_us: self.compute.percentiles_us(),
            deadline_misses: self.deadline_misses,
            policy: self.options.policy.describe(),
            realtime,
            hot_path_allocations,
            ipc_loans,
            ipc_allocations,
            logger_items_dropped,
            lockstep_handoff: String::new(),
            lockstep_waits_awake: 0,
            lockstep_waits_slept: 0,
        }
    }
}
