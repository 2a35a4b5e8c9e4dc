//! One rig description for all processes: mismatched configs, a second plant and a duplicate
//! unit are refused at start, with a message that names the difference.

use crate::harness::*;
use std::time::Duration;

#[test]
fn a_unit_with_another_config_is_refused() {
    let sb = Sandbox::new("hs-config");
    let a = sb.write(
        "a.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let b = sb.write(
        "b.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0)
            .replace("mass_kg = 1850.0", "mass_kg = 1900.0"),
    );
    let plant = sb.spawn(&["plant", a.to_str().unwrap(), "--hello-timeout", "20"]);
    let front = sb.spawn(&[
        "dyno",
        b.to_str().unwrap(),
        "--unit",
        "front",
        "--start-timeout",
        "5",
    ]);
    let rear = sb.spawn(&[
        "dyno",
        a.to_str().unwrap(),
        "--unit",
        "rear",
        "--start-timeout",
        "5",
    ]);
    let out = wait_output(plant, Duration::from_secs(30), "plant");
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("unit 'front'") && err.contains("different rig config"),
        "the refusal names the unit and the difference: {err}"
    );
    for unit in [front, rear] {
        let _ = wait_output(unit, Duration::from_secs(30), "dyno");
    }
    sb.assert_no_ipc_leftovers();
}

#[test]
fn a_second_plant_and_a_duplicate_unit_are_refused() {
    let sb = Sandbox::new("hs-dup");
    let a = sb.write(
        "a.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let first = sb.spawn(&["plant", a.to_str().unwrap(), "--hello-timeout", "20"]);
    let unit = sb.spawn(&[
        "dyno",
        a.to_str().unwrap(),
        "--unit",
        "front",
        "--start-timeout",
        "20",
    ]);
    std::thread::sleep(Duration::from_millis(1500));

    let second = sb.run(
        &["plant", a.to_str().unwrap(), "--hello-timeout", "5"],
        Duration::from_secs(30),
    );
    assert_ne!(second.status.code(), Some(0), "{}", describe(&second));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(
        err.contains("another plant is already running for rig 'awd-car'"),
        "{err}"
    );

    let duplicate = sb.run(
        &[
            "dyno",
            a.to_str().unwrap(),
            "--unit",
            "front",
            "--start-timeout",
            "5",
        ],
        Duration::from_secs(30),
    );
    assert_ne!(duplicate.status.code(), Some(0), "{}", describe(&duplicate));
    let err = String::from_utf8_lossy(&duplicate.stderr);
    assert!(
        err.contains("unit 'front' of rig 'awd-car' is already running"),
        "{err}"
    );

    for child in [first, unit] {
        // SAFETY: signalling processes this test started.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let _ = wait_output(child, Duration::from_secs(30), "first plant / unit");
    }
    sb.assert_no_ipc_leftovers();
}

/// A unit built from another schema version (its hello says so; injected here) is refused
/// before anything moves, and the message names both versions.
#[test]
fn a_unit_speaking_another_schema_is_refused() {
    let sb = Sandbox::new("hs-schema");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let out = sb.run(
        &[
            "run",
            config.to_str().unwrap(),
            "--out",
            "out",
            "--inject",
            "rear:schema@0",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    let schema = hilrig_ipc_schema::SCHEMA_VERSION;
    let reason = summary["first_fault"]["reason"].as_str().unwrap();
    assert!(
        reason.contains(&format!(
            "unit 'rear' (pid {}) speaks schema v{}, this plant v{schema}",
            summary["processes"][3]["pid"],
            schema + 1
        )),
        "{summary:#}"
    );
    assert_eq!(summary["ticks"], 0, "nothing ran: {summary:#}");
    sb.assert_no_ipc_leftovers();
}
