//! The `hilrig` command line parsed without running anything: the binary's own `args.rs`,
//! included here, so a flag, default or word checked here is the one the binary parses.
//!
//! Other tests parse command lines through [`parse_only`] (for example the README's `hilrig`
//! lines).

#[path = "../../processes/hilrig/args.rs"]
#[allow(dead_code)]
mod args;

use args::Cmd;
pub use args::parse_only;
use clap::error::ErrorKind;

/// The subcommand `argv` parses to (no subcommand: `hilrig run`); panics with clap's message.
fn command(argv: &[&str]) -> Cmd {
    parse_only(argv)
        .unwrap_or_else(|e| panic!("{argv:?}: {e}"))
        .command_or_run()
}

#[test]
fn no_subcommand_is_run_with_its_defaults() {
    let Cmd::Run(run) = command(&["hilrig"]) else {
        panic!("`hilrig` alone runs");
    };
    assert_eq!(run.config, None);
    assert_eq!(run.out, std::path::Path::new("runs/latest"));
    assert!(run.mode.is_none() && !run.no_log && !run.live.live && run.inject.is_empty());
}

#[test]
fn flag_words_become_the_libraries_own_values() {
    let Cmd::Plant(plant) = command(&[
        "hilrig",
        "plant",
        "builtin:awd-car",
        "--mode",
        "realtime",
        "--overrun-policy",
        "consecutive:0",
    ]) else {
        panic!("plant");
    };
    assert_eq!(plant.mode, Some(hilrig_config::Mode::Realtime));
    assert_eq!(
        plant.overrun_policy,
        Some(hilrig_config::OverrunPolicy::FaultAfterConsecutive(1)),
        "consecutive:0 counts as 1"
    );
    let Cmd::Dyno(dyno) = command(&["hilrig", "dyno", "c", "--unit", "u", "--wake", "busy-poll"])
    else {
        panic!("dyno");
    };
    assert_eq!(dyno.wake, Some(hilrig_config::UnitWake::BusyPoll));
    let Cmd::Identify(id) = command(&[
        "hilrig",
        "identify",
        "c",
        "--record",
        "r.csv",
        "--shaft-speeds",
        "commanded",
    ]) else {
        panic!("identify");
    };
    assert_eq!(id.tracking, hilrig_identify::Tracking::Auto);
    assert_eq!(
        id.shaft_speeds,
        hilrig_identify::ShaftSpeedSource::PlantModel
    );
}

#[test]
fn bad_words_and_unknown_arguments_are_refused() {
    for (argv, kind) in [
        (
            &["hilrig", "run", "--mode", "fast"][..],
            ErrorKind::InvalidValue,
        ),
        (
            &["hilrig", "plant", "c", "--overrun-policy", "budget:x"],
            ErrorKind::ValueValidation,
        ),
        (&["hilrig", "run", "a", "b"], ErrorKind::UnknownArgument),
        (&["hilrig", "stop"], ErrorKind::MissingRequiredArgument),
    ] {
        match parse_only(argv) {
            Err(e) => assert_eq!(e.kind(), kind, "{argv:?}: {e}"),
            Ok(_) => panic!("{argv:?} parsed"),
        }
    }
}

#[test]
fn fault_injection_is_accepted_but_hidden() {
    assert!(parse_only(["hilrig", "run", "--inject", "front:nan-torque@10"]).is_ok());
    assert!(parse_only(["hilrig", "plant", "c", "--inject", "stall@100+200"]).is_ok());
    for sub in ["run", "dyno", "plant"] {
        let help = parse_only(["hilrig", sub, "--help"]).expect_err("--help prints");
        assert_eq!(help.kind(), ErrorKind::DisplayHelp);
        let text = help.to_string();
        assert!(
            !text.contains("inject"),
            "`hilrig {sub} --help` hides --inject: {text}"
        );
    }
}

#[test]
fn credentials_and_check_take_their_hosts() {
    let Cmd::Credentials(c) = command(&["hilrig", "credentials", "rig.toml", "--out", "creds"])
    else {
        panic!("credentials");
    };
    assert_eq!(c.config, std::path::Path::new("rig.toml"));
    assert_eq!(c.out, std::path::Path::new("creds"));
    let missing_out = parse_only(["hilrig", "credentials", "rig.toml"]).map(|_| ());
    assert_eq!(
        missing_out.unwrap_err().kind(),
        ErrorKind::MissingRequiredArgument
    );
    let Cmd::Check(check) = command(&["hilrig", "check", "rig.toml", "--host", "stand-b"]) else {
        panic!("check");
    };
    assert_eq!(check.host.as_deref(), Some("stand-b"));
    let Cmd::Check(check) = command(&["hilrig", "check", "rig.toml"]) else {
        panic!("check");
    };
    assert_eq!(check.host, None);
}
