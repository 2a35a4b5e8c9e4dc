//! A plan file, checked against the rig it runs on and turned into a [`Plan`]. Every problem
//! is reported at once, each naming the file, the step's line, the key and the reason; nothing
//! runs on a plan with a problem.

use crate::program::{
    Check, Condition, End, MAX_PER_STEP, MAX_STEPS, Measure, Plan, Profile, Severity, Stat, Step,
    StepKind, Target,
};
use crate::raw::{RawCheck, RawMeasure, RawPlan, RawStep, RawUntil, RawValueOrRamp};
use hilrig_config::{ConfigError, ConfigErrors, Rig, parse_channel};

/// The kinds of step this build runs, with what each is for (in the refusal of another kind).
const KINDS: &str = "hold (a speed or pedals, for a duration or until a condition) and ramp \
                     (a speed or grade from → to over a duration)";

/// The rig plan file `text` names (`[plan] rig`: a config path relative to the plan's folder,
/// or `builtin:NAME`), read before the rig is loaded; `None` when it names none.
pub fn rig_of(text: &str, file: &str) -> Result<Option<String>, ConfigErrors> {
    let raw: RawPlan = toml::from_str(text).map_err(|e| ConfigError::from_toml(file, text, &e))?;
    Ok(raw.plan.rig)
}

/// Checks plan file `text` (labelled `file` in errors) against `rig` (its channels name the
/// rig's axles and units).
pub fn compile(text: &str, file: &str, rig: &Rig) -> Result<Plan, ConfigErrors> {
    let raw: RawPlan = toml::from_str(text).map_err(|e| ConfigError::from_toml(file, text, &e))?;
    let mut errors = Errors {
        file,
        line: None,
        found: Vec::new(),
    };
    let axles: Vec<&str> = rig.axles.iter().map(|a| a.id.as_str()).collect();
    let units: Vec<&str> = rig.units.iter().map(|u| u.id.as_str()).collect();
    let ids = Ids {
        axles: &axles,
        units: &units,
    };
    if raw.step.is_empty() {
        errors.fail("step", "a plan needs at least one [[step]]");
    }
    if raw.step.len() > MAX_STEPS {
        errors.fail(
            "step",
            format!("{} steps: a plan has at most {MAX_STEPS}", raw.step.len()),
        );
    }
    let mut steps = Vec::with_capacity(raw.step.len());
    for (i, spanned) in raw.step.iter().enumerate() {
        errors.line = Some(hilrig_config::line_col(text, spanned.span().start).0);
        if let Some(step) = step(
            &mut errors,
            &format!("step[{i}]"),
            i,
            spanned.get_ref(),
            &ids,
        ) {
            steps.push(step);
        }
    }
    if errors.found.is_empty() {
        Ok(Plan {
            name: raw.plan.name,
            rig: raw.plan.rig,
            description: raw.plan.description,
            steps,
        })
    } else {
        Err(ConfigErrors(errors.found))
    }
}

/// The rig's axle and unit ids, for channel names.
struct Ids<'a> {
    axles: &'a [&'a str],
    units: &'a [&'a str],
}

/// The problems found so far; `line` is the current step's.
struct Errors<'a> {
    file: &'a str,
    line: Option<usize>,
    found: Vec<ConfigError>,
}

impl Errors<'_> {
    fn fail(&mut self, key: &str, reason: impl Into<String>) {
        let mut e = ConfigError::new(self.file, key, reason);
        e.position = self.line.map(|l| (l, 1));
        self.found.push(e);
    }

    /// A problem with `key` when a step has more than [`MAX_PER_STEP`] `what`.
    fn at_most(&mut self, key: &str, count: usize, what: &str) {
        if count > MAX_PER_STEP {
            self.fail(
                key,
                format!("{count} {what}: a step has at most {MAX_PER_STEP}"),
            );
        }
    }

    /// `value` if it is finite and within `low..=high`, else a problem with `key`.
    fn number(&mut self, key: &str, value: f64, low: f64, high: f64, unit: &str) -> Option<f64> {
        if value.is_finite() && (low..=high).contains(&value) {
            Some(value)
        } else {
            self.fail(key, format!("{value} is outside {low}..{high} {unit}"));
            None
        }
    }
}

