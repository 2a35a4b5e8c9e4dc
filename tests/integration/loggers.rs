//! Loggers attach at any time, never slow the plant, and lose nothing silently.
//!
//! Each test runs a realtime rig (the way developers attach loggers to a running rig) with the
//! run's own logger, plus a second `hilrig log` process that attaches late, is stopped, or is
//! killed. The run's logger is the reference: every sample the second one holds must be
//! byte-identical to the reference's sample of the same tick.

use crate::harness::{
    Sandbox, car_config, describe, mcap_messages, python_mcap_available, wait_output,
};
use hilrig_ipc_schema::recording::{meta, topic};
use std::collections::BTreeMap;
use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

/// Per topic: tick → JSON payload. The tick is the sample's own (`tick`, or for feedback the
/// plant tick that consumed it, `consumed_tick`); the 10 Hz timing topic has none and is left out.
type TickMap = BTreeMap<String, BTreeMap<u64, Vec<u8>>>;

fn by_tick(path: &Path) -> TickMap {
    let mut map = TickMap::new();
    for (topic, _, data) in mcap_messages(path) {
        let value: serde_json::Value = serde_json::from_slice(&data).expect("JSON payload");
        let tick = value
            .get("consumed_tick")
            .or_else(|| value.get("tick"))
            .and_then(|t| t.as_u64());
        if topic == topic::PLANT_TIMING || topic == topic::RIG_STATUS {
            continue;
        }
        let tick = tick.unwrap_or_else(|| panic!("{topic} sample without a tick"));
        map.entry(topic).or_default().insert(tick, data);
    }
    map
}

/// Ticks missing between the first and the last sample of each topic.
fn gaps(map: &TickMap) -> BTreeMap<String, u64> {
    map.iter()
        .map(|(topic, ticks)| {
            let (first, last) = (ticks.keys().next().unwrap(), ticks.keys().last().unwrap());
            (topic.clone(), last - first + 1 - ticks.len() as u64)
        })
        .collect()
}

/// The samples lost per topic, as the logger wrote them into its file.
fn reported_drops(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .expect("readable summary")
        .expect("a finished file has a summary");
    for index in &summary.metadata_indexes {
        if index.name == meta::DROPPED {
            let meta = mcap::read::metadata(&bytes, index).unwrap();
            return meta
                .metadata
                .into_iter()
                .map(|(k, v)| (k, v.parse().unwrap()))
                .collect();
        }
    }
    panic!("{}: no hilrig.dropped_samples metadata", path.display());
}

/// Starts `hilrig run` on a realtime car and returns it once its logger is writing.
fn start_realtime_rig(sb: &Sandbox, duration_s: f64) -> Child {
    // Missed periods are counted, never a fault: a shared VM's hiccup must not end the run.
    let mut config = car_config("realtime", "builtin:accel-brake", duration_s);
    assert!(!config.contains("[timing]"));
    config.push_str("\n[timing]\noverrun_policy = \"count\"\n");
    let path = sb.write("car.toml", &config);
    let run = sb.spawn(&["run", path.to_str().unwrap(), "--out", "out"]);
    wait_until(Duration::from_secs(30), "the rig to run", || {
        std::fs::metadata(sb.dir.join("out/run.mcap")).is_ok_and(|m| m.len() > 64 * 1024)
    });
    run
}

