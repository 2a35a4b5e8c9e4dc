//! A bad config is refused before any process starts, with a message naming key and reason.

use crate::harness::*;
use std::time::Duration;

/// Runs `hilrig run CONFIG` and returns stderr, asserting exit code 2 and that nothing started.
fn refused(sb: &Sandbox, name: &str, text: &str) -> String {
    let path = sb.write(name, text);
    let out_dir = format!("out-{name}");
    let out = sb.run(
        &["run", path.to_str().unwrap(), "--out", &out_dir],
        Duration::from_secs(20),
    );
    assert_eq!(out.status.code(), Some(2), "{name}: {}", describe(&out));
    assert!(
        !sb.dir.join(&out_dir).exists(),
        "{name}: a refused config must start nothing (output folder was created)"
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn car() -> String {
    car_config("lockstep", "builtin:accel-brake", 1.0)
}

#[test]
fn unknown_key_is_named() {
    let sb = Sandbox::new("cfg-unknown");
    let err = refused(
        &sb,
        "unknown.toml",
        &car().replace("mass_kg = 1850.0", "mass_kg = 1850.0\nmas_kg = 3"),
    );
    assert!(
        err.contains("mas_kg") && err.contains("unknown field"),
        "{err}"
    );
    assert!(err.contains("unknown.toml:"), "names the file: {err}");
}

#[test]
fn negative_mass_is_named() {
    let sb = Sandbox::new("cfg-mass");
    let err = refused(
        &sb,
        "mass.toml",
        &car().replace("mass_kg = 1850.0", "mass_kg = -5.0"),
    );
    assert!(
        err.contains("vehicle.mass_kg") && err.contains("-5"),
        "{err}"
    );
}

#[test]
fn unit_that_drives_no_axle_is_named() {
    let sb = Sandbox::new("cfg-orphan");
    let text = car() + "\n[[unit]]\nid = \"spare\"\nbackend = \"sim\"\n";
    let err = refused(&sb, "orphan.toml", &text);
    assert!(
        err.contains("unit[2].id") && err.contains("drives no axle"),
        "{err}"
    );
}

#[test]
fn axle_naming_a_missing_unit_is_named() {
    let sb = Sandbox::new("cfg-missing-unit");
    let err = refused(
        &sb,
        "missing.toml",
        &car().replace("unit = \"rear\"", "unit = \"reer\""),
    );
    assert!(
        err.contains("axle[1].unit") && err.contains("reer"),
        "{err}"
    );
}

#[test]
fn missing_cycle_file_is_named() {
    let sb = Sandbox::new("cfg-cycle");
    let err = refused(
        &sb,
        "cycle.toml",
        &car().replace(
            "cycle = \"builtin:accel-brake\"",
            "cycle = \"no-such-cycle.csv\"",
        ),
    );
    assert!(
        err.contains("driver.cycle") && err.contains("no-such-cycle.csv"),
        "{err}"
    );
}

#[test]
fn toml_syntax_error_has_a_position() {
    let sb = Sandbox::new("cfg-syntax");
    let err = refused(&sb, "syntax.toml", &car().replace("[vehicle]", "[vehicle"));
    assert!(err.contains("syntax.toml:"), "{err}");
}

#[test]
fn csv_cycle_resolves_from_the_config_folder() {
    let sb = Sandbox::new("cfg-csv");
    std::fs::create_dir_all(sb.dir.join("rigs")).unwrap();
    sb.write(
        "rigs/ramp.csv",
        "\u{feff}time_s,speed_kmh\n0,0\n1,0\n3,20\n4,20\n6,0\n",
    );
    let path = sb.write("rigs/car.toml", &car_config("lockstep", "ramp.csv", 2.0));
    // `check` validates without starting anything; run from another folder than the config's.
    let out = sb.run(&["check", path.to_str().unwrap()], Duration::from_secs(20));
    assert!(out.status.success(), "{}", describe(&out));
}

#[test]
fn check_says_where_each_unit_runs_and_what_feeds_them() {
    let sb = Sandbox::new("cfg-check-energy");
    let out = sb.run(
        &["check", "builtin:truck-6x6-energy"],
        Duration::from_secs(20),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(said.contains("unit front    (simulated stand)"), "{said}");
    assert!(
        said.contains("unit rear     (virtual: the plant runs it)"),
        "{said}"
    );
    assert!(
        said.contains("energy: genset 370 kW, DC link 750 V (600–900 V, 6.0 mF), no storage"),
        "{said}"
    );
}
