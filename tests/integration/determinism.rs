//! Lockstep runs are bit-for-bit repeatable: same summary numbers, same MCAP payloads —
//! whether the processes hand each tick over by polling (the default) or by sleeping on their
//! events (`[timing] lockstep_yield_us = 0`).

use crate::harness::*;
use std::time::Duration;

#[test]
fn two_lockstep_runs_are_identical() {
    let sb = Sandbox::new("determinism");
    let truck = truck_config("lockstep", "builtin:accel-brake", 3.0);
    let polling = sb.write("truck.toml", &truck);
    let sleeping = sb.write(
        "truck-sleeping.toml",
        &format!("{truck}\n[timing]\nlockstep_yield_us = 0\n"),
    );
    let mut summaries = Vec::new();
    let mut recordings = Vec::new();
    for (run, config) in [("a", &polling), ("b", &sleeping)] {
        let out = sb.run(
            &["run", config.to_str().unwrap(), "--out", run],
            Duration::from_secs(120),
        );
        assert!(out.status.success(), "{}", describe(&out));
        let mut s = read_json(&sb.dir.join(run).join("summary.json"));
        let ticks = s["ticks"].as_u64().unwrap();
        let (awake, slept) = (
            s["timing"]["lockstep_waits_awake"].as_u64().unwrap(),
            s["timing"]["lockstep_waits_slept"].as_u64().unwrap(),
        );
        // Every tick after the first waited once, one way or the other.
        let text = s["timing"]["lockstep_handoff"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(awake + slept, ticks - 1, "run {run}: {}", s["timing"]);
        println!("run {run}: {awake} waits ended awake, {slept} slept ({text})");
        if run == "a" {
            // Hand-offs take tens of µs against a 1 ms budget: some end while polling, even
            // on a machine as loaded as CI's.
            assert!(
                text.contains("poll (yielding the CPU) for up to 1000 µs"),
                "{text}"
            );
            assert!(awake > 0, "run {run}: {}", s["timing"]);
        } else {
            // Without polling a wait ends awake only when the answers were already there.
            assert!(text.contains("lockstep_yield_us = 0"), "{text}");
            assert!(slept > 0, "run {run}: {}", s["timing"]);
        }
        // The configs differ only in the hand-off; everything recorded must be the same.
        for key in ["config", "config_hash"] {
            s.as_object_mut().unwrap().remove(key);
        }
        summaries.push(repeatable_summary(s));
        recordings.push(by_topic(&mcap_messages(&sb.dir.join(run).join("run.mcap"))));
    }
    assert_eq!(
        summaries[0], summaries[1],
        "summary numbers differ between lockstep runs"
    );
    assert_eq!(
        recordings[0].keys().collect::<Vec<_>>(),
        recordings[1].keys().collect::<Vec<_>>()
    );
    for (topic, a) in &recordings[0] {
        let b = &recordings[1][topic];
        assert_eq!(a.len(), b.len(), "{topic}: message counts differ");
        if let Some(i) = a.iter().zip(b).position(|(x, y)| x != y) {
            panic!(
                "{topic}: message {i} differs:\n{}\n{}",
                String::from_utf8_lossy(&a[i]),
                String::from_utf8_lossy(&b[i])
            );
        }
    }
    sb.assert_no_ipc_leftovers();
}
