//! `hilrig stop`, `hilrig start` and `hilrig set`: one control request (per setting) to a running rig's plant, and its
//! answer; for an e-stop the plant cannot be asked over its control service, the e-stop signal
//! to the plant its pid record names.
//!
//! Exit codes: 0 the plant took the request (for an e-stop by signal: the plant ended its run
//! and exited), 1 it refused it, 2 no plant of this user runs that rig (or a bad `--timeout`,
//! prefix or run directory), 4 the plant did not answer.

use crate::args::{SetArgs, StartArgs, StopArgs};
use hilrig_plan::Parameter;
use hilrig_plant::{ControlCommand, ControlError};
use hilrig_runtime::pid_record::Plant;
use hilrig_runtime::{exit, shutdown};
use std::time::{Duration, Instant};

/// `hilrig stop [--estop]`.
pub fn stop(args: StopArgs) -> i32 {
    let command = if args.estop {
        ControlCommand::Estop
    } else {
        ControlCommand::Stop
    };
    let Some(timeout) = timeout(args.timeout) else {
        return exit::CONFIG;
    };
    match hilrig_plant::request(&args.rig, command, timeout) {
        Ok(answer) => answered(&args.rig, &answer),
        Err(e) if args.estop => estop_by_signal(&args.rig, &e, timeout),
        Err(e) => unanswered(&e),
    }
}

/// `hilrig start`.
pub fn start(args: StartArgs) -> i32 {
    let Some(timeout) = timeout(args.timeout) else {
        return exit::CONFIG;
    };
    match hilrig_plant::request(&args.rig, ControlCommand::Start, timeout) {
        Ok(answer) => answered(&args.rig, &answer),
        Err(e) => unanswered(&e),
    }
}

/// `hilrig set KEY=VALUE …`: every setting checked before the first is sent, then one request
/// each; the first refusal ends it.
pub fn set(args: SetArgs) -> i32 {
    let Some(timeout) = timeout(args.timeout) else {
        return exit::CONFIG;
    };
    let mut settings = Vec::with_capacity(args.settings.len());
    for text in &args.settings {
        match setting(text) {
            Ok(s) => settings.push(s),
            Err(why) => {
                eprintln!("hilrig: '{}': {why}", hilrig_config::quote::cut(text));
                return exit::CONFIG;
            }
        }
    }
    for (parameter, value) in settings {
        let command = ControlCommand::Set(parameter, value);
        let code = match hilrig_plant::request(&args.rig, command, timeout) {
            Ok(answer) => answered(&args.rig, &answer),
            Err(e) => unanswered(&e),
        };
        if code != exit::OK {
            return code;
        }
    }
    exit::OK
}

/// One `KEY=VALUE`.
fn setting(text: &str) -> Result<(Parameter, f64), String> {
    let keys = || Parameter::ALL.map(|(_, n)| n).join(", ");
    let Some((key, value)) = text.split_once('=') else {
        return Err(format!("write KEY=VALUE ({})", keys()));
    };
    let key = key.trim();
    let parameter = Parameter::named(key).ok_or_else(|| match hilrig_plan::why_fixed(key) {
        Some(why) => format!("cannot change while the rig runs: {why}"),
        None => format!("no run-time parameter of that name ({})", keys()),
    })?;
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| "the value is not a number".to_string())?;
    if !value.is_finite() {
        return Err("the value is not a number".to_string());
    }
    Ok((parameter, value))
}

/// `--timeout`, if it is a positive number of seconds.
fn timeout(timeout_s: f64) -> Option<Duration> {
    if timeout_s.is_finite() && timeout_s > 0.0 && timeout_s < 1e9 {
        Some(Duration::from_secs_f64(timeout_s))
    } else {
        eprintln!("hilrig: --timeout must be a positive number of seconds");
        None
    }
}

/// Prints the plant's answer; the exit code.
fn answered(rig: &str, answer: &hilrig_plant::ControlAnswer) -> i32 {
    if answer.accepted {
        println!("hilrig: rig '{rig}': {}", answer.message);
        exit::OK
    } else {
        eprintln!("hilrig: rig '{rig}': refused: {}", answer.message);
        exit::FAULT
    }
}

/// Prints why no answer came; the exit code.
fn unanswered(e: &ControlError) -> i32 {
    eprintln!("hilrig: {e}");
    match e {
        ControlError::NoPlant(_) | ControlError::Setup(_) => exit::CONFIG,
        ControlError::NoAnswer { .. } | ControlError::Ipc(_) => exit::INTERNAL,
    }
}

/// The control service could not take the e-stop (`why`): sends the e-stop signal to the plant
/// its pid record names and waits up to `timeout` for it to end its run and exit.
fn estop_by_signal(rig: &str, why: &ControlError, timeout: Duration) -> i32 {
    let plant = match hilrig_runtime::pid_record::read(rig) {
        Ok(Some(plant)) => plant,
        Ok(None) => return unanswered(why),
        Err(e) => {
            eprintln!("hilrig: {why}; and no pid record to fall back on: {e}");
            return exit::CONFIG;
        }
    };
    eprintln!(
        "hilrig: rig '{rig}': {why}: sending the e-stop as {} to its plant (pid {}, from its pid \
         record)",
        shutdown::ESTOP_SIGNAL_NAME,
        plant.pid
    );
    let sent = Instant::now();
    match plant.signal(shutdown::ESTOP_SIGNAL) {
        Ok(true) => waited_for_exit(rig, plant, sent, timeout),
        Ok(false) => {
            eprintln!(
                "hilrig: rig '{rig}': its plant (pid {}) exited before the signal",
                plant.pid
            );
            exit::CONFIG
        }
        Err(e) => {
            eprintln!(
                "hilrig: rig '{rig}': cannot signal its plant (pid {}): {e}",
                plant.pid
            );
            exit::INTERNAL
        }
    }
}

/// After the e-stop signal: the plant's answer is its exit (torque-off, its terminal state to
/// every unit, its report), within `timeout`.
fn waited_for_exit(rig: &str, plant: Plant, sent: Instant, timeout: Duration) -> i32 {
    while plant.runs() {
        if sent.elapsed() > timeout {
            eprintln!(
                "hilrig: rig '{rig}': its plant (pid {}) took the signal but had not exited \
                 {:.1} s later",
                plant.pid,
                timeout.as_secs_f64()
            );
            return exit::INTERNAL;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    println!(
        "hilrig: rig '{rig}': e-stop sent by signal; the plant (pid {}) exited {:.3} s later",
        plant.pid,
        sent.elapsed().as_secs_f64()
    );
    exit::OK
}
