//! The fault-injection suite: each fault with real processes over iceoryx2, checked from the
//! outside — exit codes, `summary.json`, each process's log, and the recording.
//!
//! Realtime cases use a staleness budget of 200 ticks (0.2 s at 1 kHz): wide enough that a
//! loaded CI machine does not lose a healthy unit, narrow enough to keep the cases short.

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use std::time::Duration;

/// RigState wire values in the recording.
const STOPPING: u64 = 3;
const FAULT: u64 = 5;

/// The car in realtime with a staleness budget of `stale_ticks`.
fn realtime_car(stale_ticks: u64, duration_s: f64) -> String {
    car_config("realtime", "builtin:hilrig-default", duration_s).replace(
        &format!("stale_feedback_ticks = {TEST_STALE_TICKS}"),
        &format!("stale_feedback_ticks = {stale_ticks}"),
    )
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: signalling a process this test started.
    unsafe { libc::kill(pid as i32, sig) };
}

fn ticks_of(messages: &[serde_json::Value], field: &str) -> Vec<u64> {
    messages
        .iter()
        .map(|m| m[field].as_u64().unwrap())
        .collect()
}

/// A dyno killed at a random tick: the plant notices within its staleness budget, brings the
/// other unit to a controlled stop, ends `fault` naming the unit, the recording holds every
/// tick, and the next run needs no cleanup.
#[test]
fn a_dyno_killed_at_a_random_tick_stops_the_rig_under_control() {
    let sb = Sandbox::new("kill-dyno");
    let config = sb.write("car.toml", &realtime_car(200, 20.0));
    for seed in [3u64, 17, 29] {
        // A pseudo-random moment 6 to 8 s into the cycle (it starts moving at 5 s).
        let delay_ms = 6000 + (seed * 7919) % 2000;
        let out_dir = format!("out-{seed}");
        let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", &out_dir]);
        let out = sb.dir.join(&out_dir);
        wait_for_line(&out.join("plant.log"), "running", Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(delay_ms));
        signal(role_pid(&sb, "dyno", Some("front")), libc::SIGKILL);
        let result = wait_output(child, Duration::from_secs(60), "hilrig run");
        assert_eq!(result.status.code(), Some(1), "{}", describe(&result));

        let summary = read_json(&out.join("summary.json"));
        assert_eq!(summary["outcome"], "fault", "{summary:#}");
        let first = &summary["first_fault"];
        let reason = first["reason"].as_str().unwrap();
        assert!(
            reason.contains("unit 'front' did not answer"),
            "the fault names the unit: {summary:#}"
        );
        assert_eq!(first["reaction"], "controlled_stop", "{summary:#}");
        let states: Vec<&str> = summary["transitions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["state"].as_str().unwrap())
            .collect();
        assert_eq!(
            states,
            ["idle", "armed", "running", "stopping", "fault"],
            "{summary:#}"
        );
        assert_eq!(summary["timing"]["hot_path_allocations"], 0, "{summary:#}");

        let messages = mcap_messages(&out.join("run.mcap"));
        // Detected within the budget: the fault tick is at most budget + 1 ticks after the
        // tick whose command the unit last answered.
        let fault_tick = first["tick"].as_u64().unwrap();
        let front = topic_json(&messages, &topic::axle_feedback("front"));
        let last_echo = *ticks_of(&front, "tick_echo").iter().max().unwrap();
        let detected_after = fault_tick - last_echo;
        eprintln!(
            "seed {seed}: killed after {delay_ms} ms; last answer to tick {last_echo}, fault at \
             tick {fault_tick} ({detected_after} ticks later, budget 200)"
        );
        // Ticks the plant itself overran (a loaded machine) do not count against the unit;
        // the reason says how many there were.
        let overran: u64 = reason
            .split(", besides ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .map_or(0, |n| n.parse().unwrap());
        assert!(
            detected_after <= 200 + 2 + overran,
            "detected {detected_after} ticks after the last answer ({overran} overran)"
        );
        // The other unit: every command from the fault on asks for no torque, first in a
        // controlled stop, last in the terminal state.
        let rear = topic_json(&messages, &topic::axle_command("rear"));
        let after: Vec<&serde_json::Value> = rear
            .iter()
            .filter(|c| c["tick"].as_u64().unwrap() >= fault_tick)
            .collect();
        assert!(after.len() > 1, "commands after the fault");
        for c in &after {
            let state = c["rig_state"].as_u64().unwrap();
            assert!(state == STOPPING || state == FAULT, "{c}");
            assert_eq!(c["pedal"].as_f64(), Some(0.0), "{c}");
            assert_eq!(c["regen"].as_f64(), Some(0.0), "{c}");
        }
        assert_eq!(after.last().unwrap()["rig_state"].as_u64(), Some(FAULT));
        assert!(
            summary["final_speed_kmh"].as_f64().unwrap() < 1.0,
            "the controlled stop ends at standstill: {summary:#}"
        );
        // Every tick is in the recording, up to and past the fault.
        let ticks = ticks_of(&topic_json(&messages, topic::PLANT_STATE), "tick");
        assert_eq!(ticks.first(), Some(&0));
        assert!(
            ticks.windows(2).all(|w| w[1] == w[0] + 1),
            "a gap in the ticks"
        );
        assert!(*ticks.last().unwrap() + 1 >= fault_tick);
        assert_eq!(summary["logger"]["samples_lost"], 0, "{summary:#}");
        let events = topic_json(&messages, topic::RIG_EVENTS);
        assert!(
            events
                .iter()
                .any(|e| e["kind"] == 4 && e["unit_index"] == 0),
            "the loss is recorded: {events:?}"
        );
        let rear_log = std::fs::read_to_string(out.join("dyno-rear.log")).unwrap();
        assert!(rear_log.contains("stand in safe state"), "{rear_log}");
    }
    // The next run starts without any cleanup.
    let again = sb.run_ok(
        "short.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
        Duration::from_secs(60),
    );
    assert_eq!(again["outcome"], "completed");
    sb.assert_no_ipc_leftovers();
}

/// The plant killed: each unit's own watchdog brings its stand to its safe state, measured on
/// the unit's own clock, and says so.
#[test]
fn a_killed_plant_leaves_every_stand_safe_within_its_watchdog() {
    let sb = Sandbox::new("kill-plant");
    let config = sb.write("car.toml", &realtime_car(200, 60.0));
    let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", "out"]);
    let out = sb.dir.join("out");
    wait_for_line(&out.join("plant.log"), "running", Duration::from_secs(30));
    std::thread::sleep(Duration::from_millis(700));
    signal(role_pid(&sb, "plant", None), libc::SIGKILL);
    let result = wait_output(child, Duration::from_secs(30), "hilrig run");
    assert_eq!(result.status.code(), Some(1), "{}", describe(&result));
    for unit in ["front", "rear"] {
        let log = std::fs::read_to_string(out.join(format!("dyno-{unit}.log"))).unwrap();
        let line = log
            .lines()
            .find(|l| l.contains("watchdog:"))
            .unwrap_or_else(|| panic!("no watchdog line in {log}"));
        let number_after = |text: &str| -> f64 {
            line.split(text)
                .nth(1)
                .and_then(|rest| rest.split(' ').next())
                .and_then(|n| n.parse().ok())
                .unwrap_or_else(|| panic!("no number after '{text}' in: {line}"))
        };
        let fired_s = number_after("no fresh command for ");
        let budget_s = number_after("(budget ");
        let safe_s = number_after("safe state reached ");
        eprintln!(
            "{unit}: watchdog fired {fired_s} s after the last command (budget {budget_s} s), \
             stand safe {safe_s} s after it"
        );
        assert!(fired_s >= budget_s, "fired before its budget: {line}");
        // Its wait is sliced to the budget's end: late only by the scheduler's wake-up.
        assert!(
            safe_s < budget_s + 0.4,
            "safe state far after the budget: {line}"
        );
        assert!(line.contains("torque request 0"), "{line}");
    }
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["outcome"], "fault");
    let dynos: Vec<i64> = summary["processes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["role"] == "dyno")
        .map(|p| p["exit_code"].as_i64().unwrap())
        .collect();
    assert_eq!(dynos, [1, 1], "a watchdog exit is a fault: {summary:#}");
    sb.assert_no_ipc_leftovers();
}

/// A unit frozen (SIGSTOP) for longer than the staleness budget faults the rig; a shorter
/// freeze is only counted late.
#[test]
fn a_frozen_dyno_faults_beyond_its_budget_and_is_counted_late_within_it() {
    let sb = Sandbox::new("stop-dyno");
    for (name, budget, freeze_ms, faults) in [("long", 200, 800, true), ("short", 1000, 200, false)]
    {
        let config = sb.write(&format!("{name}.toml"), &realtime_car(budget, 3.0));
        let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", name]);
        let out = sb.dir.join(name);
        wait_for_line(&out.join("plant.log"), "running", Duration::from_secs(30));
        std::thread::sleep(Duration::from_millis(1000));
        let front = role_pid(&sb, "dyno", Some("front"));
        signal(front, libc::SIGSTOP);
        std::thread::sleep(Duration::from_millis(freeze_ms));
        signal(front, libc::SIGCONT);
        let result = wait_output(child, Duration::from_secs(60), "hilrig run");
        let summary = read_json(&out.join("summary.json"));
        let late = summary["units"][0]["late_feedback"].as_u64().unwrap();
        eprintln!("{name}: frozen {freeze_ms} ms, budget {budget} ticks: {late} late answers");
        if faults {
            assert_eq!(result.status.code(), Some(1), "{}", describe(&result));
            let reason = summary["first_fault"]["reason"].as_str().unwrap();
            assert!(
                reason.contains(&format!(
                    "unit 'front' did not answer for {} ticks (staleness budget {budget} ticks)",
                    budget + 1
                )),
                "{summary:#}"
            );
        } else {
            assert_eq!(result.status.code(), Some(0), "{}", describe(&result));
            assert!(summary["first_fault"].is_null(), "{summary:#}");
            // Frozen ≥ 200 ms at 1 kHz: at least that many answers were late.
            assert!(late >= 150, "{summary:#}");
            assert!(late <= budget, "{summary:#}");
        }
    }
    sb.assert_no_ipc_leftovers();
}

/// Implausible answers (NaN, ±∞, a torque beyond the unit's limit, an echo from the past) are
/// rejected, counted and recorded, fault the rig by default — and never reach the model.
#[test]
fn implausible_answers_are_rejected_and_never_integrated() {
    let sb = Sandbox::new("reject");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:hilrig-default", 20.0),
    );
    let rig = hilrig_config::load(config.to_str().unwrap()).unwrap();
    let torque_limit_nm = rig.units[0].torque_limit_nm;
    for (kind, counter, words) in [
        ("nan-torque", "non_finite", "shaft_torque_nm is NaN"),
        ("inf-torque", "non_finite", "shaft_torque_nm is inf"),
        ("neg-inf-speed", "non_finite", "shaft_speed_radps is -inf"),
        ("over-torque", "beyond_limit", "beyond its limit"),
        ("past-echo", "echo", "from the past"),
    ] {
        let out_dir = format!("out-{kind}");
        let inject = format!("front:{kind}@10000");
        let result = sb.run(
            &[
                "run",
                config.to_str().unwrap(),
                "--out",
                &out_dir,
                "--inject",
                &inject,
            ],
            Duration::from_secs(60),
        );
        assert_eq!(result.status.code(), Some(1), "{}", describe(&result));
        let out = sb.dir.join(&out_dir);
        let summary = read_json(&out.join("summary.json"));
        let first = &summary["first_fault"];
        assert!(
            first["reason"].as_str().unwrap().contains(words),
            "{kind}: {summary:#}"
        );
        // Answer to tick 10000 consumed at tick 10001.
        assert_eq!(first["tick"], 10001, "{kind}: {summary:#}");
        assert_eq!(
            summary["units"][0]["rejected"][counter], 1,
            "{kind}: {summary:#}"
        );
        // Rejecting, reacting and the controlled stop stay on the allocation-free path.
        assert_eq!(summary["timing"]["hot_path_allocations"], 0, "{summary:#}");
        let messages = mcap_messages(&out.join("run.mcap"));
        for axle in ["front", "rear"] {
            for c in topic_json(&messages, &topic::axle_command(axle)) {
                let used = c["shaft_torque_used_nm"].as_f64();
                assert!(
                    used.is_some_and(|t| t.abs() <= torque_limit_nm),
                    "{kind}: integrated {c}"
                );
            }
        }
        for s in topic_json(&messages, topic::PLANT_STATE) {
            assert!(s["speed_mps"].as_f64().is_some(), "{kind}: {s}");
        }
        let events = topic_json(&messages, topic::RIG_EVENTS);
        assert!(
            events.iter().any(|e| e["kind"] == 3 && e["tick"] == 10001),
            "{kind}: the rejection is recorded: {events:?}"
        );
        let speed_at_fault = topic_json(&messages, topic::PLANT_STATE)
            .iter()
            .find(|s| s["tick"] == 10001)
            .and_then(|s| s["speed_mps"].as_f64())
            .unwrap();
        assert!(speed_at_fault > 3.0, "the car was moving: {speed_at_fault}");
        // A run that rejected an answer and stopped under control replays bit for bit.
        let run = out.join("run.mcap");
        let replayed = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(60));
        assert_eq!(
            replayed.status.code(),
            Some(0),
            "{kind}: {}",
            describe(&replayed)
        );
    }

    // With `invalid_feedback = "reject"` the run goes on: each bad answer is refused and
    // counted, the plant keeps the last good one.
    let tolerant = sb.write(
        "tolerant.toml",
        &(car_config("lockstep", "builtin:hilrig-default", 12.0)
            + "\n[safety]\ninvalid_feedback = \"reject\"\n"),
    );
    let result = sb.run(
        &[
            "run",
            tolerant.to_str().unwrap(),
            "--out",
            "out-tolerant",
            "--inject",
            "front:over-torque@10000+20",
        ],
        Duration::from_secs(60),
    );
    assert_eq!(result.status.code(), Some(0), "{}", describe(&result));
    let summary = read_json(&sb.dir.join("out-tolerant/summary.json"));
    assert_eq!(summary["units"][0]["rejected"]["beyond_limit"], 20);
    assert!(summary["first_fault"].is_null(), "{summary:#}");
    // The last valid answer the plant kept using in their place is what it recorded.
    let run = sb.dir.join("out-tolerant/run.mcap");
    let replayed = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(replayed.status.code(), Some(0), "{}", describe(&replayed));
    sb.assert_no_ipc_leftovers();
}

