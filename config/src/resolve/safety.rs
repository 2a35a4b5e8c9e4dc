//! `[safety]` and `[[limit]]`: how the plant reacts to faults, and the warn and shutdown
//! levels on recorded channels.

use crate::defaults;
use crate::raw::{RawLimit, RawSafety};
use crate::resolve::check::Check;
use crate::rig::{InvalidFeedback, Limit, Reaction, Safety, parse_channel};

/// `[safety]`, validated.
pub(crate) fn resolve_safety(c: &mut Check, raw: &RawSafety) -> Safety {
    let d = Safety::default();
    let stop_decel_mps2 = c.num(
        "safety.stop_decel_mps2",
        raw.stop_decel_mps2,
        d.stop_decel_mps2,
        "m/s²",
        "> 0 and at most 15 m/s²",
        |x| x > 0.0 && x <= 15.0,
    );
    let stop_timeout_s = c.num(
        "safety.stop_timeout_s",
        raw.stop_timeout_s,
        d.stop_timeout_s,
        "s",
        "between 0.1 and 600 s",
        |x| (0.1..=600.0).contains(&x),
    );
    let invalid_feedback = match raw.invalid_feedback.as_deref() {
        None => d.invalid_feedback,
        Some(word) => InvalidFeedback::parse(word).unwrap_or_else(|| {
            c.fail(
                "safety.invalid_feedback",
                format!(
                    "'{word}' is not a choice: use \"fault\" (an implausible unit answer stops \
                     the rig) or \"reject\" (it is dropped and counted; the run goes on)"
                ),
            );
            d.invalid_feedback
        }),
    };
    let on_unit_lost = match raw.on_unit_lost.as_deref() {
        None => d.on_unit_lost,
        Some("warn") => {
            c.fail(
                "safety.on_unit_lost",
                "\"warn\" is refused: a lost unit cannot be ignored (its stand no longer follows \
                 the virtual vehicle and nothing commands it); use \"controlled_stop\" or \
                 \"torque_off\"",
            );
            d.on_unit_lost
        }
        Some(word) => match Reaction::parse(word) {
            Some(reaction) => reaction,
            None => {
                c.fail(
                    "safety.on_unit_lost",
                    format!(
                        "'{word}' is not a reaction to a lost unit: use \"controlled_stop\" or \
                         \"torque_off\""
                    ),
                );
                d.on_unit_lost
            }
        },
    };
    Safety {
        stop_decel_mps2,
        stop_timeout_s,
        invalid_feedback,
        on_unit_lost,
    }
}

/// `[[limit]]` tables, validated, their channels resolved against the axle and unit ids (in
/// config order). A limit with problems is reported and left out.
pub(crate) fn resolve_limits(
    c: &mut Check,
    raw: &[RawLimit],
    axle_ids: &[&str],
    unit_ids: &[&str],
) -> Vec<Limit> {
    let mut limits = Vec::with_capacity(raw.len());
    for (i, l) in raw.iter().enumerate() {
        let errors_before = c.errors.len();
        let limit = resolve_limit(c, &format!("limit[{i}]"), l, axle_ids, unit_ids);
        if let Some(limit) = limit
            && c.errors.len() == errors_before
        {
            limits.push(limit);
        }
    }
    limits
}

/// The four levels of a limit, in the channel's unit.
struct Levels {
    warn_low: Option<f64>,
    warn_high: Option<f64>,
    shutdown_low: Option<f64>,
    shutdown_high: Option<f64>,
}

/// One `[[limit]]` at `key`; `None` when its channel is unknown (other problems are reported
/// and the limit still built).
fn resolve_limit(
    c: &mut Check,
    key: &str,
    l: &RawLimit,
    axle_ids: &[&str],
    unit_ids: &[&str],
) -> Option<Limit> {
    let k = |f: &str| format!("{key}.{f}");
    let channel = parse_channel(&l.channel, axle_ids, unit_ids)
        .map_err(|reason| c.fail(&k("channel"), reason))
        .ok();
    let levels = resolve_levels(c, key, l);
    let delay_s = c.num(
        &k("delay_s"),
        l.delay_s,
        defaults::LIMIT_DELAY_S,
        "s",
        "between 0 and 60 s",
        |x| (0.0..=60.0).contains(&x),
    );
    let reaction = match l.reaction.as_deref() {
        None => Reaction::ControlledStop,
        Some(word) => Reaction::parse(word).unwrap_or_else(|| {
            c.fail(
                &k("reaction"),
                format!(
                    "'{word}' is not a reaction: use \"warn\", \"controlled_stop\" or \
                     \"torque_off\""
                ),
            );
            Reaction::ControlledStop
        }),
    };
    Some(Limit {
        name: l.channel.clone(),
        channel: channel?,
        warn_low: levels.warn_low,
        warn_high: levels.warn_high,
        shutdown_low: levels.shutdown_low,
        shutdown_high: levels.shutdown_high,
        delay_s,
        reaction,
    })
}

/// A limit's levels: finite, at least one, every low below every high, and the warnings
/// inside the shutdown band (a warning comes before the shutdown).
fn resolve_levels(c: &mut Check, key: &str, l: &RawLimit) -> Levels {
    let k = |f: &str| format!("{key}.{f}");
    let mut level = |field: &str, value: Option<f64>| match value {
        Some(v) if !v.is_finite() => {
            c.fail(
                &k(field),
                format!("must be a finite number in the channel's unit, got {v}"),
            );
            None
        }
        other => other,
    };
    let levels = Levels {
        warn_low: level("warn_low", l.warn_low),
        warn_high: level("warn_high", l.warn_high),
        shutdown_low: level("shutdown_low", l.shutdown_low),
        shutdown_high: level("shutdown_high", l.shutdown_high),
    };
    if [l.warn_low, l.warn_high, l.shutdown_low, l.shutdown_high]
        .iter()
        .all(Option::is_none)
    {
        c.fail(
            key,
            format!(
                "the limit on '{}' has no level: give at least one of warn_low, warn_high, \
                 shutdown_low, shutdown_high (in the channel's unit)",
                l.channel
            ),
        );
    }
    check_order(c, key, &levels);
    levels
}

/// Every low level below every high level (else no value is free of warnings and shutdowns),
/// and the warn levels inside the shutdown band.
fn check_order(c: &mut Check, key: &str, levels: &Levels) {
    let k = |f: &str| format!("{key}.{f}");
    let highs = [
        ("warn_high", levels.warn_high),
        ("shutdown_high", levels.shutdown_high),
    ];
    let lows = [
        ("warn_low", levels.warn_low),
        ("shutdown_low", levels.shutdown_low),
    ];
    for (high_name, high) in highs {
        for (low_name, low) in lows {
            if let (Some(high), Some(low)) = (high, low)
                && low >= high
            {
                c.fail(
                    &k(high_name),
                    format!(
                        "must be above {low_name} ({low}), got {high}: low levels trip \
                         below, high levels above, so a low level must be the smaller"
                    ),
                );
            }
        }
    }
    if let (Some(warn), Some(shutdown)) = (levels.warn_high, levels.shutdown_high)
        && warn > shutdown
    {
        c.fail(
            &k("warn_high"),
            format!(
                "must not be above shutdown_high ({shutdown}), got {warn}: the warning must \
                 come before the shutdown"
            ),
        );
    }
    if let (Some(warn), Some(shutdown)) = (levels.warn_low, levels.shutdown_low)
        && warn < shutdown
    {
        c.fail(
            &k("warn_low"),
            format!(
                "must not be below shutdown_low ({shutdown}), got {warn}: the warning must \
                 come before the shutdown"
            ),
        );
    }
}
