//! `[road]`: the grade profile along the route (inline or a CSV file) and the friction zones,
//! checked by the model's own rules.

use crate::raw::{RawFrictionZone, RawRoad};
use crate::resolve::check::Check;
use crate::resolve::files::{inline_rows, read_config_file};
use crate::rig::CycleSpec;
use hilrig_model::{FrictionZone, ModelError, ParameterItem, Route, TyreCurve, ZoneFriction};
use std::path::Path;

const GRADE_KEY: &str = "road.grade_profile";

/// `[road]` as a [`Route`] (flat when it has problems). `cycle` is the driver's: a grade
/// profile refuses a cycle with its own grade, two grade sources would be a silent choice.
pub(crate) fn resolve_route(
    c: &mut Check,
    road: &RawRoad,
    cycle: &CycleSpec,
    dir: Option<&Path>,
) -> Route {
    let errors_before = c.errors.len();
    let grade_points = road
        .grade_profile
        .as_ref()
        .map_or_else(Vec::new, |value| grade_profile(c, value, dir));
    if road.grade_profile.is_some()
        && let CycleSpec::Table { label, cycle } = cycle
        && cycle.points().any(|(_, _, g)| g != 0.0)
    {
        c.fail(
            GRADE_KEY,
            format!(
                "the cycle '{label}' has its own (non-zero) grade; a grade profile replaces it: \
                 use a cycle without a grade column, or remove road.grade_profile"
            ),
        );
    }
    let mut zones = Vec::with_capacity(road.friction.len());
    for (i, z) in road.friction.iter().enumerate() {
        if let Some(zone) = resolve_zone(c, i, z) {
            zones.push(zone);
        }
    }
    if c.errors.len() > errors_before {
        return Route::flat();
    }
    Route::new(grade_points, zones).unwrap_or_else(|e| {
        c.fail(&model_key(&e), e.to_string());
        Route::flat()
    })
}

/// `[road] grade_profile`: a CSV path or `[[distance_m, grade], ...]`, as `(distance_m,
/// grade)` points (empty when it has problems).
fn grade_profile(c: &mut Check, value: &toml::Value, dir: Option<&Path>) -> Vec<(f64, f64)> {
    match value {
        toml::Value::String(word) => match read_config_file(c, GRADE_KEY, word, dir) {
            Some((label, text)) => match hilrig_model::grade_profile_from_csv_str(&text) {
                Ok(points) => points,
                Err(e) => {
                    c.fail(GRADE_KEY, format!("{label}: {e}"));
                    Vec::new()
                }
            },
            None => Vec::new(),
        },
        toml::Value::Array(rows) => {
            if rows.is_empty() {
                c.fail(GRADE_KEY, "needs at least one [distance_m, grade] row");
            }
            inline_rows(
                c,
                GRADE_KEY,
                rows,
                2,
                "[distance_m, grade] (grade as rise/run)",
            )
            .map(|rows| rows.iter().map(|r| (r[0], r[1])).collect())
            .unwrap_or_default()
        }
        other => {
            c.fail(
                GRADE_KEY,
                format!("must be a CSV path or a table [[distance_m, grade], ...], got {other}"),
            );
            Vec::new()
        }
    }
}

/// The key a model error about the route is reported at: a grade-profile row at its row
/// (`road.grade_profile[3]`: a row is one value in TOML), a friction zone's field at its key
/// (`road.friction[1].to_m`).
fn model_key(e: &ModelError) -> String {
    match e {
        ModelError::InvalidParameter { parameter, .. } => match parameter.item {
            Some(("grade_profile", ParameterItem::At(i))) => format!("{GRADE_KEY}[{i}]"),
            _ => format!("road.{parameter}"),
        },
        ModelError::AxleCount { .. } => "road".to_string(),
    }
}

/// `[[road.friction]]` `i`: a μ scale or a surface, over a stretch of the route.
fn resolve_zone(c: &mut Check, i: usize, z: &RawFrictionZone) -> Option<FrictionZone> {
    let key = format!("road.friction[{i}]");
    let friction = match (z.scale, &z.surface) {
        (Some(scale), None) => ZoneFriction::Scale(scale),
        (None, Some(name)) => match ZoneFriction::surface(name) {
            Some(f) => f,
            None => {
                c.fail(
                    &format!("{key}.surface"),
                    format!(
                        "no surface '{name}': use a tyre preset name ({})",
                        TyreCurve::PRESET_NAMES.join(", ")
                    ),
                );
                return None;
            }
        },
        _ => {
            c.fail(
                &key,
                "give exactly one of scale (a μ multiplier, e.g. 0.3) or surface (a tyre preset \
                 name, e.g. \"ice\")",
            );
            return None;
        }
    };
    Some(FrictionZone {
        from_m: z.from_m,
        to_m: z.to_m,
        friction,
    })
}
