//! The steps with a procedure of their own: `drive` (a cycle, its trace against a rule),
//! `set` (run-time parameters) and `coastdown` (SAE J2263 coasts and a road-load fit).

use super::Errors;
use crate::compliance::TraceRule;
use crate::fit::RoadLoad;
use crate::program::{
    CoastdownSpec, DriveSpec, DynoStepSpec, EfficiencyMapSpec, MapPoint, Parameter, Setting,
    UnitSweep,
};
use crate::raw::{RawCompliance, RawStep, RawValueOrRamp};
use hilrig_config::{Backend, CycleSpec, Rig};
use hilrig_model::{AxleCoupling, Conditions, Cycle, GRAVITY_MPS2, RoadLoad as ModelRoadLoad};
use hilrig_stand::params::PU_FRICTION_SHARE;

/// What cannot change while the rig runs, and why (the refusal of a `set` of it).
pub(crate) const FIXED: &[(&str, &str)] = &[
    (
        "mass_kg",
        "the mass sizes the axle-load solve and the integration sub-step",
    ),
    (
        "payload_kg",
        "a payload is mass, which sizes the axle-load solve and the sub-step",
    ),
    (
        "cd_a_m2",
        "the drag area sizes the sub-step; use road_load_scale to change the road load",
    ),
    (
        "rolling_coeff",
        "the rolling coefficient is part of the configured road load; use road_load_scale",
    ),
    (
        "grade",
        "the grade is each step's own: give grade = … on the steps",
    ),
];

/// A `drive` step: its cycle and its trace rule.
pub(super) fn drive(e: &mut Errors, key: &str, raw: &RawStep, rig: &Rig) -> Option<DriveSpec> {
    for (present, name) in [
        (raw.speed_kmh.is_some(), "speed_kmh"),
        (raw.pedal.is_some(), "pedal"),
        (raw.grade.is_some(), "grade"),
        (raw.until.is_some(), "until"),
    ] {
        if present {
            e.fail(
                &format!("{key}.{name}"),
                "a drive follows its cycle's speed and grade (and ends with it, or after \
                 duration_s)",
            );
        }
    }
    let Some(name) = &raw.cycle else {
        e.fail(
            &format!("{key}.cycle"),
            "a drive needs its cycle: cycle = \"builtin:NAME\" or \"rig\" (the rig's own)",
        );
        return None;
    };
    let cycle = cycle(e, &format!("{key}.cycle"), name, rig)?;
    let rule = match &raw.compliance {
        None => None,
        Some(c) => Some(rule(e, &format!("{key}.compliance"), c)?),
    };
    Some(DriveSpec {
        cycle,
        cycle_name: name.clone(),
        rule,
    })
}

/// The cycle `name` names.
fn cycle(e: &mut Errors, key: &str, name: &str, rig: &Rig) -> Option<Cycle> {
    if name == "rig" {
        return match &rig.driver.cycle {
            CycleSpec::Table { cycle, .. } => Some(cycle.clone()),
            CycleSpec::Coast => {
                e.fail(key, "the rig has no cycle (it coasts or follows pedals)");
                None
            }
        };
    }
    let found = name.strip_prefix("builtin:").and_then(Cycle::builtin);
    if found.is_none() {
        e.fail(
            key,
            format!(
                "'{}' is no cycle: builtin:NAME ({}) or \"rig\"",
                hilrig_config::quote::cut(name),
                Cycle::BUILTIN_NAMES.join(", ")
            ),
        );
    }
    found
}

/// A trace rule: `"epa"`, `"wltp"`, or explicit tolerances.
fn rule(e: &mut Errors, key: &str, raw: &RawCompliance) -> Option<(TraceRule, &'static str)> {
    match raw {
        RawCompliance::Named(n) => match TraceRule::named(n) {
            Some(r) if n == "epa" => Some((r, "epa")),
            Some(r) => Some((r, "wltp")),
            None => {
                e.fail(
                    key,
                    format!(
                        "'{}' is no trace rule: \"epa\", \"wltp\", or {{ speed_kmh = …, \
                         time_s = … }}",
                        hilrig_config::quote::cut(n)
                    ),
                );
                None
            }
        },
        RawCompliance::Table(t) => {
            let speed = e.number(&format!("{key}.speed_kmh"), t.speed_kmh, 1e-3, 50.0, "km/h");
            let time = e.number(&format!("{key}.time_s"), t.time_s, 0.0, 10.0, "s");
            let excursion = e.number(
                &format!("{key}.max_excursion_s"),
                t.max_excursion_s.unwrap_or(0.0),
                0.0,
                60.0,
                "s",
            );
            Some((
                TraceRule {
                    speed_tolerance_mps: speed? / 3.6,
                    time_tolerance_s: time?,
                    max_excursion_s: excursion?,
                    max_excursions: t.max_excursions,
                },
                "custom",
            ))
        }
    }
}

