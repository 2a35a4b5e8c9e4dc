//! `[[axle]]` and `[[bogie]]`: each axle's geometry, gear, brake and tyre, the unit that drives
//! it, and the tandem bogies that join two of them.

use crate::defaults;
use crate::raw::{RawAxle, RawBogie, RawTyre, RawUnit};
use crate::resolve::check::Check;
use crate::resolve::plausible;
use crate::rig::{Axle, Unit};
use hilrig_model::{AxleParams, MAX_AXLES, TandemBogie, TyreCurve, TyreParams};

/// Index of the unit axle `a` names (the first with that id), if it names one that exists.
pub(crate) fn named_unit(units: &[RawUnit], a: &RawAxle) -> Option<usize> {
    let uid = a.unit.as_deref()?;
    units.iter().position(|u| u.id == uid)
}

/// For each unit, the first axle that names it (`None`: it drives none, which is reported).
pub(crate) fn axle_of_each_unit(axles: &[RawAxle], units: &[RawUnit]) -> Vec<Option<usize>> {
    let named: Vec<Option<usize>> = axles.iter().map(|a| named_unit(units, a)).collect();
    (0..units.len())
        .map(|ui| named.iter().position(|n| *n == Some(ui)))
        .collect()
}

/// `[[axle]]`: the axles' ids and units, and their parameters. `units[i]` is `[[unit]]` i as
/// resolved (`None` when it has errors), for the rotor inertia each axle carries.
pub(crate) fn resolve_axles(
    c: &mut Check,
    raw: &[RawAxle],
    raw_units: &[RawUnit],
    units: &[Option<Unit>],
) -> (Vec<Axle>, Vec<AxleParams>) {
    if raw.is_empty() || raw.len() > MAX_AXLES {
        c.fail(
            "axle",
            format!(
                "a rig needs 1 to {MAX_AXLES} [[axle]] tables, got {}",
                raw.len()
            ),
        );
    }
    let default_x = default_axle_positions(raw.len());
    let mut axles = Vec::new();
    let mut params = Vec::new();
    for (i, a) in raw.iter().enumerate() {
        let key = format!("axle[{i}]");
        c.id(&format!("{key}.id"), &a.id);
        if raw[..i].iter().any(|o| o.id == a.id) {
            c.fail(
                &format!("{key}.id"),
                format!("axle id '{}' is used twice", a.id),
            );
        }
        let unit = check_unit(c, &key, raw, i, raw_units);
        let rotor_inertia = unit
            .and_then(|ui| units.get(ui))
            .and_then(Option::as_ref)
            .map_or(0.0, Unit::rotor_inertia_kgm2);
        params.push(resolve_axle(
            c,
            &key,
            a,
            default_x.get(i).copied().unwrap_or(0.0),
            rotor_inertia,
        ));
        axles.push(Axle {
            id: a.id.clone(),
            unit,
        });
    }
    (axles, params)
}