/// Step `i` (`key` = `step[i]`).
fn step(e: &mut Errors, key: &str, i: usize, raw: &RawStep, ids: &Ids) -> Option<Step> {
    let name = raw
        .name
        .clone()
        .unwrap_or_else(|| format!("step {}", i + 1));
    let duration_s = raw
        .duration_s
        .and_then(|d| e.number(&format!("{key}.duration_s"), d, 1e-3, 1e6, "s"));
    let (kind, (target, grade)) = match raw.kind.as_str() {
        "hold" => (StepKind::Hold, hold(e, key, raw)?),
        "ramp" => (StepKind::Ramp, ramp(e, key, raw, duration_s)?),
        other => {
            e.fail(
                &format!("{key}.kind"),
                format!("'{other}' is not a kind of step; this build runs {KINDS}"),
            );
            return None;
        }
    };
    let end = end(e, key, raw, duration_s, ids)?;
    let measures = measures(e, key, &raw.measure, ids);
    let declared: Vec<&str> = raw.measure.iter().map(|m| m.name.as_str()).collect();
    let checks = checks(e, key, &raw.check, &measures, &declared);
    Some(Step {
        name,
        kind,
        target,
        grade,
        end,
        measures,
        checks,
    })
}

/// A `hold`: a speed or pedals, a constant grade.
fn hold(e: &mut Errors, key: &str, raw: &RawStep) -> Option<(Target, Profile)> {
    let grade = match &raw.grade {
        None => 0.0,
        Some(RawValueOrRamp::Value(g)) => e.number(&format!("{key}.grade"), *g, -0.5, 0.5, "")?,
        Some(RawValueOrRamp::Ramp(_)) => {
            e.fail(
                &format!("{key}.grade"),
                "a hold holds one grade: write a number, or use kind = \"ramp\"",
            );
            return None;
        }
    };
    let target = match (&raw.speed_kmh, &raw.pedal) {
        (Some(RawValueOrRamp::Value(v)), None) => {
            let v = e.number(&format!("{key}.speed_kmh"), *v, 0.0, 400.0, "km/h")?;
            Target::Speed(Profile::Hold(v / 3.6))
        }
        (Some(RawValueOrRamp::Ramp(_)), None) => {
            e.fail(
                &format!("{key}.speed_kmh"),
                "a hold holds one speed: write a number, or use kind = \"ramp\"",
            );
            return None;
        }
        (None, Some(p)) => {
            let accel = e.number(
                &format!("{key}.pedal.accel"),
                p.accel.unwrap_or(0.0),
                0.0,
                1.0,
                "",
            )?;
            let brake = e.number(
                &format!("{key}.pedal.brake"),
                p.brake.unwrap_or(0.0),
                0.0,
                1.0,
                "",
            )?;
            if accel > 0.0 && brake > 0.0 {
                e.fail(
                    &format!("{key}.pedal"),
                    "accel and brake both pressed: a driver presses one pedal at a time",
                );
                return None;
            }
            Target::Pedals { accel, brake }
        }
        (Some(_), Some(_)) => {
            e.fail(
                &format!("{key}.pedal"),
                "a hold holds either a speed (speed_kmh) or pedals, not both",
            );
            return None;
        }
        (None, None) => {
            e.fail(
                &format!("{key}.speed_kmh"),
                "a hold needs what to hold: speed_kmh = KM/H, or pedal = { accel = 0..1 }",
            );
            return None;
        }
    };
    Some((target, Profile::Hold(grade)))
}

