//! The simulated stand of a unit and its power unit: the power-unit model and its keys, the
//! efficiency map, and the dynamometer sized from the unit with `[unit.dyno]`'s overrides.

use crate::defaults;
use crate::raw::{RawDyno, RawUnit};
use crate::resolve::check::{Check, radps_of_rpm, rpm_of_radps};
use crate::resolve::plausible;
use hilrig_stand::{EfficiencyMap, PowerUnitParams, StandError, StandParams};

/// The simulated stand of a unit (`backend = "sim"`, or `backend = "can"` with
/// `interface = "sim"`); `inertia_key` names the key that holds the rotor inertia.
pub(crate) fn resolve_stand(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
) -> Option<StandParams> {
    resolve_stand_with_dyno(c, key, u, inertia_key, inertia_kgm2, &u.dyno)
}

/// [`resolve_stand`] with the dyno overrides `dy` instead of the unit's `[unit.dyno]`.
pub(crate) fn resolve_stand_with_dyno(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
    dy: &RawDyno,
) -> Option<StandParams> {
    let induction = resolve_model(c, key, u, inertia_key, inertia_kgm2);
    let d = if induction {
        PowerUnitParams::thesis_170kw()
    } else {
        PowerUnitParams::car_default()
    };
    let pu = resolve_power_unit(c, key, u, inertia_key, inertia_kgm2, &d);
    let mut stand = if induction {
        induction_stand(c, key, u)
    } else {
        StandParams::for_power_unit(pu)
    };
    resolve_dyno(c, key, dy, &mut stand)?;
    if let Err(e) = stand.validate() {
        c.fail(key, e.to_string());
    }
    Some(stand)
}

/// `[[unit]] model`: whether the power unit is the induction machine (else the envelope),
/// with the keys that do not belong to the model chosen refused.
fn resolve_model(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
) -> bool {
    let k = |f: &str| format!("{key}.{f}");
    let induction = match u.model.as_deref() {
        None | Some("envelope") => false,
        Some("induction") => true,
        Some(other) => {
            c.fail(
                &k("model"),
                format!("'{other}' is not a power-unit model: use \"envelope\" or \"induction\""),
            );
            false
        }
    };
    if induction {
        for (given, key) in [
            (u.peak_torque_nm.is_some(), "peak_torque_nm"),
            (u.max_power_kw.is_some(), "max_power_kw"),
            (u.max_speed_rpm.is_some(), "max_speed_rpm"),
            (u.torque_time_constant_s.is_some(), "torque_time_constant_s"),
            (u.efficiency.is_some(), "efficiency"),
            (u.efficiency_map.is_some(), "efficiency_map"),
            (inertia_kgm2.is_some(), inertia_key),
            (u.regen_torque_max_nm.is_some(), "regen_torque_max_nm"),
        ] {
            if given {
                c.fail(
                    &k(key),
                    "the induction model is the thesis's 170 kW machine: its characteristic and \
                     rotor come from the machine equations; remove this key (or use model = \
                     \"envelope\")",
                );
            }
        }
    } else if u.sensorless.is_some() || u.magnetising_inductance_h.is_some() {
        c.fail(
            &k("sensorless"),
            "`sensorless` and `magnetising_inductance_h` belong to model = \"induction\"",
        );
    }
    induction
}

/// The thesis's induction stand, with the unit's `sensorless` and `magnetising_inductance_h`.
fn induction_stand(c: &mut Check, key: &str, u: &RawUnit) -> StandParams {
    let mut stand = StandParams::thesis_induction();
    if let hilrig_stand::PowerUnitModel::Induction(machine) = &mut stand.power_unit_model {
        if u.sensorless == Some(true) {
            machine.speed_feedback = hilrig_stand::SpeedFeedback::Mras(
                hilrig_stand::induction::MrasParams::default_tuning(),
            );
        }
        machine.machine.magnetising_inductance_h = c.num(
            &format!("{key}.magnetising_inductance_h"),
            u.magnetising_inductance_h,
            machine.machine.magnetising_inductance_h,
            "H",
            "between 0.001 and 0.1 H",
            |x| (0.001..=0.1).contains(&x),
        );
    }
    stand
}

/// `[unit.dyno]` (`dy`) over the dyno `stand` was sized with; its speed loop tuned and its
/// setpoint rate limit recomputed for them. `None` when the dyno cannot hold the unit.
fn resolve_dyno(c: &mut Check, key: &str, dy: &RawDyno, stand: &mut StandParams) -> Option<()> {
    let k = |f: &str| format!("{key}.{f}");
    stand.dyno.inertia_kgm2 = c.within(
        &k("dyno.inertia_kgm2"),
        dy.inertia_kgm2,
        stand.dyno.inertia_kgm2,
        &plausible::ROTOR_INERTIA_KGM2,
    );
    stand.dyno.torque_max_nm = c.within(
        &k("dyno.torque_max_nm"),
        dy.torque_max_nm,
        stand.dyno.torque_max_nm,
        &plausible::DYNO_TORQUE_NM,
    );
    stand.dyno.power_max_w = 1e3
        * c.within(
            &k("dyno.power_max_kw"),
            dy.power_max_kw,
            stand.dyno.power_max_w / 1e3,
            &plausible::DYNO_POWER_KW,
        );
    stand.dyno.torque_time_constant_s = c.num(
        &k("dyno.torque_time_constant_s"),
        dy.torque_time_constant_s,
        stand.dyno.torque_time_constant_s,
        "s",
        "between 0 and 1 s",
        |x| (0.0..=1.0).contains(&x),
    );
    let bandwidth = c.num(
        &k("dyno.speed_bandwidth_radps"),
        dy.speed_bandwidth_radps,
        hilrig_stand::params::DEFAULT_SPEED_LOOP_BANDWIDTH_RADPS,
        "rad/s",
        "between 1 and 500 rad/s",
        |x| (1.0..=500.0).contains(&x),
    );
    let total = stand.dyno.inertia_kgm2 + stand.power_unit.inertia_kgm2;
    stand.dyno.tune_speed_loop(total, bandwidth);
    let headroom_nm = stand.dyno.torque_max_nm - stand.power_unit.peak_torque_nm;
    if headroom_nm <= 0.0 {
        c.fail(
            &k("dyno.torque_max_nm"),
            format!(
                "the dyno's {} N·m cannot hold the unit's {} N·m peak torque: a speed-controlled \
                 dyno needs more torque than the unit it loads",
                stand.dyno.torque_max_nm, stand.power_unit.peak_torque_nm
            ),
        );
        return None;
    }
    stand.dyno.setpoint_rate_limit_radps2 =
        defaults::SETPOINT_RATE_HEADROOM_SHARE * headroom_nm / total;
    Some(())
}

