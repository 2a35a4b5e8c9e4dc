//! What a step measures and checks: `[[step.measure]]` with known channels and statistics,
//! `[[step.check]]` against bounds, a tolerance, or another result of the step.

use super::{Errors, Ids};
use crate::program::{Bounds, Check, Measure, Severity, Stat};
use crate::raw::{RawCheck, RawMeasure, RawTarget};
use hilrig_config::parse_channel;

/// Most ticks a percentile may keep (a window of 4000 s at 1 kHz, 32 MB).
pub(super) const MAX_PERCENTILE_SAMPLES: usize = 4_000_000;

/// `[[step.measure]]`: unique names, known channels and statistics; a percentile's store sized
/// for the step's longest run `longest_s` at `period_s`.
pub(super) fn measures(
    e: &mut Errors,
    key: &str,
    raw: &[RawMeasure],
    ids: &Ids,
    (longest_s, period_s): (f64, f64),
) -> Vec<Measure> {
    e.at_most(&format!("{key}.measure"), raw.len(), "measures");
    let mut out = Vec::with_capacity(raw.len());
    for (j, m) in raw.iter().enumerate() {
        let k = format!("{key}.measure[{j}]");
        if raw[..j].iter().any(|o| o.name == m.name) {
            e.fail(
                &format!("{k}.name"),
                format!("'{}' is measured twice in this step", m.name),
            );
        }
        let channel = parse_channel(&m.channel, ids.axles, ids.units)
            .map_err(|reason| e.fail(&format!("{k}.channel"), reason))
            .ok();
        let stat = Stat::parse(&m.stat);
        if stat.is_none() {
            let names: Vec<&str> = Stat::ALL.iter().map(|(_, n)| *n).collect();
            e.fail(
                &format!("{k}.stat"),
                format!(
                    "'{}' is not a statistic: {}, median, or pNN (a percentile, 0..100)",
                    hilrig_config::quote::cut(&m.stat),
                    names.join(", ")
                ),
            );
        }
        let from_s = e.number(
            &format!("{k}.from_s"),
            m.from_s.unwrap_or(0.0),
            0.0,
            1e6,
            "s",
        );
        let capacity = match stat {
            Some(Stat::Percentile(_)) => {
                let ticks = ((longest_s - from_s.unwrap_or(0.0)).max(0.0) / period_s).ceil();
                if ticks > MAX_PERCENTILE_SAMPLES as f64 {
                    e.fail(
                        &format!("{k}.stat"),
                        format!(
                            "a percentile keeps every tick of its window: this one's {ticks} \
                             ticks exceed {MAX_PERCENTILE_SAMPLES}; shorten the step or open the \
                             window later (from_s)"
                        ),
                    );
                }
                ticks as usize + 2
            }
            _ => 0,
        };
        if let (Some(channel), Some(stat), Some(from_s)) = (channel, stat, from_s) {
            out.push(Measure {
                name: m.name.clone(),
                channel,
                channel_name: m.channel.clone(),
                stat,
                from_s,
                capacity,
            });
        }
    }
    out
}

/// `[[step.check]]`: a result of the step (`names`: its measures, then its kind's derived
/// results) against bounds (low/high, or target ± tolerance, the target a number or another
/// result). A check of a measure that was `declared` but refused is skipped: its problem is
/// reported.
pub(super) fn checks(
    e: &mut Errors,
    key: &str,
    raw: &[RawCheck],
    names: &[&str],
    declared: &[&str],
) -> Vec<Check> {
    e.at_most(&format!("{key}.check"), raw.len(), "checks");
    let mut out = Vec::with_capacity(raw.len());
    for (j, c) in raw.iter().enumerate() {
        let k = format!("{key}.check[{j}]");
        let result = names.iter().position(|n| *n == c.result);
        if result.is_none() && declared.contains(&c.result.as_str()) {
            continue;
        }
        if result.is_none() {
            e.fail(&format!("{k}.result"), unknown_result(&c.result, names));
        }
        let bounds = bounds(e, &k, c, names);
        let severity = match c.severity.as_deref() {
            None | Some("fail") => Some(Severity::Fail),
            Some("warn") => Some(Severity::Warn),
            Some(other) => {
                e.fail(
                    &format!("{k}.severity"),
                    format!("'{other}' is not a severity: fail or warn"),
                );
                None
            }
        };
        if let (Some(result), Some(bounds), Some(severity)) = (result, bounds, severity) {
            out.push(Check {
                name: c.name.clone().unwrap_or_else(|| c.result.clone()),
                result,
                bounds,
                severity,
            });
        }
    }
    out
}

/// Why `name` is no result of the step.
fn unknown_result(name: &str, names: &[&str]) -> String {
    let list = if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    };
    format!("'{name}' is no result of this step (its results: {list})")
}

/// A check's bounds: `low` and/or `high`, or `target` (a number, or the name of another
/// result of the step) with `tolerance` (absolute) or `tolerance_pct` (of the target's
/// magnitude).
fn bounds(e: &mut Errors, k: &str, c: &RawCheck, names: &[&str]) -> Option<Bounds> {
    let finite = |e: &mut Errors, name: &str, v: f64| {
        if v.is_finite() {
            Some(v)
        } else {
            e.fail(&format!("{k}.{name}"), format!("{v} is not a bound"));
            None
        }
    };
    match (c.low, c.high, &c.target, c.tolerance, c.tolerance_pct) {
        (low, high, None, None, None) if low.is_some() || high.is_some() => {
            let low = match low {
                Some(v) => finite(e, "low", v)?,
                None => f64::NEG_INFINITY,
            };
            let high = match high {
                Some(v) => finite(e, "high", v)?,
                None => f64::INFINITY,
            };
            if low > high {
                e.fail(k, format!("low {low} is above high {high}"));
                return None;
            }
            Some(Bounds::Fixed { low, high })
        }
        (None, None, Some(t), tol, pct) if tol.is_some() != pct.is_some() => {
            let (tolerance, percent) = match (tol, pct) {
                (Some(a), None) => (finite(e, "tolerance", a)?, false),
                (None, Some(p)) => (finite(e, "tolerance_pct", p)?, true),
                _ => return None,
            };
            if tolerance < 0.0 {
                e.fail(k, "a tolerance is not negative");
                return None;
            }
            match t {
                RawTarget::Value(t) => {
                    let t = finite(e, "target", *t)?;
                    let half = if percent {
                        tolerance / 100.0 * t.abs()
                    } else {
                        tolerance
                    };
                    Some(Bounds::Fixed {
                        low: t - half,
                        high: t + half,
                    })
                }
                RawTarget::Result(name) => match names.iter().position(|n| n == name) {
                    Some(target) => Some(Bounds::Around {
                        target,
                        tolerance,
                        percent,
                    }),
                    None => {
                        e.fail(&format!("{k}.target"), unknown_result(name, names));
                        None
                    }
                },
            }
        }
        _ => {
            e.fail(
                k,
                "give bounds: low and/or high, or target with tolerance (or tolerance_pct)",
            );
            None
        }
    }
}
