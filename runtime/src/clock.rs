//! The monotonic clock and an absolute-deadline sleep.
//!
//! A periodic loop that sleeps *for* a period drifts by its own compute time and wake-up
//! latency; one that sleeps *until* `t0 + k·Δ` does not. iceoryx2's WaitSet rounds timeouts up
//! to whole milliseconds, so the plant keeps its own deadline with `clock_nanosleep(
//! CLOCK_MONOTONIC, TIMER_ABSTIME)`. Neither function allocates or locks.

/// Nanoseconds on `CLOCK_MONOTONIC`.
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Sleeps until `deadline_ns` on `CLOCK_MONOTONIC` (returns at once if it has passed).
/// A signal ends the sleep early; the caller's loop checks [`crate::shutdown`] and its deadline.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            core::ptr::null_mut(),
        )
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleep_until_reaches_the_deadline() {
        let start = now_ns();
        let deadline = start + 2_000_000;
        sleep_until_ns(deadline);
        assert!(now_ns() >= deadline);
        // a deadline in the past returns at once (no assertion on duration: timing is for benches)
        sleep_until_ns(start);
    }
}
