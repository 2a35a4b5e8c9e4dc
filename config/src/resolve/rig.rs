//! `[rig]`: the rig's name and how the plant paces its ticks.

use crate::defaults;
use crate::raw::RawRigSection;
use crate::resolve::check::Check;
use crate::rig::Mode;

/// `[rig]`, resolved (`plant_host` is resolved with the hosts).
pub(crate) struct RigSection {
    pub(crate) name: String,
    pub(crate) mode: Mode,
    /// Hz.
    pub(crate) rate_hz: f64,
    pub(crate) stale_feedback_ticks: u64,
    /// s.
    pub(crate) lockstep_timeout_s: f64,
}

impl RigSection {
    /// Tick period, s.
    pub(crate) fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

/// `[rig]` without `plant_host`.
pub(crate) fn resolve_rig(c: &mut Check, r: &RawRigSection) -> RigSection {
    let name = r.name.clone();
    c.id("rig.name", &name);
    let mode = match r.mode.as_deref() {
        None => Mode::Lockstep,
        Some(word) => Mode::parse(word).unwrap_or_else(|| {
            c.fail(
                "rig.mode",
                format!("'{word}' is not a mode: use \"lockstep\" or \"realtime\""),
            );
            Mode::Lockstep
        }),
    };
    let rate_hz = c.num(
        "rig.rate_hz",
        r.rate_hz,
        defaults::RATE_HZ,
        "Hz",
        "between 100 and 10000 Hz",
        |v| (100.0..=10_000.0).contains(&v),
    );
    // The default budget is a time: from the rate as written (a bad rate is reported above).
    let stale_feedback_ticks = r.stale_feedback_ticks.unwrap_or_else(|| {
        let ticks = defaults::STALE_FEEDBACK_S * r.rate_hz.unwrap_or(defaults::RATE_HZ);
        (ticks.round() as u64).max(defaults::MIN_STALE_FEEDBACK_TICKS)
    });
    if stale_feedback_ticks == 0 {
        c.fail("rig.stale_feedback_ticks", "must be at least 1 tick, got 0");
    }
    let lockstep_timeout_s = c.num(
        "rig.lockstep_timeout_s",
        r.lockstep_timeout_s,
        defaults::LOCKSTEP_TIMEOUT_S,
        "s",
        "between 0.01 and 600 s",
        |v| (0.01..=600.0).contains(&v),
    );
    RigSection {
        name,
        mode,
        rate_hz,
        stale_feedback_ticks,
        lockstep_timeout_s,
    }
}
