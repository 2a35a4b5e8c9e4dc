//! `backend = "can"` units: what `[unit.can]` resolves to, and that every problem with the
//! DBC, the signal mapping or the interface names its key (`unit[i].can.KEY`) and the reason.

use hilrig_config::{BUILTIN_DBCS, BUILTIN_RIGS, Backend, CanInterface, ConfigErrors, Rig, parse};
use std::path::{Path, PathBuf};

fn can_car() -> String {
    BUILTIN_RIGS
        .iter()
        .find(|(n, _)| *n == "awd-car-can")
        .map(|(_, t)| t.to_string())
        .unwrap()
}

/// The first unit's `[unit.can]` line starting with `key =` replaced by `line`.
fn front_can(key: &str, line: &str) -> String {
    let text = can_car();
    let at = text.find("\n[unit.can]\n").unwrap();
    let (head, tail) = text.split_at(at);
    let start = tail.find(&format!("\n{key} = ")).unwrap() + 1;
    let end = start + tail[start..].find('\n').unwrap();
    format!("{head}{}{line}{}", &tail[..start], &tail[end..])
}

/// The car with both units on `interface` (and realtime mode for real interfaces).
fn on_interface(interface: &str, mode: &str) -> String {
    can_car()
        .replace(
            "\ninterface = \"sim\"",
            &format!("\ninterface = \"{interface}\""),
        )
        .replace("mode = \"lockstep\"", &format!("mode = \"{mode}\""))
}

fn ok(text: &str) -> Rig {
    parse(text, "test.toml", None).unwrap_or_else(|e| panic!("{e}"))
}

