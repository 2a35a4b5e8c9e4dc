//! The README's exit-code table, run: one table of cases ([`CASES`]), each a real `hilrig`
//! command in its own sandbox with what runs beside it and what is done to it, and the exit
//! code it must end with. Every case names the README row it stands for, and the row must say
//! the same code.
//!
//! To add a case: one more [`Case`] in [`CASES`] (and its row in the README's table, "Exit
//! codes"). Arguments may say `CONFIG` (the sandbox's short car, rig `awd-car`) and `OTHER` (the
//! same rig with another config hash).

use crate::harness::*;
use std::process::Child;
use std::time::{Duration, Instant};

/// One case of the table.
struct Case {
    /// The README row it stands for: the text of its first cell, exactly.
    readme: &'static str,
    /// The command line after `hilrig`.
    args: &'static [&'static str],
    /// What runs before it starts.
    beside: Beside,
    /// What is done to it once it runs.
    then: Then,
    /// The exit code it must end with.
    code: i32,
}

/// What runs beside the command, started before it (and stopped after it).
#[derive(Clone, Copy)]
enum Beside {
    Nothing,
    /// `hilrig plant CONFIG`, waiting for its units' hellos.
    Plant,
    /// That plant, and unit `front`'s dyno, which has said hello.
    PlantAndFront,
}

