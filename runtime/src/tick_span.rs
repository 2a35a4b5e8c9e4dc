//! A span of consecutive ticks as the fault-injection flags write it (`TICK[+COUNT]`): one
//! parser and one membership test for `hilrig dyno --inject` and `hilrig plant --inject`.

/// Ticks `at_tick ..= at_tick + count - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickSpan {
    /// First tick of the span.
    pub at_tick: u64,
    /// How many consecutive ticks (≥ 1).
    pub count: u64,
}

impl TickSpan {
    /// Parses `span` (`TICK` or `TICK+COUNT`, the part after `KIND@` of the flag `whole`);
    /// errors quote `whole` and end with `usage`.
    pub fn parse(span: &str, whole: &str, usage: &str) -> Result<TickSpan, String> {
        let (tick, count) = span.split_once('+').unwrap_or((span, "1"));
        let number = |t: &str| {
            t.parse::<u64>()
                .map_err(|_| format!("'{t}' in '{whole}' is not a whole number: {usage}"))
        };
        let count = number(count)?;
        if count == 0 {
            return Err(format!("'{whole}': COUNT must be at least 1"));
        }
        Ok(TickSpan {
            at_tick: number(tick)?,
            count,
        })
    }

    /// Whether `tick` is in the span.
    pub fn covers(&self, tick: u64) -> bool {
        tick >= self.at_tick && tick - self.at_tick < self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_span_is_its_first_tick_and_count() {
        let s = TickSpan::parse("100+20", "x@100+20", "use …").unwrap();
        assert_eq!((s.at_tick, s.count), (100, 20));
        assert!(!s.covers(99) && s.covers(100) && s.covers(119) && !s.covers(120));
        assert_eq!(TickSpan::parse("7", "x@7", "").unwrap().count, 1);
        for bad in ["", "x", "1+0", "1+y", "+3"] {
            assert!(TickSpan::parse(bad, bad, "").is_err(), "{bad}");
        }
    }
}