/// A `ramp`: a speed and/or a grade from → to over the step's duration.
fn ramp(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    duration_s: Option<f64>,
) -> Option<(Target, Profile)> {
    let Some(over_s) = duration_s else {
        e.fail(
            &format!("{key}.duration_s"),
            "a ramp needs its duration: duration_s = S",
        );
        return None;
    };
    if raw.pedal.is_some() {
        e.fail(
            &format!("{key}.pedal"),
            "a ramp changes a speed or a grade; pedals are held (kind = \"hold\")",
        );
    }
    let mut profile = |name: &str, v: &Option<RawValueOrRamp>, range: (f64, f64), scale: f64| {
        let k = format!("{key}.{name}");
        match v {
            None => None,
            Some(RawValueOrRamp::Value(x)) => Some(
                e.number(&k, *x, range.0, range.1, "")
                    .map(|x| Profile::Hold(x * scale)),
            ),
            Some(RawValueOrRamp::Ramp([from, to])) => {
                let from = e.number(&k, *from, range.0, range.1, "");
                let to = e.number(&k, *to, range.0, range.1, "");
                Some(from.zip(to).map(|(from, to)| Profile::Ramp {
                    from: from * scale,
                    to: to * scale,
                    over_s,
                }))
            }
        }
    };
    let speed = profile("speed_kmh", &raw.speed_kmh, (0.0, 400.0), 1.0 / 3.6);
    let grade = profile("grade", &raw.grade, (-0.5, 0.5), 1.0);
    let is_ramp = |p: &Option<Option<Profile>>| matches!(p, Some(Some(Profile::Ramp { .. })));
    if !is_ramp(&speed) && !is_ramp(&grade) {
        e.fail(
            &format!("{key}.speed_kmh"),
            "a ramp needs something to ramp: speed_kmh = [FROM, TO] or grade = [FROM, TO]",
        );
        return None;
    }
    let speed = match speed {
        Some(p) => p?,
        None => {
            e.fail(
                &format!("{key}.speed_kmh"),
                "a ramp of the grade needs the speed to drive at: speed_kmh = KM/H (or \
                 [FROM, TO])",
            );
            return None;
        }
    };
    let grade = grade.unwrap_or(Some(Profile::Hold(0.0)))?;
    Some((Target::Speed(speed), grade))
}

/// When the step ends: `duration_s`, or `until` with `timeout_s`.
fn end(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    duration_s: Option<f64>,
    ids: &Ids,
) -> Option<End> {
    match (&raw.until, duration_s, raw.duration_s) {
        (None, Some(d), _) => {
            if raw.timeout_s.is_some() {
                e.fail(
                    &format!("{key}.timeout_s"),
                    "a step with a duration ends by it: timeout_s goes with until",
                );
            }
            Some(End::After(d))
        }
        (None, None, None) => {
            e.fail(
                &format!("{key}.duration_s"),
                "this step could never end: give duration_s = S, or until = { channel = …, \
                 above = … } with timeout_s = S",
            );
            None
        }
        (None, None, Some(_)) => None,
        (Some(_), _, _) if raw.kind == "ramp" => {
            e.fail(
                &format!("{key}.until"),
                "a ramp ends with its duration; a hold ends on a condition",
            );
            None
        }
        (Some(u), _, raw_duration) => {
            if raw_duration.is_some() {
                e.fail(
                    &format!("{key}.duration_s"),
                    "a step ends by its duration or by until, not both (until takes timeout_s)",
                );
            }
            let condition = until(e, &format!("{key}.until"), u, ids);
            let timeout_s = match raw.timeout_s {
                Some(t) => e.number(&format!("{key}.timeout_s"), t, 1e-3, 1e6, "s"),
                None => {
                    e.fail(
                        &format!("{key}.timeout_s"),
                        "until needs timeout_s = S: a condition that is never met must not hold \
                         the rig forever",
                    );
                    None
                }
            };
            Some(End::Until {
                condition: condition?,
                timeout_s: timeout_s?,
            })
        }
    }
}