/// What is done to the command while it runs.
#[derive(Clone, Copy)]
enum Then {
    /// Nothing: it ends by itself.
    Wait,
    /// `signal` once `line` is in its output.
    SignalAfterLine(&'static str, i32),
    /// `signal` after this long.
    SignalAfter(Duration, i32),
}

const SIGINT: i32 = libc::SIGINT;
const SIGTERM: i32 = libc::SIGTERM;

/// The table. Short scenarios only: each case ends within seconds.
const CASES: &[Case] = &[
    Case {
        readme: "`hilrig check` of a valid config",
        args: &["check", "CONFIG"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 0,
    },
    Case {
        readme: "a config that does not load (any command)",
        args: &["check", "missing.toml"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 2,
    },
    Case {
        readme: "a config that does not load (any command)",
        args: &["plant", "missing.toml"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 2,
    },
    Case {
        readme: "`hilrig dyno` refused at the handshake (another config or schema)",
        args: &["dyno", "OTHER", "--unit", "front", "--start-timeout", "15"],
        beside: Beside::Plant,
        then: Then::Wait,
        code: 1,
    },
    Case {
        readme: "`hilrig dyno` refused at the handshake (another config or schema)",
        args: &[
            "dyno",
            "CONFIG",
            "--unit",
            "front",
            "--inject",
            "schema@0",
            "--start-timeout",
            "15",
        ],
        beside: Beside::Plant,
        then: Then::Wait,
        code: 1,
    },
    Case {
        readme: "`hilrig run` of a rig that completes",
        args: &["run", "CONFIG", "--out", "out", "--no-log"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 0,
    },
    Case {
        readme: "`hilrig plant`: a unit refused at the handshake, or no hello within `--hello-timeout`",
        args: &["plant", "CONFIG", "--hello-timeout", "2"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 1,
    },
    Case {
        readme: "a second `hilrig plant` for a running rig",
        args: &["plant", "CONFIG", "--hello-timeout", "5"],
        beside: Beside::PlantAndFront,
        then: Then::Wait,
        code: 1,
    },
    Case {
        readme: "a second `hilrig dyno` for a unit that runs",
        args: &["dyno", "CONFIG", "--unit", "front", "--start-timeout", "5"],
        beside: Beside::PlantAndFront,
        then: Then::Wait,
        code: 1,
    },
    Case {
        readme: "`hilrig plant` waiting for its units, SIGTERM or SIGINT",
        args: &["plant", "CONFIG", "--hello-timeout", "20"],
        beside: Beside::Nothing,
        then: Then::SignalAfterLine("waiting for every unit's hello", SIGTERM),
        code: 3,
    },
    Case {
        readme: "`hilrig plant` waiting for its units, SIGTERM or SIGINT",
        args: &["plant", "CONFIG", "--hello-timeout", "20"],
        beside: Beside::Nothing,
        then: Then::SignalAfterLine("waiting for every unit's hello", SIGINT),
        code: 3,
    },
    Case {
        readme: "`hilrig log`, SIGINT or SIGTERM (waiting for its rig or recording it)",
        args: &["log", "--rig", "awd-car", "--attach-timeout", "20"],
        beside: Beside::Nothing,
        then: Then::SignalAfterLine("waiting up to 20 s for rig 'awd-car'", SIGINT),
        code: 3,
    },
    Case {
        readme: "`hilrig log`, SIGINT or SIGTERM (waiting for its rig or recording it)",
        args: &["log", "--rig", "awd-car", "--attach-timeout", "20"],
        beside: Beside::Plant,
        then: Then::SignalAfter(Duration::from_millis(1500), SIGTERM),
        code: 3,
    },
    Case {
        readme: "`hilrig stop` or `hilrig start`: no plant runs that rig",
        args: &["stop", "--rig", "awd-car"],
        beside: Beside::Nothing,
        then: Then::Wait,
        code: 2,
    },
];

/// Every case ends with its code, and the README's table says that code for its row.
#[test]
fn every_case_of_the_readme_table_exits_with_its_code() {
    let readme = include_str!("../../README.md");
    let mut wrong = Vec::new();
    for (i, case) in CASES.iter().enumerate() {
        let row = format!("| {} | {} |", case.readme, case.code);
        if !readme.lines().any(|l| l.trim() == row) {
            wrong.push(format!("case {i}: the README has no row `{row}`"));
        }
        let (code, output) = run_case(i, case);
        eprintln!(
            "exit code case {i}: hilrig {}: {code:?}",
            case.args.join(" ")
        );
        if code != Some(case.code) {
            wrong.push(format!(
                "case {i} ({}): hilrig {} exited {code:?}, not {}\n{output}",
                case.readme,
                case.args.join(" "),
                case.code
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n\n"));
}

/// Runs `case` in its own sandbox: its exit code and its output (for a failure message).
fn run_case(i: usize, case: &Case) -> (Option<i32>, String) {
    let sb = Sandbox::new(&format!("exit-{i}"));
    let config = car_config("lockstep", "builtin:accel-brake", 1.0);
    let car = sb.write("car.toml", &config);
    let other = sb.write(
        "other.toml",
        &config.replace("mass_kg = 1850.0", "mass_kg = 1900.0"),
    );
    let args: Vec<&str> = case
        .args
        .iter()
        .map(|&a| match a {
            "CONFIG" => car.to_str().unwrap(),
            "OTHER" => other.to_str().unwrap(),
            a => a,
        })
        .collect();
    let car = car.to_str().unwrap();
    let beside = start_beside(&sb, case.beside, car);
    let child = sb.spawn_logged(&args, "case.log");
    let code = finish(&sb, child, case.then);
    for mut c in beside {
        // SAFETY: signalling processes this test started.
        unsafe { libc::kill(c.id() as i32, libc::SIGTERM) };
        let _ = c.wait();
    }
    let output = std::fs::read_to_string(sb.dir.join("case.log")).unwrap_or_default();
    sb.assert_no_ipc_leftovers();
    (code, output)
}

/// Starts what runs beside a case, and waits until it is ready.
fn start_beside(sb: &Sandbox, beside: Beside, car: &str) -> Vec<Child> {
    let mut started = Vec::new();
    if matches!(beside, Beside::Plant | Beside::PlantAndFront) {
        started.push(sb.spawn_logged(&["plant", car, "--hello-timeout", "30"], "plant.log"));
        let log = sb.dir.join("plant.log");
        wait_for_line(
            &log,
            "waiting for every unit's hello",
            Duration::from_secs(20),
        );
    }
    if matches!(beside, Beside::PlantAndFront) {
        let args = ["dyno", car, "--unit", "front", "--start-timeout", "30"];
        started.push(sb.spawn_logged(&args, "front.log"));
        let log = sb.dir.join("front.log");
        wait_for_line(&log, "ready (pid", Duration::from_secs(20));
    }
    started
}

/// Does `then` to the case's process and waits for it (60 s at most): its exit code.
fn finish(sb: &Sandbox, mut child: Child, then: Then) -> Option<i32> {
    let signal = match then {
        Then::Wait => None,
        Then::SignalAfterLine(line, signal) => {
            wait_for_line(&sb.dir.join("case.log"), line, Duration::from_secs(20));
            Some(signal)
        }
        Then::SignalAfter(delay, signal) => {
            std::thread::sleep(delay);
            Some(signal)
        }
    };
    if let Some(signal) = signal {
        // SAFETY: signalling a process this test started.
        unsafe { libc::kill(child.id() as i32, signal) };
    }
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// A dyno that meets a rig service another hilrig version made (its hello service with another
/// message type, as a plant of an older schema leaves it) is refused like a hello of another
/// schema: exit 1 with the reason, not an internal error. The other version is played by
/// [`foreign_schema_service`] in a process of its own.
#[test]
fn a_dyno_meeting_another_schema_is_refused_with_exit_1() {
    let sb = Sandbox::new("exit-foreign-schema");
    let config = sb.write(
        "rig.toml",
        &car_config("lockstep", "builtin:hilrig-default", 1.0),
    );
    let mut foreign = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "exit_codes::foreign_schema_service",
            "--exact",
            "--ignored",
            "--nocapture",
        ])
        .env("HILRIG_IPC_PREFIX", &sb.prefix)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start the foreign-schema process");
    let mut said = String::new();
    let mut out = std::io::BufReader::new(foreign.stdout.take().unwrap());
    while !said.contains("FOREIGN READY") {
        let mut line = String::new();
        let n = std::io::BufRead::read_line(&mut out, &mut line).unwrap();
        assert!(n > 0, "the foreign-schema process ended: {said}");
        said.push_str(&line);
    }
    let dyno = sb.run(
        &["dyno", config.to_str().unwrap(), "--unit", "rear"],
        Duration::from_secs(30),
    );
    drop(foreign.stdin.take());
    assert!(foreign.wait().unwrap().success());
    assert_eq!(dyno.status.code(), Some(1), "{}", describe(&dyno));
    let err = String::from_utf8_lossy(&dyno.stderr);
    assert!(
        err.contains("hilrig/awd-car/unit/rear/hello") && err.contains("another hilrig version"),
        "{err}"
    );
    sb.assert_no_ipc_leftovers();
}

/// The other hilrig version of [`a_dyno_meeting_another_schema_is_refused_with_exit_1`]: makes
/// unit `rear`'s hello service of rig `awd-car` with a message type that is not `UnitHello`,
/// says so, and holds it until its stdin closes (ignored in a plain run: the test starts it).
#[test]
#[ignore = "the other hilrig version of a test: started by it"]
fn foreign_schema_service() {
    let node = hilrig_runtime::node::create("foreign-schema").unwrap();
    let name: iceoryx2::prelude::ServiceName = "hilrig/awd-car/unit/rear/hello".try_into().unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<[u64; 3]>()
        .open_or_create()
        .unwrap();
    println!("FOREIGN READY");
    let mut rest = Vec::new();
    let _ = std::io::Read::read_to_end(&mut std::io::stdin(), &mut rest);
    drop(service);
    drop(node);
    hilrig_runtime::node::remove_idle_domain().unwrap();
}