fn ok_in(text: &str, dir: &Path) -> Rig {
    parse(text, "test.toml", Some(dir)).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> ConfigErrors {
    parse(text, "test.toml", None).expect_err("must be refused")
}

fn err_in(text: &str, dir: &Path) -> ConfigErrors {
    parse(text, "test.toml", Some(dir)).expect_err("must be refused")
}

/// Asserts one of the errors has `key` and mentions every word of `words`; prints it.
fn assert_key(errors: &ConfigErrors, key: &str, words: &[&str]) {
    let hit = errors
        .0
        .iter()
        .find(|e| e.key == key && words.iter().all(|w| e.reason.contains(w)));
    match hit {
        Some(e) => println!("{e}"),
        None => panic!("no error at {key} mentioning {words:?}: {errors}"),
    }
    assert!(errors.to_string().contains("test.toml: "), "names the file");
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hilrig-config-can-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_builtin_can_car_resolves_with_its_builtin_dbc() {
    let rig = ok(&can_car());
    assert_eq!(rig.units.len(), 2);
    for (unit, axle) in rig.units.iter().zip(&rig.vehicle.axles) {
        let Backend::Can(can) = &unit.backend else {
            panic!("{} is a CAN unit", unit.id);
        };
        assert_eq!(can.interface_name(), "sim");
        assert!(matches!(
            can.interface,
            CanInterface::Sim {
                inject_bad_frames_every: None,
                ..
            }
        ));
        assert_eq!(can.dbc.label, "builtin:hilrig-stand");
        assert_eq!(can.dbc.text, BUILTIN_DBCS[0].1);
        assert_eq!(can.reading_timeout_s, 0.02);
        // The plant's inertia compensation gets the CAN unit's rotor.
        assert_eq!(axle.unit_inertia_kgm2, unit.rotor_inertia_kgm2());
        let iface = can.stand_interface().unwrap();
        assert_eq!(iface.command_ids().len(), 2);
        assert_eq!(iface.reading_ids().len(), 3);
    }
    assert_eq!(rig.units[0].rotor_inertia_kgm2(), 0.05);
    assert_eq!(rig.units[1].rotor_inertia_kgm2(), 0.06);
    assert_eq!(rig.units[1].peak_torque_nm(), 350.0);
}

#[test]
fn a_missing_dbc_file_names_the_key_and_the_resolved_path() {
    let dir = temp_dir("missing");
    let e = err_in(&front_can("dbc", "dbc = \"stands/no-such.dbc\""), &dir);
    assert_key(
        &e,
        "unit[0].can.dbc",
        &[
            "cannot read DBC file",
            &dir.join("stands/no-such.dbc").display().to_string(),
            "relative paths resolve from the config file's folder",
        ],
    );
    let e = err(&front_can("dbc", "dbc = \"builtin:no-such\""));
    assert_key(
        &e,
        "unit[0].can.dbc",
        &["no built-in DBC 'no-such'", "builtin:hilrig-stand"],
    );
}

#[test]
fn a_dbc_relative_to_the_config_folder_is_read_and_a_broken_one_refused() {
    let dir = temp_dir("relative");
    std::fs::create_dir_all(dir.join("dbc")).unwrap();
    std::fs::write(dir.join("dbc/stand.dbc"), BUILTIN_DBCS[0].1).unwrap();
    let rig = ok_in(&front_can("dbc", "dbc = \"dbc/stand.dbc\""), &dir);
    let Backend::Can(can) = &rig.units[0].backend else {
        panic!()
    };
    assert_eq!(
        can.dbc.label,
        dir.join("dbc/stand.dbc").display().to_string()
    );

    std::fs::write(
        dir.join("dbc/broken.dbc"),
        "BO_ 256 DYNO_CMD: 8 HIL\n SG_ x : banana\n",
    )
    .unwrap();
    let e = err_in(&front_can("dbc", "dbc = \"dbc/broken.dbc\""), &dir);
    assert_key(&e, "unit[0].can.dbc", &["broken.dbc"]);
}

#[test]
fn unknown_signals_and_messages_name_their_mapping_key() {
    let e = err(&front_can(
        "torque_sensor",
        "torque_sensor = { message = \"FLANGE_DATA\", signal = \"FlangeTorq\" }",
    ));
    assert_key(
        &e,
        "unit[0].can.torque_sensor",
        &[
            "has no signal \"FlangeTorq\"",
            "FLANGE_DATA",
            "builtin:hilrig-stand",
        ],
    );
    let e = err(&front_can(
        "pu_fault",
        "pu_fault = { message = \"INVERTER\", signal = \"InvFaultBits\" }",
    ));
    assert_key(
        &e,
        "unit[0].can.pu_fault",
        &["no message named \"INVERTER\""],
    );
    // A speed mapped to a voltage.
    let e = err(&front_can(
        "shaft_speed",
        "shaft_speed = { message = \"INV_STATUS\", signal = \"InvDcVoltage\" }",
    ));
    assert_key(
        &e,
        "unit[0].can.shaft_speed",
        &["unit \"V\"", "rad/s or rpm"],
    );
    // An unknown key inside [unit.can] is a TOML error with its position.
    let e = err(&front_can(
        "torque_sensor",
        "torque_sensr = { message = \"FLANGE_DATA\", signal = \"FlangeTorque\" }",
    ));
    assert!(e.to_string().contains("torque_sensr"), "{e}");
    assert!(e.0[0].position.is_some(), "{e}");
}

#[test]
fn lockstep_with_a_real_interface_is_refused_and_realtime_accepted() {
    let e = err(&on_interface("can0", "lockstep"));
    assert_key(
        &e,
        "unit[0].can.interface",
        &["'can0'", "real time", "mode = \"realtime\""],
    );
    assert_key(&e, "unit[1].can.interface", &["'can0'"]);
    let rig = ok(&on_interface("can0", "realtime"));
    let Backend::Can(can) = &rig.units[0].backend else {
        panic!()
    };
    assert_eq!(
        can.interface,
        CanInterface::SocketCan {
            name: "can0".into()
        }
    );
    // Lockstep with the simulated stand is fine (the built-in rig is lockstep).
    ok(&can_car());
}

#[test]
fn simulated_stand_keys_and_fault_injection_belong_to_interface_sim() {
    let text = on_interface("vcan0", "realtime").replacen(
        "rotor_inertia_kgm2 = 0.05",
        "rotor_inertia_kgm2 = 0.05\ntorque_time_constant_s = 0.004\n[unit.dyno]\ninertia_kgm2 = 0.3\n",
        1,
    );
    let e = err(&text);
    assert_key(
        &e,
        "unit[0].torque_time_constant_s",
        &["simulated stand", "vcan0"],
    );
    assert_key(&e, "unit[0].dyno.inertia_kgm2", &["simulated stand"]);

    let text = on_interface("vcan0", "realtime").replacen(
        "reading_timeout_s = 0.02",
        "inject_bad_frames_every = 10\nreading_timeout_s = 0.02",
        1,
    );
    assert_key(
        &err(&text),
        "unit[0].can.inject_bad_frames_every",
        &["simulated stand only"],
    );
    let rig = ok(&can_car().replacen(
        "reading_timeout_s = 0.02",
        "inject_bad_frames_every = 10\nreading_timeout_s = 0.02",
        1,
    ));
    let Backend::Can(can) = &rig.units[0].backend else {
        panic!()
    };
    assert!(matches!(
        can.interface,
        CanInterface::Sim {
            inject_bad_frames_every: Some(10),
            ..
        }
    ));
}

#[test]
fn the_rotor_inertia_is_required_and_named_for_can_units() {
    let e = err(&can_car().replacen("rotor_inertia_kgm2 = 0.05", "", 1));
    assert_key(
        &e,
        "unit[0].rotor_inertia_kgm2",
        &["required for a CAN unit"],
    );
    let e = err(&can_car().replacen("rotor_inertia_kgm2 = 0.05", "inertia_kgm2 = 0.05", 1));
    assert_key(&e, "unit[0].inertia_kgm2", &["rotor_inertia_kgm2"]);
    let e = err(&can_car().replacen("backend = \"can\"", "backend = \"sim\"", 1));
    assert_key(&e, "unit[0].can", &["backend = \"can\""]);
    let e = err(&can_car().replacen("backend = \"can\"", "backend = \"ethercat\"", 1));
    assert_key(&e, "unit[0].backend", &["'ethercat'", "\"can\""]);
}

#[test]
fn a_dbc_that_cannot_carry_the_units_range_is_refused() {
    // InvTorqueRequest carries ±3000 N·m.
    let e = err(&can_car().replacen("peak_torque_nm = 300.0", "peak_torque_nm = 3500.0", 1));
    assert_key(
        &e,
        "unit[0].can.pu_torque_request",
        &["INV_CMD.InvTorqueRequest", "3500", "would be cut"],
    );
    // DynoSpeedSetpoint carries ±2000 rad/s (19 099 rpm).
    let e = err(&can_car().replacen("max_speed_rpm = 13000.0", "max_speed_rpm = 20000.0", 1));
    assert_key(&e, "unit[0].can.dyno_speed_setpoint", &["2000.0 rad/s"]);
}

#[test]
fn reading_timeout_and_interface_names_are_checked() {
    let e = err(&front_can(
        "reading_timeout_s",
        "reading_timeout_s = 0.0005",
    ));
    assert_key(
        &e,
        "unit[0].can.reading_timeout_s",
        &["longer than one tick"],
    );
    let e = err(&on_interface("can/0", "realtime"));
    assert_key(
        &e,
        "unit[0].can.interface",
        &["'can/0'", "not a network interface name"],
    );
}