/// `[[limit]]`: a warn level records a warning, a shutdown level held for its delay runs the
/// reaction, and both are in the recording between the samples around them.
#[test]
fn a_channel_beyond_its_shutdown_level_stops_the_rig() {
    let sb = Sandbox::new("limit");
    let config = sb.write(
        "car.toml",
        &(car_config("lockstep", "builtin:hilrig-default", 30.0)
            + "\n[[limit]]\nchannel = \"plant.speed_mps\"\nwarn_high = 4.0\nshutdown_high = 6.0\n\
               delay_s = 0.05\nreaction = \"controlled_stop\"\n"),
    );
    let result = sb.run(
        &["run", config.to_str().unwrap(), "--out", "out"],
        Duration::from_secs(60),
    );
    assert_eq!(result.status.code(), Some(1), "{}", describe(&result));
    let summary = read_json(&sb.dir.join("out/summary.json"));
    let first = &summary["first_fault"];
    assert!(
        first["reason"]
            .as_str()
            .unwrap()
            .contains("plant.speed_mps"),
        "{summary:#}"
    );
    assert_eq!(summary["limits"][0]["tripped"], true, "{summary:#}");
    assert_eq!(summary["timing"]["hot_path_allocations"], 0, "{summary:#}");
    assert_eq!(summary["limits"][0]["warnings"], 1, "{summary:#}");
    let messages = mcap_messages(&sb.dir.join("out/run.mcap"));
    let events = topic_json(&messages, topic::RIG_EVENTS);
    let warn = events.iter().find(|e| e["kind"] == 1).expect("a warning");
    let shutdown = events.iter().find(|e| e["kind"] == 2).expect("a shutdown");
    assert!(warn["tick"].as_u64() < shutdown["tick"].as_u64());
    assert!(shutdown["value"].as_f64().unwrap() > 6.0);
    assert_eq!(shutdown["channel"], "plant.speed_mps");
    // 50 ms at 1 kHz: the level held for 50 ticks before the reaction.
    let states = topic_json(&messages, topic::PLANT_STATE);
    let t = shutdown["tick"].as_u64().unwrap();
    let above: Vec<bool> = states
        .iter()
        .filter(|s| (t - 49..=t).contains(&s["tick"].as_u64().unwrap()))
        .map(|s| s["speed_mps"].as_f64().unwrap() > 6.0)
        .collect();
    assert_eq!(above.len(), 50);
    assert!(above.iter().all(|a| *a), "the level held for the delay");
    let before = states
        .iter()
        .find(|s| s["tick"].as_u64() == Some(t - 50))
        .unwrap();
    assert!(before["speed_mps"].as_f64().unwrap() <= 6.0);
    // The controlled stop replays bit for bit too (its ramp starts where the status says).
    let run = sb.dir.join("out/run.mcap");
    let replayed = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(60));
    assert_eq!(replayed.status.code(), Some(0), "{}", describe(&replayed));
    sb.assert_no_ipc_leftovers();
}

