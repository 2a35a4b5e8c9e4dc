//! Signals and crashes: children stop promptly and safely; a crashed run needs no cleanup.

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use std::time::{Duration, Instant};

/// Waits until `path` contains `needle` (a child's log line), or panics after `timeout`.
fn stop_with(signal: i32, name: &str) {
    let sb = Sandbox::new(name);
    let config = sb.write(
        "car.toml",
        &car_config("realtime", "builtin:hilrig-default", 120.0),
    );
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "out"]);
    wait_for_line(
        &sb.dir.join("out/plant.log"),
        "running",
        Duration::from_secs(30),
    );
    std::thread::sleep(Duration::from_millis(500));
    let pid = child.id() as i32;
    let sent = Instant::now();
    // SAFETY: signalling our own child.
    unsafe { libc::kill(pid, signal) };
    let out = wait_output(child, Duration::from_secs(20), "hilrig run");
    let took = sent.elapsed();
    eprintln!("{name}: hilrig run and all children gone {took:?} after the signal");
    assert_eq!(
        out.status.code(),
        Some(3),
        "aborted runs exit 3: {}",
        describe(&out)
    );
    assert!(took < Duration::from_secs(5), "took {took:?} to stop");
    assert!(
        live_pids_with(sb.dir.to_str().unwrap()).is_empty(),
        "children still alive"
    );

    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "aborted", "{summary:#}");
    // Each unit was told the rig stopped and brought its stand to its safe state itself.
    for unit in ["front", "rear"] {
        let log = std::fs::read_to_string(sb.dir.join(format!("out/dyno-{unit}.log"))).unwrap();
        assert!(log.contains("safe state"), "dyno {unit} log:\n{log}");
    }
    // The recording was finished properly (it has a summary section and reads to the end).
    let messages = mcap_messages(&sb.dir.join("out/run.mcap"));
    assert!(messages.iter().any(|(t, _, _)| t == topic::RIG_STATUS));
    sb.assert_no_ipc_leftovers();
}

#[test]
fn sigterm_stops_every_child_safely() {
    stop_with(libc::SIGTERM, "sigterm");
}

#[test]
fn sigint_stops_every_child_safely() {
    stop_with(libc::SIGINT, "sigint");
}

#[test]
fn a_run_after_a_sigkilled_run_works_without_cleanup() {
    let sb = Sandbox::new("sigkill");
    let config = sb.write(
        "car.toml",
        &car_config("realtime", "builtin:hilrig-default", 120.0),
    );
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "crashed"]);
    wait_for_line(
        &sb.dir.join("crashed/plant.log"),
        "running",
        Duration::from_secs(30),
    );
    std::thread::sleep(Duration::from_millis(300));
    // Kill everything at once, as a power cut or an OOM killer would: no process gets to clean up.
    let mut pids = live_pids_with(sb.dir.to_str().unwrap());
    pids.push(child.id());
    for pid in &pids {
        // SAFETY: signalling processes this test started.
        unsafe { libc::kill(*pid as i32, libc::SIGKILL) };
    }
    let _ = wait_output(child, Duration::from_secs(10), "killed hilrig run");
    let start = Instant::now();
    while !live_pids_with(sb.dir.to_str().unwrap()).is_empty()
        && start.elapsed() < Duration::from_secs(5)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(
        !sb.ipc_leftovers().is_empty(),
        "a SIGKILLed rig leaves its shared memory (else this test proves nothing)"
    );

    // Same rig, same prefix, straight away: it must just work, and clean up after both runs.
    let short = sb.write(
        "short.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let out = sb.run(
        &["run", short.to_str().unwrap(), "--out", "again"],
        Duration::from_secs(60),
    );
    assert!(out.status.success(), "{}", describe(&out));
    assert_eq!(
        read_json(&sb.dir.join("again/summary.json"))["outcome"],
        "completed"
    );
    sb.assert_no_ipc_leftovers();
}

/// The unit-side watchdog, seen from outside: freeze the plant (SIGSTOP) in a realtime run;
/// each unit must notice within its `watchdog_s` budget (0.1 s), bring its stand to its safe
/// state by itself and say so; when the plant resumes it finds the units gone and faults.
#[test]
fn units_reach_their_safe_state_when_the_plant_freezes() {
    let sb = Sandbox::new("watchdog");
    let config = sb.write(
        "car.toml",
        &car_config("realtime", "builtin:hilrig-default", 60.0),
    );
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "out"]);
    wait_for_line(
        &sb.dir.join("out/plant.log"),
        "running",
        Duration::from_secs(30),
    );
    std::thread::sleep(Duration::from_millis(500));
    let plant = live_pids_with(sb.dir.to_str().unwrap())
        .into_iter()
        .find(|pid| {
            std::fs::read(format!("/proc/{pid}/cmdline"))
                .is_ok_and(|c| String::from_utf8_lossy(&c).split('\0').nth(1) == Some("plant"))
        })
        .expect("plant process");
    // SAFETY: signalling a process this test started.
    unsafe { libc::kill(plant as i32, libc::SIGSTOP) };
    for unit in ["front", "rear"] {
        wait_for_line(
            &sb.dir.join(format!("out/dyno-{unit}.log")),
            "watchdog",
            Duration::from_secs(10),
        );
    }
    // SAFETY: as above.
    unsafe { libc::kill(plant as i32, libc::SIGCONT) };
    let out = wait_output(child, Duration::from_secs(30), "hilrig run");
    assert_eq!(
        out.status.code(),
        Some(1),
        "a run whose units left is a fault: {}",
        describe(&out)
    );
    for unit in ["front", "rear"] {
        let log = std::fs::read_to_string(sb.dir.join(format!("out/dyno-{unit}.log"))).unwrap();
        // "watchdog: no fresh command for 0.1xx s (budget 0.100 s); stand brought to its safe state …"
        let line = log
            .lines()
            .find(|l| l.contains("watchdog:"))
            .expect("watchdog line");
        let seconds: f64 = line
            .split("no fresh command for ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("cannot read the time from: {line}"));
        eprintln!("watchdog {unit}: fired after {seconds} s without a command (budget 0.1 s)");
        assert!(seconds >= 0.1, "fired before its budget: {line}");
        assert!(seconds < 0.3, "fired far after its budget: {line}");
        assert!(line.contains("safe state"), "{line}");
    }
    let summary = read_json(&sb.dir.join("out/summary.json"));
    assert_eq!(summary["outcome"], "fault", "{summary:#}");
    // The plant, thawed, reads the units' last answers and stops the rig on their status at
    // once, naming why, instead of waiting out its staleness budget.
    let faults = summary["faults"].as_array().unwrap();
    assert!(
        faults.iter().any(|f| f
            .as_str()
            .unwrap()
            .contains("left the rig (watchdog, safe state)")),
        "{summary:#}"
    );
    sb.assert_no_ipc_leftovers();
}
