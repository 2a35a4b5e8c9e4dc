//! `hilrig identify` on a run recorded by hilrig with simulated units, where the true shaft
//! torques are known (they are in the recording): the duplicate, tracking the record, recovers
//! each axle's torque.
//!
//! The run: the AWD car on open-loop pedals (0.3 for 3 s, then 0.1), no friction brake, below
//! both units' base speed — so each unit delivers pedal × its peak torque and the split is
//! known exactly (300 : 350 N·m, what `--tracking speed` assumes by default).
//!
//! Tolerances, as % of each unit's peak torque, RMS over the run:
//! - speed only: 0.5 %. The duplicate's torque trails the true one by about one step plus the
//!   tracking loop's settling through the wheel–tyre mode, ≈ 15 ms; times the pedal ramps'
//!   torque rate (0.3·350 N·m in 1 s) that is ≈ 1.6 N·m ≈ 0.45 % of peak while a ramp lasts,
//!   less over the whole run (measured: 0.03 %).
//! - speed and each axle's measured shaft speed: 1 %. The stands' measured speeds carry each
//!   dyno's tracking error (≈ 0.2 rad/s), which the per-axle loops turn into torque (measured:
//!   0.21–0.27 %).

use crate::harness::*;
use std::time::Duration;

#[test]
fn identify_recovers_each_axles_torque_from_a_hilrig_recording() {
    let sb = Sandbox::new("identify");
    let text = car_config("lockstep", "builtin:accel-brake", 8.0).replace(
        "cycle = \"builtin:accel-brake\"",
        "pedal_profile = [[0, 0, 0], [1, 0.3, 0], [4, 0.3, 0], [5, 0.1, 0], [8, 0.1, 0]]",
    );
    let summary = sb.run_ok("car.toml", &text, Duration::from_secs(60));
    assert_eq!(summary["outcome"], "completed", "{summary:#}");
    let run = sb.dir.join("out/run.mcap");
    let config = sb.dir.join("car.toml");
    for (tracking, tolerance_pct) in [("speed", 0.5), ("shaft-speeds", 1.0)] {
        let out = sb.dir.join(format!("id-{tracking}"));
        let result = sb.run(
            &[
                "identify",
                config.to_str().unwrap(),
                "--record",
                run.to_str().unwrap(),
                "--tracking",
                tracking,
                "--out",
                out.to_str().unwrap(),
            ],
            Duration::from_secs(60),
        );
        assert_eq!(result.status.code(), Some(0), "{}", describe(&result));
        let id = read_json(&out.join("identify.json"));
        assert!(out.join("identified.csv").is_file());
        for axle in id["axles"].as_array().unwrap() {
            let pct = axle["torque_error"]["rms_error_pct_of_peak"]
                .as_f64()
                .unwrap();
            eprintln!(
                "{tracking}: axle {}: torque error {pct:.3} % of peak rms (tolerance {tolerance_pct} %)",
                axle["id"]
            );
            assert!(pct < tolerance_pct, "{tracking}: {axle:#}");
        }
        let speed_pct = id["speed_tracking"]["rms_error_pct"].as_f64().unwrap();
        assert!(
            speed_pct < 0.5,
            "{tracking}: speed tracked to {speed_pct} %"
        );
    }
    // A CSV without a speed column is refused with the header named (exit 2).
    let bad = sb.write("bad.csv", "\u{feff}time [s],pressure [bar]\n0,1\n1,1\n");
    let refused = sb.run(
        &[
            "identify",
            config.to_str().unwrap(),
            "--record",
            bad.to_str().unwrap(),
        ],
        Duration::from_secs(30),
    );
    assert_eq!(refused.status.code(), Some(2), "{}", describe(&refused));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("bad.csv"));
    sb.assert_no_ipc_leftovers();
}