fn wait_until(timeout: Duration, what: &str, mut done: impl FnMut() -> bool) {
    let start = Instant::now();
    while !done() {
        assert!(start.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, signal: i32) {
    // SAFETY: kill() on our own child's pid has no memory effects.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
}

/// Every sample of `late` is the reference's sample of the same tick, byte for byte.
fn assert_samples_match(late: &TickMap, reference: &TickMap) {
    for (topic, ticks) in late {
        let Some(theirs) = reference.get(topic) else {
            panic!("{topic} is not in the reference recording");
        };
        let mut compared = 0;
        for (tick, data) in ticks {
            if let Some(other) = theirs.get(tick) {
                assert_eq!(
                    data, other,
                    "{topic} tick {tick} differs between the loggers"
                );
                compared += 1;
            }
        }
        assert!(
            compared * 10 >= ticks.len() * 9,
            "{topic}: only {compared} of {} samples are in the reference too",
            ticks.len()
        );
    }
}

#[test]
fn late_logger_starts_with_the_latest_state_and_matches_the_first() {
    let sb = Sandbox::new("log-late");
    let run = start_realtime_rig(&sb, 4.0);
    let late = sb.spawn(&["log", "--rig", "awd-car", "--out", "late.mcap"]);
    let late_out = wait_output(late, Duration::from_secs(60), "late logger");
    let run_out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert!(run_out.status.success(), "{}", describe(&run_out));
    assert!(late_out.status.success(), "{}", describe(&late_out));

    let reference = by_tick(&sb.dir.join("out/run.mcap"));
    let late_path = sb.dir.join("late.mcap");
    let late = by_tick(&late_path);
    let first_state = *late[topic::PLANT_STATE].keys().next().unwrap();
    assert!(
        first_state > 100,
        "the late logger attached mid-run (first tick {first_state})"
    );
    // From its first sample on it has every tick: the latest state at once, then each one.
    assert_eq!(
        gaps(&late)[topic::PLANT_STATE],
        0,
        "the late logger lost no state sample"
    );
    assert_samples_match(&late, &reference);
    // The rig went to `running` long before it attached; only the status history can tell it.
    let statuses: Vec<u64> = mcap_messages(&late_path)
        .iter()
        .filter(|(t, _, _)| t == topic::RIG_STATUS)
        .map(|(_, _, d)| {
            serde_json::from_slice::<serde_json::Value>(d).unwrap()["state"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(
        statuses.first(),
        Some(&2),
        "the late logger's first status is the latest one (running): {statuses:?}"
    );
    assert!(
        statuses.contains(&4),
        "and it saw the rig stop: {statuses:?}"
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn stopped_logger_loses_samples_counts_them_exactly_and_never_slows_the_plant() {
    let sb = Sandbox::new("log-sigstop");
    let run = start_realtime_rig(&sb, 6.0);
    // A small buffer (500 samples per topic = 0.5 s at 1 kHz), so a 2 s stop must lose samples.
    let logger = sb.spawn(&[
        "log",
        "--rig",
        "awd-car",
        "--out",
        "stopped.mcap",
        "--buffer-samples",
        "500",
    ]);
    std::thread::sleep(Duration::from_millis(800));
    signal(&logger, libc::SIGSTOP);
    let stopped_at = Instant::now();
    std::thread::sleep(Duration::from_secs(2));
    signal(&logger, libc::SIGCONT);
    // A loaded machine may oversleep: the stop lasted this many 1 kHz periods.
    let stopped_periods = stopped_at.elapsed().as_millis() as u64;
    let logger_out = wait_output(logger, Duration::from_secs(60), "stopped logger");
    let run_out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert!(run_out.status.success(), "{}", describe(&run_out));
    assert!(logger_out.status.success(), "{}", describe(&logger_out));

    let path = sb.dir.join("stopped.mcap");
    let stopped = by_tick(&path);
    let reference = by_tick(&sb.dir.join("out/run.mcap"));
    let missing = gaps(&stopped);
    let reported = reported_drops(&path);
    for (topic, n) in &missing {
        assert_eq!(
            reported.get(topic),
            Some(n),
            "{topic}: the logger reported {:?} lost, its file misses {n}",
            reported.get(topic)
        );
    }
    let lost = missing[topic::PLANT_STATE];
    assert!(
        (1..=stopped_periods).contains(&lost),
        "a {stopped_periods} ms stop at 1 kHz with a 500-sample buffer loses states, at most one a period: {lost}"
    );
    let stderr = String::from_utf8_lossy(&logger_out.stderr);
    assert!(
        stderr.contains(&format!("{}: {lost} samples lost", topic::PLANT_STATE)),
        "the logger says so on exit:\n{stderr}"
    );
    assert_samples_match(&stopped, &reference);

    // The plant did not wait. Missed periods are counted from the clock, so a plant that
    // waited for the stopped logger would count the whole stop (~2000 periods) in one step
    // between two consecutive ticks. A shared machine may cost scattered periods; a wait cannot
    // hide among them. And every other subscriber kept getting every tick meanwhile.
    let state = &reference[topic::PLANT_STATE];
    let ticks = &stopped[topic::PLANT_STATE];
    let (gap_start, gap_end) = ticks
        .keys()
        .zip(ticks.keys().skip(1))
        .max_by_key(|(a, b)| *b - *a)
        .map(|(a, b)| (*a, *b))
        .unwrap();
    let window = gap_start..=gap_end + 500;
    let misses: Vec<u64> = state
        .range(window.clone())
        .map(|(_, data)| {
            serde_json::from_slice::<serde_json::Value>(data).unwrap()["deadline_misses"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(
        misses.len() as u64,
        window.end() - window.start() + 1,
        "the run's own logger has every tick of the window: the plant kept publishing"
    );
    let missed = misses.last().unwrap() - misses.first().unwrap();
    let longest_stall = misses.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0);
    eprintln!(
        "logger stopped over ticks {window:?}: plant missed {missed} of {} periods (longest run {longest_stall}); logger lost {lost} states",
        misses.len()
    );
    assert!(
        longest_stall < 100,
        "the plant stalled {longest_stall} periods in a row while a logger was stopped"
    );
    // Every period of the stop is accounted for: lost by the logger, missed by the plant (a
    // loaded machine misses periods, and a missed period publishes nothing), or among the 500
    // samples the subscriber buffer kept; 200 for the moments the signals took to land.
    assert!(
        lost + missed + 500 + 200 >= stopped_periods,
        "a {stopped_periods} ms stop: {lost} lost + {missed} missed + 500 buffered do not cover it"
    );
    sb.assert_no_ipc_leftovers();
}

#[test]
fn killed_logger_leaves_complete_chunks_that_python_reads() {
    if !python_mcap_available("killed_logger_leaves_complete_chunks_that_python_reads") {
        return;
    }
    let sb = Sandbox::new("log-sigkill");
    let run = start_realtime_rig(&sb, 4.0);
    let logger = sb.spawn(&["log", "--rig", "awd-car", "--out", "killed.mcap"]);
    let path = sb.dir.join("killed.mcap");
    std::thread::sleep(Duration::from_millis(1500));
    signal(&logger, libc::SIGKILL);
    let killed = wait_output(logger, Duration::from_secs(10), "killed logger");
    assert!(!killed.status.success());
    let run_out = wait_output(run, Duration::from_secs(60), "hilrig run");
    assert!(run_out.status.success(), "{}", describe(&run_out));

    // Rust: every message of every complete chunk, up to where the file was cut.
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        matches!(mcap::Summary::read(&bytes), Err(_) | Ok(None)),
        "a killed logger writes no summary"
    );
    let mut rust_topics: BTreeMap<String, u64> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        match message {
            Ok(m) => *rust_topics.entry(m.channel.topic.clone()).or_default() += 1,
            Err(_) => break, // the cut: an incomplete chunk
        }
    }
    let rust_count: u64 = rust_topics.values().sum();
    assert!(
        rust_topics
            .get(topic::PLANT_STATE)
            .is_some_and(|&n| n > 500),
        "at least half a second of 1 kHz states survives the kill: {rust_topics:?}"
    );

    // Python, as users read such a file: linearly, until the incomplete record.
    let script = r#"
import json, sys
from mcap.reader import NonSeekingReader
counts = {}
try:
    # In file order: sorting by log time would hold every message back until the (missing) end.
    reader = NonSeekingReader(open(sys.argv[1], "rb"))
    for schema, channel, message in reader.iter_messages(log_time_order=False):
        json.loads(message.data)
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
except Exception as e:
    print("cut:", type(e).__name__, e, file=sys.stderr)
print(json.dumps(counts))
"#;
    let py = std::process::Command::new("python3")
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(py.status.success(), "{}", describe(&py));
    let py_topics: BTreeMap<String, u64> = serde_json::from_slice(&py.stdout).unwrap();
    assert_eq!(
        py_topics,
        rust_topics,
        "Python reads the same complete chunks as the Rust reader\n{}",
        String::from_utf8_lossy(&py.stderr)
    );
    eprintln!(
        "killed logger: {rust_count} messages in complete chunks ({} bytes on disk)",
        bytes.len()
    );
    sb.assert_no_ipc_leftovers();
}
