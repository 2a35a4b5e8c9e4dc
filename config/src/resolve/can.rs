//! `backend = "can"` units: `[unit.can]` resolved into a [`CanUnit`], with the DBC read and
//! the signal mapping checked against it here, at config time, so a wrong signal name or a
//! missing DBC names its key before any process starts.

use crate::builtin::BUILTIN_DBCS;
use crate::defaults;
use crate::raw::{RawCan, RawUnit};
use crate::resolve::check::Check;
use crate::resolve::files::config_path;
use crate::resolve::stand::{resolve_power_unit, resolve_stand};
use crate::resolve::units::UnitContext;
use crate::rig::{CanInterface, CanUnit, DbcSource, Mode};
use hilrig_can::{CanMapping, Database, SetupError, StandInterface};
use hilrig_stand::PowerUnitParams;
use std::path::PathBuf;

/// Keys that describe only the simulated stand; a CAN unit on a real interface refuses them.
fn sim_only_keys(u: &RawUnit) -> Vec<&'static str> {
    let d = &u.dyno;
    [
        (u.model.is_some(), "model"),
        (u.sensorless.is_some(), "sensorless"),
        (
            u.magnetising_inductance_h.is_some(),
            "magnetising_inductance_h",
        ),
        (u.torque_time_constant_s.is_some(), "torque_time_constant_s"),
        (d.inertia_kgm2.is_some(), "dyno.inertia_kgm2"),
        (d.torque_max_nm.is_some(), "dyno.torque_max_nm"),
        (d.power_max_kw.is_some(), "dyno.power_max_kw"),
        (
            d.torque_time_constant_s.is_some(),
            "dyno.torque_time_constant_s",
        ),
        (
            d.speed_bandwidth_radps.is_some(),
            "dyno.speed_bandwidth_radps",
        ),
    ]
    .into_iter()
    .filter_map(|(given, key)| given.then_some(key))
    .collect()
}

/// The mapping key a [`SetupError`] is about (`dbc` for problems with the file itself).
fn setup_error_key(e: &SetupError) -> &'static str {
    match e {
        SetupError::ReadDbc { .. }
        | SetupError::ParseDbc { .. }
        | SetupError::Unsupported { .. } => "dbc",
        SetupError::MissingMessage { role, .. }
        | SetupError::MissingSignal { role, .. }
        | SetupError::WrongUnit { role, .. }
        | SetupError::BadMapping { role, .. } => role,
    }
}

fn is_interface_name(name: &str) -> bool {
    // Linux interface names: 1..=15 bytes (IFNAMSIZ − 1), no '/', no whitespace, not "." or "..".
    !name.is_empty()
        && name.len() <= 15
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|ch| ch.is_ascii_graphic() && ch != '/' && ch != ':')
}

fn mapping_of(raw: &RawCan, dbc: PathBuf) -> CanMapping {
    CanMapping {
        dbc,
        dyno_speed_setpoint: raw.dyno_speed_setpoint.clone(),
        dyno_accel_setpoint: raw.dyno_accel_setpoint.clone(),
        dyno_mode: raw.dyno_mode.clone(),
        dyno_mode_speed_value: raw.dyno_mode_speed_value,
        dyno_mode_torque_value: raw.dyno_mode_torque_value,
        dyno_mode_standby_value: raw.dyno_mode_standby_value,
        dyno_torque_setpoint: raw.dyno_torque_setpoint.clone(),
        pu_torque_request: raw.pu_torque_request.clone(),
        alive_counters: raw.alive_counters.clone(),
        command_constants: raw.command_constants.clone(),
        torque_sensor: raw.torque_sensor.clone(),
        shaft_speed: raw.shaft_speed.clone(),
        dyno_torque: raw.dyno_torque.clone(),
        dyno_status: raw.dyno_status.clone(),
        dyno_fault: raw.dyno_fault.clone(),
        pu_fault: raw.pu_fault.clone(),
    }
}