/// `hilrig stop --rig NAME` brings a running rig to a controlled stop, `--estop` to an
/// immediate torque-off; with no plant it says so (exit 2).
#[test]
fn hilrig_stop_and_estop_end_a_running_rig() {
    let sb = Sandbox::new("stop-cmd");
    let config = sb.write("car.toml", &realtime_car(200, 60.0));
    for (name, estop) in [("stop", false), ("estop", true)] {
        let child = sb.spawn(&["run", config.to_str().unwrap(), "--out", name]);
        let out = sb.dir.join(name);
        wait_for_line(&out.join("plant.log"), "running", Duration::from_secs(30));
        // The cycle starts moving at 5 s: stop a moving car.
        std::thread::sleep(Duration::from_millis(6500));
        if !estop {
            // A running rig cannot be started again.
            let start = sb.run(&["start", "--rig", "awd-car"], Duration::from_secs(10));
            assert_eq!(start.status.code(), Some(1), "{}", describe(&start));
        }
        let mut args = vec!["stop", "--rig", "awd-car"];
        if estop {
            args.push("--estop");
        }
        let asked = sb.run(&args, Duration::from_secs(10));
        assert_eq!(asked.status.code(), Some(0), "{}", describe(&asked));
        let said = String::from_utf8_lossy(&asked.stdout);
        assert!(said.contains("requested"), "{said}");
        let result = wait_output(child, Duration::from_secs(30), "hilrig run");
        assert_eq!(
            result.status.code(),
            Some(3),
            "a stop on request is an abort: {}",
            describe(&result)
        );
        let summary = read_json(&out.join("summary.json"));
        assert_eq!(summary["outcome"], "aborted", "{summary:#}");
        assert!(summary["first_fault"].is_null(), "{summary:#}");
        let states: Vec<&str> = summary["transitions"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["state"].as_str().unwrap())
            .collect();
        let reaction = summary["reactions"][0]["reaction"].as_str().unwrap();
        if estop {
            assert_eq!(states, ["idle", "armed", "running", "stopped"]);
            assert_eq!(reaction, "torque_off");
        } else {
            assert_eq!(states, ["idle", "armed", "running", "stopping", "stopped"]);
            assert_eq!(reaction, "controlled_stop");
            assert!(summary["final_speed_kmh"].as_f64().unwrap() < 1.0);
        }
    }
    let nobody = sb.run(&["stop", "--rig", "awd-car"], Duration::from_secs(10));
    assert_eq!(nobody.status.code(), Some(2), "{}", describe(&nobody));
    assert!(String::from_utf8_lossy(&nobody.stderr).contains("no plant is running rig 'awd-car'"));
    sb.assert_no_ipc_leftovers();
}