/// A `set` step's changes, checked against the conditions `now` (which they update) and the
/// rig's road load.
pub(super) fn set(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
    now: &mut Conditions,
) -> Vec<Setting> {
    let Some(table) = &raw.set else {
        e.fail(
            &format!("{key}.set"),
            format!(
                "a set step needs what to set: set = {{ {} = … }}",
                Parameter::ALL.map(|(_, n)| n).join(" | ")
            ),
        );
        return Vec::new();
    };
    let mut out = Vec::with_capacity(table.len());
    for (name, value) in table {
        let k = format!("{key}.set.{name}");
        let Some(parameter) = Parameter::named(name) else {
            let reason = match crate::why_fixed(name) {
                Some(why) => format!("cannot change while the rig runs: {why}"),
                None => format!(
                    "'{}' is no run-time parameter: {}",
                    hilrig_config::quote::cut(name),
                    Parameter::ALL.map(|(_, n)| n).join(", ")
                ),
            };
            e.fail(&k, reason);
            continue;
        };
        let next = parameter.with(*now, *value);
        match next.check(&rig.vehicle.road_load) {
            Ok(()) if value.is_finite() => {
                *now = next;
                out.push(Setting {
                    parameter,
                    value: *value,
                });
            }
            Ok(()) => e.fail(&k, format!("{value} is not a number")),
            Err(reason) => e.fail(&k, reason.to_string()),
        }
    }
    out
}

/// A `coastdown` step: `speed_kmh = [FROM, TO]`, a grade magnitude, and the configured road
/// load under `conditions` to compare the fit with.
pub(super) fn coastdown(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
    conditions: &Conditions,
) -> Option<CoastdownSpec> {
    let (from, to) = match &raw.speed_kmh {
        Some(RawValueOrRamp::Ramp([from, to])) => (*from, *to),
        _ => {
            e.fail(
                &format!("{key}.speed_kmh"),
                "a coastdown needs its speeds: speed_kmh = [FROM, TO], e.g. [115.0, 15.0]",
            );
            return None;
        }
    };
    let k = format!("{key}.speed_kmh");
    let from = e.number(&k, from, 5.0, 300.0, "km/h")?;
    let to = e.number(&k, to, 1.0, 300.0, "km/h")?;
    if to >= from {
        e.fail(&k, "a coast goes down: FROM above TO");
        return None;
    }
    let grade = match &raw.grade {
        None => 0.0,
        Some(RawValueOrRamp::Value(g)) => e.number(&format!("{key}.grade"), *g, 0.0, 0.1, "")?,
        Some(RawValueOrRamp::Ramp(_)) => {
            e.fail(
                &format!("{key}.grade"),
                "one grade magnitude: the coast runs uphill on it, then downhill",
            );
            return None;
        }
    };
    Some(CoastdownSpec {
        from_mps: from / 3.6,
        to_mps: to / 3.6,
        grade,
        effective_mass_kg: rig.vehicle.effective_mass_kg(),
        target: configured_road_load(rig, conditions),
        driveline_drag_n: driveline_drag_n(rig),
    })
}

/// The constant drag the stands add at the wheels while the units coast, N: each simulated
/// stand's bearing friction on the power-unit side of its torque sensor
/// (`PU_FRICTION_SHARE · shaft.friction_nm`, which the sensor reads), through its axle's gear
/// in overrun (`·G / (η_overrun · r)`). A coastdown measures it in A, as a track coastdown
/// measures a vehicle's driveline drag. CAN stands' friction is not configured (0 here: their
/// drag is in the fitted A); a virtual unit has none.
fn driveline_drag_n(rig: &Rig) -> f64 {
    rig.units
        .iter()
        .filter_map(|u| match &u.backend {
            Backend::Sim(stand) => {
                let axle = rig.vehicle.axles.get(u.axle)?;
                let torque_nm = PU_FRICTION_SHARE * stand.shaft.friction_nm;
                Some(
                    torque_nm * axle.gear_ratio
                        / (axle.gear_efficiency_overrun * axle.wheel_radius_m),
                )
            }
            _ => None,
        })
        .sum()
}