/// Axle `i`'s `unit`: it must name a unit, and one no earlier axle names.
fn check_unit(
    c: &mut Check,
    key: &str,
    axles: &[RawAxle],
    i: usize,
    units: &[RawUnit],
) -> Option<usize> {
    let uid = axles[i].unit.as_deref()?;
    let Some(ui) = named_unit(units, &axles[i]) else {
        let known: Vec<&str> = units.iter().map(|u| u.id.as_str()).collect();
        c.fail(
            &format!("{key}.unit"),
            format!(
                "names unit '{uid}', but no [[unit]] has that id (units: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ),
        );
        return None;
    };
    if axles[..i].iter().any(|o| o.unit.as_deref() == Some(uid)) {
        c.fail(
            &format!("{key}.unit"),
            format!("unit '{uid}' already drives another axle: one unit per axle"),
        );
    }
    Some(ui)
}

/// Default `x_m` of `n` axles: spread evenly over [`defaults::WHEELBASE_M`] around the centre
/// of gravity, the first foremost; one axle sits at the centre of gravity.
fn default_axle_positions(n: usize) -> Vec<f64> {
    let half = defaults::WHEELBASE_M / 2.0;
    match n {
        0 => vec![],
        1 => vec![0.0],
        _ => (0..n)
            .map(|i| half - defaults::WHEELBASE_M * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

/// `[[axle]] tyre`: a preset name or one of the curve tables; a bad one is reported and
/// replaced by the default preset.
fn resolve_tyre(c: &mut Check, key: &str, tyre: Option<&RawTyre>) -> TyreCurve {
    let fallback = TyreCurve::preset(defaults::TYRE_PRESET).expect("built-in preset");
    match tyre {
        None => fallback,
        Some(RawTyre::Preset(name)) => TyreCurve::preset(name).unwrap_or_else(|| {
            c.fail(
                key,
                format!(
                    "no tyre preset '{name}' (presets: {})",
                    TyreCurve::PRESET_NAMES.join(", ")
                ),
            );
            fallback
        }),
        Some(RawTyre::Table(t)) => match (t.mu_max, t.slip_at_peak, t.b, t.c1) {
            (Some(mu), Some(s), None, None) => TyreCurve::from_peak(mu, s).unwrap_or_else(|e| {
                c.fail(key, e.to_string());
                fallback
            }),
            (None, None, Some(b), None) => match (t.c, t.d, t.e) {
                (Some(cc), Some(d), Some(e)) => TyreCurve::MagicFormula { b, c: cc, d, e },
                _ => {
                    c.fail(key, "a Magic Formula tyre needs all of b, c, d, e");
                    fallback
                }
            },
            (None, None, None, Some(c1)) => match (t.c2, t.c3) {
                (Some(c2), Some(c3)) => TyreCurve::Burckhardt { c1, c2, c3 },
                _ => {
                    c.fail(key, "a Burckhardt tyre needs all of c1, c2, c3");
                    fallback
                }
            },
            _ => {
                c.fail(
                    key,
                    "give a preset name, or { mu_max, slip_at_peak }, or Magic Formula \
                     { b, c, d, e }, or Burckhardt { c1, c2, c3 }",
                );
                fallback
            }
        },
    }
}

/// One `[[axle]]`'s parameters; `rotor_inertia_kgm2` is its unit's (0 undriven).
fn resolve_axle(
    c: &mut Check,
    key: &str,
    a: &RawAxle,
    default_x_m: f64,
    rotor_inertia_kgm2: f64,
) -> AxleParams {
    let k = |f: &str| format!("{key}.{f}");
    let efficiency = |c: &mut Check, field: &str, value: Option<f64>, default: f64| {
        c.num(&k(field), value, default, "", "in (0, 1]", |x| {
            x > 0.0 && x <= 1.0
        })
    };
    let eff = efficiency(
        c,
        "gear_efficiency",
        a.gear_efficiency,
        defaults::GEAR_EFFICIENCY,
    );
    AxleParams {
        x_m: c.num(
            &k("x_m"),
            a.x_m,
            default_x_m,
            "m",
            "between -20 and 20 m",
            |x| x.abs() <= 20.0,
        ),
        wheel_radius_m: c.required(
            &k("wheel_radius_m"),
            a.wheel_radius_m,
            "m",
            "between 0.1 and 2 m",
            |x| (0.1..=2.0).contains(&x),
        ),
        inertia_kgm2: c.required_within(
            &k("inertia_kgm2"),
            a.inertia_kgm2,
            &plausible::AXLE_INERTIA_KGM2,
        ),
        gear_ratio: c.num(
            &k("gear_ratio"),
            a.gear_ratio,
            defaults::GEAR_RATIO,
            "",
            "between 0.1 and 100",
            |x| (0.1..=100.0).contains(&x),
        ),
        gear_efficiency_drive: efficiency(c, "gear_efficiency_drive", a.gear_efficiency_drive, eff),
        gear_efficiency_overrun: efficiency(
            c,
            "gear_efficiency_overrun",
            a.gear_efficiency_overrun,
            eff,
        ),
        brake_torque_max_nm: c.within(
            &k("brake_torque_max_nm"),
            a.brake_torque_max_nm,
            defaults::BRAKE_TORQUE_MAX_NM,
            &plausible::BRAKE_TORQUE_NM,
        ),
        unit_inertia_kgm2: rotor_inertia_kgm2,
        tyre: TyreParams {
            curve: resolve_tyre(c, &k("tyre"), a.tyre.as_ref()),
            relaxation_length_m: c.num(
                &k("relaxation_length_m"),
                a.relaxation_length_m,
                defaults::RELAXATION_LENGTH_M,
                "m",
                "between 0.01 and 2 m",
                |x| (0.01..=2.0).contains(&x),
            ),
        },
        stiffness_rel: c.within(
            &k("stiffness_rel"),
            a.stiffness_rel,
            defaults::STIFFNESS_REL,
            &plausible::STIFFNESS_REL,
        ),
    }
}

/// `[[bogie]]`: each joins two axles, named by id. A bad bogie is reported and left out.
pub(crate) fn resolve_bogies(
    c: &mut Check,
    raw: &[RawBogie],
    axles: &[RawAxle],
) -> Vec<TandemBogie> {
    let mut bogies = Vec::new();
    for (b, raw_bogie) in raw.iter().enumerate() {
        if let Some(bogie) = resolve_bogie(c, &format!("bogie[{b}].axles"), raw_bogie, axles) {
            bogies.push(bogie);
        }
    }
    bogies
}

/// One `[[bogie]]`: two different axles that exist.
fn resolve_bogie(
    c: &mut Check,
    key: &str,
    raw: &RawBogie,
    axles: &[RawAxle],
) -> Option<TandemBogie> {
    let ids = &raw.axles;
    if ids.len() != 2 {
        c.fail(
            key,
            format!(
                "a tandem bogie joins exactly 2 axles, got {} (e.g. axles = [\"middle\", \"rear\"])",
                ids.len()
            ),
        );
        return None;
    }
    let found: Vec<Option<usize>> = ids
        .iter()
        .map(|id| {
            let index = axles.iter().position(|a| &a.id == id);
            if index.is_none() {
                let known: Vec<&str> = axles.iter().map(|a| a.id.as_str()).collect();
                c.fail(
                    key,
                    format!(
                        "names axle '{id}', but no [[axle]] has that id (axles: {})",
                        known.join(", ")
                    ),
                );
            }
            index
        })
        .collect();
    let [Some(first), Some(second)] = found[..] else {
        return None;
    };
    if first == second {
        c.fail(key, format!("names axle '{}' twice", ids[0]));
        return None;
    }
    Some(TandemBogie {
        axles: [first, second],
    })
}
