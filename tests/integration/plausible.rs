//! `hilrig check` refuses physically implausible values: for every documented range (the
//! README's "Plausible ranges"), the built-in car with one value just below and one just above
//! it exits 2 naming the key and the range; every built-in rig and every rig file in the repo
//! passes.

use crate::harness::*;
use std::time::Duration;

const CAR: &str = include_str!("../../config/rigs/awd-car.toml");

/// The first unit's rotor line in the car, after which unit keys go.
const FRONT_ROTOR: &str = "inertia_kgm2 = 0.05      # rotor, ahead of the shaft sensor\n";

/// Where a key goes in the car: replace a line of it, or add the key after a line.
enum At {
    Replace(&'static str),
    After(&'static str),
    /// A `[unit.dyno]` key of the first unit.
    FrontDyno,
}

/// One documented range: the key as errors name it, where it is in the car, the range as
/// the error writes it and a value below and above it.
struct Range {
    key: &'static str,
    at: At,
    rule: &'static str,
    below: &'static str,
    above: &'static str,
}

// One row per range, as the README's table has them.
#[rustfmt::skip]
fn ranges() -> Vec<Range> {
    use At::*;
    let r = |key: &'static str, at, rule: &'static str, below: &'static str, above: &'static str| {
        Range { key, at, rule, below, above }
    };
    vec![
        r("vehicle.mass_kg", Replace("mass_kg = 1850.0"), "between 1 and 1000000 kg", "1e-300", "2e6"),
        r("vehicle.cg_height_m", Replace("cg_height_m = 0.55"), "between 0 and 10 m", "-0.1", "11"),
        r("vehicle.cd_a_m2", Replace("cd_a_m2 = 0.62"), "between 0 and 100 m²", "-1", "150"),
        r("axle[0].inertia_kgm2", Replace("inertia_kgm2 = 2.5       #"), "between 0.0001 and 100000 kg·m²", "1e-5", "2e5"),
        r("axle[0].brake_torque_max_nm", Replace("brake_torque_max_nm = 3500.0"), "between 0 and 1000000 N·m", "-1", "2e6"),
        r("axle[0].stiffness_rel", After("brake_torque_max_nm = 3500.0\n"), "between 0.01 and 100", "0.001", "1000"),
        r("axle[0].wheel_radius_m", Replace("wheel_radius_m = 0.33\ninertia_kgm2 = 2.5       #"), "between 0.1 and 2 m", "0.05", "3"),
        r("axle[0].gear_ratio", Replace("gear_ratio = 9.0\ngear_efficiency = 0.97\nbrake_torque_max_nm = 3500.0"), "between 0.1 and 100", "0.05", "200"),
        r("unit[0].inertia_kgm2", Replace(FRONT_ROTOR), "between 0.0001 and 1000 kg·m²", "1e-5", "2000"),
        r("unit[0].peak_torque_nm", Replace("peak_torque_nm = 300.0"), "between 0.1 and 100000 N·m", "0.01", "2e5"),
        r("unit[0].max_power_kw", Replace("max_power_kw = 120.0"), "between 0.1 and 20000 kW", "0.01", "3e4"),
        r("unit[0].max_speed_rpm", Replace("max_speed_rpm = 13000.0\ninertia_kgm2 = 0.05"), "between 10 and 100000 rpm", "1", "2e5"),
        r("unit[0].regen_torque_max_nm", After(FRONT_ROTOR), "between 0 and 100000 N·m", "-1", "2e5"),
        r("unit[0].torque_limit_nm", After(FRONT_ROTOR), "between 0.1 and 1000000 N·m", "0.01", "2e6"),
        r("unit[0].speed_limit_rpm", After(FRONT_ROTOR), "between 10 and 100000 rpm", "1", "2e5"),
        r("unit[0].safe_ramp_radps2", After(FRONT_ROTOR), "between 0.1 and 100000 rad/s²", "0.01", "2e5"),
        r("unit[0].torque_time_constant_s", After(FRONT_ROTOR), "between 0 and 1 s", "-0.01", "2"),
        r("unit[0].watchdog_s", After(FRONT_ROTOR), "between 0.005 and 10 s", "0.001", "20"),
        r("unit[0].dyno.inertia_kgm2", FrontDyno, "between 0.0001 and 1000 kg·m²", "1e-5", "2000"),
        r("unit[0].dyno.torque_max_nm", FrontDyno, "between 0.1 and 200000 N·m", "0.01", "3e5"),
        r("unit[0].dyno.power_max_kw", FrontDyno, "between 0.1 and 40000 kW", "0.01", "5e4"),
        r("rig.rate_hz", Replace("rate_hz = 1000"), "between 100 and 10000 Hz", "50", "20000"),
    ]
}

/// The car with `range`'s key set to `value`.
fn mutated(range: &Range, value: &str) -> String {
    let name = range.key.rsplit('.').next().unwrap();
    let line = format!("{name} = {value}\n");
    let (find, with) = match range.at {
        // `old` starts with the key's own line: its value is replaced, the rest stays.
        At::Replace(old) => {
            let written = old
                .split_once(" = ")
                .unwrap()
                .1
                .split_whitespace()
                .next()
                .unwrap();
            let was = format!("{name} = {written}");
            (
                old.to_string(),
                old.replacen(&was, &format!("{name} = {value}"), 1),
            )
        }
        At::After(anchor) => (anchor.to_string(), format!("{anchor}{line}")),
        At::FrontDyno => (
            "[[unit]]\nid = \"rear\"".to_string(),
            format!("[unit.dyno]\n{line}\n[[unit]]\nid = \"rear\""),
        ),
    };
    assert!(
        CAR.contains(&find),
        "{}: the car has no `{find}`",
        range.key
    );
    CAR.replacen(&find, &with, 1)
}

#[test]
fn every_range_refuses_below_and_above_naming_key_and_range() {
    let sb = Sandbox::new("plausible");
    for range in ranges() {
        for value in [range.below, range.above] {
            let file = format!("{}-{value}.toml", range.key.replace(['[', ']', '.'], "_"));
            let path = sb.write(&file, &mutated(&range, value));
            let out = sb.run(&["check", path.to_str().unwrap()], Duration::from_secs(20));
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(2),
                "{} = {value}: {}",
                range.key,
                describe(&out)
            );
            let named = err
                .lines()
                .find(|l| l.contains(&format!(": {}: ", range.key)))
                .unwrap_or_else(|| panic!("{} = {value} not named: {err}", range.key));
            assert!(
                named.contains(range.rule),
                "{} = {value}: {named}",
                range.key
            );
        }
    }
}

#[test]
fn every_built_in_rig_and_rig_file_passes() {
    let sb = Sandbox::new("plausible-ok");
    let mut specs: Vec<String> = hilrig_config::BUILTIN_RIGS
        .iter()
        .map(|(name, _)| format!("builtin:{name}"))
        .collect();
    let rigs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/rigs");
    for entry in std::fs::read_dir(&rigs).unwrap() {
        specs.push(entry.unwrap().path().display().to_string());
    }
    for spec in &specs {
        let out = sb.run(&["check", spec], Duration::from_secs(20));
        assert_eq!(out.status.code(), Some(0), "{spec}: {}", describe(&out));
    }
    // The car the ranges are cut from, unchanged, passes too (so each refusal above is the
    // value's).
    let path = sb.write("car.toml", CAR);
    let out = sb.run(&["check", path.to_str().unwrap()], Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
}