/// The rig's road load on level ground under `c` as A + B·v + C·v² (v above the wind), with
/// the stands' drag at the wheels in A ([`driveline_drag_n`]): a
/// physical road load's rolling resistance f_r·m·g is A, its drag ½ρ·CdA·(v − w)² gives
/// ½ρ·CdA·w² to A, −ρ·CdA·w to B and ½ρ·CdA to C.
fn configured_road_load(rig: &Rig, c: &Conditions) -> RoadLoad {
    let s = c.road_load_scale;
    let drag_n = driveline_drag_n(rig);
    let (a_n, b_n_per_mps, c_n_per_mps2) = match rig.vehicle.road_load {
        ModelRoadLoad::Physical {
            cd_a_m2,
            air_density_kgpm3,
            rolling_coeff,
            ..
        } => {
            let half_rho_cda = 0.5 * air_density_kgpm3 * cd_a_m2;
            let w = c.wind_mps;
            (
                rolling_coeff * rig.vehicle.mass_kg * GRAVITY_MPS2 + half_rho_cda * w * w,
                -2.0 * half_rho_cda * w,
                half_rho_cda,
            )
        }
        ModelRoadLoad::Coastdown {
            a_n,
            b_n_per_mps,
            c_n_per_mps2,
        } => (a_n, b_n_per_mps, c_n_per_mps2),
    };
    RoadLoad {
        a_n: a_n * s + drag_n,
        b_n_per_mps: b_n_per_mps * s,
        c_n_per_mps2: c_n_per_mps2 * s,
        residual_rms_n: 0.0,
    }
}

/// A `dyno_step`: `speed_rpm = [FROM, TO]`, `settle_s`, `hold_s`, `unit_pedal`, and the
/// stands (named, or every stand whose dyno runs in speed mode).
pub(super) fn dyno_step(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
) -> Option<DynoStepSpec> {
    let k = format!("{key}.speed_rpm");
    let (from, to) = match &raw.speed_rpm {
        Some(RawValueOrRamp::Ramp([from, to])) => (*from, *to),
        _ => {
            e.fail(
                &k,
                "a dyno step needs its setpoints: speed_rpm = [FROM, TO]",
            );
            return None;
        }
    };
    let from = e.number(&k, from, 0.0, 30_000.0, "rpm");
    let to = e.number(&k, to, 0.0, 30_000.0, "rpm");
    let settle_s = e.number(
        &format!("{key}.settle_s"),
        raw.settle_s.unwrap_or(1.0),
        0.01,
        60.0,
        "s",
    );
    let hold_s = e.number(
        &format!("{key}.hold_s"),
        raw.hold_s.unwrap_or(1.0),
        0.01,
        60.0,
        "s",
    );
    let pedal = e.number(
        &format!("{key}.unit_pedal"),
        raw.unit_pedal.unwrap_or(0.0),
        0.0,
        1.0,
        "",
    );
    let (from, to) = (from?, to?);
    if from == to {
        e.fail(&k, "FROM and TO are the same: there is no step");
        return None;
    }
    let units = stepped_units(e, key, raw, rig)?;
    let rpm = std::f64::consts::PI / 30.0;
    Some(DynoStepSpec {
        from_radps: from * rpm,
        to_radps: to * rpm,
        settle_s: settle_s?,
        hold_s: hold_s?,
        pedal: pedal?,
        units,
    })
}

/// The stands a dyno step steps: each named one, or all; a unit without a speed-controlled
/// dyno (a virtual unit, a torque-mode dyno) cannot be.
pub(super) fn stepped_units(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
) -> Option<Vec<(usize, usize, String)>> {
    let steppable =
        |u: &hilrig_config::Unit| !u.is_virtual() && u.coupling() == AxleCoupling::ShaftTorque;
    let mut out = Vec::new();
    match &raw.units {
        None => {
            for (i, u) in rig.units.iter().enumerate().filter(|(_, u)| steppable(u)) {
                out.push((i, u.axle, u.id.clone()));
            }
        }
        Some(names) => {
            for name in names {
                match rig.units.iter().position(|u| &u.id == name) {
                    Some(i) if steppable(&rig.units[i]) => {
                        out.push((i, rig.units[i].axle, name.clone()));
                    }
                    Some(_) => e.fail(
                        &format!("{key}.units"),
                        format!(
                            "unit '{}' has no speed-controlled dyno (a virtual unit, or \
                             dyno_mode = \"torque\")",
                            hilrig_config::quote::cut(name)
                        ),
                    ),
                    None => e.fail(
                        &format!("{key}.units"),
                        format!("the rig has no unit '{}'", hilrig_config::quote::cut(name)),
                    ),
                }
            }
        }
    }
    if out.is_empty() {
        e.fail(
            &format!("{key}.units"),
            "no stand to step: the rig's units are virtual or their dynos run in torque mode",
        );
        return None;
    }
    Some(out)
}

