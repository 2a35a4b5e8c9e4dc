//! `hilrig stop` and `hilrig start`: one control request to a running rig's plant, and its
//! answer.
//!
//! Exit codes: 0 the plant took the request, 1 it refused it, 2 no plant runs that rig (or a
//! bad `--timeout`), 4 the plant did not answer.

use crate::args::{StartArgs, StopArgs};
use hilrig_plant::ControlCommand;
use hilrig_runtime::exit;

/// `hilrig stop [--estop]`.
pub fn stop(args: StopArgs) -> i32 {
    let command = if args.estop {
        ControlCommand::Estop
    } else {
        ControlCommand::Stop
    };
    request(&args.rig, command, args.timeout)
}

/// `hilrig start`.
pub fn start(args: StartArgs) -> i32 {
    request(&args.rig, ControlCommand::Start, args.timeout)
}

/// Sends one control request and prints the answer; the exit code.
fn request(rig: &str, command: ControlCommand, timeout_s: f64) -> i32 {
    if !(timeout_s.is_finite() && timeout_s > 0.0) {
        eprintln!("hilrig: --timeout must be a positive number of seconds");
        return exit::CONFIG;
    }
    match hilrig_plant::request(rig, command, std::time::Duration::from_secs_f64(timeout_s)) {
        Ok(answer) if answer.accepted => {
            println!("hilrig: rig '{rig}': {}", answer.message);
            exit::OK
        }
        Ok(answer) => {
            eprintln!("hilrig: rig '{rig}': refused: {}", answer.message);
            exit::FAULT
        }
        Err(e @ hilrig_plant::ControlError::NoPlant(_)) => {
            eprintln!("hilrig: {e}");
            exit::CONFIG
        }
        Err(e) => {
            eprintln!("hilrig: {e}");
            exit::INTERNAL
        }
    }
}
