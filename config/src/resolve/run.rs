//! `[run]`: when a run ends.

use crate::defaults;
use crate::raw::RawRun;
use crate::resolve::check::{Check, KMH_PER_MPS};
use crate::rig::{CycleSpec, PedalSpec, RunLimits};

/// `[run]`; the defaults follow what the driver follows (`cycle`, `pedals`): a run lasts as
/// long as its cycle or pedal profile, a coasting run [`defaults::COAST_DURATION_S`].
pub(crate) fn resolve_run(
    c: &mut Check,
    raw: &RawRun,
    cycle: &CycleSpec,
    pedals: Option<&PedalSpec>,
) -> RunLimits {
    let cycle_len_s = match (cycle, pedals) {
        (_, Some(pedals)) => Some(pedals.profile.duration_s()),
        (CycleSpec::Table { cycle, .. }, None) => Some(cycle.duration_s()),
        (CycleSpec::Coast, None) => None,
    };
    let duration_s = match (raw.duration_s, cycle_len_s) {
        (Some(t), _) => c.required("run.duration_s", t, "s", "between 0 and 86400 s", |x| {
            x > 0.0 && x <= 86_400.0
        }),
        (None, Some(t)) => t,
        (None, None) => defaults::COAST_DURATION_S,
    };
    let stop_below_mps = c.num(
        "run.stop_below_kmh",
        raw.stop_below_kmh,
        if cycle_len_s.is_some() {
            defaults::STOP_BELOW_KMH_AFTER_CYCLE
        } else {
            defaults::STOP_BELOW_KMH_COASTING
        },
        "km/h",
        "between 0 and 250 km/h",
        |x| (0.0..=250.0).contains(&x),
    ) / KMH_PER_MPS;
    RunLimits {
        duration_s,
        stop_below_mps,
    }
}