/// The power-unit keys of a unit (speed characteristic, lag, efficiency, rotor inertia under
/// `inertia_key`, regen limit), each defaulting to `d`'s value.
pub(crate) fn resolve_power_unit(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    inertia_key: &str,
    inertia_kgm2: Option<f64>,
    d: &PowerUnitParams,
) -> PowerUnitParams {
    let k = |f: &str| format!("{key}.{f}");
    PowerUnitParams {
        peak_torque_nm: c.within(
            &k("peak_torque_nm"),
            u.peak_torque_nm,
            d.peak_torque_nm,
            &plausible::UNIT_TORQUE_NM,
        ),
        max_power_w: 1e3
            * c.within(
                &k("max_power_kw"),
                u.max_power_kw,
                d.max_power_w / 1e3,
                &plausible::POWER_KW,
            ),
        max_speed_radps: radps_of_rpm(c.within(
            &k("max_speed_rpm"),
            u.max_speed_rpm,
            rpm_of_radps(d.max_speed_radps),
            &plausible::SHAFT_SPEED_RPM,
        )),
        torque_time_constant_s: c.num(
            &k("torque_time_constant_s"),
            u.torque_time_constant_s,
            d.torque_time_constant_s,
            "s",
            "between 0 and 1 s",
            |x| (0.0..=1.0).contains(&x),
        ),
        efficiency: c.num(
            &k("efficiency"),
            u.efficiency,
            d.efficiency,
            "",
            "in (0, 1]",
            |x| x > 0.0 && x <= 1.0,
        ),
        efficiency_map: resolve_efficiency_map(c, key, u),
        inertia_kgm2: c.within(
            &k(inertia_key),
            inertia_kgm2,
            d.inertia_kgm2,
            &plausible::ROTOR_INERTIA_KGM2,
        ),
        regen_torque_max_nm: c.within(
            &k("regen_torque_max_nm"),
            u.regen_torque_max_nm,
            d.regen_torque_max_nm,
            &plausible::REGEN_TORQUE_NM,
        ),
    }
}

/// rad/s per rpm, as the efficiency map's speeds are converted (both ways).
const EFFICIENCY_MAP_RADPS_PER_RPM: f64 = std::f64::consts::PI / 30.0;

/// The stand's efficiency-map parameters, the key under `efficiency_map` each is written at,
/// and whether it is a speed (rad/s in the stand, rpm in the file).
const EFFICIENCY_MAP_KEYS: &[(&str, &str, bool)] = &[
    ("power_unit.efficiency_map.speeds_radps", "speeds_rpm", true),
    ("power_unit.efficiency_map.torques_nm", "torques_nm", false),
    ("power_unit.efficiency_map.efficiency", "efficiency", false),
];

/// `[[unit]] efficiency_map`, checked by the stand's own rules; errors name the key under
/// `efficiency_map` with speeds in rpm, as written.
fn resolve_efficiency_map(c: &mut Check, key: &str, u: &RawUnit) -> Option<EfficiencyMap> {
    let raw = u.efficiency_map.as_ref()?;
    if u.efficiency.is_some() {
        c.fail(
            &format!("{key}.efficiency_map"),
            "give `efficiency` (constant) or `efficiency_map`, not both",
        );
        return None;
    }
    let speeds_radps = raw
        .speeds_rpm
        .iter()
        .map(|n| n * EFFICIENCY_MAP_RADPS_PER_RPM)
        .collect();
    EfficiencyMap::new(speeds_radps, raw.torques_nm.clone(), raw.efficiency.clone())
        .map_err(|e| {
            let StandError::InvalidParameter {
                parameter,
                value,
                unit,
                requirement,
            } = e;
            let (field, value, unit) =
                match EFFICIENCY_MAP_KEYS.iter().find(|(p, ..)| *p == parameter) {
                    Some((_, field, true)) => (
                        format!(".{field}"),
                        value / EFFICIENCY_MAP_RADPS_PER_RPM,
                        "rpm",
                    ),
                    Some((_, field, false)) => (format!(".{field}"), value, unit),
                    None => (String::new(), value, unit),
                };
            c.fail(
                &format!("{key}.efficiency_map{field}"),
                format!("{requirement}, got {value} {unit}"),
            );
        })
        .ok()
}