/// Reads the DBC named by `[unit.can] dbc`: `(label, text, path for the codec's messages)`.
fn read_dbc(
    c: &mut Check,
    key: &str,
    word: &str,
    context: &UnitContext,
) -> Option<(String, String, PathBuf)> {
    if let Some(name) = word.strip_prefix("builtin:") {
        return match BUILTIN_DBCS.iter().find(|(n, _)| *n == name) {
            Some((_, text)) => Some((word.to_string(), (*text).to_string(), PathBuf::from(word))),
            None => {
                let names: Vec<&str> = BUILTIN_DBCS.iter().map(|(n, _)| *n).collect();
                c.fail(
                    key,
                    format!(
                        "no built-in DBC '{name}' (built-in: {})",
                        names
                            .iter()
                            .map(|n| format!("builtin:{n}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                );
                None
            }
        };
    }
    let path = config_path(word, context.dir);
    match hilrig_can::read_dbc_text(&path) {
        Ok(text) => Some((path.display().to_string(), text, path)),
        Err(e) => {
            c.fail(
                key,
                format!("{e} (relative paths resolve from the config file's folder)"),
            );
            None
        }
    }
}

/// `[[unit]] backend = "can"` and its `[unit.can]` table.
pub(crate) fn resolve_can(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    context: &UnitContext,
) -> Option<CanUnit> {
    let k = |f: &str| format!("{key}.{f}");
    let Some(raw) = &u.can else {
        c.fail(
            &k("can"),
            "a CAN unit needs a [unit.can] table: interface, dbc and the signal names (see \
             config/rigs/awd-car-can.toml)",
        );
        return None;
    };
    check_unit_keys(c, key, u, raw);
    let (power_unit, interface) = if raw.interface == "sim" {
        let stand = resolve_stand(c, key, u, "rotor_inertia_kgm2", u.rotor_inertia_kgm2)?;
        (
            stand.power_unit.clone(),
            CanInterface::Sim {
                stand,
                inject_bad_frames_every: raw.inject_bad_frames_every.filter(|n| *n > 0),
            },
        )
    } else {
        physical_stand(c, key, u, raw, context)
    };
    let period_s = context.period_s;
    let reading_timeout_s = c.num(
        &k("can.reading_timeout_s"),
        raw.reading_timeout_s,
        defaults::READING_TIMEOUT_S.max(defaults::READING_TIMEOUT_TICKS * period_s),
        "s",
        &format!("between 0.001 and 10 s and longer than one tick ({period_s} s)"),
        |x| (0.001..=10.0).contains(&x) && x > period_s,
    );
    let (label, text, path) = read_dbc(c, &k("can.dbc"), &raw.dbc, context)?;
    let mapping = mapping_of(raw, path.clone());
    let iface = stand_interface(c, key, &text, &path, &mapping)?;
    check_ranges(c, key, raw, &iface, &power_unit);
    Some(CanUnit {
        power_unit,
        interface,
        reading_timeout_s,
        mapping,
        dbc: DbcSource { label, text },
    })
}

/// The unit keys a CAN unit takes differently: `rotor_inertia_kgm2` (required, unless the
/// simulated stand's induction machine brings its own) instead of `inertia_kgm2`; a valid
/// interface name; fault injection every N ≥ 1 steps.
fn check_unit_keys(c: &mut Check, key: &str, u: &RawUnit, raw: &RawCan) {
    let k = |f: &str| format!("{key}.{f}");
    if u.inertia_kgm2.is_some() {
        c.fail(
            &k("inertia_kgm2"),
            "a CAN unit's rotor inertia is `rotor_inertia_kgm2` (`[unit.dyno]` describes the \
             simulated dynamometer)",
        );
    }
    let simulated = raw.interface == "sim";
    if !simulated && !is_interface_name(&raw.interface) {
        c.fail(
            &k("can.interface"),
            format!(
                "'{}' is not a network interface name (1 to 15 characters, no '/', ':' or \
                 spaces, e.g. \"can0\" or \"vcan0\"), nor \"sim\"",
                raw.interface
            ),
        );
    }
    let induction = u.model.as_deref() == Some("induction");
    if u.rotor_inertia_kgm2.is_none() && !(simulated && induction) {
        c.fail(
            &k("rotor_inertia_kgm2"),
            "required for a CAN unit: the power unit's rotor inertia ahead of the shaft sensor, \
             kg·m² (the plant's inertia compensation uses it; a wrong value can make the \
             coupled loop unstable, so there is no default)",
        );
    }
    if let Some(0) = raw.inject_bad_frames_every {
        c.fail(
            &k("can.inject_bad_frames_every"),
            "must be at least 1 (one malformed frame every N stand steps)",
        );
    }
}

/// A physical stand on a SocketCAN interface: only the power-unit map and rotor inertia, no
/// simulated stand's keys, no fault injection, and real time.
fn physical_stand(
    c: &mut Check,
    key: &str,
    u: &RawUnit,
    raw: &RawCan,
    context: &UnitContext,
) -> (PowerUnitParams, CanInterface) {
    let k = |f: &str| format!("{key}.{f}");
    for sim_key in sim_only_keys(u) {
        c.fail(
            &k(sim_key),
            format!(
                "describes the simulated stand; a CAN unit on interface '{}' takes only the \
                 power-unit map (peak_torque_nm, max_power_kw, max_speed_rpm, \
                 regen_torque_max_nm) and rotor_inertia_kgm2 — remove it, or use [unit.can] \
                 interface = \"sim\"",
                raw.interface
            ),
        );
    }
    if raw.inject_bad_frames_every.is_some() {
        c.fail(
            &k("can.inject_bad_frames_every"),
            "fault injection is for the simulated stand only (interface = \"sim\")",
        );
    }
    if context.mode == Mode::Lockstep {
        c.fail(
            &k("can.interface"),
            format!(
                "interface '{}' reaches a physical stand, which runs in real time; lockstep \
                 runs as fast as the processes allow and stalls between ticks: set [rig] \
                 mode = \"realtime\", or use interface = \"sim\" for a repeatable lockstep run",
                raw.interface
            ),
        );
    }
    let pu = resolve_power_unit(
        c,
        key,
        u,
        "rotor_inertia_kgm2",
        u.rotor_inertia_kgm2,
        &PowerUnitParams::car_default(),
    );
    (
        pu,
        CanInterface::SocketCan {
            name: raw.interface.clone(),
        },
    )
}

/// The DBC parsed and the mapping checked against it, as every process will do; an error at
/// the mapping key it is about.
fn stand_interface(
    c: &mut Check,
    key: &str,
    text: &str,
    path: &std::path::Path,
    mapping: &CanMapping,
) -> Option<StandInterface> {
    let setup = Database::from_dbc_text(text, path)
        .and_then(|db| StandInterface::new(mapping, db))
        .and_then(|iface| iface.device().map(|_| iface));
    match setup {
        Ok(iface) => Some(iface),
        Err(e) => {
            let role = setup_error_key(&e);
            let key = if role == "readings" {
                format!("{key}.can")
            } else {
                format!("{key}.can.{role}")
            };
            c.fail(&key, e.to_string());
            None
        }
    }
}

/// The DBC must carry the unit's whole operating range: a clamped request or setpoint would
/// silently cut the test.
fn check_ranges(
    c: &mut Check,
    key: &str,
    raw: &RawCan,
    iface: &StandInterface,
    power_unit: &PowerUnitParams,
) {
    let limits = iface.command_limits();
    let signal = |n: &hilrig_can::SignalName| format!("{}.{}", n.message, n.signal);
    let (torque_min_nm, torque_max_nm) = limits.pu_torque_request_nm;
    if torque_max_nm < power_unit.peak_torque_nm
        || (power_unit.regen_torque_max_nm > 0.0 && torque_min_nm > -power_unit.regen_torque_max_nm)
    {
        c.fail(
            &format!("{key}.can.pu_torque_request"),
            format!(
                "{} carries {torque_min_nm} to {torque_max_nm} N·m, but the unit requests up to \
                 {} N·m (peak_torque_nm) and down to -{} N·m (regen_torque_max_nm): requests \
                 would be cut; use a signal with a wider range, or lower the unit's limits",
                signal(&raw.pu_torque_request),
                power_unit.peak_torque_nm,
                power_unit.regen_torque_max_nm
            ),
        );
    }
    let (_, speed_max_radps) = limits.dyno_speed_setpoint_radps;
    if speed_max_radps < power_unit.max_speed_radps {
        c.fail(
            &format!("{key}.can.dyno_speed_setpoint"),
            format!(
                "{} carries at most {speed_max_radps:.1} rad/s, below the unit's max_speed_rpm \
                 ({:.1} rad/s): setpoints would be cut; use a signal with a wider range",
                signal(&raw.dyno_speed_setpoint),
                power_unit.max_speed_radps
            ),
        );
    }
}
