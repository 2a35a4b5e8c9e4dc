//! Verdicts that say what happened: a killed plant's summary holds the ticks its recording
//! holds and names the plant; a killed logger is named as dead, with its signal; lockstep units
//! find a dead plant within their watchdog; `--no-log` names no recording; a dyno started from
//! a script outlives the script.

use crate::harness::*;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// A lockstep car long enough to kill a process in the middle of it.
fn long_car() -> String {
    car_config("lockstep", "builtin:hilrig-default", 190.0)
}

/// Starts `hilrig run` on `config` into `out/`, waits until its plant runs and has ticked for
/// `after`: the launcher.
fn start_run(sb: &Sandbox, config: &str, after: Duration) -> std::process::Child {
    let path = sb.write("car.toml", config);
    let run = sb.spawn_logged(&["run", path.to_str().unwrap(), "--out", "out"], "run.log");
    let plant_log = sb.dir.join("out/plant.log");
    wait_for_line(&plant_log, "running at tick 0", Duration::from_secs(60));
    std::thread::sleep(after);
    run
}

/// The last `/plant/state` message of a recording.
fn last_state(mcap: &Path) -> serde_json::Value {
    let messages = mcap_messages(mcap);
    topic_json(&messages, "/plant/state")
        .pop()
        .expect("the recording holds states")
}

/// SIGKILL to the plant mid-run: `summary.json` takes ticks and time from the recording (every
/// tick it holds), names the plant as the first fault at that tick, and each lockstep unit
/// reaches its safe state within its watchdog (0.1 s), told by the plant's dead node.
#[test]
fn a_killed_plant_leaves_its_recorded_ticks_and_is_named() {
    let sb = Sandbox::new("dead-plant");
    let run = start_run(&sb, &long_car(), Duration::from_millis(1500));
    let plant = role_pid(&sb, "plant", None);
    // SAFETY: signalling a process this test started (through the launcher).
    unsafe { libc::kill(plant as i32, libc::SIGKILL) };
    let out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));

    let summary = read_json(&sb.dir.join("out/summary.json"));
    let last = last_state(&sb.dir.join("out/run.mcap"));
    let ticks = last["tick"].as_u64().unwrap() + 1;
    eprintln!(
        "plant killed after {ticks} recorded ticks; summary: ticks {}, first fault {}",
        summary["ticks"], summary["first_fault"]
    );
    assert!(
        ticks > 100,
        "the plant ran before it was killed: {summary:#}"
    );
    assert_eq!(summary["ticks"].as_u64(), Some(ticks), "{summary:#}");
    assert_eq!(summary["sim_time_s"], last["time_s"], "{summary:#}");
    assert_eq!(summary["outcome"], "fault");
    let first = &summary["first_fault"];
    assert_eq!(first["tick"].as_u64(), Some(ticks), "{summary:#}");
    assert_eq!(first["time_s"], last["time_s"], "{summary:#}");
    assert!(
        first["reason"]
            .as_str()
            .unwrap()
            .starts_with("plant exited (killed by signal 9)"),
        "the plant is named as the one that died: {summary:#}"
    );
    assert!(
        summary["transitions"]
            .as_array()
            .unwrap()
            .iter()
            .any(|t| t["state"] == "running"),
        "the recorded transitions: {summary:#}"
    );
    for unit in ["front", "rear"] {
        let report = read_json(&sb.dir.join(format!("out/dyno-{unit}.json")));
        let message = report["message"].as_str().unwrap();
        let safe_after_s = seconds_after(message, "safe state reached ");
        eprintln!("unit {unit}: safe state {safe_after_s:.3} s after the plant's last command");
        assert!(
            message.contains(&format!("the plant (pid {plant}) is gone")),
            "{message}"
        );
        assert_eq!(report["exit_code"], 1, "{report:#}");
        // Budget 0.1 s; the margin is a loaded 2-core CI machine's (without the plant's node
        // the unit would wait 3.0 s, `lockstep_timeout_s + 1`).
        assert!(
            (0.1..0.6).contains(&safe_after_s),
            "unit {unit} safe after {safe_after_s} s: {message}"
        );
    }
    sb.assert_no_ipc_leftovers();
}