/// A unit that dies while the plant holds the rig armed (`hilrig plant --hold`) may be
/// restarted: the plant forgets it, goes back to idle, re-arms on its new hello, and the rig
/// then runs normally after `hilrig start`.
#[test]
fn a_restarted_unit_rejoins_an_armed_rig() {
    let sb = Sandbox::new("rejoin");
    let config = sb.write(
        "car.toml",
        &car_config("lockstep", "builtin:accel-brake", 1.0),
    );
    let config = config.to_str().unwrap();
    let plant = sb.spawn_logged(
        &["plant", config, "--hold", "--result", "plant.json"],
        "plant.log",
    );
    let dyno = |unit: &str, log: &str| {
        sb.spawn_logged(
            &["dyno", config, "--unit", unit, "--start-timeout", "30"],
            log,
        )
    };
    let mut front = dyno("front", "front-1.log");
    let rear = dyno("rear", "rear.log");
    let plant_log = sb.dir.join("plant.log");
    wait_for_line(&plant_log, "holding the rig armed", Duration::from_secs(30));
    let early = sb.run(&["start", "--rig", "nobody"], Duration::from_secs(10));
    assert_eq!(early.status.code(), Some(2), "{}", describe(&early));

    front.kill().unwrap();
    front.wait().unwrap();
    wait_for_line(&plant_log, "left while armed", Duration::from_secs(10));
    let front = dyno("front", "front-2.log");
    wait_for_line(&plant_log, "rejoined", Duration::from_secs(20));
    let started = sb.run(&["start", "--rig", "awd-car"], Duration::from_secs(10));
    assert_eq!(started.status.code(), Some(0), "{}", describe(&started));
    let out = wait_output(plant, Duration::from_secs(60), "plant");
    assert_eq!(out.status.code(), Some(0), "{}", describe(&out));
    for (unit, name) in [(front, "front"), (rear, "rear")] {
        let out = wait_output(unit, Duration::from_secs(30), name);
        assert_eq!(out.status.code(), Some(0), "{name}: {}", describe(&out));
    }
    let report = read_json(&sb.dir.join("plant.json"));
    assert_eq!(report["outcome"], "completed", "{report:#}");
    let states: Vec<&str> = report["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["state"].as_str().unwrap())
        .collect();
    assert_eq!(
        states,
        ["idle", "armed", "idle", "armed", "running", "stopped"],
        "{report:#}"
    );
    sb.assert_no_ipc_leftovers();
}
