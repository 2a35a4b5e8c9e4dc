//! How the plant paces its ticks and how each process asks to be scheduled: `[rig] mode` and
//! `[timing]`, resolved.

use crate::rig::ParseWordError;
use std::fmt;
use std::str::FromStr;

/// How the plant paces its ticks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Wait for every unit's answer before the next tick; as fast as the processes allow;
    /// bit-for-bit repeatable.
    Lockstep,
    /// Keep an absolute-time period and never wait; late answers are counted.
    Realtime,
}

impl Mode {
    /// The config word.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }

    /// Parses the config word.
    pub fn parse(word: &str) -> Option<Mode> {
        match word {
            "lockstep" => Some(Mode::Lockstep),
            "realtime" => Some(Mode::Realtime),
            _ => None,
        }
    }
}

/// Real-time scheduling a process asks for (granted or refused at start-up, and reported).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Realtime {
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority 1..=99.
    pub fifo_priority: Option<i32>,
    /// mlockall.
    pub lock_memory: bool,
}

/// When missed periods fault the rig.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum OverrunPolicy {
    /// Count and report only.
    #[default]
    Count,
    /// Fault after this many consecutive ticks with a miss.
    FaultAfterConsecutive(u64),
    /// Fault when the total of missed periods exceeds this.
    FaultAfterBudget(u64),
}

impl OverrunPolicy {
    /// In words, for reports: `count`, `fault after N consecutive`, `fault after a budget of N`.
    pub fn describe(self) -> String {
        match self {
            OverrunPolicy::Count => "count".to_string(),
            OverrunPolicy::FaultAfterConsecutive(n) => format!("fault after {n} consecutive"),
            OverrunPolicy::FaultAfterBudget(n) => format!("fault after a budget of {n}"),
        }
    }
}

/// The command line's words: `count`, `consecutive:N`, `budget:N` (what [`FromStr`] reads).
impl fmt::Display for OverrunPolicy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OverrunPolicy::Count => f.write_str("count"),
            OverrunPolicy::FaultAfterConsecutive(n) => write!(f, "consecutive:{n}"),
            OverrunPolicy::FaultAfterBudget(n) => write!(f, "budget:{n}"),
        }
    }
}

/// Reads the command line's words: `count`, `consecutive:N` (N = 0 reads as 1: a fault at the
/// first miss) or `budget:N`. The config file spells a policy as two keys (`[timing]
/// overrun_policy` and `overrun_limit`) and is resolved with its own errors.
impl FromStr for OverrunPolicy {
    type Err = ParseWordError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let number = |n: &str| {
            n.parse::<u64>()
                .map_err(|e| ParseWordError::new(format!("'{n}' is not a count: {e}")))
        };
        match text.split_once(':') {
            None if text == "count" => Ok(OverrunPolicy::Count),
            Some(("consecutive", n)) => Ok(OverrunPolicy::FaultAfterConsecutive(number(n)?.max(1))),
            Some(("budget", n)) => Ok(OverrunPolicy::FaultAfterBudget(number(n)?)),
            _ => Err(ParseWordError::new(format!(
                "'{text}': use count, consecutive:N or budget:N"
            ))),
        }
    }
}

/// The largest `[timing] lockstep_yield_us`, µs.
pub const MAX_LOCKSTEP_YIELD_US: u64 = 100_000;

/// `[timing]`, resolved.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timing {
    /// Overrun policy.
    pub overrun_policy: OverrunPolicy,
    /// Deadline spin, µs.
    pub spin_us: u64,
    /// Lockstep: how long the plant (waiting for the units' answers) and each unit (waiting
    /// for the next command) poll, yielding the CPU between polls, before they sleep on their
    /// event, µs. 0: always sleep.
    pub lockstep_yield_us: u64,
    /// The plant's real-time requests.
    pub plant: Realtime,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrun_policy_reads_and_writes_the_command_line_words() {
        for (word, policy) in [
            ("count", OverrunPolicy::Count),
            ("consecutive:3", OverrunPolicy::FaultAfterConsecutive(3)),
            ("budget:0", OverrunPolicy::FaultAfterBudget(0)),
        ] {
            assert_eq!(word.parse::<OverrunPolicy>(), Ok(policy));
            assert_eq!(policy.to_string(), word);
        }
        // A fault after zero consecutive misses means at the first.
        assert_eq!(
            "consecutive:0".parse(),
            Ok(OverrunPolicy::FaultAfterConsecutive(1))
        );
        let refused = |text: &str| text.parse::<OverrunPolicy>().unwrap_err().to_string();
        assert_eq!(
            refused("sometimes"),
            "'sometimes': use count, consecutive:N or budget:N"
        );
        assert!(
            refused("budget:x").starts_with("'x' is not a count: "),
            "{}",
            refused("budget:x")
        );
        assert_eq!(
            OverrunPolicy::FaultAfterBudget(7).describe(),
            "fault after a budget of 7"
        );
    }
}
