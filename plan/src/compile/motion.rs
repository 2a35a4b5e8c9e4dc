//! The steps that move the vehicle by a speed or pedals: `hold` and `ramp`, and when a step
//! ends (`duration_s`, or `until` with `timeout_s`).

use super::{Errors, Ids};
use crate::program::{Condition, End, Profile, Target};
use crate::raw::{RawStep, RawUntil, RawValueOrRamp};
use hilrig_config::parse_channel;

/// A hold's grade: one number (default 0, level).
pub(super) fn held_grade(e: &mut Errors, key: &str, raw: &RawStep) -> Option<f64> {
    match &raw.grade {
        None => Some(0.0),
        Some(RawValueOrRamp::Value(g)) => e.number(&format!("{key}.grade"), *g, -0.5, 0.5, ""),
        Some(RawValueOrRamp::Ramp(_)) => {
            e.fail(
                &format!("{key}.grade"),
                "a hold holds one grade: write a number, or use kind = \"ramp\"",
            );
            None
        }
    }
}

/// A `hold`: a speed or pedals, a constant grade.
pub(super) fn hold(e: &mut Errors, key: &str, raw: &RawStep) -> Option<(Target, Profile)> {
    let grade = held_grade(e, key, raw)?;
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
                "a hold needs what to hold: speed_kmh = KM/H, pedal = { accel = 0..1 }, or \
                 unit_torque = { unit = ID, torque_nm = N·M }",
            );
            return None;
        }
    };
    Some((target, Profile::Hold(grade)))
}

/// A `ramp`: a speed and/or a grade from → to over the step's duration.
pub(super) fn ramp(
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
pub(super) fn end(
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
