//! Fault injection for the fault-injection suite (`hilrig plant --inject stall@TICK[+COUNT]`):
//! the plant overruns its period on purpose, so the verdict on a plant slower than its period
//! can be proven from the outside. It busy-waits on the clock (no allocation, no system call),
//! between the step and the publishing of its commands, as a slow model would.

use hilrig_runtime::tick_span::TickSpan;

/// A deliberate overrun: on the ticks of `span`, the tick's work lasts three periods longer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlantInject {
    /// The ticks that overrun.
    pub span: TickSpan,
}

/// Periods a stalled tick's work is lengthened by.
pub(crate) const STALL_PERIODS: u64 = 3;

impl PlantInject {
    /// Parses `stall@TICK[+COUNT]`, e.g. `stall@100+200`.
    pub fn parse(text: &str) -> Result<PlantInject, String> {
        let usage = "use stall@TICK[+COUNT] (the plant's only fault is an overrun)";
        let rest = text
            .strip_prefix("stall@")
            .ok_or_else(|| format!("'{text}': {usage}"))?;
        Ok(PlantInject {
            span: TickSpan::parse(rest, text, usage)?,
        })
    }

    /// Whether `tick` is one that overruns.
    pub(crate) fn covers(&self, tick: u64) -> bool {
        self.span.covers(tick)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_span_and_refuses_the_rest() {
        let i = PlantInject::parse("stall@100+20").unwrap();
        assert_eq!((i.span.at_tick, i.span.count), (100, 20));
        assert!(!i.covers(99) && i.covers(100) && i.covers(119) && !i.covers(120));
        assert_eq!(PlantInject::parse("stall@7").unwrap().span.count, 1);
        for bad in [
            "nan-torque@1",
            "stall@",
            "stall@x",
            "stall@1+0",
            "stall@1+y",
        ] {
            assert!(PlantInject::parse(bad).is_err(), "{bad}");
        }
    }
}
