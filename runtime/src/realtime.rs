//! Real-time settings a hard-timed process asks for: CPU pinning, SCHED_FIFO, mlockall.
//!
//! Each is requested, never assumed: [`apply`] returns what was granted and what was refused
//! and why, and the process prints that one line at start-up, so a user reading a run knows
//! whether its timing figures came from a pinned, locked, FIFO-scheduled loop or not.

/// What a process asks for.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RealtimeRequest {
    /// Pin the calling thread to this CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1..=99 for the calling thread.
    pub fifo_priority: Option<i32>,
    /// Lock all current and future memory (no page faults on the hard path).
    pub lock_memory: bool,
}

/// What was granted, for the start-up line.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RealtimeGrant {
    /// What the kernel granted, each as a few words ("CPU 2", "SCHED_FIFO 80", …).
    pub granted: Vec<String>,
    /// What it refused, each with the reason.
    pub refused: Vec<String>,
}

impl RealtimeGrant {
    /// "granted: …; refused: …" (or "nothing requested").
    pub fn line(&self) -> String {
        match (self.granted.is_empty(), self.refused.is_empty()) {
            (true, true) => "real-time: nothing requested (plain scheduling)".to_string(),
            _ => format!(
                "real-time: granted: {}; refused: {}",
                if self.granted.is_empty() {
                    "none".to_string()
                } else {
                    self.granted.join(", ")
                },
                if self.refused.is_empty() {
                    "none".to_string()
                } else {
                    self.refused.join(", ")
                }
            ),
        }
    }
}

fn errno_text() -> String {
    std::io::Error::last_os_error().to_string()
}

/// Applies `request` to the calling thread/process; never fails, reports instead.
pub fn apply(request: &RealtimeRequest) -> RealtimeGrant {
    let mut grant = RealtimeGrant::default();
    // Linux delays SCHED_OTHER timer wake-ups by up to the thread's timer slack (50 µs by
    // default) to batch them; a hard-timed loop wants its deadline, always.
    // SAFETY: prctl(PR_SET_TIMERSLACK) takes a value in ns and has no memory effects.
    if unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) } == 0 {
        grant.granted.push("timer slack 1 ns".to_string());
    } else {
        grant
            .refused
            .push(format!("timer slack 1 ns ({})", errno_text()));
    }
    if let Some(cpu) = request.cpu {
        let ids = core_affinity::get_core_ids().unwrap_or_default();
        match ids.iter().find(|c| c.id == cpu) {
            Some(core) if core_affinity::set_for_current(*core) => {
                grant.granted.push(format!("pinned to CPU {cpu}"))
            }
            Some(_) => grant
                .refused
                .push(format!("pinning to CPU {cpu} ({})", errno_text())),
            None => grant.refused.push(format!(
                "pinning to CPU {cpu} (this machine has CPUs 0..{})",
                ids.len()
            )),
        }
    }
    if let Some(priority) = request.fifo_priority {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: pid 0 = the calling thread; param is a valid sched_param.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            grant
                .granted
                .push(format!("SCHED_FIFO priority {priority}"));
        } else {
            grant
                .refused
                .push(format!("SCHED_FIFO priority {priority} ({})", errno_text()));
        }
    }
    if request.lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            grant.granted.push("mlockall".to_string());
        } else {
            grant.refused.push(format!("mlockall ({})", errno_text()));
        }
    }
    grant
}

/// CPU time the hypervisor has taken from this machine's CPUs since boot, ms: the `steal`
/// column of `/proc/stat`, time in which no process of this machine ran, whatever its priority.
/// A difference over a run says how much of its timing the machine itself lost. `None` where
/// the kernel does not report it.
pub fn cpu_stolen_ms() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    // SAFETY: sysconf has no memory effects.
    let ticks_per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if ticks_per_s <= 0 {
        return None;
    }
    // "cpu  user nice system idle iowait irq softirq steal …", in clock ticks.
    let ticks: u64 = stat
        .lines()
        .find(|l| l.starts_with("cpu "))?
        .split_whitespace()
        .nth(8)?
        .parse()
        .ok()?;
    Some(ticks * 1000 / ticks_per_s as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stolen_cpu_only_grows() {
        // Linux has reported steal time since 2.6.11; it is 0 on bare metal.
        let before = cpu_stolen_ms().expect("/proc/stat reports steal time");
        std::thread::sleep(std::time::Duration::from_millis(20));
        assert!(cpu_stolen_ms().unwrap() >= before);
    }

    #[test]
    fn timer_slack_is_always_asked_for() {
        let line = apply(&RealtimeRequest::default()).line();
        assert!(line.contains("timer slack 1 ns"), "{line}");
    }

    #[test]
    fn an_impossible_cpu_is_refused_with_a_reason() {
        let grant = apply(&RealtimeRequest {
            cpu: Some(100_000),
            ..Default::default()
        });
        assert!(!grant.granted.iter().any(|g| g.contains("pinned")));
        assert!(
            grant.line().contains("refused: pinning to CPU 100000"),
            "{}",
            grant.line()
        );
    }
}