/// An `efficiency_map`: per unit (named, or every stand in speed mode) a grid — given, the
/// unit's configured map's, or a default over its envelope — and the cells it can reach.
pub(super) fn efficiency_map(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
) -> Option<EfficiencyMapSpec> {
    let settle_s = e.number(
        &format!("{key}.settle_s"),
        raw.settle_s.unwrap_or(1.0),
        0.05,
        60.0,
        "s",
    );
    let measure_s = e.number(
        &format!("{key}.measure_s"),
        raw.measure_s.unwrap_or(1.0),
        0.01,
        60.0,
        "s",
    );
    let speeds = grid(e, &format!("{key}.speeds_rpm"), raw.speeds_rpm.as_deref())?;
    let torques = grid(e, &format!("{key}.torques_nm"), raw.torques_nm.as_deref())?;
    let units = stepped_units(e, key, raw, rig)?;
    let mut sweeps = Vec::with_capacity(units.len());
    let mut points = Vec::new();
    for (unit, axle, id) in units {
        let pu = rig.units[unit].power_unit();
        let (speeds_rpm, torques_nm) = unit_grid(pu, speeds.clone(), torques.clone());
        for (i, rpm) in speeds_rpm.iter().enumerate() {
            let speed_radps = rpm * std::f64::consts::PI / 30.0;
            let envelope_nm = pu.torque_limit_nm(speed_radps);
            for (j, torque_nm) in torques_nm.iter().enumerate() {
                if *torque_nm > envelope_nm || envelope_nm <= 0.0 {
                    continue;
                }
                points.push(MapPoint {
                    sweep: sweeps.len(),
                    cell: (i, j),
                    speed_radps,
                    pedal: torque_nm / envelope_nm,
                    configured: pu.efficiency_at(*torque_nm, speed_radps),
                });
            }
        }
        sweeps.push(UnitSweep {
            unit,
            axle,
            id,
            speeds_rpm,
            torques_nm,
        });
    }
    Some(EfficiencyMapSpec {
        settle_s: settle_s?,
        measure_s: measure_s?,
        sweeps,
        points,
    })
}

/// A grid given in the plan: at least 2 values, ≥ 0, strictly increasing, at most 16.
fn grid(e: &mut Errors, key: &str, values: Option<&[f64]>) -> Option<Option<Vec<f64>>> {
    let Some(v) = values else {
        return Some(None);
    };
    let increasing = v.windows(2).all(|w| w[0] < w[1]);
    if v.len() < 2 || v.len() > 16 || !increasing || v.iter().any(|x| !(x.is_finite() && *x > 0.0))
    {
        e.fail(
            key,
            "a grid is 2 to 16 values above 0, strictly increasing (the map's rows or columns)",
        );
        return None;
    }
    Some(Some(v.to_vec()))
}

/// The grid a unit is mapped on: the plan's, else its configured map's, else 20–80 % of its
/// maximum speed and 25–100 % of its peak torque.
fn unit_grid(
    pu: &hilrig_stand::PowerUnitParams,
    speeds_rpm: Option<Vec<f64>>,
    torques_nm: Option<Vec<f64>>,
) -> (Vec<f64>, Vec<f64>) {
    let rpm = 30.0 / std::f64::consts::PI;
    let configured = pu.efficiency_map.as_ref();
    let speeds = speeds_rpm.unwrap_or_else(|| match configured {
        Some(m) => m.speeds_radps().iter().map(|w| w * rpm).collect(),
        None => [0.2, 0.4, 0.6, 0.8]
            .iter()
            .map(|f| (f * pu.max_speed_radps * rpm).round())
            .collect(),
    });
    let torques = torques_nm.unwrap_or_else(|| match configured {
        Some(m) => m.torques_nm().to_vec(),
        None => [0.25, 0.5, 0.75, 1.0]
            .iter()
            .map(|f| f * pu.peak_torque_nm)
            .collect(),
    });
    (speeds, torques)
}

/// A `hold` of one unit's torque request: `unit_torque = { unit = ID, torque_nm = N·M }`, at
/// most the unit's peak torque (regeneration is asked by the brake pedal, not here).
pub(super) fn unit_torque(
    e: &mut Errors,
    key: &str,
    raw: &RawStep,
    rig: &Rig,
) -> Option<crate::program::Target> {
    let u = raw.unit_torque.as_ref()?;
    if raw.speed_kmh.is_some() || raw.pedal.is_some() {
        e.fail(
            &format!("{key}.unit_torque"),
            "a hold holds a speed, pedals or one unit's torque: one of them",
        );
        return None;
    }
    let Some(unit) = rig.units.iter().position(|x| x.id == u.unit) else {
        e.fail(
            &format!("{key}.unit_torque.unit"),
            format!(
                "the rig has no unit '{}'",
                hilrig_config::quote::cut(&u.unit)
            ),
        );
        return None;
    };
    let peak_nm = rig.units[unit].peak_torque_nm();
    let torque_nm = e.number(
        &format!("{key}.unit_torque.torque_nm"),
        u.torque_nm,
        0.0,
        peak_nm,
        "N·m (0 to the unit's peak)",
    )?;
    Some(crate::program::Target::UnitTorque { unit, torque_nm })
}
