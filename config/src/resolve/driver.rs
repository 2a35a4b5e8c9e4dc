//! `[driver]`: what the driver model follows (a cycle, or open-loop pedals, or nothing: coast),
//! its gains, and the forces it may ask of the vehicle.

use crate::defaults;
use crate::raw::RawDriver;
use crate::resolve::check::{Check, KMH_PER_MPS};
use crate::resolve::files::{config_path, inline_rows, read_config_file};
use crate::rig::{Axle, CycleSpec, Driver, PedalSpec, Unit};
use hilrig_model::{Cycle, CycleError, DriverParams, PedalProfile, VehicleParams};
use std::path::Path;

/// `[driver]`'s keys, resolved; [`driver`] completes them with the vehicle's forces.
pub(crate) struct DriverKeys {
    pub(crate) cycle: CycleSpec,
    pedal_profile: Option<PedalSpec>,
    initial_speed_mps: f64,
    kp_per_mps: f64,
    ki_per_m: f64,
    regen_share: f64,
}

/// `[driver]`.
pub(crate) fn resolve_driver(c: &mut Check, d: &RawDriver, dir: Option<&Path>) -> DriverKeys {
    let pedal_profile = d
        .pedal_profile
        .as_ref()
        .and_then(|value| resolve_pedal_profile(c, value, dir));
    if d.pedal_profile.is_some() && d.cycle.is_some() {
        c.fail(
            "driver.pedal_profile",
            "give either driver.cycle (a speed target for the driver model) or \
             driver.pedal_profile (open-loop pedals), not both",
        );
    }
    let cycle = if d.pedal_profile.is_some() {
        CycleSpec::Coast
    } else {
        resolve_cycle(c, d.cycle.as_deref().unwrap_or(defaults::CYCLE), dir)
    };
    let initial_speed_mps = c.num(
        "driver.initial_speed_kmh",
        d.initial_speed_kmh,
        defaults::INITIAL_SPEED_KMH,
        "km/h",
        "between 0 and 250 km/h",
        |x| (0.0..=250.0).contains(&x),
    ) / KMH_PER_MPS;
    let kp_per_mps = c.num(
        "driver.kp_per_mps",
        d.kp_per_mps,
        defaults::DRIVER_KP_PER_MPS,
        "1/(m/s)",
        "≥ 0",
        |x| x >= 0.0,
    );
    let ki_per_m = c.num(
        "driver.ki_per_m",
        d.ki_per_m,
        defaults::DRIVER_KI_PER_M,
        "1/m",
        "≥ 0",
        |x| x >= 0.0,
    );
    let regen_share = c.num(
        "driver.regen_share",
        d.regen_share,
        defaults::REGEN_SHARE,
        "",
        "between 0 and 1",
        |x| (0.0..=1.0).contains(&x),
    );
    DriverKeys {
        cycle,
        pedal_profile,
        initial_speed_mps,
        kp_per_mps,
        ki_per_m,
        regen_share,
    }
}

/// `[driver] cycle`: `coast`, `builtin:NAME` or a CSV path.
fn resolve_cycle(c: &mut Check, word: &str, dir: Option<&Path>) -> CycleSpec {
    if word == "coast" {
        return CycleSpec::Coast;
    }
    let Some(name) = word.strip_prefix("builtin:") else {
        return load_csv_cycle(c, word, dir);
    };
    match Cycle::builtin(name) {
        Some(cycle) => CycleSpec::Table {
            label: word.to_string(),
            cycle,
        },
        None => {
            c.fail(
                "driver.cycle",
                format!(
                    "no built-in cycle '{name}' (built-in: {})",
                    Cycle::BUILTIN_NAMES.join(", ")
                ),
            );
            CycleSpec::Coast
        }
    }
}

