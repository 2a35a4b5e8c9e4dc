//! `hilrig replay`: a recording fed back through the plant reproduces it bit for bit, and a
//! deliberately altered one is caught at the tick that was altered.

use crate::harness::*;
use hilrig_ipc_schema::recording::topic;
use std::time::Duration;

#[test]
fn a_lockstep_recording_replays_bit_for_bit_and_an_altered_one_is_caught() {
    let sb = Sandbox::new("replay");
    let summary = sb.run_ok(
        "car.toml",
        &car_config("lockstep", "builtin:hilrig-default", 20.0),
        Duration::from_secs(120),
    );
    assert_eq!(summary["ticks"], 20000);
    let run = sb.dir.join("out/run.mcap");
    let same = sb.run(&["replay", run.to_str().unwrap()], Duration::from_secs(120));
    assert_eq!(same.status.code(), Some(0), "{}", describe(&same));
    let said = String::from_utf8_lossy(&same.stdout);
    assert!(
        said.contains("replayed 20000 ticks") && said.contains("identical, bit for bit"),
        "{said}"
    );

    // One answer's torque changed by one part in 10⁶ at the tick that consumed it.
    let altered = sb.dir.join("altered.mcap");
    let rear_feedback = topic::axle_feedback("rear");
    rewrite_mcap(&run, &altered, |topic, data| {
        if topic != rear_feedback {
            return None;
        }
        let mut v: serde_json::Value = serde_json::from_slice(data).unwrap();
        if v["consumed_tick"] != 12345 {
            return None;
        }
        let t = v["shaft_torque_nm"].as_f64().unwrap();
        v["shaft_torque_nm"] = serde_json::json!(t * (1.0 + 1e-6) + 1e-9);
        Some(serde_json::to_vec(&v).unwrap())
    });
    let caught = sb.run(
        &["replay", altered.to_str().unwrap()],
        Duration::from_secs(120),
    );
    assert_eq!(caught.status.code(), Some(1), "{}", describe(&caught));
    let said = String::from_utf8_lossy(&caught.stdout);
    assert!(said.contains("first difference at tick 12345"), "{said}");

    // Not a recording: bad input, exit 2.
    let junk = sb.write("junk.mcap", "not an mcap file");
    let refused = sb.run(&["replay", junk.to_str().unwrap()], Duration::from_secs(30));
    assert_eq!(refused.status.code(), Some(2), "{}", describe(&refused));
    sb.assert_no_ipc_leftovers();
}