/// The number of seconds that follows `before` in `text` (`… reached 0.104 s after …`).
fn seconds_after(text: &str, before: &str) -> f64 {
    let rest = &text[text.find(before).unwrap_or_else(|| panic!("{text}")) + before.len()..];
    rest.split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no number after '{before}' in {text}"))
}

/// SIGKILL to the logger of a lockstep run: the plant names it gone (not "fell behind"), the
/// launcher's line says it was killed by signal 9, and no fault line lacks its cause.
#[test]
fn a_killed_logger_is_named_dead() {
    let sb = Sandbox::new("dead-logger");
    let run = start_run(&sb, &long_car(), Duration::from_millis(500));
    let logger = role_pid(&sb, "log", None);
    // SAFETY: signalling a process this test started (through the launcher).
    unsafe { libc::kill(logger as i32, libc::SIGKILL) };
    let out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert_eq!(out.status.code(), Some(1), "{}", describe(&out));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    let reason = summary["first_fault"]["reason"].as_str().unwrap();
    assert!(
        reason.starts_with(&format!("the logger (pid {logger}) is gone")),
        "{summary:#}"
    );
    let faults: Vec<&str> = summary["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert!(
        faults.contains(&"logger exited (killed by signal 9)"),
        "{faults:#?}"
    );
    for f in &faults {
        assert!(
            !f.trim_end().ends_with(':'),
            "a fault line without its cause: {f}"
        );
    }
    let printed = std::fs::read_to_string(sb.dir.join("run.log")).unwrap();
    assert!(
        printed.contains("FAULT: logger exited (killed by signal 9)"),
        "{printed}"
    );
    sb.assert_no_ipc_leftovers();
}

/// `--no-log` names no recording, not even an earlier run's file left in the folder.
#[test]
fn a_run_without_a_logger_names_no_recording() {
    let sb = Sandbox::new("no-log");
    std::fs::create_dir_all(sb.dir.join("out")).unwrap();
    sb.write("out/run.mcap", "an earlier run's recording");
    let path = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let out = sb.run(
        &["run", path.to_str().unwrap(), "--out", "out", "--no-log"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stdout.contains("run.mcap"), "{stdout}");
    assert!(stdout.contains("  recording: none\n"), "{stdout}");
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert!(summary["mcap"].is_null(), "{summary:#}");
    sb.assert_no_ipc_leftovers();
}

/// A dyno started from a script runs on when the script's shell ends (only `hilrig run` ties
/// its children to itself).
#[test]
fn a_dyno_started_from_a_script_outlives_it() {
    let sb = Sandbox::new("dyno-orphan");
    let path = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let script = format!(
        "'{}' dyno '{}' --unit front --start-timeout 20 > dyno.log 2>&1 & echo $!",
        hilrig_exe().display(),
        path.display()
    );
    let shell = Command::new("sh")
        .args(["-c", &script])
        .current_dir(&sb.dir)
        .env("HILRIG_IPC_PREFIX", &sb.prefix)
        .output()
        .unwrap();
    let pid: i32 = String::from_utf8_lossy(&shell.stdout)
        .trim()
        .parse()
        .unwrap();
    wait_for_line(
        &sb.dir.join("dyno.log"),
        "ready (pid",
        Duration::from_secs(20),
    );
    std::thread::sleep(Duration::from_millis(500));
    // SAFETY: kill(pid, 0) only asks whether the process exists.
    let alive = unsafe { libc::kill(pid, 0) } == 0;
    let log = std::fs::read_to_string(sb.dir.join("dyno.log")).unwrap_or_default();
    // SAFETY: signalling the process this test started.
    unsafe { libc::kill(pid, libc::SIGTERM) };
    // Not this test's child: gone once no live process has its pid (a zombie waits for init).
    let start = Instant::now();
    while live_pids_with(sb.dir.to_str().unwrap()).contains(&(pid as u32))
        && start.elapsed() < Duration::from_secs(10)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        alive,
        "the dyno ended with the shell that started it:\n{log}"
    );
    sb.assert_no_ipc_leftovers();
}