/// The largest drive and brake forces at the wheels, N, that the driver model's feed-forward
/// scales its pedals by: every driven axle's unit at peak torque, every brake at full torque.
/// A rig without a brake is refused.
pub(crate) fn wheel_forces(
    c: &mut Check,
    axles: &[Axle],
    units: &[Option<Unit>],
    vehicle: &VehicleParams,
) -> (f64, f64) {
    let mut max_drive_force_n = 0.0;
    let mut max_brake_force_n = 0.0;
    for (a, p) in axles.iter().zip(&vehicle.axles) {
        if let Some(unit) = a.unit.and_then(|ui| units.get(ui)).and_then(Option::as_ref) {
            max_drive_force_n +=
                unit.peak_torque_nm() * p.gear_ratio * p.gear_efficiency_drive / p.wheel_radius_m;
        }
        max_brake_force_n += p.brake_torque_max_nm / p.wheel_radius_m;
    }
    if max_brake_force_n <= 0.0 && c.clean() {
        c.fail(
            "axle",
            "no axle has a brake: set brake_torque_max_nm > 0 on at least one axle",
        );
    }
    (max_drive_force_n, max_brake_force_n)
}

/// The driver from its keys, the wheel forces `(drive, brake)` in N and the vehicle (whose
/// effective mass is only computed for a file without problems).
pub(crate) fn driver(
    c: &Check,
    keys: DriverKeys,
    (max_drive_force_n, max_brake_force_n): (f64, f64),
    vehicle: &VehicleParams,
) -> Driver {
    Driver {
        cycle: keys.cycle,
        pedal_profile: keys.pedal_profile,
        initial_speed_mps: keys.initial_speed_mps,
        params: DriverParams {
            kp_per_mps: keys.kp_per_mps,
            ki_per_m: keys.ki_per_m,
            max_drive_force_n,
            max_brake_force_n,
            mass_eff_kg: if c.clean() {
                vehicle.effective_mass_kg()
            } else {
                vehicle.mass_kg
            },
            road_load: vehicle.road_load.clone(),
            mass_kg: vehicle.mass_kg,
        },
        regen_share: keys.regen_share,
    }
}

/// `[driver] cycle` as a CSV file.
fn load_csv_cycle(c: &mut Check, word: &str, dir: Option<&Path>) -> CycleSpec {
    let path = config_path(word, dir);
    match std::fs::read_to_string(&path) {
        Err(e) => {
            c.fail(
                "driver.cycle",
                format!("cannot read cycle file '{}': {e} (relative paths resolve from the config file's folder)", path.display()),
            );
            CycleSpec::Coast
        }
        Ok(text) => match Cycle::from_csv_str(&text) {
            Ok(cycle) => CycleSpec::Table {
                label: path.display().to_string(),
                cycle,
            },
            Err(e) => {
                c.fail("driver.cycle", cycle_error(&path, &e));
                CycleSpec::Coast
            }
        },
    }
}

/// Why the cycle file at `path` is refused. A first line that is no table header (one field,
/// or control characters: `/etc/shadow`, a binary file) means the file is of another kind:
/// it is named, and none of it is quoted.
fn cycle_error(path: &Path, e: &CycleError) -> String {
    if let CycleError::MissingColumn { header, hint, .. } = e {
        let fields = header.split([',', ';', '\t']).count();
        if fields < 2 || header.chars().any(|ch| ch.is_control() && ch != '\t') {
            return format!(
                "{}: not a drive cycle CSV: its first line is no header of time and speed \
                 columns ({hint})",
                path.display()
            );
        }
    }
    format!("{}: {e}", path.display())
}

/// `[driver] pedal_profile`: a CSV path or `[[time_s, pedal, brake], ...]`.
fn resolve_pedal_profile(
    c: &mut Check,
    value: &toml::Value,
    dir: Option<&Path>,
) -> Option<PedalSpec> {
    const KEY: &str = "driver.pedal_profile";
    let (label, result) = match value {
        toml::Value::String(word) => {
            let (label, text) = read_config_file(c, KEY, word, dir)?;
            let result = PedalProfile::from_csv_str(&text).map_err(|e| format!("{label}: {e}"));
            (label, result)
        }
        toml::Value::Array(rows) => {
            let rows = inline_rows(c, KEY, rows, 3, "[time_s, pedal, brake] (pedals 0..1)")?;
            let points = rows.iter().map(|r| (r[0], r[1], r[2])).collect();
            let result = PedalProfile::from_points(points).map_err(|e| e.to_string());
            ("inline".to_string(), result)
        }
        other => {
            c.fail(
                KEY,
                format!("must be a CSV path or a table [[time_s, pedal, brake], ...], got {other}"),
            );
            return None;
        }
    };
    match result {
        Ok(profile) => Some(PedalSpec { label, profile }),
        Err(reason) => {
            c.fail(KEY, reason);
            None
        }
    }
}