/// `until = { channel, above | below }`.
fn until(e: &mut Errors, key: &str, u: &RawUntil, ids: &Ids) -> Option<Condition> {
    let channel = match parse_channel(&u.channel, ids.axles, ids.units) {
        Ok(c) => Some(c),
        Err(reason) => {
            e.fail(&format!("{key}.channel"), reason);
            None
        }
    };
    let (level, above) = match (u.above, u.below) {
        (Some(l), None) => (l, true),
        (None, Some(l)) => (l, false),
        _ => {
            e.fail(key, "give one level: above = X or below = X");
            return None;
        }
    };
    if !level.is_finite() {
        e.fail(key, format!("{level} is not a level"));
        return None;
    }
    Some(Condition {
        channel: channel?,
        level,
        above,
    })
}

/// `[[step.measure]]`: unique names, known channels and statistics.
fn measures(e: &mut Errors, key: &str, raw: &[RawMeasure], ids: &Ids) -> Vec<Measure> {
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
        let stat = Stat::ALL
            .iter()
            .find(|(_, n)| *n == m.stat)
            .map(|(s, _)| *s);
        if stat.is_none() {
            let names: Vec<&str> = Stat::ALL.iter().map(|(_, n)| *n).collect();
            e.fail(
                &format!("{k}.stat"),
                format!("'{}' is not a statistic: {}", m.stat, names.join(", ")),
            );
        }
        let from_s = e.number(
            &format!("{k}.from_s"),
            m.from_s.unwrap_or(0.0),
            0.0,
            1e6,
            "s",
        );
        if let (Some(channel), Some(stat), Some(from_s)) = (channel, stat, from_s) {
            out.push(Measure {
                name: m.name.clone(),
                channel,
                channel_name: m.channel.clone(),
                stat,
                from_s,
            });
        }
    }
    out
}

/// `[[step.check]]`: a measure of the step against bounds (low/high, or target ± tolerance).
/// A check of a measure that was `declared` but refused is skipped: its problem is reported.
fn checks(
    e: &mut Errors,
    key: &str,
    raw: &[RawCheck],
    measures: &[Measure],
    declared: &[&str],
) -> Vec<Check> {
    e.at_most(&format!("{key}.check"), raw.len(), "checks");
    let mut out = Vec::with_capacity(raw.len());
    for (j, c) in raw.iter().enumerate() {
        let k = format!("{key}.check[{j}]");
        let measure = measures.iter().position(|m| m.name == c.result);
        if measure.is_none() && declared.contains(&c.result.as_str()) {
            continue;
        }
        if measure.is_none() {
            let names: Vec<&str> = measures.iter().map(|m| m.name.as_str()).collect();
            e.fail(
                &format!("{k}.result"),
                format!(
                    "'{}' is no measure of this step (its measures: {})",
                    c.result,
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                ),
            );
        }
        let bounds = bounds(e, &k, c);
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
        if let (Some(measure), Some((low, high)), Some(severity)) = (measure, bounds, severity) {
            out.push(Check {
                name: c.name.clone().unwrap_or_else(|| c.result.clone()),
                measure,
                low,
                high,
                severity,
            });
        }
    }
    out
}

/// A check's bounds: `low` and/or `high`, or `target` with `tolerance` (absolute) or
/// `tolerance_pct` (of the target's magnitude).
fn bounds(e: &mut Errors, k: &str, c: &RawCheck) -> Option<(f64, f64)> {
    let finite = |e: &mut Errors, name: &str, v: f64| {
        if v.is_finite() {
            Some(v)
        } else {
            e.fail(&format!("{k}.{name}"), format!("{v} is not a bound"));
            None
        }
    };
    match (c.low, c.high, c.target, c.tolerance, c.tolerance_pct) {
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
            Some((low, high))
        }
        (None, None, Some(t), tol, pct) if tol.is_some() != pct.is_some() => {
            let t = finite(e, "target", t)?;
            let half = match (tol, pct) {
                (Some(a), None) => finite(e, "tolerance", a)?,
                (None, Some(p)) => finite(e, "tolerance_pct", p)? / 100.0 * t.abs(),
                _ => return None,
            };
            if half < 0.0 {
                e.fail(k, "a tolerance is not negative");
                return None;
            }
            Some((t - half, t + half))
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
