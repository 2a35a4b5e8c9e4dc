//! Errors stay small and say only what is needed: quoted input is cut (80 characters and a
//! marker with its length), and a file of the wrong kind — a DBC path to a secret text file,
//! a binary file as a cycle — is named, never quoted.

use crate::harness::*;
use std::time::Duration;

/// An error a person reads in one glance: a few lines, not the input.
const SMALL_BYTES: usize = 2_000;

/// `hilrig check PATH`: exit 2 and stderr, which must be small.
fn refused_small(sb: &Sandbox, spec: &str) -> String {
    let out = sb.run(&["check", spec], Duration::from_secs(60));
    assert_eq!(out.status.code(), Some(2), "{spec}: {}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        err.len() < SMALL_BYTES,
        "{} bytes: {}",
        err.len(),
        &err[..4_000.min(err.len())]
    );
    err
}

#[test]
fn a_20_mb_rig_name_gives_a_short_error() {
    let sb = Sandbox::new("small-name");
    let name = "n".repeat(20 << 20);
    let text = car_config("lockstep", "builtin:accel-brake", 1.0)
        .replace("name = \"awd-car\"", &format!("name = \"{name}\""));
    let path = sb.write("long-name.toml", &text);
    let err = refused_small(&sb, path.to_str().unwrap());
    assert!(
        err.contains("rig.name") && err.contains("not a valid id"),
        "{err}"
    );
    assert!(
        err.contains(&format!("… (cut: {} bytes in all)", 20 << 20)),
        "says it was cut and how long it was: {err}"
    );
}

#[test]
fn long_command_line_input_is_cut() {
    let sb = Sandbox::new("small-cli");
    // An argument can be at most 128 KiB on Linux.
    let name = "r".repeat(100_000);
    let err = refused_small(&sb, &format!("builtin:{name}"));
    assert!(
        err.contains("no built-in rig named") && err.contains("(cut: "),
        "{err}"
    );
    let out = sb.run(&["stop", "--rig", &name], Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(2), "{}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.len() < SMALL_BYTES && err.contains("a rig name is"),
        "{err}"
    );
}

#[test]
fn a_dbc_path_to_another_text_file_names_it_without_quoting_it() {
    let sb = Sandbox::new("small-dbc");
    let secret = "root:$6$SECRETSALT$SECRETHASH:19000:0:99999:7:::\nbin:*:19000:0:99999:7:::\n";
    sb.write("shadow", secret);
    let config = include_str!("../../config/rigs/awd-car-can.toml").replacen(
        "dbc = \"builtin:hilrig-stand\"",
        "dbc = \"shadow\"",
        1,
    );
    let path = sb.write("can-shadow.toml", &config);
    let err = refused_small(&sb, path.to_str().unwrap());
    assert!(
        err.contains("unit[0].can.dbc") && err.contains("shadow"),
        "names the file: {err}"
    );
    assert!(err.contains("not DBC syntax at line 1"), "{err}");
    assert!(
        !err.contains("SECRET") && !err.contains("root:"),
        "quotes the file: {err}"
    );
    // A 1 MB path, which the error does not quote but names: cut all the same.
    let long = include_str!("../../config/rigs/awd-car-can.toml").replacen(
        "dbc = \"builtin:hilrig-stand\"",
        &format!("dbc = \"{}\"", "d/".repeat(500_000)),
        1,
    );
    let path = sb.write("can-long.toml", &long);
    let err = refused_small(&sb, path.to_str().unwrap());
    assert!(
        err.contains("unit[0].can.dbc") && err.contains("bytes in all"),
        "{err}"
    );
}

#[test]
fn a_binary_or_foreign_file_as_a_cycle_is_named_not_quoted() {
    let sb = Sandbox::new("small-cycle");
    // A binary file that is valid UTF-8 (control characters, no line break), and a text file
    // of another kind (no columns).
    let binary: String = (0..200_000u32)
        .map(|i| char::from_u32(1 + (i * 7919) % 126).unwrap())
        .filter(|c| *c != '\n' && *c != '\r')
        .chain("SECRET".chars())
        .collect();
    for (file, text) in [
        ("blob.bin", binary.as_str()),
        ("passwd", "root:x:0:0:SECRET:/root:/bin/sh\n"),
    ] {
        sb.write(file, text);
        let config = car_config("lockstep", file, 1.0);
        let path = sb.write(&format!("cycle-{file}.toml"), &config);
        let err = refused_small(&sb, path.to_str().unwrap());
        assert!(
            err.contains("driver.cycle")
                && err.contains(file)
                && err.contains("not a drive cycle CSV"),
            "{file}: {err}"
        );
        assert!(
            !err.contains("SECRET") && !err.contains("root:"),
            "{file} quoted: {err}"
        );
    }
    // A cycle CSV with a misspelt column is still quoted: its header is what to fix.
    sb.write("typo.csv", "time_s,sped_kmh\n0,0\n10,20\n");
    let path = sb.write("cycle-typo.toml", &car_config("lockstep", "typo.csv", 1.0));
    let err = refused_small(&sb, path.to_str().unwrap());
    assert!(err.contains("sped_kmh"), "{err}");
}
