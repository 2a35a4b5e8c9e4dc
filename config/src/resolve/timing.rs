//! `[timing]`: the overrun policy, the lockstep hand-off's polling, and the plant's real-time
//! requests.

use crate::defaults;
use crate::raw::RawTiming;
use crate::resolve::check::Check;
use crate::rig::{MAX_LOCKSTEP_YIELD_US, OverrunPolicy, Realtime, Timing};

/// `[timing]`.
pub(crate) fn resolve_timing(c: &mut Check, t: &RawTiming) -> Timing {
    Timing {
        overrun_policy: overrun_policy(c, t),
        spin_us: t.spin_us.unwrap_or(defaults::SPIN_US),
        lockstep_yield_us: match t.lockstep_yield_us {
            None => defaults::LOCKSTEP_YIELD_US,
            Some(us) if us > MAX_LOCKSTEP_YIELD_US => {
                c.fail(
                    "timing.lockstep_yield_us",
                    format!(
                        "{us} µs: at most {MAX_LOCKSTEP_YIELD_US} µs (a wait longer than that \
                         is for something slow, and sleeping is right then)"
                    ),
                );
                defaults::LOCKSTEP_YIELD_US
            }
            Some(us) => us,
        },
        plant: Realtime {
            cpu: t.plant_cpu,
            fifo_priority: c.fifo_priority("timing.plant_fifo_priority", t.plant_fifo_priority),
            lock_memory: t.lock_memory.unwrap_or(defaults::LOCK_MEMORY),
        },
    }
}

/// `overrun_policy` and, for the two fault policies, `overrun_limit`.
fn overrun_policy(c: &mut Check, t: &RawTiming) -> OverrunPolicy {
    let limit = |c: &mut Check| match t.overrun_limit {
        Some(n) if n > 0 => n,
        _ => {
            c.fail(
                "timing.overrun_limit",
                "the fault policies need overrun_limit ≥ 1",
            );
            1
        }
    };
    match t.overrun_policy.as_deref() {
        None | Some("count") => OverrunPolicy::Count,
        Some("fault_after_consecutive") => OverrunPolicy::FaultAfterConsecutive(limit(c)),
        Some("fault_after_budget") => OverrunPolicy::FaultAfterBudget(limit(c)),
        Some(other) => {
            c.fail(
                "timing.overrun_policy",
                format!(
                    "'{other}': use \"count\", \"fault_after_consecutive\" or \
                     \"fault_after_budget\""
                ),
            );
            OverrunPolicy::Count
        }
    }
}
