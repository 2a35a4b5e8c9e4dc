//! Fault injection only where it cannot hurt: `hilrig run --inject` and `hilrig dyno
//! --inject` are refused, exit 2 with the reason and nothing started, on a rig with a unit on
//! a real CAN interface or on another host (the flag's absence from `--help` is checked in
//! `cli_args`).

use crate::harness::*;
use std::time::{Duration, Instant};

/// The built-in CAN car with its front unit on `interface`, in realtime (a real interface
/// refuses lockstep).
fn can_car_on(interface: &str) -> String {
    include_str!("../../config/rigs/awd-car-can.toml")
        .replace("mode = \"lockstep\"", "mode = \"realtime\"")
        .replacen(
            "\ninterface = \"sim\"",
            &format!("\ninterface = \"{interface}\""),
            1,
        )
}

/// The car with its rear unit on host "stand-b".
fn car_with_remote_unit() -> String {
    car_config("lockstep", "builtin:accel-brake", 1.0)
        .replace(
            "rate_hz = 1000",
            "rate_hz = 1000\nplant_host = \"control\"\ninsecure_link = true",
        )
        .replace(
            "inertia_kgm2 = 0.06\n",
            "inertia_kgm2 = 0.06\nhost = \"stand-b\"\nlatency_budget_ticks = 2\n",
        )
        + "\n[[host]]\nname = \"control\"\nlisten = [\"tcp/10.0.0.1:7447\"]\n\
           \n[[host]]\nname = \"stand-b\"\nlisten = [\"tcp/10.0.0.2:7447\"]\n"
}

/// `args` exits 2 at once with "--inject refused" and `reason` on stderr, and starts nothing.
fn refused(sb: &Sandbox, args: &[&str], reason: &str) {
    let start = Instant::now();
    let out = sb.run(args, Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(2), "{args:?}: {}", describe(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--inject refused") && err.contains(reason),
        "{args:?}: {err}"
    );
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{args:?} refused only after {:?}: it waited for something",
        start.elapsed()
    );
    assert!(
        !sb.dir.join("out").exists(),
        "{args:?} created its output folder"
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn injection_is_refused_on_a_rig_with_a_real_can_interface() {
    let sb = Sandbox::new("inject-can0");
    let path = sb.write("can0.toml", &can_car_on("can0"));
    let path = path.to_str().unwrap();
    let why = "unit 'front' is on the CAN interface 'can0', a real stand";
    refused(
        &sb,
        &[
            "run",
            path,
            "--inject",
            "rear:nan-torque@10",
            "--out",
            "out",
        ],
        why,
    );
    refused(
        &sb,
        &["dyno", path, "--unit", "rear", "--inject", "nan-torque@10"],
        why,
    );
    // Without --inject the same rig is a valid rig.
    let out = sb.run(&["check", path], Duration::from_secs(20));
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
}

#[test]
fn injection_is_refused_on_a_rig_with_a_unit_on_another_host() {
    let sb = Sandbox::new("inject-remote");
    let path = sb.write("remote.toml", &car_with_remote_unit());
    let path = path.to_str().unwrap();
    let why = "unit 'rear' runs on host 'stand-b'";
    refused(
        &sb,
        &[
            "run",
            path,
            "--inject",
            "front:over-torque@10",
            "--out",
            "out",
        ],
        why,
    );
    refused(
        &sb,
        &[
            "dyno",
            path,
            "--unit",
            "front",
            "--inject",
            "over-torque@10",
        ],
        why,
    );
}
