//! Lockstep runs are bit-for-bit repeatable: same summary numbers, same MCAP payloads.

use crate::harness::*;
use std::time::Duration;

#[test]
fn two_lockstep_runs_are_identical() {
    let sb = Sandbox::new("determinism");
    let config = sb.write(
        "truck.toml",
        &truck_config("lockstep", "builtin:accel-brake", 3.0),
    );
    let mut summaries = Vec::new();
    let mut recordings = Vec::new();
    for run in ["a", "b"] {
        let out = sb.run(
            &["run", config.to_str().unwrap(), "--out", run],
            Duration::from_secs(120),
        );
        assert!(out.status.success(), "{}", describe(&out));
        let s = repeatable_summary(read_json(&sb.dir.join(run).join("summary.json")));
        summaries.push(s);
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
