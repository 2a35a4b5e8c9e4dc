//! `sweep` and `repeat` steps, unrolled before anything is compiled: a sweep runs its steps
//! once per point (a grid's every combination, or a table's rows), each point's keys set on
//! them (a hold's speed or grade, a ramp's end speed or grade, a duration, a `set` step's
//! parameters); a repeat runs them N times. What runs is plain steps, each named with its point, so
//! the sequencer's tables stay fixed and each point's results are its own steps'.

use super::Errors;
use crate::program::{MAX_STEPS, Parameter};
use crate::raw::{RawPoints, RawStep, RawValueOrRamp};

/// A step to compile, with where it came from: its key in errors, and the point it runs at
/// (empty outside a sweep).
pub(super) struct Unrolled {
    pub(super) key: String,
    pub(super) step: RawStep,
    pub(super) point: Vec<(String, f64)>,
}

/// Keys a sweep's point may set, besides the run-time parameters (set on its `set` steps).
const POINT_KEYS: &str = "speed_kmh, grade, duration_s";

/// The plan's steps with every sweep and repeat unrolled; a problem is reported and that
/// block left out.
pub(super) fn unroll(e: &mut Errors, index: usize, raw: &RawStep) -> Vec<Unrolled> {
    let key = format!("step[{index}]");
    match raw.kind.as_str() {
        "sweep" | "repeat" => {}
        _ => {
            return vec![Unrolled {
                key,
                step: raw.clone(),
                point: Vec::new(),
            }];
        }
    }
    if raw.step.is_empty() {
        e.fail(
            &format!("{key}.step"),
            "a sweep or repeat needs its [[step.step]]s",
        );
        return Vec::new();
    }
    if let Some(inner) = raw
        .step
        .iter()
        .position(|s| matches!(s.kind.as_str(), "sweep" | "repeat"))
    {
        e.fail(
            &format!("{key}.step[{inner}].kind"),
            "a sweep or repeat inside another is not supported: give the outer one more points",
        );
        return Vec::new();
    }
    let Some(points) = points(e, &key, raw) else {
        return Vec::new();
    };
    let count = points.len() * raw.step.len();
    if count > MAX_STEPS {
        e.fail(
            &key,
            format!("{count} steps unrolled: a plan has at most {MAX_STEPS}"),
        );
        return Vec::new();
    }
    let mut out = Vec::with_capacity(count);
    for point in &points {
        for (j, inner) in raw.step.iter().enumerate() {
            let step_key = format!("{key}.step[{j}]");
            if let Some(step) = at_point(e, &step_key, inner, j, point) {
                out.push(Unrolled {
                    key: step_key,
                    step,
                    point: point.clone(),
                });
            }
        }
    }
    out
}

/// The points of a sweep (grid keys in alphabetical order, the first outermost), or of a
/// repeat (`repeat` = 1…N).
fn points(e: &mut Errors, key: &str, raw: &RawStep) -> Option<Vec<Vec<(String, f64)>>> {
    if raw.kind == "repeat" {
        return match raw.times {
            Some(n) if (1..=MAX_STEPS as u32).contains(&n) => Some(
                (1..=n)
                    .map(|k| vec![("repeat".to_string(), f64::from(k))])
                    .collect(),
            ),
            _ => {
                e.fail(
                    &format!("{key}.times"),
                    format!("a repeat needs times = 1..{MAX_STEPS}"),
                );
                None
            }
        };
    }
    let grid = match &raw.points {
        None => {
            e.fail(
                &format!("{key}.points"),
                "a sweep needs its points: points = { speed_kmh = [30.0, 60.0], grade = [0.0, \
                 0.04] } (every combination) or [{ speed_kmh = 30.0 }, …]",
            );
            return None;
        }
        Some(RawPoints::Table(rows)) => rows
            .iter()
            .map(|r| r.iter().map(|(k, v)| (k.clone(), *v)).collect())
            .collect(),
        Some(RawPoints::Grid(axes)) => axes.iter().fold(vec![Vec::new()], |acc, (k, values)| {
            acc.iter()
                .flat_map(|p| {
                    values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.push((k.clone(), *v));
                        q
                    })
                })
                .collect()
        }),
    };
    let grid: Vec<Vec<(String, f64)>> = grid;
    if grid.is_empty() || grid.iter().any(Vec::is_empty) {
        e.fail(
            &format!("{key}.points"),
            "a sweep needs at least one point with a key",
        );
        return None;
    }
    Some(grid)
}

/// Inner step `j` at `point`: each key set on it, its name with the point.
fn at_point(
    e: &mut Errors,
    key: &str,
    inner: &RawStep,
    j: usize,
    point: &[(String, f64)],
) -> Option<RawStep> {
    let mut step = inner.clone();
    for (k, v) in point {
        match k.as_str() {
            "repeat" => {}
            "speed_kmh" if matches!(step.kind.as_str(), "hold" | "ramp") => {
                step.speed_kmh = Some(to_point(step.speed_kmh.take(), *v));
            }
            "grade" if matches!(step.kind.as_str(), "hold" | "ramp") => {
                step.grade = Some(to_point(step.grade.take(), *v));
            }
            "duration_s" if step.duration_s.is_some() => step.duration_s = Some(*v),
            p if Parameter::named(p).is_some() && step.kind == "set" => {
                step.set.get_or_insert_default().insert(k.clone(), *v);
            }
            "speed_kmh" | "grade" | "duration_s" => {}
            p if Parameter::named(p).is_some() => {}
            other => {
                e.fail(
                    &format!("{key}.points"),
                    format!(
                        "'{}' is no key a point sets: {POINT_KEYS}, or a run-time parameter \
                         (on set steps)",
                        hilrig_config::quote::cut(other)
                    ),
                );
                return None;
            }
        }
    }
    let base = inner
        .name
        .clone()
        .unwrap_or_else(|| format!("step {}", j + 1));
    let label: Vec<String> = point.iter().map(|(k, v)| format!("{k}={v}")).collect();
    step.name = Some(format!("{base} [{}]", label.join(", ")));
    Some(step)
}

/// A hold's value becomes the point's; a ramp's end does (it ramps from its own start to it).
fn to_point(value: Option<RawValueOrRamp>, point: f64) -> RawValueOrRamp {
    match value {
        Some(RawValueOrRamp::Ramp([from, _])) => RawValueOrRamp::Ramp([from, point]),
        _ => RawValueOrRamp::Value(point),
    }
}
